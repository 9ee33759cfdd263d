"""Coupled time marching: free body, prescribed wings, optional aerodynamics.

:func:`simulate` integrates the body on SE(3) (RKMK4, fixed step or adaptive) with the hybrid
dynamics of :mod:`insectdyn.dynamics.multibody`. Stateful aerodynamic models (a wake) see one
wrench evaluation per stage at the current wake and advance their wake once per accepted step.
A model with ``record_frames`` set has its :meth:`~insectdyn.aero.base.AeroModel.frame` kept at
every accepted time (``Trajectory.aero_frames``, for the viewer).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.aero.frame import AeroFrame
from insectdyn.dynamics.integrators import integrate_adaptive, integrate_fixed
from insectdyn.dynamics.multibody import base_inertia, gravity_model, hybrid_dynamics, wing_arrays
from insectdyn.dynamics.state import BodyState
from insectdyn.errors import ParameterError
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import SIDES, InsectModel


@dataclass
class Trajectory:
    """A simulated flight, in Pinocchio's conventions.

    ``q`` (N, nq) and ``v`` (N, nv) are full configurations and velocities (free-flyer first);
    ``wrenches`` (N, njoints, 6) the external (aerodynamic) wrenches in joint-local frames;
    ``joint_torques`` (N, nv-6) the torques that drive the prescribed wing joints;
    ``wing_power`` (N, 2) the mechanical power Σ τ q̇ of the left and right wing joints.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    wrenches: np.ndarray
    joint_torques: np.ndarray
    wing_power: np.ndarray
    aero: str = "none"
    meta: dict = field(default_factory=dict)
    aero_frames: list[AeroFrame] | None = None  # per-time scene layers (record_frames)

    def body_state(self, k: int = -1) -> BodyState:
        return BodyState(self.q[k, :7], self.v[k, :6])

    def flight_mechanics(self) -> dict[str, np.ndarray]:
        """u, w, q, Θ, x, z over time (see :mod:`insectdyn.dynamics.state`)."""
        rows = [self.body_state(k).flight_mechanics() for k in range(len(self.t))]
        return {key: np.array([r[key] for r in rows]) for key in rows[0]}

    def to_dict(self) -> dict:
        return {"t": self.t.tolist(), "q": self.q.tolist(), "v": self.v.tolist(),
                "wrenches": self.wrenches.tolist(), "joint_torques": self.joint_torques.tolist(),
                "wing_power": self.wing_power.tolist(), "aero": self.aero, "meta": self.meta}

    def save(self, path: str | Path) -> Path:
        """Write as ``.npz`` (arrays) or ``.json``."""
        path = Path(path)
        if path.suffix == ".json":
            path.write_text(json.dumps(self.to_dict()))
        else:
            np.savez_compressed(path, t=self.t, q=self.q, v=self.v, wrenches=self.wrenches,
                                joint_torques=self.joint_torques, wing_power=self.wing_power,
                                aero=self.aero, meta=json.dumps(self.meta))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        path = Path(path)
        if not path.is_file():
            raise ParameterError(f"trajectory file {path}: not found")
        if path.suffix == ".json":
            d = json.loads(path.read_text())
            arrays = {k: np.asarray(d[k]) for k in ("t", "q", "v", "wrenches", "joint_torques",
                                                    "wing_power")}
            return cls(**arrays, aero=d.get("aero", "none"), meta=d.get("meta", {}))
        with np.load(path, allow_pickle=False) as z:
            return cls(t=z["t"], q=z["q"], v=z["v"], wrenches=z["wrenches"],
                       joint_torques=z["joint_torques"], wing_power=z["wing_power"],
                       aero=str(z["aero"]), meta=json.loads(str(z["meta"])))


