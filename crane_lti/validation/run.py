"""``crane-lti validate``: run a scenario's Monte Carlo and write results.json and figures.

:func:`validate` designs the scenario's controller once (in this process), hands it to
the runs as a controller dictionary, runs :func:`~crane_lti.validation.runner.run_closed_loop`
for the scenario's seeds on its executor (a :class:`~crane_lti.validation.WorkerPool` or
a dask cluster; each run isolated; tqdm counts finished runs) and writes, into the output
folder,

* ``results.json``: the scenario echo, units, the controller (kind, recipe, states),
  the operating point, the seeds, the per-run table, the runs that failed and the
  aggregate (:meth:`~crane_lti.validation.MonteCarloResult.to_dict`);
* ``runs.jsonl``: one JSON line per run as it finishes (what a killed run leaves);
* ``summary.md``: the summary to hand on (:mod:`crane_lti.validation.summary`), with
  the linear loop's margins, poles and flags (:mod:`crane_lti.validation.loop_report`);
* ``load_point.png``, ``inputs.png``, ``waves.png``: the first run's time series.

Each file is written atomically (:mod:`crane_lti.outputs`), and the folder is locked for
the run (:class:`~crane_lti.outputs.OutputLock`): a second run into it is refused.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from crane_lti.checks import as_int
from crane_lti.controllers.files import controller_to_dict
from crane_lti.errors import HullModelValidityWarning, ScenarioError
from crane_lti.models.geometry import INPUTS
from crane_lti.outputs import OutputLock, atomic_write_json
from crane_lti.plotting.maneuver import maneuver_figure
from crane_lti.plotting.validation import validation_figures
from crane_lti.validation.loop_report import loop_report
from crane_lti.validation.maneuver_metrics import AFTER_DELAY_S
from crane_lti.validation.maneuver_run import maneuver_grid_of, run_maneuver
from crane_lti.validation.maneuver_summary import summarize_maneuver
from crane_lti.validation.montecarlo import open_executor, run_monte_carlo, spawn_seeds
from crane_lti.validation.runner import (
    RunSpec,
    design_controller,
    design_follows_draw,
    design_operating_point,
    operating_point,
    run_closed_loop,
    with_duration,
)
from crane_lti.validation.scenario_file import Scenario, load_scenario
from crane_lti.validation.summary import write_summary

__all__ = ["UNITS", "validate"]

#: Units of the per-run columns of results.json.
UNITS = {
    "rms_ref": "m", "peak_ref": "m", "rms_mean": "m", "peak_mean": "m", "rms_open": "m",
    "peak_open": "m", "attenuation_db": "dB", "peak_M": "N m", "peak_F": "N",
    "saturated_fraction": "1", "max_h": "m", "growth_ratio": "1", "stable": "bool",
    "n_samples": "1", "stroke_fraction": "1", "rate_limited_fraction": "1", "time": "s",
    "operating_point.th2": "rad", "operating_point.s": "m", "mpc_failures": "1",
    "rms_closed": "m", "rms_residual": "m", "rms_rigid": "m", "attenuation_residual_db": "dB",
    "growth_ratio_open": "1", "growth_ratio_rigid": "1", "loop_rho": "1", "P_ref": "m",
    "P_plant": "m", "delay": "samples", "design_delay": "samples", "saturation_lock": "bool",
    "open_loop_unstable": "bool", "draw.params": "SI (CraneParams units)", "draw.lag": "s",
    "draw.sea": "m, s, 1, rad",
}
#: Units of a maneuver run's columns (besides :data:`UNITS`).
MANEUVER_UNITS = {
    "rms_track_m": "m", "max_track_m": "m", "rms_after_m": "m", "settling_time_s": "s",
    "attenuation_after_db": "dB", "window_after": "s", "grid.th2": "rad", "grid.s": "m",
}


def _plain(obj):
    """JSON-ready copy: arrays to lists, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return None
        return 0.0 if obj == 0.0 else obj
    return obj


