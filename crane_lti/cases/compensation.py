"""The load-motion compensation headline: runs, metrics and ``results["control"]``.

:func:`control_results` computes ``results["control"]`` of ``crane-lti reproduce``: the
cases of :func:`crane_lti.cases.compensation_cases.headline_cases` (the compensation
scenario on the 9-coordinate :class:`~crane_lti.models.dependent.DependentModel`, as
typed scenarios, and their designs) run on a process pool, and summarised:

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
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from crane_lti.analysis.equilibria import trim
from crane_lti.cases.compensation_cases import (
    LIMITS,
    MPC_HORIZON,
    POSE,
    TOLERANCE_MPC,
    TS,
    Case,
    headline_cases,
    max_abs_z,
    report_design,
    robust_design,
)
from crane_lti.cases.robust_study import robust_scenario, robust_summary
from crane_lti.checks import as_float, as_int
from crane_lti.controllers.compensator import predicted_rms
from crane_lti.controllers.loops import feedback_loop
from crane_lti.errors import ConvergenceError, SimulationError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.validation.metrics import STABLE_RATIO, compute_metrics
from crane_lti.validation.montecarlo import MonteCarloResult, run_monte_carlo, spawn_seeds
from crane_lti.validation.recipes import RECOMMENDED
from crane_lti.validation.runner import RunSpec, run_closed_loop, with_duration
from crane_lti.validation.workers import WorkerPool

__all__ = [
    "CONTROL_UNITS",
    "LEVELS",
    "TORQUE_LIMITS",
    "HeadlineLevel",
    "control_results",
    "trim_check",
]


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
    robust_runs : int
        Runs of each uncertainty Monte Carlo (``control.robust``,
        ``control.robust_report_waves``).
    robust_interior : int
        Seeded interior points of their robustness reports (beside every vertex).
    """

    name: str
    duration: float
    realizations: int
    mpc_limits: tuple[float, ...]
    seed: int = 2024
    workers: int = 2
    robust_runs: int = 64
    robust_interior: int = 16

    def __post_init__(self) -> None:
        as_float(self.duration, "duration", low=20.0)
        as_int(self.realizations, "realizations", low=1)
        as_int(self.seed, "seed", low=0)
        as_int(self.workers, "workers", low=1)
        as_int(self.robust_runs, "robust_runs", low=1)
        as_int(self.robust_interior, "robust_interior", low=0)
        if not self.mpc_limits:
            raise ValueError("mpc_limits must hold at least one torque limit [N m]")
        for v in self.mpc_limits:
            as_float(v, "mpc_limits[i]", low=0.0, low_open=True)


#: Torque limits of the saturation study of the full level [N m].
TORQUE_LIMITS: tuple[float, ...] = (2.0e8, 1.0e8, 7.0e7, 5.0e7)

#: The levels of ``crane-lti reproduce --control``.
LEVELS: dict[str, HeadlineLevel] = {
    "quick": HeadlineLevel("quick", 90.0, 2, (2.0e8, 5.0e7), robust_runs=4),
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
    "control.robust*.attenuation_db_*": "dB (against the open loop, or the rigid crane)",
    "control.robust*.rms_closed_max": "m (largest RMS |P - P_ref| of the runs)",
    "control.robust*.disk_alpha_min": "1 (MIMO balanced disk margin at M, F)",
    "control.robust*.delay_margin_samples_min": "samples (phase-based, loop at a time)",
    "control.robust*.extra_delay_samples_min": "samples (direct sweep at every vertex)",
    "control.robust*.worst_rho": "1 (largest |z| of the linearized sampled loop)",
    "control.robust*.uncertainty": "relative (CraneParams), s (lag), m, s, -, rad (sea)",
    "control.robust*.table.*": "dB, m (per run)",
    "control.window": "s",
    "control.duration": "s",
    "control.wall_time_s": "s",
}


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


