"""Result types of trim, stability and Floquet analysis, and the checks of their common inputs.

The lowest module of :mod:`insectdyn.flight` (of the flight modules it imports only
:mod:`~insectdyn.flight.modes`, :mod:`~insectdyn.flight.floquet_math` and
:mod:`~insectdyn.flight.differences`): the solvers below the
front doors :mod:`~insectdyn.flight.trim` and :mod:`~insectdyn.flight.stability` return these.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from insectdyn.dynamics.state import BodyState
from insectdyn.errors import ParameterError
from insectdyn.flight.differences import DerivativeConvergence
from insectdyn.flight.floquet_math import compare_with_averaged, floquet_from_monodromy
from insectdyn.flight.modes import LongitudinalDerivatives, ReferenceScales, modes_to_dict
from insectdyn.kinematics.wing import WingKinematics

Progress = Callable[[str], None]
"""A progress hook: called with a one-line description of the stage a solver is in (trim
iteration and residual, stability column, Floquet column); it must not change the result."""


def no_progress(stage: str) -> None:
    """The default progress hook: report nothing."""


def derivative_method(has_casadi_form: bool, method: str | None, step: float) -> str:
    """The stability derivatives' method: ``"ad"`` (CasADi; the default for a model with a
    CasADi form) or ``"fd"`` (central differences with relative ``step`` in (0, 0.1))."""
    if method is None:
        method = "ad" if has_casadi_form else "fd"
    if method not in ("ad", "fd"):
        raise ParameterError(f"method: {method!r}; allowed: ad, fd")
    if not (0 < step < 0.1):
        raise ParameterError(f"step: {step!r} out of allowed range (0, 0.1)")
    return method


FD_WAKES = ("rest", "developed")
"""Wake start of a stateful model's difference derivatives: every run from rest over
:data:`WAKE_WINGBEATS` wingbeats, or the last of them only, from the base run's developed wake."""
WAKE_WINGBEATS = 3


def check_fd_wake(fd_wake: str) -> str:
    if fd_wake not in FD_WAKES:
        raise ParameterError(f"fd_wake: {fd_wake!r}; allowed: {', '.join(FD_WAKES)}")
    return fd_wake


METHODS = ("averaged", "periodic")  # trim methods


def check_speed(speed: float) -> float:
    if not (isinstance(speed, int | float) and math.isfinite(speed)):
        raise ParameterError(f"speed: {speed!r} must be a finite number in m/s")
    if speed < 0:
        raise ParameterError(f"speed: {speed} m/s out of allowed range [0, 4] m/s")
    return float(speed)


def check_method(method: str) -> str:
    if method not in METHODS:
        raise ParameterError(f"method: {method!r}; allowed: {', '.join(METHODS)}")
    return method


