"""Table 1's `uvlm` trims against the lattice and the time step (issue 13: "the resolution and
tolerances of the default run must still give Table 1 converged to 0.05 Hz and 0.1°; show the
convergence study"). A measurement, not a product path.

At each speed the study's periodic trim (default half model, 4 chordwise × 8 spanwise panels a
wing, 40 steps a wingbeat, tolerance 1e-7 of the scaled residual) is solved from its own start;
then the same trim refined in space and time together (6×12 at 60 steps, 8×16 at 80: the
trailing edge's travel per step in panel chords, which the UVLM's shedding rule bounds, stays
that of the default; 8×16 at 40 steps breaks the rule at 2 m/s) and in time alone (4×8 at 60
and 80 steps), each started from the default trim with its Jacobian
(``insectdyn.trim(..., initial=...)``). For each of f, φ̄, ᾱ and each family of three
resolutions h₁ > h₂ > h₃ (h = 1/nc, or 1/N) the observed
order p solves (x₁ − x₂)/(x₂ − x₃) = (h₁ᵖ − h₂ᵖ)/(h₂ᵖ − h₃ᵖ), and x(h) = x∞ + C hᵖ gives the
Richardson estimate x∞ and the default resolution's error x₁ − x∞ (Roache, *Verification and
Validation in Computational Science and Engineering*, 1998, ch. 5); where the differences change
sign or p falls outside [0.5, 6] no order is claimed and the error is bounded by the largest
difference seen. The trim tolerance moves f by about 1e-6 Hz, far below these differences.

Usage (repository root; the speeds can be split over processes, each records its own):
    .venv/bin/python benchmarks/table1_convergence.py [--speeds 0,1,2,3] [--no-record]
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import time
from pathlib import Path

import numpy as np

from insectdyn.aero import model_class
from insectdyn.errors import ConvergenceError
from insectdyn.flight.trim import trim
from insectdyn.model.urdf import load_model

RESULTS = Path(__file__).parent / "results" / "table1_convergence.json"
JOINT = ((4, 8, 40), (6, 12, 60), (8, 16, 80))  # (nc, ns, steps a wingbeat)
STEPS = ((4, 8, 40), (4, 8, 60), (4, 8, 80))
QUANTITIES = ("frequency_hz", "phi_mean_deg", "alpha_mean_deg")
TARGET = {"frequency_hz": 0.05, "phi_mean_deg": 0.1, "alpha_mean_deg": 0.1}  # the issue's


def observed_order(x: list[float], h: list[float]) -> float | None:
    """p of x(h) = x∞ + C hᵖ through three points (bisection on the difference ratio), None
    where the differences change sign or no p in [0.5, 6] fits."""
    d1, d2 = x[0] - x[1], x[1] - x[2]
    if d1 == 0.0 or d2 == 0.0 or np.sign(d1) != np.sign(d2):
        return None
    ratio = d1 / d2

    def g(p: float) -> float:
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - ratio

    lo, hi = 0.5, 6.0
    if g(lo) * g(hi) > 0:
        return None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(lo) * g(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def error_estimate(x: list[float], h: list[float]) -> dict:
    """The default resolution's (x[0]) error: by Richardson where an order is observed, else
    bounded by the largest difference to the finer resolutions."""
    p = observed_order(x, h)
    if p is None:
        return {"order": None, "x_inf": None,
                "error_bound": max(abs(x[0] - x[1]), abs(x[0] - x[2]))}
    c = (x[1] - x[2]) / (h[1] ** p - h[2] ** p)
    x_inf = x[2] - c * h[2] ** p
    return {"order": p, "x_inf": x_inf, "error": x[0] - x_inf}


def trim_row(model, speed: float, nc: int, ns: int, n_steps: int, initial=None) -> dict:
    tic = time.perf_counter()
    aero = model_class("uvlm")(nc=nc, ns=ns).bind(model)
    row = {"lattice": f"{nc}x{ns}", "n_steps": n_steps}
    try:
        tr = trim(model, speed, aero=aero, n_steps=n_steps, initial=initial)
    except ConvergenceError as exc:  # e.g. a start the shedding rule rejects
        row.update(converged=False, error=str(exc),
                   seconds=round(time.perf_counter() - tic, 1))
        return row, None
    row.update(converged=tr.converged, residual=tr.residual, evaluations=tr.iterations,
               seconds=round(time.perf_counter() - tic, 1))
    row.update({q: getattr(tr, q) for q in QUANTITIES})
    return row, tr


def study_speed(model, speed: float) -> dict:
    base_row, base = trim_row(model, speed, *JOINT[0])
    print(f"{speed:g} m/s default: {base_row}", flush=True)
    if base is None or not base.converged:
        return {"default": base_row, "note": "the default trim does not converge"}
    out = {"estimates": {}}
    for family, levels, h in (("joint", JOINT, [1 / nc for nc, _, _ in JOINT]),
                              ("steps", STEPS, [1 / n for _, _, n in STEPS])):
        rows = [base_row]
        for level in levels[1:]:
            row, _ = trim_row(model, speed, *level, base)
            print(f"{speed:g} m/s {row}", flush=True)
            rows.append(row)
        out[family] = rows
        if not all(r["converged"] for r in rows):
            out["estimates"][family] = "a trim did not converge"
            continue
        out["estimates"][family] = {q: error_estimate([r[q] for r in rows], h)
                                    for q in QUANTITIES}
    return out


def print_summary(speed: float, res: dict) -> None:
    est = res.get("estimates", {})
    for family, by_q in est.items():
        if not isinstance(by_q, dict):
            print(f"{speed:g} m/s {family}: {by_q}")
            continue
        parts = []
        for q, e in by_q.items():
            err = e.get("error", e.get("error_bound"))
            tag = f"p={e['order']:.2f}" if e["order"] is not None else "no order, bound"
            ok = "ok" if abs(err) <= TARGET[q] else "NOT within"
            parts.append(f"{q} {err:+.3f} ({tag}, {ok} {TARGET[q]})")
        print(f"{speed:g} m/s {family}: " + "; ".join(parts))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speeds", default="0,1,2,3")
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args(argv)
    model = load_model()
    for speed in (float(s) for s in args.speeds.split(",")):
        tic = time.perf_counter()
        res = study_speed(model, speed)
        res["seconds"] = round(time.perf_counter() - tic, 1)
        res["date"] = dt.datetime.now().isoformat(timespec="seconds")
        print_summary(speed, res)
        if not args.no_record:  # re-read: other processes may record other speeds
            data = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
            data[f"{speed:g} m/s"] = res
            RESULTS.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
