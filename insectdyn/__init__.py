"""insectdyn: flight dynamics of flapping-wing insects.

Library entry points (see README.md and docs/):

- :func:`load_model` — the hawkmoth (or any insect URDF with the same joint names);
- :func:`kinematics_for_speed` — per-speed wing kinematics presets;
- :func:`simulate` — free flight on Pinocchio with prescribed wings;
- :class:`BodyState` — the body's initial state (Pinocchio conventions);
- :func:`trim`, :func:`stability`, :func:`floquet` — trim, linear stability and Floquet analysis.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from insectdyn.dynamics.state import BodyState
from insectdyn.errors import ConvergenceError, InsectdynError, ParameterError
from insectdyn.kinematics import WingKinematics, kinematics_preset
from insectdyn.model import InsectModel, load_model, load_parameters, write_urdf

if TYPE_CHECKING:
    from insectdyn.flight.simulate import Trajectory

__version__ = "0.2.4"

__all__ = [
    "BodyState",
    "ConvergenceError",
    "InsectModel",
    "InsectdynError",
    "ParameterError",
    "Trajectory",
    "WingKinematics",
    "floquet",
    "kinematics_for_speed",
    "load_model",
    "load_parameters",
    "simulate",
    "stability",
    "trim",
    "trim_sensitivity",
    "write_urdf",
]


def kinematics_for_speed(speed: float, model: InsectModel | None = None,
                         preset: str = "default") -> WingKinematics:
    """Preset wing kinematics at ``speed`` m/s (0-4) for ``model`` (default: the hawkmoth);
    ``preset``: ``"default"`` (the sourced columns) or a section of the preset file such as
    ``"calibrated-qs"`` (fitted to the paper's Table 1, :mod:`insectdyn.flight.calibrate`)."""
    model = model or load_model()
    return kinematics_preset(speed, model.geometry.planform.r2, preset)


def __getattr__(name: str):
    # Heavier layers load on first use, so `import insectdyn` stays quick.
    if name in ("simulate", "Trajectory", "trim", "stability", "floquet", "trim_sensitivity"):
        from insectdyn import flight

        return getattr(flight, name)
    raise AttributeError(f"module 'insectdyn' has no attribute {name!r}")
