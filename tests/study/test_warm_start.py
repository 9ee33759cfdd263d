"""The study's uvlm+body tasks start from the uvlm trim at the same speed (issue 13: warm starts
from the wings-only trim): which tasks start from which, in which order they run, and what a
parent's result gives the child's trim. The trims themselves: tests/flight (the solver from a
neighbouring problem's Jacobian) and the measurements in docs/validation.md."""

from __future__ import annotations

import numpy as np
import pytest

from insectdyn.flight.results import TrimResult, with_trim
from insectdyn.flight.trim import trim
from insectdyn.kinematics.presets import kinematics_preset
from insectdyn.study.reproduce import _parents_first, study_tasks
from insectdyn.study.tasks import StudyTask, _start_trim, start_model


def test_body_models_trimmed_by_simulation_start_from_their_wings():
    assert start_model("uvlm+body") == "uvlm"
    assert start_model("uvlm") is None and start_model("qs+body") is None
    assert start_model("qs") is None
    for quick in (False, True):
        child, parent = study_tasks("uvlm+body", [2.0], quick)[0], study_tasks("uvlm", [2.0],
                                                                               quick)[0]
        assert child.parent == parent and child.spec()["start"] == "uvlm"
        assert "start" not in parent.spec() and parent.key == "uvlm_2.00" + (
            "_quick" if quick else "")


def test_a_task_runs_after_the_task_it_starts_from():
    """Longest first, except that the parents go before everything else (each child after
    its parent, and no parent left to the end)."""
    c4, c2 = StudyTask("uvlm+body", 4.0, start="uvlm"), StudyTask("uvlm+body", 2.0,
                                                                  start="uvlm")
    p4, p2, q = c4.parent, c2.parent, StudyTask("qs", 1.0)
    order = _parents_first([c4, c2, p4, p2, q], {c4: p4, c2: p2})
    assert order == [p4, p2, c4, c2, q]
    # a parent finished earlier (its result given) changes nothing in the order
    assert _parents_first([c4, q], {c4: {"trim": {}}}) == [c4, q]


def test_the_childs_start_is_the_parents_periodic_trim_converged_or_best(hawkmoth):
    """A converged periodic trim with its unknowns and Jacobian starts the child's periodic
    solve; a periodic solve that did not converge gives its best iterate; an averaged trim or
    one without a Jacobian (CasADi trims keep none) gives no periodic start; the parent's
    averaged trim with its Jacobian (there where its periodic one did not converge) starts the
    child's averaged fallback, a periodic one does not; no parent result, no start."""
    tr = trim(hawkmoth, 1.0, aero="qs", n_steps=40).to_dict()
    assert tr["jacobian"] is None
    kept = {**tr, "unknowns": [1.0] * 7, "jacobian": np.eye(7).tolist()}
    got = _start_trim({"trim": kept}, "periodic")
    assert got.unknowns == [1.0] * 7 and got.jacobian == np.eye(7).tolist()
    best = {**kept, "converged": False, "unknowns": [2.0] * 7}
    averaged = {**tr, "method": "averaged"}
    got = _start_trim({"periodic_trim_failed": best, "trim": averaged}, "periodic")
    assert got.unknowns == [2.0] * 7 and not got.converged
    assert _start_trim({"trim": tr}, "periodic") is None
    assert _start_trim({"trim": averaged}, "periodic") is None
    averaged_kept = {**averaged, "unknowns": [3.0] * 3, "jacobian": np.eye(3).tolist()}
    got = _start_trim({"periodic_trim_failed": best, "trim": averaged_kept}, "averaged")
    assert got.method == "averaged" and got.jacobian == np.eye(3).tolist()
    assert _start_trim({"periodic_trim_failed": best, "trim": averaged}, "averaged") is None
    assert _start_trim({"trim": kept}, "averaged") is None
    assert _start_trim(None, "periodic") is None and _start_trim(None, "averaged") is None


