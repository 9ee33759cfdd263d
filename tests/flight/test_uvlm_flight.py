"""aero="uvlm" through the flight interface: half model, wake carried, numeric trim/Floquet."""

from dataclasses import replace

import numpy as np
import pytest

import insectdyn
from insectdyn.aero.quasi_steady import QuasiSteady
from insectdyn.aero.uvlm_model import UVLMAero
from insectdyn.errors import ParameterError
from insectdyn.flight import floquet, simulate, stability, tethered_average, trim
from insectdyn.flight.trim_numeric import floquet_numeric, trim_numeric
from tests.helpers import registered


@pytest.fixture(scope="module")
def qs_trim(hawkmoth):
    return trim(hawkmoth, 2.0, n_steps=40)


def test_half_model_equals_pair_through_interface(hawkmoth, qs_trim):
    kin = qs_trim.kinematics
    args = (np.array([2.0, 0.0]), 0.0, -kin.body_angle, 40, 2)
    half = tethered_average(hawkmoth, kin, UVLMAero(half_model=True).bind(hawkmoth), *args)
    pair = tethered_average(hawkmoth, kin, UVLMAero(half_model=False).bind(hawkmoth), *args)
    assert np.abs(half - pair).max() <= 1e-9 * np.abs(pair).max()


def test_free_flight_records_wake_and_symmetric_loads(hawkmoth, qs_trim):
    aero = UVLMAero(record_frames=True)
    traj = simulate(hawkmoth, qs_trim.kinematics, aero=aero, x0=qs_trim.x0, steps_per_cycle=40)
    assert len(traj.aero_frames) == len(traj.t)
    last = traj.aero_frames[-1]
    assert last.wake_segments.shape[0] > 0 and np.isfinite(last.wake_gamma).all()
    jl = hawkmoth.wing_joint_id[("left", "rotation")]
    jr = hawkmoth.wing_joint_id[("right", "rotation")]
    # mirror symmetry in the joint frames: F_y and the x, z moments flip sign
    sign = np.array([1, -1, 1, -1, 1, -1])
    assert np.allclose(traj.wrenches[:, jr], sign * traj.wrenches[:, jl], rtol=1e-12,
                       atol=1e-15)
    # the wake is carried: continuing the run sheds onto the existing wake
    n0 = aero.solver.wake_size()
    simulate(hawkmoth, qs_trim.kinematics, aero=aero, x0=traj.body_state(-1), t0=traj.t[-1],
             steps_per_cycle=40, continue_aero=True)
    assert aero.solver.wake_size() > n0


@pytest.mark.parametrize("aero", ["qs", "uvlm"])
def test_recorded_torques_are_the_dynamics_at_the_recorded_states(hawkmoth, qs_trim, aero):
    """The record reuses each step's first-stage evaluation (and the wings and base inertia of a
    repeated time, flight/simulate.py): its joint torques equal hybrid_dynamics evaluated
    afresh at every recorded state with the recorded wrenches, to the bit, for a stateless and
    a stateful model."""
    from insectdyn.dynamics.multibody import full_state, gravity_model, hybrid_dynamics  # noqa: PLC0415

    model = UVLMAero(nc=2, ns=4) if aero == "uvlm" else aero
    kin = qs_trim.kinematics
    traj = simulate(hawkmoth, kin, aero=model, x0=qs_trim.x0, steps_per_cycle=16,
                    t_end=1.5 * kin.period)
    pm = gravity_model(hawkmoth.pin_model, True, hawkmoth.params.gravity)
    data = pm.createData()
    for k, t in enumerate(traj.t):
        q, v, qdd = full_state(hawkmoth, traj.q[k, :7], traj.v[k, :6], kin.evaluate(t))
        assert np.array_equal(q, traj.q[k]) and np.array_equal(v, traj.v[k])
        _, tau = hybrid_dynamics(pm, data, q, v, qdd, traj.wrenches[k])
        assert np.array_equal(tau, traj.joint_torques[k])


def test_half_model_refuses_lateral_motion(hawkmoth, qs_trim):
    x0 = insectdyn.BodyState(qs_trim.x0.q_base, qs_trim.x0.v_base + [0, 0.1, 0, 0, 0, 0])
    with pytest.raises(ParameterError, match="symmetry plane"):
        simulate(hawkmoth, qs_trim.kinematics, aero="uvlm", x0=x0, steps_per_cycle=40)


