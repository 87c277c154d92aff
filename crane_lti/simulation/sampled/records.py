"""What a sampled-data run records, and the :class:`SimulationResult` made from it.

:class:`Records` holds the signals of every sample (commands, applied and held
commands, lag states, saturation flags, measurements, controller states) and the
plant's states at the output times; :func:`sampled_result` turns them into a
:class:`~crane_lti.simulation.result.SimulationResult` with the signal groups
``commands``, ``applied``, ``saturated``, ``measured`` and ``controller_states``, and
:func:`finish` raises for a run that stopped early (with that partial result).
"""

from __future__ import annotations

import numpy as np

from crane_lti.errors import DivergenceError, SimulationError
from crane_lti.models.dependent import DEPENDENT_COORDS, DependentModel, batch_eval
from crane_lti.simulation.bounds import WallClock
from crane_lti.simulation.integrator import Status
from crane_lti.simulation.options import SimOptions
from crane_lti.simulation.result import SignalGroup, SimulationResult, SolverStats
from crane_lti.simulation.sampled.hardware import Hardware
from crane_lti.simulation.sampled.plant import stabilization
from crane_lti.simulation.sampled.timing import SampleGrid

__all__ = ["Records", "finish", "sampled_result"]


class Records:
    """The signals of every sample and the states at the output times (preallocated).

    Parameters
    ----------
    grid : SampleGrid
        Samples and output times.
    hw : Hardware
        Commands, sensors and controller states (the widths).
    n_state : int
        Size of the plant's state.
    """

    def __init__(self, grid: SampleGrid, hw: Hardware, n_state: int) -> None:
        n_k, m = grid.n_k, len(hw.commands)
        self.Y = np.empty((grid.te.size, n_state))
        self.n_out = 0
        self.CMD = np.empty((n_k, m))
        self.APP = np.empty((n_k, m))
        self.HELD = np.empty((n_k, m))
        self.LAG = np.empty((n_k, m))
        self.SAT = np.zeros((n_k, 2 * m), dtype=bool)
        self.MEAS = np.empty((n_k, len(hw.sensors.names)))
        self.XC = np.empty((n_k, len(hw.state_names)))

    def append(self, Y: np.ndarray) -> None:
        """Append states at the next output times."""
        n = Y.shape[0]
        self.Y[self.n_out:self.n_out + n] = Y
        self.n_out += n

    def put(self, k: int, y_meas, u_cmd, u_app, sat, rate, held, lag) -> None:
        """Record sample ``k``."""
        m = u_cmd.shape[0]
        self.MEAS[k] = y_meas
        self.CMD[k] = u_cmd
        self.APP[k] = u_app
        self.SAT[k, :m] = sat
        self.SAT[k, m:] = rate
        self.HELD[k] = held
        self.LAG[k] = lag