def test_trim_refuses_a_start_for_models_trimmed_by_casadi(hawkmoth):
    from insectdyn.errors import ParameterError

    start = trim(hawkmoth, 1.0, aero="qs")
    with pytest.raises(ParameterError, match="initial"):
        trim(hawkmoth, 1.0, aero="qs", initial=start)
    with pytest.raises(ParameterError, match="kinematics and initial"):
        trim(hawkmoth, 1.0, aero="uvlm", initial=start, kinematics=start.kinematics)


@pytest.mark.slow
def test_a_child_gives_the_same_numbers_from_its_parents_result_or_its_own_parent_trim(hawkmoth):
    """At the quick resolution, 2 m/s: the uvlm+body task from the uvlm task's result and the
    same task computing that trim itself give the same result, bit for bit (a task stays a
    function of its inputs, so that a resumed run or another executor does not change it), and
    the orbit the cold path finds."""
    from insectdyn.study.tasks import run_task

    parent, child = (study_tasks(a, [2.0], quick=True)[0] for a in ("uvlm", "uvlm+body"))
    given = run_task(hawkmoth, child, start=run_task(hawkmoth, parent))
    assert given["trim"]["converged"] and given["trim"]["method"] == "periodic"
    assert given == run_task(hawkmoth, child)
    # the same orbit as the cold path (quasi-steady start, averaged trim, then periodic):
    # both solved to residual 1e-7, measured 5e-7 Hz and 8e-7° apart; asserted to 1e-5
    cold = trim(hawkmoth, 2.0, aero=child.aero_model(hawkmoth), n_steps=child.n_steps)
    assert cold.converged
    assert cold.frequency_hz == pytest.approx(given["trim"]["frequency_hz"], abs=1e-5)
    assert cold.phi_mean_deg == pytest.approx(given["trim"]["phi_mean_deg"], abs=1e-5)
    assert cold.alpha_mean_deg == pytest.approx(given["trim"]["alpha_mean_deg"], abs=1e-5)


@pytest.mark.slow
def test_a_childs_averaged_fallback_is_the_same_from_its_parents_result_or_its_own(hawkmoth):
    """At the quick resolution, 4 m/s, where the uvlm+body periodic trim ends at a local
    minimum of its residual (no root) and the task falls back to the averaged trim, started
    from the uvlm task's averaged trim (``averaged_trim`` beside its converged periodic one):
    the same result, bit for bit, from the uvlm task's result or computing that trim itself."""
    from insectdyn.study.tasks import run_task

    parent, child = (study_tasks(a, [4.0], quick=True)[0] for a in ("uvlm", "uvlm+body"))
    first = run_task(hawkmoth, parent)
    assert first["trim"]["converged"] and first["averaged_trim"]["jacobian"] is not None
    given = run_task(hawkmoth, child, start=first)
    assert given["periodic_trim_failed"]["local_minimum"]
    assert given["trim"]["method"] == "averaged"
    assert given == run_task(hawkmoth, child)


def test_uvlm_tasks_continue_in_speed_and_their_body_tasks_follow_the_same_parents():
    """A ``uvlm`` task's fallback parent is the ``uvlm`` task at the next lower speed of the
    study (its own ``continue_from`` one shorter), a ``uvlm+body`` task's parent the ``uvlm``
    task at its speed exactly as the batch holds it; CasADi models continue from nothing."""
    from insectdyn.study.tasks import continuation_speeds

    speeds = [0.0, 1.0, 2.0, 3.0, 4.0]
    wings, bodies = study_tasks("uvlm", speeds), study_tasks("uvlm+body", speeds)
    assert wings[0].continue_from == () and wings[0].parent is None
    assert not wings[0].continues and all(w.continues for w in wings[1:])
    assert not any(b.continues for b in bodies)  # they start from their wings' trim
    assert wings[4].continue_from == (0.0, 1.0, 2.0, 3.0)
    assert [w.parent for w in wings[1:]] == wings[:-1]
    assert [b.parent for b in bodies] == wings
    assert wings[2].spec()["continue_from"] == [0.0, 1.0]
    assert "continue_from" not in wings[0].spec()
    assert continuation_speeds("qs", 4.0, speeds) == ()
    assert continuation_speeds("qs+body", 4.0, speeds) == ()
    assert all(t.continue_from == () for t in study_tasks("qs+body", speeds))


