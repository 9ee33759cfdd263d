"""The study command: outputs, resume, CLI errors."""

import json

import pytest

from insectdyn.cli import main


def test_reproduce_writes_results_and_resumes(tmp_path, capsys):
    root = tmp_path / "res"
    out = root / "qs"
    assert main(["reproduce", "--out", str(root), "--aero", "qs", "--speeds", "0", "4",
                 "--quiet", "--no-inputs"]) == 0
    for name in ("table1.md", "table1.csv", "table2.md", "fig3_eigenvalues.png",
                 "table1_trim.png", "wingbeat_forces.png", "results.json"):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text())
    assert [r["u_e"] for r in data["rows"]] == [0.0, 4.0]
    # resume: a finished task is read back, not recomputed
    task = out / "tasks" / "qs_0.00.json"
    marker = json.loads(task.read_text())
    marker["result"]["trim"]["frequency_hz"] = 99.0
    task.write_text(json.dumps(marker))
    assert main(["reproduce", "--out", str(root), "--aero", "qs", "--speeds", "0",
                 "--quiet", "--no-inputs"]) == 0
    assert json.loads((out / "results.json").read_text())["rows"][0]["f_hz"] == 99.0


@pytest.mark.parametrize("argv, text", [
    (["trim", "--speed", "-1"], "speed"),
    (["trim", "--aero", "cfd"], "aero"),
    (["reproduce", "--speeds", "7"], "speeds"),
    (["reproduce", "--aero", "cfd"], "aero"),
    (["info", "--params", "/nonexistent.toml"], "not found"),
])
def test_cli_bad_input_one_line(argv, text, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0] and "Traceback" not in err[0]


