"""Flight: coupled simulation, trim, cycle-averaged stability (A⁺) and Floquet analysis."""

from insectdyn.flight.modes import (
    LongitudinalDerivatives,
    ReferenceScales,
    a_plus_matrix,
    analyse_modes,
)
from insectdyn.flight.simulate import Trajectory, simulate
from insectdyn.flight.stability import (
    FloquetResult,
    StabilityResult,
    floquet,
    stability,
    tethered_average,
)
from insectdyn.flight.trim import TrimResult, trim

__all__ = [
    "FloquetResult",
    "LongitudinalDerivatives",
    "ReferenceScales",
    "StabilityResult",
    "Trajectory",
    "TrimResult",
    "a_plus_matrix",
    "analyse_modes",
    "floquet",
    "simulate",
    "stability",
    "tethered_average",
    "trim",
]
