"""Source-doublet panel method against closed forms (sphere, Lamb's spheroid), numerical
quadrature of the panel integrals, and its own far-field expansion."""

from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss

from insectdyn.aero import panel_kernels as pk
from insectdyn.aero.mesh import SurfaceMesh, ellipsoid, sphere
from insectdyn.aero.panel import PanelBody
from insectdyn.errors import ParameterError

RHO = 1.3  # arbitrary: every check is relative to a ρ-proportional reference


@pytest.fixture(scope="module")
def sphere16():
    return PanelBody(sphere(1.0, 16, 32))


# ---------------------------------------------------------------------------- kernels


def _quadrature(corners, f, n_gauss=48):
    """∫ f dS over a flat polygon by Gauss-Legendre on the Duffy map of each triangle."""
    x, w = leggauss(n_gauss)
    u, wu = (x + 1) / 2, w / 2
    U, V = np.meshgrid(u, u, indexing="ij")
    W = np.outer(wu, wu) * U
    total = 0.0
    tris = [(0, 1, 2)] if len(corners) == 3 else [(0, 1, 2), (0, 2, 3)]
    for a, b, c in (corners[list(t)] for t in tris):
        Q = a + U[..., None] * (b - a) + (U * V)[..., None] * (c - b)
        total = total + np.tensordot(W, f(Q), axes=([0, 1], [0, 1])) * np.linalg.norm(
            np.cross(b - a, c - b))
    return total


def _integrals_by_quadrature(c, n, p):
    """Unit source/doublet potential and velocity at p from their defining integrals."""

    def kernels(Q):
        d = p - Q
        r = np.linalg.norm(d, axis=-1)[..., None]
        dn = d @ n
        return np.concatenate([1 / r, dn[..., None] / r**3, d / r**3,
                               n / r**3 - 3 * dn[..., None] * d / r**5], axis=-1)

    f = _quadrature(c, kernels) / (4 * np.pi)
    return -f[0], -f[1], f[2:5], -f[5:8]


def _panels():
    """A skewed planar quadrilateral and a triangle, tilted out of the coordinate planes."""
    rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
    quad = np.array([[0, 0, 0], [1.0, 0.1, 0], [1.3, 0.9, 0], [0.1, 0.8, 0]]) @ rot.T
    tri = np.array([[0, 0, 0], [0.9, -0.2, 0], [0.3, 0.7, 0]]) @ rot.T
    out = []
    for c in (quad, tri):
        nc = len(c)
        n = rot[:, 2]
        cen = c.mean(axis=0) if nc == 3 else None
        if cen is None:  # area centroid of the quad
            a1 = np.cross(c[1] - c[0], c[2] - c[0]) @ n
            a2 = np.cross(c[2] - c[0], c[3] - c[0]) @ n
            cen = (a1 * (c[0] + c[1] + c[2]) + a2 * (c[0] + c[2] + c[3])) / (3 * (a1 + a2))
        c4 = np.vstack([c, c[:1]]) if nc == 3 else c
        out.append((c, c4, nc, n, cen))
    return out


@pytest.mark.validation
def test_influence_coefficients_against_quadrature():
    """Closed-form source/doublet potentials and velocities of flat panels against Gauss
    quadrature of the defining integrals (points ≥ 0.25 of the panel size off its plane, or in
    its plane 1.8 away from the centroid, where 48x48 points converge to < 1e-9)."""
    rng = np.random.default_rng(7)
    for c, c4, nc, n, cen in _panels():
        for k in range(16):
            p = cen + rng.normal(size=3) * 1.2
            h = (p - cen) @ n
            if k % 4 == 0:  # in the panel's plane, outside the panel
                p = p - h * n
                p = cen + 1.8 * (p - cen) / np.linalg.norm(p - cen)
            elif abs(h) < 0.25:
                p = p + (0.25 - abs(h) + 0.1) * np.sign(h or 1.0) * n
            s, d = pk.panel_potential_exact(p, c4, nc, n, cen)
            vs, vd = np.empty(3), np.empty(3)
            pk.panel_velocity_exact(p, c4, nc, n, vs, vd)

            s_q, d_q, vs_q, vd_q = _integrals_by_quadrature(c, n, p)
            assert s == pytest.approx(s_q, rel=1e-8)
            assert d == pytest.approx(d_q, rel=1e-7, abs=1e-10)
            np.testing.assert_allclose(vs, vs_q, rtol=1e-7, atol=1e-9)
            np.testing.assert_allclose(vd, vd_q, rtol=1e-7, atol=1e-9)


