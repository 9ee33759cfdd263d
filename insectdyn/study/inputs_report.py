"""The study's report sections on its inputs: the trim sensitivity (issue 11) and the
calibrated preset beside the default one (issue 13).

- **Sensitivity of the trim**: at every study speed, the derivatives of the ``qs`` periodic trim
  (f, φ̄, ᾱ) with respect to every assumed input that :func:`insectdyn.trim_sensitivity`
  supports by default (implicit-function derivatives through the CasADi trim,
  dz/dθ = −G_z⁻¹ G_θ: a few seconds a speed, no re-trim), and per input how much of the φ̄ gap
  to the paper it can close alone inside its range
  (:meth:`~insectdyn.flight.sensitivity.SensitivityResult.reach_toward`). Each speed is a stored
  unit: a :class:`~insectdyn.study.store.TaskStore` in ``<study>/qs/sensitivity/`` whose
  manifest is the ``qs`` study's (version, model, resolution) plus the inputs, each unit keyed
  by the study task whose trim it differentiates (so by speed, resolution and preset). A unit is
  written as soon as it is computed and reused on a rerun; another resolution or preset never
  shares a file. Their counts of this run go to ``qs/sensitivity/run.json``.
- **Calibrated preset**: the study's cheap wing models (those with a CasADi form, ``qs`` and
  ``qs+body``) run again with the ``calibrated-<wing>`` section of ``kinematics_presets.toml``
  into ``calibrated/<aero>/``, the folders that ``insectdyn reproduce --preset calibrated``
  writes, so either run reuses the other's tasks. An expensive model (``uvlm``) whose wings have
  a section is opt-in (``--preset calibrated``): its column shows what such a run stored, and
  says so where there is nothing. A wing model without a section is said to have none. The
  calibrated preset is fitted to the paper's Table 1 (``insectdyn calibrate``), not measured;
  the report says so beside its numbers.
"""

from __future__ import annotations

import csv
import json
import sys
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from insectdyn.aero import model_class
from insectdyn.errors import ConvergenceError
from insectdyn.flight.results import TrimResult
from insectdyn.flight.sensitivity import DEFAULT_INPUTS, UNITS, trim_sensitivity
from insectdyn.kinematics.presets import (
    preset_columns,
    preset_ranges,
    preset_section,
    preset_speeds,
)
from insectdyn.model.urdf import InsectModel
from insectdyn.study.executor import DaskExecutor, SerialExecutor
from insectdyn.study.progress import StudyProgress
from insectdyn.study.report import (
    MISSING,
    PAIRS,
    QUANTITIES,
    _member,
    _num,
    _paper,
    table1_rows,
    task_status,
)
from insectdyn.study.store import MANIFEST, TaskStore, study_manifest, write_atomic
from insectdyn.study.tasks import StudyTask, calibrated_preset

SENSITIVITY_AERO = "qs"
"""The model whose trim sensitivity the study reports: the CasADi path (exact G_z, cheap)."""

SENSITIVITY_TITLE = "Sensitivity of the trim"
CALIBRATED_TITLE = "Calibrated preset beside the default (fitted, not measured)"

OUTPUTS = (("d_phi_mean_deg", "dφ̄/dθ (deg per unit input)"),
           ("d_frequency_hz", "df/dθ (Hz per unit input)"),
           ("d_alpha_mean_deg", "dᾱ/dθ (deg per unit input)"))


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


# --------------------------------------------------------------------------------------------
# sensitivity units
# --------------------------------------------------------------------------------------------


def sensitivity_manifest(model: InsectModel, task: StudyTask) -> dict[str, Any]:
    """The manifest of a study's sensitivity units: its model's study manifest (version, insect
    model, resolution) plus what the units compute."""
    return {**study_manifest(model, task.aero, task.n_steps, dict(task.options),
                             task.resolution),
            "unit": "trim_sensitivity", "inputs": list(DEFAULT_INPUTS)}