@dataclass
class TrimResult:
    """A trimmed flight state; ``kinematics`` and ``x0`` go straight into ``simulate``."""

    speed: float
    aero: str
    method: str
    frequency_hz: float
    phi_mean_deg: float
    alpha_mean_deg: float
    x0: BodyState
    residual: float
    converged: bool
    iterations: int
    kinematics: WingKinematics
    residual_vector: list[float] = field(default_factory=list)
    n_steps: int = 80
    unknowns: list[float] | None = None
    jacobian: list[list[float]] | None = None
    """Of a trim by simulation: the solve's unknowns at the trim (f Hz, φ̄ rad, ᾱ rad, and for
    a periodic trim the planar state at the start of the warm-up, which ``x0`` is not) and the
    residual's Jacobian there (differenced and Broyden-updated), which start the trim of a
    neighbouring problem by the same method (:func:`insectdyn.flight.trim_numeric.trim_numeric`)."""
    local_minimum: bool = False
    """Of a trim by simulation that did not converge: its solve ended at a nonzero local minimum
    of the residual (:data:`insectdyn.flight.solvers.LOCAL_MINIMUM_COSINE`), so there is no
    root near, rather than running out of evaluations or stalling elsewhere."""

    @property
    def failure(self) -> str:
        """Why the trim did not converge, in words: its residual, and a local minimum."""
        where = ", at a local minimum of the residual: no root near" if self.local_minimum else ""
        return f"residual {self.residual:.3g}{where}"

    @property
    def body_angle_deg(self) -> float:
        return self.kinematics.body_angle_deg

    @property
    def parameters(self) -> np.ndarray:
        """The trim unknowns of the kinematics (f Hz, φ̄ rad, ᾱ rad)."""
        return np.array([self.frequency_hz, math.radians(self.phi_mean_deg),
                         math.radians(self.alpha_mean_deg)])

    def to_dict(self) -> dict[str, Any]:
        return {
            "speed": self.speed, "aero": self.aero, "method": self.method,
            "frequency_hz": self.frequency_hz, "phi_mean_deg": self.phi_mean_deg,
            "alpha_mean_deg": self.alpha_mean_deg, "x0": self.x0.to_dict(),
            "x0_flight_mechanics": self.x0.flight_mechanics(), "residual": self.residual,
            "converged": self.converged, "iterations": self.iterations,
            "kinematics": self.kinematics.to_dict(), "residual_vector": self.residual_vector,
            "n_steps": self.n_steps, "unknowns": self.unknowns,
            "jacobian": self.jacobian, "local_minimum": self.local_minimum,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrimResult:
        keys = ("speed", "aero", "method", "frequency_hz", "phi_mean_deg", "alpha_mean_deg",
                "residual", "converged", "iterations")
        try:
            return cls(**{k: d[k] for k in keys}, x0=BodyState.from_dict(d["x0"]),
                       kinematics=WingKinematics.from_dict(d["kinematics"]),
                       residual_vector=list(d.get("residual_vector", [])),
                       n_steps=int(d.get("n_steps", 80)), unknowns=d.get("unknowns"),
                       jacobian=d.get("jacobian"),
                       local_minimum=bool(d.get("local_minimum", False)))
        except KeyError as exc:
            raise ParameterError(f"trim result: missing field {exc.args[0]!r}") from None


def with_trim(kin: WingKinematics, p: np.ndarray) -> WingKinematics:
    """``kin`` with the trim unknowns p = (f Hz, φ̄ rad, ᾱ rad)."""
    return kin.with_trim(frequency_hz=float(p[0]), phi_mean_deg=math.degrees(p[1]),
                         alpha_mean_deg=math.degrees(p[2]))


@dataclass
class StabilityResult:
    """Derivatives (SI and nondimensional), A⁺ and its modes at one trimmed speed.

    ``convergence``: for difference derivatives (``method="fd"``), their step convergence
    (:class:`~insectdyn.flight.differences.DerivativeConvergence`); None for AD."""

    speed: float
    aero: str
    method: str
    derivatives: LongitudinalDerivatives
    derivatives_nd: LongitudinalDerivatives
    a_plus: np.ndarray
    modes: list
    scales: ReferenceScales
    convergence: DerivativeConvergence | None = None

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.a_plus)

    @property
    def derivative_warning(self) -> str | None:
        """None, or a warning naming the difference derivatives that do not converge in the
        step (then A⁺ and its eigenvalues are not to be trusted)."""
        return None if self.convergence is None else self.convergence.warning

    def to_dict(self) -> dict[str, Any]:
        return {"speed": self.speed, "aero": self.aero, "method": self.method,
                "derivatives_SI": self.derivatives.to_dict(),
                "derivatives_nd": self.derivatives_nd.to_dict(),
                "a_plus": self.a_plus.tolist(), "modes": modes_to_dict(self.modes),
                "scales": self.scales.to_dict(),
                "derivative_convergence": None if self.convergence is None
                else self.convergence.to_dict(),
                "derivative_warning": self.derivative_warning}


@dataclass
class FloquetResult:
    """Floquet analysis of a trimmed periodic orbit, beside the cycle-averaged eigenvalues."""

    speed: float
    aero: str
    monodromy: np.ndarray  # (4, 4) in (δu⁺, δw⁺, δq⁺, δΘ), ground-aligned velocities
    modes: Any  # FloquetModes (multipliers, exponents per wingbeat)
    averaged_eigenvalues: np.ndarray | None
    comparison: Any

    def to_dict(self) -> dict[str, Any]:
        avg = None if self.averaged_eigenvalues is None else [
            [float(z.real), float(z.imag)] for z in self.averaged_eigenvalues]
        return {"speed": self.speed, "aero": self.aero, "monodromy": self.monodromy.tolist(),
                "floquet": self.modes.to_dict(), "averaged_eigenvalues": avg,
                "comparison": None if self.comparison is None else self.comparison.to_dict()}


def floquet_result(speed: float, aero: str, monodromy: np.ndarray,
                   averaged: StabilityResult | None) -> FloquetResult:
    """Multipliers and exponents per wingbeat of ``monodromy``, paired with ``averaged``'s A⁺
    eigenvalues when given."""
    modes = floquet_from_monodromy(monodromy, 1.0)
    avg = averaged.eigenvalues if averaged is not None else None
    comp = compare_with_averaged(modes.exponents, avg, period=1.0) if avg is not None else None
    return FloquetResult(speed, aero, monodromy, modes, avg, comp)
