"""The paper's study end to end at --quick: the combined report (Tables 1, 2, Fig. 2, 3, the
Floquet table, report.md, results.json), its honesty marks and its numbers against the task
files.

Runtime: the quasi-steady pair (`qs`, `qs+body`) runs at all five speeds (~20 s of CPU), with
the inputs sections: the qs trim sensitivity units and the pair again with the calibrated
preset; the default models, all four, run at 1 and 2 m/s only (~55 s on 2 cores, without the
inputs sections): at --quick the UVLM's periodic trim at 0 m/s takes 297 evaluations (MINPACK's
LM finds the orbit after the Broyden LM stalls). The marks are also exercised by trims made to
fail."""

import csv
import json
import tomllib

import numpy as np
import pytest

from insectdyn import trim_sensitivity
from insectdyn.aero import UVLMAero
from insectdyn.aero.frame import AeroFrame
from insectdyn.cli import main
from insectdyn.errors import ConvergenceError
from insectdyn.flight.results import TrimResult
from insectdyn.flight.sensitivity import DEFAULT_INPUTS
from insectdyn.kinematics.presets import default_preset_path, preset_ranges
from insectdyn.study import inputs_report
from insectdyn.study.inputs_report import CALIBRATED_TITLE, SENSITIVITY_TITLE
from insectdyn.study.report import AVERAGED, MISSING, mode_shifts, task_status
from insectdyn.study.tasks import StudyTask, calibrated_preset

PNG = b"\x89PNG\r\n\x1a\n"


def _task_files(folder):
    return {p.stem: json.loads(p.read_text())["result"] for p in (folder / "tasks").glob("*.json")}


QUICK_PAIR = ["reproduce", "--quick", "--quiet", "--aero", "qs", "qs+body"]


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    assert main([*QUICK_PAIR, "--out", str(root)]) == 0
    return root / "quick"


@pytest.fixture(scope="module")
def quick_uvlm(tmp_path_factory):
    """The default paper models, all four, at 1 and 2 m/s."""
    root = tmp_path_factory.mktemp("paper_uvlm")
    assert main(["reproduce", "--out", str(root), "--quick", "--quiet", "--speeds", "1", "2",
                 "--no-inputs"]) == 0
    return root / "quick"


def test_quick_study_with_the_uvlm_pair(quick_uvlm, quick_study):
    """The default models are the paper's four: the UVLM pair's rows are converged or marked,
    each ``uvlm+body`` task started from the ``uvlm`` trim at its speed, Fig. 2 is drawn from
    the recorded frames; a model that is not run (the UVLM pair in the qs-only study) is said
    to be missing, and why."""
    data = json.loads((quick_uvlm / "results.json").read_text())
    assert (quick_uvlm / data["figures"]["fig2"]).read_bytes()[:8] == PNG
    assert (quick_uvlm / data["figures"]["fig3 uvlm / uvlm+body"]).read_bytes()[:8] == PNG
    for aero in ("uvlm", "uvlm+body"):
        files = _task_files(quick_uvlm / aero)
        assert data["models"][aero]["tasks"] == [files[f"{aero}_1.00_quick"],
                                                 files[f"{aero}_2.00_quick"]]
        for r in files.values():
            st = task_status(r)
            assert st["mark"] or (r["trim"]["converged"] and "floquet" in r), (aero, r["speed"])
            assert st["mark"] == "" or st["note"]
            assert r["trim"]["n_steps"] == 16 or not r["trim"]["converged"]
    starts = json.loads(next((quick_uvlm / "uvlm+body" / "tasks").glob("*.json")).read_text())
    assert starts["task"]["start"] == "uvlm"
    table = (quick_uvlm / "table1_pairs.md").read_text()
    assert "not run" not in table
    qs_only = json.loads((quick_study / "results.json").read_text())
    assert qs_only["models"]["uvlm+body"]["state"] == "not run (not in --aero)"


