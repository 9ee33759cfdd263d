"""Linear stability: cycle-averaged derivatives and the paper's A⁺ (eq. 19); Floquet analysis.

Cycle-averaged (``stability``): the body is held at the trimmed mean state — speed u_e, zero
climb, pitch Θ = χ — and perturbed in (δu, δw, δq) in axes aligned with the ground at trim
(x forward horizontal, z down: the paper's "body-fixed and ground-fixed systems have the same
orientation in trimmed flight"), the wing kinematics fixed at the trim. X̄, Z̄, M̄ are the
wingbeat means of the aerodynamic force and pitching moment about the body origin. Derivatives
come from CasADi's AD through the wingbeat average (``method="ad"``, models with a CasADi form)
or central differences of the numpy path (``"fd"``, any aerodynamic model).

Floquet (``floquet``): the monodromy matrix of the trimmed periodic orbit is the Jacobian of the
one-wingbeat RK4 map (the same map the trim solves), in the nondimensional flight-mechanics state
(δu⁺, δw⁺, δq⁺, δΘ) with velocities in ground-aligned axes so that it compares directly with
A⁺; multipliers μ, exponents λ⁺ = ln μ (per wingbeat). A model without a CasADi form goes by
differences of the simulated wingbeat (:func:`insectdyn.flight.trim_numeric.floquet_numeric`).

This module is a front door: it imports the result types, the averaging and the solvers below it.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.dynamics.state import PlanarState
from insectdyn.errors import ParameterError
from insectdyn.flight.averaging import (
    develop_wake,
    flight_mechanics_wrench,
    reference_scales,
    tethered_average,
)
from insectdyn.flight.casadi_trim import casadi_model
from insectdyn.flight.differences import DerivativeConvergence, Runs, central_differences
from insectdyn.flight.modes import (
    _DERIV_NAMES,
    LongitudinalDerivatives,
    a_plus_matrix,
    analyse_modes,
)
from insectdyn.flight.results import (
    WAKE_WINGBEATS,
    FloquetResult,
    Progress,
    StabilityResult,
    TrimResult,
    check_fd_wake,
    derivative_method,
    floquet_result,
    no_progress,
)
from insectdyn.flight.symbolic import build_wingbeat_map, planar, state
from insectdyn.flight.trim_numeric import floquet_numeric
from insectdyn.model.urdf import InsectModel

__all__ = ["FloquetResult", "StabilityResult", "floquet", "reference_scales", "stability",
           "tethered_average"]


def _derivatives_ad(model: InsectModel, tr: TrimResult, aero) -> np.ndarray:
    wm = build_wingbeat_map(model, tr.kinematics, casadi_model(aero, model), n_steps=tr.n_steps)
    d = ca.MX.sym("d", 3)  # (δu, δw, δq)
    psi = -tr.kinematics.body_angle
    body, _ = wm.tethered(ca.vertcat(tr.speed + d[0], -d[1]), -d[2], psi, ca.DM(tr.parameters))
    X, Z, M = flight_mechanics_wrench(psi, body[0:3], body[3:6], ca)
    J = ca.Function("dXZM", [d], [ca.jacobian(ca.vertcat(X, Z, M), d)])
    return np.array(J(np.zeros(3)))


def _derivatives_fd(model: InsectModel, tr: TrimResult, aero, step: float,
                    progress: Progress = no_progress, fd_wake: str = "rest",
                    runs: Runs | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(D(h), D(2h)) (3×3, SI) by central differences of the numpy wingbeat mean
    (:func:`~insectdyn.flight.differences.central_differences`); a stateful model's runs start
    from rest or from the base run's developed wake (``fd_wake``, :func:`stability`)."""
    aero_model = resolve_aero(aero, model)
    psi = -tr.kinematics.body_angle
    U = reference_scales(model, tr.kinematics).U
    steps = np.array([step * U, step * U, step * 2 * math.pi * tr.frequency_hz])
    n_cycles, start = (WAKE_WINGBEATS if aero_model.stateful else 1), None
    if aero_model.stateful and fd_wake == "developed":
        x = PlanarState.from_ground_velocity(tr.speed, 0.0, 0.0, psi).body_state()
        progress(f"stability: base wake over {WAKE_WINGBEATS} wingbeats")
        start = develop_wake(model, tr.kinematics, aero_model, np.array([tr.speed, 0.0, 0.0]),
                             np.zeros(3), x.q_base[3:], tr.n_steps, WAKE_WINGBEATS - 1)[1]
        n_cycles = 1

    def mean(dd):
        w = tethered_average(model, tr.kinematics, aero_model,
                             np.array([tr.speed + dd[0], -dd[1]]), -dd[2], psi,
                             tr.n_steps, n_cycles, start)
        return np.array(flight_mechanics_wrench(psi, w[:3], w[3:], np))

    return central_differences(mean, steps, ("du", "dw", "dq"), progress, runs)


