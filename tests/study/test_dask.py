"""Scale-out (issue 13, item 5): the study on a Dask LocalCluster of 2 worker processes gives
the serial run's results.json byte for byte (and a body task its serial result to round-off,
although the workers run with one BLAS thread), a task whose derivative and Floquet runs are
Dask tasks of their own its numbers byte for byte; without Dask, --workers says how to install
it."""

import json
import math
import sys

import pytest

from insectdyn.cli import main
from insectdyn.errors import ParameterError
from insectdyn.study.inputs_report import run_sensitivity
from insectdyn.study.tasks import StudyTask, run_task

from .conftest import SPEEDS


def test_dask_two_workers_equal_serial(qs_reference, tmp_path, hawkmoth):
    pytest.importorskip("distributed")
    from insectdyn.study import reproduce
    from insectdyn.study.executor import DaskExecutor

    stages = []

    class Recording(reproduce.StudyProgress):
        def stage(self, key, stage):
            stages.append((key, stage))
            super().stage(key, stage)

    executor = DaskExecutor(workers=2)
    try:
        assert len(executor.client.scheduler_info()["workers"]) == 2
        envs = executor.client.run(lambda: __import__("os").environ.get("NUMBA_NUM_THREADS"))
        assert set(envs.values()) == {"1"}
        reproduce.StudyProgress, real = Recording, reproduce.StudyProgress
        try:
            summary = reproduce.run_study(hawkmoth, tmp_path / "qs", "qs",
                                          speeds=[float(s) for s in SPEEDS], progress=False,
                                          executor=executor)
        finally:
            reproduce.StudyProgress = real
        body_task = StudyTask("qs+body", 1.0)
        [(_, on_worker)] = list(executor.run(hawkmoth, [body_task], lambda key, stage: None))
        pair, starts = _starts_case()
        started = dict(executor.run(hawkmoth, pair, lambda key, stage: None, _echo_start,
                                    starts))
        with pytest.raises(ValueError, match="qs_1.00, which is not in the batch"):
            list(executor.run(hawkmoth, pair[1:], lambda key, stage: None, _echo_start, starts))
        # a batch with UVLM tasks: their kernels compiled once, on a worker, ahead of them
        # (kernel_warmups); the warm-up is not one of the batch's results. The 2 m/s task,
        # which continues from the 1 m/s one only where its own trim fails, runs at once and
        # reads that one's result on the worker when it asks for it (ParentResult)
        low, high = reproduce.study_tasks("uvlm", [1.0, 2.0], quick=True)
        warm = []
        got = dict(executor.run(hawkmoth, [high, low], lambda key, stage: warm.append(stage),
                                _call_start, {high: low}))
        assert got == {low: {"key": low.key, "start": None, "lazy": False},
                       high: {"key": high.key, "start": low.key, "lazy": True}}
        assert "compiling the uvlm kernels (numba, once for all workers)" in warm
        # the sensitivity units (another work function) on the workers: the serial numbers
        tasks = reproduce.study_tasks("qs", [0.0, 1.0])
        results = summary["tasks"][:2]
        units = run_sensitivity(hawkmoth, tmp_path / "dask_sens", tasks, results, False,
                                executor)
        # a task's 12 stability runs and 8 Floquet wingbeats as Dask tasks of their own
        # (--columns on; auto leaves them in the task with 2 workers): the task's numbers
        assert executor.columns is False
        one = reproduce.study_tasks("uvlm", [1.0], quick=True)[0]
        [(_, alone)] = list(executor.run(hawkmoth, [one], lambda key, stage: None))
        executor.columns, fanned_stages = True, []
        [(_, fanned)] = list(executor.run(hawkmoth, [one],
                                          lambda key, stage: fanned_stages.append(stage)))
        # a run that fails raises its error in the task, as it would there (no hang)
        [(_, failed)] = list(executor.run(hawkmoth, [StudyTask("qs", 0.0)],
                                          lambda key, stage: None, _fan_out_failing))
    finally:
        executor.close()
    assert failed == {"values": None, "error": "run at 2 failed"}
    assert json.dumps(fanned, sort_keys=True) == json.dumps(alone, sort_keys=True)
    assert alone["trim"]["converged"] and "floquet" in alone
    assert {"stability columns: 12 runs at once",
            "Floquet columns: 8 wingbeats at once"} <= set(fanned_stages)
    # the body task's numbers to 1e-12 of the largest of their section (e.g. stability6):
    # the lateral-longitudinal cross derivatives, zero by symmetry, are round-off (1e-23 N s
    # and below) with other bits in another process (seen: X_p 1.2e-38 there, 8.1e-39 here)
    here, there = _leaves(run_task(hawkmoth, body_task), ""), _leaves(on_worker, "")
    assert there.keys() == here.keys()
    size: dict[str, float] = {}
    for path, value in here.items():
        if isinstance(value, float) and math.isfinite(value):
            group = path.split("/")[1]
            size[group] = max(size.get(group, 0.0), abs(value))
    for path, value in there.items():
        if isinstance(value, float) and math.isfinite(value):
            scale = 1e-12 * size[path.split("/")[1]]
            assert value == pytest.approx(here[path], rel=1e-12, abs=scale), path
        else:
            assert value == here[path], path
    assert {t.key: r["start"] for t, r in started.items()} == {
        "qs_1.00": None, "qs+body_1.00": "qs_1.00", "qs+body_2.00": "stored"}
    serial = run_sensitivity(hawkmoth, tmp_path / "serial_sens", tasks, results, False)
    assert json.dumps(units) == json.dumps(serial) and len(units[1]["rows"]) > 0
    assert summary["run"] == {"tasks": 3, "reused": 0, "computed": 3}
    assert ((tmp_path / "qs" / "results.json").read_bytes()
            == (qs_reference / "results.json").read_bytes())
    # the workers' stages reached the client's bar
    assert any(stage.startswith("trim periodic: ") and "residual" in stage
               for _, stage in stages)


