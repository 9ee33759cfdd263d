"""Sensitivity of the trim to the assumed inputs (insectdyn.trim_sensitivity) and the
calibrated preset (insectdyn.flight.calibrate).

The implicit derivatives dz/dθ = −G_z⁻¹ G_θ of the quasi-steady periodic trim are checked
against central differences of full re-trims (tolerance 1e-5 relative); the calibration
against a synthetic target made by trimming known perturbed inputs.
"""

import json
import tomllib

import numpy as np
import pytest

from insectdyn import trim_sensitivity
from insectdyn.cli import main
from insectdyn.errors import ParameterError
from insectdyn.flight.calibrate import (
    _trim_at,
    fit_broyden,
    fit_speed,
    paper_targets,
    qs_jacobian,
)
from insectdyn.flight.sensitivity import _base_value, _Setting, _values, retrim
from insectdyn.flight.trim import trim
from insectdyn.kinematics.presets import default_preset_path, kinematics_preset, preset_names
from insectdyn.model import load_model

RETRIM_STEP = {"deg": 0.01, "L": 1e-4}


@pytest.fixture(scope="module")
def model():
    return load_model()


def _check_against_retrims(model, speed, inputs):
    tr = trim(model, speed, aero="qs", tol=1e-13)
    sens = trim_sensitivity(model, tr, inputs=inputs)
    st = _Setting(model, "qs", speed, "default", {}, tr.n_steps)
    for row in sens.rows:
        name, scale = row.name, 1.0
        if name == "sweep_trend_deg_per_m_s":  # Φ = Φ(u) + k u: re-trims at Φ(u) ± u h
            name, scale = "sweep_amplitude_deg", speed
            if speed == 0.0:
                assert np.all(row.derivative == 0.0)
                continue
        h = RETRIM_STEP["L" if row.unit == "L" else "deg"]
        v = _base_value(st, name)
        fd = scale * (_values(retrim(st, tr, name, v + h))
                      - _values(retrim(st, tr, name, v - h))) / (2 * h)
        # relative to the largest of the three derivatives
        err = np.max(np.abs(row.derivative - fd)) / np.max(np.abs(fd))
        assert err < 1e-5, (row.name, row.derivative, fd, err)


def test_implicit_sensitivity_equals_retrim_differences(model):
    _check_against_retrims(model, 1.0, ("body_angle_deg",))


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.0, 3.0])
def test_implicit_sensitivity_every_input(model, speed):
    _check_against_retrims(model, speed, (
        "body_angle_deg", "stroke_plane_deg", "sweep_amplitude_deg", "sweep_trend_deg_per_m_s",
        "deviation_amplitude_deg", "mid_downstroke_incidence_deg",
        "hinge_x_from_nose_over_L", "hinge_z_over_L"))


