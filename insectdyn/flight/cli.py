"""``insectdyn trim | stability | floquet``: one flight speed from the command line."""

from __future__ import annotations

import argparse
import json
import sys

from insectdyn.errors import ConvergenceError


def _trimmed(args: argparse.Namespace):
    from insectdyn.flight.trim import trim
    from insectdyn.model import load_model

    model = load_model(args.urdf, args.params)
    tr = trim(model, args.speed, aero=args.aero, method=getattr(args, "method", "periodic"),
              n_steps=args.steps)
    if not tr.converged:
        raise ConvergenceError(f"trim at {args.speed:g} m/s did not converge: residual "
                               f"{tr.residual:.3g} after {tr.iterations} iterations")
    return model, tr


def _print(args: argparse.Namespace, data: dict, lines: list[str]) -> None:
    print(json.dumps(data, indent=2, default=str) if args.json else "\n".join(lines))


def cmd_trim(args: argparse.Namespace) -> int:
    _, tr = _trimmed(args)
    fm = tr.x0.flight_mechanics()
    _print(args, tr.to_dict(), [
        f"trim at {tr.speed:g} m/s ({tr.aero}, {tr.method}): converged, residual "
        f"{tr.residual:.2e}, {tr.iterations} iterations",
        f"  f = {tr.frequency_hz:.3f} Hz, phi_mean = {tr.phi_mean_deg:.3f} deg, "
        f"alpha_mean = {tr.alpha_mean_deg:.3f} deg",
        f"  x0: u = {fm['u']:.4f} m/s, w = {fm['w']:.4f} m/s, q = {fm['q']:.4f} rad/s, "
        f"theta = {fm['theta'] * 57.29578:.3f} deg"])
    return 0


def cmd_stability(args: argparse.Namespace) -> int:
    from insectdyn.flight.stability import stability

    model, tr = _trimmed(args)
    st = stability(model, tr, aero=args.aero, dof=args.dof)
    lines = [f"stability at {tr.speed:g} m/s ({st.aero}, {args.dof} dof):"]
    for m in st.modes:
        lam = m.eigenvalue
        lines.append(f"  {m.name:28s} lambda+ = {lam.real:+.4f} {lam.imag:+.4f}i  "
                     f"{'stable' if m.stable else 'UNSTABLE'}")
    data = st.to_dict()
    if args.dof == 6:
        from insectdyn.flight.control import control

        lines.append(f"  longitudinal-lateral cross-derivatives: "
                     f"{st.cross_derivatives()['relative']:.2e} of the largest derivative")
        ctrl = control(model, tr, aero=args.aero, stability=st)
        lines.append(f"  controllability rank (all/symmetric/differential): "
                     f"{ctrl.rank['all']}/{ctrl.rank['symmetric']}/{ctrl.rank['differential']}")
        for md in ctrl.modal:
            if not md["stable"]:
                best = max(md["measure"], key=md["measure"].get)
                lines.append(f"  {md['name']}: best input {best} "
                             f"(modal controllability {md['measure'][best]:.3f})")
        data["control"] = ctrl.to_dict()
    _print(args, data, lines)
    return 0


def cmd_floquet(args: argparse.Namespace) -> int:
    from insectdyn.flight.stability import floquet, stability

    model, tr = _trimmed(args)
    st = stability(model, tr, aero=args.aero, dof=args.dof)
    fl = floquet(model, tr, aero=args.aero, averaged=st, dof=args.dof)
    lines = [f"Floquet at {tr.speed:g} m/s ({fl.aero}, {args.dof} dof): exponent per wingbeat "
             "| averaged A+"]
    groups = [("", fl.comparison)] if args.dof == 4 else [
        ("symmetric (longitudinal)", fl.comparison_symmetric),
        ("antisymmetric (lateral)", fl.comparison_antisymmetric)]
    for title, comparison in groups:
        if title:
            lines.append(f" {title}:")
        for pair in comparison.pairs:
            lines.append(f"  {pair.floquet:.4f} | {pair.averaged:.4f}")
    _print(args, fl.to_dict(), lines)
    return 0


