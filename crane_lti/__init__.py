"""crane_lti: control design and linear analysis of a floating telescopic crane."""

from .dependent import DEPENDENT_COORDS, MULTIPLIER_UNITS, MULTIPLIERS, DependentModel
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
from .inverse import (
    SampledMotion,
    WaveForceResult,
    motion_from_samples,
    problem2_3_results,
    reconstruct_wave_forces,
    signal_statistics,
)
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
from .simulate import (
    SimulationError,
    SimulationResult,
    compare_stabilizations,
    seed_initial_state,
    seed_scenario_results,
    seed_scenario_simulation,
    simulate,
)
from .structure import actuation_analysis, check_minimal_coordinates, degrees_of_freedom

__all__ = [
    "Asymptotes",
    "COORDS",
    "DEPENDENT_COORDS",
    "DependentModel",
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
    "MULTIPLIERS",
    "MULTIPLIER_UNITS",
    "NotAnEquilibriumError",
    "SampledMotion",
    "SimulationError",
    "SimulationResult",
    "TrimResult",
    "UndampedModes",
    "WaveForceResult",
    "actuation_analysis",
    "asymptotes",
    "calibrate_kw",
    "check_minimal_coordinates",
    "compare_stabilizations",
    "default_bounds",
    "degrees_of_freedom",
    "eigen_analysis",
    "equilibrium_residual",
    "find_equilibria",
    "frequency_sensitivities",
    "frf",
    "linearize",
    "make_equilibrium",
    "motion_from_samples",
    "nearest",
    "problem2_3_results",
    "reconstruct_wave_forces",
    "seed_initial_state",
    "seed_scenario_results",
    "seed_scenario_simulation",
    "signal_statistics",
    "simulate",
    "solve_equilibrium",
    "trim",
    "undamped_modes",
]
__version__ = "0.1.0"
