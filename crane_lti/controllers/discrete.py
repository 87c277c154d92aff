"""Discrete-time design: the sampled plant, discrete LQR and the discrete Kalman filter.

:func:`sample_plant` samples a linearization with a zero-order hold
(:func:`control.sample_system`, ``method="zoh"``) at ``Ts`` (default 0.1 s), optionally
with a computation delay of ``d`` samples (0 to :data:`MAX_DESIGN_DELAY` = 2) in the
design model: the previous commands as extra states, ``<input>_prev`` holding
``u[k-1]`` and ``<input>_prev2`` holding ``u[k-2]``::

    x[k+1] = A x[k] + B u_prev_d[k]    (the command computed d samples ago)
    u_prev[k+1] = u[k],  u_prev2[k+1] = u_prev[k]

(delay 1: ``x[k+1] = A x + B u_prev``, ``u_prev[k+1] = u[k]``). The states are the
plant's, then ``<input>_prev`` of every delayed input, then ``<input>_prev2``;
:func:`delayed_signal` gives the input of a delay state (``"M_prev2"`` -> ``"M"``).

:func:`dlqr` weights any named outputs and inputs (``lqry`` style):
``Q={"xP": 1/0.01**2, "yP": 1/0.01**2}``, ``R={"M": 1/2e8**2, "F": 1/3e7**2}`` give
the state weight ``C_z^T Q_z C_z``; it solves the discrete Riccati equation with
:func:`control.dlqr` on a scaled model (exact similarity).

:func:`dkalman` is the steady-state discrete Kalman filter of
``x[k+1] = A x + B u + G w``, ``y = C x + v`` (``cov w = W``, ``cov v = V``). With
``P`` the a-priori (predicted) error covariance from the discrete Riccati equation,

* the **filter** (current) form estimates ``x[k|k] = x[k|k-1] + L_filt (y[k] - C x[k|k-1])``
  with ``L_filt = P C^T (C P C^T + V)^-1``;
* the **predictor** form ``x[k+1|k] = A x[k|k-1] + B u[k] + L_pred (y[k] - C x[k|k-1])``
  has ``L_pred = A L_filt``, the gain :func:`control.dlqe` returns.

Both forms run the same prediction; they differ in which estimate the feedback uses
(``x[k|k]``, available at ``t_k`` without computation delay, or ``x[k|k-1]``).
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import as_float, as_int, check_names
from crane_lti.controllers._plant import Plant, as_plant, fmt_eigs, max_deviation, sort_eigs, weight
from crane_lti.controllers.statefeedback import ACTUATORS, relative_residual, unscale_gain
from crane_lti.errors import ConvergenceError

__all__ = [
    "DEFAULT_TS",
    "MAX_DESIGN_DELAY",
    "DiscreteKalman",
    "DiscreteStateFeedback",
    "SampledPlant",
    "delayed_signal",
    "dkalman",
    "dlqr",
    "named_weight",
    "sample_plant",
]

#: Default sample period [s] (10 Hz).
DEFAULT_TS = 0.1
#: Largest computation delay of a design model [samples] (:func:`sample_plant`,
#: ``design_compensator``); a loop may have more
#: (:data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY`).
MAX_DESIGN_DELAY = 2
#: A delay state of a design model: ``<input>_prev`` (``u[k-1]``) or ``<input>_prev<j>``;
#: or an actuator-lag state ``<input>_act`` (the lagged input).
_DELAY_STATE = re.compile(r"^(?P<signal>.+)(_prev(?P<age>[2-9]|[1-9]\d+)?|_act)$")
#: Kalman forms.
FORMS = ("filter", "predictor")


@dataclass(frozen=True, eq=False)
class SampledPlant:
    """A zero-order-hold sampled plant ``x[k+1] = A x[k] + B u[k]`` seen by name.

    Attributes
    ----------
    A : numpy.ndarray, shape (n, n)
        Discrete state matrix.
    B : numpy.ndarray, shape (n, m)
        Discrete input matrix of all inputs (with a delay, the delayed inputs act
        through the delay states and their columns feed ``<input>_prev``).
    states, inputs : tuple of str
        Names (with a delay, the plant's states are followed by ``<input>_prev``, then
        with 2 samples ``<input>_prev2``: see :func:`sample_plant`).
    Ts : float
        Sample period [s].
    delay : int
        Computation delay in samples (0 to :data:`MAX_DESIGN_DELAY`) built into the
        model.
    delayed : tuple of str
        Inputs delayed by ``delay`` samples (empty without delay).
    plant : Plant
        The continuous plant it was sampled from.
    """

    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    Ts: float
    delay: int
    delayed: tuple[str, ...]
    plant: Plant

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def output_names(self) -> tuple[str, ...]:
        """Outputs :meth:`C` accepts: the continuous plant's outputs and the delay states."""
        return tuple(self.plant.output_names) + self.states[self.plant.n:]

    def input_columns(self, names: Sequence[str] | str, what: str = "input") -> list[int]:
        """Column indices of named inputs.

        Parameters
        ----------
        names : str or sequence of str
            Input names.
        what : str, optional
            What they are, for error messages.
        """
        return self.plant.input_columns(names, what)

    def C(self, outputs: Sequence[str] | str) -> np.ndarray:
        """Output matrix of named outputs (zero on the delay states), (p, n).

        Parameters
        ----------
        outputs : str or sequence of str
            Output names (states, point coordinates such as ``xP``, delay states).
        """
        outputs = check_names(outputs, self.output_names, "output")
        C = np.zeros((len(outputs), self.n))
        for i, o in enumerate(outputs):
            if o in self.plant.output_names:
                C[i, : self.plant.n] = self.plant.C([o])[0]
                if np.any(self.plant.D([o]) != 0):
                    raise ValueError(f"output {o!r} has a feedthrough from the inputs; "
                                     "the discrete designs need D = 0")
            else:
                C[i, self.states.index(o)] = 1.0
        return C

    def operating_outputs(self, outputs: Sequence[str] | str) -> np.ndarray:
        """Values of named outputs at the operating point (totals; zero for a StateSpace).

        Parameters
        ----------
        outputs : str or sequence of str
            Output names.
        """
        outputs = check_names(outputs, self.output_names, "output")
        src = self.plant.source
        values = []
        for o in outputs:
            if o in self.states[self.plant.n:]:
                values.append(self.plant.u0[self.plant.inputs.index(delayed_signal(o))])
            elif isinstance(src, LinearModel):
                values.append(float(src.model.outputs(src.x0(), [o])[0]))
            else:
                values.append(0.0)
        return np.array(values, dtype=float)

    def ss(self, inputs: Sequence[str] | str, outputs: Sequence[str] | str,
           name: str = "plant_d") -> control.StateSpace:
        """The sampled plant as a named discrete :class:`control.StateSpace`.

        Parameters
        ----------
        inputs, outputs : str or sequence of str
            Signal names.
        name : str, optional
            System name.
        """
        cols = self.input_columns(inputs)
        outputs = check_names(outputs, self.output_names, "output")
        return control.ss(self.A, self.B[:, cols], self.C(outputs),
                          np.zeros((len(outputs), len(cols))), self.Ts,
                          states=list(self.states), inputs=[self.inputs[c] for c in cols],
                          outputs=list(outputs), name=name)


