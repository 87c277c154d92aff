"""Synthesis script: constrained MPC for the load-motion compensation pose.

Builds the MPC of :mod:`crane_lti.controllers.mpc` at the compensation pose
(``th2 = 0.3 rad``, ``s = 22 m``, trimmed with :func:`crane_lti.trim` at the mean
wave force 5e7 N at H1 and H2), on the linearization sampled at ``Ts = 0.1 s``
(:func:`control.sample_system`, zero-order hold on M and F) and augmented with a
harmonic model of each wave force at 0.2 rad/s (the report's sin^2 forces are a mean
and a 0.2 rad/s component); the states are estimated by a discrete Kalman filter in
filter form (gain from :func:`control.dlqe`). The controller is saved as JSON
(:func:`~crane_lti.controllers.files.save_controller`, with the plant description, so
that ``crane-lti validate`` loads it with the plant checks).

Then, on the LINEAR sampled plant driven by the report's waves (exactly: the wave
exosystem is part of the sampled model, started at the waves' phase) with the
scenario's sensor noise, it compares the MPC and the clipped linear design (the
MPC's unconstrained first move with the same estimator, clipped) at the torque
limits |M| <= 2e8, 1e8, 7e7, 5e7 N m (|F| <= 3e7 N): attenuation
``20 log10(RMS_open |P - P_mean| / RMS_closed |P - P_ref|)`` over 300-600 s, with
``P = C_P x`` the linearized load point.

Run: ``python examples/design_mpc.py [--out FILE] [--t-end 600] [--limits 2e8,1e8]``;
last line JSON.
"""

from __future__ import annotations

import argparse
import json
import time

import control
import numpy as np

from crane_lti.controllers import MAX_DEVIATION, LoopContext
from crane_lti.controllers.files import save_controller
from crane_lti.controllers.mpc import MPC, MPCSettings
from crane_lti.controllers.robust import trimmed_linearization

TS = 0.1  # s
TH2, S = 0.3, 22.0  # rad, m: the compensation pose
WAVE_MEAN = 5e7  # N: mean of 1e8 sin^2(.)
OMEGA = 0.2  # rad/s: the sin^2 forces' harmonic
MEASURED = ("y1", "th1", "th2", "s")
COMMANDS = ("M", "F")
NOISE = np.array([0.01, 3e-4, 1e-4, 1e-3])  # m, rad, rad, m (scenario sensor noise)
F_LIMIT = 3e7  # N
TORQUE_LIMITS = (2e8, 1e8, 7e7, 5e7)  # N m
P_WEIGHT = 0.01  # m: load-point deviation weighted like the full torque range


def sampled_model(lin):
    """Sampled plant augmented with a harmonic oscillator per wave force.

    States: the 8 crane states, then ``(d_i, d_i'/omega)`` for Fw1 and Fw2
    (``d_i`` the force deviation from the mean). Exact for harmonic forces.

    Parameters
    ----------
    lin : LinearModel
        Linearization at the trim.

    Returns
    -------
    control.StateSpace
        Discrete (``TS``), inputs M, F; outputs the measured signals, then xP, yP.
    """
    n = lin.A.shape[0]
    Bw = lin.B[:, [0, 1]]
    osc = np.array([[0.0, OMEGA], [-OMEGA, 0.0]])
    Sx = np.kron(np.eye(2), osc)
    Cw = np.kron(np.eye(2), np.array([[1.0, 0.0]]))  # force deviations from the exosystem
    A = np.block([[lin.A, Bw @ Cw], [np.zeros((4, n)), Sx]])
    B = np.vstack([lin.B[:, [2, 3]], np.zeros((4, 2))])
    C = np.hstack([lin.output_matrix(list(MEASURED) + ["xP", "yP"]), np.zeros((6, 4))])
    states = list(lin.states) + ["Fw1_c", "Fw1_s", "Fw2_c", "Fw2_s"]
    sysc = control.ss(A, B, C, 0, states=states, inputs=list(COMMANDS),
                      outputs=list(MEASURED) + ["xP", "yP"])
    return control.sample_system(sysc, TS)


def design(limit_M: float = 2e8, N: int = 20):
    """The MPC and its data for one torque limit.

    Parameters
    ----------
    limit_M : float
        Torque limit |M| [N m] on the total command.
    N : int
        Horizon.

    Returns
    -------
    mpc : MPC
    data : dict
        ``lin``, ``sysd``, ``CP`` (load point rows), ``x_waves`` (exosystem state of
        the report's waves at t = 0).
    """
    lin = trimmed_linearization(th2=TH2, s=S, wave_force=WAVE_MEAN)
    sysd = sampled_model(lin)
    A, B = sysd.A, sysd.B
    C = sysd.C[:4]
    CP = sysd.C[4:]
    n = A.shape[0]
    Q = np.zeros((n, n))
    Q[:8, :8] = CP[:, :8].T @ CP[:, :8] / P_WEIGHT**2 + 1e-6 * np.eye(8)
    R = np.diag([1.0 / 2e8**2, 1.0 / F_LIMIT**2])
    # Kalman filter: small plant noise, random-walk drift of the wave oscillator states
    W = np.diag([1e-8] * 8 + [(2e5) ** 2] * 4)
    V = np.diag(NOISE**2)
    # solved in scaled states x = T x_s (the SI matrices span 1e-10 .. 1e7)
    T = np.array([MAX_DEVIATION[s] for s in lin.states] + [1e7] * 4)
    As, Cs, Ws = A / T[:, None] * T[None, :], C * T[None, :], W / np.outer(T, T)
    Lps, Ps, _ = control.dlqe(As, np.eye(n), Cs, Ws, V)
    Lfs = Ps @ Cs.T @ np.linalg.inv(Cs @ Ps @ Cs.T + V)  # filter (current) form
    if not np.allclose(As @ Lfs, Lps, rtol=1e-6, atol=1e-9 * np.abs(Lps).max()):
        raise RuntimeError("filter and predictor Kalman gains disagree (A L_f != L_p)")
    Lf = Lfs * T[:, None]
    u_op = lin.u0[2:]
    settings = MPCSettings(horizon=N, n_regulated=8, u_min=[-limit_M, -F_LIMIT],
                           u_max=[limit_M, F_LIMIT])
    mpc = MPC(A, B, Q, R, Ts=TS, measured=MEASURED, commands=COMMANDS, C=C, L=Lf,
              u_op=u_op, y_op=lin.q0, state_names=list(sysd.state_labels), settings=settings)
    x_waves = np.zeros(n)
    x_waves[8:] = [0.0, WAVE_MEAN, -WAVE_MEAN, 0.0]  # Fw1 - mean = 5e7 sin, Fw2 = -5e7 cos
    return mpc, {"lin": lin, "sysd": sysd, "CP": CP, "x_waves": x_waves}


