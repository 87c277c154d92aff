"""The maneuver of ``crane-lti reproduce``: ``results["control"]["maneuver"]`` and its
lines in report.md.

A load transfer on the 9-coordinate crane (:data:`MANEUVER_SCENARIO`): luff th2 0.3 ->
0.6 rad with s 22 -> 24 m between t = 60 s and 150 s (jerk-limited), held to 330 s, in
JONSWAP Hs 2 m, Tp 10 s, at 10 Hz with one sample of loop delay and the sensors' noise,
by the recommended compensator scheduled over the path
(:func:`~crane_lti.validation.maneuver_run.run_maneuver`); and the static design at the
final pose on the same sea seed over the same after-arrival window
(:func:`~crane_lti.validation.maneuver_run.static_counterpart`):
``attenuation_static_db``. The run's seed is the first that ``crane-lti validate
scenarios/maneuver_luff.toml`` spawns from the root seed 2024 (the same numbers).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path

from crane_lti.errors import ScenarioError
from crane_lti.params import CraneParams
from crane_lti.plotting.animation import animate
from crane_lti.plotting.maneuver import plot_maneuver
from crane_lti.report.figures import save_figure
from crane_lti.validation.maneuver_metrics import MANEUVER_METRICS
from crane_lti.validation.maneuver_run import (
    run_maneuver,
    simulate_maneuver,
    static_counterpart,
)
from crane_lti.validation.montecarlo import spawn_seeds
from crane_lti.validation.runner import RunSpec, run_closed_loop
from crane_lti.validation.scenario_file import parse_scenario

__all__ = ["MANEUVER_SCENARIO", "MANEUVER_UNITS", "maneuver_animation", "maneuver_markdown",
           "maneuver_section"]

#: The reproduce maneuver (scenarios/maneuver_luff.toml is the same as a file).
MANEUVER_SCENARIO: dict = {
    "name": "maneuver_luff", "duration": 330.0, "seed": 2024,
    "plant": {"model": "dependent"},
    "operating_point": {"th2": 0.3, "s": 22.0},
    "controller": {"recipe": "compensator", "Ts": 0.1, "delay": 1},
    "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0, "gamma": 3.3, "n_components": 400,
              "sampling": "point"},
    "sensors": {"names": ["y1", "th1", "th2", "s"], "sigma": [0.01, 3e-4, 1e-4, 1e-3]},
    "actuators": {"limits": [2e8, 3e7]},
    "maneuver": {"waypoints": [[60.0, 0.3, 22.0], [150.0, 0.6, 24.0]],
                 "profile": "jerk_limited"},
}
_UNITS = {"waypoints": ["s", "rad", "m"], "rms_track_m": "m", "max_track_m": "m",
          "rms_after_m": "m", "settling_time_s": "s", "attenuation_after_db": "dB",
          "attenuation_static_db": "dB", "peak_M": "N m", "peak_F": "N",
          "saturated_fraction": "1", "stable": "bool", "window_after": "s",
          "grid": {"th2": "rad", "s": "m"}}


#: The section's units in results.json's ``units`` map (``control.maneuver.<key>``).
MANEUVER_UNITS: dict[str, str] = {
    f"control.maneuver.{k}": v for k, v in _UNITS.items() if isinstance(v, str)}
MANEUVER_UNITS.update({"control.maneuver.waypoints": "s, rad, m",
                       "control.maneuver.grid.th2": "rad", "control.maneuver.grid.s": "m"})


def _scenario(params: CraneParams) -> dict:
    """The maneuver with the run's parameter overrides (plant and design)."""
    base = CraneParams().as_dict()
    over = {k: v for k, v in params.as_dict().items() if v != base[k]}
    return {**MANEUVER_SCENARIO, "plant": {**MANEUVER_SCENARIO["plant"], "params": over},
            "design": {"params": over}}


def maneuver_animation(params: CraneParams, out: Path, fps: int = 10,
                       speed: float = 10.0) -> dict:
    """``maneuver.gif``: the reproduce maneuver's run animated with its sea.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    out : Path
        Output folder.
    fps : int, optional
        Frames per second.
    speed : float, optional
        Simulated seconds per second of animation.

    Returns
    -------
    dict
        ``path``, ``fps``, ``speed``, ``wall_time_s``.
    """
    tic = time.perf_counter()
    sc = parse_scenario(_scenario(params))
    res, waves, _ = simulate_maneuver(sc, int(spawn_seeds(sc.seed, 1)[0]))
    animate(res, Path(out) / "maneuver.gif", fps=fps, speed=speed, sea=waves)
    return {"path": "maneuver.gif", "fps": fps, "speed": speed,
            "wall_time_s": time.perf_counter() - tic}


