"""Wall time of the seed scenario (section 1.7): our simulator against plain references.

Runs of the same 300 s scenario (dependent model, Baumgarte alpha = 10, beta = 1):

* today: the compiled Dormand-Prince 5(4) loop at rtol = atol = 1e-8 with the former
  right-hand side (dense LU of the 14 x 14 system (1.104)), i.e. the method before
  the simulation core was split (83,876 evaluations);
* the two levers, measured separately and together: the cheaper right-hand side
  (the 5 x 5 Schur complement of the block-diagonal mass matrix,
  :func:`crane_lti.models.dependent.state_rhs`) and fewer evaluations (DOP853);
* ours: ``crane_lti.simulation.simulate(..., options=SimOptions(method="dop853"))`` at the loosest
  tolerance of :data:`OURS_TOLS` whose error is at most 1e-6 (both levers);
* plain: the same equations written out below, directly, as a
  ``scipy.integrate.solve_ivp`` right-hand side (RK45) with ``np.linalg.solve`` on the
  14 x 14 system and no precomputation - an independent transcription of the report's
  (1.4)-(1.11), (1.22)-(1.27), (1.84), (1.88)-(1.96), (1.103)-(1.104);
* iosys: ``control.input_output_response`` on the reduced model
  (``CraneModel().to_iosys()``).

Accuracy: every run is compared with a tight-tolerance run (compiled DOP853,
rtol = atol = 1e-11): error = max over time of |difference| divided by the
coordinate's range over the run, worst of y1, th1, th2 (unwrapped), s. Wall times are
of the integration only, after one-time compilation, best of :data:`REPEAT` runs. The
last line printed is one JSON object.

Run: ``python benchmarks/seed_scenario.py``.
"""

from __future__ import annotations

import json
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from crane_lti.cases.scenarios import seed_initial_state, seed_inputs
from crane_lti.models.dependent import DependentModel
from crane_lti.models.dependent.kernels import _solve_state_dense
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.simulation import (
    DOP853,
    DOPRI5,
    InputGrid,
    Inputs,
    SimOptions,
    integrate,
    simulate,
)
from crane_lti.simulation.inputs import interp_inputs
from crane_lti.simulation.rhs import dependent_args, dependent_rhs

T_END = 300.0
T_EVAL = np.arange(0.0, T_END + 1.0, 1.0)
RTOL = 1e-8
ATOL = 1e-8
ALPHA, BETA = 10.0, 1.0
#: Tolerances tried for ours (DOP853), loosest first.
OURS_TOLS = (1e-6, 1e-7, 1e-8)
#: Timed repetitions (best of).
REPEAT = 5


@njit(cache=True)
def rhs_dense_kkt(t, y, args, dy):
    """The former right-hand side: a dense LU of the 14 x 14 system per evaluation."""
    u = args[7]
    interp_inputs(t, args[3], args[4], args[5], u)
    qdd = np.empty(9)
    lam = np.empty(5)
    ok = _solve_state_dense(y[:9], y[9:], u, args[0], args[1], args[2], qdd, lam)
    dy[:9] = y[9:]
    dy[9:] = qdd
    return ok


def timed(rhs, tab, x0, args, tol):
    """Best-of-REPEAT wall time of one compiled run, and the run."""
    best, res = np.inf, None
    for _ in range(REPEAT):
        tic = time.perf_counter()
        res = integrate(rhs, tab, x0, 0.0, T_END, args, rtol=tol, atol=tol, t_eval=T_EVAL)
        best = min(best, time.perf_counter() - tic)
        if res.status != 0:
            raise RuntimeError(f"run failed: {res.status.message}")
    return best, res


