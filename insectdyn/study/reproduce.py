"""The paper's study as one command: trim, stability and Floquet at 0–4 m/s, side by side with
the paper's Tables 1–2 and Fig. 3.

Each (speed, aerodynamic model) task (:mod:`insectdyn.study.tasks`) writes
``tasks/<aero>_<speed>.json`` at once when it finishes (:mod:`insectdyn.study.store`); a rerun
reuses finished tasks, so a study killed at any moment resumes. Tasks run serially or on Dask
(:mod:`insectdyn.study.executor`) under a progress bar (:mod:`insectdyn.study.progress`). The
report (Markdown, CSV, JSON, PNG) is rebuilt from the task files.

The paper compares wings alone with wings plus a body panel method: :func:`run_paper_study` runs
each wing model of :data:`DEFAULT_MODELS` that is registered, each in its own folder
(:func:`run_study`, which writes that model's own tables), then the combined report
(:mod:`insectdyn.study.report`) pairs each wings-only model with its "with body" member:

- ``"qs"`` / ``"qs+body"``: quasi-steady wings (plus the body's potential-flow loads),
  periodic-orbit trim (CasADi), cycle-averaged stability by AD and Floquet analysis of the
  trimmed orbit;
- ``"uvlm"`` / ``"uvlm+body"``: the paper's extended UVLM (leading-edge suction analogy, free
  wake carried over wingbeats; plus the body panel method), periodic-orbit trim by
  Levenberg–Marquardt on simulated wingbeats, cycle-averaged stability by central differences
  and Floquet analysis by differences of the simulated wingbeat in the developed wake.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from insectdyn.aero import available_models, model_class
from insectdyn.errors import ParameterError
from insectdyn.model.urdf import InsectModel
from insectdyn.reference.paper import PAPER_TABLE2, paper_table2_eigenvalues
from insectdyn.study.executor import DaskExecutor, SerialExecutor
from insectdyn.study.frames import snapshot_frame
from insectdyn.study.progress import StudyProgress
from insectdyn.study.report import has_body, task_status
from insectdyn.study.store import TaskStore, study_manifest, write_atomic
from insectdyn.study.tasks import (
    StudyTask,
    accepted_options,
    calibrated_preset,
    continuation_speeds,
    start_model,
)
from insectdyn.viz.figures import (
    PAPER_TABLE1,
    eigenvalue_map,
    force_history,
    trim_table_plot,
    wake_pressure_snapshot,
)

SPEEDS = (0.0, 1.0, 2.0, 3.0, 4.0)
PAPER_MODELS = ("qs", "qs+body", "uvlm", "uvlm+body")
DEFAULT_MODELS = PAPER_MODELS
"""What ``insectdyn reproduce`` runs without ``--aero``: the paper's four models. The
``uvlm+body`` tasks start from the ``uvlm`` trim at their speed
(:func:`~insectdyn.study.tasks.start_model`); at the default resolution its periodic trims
converge at 0-3 m/s, not at 4 m/s (neither do the wings alone's there, with the default
inputs), and its ten tasks with ``uvlm`` take most of the study's time (docs/validation.md,
"The paper's study with `uvlm+body`")."""

QUICK_OPTIONS = {"nc": 2, "ns": 4, "n_axial": 16, "n_circ": 10}
"""``--quick``: the model options a coarse run passes where the model's class takes them: the
UVLM lattice 2 chordwise by 4 spanwise panels a wing instead of 4 by 8, and ``uvlm+body``'s
body mesh 16 axial by 10 circumferential panels instead of 32 by 20 (160 panels instead of
640, the default halved each way: the body had made a --quick ``uvlm+body`` task 2-5 times
a ``uvlm`` one; its --quick trims at 0-3 m/s moved by at most 0.02 Hz and 0.07 deg,
docs/validation.md, "The --quick resolution")."""
QUICK_STEPS_FRACTION = 0.3
"""``--quick``: time steps per wingbeat as this fraction of the model's default (at least 16):
24 for the quasi-steady models (80), 16 for the UVLM (40)."""


def resolution(aero: str, quick: bool = False, n_steps: int | None = None,
               ) -> tuple[int | None, tuple[tuple[str, Any], ...]]:
    """Time steps per wingbeat and model options of ``aero`` at the default or the quick
    resolution; ``n_steps`` (``--steps``) overrides the steps of either."""
    cls = model_class(aero)
    if not quick:
        return n_steps, ()
    options = accepted_options(aero, QUICK_OPTIONS)
    steps = max(16, round(QUICK_STEPS_FRACTION * cls.default_steps_per_wingbeat))
    return (steps if n_steps is None else n_steps), options


def study_tasks(aero: str, speeds: Sequence[float], quick: bool = False,
                n_steps: int | None = None, preset: str = "default",
                dof: int | None = None) -> list[StudyTask]:
    """The tasks of one wing model's study. ``preset="calibrated"`` is the wings' calibrated
    preset (``calibrated-qs`` for both ``qs`` and ``qs+body``: a with-body model starts from
    its wings' preset, so that the body's effect is a prediction). ``dof``: 6 adds the
    six-degree-of-freedom analysis to every task, 4 leaves it out, ``None`` is the model's
    default (:func:`~insectdyn.study.tasks.lateral_by_default`)."""
    if dof not in (None, 4, 6):
        raise ParameterError(f"dof: {dof!r}; allowed: 4, 6 (or None, the model's default)")
    steps, options = resolution(aero, quick, n_steps)
    name = "quick" if quick else "default"
    if preset == "calibrated":
        preset = calibrated_preset(aero)
    lateral = None if dof is None else dof == 6
    return [StudyTask(aero, float(s), steps, options, name, preset, lateral, start_model(aero),
                      continuation_speeds(aero, float(s), speeds))
            for s in speeds]


@dataclass
class _ModelStudy:
    """One wing model's study in its folder: its tasks, their store, the results so far."""

    aero: str
    out: Path
    tasks: list[StudyTask]
    store: TaskStore
    results: dict[str, dict[str, Any]]

    @property
    def todo(self) -> list[StudyTask]:
        return [t for t in self.tasks if t.key not in self.results]

    @property
    def ordered(self) -> list[dict[str, Any]]:
        """The results in the order of the tasks (all of them finished)."""
        return [self.results[t.key] for t in self.tasks]


