"""Wing kinematics: Fourier series of sweep φ, deviation θ and rotation α about the stroke plane.

Angles follow docs/conventions.md: φ positive forward (toward the head), θ positive up out of
the stroke plane, α the angle between the chord and the stroke plane with α = 90° the chord
normal to it (leading edge up). The stroke plane is inclined by β to the horizontal (downstroke
forward and down) and the body by χ (nose up), so the stroke plane's angle to the body axis,
the prescribed ``stroke_plane`` joint of the URDF, is β + χ.

Each angle is ``a0 + Σ_k [a_k cos(k ω t) + b_k sin(k ω t)]`` with ω = 2π f; the first and second
time derivatives are exact. The wingbeat starts (t = 0) at the beginning of the downstroke.

Every evaluation takes an array namespace ``xp`` (numpy by default, or the ``casadi`` module) and
optional overrides of the trim parameters f, φ̄, ᾱ, so the same definition serves simulation
(numbers) and the CasADi trim (symbols).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from insectdyn.errors import ParameterError
from insectdyn.validation import require_range

SIDES = ("left", "right")
ANGLES = ("sweep", "deviation", "rotation")


@dataclass(frozen=True)
class FourierSeries:
    """``mean + Σ_k cos_k cos(k ω t) + sin_k sin(k ω t)`` (radians), k = 1..order."""

    mean: float
    cos: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        values = (self.mean, *self.cos, *self.sin)
        if not all(math.isfinite(v) for v in values):
            raise ParameterError(f"Fourier coefficients must be finite, got {values}")

    @property
    def order(self) -> int:
        return max(len(self.cos), len(self.sin))

    def bound(self) -> float:
        """Upper bound of |angle - mean| over a wingbeat."""
        return float(sum(abs(c) for c in self.cos) + sum(abs(s) for s in self.sin))

    def evaluate(self, phase, omega, xp: Any = np, mean=None):
        """Angle, rate and acceleration at ``phase = ω t`` for angular frequency ``omega``."""
        a0 = self.mean if mean is None else mean
        q, qd, qdd = a0, 0.0, 0.0
        # a float phase (a time step's stage) by math's cos and sin, the same values as
        # numpy's at a third of the call's cost
        cos, sin = (math.cos, math.sin) if isinstance(phase, float) else (xp.cos, xp.sin)
        for k in range(1, self.order + 1):
            a = self.cos[k - 1] if k <= len(self.cos) else 0.0
            b = self.sin[k - 1] if k <= len(self.sin) else 0.0
            if a == 0.0 and b == 0.0:
                continue
            c, s = cos(k * phase), sin(k * phase)
            q = q + a * c + b * s
            qd = qd + k * omega * (b * c - a * s)
            qdd = qdd - (k * omega) ** 2 * (a * c + b * s)
        return q, qd, qdd


@dataclass(frozen=True)
class SideKinematics:
    """Sweep, deviation and rotation of one wing."""

    sweep: FourierSeries
    deviation: FourierSeries
    rotation: FourierSeries

    def series(self, angle: str) -> FourierSeries:
        return getattr(self, angle)


@dataclass(frozen=True)
class WingMotion:
    """Joint angles, rates and accelerations keyed by ``(side, joint)`` (radians, SI)."""

    q: dict[tuple[str, str], Any]
    qd: dict[tuple[str, str], Any]
    qdd: dict[tuple[str, str], Any]


@dataclass(frozen=True)
class WingKinematics:
    """Periodic wing kinematics of both wings (left/right symmetric unless ``right`` is given).

    The trim parameters are ``frequency_hz``, ``phi_mean_deg`` and ``alpha_mean_deg``; replace
    them with :meth:`with_trim`.
    """

    frequency_hz: float
    left: SideKinematics
    stroke_plane_angle: float  # β (rad), stroke plane to the horizontal
    body_angle: float  # χ (rad), body axis to the horizontal, nose up
    right: SideKinematics | None = None
    provenance: dict[str, str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        require_range("frequency_hz", self.frequency_hz, 0.0, 1000.0, lo_open=True, unit="Hz")
        for name in ("stroke_plane_angle", "body_angle"):
            v = getattr(self, name)
            if not (math.isfinite(v) and abs(v) <= math.pi / 2):
                raise ParameterError(f"{name}: {math.degrees(v):.6g} deg out of allowed range "
                                     "[-90, 90] deg")
        for side in SIDES:
            sk = self.side(side)
            sweep_max = abs(sk.sweep.mean) + sk.sweep.bound()
            if sweep_max >= math.pi:
                raise ParameterError(f"{side}.sweep: reaches {math.degrees(sweep_max):.1f} deg; "
                                     "allowed range (-180, 180) deg (the wings would cross)")
            dev_max = abs(sk.deviation.mean) + sk.deviation.bound()
            if dev_max >= math.pi / 2:
                raise ParameterError(f"{side}.deviation: reaches {math.degrees(dev_max):.1f} deg;"
                                     " allowed range (-90, 90) deg")
            rot = sk.rotation
            if rot.mean - rot.bound() <= -math.pi or rot.mean + rot.bound() >= 2 * math.pi:
                raise ParameterError(f"{side}.rotation: leaves the allowed range (-180, 360) deg")

    # -- trim parameters ---------------------------------------------------------------
    @property
    def period(self) -> float:
        return 1.0 / self.frequency_hz

    @property
    def phi_mean_deg(self) -> float:
        return math.degrees(self.left.sweep.mean)

    @property
    def alpha_mean_deg(self) -> float:
        return math.degrees(self.left.rotation.mean)

    @property
    def stroke_plane_deg(self) -> float:
        return math.degrees(self.stroke_plane_angle)

    @property
    def body_angle_deg(self) -> float:
        return math.degrees(self.body_angle)

    @property
    def sweep_amplitude(self) -> float:
        """Peak-to-peak sweep amplitude Φ (rad) of the left wing, sampled over a wingbeat."""
        phase = np.linspace(0, 2 * np.pi, 721)
        q, _, _ = self.left.sweep.evaluate(phase, 1.0)
        return float(np.max(q) - np.min(q))

    @property
    def symmetric(self) -> bool:
        return self.right is None or self.right == self.left

    def side(self, side: str) -> SideKinematics:
        if side not in SIDES:
            raise ParameterError(f"side: {side!r} not one of {SIDES}")
        return self.left if side == "left" or self.right is None else self.right

    def with_trim(self, frequency_hz: float | None = None, phi_mean_deg: float | None = None,
                  alpha_mean_deg: float | None = None) -> WingKinematics:
        """A copy with the trim parameters replaced (the same change on both wings)."""

        def shift(sk: SideKinematics) -> SideKinematics:
            sweep = sk.sweep if phi_mean_deg is None else replace(
                sk.sweep, mean=math.radians(phi_mean_deg))
            rot = sk.rotation if alpha_mean_deg is None else replace(
                sk.rotation, mean=math.radians(alpha_mean_deg))
            return replace(sk, sweep=sweep, rotation=rot)

        return replace(
            self,
            frequency_hz=self.frequency_hz if frequency_hz is None else float(frequency_hz),
            left=shift(self.left),
            right=None if self.right is None else shift(self.right),
        )

    # -- evaluation --------------------------------------------------------------------
    def evaluate(self, t, xp: Any = np, frequency=None, phi_mean=None,
                 alpha_mean=None) -> WingMotion:
        """Angles, rates and accelerations of every wing joint at time ``t`` (s).

        ``frequency`` (Hz), ``phi_mean`` and ``alpha_mean`` (rad) override the stored trim
        parameters; they may be CasADi symbols with ``xp=casadi``. The stroke-plane joint is
        held at β + χ with zero rate.
        """
        f = self.frequency_hz if frequency is None else frequency
        omega = 2 * math.pi * f
        phase = omega * t
        q, qd, qdd = {}, {}, {}
        for side in SIDES:
            sk = self.side(side)
            means = {"sweep": phi_mean, "deviation": None, "rotation": alpha_mean}
            for angle in ANGLES:
                key = (side, angle)
                q[key], qd[key], qdd[key] = sk.series(angle).evaluate(
                    phase, omega, xp, mean=means[angle])
            key = (side, "stroke_plane")
            q[key], qd[key], qdd[key] = self.stroke_plane_angle + self.body_angle, 0.0, 0.0
        return WingMotion(q, qd, qdd)

    def to_dict(self) -> dict[str, Any]:
        def side_dict(sk: SideKinematics) -> dict[str, Any]:
            return {a: {"mean": sk.series(a).mean, "cos": list(sk.series(a).cos),
                        "sin": list(sk.series(a).sin)} for a in ANGLES}

        return {
            "frequency_hz": self.frequency_hz,
            "stroke_plane_deg": self.stroke_plane_deg,
            "body_angle_deg": self.body_angle_deg,
            "left": side_dict(self.left),
            "right": None if self.right is None else side_dict(self.right),
            "provenance": dict(self.provenance),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> WingKinematics:
        def side(sd: dict[str, Any]) -> SideKinematics:
            return SideKinematics(**{
                a: FourierSeries(float(sd[a]["mean"]), tuple(sd[a]["cos"]), tuple(sd[a]["sin"]))
                for a in ANGLES})

        try:
            return cls(
                frequency_hz=float(d["frequency_hz"]),
                left=side(d["left"]),
                stroke_plane_angle=math.radians(d["stroke_plane_deg"]),
                body_angle=math.radians(d["body_angle_deg"]),
                right=None if d.get("right") is None else side(d["right"]),
                provenance=dict(d.get("provenance", {})),
            )
        except KeyError as exc:
            raise ParameterError(f"kinematics: missing field {exc.args[0]!r}") from None
