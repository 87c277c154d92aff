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

from crane_lti.errors import InputError
from crane_lti.simulation.bounds import STEP_CHUNK, WallClock
from crane_lti.simulation.integrator import TABLEAUS, Status, integrate
from crane_lti.simulation.options import GUARD_CHUNKS, SimOptions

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
    violation : (str, float) or None
        The signal and value that left the envelope (status DIVERGED).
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
    violation: tuple[str, float] | None = None


def _envelope(opts: SimOptions, reduce, T: np.ndarray, Y: np.ndarray):
    """The first row of states Y at times T (in order) outside the envelope.

    Returns None, or ``(status, message, violation, k)``.
    """
    if opts.envelope is None:
        return None
    for k, y in enumerate(Y):
        v = opts.envelope.violation(reduce(y))
        if v is not None:
            return (Status.DIVERGED, f"{v[0]} = {v[1]:.6g} left the envelope at "
                    f"t = {T[k]:.6g} s", v, k)
    return None


def _clock(wall: WallClock, t: float):
    """``(status, message, None, -1)`` once the wall-time limit is passed, else None."""
    if wall.timed and wall.over():
        return (Status.WALL_TIME, wall.message(t), None, -1)
    return None


def run_compiled(rhs, post, args: tuple, y0: np.ndarray, opts: SimOptions,
                 reduce=None, guard=None, wall: WallClock | None = None) -> Run:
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
    reduce : callable, optional
        ``reduce(y) -> (y1, th1, th2, s, rates)`` (Python), to name the violation.
    guard : numba dispatcher, optional
        ``guard(t, y, args, limits) -> bool``, the compiled envelope check of this
        right-hand side (called at every accepted step with ``opts.envelope.limits``);
        required when ``opts.envelope`` is set.
    wall : WallClock, optional
        The run's wall clock (default: started here, with ``opts.max_wall_time_s``).

    Returns
    -------
    Run

    Notes
    -----
    With a wall-time limit the span is integrated in :data:`GUARD_CHUNKS` chunks, and
    each chunk in calls of at most :data:`~crane_lti.simulation.bounds.STEP_CHUNK`
    steps (continuing the state and the step size), the clock checked after each call.
    """
    tab = TABLEAUS[opts.method]
    env = opts.envelope
    if env is not None and guard is None:
        raise ValueError("an envelope on the compiled path needs the compiled guard")
    wall = WallClock(opts.max_wall_time_s) if wall is None else wall
    kw = dict(rtol=opts.rtol, atol=opts.atol_array, max_step=opts.max_step, post=post,
              guard=None if env is None else guard,
              limits=None if env is None else env.limits)
    tic = time.perf_counter()

    def violation(r):
        if r.status is not Status.DIVERGED:
            return None, r.status.message
        v = env.violation(reduce(r.y_end))
        return v, f"{v[0]} = {v[1]:.6g} left the envelope at t = {r.t_end:.6g} s"

    if not wall.timed:
        r = integrate(rhs, tab, y0, opts.t0, opts.t1, args, t_eval=opts.t_eval,
                      first_step=opts.first_step, max_steps=opts.max_steps, **kw)
        wall_s = time.perf_counter() - tic
        v, message = violation(r)
        return Run(r.t, r.y, r.status, message, r.t_end, r.nfev, r.nsteps,
                   r.n_rejected, None, None, r.n_post, wall_s, v)
    run = _chunked(lambda y, a, b, want, h, n: integrate(
        rhs, tab, y, a, b, args, t_eval=want, first_step=h, max_steps=n, **kw),
        y0, opts, wall)
    T, Y, status, t_end, stats, last = run
    message = status.message
    v = None
    if status is Status.WALL_TIME:
        message = wall.message(t_end)
    elif status is not Status.SUCCESS:
        v, message = violation(last)
    return Run(T, Y, status, message, t_end, *stats[:3], None, None, stats[3],
               time.perf_counter() - tic, v)


def _chunked(call, y0: np.ndarray, opts: SimOptions, wall: WallClock):
    """The span in :data:`GUARD_CHUNKS` chunks of calls of at most ``STEP_CHUNK`` steps.

    ``call(y, a, b, want, first_step, max_steps)`` integrates from ``a`` to ``b``. The
    clock is checked after every call. Returns ``(T, Y, status, t_end, [nfev, nsteps,
    nrej, npost], last result)``.
    """
    edges = np.linspace(opts.t0, opts.t1, GUARD_CHUNKS + 1)
    te = opts.t_eval
    ts, ys = [], []
    y, h, a = np.asarray(y0, dtype=float), opts.first_step, opts.t0
    st = [0, 0, 0, 0]
    status, k, r = Status.SUCCESS, 0, None
    while k < GUARD_CHUNKS:
        b, first = edges[k + 1], not ts  # outputs at t0 once
        want = None
        if te is not None:
            want = np.union1d(te[((te > a) | (first & (te >= a))) & (te <= b)], [b])
        left = opts.max_steps - st[1] - st[2]
        r = call(y, a, b, want, h, min(left, STEP_CHUNK))
        st = [st[0] + r.nfev, st[1] + r.nsteps, st[2] + r.n_rejected, st[3] + r.n_post]
        T, Y = r.t, r.y
        if te is None:
            T, Y = (T, Y) if first else (T[1:], Y[1:])
        else:
            keep = np.isin(T, te)
            T, Y = T[keep], Y[keep]
        ts.append(T)
        ys.append(Y)
        more = r.status is Status.MAX_STEPS and st[1] + st[2] < opts.max_steps
        if r.status is not Status.SUCCESS and not more:
            status = r.status
            break
        if wall.over():
            status = Status.WALL_TIME
            break
        y, h, a = r.y_end, r.h_next, r.t_end
        k += 0 if more else 1
    return np.concatenate(ts), np.concatenate(ys, axis=0), status, r.t_end, st, r


def _initial_outputs(te, t0: float, y0, ts: list, ys: list) -> int:
    """Append the outputs at ``t0`` (all of them: the initial state); their count."""
    if te is None:
        ts.append(np.array([t0]))
        ys.append(np.array(y0, dtype=float)[None])
        return 0
    i_eval = int(np.searchsorted(te, t0, side="right"))
    ts.append(te[:i_eval])
    ys.append(np.tile(np.asarray(y0, dtype=float), (i_eval, 1)))
    return i_eval


def _guard_step(opts: SimOptions, reduce, solver, ts: list, ys: list, n_before: int,
                wall: WallClock):
    """The envelope and the clock after a step (outputs since ``n_before`` and its end).

    Returns None, or ``(status, message, violation, t_stop)``; an output outside the
    envelope cuts the stored outputs there.
    """
    T_new = np.concatenate(ts[n_before:] + [np.array([solver.t])])
    Y_new = np.concatenate(ys[n_before:] + [solver.y[None]], axis=0)
    g = _envelope(opts, reduce, T_new, Y_new) or _clock(wall, solver.t)
    if g is None:
        return None
    status, message, violation, k_bad = g
    t_stop = float(solver.t)
    if 0 <= k_bad < T_new.size - 1:  # an output was outside: stop there
        t_stop = float(T_new[k_bad])
        del ts[n_before:], ys[n_before:]
        ts.append(T_new[:k_bad + 1])
        ys.append(Y_new[:k_bad + 1])
    return status, message, violation, t_stop


def run_scipy(fun: Callable, y0: np.ndarray, method: str, opts: SimOptions,
              reduce=None, wall: WallClock | None = None) -> Run:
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
    reduce : callable, optional
        ``reduce(y) -> (y1, th1, th2, s, rates)`` for the envelope (checked on the
        initial state and after every step).
    wall : WallClock, optional
        The run's wall clock, checked after every step (default: started here, with
        ``opts.max_wall_time_s``).

    Returns
    -------
    Run
    """
    wall = WallClock(opts.max_wall_time_s) if wall is None else wall
    kw = dict(rtol=opts.rtol, atol=opts.atol_array, max_step=opts.max_step)
    if opts.first_step is not None:
        kw["first_step"] = opts.first_step
    tic = time.perf_counter()
    te = opts.t_eval
    explicit = method in ("RK45", "DOP853")
    ts: list = []
    ys: list = []
    status, message = Status.SUCCESS, "the solver reached the end of the time span"
    nsteps, nrej, violation, t_stop = 0, 0, None, opts.t0
    try:
        solver = _SOLVERS[method](fun, opts.t0, y0, opts.t1, **kw)
    except RHSFailure as err:
        return Run(np.empty(0), np.empty((0, y0.size)), Status.RHS_FAILED, str(err), opts.t0,
                   1, 0, 0, None, None, 0, time.perf_counter() - tic)
    g0 = _envelope(opts, reduce, np.array([opts.t0]), np.asarray(y0, dtype=float)[None])
    if g0 is not None:
        return Run(np.array([opts.t0]), np.asarray(y0, dtype=float)[None], g0[0], g0[1],
                   opts.t0, int(solver.nfev), 0, 0, None, None, 0,
                   time.perf_counter() - tic, g0[2])
    i_eval = _initial_outputs(te, opts.t0, y0, ts, ys)
    while solver.status == "running":
        if nsteps + nrej >= opts.max_steps:
            status, message = Status.MAX_STEPS, Status.MAX_STEPS.message
            break
        nf = solver.nfev
        try:
            msg = solver.step()
        except InputError:
            raise
        except (RHSFailure, np.linalg.LinAlgError) as err:
            status, message = Status.RHS_FAILED, str(err)
            break
        except ValueError as err:  # scipy's LU of a non-finite Jacobian (implicit methods)
            status, message = Status.RHS_FAILED, f"the solver failed: {err}"
            break
        if solver.status == "failed":
            status, message = Status.STEP_TOO_SMALL, str(msg)
            break
        nsteps += 1
        if explicit:
            nrej += (solver.nfev - nf) // solver.n_stages - 1
        n_before = len(ts)
        if te is None:
            ts.append(np.array([solver.t]))
            ys.append(solver.y.copy()[None])
        else:
            j = int(np.searchsorted(te, solver.t, side="right"))
            if j > i_eval:
                ts.append(te[i_eval:j])
                ys.append(np.atleast_2d(solver.dense_output()(te[i_eval:j]).T))
                i_eval = j
        if opts.guarded:
            g = _guard_step(opts, reduce, solver, ts, ys, n_before, wall)
            if g is not None:
                status, message, violation, t_stop = g
                break
    wall_s = time.perf_counter() - tic
    T = np.concatenate(ts)
    Y = np.concatenate(ys, axis=0)
    if status is Status.SUCCESS and te is not None and T.size != te.size:
        status, message = Status.OUTPUT_MISSED, Status.OUTPUT_MISSED.message
    t_reached = t_stop if violation is not None else float(solver.t)
    return Run(T, Y, status, message, t_reached, int(solver.nfev), nsteps,
               nrej if explicit else None, int(solver.njev), int(solver.nlu), 0, wall_s,
               violation)
