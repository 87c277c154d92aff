"""Building blocks of the sampled-data closed-loop validation: sensors, actuators,
metrics, Monte Carlo and scenario files (the loop itself lives with the simulation core).
"""

from .actuators import DEFAULT_LIMITS, Actuators, StrokeReport, stroke_report
from .sensors import DEFAULT_SIGNALS, Sensors, compensation_sensors

__all__ = [
    "DEFAULT_LIMITS",
    "DEFAULT_SIGNALS",
    "Actuators",
    "Sensors",
    "StrokeReport",
    "compensation_sensors",
    "stroke_report",
]
