"""Wings, body and wakes as one aerodynamic system: ``aero="uvlm+body"``.

The UVLM wings of :mod:`insectdyn.aero.uvlm_model` and the source-doublet body of
:mod:`insectdyn.aero.panel` (Nguyen et al., ICAS 2016, eqs. 1-12; Katz & Plotkin, *Low-Speed
Aerodynamics*, 2nd ed., secs. 13.12-13.13), solved together at every time level.

Unknowns: the wing ring circulations Γ (the lattices of the UVLM, with their mirror image in the
half model) and the body doublets μ; the body sources are known, σ = n·v_b (eq. 9).

- Wing rows (Neumann, K&P eq. 13.30): ``A_ww Γ + A_wb μ = -(u_wake + u_σ - v_panel)·n`` where
  ``A_wb`` is the normal velocity of unit body doublet panels at the wing collocation points
  and ``u_σ`` that of the known sources
  (:func:`insectdyn.aero.panel_kernels.normal_velocity_coupling`).
- Body rows (Dirichlet, eqs. 3, 5): ``A_bw Γ + D μ = -S σ - Φ_wake`` with ``A_bw`` the exact
  potential of the unit bound rings at the body collocation points (solid angle × 1/4π per
  ring, :func:`ring_potential_matrix`) and Φ_wake the wakes' potential (below).
- Joint solve by the Schur complement with the body's LU factor (built once, the body is
  rigid): ``μ = μ0 - Z Γ``, ``μ0 = D⁻¹(-Sσ - Φ_wake)``, ``Z = D⁻¹ A_bw``, then
  ``(A_ww - A_wb Z) Γ = b_w - A_wb μ0``: the exact solution of the one linear system; its
  relative residual (both block rows) is checked every step (:attr:`BodyCoupling.residual`).
- Half model: the body is modelled whole (it is symmetric about its x-z plane, which is the
  symmetry plane of the flight); the image wing's bound rings and the image wakes enter the
  body's Dirichlet rows like the real ones, so their potential and their part of μ are
  symmetric.  For a mirror-symmetric mesh (:func:`~insectdyn.aero.panel.mirror_panels`) that
  part is solved on one panel of each mirror pair (:meth:`PanelBody.half_system`,
  ``D_h = D_same + D_mirror``, the exact reduction): ``A_bw`` and Φ_wake are evaluated at
  half the collocation points and ``Z`` costs a quarter; the sources' part ``D⁻¹(-Sσ)`` is
  whole (any body motion), from the six unit motions' doublets built once
  (:meth:`PanelBody.motion_response`).  The residual is checked on every body row.
- Body pressure p_ref - p by eq. 11 with ∂Φ/∂t = -dμ/dt from the μ history
  (:class:`~insectdyn.aero.panel.PanelBodyState`, fed with the wings' and wakes' potential), the
  body wrench (eq. 12) about the body origin on the free-flyer joint (joint 1, body frame).
- Wing loads: the Bernoulli pressure jump sees the body's induced velocity at the collocation
  points too (so ``load_method="bernoulli"`` only).
- Wake convection: the body's sources and doublets of the previous level induce velocity at
  the wake vertices (the wake goes around the body), the body's panels grouped in clusters of
  at most 32 that act through their multipole beyond the opening criterion
  :data:`BODY_THETA` (:meth:`PanelBody.induced_velocity`; error 1.6e-4 of the largest
  velocity against the panel-by-panel sum, below that sum's own far-field error, tested).
  A convected wake vertex within ``push_offset`` δ of the surface (default: the fade length
  L_f, the median panel diameter of the default body mesh, so that the panels resolve the
  pushed filament's field, the same distance at every mesh) or inside it is
  pushed out along a continuous soft normal to a distance δ·:func:`push_profile` of its soft
  signed distance (from inside: about δ/2), continuous in the vertex so that the trims'
  residual is (:meth:`BodyCoupling.push_out`); the vertices of that band found inside are
  counted in :attr:`BodyCoupling.n_pushed`, and a vertex the exact test still finds inside is
  pushed along its nearest panel's normal, at most three times, else the step is rejected
  (:class:`~insectdyn.errors.StepRejected`).
- Wing-body junction: the hinge sits at the side of the thorax (half the local radius from
  the symmetry plane, inside the body) and the rigid wing's root lobe passes through the body
  around the dorsal reversal (docs/validation/uvlm.md, sec. 7).  The lattice is clipped at the
  body surface at every instant: a wing panel with its collocation point or any of its corners
  inside the body (solid-angle test) is no part of the fluid's boundary; its Neumann row is
  replaced by Γ = 0, i.e. the ring is removed, and the inboard trailing vortex of the remaining
  lattice is the chordwise leg nearest the body surface.  (Clipping by the collocation point
  alone left rings that cut the body surface; the body colloc points on either side of such a
  ring see its potential jump by Γ, and the surface gradient of μ across that jump gave body
  forces of the order of the weight.)  The clipped panels are counted
  (:attr:`BodyCoupling.clipped`, :attr:`BodyCoupling.n_clipped`).

Wake potential on the body.  Default (``wake_potential="doublet"``): the wakes are doublet
sheets (a vortex ring equals a constant doublet panel, K&P sec. 10.4.2) and their potential is
the exact solid angle of each ring × Γ/4π (:func:`wake_potential_doublet`), like the bound
rings' (corner offsets once per sheet vertex and point, one atan2 per ring: :func:`_atan2`).
The wake rows farther than :data:`WAKE_FAR_RATIO` body radii from the body centre (most of a
forward-flight wake) are evaluated at 98 body points only and carried to the others by a
least-squares fit of solid harmonics (:class:`HarmonicFarField`; 1.5e-6 of max |Φ_wake|
for the hawkmoth's wake at 4 m/s; ``wake_far=False``: every point sees every ring).
Optionally, ``wake_theta``, blocks of :data:`WAKE_BLOCK` rings as multipoles, which pays only
at an error of 6e-3 of the largest potential at θ = 0.25 for the hawkmoth's wake
(docs/validation/panel.md sec. 5, Cost).  ``"line"``: the paper's eq. 10,
Φ_w(P) = -∫_0^∞ u_w(P + s d)·d ds along the ray d = +z (inertial, up; the wakes are shed
backward and convect down), Gauss--Legendre in ξ with
s = L (1+ξ)/(1-ξ), L the wing length (:func:`wake_potential_line`); with vortex cores the
integrand stays finite near a filament.  Where the ray does cross a wake ring (the freshly
shed wake above the body at the dorsal reversal) the integral misses the potential jump across
that doublet sheet, and the jump ``+μ sign(d·n)`` of every crossed ring (projected
point-in-triangle test) is added back, so that away from the cores both give the potential of
the same doublet sheet (tested to 1e-8).  Within a core of a filament that crosses the ray they
differ by up to Γ/2, and that difference switches sign when the filament crosses the ray: a
jump in time that ∂Φ/∂t (eq. 11) turns into pressure spikes.  Measured in tethered flight
(docs/validation/panel.md sec. 5) the line integral made the body's wingbeat-mean loads
scatter by the weight's order, hence the default.

Wake rings at the body (``wake_fade``, on by default; docs/validation/panel.md sec. 5, item 6).  The
push-out keeps the wake's vertices outside the body, not its rings: a ring up to a body radius
long (more at coarse time steps) can span the abdomen with its vertices outside, and its sheet
then passes body collocation points, where its potential jumps by Γ.  Φ_wake at such a point
jumps between two time levels, eq. 11 turns that into a pressure spike, and which level it
falls at depends on the kinematics: the wingbeat-mean loads are discontinuous in (f, φ̄, ᾱ)
and the trims' difference Jacobians meet the jump (measured at 2 m/s, 2 x 4 panels, 16 steps:
r_z jumps by 0.023 between kinematics 2e-4 rad of φ̄ apart; Φ_wake at one mirror pair of
abdomen points differs by one ring's Γ, 0.060 m²/s, the body force at one step by 5.5 mN; the
averaged trim stalls at 2.8e-3).  The hard clip of the wing's root panels is a second jump
(a 2 x 4 root panel is 1/8 of the wing).  With ``wake_fade`` every ring near the body gets a
weight (:class:`RingFade`) that is 0 while its sheet is within 0.1 D of the surface (D the
median panel diameter: a margin for the inset of the collocation points) and 1 beyond
0.1 D + wake_fade L_f, a C¹ ramp between, every part continuous in the ring's vertices; L_f is
the fade length (:attr:`CoupledUVLMBody.fade_length`), the median panel diameter D of the
default 32 x 20 body mesh at every mesh, so that the faded model does not change with the mesh
(with the band in each mesh's own D it did; docs/validation/panel.md sec. 5, item 8).  A wake ring's
circulation in the wake potential seen by the body is multiplied by it; a bound ring's
Neumann row i becomes ``w_i (row i) + (1 - w_i) a_ii Γ_i = 0`` (a_ii ring i's own
normal-wash), so Γ_i goes to 0 continuously where the hard clip (kept: corners or collocation
point inside) jumped.  The
body's potential, μ, the loads and the trims' residual are then continuous (tested), and the
joint system is solved as exactly (its Dirichlet rows with the faded wake vanish to 1e-10,
tested).  A faded wake ring still acts
on the wings and the wake, and the body still convects it; what is dropped is the body's
response to the wake within about 0.1 D + wake_fade L_f of its surface, which constant-strength
panels of the default size do not resolve anyway, and the wing root as near the body.  With it
the averaged trims at 2 m/s converge (quick lattice 2.2e-8 in 11 evaluations, default 3.4e-8
in 13) and at 3 m/s (quick, 5e-9 in 15), the periodic ones at 2 and 3 m/s (quick).  On by
default (``wake_fade=1.0``): without it the trims stall on the jumps and the hover loads follow
the push-out offset, so the unfaded model has no trims to report.  It is a modelling choice
that moves the trim (default lattice, 2 m/s: f by 0.78 Hz, ᾱ by 2.2° against the unfaded
trim, which carries the spikes; widths 0.25 and 1 agree to 0.01°): the study's uvlm+body
numbers depend on it, and ``wake_fade=None`` keeps the unfaded model, whose checks stand.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from numba import njit, prange
from scipy.linalg import lu_solve
from threadpoolctl import ThreadpoolController

from insectdyn.aero import kernels
from insectdyn.aero import panel_kernels as pk
from insectdyn.aero.frame import AeroFrame
from insectdyn.aero.mesh import SurfaceMesh, body_mesh
from insectdyn.aero.panel import PanelBody, PanelResult
from insectdyn.aero.uvlm import UVLMLoads, UVLMSolver
from insectdyn.aero.uvlm.surfaces import _Surface
from insectdyn.aero.uvlm.wake import _pack_vertices, _velocity
from insectdyn.aero.uvlm_model import UVLMAero
from insectdyn.errors import ParameterError, StepRejected
from insectdyn.validation import require_int_range, require_range

__all__ = ["BODY_THETA", "BodyCoupling", "CoupledUVLMBody", "FADE_SAMPLES", "HarmonicFarField",
           "RingFade", "WAKE_BLOCK",
           "WAKE_FAR_DEGREE", "WAKE_FAR_RATIO", "WAKE_POTENTIALS", "ring_potential_matrix",
           "sheet_potential", "wake_potential_doublet", "wake_potential_line"]

_RESIDUAL_TOL = 1e-10
#: How the body sees the wakes' potential (module doc): the direct solid-angle potential of the
#: wake doublet sheets, or the line integral of eq. 10.
WAKE_POTENTIALS = ("doublet", "line")
_FOUR_PI = 4.0 * np.pi


# ---------------------------------------------------------------------------------------------
# potentials of vortex-ring sheets
# ---------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _tri_parts(a, b, c):
    """Numerator and denominator of van Oosterom & Strackee's tan(Ω/2) of the triangle with
    corner offsets a, b, c (x, y, z, length each): Ω = -2 atan2(num, den) (panel_kernels)."""
    num = (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
           + a[2] * (b[0] * c[1] - b[1] * c[0]))
    den = (a[3] * b[3] * c[3] + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * c[3]
           + (a[0] * c[0] + a[1] * c[1] + a[2] * c[2]) * b[3]
           + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) * a[3])
    return num, den


@njit(cache=True, inline="always")
def _atan2(y, x):
    """atan2 to round-off (2.2e-16 relative, tested), cheaper than libm's on the far rings:
    for x > 0 the odd series to t⁷ where |t| = |y/x| < 1e-2 (next term t⁹/9: < 1.2e-17 t),
    else Cephes' atan (S. L. Moshier, *Methods and Programs for Mathematical Functions*, 1989:
    reduction to |t| <= 0.66 and a 4/5 rational fit); libm's atan2 for x <= 0."""
    if x <= 0.0:
        return math.atan2(y, x)
    t = y / x
    if abs(t) < 1e-2:
        t2 = t * t
        return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (0.2 - t2 / 7.0)))
    sign = 1.0
    if t < 0.0:
        sign, t = -1.0, -t
    if t > 2.41421356237309504880:  # tan(3π/8)
        y0, t, extra = 0.5 * math.pi, -1.0 / t, 6.123233995736765886130e-17
    elif t <= 0.66:
        y0, extra = 0.0, 0.0
    else:
        y0, t, extra = 0.25 * math.pi, (t - 1.0) / (t + 1.0), 0.5 * 6.123233995736765886130e-17
    z = t * t
    p = ((((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z
           - 7.500855792314704667340e1) * z - 1.228866684490136173410e2) * z
         - 6.485021904942025371773e1)
    q = (((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z
           + 4.328810604912902668951e2) * z + 4.853903996359136964868e2) * z
         + 1.945506571482613964425e2)
    return sign * (y0 + (t * z * p / q + t) + extra)


@njit(cache=True, inline="always")
def _quad_omega(a, b, c, d):
    """Solid angle of the ring a, b, c, d (corner offsets and lengths): the triangles (a, b, c)
    and (a, c, d); with both denominators positive (each half-angle in (-π/2, π/2)) their sum
    is one atan2 of the product of the two complex numbers den + i num."""
    n1, d1 = _tri_parts(a, b, c)
    n2, d2 = _tri_parts(a, c, d)
    return _omega_nd(n1, d1, n2, d2)


@njit(cache=True, inline="always")
def _omega_nd(n1, d1, n2, d2):
    """Ω of a ring from its two triangles' tan(Ω/2) numerators and denominators."""
    if d1 > 0.0 and d2 > 0.0:
        return -2.0 * _atan2(n1 * d2 + d1 * n2, d1 * d2 - n1 * n2)
    return -2.0 * (_atan2(n1, d1) + _atan2(n2, d2))


@njit(cache=True, parallel=True)
def _ring_potential_matrix(points, g, fac):
    """fac Ω of every ring of the (contiguous) grid ``g`` at each point: ``(m, R*S)``, the
    triangles' parts by :func:`_ring_parts` (ring r = i (S+1) + j; j = S is a dummy)."""
    nr, ns = g.shape[0] - 1, g.shape[1] - 1
    w = ns + 1
    nv = (nr + 1) * w
    gf = g.reshape(nv, 3)
    npt = points.shape[0]
    out = np.empty((npt, nr * ns))
    chunk = 32  # points per scratch allocation
    for c in prange((npt + chunk - 1) // chunk):
        X, Y, Z, L, n1, d1, n2, d2 = _ring_scratch(nv, nr * w)
        for m in range(c * chunk, min(npt, (c + 1) * chunk)):
            _ring_parts(points[m, 0], points[m, 1], points[m, 2], gf, w, 0, nr, X, Y, Z, L,
                        n1, d1, n2, d2)
            for i in range(nr):
                for j in range(ns):
                    r = i * w + j
                    out[m, i * ns + j] = fac * _omega_nd(n1[r], d1[r], n2[r], d2[r])
    return out


def ring_potential_matrix(points: np.ndarray, grid: np.ndarray, sign: float = 1.0,
                          mirror: bool = False) -> np.ndarray:
    """Potential ``(m, R*S)`` at ``points`` of the unit-circulation rings of a ring grid
    ``(R+1, S+1, 3)`` (or of their images in y = 0): exact, ``φ = -Γ Ω / 4π`` with Ω the
    signed solid angle of the ring (K&P sec. 10.4.2, the vortex ring equals a doublet panel of
    strength Γ); its gradient is the Biot--Savart velocity of the ring of
    :func:`insectdyn.aero.kernels.ring_influence_matrix` with the same ``sign``."""
    pts = np.ascontiguousarray(points, dtype=float)
    g = np.array(grid, dtype=float)
    if mirror:
        g[..., 1] *= -1.0
    fac = (1.0 if mirror else -1.0) / _FOUR_PI  # the image ring circulates the other way
    return sign * _ring_potential_matrix(pts, g, fac)


@njit(cache=True, parallel=True)
def _sheet_potential_exact(points, g, gamma, fac, segs):
    """Σ_rings fac Γ Ω at each point over the ring rows of the ranges ``segs`` (k, 2), every
    ring exact.  Laid out for SIMD: the corner offsets and lengths of a range's vertices in
    flat arrays, then the two triangles' numerators and denominators of every ring in one
    loop (ring r = i (S+1) + j has corners r, r+S+1, r+S+2, r+1; j = S is a dummy of zero
    circulation, so the loop has no gaps), then the atan2s."""
    nr, ns = gamma.shape
    w = ns + 1
    nv = (nr + 1) * w
    gf = g.reshape(nv, 3)
    gam = np.zeros(nr * w)
    for i in range(nr):
        for j in range(ns):
            gam[i * w + j] = gamma[i, j]
    npt = points.shape[0]
    out = np.zeros(npt)
    chunk = 32  # points per scratch allocation
    for c in prange((npt + chunk - 1) // chunk):
        X, Y, Z, L, n1, d1, n2, d2 = _ring_scratch(nv, nr * w)
        for m in range(c * chunk, min(npt, (c + 1) * chunk)):
            px, py, pz = points[m, 0], points[m, 1], points[m, 2]
            acc = 0.0
            for k in range(segs.shape[0]):
                acc += _rows_omega(px, py, pz, gf, gam, w, segs[k, 0], segs[k, 1], X, Y, Z,
                                   L, n1, d1, n2, d2)
            out[m] = fac * acc
    return out


@njit(cache=True, inline="always")
def _rows_omega(px, py, pz, gf, gam, w, i0, i1, X, Y, Z, L, n1, d1, n2, d2):
    """Σ Γ Ω at p over the ring rows i0 <= i < i1 (:func:`_sheet_potential_exact`)."""
    _ring_parts(px, py, pz, gf, w, i0, i1, X, Y, Z, L, n1, d1, n2, d2)
    acc = 0.0
    for r in range(i0 * w, i1 * w):
        acc += gam[r] * _omega_nd(n1[r], d1[r], n2[r], d2[r])
    return acc


@njit(cache=True, inline="always")
def _ring_scratch(nv, nrings):
    """Scratch of :func:`_ring_parts`: X, Y, Z, L for ``nv`` vertices (and a spare) and n1,
    d1, n2, d2 for ``nrings`` rings."""
    return (np.zeros(nv + 1), np.zeros(nv + 1), np.zeros(nv + 1), np.ones(nv + 1),
            np.empty(nrings), np.empty(nrings), np.empty(nrings), np.empty(nrings))


@njit(cache=True, inline="always")
def _ring_parts(px, py, pz, gf, w, i0, i1, X, Y, Z, L, n1, d1, n2, d2):
    """The corner offsets and lengths of the vertex rows i0..i1 from p (``X, Y, Z, L``) and
    the two triangles' tan(Ω/2) numerators and denominators (:func:`_tri_parts`) of the rings
    of rows i0..i1-1 (``n1, d1, n2, d2``; ring r = i w + j has corners r, r+w, r+w+1, r+1).
    The corner arrays are sliced so that the ring loop indexes them by its own counter (an
    offset index ``r + w`` defeats the compiler's wrap-around analysis and turns the loads
    into gathers, as in :func:`insectdyn.aero.kernels._sum_legs`): the loop vectorises, 1.5x
    faster on the 4 m/s wake with the same numbers bit for bit (measured).  (Computing the
    common case of :func:`_atan2`, its series, branch-free in that loop as well measured no
    faster at the near rows.)"""
    for v in range(i0 * w, (i1 + 1) * w):
        x, y, z = gf[v, 0] - px, gf[v, 1] - py, gf[v, 2] - pz
        X[v], Y[v], Z[v] = x, y, z
        L[v] = math.sqrt(x * x + y * y + z * z)
    k0, k1 = i0 * w, i1 * w
    # corners a, b, c, d of ring r: vertices r, r + w, r + w + 1, r + 1
    Xa, Ya, Za, La = X[k0:k1], Y[k0:k1], Z[k0:k1], L[k0:k1]
    ka, kb = k0 + w, k1 + w
    Xb, Yb, Zb, Lb = X[ka:kb], Y[ka:kb], Z[ka:kb], L[ka:kb]
    Xc, Yc, Zc, Lc = X[ka + 1:kb + 1], Y[ka + 1:kb + 1], Z[ka + 1:kb + 1], L[ka + 1:kb + 1]
    Xd, Yd, Zd, Ld = X[k0 + 1:k1 + 1], Y[k0 + 1:k1 + 1], Z[k0 + 1:k1 + 1], L[k0 + 1:k1 + 1]
    N1, D1, N2, D2 = n1[k0:k1], d1[k0:k1], n2[k0:k1], d2[k0:k1]
    for r in range(k1 - k0):
        ax, ay, az, al = Xa[r], Ya[r], Za[r], La[r]
        bx, by, bz, bl = Xb[r], Yb[r], Zb[r], Lb[r]
        cx, cy, cz, cl = Xc[r], Yc[r], Zc[r], Lc[r]
        dx, dy, dz, dl = Xd[r], Yd[r], Zd[r], Ld[r]
        ac = ax * cx + ay * cy + az * cz
        N1[r] = (ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz)
                 + az * (bx * cy - by * cx))
        D1[r] = (al * bl * cl + (ax * bx + ay * by + az * bz) * cl + ac * bl
                 + (bx * cx + by * cy + bz * cz) * al)
        N2[r] = (ax * (cy * dz - cz * dy) + ay * (cz * dx - cx * dz)
                 + az * (cx * dy - cy * dx))
        D2[r] = (al * cl * dl + ac * dl + (ax * dx + ay * dy + az * dz) * cl
                 + (cx * dx + cy * dy + cz * dz) * al)


@njit(cache=True)
def _block_moments(g, gamma, cen, area, kr, kc):
    """Per block of ``kr`` x ``kc`` rings of a sheet: centre C (mean ring centroid), radius
    (farthest block vertex from C), dipole moment M = Σ Γ A and first moment
    Q_kl = Σ Γ A_k (c - C)_l (A the ring's vector area, c its centroid)."""
    nr, ns = gamma.shape
    br, bc = (nr + kr - 1) // kr, (ns + kc - 1) // kc
    C = np.zeros((br, bc, 3))
    rad = np.zeros((br, bc))
    M = np.zeros((br, bc, 3))
    Q = np.zeros((br, bc, 3, 3))
    for bi in range(br):
        i0, i1 = bi * kr, min(nr, (bi + 1) * kr)
        for bj in range(bc):
            j0, j1 = bj * kc, min(ns, (bj + 1) * kc)
            for i in range(i0, i1):
                for j in range(j0, j1):
                    C[bi, bj] += cen[i, j]
            C[bi, bj] /= (i1 - i0) * (j1 - j0)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    d = g[i, j] - C[bi, bj]
                    rad[bi, bj] = max(rad[bi, bj], math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2))
            for i in range(i0, i1):
                for j in range(j0, j1):
                    d = cen[i, j] - C[bi, bj]
                    for k in range(3):
                        ga = gamma[i, j] * area[i, j, k]
                        M[bi, bj, k] += ga
                        for m in range(3):
                            Q[bi, bj, k, m] += ga * d[m]
    return C, rad, M, Q


@njit(cache=True, parallel=True)
def _sheet_potential_sum(points, g, gamma, fac, kr, kc, C, open2, M, Q):
    """Σ_rings fac Γ Ω at each point: exact solid angles of the rings of every block whose
    centre is within sqrt(open2) of the point, the block's multipole beyond (to the first
    moment: Ω = M·d/r³ - tr Q/r³ + 3 dᵀQd/r⁵, d = P - C, r = |d|)."""
    nr, ns = gamma.shape
    br, bc = open2.shape
    out = np.zeros(points.shape[0])
    for m in prange(points.shape[0]):
        p = points[m]
        buf = np.empty((kr + 1, kc + 1, 4))
        acc = 0.0
        for bi in range(br):
            for bj in range(bc):
                dx, dy, dz = p[0] - C[bi, bj, 0], p[1] - C[bi, bj, 1], p[2] - C[bi, bj, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 > open2[bi, bj]:
                    q = Q[bi, bj]
                    dqd = (dx * (q[0, 0] * dx + q[0, 1] * dy + q[0, 2] * dz)
                           + dy * (q[1, 0] * dx + q[1, 1] * dy + q[1, 2] * dz)
                           + dz * (q[2, 0] * dx + q[2, 1] * dy + q[2, 2] * dz))
                    md = M[bi, bj, 0] * dx + M[bi, bj, 1] * dy + M[bi, bj, 2] * dz
                    acc += (md - q[0, 0] - q[1, 1] - q[2, 2] + 3.0 * dqd / d2) / (
                        d2 * math.sqrt(d2))
                else:  # exact: corner offsets and lengths once per vertex of the block
                    i0, j0 = bi * kr, bj * kc
                    i1, j1 = min(nr, i0 + kr), min(ns, j0 + kc)
                    for i in range(i0, i1 + 1):
                        for j in range(j0, j1 + 1):
                            x, y, z = g[i, j, 0] - p[0], g[i, j, 1] - p[1], g[i, j, 2] - p[2]
                            v = buf[i - i0, j - j0]
                            v[0], v[1], v[2], v[3] = x, y, z, math.sqrt(x * x + y * y + z * z)
                    for i in range(i1 - i0):
                        for j in range(j1 - j0):
                            acc += gamma[i0 + i, j0 + j] * _quad_omega(
                                buf[i, j], buf[i + 1, j], buf[i + 1, j + 1], buf[i, j + 1])
        out[m] = fac * acc
    return out


#: Blocks (rows x columns of rings) of the sheet potential's optional multipole; its error
#: against the exact solid angles, against the opening criterion θ, is measured in
#: docs/validation/panel.md sec. 5 (second order: too slow to converge to pay at the
#: hawkmoth's wake, so the coupled model uses the exact sum).
WAKE_BLOCK = (4, 4)
#: Opening criterion of the body's panel clusters for its velocity at the wake vertices
#: (PanelBody.induced_velocity): the error, 3e-4 of the largest body-induced velocity at
#: wake-like points, is that of the per-panel far field it replaces (docs/validation/panel.md
#: sec. 5, tests/aero/test_panel.py).
BODY_THETA = 0.1


def sheet_potential(points: np.ndarray, grid: np.ndarray, gamma: np.ndarray, sign: float = 1.0,
                    mirror: bool = False, theta: float | None = None,
                    block: tuple[int, int] = WAKE_BLOCK,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """Direct doublet (solid-angle) potential ``(m,)`` of a ring sheet with circulations
    ``gamma`` ``(R, S)`` (or of its image): the reference of the line integral of eq. 10.
    ``theta``: blocks of ``block`` rings seen from a point farther than their radius / θ
    are one multipole (dipole and first moment of the ring dipoles A Γ, so the error is of
    order θ² of the block's potential); None: every ring exact.  ``rows``: a mask ``(R,)``
    of the ring rows to include (default all)."""
    g = np.array(grid, dtype=float)
    if mirror:
        g[..., 1] *= -1.0
    gam = np.ascontiguousarray(gamma, dtype=float)
    fac = sign * (1.0 if mirror else -1.0) / _FOUR_PI  # the image circulates the other way
    pts = np.ascontiguousarray(points, dtype=float)
    keep = np.ones(len(gam), dtype=bool) if rows is None else np.asarray(rows, dtype=bool)
    if theta is None:  # contiguous ranges [i0, i1) of the kept rows
        edges = np.diff(np.r_[0, keep.astype(np.int8), 0])
        segs = np.stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)], axis=1)
        return _sheet_potential_exact(pts, g, gam, fac, segs.astype(np.int64))
    gam = np.where(keep[:, None], gam, 0.0)
    c0, c1, c2, c3 = g[:-1, :-1], g[1:, :-1], g[1:, 1:], g[:-1, 1:]  # circulation order
    area = 0.5 * np.cross(c2 - c0, c3 - c1)
    cen = 0.25 * (c0 + c1 + c2 + c3)
    kr, kc = int(block[0]), int(block[1])
    C, rad, M, Q = _block_moments(g, gam, cen, area, kr, kc)
    return _sheet_potential_sum(pts, g, gam, fac, kr, kc, C, (rad / theta) ** 2, M, Q)


