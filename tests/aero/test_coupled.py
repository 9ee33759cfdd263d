"""aero="uvlm+body": wings, body and wakes as one system (insectdyn.aero.coupled).

Coarse lattices (4 x 4 a wing) and body meshes (12 x 8) keep the default suite short; the
physics checked does not depend on the resolution (exact identities of the discrete system).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from insectdyn.aero import kernels
from insectdyn.aero import panel_kernels as pk
from insectdyn.aero.base import available_models, resolve_aero
from insectdyn.aero.coupled import (
    CoupledUVLMBody,
    ring_potential_matrix,
    sheet_potential,
    wake_potential_line,
)
from insectdyn.aero.uvlm import UVLMOptions
from insectdyn.aero.uvlm_model import UVLMAero
from insectdyn.dynamics.multibody import full_state
from insectdyn.flight.trim import trim

pytestmark = pytest.mark.validation

SPEED = 2.0
N_PER = 20  # steps per wingbeat (coarse)


@pytest.fixture(scope="module")
def kin(hawkmoth):
    return trim(hawkmoth, SPEED, aero="qs").kinematics


def march(model, kin, aero, n_steps, n_per=N_PER, speed=SPEED):
    """Tethered flight at ``speed`` (attitude of the trim): the wrenches after each commit."""
    psi = -kin.body_angle
    R = pin.utils.rpyToMatrix(0.0, psi, 0.0)
    quat = pin.Quaternion(R).coeffs()
    vel = np.array([speed, 0.0, 0.0])
    v_b = np.r_[R.T @ vel, 0.0, 0.0, 0.0]
    dt = kin.period / n_per
    aero.reset(dt)
    d = model.pin_model.createData()
    out = []
    for k in range(n_steps):
        t = k * dt
        q, v, qdd = full_state(model, np.r_[vel * t, quat], v_b, kin.evaluate(t))
        aero.commit(t, q, v)
        out.append(aero.wrenches(t, q, v, np.r_[np.zeros(6), qdd], d).copy())
    return np.array(out)


def coarse(**kw) -> CoupledUVLMBody:
    return CoupledUVLMBody(nc=4, ns=4, n_axial=12, n_circ=8, **kw)


@pytest.fixture(scope="module")
def marched(hawkmoth, kin):
    """A coupled half model after 14 steps (wake shed, dorsal reversal passed); without the
    ring fade, so that the identities below hold with every ring at full strength (the faded
    model's: test_no_penetration_with_the_faded_wake)."""
    aero = coarse(wake_fade=None).bind(hawkmoth)
    w = march(hawkmoth, kin, aero, 14)
    return aero, w


def test_registered(hawkmoth):
    assert "uvlm+body" in available_models()
    assert isinstance(resolve_aero("uvlm+body", hawkmoth), CoupledUVLMBody)


def test_ring_potential_gradient_is_the_ring_velocity():
    """The exact ring potential -Γ Ω/4π has the Biot-Savart ring velocity as its gradient
    (central differences, h = 1e-6 of the ring size), for both ring signs and the image."""
    rng = np.random.default_rng(3)
    grid = np.zeros((3, 4, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid(np.arange(3.0), np.arange(4.0), indexing="ij")
    grid += 0.2 * rng.standard_normal(grid.shape)  # warped rings
    pts = rng.uniform(-2, 4, (20, 3)) + np.array([0.0, 0.0, 0.5])
    h = 1e-6
    for sign in (1.0, -1.0):
        for mirror in (False, True):
            vel = np.stack([kernels.ring_influence_matrix(
                pts, np.tile(e, (len(pts), 1)), grid, sign, 0.0, mirror, False)
                for e in np.eye(3)], axis=-1)
            fd = np.stack([(ring_potential_matrix(pts + h * e, grid, sign, mirror)
                            - ring_potential_matrix(pts - h * e, grid, sign, mirror)) / (2 * h)
                           for e in np.eye(3)], axis=-1)
            assert np.abs(fd - vel).max() < 1e-6 * np.abs(vel).max()


def _sharp_core_model(hawkmoth, kin, **kw):
    """Thin cores (r0 = 1e-3 panel chords, no core growth): the cored velocity equals the
    singular one to < 1e-12 a few tenths of a millimetre from every filament."""
    opts = UVLMOptions(rho=hawkmoth.params.air_density, lev_suction=True,
                       cross_core_fraction=1.0, wake_core_fraction=1e-3,
                       bound_core_fraction=1e-6, squire_a1=0.0, nu=1e-12)
    aero = coarse(options=opts, **kw).bind(hawkmoth)
    march(hawkmoth, kin, aero, 12)
    return aero


def test_line_integral_wake_potential_equals_doublet_potential(hawkmoth, kin):
    """Eq. 10 (line integral of the wake velocity, with the jump of the crossed rings) against
    the direct solid-angle potential of the same wake doublet sheet (and its image), 1e-8
    relative, at points whose vertical rays keep 3 mm from every wake filament (away from
    the cores); some of the rays cross the wake, so the jump correction is exercised."""
    aero = _sharp_core_model(hawkmoth, kin)
    sol = aero.solver
    surf, t = sol._surf, sol.time
    # wake filaments sampled along their legs (spanwise and chordwise), with the images
    grids = [s.wake_verts[: s.n_rows + 1] for s in surf]
    f = np.linspace(0.0, 1.0, 21)[:, None, None, None]
    wv = np.concatenate(
        [(g[:, :-1] + f * (g[:, 1:] - g[:, :-1])).reshape(-1, 3) for g in grids]
        + [(g[:-1] + f * (g[1:] - g[:-1])).reshape(-1, 3) for g in grids])
    wv = np.concatenate([wv, wv * np.array([1.0, -1.0, 1.0])])
    lo, hi = wv.min(axis=0), wv.max(axis=0)
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo - 0.01, hi + 0.01, (300, 3))
    # distance of each vertical ray (z >= P_z) to the wake filaments
    dxy = np.hypot(pts[:, None, 0] - wv[None, :, 0], pts[:, None, 1] - wv[None, :, 1])
    dz = np.maximum(pts[:, None, 2] - wv[None, :, 2], 0.0)
    keep = np.hypot(dxy, dz).min(axis=1) > 3e-3
    pts = pts[keep]
    direct = sum(sheet_potential(pts, s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows],
                                 s.sign, m) for s in surf for m in (False, True))
    crossed = np.abs(direct) > 0
    line = wake_potential_line(pts, surf, t, sol.options, True, 800, aero.coupling.length)
    scale = np.abs(direct).max()
    assert len(pts) > 50
    assert np.abs(line - direct).max() < 1e-8 * scale
    # the correction matters: without the jumps of the crossed rings the two would differ
    from insectdyn.aero.coupled import _ray_jumps  # noqa: PLC0415

    jumps = sum(s.sign * _ray_jumps(pts, np.ascontiguousarray(s.wake_verts[: s.n_rows + 1]),
                                    np.ascontiguousarray(s.wake_gamma[: s.n_rows]), m,
                                    np.array([[-1e9, 1e9, -1e9, 1e9]] * s.n_rows))
                for s in surf for m in (False, True))
    assert crossed.any() and np.abs(jumps).max() > 0.1 * scale


def _body_rows_without_wakes(aero):
    """The body's Dirichlet rows recomputed from their parts, less the wakes: Sσ + Dμ + the
    bound rings' (and images') exact solid-angle potential; (S, collocation points, rows)."""
    c, sol = aero.coupling, aero.solver
    S, D = aero.panel_body.influence_matrices
    R, p = c.pose[:2]
    xc = aero.panel_body.mesh.centroids @ R.T + p
    phi = S @ c.sigma + D @ c.mu
    for s in sol._surf:
        for m in (False, True):
            phi += sheet_potential(xc, s.rings, s.gamma, s.sign, m)
    return S, xc, phi


def test_no_penetration_joint_solve(hawkmoth, marched):
    """The Dirichlet residual at every body collocation point with wings and wakes present,
    recomputed from its parts: Sσ + Dμ (body) + Σ Γ φ_ring (bound rings and images, exact
    solid angle) + Φ_wake (the wake doublet sheets' solid angle, the default) = 0 to 1e-10
    relative to |Sσ|; and the residual of both block rows of the joint system (checked in the
    model each step) likewise."""
    aero, _ = marched
    c, sol = aero.coupling, aero.solver
    S, xc, phi = _body_rows_without_wakes(aero)
    for s in sol._surf:
        for m in (False, True):
            phi += sheet_potential(xc, s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows],
                                   s.sign, m)
    assert np.abs(phi).max() < 1e-10 * np.abs(S @ c.sigma).max()
    assert c.residual < 1e-10