def _wave_warnings(sc: Scenario, seed: int) -> list[str]:
    """The hull-model validity warning of the first run's sea, if any (the runs warn in
    their workers; this puts it in results.json and summary.md)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HullModelValidityWarning)
        sc.waves.build(sc.params, seed=seed if sc.waves.kind == "jonswap" else None)
    return [f"waves: {w.message}" for w in caught
            if issubclass(w.category, HullModelValidityWarning)]


def _loop_sections(sc: Scenario, ctrl, lin, seed: int) -> dict:
    """``loop`` (margins, poles, flags: :func:`loop_report`), ``flags`` and ``warnings``."""
    loop = loop_report(sc, ctrl, lin)
    waves = _wave_warnings(sc, seed)
    if loop is None:
        return {"loop": None, "flags": [],
                "warnings": [f"no linear loop analysis for a {type(ctrl).__name__} "
                             "(margins and poles are for linear controllers)", *waves]}
    return {"loop": loop, "flags": loop["flags"], "warnings": waves}


def validate(
    scenario: Scenario | str | Path,
    out: str | Path,
    *,
    runs: int | None = None,
    workers: int | None = None,
    duration: float | None = None,
    figures: bool = True,
    progress: bool = True,
) -> dict:
    """Run a scenario and write ``results.json`` (and figures) into ``out``.

    Parameters
    ----------
    scenario : Scenario, str or pathlib.Path
        A checked scenario or a TOML file.
    out : str or pathlib.Path
        Output folder (created if needed; the CLI checks it first). It is locked for the
        run (:class:`~crane_lti.outputs.OutputLock`): a second run into it is refused.
    runs : int, optional
        Number of runs (default the scenario's).
    workers : int, optional
        Workers of the executor (default the scenario's).
    duration : float, optional
        Length of each run [s] (default the scenario's; the window becomes its second half).
    figures : bool, optional
        Write the figures of the first run (default True).
    progress : bool, optional
        Show the tqdm bar (default True).

    Returns
    -------
    dict
        What results.json holds.

    Raises
    ------
    OutputLockedError
        If another run holds ``out`` (one line naming it); nothing is computed.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if runs is not None:
        sc = replace(sc, runs=as_int(runs, "runs", low=1))
    if duration is not None:
        sc = with_duration(sc, duration)
    n_workers = sc.executor.workers if workers is None else as_int(workers, "workers", low=1)
    with OutputLock(out, "crane-lti validate"):
        return _validate(sc, Path(out), n_workers, figures, progress)


def _validate(sc: Scenario, out: Path, n_workers: int, figures: bool, progress: bool) -> dict:
    """The body of :func:`validate`, in the locked folder ``out``."""
    if sc.maneuver is not None:
        return _validate_maneuver(sc, out, n_workers, figures, progress)
    t_start = time.perf_counter()
    ctrl, lin = design_controller(sc)  # the nominal design (its sea: the scenario's)
    doc = controller_to_dict(ctrl, plant=lin)
    op, target = operating_point(sc), design_operating_point(sc)
    seeds = spawn_seeds(sc.seed, sc.runs)
    # the first run also returns its time series (for the figures); a design that knows
    # each run's drawn sea is made in the run's worker (once per worker and sea)
    spec = RunSpec(sc, None if design_follows_draw(sc) else doc,
                   series_seed=seeds[0] if figures else None)
    n_workers = min(n_workers, sc.runs)
    # every run in a worker process, one worker too (the numbers are the same on any
    # executor): a run that raises, crashes or passes RUN_TIMEOUT_S is recorded in
    # "failures" and the others kept; runs.jsonl gets each run as it finishes
    with open_executor(sc.executor.kind, n_workers, sc.executor.address) as ex:
        mc = run_monte_carlo(run_closed_loop, spec, sc.runs, sc.seed, executor=ex,
                             progress=progress, journal=out / "runs.jsonl")
    series = mc.runs[0].pop("series", None) if mc.runs[0]["run"] == 0 else None
    results = {
        "scenario": sc.to_dict(),
        "units": UNITS,
        "controller": {"kind": doc["kind"], "Ts": doc["Ts"], "measured": doc["measured"],
                       "commands": doc["commands"], "states": len(doc.get("state_names", [])),
                       "recipe": doc.get("recipe"),
                       "load_warnings": list(getattr(ctrl, "load_warnings", ()))},
        "operating_point": {"q": dict(zip(("y1", "th1", "th2", "s"), op.q.tolist(),
                                          strict=True)),
                            "u": dict(zip(INPUTS, op.u.tolist(), strict=True)),
                            "P_ref": target.P_ref.tolist(), "P_plant": op.P_ref.tolist()},
        "executor": {"kind": sc.executor.kind, "workers": n_workers},
        **mc.to_dict(),
        **_loop_sections(sc, ctrl, lin, int(seeds[0])),
        "wall_time_s": time.perf_counter() - t_start,
    }
    if series is not None:

        results["figures"] = [p.name for p in validation_figures(series, out, window=sc.window,
                                                                 name=sc.name)]
    results = _plain(results)
    atomic_write_json(out / "results.json", results)
    write_summary(results, out)
    return results


def _validate_maneuver(sc: Scenario, out: Path, n_workers: int, figures: bool,
                       progress: bool) -> dict:
    """A scenario with a ``[maneuver]``: :func:`run_maneuver` for its seeds (the
    scheduled design is made in each worker, once), results.json with the maneuver (its
    waypoints, profile, bounds) and the scheduling grid, ``maneuver.png`` of the first
    run, summary.md (:func:`~crane_lti.validation.maneuver_summary.summarize_maneuver`)."""
    t_start = time.perf_counter()
    end = sc.maneuver.duration + AFTER_DELAY_S
    if not end < sc.duration:
        raise ScenarioError("duration", f"must be longer than the maneuver's last waypoint "
                            f"and the after-arrival window's {AFTER_DELAY_S:g} s "
                            f"(> {end:g} s), got {sc.duration:g} s")
    th2, s = maneuver_grid_of(sc)
    n_workers = min(n_workers, sc.runs)
    first = spawn_seeds(sc.seed, sc.runs)[0]
    spec = RunSpec(sc, None, series_seed=first if figures else None)
    with open_executor(sc.executor.kind, n_workers, sc.executor.address) as ex:
        mc = run_monte_carlo(run_maneuver, spec, sc.runs, sc.seed, executor=ex,
                             progress=progress, journal=out / "runs.jsonl")
    series = mc.runs[0].pop("series", None) if mc.runs and mc.runs[0]["run"] == 0 else None
    grid = {"th2": th2, "s": s}
    results = {
        "scenario": sc.to_dict(),
        "units": {**UNITS, **MANEUVER_UNITS},
        "controller": {"kind": "ScheduledController", "Ts": sc.controller.Ts,
                       "recipe": sc.controller.recipe,
                       "parameters": dict(sc.controller.parameters), "grid": grid},
        "maneuver": {**sc.maneuver.as_dict(), "grid": grid},
        "executor": {"kind": sc.executor.kind, "workers": n_workers},
        **mc.to_dict(),
        "wall_time_s": time.perf_counter() - t_start,
    }
    if series is not None:
        results["figures"] = [maneuver_figure(series, out, name=sc.name).name]
    results = _plain(results)
    atomic_write_json(out / "results.json", results)
    write_summary(results, out, compose=summarize_maneuver)
    return results
