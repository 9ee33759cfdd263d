"""The `uvlm` periodic-orbit branch in flight speed, by pseudo-arclength continuation (issue 13's
"every speed trimmed", the 4 m/s trim that does not exist; a measurement, not a product path).

x = (f, φ̄, ᾱ, v_x0, v_z0, ω_y0, ψ₀, u): the periodic trim's seven unknowns and the speed u;
F(x) = 0 the study's periodic residual (:func:`insectdyn.flight.trim_numeric._periodic_residual`,
one warm-up wingbeat, default 4×8 half model, 40 steps) at speed u in the default preset's
kinematics at u. From the periodic trim at ``--from`` (the study's own start), each step
predicts along the unit tangent of the solution curve (the null vector of the 7×8 Jacobian,
forward differences, scaled variables) and corrects by Newton on F = 0 and the arclength
condition t·(x − x_pred) = 0 (Keller 1977; Allgower & Georg, *Introduction to Numerical
Continuation Methods*, 2003, ch. 2). A fold of the branch shows as du/ds changing sign.

Measured (24 Dec 2026, from 2 m/s, 16 steps, 603 residual evaluations, 236 s on an idle 2-core
machine; results/uvlm_branch.json): the branch through the study's 2 m/s orbit rises to
u_max ≈ 3.40 m/s (f ≈ 25.2 Hz, φ̄ ≈ −43.2°) and turns back; on its way back it passes 3 m/s at
the study's own 3 m/s orbit (a trial run had a point at 3.006 m/s: 28.10 Hz, −45.03°, 65.09°;
the study's 28.13, −45.05, 65.08). So at 3 m/s the equations have two periodic orbits on this
branch (the other about 20.2 Hz, −38.9°, 69.5°), at 4 m/s none on it (docs/validation.md,
"One branch, folding at 3.4 m/s").

Usage (repository root):
    .venv/bin/python benchmarks/uvlm_branch.py [--from 2] [--steps 16] [--no-record]
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import time
from pathlib import Path

import numpy as np

from insectdyn.aero.base import resolve_aero
from insectdyn.errors import InsectdynError
from insectdyn.flight.averaging import reference_scales
from insectdyn.flight.results import with_trim
from insectdyn.flight.trim import trim
from insectdyn.flight.trim_numeric import _periodic_residual
from insectdyn.kinematics.presets import kinematics_preset
from insectdyn.model.urdf import load_model

RESULTS = Path(__file__).parent / "results" / "uvlm_branch.json"
N_STEPS = 40
# typical sizes of f (Hz), φ̄, ᾱ (rad), v_x0, v_z0 (m/s), ω_y0 (rad/s), ψ₀ (rad), u (m/s)
SCALES = np.array([20.0, 1.0, 1.0, 4.0, 4.0, 20.0, 1.0, 1.0])
TOL = 1e-7  # the study's trim tolerance (max |F|)


class Branch:
    """F(x), its Jacobian in the scaled variables x / SCALES, and the evaluation count."""

    def __init__(self) -> None:
        self.model = load_model()
        self.aero = resolve_aero("uvlm", self.model)
        self.evaluations = 0

    def residual(self, x: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        z, u = x[:7], float(x[7])
        kin = with_trim(kinematics_preset(u, self.model.geometry.planform.r2), z[:3])
        U = reference_scales(self.model, kin).U
        return _periodic_residual(self.model, kin, self.aero, u, U, N_STEPS, 1)(z)

    def jacobian(self, x: np.ndarray, f0: np.ndarray) -> np.ndarray:
        cols = []
        for i, s in enumerate(SCALES):
            e = np.zeros(8)
            e[i] = 1e-5 * s
            cols.append((self.residual(x + e) - f0) / 1e-5)
        return np.array(cols).T


def tangent(J: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit null vector of J (7×8), oriented along ``previous`` (else with u increasing)."""
    t = np.linalg.svd(J)[2][-1]
    ref = previous if previous is not None else np.eye(8)[7]
    return t if t @ ref > 0 else -t


def correct(branch: Branch, xp: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                     int] | None:
    """Newton on (F, t·(x − x_pred)) from the prediction; None if it fails in 6 iterations
    or leaves the physical range (a trial wingbeat the solver rejects)."""
    x = xp.copy()
    try:
        for it in range(6):
            f = branch.residual(x)
            if np.abs(f).max() < TOL:
                return x, f, it
            J = branch.jacobian(x, f)
            d = np.linalg.solve(np.vstack([J, t]), -np.r_[f, t @ ((x - xp) / SCALES)])
            x = x + d * SCALES
    except InsectdynError:
        return None
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--from", dest="start", type=float, default=2.0, help="start speed, m/s")
    ap.add_argument("--steps", type=int, default=16)
    ap.add_argument("--no-record", action="store_true")
    args = ap.parse_args()
    branch = Branch()
    tic = time.perf_counter()
    tr = trim(branch.model, args.start, aero="uvlm", n_steps=N_STEPS)
    if not tr.converged:
        raise SystemExit(f"no periodic trim at {args.start:g} m/s to start from ({tr.failure})")
    x = np.r_[np.array(tr.unknowns, float), args.start]
    f = branch.residual(x)
    t = tangent(branch.jacobian(x, f), None)
    rows, ds = [], 0.15
    for _ in range(args.steps):
        got = correct(branch, x + ds * t * SCALES, t)
        if got is None:
            ds /= 2
            if ds < 0.02:
                break
            continue
        x, f, iterations = got
        t_new = tangent(branch.jacobian(x, f), t)
        fold = bool(np.sign(t_new[7]) != np.sign(t[7]))
        t = t_new
        row = {"speed": float(x[7]), "frequency_hz": float(x[0]),
               "phi_mean_deg": math.degrees(x[1]), "alpha_mean_deg": math.degrees(x[2]),
               "residual": float(np.abs(f).max()), "du_ds": float(t[7]), "fold": fold,
               "evaluations": branch.evaluations}
        rows.append(row)
        print(f"u {row['speed']:.4f} m/s  f {row['frequency_hz']:.3f} Hz  φ̄ "
              f"{row['phi_mean_deg']:.2f}°  ᾱ {row['alpha_mean_deg']:.2f}°  |F| "
              f"{row['residual']:.1e}  du/ds {row['du_ds']:+.3f}{'  FOLD' if fold else ''}",
              flush=True)
        if iterations <= 2:
            ds = min(1.5 * ds, 0.3)
        if x[7] < args.start - 0.5:
            break
    wall = time.perf_counter() - tic
    print(f"{branch.evaluations} residual evaluations, {wall:.0f} s")
    if not args.no_record:
        RESULTS.write_text(json.dumps({
            "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "from_speed": args.start, "n_steps": N_STEPS, "lattice": "default 4x8 half",
            "start_trim": {"frequency_hz": tr.frequency_hz, "phi_mean_deg": tr.phi_mean_deg,
                           "alpha_mean_deg": tr.alpha_mean_deg},
            "branch": rows, "evaluations": branch.evaluations, "wall_s": round(wall, 1)},
            indent=1))


if __name__ == "__main__":
    main()
