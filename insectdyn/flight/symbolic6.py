"""The insect's full three-dimensional flight as CasADi functions (six degrees of freedom).

The extension of :mod:`insectdyn.flight.symbolic` (planar state, symmetric wings) to a body
free in SE(3) and wings driven side by side. The state, in Pinocchio's conventions (body frame
x forward, y left, z up; ``docs/conventions.md``), is ``s = (quat xyzw, v_b, ω_b)`` (10): the
position is left out because no aerodynamic model here depends on it (a free stream with no
ground or wind), so the map is the same at every position.

The kinematic controls are per side, ``P = (f, φ̄_L, ᾱ_L, a_L, φ̄_R, ᾱ_R, a_R)``
(:data:`CONTROL_NAMES`): the frequency, and for each wing the mean sweep φ̄, the mean rotation
ᾱ and a factor ``a`` on the sweep harmonics (the stroke amplitude relative to the trim's, 1 at
trim). :func:`per_side_kinematics` builds the same thing as a numeric
:class:`~insectdyn.kinematics.wing.WingKinematics` for the numpy path.

Attitude: the quaternion is integrated with q̇ = ½ q ⊗ (ω_b, 0) by the same classical RK4 in
phase τ as the planar map (the planar map integrates the one angle ψ); the rotation matrix of
the normalised quaternion drives the tree, so the drift of the norm over a wingbeat (O(dt⁵) per
step) does not enter the dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from insectdyn.aero.base import AeroModel
from insectdyn.dynamics.casadi_twin import CasadiTree, quat_to_matrix
from insectdyn.errors import ParameterError
from insectdyn.flight.symbolic import body_wrench_terms, phase_march, rk4_phase_step
from insectdyn.kinematics.wing import SIDES, WingKinematics
from insectdyn.model.urdf import InsectModel

CONTROL_NAMES = ("f", "phi_mean_L", "alpha_mean_L", "amp_L", "phi_mean_R", "alpha_mean_R",
                 "amp_R")
"""Per-side kinematic parameters P of the six-degree-of-freedom map (rad for the angles)."""

_OFFSET = {"left": 1, "right": 4}


def trim_controls(kin: WingKinematics) -> np.ndarray:
    """P at the kinematics ``kin`` (both sides as ``kin`` has them, amplitude factors 1)."""
    return np.array([kin.frequency_hz, kin.side("left").sweep.mean,
                     kin.side("left").rotation.mean, 1.0, kin.side("right").sweep.mean,
                     kin.side("right").rotation.mean, 1.0])


def per_side_kinematics(kin: WingKinematics, P: np.ndarray) -> WingKinematics:
    """The numeric kinematics of the controls P (see the module docstring)."""
    P = np.asarray(P, float)
    if P.shape != (7,):
        raise ParameterError(f"P: {P.shape} entries, need 7 ({', '.join(CONTROL_NAMES)})")
    sides = {}
    for side in SIDES:
        sk = kin.side(side)
        o = _OFFSET[side]
        sweep = replace(sk.sweep, mean=float(P[o]), cos=tuple(P[o + 2] * c for c in sk.sweep.cos),
                        sin=tuple(P[o + 2] * s for s in sk.sweep.sin))
        sides[side] = replace(sk, sweep=sweep, rotation=replace(sk.rotation, mean=float(P[o + 1])))
    return replace(kin, frequency_hz=float(P[0]), left=sides["left"], right=sides["right"])


def side_motion(model: InsectModel, kin: WingKinematics, t, P):
    """Wing joint angles, rates and accelerations (CasADi, model order) at time t for P."""
    f = P[0]
    omega = 2 * math.pi * f
    phase = omega * t
    nj = model.pin_model.nv - 6
    qj, vj, aj = [0] * nj, [0] * nj, [0] * nj
    for side in SIDES:
        sk = kin.side(side)
        o = _OFFSET[side]
        q0, qd0, qdd0 = sk.sweep.evaluate(phase, omega, ca, mean=0.0)
        vals = {"sweep": (P[o] + P[o + 2] * q0, P[o + 2] * qd0, P[o + 2] * qdd0),
                "deviation": sk.deviation.evaluate(phase, omega, ca),
                "rotation": sk.rotation.evaluate(phase, omega, ca, mean=P[o + 1]),
                "stroke_plane": (kin.stroke_plane_angle + kin.body_angle, 0.0, 0.0)}
        for angle, (a, b, c) in vals.items():
            iv = model.wing_v_index[(side, angle)] - 6
            qj[iv], vj[iv], aj[iv] = a, b, c
    return ca.vertcat(*qj), ca.vertcat(*vj), ca.vertcat(*aj)


def quat_rate(quat, omega_b):
    """q̇ = ½ q ⊗ (ω_b, 0) for q = (x, y, z, w) and the body-local angular velocity ω_b."""
    qv, qw = quat[0:3], quat[3]
    return ca.vertcat(0.5 * (qw * omega_b + ca.cross(qv, omega_b)), -0.5 * ca.dot(qv, omega_b))


@dataclass
class WingbeatMap6:
    """CasADi functions of one wingbeat in six degrees of freedom.

    - ``rhs(s, tau, P) -> ds/dt`` with s = (quat, v_b, ω_b);
    - ``wingbeat(s0, P) -> s(T)`` (RK4 in phase, ``n_steps`` steps);
    - ``tethered(vel_g, omega_b, quat, P) -> mean body-frame aero wrench`` (6, about the body
      origin) over one wingbeat, the body translating at the constant ground velocity
      ``vel_g`` (3, G axes) and rotating at the constant body-local rate ``omega_b`` with its
      attitude held at ``quat`` (the cycle-average linearisation, :mod:`insectdyn.flight.lateral`).
    """

    n_steps: int
    rhs: ca.Function
    wingbeat: ca.Function
    tethered: ca.Function


def _full_q(model, quat, qj):
    return ca.vertcat(0, 0, 0, quat / ca.norm_2(quat), qj)


def build_wingbeat_map6(model: InsectModel, kinematics: WingKinematics, aero: AeroModel | None,
                        n_steps: int = 80, gravity: bool = True) -> WingbeatMap6:
    """The CasADi functions of one wingbeat; ``aero`` must have a CasADi form (or be None)."""
    if aero is not None and not aero.has_casadi_form:
        raise ParameterError(f"aero: {aero.name!r} has no CasADi form (has_casadi_form False)")
    tree = CasadiTree(model.pin_model)
    M_A = aero.added_mass_b() if aero is not None else None
    s = ca.SX.sym("s", 10)
    tau = ca.SX.sym("tau")
    P = ca.SX.sym("P", 7)
    qj, vj, aj = side_motion(model, kinematics, tau / P[0], P)
    q = _full_q(model, s[0:4], qj)
    v = ca.vertcat(s[4:10], vj)
    fext, _ = body_wrench_terms(model, tree, aero, q, v, aj)
    tau0 = tree.rnea(q, v, ca.vertcat(ca.DM.zeros(6), aj), fext, gravity)
    M_bb = tree.base_inertia(q)
    a_b = -ca.solve(M_bb if M_A is None else M_bb + ca.DM(M_A), tau0[0:6])
    rhs = ca.Function("rhs6", [s, tau, P], [ca.vertcat(quat_rate(s[0:4], s[7:10]), a_b)])

    step = rk4_phase_step("step6", lambda xx, tt: rhs(xx, tt, P) / P[0], ca.SX.sym("x", 10),
                          tau, P, n_steps)
    s0, Pm = ca.MX.sym("s0", 10), ca.MX.sym("P", 7)
    wingbeat = ca.Function("wingbeat6", [s0, Pm], [phase_march(step, s0, Pm, n_steps)])
    return WingbeatMap6(n_steps, rhs, wingbeat, _tethered6(model, kinematics, tree, aero, n_steps))


def _tethered6(model, kinematics, tree, aero, n_steps) -> ca.Function:
    vel_g, omega_b, quat = ca.SX.sym("vel_g", 3), ca.SX.sym("omega_b", 3), ca.SX.sym("quat", 4)
    P, tau = ca.SX.sym("P", 7), ca.SX.sym("tau")
    qj, vj, aj = side_motion(model, kinematics, tau / P[0], P)
    R = _rotation(quat)
    v = ca.vertcat(R.T @ vel_g, omega_b, vj)
    _, body = body_wrench_terms(model, tree, aero, _full_q(model, quat, qj), v, aj)
    inst = ca.Function("inst6", [vel_g, omega_b, quat, P, tau], [body])
    vg, om, qt, Pm = ca.MX.sym("vg", 3), ca.MX.sym("om", 3), ca.MX.sym("qt", 4), ca.MX.sym("P", 7)
    # rectangle rule on a periodic integrand: spectrally accurate (as the planar map)
    b = inst.map(n_steps)(ca.repmat(vg, 1, n_steps), ca.repmat(om, 1, n_steps),
                          ca.repmat(qt, 1, n_steps), ca.repmat(Pm, 1, n_steps),
                          ca.DM(np.arange(n_steps) / n_steps).T)
    return ca.Function("tethered6", [vg, om, qt, Pm], [ca.sum2(b) / n_steps])


def _rotation(quat):
    return quat_to_matrix(quat / ca.norm_2(quat))
