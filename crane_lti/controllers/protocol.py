"""The discrete-time controller protocol of the sampled-data loop, and its linear form.

A sampled-data loop runs a controller every ``Ts`` seconds. At sample ``k``
(time ``t_k = t0 + k Ts``) it measures ``y_k`` (the controller's :attr:`measured`
signals, physical units, totals: not deviations) and calls::

    u_command_k = controller.update(k, y_k, u_applied_prev)

where ``u_applied_prev`` is the command that was applied (after saturation and rate
limits, before any actuator lag) over ``[t_{k-1}, t_k)``; at ``k = 0`` it is the
context's ``u_initial``. ``u_command_k`` (totals of the controller's :attr:`commands`,
e.g. ``M`` [N m] and ``F`` [N], trim included) is held by a zero-order hold over
``[t_k, t_{k+1})``, or over ``[t_{k+d}, t_{k+d+1})`` with a computation delay of ``d``
samples (0 to :data:`MAX_LOOP_DELAY`; the initial command is held before).
Feeding back the applied command lets an estimator see what the plant really got
(saturation is then modelled; an actuator lag is not, unless the design includes it).

Anything with these attributes and methods is a controller (:class:`DiscreteController`);
:class:`LinearController` is the linear time-invariant form used by the discrete
designs, and :func:`as_controller` also accepts a discrete :class:`control.StateSpace`
with named inputs (measured signals) and outputs (commands).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import control
import numpy as np

from crane_lti.checks import as_array, as_float, check_names

__all__ = [
    "MAX_LOOP_DELAY",
    "check_context",
    "DiscreteController",
    "LinearController",
    "LoopContext",
    "as_controller",
]

#: Largest computation delay of a loop [samples]: ``LoopSpec(delay=...)`` of the
#: sampled-data simulation, ``feedback_loop(delay=...)`` and ``linear_loop(delay=...)``
#: take 0 to 5 (a 10 Hz crane loop has 1-2 samples of I/O, bus and valve; a validation
#: may draw the plant's delay up to 5). A design model takes fewer
#: (:data:`~crane_lti.controllers.discrete.MAX_DESIGN_DELAY`).
MAX_LOOP_DELAY = 5


@dataclass(frozen=True, eq=False)
class LoopContext:
    """What the sampled-data loop tells a controller when a run starts.

    Attributes
    ----------
    Ts : float
        Sample period [s].
    t0 : float
        Time of sample 0 [s].
    measured : tuple of str
        Names of the measured signals passed to ``update``, in order.
    commands : tuple of str
        Names of the commands ``update`` returns, in order.
    u_initial : numpy.ndarray
        Total command applied before sample 0 (e.g. the trim), shape ``(len(commands),)``.
    delay : int
        Computation delay in samples (0 to :data:`MAX_LOOP_DELAY`).
    """

    Ts: float
    t0: float
    measured: tuple[str, ...]
    commands: tuple[str, ...]
    u_initial: np.ndarray
    delay: int = 0


@runtime_checkable
class DiscreteController(Protocol):
    """A controller with state, run every ``Ts`` seconds by the sampled-data loop.

    Attributes
    ----------
    Ts : float
        Sample period [s] the controller was designed for.
    measured : tuple of str
        Signals it reads (e.g. ``("y1", "th1", "th2", "s")``).
    commands : tuple of str
        Commands it returns (e.g. ``("M", "F")``).
    state_names : tuple of str
        Names of its internal states (may be empty).
    """

    Ts: float
    measured: tuple[str, ...]
    commands: tuple[str, ...]
    state_names: tuple[str, ...]

    def reset(self, context: LoopContext) -> None:
        """Set the initial state for a run.

        Parameters
        ----------
        context : LoopContext
            The run: sample period, signal names, initial command.
        """

    def update(self, k: int, y: np.ndarray, u_applied: np.ndarray) -> np.ndarray:
        """Return the total command for sample ``k``.

        Parameters
        ----------
        k : int
            Sample index (time ``t0 + k Ts``).
        y : numpy.ndarray
            Measured signals (totals), in the order of ``measured``.
        u_applied : numpy.ndarray
            Command applied over the previous sample (totals), order of ``commands``.

        Returns
        -------
        numpy.ndarray
            Total command, in the order of ``commands``.
        """

    @property
    def state(self) -> np.ndarray:
        """The current internal state, shape ``(len(state_names),)``."""


@dataclass(eq=False)
class LinearController:
    """A linear discrete-time controller around an operating point.

    With deviations ``dy = y - y_op`` and ``du = u_applied - u_op``::

        x[k+1] = A x[k] + By dy[k] + Bu du[k-1]
        u[k]   = u_op + C x[k] + Dy dy[k] + Du du[k-1]

    (``du[k-1]`` is the command applied over the previous sample.) A static gain
    ``u = u_op - K (y - y_op)`` has no states and ``Dy = -K``.

    Parameters
    ----------
    A, By, Bu, C, Dy, Du : array_like
        Matrices; shapes ``(nx, nx)``, ``(nx, ny)``, ``(nx, nu)``, ``(nu, nx)``,
        ``(nu, ny)``, ``(nu, nu)``. ``Bu`` and ``Du`` default to zero.
    Ts : float
        Sample period [s] (> 0).
    measured, commands : sequence of str
        Names of ``y`` and ``u``.
    y_op, u_op : array_like
        Operating point (totals, physical units).
    state_names : sequence of str, optional
        Default ``xc0, xc1, ...``.
    x0 : array_like, optional
        Initial state (default zero).
    recipe : dict, optional
        How the controller was designed (name and parameters), kept for files.
    """

    A: np.ndarray
    By: np.ndarray
    C: np.ndarray
    Dy: np.ndarray
    Ts: float
    measured: tuple[str, ...]
    commands: tuple[str, ...]
    y_op: np.ndarray
    u_op: np.ndarray
    Bu: np.ndarray | None = None
    Du: np.ndarray | None = None
    state_names: tuple[str, ...] | None = None
    x0: np.ndarray | None = None
    recipe: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.measured = tuple(self.measured)
        self.commands = tuple(self.commands)
        ny, nu = len(self.measured), len(self.commands)
        self.Ts = as_float(self.Ts, "Ts", low=0.0, low_open=True)
        def mat(value, name, shape):
            if value is None:
                return np.zeros(shape)
            arr = as_array(value, name, real=True)
            if arr.size != shape[0] * shape[1]:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            return arr.reshape(shape)

        nx = int(np.shape(self.A)[0]) if np.ndim(self.A) else 0
        self.A = mat(self.A, "A", (nx, nx))
        self.By = mat(self.By, "By", (nx, ny))
        self.Bu = mat(self.Bu, "Bu", (nx, nu))
        self.C = mat(self.C, "C", (nu, nx))
        self.Dy = mat(self.Dy, "Dy", (nu, ny))
        self.Du = mat(self.Du, "Du", (nu, nu))
        self.y_op = as_array(self.y_op, "y_op", real=True).reshape(-1)
        self.u_op = as_array(self.u_op, "u_op", real=True).reshape(-1)
        if self.y_op.shape != (ny,):
            raise ValueError(f"y_op must have shape ({ny},), got {self.y_op.shape}")
        if self.u_op.shape != (nu,):
            raise ValueError(f"u_op must have shape ({nu},), got {self.u_op.shape}")
        if self.state_names is None:
            self.state_names = tuple(f"xc{i}" for i in range(nx))
        self.state_names = tuple(self.state_names)
        if len(self.state_names) != nx:
            raise ValueError(f"state_names must have {nx} names, got {len(self.state_names)}")
        self.x0 = np.zeros(nx) if self.x0 is None else as_array(self.x0, "x0", real=True)
        if self.x0.shape != (nx,):
            raise ValueError(f"x0 must have shape ({nx},), got {self.x0.shape}")
        self._x = self.x0.copy()
        self._du_prev = np.zeros(nu)

    # ------------------------------------------------------------------ protocol
    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the state to ``x0``; check the loop's names and sample period.

        Parameters
        ----------
        context : LoopContext, optional
            The run; its ``measured``/``commands`` must contain this controller's.
        """
        self._x = self.x0.copy()
        self._du_prev = np.zeros(len(self.commands))
        if context is None:
            return
        check_context(self, context)

    def update(self, k: int, y: np.ndarray, u_applied: np.ndarray) -> np.ndarray:
        """One sample: the total command from the measurement and the applied command.

        Parameters
        ----------
        k : int
            Sample index (unused by a time-invariant controller).
        y : numpy.ndarray, shape (ny,)
            Measured signals (totals).
        u_applied : numpy.ndarray, shape (nu,)
            Command applied over the previous sample (totals).

        Returns
        -------
        numpy.ndarray, shape (nu,)
        """
        dy = np.asarray(y, dtype=float) - self.y_op
        du = np.asarray(u_applied, dtype=float) - self.u_op
        u = self.u_op + self.C @ self._x + self.Dy @ dy + self.Du @ du
        self._x = self.A @ self._x + self.By @ dy + self.Bu @ du
        return u

    @property
    def state(self) -> np.ndarray:
        """Current controller state, shape ``(nx,)``."""
        return self._x.copy()

    # ------------------------------------------------------------------ views
    def ss(self) -> control.StateSpace:
        """The controller as a named discrete :class:`control.StateSpace`.

        Inputs are the measured deviations then the applied-command deviations
        (``<name>_applied``); outputs are the command deviations.
        """
        nx = self.A.shape[0]
        A = self.A if nx else np.zeros((0, 0))
        return control.ss(
            A,
            np.hstack([self.By, self.Bu]),
            self.C,
            np.hstack([self.Dy, self.Du]),
            self.Ts,
            inputs=list(self.measured) + [f"{c}_applied" for c in self.commands],
            outputs=list(self.commands),
            states=list(self.state_names) if nx else None,
            name="controller",
        )