@njit(cache=True, inline="always")
def _tri_jump(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """+1 / -1 if the ray P + s e_z (s > 0) crosses triangle a, b, c with its normal up / down;
    0 if it misses (projected point-in-triangle test)."""
    det = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)  # 2 A n_z
    if det == 0.0:
        return 0.0
    u = ((px - ax) * (cy - ay) - (cx - ax) * (py - ay)) / det
    v = ((bx - ax) * (py - ay) - (px - ax) * (by - ay)) / det
    if u < 0.0 or v < 0.0 or u + v > 1.0:
        return 0.0
    if az + u * (bz - az) + v * (cz - az) <= pz:
        return 0.0
    return 1.0 if det > 0 else -1.0


@njit(cache=True, parallel=True)
def _ray_jumps(points, g, gamma, mirror, bbox):
    """Σ μ sign(d·n) over the rings of a sheet crossed by the vertical rays P + s e_z, s > 0
    (μ = Γ of a ring of sign +1; -Γ for the image).  ``bbox`` (R, 4): x/y bounds per row."""
    nr, ns = gamma.shape
    ys = -1.0 if mirror else 1.0
    out = np.zeros(points.shape[0])
    for m in prange(points.shape[0]):
        px, py, pz = points[m, 0], points[m, 1], points[m, 2]
        acc = 0.0
        for i in range(nr):
            if px < bbox[i, 0] or px > bbox[i, 1] or py < bbox[i, 2] or py > bbox[i, 3]:
                continue
            for j in range(ns):
                ax, ay, az = g[i, j, 0], ys * g[i, j, 1], g[i, j, 2]
                bx, by, bz = g[i + 1, j, 0], ys * g[i + 1, j, 1], g[i + 1, j, 2]
                cx, cy, cz = g[i + 1, j + 1, 0], ys * g[i + 1, j + 1, 1], g[i + 1, j + 1, 2]
                dx, dy, dz = g[i, j + 1, 0], ys * g[i, j + 1, 1], g[i, j + 1, 2]
                k = (_tri_jump(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
                     + _tri_jump(px, py, pz, ax, ay, az, cx, cy, cz, dx, dy, dz))
                acc += ys * gamma[i, j] * k
        out[m] = acc
    return out


def _gauss_ray(n: int, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes s_k and weights of ∫_0^∞ f(s) ds with s = L (1+ξ)/(1-ξ), Gauss--Legendre in ξ."""
    xi, w = np.polynomial.legendre.leggauss(n)
    s = length * (1 + xi) / (1 - xi)
    return s, w * 2 * length / (1 - xi) ** 2


#: Far field of the wakes' potential on the body (:class:`HarmonicFarField`): rows of wake
#: rings farther than this many body radii from the body centre, and the degree of the solid
#: harmonics that carry their potential over the body.
WAKE_FAR_RATIO = 3.0
WAKE_FAR_DEGREE = 6


class HarmonicFarField:
    """The far wake's potential over the body from its exact values at a few body points.

    The potential of the wake rings outside a ball of radius ``ratio x r_b`` about the body
    centre c (r_b the largest distance of ``points_b`` from c) is harmonic inside that ball,
    so over the body it is a sum of solid harmonics r^l Y_lm about c whose terms fall as
    ``ratio^-l`` (the interior expansion of a potential, Jackson, *Classical
    Electrodynamics*, 3rd ed., sec. 3.6): the solid harmonics up to ``degree`` fitted by least
    squares to the exact values at ``2 (degree + 1)²`` of the points (farthest-point sampled)
    give it at all of them, ``Φ_far = W Φ_far[coarse]`` with ``W`` built once in the body
    frame (the harmonics of a degree are closed under rotation).  Error against the exact sum
    for the hawkmoth's wake at 4 m/s: 1.8e-6 of max |Φ_wake| (docs/validation/panel.md
    sec. 5, tests/aero/test_coupled.py).

    Args:
        points_b: the evaluation points in the body frame ``(n, 3)``.
        ratio, degree: far-field distance in body radii and harmonic degree.
    """

    def __init__(self, points_b: np.ndarray, ratio: float = WAKE_FAR_RATIO,
                 degree: int = WAKE_FAR_DEGREE):
        pts = np.asarray(points_b, dtype=float)
        self.centre_b = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
        radius = float(np.linalg.norm(pts - self.centre_b, axis=1).max())
        self.r_far = ratio * radius
        k = 2 * (degree + 1) ** 2
        self.coarse = _farthest_points(pts, k) if k < len(pts) else None
        if self.coarse is not None:
            H = _solid_harmonics((pts - self.centre_b) / radius, degree)
            self.W = H @ np.linalg.pinv(H[self.coarse])

    def far_rows(self, grid: np.ndarray, centre: np.ndarray) -> np.ndarray:
        """Rows ``(R,)`` of a ring grid ``(R+1, S+1, 3)`` whose every ring lies outside the
        far-field ball about ``centre`` (centroid distance minus the ring's radius)."""
        cen = 0.25 * (grid[:-1, :-1] + grid[1:, :-1] + grid[1:, 1:] + grid[:-1, 1:])
        rad = np.max([np.linalg.norm(c - cen, axis=-1) for c in
                      (grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:])], axis=0)
        return np.all(np.linalg.norm(cen - centre, axis=-1) - rad > self.r_far, axis=1)


def _farthest_points(pts: np.ndarray, k: int) -> np.ndarray:
    """Indices of k well-spread points: greedy farthest-point sampling from the point
    farthest from the mean."""
    idx = [int(np.argmax(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))]
    d = np.linalg.norm(pts - pts[idx[0]], axis=1)
    for _ in range(k - 1):
        idx.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(pts - pts[idx[-1]], axis=1))
    return np.array(idx)


