"""aero="qs+body": the numpy and CasADi paths agree; trim, AD stability and Floquet work."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from insectdyn.aero.body_loads import QuasiSteadyBody
from insectdyn.dynamics.casadi_twin import CasadiTree
from insectdyn.dynamics.multibody import full_state, gravity_model, hybrid_dynamics
from insectdyn.dynamics.state import BodyState
from insectdyn.flight import floquet, simulate, stability, trim
from insectdyn.flight.symbolic import body_wrench_terms, build_wingbeat_map
from insectdyn.flight.trim_numeric import floquet_numeric

SPEEDS = (0.0, 1.0, 2.0, 3.0, 4.0)


@pytest.fixture(scope="module")
def trims(hawkmoth):
    return {u: trim(hawkmoth, u, aero="qs+body") for u in SPEEDS}


def _random_states(rng, n):
    for _ in range(n):
        yield (rng.normal(size=2) * 0.01, rng.uniform(-1.2, 0.3), rng.normal(size=2) * 2.0,
               rng.normal() * 30.0, rng.uniform(0.0, 1.0))


def test_numpy_and_casadi_wrenches_agree(hawkmoth, trims):
    """All joint wrenches (wings and the body's Kirchhoff term on the free flyer) at random
    full states: CasADi symbolic graph against the numpy/Pinocchio model, 1e-12 relative."""
    aero = QuasiSteadyBody().bind(hawkmoth)
    m = hawkmoth.pin_model
    tree = CasadiTree(m)
    q_s, v_s, a_s = ca.SX.sym("q", m.nq), ca.SX.sym("v", m.nv), ca.SX.sym("a", m.nv - 6)
    fext, body = body_wrench_terms(hawkmoth, tree, aero, q_s, v_s, a_s)
    F = ca.Function("w", [q_s, v_s, a_s], [fext, body])
    kin = trims[4.0].kinematics
    data = m.createData()
    rng = np.random.default_rng(10)
    for pos, psi, vel, wy, phase in _random_states(rng, 5):
        x = BodyState.planar(vel[0], vel[1], wy, psi, position=np.array([pos[0], 0, pos[1]]))
        v_b = x.v_base + np.r_[0, rng.normal(), 0, rng.normal() * 20, 0, rng.normal() * 20]
        q, v, qdd = full_state(hawkmoth, x.q_base, v_b, kin.evaluate(phase * kin.period))
        w = aero.wrenches(0.0, q, v, np.r_[np.zeros(6), qdd], data)
        wc, bc = F(q, v, qdd)
        wc = np.array(wc)
        assert np.abs(wc - w).max() <= 1e-12 * np.abs(w).max()
        assert np.abs(w[1]).max() > 0  # the body term is there
        # the body-frame total: Kirchhoff term plus the wing wrenches moved to the body origin
        pin.forwardKinematics(m, data, q)
        total = sum(data.oMi[1].actInv(data.oMi[j]).act(pin.Force(w[j])).vector
                    for j in range(1, m.njoints))
        assert np.abs(np.array(bc).ravel() - total).max() <= 1e-12 * np.abs(total).max()


def test_numpy_and_casadi_accelerations_agree(hawkmoth, trims):
    """The CasADi wingbeat map's rhs (M_bb + M_A in the solve) against Pinocchio's hybrid
    dynamics with the added mass, at random planar states and phases: 1e-12 relative."""
    tr = trims[2.0]
    aero = QuasiSteadyBody().bind(hawkmoth)
    wm = build_wingbeat_map(hawkmoth, tr.kinematics, aero, n_steps=8)
    model = gravity_model(hawkmoth.pin_model, True, hawkmoth.params.gravity)
    data = model.createData()
    p = np.array([tr.frequency_hz, np.radians(tr.phi_mean_deg), np.radians(tr.alpha_mean_deg)])
    kin = tr.kinematics
    rng = np.random.default_rng(11)
    for pos, psi, vel, wy, phase in _random_states(rng, 6):
        s = np.array([pos[0], pos[1], vel[0], vel[1], wy, psi])  # (p_x, p_z, PlanarState)
        ds = np.array(wm.rhs(s, phase, p)).ravel()
        x = BodyState.planar(vel[0], vel[1], wy, psi, position=np.array([pos[0], 0, pos[1]]))
        q, v, qdd = full_state(hawkmoth, x.q_base, x.v_base, kin.evaluate(phase / p[0]))
        w = aero.wrenches(0.0, q, v, np.r_[np.zeros(6), qdd], data)
        a_b, _ = hybrid_dynamics(model, data, q, v, qdd, w, aero.added_mass_b())
        ref = a_b[[0, 2, 4]]
        assert np.abs(ds[2:5] - ref).max() <= 1e-12 * np.abs(ref).max()
        a_no, _ = hybrid_dynamics(model, data, q, v, qdd, w)
        assert np.abs(a_no - a_b)[[0, 2, 4]].max() > 1e-6 * np.abs(ref).max()  # M_A matters


def test_qs_body_trims_converge(trims):
    for u, tr in trims.items():
        assert tr.aero == "qs+body"
        assert tr.converged, (u, tr.residual)
        assert tr.residual <= 1e-8  # measured 3e-15 to 2e-12


def test_qs_body_trimmed_orbit_is_periodic_in_the_numpy_path(hawkmoth, trims):
    """Independent of the CasADi map: Pinocchio + numpy Kirchhoff loads + M_A in the hybrid
    dynamics + RKMK4 return to the trimmed state after one wingbeat."""
    for u, tr in trims.items():
        traj = simulate(hawkmoth, tr.kinematics, aero="qs+body", t_end=1 / tr.frequency_hz,
                        x0=tr.x0, steps_per_cycle=tr.n_steps)
        assert np.abs(traj.v[-1, :6] - tr.x0.v_base).max() < 1e-8 * max(1.0, u)
        fm = traj.flight_mechanics()
        assert fm["x"][-1] * tr.frequency_hz == pytest.approx(u, abs=1e-8)
        assert fm["z"][-1] == pytest.approx(0.0, abs=1e-9)


def test_qs_body_ad_stability_equals_central_differences(hawkmoth, trims):
    for u in (0.0, 4.0):
        ad = stability(hawkmoth, trims[u], aero="qs+body", method="ad")
        fd = stability(hawkmoth, trims[u], aero="qs+body", method="fd")
        A, D = ad.derivatives.as_matrix(), fd.derivatives.as_matrix()
        assert ad.aero == "qs+body"
        # central differences, h = 1e-4 U: O(h²); measured as for "qs" (~3e-7 relative)
        assert np.abs(A - D).max() <= 1e-5 * np.abs(A).max()


def test_qs_body_floquet_ad_equals_differences_of_the_numpy_map(hawkmoth, trims):
    """Monodromy matrix by CasADi AD through the RK4 map against central differences of the
    simulated (numpy, Pinocchio) wingbeat with the same model."""
    tr = trims[4.0]
    fl = floquet(hawkmoth, tr, aero="qs+body",
                 averaged=stability(hawkmoth, tr, aero="qs+body"))
    fd = floquet_numeric(hawkmoth, tr, QuasiSteadyBody(), warmup=1)
    assert fl.aero == "qs+body"
    # measured 1.7e-10 relative (differences with h = 1e-5, O(h²) and round-off)
    assert np.abs(fl.monodromy - fd.monodromy).max() <= 1e-8 * np.abs(fl.monodromy).max()


def test_a_wingbeat_map_builds_its_tethered_function_only_when_asked(hawkmoth, trims):
    """The periodic residual (a trim's, and the implicit derivatives' 15 maps a unit) does not
    build the tethered graph; asked, it is the graph ``_tethered_function`` builds."""
    from insectdyn.flight.casadi_trim import periodic_residual
    from insectdyn.flight.symbolic import _tethered_function

    tr = trims[2.0]
    aero = QuasiSteadyBody().bind(hawkmoth)
    wm = build_wingbeat_map(hawkmoth, tr.kinematics, aero, n_steps=8)
    G = periodic_residual(wm, hawkmoth, tr.kinematics, tr.speed)
    G(np.zeros(7) + 0.1)
    assert "tethered" not in vars(wm)
    args = (np.array([2.0, 0.1]), 0.3, -0.2, tr.parameters)
    direct = _tethered_function(hawkmoth, tr.kinematics, wm.tree, aero, 8, True)(*args)
    for got, want in zip(wm.tethered(*args), direct, strict=True):
        assert np.array_equal(np.array(got), np.array(want))
    assert wm.tethered is wm.tethered  # built once