@pytest.mark.parametrize("fade", [1.0, None])
def test_half_model_equals_explicit_pair(hawkmoth, kin, fade):
    """Half model (left wing + mirror image, whole body) against the explicit pair: all joint
    wrenches and the body pressure over 14 steps, to 1e-8 relative; with the ring fade (the
    default) and without."""
    half = coarse(wake_fade=fade).bind(hawkmoth)
    pair = coarse(half_model=False, wake_fade=fade).bind(hawkmoth)
    wh = march(hawkmoth, kin, half, 14)
    wp = march(hawkmoth, kin, pair, 14)
    fs, ms = np.abs(wp[:, :, :3]).max(), np.abs(wp[:, :, 3:]).max()
    assert np.abs(wh[:, :, :3] - wp[:, :, :3]).max() < 1e-8 * fs
    assert np.abs(wh[:, :, 3:] - wp[:, :, 3:]).max() < 1e-8 * ms
    ph, pp = half.coupling.result.pressure, pair.coupling.result.pressure
    assert np.abs(ph - pp).max() < 1e-8 * np.abs(pp).max()


def test_line_integral_model_solves_its_joint_system(hawkmoth, kin):
    """With wake_potential="line" (eq. 10) the joint system is solved as exactly: the body
    rows recomputed with the line integral vanish to 1e-10 relative."""
    aero = coarse(wake_potential="line", wake_fade=None).bind(hawkmoth)
    march(hawkmoth, kin, aero, 14)
    c, sol = aero.coupling, aero.solver
    S, xc, phi = _body_rows_without_wakes(aero)
    phi += wake_potential_line(xc, sol._surf, sol.time, sol.options, True, c.n_gauss, c.length)
    assert np.abs(phi).max() < 1e-10 * np.abs(S @ c.sigma).max()