def _solid_harmonics(x: np.ndarray, degree: int) -> np.ndarray:
    """Real solid harmonics r^l Re/Im Y_lm (0 <= m <= l <= degree) at points ``(n, 3)``:
    ``(n, (degree + 1)²)``."""
    from scipy.special import sph_harm_y

    r = np.linalg.norm(x, axis=1)
    th = np.arccos(np.clip(x[:, 2] / np.maximum(r, 1e-300), -1.0, 1.0))
    ph = np.arctan2(x[:, 1], x[:, 0])
    cols = []
    for n in range(degree + 1):
        for m in range(n + 1):
            y = sph_harm_y(n, m, th, ph) * r**n
            cols += [y.real] + ([y.imag] if m else [])
    return np.array(cols).T


#: Sample points per edge of each triangle of a wake ring in the ring-body proximity test
#: (:func:`_ring_fade`): (n + 1)(n + 2)/2 a triangle.
FADE_SAMPLES = 12
#: The body mesh (n_axial, n_circ) whose median panel diameter is the fade length of every mesh
#: of the body (:attr:`CoupledUVLMBody.fade_length`): the default mesh.
FADE_MESH = (32, 20)


@njit(cache=True, parallel=True)
def _soft_surface(points, cen, nrm, ell2):
    """Signed distance from the body surface and a surface normal, approximate and continuous:
    the plane distances (x - c_k)·n_k of the panels and their normals n_k averaged with weights
    exp(-(|x - c_k|² - d²_min)/ℓ²), which favour the nearest panels and vary continuously with
    x (a nearest-panel choice would jump).  Distance negative inside, exact on a panel's plane
    near its centroid; the normal is the weighted mean, normalised."""
    out = np.empty(points.shape[0])
    normal = np.empty((points.shape[0], 3))
    for m in prange(points.shape[0]):
        px, py, pz = points[m, 0], points[m, 1], points[m, 2]
        dmin, kmin = np.inf, 0
        for k in range(cen.shape[0]):
            d2 = (px - cen[k, 0]) ** 2 + (py - cen[k, 1]) ** 2 + (pz - cen[k, 2]) ** 2
            if d2 < dmin:
                dmin, kmin = d2, k
        num = den = nx = ny = nz = 0.0
        for k in range(cen.shape[0]):
            dx, dy, dz = px - cen[k, 0], py - cen[k, 1], pz - cen[k, 2]
            w = math.exp(-(dx * dx + dy * dy + dz * dz - dmin) / ell2)
            num += w * (dx * nrm[k, 0] + dy * nrm[k, 1] + dz * nrm[k, 2])
            den += w
            nx += w * nrm[k, 0]
            ny += w * nrm[k, 1]
            nz += w * nrm[k, 2]
        out[m] = num / den
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nn < 1e-6 * den:  # normals that cancel (deep inside): the nearest panel's
            nx, ny, nz, nn = nrm[kmin, 0], nrm[kmin, 1], nrm[kmin, 2], 1.0
        normal[m, 0], normal[m, 1], normal[m, 2] = nx / nn, ny / nn, nz / nn
    return out, normal


