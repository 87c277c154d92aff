"""The closed-loop validation engine: scenario files, controller recipes, the runner,
Monte Carlo over seas, metrics, the run behind ``crane-lti validate``, and operability
studies over poses and scatter diagrams (``crane-lti operability``).

The loop itself and its hardware (sensors, actuators) live in
:mod:`crane_lti.simulation`; the designs in :mod:`crane_lti.controllers`.
"""

from __future__ import annotations

from crane_lti.validation import (
    isolation,
    maneuver_metrics,
    maneuver_run,
    maneuver_summary,
    metrics,
    montecarlo,
    operability,
    operability_results,
    recipes,
    run,
    runner,
    scatter,
    scenario_file,
    scheduling,
    specs,
    study_file,
    workers,
    workspace,
)
from crane_lti.validation.isolation import *  # noqa: F403
from crane_lti.validation.maneuver_metrics import *  # noqa: F403
from crane_lti.validation.maneuver_run import *  # noqa: F403
from crane_lti.validation.maneuver_summary import *  # noqa: F403
from crane_lti.validation.metrics import *  # noqa: F403
from crane_lti.validation.montecarlo import *  # noqa: F403
from crane_lti.validation.operability import *  # noqa: F403
from crane_lti.validation.operability_results import *  # noqa: F403
from crane_lti.validation.recipes import *  # noqa: F403
from crane_lti.validation.run import *  # noqa: F403
from crane_lti.validation.runner import *  # noqa: F403
from crane_lti.validation.scatter import *  # noqa: F403
from crane_lti.validation.scenario_file import *  # noqa: F403
from crane_lti.validation.scheduling import *  # noqa: F403
from crane_lti.validation.specs import *  # noqa: F403
from crane_lti.validation.study_file import *  # noqa: F403
from crane_lti.validation.workers import *  # noqa: F403
from crane_lti.validation.workspace import *  # noqa: F403

__all__ = [
    *metrics.__all__,
    *montecarlo.__all__,
    *recipes.__all__,
    *runner.__all__,
    *specs.__all__,
    *scenario_file.__all__,
    *run.__all__,
    *workers.__all__,
    *isolation.__all__,
    *operability.__all__,
    *operability_results.__all__,
    *scatter.__all__,
    *study_file.__all__,
    *workspace.__all__,
    *scheduling.__all__,
    *maneuver_metrics.__all__,
    *maneuver_run.__all__,
    *maneuver_summary.__all__,
]
