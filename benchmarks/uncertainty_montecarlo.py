"""Runs per second of the uncertainty Monte Carlo on 1 and 2 workers.

The recommended JONSWAP design over ``Uncertainty.default()`` (every run draws its
plant, lag and sea; the design knows the drawn sea and is redesigned in the worker),
one sample of loop delay, the dependent-coordinate model, ``DURATION`` s per run (both
loops: closed and held-trim open). Measured in one process, the same runs (same seeds)
on a :class:`~crane_lti.validation.WorkerPool` of 1 and of 2 workers, after each pool
has run one warm-up run (the cold start is paid once per worker); the ratio is
``runs/s (2 workers) / runs/s (1 worker)``. The last line printed is one JSON object.

Measured (2026-12-24, the 2-core development machine, 8 runs of 600 s): 0.84 runs/s on
1 worker, 1.46 on 2 (ratio 1.73); the redesign per run is a small part (with the sea
fixed in the design: 0.81 and 1.30 runs/s in another run of the same machine).

Run: ``python benchmarks/uncertainty_montecarlo.py [--runs N] [--duration S]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("CRANE_LTI_QUIET", "1")

from crane_lti.cases.compensation_cases import robust_design  # noqa: E402
from crane_lti.cases.robust_study import robust_scenario  # noqa: E402
from crane_lti.validation import WorkerPool, run_monte_carlo  # noqa: E402
from crane_lti.validation.runner import RunSpec, run_closed_loop, with_duration  # noqa: E402


def rate(spec: RunSpec, runs: int, workers: int) -> tuple[float, int]:
    """Runs per second on a pool of ``workers`` (after one warm-up run per worker)."""
    with WorkerPool(workers) as pool:
        run_monte_carlo(run_closed_loop, RunSpec(with_duration(spec.scenario, 10.0)),
                        workers, 99, executor=pool, progress=False)
        t0 = time.perf_counter()
        mc = run_monte_carlo(run_closed_loop, spec, runs, 7, executor=pool, progress=False)
        wall = time.perf_counter() - t0
    return mc.n_completed / wall, mc.n_failed


def main() -> None:
    """Measure and print the rates and their ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--duration", type=float, default=600.0)
    a = ap.parse_args()
    sc = robust_scenario("jonswap", robust_design("jonswap"), duration=a.duration)
    spec = RunSpec(sc)
    r1, f1 = rate(spec, a.runs, 1)
    r2, f2 = rate(spec, a.runs, 2)
    print(f"1 worker : {r1:.3f} runs/s ({a.duration:g} s runs, {a.runs} runs, {f1} failed)")
    print(f"2 workers: {r2:.3f} runs/s ({f2} failed); ratio {r2 / r1:.2f}")
    print(json.dumps({"runs": a.runs, "duration": a.duration, "runs_per_s_1": r1,
                      "runs_per_s_2": r2, "ratio_2_over_1": r2 / r1, "cpus": os.cpu_count()}))


if __name__ == "__main__":
    main()
