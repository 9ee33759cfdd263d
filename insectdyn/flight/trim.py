"""Trim: wing kinematics and initial body state for steady level flight at a target speed.

Two methods (``insectdyn.trim(model, speed, aero=..., method=...)``):

``"averaged"`` — unknowns f, φ̄, ᾱ; the body is held at the target speed u_e, zero climb, pitch
Θ = χ (the preset body angle) and zero pitch rate, and the wingbeat-averaged tether wrench (the
base row of RNEA with zero body acceleration: gravity, wing inertia and aerodynamics) must vanish
in x, z and pitch. Three equations, three unknowns. Fast; the starting point of the next method.

``"periodic"`` (default) — the free-flying multibody system (wings with mass) must return after
one wingbeat to its initial state. Unknowns z = (f, φ̄, ᾱ, v_x0, v_z0, ω_y0, ψ₀) (the
:class:`~insectdyn.dynamics.state.PlanarState` at the start of the downstroke: body-local
velocities, pitch rate and ψ = −Θ); equations: periodicity of the planar state, the mean speed,
no mean climb and the mean pitch at the preset body angle
(:mod:`insectdyn.flight.casadi_trim`).

This module is the front door: a model with a CasADi form (``has_casadi_form``) is trimmed by
:mod:`insectdyn.flight.casadi_trim` (Newton with exact derivatives), any other by
:mod:`insectdyn.flight.trim_numeric` (the same equations by simulation).
"""

from __future__ import annotations

from dataclasses import replace

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.errors import ParameterError
from insectdyn.flight.casadi_trim import trim_casadi
from insectdyn.flight.results import (
    METHODS,
    Progress,
    TrimResult,
    check_method,
    check_speed,
    no_progress,
    with_trim,
)
from insectdyn.flight.trim_numeric import trim_numeric
from insectdyn.kinematics.presets import kinematics_preset
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import InsectModel

__all__ = ["METHODS", "TrimResult", "check_speed", "continuation_start", "trim"]


def trim(model: InsectModel, speed: float, aero: str | AeroModel = "qs",
         method: str = "periodic", kinematics: WingKinematics | None = None,
         n_steps: int | None = None, tol: float = 1e-10, max_iter: int = 30,
         progress: Progress = no_progress, initial: TrimResult | None = None) -> TrimResult:
    """Trim the insect at ``speed`` m/s (see the module docstring for the two methods).

    ``kinematics`` (default: the preset at ``speed``) fixes everything but f, φ̄, ᾱ, which are
    also the starting guess. A trim that does not converge returns ``converged=False`` with its
    residual (the maximum scaled equation error); one that diverges out of the physical range
    (f <= 0 or not finite) raises :class:`ConvergenceError` with its last iterate.
    ``n_steps``: time steps per wingbeat (default: the model's ``default_steps_per_wingbeat``,
    80 for the quasi-steady model, 40 for the UVLM). A model without a CasADi form is trimmed
    by :func:`insectdyn.flight.trim_numeric.trim_numeric` from the quasi-steady trim.
    ``progress`` is called with each stage (:data:`insectdyn.flight.results.Progress`).
    ``initial``: for a model trimmed by simulation, a trim of a neighbouring problem by
    simulation to start from, with its Jacobian, of the same ``method`` (the study gives the
    wings-only UVLM trim at the same speed to the trim with the body,
    :func:`insectdyn.flight.trim_numeric.trim_numeric`); another trim is a starting guess only.
    """
    speed = check_speed(speed)
    check_method(method)
    resolved = resolve_aero(aero, model)
    if resolved is None:
        raise ParameterError("aero: None; a trim needs an aerodynamic model")
    if n_steps is None:
        n_steps = resolved.default_steps_per_wingbeat
    if not (isinstance(n_steps, int) and 8 <= n_steps <= 2000):
        raise ParameterError(f"n_steps: {n_steps!r} out of allowed range [8, 2000]")
    if resolved.has_casadi_form:
        if initial is not None:
            raise ParameterError(f"initial: a start for the trims by simulation; {resolved.name} "
                                 "is trimmed by CasADi from its kinematics")
        return trim_casadi(model, speed, resolved, method, kinematics, n_steps, tol, max_iter,
                           progress)
    if initial is not None and kinematics is not None:
        raise ParameterError("kinematics and initial: give one (initial carries its kinematics)")
    if initial is None:
        progress("trim: quasi-steady start")
        initial = trim_casadi(model, speed, resolve_aero("qs", model), "periodic", kinematics,
                              n_steps, 1e-10, 30)
    # ``aero`` as given: a registered name lets trim_numeric recognise its recent averaged solves
    return trim_numeric(model, speed, aero, method=method, initial=initial, n_steps=n_steps,
                        progress=progress)


def continuation_start(model: InsectModel, orbit: TrimResult, speed: float,
                       kinematics: WingKinematics | None = None) -> TrimResult:
    """A trim by simulation at another speed (``orbit``) as the ``initial`` of the trim at
    ``speed``: its unknowns (f, φ̄, ᾱ and the body state) and Jacobian, in the kinematics of
    ``speed`` (``kinematics``, default the preset at ``speed``) with the orbit's f, φ̄, ᾱ.
    A trim takes the shape of its wing motion (stroke-plane and body angle, amplitudes) from
    its ``initial``, so the orbit as it was would trim the other speed's motion, which
    :func:`~insectdyn.flight.trim_numeric.trim_numeric` refuses: in version 0.2.0 the study's
    4 m/s ``uvlm`` trim "continued from the 3 m/s orbit" converged that way, at the 3 m/s
    stroke plane (45° instead of 50°), body angle (20° instead of 15°) and amplitudes; at the
    4 m/s kinematics it stops at a local minimum of the residual (‖r‖∞ 1.7e-3) as its own
    start does."""
    speed = check_speed(speed)
    target = kinematics if kinematics is not None else kinematics_preset(
        speed, model.geometry.planform.r2)
    return replace(orbit, speed=speed, kinematics=with_trim(target, orbit.parameters))
