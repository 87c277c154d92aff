"""Benchmark: MPC solve time per step, ours (condensed QP, OSQP) against cvxpy Parameters.

Run: ``python benchmarks/mpc.py [--steps 300]``. Everything is measured in this one
process:

1. Solve time per step (median, p99) for 10 states (the crane sampled at 0.1 s plus a
   constant-force state per wave force), 2 inputs, N = 20, torque limit 5e7 N m
   (active in part of the run): a closed-loop run of the design model (exact state,
   wave forces fed to the force states) records ``(x, u_prev)`` per step; the same
   sequence is then solved by a cvxpy problem built once with Parameters (sparse,
   states as variables) and OSQP warm-started at the same tolerance. The ratio is
   cvxpy median / ours; the first moves are compared.
2. A 600 s MPC-in-the-loop run (6000 steps) on the linear sampled plant with the
   report's waves (``examples/design_mpc.py``), wall time, against the same loop with
   the clipped linear controller.

Last line: a JSON object.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time
from pathlib import Path

import control
import numpy as np

from crane_lti.controllers import MAX_DEVIATION
from crane_lti.controllers.mpc import MPC, MPCSettings
from crane_lti.controllers.robust import trimmed_linearization

TS, N = 0.1, 20
LIMITS = np.array([5e7, 3e7])
STATES = ("y1", "th1", "th2", "s", "y1_dot", "th1_dot", "th2_dot", "s_dot")


def _example():
    path = Path(__file__).resolve().parents[1] / "examples" / "design_mpc.py"
    spec = importlib.util.spec_from_file_location("design_mpc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def ten_state_model():
    """Crane sampled at TS with a constant-force state per wave force (10 states)."""
    lin = trimmed_linearization(th2=0.3, s=22.0, wave_force=5e7)
    A = np.block([[lin.A, lin.B[:, :2]], [np.zeros((2, 10))]])
    B = np.vstack([lin.B[:, 2:], np.zeros((2, 2))])
    sysd = control.sample_system(control.ss(A, B, np.eye(10), 0), TS)
    CP = lin.output_matrix(["xP", "yP"])
    Q = np.zeros((10, 10))
    Q[:8, :8] = CP.T @ CP / 0.01**2 + 1e-6 * np.eye(8)
    R = np.diag([1 / 2e8**2, 1 / 3e7**2])
    return lin, np.asarray(sysd.A), np.asarray(sysd.B), Q, R


def record(mpc: MPC, A, B, steps: int):
    """Closed loop of the design model with the waves fed to the force states."""
    x = np.zeros(10)
    u_prev = mpc.u_op.copy()
    seq = []
    for k in range(steps):
        t = k * TS
        x[8:] = [5e7 * np.sin(0.2 * t), -5e7 * np.cos(0.2 * t)]
        seq.append((x.copy(), u_prev.copy()))
        u = mpc.solve(x, u_prev).u
        x = A @ x + B @ (u - mpc.u_op)
        u_prev = u
    return seq


def cvxpy_mpc(A, B, Q, R, P, u_op, eps: float | None):
    """The same MPC as a cvxpy problem with Parameters (built once)."""
    import cvxpy as cp

    n, m = B.shape
    # states in units of their maximum deviations (forces of 5e7 N), inputs of LIMITS:
    # without this scaling OSQP stops at its iteration limit
    Tx = np.array([MAX_DEVIATION[s] for s in STATES] + [5e7, 5e7])
    A = A * Tx[None, :] / Tx[:, None]
    Q = Q * np.outer(Tx, Tx)
    P = P * np.outer(Tx, Tx)
    x0 = cp.Parameter(n)
    X = cp.Variable((N + 1, n))
    U = cp.Variable((N, m))  # scaled by LIMITS
    Bs = B * LIMITS[None, :] / Tx[:, None]
    Rs = R * np.outer(LIMITS, LIMITS)
    cons = [X[0] == x0]
    cost = 0
    lo, hi = (-LIMITS - u_op) / LIMITS, (LIMITS - u_op) / LIMITS
    for k in range(N):
        cons += [X[k + 1] == A @ X[k] + Bs @ U[k], U[k] >= lo, U[k] <= hi]
        if k:
            cost += cp.quad_form(X[k], Q)
        cost += cp.quad_form(U[k], Rs)
    cost += cp.quad_form(X[N], 0.5 * (P + P.T))
    prob = cp.Problem(cp.Minimize(cost), cons)
    assert prob.is_dpp()

    opts = {} if eps is None else {"eps_abs": eps, "eps_rel": eps, "max_iter": 20000}

    def solve(x, u_prev):  # no rate limits: u_prev unused, as in the MPC
        x0.value = x / Tx
        t0 = time.perf_counter()
        prob.solve(solver=cp.OSQP, warm_start=True, **opts)
        dt = time.perf_counter() - t0
        ok = prob.status == cp.OPTIMAL
        return (u_op + LIMITS * U.value[0] if ok else None), dt

    return solve


def main(argv=None) -> dict:
    """Run the benchmark and print the results; last line JSON.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="steps of the solver comparison")
    ap.add_argument("--t-end", type=float, default=600.0, help="loop run length [s]")
    args = ap.parse_args(argv)
    lin, A, B, Q, R = ten_state_model()
    u_op = lin.u0[2:]
    mpc = MPC(A, B, Q, R, Ts=TS, measured=[f"x{i}" for i in range(10)], commands=["M", "F"],
              C=np.eye(10), L=np.eye(10), u_op=u_op, y_op=np.zeros(10),
              settings=MPCSettings(horizon=N, n_regulated=8, u_min=-LIMITS, u_max=LIMITS))
    seq = record(mpc, A, B, args.steps)
    mpc.reset()
    ours = []
    for x, u_prev in seq:
        ours.append(mpc.solve(x, u_prev).u)
    st = mpc.solve_stats()
    print(f"10 states, 2 inputs, N = {N}, {args.steps} steps")
    print(f"  ours (condensed, whitened, OSQP eps {mpc.settings.eps:g}): median "
          f"{st['median_ms']:.3f} ms, p99 {st['p99_ms']:.3f} ms")
    out = {"states": 10, "inputs": 2, "N": N, "steps": args.steps,
           "ours_median_ms": st["median_ms"], "ours_p99_ms": st["p99_ms"]}
    active = float(np.mean([np.any(np.isclose(np.abs(u), LIMITS, rtol=1e-6)) for u in ours]))
    out["active_fraction"] = active
    for label, eps in (("same_eps", mpc.settings.eps), ("cvxpy_defaults", None)):
        solve_cvx = cvxpy_mpc(A, B, Q, R, mpc.P, u_op, eps)
        solve_cvx(*seq[0])  # first call compiles the problem
        times, diffs, failed = [], [], 0
        for (x, u_prev), u in zip(seq, ours, strict=True):
            uc, dt = solve_cvx(x, u_prev)
            times.append(dt)
            if uc is None:
                failed += 1
            else:
                diffs.append(np.abs(uc - u).max())
        med, p99 = float(np.median(times) * 1e3), float(np.percentile(times, 99) * 1e3)
        print(f"  cvxpy Parameters + OSQP ({label}): median {med:.3f} ms, p99 {p99:.3f} ms "
              f"-> ratio {med / st['median_ms']:.1f}x; not 'optimal' in {failed} of "
              f"{len(seq)} steps; max |first move difference| where optimal "
              f"{max(diffs) if diffs else float('nan'):.3g} (N m or N)")
        out[f"cvxpy_{label}"] = {"median_ms": med, "p99_ms": p99,
                                 "ratio_over_ours": med / st["median_ms"],
                                 "not_optimal": failed,
                                 "max_first_move_difference": float(max(diffs, default=np.nan))}
    print(f"  ({100 * active:.0f} % of the steps with a bound active on the first move)")

    ex = _example()
    for lim in (2e8, 5e7):
        m, data = ex.design(lim)
        lims = np.array([lim, 3e7])
        r = ex.run_linear(m, data, args.t_end, lims)
        s = m.solve_stats()
        r_lin = ex.run_linear(m.clipped_linear(), data, args.t_end, lims)
        print(f"{args.t_end:g} s MPC in the loop (12 states, |M| <= {lim:g}): wall "
              f"{r['wall']:.2f} s ({r['t'].size} steps), solve median {s['median_ms']:.3f} "
              f"ms, p99 {s['p99_ms']:.3f} ms; clipped linear loop {r_lin['wall']:.2f} s "
              f"(ratio {r['wall'] / r_lin['wall']:.1f}x)")
        out[f"loop_{lim:g}"] = {"wall_s": r["wall"], "steps": int(r["t"].size),
                                "solve_ms_median": s["median_ms"], "solve_ms_p99": s["p99_ms"],
                                "linear_wall_s": r_lin["wall"],
                                "ratio_over_linear": r["wall"] / r_lin["wall"]}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
