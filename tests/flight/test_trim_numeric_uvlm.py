"""Solvers of the simulated-wingbeat trim (insectdyn.flight.trim_numeric): stall handling of
Newton–Broyden, Levenberg–Marquardt bookkeeping, and (slow) UVLM trims that did not converge
while the wing's root lobe met its mirror image unregularised."""

import numpy as np
import pytest

from insectdyn.errors import StepRejected
from insectdyn.flight import trim
from insectdyn.flight.solvers import (
    broyden_levenberg_marquardt,
    levenberg_marquardt,
    newton_broyden,
)


class _Counted:
    def __init__(self, f):
        self.f, self.n = f, 0

    def __call__(self, z):
        self.n += 1
        return self.f(np.asarray(z, float))


def test_newton_broyden_stops_when_a_fresh_jacobian_gives_no_descent():
    """r = (z₀² + 1, z₁) has no root; at z = 0 the fresh difference Jacobian gives no descent.
    Newton must return the best iterate after one Jacobian and one failed line search (1 + 2
    + 6 evaluations), not re-difference at the same point until max_iter (the loop seen with
    the UVLM at 4 m/s: the same 9 points evaluated 25 times)."""
    res = _Counted(lambda z: np.array([z[0] ** 2 + 1.0, z[1]]))
    z, r, _ = newton_broyden(res, np.zeros(2), np.full(2, 1e-6), 1e-10, 30,
                             max_step=np.array([0.1, 0.1]))
    assert np.allclose(z, 0.0) and r[0] == pytest.approx(1.0)
    assert res.n <= 1 + 2 + 6


def test_levenberg_marquardt_solves_ill_conditioned_system_and_counts_all_evaluations():
    """A nonlinear 3×3 system with the conditioning of the UVLM averaged trim at 4 m/s
    (singular values 160, 120, 0.02): LM reaches the root to 1e-12, and the returned count is
    every call of the residual (Jacobian columns included)."""
    A = np.array([[-0.128, 75.4, 91.9], [-0.123, 41.5, 74.8], [0.0152, 132.6, -51.0]])
    root = np.array([21.9, -0.78, 1.14])

    def f(z):
        d = z - root
        return A @ d + 0.5 * np.array([d[1] ** 2, d[0] * d[2], d[2] ** 2])

    res = _Counted(f)
    z0 = root + np.array([0.5, 0.01, -0.01])
    z, r, n, *_ = levenberg_marquardt(res, z0, np.array([1.0, 0.1, 0.1]), 1e-12, 50)
    assert np.max(np.abs(r)) <= 1e-12
    assert np.allclose(z, root, atol=1e-8)
    assert n == res.n


@pytest.mark.parametrize("solver", [levenberg_marquardt, broyden_levenberg_marquardt])
def test_a_stalled_solve_stops_with_its_best_iterate(solver):
    """A residual with no root (‖r‖ >= 1, its minimum at the origin) and simulation-like noise
    of 1e-9: MINPACK alone runs 458 evaluations of its 1000 (measured) without reaching a
    termination test, the Broyden LM its 1000; with the stall rule (best ‖r‖ down by less than
    STALL_FACTOR over STALL_JACOBIANS (n + 1) evaluations) each stops after at most three such
    windows and returns the best of all evaluations (the smallest ‖r‖₂ seen, counted as
    evaluated); MINPACK's stalled solve has no Jacobian. The ill-conditioned solvable system
    below still converges to 1e-12 under the rule."""
    from insectdyn.flight.solvers import STALL_JACOBIANS

    seen = []

    def f(z):
        noise = 1e-9 * np.sin(1e8 * z)
        r = np.array([1.0 + z[0] ** 2, 0.3 * z[1] + z[0] * z[1], z[2]]) + noise
        seen.append(np.linalg.norm(r))
        return r

    res = _Counted(f)
    root = solver(res, np.array([0.8, 0.5, 0.2]), np.ones(3), 1e-7, 1000)
    assert root.evaluations == res.n <= 3 * STALL_JACOBIANS * 4
    assert (root.jacobian is None) == (solver is levenberg_marquardt)
    assert np.linalg.norm(root.r) == min(seen) < 1.01
    assert np.array_equal(root.r, f(root.z))