def delayed_signal(name: str) -> str:
    """The signal of a design model's delay or lag state, or ``name`` for another state.

    Parameters
    ----------
    name : str
        A state name of a :class:`SampledPlant` (``<input>_prev``, ``<input>_prev2``,
        an actuator-lag state ``<input>_act``, or a plant or exosystem state).

    Returns
    -------
    str
        The input the delay or lag state holds (``"M_prev2"``, ``"M_act"`` -> ``"M"``),
        else ``name``.

    Examples
    --------
    >>> delayed_signal("F_prev"), delayed_signal("M_prev2"), delayed_signal("F_act")
    ('F', 'M', 'F')
    >>> delayed_signal("th2")
    'th2'
    """
    m = _DELAY_STATE.match(name)
    return name if m is None else m["signal"]


def sample_plant(lin, Ts: float = DEFAULT_TS, *, delay: int = 0,
                 delayed: Sequence[str] | str = ACTUATORS) -> SampledPlant:
    """Sample a linearization with a zero-order hold, optionally with a computation delay.

    Parameters
    ----------
    lin : LinearModel, control.StateSpace (continuous) or SampledPlant
        The linear plant (a SampledPlant is returned unchanged if it matches).
    Ts : float, optional
        Sample period [s], > 0 (default 0.1).
    delay : int, optional
        0 (default) to :data:`MAX_DESIGN_DELAY` (2): a computation delay of the
        ``delayed`` inputs in samples, modelled by the states ``<input>_prev``
        (``u[k-1]``) and, with 2 samples, ``<input>_prev2`` (``u[k-2]``, the command
        acting on the plant over ``[t_k, t_{k+1})``).
    delayed : str or sequence of str, optional
        Inputs computed by the controller (default the actuators present, ``M, F``).

    Returns
    -------
    SampledPlant

    Examples
    --------
    >>> import crane_lti as cl
    >>> from crane_lti.controllers.discrete import sample_plant
    >>> m = cl.CraneModel()
    >>> lin = cl.linearize(m, cl.trim(m, fixed={"th2": 0.3, "s": 22.0}))
    >>> sample_plant(lin, 0.1, delay=1).states[-2:]
    ('M_prev', 'F_prev')
    >>> sample_plant(lin, 0.1, delay=2).states[-4:]
    ('M_prev', 'F_prev', 'M_prev2', 'F_prev2')
    """
    Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
    delay = as_int(delay, "delay", low=0, high=MAX_DESIGN_DELAY)
    if isinstance(lin, SampledPlant):
        if np.isclose(lin.Ts, Ts) and lin.delay == delay:
            return lin
        lin = lin.plant
    plant = as_plant(lin)
    csys = control.ss(plant.A, plant.B, np.eye(plant.n), np.zeros((plant.n, len(plant.inputs))))
    dsys = control.sample_system(csys, Ts, method="zoh")
    A, B = np.asarray(dsys.A, dtype=float), np.asarray(dsys.B, dtype=float)
    states = tuple(plant.states)
    names: tuple[str, ...] = ()
    if delay:
        names = tuple(i for i in check_names(delayed, plant.inputs, "delayed input")
                      if i in plant.inputs)
        A, B = _delay_states(A, B, plant.input_columns(names, "delayed input"), delay)
        states = states + tuple(f"{i}_prev{j if j > 1 else ''}" for j in range(1, delay + 1)
                                for i in names)
    return SampledPlant(A=A, B=B, states=states, inputs=tuple(plant.inputs), Ts=Ts,
                        delay=delay, delayed=names, plant=plant)


