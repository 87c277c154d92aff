"""One closed-loop validation run of a scenario, picklable for Monte Carlo.

:func:`run_closed_loop` ``(spec, seed) -> dict`` is the ``run_one`` of
:func:`~crane_lti.validation.run_monte_carlo`:

1. the plant (``dependent``: :class:`~crane_lti.models.dependent.DependentModel`, ``reduced``:
   :class:`~crane_lti.models.nonlinear.CraneModel`, ``reduced_locked``: the rod locked at the
   operating point's ``s``) and its trim (:func:`crane_lti.trim`) at the scenario's
   ``th2``, ``s`` with the waves' mean force (0 for a sea, ``amplitude / 2`` for the
   report's ``sin^2`` forces);
2. the waves of the seed (the sea realization is ``jonswap_sea(..., seed=seed)``; the
   sensor noise has its own stream, ``noise_seed``, spawned from the same seed);
3. the controller: the design of the scenario's recipe, made once per process and cached
   (as a controller dictionary; every run rebuilds a fresh object from it, so no state
   such as a solver's warm start leaks from one run into the next), or passed in the spec;
4. the sampled-data loop (:func:`crane_lti.simulate` with ``controller=``, sensors,
   actuators, delay) and the open loop with M, F held at the trim on the same waves;
5. :func:`~crane_lti.validation.compute_metrics` over the scenario's window.

The result is a plain dictionary of numbers (the same seed gives the same numbers on
any executor and worker count), optionally with the time series (``RunSpec.series_seed``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from crane_lti.analysis.equilibria import trim
from crane_lti.analysis.linearization import LinearModel, linearize
from crane_lti.controllers.files import controller_from_dict, controller_to_dict
from crane_lti.controllers.protocol import LinearController
from crane_lti.models.dependent import DependentModel
from crane_lti.models.geometry import Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.simulation.actuators import stroke_report
from crane_lti.simulation.front import simulate
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.validation.metrics import compute_metrics
from crane_lti.validation.recipes import DesignContext, build_controller, design_params
from crane_lti.validation.scenario_file import Scenario

__all__ = [
    "OperatingPoint",
    "RunSpec",
    "design_context",
    "design_controller",
    "design_linearization",
    "noise_seed",
    "operating_point",
    "run_closed_loop",
    "with_duration",
]


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """The trimmed operating point of a scenario's plant.

    Attributes
    ----------
    q : numpy.ndarray, shape (4,)
        ``y1, th1, th2, s`` at the trim [m, rad].
    u : numpy.ndarray, shape (4,)
        ``Fw1, Fw2, M, F`` at the trim [N, N m].
    lin : LinearModel
        Linearization at the trim (of the model with the rod locked for
        ``reduced_locked``).
    P_ref : numpy.ndarray, shape (2,)
        Load point at the trimmed pose [m].
    """

    q: np.ndarray
    u: np.ndarray
    lin: LinearModel
    P_ref: np.ndarray


@dataclass(frozen=True, eq=False)
class RunSpec:
    """What :func:`run_closed_loop` runs (picklable).

    Attributes
    ----------
    scenario : Scenario
        The checked scenario.
    controller : dict or None
        A controller dictionary (:func:`~crane_lti.controllers.files.controller_to_dict`)
        designed once, e.g. by the main process; None: design it from the recipe (once
        per process).
    series_seed : int or None
        The run with this seed also returns its time series under ``"series"`` (e.g.
        the first run of a Monte Carlo, for the figures).
    """

    scenario: Scenario
    controller: dict | None = None
    series_seed: int | None = None


def with_duration(scenario: Scenario, duration: float) -> Scenario:
    """The scenario with another duration; the metric window becomes its second half.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    duration : float
        Length of a run [s], > 0.

    Returns
    -------
    Scenario
    """
    d = float(duration)
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    return replace(scenario, duration=d, window=(0.5 * d, d))


def _wave_mean(scenario: Scenario) -> float:
    """Mean wave force at each hull point [N]: ``A / 2`` of the report's, 0 for a sea."""
    w = scenario.waves
    return 0.5 * w.parameters["amplitude"] if w.kind == "report" else 0.0


