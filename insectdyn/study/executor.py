"""Where the study's tasks run: in this process, on a Dask ``LocalCluster`` (``--workers N``) or
on an existing Dask cluster (``--scheduler ADDRESS``, e.g. one started by dask-jobqueue on HPC).

Each task is :func:`insectdyn.study.tasks.run_task`, a pure function of its inputs, so every
executor gives the same numbers. Dask workers run one task at a time with
``NUMBA_NUM_THREADS=1`` (set in the worker's environment before numba is imported; on an
existing cluster by a worker plugin), so N workers use N cores without oversubscribing them.
Dask is the optional ``dask`` extra: without it, asking for workers says how to install it.

On an existing cluster, or a local one of :data:`FAN_OUT_WORKERS` or more workers (or when
asked), a task's stability derivatives and Floquet columns run as Dask tasks of their own
(:class:`DaskRuns`: the twelve tethered runs of the differences, the eight perturbed
wingbeats), so that idle workers take them: one task alone on 2 workers 0.80-0.85 of its time
(benchmarks/task_columns.py). With two workers the study's batch keeps both busy to within
seconds of its end, and a run shipped to another process costs its model's pickle (8.1 MB
``uvlm``, 18.8 MB ``uvlm+body``, 0.13-0.14 s to load against 1-3.5 s a run): the default
study took 364 s that way against 357 s, so there the runs stay in their task.
"""

from __future__ import annotations

import functools
import os
import sys
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from insectdyn.errors import ParameterError
from insectdyn.model.urdf import InsectModel
from insectdyn.study.tasks import StudyTask, compile_kernels, kernel_warmups, run_task

Stage = Callable[[str, str], None]
"""Receives (task key, stage) while a task runs."""
Work = Callable[..., dict[str, Any]]
"""What a unit computes: ``work(model, task, progress=...)`` (default :func:`run_task`); on Dask
a module-level function (or a ``functools.partial`` of one), so that it pickles."""
Starts = Mapping[StudyTask, "StudyTask | dict[str, Any]"]
"""Per task, what it starts from (``work(..., start=result)``): a finished result, or a task of
the same batch, whose result it then waits for (:attr:`StudyTask.parent`)."""

STAGE_TOPIC = "insectdyn-stage"
FAN_OUT_WORKERS = 3
"""Workers from which a task's derivative and Floquet runs become Dask tasks by default."""
COLUMNS = {"auto": None, "on": True, "off": False}
"""``--columns``: :class:`DaskExecutor`'s ``columns``."""
RUN_PRIORITY = 10**6
"""Priority of those runs: ahead of every task of the batch, whose slot they fill."""
WORKER_ENV = {"NUMBA_NUM_THREADS": "1"}
WORKER_SATURATION = 1.0
"""Tasks a worker holds per thread (Dask's ``distributed.scheduler.worker-saturation``, default
1.1, which rounds up to a second task queued on each single-threaded worker): one, so that every
task waits on the scheduler and the next free worker takes the highest priority. With Dask's
default, ``make reproduce`` ran the hover ``uvlm+body`` task (submitted when its parent
finished) last: it sat queued behind the 4 m/s ``uvlm+body`` task on one worker, about 150 s,
while the other ran the twenty quasi-steady tasks of lower priority. A task takes seconds to
minutes, the scheduler's round trip milliseconds, so nothing is gained by queueing on workers."""


class SerialExecutor:
    """Tasks one after the other in this process."""

    def run(self, model: InsectModel, tasks: Sequence[StudyTask], stage: Stage,
            work: Work = run_task, starts: Starts | None = None,
            ) -> Iterator[tuple[StudyTask, dict[str, Any]]]:
        """``tasks`` in their order, which puts a task after the task it starts from."""
        done: dict[StudyTask, dict[str, Any]] = {}
        for task in tasks:
            kw = {}
            if starts and task in starts:
                start = starts[task]
                kw["start"] = done[start] if isinstance(start, StudyTask) else start
            done[task] = work(model, task, progress=lambda s, k=task.key: stage(k, s), **kw)
            yield task, done[task]

    def close(self) -> None:
        pass


def _run_on_worker(model: InsectModel, task: StudyTask, work: Work,
                   *start: dict[str, Any]) -> dict[str, Any]:
    """A task on a Dask worker (``start``: its start's result, if any); its stages go to the
    client as worker events."""
    from distributed import get_worker

    numba = sys.modules.get("numba")
    if numba is not None and os.environ.get("NUMBA_NUM_THREADS") == "1":
        numba.set_num_threads(1)  # imported before the plugin set the variable; per thread
    worker = get_worker()
    return work(model, task, progress=lambda s: worker.log_event(
        STAGE_TOPIC, {"key": task.key, "stage": s}), **({"start": start[0]} if start else {}))


def _numba_threads_plugin():
    from distributed import WorkerPlugin

    class NumbaThreads(WorkerPlugin):
        """``NUMBA_NUM_THREADS=1`` on a worker we did not start."""

        name = "insectdyn-numba-threads"

        def setup(self, worker) -> None:
            os.environ.update(WORKER_ENV)  # read by numba when it is first imported

    return NumbaThreads()


