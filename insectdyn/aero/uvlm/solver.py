"""The time-marching UVLM (:class:`UVLMSolver`, steps 1-5 of :mod:`insectdyn.aero.uvlm`), its
influence-matrix assembly and the shedding-rule measure."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from insectdyn.aero import kernels
from insectdyn.aero.lattice import Lattice
from insectdyn.aero.uvlm.loads import _make_loads, _surface_loads
from insectdyn.aero.uvlm.options import UVLMOptions
from insectdyn.aero.uvlm.results import UVLMLoads
from insectdyn.aero.uvlm.surfaces import Pose, _as_pose, _as_vector, _check_lattices, _Surface
from insectdyn.aero.uvlm.wake import (
    Sheets,
    _induced,
    _pack,
    _pack_vertices,
    _velocity,
    _wing_sheets,
)
from insectdyn.errors import ParameterError, StepRejected
from insectdyn.vector import cross3

__all__ = ["UVLMSolver"]

_SOLVE_RESIDUAL_TOL = 1e-8


class UVLMSolver:
    """Stateful UVLM time marching of one or several rigid lattices (:mod:`insectdyn.aero.uvlm`).

    Args:
        lattices: the lifting surfaces, each in its own local frame.
        options: :class:`UVLMOptions` (defaults if None).
        symmetry: add the mirror image in the inertial plane y = 0 of every lattice and wake
            (a half model; the freestream must then have no y component).
    """

    def __init__(self, lattices: Sequence[Lattice], options: UVLMOptions | None = None,
                 symmetry: bool = False):
        self.lattices = _check_lattices(lattices)
        self.options = options if options is not None else UVLMOptions()
        if not isinstance(self.options, UVLMOptions):
            raise ParameterError("options must be a UVLMOptions")
        self.symmetry = bool(symmetry)
        self._surf = [_Surface(lat, self.options) for lat in self.lattices]
        self._offsets = np.cumsum([0] + [s.n for s in self._surf])
        self._lu = None
        if len(self._surf) == 1 and not self.symmetry:
            self._lu = kernels.lu_factor(self._surf[0].a_own)
        self.n_steps_taken = 0
        self.time: float | None = None
        self._freestream_prev = np.zeros(3)
        self._soa_convect: Sheets | None = None
        self._u_ref = 0.0

    # --------------------------------------------------------------- public helpers
    @property
    def pressure_jump(self) -> list[np.ndarray]:
        """Latest pressure jump per lattice (nc, ns), lower minus upper (Pa)."""
        return [s.pressure_jump.copy() for s in self._surf]

    @property
    def circulation(self) -> list[np.ndarray]:
        """Latest ring circulations per lattice (nc, ns)."""
        return [s.gamma.copy() for s in self._surf]

    def panel_vertices(self) -> list[np.ndarray]:
        """Inertial panel corners per lattice, (nc*ns, 4, 3) ordered LE-inner, LE-outer,
        TE-outer, TE-inner."""
        out = []
        for s in self._surf:
            c = s.lattice.corners
            if self.time is not None:
                c = c @ s.R.T + s.p
            quad = np.stack([c[:-1, :-1], c[:-1, 1:], c[1:, 1:], c[1:, :-1]], axis=2)
            out.append(quad.reshape(-1, 4, 3))
        return out

    def wake_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Net wake segments of all (real) wakes: ((M, 2, 3), circulation (M,))."""
        if self.time is None:
            return np.zeros((0, 2, 3)), np.zeros(0)
        soa = _pack(self._surf, "wake", self.time, self.options, False)
        seg = np.stack([soa[0:3].T, soa[3:6].T], axis=1)
        return np.ascontiguousarray(seg), soa[6] * (4.0 * np.pi)

    def wake_size(self) -> int:
        """Number of wake rings of all lattices."""
        return int(sum(s.n_rows * s.ns for s in self._surf))

    # --------------------------------------------------------------- stepping
    def step(self, t: float, poses: Sequence[Pose], dt: float,
             freestream: np.ndarray = np.zeros(3)) -> UVLMLoads:  # noqa: B008
        """Advance to time ``t`` (previous level ``t - dt``) with the lattices at ``poses``.

        ``freestream`` is the air velocity far away (inertial).  Returns the loads at ``t``.
        """
        n = self.n_steps_taken
        t, dt = float(t), float(dt)
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0):
            raise ParameterError(f"step {n}: t and dt must be finite with dt > 0, got {t}, {dt}")
        if self.time is not None and abs((t - self.time) - dt) > 1e-6 * dt:
            raise ParameterError(
                f"step {n}: t - t_previous = {t - self.time:.9g} s must equal dt = {dt:.9g} s"
            )
        if len(poses) != len(self._surf):
            raise ParameterError(
                f"step {n}: poses must have one entry per lattice ({len(self._surf)}), "
                f"got {len(poses)}"
            )
        vinf = _as_vector(freestream, f"step {n}: freestream")
        if self.symmetry and abs(vinf[1]) > 1e-12 * max(1.0, float(np.linalg.norm(vinf))):
            raise ParameterError(
                f"step {n}: freestream[1] must be 0 with symmetry=True, got {vinf[1]:.6g}"
            )
        poses = [_as_pose(ps, k, n, t) for k, ps in enumerate(poses)]
        self._check_shedding(poses, dt, vinf, n, t)
        if self.time is not None:
            self._convect(dt, n, t)
        f_shed = self.options.shed_offset_fraction
        for s, pose in zip(self._surf, poses, strict=True):
            s.place(pose, f_shed * (vinf - s.te_velocity(pose)) * dt)
            s.shed(t)
            s.truncate(t, self.options.wake_max_age)
        wake_sheets = _wing_sheets(self._surf, ("wake",), t, self.options, self.symmetry)
        colloc = [s.colloc for s in self._surf]
        u_wake = _induced(colloc, wake_sheets)
        self._solve(vinf, u_wake, n, t)
        bound_sheets = _wing_sheets(self._surf, ("bound",), t, self.options, self.symmetry)
        u_ind = None  # the leg forces need the velocity at the legs instead
        if self.options.load_method == "bernoulli":
            u_ind = u_wake + _induced(colloc, bound_sheets)
        loads = self._loads(t, dt, vinf, u_ind, (bound_sheets, wake_sheets))
        # State for the convection of the next step (velocity field at this time level).
        if self.options.free_wake:
            self._soa_convect = _pack_vertices(
                self._surf, ("wake", "bound"), t, self.options, self.symmetry, convect=True
            )
        self._freestream_prev = vinf
        # Running maximum: a wing momentarily at rest (stroke reversal) is no reference.
        self._u_ref = max(
            [self._u_ref]
            + [float(np.linalg.norm(vinf - s.v_colloc, axis=1).max()) for s in self._surf]
        )
        for s in self._surf:
            s.gamma_prev = s.gamma.copy()
        self.time = t
        self.n_steps_taken = n + 1
        return loads

    def _check_shedding(self, poses: list[Pose], dt: float, vinf: np.ndarray, n: int,
                        t: float) -> None:
        ratio, k = _shed_ratio(self._surf, poses, dt, vinf,
                               None if self.time is None else [(s.R, s.p) for s in self._surf])
        if ratio > self.options.max_shed_ratio:
            raise StepRejected(_too_long_step(ratio, k, n, t, dt, self.options))

    def _convect(self, dt: float, n: int, t: float) -> None:
        """Move all wake vertices over dt with the velocity of the previous level (Euler)."""
        surf = [s for s in self._surf if s.has_wake]
        pts = np.concatenate([s.wake_vertex_rows().reshape(-1, 3) for s in surf])
        if self.options.free_wake:
            u = _velocity(pts, self._soa_convect) + self._freestream_prev
            u += self._extra_convection(pts)
            speed = np.linalg.norm(u, axis=1)
            limit = self.options.max_induced_speed_ratio * max(self._u_ref, 1e-12)
            bad = ~np.isfinite(speed) | (speed > limit)
            if np.any(bad):
                self._blowup(int(np.argmax(bad)), surf, u, limit, n, t)
        else:
            u = self._freestream_prev + np.asarray(self.options.prescribed_wake_velocity)
            u = np.broadcast_to(u, pts.shape)
        pts = self._constrain_wake(pts + dt * u, t)
        k = 0
        for s in surf:
            m = (s.n_rows + 1) * (s.ns + 1)
            s.wake_verts[: s.n_rows + 1] = pts[k : k + m].reshape(s.n_rows + 1, s.ns + 1, 3)
            k += m

    def _extra_convection(self, pts: np.ndarray) -> np.ndarray:
        """Velocity (P, 3) of other elements (a body) at wake vertices, previous level; a hook
        for coupled models (none here)."""
        return np.zeros_like(pts)

    def _constrain_wake(self, pts: np.ndarray, t: float) -> np.ndarray:
        """Convected wake vertices at ``t``, corrected by a coupled model (e.g. pushed out of a
        body); a hook, the identity here."""
        return pts

    def _blowup(self, idx: int, surf: list[_Surface], u: np.ndarray, limit: float, n: int,
                t: float) -> None:
        k = 0
        for s in surf:
            m = (s.n_rows + 1) * (s.ns + 1)
            if idx < k + m:
                row, col = divmod(idx - k, s.ns + 1)
                lat = self._surf.index(s)
                raise StepRejected(
                    f"step {n} (t = {t:.6g} s): wake blow-up at lattice {lat}, wake vertex row "
                    f"{row}, column {col}: induced speed {np.linalg.norm(u[idx]):.3g} m/s "
                    f"(non-finite or above {limit:.3g} m/s = max_induced_speed_ratio x the "
                    f"fastest panel speed)"
                )
            k += m

    def _rhs(self, vinf: np.ndarray, u_wake: np.ndarray) -> np.ndarray:
        """No-penetration right-hand side: −(V∞ + u_wake − v_panel)·n at every collocation
        point, lattice after lattice."""
        rhs = []
        k = 0
        for s in self._surf:
            rel = vinf + u_wake[k : k + s.n] - s.v_colloc
            rhs.append(-np.einsum("ij,ij->i", rel, s.normals))
            k += s.n
        return np.concatenate(rhs)

    def _solve(self, vinf: np.ndarray, u_wake: np.ndarray, n: int, t: float) -> None:
        b = self._rhs(vinf, u_wake)
        if self._lu is not None:
            gam, a = self._solve_single(b)
            res = kernels.residual(a, gam, b)
        else:
            gam, res = kernels.solve_dense(self._full_matrix(), b)
        if not (np.all(np.isfinite(gam)) and res <= _SOLVE_RESIDUAL_TOL):
            raise StepRejected(
                f"step {n} (t = {t:.6g} s): circulation solve failed, relative residual "
                f"{res:.3g} (allowed {_SOLVE_RESIDUAL_TOL})"
            )
        for s, lo in zip(self._surf, self._offsets[:-1], strict=True):
            s.gamma = gam[lo : lo + s.n].reshape(s.nc, s.ns)

    def _solve_single(self, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One lattice: reuse the LU of the rigid-lattice matrix ``A0``.  Only the ns columns of
        the trailing-edge rings change (their trailing leg is the moving shedding line), so
        ``A = A0 + D E^T`` with ``E`` selecting those columns and the Woodbury identity gives
        ``A^-1 b = y - Z (I + E^T Z)^-1 E^T y``, ``y = A0^-1 b``, ``Z = A0^-1 D``."""
        s = self._surf[0]
        lu, piv = self._lu
        y = kernels.lu_solve(lu, piv, b[:, None])[:, 0]
        if s.a_te is None:
            return y, s.a_own
        d = np.ascontiguousarray(s.a_te - s.a_own[:, s.te_cols])
        z = kernels.lu_solve(lu, piv, d)
        small = np.eye(s.ns) + z[s.te_cols]
        w, _ = kernels.solve_dense(small, np.ascontiguousarray(y[s.te_cols]))
        return y - np.einsum("ij,j->i", z, w), s.own_matrix()

    def _full_matrix(self) -> np.ndarray:
        """Influence matrix of all lattices (cached own blocks, rebuilt cross/image blocks)."""
        return _assemble(self._surf, self._offsets, self.symmetry, own_cached=True)

    def _loads(self, t: float, dt: float, vinf: np.ndarray, u_ind: np.ndarray | None,
               sheets: Sequence[Sequence[Sheets]]) -> UVLMLoads:
        dgdt = [(s.gamma - s.gamma_prev) / dt for s in self._surf]
        forces, moments, pj = _surface_loads(self._surf, sheets, vinf, u_ind, dgdt, self.options)
        for s, dp in zip(self._surf, pj, strict=True):
            s.pressure_jump = dp.copy()
        return _make_loads(t, self._surf, forces, moments, pj)

def _assemble(surfaces: Sequence[_Surface], offsets: np.ndarray, symmetry: bool,
              own_cached: bool) -> np.ndarray:
    ntot = int(offsets[-1])
    a = np.empty((ntot, ntot))
    for i, si in enumerate(surfaces):
        ri = slice(offsets[i], offsets[i + 1])
        for j, sj in enumerate(surfaces):
            rj = slice(offsets[j], offsets[j + 1])
            if i == j and own_cached:
                a[ri, rj] = si.own_matrix()
            else:
                core = sj.cores(at_wake=False, foreign=i != j)[0]
                a[ri, rj] = kernels.ring_influence_matrix(
                    si.colloc, si.normals, sj.rings, sj.sign, core, False, sj.scully,
                )
            if symmetry:
                a[ri, rj] += kernels.ring_influence_matrix(
                    si.colloc, si.normals, sj.rings, sj.sign,
                    sj.cores(at_wake=False, foreign=True)[0], True,
                    sj.scully,
                )
    return a


def _too_long_step(ratio: float, k: int, n: int, t: float, dt: float,
                   options: UVLMOptions) -> str:
    """Message of a step that breaks the upper bound of the shedding rule."""
    return (
        f"dt: step {n} (t = {t:.6g} s): the trailing edge of lattice {k} moves "
        f"{ratio:.3g} mean panel chords relative to the air in one step; allowed "
        f"[{options.min_shed_ratio}, {options.max_shed_ratio}] "
        f"(dt <= {dt * options.max_shed_ratio / ratio:.3g} s)"
    )


def _shed_ratio(surfaces, poses, dt, vinf, prev) -> tuple[float, int]:
    """Largest trailing-edge displacement per step relative to the air, in mean panel chords
    (and the lattice where it occurs).  ``prev`` = previous (R, p) per lattice, or None to use
    the pose velocities."""
    best, where = 0.0, 0
    for k, (s, pose) in enumerate(zip(surfaces, poses, strict=True)):
        R, p, omega, v = pose
        x = s.te_points(R, p)
        if prev is None:
            d = (v + cross3(omega, x - p) - vinf) * dt
        else:
            d = x - s.te_points(*prev[k]) - vinf * dt
        r = float(np.linalg.norm(d, axis=1).max()) / s.panel_chord
        if r > best:
            best, where = r, k
    return best, where
