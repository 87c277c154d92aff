"""Runs per second of an operability study on 1 and 2 workers, and its physical sanity.

The example study (``scenarios/operability_example.toml``: 3 poses x 5 Hs x 5 Tp x 2
headings x 2 realizations = 300 runs of 300 s, the recommended compensator, both loops
per run: closed and held-trim open) is run by :func:`run_operability` from a cold
start into a fresh folder on a process pool of 1 and of 2 workers; the wall time covers
everything a user waits for (designs, pool start, runs, records, tables; figures off).

* ``runs_per_s_N`` = runs / wall time on N workers;
* ``parallel_efficiency`` = ``runs_per_s_2 / (2 runs_per_s_1)``;
* ``overhead_fraction`` (2 workers) = 1 - (sum of the runs' own wall times) / (2 x wall
  time): the share of the workers' time not spent inside a run (designs, pool start,
  shipping, records, the tail of the last runs, a CPU shared with other work).

Then, from the 2-worker table (no new runs): the worst RMS |P - P_ref| per Hs at each Tp
(mean over poses, headings and realizations, divided by Hs: constant if proportional),
and the operability of each pose as ``rms_P_max`` tightens. The two tables (1 and 2
workers) are checked equal (wall time aside). The last line printed is one JSON object.

Run: ``python benchmarks/operability.py [--quick]`` (``--quick``: 60 s runs, 1
realization: 150 runs).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("CRANE_LTI_QUIET", "1")

import numpy as np  # noqa: E402

from crane_lti.validation.operability import run_operability, study_records  # noqa: E402
from crane_lti.validation.operability_results import (  # noqa: E402
    pose_operability,
    study_table,
)
from crane_lti.validation.study_file import Criterion, load_study  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "scenarios" / "operability_example.toml"
LIMITS = (0.02, 0.015, 0.01, 0.0075, 0.005)  # m, rms_P_max swept


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the pool's workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def measure(study, workers: int) -> tuple[float, float, list[dict]]:
    """Wall time and CPU time of the study on ``workers`` workers, and its table."""
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), _cpu()
        run_operability(study, tmp, workers=workers, progress=False, figures=False)
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        return wall, cpu, study_table(study, study_records(study, tmp))


def same(a: list[dict], b: list[dict]) -> bool:
    """Equal tables, wall time aside (numbers to rtol 1e-9)."""
    def close(x, y):
        if isinstance(x, float) and isinstance(y, float):
            return math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-15)
        return x == y
    return len(a) == len(b) and all(close(ra[k], rb[k]) for ra, rb in zip(a, b, strict=True)
                                    for k in ra if k != "wall_s")


def sanity(study, rows: list[dict]) -> dict:
    """RMS per Hs at each Tp (mean over the rest) and operability versus rms_P_max."""
    rms = np.full(study.shape, np.nan)
    for r in rows:
        if r["rms_closed"] is not None:
            rms[np.unravel_index(r["index"], study.shape)] = r["rms_closed"]
    mean = np.nanmean(rms, axis=(0, 3, 4))  # (Hs, Tp)
    by_tp = {f"{tp:g}": [float(v) for v in mean[:, j]] for j, tp in enumerate(study.Tp)}
    ops = {}
    for lim in LIMITS:
        s = replace(study, criterion=replace(study.criterion, rms_P_max=lim))
        ops[f"{lim:g}"] = [round(p["operability_percent"], 2)
                           for p in pose_operability(s, study_table(s, {
                               r["index"]: _record(r) for r in rows}))]
    return {"rms_by_Tp": by_tp, "operability_by_rms_P_max": ops}


def _record(row: dict) -> dict:
    ident = {k: row[k] for k in ("th2", "s", "mL", "Hs", "Tp", "gamma", "heading", "seed")}
    return {"index": row["index"], "identity": ident, "error": row["error"], "result": row}


def main() -> None:
    """Measure and print the rates, the efficiency and the sanity numbers."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="60 s runs, 1 realization")
    a = ap.parse_args()
    study = load_study(EXAMPLE)
    if a.quick:
        sc = {**study.scenario, "duration": 60.0}
        study = replace(study, scenario=sc, seeds=1)
    assert isinstance(study.criterion, Criterion)
    n = study.n_runs
    w1, c1, t1 = measure(study, 1)
    w2, c2, t2 = measure(study, 2)
    busy = sum(r["wall_s"] or 0.0 for r in t2)
    r1, r2 = n / w1, n / w2
    out = {"runs": n, "wall_s": w2, "runs_per_s_1": r1, "runs_per_s_2": r2,
           "parallel_efficiency": r2 / (2 * r1), "overhead_fraction": 1 - busy / (2 * w2)}
    print(f"{n} runs of {study.scenario.get('duration', 600.0):g} s; "
          f"1 worker: {w1:.1f} s ({r1:.2f} runs/s); 2 workers: {w2:.1f} s ({r2:.2f} runs/s); "
          f"efficiency {out['parallel_efficiency']:.2f}; overhead {out['overhead_fraction']:.2f}; "
          f"failed {sum(bool(r['error']) for r in t2)}; tables equal: {same(t1, t2)}")
    print(f"CPU seconds used: {c1:.1f} on 1 worker, {c2:.1f} on 2; share of the cores "
          f"obtained: {c1 / w1:.2f} of 1, {c2 / w2:.2f} of 2 (the rest went to other "
          f"processes); load average {os.getloadavg()[0]:.1f}")
    print(json.dumps({"sanity": sanity(study, t2), "criterion": study.criterion.as_dict(),
                      "cpus": os.cpu_count(), "cpu_s_1": c1, "cpu_s_2": c2}))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