def _delay_states(A: np.ndarray, B: np.ndarray, cols: list[int], delay: int):
    """``A, B`` with ``delay`` samples of the inputs ``cols`` as states (oldest last)."""
    n, nd = A.shape[0], len(cols)
    na = n + delay * nd
    Aa = np.zeros((na, na))
    Aa[:n, :n] = A
    Aa[:n, na - nd:] = B[:, cols]  # the oldest command acts on the plant
    for j in range(1, delay):  # u_prev<j+1>[k+1] = u_prev<j>[k]
        Aa[n + j * nd + np.arange(nd), n + (j - 1) * nd + np.arange(nd)] = 1.0
    Ba = np.zeros((na, B.shape[1]))
    Ba[:n] = B
    Ba[:n, cols] = 0.0
    Ba[n + np.arange(nd), cols] = 1.0  # u_prev[k+1] = u[k]
    return Aa, Ba


def named_weight(weights, names: Sequence[str], what: str) -> np.ndarray:
    """Diagonal weight from ``{name: weight}`` (names among ``names``), or a matrix.

    Parameters
    ----------
    weights : mapping or array_like
        ``{signal: weight}`` (positive finite), or a symmetric PSD matrix over ``names``.
    names : sequence of str
        The signals the matrix runs over (for a mapping: the keys, in this order).
    what : str
        Argument name, used in error messages.

    Returns
    -------
    numpy.ndarray, shape (len(names), len(names))
    """
    if isinstance(weights, Mapping):
        check_names(list(weights), names, f"{what} signal")
        d = [as_float(weights.get(k, 0.0), f"{what}[{k!r}]", low=0.0) for k in names]
        return np.diag(d)
    return weight(weights, len(names), what, False, names)


