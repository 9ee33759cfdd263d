"""The body state, and the one place where Pinocchio's conventions meet flight mechanics'.

Inside insectdyn the state is Pinocchio's: ground G and body b with x forward, y left, z up;
free-flyer ``q = (p_G, quat xyzw)``, ``v = (v_b, ω_b)`` body-local. Flight mechanics (the paper's
u, w, q, Θ) uses x forward, y right, z down, i.e. our axes turned by π about x:

    u = v_x,  w = −v_z,  q = −ω_y,  Θ = nose-up pitch = −(rotation about +y_G).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from insectdyn.errors import ParameterError


@dataclass(frozen=True)
class BodyState:
    """State of the free-floating body: ``q_base`` (7: p_G, quat xyzw) and ``v_base`` (6)."""

    q_base: np.ndarray
    v_base: np.ndarray

    def __post_init__(self) -> None:
        q, v = np.asarray(self.q_base, float), np.asarray(self.v_base, float)
        if q.shape != (7,) or v.shape != (6,):
            raise ParameterError(f"x0: q_base must have 7 entries and v_base 6, got "
                                 f"{q.shape} and {v.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ParameterError("x0: body state must be finite")
        n = np.linalg.norm(q[3:])
        if abs(n - 1.0) > 1e-6:
            raise ParameterError(f"x0: quaternion norm {n:.6g} must be 1 (xyzw)")
        object.__setattr__(self, "q_base", q)
        object.__setattr__(self, "v_base", v)

    @classmethod
    def longitudinal(cls, u: float, w: float, q: float, theta: float, x: float = 0.0,
                     z: float = 0.0) -> BodyState:
        """From flight-mechanics variables: body-axis velocities u (forward) and w (down), pitch
        rate q and pitch angle Θ (nose up, rad), position x forward and z up in G."""
        quat = pin.Quaternion(pin.utils.rpyToMatrix(0.0, -theta, 0.0)).coeffs()
        return cls(np.array([x, 0.0, z, *quat]), np.array([u, 0.0, -w, 0.0, -q, 0.0]))

    @classmethod
    def planar(cls, vx: float, vz: float, omega_y: float, psi: float,
               position: np.ndarray | None = None) -> BodyState:
        """From the planar state of the trim and Floquet solvers, in Pinocchio's convention:
        body-local (v_x, v_z, ω_y) and the rotation ψ about +y_G (nose-up pitch Θ = −ψ)."""
        p = np.zeros(3) if position is None else np.asarray(position, float)
        quat = [0.0, math.sin(psi / 2), 0.0, math.cos(psi / 2)]
        return cls(np.r_[p, quat], np.array([vx, 0.0, vz, 0.0, omega_y, 0.0]))

    def planar_state(self) -> np.ndarray:
        """(v_x, v_z, ω_y, ψ), the inverse of :meth:`planar` for a state in the x–z plane."""
        R = self.rotation
        return np.array([self.v_base[0], self.v_base[2], self.v_base[4],
                         math.atan2(R[0, 2], R[0, 0])])

    @classmethod
    def hover(cls, theta: float = 0.0) -> BodyState:
        return cls.longitudinal(0.0, 0.0, 0.0, theta)

    @property
    def rotation(self) -> np.ndarray:
        return pin.Quaternion(self.q_base[3:]).toRotationMatrix()

    def flight_mechanics(self) -> dict[str, float]:
        """u, w, q, Θ (and x, z in G, z up) of the longitudinal motion."""
        R = self.rotation
        theta = math.atan2(R[2, 0], R[0, 0])  # nose-up pitch of the body x axis
        return {"u": float(self.v_base[0]), "w": float(-self.v_base[2]),
                "q": float(-self.v_base[4]), "theta": theta,
                "x": float(self.q_base[0]), "z": float(self.q_base[2])}

    def to_dict(self) -> dict[str, list[float]]:
        return {"q_base": self.q_base.tolist(), "v_base": self.v_base.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, list[float]]) -> BodyState:
        return cls(np.asarray(d["q_base"]), np.asarray(d["v_base"]))
