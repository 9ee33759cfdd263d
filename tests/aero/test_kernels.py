"""Numba kernels against analytic Biot--Savart results and the plain-numpy reference."""

import math

import numpy as np
import pytest

from insectdyn.aero import kernels
from insectdyn.aero import numpy_reference as ref

REL = 1e-12  # numba vs numpy: same formula, different operation order -> round-off only


def _rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.fixture(scope="module")
def random_segments():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(300, 3))
    b = a + 0.3 * rng.normal(size=(300, 3))
    g = rng.normal(size=300)
    rc2 = rng.uniform(1e-4, 1e-2, size=300)
    pts = rng.normal(size=(200, 3)) * 2.0
    return pts, a, b, g, rc2


def test_induced_velocity_equals_numpy_reference(random_segments):
    pts, a, b, g, rc2 = random_segments
    u = kernels.induced_velocity(pts, a, b, g, rc2)
    assert _rel_err(u, ref.segment_velocity(pts, a, b, g, rc2)) < REL


def test_parallel_and_serial_paths_agree(random_segments):
    pts, a, b, g, rc2 = random_segments
    soa = kernels.pack_segments(a, b, g, rc2)
    big = np.repeat(pts, 10, axis=0)  # above the parallel threshold
    assert big.shape[0] * soa.shape[1] >= kernels._PARALLEL_WORK
    u_par = kernels.induced_velocity_soa(big, soa)
    u_ser = kernels.induced_velocity_soa(pts, soa)
    assert pts.shape[0] * soa.shape[1] < kernels._PARALLEL_WORK
    assert _rel_err(u_par[::10], u_ser) < REL


def test_single_segment_function_matches_block(random_segments):
    pts, a, b, g, rc2 = random_segments
    u = kernels.segment_velocity(pts[0], a[0], b[0], g[0], rc2[0])
    assert _rel_err(u, ref.segment_velocity(pts[:1], a[:1], b[:1], g[:1], rc2[:1])[0]) < REL


@pytest.mark.validation
def test_long_segment_is_a_vatistas_line_vortex():
    """Mid-plane of a long segment: u = Gamma/(2 pi) h / sqrt(rc^4 + h^4) (Vatistas n = 2),
    i.e. Gamma/(2 pi h) outside the core; the segment's finite length L gives a relative
    deficit 1 - L/sqrt(L^2 + 4h^2) ~ 2 h^2 / L^2 (the cos terms of K&P eq. 10.115)."""
    half = 1e3
    gam, rc = 2.0, 0.1
    for h in (0.05, 0.1, 0.3, 3.0):
        u = kernels.segment_velocity(np.array([0.0, h, 0.0]), np.array([-half, 0.0, 0.0]),
                                     np.array([half, 0.0, 0.0]), gam, rc**2)
        exact = gam / (2 * np.pi) * h / math.sqrt(rc**4 + h**4) * half / math.hypot(half, h)
        assert u[2] == pytest.approx(exact, rel=1e-12)
        assert abs(u[0]) + abs(u[1]) < 1e-15 * abs(exact)


@pytest.mark.validation
def test_square_ring_centre_velocity():
    """Centre of a square ring of side a: |u| = 2 sqrt(2) Gamma / (pi a) along the normal
    (four segments, each Gamma/(4 pi a/2) (cos 45 + cos 45))."""
    a, gam = 0.4, 1.3
    grid = np.array([[[0, 0, 0], [0, a, 0]], [[-a, 0, 0], [-a, a, 0]]], dtype=float)
    centre = np.array([[-a / 2, a / 2, 0.0]])
    w = kernels.ring_influence_matrix(centre, np.array([[0.0, 0.0, 1.0]]), grid, gam, 1e-20)
    # Positive circulation of the lattice convention is a downwash (-normal) inside the ring.
    assert w[0, 0] == pytest.approx(-2 * math.sqrt(2) * gam / (np.pi * a), rel=1e-13)


def test_singular_points_give_zero_not_nan():
    a, b = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]])
    g, rc2 = np.array([1.0]), np.array([0.0])  # no core at all
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [-3.0, 0, 0]])  # ends, line
    u = kernels.induced_velocity(pts, a, b, g, rc2)
    assert np.all(u == 0.0)
    # A zero-length segment induces nothing.
    assert np.all(kernels.induced_velocity(pts + 0.3, a, a, g, rc2) == 0.0)
    # With a core, a point on the segment itself is regular (and zero by symmetry).
    u = kernels.induced_velocity(np.array([[0.5, 0, 0]]), a, b, g, np.array([1e-4]))
    assert np.all(np.isfinite(u)) and np.all(u == 0.0)