def _open_study(model: InsectModel, out: str | Path, aero: str, speeds: Sequence[float],
                n_steps: int | None, quick: bool, preset: str,
                dof: int | None) -> _ModelStudy:
    """The tasks of one model's study and those already finished in ``out/tasks``."""
    out = Path(out)
    tasks = study_tasks(aero, speeds, quick, n_steps, preset, dof)
    first = tasks[0]
    store = TaskStore(out, study_manifest(model, aero, first.n_steps, dict(first.options),
                                          first.resolution), warn=_stderr)
    results = {t.key: r for t in tasks if (r := store.load(t)) is not None}
    return _ModelStudy(aero, out, tasks, store, results)


def _expected_cost(task: StudyTask) -> tuple[bool, bool, float]:
    """Sort key, largest first: the models without a CasADi form (simulated wingbeats), with
    a body, then the faster speeds (more trim iterations). Longest tasks first keeps the
    workers busy to the end (LPT scheduling)."""
    cls = model_class(task.aero)
    return (not cls.has_casadi_form, has_body(task.aero), task.speed)


def _compute(model: InsectModel, studies: Sequence[_ModelStudy],
             executor: SerialExecutor | DaskExecutor | None, progress: bool,
             desc: str) -> None:
    """Every unfinished task of ``studies`` in one batch on ``executor`` (default: serially
    here), longest first but the tasks others start from before all the rest
    (:attr:`StudyTask.parent`, when that one is in the batch; a finished one gives its
    result), each stored in its model's folder as it finishes; ``run.json`` of each folder
    counts its reused and computed tasks."""
    owner = {t: s for s in studies for t in s.todo}  # a task is hashable, equal by value
    done = {t: s.results[t.key] for s in studies for t in s.tasks if t.key in s.results}
    starts = {t: p if p in owner else done[p]
              for t in owner if (p := t.parent) is not None and (p in owner or p in done)}
    todo = _parents_first(sorted(owner, key=_expected_cost, reverse=True), starts,
                          continuations_wait=not isinstance(executor, DaskExecutor))
    total = sum(len(s.tasks) for s in studies)
    counts = [(len(s.tasks), len(s.todo)) for s in studies]
    bar = StudyProgress(total, total - len(todo), desc, enabled=progress)
    try:
        for task, result in (executor or SerialExecutor()).run(model, todo, bar.stage,
                                                               starts=starts):
            study = owner[task]
            study.results[task.key] = study.store.save(task, result)
            bar.done(task.key)
    finally:
        bar.close()
    for s, (n, computed) in zip(studies, counts, strict=True):
        write_atomic(s.out / "run.json",
                     json.dumps({"tasks": n, "reused": n - computed, "computed": computed}))