def test_frames_carry_the_body_layer(hawkmoth, kin):
    aero = coarse().bind(hawkmoth)
    march(hawkmoth, kin, aero, 3)
    f = aero.frame()
    n = aero.panel_body.mesh.n_panels
    assert f.body_panels[0].shape == (n, 4, 3) and f.body_pressure[0].shape == (n,)
    assert np.isfinite(f.body_pressure[0]).all() and len(f.wing_panels) == 2


def _mean_wing_force(model, kin, aero, n_cycles):
    w = march(model, kin, aero, n_cycles * N_PER)[-N_PER:]
    jl = model.wing_joint_id[("left", "rotation")]
    d = model.pin_model.createData()
    # the wing wrenches are in their joint frames: compare in the body frame (wing kinematics
    # are the same in both runs)
    tot = np.zeros(3)
    dt = kin.period / N_PER
    for k, wk in enumerate(w):
        t = (n_cycles * N_PER - N_PER + k) * dt
        q, _, _ = full_state(model, np.r_[np.zeros(3), 0, 0, 0, 1], np.zeros(6), kin.evaluate(t))
        pin.forwardKinematics(model.pin_model, d, q)
        tot += d.oMi[jl].rotation @ wk[jl, :3]
    return tot / N_PER


def test_body_raises_the_wings_mean_force(hawkmoth, kin):
    """Image-flow argument (Katz & Plotkin sec. 13.13, wing-fuselage interference; the
    reflection-plane wing of a wind tunnel).  The hinges sit at the side of the thorax, so
    without the body the two wing roots are 2 y_hinge apart and the flow leaks round each root
    from the lower to the upper surface: each wing sheds a root trailing vortex that the other
    wing's does not cancel.  A body between the roots is a wall pierced by the root's bound
    vortex; its image system continues the bound vortex into the body and cancels the root
    trailing vortex, so the root sections keep more circulation: the wings' mean force grows
    (less induced downwash at the root).

    To see this effect alone the body is a slender one (the hawkmoth profile with 0.3 of its
    radius) that the lattice never enters (no panel is clipped, asserted), so the wing area is
    the same with and without it.  One wingbeat, mean force of a wing in body axes: magnitude
    and vertical component grow with the body, by 0.4 % here (0.5 % at 4 x 8 panels and 40
    steps; with 0.45 of the radius 0.7-2.5 %, docs/validation/panel.md sec. 5)."""
    from insectdyn.aero.mesh import body_of_revolution  # noqa: PLC0415

    geo = hawkmoth.geometry
    mesh = body_of_revolution(geo.x_com_from_nose - geo.body_shape.x, 0.3 * geo.body_shape.r,
                              12, 8)
    f_off = _mean_wing_force(hawkmoth, kin, UVLMAero(nc=4, ns=4).bind(hawkmoth), 1)
    # no ring fade: it would take root rings near the body out, and the wing area must be
    # the same with and without the body for this argument
    on = CoupledUVLMBody(nc=4, ns=4, mesh=mesh, wake_fade=None).bind(hawkmoth)
    f_on = _mean_wing_force(hawkmoth, kin, on, 1)
    assert on.coupling.n_clipped == 0
    assert np.linalg.norm(f_on) > 1.002 * np.linalg.norm(f_off)
    assert f_on[2] > f_off[2] > 0


