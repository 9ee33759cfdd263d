"""Progress inside a task (issue 13, item 4): the solvers report their stage through the
``progress`` hook, and the hook does not change their results."""

import numpy as np

from insectdyn.flight.stability import stability
from insectdyn.flight.trim import trim
from insectdyn.flight.trim_numeric import floquet_numeric, trim_numeric
from insectdyn.study.tasks import StudyTask, run_task


def test_qs_task_reports_trim_stability_and_floquet(hawkmoth):
    stages = []
    run_task(hawkmoth, StudyTask("qs", 1.0), progress=stages.append)
    assert stages[0] == "trim averaged (Newton, CasADi)"
    assert any(s.startswith("trim periodic: ") and "residual" in s for s in stages)
    assert "stability columns (AD)" in stages and "Floquet columns (AD monodromy)" in stages
    # then the six-degree-of-freedom analysis, the default of a model with a CasADi form
    assert stages[-2:] == ["stability columns, 6 dof (AD)",
                           "Floquet columns, 6 dof (AD monodromy)"]


def test_numeric_solvers_report_evaluations_and_columns_unchanged(hawkmoth):
    """The difference-based paths (those the UVLM takes), run here with the quasi-steady
    model so that they are fast: every residual evaluation with its residual, every
    derivative and Floquet column; results identical with and without the hook."""
    start = trim(hawkmoth, 1.0)
    stages = []
    tr = trim_numeric(hawkmoth, 1.0, "qs", method="averaged", initial=start,
                      progress=stages.append)
    evals = [s for s in stages if s.startswith("trim averaged evaluation ")]
    assert len(evals) == len(stages) >= tr.iterations
    assert [int(s.split()[3].rstrip(",")) for s in evals] == list(range(1, len(evals) + 1))
    assert stages[-1].endswith(f"residual {tr.residual:.1e}")
    quiet = trim_numeric(hawkmoth, 1.0, "qs", method="averaged", initial=start)
    assert quiet.to_dict() == tr.to_dict()

    stages.clear()
    st = stability(hawkmoth, start, "qs", method="fd", progress=stages.append)
    assert stages == [f"stability column {j}/3 ({n}, central differences)"
                      for j, n in ((1, "du"), (2, "dw"), (3, "dq"))]
    np.testing.assert_array_equal(st.a_plus, stability(hawkmoth, start, "qs", method="fd").a_plus)

    stages.clear()
    fl = floquet_numeric(hawkmoth, start, "qs", progress=stages.append)
    assert stages == [f"Floquet column {k}/4 (central differences)" for k in range(1, 5)]
    np.testing.assert_array_equal(fl.monodromy,
                                  floquet_numeric(hawkmoth, start, "qs").monodromy)