def _parents_first(tasks: list[StudyTask], starts: dict,
                   continuations_wait: bool = True) -> list[StudyTask]:
    """``tasks`` in their order, except that the tasks others start from (the tasks of
    ``starts``) go first, all of them: their children wait for them, and a parent left late
    (the hover ``uvlm`` task, sorted last of the UVLM's by speed) kept its child, the longest
    chain, to the end on one worker while the other had nothing to do (make reproduce, 2
    workers: 2-3 minutes of the tail; benchmarks/README.md). ``continuations_wait`` (serially):
    a task that continues from another (:attr:`StudyTask.continue_from`) after that one too; on
    Dask it reads that one's result when it needs it (:class:`~insectdyn.study.executor.
    ParentResult`), so the longest, the 4 m/s ``uvlm`` task, starts first."""
    parents = {p for p in starts.values() if isinstance(p, StudyTask)}
    order: list[StudyTask] = []
    placed: set[StudyTask] = set()

    def place(task: StudyTask) -> None:
        if task in placed:
            return
        parent = starts.get(task)
        if isinstance(parent, StudyTask) and (continuations_wait or not task.continues):
            place(parent)
        placed.add(task)
        order.append(task)

    for task in [t for t in tasks if t in parents] + [t for t in tasks if t not in parents]:
        place(task)
    return order


def _finish_study(model: InsectModel, study: _ModelStudy) -> dict[str, Any]:
    """Report of one model's finished study (its tables, figures, ``results.json``)."""
    out = study.out
    summary = write_report(study.ordered, out, study.aero)
    summary["figures"].update(wingbeat_figures(model, study.ordered, out, study.tasks))
    # names relative to the folder: a moved or copied results folder stays the same study
    summary["figures"] = {k: Path(v).relative_to(out).as_posix()
                          for k, v in summary["figures"].items()}
    summary["resolution"] = study.store.manifest["resolution"]
    write_atomic(out / "results.json", json.dumps(summary, indent=1, default=str))
    return {**summary, "run": json.loads((out / "run.json").read_text())}


