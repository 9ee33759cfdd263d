"""Floquet analysis of linear time-periodic systems, independent of any flight model.

For ẋ = A(t) x with A(t + T) = A(t), the monodromy matrix Φ(T) (the state-transition matrix
over one period, Φ' = A(t) Φ, Φ(0) = I) has eigenvalues μ_k, the Floquet (characteristic)
multipliers; the solution along eigenvector v_k grows by μ_k per period, so the periodic orbit
is asymptotically stable iff every |μ_k| < 1. The Floquet exponents λ_k = log(μ_k)/T are the
time-periodic counterpart of the eigenvalues of a constant system and are compared with the
eigenvalues of the wingbeat-averaged A⁺ (Wu & Sun 2012, J. R. Soc. Interface 9:2033,
doi 10.1098/rsif.2012.0072; Floquet 1883; e.g. Nayfeh & Mook, Nonlinear Oscillations, §5.2).

Branch: λ_k is defined only modulo 2πi/T. This module uses the principal logarithm,
Im(log μ) ∈ (-π, π], so Im λ ∈ (-π/T, π/T]; a negative real multiplier gives Im λ = π/T.
:func:`compare_with_averaged` can shift each exponent by 2πik/T to the branch nearest the
averaged eigenvalue it is paired with.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

from insectdyn.errors import ConvergenceError, ParameterError


def _c2l(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def _l2c(pair: Sequence[float] | complex) -> complex:
    if isinstance(pair, (complex, float, int)):
        return complex(pair)
    return complex(float(pair[0]), float(pair[1]))


def _check_period(period: float) -> float:
    period = float(period)
    if not math.isfinite(period) or period <= 0.0:
        raise ParameterError(f"period must be finite and > 0, got {period!r}")
    return period


@dataclass(frozen=True)
class FloquetModes:
    """Floquet multipliers, exponents and eigenvectors of one monodromy matrix.

    Sorted by decreasing |μ| (least stable first).

    Attributes:
        period: T, in the time unit of the system (s, or 1 for t⁺ = t/T).
        multipliers: μ_k, eigenvalues of Φ(T).
        exponents: λ_k = log(μ_k)/T, principal branch (Im λ ∈ (-π/T, π/T]).
        exponents_per_period: log(μ_k) = λ_k T; with T the wingbeat period these are directly
            comparable with the eigenvalues of the nondimensional A⁺ (time unit T).
        eigenvectors: eigenvector of μ_k, scaled to unit 2-norm with its largest component real
            and positive, or to component ``normalise_index`` = 1 when that was asked for.
        stable: |μ_k| < 1 for each k.
    """

    period: float
    multipliers: tuple[complex, ...]
    exponents: tuple[complex, ...]
    exponents_per_period: tuple[complex, ...]
    eigenvectors: tuple[tuple[complex, ...], ...]
    stable: tuple[bool, ...]

    @property
    def is_stable(self) -> bool:
        """True when every multiplier is inside the unit circle."""
        return all(self.stable)

    @property
    def max_multiplier_modulus(self) -> float:
        """max_k |μ_k|."""
        return max(abs(m) for m in self.multipliers)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; complex numbers as [re, im]."""
        return {
            "period": self.period,
            "multipliers": [_c2l(z) for z in self.multipliers],
            "exponents": [_c2l(z) for z in self.exponents],
            "exponents_per_period": [_c2l(z) for z in self.exponents_per_period],
            "eigenvectors": [[_c2l(z) for z in v] for v in self.eigenvectors],
            "stable": list(self.stable),
            "is_stable": self.is_stable,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FloquetModes:
        """Inverse of :meth:`to_dict`."""
        return cls(
            period=float(data["period"]),
            multipliers=tuple(_l2c(z) for z in data["multipliers"]),
            exponents=tuple(_l2c(z) for z in data["exponents"]),
            exponents_per_period=tuple(_l2c(z) for z in data["exponents_per_period"]),
            eigenvectors=tuple(tuple(_l2c(z) for z in v) for v in data["eigenvectors"]),
            stable=tuple(bool(s) for s in data["stable"]),
        )


def _validated_monodromy(Phi: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    arr = np.asarray(Phi)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise ParameterError(f"Phi must be a non-empty square matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError("Phi must be finite (found NaN or inf)")
    return arr


def _unit_vector(v: np.ndarray) -> np.ndarray:
    v = v / np.linalg.norm(v)
    k = int(np.argmax(np.abs(v)))
    return v * (abs(v[k]) / v[k])  # largest component real positive: a reproducible phase


def _scaled(v: np.ndarray, index: int | None) -> np.ndarray:
    u = _unit_vector(v)
    if index is not None and abs(u[index]) > 1e-10:
        return u / u[index]
    return u


def floquet_from_monodromy(
    Phi: np.ndarray | Sequence[Sequence[float]],
    period: float,
    *,
    normalise_index: int | None = None,
) -> FloquetModes:
    """Floquet multipliers μ = eig(Φ(T)) and exponents λ = log(μ)/T (principal branch).

    Args:
        Phi: monodromy matrix Φ(T), n x n, finite and nonsingular (for an ODE,
            det Φ = exp(∫₀ᵀ tr A dt) > 0 by Liouville's formula).
        period: T > 0.
        normalise_index: if given, eigenvectors are scaled so that this component is 1
            (e.g. 3 for δΘ, as the paper's Table 2 and :func:`insectdyn.flight.modes.
            analyse_modes`); eigenvectors where it vanishes keep the unit-norm scaling.

    Raises:
        ParameterError: bad shape, non-finite entries, non-positive period or a zero
            multiplier (singular Φ, which no linear ODE produces).
    """
    arr = _validated_monodromy(Phi)
    period = _check_period(period)
    n = arr.shape[0]
    if normalise_index is not None and not 0 <= normalise_index < n:
        raise ParameterError(f"normalise_index must be in [0, {n - 1}], got {normalise_index}")
    mu, vecs = np.linalg.eig(arr)
    if np.any(np.abs(mu) == 0.0):
        raise ParameterError("Phi is singular (a zero multiplier); not a monodromy matrix")
    order = np.argsort(-np.abs(mu), kind="stable")
    mu, vecs = mu[order], vecs[:, order]
    log_mu = np.log(mu.astype(complex))  # principal branch: Im in (-pi, pi]
    return FloquetModes(
        period=period,
        multipliers=tuple(complex(z) for z in mu),
        exponents=tuple(complex(z) for z in log_mu / period),
        exponents_per_period=tuple(complex(z) for z in log_mu),
        eigenvectors=tuple(
            tuple(complex(z) for z in _scaled(vecs[:, k], normalise_index))
            for k in range(len(mu))
        ),
        stable=tuple(bool(abs(z) < 1.0) for z in mu),
    )


# --------------------------------------------------------------------------------------------
# pairing with the averaged system
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExponentPair:
    """A Floquet exponent matched to an eigenvalue of the averaged system.

    ``floquet`` is the exponent on the branch used for the match; ``rel_diff`` is
    |floquet - averaged| / |averaged| (None when the averaged eigenvalue is 0).
    """

    floquet: complex
    averaged: complex
    abs_diff: float
    rel_diff: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "floquet": _c2l(self.floquet),
            "averaged": _c2l(self.averaged),
            "abs_diff": self.abs_diff,
            "rel_diff": self.rel_diff,
        }


@dataclass(frozen=True)
class ExponentComparison:
    """Result of :func:`compare_with_averaged`."""

    pairs: tuple[ExponentPair, ...]
    unmatched_floquet: tuple[complex, ...]
    unmatched_averaged: tuple[complex, ...]

    @property
    def max_abs_diff(self) -> float:
        """Largest |λ_F - λ_avg| over the pairs."""
        return max((p.abs_diff for p in self.pairs), default=0.0)

    @property
    def max_rel_diff(self) -> float | None:
        """Largest relative difference over the pairs with a nonzero averaged eigenvalue."""
        rel = [p.rel_diff for p in self.pairs if p.rel_diff is not None]
        return max(rel) if rel else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "pairs": [p.to_dict() for p in self.pairs],
            "unmatched_floquet": [_c2l(z) for z in self.unmatched_floquet],
            "unmatched_averaged": [_c2l(z) for z in self.unmatched_averaged],
            "max_abs_diff": self.max_abs_diff,
            "max_rel_diff": self.max_rel_diff,
        }


def _as_complex_vector(name: str, values: Sequence[complex] | np.ndarray) -> np.ndarray:
    arr = np.asarray(values, dtype=complex).ravel()
    if arr.size == 0:
        raise ParameterError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite")
    return arr


def _nearest_branch(lam_f: np.ndarray, lam_a: np.ndarray, period: float) -> np.ndarray:
    """[i, j]: λ_F,i + 2πik/T with k chosen to be nearest λ_avg,j."""
    step = 2.0 * math.pi / period
    k = np.round((lam_a.imag[None, :] - lam_f.imag[:, None]) / step)
    return lam_f[:, None] + 1j * step * k


def compare_with_averaged(
    floquet_exponents: Sequence[complex] | np.ndarray,
    averaged_eigenvalues: Sequence[complex] | np.ndarray,
    period: float | None = None,
) -> ExponentComparison:
    """Pair Floquet exponents with averaged-system eigenvalues and report their differences.

    The pairing minimises the total distance Σ|λ_F - λ_avg| (Hungarian algorithm,
    scipy.optimize.linear_sum_assignment), ties broken by Σ|λ_F - λ_avg|² and otherwise
    the same in every process (comment below); with unequal counts the surplus is reported as
    unmatched. Both inputs must be in the same time unit (e.g. exponents_per_period against
    the eigenvalues of A⁺).

    Args:
        floquet_exponents: λ_F (any branch).
        averaged_eigenvalues: eigenvalues of the averaged constant system.
        period: if given, each exponent is first moved by 2πik/T to the branch nearest the
            eigenvalue it is compared with (Floquet exponents are defined modulo 2πi/T); if
            None, the exponents are compared as given.
    """
    lam_f = _as_complex_vector("floquet_exponents", floquet_exponents)
    lam_a = _as_complex_vector("averaged_eigenvalues", averaged_eigenvalues)
    if period is None:
        candidates = np.broadcast_to(lam_f[:, None], (lam_f.size, lam_a.size))
    else:
        candidates = _nearest_branch(lam_f, lam_a, _check_period(period))
    cost = np.abs(candidates - lam_a[None, :])
    # Ties: on the real line two real exponents both above (or below) two real eigenvalues
    # pair either way at the same total, and of those the order-preserving pairing is the one
    # meant, which the smaller Σ|λ_F - λ_avg|² picks (weight 1e-6: a tie-break only); a real
    # exponent is equally far from both members of a conjugate pair, which ties exactly
    # whatever the weight, and there the cost rounded to 12 digits lets every process decide
    # the same (unrounded, the last bit chose differently on a Dask worker and in the client:
    # qs+body at 1 m/s, dof 6)
    rows, cols = linear_sum_assignment(np.round(cost + 1e-6 * cost**2, 12))
    pairs = []
    for i, j in zip(rows, cols, strict=True):
        a = complex(lam_a[j])
        d = float(cost[i, j])
        pairs.append(
            ExponentPair(
                floquet=complex(candidates[i, j]),
                averaged=a,
                abs_diff=d,
                rel_diff=None if a == 0 else d / abs(a),
            )
        )
    pairs.sort(key=lambda p: (-p.averaged.real, -p.averaged.imag))
    return ExponentComparison(
        pairs=tuple(pairs),
        unmatched_floquet=tuple(complex(z) for k, z in enumerate(lam_f) if k not in set(rows)),
        unmatched_averaged=tuple(complex(z) for k, z in enumerate(lam_a) if k not in set(cols)),
    )


# --------------------------------------------------------------------------------------------
# numerical monodromy of a given A(t)
# --------------------------------------------------------------------------------------------


def _checked_a(A_of_t: Callable[[float], np.ndarray], t: float, n: int | None) -> np.ndarray:
    a = np.asarray(A_of_t(t), dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        raise ParameterError(f"A_of_t({t}) must return a square (n, n) array, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"A_of_t({t}) is not finite")
    return a


def monodromy_numerical(
    A_of_t: Callable[[float], np.ndarray],
    period: float,
    n_steps: int = 200,
    *,
    method: str = "rk4",
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> np.ndarray:
    """Monodromy matrix Φ(T) of ẋ = A(t) x by integrating Φ' = A(t) Φ, Φ(0) = I, over [0, T].

    Args:
        A_of_t: t -> (n, n) array, T-periodic (periodicity is the caller's claim).
        period: T > 0.
        n_steps: number of fixed steps for ``method='rk4'`` (global error O(h⁴), h = T/n).
        method: 'rk4' (classical fixed-step Runge-Kutta) or 'solve_ivp' (scipy DOP853,
            adaptive with ``rtol``/``atol``).

    Raises:
        ParameterError: bad period, n_steps, method, or A_of_t output.
        ConvergenceError: solve_ivp failed; the message carries its status.
    """
    period = _check_period(period)
    n = _checked_a(A_of_t, 0.0, None).shape[0]
    if method == "rk4":
        if int(n_steps) != n_steps or n_steps < 1:
            raise ParameterError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        return _rk4_monodromy(A_of_t, period, int(n_steps), n)
    if method == "solve_ivp":
        return _ivp_monodromy(A_of_t, period, n, rtol, atol)
    raise ParameterError(f"method must be 'rk4' or 'solve_ivp', got {method!r}")


def _rk4_monodromy(
    A_of_t: Callable[[float], np.ndarray], period: float, n_steps: int, n: int
) -> np.ndarray:
    h = period / n_steps
    phi = np.eye(n)
    a_next = _checked_a(A_of_t, 0.0, n)
    for k in range(n_steps):
        t = k * h
        a0 = a_next
        a_mid = _checked_a(A_of_t, t + 0.5 * h, n)
        a_next = _checked_a(A_of_t, t + h, n)
        k1 = a0 @ phi
        k2 = a_mid @ (phi + 0.5 * h * k1)
        k3 = a_mid @ (phi + 0.5 * h * k2)
        k4 = a_next @ (phi + h * k3)
        phi = phi + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    if not np.all(np.isfinite(phi)):
        raise ConvergenceError("RK4 monodromy overflowed (non-finite entries); reduce the step")
    return phi


def _ivp_monodromy(
    A_of_t: Callable[[float], np.ndarray], period: float, n: int, rtol: float, atol: float
) -> np.ndarray:
    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return (_checked_a(A_of_t, t, n) @ y.reshape(n, n)).ravel()

    sol = solve_ivp(rhs, (0.0, period), np.eye(n).ravel(), method="DOP853",
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise ConvergenceError(
            f"solve_ivp failed on the monodromy ODE: status {sol.status}, {sol.message}"
        )
    return sol.y[:, -1].reshape(n, n)
