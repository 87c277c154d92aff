"""A scenario's recipe scheduled over a grid of poses, and the reference trim of a path.

:func:`scheduled_controller` designs the scenario's recipe (e.g. the recommended
``compensator``) at every pose of a grid ``th2 x s`` (the runner's
:func:`~crane_lti.validation.runner.design_controller` with the pose as the operating
point: the design's parameters, sea, sensors, delay and limits) and returns a
:class:`~crane_lti.controllers.scheduled.ScheduledController` that blends their
commands by the pose. :func:`pose_reference` is the reference trim of a fixed pose or of
a :class:`~crane_lti.simulation.maneuver.Maneuver`'s path: at each pose the design
model's trim (``trim(..., free_inputs=("M", "F"))``, the boat at that pose's trim), its
measured signals and its commands, the feedforward of the maneuver.

The feedforward along a path is the trim plus the inverse dynamics of the profile's rates
and accelerations, linearized at the pose with the boat at rest at its trim:
``S_a du = (M qdd_ref + D qd_ref)_a`` on the actuated rows ``a = (th2, s)`` (``M``,
``D``, ``S`` the pose's linearization; the Coriolis terms are of second order in the
rates and left out). On the path of ``reproduce`` (th2 0.3 -> 0.6 rad, s 22 -> 24 m in
90 s, jerk-limited) this part peaks at 2.2e6 N m on M (5.5 % of the trim there, mostly
the arm damper at the peak rate) and 4.2e4 N on F.

:func:`maneuver_grid` is the default grid covering a path: ``th2`` by at most
:data:`GRID_STEP_TH2` and ``s`` by at most :data:`GRID_STEP_S` (midway between
grid poses 0.1 rad apart the blend is within 1.6 dB of a design made there, nominal
and linear; docs/workspace.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from crane_lti.checks import as_float
from crane_lti.controllers.scheduled import PoseReference, ScheduledController
from crane_lti.models.geometry import INPUTS
from crane_lti.simulation.maneuver import Maneuver
from crane_lti.validation.runner import design_controller, design_operating_point
from crane_lti.validation.specs import Scenario

__all__ = ["GRID_STEP_S", "GRID_STEP_TH2", "grid_axis", "maneuver_grid", "pose_reference",
           "scheduled_controller"]

#: Largest spacing of the default grid along th2 [rad] and s [m].
GRID_STEP_TH2: float = 0.1
GRID_STEP_S: float = 2.0
#: The keys of ``controller.parameters`` that set the grid (not the recipe's).
GRID_KEYS: tuple[str, ...] = ("grid_th2", "grid_s", "schedule", "blend")


def grid_axis(low: float, high: float, step: float, name: str = "axis") -> list[float]:
    """Equally spaced points from ``low`` to ``high``, at most ``step`` apart.

    Parameters
    ----------
    low, high : float
        The ends (``high >= low``; equal: one point).
    step : float
        Largest spacing (> 0).
    name : str, optional
        The axis' name in messages.

    Returns
    -------
    list of float
    """
    low, high = as_float(low, f"{name} low"), as_float(high, f"{name} high", low=low)
    step = as_float(step, f"{name} step", low=0.0, low_open=True)
    n = max(1, math.ceil((high - low) / step - 1e-9))
    return [round(float(v), 12) for v in np.linspace(low, high, n + 1)] if high > low else [low]


def maneuver_grid(maneuver: Maneuver, th2_step: float = GRID_STEP_TH2,
                  s_step: float = GRID_STEP_S) -> tuple[list[float], list[float]]:
    """The default grid covering a maneuver's waypoints (box of their poses).

    Parameters
    ----------
    maneuver : Maneuver
        The path (its poses stay inside the box of its waypoints: the profiles are
        monotone between waypoints).
    th2_step, s_step : float, optional
        Largest spacings [rad], [m].

    Returns
    -------
    th2_grid, s_grid : list of float
    """
    W = maneuver.waypoints
    return (grid_axis(W[:, 1].min(), W[:, 1].max(), th2_step, "th2"),
            grid_axis(W[:, 2].min(), W[:, 2].max(), s_step, "s"))


def _at(scenario: Scenario, th2: float, s: float) -> Scenario:
    return replace(scenario, operating_point={"th2": float(th2), "s": float(s)})


def _trim_row(scenario: Scenario, pose, commands, rate=None, acc=None) -> tuple:
    """Measured signals and commands at the design's trim of a pose, the commands with
    the linearized inverse dynamics of the path's rates and accelerations (module
    docstring)."""
    op = design_operating_point(_at(scenario, pose[0], pose[1]))
    lin = op.lin
    x = lin.x0()
    y = lin.model.outputs(x, list(scenario.sensors.names))
    cols = [INPUTS.index(c) for c in commands]
    u = np.asarray(op.u, dtype=float)[cols]
    if rate is not None:
        keep = [j for j, c in enumerate(("th2", "s")) if c in lin.coords]
        rows = [lin.coords.index(("th2", "s")[j]) for j in keep]
        qd, qdd = np.zeros(lin.n), np.zeros(lin.n)
        qd[rows], qdd[rows] = np.asarray(rate)[keep], np.asarray(acc)[keep]
        force = (np.asarray(lin.M) @ qdd + np.asarray(lin.D) @ qd)[rows]
        S = np.asarray(lin.S)[np.ix_(rows, [lin.inputs.index(c) for c in commands])]
        u = u + np.linalg.solve(S, force)
        x = np.concatenate([x[:lin.n], qd])
    return np.asarray(y, dtype=float), u, x


def pose_reference(scenario: Scenario, maneuver: Maneuver | None = None,
                   dt: float = 1.0, commands: Sequence[str] = ("M", "F")) -> PoseReference:
    """The reference trim: of the scenario's pose, or along a maneuver's path.

    Parameters
    ----------
    scenario : Scenario
        The design (``[design] params``, its sea's mean force, the sensors, the limits).
    maneuver : Maneuver, optional
        The path; default: the scenario's operating point, held.
    dt : float, optional
        Spacing of the trims along a path [s] (> 0; linear in time between them; the
        trim is smooth in the pose, 1 s gives it to about 1e-4 relative on the
        path of ``reproduce``).
    commands : sequence of str, optional
        The controller's commands.

    Returns
    -------
    PoseReference

    Raises
    ------
    ScenarioError
        If a trim along the path exceeds an actuator limit (naming the pose).
    """
    if maneuver is None:
        p = scenario.operating_point
        y, u, x = _trim_row(scenario, (p["th2"], p["s"]), commands)
        return PoseReference.constant([p["th2"], p["s"]], y, u, x)
    dt = as_float(dt, "dt", low=0.0, low_open=True)
    t0, t1 = float(maneuver.waypoints[0, 0]), maneuver.duration
    t = np.unique(np.concatenate([np.arange(t0, t1, dt), maneuver.waypoints[:, 0]]))
    prof = maneuver.evaluate(t)
    rows = [_trim_row(scenario, p, commands, v, a)
            for p, v, a in zip(prof.pose, prof.rate, prof.acc, strict=True)]
    return PoseReference(t, prof.pose, *(np.array([row[j] for row in rows]) for j in range(3)))


def scheduled_controller(scenario: Scenario, th2_grid: Sequence[float],
                         s_grid: Sequence[float], reference: PoseReference | None = None,
                         schedule: str = "measured",
                         blend: str = "matrices") -> ScheduledController:
    """The scenario's recipe designed on a grid of poses, blended by the pose.

    Parameters
    ----------
    scenario : Scenario
        The design (recipe, parameters without :data:`GRID_KEYS`, Ts, delay, sensors,
        limits, sea); its operating point is replaced by each grid pose.
    th2_grid, s_grid : sequence of float
        The grid [rad], [m], strictly increasing; every trim within the limits.
    reference : PoseReference, optional
        Default :func:`pose_reference` of the scenario's pose.
    schedule : {"measured", "reference"}, optional
        What the weights follow (:class:`ScheduledController`).
    blend : {"matrices", "outputs"}, optional
        What is interpolated (:class:`ScheduledController`).

    Returns
    -------
    ScheduledController
        Its ``recipe`` has the grid and the designs' recipe.
    """
    params = {k: v for k, v in scenario.controller.parameters.items() if k not in GRID_KEYS}
    sc = replace(scenario, controller=replace(scenario.controller, parameters=params))
    designs = [[design_controller(_at(sc, a, b))[0] for b in s_grid] for a in th2_grid]
    if reference is None:
        reference = pose_reference(sc, commands=designs[0][0].commands)
    return ScheduledController(th2_grid, s_grid, designs, reference, schedule=schedule,
                               blend=blend, recipe={"design": dict(designs[0][0].recipe)})