def _run_cases(cases: Mapping[str, Case], level: HeadlineLevel, executor: Executor | None,
               progress: bool) -> tuple[dict[str, dict], MonteCarloResult, dict]:
    """The run record of every case, the Monte Carlo of the JONSWAP design, and the
    uncertainty Monte Carlos ``{"robust": ..., "robust_report_waves": ...}``."""
    nominal, js = cases["seed_compensation"], cases["jonswap_compensation"]
    # compile the loop once here: forked workers inherit it (and concurrent first
    # compilations in several workers race on numba's cache)
    _run_job(RunSpec(with_duration(nominal.scenario, 1.0), controller=nominal.design.doc),
             nominal.seed)
    own = executor is None
    pool = WorkerPool(level.workers) if own else executor  # workers die with us
    try:
        outs = _run_all([(c.spec, c.seed) for c in cases.values()], pool, progress,
                        "control cases")
        mc_spec = RunSpec(js.scenario, controller=js.design.doc)
        mc = run_monte_carlo(_run_job, mc_spec, level.realizations, level.seed, executor=pool,
                             progress=progress)
        robust = _robust_runs(level, pool, progress)
    finally:
        if own:
            pool.shutdown()
    return dict(zip(cases, outs, strict=True)), mc, robust


def _robust_runs(level: HeadlineLevel, pool, progress: bool) -> dict:
    """The uncertainty Monte Carlo of each recommended design and its summary."""
    out = {}
    for key, waves in (("robust", "jonswap"), ("robust_report_waves", "report")):
        sc = robust_scenario(waves, robust_design(waves), duration=level.duration)
        mc = run_monte_carlo(run_closed_loop, RunSpec(sc), level.robust_runs, level.seed,
                             executor=pool, progress=progress)
        out[key] = robust_summary(sc, mc, n_interior=level.robust_interior, seed=level.seed)
    return out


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

# ----------------------------------------------------------------------------- sections
#: The fields of a headline case in ``results["control"]``.
CASE_FIELDS = ("rms_open", "rms_closed", "attenuation_db", "peak_M", "peak_F",
               "saturated_fraction", "h_norm_max", "growth_ratio", "growth_ratio_open",
               "offset", "max_abs_z", "stable", "stable_relative", "seed")
#: The cases of ``exact_model``: ``{waves: ((variant, case), ...)}``.
EXACT_MODEL_CASES = {
    "report_waves": (("linear", "seed_compensation_linear"),
                     ("exact_output", "seed_compensation_output_only"),
                     ("exact_output_and_dynamics", "seed_compensation")),
    "jonswap": (("linear", "jonswap_compensation_linear"),
                ("exact_output", "jonswap_compensation_output_only"),
                ("exact_output_and_dynamics", "jonswap_compensation")),
}
#: The cases of ``limit`` (``irregular_waves``: the Monte Carlo of the JONSWAP design).
PREDICTED_CASES = ("seed_compensation", "seed_compensation_linear", "jonswap_compensation",
                   "irregular_waves", "delay 1 sample (redesigned)", "Ts 0.05 s (redesigned)",
                   "Ts 0.2 s (redesigned)", "sea, delay 1 sample (redesigned)")


def _summaries(cases: Mapping[str, Case], runs: Mapping[str, dict]) -> dict[str, dict]:
    """The summary of every case's run (with its loop's ``max_abs_z`` and its seed)."""
    out = {}
    for key, case in cases.items():
        out[key] = _summary(runs[key], case.max_abs_z(), case.P_ref)
        out[key]["seed"] = int(case.seed)
    return out


def _exact_model(summaries: Mapping[str, dict]) -> dict:
    """What each exact part gains, on both waves."""
    return {waves: {variant: {f: summaries[k][f]
                              for f in ("attenuation_db", "rms_closed", "stable")}
                    for variant, k in pairs}
            for waves, pairs in EXACT_MODEL_CASES.items()}