def sampled_result(model, hw: Hardware, grid: SampleGrid, rec: Records, stepper,
                   k_done: int, failure, method: str, extra: dict, opts: SimOptions,
                   wall: WallClock) -> SimulationResult:
    """The result of a run up to sample ``k_done`` (all of it when ``failure`` is None).

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The plant.
    hw, grid, rec : Hardware, SampleGrid, Records
        The run's hardware, time grid and records.
    stepper : CompiledStepper or ScipyStepper
        The plant's stepper (statistics, open-loop inputs at the outputs).
    k_done : int
        The last sample taken.
    failure : tuple or None
        ``(kind, time, message, violation)`` of a run that stopped early.
    method : str
        The method that ran.
    extra : dict
        Further statistics of the path.
    opts : SimOptions
        Bound options.
    wall : WallClock
        The run's wall clock.

    Returns
    -------
    SimulationResult
    """
    nk = k_done + 1
    T_out = grid.te[:rec.n_out]
    Y = np.ascontiguousarray(rec.Y[:rec.n_out])
    U = _plant_inputs(hw, grid, rec, stepper, nk, T_out)
    signals = _signals(hw, grid.T_s[:nk], rec, nk)
    st = stepper.stats
    dependent = isinstance(model, DependentModel)
    stats = SolverStats(
        method=method, nfev=st[0], nsteps=st[1], n_rejected=st[2],
        wall_time_s=wall.elapsed(),
        message=Status.SUCCESS.message if failure is None else failure[2],
        t_reached=opts.t1 if failure is None else float(failure[1]), rtol=opts.rtol,
        atol=opts.atol_given, max_step=opts.max_step,
        projection_iterations=st[3] if dependent else None, **extra)
    if dependent:
        _, _, a, b = stabilization(opts)
        Q = np.ascontiguousarray(Y[:, :9])
        QD = np.ascontiguousarray(Y[:, 9:])
        QDD, LAM, Hc, HD = batch_eval(Q, QD, np.ascontiguousarray(U), model.kernel_params, a, b)
        red = model.to_reduced(Y) if Y.shape[0] else np.empty((0, 8))
        return SimulationResult(t=T_out, q=Q, qdot=QD, qddot=QDD, coords=DEPENDENT_COORDS,
                                u=U, reduced=red, model="dependent", stats=stats,
                                params=model.params, lam=LAM, h=Hc, hdot=HD, signals=signals)
    n = model.n
    Q, QD = Y[:, :n], Y[:, n:]
    QDD = model.accelerations(Q, QD, U) if Q.shape[0] else np.empty((0, n))
    qf = model.full_coordinates(Q) if Q.shape[0] else np.empty((0, 4))
    qdf = np.concatenate([QD, np.zeros((QD.shape[0], 4 - n))], axis=1)
    return SimulationResult(t=T_out, q=Q, qdot=QD, qddot=QDD, coords=model.coords, u=U,
                            reduced=np.concatenate([qf, qdf], axis=1), model="reduced",
                            stats=stats, params=model.params, signals=signals)


def finish(result: SimulationResult, failure, opts: SimOptions) -> SimulationResult:
    """``result``, or the error of a run that stopped early (carrying it as partial)."""
    if failure is None:
        return result
    kind, t_f, msg, v = failure
    text = f"sampled-data loop stopped at t = {t_f:.6g} s of ({opts.t0}, {opts.t1}): {msg}"
    if kind == "diverged":
        raise DivergenceError(text, float(t_f), v[0], v[1], result)
    raise SimulationError(text, float(t_f), msg, result)


def _plant_inputs(hw: Hardware, grid: SampleGrid, rec: Records, stepper, nk: int,
                  T_out: np.ndarray) -> np.ndarray:
    """What reached the plant at the output times: open-loop plus held (lagged) commands."""
    T_s = grid.T_s
    seg = np.clip(np.searchsorted(T_s[:max(nk, 1)], T_out, side="right") - 1, 0,
                  max(nk - 1, 0))
    U = np.asarray(stepper.disturbance(T_out), dtype=float).reshape(-1, 4).copy()
    if nk:
        m = len(hw.commands)
        U[:, hw.cols] = hw.act.lag_output(rec.LAG[seg], rec.HELD[seg],
                                          T_out - T_s[seg]).reshape(-1, m) \
            if hw.has_lag else rec.HELD[seg]
    return U


def _signals(hw: Hardware, Tk: np.ndarray, rec: Records, nk: int) -> dict:
    ap = tuple(hw.act.names)
    signals = {
        "commands": SignalGroup(Tk, rec.CMD[:nk], tuple(f"{c}_cmd" for c in ap)),
        "applied": SignalGroup(Tk, rec.APP[:nk], tuple(f"{c}_applied" for c in ap)),
        "saturated": SignalGroup(Tk, rec.SAT[:nk], tuple(f"{c}_saturated" for c in ap)
                                 + tuple(f"{c}_rate_limited" for c in ap)),
        "measured": SignalGroup(Tk, rec.MEAS[:nk],
                                tuple(f"{s}_meas" for s in hw.sensors.names)),
    }
    if hw.state_names:
        signals["controller_states"] = SignalGroup(Tk, rec.XC[:nk], hw.state_names)
    return signals
