"""Wall time of the seed scenario (section 1.7): our simulator against plain references.

Three runs of the same 300 s scenario at the same tolerances:

* ours: ``crane_lti.simulate.simulate`` on the dependent model (compiled
  Dormand-Prince loop, Baumgarte alpha = 10, beta = 1);
* plain: the same equations written out below, directly, as a
  ``scipy.integrate.solve_ivp`` right-hand side (RK45) with ``np.linalg.solve`` on the
  14 x 14 system and no precomputation - an independent transcription of the report's
  (1.4)-(1.11), (1.22)-(1.27), (1.84), (1.88)-(1.96), (1.103)-(1.104);
* iosys: ``control.input_output_response`` on the reduced model
  (``CraneModel().to_iosys()``).

Accuracy: ours and plain are compared with a tight-tolerance run (DOP853,
rtol = atol = 1e-11, exact inputs). Wall times are of the simulation only, after any
one-time compilation. The last line printed is one JSON object.

Run: ``python benchmarks/seed_scenario.py``.
"""

from __future__ import annotations

import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from crane_lti.dependent import DependentModel
from crane_lti.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.scenarios import seed_inputs
from crane_lti.simulate import seed_initial_state, simulate

T_END = 300.0
T_EVAL = np.arange(0.0, T_END + 1.0, 1.0)
RTOL = 1e-8
ATOL = 1e-8
ALPHA, BETA = 10.0, 1.0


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

    # warm-up (compilation or cache load), not timed
    simulate(dm, (0.0, 1.0), x0r, u)

    ours = simulate(dm, (0.0, T_END), x0r, u, t_eval=T_EVAL, rtol=RTOL, atol=ATOL)
    ours_wall = ours.stats["wall_time_s"]
    print(f"ours  (compiled dopri5): {ours_wall:8.3f} s, {ours.stats['nfev']} RHS evaluations, "
          f"{ours.stats['nsteps']} steps, max |h| = {ours.max_abs_h:.2e}")

    u_scalar = lambda t: u(t)  # noqa: E731  (the scenario's own callable, per call)
    rhs = plain_rhs_factory(params, u_scalar)
    tic = time.perf_counter()
    plain = solve_ivp(rhs, (0.0, T_END), x0, method="RK45", rtol=RTOL, atol=ATOL, t_eval=T_EVAL)
    plain_wall = time.perf_counter() - tic
    if plain.status != 0:
        raise RuntimeError(f"plain reference failed: {plain.message}")
    print(f"plain (solve_ivp RK45):  {plain_wall:8.3f} s, {plain.nfev} RHS evaluations")

    tight = simulate(dm, (0.0, T_END), x0r, u, t_eval=T_EVAL, method="DOP853", rtol=1e-11,
                     atol=1e-11)
    red_t = tight.reduced[:, :4]
    scale = np.ptp(red_t, axis=0)
    err_ours = float(np.max(np.abs(ours.reduced[:, :4] - red_t) / scale))
    plain_red = dm.to_reduced(np.ascontiguousarray(plain.y.T))[:, :4]
    err_plain = float(np.max(np.abs(plain_red - red_t) / scale))
    print(f"error against a tight run (DOP853, 1e-11), relative to range: ours {err_ours:.2e}, "
          f"plain {err_plain:.2e}")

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
    print(f"speed-up: {ratio_plain:.1f}x over plain, {ratio_iosys:.1f}x over iosys")
    out = {
        "ours_wall_s": ours_wall,
        "plain_wall_s": plain_wall,
        "iosys_wall_s": iosys_wall,
        "ratio_plain": ratio_plain,
        "ratio_iosys": ratio_iosys,
        "rhs_evals": int(ours.stats["nfev"]),
        "max_abs_h": ours.max_abs_h,
        "err_ours_vs_tight": err_ours,
        "err_plain_vs_tight": err_plain,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