@pytest.mark.parametrize("solver", [levenberg_marquardt, broyden_levenberg_marquardt])
def test_a_solve_at_a_local_minimum_of_the_residual_says_so_and_stops(solver, monkeypatch):
    """r = (z₀² − z₁ + 1, z₁ − z₀²) has no root (r₀ + r₁ = 1): ‖r‖₂ has its least value
    1/√2 on the valley z₁ = z₀² + ½, where r is orthogonal to both (nonzero) Jacobian
    columns, the signature of the UVLM's 4 m/s trim (solvers.LOCAL_MINIMUM_COSINE). Both
    solvers stop there with ``local_minimum`` and ‖r‖₂ = 1/√2 to what the cosine test allows,
    the Broyden LM after confirming with a fresh difference Jacobian, in no more evaluations
    than without the test
    (the stall rule; measured: Broyden LM 10 against 21, MINPACK 31 against 35); a solvable
    ill-conditioned system is no local minimum."""
    from insectdyn.flight import solvers

    def f(z):
        return np.array([z[0] ** 2 - z[1] + 1.0, z[1] - z[0] ** 2]) + 1e-12 * np.sin(1e8 * z)

    res = _Counted(f)
    root = solver(res, np.array([0.3, 2.0]), np.ones(2), 1e-7, 1000)
    assert root.local_minimum and root.evaluations == res.n
    # r = (1/2 + d, 1/2 - d) with |cos| = 2|d| <= LOCAL_MINIMUM_COSINE: ‖r‖₂ - 1/√2 ≈ √2 d²
    allowed = 2 ** 0.5 * (solvers.LOCAL_MINIMUM_COSINE / 2) ** 2
    assert 0 <= np.linalg.norm(root.r) - 2 ** -0.5 <= allowed
    assert solvers.orthogonal(np.array([[2 * root.z[0], -1.0], [-2 * root.z[0], 1.0]]), root.r)
    monkeypatch.setattr(solvers, "LOCAL_MINIMUM_COSINE", 1e-15)  # (MINPACK needs > eps)
    without = solver(_Counted(f), np.array([0.3, 2.0]), np.ones(2), 1e-7, 1000)
    assert not without.local_minimum and root.evaluations <= without.evaluations
    monkeypatch.undo()
    g, z_root = _ill_conditioned()
    solved = solver(g, z_root + np.array([0.5, 0.01, -0.01]), np.array([1.0, 0.1, 0.1]), 1e-12,
                    50)
    assert np.max(np.abs(solved.r)) <= 1e-12 and not solved.local_minimum


def test_levenberg_marquardt_keeps_to_its_evaluation_budget():
    """``max_evaluations`` counts every residual evaluation, Jacobian columns included (scipy's
    ``max_nfev`` for ``method="lm"`` does not): a solve that needs more stops at the budget
    with its best iterate."""
    f, root = _ill_conditioned()
    res = _Counted(f)
    out = levenberg_marquardt(res, root + np.array([0.5, 0.01, -0.01]), np.array([1.0, 0.1, 0.1]),
                              1e-12, 6)
    assert out.evaluations == res.n == 6
    assert np.max(np.abs(out.r)) > 1e-12 and np.array_equal(out.r, f(out.z))


def _ill_conditioned():
    A = np.array([[-0.128, 75.4, 91.9], [-0.123, 41.5, 74.8], [0.0152, 132.6, -51.0]])
    root = np.array([21.9, -0.78, 1.14])

    def f(z):
        d = z - root
        return A @ d + 0.5 * np.array([d[1] ** 2, d[0] * d[2], d[2] ** 2])
    return f, root


def test_broyden_levenberg_marquardt_solves_ill_conditioned_system_in_fewer_evaluations():
    """The same system: LM with Broyden updates reaches the same root to 1e-12 and counts
    every residual call; it needs fewer calls than MINPACK's LM with a fresh difference
    Jacobian per iteration (its point: one evaluation per iteration, not n + 1)."""
    f, root = _ill_conditioned()
    z0 = root + np.array([0.5, 0.01, -0.01])
    res = _Counted(f)
    z, r, n, *_ = broyden_levenberg_marquardt(res, z0, np.array([1.0, 0.1, 0.1]), 1e-12, 50)
    assert np.max(np.abs(r)) <= 1e-12
    assert np.allclose(z, root, atol=1e-8)
    assert n == res.n
    ref = _Counted(f)
    levenberg_marquardt(ref, z0, np.array([1.0, 0.1, 0.1]), 1e-12, 50)
    assert n < ref.n


def test_broyden_levenberg_marquardt_starts_from_a_neighbouring_problems_jacobian():
    """The Jacobian a solve ends with starts the solve of a neighbouring problem (the root
    moved by 1 %, as the body moves the wings-only trim): the same root to 1e-12 without the
    first difference Jacobian, in fewer evaluations than a cold start from the same point."""
    f, root = _ill_conditioned()
    first = broyden_levenberg_marquardt(f, root + np.array([0.5, 0.01, -0.01]),
                                        np.array([1.0, 0.1, 0.1]), 1e-12, 50)
    assert first.jacobian is not None and first.jacobian.shape == (3, 3)
    shift = 0.01 * np.abs(root) + 0.01

    def g(z):
        return f(z - shift)

    warm, cold = _Counted(g), _Counted(g)
    z, r, n, *_ = broyden_levenberg_marquardt(warm, first.z, np.array([1.0, 0.1, 0.1]), 1e-12,
                                             50, jacobian=first.jacobian)
    assert np.max(np.abs(r)) <= 1e-12 and np.allclose(z, root + shift, atol=1e-8)
    n_cold = broyden_levenberg_marquardt(cold, first.z, np.array([1.0, 0.1, 0.1]), 1e-12,
                                         50).evaluations
    assert n == warm.n and n < n_cold
    with pytest.raises(ValueError, match="jacobian"):
        broyden_levenberg_marquardt(g, first.z, np.ones(3), 1e-12, 50, jacobian=np.eye(2))