def test_body_alone_is_kirchhoff(hawkmoth):
    """The body alone (wings=False) through the coupled model's frames and time march, against
    Kirchhoff's equations with the added-mass matrix M of PanelBody.added_mass (an independent
    route: the air's kinetic energy, not the pressure integral).

    Accelerating at 20 degrees incidence, the unsteady part of the wrench on the free-flyer
    joint (minus the steady solution at the same velocity) is F = -M_tt v', Mo = -M_rt v'
    within 2 %; at constant velocity the wrench equals PanelBody.steady to 1e-10 and its
    moment is the Munk moment -v x (M_tt v) within 1 %."""
    aero = CoupledUVLMBody(n_axial=24, n_circ=16, wings=False).bind(hawkmoth)
    body, rho = aero.panel_body, aero.options.rho
    M = body.added_mass(rho)
    aoa = np.radians(20.0)
    e = np.array([np.cos(aoa), 0.0, -np.sin(aoa)])  # body-frame direction of flight
    nq, nv = hawkmoth.pin_model.nq, hawkmoth.pin_model.nv
    q0 = np.r_[np.zeros(3), 0, 0, 0, 1, np.zeros(nq - 7)]
    dt, a, u0 = 1e-4, 20.0, 1.0  # s, m/s^2, m/s
    aero.reset(dt)
    for k in range(40):
        t = k * dt
        aero.commit(t, q0, np.r_[(u0 + a * t) * e, np.zeros(nv - 3)])
    w = aero.wrenches(t, q0, None, None, None)[1]
    st = body.steady(-(u0 + a * t) * e, rho=rho)
    vdot = a * e
    f_ref, m_ref = -M[:3, :3] @ vdot, -M[3:, :3] @ vdot
    assert np.abs(w[:3] - st.force_b - f_ref).max() < 0.02 * np.abs(f_ref).max()
    assert np.abs(w[3:] - st.moment_b - m_ref).max() < 0.02 * np.abs(m_ref).max()
    # constant velocity: the steady panel solution and the Munk moment
    aero.reset(dt)
    for k in range(4):
        aero.commit(k * dt, q0, np.r_[u0 * e, np.zeros(nv - 3)])
    st = body.steady(-u0 * e, rho=rho)
    w = aero.wrenches(3 * dt, q0, None, None, None)[1]
    f_scale = np.linalg.norm(w[3:]) / body.mesh.diameters.max()  # the steady force is ~0
    assert np.abs(w[:3] - st.force_b).max() < 1e-10 * f_scale
    assert np.abs(w[3:] - st.moment_b).max() < 1e-10 * np.abs(st.moment_b).max()
    munk = -np.cross(u0 * e, M[:3, :3] @ (u0 * e))
    assert w[4] == pytest.approx(munk[1], rel=0.01)


def test_wake_stays_outside_the_body(marched):
    """Every wake vertex after the march is outside the body (the push-outs are counted)."""
    aero, _ = marched
    c = aero.coupling
    pts = np.concatenate([s.wake_verts[1: s.n_rows + 1].reshape(-1, 3) for s in aero.solver._surf])
    assert not c.inside(c.to_body(pts)).any()
    assert c.n_pushed >= 0
    n = aero.panel_body.mesh.n_panels
    phi = pk.induced_potential(np.ascontiguousarray(c.to_body(pts)), np.zeros(n), np.ones(n),
                               *aero.panel_body._geo)
    assert np.all(phi < 0.5)


