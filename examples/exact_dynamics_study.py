"""Where the load-point residual in an irregular sea comes from, and what cancels it.

The JONSWAP compensator of the headline (order-4 shaping filter, tolerance 0.01 m, the
exact load point ``P(q_hat)`` in the feedback) is run on the 9-coordinate crane with
and without the dynamics correction (``exact_dynamics``), with and without sensor
noise, for several significant wave heights. Without noise the residual of the
exact-output design grows as Hs^2 (second-order dynamics, not the linear loop); the
correction removes most of it, and with noise the loop is then noise-limited.

It also sweeps the design's load-point tolerance at Hs 2 m (with noise and the
correction): the JONSWAP design's 0.01 m against the delay-robust 0.5 m of the report's
waves design.

    python examples/exact_dynamics_study.py                  # Hs 0.5 1 2, 600 s
    python examples/exact_dynamics_study.py --hs 2 --duration 120 --tolerances 0.01
"""

from __future__ import annotations

import argparse

from crane_lti.cases.compensation_cases import POSE, SEA, TS, jonswap_design
from crane_lti.validation.runner import RunSpec, run_closed_loop
from crane_lti.validation.scenario_file import parse_scenario


def scenario(Hs: float, duration: float, dynamics: bool, noise: bool = True,
             tolerance: float | None = None):
    """The headline JONSWAP case at significant wave height ``Hs`` [m].

    Without ``noise`` the sensors are exact; the design keeps the headline noise (a
    sensor without noise falls back to it in the recipe).
    """
    sea = {**SEA, "Hs": float(Hs)}
    tol = {} if tolerance is None else {"tolerance": float(tolerance)}
    par = {**jonswap_design(dynamics=dynamics, **tol), "Hs": float(Hs)}
    sensors = {} if noise else {"sensors": {"sigma": 0.0}}
    return parse_scenario({**sensors,
        "name": "exact_dynamics_study", "duration": float(duration),
        "window": [duration / 2, duration], "plant": {"model": "dependent"},
        "operating_point": dict(POSE),
        "controller": {"recipe": "compensator", "Ts": TS, "parameters": par},
        "waves": {"kind": "jonswap", **sea}, "actuators": {"limits": [2e8, 3e7]},
    })


def study(hs=(0.5, 1.0, 2.0), duration: float = 600.0, seed: int = 1) -> list[dict]:
    """Rows ``{Hs, noise, dynamics, rms_open, rms_closed, attenuation_db}`` [m, dB]."""
    rows = []
    for Hs in hs:
        for noise in (False, True):
            for dynamics in (False, True):
                r = run_closed_loop(RunSpec(scenario(Hs, duration, dynamics, noise)), seed)
                rows.append({"Hs": Hs, "noise": noise, "dynamics": dynamics,
                             "rms_open": r["rms_open"], "rms_closed": r["rms_ref"],
                             "attenuation_db": r["attenuation_db"]})
    return rows


def tolerance_sweep(tolerances=(0.01, 0.1, 0.5), duration: float = 600.0,
                    seed: int = 1) -> list[dict]:
    """Rows ``{tolerance, rms_open, rms_closed, attenuation_db}`` at Hs 2 m, with noise."""
    rows = []
    for tol in tolerances:
        r = run_closed_loop(RunSpec(scenario(SEA["Hs"], duration, True, True, tol)), seed)
        rows.append({"tolerance": tol, "rms_open": r["rms_open"], "rms_closed": r["rms_ref"],
                     "attenuation_db": r["attenuation_db"]})
    return rows


def main(argv=None) -> list[dict]:
    """Run the study and the sweep, print their tables; returns the rows of both."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hs", type=float, nargs="+", default=[0.5, 1.0, 2.0],
                    help="significant wave heights [m]")
    ap.add_argument("--duration", type=float, default=600.0,
                    help="run length [s]; metrics over its second half")
    ap.add_argument("--seed", type=int, default=1, help="seed of the sea and the noise")
    ap.add_argument("--tolerances", type=float, nargs="*", default=[0.01, 0.1, 0.5],
                    help="load-point tolerances of the sweep [m] (none: no sweep)")
    args = ap.parse_args(argv)
    rows = study(tuple(args.hs), args.duration, args.seed)
    print("| Hs [m] | sensor noise | exact dynamics | RMS open [m] | RMS closed [mm] | "
          "attenuation [dB] |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['Hs']:g} | {'yes' if r['noise'] else 'no'} | "
              f"{'yes' if r['dynamics'] else 'no'} | {r['rms_open']:.3f} | "
              f"{1e3 * r['rms_closed']:.2f} | {r['attenuation_db']:.1f} |")
    sweep = tolerance_sweep(tuple(args.tolerances), args.duration, args.seed)
    if sweep:
        print()
        print(f"| tolerance [m] (Hs {SEA['Hs']:g} m, noise, exact dynamics) | RMS closed [mm] | "
              "attenuation [dB] |")
        print("|---|---|---|")
        for r in sweep:
            print(f"| {r['tolerance']:g} | {1e3 * r['rms_closed']:.2f} | "
                  f"{r['attenuation_db']:.1f} |")
    return rows + sweep


if __name__ == "__main__":
    main()