# ------------------------------------------------------------------ plain reference
def plain_rhs_factory(p: CraneParams, u_of_t):
    """The dependent-coordinate equations written out directly, one call per RHS."""
    m1, J1, m2, J2, m3, J3, mL = p.m1, p.J1, p.m2, p.J2, p.m3, p.J3, p.mL
    b, h1, h2, l1, l2, l4 = p.b, p.h1, p.h2, p.l1, p.l2, p.l4
    kw, dw, k1, dt, k2, d, g = p.kw, p.dw, p.k1, p.dt, p.k2, p.d, p.g

    def rhs(t, x):
        q, qd = x[:9], x[9:]
        x1, y1, t1, x2, y2, t2, x3, y3, t3 = q
        x1d, y1d, t1d, x2d, y2d, t2d, x3d, y3d, t3d = qd
        Fw1, Fw2, Mm, F = u_of_t(t)
        c1, s1, c2, s2, c3, s3 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2), np.cos(t3), \
            np.sin(t3)
        # mass matrix (1.22)-(1.27)
        M = np.diag([m1, m1, J1, m2, m2, J2, m3 + mL, m3 + mL, J3 + mL * l4**2])
        M[6, 8] = M[8, 6] = -mL * l4 * s3
        M[7, 8] = M[8, 7] = mL * l4 * c3
        # constraints (1.4)-(1.11) and their Jacobian (1.92)-(1.96)
        dx, dy = x3 - x2, y3 - y2
        h = np.array([
            x1,
            x1 - h2 * s1 - x2 + l1 * c2,
            y1 + h2 * c1 - y2 + l1 * s2,
            t3 - t2,
            -s2 * dx + c2 * dy,
        ])
        Wt = np.array([
            [1, 0, 0, 0, 0, 0, 0, 0, 0],
            [1, 0, -h2 * c1, -1, 0, -l1 * s2, 0, 0, 0],
            [0, 1, -h2 * s1, 0, -1, l1 * c2, 0, 0, 0],
            [0, 0, 0, 0, 0, -1, 0, 0, 1],
            [0, 0, 0, s2, -c2, -c2 * dx - s2 * dy, -s2, c2, 0],
        ], dtype=float)
        dvx, dvy = x3d - x2d, y3d - y2d
        wbar = np.array([
            0.0,
            h2 * s1 * t1d**2 - l1 * c2 * t2d**2,
            -h2 * c1 * t1d**2 - l1 * s2 * t2d**2,
            0.0,
            -2 * t2d * (c2 * dvx + s2 * dvy) + t2d**2 * (s2 * dx - c2 * dy),
        ])
        # forces: gravity, springs, dampers, load convective term -> H (left-hand side)
        a1 = -b * c1 + h1 * s1
        a2 = b * c1 + h1 * s1
        yH1 = y1 - b * s1 - h1 * c1
        yH2 = y1 + b * s1 - h1 * c1
        ydH1 = y1d + a1 * t1d
        ydH2 = y1d + a2 * t1d
        xB = x1 - (h2 + l1) * s1
        yB = y1 + (h2 + l1) * c1
        cx, cy = x2 - xB, y2 - yB
        dist = np.hypot(dx, dy)
        fk2 = k2 * (dist - l2 - l4)
        ex, ey = dx / dist, dy / dist
        sd = dvx * c3 + dvy * s3
        Fd = -d * sd
        H = np.zeros(9)
        H[1] += (m1 + 0.0) * g + kw * (yH1 + yH2) + dw * (ydH1 + ydH2)
        H[2] += kw * (yH1 * a1 + yH2 * a2) + dw * (ydH1 * a1 + ydH2 * a2)
        # cable: V = k1/2 |r2 - rB|^2, rB on the boat
        H[0] += -k1 * cx
        H[1] += -k1 * cy
        H[2] += -k1 * cx * (-(h2 + l1) * c1) - k1 * cy * (-(h2 + l1) * s1)
        H[3] += k1 * cx
        H[4] += k1 * cy + m2 * g
        # telescope spring (1.52), damper and gravity of rod and load
        H[3] += -fk2 * ex
        H[4] += -fk2 * ey
        H[6] += fk2 * ex
        H[7] += fk2 * ey + (m3 + mL) * g
        H[8] += mL * g * l4 * c3
        H[3] -= -Fd * c3
        H[4] -= -Fd * s3
        H[6] -= Fd * c3
        H[7] -= Fd * s3
        # rotational damper
        H[2] -= dt * (t2d - t1d)
        H[5] += dt * (t2d - t1d)
        # convective term of the load: d/dt(dT/dqd) - dT/dq beyond M qdd
        H[6] += -mL * l4 * c3 * t3d**2
        H[7] += -mL * l4 * s3 * t3d**2
        # inputs (1.88)-(1.91)
        S = np.zeros((9, 4))
        S[1, 0], S[2, 0] = 1.0, a1
        S[1, 1], S[2, 1] = 1.0, a2
        S[2, 2], S[5, 2] = -1.0, 1.0
        S[3, 3], S[4, 3], S[6, 3], S[7, 3] = -c2, -s2, c2, s2
        tau = np.array([Fw1, Fw2, Mm, F])
        wstab = wbar + 2 * ALPHA * BETA * (Wt @ qd) + ALPHA**2 * h
        A = np.block([[M, -Wt.T], [Wt, np.zeros((5, 5))]])
        rhs_vec = np.concatenate([S @ tau - H, -wstab])
        sol = np.linalg.solve(A, rhs_vec)
        return np.concatenate([qd, sol[:9]])

    return rhs