def test_kernel_warmups_one_per_numba_model_and_options():
    """The warm-ups of a batch: one task per (model without a CasADi form, options), none for
    the wings a with-body model starts from (its wingbeat compiles their kernels too)."""
    from insectdyn.study.reproduce import study_tasks
    from insectdyn.study.tasks import kernel_warmups

    tasks = [t for a in ("qs", "qs+body", "uvlm", "uvlm+body") for t in study_tasks(a, SPEEDS)]
    assert [t.key for t in kernel_warmups(tasks)] == [f"uvlm+body_{float(SPEEDS[0]):.2f}"]
    quick = [t for a in ("uvlm", "uvlm+body") for t in study_tasks(a, SPEEDS, quick=True)]
    assert [t.key for t in kernel_warmups(quick)] == [f"uvlm+body_{float(SPEEDS[0]):.2f}_quick"]
    wings = study_tasks("uvlm", SPEEDS) + study_tasks("uvlm", SPEEDS, quick=True)
    assert [(t.aero, t.resolution) for t in kernel_warmups(wings)] == [
        ("uvlm", "default"), ("uvlm", "quick")]
    assert kernel_warmups(study_tasks("qs", SPEEDS)) == []


def _leaves(x, path: str) -> dict:
    """The leaves of a JSON-like result by path."""
    if isinstance(x, dict):
        return {k: v for key, item in x.items() for k, v in _leaves(item, f"{path}/{key}").items()}
    if isinstance(x, list):
        return {k: v for i, item in enumerate(x) for k, v in _leaves(item, f"{path}[{i}]").items()}
    return {path: x}


def _starts_case():
    """Three tasks and their starts: one from a task of the batch, one from a stored result."""
    parent, child, other = StudyTask("qs", 1.0), StudyTask("qs+body", 1.0), StudyTask(
        "qs+body", 2.0)
    return [parent, child, other], {child: parent, other: {"key": "stored"}}


def _echo_start(model, task, progress, start=None):
    """A work function that says what it started from (cloudpickle sends it by value)."""
    return {"key": task.key, "start": None if start is None else start["key"]}


def _fan_out_failing(model, task, progress, start=None):
    """A work function whose runs (executor.DaskRuns) fail at one point."""
    from insectdyn.errors import ConvergenceError
    from insectdyn.study.executor import DaskRuns

    try:
        return {"values": DaskRuns()(_fails_at_two, [1.0, 2.0, 3.0]), "error": None}
    except ConvergenceError as exc:
        return {"values": None, "error": str(exc)}


def _fails_at_two(x):
    from insectdyn.errors import ConvergenceError

    if x == 2.0:
        raise ConvergenceError("run at 2 failed")
    return x


def _call_start(model, task, progress, start=None):
    """A work function that reads its start (calling it where it is a ParentResult)."""
    got = start() if callable(start) else start
    return {"key": task.key, "start": None if got is None else got["key"],
            "lazy": callable(start)}


