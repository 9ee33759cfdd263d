"""``insectdyn reproduce --preset``: the kinematics preset reaches every task's trim."""

import pytest

from insectdyn.errors import ConvergenceError
from insectdyn.kinematics.presets import preset_columns
from insectdyn.model import load_model
from insectdyn.study import tasks
from insectdyn.study.tasks import StudyTask, run_task


def test_task_trims_with_its_preset(monkeypatch):
    seen = {}

    def fake_trim(model, speed, aero, n_steps, kinematics, progress, method="periodic",
                  initial=None):
        seen["kin"] = kinematics
        raise ConvergenceError("stop here")  # run_task records it and returns

    monkeypatch.setattr(tasks, "trim", fake_trim)
    model = load_model()
    out = run_task(model, StudyTask("qs", 1.0, preset="calibrated-qs"))
    assert out["preset"] == "calibrated-qs" and "stop here" in out["error"]
    col = preset_columns(1.0, "calibrated-qs")
    assert seen["kin"].body_angle_deg == pytest.approx(col["body_angle_deg"], abs=1e-12)
    assert seen["kin"].stroke_plane_deg == pytest.approx(col["stroke_plane_deg"], abs=1e-12)
    run_task(model, StudyTask("qs", 1.0))
    assert seen["kin"] is None  # the default preset: trim's own default, as before


def test_default_preset_keeps_task_keys_and_specs():
    t = StudyTask("qs", 1.0)
    assert t.key == "qs_1.00" and "preset" not in t.spec()
    c = StudyTask("qs", 1.0, preset="calibrated-qs")
    assert c.key == "qs_calibrated-qs_1.00" and c.spec()["preset"] == "calibrated-qs"
