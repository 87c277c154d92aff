"""An error-driven internal-model servo with anti-windup: set points of measured outputs.

For tracked measured outputs (e.g. ``th2`` and ``s``) the error ``e = y - r`` drives an
internal model per output: an integrator (``omega = 0``) and optionally discrete
oscillators at given frequencies (harmonic set points or disturbances)::

    xi[k+1] = S_i xi[k] + B_i e[k]

A discrete LQR on the plant augmented with these states (:func:`dlqr`, named weights
on outputs plus ``Qi`` on the servo states) gives
``du = N_u dr - K (x_hat - N_x dr) - K_i xi`` (``dr`` the set point relative to the
operating point, ``N_x``, ``N_u`` its steady state from the regulator equations), with
``x_hat`` from a discrete Kalman filter fed with the applied command. With an
integrator a wrong trim, or a new set point, leaves no static offset.

**Anti-windup (back-calculation / conditioning).** The servo state is corrected by
the difference between the applied and the computed command of the previous sample,
``xi <- xi + K_aw (du_applied - du_command)`` with ``K_aw = -aw pinv(K_i)``: for
``aw = 1`` the integral part of the command then equals what the actuator really
delivered (conditioning), so the integrators do not wind up while saturated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import control
import numpy as np
import scipy.linalg

from crane_lti.checks import as_float, check_names
from crane_lti.controllers._plant import as_plant, max_deviation
from crane_lti.controllers.compensator import NOISE
from crane_lti.controllers.discrete import (
    DEFAULT_TS,
    FORMS,
    SampledPlant,
    dlqr,
    kalman_gains,
    measurement_sigmas,
    sample_plant,
)
from crane_lti.controllers.disturbance import regulator_equations
from crane_lti.controllers.protocol import LoopContext, check_context
from crane_lti.controllers.statefeedback import ACTUATORS

__all__ = ["ServoController", "design_servo"]


def _internal_model(omegas: Sequence[float], Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete internal model of one output: integrator (omega 0) and oscillators."""
    blocks, cols = [], []
    for w in omegas:
        if w == 0:
            blocks.append(np.ones((1, 1)))
            cols.append(np.array([Ts]))
        else:
            c, s = np.cos(w * Ts), np.sin(w * Ts)
            blocks.append(np.array([[c, s], [-s, c]]))
            cols.append(np.array([Ts, 0.0]))
    n = sum(b.shape[0] for b in blocks)
    S, B, i = np.zeros((n, n)), np.zeros(n), 0
    for b, col in zip(blocks, cols, strict=True):
        m = b.shape[0]
        S[i:i + m, i:i + m] = b
        B[i:i + m] = col
        i += m
    return S, B


