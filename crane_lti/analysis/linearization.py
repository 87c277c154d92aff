"""Linearization of the reduced model into second-order and state-space form.

At an operating point ``(q0, qd0, u0)`` the equation residual
``r(q, qd, qdd, u) = M(q) qdd + H(q, qd) - S(q) u`` is differentiated exactly (complex
step) to give

.. math::

    M_l\\, \\delta\\ddot q + D_l\\, \\delta\\dot q + K_l\\, \\delta q = S_l\\, \\delta u,
    \\quad M_l = \\partial r/\\partial \\ddot q,\\; D_l = \\partial r/\\partial \\dot q,\\;
    K_l = \\partial r/\\partial q,\\; S_l = -\\partial r/\\partial u,

and the state-space model ``dx = A dx + B du`` with ``x = (q, qd)``. Off equilibrium
(only with ``affine=True``) the drift ``f(x0, u0)`` is returned as well, and
:math:`K_l` contains the ``dM/dq qdd0`` terms.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from crane_lti.analysis.derivatives import complex_step_jacobian
from crane_lti.checks import as_array, as_bool, as_float, check_names
from crane_lti.errors import NotAnEquilibriumError
from crane_lti.models.nonlinear import SecondOrderSystem

__all__ = ["LinearModel", "LinearPlant", "linearize", "equilibrium_residual", "RTOL_MAX"]

#: Largest relative static residual that may be called an equilibrium (1 %): a looser
#: test would accept points where the static forces do not balance at all.
RTOL_MAX = 1e-2


def equilibrium_residual(model: SecondOrderSystem, q, u=None) -> tuple[float, float]:
    """Static residual ``|dV/dq - S(q) u|`` at ``q`` and the scale it is judged by.

    Parameters
    ----------
    model : CraneModel
        The model.
    q : array_like, shape (n,)
        Coordinates.
    u : array_like, shape (4,), optional
        Inputs (zero if omitted).

    Returns
    -------
    residual : float
        Euclidean norm of the generalized static force [N, N m].
    scale : float
        Norm of the largest single contribution (gravity, springs, inputs), so that
        ``residual / scale`` is a relative residual.
    """
    q = as_array(q, "q", model.n, real=True)
    u = as_array(np.zeros(4) if u is None else u, "u", len(model.inputs), real=True)
    zero = np.zeros_like(q)
    terms = model.forces(q, zero)
    Su = model.input_matrix(q) @ u
    r = terms["gravity"] + terms["springs"] - Su
    scale = max(
        np.linalg.norm(terms["gravity"]), np.linalg.norm(terms["springs"]), np.linalg.norm(Su)
    )
    return float(np.linalg.norm(r)), float(scale)


@dataclass(frozen=True, eq=False)
class LinearModel:
    """A linearization ``M dqdd + D dqd + K dq = S du`` with names.

    Attributes
    ----------
    M, D, K : numpy.ndarray, shape (n, n)
        Mass, damping and stiffness matrices.
    S : numpy.ndarray, shape (n, 4)
        Input matrix, columns ``inputs``.
    coords : tuple of str
        Coordinate names.
    inputs : tuple of str
        Input names ``("Fw1", "Fw2", "M", "F")``.
    q0, qd0, u0 : numpy.ndarray
        The operating point.
    drift : numpy.ndarray, shape (2n,)
        ``f(x0, u0)``: zero at an equilibrium, the affine term otherwise.
    residual : float
        Static residual at the operating point (see :func:`equilibrium_residual`).
    model : SecondOrderSystem
        The model it came from (a :class:`CraneModel` or a :class:`LinearPlant`).
    """

    M: np.ndarray
    D: np.ndarray
    K: np.ndarray
    S: np.ndarray
    coords: tuple[str, ...]
    inputs: tuple[str, ...]
    q0: np.ndarray
    qd0: np.ndarray
    u0: np.ndarray
    drift: np.ndarray
    residual: float
    model: SecondOrderSystem = field(repr=False)

    @property
    def n(self) -> int:
        """Number of coordinates."""
        return len(self.coords)

    @property
    def states(self) -> tuple[str, ...]:
        """State names: coordinates, then their rates ``<name>_dot``."""
        return self.coords + tuple(c + "_dot" for c in self.coords)

    @property
    def A(self) -> np.ndarray:
        """State matrix (2n, 2n) of ``x = (q, qd)``."""
        n = self.n
        Minv_K = np.linalg.solve(self.M, self.K)
        Minv_D = np.linalg.solve(self.M, self.D)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])

    @property
    def B(self) -> np.ndarray:
        """Input matrix (2n, 4) for all inputs ``Fw1, Fw2, M, F``."""
        return np.vstack([np.zeros((self.n, 4)), np.linalg.solve(self.M, self.S)])

    def plant(self) -> LinearPlant:
        """This linear model as a plant in absolute coordinates (see :class:`LinearPlant`)."""
        return LinearPlant(self)

    def x0(self) -> np.ndarray:
        """The operating state ``(q0, qd0)``."""
        return np.concatenate([self.q0, self.qd0])

    def output_matrix(self, outputs: Sequence[str] | str) -> np.ndarray:
        """Linearized output map ``dy = C dx`` for named outputs (exact).

        Parameters
        ----------
        outputs : str or sequence of str
            Output names of :meth:`CraneModel.output_names` (states and point
            coordinates such as ``xP``, ``yP``).

        Returns
        -------
        numpy.ndarray, shape (n_out, 2n)
        """
        outputs = check_names(outputs, self.model.output_names(), "output")
        return complex_step_jacobian(lambda X: self.model.outputs(X, outputs), self.x0())

    def ss(
        self,
        inputs: Sequence[str] | str | None = None,
        outputs: Sequence[str] | str | None = None,
        name: str = "crane_lin",
    ):
        """A :class:`control.StateSpace` in deviation variables, with signal names.

        Off equilibrium (``affine=True``) the state space holds ``A`` and ``B`` only:
        the drift :attr:`drift` is not part of a ``StateSpace`` (as in
        ``control.linearize``); :meth:`plant` keeps it.

        Parameters
        ----------
        inputs : str or sequence of str, optional
            Inputs to keep (default: all four).
        outputs : str or sequence of str, optional
            Outputs (default: the full state). States, and point coordinates such as
            ``xP``, ``yP`` (linearized).
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
        """

        inputs = check_names(self.inputs if inputs is None else inputs, self.inputs, "input")
        outputs = list(self.states) if outputs is None else outputs
        outputs = check_names(outputs, self.model.output_names(), "output")
        cols = [self.inputs.index(i) for i in inputs]
        C = self.output_matrix(outputs)
        return control.ss(
            self.A,
            self.B[:, cols],
            C,
            np.zeros((len(outputs), len(cols))),
            states=list(self.states),
            inputs=inputs,
            outputs=outputs,
            name=name,
        )


class LinearPlant(SecondOrderSystem):
    """A linear model as a plant in absolute coordinates and inputs.

    ``M (qdd - qdd0) + D (qd - qd0) + K (q - q0) = S (u - u0)``, with ``qdd0`` the
    drift's accelerations (zero at an equilibrium): the same interface as
    :class:`~crane_lti.models.nonlinear.CraneModel` (mass matrix, forces, input matrix,
    accelerations, state derivative, ``to_iosys``), so one simulation or analysis call
    serves the linear model and the nonlinear plant, and linearizing it returns the
    linear model unchanged.

    Parameters
    ----------
    linear : LinearModel
        The linearization.
    """

    def __init__(self, linear: LinearModel) -> None:
        self.linear = linear
        self.coords = linear.coords
        self.inputs = linear.inputs
        self.states = linear.states
        self.n = linear.n
        self.params = getattr(linear.model, "params", None)

    def __repr__(self) -> str:
        return f"LinearPlant(coords={self.coords}, q0={self.linear.q0})"

    def full_coordinates(self, q) -> np.ndarray:
        """Coordinates completed to (y1, th1, th2, s), as in the model linearized.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        return self.linear.model.full_coordinates(q)

    def mass_matrix(self, q) -> np.ndarray:
        """Constant mass matrix, broadcast to the batch of ``q``.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates (only their batch shape is used).
        """
        q = np.asarray(q)
        return np.broadcast_to(self.linear.M, q.shape[:-1] + (self.n, self.n))

    def forces(self, q, qd) -> dict[str, np.ndarray]:
        """``springs = K (q - q0) + S u0 - M qdd0``, ``dampers = D (qd - qd0)``.

        No inertial and gravity terms (zero arrays).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        """
        lin = self.linear
        q = np.asarray(q)
        qd = np.asarray(qd)
        qdd0 = lin.drift[self.n :]
        springs = (q - lin.q0) @ lin.K.T + lin.S @ lin.u0 - lin.M @ qdd0
        zero = np.zeros(np.broadcast_shapes(q.shape, qd.shape), dtype=np.result_type(q, qd))
        return {
            "inertial": zero,
            "gravity": zero,
            "springs": springs + zero,
            "dampers": (qd - lin.qd0) @ lin.D.T + zero,
        }

    def input_matrix(self, q) -> np.ndarray:
        """Constant input matrix, broadcast to the batch of ``q``.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates (only their batch shape is used).
        """
        q = np.asarray(q)
        return np.broadcast_to(self.linear.S, q.shape[:-1] + self.linear.S.shape)


