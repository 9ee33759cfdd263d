"""Speed of the dynamics and the quasi-steady pipeline, as ratios to a baseline of the same run.

Baseline: one Pinocchio ABA call on the hawkmoth tree (timed here, now). Printed: time of one
hybrid-dynamics evaluation, one simulated wingbeat (no aero, QS), averaged and periodic trims per
speed and the whole QS study, each in seconds and as a multiple of the baseline.

Run: .venv/bin/python benchmarks/dynamics_speed.py
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
import pinocchio as pin

import insectdyn
from insectdyn.dynamics.multibody import forces_vector, hybrid_dynamics
from insectdyn.flight import simulate, trim
from insectdyn.study.reproduce import run_study


def best_of(fn, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    moth = insectdyn.load_model()
    m, d = moth.pin_model, moth.pin_model.createData()
    q = pin.neutral(m)
    v = np.random.default_rng(0).normal(size=m.nv)
    f = forces_vector(m, None)
    reps = 2000
    base = best_of(lambda: [pin.aba(m, d, q, v, np.zeros(m.nv), f) for _ in range(reps)]) / reps
    rows = [("pin.aba (baseline)", base)]
    rows.append(
        (
            "hybrid dynamics",
            best_of(lambda: [hybrid_dynamics(m, d, q, v, np.zeros(m.nv - 6)) for _ in range(reps)])
            / reps,
        )
    )
    kin = insectdyn.kinematics_for_speed(2.0, moth)
    x0 = insectdyn.BodyState.longitudinal(2.0, 0.0, 0.0, kin.body_angle)
    rows.append(
        ("wingbeat, no aero, 100 steps", best_of(lambda: simulate(moth, kin, None, x0=x0), 3))
    )
    rows.append(("wingbeat, QS, 100 steps", best_of(lambda: simulate(moth, kin, "qs", x0=x0), 3)))
    for u in (0.0, 4.0):
        rows.append(
            (f"averaged trim {u:g} m/s", best_of(lambda u=u: trim(moth, u, method="averaged"), 2))
        )
        rows.append((f"periodic trim {u:g} m/s", best_of(lambda u=u: trim(moth, u), 2)))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(moth, tmp, progress=False)
        rows.append(("reproduce --aero qs (5 speeds)", time.perf_counter() - t0))
    print(f"{'case':34s} {'seconds':>12s} {'x baseline':>12s}")
    for name, t in rows:
        print(f"{name:34s} {t:12.3e} {t / base:12.1f}")


if __name__ == "__main__":
    main()