@dataclass(frozen=True, repr=False, eq=False)
class DiscreteStateFeedback:
    """A discrete state feedback ``u[k] = u_op - K (x[k] - x_op)``; unpacks like dlqr.

    Attributes
    ----------
    K : numpy.ndarray, shape (m, n)
        Gain (SI): rows ``inputs``, columns ``states``.
    P : numpy.ndarray, shape (n, n)
        Discrete Riccati solution (SI).
    eigenvalues : numpy.ndarray
        Eigenvalues of ``A - B_u K`` (discrete, ``|z| < 1``).
    inputs, states : tuple of str
        Names.
    Q, R, N : numpy.ndarray
        State weight ``C_z^T Q_z C_z``, input weight, cross weight.
    outputs : tuple of str
        Weighted outputs (keys of the output weight).
    plant : SampledPlant
        The sampled plant.
    info : dict
        ``riccati_residual`` (relative).
    """

    K: np.ndarray
    P: np.ndarray
    eigenvalues: np.ndarray
    inputs: tuple[str, ...]
    states: tuple[str, ...]
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray
    outputs: tuple[str, ...]
    plant: SampledPlant
    info: dict = field(default_factory=dict)

    def __iter__(self):
        """Unpack as ``(K, P, eigenvalues)`` like :func:`control.dlqr`."""
        return iter((self.K, self.P, self.eigenvalues))

    def __repr__(self) -> str:
        return (f"DiscreteStateFeedback(inputs={self.inputs}, outputs={self.outputs}, "
                f"max|z|={np.abs(self.eigenvalues).max():.4g})")


def dare_residual(A, B, Q, R, P, N=None) -> float:
    """Relative residual of ``A^T P A - P - (A^T P B + N)(R + B^T P B)^-1 (.)^T + Q = 0``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        State weight.
    R : array_like, shape (m, m)
        Input weight.
    P : array_like, shape (n, n)
        Candidate solution.
    N : array_like, shape (n, m), optional
        Cross weight (default zero).
    """
    def terms(A, B, Q, R, P, N):
        G = A.T @ P @ B + N
        return [A.T @ P @ A, -P, -G @ np.linalg.solve(R + B.T @ P @ B, G.T), Q]

    return relative_residual(terms, A, B, Q, R, P, N)


def _solve_dare(solver, args, residual, what: str, rtol: float = 1e-8):
    """Call ``control.dlqr`` / ``control.dlqe`` with slycot, then scipy; check the residual.

    A solver warning (e.g. slycot's "may be inaccurate", or numpy's "invalid value
    encountered in cast" inside scipy's balancing) counts as a failure of that method
    (so both failing is a :class:`~crane_lti.errors.ConvergenceError`); the result of
    either method is accepted only with a small relative residual.
    """

    failures = []
    for method in ("slycot", "scipy"):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                G, P, _ = solver(*args, method=method)
        except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError, UserWarning,
                RuntimeWarning, control.ControlArgument) as exc:
            failures.append(f"{method}: {str(exc).strip().splitlines()[0] if str(exc) else exc!r}")
            continue
        res = residual(P)
        if res < rtol:
            return G, P, res
        failures.append(f"{method}: relative residual {res:.2e}")
    raise ConvergenceError(f"{what}: the discrete Riccati equation was not solved "
                           f"({'; '.join(failures)})")


