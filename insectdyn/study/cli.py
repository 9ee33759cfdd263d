"""``insectdyn reproduce``: the paper's study in one command."""

from __future__ import annotations

import argparse


def cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from insectdyn.aero import model_class
    from insectdyn.model import load_model
    from insectdyn.study.executor import make_executor
    from insectdyn.study.reproduce import check_speeds, run_paper_study

    speeds = check_speeds(args.speeds)
    aeros = args.aero or _default_models()
    for aero in aeros:
        model_class(aero)  # a registered model, or a ParameterError naming them
    model = load_model(args.urdf, args.params)
    executor = make_executor(args.workers, args.scheduler, args.columns)
    try:
        summary = run_paper_study(model, args.out, aeros, speeds, n_steps=args.steps,
                                  quick=args.quick, progress=not args.quiet, executor=executor,
                                  preset=args.preset, inputs=not args.no_inputs,
                                  dof=args.dof)
    finally:
        executor.close()
    out = Path(args.out) / "quick" if args.quick else Path(args.out)
    out = out if args.preset == "default" else out / args.preset
    csv = summary.get("sensitivity", {}).get("csv")
    print(f"results in {out}/: report.md, results.json, table1_pairs.md, table2_pairs.md, "
          f"floquet.md, {csv + ', ' if csv else ''}{', '.join(summary['figures'].values())}; "
          "per model in "
          f"{', '.join(a + '/' for a in aeros)}")
    return 0


def _default_models() -> list[str]:
    from insectdyn.aero import available_models
    from insectdyn.study.reproduce import DEFAULT_MODELS

    return [a for a in DEFAULT_MODELS if a in available_models()]


def _workers(text: str) -> int | str:
    """``--workers``: a count or ``auto`` (checked by :func:`make_executor`)."""
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a worker count or auto") from None


def add_parser(sub) -> None:
    from insectdyn.aero import available_models, model_class

    names = available_models()
    steps = ", ".join(f"{model_class(n).default_steps_per_wingbeat} {n}" for n in names)
    p = sub.add_parser(
        "reproduce", help="the paper's study: trim and stability at 0-4 m/s",
        description="The paper's study: trim, stability and Floquet analysis per speed and "
        "wing model, without and with the body, beside the paper "
        "(OUT/report.md, OUT/results.json). Every finished task is stored at once in "
        "OUT/<aero>/tasks/, so a run killed at any moment resumes where it stopped; a folder "
        "from another insectdyn version, model or resolution is refused, a damaged task file "
        "is named and recomputed.")
    p.add_argument("--out", default="results",
                   help="output folder (default results/); reruns reuse its finished tasks")
    p.add_argument("--aero", nargs="+", default=None,
                   help=f"wing models, one folder each, of {', '.join(names)} (default: "
                        f"{' '.join(_default_models())})")
    p.add_argument("--quick", action="store_true",
                   help="coarse resolution for trying things (UVLM 2 x 4 panels a wing, a 16 x 10 "
                        "body mesh, fewer steps per wingbeat), into OUT/quick/, never mixed "
                        "with the default")
    p.add_argument("--speeds", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0, 4.0],
                   help="flight speeds, m/s")
    p.add_argument("--steps", type=int, default=None,
                   help=f"time steps per wingbeat (default {steps})")
    p.add_argument("--workers", type=_workers, default=None, metavar="N|auto",
                   help="run the tasks on a Dask LocalCluster of N single-threaded worker "
                   "processes (needs: pip install insectdyn[dask]); auto: one per core when "
                   "Dask is installed and there is more than one core (make reproduce uses "
                   "it); default, or 0: serially in this process")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the tasks on an existing Dask cluster, e.g. tcp://host:8786 "
                   "(dask-jobqueue on HPC)")
    p.add_argument("--columns", choices=("auto", "on", "off"), default="auto",
                   help="on Dask, a task's stability derivatives and Floquet columns as tasks "
                   "of their own, for idle workers to take: auto (on --scheduler's cluster or 3 "
                   "or more --workers), "
                   "on, off; the numbers do not change")
    p.add_argument("--preset", default="default",
                   help="kinematics preset: default (sourced), calibrated (the "
                   "calibrated-<aero> section written by insectdyn calibrate, fitted to the "
                   "paper's Table 1) or a section name of kinematics_presets.toml")
    p.add_argument("--no-inputs", action="store_true",
                   help="leave out of report.md the qs trim sensitivity table and the "
                   "calibrated preset's results (by default both are computed: the sensitivity "
                   "units in OUT/qs/sensitivity/, the calibrated qs and qs+body runs in "
                   "OUT/calibrated/)")
    p.add_argument("--dof", type=int, choices=(4, 6), default=None,
                   help="6: the six-degree-of-freedom analysis (lateral modes, 8x8 A+ and "
                   "monodromy) with every model; 4: with none (default: with the models that "
                   "have a CasADi form, qs and qs+body; for the UVLM it is opt-in, both wings "
                   "and more columns)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--urdf", default=None, help="insect URDF (default: hawkmoth)")
    p.add_argument("--params", default=None, help="parameter file (default: hawkmoth)")
    p.set_defaults(handler=cmd_reproduce)
