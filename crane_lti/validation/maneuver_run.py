"""A load-transfer maneuver run of a scenario: the scheduled compensator along the path.

A scenario with a ``[maneuver]`` table (:class:`~crane_lti.simulation.maneuver.Maneuver`)
is run by :func:`run_maneuver` ``(spec, seed) -> dict`` (the ``run_one`` of
:func:`~crane_lti.validation.run_monte_carlo`, as
:func:`~crane_lti.validation.runner.run_closed_loop` for a held pose):

1. the run's plant and sea (:func:`~crane_lti.validation.runner.realize`), the plant
   trimmed at the first waypoint's pose (the operating point), at rest;
2. the controller: the ``compensator`` recipe (the recommended design) scheduled over a
   grid covering the path (:func:`~crane_lti.validation.scheduling.maneuver_grid`: th2
   by at most 0.1 rad, s by at most 2 m; ``controller.parameters`` ``grid_th2``,
   ``grid_s`` set it, ``schedule`` and ``blend`` choose the
   :class:`~crane_lti.controllers.ScheduledController`'s), about the reference trim along
   the path (:func:`~crane_lti.validation.scheduling.pose_reference`, trims every
   :data:`REFERENCE_DT` s: the feedforward with the profile's inverse dynamics); made
   once per process and design, a fresh copy per run;
3. the sampled-data loop (sensors, actuators, delay) on the run's waves;
4. :func:`~crane_lti.validation.maneuver_metrics.compute_maneuver_metrics` against ``P_ref(t)``,
   the load point of the reference pose ``(th2(t), s(t))`` with the boat at the trim of
   that pose (the design's trims), and the rigid crane at the final pose on the run's
   boat motion; the linearized loop at the final pose (its spectral radius).
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np

from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.robustness import spectral_radius
from crane_lti.errors import ScenarioError
from crane_lti.models.dependent import DependentModel
from crane_lti.models.geometry import Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.simulation.front import simulate
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.validation.maneuver_metrics import AFTER_DELAY_S, compute_maneuver_metrics
from crane_lti.validation.runner import (
    RunSpec,
    design_key,
    noise_seed,
    operating_point,
    realize,
)
from crane_lti.validation.scheduling import (
    maneuver_grid,
    pose_reference,
    scheduled_controller,
)
from crane_lti.validation.specs import Scenario

__all__ = ["REFERENCE_DT", "maneuver_controller", "maneuver_grid_of", "reference_load_point",
           "run_maneuver", "simulate_maneuver", "static_counterpart"]

#: Spacing of the reference trims along the path [s] (linear between them: the pose's
#: interpolation error is below 7e-6 rad and 5e-5 m on the path of ``reproduce``).
REFERENCE_DT: float = 0.5


def _axis_param(sc: Scenario, key: str, lo: float, hi: float, unit: str):
    """``controller.parameters.<key>``: increasing numbers whose range covers [lo, hi]."""
    v = sc.controller.parameters[key]
    name = f"controller.parameters.{key}"
    if not isinstance(v, list | tuple) or not v or not all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v):
        raise ScenarioError(name, f"must be a list of numbers [{unit}], got {v!r}")
    v = [float(x) for x in v]
    if any(b <= a for a, b in zip(v, v[1:], strict=False)):
        raise ScenarioError(name, f"must be strictly increasing, got {v}")
    if v[0] > lo + 1e-12 or v[-1] < hi - 1e-12:
        raise ScenarioError(name, f"must cover the path's {lo:g} to {hi:g} {unit}, got "
                            f"{v[0]:g} to {v[-1]:g}")
    return v


def maneuver_grid_of(sc: Scenario) -> tuple[list[float], list[float]]:
    """The scheduling grid of a maneuver scenario: ``grid_th2``/``grid_s`` or the default.

    Parameters
    ----------
    sc : Scenario
        With a maneuver.

    Returns
    -------
    th2_grid, s_grid : list of float
    """
    th2, s = maneuver_grid(sc.maneuver)
    W = sc.maneuver.waypoints
    p = sc.controller.parameters
    if "grid_th2" in p:
        th2 = _axis_param(sc, "grid_th2", W[:, 1].min(), W[:, 1].max(), "rad")
    if "grid_s" in p:
        s = _axis_param(sc, "grid_s", W[:, 2].min(), W[:, 2].max(), "m")
    if sc.model == "reduced_locked":
        s = [float(sc.operating_point["s"])]
    return th2, s


_CONTROLLERS: dict[str, object] = {}  # per process: design key -> scheduled controller


def maneuver_controller(sc: Scenario):
    """The scheduled compensator of a maneuver scenario (made once per process; a copy).

    Parameters
    ----------
    sc : Scenario
        With a maneuver (of one run: :func:`realize`).

    Returns
    -------
    ScheduledController
    """
    key = design_key(sc) + repr((sc.maneuver.waypoints.tolist(), sc.maneuver.profile))
    if key not in _CONTROLLERS:
        p = sc.controller.parameters
        th2, s = maneuver_grid_of(sc)
        commands = ("M",) if sc.model == "reduced_locked" else ("M", "F")
        ref = pose_reference(sc, sc.maneuver, dt=REFERENCE_DT, commands=commands)
        try:
            ctrl = scheduled_controller(sc, th2, s, ref, schedule=p.get("schedule", "measured"),
                                        blend=p.get("blend", "matrices"))
        except ValueError as exc:
            raise ScenarioError("controller.parameters", str(exc)) from None
        if len(_CONTROLLERS) >= 4:
            _CONTROLLERS.pop(next(iter(_CONTROLLERS)))
        _CONTROLLERS[key] = ctrl
    return copy.deepcopy(_CONTROLLERS[key])


def reference_load_point(sc: Scenario, ref, t) -> np.ndarray:
    """``P_ref(t)``: the reference pose's load point with the boat at that pose's trim.

    Parameters
    ----------
    sc : Scenario
        The scenario (its maneuver, the design's parameters).
    ref : PoseReference
        The reference trims (their boat's ``y1``, ``th1``, linear in time).
    t : array_like
        Times [s].

    Returns
    -------
    numpy.ndarray, shape (n, 2)
    """
    t = np.asarray(t, dtype=float)
    pose = sc.maneuver.evaluate(t).pose
    boat = [np.interp(t, ref.t, ref.x[:, j]) for j in (0, 1)]
    q = np.stack([boat[0], boat[1], pose[:, 0], pose[:, 1]], axis=-1)
    return Kinematics(sc.design.crane_params()).positions(q, ["P"])[:, 0, :]


def _plant(sc: Scenario):
    if sc.model == "dependent":
        return DependentModel(sc.params)
    return CraneModel(sc.params, lock_s=sc.operating_point["s"]
                      if sc.model == "reduced_locked" else None)


def _signal(res, name: str, t: np.ndarray) -> np.ndarray:
    v = np.asarray(res[name])
    ts = res.signal_times(name)
    if v.dtype == bool:
        idx = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 1)
        return v[idx]
    return np.interp(t, ts, v)


def _actuators(sc: Scenario, commands):
    act = sc.actuators.actuators
    if tuple(act.names) == tuple(commands):
        return act
    keep = [act.names.index(c) for c in commands]
    return type(act)(commands, limits=act.limits[keep], rate_limits=act.rate_limits[keep],
                     time_constants=act.time_constants[keep])


def _final_loop_rho(sc: Scenario, ctrl, act) -> float:
    """Spectral radius of the linearized loop at the final pose (weights frozen there)."""
    W = sc.maneuver.waypoints
    final = operating_point(replace(sc, operating_point={"th2": float(W[-1, 1]),
                                                          "s": float(W[-1, 2])}))
    lag = float(np.asarray(act.time_constants, dtype=float)[0]) or None
    loop = feedback_loop(final.lin, ctrl.linear_controller(t=float(W[-1, 0])),
                         delay=sc.loop_delay, lag=lag)
    return spectral_radius(loop)


def _rigid_final(sc: Scenario, res) -> np.ndarray:
    """The rigid crane at the final pose (th2, s held) on the run's boat motion."""
    y1, th1 = np.asarray(res["y1"]), np.asarray(res["th1"])
    W = sc.maneuver.waypoints
    q = np.stack([y1, th1, np.full_like(y1, W[-1, 1]), np.full_like(y1, W[-1, 2])], axis=-1)
    return Kinematics(sc.params).positions(q, ["P"])[:, 0, :]


def simulate_maneuver(sc: Scenario, seed: int):
    """The closed loop of one maneuver run (no metrics), e.g. for an animation.

    Parameters
    ----------
    sc : Scenario
        The run's scenario (with a maneuver; after :func:`realize`).
    seed : int
        The run's seed (sea and, through ``noise_seed``, the noise).

    Returns
    -------
    result : SimulationResult
    waves : WaveForces
        The run's waves (their sea for :func:`crane_lti.plotting.animation.animate`).
    controller : ScheduledController
    """
    op = operating_point(sc)
    ctrl = maneuver_controller(sc)
    waves = sc.waves.build(sc.params, q_ref=op.q, seed=seed if sc.waves.kind == "jonswap"
                           else None)
    n = 3 if sc.model == "reduced_locked" else 4
    res = simulate(_plant(sc), (0.0, sc.duration), np.concatenate([op.q[:n], np.zeros(n)]),
                   waves, controller=ctrl,
                   loop=LoopSpec(sensors=sc.sensors, actuators=_actuators(sc, ctrl.commands),
                                 delay=sc.loop_delay, seed=noise_seed(seed),
                                 u_initial=ctrl.reference.u[0]))
    return res, waves, ctrl


def run_maneuver(spec: RunSpec, seed: int) -> dict:
    """One maneuver run of a scenario: the scheduled compensator along the path, metrics.

    Parameters
    ----------
    spec : RunSpec
        The scenario (with a ``[maneuver]``); its ``controller`` must be None (the
        scheduled design is made here, once per process).
    seed : int
        Seed of the run: the sea realization and, through
        :func:`~crane_lti.validation.runner.noise_seed`, the sensor noise.

    Returns
    -------
    dict
        :data:`~crane_lti.validation.maneuver_metrics.MANEUVER_METRICS`,
        ``window_after``, ``loop_rho`` (the linearized loop at the final pose),
        ``grid`` (``th2``, ``s``), ``delay``, ``design_delay``, ``wave_seed``,
        ``noise_seed``, ``draw``; ``series`` (what
        :func:`~crane_lti.plotting.maneuver.plot_maneuver` draws) when ``seed ==
        spec.series_seed``.
    """
    if not isinstance(spec, RunSpec) or spec.scenario.maneuver is None:
        raise TypeError("spec must be a RunSpec of a scenario with a [maneuver]")
    seed = int(seed)
    sc, point = realize(spec.scenario, seed)
    res, waves, ctrl = simulate_maneuver(sc, seed)
    n = 3 if sc.model == "reduced_locked" else 4
    act = _actuators(sc, ctrl.commands)
    t = np.asarray(res.t)
    P = np.stack([np.asarray(res["xP"]), np.asarray(res["yP"])], axis=-1)
    P_ref = reference_load_point(sc, ctrl.reference, t)
    applied = {c: _signal(res, f"{c}_applied", t) for c in ctrl.commands}
    sat = [name for name in res.signals["saturated"].names if name.endswith("_saturated")]
    flags = (np.stack([_signal(res, name, t) != 0 for name in sat], axis=-1) if sat
             else None)
    rho = _final_loop_rho(sc, ctrl, act)
    out = compute_maneuver_metrics(t, P, P_ref, _rigid_final(sc, res), sc.maneuver.waypoints[:, 0],
                           M=applied.get("M"), F=applied.get("F"), saturated=flags,
                           loop_rho=rho)
    out.update(loop_rho=rho, grid={"th2": ctrl.th2_grid.tolist(), "s": ctrl.s_grid.tolist()},
               delay=sc.loop_delay, design_delay=sc.design_delay, wave_seed=seed,
               noise_seed=noise_seed(seed), draw=None if point is None else point.as_dict())
    if spec.series_seed is not None and seed == spec.series_seed:
        out["series"] = {
            "t": t, "P": P, "P_ref": P_ref, "applied": applied,
            "pose": np.stack([np.asarray(res["th2"]), np.asarray(res["s"]) if n == 4 else
                              np.full(t.shape, sc.operating_point["s"])], -1),
            "pose_ref": sc.maneuver.evaluate(t).pose,
            "limits": {c: float(v) for c, v in zip(act.names, act.limits, strict=True)},
            "waypoint_times": sc.maneuver.waypoints[:, 0].tolist(),
            "window_after": out["window_after"]}
    return out


def static_counterpart(sc: Scenario) -> Scenario:
    """The static design at a maneuver's final pose, the metric window its after window.

    The scenario without the maneuver, its operating point the last waypoint's pose, its
    window ``[t_last + 30 s, duration]``: run by
    :func:`~crane_lti.validation.runner.run_closed_loop` on the same seed (the same sea
    and noise streams), its ``attenuation_db`` is the ``attenuation_static_db`` a
    maneuver's ``attenuation_after_db`` is judged against.

    Parameters
    ----------
    sc : Scenario
        With a maneuver.

    Returns
    -------
    Scenario
    """
    W = sc.maneuver.waypoints
    return replace(sc, maneuver=None, operating_point={"th2": float(W[-1, 1]),
                                                        "s": float(W[-1, 2])},
                   window=(float(W[-1, 0]) + AFTER_DELAY_S, sc.duration))
