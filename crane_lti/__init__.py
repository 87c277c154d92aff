"""crane_lti: control design and linear analysis of a floating telescopic crane."""

from ._simulate_module import install as _install_simulate_module
from .controllers import (
    MAX_DEVIATION,
    ClosedLoopResult,
    HinfStateFeedback,
    LQGController,
    Observer,
    StateFeedback,
    hinf_state_feedback,
    kalman,
    lmi_decay,
    lqg,
    lqr,
    luenberger,
    output_feedback,
    peak_gain,
    place_poles,
    simulate_closed_loop,
)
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
from .errors import ConvergenceError, NotAnEquilibriumError, SimulationError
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
from .report import seed_scenario_results
from .scenarios import compare_stabilizations, seed_initial_state, seed_scenario_simulation
from .simulation import Envelope, SimulationResult, SolverStats, simulate
from .structure import actuation_analysis, check_minimal_coordinates, degrees_of_freedom

__all__ = [
    "Asymptotes",
    "COORDS",
    "ClosedLoopResult",
    "ConvergenceError",
    "CraneModel",
    "CraneParams",
    "DEPENDENT_COORDS",
    "DependentModel",
    "EigenAnalysis",
    "Equilibrium",
    "FrequencyResponse",
    "FrequencySensitivity",
    "HinfStateFeedback",
    "INPUTS",
    "Kinematics",
    "LQGController",
    "LinearModel",
    "LinearPlant",
    "MAX_DEVIATION",
    "MULTIPLIERS",
    "MULTIPLIER_UNITS",
    "NotAnEquilibriumError",
    "Observer",
    "POINTS",
    "SampledMotion",
    "SimulationError",
    "SimulationResult",
    "StateFeedback",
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
    "hinf_state_feedback",
    "kalman",
    "linearize",
    "lmi_decay",
    "lqg",
    "lqr",
    "luenberger",
    "make_equilibrium",
    "motion_from_samples",
    "nearest",
    "output_feedback",
    "peak_gain",
    "place_poles",
    "problem2_3_results",
    "reconstruct_wave_forces",
    "seed_initial_state",
    "seed_scenario_results",
    "seed_scenario_simulation",
    "signal_statistics",
    "simulate",
    "SolverStats",
    "Envelope",
    "simulate_closed_loop",
    "solve_equilibrium",
    "trim",
    "undamped_modes",
]
__version__ = "0.1.0"

_install_simulate_module()  # the deprecated module path crane_lti.simulate
