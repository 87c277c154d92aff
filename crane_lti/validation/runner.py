"""One closed-loop validation run of a scenario, picklable for Monte Carlo.

:func:`run_closed_loop` ``(spec, seed) -> dict`` is the ``run_one`` of
:func:`~crane_lti.validation.run_monte_carlo`:

0. the run's plant and sea (:func:`realize`): with an ``[uncertainty]`` table, the plant's
   parameters, actuator lag, loop delay and sea state drawn from the run's seed
   (:meth:`~crane_lti.uncertainty.Uncertainty.draw`), recorded under ``"draw"``;
1. the plant (``dependent``: :class:`~crane_lti.models.dependent.DependentModel`, ``reduced``:
   :class:`~crane_lti.models.nonlinear.CraneModel`, ``reduced_locked``: the rod locked at the
   operating point's ``s``) and its trim (:func:`crane_lti.trim`) at the scenario's
   ``th2``, ``s`` with the waves' mean force (0 for a sea, ``amplitude / 2`` for the
   report's ``sin^2`` forces);
2. the waves of the seed (the sea realization is ``jonswap_sea(..., seed=seed)``; the
   sensor noise has its own stream, ``noise_seed``, spawned from the same seed);
3. the controller: the design of the scenario's recipe for what the design knows
   (``[design]``: the nominal ``CraneParams()`` with its ``params``, its delay, the sea
   of ``[design] waves`` or else the run's own sea), made once per process and design
   and cached (as a controller dictionary; every run rebuilds a fresh object from it, so
   no state such as a solver's warm start leaks from one run into the next), or passed in
   the spec; a change of the plant alone (``[plant]``, actuator lags) leaves it identical;
4. the sampled-data loop (:func:`crane_lti.simulate` with ``controller=``, sensors,
   actuators, delay) and the open loop with M, F held at the trim on the same waves;
5. :func:`~crane_lti.validation.compute_metrics` over the scenario's window, against the
   controller's target ``P_ref`` (the design's trim load point; the plant's own trim load
   point is ``P_plant``): ``rms_closed`` = RMS ``|P - P_ref|`` (offset included),
   ``rms_residual`` = RMS ``|P - P_mean|`` (the motion alone), the open-loop reference
   ``rms_open`` and the rigid-crane reference ``rms_rigid`` (RMS ``|P_rigid - mean|``,
   ``P_rigid(t)`` the load point of the trim pose on the run's own boat motion
   ``y1(t), th1(t)``: what a compensator removes). The attenuation is taken against the
   open loop unless it is unstable at the pose or diverges in the run
   (``open_loop_unstable``), then against the rigid crane; ``reference`` says which.

The result is a plain dictionary of numbers (the same seed gives the same numbers on
any executor and worker count), optionally with the time series (``RunSpec.series_seed``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from crane_lti.analysis.equilibria import trim
from crane_lti.analysis.linearization import LinearModel, linearize
from crane_lti.checks import as_float
from crane_lti.controllers.files import controller_from_dict, controller_to_dict
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.protocol import LinearController
from crane_lti.controllers.robustness import linear_form, spectral_radius
from crane_lti.errors import ScenarioError, SimulationError
from crane_lti.models.dependent import DependentModel
from crane_lti.models.geometry import INPUTS, Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.simulation.actuators import stroke_report
from crane_lti.simulation.front import simulate
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.validation.metrics import STABLE_RATIO, attenuation_db, compute_metrics
from crane_lti.validation.recipes import DesignContext, build_controller
from crane_lti.validation.scenario_file import Scenario
from crane_lti.validation.specs import WaveSpec

__all__ = [
    "OperatingPoint",
    "RunSpec",
    "DesignTrim",
    "check_trim_limits",
    "design_context",
    "design_controller",
    "design_follows_draw",
    "design_key",
    "design_linearization",
    "design_operating_point",
    "design_scenario",
    "noise_seed",
    "operating_point",
    "realize",
    "run_closed_loop",
    "wave_mean",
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


def wave_mean(scenario: Scenario) -> float:
    """Mean wave force at each hull point [N]: ``A / 2`` of the report's, 0 for a sea.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its waves).

    Returns
    -------
    float
        The constant force the trim holds at H1 and at H2.
    """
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
                      "wave_mean": wave_mean(scenario)}, sort_keys=True)
    return _trimmed(key)


def design_scenario(scenario: Scenario) -> Scenario:
    """The scenario as the design sees it: its sea is ``[design] waves`` if given.

    Parameters
    ----------
    scenario : Scenario
        The scenario (of one run: :func:`realize`).

    Returns
    -------
    Scenario
    """
    w = scenario.design.waves
    return scenario if w is None else replace(scenario, waves=w)


def design_operating_point(scenario: Scenario) -> OperatingPoint:
    """The design's trim: ``[design] params`` over ``CraneParams()``, the design's sea.

    Its ``P_ref`` is the controller's target (the load point the controller holds).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ScenarioError
        If the trim exceeds an actuator limit (one line: the trim, the limit and the
        headroom needed).
    """
    op = operating_point(design_scenario(scenario), scenario.design.crane_params())
    check_trim_limits(scenario, op)
    return op


def check_trim_limits(scenario: Scenario, op: OperatingPoint) -> None:
    """Refuse a pose whose trim alone exceeds an actuator limit of the scenario.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its operating point and ``[actuators] limits``).
    op : OperatingPoint
        Its trim.

    Raises
    ------
    ScenarioError
        ``operating_point th2=0.5 rad, s=30 m: trim F = 5.48e7 N exceeds the actuator
        limit 3e7 N (headroom needed 2.48e7 N)``.
    """
    act = scenario.actuators.actuators
    units = {"M": "N m", "F": "N"}
    for name, lim in zip(act.names, act.limits, strict=True):
        u = float(op.u[INPUTS.index(name)])
        if abs(u) > lim:
            pose = scenario.operating_point
            raise ScenarioError("operating_point", (
                f"th2={pose['th2']:g} rad, s={pose['s']:g} m: trim {name} = {u:.3g} "
                f"{units[name]} exceeds the actuator limit {lim:.3g} {units[name]} "
                f"(headroom needed {abs(u) - lim:.3g} {units[name]})"))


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
        lin=lin, Ts=c.Ts, delay=scenario.design_delay, measured=tuple(sens.names),
        noise={n: float(v) for n, v in zip(sens.names, sens.sigma, strict=True)},
        limits={n: float(v) for n, v in zip(act.names, act.limits, strict=True)},
        rate_limits={n: float(v) for n, v in zip(act.names, act.rate_limits, strict=True)},
        waves=design_scenario(scenario).waves,
        base_dir=None if scenario.source is None else scenario.source.parent,
        time_constants=_design_lags(scenario, act.names),
        trim=DesignTrim(scenario),
    )


@dataclass(frozen=True, eq=False)
class DesignTrim:
    """The trim inputs of a scenario's design crane with some parameters scaled.

    ``DesignTrim(scenario)({"mL": 1.2})`` is ``{"Fw1": ..., "Fw2": ..., "M": ..., "F": ...}``
    [N, N, N m, N]: :func:`operating_point` of the design's view of the scenario with its
    ``[design] params`` and ``mL`` 1.2 times theirs (the recipes' ``payload_margin``).
    Picklable (it holds the scenario), cached per process like every trim.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    """

    scenario: Scenario

    def __call__(self, scale: Mapping[str, float]) -> dict[str, float]:
        """The trim inputs with the ``CraneParams`` fields of ``scale`` multiplied.

        Parameters
        ----------
        scale : mapping
            ``{field: factor}``, factors > 0.

        Returns
        -------
        dict
        """
        params = self.scenario.design.crane_params()
        changes = {k: getattr(params, k) * as_float(f, f"scale[{k!r}]", low=0.0,
                                                    low_open=True)
                   for k, f in scale.items()}
        op = operating_point(design_scenario(self.scenario), replace(params, **changes))
        return {n: float(v) for n, v in zip(INPUTS, op.u, strict=True)}


def _design_lags(scenario: Scenario, commands) -> dict | None:
    """``{command: tau}`` of ``[design] time_constants`` (``[M, F]``), nonzero ones only.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    commands : sequence of str
        The actuators' commands (``M`` alone with the rod locked: F's lag is dropped).

    Returns
    -------
    dict or None
        None when the design models no lag.
    """
    tc = scenario.design.time_constants
    if tc is None:
        return None
    lags = {c: float(v) for c, v in zip(("M", "F"), tc, strict=True)
            if c in commands and v > 0}
    return lags or None


def design_linearization(scenario: Scenario) -> LinearModel:
    """The linearization a scenario's controller is designed on (a file's too).

    At the design's trimmed operating point (:func:`design_operating_point`): the nominal
    ``CraneParams()`` with ``[design] params``, not the plant's ``[plant] params``.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    LinearModel
    """
    return design_operating_point(scenario).lin


def design_key(scenario: Scenario) -> str:
    """What the design depends on, as JSON: equal keys give the same controller.

    The operating point, model, controller, ``[design]`` (delay resolved), the design's
    sea, the sensors and the actuator limits; not the plant's parameters, delay or lags.

    Parameters
    ----------
    scenario : Scenario
        The scenario (of one run: :func:`realize`).

    Returns
    -------
    str
    """
    d = scenario.to_dict()
    act = {k: d["actuators"][k] for k in ("names", "limits", "rate_limits")
           if k in d["actuators"]}
    w = design_scenario(scenario).waves
    keep = {"model": scenario.model, "operating_point": d["operating_point"],
            "controller": d["controller"], "design": d["design"],
            "waves": {"kind": w.kind, **w.parameters}, "sensors": d["sensors"],
            "actuators": act}
    return json.dumps(keep, sort_keys=True, default=str)


def design_controller(scenario: Scenario):
    """The scenario's controller: designed by its recipe, or loaded from its file.

    Parameters
    ----------
    scenario : Scenario
        The scenario (for an uncertain one, the design of a run's :func:`realize`).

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


def design_follows_draw(scenario: Scenario) -> bool:
    """True if the design changes from run to run: an uncertain sea and no
    ``[design] waves`` (the design knows each run's drawn sea state).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    bool
    """
    unc = scenario.uncertainty
    sea = unc is not None and any(k in unc.ranges for k in ("Hs", "Tp", "gamma"))
    return sea and scenario.design.waves is None and scenario.controller.file is None


def realize(scenario: Scenario, seed: int):
    """The scenario of one run: its plant and sea drawn from ``seed`` (if uncertain).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    seed : int
        The run's seed.

    Returns
    -------
    scenario : Scenario
        Without ``uncertainty``: the drawn plant parameters (around ``[plant] params``),
        actuator lag on M and F, plant delay and sea state in place.
    point : UncertainPoint or None
        The draw (None without ``[uncertainty]``).
    """
    unc = scenario.uncertainty
    if unc is None:
        return scenario, None
    pt = unc.draw(int(seed), nominal=scenario.params)
    changes = {"params": pt.crane_params(scenario.params), "uncertainty": None}
    if pt.lag is not None:
        act = scenario.actuators.actuators
        lagged = type(act)(act.names, limits=act.limits, rate_limits=act.rate_limits,
                           time_constants=[pt.lag] * len(act.names))
        changes["actuators"] = replace(scenario.actuators, actuators=lagged)
    if pt.delay is not None:
        changes["plant_delay"] = pt.delay
    if pt.sea:
        w = scenario.waves
        changes["waves"] = WaveSpec(w.kind, {**w.parameters, **pt.sea})
    return replace(scenario, **changes), pt


_DESIGNS: dict[str, str] = {}  # per process: scenario (as JSON) -> controller (as JSON)


def _cached_design(key: str, scenario: Scenario) -> str:
    """The controller document of a design key, designed once per process."""
    if key not in _DESIGNS:
        ctrl, lin = design_controller(scenario)
        if len(_DESIGNS) >= 8:
            _DESIGNS.pop(next(iter(_DESIGNS)))
        _DESIGNS[key] = json.dumps(controller_to_dict(ctrl, plant=lin))
    return _DESIGNS[key]


def _controller(spec: RunSpec, sc: Scenario):
    """The run's controller: the spec's document, or the design of the run's scenario."""
    lin = design_linearization(sc)
    if spec.controller is not None:
        doc = spec.controller
    else:
        doc = json.loads(_cached_design(design_key(sc), sc))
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


#: The held-trim open loop diverges in a run if its growth ratio exceeds this times
#: ``max(1, the rigid crane's growth ratio)`` (twice the stability rule's 1.5).
DIVERGING_RATIO = 2.0 * STABLE_RATIO


def _open_loop_unstable(op: OperatingPoint, tol: float = 1e-6) -> bool:
    """True if the held-trim open loop is unstable at the pose (max Re > ``tol`` 1/s)."""
    return bool(np.linalg.eigvals(op.lin.ss().A).real.max() > tol)


def _rigid_load_point(params: CraneParams, res, pose: np.ndarray) -> np.ndarray:
    """``P_rigid(t)``: the trim pose (th2, s held) on the run's boat motion y1(t), th1(t)."""
    y1, th1 = np.asarray(res["y1"]), np.asarray(res["th1"])
    q = np.stack([y1, th1, np.full_like(y1, pose[2]), np.full_like(y1, pose[3])], axis=-1)
    return Kinematics(params).positions(q, ["P"])[:, 0, :]


def _references(sc: Scenario, op: OperatingPoint, res, ol, P_ref: np.ndarray) -> dict:
    """The open-loop and rigid-crane references, and which one the attenuation uses."""
    t, window = np.asarray(res.t), sc.window
    Pr = _rigid_load_point(sc.params, res, op.q)
    m_rigid = compute_metrics(t, Pr[:, 0], Pr[:, 1], P_ref, window=window)
    m_open = None
    if ol is not None:
        m_open = compute_metrics(t, ol["xP"], ol["yP"], op.P_ref, window=window)
    # diverging in the run: far beyond the growth a stable, lightly damped open loop shows
    # while its resonance builds up from rest (1.9 over a 60 s run at the default pose)
    unstable = (_open_loop_unstable(op) or m_open is None
                or m_open.growth_ratio > DIVERGING_RATIO * max(1.0, m_rigid.growth_ratio))
    return {"open": m_open, "rigid": m_rigid, "open_loop_unstable": unstable,
            "reference": "rigid" if unstable else "open_loop",
            "chosen": m_rigid if unstable else m_open}


def _simulate_loops(sc: Scenario, op: OperatingPoint, ctrl, waves, seed: int):
    """The closed loop and the open loop (M, F held at the plant's trim; None if it failed)."""
    plant = _plant(sc)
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
                   loop=LoopSpec(sensors=sc.sensors, actuators=act, delay=sc.loop_delay,
                                 seed=noise_seed(seed), u_initial=u_trim))
    try:
        ol = simulate(plant, t_span, x0, waves, controller=_hold(ctrl, u_trim),
                      loop=LoopSpec(u_initial=u_trim))
    except SimulationError:  # the held-trim open loop diverged: the rigid crane is the reference
        ol = None
    if ol is not None and not np.array_equal(np.asarray(ol.t), np.asarray(res.t)):
        raise RuntimeError("the open and closed loops were sampled at different times")
    return res, ol, act, u_trim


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
        The metrics of :class:`~crane_lti.validation.Metrics` against the controller's
        target ``P_ref`` (``rms_ref`` = ``rms_closed``, ``peak_ref``, ``rms_mean`` =
        ``rms_residual``, ``peak_mean``, ``attenuation_db`` against the ``reference``,
        ``peak_M``, ``peak_F``, ``saturated_fraction``, ``max_h``, ``growth_ratio``,
        ``saturation_lock``, ``stable``), ``attenuation_residual_db`` (the motion alone),
        ``rms_open`` (open loop RMS ``|P - P_mean|`` [m]; None if it failed), ``peak_open``,
        ``growth_ratio_open`` (the open loop's growth ratio), ``rms_rigid`` and
        ``growth_ratio_rigid`` (the rigid crane's), ``reference`` (``"open_loop"`` or
        ``"rigid"``), ``open_loop_unstable``, ``P_ref`` (the design's trim load point),
        ``P_plant`` (the plant's), ``delay`` and ``design_delay`` [samples], ``loop_rho``
        (spectral radius of the linearized sampled loop of the run's plant, delay and lag;
        None without a linear form: ``stable`` needs it < 1), ``draw``
        (the run's :class:`~crane_lti.uncertainty.UncertainPoint`, or None), ``wave_seed``,
        ``noise_seed``, ``rate_limited_fraction`` (with rate limits; samples in the
        window), ``stroke_hit`` and ``stroke_fraction`` (with stroke limits),
        ``mpc_failures``, ``solve_ms_median``, ``solve_ms_p99`` (MPC: QP solve time per
        sample [ms]), and
        ``series`` (a dict of arrays) when ``seed == spec.series_seed``.
    """

    if not isinstance(spec, RunSpec):
        raise TypeError(f"spec must be a RunSpec, got {type(spec).__name__}")
    seed = int(seed)
    sc, point = realize(spec.scenario, seed)
    op, target = operating_point(sc), design_operating_point(sc)
    ctrl = _controller(spec, sc)
    waves = sc.waves.build(sc.params, q_ref=op.q, seed=seed if sc.waves.kind == "jonswap"
                           else None)
    res, ol, act, u_trim = _simulate_loops(sc, op, ctrl, waves, seed)
    t, window = np.asarray(res.t), sc.window
    P_ref = target.P_ref
    refs = _references(sc, op, res, ol, P_ref)
    applied = {c: _on_grid(res, f"{c}_applied", t) for c in ctrl.commands}
    metrics = compute_metrics(
        t, res["xP"], res["yP"], P_ref, M=applied.get("M"), F=applied.get("F"),
        saturated=_flags(res, t, "_saturated"), h=res.h, window=window,
        open_loop=refs["chosen"])
    out = metrics.to_dict()
    out.pop("P_mean")
    out.pop("window")
    m_open, m_rigid = refs["open"], refs["rigid"]
    out.update(
        rms_closed=metrics.rms_ref, rms_residual=metrics.rms_mean,
        attenuation_residual_db=attenuation_db(refs["chosen"].rms_mean, metrics.rms_mean),
        rms_open=None if m_open is None else m_open.rms_mean,
        peak_open=None if m_open is None else m_open.peak_mean,
        growth_ratio_open=None if m_open is None else m_open.growth_ratio,
        rms_rigid=m_rigid.rms_mean, growth_ratio_rigid=m_rigid.growth_ratio,
        reference=refs["reference"], open_loop_unstable=refs["open_loop_unstable"],
        P_ref=P_ref.tolist(), P_plant=op.P_ref.tolist(), delay=sc.loop_delay,
        design_delay=sc.design_delay, wave_seed=seed, noise_seed=noise_seed(seed),
        draw=None if point is None else point.as_dict())
    out["loop_rho"] = _loop_rho(sc, op, ctrl, act)
    out["stable"] = bool(metrics.stable and (out["loop_rho"] is None or out["loop_rho"] < 1.0))
    out.update(_hardware_metrics(sc, res, act, ctrl, t))
    if spec.series_seed is not None and seed == spec.series_seed:
        out["series"] = _series(res, ol, waves, P_ref, applied, act, ctrl, u_trim, t)
    return out


def _loop_rho(sc: Scenario, op: OperatingPoint, ctrl, act) -> float | None:
    """Spectral radius of the linearized sampled loop of the run's own plant, delay and lag
    (None for a controller without a linear form, e.g. an MPC)."""
    try:
        linear = linear_form(ctrl)
    except TypeError:
        return None
    tc = np.asarray(act.time_constants, dtype=float)
    if np.any(tc != tc[0]):
        raise ValueError(f"the loop's linearization takes one lag on every command; the "
                         f"actuators have {tc.tolist()} s")
    loop = feedback_loop(op.lin, linear, delay=sc.loop_delay, lag=float(tc[0]) or None)
    return spectral_radius(loop)


def _hardware_metrics(sc: Scenario, res, act, ctrl, t: np.ndarray) -> dict:
    """Rate limits, the rod's stroke, and an MPC's failures and solve times."""
    out = {}
    window = sc.window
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
    return out


def _series(res, ol, waves, P_ref, applied, act, ctrl, u_trim, t: np.ndarray) -> dict:
    """The time series of a run (for the figures); the open loop's are NaN if it failed."""
    nan = np.full(t.shape, np.nan)
    series = {
        "t": t, "xP": np.asarray(res["xP"]), "yP": np.asarray(res["yP"]),
        "xP_open": nan if ol is None else np.asarray(ol["xP"]),
        "yP_open": nan if ol is None else np.asarray(ol["yP"]),
        "P_ref": P_ref, "forces": waves.forces(t),
        "commands": {c: _on_grid(res, f"{c}_cmd", t) for c in ctrl.commands},
        "applied": applied,
        "limits": {c: float(act.limits[i]) for i, c in enumerate(act.names)},
        "u_trim": {c: float(v) for c, v in zip(ctrl.commands, u_trim, strict=True)},
    }
    if waves.sea is not None:
        series["elevation"] = waves.hull_elevation(t)
    return series
