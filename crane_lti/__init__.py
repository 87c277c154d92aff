"""crane_lti: control design and linear analysis of a floating telescopic crane."""

from .geometry import COORDS, INPUTS, POINTS, Kinematics
from .nonlinear import CraneModel
from .params import CraneParams

__all__ = ["COORDS", "INPUTS", "POINTS", "CraneModel", "CraneParams", "Kinematics"]
__version__ = "0.1.0"