def test_a_child_submitted_late_runs_before_the_lower_priorities_queued(hawkmoth):
    """On one worker, a child submitted when its parent finishes runs right after the task
    the freed worker took meanwhile, before the tasks of lower priority: the workers hold no
    queue of their own (executor.WORKER_SATURATION). With Dask's default saturation (1.1, a
    second task held on the worker) it ran one task later (tried), and in make reproduce a
    long task's neighbour in a worker's queue waited out the whole long task."""
    pytest.importorskip("distributed")
    from insectdyn.study.executor import DaskExecutor

    parent, child = StudyTask("qs", 1.0), StudyTask("qs+body", 1.0)
    low = [StudyTask("qs", s) for s in (2.0, 3.0, 4.0)]
    executor = DaskExecutor(workers=1)
    try:
        saturation = executor.client.run_on_scheduler(
            lambda dask_scheduler: dask_scheduler.WORKER_SATURATION)
        got = dict(executor.run(hawkmoth, [parent, child, *low], lambda key, stage: None,
                                _timed, {child: parent}))
    finally:
        executor.close()
    assert saturation == 1.0
    order = [t.key for t, _ in sorted(got.items(), key=lambda item: item[1]["t0"])]
    assert order == ["qs_1.00", "qs_2.00", "qs+body_1.00", "qs_3.00", "qs_4.00"]


def _timed(model, task, progress, start=None):
    """A work function that takes 0.5 s (the parent 0.1 s) and says when it started."""
    import time

    t0 = time.time()
    time.sleep(0.1 if task.key == "qs_1.00" else 0.5)
    return {"key": task.key, "t0": t0}


def test_serial_executor_passes_each_task_its_start(hawkmoth):
    """A task that starts from a task of the batch gets that task's result, one that starts
    from a stored result gets it (the Dask executor likewise, in the test above)."""
    from insectdyn.study.executor import SerialExecutor

    tasks, starts = _starts_case()
    got = dict(SerialExecutor().run(hawkmoth, tasks, lambda key, stage: None, _echo_start,
                                    starts))
    assert {t.key: r["start"] for t, r in got.items()} == {
        "qs_1.00": None, "qs+body_1.00": "qs_1.00", "qs+body_2.00": "stored"}


def test_workers_without_dask_say_how_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    assert main(["reproduce", "--workers", "2", "--aero", "qs", "--speeds", "0",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install insectdyn[dask]" in err[0]


def test_workers_auto_is_one_per_core_with_dask_else_serial(monkeypatch):
    """``--workers auto`` (make reproduce): a LocalCluster of one worker per core where Dask is
    installed and there is more than one core; this process otherwise (no cluster started
    here: the constructor is replaced)."""
    from insectdyn.study import executor as ex

    made = []
    monkeypatch.setattr(ex, "DaskExecutor", lambda w, s, c: made.append((w, s, c)) or "dask")
    monkeypatch.setattr(ex, "available_cores", lambda: 2)
    monkeypatch.setattr(ex, "has_dask", lambda: True)
    assert ex.make_executor("auto") == "dask" and made == [(2, None, None)]
    assert ex.make_executor(2, None, "on") == "dask" and made[-1] == (2, None, True)
    with pytest.raises(ParameterError, match="--columns: 'sometimes'; allowed: auto, on, off"):
        ex.make_executor(2, None, "sometimes")
    # --columns auto: a task's runs as Dask tasks on an existing cluster (it may still be
    # scaling up) or from 3 local workers; with 2 the study's batch keeps both busy
    assert ex.columns_by_default("tcp://host:8786", 0) and ex.columns_by_default(None, 3)
    assert not ex.columns_by_default(None, 2)
    monkeypatch.setattr(ex, "has_dask", lambda: False)
    assert isinstance(ex.make_executor("auto"), ex.SerialExecutor)
    monkeypatch.setattr(ex, "has_dask", lambda: True)
    monkeypatch.setattr(ex, "available_cores", lambda: 1)
    assert isinstance(ex.make_executor("auto"), ex.SerialExecutor)
    assert isinstance(ex.make_executor(0), ex.SerialExecutor)
    assert ex.make_executor("auto", "tcp://host:8786") == "dask"
    assert made[-1] == (None, "tcp://host:8786", None)
    with pytest.raises(ParameterError, match="workers"):
        ex.make_executor(-1)


def test_cli_workers_takes_a_count_or_auto(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--workers", "many"])
    assert exc.value.code == 2
    assert "a worker count or auto" in capsys.readouterr().err

