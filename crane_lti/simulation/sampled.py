"""The sampled-data loop: a discrete controller at ``Ts`` with a zero-order hold.

:func:`simulate_sampled` runs what :func:`crane_lti.simulation.simulate` does when its
``controller`` is a :class:`~crane_lti.controllers.protocol.DiscreteController` (or a
discrete named :class:`control.StateSpace`, via
:func:`~crane_lti.controllers.protocol.as_controller`). One sample ``k`` at
``t_k = t0 + k Ts`` (the timing of :mod:`crane_lti.controllers.protocol`)::

    y_k        = Sensors.measure(outputs(x(t_k)), rng)         # true outputs + noise
    u_cmd_k    = controller.update(k, y_k[measured], u_fb_k)    # u_fb_k: applied over
                                                                #   [t_{k-1}, t_k)
    a_k, sat_k, rate_k = Actuators.apply(u_cmd_k, a_{k-1}, Ts)   # saturation, rate limit
    held_k     = a_k (delay 0)  or  a_{k-1} (delay 1)           # held over [t_k, t_k+1)
    plant input over [t_k, t_k+1):  Actuators.lag_output(lag_k, held_k, t - t_k)
    lag_{k+1}  = Actuators.lag_step(lag_k, held_k, Ts)

with ``a_{-1} = lag_0 = u_initial`` and ``u_fb_k = held_{k-1}`` (``u_initial`` at
``k = 0``): the controller sees what the plant got over the previous sample after the
limits, not the lagged actuator output. Between samples the plant is integrated with
the open-loop inputs (the waves) plus the held (or lagged) commands:

* :class:`~crane_lti.models.dependent.DependentModel` with ``"dopri5"`` / ``"dop853"``: the
  compiled integrator, one call per sample period continuing the step size, with the
  compiled right-hand side :func:`sampled_rhs` (the wave forces precomputed once on the
  uniform ``input_dt`` grid of the whole run and interpolated linearly; the held
  command and its exact lag evaluated in compiled code): no Python inside a period.
* :class:`~crane_lti.models.nonlinear.CraneModel`,
  :class:`~crane_lti.analysis.linearization.LinearPlant`
  (and the DependentModel with a scipy method): one scipy run per sample period
  (:func:`~crane_lti.simulation.runs.run_scipy`) with the exact inputs.

Commands replace the open-loop values of the inputs they command: a nonzero open-loop
``M`` or ``F`` on a commanded input is an error (add a bias to the controller instead).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import control
import numpy as np
from numba import njit

from crane_lti.analysis.equilibria import trim
from crane_lti.analysis.linearization import LinearPlant
from crane_lti.checks import check_names
from crane_lti.controllers.protocol import DiscreteController, LoopContext, as_controller
from crane_lti.errors import DivergenceError, SimulationError
from crane_lti.models.dependent import (
    DEPENDENT_COORDS,
    DependentModel,
    batch_eval,
    state_rhs,
    to_reduced_kernel,
)
from crane_lti.models.geometry import COORDS, INPUTS, POINTS, Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.models.waves import WaveForces
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.initial import initial_dependent
from crane_lti.simulation.inputs import INPUT_TOL, InputGrid, Inputs, interp_inputs
from crane_lti.simulation.integrator import TABLEAUS, Status, compiled_loop
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.simulation.options import COMPILED_METHODS, NO_LIMITS, SCIPY_METHODS, SimOptions
from crane_lti.simulation.result import SignalGroup, SimulationResult, SolverStats
from crane_lti.simulation.rhs import dependent_args, dependent_guard, dependent_project
from crane_lti.simulation.runs import RHSFailure, run_scipy
from crane_lti.simulation.sensors import Sensors

__all__ = ["ACTUATED", "is_sampled", "sampled_rhs", "simulate_sampled", "wave_grid",
           "wave_inputs"]

#: Inputs a controller may command.
ACTUATED: tuple[str, ...] = ("M", "F")
#: Reduced signals every model provides: coordinates and rates.
_REDUCED = COORDS + tuple(c + "_dot" for c in COORDS)


def is_sampled(controller) -> bool:
    """Whether ``controller`` runs in the sampled-data loop.

    Parameters
    ----------
    controller : object
        A controller passed to :func:`~crane_lti.simulation.simulate`.

    Returns
    -------
    bool
        True for a :class:`~crane_lti.controllers.protocol.DiscreteController` or any
        :class:`control.StateSpace` (a continuous one is then rejected by
        :func:`~crane_lti.controllers.protocol.as_controller` with a clear message).
    """
    return isinstance(controller, control.StateSpace | DiscreteController)


def wave_inputs(waves: WaveForces) -> Inputs:
    """The open-loop inputs ``(Fw1, Fw2, 0, 0)`` of wave forces (vectorized over t).

    Parameters
    ----------
    waves : WaveForces
        The forces at H1, H2.

    Returns
    -------
    Inputs
    """

    def u(t):
        f = waves.forces(t)
        if np.ndim(f) == 1:
            return np.array([f[0], f[1], 0.0, 0.0])
        out = np.zeros((f.shape[0], 4))
        out[:, :2] = f
        return out

    return Inputs(u, False, "disturbance input")


@njit(cache=True, fastmath={"reassoc", "contract"})
def _cos_grid(mean, amp, omega, phase, t0, dt, out):  # pragma: no cover - compiled
    """``out[k, j] = mean[j] + sum_i amp[j, i] cos(omega[i] (t0 + k dt) + phase[j, i])``.

    ``exp(i w t)`` advances by one complex rotation per sample, restarted from ``cos``
    and ``sin`` every 512 samples (the blocks of ``WaveForces.forces``' fast path), so
    the rounding does not accumulate; the sum over components is vectorized.
    """
    n = out.shape[0]
    m = omega.size
    cr = amp * np.cos(phase)
    ci = amp * np.sin(phase)
    rr = np.cos(omega * dt)
    ri = np.sin(omega * dt)
    zr = np.empty(m)
    zi = np.empty(m)
    for start in range(0, n, 512):
        tb = t0 + dt * start
        for i in range(m):
            zr[i] = math.cos(omega[i] * tb)
            zi[i] = math.sin(omega[i] * tb)
        for k in range(start, min(start + 512, n)):
            s0 = 0.0
            s1 = 0.0
            for i in range(m):
                a = zr[i]
                b = zi[i]
                s0 += cr[0, i] * a - ci[0, i] * b
                s1 += cr[1, i] * a - ci[1, i] * b
                zr[i] = a * rr[i] - b * ri[i]
                zi[i] = a * ri[i] + b * rr[i]
            out[k, 0] = mean[0] + s0
            out[k, 1] = mean[1] + s1


def wave_grid(waves: WaveForces, t0: float, t1: float, dt: float) -> InputGrid:
    """Wave forces on the uniform input grid, with a bound of the interpolation error.

    The forces ``mean + sum_i a_i cos(w_i t + p_i)`` of :meth:`WaveForces.as_arrays` are
    summed on the equally spaced grid by :func:`_cos_grid` (compiled; equal to
    :meth:`WaveForces.forces` to 1e-13 relative, tested, about 5 times faster than its
    numpy fast path for 400 components). Linear interpolation of ``a cos(w t + p)``
    between samples ``dt`` apart errs by at most ``|a| (1 - cos(w dt / 2))`` (at the
    midpoints), so the error of the sum is at most
    ``sum_i |a_i| (1 - cos(w_i dt / 2))``; this bound over the largest ``|F_j|`` on the
    grid is ``error`` (checked against ``INPUT_TOL`` as for any input grid, without
    evaluating the forces at the midpoints).

    Parameters
    ----------
    waves : WaveForces
        The forces.
    t0, t1 : float
        Interval [s].
    dt : float
        Largest grid spacing [s].

    Returns
    -------
    InputGrid
        Columns ``Fw1, Fw2`` the forces, ``M, F`` zero.
    """
    n_u = max(int(math.ceil((t1 - t0) / dt)), 1) + 1
    grid = InputGrid.__new__(InputGrid)
    grid.t0, grid.dt = t0, (t1 - t0) / (n_u - 1)
    U = np.zeros((n_u, 4))
    w = waves.as_arrays()
    F = np.empty((n_u, 2))
    _cos_grid(w["mean"], w["amplitudes"], w["omegas"], w["phases"], float(t0), grid.dt, F)
    U[:, :2] = F
    grid.U = U
    bound = np.abs(waves.amplitudes) @ (1.0 - np.cos(waves.omegas * grid.dt / 2.0))
    scale = np.maximum(np.abs(U[:, :2]).max(axis=0), 1e-300)
    grid.error = float(np.max(np.where(bound > 0, bound / scale, 0.0)))
    return grid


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


def _warmup(P: np.ndarray, method: str, project: bool):
    """Compile (or load from the cache) the integrator loop of :func:`sampled_rhs` once
    per process; returns the callable of the compiled specialization."""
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


# ----------------------------------------------------------------------------- checks
def _available(model) -> tuple[str, ...]:
    """Signals a sensor may measure on this model."""
    params = getattr(model, "params", None)
    pts = () if params is None else tuple(f"{c}{p}" for p in POINTS for c in ("x", "y"))
    return _REDUCED + pts


class _Outputs:
    """True values of named signals from a reduced state ``(y1, th1, th2, s, rates)``.

    Points come from :class:`~crane_lti.models.geometry.Kinematics` (the one kinematic
    description).
    """

    def __init__(self, names: tuple[str, ...], params) -> None:
        self.names = names
        self.red = [(i, _REDUCED.index(n)) for i, n in enumerate(names) if n in _REDUCED]
        pts = [(i, n) for i, n in enumerate(names) if n not in _REDUCED]
        self.pt_cols = [i for i, _ in pts]
        self.pt_names = sorted({n[1:] for _, n in pts})
        self.pt_sel = [(self.pt_names.index(n[1:]), "xy".index(n[0])) for _, n in pts]
        self.kin = Kinematics(params) if pts else None
        self.ri = np.array([j for _, j in self.red], dtype=int)
        self.ro = np.array([i for i, _ in self.red], dtype=int)

    def __call__(self, red: np.ndarray) -> np.ndarray:
        out = np.empty(len(self.names))
        out[self.ro] = red[self.ri]
        if self.kin is not None:
            P = self.kin.positions(red[:4], self.pt_names)
            for i, (p, c) in zip(self.pt_cols, self.pt_sel, strict=True):
                out[i] = P[p, c]
        return out


def _sensors(sensors, ctrl, model) -> tuple[Sensors, np.ndarray]:
    if sensors is None:
        sensors = Sensors(tuple(ctrl.measured))
    missing = [n for n in ctrl.measured if n not in sensors.names]
    if missing:
        raise ValueError(f"the controller measures {missing} but sensors measure only "
                         f"{list(sensors.names)}; add them to Sensors(names=...)")
    sensors.check(_available(model))
    return sensors, np.array([sensors.names.index(n) for n in ctrl.measured], dtype=int)


def _actuators(actuators, commands: tuple[str, ...]) -> tuple[Actuators, np.ndarray]:
    if actuators is None:
        return Actuators(commands), np.arange(len(commands))
    if sorted(actuators.names) != sorted(commands):
        raise ValueError(f"actuators {list(actuators.names)} must be the controller's "
                         f"commands {list(commands)}")
    return actuators, np.array([commands.index(n) for n in actuators.names], dtype=int)


def _default_u_initial(ctrl, model, x0_red: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """``u_op`` of the controller, else the plant's trim: see :func:`simulate_sampled`."""
    u_op = getattr(ctrl, "u_op", None)
    if u_op is not None and np.shape(u_op) == (len(ctrl.commands),):
        u = np.asarray(u_op, dtype=float)
        return u[[list(ctrl.commands).index(n) for n in names]]
    if isinstance(model, LinearPlant):
        u0 = np.asarray(model.linear.u0, dtype=float)
        return u0[[INPUTS.index(n) for n in names]]
    lock = getattr(model, "lock_s", None)
    red_model = CraneModel(model.params, lock_s=lock)
    fixed = {"th2": float(x0_red[2])}
    if lock is None:
        fixed["s"] = float(x0_red[3])
    return trim(red_model, fixed=fixed, free_inputs=names, strict=False).u[
        [INPUTS.index(n) for n in names]]


def _check_open_loop(inp: Inputs | None, T: np.ndarray, cols: list[int],
                     U: np.ndarray | None = None) -> None:
    """Raise if the open-loop inputs are nonzero on a commanded input (at times T)."""
    U = inp.sample(T) if U is None else U
    bad = np.any(U[:, cols] != 0.0, axis=0)
    if np.any(bad):
        names = [INPUTS[c] for c, b in zip(cols, bad, strict=True) if b]
        raise ValueError(
            f"inputs give nonzero open-loop {names}, which the controller commands; the "
            "commands replace them (pass only the disturbance inputs, e.g. Fw1, Fw2)")


# ----------------------------------------------------------------------------- the loop
def simulate_sampled(model, x0, inputs, controller, loop: LoopSpec,
                     opts: SimOptions) -> SimulationResult:
    """Run the sampled-data loop (see the module notes and :func:`simulate`).

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The plant.
    x0 : array_like
        Initial state (as for :func:`~crane_lti.simulation.simulate`).
    inputs : None, dict, callable, array_like or WaveForces
        Open-loop (disturbance) inputs; commanded inputs must be zero in them.
    controller : DiscreteController or control.StateSpace
        The controller (a StateSpace through :func:`as_controller`).
    loop : LoopSpec
        Sensors (default: noise-free sensors of ``controller.measured``), actuators
        (default ``Actuators(controller.commands)``: |M| <= 2e8 N m, |F| <= 3e7 N),
        delay, noise seed and ``u_initial``: the total command applied before sample 0
        (order of ``controller.commands``); default the controller's ``u_op`` if it
        has one, else the plant's trim (``LinearPlant``: its ``u0``; otherwise
        :func:`crane_lti.trim` of the reduced model holding the initial th2 and s).
    opts : SimOptions
        Bound options (:meth:`SimOptions.bind`); ``t_eval`` None means the sample
        times.

    Returns
    -------
    SimulationResult
        With the signal groups ``commands``, ``applied``, ``saturated``, ``measured``
        and ``controller_states``.
    """
    tic = time.perf_counter()
    ctrl = as_controller(controller)
    commands = tuple(ctrl.commands)
    measured = tuple(ctrl.measured)
    check_names(list(commands), ACTUATED, "command")
    Ts = float(ctrl.Ts)
    if not (math.isfinite(Ts) and Ts > 0):
        raise ValueError(f"controller.Ts must be > 0 s, got {ctrl.Ts!r}")
    sensors, meas_idx = _sensors(loop.sensors, ctrl, model)
    act, act_order = _actuators(loop.actuators, commands)
    delay = loop.delay
    rng = loop.rng()
    cols = [INPUTS.index(c) for c in act.names]  # plant columns, in actuator order
    ctrl_of_act = np.array([list(act.names).index(c) for c in commands], dtype=int)
    dependent = isinstance(model, DependentModel)
    waves = inputs if isinstance(inputs, WaveForces) else None
    inp = wave_inputs(waves) if waves is not None else Inputs(inputs, False,
                                                              "disturbance input")
    t0, t1 = opts.t0, opts.t1
    N = int(math.floor((t1 - t0) / Ts + 1e-9))
    T_s = t0 + Ts * np.arange(N + 1)
    if abs(T_s[-1] - t1) <= 1e-9 * Ts:
        T_s[-1] = t1
        edges = T_s
    else:
        edges = np.append(T_s, t1)
    n_seg = edges.size - 1
    _check_open_loop(inp, T_s, cols)
    te = T_s.copy() if opts.t_eval is None else opts.t_eval

    # plant and initial state
    if dependent:
        y = initial_dependent(model, x0, opts)
        red0 = np.empty(8)
        to_reduced_kernel(np.ascontiguousarray(y), red0)
    else:
        n = model.n
        y = np.asarray(x0, dtype=float)
        if y.shape != (2 * n,):
            raise ValueError(
                f"x0 must have shape ({2 * n},) (the states {', '.join(model.states)}) for "
                f"this model, got shape {y.shape}")
        if not np.all(np.isfinite(y)):
            raise ValueError("x0 contains non-finite values")
        if opts.stabilization is not None:
            raise ValueError("stabilization applies to the DependentModel only")
        if opts.method in COMPILED_METHODS:
            raise ValueError(
                f"method={opts.method!r} (compiled) is for the DependentModel; for this "
                f"model use one of {', '.join(SCIPY_METHODS)} (or 'auto')")
        red0 = _reduce_reduced(model, y)
    m = len(commands)
    if loop.u_initial is None:
        u_init_ctrl = _default_u_initial(ctrl, model, red0, commands)
    else:
        u_init_ctrl = np.array(loop.u_initial, dtype=float)
        if u_init_ctrl.shape != (m,):
            raise ValueError(f"u_initial must have {m} values ({', '.join(commands)}), got "
                             f"shape {u_init_ctrl.shape}")
    u_init = u_init_ctrl[act_order]  # actuator order from here on
    outputs = _Outputs(sensors.names, getattr(model, "params", None))
    ctrl.reset(LoopContext(Ts=Ts, t0=t0, measured=measured, commands=commands,
                           u_initial=u_init_ctrl.copy(), delay=delay))
    state_names = tuple(ctrl.state_names)
    tau = np.asarray(act.time_constants, dtype=float)
    inv_tau = np.where(tau > 0, 1.0 / np.where(tau > 0, tau, 1.0), 0.0)
    has_lag = bool(np.any(tau > 0))

    # the plant stepper
    stab = opts.stabilization or "baumgarte"
    extra: dict = {}
    if dependent:
        project = stab in ("projection", "both")
        a, b = (opts.alpha, opts.beta) if stab in ("baumgarte", "both") else (0.0, 0.0)
        method = "dopri5" if opts.method == "auto" else opts.method
        extra.update(stabilization=stab, alpha=opts.alpha, beta=opts.beta)
        P = model.kernel_params
        if project and method not in COMPILED_METHODS:
            raise ValueError(f"stabilization={stab!r} needs method='dopri5' or 'dop853'; "
                             f"got method={method!r}")
        grid = None
        if method in COMPILED_METHODS:
            grid = (InputGrid(inp, t0, t1, opts.input_dt) if waves is None
                    else wave_grid(waves, t0, t1, opts.input_dt))
            if grid.error > INPUT_TOL:
                msg = (f"the disturbance inputs are not resolved by linear interpolation on "
                       f"a {grid.dt:.3g} s grid: relative error {grid.error:.2e} > "
                       f"{INPUT_TOL:g} at the midpoints")
                if opts.method != "auto" or project:
                    raise ValueError(msg + "; pass a smaller SimOptions(input_dt=...) or a "
                                     "scipy method")
                method, grid = "RK45", None
                extra["input_check"] = msg + "; ran scipy RK45 with exact inputs"
        if grid is not None:
            _check_open_loop(None, T_s, cols, grid.U)  # also between the samples
            call = _warmup(P, method, project)
            H = np.zeros((5, 4))
            H[0, cols] = 1.0
            H[3, cols] = inv_tau
            args = dependent_args(P, a, b, grid, opts.projection_tol) + (H,)
            extra.update(input_dt=grid.dt, input_interp_error=grid.error)
            stepper = _CompiledStepper(call, TABLEAUS[method], args, H, cols, opts, project)
        else:
            stepper = _ScipyStepper(_dependent_fun(P, a, b), inp, cols, inv_tau, method, opts,
                                    _reduce_dependent)
        reduce = _reduce_dependent
    else:
        method = "RK45" if opts.method == "auto" else opts.method
        stepper = _ScipyStepper(model.state_derivative, inp, cols, inv_tau, method, opts,
                                lambda x: _reduce_reduced(model, x))

        def reduce(x):
            return _reduce_reduced(model, x)

    # storage
    n_k = T_s.size
    n_state = y.size
    Y_out = np.empty((te.size, n_state))
    n_out = 0
    i_out = int(np.searchsorted(te, t0, side="right"))  # outputs at t0
    Y_out[:i_out] = y
    n_out = i_out
    CMD = np.empty((n_k, m))
    APP = np.empty((n_k, m))
    HELD = np.empty((n_k, m))
    LAG = np.empty((n_k, m))
    SAT = np.zeros((n_k, 2 * m), dtype=bool)
    MEAS = np.empty((n_k, len(sensors.names)))
    XC = np.empty((n_k, len(state_names)))
    # per-sample work without re-validation: the noise of the whole run in one draw
    # (Sensors.measure fills in C order: the numbers of sample-by-sample calls), the
    # limits of Actuators.apply and the exact lag decay over a period, precomputed
    quantized = bool(np.any(sensors.quantum > 0))
    offsets = None if quantized else sensors.measure(np.zeros((n_k, len(sensors.names))), rng)
    lim = np.asarray(act.limits, dtype=float)
    step_max = np.asarray(act.rate_limits, dtype=float) * Ts
    decay = np.exp(-np.diff(edges)[:, None] * inv_tau)  # exact lag over each period
    i_his = np.searchsorted(te, edges[1:], side="left")  # outputs before each period end
    same_order = bool(np.all(act_order == np.arange(m)))
    a_prev = u_init.copy()
    held = u_init.copy()
    lag = u_init.copy()
    u_fb_ctrl = u_init_ctrl.copy()
    max_wall = opts.max_wall_time_s
    env = opts.envelope
    k_done = -1
    failure = None

    for k in range(n_k):
        t_k = T_s[k]
        red = reduce(y)
        if env is not None:
            v = env.violation(red)
            if v is not None:
                failure = ("diverged", t_k, f"{v[0]} = {v[1]:.6g} left the envelope at "
                           f"t = {t_k:.6g} s", v)
                break
        if time.perf_counter() - tic > max_wall:
            failure = ("wall", t_k, f"the wall-time limit of {max_wall:g} s was reached at "
                       f"t = {t_k:.6g} s", None)
            break
        y_meas = (sensors.measure(outputs(red), rng) if quantized
                  else outputs(red) + offsets[k])
        XC[k] = ctrl.state
        u_cmd = np.asarray(ctrl.update(k, y_meas[meas_idx], u_fb_ctrl), dtype=float)
        if u_cmd.shape != (m,) or not np.isfinite(u_cmd).all():
            raise ValueError(f"controller.update must return {m} finite values "
                             f"({', '.join(commands)}); got {u_cmd!r} at sample {k}")
        if not same_order:
            u_cmd = u_cmd[act_order]
        u_app, sat, rate = _limit(u_cmd, a_prev, lim, step_max)
        if delay:
            held = a_prev
        else:
            held = u_app
        MEAS[k] = y_meas
        CMD[k] = u_cmd
        APP[k] = u_app
        SAT[k, :m] = sat
        SAT[k, m:] = rate
        HELD[k] = held
        LAG[k] = lag
        a_prev = u_app
        u_fb_ctrl = held if same_order else held[ctrl_of_act]
        k_done = k
        if k >= n_seg:
            break
        ta, tb = edges[k], edges[k + 1]
        i_hi = i_his[k]
        inner = te[i_out:i_hi]
        r = stepper.step(y, ta, tb, inner, held, lag, k == 0)
        if r.status is not Status.SUCCESS:
            Y_out[n_out:n_out + r.y.shape[0]] = r.y
            n_out += r.y.shape[0]
            failure = ("diverged" if r.status is Status.DIVERGED else "failed",
                       r.t_reached, r.message, r.violation)
            break
        Y_out[n_out:n_out + inner.size] = r.y
        n_out += inner.size
        i_out = i_hi
        y = r.y_end
        if i_out < te.size and te[i_out] == tb:
            Y_out[n_out] = y
            n_out += 1
            i_out += 1
        if has_lag:
            lag = held + (lag - held) * decay[k]

    # ------------------------------------------------------------------ result
    nk = k_done + 1
    T_out = te[:n_out]
    Y = np.ascontiguousarray(Y_out[:n_out])
    seg = np.clip(np.searchsorted(T_s[:max(nk, 1)], T_out, side="right") - 1, 0, max(nk - 1, 0))
    U = np.asarray(stepper.disturbance(T_out), dtype=float).reshape(-1, 4).copy()
    if nk:
        U[:, cols] = act.lag_output(LAG[seg], HELD[seg], T_out - T_s[seg]).reshape(-1, m) \
            if has_lag else HELD[seg]
    Tk = T_s[:nk]
    ap = tuple(act.names)
    signals = {
        "commands": SignalGroup(Tk, CMD[:nk], tuple(f"{c}_cmd" for c in ap)),
        "applied": SignalGroup(Tk, APP[:nk], tuple(f"{c}_applied" for c in ap)),
        "saturated": SignalGroup(Tk, SAT[:nk], tuple(f"{c}_saturated" for c in ap)
                                 + tuple(f"{c}_rate_limited" for c in ap)),
        "measured": SignalGroup(Tk, MEAS[:nk], tuple(f"{s}_meas" for s in sensors.names)),
    }
    if state_names:
        signals["controller_states"] = SignalGroup(Tk, XC[:nk], state_names)
    st = stepper.stats
    t_reached = t1 if failure is None else float(failure[1])
    message = Status.SUCCESS.message if failure is None else failure[2]
    stats = SolverStats(method=method, nfev=st[0], nsteps=st[1], n_rejected=st[2],
                        wall_time_s=time.perf_counter() - tic, message=message,
                        t_reached=t_reached, rtol=opts.rtol, atol=opts.atol_given,
                        max_step=opts.max_step, projection_iterations=st[3] if dependent
                        else None, **extra)
    if dependent:
        Q = np.ascontiguousarray(Y[:, :9])
        QD = np.ascontiguousarray(Y[:, 9:])
        QDD, LAM, Hc, HD = batch_eval(Q, QD, np.ascontiguousarray(U), P, a, b)
        red = model.to_reduced(Y) if Y.shape[0] else np.empty((0, 8))
        result = SimulationResult(t=T_out, q=Q, qdot=QD, qddot=QDD, coords=DEPENDENT_COORDS,
                                  u=U, reduced=red, model="dependent", stats=stats,
                                  params=model.params, lam=LAM, h=Hc, hdot=HD,
                                  signals=signals)
    else:
        n = model.n
        Q, QD = Y[:, :n], Y[:, n:]
        QDD = model.accelerations(Q, QD, U) if Q.shape[0] else np.empty((0, n))
        qf = model.full_coordinates(Q) if Q.shape[0] else np.empty((0, 4))
        qdf = np.concatenate([QD, np.zeros((QD.shape[0], 4 - n))], axis=1)
        result = SimulationResult(t=T_out, q=Q, qdot=QD, qddot=QDD, coords=model.coords, u=U,
                                  reduced=np.concatenate([qf, qdf], axis=1), model="reduced",
                                  stats=stats, params=model.params, signals=signals)
    if failure is None:
        return result
    kind, t_f, msg, v = failure
    text = f"sampled-data loop stopped at t = {t_f:.6g} s of ({t0}, {t1}): {msg}"
    if kind == "diverged":
        raise DivergenceError(text, float(t_f), v[0], v[1], result)
    raise SimulationError(text, float(t_f), msg, result)


def _limit(u_cmd, u_prev, lim, step_max):
    """:meth:`Actuators.apply` without argument checks: saturation, then the rate limit."""
    sat = np.abs(u_cmd) > lim
    u = np.minimum(np.maximum(u_cmd, -lim), lim)
    rate = np.abs(u - u_prev) > step_max
    u = np.minimum(np.maximum(u, u_prev - step_max), u_prev + step_max)
    return u, sat, rate


# ----------------------------------------------------------------------------- steppers
class _Step:
    """One period's outcome: outputs inside, end state, status."""

    __slots__ = ("y", "y_end", "status", "t_reached", "message", "violation")

    def __init__(self, y, y_end, status, t_reached, message, violation=None):
        self.y, self.y_end, self.status = y, y_end, status
        self.t_reached, self.message, self.violation = t_reached, message, violation


class _CompiledStepper:
    """The dependent model through the compiled integrator, one call per period."""

    def __init__(self, call, tab, args, H, cols, opts: SimOptions, project: bool) -> None:
        self.tab, self.args, self.H, self.opts = tab, args, H, opts
        # the commanded columns, as a slice when contiguous (cheaper assignment)
        contiguous = list(cols) == list(range(cols[0], cols[0] + len(cols)))
        self.cols = slice(cols[0], cols[0] + len(cols)) if contiguous else cols
        self.call, self.project = call, project
        self.h = 0.0 if opts.first_step is None else float(opts.first_step)
        self.atol = np.ascontiguousarray(np.broadcast_to(opts.atol_array, (18,)), dtype=float)
        self.none = np.empty(0)
        self.stats = [0, 0, 0, 0]
        self.env = opts.envelope
        # the compiled guard checks the envelope after every accepted step
        self.limits = NO_LIMITS if self.env is None else self.env.limits

    def disturbance(self, T: np.ndarray) -> np.ndarray:
        g = self.args
        out = np.empty((T.size, 4))
        for i, t in enumerate(T):
            interp_inputs(t, g[3], g[4], g[5], out[i])
        return out

    def step(self, y, ta, tb, inner, held, lag, first) -> _Step:
        H, o, c = self.H, self.opts, self.cols
        H[1, c] = held
        H[2, c] = lag
        H[4, 0] = ta
        st = self.stats
        T, Yo, status, t_end, y_end, h_next, nfev, nsteps, nrej, npost = self.call(
            self.project, self.tab, y, float(ta), float(tb),
            inner if inner.size else self.none, self.args, o.rtol, self.atol, o.max_step,
            self.h, int(o.max_steps - st[1] - st[2]), self.limits)
        st[0] += nfev
        st[1] += nsteps
        st[2] += nrej
        st[3] += npost
        self.h = h_next
        Yi = Yo if inner.size else Yo[:0]
        if status != 0:
            status = Status(int(status))
            if status is Status.DIVERGED:
                red = _reduce_dependent(y_end)
                v = None if self.env is None else self.env.violation(red)
                if v is None:  # no envelope: only a non-finite state trips the guard
                    i = int(np.argmax(~np.isfinite(red)))
                    v = (_REDUCED[i], float(red[i]))
                return _Step(Yi, y_end, status, float(t_end),
                             f"{v[0]} = {v[1]:.6g} left the envelope at t = {t_end:.6g} s", v)
            return _Step(Yi, y_end, status, float(t_end), status.message)
        if self.env is not None and inner.size:
            for j in range(inner.size):
                v = self.env.violation(_reduce_dependent(Yi[j]))
                if v is not None:
                    return _Step(Yi[:j + 1], Yi[j], Status.DIVERGED, float(inner[j]),
                                 f"{v[0]} = {v[1]:.6g} left the envelope at "
                                 f"t = {inner[j]:.6g} s", v)
        return _Step(Yi, y_end, Status.SUCCESS, tb, "")


class _ScipyStepper:
    """Any model through a scipy solver (:func:`run_scipy`), one run per period."""

    def __init__(self, deriv, inp: Inputs, cols, inv_tau, method: str, opts: SimOptions,
                 reduce) -> None:
        self.deriv, self.inp, self.cols, self.inv_tau = deriv, inp, cols, inv_tau
        self.method, self.opts, self.reduce = method, opts, reduce
        self.stats = [0, 0, 0, 0]
        self.tic = time.perf_counter()

    def disturbance(self, T: np.ndarray) -> np.ndarray:
        return self.inp.sample(np.asarray(T, dtype=float)) if T.size else np.empty((0, 4))

    def step(self, y, ta, tb, inner, held, lag, first) -> _Step:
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
                       max_steps=max(o.max_steps - st[1] - (st[2] or 0), 1),
                       max_wall_time_s=max(o.max_wall_time_s - (time.perf_counter() - self.tic),
                                           1e-9))
        run = run_scipy(fun, np.asarray(y, dtype=float), self.method, oseg, self.reduce)
        st[0] += run.nfev
        st[1] += run.nsteps
        st[2] = None if run.n_rejected is None or st[2] is None else st[2] + run.n_rejected
        if run.status is not Status.SUCCESS:
            keep = run.t < tb
            return _Step(run.y[keep], run.y[-1] if run.y.shape[0] else y, run.status,
                         run.t_reached, run.message, run.violation)
        return _Step(run.y[:-1], run.y[-1], run.status, tb, run.message)


def _dependent_fun(P, a, b):
    def deriv(x, u):
        x = np.ascontiguousarray(x)
        dz = np.empty(18)
        if not state_rhs(x, np.ascontiguousarray(u, dtype=float), P, a, b, dz):
            raise RHSFailure("singular or non-finite right-hand side")
        return dz

    return deriv


def _reduce_dependent(y: np.ndarray) -> np.ndarray:
    out = np.empty(8)
    to_reduced_kernel(np.ascontiguousarray(y[:18]), out)
    return out


def _reduce_reduced(model, x: np.ndarray) -> np.ndarray:
    n = model.n
    q = model.full_coordinates(x[:n])
    qd = np.zeros(4)
    qd[:n] = x[n:2 * n]
    return np.concatenate([q, qd])
