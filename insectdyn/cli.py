"""The ``insectdyn`` command line.

Every subcommand turns an :class:`~insectdyn.errors.InsectdynError` (bad input, a solver that did
not converge) into one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence

from insectdyn.errors import InsectdynError

Handler = Callable[[argparse.Namespace], int]


def _model(args: argparse.Namespace):
    from insectdyn.model import load_model

    return load_model(args.urdf, args.params)


def cmd_info(args: argparse.Namespace) -> int:
    """Model summary and the list of assumed inputs."""
    model = _model(args)
    out = {"model": model.summary(), "assumed_inputs": model.params.assumptions()}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for k, v in out["model"].items():
        print(f"{k:32s} {v:.6g}" if isinstance(v, float) else f"{k:32s} {v}")
    print("\nassumed inputs:")
    for k, v in out["assumed_inputs"].items():
        print(f"  {k}: {v}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """Simulate free flight from the preset state for a number of wingbeats."""
    from insectdyn import kinematics_for_speed
    from insectdyn.dynamics.state import BodyState
    from insectdyn.flight.simulate import simulate

    model = _model(args)
    kin = kinematics_for_speed(args.speed, model)
    x0 = BodyState.longitudinal(args.speed, 0.0, 0.0, kin.body_angle)
    aero = None if args.aero == "none" else args.aero
    traj = simulate(model, kin, aero=aero, t_end=args.wingbeats * kin.period, x0=x0,
                    steps_per_cycle=args.steps)
    fm = traj.flight_mechanics()
    summary = {k: float(fm[k][-1]) for k in fm}
    summary["mean_wing_power_W"] = float(traj.wing_power.sum(axis=1).mean())
    if args.output:
        traj.save(args.output)
        summary["saved"] = args.output
    print(json.dumps(summary, indent=2))
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--urdf", default=None, help="insect URDF (default: urdf/hawkmoth.urdf)")
    p.add_argument("--params", default=None,
                   help="parameter file (TOML) for shapes and environment (default: hawkmoth)")


def build_parser() -> argparse.ArgumentParser:
    from insectdyn.aero import available_models

    parser = argparse.ArgumentParser(
        prog="insectdyn",
        description="Flight dynamics of flapping-wing insects: model, trim, stability, Floquet.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="model summary and assumed inputs")
    _common(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=cmd_info)

    p = sub.add_parser("simulate", help="simulate free flight from the preset state")
    _common(p)
    p.add_argument("--speed", type=float, default=0.0, help="flight speed preset, m/s (0-4)")
    p.add_argument("--aero", default="qs",
                   help=f"aerodynamic model: none, {', '.join(available_models())}")
    p.add_argument("--wingbeats", type=float, default=1.0, help="simulated wingbeats")
    p.add_argument("--steps", type=int, default=100, help="time steps per wingbeat")
    p.add_argument("--output", default=None, help="save the trajectory (.npz or .json)")
    p.set_defaults(handler=cmd_simulate)

    for register in _extra_commands():
        register(sub)
    return parser


def _extra_commands() -> list[Callable]:
    """Subcommands defined next to the code they drive (flight, study, viz)."""
    registers = []
    for module in ("insectdyn.flight.cli", "insectdyn.study.cli", "insectdyn.viz.view_cli"):
        try:
            mod = __import__(module, fromlist=["add_parser"])
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        registers.append(mod.add_parser)
    return registers


def _one_line_warnings(command: str):
    """An :class:`~insectdyn.errors.InputRangeWarning` (an input outside its literature range)
    is printed as one line on stderr, like an error."""
    import warnings

    from insectdyn.errors import InputRangeWarning

    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, InputRangeWarning):
            print(f"insectdyn {command}: warning: {message}", file=sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    return default


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    import warnings

    previous = _one_line_warnings(args.command)
    try:
        code = int(args.handler(args) or 0)
        sys.stdout.flush()  # output still buffered meets a closed pipe here, not at exit
        return code
    except InsectdynError as exc:
        print(f"insectdyn {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"insectdyn {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``insectdyn info | head``): stop quietly, as Unix tools do;
        # stdout to devnull so that the interpreter's final flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE
    finally:
        warnings.showwarning = previous


if __name__ == "__main__":
    sys.exit(main())
