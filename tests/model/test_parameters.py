"""Parameter file: provenance on every number, validation naming the field."""

import re
from pathlib import Path

import numpy as np
import pytest

from insectdyn.errors import ParameterError
from insectdyn.model import WingPlanform, load_parameters
from insectdyn.model.parameters import DEFAULT_PARAMETERS

DEFAULT_TEXT = (Path(__file__).parents[2] / "insectdyn" / "data" / DEFAULT_PARAMETERS).read_text()


def write(tmp_path, text):
    p = tmp_path / "p.toml"
    p.write_text(text)
    return p


def test_every_number_has_provenance():
    params = load_parameters()
    for name, prov in params.provenance.items():
        assert (prov.source is None) != (prov.assumed is None), name
    assumed = params.assumptions()
    assert "body.length_m" in assumed and "mass.total_kg" not in assumed


def test_body_mass_is_total_minus_wings():
    p = load_parameters()
    assert p.body.mass == pytest.approx(1.648e-3 - 2 * 47e-6, rel=1e-12)


def test_planform_scaled_to_stated_area():
    p = load_parameters()
    pf = WingPlanform.from_parameters(p.wing)
    assert pf.area == pytest.approx(p.wing.length * p.wing.mean_chord, rel=1e-12)
    # shape kept: chords scaled by one factor
    raw_c = (p.wing.planform_x_le_over_R - p.wing.planform_x_te_over_R) * p.wing.length
    k = pf.chord / np.where(raw_c > 0, raw_c, np.nan)
    assert np.nanstd(k) / np.nanmean(k) < 1e-12


def test_wing_inertia_against_reference():
    """Flapping inertia from planform + mass distribution vs Berman & Wang's 0.184 g cm^2.

    The density exponent is a one-parameter assumption chosen for this match (provenance
    says so); the test guards the stated 1.5 % agreement."""
    p = load_parameters()
    pf = WingPlanform.from_parameters(p.wing)
    mp = pf.mass_properties(p.wing.mass, p.wing.mass_density_exponent)
    I_flap = mp.inertia_about(np.zeros(3))[2, 2]
    assert I_flap == pytest.approx(p.wing.flapping_inertia_reference, rel=0.015)
    uniform = pf.mass_properties(p.wing.mass, 0.0).inertia_about(np.zeros(3))[2, 2]
    assert uniform / p.wing.flapping_inertia_reference == pytest.approx(1.87, abs=0.01)


def test_rectangle_plate_mass_properties_analytic():
    """Uniform rectangle [0,c]x[0,b]: I_zz about a corner = m (b^2 + c^2) / 3."""
    b, c, m = 0.05, 0.02, 1e-4
    y = np.array([0.0, b])
    pf = WingPlanform(y=y, x_le=np.array([c, c]), x_te=np.zeros(2))
    mp = pf.mass_properties(m, 0.0)
    assert mp.com == pytest.approx([c / 2, b / 2, 0], rel=1e-9)
    assert mp.inertia_about(np.zeros(3))[2, 2] == pytest.approx(m * (b**2 + c**2) / 3, rel=1e-9)


def test_body_inertia_of_cylinder_analytic():
    """A cylinder profile integrates to m r^2/2 and m (3 r^2 + L^2)/12."""
    from insectdyn.model.geometry import BodyShape

    L, r, m = 0.05, 0.005, 1e-3
    shape = BodyShape(x=np.array([0.0, L]), r=np.array([r, r]))
    mp = shape.mass_properties(m)
    assert mp.inertia[0, 0] == pytest.approx(m * r**2 / 2, rel=1e-9)
    assert mp.inertia[1, 1] == pytest.approx(m * (3 * r**2 + L**2) / 12, rel=1e-9)
    assert mp.com[0] == pytest.approx(L / 2, rel=1e-12)


@pytest.mark.parametrize(
    ("pattern", "replacement", "field"),
    [
        (r"total_kg = \{ value = 1.648e-3", "total_kg = { value = -1.648e-3", "mass.total_kg"),
        (r"wing_kg = \{ value = 47e-6", "wing_kg = { value = nan", "mass.wing_kg"),
        (r"length_m = \{ value = 48e-3, assumed", "length_mm = { value = 48e-3, assumed",
         "body.length_m"),
        (r'gravity_m_s2 = \{ value = 9.81, source = "standard gravity" \}',
         "gravity_m_s2 = { value = 9.81 }", "environment.gravity_m_s2"),
        (r"hinge_x_from_nose_over_L = \{ value = 0.30", "hinge_x_from_nose_over_L = { value = 1.3",
         "body.hinge_x_from_nose_over_L"),
    ],
)
def test_bad_parameter_files_name_the_field(tmp_path, pattern, replacement, field):
    text, n = re.subn(pattern, replacement, DEFAULT_TEXT, count=1)
    assert n == 1
    with pytest.raises(ParameterError, match=re.escape(field)):
        load_parameters(write(tmp_path, text))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        load_parameters(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="invalid TOML"):
        load_parameters(write(tmp_path, "[mass\n"))
