"""Where the study's time goes, and how fast it runs (issue 13, item 3).

Per task (aerodynamic model, speed) of the study: wall time per stage (quasi-steady start,
averaged trim, periodic trim, cycle-averaged stability, Floquet), residual evaluations, UVLM
time steps and wingbeats simulated; then the wall time of the same tasks through
``run_study`` on 1 and on 2 Dask workers (the speed-up of the second worker). Everything is
measured in this one run, so ratios are comparable; the machine's load average is recorded
with each timing. Results go to benchmarks/results/study_time.json under the run's label.

Usage (repository root):
    .venv/bin/python benchmarks/study_time.py --subset uvlm:1            # one task, ~30 s
    .venv/bin/python benchmarks/study_time.py --subset qs,uvlm:0,1 --dask
    .venv/bin/python benchmarks/study_time.py                            # the default study
``--subset`` is a comma-separated list of ``model[:speed[,speed...]]`` items (a bare number
continues the previous model's speeds); without it, every registered model of the default
study at every speed.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import re
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from insectdyn.aero.base import available_models
from insectdyn.aero.uvlm.solver import UVLMSolver
from insectdyn.model.urdf import load_model
from insectdyn.study.reproduce import SPEEDS, run_study, study_tasks
from insectdyn.study.tasks import StudyTask, run_task

RESULTS = Path(__file__).parent / "results" / "study_time.json"
STUDY_MODELS = ("qs", "qs+body", "uvlm", "uvlm+body")
STAGES = (("trim: quasi-steady", "qs start"), ("trim averaged", "averaged trim"),
          ("trim periodic", "periodic trim"), ("stability", "stability"),
          ("Floquet", "floquet"))


def parse_subset(text: str | None) -> list[StudyTask]:
    """Tasks of ``--subset`` (module docstring), as the study makes them (a ``uvlm+body`` task
    starts from the ``uvlm`` trim, :func:`insectdyn.study.reproduce.study_tasks`); the default
    study without it."""
    known = [m for m in STUDY_MODELS if m in available_models()]
    if not text:
        return [study_tasks(m, [s])[0] for m in known for s in SPEEDS]
    tasks, aero = [], None
    for item in text.split(","):
        item = item.strip()
        if re.fullmatch(r"[0-9.]+", item) and aero is not None:
            tasks.append(study_tasks(aero, [float(item)])[0])
            continue
        aero, _, speed = item.partition(":")
        speeds = [float(speed)] if speed else list(SPEEDS)
        tasks.extend(study_tasks(aero, [s])[0] for s in speeds)
    return tasks


class Counter:
    """UVLM time steps (all solver instances of this process) and per-stage wall time, from
    the task's ``progress`` hook: a stage lasts from its first message to the next stage's."""

    def __init__(self) -> None:
        self.steps = 0
        self.stages: dict[str, dict[str, float]] = defaultdict(
            lambda: {"seconds": 0.0, "messages": 0, "uvlm_steps": 0})
        self._stage, self._t, self._s = "setup", time.perf_counter(), 0
        original = UVLMSolver.step
        counter = self

        def step(solver, *args, **kwargs):
            counter.steps += 1
            return original(solver, *args, **kwargs)

        UVLMSolver.step = step

    def _close(self, now: float) -> None:
        st = self.stages[self._stage]
        st["seconds"] += now - self._t
        st["uvlm_steps"] += self.steps - self._s
        self._t, self._s = now, self.steps

    def __call__(self, message: str) -> None:
        now = time.perf_counter()
        stage = next((name for prefix, name in STAGES if message.startswith(prefix)), "other")
        self._close(now)  # time so far belongs to the stage that was running
        self._stage = stage
        self.stages[stage]["messages"] += 1

    def finish(self) -> dict:
        self._close(time.perf_counter())
        return {k: dict(v) for k, v in self.stages.items()}


def profile_tasks(model, tasks: list[StudyTask]) -> list[dict]:
    """Each task timed; a task that starts from another (``uvlm+body`` from ``uvlm``) gets that
    one's result when it ran before it here, as in the study, else computes its trim itself
    (timed with it)."""
    rows, done = [], {}
    for task in tasks:
        counter = Counter()
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        out = run_task(model, task, progress=counter, start=done.get(task.parent))
        done[task] = out
        wall = time.perf_counter() - t0
        stages = counter.finish()
        n_steps = (out.get("trim") or {}).get("n_steps") or 40
        trim = out.get("trim") or {}
        row = {"task": task.key, "wall_s": round(wall, 2), "load_1min": load,
               "uvlm_steps": counter.steps, "wingbeats": round(counter.steps / n_steps, 1),
               "trim_evaluations": trim.get("iterations"),
               "stages": {k: {"seconds": round(v["seconds"], 2),
                              "messages": v["messages"],
                              "wingbeats": round(v["uvlm_steps"] / n_steps, 1)}
                          for k, v in stages.items()},
               "trim": {k: trim.get(k) for k in ("frequency_hz", "phi_mean_deg",
                                                 "alpha_mean_deg", "residual", "converged")},
               "error": out.get("error")}
        rows.append(row)
        print(f"{task.key:12s} {wall:7.1f} s  load {load:4.1f}  wingbeats {row['wingbeats']:6.1f}"
              f"  evaluations {row['trim_evaluations']}  "
              + "  ".join(f"{k} {v['seconds']:.1f}s" for k, v in row["stages"].items()),
              flush=True)
    return rows


def study_wall(model, tasks: list[StudyTask], workers: int | None) -> dict:
    """Wall time of ``run_study`` over ``tasks`` (per model) on ``workers`` Dask workers
    (None: serial), in a fresh results folder."""
    from insectdyn.study.executor import make_executor

    load = os.getloadavg()[0]
    by_model = defaultdict(list)
    for t in tasks:
        by_model[t.aero].append(t.speed)
    ex = make_executor(workers, None) if workers else None
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory() as out:
            for aero, speeds in by_model.items():
                run_study(model, Path(out) / aero.replace("+", "_"), aero=aero, speeds=speeds,
                          progress=False, executor=ex)
    finally:
        if ex is not None:
            ex.close()
    return {"workers": workers or 0, "wall_s": round(time.perf_counter() - t0, 2),
            "load_1min": load}


def code_version() -> str:
    """The insectdyn package measured: its folder and git commit (if it is a checkout)."""
    import subprocess

    import insectdyn

    where = Path(insectdyn.__file__).parent
    try:
        head = subprocess.run(["git", "-C", str(where), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        head = "not a git checkout"
    return f"{where} @ {head}"


def warm_up(model) -> None:
    """CasADi and numba compilation (a fresh checkout compiles the UVLM kernels on first use,
    tens of seconds), not timed: a QS task and a few UVLM steps."""
    from insectdyn.aero.base import resolve_aero
    from insectdyn.flight.simulate import simulate
    from insectdyn.flight.trim import trim

    run_task(model, StudyTask("qs", 0.0))
    tr = trim(model, 1.0, aero="qs", n_steps=40)
    simulate(model, tr.kinematics, resolve_aero("uvlm", model), t_end=0.1 * tr.kinematics.period,
             x0=tr.x0, steps_per_cycle=40)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--subset", help="model[:speed],... (module docstring)")
    ap.add_argument("--dask", action="store_true",
                    help="also time run_study on 1 and 2 Dask workers")
    ap.add_argument("--label", default=None, help="key of this run in the results file")
    ap.add_argument("--no-record", action="store_true")
    args = ap.parse_args()
    model = load_model()
    tasks = parse_subset(args.subset)
    warm_up(model)
    rows = profile_tasks(model, tasks)
    record = {"date": dt.datetime.now().isoformat(timespec="seconds"), "code": code_version(),
              "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
              "numba_threads": os.environ.get("NUMBA_NUM_THREADS"),
              "subset": args.subset or "default study", "tasks": rows,
              "serial_wall_s": round(sum(r["wall_s"] for r in rows), 2)}
    if args.dask:
        record["dask"] = [study_wall(model, tasks, 1), study_wall(model, tasks, 2)]
        one, two = (d["wall_s"] for d in record["dask"])
        record["dask_speedup_2_over_1"] = round(one / two, 2)
        print(f"run_study: 1 worker {one:.1f} s, 2 workers {two:.1f} s, speed-up {one / two:.2f}")
    if not args.no_record:
        RESULTS.parent.mkdir(exist_ok=True)
        data = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
        data[args.label or record["date"]] = record
        RESULTS.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