def test_half_model_takes_a_runaway_flight_for_a_rejected_step(hawkmoth):
    """A solver's trial point whose free flight ran away (seen: 1.2e9 m; and 424 m at
    7.7e6 m/s with a lateral offset of 9e-9 grown from the mirrored wings' roundoff, in the
    continuation of the 2 m/s ``uvlm`` orbit to 3 m/s) is a rejected step (the solvers back
    off), not bad input: the plane check must not call its rounding a symmetry breaking."""
    from insectdyn.errors import StepRejected

    aero = UVLMAero(nc=2, ns=4).bind(hawkmoth)
    still, v_fast = np.zeros(6), np.r_[7.7e6, 0.0, 0.0, 0.0, 0.0, 0.0]
    with pytest.raises(StepRejected, match="diverged"):
        aero._check_plane(np.r_[1.2e9, 1e-6, 0.0, 0.0, 0.0, 0.0, 1.0], still)
    with pytest.raises(StepRejected, match="diverged"):
        aero._check_plane(np.r_[424.0, 9e-9, 0.0, 0.0, 0.0, 0.0, 1.0], v_fast)
    with pytest.raises(StepRejected, match="diverged"):
        aero._check_plane(np.r_[np.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], still)
    with pytest.raises(StepRejected, match="diverged"):
        aero._check_plane(np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], np.r_[np.nan, 0, 0, 0, 0, 0])
    with pytest.raises(ParameterError, match="symmetry plane"):  # a real lateral offset
        aero._check_plane(np.r_[0.1, 1e-6, 0.0, 0.0, 0.0, 0.0, 1.0], np.r_[3.0, 0, 0, 0, 0, 0])


def test_a_trim_of_another_speed_starts_a_trim_only_in_this_speeds_kinematics(hawkmoth,
                                                                              qs_trim):
    """A trim at 2 m/s as the ``initial`` of the trim at 3 m/s would fly the 2 m/s wing motion
    (the study's 4 m/s trim did, version 0.2.0): refused, naming the field and the remedy,
    before any simulation; ``continuation_start`` gives the start in the 3 m/s kinematics with
    the 2 m/s unknowns."""
    from insectdyn.flight.results import with_trim
    from insectdyn.flight.trim import continuation_start
    from insectdyn.kinematics.presets import kinematics_preset

    with pytest.raises(ParameterError, match=r"initial: a trim at 2 m/s for the trim at 3 m/s"
                                             r".*continuation_start"):
        trim_numeric(hawkmoth, 3.0, "qs", initial=qs_trim)
    start = continuation_start(hawkmoth, qs_trim, 3.0)
    expected = with_trim(kinematics_preset(3.0, hawkmoth.geometry.planform.r2),
                         qs_trim.parameters)
    assert start.speed == 3.0 and start.kinematics.to_dict() == expected.to_dict()
    assert start.kinematics.stroke_plane_deg != qs_trim.kinematics.stroke_plane_deg
    assert start.unknowns == qs_trim.unknowns and start.jacobian == qs_trim.jacobian


def test_numeric_trim_reproduces_casadi_trim(hawkmoth, qs_trim):
    """Independent solver: the simulated-wingbeat Newton on the QS model lands on the CasADi
    root (same equations, different integrator and derivatives)."""
    tn = trim_numeric(hawkmoth, 2.0, "qs", initial=qs_trim, warmup=0, tol=1e-9)
    assert tn.converged
    assert tn.frequency_hz == pytest.approx(qs_trim.frequency_hz, rel=1e-6)
    assert tn.phi_mean_deg == pytest.approx(qs_trim.phi_mean_deg, abs=1e-4)
    assert tn.alpha_mean_deg == pytest.approx(qs_trim.alpha_mean_deg, abs=1e-4)


