"""The per-period steppers of the sampled-data loop: compiled and scipy.

Both integrate the plant over one sample period ``[t_k, t_k+1)`` with the open-loop
inputs plus the held (and lagged) command, and return a :class:`Step`:

* :class:`CompiledStepper`: the dependent model through the compiled integrator loop
  of :func:`sampled_rhs` (:func:`~crane_lti.simulation.integrator.compiled_loop`), one
  call per period continuing the step size, the wave forces on the run's input grid
  and the held command and its exact lag in compiled code: no Python inside a period.
  :func:`warmup` compiles (or loads from the cache) the loop once per process and
  returns the compiled specialization's entry point (no argument typing per period).
* :class:`ScipyStepper`: any model through a scipy solver
  (:func:`~crane_lti.simulation.runs.run_scipy`), one run per period, the exact inputs.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numba import njit

from crane_lti.models.dependent import DependentModel, state_rhs, to_reduced_kernel
from crane_lti.simulation.bounds import STEP_CHUNK, WallClock
from crane_lti.simulation.inputs import InputGrid, Inputs, interp_inputs
from crane_lti.simulation.integrator import TABLEAUS, Status, compiled_loop
from crane_lti.simulation.options import NO_LIMITS, SimOptions
from crane_lti.simulation.rhs import dependent_args, dependent_guard, dependent_project
from crane_lti.simulation.runs import RHSFailure, run_scipy
from crane_lti.simulation.sampled.hardware import REDUCED_NAMES

__all__ = ["sampled_rhs"]


@njit(cache=True)
def sampled_rhs(t, y, args, dy):  # pragma: no cover - compiled
    """The dependent model with gridded open-loop inputs and a held, lagged command.

    ``args`` is :func:`~crane_lti.simulation.rhs.dependent_args` plus slot 8, the hold
    ``H`` (5, 4): row 0 marks commanded inputs (1), row 1 the held command ``u_c``,
    row 2 the lag output at the sample ``u_a(t_k)``, row 3 ``1 / tau`` (0: no lag),
    ``H[4, 0] = t_k``. A commanded input is ``u_c + (u_a(t_k) - u_c) exp(-(t - t_k) /
    tau)`` (:meth:`~crane_lti.validation.Actuators.lag_output`).
    """
    u = args[7]
    interp_inputs(t, args[3], args[4], args[5], u)
    H = args[8]
    for j in range(4):
        if H[0, j] != 0.0:
            if H[3, j] > 0.0:
                u[j] = H[1, j] + (H[2, j] - H[1, j]) * math.exp(-(t - H[4, 0]) * H[3, j])
            else:
                u[j] = H[1, j]
    return state_rhs(y, u, args[0], args[1], args[2], dy)


_WARM: dict = {}


def warmup(P: np.ndarray, method: str, project: bool):
    """Compile (or load from the cache) the integrator loop of :func:`sampled_rhs` once
    per process; returns the callable of the compiled specialization.

    Parameters
    ----------
    P : numpy.ndarray
        Kernel parameters of a dependent model (for the example call).
    method : str
        ``"dopri5"`` or ``"dop853"``.
    project : bool
        Whether the loop projects after every step.

    Returns
    -------
    callable
        The entry point of the compiled specialization (or the dispatcher).
    """
    key = (method, project)
    if key in _WARM:
        return _WARM[key]
    y = DependentModel().from_reduced(np.array([0.0, 0.0, 0.0, 20.0]))
    grid = InputGrid.constant(np.zeros(4), 0.0, 1e-3)
    args = dependent_args(P, 10.0, 1.0, grid) + (np.zeros((5, 4)),)
    run = compiled_loop(sampled_rhs, dependent_project if project else None, dependent_guard)
    call = None
    for te in (np.empty(0), np.array([5e-4])):
        example = (project, TABLEAUS[method], y, 0.0, 1e-3, te, args, 1e-6,
                   np.full(18, 1e-6), np.inf, 0.0, 100, NO_LIMITS)
        run(*example)
        # the compiled specialization itself: calling it skips numba's typing of the
        # arguments on every sample period, the same code
        try:
            sig = tuple(run.typeof_pyval(v) for v in example)
            call = run.overloads[sig].entry_point
        except (AttributeError, KeyError):  # pragma: no cover - numba internals moved
            call = run
    _WARM[key] = call
    return call


class Step:
    """One period's outcome: outputs inside, end state, status.

    Parameters
    ----------
    y : numpy.ndarray
        States at the output times inside the period.
    y_end : numpy.ndarray
        State at the period's end (or where the run stopped).
    status : Status
        Why it stopped.
    t_reached : float
        Time reached [s].
    message : str
        The reason, for a failure.
    violation : (str, float), optional
        The signal and value that left the envelope.
    """

    __slots__ = ("y", "y_end", "status", "t_reached", "message", "violation")

    def __init__(self, y, y_end, status, t_reached, message, violation=None):
        self.y, self.y_end, self.status = y, y_end, status
        self.t_reached, self.message, self.violation = t_reached, message, violation


class CompiledStepper:
    """The dependent model through the compiled integrator, one call per period.

    Parameters
    ----------
    P : numpy.ndarray
        Kernel parameters of the dependent model.
    a, b : float
        Baumgarte parameters in the right-hand side (0, 0 without).
    grid : InputGrid
        The open-loop inputs on the run's grid.
    cols : list of int
        The commanded plant inputs, in actuator order.
    inv_tau : numpy.ndarray
        ``1 / tau`` of the actuator lags (0: none).
    method : str
        ``"dopri5"`` or ``"dop853"``.
    opts : SimOptions
        Bound options.
    project : bool
        Project after every step.
    wall : WallClock, optional
        The run's wall clock: with a limit, a period is integrated in calls of at most
        ``STEP_CHUNK`` steps (continuing the state and the step size), the clock
        checked after each.
    """

    def __init__(self, P, a, b, grid: InputGrid, cols, inv_tau, method: str,
                 opts: SimOptions, project: bool, wall: WallClock | None = None) -> None:
        H = np.zeros((5, 4))
        H[0, cols] = 1.0
        H[3, cols] = inv_tau
        self.call = warmup(P, method, project)
        self.tab, self.H, self.opts, self.project = TABLEAUS[method], H, opts, project
        self.args = dependent_args(P, a, b, grid, opts.projection_tol) + (H,)
        # the commanded columns, as a slice when contiguous (cheaper assignment)
        contiguous = list(cols) == list(range(cols[0], cols[0] + len(cols)))
        self.cols = slice(cols[0], cols[0] + len(cols)) if contiguous else cols
        self.h = 0.0 if opts.first_step is None else float(opts.first_step)
        self.atol = np.ascontiguousarray(np.broadcast_to(opts.atol_array, (18,)), dtype=float)
        self.none = np.empty(0)
        self.stats = [0, 0, 0, 0]
        self.env = opts.envelope
        # the compiled guard checks the envelope after every accepted step
        self.limits = NO_LIMITS if self.env is None else self.env.limits
        self.reduce = reduce_dependent
        self.wall = WallClock(np.inf) if wall is None else wall

    def disturbance(self, T: np.ndarray) -> np.ndarray:
        """The open-loop inputs at times T (from the grid)."""
        g = self.args
        out = np.empty((T.size, 4))
        for i, t in enumerate(T):
            interp_inputs(t, g[3], g[4], g[5], out[i])
        return out

    def step(self, y, ta, tb, inner, held, lag, first) -> Step:
        """Integrate from ``ta`` to ``tb`` with ``held`` (and ``lag``) on the commands."""
        H, c = self.H, self.cols
        H[1, c] = held
        H[2, c] = lag
        H[4, 0] = ta
        Yi, status, t_end, y_end = self._integrate(y, float(ta), float(tb), inner)
        if status is Status.WALL_TIME:
            return Step(Yi, y_end, status, t_end, self.wall.message(t_end))
        if status is not Status.SUCCESS:
            return self._failed(Yi, y_end, status, t_end)
        if self.env is not None and inner.size:
            for j in range(inner.size):
                v = self.env.violation(reduce_dependent(Yi[j]))
                if v is not None:
                    return Step(Yi[:j + 1], Yi[j], Status.DIVERGED, float(inner[j]),
                                f"{v[0]} = {v[1]:.6g} left the envelope at "
                                f"t = {inner[j]:.6g} s", v)
        return Step(Yi, y_end, Status.SUCCESS, tb, "")

    def _integrate(self, y, ta: float, tb: float, inner: np.ndarray):
        """The compiled calls of one period: ``(outputs inside, status, t_end, y_end)``.

        One call, or with a wall-time limit calls of at most ``STEP_CHUNK`` steps with
        the clock checked between them (the same steps).
        """
        o, st = self.opts, self.stats
        timed = self.wall.timed
        parts = []
        while True:
            left = int(o.max_steps - st[1] - st[2])
            T, Yo, status, t_end, y_end, h_next, nfev, nsteps, nrej, npost = self.call(
                self.project, self.tab, y, ta, tb, inner if inner.size else self.none,
                self.args, o.rtol, self.atol, o.max_step, self.h,
                min(left, STEP_CHUNK) if timed else left, self.limits)
            st[0] += nfev
            st[1] += nsteps
            st[2] += nrej
            st[3] += npost
            self.h = h_next
            parts.append(Yo if inner.size else Yo[:0])
            status, t_end = Status(int(status)), float(t_end)
            more = timed and status is Status.MAX_STEPS and st[1] + st[2] < o.max_steps
            if more and self.wall.over():  # (the loop checks the clock at every sample)
                status = Status.WALL_TIME
            if not more or status is Status.WALL_TIME:
                break
            y, ta, inner = y_end, t_end, inner[inner > t_end]
        Yi = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=0)
        return Yi, status, t_end, y_end

    def _failed(self, Yi, y_end, status: Status, t_end: float) -> Step:
        if status is not Status.DIVERGED:
            return Step(Yi, y_end, status, t_end, status.message)
        red = reduce_dependent(y_end)
        v = None if self.env is None else self.env.violation(red)
        if v is None:  # no envelope: only a non-finite state trips the guard
            i = int(np.argmax(~np.isfinite(red)))
            v = (REDUCED_NAMES[i], float(red[i]))
        return Step(Yi, y_end, status, t_end,
                    f"{v[0]} = {v[1]:.6g} left the envelope at t = {t_end:.6g} s", v)


class ScipyStepper:
    """Any model through a scipy solver (:func:`run_scipy`), one run per period.

    Parameters
    ----------
    deriv : callable
        ``deriv(x, u) -> dx`` of the plant.
    inp : Inputs
        The open-loop inputs (exact).
    cols : list of int
        The commanded plant inputs, in actuator order.
    inv_tau : numpy.ndarray
        ``1 / tau`` of the actuator lags (0: none).
    method : str
        A scipy method.
    opts : SimOptions
        Bound options.
    reduce : callable
        ``reduce(x) -> (y1, th1, th2, s, rates)`` of the plant's state.
    wall : WallClock, optional
        The run's wall clock (checked after every step when there is a limit).
    """

    def __init__(self, deriv, inp: Inputs, cols, inv_tau, method: str, opts: SimOptions,
                 reduce, wall: WallClock | None = None) -> None:
        self.deriv, self.inp, self.cols, self.inv_tau = deriv, inp, cols, inv_tau
        self.method, self.opts, self.reduce = method, opts, reduce
        self.stats = [0, 0, 0, 0]
        self.wall = WallClock(opts.max_wall_time_s) if wall is None else wall

    def disturbance(self, T: np.ndarray) -> np.ndarray:
        """The open-loop inputs at times T (exact)."""
        return self.inp.sample(np.asarray(T, dtype=float)) if T.size else np.empty((0, 4))

    def step(self, y, ta, tb, inner, held, lag, first) -> Step:
        """Integrate from ``ta`` to ``tb`` with ``held`` (and ``lag``) on the commands."""
        cols, inv_tau, value, deriv = self.cols, self.inv_tau, self.inp.value, self.deriv
        lagged = inv_tau > 0

        def fun(t, x):
            u = value(t).copy()
            u[cols] = held + np.where(lagged, (lag - held) * np.exp(-(t - ta) * inv_tau), 0.0)
            return deriv(x, u)

        o = self.opts
        st = self.stats
        te = np.append(inner, tb)
        oseg = replace(o, t0=ta, t1=tb, t_eval=te, first_step=o.first_step if first else None,
                       max_steps=max(o.max_steps - st[1] - (st[2] or 0), 1))
        run = run_scipy(fun, np.asarray(y, dtype=float), self.method, oseg, self.reduce,
                        self.wall)
        st[0] += run.nfev
        st[1] += run.nsteps
        st[2] = None if run.n_rejected is None or st[2] is None else st[2] + run.n_rejected
        if run.status is not Status.SUCCESS:
            keep = run.t < tb
            return Step(run.y[keep], run.y[-1] if run.y.shape[0] else y, run.status,
                        run.t_reached, run.message, run.violation)
        return Step(run.y[:-1], run.y[-1], run.status, tb, run.message)


def dependent_deriv(P, a, b):
    """``deriv(x, u) -> dx`` of the dependent model (Python, for :class:`ScipyStepper`)."""

    def deriv(x, u):
        x = np.ascontiguousarray(x)
        dz = np.empty(18)
        if not state_rhs(x, np.ascontiguousarray(u, dtype=float), P, a, b, dz):
            raise RHSFailure("singular or non-finite right-hand side")
        return dz

    return deriv


def reduce_dependent(y: np.ndarray) -> np.ndarray:
    """``(y1, th1, th2, s, rates)`` of a dependent state."""
    out = np.empty(8)
    to_reduced_kernel(np.ascontiguousarray(y[:18]), out)
    return out


def reduce_reduced(model, x: np.ndarray) -> np.ndarray:
    """``(y1, th1, th2, s, rates)`` of a reduced model's state (``lock_s`` filled in)."""
    n = model.n
    q = model.full_coordinates(x[:n])
    qd = np.zeros(4)
    qd[:n] = x[n:2 * n]
    return np.concatenate([q, qd])
