"""The UVLM behind the aerodynamic interface: ``aero="uvlm"``.

Each wing link carries a vortex-ring lattice of the model's planform in its link frame (x toward
the leading edge, y spanwise, z normal), so a lattice's pose is the wing joint's placement and its
loads, taken about the lattice origin (the hinge), are the joint's wrench. The wake lives in the
ground frame with the air at rest there and is carried from step to step and wingbeat to
wingbeat; :meth:`UVLMAero.commit` advances it once per accepted time step and
:meth:`UVLMAero.wrenches` returns the loads extrapolated linearly in time from the last two
committed levels (an explicit, second-order coupling of the body's time integration; holding the
latest loads instead was first order and visibly so: the pitch rate after one free wingbeat at
2 m/s moved by 7, 2 and 1.6 rad/s between 20, 40, 80 and 160 steps, against 0.9, 0.5 and 0.4
rad/s with the extrapolation, a spread that the UVLM's own time discretisation then dominates).

For symmetric flight the default half model uses the left wing and its mirror image in the
symmetry plane (:class:`~insectdyn.aero.uvlm.UVLMSolver` ``symmetry=True``), which the UVLM tests
show equals the explicit pair; the right wing's wrench is the mirror of the left's (force
reflected, moment reflected and negated, being an axial vector). The body must then stay in the
plane y = 0 with no roll or yaw; otherwise a :class:`ParameterError` asks for ``half_model=False``.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pinocchio as pin

from insectdyn.aero.base import AeroModel
from insectdyn.aero.frame import AeroFrame
from insectdyn.aero.lattice import Lattice
from insectdyn.aero.uvlm import UVLMLoads, UVLMOptions, UVLMSolver
from insectdyn.errors import ParameterError, StepRejected
from insectdyn.model.urdf import SIDES, InsectModel
from insectdyn.validation import require_int_range

_MIRROR = np.diag([1.0, -1.0, 1.0])
_PLANE_TOL = 1e-9  # m and rad: how far from the symmetry plane the half model tolerates
# m, and m/s or rad/s: a body farther than this from the start, or faster, has run away (a
# wingbeat covers < 0.2 m at the study's speeds; the trial points that met the plane check had
# gone 1.2e9 m, or 424 m at 7.7e6 m/s, where the mirrored wings' roundoff had grown to 9e-9)
_DIVERGED = 1e3


class UVLMAero(AeroModel):
    """Extended UVLM wings (no body aerodynamics yet); ``aero="uvlm"``.

    Args:
        nc, ns: chordwise and spanwise panels per wing.
        options: :class:`UVLMOptions` (default: the extended UVLM of the paper, i.e. with the
            leading-edge suction analogy, ρ from the parameter file, and a cross core of one
            panel chord between a wing and its image or the other wing, see :meth:`bind`).
        half_model: left wing plus its mirror image (symmetric flight only).
        record_frames: :func:`insectdyn.simulate` keeps :meth:`frame` (panels, pressure jumps
            and wake segments) at every accepted time (for the viewer).
    """

    name = "uvlm"
    label = "UVLM"
    stateful = True
    # the wingbeat-mean lift at 40 steps is ~2 % above its 120-step value, converging at first
    # order (docs/validation/uvlm.md sec. 7)
    default_steps_per_wingbeat = 40

    def __init__(self, nc: int = 4, ns: int = 8, options: UVLMOptions | None = None,
                 half_model: bool = True, record_frames: bool = False):
        super().__init__()
        self.nc, self.ns = require_int_range("nc", nc, 1, 200), require_int_range("ns", ns, 1, 200)
        self._options = options
        self.half_model = bool(half_model)
        self.record_frames = bool(record_frames)
        self.solver: UVLMSolver | None = None
        self.dt_first = 1e-4
        self._loads: UVLMLoads | None = None
        self._wrench: np.ndarray | None = None
        self._wrench_prev: np.ndarray | None = None
        self._t_last: float | None = None
        self._t_prev: float | None = None
        self._data: pin.Data | None = None

    def bind(self, model: InsectModel) -> UVLMAero:
        super().bind(model)
        pf = model.geometry.planform
        keep = pf.chord > 0  # a lattice needs a positive chord: a pointed tip station is
        # dropped (for the hawkmoth the last 0.013 R, 0.3 % of the area)
        self.left = Lattice.from_planform(pf.y[keep], pf.x_le[keep], pf.x_te[keep], self.nc,
                                          self.ns)
        self.lattices = [self.left] if self.half_model else [self.left, self.left.mirrored()]
        # the paper's extended UVLM: leading-edge suction turned normal (Polhamus analogy).
        # assumed: cross_core_fraction 1.0. The rigid wing's root lobe passes through the
        # symmetry plane (through the body and the other wing) around the dorsal reversal,
        # by up to 5.3 mm at the 2 m/s UVLM trim. The lattice cannot represent
        # interpenetrating wings: seen without a core, the image made the circulation spike
        # and the wingbeat means jump between step sizes (-17 % lift, -38 % thrust at 60
        # steps per wingbeat against 40 and 80); with a core of 0.5 panel chords they still
        # jumped at 4 m/s and 160 steps; with 1.0 they converge smoothly in the step at 2 and
        # 4 m/s (docs/validation/uvlm.md, sec. 7).
        opts = self._options or UVLMOptions(lev_suction=True, cross_core_fraction=1.0)
        if self._options is None:
            opts = replace(opts, rho=model.params.air_density)
        self.options = opts
        self._data = model.pin_model.createData()
        self.reset()
        return self

    def reset(self, dt: float | None = None) -> None:
        if self.model is None:
            return
        self.solver = self._make_solver()
        self._loads, self._wrench, self._t_last = None, None, None
        self._wrench_prev: np.ndarray | None = None
        self._t_prev: float | None = None
        if dt is not None:
            self.dt_first = float(dt)

    def _make_solver(self) -> UVLMSolver:
        """A fresh solver for a run (a hook for coupled models)."""
        return UVLMSolver(self.lattices, self.options, symmetry=self.half_model)

    def _poses(self, q: np.ndarray, v: np.ndarray):
        m, d = self.model.pin_model, self._data
        pin.forwardKinematics(m, d, q, v)
        poses = []
        sides = ("left",) if self.half_model else SIDES
        for side in sides:
            jid = self.model.wing_joint_id[(side, "rotation")]
            M = d.oMi[jid]
            vel = pin.getVelocity(m, d, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            poses.append((M.rotation.copy(), M.translation.copy(), vel.angular.copy(),
                          vel.linear.copy()))
        return poses

    def _check_plane(self, q: np.ndarray, v: np.ndarray) -> None:
        far, fast = np.max(np.abs(q[:3])), np.max(np.abs(v[:6]))
        finite = np.all(np.isfinite(q[:7])) and np.all(np.isfinite(v[:6]))
        if not finite or max(far, fast) > _DIVERGED:
            # a trial point of a solver whose free flight ran away: the rounding of a huge
            # position or speed is no symmetry breaking, and the point is a bad one, not bad
            # input
            raise StepRejected(f"uvlm: the body's free flight diverged (position {far:.3g} m, "
                               f"velocity {fast:.3g} m/s or rad/s)")
        R = pin.Quaternion(q[3:7]).toRotationMatrix()
        off = max(abs(q[1]), abs(R[1, 0]), abs(R[1, 2]), abs(R[0, 1]), abs(R[2, 1]))
        if off > _PLANE_TOL:
            raise ParameterError(f"uvlm half model: the body left the symmetry plane (offset "
                                 f"{off:.3g} > {_PLANE_TOL}); use UVLMAero(half_model=False)")

    def commit(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        if self.half_model:
            self._check_plane(q, v)
        dt = self.dt_first if self._t_last is None else t - self._t_last
        loads = self.solver.step(t, self._poses(q, v), dt)
        self._t_prev, self._wrench_prev = self._t_last, self._wrench
        self._t_last, self._loads = t, loads
        self._wrench = self._joint_wrenches(loads)

    def _joint_wrenches(self, loads: UVLMLoads) -> np.ndarray:
        m, d = self.model.pin_model, self._data
        out = np.zeros((m.njoints, 6))
        f_l, m_l = loads.force[0], loads.moment[0]
        per_side = {"left": (f_l, m_l)}
        if self.half_model:
            per_side["right"] = (_MIRROR @ f_l, -_MIRROR @ m_l)
        else:
            per_side["right"] = (loads.force[1], loads.moment[1])
        for side, (f, mo) in per_side.items():
            jid = self.model.wing_joint_id[(side, "rotation")]
            R = d.oMi[jid].rotation
            out[jid, :3], out[jid, 3:] = R.T @ f, R.T @ mo
        return out

    def wrenches(self, t, q, v, a, data) -> np.ndarray:
        if self._wrench is None:
            raise ParameterError("uvlm: wrenches requested before the first commit "
                                 "(call reset() and commit(t0, q, v) first)")
        if self._wrench_prev is None or t <= self._t_last:
            return self._wrench
        # linear extrapolation from the last two levels: second-order coupling in Δt
        slope = (self._wrench - self._wrench_prev) / (self._t_last - self._t_prev)
        return self._wrench + (t - self._t_last) * slope

    _STATE = ("solver", "dt_first", "_loads", "_wrench", "_wrench_prev", "_t_last", "_t_prev")

    def _shared(self) -> list:
        """Objects a snapshot refers to but does not copy (immutable after bind)."""
        return list(self.lattices)

    def snapshot(self) -> dict:
        """A copy of the wake and solver state and of the last two committed load levels."""
        return copy.deepcopy({k: getattr(self, k) for k in self._STATE},
                             {id(o): o for o in self._shared()})

    def restore(self, state: dict) -> None:
        fresh = copy.deepcopy(state, {id(o): o for o in self._shared()})
        for k in self._STATE:
            setattr(self, k, fresh[k])

    def frame(self) -> AeroFrame:
        """Scene layers of the latest level: panels and Δp per wing, wake segments and Γ."""
        panels = self.solver.panel_vertices()
        dp = [p.ravel() for p in self.solver.pressure_jump]
        if self.half_model:
            panels = panels + [panels[0] * np.array([1.0, -1.0, 1.0])]
            dp = dp + [dp[0].copy()]
        seg, gamma = self.solver.wake_segments()
        if self.half_model and len(seg):
            # the image of a filament, drawn with its ends swapped, has the same circulation
            image = (seg * np.array([1.0, -1.0, 1.0]))[:, ::-1]
            seg, gamma = np.concatenate([seg, image]), np.concatenate([gamma, gamma])
        return AeroFrame(t=self._t_last, wing_panels=panels, wing_pressure=dp,
                         wake_segments=seg, wake_gamma=gamma)
