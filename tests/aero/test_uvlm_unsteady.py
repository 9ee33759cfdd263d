"""Unsteady UVLM: sudden start (Wagner), invariances, hover with wing flip, wake truncation,
bad input, result containers."""

import json

import numpy as np
import pytest

from insectdyn.aero import numpy_reference as ref
from insectdyn.aero.lattice import Lattice
from insectdyn.aero.uvlm import (
    UVLMOptions,
    UVLMResult,
    UVLMSolver,
    cycle_mean,
    run_prescribed,
    steady_solve,
)
from insectdyn.errors import ConvergenceError, ParameterError, StepRejected
from tests.aero.helpers import (
    hawkmoth_planform,
    hover_pose,
    mirror_pose,
    peer_wing_thrust_lift,
    rot_y,
    small_wing,
)

FIXED = (np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
# Wagner function, exact (validation.md, +-1e-3), against s = 2 U t / c.
WAGNER = {1: 0.601, 2: 0.669, 4: 0.758, 6: 0.813, 10: 0.875}


def sudden_start(nc, dt_c, s_max, aspect_ratio=1e4, alpha=0.08726646259971647):
    """Lift ratio L(s)/L_steady of a flat plate started impulsively at alpha (default 5 deg)
    (half model, flat wake).

    AR 1e4 with 6 spanwise panels: the 3-D lattice equals the 2-D one to ~3 c/b."""
    half = Lattice.rectangle(aspect_ratio / 2, 1.0, nc, 6, spacing="sine")
    v = np.array([-np.cos(alpha), 0.0, np.sin(alpha)])
    e_lift = np.array([np.sin(alpha), 0.0, np.cos(alpha)])
    steady = steady_solve([half], v, symmetry=True).force_total @ e_lift
    n = int(round(0.5 * s_max / dt_c)) + 1
    res = run_prescribed([half], lambda t: [FIXED], dt_c, n, freestream=v, symmetry=True,
                         options=UVLMOptions(free_wake=False))
    return 2 * res.t, res.force_total @ e_lift / steady


def at(s, ratio, s_points):
    return np.array([np.interp(x, s, ratio) for x in s_points])


@pytest.mark.validation
def test_sudden_start_follows_wagner():
    """Impulsive start of a large-AR plate, one panel chord of travel per step.

    Tolerances: (i) the lattice equals an independent 2-D discrete-vortex code with the same
    discretisation (numpy_reference) to 3e-3 -- finite span (AR 1e4, ~3 c/b) and the flat
    wake's 5 deg angle; (ii) the discretisation error is O(1/nc) (the 2-D code shows it:
    0.043 at s = 1 for nc = 8) and its Richardson extrapolation from nc = 4, 8 is within
    5e-3 of the exact Wagner function (table +-1e-3)."""
    s_pts = list(WAGNER)
    exact = np.array(list(WAGNER.values()))
    phi = {}
    for nc in (4, 8):
        s, ratio = sudden_start(nc, 1.0 / nc, 10.0)
        phi[nc] = at(s, ratio, s_pts)
        s2, r2 = ref.lumped_vortex_wagner_2d(nc, 1.0 / nc, 10.0)
        assert np.abs(phi[nc] - at(s2, r2, s_pts)).max() < 3e-3
    err4, err8 = phi[4] - exact, phi[8] - exact
    assert np.all(err8 > 0) and np.all(err8 < 0.6 * err4)  # first order, from above
    assert np.abs(2 * phi[8] - phi[4] - exact).max() < 5e-3
    assert np.abs(err8).max() < 0.05


@pytest.mark.validation
def test_sudden_start_time_step_dependence_matches_2d_model():
    """At fixed grid, shorter steps move the response exactly as in the independent 2-D model
    (whose dt -> 0 limit is its chordwise discretisation error): the time-step dependence is
    that of the discretisation, not of the implementation."""
    s_pts = list(WAGNER)
    for dt_c in (1 / 8, 1 / 16, 1 / 32):
        s, ratio = sudden_start(8, dt_c, 6.0)
        s2, r2 = ref.lumped_vortex_wagner_2d(8, dt_c, 6.0)
        assert np.abs(at(s, ratio, s_pts[:-1]) - at(s2, r2, s_pts[:-1])).max() < 3e-3


@pytest.mark.slow
@pytest.mark.validation
def test_sudden_start_converges_to_wagner_with_refinement():
    """nc = 8, 16, 32 (dt = c_p / U): error halves per refinement, < 0.012 at nc = 32."""
    s_pts = list(WAGNER)
    exact = np.array(list(WAGNER.values()))
    errs = []
    for nc in (8, 16, 32):
        s, ratio = sudden_start(nc, 1.0 / nc, 10.0)
        errs.append(np.abs(at(s, ratio, s_pts) - exact).max())
    assert errs[2] < 0.6 * errs[1] < 0.36 * errs[0] and errs[2] < 0.012


def test_galilean_invariance_moving_wing_equals_tethered_wing():
    """A wing flying at v through still air feels what a fixed wing feels in a stream -v."""
    lat = small_wing()
    u = np.array([-4.0, 0.0, 0.7])
    dt = 0.5e-3
    pitch = rot_y(-0.3)
    fixed = run_prescribed([lat], lambda t: [(pitch, np.zeros(3), np.zeros(3), np.zeros(3))],
                           dt, 30, freestream=u)
    moving = run_prescribed([lat], lambda t: [(pitch, -u * t, np.zeros(3), -u)], dt, 30)
    scale = np.abs(fixed.force).max()
    assert np.abs(fixed.force - moving.force).max() < 1e-9 * scale
    # Moments about the (moving) lattice origin coincide as well.
    assert np.abs(fixed.moment - moving.moment).max() < 1e-9 * np.abs(fixed.moment).max()


def test_rotating_the_whole_problem_rotates_the_loads():
    """Frame invariance: the inertial frame is arbitrary (no symmetry plane used)."""
    q = rot_y(0.4) @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    lat = small_wing()
    dt = 1.0 / (26.0 * 20)

    def rotated(t):
        R, p, w, v = hover_pose(t)
        return [(q @ R, q @ p, q @ w, q @ v)]

    a = run_prescribed([lat], lambda t: [hover_pose(t)], dt, 20)
    b = run_prescribed([lat], rotated, dt, 20)
    assert np.abs(b.force[:, 0] - a.force[:, 0] @ q.T).max() < 1e-9 * np.abs(a.force).max()
    assert np.abs(b.moment_total - a.moment_total @ q.T).max() < 1e-9 * np.abs(
        a.moment_total).max()


def test_moment_reference_point():
    """The same wing described with another local origin: equal force, and moments about the
    two origins differ by (p1 - p2) x F."""
    lat = small_wing()
    d = np.array([0.01, 0.005, 0.0])
    shifted = Lattice.from_corners(lat.corners - d)
    dt = 1.0 / (26.0 * 20)

    def moved(t):
        R, p, w, v = hover_pose(t)
        return [(R, p + R @ d, w, v + np.cross(w, R @ d))]

    a = UVLMSolver([lat])
    b = UVLMSolver([shifted])
    for k in range(8):
        t = k * dt
        la = a.step(t, [hover_pose(t)], dt)
        lb = b.step(t, moved(t), dt)
        r = hover_pose(t)[0] @ d
        assert lb.force[0] == pytest.approx(la.force[0], rel=1e-9, abs=1e-15)
        assert lb.moment[0] == pytest.approx(la.moment[0] - np.cross(r, la.force[0]),
                                             rel=1e-8, abs=1e-15)
        assert lb.moment_total == pytest.approx(la.moment_total, rel=1e-8, abs=1e-15)


def test_pressure_jump_integrates_to_the_force_with_suction_analogy():
    lat = small_wing()
    solver = UVLMSolver([lat], UVLMOptions(lev_suction=True))
    dt = 1.0 / (26.0 * 20)
    for k in range(6):
        loads = solver.step(k * dt, [hover_pose(k * dt)], dt)
    normals = lat.normals.reshape(-1, 3) @ hover_pose(5 * dt)[0].T
    f = ((loads.pressure_jump[0].ravel() * lat.areas.ravel())[:, None] * normals).sum(axis=0)
    assert f == pytest.approx(loads.force[0], rel=1e-12)
    assert np.array_equal(solver.pressure_jump[0], loads.pressure_jump[0])


def hawkmoth_wing(nc, ns):
    """The model's hawkmoth planform (scaled to R c̄, pointed tip station dropped)."""
    y, le, te, _ = hawkmoth_planform()
    return Lattice.from_planform(y, le, te, nc, ns, spacing="cosine")


def test_hover_with_wing_flip_lifts_in_both_half_strokes():
    """Hawkmoth-like hover, 26 Hz, sweep +-55 deg, rotation 90 -+ 45 deg (the wing flips
    through the vertical at each reversal).  Lift (+z) in both mid-strokes, the circulation
    changing sign with the flip (lift along +n on the downstroke, -n on the upstroke)."""
    lat = hawkmoth_wing(4, 6)
    nper = 20
    dt = 1.0 / (26.0 * nper)
    res = run_prescribed([lat], lambda t: [hover_pose(t, hinge=(0.0, 0.0, 0.0))], dt,
                         2 * nper)
    assert np.all(np.isfinite(res.force))
    mid_down, mid_up = nper + nper // 4, nper + 3 * nper // 4
    assert res.force[mid_down, 0, 2] > 0 and res.force[mid_up, 0, 2] > 0
    g_te = res.circulation[:, 0, -1].sum(axis=1)
    assert g_te[mid_down] > 0 > g_te[mid_up]
    mean = cycle_mean(res, 1.0 / 26.0)
    assert mean.force_total[2] > 0
    assert mean.n_samples == nper


def test_single_precision_wake_convection_keeps_the_loads():
    """UVLMOptions.wake_precision="single" (the free wake convected by float32 leg sums):
    two hover wingbeats of the hawkmoth wing give the double-precision forces within 1e-6 of
    the peak force and the same wake to 1e-5 of its length (measured 1.9e-8 and 5.5e-7)."""
    lat = hawkmoth_wing(4, 6)
    nper = 20
    dt = 1.0 / (26.0 * nper)
    runs = {}
    for precision in ("double", "single"):
        solver = UVLMSolver([lat], UVLMOptions(wake_precision=precision))
        forces = [solver.step(k * dt, [hover_pose(k * dt, hinge=(0.0, 0.0, 0.0))], dt).force
                  for k in range(2 * nper)]
        runs[precision] = (np.array(forces), solver.wake_segments()[0])
    (f64, w64), (f32, w32) = runs["double"], runs["single"]
    assert np.abs(f32 - f64).max() < 1e-6 * np.abs(f64).max()
    assert np.abs(w32 - w64).max() < 1e-5 * np.ptp(w64[..., 0])


def test_wake_truncation_keeps_the_wake_size_flat():
    lat = small_wing()
    nper = 16
    dt = 1.0 / (26.0 * nper)
    max_age = 0.5 / 26.0
    solver = UVLMSolver([lat], UVLMOptions(wake_max_age=max_age))
    sizes = []
    for k in range(3 * nper):
        solver.step(k * dt, [hover_pose(k * dt)], dt)
        sizes.append(solver.wake_size())
    rows = round(max_age / dt)
    assert max(sizes) == rows * lat.ns
    assert sizes[-1] == sizes[nper] == rows * lat.ns
    segs, gam = solver.wake_segments()
    assert segs.shape == (gam.size, 2, 3) and np.all(np.isfinite(segs))


@pytest.mark.slow
@pytest.mark.validation
def test_hawkmoth_hover_convergence():
    """Mean vertical force of wingbeats 3-5 of the hawkmoth wing in hover converges with
    panels, steps per cycle and wake age.  Measured (docs/validation/uvlm.md): 10.40 mN on
    8 x 12 with 40 steps; 10.08 (16 x 12), 10.10 (8 x 24), 10.30 (80 steps), 10.29 (wake
    truncated at 2 cycles): refinement changes it by < 4 %, truncation by < 2 %."""
    def mean_lift(nc, ns, nper, age=None):
        lat = hawkmoth_wing(nc, ns)
        dt = 1.0 / (26.0 * nper)
        res = run_prescribed([lat], lambda t: [hover_pose(t, hinge=(0.0, 0.0, 0.0))], dt,
                             5 * nper, options=UVLMOptions(wake_max_age=age))
        return res.force_total[2 * nper :, 2].mean()

    base = mean_lift(8, 12, 40)
    for refined in (mean_lift(16, 12, 40), mean_lift(8, 24, 40), mean_lift(8, 12, 80)):
        assert abs(refined / base - 1) < 0.04
    assert abs(mean_lift(8, 12, 40, age=2.0 / 26.0) / base - 1) < 0.02


# ------------------------------------------------------------------------------ bad input
def test_motion_returning_nan_names_step_and_quantity():
    lat = small_wing()

    def motion(t):
        R, p, w, v = hover_pose(t)
        if t > 2.5e-3:
            w = w * np.nan
        return [(R, p, w, v)]

    with pytest.raises(ParameterError, match=r"step 3 .*poses\[0\]\.omega is not finite"):
        run_prescribed([lat], motion, 1e-3, 10)


def test_shedding_rule_rejects_too_long_and_too_short_steps():
    """A prescribed run knows its whole motion and dt in advance: breaking the shedding rule is
    a misconfiguration (ParameterError, not a rejected step), found before marching."""
    lat = small_wing()
    v = np.array([-5.0, 0.0, 0.0])
    cp = lat.mean_panel_chord
    with pytest.raises(ParameterError, match=r"dt: step 0 .*allowed \[0\.02, 10\.0\].*dt <=") as e:
        run_prescribed([lat], lambda t: [FIXED], 12 * cp / 5.0, 3, freestream=v)
    assert not isinstance(e.value, ConvergenceError)
    with pytest.raises(ParameterError, match=r"dt: .*allowed \[0\.02, 10\.0\].*dt >="):
        run_prescribed([lat], lambda t: [FIXED], 0.01 * cp / 5.0, 3, freestream=v)


def test_step_breaking_the_shedding_rule_is_rejected():
    """Per step (a trial motion of a trim): a trailing edge moving 12 panel chords in one step
    (allowed <= 10) is a StepRejected, a ConvergenceError and not a ParameterError, with the
    largest admissible dt = 10/12 of the step; the solver is left as before the step."""
    lat = small_wing()
    v = np.array([-5.0, 0.0, 0.0])
    cp = lat.mean_panel_chord
    solver = UVLMSolver([lat])
    dt = 12 * cp / 5.0
    with pytest.raises(StepRejected, match=r"dt: step 0 .*moves 12 mean panel chords.*dt <=") as e:
        solver.step(0.0, [FIXED], dt, freestream=v)
    assert isinstance(e.value, ConvergenceError) and not isinstance(e.value, ParameterError)
    assert f"dt <= {dt * 10 / 12:.3g} s" in str(e.value)
    assert solver.n_steps_taken == 0 and solver.time is None
    solver.step(0.0, [FIXED], dt / 2, freestream=v)  # a shorter step is taken
    assert solver.n_steps_taken == 1


def test_wake_blowup_is_a_rejected_step_naming_the_element():
    lat = small_wing()
    solver = UVLMSolver([lat])
    dt = 1.0 / (26.0 * 20)
    for k in range(5):
        solver.step(k * dt, [hover_pose(k * dt)], dt)
    solver._surf[0].wake_verts[2, 3] = np.nan  # a corrupted wake vertex
    with pytest.raises(StepRejected, match=r"step 5 .*lattice 0, wake vertex row 2, column"):
        solver.step(5 * dt, [hover_pose(5 * dt)], dt)
    # A vertex that is finite but 1e6 m/s fast (above max_induced_speed_ratio x the fastest
    # panel speed) is a blow-up too.
    solver = UVLMSolver([lat])
    for k in range(5):
        solver.step(k * dt, [hover_pose(k * dt)], dt)
    solver._freestream_prev = np.array([1e6, 0.0, 0.0])
    with pytest.raises(StepRejected, match=r"step 5 .*wake blow-up.*max_induced_speed_ratio"):
        solver.step(5 * dt, [hover_pose(5 * dt)], dt)


def test_misconfiguration_during_stepping_stays_a_parameter_error():
    """Bad arguments to step() are the caller's error, never a StepRejected."""
    solver = UVLMSolver([small_wing()])
    for args in (([FIXED, FIXED], 1e-3), ([(2 * np.eye(3),) + FIXED[1:]], 1e-3),
                 ([FIXED], -1e-3)):
        with pytest.raises(ParameterError) as e:
            solver.step(0.0, *args)
        assert not isinstance(e.value, StepRejected)


def test_step_argument_checks():
    lat = small_wing()
    solver = UVLMSolver([lat])
    with pytest.raises(ParameterError, match="one entry per lattice"):
        solver.step(0.0, [FIXED, FIXED], 1e-3)
    bad_r = (2 * np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match=r"poses\[0\]\.R must be a rotation"):
        solver.step(0.0, [bad_r], 1e-3)
    with pytest.raises(ParameterError, match="dt > 0"):
        solver.step(0.0, [hover_pose(0.0)], 0.0)
    solver.step(0.0, [hover_pose(0.0)], 1e-3)
    with pytest.raises(ParameterError, match="must equal dt"):
        solver.step(5e-3, [hover_pose(5e-3)], 1e-3)
    with pytest.raises(ParameterError, match="lattices"):
        UVLMSolver([])
    with pytest.raises(ParameterError, match="n_steps"):
        run_prescribed([lat], lambda t: [FIXED], 1e-3, 0)


@pytest.mark.parametrize(
    ("field", "value"),
    [("rho", 0.0), ("nu", -1.0), ("wake_core_fraction", 0.0), ("wake_core_fraction", 2.0),
     ("bound_core_fraction", 0.5), ("squire_a1", -1e-4), ("wake_max_age", 0.0),
     ("min_shed_ratio", 20.0), ("shed_offset_fraction", 1.5),
     ("wake_smoothing_fraction", -0.1), ("max_induced_speed_ratio", 1.0),
     ("prescribed_wake_velocity", (0.0, np.nan, 0.0)), ("lev_suction", 1),
     ("wake_precision", "half")],
)
def test_options_validation_names_field(field, value):
    with pytest.raises(ParameterError, match=field):
        UVLMOptions(**{field: value})


# ------------------------------------------------------------------------------ results
def test_cycle_mean_of_known_signals():
    t = np.arange(50) * 0.01  # 20 samples per period 0.2 s
    f = np.zeros((50, 1, 3))
    f[:, 0, 0] = 3.0 + np.sin(2 * np.pi * t / 0.2)
    f[:, 0, 2] = np.cos(2 * np.pi * t / 0.2) ** 2
    res = UVLMResult(t=t, force=f, moment=f.copy(), force_total=f[:, 0], moment_total=f[:, 0],
                     circulation=np.zeros((50, 1, 1, 1)), wake_segments=np.zeros((0, 2, 3)),
                     wake_circulation=np.zeros(0))
    m = cycle_mean(res, 0.2)
    assert m.n_samples == 20 and m.t_start == pytest.approx(0.30)
    assert m.force_total == pytest.approx([3.0, 0.0, 0.5], abs=1e-13)
    # Non-integer samples per period: trapezoid rule, exact for the linear part.
    f2 = f.copy()
    f2[:, 0, 1] = 2.0 * t
    res.force, res.force_total = f2, f2[:, 0]
    m = cycle_mean(res, 0.155)
    assert m.force_total[1] == pytest.approx(2.0 * (0.49 - 0.155 / 2), rel=1e-12)
    with pytest.raises(ParameterError, match="period"):
        cycle_mean(res, 1.0)


def test_result_json_round_trip():
    lat = small_wing()
    dt = 1.0 / (26.0 * 20)
    res = run_prescribed([lat, lat.mirrored()],
                         lambda t: [hover_pose(t), mirror_pose(hover_pose(t))], dt, 5)
    back = UVLMResult.from_dict(json.loads(json.dumps(res.to_dict())))
    for name in ("t", "force", "moment", "force_total", "moment_total", "circulation",
                 "wake_segments", "wake_circulation"):
        assert np.array_equal(getattr(back, name), getattr(res, name))
    assert res.circulation.shape == (5, 2, lat.nc, lat.ns)
    json.dumps(cycle_mean(res, 4 * dt).to_dict())


@pytest.mark.validation
def test_peer_wing_thrust_converges_with_guard_bound_cores():
    """Mesh convergence of the leading-edge-suction-dominated thrust (docs/validation/uvlm.md
    sec. 3): with guard-size bound cores thrust and lift move < 2 % from 8x12 to 12x18 (Ptera
    Software: -1.0 / -1.3 %; measured here -1.1 / -1.5 %); Ptera's absolute bound core
    (5.4e-4 m = 0.24 -> 0.36 panel chords) inflates the first ring's circulation and the
    suction estimate grows (measured +18 % thrust)."""
    t8, l8 = peer_wing_thrust_lift(8, 12, None)
    t12, l12 = peer_wing_thrust_lift(12, 18, None)
    assert abs(t12 / t8 - 1) < 0.02 and abs(l12 / l8 - 1) < 0.02
    t8c, _ = peer_wing_thrust_lift(8, 12, 5.4e-4)
    t12c, _ = peer_wing_thrust_lift(12, 18, 5.4e-4)
    assert t12c / t8c - 1 > 0.04
