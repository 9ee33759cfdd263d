"""Tests of insectdyn.flight.floquet_math against closed-form and perturbative monodromies."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from insectdyn.errors import ConvergenceError, ParameterError
from insectdyn.flight.floquet_math import (
    FloquetModes,
    compare_with_averaged,
    floquet_from_monodromy,
    monodromy_numerical,
)
from insectdyn.flight.modes import analyse_modes


def _a0() -> np.ndarray:
    """A constant 4x4 of eq. 19's shape: eigenvalues -0.6, -0.2, 0.15 ± 0.35i (time unit T)."""
    rng = np.random.default_rng(11)
    v_osc = np.r_[rng.normal(size=3) + 1j * rng.normal(size=3), 1.0]
    V = np.column_stack([np.r_[rng.normal(size=3), 1.0], np.r_[rng.normal(size=3), 1.0],
                         v_osc, v_osc.conj()])
    lam = np.array([-0.6, -0.2, 0.15 + 0.35j, 0.15 - 0.35j])
    return (V @ np.diag(lam) @ np.linalg.inv(V)).real


A0_EIGS = np.array([-0.6, -0.2, 0.15 + 0.35j, 0.15 - 0.35j])


# ------------------------------------------------------------------ monodromy of known systems


@pytest.mark.validation
def test_scalar_modulated_system_rk4_converges_at_fourth_order():
    """ẋ = a(t) A0 x, a = 1 + ε cos(2πt/T): A(t) commute, so Φ(T) = expm(A0 ∫₀ᵀ a) =
    expm(A0 T). RK4's global error is O(h⁴): doubling n must divide it by ~16."""
    A0, T, eps = _a0(), 1.0, 0.5

    def a_of_t(t: float) -> np.ndarray:
        return (1.0 + eps * math.cos(2 * math.pi * t / T)) * A0

    exact = expm(A0 * T)
    errors = [np.max(np.abs(monodromy_numerical(a_of_t, T, n) - exact)) for n in (20, 40, 80, 160)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(3)]
    # pre-asymptotically the modulation's error terms fall faster than h^4 (observed order ~5
    # at n = 20-80); the asymptotic order must be 4
    assert all(p > 3.7 for p in orders), (errors, orders)
    assert 3.7 < orders[-1] < 4.3, (errors, orders)
    assert errors[-1] < 1e-10
    np.testing.assert_allclose(monodromy_numerical(a_of_t, T, method="solve_ivp"), exact,
                               atol=1e-9)


def _triangular_case(eps: float, T: float):
    w = 2 * math.pi / T

    def a_of_t(t: float) -> np.ndarray:
        return np.array([[-1.0 + eps * math.cos(w * t), math.cos(w * t)],
                         [0.0, -0.5 + eps * math.sin(w * t)]])

    def int11(t: float) -> float:
        return -t + eps * math.sin(w * t) / w

    def int22(t: float) -> float:
        return -0.5 * t + eps * (1.0 - math.cos(w * t)) / w

    phi12, _ = quad(lambda s: math.exp(int11(T) - int11(s)) * math.cos(w * s)
                    * math.exp(int22(s)), 0.0, T, epsabs=1e-14, epsrel=1e-13)
    exact = np.array([[math.exp(int11(T)), phi12], [0.0, math.exp(int22(T))]])
    return a_of_t, exact


@pytest.mark.validation
def test_triangular_periodic_system_matches_closed_form():
    """Upper-triangular periodic A(t): Φ₁₁ = exp∫a₁₁, Φ₂₂ = exp∫a₂₂ and
    Φ₁₂ = ∫₀ᵀ exp(∫ₛᵀa₁₁) a₁₂(s) exp(∫₀ˢa₂₂) ds (quadrature to 1e-13). The periodic parts
    integrate to zero, so the exponents are exactly -1 and -0.5, the averaged eigenvalues."""
    T = 2.0
    a_of_t, exact = _triangular_case(0.7, T)
    errors = [np.max(np.abs(monodromy_numerical(a_of_t, T, n) - exact)) for n in (20, 40, 80)]
    assert errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12, errors
    Phi = monodromy_numerical(a_of_t, T, method="solve_ivp")
    np.testing.assert_allclose(Phi, exact, atol=1e-10)
    F = floquet_from_monodromy(Phi, T)
    cmp = compare_with_averaged(F.exponents, [-1.0, -0.5])
    assert cmp.max_abs_diff < 1e-9
    assert F.is_stable


