"""Stateless numba kernels of the vortex-lattice method.

Everything here is a pure function of contiguous float64 arrays; the solver in
:mod:`insectdyn.aero.uvlm` keeps all state.  The kernels are

* :func:`segment_velocity` -- Biot--Savart law of one straight vortex segment with a finite
  (Vatistas ``n = 2``) core, Katz & Plotkin (2001) eq. 10.115 times the core factor;
* :func:`induced_velocity` -- velocity induced by many segments at many points (``prange`` over
  the points, the inner loop over a structure-of-arrays block so that it vectorises);
* :func:`ring_influence_matrix` -- normal-wash of unit vortex rings of a structured ring grid at
  collocation points (Katz & Plotkin 2001, sec. 12.3, the ``a_KL`` coefficients);
* :func:`pack_sheet_segments` -- the net (merged) segments of a structured vortex-ring sheet
  (wing lattice or wake) with their core radii, written into the structure-of-arrays block;
* :func:`pack_sheet_vertices` / :func:`sheet_velocity` -- the same sheets evaluated per vertex
  (the solver's hot path): point-to-vertex offsets and lengths once per vertex, one division
  (Scully) or one division and one square root (Vatistas n = 2) per merged leg.

``scully`` flags select the Scully core ``h^2 / (h^2 + rc^2)`` (Vatistas n = 1, Ptera
Software's profile) instead of the default below.

Core model.  A segment of circulation ``Gamma`` from ``A`` to ``B`` induces at ``P``
(``r1 = P - A``, ``r2 = P - B``, ``r0 = B - A``, ``h = |r1 x r2| / |r0|`` the distance from the
line)::

    u = Gamma/(4 pi) * (r1 x r2)/|r1 x r2|^2 * r0.(r1/|r1| - r2/|r2|) * h^2/sqrt(rc^4 + h^4)

The last factor is Vatistas' ``n = 2`` profile (Vatistas, Kozel & Mih 1991, Exp. Fluids 11:73),
a close rational fit of the Lamb--Oseen vortex whose radius of maximum swirl is ``rc``.  Written
over a common denominator it is evaluated as::

    u = Gamma/(4 pi) * (r1 x r2) * [(r0.r1) q2 - (r0.r2) q1] / (q1 q2),
    q_k = sqrt(|r_k|^2 X),  X = |r1 x r2|^4 + rc^4 |r0|^4

(two square roots and one division per interaction), finite wherever ``rc > 0``; a point on a
segment end or on the segment's line gives exactly zero (the cross product vanishes and the
denominator is floored at ``_TINY``).

Floating point.  The kernels are compiled with the ``reassoc``/``contract``/``arcp``/``nsz``
fast-math flags only, which allow the inner sum to vectorise but keep NaN and infinity
semantics, so that a blowing-up wake is still detected by the solver.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "SOA_ROWS",
    "induced_velocity",
    "induced_velocity_soa",
    "LEG_ROWS",
    "lu_factor",
    "lu_solve",
    "pack_segments",
    "pack_sheet_segments",
    "pack_sheet_vertices",
    "ring_influence_matrix",
    "residual",
    "segment_velocity",
    "sheet_segment_count",
    "sheet_velocity",
    "sheet_vertex_count",
    "solve_dense",
]

#: Rows of the structure-of-arrays segment block: ax, ay, az, bx, by, bz, Gamma/(4 pi), rc^2,
#: |B - A|^2.
SOA_ROWS = 9
# error_model="numpy": IEEE division (inf/NaN, no Python ZeroDivisionError branch in the loops).
_FASTMATH = {"reassoc", "contract", "arcp", "nsz"}
_TINY = 1e-300
_TINY_SINGLE = 1e-37  # the floor in float32 (smallest normal 1.2e-38)
_INV_4PI = 1.0 / (4.0 * math.pi)
_POINT_BLOCK = 4
_PARALLEL_WORK = 400_000
# Sheet calls go parallel only from ~1.5 ms of work: on a shared machine every parallel region
# can wait for a descheduled thread, and the solver's small per-step calls (collocation points)
# ran slower in parallel than serially (8x12 pair, load 3 on 2 cores: 2.8 s on two threads with
# them parallel, 2.2 s with only the wake convection parallel). The same pair on two threads,
# idle and beside one busy core (fourteenth session; the loads the same to the bit): 4e6
# 1.64 s / 2.81 s, 1e6 1.46 / 2.78, 3e5 1.38 / 2.92, 1e5 1.37 / 3.12.
_SHEET_PARALLEL_WORK = 1_000_000


def _in_parallel(work: int, threshold: int) -> bool:
    """Whether a kernel call of ``work`` pairs runs its ``prange`` version: above ``threshold``
    and with more than one numba thread (a parallel region on one thread, as on a study's Dask
    worker, is only its overhead; in a --quick study it was within the machine's noise,
    benchmarks/README.md). Both versions compute every row the same way, so the numbers are the
    same."""
    return work >= threshold and nb.get_num_threads() > 1


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH, inline="always")
def _segment_kernel(px, py, pz, ax, ay, az, bx, by, bz, g4pi, rc2, r0sq):
    """Velocity (3 floats) of one cored segment; ``g4pi = Gamma/(4 pi)``, ``r0sq = |B-A|^2``."""
    r1x = px - ax
    r1y = py - ay
    r1z = pz - az
    r2x = px - bx
    r2y = py - by
    r2z = pz - bz
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    c2 = cx * cx + cy * cy + cz * cz
    s1 = r1x * r1x + r1y * r1y + r1z * r1z
    s2 = r2x * r2x + r2y * r2y + r2z * r2z
    r0x = bx - ax
    r0y = by - ay
    r0z = bz - az
    d1 = r0x * r1x + r0y * r1y + r0z * r1z
    d2 = r0x * r2x + r0y * r2y + r0z * r2z
    core = rc2 * r0sq
    x = c2 * c2 + core * core
    # d1/(|r1| sqrt(x)) - d2/(|r2| sqrt(x)) over a common denominator: two square roots and
    # one division, the fewest operations on the (shared) divide/sqrt unit.
    q1 = math.sqrt(s1 * x)
    q2 = math.sqrt(s2 * x)
    f = g4pi * (d1 * q2 - d2 * q1) / max(q1 * q2, _TINY)
    return f * cx, f * cy, f * cz


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def segment_velocity(point, start, end, gamma, core_radius_sq):
    """Velocity (3,) induced at ``point`` by one segment ``start -> end`` of circulation ``gamma``
    with core radius squared ``core_radius_sq`` (Katz & Plotkin eq. 10.115, Vatistas core)."""
    r0sq = (end[0] - start[0]) ** 2 + (end[1] - start[1]) ** 2 + (end[2] - start[2]) ** 2
    ux, uy, uz = _segment_kernel(
        point[0], point[1], point[2], start[0], start[1], start[2],
        end[0], end[1], end[2], gamma * _INV_4PI, core_radius_sq, r0sq,
    )
    out = np.empty(3)
    out[0] = ux
    out[1] = uy
    out[2] = uz
    return out


@nb.njit(cache=True, error_model="numpy")
def pack_segments(start, end, gamma, core_radius_sq):
    """Structure-of-arrays block (SOA_ROWS, M) of segments given as (M,3),(M,3),(M,),(M,)."""
    m = start.shape[0]
    soa = np.empty((SOA_ROWS, m))
    for s in range(m):
        for d in range(3):
            soa[d, s] = start[s, d]
            soa[3 + d, s] = end[s, d]
        soa[6, s] = gamma[s] * _INV_4PI
        soa[7, s] = core_radius_sq[s]
        soa[8, s] = ((end[s, 0] - start[s, 0]) ** 2 + (end[s, 1] - start[s, 1]) ** 2
                     + (end[s, 2] - start[s, 2]) ** 2)
    return soa


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _velocity_rows(points, soa, min_core_radius_sq, out, i0, i1):
    """Rows i0..i1-1 of :func:`induced_velocity_soa` (the vectorised inner loop)."""
    nseg = soa.shape[1]
    ax = soa[0]
    ay = soa[1]
    az = soa[2]
    bx = soa[3]
    by = soa[4]
    bz = soa[5]
    g4 = soa[6]
    rc2 = soa[7]
    r0sq = soa[8]
    for i in range(i0, i1):
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for s in range(nseg):
            vx, vy, vz = _segment_kernel(
                px, py, pz, ax[s], ay[s], az[s], bx[s], by[s], bz[s], g4[s],
                max(rc2[s], min_core_radius_sq), r0sq[s],
            )
            ux += vx
            uy += vy
            uz += vz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _velocity_parallel(points, soa, min_core_radius_sq, out):
    npts = points.shape[0]
    nblocks = (npts + _POINT_BLOCK - 1) // _POINT_BLOCK
    for b in nb.prange(nblocks):
        _velocity_rows(points, soa, min_core_radius_sq, out, b * _POINT_BLOCK,
                       min(npts, (b + 1) * _POINT_BLOCK))


def induced_velocity_soa(points, soa, min_core_radius_sq=0.0):
    """Velocity (P,3) induced at ``points`` (P,3) by the segments of the block ``soa``.

    ``min_core_radius_sq`` floors every segment's core.  Work above ``_PARALLEL_WORK``
    point-segment pairs runs in parallel (``prange`` over point blocks); smaller calls run on
    one thread, which avoids the latency of a parallel region on a busy machine.
    """
    out = np.zeros((points.shape[0], 3))
    if _in_parallel(points.shape[0] * soa.shape[1], _PARALLEL_WORK):
        _velocity_parallel(points, soa, float(min_core_radius_sq), out)
    else:
        _velocity_rows(points, soa, float(min_core_radius_sq), out, 0, points.shape[0])
    return out


def induced_velocity(points, start, end, gamma, core_radius_sq, min_core_radius_sq=0.0):
    """Velocity (P,3) induced at ``points`` by segments ``start[s] -> end[s]`` (M,3) of
    circulation ``gamma`` (M,) and core radius squared ``core_radius_sq`` (M,)."""
    soa = pack_segments(
        np.ascontiguousarray(start, dtype=np.float64),
        np.ascontiguousarray(end, dtype=np.float64),
        np.ascontiguousarray(gamma, dtype=np.float64),
        np.ascontiguousarray(core_radius_sq, dtype=np.float64),
    )
    return induced_velocity_soa(
        np.ascontiguousarray(points, dtype=np.float64), soa, float(min_core_radius_sq)
    )


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH, inline="always")
def _leg_r(r1x, r1y, r1z, n1, r2x, r2y, r2z, n2, g4pi, rc2, scully):
    """Cored segment velocity from the vertex offsets r1 = P - A, r2 = P - B (|r| = n);
    ``scully``: Scully core h^2/(h^2 + rc^2) instead of Vatistas n = 2."""
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    c2 = cx * cx + cy * cy + cz * cz
    r0x = r1x - r2x
    r0y = r1y - r2y
    r0z = r1z - r2z
    d1 = r0x * r1x + r0y * r1y + r0z * r1z
    d2 = r0x * r2x + r0y * r2y + r0z * r2z
    core = rc2 * (r0x * r0x + r0y * r0y + r0z * r0z)
    x = c2 + core if scully else math.sqrt(c2 * c2 + core * core)
    f = g4pi * (d1 * n2 - d2 * n1) / max(n1 * n2 * x, _TINY)
    return f * cx, f * cy, f * cz


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _influence_rows(points, normals, ring_grid, sign, core_radius_sq, mirror_y, scully, out,
                    p0, p1):
    """Rows p0..p1-1 of :func:`ring_influence_matrix`."""
    nr = ring_grid.shape[0]
    nq = ring_grid.shape[1]
    nc = nr - 1
    ns = nq - 1
    g = -sign * _INV_4PI if mirror_y else sign * _INV_4PI
    ysign = -1.0 if mirror_y else 1.0
    for p in range(p0, p1):
        rx = np.empty((nr, nq))
        ry = np.empty((nr, nq))
        rz = np.empty((nr, nq))
        rs = np.empty((nr, nq))
        for a in range(nr):
            for b in range(nq):
                ex = points[p, 0] - ring_grid[a, b, 0]
                ey = points[p, 1] - ysign * ring_grid[a, b, 1]
                ez = points[p, 2] - ring_grid[a, b, 2]
                rx[a, b] = ex
                ry[a, b] = ey
                rz[a, b] = ez
                rs[a, b] = math.sqrt(ex * ex + ey * ey + ez * ez)
        nx = normals[p, 0]
        ny = normals[p, 1]
        nz = normals[p, 2]
        for i in range(nc):
            for j in range(ns):
                # v0 = (i, j+1), v1 = (i, j), v2 = (i+1, j), v3 = (i+1, j+1)
                ux, uy, uz = _leg_r(rx[i, j + 1], ry[i, j + 1], rz[i, j + 1], rs[i, j + 1],
                                    rx[i, j], ry[i, j], rz[i, j], rs[i, j], g,
                                    core_radius_sq, scully)
                vx, vy, vz = _leg_r(rx[i, j], ry[i, j], rz[i, j], rs[i, j],
                                    rx[i + 1, j], ry[i + 1, j], rz[i + 1, j], rs[i + 1, j],
                                    g, core_radius_sq, scully)
                ux += vx
                uy += vy
                uz += vz
                vx, vy, vz = _leg_r(rx[i + 1, j], ry[i + 1, j], rz[i + 1, j], rs[i + 1, j],
                                    rx[i + 1, j + 1], ry[i + 1, j + 1], rz[i + 1, j + 1],
                                    rs[i + 1, j + 1], g, core_radius_sq, scully)
                ux += vx
                uy += vy
                uz += vz
                vx, vy, vz = _leg_r(rx[i + 1, j + 1], ry[i + 1, j + 1], rz[i + 1, j + 1],
                                    rs[i + 1, j + 1], rx[i, j + 1], ry[i, j + 1], rz[i, j + 1],
                                    rs[i, j + 1], g, core_radius_sq, scully)
                ux += vx
                uy += vy
                uz += vz
                out[p, i * ns + j] = ux * nx + uy * ny + uz * nz


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _influence_parallel(points, normals, ring_grid, sign, core_radius_sq, mirror_y, scully,
                        out):
    npts = points.shape[0]
    nblocks = (npts + _POINT_BLOCK - 1) // _POINT_BLOCK
    for b in nb.prange(nblocks):
        _influence_rows(points, normals, ring_grid, sign, core_radius_sq, mirror_y, scully,
                        out, b * _POINT_BLOCK, min(npts, (b + 1) * _POINT_BLOCK))


def ring_influence_matrix(points, normals, ring_grid, sign, core_radius_sq, mirror_y=False,
                          scully=False):
    """Normal-wash ``A[i, k] = n_i . u_k(P_i)`` of the unit rings of a ring grid.

    ``points``/``normals`` (N,3); ``ring_grid`` (nc+1, ns+1, 3) ring vertices; ring
    ``k = i*ns + j`` is traversed ``(i,j+1) -> (i,j) -> (i+1,j) -> (i+1,j+1)`` with circulation
    ``sign`` (the lattice orientation; see :mod:`insectdyn.aero.lattice`).  With ``mirror_y``
    the rings are the mirror images in the plane y = 0 (vertices y -> -y, circulation
    negated, because vorticity is a pseudovector), Katz & Plotkin sec. 12.3.  ``scully``:
    Scully core profile (Ptera Software's) instead of Vatistas n = 2.
    """
    # contiguous and writable: a read-only array (a lattice's frozen geometry) is another numba
    # type, and the kernel compiled once per combination (three times in a study's task)
    points, normals, ring_grid = (np.require(a, np.float64, ["C", "W"])
                                  for a in (points, normals, ring_grid))
    nc, ns = ring_grid.shape[0] - 1, ring_grid.shape[1] - 1
    out = np.empty((points.shape[0], nc * ns))
    args = (points, normals, ring_grid, float(sign), float(core_radius_sq), bool(mirror_y),
            bool(scully), out)
    if _in_parallel(4 * out.size, _PARALLEL_WORK):
        _influence_parallel(*args)
    else:
        _influence_rows(*args, 0, points.shape[0])
    return out


@nb.njit(cache=True, error_model="numpy")
def sheet_segment_count(n_rows, n_cols):
    """Number of merged segments of a sheet of ``n_rows x n_cols`` rings."""
    return (n_rows + 1) * n_cols + n_rows * (n_cols + 1)


@nb.njit(cache=True, error_model="numpy")
def pack_sheet_segments(
    vertices, gamma, sign, row_age, core0_sq, growth, squire, first_row_core_sq, out, offset,
    mirror_y,
):
    """Write the merged segments of a structured ring sheet into ``out[:, offset:]``.

    ``vertices`` (R+1, S+1, 3), ``gamma`` (R, S) ring circulations, ``sign`` the orientation.
    Ring (r, j) is traversed as in :func:`ring_influence_matrix`; the net strength of a shared
    leg is the difference of the two rings' circulations (Katz & Plotkin sec. 13.6), so every
    leg is evaluated once:

    * spanwise leg (r, j) -> (r, j+1): ``sign * (gamma[r-1, j] - gamma[r, j])``;
    * chordwise leg (r, j) -> (r+1, j): ``sign * (gamma[r, j] - gamma[r, j-1])``

    (zero outside the sheet).  Core radius squared of a leg (Squire 1965 / Lamb--Oseen growth,
    see :class:`insectdyn.aero.uvlm.UVLMOptions`)::

        rc^2 = core0_sq + growth * (1 + squire * |Gamma_leg|) * age

    with ``growth = 4 a_L nu`` and ``squire = a_1 / nu``; ``age`` is the vertex-row age
    ``row_age`` (R+1,) for spanwise legs and the mean of the two rows for chordwise legs.  The
    spanwise legs of vertex row 0 get ``first_row_core_sq`` instead: a wake's row 0 lies on
    the wing's shedding line, and its legs must have the same core as the coincident bound legs
    so that the two cancel exactly when the trailing-edge circulation is steady.
    With ``mirror_y`` the mirror image in y = 0 is written (y negated, circulation negated).
    Returns the offset after the last segment written.
    """
    nr = gamma.shape[0]
    ncol = gamma.shape[1]
    ysign = -1.0 if mirror_y else 1.0
    gsign = -sign * _INV_4PI if mirror_y else sign * _INV_4PI
    k = offset
    for r in range(nr + 1):
        for j in range(ncol):
            gprev = gamma[r - 1, j] if r > 0 else 0.0
            gcur = gamma[r, j] if r < nr else 0.0
            glegs = gprev - gcur
            if r == 0:
                k = _write_leg(vertices, r, j, r, j + 1, glegs, gsign, ysign, 0.0,
                               first_row_core_sq, 0.0, 0.0, out, k)
            else:
                k = _write_leg(vertices, r, j, r, j + 1, glegs, gsign, ysign, row_age[r],
                               core0_sq, growth, squire, out, k)
    for r in range(nr):
        age = 0.5 * (row_age[r] + row_age[r + 1])
        for j in range(ncol + 1):
            gcur = gamma[r, j] if j < ncol else 0.0
            gprev = gamma[r, j - 1] if j > 0 else 0.0
            k = _write_leg(vertices, r, j, r + 1, j, gcur - gprev, gsign, ysign, age,
                           core0_sq, growth, squire, out, k)
    return k


@nb.njit(cache=True, error_model="numpy", inline="always")
def _write_leg(vertices, ra, ja, rb, jb, gleg, gsign, ysign, age, core0_sq, growth, squire,
               out, k):
    out[0, k] = vertices[ra, ja, 0]
    out[1, k] = ysign * vertices[ra, ja, 1]
    out[2, k] = vertices[ra, ja, 2]
    out[3, k] = vertices[rb, jb, 0]
    out[4, k] = ysign * vertices[rb, jb, 1]
    out[5, k] = vertices[rb, jb, 2]
    out[6, k] = gsign * gleg
    out[7, k] = core0_sq + growth * (1.0 + squire * abs(gleg)) * age
    out[8, k] = ((vertices[rb, jb, 0] - vertices[ra, ja, 0]) ** 2
                 + (vertices[rb, jb, 1] - vertices[ra, ja, 1]) ** 2
                 + (vertices[rb, jb, 2] - vertices[ra, ja, 2]) ** 2)
    return k + 1


# ----------------------------------------------------------------------------------------------
# Vertex-based evaluation of structured sheets.  Every vertex of a ring sheet is the end of up
# to four merged legs, so the point-to-vertex offsets r = P - V and their lengths |r| are
# computed once per vertex (one square root per vertex instead of two per leg); each leg then
# needs one division and, for the Vatistas n = 2 core, one square root.  The legs of a block of
# vertex rows are consecutive pairs of the flattened vertex array: spanwise legs (k, k+1)
# (zero strength across row ends and block boundaries) and chordwise legs (k, k+w), w the row
# length, so the inner loops have contiguous loads and vectorise.
# ----------------------------------------------------------------------------------------------
#: Rows of a leg block: Gamma/(4 pi), core term (rc^2 |r0|^2 for Scully, its square for
#: Vatistas n = 2), r0 = B - A (3).
LEG_ROWS = 5


@nb.njit(cache=True, error_model="numpy")
def sheet_vertex_count(n_rows, n_cols):
    """Number of vertices of a sheet of ``n_rows x n_cols`` rings."""
    return (n_rows + 1) * (n_cols + 1)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _leg_core_term(rc2, r0sq, scully):
    core = rc2 * r0sq
    return core if scully else core * core


@nb.njit(cache=True, error_model="numpy")
def pack_sheet_vertices(
    vertices, gamma, sign, row_age, core0_sq, growth, squire, first_row_core_sq, min_core_sq,
    mirror_y, scully, verts, span, chord, v0,
):
    """Write a structured ring sheet into a vertex block at column ``v0``.

    ``vertices`` (R+1, S+1, 3), ``gamma`` (R, S): as :func:`pack_sheet_segments` (same merged
    leg strengths and core radii, ``min_core_sq`` a floor of every core radius squared, e.g.
    Krasny's smoothing).  ``verts`` (3, V) receives the vertices; ``span`` (LEG_ROWS, V) at
    column k the leg k -> k+1 (spanwise), ``chord`` (LEG_ROWS, V) the leg k -> k+S+1
    (chordwise).  Columns of legs that do not exist (a row's last vertex; the last vertex row)
    get zero strength and a unit core term.  ``scully`` selects the core term of the Scully
    profile (``rc^2 |r0|^2``) instead of Vatistas n = 2 (its square).  Returns ``v0`` plus
    the number of vertices written.
    """
    nr = gamma.shape[0]
    ncol = gamma.shape[1]
    w = ncol + 1
    ysign = -1.0 if mirror_y else 1.0
    gsign = -sign * _INV_4PI if mirror_y else sign * _INV_4PI
    for r in range(nr + 1):
        for j in range(w):
            k = v0 + r * w + j
            verts[0, k] = vertices[r, j, 0]
            verts[1, k] = ysign * vertices[r, j, 1]
            verts[2, k] = vertices[r, j, 2]
            for row in range(LEG_ROWS):
                span[row, k] = 0.0
                chord[row, k] = 0.0
            span[1, k] = 1.0
            chord[1, k] = 1.0
    for r in range(nr + 1):
        for j in range(ncol):
            gprev = gamma[r - 1, j] if r > 0 else 0.0
            gcur = gamma[r, j] if r < nr else 0.0
            gleg = gprev - gcur
            if r == 0:
                rc2 = first_row_core_sq
            else:
                rc2 = core0_sq + growth * (1.0 + squire * abs(gleg)) * row_age[r]
            _write_vertex_leg(vertices, r, j, r, j + 1, gsign * gleg, max(rc2, min_core_sq),
                              ysign, scully, span, v0 + r * w + j)
    for r in range(nr):
        age = 0.5 * (row_age[r] + row_age[r + 1])
        for j in range(w):
            gcur = gamma[r, j] if j < ncol else 0.0
            gprev = gamma[r, j - 1] if j > 0 else 0.0
            gleg = gcur - gprev
            rc2 = core0_sq + growth * (1.0 + squire * abs(gleg)) * age
            _write_vertex_leg(vertices, r, j, r + 1, j, gsign * gleg, max(rc2, min_core_sq),
                              ysign, scully, chord, v0 + r * w + j)
    return v0 + (nr + 1) * w


@nb.njit(cache=True, error_model="numpy", inline="always")
def _write_vertex_leg(vertices, ra, ja, rb, jb, g4pi, rc2, ysign, scully, legs, k):
    r0x = vertices[rb, jb, 0] - vertices[ra, ja, 0]
    r0y = ysign * (vertices[rb, jb, 1] - vertices[ra, ja, 1])
    r0z = vertices[rb, jb, 2] - vertices[ra, ja, 2]
    legs[0, k] = g4pi
    legs[1, k] = _leg_core_term(rc2, r0x * r0x + r0y * r0y + r0z * r0z, scully)
    legs[2, k] = r0x
    legs[3, k] = r0y
    legs[4, k] = r0z


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH, inline="always")
def _vertex_leg(r1x, r1y, r1z, n1, r2x, r2y, r2z, n2, g4pi, core, r0x, r0y, r0z, scully,
                tiny):
    """Cored leg velocity from the vertex offsets r1 = P - A, r2 = P - B, their lengths n1,
    n2, and r0 = B - A (exact, from the vertices)::

        u = g4pi (r1 x r2) (d1 n2 - d2 n1) / (n1 n2 D),  d_k = r0 . r_k,
        D = |r1 x r2|^2 + rc^2 |r0|^2            (Scully, Vatistas n = 1)
        D = sqrt(|r1 x r2|^4 + rc^4 |r0|^4)      (Vatistas n = 2)
    """
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    c2 = cx * cx + cy * cy + cz * cz
    d1 = r0x * r1x + r0y * r1y + r0z * r1z
    d2 = r0x * r2x + r0y * r2y + r0z * r2z
    den = c2 + core if scully else math.sqrt(c2 * c2 + core)
    f = g4pi * (d1 * n2 - d2 * n1) / max(n1 * n2 * den, tiny)
    return f * cx, f * cy, f * cz


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _sum_legs(rx, ry, rz, rn, legs, k0, k1, w, scully, tiny):
    """Sum of the legs k -> k+w for k in [k0, k1).  The arrays are sliced so that the loop
    indices are non-negative loop counters (an offset index ``k + w`` defeats the wrap-around
    analysis and turns the loads into gathers); one loop per core profile keeps the branch
    outside the vectorised loop."""
    n = k1 - k0
    ax, ay, az, an = rx[k0:k1], ry[k0:k1], rz[k0:k1], rn[k0:k1]
    bx, by, bz, bn = rx[k0 + w:k1 + w], ry[k0 + w:k1 + w], rz[k0 + w:k1 + w], rn[k0 + w:k1 + w]
    g, c = legs[0, k0:k1], legs[1, k0:k1]
    r0x, r0y, r0z = legs[2, k0:k1], legs[3, k0:k1], legs[4, k0:k1]
    ux = uy = uz = tiny - tiny  # a zero of the legs' precision: the sum vectorises in it
    if scully:
        for k in range(n):
            vx, vy, vz = _vertex_leg(ax[k], ay[k], az[k], an[k], bx[k], by[k], bz[k], bn[k],
                                     g[k], c[k], r0x[k], r0y[k], r0z[k], True, tiny)
            ux += vx
            uy += vy
            uz += vz
    else:
        for k in range(n):
            vx, vy, vz = _vertex_leg(ax[k], ay[k], az[k], an[k], bx[k], by[k], bz[k], bn[k],
                                     g[k], c[k], r0x[k], r0y[k], r0z[k], False, tiny)
            ux += vx
            uy += vy
            uz += vz
    return ux, uy, uz


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _sheet_rows(points, verts, span, chord, blocks, scully, tiny, out, i0, i1):
    """Rows i0..i1-1 of :func:`sheet_velocity`."""
    nv = verts.shape[1]
    rx = np.empty(nv, span.dtype)
    ry = np.empty(nv, span.dtype)
    rz = np.empty(nv, span.dtype)
    rn = np.empty(nv, span.dtype)
    vx = verts[0]
    vy = verts[1]
    vz = verts[2]
    for i in range(i0, i1):
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        for v in range(nv):
            ex = px - vx[v]
            ey = py - vy[v]
            ez = pz - vz[v]
            rx[v] = ex
            ry[v] = ey
            rz[v] = ez
            rn[v] = math.sqrt(ex * ex + ey * ey + ez * ez)
        sx, sy, sz = _sum_legs(rx, ry, rz, rn, span, 0, nv - 1, 1, scully, tiny)
        ux, uy, uz = np.float64(sx), np.float64(sy), np.float64(sz)
        for b in range(blocks.shape[0]):
            wx, wy, wz = _sum_legs(rx, ry, rz, rn, chord, blocks[b, 0],
                                   blocks[b, 1] - blocks[b, 2], blocks[b, 2], scully, tiny)
            ux += wx
            uy += wy
            uz += wz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz


@nb.njit(cache=True, error_model="numpy", parallel=True)
def _sheet_parallel(points, verts, span, chord, blocks, scully, tiny, out):
    npts = points.shape[0]
    nblocks = (npts + _POINT_BLOCK - 1) // _POINT_BLOCK
    for b in nb.prange(nblocks):
        _sheet_rows(points, verts, span, chord, blocks, scully, tiny, out, b * _POINT_BLOCK,
                    min(npts, (b + 1) * _POINT_BLOCK))


def sheet_velocity(points, verts, span, chord, blocks, scully=False):
    """Velocity (P,3) induced at ``points`` by vertex blocks of structured sheets.

    ``verts``, ``span``, ``chord`` as written by :func:`pack_sheet_vertices`; ``blocks``
    (B, 3) int64 rows ``(v0, v1, w)``: the vertex columns [v0, v1) of one sheet with rows of
    ``w`` vertices.  ``scully``: the core term was packed for the Scully profile.  Calls above
    ``_SHEET_PARALLEL_WORK`` point-leg pairs run in parallel (``prange`` over point blocks).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    out = np.zeros((points.shape[0], 3))
    if points.shape[0] == 0 or verts.shape[1] == 0:
        return out
    tiny = _TINY if span.dtype == np.float64 else span.dtype.type(_TINY_SINGLE)
    args = (points, verts, span, chord, np.ascontiguousarray(blocks, dtype=np.int64),
            bool(scully), tiny, out)
    if _in_parallel(2 * points.shape[0] * verts.shape[1], _SHEET_PARALLEL_WORK):
        _sheet_parallel(*args)
    else:
        _sheet_rows(*args, 0, points.shape[0])
    return out


# ----------------------------------------------------------------------------------------------
# Dense LU in numba: the per-step systems are small (N ~ 100-500) and a threaded BLAS on a busy
# machine is 100x slower than one core for them.  No fast-math here: the residual test must see
# NaN and infinity.
# ----------------------------------------------------------------------------------------------
@nb.njit(cache=True, error_model="numpy")
def lu_factor(a):
    """LU factorisation with partial pivoting, ``P A = L U`` (Golub & Van Loan alg. 3.4.1).

    Returns ``(lu, piv)``: unit-lower L and U packed in ``lu``, ``piv[k]`` the row swapped with
    row k at step k.  A zero pivot leaves ``lu`` singular (inf/NaN in the solve), which the
    caller detects through the residual.
    """
    n = a.shape[0]
    lu = a.copy()
    piv = np.empty(n, dtype=np.int64)
    for k in range(n):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, n):
            if abs(lu[i, k]) > big:
                big = abs(lu[i, k])
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = lu[k, j]
                lu[k, j] = lu[p, j]
                lu[p, j] = tmp
        pivot = lu[k, k]
        if pivot == 0.0:
            continue
        inv = 1.0 / pivot
        # Row views: the compiler cannot prove that rows i and k of one 2-D array do not
        # overlap and would not vectorise the update otherwise (3.5x slower at n = 192).
        row_k = lu[k, k + 1 :]
        for i in range(k + 1, n):
            m = lu[i, k] * inv
            lu[i, k] = m
            row_i = lu[i, k + 1 :]
            for j in range(row_k.size):
                row_i[j] -= m * row_k[j]
    return lu, piv


@nb.njit(cache=True, error_model="numpy")
def lu_solve(lu, piv, b):
    """Solve ``A x = b`` for ``b`` of shape (n, m) from :func:`lu_factor`."""
    n = lu.shape[0]
    x = b.copy()
    m = x.shape[1]
    for k in range(n):
        p = piv[k]
        if p != k:
            for c in range(m):
                tmp = x[k, c]
                x[k, c] = x[p, c]
                x[p, c] = tmp
    for i in range(n):
        for k in range(i):
            lik = lu[i, k]
            for c in range(m):
                x[i, c] -= lik * x[k, c]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            uik = lu[i, k]
            for c in range(m):
                x[i, c] -= uik * x[k, c]
        inv = 1.0 / lu[i, i]
        for c in range(m):
            x[i, c] *= inv
    return x


@nb.njit(cache=True, error_model="numpy")
def solve_dense(a, b):
    """``x = A^-1 b`` for (n,) ``b`` and the relative residual ``max|A x - b| / max|b|``."""
    lu, piv = lu_factor(a)
    x = lu_solve(lu, piv, b.reshape(-1, 1))[:, 0]
    return x, residual(a, x, b)


@nb.njit(cache=True, error_model="numpy")
def residual(a, x, b):
    """Relative residual ``max|A x - b| / max|b|`` (plain loops, no BLAS)."""
    n = a.shape[0]
    worst = 0.0
    bmax = 0.0
    for i in range(n):
        acc = -b[i]
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        if not math.isfinite(acc):
            return math.inf
        worst = max(worst, abs(acc))
        bmax = max(bmax, abs(b[i]))
    return worst / max(bmax, _TINY)
