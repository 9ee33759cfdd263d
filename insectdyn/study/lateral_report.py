"""The study's lateral-directional section: the six-degree-of-freedom modes per speed and model,
without and with body (issue 12).

Each task run with the lateral analysis (:attr:`insectdyn.study.tasks.StudyTask.lateral`) holds
``stability6`` (``insectdyn.stability(..., dof=6)``: the 8×8 A⁺ with the modes named by
eigenvector content, :func:`insectdyn.flight.lateral.name_modes`) and, at a periodic-orbit trim,
``floquet6`` (the 8×8 monodromy, its antisymmetric block's exponents per wingbeat).
:func:`lateral_section` turns them into the report's "Lateral-directional modes" section: per
model a table of the lateral modes (λ⁺ per wingbeat) beside the antisymmetric Floquet exponents,
per wing model pair the body's effect on each lateral mode, and one lateral eigenvalue figure
per speed without (blue) and with (red) body (:func:`insectdyn.viz.lateral_figures.
lateral_eigenvalue_map`, the style of the paper's Fig. 3).

The marks are the report's (:func:`insectdyn.study.marks.task_status`): ``†`` a value at the
averaged trim (the periodic-orbit trim did not converge; no Floquet analysis then), ``—`` no
number, with the reason in the notes (no trim, a failed 6-dof solve, or a model run without the
lateral analysis: ``insectdyn reproduce --dof 6``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from insectdyn.flight.lateral import LATERAL, STATE_NAMES_6
from insectdyn.study.marks import MISSING, NO_SHIFT, eigen_status, pair_title
from insectdyn.study.marks import as_complex as _complex
from insectdyn.study.marks import format_complex as _cfmt
from insectdyn.study.marks import member_status as _status

_LATERAL_STATES = {STATE_NAMES_6[i] for i in LATERAL}


def lateral_modes(result: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """The lateral modes of a task's ``stability6`` (name, λ⁺ as [re, im], stable), in the
    order of :func:`~insectdyn.flight.lateral.name_modes`; empty without one."""
    st = (result or {}).get("stability6")
    if st is None:
        return []
    return [{"name": m["name"], "eigenvalue": m["eigenvalue"], "stable": m["stable"]}
            for m in st["modes"] if m["normalised_by"] in _LATERAL_STATES]


def lateral_status(member: dict[str, Any], speed: float) -> dict[str, Any]:
    """The task's mark and note (:func:`~insectdyn.study.marks.task_status`) for its lateral
    numbers: ``—`` also where the trim stands but the 6-dof analysis is missing or failed."""
    st = dict(_status(member, speed))
    r = member["results"][speed]
    if st["mark"] == MISSING:
        return st
    if "stability6" not in r:
        st["mark"] = MISSING
        st["note"] = r.get("lateral_error") or r.get("error") or (
            "no 6-dof analysis (opt-in for a model without a CasADi form: "
            "insectdyn reproduce --dof 6)")
    elif "lateral_error" in r:  # the stability stands, the Floquet solve failed
        st["note"] = "; ".join(filter(None, [st["note"], r["lateral_error"]]))
    return eigen_status(st, r, "stability6")


def lateral_rows(member: dict[str, Any], speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Per speed: the lateral modes, the antisymmetric Floquet exponents per wingbeat (``None``
    without a periodic orbit), the cross-derivatives' relative size, mark and note."""
    rows = []
    for s in speeds:
        st = lateral_status(member, s) if member["state"] == "run" else _status(member, s)
        r = member["results"][s] or {}
        fl = r.get("floquet6")
        rows.append({
            "u_e": s, "aero": member["aero"], "mark": st["mark"], "note": st["note"],
            "modes": lateral_modes(r) if st["mark"] != MISSING else [],
            "floquet_antisymmetric": None if fl is None or st["mark"] == MISSING
            else fl["antisymmetric"]["exponents_per_period"],
            "cross_relative": None if st["mark"] == MISSING
            else r["stability6"]["cross_derivatives"]["relative"]})
    return rows


def lateral_body_effect(rows0: list[dict[str, Any]], rows1: list[dict[str, Any]]
                        ) -> list[dict[str, Any]]:
    """Per speed and lateral mode (by name): λ⁺ without and with body, Δ = with − without and
    whether the body makes the mode more or less stable (the sign of Δ Re λ⁺; "unchanged"
    below :data:`~insectdyn.study.marks.NO_SHIFT` of |λ⁺|, the trims' tolerance level)."""
    out = []
    for r0, r1 in zip(rows0, rows1, strict=True):
        m0 = {m["name"]: _complex(m["eigenvalue"]) for m in r0["modes"]}
        m1 = {m["name"]: _complex(m["eigenvalue"]) for m in r1["modes"]}
        for name in list(m0) + [n for n in m1 if n not in m0]:
            a, b = m0.get(name), m1.get(name)
            d = None if a is None or b is None else b - a
            out.append({
                "u_e": r0["u_e"], "mode": name,
                "without": None if a is None else [a.real, a.imag],
                "with": None if b is None else [b.real, b.imag],
                "delta": None if d is None else [d.real, d.imag],
                "effect": None if d is None else (
                    "unchanged" if abs(d) < NO_SHIFT * abs(a)
                    else "more stable" if d.real < 0 else "less stable"),
                "mark": "".join(sorted({c for c in r0["mark"] + r1["mark"] if c != MISSING}))})
    return out


def _modes_cell(row: dict[str, Any]) -> str:
    if row["mark"] == MISSING:
        return MISSING
    return "; ".join(f"{m['name']} {'' if m['stable'] else '**'}{_cfmt(m['eigenvalue'], 3)}"
                     f"{'' if m['stable'] else '**'}{row['mark']}" for m in row["modes"])


