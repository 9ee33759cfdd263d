"""The paper's study, combined: each wing model without and with the body, beside the paper.

:func:`write_paper_report` reads the per-model studies (:func:`insectdyn.study.reproduce.run_study`,
their task files as read back) and writes into the study folder:

- ``report.md``: everything below tied together, with generated text on what matches the paper
  and what does not, and the assumed inputs (the parameter file's provenance, as
  ``insectdyn info`` lists them);
- ``results.json``: every number of every table (the same numbers as the task files);
- Table 1 (``table1_pairs.md``): f, φ̄, ᾱ per speed, ours without (with) body beside the paper's,
  the differences, the body effect Δ = with − without beside the paper's Δ, per wing model pair;
- Fig. 3 (``fig3_<pair>.png``): eigenvalues without (blue) and with (red) body, one panel per
  speed, an arrow per mode, and per mode whether the body moves it the way the paper reports;
- Table 2 (``table2_pairs.md``): eigenvectors at 4 m/s without and with body, beside the paper's;
- Fig. 2 (``fig2_pair.png``): wings' Δp, body pressure and wakes at 4 m/s, without and with body
  (the UVLM pair: the quasi-steady models have no pressure field nor wake);
- the Floquet table (``floquet.md``): multipliers beside the averaged eigenvalues;
- the lateral-directional modes (:mod:`insectdyn.study.lateral_report`): six degrees of freedom,
  per speed and model, the body's effect, ``lateral_<pair>_<speed>ms.png``.

Every number honest: a value from a trim that fell back to the averaged trim carries ``†`` (its
note gives the periodic residual), a missing one is ``—`` (its note says why: no trim, solver
error, model not registered or not run), an eigenvalue or eigenvector from difference
derivatives that did not converge in their step ``‡``; nothing from an unconverged solve is
shown unmarked.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from insectdyn.aero import available_models, model_class
from insectdyn.errors import ParameterError
from insectdyn.model.urdf import InsectModel
from insectdyn.reference.paper import PAPER_TABLE1, PAPER_TABLE2
from insectdyn.study.marks import (  # the marks and formats every section shares
    AVERAGED,
    MISSING,
    NO_SHIFT,
    UNCONVERGED,
    eigen_status,
    task_status,
)
from insectdyn.study.marks import as_complex as _complex
from insectdyn.study.marks import format_complex as _cfmt
from insectdyn.study.marks import member_status as _status
from insectdyn.study.marks import pair_title as _pair_title
from insectdyn.study.store import write_atomic
from insectdyn.study.tasks import StudyTask

PAIRS = (("qs", "qs+body"), ("uvlm", "uvlm+body"))
"""(without body, with body) wing model pairs of the paper's comparison."""

def has_body(aero: str) -> bool:
    """Whether ``aero`` is the with-body member of a pair of :data:`PAIRS`."""
    return aero in {b for _, b in PAIRS}


QUANTITIES = (("f_hz", "f [Hz]", "frequency_hz"), ("phi_mean_deg", "φ̄ [deg]", "phi_mean_deg"),
              ("alpha_mean_deg", "ᾱ [deg]", "alpha_mean_deg"))

PAPER_MODE_EFFECT = {
    "fast subsidence": "more stable",
    "oscillatory": "less stable",
    "slow subsidence": "nearly unchanged",
}
"""How the body moves each mode in the paper (its §3.2 on Fig. 3)."""

NEARLY_UNCHANGED = 0.15
"""|Δλ| / |λ| below which a mode counts as nearly unchanged; assumed: the paper gives no number,
its own Table 2 moves the slow subsidence by 13 % at 4 m/s (−0.1983 to −0.1722) against 30 % and
39 % for the fast subsidence and the oscillatory mode's real part."""


def _value(result: dict[str, Any] | None, key: str) -> float | None:
    if result is None or not result["trim"].get("converged"):
        return None
    return result["trim"][key]


def _paper(u_e: float, body: bool, key: str) -> float | None:
    row = next((p for p in PAPER_TABLE1 if p["body"] == body and p["u_e"] == u_e), None)
    return None if row is None else row[key]


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a - b


def _num(x: float | None, mark: str = "", nd: int = 2, sign: bool = False) -> str:
    if x is None:
        return MISSING
    return f"{x:+.{nd}f}{mark}" if sign else f"{x:.{nd}f}{mark}"


# --------------------------------------------------------------------------------------------
# the combined study's data
# --------------------------------------------------------------------------------------------


