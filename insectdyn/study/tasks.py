"""Study tasks: one unit of the study as a pure function of its inputs.

A task is fixed by (insect model, aerodynamic model name, flight speed, resolution options);
:func:`run_task` turns it into a JSON-able result dict (trim, cycle-averaged stability, Floquet
analysis) and depends on nothing else, so that a serial run, a Dask run and a resumed run give
the same numbers. The kinematics preset at the speed is part of the code (its version is in the
store's manifest, :mod:`insectdyn.study.store`).
"""

from __future__ import annotations

import contextlib
import inspect
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from insectdyn.aero import AeroModel, model_class
from insectdyn.aero.base import resolve_aero
from insectdyn.errors import ConvergenceError
from insectdyn.flight.averaging import tethered_average
from insectdyn.flight.differences import Runs
from insectdyn.flight.results import Progress, TrimResult, check_speed, no_progress
from insectdyn.flight.stability import floquet, stability
from insectdyn.flight.trim import continuation_start, trim
from insectdyn.kinematics.presets import kinematics_preset
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import InsectModel


@dataclass(frozen=True)
class StudyTask:
    """One (aerodynamic model, speed) unit of the study at a resolution.

    ``n_steps``: time steps per wingbeat, ``None`` for the model's default (see
    :func:`insectdyn.flight.trim.trim`); ``options``: keyword arguments of the model's class
    (e.g. ``(("nc", 2), ("ns", 4))`` for a coarse UVLM lattice), as sorted (name, value)
    pairs so that the task stays hashable; ``resolution``: the name of that resolution
    (``"default"``, ``"quick"``), part of the task's key so that results of two resolutions
    never share a file.; ``preset``: the kinematics preset
    (:func:`insectdyn.kinematics.presets.kinematics_preset`), ``"default"`` (sourced) or e.g.
    ``"calibrated-qs"``; ``lateral``: also the six-degree-of-freedom analysis (8×8 A⁺ and
    monodromy with the lateral modes, :func:`insectdyn.flight.lateral.stability6`); ``None``
    (the default) is the model's default, :func:`lateral_by_default` (the models with a
    CasADi form only); ``start``: the model whose periodic trim at the same speed starts this
    task's (:attr:`parent`, :func:`run_task`), :func:`start_model` for the study's tasks;
    ``continue_from``: the study's lower speeds (ascending) for a task without a ``start``
    whose periodic trim, where it does not converge from its own start, continues from the
    periodic orbit at the nearest of them (:attr:`parent`, :func:`continuation_speeds`); with
    a ``start``, its parent's."""

    aero: str
    speed: float
    n_steps: int | None = None
    options: tuple[tuple[str, Any], ...] = ()
    resolution: str = "default"
    preset: str = "default"
    lateral: bool | None = None
    start: str | None = None
    continue_from: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.lateral is None:
            object.__setattr__(self, "lateral", lateral_by_default(self.aero))

    @property
    def key(self) -> str:
        """File stem of the task's result, e.g. ``qs_1.00`` (``qs_1.00_quick`` at another
        resolution than the default, ``qs_calibrated-qs_1.00`` with another preset,
        ``uvlm_1.00_6dof`` / ``qs_1.00_4dof`` with or without the lateral analysis where
        that is not the model's default)."""
        tag = "" if self.resolution == "default" else f"_{self.resolution}"
        pre = "" if self.preset == "default" else f"{self.preset}_"
        dof = "" if self.lateral == lateral_by_default(self.aero) else (
            "_6dof" if self.lateral else "_4dof")
        return f"{self.aero}_{pre}{self.speed:.2f}{tag}{dof}"

    def spec(self) -> dict[str, Any]:
        d = asdict(self)
        d["options"] = dict(self.options)
        if self.preset == "default":  # the specs of stores written before presets existed
            d.pop("preset")
        if not self.lateral:  # ... and before the lateral analysis
            d.pop("lateral")
        if self.start is None:  # ... and before warm starts
            d.pop("start")
        if not self.continue_from:  # ... and before the continuation in speed
            d.pop("continue_from")
        else:
            d["continue_from"] = list(self.continue_from)
        return d

    @property
    def parent(self) -> StudyTask | None:
        """The task of the ``start`` model at the same speed and resolution, whose trim starts
        this one's; without a ``start``, the task at the nearest lower speed of
        ``continue_from``, whose periodic orbit the trim continues from where its own does
        not converge; else None."""
        if self.start is not None:  # with the options its model takes (not the body's mesh)
            return replace(self, aero=self.start, start=None,
                           options=accepted_options(self.start, dict(self.options)))
        if self.continues:
            return replace(self, speed=self.continue_from[-1],
                           continue_from=self.continue_from[:-1])
        return None

    @property
    def continues(self) -> bool:
        """Whether :attr:`parent` is the task this one continues from (needed only where its own
        periodic trim does not converge), not one whose trim starts it."""
        return self.start is None and bool(self.continue_from)

    def aero_model(self, model: InsectModel) -> str | AeroModel:
        """The aerodynamic model the solvers get: the registered name at the class's defaults,
        else ``model_class(aero)(**options)`` bound to ``model``."""
        if not self.options:
            return self.aero
        return model_class(self.aero)(**dict(self.options)).bind(model)

    def pair_model(self, model: InsectModel) -> str | AeroModel:
        """Both wings, for the six-degree-of-freedom analysis: a model class with a
        ``half_model`` option (the UVLM) gets ``half_model=False``, a fresh instance (a
        stateful model's wake is its own)."""
        cls = model_class(self.aero)
        if "half_model" not in inspect.signature(cls.__init__).parameters:
            return self.aero_model(model)
        return cls(**dict(self.options), half_model=False).bind(model)


