"""Source-doublet panel method for a rigid closed body (Nguyen et al., ICAS 2016, eqs. 1-12,
after Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., §§9.3, 10.4, 12.3, 13.8).

Everything is in the body axes of the mesh (SI).  Φ is the disturbance potential of the air
(at rest far away); the body moves with ``v_b(x) = v + ω × x``.

- Sources (eq. 9): ``σ = n · v_b`` at each panel's collocation point (its area centroid).
- Doublets: the internal Dirichlet condition Φ_i = 0 (eq. 3 with the constant 0) at the
  collocation points approached from inside, eq. 5 discretised with constant-strength flat
  panels: ``Σ_j D_kj μ_j = -Σ_j S_kj σ_j - Φ_extra,k``, with the unit influences of
  :mod:`insectdyn.aero.panel_kernels` (D_kk = 1/2).  D depends only on the rigid mesh and is
  LU-factorised once (``insectdyn.aero.kernels.lu_factor``) when the :class:`PanelBody` is built.
  ``Φ_extra`` is the potential that other elements (wings, wakes) induce at the collocation
  points; it enters the Dirichlet condition only, because Φ_i = 0 holds for the total potential
  and σ = n·v_b already satisfies the total Neumann condition (eq. 2).
- Surface velocity: Φ = -μ on the outer surface (eq. 7 with Φ_i = 0), so
  ``∇Φ = -∇_s μ + σ n`` with the tangential gradient ∇_s μ from a least-squares fit over the
  edge-neighbour panels (:meth:`PanelBody.surface_gradient`).
- Pressure (eq. 11): ``p_ref - p = ρ [½|∇Φ|² - v_b·∇Φ + ∂Φ/∂t]``, ∂Φ/∂t taken at a point
  fixed on the body (so ``v_ref = -v_b`` of the paper's eq. 11 is the air's velocity relative to
  the body), ``∂Φ/∂t = -dμ/dt`` from the history of μ (:class:`PanelBodyState`).
- Panel force (eq. 12) ``ΔF = (p_ref - p) ΔS n``; force and moment about the mesh origin are
  their sums.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lu_solve

from insectdyn.aero import kernels
from insectdyn.aero import panel_kernels as pk
from insectdyn.aero.mesh import SurfaceMesh
from insectdyn.errors import ParameterError


@dataclass(frozen=True, eq=False)  # arrays: identity, not element-wise, equality
class PanelResult:
    """Per-panel solution (mesh panel order) and integrated loads, body axes, SI.

    ``surface_velocity`` is the air's velocity relative to the body at the collocation points,
    ``grad_phi`` the disturbance velocity ∇Φ there, ``pressure`` is p_ref - p (eq. 11),
    ``cp = 1 - (|v|/U)²`` with U the free-stream speed (steady solutions only, else None),
    ``dphi_dt`` the body-fixed ∂Φ/∂t used in eq. 11 (zero for steady solutions).
    """

    sigma: np.ndarray
    mu: np.ndarray
    grad_phi: np.ndarray
    surface_velocity: np.ndarray
    surface_speed: np.ndarray
    dphi_dt: np.ndarray
    pressure: np.ndarray
    panel_force: np.ndarray
    force_b: np.ndarray
    moment_b: np.ndarray
    cp: np.ndarray | None = None


def _vec3(name: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ParameterError(f"{name} must be a finite 3-vector, got {v!r}")
    return a


def _positive(name: str, v: float) -> float:
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(f"{name} must be > 0, got {v}")
    return float(v)


class PanelBody:
    """The panel model of a rigid body: influence matrices built and factorised once.

    ``PanelBody(mesh)``; ``.mesh`` is the :class:`~insectdyn.aero.mesh.SurfaceMesh`.  Entry
    points: :meth:`steady`, :meth:`added_mass`, :meth:`unsteady`; for a coupled model
    :meth:`induced_velocity`, :meth:`induced_potential`, :meth:`influence` (body on other
    points) and the ``extra_potential`` argument of :meth:`PanelBodyState.step` (other elements
    on the body); :meth:`half_system` for potentials symmetric in y = 0.  Other elements'
    singularities given as flat panels (e.g. a wing's vortex rings, which equal doublet panels)
    can be evaluated at ``mesh.centroids`` with
    :func:`insectdyn.aero.panel_kernels.potential_matrices` / ``velocity_matrices``.
    """

    def __init__(self, mesh: SurfaceMesh):
        if not isinstance(mesh, SurfaceMesh):
            raise ParameterError(f"PanelBody needs a SurfaceMesh, got {type(mesh).__name__}")
        self.mesh = mesh
        c = np.ascontiguousarray
        self._geo = (c(mesh.corners), c(mesh.n_corners.astype(np.int64)), c(mesh.normals),
                     c(mesh.centroids), c(mesh.areas), c(mesh.diameters))
        # the panels' second area moments, for the velocities' expansion beyond NEAR_FIELD
        self._mom = pk.second_moments(mesh.corners, mesh.n_corners, mesh.centroids)
        # writable points, as every other caller's: a read-only array is another numba type,
        # and the kernel and its callees would compile twice
        S, D = pk.potential_matrices(mesh.centroids.copy(), *self._geo, True)
        self._S = S
        self._D = D
        if not np.isfinite(D).all():
            raise ParameterError("body influence matrix is not finite: check the mesh")
        # numba LU (one thread, fixed operation order), not LAPACK's: a threaded getrf rounds
        # differently with the BLAS thread count, and a Dask worker (one BLAS thread) must give
        # the serial run's numbers bit for bit (tests/study/test_dask.py)
        self._lu = kernels.lu_factor(D)
        self._half = None  # the symmetric half system (built on first use, half_system)
        self._clusters = _clusters(mesh)
        self._nb, self._gw = _gradient_operator(mesh)
        # generalised normals of unit translations and rotations about the origin
        self._g6 = np.hstack([mesh.normals, np.cross(mesh.centroids, mesh.normals)])
        self._motion = None  # the unit motions' S g and μ (motion_response, on first use)

    # ----------------------------------------------------------------- building blocks
    @property
    def influence_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(S, D): unit source and doublet potentials of every panel (columns) at every
        collocation point (rows, inside limit), the blocks of a joint wing-body system."""
        return self._S, self._D

    def half_system(self):
        """The Dirichlet rows reduced by the mesh's mirror symmetry in y = 0, or None if the
        mesh is not symmetric (:func:`mirror_panels`).

        A potential field that is symmetric in y (the image wing and wakes of a half model)
        gives a symmetric μ: μ_j = μ_j' for a panel j and its mirror j'.  The unknowns are
        then one μ per mirror orbit and the rows those of one representative panel each:
        ``D_h = D[rep] E`` with ``E`` (n, n_h) the 0/1 expansion ``μ = μ_h[orbit]`` (so
        ``D_h[a, b] = D[rep_a, j] + D[rep_a, j']``), the exact reduction of the full system.
        Returns ``(rep, orbit, D_h⁻¹)``: representative panels ``(n_h,)``, the orbit of every
        panel ``(n,)`` and the explicit inverse of ``D_h``, built once (per step a matmul with
        it is cheaper than the LU's triangular solves: 0.19 against 0.40 ms for 33 right-hand
        sides, 320 rows, measured)."""
        if self._half is None:
            mirror = mirror_panels(self.mesh)
            if mirror is None:
                self._half = False
            else:
                n = self.mesh.n_panels
                rep = np.flatnonzero(np.arange(n) <= mirror)
                orbit = np.empty(n, dtype=np.int64)
                orbit[rep] = np.arange(len(rep))
                orbit[mirror[rep]] = np.arange(len(rep))
                D_h = np.zeros((len(rep), len(rep)))
                np.add.at(D_h.T, orbit, self._D[rep].T)  # D[rep] @ E, E the expansion
                inv = lu_solve(kernels.lu_factor(D_h), np.eye(len(rep)))  # (see __init__)
                self._half = (rep, orbit, inv)
        return self._half or None

    def sources(self, v_b, omega_b) -> np.ndarray:
        """Source strengths σ = n·(v + ω × x) at the collocation points (eq. 9) for the rigid
        motion (v, ω) of the body, as ``g (v, ω)`` with the unit motions' normals
        ``g = (n, x × n)``."""
        return self._g6 @ np.r_[v_b, omega_b]

    def motion_response(self) -> tuple[np.ndarray, np.ndarray]:
        """The potential of the sources and the doublets of the six unit rigid motions (those
        of :meth:`sources`), built once: ``(S g, μ)`` each ``(n, 6)`` with ``D μ = -S g``
        (eqs. 3, 5).  A coupled model's Sσ and μ for any body motion (v, ω) are then
        ``(n, 6) @ (v, ω)`` products instead of an ``n x n`` matvec and two triangular solves
        a step."""
        if self._motion is None:
            # column by column: matrix-vector products and single right-hand sides round the
            # same with any BLAS thread count (a Dask worker has one; see __init__)
            sg = np.column_stack([self._S @ g for g in self._g6.T])
            mu = np.column_stack([lu_solve(self._lu, -c) for c in sg.T])
            self._motion = (sg, mu)
        return self._motion

    def solve_mu(self, sigma: np.ndarray, extra_potential: np.ndarray | None = None):
        """Doublet strengths from the Dirichlet condition (eq. 3, 5) for sources ``sigma``
        (``(n,)`` or ``(n, k)``) and the potential ``extra_potential`` of other elements."""
        rhs = -(self._S @ sigma)
        if extra_potential is not None:
            e = np.asarray(extra_potential, dtype=float)
            if e.shape != rhs.shape or not np.isfinite(e).all():
                raise ParameterError(
                    f"extra_potential must be finite with shape {rhs.shape}, got {e.shape}")
            rhs = rhs - e
        return lu_solve(self._lu, rhs)

    def surface_gradient(self, f: np.ndarray) -> np.ndarray:
        """Tangential gradient ``(n, 3)`` of a per-panel field by least squares over the
        edge neighbours: minimise Σ_j (g·d_j - (f_j - f_k))² over g in the tangent plane, d_j
        the neighbour's centroid offset projected on that plane."""
        df = f[self._nb] - f[:, None]
        return np.einsum("ijk,ij->ik", self._gw, df)

    def body_velocity(self, v_b, omega_b) -> np.ndarray:
        """Velocity ``v + ω × x`` of the body at the collocation points ``(n, 3)``."""
        return v_b[None, :] + np.cross(omega_b[None, :], self.mesh.centroids)

    def _result(self, sigma, mu, vb, dmu_dt, rho, cp_speed=None) -> PanelResult:
        m = self.mesh
        grad = -self.surface_gradient(mu) + sigma[:, None] * m.normals
        vrel = grad - vb
        speed = np.linalg.norm(vrel, axis=1)
        dphi = -dmu_dt
        p = rho * (0.5 * np.einsum("ij,ij->i", grad, grad)
                   - np.einsum("ij,ij->i", vb, grad) + dphi)  # eq. 11
        fp = (p * m.areas)[:, None] * m.normals  # eq. 12
        cp = None if cp_speed is None else 1.0 - (speed / cp_speed) ** 2
        res = PanelResult(sigma, mu, grad, vrel, speed, dphi, p, fp, fp.sum(axis=0),
                          np.cross(m.centroids, fp).sum(axis=0), cp)
        if not all(np.isfinite(a).all() for a in (mu, p, res.force_b, res.moment_b)):
            raise ParameterError("panel solution is not finite: check the mesh and the inputs")
        return res

    # ----------------------------------------------------------------- entry points
    def steady(self, freestream_b, omega_b=(0.0, 0.0, 0.0), *, rho: float) -> PanelResult:
        """Steady flow: ``freestream_b`` the air's velocity relative to the body origin (a body
        flying forward at U has (-U, 0, 0)), ``omega_b`` the body's angular velocity, ``rho``
        the air density.  ∂Φ/∂t = 0 in eq. 11 (the flow is steady in body axes);
        ``cp = 1 - (|v|/U)²`` with U = |freestream_b| (must be > 0)."""
        w = _vec3("freestream_b", freestream_b)
        om = _vec3("omega_b", omega_b)
        rho = _positive("rho", rho)
        U = float(np.linalg.norm(w))
        if U == 0:
            raise ParameterError("freestream_b must be non-zero (it is the reference of cp)")
        vb = self.body_velocity(-w, om)
        sigma = self.sources(-w, om)  # eq. 9
        mu = self.solve_mu(sigma)
        return self._result(sigma, mu, vb, np.zeros_like(mu), rho, cp_speed=U)

    def added_mass(self, rho: float) -> np.ndarray:
        """6×6 added-mass matrix about the mesh origin, order (x, y, z, rot x, rot y, rot z).

        For unit motion j (translation along or rotation about axis j) σ_j = g_j = (n, x × n)_j
        and Φ_j = -μ_j on the surface.  The kinetic energy of the air is
        ``T = -½ ρ ∮ Φ ∂Φ/∂n dS`` (n out of the body, into the air), so with ``T = ½ Uᵀ M U``
        ``M_ij = -ρ ∮ Φ_i g_j dS = ρ Σ_k μ_i,k g_j,k ΔS_k`` — positive definite.  The
        discrete matrix is symmetrised, ``(M + Mᵀ)/2``; its asymmetry is a discretisation error.
        """
        rho = _positive("rho", rho)
        mu = self.solve_mu(self._g6)
        M = rho * mu.T @ (self._g6 * self.mesh.areas[:, None])
        return 0.5 * (M + M.T)

    def unsteady(self, *, rho: float, order: int = 2) -> PanelBodyState:
        """A time-marching state for arbitrary rigid-body motion (see :class:`PanelBodyState`)."""
        return PanelBodyState(self, rho=rho, order=order)

    # ----------------------------------------------------------------- for coupled models
    def _strengths(self, sigma, mu) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for name, v in (("sigma", sigma), ("mu", mu)):
            a = np.ascontiguousarray(v, dtype=float)
            if a.shape != (self.mesh.n_panels,) or not np.isfinite(a).all():
                raise ParameterError(f"{name} must be finite with shape "
                                     f"({self.mesh.n_panels},), got {a.shape}")
            out.append(a)
        return out[0], out[1]

    def induced_velocity(self, points, sigma, mu, theta: float | None = None) -> np.ndarray:
        """Velocity ``(m, 3)`` induced at ``points`` by the body's sources and doublets;
        ``theta``: clusters of about :data:`CLUSTER_SIZE` panels seen from a point farther
        than their radius / θ act through their multipole
        (:func:`insectdyn.aero.panel_kernels.induced_velocity_clustered`, error of order θ²
        of their velocity)."""
        pts, (sigma, mu) = _points(points), self._strengths(sigma, mu)
        if theta is None:
            return pk.induced_velocity(pts, sigma, mu, *self._geo, self._mom)
        order, starts, C, rad, p_starts, p_C, p_rad = self._clusters
        return pk.induced_velocity_clustered(pts, sigma, mu, *self._geo, self._mom, order,
                                             starts, C, (rad / theta) ** 2, p_starts, p_C,
                                             (p_rad / theta) ** 2)

    def induced_potential(self, points, sigma, mu) -> np.ndarray:
        """Potential ``(m,)`` induced at ``points`` (off the surface) by the body's panels."""
        return pk.induced_potential(_points(points), *self._strengths(sigma, mu), *self._geo)

    def influence(self, points):
        """Unit influences of every body panel at ``points``: potential ``(S, D)`` each
        ``(m, n)`` and velocity ``(VS, VD)`` each ``(m, n, 3)``, for a joint linear system."""
        pts = _points(points)
        S, D = pk.potential_matrices(pts, *self._geo, False)
        VS, VD = pk.velocity_matrices(pts, *self._geo, self._mom)
        return S, D, VS, VD


class PanelBodyState:
    """Time march of a :class:`PanelBody` in arbitrary rigid motion (body axes).

    Each :meth:`step` solves σ, μ for the current motion and evaluates eq. 11 with
    ``∂Φ/∂t = -dμ/dt`` at the body-fixed collocation points, dμ/dt by backward differences of
    the μ history: second-order (variable-step BDF2) once two earlier steps exist, first order
    after one, and zero at the first step (start from rest or one step early).
    """

    def __init__(self, body: PanelBody, *, rho: float, order: int = 2):
        if order not in (1, 2):
            raise ParameterError(f"order must be 1 or 2, got {order}")
        self.body = body
        self.rho = _positive("rho", rho)
        self.order = order
        self._t: list[float] = []
        self._mu: list[np.ndarray] = []

    def step(self, t: float, v_body_b, omega_b=(0.0, 0.0, 0.0),
             extra_potential: np.ndarray | None = None,
             mu: np.ndarray | None = None) -> PanelResult:
        """Solve at time ``t`` for the body velocity ``v_body_b`` (its origin relative to the
        still air, body axes) and angular velocity ``omega_b``; ``extra_potential`` ``(n,)`` is
        the potential induced at the collocation points by other elements (wings, wakes);
        ``mu``: the doublets of these sources and ``extra_potential`` if a joint solve has them
        already (then not solved again).

        Other elements enter through their potential only: Φ_i = 0 holds for the total
        potential, so σ = n·v_b stays the Neumann condition (eq. 2) and the outer surface
        potential -μ already includes them — which eq. 11 needs (∂Φ/∂t of the total Φ).  An
        induced normal velocity alone could not give that ∂Φ/∂t; the paper obtains the wake's
        potential by the line integral of eq. 10 for this reason."""
        if not np.isfinite(t) or (self._t and t <= self._t[-1]):
            raise ParameterError(f"t must increase from step to step, got {t} after "
                                 f"{self._t[-1] if self._t else None}")
        b = self.body
        v, om = _vec3("v_body_b", v_body_b), _vec3("omega_b", omega_b)
        vb = b.body_velocity(v, om)
        sigma = b.sources(v, om)  # the coupled model's σ to the bit
        mu = b.solve_mu(sigma, extra_potential) if mu is None else b._strengths(sigma, mu)[1]
        dmu = self._dmu_dt(float(t), mu)
        self._t = (self._t + [float(t)])[-2:]
        self._mu = (self._mu + [mu])[-2:]
        return b._result(sigma, mu, vb, dmu, self.rho)

    def _dmu_dt(self, t: float, mu: np.ndarray) -> np.ndarray:
        if not self._t:
            return np.zeros_like(mu)
        h1 = t - self._t[-1]
        if len(self._t) == 1 or self.order == 1:
            return (mu - self._mu[-1]) / h1
        h2 = self._t[-1] - self._t[-2]
        return ((2 * h1 + h2) / (h1 * (h1 + h2)) * mu - (h1 + h2) / (h1 * h2) * self._mu[-1]
                + h1 / (h2 * (h1 + h2)) * self._mu[-2])


#: Panels per cluster of the body's multipole (PanelBody.induced_velocity): at most this many;
#: clusters are grouped in parents of at most SUPER_CLUSTER_SIZE panels, a second level of the
#: tree that a far point sees as one multipole.
CLUSTER_SIZE = 32
SUPER_CLUSTER_SIZE = 8 * CLUSTER_SIZE


def _bisect(mesh: SurfaceMesh, panels: np.ndarray, size: int) -> list[np.ndarray]:
    """Panels grouped by recursive bisection of their centroids at the median of the longest
    extent, until a group has at most ``size`` (depth first: neighbours stay adjacent)."""
    groups, todo = [], [panels]
    while todo:
        g = todo.pop()
        if len(g) <= size:
            groups.append(g)
            continue
        c = mesh.centroids[g]
        ax = int(np.argmax(np.ptp(c, axis=0)))
        k = np.argsort(c[:, ax], kind="stable")
        todo += [g[k[: len(g) // 2]], g[k[len(g) // 2:]]]
    return groups


def _centres(mesh: SurfaceMesh, groups: list[np.ndarray]):
    """Centres (mean centroid) ``(k, 3)`` and radii (farthest corner) ``(k,)`` of groups."""
    centres = np.array([mesh.centroids[g].mean(axis=0) for g in groups])
    rad = np.array([np.linalg.norm(mesh.corners[g] - c, axis=-1).max()
                    for g, c in zip(groups, centres, strict=True)])
    return centres, rad


def _clusters(mesh: SurfaceMesh, size: int = CLUSTER_SIZE, parent: int = SUPER_CLUSTER_SIZE):
    """The body's two-level cluster tree: parents of at most ``parent`` panels, each bisected
    into clusters of at most ``size`` (:func:`_bisect`).  Returns the panel order ``(n,)``,
    the clusters' starts in it ``(k+1,)``, centres ``(k, 3)`` and radii ``(k,)``, and the
    parents' starts in the cluster list ``(K+1,)``, centres ``(K, 3)`` and radii ``(K,)``."""
    parents = _bisect(mesh, np.arange(mesh.n_panels), parent)
    kids = [_bisect(mesh, g, size) for g in parents]
    groups = [g for k in kids for g in k]
    centres, rad = _centres(mesh, groups)
    p_centres, p_rad = _centres(mesh, parents)
    starts = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
    p_starts = np.cumsum([0] + [len(k) for k in kids]).astype(np.int64)
    return (np.concatenate(groups).astype(np.int64), starts, centres, rad, p_starts, p_centres,
            p_rad)


def mirror_panels(mesh: SurfaceMesh, rtol: float = 1e-9) -> np.ndarray | None:
    """Index ``(n,)`` of each panel's mirror image in the plane y = 0 (itself for a panel the
    plane cuts in two halves), or None if the mesh is not mirror symmetric: every panel's
    mirrored corners must match another panel's corners within ``rtol`` of the body size."""
    from scipy.spatial import cKDTree

    flip = np.array([1.0, -1.0, 1.0])
    tol = rtol * float(np.ptp(mesh.vertices, axis=0).max())
    dist, k = cKDTree(mesh.centroids).query(mesh.centroids * flip)
    if dist.max() > tol or np.any(k[k] != np.arange(mesh.n_panels)):
        return None
    mc = mesh.corners * flip  # each mirrored corner must be one of the partner's corners
    gap = np.linalg.norm(mc[:, :, None, :] - mesh.corners[k][:, None, :, :], axis=-1)
    if gap.min(axis=2).max() > tol or np.abs(mesh.normals * flip - mesh.normals[k]).max() > 1e-9:
        return None
    return k


def _points(points) -> np.ndarray:
    p = np.ascontiguousarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or not np.isfinite(p).all():
        raise ParameterError(f"points must be finite with shape (m, 3), got {p.shape}")
    return p


def _gradient_operator(mesh: SurfaceMesh):
    """Neighbour indices ``(n, k)`` and weights ``(n, k, 3)`` of the tangential gradient.

    Weighted least-squares fit of a quadratic ``f_j - f_i = g·d + ½ dᵀ H d`` in the panel's
    tangent-plane coordinates d of the centroids of every panel sharing a vertex with panel i
    (weights 1/|d|, padding rows have weight 0); the gradient rows of the pseudo-inverse are the
    weights.  The quadratic terms keep the fit second-order accurate on graded and skewed
    panels (the triangle fans at the poles), where a linear fit over edge neighbours is not.
    """
    from scipy.sparse import csr_matrix

    n = mesh.n_panels
    p = mesh.panels
    rows = np.repeat(np.arange(n), 4)[p.ravel() >= 0]
    inc = csr_matrix((np.ones(len(rows)), (rows, p.ravel()[p.ravel() >= 0])),
                     shape=(n, len(mesh.vertices)))
    adj = (inc @ inc.T).tocsr()
    adj.setdiag(0)
    adj.eliminate_zeros()
    counts = np.diff(adj.indptr)
    k = int(counts.max())
    slot = np.arange(k)[None, :] < counts[:, None]
    nb = np.repeat(np.arange(n)[:, None], k, axis=1)
    nb[slot] = adj.indices
    fr = mesh.frames
    d = mesh.centroids[nb] - mesh.centroids[:, None, :]  # (n, k, 3)
    xi = np.einsum("ijk,ik->ij", d, fr[:, 0])
    eta = np.einsum("ijk,ik->ij", d, fr[:, 1])
    w = np.where(slot, 1.0 / np.maximum(np.hypot(xi, eta), 1e-300), 0.0)
    A = np.stack([xi, eta, 0.5 * xi * xi, xi * eta, 0.5 * eta * eta], axis=-1) * w[..., None]
    pinv = np.linalg.pinv(A) * w[:, None, :]  # (n, 5, k): coefficients from f_j - f_i
    return nb, pinv[:, 0, :, None] * fr[:, None, 0] + pinv[:, 1, :, None] * fr[:, None, 1]
