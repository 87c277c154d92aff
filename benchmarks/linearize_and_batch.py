"""Benchmark: our exact linearization against control.linearize, and batch evaluation.

Run: ``python benchmarks/linearize_and_batch.py``. Prints wall times measured in this
one process, the ratios, and the batch rate of the state derivative; last line JSON.
"""

from __future__ import annotations

import json
import time

import control
import numpy as np

from crane_lti import CraneModel, find_equilibria, linearize, nearest


def best_of(fn, repeat: int = 7, number: int = 5) -> float:
    """Best mean wall time of ``fn()`` over ``repeat`` rounds of ``number`` calls [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


def main() -> dict:
    out = {}
    for label, lock in (("p2_3dof", 20.0), ("free_4dof", None)):
        model = CraneModel(lock_s=lock)
        eq = nearest(find_equilibria(model), {"y1": -0.0083, "th1": -0.0577, "th2": -0.0288})
        sys = model.to_iosys()
        x0 = np.concatenate([eq.q, np.zeros(model.n)])
        t_ours = best_of(lambda model=model, eq=eq: linearize(model, eq))
        t_ctrl = best_of(
            lambda sys=sys, x0=x0: control.linearize(sys, x0, np.zeros(4), copy_names=True)
        )
        lin = linearize(model, eq)
        ref = control.linearize(sys, x0, np.zeros(4), copy_names=True)
        err = float(np.max(np.abs(ref.A - lin.A)) / np.max(np.abs(lin.A)))
        print(
            f"{label}: linearize ours {t_ours * 1e3:.3f} ms, control.linearize "
            f"{t_ctrl * 1e3:.3f} ms, ratio {t_ctrl / t_ours:.1f}x; "
            f"max |A_control - A_ours| / max |A| = {err:.1e} (one-sided differences)"
        )
        out[f"{label}_linearize_ours_s"] = t_ours
        out[f"{label}_linearize_control_s"] = t_ctrl
        out[f"{label}_ratio"] = t_ctrl / t_ours
    model = CraneModel()
    rng = np.random.default_rng(0)
    for batch in (1, 1000, 100_000):
        X = rng.normal(size=(batch, 8)) * 0.1 + np.r_[0, 0, 0, 20, 0, 0, 0, 0]
        U = rng.normal(size=(batch, 4)) * 1e6
        t = best_of(lambda X=X, U=U: model.state_derivative(X, U), repeat=3, number=3)
        loop = None
        if batch == 1000:
            loop = best_of(
                lambda X=X, U=U: [model.state_derivative(x, u) for x, u in zip(X, U, strict=True)],
                repeat=1, number=1,
            )
        rate = batch / t
        msg = f"state_derivative batch {batch:>6}: {rate:,.0f} states/s"
        if loop is not None:
            msg += f" (Python loop over the same states: {batch / loop:,.0f} states/s, "
            msg += f"ratio {loop / t:.0f}x)"
        print(msg)
        out[f"batch_{batch}_states_per_s"] = rate
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