def test_push_out_is_continuous_and_leaves_the_far_wake():
    """The push-out along lines through the surface of an ellipsoid (a = 20, b = c = 4 mm,
    offset δ = the median panel diameter), at the nose, the side and near the tail: every point
    ends outside (exact solid-angle test); the pushed position is continuous along the line
    (no step larger than 3 times the points' spacing, where the old push jumped by δ at the
    surface); points beyond δ stay where they are; points up to δ/2 inside end 0.2-0.55 δ
    outside (soft distance: δ/2 on the flat side, 0.2-0.4 δ where the surface curves, at the
    nose and the tail)."""
    from insectdyn.aero.coupled import BodyCoupling, _soft_surface  # noqa: PLC0415
    from insectdyn.aero.mesh import ellipsoid  # noqa: PLC0415
    from insectdyn.aero.panel import PanelBody  # noqa: PLC0415

    mesh = ellipsoid(0.02, 0.004, 0.004, 24, 16)
    delta = float(np.median(mesh.diameters))
    c = BodyCoupling(PanelBody(mesh), 1.2, 8, 0.05, delta)
    c.pose = (np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    s = np.linspace(-1.5 * delta, 2.5 * delta, 801)
    for k in (3, mesh.n_panels // 2 + 5, mesh.n_panels - 40):
        x = mesh.centroids[k] + s[:, None] * mesh.normals[k]
        y = c.push_out(x.copy())
        assert not c.inside(y).any()
        steps = np.linalg.norm(np.diff(y, axis=0), axis=1)
        assert steps.max() < 3 * (s[1] - s[0])
        d = _soft_surface(x, mesh.centroids, mesh.normals, delta * delta)[0]
        far = d > delta
        assert far.any() and np.abs(y[far] - x[far]).max() < 1e-15
        inner = c.inside(x) & (s > -0.5 * delta)
        d_new = _soft_surface(y[inner], mesh.centroids, mesh.normals, delta * delta)[0]
        assert np.all((d_new > 0.2 * delta) & (d_new < 0.55 * delta))


def test_bad_input(hawkmoth):
    from insectdyn.errors import ParameterError  # noqa: PLC0415

    with pytest.raises(ParameterError, match="wake_potential"):
        CoupledUVLMBody(wake_potential="exact")
    with pytest.raises(ParameterError, match="n_gauss"):
        CoupledUVLMBody(n_gauss=1)
    with pytest.raises(ParameterError, match="load_method"):
        CoupledUVLMBody(options=UVLMOptions(load_method="kutta_joukowski")).bind(hawkmoth)
    with pytest.raises(ParameterError, match="SurfaceMesh"):
        CoupledUVLMBody(mesh="body.stl").bind(hawkmoth)


def _flat_sheet(rng, nr=6, ns=5):
    grid = np.zeros((nr + 1, ns + 1, 3))
    grid[..., 0], grid[..., 1] = np.meshgrid(np.arange(nr + 1.0), np.arange(ns + 1.0),
                                             indexing="ij")
    grid[..., :2] += 0.2 * rng.uniform(-1, 1, grid[..., :2].shape)  # irregular, flat quads
    return grid


def test_sheet_potential_equals_the_doublet_panels():
    """The ring sheet's exact potential (per-vertex offsets, one atan2 per ring where both
    triangles' denominators are positive, two elsewhere) against the panel method's own
    doublet panel of unit strength (panel_kernels, -Ω/4π) for a flat irregular sheet, at
    points near it on both sides and in its plane beside it: 1e-12 relative."""
    rng = np.random.default_rng(5)
    grid = _flat_sheet(rng)
    gamma = rng.standard_normal((6, 5))
    pts = np.c_[rng.uniform(-1, 7, 60), rng.uniform(-1, 6, 60), rng.uniform(-0.3, 0.3, 60)]
    pts[:10, 2] = 0.0
    pts[:10, 0] = -0.5 - rng.uniform(0, 1, 10)  # in the plane, outside the sheet
    c = np.stack([grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]], axis=2)
    c = c.reshape(-1, 4, 3)
    nrm = np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 1])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    ref = np.array([sum(g * pk.panel_potential_exact(p, cj, 4, nj, cj.mean(axis=0))[1]
                        for g, cj, nj in zip(gamma.ravel(), c, nrm, strict=True))
                    for p in pts])
    got = sheet_potential(pts, grid, gamma)
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()


def test_sheet_multipole_converges_to_the_exact_potential():
    """The optional block multipole of a wake sheet (sheet_potential(theta), dipole and first
    moment of 4 x 4 ring blocks) against the exact solid angles, at points around the head of
    a long warped sheet: the error falls by more than 3 when θ halves (0.4 -> 0.2 -> 0.1) and
    a θ below every block's distance ratio gives the exact sum to 1e-13."""
    rng = np.random.default_rng(2)
    nr, ns = 60, 8
    grid = np.zeros((nr + 1, ns + 1, 3))
    s, y = np.meshgrid(np.arange(nr + 1.0), np.linspace(0, 5, ns + 1), indexing="ij")
    grid[..., 0], grid[..., 1] = s, y
    grid[..., 2] = 0.8 * np.sin(0.4 * s) + 0.05 * y**2
    grid += 0.05 * rng.standard_normal(grid.shape)
    gamma = np.cos(0.3 * s[:-1, :-1]) * (1 + 0.2 * y[:-1, :-1])
    pts = np.c_[rng.uniform(-4, 2, 80), rng.uniform(-1, 6, 80), rng.uniform(-3, 3, 80)]
    ref = sheet_potential(pts, grid, gamma)
    scale = np.abs(ref).max()
    err = [np.abs(sheet_potential(pts, grid, gamma, theta=th) - ref).max() / scale
           for th in (0.4, 0.2, 0.1)]
    assert err[0] > 3 * err[1] > 9 * err[2] > 0
    tiny = sheet_potential(pts, grid, gamma, theta=1e-3)
    assert np.abs(tiny - ref).max() < 1e-13 * scale