def _fake_trim(converged_from_start: bool):
    """A stand-in for :func:`insectdyn.flight.trim.trim` that does not converge from a task's
    own start and converges (or not) from a given ``initial``; calls recorded."""
    from insectdyn.flight.results import TrimResult

    calls = []

    def fake(model, speed, aero="qs", method="periodic", initial=None, **kw):
        calls.append((speed, method, initial))
        tr = trim(model, speed, aero="qs", n_steps=24)
        ok = method == "periodic" and initial is not None and converged_from_start
        d = {**tr.to_dict(), "method": method, "converged": ok,
             "residual": 1e-9 if ok else 0.13, "unknowns": [float(speed)] * 7,
             "jacobian": np.eye(7).tolist(), "local_minimum": not ok}
        return TrimResult.from_dict(d)

    return fake, calls


@pytest.mark.parametrize("converges", [True, False])
def test_a_trim_that_fails_from_its_own_start_continues_from_the_lower_speeds_orbit(
        hawkmoth, monkeypatch, converges):
    """The continuation's bookkeeping (the solves replaced by a stand-in): from its own start
    the periodic trim does not converge, so the task starts it again from the orbit of its
    parent's result; converged, that is the task's trim (no error, the own start's solve kept
    as ``own_start_trim``, the table's note says so); not converged, the task goes on to its
    averaged fallback as before, from its own start, with the attempt kept. The parent's
    result is given as Dask gives it, a callable."""
    from insectdyn.study import tasks as tasks_mod
    from insectdyn.study.marks import task_status

    fake, calls = _fake_trim(converges)
    monkeypatch.setattr(tasks_mod, "trim", fake)
    monkeypatch.setattr(tasks_mod, "stability", lambda *a, **k: _Dict({"ok": 1}))
    monkeypatch.setattr(tasks_mod, "floquet", lambda *a, **k: _Dict({"ok": 2}))
    task = study_tasks("uvlm", [3.0, 4.0])[1]
    orbit = {**fake(hawkmoth, 3.0, initial=object()).to_dict(), "converged": True}
    calls.clear()
    # on Dask the parent's result comes as a callable (executor.ParentResult)
    out = tasks_mod.run_task(hawkmoth, task, start=lambda: {"trim": orbit})
    assert [(s, m, i is None) for s, m, i in calls][:2] == [(4.0, "periodic", True),
                                                            (4.0, "periodic", False)]
    assert calls[1][2].unknowns == [3.0] * 7  # from the 3 m/s orbit
    # ... at the 4 m/s kinematics (stroke plane, body angle, amplitudes), with the orbit's
    # f, φ̄, ᾱ: the orbit's own kinematics would trim the 3 m/s wing motion (version 0.2.0)
    r2 = hawkmoth.geometry.planform.r2
    expected = with_trim(kinematics_preset(4.0, r2), TrimResult.from_dict(orbit).parameters)
    assert calls[1][2].kinematics.to_dict() == expected.to_dict()
    assert expected.stroke_plane_deg != kinematics_preset(3.0, r2).stroke_plane_deg
    if converges:
        assert out["trim"]["converged"] and out["continued_from"] == 3.0
        assert "error" not in out and "periodic_trim_failed" not in out
        assert out["own_start_trim"]["residual"] == 0.13
        note = task_status(out)["note"]
        assert note.startswith("periodic trim from the 3 m/s orbit (from its own start: "
                               "residual 1.3e-01)")
    else:
        assert out["continuation_failed"]["residual"] == 0.13
        assert out["periodic_trim_failed"]["residual"] == 0.13
        assert out["error"].startswith("periodic trim did not converge (residual 0.13")
        assert "; from the 3 m/s orbit neither (residual 0.13" in out["error"]
        # the averaged fallback from the task's own start, not from the 3 m/s result (it
        # crashed on Dask, where that is a callable, in the first study that got here)
        assert calls[-1][1] == "averaged" and calls[-1][2] is None


