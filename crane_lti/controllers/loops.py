"""Closed-loop analysis: the loop of a plant and a controller and its sensitivities.

:func:`feedback_loop` joins a linear plant and a linear controller into a
:class:`FeedbackLoop`:

* continuous: a :class:`~crane_lti.analysis.linearization.LinearModel` (or a continuous named
  :class:`control.StateSpace`) with a :class:`~crane_lti.controllers.StateFeedback`, an
  :class:`~crane_lti.controllers.LQGController` or a continuous named StateSpace
  controller (inputs: measured signals, outputs: commands);
* sampled: the same plant with a discrete
  :class:`~crane_lti.controllers.LinearController` (or a discrete named StateSpace),
  the plant sampled by :func:`control.sample_system` with a zero-order hold at the
  controller's ``Ts`` (or a plant already sampled at ``Ts``). The controller's
  applied-command input ``du[k-1]`` is the command held over the previous sample, as in
  :mod:`crane_lti.controllers.protocol`; an optional computation delay of ``d``
  samples (0 to :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY`) holds
  ``u_command[k]`` over ``[t_{k+d}, t_{k+d+1})`` through the controller-side states
  ``<c>_delayed`` (``u_command[k-1]``), ``<c>_delayed2`` (``u_command[k-2]``), ...

An optional first-order actuator lag ``tau du_act/dt = du - du_act`` on every command
is part of the plant side (inside the zero-order hold: exact sampling of lag and plant).

The loop is broken at the actuator inputs (the commands ``M``, ``F`` where they enter
the actuator, after the hold and the delay): ``L = -K P`` with ``P`` from the actuator
inputs to the measurements and ``K`` from the measurements to the commands, negative
feedback convention (python-control's): ``S = (I + L)^-1``, ``T = L (I + L)^-1``, both
at the plant input. The controller's own applied-command feedback stays inside ``K``
(it is fed with the command, not with the perturbed actuator input).

Everything is in deviation variables around the operating point; signals keep their
names: the closed loop has the disturbance inputs (``Fw1``, ``Fw2``) and measurement
noise inputs ``<signal>_noise``, outputs the performance signals (``xP``, ``yP``) and the
commands (``M``, ``F``).

Every loop returned for analysis as a :class:`control.StateSpace` (``closed_loop``,
``open_loop``, ``loop_transfer``, ``loop_at_a_time``, ``sensitivity``,
``complementary_sensitivity``) is, by default, the
:func:`~crane_lti.controllers.margins.balanced_realization` of the loop as assembled: a
diagonal similarity by powers of two (same transfer function, eigenvalues and signal
and state names), so that python-control's ``frequency_response``, ``disk_margins`` and
``stability_margins`` of ``control.frd(loop, w)`` give the toolbox's numbers (of the
loop as assembled, with estimator and command states in N m next to states in m,
python-control's frequency response is off by orders of magnitude). ``balanced=False``
gives the states in SI units (initial conditions, simulation). The plant, the
controller and the designs themselves are not touched.

What the loop measures of itself, :meth:`FeedbackLoop.margins` (loop-at-a-time, delay
and disk margins) and :meth:`FeedbackLoop.wave_response`, is evaluated in
:mod:`crane_lti.controllers.margins`; its pole labels and flags
(:meth:`FeedbackLoop.eigen_analysis`, :meth:`FeedbackLoop.flags`) in
:mod:`crane_lti.controllers.flags`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from crane_lti.analysis.frequency import frf
from crane_lti.analysis.linearization import LinearModel
from crane_lti.analysis.modal import EigenAnalysis, eigen_analysis
from crane_lti.checks import as_bool, as_float, as_int, check_names
from crane_lti.controllers._plant import as_plant
from crane_lti.controllers.flags import (
    DEFAULT_THRESHOLDS,
    Flag,
    Thresholds,
    label_poles,
    loop_flags,
    unstable_poles,
)
from crane_lti.controllers.margins import (
    LoopMargins,
    WaveResponse,
    balanced_realization,
    loop_margins,
)
from crane_lti.controllers.observers import DISTURBANCES
from crane_lti.controllers.outputfeedback import LQGController
from crane_lti.controllers.protocol import MAX_LOOP_DELAY, LinearController, as_controller
from crane_lti.controllers.statefeedback import StateFeedback

__all__ = [
    "FeedbackLoop",
    "delay_state_names",
    "closed_loop",
    "feedback_loop",
]

#: Performance outputs of the closed loop when the plant has them.
PERFORMANCE: tuple[str, ...] = ("xP", "yP")


# ------------------------------------------------------------------ small helpers
def _dt(sys) -> float:
    """0 for continuous time, the sample period for discrete time."""
    if control.isctime(sys, strict=True):
        return 0.0
    dt = sys.dt
    if isinstance(dt, bool) or not (isinstance(dt, int | float) and dt > 0):
        raise ValueError(f"a discrete StateSpace needs a numeric dt > 0, got dt = {dt!r}")
    return float(dt)


def _named(A, B, C, D, dt, states, inputs, outputs, name) -> control.StateSpace:
    A = np.asarray(A, dtype=float).reshape(len(states), len(states))
    B = np.asarray(B, dtype=float).reshape(len(states), len(inputs))
    C = np.asarray(C, dtype=float).reshape(len(outputs), len(states))
    D = np.asarray(D, dtype=float).reshape(len(outputs), len(inputs))
    return control.ss(A, B, C, D, dt if dt else 0, states=list(states) or None,
                      inputs=list(inputs), outputs=list(outputs), name=name)


def _analysis(sys: control.StateSpace, balanced: bool) -> control.StateSpace:
    """A loop as returned for analysis: its balanced realization (same name) or as built."""
    return balanced_realization(sys, name=sys.name) if balanced else sys


def _select(sys, inputs: Sequence[str], outputs: Sequence[str]):
    """Matrices of ``sys`` restricted to named inputs and outputs."""
    cols = [list(sys.input_labels).index(i) for i in inputs]
    rows = [list(sys.output_labels).index(o) for o in outputs]
    B = np.asarray(sys.B, dtype=float)[:, cols]
    C = np.asarray(sys.C, dtype=float)[rows, :]
    D = np.asarray(sys.D, dtype=float)[np.ix_(rows, cols)]
    return np.asarray(sys.A, dtype=float), B, C, D


# ------------------------------------------------------------------ the two sides
def _controller_side(controller, delay: int):
    """The controller as a named StateSpace ``measured -> commands`` (delay included).

    Returns the StateSpace and its sample period (0: continuous).
    """
    if isinstance(controller, StateFeedback):
        ctrl = control.ss([], [], [], -controller.K, inputs=list(controller.states),
                          outputs=list(controller.inputs), name="controller")
        continuous = True
    elif isinstance(controller, LQGController):
        ctrl, continuous = controller.controller, True
    elif isinstance(controller, control.StateSpace) and controller.dt in (None, 0):
        ctrl, continuous = controller, True  # dt None: a static gain, taken as continuous
    elif isinstance(controller, LinearController | control.StateSpace):
        ctrl, continuous = None, False
    else:
        raise TypeError(
            "controller must be a StateFeedback, an LQGController, a continuous named "
            "control.StateSpace, a LinearController or a discrete named control.StateSpace "
            f"(linear: a general DiscreteController has no linear form), got "
            f"{type(controller).__name__}"
        )
    if continuous:
        if delay:
            raise ValueError("delay (a computation delay in samples) applies to a discrete "
                             "controller; a continuous controller has delay=0")
        return ctrl, 0.0
    lc = as_controller(controller)
    nx, ny, nu = lc.A.shape[0], len(lc.measured), len(lc.commands)
    memory = bool(np.any(lc.Bu) or np.any(lc.Du))  # reads the applied command du[k-1]
    nm = nu if memory else 0
    # states: xc, m (= v[k-1], if read), p_1 .. p_d (p_j = u_command[k-j], with a delay)
    Cu = np.hstack([lc.C, lc.Du[:, :nm]])  # u_command = Cu [xc; m] + Dy dy
    Axm = np.vstack([np.hstack([lc.A, lc.Bu[:, :nm]]), np.zeros((nm, nx + nm))])
    Bxm = np.vstack([lc.By, np.zeros((nm, ny))])
    names = list(lc.state_names) + [f"{c}_applied_prev" for c in lc.commands][:nm]
    if delay == 0:
        # v = u_command; m+ = v
        if nm:
            Axm[nx:, :] = Cu
            Bxm[nx:, :] = lc.Dy
        A, B, C, D = Axm, Bxm, Cu, lc.Dy
    else:
        A, B, C, D = _delay_chain(Axm, Bxm, Cu, lc.Dy, nx, nm, delay)
        names += delay_state_names(lc.commands, delay)
    ctrl = _named(A, B, C, D, lc.Ts, names, lc.measured, lc.commands, "controller")
    return ctrl, lc.Ts


def delay_state_names(commands: Sequence[str], delay: int) -> list[str]:
    """Names of the delay states of a loop's controller side, oldest command last.

    ``<c>_delayed`` holds ``u_command[k-1]``, ``<c>_delayed<j>`` holds ``u_command[k-j]``
    (``j = 2 .. delay``; the last ones are applied at ``t_k``).

    Parameters
    ----------
    commands : sequence of str
        The commands.
    delay : int
        Computation delay [samples].

    Returns
    -------
    list of str
        ``delay * len(commands)`` names, sample by sample.

    Examples
    --------
    >>> delay_state_names(("M", "F"), 2)
    ['M_delayed', 'F_delayed', 'M_delayed2', 'F_delayed2']
    """
    return [f"{c}_delayed{j if j > 1 else ''}" for j in range(1, delay + 1) for c in commands]


def _delay_chain(Axm, Bxm, Cu, Dy, nx: int, nm: int, delay: int):
    """The controller side with ``delay`` samples of command states ``p_1 .. p_d``.

    ``p_1+ = u_command``, ``p_j+ = p_{j-1}``, the applied ``v = p_d`` and ``m+ = p_d``.
    """
    nu = Cu.shape[0]
    n1 = nx + nm
    n = n1 + delay * nu
    A = np.zeros((n, n))
    A[:n1, :n1] = Axm
    A[n1:n1 + nu, :n1] = Cu
    for j in range(1, delay):
        A[n1 + j * nu:n1 + (j + 1) * nu, n1 + (j - 1) * nu:n1 + j * nu] = np.eye(nu)
    if nm:
        A[nx:n1, n - nu:] = np.eye(nu)
    B = np.vstack([Bxm, Dy, np.zeros(((delay - 1) * nu, Dy.shape[1]))])
    C = np.hstack([np.zeros((nu, n - nu)), np.eye(nu)])
    return A, B, C, np.zeros_like(Dy)


def _check_feedthrough(D: np.ndarray, measured, commands) -> None:
    """Commands (the last columns) must not reach the measured signals (the first rows)."""
    if np.any(D[: len(measured), D.shape[1] - len(commands):] != 0):
        raise ValueError(f"the measured signals {list(measured)} have a direct feedthrough "
                         f"from the commands {list(commands)}: the loop would be algebraic")


def _plant_side(plant, commands, measured, disturbances, performance, lag, dt_ctrl):
    """The plant (with actuator lag, sampled at ``dt_ctrl`` if that is > 0) as a StateSpace.

    Inputs: disturbances, then commands; outputs: measured, then performance signals
    not measured.
    """
    outputs = list(dict.fromkeys(list(measured) + list(performance)))
    inputs = list(disturbances) + list(commands)
    if isinstance(plant, control.StateSpace) and not control.isctime(plant, strict=True):
        dtp = _dt(plant)
        if not dt_ctrl:
            raise ValueError(f"the plant is discrete (dt = {dtp:g} s): it needs a discrete "
                             "controller")
        if not np.isclose(dtp, dt_ctrl, rtol=1e-9, atol=0.0):
            raise ValueError(f"the plant is sampled at dt = {dtp:g} s but the controller "
                             f"runs at Ts = {dt_ctrl:g} s")
        if lag is not None:
            raise ValueError("lag (an actuator lag) needs the continuous plant: it is "
                             "sampled together with the plant")
        check_names(inputs, plant.input_labels, "plant input")
        check_names(outputs, plant.output_labels, "plant output")
        A, B, C, D = _select(plant, inputs, outputs)
        states = list(plant.state_labels)
        _check_feedthrough(D, measured, commands)
        return _named(A, B, C, D, dtp, states, inputs, outputs, "plant")
    else:
        p = as_plant(plant)
        check_names(inputs, p.inputs, "plant input")
        check_names(outputs, p.output_names, "plant output")
        sys = p.ss(inputs, outputs, name="plant")
        A, B, C, D = _select(sys, inputs, outputs)
        states = list(sys.state_labels)
    nd, nu = len(disturbances), len(commands)
    if lag is not None:
        n = A.shape[0]
        Bw, Bu = B[:, :nd], B[:, nd:]
        A = np.block([[A, Bu], [np.zeros((nu, n)), -np.eye(nu) / lag]])
        B = np.block([[Bw, np.zeros((n, nu))], [np.zeros((nu, nd)), np.eye(nu) / lag]])
        C = np.hstack([C, D[:, nd:]])
        D = np.hstack([D[:, :nd], np.zeros((len(outputs), nu))])
        states += [f"{c}_actuator" for c in commands]
    _check_feedthrough(D, measured, commands)
    side = _named(A, B, C, D, 0.0, states, inputs, outputs, "plant")
    if dt_ctrl and control.isctime(side, strict=True):
        side = control.sample_system(side, dt_ctrl, "zoh")
        side = _named(side.A, side.B, side.C, side.D, dt_ctrl, states, inputs, outputs,
                      "plant")
    return side


# ------------------------------------------------------------------ the loop
@dataclass(frozen=True, eq=False)
class FeedbackLoop:
    """A plant and a linear controller in feedback, broken at the actuator inputs.

    Attributes
    ----------
    plant : control.StateSpace
        Plant side: inputs ``disturbances + commands`` (the actuator inputs), outputs
        ``measured`` then the performance signals; actuator lag included; discrete
        (sampled with a zero-order hold) for a discrete controller.
    controller : control.StateSpace
        Controller side ``measured -> commands`` (computation delay and the memory of
        the applied command included).
    disturbances, commands, measured, performance : tuple of str
        Signal names.
    noise : bool
        Whether the closed loop has measurement-noise inputs ``<measured>_noise``.
    delay : int
        Computation delay [samples].
    lag : float or None
        Actuator time constant [s].
    name : str
        Name of the closed loop.
    """

    plant: control.StateSpace
    controller: control.StateSpace
    disturbances: tuple[str, ...]
    commands: tuple[str, ...]
    measured: tuple[str, ...]
    performance: tuple[str, ...]
    noise: bool
    delay: int
    lag: float | None
    name: str

    @property
    def dt(self) -> float:
        """Sample period [s] (0 for a continuous loop)."""
        return _dt(self.plant)

    def __repr__(self) -> str:
        kind = f"sampled at {self.dt:g} s" if self.dt else "continuous"
        extra = (f", delay={self.delay}" if self.delay else "") + (
            f", lag={self.lag:g} s" if self.lag is not None else "")
        return (f"FeedbackLoop({self.name!r}, {kind}{extra}, measured={self.measured}, "
                f"commands={self.commands})")

    def _states(self) -> tuple[list[str], list[str]]:
        ps, cs = list(self.plant.state_labels), list(self.controller.state_labels)
        if self.controller.nstates == 0:
            cs = []
        if set(ps) & set(cs):
            cs = [f"controller_{s}" for s in cs]
        return ps, cs

    def _blocks(self):
        nd, nm = len(self.disturbances), len(self.measured)
        Ap, B, C, D = (np.asarray(getattr(self.plant, k), dtype=float) for k in "ABCD")
        Ak, Bk, Ck, Dk = (np.asarray(getattr(self.controller, k), dtype=float)
                          for k in "ABCD")
        Ak = Ak.reshape(self.controller.nstates, self.controller.nstates)
        Bk = Bk.reshape(self.controller.nstates, nm)
        Ck = Ck.reshape(len(self.commands), self.controller.nstates)
        return dict(Ap=Ap, Bw=B[:, :nd], Bv=B[:, nd:], Cy=C[:nm], Cz=C, Dyw=D[:nm, :nd],
                    Dzw=D[:, :nd], Dzv=D[:, nd:], Ak=Ak, Bk=Bk, Ck=Ck, Dk=Dk)

    def closed_loop(self, *, balanced: bool = True) -> control.StateSpace:
        """The closed loop as a named StateSpace (deviation variables).

        Inputs: the disturbances, then ``<measured>_noise`` (if ``noise``); outputs: the
        performance signals, then the commands (the actuator inputs). States: the
        plant's (with the lag states), then the controller's.

        Parameters
        ----------
        balanced : bool, optional
            Return the :func:`~crane_lti.controllers.margins.balanced_realization`
            (default: the same transfer function and eigenvalues, states scaled by
            powers of two, so that python-control's frequency response and margins of
            it are right); False: the states in SI units as assembled (for initial
            conditions and simulation).

        Returns
        -------
        control.StateSpace
        """
        b = self._blocks()
        zrows = [list(self.plant.output_labels).index(o) for o in self.performance]
        # v = Dk Cy xp + Ck xk + Dk Dyw w + Dk n
        Vx = np.hstack([b["Dk"] @ b["Cy"], b["Ck"]])
        Vw = b["Dk"] @ b["Dyw"]
        Vn = b["Dk"]
        A = np.block([[b["Ap"], np.zeros((b["Ap"].shape[0], b["Ak"].shape[0]))],
                      [b["Bk"] @ b["Cy"], b["Ak"]]])
        A += np.vstack([b["Bv"], np.zeros((b["Ak"].shape[0], b["Bv"].shape[1]))]) @ Vx
        Bw = np.vstack([b["Bw"] + b["Bv"] @ Vw, b["Bk"] @ b["Dyw"]])
        Bn = np.vstack([b["Bv"] @ Vn, b["Bk"]])
        Cz = np.hstack([b["Cz"][zrows], np.zeros((len(zrows), b["Ak"].shape[0]))])
        Cz += b["Dzv"][zrows] @ Vx
        Dzw = b["Dzw"][zrows] + b["Dzv"][zrows] @ Vw
        Dzn = b["Dzv"][zrows] @ Vn
        inputs = list(self.disturbances)
        Bcl, Dz, Dv = Bw, Dzw, Vw
        if self.noise:
            inputs += [f"{m}_noise" for m in self.measured]
            Bcl, Dz, Dv = np.hstack([Bw, Bn]), np.hstack([Dzw, Dzn]), np.hstack([Vw, Vn])
        ps, cs = self._states()
        outputs = list(self.performance) + list(self.commands)
        return _analysis(_named(A, Bcl, np.vstack([Cz, Vx]), np.vstack([Dz, Dv]), self.dt,
                                ps + cs, inputs, outputs, self.name), balanced)

    def open_loop(self, *, balanced: bool = True) -> control.StateSpace:
        """The plant side with the commands held at the operating point (``du = 0``).

        Parameters
        ----------
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
            Disturbances to performance signals, same time base as the loop.
        """
        A, B, C, D = _select(self.plant, self.disturbances, self.performance)
        return _analysis(_named(A, B, C, D, self.dt, self.plant.state_labels,
                                self.disturbances, self.performance, f"{self.name}_open"),
                         balanced)

    def loop_transfer(self, *, balanced: bool = True) -> control.StateSpace:
        """The loop ``L = -K P`` broken at the actuator inputs (commands to commands).

        Parameters
        ----------
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
            Inputs and outputs named after the commands; negative-feedback convention,
            ``S = (I + L)^-1``.
        """
        b = self._blocks()
        nk = b["Ak"].shape[0]
        A = np.block([[b["Ap"], np.zeros((b["Ap"].shape[0], nk))],
                      [b["Bk"] @ b["Cy"], b["Ak"]]])
        B = np.vstack([b["Bv"], np.zeros((nk, b["Bv"].shape[1]))])
        C = -np.hstack([b["Dk"] @ b["Cy"], b["Ck"]])
        D = np.zeros((len(self.commands), len(self.commands)))
        ps, cs = self._states()
        return _analysis(_named(A, B, C, D, self.dt, ps + cs, self.commands, self.commands,
                                f"{self.name}_L"), balanced)

    def loop_at_a_time(self, channel: str, *, balanced: bool = True) -> control.StateSpace:
        """The SISO loop of one actuator input with the other loops closed.

        Parameters
        ----------
        channel : str
            One of :attr:`commands`.
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
            ``L_j`` (negative-feedback convention), input and output named ``channel``.
        """
        check_names(channel, self.commands, "channel")
        L = self.loop_transfer(balanced=False)
        A, B, C, D = (np.asarray(getattr(L, k), dtype=float) for k in "ABCD")
        j = self.commands.index(channel)
        o = [i for i in range(len(self.commands)) if i != j]
        # closed loops: e_o = -y_o with y = C x + D e  (negative feedback on L)
        Moo = np.eye(len(o)) + D[np.ix_(o, o)]
        Ko_x = -np.linalg.solve(Moo, C[o])
        Ko_e = -np.linalg.solve(Moo, D[np.ix_(o, [j])])
        Aj = A + B[:, o] @ Ko_x
        Bj = B[:, [j]] + B[:, o] @ Ko_e
        Cj = C[[j]] + D[np.ix_([j], o)] @ Ko_x
        Dj = D[np.ix_([j], [j])] + D[np.ix_([j], o)] @ Ko_e
        return _analysis(_named(Aj, Bj, Cj, Dj, self.dt, L.state_labels, [channel],
                                [channel], f"{self.name}_L_{channel}"), balanced)

    def sensitivity(self, *, balanced: bool = True) -> control.StateSpace:
        """Input sensitivity ``S = (I + L)^-1`` (reference at the actuator inputs to them).

        Parameters
        ----------
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
        """
        return self._sens(complementary=False, balanced=balanced)

    def complementary_sensitivity(self, *, balanced: bool = True) -> control.StateSpace:
        """Input complementary sensitivity ``T = L (I + L)^-1`` (``S + T = I``).

        Parameters
        ----------
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
        """
        return self._sens(complementary=True, balanced=balanced)

    def _sens(self, complementary: bool, balanced: bool) -> control.StateSpace:
        L = self.loop_transfer(balanced=False)
        A, B, C, D = (np.asarray(getattr(L, k), dtype=float) for k in "ABCD")
        Minv = np.linalg.inv(np.eye(D.shape[0]) + D)
        # e = r - y, y = C x + D e: e = Minv (r - C x); S: r -> e, T: r -> y
        Acl = A - B @ Minv @ C
        Bcl = B @ Minv
        if complementary:
            Ccl, Dcl, tag = Minv @ C, D @ Minv, "T"
        else:
            Ccl, Dcl, tag = -Minv @ C, Minv, "S"
        return _analysis(_named(Acl, Bcl, Ccl, Dcl, self.dt, L.state_labels, self.commands,
                                self.commands, f"{self.name}_{tag}"), balanced)

    def eigen_analysis(self, tol: float | None = None,
                       thresholds: Thresholds = DEFAULT_THRESHOLDS) -> EigenAnalysis:
        """Closed-loop eigenvalues, ``wn``, ``zeta`` (and ``|z|``): the damping table.

        Each pole is labelled by physical meaning (``boat heave/pitch``, ``arm``, ``rod
        and load``, ``actuator``, ``wave model``, ``estimator error``: the ``dominant``
        column, :func:`crane_lti.controllers.flags.pole_labels`) and flagged (``flag``
        column: unstable, ``zeta < thresholds.damping``, ``(Nyquist)`` for a real
        negative ``z``).

        Parameters
        ----------
        tol : float, optional
            See :func:`crane_lti.analysis.modal.eigen_analysis`.
        thresholds : Thresholds, optional
            Default :data:`~crane_lti.controllers.flags.DEFAULT_THRESHOLDS`.

        Returns
        -------
        EigenAnalysis
            A :class:`~crane_lti.analysis.modal.DiscreteEigenAnalysis` for a sampled loop;
            ``shapes`` are eigenvectors over the SI states
            (``closed_loop(balanced=False)``).
        """
        return label_poles(eigen_analysis(self.closed_loop(balanced=False), tol=tol),
                           thresholds)

    def default_frequencies(self, n: int = 4000) -> np.ndarray:
        """Log-spaced grid for margins: 1e-3 rad/s up to 100 rad/s or 0.999 pi/dt.

        Parameters
        ----------
        n : int, optional
            Number of points.

        Returns
        -------
        numpy.ndarray
        """
        n = as_int(n, "n", low=2)
        top = min(2.0, np.log10(0.999 * np.pi / self.dt)) if self.dt else 2.0
        return np.logspace(-3, top, n)

    def margins(self, omega=None) -> LoopMargins:
        """Loop-at-a-time gain, phase and delay margins, and MIMO disk margins.

        Parameters
        ----------
        omega : array_like, optional
            Frequencies [rad/s] (default :meth:`default_frequencies`): the loops are
            evaluated on this grid and :func:`control.stability_margins` interpolates
            their crossovers; the disk margins (:func:`control.disk_margins` of the
            :func:`~crane_lti.controllers.margins.balanced_realization` of the loop) are
            the minimum over the grid (an upper bound of the exact ones).

        Returns
        -------
        LoopMargins
            Computed by :func:`crane_lti.controllers.margins.loop_margins`.
        """
        return loop_margins(self, omega)

    def wave_response(self, w=None) -> WaveResponse:
        """Frequency responses from the disturbances to the performance signals.

        Parameters
        ----------
        w : array_like, optional
            Frequencies [rad/s] (default: 2000 points in [0.01, 10] rad/s, below the
            Nyquist frequency of a sampled loop).

        Returns
        -------
        WaveResponse
            Open loop (commands held at the operating point; ``open_unstable``: its poles
        outside the unit circle or in the right half-plane) and closed loop.
        """
        open_loop = self.open_loop()
        return WaveResponse(
            open=frf(open_loop, list(self.disturbances), list(self.performance), w),
            closed=frf(self.closed_loop(), list(self.disturbances),
                       list(self.performance), w),
            name=self.name,
            open_unstable=unstable_poles(open_loop),
            dt=self.dt,
        )

    def flags(self, thresholds: Thresholds = DEFAULT_THRESHOLDS, *, omega=None,
              margins: LoopMargins | None = None) -> list[Flag]:
        """Low damping, thin margins, unstable closed or open loop: :func:`loop_flags`.

        Parameters
        ----------
        thresholds : Thresholds, optional
            Default :data:`~crane_lti.controllers.flags.DEFAULT_THRESHOLDS`.
        omega : array_like, optional
            Grid of the margins [rad/s] (default :meth:`default_frequencies`).
        margins : LoopMargins, optional
            Margins already computed (else ``margins(omega)``).

        Returns
        -------
        list of Flag
        """
        return loop_flags(self, thresholds, margins=margins, omega=omega)

    def loop_at_a_time_output(self, signal: str, *, balanced: bool = True
                              ) -> control.StateSpace:
        """The SISO loop of one measured signal with the other loops closed (plant output).

        The loop is broken where the measured ``signal`` enters the controller: ``L_o =
        -P K`` (measured signals to measured signals, negative-feedback convention), the
        other measured signals fed back unbroken. The counterpart of
        :meth:`loop_at_a_time` at the plant output (for a SISO loop the two are the same
        transfer function); its disk margin is the tolerance of that sensor's gain and
        phase.

        Parameters
        ----------
        signal : str
            One of :attr:`measured`.
        balanced : bool, optional
            Balanced realization (default) or SI states, see :meth:`closed_loop`.

        Returns
        -------
        control.StateSpace
            ``L_o,i``, input and output named ``signal``.
        """
        check_names(signal, self.measured, "signal")
        b = self._blocks()
        n_p, nk = b["Ap"].shape[0], b["Ak"].shape[0]
        # the controller reads e (the measured signals as broken), the plant's y = Cy xp
        # (no feedthrough from the commands); L_o: e -> -y
        A = np.block([[b["Ap"], b["Bv"] @ b["Ck"]], [np.zeros((nk, n_p)), b["Ak"]]])
        B = np.vstack([b["Bv"] @ b["Dk"], b["Bk"]])
        C = -np.hstack([b["Cy"], np.zeros((len(self.measured), nk))])
        i = self.measured.index(signal)
        o = [j for j in range(len(self.measured)) if j != i]
        # the other loops closed: e_o = -(L_o output)_o = -C_o x (D = 0)
        ps, cs = self._states()
        return _analysis(_named(A - B[:, o] @ C[o], B[:, [i]], C[[i]], np.zeros((1, 1)),
                                self.dt, ps + cs, [signal], [signal],
                                f"{self.name}_Lo_{signal}"), balanced)


# ------------------------------------------------------------------ builders
def feedback_loop(
    plant,
    controller,
    *,
    delay: int = 0,
    lag: float | None = None,
    disturbances: Sequence[str] | str | None = None,
    performance: Sequence[str] | str | None = None,
    noise: bool = True,
    name: str = "closed_loop",
) -> FeedbackLoop:
    """Join a linear plant and a linear controller into a :class:`FeedbackLoop`.

    Parameters
    ----------
    plant : LinearModel or control.StateSpace
        The plant at an equilibrium: a LinearModel, a continuous named StateSpace, or
        (with a discrete controller) one already sampled at the controller's ``Ts``.
        A continuous plant with a discrete controller is sampled with
        ``control.sample_system(plant, Ts, "zoh")`` (with the lag, if any).
    controller : StateFeedback, LQGController, LinearController or control.StateSpace
        Continuous designs (state feedback, LQG, a continuous named StateSpace from
        measured signals to commands) or a discrete one (``LinearController``, a
        discrete named StateSpace); its measured signals must be plant outputs and its
        commands plant inputs.
    delay : int, optional
        Computation delay of a discrete controller, 0 to
        :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY` (5) samples (delay states
        ``<c>_delayed``, ``<c>_delayed2``, ...: :func:`delay_state_names`).
    lag : float, optional
        Time constant [s] (> 0) of a first-order lag on every command (unmodelled
        actuator dynamics); default none.
    disturbances : str or sequence of str, optional
        Plant inputs kept as closed-loop inputs (default: the wave forces ``Fw1, Fw2``
        if the plant has them, else every plant input that is not a command; other
        inputs are held at the operating point).
    performance : str or sequence of str, optional
        Plant outputs exposed by the closed loop (default: those of ``xP, yP`` the
        plant has).
    noise : bool, optional
        Add measurement-noise inputs ``<signal>_noise`` (added to each measured signal).
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    FeedbackLoop

    Raises
    ------
    TypeError
        Unsupported plant or controller.
    ValueError
        Unknown signal names, a delay with a continuous controller, a bad lag, sample
        periods that differ, a feedthrough from commands to measurements.
    """
    delay = as_int(delay, "delay", low=0, high=MAX_LOOP_DELAY)
    if lag is not None:
        lag = as_float(lag, "lag", low=0.0, low_open=True)
    noise = as_bool(noise, "noise")
    if not isinstance(name, str) or not name or "." in name:
        raise ValueError(f"name must be a non-empty string without '.' (python-control's "
                         f"rule for system names), got {name!r}")
    if not isinstance(plant, LinearModel | control.StateSpace):
        raise TypeError("plant must be a LinearModel or a named control.StateSpace, got "
                        f"{type(plant).__name__}")
    ctrl, dt = _controller_side(controller, delay)
    measured, commands = tuple(ctrl.input_labels), tuple(ctrl.output_labels)
    if isinstance(plant, LinearModel):
        p_inputs, p_outputs = tuple(plant.inputs), tuple(plant.model.output_names())
    else:
        p_inputs, p_outputs = tuple(plant.input_labels), tuple(plant.output_labels)
    check_names(commands, p_inputs, "command (controller output)")
    check_names(measured, p_outputs, "measured signal (controller input)")
    if disturbances is None:
        disturbances = [i for i in DISTURBANCES if i in p_inputs and i not in commands] or [
            i for i in p_inputs if i not in commands]
    disturbances = tuple(check_names(disturbances, p_inputs, "disturbance"))
    if set(disturbances) & set(commands):
        raise ValueError(f"disturbances {sorted(set(disturbances) & set(commands))} are "
                         "driven by the controller")
    if performance is None:
        performance = [o for o in PERFORMANCE if o in p_outputs]
    performance = tuple(check_names(performance, p_outputs, "performance output"))
    side = _plant_side(plant, commands, measured, disturbances, performance, lag, dt)
    return FeedbackLoop(plant=side, controller=ctrl, disturbances=disturbances,
                        commands=commands, measured=measured, performance=performance,
                        noise=noise, delay=delay, lag=lag, name=name)


def closed_loop(
    plant,
    controller,
    *,
    delay: int = 0,
    lag: float | None = None,
    disturbances: Sequence[str] | str | None = None,
    performance: Sequence[str] | str | None = None,
    noise: bool = True,
    name: str = "closed_loop",
    balanced: bool = True,
) -> control.StateSpace:
    """The closed loop of a plant and a linear controller as a named StateSpace.

    ``feedback_loop(...).closed_loop()``; see :func:`feedback_loop`.

    Parameters
    ----------
    plant : LinearModel or control.StateSpace
        The plant (continuous, or sampled at the controller's ``Ts``).
    controller : StateFeedback, LQGController, LinearController or control.StateSpace
        The controller.
    delay : int, optional
        Computation delay of a discrete controller [samples], 0 to
        :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY` (5).
    lag : float, optional
        First-order actuator time constant [s].
    disturbances : str or sequence of str, optional
        Disturbance inputs (default ``Fw1, Fw2``, see :func:`feedback_loop`).
    performance : str or sequence of str, optional
        Performance outputs (default ``xP, yP`` if available).
    noise : bool, optional
        Add measurement-noise inputs ``<signal>_noise``.
    name : str, optional
        System name.
    balanced : bool, optional
        The balanced realization (default) or the states in SI units, see
        :meth:`FeedbackLoop.closed_loop`.

    Returns
    -------
    control.StateSpace
        Inputs: disturbances, noise; outputs: performance signals, commands.
    """
    return feedback_loop(plant, controller, delay=delay, lag=lag, disturbances=disturbances,
                         performance=performance, noise=noise,
                         name=name).closed_loop(balanced=balanced)