def test_sensitivity_cli_json(model, capsys):
    assert main(["sensitivity", "--speed", "1", "--aero", "qs", "--inputs", "body_angle_deg",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    tr = trim(model, 1.0, aero="qs")
    lib = trim_sensitivity(model, tr, inputs=("body_angle_deg",)).row("body_angle_deg")
    np.testing.assert_allclose(out["rows"][0]["d_phi_mean_deg"], lib.d_phi_mean_deg, rtol=1e-9)


@pytest.mark.slow
def test_synthetic_calibration_recovers_perturbation(model):
    perturbed = {"body_angle_deg": 30.0 + 2.0, "stroke_plane_deg": 25.0 - 3.0,
                 "sweep_amplitude_deg": 112.0 + 4.0}
    tr = _trim_at(model, 1.0, "qs", "default", perturbed, None)
    fit = fit_speed(model, 1.0, "qs", target=(tr.frequency_hz, tr.phi_mean_deg,
                                              tr.alpha_mean_deg))
    for name, value in perturbed.items():
        assert abs(fit.inputs[name] - value) < 1e-6, (name, fit.inputs[name], value)
    assert fit.reproduces and not fit.at_bound


def test_broyden_calibration_recovers_perturbation_from_wrong_jacobian(model):
    """The UVLM's fit (fit_broyden: one trim per iterate, Broyden-updated Jacobian) run on the
    qs model from a deliberately wrong initial Jacobian (the exact one with its columns scaled
    by 1.6, 0.5, 1.3) recovers a known perturbation of chi, beta, Phi at 1 m/s to 1e-6."""
    default = {"body_angle_deg": 30.0, "stroke_plane_deg": 25.0, "sweep_amplitude_deg": 112.0}
    perturbed = {"body_angle_deg": 32.0, "stroke_plane_deg": 22.0, "sweep_amplitude_deg": 116.0}
    tr = _trim_at(model, 1.0, "qs", "default", perturbed, None)
    wrong = qs_jacobian(model, 1.0, tuple(default), default) * np.array([1.6, 0.5, 1.3])
    fit = fit_broyden(model, 1.0, "qs", target=(tr.frequency_hz, tr.phi_mean_deg,
                                                tr.alpha_mean_deg), jacobian=wrong,
                      tol=(1e-9, 1e-9, 1e-9), xtol=1e-12, max_trims=30)
    for name, value in perturbed.items():
        assert abs(fit.inputs[name] - value) < 1e-6, (name, fit.inputs[name], value)
    assert fit.default == default and fit.reproduces and not fit.at_bound


def test_calibrated_qs_preset_reproduces_targets_where_inside(model):
    """Where the committed calibrated-qs section says the fit reproduces the paper, a trim
    with it is within 0.05 Hz and 0.1 deg of Table 1; where it says not, it is not."""
    assert "calibrated-qs" in preset_names()
    section = tomllib.loads(default_preset_path().read_text())["calibrated-qs"]
    assert "fitted to the paper's Table 1" in section["provenance"]
    r2 = model.geometry.planform.r2
    for speed, ok in zip([0.0, 1.0, 2.0, 3.0, 4.0], section["reproduces_paper"], strict=True):
        tr = trim(model, speed, aero="qs", kinematics=kinematics_preset(speed, r2,
                                                                          "calibrated-qs"))
        d = np.array([tr.frequency_hz, tr.phi_mean_deg, tr.alpha_mean_deg]) - \
            paper_targets(speed)
        within = abs(d[0]) <= 0.05 and abs(d[1]) <= 0.1 and abs(d[2]) <= 0.1
        assert within == ok, (speed, d)
        np.testing.assert_allclose(d, [section["fit_residual"][k][speed_index(speed)] for k in
                                       ("f_hz", "phi_mean_deg", "alpha_mean_deg")], atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.0, 1.0, 2.0, 3.0])
def test_calibrated_uvlm_preset_reproduces_stored_fit(model, speed):
    """A UVLM trim (from the qs start, not the fit's warm-start chain) with the committed
    calibrated-uvlm inputs gives the stored trim-minus-paper residual and reproduces_paper
    flag (1e-4: the UVLM trims stop at 1e-7 on their scaled equations); speeds the fit did
    not reach (residual nan) are skipped."""
    section = tomllib.loads(default_preset_path().read_text())["calibrated-uvlm"]
    i = speed_index(speed)
    stored = [section["fit_residual"][k][i] for k in ("f_hz", "phi_mean_deg", "alpha_mean_deg")]
    if np.isnan(stored).any():
        pytest.skip(f"no UVLM fit at {speed:g} m/s")
    tr = trim(model, speed, aero="uvlm", kinematics=kinematics_preset(
        speed, model.geometry.planform.r2, "calibrated-uvlm"))
    assert tr.converged, (speed, tr.residual)
    d = np.array([tr.frequency_hz, tr.phi_mean_deg, tr.alpha_mean_deg]) - paper_targets(speed)
    np.testing.assert_allclose(d, stored, atol=1e-4)
    assert (abs(d[0]) <= 0.05 and abs(d[1]) <= 0.1 and abs(d[2]) <= 0.1) == \
        section["reproduces_paper"][i]


def speed_index(speed):
    return int(round(speed))


def test_reach_toward_is_the_derivative_times_the_way_to_the_edge():
    """Analytic: an input alone at the edge of its range moves the output by dy/dθ (e − θ) to
    first order; the reach is the larger move toward the target (None without a range)."""
    from insectdyn.flight.sensitivity import SensitivityResult, SensitivityRow

    rows = [SensitivityRow("a", 10.0, "deg", (5.0, 20.0), 0.1, 0.5, -0.2, "test"),
            SensitivityRow("b", 0.3, "L", (0.2, 0.4), 1.0, -10.0, 3.0, "test"),
            SensitivityRow("k", 0.0, "deg/(m/s)", None, 0.0, 1.0, 0.0, "test")]
    sens = SensitivityResult(1.0, "qs", (25.0, -16.0, 90.0), rows)
    up = sens.reach_toward(-5.0)  # φ̄ must rise: a to 20 (+5), b to 0.2 (+1)
    assert up == {"a": pytest.approx(5.0, abs=1e-12), "b": pytest.approx(1.0, abs=1e-12),
                  "k": None}
    down = sens.reach_toward(-30.0)  # φ̄ must fall: a to 5 (−2.5), b to 0.4 (−1)
    assert down["a"] == pytest.approx(2.5, abs=1e-12)
    assert down["b"] == pytest.approx(1.0, abs=1e-12)
    f = sens.reach_toward(26.0, "frequency_hz")  # f must rise: a to 20 (+1), b to 0.4 (+0.1)
    assert f["a"] == pytest.approx(1.0, abs=1e-12) and f["b"] == pytest.approx(0.1, abs=1e-12)
    with pytest.raises(ParameterError, match="output"):
        sens.reach_toward(0.0, "phi")
