"""Robustness of the compensator designs over an uncertainty set (measurement study).

The compensation scenario (:func:`crane_lti.cases.compensation_cases.headline_scenario`:
trim th2 = 0.3 rad, s = 22 m, Ts = 0.1 s, noisy y1, th1, th2, s, |M| <= 2e8 N m,
|F| <= 3e7 N, dependent-coordinate model) with a one-sample loop delay in the plant and
in the design. The design uses the NOMINAL :class:`~crane_lti.CraneParams`; the plant
is drawn (uniform, independent, one seeded numpy Generator per draw):

* kw +-20 %, dw +-30 %, m1 +-5 %, J1 +-10 %, k1 +-10 %, d +-30 %, mL +-20 % (relative);
* a first-order lag on M and F, 0-0.1 s;
* (JONSWAP design) the sea: Hs 1-4 m, Tp 9-13 s, gamma 1-7, heading 0 or pi; the design
  is given the same Hs, Tp, gamma (recipe parameters).

plus the worst single-parameter corners (k1 -+10 %, d -+30 %, mL -+20 %, each with lag
0.1 s; JONSWAP corners at the nominal sea Hs 2, Tp 10, gamma 3.3).

Each option is a set of recipe-parameter overrides of the baseline design
(:func:`jonswap_design` or :func:`report_design`, delay 1 modelled). Reported per
option: draws, stable count (``stable`` and ``saturated_fraction`` < 0.9), mean / min /
p10 of the motion-only attenuation ``20 log10(rms_open / rms_mean)`` [dB], the largest
saturated fraction. Every run is appended to a JSON-lines file (``--out``), so a study
can be resumed or inspected while it runs; exceptions (e.g. a design failing) are
recorded per draw.

Findings (seed 2026, 24 draws + 7 corners, 600 s; a fresh seed 7 set of 16 confirms):
the JONSWAP design gains most from faster input-bias states (``bias_drift`` x5: mean
38.2, min 32.5 dB against 34.0 / 25.4; x10 saturates in long-period seas) with the
order-2 shaping filter (as good as order 4, whose design failed for some seas before the
shaping filter's realization was made exact; measured before that fix); the
report's-waves design from ``drift`` x3, ``tolerance`` 0.01 and input harmonics at 0.2
and 0.4 rad/s (mean 55.0, min 45.1 dB against 49.3 / 2.7: the baseline saturates with
d -30 % and lag 0.1 s). The option ``rec`` of each design is that recommendation; the
option ``A`` designs without the delay (it saturate-locks).

Examples::

    python benchmarks/robust_design_study.py --design jonswap --draws 8 --duration 300
    python benchmarks/robust_design_study.py --design jonswap --draws 16 --duration 600 \\
        --options base tol0.05 --corners
    python benchmarks/robust_design_study.py --design report --draws 8 --duration 300
    python benchmarks/robust_design_study.py --summary out.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

os.environ.setdefault("CRANE_LTI_QUIET", "1")

import numpy as np  # noqa: E402

#: Relative half-ranges of the drawn CraneParams fields.
REL = {"kw": 0.20, "dw": 0.30, "m1": 0.05, "J1": 0.10, "k1": 0.10, "d": 0.30, "mL": 0.20}
#: The worst single-parameter corners (field, relative error), each with lag 0.1 s.
CORNERS = [("k1", -0.10), ("k1", 0.10), ("d", -0.30), ("d", 0.30), ("mL", -0.20),
           ("mL", 0.20)]
LAG_MAX = 0.1
NOISE = {"y1": 0.01, "th1": 3e-4, "th2": 1e-4, "s": 1e-3}


def _noise(f):
    return {k: f * v for k, v in NOISE.items()}


#: Options: name -> recipe-parameter overrides of the baseline design.
OPTIONS_JONSWAP = {
    "base": {},
    "tol0.02": {"tolerance": 0.02},
    "tol0.05": {"tolerance": 0.05},
    "tol0.1": {"tolerance": 0.1},
    "tol0.2": {"tolerance": 0.2},
    "noise3": {"noise": _noise(3)},
    "noise10": {"noise": _noise(10)},
    "drift0.1": {"drift": 1e4},
    "drift10": {"drift": 1e6},
    "bdrift0.1": {"bias_drift": [1e4, 1e3]},
    "bdrift10": {"bias_drift": [1e6, 1e5]},
    "nodyn": {"exact_dynamics": False},
    "noout": {"exact_output": False},
    "linear": {"exact_output": False, "exact_dynamics": False},
    "order2": {"jonswap_order": 2},
    "predictor": {"form": "predictor"},
    # second round
    "tol0.005": {"tolerance": 0.005},
    "bdrift2": {"bias_drift": [2e5, 2e4]},
    "bdrift0.5": {"bias_drift": [5e4, 5e3]},
    "bdrift3": {"bias_drift": [3e5, 3e4]},
    "bdriftM10": {"bias_drift": [1e6, 1e4]},
    "bdriftF10": {"bias_drift": [1e5, 1e5]},
    "inom": {"input_omegas": "2wp"},  # harmonics on M, F at twice the design's peak
    "inom1": {"input_omegas": "wp"},  # ... at the peak
    # third round
    "bdrift5": {"bias_drift": [5e5, 5e4]},
    "bdrift7": {"bias_drift": [7e5, 7e4]},
    "bdrift10_3": {"bias_drift": [1e6, 3e4]},
    "bdrift1_3": {"bias_drift": [1e5, 3e4]},
    "bdrift3_5": {"bias_drift": [3e5, 5e4]},
    "bdrift5_3": {"bias_drift": [5e5, 3e4]},
    # the design's delay differs from the plant's one sample (not a recipe parameter:
    # the controller is designed on the scenario with this delay and run on the plant)
    "A": {"design_delay": 0},  # baseline A: delay not modelled
    # the recommendation of the study: input-bias drift x5, order-2 shaping filter (the
    # order-4 fit fails in the design for some seas, e.g. gamma 6.6, Tp 10.5)
    "rec": {"bias_drift": [5e5, 5e4], "jonswap_order": 2},
}
OPTIONS_REPORT = {
    "base": {},
    "tol0.2": {"tolerance": 0.2},
    "tol1.0": {"tolerance": 1.0},
    "noise3": {"noise": _noise(3)},
    "noise10": {"noise": _noise(10)},
    "nodyn": {"exact_dynamics": False},
    "noout": {"exact_output": False},
    "linear": {"exact_output": False, "exact_dynamics": False},
    "A": {"design_delay": 0},
    **{k: OPTIONS_JONSWAP[k] for k in ("bdrift0.1", "bdrift0.5", "bdrift2", "bdrift3",
                                       "bdrift5", "bdrift10", "drift0.1", "drift10",
                                       "predictor")},
    "omegas3": {"omegas": [0.2, 0.4, 0.6]},
    "inom2": {"input_omegas": [0.2, 0.4]},
    "inom3": {"input_omegas": [0.2, 0.4, 0.6]},
    # the recommendation of the study: wave-force drift x3, tolerance 0.01 m, input
    # harmonics at 0.2 and 0.4 rad/s
    "rec": {"drift": 3e5, "tolerance": 0.01, "input_omegas": [0.2, 0.4]},
}


def parse_combo(name: str, table: dict) -> dict:
    """Overrides of ``a+b+...`` (a combination of options; also ``tol<x>``, ``noise<f>``,
    ``drift<x>``)."""
    out = {}
    for part in name.split("+"):
        if part in table:
            out.update(table[part])
        elif part.startswith("tol"):
            out["tolerance"] = float(part[3:])
        elif part.startswith("drift"):  # drift<x>: x times the default 1e5
            out["drift"] = 1e5 * float(part[5:])
        elif part.startswith("noise"):
            out["noise"] = _noise(float(part[5:]))
        else:
            raise SystemExit(f"unknown option {part!r}; known: {', '.join(table)}")
    return out


def draws(design: str, n: int, base_seed: int) -> list[dict]:
    """The uncertainty draws: plant factors, lag, sea, run seed (same for every option)."""
    out = []
    for i in range(n):
        rng = np.random.default_rng([base_seed, i])
        u = {k: float(rng.uniform(-r, r)) for k, r in REL.items()}
        lag = float(rng.uniform(0.0, LAG_MAX))
        sea = {"Hs": float(rng.uniform(1.0, 4.0)), "Tp": float(rng.uniform(9.0, 13.0)),
               "gamma": float(rng.uniform(1.0, 7.0)),
               "heading": float(math.pi if rng.integers(2) else 0.0)}
        seed = int(rng.integers(2**31))
        out.append({"draw": f"d{i}", "u": u, "lag": lag,
                    "sea": sea if design == "jonswap" else None, "seed": seed})
    return out


def corners(design: str, base_seed: int) -> list[dict]:
    out = []
    for j, (k, r) in enumerate(CORNERS):
        sea = ({"Hs": 2.0, "Tp": 10.0, "gamma": 3.3, "heading": 0.0}
               if design == "jonswap" else None)
        out.append({"draw": f"c_{k}{r:+.0%}", "u": {k: r}, "lag": LAG_MAX, "sea": sea,
                    "seed": 1000 + base_seed + j})
    # reference: the nominal plant with the lag alone (not one of the six corners)
    out.append({"draw": "c_lag_only", "u": {}, "lag": LAG_MAX, "sea": out[0]["sea"],
                "seed": 1000 + base_seed + len(CORNERS)})
    return out


def run_one(job: dict) -> dict:
    """One closed-loop run of (design, option, draw); never raises."""
    from crane_lti import CraneParams
    from crane_lti.cases.compensation_cases import (
        headline_scenario,
        jonswap_design,
        report_design,
    )
    from crane_lti.controllers.files import controller_to_dict
    from crane_lti.validation.runner import RunSpec, design_controller, run_closed_loop
    from crane_lti.validation.specs import WaveSpec

    t0 = time.perf_counter()
    rec = {k: job[k] for k in ("design", "option", "draw", "duration", "seed")}
    try:
        nom = CraneParams()
        plant = nom.replace(**{k: getattr(nom, k) * (1.0 + v) for k, v in job["u"].items()})
        sea = job["sea"]
        if job["design"] == "jonswap":
            par = {**jonswap_design(), "Hs": sea["Hs"], "Tp": sea["Tp"],
                   "gamma": sea["gamma"], **job["overrides"]}
            wp = 2.0 * math.pi / sea["Tp"]
            if par.get("input_omegas") in ("wp", "2wp"):
                par["input_omegas"] = [wp if par["input_omegas"] == "wp" else 2.0 * wp]
            waves = "jonswap"
        else:
            par = {**report_design(), **job["overrides"]}
            waves = "report"
        dd = par.pop("design_delay", None)
        sc = headline_scenario(plant, waves=waves, duration=job["duration"], parameters=par,
                               design_params=nom, delay=1, lag=job["lag"])
        if sea is not None:
            sc = replace(sc, waves=WaveSpec.jonswap(Hs=sea["Hs"], Tp=sea["Tp"],
                                                    gamma=sea["gamma"],
                                                    heading=sea["heading"]))
        if dd is None:
            spec = RunSpec(sc)
        else:
            dsc = replace(sc, controller=replace(sc.controller, delay=int(dd)))
            ctrl, _ = design_controller(dsc)
            spec = RunSpec(sc, controller=controller_to_dict(ctrl))
        r = run_closed_loop(spec, job["seed"])
        att = 20.0 * math.log10(r["rms_open"] / r["rms_mean"]) if r["rms_mean"] > 0 else None
        if att is not None and not math.isfinite(att):
            att = None
        rec.update(stable=bool(r["stable"]), sat=float(r["saturated_fraction"]),
                   growth=float(r["growth_ratio"]), rms_open=float(r["rms_open"]),
                   rms_mean=float(r["rms_mean"]), att=att, error=None)
    except Exception as exc:  # noqa: BLE001 - recorded per draw
        rec.update(stable=False, sat=None, att=None,
                   error=f"{type(exc).__name__}: {exc}"[:300],
                   tb=traceback.format_exc()[-600:])
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def ok(r: dict) -> bool:
    return (r.get("error") is None and r["stable"] and r["sat"] is not None
            and r["sat"] < 0.9 and r["att"] is not None)


def summarize(recs: list[dict]) -> str:
    groups: dict = {}
    for r in recs:
        groups.setdefault((r["design"], r["duration"], r["option"]), []).append(r)
    rows = []
    for (design, dur, opt), rs in groups.items():
        good = [r for r in rs if ok(r)]
        # errored runs (design failures) are counted apart; an unstable run is -inf
        atts = np.array([r["att"] if ok(r) else -np.inf for r in rs
                         if r.get("error") is None])
        errs = sum(r.get("error") is not None for r in rs)
        fin = atts[np.isfinite(atts)]
        sats = [r["sat"] for r in rs if r.get("sat") is not None]
        worst = min([r for r in rs if r.get("error") is None] or rs,
                    key=lambda r: r["att"] if ok(r) else -1e9)
        rows.append((design, dur, opt, len(rs), len(good), errs,
                     float(np.mean(fin)) if fin.size else float("nan"),
                     float(np.min(atts)) if atts.size else float("nan"),
                     float(np.percentile(atts, 10)) if atts.size else float("nan"),
                     max(sats) if sats else float("nan"), worst["draw"],
                     float(np.mean([r["wall_s"] for r in rs]))))
    rows.sort(key=lambda x: (x[0], x[1], -x[7], -x[6]))
    lines = [f"{'design':8s} {'dur':>4s} {'option':28s} {'n':>3s} {'ok':>3s} {'err':>3s} "
             f"{'mean':>6s} {'min':>6s} {'p10':>6s} {'maxsat':>6s} {'worst':>10s} {'s/run':>6s}"]
    for d, dur, o, n, g, e, mean, mn, p10, sat, w, wall in rows:
        lines.append(f"{d:8s} {dur:4.0f} {o:28s} {n:3d} {g:3d} {e:3d} {mean:6.1f} "
                     f"{mn:6.1f} {p10:6.1f} {sat:6.3f} {w:>10s} {wall:6.1f}")
    return "\n".join(lines)


def load(path: str) -> list[dict]:
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--design", choices=("jonswap", "report"), default="jonswap")
    ap.add_argument("--draws", type=int, default=8, help="random draws per option")
    ap.add_argument("--duration", type=float, default=300.0, help="run length [s]")
    ap.add_argument("--options", nargs="*", default=None,
                    help="option names (a+b combines; tol<x>, noise<f>); default all")
    ap.add_argument("--corners", action="store_true", help="add the 6 corner cases")
    ap.add_argument("--corners-only", action="store_true")
    ap.add_argument("--seed", type=int, default=2026, help="base seed of the draws")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="robust_design_study.jsonl")
    ap.add_argument("--summary", metavar="JSONL", help="only print the summary of a file")
    a = ap.parse_args(argv)
    if a.summary:
        print(summarize(load(a.summary)))
        return
    table = OPTIONS_JONSWAP if a.design == "jonswap" else OPTIONS_REPORT
    names = a.options or list(table)
    cases = [] if a.corners_only else draws(a.design, a.draws, a.seed)
    if a.corners or a.corners_only:
        cases += corners(a.design, a.seed)
    done = {(r["design"], r["option"], r["draw"], r["duration"], r["seed"])
            for r in load(a.out)}
    jobs = [{"design": a.design, "option": o, "overrides": parse_combo(o, table),
             "duration": a.duration, **c} for o in names for c in cases]
    jobs = [j for j in jobs if (j["design"], j["option"], j["draw"], j["duration"],
                                j["seed"]) not in done]
    print(f"{len(jobs)} runs", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with open(a.out, "a") as f, ProcessPoolExecutor(a.workers) as pool:
        for r in pool.map(run_one, jobs):
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(f"{r['option']:24s} {r['draw']:10s} att={r['att']} stable={r['stable']} "
                  f"sat={r['sat']} {r['wall_s']:.1f}s {r.get('error') or ''}",
                  file=sys.stderr, flush=True)
    print(f"wall {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print(summarize([r for r in load(a.out) if r["design"] == a.design]))


if __name__ == "__main__":
    main()
