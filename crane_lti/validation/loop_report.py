"""The linear loop of a validation run: margins, least-damped poles, flags (for summary.md).

The scenario's controller, or the linear design behind it (the same compensator without
the exact output or dynamics: its linearization at the operating point), is closed
around the linearization of the scenario's *plant* at its trim (not the design model),
with the scenario's computation delay and actuator lag; the result is JSON-ready.
A controller without a linear equivalent here (MPC, an exact-output controller file) has
no loop section (the summary says so).
"""

from __future__ import annotations

import numpy as np

from crane_lti.controllers.flags import DEFAULT_THRESHOLDS, Thresholds
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.protocol import LinearController
from crane_lti.validation.recipes import build_controller
from crane_lti.validation.runner import design_context, operating_point
from crane_lti.validation.specs import Scenario

__all__ = ["MAX_POLES", "linear_design", "loop_report"]

#: Least-damped closed-loop poles listed.
MAX_POLES = 8


def linear_design(scenario: Scenario, controller, lin) -> LinearController | None:
    """The linear controller to analyse: the controller itself, or its linear design.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its recipe and parameters).
    controller : DiscreteController
        The controller the runs used.
    lin : LinearModel
        The design linearization.

    Returns
    -------
    LinearController or None
        None for a controller with no linear equivalent here (MPC, an exact-output file).
    """
    if isinstance(controller, LinearController):
        return controller
    recipe = scenario.controller.recipe
    if recipe not in ("compensator", "dlqr"):
        return None
    params = {**scenario.controller.parameters, "exact_output": False, "exact_dynamics": False}
    linear = build_controller(recipe, design_context(scenario, lin), params)
    return linear if isinstance(linear, LinearController) else None


def _margins(m) -> dict:
    def listed(v):
        return None if v is None else [float(x) for x in np.asarray(v).ravel()]

    return {"channels": list(m.channels), "gain_margin": listed(m.gain_margin),
            "phase_margin": listed(m.phase_margin), "delay_margin": listed(m.delay_margin),
            "delay_margin_samples": listed(m.delay_margin_samples),
            "loop_disk_margin": listed(m.loop_disk_margin), "disk_margin": float(m.disk_margin),
            "disk_gain_margin_db": float(m.disk_gain_margin_db),
            "disk_phase_margin": float(m.disk_phase_margin),
            "disk_frequency": float(m.disk_frequency)}


def _poles(eig, n: int) -> list[dict]:
    z = np.asarray(eig.eigenvalues)
    order = np.argsort(np.asarray(eig.zeta))[:n]
    labels = eig.labels or ("-",) * z.size
    return [{"real": float(z[i].real), "imag": float(z[i].imag), "magnitude": float(abs(z[i])),
             "damping": float(eig.zeta[i]), "frequency": float(eig.wn[i]),
             "label": labels[i]} for i in order]


def loop_report(scenario: Scenario, controller, lin,
                thresholds: Thresholds = DEFAULT_THRESHOLDS) -> dict | None:
    """Margins, least-damped poles and flags of the run's linear loop.

    Parameters
    ----------
    scenario : Scenario
        The scenario (plant, operating point, delay, actuator lag).
    controller : DiscreteController
        The controller the runs used.
    lin : LinearModel
        The design linearization.
    thresholds : Thresholds, optional
        The flag thresholds (default the toolbox's).

    Returns
    -------
    dict or None
        ``margins``, ``poles`` (the :data:`MAX_POLES` least damped, with labels),
        ``flags``, ``plant`` (what the loop is closed around); None without a linear
        equivalent.
    """
    linear = linear_design(scenario, controller, lin)
    if linear is None:
        return None
    lags = np.asarray(scenario.actuators.actuators.time_constants, dtype=float)
    lag = float(lags.max()) if lags.size and lags.max() > 0 else None
    loop = feedback_loop(operating_point(scenario).lin, linear,
                         delay=scenario.controller.delay, lag=lag)
    margins = loop.margins()
    return {"plant": "the scenario's plant linearized at its trim",
            "margins": _margins(margins),
            "poles": _poles(loop.eigen_analysis(thresholds=thresholds), MAX_POLES),
            "flags": [f.as_dict() for f in loop.flags(thresholds, margins=margins)]}
