"""The load-motion compensation headline: designs, closed-loop runs, metrics.

:func:`control_results` computes ``results["control"]`` of ``crane-lti reproduce``: the
compensation scenario (trim at th2 = 0.3 rad, s = 22 m; 10 Hz zero-order hold; measured
y1, th1, th2, s with noise 1 cm, 3e-4 rad, 1e-4 rad, 1 mm; |M| <= 2e8 N m, |F| <= 3e7 N
on the total command; metrics over the second half of each run) on the 9-coordinate
:class:`~crane_lti.models.dependent.DependentModel`:

* the report's waves (``1e8 sin^2``): the headline compensator with the exact model in
  the loop (the load point ``P(q_hat)`` of the kinematics and the nonlinear dynamics
  cancelled on M, F: :mod:`crane_lti.controllers.exact`) and with the linear ``C_P x``;
* a JONSWAP sea (Hs 2 m, Tp 10 s, gamma 3.3): one realization and a Monte Carlo of
  irregular-sea realizations (seeds spawned from one ``SeedSequence``, a process pool);
* ``exact_model``: what each exact part gains (linear, exact output, exact output and
  dynamics) on both waves;
* robustness of the same controllers (actuator lag, payload +-20 %, one-sample delay,
  sea Tp 8 s and 12 s) and redesigns (Ts 0.05 s and 0.2 s, the delay in the design, also
  for the JONSWAP design);
* saturation: constrained MPC and the clipped linear design at several torque limits;
* the H2 prediction (:func:`~crane_lti.controllers.predicted_rms`) beside the achieved RMS.

It computes no physics of its own: the designs are the controller recipes of
:mod:`crane_lti.validation.recipes`, each run is
:func:`crane_lti.validation.runner.run_closed_loop` (the sampled-data loop of
:func:`crane_lti.simulate` and the open loop with M, F at the trim), the metrics are
:func:`crane_lti.validation.compute_metrics`, the linearized loops
:func:`crane_lti.controllers.feedback_loop`.

"Stable" (issue 9): the run ends without a divergence error, the RMS of ``|P - P_ref|``
over the last quarter is at most 1.5 times that over the third quarter, and the
linearized sampled loop of the same case (with its lag, payload or delay) has every
``|z| < 1``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np
from tqdm.auto import tqdm

from crane_lti.analysis.equilibria import trim
from crane_lti.checks import as_float, as_int
from crane_lti.controllers.compensator import Compensator, linear_controller, predicted_rms
from crane_lti.controllers.files import controller_to_dict
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.protocol import LinearController
from crane_lti.errors import ConvergenceError, SimulationError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.validation.metrics import STABLE_RATIO, compute_metrics
from crane_lti.validation.montecarlo import run_monte_carlo, spawn_seeds
from crane_lti.validation.recipes import build_controller, compensator_for
from crane_lti.validation.runner import (
    RunSpec,
    design_context,
    design_controller,
    design_linearization,
    operating_point,
    run_closed_loop,
    with_duration,
)
from crane_lti.validation.scenario_file import parse_scenario
from crane_lti.validation.specs import Scenario

__all__ = [
    "CONTROL_UNITS",
    "HeadlineLevel",
    "LEVELS",
    "POSE",
    "TOLERANCE",
    "TOLERANCE_JONSWAP",
    "TOLERANCE_MPC",
    "TORQUE_LIMITS",
    "control_results",
    "jonswap_design",
    "report_design",
    "trim_check",
]

#: The pose of the compensation scenario [rad, m].
POSE: dict[str, float] = {"th2": 0.3, "s": 22.0}
#: Actuator limits on the total command: |M| [N m], |F| [N].
LIMITS: tuple[float, float] = (2.0e8, 3.0e7)
#: Torque limits of the saturation study [N m].
TORQUE_LIMITS: tuple[float, ...] = (2.0e8, 1.0e8, 7.0e7, 5.0e7)
#: Load-point deviation weighted as one in the headline designs [m]. Chosen so that the
#: same controller keeps every ``|z| < 1`` with an unmodelled one-sample computation
#: delay (with 0.01 m the regulator alone loses that: max |z| 1.71 with the delay).
TOLERANCE: float = 0.5
#: Load-point tolerance of the JONSWAP design [m]: the robust 0.5 m costs about 9 dB in
#: the sea (35.1 against 44.1 dB on one 600 s run, ``examples/exact_dynamics_study.py``);
#: this design is not robust to an unmodelled one-sample delay (reported).
TOLERANCE_JONSWAP: float = 0.01
#: Load-point tolerance of the saturation study [m] (MPC and the clipped linear design
#: with the same weights; aggressive, so that the torque limits bind).
TOLERANCE_MPC: float = 0.01
#: MPC horizon [samples].
MPC_HORIZON: int = 20
#: Sample period of the headline [s].
TS: float = 0.1
#: The JONSWAP sea of the scenario.
SEA: dict[str, float] = {"Hs": 2.0, "Tp": 10.0, "gamma": 3.3}


@dataclass(frozen=True)
class HeadlineLevel:
    """How much of the headline to run.

    Attributes
    ----------
    name : str
        Name (``"quick"``, ``"full"`` or your own).
    duration : float
        Length of every run [s]; metrics over its second half.
    realizations : int
        Irregular-sea realizations of the Monte Carlo.
    mpc_limits : tuple of float
        Torque limits [N m] of the MPC versus clipped-linear study.
    seed : int
        Root of the ``SeedSequence`` of every run.
    workers : int
        Processes of the pool.
    """

    name: str
    duration: float
    realizations: int
    mpc_limits: tuple[float, ...]
    seed: int = 2024
    workers: int = 2

    def __post_init__(self) -> None:
        as_float(self.duration, "duration", low=20.0)
        as_int(self.realizations, "realizations", low=1)
        as_int(self.seed, "seed", low=0)
        as_int(self.workers, "workers", low=1)
        if not self.mpc_limits:
            raise ValueError("mpc_limits must hold at least one torque limit [N m]")
        for v in self.mpc_limits:
            as_float(v, "mpc_limits[i]", low=0.0, low_open=True)


#: The cases whose time series :func:`control_results` returns (figures).
HEADLINE_CASES = ("seed_compensation", "seed_compensation_linear", "jonswap_compensation")

#: The levels of ``crane-lti reproduce --control``.
LEVELS: dict[str, HeadlineLevel] = {
    "quick": HeadlineLevel("quick", 90.0, 2, (2.0e8, 5.0e7)),
    "full": HeadlineLevel("full", 600.0, 50, TORQUE_LIMITS),
}

#: Units of ``results["control"]`` (dotted paths below ``control``; ``*`` any item).
CONTROL_UNITS: dict[str, str] = {
    "control.*.rms_open": "m (RMS |P - P_mean|, open loop, M and F at trim)",
    "control.*.rms_closed": "m (RMS |P - P_ref|, closed loop)",
    "control.*.attenuation_db": "dB",
    "control.*.peak_M": "N m",
    "control.*.peak_F": "N",
    "control.*.h_norm_max": "m (largest |h(q)| of the dependent model)",
    "control.*.offset": "m (|P_mean - P_ref| over the window)",
    "control.robustness.*.offset_change": "m (offset minus the nominal case's)",
    "control.*.max_abs_z": "1 (largest |z| of the linearized sampled loop)",
    "control.exact_model.*.*.attenuation_db": "dB",
    "control.exact_model.*.*.rms_closed": "m",
    "control.irregular_waves.rms_open_mean": "m",
    "control.irregular_waves.rms_closed_mean": "m",
    "control.irregular_waves.attenuation_db_*": "dB",
    "control.irregular_waves.table.*": "m, dB (per realization)",
    "control.robustness.*.attenuation_db": "dB",
    "control.limit.*.rms_predicted": "m (H2 prediction, linear sampled loop)",
    "control.limit.*.rms_achieved": "m",
    "control.mpc.limits_M": "N m",
    "control.mpc.attenuation_db_mpc": "dB",
    "control.mpc.attenuation_db_linear": "dB",
    "control.mpc.solve_ms_median": "ms",
    "control.mpc.solve_ms_p99": "ms",
    "control.mpc.solve_ms_median_per_limit": "ms",
    "control.mpc.solve_ms_p99_per_limit": "ms",
    "control.trim_infeasible.M": "N m",
    "control.trim_infeasible.F": "N",
    "control.trim_infeasible.limits": "N m, N",
    "control.window": "s",
    "control.duration": "s",
    "control.wall_time_s": "s",
}


# ----------------------------------------------------------------------------- designs
def report_design(*, exact: bool = True, tolerance: float = TOLERANCE,
                  dynamics: bool | None = None) -> dict:
    """Recipe parameters of the headline compensator for the report's waves.

    Bias and 0.2 + 0.4 rad/s harmonics of Fw1, Fw2, input biases and a 0.4 rad/s
    harmonic on M, F (the second-order kinematics and dynamics act at twice the wave
    frequency), compensation weights with ``tolerance``.

    Parameters
    ----------
    exact : bool, optional
        The exact model in the loop (default: the load point ``P(q_hat)`` of the
        kinematics and the nonlinear dynamics cancelled on the commands,
        :class:`~crane_lti.controllers.DynamicsCorrection`) or the linear design
        (``C_P x``).
    tolerance : float, optional
        Load-point deviation weighted as one [m].
    dynamics : bool, optional
        The dynamics correction on its own (default: as ``exact``); ``exact=True,
        dynamics=False`` is the exact load point with the linear dynamics.

    Returns
    -------
    dict
        ``controller.parameters`` of the ``compensator`` recipe.
    """
    return {"wave_model": "harmonics", "omegas": [0.2, 0.4], "input_omegas": [0.4],
            "tolerance": float(tolerance), "exact_output": bool(exact),
            "exact_dynamics": bool(exact if dynamics is None else dynamics)}


def jonswap_design(*, Tp: float = SEA["Tp"], exact: bool = True,
                   tolerance: float = TOLERANCE_JONSWAP, dynamics: bool | None = None) -> dict:
    """Recipe parameters of the JONSWAP compensator (order-4 shaping filter of the forces).

    Parameters
    ----------
    Tp : float, optional
        Peak period the design assumes [s].
    exact : bool, optional
        The exact load point and dynamics in the loop (default), as in
        :func:`report_design`.
    tolerance : float, optional
        Load-point deviation weighted as one [m].
    dynamics : bool, optional
        The dynamics correction on its own (default: as ``exact``).

    Returns
    -------
    dict
        ``controller.parameters`` of the ``compensator`` recipe.
    """
    return {"wave_model": "jonswap", "jonswap_order": 4, "Hs": SEA["Hs"], "Tp": float(Tp),
            "gamma": SEA["gamma"], "tolerance": float(tolerance), "exact_output": bool(exact),
            "exact_dynamics": bool(exact if dynamics is None else dynamics)}


def _scenario(params: CraneParams, *, waves: str, duration: float, parameters: Mapping,
              design_params: CraneParams | None = None, Ts: float = TS, delay: int = 0,
              lag: float = 0.0, limit_M: float = LIMITS[0], Tp: float = SEA["Tp"],
              recipe: str = "compensator", name: str = "headline") -> Scenario:
    wave = ({"kind": "report"} if waves == "report"
            else {"kind": "jonswap", "Hs": SEA["Hs"], "Tp": float(Tp), "gamma": SEA["gamma"]})
    par = dict(parameters)
    if design_params is not None:
        par["design_params"] = design_params.as_dict()
    act = {"limits": [float(limit_M), LIMITS[1]]}
    if lag:
        act["time_constants"] = [float(lag), float(lag)]
    return parse_scenario({
        "name": name, "duration": float(duration), "window": [duration / 2, duration],
        "plant": {"model": "dependent", "params": params.as_dict()},
        "operating_point": dict(POSE),
        "controller": {"recipe": recipe, "Ts": float(Ts), "delay": int(delay),
                       "parameters": par},
        "waves": wave, "actuators": act,
    })


@dataclass(frozen=True, eq=False)
class _Design:
    """A designed controller, its compensator and the document the runs rebuild it from."""

    controller: object
    compensator: Compensator
    linear: LinearController
    doc: dict
    lin: object


def _design(scenario: Scenario) -> _Design:
    ctrl, lin = design_controller(scenario)
    c = scenario.controller
    ctx = design_context(scenario, lin)
    comp = compensator_for(ctx, {k: v for k, v in c.parameters.items()
                                 if k not in ("horizon", "on_failure")})
    if c.recipe == "mpc":
        # the MPC's unconstrained first move with the compensator's estimator
        K = ctrl.unconstrained_gain()
        linear = linear_controller(replace(comp, F=K), {"name": "mpc_unconstrained"})
    else:
        linear = comp.controller
    return _Design(ctrl, comp, linear, controller_to_dict(ctrl, plant=lin), lin)


def _clipped_design(scenario: Scenario) -> _Design:
    """The linear ``C_P x`` compensator of the same weights (clipped by the actuators)."""
    c = scenario.controller
    par = {k: v for k, v in c.parameters.items() if k not in ("horizon", "on_failure")}
    par["exact_output"] = False
    lin = design_linearization(scenario)
    ctx = design_context(scenario, lin)
    ctrl = build_controller("compensator", ctx, par)
    comp = compensator_for(ctx, par)
    return _Design(ctrl, comp, comp.controller, controller_to_dict(ctrl, plant=lin), lin)


def trim_check(params: CraneParams | None = None) -> dict | None:
    """``trim_infeasible`` when the pose needs more than the actuator limits, else None.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default :class:`CraneParams`).

    Returns
    -------
    dict or None
        ``{"M", "F"}`` needed at the pose (report's waves at their mean force) [N m, N],
        ``limits`` and a ``reason``; None if the trim is inside the limits.
    """
    params = CraneParams() if params is None else params
    try:
        tr = trim(CraneModel(params), fixed=POSE, free_inputs=("M", "F"),
                  u=[5e7, 5e7, 0.0, 0.0])
    except ConvergenceError as err:
        return {"M": None, "F": None, "limits": list(LIMITS),
                "reason": f"no trim holds the pose: {' '.join(str(err).split())}"}
    M, F = float(tr.u[2]), float(tr.u[3])
    if abs(M) < LIMITS[0] and abs(F) < LIMITS[1]:
        return None
    return {"M": M, "F": F, "limits": list(LIMITS),
            "reason": "the trim at the pose needs more than the actuator limits"}


# ----------------------------------------------------------------------------- runs
def _run_job(spec: RunSpec, seed: int) -> dict:
    """One closed-loop run (picklable, for the pool); a divergence becomes a record."""
    try:
        return run_closed_loop(spec, seed)
    except SimulationError as err:
        return {"diverged": True, "error": " ".join(str(err).split()),
                "t_reached": float(getattr(err, "t_reached", float("nan")))}


def _run_all(jobs: Sequence[tuple[RunSpec, int]], executor: Executor | None, progress: bool,
             desc: str) -> list[dict]:

    if executor is None:
        return [_run_job(*j) for j in tqdm(jobs, desc=desc, disable=not progress)]
    futures = [executor.submit(_run_job, *j) for j in jobs]
    return [f.result() for f in tqdm(futures, desc=desc, disable=not progress)]


def _max_abs_z(design: _Design, scenario: Scenario, delay: int, lag: float) -> float:
    lin_true = operating_point(scenario).lin
    loop = feedback_loop(lin_true, design.linear, delay=delay, lag=lag or None)
    return float(np.abs(np.linalg.eigvals(np.asarray(loop.closed_loop().A))).max())


def _summary(out: dict, max_abs_z: float, P_ref=None) -> dict:
    """The fields of a headline case from a run record (metrics against ``P_ref``)."""
    if out.get("diverged"):
        return {"rms_open": None, "rms_closed": None, "attenuation_db": None, "peak_M": None,
                "peak_F": None, "saturated_fraction": None, "h_norm_max": None,
                "growth_ratio": None, "growth_ratio_open": None, "offset": None,
                "max_abs_z": max_abs_z, "stable": False, "stable_relative": False,
                "error": out["error"]}
    rec = {"rms_open": out["rms_open"], "rms_closed": out["rms_ref"],
           "attenuation_db": out["attenuation_db"], "peak_M": out["peak_M"],
           "peak_F": out["peak_F"], "saturated_fraction": out["saturated_fraction"],
           "h_norm_max": out["max_h"], "growth_ratio": out["growth_ratio"],
           "offset": out.get("offset")}
    series = out.get("series")
    if series is not None:
        t = np.asarray(series["t"])
        ref = np.asarray(series["P_ref"] if P_ref is None else P_ref, dtype=float)
        window = (0.5 * float(t[-1]), float(t[-1]))
        m_open = compute_metrics(t, series["xP_open"], series["yP_open"], ref, window=window)
        m = compute_metrics(t, series["xP"], series["yP"], ref, window=window,
                            open_loop=m_open)
        rec.update(rms_closed=m.rms_ref, attenuation_db=m.attenuation_db,
                   growth_ratio=m.growth_ratio,
                   offset=float(np.hypot(*(np.asarray(m.P_mean) - ref))))
    rec["max_abs_z"] = max_abs_z
    rec["stable"] = bool(rec["growth_ratio"] <= STABLE_RATIO and max_abs_z < 1.0)
    # an irregular sea can itself grow from the third to the last quarter: the growth of
    # the closed loop relative to the open loop's (same waves) is reported beside it
    g_open = out.get("growth_ratio_open")
    rec["growth_ratio_open"] = g_open
    rec["stable_relative"] = bool(
        max_abs_z < 1.0 and g_open is not None
        and rec["growth_ratio"] <= STABLE_RATIO * max(1.0, g_open))
    if "solve_ms_median" in out:
        rec.update(solve_ms_median=out["solve_ms_median"], solve_ms_p99=out["solve_ms_p99"],
                   mpc_failures=out.get("mpc_failures", 0))
    return rec


def control_results(params: CraneParams | None = None, level: str | HeadlineLevel = "full", *,
                    progress: bool = True, executor: Executor | None = None,
                    keep_series: bool = True) -> tuple[dict, dict]:
    """The compensation headline: ``results["control"]`` and the data of its figures.

    Parameters
    ----------
    params : CraneParams, optional
        Plant parameters (default :class:`CraneParams`); the designs are made for them
        (the payload cases change the plant's ``mL`` only).
    level : str or HeadlineLevel, optional
        ``"quick"`` (short runs, 2 realizations, 2 torque limits), ``"full"`` (600 s,
        50 realizations, 4 torque limits: the headline) or a :class:`HeadlineLevel`.
    progress : bool, optional
        Show tqdm progress bars.
    executor : concurrent.futures.Executor, optional
        Runs the closed loops (default: a process pool of ``level.workers``).
    keep_series : bool, optional
        Return the time series of the report's-waves and JONSWAP runs (for figures).

    Returns
    -------
    control : dict
        JSON-ready (see docs/compensation.md); ``trim_infeasible`` alone (with
        ``level``) when the pose needs more than the limits.
    data : dict
        ``series`` (time series by case), ``loops`` (linear loops for the wave FRF);
        empty when the trim is infeasible.
    """
    if isinstance(level, str):
        if level not in LEVELS:
            raise ValueError(f"level must be one of {', '.join(LEVELS)} or a HeadlineLevel, "
                             f"got {level!r}")
        level = LEVELS[level]
    if not isinstance(level, HeadlineLevel):
        raise TypeError(f"level must be a str or HeadlineLevel, got {type(level).__name__}")
    params = CraneParams() if params is None else params
    t_start = time.perf_counter()
    head = {"level": level.name, "duration": level.duration,
            "window": [level.duration / 2, level.duration]}
    bad = trim_check(params)
    if bad is not None:
        return {**head, "trim_infeasible": bad, "wall_time_s": time.perf_counter() - t_start}, {}
    T = level.duration
    seed = level.seed
    mc_seeds = spawn_seeds(seed, level.realizations)
    js_seed = mc_seeds[0]

    def sc(**kw) -> Scenario:
        return _scenario(params, duration=T, **kw)

    # designs (in this process) -------------------------------------------------------
    cases: dict[str, dict] = {}

    def add(key: str, scen: Scenario, design: _Design, run_seed: int, *, series: bool,
            delay: int = 0, lag: float = 0.0, P_ref=None, label: str | None = None) -> None:
        spec = RunSpec(scen, controller=design.doc,
                       series_seed=run_seed if series else None)
        cases[key] = {"spec": spec, "seed": run_seed, "design": design, "scenario": scen,
                      "delay": delay, "lag": lag, "P_ref": P_ref, "label": label or key}

    s_exact = sc(waves="report", parameters=report_design(exact=True))
    d_exact = _design(s_exact)
    d_linear = _design(sc(waves="report", parameters=report_design(exact=False)))
    add("seed_compensation", s_exact, d_exact, seed, series=True)
    add("seed_compensation_linear", s_exact, d_linear, seed, series=True)
    s_js = sc(waves="jonswap", parameters=jonswap_design())
    d_js = _design(s_js)
    add("jonswap_compensation", s_js, d_js, js_seed, series=True)
    # what each exact part gains: the exact load point alone, and the linear design
    add("seed_compensation_output_only", s_exact,
        _design(sc(waves="report", parameters=report_design(dynamics=False))), seed,
        series=False)
    for key, par in (("jonswap_compensation_output_only", jonswap_design(dynamics=False)),
                     ("jonswap_compensation_linear", jonswap_design(exact=False))):
        add(key, s_js, _design(sc(waves="jonswap", parameters=par)), js_seed, series=False)

    # robustness: the same controllers
    P_nominal = operating_point(s_exact).P_ref
    rob: list[str] = []
    s_lag = sc(waves="report", parameters=report_design(), lag=0.1)
    add("lag 0.1 s", s_lag, d_exact, seed, series=True, lag=0.1)
    rob.append("lag 0.1 s")
    for f, txt in ((0.8, "-20 %"), (1.2, "+20 %")):
        true = params.replace(mL=params.mL * f)
        s_pay = _scenario(true, waves="report", duration=T, parameters=report_design(),
                          design_params=params)
        add(f"payload {txt}", s_pay, d_exact, seed, series=True, P_ref=P_nominal)
        rob.append(f"payload {txt}")
    s_del = sc(waves="report", parameters=report_design(), delay=1)
    add("delay 1 sample", s_del, d_exact, seed, series=True, delay=1)
    rob.append("delay 1 sample")
    add("delay 1 sample (redesigned)", s_del, _design(s_del), seed, series=True, delay=1)
    rob.append("delay 1 sample (redesigned)")
    for Tp in (8.0, 12.0):
        key = f"sea Tp {Tp:g} s"
        add(key, sc(waves="jonswap", parameters=jonswap_design(), Tp=Tp), d_js, js_seed,
            series=True)
        rob.append(key)
    # the JONSWAP design is not robust to an unmodelled delay: redesigned with it
    s_js_del = sc(waves="jonswap", parameters=jonswap_design(), delay=1)
    key = "sea, delay 1 sample (redesigned)"
    add(key, s_js_del, _design(s_js_del), js_seed, series=True, delay=1)
    rob.append(key)
    for Ts in (0.05, 0.2):
        key = f"Ts {Ts:g} s (redesigned)"
        s_ts = sc(waves="report", parameters=report_design(), Ts=Ts)
        add(key, s_ts, _design(s_ts), seed, series=True)
        rob.append(key)

    # saturation: MPC and the clipped linear design at each torque limit
    mpc_keys = []
    for lim in level.mpc_limits:
        par = report_design(exact=False, tolerance=TOLERANCE_MPC)
        par.pop("exact_output")
        par.pop("exact_dynamics")
        par["horizon"] = MPC_HORIZON
        s_mpc = sc(waves="report", parameters=par, recipe="mpc", limit_M=lim)
        add(f"mpc {lim:g}", s_mpc, _design(s_mpc), seed, series=False)
        add(f"clipped {lim:g}", s_mpc, _clipped_design(s_mpc), seed, series=False)
        mpc_keys.append(lim)

    # runs ------------------------------------------------------------------------------
    # compile the loop once here: forked workers inherit it (and concurrent first
    # compilations in several workers race on numba's cache)
    _run_job(RunSpec(with_duration(s_exact, 1.0), controller=d_exact.doc), seed)
    own = executor is None
    pool = ProcessPoolExecutor(max_workers=level.workers) if own else executor
    try:
        keys = list(cases)
        outs = _run_all([(cases[k]["spec"], cases[k]["seed"]) for k in keys], pool, progress,
                        "control cases")
        mc_spec = RunSpec(s_js, controller=d_js.doc)
        mc = run_monte_carlo(_run_job, mc_spec, level.realizations, seed, executor=pool,
                             progress=progress)
    finally:
        if own:
            pool.shutdown()
    runs = dict(zip(keys, outs, strict=True))

    summaries: dict[str, dict] = {}
    series: dict[str, dict] = {}
    for k in keys:
        c = cases[k]
        z = _max_abs_z(c["design"], c["scenario"], c["delay"], c["lag"])
        out = runs[k]
        summaries[k] = _summary(out, z, c["P_ref"])
        summaries[k]["seed"] = int(c["seed"])
        if keep_series and k in HEADLINE_CASES and out.get("series") is not None:
            series[k] = out["series"]

    def fields(k: str) -> dict:
        keep = ("rms_open", "rms_closed", "attenuation_db", "peak_M", "peak_F",
                "saturated_fraction", "h_norm_max", "growth_ratio", "growth_ratio_open",
                "offset", "max_abs_z", "stable", "stable_relative", "seed")
        return {f: summaries[k].get(f) for f in keep}

    control: dict = {**head}
    control["seed_compensation"] = fields("seed_compensation")
    control["seed_compensation_linear"] = fields("seed_compensation_linear")
    control["jonswap_compensation"] = fields("jonswap_compensation")
    control["exact_model"] = {
        waves: {variant: {"attenuation_db": summaries[k]["attenuation_db"],
                          "rms_closed": summaries[k]["rms_closed"],
                          "stable": summaries[k]["stable"]}
                for variant, k in pairs}
        for waves, pairs in (
            ("report_waves", (("linear", "seed_compensation_linear"),
                              ("exact_output", "seed_compensation_output_only"),
                              ("exact_output_and_dynamics", "seed_compensation"))),
            ("jonswap", (("linear", "jonswap_compensation_linear"),
                         ("exact_output", "jonswap_compensation_output_only"),
                         ("exact_output_and_dynamics", "jonswap_compensation"))))}

    # Monte Carlo
    z_js = summaries["jonswap_compensation"]["max_abs_z"]
    table = []
    for r in mc.runs:
        s = _summary(r, z_js)
        table.append({"run": int(r["run"]), "seed": int(r["seed"]),
                      "rms_open": s["rms_open"], "rms_closed": s["rms_closed"],
                      "attenuation_db": s["attenuation_db"], "growth_ratio": s["growth_ratio"],
                      "growth_ratio_open": s["growth_ratio_open"], "stable": s["stable"],
                      "stable_relative": s["stable_relative"]})
    ok = [r for r in table if r["attenuation_db"] is not None]
    att = np.array([r["attenuation_db"] for r in ok], dtype=float)
    ro = np.array([r["rms_open"] for r in ok], dtype=float)
    rc = np.array([r["rms_closed"] for r in ok], dtype=float)
    control["irregular_waves"] = {
        "runs": len(table), "stable_runs": int(sum(r["stable"] for r in table)),
        "stable_runs_relative": int(sum(r["stable_relative"] for r in table)),
        "rms_open_mean": float(ro.mean()) if ok else None,
        "rms_closed_mean": float(rc.mean()) if ok else None,
        "attenuation_db_min": float(att.min()) if ok else None,
        "attenuation_db_mean": float(att.mean()) if ok else None,
        "attenuation_db_max": float(att.max()) if ok else None,
        "attenuation_db_std": float(att.std(ddof=1)) if att.size > 1 else None,
        "table": table,
    }

    off0 = summaries["seed_compensation"]["offset"]
    control["robustness"] = [
        {"case": k, "attenuation_db": summaries[k]["attenuation_db"],
         "stable": summaries[k]["stable"], "rms_closed": summaries[k]["rms_closed"],
         "offset": summaries[k]["offset"],
         "offset_change": (None if summaries[k]["offset"] is None or off0 is None
                           else summaries[k]["offset"] - off0),
         "max_abs_z": summaries[k]["max_abs_z"],
         "growth_ratio": summaries[k]["growth_ratio"],
         "growth_ratio_open": summaries[k]["growth_ratio_open"],
         "stable_relative": summaries[k]["stable_relative"]}
        for k in rob
    ]

    # H2 predictions beside the achieved RMS
    def pred(design: _Design, deterministic: bool) -> float:
        return float(predicted_rms(design.compensator, process=not deterministic)["norm"])

    limit = {
        "seed_compensation": {"rms_predicted": pred(d_exact, True),
                              "rms_achieved": summaries["seed_compensation"]["rms_closed"]},
        "seed_compensation_linear": {
            "rms_predicted": pred(d_linear, True),
            "rms_achieved": summaries["seed_compensation_linear"]["rms_closed"]},
        "jonswap_compensation": {
            "rms_predicted": pred(d_js, False),
            "rms_achieved": summaries["jonswap_compensation"]["rms_closed"]},
        "irregular_waves": {
            "rms_predicted": pred(d_js, False),
            "rms_achieved": float(np.sqrt(np.mean(rc**2))) if ok else None},
    }
    for k in ("delay 1 sample (redesigned)", "Ts 0.05 s (redesigned)", "Ts 0.2 s (redesigned)"):
        limit[k] = {"rms_predicted": pred(cases[k]["design"], True),
                    "rms_achieved": summaries[k]["rms_closed"]}
    k = "sea, delay 1 sample (redesigned)"
    limit[k] = {"rms_predicted": pred(cases[k]["design"], False),
                "rms_achieved": summaries[k]["rms_closed"]}
    control["limit"] = limit

    mpc_rows = [summaries[f"mpc {lim:g}"] for lim in mpc_keys]
    lin_rows = [summaries[f"clipped {lim:g}"] for lim in mpc_keys]
    med = [r.get("solve_ms_median") for r in mpc_rows]
    p99 = [r.get("solve_ms_p99") for r in mpc_rows]
    control["mpc"] = {
        "limits_M": [float(v) for v in mpc_keys],
        "attenuation_db_mpc": [r["attenuation_db"] for r in mpc_rows],
        "attenuation_db_linear": [r["attenuation_db"] for r in lin_rows],
        "stable_mpc": [r["stable"] for r in mpc_rows],
        "stable_linear": [r["stable"] for r in lin_rows],
        "saturated_fraction_mpc": [r["saturated_fraction"] for r in mpc_rows],
        "saturated_fraction_linear": [r["saturated_fraction"] for r in lin_rows],
        "peak_M_mpc": [r["peak_M"] for r in mpc_rows],
        "peak_M_linear": [r["peak_M"] for r in lin_rows],
        "failures": [r.get("mpc_failures") for r in mpc_rows],
        "solve_ms_median_per_limit": med,
        "solve_ms_p99_per_limit": p99,
        "solve_ms_median": _nanmax(med),
        "solve_ms_p99": _nanmax(p99),
    }
    control["seeds"] = {"root": int(seed), "report_waves": int(seed),
                        "jonswap": int(js_seed), "irregular_waves": [int(s) for s in mc_seeds]}
    control["jonswap_delay_max_abs_z"] = _max_abs_z(d_js, s_js, 1, 0.0)
    control["design"] = {"Ts": TS, "report_waves": report_design(),
                         "jonswap": jonswap_design(), "mpc_tolerance": TOLERANCE_MPC,
                         "mpc_horizon": MPC_HORIZON}
    control["wall_time_s"] = time.perf_counter() - t_start
    loops = {"report_waves": feedback_loop(d_exact.lin, d_exact.linear, name="report waves"),
             "jonswap": feedback_loop(d_js.lin, d_js.linear, name="jonswap")}
    return _clean(control), {"series": series, "loops": loops}


def _nanmax(values) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(max(v)) if v else None


def _clean(value):
    """Plain JSON types (numpy scalars and arrays converted, tuples as lists)."""
    return json.loads(json.dumps(value, default=_default))


def _default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"not JSON-able: {type(obj).__name__}")
