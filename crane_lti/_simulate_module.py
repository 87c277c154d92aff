"""The former module path ``crane_lti.simulate`` (deprecated), without shadowing.

``crane_lti.simulate`` is the function :func:`crane_lti.simulation.simulate`. The old
module path keeps working for ``from crane_lti.simulate import name`` through a module
object registered in ``sys.modules`` (so importing it never rebinds the package
attribute ``crane_lti.simulate`` to a module); each name read from it warns with a
DeprecationWarning naming its new home.
"""

from __future__ import annotations

import importlib
import sys
import types
import warnings

__all__ = ["install"]

#: Former name -> (new module, name).
MOVED: dict[str, tuple[str, str]] = {
    "simulate": ("crane_lti.simulation", "simulate"),
    "SimulationResult": ("crane_lti.simulation", "SimulationResult"),
    "METHODS": ("crane_lti.simulation", "METHODS"),
    "STABILIZATIONS": ("crane_lti.simulation", "STABILIZATIONS"),
    "INPUT_TOL": ("crane_lti.simulation", "INPUT_TOL"),
    "SimulationError": ("crane_lti.errors", "SimulationError"),
    "seed_initial_state": ("crane_lti.scenarios", "seed_initial_state"),
    "seed_scenario_simulation": ("crane_lti.scenarios", "seed_scenario_simulation"),
    "compare_stabilizations": ("crane_lti.scenarios", "compare_stabilizations"),
    "PROBLEM2_EQUILIBRIUM": ("crane_lti.scenarios", "PROBLEM2_EQUILIBRIUM"),
    "seed_scenario_results": ("crane_lti.report", "seed_scenario_results"),
}


def _getattr(name: str):
    if name not in MOVED:
        raise AttributeError(f"module 'crane_lti.simulate' has no attribute {name!r}")
    module, attr = MOVED[name]
    warnings.warn(f"crane_lti.simulate.{name} is deprecated: use {module}.{attr}",
                  DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(module), attr)


def install() -> None:
    """Register the deprecated module ``crane_lti.simulate`` in ``sys.modules``."""
    if "crane_lti.simulate" in sys.modules:
        return
    mod = types.ModuleType("crane_lti.simulate", __doc__)
    mod.__getattr__ = _getattr
    mod.__all__ = list(MOVED)
    sys.modules["crane_lti.simulate"] = mod
