"""Wingbeat (cycle) averages with any aerodynamic model: the tethered mean wrench and the
reference scales of a trimmed wingbeat (the paper's eq. 17)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from insectdyn.aero.base import AeroModel
from insectdyn.dynamics.multibody import full_state
from insectdyn.dynamics.state import PlanarState, to_ground
from insectdyn.flight.modes import ReferenceScales
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import InsectModel


def reference_scales(model: InsectModel, kin: WingKinematics) -> ReferenceScales:
    """Eq. 17 scales of a trimmed wingbeat; I_y is the cycle-averaged pitch inertia of the whole
    insect (body and wings) about the body origin (the paper's I_bd leaves out the wings, which add
    a few per cent here)."""
    pf = model.geometry.planform
    m = model.pin_model
    d = m.createData()
    Iy = []
    for tau in np.arange(32) / 32:
        q, _, _ = full_state(model, pin.neutral(m)[:7], np.zeros(6), kin.evaluate(tau * kin.period))
        pin.crba(m, d, q)
        Iy.append(d.Ycrb[1].inertia[1, 1])
    return ReferenceScales.from_wing(kin.frequency_hz, kin.sweep_amplitude, pf.r2, 2 * pf.area,
                                     pf.mean_chord, model.params.air_density, model.mass,
                                     float(np.mean(Iy)), model.params.gravity)


def flight_mechanics_wrench(psi, F_b, M_b, xp: Any = np):
    """(X, Z, M) in ground-aligned flight-mechanics axes (x forward, z down) from a body-frame
    force and moment of a body at attitude ψ (``docs/conventions.md``)."""
    Fx, Fz = to_ground(F_b[0], F_b[2], psi, xp)
    return Fx, -Fz, -M_b[1]  # rotation about y leaves the y component unchanged


@dataclass(frozen=True)
class DevelopedWake:
    """A stateful model's state after ``k0`` time steps of a base tethered run (its wake), with
    the body origin's position there (G frame): a perturbed run restarted from it continues the
    base run's wake instead of building its own from rest (:func:`develop_wake`)."""

    state: dict
    k0: int
    position: np.ndarray


def _tethered_mean(model: InsectModel, kin: WingKinematics, aero: AeroModel,
                   vel_g: np.ndarray, quat: np.ndarray, v_base: np.ndarray, n_steps: int,
                   n_cycles: int, start: DevelopedWake | None = None,
                   keep: int | None = None) -> tuple[np.ndarray, DevelopedWake | None]:
    """The time loop of the tethered runs: the body translates at ``vel_g`` (3, G) with the
    attitude ``quat`` held and body velocity ``v_base`` (6); the wrench mean (body frame, about
    the body origin) of the last of ``n_cycles`` wingbeats after ``start`` (or after rest), and
    the :class:`DevelopedWake` after ``keep`` steps when asked."""
    m = model.pin_model
    d = m.createData()
    dt = kin.period / n_steps
    if start is None:
        aero.reset(dt)
        k0, p0 = 0, np.zeros(3)
    else:
        aero.restore(start.state)
        k0, p0 = start.k0, start.position
    total = np.zeros(6)
    kept = None
    n_total = n_steps * n_cycles
    for k in range(k0, k0 + n_total):
        t = k * dt
        q, v, qdd = full_state(model, np.r_[p0 + vel_g * (t - k0 * dt), quat], v_base,
                               kin.evaluate(t))
        if aero.stateful:
            aero.commit(t, q, v)  # advance the wake to t, then read its loads
        w = aero.wrenches(t, q, v, np.r_[np.zeros(6), qdd], d)
        if k >= k0 + n_total - n_steps:
            pin.forwardKinematics(m, d, q)
            for jid in range(1, m.njoints):  # joint 1: a body load (identity placement)
                if np.any(w[jid]):
                    total += d.oMi[1].actInv(d.oMi[jid]).act(pin.Force(w[jid])).vector
        if keep is not None and k == k0 + keep - 1:
            kept = DevelopedWake(aero.snapshot(), k + 1, p0 + vel_g * ((k + 1 - k0) * dt))
    return total / n_steps, kept


def tethered_average(model: InsectModel, kin: WingKinematics, aero: AeroModel,
                     vel_g: np.ndarray, omega_y: float, psi: float, n_steps: int = 80,
                     n_cycles: int = 1, start: DevelopedWake | None = None) -> np.ndarray:
    """Wingbeat-mean aerodynamic wrench (6, body frame, about the body origin) with the body
    moving at ground velocity (v_x, v_z) = ``vel_g``, pitch rate ``omega_y`` and fixed attitude ψ;
    the mean of the last of ``n_cycles`` wingbeats (several for a model with a wake), counted
    from rest or from ``start`` (a developed wake, :func:`develop_wake`)."""
    x = PlanarState.from_ground_velocity(vel_g[0], vel_g[1], omega_y, psi).body_state()
    return _tethered_mean(model, kin, aero, np.array([vel_g[0], 0.0, vel_g[1]]), x.q_base[3:],
                          x.v_base, n_steps, n_cycles, start)[0]


def _motion_6dof(vel_g, omega_b, quat) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    quat = np.asarray(quat, float) / np.linalg.norm(quat)
    R = pin.Quaternion(quat).toRotationMatrix()
    vel_g = np.asarray(vel_g, float)
    return vel_g, quat, np.r_[R.T @ vel_g, np.asarray(omega_b, float)]


def tethered_average_6dof(model: InsectModel, kin: WingKinematics, aero: AeroModel,
                          vel_g: np.ndarray, omega_b: np.ndarray, quat: np.ndarray,
                          n_steps: int = 80, n_cycles: int = 1,
                          start: DevelopedWake | None = None) -> np.ndarray:
    """Wingbeat-mean aerodynamic wrench (6, body frame, about the body origin) with the body
    translating at the constant ground velocity ``vel_g`` (3, G axes), rotating at the constant
    body-local rate ``omega_b`` (3) with its attitude held at ``quat`` (xyzw): the
    three-dimensional form of :func:`tethered_average` (the cycle-average linearisation of
    :mod:`insectdyn.flight.lateral`); the mean of the last of ``n_cycles`` wingbeats, from rest
    or from ``start``."""
    return _tethered_mean(model, kin, aero, *_motion_6dof(vel_g, omega_b, quat), n_steps,
                          n_cycles, start)[0]


def develop_wake(model: InsectModel, kin: WingKinematics, aero: AeroModel,
                 vel_g: np.ndarray, omega_b: np.ndarray, quat: np.ndarray, n_steps: int,
                 n_cycles: int) -> tuple[np.ndarray, DevelopedWake]:
    """The base tethered run of :func:`tethered_average_6dof` over ``n_cycles`` + 1 wingbeats
    from rest: the mean of its last wingbeat and the wake after ``n_cycles`` (the start of
    that last wingbeat), from which each perturbed run repeats only the last wingbeat."""
    return _tethered_mean(model, kin, aero, *_motion_6dof(vel_g, omega_b, quat), n_steps,
                          n_cycles + 1, keep=n_steps * n_cycles)
