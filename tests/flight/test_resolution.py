"""The study's default time resolution of the quasi-steady models gives Table 1 converged
(issue 13: f to 0.05 Hz, φ̄ and ᾱ to 0.1°), measured, not assumed.

The periodic trim integrates one wingbeat by RK4 at ``n_steps`` per wingbeat; the default is 80
for ``qs`` and ``qs+body``. Measured (docs/validation.md, "Resolution of the study"): against
320 steps the 80-step trims differ by at most 3e-4 Hz and 9e-4° over 0-4 m/s, both models; the
worst case is ``qs+body`` at 4 m/s, which is the case tested here."""

import pytest

from insectdyn.flight import trim


@pytest.mark.parametrize("aero", ["qs", "qs+body"])
def test_default_steps_converge_table1(hawkmoth, aero):
    rows = {n: trim(hawkmoth, 4.0, aero=aero, n_steps=n) for n in (40, 80, 160)}
    assert all(t.converged for t in rows.values())

    def gap(a, b):
        ta, tb = rows[a], rows[b]
        return (abs(ta.frequency_hz - tb.frequency_hz), abs(ta.phi_mean_deg - tb.phi_mean_deg),
                abs(ta.alpha_mean_deg - tb.alpha_mean_deg))

    df, dphi, dalpha = gap(80, 160)
    # the default resolution against twice it: ten times inside the tolerances
    assert df < 0.05 / 10 and dphi < 0.1 / 10 and dalpha < 0.1 / 10
    # and the step error shrinks with the step (from 40 to 80 to 160 steps)
    assert gap(40, 160)[1] > gap(80, 160)[1]