def accepted_options(aero: str, options: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    """Those of ``options`` that the class of ``aero`` takes, as :attr:`StudyTask.options`
    (sorted pairs): one resolution's options (e.g. --quick's lattice and body mesh) for every
    model of a study."""
    accepted = inspect.signature(model_class(aero).__init__).parameters
    return tuple(sorted((k, v) for k, v in options.items() if k in accepted))


def lateral_by_default(aero: str) -> bool:
    """Whether the study runs the six-degree-of-freedom analysis of ``aero`` without being asked
    (``insectdyn reproduce --dof 6``): for the models with a CasADi form, whose 8×8 A⁺ and
    monodromy are one AD pass each (a few seconds a task); for the others (the UVLM: both
    wings, 12 derivative and 16 monodromy simulations a task) it is opt-in."""
    return model_class(aero).has_casadi_form


def start_model(aero: str) -> str | None:
    """The model whose trim starts the trim of ``aero`` in the study: a model with a body
    trimmed by simulation (``uvlm+body``) starts from its wings' (``uvlm``) periodic trim at
    the same speed, its unknowns and Jacobian (:func:`insectdyn.flight.trim`'s ``initial``):
    at 1 m/s 20 residual evaluations instead of the 32 of the averaged-trim path; models
    with a CasADi form start from their kinematics."""
    wings = aero.split("+")[0]
    if "+" not in aero or model_class(aero).has_casadi_form or model_class(wings).has_casadi_form:
        return None
    return wings


def continuation_speeds(aero: str, speed: float, speeds: Sequence[float]) -> tuple[float, ...]:
    """The lower speeds of ``speeds`` (ascending) that a task of ``aero`` at ``speed`` continues
    from (:attr:`StudyTask.continue_from`): for a model trimmed by simulation that starts from
    its own kinematics (``uvlm``), whose periodic trim, where it does not converge from the
    quasi-steady and averaged start, starts again from the periodic orbit at the next lower
    speed (:func:`run_task`), at its own speed's kinematics
    (:func:`~insectdyn.flight.trim.continuation_start`). At
    4 m/s with the default inputs the ``uvlm`` solve stops at a local minimum of the residual
    from either start (‖r‖∞ 1.6e-3 from its own, 1.7e-3 from the 3 m/s orbit): the orbit
    branch through 0-3 m/s folds at about 3.4 m/s (docs/validation.md, "One branch, folding
    at 3.4 m/s"). A with-body model that starts from its wings' trim at its own
    speed (:func:`start_model`) gets its wings' speeds (those of its parent task); a model with
    a CasADi form none (its trims converge)."""
    if model_class(start_model(aero) or aero).has_casadi_form:
        return ()
    return tuple(sorted(float(s) for s in speeds if float(s) < speed))


def calibrated_preset(aero: str) -> str:
    """The calibrated preset of a model: its wings' (``calibrated-qs`` for ``qs`` and
    ``qs+body``), so that a with-body model starts from its wings' fit and the body's effect is
    a prediction."""
    return f"calibrated-{aero.split('+')[0]}"


Start = dict[str, Any] | Callable[[], dict[str, Any]] | None
"""What :func:`run_task` starts from: its parent's result, a callable that returns it (a
continuation's, called only where it is needed), or None."""


def run_task(model: InsectModel, task: StudyTask, progress: Progress = no_progress,
             start: Start = None, runs: Runs | None = None) -> dict[str, Any]:
    """Trim, cycle-averaged stability and Floquet analysis of one task.

    A task with a ``start`` model begins its periodic trim at that model's periodic trim
    (``start``: the result of :attr:`StudyTask.parent`, else that trim is computed here; the
    same numbers either way, so that a task stays a function of its inputs), converged or the
    best iterate of its solve, with its Jacobian; where there is none (the parent's solve
    failed outright) it starts as any other. Its averaged fallback (below) starts at the
    parent's averaged trim with its Jacobian (kept in a task's result as ``averaged_trim``
    beside a converged periodic trim by simulation, or as its ``trim`` where the periodic one
    did not converge).

    When the periodic-orbit trim does not converge or fails (it happens with the UVLM at some
    speeds), the task records that trim and its residual (or its error), then falls back to the
    averaged trim for the cycle-averaged stability (no Floquet analysis without the periodic
    orbit). A solver that fails outright (:class:`ConvergenceError`: a trim that diverges, a
    wake that blows up; or an iterate that leaves the physical range, see :func:`_why`) is
    recorded as the task's error, so that the study goes on and a resumed run does not retry
    it. ``progress`` receives the stage (trim iteration and residual, stability and Floquet
    columns). ``runs``: how the stability's and the Floquet analysis's independent simulations
    are evaluated (:data:`~insectdyn.flight.differences.Runs`: on Dask, as tasks of their own,
    :class:`~insectdyn.study.executor.DaskRuns`); the numbers do not depend on it."""
    speed, n_steps = check_speed(task.speed), task.n_steps
    aero = task.aero_model(model)  # bad options raise here, before any solve
    out: dict[str, Any] = {"speed": speed, "aero": task.aero}
    kin = (None if task.preset == "default"
           else kinematics_preset(speed, model.geometry.planform.r2, task.preset))
    if kin is not None:
        out["preset"] = task.preset
    stage = "periodic trim"
    try:
        if task.start is not None and start is None:
            start = _parent_trims(model, task.parent, kin, progress)
        initial = _start_trim(start, "periodic") if task.start is not None else None
        try:
            # a start carries its kinematics (the same preset's, trimmed)
            tr = trim(model, speed, aero=aero, n_steps=n_steps,
                      kinematics=kin if initial is None else None, progress=progress,
                      initial=initial)
        except _FAILED as exc:
            out["periodic_trim_failed"] = {**no_trim(), "error": _why(exc)}
            out["error"] = f"periodic trim failed ({_why(exc)})"
            tr = None
        else:
            out["trim"] = tr.to_dict()
            if not tr.converged:
                out["periodic_trim_failed"] = tr.to_dict()
                out["error"] = f"periodic trim did not converge ({tr.failure})"
                tr = None
            elif initial is None and not model_class(task.aero).has_casadi_form:
                out["averaged_trim"] = _averaged_start(model, speed, aero, n_steps, kin,
                                                       progress)
        if tr is None and task.continues:
            tr = _continue(model, task, aero, kin, start, out, progress)
        if tr is None:
            stage = "averaged trim"
            # from the parent's averaged trim where the parent is the start model at this speed;
            # a continuation's parent (another speed, on Dask a ParentResult) starts nothing here
            initial = _start_trim(start, "averaged") if task.start is not None else None
            tr = trim(model, speed, aero=aero, method="averaged", n_steps=n_steps,
                      kinematics=kin if initial is None else None, progress=progress,
                      initial=initial)
            out["trim"] = tr.to_dict()
            if not tr.converged:
                out["error"] += f"; averaged trim neither ({tr.failure})"
                return out
        stage = "stability"
        st = stability(model, tr, aero=aero, progress=progress, runs=runs)
        out["stability"] = st.to_dict()
        if tr.method == "periodic":
            stage = "Floquet analysis"
            out["floquet"] = floquet(model, tr, aero=aero, averaged=st,
                                     progress=progress, runs=runs).to_dict()
        if task.lateral:
            out.update(run_lateral(model, task, tr, progress))
    except _FAILED as exc:
        out.setdefault("trim", no_trim())
        why = _why(exc) if stage == "periodic trim" else f"{stage} failed ({_why(exc)})"
        out["error"] = "; ".join(filter(None, [out.get("error"), why]))
    return out


def _continue(model: InsectModel, task: StudyTask, aero: str | AeroModel,
              kin: WingKinematics | None, start: Start, out: dict[str, Any],
              progress: Progress) -> TrimResult | None:
    """The periodic trim of a task whose own start did not converge, started again from the
    periodic orbit at the next lower speed (:attr:`StudyTask.continue_from`), in this task's
    kinematics (:func:`~insectdyn.flight.trim.continuation_start`): ``start``, that
    task's result, or a callable that returns it (on Dask, where the task did not wait for it),
    computed here (:func:`run_task`) where not given: the same numbers. When
    it converges, it is the task's trim and the own start's solve stays in the result as
    ``own_start_trim`` (``continued_from``: the speed); when it does not, or the lower speed
    has no periodic orbit, the task goes on as before (its averaged fallback), the attempt
    kept as ``continuation_failed``."""
    parent = task.parent
    if start is None:
        start = run_task(model, parent, progress)
    elif callable(start):  # on Dask: fetched now, where it is needed (executor.ParentResult)
        progress(f"trim: waiting for the {parent.speed:g} m/s orbit")
        start = start()
    orbit = start.get("trim") or {}
    if not (orbit.get("method") == "periodic" and orbit.get("converged")
            and orbit.get("jacobian") is not None):
        return None
    progress(f"trim periodic: from the {parent.speed:g} m/s orbit")
    try:
        tr = trim(model, task.speed, aero=aero, n_steps=task.n_steps, progress=progress,
                  initial=continuation_start(model, TrimResult.from_dict(orbit), task.speed,
                                             kin))
    except _FAILED as exc:
        out["continuation_failed"] = {**no_trim(), "error": _why(exc)}
        out["error"] += f"; from the {parent.speed:g} m/s orbit it failed ({_why(exc)})"
        return None
    if not tr.converged:
        out["continuation_failed"] = tr.to_dict()
        out["error"] += f"; from the {parent.speed:g} m/s orbit neither ({tr.failure})"
        return None
    out["own_start_trim"] = out.pop("periodic_trim_failed")
    out.pop("error")
    out["trim"], out["continued_from"] = tr.to_dict(), parent.speed
    out["averaged_trim"] = _averaged_start(model, task.speed, aero, task.n_steps, kin, progress)
    return tr


def _parent_trims(model: InsectModel, parent: StudyTask, kin: WingKinematics | None,
                  progress: Progress) -> dict[str, Any]:
    """The trims of ``parent`` as its own result (:func:`run_task`) holds them, for a task run
    without that result: its periodic trim (``trim``, and ``periodic_trim_failed`` too where it
    did not converge) and its averaged trim (``averaged_trim`` beside a converged periodic
    trim, else ``trim``), which its periodic solve has just solved (remembered: no
    simulation). ``kin``: the task's kinematics preset, which the parent shares."""
    progress(f"trim: the {parent.aero} trim this one starts from")
    aero = parent.aero_model(model)  # one object for both calls: the averaged solve is reused
    out: dict[str, Any] = {}
    with contextlib.suppress(_FAILED):
        out["trim"] = trim(model, parent.speed, aero=aero, n_steps=parent.n_steps,
                           kinematics=kin, progress=progress).to_dict()
    averaged = _averaged_start(model, parent.speed, aero, parent.n_steps, kin, progress)
    if out.get("trim", {}).get("converged"):
        out["averaged_trim"] = averaged
        return out
    if "trim" in out:
        out["periodic_trim_failed"] = out.pop("trim")
    if averaged is not None:
        out["trim"] = averaged
    return out


def _averaged_start(model: InsectModel, speed: float, aero: str | AeroModel,
                    n_steps: int | None, kin: WingKinematics | None,
                    progress: Progress) -> dict[str, Any] | None:
    """The averaged trim that the periodic trim just started from (remembered by
    :mod:`insectdyn.flight.trim_numeric`: no simulation), kept in the task's result
    (``averaged_trim``, or ``trim`` where the periodic one did not converge) to start a
    child's averaged fallback (:func:`_start_trim`); None where it fails."""
    try:
        return trim(model, speed, aero=aero, method="averaged", n_steps=n_steps,
                    kinematics=kin, progress=progress).to_dict()
    except _FAILED:
        return None


def _start_trim(start: dict[str, Any] | None, method: str) -> TrimResult | None:
    """The trim of ``method`` in the parent's result ``start`` that starts this task's solve
    of that method, with its unknowns and Jacobian, or None: for the periodic solve the
    parent's periodic trim, converged or the best iterate of a solve that did not converge
    (none where its solve failed outright); for the averaged fallback the parent's averaged
    trim (``averaged_trim`` beside a converged periodic trim, else ``trim``)."""
    if start is None:
        return None
    found = start.get("trim") or {}
    if method == "periodic":
        found = start.get("periodic_trim_failed") or found
    else:
        found = start.get("averaged_trim") or found
    if not (found.get("method") == method and found.get("jacobian") is not None):
        return None
    return TrimResult.from_dict(found)


def run_lateral(model: InsectModel, task: StudyTask, tr: TrimResult,
                progress: Progress = no_progress) -> dict[str, Any]:
    """The six-degree-of-freedom analysis at the trim ``tr`` of ``task``: ``stability6``
    (``insectdyn.stability(..., dof=6)``'s ``to_dict``) and, at a periodic-orbit trim,
    ``floquet6``; a solve that fails is ``lateral_error`` (the longitudinal results stand)."""
    out: dict[str, Any] = {}
    stage = "6-dof stability"
    try:
        st = stability(model, tr, aero=task.pair_model(model), dof=6, progress=progress)
        out["stability6"] = st.to_dict()
        if tr.method == "periodic":
            stage = "6-dof Floquet analysis"
            out["floquet6"] = floquet(model, tr, aero=task.pair_model(model), averaged=st,
                                      progress=progress, dof=6).to_dict()
    except _FAILED as exc:
        out["lateral_error"] = f"{stage} failed ({_why(exc)})"
    return out


WARMUP_STEPS = 16
"""Time steps of the one wingbeat of :func:`compile_kernels` (the kernels' types do not depend
on it)."""


def kernel_warmups(tasks: Sequence[StudyTask]) -> list[StudyTask]:
    """One task per distinct (aerodynamic model, options) of ``tasks`` whose model has no CasADi
    form (its numba kernels compile at their first call: with an empty cache, on one thread,
    about 6-8 s for ``uvlm``, 37-40 s more for ``uvlm+body``: ``benchmarks/compile_time.py``),
    leaving out a model that another of them starts from (:attr:`StudyTask.start`: the wings
    of a with-body model, whose kernels its wingbeat compiles too): what
    :func:`compile_kernels` runs once on one Dask worker before the study's tasks, so that the
    other workers load numba's cache instead of compiling the same kernels at the same time."""
    kept: dict[tuple, StudyTask] = {}
    for t in tasks:
        if not model_class(t.aero).has_casadi_form:
            kept.setdefault((t.aero, t.options), t)
    starts = {(t.parent.aero, t.parent.options) for t in kept.values() if t.start is not None}
    return [t for key, t in kept.items() if key not in starts]


def compile_kernels(model: InsectModel, task: StudyTask, progress: Progress = no_progress,
                    ) -> dict[str, Any]:
    """Compile the numba kernels of ``task``'s aerodynamic model into numba's on-disk cache
    (``cache=True``) by one tethered wingbeat of :data:`WARMUP_STEPS` steps from rest at the
    task's speed, lattice and options (:func:`~insectdyn.flight.averaging.tethered_average`):
    every kernel a task of the model calls (checked with numba's compile events: after it a
    ``--quick`` ``uvlm+body`` task and a default-resolution wingbeat compile nothing). No result
    depends on it: a kernel loaded from the cache is the one compiled. Returns the model's
    name and the wall time."""
    tic = time.perf_counter()
    progress(f"compiling the {task.aero} kernels (numba, once for all workers)")
    aero = resolve_aero(task.aero_model(model), model)
    kin = kinematics_preset(task.speed, model.geometry.planform.r2, task.preset)
    tethered_average(model, kin, aero, np.array([task.speed, 0.0]), 0.0, -kin.body_angle,
                     WARMUP_STEPS, 1)
    return {"aero": task.aero, "seconds": time.perf_counter() - tic}


_FAILED = ConvergenceError  # a solver that failed; bad input (ParameterError) reaches the user


def _why(exc: ConvergenceError) -> str:
    """A failed solve in words (a trial point out of the physical range is a rejected step
    inside the solvers, :class:`~insectdyn.errors.StepRejected`, not an error here)."""
    return str(exc)


def no_trim() -> dict[str, Any]:
    """Table row values of a task whose trim failed outright."""
    return {"frequency_hz": None, "phi_mean_deg": None, "alpha_mean_deg": None,
            "residual": math.inf, "converged": False, "method": "failed"}


__all__ = ["StudyTask", "accepted_options", "compile_kernels", "continuation_speeds",
           "kernel_warmups", "lateral_by_default", "no_trim", "run_lateral", "run_task",
           "start_model"]
