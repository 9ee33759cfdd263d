"""``insectdyn reproduce``: the paper's study in one command."""

from __future__ import annotations

import argparse


def cmd_reproduce(args: argparse.Namespace) -> int:
    from insectdyn.model import load_model
    from insectdyn.study.reproduce import check_speeds, run_study

    speeds = check_speeds(args.speeds)
    model = load_model(args.urdf, args.params)
    summary = run_study(model, args.out, aero=args.aero, speeds=speeds, n_steps=args.steps,
                        progress=not args.quiet)
    print(f"results in {args.out}/: table1.md, table1.csv, table2.md, fig3_eigenvalues.png, "
          f"table1_trim.png, results.json ({len(summary['rows'])} speeds)")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="the paper's study: trim and stability at 0-4 m/s")
    p.add_argument("--out", default="results", help="output folder (resumes finished tasks)")
    p.add_argument("--aero", default="qs", help="wing aerodynamic model (qs)")
    p.add_argument("--speeds", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0, 4.0],
                   help="flight speeds, m/s")
    p.add_argument("--steps", type=int, default=80, help="RK4 steps per wingbeat")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--urdf", default=None, help="insect URDF (default: hawkmoth)")
    p.add_argument("--params", default=None, help="parameter file (default: hawkmoth)")
    p.set_defaults(handler=cmd_reproduce)