class _Stepper:
    """Right-hand side of the body's equations for one run (model, data, aero bound)."""

    def __init__(self, model: InsectModel, kinematics: WingKinematics, aero: AeroModel | None,
                 gravity: bool | float):
        self.model = model
        self.kin = kinematics
        self.aero = aero
        self.pin_model = gravity_model(model.pin_model, gravity, model.params.gravity)
        self.data = self.pin_model.createData()
        self.added_mass = None if aero is None else aero.added_mass_b()
        # the latest evaluation at each time: a step's first stage is at an accepted state, so
        # the record (_record) takes its torques from there instead of evaluating again
        self.latest: dict[float, tuple] = {}
        # the wings at the latest few times: an RK4 step evaluates 3 times in 4 stages and a
        # commit, and the wings and the base inertia depend on the time alone
        self._wings: dict[float, tuple] = {}

    def _wings_at(self, t: float, q_base: np.ndarray) -> tuple:
        """(q_j, v_j, q̈_j, base inertia) at ``t`` (:func:`wing_arrays`, :func:`base_inertia`)."""
        hit = self._wings.get(t)
        if hit is None:
            qj, vj, aj = wing_arrays(self.model, self.kin.evaluate(t))
            inertia = base_inertia(self.pin_model, self.data, np.concatenate([q_base, qj]),
                                   self.added_mass)
            if len(self._wings) >= 8:
                self._wings.pop(next(iter(self._wings)))
            hit = self._wings[t] = (qj, vj, aj, inertia)
        return hit

    def state(self, t: float, q_base: np.ndarray, v_base: np.ndarray):
        """Full q, v and the wing accelerations at ``t`` (:func:`full_state`)."""
        qj, vj, aj, _ = self._wings_at(t, q_base)
        return np.concatenate([q_base, qj]), np.concatenate([v_base, vj]), aj

    def torques(self, t: float, q: np.ndarray, v: np.ndarray, qdd: np.ndarray,
                wrenches: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """:func:`hybrid_dynamics` at ``t`` with the base inertia of that time."""
        inertia = self._wings_at(t, q[:7])[3]
        return hybrid_dynamics(self.pin_model, self.data, q, v, qdd, wrenches, inertia=inertia)

    def evaluate(self, t: float, q_base: np.ndarray, v_base: np.ndarray):
        q, v, qdd = self.state(t, q_base, v_base)
        wrenches = None
        if self.aero is not None:
            a = np.concatenate([np.zeros(6), qdd])
            wrenches = self.aero.wrenches(t, q, v, a, self.data)
        a_b, tau = self.torques(t, q, v, qdd, wrenches)
        self.latest[t] = (q_base, v_base, q, v, a_b, tau, wrenches)
        return q, v, a_b, tau, wrenches

    def evaluated(self, t: float, q_base: np.ndarray, v_base: np.ndarray, wrenches=None):
        """:meth:`evaluate`'s (q, v, tau, wrenches) at this time and body state (and these
        wrenches, if given) if it was the latest evaluation at ``t``, else None."""
        hit = self.latest.get(t)
        if hit is None or not (np.array_equal(hit[0], q_base) and np.array_equal(hit[1], v_base)):
            return None
        if wrenches is not None and not (hit[6] is not None and np.array_equal(hit[6], wrenches)):
            return None
        return hit[2], hit[3], hit[5], hit[6]

    def accel(self, t: float, q_base: np.ndarray, v_base: np.ndarray) -> np.ndarray:
        return self.evaluate(t, q_base, v_base)[2]


def simulate(model: InsectModel, kinematics: WingKinematics, aero: str | AeroModel | None = None,
             t_end: float | None = None, x0: BodyState | None = None, gravity: bool = True,
             steps_per_cycle: int = 100, method: str = "rk4", rtol: float = 1e-8,
             t0: float = 0.0, continue_aero: bool = False) -> Trajectory:
    """Simulate free flight from ``x0`` (default: at rest, level) at time ``t0`` for ``t_end``
    (default one wingbeat), wings following ``kinematics``.

    ``method="rk4"``: RKMK4 with ``steps_per_cycle`` steps per wingbeat; ``"adaptive"``: RKMK4
    with step-doubling error control to ``rtol`` (stateless aerodynamics only).
    ``continue_aero=True`` keeps the state (wake) of an ``AeroModel`` object from a previous run
    that ended at ``t0`` instead of starting a new one.
    """
    if t_end is None:
        t_end = kinematics.period
    if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"t_end: {t_end!r} must be a positive time in s")
    if not (isinstance(steps_per_cycle, int) and 4 <= steps_per_cycle <= 100000):
        raise ParameterError(f"steps_per_cycle: {steps_per_cycle!r} out of allowed range "
                             "[4, 100000]")
    if method not in ("rk4", "adaptive"):
        raise ParameterError(f"method: {method!r}; allowed: rk4, adaptive")
    x0 = x0 if x0 is not None else BodyState.hover()
    if not isinstance(x0, BodyState):
        raise ParameterError("x0: must be an insectdyn.BodyState (e.g. a TrimResult's x0)")
    aero_model = resolve_aero(aero, model)
    if aero_model is not None and not continue_aero:
        aero_model.reset(kinematics.period / steps_per_cycle)
        if method == "adaptive" and aero_model.stateful:
            raise ParameterError(f"method: 'adaptive' needs a stateless aero model, "
                                 f"{aero_model.name} has a wake; use 'rk4'")
    stepper = _Stepper(model, kinematics, aero_model, gravity)
    committed: list[np.ndarray] = []  # a wake model's wrenches at each accepted time
    frames: list[AeroFrame] = []
    record = aero_model is not None and aero_model.record_frames
    if record and method == "adaptive":
        raise ParameterError("method: 'adaptive' does not record aero frames; use 'rk4'")

    def commit(t, q_b, v_b, advance=True):
        # a model whose frames are recorded is committed too, so that it knows what to draw
        if aero_model is None or not (aero_model.stateful or record):
            return
        q, v, qdd = stepper.state(t, q_b, v_b)
        if advance:
            aero_model.commit(t, q, v)
        if aero_model.stateful:
            committed.append(aero_model.wrenches(t, q, v, np.r_[np.zeros(6), qdd],
                                                 stepper.data).copy())
        if record:
            frames.append(aero_model.frame())

    if method == "rk4":
        n = max(1, round(t_end * kinematics.frequency_hz * steps_per_cycle))
        times = np.linspace(t0, t0 + t_end, n + 1)
        commit(t0, x0.q_base, x0.v_base, advance=not continue_aero)
        qb, vb = integrate_fixed(stepper.accel, x0.q_base, x0.v_base, times, on_step=commit)
    else:
        times, qb, vb = integrate_adaptive(stepper.accel, x0.q_base, x0.v_base, t0, t0 + t_end,
                                           rtol=rtol, dt0=kinematics.period / steps_per_cycle)
    traj = _record(stepper, times, qb, vb, aero_model, committed)
    if record and all(f is not None for f in frames):
        traj.aero_frames = frames
    return traj


