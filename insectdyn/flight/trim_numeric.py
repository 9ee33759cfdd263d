"""Trim and Floquet analysis by simulation, for aerodynamic models without a CasADi form (the
UVLM, a user's numeric model; ``has_casadi_form`` False).

The equations are those of :mod:`insectdyn.flight.trim` (same unknowns, same scaled residuals),
evaluated by simulation with the numpy/Pinocchio path and solved, averaged and periodic, by
Levenberg–Marquardt with one forward-difference Jacobian kept by Broyden updates
(:func:`insectdyn.flight.solvers.broyden_levenberg_marquardt`, one residual per iteration;
``iterations`` counts every residual evaluation, Jacobian columns included). Against the
Newton–Broyden + MINPACK LM it replaced, with the UVLM at 40 steps: the same averaged trims at
0, 1 and 2 m/s (f to 1e-6 Hz, angles to 1e-5°) in 16, 15 and 15 evaluations (14, 15, 21 before),
the periodic orbit at 1 m/s in 21 evaluations (66), and at 3 and 4 m/s, where no averaged trim
is found, a lower residual in at most ``max_evaluations`` (0.033 and 0.16 in 60 and 59; before
0.036 and 0.29 after 125 and 85). Each solve stops when it converges, when it stalls (its best
‖r‖₂ gains less than :data:`~insectdyn.flight.solvers.STALL_FACTOR` over
:data:`~insectdyn.flight.solvers.STALL_JACOBIANS` Jacobians' worth of evaluations) or at
``max_evaluations``; the budget is a safeguard, the stall rule the working stop: at 3 m/s the
periodic Broyden LM, given 60 evaluations, stopped at 0.079 and needed MINPACK's LM (263 more,
fresh difference Jacobians) to converge; with no cut at 60 it converges by itself, through a slow
phase, in 158 (211 in all with the averaged solve, against 383). A solve also stops where
its residual is orthogonal to its Jacobian's columns, confirmed with a fresh difference
Jacobian (:data:`~insectdyn.flight.solvers.LOCAL_MINIMUM_COSINE`, MINPACK's ``gtol`` test): a
local minimum of ‖r‖ with no root near. Where the Broyden LM stalls elsewhere the periodic
solve is finished by MINPACK's LM (:func:`~insectdyn.flight.solvers.levenberg_marquardt`),
which stops by the same rules with its best iterate and the Broyden Jacobian; at a local
minimum it is not tried. At 4 m/s with the default inputs, where there is no root, the
periodic solve stops at such a minimum (‖r‖ 1.63e-3) after 191 evaluations and no MINPACK
finish (278 in all, against 336 when the stall rule ended it after 207 and MINPACK's 42);
the 0–3 m/s trims and the --quick hover trim are unchanged to the bit. The wake is carried
from wingbeat to wingbeat:

- ``"averaged"``: the tethered wingbeat mean of the last of ``1 + warmup`` wingbeats;
- ``"periodic"``: free flight for ``warmup`` wingbeats from the unknown state, then the residual
  over the next wingbeat, which starts from the state (and wake) the warm-up reached. The trimmed
  ``x0`` is the state at the start of that wingbeat, i.e. of a wingbeat in a developed wake.

:func:`floquet_numeric` differentiates the one-wingbeat map the same way, from the developed wake
(the model's :meth:`~insectdyn.aero.base.AeroModel.snapshot`, restored for every perturbation),
in the state (δu⁺, δw⁺, δq⁺, δΘ) of the CasADi Floquet analysis.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.dynamics.multibody import full_state
from insectdyn.dynamics.state import BodyState, PlanarState
from insectdyn.errors import ConvergenceError, ParameterError, StepRejected
from insectdyn.flight.averaging import reference_scales, tethered_average
from insectdyn.flight.casadi_trim import trim_casadi
from insectdyn.flight.differences import Runs, evaluate_runs
from insectdyn.flight.results import (
    FloquetResult,
    Progress,
    StabilityResult,
    TrimResult,
    check_method,
    check_speed,
    floquet_result,
    no_progress,
)
from insectdyn.flight.results import with_trim as _kin
from insectdyn.flight.simulate import Trajectory, simulate
from insectdyn.flight.solvers import Root, broyden_levenberg_marquardt, levenberg_marquardt
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import InsectModel


def _planar(traj: Trajectory, k: int) -> PlanarState:
    return traj.body_state(k).planar_state()


def _last_wingbeat(model, kin, aero, x0, n_steps, warmup) -> tuple[Trajectory, Trajectory | None]:
    warm = None
    start, t0 = x0, 0.0
    if warmup:
        warm = simulate(model, kin, aero, t_end=warmup * kin.period, x0=x0,
                        steps_per_cycle=n_steps)
        start = warm.body_state(-1)
        t0 = float(warm.t[-1])
    last = simulate(model, kin, aero, t_end=kin.period, x0=start, steps_per_cycle=n_steps,
                    t0=t0, continue_aero=warmup > 0)
    return last, warm


def _per_unit(U: float) -> np.ndarray:
    """The periodic residual's row scales: velocities and the mean speed and climb over U (the
    reference speed of the trial kinematics, eq. 17); the kept :attr:`TrimResult.jacobian` is in
    the unscaled rows, so that it starts a solve whose U differs."""
    return np.array([1 / U, 1 / U, 1.0, 1.0, 1 / U, 1 / U, 1.0])


def _periodic_residual(model, kin0, aero, speed, U, n_steps, warmup):
    def residual(z: np.ndarray) -> np.ndarray:
        kin = _trial_kin(kin0, z[:3])
        last, _ = _last_wingbeat(model, kin, aero, PlanarState(*z[3:]).body_state(), n_steps,
                                 warmup)
        a, b = _planar(last, 0), _planar(last, -1)
        f = kin.frequency_hz
        fm = last.flight_mechanics()
        dx, dz = last.q[-1, 0] - last.q[0, 0], last.q[-1, 2] - last.q[0, 2]
        theta_mean = np.trapezoid(fm["theta"], last.t) * f
        return np.array([(b.vx - a.vx) / U, (b.vz - a.vz) / U, (b.omega_y - a.omega_y) / f,
                         b.psi - a.psi, (dx * f - speed) / U, dz * f / U,
                         theta_mean - kin0.body_angle])
    return residual


def _averaged_residual(model, kin0, aero, speed, n_steps, warmup):
    mg = model.mass * model.params.gravity
    c_bar = model.geometry.planform.mean_chord

    m = model.pin_model
    d = m.createData()
    quat = PlanarState(0.0, 0.0, 0.0, -kin0.body_angle).quaternion()

    def gravity_hold(kin: WingKinematics) -> np.ndarray:
        """Wingbeat mean of the base rows of g(q): the tether wrench that holds the weight."""
        g = np.zeros(6)
        for tau in np.arange(n_steps) / n_steps:
            q, _, _ = full_state(model, np.r_[0.0, 0.0, 0.0, quat], np.zeros(6),
                                 kin.evaluate(tau * kin.period))
            g += pin.computeGeneralizedGravity(m, d, q)[:6]
        return g / n_steps

    def residual(p: np.ndarray) -> np.ndarray:
        kin = _trial_kin(kin0, p)
        w = tethered_average(model, kin, aero, np.array([speed, 0.0]), 0.0, -kin0.body_angle,
                             n_steps, 1 + warmup)
        # mean tether wrench = gravity hold − aerodynamics (wing inertia averages out)
        h = gravity_hold(kin) - w
        return np.array([h[0] / mg, h[2] / mg, h[4] / (mg * c_bar)])
    return residual


def _trial_kin(kin0: WingKinematics, p: np.ndarray) -> WingKinematics:
    """The kinematics of a solver's trial point; one out of the physical range (e.g. a sweep
    beyond ±180°) is a rejected step, which the solvers answer by shrinking theirs."""
    try:
        return _kin(kin0, p)
    except ParameterError as exc:
        raise StepRejected(f"trial point out of range: {exc}") from None


def _final_kin(kin0: WingKinematics, p: np.ndarray, what: str, r: np.ndarray) -> WingKinematics:
    """The kinematics of a solver's last iterate; out of the physical range it is a failed
    solve (:class:`ConvergenceError` with the residual), not bad input."""
    try:
        return _kin(kin0, p)
    except ParameterError as exc:
        raise ConvergenceError(f"{what} left the physical range: {exc} (residual "
                               f"{float(np.max(np.abs(r))):.3g})") from None


def _reported(residual: Callable[[np.ndarray], np.ndarray], label: str,
              progress: Progress) -> Callable[[np.ndarray], np.ndarray]:
    """``residual`` that reports its evaluation count and max |r| to ``progress``."""
    count = [0]

    def reported(z: np.ndarray) -> np.ndarray:
        if not z[0] > 0:  # a trial frequency out of the physical range: a rejected step
            raise StepRejected(f"trial wingbeat frequency {z[0]:.3g} Hz <= 0")
        r = residual(z)
        count[0] += 1
        progress(f"trim {label} evaluation {count[0]}, residual {_size(r)}")
        return r
    return reported


def _size(r: np.ndarray) -> str:
    return f"{float(np.max(np.abs(r))):.1e}"


#: The latest averaged solves remembered, newest first: [(model, aero, key, Root)]. More than
#: one because a study task on Dask that waits for another's result (``executor.ParentResult``)
#: lets its worker run another task in the same process meanwhile: with the latest solve only,
#: that task's solve replaced the 4 m/s ``uvlm`` task's, which then solved its averaged trim
#: again (85 evaluations, about 25 s; make reproduce, 24 Dec 2026).
RECENT_AVERAGED = 4
_RECENT: list = []


def _averaged_solve(model, aero, aero_model, speed, kin0, p0, n_steps, warmup, tol,
                    max_evaluations, progress, jacobian: np.ndarray | None = None) -> Root:
    """The averaged trim's solve (from ``p0``, with a first ``jacobian`` if given), remembered
    for the same inputs (:data:`RECENT_AVERAGED` of them): the residual is a pure function of
    them (the wake is reset for every evaluation), so a second solve would repeat the first
    exactly. ``aero`` as given (a registered name, or the model object)."""
    key = (speed, n_steps, warmup, tol, max_evaluations, tuple(p0), kin0.to_dict(),
           None if jacobian is None else jacobian.tobytes())
    for m, a, k, solved in list(_RECENT):
        if m is model and (a == aero if isinstance(aero, str) else a is aero) and k == key:
            progress("trim averaged: an earlier averaged solve of the same inputs, reused")
            return solved
    res = _reported(_averaged_residual(model, kin0, aero_model, speed, n_steps, warmup),
                    "averaged", progress)
    solved = broyden_levenberg_marquardt(res, p0, np.array([0.05 * p0[0], 0.1, 0.1]), tol,
                                         max_evaluations, jacobian=jacobian)
    _RECENT[:] = [(model, aero, key, solved)] + _RECENT[:RECENT_AVERAGED - 1]
    return solved


def _warm_start(initial: TrimResult | None, method: str) -> bool:
    """Whether ``initial`` starts the solve of ``method`` directly: a trim of that method by
    simulation with its unknowns and Jacobian kept, e.g. the wings-only trim for the trim with
    the body (no averaged solve first for a periodic one, no difference Jacobian first)."""
    return (initial is not None and initial.method == method
            and initial.unknowns is not None and initial.jacobian is not None)


def trim_numeric(model: InsectModel, speed: float, aero: str | AeroModel,
                 method: str = "periodic", initial: TrimResult | None = None,
                 n_steps: int = 40, warmup: int | None = None, tol: float = 1e-7,
                 max_evaluations: int = 300, progress: Progress = no_progress) -> TrimResult:
    """Trim with any aerodynamic model (module docstring); ``initial`` (default: the CasADi
    quasi-steady periodic trim) gives the starting point and the kinematics shape.

    Both solves are Levenberg–Marquardt with Broyden updates (module docstring), the periodic
    orbit from the averaged trim and finished by MINPACK's LM where it stalls (not where the
    Broyden LM stopped at a local minimum of the residual, ``Root.local_minimum``: no root
    near). An ``initial`` that is a trim by simulation of the same ``method``
    (:func:`_warm_start`: the wings-only trim at the same speed, for the trim with the body)
    starts the solve at its unknowns with its Jacobian: a periodic one with no averaged solve
    and no difference Jacobian first, an averaged one with no difference Jacobian.
    ``max_evaluations`` bounds the residual evaluations of each solve (a safeguard: the solves
    stop when they stall, :data:`~insectdyn.flight.solvers.STALL_FACTOR`). ``warmup`` (default 1
    for a stateful model, 0 for a stateless one): wingbeats flown before the residual's
    wingbeat. ``progress`` is called after every residual evaluation. A periodic start that
    cannot be simulated (its residual raises :class:`~insectdyn.errors.StepRejected`) ends the
    trim at once with a :class:`~insectdyn.errors.ConvergenceError` that gives the simulation's
    reason. The recent averaged solves are remembered (:func:`_averaged_solve`): the averaged
    trim asked for after a periodic one with the same inputs (the study's fallback when the
    periodic orbit is not found) costs no simulation."""
    speed = check_speed(speed)
    check_method(method)
    aero_model = resolve_aero(aero, model)
    if warmup is None:  # wingbeats that develop a wake before the residual's wingbeat
        warmup = 1 if aero_model.stateful else 0
    if not (isinstance(warmup, int) and 0 <= warmup <= 20):
        raise ParameterError(f"warmup: {warmup!r} out of allowed range [0, 20] wingbeats")
    if not (isinstance(max_evaluations, int) and 1 <= max_evaluations <= 10000):
        raise ParameterError(f"max_evaluations: {max_evaluations!r} out of allowed range "
                             "[1, 10000]")
    if initial is not None and not math.isclose(initial.speed, speed, abs_tol=1e-12):
        # its kinematics are that speed's (insectdyn.flight.trim.continuation_start)
        raise ParameterError(
            f"initial: a trim at {initial.speed:g} m/s for the trim at {speed:g} m/s; its wing "
            f"motion is that speed's: start from continuation_start(model, initial, {speed:g})")
    initial = initial or trim_casadi(model, speed, resolve_aero("qs", model), "periodic", None,
                                     n_steps, 1e-10, 30)
    kin0 = initial.kinematics
    p0 = initial.parameters
    U = reference_scales(model, kin0).U
    scale_p = np.array([0.05 * p0[0], 0.1, 0.1])
    jac = None
    warm = _warm_start(initial, method)
    if warm and method == "periodic":
        z, it = np.array(initial.unknowns, float), 0
        jac = _per_unit(U)[:, None] * np.array(initial.jacobian, float)
        progress("trim periodic: from the given periodic trim and its Jacobian")
    else:
        if warm:
            progress("trim averaged: from the given averaged trim and its Jacobian")
        solved = _averaged_solve(model, aero, aero_model, speed, kin0, p0, n_steps, warmup,
                                 tol, max_evaluations, progress,
                                 np.array(initial.jacobian, float) if warm else None)
        z, r, it = solved.z.copy(), solved.r.copy(), solved.evaluations
        kept = solved.jacobian  # the averaged trim's, kept to start a neighbouring problem
        at_minimum = solved.local_minimum
    p, x0 = z[:3], BodyState.longitudinal(speed, 0.0, 0.0, kin0.body_angle)
    if method == "periodic":
        res = _reported(_periodic_residual(model, kin0, aero_model, speed, U, n_steps, warmup),
                        "periodic", progress)
        # the given trim's unknowns, or the averaged trim with the initial trim's body state
        z0 = z if jac is not None else np.concatenate([p, list(initial.x0.planar_state())])
        scale = np.concatenate([scale_p, [0.1 * U, 0.1 * U, 0.1 * p0[0], 0.1]])
        root = broyden_levenberg_marquardt(res, z0, scale, tol, max_evaluations, jacobian=jac)
        z, r, jac, it = root.z, root.r, root.jacobian, it + root.evaluations
        at_minimum = root.local_minimum
        if root.local_minimum:
            progress(f"trim periodic: a local minimum of the residual ({_size(r)}), no root near")
        elif np.all(np.isfinite(r)) and not np.max(np.abs(r)) <= tol:
            # (a start that cannot be simulated has nothing to finish: below)
            # fresh difference Jacobians where the Broyden-updated one stalled (module doc); at
            # --quick resolution in hover this finds the orbit the Broyden LM stalled short of
            progress("trim periodic: Broyden LM stalled, finishing with MINPACK LM")
            lm = levenberg_marquardt(res, z, scale, tol, max_evaluations)
            z, r, it, at_minimum = lm.z, lm.r, it + lm.evaluations, lm.local_minimum
            # a stalled MINPACK solve has no Jacobian: the Broyden one, to warm-start from
            jac = jac if lm.jacobian is None else lm.jacobian
        kept = None if jac is None else jac / _per_unit(U)[:, None]  # in unscaled rows
        p = z[:3]
        try:
            last, _ = _last_wingbeat(model, _final_kin(kin0, p, f"trim at {speed:g} m/s", r),
                                     aero_model,
                                     PlanarState(*z[3:]).body_state(), n_steps, warmup)
        except StepRejected as exc:
            # the solve keeps only iterates it could simulate, so this is its start, where it
            # stopped at once (e.g. a lattice whose shedding rule rejects the start)
            raise ConvergenceError(
                f"trim at {speed:g} m/s ({aero_model.name}): its start cannot be simulated "
                f"({exc})") from None
        x0 = _planar(last, 0).body_state()  # re-based at the origin
    residual = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else float("inf")
    kin = _final_kin(kin0, p, f"trim at {speed:g} m/s ({method}, {aero_model.name})", r)
    return TrimResult(speed=speed, aero=aero_model.name, method=method,
                      frequency_hz=float(p[0]), phi_mean_deg=math.degrees(p[1]),
                      alpha_mean_deg=math.degrees(p[2]), x0=x0, residual=residual,
                      converged=residual <= tol, iterations=it, kinematics=kin,
                      residual_vector=r.tolist(), n_steps=n_steps, unknowns=z.tolist(),
                      jacobian=None if kept is None else np.asarray(kept).tolist(),
                      local_minimum=bool(at_minimum and residual > tol))


def floquet_numeric(model: InsectModel, trim_result: TrimResult, aero: str | AeroModel,
                    averaged: StabilityResult | None = None, warmup: int = 1,
                    rel_step: float = 1e-5, progress: Progress = no_progress,
                    runs: Runs | None = None) -> FloquetResult:
    """Monodromy matrix by central differences of the one-wingbeat map in a developed wake
    (each perturbed wingbeat from the warm-up's snapshot: independent runs, evaluated one after
    the other or by ``runs``, :data:`~insectdyn.flight.differences.Runs`)."""
    tr = trim_result
    aero_model = resolve_aero(aero, model)
    kin = tr.kinematics
    scales = reference_scales(model, kin)
    U, T = scales.U, scales.T
    warm = simulate(model, kin, aero_model, t_end=max(warmup, 1) * kin.period, x0=tr.x0,
                    steps_per_cycle=tr.n_steps)
    developed = aero_model.snapshot()
    t0 = float(warm.t[-1])
    z_ref = np.array(_planar(warm, -1).flight_mechanics_nd(U, T))

    p_end = warm.q[-1, :3]  # the wake is where the warm-up left it: start there

    def one_wingbeat(zfm: np.ndarray) -> np.ndarray:
        aero_model.restore(developed)
        x = PlanarState.from_flight_mechanics_nd(zfm, U, T).body_state(p_end)
        last = simulate(model, kin, aero_model, t_end=kin.period, x0=x,
                        steps_per_cycle=tr.n_steps, t0=t0, continue_aero=True)
        return np.array(_planar(last, -1).flight_mechanics_nd(U, T))

    h = rel_step * np.maximum(1.0, np.abs(z_ref))
    points = [z_ref + c * e for e in np.diag(h) for c in (1.0, -1.0)]
    ends = evaluate_runs(one_wingbeat, points, runs, progress, 2,
                         lambda k: f"Floquet column {k + 1}/{len(h)} (central differences)",
                         f"Floquet columns: {len(points)} wingbeats at once")
    cols = [(ends[2 * k] - ends[2 * k + 1]) / (2 * hh) for k, hh in enumerate(h)]
    aero_model.restore(developed)  # leave the model in the developed wake it was given
    return floquet_result(tr.speed, aero_model.name, np.column_stack(cols), averaged)