def push_profile(t: np.ndarray) -> np.ndarray:
    """The push-out's distance map in units of the offset δ (:meth:`BodyCoupling.push_out`):
    t ↦ 1/2 inside (t <= 0), (1 + t²)/2 on 0 < t < 1, t beyond; continuous with its slope."""
    t = np.asarray(t, float)
    return np.where(t >= 1.0, t, 0.5 * (1.0 + np.clip(t, 0.0, 1.0) ** 2))


@njit(cache=True, inline="always")
def _trilinear(x, y, z, lo, h, vals):
    """Trilinear interpolation of the grid ``vals`` (origin ``lo``, spacing ``h``); +inf
    outside the grid (the grid reaches beyond the fade band)."""
    n0, n1, n2 = vals.shape
    fx, fy, fz = (x - lo[0]) / h, (y - lo[1]) / h, (z - lo[2]) / h
    if not (0.0 <= fx < n0 - 1 and 0.0 <= fy < n1 - 1 and 0.0 <= fz < n2 - 1):
        return np.inf
    i, j, k = int(fx), int(fy), int(fz)
    u, v, w = fx - i, fy - j, fz - k
    c00 = vals[i, j, k] * (1 - u) + vals[i + 1, j, k] * u
    c10 = vals[i, j + 1, k] * (1 - u) + vals[i + 1, j + 1, k] * u
    c01 = vals[i, j, k + 1] * (1 - u) + vals[i + 1, j, k + 1] * u
    c11 = vals[i, j + 1, k + 1] * (1 - u) + vals[i + 1, j + 1, k + 1] * u
    return (c00 * (1 - v) + c10 * v) * (1 - w) + (c01 * (1 - v) + c11 * v) * w


