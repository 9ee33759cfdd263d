"""One task's trust and the formats the study report's sections share
(:mod:`insectdyn.study.report`, :mod:`insectdyn.study.lateral_report`).

Every number honest: a value from a trim that fell back to the averaged trim carries
:data:`AVERAGED` (its note gives the periodic residual), a missing one is :data:`MISSING` (its
note says why), an eigenvalue or eigenvector from cycle-averaged derivatives that did not
converge in the difference step carries :data:`UNCONVERGED`
(:attr:`insectdyn.flight.results.StabilityResult.derivative_warning`); nothing from an
unconverged solve is shown unmarked.
"""

from __future__ import annotations

from typing import Any

AVERAGED = "†"
MISSING = "—"
UNCONVERGED = "‡"

NO_SHIFT = 1e-3
"""|Δλ| / |λ| below which the body does not move a mode measurably: no verdict on "more" or
"less stable" (the real part's change is then at the level of the trims' tolerances)."""


def task_status(result: dict[str, Any] | None, why_missing: str = "") -> dict[str, Any]:
    """{'mark': '' | '†' | '—', 'trim': periodic | averaged | none, 'note': why} of a task.

    ``''``: converged periodic-orbit trim; ``'†'``: the periodic trim did not converge and the
    numbers are the averaged trim's (the note gives the periodic residual); ``'—'``: no trim at
    all (the note says why). A stability or Floquet solve that failed after a trim is named in
    ``'note'`` as well (their cells are then ``—``)."""
    if result is None:
        return {"mark": MISSING, "trim": "none", "note": why_missing or "not run"}
    t = result["trim"]
    if not t.get("converged"):
        return {"mark": MISSING, "trim": "none", "note": result.get("error") or "no trim"}
    if "periodic_trim_failed" in result:
        failed = result["periodic_trim_failed"]
        if failed.get("error"):
            why = f"periodic trim failed: {failed['error']}"
        else:
            why = f"periodic residual {failed['residual']:.1e}"
        return {"mark": AVERAGED, "trim": "averaged", "note": f"averaged trim, {why}"}
    notes = [] if "stability" in result else [result.get("error") or "no stability"]
    if "continued_from" in result:  # insectdyn.study.tasks.continuation_speeds
        own = result["own_start_trim"]
        why = own.get("error") or f"residual {own['residual']:.1e}"
        notes.insert(0, f"periodic trim from the {result['continued_from']:g} m/s orbit "
                        f"(from its own start: {why})")
    return {"mark": "", "trim": t["method"], "note": "; ".join(notes)}


def eigen_status(status: dict[str, Any], result: dict[str, Any] | None,
                 key: str = "stability") -> dict[str, Any]:
    """``status`` (:func:`task_status`) for the numbers of ``result[key]`` (the 4- or 6-dof
    cycle-averaged analysis): :data:`UNCONVERGED` added to the mark, and the derivatives named
    in the note, where the difference derivatives did not converge in their step."""
    warning = ((result or {}).get(key) or {}).get("derivative_warning")
    if not warning:
        return status
    return {**status, "mark": status["mark"] + UNCONVERGED,
            "note": "; ".join(filter(None, [status["note"], warning]))}


def member_status(member: dict[str, Any], speed: float) -> dict[str, Any]:
    """:func:`task_status` of one model of a pair at ``speed`` (a model not run: why)."""
    why = "" if member["state"] == "run" else f"{member['aero']} {member['state']}"
    return task_status(member["results"][speed], why)


def pair_title(without: dict[str, Any], with_: dict[str, Any]) -> str:
    return f"{without['label']} wings: `{without['aero']}` without, `{with_['aero']}` with body"


def as_complex(z: Any) -> complex:
    """A complex number from its JSON form [re, im] (or a number)."""
    return complex(*z) if isinstance(z, list | tuple) else complex(z)


def format_complex(z: Any, nd: int = 4) -> str:
    """``re`` or ``re ± |im|i`` (one line per conjugate pair)."""
    z = as_complex(z)
    return f"{z.real:.{nd}f}" if abs(z.imag) < 1e-12 else f"{z.real:.{nd}f} ± {abs(z.imag):.{nd}f}i"


__all__ = ["AVERAGED", "MISSING", "NO_SHIFT", "UNCONVERGED", "as_complex", "eigen_status",
           "format_complex", "member_status", "pair_title", "task_status"]
