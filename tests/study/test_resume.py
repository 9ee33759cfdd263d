"""Resume and bad input (issue 13, item 6): a study killed by SIGKILL resumes to the same
results.json reusing every finished task; untrusted task files and folders are named; an
unwritable --out is one line and exit status 2."""

import json
import os
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import pytest

from insectdyn.cli import main

from .conftest import SPEEDS, reproduce

ROOT = Path(__file__).resolve().parents[2]


def _run_counts(folder: Path) -> dict:
    return json.loads((folder / "run.json").read_text())


def test_sigkill_then_rerun_gives_identical_results_and_reuses_finished_tasks(
        qs_reference, tmp_path):
    root = tmp_path / "res"
    tasks = root / "qs" / "tasks"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "insectdyn.cli", "reproduce", "--out", str(root), "--aero",
         "qs", "--speeds", *SPEEDS, "--quiet", "--no-inputs"], env=env, cwd=tmp_path,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not list(tasks.glob("*.json")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no task finished in 120 s"
            time.sleep(0.01)
        assert proc.poll() is None, "the study ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = sorted(p.name for p in tasks.glob("*.json"))
    assert 1 <= len(before) < len(SPEEDS)
    assert not (root / "qs" / "results.json").exists()

    assert reproduce(root) == 0
    counts = _run_counts(root / "qs")
    assert counts == {"tasks": len(SPEEDS), "reused": len(before),
                      "computed": len(SPEEDS) - len(before)}
    assert ((root / "qs" / "results.json").read_bytes()
            == (qs_reference / "results.json").read_bytes())
    assert not list(tasks.glob(".*.tmp"))


def test_untrusted_task_files_are_named_and_recomputed(qs_copy, qs_reference, capsys):
    """Damaged (truncated JSON), foreign (another model's manifest) and stale (another
    version's manifest) task files: one stderr line each naming the file and why; each is
    recomputed and the results equal the reference."""
    root, qs = qs_copy
    damaged, foreign, stale = (qs / "tasks" / f"qs_{s}.00.json" for s in ("0", "1", "2"))
    damaged.write_text(damaged.read_text()[:500])
    d = json.loads(foreign.read_text())
    d["manifest"]["model"] = {"name": "other insect", "sha256": "0" * 64}
    foreign.write_text(json.dumps(d))
    d = json.loads(stale.read_text())
    d["manifest"]["insectdyn"] = "0.0.1"
    stale.write_text(json.dumps(d))

    assert reproduce(root) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3
    for path, why in ((damaged, "damaged (JSONDecodeError"), (foreign, "foreign: model"),
                      (stale, "stale: insectdyn 0.0.1")):
        line = next(e for e in err if str(path) in e)
        assert why in line and "recomputing" in line
    assert _run_counts(qs) == {"tasks": 3, "reused": 0, "computed": 3}
    assert (qs / "results.json").read_bytes() == (qs_reference / "results.json").read_bytes()


def test_task_file_without_the_lateral_analysis_is_recomputed(qs_copy, qs_reference, capsys):
    """A qs task file written before the 6-dof analysis was a task's default (its spec has no
    ``lateral``, its result no ``stability6``) is named stale and recomputed with it."""
    root, qs = qs_copy
    old = qs / "tasks" / "qs_1.00.json"
    d = json.loads(old.read_text())
    d["task"].pop("lateral")
    for key in ("stability6", "floquet6"):
        d["result"].pop(key)
    old.write_text(json.dumps(d))
    assert reproduce(root) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(old) in err[0] and "stale: task" in err[0]
    assert _run_counts(qs) == {"tasks": 3, "reused": 2, "computed": 1}
    assert (qs / "results.json").read_bytes() == (qs_reference / "results.json").read_bytes()


def _foreign_params(tmp_path: Path) -> Path:
    """The packaged hawkmoth with another (assumed) air density: another model."""
    src = resources.files("insectdyn.data").joinpath("hawkmoth.toml").read_text()
    text = src.replace("value = 1.225,", "value = 1.2,", 1)
    assert text != src
    out = tmp_path / "other.toml"
    out.write_text(text)
    return out


@pytest.mark.parametrize("change, why", [
    ("version", "stale: insectdyn 0.0.1, this is"),
    ("resolution", "stale: resolution {'name': 'default', 'n_steps': None, 'options': {}}, "
                   "this run {'name': 'default', 'n_steps': 40, 'options': {}}"),
    ("model", "foreign: model"),
])
def test_a_folder_of_another_study_is_refused(qs_copy, tmp_path, capsys, change, why):
    """Another version, resolution or model: exit 2, one line naming the folder and why; no
    task file of that folder is touched."""
    root, qs = qs_copy
    extra = []
    if change == "version":
        m = json.loads((qs / "manifest.json").read_text())
        m["insectdyn"] = "0.0.1"
        (qs / "manifest.json").write_text(json.dumps(m))
    elif change == "resolution":
        extra = ["--steps", "40"]
    else:
        extra = ["--params", str(_foreign_params(tmp_path))]
    before = {p.name: p.read_bytes() for p in (qs / "tasks").iterdir()}
    assert reproduce(root, *extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--out {qs} holds another study" in err[0] and why in err[0]
    assert {p.name: p.read_bytes() for p in (qs / "tasks").iterdir()} == before


@pytest.mark.parametrize("out", ["/proc/x", "FILE"])
def test_unwritable_out_is_one_line_and_exit_2(out, tmp_path, capsys):
    if out == "FILE":  # a plain file where the folder should be
        out = tmp_path / "file"
        out.write_text("")
    assert main(["reproduce", "--out", str(out), "--aero", "qs", "--speeds", "0",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--out {out}" in err[0] and "cannot be written" in err[0]
    assert "Traceback" not in err[0]
