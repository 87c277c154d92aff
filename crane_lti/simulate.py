"""Deprecated module path: the simulation core is :mod:`crane_lti.simulation`.

``crane_lti.simulate`` (the function) and the names below keep working from here; new
code imports them from their homes: :func:`crane_lti.simulation.simulate`,
:class:`crane_lti.simulation.SimulationResult`, :mod:`crane_lti.scenarios` (the seed
scenario), :func:`crane_lti.report.seed_scenario_results` and
:class:`crane_lti.errors.SimulationError`. Importing this module warns once.
"""

from __future__ import annotations

import warnings

from .errors import SimulationError
from .report import seed_scenario_results
from .scenarios import (
    PROBLEM2_EQUILIBRIUM,
    compare_stabilizations,
    seed_initial_state,
    seed_scenario_simulation,
)
from .simulation import INPUT_TOL, METHODS, STABILIZATIONS, SimulationResult, simulate

__all__ = [
    "INPUT_TOL",
    "METHODS",
    "STABILIZATIONS",
    "SimulationError",
    "SimulationResult",
    "simulate",
    "seed_initial_state",
    "seed_scenario_results",
    "seed_scenario_simulation",
    "compare_stabilizations",
    "PROBLEM2_EQUILIBRIUM",
]

warnings.warn("crane_lti.simulate (the module) is deprecated: import from "
              "crane_lti.simulation, crane_lti.scenarios and crane_lti.report",
              DeprecationWarning, stacklevel=2)