def _state_scale(dplant: SampledPlant) -> np.ndarray:
    return np.array([max_deviation(delayed_signal(s)) for s in dplant.states])


def dlqr(
    lin,
    inputs: Sequence[str] | str = ACTUATORS,
    Q=None,
    R=None,
    *,
    Ts: float = DEFAULT_TS,
    delay: int = 0,
) -> DiscreteStateFeedback:
    """Discrete LQR with weights on named outputs and inputs.

    Minimizes ``sum_k z[k]^T Q_z z[k] + u[k]^T R u[k]`` with ``z = C_z x`` the weighted
    outputs (states, point coordinates, delay states).

    Parameters
    ----------
    lin : LinearModel, control.StateSpace or SampledPlant
        The plant (sampled at ``Ts`` with a zero-order hold unless already sampled; a
        SampledPlant is used as it is, ``Ts`` and ``delay`` are then ignored).
    inputs : str or sequence of str, optional
        Actuated inputs (default ``M, F``).
    Q : mapping or array_like, optional
        ``{output: weight}`` (default ``{"xP": 1/0.01**2, "yP": 1/0.01**2}``), or a
        state weight matrix (n, n).
    R : mapping or array_like, optional
        ``{input: weight}`` (default Bryson's rule on :data:`MAX_DEVIATION`), or (m, m).
    Ts : float, optional
        Sample period [s] if ``lin`` is continuous (default 0.1).
    delay : int, optional
        Computation delay in samples (0 to :data:`MAX_DESIGN_DELAY`) if ``lin`` is
        continuous.

    Returns
    -------
    DiscreteStateFeedback

    Raises
    ------
    ValueError
        Bad names or weights.
    ConvergenceError
        If the Riccati solver fails or the loop is not stable.
    """
    dplant = lin if isinstance(lin, SampledPlant) else sample_plant(lin, Ts, delay=delay)
    inputs = check_names(inputs, dplant.inputs, "input")
    cols = dplant.input_columns(inputs)
    if Q is None:
        Q = {"xP": 1 / 0.01**2, "yP": 1 / 0.01**2}
    if isinstance(Q, Mapping):
        outs = check_names(list(Q), dplant.output_names, "Q output")
        Cz = dplant.C(outs)
        Qx = Cz.T @ named_weight(Q, outs, "Q") @ Cz
    else:
        outs = []
        Qx = weight(Q, dplant.n, "Q", False, dplant.states)
    if R is None:
        R = {i: 1.0 / max_deviation(i) ** 2 for i in inputs}
    Ru = named_weight(R, inputs, "R")
    Ru = weight(Ru, len(inputs), "R", True, inputs)
    Bu = dplant.B[:, cols]
    Tx = _state_scale(dplant)
    Tu = 1.0 / np.sqrt(np.diag(Ru))
    As = dplant.A * Tx[None, :] / Tx[:, None]
    Bs = Bu * Tu[None, :] / Tx[:, None]
    Qx = 0.5 * (Qx + Qx.T)
    Qs = Qx * np.outer(Tx, Tx)
    Qs = 0.5 * (Qs + Qs.T)
    Rs = Ru * np.outer(Tu, Tu)
    Ks, Ps, res = _solve_dare(control.dlqr, (As, Bs, Qs, Rs),
                              lambda P: dare_residual(As, Bs, Qs, Rs, P), "dlqr")
    K, eigs = unscale_gain(dplant, inputs, Ks, Tx, Tu)
    P = Ps / np.outer(Tx, Tx)
    if not np.abs(eigs).max() < 1:
        raise ConvergenceError(f"dlqr: closed loop not stable: {fmt_eigs(eigs)}")
    return DiscreteStateFeedback(
        K=K, P=P, eigenvalues=eigs, inputs=tuple(inputs), states=dplant.states, Q=Qx,
        R=Ru, N=np.zeros(Bu.shape), outputs=tuple(outs), plant=dplant,
        info={"riccati_residual": res},
    )