def test_quick_study_writes_every_table_and_figure(quick_study):
    out = quick_study
    for name in ("report.md", "results.json", "table1_pairs.md", "table2_pairs.md",
                 "floquet.md"):
        assert (out / name).stat().st_size > 0, name
    data = json.loads((out / "results.json").read_text())
    for name in data["figures"].values():
        assert (out / name).read_bytes()[:8] == PNG, name
    assert "fig3 qs / qs+body" in data["figures"]
    report = (out / "report.md").read_text()
    for section in ("## Table 1", "## Fig. 3", "## Table 2", "## Fig. 2", "## Floquet analysis",
                    "## Assumed inputs", "## What matches the paper", f"## {SENSITIVITY_TITLE}",
                    "dφ̄/dθ", "df/dθ", "dᾱ/dθ",
                    "φ̄ gap and what each input can close inside its range",
                    f"## {CALIBRATED_TITLE}", "**fitted**", "**not measured**"):
        assert section in report, section
    # each model's resolution in words (steps a wingbeat), not a Python dict
    head = report.split("\n\n")[1]
    steps = data["resolution_per_model"]["qs"]["n_steps"]
    assert f"`qs` {steps} steps a wingbeat" in head and "{" not in head, head
    # the UVLM pair was not run: shown as missing, not faked
    assert data["models"]["uvlm"]["state"].startswith("not run")
    assert "uvlm+body" in data["models"] and data["models"]["uvlm+body"]["tasks"] is None
    assert "No Fig. 2" in report
    # every assumed input of the parameter file is listed (as `insectdyn info` lists them)
    from insectdyn.model import load_model

    for key in load_model(None, None).params.assumptions():
        assert f"`{key}`" in report


def test_quick_study_every_trim_converged_or_marked(quick_study):
    data = json.loads((quick_study / "results.json").read_text())
    for aero in ("qs", "qs+body"):
        for r in data["models"][aero]["tasks"]:
            st = task_status(r)
            assert (st["mark"] == "" and r["trim"]["converged"]
                    and r["trim"]["method"] == "periodic") or st["note"], (aero, r["speed"])
    for row in data["table1"]["qs / qs+body"]:
        for side in ("without", "with"):
            value, mark = row[f"ours_{side}"], row[f"mark_{side}"]
            assert (value is None) == (mark == MISSING)


def test_quick_study_numbers_are_the_task_files(quick_study):
    """No copy drift: results.json's tasks and Table 1's numbers are the task files'."""
    data = json.loads((quick_study / "results.json").read_text())
    assert data["resolution"] == "quick"
    for aero in ("qs", "qs+body"):
        files = _task_files(quick_study / aero)
        assert sorted(files) == [f"{aero}_{s:.2f}_quick" for s in (0, 1, 2, 3, 4)]
        assert data["models"][aero]["tasks"] == [files[f"{aero}_{s:.2f}_quick"]
                                                 for s in (0, 1, 2, 3, 4)]
        side = "with" if aero == "qs+body" else "without"
        rows = data["table1"]["qs / qs+body"]
        for s in (0, 1, 2, 3, 4):
            trim = files[f"{aero}_{s:.2f}_quick"]["trim"]
            for key, trim_key in (("f_hz", "frequency_hz"), ("phi_mean_deg", "phi_mean_deg"),
                                  ("alpha_mean_deg", "alpha_mean_deg")):
                row = next(r for r in rows if r["u_e"] == s and r["quantity"] == key)
                assert row[f"ours_{side}"] == trim[trim_key]
    for row in data["table1"]["qs / qs+body"]:
        assert row["body_effect_ours"] == row["ours_with"] - row["ours_without"]


SENS_KEYS = ("d_frequency_hz", "d_phi_mean_deg", "d_alpha_mean_deg")