def _floquet_cell(row: dict[str, Any]) -> str:
    exps = row["floquet_antisymmetric"]
    if exps is None:
        return MISSING
    seen, cells = set(), []
    for z in exps:  # one entry per conjugate pair, the unstable in bold
        z = _complex(z)
        if (round(z.real, 9), round(abs(z.imag), 9)) in seen:
            continue
        seen.add((round(z.real, 9), round(abs(z.imag), 9)))
        cells.append(f"**{_cfmt(z, 3)}**" if z.real > 0 else _cfmt(z, 3))
    return "; ".join(cells)


def _figures(pair, rows: Mapping[str, list[dict[str, Any]]], speeds: Sequence[float],
             out: Path) -> dict[str, str]:
    """One lateral eigenvalue figure per speed, without (blue) and with (red) body."""
    from insectdyn.viz.lateral_figures import lateral_eigenvalue_map

    figures = {}
    for k, s in enumerate(speeds):
        case: dict[str, Any] = {"u_e": s}
        marks = []
        for member, key in zip(pair, ("without_body", "with_body"), strict=True):
            row = rows[member["aero"]][k]
            if row["mark"] != MISSING:
                case[key] = member["results"][s]["stability6"]
                marks += [f"{member['aero']} {row['mark']}"] if row["mark"] else []
            else:
                marks.append(f"{member['aero']} {MISSING}")
        if len(case) == 1:
            continue  # neither member has lateral modes here: the table says why
        name = f"lateral_{pair[0]['aero']}_{s:g}ms.png"
        lateral_eigenvalue_map([case], out / name, title=(
            f"Lateral eigenvalues λ⁺ at {s:g} m/s, {pair[0]['label']} wings: without (blue) "
            f"and with (red) body" + (f"; {', '.join(marks)}" if marks else "")))
        figures[f"lateral {pair[0]['aero']} / {pair[1]['aero']} {s:g} m/s"] = name
    return figures


def lateral_section(members: Mapping[str, dict[str, Any]], pairs, speeds: Sequence[float],
                    out: Path) -> dict[str, Any]:
    """The "Lateral-directional modes" section (module docstring): ``rows`` per model,
    ``body_effect`` per pair, ``figures`` (name → file in ``out``) and ``markdown``."""
    run = [a for a, m in members.items() if m["state"] == "run"]
    rows = {a: lateral_rows(members[a], speeds) for a in members}
    effect, figures = {}, {}
    md = ["## Lateral-directional modes", "",
          "Six degrees of freedom (`insectdyn.stability(..., dof=6)`, the 8×8 A⁺ in (δu⁺, δw⁺, "
          "δq⁺, δΘ, δv⁺, δp⁺, δr⁺, δΦ)): the lateral modes, named by eigenvector content, λ⁺ per "
          "wingbeat; beside them the exponents ln μ per wingbeat of the antisymmetric block of "
          "the 8×8 monodromy of the trimmed orbit (`insectdyn.floquet(..., dof=6)`). Unstable in "
          "bold. The cross-derivatives column: the largest longitudinal–lateral "
          "cross-derivative over the largest derivative (0 to round-off for a symmetric trim).",
          ""]
    for a in run:
        md += [f"### `{a}`", "", "| u_e m/s | lateral modes, λ⁺ | Floquet antisymmetric, ln μ |"
               " cross-derivatives |", "|---|---|---|---|"]
        notes = []
        for row in rows[a]:
            cross = MISSING if row["cross_relative"] is None else f"{row['cross_relative']:.1e}"
            md.append(f"| {row['u_e']:.1f} | {_modes_cell(row)} | {_floquet_cell(row)} | "
                      f"{cross} |")
            if row["mark"] or row["note"]:
                notes.append(f"- {row['mark'] or '·'} {row['u_e']:g} m/s: {row['note']}.")
        md += ([""] + notes if notes else []) + [""]
    for pair in pairs:
        key = f"{pair[0]['aero']} / {pair[1]['aero']}"
        effect[key] = lateral_body_effect(rows[pair[0]["aero"]], rows[pair[1]["aero"]])
        figures.update(_figures(pair, rows, speeds, out))
        md += [f"### Body effect, {pair_title(*pair)}", ""]
        known = [e for e in effect[key] if e["delta"] is not None]
        if not known:
            why = "; ".join(f"`{m['aero']}` {m['state']}" for m in pair if m["state"] != "run")
            md += [f"{MISSING} No speed with lateral modes of both members "
                   f"({why or 'the notes above say why'}).", ""]
        else:
            md += ["| u_e m/s | mode | λ⁺ without | λ⁺ with | Δ (with − without) | body |",
                   "|---|---|---|---|---|---|"]
            for e in known:
                cells = [f"{_cfmt(e[k], 3)}{e['mark']}" for k in ("without", "with", "delta")]
                md.append(f"| {e['u_e']:.1f} | {e['mode']} | {' | '.join(cells)} | "
                          f"{e['effect']} |")
            only = sorted({(e["u_e"], e["mode"]) for e in effect[key] if e["delta"] is None})
            if only:
                md += ["", "Modes of one member only (the body changes the modal structure, or a "
                       "member has no number): " + "; ".join(f"{m} at {s:g} m/s"
                                                             for s, m in only) + "."]
            md.append("")
        for name, path in figures.items():
            if name.startswith(f"lateral {key} "):
                md.append(f"![{name}]({path})")
        md.append("")
    return {"rows": rows, "body_effect": effect, "figures": figures,
            "markdown": "\n".join(md).rstrip() + "\n"}


__all__ = ["lateral_body_effect", "lateral_modes", "lateral_rows", "lateral_section",
           "lateral_status"]