def sensitivity_unit(model: InsectModel, task: StudyTask, trim: dict[str, Any]
                     ) -> dict[str, Any]:
    """The sensitivity of the periodic trim ``trim`` (a study task's, as stored) to the default
    inputs of :func:`insectdyn.trim_sensitivity`, with each input's reach toward the paper's
    no-body φ̄ at the speed (``None`` at a speed the paper does not tabulate)."""
    paper = _paper(task.speed, False, "phi_mean_deg")
    try:
        sens = trim_sensitivity(model, TrimResult.from_dict(trim), preset=task.preset)
    except (ConvergenceError, np.linalg.LinAlgError) as exc:  # a singular G_z: recorded
        return {"speed": task.speed, "aero": task.aero, "trim": None, "rows": [],
                "preset": task.preset, "error": f"sensitivity failed ({exc})"}
    reach = sens.reach_toward(paper) if paper is not None else dict.fromkeys(DEFAULT_INPUTS)
    return {**sens.to_dict(), "preset": task.preset, "paper_phi_mean_deg": paper,
            "phi_reach_toward_paper_deg": reach}


def _periodic(result: dict[str, Any] | None) -> bool:
    return bool(result and result["trim"].get("converged")
                and result["trim"].get("method") == "periodic"
                and "periodic_trim_failed" not in result)


def _sensitivity_work(model: InsectModel, task: StudyTask, trims: Mapping[str, dict[str, Any]],
                      progress=None) -> dict[str, Any]:
    """One sensitivity unit as an executor's work (module level: it pickles for Dask)."""
    if progress is not None:
        progress("implicit derivatives")
    return sensitivity_unit(model, task, trims[task.key])


def run_sensitivity(model: InsectModel, folder: Path, tasks: Sequence[StudyTask],
                    results: Sequence[dict[str, Any]], progress: bool = True,
                    executor: SerialExecutor | DaskExecutor | None = None,
                    ) -> list[dict[str, Any]]:
    """The sensitivity unit of each task of one model's study (folder ``folder``, results as
    stored) with a converged periodic trim, read from ``folder/sensitivity`` where a run
    stored it, else computed on ``executor`` (default: here) and stored at once; a task
    without one gets a unit naming why (not stored: nothing was computed)."""
    store = TaskStore(folder / "sensitivity", sensitivity_manifest(model, tasks[0]),
                      warn=_stderr)
    units: dict[str, dict[str, Any]] = {}
    todo = []
    for task, result in zip(tasks, results, strict=True):
        if not _periodic(result):
            units[task.key] = {"speed": task.speed, "aero": task.aero, "trim": None,
                               "rows": [], "error": "no converged periodic trim ("
                               + (task_status(result)["note"] or "no trim") + ")"}
        elif (got := store.load(task)) is not None:
            units[task.key] = got
        else:
            todo.append((task, result))
    n = sum(_periodic(r) for r in results)
    bar = StudyProgress(n, n - len(todo), f"sensitivity ({tasks[0].aero})", enabled=progress)
    work = partial(_sensitivity_work, trims={t.key: r["trim"] for t, r in todo})
    try:
        for task, unit in (executor or SerialExecutor()).run(model, [t for t, _ in todo],
                                                              bar.stage, work):
            units[task.key] = store.save(task, unit)
            bar.done(task.key)
    finally:
        bar.close()
    write_atomic(store.folder / "run.json",
                 json.dumps({"units": n, "reused": n - len(todo), "computed": len(todo)}))
    return [units[t.key] for t in tasks]


# --------------------------------------------------------------------------------------------
# sensitivity tables
# --------------------------------------------------------------------------------------------


def _g(x: float | None, fmt: str = "+.4g") -> str:
    return "–" if x is None else format(x + 0.0, fmt)  # + 0.0: no "-0"


def _per(name: str) -> str:
    unit = UNITS[name]
    return f"{name} (1 {unit})"