def test_quick_study_sensitivity_is_trim_sensitivity_of_its_trims(quick_study, hawkmoth):
    """The stored units, results.json and the CSV hold insectdyn.trim_sensitivity of the study's
    own qs trims, every default input at every speed; the gap table's reach is the derivative
    times the way to the edge of the range that moves φ̄ toward the paper."""
    data = json.loads((quick_study / "results.json").read_text())
    sens = data["sensitivity"]
    assert sens["aero"] == "qs" and sens["inputs"] == list(DEFAULT_INPUTS)
    units = {u["speed"]: u for u in sens["units"]}
    assert sorted(units) == [0, 1, 2, 3, 4]
    for s, u in units.items():
        assert [r["name"] for r in u["rows"]] == list(DEFAULT_INPUTS), s
        stored = json.loads((quick_study / "qs" / "sensitivity" / "tasks"
                             / f"qs_{s:.2f}_quick.json").read_text())
        assert stored["result"] == u and stored["manifest"]["unit"] == "trim_sensitivity"
    # a direct call on the same trim (the qs task file's)
    trim = TrimResult.from_dict(_task_files(quick_study / "qs")["qs_2.00_quick"]["trim"])
    direct = trim_sensitivity(hawkmoth, trim,
                              inputs=("stroke_plane_deg", "hinge_x_from_nose_over_L"))
    u = units[2.0]
    for r in direct.rows:
        got = next(x for x in u["rows"] if x["name"] == r.name)
        np.testing.assert_allclose([got[k] for k in SENS_KEYS], r.derivative, rtol=0,
                                   atol=1e-10)
    # the gap table's numbers
    paper = u["paper_phi_mean_deg"]
    sign = np.sign(paper - u["trim"]["phi_mean_deg"])
    for r in u["rows"]:
        reach = u["phi_reach_toward_paper_deg"][r["name"]]
        if r["range"] is None:
            assert reach is None
        else:
            assert reach == max(sign * r["d_phi_mean_deg"] * (e - r["value"]) for e in r["range"])
            assert reach >= 0  # every default input lies inside its range
    with (quick_study / "sensitivity_qs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 5 * len(DEFAULT_INPUTS)
    row = next(r for r in rows if r["u_e"] == "2.0" and r["input"] == "hinge_x_from_nose_over_L")
    assert float(row["d_phi_mean_deg"]) == direct.row("hinge_x_from_nose_over_L").d_phi_mean_deg


def test_quick_study_calibrated_beside_default(quick_study):
    """The calibrated columns are the calibrated-qs tasks' trims, the default columns the
    default tasks'; the flags are the preset file's section."""
    data = json.loads((quick_study / "results.json").read_text())
    p = data["calibrated_preset"]["qs / qs+body"]
    assert p["section"] == "calibrated-qs" and "fitted to the paper's Table 1" in p["provenance"]
    cal = {a: _task_files(quick_study / "calibrated" / a) for a in ("qs", "qs+body")}
    default = {a: _task_files(quick_study / a) for a in ("qs", "qs+body")}
    for r in p["rows"]:
        s, key = r["u_e"], {"f_hz": "frequency_hz"}.get(r["quantity"], r["quantity"])
        for side, a in (("without", "qs"), ("with", "qs+body")):
            assert r[f"calibrated_ours_{side}"] == cal[a][f"{a}_calibrated-qs_{s:.2f}_quick"][
                "trim"][key]
            assert r[f"default_ours_{side}"] == default[a][f"{a}_{s:.2f}_quick"]["trim"][key]
        assert r["calibrated_body_effect_ours"] == (r["calibrated_ours_with"]
                                                    - r["calibrated_ours_without"])
    section = tomllib.loads(default_preset_path().read_text())["calibrated-qs"]
    ranges = preset_ranges()
    for i, f in enumerate(p["flags"]):
        assert f["reproduces_paper"] == section["reproduces_paper"][i]
        assert f["fit_residual"]["phi_mean_deg"] == section["fit_residual"]["phi_mean_deg"][i]
        assert f["at_bound"] == [k for k in ("body_angle_deg", "stroke_plane_deg",
                                             "sweep_amplitude_deg")
                                 if section[k]["value"][i] in (ranges[k].lo[i], ranges[k].hi[i])]


def test_quick_study_rerun_reuses_the_stored_units(quick_study):
    """A rerun computes no sensitivity unit and no calibrated task again: same results.json."""
    counts = json.loads((quick_study / "qs" / "sensitivity" / "run.json").read_text())
    assert counts == {"units": 5, "reused": 0, "computed": 5}
    before = (quick_study / "results.json").read_bytes()
    assert main([*QUICK_PAIR, "--out", str(quick_study.parent)]) == 0
    counts = json.loads((quick_study / "qs" / "sensitivity" / "run.json").read_text())
    assert counts == {"units": 5, "reused": 5, "computed": 0}
    for a in ("qs", "qs+body"):
        counts = json.loads((quick_study / "calibrated" / a / "run.json").read_text())
        assert counts == {"tasks": 5, "reused": 5, "computed": 0}
    assert (quick_study / "results.json").read_bytes() == before


def test_calibrated_table_without_a_section_says_so(monkeypatch):
    monkeypatch.setattr(inputs_report, "calibrated_section", lambda aero: None)
    p = inputs_report.calibrated_comparison(("uvlm", "uvlm+body"), {}, {}, [1.0])
    assert p["section"] is None and "no `calibrated-uvlm` section" in p["note"]
    md = inputs_report.calibrated_markdown({"uvlm / uvlm+body": p})
    assert f"{MISSING} no `calibrated-uvlm` section in kinematics_presets.toml" in md


def test_a_calibrated_uvlm_section_is_picked_up_opt_in(monkeypatch, tmp_path, hawkmoth):
    """A calibrated-uvlm section (here the qs one under that name) is picked up: the default
    study does not run the UVLM with it (opt-in), shows what a --preset calibrated run stored,
    and says so where nothing is stored."""
    from insectdyn.study.reproduce import study_tasks
    from insectdyn.study.store import TaskStore, study_manifest

    section = inputs_report.calibrated_section("qs")
    monkeypatch.setattr(inputs_report, "calibrated_section",
                        lambda aero: section if calibrated_preset(aero) in (
                            "calibrated-qs", "calibrated-uvlm") else None)
    assert inputs_report.cheap_calibrated(["qs", "qs+body", "uvlm", "uvlm+body"]) == [
        "qs", "qs+body"]
    tasks = study_tasks("uvlm", [1.0, 2.0], quick=True, preset="calibrated")
    assert tasks[0].preset == "calibrated-uvlm"

    def sections():
        return inputs_report.inputs_sections(hawkmoth, tmp_path, ["uvlm"], {}, {}, [1.0, 2.0],
                                             calibrated_tasks={"uvlm": tasks}, progress=False)

    md, numbers = sections()
    p = numbers["calibrated_preset"]["uvlm / uvlm+body"]
    assert p["section"] == "calibrated-uvlm"
    assert p["calibrated_states"]["uvlm"].startswith("not run: opt-in")
    assert "--preset calibrated --aero uvlm" in md[CALIBRATED_TITLE]
    assert p["calibrated_states"]["uvlm+body"] == "not run (not in --aero)"
    assert all(r["calibrated_ours_without"] is None for r in p["rows"])
    # a stored calibrated uvlm task at 1 m/s (as --preset calibrated writes it) is shown
    t = tasks[0]
    store = TaskStore(tmp_path / "calibrated" / "uvlm",
                      study_manifest(hawkmoth, "uvlm", t.n_steps, dict(t.options), t.resolution))
    trim = {"frequency_hz": 25.0, "phi_mean_deg": -5.0, "alpha_mean_deg": 87.0,
            "residual": 1e-12, "converged": True, "method": "periodic"}
    store.save(t, {"speed": 1.0, "aero": "uvlm", "trim": trim, "stability": {"modes": []}})
    _, numbers = sections()
    p = numbers["calibrated_preset"]["uvlm / uvlm+body"]
    assert p["calibrated_states"]["uvlm"] == "run"
    rows = {(r["u_e"], r["quantity"]): r for r in p["rows"]}
    assert rows[1.0, "phi_mean_deg"]["calibrated_ours_without"] == -5.0
    assert rows[2.0, "phi_mean_deg"]["calibrated_mark_without"] == MISSING


def test_quick_and_default_never_mix(tmp_path):
    """--quick has its own folder, task keys and manifest; the UVLM lattice options reach the
    model through the task."""
    from insectdyn.model import load_model
    from insectdyn.study.reproduce import study_tasks

    quick = study_tasks("uvlm", [1.0], quick=True)[0]
    full = study_tasks("uvlm", [1.0])[0]
    assert (quick.key, full.key) == ("uvlm_1.00_quick", "uvlm_1.00")
    assert dict(quick.options) == {"nc": 2, "ns": 4} and quick.n_steps == 16
    am = quick.aero_model(load_model(None, None))
    assert isinstance(am, UVLMAero) and (am.nc, am.ns) == (2, 4)
    assert full.aero_model(None) == "uvlm"
    assert study_tasks("qs", [0.0], quick=True)[0].options == ()  # qs takes no nc, ns
    # the body mesh only where the model has one (uvlm takes no n_axial, n_circ)
    body = study_tasks("uvlm+body", [1.0], quick=True)[0]
    assert dict(body.options) == {"nc": 2, "ns": 4, "n_axial": 16, "n_circ": 10}
    assert study_tasks("uvlm+body", [1.0])[0].options == ()
    assert body.parent == quick  # the wings' own quick task, without the body's mesh


def test_lateral_analysis_is_part_of_the_task_key_and_spec():
    """The 6-dof analysis is the default of the models with a CasADi form and opt-in for the
    UVLM (--dof 6); a task of another setting than the model's default has its own file, and
    the UVLM's gets both wings."""
    from insectdyn.model import load_model
    from insectdyn.study.reproduce import study_tasks

    qs, uvlm = study_tasks("qs", [1.0])[0], study_tasks("uvlm", [1.0], quick=True)[0]
    assert (qs.lateral, qs.key, qs.spec()["lateral"]) == (True, "qs_1.00", True)
    assert (uvlm.lateral, uvlm.key, "lateral" in uvlm.spec()) == (False, "uvlm_1.00_quick",
                                                                  False)
    uvlm6 = study_tasks("uvlm", [1.0], quick=True, dof=6)[0]
    assert (uvlm6.lateral, uvlm6.key) == (True, "uvlm_1.00_quick_6dof")
    assert study_tasks("qs", [1.0], dof=4)[0].key == "qs_1.00_4dof"
    pair = uvlm6.pair_model(load_model(None, None))
    assert isinstance(pair, UVLMAero) and (pair.nc, pair.ns, pair.half_model) == (2, 4, False)


def test_quick_study_lateral_section(quick_study):
    """The lateral-directional section: a table per model, the body effect, one lateral
    figure per speed; its eigenvalues are those of a direct insectdyn.stability(dof=6) (and
    its Floquet exponents those of insectdyn.floquet(dof=6)) at the task file's trim."""
    import insectdyn
    from insectdyn.flight.results import TrimResult
    from insectdyn.model import load_model
    from insectdyn.viz.lateral_figures import lateral_eigenvalues

    data = json.loads((quick_study / "results.json").read_text())
    report = (quick_study / "report.md").read_text()
    assert report.index("## Floquet analysis") < report.index("## Lateral-directional modes") \
        < report.index("## Assumed inputs")
    assert "### Body effect, quasi-steady wings" in report
    for s in (0, 1, 2, 3, 4):
        name = data["figures"][f"lateral qs / qs+body {s} m/s"]
        assert (quick_study / name).read_bytes()[:8] == PNG
        assert f"]({name})" in report
    model = load_model(None, None)
    for aero in ("qs", "qs+body"):
        files = _task_files(quick_study / aero)
        for row in data["lateral"]["rows"][aero]:
            r = files[f"{aero}_{row['u_e']:.2f}_quick"]
            if row["mark"] == MISSING:
                assert row["note"] and not row["modes"]
                continue
            tr = TrimResult.from_dict(r["trim"])
            st = insectdyn.stability(model, tr, aero=aero, dof=6)
            ours = lateral_eigenvalues({"dof": 6, "modes": [
                {"eigenvalue": m["eigenvalue"], "normalised_by": "dPhi"} for m in row["modes"]]})
            direct = lateral_eigenvalues(st)
            assert len(ours) == len(direct) == 4
            np.testing.assert_allclose(np.sort_complex(ours), np.sort_complex(direct),
                                       rtol=0, atol=1e-10)
            if row["u_e"] == 2.0 and row["mark"] == "":  # the Floquet side, at one speed
                fl = insectdyn.floquet(model, tr, aero=aero, dof=6, averaged=st)
                got = np.array([complex(*z) for z in row["floquet_antisymmetric"]])
                np.testing.assert_allclose(
                    got, np.array(fl.antisymmetric.exponents_per_period), rtol=0, atol=1e-10)
    effect = data["lateral"]["body_effect"]["qs / qs+body"]
    for e in effect:
        if e["delta"] is not None:
            assert e["delta"] == pytest.approx([e["with"][0] - e["without"][0],
                                                e["with"][1] - e["without"][1]], abs=1e-15)
    # at hover the body's loads vanish: every lateral mode unchanged
    assert {e["effect"] for e in effect if e["u_e"] == 0.0} == {"unchanged"}


def _lam(z):
    return [z.real, z.imag]


def test_mode_shifts_judge_the_paper_directions():
    """Fast subsidence more stable, oscillatory less stable, slow subsidence within 15 %: the
    paper's own Table 2 eigenvalues (δq⁺ row) pass all three; the reversed shifts fail."""
    def member(modes):
        return {"aero": "x", "state": "run", "label": "x", "results": {4.0: {
            "trim": {"converged": True, "method": "periodic"},
            "stability": {"modes": [{"name": n, "eigenvalue": _lam(z), "stable": z.real < 0}
                                    for n, z in modes.items()]}}}}

    from insectdyn.reference.paper import paper_table2_eigenvalues

    without = member(paper_table2_eigenvalues(with_body=False))
    with_ = member(paper_table2_eigenvalues(with_body=True))
    got = {s["mode"]: s["as_paper"] for s in mode_shifts(without, with_, [4.0])}
    assert got == {"fast subsidence": True, "slow subsidence": True, "oscillatory": True}
    wrong = member({"fast subsidence": -0.40, "slow subsidence": -0.10,
                    "oscillatory": 0.05 + 0.35j})
    got = {s["mode"]: s["as_paper"] for s in mode_shifts(without, wrong, [4.0])}
    assert got == {"fast subsidence": False, "slow subsidence": False, "oscillatory": False}


def test_marks_for_an_averaged_and_a_failed_trim(tmp_path, monkeypatch, hawkmoth):
    """A periodic trim that does not converge (its averaged trim does) is marked † with its
    residual in every table and figure title; one that fails outright is — everywhere; no
    number of either is shown unmarked."""
    from dataclasses import replace

    from insectdyn.study import reproduce, tasks

    real_trim = tasks.trim

    def trim(model, speed, **kw):
        if speed == 2.0:
            raise ConvergenceError("trim at 2 m/s diverged: f = -4.47 Hz")
        tr = real_trim(model, speed, **kw)
        if speed == 1.0 and kw.get("method", "periodic") == "periodic":
            return replace(tr, converged=False, residual=1.6e-3)
        return tr

    monkeypatch.setattr(tasks, "trim", trim)
    summary = reproduce.run_paper_study(hawkmoth, tmp_path, ["qs", "qs+body"],
                                        speeds=[1.0, 2.0], quick=True, progress=False,
                                        extra_sections={"Trim sensitivity": "| input |"})
    out = tmp_path / "quick"
    t1 = (out / "table1_pairs.md").read_text()
    for line in t1.splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if not cells or cells[0] not in ("1.0", "2.0"):
            continue
        ours = cells[2].replace("(", " ").replace(")", " ").split()
        mark = AVERAGED if cells[0] == "1.0" else MISSING
        assert all(x.endswith(mark) for x in ours), line
    assert "averaged trim, periodic residual 1.6e-03" in t1
    assert "diverged: f = -4.47 Hz" in t1
    fl = (out / "floquet.md").read_text()
    assert "no periodic orbit, no Floquet analysis" in fl
    rows = [r for r in summary["floquet"]["qs"] if r["u_e"] == 1.0]
    assert rows and all(r["exponent"] is None and r["mark"] == AVERAGED for r in rows)
    shifts = summary["mode_shifts"]["qs / qs+body"]
    assert not [s for s in shifts if s["u_e"] == 2.0]  # no eigenvalues without a trim
    assert (out / "fig3_qs.png").read_bytes()[:8] == PNG
    # the lateral section: † at the averaged trim (no 6-dof Floquet), — without a trim
    lat = {r["u_e"]: r for r in summary["lateral"]["rows"]["qs"]}
    assert lat[1.0]["mark"] == AVERAGED and lat[1.0]["modes"]
    assert lat[1.0]["floquet_antisymmetric"] is None
    assert lat[2.0]["mark"] == MISSING and not lat[2.0]["modes"]
    report = (out / "report.md").read_text()
    section = report[report.index("## Lateral-directional modes"):]
    section = section.split("\n## ")[0]  # up to the next section
    for line in section.splitlines():  # every number at 1 m/s marked, none at 2 m/s
        if line.startswith("| 1.0 |"):
            assert AVERAGED in line, line
        if line.startswith("| 2.0 |"):
            assert line == f"| 2.0 | {MISSING} | {MISSING} | {MISSING} |", line
    assert "lateral qs / qs+body 1 m/s" in summary["figures"]
    assert "lateral qs / qs+body 2 m/s" not in summary["figures"]  # no trim of either
    # the hook for more sections (e.g. the sensitivity table): before the assumed inputs
    assert report.index("## Trim sensitivity\n\n| input |") < report.index("## Assumed inputs")
    # no sensitivity from a trim that is not a converged periodic one: marked, not computed
    units = summary["sensitivity"]["units"]
    assert [u["rows"] for u in units] == [[], []]
    assert "averaged trim, periodic residual 1.6e-03" in units[0]["error"]
    assert "diverged: f = -4.47 Hz" in units[1]["error"]
    assert ("No sensitivity: 1 m/s no converged periodic trim (averaged trim, periodic "
            "residual 1.6e-03)") in report


def test_fig2_pair_draws_both_halves_or_says_why(tmp_path):
    """Both wings, body pressure and wake per panel; a missing half is a panel naming why."""
    from insectdyn.viz.figures import wake_pressure_pair

    quad = np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]], float) * 1e-2
    wings = [quad, quad * np.array([1, -1, 1])]
    seg = np.array([[[0, 0, 0], [0, 0.01, 0]]])
    frame = AeroFrame(wing_panels=wings, wing_pressure=[np.ones(1), 2 * np.ones(1)],
                      wake_segments=seg, wake_gamma=np.ones(1),
                      body_panels=[quad + 0.02], body_pressure=[np.ones(1)])
    path = wake_pressure_pair([{"title": "uvlm", "frame": frame},
                               {"title": "uvlm+body", "note": "uvlm+body not registered"}],
                              tmp_path / "fig2.png", dpi=40)
    png = path.read_bytes()
    assert png[:8] == PNG
    # IHDR width and height: two 6 x 6.5 in panels at 40 dpi
    assert (int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")) == (480, 260)


def test_default_models_are_the_paper_models():
    from insectdyn.study.cli import _default_models
    from insectdyn.study.reproduce import DEFAULT_MODELS, PAPER_MODELS

    assert DEFAULT_MODELS == PAPER_MODELS
    assert _default_models() == ["qs", "qs+body", "uvlm", "uvlm+body"]


def test_task_status_marks():
    ok = {"trim": {"converged": True, "method": "periodic"}, "stability": {}}
    avg = {"trim": {"converged": True, "method": "averaged"}, "stability": {},
           "periodic_trim_failed": {"residual": 1.6e-3}}
    none = {"trim": {"converged": False, "method": "failed"}, "error": "diverged"}
    assert task_status(ok)["mark"] == ""
    assert task_status(avg) == {"mark": AVERAGED, "trim": "averaged",
                                "note": "averaged trim, periodic residual 1.6e-03"}
    assert task_status(none)["mark"] == MISSING and task_status(none)["note"] == "diverged"
    assert task_status(None, "uvlm+body not registered")["note"] == "uvlm+body not registered"
    assert StudyTask("qs", 0.0).key == "qs_0.00"


def test_unconverged_derivatives_are_marked(tmp_path, monkeypatch, hawkmoth):
    """Cycle-averaged derivatives that did not converge in their difference step (a
    ``derivative_warning`` of the stability result, the UVLM in hover) mark every eigenvalue
    and eigenvector of that task ‡ (modal structure, Floquet table, Fig. 3, Table 2), with the
    warning as the note; the trim's numbers stay unmarked."""
    from insectdyn.study import reproduce, tasks

    real_stability = tasks.stability
    warning = "derivatives not converged in the difference step: X_u (test)"

    class Warned:
        def __init__(self, st):
            self._st = st

        def __getattr__(self, name):
            return getattr(self._st, name)

        def to_dict(self):
            return {**self._st.to_dict(), "derivative_warning": warning}

    def stability(model, tr, **kw):
        st = real_stability(model, tr, **kw)
        return Warned(st) if tr.speed == 4.0 and kw.get("dof", 4) == 4 else st

    monkeypatch.setattr(tasks, "stability", stability)
    summary = reproduce.run_paper_study(hawkmoth, tmp_path, ["qs", "qs+body"],
                                        speeds=[1.0, 4.0], quick=True, progress=False,
                                        inputs=False, dof=4)
    out = tmp_path / "quick"
    report = (out / "report.md").read_text()
    assert f"- ‡ `qs` at 4 m/s: {warning}." in report
    assert f"- ‡ `qs+body` at 4 m/s: {warning}." in report
    assert "4 m/s‡:" in report and "1 m/s‡" not in report  # the modal structure
    rows = summary["floquet"]["qs"]
    assert {r["mark"] for r in rows if r["u_e"] == 4.0} == {"‡"}
    assert {r["mark"] for r in rows if r["u_e"] == 1.0} == {""}
    t2 = (out / "table2_pairs.md").read_text()
    assert "fast subsidence‡" in t2 and warning in t2
    t1 = (out / "table1_pairs.md").read_text()
    assert "‡" not in t1  # the trims are converged


def test_a_wingbeat_drawn_twice_is_flown_once(monkeypatch, hawkmoth):
    """A model's report and the paired Fig. 2 draw the same trimmed wingbeat: the second
    :func:`snapshot_frame` of the same model, task and trim is the first one's flight; another
    task is flown."""
    from insectdyn.flight import trim
    from insectdyn.study import frames

    tr = trim(hawkmoth, 1.0, n_steps=16).to_dict()
    flown = []
    fly = frames._fly
    monkeypatch.setattr(frames, "_fly", lambda *a: flown.append(a) or fly(*a))
    first = frames.snapshot_frame(hawkmoth, tr, StudyTask("qs", 1.0, 16))
    again = frames.snapshot_frame(hawkmoth, tr, StudyTask("qs", 1.0, 16))
    assert again is first and len(flown) == 1
    other = frames.snapshot_frame(hawkmoth, tr, StudyTask("qs+body", 1.0, 16))
    assert len(flown) == 2 and other is not first