def test_fast_atan2_is_libm_to_round_off():
    """The solid angles' atan2 (series for small |y/x|, Cephes' atan, libm for x <= 0) equals
    math.atan2 to 4e-16 relative over 12 decades of both arguments and both signs."""
    import math  # noqa: PLC0415

    from insectdyn.aero.coupled import _atan2  # noqa: PLC0415

    v = np.r_[np.linspace(-3, 3, 601), np.logspace(-12, 12, 301), -np.logspace(-12, 12, 301)]
    y, x = np.meshgrid(v, v)
    ref = np.arctan2(y, x)
    got = np.array([_atan2(a, b) for a, b in zip(y.ravel(), x.ravel(), strict=True)])
    assert np.all(np.abs(got - ref.ravel()) <= 4e-16 * np.maximum(np.abs(ref.ravel()), 1e-300))
    assert math.isclose(_atan2(1.0, 0.0), math.pi / 2)


def test_harmonic_far_field_of_the_wake(hawkmoth):
    """The far wake's potential over the body by solid harmonics fitted at 98 body points
    (HarmonicFarField, the default of the coupled model) against the exact sum at all 320
    half-body collocation points of the 32 x 20 body, for a long warped wake sheet and its
    image shed beside the body and trailing 0.4 m behind it (83 % of its rows far): 1e-6 of
    max |Φ| (measured 2.0e-7; 1.5e-6 for the real wake after three wingbeats at 4 m/s,
    docs/validation/panel.md sec. 5); a far field at a 10x larger radius (no far rows) is
    the exact sum."""
    from types import SimpleNamespace  # noqa: PLC0415

    from insectdyn.aero.coupled import HarmonicFarField, wake_potential_doublet  # noqa: PLC0415
    from insectdyn.aero.mesh import body_mesh  # noqa: PLC0415

    cen = body_mesh(hawkmoth, 32, 20).centroids
    pts = cen[cen[:, 1] >= 0]
    rng = np.random.default_rng(4)
    nr, ns = 100, 8
    s, y = np.meshgrid(np.linspace(0, 0.4, nr + 1), np.linspace(0.004, 0.05, ns + 1),
                       indexing="ij")
    grid = np.stack([-0.01 - s, y, 0.01 * np.sin(40 * s) - 0.1 * s], axis=-1)
    grid += 5e-4 * rng.standard_normal(grid.shape)
    gamma = 1e-3 * np.cos(25 * s[:-1, :-1]) * (1 - (y[:-1, :-1] / 0.06) ** 2)
    surf = [SimpleNamespace(n_rows=nr, wake_verts=grid, wake_gamma=gamma, sign=1.0)]
    far = HarmonicFarField(pts)
    assert far.far_rows(grid, far.centre_b).mean() > 0.7
    ref = wake_potential_doublet(pts, surf, True)
    got = wake_potential_doublet(pts, surf, True, far=far, centre=far.centre_b)
    assert np.abs(got - ref).max() < 1e-6 * np.abs(ref).max()
    none = HarmonicFarField(pts, ratio=30.0)
    assert not none.far_rows(grid, none.centre_b).any()
    same = wake_potential_doublet(pts, surf, True, far=none, centre=none.centre_b)
    assert np.abs(same - ref).max() < 1e-14 * np.abs(ref).max()


def test_no_penetration_with_the_far_wake(hawkmoth):
    """A longer march (4 m/s, 30 steps: the oldest wake rows 20 cm behind the body, beyond
    the harmonic far field's radius, asserted) with a 24 x 16 body (192 half-body points, so
    the far field is in use; at 12 x 8 it has no fewer points to fit at and is off): the joint
    system's residual stays below 1e-10, and the Dirichlet condition recomputed with the
    exact wake sheets vanishes to the far field's error, 1e-6 of max |Φ_wake| (measured
    1.8e-7)."""
    speed = 4.0
    kin4 = trim(hawkmoth, speed, aero="qs").kinematics
    aero = CoupledUVLMBody(nc=4, ns=4, n_axial=24, n_circ=16, wake_fade=None).bind(hawkmoth)
    march(hawkmoth, kin4, aero, 30, speed=speed)
    c, sol = aero.coupling, aero.solver
    far = c._far[True]
    assert far.coarse is not None
    R, p = c.pose[:2]
    centre = far.centre_b @ R.T + p
    assert any(far.far_rows(s.wake_verts[: s.n_rows + 1], centre).any() for s in sol._surf)
    assert c.residual < 1e-10
    S, xc, phi = _body_rows_without_wakes(aero)
    wake = sum(sheet_potential(xc, s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows],
                               s.sign, m) for s in sol._surf for m in (False, True))
    assert np.abs(phi + wake).max() < 1e-6 * np.abs(wake).max()