@njit(cache=True)
def _ring_fade(g, lo, h, vals, s0, width, n):
    """Weight (R, S) of each ring of the grid ``g`` (R+1, S+1, 3; body frame) in the wake
    potential seen by the body: with s_lb a lower bound of the signed distance of the ring's
    two triangles (the smallest at (n+1)(n+2)/2 sample points of each, less the largest edge
    / n), w = 0 for s_lb <= s0, 1 for s_lb >= s0 + width, and the C¹ ramp 3t² - 2t³ between.
    Every quantity is continuous in the vertices (fixed samples), so w is too. Written in
    scalars (the corner and sample arithmetic of 3-vectors allocated an array per sample)."""
    nr, ns = g.shape[0] - 1, g.shape[1] - 1
    n0, n1, n2 = vals.shape
    hi = (lo[0] + (n0 - 1) * h, lo[1] + (n1 - 1) * h, lo[2] + (n2 - 1) * h)
    out = np.ones((nr, ns))
    cx = np.empty(4)
    cy = np.empty(4)
    cz = np.empty(4)
    for i in range(nr):
        for j in range(ns):
            for k, (a, b) in enumerate(((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1))):
                cx[k], cy[k], cz[k] = g[a, b, 0], g[a, b, 1], g[a, b, 2]
            if (cx.max() < lo[0] or cx.min() > hi[0] or cy.max() < lo[1] or cy.min() > hi[1]
                    or cz.max() < lo[2] or cz.min() > hi[2]):
                continue
            edge = 0.0
            for a, b in ((0, 1), (1, 2), (2, 3), (3, 0), (0, 2)):
                dx, dy, dz = cx[b] - cx[a], cy[b] - cy[a], cz[b] - cz[a]
                edge = max(edge, math.sqrt(dx ** 2 + dy ** 2 + dz ** 2))
            smin = np.inf
            for t in range(2):
                e1x, e1y, e1z = cx[1 + t] - cx[0], cy[1 + t] - cy[0], cz[1 + t] - cz[0]
                e2x, e2y, e2z = cx[2 + t] - cx[0], cy[2 + t] - cy[0], cz[2 + t] - cz[0]
                for u in range(n + 1):
                    for v in range(n + 1 - u):
                        fu, fv = u / n, v / n
                        smin = min(smin, _trilinear(cx[0] + fu * e1x + fv * e2x,
                                                    cy[0] + fu * e1y + fv * e2y,
                                                    cz[0] + fu * e1z + fv * e2z, lo, h, vals))
            tt = (smin - edge / n - s0) / width
            if tt <= 0.0:
                out[i, j] = 0.0
            elif tt < 1.0:
                out[i, j] = tt * tt * (3.0 - 2.0 * tt)
    return out


class RingFade:
    """Which wake rings the body sees: a ring whose sheet comes near the body surface is faded
    out of the wakes' potential on the body (module doc, "Wake rings at the body").

    The signed distance from the surface (:func:`_soft_surface`, ℓ = the median panel
    diameter D) is tabulated once on a grid of spacing D/2 over the body's box widened by the
    band, and interpolated trilinearly (continuous).  A ring's weight (:func:`_ring_fade`) is 0
    within ``s0`` of the surface, 1 beyond ``s0 + width``, a C¹ ramp between.

    Args:
        mesh: the closed body mesh (body frame).
        width: ramp width in units of ``length`` (> 0).
        s0: the inner edge of the ramp in median panel diameters D of ``mesh`` (>= 0): a
            margin for the grid's interpolation error and the collocation points' inset (both
            shrink with D), so that a sheet through a collocation point (slightly inside the
            surface) has weight 0.
        length: the unit of ``width`` in metres (default: the median panel diameter D of
            ``mesh``); :class:`CoupledUVLMBody` gives its :attr:`~CoupledUVLMBody.fade_length`,
            the same for every mesh of a body, so that the faded model is the same physical
            model at every mesh resolution.
    """

    def __init__(self, mesh: SurfaceMesh, width: float = 1.0, s0: float = 0.1,
                 length: float | None = None):
        D = float(np.median(mesh.diameters))
        length = D if length is None else require_range("length", length, 0.0, 1.0,
                                                        lo_open=True)
        self.width = require_range("wake_fade", width, 0.0, 100.0, lo_open=True) * length
        self.s0 = float(s0) * D
        self.h = 0.5 * D
        margin = self.s0 + self.width + 2.0 * self.h
        self.lo = mesh.vertices.min(axis=0) - margin
        n = np.ceil((mesh.vertices.max(axis=0) + margin - self.lo) / self.h).astype(int) + 1
        # nodes symmetric about y = 0, so that a ring and its image in the half model get the
        # same weight at a mirror-symmetric body (the half system needs a symmetric potential)
        half_y = int(np.ceil((np.abs(mesh.vertices[:, 1]).max() + margin) / self.h))
        self.lo[1], n[1] = -half_y * self.h, 2 * half_y + 1
        axes = [self.lo[k] + self.h * np.arange(n[k]) for k in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        self.values = _soft_surface(nodes, mesh.centroids, mesh.normals,
                                    D * D)[0].reshape(tuple(n))

    def weights(self, grid_b: np.ndarray) -> np.ndarray:
        """Weights ``(R, S)`` of the rings of a grid ``(R+1, S+1, 3)`` in the body frame."""
        return _ring_fade(np.ascontiguousarray(grid_b, dtype=float), self.lo, self.h,
                          self.values, self.s0, self.width, FADE_SAMPLES)


def wake_potential_doublet(points: np.ndarray, surfaces, symmetry: bool,
                           theta: float | None = None, far: HarmonicFarField | None = None,
                           centre: np.ndarray | None = None, fade=None) -> np.ndarray:
    """Wake potential ``(m,)`` at ``points`` as the direct solid-angle potential of the wakes'
    doublet sheets (and images), :func:`sheet_potential`: exact, or with ``theta`` blocks of
    :data:`WAKE_BLOCK` rings as multipoles beyond that opening criterion; with ``far`` (built
    for these ``points``, body centre at ``centre``) the far rows' potential by its
    :class:`HarmonicFarField`.  ``fade``: a function of a ring grid ``(R+1, S+1, 3)``
    (inertial) giving each ring's weight ``(R, S)`` (:class:`RingFade`, via
    :meth:`BodyCoupling.ring_weights`); the rings' circulations, and their images', are
    multiplied by it."""
    use_far = far is not None and far.coarse is not None
    out = np.zeros(len(points))
    out_c = np.zeros(len(far.coarse)) if use_far else None
    for s in surfaces:
        if s.n_rows > 0:
            grid, gam = s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows]
            if fade is not None:
                # the image ring's weight is its ring's: in the half model the body is
                # mirror-symmetric and in the symmetry plane, and the half system needs a
                # potential symmetric to round-off
                gam = gam * fade(grid)
            for mirror in (False, True) if symmetry else (False,):
                rows = None
                if use_far:
                    g = grid * np.array([1.0, -1.0, 1.0]) if mirror else grid
                    far_rows = far.far_rows(g, centre)
                    rows = ~far_rows
                    if far_rows.any():
                        out_c += sheet_potential(points[far.coarse], grid, gam, s.sign, mirror,
                                                 theta, rows=far_rows)
                out += sheet_potential(points, grid, gam, s.sign, mirror, theta, rows=rows)
    return out + far.W @ out_c if use_far else out


