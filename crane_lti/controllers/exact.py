"""The compensator with the model's exact kinematics and dynamics in the loop.

A :class:`~crane_lti.controllers.compensator.Compensator` is linear: its estimator and
its gain come from the linearization. Two nonlinear parts of the crane matter for the
load point P when the boat moves by metres:

* **Exact output.** The regulated output inside the feedback is the exact ``z(q_hat)``
  of the model's kinematics (the load point ``P(q_hat)``), not ``C_z x_hat``.
* **Exact dynamics.** The model's equations ``M(q) qdd + H(q, qd) = S(q) u`` differ
  from the linear ``M0 dqdd + D dqd + K dq = S0 du`` by terms of second order in the
  motion (centrifugal and Coriolis terms, the gravity and cable moments of the swinging
  arm, the lever arms of the hull forces). At the estimate ``x_hat``, with the linear
  design's command ``u_lin`` and the estimated wave forces, the difference is written
  as an *equivalent input* ``d`` on the wave forces and the commands: the linear model
  driven by ``du + d`` has the model's accelerations,

  ``M0^-1 (S0 (du + d) - D dqd - K dq) = qdd(q, qd, u)``,

  and the command cancels its part on the actuated directions: ``u = u_lin - d_u``.
  The estimator is then driven by the linear-equivalent command ``u_applied + d_u``,
  with ``d_u`` evaluated at the applied command and the estimate of that sample (so it
  sees saturation); with a computation delay in the design the estimator's delay
  states are driven by the controller's own linear command, and the correction is
  evaluated at the prediction of the sample where the command acts (``x[k+d|k]`` with
  a design delay of ``d`` samples: the model run ``d - 1`` samples past ``x[k+1|k]``,
  the commands already in its delay states included). ``d`` is of
  second order in the deviations, so the linearized loop (its eigenvalues, margins and
  the H2 prediction) is that of the linear design. With actuator lags in the design
  (states ``M_act``, ``F_act`` after the plant's) the load point and the correction are
  evaluated on the crane's states, the correction at the command (it varies at the wave
  frequencies, slowly against lags of 0.1 s) and goes through the lag with the command.

:func:`exact_output_controller` builds the controller from a compensator;
:class:`DynamicsCorrection` is the equivalent-input map.
"""

from __future__ import annotations

import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import as_array, as_bool, as_float, as_int, check_names
from crane_lti.controllers.compensator import Compensator, estimator_controller
from crane_lti.controllers.discrete import MAX_DESIGN_DELAY, delayed_signal
from crane_lti.controllers.protocol import LinearController, LoopContext, check_context
from crane_lti.models.dependent import kernel_parameters, reduced_accelerations
from crane_lti.models.nonlinear import CraneModel

__all__ = ["DynamicsCorrection", "ExactOutputController", "exact_output_controller",
           "exact_output_map", "linear_output_map", "wave_force_map"]

#: What the output map of an :class:`ExactOutputController` is.
OUTPUT_KINDS: tuple[str, ...] = ("exact", "linear", "custom")
#: The wave-force inputs of the crane models.
WAVE_INPUTS: tuple[str, str] = ("Fw1", "Fw2")


def _complement_transform(Cz: np.ndarray, n: int) -> tuple[np.ndarray, list[int]]:
    """T = [Cz; unit rows] invertible, the unit rows chosen greedily among the states."""
    rows, chosen = list(Cz), []
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        trial = np.array(rows + [e])
        if np.linalg.matrix_rank(trial, tol=1e-9 * np.linalg.norm(trial)) == len(rows) + 1:
            rows.append(e)
            chosen.append(i)
        if len(rows) == n:
            break
    T = np.array(rows)
    if T.shape != (n, n):
        raise ValueError("the regulated outputs are not independent functions of the state")
    return T, chosen


def exact_output_map(model, names):
    """``x_total -> z_total``: the regulated outputs ``names`` of the model's kinematics.

    Parameters
    ----------
    model : SecondOrderSystem
        E.g. a :class:`~crane_lti.CraneModel` (its ``outputs(x, names)``).
    names : sequence of str
        Regulated outputs, e.g. ``("xP", "yP")``.
    """
    names = list(names)

    def output_map(x):
        return model.outputs(x, names)

    return output_map


