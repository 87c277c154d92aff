"""The front end: :func:`simulate` binds its options to the run, then dispatches.

The numerics come as one :class:`~crane_lti.simulation.options.SimOptions`, the
closed-loop hardware and timing as one :class:`~crane_lti.simulation.loop_spec.LoopSpec`
(both checked when made); a former keyword raises TypeError naming its new place.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from crane_lti.analysis.linearization import LinearPlant
from crane_lti.errors import DivergenceError, SimulationError
from crane_lti.models.dependent import (
    DEPENDENT_COORDS,
    DependentModel,
    batch_eval,
    state_rhs,
    to_reduced_kernel,
)
from crane_lti.models.nonlinear import CraneModel
from crane_lti.models.waves import WaveForces
from crane_lti.simulation.bounds import WallClock
from crane_lti.simulation.feedback import controller_loop
from crane_lti.simulation.initial import initial_dependent
from crane_lti.simulation.inputs import INPUT_TOL, InputGrid, Inputs
from crane_lti.simulation.integrator import DOPRI5, Status, integrate
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.simulation.options import (
    COMPILED_METHODS,
    DEFAULT_ENVELOPE,
    SCIPY_METHODS,
    SimOptions,
)
from crane_lti.simulation.result import SimulationResult, SolverStats
from crane_lti.simulation.rhs import (
    dependent_args,
    dependent_guard,
    dependent_project,
    dependent_rhs,
)
from crane_lti.simulation.runs import RHSFailure, Run, run_compiled, run_scipy
from crane_lti.simulation.sampled import is_sampled, simulate_sampled, wave_inputs

__all__ = ["simulate"]

_WARM: set = set()


def _warmup(P: np.ndarray, project: bool) -> None:
    """Compile (or load from cache) the compiled path once per process."""
    if project in _WARM:
        return
    dm_y = DependentModel().from_reduced(np.array([0.0, 0.0, 0.0, 20.0]))
    grid = InputGrid.constant(np.zeros(4), 0.0, 1e-3)
    integrate(dependent_rhs, DOPRI5, dm_y, 0.0, 1e-3, dependent_args(P, 10.0, 1.0, grid),
              rtol=1e-6, atol=1e-6, max_steps=100, post=dependent_project if project else None,
              guard=dependent_guard, limits=DEFAULT_ENVELOPE.limits)
    _WARM.add(project)


def _stats(run: Run, method: str, opts: SimOptions, **extra) -> SolverStats:
    return SolverStats(method=method, nfev=run.nfev, nsteps=run.nsteps,
                       n_rejected=run.n_rejected, wall_time_s=run.wall_time_s,
                       message=run.message, t_reached=run.t_reached, rtol=opts.rtol,
                       atol=opts.atol_given, max_step=opts.max_step, njev=run.njev,
                       nlu=run.nlu, **extra)


def _finish(run: Run, result: SimulationResult | None, opts: SimOptions) -> SimulationResult:
    if run.status is Status.DIVERGED:
        signal, value = run.violation
        raise DivergenceError(
            f"simulation diverged at t = {run.t_reached:.6g} s of ({opts.t0}, {opts.t1}): "
            f"{run.message}", run.t_reached, signal, value, result)
    if run.status is not Status.SUCCESS:
        raise SimulationError(
            f"simulation failed at t = {run.t_reached:.6g} s of ({opts.t0}, {opts.t1}): "
            f"{run.message}", run.t_reached, run.message, result)
    return result


#: Where each former keyword of :func:`simulate` lives now.
_MOVED: dict[str, str] = {
    **{f.name: "options=SimOptions" for f in fields(SimOptions) if not f.kw_only},
    **{f.name: "loop=LoopSpec" for f in fields(LoopSpec)},
}


def simulate(
    model: DependentModel | CraneModel | LinearPlant,
    t_span: tuple[float, float],
    x0,
    inputs=None,
    *,
    controller=None,
    t_eval=None,
    loop: LoopSpec | None = None,
    options: SimOptions | None = None,
    **kwargs,
) -> SimulationResult:
    """Simulate the dependent or the reduced model, open or closed loop.

    The numerics are one :class:`~crane_lti.simulation.options.SimOptions`
    (``options=``), the closed-loop hardware and timing one
    :class:`~crane_lti.simulation.loop_spec.LoopSpec` (``loop=``), as scipy's
    ``solve_ivp`` options and do-mpc's simulator settings are grouped:

    =====================  ===================================================================
    argument               fields
    =====================  ===================================================================
    ``options=SimOptions`` ``method, rtol, atol, max_step, first_step, stabilization, alpha,
                           beta, project_initial, consistency_tol, projection_tol, input_dt,
                           max_steps, envelope, max_wall_time_s``
    ``loop=LoopSpec``      ``saturation, feedback, sensors, actuators, delay, seed,
                           u_initial, update_budget_s``
    =====================  ===================================================================

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The 9-coordinate model, or the reduced model (any ``lock_s``).
    t_span : (float, float)
        Start and end time [s].
    x0 : array_like
        Initial state. For a :class:`CraneModel`: its state (q, qd), shape (2n,). For a
        :class:`DependentModel`: either reduced ``(y1, th1, th2, s, rates)`` (shape
        (8,), mapped to a consistent dependent state) or dependent ``(q, qdot)``
        (shape (18,)), which must satisfy the constraints (``consistency_tol``) unless
        ``SimOptions(project_initial=True)``.
    inputs : None, callable, dict, array_like or WaveForces, optional
        ``(Fw1, Fw2, M, F)``: zero (None), constants (shape (4,)), a callable ``u(t)``
        (open loop; vectorized over t if possible), a callable ``u(t, x)`` (closed loop;
        ``x`` is the reduced state ``(y1, th1, th2, s, rates)``, or the
        :class:`CraneModel`'s own state; ``LoopSpec(feedback=...)`` forces the reading),
        a dict ``{name: number or u_name(t)}`` with the missing inputs zero, or a
        :class:`~crane_lti.models.waves.WaveForces` (``Fw1, Fw2`` from its
        ``forces(t)``). With a continuous ``controller``: the open-loop inputs added to
        its commands (e.g. wave forces); with a sampled one: the disturbance inputs,
        zero on the commanded inputs (the commands replace them).
    controller : StateFeedback, LQGController, DiscreteController or StateSpace, optional
        A continuous controller in the loop (see :mod:`crane_lti.simulation.feedback`;
        signal groups ``commands``, and for LQG ``measured``, ``controller_states``;
        ``LoopSpec(saturation=...)`` limits its commands), or a discrete one (a
        :class:`~crane_lti.controllers.protocol.DiscreteController`, or a discrete
        named :class:`control.StateSpace`): the sampled-data loop of
        :mod:`crane_lti.simulation.sampled` (zero-order hold at ``controller.Ts``;
        ``LoopSpec(sensors, actuators, delay, seed, u_initial)``; signal groups
        ``commands``, ``applied``, ``saturated``, ``measured``, ``controller_states``;
        default ``t_eval`` the sample times).
    t_eval : array_like, optional
        Output times inside ``t_span``, increasing; default: every accepted step.
    loop : LoopSpec, optional
        Closed-loop hardware and timing (default ``LoopSpec()``: none).
    options : SimOptions, optional
        The numerics (default ``SimOptions()``: ``method="auto"``, ``rtol = atol =
        1e-8``, the default envelope; see :class:`SimOptions`).
    **kwargs
        Not accepted: a former keyword (e.g. ``rtol=``, ``sensors=``) raises TypeError
        naming its place.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        If the solver fails or the wall-time limit is reached; with its message, the
        time reached and the partial result.
    DivergenceError
        If a signal leaves the ``envelope``; with the time, the signal and its value.
    ValueError, TypeError
        For a bad argument; the message names it and the accepted values.

    Examples
    --------
    >>> from crane_lti.models.dependent import DependentModel
    >>> from crane_lti.cases.scenarios import seed_inputs, seed_initial_state
    >>> dm = DependentModel()
    >>> x0 = seed_initial_state()
    >>> res = simulate(dm, (0.0, 10.0), x0, seed_inputs(), t_eval=np.arange(0.0, 10.5, 1.0))
    >>> res.q.shape, res.lam.shape
    ((11, 9), (11, 5))
    >>> tight = simulate(dm, (0.0, 1.0), x0, seed_inputs(), options=SimOptions(rtol=1e-10))
    >>> tight.stats.rtol
    1e-10
    """
    if kwargs:
        raise _moved_keywords(kwargs)
    options = _given(options, SimOptions, "options")
    loop = _given(loop, LoopSpec, "loop")
    dependent = isinstance(model, DependentModel)
    if not (dependent or isinstance(model, CraneModel | LinearPlant)):
        raise TypeError(
            "model must be a DependentModel, a CraneModel or a LinearPlant, got "
            f"{type(model).__name__}"
        )
    n_plant = 18 if dependent else 2 * model.n
    if controller is not None and is_sampled(controller):
        _check_sampled_loop(loop)
        return simulate_sampled(model, x0, inputs, controller, loop,
                                options.bind(n_plant, t_span, t_eval))
    if loop.sampled_only:
        raise ValueError(f"{', '.join(loop.sampled_only)} apply to a sampled-data loop: pass "
                         "a discrete controller (a DiscreteController or a discrete "
                         f"StateSpace); got controller={type(controller).__name__}")
    inp, cloop = _continuous_loop(model, inputs, controller, loop, dependent)
    n_extra = 0 if cloop is None else cloop.n_extra
    opts = options.bind(n_plant + n_extra, t_span, t_eval)
    if cloop is not None and cloop.lqg is None:  # a static feedback is a closed-loop input
        def u_static(t, x):
            return cloop.command(x) + cloop.d(t)

        inp = Inputs(u_static, True)
    closed = inp.feedback or n_extra > 0
    if opts.method in COMPILED_METHODS and closed:
        raise ValueError(
            "closed-loop inputs u(t, x) need a scipy method "
            f"({', '.join(SCIPY_METHODS)}); method={opts.method!r} takes open-loop inputs u(t)"
        )
    if dependent:
        return _simulate_dependent(model, x0, inp, cloop, opts)
    return _simulate_reduced(model, x0, inp, cloop, opts)


def _moved_keywords(kwargs: dict) -> TypeError:
    """The error of former (or unknown) keywords: each named with its new place."""
    parts = []
    for name in kwargs:
        home = _MOVED.get(name)
        parts.append(f"simulate() got an unexpected keyword argument {name!r}" if home is None
                     else f"simulate() got the keyword {name}: pass {home}({name}=...)")
    return TypeError("; ".join(parts))


def _given(value, kind: type, name: str):
    """``value``, or ``kind()`` for None; a TypeError for anything else."""
    if value is None:
        return kind()
    if not isinstance(value, kind):
        raise TypeError(f"{name} must be a {kind.__name__} or None, got "
                        f"{type(value).__name__}")
    return value


def _check_sampled_loop(loop: LoopSpec) -> None:
    """Reject the fields a sampled controller does not take."""
    if loop.saturation is not None:
        raise ValueError("saturation applies to a continuous controller; a sampled "
                         "controller's commands are limited by "
                         "LoopSpec(actuators=Actuators(...))")
    if loop.feedback:
        raise ValueError("with a sampled controller, inputs are open-loop disturbances "
                         "u(t); LoopSpec(feedback=True) is not accepted")


def _continuous_loop(model, inputs, controller, loop: LoopSpec, dependent: bool):
    """The normal form of ``inputs`` and the :class:`ControllerLoop` (or None)."""
    if isinstance(inputs, WaveForces):
        inputs = wave_inputs(inputs).fn
    inp = Inputs(inputs, loop.feedback,
                 "input" if controller is None else "disturbance input")
    if controller is None:
        if loop.saturation is not None:
            raise ValueError("saturation applies to a controller's commands; pass "
                             "controller=")
        return inp, None
    if inp.feedback:
        raise ValueError("with a controller, inputs are open-loop inputs u(t) added to "
                         "its commands; got a closed-loop u(t, x)")
    return inp, controller_loop(controller, model, loop.saturation, inp.value, dependent)


def _simulate_dependent(model: DependentModel, x0, inp: Inputs, loop, opts: SimOptions):
    wall = WallClock(opts.max_wall_time_s)  # the input grid and the integration
    x0d = initial_dependent(model, x0, opts)
    stab = opts.stabilization or "baumgarte"
    project = stab in ("projection", "both")
    a, b = (opts.alpha, opts.beta) if stab in ("baumgarte", "both") else (0.0, 0.0)
    closed = inp.feedback or loop is not None
    extra = dict(stabilization=stab, alpha=opts.alpha, beta=opts.beta)
    P = model.kernel_params
    method, grid = _dependent_method(P, inp, opts, stab, project, closed, extra, wall)
    if grid is not None:
        opts = _with_method(opts, method)
        run = run_compiled(dependent_rhs, dependent_project if project else None,
                           dependent_args(P, a, b, grid, opts.projection_tol), x0d, opts,
                           _reduce_dependent, dependent_guard, wall)
        U = grid.at(run.t)
        extra.update(input_dt=grid.dt, input_interp_error=grid.error,
                     projection_iterations=run.n_post)
        Y, Xh = run.y, None
    else:
        run, Y, Xh, U = _dependent_scipy(P, a, b, x0d, inp, loop, closed, method, opts, wall)
    Y = np.ascontiguousarray(Y)
    Q = np.ascontiguousarray(Y[:, :9])
    QD = np.ascontiguousarray(Y[:, 9:])
    QDD, LAM, Hc, HD = batch_eval(Q, QD, np.ascontiguousarray(U), P, a, b)
    red = model.to_reduced(Y) if Y.shape[0] else np.empty((0, 8))
    signals = {} if loop is None else loop.signals(run.t, red, Xh)
    result = SimulationResult(t=run.t, q=Q, qdot=QD, qddot=QDD, coords=DEPENDENT_COORDS, u=U,
                              reduced=red, model="dependent",
                              stats=_stats(run, method, opts, **extra), params=model.params,
                              lam=LAM, h=Hc, hdot=HD, signals=signals)
    return _finish(run, result, opts)


def _dependent_method(P, inp: Inputs, opts: SimOptions, stab: str, project: bool,
                      closed: bool, extra: dict,
                      wall: WallClock) -> tuple[str, InputGrid | None]:
    """The method that runs and the input grid of the compiled path (None: scipy).

    ``"auto"`` is ``"dop853"`` for an open loop, ``"RK45"`` for a closed one, and falls
    back to ``"RK45"`` (noted in ``extra``) when the inputs do not resolve on the grid.
    """
    method = opts.method
    auto = method == "auto"
    if auto:
        method = "RK45" if closed else "dop853"
    if project and method not in COMPILED_METHODS:
        raise ValueError(
            f"stabilization={stab!r} needs method='dopri5' or 'dop853' (projection after "
            f"each step); got method={method!r}"
        )
    if method not in COMPILED_METHODS:
        return method, None
    _warmup(P, project)
    grid = InputGrid(inp, opts.t0, opts.t1, opts.input_dt, wall)
    if not grid.error > INPUT_TOL:
        return method, grid
    msg = (f"the inputs are not resolved by linear interpolation on a {grid.dt:.3g} s "
           f"grid: relative error {grid.error:.2e} > {INPUT_TOL:g} at the midpoints "
           "(a step or kink off the grid?)")
    if not auto or project:
        raise ValueError(msg + "; pass a smaller SimOptions(input_dt=...) or a scipy "
                         "method, e.g. SimOptions(method='RK45') with max_step below "
                         "the input's time scale")
    extra["input_check"] = msg + "; ran scipy RK45 with exact inputs"
    return "RK45", None


def _dependent_scipy(P, a: float, b: float, x0d: np.ndarray, inp: Inputs, loop,
                     closed: bool, method: str, opts: SimOptions, wall: WallClock):
    """The dependent model (and an LQG's estimator) through a scipy solver.

    Returns the :class:`Run`, the plant states, the estimator states (or None) and the
    inputs at the output times.
    """
    n_e = 0 if loop is None else loop.n_extra

    def plant(t, x, xh):
        model_red = None
        if closed:
            model_red = np.empty(8)
            to_reduced_kernel(np.ascontiguousarray(x), model_red)
        if loop is not None and loop.lqg is not None:
            u = loop.command(model_red, xh) + loop.d(t)
        elif inp.feedback:
            u = inp.value(t, model_red)
        else:
            u = inp.value(t)
        return u, model_red

    def fun(t, z):
        z = np.ascontiguousarray(z)
        x, xh = z[:18], z[18:]
        u, xr = plant(t, x, xh)
        dz = np.empty(18 + n_e)
        if not state_rhs(x, u, P, a, b, dz[:18]):
            raise RHSFailure(f"singular or non-finite right-hand side at t={t}")
        if n_e:
            dz[18:] = loop.estimator_rate(xr, xh)
        return dz

    z0 = np.concatenate([x0d, np.zeros(n_e)])
    run = run_scipy(fun, z0, method, opts, _reduce_dependent, wall)
    Y, Xh = run.y[:, :18], (run.y[:, 18:] if n_e else None)
    U = np.array([plant(t, y, xh)[0] for t, y, xh in
                  zip(run.t, Y, run.y[:, 18:], strict=True)]).reshape(-1, 4)
    return run, Y, Xh, U


def _reduce_dependent(z: np.ndarray) -> np.ndarray:
    out = np.empty(8)
    to_reduced_kernel(np.ascontiguousarray(z[:18]), out)
    return out


def _with_method(opts: SimOptions, method: str) -> SimOptions:
    return replace(opts, method=method)


def _simulate_reduced(model: CraneModel | LinearPlant, x0, inp: Inputs, loop,
                      opts: SimOptions) -> SimulationResult:
    if opts.stabilization is not None:
        raise ValueError(
            "stabilization applies to the DependentModel only; leave it None for a "
            "CraneModel"
        )
    if opts.method in COMPILED_METHODS:
        raise ValueError(
            f"method={opts.method!r} (compiled) is for the DependentModel; for a CraneModel "
            f"use one of {', '.join(SCIPY_METHODS)} (or 'auto')"
        )
    method = "RK45" if opts.method == "auto" else opts.method
    n = model.n
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * n,):
        raise ValueError(
            f"x0 must have shape ({2 * n},) (the states {', '.join(model.states)}) for this "
            f"CraneModel, got shape {x0.shape}"
        )
    if not np.all(np.isfinite(x0)):
        raise ValueError("x0 contains non-finite values")
    n_e = 0 if loop is None else loop.n_extra

    def u_of(t, x, xh):
        if n_e:
            return loop.command(x, xh) + loop.d(t)
        return inp.value(t, x) if inp.feedback else inp.value(t)

    def fun(t, z):
        x, xh = z[:2 * n], z[2 * n:]
        dx = model.state_derivative(x, u_of(t, x, xh))
        return np.concatenate([dx, loop.estimator_rate(x, xh)]) if n_e else dx

    def reduce(z):  # (y1, th1, th2, s, rates) for the envelope
        return np.concatenate([model.full_coordinates(z[:n]), z[n:2 * n], np.zeros(4 - n)])

    run = run_scipy(fun, np.concatenate([x0, np.zeros(n_e)]), method, opts, reduce)
    X, Xh = run.y[:, :2 * n], (run.y[:, 2 * n:] if n_e else None)
    U = np.array([u_of(t, x, xh) for t, x, xh in zip(run.t, X, run.y[:, 2 * n:], strict=True)])
    U = U.reshape(-1, len(model.inputs))
    Q, QD = X[:, :n], X[:, n:]
    QDD = model.accelerations(Q, QD, U) if Q.shape[0] else np.empty((0, n))
    qf = model.full_coordinates(Q) if Q.shape[0] else np.empty((0, 4))
    qdf = np.concatenate([QD, np.zeros((QD.shape[0], 4 - n))], axis=1)
    signals = {} if loop is None else loop.signals(run.t, X, Xh)
    result = SimulationResult(t=run.t, q=Q, qdot=QD, qddot=QDD, coords=model.coords, u=U,
                              reduced=np.concatenate([qf, qdf], axis=1), model="reduced",
                              stats=_stats(run, method, opts), params=model.params,
                              signals=signals)
    return _finish(run, result, opts)