def _floor_cores(sheets, core_sq: float):
    """The vertex sheets with every leg's core radius at least sqrt(core_sq)."""
    if core_sq <= 0.0:
        return sheets
    verts, span, chord, blocks, scully = sheets
    out = []
    for legs in (span, chord):
        legs = legs.copy()
        r0sq = legs[2] ** 2 + legs[3] ** 2 + legs[4] ** 2
        floor = core_sq * r0sq if scully else (core_sq * r0sq) ** 2
        live = legs[0] != 0.0
        legs[1, live] = np.maximum(legs[1, live], floor[live])
        out.append(legs)
    return verts, out[0], out[1], blocks, scully


def wake_potential_line(points: np.ndarray, surfaces, t: float, options, symmetry: bool,
                        n_gauss: int, length: float, core_sq: float = 0.0) -> np.ndarray:
    """Wake potential (eq. 10) ``(m,)`` at ``points`` (inertial): ``-∫_0^∞ u_w·e_z ds`` along
    the vertical ray, plus the jump of every wake ring the ray crosses (module doc);
    ``core_sq`` a floor of the wake's squared core radii."""
    pts = np.ascontiguousarray(points, dtype=float)
    surf = [s for s in surfaces if s.n_rows > 0]
    if not surf or len(pts) == 0:
        return np.zeros(len(pts))
    sheets = _floor_cores(_pack_vertices(surf, ("wake",), t, options, symmetry), core_sq)
    s, w = _gauss_ray(n_gauss, length)
    ray = pts[:, None, :] + s[None, :, None] * np.array([0.0, 0.0, 1.0])
    uz = _velocity(ray.reshape(-1, 3), sheets)[:, 2].reshape(len(pts), n_gauss)
    phi = -(uz @ w)
    for sf in surf:
        grid = sf.wake_verts[: sf.n_rows + 1]
        for mirror in (False, True) if symmetry else (False,):
            ys = -1.0 if mirror else 1.0
            x, y = grid[..., 0], ys * grid[..., 1]
            bbox = np.stack([np.minimum(x[:-1], x[1:]).min(axis=1),
                             np.maximum(x[:-1], x[1:]).max(axis=1),
                             np.minimum(y[:-1], y[1:]).min(axis=1),
                             np.maximum(y[:-1], y[1:]).max(axis=1)], axis=1)
            phi += sf.sign * _ray_jumps(pts, np.ascontiguousarray(grid),
                                        np.ascontiguousarray(sf.wake_gamma[: sf.n_rows]),
                                        mirror, bbox)
    return phi


def _theta(name: str, value: float | None) -> float | None:
    """An opening criterion: None (exact) or a number in (0, 1]."""
    return None if value is None else require_range(name, value, 0.0, 1.0, lo_open=True)


