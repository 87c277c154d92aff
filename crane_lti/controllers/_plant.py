"""Shared machinery of the controller modules: the plant view, scaling, checks.

Every synthesis routine accepts a :class:`~crane_lti.analysis.linearization.LinearModel` or a
named :class:`control.StateSpace` and sees it through :class:`Plant`: the state
matrix, the input matrix of *all* inputs, named states, inputs and outputs, and the
operating point. Synthesis runs on a *scaled* model (states divided by their
maximum deviation, inputs by their maximum value, see :data:`MAX_DEVIATION`): the
crane's matrices span 1e-10 .. 1e1 in SI units, so the Riccati and SDP solvers are
given numbers of order one and the results are scaled back. Scaling is a similarity
transform: eigenvalues, gains in SI units and Riccati solutions are unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import check_names

__all__ = ["LAG_SUFFIX", "MAX_DEVIATION", "Plant", "WAVE_FORCES", "as_plant", "lagged_plant"]

#: Inputs that are disturbances (wave forces at H1, H2), never actuators of a design.
WAVE_FORCES: tuple[str, ...] = ("Fw1", "Fw2")

#: Default maximum deviations (SI units) used by Bryson's rule and for scaling:
#: coordinates and their rates (per second), inputs, and point coordinates
#: (``x<point>``, ``y<point>``: 0.5 m). Signals not listed (e.g. the states of a
#: generic :class:`control.StateSpace`) get 1.
MAX_DEVIATION: dict[str, float] = {
    "y1": 0.5,  # m: heave
    "th1": 0.02,  # rad (1.1 deg): pitch
    "th2": 0.05,  # rad (2.9 deg): luffing angle
    "s": 0.5,  # m: telescope extension
    "y1_dot": 0.5,  # m/s
    "th1_dot": 0.02,  # rad/s
    "th2_dot": 0.05,  # rad/s
    "s_dot": 0.5,  # m/s
    "Fw1": 1.0e6,  # N: wave force at H1
    "Fw2": 1.0e6,  # N: wave force at H2
    "M": 2.0e7,  # N m: luffing motor torque
    "F": 1.0e6,  # N: telescope actuator force
}
POINT_DEVIATION = 0.5  # m, for outputs x<point>, y<point>
#: Suffix of an actuator-lag state: ``M_act`` is the torque the motor applies.
LAG_SUFFIX = "_act"


def max_deviation(name: str, overrides: Mapping[str, float] | None = None) -> float:
    """Maximum deviation of a signal: ``overrides``, then :data:`MAX_DEVIATION`, then 1.

    Parameters
    ----------
    name : str
        Signal name.
    overrides : mapping, optional
        ``{name: value}`` taking precedence over the defaults.
    """
    if overrides is not None and name in overrides:
        value = float(overrides[name])
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"max deviation of {name!r} must be finite and > 0, got {value!r}")
        return value
    if name in MAX_DEVIATION:
        return MAX_DEVIATION[name]
    if len(name) > 1 and name[0] in "xy" and name[1:].isalnum() and name[1].isupper():
        return POINT_DEVIATION
    return 1.0


def check_deviations(overrides: Mapping[str, float] | None, accepted: Sequence[str], what: str):
    """Validate a ``{name: max deviation}`` mapping (known names, finite, > 0).

    Parameters
    ----------
    overrides : mapping or None
        The mapping given by the user.
    accepted : sequence of str
        Names that may appear.
    what : str
        Argument name, used in error messages.
    """
    if overrides is None:
        return {}
    if not isinstance(overrides, Mapping):
        raise TypeError(f"{what} must be a mapping {{name: max deviation}}, got {overrides!r}")
    check_names(list(overrides), accepted, f"{what}")
    for k in overrides:
        max_deviation(k, overrides)
    return dict(overrides)


@dataclass(frozen=True, eq=False)
class Plant:
    """A linear plant ``dx = A x + B u``, ``y = C x + D u`` seen by name.

    Attributes
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix.
    B : numpy.ndarray, shape (n, m)
        Input matrix of all inputs.
    states, inputs : tuple of str
        Names.
    output_names : tuple of str
        Outputs that :meth:`C` and :meth:`D` accept (functions of the source's states;
        the actuator-lag states of :func:`lagged_plant` come after them).
    x0 : numpy.ndarray, shape (n,)
        Operating state (zero for a StateSpace).
    u0 : numpy.ndarray, shape (m,)
        Operating inputs (zero for a StateSpace).
    source : LinearModel or control.StateSpace
        What it was built from.
    """

    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    output_names: tuple[str, ...]
    x0: np.ndarray
    u0: np.ndarray
    source: object

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    def input_columns(self, names: Sequence[str] | str, what: str = "input") -> list[int]:
        """Column indices of named inputs (unknown names raise).

        Parameters
        ----------
        names : str or sequence of str
            Input names.
        what : str, optional
            What they are, for error messages.
        """
        names = check_names(names, self.inputs, what)
        if len(set(names)) != len(names):
            raise ValueError(f"{what} names must be distinct, got {names}")
        return [self.inputs.index(i) for i in names]

    def C(self, outputs: Sequence[str] | str) -> np.ndarray:
        """Output matrix of named outputs, (p, n).

        Parameters
        ----------
        outputs : str or sequence of str
            Output names.
        """
        outputs = check_names(outputs, self.output_names, "output")
        if isinstance(self.source, LinearModel):
            C = self.source.output_matrix(outputs)
        else:
            rows = [self.source.output_labels.index(o) for o in outputs]
            C = np.asarray(self.source.C, dtype=float)[rows, :]
        # states added to the source's (actuator lags) do not reach the outputs directly
        return np.hstack([C, np.zeros((C.shape[0], self.n - C.shape[1]))])

    def D(self, outputs: Sequence[str] | str) -> np.ndarray:
        """Feedthrough of named outputs from all inputs, (p, m).

        Parameters
        ----------
        outputs : str or sequence of str
            Output names.
        """
        outputs = check_names(outputs, self.output_names, "output")
        if isinstance(self.source, LinearModel):
            return np.zeros((len(outputs), len(self.inputs)))
        rows = [self.source.output_labels.index(o) for o in outputs]
        return np.asarray(self.source.D, dtype=float)[rows, :]

    def ss(self, inputs: Sequence[str], outputs: Sequence[str], name: str = "plant"):
        """The plant as a named :class:`control.StateSpace` for chosen signals.

        Parameters
        ----------
        inputs, outputs : sequence of str
            Signal names.
        name : str, optional
            System name.
        """

        inputs = check_names(inputs, self.inputs, "input")
        cols = self.input_columns(inputs)
        outputs = check_names(outputs, self.output_names, "output")
        return control.ss(
            self.A, self.B[:, cols], self.C(outputs), self.D(outputs)[:, cols],
            states=list(self.states), inputs=list(inputs), outputs=list(outputs), name=name,
        )

    def state_scale(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """Maximum deviations of the states (scaling and Bryson's rule).

        Parameters
        ----------
        overrides : mapping, optional
            ``{state: value}`` replacing :data:`MAX_DEVIATION`.
        """
        return np.array([max_deviation(s, overrides) for s in self.states])

    def input_scale(self, names: Sequence[str], overrides: Mapping[str, float] | None = None):
        """Maximum values of named inputs.

        Parameters
        ----------
        names : sequence of str
            Input names.
        overrides : mapping, optional
            ``{input: value}`` replacing :data:`MAX_DEVIATION`.
        """
        return np.array([max_deviation(s, overrides) for s in names])


def as_plant(lin) -> Plant:
    """View a :class:`LinearModel` or a named :class:`control.StateSpace` as a Plant.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear model: a LinearModel at an equilibrium (zero drift), or a
        continuous-time StateSpace (its signal names are used).

    Returns
    -------
    Plant

    Raises
    ------
    ValueError
        A discrete-time StateSpace, or a LinearModel with a nonzero drift.
    TypeError
        Anything else.
    """

    if isinstance(lin, Plant):
        return lin
    if isinstance(lin, LinearModel):
        if np.any(lin.drift != 0):
            raise ValueError(
                "the LinearModel has a nonzero drift f(x0, u0) (an affine linearization off "
                "equilibrium); controllers are designed at an equilibrium: linearize at one "
                "(e.g. from find_equilibria or trim)"
            )
        return Plant(
            A=lin.A, B=lin.B, states=lin.states, inputs=lin.inputs,
            output_names=tuple(lin.model.output_names()), x0=lin.x0(), u0=np.asarray(lin.u0),
            source=lin,
        )
    if isinstance(lin, control.StateSpace):
        if not control.isctime(lin):
            raise ValueError(f"the StateSpace must be continuous-time, got dt={lin.dt!r}")
        A = np.asarray(lin.A, dtype=float)
        return Plant(
            A=A, B=np.asarray(lin.B, dtype=float), states=tuple(lin.state_labels),
            inputs=tuple(lin.input_labels), output_names=tuple(lin.output_labels),
            x0=np.zeros(A.shape[0]), u0=np.zeros(lin.ninputs), source=lin,
        )
    raise TypeError(
        f"expected a LinearModel or a control.StateSpace, got {type(lin).__name__}"
    )


def lagged_plant(lin, time_constants: Mapping[str, float]) -> Plant:
    """The plant behind first-order actuator lags ``tau du_act/dt = du - du_act``.

    Each lagged input ``u`` gets a state ``u_act`` (:data:`LAG_SUFFIX`: the torque or
    force the actuator applies) after the plant's states; the input ``u`` drives that
    state (column ``1/tau``) and the state drives the plant through ``u``'s former column.
    A time constant of 0 leaves the input direct. The outputs do not see the lag states
    (:meth:`Plant.C` pads them with zeros); at the operating point ``u_act = u0``.

    Parameters
    ----------
    lin : LinearModel, control.StateSpace or Plant
        The plant without lags.
    time_constants : mapping
        ``{input: tau}`` in s, >= 0 and finite (inputs not named are direct).

    Returns
    -------
    Plant
        ``source`` is that of ``lin`` (its outputs and operating point).

    Examples
    --------
    >>> import crane_lti as cl
    >>> m = cl.CraneModel()
    >>> lin = cl.linearize(m, cl.trim(m, fixed={"th2": 0.3, "s": 22.0}))
    >>> lagged_plant(lin, {"M": 0.05, "F": 0.05}).states[-2:]
    ('M_act', 'F_act')
    """
    plant = as_plant(lin)
    if not isinstance(time_constants, Mapping):
        raise TypeError(f"time_constants must be a mapping {{input: tau in s}}, got "
                        f"{time_constants!r}")
    names = check_names(list(time_constants), plant.inputs, "time_constants input")
    taus = {}
    for k in names:
        v = time_constants[k]
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer) \
                or not (np.isfinite(v) and v >= 0):
            raise ValueError(f"time_constants[{k!r}] must be a finite time >= 0 s, got {v!r}")
        if v > 0:
            taus[k] = float(v)
    if not taus:
        return plant
    cols = plant.input_columns(list(taus))
    n, nl = plant.n, len(cols)
    tau = np.array(list(taus.values()))
    A = np.zeros((n + nl, n + nl))
    A[:n, :n] = plant.A
    A[:n, n:] = plant.B[:, cols]
    A[n:, n:] = np.diag(-1.0 / tau)
    B = np.vstack([plant.B, np.zeros((nl, plant.B.shape[1]))])
    B[:n, cols] = 0.0
    B[n + np.arange(nl), cols] = 1.0 / tau
    return Plant(A=A, B=B, states=tuple(plant.states) + tuple(k + LAG_SUFFIX for k in taus),
                 inputs=plant.inputs, output_names=plant.output_names,
                 x0=np.concatenate([plant.x0, plant.u0[cols]]), u0=plant.u0,
                 source=plant.source)


def weight(W, n: int, name: str, definite: bool, labels: Sequence[str] = ()) -> np.ndarray:
    """Validate a weight or covariance matrix: shape, finite, symmetric, PSD or PD.

    Parameters
    ----------
    W : array_like
        Matrix (n, n), or a vector of n diagonal entries, or a scalar if n == 1.
    n : int
        Expected size.
    name : str
        Argument name, used in every error message.
    definite : bool
        Require positive definite (else positive semidefinite).
    labels : sequence of str, optional
        Signal names of the rows, for the messages.

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Raises
    ------
    ValueError
        Wrong shape, non-finite, asymmetric, or not (semi)definite.
    """
    try:
        W = np.asarray(W, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a numeric matrix, got {W!r}") from None
    if W.ndim == 0 and n == 1:
        W = W.reshape(1, 1)
    elif W.ndim == 1 and W.shape == (n,):
        W = np.diag(W)
    what = f" for {list(labels)}" if labels else ""
    if W.shape != (n, n):
        raise ValueError(f"{name} must have shape ({n}, {n}){what} (or ({n},) diagonal), "
                         f"got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ValueError(f"{name} contains non-finite values")
    scale = max(float(np.max(np.abs(W))), np.finfo(float).tiny)
    if np.max(np.abs(W - W.T)) > 1e-10 * scale:
        raise ValueError(f"{name} must be symmetric; max |{name} - {name}^T| = "
                         f"{np.max(np.abs(W - W.T)):.3e}")
    W = 0.5 * (W + W.T)
    # judge definiteness on the diagonally scaled matrix (entries may span decades)
    d = np.sqrt(np.abs(np.diag(W)))
    d = np.where(d > 0, d, 1.0)
    lam = np.linalg.eigvalsh(W / np.outer(d, d))
    tol = 1e-12 * max(1.0, float(np.max(np.abs(lam))))
    if definite and not lam.min() > tol:
        raise ValueError(f"{name} must be symmetric positive definite; smallest eigenvalue "
                         f"(diagonally scaled) is {lam.min():.3e}")
    if not definite and lam.min() < -tol:
        raise ValueError(f"{name} must be symmetric positive semidefinite; smallest eigenvalue "
                         f"(diagonally scaled) is {lam.min():.3e}")
    return W


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Eigenvalues of A that fail the PBH test ``rank [A - lambda I, B] = n``.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix (scaled).
    B : numpy.ndarray, shape (n, m)
        Input matrix (scaled).
    rtol : float, optional
        Relative singular value below which the rank drops.
    """
    n = A.shape[0]
    eigs = np.linalg.eigvals(A)
    scale = max(np.linalg.norm(np.hstack([A, B]), 2), 1e-300)
    bad = []
    for lam in eigs:
        sv = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        if sv[-1] < rtol * scale:
            bad.append(lam)
    return np.array(bad, dtype=complex)


def matrix_rank(X: np.ndarray, rtol: float = 1e-9) -> int:
    """Rank with a relative singular-value tolerance.

    Parameters
    ----------
    X : numpy.ndarray
        Matrix.
    rtol : float, optional
        Relative tolerance.
    """
    sv = np.linalg.svd(X, compute_uv=False)
    return int(np.sum(sv > rtol * max(sv[0], 1e-300))) if sv.size else 0


def fmt_eigs(eigs) -> str:
    """Short text of a few eigenvalues.

    Parameters
    ----------
    eigs : array_like
        Eigenvalues.
    """
    return "[" + ", ".join(f"{complex(e):.4g}" for e in np.asarray(eigs)[:6]) + "]"


def sort_eigs(eigs) -> np.ndarray:
    """Eigenvalues sorted by real part descending, then imaginary part.

    Parameters
    ----------
    eigs : array_like
        Eigenvalues.
    """
    eigs = np.asarray(eigs, dtype=complex)
    return eigs[np.lexsort((eigs.imag, -eigs.real))]


def active_inputs(plant: Plant, inputs, default: Sequence[str]) -> list[str]:
    """Resolve the actuated inputs; inputs with a zero column of B are rejected.

    The wave forces :data:`WAVE_FORCES` (``Fw1``, ``Fw2``) are never actuators: asking
    for one raises. With ``inputs=None`` the defaults that act on the plant are used (those with a
    zero column, such as F with the telescope locked, are dropped silently); an input
    asked for explicitly that has no effect raises.

    Parameters
    ----------
    plant : Plant
        The plant.
    inputs : str, sequence of str or None
        Inputs asked for.
    default : sequence of str
        Defaults (those among them that exist).
    """
    explicit = inputs is not None
    if explicit:
        names = check_names(inputs, plant.inputs, "input")
        waves = [i for i in names if i in WAVE_FORCES]
        if waves:
            raise ValueError(
                f"inputs: {waves} are wave forces (disturbances), not actuators; "
                f"choose among {[i for i in plant.inputs if i not in WAVE_FORCES]}"
            )
    else:
        names = [i for i in default if i in plant.inputs] or list(plant.inputs)
    plant.input_columns(names)
    Tx = plant.state_scale()
    norms = {i: np.linalg.norm(plant.B[:, plant.inputs.index(i)] / Tx) * max_deviation(i)
             for i in names}
    top = max(norms.values()) if norms else 0.0
    dead = [i for i in names if not norms[i] > 1e-12 * top]
    if explicit and dead:
        raise ValueError(
            f"input(s) {dead} have no effect on the states (zero column of B; e.g. F "
            f"with the telescope locked); choose among "
            f"{[i for i in plant.inputs if i not in dead]}"
        )
    names = [i for i in names if i not in dead]
    if not names:
        raise ValueError(f"no input acts on the plant among {inputs or default}")
    return names