def check_context(controller, context: LoopContext) -> None:
    """Check a loop's context against a discrete controller (the one check of ``reset``).

    Parameters
    ----------
    controller : DiscreteController
        The controller (its ``Ts``, ``measured`` and ``commands``).
    context : LoopContext
        The loop it is reset for.

    Raises
    ------
    ValueError
        If the loop's sample time differs from the controller's (relative 1e-9), or
        it does not measure every signal or command every input the controller names.
    """
    if not np.isclose(context.Ts, controller.Ts, rtol=1e-9, atol=0.0):
        raise ValueError(f"the loop runs at Ts = {context.Ts:g} s but the controller was "
                         f"designed for Ts = {controller.Ts:g} s")
    check_names(controller.measured, context.measured, "measured signal")
    check_names(controller.commands, context.commands, "command")


def as_controller(
    controller,
    *,
    y_op: Sequence[float] | None = None,
    u_op: Sequence[float] | None = None,
) -> DiscreteController:
    """Accept a :class:`DiscreteController` or a discrete named :class:`control.StateSpace`.

    Parameters
    ----------
    controller : DiscreteController or control.StateSpace
        A StateSpace must be discrete (``dt > 0``), with inputs named after measured
        signals and outputs after commands; it maps deviations ``y - y_op`` to ``u - u_op``.
    y_op, u_op : array_like, optional
        Operating point of a StateSpace controller (default zero).

    Returns
    -------
    DiscreteController

    Raises
    ------
    TypeError
        If ``controller`` is neither.
    ValueError
        If a StateSpace is continuous or has unnamed signals.
    """
    if isinstance(controller, control.StateSpace):
        dt = controller.dt
        if dt is None or dt is True or not (isinstance(dt, int | float) and dt > 0):
            raise ValueError(
                "a StateSpace controller must be discrete with dt > 0 (e.g. from "
                f"control.sample_system), got dt = {dt!r}"
            )
        ny, nu = controller.ninputs, controller.noutputs
        y_op = np.zeros(ny) if y_op is None else y_op
        u_op = np.zeros(nu) if u_op is None else u_op
        return LinearController(
            A=controller.A,
            By=controller.B,
            C=controller.C,
            Dy=controller.D,
            Ts=float(dt),
            measured=tuple(controller.input_labels),
            commands=tuple(controller.output_labels),
            y_op=y_op,
            u_op=u_op,
            state_names=tuple(controller.state_labels),
            recipe={"name": "StateSpace"},
        )
    if isinstance(controller, DiscreteController):
        return controller
    raise TypeError(
        "controller must implement DiscreteController (Ts, measured, commands, "
        "state_names, reset, update, state) or be a discrete control.StateSpace, got "
        f"{type(controller).__name__}"
    )