# ---------------------------------------------------------------------------------------------
# the body in the UVLM
# ---------------------------------------------------------------------------------------------
class BodyCoupling:
    """The body's part of the joint wing-body-wake system (module doc), in one time level.

    Args:
        body: the :class:`PanelBody` (LU of its doublet matrix built once).
        rho: air density.
        n_gauss: Gauss nodes of the wake-potential line integral (eq. 10).
        length: scale L of the line integral's mapping to infinity (m), e.g. the wing length.
        push_offset: distance outside the surface a wake vertex is put when pushed out (m).
        wake_potential, wake_theta, wake_far: as :class:`CoupledUVLMBody`.
        fade: the :class:`RingFade` of the body (``CoupledUVLMBody(wake_fade=...)``, built
            once per bound model: its distance table costs a tenth of a wingbeat), or None.
    """

    def __init__(self, body: PanelBody, rho: float, n_gauss: int, length: float,
                 push_offset: float, wake_potential: str = "doublet",
                 wake_theta: float | None = None, wake_far: bool = True,
                 fade: RingFade | None = None):
        # the options come checked from CoupledUVLMBody, the one place a user sets them
        self.body = body
        self.state = body.unsteady(rho=rho)
        self.n_gauss = n_gauss
        self.length = float(length)
        self.push_offset = float(push_offset)
        D = float(np.median(body.mesh.diameters))
        self._ell2 = D * D  # the soft surface's length scale, RingFade's
        self.core_sq = 0.0
        self.wake_potential = wake_potential
        self.wake_theta = wake_theta
        self.wake_far = bool(wake_far)
        self.fade = fade
        self.n_faded = 0  # wake rings seen with weight < 1 (images alike), summed over levels
        self.weights: list[np.ndarray] = []  # the wake rings' weights of the latest solve,
        # one array per wake (its image's the same), in the order of the surfaces
        self.bound_weights = None  # the bound rings' weights of the latest solve (all lattices)
        self.n_faded_bound = 0  # bound rings with weight < 1, summed over the levels
        self._far: dict[bool, HarmonicFarField] = {}  # per symmetry: half or all points
        m = body.mesh
        self._lo = m.vertices.min(axis=0)
        self._hi = m.vertices.max(axis=0)
        self.pose = None  # (R, p, v_local, omega_local) at the level being solved
        self.pose_prev = None
        self.sigma = self.mu = self.sigma_prev = self.mu_prev = None
        self.result: PanelResult | None = None
        self.residual = 0.0
        self.n_pushed = 0
        self.clipped: list[np.ndarray] = []  # per lattice, the panels clipped at this level
        self.n_clipped = 0  # clipped panels summed over the levels
        self.u_wing = None  # body-induced velocity at the wing collocation points (inertial)
        self.extra_potential = None  # wings' + wakes' potential at the body collocation points
        self.timings: dict[str, float] = {}

    # ----------------------------------------------------------- geometry helpers
    def to_body(self, x: np.ndarray, pose=None) -> np.ndarray:
        R, p = (pose or self.pose)[:2]
        return (x - p) @ R

    def inside(self, xb: np.ndarray) -> np.ndarray:
        """Points (body frame) inside the closed body: total solid angle of the surface."""
        out = np.zeros(len(xb), dtype=bool)
        cand = np.all((xb > self._lo) & (xb < self._hi), axis=1)
        if np.any(cand):
            n = self.body.mesh.n_panels
            phi = pk.induced_potential(np.ascontiguousarray(xb[cand]), np.zeros(n), np.ones(n),
                                       *self.body._geo)
            out[cand] = phi > 0.5  # +1 inside, 0 outside (outward normals)
        return out

    def ring_weights(self, grid: np.ndarray) -> np.ndarray:
        """Weights ``(R, S)`` of the rings of an inertial ring grid in the wakes' potential on
        the body at the current pose (:class:`RingFade`); counted and kept in order of use."""
        w = self.fade.weights(self.to_body(grid.reshape(-1, 3)).reshape(grid.shape))
        self.n_faded += int(np.count_nonzero(w < 1.0))
        self.weights.append(w)
        return w

    # ----------------------------------------------------------- hooks of the solver
    def velocity_at(self, x: np.ndarray) -> np.ndarray:
        """Velocity (inertial) induced at inertial points by the previous level's body."""
        if self.mu_prev is None or len(x) == 0:
            return np.zeros_like(x)
        tic = time.perf_counter()
        R = self.pose_prev[0]
        xb = self.to_body(x, self.pose_prev)
        u = self.body.induced_velocity(xb, self.sigma_prev, self.mu_prev, BODY_THETA) @ R.T
        self._tick("body-on-wake", tic)
        return u

    def push_out(self, x: np.ndarray) -> np.ndarray:
        """Wake vertices (inertial, at the current level) moved out of the body (module doc):
        a vertex at soft signed distance d < δ (δ = ``push_offset``, :func:`_soft_surface`)
        goes along the soft normal to distance δ·:func:`push_profile`(d/δ), i.e. from inside
        to δ/2 (0.2-0.4 δ where the surface curves: the soft distance is not linear along the
        normal there; tested), a vertex beyond δ stays: a map continuous in the vertex (a push
        that switched on when the vertex crossed the surface made the trims' residual jump:
        in hover by 8e-4 where 3 more of the 76 vertices went in).  A vertex that the exact
        test still finds inside (the soft distance is approximate) is pushed along its nearest
        panel's normal, at most three times, else the step is rejected."""
        if self.pose is None:
            return x
        tic = time.perf_counter()
        R, p = self.pose[:2]
        xb = self.to_body(x)
        m = self.body.mesh
        delta = self.push_offset
        # the body's box widened by 3δ: the soft distance, a mean of plane distances, can be
        # below δ a little beyond the box widened by δ (at the nose's triangle fan)
        near = np.flatnonzero(np.all((xb > m.vertices.min(axis=0) - 3 * delta)
                                     & (xb < m.vertices.max(axis=0) + 3 * delta), axis=1))
        if len(near):
            d, nrm = _soft_surface(np.ascontiguousarray(xb[near]), m.centroids, m.normals,
                                   self._ell2)
            move = d < delta
            k = near[move]
            self.n_pushed += int(np.count_nonzero(self.inside(xb[k])))  # inside, before
            xb[k] += ((delta * push_profile(d[move] / delta) - d[move])[:, None] * nrm[move])
        for _ in range(3):
            bad = np.flatnonzero(self.inside(xb))
            if len(bad) == 0:
                self._tick("push-out", tic)
                return xb @ R.T + p
            d2 = ((xb[bad, None, :] - m.centroids[None]) ** 2).sum(axis=2)
            k = np.argmin(d2, axis=1)
            h = np.einsum("ij,ij->i", xb[bad] - m.centroids[k], m.normals[k])
            xb[bad] += (delta - h)[:, None] * m.normals[k]
        bad = np.flatnonzero(self.inside(xb))
        if len(bad):
            raise StepRejected(f"{len(bad)} wake vertices stay inside the body after three "
                               f"push-outs (first at body-frame {xb[bad[0]]})")
        self._tick("push-out", tic)
        return xb @ R.T + p

    def solve(self, surfaces: list[_Surface], symmetry: bool, a_ww: np.ndarray, b_w: np.ndarray,
              t: float, options) -> np.ndarray:
        """Joint solve of Γ (all lattices) and μ for wing rows ``a_ww Γ = b_w`` (the UVLM's)
        and the body rows; returns Γ and keeps μ, the body-induced wing velocity and the
        residual (module doc)."""
        tic = time.perf_counter()
        body, mesh = self.body, self.body.mesh
        R, p, v, om = self.pose
        sg6, mu6 = body.motion_response()
        u6 = np.r_[v, om]  # the body's rigid motion, body axes
        sigma = body.sources(v, om)  # eq. 9
        colloc = np.concatenate([s.colloc for s in surfaces])
        normals = np.concatenate([s.normals for s in surfaces])
        xb, nb = self.to_body(colloc), normals @ R
        clip = self.inside(xb)
        clip |= np.concatenate([_corners_inside(s, self) for s in surfaces])
        self.n_clipped += int(clip.sum())
        self.clipped = [clip[o:o + s.n] for s, o in
                        zip(surfaces, np.cumsum([0] + [s.n for s in surfaces]), strict=False)]
        a_wb, u_src_b, vd = pk.normal_velocity_coupling(
            np.ascontiguousarray(xb), np.ascontiguousarray(nb), sigma, *body._geo, body._mom)
        b_w = b_w - np.einsum("ik,ik->i", u_src_b, nb)
        tic = self._tick("body-on-wing", tic)
        # wings' bound rings (and images) and wakes on the body collocation points; in the
        # half model their potential is symmetric in y, so it is needed, and the body rows
        # solved, at one panel of each mirror pair only (PanelBody.half_system)
        half = body.half_system() if symmetry else None
        rows = slice(None) if half is None else half[0]
        xc = mesh.centroids[rows] @ R.T + p
        a_bw = np.concatenate([_bound_potential(xc, s, symmetry) for s in surfaces], axis=1)
        if self.wake_potential == "doublet":
            far = None
            if self.wake_far:
                if symmetry not in self._far:
                    self._far[symmetry] = HarmonicFarField(mesh.centroids[rows])
                far = self._far[symmetry]
            self.weights = []
            phi_w = wake_potential_doublet(xc, surfaces, symmetry, self.wake_theta, far,
                                           None if far is None else far.centre_b @ R.T + p,
                                           None if self.fade is None else self.ring_weights)
        else:
            phi_w = wake_potential_line(xc, surfaces, t, options, symmetry, self.n_gauss,
                                        self.length, self.core_sq)
        tic = self._tick("wing-and-wake-on-body", tic)
        D = body.influence_matrices[1]
        s_sigma = sg6 @ u6
        mu_sigma = mu6 @ u6  # the sources' part, D⁻¹(-Sσ), for any body motion
        if half is None:
            expand = slice(None)
            y = lu_solve(body._lu, np.column_stack([a_bw, phi_w]))
        else:  # the symmetric rest halved
            _, expand, inv_h = half
            y = inv_h @ np.column_stack([a_bw, phi_w])
        mu0 = mu_sigma - y[expand, -1]
        Z = y[expand, :-1]
        if self.fade is not None:  # bound rings near the body faded too (module doc)
            a_ww, a_wb, b_w, clip = self._fade_rows(surfaces, a_ww, a_wb, b_w, clip)
        a_wb[clip] = 0.0
        b_w[clip] = 0.0
        a = a_ww - a_wb @ Z
        a[clip] = 0.0
        a[clip, np.flatnonzero(clip)] = 1.0
        gam, _ = kernels.solve_dense(np.ascontiguousarray(a),
                                     np.ascontiguousarray(b_w - a_wb @ mu0))
        mu = mu0 - Z @ gam
        extra = (a_bw @ gam + phi_w)[expand]  # the wings' and wakes' potential, every panel
        # residual of the whole system (both block rows, every body row), relative
        a_full = a_ww.copy()
        a_full[clip] = 0.0
        a_full[clip, np.flatnonzero(clip)] = 1.0
        r_w = a_full @ gam + a_wb @ mu - b_w
        r_b = D @ mu + s_sigma + extra
        scale = max(np.abs(b_w).max(), np.abs(s_sigma + phi_w[expand]).max(), 1e-300)
        self.residual = float(max(np.abs(r_w).max(), np.abs(r_b).max()) / scale)
        if not (np.isfinite(self.residual) and self.residual <= _RESIDUAL_TOL):
            raise StepRejected(f"t = {t:.6g} s: wing-body solve failed, relative residual "
                               f"{self.residual:.3g} (allowed {_RESIDUAL_TOL})")
        self.sigma, self.mu = sigma, mu
        self.extra_potential = extra
        self.u_wing = (u_src_b + (vd.reshape(-1, len(mu)) @ mu).reshape(-1, 3)) @ R.T
        self._tick("solve", tic)
        return gam

    def _fade_rows(self, surfaces, a_ww, a_wb, b_w, clip):
        """Wing rows with the bound rings' :class:`RingFade` weights w: row i becomes
        w_i (its Neumann row) + (1 - w_i) a_ii Γ_i = 0 (a_ii ring i's own normal-wash at its
        collocation point), so Γ_i goes continuously from the
        Neumann solution (w = 1, the ring farther than the band from the body) to 0 (w = 0,
        its sheet within 0.1 D of the surface: clipped), where the hard clip jumps."""
        w = np.concatenate([self.fade.weights(self.to_body(s.rings.reshape(-1, 3)).reshape(
            s.rings.shape)).ravel() for s in surfaces])
        self.bound_weights = w
        self.n_faded_bound += int(np.count_nonzero(w < 1.0))
        # each ring's own influence on its collocation point, not a_ww's diagonal: in the
        # half model that one holds the image ring's too, and the faded rows (0 < w < 1) would
        # then differ from the explicit pair's
        d = np.concatenate([np.diag(s.own_matrix()) for s in surfaces])
        a_ww = a_ww * w[:, None]
        a_ww[np.diag_indices_from(a_ww)] += (1.0 - w) * d
        return a_ww, a_wb * w[:, None], b_w * w, clip | (w == 0.0)

    def pressure(self, t: float) -> PanelResult:
        """Eq. 11 at the solved level (∂Φ/∂t from the μ history), eq. 12 loads; advances the
        state to ``t``."""
        tic = time.perf_counter()
        _, _, v, om = self.pose
        self.result = self.state.step(t, v, om, extra_potential=self.extra_potential,
                                      mu=self.mu)
        self.sigma, self.mu = self.result.sigma, self.result.mu
        self.sigma_prev, self.mu_prev, self.pose_prev = self.sigma, self.mu, self.pose
        self._tick("pressure", tic)
        return self.result

    def _tick(self, key: str, tic: float) -> float:
        now = time.perf_counter()
        self.timings[key] = self.timings.get(key, 0.0) + now - tic
        return now


def _corners_inside(s: _Surface, c: BodyCoupling) -> np.ndarray:
    """Per panel of a lattice, whether any of its 4 corners (at the pose) lies inside the
    body: ``(n,)``; each lattice corner tested once."""
    cor = s.lattice.corners
    ins = c.inside(c.to_body(cor.reshape(-1, 3) @ s.R.T + s.p)).reshape(cor.shape[:2])
    return (ins[:-1, :-1] | ins[:-1, 1:] | ins[1:, 1:] | ins[1:, :-1]).ravel()


def _bound_potential(xc: np.ndarray, s: _Surface, symmetry: bool) -> np.ndarray:
    """Potential of the unit bound rings of one lattice (plus its image) at ``xc``."""
    a = ring_potential_matrix(xc, s.rings, s.sign)
    if symmetry:
        a = a + ring_potential_matrix(xc, s.rings, s.sign, mirror=True)
    return a


class _CoupledSolver(UVLMSolver):
    """The UVLM time march with the body in the joint solve, the loads and the convection."""

    def __init__(self, lattices, options, symmetry: bool, coupling: BodyCoupling):
        super().__init__(lattices, options, symmetry=symmetry)
        self._lu = None  # the wing block is always part of the joint system
        self.coupling = coupling

    def _extra_convection(self, pts):
        return self.coupling.velocity_at(pts)

    def _constrain_wake(self, pts, t):
        return self.coupling.push_out(pts)

    def _solve(self, vinf, u_wake, n, t):
        gam = self.coupling.solve(self._surf, self.symmetry, self._full_matrix(),
                                  self._rhs(vinf, u_wake), t, self.options)
        for s, lo in zip(self._surf, self._offsets[:-1], strict=True):
            s.gamma = gam[lo : lo + s.n].reshape(s.nc, s.ns)

    def _loads(self, t, dt, vinf, u_ind, sheets) -> UVLMLoads:
        loads = super()._loads(t, dt, vinf, u_ind + self.coupling.u_wing, sheets)
        self.coupling.pressure(t)
        return loads