def main() -> dict:
    params = CraneParams()
    dm = DependentModel(params)
    x0r = seed_initial_state(params)
    x0 = dm.from_reduced(x0r[:4], x0r[4:])
    u = seed_inputs()
    grid = InputGrid(Inputs(u), 0.0, T_END, 2e-3)
    args = dependent_args(dm.kernel_params, ALPHA, BETA, grid)

    # warm-up (compilation or cache load), not timed
    for rhs in (dependent_rhs, rhs_dense_kkt):
        for tab in (DOPRI5, DOP853):
            integrate(rhs, tab, x0, 0.0, 1.0, args, rtol=1e-6, atol=1e-6, t_eval=[1.0])

    tight = simulate(dm, (0.0, T_END), x0r, u, t_eval=T_EVAL,
                     options=SimOptions(method="dop853", rtol=1e-11, atol=1e-11))
    red_t = tight.reduced[:, :4]
    scale = np.ptp(red_t, axis=0)

    def error(Y):
        return float(np.max(np.abs(dm.to_reduced(np.ascontiguousarray(Y))[:, :4] - red_t)
                            / scale))

    rows = {}
    for label, rhs, tab, tol in (
        ("today: DP5, dense KKT, 1e-8", rhs_dense_kkt, DOPRI5, 1e-8),
        ("KKT lever: DP5, Schur, 1e-8", dependent_rhs, DOPRI5, 1e-8),
        *[(f"order lever: DOP853, dense KKT, {t:g}", rhs_dense_kkt, DOP853, t)
          for t in OURS_TOLS],
        *[(f"both: DOP853, Schur, {t:g}", dependent_rhs, DOP853, t) for t in OURS_TOLS],
    ):
        wall, res = timed(rhs, tab, x0, args, tol)
        rows[label] = dict(wall_s=wall, nfev=res.nfev, nsteps=res.nsteps,
                           n_rejected=res.n_rejected, error=error(res.y), tol=tol)
    today = rows["today: DP5, dense KKT, 1e-8"]
    print(f"{'run':38s} {'wall [s]':>9s} {'x today':>8s} {'RHS evals':>10s} {'error':>9s}")
    for label, r in rows.items():
        print(f"{label:38s} {r['wall_s']:9.4f} {today['wall_s'] / r['wall_s']:8.2f} "
              f"{r['nfev']:10d} {r['error']:9.2e}")
    ok = [t for t in OURS_TOLS if rows[f"both: DOP853, Schur, {t:g}"]["error"] <= 1e-6]
    tol = ok[0] if ok else OURS_TOLS[-1]
    ours = simulate(dm, (0.0, T_END), x0r, u, t_eval=T_EVAL,
                    options=SimOptions(method="dop853", rtol=tol, atol=tol))
    ours_wall = rows[f"both: DOP853, Schur, {tol:g}"]["wall_s"]
    err_ours = float(np.max(np.abs(ours.reduced[:, :4] - red_t) / scale))
    equal = [t for t in OURS_TOLS
             if rows[f"both: DOP853, Schur, {t:g}"]["error"] <= today["error"]]
    print(f"ours: simulate(method='dop853', rtol=atol={tol:g}): {ours_wall:.4f} s, "
          f"{ours.stats.nfev} RHS evaluations, error {err_ours:.2e}, max |h| = "
          f"{ours.max_abs_h:.2e}; {today['wall_s'] / ours_wall:.2f}x faster than today")
    if equal:
        r = rows[f"both: DOP853, Schur, {equal[0]:g}"]
        print(f"at today's error ({today['error']:.2e}): DOP853, Schur, {equal[0]:g}: "
              f"{r['wall_s']:.4f} s, {today['wall_s'] / r['wall_s']:.2f}x faster than today")

    u_scalar = lambda t: u(t)  # noqa: E731  (the scenario's own callable, per call)
    rhs = plain_rhs_factory(params, u_scalar)
    tic = time.perf_counter()
    plain = solve_ivp(rhs, (0.0, T_END), x0, method="RK45", rtol=RTOL, atol=ATOL, t_eval=T_EVAL)
    plain_wall = time.perf_counter() - tic
    if plain.status != 0:
        raise RuntimeError(f"plain reference failed: {plain.message}")
    err_plain = error(plain.y.T)
    print(f"plain (solve_ivp RK45, 1e-8): {plain_wall:8.3f} s, {plain.nfev} RHS evaluations, "
          f"error {err_plain:.2e}")

    import control

    sys = CraneModel(params).to_iosys()
    T = np.arange(0.0, T_END + 1e-9, 0.01)
    U = u(T).T
    tic = time.perf_counter()
    resp = control.input_output_response(sys, T, U, x0r, t_eval=T_EVAL,
                                         solve_ivp_kwargs=dict(rtol=RTOL, atol=ATOL))
    iosys_wall = time.perf_counter() - tic
    err_io = float(np.max(np.abs(resp.states[:4].T - red_t) / scale))
    print(f"iosys (input_output_response, reduced model): {iosys_wall:8.3f} s, "
          f"error {err_io:.2e}")

    ratio_plain = plain_wall / ours_wall
    ratio_iosys = iosys_wall / ours_wall
    print(f"speed-up: {ratio_plain:.1f}x over plain, {ratio_iosys:.1f}x over iosys, "
          f"{today['wall_s'] / ours_wall:.2f}x over today")
    out = {
        "ours_wall_s": ours_wall,
        "plain_wall_s": plain_wall,
        "iosys_wall_s": iosys_wall,
        "today_wall_s": today["wall_s"],
        "ratio_plain": ratio_plain,
        "ratio_iosys": ratio_iosys,
        "ratio_today": today["wall_s"] / ours_wall,
        "rhs_evals": int(ours.stats.nfev),
        "today_rhs_evals": int(today["nfev"]),
        "max_abs_h": ours.max_abs_h,
        "error_vs_tight": err_ours,
        "today_error_vs_tight": today["error"],
        "err_plain_vs_tight": err_plain,
        "method": f"dop853, Schur-complement KKT, rtol=atol={tol:g}",
        "levers": {k: {kk: v for kk, v in r.items()} for k, r in rows.items()},
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
