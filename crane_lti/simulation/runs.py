"""The run paths: the compiled integrator, and scipy's solvers step by step.

Both return a :class:`Run` (output times and states, a :class:`Status`, the time
reached and the statistics), store only the requested output times, and honour
``max_steps``. Neither raises on a solver failure: the front end turns a failed
:class:`Run` into a :class:`~crane_lti.errors.SimulationError` carrying the partial
result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau

from .integrator import TABLEAUS, Status, integrate
from .options import SimOptions

__all__ = ["Run", "RHSFailure", "run_compiled", "run_scipy"]

_SOLVERS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF, "LSODA": LSODA}


class RHSFailure(ArithmeticError):
    """Raised by a Python right-hand side that is singular or not finite."""


class Run(NamedTuple):
    """Output of one run path.

    Attributes
    ----------
    t : numpy.ndarray, shape (n_out,)
        Output times reached.
    y : numpy.ndarray, shape (n_out, n)
        States.
    status : Status
        Why it stopped.
    message : str
        The solver's message.
    t_reached : float
        Time reached [s] (never NaN).
    nfev, nsteps : int
        Right-hand-side evaluations, accepted steps.
    n_rejected : int or None
        Rejected steps, where the solver tells.
    njev, nlu : int or None
        Jacobians and LU decompositions (implicit methods).
    n_post : int
        Projection iterations.
    wall_time_s : float
        Integration time [s].
    """

    t: np.ndarray
    y: np.ndarray
    status: Status
    message: str
    t_reached: float
    nfev: int
    nsteps: int
    n_rejected: int | None
    njev: int | None
    nlu: int | None
    n_post: int
    wall_time_s: float


def run_compiled(rhs, post, args: tuple, y0: np.ndarray, opts: SimOptions) -> Run:
    """Integrate a compiled right-hand side with :func:`integrator.integrate`.

    Parameters
    ----------
    rhs, post : numba dispatcher or None
        Right-hand side and post-step map (see :mod:`crane_lti.simulation.integrator`).
    args : tuple
        Their arguments.
    y0 : numpy.ndarray
        Initial state.
    opts : SimOptions
        ``method`` must be ``"dopri5"`` or ``"dop853"``.

    Returns
    -------
    Run
    """
    tic = time.perf_counter()
    r = integrate(rhs, TABLEAUS[opts.method], y0, opts.t0, opts.t1, args, rtol=opts.rtol,
                  atol=opts.atol, t_eval=opts.t_eval, max_step=opts.max_step,
                  first_step=opts.first_step, max_steps=opts.max_steps, post=post)
    wall = time.perf_counter() - tic
    return Run(r.t, r.y, r.status, r.status.message, r.t_end, r.nfev, r.nsteps, r.n_rejected,
               None, None, r.n_post, wall)


def run_scipy(fun: Callable, y0: np.ndarray, method: str, opts: SimOptions) -> Run:
    """Step a scipy solver, storing only the output times, counting the steps.

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> dy``; may raise :class:`RHSFailure`.
    y0 : numpy.ndarray
        Initial state.
    method : str
        A scipy method of :data:`~crane_lti.simulation.options.SCIPY_METHODS`.
    opts : SimOptions
        Options.

    Returns
    -------
    Run
    """
    kw = dict(rtol=opts.rtol, atol=opts.atol, max_step=opts.max_step)
    if opts.first_step is not None:
        kw["first_step"] = opts.first_step
    tic = time.perf_counter()
    te = opts.t_eval
    explicit = method in ("RK45", "DOP853")
    ts: list = []
    ys: list = []
    status, message = Status.SUCCESS, "the solver reached the end of the time span"
    nsteps, nrej = 0, 0
    try:
        solver = _SOLVERS[method](fun, opts.t0, y0, opts.t1, **kw)
    except RHSFailure as err:
        return Run(np.empty(0), np.empty((0, y0.size)), Status.RHS_FAILED, str(err), opts.t0,
                   1, 0, 0, None, None, 0, time.perf_counter() - tic)
    if te is None:
        ts.append(np.array([opts.t0]))
        ys.append(np.array(y0, dtype=float)[None])
        i_eval = 0
    else:
        i_eval = int(np.searchsorted(te, opts.t0, side="right"))
        ts.append(te[:i_eval])
        ys.append(np.tile(np.asarray(y0, dtype=float), (i_eval, 1)))
    while solver.status == "running":
        if nsteps + nrej >= opts.max_steps:
            status, message = Status.MAX_STEPS, Status.MAX_STEPS.message
            break
        nf = solver.nfev
        try:
            msg = solver.step()
        except (RHSFailure, np.linalg.LinAlgError) as err:
            status, message = Status.RHS_FAILED, str(err)
            break
        if solver.status == "failed":
            status, message = Status.STEP_TOO_SMALL, str(msg)
            break
        nsteps += 1
        if explicit:
            nrej += (solver.nfev - nf) // solver.n_stages - 1
        if te is None:
            ts.append(np.array([solver.t]))
            ys.append(solver.y.copy()[None])
        else:
            j = int(np.searchsorted(te, solver.t, side="right"))
            if j > i_eval:
                ts.append(te[i_eval:j])
                ys.append(np.atleast_2d(solver.dense_output()(te[i_eval:j]).T))
                i_eval = j
    wall = time.perf_counter() - tic
    T = np.concatenate(ts)
    Y = np.concatenate(ys, axis=0)
    if status is Status.SUCCESS and te is not None and T.size != te.size:
        status, message = Status.OUTPUT_MISSED, Status.OUTPUT_MISSED.message
    return Run(T, Y, status, message, float(solver.t), int(solver.nfev), nsteps,
               nrej if explicit else None, int(solver.njev), int(solver.nlu), 0, wall)
