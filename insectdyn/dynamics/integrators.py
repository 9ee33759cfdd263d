"""Time integration of the free body on the Lie group SE(3) × R⁶.

The body pose g ∈ SE(3) moves with its body-local twist ξ (ġ = g ξ^) and ξ̇ = a(t, g, ξ).
:func:`rkmk4_step` is the Runge–Kutta–Munthe-Kaas method of order 4 (Iserles et al. 2000,
Acta Numerica 9, §4): stages are taken as g₀ exp(Θ) with the increment Θ driven by
dexp⁻¹ of −Θ (body-local twist, right trivialisation; truncated after the second bracket,
enough for order 4, which the tests measure),

    Θ̇ = ξ + ½ [Θ, ξ] + (1/12) [Θ, [Θ, ξ]],

with [·,·] the se(3) bracket (Pinocchio's motion cross product). Configurations are
Pinocchio's free-flyer ``(p, quat xyzw)``; the group operations are written out on quaternions
(composing many tiny ``pin.exp6`` steps through ``SE3ToXYZQUAT`` was seen to drift).
:func:`integrate_adaptive` controls the local error by step doubling (Hairer, Nørsett & Wanner
I, §II.4).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from insectdyn.errors import ConvergenceError
from insectdyn.validation import require_range
from insectdyn.vector import cross3

Accel = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def _dexpinv(theta: np.ndarray, xi: np.ndarray) -> np.ndarray:
    T, X = pin.Motion(theta), pin.Motion(xi)
    b1 = T.cross(X)
    b2 = T.cross(b1)
    return xi + 0.5 * b1.vector + b2.vector / 12.0


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions stored xyzw."""
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.concatenate([aw * bv + bw * av + cross3(av, bv), [aw * bw - av @ bv]])


def _quat_rotate(qt: np.ndarray, x: np.ndarray) -> np.ndarray:
    u, w = qt[:3], qt[3]
    return x + 2 * w * cross3(u, x) + 2 * cross3(u, cross3(u, x))


def _exp_se3(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp of a twist (ν, ω): translation V(ω)ν and quaternion (xyzw), with series near 0."""
    nu, om = theta[:3], theta[3:]
    a = float(np.linalg.norm(om))
    if a < 1e-4:  # Taylor series, truncation error < 1e-17 relative
        s_half = 0.5 - a**2 / 48
        c1, c2 = 0.5 - a**2 / 24, 1.0 / 6 - a**2 / 120
        w = 1 - a**2 / 8
    else:
        s_half = np.sin(a / 2) / a
        c1, c2 = (1 - np.cos(a)) / a**2, (a - np.sin(a)) / a**3
        w = np.cos(a / 2)
    quat = np.concatenate([s_half * om, [w]])
    p = nu + c1 * cross3(om, nu) + c2 * cross3(om, cross3(om, nu))
    return p, quat / np.linalg.norm(quat)


def _retract(q0: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """q₀ · exp(Θ) on the free-flyer configuration (p, quat xyzw)."""
    dp, dq = _exp_se3(theta)
    quat = _quat_mul(q0[3:], dq)
    return np.concatenate([q0[:3] + _quat_rotate(q0[3:], dp), quat / np.linalg.norm(quat)])


def rkmk4_step(accel: Accel, t: float, q: np.ndarray, v: np.ndarray,
               dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One RKMK4 step of (q, v) over ``dt``; ``accel(t, q, v)`` returns dv/dt (body-local)."""
    k1 = dt * v
    a1 = dt * accel(t, q, v)
    v2 = v + a1 / 2
    q2 = _retract(q, k1 / 2)
    k2 = dt * _dexpinv(k1 / 2, v2)
    a2 = dt * accel(t + dt / 2, q2, v2)
    v3 = v + a2 / 2
    q3 = _retract(q, k2 / 2)
    k3 = dt * _dexpinv(k2 / 2, v3)
    a3 = dt * accel(t + dt / 2, q3, v3)
    v4 = v + a3
    q4 = _retract(q, k3)
    k4 = dt * _dexpinv(k3, v4)
    a4 = dt * accel(t + dt, q4, v4)
    theta = (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return _retract(q, theta), v + (a1 + 2 * a2 + 2 * a3 + a4) / 6


def _state_error(qa, va, qb, vb, scale_q: float, scale_v: float) -> float:
    dq = pin.log6(pin.XYZQUATToSE3(qa).inverse() * pin.XYZQUATToSE3(qb)).vector
    return float(max(np.max(np.abs(dq)) / scale_q, np.max(np.abs(va - vb)) / scale_v))


def integrate_fixed(accel: Accel, q0: np.ndarray, v0: np.ndarray, times: np.ndarray,
                    on_step: Callable[[float, np.ndarray, np.ndarray], None] | None = None,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """RKMK4 over the grid ``times``; returns q (N, 7), v (N, 6)."""
    qs, vs = [np.asarray(q0, float)], [np.asarray(v0, float)]
    for k in range(len(times) - 1):
        qn, vn = rkmk4_step(accel, times[k], qs[-1], vs[-1], times[k + 1] - times[k])
        _check_finite(qn, vn, times[k + 1])
        qs.append(qn)
        vs.append(vn)
        if on_step is not None:
            on_step(times[k + 1], qn, vn)
    return np.array(qs), np.array(vs)


def integrate_adaptive(accel: Accel, q0: np.ndarray, v0: np.ndarray, t0: float, t_end: float,
                       rtol: float = 1e-8, dt0: float = 1e-4, dt_min: float = 1e-9,
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Adaptive RKMK4 with step-doubling error control; returns t, q, v at the accepted steps.

    The local error of a step is estimated as (y₂ − y₁)/15 between one full step and two half
    steps (Richardson, order 4) and kept below ``rtol`` relative to the state's magnitude.
    """
    require_range("rtol", rtol, 0.0, 1.0, lo_open=True, hi_open=True)
    ts, qs, vs = [t0], [np.asarray(q0, float)], [np.asarray(v0, float)]
    t, q, v, dt = t0, qs[0], vs[0], dt0
    while t < t_end - 1e-15:
        dt = min(dt, t_end - t)
        q1, v1 = rkmk4_step(accel, t, q, v, dt)
        qh, vh = rkmk4_step(accel, t, q, v, dt / 2)
        q2, v2 = rkmk4_step(accel, t + dt / 2, qh, vh, dt / 2)
        scale_q = 1e-3 + np.max(np.abs(q2[:3]))
        scale_v = 1e-3 + np.max(np.abs(v2))
        err = _state_error(q1, v1, q2, v2, scale_q, scale_v) / 15.0
        if err <= rtol:
            t, q, v = t + dt, q2, v2
            _check_finite(q, v, t)
            ts.append(t)
            qs.append(q)
            vs.append(v)
        factor = 0.9 * (rtol / max(err, 1e-300)) ** 0.2
        dt = dt * min(4.0, max(0.2, factor))
        if dt < dt_min:
            raise ConvergenceError(f"adaptive integrator: step {dt:.3g} s below dt_min at "
                                   f"t = {t:.6g} s (local error {err:.3g} > rtol {rtol:.3g})")
    return np.array(ts), np.array(qs), np.array(vs)


def _check_finite(q: np.ndarray, v: np.ndarray, t: float) -> None:
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise ConvergenceError(f"integration diverged: non-finite state at t = {t:.6g} s")
