"""numba's first compilation of the study's UVLM models, from an empty cache (issue 13, item 3).

A fresh clone's first study compiles every numba kernel before its first wingbeat (``cache=True``
keeps them for later runs). This script runs :func:`insectdyn.study.tasks.compile_kernels` (the
study's warm-up: one short tethered wingbeat, every kernel a task calls) for ``uvlm`` and then
``uvlm+body`` in a new process with an empty ``NUMBA_CACHE_DIR`` and one numba thread (a study's
Dask worker), ``--repeat`` times, and prints the median compile times and their ratio to the
same warm-up run again once compiled, in the same process (what the compilation costs in
wingbeats of work).

Usage::

    .venv/bin/python benchmarks/compile_time.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

_CHILD = """
import time
from insectdyn.model import load_model
from insectdyn.study.tasks import StudyTask, compile_kernels
model = load_model()
for aero in ("uvlm", "uvlm+body"):
    task = StudyTask(aero=aero, speed=2.0)
    times = []
    for _ in range(2):  # compiling, then compiled
        tic = time.perf_counter()
        compile_kernels(model, task)
        times.append(time.perf_counter() - tic)
    print(aero, *times, flush=True)
"""


def compile_seconds() -> dict[str, tuple[float, float]]:
    """Per model: (first call, compiling what an earlier model has not; the call again)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "NUMBA_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1"}
        out = subprocess.run([sys.executable, "-c", _CHILD], env=env, check=True,
                             capture_output=True, text=True).stdout
    return {name: (float(a), float(b)) for name, a, b in (ln.split() for ln in out.splitlines())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    runs = [compile_seconds() for _ in range(args.repeat)]
    print(f"{'model':10s} {'compile s':>10s} {'compiled s':>11s} {'ratio':>7s}")
    for name in ("uvlm", "uvlm+body"):
        first, again = (statistics.median(r[name][k] for r in runs) for k in (0, 1))
        print(f"{name:10s} {first:10.1f} {again:11.2f} {first / again:7.0f}")


if __name__ == "__main__":
    main()
