"""The preset file's reader: parsed once per version of the file, shared read-only."""

from __future__ import annotations

import os

import pytest

from insectdyn.errors import ParameterError
from insectdyn.kinematics.presets import preset_names, preset_section


def _write(path, value: float, mtime_ns: int) -> None:
    path.write_text(f"[calibrated-x]\nfit_residual = {value}\n")
    os.utime(path, ns=(mtime_ns, mtime_ns))


def test_a_rewritten_preset_file_is_read_again(tmp_path):
    """``insectdyn calibrate`` rewrites the file it reads (``write_preset``): a second read in the
    same process sees the new section, not the first parse."""
    path = tmp_path / "presets.toml"
    _write(path, 1.0, 1_000_000_000)
    assert preset_section("calibrated-x", path) == {"fit_residual": 1.0}
    _write(path, 2.0, 2_000_000_000)
    assert preset_section("calibrated-x", path) == {"fit_residual": 2.0}
    assert preset_names(path) == ["default", "calibrated-x"]


def test_a_section_given_out_is_the_callers_own(tmp_path):
    path = tmp_path / "presets.toml"
    _write(path, 1.0, 1_000_000_000)
    preset_section("calibrated-x", path)["fit_residual"] = 99.0
    assert preset_section("calibrated-x", path) == {"fit_residual": 1.0}
    assert preset_section("calibrated-y", path) is None


def test_a_bad_preset_file_is_named(tmp_path):
    with pytest.raises(ParameterError, match="presets.toml: not found"):
        preset_names(tmp_path / "presets.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[calibrated-x\n")
    with pytest.raises(ParameterError, match="bad.toml: invalid TOML"):
        preset_names(bad)
