"""Plain-numpy reference implementations, used only by the tests.

Written independently of :mod:`insectdyn.aero.kernels` (textbook form of each formula, ring by
ring rather than merged legs, Python loops where that is clearer) so that agreement to
round-off is a real check of the compiled kernels.
"""

from __future__ import annotations

import numpy as np


def segment_velocity(points, start, end, gamma, core_radius_sq, scully=False):
    """Velocity (P,3) of straight segments at points, Katz & Plotkin eq. 10.115 times the
    Vatistas n = 2 core factor ``h^2 / sqrt(rc^4 + h^4)`` (``h`` the distance from the line),
    or with ``scully`` the Scully (n = 1) factor ``h^2 / (h^2 + rc^2)``.

    Undefined (division by zero) for points on a segment's line; the tests avoid those.
    """
    p = np.asarray(points, dtype=float)[:, None, :]
    a = np.asarray(start, dtype=float)[None]
    b = np.asarray(end, dtype=float)[None]
    r0 = b - a
    r1 = p - a
    r2 = p - b
    cross = np.cross(r1, r2)
    cross2 = np.sum(cross**2, axis=-1)
    n1 = np.linalg.norm(r1, axis=-1)
    n2 = np.linalg.norm(r2, axis=-1)
    k = np.sum(r0 * (r1 / n1[..., None] - r2 / n2[..., None]), axis=-1)
    h2 = cross2 / np.sum(r0**2, axis=-1)
    rc2 = np.asarray(core_radius_sq)[None]
    core = h2 / (h2 + rc2) if scully else h2 / np.sqrt(rc2**2 + h2**2)
    coef = np.asarray(gamma)[None] / (4.0 * np.pi) * k / cross2 * core
    return np.sum(coef[..., None] * cross, axis=1)


def ring_legs(ring_grid, gamma, sign):
    """All four legs of every ring of a grid, ring by ring: (start, end, circulation)."""
    g = np.asarray(ring_grid, dtype=float)
    gam = np.asarray(gamma, dtype=float)
    starts, ends, strengths = [], [], []
    for i in range(g.shape[0] - 1):
        for j in range(g.shape[1] - 1):
            loop = [g[i, j + 1], g[i, j], g[i + 1, j], g[i + 1, j + 1]]
            for k in range(4):
                starts.append(loop[k])
                ends.append(loop[(k + 1) % 4])
                strengths.append(sign * gam[i, j])
    return np.array(starts), np.array(ends), np.array(strengths)


def ring_influence_matrix(points, normals, ring_grid, sign, core_radius_sq, mirror_y=False,
                          scully=False):
    """Normal-wash of each unit ring at each point, one ring at a time."""
    grid = np.array(ring_grid, dtype=float)
    s = float(sign)
    if mirror_y:
        grid[..., 1] *= -1.0
        s = -s
    nc, ns = grid.shape[0] - 1, grid.shape[1] - 1
    out = np.empty((len(points), nc * ns))
    for i in range(nc):
        for j in range(ns):
            unit = np.zeros((nc, ns))
            unit[i, j] = 1.0
            a, b, g = ring_legs(grid[i : i + 2, j : j + 2], unit[i : i + 1, j : j + 1], s)
            u = segment_velocity(points, a, b, g, np.full(len(g), core_radius_sq), scully)
            out[:, i * ns + j] = np.sum(u * normals, axis=1)
    return out


def lumped_vortex_wagner_2d(n_panels: int, dt_c: float, s_max: float,
                            shed_offset_fraction: float = 0.25,
                            alpha: float = np.radians(5.0)) -> tuple[np.ndarray, np.ndarray]:
    """Independent 2-D discrete-vortex model of the sudden start (Katz & Plotkin sec. 13.8).

    Flat plate of unit chord in a unit stream, ``n_panels`` lumped vortices at the panel
    quarter points, collocation at three quarters, the latest wake vortex
    ``shed_offset_fraction * U dt`` behind the trailing edge, Kelvin's theorem closing the
    system, a flat wake convected with the stream, loads from the unsteady Bernoulli equation.
    Returns ``(s, L / L_steady)`` with ``s = 2 U t / c`` -- the same discretisation as the 3-D
    lattice in the limit of infinite span, written from scratch for comparison.
    """
    h = 1.0 / n_panels
    xv = (np.arange(n_panels) + 0.25) * h
    xc = (np.arange(n_panels) + 0.75) * h

    def downwash(xp, xs, gs):
        return np.sum(-gs[None, :] / (2 * np.pi) / (xp[:, None] - xs[None, :]), axis=1)

    a = np.zeros((n_panels + 1, n_panels + 1))
    a[:n_panels, :n_panels] = -1.0 / (2 * np.pi) / (xc[:, None] - xv[None, :])
    a[n_panels, :] = 1.0
    xn = 1.0 + shed_offset_fraction * dt_c
    a[:n_panels, n_panels] = -1.0 / (2 * np.pi) / (xc - xn)
    wx = np.zeros(0)
    wg = np.zeros(0)
    g_prev = np.zeros(n_panels)
    n_steps = int(round(0.5 * s_max / dt_c)) + 1
    lift = np.empty(n_steps)
    for k in range(n_steps):
        b = np.zeros(n_panels + 1)
        b[:n_panels] = -(np.sin(alpha) + (downwash(xc, wx, wg) if wg.size else 0.0))
        b[n_panels] = -wg.sum()
        sol = np.linalg.solve(a, b)
        g = sol[:n_panels]
        dphi_dt = (np.cumsum(g) - np.cumsum(g_prev)) / dt_c
        lift[k] = np.sum((np.cos(alpha) * g / h + dphi_dt) * h)
        wx = np.append(wx, xn) + dt_c
        wg = np.append(wg, sol[n_panels])
        g_prev = g
    s = 2.0 * np.arange(n_steps) * dt_c
    # Steady limit of the same model: Gamma = pi sin(alpha) exactly (the 1/4-3/4 rule), the
    # tangential stream cos(alpha).
    return s, lift / (np.pi * np.sin(alpha) * np.cos(alpha))


def trefftz_induced_drag_symmetric(te_circulation, y_edges, rho):
    """Induced drag (N) of a half wing and its mirror image from the Trefftz plane.

    ``te_circulation`` (ns,) trailing-edge ring circulations, ``y_edges`` (ns+1,) strip edges of
    the half wing from the symmetry plane (y >= 0).  The trailing vortices at the strip edges
    of the full span induce ``w(y) = sum_k g_k / (2 pi (y - y_k))`` at the strip centres and
    ``D_i = rho/2 sum Gamma w dy`` (Katz & Plotkin sec. 8.2; far-wake energy, independent of
    the near-field pressure and suction).
    """
    g = np.asarray(te_circulation, dtype=float)
    y = np.asarray(y_edges, dtype=float)
    ye = np.concatenate([-y[::-1], y[1:]])
    ge = np.concatenate([g[::-1], g])
    trailing = np.diff(np.concatenate([[0.0], ge, [0.0]]))
    yc = 0.5 * (ye[1:] + ye[:-1])
    w = np.array([np.sum(trailing / (2 * np.pi * (yy - ye))) for yy in yc])
    return abs(0.5 * rho * np.sum(ge * w * np.diff(ye)))