# ---------------------------------------------------------------------------------------------
# wake rings at the body (RingFade, wake_fade): docs/validation/panel.md sec. 5
# ---------------------------------------------------------------------------------------------
def _ring_through_the_abdomen(mesh, z):
    """A flat 2 mm x 8 mm ring at height z across the abdomen (x at 0.6 of the tail's x),
    wider than the body there: it spans the abdomen with its vertices outside it."""
    x0 = 0.6 * mesh.vertices[:, 0].min()
    g = np.array([[[x0 - 1e-3, -4e-3, z], [x0 - 1e-3, 4e-3, z]],
                  [[x0 + 1e-3, -4e-3, z], [x0 + 1e-3, 4e-3, z]]])
    return g


def test_fade_band_and_push_out_are_the_same_distances_at_every_body_mesh(hawkmoth):
    """The fade band's width and the push-out offset are in metres (the fade length: the
    median panel diameter of the default 32 x 20 mesh), not in each mesh's own panel
    diameters (the band's inner edge, a numerical margin, is), so that a finer mesh converges
    to the same faded model
    (docs/validation/panel.md sec. 5, item 8); at the default mesh they are that mesh's
    diameter, exactly as before."""
    from insectdyn.aero.coupled import FADE_MESH  # noqa: PLC0415
    from insectdyn.aero.mesh import body_mesh  # noqa: PLC0415

    L = float(np.median(body_mesh(hawkmoth, *FADE_MESH).diameters))
    seen = []
    for n_axial, n_circ in ((12, 8), FADE_MESH, (48, 30)):
        aero = CoupledUVLMBody(nc=2, ns=4, n_axial=n_axial, n_circ=n_circ,
                               wake_fade=0.5).bind(hawkmoth)
        aero.reset()
        D = float(np.median(aero.panel_body.mesh.diameters))  # the mesh's own
        assert aero.fade_length == L
        assert aero.ring_fade.width == 0.5 * L and aero.ring_fade.s0 == 0.1 * D
        assert aero.coupling.push_offset == L
        seen.append(D)
    assert seen[0] > 1.4 * L and seen[1] == L and seen[2] < 0.75 * L  # the meshes differ


def test_a_coupled_step_runs_blas_on_one_thread(hawkmoth, kin, monkeypatch):
    """Every commit of the coupled model runs under the one-BLAS-thread limit (OpenBLAS's
    spinning threads took the cores from numba's kernels: 2.6x slower steps), which holds both
    OpenBLAS copies (numpy's and scipy's) at one thread inside and restores them after."""
    from threadpoolctl import threadpool_info  # noqa: PLC0415

    from insectdyn.aero import coupled  # noqa: PLC0415

    def blas_threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    before = blas_threads()
    with coupled._one_blas_thread():
        assert blas_threads() and set(blas_threads()) == {1}
    assert blas_threads() == before
    seen = []
    real = coupled._one_blas_thread

    def recording():
        seen.append(blas_threads())
        return real()

    monkeypatch.setattr(coupled, "_one_blas_thread", recording)
    march(hawkmoth, kin, coarse().bind(hawkmoth), 2)
    assert len(seen) == 2  # once a commit


def test_ring_fade_makes_the_wake_potential_on_the_body_continuous(hawkmoth):
    """A wake ring that spans the abdomen with its vertices outside (item 4 of panel.md sec. 5)
    moved vertically through the body: its unit potential at the collocation points jumps by
    ≈ 1 (the doublet sheet's jump) wherever the sheet passes a collocation point, at any step
    size; weighted by RingFade it is continuous: its largest change between neighbouring
    positions halves with the step (ratio > 1.8 measured over h and h/2), because the weight
    is 0 at every position where a collocation point is about to cross (asserted), 1 far from
    the body and in (0, 1) on the ramp between."""
    from insectdyn.aero.coupled import RingFade  # noqa: PLC0415
    from insectdyn.aero.mesh import body_mesh  # noqa: PLC0415

    mesh = body_mesh(hawkmoth, 12, 8)
    fade = RingFade(mesh, 1.0)
    r = np.abs(mesh.vertices[:, 2]).max()
    one = np.ones((1, 1))
    jumps = []
    for n in (400, 800):
        zs = np.linspace(-4.0 * r, 4.0 * r, n + 1)
        raw, faded, ws = [], [], []
        for z in zs:
            g = _ring_through_the_abdomen(mesh, z)
            phi = sheet_potential(mesh.centroids, g, one)
            w = fade.weights(g)[0, 0]
            raw.append(phi), faded.append(w * phi), ws.append(w)
        raw, faded, ws = np.array(raw), np.array(faded), np.array(ws)
        d_raw = np.abs(np.diff(raw, axis=0)).max(axis=1)
        crossing = d_raw > 0.5
        assert crossing.any() and d_raw.max() > 0.9  # the sheet's jump, at any step
        assert np.all(ws[:-1][crossing] == 0.0) and np.all(ws[1:][crossing] == 0.0)
        assert ws[0] == 1.0 and ws[-1] == 1.0 and np.any((ws > 0) & (ws < 1))
        jumps.append(np.abs(np.diff(faded, axis=0)).max())
    assert jumps[0] / jumps[1] > 1.8
    assert jumps[1] < 0.1


