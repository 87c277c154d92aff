"""The pose-scheduled compensator at frozen poses, and the maneuver of ``reproduce``.

Printed, one line each:

* at frozen poses between grid poses (grid th2 spacing 0.3, 0.15, 0.1 rad; s 22, 24 m),
  the nominal linear attenuation of the scheduled controller (weights frozen) minus
  that of the recipe designed at the pose, for the two blends (``matrices``,
  ``outputs``): :func:`crane_lti.validation.workspace.nominal_attenuation_db` on the
  default workspace design (reduced crane, 10 Hz, one sample of delay, JONSWAP Hs 2 m);
* a short luff on the reduced crane (th2 0.3 -> 0.4 rad, s 22 -> 23 m in 30 s, JONSWAP
  Hs 2 m, 10 Hz, one sample of delay, noise, seed 7) by each blend: tracking and
  after-arrival numbers;
* the maneuver of scenarios/maneuver_luff.toml (the reproduce one) on the first seed
  spawned from its root seed 2024 (reproduce's run, and crane-lti validate's), on the
  seeds 2024 and 1 themselves, and ending at s = 22 m on seed 2024: its metrics, the
  RMS tracking error over 30 s segments of the move, the static design at the final
  pose on the same seed, wall times.

The last line is a JSON object. ``python benchmarks/scheduled_maneuver.py``.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from crane_lti.controllers.scheduled import ScheduledController
from crane_lti.simulation.maneuver import Maneuver
from crane_lti.validation.maneuver_run import run_maneuver, static_counterpart
from crane_lti.validation.montecarlo import spawn_seeds
from crane_lti.validation.runner import RunSpec, design_controller, run_closed_loop
from crane_lti.validation.scenario_file import load_scenario, parse_scenario
from crane_lti.validation.scheduling import pose_reference, scheduled_controller
from crane_lti.validation.workspace import WORKSPACE_SCENARIO, nominal_attenuation_db

POSES = ((0.35, 23.0), (0.45, 23.0), (0.55, 23.0), (0.375, 22.5), (0.525, 23.5))
GRIDS = ((0.3, 0.6), (0.3, 0.45, 0.6), (0.3, 0.4, 0.5, 0.6))


def frozen() -> list[dict]:
    """The attenuation at frozen poses, against a design at each pose [dB]."""
    sc = parse_scenario(WORKSPACE_SCENARIO)
    rows = []
    for th2 in GRIDS:
        designs = scheduled_controller(sc, th2, (22.0, 24.0)).designs
        for pose in POSES:
            p = replace(sc, operating_point={"th2": pose[0], "s": pose[1]})
            own, _ = nominal_attenuation_db(p, design_controller(p)[0])
            row = {"spacing": round(th2[1] - th2[0], 3), "pose": pose, "own_db": own}
            for blend in ("matrices", "outputs"):
                ctrl = ScheduledController(th2, (22.0, 24.0), designs, pose_reference(p),
                                           blend=blend)
                att, rho = nominal_attenuation_db(p, ctrl)
                row[blend], row[f"{blend}_rho"] = att - own, rho
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


def _segments(run: dict) -> dict:
    """RMS tracking error [m] over 30 s segments of the move (from the run's series)."""
    S = run.pop("series")
    e = np.linalg.norm(S["P"] - S["P_ref"], axis=1)
    out = {}
    for a in (60.0, 90.0, 120.0):
        sel = (S["t"] >= a) & (S["t"] < a + 30.0)
        out[f"{a:g}-{a + 30:g}"] = float(np.sqrt(np.mean(e[sel] ** 2)))
    return out


def maneuver(seed: int, final_s: float = 24.0) -> dict:
    """The reproduce maneuver (or its end at another s) and its static counterpart."""
    path = Path(__file__).resolve().parents[1] / "scenarios" / "maneuver_luff.toml"
    sc = load_scenario(path)
    if final_s != 24.0:
        W = sc.maneuver.waypoints.copy()
        W[-1, 2] = final_s
        sc = replace(sc, maneuver=Maneuver(W, sc.maneuver.profile, sc.operating_point))
    tic = time.perf_counter()
    run = run_maneuver(RunSpec(sc, None, series_seed=seed), seed)
    wall = time.perf_counter() - tic
    static = run_closed_loop(RunSpec(static_counterpart(sc)), seed)
    row = {"seed": seed, "final_s": final_s, "wall_s": wall,
           "rms_track_segments_m": _segments(run), **{k: run[k] for k in (
        "rms_track_m", "max_track_m", "rms_after_m", "settling_time_s",
        "attenuation_after_db", "peak_M", "peak_F", "saturated_fraction", "stable")},
        "attenuation_static_db": static["attenuation_db"],
        "static_saturated_fraction": static["saturated_fraction"],
        "static_stable": static["stable"]}
    print(json.dumps(row), flush=True)
    return row


#: A short luff on the reduced crane (the scenario of tests/test_maneuver_run.py).
SHORT_LUFF = {
    "name": "short_luff", "duration": 80.0, "plant": {"model": "reduced"},
    "operating_point": {"th2": 0.3, "s": 22.0},
    "controller": {"recipe": "compensator", "Ts": 0.1, "delay": 1},
    "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0},
    "maneuver": {"waypoints": [[5.0, 0.3, 22.0], [35.0, 0.4, 23.0]]},
}


def blends_in_a_maneuver(seed: int = 7) -> list[dict]:
    """The short luff by each blend (same grid, sea and noise)."""
    rows = []
    for blend in ("matrices", "outputs"):
        data = {**SHORT_LUFF, "controller": {**SHORT_LUFF["controller"],
                                             "parameters": {"blend": blend}}}
        run = run_maneuver(RunSpec(parse_scenario(data)), seed)
        row = {"blend": blend, "seed": seed, **{k: run[k] for k in (
            "rms_track_m", "max_track_m", "rms_after_m", "attenuation_after_db")}}
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def main() -> dict:
    first = int(spawn_seeds(2024, 1)[0])  # reproduce's and crane-lti validate's run
    out = {"frozen": frozen(), "blends": blends_in_a_maneuver(),
           "maneuver": [maneuver(first), maneuver(2024), maneuver(1),
                        maneuver(2024, final_s=22.0)]}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