@pytest.mark.validation
def test_far_field_expansion_matches_exact_at_the_switch_and_decays_as_quadrupole():
    """Point source/doublet against the exact panel at FAR_FIELD diameters: relative error
    (to the term's own magnitude) below 0.1 % (source), 0.3 % (doublet potential, relative to
    A/(4π r²)), 0.3 % / 0.7 % (source / doublet velocity); doubling the distance cuts it by
    ≥ 3.4 (the neglected quadrupole term falls as (d/r)²)."""
    m = sphere(1.0, 8, 16)
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(30, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]

    mom = pk.second_moments(m.corners, m.n_corners, m.centroids)

    def worst(factor):
        err = np.zeros(4)
        for j in range(0, m.n_panels, 7):
            geo = (m.corners[j], m.n_corners[j], m.normals[j], m.centroids[j])
            A, dia = m.areas[j], m.diameters[j]
            for u in dirs:
                p = geo[3] + u * factor * pk.FAR_FIELD * dia * (1 + 1e-9)
                s, d = pk.panel_potential(p, *geo, A, dia)
                se, de = pk.panel_potential_exact(p, *geo)
                v = [np.empty(3) for _ in range(4)]
                pk.panel_velocity(p, *geo, A, dia, mom[j], v[0], v[1])
                pk.panel_velocity_exact(p, geo[0], geo[1], geo[2], v[2], v[3])
                scale = A / (4 * np.pi * (factor * pk.FAR_FIELD * dia) ** 2)
                err = np.maximum(err, [abs(s / se - 1), abs(d - de) / scale,
                                       np.linalg.norm(v[0] - v[2]) / np.linalg.norm(v[2]),
                                       np.linalg.norm(v[1] - v[3]) / np.linalg.norm(v[3])])
        return err

    e1, e2 = worst(1.0), worst(2.0)
    assert (e1 < [1e-3, 3e-3, 3e-3, 7e-3]).all(), e1
    assert (e1 / e2 > 3.4).all(), e1 / e2


def test_second_moments_of_a_square_and_a_triangle():
    """``second_moments`` against the closed forms: a unit square in the x-y plane about its
    centre, ∫x² = ∫y² = 1/12, the rest 0; a right triangle with legs a, b along x, y about its
    centroid, ∫x² = a³b/36, ∫y² = ab³/36, ∫xy = -a²b²/72."""
    sq = np.array([[[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]]])
    got = pk.second_moments(sq, np.array([4]), np.zeros((1, 3)))[0]
    np.testing.assert_allclose(got, [1 / 12, 1 / 12, 0, 0, 0, 0], atol=1e-15)
    a, b = 2.0, 3.0
    tri = np.array([[[0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, 0.0]]])
    cen = np.array([[a / 3, b / 3, 0.0]])
    got = pk.second_moments(tri, np.array([3]), cen)[0]
    np.testing.assert_allclose(got, [a**3 * b / 36, a * b**3 / 36, 0, -a**2 * b**2 / 72, 0, 0],
                               atol=1e-14)


@pytest.mark.validation
def test_second_order_velocity_matches_exact_at_the_near_switch_and_decays_as_octupole(
        hawkmoth):
    """The velocities' second-order expansion (:func:`panel_kernels._second_order`) against
    the exact panels of the hawkmoth body (every 5th panel, 30 directions) at NEAR_FIELD
    diameters: error, relative to the exact velocity, below 3e-3 (measured 6.8e-4 source,
    2.1e-3 doublet) and below the point singularities' just beyond FAR_FIELD (measured
    7.6e-3), which it replaces nearer, and falling with distance at least as (D/r)³, the
    first neglected term's order: doubling the distance cuts it by more than 6 (measured 9.2
    and 9.6)."""
    from insectdyn.aero.mesh import body_mesh

    m = body_mesh(hawkmoth, 32, 20)
    mom = pk.second_moments(m.corners, m.n_corners, m.centroids)
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(30, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]

    def worst(dist):
        err = np.zeros(2)
        for j in range(0, m.n_panels, 5):
            n, cen, A, dia = m.normals[j], m.centroids[j], m.areas[j], m.diameters[j]
            for u in dirs:
                p = cen + u * dist * dia
                v = [np.empty(3) for _ in range(4)]
                pk.panel_velocity_exact(p, m.corners[j], m.n_corners[j], n, v[0], v[1])
                got = pk._second_order(*(p - cen), *n, A, mom[j])
                err = np.maximum(err, [np.linalg.norm(got[:3] - v[0]) / np.linalg.norm(v[0]),
                                       np.linalg.norm(got[3:] - v[1]) / np.linalg.norm(v[1])])
        return err

    def point_worst(dist):
        err = 0.0
        for j in range(0, m.n_panels, 5):
            n, cen, A, dia = m.normals[j], m.centroids[j], m.areas[j], m.diameters[j]
            for u in dirs:
                p = cen + u * dist * dia * (1 + 1e-9)
                v = [np.empty(3) for _ in range(4)]
                pk.panel_velocity_exact(p, m.corners[j], m.n_corners[j], n, v[0], v[1])
                pk.panel_velocity(p, m.corners[j], m.n_corners[j], n, cen, A, dia, mom[j],
                                  v[2], v[3])
                err = max(err, np.linalg.norm(v[2] - v[0]) / np.linalg.norm(v[0]),
                          np.linalg.norm(v[3] - v[1]) / np.linalg.norm(v[1]))
        return err

    e1, e2 = worst(pk.NEAR_FIELD), worst(2 * pk.NEAR_FIELD)
    assert (e1 < 3e-3).all(), e1
    assert (e1 / e2 > 6).all(), e1 / e2
    assert e1.max() < point_worst(pk.FAR_FIELD)


