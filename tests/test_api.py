"""The top-level library API (`import insectdyn`) as the README shows it."""

import insectdyn


def test_readme_example_runs():
    moth = insectdyn.load_model()
    kin = insectdyn.kinematics_for_speed(2.0, moth)
    x0 = insectdyn.BodyState.longitudinal(u=2.0, w=0.0, q=0.0, theta=kin.body_angle)
    traj = insectdyn.simulate(moth, kin, aero="qs", t_end=kin.period, x0=x0)
    assert isinstance(traj, insectdyn.Trajectory)
    assert traj.q.shape == (101, moth.pin_model.nq)
    for name in ("trim", "stability", "floquet"):
        assert callable(getattr(insectdyn, name))
