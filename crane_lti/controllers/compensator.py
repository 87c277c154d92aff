"""Discrete LQG compensation with a disturbance model, regulator feedforward and exact outputs.

:func:`design_compensator` builds, at the sample period ``Ts``:

1. the augmented continuous model ``[x; w]`` of the plant and an :class:`Exosystem`
   (wave forces, input biases), sampled exactly (:func:`sample_plant`: zero-order
   hold on the commands, the exosystem signal itself is not held), optionally with a
   computation delay of 1 or 2 samples (the delay states ``<input>_prev``,
   ``<input>_prev2`` of :func:`sample_plant`); the exosystem noise is sampled with Van
   Loan's formula;
2. a discrete LQR ``K`` on the plant states (:func:`dlqr`, weights on named outputs);
3. the regulator equations ``Pi S_d = A Pi + B Gamma + E``, ``C_z Pi = 0`` for the
   feedforward ``u = -K (x - Pi w) + Gamma w``;
4. a discrete Kalman filter of the augmented model (it estimates the wave forces and
   biases), in filter or predictor form.

The controller (deviation variables, ``du`` the command applied over the previous
sample, ``xp`` the predicted augmented state ``[x; w][k|k-1]``)::

    xp[k]   = s[k] + B du[k-1]                    (s: the controller state)
    xh[k]   = xp[k] + L_filt (dy[k] - C xp[k])    (filter form; predictor: xh = xp)
    du[k]   = -F xh[k],  F = [K, -(Gamma + K Pi)]
    s[k+1]  = A (xp[k] + L_filt (dy[k] - C xp[k]))

is a :class:`~crane_lti.controllers.protocol.LinearController`. Because the estimator is
driven by the *applied* command, it sees saturation (anti-windup by construction); with a
computation delay the model's delay states are driven by the controller's own command
(it enters the first one, ``<input>_prev``; the chain shifts it to the plant).
The input-bias states (``bias(("M", "F"))``) make the loop offset-free under a wrong trim.

:class:`~crane_lti.controllers.exact.ExactOutputController` runs the same estimator with
the exact load point ``P(q_hat)`` in the feedback and, optionally, the model's nonlinear
dynamics cancelled on the commands (:mod:`crane_lti.controllers.exact`).

:func:`predicted_rms` is the H2 (covariance) prediction of the regulated outputs of the
discrete loop with the model's process and measurement noise (discrete Lyapunov equation).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import as_float, as_int, check_names
from crane_lti.controllers._plant import as_plant, lagged_plant, max_deviation
from crane_lti.controllers.discrete import (
    DEFAULT_TS,
    FORMS,
    DiscreteKalman,
    DiscreteStateFeedback,
    SampledPlant,
    delayed_signal,
    dlqr,
    kalman_gains,
    measurement_sigmas,
    sample_plant,
)
from crane_lti.controllers.disturbance import Exosystem, regulator_equations, van_loan
from crane_lti.controllers.protocol import MAX_LOOP_DELAY, LinearController, LoopContext
from crane_lti.controllers.statefeedback import ACTUATORS

__all__ = [
    "ACTUATOR_LIMITS",
    "Compensator",
    "LinearLoopResult",
    "compensator_closed_loop",
    "compensation_weights",
    "design_compensator",
    "estimator_controller",
    "NOISE",
    "linear_controller",
    "linear_loop",
    "predicted_rms",
]

#: Actuator limits of the compensation scenario (total command): |M| [N m], |F| [N].
ACTUATOR_LIMITS: dict[str, float] = {"M": 2.0e8, "F": 3.0e7}
#: Default measured outputs and their noise standard deviations (per sample).
MEASURED: tuple[str, ...] = ("y1", "th1", "th2", "s")
NOISE: dict[str, float] = {"y1": 0.01, "th1": 3e-4, "th2": 1e-4, "s": 1e-3}


def compensation_weights(lin, *, limits: Mapping[str, float] | None = None,
                         tolerance: float = 0.01,
                         regulated: Sequence[str] = ("xP", "yP"),
                         trims: Sequence[Mapping[str, float]] = ()) -> tuple[dict, dict]:
    """The compensation preset: the load point against the actuator headroom at the trim.

    ``Q = {z: 1 / tolerance^2}`` for the regulated outputs, ``R = {u: 1 / h_u^2}`` with
    the headroom ``h_u = min(limit - u0, limit + u0)`` left by the trim ``u0``, or the
    least headroom over ``u0`` and the other ``trims`` given (e.g. the same pose with a
    heavier and a lighter load: the weights then leave room for the trim of either).

    Parameters
    ----------
    lin : LinearModel
        The linearization at the trim (its ``u0`` holds the trim M, F).
    limits : mapping, optional
        ``{input: limit}`` on ``|u|`` (default :data:`ACTUATOR_LIMITS`).
    tolerance : float, optional
        Regulated-output deviation weighted as one (default 0.01 m).
    regulated : sequence of str, optional
        Regulated outputs (default ``xP, yP``).
    trims : sequence of mapping, optional
        Other trims ``{input: value}`` [N m, N] the headroom must also hold at (inputs a
        trim does not name keep the headroom at ``u0``).

    Returns
    -------
    Q, R : dict
        Weights by name for :func:`dlqr` / :func:`design_compensator`.

    Raises
    ------
    ValueError
        If the trim already exceeds a limit (no headroom).
    """
    plant = as_plant(lin)
    limits = dict(ACTUATOR_LIMITS if limits is None else limits)
    check_names(list(limits), plant.inputs, "limited input")
    tolerance = as_float(tolerance, "tolerance", low=0.0, low_open=True)
    regulated = check_names(regulated, plant.output_names, "regulated output")
    R = {}
    for name, lim in limits.items():
        lim = as_float(lim, f"limits[{name!r}]", low=0.0, low_open=True)
        u0s = [float(plant.u0[plant.inputs.index(name)])]
        u0s += [as_float(tr[name], f"trims[{i}][{name!r}]") for i, tr in enumerate(trims)
                if name in tr]
        head = min(lim - abs(u0) for u0 in u0s)
        if not head > 0:
            u0 = max(u0s, key=abs)
            raise ValueError(f"the trim {name} = {u0:.4g} is outside the limit +/-{lim:.4g}: "
                             "no headroom")
        R[name] = 1.0 / head**2
    return {z: 1.0 / tolerance**2 for z in regulated}, R


@dataclass(frozen=True, eq=False)
class Compensator:
    """A discrete LQG compensator with a disturbance model, and everything it was made of.

    Attributes
    ----------
    controller : LinearController
        The controller (measured totals in, command totals out; linear ``C_z x``).
    model : SampledPlant
        The augmented sampled design model (plant, exosystem, delay states).
    plant : SampledPlant
        The sampled plant alone (with delay states if any).
    exosystem : Exosystem
        The disturbance model.
    regulator : DiscreteStateFeedback
        The plant gain ``K``.
    kalman : DiscreteKalman
        The augmented Kalman filter.
    Pi, Gamma : numpy.ndarray
        Regulator-equation solution (``Pi`` over the plant and delay states).
    F : numpy.ndarray
        Gain on the augmented estimate, ``du = -F x_hat``.
    form : str
        ``"filter"`` or ``"predictor"``.
    measured, inputs, regulated : tuple of str
        Names.
    y_op, u_op, z_op : numpy.ndarray
        Operating values of the measured outputs, commands and regulated outputs.
    plant_index, exo_index : numpy.ndarray
        Positions of the plant (and delay) states and of the exosystem states in the model.
    Qd, V : numpy.ndarray
        Process-noise covariance of the model per sample and measurement-noise covariance.
    source : LinearModel or control.StateSpace
        The linearization designed for.
    info : dict
        Residuals (Riccati, regulator equations).
    """

    controller: LinearController
    model: SampledPlant
    plant: SampledPlant
    exosystem: Exosystem
    regulator: DiscreteStateFeedback
    kalman: DiscreteKalman
    Pi: np.ndarray
    Gamma: np.ndarray
    F: np.ndarray
    form: str
    measured: tuple[str, ...]
    inputs: tuple[str, ...]
    regulated: tuple[str, ...]
    y_op: np.ndarray
    u_op: np.ndarray
    z_op: np.ndarray
    plant_index: np.ndarray
    exo_index: np.ndarray
    Qd: np.ndarray
    V: np.ndarray
    source: object
    info: dict = field(default_factory=dict)

    @property
    def Ts(self) -> float:
        """Sample period [s]."""
        return self.model.Ts

    def estimator_matrices(self) -> dict[str, np.ndarray]:
        """Matrices of the estimator: ``A``, ``B`` (commands), ``C`` (measured), gains.

        Returns
        -------
        dict
            ``A, B, C, L`` (filter gain), ``Lu`` (filter gain if the feedback uses
            ``x[k|k]``, zero for the predictor form).
        """
        m = self.model
        A, B, C = m.A, m.B[:, m.input_columns(self.inputs)], m.C(self.measured)
        L = self.kalman.L_filter
        Lu = L if self.form == "filter" else np.zeros_like(L)
        return {"A": A, "B": B, "C": C, "L": L, "Lu": Lu}


def _exo_scale(exo: Exosystem) -> np.ndarray:
    """Scaling of the exosystem states: the signal's maximum deviation over its H entry.

    States that do not enter a signal directly (the quadrature state of a harmonic, inner
    states of a filter) take the scale of the state they feed most strongly.
    """
    sc = np.full(exo.n, np.nan)
    for j in range(exo.n):
        col = np.abs(exo.H[:, j])
        i = int(np.argmax(col))
        if col[i] > 0:
            sc[j] = max_deviation(exo.signals[i]) / col[i]
    for _ in range(exo.n):
        for j in np.flatnonzero(np.isnan(sc)):
            feeds = np.abs(exo.S[:, j]) * ~np.isnan(sc)
            if feeds.max() > 0:
                sc[j] = sc[int(np.argmax(feeds))]
    return np.where(np.isnan(sc), 1.0, sc)


def _augmented_ss(plant, exo: Exosystem, force_noise: Mapping[str, float] | None):
    """Continuous [x; w] model with all plant inputs, and its noise intensity on the states."""
    n, nw = plant.n, exo.n
    Ed = plant.B[:, plant.input_columns(exo.signals, "disturbance signal")] @ exo.H
    A = np.block([[plant.A, Ed], [np.zeros((nw, n)), exo.S]])
    B = np.vstack([plant.B, np.zeros((nw, plant.B.shape[1]))])
    outs = list(plant.output_names)
    C = np.hstack([plant.C(outs), np.zeros((len(outs), nw))])
    Qc = np.zeros((n + nw, n + nw))
    Qc[n:, n:] = exo.G @ exo.intensity @ exo.G.T
    if force_noise:
        names = check_names(list(force_noise), plant.inputs, "force_noise input")
        q = np.array([as_float(force_noise[k], f"force_noise[{k!r}]", low=0.0) for k in names])
        Gf = plant.B[:, plant.input_columns(names)] * q[None, :]
        Qc[:n, :n] += Gf @ Gf.T
    sys = control.ss(A, B, C, np.zeros((len(outs), B.shape[1])),
                     states=list(plant.states) + list(exo.states), inputs=list(plant.inputs),
                     outputs=outs, name="augmented")
    return sys, Qc


def design_compensator(
    lin,
    exosystem: Exosystem,
    *,
    Ts: float = DEFAULT_TS,
    measured: Sequence[str] | str = MEASURED,
    noise: Mapping[str, float] | Sequence[float] | None = None,
    inputs: Sequence[str] | str = ACTUATORS,
    regulated: Sequence[str] | str = ("xP", "yP"),
    Q: Mapping[str, float] | None = None,
    R: Mapping[str, float] | None = None,
    form: str = "filter",
    delay: int = 0,
    force_noise: Mapping[str, float] | None = None,
    time_constants: Mapping[str, float] | None = None,
) -> Compensator:
    """Discrete LQG with a disturbance model and regulator-equation feedforward.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        Continuous linearization at the operating point (an equilibrium).
    exosystem : Exosystem
        Disturbance model (see :mod:`~crane_lti.controllers.disturbance`); its
        marginally stable modes need a positive ``drift`` for the Kalman filter.
    Ts : float, optional
        Sample period [s] (default 0.1).
    measured : str or sequence of str, optional
        Measured outputs (default ``y1, th1, th2, s``).
    noise : mapping or sequence of float, optional
        Measurement noise standard deviations per sample (default 1 cm, 3e-4 rad,
        1e-4 rad, 1 mm for y1, th1, th2, s).
    inputs : str or sequence of str, optional
        Commands (default ``M, F``).
    regulated : str or sequence of str, optional
        Regulated outputs (default ``xP, yP``), as many as ``inputs``.
    Q, R : mapping, optional
        Weights by name (default :func:`compensation_weights` for a LinearModel,
        else ``{z: 1e4}`` and Bryson's rule).
    form : str, optional
        ``"filter"`` (default; feedback on ``x[k|k]``) or ``"predictor"``.
    delay : int, optional
        Computation delay in the design model [samples], 0 to
        :data:`~crane_lti.controllers.discrete.MAX_DESIGN_DELAY` (2).
    force_noise : mapping, optional
        ``{input: sqrt intensity}`` of white forces on the plant (N sqrt(s)), a model
        of what the exosystem misses (default none).
    time_constants : mapping, optional
        ``{command: tau}`` [s] of first-order actuator lags ``tau du_act/dt = du -
        du_act`` in the design model (:func:`~crane_lti.controllers.lagged_plant`: states
        ``M_act``, ``F_act`` after the plant's, sampled exactly with it; input biases and
        ``force_noise`` on a lagged command enter through its lag). Default none.

    Returns
    -------
    Compensator
        ``.controller`` is the :class:`LinearController`.

    Raises
    ------
    ValueError
        Bad names, no unique regulator solution (transmission zero at an exosystem
        frequency).
    ConvergenceError
        If a Riccati equation fails (e.g. an undriven marginal exosystem mode).
    """
    if not isinstance(exosystem, Exosystem):
        raise TypeError(f"exosystem must be an Exosystem, got {type(exosystem).__name__}")
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    plant = as_plant(lin)
    inputs = check_names(inputs, plant.inputs, "input")
    if time_constants:
        check_names(list(time_constants), inputs, "time_constants command")
        plant = lagged_plant(plant, time_constants)
    regulated = check_names(regulated, plant.output_names, "regulated output")
    measured = check_names(measured, plant.output_names, "measured output")
    clash = set(inputs) & set(exosystem.signals) - {"M", "F"}
    if clash:
        raise ValueError(f"inputs {sorted(clash)} are both commands and disturbances")
    noise = NOISE if noise is None else noise
    sig = measurement_sigmas(noise, measured)
    if Q is None and R is None and isinstance(lin, LinearModel):
        Q, R = compensation_weights(lin, regulated=regulated)
    elif Q is None:
        Q = {z: 1e4 for z in regulated}
    dplant = sample_plant(plant, Ts, delay=delay, delayed=inputs)
    reg = dlqr(dplant, inputs, Q, R)
    asys, Qc = _augmented_ss(plant, exosystem, force_noise)
    model = sample_plant(asys, Ts, delay=delay, delayed=inputs)
    n, nw = plant.n, exosystem.n
    pidx = np.r_[np.arange(n), n + nw + np.arange(model.n - n - nw)]
    widx = n + np.arange(nw)
    # exact process-noise covariance of the augmented model (delay states noise-free)
    Qd = np.zeros((model.n, model.n))
    Qd[: n + nw, : n + nw] = van_loan(np.asarray(asys.A, dtype=float), Qc, Ts)
    cols = model.input_columns(inputs)
    Ad, Bu = model.A, model.B[:, cols]
    Cz = model.C(regulated)
    Pi, Gamma, res = regulator_equations(
        Ad[np.ix_(pidx, pidx)], Bu[pidx], Ad[np.ix_(pidx, widx)], Ad[np.ix_(widx, widx)],
        Cz[:, pidx])
    F = np.zeros((len(inputs), model.n))
    F[:, pidx] = reg.K
    F[:, widx] = -(Gamma + reg.K @ Pi)
    V = np.diag(sig**2)
    scale = np.ones(model.n)
    scale[pidx] = [max_deviation(delayed_signal(s)) for s in dplant.states]
    scale[widx] = _exo_scale(exosystem)
    kf = kalman_gains(Ad, np.eye(model.n), model.C(measured), Qd, V, scale=scale,
                      states=model.states, outputs=measured)
    src = plant.source
    y_op = dplant.operating_outputs(measured)
    z_op = dplant.operating_outputs(regulated)
    u_op = plant.u0[plant.input_columns(inputs)]
    comp = Compensator(
        controller=None, model=model, plant=dplant, exosystem=exosystem, regulator=reg,
        kalman=kf, Pi=Pi, Gamma=Gamma, F=F, form=form, measured=tuple(measured),
        inputs=tuple(inputs), regulated=tuple(regulated), y_op=y_op, u_op=u_op, z_op=z_op,
        plant_index=pidx, exo_index=widx, Qd=Qd, V=V, source=src,
        info={"regulator_residual": res, "dlqr_residual": reg.info["riccati_residual"],
              "kalman_residual": kf.info["riccati_residual"]},
    )
    recipe = {
        "name": "discrete_lqg_compensator", "Ts": float(Ts), "form": form, "delay": int(delay),
        "measured": list(measured), "noise": sig.tolist(), "inputs": list(inputs),
        "regulated": list(regulated), "Q": {k: float(v) for k, v in dict(Q).items()},
        "R": None if R is None else {k: float(v) for k, v in dict(R).items()},
        "exosystem": list(exosystem.recipe),
        "force_noise": None if not force_noise else {k: float(v) for k, v in
                                                      force_noise.items()},
        "time_constants": None if not time_constants else {
            k: float(v) for k, v in time_constants.items()},
        "operating_point": {"q0": np.asarray(getattr(src, "q0", [])).tolist(),
                            "u0": np.asarray(plant.u0).tolist()},
    }
    object.__setattr__(comp, "controller", linear_controller(comp, recipe))
    return comp


def linear_controller(comp: Compensator, recipe: dict | None = None) -> LinearController:
    """The :class:`LinearController` of a compensator: its estimator with its gain ``F``.

    ``design_compensator`` returns it as ``comp.controller``; with another gain (e.g.
    ``dataclasses.replace(comp, F=K)``, the unconstrained first move of an MPC) it is
    the same estimator with that feedback.

    Parameters
    ----------
    comp : Compensator
        The design.
    recipe : dict, optional
        Recipe recorded on the controller (default ``comp.controller.recipe``).

    Returns
    -------
    LinearController
    """
    if recipe is None:
        recipe = dict(comp.controller.recipe)
    suffix = "_pred" if comp.model.delay == 0 else "_hat"
    return estimator_controller(
        comp.estimator_matrices(), comp.F, delay=comp.model.delay, Ts=comp.Ts,
        measured=comp.measured, commands=comp.inputs, y_op=comp.y_op, u_op=comp.u_op,
        state_names=tuple(s + suffix for s in comp.model.states), recipe=recipe)


def estimator_controller(estimator: Mapping[str, np.ndarray], F: np.ndarray, *, delay: int,
                         Ts: float, measured: Sequence[str], commands: Sequence[str],
                         y_op, u_op, state_names: Sequence[str],
                         recipe: dict) -> LinearController:
    """The :class:`LinearController` of an estimator with the feedback ``du = -F x_hat``.

    The formulas of :func:`linear_controller`, from the matrices alone (e.g. an
    :class:`~crane_lti.controllers.exact.ExactOutputController`'s, whose linear form
    this is).

    Parameters
    ----------
    estimator : mapping
        ``A, B, C, L, Lu`` as :meth:`Compensator.estimator_matrices` gives them.
    F : numpy.ndarray
        Gain on the augmented estimate.
    delay : int
        Computation delay of the design model (0: the state is ``x[k|k-1] - B du[k-1]``,
        1: the prediction, the delay states driven by the controller's own command).
    Ts : float
        Sample period [s].
    measured, commands : sequence of str
        Names of the measured signals and commands.
    y_op, u_op : array_like
        Operating point (totals).
    state_names : sequence of str
        Names of the controller states.
    recipe : dict
        Recipe recorded on the controller.

    Returns
    -------
    LinearController
    """
    A, B, C, L, Lu = (np.asarray(estimator[k], dtype=float) for k in ("A", "B", "C", "L",
                                                                      "Lu"))
    n, nu = A.shape[0], len(commands)
    I_LC = np.eye(n) - L @ C
    I_LuC = np.eye(n) - Lu @ C
    if delay == 0:
        # state s[k] = xp[k] - B du[k-1]
        Ac, By, Bu = A @ I_LC, A @ L, A @ I_LC @ B
        Cc, Dy, Du = -F @ I_LuC, -F @ Lu, -F @ I_LuC @ B
    else:
        # state xp[k]; the delay states are driven by the controller's own command (B
        # feeds only <input>_prev; A shifts the chain, its oldest state acts on the plant)
        Ac = A @ I_LC - B @ F @ I_LuC
        By = A @ L - B @ F @ Lu
        Bu = np.zeros((n, nu))
        Cc, Dy, Du = -F @ I_LuC, -F @ Lu, np.zeros((nu, nu))
    return LinearController(A=Ac, By=By, Bu=Bu, C=Cc, Dy=Dy, Du=Du, Ts=Ts,
                            measured=tuple(measured), commands=tuple(commands), y_op=y_op,
                            u_op=u_op, state_names=tuple(state_names), recipe=recipe)


# ----------------------------------------------------------------------------- prediction
def compensator_closed_loop(comp: Compensator) -> dict[str, np.ndarray]:
    """The discrete loop of the design model and the linear controller.

    States ``[x_model; x_controller; du_prev]``; noise inputs ``[model noise; v]``.

    Parameters
    ----------
    comp : Compensator
        The design.

    Returns
    -------
    dict
        ``A``, ``G`` (noise input), ``Cz`` (regulated outputs), ``W`` (noise covariance).
    """
    c = comp.controller
    m = comp.model
    Am, Bm, Cm = m.A, m.B[:, m.input_columns(comp.inputs)], m.C(comp.measured)
    nm, nc, nu, ny = m.n, c.A.shape[0], len(comp.inputs), len(comp.measured)
    # u = C xc + Dy (Cm xm + v) + Du du_prev
    Ux = np.hstack([c.Dy @ Cm, c.C, c.Du])
    Uv = c.Dy
    A = np.zeros((nm + nc + nu,) * 2)
    A[:nm] = np.hstack([Am, np.zeros((nm, nc + nu))]) + Bm @ Ux
    A[nm:nm + nc] = np.hstack([c.By @ Cm, c.A, c.Bu])
    A[nm + nc:] = Ux
    G = np.zeros((nm + nc + nu, nm + ny))
    G[:nm, :nm] = np.eye(nm)
    G[:nm, nm:] = Bm @ Uv
    G[nm:nm + nc, nm:] = c.By
    G[nm + nc:, nm:] = Uv
    Cz = np.hstack([m.C(comp.regulated), np.zeros((len(comp.regulated), nc + nu))])
    W = scipy.linalg.block_diag(comp.Qd, comp.V)
    sm = _model_scale(comp)
    su = np.array([max_deviation(i) for i in comp.inputs])
    scale = np.concatenate([sm, sm, su])
    return {"A": A, "G": G, "Cz": Cz, "W": W, "scale": scale}


def _model_scale(comp: Compensator) -> np.ndarray:
    """State scaling of the design model (plant and delay states, exosystem)."""
    scale = np.ones(comp.model.n)
    scale[comp.plant_index] = [max_deviation(delayed_signal(s))
                               for s in comp.plant.states]
    scale[comp.exo_index] = _exo_scale(comp.exosystem)
    return scale


def predicted_rms(comp: Compensator, *, process: bool = True,
                  measurement: bool = True) -> dict[str, float]:
    """H2 prediction of the RMS of the regulated outputs of the discrete loop.

    The exosystem states are autonomous; with ``e = x_rest - Phi w`` (Sylvester
    equation ``Phi S_d = A_r Phi + A_rw``) the rest of the loop is stable and the
    regulated output is ``C_z e`` (the regulator equations make its ``w`` part vanish,
    checked). Its covariance solves a discrete Lyapunov equation
    (:func:`scipy.linalg.solve_discrete_lyapunov`).

    Parameters
    ----------
    comp : Compensator
        The design.
    process : bool, optional
        Include the model's process noise (exosystem drift, force noise).
    measurement : bool, optional
        Include the measurement noise.

    Returns
    -------
    dict
        ``{z: rms}`` per regulated output and ``"norm"``: RMS of ``|z|``.
    """
    cl = compensator_closed_loop(comp)
    T = cl["scale"]
    # scaled coordinates (a similarity): SI entries span many decades
    A = cl["A"] * T[None, :] / T[:, None]
    G, Cz, W = cl["G"] / T[:, None], cl["Cz"] * T[None, :], cl["W"].copy()
    nm = comp.model.n
    if not process:
        W[:nm, :nm] = 0.0
    if not measurement:
        W[nm:, nm:] = 0.0
    widx = comp.exo_index
    rest = np.setdiff1d(np.arange(A.shape[0]), widx)
    Ar, Arw = A[np.ix_(rest, rest)], A[np.ix_(rest, widx)]
    Sd = A[np.ix_(widx, widx)]
    if np.any(A[np.ix_(widx, rest)] != 0):
        raise ValueError("the exosystem is not autonomous in the loop")
    if not np.abs(np.linalg.eigvals(Ar)).max() < 1:
        raise ValueError("the loop (without the exosystem) is not stable")
    # Phi Sd - Ar Phi = Arw  <=>  (-Ar) Phi + Phi Sd = Arw
    Phi = scipy.linalg.solve_sylvester(-Ar, Sd, Arw)
    Cw = Cz[:, widx] + Cz[:, rest] @ Phi
    scale = np.linalg.norm(Cz[:, rest]) * max(np.linalg.norm(Phi), 1.0)
    if np.linalg.norm(Cw) > 1e-6 * scale:
        raise ValueError(f"the regulated output is not decoupled from the exosystem "
                         f"(|C_w| = {np.linalg.norm(Cw):.3e}); the prediction would not "
                         "be stationary")
    Gr = G[rest] - Phi @ G[widx]
    X = scipy.linalg.solve_discrete_lyapunov(Ar, Gr @ W @ Gr.T)
    Zc = Cz[:, rest] @ X @ Cz[:, rest].T
    out = {z: float(np.sqrt(max(Zc[i, i], 0.0))) for i, z in enumerate(comp.regulated)}
    out["norm"] = float(np.sqrt(max(np.trace(Zc), 0.0)))
    return out


# ----------------------------------------------------------------------------- linear loop
@dataclass(frozen=True, eq=False)
class LinearLoopResult:
    """A run of a discrete controller on the sampled linear plant.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s].
    z : numpy.ndarray, shape (N, p)
        Regulated outputs (linear, deviations from the operating point), e.g. P - P_ref [m].
    u : numpy.ndarray, shape (N, m)
        Applied commands (totals).
    outputs, commands : tuple of str
        Names of the columns of ``z`` and ``u``.
    """

    t: np.ndarray
    z: np.ndarray
    u: np.ndarray
    outputs: tuple[str, ...]
    commands: tuple[str, ...]

    def rms(self, t_from: float = 0.0, t_to: float = np.inf) -> float:
        """RMS of ``|z|`` over samples with ``t_from <= t <= t_to``.

        Parameters
        ----------
        t_from, t_to : float, optional
            Window [s].
        """
        sel = (self.t >= t_from) & (self.t <= t_to)
        return float(np.sqrt(np.mean(np.sum(self.z[sel] ** 2, axis=1))))


def linear_loop(lin, controller, t_end: float, disturbance=None, *,
                noise: Sequence[float] | None = None, outputs: Sequence[str] = ("xP", "yP"),
                limits: Mapping[str, float] | None = None, seed: int = 0,
                delay: int = 0) -> LinearLoopResult:
    """Run a discrete controller on the zero-order-hold sampled linearization.

    The plant is ``control.sample_system(lin.ss(), Ts, "zoh")`` with all inputs; the
    disturbance inputs are held over each sample at their value at ``t_k``.
    ``controller=None`` holds the commands at the operating point (open loop).

    Parameters
    ----------
    lin : LinearModel
        The linearization (operating point = trim).
    controller : DiscreteController or None
        The controller (``Ts`` taken from it; 0.1 s for the open loop).
    t_end : float
        Duration [s].
    disturbance : callable, optional
        ``disturbance(t) -> {input: total value}`` (e.g. the wave forces).
    noise : sequence of float, optional
        Measurement noise sigmas of ``controller.measured`` (default none).
    outputs : sequence of str, optional
        Regulated outputs recorded (default ``xP, yP``).
    limits : mapping, optional
        ``{command: limit}`` saturating the total command (default none).
    seed : int, optional
        Seed of the measurement noise.
    delay : int, optional
        Computation delay of the loop in samples (0 to
        :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY`, 5): the command computed
        at ``t_k`` is applied over ``[t_{k+delay}, t_{k+delay+1})``, the operating
        command before.

    Returns
    -------
    LinearLoopResult
    """
    delay = as_int(delay, "delay", low=0, high=MAX_LOOP_DELAY)
    plant = as_plant(lin)
    Ts = DEFAULT_TS if controller is None else float(controller.Ts)
    t_end = as_float(t_end, "t_end", low=0.0, low_open=True)
    dsys = control.sample_system(control.ss(plant.A, plant.B, np.eye(plant.n),
                                            np.zeros((plant.n, len(plant.inputs)))),
                                 Ts, method="zoh")
    Ad, Bd = np.asarray(dsys.A), np.asarray(dsys.B)
    outputs = check_names(outputs, plant.output_names, "output")
    Cz = plant.C(outputs)
    measured = () if controller is None else tuple(controller.measured)
    commands = ACTUATORS if controller is None else tuple(controller.commands)
    Cy = plant.C(list(measured)) if measured else np.zeros((0, plant.n))
    src = plant.source
    y_op = (np.array([float(src.model.outputs(src.x0(), [o])[0]) for o in measured])
            if isinstance(src, LinearModel) else np.zeros(len(measured)))
    ucols = plant.input_columns(commands)
    u0 = np.asarray(plant.u0, dtype=float)
    lo = np.full(len(commands), -np.inf)
    hi = np.full(len(commands), np.inf)
    if limits:
        check_names(list(limits), commands, "limited command")
        for k, v in limits.items():
            i = commands.index(k)
            lo[i], hi[i] = -float(v), float(v)
    sig = np.zeros(len(measured)) if noise is None else np.asarray(noise, dtype=float)
    rng = np.random.default_rng(seed)
    N = int(round(t_end / Ts)) + 1
    t = np.arange(N) * Ts
    x = np.zeros(plant.n)
    u_app = u0[ucols].copy()
    if controller is not None:
        controller.reset(LoopContext(Ts=Ts, t0=0.0, measured=measured, commands=commands,
                                     u_initial=u_app.copy(), delay=delay))
    pending = deque(u_app.copy() for _ in range(delay))  # commands waiting to act
    Z = np.zeros((N, len(outputs)))
    U = np.zeros((N, len(commands)))
    for k in range(N):
        Z[k] = Cz @ x
        if controller is not None:
            y = y_op + Cy @ x + sig * rng.standard_normal(len(measured))
            u_cmd = np.clip(np.asarray(controller.update(k, y, u_app), dtype=float), lo, hi)
            pending.append(u_cmd)
            u_app = pending.popleft()
        U[k] = u_app
        du = np.zeros(len(plant.inputs))
        du[ucols] = u_app - u0[ucols]
        if disturbance is not None:
            for name, value in disturbance(t[k]).items():
                i = plant.inputs.index(name)
                du[i] = value - u0[i]
        x = Ad @ x + Bd @ du
    return LinearLoopResult(t=t, z=Z, u=U, outputs=tuple(outputs), commands=tuple(commands))