@dataclass(frozen=True, repr=False, eq=False)
class DiscreteKalman:
    """A steady-state discrete Kalman filter in both forms.

    Attributes
    ----------
    L_filter : numpy.ndarray, shape (n, p)
        Filter (current) gain ``P C^T (C P C^T + V)^-1``: ``x[k|k] = x[k|k-1] + L e``.
    L_predictor : numpy.ndarray, shape (n, p)
        Predictor gain ``A L_filter`` (as :func:`control.dlqe`).
    P : numpy.ndarray
        A-priori error covariance ``cov(x - x[k|k-1])``.
    P_filter : numpy.ndarray
        A-posteriori error covariance ``(I - L_filter C) P``.
    A, C, G, W, V : numpy.ndarray
        The model: ``x[k+1] = A x + B u + G w``, ``y = C x + v``, covariances W, V.
    states, outputs : tuple of str
        Names.
    eigenvalues : numpy.ndarray
        Eigenvalues of ``A - L_predictor C`` (prediction error dynamics).
    info : dict
        ``riccati_residual``.
    """

    L_filter: np.ndarray
    L_predictor: np.ndarray
    P: np.ndarray
    P_filter: np.ndarray
    A: np.ndarray
    C: np.ndarray
    G: np.ndarray
    W: np.ndarray
    V: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    eigenvalues: np.ndarray
    info: dict = field(default_factory=dict)

    def gain(self, form: str) -> np.ndarray:
        """The gain of a form: ``"filter"`` or ``"predictor"``.

        Parameters
        ----------
        form : str
            ``"filter"`` (current estimate ``x[k|k]``) or ``"predictor"``.
        """
        if form not in FORMS:
            raise ValueError(f"form must be one of {FORMS}, got {form!r}")
        return self.L_filter if form == "filter" else self.L_predictor


def kalman_gains(A, G, C, W, V, *, scale=None, states: Sequence[str] = (),
                 outputs: Sequence[str] = ()) -> DiscreteKalman:
    """Steady-state discrete Kalman filter from matrices (both forms).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    G : array_like, shape (n, q)
        Process-noise input matrix.
    C : array_like, shape (p, n)
        Measurement matrix.
    W : array_like, shape (q, q)
        Process-noise covariance per sample (PSD).
    V : array_like, shape (p, p)
        Measurement-noise covariance (PD).
    scale : array_like, shape (n,), optional
        State scaling used for the solve (default ones).
    states, outputs : sequence of str, optional
        Names.

    Returns
    -------
    DiscreteKalman

    Raises
    ------
    ConvergenceError
        If the Riccati solver fails or the error dynamics are not stable.
    """
    A, G, C = (np.asarray(v, dtype=float) for v in (A, G, C))
    n, p = A.shape[0], C.shape[0]
    W = weight(W, G.shape[1], "W", False)
    V = weight(V, p, "V", True)
    Tx = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
    Ty = np.sqrt(np.diag(V))
    As = A * Tx[None, :] / Tx[:, None]
    Gs = G / Tx[:, None]
    Cs = C * Tx[None, :] / Ty[:, None]
    Vs = V / np.outer(Ty, Ty)
    Ws = Gs @ W @ Gs.T
    Ws = 0.5 * (Ws + Ws.T)
    _, Ps, res = _solve_dare(control.dlqe, (As, np.eye(n), Cs, Ws, Vs),
                             lambda P: dare_residual(As.T, Cs.T, Ws, Vs, P), "dkalman")
    Lfs = Ps @ Cs.T @ np.linalg.inv(Cs @ Ps @ Cs.T + Vs)
    Lf = Lfs * Tx[:, None] / Ty[None, :]
    P = Ps * np.outer(Tx, Tx)
    Lp = A @ Lf
    eigs = sort_eigs(np.linalg.eigvals(A - Lp @ C))
    if not np.abs(eigs).max() < 1:
        raise ConvergenceError(f"dkalman: error dynamics not stable: {fmt_eigs(eigs)}")
    return DiscreteKalman(
        L_filter=Lf, L_predictor=Lp, P=P, P_filter=(np.eye(n) - Lf @ C) @ P, A=A, C=C,
        G=G, W=W, V=V, states=tuple(states), outputs=tuple(outputs), eigenvalues=eigs,
        info={"riccati_residual": res},
    )