_BLAS: list = []  # the ThreadpoolController, made at the first step (numpy's and scipy's
# OpenBLAS are loaded by then: the body's LU factorisation at bind)


def _one_blas_thread():
    """A context in which BLAS (numpy's and scipy's OpenBLAS) runs on one thread: a coupled
    step's products and LU solves are small (n ≈ 640), and OpenBLAS's threads, which spin after
    each call, took the cores from numba's parallel kernels (one process on 2 cores: 3
    wingbeats at 2 m/s 6.71 s with OpenBLAS's default 2 threads, 2.49 s with 1;
    benchmarks/README.md, "OpenBLAS threads"). Dask's workers run with one BLAS thread already,
    so serial and Dask runs now compute alike."""
    if not _BLAS:
        _BLAS.append(ThreadpoolController())
    return _BLAS[0].limit(limits=1, user_api="blas")


class CoupledUVLMBody(UVLMAero):
    """UVLM wings, their wakes and the panel body as one system; ``aero="uvlm+body"``.

    Args:
        nc, ns, options, half_model, record_frames: as :class:`UVLMAero`.
        n_axial, n_circ: body mesh (:func:`insectdyn.aero.mesh.body_mesh`) unless ``mesh``;
            default 32 x 20 (640 panels): the body's wingbeat-mean loads at 4 m/s agree with
            40 x 24 within 10 % there, while 24 x 16 still showed wake-encounter spikes
            (docs/validation/panel.md sec. 5).
        mesh: a closed body mesh in the body frame (origin = free-flyer joint), e.g. from STL.
        n_gauss: Gauss nodes of the wake potential's line integral (eq. 10).
        wake_potential: "doublet" (default): the wakes' potential on the body as the direct
            solid-angle potential of their doublet sheets; "line": the paper's eq. 10, the line
            integral of the (cored) wake velocity (module doc, docs/validation/panel.md sec. 5).
        wings: False: the body alone in the coupled model's frames and time march (no lattice;
            a check against the panel method's own entry points).
        wake_theta: None (default): the wakes' doublet potential exact; a value in (0, 1]:
            blocks of :data:`WAKE_BLOCK` wake rings as multipoles beyond that opening
            criterion (:func:`sheet_potential`; faster, with the error measured in
            docs/validation/panel.md sec. 5).
        wake_far: True (default): the potential of the wake rows beyond
            :data:`WAKE_FAR_RATIO` body radii by its :class:`HarmonicFarField` (exact values
            at a few body points, solid harmonics to degree :data:`WAKE_FAR_DEGREE`); False:
            every body point sees every ring.
        wake_fade: a width in units of :attr:`fade_length` (default 1.0): a wake ring whose
            sheet comes within 0.1 D (D the mesh's median panel diameter) plus ``wake_fade``
            fade lengths of the body surface is faded out of the body's wake potential, and a
            bound ring likewise out of the wing system (:class:`RingFade`; module doc, "Wake
            rings at the body"), which makes the trims' residual continuous in the
            kinematics; None: off, every wake ring enters the body's wake potential with its
            circulation and the wing's root panels are clipped by the hard test (trims stall
            on the jumps, hover loads follow the push-out offset: docs/validation/panel.md
            sec. 5, items 5 and 6).

    ``fade_length`` (set by :meth:`bind`, metres): the median panel diameter of the model's
    body at the default mesh (:data:`FADE_MESH`, 32 x 20), whatever mesh is in use; the unit of
    the fade band's width and of the push-out offset, so that both are the same distances
    from the body at every mesh and a finer mesh converges to the same faded model (with them
    in each mesh's own diameters, the model itself changed with the mesh:
    docs/validation/panel.md sec. 5, item 8).  At the default mesh it is that mesh's D, as before.

    The wrench on joint 1 is the body's (about the body origin, body frame); the wing joints
    carry the wings' as in :class:`UVLMAero`.  ``coupling`` (:class:`BodyCoupling`) holds the
    latest body solution, the residual of the joint solve, the push-out and clip counts.

    In hover the wake stays at the body; without the fade the body loads follow the push-out
    offset (docs/validation/panel.md sec. 5, item 5), with it (the default) they do not
    (median body |F| 0.2-0.5 mN for offsets of 1-6 panel diameters, against 131-17 mN
    without), because the sheet that hugs the body lies within the band.
    """

    name = "uvlm+body"
    label = "UVLM + body panels"

    def __init__(self, nc: int = 4, ns: int = 8, options=None, half_model: bool = True,
                 record_frames: bool = False, n_axial: int = 32, n_circ: int = 20,
                 mesh: SurfaceMesh | None = None, n_gauss: int = 16,
                 wake_potential: str = "doublet", wings: bool = True,
                 wake_theta: float | None = None, wake_far: bool = True,
                 wake_fade: float | None = 1.0):
        super().__init__(nc, ns, options, half_model, record_frames)
        self.n_axial = require_int_range("n_axial", n_axial, 4, 400)
        self.n_circ = require_int_range("n_circ", n_circ, 4, 400)
        self._mesh = mesh
        self.n_gauss = require_int_range("n_gauss", n_gauss, 2, 200)
        if wake_potential not in WAKE_POTENTIALS:
            raise ParameterError(f"wake_potential: {wake_potential!r}; allowed: "
                                 f"{', '.join(WAKE_POTENTIALS)}")
        self.wake_potential = wake_potential
        self.wake_theta = _theta("wake_theta", wake_theta)
        self.wake_far = bool(wake_far)
        self.wake_fade = (None if wake_fade is None else
                          require_range("wake_fade", wake_fade, 0.0, 100.0, lo_open=True))
        self.wings = bool(wings)
        self.panel_body: PanelBody | None = None
        self.ring_fade: RingFade | None = None
        self.fade_length: float | None = None
        self.coupling: BodyCoupling | None = None

    def bind(self, model) -> CoupledUVLMBody:
        mesh = self._mesh if self._mesh is not None else body_mesh(model, self.n_axial,
                                                                   self.n_circ)
        self.panel_body = PanelBody(mesh)  # influence matrices + LU once per bound model
        at_default = self._mesh is None and (self.n_axial, self.n_circ) == FADE_MESH
        default = mesh if at_default else body_mesh(model, *FADE_MESH)  # not built twice
        self.fade_length = float(np.median(default.diameters))
        self.ring_fade = (None if self.wake_fade is None else
                          RingFade(mesh, self.wake_fade, length=self.fade_length))
        super().bind(model)
        if self.options.load_method != "bernoulli":
            raise ParameterError("uvlm+body: options.load_method must be 'bernoulli' (the body's "
                                 "velocity enters the wings' pressure jump at the collocation "
                                 "points)")
        return self

    def _make_solver(self) -> UVLMSolver:
        pf = self.model.geometry.planform
        # assumed: push-out offset = the fade length (the median panel diameter of the default
        # body mesh), so that a pushed wake filament is as far from the surface as the default
        # panels are wide (they resolve its field) and as far at every mesh; with the wake's
        # core r0 (0.45 mm) instead the 4 m/s body means moved by more
        # (docs/validation/panel.md sec. 5)
        offset = self.fade_length
        self.coupling = BodyCoupling(self.panel_body, self.options.rho, self.n_gauss,
                                     float(np.max(pf.y) - np.min(pf.y)), offset,
                                     self.wake_potential, self.wake_theta, self.wake_far,
                                     self.ring_fade)
        return _CoupledSolver(self.lattices, self.options, self.half_model, self.coupling)

    def _body_pose(self, q: np.ndarray, v: np.ndarray):
        import pinocchio as pin

        R = pin.Quaternion(np.asarray(q[3:7])).toRotationMatrix()
        return (R, np.array(q[:3], dtype=float), np.array(v[:3], dtype=float),
                np.array(v[3:6], dtype=float))

    def commit(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        with _one_blas_thread():
            self._commit(t, q, v)

    def _commit(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        c = self.coupling
        if c is None:
            raise ParameterError("uvlm+body: commit before bind(model)")
        c.pose = self._body_pose(q, v)
        if self.wings:
            super().commit(t, q, v)
            return
        c.extra_potential, c.mu = np.zeros(self.panel_body.mesh.n_panels), None  # solved there
        c.pressure(t)
        self._t_prev, self._wrench_prev = self._t_last, self._wrench
        self._t_last = t
        self._wrench = np.zeros((self.model.pin_model.njoints, 6))
        self._wrench[1] = np.r_[c.result.force_b, c.result.moment_b]

    _STATE = (*UVLMAero._STATE, "coupling")  # the body's μ history is state too

    def _shared(self) -> list:
        # fixed after bind: the body's LU factor and the fade's distance table
        return [*super()._shared(), self.panel_body, self.ring_fade]

    def _joint_wrenches(self, loads: UVLMLoads) -> np.ndarray:
        out = super()._joint_wrenches(loads)
        r = self.coupling.result
        out[1, :3] += r.force_b
        out[1, 3:] += r.moment_b
        return out

    def frame(self) -> AeroFrame:
        """The UVLM layers plus the body's: panel corners (n, 4, 3, inertial; a triangle repeats
        its first corner), corner counts and p_ref - p (eq. 11, Pa) per panel."""
        c = self.coupling
        wings = super().frame() if self.wings else AeroFrame(t=self._t_last)
        R, p = c.pose[:2]
        return replace(wings, body_panels=self.panel_body.mesh.corners @ R.T + p,
                       body_pressure=c.result.pressure.copy())