def run_study(model: InsectModel, out: str | Path, aero: str = "qs",
              speeds: Sequence[float] = SPEEDS, n_steps: int | None = None,
              progress: bool = True, executor: SerialExecutor | DaskExecutor | None = None,
              quick: bool = False, preset: str = "default",
              dof: int | None = None) -> dict[str, Any]:
    """Run (or resume) the study with one wing model and write its report into ``out``.

    Tasks finished earlier are read from ``out/tasks`` (:class:`TaskStore`), the others run on
    ``executor`` (default: serially here) and are stored as each finishes. The counts of
    reused and computed tasks of this run go to ``out/run.json`` (not into ``results.json``,
    which a resumed run reproduces exactly). ``quick``: the coarse resolution of
    :func:`resolution` (its own task keys and manifest); ``preset``: the kinematics preset of
    every task (:class:`StudyTask`); ``dof``: with the lateral analysis (:func:`study_tasks`)."""
    study = _open_study(model, out, aero, speeds, n_steps, quick, preset, dof)
    _compute(model, [study], executor, progress, f"study ({aero})")
    return _finish_study(model, study)


def run_paper_study(model: InsectModel, out: str | Path,
                    aeros: Sequence[str] | None = None, speeds: Sequence[float] = SPEEDS,
                    n_steps: int | None = None, quick: bool = False, progress: bool = True,
                    executor: SerialExecutor | DaskExecutor | None = None,
                    extra_sections: Mapping[str, str] | None = None,
                    preset: str = "default", inputs: bool = True,
                    dof: int | None = None) -> dict[str, Any]:
    """The paper's study: every wing model of ``aeros`` (default: those of
    :data:`DEFAULT_MODELS` that are registered) in its own folder ``out/<aero>/``
    (:func:`run_study`), then the combined report of :mod:`insectdyn.study.report` in
    ``out``: ``report.md``, ``results.json``, the paired Tables 1, 2, Fig. 2, 3 and the Floquet
    table. ``quick`` runs the coarse resolution into ``out/quick/`` (never mixed with the
    default one). The report also carries the trim sensitivity of the ``qs`` trims and, with
    the default preset, the calibrated preset's results beside the default's
    (:mod:`insectdyn.study.inputs_report`: its stored units, its runs in ``out/calibrated/``);
    ``inputs=False`` leaves both out (``--no-inputs``).
    ``extra_sections``: more report sections, {title: Markdown}, placed before the assumed
    inputs. ``preset``: ``"default"`` (the sourced kinematics) or ``"calibrated"`` (each wing
    model's preset fitted to the paper's Table 1, ``insectdyn calibrate``), written into
    ``out/calibrated/``. ``dof``: 6 runs the six-degree-of-freedom analysis with every model
    (the lateral modes; by default only with the quasi-steady ones, :func:`study_tasks`), 4
    with none."""
    from insectdyn.study.inputs_report import (
        SENSITIVITY_AERO,
        cheap_calibrated,
        inputs_sections,
        run_sensitivity,
    )
    from insectdyn.study.report import write_paper_report

    if aeros is None:
        aeros = [a for a in DEFAULT_MODELS if a in available_models()]
    for aero in aeros:
        model_class(aero)  # a registered name (ParameterError naming the allowed ones)
    out = Path(out) / "quick" if quick else Path(out)
    if preset != "default":
        out = out / preset
    mains = [_open_study(model, out / a, a, speeds, n_steps, quick, preset, dof)
             for a in aeros]
    # the calibrated preset beside the default: its (cheap) studies in the same batch, so
    # that they fill the workers while the longest UVLM tasks finish
    cals = [_open_study(model, out / "calibrated" / a, a, speeds, n_steps, quick,
                        "calibrated", dof)
            for a in (cheap_calibrated(aeros) if inputs and preset == "default" else [])]
    which = ", ".join(aeros) + ("" if preset == "default" else f"; {preset}")
    _compute(model, mains + cals, executor, progress,
             f"study ({which}{'; calibrated ' + ', '.join(s.aero for s in cals) if cals else ''})")
    sens = next((s for s in mains if s.aero == SENSITIVITY_AERO), None) if inputs else None
    # on Dask, the sensitivity units run on the workers while this process draws the models'
    # reports (one after the other they took a fifth of a --quick study, the main process
    # drawing with both workers idle); serially they run in inputs_sections, after the reports
    pool = (ThreadPoolExecutor(max_workers=1)
            if sens is not None and isinstance(executor, DaskExecutor) else None)
    try:
        pending = None if pool is None else pool.submit(
            run_sensitivity, model, sens.out, sens.tasks, sens.ordered, progress, executor)
        summaries = {s.aero: _finish_study(model, s) for s in mains}
        calibrated = {s.aero: _finish_study(model, s) for s in cals}
        units = None if pending is None else pending.result()
    finally:
        if pool is not None:
            pool.shutdown(wait=False)  # an interrupted study does not wait for the units
    tasks = {aero: study_tasks(aero, speeds, quick, n_steps, preset, dof) for aero in aeros}
    sections, numbers = {}, {}
    if inputs:  # the sensitivity table; the calibrated preset beside the default
        others = {a: study_tasks(a, speeds, quick, n_steps, "calibrated", dof)
                  for a in aeros if a not in calibrated}
        sections, numbers = inputs_sections(model, out, aeros, summaries, tasks, speeds,
                                            calibrated, others, preset, progress, executor,
                                            units)
    return write_paper_report(model, out, summaries, tasks, speeds, quick=quick,
                              extra_sections={**sections, **(extra_sections or {})},
                              extra_results=numbers)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