def _operating_point(model: SecondOrderSystem, operating_point, u0):
    """Accept an Equilibrium-like object, q (n,) or x (2n,)."""
    if hasattr(operating_point, "q"):
        q0 = np.asarray(operating_point.q, dtype=float)
        qd0 = np.zeros_like(q0)
        if u0 is None:
            u0 = getattr(operating_point, "u", None)
    else:
        x = np.asarray(operating_point, dtype=float)
        if x.shape == (model.n,):
            q0, qd0 = x, np.zeros(model.n)
        elif x.shape == (2 * model.n,):
            q0, qd0 = x[: model.n], x[model.n :]
        else:
            raise ValueError(
                f"operating_point must be q of shape ({model.n},) or x of shape "
                f"({2 * model.n},) for coordinates {model.coords}, got shape {x.shape}"
            )
    u0 = np.zeros(4) if u0 is None else np.asarray(u0, dtype=float)
    if u0.shape != (4,):
        raise ValueError(f"u0 must have shape (4,) for inputs {model.inputs}, got {u0.shape}")
    for name, v in (("operating_point", np.concatenate([q0, qd0])), ("u0", u0)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} contains non-finite values: {v}")
    return q0, qd0, u0


def linearize(
    model: SecondOrderSystem,
    operating_point,
    u0=None,
    *,
    affine: bool = False,
    rtol: float = 1e-8,
) -> LinearModel:
    """Linearize the model at an operating point, with exact derivatives.

    Parameters
    ----------
    model : CraneModel or LinearPlant
        The model.
    operating_point : Equilibrium or array_like
        An :class:`~crane_lti.analysis.equilibria.Equilibrium` (its ``q`` and ``u``), the
        coordinates ``q0`` (rates zero) or a state ``x0 = (q0, qd0)``.
    u0 : array_like, shape (4,), optional
        Inputs at the operating point (default: the equilibrium's, else zero).
    affine : bool, optional
        If False (default) the point must be an equilibrium: zero rates and a
        relative static residual below ``rtol``; otherwise
        :class:`~crane_lti.errors.NotAnEquilibriumError` is raised. If True, any point
        is accepted and :attr:`LinearModel.drift` holds the affine term.
    rtol : float, optional
        Relative residual accepted as an equilibrium, in (0, 1e-2] (:data:`RTOL_MAX`):
        the static residual over the largest static force (gravity, springs, inputs).

    Returns
    -------
    LinearModel

    Raises
    ------
    NotAnEquilibriumError
        If ``affine`` is False and the point is not an equilibrium.
    ValueError
        If ``rtol`` is out of range (or malformed operating point or inputs).

    Examples
    --------
    >>> from crane_lti import CraneModel, linearize
    >>> model = CraneModel(lock_s=20.0)
    >>> lin = linearize(model, [0.0, 0.0, 1.5707963267948966])
    >>> lin.K.shape
    (3, 3)
    """
    if not isinstance(model, SecondOrderSystem):
        raise TypeError(f"model must be a CraneModel or LinearPlant, got {type(model).__name__}")
    affine = as_bool(affine, "affine")
    rtol = as_float(rtol, "rtol", low=0.0, low_open=True, high=RTOL_MAX)
    q0, qd0, u0 = _operating_point(model, operating_point, u0)
    res, scale = equilibrium_residual(model, q0, u0)
    qdd0 = model.accelerations(q0, qd0, u0)
    if not affine:
        if np.any(qd0 != 0):
            raise NotAnEquilibriumError(
                f"operating point has nonzero rates {qd0}; pass affine=True to linearize "
                "along a trajectory"
            )
        if res > rtol * max(scale, 1.0):
            raise NotAnEquilibriumError(
                f"operating point q0={q0} is not an equilibrium for u0={u0}: static "
                f"residual {res:.3e} (relative {res / max(scale, 1.0):.3e} > rtol={rtol:g}); "
                "pass affine=True to get the affine term"
            )
    n = model.n
    z0 = np.concatenate([q0, qd0, qdd0, u0])

    def r(Z):
        return model.residual(Z[:, :n], Z[:, n : 2 * n], Z[:, 2 * n : 3 * n], Z[:, 3 * n :])

    Jr = complex_step_jacobian(r, z0)
    K = Jr[:, :n]
    D = Jr[:, n : 2 * n]
    M = Jr[:, 2 * n : 3 * n]
    S = -Jr[:, 3 * n :]
    drift = np.concatenate([qd0, qdd0]) if affine else np.zeros(2 * n)
    return LinearModel(
        M=M,
        D=D,
        K=K,
        S=S,
        coords=model.coords,
        inputs=model.inputs,
        q0=q0,
        qd0=qd0,
        u0=u0,
        drift=drift,
        residual=res,
        model=model,
    )