def linear_output_map(Cz, x_op, z_op):
    """``x_total -> z_total``: the linear ``z_op + C_z (x - x_op)``.

    Parameters
    ----------
    Cz : array_like, shape (p, n)
        Regulated outputs on the plant states.
    x_op, z_op : array_like
        Operating state and regulated outputs (totals).
    """
    Cz = np.asarray(Cz, dtype=float)
    x_op = np.asarray(x_op, dtype=float).reshape(-1)
    z_op = np.asarray(z_op, dtype=float).reshape(-1)

    def output_map(x):
        return z_op + Cz @ (np.asarray(x, dtype=float) - x_op)

    return output_map


class DynamicsCorrection:
    """The model's nonlinear dynamics as an equivalent input of its linearization.

    For a state ``x = (q, qd)`` and total inputs ``u`` (``Fw1, Fw2, M, F``), the
    equivalent input ``d`` on the columns ``WAVE_INPUTS + commands`` solves

    ``S0[:, cols] d = M0 qdd(q, qd, u) + D dqd + K dq - S0 du``

    (``qdd`` the model's accelerations, ``dq = q - q0`` etc. the deviations of the
    linearization ``lin``): the linear model driven by ``du + d`` has the model's
    accelerations at x. ``d`` vanishes at the operating point with its first
    derivatives (it is of second order in the deviations).

    Parameters
    ----------
    lin : LinearModel
        The linearization; ``lin.model`` gives the accelerations.
    commands : sequence of str
        The controller's commands (columns of the correction besides the wave forces).
    compiled : bool, optional
        Compute ``qdd`` by the compiled kernel
        :func:`crane_lti.models.dependent.reduced_accelerations` (the dependent model's
        equations read in reduced coordinates, about 1 us) when ``lin.model`` is a
        :class:`~crane_lti.CraneModel` with a free telescope (default True); otherwise,
        and for any other model (a locked telescope, a linear plant), by
        ``lin.model.accelerations``. Both are the same physics (equal to rounding).

    Attributes
    ----------
    compiled : bool
        Whether the compiled path is used.

    Raises
    ------
    TypeError
        If ``lin`` is not a :class:`~crane_lti.analysis.linearization.LinearModel`.
    ValueError
        If the wave forces and the commands do not span the coordinates one to one
        (``S0[:, cols]`` not square or singular).
    """

    def __init__(self, lin: LinearModel, commands, compiled: bool = True) -> None:
        if not isinstance(lin, LinearModel):
            raise TypeError(f"lin must be a LinearModel, got {type(lin).__name__}")
        commands = tuple(check_names(commands, lin.inputs, "command"))
        if len(set(commands)) != len(commands) or set(commands) & set(WAVE_INPUTS):
            raise ValueError(f"commands must be distinct inputs other than the wave forces "
                             f"{WAVE_INPUTS}, got {commands}")
        self.lin = lin
        self.commands = commands
        self.columns = [lin.inputs.index(c) for c in WAVE_INPUTS + commands]
        S0 = np.asarray(lin.S, dtype=float)[:, self.columns]
        if S0.shape[0] != S0.shape[1]:
            raise ValueError(
                f"exact dynamics need as many wave forces and commands as coordinates: "
                f"{lin.n} coordinates {lin.coords}, inputs {WAVE_INPUTS + commands}")
        cond = np.linalg.cond(S0)
        if not np.isfinite(cond) or cond > 1e12:
            raise ValueError(f"the inputs {WAVE_INPUTS + commands} do not reach every "
                             f"coordinate independently (cond(S0) = {cond:.3g})")
        n = self._n = lin.n
        self._command_rows = slice(len(WAVE_INPUTS), len(self.columns))
        # d = G (z - z0), z = (qdd, q, qd, u), G = S0[:, cols]^-1 [M, K, D, -S],
        # z0 = (0, q0, qd0, u0): the residual above with the deviations as deviations
        blocks = np.hstack([np.asarray(a, dtype=float) for a in (lin.M, lin.K, lin.D)]
                           + [-np.asarray(lin.S, dtype=float)])
        self._G = np.ascontiguousarray(np.linalg.solve(S0, blocks))
        self._z0 = np.concatenate([np.zeros(n), np.asarray(lin.q0, dtype=float),
                                   np.asarray(lin.qd0, dtype=float),
                                   np.asarray(lin.u0, dtype=float)])
        self._z = np.zeros(3 * n + len(lin.inputs))
        self._shapes = ((2 * n,), (len(lin.inputs),))
        model = lin.model
        self.compiled = (as_bool(compiled, "compiled") and type(model) is CraneModel
                         and model.lock_s is None and lin.n == 4 and len(lin.inputs) == 4)
        if self.compiled:
            self._P = kernel_parameters(model.params)

    def _compiled_call(self, x, u) -> np.ndarray:
        """:meth:`__call__` by the compiled accelerations (checks: shape, finiteness)."""
        n, z = self._n, self._z
        try:
            xa = np.asarray(x, dtype=float)
            ua = np.asarray(u, dtype=float)
        except (TypeError, ValueError):  # not numeric: as_array below names it
            xa = ua = None
        if xa is None or xa.shape != self._shapes[0] or ua.shape != self._shapes[1]:
            xa = as_array(x, "x", 2 * n, real=True)  # its message for a wrong last axis
            ua = as_array(u, "u", self._shapes[1][0], real=True)
            raise ValueError(f"x must have shape {self._shapes[0]} and u shape "
                             f"{self._shapes[1]}, got {xa.shape} and {ua.shape}")
        z[n:3 * n] = xa
        z[3 * n:] = ua
        # the kernel reads q, qd, u from z and writes qdd into it (views made here, so a
        # pickled or copied correction keeps working)
        if not reduced_accelerations(z[n:2 * n], z[2 * n:3 * n], z[3 * n:], self._P, z[:n]):
            as_array(xa, "x")
            as_array(ua, "u")  # non-finite values: their message
            raise FloatingPointError("the equations of motion are singular or not finite "
                                     "at this state")
        return self._G @ (z - self._z0)

    def __call__(self, x, u) -> np.ndarray:
        """Equivalent input ``d`` on ``WAVE_INPUTS + commands`` at state x, inputs u.

        Parameters
        ----------
        x : array_like, shape (2n,)
            State (totals).
        u : array_like, shape (4,)
            Inputs ``Fw1, Fw2, M, F`` (totals).

        Returns
        -------
        numpy.ndarray
            ``d`` in the units of the inputs [N, N m].
        """
        if self.compiled:
            return self._compiled_call(x, u)
        lin, n = self.lin, self._n
        x = as_array(x, "x", 2 * n)
        u = as_array(u, "u", len(lin.inputs))
        if x.ndim != 1 or u.ndim != 1:
            raise ValueError(f"x and u must be one state and one input vector, shapes "
                             f"({2 * n},) and ({len(lin.inputs)},); got {x.shape}, {u.shape}")
        qdd = lin.model.accelerations(x[:n], x[n:], u)
        return self._G @ (np.concatenate([qdd, x, u]) - self._z0)

    def command_part(self, d: np.ndarray) -> np.ndarray:
        """The part of ``d`` on the commands (what the controller cancels).

        Parameters
        ----------
        d : numpy.ndarray
            From :meth:`__call__`.
        """
        return d[self._command_rows]


