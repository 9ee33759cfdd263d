"""The insect model: parameters with provenance, geometry, URDF generation and loading."""

from insectdyn.model.geometry import BodyShape, MassProperties, WingPlanform
from insectdyn.model.parameters import InsectParameters, Provenance, load_parameters
from insectdyn.model.urdf import SIDES, WING_JOINTS, InsectModel, load_model, write_urdf

__all__ = [
    "SIDES",
    "WING_JOINTS",
    "BodyShape",
    "InsectModel",
    "InsectParameters",
    "MassProperties",
    "Provenance",
    "WingPlanform",
    "load_model",
    "load_parameters",
    "write_urdf",
]
