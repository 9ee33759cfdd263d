"""The lifting surfaces of the UVLM: per-lattice geometry at the current pose, the
trailing-edge rows, the wake storage and the choice of vortex cores (:meth:`_Surface.cores`);
plus the checks of poses, vectors and lattices given to the solver."""

from __future__ import annotations

import numpy as np

from insectdyn.aero import kernels
from insectdyn.aero.lattice import Lattice
from insectdyn.aero.uvlm.options import UVLMOptions
from insectdyn.errors import ParameterError
from insectdyn.validation import require_finite_array
from insectdyn.vector import cross3

#: (R local->inertial (3,3), origin p (3,), angular velocity omega (3,), origin velocity v (3,)),
#: all in the inertial frame.
Pose = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

_ROTATION_TOL = 1e-8


class _Surface:
    """Per-lattice precomputed local geometry, current inertial geometry and wake storage."""

    def __init__(self, lattice: Lattice, options: UVLMOptions):
        lat = lattice
        self.lattice = lat
        self.nc, self.ns = lat.nc, lat.ns
        self.n = lat.n_panels
        self.sign = float(lat.orientation)
        self.scully = options.core_profile == "scully"
        c = lat.corners
        a, b, d, e = c[:-1, :-1], c[:-1, 1:], c[1:, :-1], c[1:, 1:]
        chord_vec = 0.5 * ((d + e) - (a + b))  # leading -> trailing edge
        span_vec = 0.5 * ((b + e) - (a + d))  # j increasing
        dc = np.linalg.norm(chord_vec, axis=-1)
        db = np.linalg.norm(span_vec, axis=-1)
        flat = lambda x: np.ascontiguousarray(x.reshape(self.n, -1))  # noqa: E731
        self.loc_colloc = flat(lat.collocation)
        self.loc_normals = flat(lat.normals)
        self.loc_tau_i = flat(chord_vec / dc[..., None])
        self.loc_tau_j = flat(span_vec / db[..., None])
        rv = lat.ring_vertices
        self.loc_bound_mid = flat(0.5 * (rv[:-1, :-1] + rv[:-1, 1:]))  # bound-vortex midpoints
        self.loc_rings = np.ascontiguousarray(rv)
        self.loc_te = np.ascontiguousarray(c[-1])
        self.te_cols = (self.nc - 1) * self.ns + np.arange(self.ns)
        self.dc = dc.ravel()
        self.db = db.ravel()
        self.area = lat.areas.ravel().copy()
        le_vec = c[0, 1:] - c[0, :-1]
        le_len = np.linalg.norm(le_vec, axis=-1)
        # In-plane direction of the leading-edge suction: normal to the leading edge, forward.
        sd = np.cross(lat.normals[0], le_vec / le_len[:, None])
        sd *= -np.sign(np.einsum("ij,ij->i", sd, chord_vec[0]))[:, None]
        self.loc_suction_dir = np.ascontiguousarray(sd / np.linalg.norm(sd, axis=1)[:, None])
        self.loc_le_mid = np.ascontiguousarray(0.5 * (c[0, 1:] + c[0, :-1]))
        # Leading-edge suction per strip: rho Gamma_0^2 l_LE^2 / (4 S_0) (see _panel_loads).
        self.lev_coeff = 0.25 * le_len**2 / lat.areas[0]
        cp = lat.mean_panel_chord
        self.core0_sq = (options.wake_core_fraction * cp) ** 2
        self.bound_core_sq = (options.bound_core_fraction * cp) ** 2
        self.cross_core_sq = max((options.cross_core_fraction * cp) ** 2, self.bound_core_sq)
        self.panel_chord = cp
        self.smooth_sq = (options.wake_smoothing_fraction * lat.area / lat.span_length) ** 2
        # Own influence matrix in local coordinates (invariant under rigid motion).
        self.a_own = kernels.ring_influence_matrix(
            self.loc_colloc, self.loc_normals, self.loc_rings, self.sign, self.bound_core_sq,
            False, self.scully,
        )
        # Wake storage, newest row first: vertex rows (cap+1, ns+1, 3), rings (cap, ns).
        cap = 64
        self.wake_verts = np.zeros((cap + 1, self.ns + 1, 3))
        self.wake_gamma = np.zeros((cap, self.ns))
        self.wake_birth = np.zeros(cap + 1)
        self.n_rows = 0
        self.has_wake = False
        self.gamma = np.zeros((self.nc, self.ns))
        self.gamma_prev = np.zeros((self.nc, self.ns))
        self.pressure_jump = np.zeros((self.nc, self.ns))

    # --------------------------------------------------------------- pose
    def place(self, pose: Pose, shed_offset: np.ndarray | None = None) -> None:
        """Inertial geometry at ``pose`` (R, p, omega, v).

        ``shed_offset`` (3,) or (ns+1, 3), inertial: the shedding line (the trailing leg of the
        trailing-edge rings) is put at ``trailing edge + shed_offset``; None keeps the
        lattice's quarter-panel position (steady solutions).
        """
        R, p, omega, v = pose
        self.R, self.p, self.omega, self.v = R, p, omega, v
        self.colloc = self.loc_colloc @ R.T + p
        self.normals = self.loc_normals @ R.T
        self.tau_i = self.loc_tau_i @ R.T
        self.tau_j = self.loc_tau_j @ R.T
        self.bound_mid = self.loc_bound_mid @ R.T + p
        self.suction_dir = self.loc_suction_dir @ R.T
        self.le_mid = self.loc_le_mid @ R.T + p
        self.rings = np.ascontiguousarray(self.loc_rings @ R.T + p)
        self.v_colloc = v + cross3(omega, self.colloc - p)
        self.a_te = None
        if shed_offset is not None:
            self.rings[-1] = self.te_points(R, p) + shed_offset
            shed_local = (self.rings[-1] - p) @ R
            grid = np.ascontiguousarray(np.stack([self.loc_rings[-2], shed_local]))
            # Own influence of the trailing-edge rings with the moved trailing leg (local frame).
            self.a_te = kernels.ring_influence_matrix(
                self.loc_colloc, self.loc_normals, grid, self.sign, self.bound_core_sq, False,
                self.scully,
            )

    # --------------------------------------------------------------- vortex cores
    def cores(self, at_wake: bool, foreign: bool) -> tuple[float, float]:
        """Squared core radii of this surface's vortex legs as seen from a set of points: the
        core of the bound legs and of the first wake row (the wake's older legs grow from
        ``core0_sq``, :mod:`insectdyn.aero.uvlm`), and a floor for every leg.

        ``at_wake``: the points are wake vertices (the wake's convection): both legs get the
        wake's initial core and the floor is Krasny's smoothing length; otherwise
        (collocation points, influence matrix) the negligible bound core and no floor.
        ``foreign``: the points belong to another lattice or see this one through the mirror:
        both are raised to the cross core (``UVLMOptions.cross_core_fraction``).
        """
        first = self.core0_sq if at_wake else self.bound_core_sq
        floor = self.smooth_sq if at_wake else 0.0
        if foreign:
            first, floor = max(first, self.cross_core_sq), max(floor, self.cross_core_sq)
        return first, floor

    def te_points(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Trailing-edge corner points at pose (R, p)."""
        return self.loc_te @ R.T + p

    def te_velocity(self, pose: Pose) -> np.ndarray:
        """Velocity (ns+1, 3) of the trailing-edge corners."""
        R, p, omega, v = pose
        return v + cross3(omega, self.te_points(R, p) - p)

    def own_matrix(self) -> np.ndarray:
        """Own influence matrix with the current trailing-edge rings."""
        if self.a_te is None:
            return self.a_own
        a = self.a_own.copy()
        a[:, self.te_cols] = self.a_te
        return a

    # --------------------------------------------------------------- wake
    def _grow(self) -> None:
        cap = self.wake_gamma.shape[0] * 2
        verts = np.zeros((cap + 1, self.ns + 1, 3))
        gam = np.zeros((cap, self.ns))
        birth = np.zeros(cap + 1)
        r = self.n_rows
        verts[: r + 1] = self.wake_verts[: r + 1]
        gam[:r] = self.wake_gamma[:r]
        birth[: r + 1] = self.wake_birth[: r + 1]
        self.wake_verts, self.wake_gamma, self.wake_birth = verts, gam, birth

    def shed(self, t: float) -> None:
        """New wake row at the shedding line with the previous trailing-edge circulation."""
        if self.has_wake:
            if self.n_rows + 1 >= self.wake_gamma.shape[0]:
                self._grow()
            r = self.n_rows
            self.wake_verts[1 : r + 2] = self.wake_verts[: r + 1].copy()
            self.wake_gamma[1 : r + 1] = self.wake_gamma[:r].copy()
            self.wake_birth[1 : r + 2] = self.wake_birth[: r + 1].copy()
            self.wake_gamma[0] = self.gamma_prev[-1]
            self.n_rows = r + 1
        self.wake_verts[0] = self.rings[-1]
        self.wake_birth[0] = t
        self.has_wake = True

    def truncate(self, t: float, max_age: float | None) -> None:
        """Drop rings whose downstream (older) row is older than ``max_age``."""
        if max_age is None or self.n_rows == 0:
            return
        ages = t - self.wake_birth[1 : self.n_rows + 1]
        keep = int(np.count_nonzero(ages <= max_age * (1.0 + 1e-9)))
        self.n_rows = keep

    def wake_vertex_rows(self) -> np.ndarray:
        """Current wake vertices (n_rows+1, ns+1, 3) (a view)."""
        return self.wake_verts[: self.n_rows + 1]


def _as_pose(pose, k: int, step: int, t: float) -> Pose:
    where = f"step {step} (t = {t:.6g} s): poses[{k}]"
    try:
        R, p, omega, v = pose
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{where} must be a tuple (R, p, omega, v)") from exc
    out = []
    for name, val, shape in (("R", R, (3, 3)), ("p", p, (3,)), ("omega", omega, (3,)),
                             ("v", v, (3,))):
        a = np.asarray(val, dtype=np.float64)
        if a.shape != shape:
            raise ParameterError(f"{where}.{name} must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"{where}.{name} is not finite: {a.tolist()}")
        out.append(np.ascontiguousarray(a))
    R = out[0]
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > _ROTATION_TOL or np.linalg.det(R) <= 0:
        raise ParameterError(
            f"{where}.R must be a rotation matrix (|R^T R - I| = {err:.3g}, allowed "
            f"<= {_ROTATION_TOL}; det > 0)"
        )
    return tuple(out)  # type: ignore[return-value]


def _as_vector(val, name: str) -> np.ndarray:
    return require_finite_array(name, val, (3,))


def _check_lattices(lattices) -> list[Lattice]:
    if isinstance(lattices, Lattice):
        lattices = [lattices]
    lattices = list(lattices)
    if not lattices or not all(isinstance(x, Lattice) for x in lattices):
        raise ParameterError("lattices must be a non-empty list of Lattice")
    return lattices