@pytest.mark.validation
def test_mathieu_exponent_matches_perturbation_series():
    """ẍ + (δ + ε cos t) x = 0 (T = 2π). With t = 2z it is DLMF 28.2.1,
    w'' + (a - 2q cos 2z) w = 0, a = 4δ, q = -2ε, whose characteristic exponent ν obeys
    DLMF 28.15.1: a = ν² + q²/(2(ν²-1)) + (5ν²+7)q⁴/(32(ν²-1)³(ν²-4)) + O(q⁶); the
    Floquet exponent of the t-system is iν/2. The averaged system gives ±i√δ. The series
    residual must be O(ε⁶) (ratio 2⁶ = 64 when ε halves), while averaging misses O(ε²)."""
    delta, T = 0.6, 2 * math.pi
    averaged = [1j * math.sqrt(delta), -1j * math.sqrt(delta)]
    residuals, averaging_errors = [], []
    for eps in (0.1, 0.05):
        def a_of_t(t: float, eps: float = eps) -> np.ndarray:
            return np.array([[0.0, 1.0], [-(delta + eps * math.cos(t)), 0.0]])

        F = floquet_from_monodromy(monodromy_numerical(a_of_t, T, 1000), T)
        assert all(abs(abs(m) - 1.0) < 1e-10 for m in F.multipliers)  # Hamiltonian, stable
        pairs = compare_with_averaged(F.exponents, averaged, period=T).pairs
        nu_t = next(p.floquet for p in pairs if p.averaged.imag > 0).imag
        nu2, q = 4 * nu_t**2, 2 * eps
        a = nu2 + q**2 / (2 * (nu2 - 1)) + (5 * nu2 + 7) * q**4 / (32 * (nu2 - 1) ** 3
                                                                      * (nu2 - 4))
        residuals.append(abs(a - 4 * delta))
        averaging_errors.append(abs(nu_t - math.sqrt(delta)))
    assert 40 < residuals[0] / residuals[1] < 100, residuals
    assert residuals[1] < 1e-7
    assert min(averaging_errors) > 1000 * residuals[1]


def test_liouville_determinant_for_non_commuting_system():
    """det Φ(T) = exp(∫₀ᵀ tr A dt) (Liouville); damped Mathieu, tr A = -c₀ - c₁ sin t."""
    c0, c1, T = 0.3, 0.2, 2 * math.pi

    def a_of_t(t: float) -> np.ndarray:
        return np.array([[0.0, 1.0], [-(1.3 + 0.4 * math.cos(t)), -(c0 + c1 * math.sin(t))]])

    # adaptive DOP853 at rtol 1e-12: the determinant is then accurate to ~1e-11 relative
    Phi = monodromy_numerical(a_of_t, T, method="solve_ivp", rtol=1e-12, atol=1e-14)
    assert np.linalg.det(Phi) == pytest.approx(math.exp(-c0 * T), rel=1e-9)


# ------------------------------------------------------------------ exponents and averaging


def test_constant_system_exponents_are_the_eigenvalues():
    """With no periodic part Φ(T) = expm(A0 T) and λ = log μ / T = eig(A0) (|Im λ|T < π)."""
    A0, T = _a0(), 1.0
    F = floquet_from_monodromy(expm(A0 * T), T)
    cmp = compare_with_averaged(F.exponents, A0_EIGS)
    assert cmp.max_rel_diff < 1e-10
    assert F.stable == tuple(abs(m) < 1 for m in F.multipliers)
    assert not F.is_stable  # the oscillatory pair is unstable
    assert F.exponents_per_period == pytest.approx(tuple(z * T for z in F.exponents))
    # eigenvectors of expm(A0 T) are those of A0; with δΘ = 1 they match analyse_modes
    Fn = floquet_from_monodromy(expm(A0 * T), T, normalise_index=3)
    for mode in analyse_modes(A0):
        k = int(np.argmin([abs(z - mode.eigenvalue) for z in Fn.exponents]))
        np.testing.assert_allclose(Fn.eigenvectors[k], mode.eigenvector, atol=1e-10)


