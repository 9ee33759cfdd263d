"""Wing planform and body shape, and the mass properties derived from them.

Mass properties are integrals over the shapes (uniform body density; wing areal density
``rho_A(y) ∝ (1 - y/y_tip)^n``) evaluated by the composite Simpson rule on a fine grid, so that
they follow any planform or body profile a parameter file gives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import simpson

from insectdyn.model.parameters import BodyParameters, WingParameters

_N_INTEGRATION = 2001  # Simpson points; mass properties converge to < 1e-6 relative here


@dataclass(frozen=True)
class MassProperties:
    """Mass, centre of mass and inertia tensor about the centre of mass, in a stated frame."""

    mass: float
    com: np.ndarray  # (3,)
    inertia: np.ndarray  # (3, 3) about the centre of mass

    def inertia_about(self, point: np.ndarray) -> np.ndarray:
        """Inertia tensor about ``point`` (parallel-axis theorem)."""
        d = self.com - np.asarray(point, dtype=float)
        return self.inertia + self.mass * (d @ d * np.eye(3) - np.outer(d, d))


@dataclass(frozen=True)
class WingPlanform:
    """Planform of the left wing in its link frame: hinge at the origin, span along +y,
    chord along x with the leading edge toward +x. Stations in metres."""

    y: np.ndarray
    x_le: np.ndarray
    x_te: np.ndarray

    @classmethod
    def from_parameters(cls, wing: WingParameters) -> WingPlanform:
        """Scale the digitised outline (units of R) to length R and area R * mean chord.

        The chords are scaled about the hinge line (x = 0), which keeps the outline's shape.
        """
        R = wing.length
        y = wing.planform_y_over_R * R
        x_le = wing.planform_x_le_over_R * R
        x_te = wing.planform_x_te_over_R * R
        raw = cls(y, x_le, x_te)
        k = wing.length * wing.mean_chord / raw.area
        return cls(y, x_le * k, x_te * k)

    @property
    def chord(self) -> np.ndarray:
        return self.x_le - self.x_te

    @property
    def area(self) -> float:
        return float(np.trapezoid(self.chord, self.y))

    @property
    def span(self) -> float:
        return float(self.y[-1])

    @property
    def mean_chord(self) -> float:
        return self.area / self.span

    @property
    def r2(self) -> float:
        """Radius of the second moment of area about the hinge, sqrt(∫c y² dy / S)."""
        yy = np.linspace(self.y[0], self.y[-1], _N_INTEGRATION)
        c = np.interp(yy, self.y, self.chord)
        return float(np.sqrt(simpson(c * yy**2, x=yy) / simpson(c, x=yy)))

    def mass_properties(self, mass: float, density_exponent: float) -> MassProperties:
        """Mass properties of a thin plate with areal density ∝ (1 - y/y_tip)^n."""
        yy = np.linspace(self.y[0], self.y[-1], _N_INTEGRATION)
        x_le = np.interp(yy, self.y, self.x_le)
        x_te = np.interp(yy, self.y, self.x_te)
        c = x_le - x_te
        weight = np.clip(1.0 - yy / self.span, 0.0, None) ** density_exponent
        # Strip integrals of 1, x, x² over the chord at each y (density uniform chordwise).
        m0 = weight * c
        m_x = weight * (x_le**2 - x_te**2) / 2
        m_xx = weight * (x_le**3 - x_te**3) / 3
        scale = mass / simpson(m0, x=yy)
        s = lambda f: scale * simpson(f, x=yy)  # noqa: E731 - local shorthand
        com = np.array([s(m_x), s(m0 * yy), 0.0]) / mass
        Ixx_o, Iyy_o, Ixy_o = s(m0 * yy**2), s(m_xx), s(m_x * yy)
        inertia_origin = np.array(
            [[Ixx_o, -Ixy_o, 0.0], [-Ixy_o, Iyy_o, 0.0], [0.0, 0.0, Ixx_o + Iyy_o]]
        )
        d = com
        inertia_com = inertia_origin - mass * (d @ d * np.eye(3) - np.outer(d, d))
        return MassProperties(mass=mass, com=com, inertia=inertia_com)


@dataclass(frozen=True)
class BodyShape:
    """Body as a solid of revolution about its x axis; ``x`` from the nose toward the tail."""

    x: np.ndarray
    r: np.ndarray

    @classmethod
    def from_parameters(cls, body: BodyParameters) -> BodyShape:
        return cls(body.profile_x_over_L * body.length, body.profile_r_over_L * body.length)

    @property
    def length(self) -> float:
        return float(self.x[-1])

    @property
    def max_diameter(self) -> float:
        return float(2 * self.r.max())

    def radius(self, x: np.ndarray) -> np.ndarray:
        return np.interp(x, self.x, self.r)

    @property
    def volume(self) -> float:
        xx = np.linspace(0.0, self.length, _N_INTEGRATION)
        return float(simpson(np.pi * self.radius(xx) ** 2, x=xx))

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform-density mass properties in a nose frame (x toward the tail from the nose).

        Discs of radius r: dI_axis = ρπr⁴/2 dx, dI_transverse = ρπr²(r²/4 + x²) dx.
        """
        xx = np.linspace(0.0, self.length, _N_INTEGRATION)
        a = np.pi * self.radius(xx) ** 2
        rho = mass / simpson(a, x=xx)
        x_c = rho * simpson(a * xx, x=xx) / mass
        r2 = self.radius(xx) ** 2
        I_axis = rho * simpson(a * r2 / 2, x=xx)
        I_trans = rho * simpson(a * (r2 / 4 + (xx - x_c) ** 2), x=xx)
        return MassProperties(
            mass=mass, com=np.array([x_c, 0.0, 0.0]), inertia=np.diag([I_axis, I_trans, I_trans])
        )