def maneuver_section(params: CraneParams, out: Path | None = None,
                     figures: bool = False, animation: bool = False) -> tuple[dict, list[str]]:
    """``results["control"]["maneuver"]`` and the lines of its section.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    out : Path, optional
        Output folder (the figure goes to ``out/figures/maneuver.png``).
    figures : bool, optional
        Draw the figure (needs ``out``).
    animation : bool, optional
        Also write ``maneuver.gif`` (:func:`maneuver_animation`; needs ``out``).

    Returns
    -------
    dict, list of str
    """
    sc = parse_scenario(_scenario(params))
    draw = figures and out is not None
    seed = int(spawn_seeds(sc.seed, 1)[0])  # the first run of crane-lti validate's
    try:
        run = run_maneuver(RunSpec(sc, None, series_seed=seed if draw else None), seed)
        static = run_closed_loop(RunSpec(static_counterpart(sc)), seed)
    except ScenarioError as exc:  # e.g. a trim along the path beyond a limit (heavy load)
        result = {"waypoints": sc.maneuver.waypoints.tolist(), "not_run": str(exc)}
        return result, maneuver_markdown(result)
    result = {"waypoints": sc.maneuver.waypoints.tolist(),
              **{k: run[k] for k in MANEUVER_METRICS},
              "attenuation_static_db": static["attenuation_db"],
              "profile": sc.maneuver.profile, "grid": run["grid"],
              "window_after": run["window_after"], "loop_rho": run["loop_rho"],
              "seed": seed, "root_seed": sc.seed, "static": {k: static[k] for k in (
                  "rms_ref", "peak_M", "peak_F", "saturated_fraction", "stable",
                  "reference")},
              "units": _UNITS}
    fig = None
    if draw:
        fig = save_figure(plot_maneuver(run.pop("series"), title="maneuver"), out, "maneuver")
    md = maneuver_markdown(result, fig)
    if animation and out is not None:
        result["animation"] = maneuver_animation(params, out)
        md += ["", "Animation of the maneuver with its sea (10 s of simulated time per "
               "second): [maneuver.gif](maneuver.gif)."]
    return result, md


def maneuver_markdown(data: Mapping, figure: str | None = None) -> list[str]:
    """The section's lines from ``results["control"]["maneuver"]``.

    Parameters
    ----------
    data : mapping
        ``results["control"]["maneuver"]``.
    figure : str, optional
        Relative path of the figure.

    Returns
    -------
    list of str
    """
    (t0, a0, s0), (t1, a1, s1) = data["waypoints"][0], data["waypoints"][-1]
    if "not_run" in data:
        return ["## Load-transfer maneuver", "",
                f"Not run with these parameters: {data['not_run']}"]
    st = data["settling_time_s"]
    return [
        "## Load-transfer maneuver", "",
        f"Luff th2 {a0:g} -> {a1:g} rad with s {s0:g} -> {s1:g} m between t = {t0:g} s "
        f"and {t1:g} s ({data['profile']}) on the 9-coordinate crane, JONSWAP Hs 2 m, "
        f"Tp 10 s, 10 Hz, one sample of loop delay, noise; the recommended compensator "
        f"scheduled over th2 {data['grid']['th2']} rad x s {data['grid']['s']} m.", "",
        f"- tracking |P - P_ref(t)| during the move: RMS {1e3 * data['rms_track_m']:.1f} mm, "
        f"max {1e3 * data['max_track_m']:.1f} mm",
        f"- after arrival ({data['window_after'][0]:g}-{data['window_after'][1]:g} s): RMS "
        f"{1e3 * data['rms_after_m']:.1f} mm, attenuation {data['attenuation_after_db']:.1f} "
        f"dB against {data['attenuation_static_db']:.1f} dB of the static design at the "
        f"final pose (same sea); settling "
        + ("never" if st is None else f"{st:.1f} s"),
        f"- peak M {data['peak_M']:.3g} N m, peak F {data['peak_F']:.3g} N, saturated "
        f"{100 * data['saturated_fraction']:.2f} % of the samples; stable: {data['stable']}",
    ] + ([] if figure is None else ["", f"![maneuver]({figure})"])