@pytest.mark.validation
def test_body_velocity_panel_sum_against_exact_panels(hawkmoth):
    """The body's velocity as the coupled model sums it panel by panel
    (``PanelBody.induced_velocity``: exact within NEAR_FIELD, second order to FAR_FIELD,
    point singularities beyond) against every panel exact, at 120 points 2-20 mm off the
    hawkmoth body at incidence and pitching, where a fifth of the point-panel pairs fall
    between 4 and 8 diameters: below 2e-4 of the largest velocity (measured 1.32e-4, as with
    every panel within 8 diameters exact: the point singularities beyond dominate it)."""
    from insectdyn.aero.mesh import body_mesh

    body = PanelBody(body_mesh(hawkmoth, 32, 20))
    st = body.steady(np.array([-4.0, 0.0, 0.5]), np.array([0.0, 3.0, 0.0]), rho=1.2)
    m = body.mesh
    rng = np.random.default_rng(2)
    k = rng.integers(0, m.n_panels, 120)
    pts = m.centroids[k] + m.normals[k] * rng.uniform(0.002, 0.02, 120)[:, None]
    dist = np.linalg.norm(pts[:, None] - m.centroids[None], axis=2) / m.diameters[None]
    assert ((dist > pk.NEAR_FIELD) & (dist <= pk.FAR_FIELD)).mean() > 0.15
    ref = np.zeros((len(pts), 3))
    vs, vd = np.empty(3), np.empty(3)
    for i, p in enumerate(pts):
        for j in range(m.n_panels):
            pk.panel_velocity_exact(p, m.corners[j], m.n_corners[j], m.normals[j], vs, vd)
            ref[i] += st.sigma[j] * vs + st.mu[j] * vd
    got = body.induced_velocity(pts, st.sigma, st.mu)
    assert np.abs(got - ref).max() < 2e-4 * np.linalg.norm(ref, axis=1).max()


@pytest.mark.validation
def test_doublet_rows_see_the_whole_closed_surface(sphere16, hawkmoth):
    """Gauss: a closed surface subtends -4π from inside, so every row of the doublet matrix
    sums to 1 (self term ½ + the rest ½); the far-field point doublets beyond 8 diameters keep
    it to 1e-4 (measured 4e-5 sphere, 6e-5 hawkmoth body)."""
    from insectdyn.aero.mesh import body_mesh

    for body in (sphere16, PanelBody(body_mesh(hawkmoth, 40, 24))):
        _, D = body.influence_matrices
        assert np.abs(D.sum(axis=1) - 1).max() < 1e-4
        assert np.allclose(np.diag(D), 0.5)


# ---------------------------------------------------------------------------- sphere


def _away_from_poles(mesh, n_axial):
    """Panels beyond the first two rows at each pole (polar angle from x > 2π/n_axial)."""
    c = mesh.centroids
    return np.abs(c[:, 0]) / np.linalg.norm(c, axis=1) < np.cos(2 * np.pi / n_axial)


def _cp_error(n_axial):
    m = sphere(1.0, n_axial, 2 * n_axial)
    res = PanelBody(m).steady((-2.0, 0.0, 0.0), rho=RHO)
    c = m.centroids
    cos_t = c[:, 0] / np.linalg.norm(c, axis=1)
    return np.abs(res.cp - (1 - 2.25 * (1 - cos_t**2))).max()


@pytest.mark.validation
def test_sphere_cp_converges_to_potential_flow():
    """Max |Cp - (1 - 9/4 sin²θ)| over ALL panels (poles included), θ from the stream axis:
    0.048, 0.012, 0.0056 at 8x16, 16x32, 24x48 (order 1.97, 1.96); below 0.01 at 24x48, order
    >= 1.8 each step."""
    res = [(n, _cp_error(n)) for n in (8, 16, 24)]
    h = np.array([1.0 / n for n, _ in res])
    e = np.array([err for _, err in res])
    order = np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])
    assert e[-1] < 0.01, e
    assert (order > 1.8).all(), order