def _model(scenario: Scenario, params) -> CraneModel:
    locked = scenario.model == "reduced_locked"
    return CraneModel(params, lock_s=scenario.operating_point["s"] if locked else None)


@lru_cache(maxsize=16)
def _trimmed(key: str) -> OperatingPoint:
    data = json.loads(key)

    params = CraneParams(**data["params"])
    locked = data["locked"]
    model = CraneModel(params, lock_s=data["s"] if locked else None)
    fixed = {"th2": data["th2"]} if locked else {"th2": data["th2"], "s": data["s"]}
    free = ("M",) if locked else ("M", "F")
    mean = data["wave_mean"]
    tr = trim(model, fixed=fixed, free_inputs=free, u=[mean, mean, 0.0, 0.0])
    lin = linearize(model, tr.q, tr.u)
    q4 = np.asarray(model.full_coordinates(tr.q), dtype=float).reshape(4)
    P_ref = Kinematics(params).positions(q4, ["P"])[0]
    return OperatingPoint(q=q4, u=np.asarray(tr.u, dtype=float), lin=lin,
                          P_ref=np.asarray(P_ref, dtype=float))


def operating_point(scenario: Scenario, params=None) -> OperatingPoint:
    """The trim of the scenario's plant (cached per process).

    Parameters
    ----------
    scenario : Scenario
        The scenario (model, operating point, waves).
    params : CraneParams, optional
        Parameters (default the scenario's; e.g. the design parameters of a recipe).

    Returns
    -------
    OperatingPoint
    """
    params = scenario.params if params is None else params
    key = json.dumps({"params": params.as_dict(), "locked": scenario.model == "reduced_locked",
                      "th2": scenario.operating_point["th2"], "s": scenario.operating_point["s"],
                      "wave_mean": _wave_mean(scenario)}, sort_keys=True)
    return _trimmed(key)


def design_context(scenario: Scenario, lin: LinearModel | None = None) -> DesignContext:
    """What the scenario's recipe designs for: the :class:`DesignContext` of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    lin : LinearModel, optional
        The design linearization (default :func:`design_linearization` of the scenario).

    Returns
    -------
    DesignContext
    """
    if lin is None:
        lin = design_linearization(scenario)
    sens = scenario.sensors
    act = scenario.actuators.actuators
    c = scenario.controller
    return DesignContext(
        lin=lin, Ts=c.Ts, delay=c.delay, measured=tuple(sens.names),
        noise={n: float(v) for n, v in zip(sens.names, sens.sigma, strict=True)},
        limits={n: float(v) for n, v in zip(act.names, act.limits, strict=True)},
        rate_limits={n: float(v) for n, v in zip(act.names, act.rate_limits, strict=True)},
        waves=scenario.waves,
        base_dir=None if scenario.source is None else scenario.source.parent,
    )


def design_linearization(scenario: Scenario) -> LinearModel:
    """The linearization a scenario's controller is designed on.

    At the scenario's trimmed operating point, for the design parameters
    (``controller.parameters.design_params`` over the plant's; the plant's own for a
    controller file).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    LinearModel
    """
    c = scenario.controller
    params = scenario.params if c.file is not None else design_params(c.parameters,
                                                                      scenario.params)
    return operating_point(scenario, params).lin


def design_controller(scenario: Scenario):
    """The scenario's controller: designed by its recipe, or loaded from its file.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    controller : DiscreteController
    lin : LinearModel
        The design linearization (for files and checks).

    Raises
    ------
    ScenarioError
        For an unknown recipe or a bad parameter.
    """
    c = scenario.controller
    lin = design_linearization(scenario)
    ctx = design_context(scenario, lin)
    if c.file is not None:
        return build_controller("file", ctx, {"path": str(c.file)}), lin
    return build_controller(c.recipe, ctx, c.parameters), lin


_DESIGNS: dict[str, str] = {}  # per process: scenario (as JSON) -> controller (as JSON)