def stability(model: InsectModel, trim_result: TrimResult, aero: str | AeroModel = "qs",
              method: str | None = None, step: float = 1e-4,
              progress: Progress = no_progress, dof: int = 4, fd_wake: str = "rest",
              runs: Runs | None = None) -> StabilityResult:
    """Cycle-averaged stability at a trim (the paper's §2.3.3, eqs. 15–19).

    ``dof=4`` (default): the paper's longitudinal analysis; ``dof=6``: the 8×8 system with the
    lateral-directional modes, a :class:`~insectdyn.flight.lateral.StabilityResult6`
    (:func:`insectdyn.flight.lateral.stability6`).

    ``method="ad"``: derivatives by CasADi AD (the default for a model with a CasADi form);
    ``"fd"``: central differences with relative step ``step`` (of U for δu, δw and of 2πf for δq;
    1e-4 balances truncation, O(h²) ≈ 1e-8, against round-off of the wingbeat mean, ≈ 1e-12/h),
    the default for models without one (a stateful model's wake is developed over 3 wingbeats
    per evaluation). Each column is also differenced at 2h and the result carries the
    comparison (``convergence``, a :class:`~insectdyn.flight.differences.DerivativeConvergence`)
    and ``derivative_warning`` (None, or the derivatives that do not converge in the step).
    ``fd_wake`` (stateful models, ``"fd"``): ``"rest"`` (default) starts every run's wake from
    rest and differences the mean of its third wingbeat; ``"developed"`` runs the base wake
    once over three wingbeats and repeats only the third one per perturbation from the base's
    wake after two (a frozen-wake derivative: the perturbation acts during the measured
    wingbeat only, the older wake is the base's). The UVLM's free wake is chaotic at hover
    (docs/validation.md): from rest the sensitivity of the third wingbeat's mean grows ~20×
    per wingbeat and the derivatives do not converge in the step; the frozen-wake ones do, but
    leave out the wake's adaptation to the perturbation. ``progress`` is called with each
    derivative column. ``runs`` (``"fd"``, dof 4): how the 12 runs of the differences are
    evaluated (:data:`~insectdyn.flight.differences.Runs`; None: one after the other here),
    e.g. as Dask tasks of their own; the numbers do not depend on it.
    """
    if dof not in (4, 6):
        raise ParameterError(f"dof: {dof!r}; allowed: 4, 6")
    if dof == 6:
        from insectdyn.flight.lateral import stability6

        return stability6(model, trim_result, aero, method, step, progress, fd_wake)
    check_fd_wake(fd_wake)
    resolved = resolve_aero(aero, model)
    method = derivative_method(resolved.has_casadi_form, method, step)
    if method == "ad":
        progress("stability columns (AD)")
        D = _derivatives_ad(model, trim_result, resolved)
    else:
        D, D2 = _derivatives_fd(model, trim_result, resolved, step, progress, fd_wake, runs)
    derivs = LongitudinalDerivatives.from_matrix(D)
    scales = reference_scales(model, trim_result.kinematics)
    conv = None
    if method == "fd":
        conv = DerivativeConvergence(
            step, list(_DERIV_NAMES), derivs.nondimensional(scales).as_matrix(),
            LongitudinalDerivatives.from_matrix(D2).nondimensional(scales).as_matrix())
    A = a_plus_matrix(derivs, scales, trim_result.speed)
    return StabilityResult(trim_result.speed, resolved.name, method, derivs,
                           derivs.nondimensional(scales), A, analyse_modes(A, scales), scales,
                           conv)


def _monodromy_ad(model: InsectModel, tr: TrimResult, aero: AeroModel) -> np.ndarray:
    """Jacobian of the one-wingbeat RK4 map in (u⁺, w⁺, q⁺, Θ), by CasADi AD."""
    wm = build_wingbeat_map(model, tr.kinematics, aero, n_steps=tr.n_steps)
    scales = reference_scales(model, tr.kinematics)
    U, T = scales.U, scales.T
    z = ca.MX.sym("z", 4)
    s0 = state(0, 0, PlanarState.from_flight_mechanics_nd(z, U, T, ca))
    sT, _ = wm.wingbeat(s0, ca.DM(tr.parameters))
    zT = ca.vertcat(*planar(sT).flight_mechanics_nd(U, T, ca))
    J = ca.Function("monodromy", [z], [ca.jacobian(zT, z)])
    z0 = np.array(tr.x0.planar_state().flight_mechanics_nd(U, T))
    return np.array(J(z0))


def floquet(model: InsectModel, trim_result: TrimResult, aero: str | AeroModel = "qs",
            averaged: StabilityResult | None = None,
            progress: Progress = no_progress, dof: int = 4,
            runs: Runs | None = None) -> FloquetResult:
    """Monodromy matrix of the trimmed orbit from the integrator's sensitivities (CasADi AD);
    for a model without a CasADi form, by differences of the simulated wingbeat
    (:func:`insectdyn.flight.trim_numeric.floquet_numeric`). ``dof=6``: the 8×8 monodromy of
    the full orbit, a :class:`~insectdyn.flight.floquet6.FloquetResult6`
    (:func:`insectdyn.flight.floquet6.floquet6`; ``averaged`` a dof-6 stability result).
    ``runs``: how the differenced wingbeats are evaluated (:func:`stability`'s)."""
    if dof not in (4, 6):
        raise ParameterError(f"dof: {dof!r}; allowed: 4, 6")
    if dof == 6:
        from insectdyn.flight.floquet6 import floquet6

        return floquet6(model, trim_result, aero, averaged, progress=progress)
    resolved = resolve_aero(aero, model)
    if not resolved.has_casadi_form:
        return floquet_numeric(model, trim_result, resolved, averaged=averaged,
                               progress=progress, runs=runs)
    progress("Floquet columns (AD monodromy)")
    Phi = _monodromy_ad(model, trim_result, resolved)
    return floquet_result(trim_result.speed, resolved.name, Phi, averaged)
