"""Speed of the dynamics and the quasi-steady pipeline, as ratios to a baseline of the same run.

Baseline: one Pinocchio ABA call on the hawkmoth tree (timed here, now). Printed: time of one
hybrid-dynamics evaluation, one simulated wingbeat (no aero, QS), one periodic-trim residual of
the UVLM at the --quick and the default resolution (two wingbeats of free flight from a fresh
wake, 1 m/s: at --quick mostly the time step's Python, the integrator and the flight
dynamics), averaged and periodic trims per speed and the whole QS study, each in seconds and as
a multiple of the baseline.

Run: .venv/bin/python benchmarks/dynamics_speed.py
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
import pinocchio as pin

import insectdyn
from insectdyn.aero.base import resolve_aero
from insectdyn.aero.uvlm_model import UVLMAero
from insectdyn.dynamics.multibody import forces_vector, hybrid_dynamics
from insectdyn.flight import simulate, trim
from insectdyn.flight.averaging import reference_scales
from insectdyn.flight.trim_numeric import _periodic_residual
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
    qs1 = trim(moth, 1.0)
    z = np.concatenate([qs1.parameters, list(qs1.x0.planar_state())])
    for label, lattice, steps in (("--quick, 2 x 4, 16 steps", (2, 4), 16),
                                  ("default, 4 x 8, 40 steps", (4, 8), 40)):
        aero = resolve_aero(UVLMAero(*lattice), moth)
        res = _periodic_residual(moth, qs1.kinematics, aero, 1.0,
                                 reference_scales(moth, qs1.kinematics).U, steps, 1)
        res(z)  # compiles (numba) and warms
        rows.append((f"uvlm trim residual, {label}", best_of(lambda res=res: res(z), 5)))
    for u in (0.0, 4.0):
        rows.append(
            (f"averaged trim {u:g} m/s", best_of(lambda u=u: trim(moth, u, method="averaged"), 2))
        )
        rows.append((f"periodic trim {u:g} m/s", best_of(lambda u=u: trim(moth, u), 2)))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(moth, tmp, progress=False)
        rows.append(("reproduce --aero qs (5 speeds)", time.perf_counter() - t0))
    print(f"{'case':46s} {'seconds':>12s} {'x baseline':>12s}")
    for name, t in rows:
        print(f"{name:46s} {t:12.3e} {t / base:12.1f}")


if __name__ == "__main__":
    main()
