"""Building blocks of the sampled-data closed-loop validation: sensors, actuators,
metrics, Monte Carlo, scenario files, controller recipes, the validation run and
``crane-lti validate`` (the loop itself lives with the simulation core).
"""

from .actuators import DEFAULT_LIMITS, Actuators, StrokeReport, stroke_report
from .metrics import STABLE_RATIO, Metrics, attenuation_db, compute_metrics, growth_ratio
from .montecarlo import (
    MonteCarloResult,
    open_executor,
    run_monte_carlo,
    sea_statistics,
    spawn_seeds,
)
from .recipes import RECIPES, DesignContext, build_controller
from .runner import (
    OperatingPoint,
    RunSpec,
    design_context,
    design_controller,
    design_linearization,
    operating_point,
    run_closed_loop,
)
from .scenario_file import (
    EXECUTORS,
    MODELS,
    WAVE_KINDS,
    ActuatorSpec,
    ControllerSpec,
    ExecutorSpec,
    Scenario,
    WaveSpec,
    load_scenario,
    parse_scenario,
)
from .sensors import DEFAULT_SIGNALS, Sensors, compensation_sensors
from .validation_run import validate

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_SIGNALS",
    "EXECUTORS",
    "MODELS",
    "RECIPES",
    "STABLE_RATIO",
    "WAVE_KINDS",
    "ActuatorSpec",
    "Actuators",
    "ControllerSpec",
    "DesignContext",
    "ExecutorSpec",
    "Metrics",
    "MonteCarloResult",
    "OperatingPoint",
    "RunSpec",
    "Scenario",
    "Sensors",
    "StrokeReport",
    "WaveSpec",
    "attenuation_db",
    "build_controller",
    "compensation_sensors",
    "compute_metrics",
    "design_context",
    "design_controller",
    "design_linearization",
    "growth_ratio",
    "load_scenario",
    "open_executor",
    "operating_point",
    "parse_scenario",
    "run_closed_loop",
    "run_monte_carlo",
    "sea_statistics",
    "spawn_seeds",
    "stroke_report",
    "validate",
]
