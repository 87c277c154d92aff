"""Speed of the exact-dynamics correction: compiled against Python accelerations.

:class:`crane_lti.controllers.exact.DynamicsCorrection` needs the model's accelerations
once per sample. With a free-telescope :class:`crane_lti.CraneModel` it takes them from
the compiled kernel :func:`crane_lti.models.dependent.reduced_accelerations` (the dependent
model's equations read in reduced coordinates); ``compiled=False`` takes them from
``CraneModel.accelerations`` (numpy on one state), the baseline measured here.

Printed, in one run:

* the per-call time of ``DynamicsCorrection.__call__`` on both paths (best of
  ``--repeat`` timings of ``--calls`` calls at states of the 600 s loop's size, about
  1 m and 0.05 rad from the pose) and their ratio, with the largest difference of the
  two corrections relative to their size; the accelerations alone
  (``CraneModel.accelerations`` against the compiled kernel) for reference;
* the wall time of ``--duration`` s closed loops of the headline JONSWAP design (the
  compensation pose th2 = 0.3, s = 22; Hs 2 m, Tp 10 s, gamma 3.3; the compensation
  sensors with noise; order-4 shaping filter, tolerance 0.01 m, exact load point;
  the 9-coordinate plant; the scenario of ``examples/exact_dynamics_study.py``)
  without the correction, with it on the compiled path and with it on the Python path,
  their ratios, and the largest difference of the load point between the two paths;
  the controllers are designed before the timing.

The last line is a JSON object. ``python benchmarks/exact_dynamics.py [--duration 600]``.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
import timeit

import numpy as np

from crane_lti.cases.compensation_cases import POSE, SEA, TS, jonswap_design
from crane_lti.controllers.exact import DynamicsCorrection
from crane_lti.models.dependent import DependentModel, kernel_parameters, reduced_accelerations
from crane_lti.simulation import LoopSpec, simulate
from crane_lti.validation.runner import design_controller, noise_seed, operating_point
from crane_lti.validation.scenario_file import parse_scenario


def scenario(dynamics: bool, duration: float):
    """The headline JONSWAP case (as ``examples/exact_dynamics_study.py``, with noise)."""
    par = {**jonswap_design(dynamics=dynamics), "Hs": SEA["Hs"]}
    return parse_scenario({
        "name": "exact_dynamics_benchmark", "duration": float(duration),
        "window": [duration / 2, duration], "plant": {"model": "dependent"},
        "operating_point": dict(POSE),
        "controller": {"recipe": "compensator", "Ts": TS, "parameters": par},
        "waves": {"kind": "jonswap", **SEA}, "actuators": {"limits": [2e8, 3e7]},
    })


def closed_loop(sc, ctrl, seed: int):
    """The closed loop of :func:`crane_lti.validation.run_closed_loop` (no open loop)."""
    op = operating_point(sc)
    waves = sc.waves.build(sc.params, q_ref=op.q, seed=seed)
    x0 = np.concatenate([op.q, np.zeros(4)])
    u_trim = np.array([op.u[["Fw1", "Fw2", "M", "F"].index(c)] for c in ctrl.commands])
    act = sc.actuators.actuators
    if tuple(act.names) != tuple(ctrl.commands):
        raise RuntimeError(f"actuators {act.names} are not the commands {ctrl.commands}")
    return simulate(DependentModel(sc.params), (0.0, sc.duration), x0, waves,
                    controller=ctrl,
                    loop=LoopSpec(sensors=sc.sensors, actuators=act, delay=sc.controller.delay,
                                  seed=noise_seed(seed), u_initial=u_trim))


def per_call(fn, args_list, calls: int, repeat: int) -> float:
    """Best per-call time [s] of ``fn(*args)`` over the argument list, cycled."""
    k = len(args_list)

    def run():
        for i in range(calls):
            fn(*args_list[i % k])

    return min(timeit.repeat(run, number=1, repeat=repeat)) / calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    T = args.duration
    sc_on, sc_off = scenario(True, T), scenario(False, T)
    ctrl_on, _ = design_controller(sc_on)
    ctrl_off, _ = design_controller(sc_off)
    fast = ctrl_on.dynamics
    if not fast.compiled:
        raise RuntimeError("the headline design's correction is not on the compiled path")
    lin = fast.lin
    slow = DynamicsCorrection(lin, fast.commands, compiled=False)
    ctrl_py = copy.copy(ctrl_on)
    ctrl_py.dynamics = slow
    out: dict = {"duration_s": T, "Ts": TS, "samples": int(round(T / TS))}

    # --- per call, at states of the loop's size
    rng = np.random.default_rng(0)
    states = []
    for _ in range(64):
        dx = rng.standard_normal(8) * np.array([1.0, 0.05, 0.05, 1.0, 0.5, 0.02, 0.02, 0.5])
        du = rng.standard_normal(4) * np.array([1e7, 1e7, 5e7, 1e7])
        states.append((lin.x0() + dx, lin.u0 + du))
    rel = max(np.abs(fast(x, u) - slow(x, u)).max() / np.abs(slow(x, u)).max()
              for x, u in states)
    t_fast = per_call(fast, states, args.calls, args.repeat)
    t_slow = per_call(slow, states, max(args.calls // 20, 50), args.repeat)
    qdd = np.empty(4)
    P = kernel_parameters(lin.model.params)
    kern = [(np.ascontiguousarray(x[:4]), np.ascontiguousarray(x[4:]), u, P, qdd)
            for x, u in states]
    model = lin.model
    acc = [(x[:4], x[4:], u) for x, u in states]
    t_kernel = per_call(reduced_accelerations, kern, args.calls, args.repeat)
    t_model = per_call(model.accelerations, acc, max(args.calls // 20, 50), args.repeat)
    out.update({"call_us_compiled": t_fast * 1e6, "call_us_python": t_slow * 1e6,
                "call_ratio": t_slow / t_fast, "call_max_rel_diff": float(rel),
                "accelerations_us_kernel": t_kernel * 1e6,
                "accelerations_us_model": t_model * 1e6})
    print(f"DynamicsCorrection.__call__: compiled {t_fast * 1e6:.2f} us, Python "
          f"{t_slow * 1e6:.1f} us per call, ratio {t_slow / t_fast:.1f}; max relative "
          f"difference {rel:.1e}")
    print(f"accelerations alone: kernel {t_kernel * 1e6:.2f} us, CraneModel.accelerations "
          f"{t_model * 1e6:.1f} us")

    # --- the closed loops (a short run first: compiled kernels loaded outside the timing)
    short = scenario(True, 2.0)
    for c in (ctrl_off, ctrl_on, ctrl_py):
        closed_loop(short, c, args.seed)
    res = {}
    for name, sc, c in (("without", sc_off, ctrl_off), ("compiled", sc_on, ctrl_on),
                        ("python", sc_on, ctrl_py)):
        tic = time.perf_counter()
        res[name] = closed_loop(sc, c, args.seed)
        out[f"loop_wall_s_{name}"] = time.perf_counter() - tic
    w0, wc, wp = (out[f"loop_wall_s_{k}"] for k in ("without", "compiled", "python"))
    out["loop_ratio_python_over_compiled"] = wp / wc
    out["loop_ratio_compiled_over_without"] = wc / w0
    out["loop_ratio_python_over_without"] = wp / w0
    P_c = np.column_stack([res["compiled"]["xP"], res["compiled"]["yP"]])
    P_p = np.column_stack([res["python"]["xP"], res["python"]["yP"]])
    out["loop_max_dP_compiled_vs_python_m"] = float(np.abs(P_c - P_p).max())
    print(f"{T:g} s closed loop, headline JONSWAP design: without the correction "
          f"{w0:.2f} s; with it, compiled {wc:.2f} s (x{wc / w0:.2f}), Python {wp:.2f} s "
          f"(x{wp / w0:.2f}); Python / compiled {wp / wc:.2f}")
    print(f"max |dP| between the compiled and Python loops "
          f"{out['loop_max_dP_compiled_vs_python_m']:.1e} m")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