def test_branch_shift_recovers_fast_oscillation():
    """Im λ T = 5 > π: the principal log aliases it; the branch-aware pairing undoes that."""
    lam = np.array([-0.1 + 5.0j, -0.1 - 5.0j])
    A0 = np.array([[-0.1, 5.0], [-5.0, -0.1]])
    F = floquet_from_monodromy(expm(A0), 1.0)
    assert all(-math.pi < z.imag <= math.pi for z in F.exponents)
    assert compare_with_averaged(F.exponents, lam).max_abs_diff > 1.0  # aliased
    assert compare_with_averaged(F.exponents, lam, period=1.0).max_abs_diff < 1e-12


def test_negative_multiplier_branch_and_ordering():
    F = floquet_from_monodromy(np.diag([0.5, 2.0, -0.9]), 2.0)
    assert F.multipliers == (2.0, -0.9, 0.5)
    assert F.stable == (False, True, True)
    assert F.exponents[1] == pytest.approx(complex(math.log(0.9) / 2.0, math.pi / 2.0))
    assert F.max_multiplier_modulus == 2.0


def test_compare_unequal_sizes_and_zero_eigenvalue():
    cmp = compare_with_averaged([0.0 + 0j, -1.0, 3.0], [-1.1, 0.0])
    assert len(cmp.pairs) == 2
    assert cmp.unmatched_floquet == (3.0 + 0j,)
    zero = next(p for p in cmp.pairs if p.averaged == 0)
    assert zero.rel_diff is None
    minus = next(p for p in cmp.pairs if p.averaged == -1.1)
    assert minus.rel_diff == pytest.approx(0.1 / 1.1)
    json.dumps(cmp.to_dict())


def test_pairing_of_a_tie_does_not_depend_on_the_last_bit():
    """A real exponent is equally far from both members of a conjugate pair, so two
    assignments tie (qs+body, 1 m/s, dof 6: the exponent 0.311 between -0.010 +- 0.382i);
    moved off the real axis by +-1e-15 it chose opposite members before the distances were
    rounded (tried), and now the same one. Likewise on the real line."""
    averaged = [-0.010 + 0.382j, -0.010 - 0.382j, -1.105]
    pairings = []
    for eps in (1e-15, -1e-15):
        floquet = [-0.386 + 0.574j, -0.386 - 0.574j, 0.311 + eps * 1j]
        c = compare_with_averaged(floquet, averaged)
        pairings.append([(p.averaged, round(p.floquet.real, 9)) for p in c.pairs])
    assert pairings[0] == pairings[1]
    # two real exponents above two real eigenvalues pair either way at the same total
    # distance (uvlm in hover): the order-preserving pairing, by the squared distances
    c = compare_with_averaged([-0.9932, -0.1138], [-4.5915, -1.4915])
    assert [(p.averaged, p.floquet) for p in c.pairs] == [(-1.4915, -0.1138), (-4.5915, -0.9932)]


def test_floquet_modes_json_round_trip():
    F = floquet_from_monodromy(expm(_a0()), 1.0)
    back = FloquetModes.from_dict(json.loads(json.dumps(F.to_dict())))
    assert back == F


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    ("phi", "period", "match"),
    [
        (np.ones((2, 3)), 1.0, "square"),
        (np.full((2, 2), np.nan), 1.0, "finite"),
        (np.eye(2), 0.0, "period"),
        (np.diag([1.0, 0.0]), 1.0, "singular"),
    ],
)
def test_floquet_from_monodromy_rejects_bad_input(phi, period, match):
    with pytest.raises(ParameterError, match=match):
        floquet_from_monodromy(phi, period)


def test_monodromy_numerical_rejects_bad_input():
    with pytest.raises(ParameterError, match="square"):
        monodromy_numerical(lambda t: np.ones((2, 3)), 1.0)
    with pytest.raises(ParameterError, match="finite"):
        monodromy_numerical(lambda t: np.array([[np.nan]]), 1.0)
    with pytest.raises(ParameterError, match="n_steps"):
        monodromy_numerical(lambda t: np.eye(2), 1.0, 0)
    with pytest.raises(ParameterError, match="method"):
        monodromy_numerical(lambda t: np.eye(2), 1.0, method="euler")
    with pytest.raises(ParameterError, match="period"):
        monodromy_numerical(lambda t: np.eye(2), -1.0)


def test_rk4_overflow_raises_convergence_error():
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(ConvergenceError):
        monodromy_numerical(lambda t: 1e80 * np.eye(2), 1.0, 1)