def _cached_design(key: str, scenario: Scenario) -> str:
    if key not in _DESIGNS:
        ctrl, lin = design_controller(scenario)
        if len(_DESIGNS) >= 8:
            _DESIGNS.pop(next(iter(_DESIGNS)))
        _DESIGNS[key] = json.dumps(controller_to_dict(ctrl, plant=lin))
    return _DESIGNS[key]


def _controller(spec: RunSpec):
    sc = spec.scenario
    lin = design_linearization(sc)
    if spec.controller is not None:
        doc = spec.controller
    else:
        key = json.dumps(sc.to_dict(), sort_keys=True, default=str)
        doc = json.loads(_cached_design(key, sc))
    return controller_from_dict(doc, plant=lin, source="the run's controller")


def noise_seed(seed: int) -> int:
    """The seed of a run's sensor noise, spawned from the run seed (its own stream).

    Parameters
    ----------
    seed : int
        The run seed (also the seed of the sea realization).

    Returns
    -------
    int
    """
    ss = np.random.SeedSequence(int(seed), spawn_key=(1,))
    return int(ss.generate_state(1, np.uint64)[0])


def _plant(scenario: Scenario):
    if scenario.model == "dependent":
        return DependentModel(scenario.params)
    return _model(scenario, scenario.params)


def _hold(ctrl, u_trim: np.ndarray) -> LinearController:
    """A controller without states that holds the commands at the trim (the open loop)."""
    ny, nu = len(ctrl.measured), len(ctrl.commands)
    return LinearController(A=np.zeros((0, 0)), By=np.zeros((0, ny)), C=np.zeros((nu, 0)),
                            Dy=np.zeros((nu, ny)), Ts=ctrl.Ts, measured=ctrl.measured,
                            commands=ctrl.commands, y_op=np.zeros(ny), u_op=u_trim,
                            recipe={"name": "hold_trim"})


def _on_grid(res, name: str, t: np.ndarray) -> np.ndarray:
    v = np.asarray(res[name])
    ts = res.signal_times(name)
    if ts.shape == t.shape and np.array_equal(ts, t):
        return v
    if v.dtype == bool:  # a flag holds until the next sample
        idx = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 1)
        return v[idx]
    return np.interp(t, ts, v)


def _flags(res, t: np.ndarray, suffix: str) -> np.ndarray | None:
    """Per-sample flags ``<command><suffix>`` of the loop's "saturated" group, or None."""
    group = res.signals.get("saturated")
    names = [] if group is None else [n for n in group.names if n.endswith(suffix)]
    if not names:
        return None
    return np.stack([_on_grid(res, n, t) != 0 for n in names], axis=-1)