def _apply(f: Callable[[np.ndarray], np.ndarray], point: np.ndarray) -> np.ndarray:
    """One run of :class:`DaskRuns` on a worker."""
    numba = sys.modules.get("numba")
    if numba is not None and os.environ.get("NUMBA_NUM_THREADS") == "1":
        numba.set_num_threads(1)
    return f(point)


class DaskRuns:
    """:data:`~insectdyn.flight.differences.Runs` as Dask tasks, submitted from a task on a
    worker (:func:`run_task`'s ``runs``): ``f`` (a closure over the model and its bound
    aerodynamics) scattered once, each point a task at :data:`RUN_PRIORITY`; while they run the
    task's worker slot is free (``worker_client`` secedes), so that this worker runs them too.
    Each run is a function of its point alone (a tethered run from rest, or a wingbeat from
    the restored snapshot of a developed wake), so the numbers are the task's own."""

    def __call__(self, f: Callable[[np.ndarray], np.ndarray],
                 points: Sequence[np.ndarray]) -> list[np.ndarray]:
        from distributed import worker_client

        with worker_client() as client:
            [shared] = client.scatter([f], hash=False)
            futures = [client.submit(_apply, shared, p, pure=False, priority=RUN_PRIORITY)
                       for p in points]
            return client.gather(futures)


class ParentResult:
    """The result of the task that a task continues from (:attr:`StudyTask.continue_from`),
    fetched on the worker when the task asks for it (its own trim did not converge): the future
    of that task, which the client puts in the Dask ``Variable`` ``name`` when it submits it.
    The task runs its own start without waiting for it (the 4 m/s ``uvlm`` task's own solve,
    about 100 s, beside the lower speeds' tasks). While it waits, the worker's slot is free for
    another task (``secede``). (A ``Future`` made on the worker from the task's key stayed
    pending for ever when the key was submitted after it.)"""

    def __init__(self, name: str) -> None:
        self.name = name

    def __call__(self) -> dict[str, Any]:
        from distributed import Variable, get_client, rejoin, secede

        secede()
        try:
            return Variable(self.name, client=get_client()).get().result()
        finally:
            rejoin()


def columns_by_default(scheduler: str | None, workers: int) -> bool:
    """``--columns auto``: a task's runs as Dask tasks of their own on an existing cluster
    (which may still be scaling up, as a dask-jobqueue cluster does after it connects) or on a
    ``LocalCluster`` of :data:`FAN_OUT_WORKERS` or more ``workers`` (module doc)."""
    return scheduler is not None or workers >= FAN_OUT_WORKERS