@pytest.mark.validation
def test_sphere_cp_in_cross_flow_away_from_the_poles():
    """Stream across the mesh axis (y-z plane), max Cp error beyond the first two rows at each
    pole: 0.023, 0.014, 0.0089 at 16x32, 24x48, 32x64 — below 0.01 at 32x64, order >= 1.2.
    (On the pole fans themselves it is 0.045 at 32x64 and falls at first order: a fan
    triangle's flat normal is tilted from the sphere's normal at its centroid by ~θ1/6.)"""
    err = []
    W = np.array([0.0, -0.6, -0.8])
    for n in (16, 24, 32):
        m = sphere(1.0, n, 2 * n)
        res = PanelBody(m).steady(W, rho=RHO)
        r = m.centroids / np.linalg.norm(m.centroids, axis=1)[:, None]
        e = np.abs(res.cp - (1 - 2.25 * (1 - (r @ -W) ** 2)))
        err.append(e[_away_from_poles(m, n)].max())
    err = np.array(err)
    order = np.log(err[:-1] / err[1:]) / np.log(np.array([24 / 16, 32 / 24]))
    assert err[-1] < 0.01, err
    assert (order > 1.2).all(), order


def _icosphere(level):
    """Unit icosphere: the icosahedron with each triangle split in four ``level`` times,
    new vertices pushed onto the sphere (an all-triangle mesh, like an STL)."""
    t = (1 + 5**0.5) / 2
    v = [np.array(p, float) / np.linalg.norm(p) for p in (
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
        (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1))]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(level):
        mid: dict[tuple[int, int], int] = {}

        def middle(a, b, mid=mid):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]

        f = [tri for a, b, c in f for ab, bc, ca in [(middle(a, b), middle(b, c), middle(c, a))]
             for tri in ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))]
    return SurfaceMesh.from_triangles(np.array(v), np.array(f))


@pytest.mark.validation
def test_all_triangle_mesh_from_triangles():
    """Icosphere meshes through SurfaceMesh.from_triangles (the STL path), 320 and 1280
    triangles, oblique stream: max Cp error 0.042, 0.020 (below 0.025 at 1280), RMS 0.019,
    0.0068 (order 1.5, asserted > 1.3; 0.0030 and max 0.0096 at 5120 triangles, run once, not
    in the suite); added mass ½ρV within 1 % at 1280 (measured -0.5 %)."""
    W = np.array([0.0, -0.6, -0.8])
    rms, worst = [], []
    for level in (2, 3):
        m = _icosphere(level)
        body = PanelBody(m)
        r = m.centroids / np.linalg.norm(m.centroids, axis=1)[:, None]
        e = body.steady(W, rho=RHO).cp - (1 - 2.25 * (1 - (r @ -W) ** 2))
        rms.append(np.sqrt(np.mean(e**2)))
        worst.append(np.abs(e).max())
    assert worst[-1] < 0.025
    assert np.log2(rms[0] / rms[1]) > 1.3, rms
    np.testing.assert_allclose(np.diag(body.added_mass(RHO))[:3], 0.5 * RHO * 4 / 3 * np.pi,
                               rtol=0.01)


@pytest.mark.validation
def test_sphere_in_oblique_flow_has_no_net_force(sphere16):
    """d'Alembert: |F| < 1e-3 of ½ρU²πR² in a stream oblique to the mesh axes (and so is the
    moment about the centre, relative to ½ρU²πR³: measured 2e-16 and 8.4e-4 at 16x32)."""
    U = 3.0
    w = U * np.array([-0.8, 0.5, 0.33]) / np.linalg.norm([-0.8, 0.5, 0.33])
    res = sphere16.steady(w, rho=RHO)
    q = 0.5 * RHO * U**2 * np.pi
    assert np.linalg.norm(res.force_b) < 1e-3 * q
    assert np.linalg.norm(res.moment_b) < 1e-3 * q
    assert np.isfinite(res.cp).all() and res.surface_velocity.shape == (512, 3)
    # no penetration: the relative surface velocity is tangential by construction of σ
    assert np.abs(np.einsum("ij,ij->i", res.surface_velocity, sphere16.mesh.normals)).max() \
        < 1e-12 * U


@pytest.mark.validation
def test_sphere_added_mass(sphere16):
    """½ρV on each translation (within 2 %: 1.0 % on the polar axis x, 0.45 % on y, z at 16x32)
    and no rotational or cross coupling (below 2 % of ρVR²)."""
    R = 1.0
    V = 4 / 3 * np.pi * R**3
    M = sphere16.added_mass(RHO)
    np.testing.assert_allclose(np.diag(M)[:3], 0.5 * RHO * V, rtol=0.02)
    off = M - np.diag(np.r_[np.diag(M)[:3], 0, 0, 0])
    assert np.abs(off).max() < 0.02 * RHO * V * R**2
    assert np.all(np.linalg.eigvalsh(M[:3, :3]) > 0)


def _lamb_prolate(a, b):
    """Lamb, Hydrodynamics (6th ed.) §373: α0, β0 and k1, k2, k' of a prolate spheroid."""
    e = np.sqrt(1 - (b / a) ** 2)
    L = np.log((1 + e) / (1 - e))
    a0 = 2 * (1 - e**2) / e**3 * (0.5 * L - e)
    b0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * L
    k1 = a0 / (2 - a0)
    k2 = b0 / (2 - b0)
    kr = e**4 * (b0 - a0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (b0 - a0)))
    return k1, k2, kr