def run_closed_loop(spec: RunSpec, seed: int) -> dict:
    """One validation run of a scenario: closed loop, open loop, metrics.

    Parameters
    ----------
    spec : RunSpec
        The scenario, and optionally the designed controller.
    seed : int
        Seed of the run: the sea realization (``jonswap_sea(seed=seed)``) and, through
        :func:`noise_seed`, the sensor noise.

    Returns
    -------
    dict
        The metrics of :class:`~crane_lti.validation.Metrics` (``rms_ref``,
        ``peak_ref``, ``rms_mean``, ``peak_mean``, ``attenuation_db``, ``peak_M``,
        ``peak_F``, ``saturated_fraction``, ``max_h``, ``growth_ratio``, ``stable``),
        ``rms_open`` (open loop RMS ``|P - P_mean|`` [m]), ``peak_open``,
        ``growth_ratio_open`` (the open loop's growth ratio: the waves' own), ``wave_seed``,
        ``noise_seed``, ``rate_limited_fraction`` (with rate limits; samples in the
        window), ``stroke_hit`` and ``stroke_fraction`` (with stroke limits),
        ``mpc_failures``, ``solve_ms_median``, ``solve_ms_p99`` (MPC: QP solve time per
        sample [ms]), and
        ``series`` (a dict of arrays) when ``seed == spec.series_seed``.
    """

    if not isinstance(spec, RunSpec):
        raise TypeError(f"spec must be a RunSpec, got {type(spec).__name__}")
    sc = spec.scenario
    seed = int(seed)
    op = operating_point(sc)
    plant = _plant(sc)
    ctrl = _controller(spec)
    waves = sc.waves.build(sc.params, q_ref=op.q, seed=seed if sc.waves.kind == "jonswap"
                           else None)
    n = 3 if sc.model == "reduced_locked" else 4
    x0 = np.concatenate([op.q[:n], np.zeros(n)])
    u_trim = np.array([op.u[["Fw1", "Fw2", "M", "F"].index(c)] for c in ctrl.commands])
    t_span = (0.0, sc.duration)
    act = sc.actuators.actuators
    if tuple(act.names) != tuple(ctrl.commands):
        keep = [act.names.index(c) for c in ctrl.commands]
        act = type(act)(ctrl.commands, limits=act.limits[keep],
                        rate_limits=act.rate_limits[keep],
                        time_constants=act.time_constants[keep])
    res = simulate(plant, t_span, x0, waves, controller=ctrl,
                   loop=LoopSpec(sensors=sc.sensors, actuators=act, delay=sc.controller.delay,
                                 seed=noise_seed(seed), u_initial=u_trim))
    ol = simulate(plant, t_span, x0, waves, controller=_hold(ctrl, u_trim),
                  loop=LoopSpec(u_initial=u_trim))
    t = np.asarray(res.t)
    if not np.array_equal(np.asarray(ol.t), t):
        raise RuntimeError("the open and closed loops were sampled at different times")
    window = sc.window
    m_open = compute_metrics(t, ol["xP"], ol["yP"], op.P_ref, window=window)
    applied = {c: _on_grid(res, f"{c}_applied", t) for c in ctrl.commands}
    metrics = compute_metrics(
        t, res["xP"], res["yP"], op.P_ref, M=applied.get("M"), F=applied.get("F"),
        saturated=_flags(res, t, "_saturated"), h=res.h, window=window, open_loop=m_open)
    out = metrics.to_dict()
    out.pop("P_mean")
    out.pop("window")
    out.update(rms_open=m_open.rms_mean, peak_open=m_open.peak_mean, wave_seed=seed,
               noise_seed=noise_seed(seed), growth_ratio_open=m_open.growth_ratio)
    rate = _flags(res, t, "_rate_limited")
    if rate is not None and np.any(np.isfinite(act.rate_limits)):
        sel = (t >= window[0]) & (t <= window[1])
        out["rate_limited_fraction"] = float(rate.any(axis=1)[sel].mean())
    s_range, s_rate = sc.actuators.s_range, sc.actuators.s_rate
    if s_range is not None or s_rate is not None:
        rep = stroke_report(t, res["s"], res["s_dot"], s_range=s_range, max_rate=s_rate)
        out.update(stroke_hit=rep.hit, stroke_fraction=rep.fraction)
    if hasattr(ctrl, "failures"):
        out["mpc_failures"] = int(ctrl.failures)
    if hasattr(ctrl, "solve_stats"):
        st = ctrl.solve_stats()
        out.update(solve_ms_median=st["median_ms"], solve_ms_p99=st["p99_ms"])
    if spec.series_seed is not None and seed == spec.series_seed:
        series = {
            "t": t, "xP": np.asarray(res["xP"]), "yP": np.asarray(res["yP"]),
            "xP_open": np.asarray(ol["xP"]), "yP_open": np.asarray(ol["yP"]),
            "P_ref": op.P_ref, "forces": waves.forces(t),
            "commands": {c: _on_grid(res, f"{c}_cmd", t) for c in ctrl.commands},
            "applied": applied,
            "limits": {c: float(act.limits[i]) for i, c in enumerate(act.names)},
            "u_trim": {c: float(v) for c, v in zip(ctrl.commands, u_trim, strict=True)},
        }
        if waves.sea is not None:
            series["elevation"] = waves.hull_elevation(t)
        out["series"] = series
    return out