def dkalman(
    lin,
    measured: Sequence[str] | str,
    noise: Mapping[str, float] | Sequence[float],
    disturbances: Mapping[str, float],
    *,
    Ts: float = DEFAULT_TS,
    delay: int = 0,
) -> DiscreteKalman:
    """Discrete Kalman filter of the sampled plant, piecewise-constant input disturbances.

    Parameters
    ----------
    lin : LinearModel, control.StateSpace or SampledPlant
        The plant.
    measured : str or sequence of str
        Measured outputs.
    noise : mapping or sequence of float
        Measurement noise standard deviations (per sample, SI), ``{output: sigma}`` or
        in the order of ``measured``.
    disturbances : mapping
        ``{input: sigma}``: standard deviation of each disturbance input held over a
        sample (e.g. ``{"Fw1": 1e6, "Fw2": 1e6}`` [N]).
    Ts : float, optional
        Sample period [s] if ``lin`` is continuous (default 0.1).
    delay : int, optional
        Computation delay (0 to :data:`MAX_DESIGN_DELAY`) if ``lin`` is continuous.

    Returns
    -------
    DiscreteKalman
    """
    dplant = lin if isinstance(lin, SampledPlant) else sample_plant(lin, Ts, delay=delay)
    measured = check_names(measured, dplant.output_names, "measured output")
    sig = measurement_sigmas(noise, measured)
    if not isinstance(disturbances, Mapping):
        raise TypeError(f"disturbances must be a mapping {{input: sigma}}, got {disturbances!r}")
    dist = check_names(list(disturbances), dplant.inputs, "disturbance input")
    sw = np.array([as_float(disturbances[d], f"disturbances[{d!r}]", low=0.0) for d in dist])
    G = dplant.B[:, dplant.input_columns(dist)] * sw[None, :]
    return kalman_gains(dplant.A, G, dplant.C(measured), np.eye(len(dist)), np.diag(sig**2),
                        scale=_state_scale(dplant), states=dplant.states, outputs=measured)


def measurement_sigmas(noise, measured: Sequence[str]) -> np.ndarray:
    """Measurement noise standard deviations in the order of ``measured``.

    Parameters
    ----------
    noise : mapping or sequence of float
        ``{output: sigma}`` covering every measured output, or one sigma per output.
    measured : sequence of str
        Measured outputs.
    """
    if isinstance(noise, Mapping):
        check_names(list(noise), measured, "noise output")
        missing = [m for m in measured if m not in noise]
        if missing:
            raise ValueError(f"noise must give a sigma for every measured output; missing "
                             f"{missing}")
        vals = [noise[m] for m in measured]
    else:
        vals = list(np.atleast_1d(np.asarray(noise, dtype=float)))
        if len(vals) != len(measured):
            raise ValueError(f"noise must have {len(measured)} entries (one per measured "
                             f"output {list(measured)}), got {len(vals)}")
    return np.array([as_float(v, f"noise[{m!r}]", low=0.0, low_open=True)
                     for v, m in zip(vals, measured, strict=True)])