@pytest.mark.validation
def test_prolate_spheroid_added_mass_matches_lamb():
    """Fineness 5 (like the moth body), 24x24 panels: axial k1 ρV (-2.0 %), transverse k2 ρV
    (-0.2 %), pitch/yaw k' ρV(a²+b²)/5 (-0.8 %) — all within 3 %; roll about the axis is 0."""
    a, b = 5.0, 1.0
    k1, k2, kr = _lamb_prolate(a, b)
    V = 4 / 3 * np.pi * a * b * b
    I = V * (a * a + b * b) / 5
    M = PanelBody(ellipsoid(a, b, b, 24, 24)).added_mass(RHO)
    expected = RHO * np.array([k1 * V, k2 * V, k2 * V, 0.0, kr * I, kr * I])
    np.testing.assert_allclose(np.diag(M)[[0, 1, 2, 4, 5]], expected[[0, 1, 2, 4, 5]],
                               rtol=0.03)
    assert abs(M[3, 3]) < 1e-6 * RHO * I


def _kirchhoff(M6, v, w):
    """Steady Kirchhoff loads of a body moving with constant v, ω in its axes (Lamb §124):
    F = -ω × P, M = -ω × L - v × P with the impulse (P, L) = M6 (v, ω)."""
    P, L = M6[:3] @ np.r_[v, w], M6[3:] @ np.r_[v, w]
    return -np.cross(w, P), -np.cross(w, L) - np.cross(v, P)


@pytest.mark.validation
def test_sphere_translating_and_rotating_matches_kirchhoff(sphere16):
    """Eq. 11 with v_b = v + ω×x integrated over the panels against Kirchhoff's steady loads
    with the exact sphere added mass ½ρV: force within 2 % (measured 0.8 %, the size of the
    16x32 added-mass error), moment below 1e-3 of ρV|v| (measured 2e-4; exact: 0)."""
    v, w = np.array([2.0, 0.1, 0.3]), np.array([0.1, 0.4, -0.2])
    V = 4 / 3 * np.pi
    M6 = np.diag([0.5 * RHO * V] * 3 + [0.0] * 3)
    F, _ = _kirchhoff(M6, v, w)
    res = sphere16.steady(-v, w, rho=RHO)
    assert np.linalg.norm(res.force_b - F) < 0.02 * np.linalg.norm(F)
    assert np.linalg.norm(res.moment_b) < 1e-3 * np.linalg.norm(v) * RHO * V


@pytest.mark.validation
def test_spheroid_munk_moment_from_the_pressure_integral():
    """Prolate spheroid 5:1 at 5° and 15° incidence, 24x24: the pressure-integral pitching
    moment equals Munk's (k2 - k1) ρV U² sinα cosα (Lamb's k1, k2) within 3 % (measured
    0.7 %); the force is zero (< 1e-3 of ½ρU²πb²)."""
    a, b = 5.0, 1.0
    k1, k2, _ = _lamb_prolate(a, b)
    V = 4 / 3 * np.pi * a * b * b
    body = PanelBody(ellipsoid(a, b, b, 24, 24))
    U = 2.0
    for alpha in np.radians([5.0, 15.0]):
        v = U * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
        res = body.steady(-v, rho=RHO)
        munk = (k2 - k1) * RHO * V * U**2 * np.sin(alpha) * np.cos(alpha)
        assert res.moment_b[1] == pytest.approx(munk, rel=0.03)
        assert np.linalg.norm(res.force_b) < 1e-3 * 0.5 * RHO * U**2 * np.pi * b * b


@pytest.mark.validation
def test_spheroid_translating_and_rotating_converges_to_kirchhoff():
    """Prolate spheroid 5:1 with v = (2, 0.1, 0.3), ω = (0.1, 0.4, -0.2), against Kirchhoff with
    Lamb's added masses: the moment within 1 % at 32x32 (measured 0.44 %); the force error
    |ΔF| = 1.64, 0.75, 0.42 at 16x16, 24x24, 32x32 against |F| = 3.8 (mostly the small axial
    impulse m11 v_x turned by ω, a residue of much larger panel forces) falls at order >= 1.8
    (measured 1.93, 1.97)."""
    a, b = 5.0, 1.0
    k1, k2, kr = _lamb_prolate(a, b)
    V = 4 / 3 * np.pi * a * b * b
    I = V * (a * a + b * b) / 5
    M6 = RHO * np.diag([k1 * V, k2 * V, k2 * V, 0.0, kr * I, kr * I])
    v, w = np.array([2.0, 0.1, 0.3]), np.array([0.1, 0.4, -0.2])
    F, Mom = _kirchhoff(M6, v, w)
    err = []
    for n in (16, 24, 32):
        res = PanelBody(ellipsoid(a, b, b, n, n)).steady(-v, w, rho=RHO)
        err.append(np.linalg.norm(res.force_b - F))
    order = np.log(np.array(err[:-1]) / err[1:]) / np.log(np.array([24 / 16, 32 / 24]))
    assert (order > 1.8).all(), (err, order)
    assert np.linalg.norm(res.moment_b - Mom) < 0.01 * np.linalg.norm(Mom)