class ExactOutputController:
    """The compensator's estimator with the exact regulated output (and dynamics).

    The estimator is that of the :class:`~crane_lti.controllers.compensator.Compensator`.
    The plant-state part of the feedback ``F x_hat`` is written in coordinates
    ``[z; N x]`` (``z = C_z x``, ``N`` unit rows completing an invertible transform
    ``T``), and the linear ``z = C_z x_hat`` is replaced by
    ``output_map(x_op + x_hat) - z_op``: with the crane's model the exact load point
    ``P(q_hat)`` of its kinematics. With a linear ``output_map`` it equals the linear
    controller. With ``dynamics`` (a :class:`DynamicsCorrection`) the command is
    ``u_lin - d_u`` and the estimator is driven by ``u_applied + d_u(u_applied)`` (see
    the module docstring). Build it with :func:`exact_output_controller`.

    Parameters
    ----------
    matrices : dict
        ``A, B, C, L, Lu`` (estimator: model, command columns, measurement matrix,
        filter gain, gain of the fed-back estimate), ``F`` (gain on the augmented
        estimate), ``Cz`` (regulated outputs on the plant states); with ``dynamics``
        also ``Hw`` (the wave forces' deviations from the augmented estimate, (2, n_aug)).
    output_map : callable
        ``output_map(x_total) -> z_total`` for the plant state (totals), e.g.
        ``lambda x: model.outputs(x, ("xP", "yP"))``.
    x_op, z_op, y_op, u_op : array_like
        Operating plant state, regulated outputs, measurements and commands (totals);
        ``x_op`` is the state ``output_map`` and ``dynamics`` read: the first states of
        the estimate (a design's actuator-lag states ``M_act``, ``F_act`` follow them,
        inside ``Cz``'s columns).
    Ts : float
        Sample period [s].
    measured, commands, regulated, state_names : sequence of str
        Names.
    delay : int
        Computation delay of the design model (0 to
        :data:`~crane_lti.controllers.discrete.MAX_DESIGN_DELAY`).
    recipe : dict
        Design recipe (``"output_map"``, ``"exact_output"`` and ``"exact_dynamics"`` are
        added).
    dynamics : DynamicsCorrection, optional
        Cancel the model's nonlinear dynamics on the commands (default: no).
    output_kind : {"exact", "linear", "custom"}, optional
        What ``output_map`` is (recorded in the recipe; a controller file rebuilds
        "exact" and "linear" maps and refuses "custom").

    Attributes
    ----------
    matrices : dict
        The arrays above (written by :func:`~crane_lti.controllers.save_controller`).
    dynamics : DynamicsCorrection or None
        The correction.
    """

    def __init__(self, matrices, output_map, x_op, z_op, y_op, u_op, Ts, measured, commands,
                 regulated, state_names, delay, recipe, dynamics=None,
                 output_kind: str = "exact") -> None:
        if not callable(output_map):
            raise TypeError("output_map must be callable: x_total -> z_total")
        need = ("A", "B", "C", "L", "Lu", "F", "Cz") + (("Hw",) if dynamics is not None
                                                         else ())
        missing = [k for k in need if k not in matrices]
        if missing:
            raise ValueError(f"matrices is missing {missing}")
        if dynamics is not None and not isinstance(dynamics, DynamicsCorrection):
            raise TypeError(f"dynamics must be a DynamicsCorrection or None, got "
                            f"{type(dynamics).__name__}")
        self.matrices = {k: np.asarray(matrices[k], dtype=float) for k in need}
        m = self.matrices
        self.output_map = output_map
        self.Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        self.measured, self.commands = tuple(measured), tuple(commands)
        self.regulated, self.state_names = tuple(regulated), tuple(state_names)
        self.dynamics = dynamics
        if output_kind not in OUTPUT_KINDS:
            raise ValueError(f"output_kind must be one of {', '.join(OUTPUT_KINDS)}, got "
                             f"{output_kind!r}")
        self.recipe = dict(recipe, output_map=output_kind, exact_output=output_kind == "exact",
                           exact_dynamics=dynamics is not None)
        self.x_op = np.asarray(x_op, dtype=float).reshape(-1)
        self.z_op = np.asarray(z_op, dtype=float).reshape(-1)
        self.y_op = np.asarray(y_op, dtype=float).reshape(-1)
        self.u_op = np.asarray(u_op, dtype=float).reshape(-1)
        self.delay = as_int(delay, "delay", low=0, high=MAX_DESIGN_DELAY)
        nm = self.x_op.size
        Cz = m["Cz"]
        n = Cz.shape[1] if Cz.ndim == 2 else -1  # the plant states, actuator lags included
        if Cz.ndim != 2 or Cz.shape[0] != self.z_op.size or not nm <= n <= m["A"].shape[0]:
            raise ValueError(f"Cz must have shape ({self.z_op.size}, n) with x_op's {nm} "
                             f"states <= n <= the estimator's {m['A'].shape[0]}, got "
                             f"{Cz.shape}")
        if dynamics is not None:
            if tuple(dynamics.commands) != self.commands:
                raise ValueError(f"dynamics corrects {dynamics.commands}, the controller "
                                 f"commands {self.commands}")
            if m["Hw"].shape != (len(WAVE_INPUTS), m["A"].shape[0]):
                raise ValueError(f"Hw must have shape ({len(WAVE_INPUTS)}, "
                                 f"{m['A'].shape[0]}), got {m['Hw'].shape}")
            lin = dynamics.lin
            if lin.x0().size != nm or not np.allclose(lin.x0(), self.x_op, rtol=1e-9,
                                                      atol=1e-12):
                raise ValueError("dynamics is linearized at another operating state than "
                                 "x_op")
            self._u_full = np.asarray(lin.u0, dtype=float).copy()
            self._wcols = [lin.inputs.index(c) for c in WAVE_INPUTS]
            self._ucols = [lin.inputs.index(c) for c in self.commands]
        T, _ = _complement_transform(Cz, n)
        self._n, self._nm, self._p = n, nm, Cz.shape[0]
        self._T = T
        self._Knew = m["F"][:, :n] @ np.linalg.inv(T)
        self._Frest = m["F"].copy()
        self._Frest[:, :n] = 0.0
        self._s = np.zeros(m["A"].shape[0])
        self._d = np.zeros(len(self.commands))
        self._xh: np.ndarray | None = None
        self._du: np.ndarray | None = None

    def reset(self, context: LoopContext | None = None) -> None:
        """Zero the estimator state; check the loop's names and sample period.

        Parameters
        ----------
        context : LoopContext, optional
            The run.
        """
        self._s = np.zeros(self.matrices["A"].shape[0])
        self._d = np.zeros(len(self.commands))
        self._xh = None
        self._du = None
        if context is None:
            return
        check_context(self, context)

    def command_deviation(self, xh: np.ndarray) -> np.ndarray:
        """``du = -F x_hat`` with the exact regulated output (the linear design's command).

        Parameters
        ----------
        xh : numpy.ndarray
            Augmented estimate (deviations; the plant states first).
        """
        n, p = self._n, self._p
        x = xh[:n]
        z = np.asarray(self.output_map(self.x_op + x[:self._nm]), dtype=float) - self.z_op
        coords = self._T @ x
        coords[:p] = z
        return -self._Knew @ coords - self._Frest @ xh

    @property
    def output_gain(self) -> np.ndarray:
        """``K_z``: the gain on the regulated outputs, ``du = -F x_hat - K_z (z - C_z x)``.

        :meth:`command_deviation` written without the transform: the exact output
        ``z`` replaces ``C_z x`` through ``K_z = (F T^-1)[:, :p]``, shape
        ``(n_commands, p)``.
        """
        return self._Knew[:, :self._p].copy()

    def correction(self, xh: np.ndarray, du: np.ndarray) -> np.ndarray:
        """The commands' part ``d_u`` of the dynamics correction (zero without dynamics).

        Parameters
        ----------
        xh : numpy.ndarray
            Augmented estimate (deviations).
        du : numpy.ndarray
            The linear design's command deviation.
        """
        if self.dynamics is None:
            return np.zeros(len(self.commands))
        u = self._u_full.copy()
        u[self._wcols] += self.matrices["Hw"] @ xh
        u[self._ucols] = self.u_op + du
        return self.dynamics.command_part(self.dynamics(self.x_op + xh[:self._nm], u))

    def update(self, k: int, y: np.ndarray, u_applied: np.ndarray) -> np.ndarray:
        """One sample (see :class:`~crane_lti.controllers.protocol.DiscreteController`).

        Parameters
        ----------
        k : int
            Sample index (unused).
        y : numpy.ndarray
            Measured totals.
        u_applied : numpy.ndarray
            Command applied over the previous sample (totals).

        Returns
        -------
        numpy.ndarray
            Command totals.
        """
        m = self.matrices
        dy = np.asarray(y, dtype=float) - self.y_op
        if self.delay == 0:
            # the linear-equivalent input of the last sample: the applied command (after
            # saturation) plus the correction at it, at the estimate of that sample
            du_app = np.asarray(u_applied, dtype=float) - self.u_op
            if self._xh is not None:
                du_app = du_app + self.correction(self._xh, du_app)
            xp = self._s + m["B"] @ du_app
        else:  # the delay states are driven by the controller's own (linear) command
            xp = self._s
        innov = dy - m["C"] @ xp
        xh = xp + m["Lu"] @ innov
        du = self.command_deviation(xh)
        self._s = m["A"] @ (xp + m["L"] @ innov) + (m["B"] @ du if self.delay else 0.0)
        # the correction where the command acts: at x[k|k], or with a design delay d at
        # the prediction x[k+d|k] (the command goes out over [t_k+d, t_k+d+1))
        self._xh = xh
        self._d = self.correction(xh if self.delay == 0 else self.prediction(), du)
        self._du = du
        return self.u_op + du - self._d

    def track(self, u_out: np.ndarray) -> None:
        """Tell the estimator the command that went out after :meth:`update`, if another.

        With a design delay the estimator's delay states are driven by the controller's
        own command; when the loop sends another one (e.g. a scheduled blend of several
        designs, :class:`~crane_lti.controllers.scheduled.ScheduledController`), they
        are driven by its linear equivalent ``u_out - u_op + d_u`` instead, so the
        estimate stays that of the loop that runs. Delay 0: nothing to do (the applied
        command comes in at the next update).

        Parameters
        ----------
        u_out : numpy.ndarray
            The command sent (totals, in this controller's frame).
        """
        if self.delay == 0 or self._du is None:
            return
        du_out = np.asarray(u_out, dtype=float) - self.u_op + self._d
        self._s = self._s + self.matrices["B"] @ (du_out - self._du)
        self._du = du_out

    def prediction(self) -> np.ndarray:
        """``x[k+d|k]`` after an update: where a command of a design delay ``d`` acts.

        The estimator state ``x[k+1|k]`` run ``d - 1`` samples through the model ``A``
        (the commands in its delay states move the plant; later commands do not reach
        it before ``t_{k+d}``). Delay 0: ``x[k+1|k]`` (not used by :meth:`update`).
        """
        x = self._s
        for _ in range(self.delay - 1):
            x = self.matrices["A"] @ x
        return x

    @property
    def state(self) -> np.ndarray:
        """Estimator state (as in the linear controller)."""
        return self._s.copy()

    def linear_controller(self) -> LinearController:
        """The controller's linear form at its operating point: the compensator's.

        The exact load point ``output_map(x_op + x_hat) - z_op`` linearizes to
        ``C_z x_hat`` (the model's kinematics at ``x_op``, or a ``"linear"`` map) and the
        dynamics correction ``d`` is of second order in the deviations: the linearized
        controller is the linear design's estimator with the feedback ``-F x_hat``
        (:func:`~crane_lti.controllers.compensator.estimator_controller`). A custom
        ``output_map`` is assumed to linearize to ``C_z`` too.

        Returns
        -------
        LinearController
            Equal to the compensator's ``controller`` (its recipe without the
            ``output_map``, ``exact_output`` and ``exact_dynamics`` keys).
        """
        recipe = {k: v for k, v in self.recipe.items()
                  if k not in ("output_map", "exact_output", "exact_dynamics")}
        return estimator_controller(self.matrices, self.matrices["F"], delay=self.delay,
                                    Ts=self.Ts, measured=self.measured,
                                    commands=self.commands, y_op=self.y_op, u_op=self.u_op,
                                    state_names=self.state_names, recipe=recipe)


