"""Building blocks of the sampled-data closed-loop validation: sensors, actuators,
metrics, Monte Carlo and scenario files (the loop itself lives with the simulation core).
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

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_SIGNALS",
    "EXECUTORS",
    "MODELS",
    "STABLE_RATIO",
    "WAVE_KINDS",
    "ActuatorSpec",
    "Actuators",
    "ControllerSpec",
    "ExecutorSpec",
    "Metrics",
    "MonteCarloResult",
    "Scenario",
    "Sensors",
    "StrokeReport",
    "WaveSpec",
    "attenuation_db",
    "compensation_sensors",
    "compute_metrics",
    "growth_ratio",
    "load_scenario",
    "open_executor",
    "parse_scenario",
    "run_monte_carlo",
    "sea_statistics",
    "spawn_seeds",
    "stroke_report",
]