@pytest.mark.validation
def test_hawkmoth_body_added_mass_is_mesh_independent(hawkmoth):
    """The model's body from two independent meshes, body_mesh 40x24 (cosine stations, 960
    panels) and the URDF's STL (41 uniform stations, 1872 triangles): the diagonal of the 6x6
    added mass agrees within 3 % on the small axial term (measured 1.4 %, like Lamb's k1 the
    least accurate one) and 1 % on the others (measured 0.4 %); the matrix is symmetric
    positive semi-definite; roll about the axis of revolution is < 1e-3 of pitch (0 exactly
    for body_mesh, whose quads are axisymmetric)."""
    from insectdyn.aero.mesh import body_mesh

    stl = Path(__file__).resolve().parents[2] / "urdf" / "meshes" / "body.stl"
    rho = hawkmoth.params.air_density
    A = PanelBody(body_mesh(hawkmoth, 40, 24)).added_mass(rho)
    B = PanelBody(SurfaceMesh.from_stl(stl)).added_mass(rho)
    assert A[0, 0] == pytest.approx(B[0, 0], rel=0.03)
    keep = [1, 2, 4, 5]
    np.testing.assert_allclose(np.diag(A)[keep], np.diag(B)[keep], rtol=0.01)
    for M in (A, B):
        ev = np.linalg.eigvalsh(M)
        assert ev.min() > -1e-9 * ev.max()
        assert abs(M[3, 3]) < 1e-3 * M[4, 4]  # 4e-5 for the STL's split quads


@pytest.mark.validation
def test_hawkmoth_body_munk_moment_matches_its_added_mass(hawkmoth):
    """The model's body (40x24) at 2 m/s and 5°, 20° incidence: the pressure-integral pitching
    moment equals Kirchhoff's -v × (M v) with the body's own 6x6 added mass within 1 %
    (measured 0.34 %) — the two paths the qs+body model and a coupled model take."""
    from insectdyn.aero.mesh import body_mesh

    rho = hawkmoth.params.air_density
    body = PanelBody(body_mesh(hawkmoth, 40, 24))
    M6 = body.added_mass(rho)
    for alpha in np.radians([5.0, 20.0]):
        v = 2.0 * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
        _, munk = _kirchhoff(M6, v, np.zeros(3))
        res = body.steady(-v, rho=rho)
        assert res.moment_b[1] == pytest.approx(munk[1], rel=0.01)
        assert abs(res.moment_b[0]) + abs(res.moment_b[2]) < 1e-9 * abs(munk[1])


# ---------------------------------------------------------------------------- unsteady


@pytest.mark.validation
def test_sphere_accelerating_from_rest_feels_its_added_mass(sphere16):
    """v = a t along an oblique axis from rest: the eq. 11 pressure integral (∂Φ/∂t = -dμ/dt by
    BDF2) gives F = -½ρV a within 2 % (measured 0.9 %) from the second step on."""
    u = np.array([1.0, 0.5, -0.3]) / np.linalg.norm([1.0, 0.5, -0.3])
    acc, dt = 2.0, 0.01
    V = 4 / 3 * np.pi
    st = sphere16.unsteady(rho=RHO)
    for k in range(5):
        res = st.step(k * dt, acc * k * dt * u)
    np.testing.assert_allclose(res.force_b, -0.5 * RHO * V * acc * u, rtol=0.02)


@pytest.mark.validation
def test_sphere_oscillating_feels_its_added_mass(sphere16):
    """v = V0 sin ωt, 40 steps a period: max |F + ½ρV dv/dt| over the 2nd and 3rd periods below
    2 % of ½ρV V0 ω (measured 0.37 %: BDF2 and the 16x32 mesh)."""
    u = np.array([0.2, -1.0, 0.4]) / np.linalg.norm([0.2, -1.0, 0.4])
    w, n = 2 * np.pi * 5.0, 40
    dt = 2 * np.pi / w / n
    V = 4 / 3 * np.pi
    st = sphere16.unsteady(rho=RHO)
    err = 0.0
    for k in range(3 * n):
        t = k * dt
        res = st.step(t, 0.7 * np.sin(w * t) * u)
        if k >= n:
            ref = -0.5 * RHO * V * 0.7 * w * np.cos(w * t) * u
            err = max(err, np.linalg.norm(res.force_b - ref))
    assert err < 0.02 * 0.5 * RHO * V * 0.7 * w


# ---------------------------------------------------------------------------- coupling hooks


