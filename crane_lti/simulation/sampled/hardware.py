"""The loop hardware of a sampled-data run: controller, sensors and actuators, checked.

:class:`Hardware` checks the controller (its commands, ``Ts``), the sensors (they
measure what the controller needs, on signals the model has) and the actuators (the
controller's commands) of a :class:`~crane_lti.simulation.loop_spec.LoopSpec` once,
and holds what the per-sample loop needs without re-validation: the true outputs of
named signals (:class:`Outputs`), the measurement, the controller's update and the
limits of :meth:`Actuators.apply <crane_lti.simulation.actuators.Actuators.apply>`
(:func:`limit`).
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np

from crane_lti.analysis.equilibria import trim
from crane_lti.analysis.linearization import LinearPlant
from crane_lti.checks import check_names
from crane_lti.controllers.protocol import DiscreteController, LoopContext, as_controller
from crane_lti.errors import SlowControllerWarning
from crane_lti.models.geometry import COORDS, INPUTS, POINTS, Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.simulation import bounds
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.inputs import Inputs
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.simulation.sampled.values import (
    Noise,
    command_values,
    sample_text,
    state_values,
)
from crane_lti.simulation.sensors import Sensors

__all__ = ["ACTUATED", "is_sampled"]

#: Inputs a controller may command.
ACTUATED: tuple[str, ...] = ("M", "F")
#: Reduced signals every model provides: coordinates and rates.
REDUCED_NAMES = COORDS + tuple(c + "_dot" for c in COORDS)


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


class Hardware:
    """The controller, sensors and actuators of one run, checked once.

    Parameters
    ----------
    controller : DiscreteController or control.StateSpace
        The controller (a StateSpace through :func:`as_controller`).
    model : DependentModel, CraneModel or LinearPlant
        The plant (which signals a sensor may measure).
    loop : LoopSpec
        Sensors, actuators, delay and noise seed.

    Attributes
    ----------
    ctrl : DiscreteController
        The controller.
    commands, measured : tuple of str
        Its commands and measured signals.
    Ts : float
        Sampling period [s].
    sensors, act : Sensors, Actuators
        The sensors and actuators (defaults filled in).
    meas_idx : numpy.ndarray
        The controller's measured signals among the sensors' signals.
    act_order, ctrl_of_act : numpy.ndarray
        Actuator order from controller order, and back.
    same_order : bool
        Whether the two orders are the same.
    cols : list of int
        The plant input columns of the actuators, in actuator order.
    delay : int
        Computation delay (samples, 0 to ``MAX_LOOP_DELAY``): the command limited at
        ``t_k`` is held over ``[t_{k+delay}, t_{k+delay+1})``.
    rng : numpy.random.Generator
        The noise source.
    inv_tau : numpy.ndarray
        ``1 / tau`` of the actuator lags (0: no lag); ``has_lag`` whether any.
    lim, step_max : numpy.ndarray
        Saturation limits and the largest change per sample (rate limit times ``Ts``).
    quantized : bool
        Whether a sensor quantizes (then the noise is drawn sample by sample).
    outputs : Outputs
        The true values of the sensors' signals.
    state_names : tuple of str
        The controller's states (set by :meth:`start`).
    budget : float
        ``LoopSpec.update_budget_s``: an update taking longer warns (once per run).
    slow : tuple or None
        ``(k, seconds)`` of the first update over the budget.
    """

    def __init__(self, controller, model, loop: LoopSpec) -> None:
        ctrl = self.ctrl = as_controller(controller)
        self.commands, self.measured = tuple(ctrl.commands), tuple(ctrl.measured)
        check_names(list(self.commands), ACTUATED, "command")
        self.Ts = float(ctrl.Ts)
        if not (math.isfinite(self.Ts) and self.Ts > 0):
            raise ValueError(f"controller.Ts must be > 0 s, got {ctrl.Ts!r}")
        self.sensors, self.meas_idx = _sensors(loop.sensors, ctrl, model)
        self.act, self.act_order = _actuators(loop.actuators, self.commands)
        self.delay, self.rng = loop.delay, loop.rng()
        names = list(self.act.names)
        self.cols = [INPUTS.index(c) for c in names]
        self.ctrl_of_act = np.array([names.index(c) for c in self.commands], dtype=int)
        self.same_order = bool(np.all(self.act_order == np.arange(len(self.commands))))
        tau = np.asarray(self.act.time_constants, dtype=float)
        self.inv_tau = np.where(tau > 0, 1.0 / np.where(tau > 0, tau, 1.0), 0.0)
        self.has_lag = bool(np.any(tau > 0))
        self.lim = np.asarray(self.act.limits, dtype=float)
        self.step_max = np.asarray(self.act.rate_limits, dtype=float) * self.Ts
        self.quantized = bool(np.any(self.sensors.quantum > 0))
        self.outputs = Outputs(self.sensors.names, getattr(model, "params", None))
        self.state_names: tuple[str, ...] = ()
        self.state_shape: tuple[int] = (0,)
        self.budget, self.slow = loop.update_budget_s, None

    def start(self, model, u_initial, red0: np.ndarray, t0: float):
        """The command before sample 0, and the controller reset to this run.

        Parameters
        ----------
        model : DependentModel, CraneModel or LinearPlant
            The plant (for the default: its trim).
        u_initial : tuple of float or None
            ``LoopSpec.u_initial`` (controller order); default the controller's
            ``u_op`` if it has one, else the plant's trim (``LinearPlant``: its ``u0``;
            otherwise :func:`crane_lti.trim` of the reduced model holding the initial th2
            and s).
        red0 : numpy.ndarray, shape (8,)
            The initial reduced state.
        t0 : float
            Start time [s].

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            ``u_initial`` in controller order and in actuator order.
        """
        m = len(self.commands)
        if u_initial is None:
            u_ctrl = _default_u_initial(self.ctrl, model, red0, self.commands)
        else:
            u_ctrl = np.array(u_initial, dtype=float)
            if u_ctrl.shape != (m,):
                raise ValueError(f"u_initial must have {m} values ({', '.join(self.commands)}), "
                                 f"got shape {u_ctrl.shape}")
        self.ctrl.reset(LoopContext(Ts=self.Ts, t0=t0, measured=self.measured,
                                    commands=self.commands, u_initial=u_ctrl.copy(),
                                    delay=self.delay))
        self.state_names = tuple(self.ctrl.state_names)
        self.state_shape = (len(self.state_names),)
        return u_ctrl, u_ctrl[self.act_order]

    def noise(self, n_k: int) -> Noise | None:
        """The noise of the run (drawn in chunks), or None when a sensor quantizes.

        :meth:`Sensors.measure` fills in C order: the numbers of sample-by-sample calls
        and of one draw for the whole run.
        """
        return None if self.quantized else Noise(self.sensors, self.rng, n_k)

    def measure(self, red: np.ndarray, noise: Noise | None, k: int) -> np.ndarray:
        """The sensors' reading of the reduced state ``red`` at sample ``k``."""
        if noise is None:
            return self.sensors.measure(self.outputs(red), self.rng)
        return self.outputs(red) + noise.at(k)

    def command(self, k: int, t: float, y_meas: np.ndarray, u_fb: np.ndarray) -> np.ndarray:
        """The controller's command of sample ``k`` at ``t``, checked, in actuator order.

        Booleans, complex or non-numeric values, a wrong length or non-finite values
        raise naming the sample and the controller; an update longer than ``budget``
        warns (:class:`~crane_lti.errors.SlowControllerWarning`, once per run; not the
        first update, which may compile or cache).
        """
        tic = bounds.now()
        u_cmd = self.ctrl.update(k, y_meas[self.meas_idx], u_fb)
        took = bounds.now() - tic
        if took > self.budget and self.slow is None and k > 0:  # 0: one-time set-up
            self._warn_slow(k, t, took)
        if not (type(u_cmd) is np.ndarray and u_cmd.dtype == np.float64
                and u_cmd.shape == self.act_order.shape and np.isfinite(u_cmd).all()):
            u_cmd = command_values(u_cmd, self.ctrl, k, t, self.commands)
        return u_cmd if self.same_order else u_cmd[self.act_order]

    def state(self, k: int, t: float) -> np.ndarray:
        """The controller's state before the update of sample ``k``, checked."""
        x = self.ctrl.state
        if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == self.state_shape:
            return x
        return state_values(x, self.ctrl, k, t, self.state_names)

    def _warn_slow(self, k: int, t: float, took: float) -> None:
        self.slow = (k, took)
        warnings.warn(
            f"{sample_text(self.ctrl, 'update', k, t)} took {took:.3g} s, more than "
            f"LoopSpec(update_budget_s={self.budget:g}); the run may take long: bound it "
            "with SimOptions(max_wall_time_s=...) (warned once per run)",
            SlowControllerWarning, stacklevel=6)

    def feedback(self, held: np.ndarray) -> np.ndarray:
        """The held command in controller order (what the controller sees next)."""
        return held if self.same_order else held[self.ctrl_of_act]