def _irregular_waves(mc: MonteCarloResult, max_abs_z: float) -> dict:
    """The Monte Carlo's table and statistics (realizations that did not diverge)."""
    table = []
    for r in mc.runs:
        s = _summary(r, max_abs_z)
        table.append({"run": int(r["run"]), "seed": int(r["seed"]),
                      **{f: s[f] for f in ("rms_open", "rms_closed", "attenuation_db",
                                           "growth_ratio", "growth_ratio_open", "stable",
                                           "stable_relative")}})
    ok = [r for r in table if r["attenuation_db"] is not None]
    att = np.array([r["attenuation_db"] for r in ok], dtype=float)
    ro = np.array([r["rms_open"] for r in ok], dtype=float)
    rc = np.array([r["rms_closed"] for r in ok], dtype=float)
    return {
        "runs": len(table), "requested": mc.n_requested,
        "failed": [f.to_dict() for f in mc.failures],
        "stable_runs": int(sum(r["stable"] for r in table)),
        "stable_runs_relative": int(sum(r["stable_relative"] for r in table)),
        "rms_open_mean": float(ro.mean()) if ok else None,
        "rms_closed_mean": float(rc.mean()) if ok else None,
        "attenuation_db_min": float(att.min()) if ok else None,
        "attenuation_db_mean": float(att.mean()) if ok else None,
        "attenuation_db_max": float(att.max()) if ok else None,
        "attenuation_db_std": float(att.std(ddof=1)) if att.size > 1 else None,
        "table": table,
    }


def _robustness(summaries: Mapping[str, dict], keys: Sequence[str]) -> list[dict]:
    """The robustness rows (the offset against the nominal case's)."""
    off0 = summaries["seed_compensation"]["offset"]
    rows = []
    for k in keys:
        s = summaries[k]
        rows.append({
            "case": k, "attenuation_db": s["attenuation_db"], "stable": s["stable"],
            "rms_closed": s["rms_closed"], "offset": s["offset"],
            "offset_change": (None if s["offset"] is None or off0 is None
                              else s["offset"] - off0),
            "max_abs_z": s["max_abs_z"], "growth_ratio": s["growth_ratio"],
            "growth_ratio_open": s["growth_ratio_open"],
            "stable_relative": s["stable_relative"]})
    return rows


def _predicted(case: Case) -> float:
    """H2 prediction of a case's RMS: noise only for the deterministic report's waves,
    wave model and noise for a sea."""
    sea = case.scenario.waves.kind != "report"
    return float(predicted_rms(case.design.compensator, process=sea)["norm"])


def _limit(cases: Mapping[str, Case], summaries: Mapping[str, dict],
           irregular: Mapping) -> dict:
    """The H2 predictions beside the achieved RMS."""
    limit = {}
    for k in PREDICTED_CASES:
        if k == "irregular_waves":
            rc = np.array([r["rms_closed"] for r in irregular["table"]
                           if r["attenuation_db"] is not None], dtype=float)
            limit[k] = {"rms_predicted": _predicted(cases["jonswap_compensation"]),
                        "rms_achieved": float(np.sqrt(np.mean(rc**2))) if rc.size else None}
        else:
            limit[k] = {"rms_predicted": _predicted(cases[k]),
                        "rms_achieved": summaries[k]["rms_closed"]}
    return limit


def _mpc(summaries: Mapping[str, dict], limits: Sequence[float]) -> dict:
    """MPC against the clipped linear design at each torque limit."""
    mpc = [summaries[f"mpc {lim:g}"] for lim in limits]
    lin = [summaries[f"clipped {lim:g}"] for lim in limits]
    med = [r.get("solve_ms_median") for r in mpc]
    p99 = [r.get("solve_ms_p99") for r in mpc]
    out: dict = {"limits_M": [float(v) for v in limits]}
    for f in ("attenuation_db", "stable", "saturated_fraction", "peak_M"):
        out[f"{f}_mpc"] = [r[f] for r in mpc]
        out[f"{f}_linear"] = [r[f] for r in lin]
    out.update(failures=[r.get("mpc_failures") for r in mpc], solve_ms_median_per_limit=med,
               solve_ms_p99_per_limit=p99, solve_ms_median=_nanmax(med),
               solve_ms_p99=_nanmax(p99))
    return out


