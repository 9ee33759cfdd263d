"""4 m/s with the UVLM: the averaged trim with χ and β as extra unknowns (bounded solver).

The wingbeat-averaged tether residual r = (X/mg, Z/mg, M/(mg c̄)) of the ``"averaged"`` trim
(:mod:`insectdyn.flight.trim_numeric`) at 4 m/s, with the centre of mass at the edge of its
range (hinge_x 0.369 L, 0.1 L behind the hinge line), is minimised over (f, φ̄, ᾱ) and the
body angle χ and stroke-plane angle β inside their 4 m/s ranges by a bounded trust-region
reflective least-squares solver (``scipy.optimize.least_squares``, forward-difference
Jacobian); φ̄ is bounded to [−90°, 60°] so that the sweep stays inside (−180°, 180°). If the
residual reaches zero, that (χ, β) inside the ranges admits an averaged trim. The step that
docs/validation.md §"4 m/s" names as the next one after the single-input attempts.
``--periodic`` then runs the UVLM periodic-orbit trim (:func:`trim_numeric`) with the (χ, β)
found, started from the averaged trim found.

    PYTHONPATH=. python benchmarks/trim_4ms_combined.py [--hinge-x 0.369] [--max-nfev 40]
    PYTHONPATH=. python benchmarks/trim_4ms_combined.py --periodic  # from the JSON of a run
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from scipy.optimize import least_squares

from insectdyn.aero.base import resolve_aero
from insectdyn.dynamics.state import BodyState
from insectdyn.flight.results import TrimResult, with_trim
from insectdyn.flight.sensitivity import _perturbed_model
from insectdyn.flight.trim_numeric import _averaged_residual, trim_numeric
from insectdyn.kinematics.presets import kinematics_preset, preset_ranges, preset_speeds
from insectdyn.model import load_model

SPEED = 4.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hinge-x", type=float, default=0.369)
    ap.add_argument("--start", type=float, nargs=5, default=[29.5, -41.7, 63.3, 15.0, 50.0],
                    help="f Hz, phi_mean deg, alpha_mean deg, chi deg, beta deg (default: the "
                    "LM stall point with hinge_x 0.369 of docs/validation.md)")
    ap.add_argument("--max-nfev", type=int, default=40)
    ap.add_argument("--out", default="runs/trim_4ms_combined.json")
    ap.add_argument("--periodic", action="store_true",
                    help="periodic trim from the averaged one in --out (no new solve)")
    args = ap.parse_args()
    model = _perturbed_model(load_model(), "hinge_x_from_nose_over_L", args.hinge_x)
    if args.periodic:
        periodic(model, args.out)
        return
    aero = resolve_aero("uvlm", model)
    ranges, sp = preset_ranges(), preset_speeds()
    rng = {n: (float(np.interp(SPEED, sp, ranges[n].lo)), float(np.interp(SPEED, sp,
                                                                           ranges[n].hi)))
           for n in ("body_angle_deg", "stroke_plane_deg")}
    # unknowns scaled to order one: f/30 Hz, φ̄ and ᾱ in rad, χ and β in units of 10°
    scale = np.array([30.0, 1.0, 1.0, 10.0, 10.0])
    x0 = np.array([args.start[0], math.radians(args.start[1]), math.radians(args.start[2]),
                   args.start[3], args.start[4]]) / scale
    lo = np.array([10.0, math.radians(-90.0), math.radians(30.0), rng["body_angle_deg"][0],
                   rng["stroke_plane_deg"][0]]) / scale
    hi = np.array([45.0, math.radians(60.0), math.radians(120.0), rng["body_angle_deg"][1],
                   rng["stroke_plane_deg"][1]]) / scale
    t0, log = time.time(), []

    def residual(x: np.ndarray) -> np.ndarray:
        f, phi, alpha, chi, beta = x * scale
        kin = kinematics_preset(SPEED, model.geometry.planform.r2,
                                overrides={"body_angle_deg": chi, "stroke_plane_deg": beta})
        r = _averaged_residual(model, kin, aero, SPEED, 40, 1)(np.array([f, phi, alpha]))
        log.append([f, math.degrees(phi), math.degrees(alpha), chi, beta, *r.tolist()])
        print(f"{time.time() - t0:6.0f} s f {f:.3f} phi {math.degrees(phi):.3f} alpha "
              f"{math.degrees(alpha):.3f} chi {chi:.3f} beta {beta:.3f} -> r "
              f"{np.round(r, 5).tolist()}", flush=True)
        return r

    sol = least_squares(residual, np.clip(x0, lo, hi), bounds=(lo, hi), method="trf",
                        diff_step=1e-4, max_nfev=args.max_nfev, xtol=1e-10, ftol=1e-10)
    f, phi, alpha, chi, beta = sol.x * scale
    out = {"hinge_x_from_nose_over_L": args.hinge_x, "ranges": rng, "status": sol.status,
           "message": sol.message, "nfev": sol.nfev, "seconds": time.time() - t0,
           "x": {"f_hz": f, "phi_mean_deg": math.degrees(phi),
                 "alpha_mean_deg": math.degrees(alpha), "body_angle_deg": chi,
                 "stroke_plane_deg": beta},
           "residual": sol.fun.tolist(), "active_bounds": sol.active_mask.tolist(),
           "evaluations": log}
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps({k: v for k, v in out.items() if k != "evaluations"}, indent=1))


def periodic(model, path: str) -> None:
    """The UVLM periodic trim with the (χ, β) of the run in ``path``, from its averaged trim."""
    with open(path) as fh:
        run = json.load(fh)
    x = run["x"]
    kin = kinematics_preset(SPEED, model.geometry.planform.r2, overrides={
        "body_angle_deg": x["body_angle_deg"], "stroke_plane_deg": x["stroke_plane_deg"]})
    p = np.array([x["f_hz"], math.radians(x["phi_mean_deg"]), math.radians(x["alpha_mean_deg"])])
    start = TrimResult(SPEED, "uvlm", "averaged", x["f_hz"], x["phi_mean_deg"],
                       x["alpha_mean_deg"], BodyState.longitudinal(SPEED, 0.0, 0.0,
                                                                   kin.body_angle),
                       float(np.max(np.abs(run["residual"]))), True, 0, with_trim(kin, p),
                       n_steps=40)
    t0 = time.time()
    tr = trim_numeric(model, SPEED, "uvlm", method="periodic", initial=start, n_steps=40,
                      progress=lambda line: print(f"{time.time() - t0:6.0f} s {line}",
                                                  flush=True))
    run["periodic"] = tr.to_dict() | {"seconds": time.time() - t0}
    with open(path, "w") as fh:
        json.dump(run, fh, indent=1)
    print(f"periodic trim: converged {tr.converged}, residual {tr.residual:.3g}, f "
          f"{tr.frequency_hz:.4f} Hz, phi {tr.phi_mean_deg:.4f}, alpha {tr.alpha_mean_deg:.4f},"
          f" x0 {tr.x0.to_dict()}, {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