def test_cli_trim_json(capsys):
    assert main(["trim", "--speed", "2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["converged"] and d["residual"] < 1e-8


@pytest.mark.slow
def test_reproduce_uvlm_one_speed(tmp_path):
    """The UVLM study at one speed: averaged trim converges, stability by differences."""
    root = tmp_path / "res"
    assert main(["reproduce", "--out", str(root), "--aero", "uvlm", "--speeds", "2",
                 "--quiet"]) == 0
    data = json.loads((root / "uvlm" / "results.json").read_text())
    assert data["rows"][0]["converged"]
    assert "stability" in data["tasks"][0]
    assert (root / "uvlm" / "fig2_wake_pressure.png").is_file()


def test_table2_says_why_there_is_no_4_m_s_column(tmp_path):
    """Without a trim at 4 m/s Table 2 keeps the paper's columns and names the failure."""
    from insectdyn.study.reproduce import _write_table2

    failed = [{"speed": 4.0, "error": "periodic trim did not converge (residual 0.0016)"}]
    out = _write_table2(failed, tmp_path, "UVLM")
    text = (tmp_path / "table2.md").read_text()
    assert "no trimmed flight at 4.0 m/s (periodic trim did not converge" in text
    assert "| mode (paper) |" in text and "| mode (ours) |" not in text
    assert out["ours"] == []


def test_a_failing_solver_is_recorded_and_the_study_goes_on(tmp_path, monkeypatch, hawkmoth):
    """A trim that diverges (ConvergenceError) at one speed becomes that task's error; the
    other speeds are studied, the tables say why the row is empty, and a resumed run reads the
    failed task from disk instead of retrying it."""
    from insectdyn.errors import ConvergenceError
    from insectdyn.study import reproduce, tasks

    real_trim = tasks.trim

    def trim_failing_at_1(model, speed, **kw):
        if speed == 1.0:
            raise ConvergenceError("trim at 1 m/s (periodic, qs) diverged: f = -4.47 Hz")
        return real_trim(model, speed, **kw)

    monkeypatch.setattr(tasks, "trim", trim_failing_at_1)
    summary = reproduce.run_study(hawkmoth, tmp_path, "qs", speeds=[0.0, 1.0], progress=False)
    rows = {r["u_e"]: r for r in summary["rows"]}
    assert rows[0.0]["converged"] and not rows[1.0]["converged"]
    assert "diverged: f = -4.47 Hz" in rows[1.0]["note"]
    assert "| 1.0 | – |" in (tmp_path / "table1.md").read_text()
    monkeypatch.setattr(tasks, "trim", real_trim)  # a resume must not retry the task
    again = reproduce.run_study(hawkmoth, tmp_path, "qs", speeds=[1.0], progress=False)
    assert "diverged" in again["rows"][0]["note"]


def test_paper_study_sends_every_unfinished_task_in_one_batch(tmp_path, hawkmoth):
    """run_paper_study hands the executor one batch: every model's tasks and the calibrated
    preset's, the longest first (no CasADi form before CasADi, with body before without, faster
    speeds first), so that the workers stay busy across models; then the sensitivity units.
    A rerun sends nothing (everything stored)."""
    from insectdyn.study import reproduce
    from insectdyn.study.executor import SerialExecutor
    from insectdyn.study.tasks import run_task

    class Recording(SerialExecutor):
        def __init__(self):
            self.batches = []

        def run(self, model, tasks, stage, work=run_task, starts=None):
            self.batches.append([t.key for t in tasks])
            yield from super().run(model, tasks, stage, work, starts)

    ex = Recording()
    reproduce.run_paper_study(hawkmoth, tmp_path, ["qs", "qs+body"], [1.0, 2.0], quick=True,
                              progress=False, executor=ex)
    first, sensitivity = ex.batches
    assert first == ["qs+body_2.00_quick", "qs+body_calibrated-qs_2.00_quick",
                     "qs+body_1.00_quick", "qs+body_calibrated-qs_1.00_quick",
                     "qs_2.00_quick", "qs_calibrated-qs_2.00_quick",
                     "qs_1.00_quick", "qs_calibrated-qs_1.00_quick"]
    assert sensitivity == ["qs_1.00_quick", "qs_2.00_quick"]
    for folder in ("quick/qs", "quick/qs+body", "quick/calibrated/qs"):
        run = json.loads((tmp_path / folder / "run.json").read_text())
        assert run == {"tasks": 2, "reused": 0, "computed": 2}, folder
    ex.batches.clear()
    reproduce.run_paper_study(hawkmoth, tmp_path, ["qs", "qs+body"], [1.0, 2.0], quick=True,
                              progress=False, executor=ex)
    assert ex.batches == [[], []]


def test_on_dask_the_sensitivity_runs_while_the_reports_are_drawn(tmp_path, hawkmoth,
                                                                   monkeypatch):
    """With a Dask executor run_paper_study hands the sensitivity batch to the workers from a
    second thread while this process draws the models' reports (they had run one after the
    other); the report is the same, byte for byte, as the serial run's."""
    import threading

    from insectdyn.study import reproduce
    from insectdyn.study.executor import DaskExecutor, SerialExecutor
    from insectdyn.study.tasks import run_task

    events, drawing = [], threading.Event()

    class InProcessDask(DaskExecutor):  # the Dask path of run_paper_study, tasks run here
        def __init__(self):
            pass

        def run(self, model, tasks, stage, work=run_task, starts=None):
            main = threading.current_thread() is threading.main_thread()
            # off the main thread, the batch waits until a report is being drawn: the two
            # overlap (a study that ran them in turn would time out here)
            events.append(("batch", main, [t.key for t in tasks],
                           None if main else drawing.wait(60)))
            yield from SerialExecutor().run(model, tasks, stage, work, starts)

    finish = reproduce._finish_study

    def drawn(model, study):
        drawing.set()
        return finish(model, study)

    monkeypatch.setattr(reproduce, "_finish_study", drawn)
    args = (["qs"], [1.0])
    dask = reproduce.run_paper_study(hawkmoth, tmp_path / "dask", *args, quick=True,
                                     progress=False, executor=InProcessDask())
    assert events == [("batch", True, ["qs_1.00_quick", "qs_calibrated-qs_1.00_quick"], None),
                      ("batch", False, ["qs_1.00_quick"], True)]
    serial = reproduce.run_paper_study(hawkmoth, tmp_path / "serial", *args, quick=True,
                                       progress=False)
    assert dask.keys() == serial.keys()
    for name in ("results.json", "report.md", "sensitivity_qs.csv"):
        assert ((tmp_path / "dask" / "quick" / name).read_bytes()
                == (tmp_path / "serial" / "quick" / name).read_bytes()), name
