"""Benchmark: MPC in the sampled-data loop on the 9-coordinate crane.

Run: ``python benchmarks/mpc_loop.py [--duration 600] [--limit 5e7]``. In this one
process: the headline's MPC (horizon 20, OSQP, the compensator's wave estimator; report's
waves, |M| <= limit) and, as the baseline, the clipped linear design of the same weights,
each in a closed-loop run of ``duration`` seconds on the DependentModel
(:func:`crane_lti.validation.runner.run_closed_loop`, which also runs the open loop).
Prints the MPC solve time per step (median, p99) and the wall time of each run and
their ratio. Last line: a JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

from crane_lti import CraneParams
from crane_lti.cases.compensation_cases import (
    clipped_design,
    headline_design,
    headline_scenario,
    mpc_design,
)
from crane_lti.validation.runner import RunSpec, run_closed_loop


def main(argv=None) -> dict:
    """Time one MPC run and one clipped-linear run.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="run length [s]")
    ap.add_argument("--limit", type=float, default=5e7, help="torque limit |M| [N m]")
    args = ap.parse_args(argv)
    par = mpc_design()
    sc = headline_scenario(CraneParams(), waves="report", duration=args.duration,
                           parameters=par, recipe="mpc", limit_M=args.limit)
    d_mpc, d_lin = headline_design(sc), clipped_design(sc)
    warm = headline_scenario(CraneParams(), waves="report", duration=2.0, parameters=par,
                             recipe="mpc", limit_M=args.limit)
    run_closed_loop(RunSpec(warm, controller=d_mpc.doc), 1)  # compile outside the timing
    t0 = time.perf_counter()
    r_lin = run_closed_loop(RunSpec(sc, controller=d_lin.doc), 1)
    wall_lin = time.perf_counter() - t0
    t0 = time.perf_counter()
    r_mpc = run_closed_loop(RunSpec(sc, controller=d_mpc.doc), 1)
    wall_mpc = time.perf_counter() - t0
    out = {"duration_s": args.duration, "limit_M": args.limit,
           "solve_ms_median": r_mpc["solve_ms_median"], "solve_ms_p99": r_mpc["solve_ms_p99"],
           "wall_mpc_s": wall_mpc, "wall_clipped_linear_s": wall_lin,
           "ratio_mpc_over_linear": wall_mpc / wall_lin,
           "attenuation_db_mpc": r_mpc["attenuation_db"],
           "attenuation_db_linear": r_lin["attenuation_db"]}
    print(f"MPC solve per step: median {out['solve_ms_median']:.3f} ms, p99 "
          f"{out['solve_ms_p99']:.3f} ms")
    print(f"{args.duration:g} s closed loop (+ open loop): MPC {wall_mpc:.1f} s, clipped linear "
          f"{wall_lin:.1f} s, ratio {out['ratio_mpc_over_linear']:.2f}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