def _level(level: str | HeadlineLevel) -> HeadlineLevel:
    if isinstance(level, str):
        if level not in LEVELS:
            raise ValueError(f"level must be one of {', '.join(LEVELS)} or a HeadlineLevel, "
                             f"got {level!r}")
        level = LEVELS[level]
    if not isinstance(level, HeadlineLevel):
        raise TypeError(f"level must be a str or HeadlineLevel, got {type(level).__name__}")
    return level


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
        50 realizations, 4 torque limits: the headline) or a
        :class:`HeadlineLevel`.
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
    level = _level(level)
    params = CraneParams() if params is None else params
    t_start = time.perf_counter()
    head = {"level": level.name, "duration": level.duration,
            "window": [level.duration / 2, level.duration]}
    bad = trim_check(params)
    if bad is not None:
        return {**head, "trim_infeasible": bad, "wall_time_s": time.perf_counter() - t_start}, {}
    mc_seeds = spawn_seeds(level.seed, level.realizations)
    cases = headline_cases(params, duration=level.duration, seed=level.seed,
                           jonswap_seed=mc_seeds[0], mpc_limits=level.mpc_limits)
    runs, mc, robust = _run_cases(cases, level, executor, progress)
    control = {**_control(cases, runs, mc, level), **robust}
    control = {**head, **control, "wall_time_s": time.perf_counter() - t_start}
    series = {k: runs[k]["series"] for k, c in cases.items()
              if keep_series and c.group == "headline" and runs[k].get("series") is not None}
    exact, js = cases["seed_compensation"].design, cases["jonswap_compensation"].design
    loops = {"report_waves": feedback_loop(exact.lin, exact.linear, name="report waves"),
             "jonswap": feedback_loop(js.lin, js.linear, name="jonswap")}
    control["loop_flags"] = {k: [f.as_dict() for f in loop.flags()]
                             for k, loop in loops.items()}
    return _clean(control), {"series": series, "loops": loops}


def _control(cases: Mapping[str, Case], runs: Mapping[str, dict], mc: MonteCarloResult,
             level: HeadlineLevel) -> dict:
    """``results["control"]`` less its head and wall time."""
    summaries = _summaries(cases, runs)
    control: dict = {k: {f: summaries[k].get(f) for f in CASE_FIELDS}
                     for k, c in cases.items() if c.group == "headline"}
    control["exact_model"] = _exact_model(summaries)
    js = cases["jonswap_compensation"]
    z_js = summaries["jonswap_compensation"]["max_abs_z"]
    control["irregular_waves"] = _irregular_waves(mc, z_js)
    control["robustness"] = _robustness(
        summaries, [k for k, c in cases.items() if c.group == "robustness"])
    control["limit"] = _limit(cases, summaries, control["irregular_waves"])
    control["mpc"] = _mpc(summaries, level.mpc_limits)
    control["seeds"] = {"root": int(level.seed), "report_waves": int(level.seed),
                        "jonswap": int(js.seed), "irregular_waves": [int(s) for s in mc.seeds]}
    # one sample more than the design models
    control["jonswap_delay_max_abs_z"] = max_abs_z(js.design, js.scenario,
                                                   js.scenario.loop_delay + 1, 0.0)
    control["design"] = {"Ts": TS, "report_waves": report_design(),
                         "jonswap": {**RECOMMENDED["jonswap"], **robust_design("jonswap")},
                         "jonswap_delay": js.scenario.loop_delay,
                         "mpc_tolerance": TOLERANCE_MPC, "mpc_horizon": MPC_HORIZON}
    return control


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
