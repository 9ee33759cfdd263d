"""One study task on 2 Dask workers, its derivative and Floquet runs in the task or as Dask
tasks of their own (``DaskExecutor(columns=...)``, ``--columns``; issue 13, item 5).

For each task asked for (default: ``uvlm`` at 1 m/s, default resolution), the same task is run
through one ``DaskExecutor(workers=2)`` with ``columns`` off, then on, then off again (the
machine is shared: the two off runs bound its drift), and the script prints the wall times, the
ratio on / mean(off) and whether the results are equal byte for byte (they must be: a run is a
function of its point alone). The first off run also compiles the kernels (numba's cache),
so it is a warm-up and not timed unless the cache was warm. Results go to
benchmarks/results/task_columns.json.

Usage (repository root)::

    .venv/bin/python benchmarks/task_columns.py                     # uvlm 1 m/s
    .venv/bin/python benchmarks/task_columns.py uvlm+body:1:quick uvlm:0
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import time
from pathlib import Path

from insectdyn.model.urdf import load_model
from insectdyn.study.executor import DaskExecutor
from insectdyn.study.reproduce import study_tasks

RESULTS = Path(__file__).parent / "results" / "task_columns.json"


def timed(executor: DaskExecutor, model, task, columns: bool) -> tuple[float, dict]:
    """Wall time and result of ``task`` with the executor's ``columns`` set."""
    executor.columns = columns
    tic = time.perf_counter()
    [(_, result)] = list(executor.run(model, [task], lambda key, stage: None))
    return time.perf_counter() - tic, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="*", default=["uvlm:1"],
                        help="model:speed[:quick] items (default uvlm:1)")
    args = parser.parse_args()
    model = load_model()
    rows = []
    executor = DaskExecutor(workers=2, columns=False)
    try:
        for item in args.tasks:
            aero, speed, *quick = item.split(":")
            task = study_tasks(aero, [float(speed)], quick=bool(quick))[0]
            timed(executor, model, task, False)  # warm-up: kernels compiled or loaded
            off1, ref = timed(executor, model, task, False)
            on, fanned = timed(executor, model, task, True)
            off2, _ = timed(executor, model, task, False)
            same = json.dumps(fanned, sort_keys=True) == json.dumps(ref, sort_keys=True)
            ratio = on / (0.5 * (off1 + off2))
            rows.append({"task": task.key, "off_s": [round(off1, 2), round(off2, 2)],
                         "on_s": round(on, 2), "ratio_on_over_off": round(ratio, 3),
                         "identical": same})
            print(f"{task.key:24s} off {off1:6.1f} s, {off2:6.1f} s  on {on:6.1f} s  "
                  f"ratio {ratio:.2f}  identical {same}")
    finally:
        executor.close()
    data = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    data[dt.datetime.now().isoformat(timespec="seconds")] = rows
    RESULTS.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