def test_broyden_levenberg_marquardt_treats_rejected_steps_as_failed_steps():
    """A residual that raises StepRejected outside |z| < 2 (the UVLM's shedding rule broken
    by a wild trial point): the solver shrinks its step and still finds the root of
    r = (z₀³ − 1, z₁ + z₀) from a start whose first undamped step leaves the region."""
    def f(z):
        if np.max(np.abs(z)) >= 2.0:
            raise StepRejected("outside")
        return np.array([z[0] ** 3 - 1.0, z[1] + z[0]])

    res = _Counted(f)
    z, r, n, *_ = broyden_levenberg_marquardt(res, np.array([0.2, 0.0]), np.ones(2), 1e-12, 100)
    assert np.max(np.abs(r)) <= 1e-12 and np.allclose(z, [1.0, -1.0], atol=1e-10)
    assert n == res.n


@pytest.mark.slow
def test_uvlm_periodic_trim_converges_at_1_m_s(hawkmoth):
    """1 m/s, where LM stalled at residual 1e-2 while the wing's root lobe passed through its
    mirror image (no wing–image core): the periodic orbit is now found to the default
    tolerance 1e-7 (seen: 1e-15 in 76 evaluations with MINPACK LM; 1.6e-8 in 21 periodic
    evaluations with the Broyden updates)."""
    tr = trim(hawkmoth, 1.0, aero="uvlm", n_steps=40)
    assert tr.method == "periodic" and tr.converged
    assert max(abs(x) for x in tr.residual_vector) <= 1e-7


def test_a_trial_frequency_out_of_range_is_a_rejected_step_not_an_error():
    """A solver's trial point with f <= 0 (MINPACK's LM stepped to f = -147.6 Hz in the UVLM
    averaged trim at 3 m/s, and the ParameterError of the kinematics ended the study in a
    traceback) is a rejected step, which the solvers answer by shrinking the step."""
    from insectdyn.flight.results import no_progress
    from insectdyn.flight.trim_numeric import _reported

    calls = []
    res = _reported(lambda z: calls.append(z) or z, "averaged", no_progress)
    with pytest.raises(StepRejected, match="frequency"):
        res(np.array([-147.6, 0.0, 0.0]))
    assert not calls  # refused before the simulation
    assert np.allclose(res(np.array([20.0, 0.1, 0.2])), [20.0, 0.1, 0.2])


def test_trial_point_out_of_range_is_a_rejected_step_and_a_last_iterate_a_failed_solve():
    """A solver's trial kinematics out of the physical range (sweep mean 500°) is a
    StepRejected, which the solvers answer by shrinking their step; the same as the last
    iterate is a ConvergenceError with the residual, never a ParameterError (bad input)."""
    import math

    import numpy as np
    import pytest

    from insectdyn.errors import ConvergenceError, ParameterError, StepRejected
    from insectdyn.flight.trim_numeric import _final_kin, _trial_kin
    from insectdyn.kinematics.presets import kinematics_preset

    kin0 = kinematics_preset(1.0, 0.026)
    bad = np.array([25.0, math.radians(500.0), math.radians(90.0)])
    with pytest.raises(StepRejected, match="trial point out of range"):
        _trial_kin(kin0, bad)
    with pytest.raises(ConvergenceError, match="left the physical range.*residual 0.5") as e:
        _final_kin(kin0, bad, "trim at 1 m/s", np.array([0.5, 0.1]))
    assert not isinstance(e.value, ParameterError)
    good = _trial_kin(kin0, np.array([25.0, -0.2, 1.5]))
    assert good.frequency_hz == 25.0


def test_levenberg_marquardt_stops_at_the_tolerance_with_a_jacobian_there():
    """MINPACK's own tests are on the step and the decrease, not on ‖r‖: the solve stops at the
    first evaluation within ``tol`` (1e-6 here, against 1e-12 refined further by MINPACK from
    the same start), and returns the forward-difference Jacobian at that point, within 1e-4
    of the exact one (the linear part A plus the quadratic terms' derivative, tiny there)."""
    f, root = _ill_conditioned()
    z0 = root + np.array([0.5, 0.01, -0.01])
    coarse, fine = _Counted(f), _Counted(f)
    loose = levenberg_marquardt(coarse, z0, np.array([1.0, 0.1, 0.1]), 1e-6, 50)
    tight = levenberg_marquardt(fine, z0, np.array([1.0, 0.1, 0.1]), 1e-12, 50)
    assert 1e-12 < np.max(np.abs(loose.r)) <= 1e-6 and np.max(np.abs(tight.r)) <= 1e-12
    assert loose.evaluations == coarse.n < tight.evaluations == fine.n
    A = np.array([[-0.128, 75.4, 91.9], [-0.123, 41.5, 74.8], [0.0152, 132.6, -51.0]])
    assert np.allclose(loose.jacobian, A, rtol=1e-4, atol=1e-4 * np.abs(A).max())
