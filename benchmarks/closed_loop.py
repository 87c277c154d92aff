"""Speed of the sampled-data loop: a 10 Hz controller with state on the dependent model.

The controller is the compensation design (:func:`crane_lti.controllers.design_compensator`:
discrete Kalman filter of the plant and a wave model, LQR feedback and regulator
feedforward; 14 states) at the compensation pose th2 = 0.3, s = 22 (trim by
:func:`crane_lti.trim`), run at Ts = 0.1 s with the compensation sensors (noise) on a
JONSWAP sea (Hs 2 m, Tp 10 s, gamma 3.3) for 600 s, at the open-loop simulator's accuracy
(rtol = atol = 1e-8, DOPRI5).

Printed, in one run:

* ``wall_s``, ``sim_s_per_wall_s`` of :func:`crane_lti.simulate` on the DependentModel
  (compiled integrator, one call per sample period), for DOPRI5 and DOP853;
* the plain reference: a ``scipy.integrate.solve_ivp`` call per sample period on the
  reduced :class:`crane_lti.CraneModel` (the same controller, sensors, waves and
  tolerances), with the controller updated between calls; ``ratio_reference`` = its wall
  time over the loop's, and the largest difference of the load point between the two
  (the same loop on two plant formulations);
* the per-sample Python overhead of the loop (cProfile of a 60 s run, by part);
* Monte Carlo throughput: :func:`crane_lti.validation.run_monte_carlo` of
  :func:`mc_run` (a 60 s closed loop on a fresh JONSWAP realization per run) with 1 and
  2 worker processes.

The last line is a JSON object. ``python benchmarks/closed_loop.py [--duration 600]
[--mc-runs 8]``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time

import numpy as np
from scipy.integrate import solve_ivp

import crane_lti as cl
from crane_lti.controllers import bias, combine, design_compensator, harmonics
from crane_lti.models.waves import hull_wave_forces, jonswap_sea
from crane_lti.simulation import LoopSpec, SimOptions, compensation_sensors
from crane_lti.validation import run_monte_carlo

TS = 0.1
RTOL = ATOL = 1e-8


def setup(seed: int = 1):
    """Operating point, controller, sensors, waves of the benchmark."""
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0})
    lin = cl.linearize(model, tr)
    exo = combine(bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5))
    ctrl = design_compensator(lin, exo, Ts=TS).controller
    waves = hull_wave_forces(jonswap_sea(2.0, 10.0, 3.3, seed=seed), model.params, q_ref=tr.q)
    return model, tr, lin, ctrl, waves


def reference(model, x0, ctrl, waves, sensors, duration: float, seed: int):
    """The plain loop: one solve_ivp per sample period on the reduced model."""
    rng = np.random.default_rng(seed)
    ctrl.reset(cl.controllers.protocol.LoopContext(TS, 0.0, tuple(ctrl.measured),
                                                   tuple(ctrl.commands), ctrl.u_op.copy()))
    act = cl.Actuators()
    x = np.array(x0, dtype=float)
    u_app = ctrl.u_op.copy()
    n = int(round(duration / TS))
    X = np.empty((n + 1, x.size))
    tic = time.perf_counter()
    for k in range(n + 1):
        X[k] = x
        if k == n:
            break
        y = sensors.measure(x[:4], rng)
        u_app, _, _ = act.apply(ctrl.update(k, y, u_app), u_app, TS)

        def f(t, z, u=u_app):
            fw = waves.forces(t)
            return model.state_derivative(z, [fw[0], fw[1], u[0], u[1]])

        sol = solve_ivp(f, (k * TS, (k + 1) * TS), x, rtol=RTOL, atol=ATOL)
        x = sol.y[:, -1]
    return time.perf_counter() - tic, X


def mc_run(spec: dict, seed: int) -> dict:
    """One Monte Carlo run: a closed loop of ``spec["duration"]`` s on a JONSWAP sea of
    this seed (picklable, top level); returns the RMS and peak of |P - P_ref| over the
    second half and the wall time."""
    model, tr, lin, ctrl, waves = setup(seed)
    tic = time.perf_counter()
    res = cl.simulate(cl.DependentModel(), (0.0, spec["duration"]), lin.x0(), waves,
                      controller=ctrl, loop=LoopSpec(sensors=compensation_sensors(), seed=seed))
    P_ref = cl.Kinematics(model.params).position("P", tr.q)
    half = res.t >= spec["duration"] / 2
    d = np.hypot(res["xP"][half] - P_ref[0], res["yP"][half] - P_ref[1])
    return {"rms_ref": float(np.sqrt(np.mean(d ** 2))), "peak_ref": float(d.max()),
            "wall_s": time.perf_counter() - tic}


def overhead(dm, x0, ctrl, waves, sensors) -> dict[str, float]:
    """Where the time of a 60 s loop goes (cProfile tottime, by part) [s per sample]."""
    cl.simulate(dm, (0.0, 1.0), x0, waves, controller=ctrl, loop=LoopSpec(sensors=sensors, seed=0))
    prof = cProfile.Profile()
    prof.enable()
    cl.simulate(dm, (0.0, 60.0), x0, waves, controller=ctrl, loop=LoopSpec(sensors=sensors, seed=0))
    prof.disable()
    st = pstats.Stats(prof).stats
    parts = {"integrator": 0.0, "controller": 0.0, "waves_grid": 0.0, "loop_other": 0.0}
    for (file, _, name), (_, _, tt, _, _) in st.items():
        if name.startswith("<built-in method crane_lti_loop_"):  # the compiled loop (built-in)
            parts["integrator"] += tt
        elif file.endswith("protocol.py"):
            parts["controller"] += tt
        elif file.endswith("waves.py") or file.endswith("inputs.py"):
            parts["waves_grid"] += tt
        else:
            parts["loop_other"] += tt
    n = 601
    return {k: v / n for k, v in parts.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--mc-runs", type=int, default=8)
    ap.add_argument("--mc-duration", type=float, default=60.0)
    args = ap.parse_args()
    T = args.duration
    model, tr, lin, ctrl, waves = setup()
    dm = cl.DependentModel()
    x0 = lin.x0()
    sensors = compensation_sensors()
    loop = LoopSpec(sensors=sensors, seed=3)
    for method in ("dopri5", "dop853"):  # compile (or load) outside the timing
        cl.simulate(dm, (0.0, 1.0), x0, waves, controller=ctrl, loop=loop,
                    options=SimOptions(method=method, rtol=RTOL, atol=ATOL))
    out: dict = {"duration_s": T, "Ts": TS, "controller_states": len(ctrl.state_names)}
    res = None
    for method in ("dopri5", "dop853"):
        tic = time.perf_counter()
        r = cl.simulate(dm, (0.0, T), x0, waves, controller=ctrl, loop=loop,
                        options=SimOptions(method=method, rtol=RTOL, atol=ATOL))
        wall = time.perf_counter() - tic
        print(f"sampled loop {method}: {T:g} s in {wall:.3f} s ({T / wall:.0f} sim-s per "
              f"wall-s), nfev {r.stats.nfev}, steps {r.stats.nsteps}, max |h| "
              f"{r.max_abs_h:.1e}")
        out[f"wall_s_{method}"] = wall
        if method == "dopri5":
            res = r
    out["wall_s"] = out["wall_s_dopri5"]
    out["sim_s_per_wall_s"] = T / out["wall_s"]
    ref_wall, X = reference(model, x0, ctrl, waves, sensors, T, 3)
    out["reference_wall_s"] = ref_wall
    out["ratio_reference"] = ref_wall / out["wall_s"]
    kin = cl.Kinematics(model.params)
    P_ref = kin.positions(X[:, :4], ["P"])[:, 0]
    P = np.column_stack([res["xP"], res["yP"]])
    swing = np.ptp(P, axis=0).max()
    out["max_dP_vs_reference_m"] = float(np.abs(P - P_ref).max())
    out["P_swing_m"] = float(swing)
    print(f"reference (solve_ivp per period, reduced model): {ref_wall:.2f} s, ratio "
          f"{out['ratio_reference']:.1f}; max |dP| between them "
          f"{out['max_dP_vs_reference_m']:.2e} m of a {swing:.3f} m swing")
    parts = overhead(dm, x0, ctrl, waves, sensors)
    print("per sample [us]: " + ", ".join(f"{k} {v * 1e6:.1f}" for k, v in parts.items()))
    out.update({f"per_sample_us_{k}": v * 1e6 for k, v in parts.items()})
    spec = {"duration": args.mc_duration}
    for workers in (1, 2):
        tic = time.perf_counter()
        mc = run_monte_carlo(mc_run, spec, args.mc_runs, 2024, workers=workers, progress=False)
        wall = time.perf_counter() - tic
        out[f"mc_runs_per_s_{workers}"] = args.mc_runs / wall
        agg = mc.aggregate()["rms_ref"]
        print(f"Monte Carlo {args.mc_runs} x {args.mc_duration:g} s, {workers} worker(s): "
              f"{wall:.2f} s ({args.mc_runs / wall:.2f} runs/s), RMS |P - P_ref| mean "
              f"{agg['mean']:.4f} m")
        out[f"mc_rms_ref_mean_{workers}"] = agg["mean"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
