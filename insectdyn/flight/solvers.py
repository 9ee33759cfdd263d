"""Generic root finders for residuals evaluated by simulation (no derivatives available):
Newton with difference Jacobians and Broyden updates, Levenberg–Marquardt (MINPACK), and
Levenberg–Marquardt with Broyden updates, which :mod:`insectdyn.flight.trim_numeric` uses for
both its trims (one residual per iteration instead of a fresh Jacobian's ``n + 1``). They know
nothing of flight.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from insectdyn.errors import StepRejected


def newton_broyden(residual: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                   steps: np.ndarray, tol: float, max_iter: int,
                   max_step: np.ndarray | None = None, broyden: bool = True,
                   ) -> tuple[np.ndarray, np.ndarray, int]:
    """Newton with a forward-difference Jacobian (step ``steps``), Broyden updates, a step
    limited componentwise to ``max_step`` (a trust region: far from the root the linear model is
    not to be believed) and backtracking; returns the best iterate, its residual and the
    number of iterations."""
    z, r = np.array(z0, float), residual(z0)
    J, fresh = None, False
    for it in range(1, max_iter + 1):
        if np.max(np.abs(r)) <= tol:
            return z, r, it - 1
        if J is None:
            J = np.column_stack([(residual(z + e) - r) / h for e, h in
                                 zip(np.diag(steps), steps, strict=True)])
            fresh = True
        dz = np.linalg.lstsq(J, -r, rcond=None)[0]
        if max_step is not None:
            dz = dz / max(1.0, float(np.max(np.abs(dz) / max_step)))
        lam, improved = 1.0, False
        for _ in range(6):
            z_new = z + lam * dz
            try:
                r_new = residual(z_new)
            except (StepRejected, FloatingPointError):  # a bad trial point, not bad input
                lam /= 2
                continue
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                improved = True
                break
            lam /= 2
        if not improved:
            if not fresh:
                J = None  # the Broyden Jacobian went stale: difference afresh
                continue
            return z, r, it  # a fresh Jacobian gives no descent either: stalled
        s, y = z_new - z, r_new - r
        J = J + np.outer(y - J @ s, s) / (s @ s) if broyden else None
        fresh = False
        z, r = z_new, r_new
    return z, r, max_iter


class Root(NamedTuple):
    """What a root finder found: the best iterate ``z``, its residual ``r``, the residual
    ``evaluations`` spent (Jacobian columns included) and the last ``jacobian`` (None if none
    was formed), which can start the solve of a neighbouring problem."""

    z: np.ndarray
    r: np.ndarray
    evaluations: int
    jacobian: np.ndarray | None
    local_minimum: bool = False
    """True where the solve stopped at a nonzero local minimum of ‖r‖ (:func:`orthogonal`
    with a freshly differenced Jacobian): no root near ``z``."""


#: A solve by simulation is stalled, and stops with its best iterate, when its best ‖r‖₂ fell by
#: less than the factor STALL_FACTOR over the last STALL_JACOBIANS Jacobians' worth of
#: evaluations (``STALL_JACOBIANS (n + 1)``), in both Levenberg–Marquardt solvers below.
#: Measured on the UVLM's periodic trims (n = 7, 40 evaluations a window): at 4 m/s, which has no
#: root with the default inputs, ‖r‖₂ falls from 3.5e-3 to 1.7537e-3 in 180 MINPACK evaluations
#: and then by 4e-5 relative in the last 80 (the rule stops it at 187 of 260); at 3 m/s, which
#: converges after a slow phase (MINPACK: 0.121 to 0.074 in 80 evaluations; the Broyden LM: 0.092
#: to 0.057 in evaluations 59 to 99, then to 1.3e-8 at 153), every window of 40 gains more than
#: 10 %.
STALL_FACTOR = 1.02
STALL_JACOBIANS = 5


#: MINPACK's orthogonality test (``gtol``, Moré, Garbow & Hillstrom 1980, *User guide for
#: MINPACK-1*, sec. 2): the residual is orthogonal to the Jacobian's columns when the largest
#: |cos| of the angles between r and a column is at most this; then the gradient Jᵀr of ½‖r‖²
#: vanishes with r ≠ 0, a local minimum of ‖r‖ with no root near, where further steps only
#: creep.  Measured on the UVLM's periodic trims (every iteration): the solves that converge
#: (0-3 m/s, --quick hover) stay above 1e-3 on the way, so that this test leaves them unchanged
#: to the bit (Broyden-updated Jacobians; lowest at 3 m/s 8.2e-3, in its slow phase; --quick
#: hover 1.7e-2); the 4 m/s solve, which has no root with the default inputs,
#: reaches 3.5e-4 with its updated Jacobian and 1.1e-4 with fresh difference ones at ‖r‖₂
#: 1.753e-3 (the floor their step noise leaves; the updated one goes to 1.7e-6), where the
#: Jacobian's smallest singular value is 7e-10 of its largest and the residual lies along
#: that singular vector (to 1 - 1e-9).  Hence 1e-3, above the floor and 8x below the
#: converging solves.
LOCAL_MINIMUM_COSINE = 1e-3


def orthogonal(jacobian: np.ndarray, r: np.ndarray) -> bool:
    """Whether ``r`` is orthogonal to every nonzero column of ``jacobian``
    (:data:`LOCAL_MINIMUM_COSINE`; cosines do not depend on the variables' scaling)."""
    norms = np.linalg.norm(jacobian, axis=0)
    live = norms > 0.0
    rn = float(np.linalg.norm(r))
    if rn == 0.0 or not live.any():
        return False
    cos = np.abs(jacobian[:, live].T @ r) / (norms[live] * rn)
    return float(np.max(cos)) <= LOCAL_MINIMUM_COSINE


class _StallWatch:
    """The best ‖r‖₂ of a solve after each of its evaluations, and whether it is stalled
    (:data:`STALL_FACTOR` over :data:`STALL_JACOBIANS` ``(n + 1)`` evaluations)."""

    def __init__(self, n: int) -> None:
        self.window = STALL_JACOBIANS * (n + 1)
        self.best: tuple[np.ndarray | None, np.ndarray | None, float] = (None, None, np.inf)
        self.history: list[float] = []

    def stalled(self, z: np.ndarray, r: np.ndarray | None) -> bool:
        """Record the evaluation (``r`` None: a failed one) and tell whether the solve stalled."""
        if r is not None and (norm := float(np.linalg.norm(r))) < self.best[2]:
            self.best = (np.array(z, float), r, norm)
        self.history.append(self.best[2])
        h, w = self.history, self.window
        return len(h) > w and h[-1] > h[-1 - w] / STALL_FACTOR


class _StalledError(Exception):
    """Raised inside MINPACK's residual calls to end a stalled solve."""


class _ConvergedError(Exception):
    """Raised inside MINPACK's residual calls at the first residual within the tolerance, which
    MINPACK's own tests (on the step and the decrease, not on ‖r‖) would refine further."""

    def __init__(self, z: np.ndarray, r: np.ndarray) -> None:
        super().__init__()
        self.z, self.r = z, r


def levenberg_marquardt(residual: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                        scale: np.ndarray, tol: float, max_evaluations: int) -> Root:
    """Root of ``residual`` by Levenberg–Marquardt (MINPACK through ``scipy.optimize``) with
    forward-difference Jacobians (relative step 1e-6) and variables scaled by ``scale``.

    Used for the periodic orbit: with the UVLM the wingbeat map is far from linear over a
    Newton step from the averaged trim (a damped Newton with Broyden updates stalled at residual
    0.03), where LM's trust region converged to 2e-15 in 11 evaluations; and to finish an
    averaged trim where Newton stalls (at 4 m/s, with the UVLM before its wing–image cross
    core, the averaged Jacobian had condition 1e4 and Newton's coarser difference steps gave
    no descent direction at residual 6e-4, where LM reached 2e-14 in 14 steps). A step that
    breaks the UVLM's shedding rule counts as a large residual, so the trust region shrinks.
    ``max_evaluations`` bounds the residual evaluations, Jacobian columns included. A stalled
    solve (:class:`_StallWatch`) stops with its best iterate (least ‖r‖₂, what LM minimises)
    and no Jacobian; one whose residual is orthogonal to its Jacobian's columns (MINPACK's
    ``gtol`` = :data:`LOCAL_MINIMUM_COSINE`) at a local minimum (``local_minimum``). A solve
    stops at its first evaluation with max |r| <= ``tol``, with a forward-difference Jacobian
    there (``len(z0)`` more evaluations, as scipy's own final one): MINPACK's tests are on the
    step and the decrease, so it went on refining (the --quick hover ``uvlm`` trim: from
    6.5e-10 to 3e-15 in 34 more evaluations, 331 in all; now 297). Returns a :class:`Root`
    (its Jacobian the difference one at the root, or MINPACK's last)."""
    count = [0]
    watch = _StallWatch(len(z0))

    def safe(z: np.ndarray) -> np.ndarray:
        count[0] += 1
        if count[0] > max_evaluations:  # the budget, in evaluations (max_nfev counts steps)
            raise _StalledError
        try:
            r = np.asarray(residual(z), float)
        except StepRejected:  # only a rejected time step; bad input reaches the user
            return np.full(len(z0), 10.0)
        if np.all(np.isfinite(r)) and np.max(np.abs(r)) <= tol:
            raise _ConvergedError(np.array(z, float), r)
        if watch.stalled(z, r):
            raise _StalledError
        return r

    def plain(z: np.ndarray) -> np.ndarray | None:
        try:
            return np.asarray(residual(z), float)
        except StepRejected:
            return None

    try:
        sol = least_squares(safe, z0, x_scale=scale, diff_step=1e-6, method="lm",
                            xtol=1e-15, ftol=1e-15, gtol=LOCAL_MINIMUM_COSINE,
                            max_nfev=max_evaluations)
    except _ConvergedError as done:
        z = done.z
        steps = 1e-6 * np.maximum(np.abs(z), np.asarray(scale, float))
        J = _difference_jacobian(plain, z, done.r, steps)
        return Root(z, done.r, count[0] + len(z), J)
    except _StalledError:
        z, r, _ = watch.best
        if z is None:  # no step of the budget had a residual
            return Root(np.array(z0, float), np.full(len(z0), np.inf), max_evaluations, None)
        return Root(z, r, min(count[0], max_evaluations), None)
    r = residual(sol.x) if np.max(np.abs(sol.fun)) < 10.0 else sol.fun
    return Root(sol.x, np.asarray(r), count[0] + 1, np.asarray(sol.jac),
                local_minimum=bool(sol.status == 1 and np.max(np.abs(r)) > tol))


def _difference_jacobian(call, z, r, steps) -> np.ndarray | None:
    """Forward-difference Jacobian; None if an evaluation next to ``z`` fails."""
    cols = []
    for e, h in zip(np.diag(steps), steps, strict=True):
        r_e = call(z + e)
        if r_e is None:
            return None
        cols.append((r_e - r) / h)
    return np.column_stack(cols)


def broyden_levenberg_marquardt(residual: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                                scale: np.ndarray, tol: float, max_evaluations: int,
                                rel_step: float = 1e-6, jacobian: np.ndarray | None = None,
                                ) -> Root:
    """Root of ``residual`` by Levenberg–Marquardt whose Jacobian, differenced once (forward,
    steps ``rel_step`` × ``scale``), is then kept by Broyden's rank-one update
    J ← J + (y − J s) sᵀ / (sᵀ s) after every evaluation (Dennis & Schnabel 1996, sec. 8.1)
    and differenced afresh only when two steps in a row fail with a Jacobian so updated.

    The damping μ follows Nielsen's rule in variables scaled by ``scale`` (Madsen, Nielsen &
    Tingleff 2004, sec. 3.2: μ ← μ max(1/3, 1 − (2ρ − 1)³) after a step that lowers ‖r‖ with
    gain ratio ρ, μ ← νμ, ν ← 2ν after one that does not). A step whose residual raises
    :class:`StepRejected` or ``FloatingPointError`` or is not finite is a failed step. Each
    iteration costs one residual evaluation where MINPACK's LM (:func:`levenberg_marquardt`)
    spends ``len(z0)`` more per Jacobian. ``jacobian``: a first Jacobian instead of the first
    difference one (e.g. the one a neighbouring problem's solve ended with: the wings-only
    trim's for the trim with the body), treated like a Broyden-updated one: differenced afresh
    when two steps in a row fail with it. A stalled solve (:class:`_StallWatch`) stops with its
    iterate, the best one (a step is taken only where it lowers ‖r‖). Where the residual is
    orthogonal to the Jacobian's columns (:func:`orthogonal`, MINPACK's ``gtol`` test) the
    Jacobian is differenced afresh, and if the fresh one agrees the solve stops at that local
    minimum of ‖r‖ (``local_minimum``: no root near). Returns a :class:`Root`."""
    count, stalled = [0], [False]
    watch = _StallWatch(len(z0))

    def call(z: np.ndarray) -> np.ndarray | None:
        """The residual at ``z``, or None where it fails or is not finite (a failed step)."""
        count[0] += 1
        try:
            r = np.asarray(residual(z), float)
        except (StepRejected, FloatingPointError):
            r = None
        if r is not None and not np.all(np.isfinite(r)):
            r = None
        stalled[0] = watch.stalled(z, r)
        return r

    scale = np.asarray(scale, float)
    steps = rel_step * scale
    z = np.array(z0, float)
    r = call(z)
    if r is None:
        return Root(z, np.full(len(z), np.inf), count[0], None)
    J, fresh, fails, nu, mu = None, False, 0, 2.0, None
    checked = None  # the iterate whose fresh Jacobian last refuted an updated one's orthogonality
    if jacobian is not None:
        J = np.array(jacobian, float)
        if J.shape != (len(r), len(z)):
            raise ValueError(f"jacobian: shape {J.shape}, expected {(len(r), len(z))}")
    while np.max(np.abs(r)) > tol and count[0] < max_evaluations and not stalled[0]:
        if J is None:
            if count[0] + len(z) >= max_evaluations:
                break
            J = _difference_jacobian(call, z, r, steps)
            if J is None:
                break
            fresh, fails, nu, mu = True, 0, 2.0, None
        if orthogonal(J, r):  # a local minimum of ‖r‖ (LOCAL_MINIMUM_COSINE) ...
            if fresh:
                return Root(z, r, count[0], J, local_minimum=True)
            if checked is None or not np.array_equal(z, checked):
                J, checked = None, z.copy()  # ... if a fresh difference Jacobian agrees
                continue
        Js = J * scale  # the Jacobian in the scaled variables
        if mu is None:  # Madsen et al.'s start: tau max(diag(JᵀJ)), tau = 1e-3
            mu = 1e-3 * float(np.max(np.sum(Js * Js, axis=0)))
        g = Js.T @ r
        h = np.linalg.solve(Js.T @ Js + mu * np.eye(len(z)), -g)
        z_new = z + scale * h
        r_new = call(z_new)
        gain = -1.0
        if r_new is not None:
            s = z_new - z
            if s @ s > 0:  # a step below z's round-off leaves z unchanged: no secant to fit
                J = J + np.outer(r_new - r - J @ s, s) / (s @ s)
            gain = float(r @ r - r_new @ r_new) / max(float(h @ (mu * h - g)), 1e-300)
        if gain > 0:
            z, r = z_new, r_new
            mu *= max(1 / 3, 1 - (2 * gain - 1) ** 3)
            nu, fails, fresh = 2.0, 0, False
        else:
            mu, nu, fails = mu * nu, 2 * nu, fails + 1
            if fails >= 2 and not fresh:
                J = None  # the updated Jacobian went stale: difference afresh
    return Root(z, r, count[0], J)