def cmd_sensitivity(args: argparse.Namespace) -> int:
    from insectdyn.flight.sensitivity import trim_sensitivity

    model, tr = _trimmed(args)
    inputs = tuple(args.inputs) if args.inputs else None
    sens = trim_sensitivity(model, tr, inputs=inputs, central=args.central)
    _print(args, sens.to_dict(), [
        f"sensitivity of the trim at {tr.speed:g} m/s ({tr.aero}): f = {tr.frequency_hz:.3f} "
        f"Hz, phi_mean = {tr.phi_mean_deg:.3f} deg, alpha_mean = {tr.alpha_mean_deg:.3f} deg",
        *sens.table()])
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from insectdyn.flight.calibrate import calibrate, write_preset
    from insectdyn.model import load_model

    model = load_model(args.urdf, args.params)
    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr)

    fits = calibrate(model, args.aero, speeds=args.speeds, max_trims=args.max_trims,
                     progress=progress)
    path = write_preset(args.aero, fits, args.output, model.params.path)
    lines = [f"calibrated-{args.aero} written to {path} (fitted to the paper's Table 1):"]
    for f in fits:
        moved = ", ".join(f"{k} {f.default[k]:g} -> {v:.3f} [{f.bounds[k][0]:g}, "
                          f"{f.bounds[k][1]:g}]" for k, v in f.inputs.items())
        r = f.residual
        state = "reproduces the paper" if f.reproduces else (
            "does NOT reproduce the paper inside the ranges (at bound: "
            f"{', '.join(f.at_bound) or 'none'})")
        lines.append(f"  {f.speed:g} m/s: {moved}; residual df {r[0]:+.3g} Hz, dphi "
                     f"{r[1]:+.3g} deg, dalpha {r[2]:+.3g} deg: {state}")
    _print(args, {"aero": args.aero, "path": str(path), "fits": [f.to_dict() for f in fits]},
           lines)
    return 0


def add_parser(sub) -> None:
    from insectdyn.aero import available_models, model_class

    names = available_models()
    steps = ", ".join(f"{model_class(n).default_steps_per_wingbeat} {n}" for n in names)
    for name, handler, text in (
            ("trim", cmd_trim, "trim at one speed (periodic orbit by default)"),
            ("stability", cmd_stability, "cycle-averaged stability (A+, modes) at one speed"),
            ("floquet", cmd_floquet, "Floquet analysis of the trimmed orbit at one speed"),
            ("sensitivity", cmd_sensitivity,
             "derivatives of the trim (f, phi_mean, alpha_mean) with respect to the assumed "
             "inputs at one speed")):
        p = sub.add_parser(name, help=text)
        p.add_argument("--speed", type=float, default=0.0, help="flight speed, m/s (0-4)")
        p.add_argument("--aero", default="qs", help=f"aerodynamic model: {', '.join(names)}")
        p.add_argument("--steps", type=int, default=None,
                       help=f"time steps per wingbeat (default {steps})")
        p.add_argument("--json", action="store_true", help="print JSON")
        p.add_argument("--urdf", default=None, help="insect URDF (default: hawkmoth)")
        p.add_argument("--params", default=None, help="parameter file (default: hawkmoth)")
        if name == "trim":
            p.add_argument("--method", default="periodic", choices=("periodic", "averaged"))
        elif name in ("stability", "floquet"):
            p.add_argument("--dof", type=int, default=4, choices=(4, 6),
                           help="4: longitudinal (the paper); 6: with the lateral modes")
        if name == "sensitivity":
            p.add_argument("--inputs", nargs="+", default=None,
                           help="inputs (default: all of insectdyn.flight.sensitivity)")
            p.add_argument("--central", action="store_true",
                           help="central differences of re-trims (models without a CasADi "
                           "form; default forward)")
        p.set_defaults(handler=handler)
    p = sub.add_parser("calibrate", help="fit chi, beta and the sweep amplitude per speed, "
                       "inside their ranges, to the paper's Table 1 (no-body column)")
    p.add_argument("--aero", default="qs", help=f"aerodynamic model: {', '.join(names)}")
    p.add_argument("--speeds", type=float, nargs="+", default=None,
                   help="flight speeds, m/s (default: the paper's 0-4)")
    p.add_argument("--max-trims", type=int, default=12,
                   help="trims per speed for a model without a CasADi form (uvlm: one trim "
                   "per Broyden iterate, 1-5 min each; default 12)")
    p.add_argument("--output", default=None,
                   help="preset file to write the calibrated-<aero> section into (default: "
                   "the package's kinematics_presets.toml)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--urdf", default=None, help="insect URDF (default: hawkmoth)")
    p.add_argument("--params", default=None, help="parameter file (default: hawkmoth)")
    p.set_defaults(handler=cmd_calibrate)