class _Dict(dict):
    def to_dict(self):
        return dict(self)


def test_serially_a_continuation_runs_after_its_parent_on_dask_longest_first():
    """Serially a task runs after the task it continues from (its result is passed in); on
    Dask (``continuations_wait=False``) the 4 m/s task, the longest, goes first and reads the
    lower speed's result when it needs it; a with-body task after its wings' either way."""
    wings = study_tasks("uvlm", [1.0, 2.0, 4.0])
    body = study_tasks("uvlm+body", [1.0, 2.0, 4.0])[2]
    starts = {wings[1]: wings[0], wings[2]: wings[1], body: wings[2]}
    by_cost = [body, *wings[::-1]]  # the body task first, then 4, 2, 1 m/s
    assert _parents_first(by_cost, starts) == [*wings, body]
    assert _parents_first(by_cost, starts, continuations_wait=False) == [*wings[::-1], body]


@pytest.mark.slow
def test_the_4ms_uvlm_trim_finds_no_root_from_its_own_start_nor_from_the_3ms_orbit(hawkmoth):
    """Default resolution, the study's rule for real (about 4 minutes): at 4 m/s the ``uvlm``
    periodic solve from its own start stops at a local minimum of its residual, and so does
    the continuation from the 3 m/s task's orbit at the 4 m/s kinematics (measured: ‖r‖∞
    1.68e-3 after 77 evaluations; at the 3 m/s kinematics, the eleventh session's error, it
    converged): no root near either start with the default inputs, so the task records both
    attempts and falls back to its averaged trim, which does not converge either (0.13)."""
    from insectdyn.study.tasks import run_task

    low, high = study_tasks("uvlm", [3.0, 4.0])
    below = run_task(hawkmoth, low)
    assert below["trim"]["converged"] and "continued_from" not in below
    out = run_task(hawkmoth, high, start=below)
    assert out["periodic_trim_failed"]["local_minimum"]
    failed = out["continuation_failed"]
    assert failed["local_minimum"] and not failed["converged"]
    assert failed["kinematics"]["stroke_plane_deg"] == out["trim"]["kinematics"][
        "stroke_plane_deg"] != below["trim"]["kinematics"]["stroke_plane_deg"]
    assert out["trim"]["method"] == "averaged" and not out["trim"]["converged"]
    assert "averaged trim neither" in out["error"] and "stability" not in out


def test_the_quick_body_mesh_moves_a_quick_trim_by_little(hawkmoth):
    """--quick's body mesh (16 x 10 panels, ``reproduce.QUICK_OPTIONS``) against the default
    32 x 20 at the quick lattice and steps, 1 m/s, both started from the same quick ``uvlm``
    trim: measured 0.012 Hz, 0.022 deg (phi), 0.046 deg (alpha) apart (at 0-3 m/s at most 0.02 Hz
    and 0.07 deg, docs/validation.md, "The --quick resolution"); asserted to 0.05 Hz and 0.1
    deg, the issue's tolerance of a converged Table 1, far below the quick resolution's own
    error (hover f 23.6 Hz at --quick against 26.1 at the default)."""
    from insectdyn.aero import model_class

    wings, body = (study_tasks(a, [1.0], quick=True)[0] for a in ("uvlm", "uvlm+body"))
    start = trim(hawkmoth, 1.0, aero=wings.aero_model(hawkmoth), n_steps=wings.n_steps)
    assert start.converged
    options = dict(body.options)
    fine = model_class("uvlm+body")(**{**options, "n_axial": 32, "n_circ": 20}).bind(hawkmoth)
    coarse, default = (trim(hawkmoth, 1.0, aero=a, n_steps=body.n_steps, initial=start)
                       for a in (body.aero_model(hawkmoth), fine))
    assert coarse.converged and default.converged
    assert coarse.frequency_hz == pytest.approx(default.frequency_hz, abs=0.05)
    assert coarse.phi_mean_deg == pytest.approx(default.phi_mean_deg, abs=0.1)
    assert coarse.alpha_mean_deg == pytest.approx(default.alpha_mean_deg, abs=0.1)