def wingbeat_figures(model: InsectModel, results: list[dict[str, Any]], out: Path,
                     tasks: Sequence[StudyTask]) -> dict[str, str]:
    """Aerodynamic force over the trimmed wingbeat at the fastest trimmed speed and, for a model
    that draws (its ``frame()``: wing Δp and a wake, the UVLM), its Fig. 2 at mid-downstroke of
    the second wingbeat (the paired Fig. 2 is the combined report's)."""
    done = [(r, t) for r, t in zip(results, tasks, strict=True) if r["trim"]["converged"]]
    if not done:
        return {}
    r, task = done[-1]
    traj, frame = snapshot_frame(model, r["trim"], task)
    speed, label = r["speed"], model_class(task.aero).label
    figures = {}
    if frame is not None and frame.wing_panels is not None and frame.wake_segments is not None:
        figures["fig2"] = str(wake_pressure_snapshot(  # mid-downstroke of the second wingbeat
            np.concatenate(frame.wing_panels), np.concatenate(frame.wing_pressure),
            frame.wake_segments, frame.wake_gamma, out / "fig2_wake_pressure.png",
            body_panels=None if frame.body_panels is None else np.concatenate(frame.body_panels),
            body_cp=None if frame.body_pressure is None else np.concatenate(frame.body_pressure),
            title=f"{label} at {speed:g} m/s, mid-downstroke"))
    f_g = _aero_force_ground(model, traj)
    figures["forces"] = str(force_history(
        (traj.t - traj.t[0]) * r["trim"]["frequency_hz"], f_g * 1e3,
        out / "wingbeat_forces.png", labels=["F_x (forward) [mN]", "F_z (up) [mN]"],
        time_label="t/T [-]",
        title=f"Aerodynamic force over the trimmed wingbeat at {speed:g} m/s ({task.aero})"))
    return figures


def _aero_force_ground(model: InsectModel, traj) -> np.ndarray:
    """Total aerodynamic force (N) in the ground frame, x and z, over a trajectory."""
    import pinocchio as pin

    m = model.pin_model
    d = m.createData()
    out = []
    for q, w in zip(traj.q, traj.wrenches, strict=True):
        pin.forwardKinematics(m, d, q)
        out.append(sum(d.oMi[j].rotation @ w[j, :3] for j in range(1, m.njoints)))
    return np.array(out)[:, [0, 2]]


def _complexes(pairs) -> list[complex]:
    return [complex(a, b) for a, b in pairs]


def _all_eigenvalues(result: dict[str, Any]) -> list[complex]:
    A = np.array(result["stability"]["a_plus"])
    return list(np.linalg.eigvals(A))


