"""crane_lti: control design and linear analysis of a floating telescopic crane."""

from .equilibria import (
    Equilibrium,
    TrimResult,
    calibrate_kw,
    default_bounds,
    find_equilibria,
    make_equilibrium,
    nearest,
    solve_equilibrium,
    trim,
)
from .errors import ConvergenceError, NotAnEquilibriumError
from .geometry import COORDS, INPUTS, POINTS, Kinematics
from .linearize import LinearModel, LinearPlant, equilibrium_residual, linearize
from .modal import (
    Asymptotes,
    EigenAnalysis,
    FrequencyResponse,
    FrequencySensitivity,
    UndampedModes,
    asymptotes,
    eigen_analysis,
    frequency_sensitivities,
    frf,
    undamped_modes,
)
from .nonlinear import CraneModel
from .params import CraneParams

__all__ = [
    "Asymptotes",
    "COORDS",
    "INPUTS",
    "POINTS",
    "ConvergenceError",
    "CraneModel",
    "CraneParams",
    "EigenAnalysis",
    "Equilibrium",
    "FrequencyResponse",
    "FrequencySensitivity",
    "Kinematics",
    "LinearModel",
    "LinearPlant",
    "NotAnEquilibriumError",
    "TrimResult",
    "UndampedModes",
    "asymptotes",
    "calibrate_kw",
    "default_bounds",
    "eigen_analysis",
    "equilibrium_residual",
    "find_equilibria",
    "frequency_sensitivities",
    "frf",
    "linearize",
    "make_equilibrium",
    "nearest",
    "solve_equilibrium",
    "trim",
    "undamped_modes",
]
__version__ = "0.1.0"
