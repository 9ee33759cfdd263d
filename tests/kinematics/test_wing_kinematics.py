"""Wing kinematics: exact derivatives, presets from the tagged inputs, clear errors."""

import math

import numpy as np
import pytest

from insectdyn.errors import ParameterError
from insectdyn.kinematics import FourierSeries, SideKinematics, WingKinematics, kinematics_preset
from insectdyn.kinematics.presets import _load_table, mid_downstroke_rotation

R2 = 0.0261


def _higher_order() -> WingKinematics:
    side = SideKinematics(
        sweep=FourierSeries(-0.1, cos=(-1.0, 0.05, 0.02), sin=(0.03, 0.0, -0.01)),
        deviation=FourierSeries(0.02, cos=(0.0, 0.04), sin=(0.01, 0.05)),
        rotation=FourierSeries(1.5, cos=(0.1,), sin=(-0.9, 0.0, 0.12)),
    )
    return WingKinematics(frequency_hz=25.0, left=side, stroke_plane_angle=0.3, body_angle=0.5)


def test_derivatives_match_finite_differences():
    kin = _higher_order()
    h = 1e-6 / kin.frequency_hz
    for t in np.linspace(0, kin.period, 7):
        m0, mp, mm = kin.evaluate(t), kin.evaluate(t + h), kin.evaluate(t - h)
        for key in m0.q:
            fd1 = (mp.q[key] - mm.q[key]) / (2 * h)
            fd2 = (mp.qd[key] - mm.qd[key]) / (2 * h)
            scale = 2 * math.pi * kin.frequency_hz
            assert m0.qd[key] == pytest.approx(fd1, abs=1e-6 * scale)
            assert m0.qdd[key] == pytest.approx(fd2, abs=1e-6 * scale**2)


def test_periodic_and_symmetric():
    kin = _higher_order()
    a, b = kin.evaluate(0.013), kin.evaluate(0.013 + kin.period)
    for key in a.q:
        assert a.q[key] == pytest.approx(b.q[key], abs=1e-12)
        side, joint = key
        assert a.q[key] == a.q[("right", joint)]


def test_trim_parameters_replaceable():
    kin = kinematics_preset(2.0, R2).with_trim(frequency_hz=30.0, phi_mean_deg=-3.0,
                                               alpha_mean_deg=80.0)
    assert (kin.frequency_hz, kin.phi_mean_deg, kin.alpha_mean_deg) == pytest.approx(
        (30.0, -3.0, 80.0))
    m = kin.evaluate(0.0)
    # at t = 0 the sweep is at its rear extreme: mean - amplitude/2
    assert math.degrees(m.q[("left", "sweep")]) == pytest.approx(-3.0 - 108.0 / 2, abs=1e-9)


@pytest.mark.parametrize("speed", [0.0, 1.0, 2.0, 3.0, 4.0])
def test_presets_reproduce_tagged_inputs(speed):
    table, prov, _ = _load_table()
    k = int(speed)
    kin = kinematics_preset(speed, R2)
    assert kin.frequency_hz == table["frequency_hz"][k]
    assert kin.phi_mean_deg == pytest.approx(table["phi_mean_deg"][k])
    assert kin.alpha_mean_deg == pytest.approx(table["alpha_mean_deg"][k])
    assert kin.stroke_plane_deg == pytest.approx(table["stroke_plane_deg"][k])
    assert kin.body_angle_deg == pytest.approx(table["body_angle_deg"][k])
    assert math.degrees(kin.sweep_amplitude) == pytest.approx(table["sweep_amplitude_deg"][k],
                                                              rel=1e-4)
    assert all(p.startswith(("source:", "assumed:", "computed:")) for p in kin.provenance.values())
    # Mid-downstroke incidence at r2 is the tabulated one.
    m = kin.evaluate(kin.period / 4)
    alpha = m.q[("left", "rotation")]
    expected = mid_downstroke_rotation(
        math.radians(table["mid_downstroke_incidence_deg"][k]), speed, kin.stroke_plane_angle,
        R2, m.qd[("left", "sweep")], m.qd[("left", "deviation")], kin.left.sweep.mean)
    assert alpha == pytest.approx(expected, abs=1e-12)


def test_incidence_in_hover_is_rotation_angle():
    # no flight speed, no deviation: the incidence is the rotation angle itself
    assert mid_downstroke_rotation(0.6, 0.0, 0.3, R2, 100.0, 0.0, 0.0) == pytest.approx(0.6)


def test_bad_kinematics():
    with pytest.raises(ParameterError, match="speed"):
        kinematics_preset(5.0, R2)
    with pytest.raises(ParameterError, match="speed"):
        kinematics_preset(-1.0, R2)
    with pytest.raises(ParameterError, match="frequency_hz"):
        kinematics_preset(1.0, R2).with_trim(frequency_hz=-3.0)
    with pytest.raises(ParameterError, match="sweep"):
        kinematics_preset(1.0, R2).with_trim(phi_mean_deg=150.0)
    with pytest.raises(ParameterError, match="finite"):
        FourierSeries(float("nan"))


def test_dict_round_trip():
    kin = _higher_order()
    assert WingKinematics.from_dict(kin.to_dict()) == kin


def test_a_float_time_gives_the_values_of_an_array_of_times():
    """A scalar time (a time step's stage) is evaluated by math's cos and sin, an array of times
    by numpy's: the same numbers, to the bit (kinematics/wing.py, FourierSeries.evaluate)."""
    kin = _higher_order()
    times = np.linspace(0.0, 2 * kin.period, 97)
    at_once = kin.evaluate(times)
    for k, t in enumerate(times):
        one = kin.evaluate(float(t))
        for key in one.q:
            for a, b in ((one.q, at_once.q), (one.qd, at_once.qd), (one.qdd, at_once.qdd)):
                assert np.float64(a[key]) == np.broadcast_to(b[key], times.shape)[k]