def write_report(results: list[dict[str, Any]], out: Path, aero: str = "qs") -> dict[str, Any]:
    """Table 1 and Table 2 analogues (Markdown, CSV), Fig. 3 analogue (PNG); returns the
    summary that :func:`run_study` writes to ``results.json``."""
    label = model_class(aero).label if aero in available_models() else aero
    body = has_body(aero)
    wing = f"`{aero}`, {label} wings {'with' if body else 'without'} body aerodynamics"
    rows = []
    for r in results:
        t = r["trim"]
        paper = next((p for p in PAPER_TABLE1 if not p["body"] and p["u_e"] == r["speed"]), None)
        paper_b = next((p for p in PAPER_TABLE1 if p["body"] and p["u_e"] == r["speed"]), None)
        modes = r.get("stability", {}).get("modes", [])
        rows.append({
            "u_e": r["speed"], "f_hz": t["frequency_hz"], "phi_mean_deg": t["phi_mean_deg"],
            "alpha_mean_deg": t["alpha_mean_deg"], "residual": t["residual"],
            "converged": t["converged"], "trim_method": t["method"], "body": body,
            "mark": task_status(r)["mark"],
            "paper_f_hz": paper and paper["f_hz"], "paper_phi_mean_deg": paper and
            paper["phi_mean_deg"], "paper_alpha_mean_deg": paper and paper["alpha_mean_deg"],
            "paper_body_f_hz": paper_b and paper_b["f_hz"],
            "paper_body_phi_mean_deg": paper_b and paper_b["phi_mean_deg"],
            "paper_body_alpha_mean_deg": paper_b and paper_b["alpha_mean_deg"],
            "modes": "; ".join(f"{m['name']} ({'stable' if m['stable'] else 'unstable'})"
                               for m in modes) or r.get("error", ""),
            "note": r.get("error", ""),
        })
    _write_table1(rows, out, wing)
    cases, averaged = [], []
    for r in results:
        if "stability" not in r:
            continue
        if task_status(r)["mark"]:
            averaged.append(f"{r['speed']:g}")
        case = {"u_e": r["speed"], "without_body": _all_eigenvalues(r)}
        if "floquet" in r:
            case["third"] = _complexes(r["floquet"]["floquet"]["exponents_per_period"])
        cases.append(case)
    figures = {}
    if cases:
        figures["eigenvalue_map"] = str(eigenvalue_map(
            cases, out / "fig3_eigenvalues.png", third_label="Floquet exponents per wingbeat",
            title=f"A⁺ eigenvalues ({aero}) and Floquet exponents" + (
                f"; † averaged trim at {', '.join(averaged)} m/s" if averaged else "")))
    # the periodic-orbit trims only: an averaged one is in the tables, marked
    trimmed = [{k: row[k] for k in ("u_e", "f_hz", "phi_mean_deg", "alpha_mean_deg", "body")}
               for row in rows if row["converged"] and not row["mark"]]
    if trimmed:
        figures["trim"] = str(trim_table_plot(trimmed, out / "table1_trim.png"))
    table2 = _write_table2(results, out, wing)
    summary = {"rows": rows, "table2": table2, "figures": figures, "tasks": results}
    return summary


def _fmt(x: Any, nd: int = 2, mark: str = "") -> str:
    return "–" if x is None else f"{x:.{nd}f}{mark}"