@pytest.mark.validation
def test_induced_flow_of_a_moving_sphere_is_the_dipole(sphere16):
    """Outside: the body's sources and doublets induce the dipole of a sphere moving at U,
    Φ = -U R³ cosθ/(2 r²), within 2 % at r = 1.5 R and 3 R (measured 1.1 %, 1.4 %: the dipole moment
    carries the 1 % added-mass error of 16x32 panels); inside, Φ_i = 0 (eq. 3) to 1e-3 of
    U R.  The influence matrices reproduce the direct sums to round-off."""
    U = 1.5
    res = sphere16.steady((-U, 0.0, 0.0), rho=RHO)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(20, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    for r in (1.5, 3.0):
        p = r * d
        v = sphere16.induced_velocity(p, res.sigma, res.mu)
        cos_t = d[:, 0]
        # ∇ of -U cosθ/(2 r²) = -U/(2 r³) (x̂ - 3 cosθ r̂)
        v_ref = -U / (2 * r**3) * (np.array([1.0, 0, 0]) - 3 * cos_t[:, None] * d)
        assert np.abs(v - v_ref).max() < 0.02 * np.abs(v_ref).max()
        phi = sphere16.induced_potential(p, res.sigma, res.mu)
        np.testing.assert_allclose(phi, -U * cos_t / (2 * r**2), atol=0.02 * U / (2 * r**2))
    inside = 0.5 * d
    assert np.abs(sphere16.induced_potential(inside, res.sigma, res.mu)).max() < 1e-3 * U
    S, D, VS, VD = sphere16.influence(1.5 * d)
    np.testing.assert_allclose(S @ res.sigma + D @ res.mu,
                               sphere16.induced_potential(1.5 * d, res.sigma, res.mu),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.einsum("mnk,n->mk", VS, res.sigma)
                               + np.einsum("mnk,n->mk", VD, res.mu),
                               sphere16.induced_velocity(1.5 * d, res.sigma, res.mu),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.validation
def test_uniform_stream_as_extra_potential_reproduces_the_steady_flow(sphere16):
    """A body at rest in an external potential W·x (what a coupled model passes as
    ``extra_potential``) sees the same surface flow as the body moving at -W.  16x32 panels:
    surface velocities agree within 1.5 % of |W| beyond the first two panel rows at each pole
    (measured 0.9 %) and within 5 % everywhere (3.6 % on the pole fans, see
    docs/validation/panel.md: cross-flow at the fan triangles is first-order accurate)."""
    W = np.array([-1.0, 0.3, 0.2])
    ref = sphere16.steady(W, rho=RHO)
    st = sphere16.unsteady(rho=RHO)
    res = st.step(0.0, np.zeros(3), extra_potential=sphere16.mesh.centroids @ W)
    err = np.linalg.norm(res.surface_velocity - ref.surface_velocity, axis=1)
    assert err[_away_from_poles(sphere16.mesh, 16)].max() < 0.015 * np.linalg.norm(W)
    assert err.max() < 0.05 * np.linalg.norm(W)


def test_bad_inputs_raise_parameter_error(sphere16):
    with pytest.raises(ParameterError, match="freestream_b"):
        sphere16.steady((np.nan, 0.0, 0.0), rho=RHO)
    with pytest.raises(ParameterError, match="non-zero"):
        sphere16.steady((0.0, 0.0, 0.0), rho=RHO)
    with pytest.raises(ParameterError, match="rho"):
        sphere16.added_mass(-1.0)
    with pytest.raises(ParameterError, match="SurfaceMesh"):
        PanelBody(np.zeros((4, 3)))
    st = sphere16.unsteady(rho=RHO)
    bad = np.zeros(sphere16.mesh.n_panels)
    bad[3] = np.nan
    with pytest.raises(ParameterError, match="extra_potential"):
        st.step(0.0, np.zeros(3), extra_potential=bad)
    st.step(0.0, np.zeros(3))
    with pytest.raises(ParameterError, match="t must increase"):
        st.step(0.0, np.zeros(3))
    with pytest.raises(ParameterError, match="points"):
        sphere16.induced_velocity(np.full((2, 3), np.inf), np.zeros(512), np.zeros(512))
    with pytest.raises(ParameterError, match="sigma"):
        sphere16.induced_potential(np.ones((2, 3)), np.zeros(511), np.zeros(512))


def test_mirror_pairs_and_the_half_system(hawkmoth):
    """The body mesh's mirror pairing in y = 0 (with and without panels the plane cuts in two,
    n_circ = 8 and 6) and the reduced Dirichlet system of a symmetric potential
    (PanelBody.half_system): its μ equals the full LU solve to 1e-12 relative.  A mesh
    moved off the plane has no pairing."""
    from insectdyn.aero.mesh import body_mesh
    from insectdyn.aero.panel import mirror_panels

    flip = np.array([1.0, -1.0, 1.0])
    for n_circ in (8, 6):
        body = PanelBody(body_mesh(hawkmoth, 12, n_circ))
        m = body.mesh
        k = mirror_panels(m)
        assert np.array_equal(k[k], np.arange(m.n_panels))
        np.testing.assert_allclose(m.centroids[k], m.centroids * flip, atol=1e-15)
        assert (k == np.arange(m.n_panels)).any() == (n_circ == 6)
        rep, orbit, inv = body.half_system()
        assert len(rep) == len(np.unique(orbit)) and np.array_equal(orbit[k], orbit)
        # a symmetric extra potential: a pair of point sources at y = ±5 mm
        s = np.array([0.01, 0.005, 0.004])
        phi = sum(1e-3 / np.linalg.norm(m.centroids - s * f, axis=1) for f in (1.0, flip))
        full = body.solve_mu(np.zeros(m.n_panels), phi)
        half = -(inv @ phi[rep])[orbit]
        assert np.abs(half - full).max() < 1e-12 * np.abs(full).max()
    moved = body_mesh(hawkmoth, 12, 8)
    moved = SurfaceMesh(moved.vertices + [0.0, 1e-4, 0.0], moved.panels)
    assert mirror_panels(moved) is None and PanelBody(moved).half_system() is None


def test_clustered_body_velocity_converges_to_the_panel_sum(hawkmoth):
    """The body's velocity by panel clusters (PanelBody.induced_velocity(theta), the coupled
    model's body-on-wake path) against the panel-by-panel sum, at wake-like points 1-40 cm
    from a body at incidence and pitching: the error falls by more than 3 each time the
    opening criterion θ halves (second order or better; measured 11 and 13) and is below
    2e-4 of the largest velocity at θ = 0.1 (measured 1.6e-4; the per-panel far field's own
    error against exact panels is 3.0e-4 at these points)."""
    from insectdyn.aero.mesh import body_mesh

    body = PanelBody(body_mesh(hawkmoth, 32, 20))
    st = body.steady(np.array([-4.0, 0.0, 0.5]), np.array([0.0, 3.0, 0.0]), rho=1.2)
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-0.45, 0.05, 1500), rng.uniform(-0.05, 0.05, 1500),
                rng.uniform(-0.04, 0.04, 1500)]
    pts = pts[~np.all(np.abs(pts) < [0.035, 0.01, 0.01], axis=1)]
    ref = body.induced_velocity(pts, st.sigma, st.mu)
    scale = np.linalg.norm(ref, axis=1).max()
    err = [np.abs(body.induced_velocity(pts, st.sigma, st.mu, th) - ref).max() / scale
           for th in (0.4, 0.2, 0.1)]
    assert err[0] > 3 * err[1] > 9 * err[2]
    assert err[2] < 2e-4


