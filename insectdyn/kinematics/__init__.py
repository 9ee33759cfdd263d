"""Wing kinematics (Fourier series about the stroke plane) and per-speed presets."""

from insectdyn.kinematics.presets import kinematics_preset, preset_speeds
from insectdyn.kinematics.wing import (
    FourierSeries,
    SideKinematics,
    WingKinematics,
    WingMotion,
)

__all__ = [
    "FourierSeries",
    "SideKinematics",
    "WingKinematics",
    "WingMotion",
    "kinematics_preset",
    "preset_speeds",
]