def _write_table1(rows: list[dict[str, Any]], out: Path, wing: str) -> None:
    with (out / "table1.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = ["# Table 1 — trimmed flight parameters", "",
             f"Ours: hawkmoth, {wing}. "
             "Paper: ICAS 2016 Table 1, without (with) body aerodynamics. The paired "
             "comparison is the study folder's table1_pairs.md.", "",
             "| u_e m/s | f Hz ours | f Hz paper | φ̄ deg ours | φ̄ deg paper | ᾱ deg ours | "
             "ᾱ deg paper | trim, residual | modes (ours, cycle-averaged) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['u_e']:.1f} | {_fmt(r['f_hz'], mark=r['mark'])} | {_fmt(r['paper_f_hz'])} "
            f"({_fmt(r['paper_body_f_hz'])}) | {_fmt(r['phi_mean_deg'], mark=r['mark'])} | "
            f"{_fmt(r['paper_phi_mean_deg'])} ({_fmt(r['paper_body_phi_mean_deg'])}) | "
            f"{_fmt(r['alpha_mean_deg'], mark=r['mark'])} | {_fmt(r['paper_alpha_mean_deg'])} "
            f"({_fmt(r['paper_body_alpha_mean_deg'])}) | {r['trim_method']}, "
            f"{r['residual']:.1e}{' (' + r['note'] + ')' if r['note'] else ''} | {r['modes']} |")
    (out / "table1.md").write_text("\n".join(lines) + "\n")


def _write_table2(results: list[dict[str, Any]], out: Path, wing: str) -> dict[str, Any]:
    """Eigenvectors at 4 m/s (δΘ = 1), ours beside the paper's."""
    r4 = next((r for r in results if r["speed"] == 4.0), None)
    if r4 is None:
        return {}
    ours = [(m["name"], m["eigenvalue"], m["eigenvector"])
            for m in r4.get("stability", {}).get("modes", [])]
    paper = paper_table2_eigenvalues(with_body=False)
    lines = ["# Table 2 — eigenvectors at 4.0 m/s (δΘ = 1)", "",
             f"Ours ({wing}) beside the paper's Table 2 without body "
             "aerodynamics (both columns: the study folder's table2_pairs.md). The paper's "
             "columns are read by their δq⁺ = λ⁺ row (see "
             "insectdyn.reference.paper.PAPER_TABLE2).", ""]
    mark = task_status(r4)["mark"] if "trim" in r4 else ""
    if ours and mark:
        lines += [f"{mark} {task_status(r4)['note']}.", ""]
    if ours:
        lines += ["| mode (ours) | λ⁺ | δu⁺ | δw⁺ | δq⁺ | δΘ |", "|---|---|---|---|---|---|"]
    else:
        lines.append(f"Ours: none, no trimmed flight at 4.0 m/s ({r4.get('error', 'no trim')}).")

    def c(z) -> str:
        z = complex(*z) if isinstance(z, list | tuple) else complex(z)
        return f"{z.real:.4f}" if abs(z.imag) < 1e-12 else f"{z.real:.4f} ± {abs(z.imag):.4f}i"

    for name, lam, vec in ours:
        lines.append(f"| {name}{mark} | {c(lam)} | " + " | ".join(c(x) for x in vec) + " |")
    lines += ["", "| mode (paper) | λ⁺ | δu⁺ | δw⁺ | δq⁺ | δΘ |", "|---|---|---|---|---|---|"]
    for col in PAPER_TABLE2["columns"].values():
        vec = col["without_body"]
        lines.append(f"| {col['kind']} | {c(vec[2])} | " + " | ".join(c(x) for x in vec) + " |")
    (out / "table2.md").write_text("\n".join(lines) + "\n")
    return {"ours": [{"name": n, "eigenvalue": lam, "eigenvector": v} for n, lam, v in ours],
            "paper_eigenvalues": {k: [v.real, v.imag] for k, v in paper.items()}}


def check_speeds(speeds: Sequence[float]) -> list[float]:
    out = []
    for s in speeds:
        if not (isinstance(s, int | float) and math.isfinite(s) and 0 <= s <= 4):
            raise ParameterError(f"speeds: {s!r} out of allowed range [0, 4] m/s")
        out.append(float(s))
    return out


__all__ = ["DEFAULT_MODELS", "PAPER_MODELS", "QUICK_OPTIONS", "SPEEDS", "check_speeds",
           "resolution", "run_paper_study", "run_study", "study_tasks", "write_report"]