def wave_force_map(compensator: Compensator) -> np.ndarray:
    """``Hw``: the wave-force deviations ``(Fw1, Fw2)`` from the augmented estimate.

    Parameters
    ----------
    compensator : Compensator
        The design (its exosystem's signals ``Fw1``, ``Fw2``; zero rows without them).

    Returns
    -------
    numpy.ndarray, shape (2, n_aug)
    """
    c = compensator
    Hw = np.zeros((len(WAVE_INPUTS), c.model.n))
    ex = c.exosystem
    for j, sig in enumerate(ex.signals):
        if sig in WAVE_INPUTS:
            Hw[WAVE_INPUTS.index(sig), c.exo_index] += ex.H[j]
    return Hw


def exact_output_controller(compensator: Compensator, output_map=None, x_op=None, *,
                            dynamics: bool = False) -> ExactOutputController:
    """The compensator with the regulated outputs of the model's exact kinematics.

    Parameters
    ----------
    compensator : Compensator
        From :func:`~crane_lti.controllers.design_compensator`.
    output_map : callable or "linear", optional
        ``x_total -> z_total``. Default: the model's ``outputs(x, regulated)``, i.e. the
        kinematics of :mod:`crane_lti.models.geometry` (needs a design on a LinearModel);
        ``"linear"``: the linear ``z_op + C_z (x - x_op)`` (with ``dynamics=True``: the
        dynamics correction alone).
    x_op : array_like, optional
        Operating plant state (default the linearization's).
    dynamics : bool, optional
        Also cancel the model's nonlinear dynamics on the commands
        (:class:`DynamicsCorrection`; needs a design on a LinearModel). With a
        computation delay of ``d`` samples in the design the correction computed at
        ``t_k`` goes out with that sample's command, ``d`` samples later (evaluated at
        the prediction of that sample).

    Returns
    -------
    ExactOutputController

    Raises
    ------
    TypeError
        If ``compensator`` is not a Compensator, or the default output map or
        ``dynamics`` is asked of a design on a ``StateSpace``.
    ValueError
        For an ``output_map`` string other than ``"linear"``, or (``dynamics``) a model
        whose wave forces and commands do not reach its coordinates one to one.
    """
    if not isinstance(compensator, Compensator):
        raise TypeError("compensator must be a Compensator (from design_compensator)")
    if not isinstance(dynamics, bool | np.bool_):
        raise TypeError(f"dynamics must be True or False, got {dynamics!r}")
    c = compensator
    src = c.source
    names = list(c.regulated)
    n = c.plant.plant.n  # with the actuator-lag states, if any (they come last)
    nm = n - sum(delayed_signal(s) != s for s in c.plant.plant.states)
    if x_op is None:
        x_op = src.x0() if isinstance(src, LinearModel) else np.zeros(nm)
    kind = "custom"
    if isinstance(output_map, str):
        if output_map != "linear":
            raise ValueError(f"output_map must be a callable, 'linear' or None, got "
                             f"{output_map!r}")
        kind = "linear"
        output_map = linear_output_map(c.model.C(c.regulated)[:, :nm], x_op, c.z_op)
    elif output_map is None:
        kind = "exact"
        if not isinstance(src, LinearModel):
            raise TypeError("exact outputs need a Compensator designed on a LinearModel "
                            "(or an explicit output_map)")
        output_map = exact_output_map(src.model, names)

    if dynamics and not isinstance(src, LinearModel):
        raise TypeError("dynamics=True needs a Compensator designed on a LinearModel (its "
                        "model gives the nonlinear accelerations)")
    e = c.estimator_matrices()
    # the plant states come first in the augmented model (plant_index starts 0..n-1)
    if not np.array_equal(c.plant_index[:n], np.arange(n)):
        raise ValueError("unexpected state order of the design model")
    mats = {**e, "F": c.F, "Cz": c.model.C(c.regulated)[:, :n]}
    corr = None
    if dynamics:
        mats["Hw"] = wave_force_map(c)
        corr = DynamicsCorrection(src, c.inputs)
    return ExactOutputController(mats, output_map, x_op, c.z_op, c.y_op, c.u_op, c.Ts,
                                 c.measured, c.inputs, c.regulated,
                                 c.controller.state_names, c.model.delay, c.controller.recipe,
                                 dynamics=corr, output_kind=kind)