class DaskExecutor:
    """Tasks on a Dask cluster: a new ``LocalCluster`` of ``workers`` single-threaded worker
    processes (its scheduler at :data:`WORKER_SATURATION`), or the existing cluster at
    ``scheduler`` (whose own configuration holds; ``distributed.scheduler.worker-saturation:
    1.0`` in its Dask configuration keeps the study's order there too). ``columns``: whether a
    task's derivative and Floquet runs are Dask tasks of their own (:class:`DaskRuns`); None:
    on an existing cluster, or a ``LocalCluster`` of :data:`FAN_OUT_WORKERS` or more workers
    (module doc)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 columns: bool | None = None) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError("--workers/--scheduler need Dask: pip install "
                                 "insectdyn[dask]") from None
        self.cluster = None
        self._model = self._shared = None
        if scheduler is not None:
            try:
                self.client = Client(scheduler, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            self.client.register_plugin(_numba_threads_plugin())
        else:
            import dask

            # the scheduler runs in this process and reads it when it starts
            with dask.config.set({"distributed.scheduler.worker-saturation": WORKER_SATURATION}):
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                            processes=True, env=dict(WORKER_ENV),
                                            dashboard_address=None)
            self.client = Client(self.cluster)
        if columns is None:
            columns = columns_by_default(
                scheduler, len(self.client.scheduler_info().get("workers", {})))
        self.columns = bool(columns)

    def run(self, model: InsectModel, tasks: Sequence[StudyTask], stage: Stage,
            work: Work = run_task, starts: Starts | None = None,
            ) -> Iterator[tuple[StudyTask, dict[str, Any]]]:
        """``tasks`` submitted in their order as priority; a task that starts from another of
        the batch is submitted when that one's result is back, with it; a task that only
        continues from another (:attr:`StudyTask.continue_from`: its parent's result needed
        only where its own trim does not converge) at once, with a :class:`ParentResult`.
        (Given as a Dask dependency instead, a child went to a worker the moment its parent
        finished, ahead of the waiting tasks without dependencies whatever their priority —
        Dask queues only those — so the hover ``uvlm`` task, the parent of the longest chain,
        ran last.)"""
        from distributed import Variable, as_completed

        if not tasks:
            return
        if self.columns and work is run_task:
            work = functools.partial(run_task, runs=DaskRuns())
        self.client.subscribe_topic(STAGE_TOPIC,
                                    lambda event: stage(event[1]["key"], event[1]["stage"]))
        shared = self._scattered(model)
        starts = starts or {}
        priority = {task: len(tasks) - i for i, task in enumerate(tasks)}
        names = {p: f"insectdyn-{p.key}-{uuid.uuid4().hex}"  # ParentResult
                 for task, p in starts.items() if isinstance(p, StudyTask) and task.continues}
        waiting: dict[StudyTask, list[StudyTask]] = {}  # parent -> its children in the batch
        futures: dict = {}

        def submit(task: StudyTask, *start: dict[str, Any]):
            # the given order as priority: without it the scheduler ran tasks submitted later
            # first (seen: the uvlm tasks at 0 and 1 m/s before the one at 2 m/s)
            fut = self.client.submit(_run_on_worker, shared, task, work, *start, pure=False,
                                     priority=priority[task])
            futures[fut] = task
            if task in names:
                Variable(names[task], client=self.client).set(fut)
            return fut

        first = self._warm_up(shared, tasks, len(tasks))
        for task in tasks:
            start = starts.get(task)
            if isinstance(start, StudyTask):
                if start not in priority:  # it would wait for ever
                    raise ValueError(f"starts: {task.key} starts from {start.key}, which is "
                                     "not in the batch (give its result instead)")
                if task.continues:  # its parent's result needed only where its trim fails
                    first.append(submit(task, ParentResult(names[start])))
                else:
                    waiting.setdefault(start, []).append(task)
            else:
                first.append(submit(task, *(() if start is None else (start,))))
        done = as_completed(first)
        try:
            for fut in done:
                if fut not in futures:  # a warm-up: its error (if any) is the tasks' own
                    fut.result()
                    continue
                task, result = futures[fut], fut.result()
                for child in waiting.pop(task, []):
                    done.add(submit(child, result))
                yield task, result
        finally:
            self.client.unsubscribe_topic(STAGE_TOPIC)
            for fut in futures:
                fut.cancel()
            for name in names.values():
                Variable(name, client=self.client).delete()

    def _warm_up(self, shared, tasks: Sequence[StudyTask], top: int) -> list:
        """With more than one worker: the numba compilation of the batch's models
        (:func:`~insectdyn.study.tasks.kernel_warmups`), each once, ahead of every task, so
        that the other workers load it from numba's cache. Both workers of ``make reproduce``
        otherwise compiled the ``uvlm+body`` kernels at the same time (45-50 s each), when the
        first two ``uvlm+body`` tasks started."""
        warmups = kernel_warmups(tasks)
        if not warmups or len(self.client.scheduler_info().get("workers", {})) < 2:
            return []
        return [self.client.submit(_run_on_worker, shared, task, compile_kernels, pure=False,
                                   priority=top + 1 + i)
                for i, task in enumerate(reversed(warmups))]

    def _scattered(self, model: InsectModel):
        """The model on every worker, sent once per executor, not per task nor per batch: a
        new scatter of the same (content-hashed) key right after the previous batch's future
        was released could have the scheduler drop the data the new tasks need ("lost
        dependencies", seen with three batches in a row); a unique key and one future held
        for the executor's life avoid that."""
        if self._model is not model:
            self._shared = self.client.scatter(model, broadcast=True, hash=False)
            self._model = model
        return self._shared

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity, which a batch system or container
    limits; ``os.cpu_count()`` where the platform has no affinity)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def has_dask() -> bool:
    """Whether the ``dask`` extra (``distributed``) is installed."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def make_executor(workers: int | str | None = None, scheduler: str | None = None,
                  columns: str = "auto") -> SerialExecutor | DaskExecutor:
    """Where the tasks run. ``workers``: an int >= 1 is a Dask ``LocalCluster`` of that many
    workers, 0 (or ``None``) this process, ``"auto"`` one worker per core
    (:func:`available_cores`) when Dask is installed and there is more than one core, else this
    process; ``scheduler``: an existing Dask cluster. ``columns`` (``--columns``): ``"auto"``,
    ``"on"`` or ``"off"``, :class:`DaskExecutor`'s ``columns`` (None, True, False)."""
    if columns not in COLUMNS:
        raise ParameterError(f"--columns: {columns!r}; allowed: {', '.join(COLUMNS)}")
    if workers == "auto":
        if scheduler is not None:
            workers = None
        else:
            cores = available_cores()
            workers = cores if cores > 1 and has_dask() else 0
    if workers is not None and not (isinstance(workers, int) and 0 <= workers <= 1024):
        raise ParameterError(f"--workers: {workers!r} out of allowed range [0, 1024] "
                             "(or auto)")
    if workers and scheduler is not None:
        raise ParameterError("--workers and --scheduler: give one (workers are the "
                             "scheduler's own on an existing cluster)")
    if not workers and scheduler is None:
        return SerialExecutor()
    return DaskExecutor(workers or None, scheduler, COLUMNS[columns])


__all__ = ["DaskExecutor", "SerialExecutor", "available_cores", "columns_by_default",
           "has_dask", "make_executor"]
