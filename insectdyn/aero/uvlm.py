"""Extended unsteady vortex-lattice method (UVLM) for thin flapping wings.

Paper section 2.2.2: the wings are thin lifting surfaces of vortex rings (the doublet sheet of
the panel method with coincident upper and lower surfaces), their circulation fixed by the
no-penetration condition at the collocation points and the Kutta condition at the trailing edge;
the wakes are vortex-ring sheets with a growing viscous core (Nguyen et al. 2016); an optional
leading-edge suction analogy (Polhamus 1966) models the leading-edge vortex.  The method follows
Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed. (2001), sec. 13.12 (K&P below).

Time marching (in the inertial frame), one call of :meth:`UVLMSolver.step` per time level
``t_n`` with ``dt = t_n - t_{n-1}``:

1. convect every wake vertex over ``dt`` with the velocity of the previous time level
   (explicit Euler, first order in ``dt``; K&P eq. 13.40): free wake -- freestream plus the
   velocity induced by all wings and wakes (and their mirror images); prescribed wake --
   freestream plus a uniform ``prescribed_wake_velocity``;
2. move the lattices rigidly to their poses at ``t_n``; the trailing leg of each
   trailing-edge ring (the *shedding line*) is put ``f (V_inf - v_TE) dt`` behind the trailing
   edge, ``f = shed_offset_fraction = 0.25`` (K&P sec. 13.8 place the latest shed vortex at
   0.2--0.3 of the distance travelled in one step; with a step of one panel chord this is the
   lattice's quarter-panel position, and unlike a fixed quarter panel it converges as
   ``dt -> 0``);
3. shed: a new wake-ring row is created between the shedding line at ``t_n`` and its previous,
   convected position, with the circulation of the trailing-edge ring at ``t_{n-1}`` (Kutta
   condition, K&P sec. 13.12);
4. solve ``A Gamma = -(V_inf + u_wake - v_panel) . n`` at the collocation points.  A lattice's
   own influence matrix is invariant under rigid motion except for the columns of its
   trailing-edge rings, whose trailing leg moves with the shedding line: for one lattice
   without symmetry the rigid matrix is LU-factorised once and the ns changing columns are
   handled by the Woodbury identity; with several lattices or the symmetry image the full
   matrix (own blocks cached, cross and image blocks rebuilt) is factorised each step;
5. loads from the unsteady Bernoulli equation (K&P eq. 13.37) plus the leading-edge suction
   (in the wing plane, or rotated normal by the suction analogy), see :func:`_panel_loads`;
   or, with ``load_method="kutta_joukowski"``, the force on every bound vortex leg
   (:func:`_leg_loads`).

Vortex cores (Squire 1965; Lamb--Oseen): a wake leg of age ``t_a`` has core radius
``rc^2 = r0^2 + 4 a_L delta nu t_a`` with ``a_L = 1.25643`` (the Lamb--Oseen radius of maximum
swirl), ``delta = 1 + a_1 |Gamma| / nu`` Squire's eddy-viscosity factor, ``a_1`` of order 1e-4
(Squire 1965, Aero. Quart. 16:302; Bhagwat & Leishman 2002, J. Am. Helicopter Soc. 47:57,
measured 6.5e-5...2e-4; Ptera Software uses 1e-4).  ``r0`` is a fraction of the lattice's mean
panel chord.  Bound rings carry a core of ``bound_core_fraction`` (a guard against 0/0 only) for
the influence matrix and the loads, and the wake's initial core ``r0`` when the velocity is
evaluated at wake vertices, so that wake vertices approaching a wing see a regular field.

Wake desingularisation.  A discrete vortex sheet with thin cores is ill-posed (Kelvin--Helmholtz;
Krasny 1986, J. Comput. Phys. 65:292): in hover, where the wing re-enters its wake at every
stroke reversal, round-off differences between two mathematically identical set-ups (half model
and explicit pair) grew about tenfold per step after the first reversal and changed cycle-mean
forces by 10--20 % (docs/validation/uvlm.md).  As in Krasny's delta-method, every segment's core
is floored at ``delta = wake_smoothing_fraction x mean chord`` (default 0.5) when the velocity
is evaluated at wake vertices (the wake's self-induced motion); the wake's influence on the wing
keeps the physical core.  delta is a fixed length, not a fraction of the panel size, so that
refining the lattice or the time step converges to one regularised model.

Shedding rule (a time step that is much too long or too short for the lattice):
``q = max over trailing-edge points of |dx_TE - V_inf dt| / c_p`` with ``c_p`` the mean panel
chord (area / (span nc)) must not exceed ``max_shed_ratio`` (default 10) in any step -- beyond it
one shed ring spans many panel chords and the near wake is under-resolved -- and its maximum
over a run (:func:`run_prescribed`) must be at least ``min_shed_ratio`` (default 0.02) -- below
it 50 or more wake rows are shed per panel chord, cost grows with no gain in accuracy and the
run has essentially no relative motion.  (Instantaneously small values, e.g. at a stroke reversal
in hover, are legitimate, hence the run-level lower bound.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from insectdyn.aero import kernels
from insectdyn.aero.lattice import Lattice
from insectdyn.errors import ConvergenceError, ParameterError

__all__ = [
    "CycleMean",
    "Pose",
    "UVLMLoads",
    "UVLMOptions",
    "UVLMResult",
    "UVLMSolver",
    "cycle_mean",
    "run_prescribed",
    "steady_solve",
]

#: (R local->inertial (3,3), origin p (3,), angular velocity omega (3,), origin velocity v (3,)),
#: all in the inertial frame.
Pose = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

_SOLVE_RESIDUAL_TOL = 1e-8
_ROTATION_TOL = 1e-8
_CORE_PROFILES = ("vatistas2", "scully")
_LOAD_METHODS = ("bernoulli", "kutta_joukowski")


# ============================================================================== options
@dataclass
class UVLMOptions:
    """Options of the UVLM (SI units).

    Attributes:
        rho: air density (kg/m^3), > 0.
        nu: kinematic viscosity (m^2/s) for the core growth, > 0.
        free_wake: True: wake vertices move with the local flow; False: with
            ``freestream + prescribed_wake_velocity`` only.
        prescribed_wake_velocity: uniform extra wake velocity (m/s, inertial) used when
            ``free_wake`` is False (e.g. a momentum-theory downwash in hover).
        wake_core_fraction: initial wake core radius r0 / mean panel chord, in (0, 1].
        bound_core_fraction: bound-ring core / mean panel chord, in (0, wake_core_fraction];
            a numerical guard only (its effect on the influence matrix is < 1e-10).
        wake_smoothing_fraction: desingularisation of the wake's self-induced motion (Krasny
            1986): when the velocity is evaluated at wake vertices every segment's core is at
            least ``delta = wake_smoothing_fraction x mean chord`` (area / span), in [0, 2];
            the physical core above is kept for the wake's influence on the wing.  Without it
            a hovering wing's wake is chaotic (module docstring).
        lamb_oseen_a: a_L of the Lamb--Oseen core growth r_c^2 = r0^2 + 4 a_L delta nu t.
        squire_a1: Squire's coefficient a_1 in delta = 1 + a_1 |Gamma| / nu, in [0, 1e-2].
        lev_suction: False: the leading-edge suction acts in the wing plane (attached flow);
            True: Polhamus' analogy, the suction rotated normal to the wing (see
            :func:`_panel_loads`).
        wake_max_age: drop wake rings older than this (s); None keeps the whole wake.  The
            far-wake treatment: with it the cost per step stays flat.
        shed_offset_fraction: the shedding line (trailing leg of the trailing-edge rings, where
            the newest wake row starts) lies ``f (V_inf - v_TE) dt`` behind the trailing edge,
            in [0, 1]; K&P sec. 13.8 place the latest shed vortex at 0.2-0.3 of the distance
            travelled in one step.  With f = 0.25 and a step of one panel chord this is the
            lattice's quarter-panel ring; unlike a fixed quarter panel it converges as dt -> 0.
        min_shed_ratio, max_shed_ratio: allowed range of the trailing-edge displacement per
            step in mean panel chords (module docstring).
        max_induced_speed_ratio: a wake vertex faster than this times the fastest panel speed
            relative to the air so far in the run is a blow-up (ConvergenceError).
        core_profile: velocity profile of every vortex core: "vatistas2" (default,
            ``h^2 / sqrt(h^4 + rc^4)``, Vatistas, Kozel & Mih 1991, close to Lamb--Oseen) or
            "scully" (``h^2 / (h^2 + rc^2)``, Vatistas n = 1, the profile of Ptera Software's
            kernel, Nguyen et al. 2016), ``h`` the distance from the vortex line.
        load_method: "bernoulli" (default): the pressure jump of the unsteady Bernoulli
            equation (K&P eq. 13.37) plus the leading-edge suction, :func:`_panel_loads`;
            "kutta_joukowski": the force on every bound vortex leg, ``rho Gamma_leg V x l``,
            plus the ``dGamma/dt`` term (Simpson, Palacios & Murua 2013; the form of Ptera
            Software), :func:`_leg_loads`.  Both give the same normal force; the leg form also
            gives in-plane forces (induced drag, suction, spanwise), see
            docs/validation/uvlm.md.  Requires ``lev_suction=False``.
        cross_core_fraction: core radius floor / mean panel chord (of the inducing lattice)
            for everything a lattice sees of *other* lattices and of the mirror images (their
            bound rings and wakes, first wake row included), in [0, 2]; 0 (default): seen like
            its own.  For wings whose kinematics make them pass through each other or through
            the symmetry plane (the hawkmoth's root lobe at the dorsal reversal), which the
            lattice cannot represent: without it the circulation spikes when a collocation
            point meets an image leg (docs/validation/uvlm.md, sec. 7).  Not for wings whose
            root lies on the symmetry plane: there the image root leg must cancel the own one.
    """

    rho: float = 1.225
    nu: float = 1.5e-5
    free_wake: bool = True
    prescribed_wake_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wake_core_fraction: float = 0.1
    bound_core_fraction: float = 1e-6
    wake_smoothing_fraction: float = 0.5
    lamb_oseen_a: float = 1.25643
    squire_a1: float = 1e-4
    lev_suction: bool = False
    wake_max_age: float | None = None
    shed_offset_fraction: float = 0.25
    min_shed_ratio: float = 0.02
    max_shed_ratio: float = 10.0
    max_induced_speed_ratio: float = 1e3
    core_profile: str = "vatistas2"
    load_method: str = "bernoulli"
    cross_core_fraction: float = 0.0

    def __post_init__(self) -> None:
        def positive(name: str, upper: float = math.inf, allow_equal_upper: bool = True) -> None:
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            ok = ok and v > 0 and (v <= upper if allow_equal_upper else v < upper)
            if not ok:
                raise ParameterError(f"UVLMOptions.{name} must be in (0, {upper}], got {v!r}")

        positive("rho")
        positive("nu")
        positive("wake_core_fraction", 1.0)
        positive("bound_core_fraction", float(self.wake_core_fraction))
        positive("lamb_oseen_a")
        positive("min_shed_ratio")
        positive("max_shed_ratio")
        if self.min_shed_ratio >= self.max_shed_ratio:
            raise ParameterError(
                f"UVLMOptions.min_shed_ratio ({self.min_shed_ratio}) must be < max_shed_ratio "
                f"({self.max_shed_ratio})"
            )
        v = self.wake_smoothing_fraction
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 2.0):
            raise ParameterError(
                f"UVLMOptions.wake_smoothing_fraction must be in [0, 2], got {v!r}"
            )
        v = self.shed_offset_fraction
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 1.0):
            raise ParameterError(
                f"UVLMOptions.shed_offset_fraction must be in [0, 1], got {v!r}"
            )
        v = self.cross_core_fraction
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 2.0):
            raise ParameterError(f"UVLMOptions.cross_core_fraction must be in [0, 2], got {v!r}")
        v = self.squire_a1
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v <= 1e-2):
            raise ParameterError(f"UVLMOptions.squire_a1 must be in [0, 0.01], got {v!r}")
        v = self.max_induced_speed_ratio
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 1.0):
            raise ParameterError(
                f"UVLMOptions.max_induced_speed_ratio must be in (1, inf), got {v!r}"
            )
        if self.wake_max_age is not None:
            v = self.wake_max_age
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(
                    f"UVLMOptions.wake_max_age must be None or in (0, inf) s, got {v!r}"
                )
        w = np.asarray(self.prescribed_wake_velocity, dtype=np.float64)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ParameterError(
                "UVLMOptions.prescribed_wake_velocity must be 3 finite numbers (m/s), got "
                f"{self.prescribed_wake_velocity!r}"
            )
        if self.core_profile not in _CORE_PROFILES:
            raise ParameterError(
                f"UVLMOptions.core_profile must be one of {_CORE_PROFILES}, got "
                f"{self.core_profile!r}"
            )
        for name in ("free_wake", "lev_suction"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"UVLMOptions.{name} must be True or False")
        if self.load_method not in _LOAD_METHODS:
            raise ParameterError(
                f"UVLMOptions.load_method must be one of {_LOAD_METHODS}, got "
                f"{self.load_method!r}"
            )
        if self.load_method == "kutta_joukowski" and self.lev_suction:
            raise ParameterError(
                "UVLMOptions.lev_suction must be False with load_method='kutta_joukowski': the "
                "leg forces already contain the leading-edge suction, in the wing plane, and "
                "do not isolate it for the suction analogy"
            )


# ============================================================================== results
@dataclass
class UVLMLoads:
    """Aerodynamic loads at one time level (inertial frame, SI).

    Attributes:
        t: time (s).
        force: (n_lattices, 3) force on each lattice (N).
        moment: (n_lattices, 3) moment about each lattice's origin p (N m).
        force_total: (3,) sum of the forces.
        moment_total: (3,) total moment about the inertial origin.
        pressure_jump: per lattice (nc, ns) pressure difference lower minus upper (Pa); "upper"
            is the +normal side.
        circulation: per lattice (nc, ns) ring circulations (m^2/s).
    """

    t: float
    force: np.ndarray
    moment: np.ndarray
    force_total: np.ndarray
    moment_total: np.ndarray
    pressure_jump: list[np.ndarray]
    circulation: list[np.ndarray]

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "t": float(self.t),
            "force": self.force.tolist(),
            "moment": self.moment.tolist(),
            "force_total": self.force_total.tolist(),
            "moment_total": self.moment_total.tolist(),
            "pressure_jump": [p.tolist() for p in self.pressure_jump],
            "circulation": [g.tolist() for g in self.circulation],
        }


@dataclass
class UVLMResult:
    """Time history of a prescribed-motion run.

    Attributes:
        t: (n,) times.
        force, moment: (n, n_lattices, 3) per lattice (moment about the lattice origin).
        force_total, moment_total: (n, 3) (moment about the inertial origin).
        circulation: (n, n_lattices, nc, ns) when all lattices have the same grid, otherwise a
            list of (n, nc_k, ns_k) arrays.
        wake_segments: (M, 2, 3) final wake segments (inertial), ``wake_circulation`` (M,).
    """

    t: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    force_total: np.ndarray
    moment_total: np.ndarray
    circulation: np.ndarray | list[np.ndarray]
    wake_segments: np.ndarray
    wake_circulation: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready dictionary (round trip with :meth:`from_dict`)."""
        circ = self.circulation
        return {
            "t": self.t.tolist(),
            "force": self.force.tolist(),
            "moment": self.moment.tolist(),
            "force_total": self.force_total.tolist(),
            "moment_total": self.moment_total.tolist(),
            "circulation": circ.tolist() if isinstance(circ, np.ndarray)
            else [c.tolist() for c in circ],
            "circulation_is_list": not isinstance(circ, np.ndarray),
            "wake_segments": self.wake_segments.tolist(),
            "wake_circulation": self.wake_circulation.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> UVLMResult:
        """Inverse of :meth:`to_dict`."""
        circ = d["circulation"]
        circ = [np.asarray(c) for c in circ] if d.get("circulation_is_list") else np.asarray(circ)
        return cls(
            t=np.asarray(d["t"], dtype=float), force=np.asarray(d["force"], dtype=float),
            moment=np.asarray(d["moment"], dtype=float),
            force_total=np.asarray(d["force_total"], dtype=float),
            moment_total=np.asarray(d["moment_total"], dtype=float), circulation=circ,
            wake_segments=np.asarray(d["wake_segments"], dtype=float).reshape(-1, 2, 3),
            wake_circulation=np.asarray(d["wake_circulation"], dtype=float),
        )


@dataclass
class CycleMean:
    """Average over one period: per lattice force/moment (n_lattices, 3) and totals (3,)."""

    force: np.ndarray
    moment: np.ndarray
    force_total: np.ndarray
    moment_total: np.ndarray
    t_start: float
    t_end: float
    n_samples: int

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        d = asdict(self)
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def cycle_mean(result: UVLMResult, period: float) -> CycleMean:
    """Average of the loads over the last full ``period`` of ``result``.

    With an integer number N of (uniform) steps per period this is the mean of the last N
    samples -- the exact mean of the periodic trigonometric interpolant; otherwise the trapezoid
    rule on [t_end - period, t_end] with linear interpolation at the window start.
    """
    t = np.asarray(result.t, dtype=float)
    if not (math.isfinite(period) and period > 0):
        raise ParameterError(f"period must be > 0 (s), got {period!r}")
    if t.size < 2 or t[-1] - t[0] < period * (1 - 1e-9):
        raise ParameterError(
            f"period: the run covers {t[-1] - t[0] if t.size else 0:.6g} s, shorter than one "
            f"period ({period:.6g} s)"
        )
    dt = t[1] - t[0]
    n_per = period / dt
    series = (result.force, result.moment, result.force_total, result.moment_total)
    if abs(n_per - round(n_per)) < 1e-6 and np.allclose(np.diff(t), dt, rtol=1e-6):
        n = int(round(n_per))
        means = [np.mean(s[-n:], axis=0) for s in series]
        return CycleMean(*means, t_start=float(t[-n]), t_end=float(t[-1]), n_samples=n)
    t0 = t[-1] - period
    k = int(np.searchsorted(t, t0))
    tt = np.concatenate([[t0], t[k:]])
    means = []
    for s in series:
        w = (t0 - t[k - 1]) / (t[k] - t[k - 1]) if k > 0 else 0.0
        s0 = s[k - 1] + w * (s[k] - s[k - 1]) if k > 0 else s[0]
        ss = np.concatenate([s0[None], s[k:]])
        means.append(np.trapezoid(ss, tt, axis=0) / period)
    return CycleMean(*means, t_start=float(t0), t_end=float(t[-1]), n_samples=len(tt))


# ============================================================================== geometry state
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
        self.v_colloc = v + np.cross(omega, self.colloc - p)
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

    def te_points(self, R: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Trailing-edge corner points at pose (R, p)."""
        return self.loc_te @ R.T + p

    def te_velocity(self, pose: Pose) -> np.ndarray:
        """Velocity (ns+1, 3) of the trailing-edge corners."""
        R, p, omega, v = pose
        return v + np.cross(omega, self.te_points(R, p) - p)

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


def _pack(surfaces: Sequence[_Surface], which: str, t: float, options: UVLMOptions,
          symmetry: bool, convect: bool = False, core0: float | None = None) -> np.ndarray:
    """Structure-of-arrays segment block of all bound sheets or all wakes (plus images).

    ``convect`` selects the cores for evaluation at wake vertices; ``core0`` overrides the
    wake's initial core (the steady solver's straight wake uses the bound core)."""
    growth = 4.0 * options.lamb_oseen_a * options.nu
    squire = options.squire_a1 / options.nu
    sizes = []
    for s in surfaces:
        rows = s.nc if which == "bound" else s.n_rows
        sizes.append(kernels.sheet_segment_count(rows, s.ns) if rows > 0 else 0)
    total = sum(sizes) * (2 if symmetry else 1)
    out = np.empty((kernels.SOA_ROWS, total))
    k = 0
    for mirror in (False, True) if symmetry else (False,):
        for s, size in zip(surfaces, sizes, strict=True):
            if size == 0:
                continue
            # Cores: at collocation points the bound legs and the coincident first wake row use
            # the (negligible) bound core; at wake vertices both use the wake's initial core.
            first = s.core0_sq if convect else s.bound_core_sq
            k0 = k
            if which == "bound":
                k = kernels.pack_sheet_segments(
                    s.rings, s.gamma, s.sign, np.zeros(s.nc + 1), first, 0.0, 0.0, first, out,
                    k, mirror,
                )
            else:
                ages = t - s.wake_birth[: s.n_rows + 1]
                k = kernels.pack_sheet_segments(
                    s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows], s.sign, ages,
                    s.core0_sq if core0 is None else core0, growth, squire, first, out, k,
                    mirror,
                )
            if convect:  # Krasny desingularisation of the wake's self-induced motion
                np.maximum(out[7, k0:k], s.smooth_sq, out=out[7, k0:k])
    return out


#: Vertex blocks of structured sheets for :func:`kernels.sheet_velocity`:
#: (verts (3, V), span legs, chord legs (LEG_ROWS, V), blocks (B, 3), scully).
Sheets = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]


def _pack_vertices(surfaces: Sequence[_Surface], kinds: Sequence[str], t: float,
                   options: UVLMOptions, symmetry: bool, convect: bool = False,
                   core0: float | None = None, target: int | None = None) -> Sheets:
    """Vertex blocks of the bound sheets and/or wakes (``kinds`` from "bound", "wake") of all
    surfaces, plus their mirror images: the same legs, strengths and cores as :func:`_pack`
    (``convect``: cores for evaluation at wake vertices, floored by Krasny's smoothing;
    ``core0`` overrides the wake's initial core), evaluated per vertex.  ``target``: the index
    of the surface whose points will see the sheets; every other surface and every image gets
    its cross core (``UVLMOptions.cross_core_fraction``) as a floor."""
    growth = 4.0 * options.lamb_oseen_a * options.nu
    squire = options.squire_a1 / options.nu
    scully = options.core_profile == "scully"
    items = []
    for kind in kinds:
        for idx, s in enumerate(surfaces):
            rows = s.nc if kind == "bound" else s.n_rows
            if rows > 0:
                items.append((kind, idx, s, rows))
    nv = sum(kernels.sheet_vertex_count(rows, s.ns) for _, _, s, rows in items)
    nv *= 2 if symmetry else 1
    verts = np.empty((3, nv))
    span = np.empty((kernels.LEG_ROWS, nv))
    chord = np.empty((kernels.LEG_ROWS, nv))
    blocks = np.empty((len(items) * (2 if symmetry else 1), 3), dtype=np.int64)
    v0 = 0
    b = 0
    for mirror in (False, True) if symmetry else (False,):
        for kind, idx, s, rows in items:
            # Cores: at collocation points the bound legs and the coincident first wake row use
            # the (negligible) bound core; at wake vertices both use the wake's initial core.
            first = s.core0_sq if convect else s.bound_core_sq
            floor = s.smooth_sq if convect else 0.0
            if target is not None and (mirror or idx != target):
                first, floor = max(first, s.cross_core_sq), max(floor, s.cross_core_sq)
            if kind == "bound":
                v1 = kernels.pack_sheet_vertices(
                    s.rings, s.gamma, s.sign, np.zeros(s.nc + 1), first, 0.0, 0.0, first,
                    floor, mirror, scully, verts, span, chord, v0,
                )
            else:
                ages = t - s.wake_birth[: rows + 1]
                v1 = kernels.pack_sheet_vertices(
                    s.wake_verts[: rows + 1], s.wake_gamma[:rows], s.sign, ages,
                    s.core0_sq if core0 is None else core0, growth, squire, first, floor,
                    mirror, scully, verts, span, chord, v0,
                )
            blocks[b] = (v0, v1, s.ns + 1)
            v0, b = v1, b + 1
    return verts, span, chord, blocks, scully


def _velocity(points: np.ndarray, sheets: Sheets) -> np.ndarray:
    verts, span, chord, blocks, scully = sheets
    if verts.shape[1] == 0 or points.shape[0] == 0:
        return np.zeros((points.shape[0], 3))
    return kernels.sheet_velocity(points, verts, span, chord, blocks, scully)


def _wing_sheets(surfaces: Sequence[_Surface], kinds: Sequence[str], t: float,
                 options: UVLMOptions, symmetry: bool, core0: float | None = None,
                 ) -> list[Sheets]:
    """The sheets as seen from the points of each surface (:func:`_pack_vertices` with that
    surface as ``target``); one shared pack when there is no cross core."""
    if options.cross_core_fraction == 0.0:
        return [_pack_vertices(surfaces, kinds, t, options, symmetry, core0=core0)] * len(surfaces)
    return [_pack_vertices(surfaces, kinds, t, options, symmetry, core0=core0, target=i)
            for i in range(len(surfaces))]


def _induced(points: Sequence[np.ndarray], sheets: Sequence[Sheets]) -> np.ndarray:
    """Velocity induced at each surface's ``points`` by its ``sheets`` (:func:`_wing_sheets`),
    concatenated; one kernel call when all surfaces see the same sheets."""
    if all(sh is sheets[0] for sh in sheets):
        return _velocity(np.concatenate(points), sheets[0])
    return np.concatenate([_velocity(p, sh) for p, sh in zip(points, sheets, strict=True)])



# ============================================================================== loads
def _panel_loads(
    s: _Surface, q: np.ndarray, dgamma_dt: np.ndarray, options: UVLMOptions
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pressure jump (nc, ns), force (3,), moment about the lattice origin (3,).

    Unsteady Bernoulli for a vortex-ring lattice, K&P eq. 13.37::

        dp_ij = rho [ (Q.tau_i) (G_ij - G_i-1,j)/dc_ij + (Q.tau_j) dG^span_ij/db_ij + dG_ij/dt ]

    with ``Q`` the flow velocity relative to the panel at its collocation point (freestream +
    velocity induced by wings and wakes - panel velocity), ``tau_i`` the chordwise unit vector
    toward the trailing edge, ``tau_j`` the spanwise one, ``dc``/``db`` the panel chord and
    width, ``G_-1,j = 0`` at the leading edge.  The spanwise difference assigns each chordwise
    bound leg (strength ``G_ij - G_i,j-1``) half to each neighbour, and wholly to the panel at a
    side edge (zero circulation outside), so that the spanwise term integrates to zero for a
    uniform spanwise flow.  Force ``dF = dp dS n``; the chordwise (bound-vortex) part acts at
    the bound-vortex midpoint (1/4 panel), the spanwise and ``dG/dt`` parts at the ring centroid
    (the collocation point).

    Leading-edge suction.  The pressure jump gives the normal force only; the square-root
    singularity of the vorticity at a sharp leading edge, ``gamma ~ C / sqrt(x)``, adds a force
    ``pi rho C^2 / 4`` per unit leading-edge length (K&P sec. 5.3 and 13.12, eq. 13.39 accounts
    for it in the drag; Lamar 1974, NASA TN D-7757).  ``C`` is estimated per chordwise strip
    from the first ring: on a 1/4--3/4 lattice the first bound vortex of a square-root
    singularity is ``G_0 = C sqrt(pi dc)`` (not the panel integral ``2 C sqrt(dc)``; the ratio
    of discrete to exact 2-D suction converges to 1 with nc, see ``docs/validation/uvlm.md``).
    With ``dc = S_0 / l_LE`` the strip's suction is ``F_s = rho G_0^2 l_LE^2 / (4 S_0)``.

    * ``lev_suction=False`` (attached flow): ``F_s`` acts in the wing plane, normal to the
      leading edge, forward -- the potential-flow suction (d'Alembert: zero drag in 2-D).
    * ``lev_suction=True`` (leading-edge suction analogy, Polhamus 1966, NASA TN D-3767): the
      suction is not realised; a leading-edge vortex produces the same force normal to the
      wing on the suction side, ``sign(G_0) F_s n_0``; it is added to the first panel's
      pressure jump.

    Both act at the strip's leading-edge midpoint.
    """
    rho = options.rho
    g = s.gamma
    nc, ns = s.nc, s.ns
    qi = np.einsum("ij,ij->i", q, s.tau_i).reshape(nc, ns)
    qj = np.einsum("ij,ij->i", q, s.tau_j).reshape(nc, ns)
    dg_i = g.copy()
    dg_i[1:] -= g[:-1]
    gpad = np.zeros((nc, ns + 2))
    gpad[:, 1:-1] = g
    legs = np.diff(gpad, axis=1)  # (nc, ns+1): leg j = G_j - G_{j-1}
    wl = np.full(ns, 0.5)
    wr = np.full(ns, 0.5)
    wl[0] = 1.0
    wr[-1] = 1.0
    dg_j = wl * legs[:, :-1] + wr * legs[:, 1:]
    dc = s.dc.reshape(nc, ns)
    db = s.db.reshape(nc, ns)
    p_chord = rho * qi * dg_i / dc
    p_rest = rho * (qj * dg_j / db + dgamma_dt)
    g0 = g[0]
    suction = rho * s.lev_coeff * g0**2  # (ns,) leading-edge suction per strip (N)
    p_lev = np.zeros((nc, ns))
    if options.lev_suction:
        p_lev[0] = np.sign(g0) * suction / s.area[:ns]
        f_le = (np.sign(g0) * suction)[:, None] * s.normals[:ns]
    else:
        f_le = suction[:, None] * s.suction_dir
    area = s.area
    n = s.normals
    f_chord = (p_chord.ravel() * area)[:, None] * n
    f_rest = (p_rest.ravel() * area)[:, None] * n
    force = f_chord.sum(axis=0) + f_rest.sum(axis=0) + f_le.sum(axis=0)
    moment = np.cross(s.bound_mid - s.p, f_chord).sum(axis=0)
    moment += np.cross(s.colloc - s.p, f_rest).sum(axis=0)
    moment += np.cross(s.le_mid - s.p, f_le).sum(axis=0)
    return p_chord + p_rest + p_lev, force, moment


def _legs(s: _Surface) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints and vectors (m, 3) of the unique bound legs of the current (inertial) rings:
    first the spanwise legs (nc+1 rows of ns), row i from vertex (i, j) to (i, j+1), then the
    chordwise legs (nc rows of ns+1), column j from vertex (i, j) to (i+1, j); row nc of the
    spanwise legs is the shedding line."""
    r = s.rings
    mids = np.concatenate([(0.5 * (r[:, 1:] + r[:, :-1])).reshape(-1, 3),
                           (0.5 * (r[1:] + r[:-1])).reshape(-1, 3)])
    vecs = np.concatenate([(r[:, 1:] - r[:, :-1]).reshape(-1, 3), (r[1:] - r[:-1]).reshape(-1, 3)])
    return mids, vecs


def _leg_loads(
    s: _Surface, legs: tuple[np.ndarray, np.ndarray], u_legs: np.ndarray, vinf: np.ndarray,
    dgamma_dt: np.ndarray, options: UVLMOptions,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pressure jump (nc, ns), force (3,), moment about the lattice origin (3,) from the
    Kutta--Joukowski force on every bound vortex leg (Simpson, Palacios & Murua 2013, AIAA J.
    51:1775; Ptera Software's ``_calculate_loads``)::

        dF_leg = rho Gamma_leg (V_leg x l_leg),     dF_t = rho (dG_ij/dt) dS_ij n_ij

    ``Gamma_leg`` is the net circulation of a leg shared by two rings (the difference of their
    circulations; at the trailing edge the first wake row's, i.e. the previous trailing-edge
    circulation), ``l_leg`` the leg vector and ``V_leg`` the flow velocity relative to the wing
    at the leg midpoint (freestream + velocity induced by wings and wakes, which is zero on the
    leg's own line - panel velocity), ``legs`` the midpoints and vectors of :func:`_legs`,
    ``u_legs`` the induced part at the midpoints.  Unlike
    the pressure jump of :func:`_panel_loads` it has in-plane parts: induced drag and the
    leading-edge suction on the spanwise legs, spanwise forces on the chordwise legs.  Leg forces
    act at the leg midpoints, the ``dG/dt`` term at the collocation point; each panel's
    pressure jump is its normal force (half of each shared leg) per area.
    """
    rho, g, nc, ns = options.rho, s.gamma, s.nc, s.ns
    mids, vecs = legs
    # Net leg circulations in the orientation of kernels.pack_sheet_vertices (rings with
    # sign +1 circulate (i, j) -> (i+1, j) -> (i+1, j+1) -> (i, j+1)).
    g_span = np.zeros((nc + 1, ns))  # G_i-1,j - G_ij along (i, j) -> (i, j+1)
    g_span[1:] += g
    g_span[:-1] -= g
    if s.n_rows > 0:
        g_span[-1] -= s.wake_gamma[0]
    g_chord = np.zeros((nc, ns + 1))  # G_ij - G_i,j-1 along (i, j) -> (i+1, j)
    g_chord[:, :-1] += g
    g_chord[:, 1:] -= g
    strength = s.sign * np.concatenate([g_span.ravel(), g_chord.ravel()])
    rel = vinf + u_legs - (s.v + np.cross(s.omega, mids - s.p))
    f_legs = rho * strength[:, None] * np.cross(rel, vecs)
    f_t = (rho * dgamma_dt.ravel() * s.area)[:, None] * s.normals
    force = f_legs.sum(axis=0) + f_t.sum(axis=0)
    moment = np.cross(mids - s.p, f_legs).sum(axis=0) + np.cross(s.colloc - s.p, f_t).sum(axis=0)
    k = (nc + 1) * ns
    fs, fc = f_legs[:k].reshape(nc + 1, ns, 3), f_legs[k:].reshape(nc, ns + 1, 3)
    panel = 0.5 * (fs[:-1] + fs[1:]) + 0.5 * (fc[:, :-1] + fc[:, 1:])
    panel[0] += 0.5 * fs[0]  # edge legs belong wholly to their one panel
    panel[-1] += 0.5 * fs[-1]
    panel[:, 0] += 0.5 * fc[:, 0]
    panel[:, -1] += 0.5 * fc[:, -1]
    normal = np.einsum("ij,ij->i", panel.reshape(-1, 3), s.normals) / s.area
    return (normal + rho * dgamma_dt.ravel()).reshape(nc, ns), force, moment


def _surface_loads(
    surfaces: Sequence[_Surface], sheets: Sequence[Sequence[Sheets]], vinf: np.ndarray,
    u_colloc: np.ndarray | None, dgamma_dt: Sequence[np.ndarray], options: UVLMOptions,
) -> tuple[list, list, list]:
    """Forces, moments and pressure jumps of every surface by ``options.load_method``;
    ``sheets`` the vortex sheets that induce velocity on the wings (each as per-surface
    :func:`_wing_sheets`), ``u_colloc`` their velocity at the collocation points (needed by
    "bernoulli" only)."""
    forces, moments, pj = [], [], []
    if options.load_method == "kutta_joukowski":
        legs = [_legs(s) for s in surfaces]
        pts = [mids for mids, _ in legs]
        u = sum(_induced(pts, sh) for sh in sheets)
        ends = np.cumsum([0] + [len(p) for p in pts])
    k = 0
    for i, s in enumerate(surfaces):
        if options.load_method == "kutta_joukowski":
            dp, f, m = _leg_loads(s, legs[i], u[ends[i] : ends[i + 1]], vinf, dgamma_dt[i],
                                  options)
        else:
            q = vinf + u_colloc[k : k + s.n] - s.v_colloc
            dp, f, m = _panel_loads(s, q, dgamma_dt[i], options)
        k += s.n
        forces.append(f)
        moments.append(m)
        pj.append(dp)
    return forces, moments, pj


# ============================================================================== validation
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
    a = np.asarray(val, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be 3 finite numbers, got {val!r}")
    return a


def _check_lattices(lattices) -> list[Lattice]:
    if isinstance(lattices, Lattice):
        lattices = [lattices]
    lattices = list(lattices)
    if not lattices or not all(isinstance(x, Lattice) for x in lattices):
        raise ParameterError("lattices must be a non-empty list of Lattice")
    return lattices


# ============================================================================== solver
class UVLMSolver:
    """Stateful UVLM time marching of one or several rigid lattices (module docstring).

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
            raise ParameterError(
                f"dt: step {n} (t = {t:.6g} s): the trailing edge of lattice {k} moves "
                f"{ratio:.3g} mean panel chords relative to the air in one step; allowed "
                f"[{self.options.min_shed_ratio}, {self.options.max_shed_ratio}] "
                f"(dt <= {dt * self.options.max_shed_ratio / ratio:.3g} s)"
            )

    def _convect(self, dt: float, n: int, t: float) -> None:
        """Move all wake vertices over dt with the velocity of the previous level (Euler)."""
        surf = [s for s in self._surf if s.has_wake]
        pts = np.concatenate([s.wake_vertex_rows().reshape(-1, 3) for s in surf])
        if self.options.free_wake:
            u = _velocity(pts, self._soa_convect) + self._freestream_prev
            speed = np.linalg.norm(u, axis=1)
            limit = self.options.max_induced_speed_ratio * max(self._u_ref, 1e-12)
            bad = ~np.isfinite(speed) | (speed > limit)
            if np.any(bad):
                self._blowup(int(np.argmax(bad)), surf, u, limit, n, t)
        else:
            u = self._freestream_prev + np.asarray(self.options.prescribed_wake_velocity)
            u = np.broadcast_to(u, pts.shape)
        pts = pts + dt * u
        k = 0
        for s in surf:
            m = (s.n_rows + 1) * (s.ns + 1)
            s.wake_verts[: s.n_rows + 1] = pts[k : k + m].reshape(s.n_rows + 1, s.ns + 1, 3)
            k += m

    def _blowup(self, idx: int, surf: list[_Surface], u: np.ndarray, limit: float, n: int,
                t: float) -> None:
        k = 0
        for s in surf:
            m = (s.n_rows + 1) * (s.ns + 1)
            if idx < k + m:
                row, col = divmod(idx - k, s.ns + 1)
                lat = self._surf.index(s)
                raise ConvergenceError(
                    f"step {n} (t = {t:.6g} s): wake blow-up at lattice {lat}, wake vertex row "
                    f"{row}, column {col}: induced speed {np.linalg.norm(u[idx]):.3g} m/s "
                    f"(non-finite or above {limit:.3g} m/s = max_induced_speed_ratio x the "
                    f"fastest panel speed)"
                )
            k += m

    def _solve(self, vinf: np.ndarray, u_wake: np.ndarray, n: int, t: float) -> None:
        rhs = []
        k = 0
        for s in self._surf:
            rel = vinf + u_wake[k : k + s.n] - s.v_colloc
            rhs.append(-np.einsum("ij,ij->i", rel, s.normals))
            k += s.n
        b = np.concatenate(rhs)
        if self._lu is not None:
            gam, a = self._solve_single(b)
            res = kernels.residual(a, gam, b)
        else:
            gam, res = kernels.solve_dense(self._full_matrix(), b)
        if not (np.all(np.isfinite(gam)) and res <= _SOLVE_RESIDUAL_TOL):
            raise ConvergenceError(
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


def _make_loads(t, surfaces, forces, moments, pj) -> UVLMLoads:
    force = np.array(forces)
    moment = np.array(moments)
    m_tot = moment.sum(axis=0)
    for s, f in zip(surfaces, forces, strict=True):
        m_tot = m_tot + np.cross(s.p, f)
    return UVLMLoads(
        t=t, force=force, moment=moment, force_total=force.sum(axis=0), moment_total=m_tot,
        pressure_jump=pj, circulation=[s.gamma.copy() for s in surfaces],
    )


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
                core = sj.bound_core_sq if i == j else sj.cross_core_sq
                a[ri, rj] = kernels.ring_influence_matrix(
                    si.colloc, si.normals, sj.rings, sj.sign, core, False, sj.scully,
                )
            if symmetry:
                a[ri, rj] += kernels.ring_influence_matrix(
                    si.colloc, si.normals, sj.rings, sj.sign, sj.cross_core_sq, True,
                    sj.scully,
                )
    return a


def _shed_ratio(surfaces, poses, dt, vinf, prev) -> tuple[float, int]:
    """Largest trailing-edge displacement per step relative to the air, in mean panel chords
    (and the lattice where it occurs).  ``prev`` = previous (R, p) per lattice, or None to use
    the pose velocities."""
    best, where = 0.0, 0
    for k, (s, pose) in enumerate(zip(surfaces, poses, strict=True)):
        R, p, omega, v = pose
        x = s.te_points(R, p)
        if prev is None:
            d = (v + np.cross(omega, x - p) - vinf) * dt
        else:
            d = x - s.te_points(*prev[k]) - vinf * dt
        r = float(np.linalg.norm(d, axis=1).max()) / s.panel_chord
        if r > best:
            best, where = r, k
    return best, where


# ============================================================================== drivers
def run_prescribed(
    lattices: Sequence[Lattice],
    motion: Callable[[float], Sequence[Pose]],
    dt: float,
    n_steps: int,
    freestream=(0.0, 0.0, 0.0),
    options: UVLMOptions | None = None,
    symmetry: bool = False,
    progress: bool = False,
) -> UVLMResult:
    """Run the UVLM for prescribed motion ``motion(t) -> poses`` at ``t_k = k dt``,
    ``k = 0 .. n_steps-1`` (the wing starts impulsively at ``t_0``).

    Before marching, the shedding rule is checked over the whole run (module docstring).
    """
    lattices = _check_lattices(lattices)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be > 0 (s), got {dt!r}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ParameterError(f"n_steps must be an integer >= 1, got {n_steps!r}")
    vinf = _as_vector(freestream, "freestream")
    solver = UVLMSolver(lattices, options, symmetry)
    times = np.arange(n_steps) * float(dt)
    all_poses = []
    for k, t in enumerate(times):
        ps = motion(float(t))
        if len(ps) != len(lattices):
            raise ParameterError(
                f"step {k}: motion(t) must return one pose per lattice ({len(lattices)}), got "
                f"{len(ps)}"
            )
        all_poses.append([_as_pose(p, j, k, float(t)) for j, p in enumerate(ps)])
    _check_run_shedding(solver, all_poses, float(dt), vinf)
    nl = len(lattices)
    force = np.zeros((n_steps, nl, 3))
    moment = np.zeros((n_steps, nl, 3))
    f_tot = np.zeros((n_steps, 3))
    m_tot = np.zeros((n_steps, 3))
    circ = [np.zeros((n_steps, lat.nc, lat.ns)) for lat in lattices]
    iterator = range(n_steps)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="UVLM", unit="step")
    for k in iterator:
        loads = solver.step(float(times[k]), all_poses[k], float(dt), vinf)
        force[k], moment[k] = loads.force, loads.moment
        f_tot[k], m_tot[k] = loads.force_total, loads.moment_total
        for j in range(nl):
            circ[j][k] = loads.circulation[j]
    same = len({(lat.nc, lat.ns) for lat in lattices}) == 1
    circulation = np.stack(circ, axis=1) if same else circ
    seg, gam = solver.wake_segments()
    return UVLMResult(t=times, force=force, moment=moment, force_total=f_tot,
                      moment_total=m_tot, circulation=circulation, wake_segments=seg,
                      wake_circulation=gam)


def _check_run_shedding(solver: UVLMSolver, all_poses, dt: float, vinf: np.ndarray) -> None:
    opts = solver.options
    best, prev = 0.0, None
    for poses in all_poses:
        r, _ = _shed_ratio(solver._surf, poses, dt, vinf, prev)
        best = max(best, r)
        prev = [(p[0], p[1]) for p in poses]
    if best < opts.min_shed_ratio:
        dt_min = dt * opts.min_shed_ratio / max(best, 1e-300)
        raise ParameterError(
            f"dt: the largest trailing-edge displacement per step over the run is {best:.3g} "
            f"mean panel chords; allowed [{opts.min_shed_ratio}, {opts.max_shed_ratio}] "
            f"(dt >= {dt_min:.3g} s, or is the wing not moving relative to the air?)"
        )


def steady_solve(
    lattices: Sequence[Lattice],
    freestream,
    poses: Sequence[Pose] | None = None,
    options: UVLMOptions | None = None,
    symmetry: bool = False,
    wake_length: float | None = None,
    shed_offset: float | None = None,
) -> UVLMLoads:
    """Steady vortex-lattice solution of fixed lattices in a uniform ``freestream``.

    The wake of each lattice is one row of rings from the shedding line, straight along the
    freestream for ``wake_length`` (default 1000 x the largest lattice extent), carrying the
    trailing-edge circulation (steady Kutta condition) -- the ring equivalent of the horseshoe
    VLM.  The shedding line is the lattice's quarter-panel ring leg, or, with ``shed_offset``
    (m), the trailing edge moved that far along the freestream -- the geometry the UVLM reaches
    in a steady stream (``shed_offset_fraction * |V_inf| dt``).  Loads as in the UVLM
    (:func:`_panel_loads`) with ``dGamma/dt = 0``.  ``poses`` (default: identity) must have
    zero velocities.
    """
    lattices = _check_lattices(lattices)
    options = options if options is not None else UVLMOptions()
    vinf = _as_vector(freestream, "freestream")
    speed = float(np.linalg.norm(vinf))
    if speed <= 0:
        raise ParameterError("freestream must be non-zero for a steady solution")
    if poses is None:
        poses = [(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))] * len(lattices)
    poses = [_as_pose(p, k, 0, 0.0) for k, p in enumerate(poses)]
    for k, (_, _, w, v) in enumerate(poses):
        if np.any(w != 0) or np.any(v != 0):
            raise ParameterError(f"poses[{k}]: omega and v must be zero for a steady solution")
    surf = [_Surface(lat, options) for lat in lattices]
    direction = vinf / speed
    for s, pose in zip(surf, poses, strict=True):
        s.place(pose, None if shed_offset is None else float(shed_offset) * direction)
    offsets = np.cumsum([0] + [s.n for s in surf])
    a = _assemble(surf, offsets, symmetry, own_cached=shed_offset is not None)
    if wake_length is None:
        wake_length = 1e3 * max(float(np.ptp(s.rings.reshape(-1, 3), axis=0).max()) for s in surf)
    for s in surf:
        s.wake_verts = np.ascontiguousarray(
            np.stack([s.rings[-1], s.rings[-1] + wake_length * direction])
        )
    # Wake ring j carries the circulation of trailing-edge ring j: add its influence to column j.
    normals = np.concatenate([s.normals for s in surf])
    for j, s in enumerate(surf):
        cols = offsets[j] + (s.nc - 1) * s.ns + np.arange(s.ns)
        for mirror in (False, True) if symmetry else (False,):
            for i, si in enumerate(surf):
                rows = slice(offsets[i], offsets[i + 1])
                core = s.bound_core_sq if (i == j and not mirror) else s.cross_core_sq
                a[rows, cols] += kernels.ring_influence_matrix(
                    si.colloc, si.normals, s.wake_verts, s.sign, core, mirror, s.scully
                )
    b = -(normals @ vinf)
    gam, res = kernels.solve_dense(a, b)
    if not (np.all(np.isfinite(gam)) and res <= _SOLVE_RESIDUAL_TOL):
        raise ConvergenceError(f"steady solve failed, relative residual {res:.3g}")
    for s, lo in zip(surf, offsets[:-1], strict=True):
        s.gamma = gam[lo : lo + s.n].reshape(s.nc, s.ns)
        s.wake_gamma = np.ascontiguousarray(s.gamma[-1:].copy())
        s.wake_birth = np.zeros(2)
        s.n_rows = 1
    bound = _wing_sheets(surf, ("bound",), 0.0, options, symmetry)
    wake = _wing_sheets(surf, ("wake",), 0.0, options, symmetry, core0=surf[0].bound_core_sq)
    points = [s.colloc for s in surf]
    u_ind = _induced(points, bound) + _induced(points, wake)
    zero = [np.zeros((s.nc, s.ns)) for s in surf]
    forces, moments, pj = _surface_loads(surf, (bound, wake), vinf, u_ind, zero, options)
    return _make_loads(0.0, surf, forces, moments, pj)

