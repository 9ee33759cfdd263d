"""Loads of the UVLM: unsteady Bernoulli pressure jump plus leading-edge suction
(:func:`_panel_loads`, K&P eq. 13.37) or Kutta--Joukowski force per bound leg
(:func:`_leg_loads`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from insectdyn.aero.uvlm.options import UVLMOptions
from insectdyn.aero.uvlm.results import UVLMLoads
from insectdyn.aero.uvlm.surfaces import _Surface
from insectdyn.aero.uvlm.wake import Sheets, _induced
from insectdyn.vector import cross3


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
    moment = cross3(s.bound_mid - s.p, f_chord).sum(axis=0)
    moment += cross3(s.colloc - s.p, f_rest).sum(axis=0)
    moment += cross3(s.le_mid - s.p, f_le).sum(axis=0)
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
    rel = vinf + u_legs - (s.v + cross3(s.omega, mids - s.p))
    f_legs = rho * strength[:, None] * cross3(rel, vecs)
    f_t = (rho * dgamma_dt.ravel() * s.area)[:, None] * s.normals
    force = f_legs.sum(axis=0) + f_t.sum(axis=0)
    moment = cross3(mids - s.p, f_legs).sum(axis=0) + cross3(s.colloc - s.p, f_t).sum(axis=0)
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


def _make_loads(t, surfaces, forces, moments, pj) -> UVLMLoads:
    force = np.array(forces)
    moment = np.array(moments)
    m_tot = moment.sum(axis=0)
    for s, f in zip(surfaces, forces, strict=True):
        m_tot = m_tot + cross3(s.p, f)
    return UVLMLoads(
        t=t, force=force, moment=moment, force_total=force.sum(axis=0), moment_total=m_tot,
        pressure_jump=pj, circulation=[s.gamma.copy() for s in surfaces],
    )
