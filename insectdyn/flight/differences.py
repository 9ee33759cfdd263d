"""Central-difference stability derivatives that check their own step convergence.

A model without a CasADi form (the UVLM, a user's numeric model) is differentiated by central
differences of its wingbeat-mean wrench. Each column is evaluated at two steps, h and 2h:

    D(h) = [W(x + h e_j) − W(x − h e_j)] / 2h,     D(2h) likewise,

and D(h) is returned. For a mean wrench that is smooth at the scale of the step, the two differ
by the truncation error only, D(2h) − D(h) = 3 c h² + O(h⁴) (c = W'''/6; Richardson's
extrapolation D(h) + [D(h) − D(2h)]/3 removes it), far below any tolerance at the default
relative step 1e-4. A larger difference means that the mean is not a smooth function of the
velocity at that scale — round-off or noise of O(ε/h), a kink, or a wake whose sensitivity to
the perturbation grows from wingbeat to wingbeat — and the derivative is not to be trusted:
:class:`DerivativeConvergence` keeps |D(h) − D(2h)| per derivative in the nondimensional units
of A⁺ (eq. 19) and flags it against ``rtol |D⁺| + atol``.

Why 2h and not the cheaper forward difference (one base run instead of two runs a column): a
rough term n(x) spoils D(h) by its odd part about x, [n(h) − n(−h)]/2h, while the forward
difference differs from D(h) by its even part, [n(h) − 2n(0) + n(−h)]/2h, which can vanish
where the odd part does not; D(2h) carries the odd part at another scale. Tried: the rough test
load of tests/flight/test_derivative_convergence.py, odd about its hover point, passed the
forward check unflagged and is flagged by this one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

Runs = Callable[[Callable[[np.ndarray], np.ndarray], Sequence[np.ndarray]], list[np.ndarray]]
"""How independent simulations are evaluated: ``runs(f, points)`` returns ``[f(p) for p in
points]``, in order, computed anywhere (e.g. as Dask tasks of their own,
:mod:`insectdyn.study.executor`); ``f`` and the points must then pickle. None: one after the
other, here."""

def evaluate_runs(f: Callable[[np.ndarray], np.ndarray], points: Sequence[np.ndarray],
                  runs: Runs | None, progress: Callable[[str], None], per_column: int,
                  column: Callable[[int], str], together: str) -> list[np.ndarray]:
    """``[f(p) for p in points]``: here, one after the other, with ``progress(column(k))``
    before the k-th group of ``per_column`` points, or all at once by ``runs`` (:data:`Runs`)
    after ``progress(together)``; the same numbers either way."""
    if runs is not None:
        progress(together)
        return list(runs(f, points))
    values = []
    for k in range(0, len(points), per_column):
        progress(column(k // per_column))
        values.extend(f(p) for p in points[k:k + per_column])
    return values


RTOL = 0.05
"""Relative tolerance of |D⁺(h) − D⁺(2h)|: 5 % of the derivative (a smooth mean is O(h²) ≈ 1e-8
apart at the default step, so any disagreement above round-off is a symptom, not truncation)."""
ATOL = 0.01
"""Absolute tolerance in nondimensional units (eq. 17 scales; the hawkmoth's qs derivatives are
O(0.1–1)): keeps a derivative that is zero by symmetry from failing on round-off."""


@dataclass
class DerivativeConvergence:
    """Step convergence of difference derivatives (module docstring).

    ``names``: the derivatives (e.g. ``"X_u"``) in the row-major order of ``d_h``/``d_2h``;
    ``d_h``, ``d_2h``: the nondimensional derivatives at the steps h (``step``, relative, as
    :func:`insectdyn.stability` takes it) and 2h; ``error``: |D⁺(h) − D⁺(2h)|;
    ``converged``: ``error ≤ rtol |D⁺(h)| + atol`` per derivative.
    """

    step: float
    names: list[str]
    d_h: np.ndarray
    d_2h: np.ndarray
    rtol: float = RTOL
    atol: float = ATOL

    @property
    def error(self) -> np.ndarray:
        return np.abs(self.d_h - self.d_2h)

    @property
    def converged(self) -> np.ndarray:
        return self.error <= self.rtol * np.abs(self.d_h) + self.atol

    @property
    def not_converged(self) -> list[str]:
        """Names of the derivatives that fail the test."""
        return [n for n, ok in zip(self.names, self.converged.ravel(), strict=True) if not ok]

    @property
    def warning(self) -> str | None:
        """A one-line warning naming the derivatives that do not converge, or None."""
        bad = self.not_converged
        if not bad:
            return None
        err = dict(zip(self.names, self.error.ravel(), strict=True))
        val = dict(zip(self.names, self.d_h.ravel(), strict=True))
        worst = max(bad, key=lambda n: err[n])
        return (f"difference derivatives not converged in the step ({len(bad)} of "
                f"{len(self.names)}: {', '.join(bad)}); worst {worst}+ = {val[worst]:.3g} "
                f"with |D+(h) - D+(2h)| = {err[worst]:.3g} at step {self.step:g} "
                f"(tolerance {self.rtol:g}|D+| + {self.atol:g})")

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.step, "rtol": self.rtol, "atol": self.atol,
                "d_h": dict(zip(self.names, map(float, self.d_h.ravel()), strict=True)),
                "d_2h": dict(zip(self.names, map(float, self.d_2h.ravel()), strict=True)),
                "converged": dict(zip(self.names, map(bool, self.converged.ravel()),
                                      strict=True)),
                "not_converged": self.not_converged, "warning": self.warning}


def central_differences(mean: Callable[[np.ndarray], np.ndarray], h: np.ndarray,
                        labels: Sequence[str], progress: Callable[[str], None],
                        runs: Runs | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(D(h), D(2h)): central differences of ``mean`` (a wrench mean of the perturbation vector,
    length ``len(h)``) at the steps ``h`` and ``2h`` per column; 4 evaluations per column, one
    after the other or all at once by ``runs`` (:data:`Runs`), the same numbers."""
    n = len(h)
    e = np.diag(h)
    points = [c * e[j] for j in range(n) for c in (1.0, -1.0, 2.0, -2.0)]
    values = evaluate_runs(
        mean, points, runs, progress, 4,
        lambda j: f"stability column {j + 1}/{n} ({labels[j]}, central differences)",
        f"stability columns: {len(points)} runs at once")
    w = np.asarray(values, float).reshape(n, 4, -1)
    cols_h = (w[:, 0] - w[:, 1]) / (2 * h[:, None])
    cols_2h = (w[:, 2] - w[:, 3]) / (4 * h[:, None])
    return cols_h.T, cols_2h.T