class ServoController:
    """Observer-based state feedback with an error-driven internal model and anti-windup.

    Implements :class:`~crane_lti.controllers.protocol.DiscreteController`; built by
    :func:`design_servo`.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        Sampled plant (commands' columns of B) and measurement matrix.
    L, Lu : numpy.ndarray
        Kalman filter gain, and the gain used for the fed-back estimate (``L`` for the
        filter form, zero for the predictor form).
    K, Ki : numpy.ndarray
        Gains on the plant estimate and on the servo states.
    Si, Bi : numpy.ndarray
        Internal model ``xi[k+1] = Si xi + Bi e`` (Bi: servo states x tracked outputs).
    Kaw : numpy.ndarray
        Back-calculation gain (servo states x commands).
    Nx, Nu : numpy.ndarray
        Set-point feedforward: steady state ``Nx dr`` and command ``Nu dr`` of a set
        point ``dr`` (regulator equations with a constant exosystem).
    Ts : float
        Sample period [s].
    measured, commands, tracked : sequence of str
        Names; ``tracked`` is a subset of ``measured``.
    y_op, u_op : numpy.ndarray
        Operating point (totals).
    state_names : sequence of str
        Names of the observer, servo and previous-command states.
    recipe : dict
        Design name and parameters.

    Attributes
    ----------
    reference : dict
        ``{tracked output: set point (total)}``; defaults to the operating point.
    """

    def __init__(self, A, B, C, L, Lu, K, Ki, Si, Bi, Kaw, Nx, Nu, Ts, measured, commands,
                 tracked, y_op, u_op, state_names, recipe) -> None:
        self._A, self._B, self._C, self._L, self._Lu = A, B, C, L, Lu
        self._Nx, self._Nu = Nx, Nu
        self._K, self._Ki, self._Si, self._Bi, self._Kaw = K, Ki, Si, Bi, Kaw
        self.Ts = float(Ts)
        self.measured = tuple(measured)
        self.commands = tuple(commands)
        self.tracked = tuple(tracked)
        self.y_op = np.asarray(y_op, dtype=float)
        self.u_op = np.asarray(u_op, dtype=float)
        self.state_names = tuple(state_names)
        self.recipe = recipe
        self._track = np.array([self.measured.index(t) for t in self.tracked])
        self.reference = {t: float(self.y_op[i]) for t, i in zip(self.tracked, self._track,
                                                                 strict=True)}
        self.reset()

    def set_reference(self, reference: Mapping[str, float]) -> None:
        """Change set points (totals) of tracked outputs.

        Parameters
        ----------
        reference : mapping
            ``{tracked output: set point}``, e.g. ``{"th2": 0.32}`` [rad].
        """
        check_names(list(reference), self.tracked, "tracked output")
        for k, v in reference.items():
            self.reference[k] = as_float(v, f"reference[{k!r}]")

    def reset(self, context: LoopContext | None = None) -> None:
        """Zero the states; check the loop's names and sample period.

        Parameters
        ----------
        context : LoopContext, optional
            The run.
        """
        self._s = np.zeros(self._A.shape[0])
        self._xi = np.zeros(self._Si.shape[0])
        self._du_cmd = np.zeros(len(self.commands))
        self._first = True
        if context is None:
            return
        check_context(self, context)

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
        dy = np.asarray(y, dtype=float) - self.y_op
        du_app = np.asarray(u_applied, dtype=float) - self.u_op
        if not self._first:  # back-calculation with the previous command
            self._xi = self._xi + self._Kaw @ (du_app - self._du_cmd)
        self._first = False
        xp = self._s + self._B @ du_app
        innov = dy - self._C @ xp
        xh = xp + self._Lu @ innov
        r = np.array([self.reference[t] for t in self.tracked])
        e = np.asarray(y, dtype=float)[self._track] - r
        dr = r - self.y_op[self._track]
        du = self._Nu @ dr - self._K @ (xh - self._Nx @ dr) - self._Ki @ self._xi
        self._s = self._A @ (xp + self._L @ innov)
        self._xi = self._Si @ self._xi + self._Bi @ e
        self._du_cmd = du
        return self.u_op + du

    @property
    def state(self) -> np.ndarray:
        """Observer, servo and previous-command states."""
        return np.concatenate([self._s, self._xi, self._du_cmd])