def run_linear(controller, data, t_end: float = 600.0, limits=None, seed: int = 1):
    """Closed loop (or open loop with ``controller=None``) on the linear sampled plant.

    Parameters
    ----------
    controller : DiscreteController or None
        The controller (None: M, F held at trim).
    data : dict
        From :func:`design`.
    t_end : float
        Duration [s].
    limits : array_like, optional
        Saturation of the total command (default ``(2e8, 3e7)``).
    seed : int
        Seed of the sensor noise.

    Returns
    -------
    dict
        ``t``, ``P`` (samples, 2), ``u`` (applied commands), ``wall`` [s].
    """
    sysd, CP = data["sysd"], data["CP"]
    A, B, C = sysd.A, sysd.B, sysd.C[:4]
    lin = data["lin"]
    u_op, y_op = lin.u0[2:], lin.q0
    limits = np.array([2e8, F_LIMIT]) if limits is None else np.asarray(limits, float)
    steps = int(round(t_end / TS))
    rng = np.random.default_rng(seed)
    noise = rng.normal(size=(steps, 4)) * NOISE
    x = data["x_waves"].copy()
    u_applied = u_op.copy()
    P = np.empty((steps, 2))
    U = np.empty((steps, 2))
    if controller is not None:
        controller.reset(LoopContext(Ts=TS, t0=0.0, measured=MEASURED, commands=COMMANDS,
                                     u_initial=u_op))
    t0 = time.perf_counter()
    for k in range(steps):
        P[k] = CP @ x
        if controller is None:
            u = u_op
        else:
            y = y_op + C @ x + noise[k]
            u = np.clip(controller.update(k, y, u_applied), -limits, limits)
        U[k] = u
        x = A @ x + B @ (u - u_op)
        u_applied = u
    return {"t": np.arange(steps) * TS, "P": P, "u": U, "wall": time.perf_counter() - t0}


def attenuation_db(open_run, closed_run, window=(300.0, 600.0)) -> float:
    """``20 log10(RMS |P - P_mean| open / RMS |P - P_ref| closed)`` over a window.

    Parameters
    ----------
    open_run, closed_run : dict
        From :func:`run_linear`.
    window : (float, float)
        Time window [s].
    """
    def sel(r):
        t = r["t"]
        return r["P"][(t >= window[0]) & (t < window[1])]

    po = sel(open_run)
    rms_open = np.sqrt(np.mean(np.sum((po - po.mean(axis=0)) ** 2, axis=1)))
    pc = sel(closed_run)
    rms_closed = np.sqrt(np.mean(np.sum(pc**2, axis=1)))
    return float(20 * np.log10(rms_open / rms_closed))


def main(argv=None) -> dict:
    """Design, save, and compare MPC with the clipped linear design.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="mpc_compensation.json", help="controller file (JSON)")
    ap.add_argument("--t-end", type=float, default=600.0, help="run length [s]")
    ap.add_argument("--limits", default=",".join(f"{v:g}" for v in TORQUE_LIMITS),
                    help="torque limits [N m], comma separated")
    args = ap.parse_args(argv)
    limits_M = [float(v) for v in args.limits.split(",")]
    mpc, data = design(2e8)
    save_controller(mpc, args.out, plant=data["lin"])
    window = (args.t_end / 2, args.t_end)
    open_run = run_linear(None, data, args.t_end)
    rows = []
    for lim in limits_M:
        mpc, data = design(lim)
        lims = np.array([lim, F_LIMIT])
        r_mpc = run_linear(mpc, data, args.t_end, lims)
        stats = mpc.solve_stats()
        r_lin = run_linear(mpc.clipped_linear(), data, args.t_end, lims)
        row = {
            "limit_M": lim,
            "attenuation_db_mpc": attenuation_db(open_run, r_mpc, window),
            "attenuation_db_linear": attenuation_db(open_run, r_lin, window),
            "peak_M_mpc": float(np.abs(r_mpc["u"][:, 0]).max()),
            "peak_M_linear": float(np.abs(r_lin["u"][:, 0]).max()),
            "solve_ms_median": stats["median_ms"], "solve_ms_p99": stats["p99_ms"],
            "failures": stats["failures"], "wall_mpc_s": r_mpc["wall"],
        }
        rows.append(row)
        print(f"|M| <= {lim:8.3g} N m: MPC {row['attenuation_db_mpc']:6.2f} dB, clipped "
              f"linear {row['attenuation_db_linear']:6.2f} dB; solve median "
              f"{row['solve_ms_median']:.3f} ms, p99 {row['solve_ms_p99']:.3f} ms")
    out = {"controller_file": args.out, "t_end": args.t_end, "window": list(window),
           "cases": rows}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