def _member(aero: str, summaries: Mapping[str, dict[str, Any]],
            speeds: Sequence[float]) -> dict[str, Any]:
    """What one model of a pair contributes: its results per speed, or why it has none."""
    if aero in summaries:
        by_speed = {r["speed"]: r for r in summaries[aero]["tasks"]}
        return {"aero": aero, "state": "run", "label": model_class(aero).label,
                "results": {s: by_speed.get(s) for s in speeds}}
    state = "not run (not in --aero)" if aero in available_models() else \
        "not registered in this insectdyn"
    return {"aero": aero, "state": state, "label": aero, "results": dict.fromkeys(speeds)}


def table1_rows(without: dict[str, Any], with_: dict[str, Any],
                speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Table 1 rows of one pair: per speed and quantity, ours and the paper's without and with
    body, the differences and the body effects (``None`` where there is no number)."""
    rows = []
    for s in speeds:
        st0, st1 = _status(without, s), _status(with_, s)
        for key, _, trim_key in QUANTITIES:
            ours0 = _value(without["results"][s], trim_key)
            ours1 = _value(with_["results"][s], trim_key)
            pap0, pap1 = _paper(s, False, key), _paper(s, True, key)
            d_ours, d_pap = _diff(ours1, ours0), _diff(pap1, pap0)
            # same sign at the printed precision (None: a missing number or ours rounds to 0)
            same = None if d_ours is None or d_pap is None or round(d_ours, 2) == 0 else bool(
                np.sign(d_ours) == np.sign(d_pap))
            rows.append({
                "u_e": s, "quantity": key, "ours_without": ours0, "ours_with": ours1,
                "mark_without": st0["mark"], "mark_with": st1["mark"],
                "paper_without": pap0, "paper_with": pap1,
                "ours_minus_paper_without": _diff(ours0, pap0),
                "ours_minus_paper_with": _diff(ours1, pap1),
                "body_effect_ours": d_ours, "body_effect_paper": d_pap,
                "body_effect_same_sign": same})
    return rows


def _eigen_status(member: dict[str, Any], speed: float) -> dict[str, Any]:
    """:func:`_status` for the stability numbers (eigenvalues, eigenvectors) of a task: also
    marked where the difference derivatives did not converge in their step."""
    return eigen_status(_status(member, speed), member["results"][speed])


def _mode_list(result: dict[str, Any] | None) -> list[dict[str, Any]]:
    if result is None or "stability" not in result:
        return []
    return result["stability"]["modes"]


def mode_shifts(without: dict[str, Any], with_: dict[str, Any],
                speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Per speed and mode (identified by the names the stability results carry): λ⁺ without
    and with body, the shift and whether it goes the way the paper reports
    (:data:`PAPER_MODE_EFFECT`; ``None`` for a mode the paper does not have, a missing member,
    or a shift below :data:`NO_SHIFT` of a mode the paper has moving)."""
    out = []
    for s in speeds:
        m0 = {m["name"]: _complex(m["eigenvalue"]) for m in _mode_list(without["results"][s])}
        m1 = {m["name"]: _complex(m["eigenvalue"]) for m in _mode_list(with_["results"][s])}
        for name in list(m0) + [n for n in m1 if n not in m0]:
            a, b = m0.get(name), m1.get(name)
            expected = PAPER_MODE_EFFECT.get(name)
            ok = None
            if a is not None and b is not None and expected is not None:
                if expected != "nearly unchanged" and abs(b - a) < NO_SHIFT * abs(a):
                    ok = None  # not moved measurably: neither way
                elif expected == "more stable":
                    ok = b.real < a.real
                elif expected == "less stable":
                    ok = b.real > a.real
                else:
                    ok = abs(b - a) < NEARLY_UNCHANGED * abs(a)
            out.append({"u_e": s, "mode": name,
                        "without": None if a is None else [a.real, a.imag],
                        "with": None if b is None else [b.real, b.imag],
                        "paper_effect": expected, "as_paper": ok})
    return out


def floquet_rows(member: dict[str, Any], speeds: Sequence[float]) -> list[dict[str, Any]]:
    """Per speed and averaged eigenvalue: the Floquet exponent per wingbeat matched to it and
    its multiplier (``None`` without a periodic orbit)."""
    rows = []
    for s in speeds:
        r = member["results"][s]
        st = _eigen_status(member, s)
        fl = (r or {}).get("floquet")
        if fl is None:
            note = st["note"] or "no Floquet analysis"
            if st["trim"] == "averaged":
                note += "; no periodic orbit, no Floquet analysis"
            for m in _mode_list(r) or [None]:
                rows.append({"u_e": s, "mode": m and m["name"],
                             "averaged": m and m["eigenvalue"], "exponent": None,
                             "multiplier": None, "abs_diff": None, "mark": st["mark"],
                             "note": note})
            continue
        fm = fl["floquet"]
        exps = [_complex(z) for z in fm["exponents_per_period"]]
        mults = [_complex(z) for z in fm["multipliers"]]
        names = {round(_complex(m["eigenvalue"]).real, 9): m["name"] for m in _mode_list(r)}
        for p in (fl.get("comparison") or {}).get("pairs", []):
            if _complex(p["averaged"]).imag < 0:
                continue  # one row per conjugate pair, as the modes
            e = _complex(p["floquet"])
            k = int(np.argmin([abs(e - x) for x in exps]))
            avg = _complex(p["averaged"])
            rows.append({"u_e": s, "mode": names.get(round(avg.real, 9), ""),
                         "averaged": [avg.real, avg.imag], "exponent": [e.real, e.imag],
                         "multiplier": [mults[k].real, mults[k].imag],
                         "abs_diff": p["abs_diff"], "mark": st["mark"], "note": st["note"]})
    return rows


# --------------------------------------------------------------------------------------------
# Markdown
# --------------------------------------------------------------------------------------------


def _notes(pair: tuple[dict[str, Any], dict[str, Any]], speeds: Sequence[float]) -> list[str]:
    """One line per marked (model, speed) of a pair."""
    lines = []
    for member in pair:
        if member["state"] != "run":
            lines.append(f"- {MISSING} `{member['aero']}`: {member['state']}.")
            continue
        for s in speeds:
            st = _status(member, s)
            if st["mark"] or st["note"]:
                lines.append(f"- {st['mark'] or '·'} `{member['aero']}` at {s:g} m/s: "
                             f"{st['note']}.")
    return lines


def table1_markdown(pair, rows: list[dict[str, Any]], speeds: Sequence[float]) -> list[str]:
    labels = {k: lab for k, lab, _ in QUANTITIES}
    lines = [f"### {_pair_title(*pair)}", "",
             "| u_e m/s | quantity | ours without (with) | paper without (with) | "
             "ours − paper without (with) | body effect Δ ours | Δ paper | same sign |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m0, m1 = r["mark_without"], r["mark_with"]
        dmark = AVERAGED if AVERAGED in (m0, m1) else ""
        same = {None: MISSING, True: "yes", False: "no"}[r["body_effect_same_sign"]]
        if r["body_effect_same_sign"] is None and r["body_effect_ours"] is not None:
            same = "≈0"
        lines.append(
            f"| {r['u_e']:.1f} | {labels[r['quantity']]} | {_num(r['ours_without'], m0)} "
            f"({_num(r['ours_with'], m1)}) | {_num(r['paper_without'])} "
            f"({_num(r['paper_with'])}) | {_num(r['ours_minus_paper_without'], m0, sign=True)} "
            f"({_num(r['ours_minus_paper_with'], m1, sign=True)}) | "
            f"{_num(r['body_effect_ours'], dmark, sign=True)} | "
            f"{_num(r['body_effect_paper'], sign=True)} | {same} |")
    notes = _notes(pair, speeds)
    return lines + ([""] + notes if notes else []) + [""]


def table2_markdown(pair) -> tuple[list[str], dict[str, Any]]:
    """Eigenvectors at 4 m/s (δΘ = 1), ours without and with body, then the paper's."""
    lines = [f"### {_pair_title(*pair)}", ""]
    data: dict[str, Any] = {}
    head = ["| mode | λ⁺ | δu⁺ | δw⁺ | δq⁺ | δΘ |", "|---|---|---|---|---|---|"]
    for member, tag in zip(pair, ("without body", "with body"), strict=True):
        st = (_eigen_status(member, 4.0) if 4.0 in member["results"]
              else task_status(None, "4 m/s not run"))
        modes = _mode_list(member["results"].get(4.0))
        data[tag] = {"mark": st["mark"], "note": st["note"],
                     "modes": [{"name": m["name"], "eigenvalue": m["eigenvalue"],
                                "eigenvector": m["eigenvector"]} for m in modes]}
        lines.append(f"Ours, `{member['aero']}` ({tag}){' ' + st['mark'] if st['mark'] else ''}"
                     f"{': ' + st['note'] if st['note'] else ''}")
        lines.append("")
        if modes:
            lines += head
            for m in modes:
                lines.append(f"| {m['name']}{st['mark']} | {_cfmt(m['eigenvalue'])} | "
                             + " | ".join(_cfmt(x) for x in m["eigenvector"]) + " |")
        else:
            lines.append(f"{MISSING} no eigenvectors.")
        lines.append("")
    return lines, data


def paper_table2_markdown() -> list[str]:
    lines = ["Paper, Table 2 (columns read by their δq⁺ = λ⁺ row, "
             "`insectdyn.reference.paper.PAPER_TABLE2`):", "",
             "| mode (paper) | without / with body | λ⁺ | δu⁺ | δw⁺ | δq⁺ | δΘ |",
             "|---|---|---|---|---|---|---|"]
    for col in PAPER_TABLE2["columns"].values():
        for key, tag in (("without_body", "without"), ("with_body", "with")):
            vec = col[key]
            lines.append(f"| {col['kind']} | {tag} | {_cfmt(vec[2])} | "
                         + " | ".join(_cfmt(x) for x in vec) + " |")
    return lines + [""]


def floquet_markdown(member: dict[str, Any], rows: list[dict[str, Any]]) -> list[str]:
    lines = [f"### `{member['aero']}` ({member['label']})", ""]
    if member["state"] != "run":
        return lines + [f"{MISSING} {member['state']}.", ""]
    lines += ["| u_e m/s | mode | λ⁺ averaged | Floquet exponent per wingbeat | "
              "multiplier | abs. difference |", "|---|---|---|---|---|---|"]
    for r in rows:
        mk = r["mark"]
        lines.append(
            f"| {r['u_e']:.1f} | {r['mode'] or MISSING} | "
            f"{_cfmt(r['averaged']) + mk if r['averaged'] else MISSING} | "
            f"{_cfmt(r['exponent']) if r['exponent'] else MISSING} | "
            f"{_cfmt(r['multiplier']) if r['multiplier'] else MISSING} | "
            f"{_num(r['abs_diff'], nd=4)} |")
    notes = sorted({f"- {r['mark'] or '·'} {r['u_e']:g} m/s: {r['note']}." for r in rows
                    if r["note"]})
    return lines + ([""] + notes if notes else []) + [""]


# --------------------------------------------------------------------------------------------
# generated findings: what matches the paper and what does not
# --------------------------------------------------------------------------------------------


def _series(rows: list[dict[str, Any]], quantity: str, key: str) -> list[float | None]:
    return [r[key] for r in rows if r["quantity"] == quantity]


def _fmt_list(xs: Sequence[float | None], nd: int = 2) -> str:
    return ", ".join(_num(x, nd=nd, sign=True) for x in xs)


def pair_findings(pair, rows: list[dict[str, Any]], shifts: list[dict[str, Any]],
                  speeds: Sequence[float]) -> list[str]:
    """Sentences on one pair, generated from its numbers; a number from an averaged trim keeps
    its † here too."""
    without, with_ = pair
    run = [p for p in pair if p["state"] == "run"]
    mark = {s: AVERAGED if any(_status(p, s)["mark"] == AVERAGED for p in run) else ""
            for s in speeds}
    mark0 = {s: _status(without, s)["mark"] if without["state"] == "run" else ""
             for s in speeds}
    out = []
    for key, label, _ in QUANTITIES:
        d0 = _series(rows, key, "ours_minus_paper_without")
        known = [(s, d) for s, d in zip(speeds, d0, strict=True) if d is not None]
        if known:
            s_max, d_max = max(known, key=lambda sd: abs(sd[1]))
            at = ", ".join(f"{s:g}" for s, _ in known)
            diffs = ", ".join(f"{d:+.2f}{mark0[s]}" for s, d in known)
            out.append(f"- {label}, `{without['aero']}` − paper (without body) at {at} m/s: "
                       f"{diffs}; largest {d_max:+.2f}{mark0[s_max]} at {s_max:g} m/s.")
    if with_["state"] != "run":
        out.append(f"- Body effect: {MISSING} `{with_['aero']}` {with_['state']}, so the "
                   "paper's Δ(with − without) has nothing to compare with.")
        return out
    ours = _series(rows, "phi_mean_deg", "body_effect_ours")
    paper = _series(rows, "phi_mean_deg", "body_effect_paper")
    same = [r["body_effect_same_sign"] for r in rows if r["quantity"] == "phi_mean_deg"]
    n_known = sum(x is not None for x in same)
    at = ", ".join(f"{s:g}" for s in speeds)
    ours_txt = ", ".join(_num(x, mark[s], sign=True) for s, x in zip(speeds, ours, strict=True))
    out.append(f"- Body effect on φ̄, Δ(with − without) per speed {at} m/s: ours "
               f"{ours_txt}° against the paper's {_fmt_list(paper)}°; same sign at "
               f"{sum(bool(x) for x in same)} of {n_known} speeds where ours is not ≈0.")
    known = [(s, abs(x)) for s, x in zip(speeds, ours, strict=True) if x is not None]
    if len(known) >= 2:
        grows = all(b >= a for (_, a), (_, b) in zip(known, known[1:], strict=False))
        (s0, a0), (s1, a1) = known[0], known[-1]
        out.append(f"- |Δφ̄| {'grows' if grows else 'does not grow monotonically'} with speed "
                   f"(ours {a0:.2f}°{mark[s0]} at {s0:g} m/s to {a1:.2f}°{mark[s1]} at "
                   f"{s1:g} m/s); the paper's grows from 0.19° in hover to 3.43° at 4 m/s.")
    for key, label, _ in (QUANTITIES[0], QUANTITIES[2]):
        o = [(abs(x), s) for s, x in zip(speeds, _series(rows, key, "body_effect_ours"),
                                         strict=True) if x is not None]
        p = [abs(x) for x in _series(rows, key, "body_effect_paper") if x is not None]
        if o:
            big, s_big = max(o)
            out.append(f"- Body effect on {label}: largest |Δ| ours {big:.2f}{mark[s_big]} "
                       f"(at {s_big:g} m/s), the paper's {max(p):.2f} (the paper: nearly "
                       "unchanged).")
    for name, effect in PAPER_MODE_EFFECT.items():
        verdicts = [(sh["u_e"], sh["as_paper"]) for sh in shifts
                    if sh["mode"] == name and sh["as_paper"] is not None]
        if verdicts:
            yes = [f"{s:g}{mark[s]}" for s, ok in verdicts if ok]
            where = "" if effect == "nearly unchanged" else " with a measurable shift"
            out.append(f"- {name.capitalize()} with the body {effect} as in the paper at "
                       f"{len(yes)} of {len(verdicts)} speeds{where}"
                       f"{' (' + ', '.join(yes) + ' m/s)' if yes else ''}.")
    return out


def derivative_notes(members: Mapping[str, dict[str, Any]]) -> list[str]:
    """One line per task whose cycle-averaged difference derivatives did not converge in their
    step (their eigenvalues and eigenvectors carry ‡ in every table and figure)."""
    lines = [f"- {UNCONVERGED} `{aero}` at {s:g} m/s: {r['stability']['derivative_warning']}."
             for aero, m in members.items() if m["state"] == "run"
             for s, r in m["results"].items()
             if r and (r.get("stability") or {}).get("derivative_warning")]
    return lines + [""] if lines else []


def modal_structure(member: dict[str, Any], speeds: Sequence[float]) -> str:
    """The modes at each speed, e.g. '0 m/s: fast subsidence, slow subsidence, oscillatory
    (unstable)'."""
    parts = []
    for s in speeds:
        modes = _mode_list(member["results"][s])
        mark = _eigen_status(member, s)["mark"]
        names = ", ".join(f"{m['name']}{'' if m['stable'] else ' (unstable)'}" for m in modes)
        parts.append(f"{s:g} m/s{mark}: {names or MISSING}")
    return "; ".join(parts)


# --------------------------------------------------------------------------------------------
# the combined report
# --------------------------------------------------------------------------------------------


def _fig2_speed(pair) -> float | None:
    """4 m/s, the paper's Fig. 2 speed, when a member has a trim there; else the fastest speed
    at which the without-body member has one (the figure says so)."""
    def trimmed(member):
        return [s for s in member["results"] if member["state"] == "run"
                and _status(member, s)["mark"] != MISSING]

    if any(4.0 in trimmed(m) for m in pair):
        return 4.0
    speeds = trimmed(pair[0]) or trimmed(pair[1])
    return max(speeds) if speeds else None


def _fig2(model: InsectModel, pair, tasks: Mapping[str, Sequence[StudyTask]], out: Path,
          ) -> tuple[Path | None, dict[str, str]]:
    """Fig. 2 of the UVLM pair at 4 m/s (:func:`_fig2_speed`): the frame of each member with a
    trim there at mid-downstroke of the second wingbeat, a note for a member without."""
    from insectdyn.study.frames import snapshot_frame
    from insectdyn.viz.figures import wake_pressure_pair

    speed = _fig2_speed(pair)
    if speed is None:
        return None, {"both": "no trim of the UVLM pair at any speed"}
    panels, notes = [], {}
    if speed != 4.0:
        notes["speed"] = f"no trim at 4 m/s: drawn at {speed:g} m/s, the fastest trimmed"
    for member, tag in zip(pair, ("without body", "with body"), strict=True):
        title = f"{member['aero']} ({tag})"
        if member["state"] != "run":
            note = f"{member['aero']} {member['state']}: without-body half only"
            panels.append({"title": title, "note": note})
            notes[tag] = note
            continue
        st = _status(member, speed)
        if st["mark"] == MISSING:
            panels.append({"title": title, "note": f"no trim at {speed:g} m/s: {st['note']}"})
            notes[tag] = st["note"]
            continue
        task = next(t for t in tasks[member["aero"]] if t.speed == speed)
        _, frame = snapshot_frame(model, member["results"][speed]["trim"], task)
        if frame is None or frame.wing_panels is None:
            panels.append({"title": title, "note": f"{member['aero']} draws no frame"})
            notes[tag] = "no frame"
            continue
        panels.append({"title": title + (f" {st['mark']} {st['note']}" if st["mark"] else ""),
                       "frame": frame})
        if st["mark"]:
            notes[tag] = st["note"]
    path = wake_pressure_pair(panels, out / "fig2_pair.png", title=(
        f"Fig. 2: wings' Δp, body pressure and wakes at {speed:g} m/s, mid-downstroke of the "
        "second wingbeat" + (f" ({notes['speed']})" if "speed" in notes else "")))
    return path, notes


def write_paper_report(model: InsectModel, out: Path,
                       summaries: Mapping[str, dict[str, Any]],
                       tasks: Mapping[str, Sequence[StudyTask]], speeds: Sequence[float],
                       quick: bool = False,
                       extra_sections: Mapping[str, str] | None = None,
                       extra_results: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Write the combined report (module docstring) from the per-model ``summaries`` of
    :func:`insectdyn.study.reproduce.run_study`; returns what goes to ``results.json``
    (with ``extra_results``, the numbers of ``extra_sections``, under their own keys)."""
    from insectdyn.viz.figures import eigenvalue_shift_panels

    speeds = [float(s) for s in speeds]
    members = {a: _member(a, summaries, speeds) for pair in PAIRS for a in pair}
    members.update({a: _member(a, summaries, speeds) for a in summaries})
    pairs = [(members[a], members[b]) for a, b in PAIRS if a in summaries or b in summaries]
    figures: dict[str, str] = {}
    table1: dict[str, Any] = {}
    shifts: dict[str, Any] = {}
    table2: dict[str, Any] = {}
    t1_md = ["# Table 1 — trimmed flight parameters, without (with) body", "",
             f"Marks: {AVERAGED} averaged trim (the periodic-orbit trim did not converge; its "
             f"residual in the note), {MISSING} no number (why in the note).", ""]
    t2_md = ["# Table 2 — eigenvectors at 4.0 m/s (δΘ = 1), without and with body", ""]
    findings: dict[str, list[str]] = {}
    for pair in pairs:
        key = f"{pair[0]['aero']} / {pair[1]['aero']}"
        rows = table1_rows(*pair, speeds)
        table1[key] = rows
        t1_md += table1_markdown(pair, rows, speeds)
        sh = mode_shifts(*pair, speeds)
        shifts[key] = sh
        panels = []
        for s in speeds:
            run = [p for p in pair if p["state"] == "run"]  # a missing member: in the title
            marks = {m for m in (_eigen_status(p, s)["mark"] for p in run) if m}
            panels.append({"u_e": s, "shifts": [x for x in sh if x["u_e"] == s],
                           "note": f" {' '.join(sorted(marks))}" if marks else "",
                           "empty": f"{MISSING} no trim\n(the notes of Table 1 say why)"})
        name = f"fig3_{pair[0]['aero']}.png"
        absent = "" if pair[1]["state"] == "run" else f" — {pair[1]['aero']} {pair[1]['state']}"
        eigenvalue_shift_panels(panels, out / name, title=(
            f"Fig. 3, {pair[0]['label']} wings: A⁺ eigenvalues without (blue) and with (red) "
            f"body{absent}; {AVERAGED}: averaged trim, {UNCONVERGED}: derivatives not "
            "converged in the difference step"))
        figures[f"fig3 {key}"] = name
        md, data = table2_markdown(pair)
        t2_md += md
        table2[key] = data
        findings[key] = pair_findings(pair, rows, sh, speeds)
    t2_md += paper_table2_markdown()
    floquet = {a: floquet_rows(members[a], speeds) for a in summaries}
    fl_md = ["# Floquet multipliers beside the cycle-averaged eigenvalues", "",
             "Per speed, each averaged eigenvalue of A⁺ with the Floquet exponent per wingbeat "
             "matched to it and its multiplier μ = exp(exponent); exponents in 1/T like λ⁺.", ""]
    for a in summaries:
        fl_md += floquet_markdown(members[a], floquet[a])
    from insectdyn.study.lateral_report import lateral_section

    lateral = lateral_section(members, pairs, speeds, out)
    figures.update(lateral["figures"])
    fig2_notes: dict[str, str] = {}
    uvlm_pair = next((p for p in pairs if p[0]["aero"] == "uvlm"), None)
    if uvlm_pair is not None and "run" in (uvlm_pair[0]["state"], uvlm_pair[1]["state"]):
        path, fig2_notes = _fig2(model, uvlm_pair, tasks, out)
        if path is not None:
            figures["fig2"] = path.name
    for name, text in (("table1_pairs.md", t1_md), ("table2_pairs.md", t2_md),
                       ("floquet.md", fl_md)):
        write_atomic(out / name, "\n".join(text) + "\n")
    assumed = model.params.assumptions()
    resolution = {a: s.get("resolution") for a, s in summaries.items()}
    summary = {
        "resolution": "quick" if quick else "default", "speeds": speeds,
        "resolution_per_model": resolution,
        "models": {a: {"state": m["state"], "label": m["label"],
                       "tasks": [m["results"][s] for s in speeds] if m["state"] == "run"
                       else None} for a, m in members.items()},
        "table1": table1, "mode_shifts": shifts, "table2": table2, "floquet": floquet,
        "lateral": lateral,
        "figures": figures, "fig2_notes": fig2_notes, "findings": findings,
        "assumed_inputs": assumed,
        "extra_sections": dict(extra_sections or {}),
        **dict(extra_results or {}),
    }
    report = _report_markdown(summary, members, pairs, t1_md, t2_md, fl_md, quick)
    write_atomic(out / "report.md", report)
    write_atomic(out / "results.json", json.dumps(summary, indent=1, default=str))
    return summary


def _resolution_words(aero: str, resolution: Mapping[str, Any] | None) -> str:
    """A model's resolution as a reader wants it: its time steps a wingbeat (the model's
    default where the run gave none) and the options that differ from the class's defaults."""
    resolution = resolution or {}
    steps = resolution.get("n_steps")
    if steps is None:
        try:
            steps = model_class(aero).default_steps_per_wingbeat
        except ParameterError:  # a model no longer registered when the report is written
            steps = "default"
    options = resolution.get("options") or {}
    return ", ".join([f"{steps} steps a wingbeat"]
                     + [f"{k} = {v}" for k, v in sorted(options.items())])


def _report_markdown(summary: dict[str, Any], members, pairs, t1_md, t2_md, fl_md,
                     quick: bool) -> str:
    speeds = summary["speeds"]
    run = [a for a, m in members.items() if m["state"] == "run"]
    lines = ["# The paper's study: trim and stability with and without body aerodynamics", "",
             "Reproduces Nguyen et al., ICAS 2016 (hawkmoth, 0–4 m/s). Models run: "
             + ", ".join(f"`{a}`" for a in run) + "; resolution: "
             + ("**quick** (coarse, for trying things; not for conclusions)" if quick
                else "default") + ". "
             + "; ".join(f"`{a}` {_resolution_words(a, r)}"
                         for a, r in summary["resolution_per_model"].items())
             + ".", ""]
    missing = [f"`{a}` {m['state']}" for a, m in members.items() if m["state"] != "run"]
    if missing:
        lines += ["Not in this report: " + "; ".join(missing) + " (its columns show "
                  f"{MISSING}).", ""]
    lines += ["Every number honest: a value from an averaged trim (the periodic-orbit trim "
              f"did not converge) carries {AVERAGED}, a missing one is {MISSING}, an eigenvalue "
              f"from difference derivatives that did not converge in their step {UNCONVERGED}; "
              "the notes under each table give the residual or the reason.", "",
              "## What matches the paper and what does not", ""]
    for key, sentences in summary["findings"].items():
        lines += [f"### {key}", "", *sentences, ""]
    lines += ["### Modal structure", "",
              "The paper: at every speed a stable fast subsidence, a stable slow subsidence and "
              "an unstable oscillatory mode.", ""]
    for a in run:
        lines.append(f"- `{a}`: {modal_structure(members[a], speeds)}.")
    lines += ["", "### Why they differ", "",
              "Both wing models share the assumed inputs listed at the end (the paper does not "
              "give them): per-speed stroke-plane and body angles, the sweep amplitude, the "
              "centre of mass relative to the hinges. A wings-only baseline that is off the "
              "paper's by more than the body's effect (compare the two lists above) hides that "
              "effect. The body models differ from the paper's by construction: `qs+body` "
              "adds the body's potential-flow loads only (added mass, Munk moment, rotary "
              "terms; no wake–body interaction, no viscous body drag or lift), while the "
              "paper couples a body panel method to the UVLM wings and wakes (`uvlm+body`). "
              "In ours the wing hinge lies inside the body (at half the local body radius, "
              "assumed), so part of each wing's root sweeps through the body: those rings are "
              "clipped, and rings near the surface faded out (`CoupledUVLMBody(wake_fade=1.0)`, "
              "a modelling choice without which the trims stall on jumps of the residual). "
              "The root area lost moves `uvlm+body`'s trim more than the body's own loads do "
              "(docs/validation/panel.md, sec. 5), so its body effect is mostly a wing-root "
              "effect, and it depends on that choice.",
              ""]
    if any(a.startswith("uvlm") for a in run):
        lines += ["The UVLM trims are not converged in the lattice and the time step at the "
                  "default resolution (4×8 panels a wing, 40 steps a wingbeat; --quick is "
                  "coarser still): for the default hawkmoth, refined to 8×16 panels and 80 "
                  "steps, f rises by 1.2, 0.8 and 0.6 Hz at 0, 1 and 2 m/s (toward the "
                  "paper's), φ̄ moves by up to 0.9° and the 3 m/s trim, near the fold of its "
                  "orbit branch, by a few hertz (docs/validation.md, \"Resolution of the "
                  "study's Table 1\"; benchmarks/table1_convergence.py). Part of the frequency "
                  "gap is the default lattice's; the φ̄ gap at 1–3 m/s is not (it moves by "
                  "less than 1°).", ""]
    lines += ["## Table 1", "", *t1_md[2:], "## Fig. 3", ""]
    for name, path in summary["figures"].items():
        if name.startswith("fig3"):
            lines.append(f"![{name}]({path})")
    lines += ["", "Mode labels: FS fast subsidence, SS slow subsidence, Osc oscillatory; ✓/✗: "
              "the body moves the mode the way the paper reports (FS more stable, Osc less "
              f"stable, SS nearly unchanged: |Δλ| < {NEARLY_UNCHANGED:.0%} of |λ|) or not.", "",
              *derivative_notes(members), "## Table 2", "", *t2_md[2:], "## Fig. 2", ""]
    if "fig2" in summary["figures"]:
        lines.append(f"![Fig. 2]({summary['figures']['fig2']})")
        for tag, note in summary["fig2_notes"].items():
            lines.append(f"- {tag}: {note}")
    else:
        lines.append(f"{MISSING} No Fig. 2: it needs the UVLM pair (the quasi-steady models have "
                     "no pressure field nor wake) with a trim at 4 m/s"
                     + ("; " + "; ".join(summary["fig2_notes"].values())
                        if summary["fig2_notes"] else "") + ".")
    lines += ["", "## Floquet analysis", "", *fl_md[2:]]
    lines += [summary["lateral"]["markdown"]]
    for title, text in summary["extra_sections"].items():
        lines += [f"## {title}", "", text.rstrip(), ""]
    lines += ["## Assumed inputs", "",
              "From the parameter file's provenance (`insectdyn info` lists the same):", ""]
    lines += [f"- `{k}`: {v}" for k, v in summary["assumed_inputs"].items()]
    return "\n".join(lines) + "\n"


__all__ = ["PAIRS", "PAPER_MODE_EFFECT", "floquet_rows", "has_body", "mode_shifts", "table1_rows",
           "task_status", "write_paper_report"]