def test_numeric_trim_from_a_distant_start_reaches_the_same_root(hawkmoth, qs_trim):
    """The whole simulated-wingbeat path (averaged Newton–Broyden, then the periodic orbit by
    LM with Broyden updates) started 5 % off in f and 3° off in φ̄ and ᾱ, with the QS model:
    the same root as the CasADi trim (exact derivatives) to well inside the trim tolerance
    (1e-9 scaled residual: f to 1e-6 relative, angles to 1e-4°), with the body state."""
    start = replace(qs_trim, frequency_hz=1.05 * qs_trim.frequency_hz,
                    phi_mean_deg=qs_trim.phi_mean_deg + 3.0,
                    alpha_mean_deg=qs_trim.alpha_mean_deg - 3.0)
    tn = trim_numeric(hawkmoth, 2.0, "qs", initial=start, warmup=0, tol=1e-9)
    assert tn.converged
    assert tn.frequency_hz == pytest.approx(qs_trim.frequency_hz, rel=1e-6)
    assert tn.phi_mean_deg == pytest.approx(qs_trim.phi_mean_deg, abs=1e-4)
    assert tn.alpha_mean_deg == pytest.approx(qs_trim.alpha_mean_deg, abs=1e-4)
    v0, v1 = tn.x0.planar_state(), qs_trim.x0.planar_state()
    assert np.allclose(list(v0), list(v1), atol=1e-5)


def test_averaged_trim_after_a_periodic_one_reuses_its_averaged_solve(hawkmoth, qs_trim,
                                                                       monkeypatch):
    """The study's fallback (the averaged trim asked for after the periodic one, at 3 and
    4 m/s with the UVLM) used to solve the averaged trim a second time, 250 of the task's 308
    evaluations at 3 m/s: now a recent averaged solve is reused when the inputs are the
    same, with no residual evaluation and the same result as a cold solve, also after another
    solve in between (on Dask a waiting task's worker runs another task in the same process:
    trim_numeric.RECENT_AVERAGED); other inputs (here the tolerance) solve afresh. QS model
    through the simulated-wingbeat path."""
    from insectdyn.flight import trim_numeric as tn_module

    kw = {"initial": qs_trim, "warmup": 0, "tol": 1e-9, "n_steps": 40}
    stages = []
    monkeypatch.setattr(tn_module, "_RECENT", [])  # nothing remembered from other tests
    trim_numeric(hawkmoth, 2.0, "qs", progress=stages.append, **kw)
    assert any(s.startswith("trim averaged evaluation") for s in stages)
    stages.clear()
    trim_numeric(hawkmoth, 2.0, "qs", method="averaged", progress=stages.append,
                 **{**kw, "tol": 1e-8})  # other inputs: solved, and remembered beside
    assert any(s.startswith("trim averaged evaluation") for s in stages)
    stages.clear()
    reused = trim_numeric(hawkmoth, 2.0, "qs", method="averaged", progress=stages.append, **kw)
    assert stages == ["trim averaged: an earlier averaged solve of the same inputs, reused"]
    tn_module._RECENT.clear()  # forgotten: a cold solve
    cold = trim_numeric(hawkmoth, 2.0, "qs", method="averaged", progress=stages.append, **kw)
    assert any(s.startswith("trim averaged evaluation") for s in stages)
    assert reused.to_dict() == cold.to_dict()


def test_the_fallback_through_trim_reuses_the_averaged_solve(hawkmoth):
    """The same through :func:`trim` (the study's calls: a periodic trim, then the averaged
    one at the same speed), with the quasi-steady model registered as a model without a
    CasADi form: the averaged trim after the periodic one evaluates no residual."""
    class NumericQS(QuasiSteady):
        name = "qs-numeric-test"
        has_casadi_form = False

    with registered({NumericQS.name: NumericQS}):
        trim(hawkmoth, 2.0, aero=NumericQS.name, n_steps=40)
        stages = []
        tr = trim(hawkmoth, 2.0, aero=NumericQS.name, method="averaged", n_steps=40,
                  progress=stages.append)
    assert tr.converged and tr.method == "averaged"
    assert stages == ["trim: quasi-steady start",
                      "trim averaged: an earlier averaged solve of the same inputs, reused"]