def test_core_bounds_the_velocity_near_a_segment():
    a, b = np.array([[-1.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]])
    rc = 0.01
    h = np.geomspace(1e-8, 1.0, 60)
    pts = np.stack([np.zeros_like(h), h, np.zeros_like(h)], axis=1)
    u = np.linalg.norm(kernels.induced_velocity(pts, a, b, np.ones(1), np.array([rc**2])),
                       axis=1)
    # Vatistas n = 2 maximum, Gamma / (2 pi rc) / sqrt(2) at h = rc, never exceeded.
    assert u.max() <= 1 / (2 * np.pi * rc) / math.sqrt(2) * (1 + 1e-9)
    assert u[0] < 1e-3  # solid-body rotation inside the core


def test_ring_influence_matrix_equals_reference():
    rng = np.random.default_rng(2)
    grid = np.zeros((4, 5, 3))
    grid[..., 0] = -np.arange(4)[:, None] * 0.25
    grid[..., 1] = np.arange(5)[None, :] * 0.3
    grid += 0.02 * rng.normal(size=grid.shape)
    pts = rng.normal(size=(15, 3))
    nrm = rng.normal(size=(15, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    for sign in (1.0, -1.0):
        for mirror in (False, True):
            a = kernels.ring_influence_matrix(pts, nrm, grid, sign, 1e-6, mirror)
            b = ref.ring_influence_matrix(pts, nrm, grid, sign, 1e-6, mirror)
            assert _rel_err(a, b) < REL


def test_merged_sheet_legs_equal_ring_by_ring_sum():
    """Merged legs carry differences of ring circulations; with equal cores the field equals
    the sum over every ring's four legs (K&P sec. 13.6)."""
    rng = np.random.default_rng(3)
    nr, ncol = 5, 4
    verts = np.zeros((nr + 1, ncol + 1, 3))
    verts[..., 0] = -np.arange(nr + 1)[:, None] * 0.2
    verts[..., 1] = np.arange(ncol + 1)[None, :] * 0.25
    verts += 0.02 * rng.normal(size=verts.shape)
    gam = rng.normal(size=(nr, ncol))
    rc2 = 1e-3
    pts = rng.normal(size=(40, 3))
    for sign in (1.0, -1.0):
        for mirror in (False, True):
            m = kernels.sheet_segment_count(nr, ncol)
            soa = np.empty((kernels.SOA_ROWS, m))
            end = kernels.pack_sheet_segments(verts, gam, sign, np.zeros(nr + 1), rc2, 0.0,
                                              0.0, rc2, soa, 0, mirror)
            assert end == m
            u = kernels.induced_velocity_soa(pts, soa)
            v = verts * np.array([1.0, -1.0, 1.0]) if mirror else verts
            a, b, g = ref.ring_legs(v, gam, -sign if mirror else sign)
            u_ref = ref.segment_velocity(pts, a, b, g, np.full(len(g), rc2))
            assert _rel_err(u, u_ref) < 1e-11  # a longer sum: a little more round-off


def test_core_growth_of_packed_wake_legs():
    """rc^2 = r0^2 + 4 a_L nu (1 + a1 |Gamma| / nu) t per leg, with the leg's age."""
    verts = np.zeros((3, 2, 3))
    verts[:, 1, 1] = 1.0
    verts[:, :, 0] = -np.arange(3)[:, None]
    gam = np.array([[2.0], [0.5]])
    ages = np.array([0.0, 0.1, 0.3])
    r0sq, growth, squire, first = 1e-4, 4 * 1.25643 * 1.5e-5, 1e-4 / 1.5e-5, 1e-12
    soa = np.empty((kernels.SOA_ROWS, kernels.sheet_segment_count(2, 1)))
    kernels.pack_sheet_segments(verts, gam, 1.0, ages, r0sq, growth, squire, first, soa, 0,
                                False)
    # spanwise legs: rows 0, 1, 2 (strengths -2, 2-0.5, 0.5); chordwise: rows 0-1 x 2 columns
    assert soa[7, 0] == first
    assert soa[7, 1] == pytest.approx(r0sq + growth * (1 + squire * 1.5) * 0.1, rel=1e-14)
    assert soa[7, 2] == pytest.approx(r0sq + growth * (1 + squire * 0.5) * 0.3, rel=1e-14)
    assert soa[7, 3] == pytest.approx(r0sq + growth * (1 + squire * 2.0) * 0.05, rel=1e-14)
    assert soa[7, 5] == pytest.approx(r0sq + growth * (1 + squire * 0.5) * 0.2, rel=1e-14)


def test_dense_lu_solve_matches_numpy():
    rng = np.random.default_rng(4)
    for n in (1, 7, 60):
        a = rng.normal(size=(n, n)) + n * np.eye(n) * rng.choice([-1, 1], size=n)
        a = a[rng.permutation(n)]  # pivoting needed
        b = rng.normal(size=n)
        x, res = kernels.solve_dense(a, b)
        assert _rel_err(x, np.linalg.solve(a, b)) < 1e-12
        assert res < 1e-13
        lu, piv = kernels.lu_factor(a)
        bb = rng.normal(size=(n, 3))
        assert _rel_err(kernels.lu_solve(lu, piv, bb), np.linalg.solve(a, bb)) < 1e-12


def test_singular_system_reports_infinite_residual():
    a = np.ones((3, 3))
    _, res = kernels.solve_dense(a, np.array([1.0, 2.0, 3.0]))
    assert not res < 1.0


def _random_sheet(rng, nr, ncol, x0):
    verts = np.zeros((nr + 1, ncol + 1, 3))
    verts[..., 0] = x0 - np.arange(nr + 1)[:, None] * 0.2
    verts[..., 1] = np.arange(ncol + 1)[None, :] * 0.25
    verts += 0.02 * rng.normal(size=verts.shape)
    return verts, rng.normal(size=(nr, ncol))


@pytest.mark.parametrize("scully", [False, True])
def test_vertex_sheet_kernel_equals_ring_by_ring_reference(scully):
    """Vertex-based evaluation of several sheets (different row lengths, a mirror image, a
    core floor) equals the textbook ring-by-ring sum of the numpy reference."""
    rng = np.random.default_rng(5)
    sheets = [(*_random_sheet(rng, 5, 4, 0.0), 1.0, False),
              (*_random_sheet(rng, 3, 6, 0.4), -1.0, True)]
    rc2, floor = 1e-3, 2e-3
    nv = sum(kernels.sheet_vertex_count(*g.shape) for _, g, _, _ in sheets)
    verts, span, chord = (np.empty((3, nv)), np.empty((kernels.LEG_ROWS, nv)),
                          np.empty((kernels.LEG_ROWS, nv)))
    blocks, v0 = [], 0
    a_all, b_all, g_all = [], [], []
    for v, gam, sign, mirror in sheets:
        nr = gam.shape[0]
        v1 = kernels.pack_sheet_vertices(v, gam, sign, np.zeros(nr + 1), rc2, 0.0, 0.0, rc2,
                                         floor, mirror, scully, verts, span, chord, v0)
        blocks.append((v0, v1, gam.shape[1] + 1))
        v0 = v1
        vm = v * np.array([1.0, -1.0, 1.0]) if mirror else v
        a, b, g = ref.ring_legs(vm, gam, -sign if mirror else sign)
        a_all.append(a)
        b_all.append(b)
        g_all.append(g)
    assert v0 == nv
    pts = rng.normal(size=(40, 3))
    a, b, g = np.concatenate(a_all), np.concatenate(b_all), np.concatenate(g_all)
    u_ref = ref.segment_velocity(pts, a, b, g, np.full(len(g), floor), scully)
    u = kernels.sheet_velocity(pts, verts, span, chord, np.array(blocks), scully)
    assert _rel_err(u, u_ref) < 1e-11  # a longer sum: a little more round-off
    big = np.repeat(pts, 1000, axis=0)  # the parallel path
    assert 2 * big.shape[0] * nv >= kernels._SHEET_PARALLEL_WORK
    u_par = kernels.sheet_velocity(big, verts, span, chord, np.array(blocks), scully)
    assert _rel_err(u_par[::1000], u) < REL


@pytest.mark.parametrize("scully", [False, True])
def test_single_precision_legs_match_double(scully):
    """The float32 leg sum (UVLMOptions.wake_precision="single"): the same velocities as the
    float64 one to ~1e-6 relative, finite (zero) on a vertex, serial equal to parallel."""
    rng = np.random.default_rng(9)
    sheets = [_random_sheet(rng, 30, 8, 0.0), _random_sheet(rng, 20, 8, 0.1)]
    nv = sum(kernels.sheet_vertex_count(*g.shape) for _, g in sheets)
    verts = np.empty((3, nv))
    legs = {dt: (np.empty((kernels.LEG_ROWS, nv), dt), np.empty((kernels.LEG_ROWS, nv), dt))
            for dt in (np.float64, np.float32)}
    for span, chord in legs.values():
        blocks, v0 = [], 0
        for v, gam in sheets:
            nr = gam.shape[0]
            v1 = kernels.pack_sheet_vertices(v, gam, 1.0, np.linspace(0, 0.1, nr + 1), 1e-3,
                                             1e-3, 1e2, 1e-4, 1e-4, False, scully, verts, span,
                                             chord, v0)
            blocks.append((v0, v1, gam.shape[1] + 1))
            v0 = v1
    blocks = np.array(blocks)
    pts = np.concatenate([verts.T, rng.normal(size=(50, 3))])  # every vertex and elsewhere
    u64 = kernels.sheet_velocity(pts, verts, *legs[np.float64], blocks, scully)
    u32 = kernels.sheet_velocity(pts, verts, *legs[np.float32], blocks, scully)
    assert np.all(np.isfinite(u32))
    assert _rel_err(u32, u64) < 1e-5
    big = np.repeat(pts, 40, axis=0)  # the parallel path
    assert 2 * big.shape[0] * nv >= kernels._SHEET_PARALLEL_WORK
    u_par = kernels.sheet_velocity(big, verts, *legs[np.float32], blocks, scully)
    np.testing.assert_array_equal(u_par[::40], u32)


def test_vertex_sheet_kernel_matches_segment_block():
    """The vertex kernel and the segment block (pack_sheet_segments) carry the same legs and
    core radii (with core growth): same velocities up to round-off."""
    rng = np.random.default_rng(6)
    verts, gam = _random_sheet(rng, 6, 5, 0.0)
    ages = np.linspace(0.0, 0.5, 7)
    r0sq, growth, squire, first = 1e-3, 4 * 1.25643 * 1.5e-5, 1e-4 / 1.5e-5, 1e-6
    m = kernels.sheet_segment_count(6, 5)
    soa = np.empty((kernels.SOA_ROWS, m))
    kernels.pack_sheet_segments(verts, gam, 1.0, ages, r0sq, growth, squire, first, soa, 0,
                                False)
    nv = kernels.sheet_vertex_count(6, 5)
    vb, sp, ch = np.empty((3, nv)), np.empty((5, nv)), np.empty((5, nv))
    kernels.pack_sheet_vertices(verts, gam, 1.0, ages, r0sq, growth, squire, first, 0.0, False,
                                False, vb, sp, ch, 0)
    pts = rng.normal(size=(30, 3)) * 0.5
    u = kernels.sheet_velocity(pts, vb, sp, ch, np.array([[0, nv, 6]]))
    assert _rel_err(u, kernels.induced_velocity_soa(pts, soa)) < REL


@pytest.mark.validation
def test_long_segment_is_a_scully_line_vortex():
    """Scully core (Vatistas n = 1): u = Gamma/(2 pi) h / (h^2 + rc^2) on the mid-plane of a
    long segment, up to the finite-length deficit ~ 2 h^2 / L^2."""
    half, gam, rc = 1e3, 2.0, 0.1
    verts = np.array([[[-half, 0.0, 0.0]], [[half, 0.0, 0.0]]])  # one chordwise leg
    vb, sp, ch = np.empty((3, 2)), np.empty((5, 2)), np.empty((5, 2))
    kernels.pack_sheet_vertices(verts, np.zeros((1, 0)), 1.0, np.zeros(2), rc**2, 0.0, 0.0,
                                rc**2, 0.0, False, True, vb, sp, ch, 0)
    ch[0, 0] = gam / (4 * np.pi)  # the single leg carries Gamma
    for h in (0.05, 0.1, 0.3, 3.0):
        u = kernels.sheet_velocity(np.array([[0.0, h, 0.0]]), vb, sp, ch,
                                   np.array([[0, 2, 1]]), True)[0]
        exact = gam / (2 * np.pi) * h / (h**2 + rc**2)
        assert abs(np.linalg.norm(u) / exact - 1) < 4 * h**2 / half**2 + 1e-12


def test_scully_ring_influence_matrix_equals_reference():
    rng = np.random.default_rng(7)
    grid, _ = _random_sheet(rng, 3, 4, 0.0)
    pts = rng.normal(size=(12, 3))
    nrm = rng.normal(size=(12, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    for mirror in (False, True):
        a = kernels.ring_influence_matrix(pts, nrm, grid, 1.0, 1e-3, mirror, scully=True)
        b = ref.ring_influence_matrix(pts, nrm, grid, 1.0, 1e-3, mirror, scully=True)
        assert _rel_err(a, b) < REL