def _record(stepper: _Stepper, times, qb, vb, aero_model, committed) -> Trajectory:
    """Full states, wrenches, torques and power at the accepted times. A wake model is not
    re-evaluated (its state has moved on): its committed wrenches are used."""
    model = stepper.model
    nj = model.pin_model.njoints
    qs, vs, ws, taus = [], [], [], []
    for k, (t, q_b, v_b) in enumerate(zip(times, qb, vb, strict=True)):
        w = committed[k] if committed else None
        hit = stepper.evaluated(t, q_b, v_b, w)
        if hit is not None:  # the same numbers, evaluated by the step that started here
            q, v, tau = hit[:3]
            w = hit[3] if w is None else w
        elif committed:
            q, v, qdd = stepper.state(t, q_b, v_b)
            _, tau = stepper.torques(t, q, v, qdd, w)
        else:
            q, v, _, tau, w = stepper.evaluate(t, q_b, v_b)
        qs.append(q)
        vs.append(v)
        taus.append(tau)
        ws.append(np.zeros((nj, 6)) if w is None else w)
    taus_arr, vs_arr = np.array(taus), np.array(vs)
    power = np.zeros((len(times), 2))
    for k, side in enumerate(SIDES):
        for (s, _), iv in model.wing_v_index.items():
            if s == side:
                power[:, k] += taus_arr[:, iv - 6] * vs_arr[:, iv]
    return Trajectory(t=np.asarray(times), q=np.array(qs), v=vs_arr, wrenches=np.array(ws),
                      joint_torques=taus_arr, wing_power=power,
                      aero="none" if aero_model is None else aero_model.name)


def centroidal_momentum(model: InsectModel, traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (N, 3) and centroidal momentum (N, 6: linear, angular about the CoM,
    world-aligned) along a trajectory (Pinocchio ``computeCentroidalMomentum``)."""
    m = model.pin_model
    d = m.createData()
    com, h = [], []
    for q, v in zip(traj.q, traj.v, strict=True):
        hg = pin.computeCentroidalMomentum(m, d, q, v)
        com.append(d.com[0].copy())
        h.append(hg.vector.copy())
    return np.array(com), np.array(h)