def test_coupling_building_blocks_equal_their_definitions(hawkmoth):
    """The coupled model's per-step shortcuts against what they replace, to round-off:
    ``sources`` (σ = n·v of ``body_velocity``), ``motion_response`` (S g and μ solving
    D μ = -S g for a motion) and ``normal_velocity_coupling`` (the contractions of
    ``velocity_matrices`` with the points' normals, the sources and a μ), at points from the
    wing root to 5 cm."""
    from insectdyn.aero.mesh import body_mesh

    body = PanelBody(body_mesh(hawkmoth, 24, 16))
    sg, mu6 = body.motion_response()
    u6 = np.array([-3.0, 0.2, 0.4, 1.5, -4.0, 0.7])
    sigma = np.einsum("ij,ij->i", body.mesh.normals, body.body_velocity(u6[:3], u6[3:]))
    S, D = body.influence_matrices
    assert np.abs(body.sources(u6[:3], u6[3:]) - sigma).max() < 1e-13 * np.abs(sigma).max()
    assert np.abs(sg @ u6 - S @ sigma).max() < 1e-12 * np.abs(S @ sigma).max()
    mu = body.solve_mu(sigma)
    assert np.abs(mu6 @ u6 - mu).max() < 1e-11 * np.abs(mu).max()
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(-0.01, 0.01, 40), rng.uniform(0.003, 0.05, 40),
                rng.uniform(-0.006, 0.006, 40)]
    nrm = rng.standard_normal((40, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    A, us, vd = pk.normal_velocity_coupling(pts, nrm, sigma, *body._geo, body._mom)
    VS, VD = pk.velocity_matrices(pts, *body._geo, body._mom)
    assert np.abs(A - np.einsum("ijk,ik->ij", VD, nrm)).max() < 1e-13 * np.abs(A).max()
    ref = np.einsum("ijk,j->ik", VS, sigma)
    assert np.abs(us - ref).max() < 1e-13 * np.abs(ref).max()
    ref = np.einsum("ijk,j->ik", VD, mu)
    got = (vd.reshape(-1, len(mu)) @ mu).reshape(-1, 3)
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()