def design_servo(
    lin,
    *,
    Ts: float = DEFAULT_TS,
    measured: Sequence[str] | str = ("y1", "th1", "th2", "s"),
    noise: Mapping[str, float] | Sequence[float] | None = None,
    tracked: Sequence[str] | str = ("th2", "s"),
    omegas: Sequence[float] = (0.0,),
    inputs: Sequence[str] | str = ACTUATORS,
    Q: Mapping[str, float] | None = None,
    R: Mapping[str, float] | None = None,
    Qi: float | Sequence[float] | None = None,
    disturbances: Mapping[str, float] | None = None,
    form: str = "filter",
    aw: float = 1.0,
) -> ServoController:
    """Discrete LQG servo with an error-driven internal model and anti-windup.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        Continuous linearization at the operating point.
    Ts : float, optional
        Sample period [s] (default 0.1).
    measured : str or sequence of str, optional
        Measured outputs (default ``y1, th1, th2, s``).
    noise : mapping or sequence of float, optional
        Measurement noise sigmas (default 1 cm, 3e-4 rad, 1e-4 rad, 1 mm).
    tracked : str or sequence of str, optional
        Measured outputs with set points (default ``th2, s``).
    omegas : sequence of float, optional
        Internal-model frequencies [rad/s] per tracked output; 0 is an integrator
        (default ``(0,)``: integral action).
    inputs : str or sequence of str, optional
        Commands (default ``M, F``).
    Q : mapping, optional
        ``{output: weight}`` (default ``{tracked: 1 / max_deviation^2}``).
    R : mapping, optional
        ``{input: weight}`` (default Bryson's rule).
    Qi : float or sequence of float, optional
        Weights of the servo states (default: the tracked output's weight times 0.1).
    disturbances : mapping, optional
        ``{input: sigma}`` per sample for the Kalman filter (default 1e6 N on Fw1, Fw2
        and 1e6 N m / 1e5 N on M / F).
    form : str, optional
        ``"filter"`` (default) or ``"predictor"``.
    aw : float, optional
        Back-calculation gain in [0, 1] (default 1, conditioning; 0 switches it off).

    Returns
    -------
    ServoController
    """
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    plant = as_plant(lin)
    measured = check_names(measured, plant.output_names, "measured output")
    tracked = check_names(tracked, measured, "tracked output (must be measured)")
    inputs = check_names(inputs, plant.inputs, "input")
    aw = as_float(aw, "aw", low=0.0, high=1.0)
    om = [as_float(w, "omegas", low=0.0) for w in np.atleast_1d(omegas)]
    if not om:
        raise ValueError("omegas must hold at least one frequency (0 = integrator)")

    sig = measurement_sigmas(NOISE if noise is None else noise, measured)
    dplant = sample_plant(plant, Ts)
    n, p, m = dplant.n, len(tracked), len(inputs)
    S1, B1 = _internal_model(om, Ts)
    q = S1.shape[0]
    Si = np.kron(np.eye(p), S1)
    Bi = np.kron(np.eye(p), B1[:, None])
    Ct = dplant.C(tracked)
    cols = dplant.input_columns(inputs)
    Aa = np.block([[dplant.A, np.zeros((n, p * q))], [Bi @ Ct, Si]])
    Ba = np.vstack([dplant.B[:, cols], np.zeros((p * q, m))])
    if Q is None:
        Q = {t: 1.0 / max_deviation(t) ** 2 for t in tracked}
    qz = check_names(list(Q), dplant.output_names, "Q output")
    Cq = dplant.C(qz)
    Qx = Cq.T @ np.diag([as_float(Q[k], f"Q[{k!r}]", low=0.0) for k in qz]) @ Cq
    if Qi is None:
        qi = np.repeat([0.1 / max_deviation(t) ** 2 for t in tracked], q)
    else:
        qi = np.broadcast_to(np.asarray(Qi, dtype=float), (p * q,)).copy()

    Qa = scipy.linalg.block_diag(Qx, np.diag(qi))

    names = list(dplant.states) + [f"{t}_im{j}" for t in tracked for j in range(q)]
    aug = control.ss(Aa, Ba, np.eye(n + p * q), np.zeros((n + p * q, m)), Ts, states=names,
                     inputs=list(inputs), outputs=names)

    aplant = SampledPlant(A=Aa, B=Ba, states=tuple(names), inputs=tuple(inputs), Ts=Ts,
                          delay=0, delayed=(),
                          plant=as_plant(control.ss(aug.A, aug.B, aug.C, aug.D, states=names,
                                                    inputs=list(inputs), outputs=names)))
    fb = dlqr(aplant, inputs, Qa, R if R is not None else
              {i: 1.0 / max_deviation(i) ** 2 for i in inputs})
    K, Ki = fb.K[:, :n], fb.K[:, n:]
    if disturbances is None:
        disturbances = {k: v for k, v in {"Fw1": 1e6, "Fw2": 1e6, "M": 1e6, "F": 1e5}.items()
                        if k in plant.inputs}
    dist = check_names(list(disturbances), plant.inputs, "disturbance input")
    G = dplant.B[:, dplant.input_columns(dist)] * np.array([disturbances[d] for d in dist])
    Cm = dplant.C(measured)
    kf = kalman_gains(dplant.A, G, Cm, np.eye(len(dist)), np.diag(sig**2),
                      scale=[max_deviation(s) for s in dplant.states])
    L = kf.L_filter
    Lu = L if form == "filter" else np.zeros_like(L)
    Kaw = -aw * np.linalg.pinv(Ki)
    y_op = dplant.operating_outputs(measured)
    u_op = plant.u0[plant.input_columns(inputs)]
    recipe = {"name": "discrete_servo", "Ts": float(Ts), "tracked": list(tracked),
              "omegas": om, "form": form, "aw": aw, "measured": list(measured),
              "noise": sig.tolist(), "inputs": list(inputs),
              "Q": {k: float(Q[k]) for k in qz}, "Qi": qi.tolist()}
    states = ([s + "_pred" for s in dplant.states] + names[n:]
              + [f"{i}_command" for i in inputs])
    Nx, Nu, _ = regulator_equations(dplant.A, dplant.B[:, cols], np.zeros((n, p)),
                                    np.eye(p), Ct, F=-np.eye(p))
    return ServoController(dplant.A, dplant.B[:, cols], Cm, L, Lu, K, Ki, Si, Bi, Kaw, Nx, Nu,
                           Ts, measured, inputs, tracked, y_op, u_op, states, recipe)
