"""Numba kernels of the constant-strength source and doublet panel (flat triangle or quad).

Conventions (those of the paper, Nguyen et al. ICAS 2016, eq. 5): a panel of unit source
strength has the potential ``φ_σ(P) = -1/(4π) ∫ 1/r dS`` and a panel of unit doublet strength
``φ_μ(P) = +1/(4π) ∫ n·∇_P(1/r) dS = -Ω(P)/(4π)``, where ``Ω(P) = ∫ n·(P-Q)/|P-Q|³ dS`` is the
signed solid angle of the panel (positive on the side its normal points to).  So the potential
jumps by ``-μ`` from inside to outside (eq. 7, μ = Φ_i - Φ) and its normal derivative by σ.

Exact formulas for a flat polygon with corners q_k, edge k from q_k to q_{k+1} of length l_k,
in-plane outward edge normal ν_k = t_k × n, h = n·(P - q), r_k = |P - q_k| (Katz & Plotkin,
*Low-Speed Aerodynamics*, 2nd ed., eqs. 10.95-10.105, written in vector form):

- ``∫ 1/r dS = Σ_k ν_k·(q_k - P) L_k - h Ω`` with ``L_k = ln((r_k + r_{k+1} + l_k) /
  (r_k + r_{k+1} - l_k))``;
- source velocity ``∇φ_σ = (Σ_k ν_k L_k + Ω n) / (4π)``;
- Ω as the sum of the triangles (0,1,2) and (0,2,3) of the van Oosterom & Strackee (1983)
  formula; the doublet velocity ``∇φ_μ`` is that of a vortex ring of unit circulation around
  the corners in their order, counter-clockwise seen from the +n side (the doublet-vortex
  ring equivalence, K&P §10.4.2).  Corner offsets and lengths are computed once per
  point-panel pair and shared by all terms.

Beyond ``FAR_FIELD`` panel diameters the panel is a point source ``-A/(4π d)`` or point doublet
``-A n·d/(4π d³)`` at its area centroid (``d = P - c``), with the matching velocities.  The
velocities (not the potentials, whose matrices the body's own system is built of) use, between
``NEAR_FIELD`` and ``FAR_FIELD`` diameters, the expansion to second order instead of the exact
panel (:func:`_second_order`): the area centroid makes the first moment vanish, so the next
term is the panel's second area moment M (:func:`second_moments`); its error at 4 diameters,
2.1e-3 of the panel's velocity, is below the point singularities' 7.6e-3 just beyond 8 (both
the hawkmoth body's worst over every fifth panel and 30 directions, tested), and it costs far
less than the exact panel (two solid angles, four logarithms): the body's velocity at the
wake vertices of a hover residual 1.9x faster.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

FAR_FIELD = 8.0  # panel diameters beyond which the point-singularity expansion is used
NEAR_FIELD = 4.0  # panel diameters beyond which a velocity is the second-order expansion
_FOUR_PI = 4.0 * np.pi
_TINY = 1e-300


@njit(cache=True, inline="always")
def _tri_omega(x1, y1, z1, l1, x2, y2, z2, l2, x3, y3, z3, l3):
    """Signed solid angle of the triangle with corner offsets r_k = q_k - P (lengths l_k),
    positive on the side its normal (q2-q1)x(q3-q1) points to (van Oosterom & Strackee)."""
    num = x1 * (y2 * z3 - z2 * y3) + y1 * (z2 * x3 - x2 * z3) + z1 * (x2 * y3 - y2 * x3)
    den = (l1 * l2 * l3 + (x1 * x2 + y1 * y2 + z1 * z2) * l3
           + (x1 * x3 + y1 * y3 + z1 * z3) * l2 + (x2 * x3 + y2 * y3 + z2 * z3) * l1)
    return -2.0 * np.arctan2(num, den)


@njit(cache=True, inline="always")
def _edge(xa, ya, za, la, xb, yb, zb, lb, n):
    """Edge a->b with corner offsets r = q - P: (ν·r_a L, ν L (3), unit ring-leg velocity (3)).

    ν = t × n is the in-plane outward edge normal, L = ln((la+lb+l)/(la+lb-l)); the ring leg
    is the Biot-Savart segment a->b of unit circulation (zero on its line)."""
    tx, ty, tz = xb - xa, yb - ya, zb - za
    lk = np.sqrt(tx * tx + ty * ty + tz * tz)
    ux, uy, uz = tx / lk, ty / lk, tz / lk
    nux, nuy, nuz = uy * n[2] - uz * n[1], uz * n[0] - ux * n[2], ux * n[1] - uy * n[0]
    den = la + lb - lk
    lg = np.log((la + lb + lk) / den) if den > 1e-14 * lk else 0.0
    dist = nux * xa + nuy * ya + nuz * za
    cx, cy, cz = ya * zb - za * yb, za * xb - xa * zb, xa * yb - ya * xb
    c2 = cx * cx + cy * cy + cz * cz
    f = 0.0
    if c2 > 1e-24 * lk * lk * lk * lk and la > 0 and lb > 0:
        f = (tx * (xb / lb - xa / la) + ty * (yb / lb - ya / la) + tz * (zb / lb - za / la)) / c2
    return dist * lg, nux * lg, nuy * lg, nuz * lg, f * cx, f * cy, f * cz


@njit(cache=True)
def _exact(p, cor, nc, n):
    """Σ ν·r L, Ω, Σ ν L (3) and the unit ring velocity ×4π (3) of a flat panel at p.

    A call, not inlined into its two callers: inlined, its body (four edges, two solid angles)
    was compiled twice, 7 s of the 50 s first compilation of the ``uvlm+body`` kernels; as a
    call the numbers are the same to the bit and a study residual as fast (measured)."""
    x0, y0, z0 = cor[0, 0] - p[0], cor[0, 1] - p[1], cor[0, 2] - p[2]
    x1, y1, z1 = cor[1, 0] - p[0], cor[1, 1] - p[1], cor[1, 2] - p[2]
    x2, y2, z2 = cor[2, 0] - p[0], cor[2, 1] - p[1], cor[2, 2] - p[2]
    x3, y3, z3 = cor[3, 0] - p[0], cor[3, 1] - p[1], cor[3, 2] - p[2]
    l0 = np.sqrt(x0 * x0 + y0 * y0 + z0 * z0)
    l1 = np.sqrt(x1 * x1 + y1 * y1 + z1 * z1)
    l2 = np.sqrt(x2 * x2 + y2 * y2 + z2 * z2)
    l3 = np.sqrt(x3 * x3 + y3 * y3 + z3 * z3)
    om = _tri_omega(x0, y0, z0, l0, x1, y1, z1, l1, x2, y2, z2, l2)
    e = _edge(x0, y0, z0, l0, x1, y1, z1, l1, n)
    s, sx, sy, sz, vx, vy, vz = e
    e = _edge(x1, y1, z1, l1, x2, y2, z2, l2, n)
    s, sx, sy, sz, vx, vy, vz = (s + e[0], sx + e[1], sy + e[2], sz + e[3], vx + e[4],
                                 vy + e[5], vz + e[6])
    if nc == 4:
        om += _tri_omega(x0, y0, z0, l0, x2, y2, z2, l2, x3, y3, z3, l3)
        e = _edge(x2, y2, z2, l2, x3, y3, z3, l3, n)
        s, sx, sy, sz, vx, vy, vz = (s + e[0], sx + e[1], sy + e[2], sz + e[3], vx + e[4],
                                     vy + e[5], vz + e[6])
        e = _edge(x3, y3, z3, l3, x0, y0, z0, l0, n)
    else:
        e = _edge(x2, y2, z2, l2, x0, y0, z0, l0, n)
    return (s + e[0], om, sx + e[1], sy + e[2], sz + e[3], vx + e[4], vy + e[5], vz + e[6])


@njit(cache=True)
def panel_potential(p, cor, nc, n, cen, area, diam):
    """(source, doublet) potential at point p of a unit-strength panel (module conventions)."""
    dx, dy, dz = p[0] - cen[0], p[1] - cen[1], p[2] - cen[2]
    d = np.sqrt(dx * dx + dy * dy + dz * dz)
    if d > FAR_FIELD * diam:
        return -area / (_FOUR_PI * d), -area * (n[0] * dx + n[1] * dy + n[2] * dz) / (
            _FOUR_PI * d * d * d)
    return panel_potential_exact(p, cor, nc, n, cen)


@njit(cache=True)
def panel_potential_exact(p, cor, nc, n, cen):
    """Exact (source, doublet) potentials of a unit flat panel, no far-field switch."""
    r = _exact(p, cor, nc, n)
    h = n[0] * (p[0] - cen[0]) + n[1] * (p[1] - cen[1]) + n[2] * (p[2] - cen[2])
    return -(r[0] - h * r[1]) / _FOUR_PI, -r[1] / _FOUR_PI


@njit(cache=True, inline="always")
def panel_velocity(p, cor, nc, n, cen, area, diam, mom, out_s, out_d):
    """Velocities at p of a unit source (into out_s) and unit doublet (into out_d) panel
    (``mom``: its :func:`second_moments` row). Inlined into its loops, where a call had built
    array views of the panel's corners and normal for every pair (the body-on-wing kernel
    1.6x faster, the same numbers); the exact panel stays a call (inlined too, it added
    ~15 s of compilation for few pairs)."""
    dx, dy, dz = p[0] - cen[0], p[1] - cen[1], p[2] - cen[2]
    d = np.sqrt(dx * dx + dy * dy + dz * dz)
    if d > FAR_FIELD * diam:
        d3 = d * d * d
        f = area / (_FOUR_PI * d3)
        out_s[0], out_s[1], out_s[2] = f * dx, f * dy, f * dz
        nd = 3.0 * (n[0] * dx + n[1] * dy + n[2] * dz) / (d * d)
        out_d[0] = -f * (n[0] - nd * dx)
        out_d[1] = -f * (n[1] - nd * dy)
        out_d[2] = -f * (n[2] - nd * dz)
        return
    if d > NEAR_FIELD * diam:
        (out_s[0], out_s[1], out_s[2], out_d[0], out_d[1],
         out_d[2]) = _second_order(dx, dy, dz, n[0], n[1], n[2], area, mom)
        return
    panel_velocity_exact(p, cor, nc, n, out_s, out_d)


def second_moments(cor: np.ndarray, nc: np.ndarray, cen: np.ndarray) -> np.ndarray:
    """Second area moments ``∫ s sᵀ dS`` of flat panels about their area centroids, ``(n, 6)``
    as (xx, yy, zz, xy, xz, yz): the sum over the triangles (0,1,2) and (0,2,3) of
    ``A/12 (Σ v_k v_kᵀ + (Σ v_k)(Σ v_k)ᵀ)`` (v_k a triangle's corners relative to the
    centroid; exact for a triangle)."""
    out = np.zeros((len(cor), 6))
    for a, b, c, use in ((0, 1, 2, 1.0), (0, 2, 3, nc == 4)):  # a quad's second triangle
        v = cor[:, [a, b, c]] - cen[:, None, :]  # (n, 3, 3): corners x coordinates
        area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        tot = v.sum(axis=1)
        M = (area * use)[:, None, None] / 12.0 * (np.einsum("nki,nkj->nij", v, v)
                                                  + np.einsum("ni,nj->nij", tot, tot))
        out += np.stack([M[:, 0, 0], M[:, 1, 1], M[:, 2, 2], M[:, 0, 1], M[:, 0, 2],
                         M[:, 1, 2]], axis=1)
    return out


@njit(cache=True, inline="always")
def _second_order(dx, dy, dz, nx, ny, nz, area, m):
    """Velocities of a unit source and a unit doublet panel at offset d = P - c from its area
    centroid to second order: with T = 1/|d| and M the second moment ``m`` (xx, yy, zz, xy,
    xz, yz), ∫ dS/|P - Q| = A T + ½ M_ij ∂_i∂_j T, so that the source velocity is
    -(1/4π) ∇(A T + ½ M:∇∇T) and the doublet's (1/4π) ∇ n·∇(A T + ½ M:∇∇T) (the
    module's conventions), the third and fourth derivatives of T written out::

        u_σ 4π = A d/r³ + 15/2 a d/r⁷ - 3/2 c d/r⁵ - 3 M d/r⁵
        u_μ 4π = (3A b/r⁵ + 105/2 a b/r⁹ - 15/2 (c b + 2 e)/r⁷) d
                 - (A/r³ + 15/2 a/r⁷ - 3/2 c/r⁵) n - 15 b/r⁷ M d + 3/r⁵ M n

    with a = dᵀM d, b = n·d, c = tr M, e = nᵀM d (M n = 0 for a flat panel; kept)."""
    r2 = dx * dx + dy * dy + dz * dz
    ir2 = 1.0 / r2
    ir3 = ir2 / np.sqrt(r2)
    ir5 = ir3 * ir2
    ir7 = ir5 * ir2
    ir9 = ir7 * ir2
    mxx, myy, mzz, mxy, mxz, myz = m[0], m[1], m[2], m[3], m[4], m[5]
    mdx = mxx * dx + mxy * dy + mxz * dz
    mdy = mxy * dx + myy * dy + myz * dz
    mdz = mxz * dx + myz * dy + mzz * dz
    mnx = mxx * nx + mxy * ny + mxz * nz
    mny = mxy * nx + myy * ny + myz * nz
    mnz = mxz * nx + myz * ny + mzz * nz
    a = dx * mdx + dy * mdy + dz * mdz
    b = nx * dx + ny * dy + nz * dz
    c = mxx + myy + mzz
    e = mnx * dx + mny * dy + mnz * dz
    ks = area * ir3 + 7.5 * a * ir7 - 1.5 * c * ir5
    kd = 3.0 * area * b * ir5 + 52.5 * a * b * ir9 - 7.5 * (c * b + 2.0 * e) * ir7
    km = -15.0 * b * ir7
    kn = 3.0 * ir5
    return ((ks * dx - 3.0 * mdx * ir5) / _FOUR_PI, (ks * dy - 3.0 * mdy * ir5) / _FOUR_PI,
            (ks * dz - 3.0 * mdz * ir5) / _FOUR_PI,
            (kd * dx - ks * nx + km * mdx + kn * mnx) / _FOUR_PI,
            (kd * dy - ks * ny + km * mdy + kn * mny) / _FOUR_PI,
            (kd * dz - ks * nz + km * mdz + kn * mnz) / _FOUR_PI)


@njit(cache=True)
def panel_velocity_exact(p, cor, nc, n, out_s, out_d):
    """Exact velocities of unit source and doublet flat panels, no far-field switch."""
    r = _exact(p, cor, nc, n)
    om = r[1]
    out_s[0] = (r[2] + om * n[0]) / _FOUR_PI
    out_s[1] = (r[3] + om * n[1]) / _FOUR_PI
    out_s[2] = (r[4] + om * n[2]) / _FOUR_PI
    out_d[0], out_d[1], out_d[2] = r[5] / _FOUR_PI, r[6] / _FOUR_PI, r[7] / _FOUR_PI


@njit(cache=True, parallel=True)
def potential_matrices(points, cor, nc, n, cen, area, diam, collocation):
    """Potential influence matrices (S, D) ``(m, n)`` of unit panels at ``points``.

    With ``collocation`` the points are the panels' own centroids approached from inside the
    body: the self term of the doublet is the inside limit ``-(-2π)/(4π) = +1/2``.
    """
    m = points.shape[0]
    npan = cor.shape[0]
    S = np.empty((m, npan))
    D = np.empty((m, npan))
    for i in prange(m):
        for j in range(npan):
            s, dd = panel_potential(points[i], cor[j], nc[j], n[j], cen[j], area[j], diam[j])
            S[i, j] = s
            D[i, j] = dd
        if collocation:
            D[i, i] = 0.5
    return S, D


@njit(cache=True, parallel=True)
def velocity_matrices(points, cor, nc, n, cen, area, diam, mom):
    """Velocity influence ``(m, n, 3)`` of unit source and unit doublet panels at ``points``
    (``mom``: the panels' :func:`second_moments`)."""
    m = points.shape[0]
    npan = cor.shape[0]
    VS = np.empty((m, npan, 3))
    VD = np.empty((m, npan, 3))
    for i in prange(m):
        for j in range(npan):
            panel_velocity(points[i], cor[j], nc[j], n[j], cen[j], area[j], diam[j], mom[j],
                           VS[i, j], VD[i, j])
    return VS, VD


@njit(cache=True, parallel=True)
def normal_velocity_coupling(points, normals, sigma, cor, nc, n, cen, area, diam, mom):
    """The body's panels at points with unit normals (a coupled model's wing collocation
    points): the normal velocity of unit doublets ``A (m, n)``, the velocity of the sources
    ``sigma`` ``(m, 3)`` and the unit doublets' velocity ``(m, 3, n)`` (row-major, so that
    its product with any μ is one matrix-vector product), in one pass (what
    :func:`velocity_matrices` and three contractions gave)."""
    m = points.shape[0]
    npan = cor.shape[0]
    A = np.empty((m, npan))
    US = np.zeros((m, 3))
    VD = np.empty((m, 3, npan))
    for i in prange(m):
        vs = np.empty(3)
        vd = np.empty(3)
        ux = uy = uz = 0.0
        for j in range(npan):
            panel_velocity(points[i], cor[j], nc[j], n[j], cen[j], area[j], diam[j], mom[j],
                           vs, vd)
            ux += sigma[j] * vs[0]
            uy += sigma[j] * vs[1]
            uz += sigma[j] * vs[2]
            VD[i, 0, j], VD[i, 1, j], VD[i, 2, j] = vd[0], vd[1], vd[2]
            A[i, j] = vd[0] * normals[i, 0] + vd[1] * normals[i, 1] + vd[2] * normals[i, 2]
        US[i, 0], US[i, 1], US[i, 2] = ux, uy, uz
    return A, US, VD


@njit(cache=True, inline="always")
def _panel_induced(p, j, sigma, mu, cor, nc, n, cen, area, mom, near2, far2, vs, vd):
    """Velocity at ``p`` of panel ``j`` with strengths ``sigma[j]``, ``mu[j]``: point source
    and doublet beyond ``sqrt(far2[j])``, the second-order expansion beyond
    ``sqrt(near2[j])`` (:func:`_second_order`), the exact panel nearer (``vs``, ``vd``
    scratch)."""
    dx, dy, dz = p[0] - cen[j, 0], p[1] - cen[j, 1], p[2] - cen[j, 2]
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > far2[j]:
        inv = 1.0 / np.sqrt(d2)
        f = area[j] * inv * inv * inv / _FOUR_PI
        nd = 3.0 * (n[j, 0] * dx + n[j, 1] * dy + n[j, 2] * dz) * inv * inv
        fs, fm = sigma[j] * f, -mu[j] * f
        return (fs * dx + fm * (n[j, 0] - nd * dx), fs * dy + fm * (n[j, 1] - nd * dy),
                fs * dz + fm * (n[j, 2] - nd * dz))
    if d2 > near2[j]:
        sx, sy, sz, qx, qy, qz = _second_order(dx, dy, dz, n[j, 0], n[j, 1], n[j, 2],
                                               area[j], mom[j])
        return (sigma[j] * sx + mu[j] * qx, sigma[j] * sy + mu[j] * qy,
                sigma[j] * sz + mu[j] * qz)
    panel_velocity_exact(p, cor[j], nc[j], n[j], vs, vd)
    return (sigma[j] * vs[0] + mu[j] * vd[0], sigma[j] * vs[1] + mu[j] * vd[1],
            sigma[j] * vs[2] + mu[j] * vd[2])


@njit(cache=True, parallel=True)
def induced_velocity(points, sigma, mu, cor, nc, n, cen, area, diam, mom):
    """Velocity ``(m, 3)`` induced at ``points`` by panels of strengths ``sigma``, ``mu``
    (``mom``: their :func:`second_moments`).

    The far-field terms are summed inline (scalar accumulators): this is the per-step path of
    a coupled model."""
    m = points.shape[0]
    npan = cor.shape[0]
    out = np.zeros((m, 3))
    far2 = (FAR_FIELD * diam) ** 2
    near2 = (NEAR_FIELD * diam) ** 2
    for i in prange(m):
        p = points[i]
        vs = np.empty(3)
        vd = np.empty(3)
        ux = uy = uz = 0.0
        for j in range(npan):
            wx, wy, wz = _panel_induced(p, j, sigma, mu, cor, nc, n, cen, area, mom, near2,
                                        far2, vs, vd)
            ux += wx
            uy += wy
            uz += wz
        out[i, 0], out[i, 1], out[i, 2] = ux, uy, uz
    return out


@njit(cache=True, parallel=True)
def induced_potential(points, sigma, mu, cor, nc, n, cen, area, diam):
    """Potential ``(m,)`` induced at ``points`` by panels of strengths ``sigma``, ``mu``."""
    m = points.shape[0]
    npan = cor.shape[0]
    out = np.zeros(m)
    far2 = (FAR_FIELD * diam) ** 2
    for i in prange(m):
        p = points[i]
        acc = 0.0
        for j in range(npan):
            dx, dy, dz = p[0] - cen[j, 0], p[1] - cen[j, 1], p[2] - cen[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 > far2[j]:
                inv = 1.0 / np.sqrt(d2)
                acc -= area[j] * inv * (sigma[j] + mu[j] * (
                    n[j, 0] * dx + n[j, 1] * dy + n[j, 2] * dz) * inv * inv) / _FOUR_PI
            else:
                s, d = panel_potential_exact(p, cor[j], nc[j], n[j], cen[j])
                acc += sigma[j] * s + mu[j] * d
        out[i] = acc
    return out


@njit(cache=True)
def cluster_moments(sigma, mu, order, starts, n, cen, area, C):
    """Per cluster k (panels ``order[starts[k]:starts[k+1]]``, centre ``C[k]``): source
    monopole q = Σ σA, source dipole p = Σ σA δ, doublet dipole m = Σ μA n and its first
    moment Q_ij = Σ μA n_i δ_j (δ = c - C, c the panel centroid)."""
    nk = len(starts) - 1
    q = np.zeros(nk)
    p = np.zeros((nk, 3))
    m = np.zeros((nk, 3))
    Q = np.zeros((nk, 3, 3))
    for k in range(nk):
        for t in range(starts[k], starts[k + 1]):
            j = order[t]
            sa, ma = sigma[j] * area[j], mu[j] * area[j]
            q[k] += sa
            for i in range(3):
                d = cen[j, i] - C[k, i]
                p[k, i] += sa * d
                m[k, i] += ma * n[j, i]
                for l in range(3):
                    Q[k, i, l] += ma * n[j, i] * (cen[j, l] - C[k, l])
    return q, p, m, Q


@njit(cache=True, inline="always")
def _multipole_velocity(dx, dy, dz, q, pm, mm, Q):
    """Velocity at offset d from a cluster centre of the cluster's multipole
    (:func:`cluster_moments`: q, p, m, Q of one cluster)."""
    d2 = dx * dx + dy * dy + dz * dz
    inv2 = 1.0 / d2
    inv3 = inv2 / (np.sqrt(d2) * _FOUR_PI)
    # sources: (q d/r³ - (p/r³ - 3 (p·d) d/r⁵)) / 4π
    pd = pm[0] * dx + pm[1] * dy + pm[2] * dz
    a = (q + 3.0 * pd * inv2) * inv3
    ux = a * dx - pm[0] * inv3
    uy = a * dy - pm[1] * inv3
    uz = a * dz - pm[2] * inv3
    # doublets: -(M/r³ - 3 (M·d) d/r⁵ + 3 tr Q d/r⁵ + 3 (Q+Qᵀ) d/r⁵ - 15 (dᵀQd) d/r⁷) / 4π,
    # the gradient of the potential -(M·d/r³ - tr Q/r³ + 3 dᵀQd/r⁵) / 4π
    s0 = (Q[0, 0] + Q[0, 0]) * dx + (Q[0, 1] + Q[1, 0]) * dy + (Q[0, 2] + Q[2, 0]) * dz
    s1 = (Q[1, 0] + Q[0, 1]) * dx + (Q[1, 1] + Q[1, 1]) * dy + (Q[1, 2] + Q[2, 1]) * dz
    s2 = (Q[2, 0] + Q[0, 2]) * dx + (Q[2, 1] + Q[1, 2]) * dy + (Q[2, 2] + Q[2, 2]) * dz
    dqd = 0.5 * (dx * s0 + dy * s1 + dz * s2)
    md = mm[0] * dx + mm[1] * dy + mm[2] * dz
    tr = Q[0, 0] + Q[1, 1] + Q[2, 2]
    b = (-3.0 * md + 3.0 * tr - 15.0 * dqd * inv2) * inv2
    return (ux - (mm[0] + b * dx + 3.0 * s0 * inv2) * inv3,
            uy - (mm[1] + b * dy + 3.0 * s1 * inv2) * inv3,
            uz - (mm[2] + b * dz + 3.0 * s2 * inv2) * inv3)


@njit(cache=True, parallel=True)
def induced_velocity_clustered(points, sigma, mu, cor, nc, n, cen, area, diam, mom, order,
                               starts, C, open2, p_starts, p_C, p_open2):
    """:func:`induced_velocity` with the panels in a two-level cluster tree: a parent (the
    clusters ``p_starts[K]:p_starts[K+1]``, centre ``p_C[K]``) whose centre is farther than
    ``sqrt(p_open2[K])`` from the point acts through its multipole, else each of its
    clusters farther than ``sqrt(open2[k])`` through its own (monopole and dipole of the
    sources, dipole and first moment of the doublets; error of order θ² of the cluster's
    velocity, θ = radius / distance), the panels of the nearer ones one by one."""
    q, pm, mm, Q = cluster_moments(sigma, mu, order, starts, n, cen, area, C)
    pq, ppm, pmm, pQ = cluster_moments(sigma, mu, order, starts[p_starts], n, cen, area, p_C)
    m = points.shape[0]
    out = np.zeros((m, 3))
    far2 = (FAR_FIELD * diam) ** 2
    near2 = (NEAR_FIELD * diam) ** 2
    for i in prange(m):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        vs = np.empty(3)
        vd = np.empty(3)
        ux = uy = uz = 0.0
        for kp in range(len(p_starts) - 1):
            dx, dy, dz = px - p_C[kp, 0], py - p_C[kp, 1], pz - p_C[kp, 2]
            if dx * dx + dy * dy + dz * dz > p_open2[kp]:
                wx, wy, wz = _multipole_velocity(dx, dy, dz, pq[kp], ppm[kp], pmm[kp], pQ[kp])
                ux += wx
                uy += wy
                uz += wz
                continue
            for k in range(p_starts[kp], p_starts[kp + 1]):
                dx, dy, dz = px - C[k, 0], py - C[k, 1], pz - C[k, 2]
                if dx * dx + dy * dy + dz * dz > open2[k]:
                    wx, wy, wz = _multipole_velocity(dx, dy, dz, q[k], pm[k], mm[k], Q[k])
                    ux += wx
                    uy += wy
                    uz += wz
                    continue
                for t in range(starts[k], starts[k + 1]):
                    wx, wy, wz = _panel_induced(points[i], order[t], sigma, mu, cor, nc, n,
                                                cen, area, mom, near2, far2, vs, vd)
                    ux += wx
                    uy += wy
                    uz += wz
        out[i, 0], out[i, 1], out[i, 2] = ux, uy, uz
    return out