def sensitivity_markdown(units: Sequence[dict[str, Any]], preset: str) -> str:
    """The derivative tables (dφ̄, df, dᾱ per input and speed) and the table "φ̄ gap and what
    each input can close inside its range", with a generated line per speed."""
    done = [u for u in units if u["rows"]]
    if not done:
        return f"{MISSING} No sensitivity: " + "; ".join(
            f"{u['speed']:g} m/s {u.get('error', '')}" for u in units) + "."
    head = "| input (per unit) | " + " | ".join(f"{u['speed']:g} m/s" for u in units) + " |"
    rule = "|---|" + "---|" * len(units)
    trims = "; ".join(f"{u['speed']:g} m/s: f {u['trim']['frequency_hz']:.2f} Hz, φ̄ "
                      f"{u['trim']['phi_mean_deg']:.2f}°, ᾱ {u['trim']['alpha_mean_deg']:.2f}°"
                      for u in done)
    lines = [f"`{SENSITIVITY_AERO}` periodic trims of this study (preset `{preset}`; {trims}). "
             "Implicit derivatives, `insectdyn.trim_sensitivity`: dz/dθ = −G_z⁻¹ G_θ at the "
             "trim, G_z exact (CasADi through the RK4 wingbeat map), G_θ a central difference "
             "of G at the fixed trim. Hinge x is measured from the nose toward the tail: "
             "d/d(x_cg behind the hinge) = −d/d(hinge_x), d/d(z_cg below the hinge) = "
             "+d/d(hinge_z). The sweep trend k (Φ(u) = Φ(0) + k u) is u · d/dΦ. All numbers in "
             "`results.json` (`sensitivity`) and `sensitivity_qs.csv`.", ""]
    for key, title in OUTPUTS:
        lines += [title, "", head, rule]
        for name in DEFAULT_INPUTS:
            cells = [_g(_row(u, name)[key]) if u["rows"] else MISSING for u in units]
            lines.append(f"| {_per(name)} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["φ̄ gap and what each input can close inside its range (the most φ̄ moves toward "
              "the paper's no-body φ̄ when that input alone goes to the edge of its range, to "
              "first order; – : no range)", "",
              f"| speed | {SENSITIVITY_AERO} φ̄ | paper φ̄ | gap | " + " | ".join(DEFAULT_INPUTS)
              + " |", "|---|---|---|---|" + "---|" * len(DEFAULT_INPUTS)]
    notes = []
    for u in units:
        if not u["rows"]:
            lines.append(f"| {u['speed']:g} | {MISSING} | | | " + " | ".join(
                [MISSING] * len(DEFAULT_INPUTS)) + " |")
            notes.append(f"- {MISSING} {u['speed']:g} m/s: {u.get('error', '')}.")
            continue
        phi, paper = u["trim"]["phi_mean_deg"], u.get("paper_phi_mean_deg")
        gap = None if paper is None else paper - phi
        reach = u.get("phi_reach_toward_paper_deg") or {}
        lines.append(f"| {u['speed']:g} | {phi:.2f} | {_g(paper, '.2f')} | {_g(gap, '+.2f')} | "
                     + " | ".join(_g(reach.get(n), "+.2f") for n in DEFAULT_INPUTS) + " |")
        if gap is not None:
            notes.append(_gap_note(u["speed"], gap, reach))
    return "\n".join(lines + [""] + notes)


def _row(unit: dict[str, Any], name: str) -> dict[str, Any]:
    return next(r for r in unit["rows"] if r["name"] == name)


def _gap_note(speed: float, gap: float, reach: Mapping[str, float | None]) -> str:
    ranked = sorted(((r, n) for n, r in reach.items() if r is not None), reverse=True)
    top = ", ".join(f"{n} {r:+.2f}°" for r, n in ranked[:3])
    closing = [n for r, n in ranked if r >= abs(gap)]
    who = closing[0] if len(closing) == 1 else f"any one of {', '.join(closing)}"
    tail = (f"closed by {who} alone inside its range" if closing
            else "no single input closes it inside its range")
    return f"- {speed:g} m/s: gap {gap:+.2f}°; largest reach {top}; {tail}."


def write_sensitivity_csv(units: Sequence[dict[str, Any]], path: Path) -> None:
    """One row per speed and input: value, range, the three derivatives, the reach toward the
    paper's φ̄, the trim's and the paper's φ̄, how it was computed."""
    fields = ["u_e", "input", "value", "unit", "range_lo", "range_hi", "d_frequency_hz",
              "d_phi_mean_deg", "d_alpha_mean_deg", "phi_reach_toward_paper_deg",
              "trim_phi_mean_deg", "paper_phi_mean_deg", "how"]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for u in units:
            reach = u.get("phi_reach_toward_paper_deg") or {}
            for r in u["rows"]:
                rng = r["range"] or [None, None]
                w.writerow({"u_e": u["speed"], "input": r["name"], "value": r["value"],
                            "unit": r["unit"], "range_lo": rng[0], "range_hi": rng[1],
                            "d_frequency_hz": r["d_frequency_hz"],
                            "d_phi_mean_deg": r["d_phi_mean_deg"],
                            "d_alpha_mean_deg": r["d_alpha_mean_deg"],
                            "phi_reach_toward_paper_deg": reach.get(r["name"]),
                            "trim_phi_mean_deg": u["trim"]["phi_mean_deg"],
                            "paper_phi_mean_deg": u.get("paper_phi_mean_deg"),
                            "how": r["how"]})


# --------------------------------------------------------------------------------------------
# the calibrated preset
# --------------------------------------------------------------------------------------------


def calibrated_section(aero: str) -> dict[str, Any] | None:
    """The calibrated preset section of ``aero``'s wings in the package's preset file
    (:func:`~insectdyn.study.tasks.calibrated_preset`), or ``None``."""
    return preset_section(calibrated_preset(aero))


def cheap_calibrated(aeros: Sequence[str]) -> list[str]:
    """The models of ``aeros`` that the default study also runs with the calibrated preset:
    those whose wings have a ``calibrated-<wing>`` section and that have a CasADi form (a trim
    in seconds); the others (the UVLM) are opt-in through ``--preset calibrated``."""
    return [a for a in aeros if model_class(a).has_casadi_form
            and calibrated_section(a) is not None]


def _stored(model: InsectModel, folder: Path, tasks: Sequence[StudyTask]
            ) -> dict[str, Any] | None:
    """What an earlier ``--preset calibrated`` run stored in ``folder`` (the finished tasks
    under this study's manifest), without computing anything; ``None`` if nothing."""
    path = folder / MANIFEST
    first = tasks[0]
    manifest = study_manifest(model, first.aero, first.n_steps, dict(first.options),
                              first.resolution)
    try:
        if json.loads(path.read_text()) != manifest:
            return None
    except (OSError, ValueError):
        return None
    store = TaskStore(folder, manifest, warn=_stderr)
    found = [r for t in tasks if (r := store.load(t)) is not None]
    return {"tasks": found} if found else None


def flag_rows(section: Mapping[str, Any], speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Per study speed, the calibrated section's own record: its fitted columns (default →
    calibrated, inside the default columns' literature range or at a bound, as
    :func:`insectdyn.flight.calibrate.fit_speed` counts it), ``fit_residual`` (trim minus
    paper) and ``reproduces_paper``; ``None`` at a speed that is not a preset speed."""
    sp = [float(s) for s in preset_speeds()]
    ranges = preset_ranges()
    fitted = [k for k, v in section.items() if isinstance(v, dict) and "value" in v]
    residual = section.get("fit_residual", {})
    rep = section.get("reproduces_paper")
    rows = []
    for s in speeds:
        if s not in sp:
            rows.append({"u_e": s, "reproduces_paper": None, "at_bound": None, "inputs": None,
                         "fit_residual": None})
            continue
        i, default = sp.index(s), preset_columns(s)
        inputs, at_bound = {}, []
        for k in fitted:
            x = float(section[k]["value"][i])
            lo, hi = float(ranges[k].lo[i]), float(ranges[k].hi[i])
            inputs[k] = {"default": default[k], "calibrated": x, "range": [lo, hi]}
            if min(x - lo, hi - x) <= 1e-9 * max(1.0, abs(x)):
                at_bound.append(k)
        rows.append({"u_e": s, "reproduces_paper": None if rep is None else bool(rep[i]),
                     "at_bound": at_bound, "inputs": inputs,
                     "fit_residual": {k: v[i] for k, v in residual.items()}})
    return rows


def calibrated_comparison(pair: tuple[str, str], default: Mapping[str, dict[str, Any]],
                          calibrated: Mapping[str, dict[str, Any] | str],
                          speeds: Sequence[float]) -> dict[str, Any]:
    """One wing model pair: per speed and quantity the paper, the default and the calibrated
    preset without (with) body and the body effects Δ; the section's flags. ``calibrated``:
    the calibrated summaries by model, or why a model has none (a sentence)."""
    wing = pair[0]
    section = calibrated_section(wing)
    if section is None:
        return {"section": None, "note": f"no `calibrated-{wing}` section in "
                "kinematics_presets.toml (`insectdyn calibrate --aero "
                f"{wing}` writes one): no calibrated columns for this pair"}

    def member(aero, summaries, why):
        m = _member(aero, {k: v for k, v in summaries.items() if isinstance(v, dict)}, speeds)
        if isinstance(why.get(aero), str):
            m["state"] = why[aero]
        return m

    d = table1_rows(member(pair[0], default, {}), member(pair[1], default, {}), speeds)
    c0, c1 = member(pair[0], calibrated, calibrated), member(pair[1], calibrated, calibrated)
    c = table1_rows(c0, c1, speeds)
    rows = []
    for a, b in zip(d, c, strict=True):
        rows.append({"u_e": a["u_e"], "quantity": a["quantity"],
                     "paper_without": a["paper_without"], "paper_with": a["paper_with"],
                     "body_effect_paper": a["body_effect_paper"],
                     **{f"default_{k}": a[k] for k in ("ours_without", "ours_with",
                                                       "mark_without", "mark_with",
                                                       "body_effect_ours")},
                     **{f"calibrated_{k}": b[k] for k in ("ours_without", "ours_with",
                                                          "mark_without", "mark_with",
                                                          "body_effect_ours")}})
    states = {m["aero"]: m["state"] for m in (c0, c1)}
    return {"section": f"calibrated-{wing}", "provenance": section.get("provenance", ""),
            "rows": rows, "flags": flag_rows(section, speeds), "calibrated_states": states}


def _pair_cells(r: dict[str, Any], side: str) -> str:
    m0, m1 = r[f"{side}_mark_without"], r[f"{side}_mark_with"]
    return f"{_num(r[f'{side}_ours_without'], m0)} ({_num(r[f'{side}_ours_with'], m1)})"


def calibrated_markdown(pairs: Mapping[str, dict[str, Any]]) -> str:
    lines = ["The calibrated preset's kinematic inputs are **fitted** to the paper's no-body "
             "Table 1 (`insectdyn calibrate`, inside their literature ranges), **not "
             "measured**: its no-body column matches the paper by construction where "
             "`reproduces_paper` is true, and elsewhere stays off by the fit's residual; its "
             "with-body column and body effect Δ are then a prediction of the body's effect "
             "from a baseline close to the paper's. Calibrated runs: `calibrated/<aero>/` "
             "(shared with `insectdyn reproduce --preset calibrated`).", ""]
    labels = {k: lab for k, lab, _ in QUANTITIES}
    for key, p in pairs.items():
        lines += [f"### {key}", ""]
        if p["section"] is None:
            lines += [f"{MISSING} {p['note']}.", ""]
            continue
        lines += [f"`{p['section']}`: {p['provenance']}", "",
                  "| u_e m/s | quantity | paper without (with) | default without (with) | "
                  "calibrated without (with) | Δ paper | Δ default | Δ calibrated |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in p["rows"]:
            lines.append(
                f"| {r['u_e']:.1f} | {labels[r['quantity']]} | {_num(r['paper_without'])} "
                f"({_num(r['paper_with'])}) | {_pair_cells(r, 'default')} | "
                f"{_pair_cells(r, 'calibrated')} | {_num(r['body_effect_paper'], sign=True)} | "
                f"{_num(r['default_body_effect_ours'], sign=True)} | "
                f"{_num(r['calibrated_body_effect_ours'], sign=True)} |")
        states = [f"`{a}` calibrated: {s}" for a, s in p["calibrated_states"].items()
                  if s != "run"]
        if states:
            lines += ["", *(f"- {MISSING} {s}." for s in states)]
        lines += ["", f"Flags of `{p['section']}` (read from the preset file):", "",
                  "| u_e m/s | reproduces_paper | at bound | fit residual f, φ̄, ᾱ (trim − "
                  "paper) | inputs default → calibrated [range] |", "|---|---|---|---|---|"]
        for f in p["flags"]:
            if f["inputs"] is None:
                lines.append(f"| {f['u_e']:.1f} | – | – | – | not a preset speed |")
                continue
            res = f["fit_residual"]
            res_txt = ", ".join(_g(res.get(k), "+.3g") for k in
                                ("f_hz", "phi_mean_deg", "alpha_mean_deg"))
            moved = "; ".join(f"{k} {v['default']:g} → {v['calibrated']:.2f} "
                              f"[{v['range'][0]:g}, {v['range'][1]:g}]"
                              for k, v in f["inputs"].items())
            rep = {None: "–", True: "yes", False: "no"}[f["reproduces_paper"]]
            lines.append(f"| {f['u_e']:.1f} | {rep} | {', '.join(f['at_bound']) or 'none'} | "
                         f"{res_txt} | {moved} |")
        lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the study's hook
# --------------------------------------------------------------------------------------------


def inputs_sections(model: InsectModel, out: Path, aeros: Sequence[str],
                    summaries: Mapping[str, dict[str, Any]],
                    tasks: Mapping[str, Sequence[StudyTask]], speeds: Sequence[float],
                    calibrated: Mapping[str, dict[str, Any]] | None = None,
                    calibrated_tasks: Mapping[str, Sequence[StudyTask]] | None = None,
                    preset: str = "default", progress: bool = True,
                    executor: SerialExecutor | DaskExecutor | None = None,
                    units: Sequence[dict[str, Any]] | None = None,
                    ) -> tuple[dict[str, str], dict[str, Any]]:
    """The two sections as ({title: Markdown}, {key: numbers for results.json}); runs the
    sensitivity units (:func:`run_sensitivity`; ``units``: those the caller ran already, of
    the ``SENSITIVITY_AERO`` tasks in order) and writes their CSV into ``out``.

    ``calibrated``: the calibrated studies the caller ran (:func:`cheap_calibrated`, with the
    default preset); ``calibrated_tasks``: the calibrated tasks of the other models of the
    pairs, whose stored results (an earlier ``--preset calibrated`` run) are shown."""
    speeds = [float(s) for s in speeds]
    sections: dict[str, str] = {}
    numbers: dict[str, Any] = {}
    aero = SENSITIVITY_AERO
    if aero in summaries:
        if units is None:
            units = run_sensitivity(model, out / aero, tasks[aero], summaries[aero]["tasks"],
                                    progress, executor)
        write_sensitivity_csv(units, out / f"sensitivity_{aero}.csv")
        sections[SENSITIVITY_TITLE] = sensitivity_markdown(units, tasks[aero][0].preset)
        numbers["sensitivity"] = {"aero": aero, "preset": tasks[aero][0].preset,
                                  "inputs": list(DEFAULT_INPUTS), "units": units,
                                  "csv": f"sensitivity_{aero}.csv"}
    else:
        sections[SENSITIVITY_TITLE] = (f"{MISSING} `{aero}` not run (not in --aero): the "
                                       "sensitivity is that of its trims.")
        numbers["sensitivity"] = {"aero": aero, "state": "not run (not in --aero)"}
    if preset != "default":
        sections[CALIBRATED_TITLE] = (f"This study ran with the `{preset}` preset (its Table 1 "
                                      "above; fitted, not measured); the default study's "
                                      "report.md sets it beside the default preset.")
        numbers["calibrated_preset"] = {"note": f"this study is the {preset} preset's"}
        return sections, numbers
    runs: dict[str, dict[str, Any] | str] = dict(calibrated or {})
    pairs = {}
    for pair in PAIRS:
        if not set(pair) & set(aeros):
            continue
        for a in pair:
            if a in runs or calibrated_section(a) is None:
                continue
            if a not in aeros:
                runs[a] = "not run (not in --aero)"
                continue
            # an expensive model: what a --preset calibrated run stored, computed only there
            stored = _stored(model, out / "calibrated" / a, (calibrated_tasks or {})[a])
            runs[a] = stored if stored is not None else (
                "not run: opt-in, its trims take minutes (`insectdyn reproduce --preset "
                f"calibrated --aero {a}`)")
        pairs[f"{pair[0]} / {pair[1]}"] = calibrated_comparison(pair, summaries, runs, speeds)
    sections[CALIBRATED_TITLE] = calibrated_markdown(pairs)
    numbers["calibrated_preset"] = pairs
    return sections, numbers


__all__ = ["CALIBRATED_TITLE", "SENSITIVITY_AERO", "SENSITIVITY_TITLE", "calibrated_comparison",
           "calibrated_section", "cheap_calibrated", "flag_rows", "inputs_sections",
           "run_sensitivity", "sensitivity_manifest", "sensitivity_markdown",
           "sensitivity_unit", "write_sensitivity_csv"]