def test_an_averaged_trim_starts_from_a_neighbouring_averaged_trim_and_its_jacobian(hawkmoth):
    """The study's averaged fallback with the body starts from the wings' averaged trim: here
    the quasi-steady models without and with the body, both through the simulated-wingbeat
    path (registered without a CasADi form). The wings' averaged trim keeps its unknowns and
    its Broyden Jacobian; the trim with the body from them reaches the root of the cold solve
    with no difference Jacobian, in fewer evaluations (measured 6 against 9)."""
    from insectdyn.aero.body_loads import QuasiSteadyBody

    class NumericQS(QuasiSteady):
        name = "qs-numeric-test"
        has_casadi_form = False

    class NumericQSBody(QuasiSteadyBody):
        name = "qs+body-numeric-test"
        has_casadi_form = False

    with registered({NumericQS.name: NumericQS, NumericQSBody.name: NumericQSBody}):
        wings = trim(hawkmoth, 3.0, aero=NumericQS.name, method="averaged", n_steps=40)
        assert wings.converged and len(wings.unknowns) == 3
        assert np.array(wings.jacobian).shape == (3, 3)
        stages = []
        warm = trim(hawkmoth, 3.0, aero=NumericQSBody.name, method="averaged", n_steps=40,
                    initial=wings, progress=stages.append)
        cold = trim(hawkmoth, 3.0, aero=NumericQSBody.name, method="averaged", n_steps=40)
    assert stages[0] == "trim averaged: from the given averaged trim and its Jacobian"
    assert warm.converged and cold.converged
    # both solved to residual 1e-7: measured 2.4e-6 Hz, 3.4e-6° and 4.5e-6° apart
    assert warm.frequency_hz == pytest.approx(cold.frequency_hz, abs=1e-5)
    assert warm.phi_mean_deg == pytest.approx(cold.phi_mean_deg, abs=1e-5)
    assert warm.alpha_mean_deg == pytest.approx(cold.alpha_mean_deg, abs=1e-5)
    assert warm.iterations < cold.iterations


def test_a_trim_at_a_local_minimum_says_so_and_is_not_finished_by_minpack(hawkmoth, qs_trim,
                                                                         monkeypatch):
    """Where the periodic Broyden LM stops at a local minimum of the residual
    (``Root.local_minimum``, tests/flight/test_trim_numeric_uvlm.py) the trim is not handed to
    MINPACK's LM, and the trim result says so (``local_minimum``, kept through to_dict /
    from_dict, and in its ``failure`` text, which the study's tables show). Here the periodic
    solve is cut after 3 evaluations and flagged, the quasi-steady model through the
    simulated-wingbeat path."""
    from insectdyn.flight import trim_numeric as tn
    from insectdyn.flight.results import TrimResult

    real = tn.broyden_levenberg_marquardt

    def flagged(res, z0, scale, tol, max_evaluations, **kw):
        if len(z0) != 7:
            return real(res, z0, scale, tol, max_evaluations, **kw)
        return real(res, z0, scale, tol, 3, **kw)._replace(local_minimum=True)

    def no_minpack(*args, **kwargs):
        raise AssertionError("MINPACK's LM called after a local minimum")

    monkeypatch.setattr(tn, "broyden_levenberg_marquardt", flagged)
    monkeypatch.setattr(tn, "levenberg_marquardt", no_minpack)
    tr = trim_numeric(hawkmoth, 2.0, "qs", initial=qs_trim, warmup=0, n_steps=40)
    assert not tr.converged and tr.local_minimum
    assert "local minimum of the residual: no root near" in tr.failure
    assert TrimResult.from_dict(tr.to_dict()).local_minimum
    assert not qs_trim.local_minimum and "local minimum" not in qs_trim.failure


def test_numeric_floquet_reproduces_casadi_floquet(hawkmoth, qs_trim):
    """Central differences of the simulated wingbeat (Pinocchio, RKMK4) against CasADi AD
    through the RK4 map: the monodromy matrices agree to the integrators' O(dt⁴)."""
    ad = floquet(hawkmoth, qs_trim)
    fd = floquet_numeric(hawkmoth, qs_trim, "qs", warmup=0)
    assert np.abs(ad.monodromy - fd.monodromy).max() <= 1e-5 * np.abs(ad.monodromy).max()


def coarse_uvlm() -> UVLMAero:
    """The coarsest lattice the flight tests use (2 chordwise x 4 spanwise rings per wing): the
    properties tested below hold at any resolution."""
    return UVLMAero(nc=2, ns=4)