def limit(u_cmd, u_prev, lim, step_max):
    """:meth:`Actuators.apply` without argument checks: saturation, then the rate limit."""
    sat = np.abs(u_cmd) > lim
    u = np.minimum(np.maximum(u_cmd, -lim), lim)
    rate = np.abs(u - u_prev) > step_max
    u = np.minimum(np.maximum(u, u_prev - step_max), u_prev + step_max)
    return u, sat, rate


def check_open_loop(inp: Inputs | None, T: np.ndarray, cols: list[int],
                    U: np.ndarray | None = None) -> None:
    """Raise if the open-loop inputs are nonzero on a commanded input (at times T)."""
    U = inp.sample(T) if U is None else U
    bad = np.any(U[:, cols] != 0.0, axis=0)
    if np.any(bad):
        names = [INPUTS[c] for c, b in zip(cols, bad, strict=True) if b]
        raise ValueError(
            f"inputs give nonzero open-loop {names}, which the controller commands; the "
            "commands replace them (pass only the disturbance inputs, e.g. Fw1, Fw2)")


class Outputs:
    """True values of named signals from a reduced state ``(y1, th1, th2, s, rates)``.

    Points come from :class:`~crane_lti.models.geometry.Kinematics` (the one kinematic
    description).

    Parameters
    ----------
    names : tuple of str
        The signals.
    params : CraneParams or None
        The model's parameters (for points).
    """

    def __init__(self, names: tuple[str, ...], params) -> None:
        self.names = names
        self.red = [(i, REDUCED_NAMES.index(n)) for i, n in enumerate(names)
                    if n in REDUCED_NAMES]
        pts = [(i, n) for i, n in enumerate(names) if n not in REDUCED_NAMES]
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


def _available(model) -> tuple[str, ...]:
    """Signals a sensor may measure on this model."""
    params = getattr(model, "params", None)
    pts = () if params is None else tuple(f"{c}{p}" for p in POINTS for c in ("x", "y"))
    return REDUCED_NAMES + pts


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
    """``u_op`` of the controller, else the plant's trim: see :meth:`Hardware.start`."""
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