def test_no_penetration_with_the_faded_wake(hawkmoth, kin):
    """With wake_fade the joint system is solved as exactly: the Dirichlet rows recomputed
    from their parts with the faded wake (each ring's circulation times its weight, the
    weights the model used, in its order) vanish to 1e-10 of |Sσ| after 14 steps in which
    rings were faded; an image ring takes its ring's weight (the half system needs a
    symmetric potential: with weights that differed, from an asymmetric distance table, this
    failed at ~5e-4)."""
    aero = coarse().bind(hawkmoth)  # the default: wake_fade=1.0
    assert aero.wake_fade == 1.0
    march(hawkmoth, kin, aero, 14)
    c, sol = aero.coupling, aero.solver
    assert c.n_faded > 0 and any(np.any(w < 1.0) for w in c.weights)
    S, xc, phi = _body_rows_without_wakes(aero)
    weights = iter(c.weights)
    for s in sol._surf:
        if s.n_rows:
            w = next(weights)  # the ring's and its image's
            for m in (False, True):
                phi += sheet_potential(xc, s.wake_verts[: s.n_rows + 1],
                                       s.wake_gamma[: s.n_rows] * w, s.sign, m)
    assert np.abs(phi).max() < 1e-10 * np.abs(S @ c.sigma).max()
    assert c.residual < 1e-10
    # the bound rings near the body are faded too: weight 0 rings carry no circulation
    gam = np.concatenate([s.gamma.ravel() for s in sol._surf])
    wb = c.bound_weights
    assert c.n_faded_bound > 0 and np.any(wb == 0.0) and np.all((wb >= 0) & (wb <= 1))
    assert np.abs(gam[wb == 0.0]).max() < 1e-12 * np.abs(gam).max()


def test_wake_fade_bad_input():
    from insectdyn.errors import ParameterError  # noqa: PLC0415

    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError, match="wake_fade"):
            CoupledUVLMBody(wake_fade=bad)


@pytest.mark.slow
def test_quick_trim_converges_with_the_faded_wake(hawkmoth):
    """The averaged trim of uvlm+body at the study's quick resolution (2 x 4 panels, 16 steps a
    wingbeat, 2 m/s) converges with wake_fade (residual <= 1e-7; measured 2.2e-8 in 11
    evaluations); without it the residual is not smooth in the kinematics (a wake ring's jump
    crosses a body collocation point, a root panel is clipped or not) and the solve stalls at
    2.8e-3 (panel.md sec. 5)."""
    from insectdyn.flight.trim import trim as trim_  # noqa: PLC0415

    aero = CoupledUVLMBody(nc=2, ns=4).bind(hawkmoth)  # wake_fade=1.0, the default
    tr = trim_(hawkmoth, 2.0, aero=aero, method="averaged", n_steps=16)
    assert tr.converged and tr.residual <= 1e-7


@pytest.mark.slow
def test_hover_averaged_trim_converges_with_the_faded_wake(hawkmoth):
    """The default coupled model (4 x 8 wings, 32 x 20 body, fade on) trims in hover, averaged,
    to 1e-7 (measured 2.3e-9 in 36 evaluations, f 24.513 Hz, φ̄ -8.313°, ᾱ 94.715°; 4 min on
    2 threads). The fade's weight is only continuous (a minimum over sheet samples, trilinear
    distance table): a variant with twice the samples (both diagonal splits of every ring)
    stalled here at 2.2e-5 (docs/validation/panel.md sec. 5, item 6)."""
    from insectdyn.flight.trim import trim as trim_  # noqa: PLC0415

    tr = trim_(hawkmoth, 0.0, aero=CoupledUVLMBody().bind(hawkmoth), method="averaged",
               n_steps=40)
    assert tr.converged and tr.residual <= 1e-7
    assert tr.frequency_hz == pytest.approx(24.513, abs=0.01)
