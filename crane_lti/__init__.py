"""crane_lti: control design and linear analysis of a floating telescopic crane."""

from .equilibria import (
    Equilibrium,
    TrimResult,
    calibrate_kw,
    default_bounds,
    find_equilibria,
    make_equilibrium,
    nearest,
    trim,
)
from .errors import ConvergenceError, NotAnEquilibriumError
from .geometry import COORDS, INPUTS, POINTS, Kinematics
from .linearize import LinearModel, LinearPlant, equilibrium_residual, linearize
from .nonlinear import CraneModel
from .params import CraneParams

__all__ = [
    "COORDS",
    "INPUTS",
    "POINTS",
    "ConvergenceError",
    "CraneModel",
    "CraneParams",
    "Equilibrium",
    "Kinematics",
    "LinearModel",
    "LinearPlant",
    "NotAnEquilibriumError",
    "TrimResult",
    "calibrate_kw",
    "default_bounds",
    "equilibrium_residual",
    "find_equilibria",
    "linearize",
    "make_equilibrium",
    "nearest",
    "trim",
]
__version__ = "0.1.0"