@pytest.fixture(scope="module")
def uvlm_averaged(hawkmoth, qs_trim):
    tr = trim_numeric(hawkmoth, 2.0, coarse_uvlm(), method="averaged", initial=qs_trim)
    return tr, stability(hawkmoth, tr, aero=coarse_uvlm())


def fm_force(w: np.ndarray, psi: float) -> np.ndarray:
    """(X, Z, M) in flight-mechanics axes (x forward, z down, ground-aligned; docs/conventions.md)
    of a body-frame wrench (x forward, z up) of a body pitched by ψ about y_b."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([c * w[0] + s * w[2], s * w[0] - c * w[2], -w[4]])


def test_uvlm_averaged_trim_and_stability(hawkmoth, uvlm_averaged):
    """The fd stability derivatives of the UVLM (step 1e-4 of U and of 2πf, axes converted in
    the library) against a central difference computed here from the tethered wingbeat means
    (3 wingbeats each, the wake developed), with its own step 3e-4 and its own axis
    conversion. Measured per column of [[X, Z, M] x (u, w, q)], max |difference| / max |entry|:
    4.8e-4, 2.0e-3, 8.2e-5 (the w column keeps a floor near 2e-3 with smaller steps: the
    third-wingbeat mean of a still-developing wake); asserted below 5e-3. The trim itself:
    the averaged equations to 1e-7."""
    tr, st = uvlm_averaged
    assert tr.converged and tr.residual <= 1e-7
    assert st.method == "fd" and len(st.modes) == 3
    psi = -tr.kinematics.body_angle
    h = 3e-4
    steps = (h * st.scales.U, h * st.scales.U, h * 2 * np.pi * tr.frequency_hz)
    cols = []
    for j, hj in enumerate(steps):
        pm = []
        for sign in (1, -1):
            du, dw, dq = sign * hj * np.eye(3)[j]
            # δw⁺ is down, δq nose up = -ω_y of the z-up body frame
            w = tethered_average(hawkmoth, tr.kinematics, coarse_uvlm().bind(hawkmoth),
                                 np.array([tr.speed + du, -dw]), -dq, psi, tr.n_steps, 3)
            pm.append(fm_force(w, psi))
        cols.append((pm[0] - pm[1]) / (2 * hj))
    here = np.column_stack(cols)
    lib = st.derivatives.as_matrix()
    err = np.abs(here - lib).max(axis=0) / np.abs(lib).max(axis=0)
    assert (err < 5e-3).all(), err


@pytest.mark.slow
def test_uvlm_periodic_trim_and_floquet(hawkmoth, qs_trim):
    """Periodic orbit with the UVLM in a developed wake (one warm-up wingbeat), the equations
    solved to 1e-10, then Floquet against the averaged model: by averaging
    theory the exponents per wingbeat of the slow, non-oscillatory modes approach the
    eigenvalues of A⁺, exp(λT) ≈ μ (MINPACK's LM overshot the default tolerance 1e-7 to 9e-16;
    the Broyden LM stops at its tolerance, here asked for 1e-10). Measured (2 x 4 lattice,
    2 m/s): fast subsidence -1.791 vs -1.856 (3.5 %), slow subsidence -0.138 vs -0.122
    (13 %); asserted within 20 %.
    The oscillatory mode differs more (0.53 ± 0.32i vs 0.63 ± 0.24i, 20 %; 35 % at 4 x 8:
    the heavy-winged hawkmoth is where averaging is known to be poor, Wu & Sun 2012) and is
    checked for its character only: an unstable complex pair in both. About 35 s."""
    tr = trim_numeric(hawkmoth, 2.0, coarse_uvlm(), initial=qs_trim, tol=1e-10)
    assert tr.converged and tr.residual <= 1e-10
    st = stability(hawkmoth, tr, aero=coarse_uvlm())
    fl = floquet(hawkmoth, tr, aero=coarse_uvlm(), averaged=st)
    modes = {m.name: m for m in st.modes}
    assert set(modes) == {"fast subsidence", "slow subsidence", "oscillatory"}

    def pair(lam):  # the Floquet exponent matched with the averaged eigenvalue λ
        return min(fl.comparison.pairs, key=lambda p: abs(p.averaged - lam))

    for name in ("fast subsidence", "slow subsidence"):
        lam = modes[name].eigenvalue
        assert abs(pair(lam).floquet - lam) <= 0.2 * abs(lam), (name, pair(lam))
        assert abs(pair(lam).floquet.imag) < 1e-9
    osc = pair(modes["oscillatory"].eigenvalue)
    assert osc.averaged.real > 0 and osc.floquet.real > 0 and abs(osc.floquet.imag) > 0.1
    mu = np.array(fl.modes.multipliers)
    assert np.sum(np.abs(mu) > 1) == 2 and np.sum(np.abs(mu.imag) > 1e-6) == 2


def test_numeric_averaged_trim_reproduces_casadi_averaged(hawkmoth):
    """The numeric averaged trim (tethered means + wingbeat-mean gravity hold) on the QS model
    lands on the CasADi averaged root (RNEA tether wrench): an independent check of the
    residual the UVLM averaged trim uses."""
    ta = trim(hawkmoth, 2.0, method="averaged", n_steps=40)
    tn = trim_numeric(hawkmoth, 2.0, "qs", method="averaged", initial=ta, warmup=0, tol=1e-9)
    assert tn.converged
    assert tn.frequency_hz == pytest.approx(ta.frequency_hz, rel=1e-6)
    assert tn.phi_mean_deg == pytest.approx(ta.phi_mean_deg, abs=1e-4)
    assert tn.alpha_mean_deg == pytest.approx(ta.alpha_mean_deg, abs=1e-4)


@pytest.mark.validation
def test_wingbeat_means_converge_in_the_step_with_the_cross_core(hawkmoth):
    """At 4 m/s the wing's root lobe passes through the symmetry plane (2.5 mm) at the dorsal
    reversal. Seen without a core the image makes the tethered wingbeat means jump between
    step sizes (measured thrust-axis X/mg 0.543, 0.473, 0.522 at 20, 40, 80 steps); with the
    default cross core (one panel chord) they change monotonically, by shrinking amounts
    (X/mg 0.4886, 0.4834, 0.4838; Z/mg 1.661, 1.624, 1.600)."""
    from insectdyn.aero.uvlm import UVLMOptions

    kin = trim(hawkmoth, 4.0, n_steps=40).kinematics
    mg = hawkmoth.mass * hawkmoth.params.gravity

    def means(options=None):
        out = []
        for n in (20, 40, 80):
            aero = UVLMAero(options=options).bind(hawkmoth)
            w = tethered_average(hawkmoth, kin, aero, np.array([4.0, 0.0]), 0.0,
                                 -kin.body_angle, n, 2)
            out.append(w[[0, 2]] / mg)
        return np.array(out)

    x, z = means().T
    assert z[0] > z[1] > z[2] and abs(z[2] - z[1]) < abs(z[1] - z[0])
    assert abs(x[2] - x[1]) < 0.01 and abs(x[1] - x[0]) < 0.01
    bare = UVLMOptions(lev_suction=True, rho=hawkmoth.params.air_density)
    xb, _ = means(bare).T
    assert (xb[1] - xb[0]) * (xb[2] - xb[1]) < 0 and abs(xb[2] - xb[1]) > 0.03


def test_a_start_that_cannot_be_simulated_is_named_as_such(hawkmoth, qs_trim, monkeypatch):
    """Where no trial point of the periodic solve can be simulated, its start included (seen: a
    finer lattice whose shedding rule rejects the start), the trim ends in one
    ConvergenceError that says so, with the simulation's own reason, not in the bare
    StepRejected of the final re-simulation after the solvers gave up."""
    from insectdyn.errors import ConvergenceError, StepRejected
    from insectdyn.flight import trim_numeric as tn_module

    def rejected(*args, **kwargs):
        raise StepRejected("trailing edge moved 3.1 panel chords in a step (allowed 0.1-2)")

    monkeypatch.setattr(tn_module, "simulate", rejected)  # every free flight of the solve
    stages = []
    with pytest.raises(ConvergenceError, match="start cannot be simulated.*trailing edge") as e:
        trim_numeric(hawkmoth, qs_trim.speed, "qs", initial=qs_trim, warmup=0, n_steps=40,
                     max_evaluations=30, progress=stages.append)
    assert not isinstance(e.value, StepRejected)
    # nothing to finish: no MINPACK solve on the failed start's constant stand-in residual
    assert not any("MINPACK" in s for s in stages), stages
