"""Multibody dynamics on Pinocchio: free-floating body, prescribed wing joints.

Hybrid dynamics (Featherstone 2008, §9): the wing joints follow the kinematics, the body is free.
With M = [[M_bb, M_bj], [M_jb, M_jj]] and the unactuated base,

    M_bb a_b + M_bj q̈_j + h_b − J_bᵀ f_ext = 0,

so one RNEA with the base acceleration set to zero gives τ⁰ = M_bj q̈_j + h_b − J_bᵀ f_ext (and
the wing rows), and

    a_b = −M_bb⁻¹ τ⁰_b,        τ_j = τ⁰_j + M_jb a_b,

where M_bb is the composite rigid-body inertia of the whole insect in the body frame. This is
exact: the paper's wing inertial terms a₁, a₂, b₁, b₂ (eqs. 13–14) are all inside τ⁰ and M_bb.
A body added mass M_A (the fluid's −M_A a_b, Kirchhoff's equations,
:mod:`insectdyn.aero.body_loads`) acts on the body alone: a_b = −(M_bb + M_A)⁻¹ τ⁰_b, with the
velocity part of the fluid load inside f_ext on the free-flyer joint. Pinocchio's free-flyer
acceleration is the time derivative of the body-local twist's components, Kirchhoff's V̇.
External wrenches are per joint, in the joint's local frame (Pinocchio's convention), always
``model.njoints`` of them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from insectdyn.errors import ParameterError
from insectdyn.kinematics.wing import WingMotion
from insectdyn.model.urdf import InsectModel


def wing_arrays(model: InsectModel, motion: WingMotion) -> tuple[np.ndarray, ...]:
    """Wing joint angles, rates, accelerations in the Pinocchio model's order (mapped by name)."""
    nj = model.pin_model.nv - 6
    q, qd, qdd = np.zeros(nj), np.zeros(nj), np.zeros(nj)
    for key, iv in model.wing_v_index.items():
        k = iv - 6
        q[k], qd[k], qdd[k] = motion.q[key], motion.qd[key], motion.qdd[key]
    return q, qd, qdd


def full_state(model: InsectModel, q_base: np.ndarray, v_base: np.ndarray,
               motion: WingMotion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full ``q``, ``v`` and wing accelerations ``qdd_j`` from the body state and the wings."""
    qj, vj, aj = wing_arrays(model, motion)
    return np.concatenate([q_base, qj]), np.concatenate([v_base, vj]), aj


def forces_vector(model: pin.Model, wrenches: np.ndarray | None) -> pin.StdVec_Force:
    """Pinocchio external-force vector from an ``(njoints, 6)`` array (local frames)."""
    fext = pin.StdVec_Force()
    if wrenches is None:
        fext.extend([pin.Force.Zero() for _ in range(model.njoints)])
        return fext
    w = np.asarray(wrenches, dtype=float)
    if w.shape != (model.njoints, 6):
        raise ParameterError(f"external wrenches: shape {w.shape}, need ({model.njoints}, 6)")
    if not np.isfinite(w).all():
        bad = int(np.argwhere(~np.isfinite(w))[0, 0])
        raise ParameterError(f"external wrench on joint '{model.names[bad]}' is not finite")
    # one extend of Force(linear, angular) rows: half the time of an append per joint (called
    # at every stage of a time step)
    fext.extend([pin.Force(row) for row in w])
    return fext


def base_inertia(model: pin.Model, data: pin.Data, q: np.ndarray,
                 added_mass: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(M_bb, M_bj) of the module docstring: the composite inertia of the whole insect in the
    body frame (plus ``added_mass``, if given) and the body-wing block of M. Both depend on the
    wing joint angles only, not on the body's pose (Pinocchio's CRBA in the local convention),
    so one evaluation serves every body state at the same wing configuration."""
    pin.crba(model, data, q)  # fills the upper triangle of data.M and data.Ycrb
    M_bb = data.Ycrb[1].matrix() if added_mass is None else data.Ycrb[1].matrix() + added_mass
    return M_bb, data.M[:6, 6:].copy()


def hybrid_dynamics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray,
                    qdd_joints: np.ndarray, wrenches: np.ndarray | None = None,
                    added_mass: np.ndarray | None = None,
                    inertia: tuple[np.ndarray, np.ndarray] | None = None,
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Body acceleration ``a_b`` (6, body-local) and wing joint torques ``τ_j``.

    ``wrenches``: (njoints, 6) external wrenches in joint-local frames (None: none). Gravity is
    ``model.gravity`` (set it to zero to switch gravity off). ``added_mass``: the body's 6×6
    added mass M_A about the body origin in body axes, added to M_bb (module docstring).
    ``inertia``: :func:`base_inertia` at this wing configuration, if already known (then
    ``added_mass`` is in it), else computed here.
    """
    if inertia is not None and added_mass is not None:
        raise ParameterError("hybrid_dynamics: give the added mass to base_inertia (it is in "
                             "the inertia passed), not beside it")
    fext = forces_vector(model, wrenches)
    a = np.concatenate([np.zeros(6), qdd_joints])
    tau0 = pin.rnea(model, data, q, v, a, fext).copy()
    M_bb, M_bj = base_inertia(model, data, q, added_mass) if inertia is None else inertia
    a_b = -np.linalg.solve(M_bb, tau0[:6])
    tau_j = tau0[6:] + M_bj.T @ a_b
    return a_b, tau_j


def gravity_model(model: pin.Model, gravity: bool | np.ndarray, g: float) -> pin.Model:
    """A copy of ``model`` with gravity ``g`` along −z_G (or off / a given vector)."""
    m = model.copy()
    if gravity is False:
        vec = np.zeros(3)
    elif gravity is True:
        vec = np.array([0.0, 0.0, -g])
    else:
        vec = np.asarray(gravity, dtype=float).reshape(3)
    m.gravity = pin.Motion(vec, np.zeros(3))
    return m
