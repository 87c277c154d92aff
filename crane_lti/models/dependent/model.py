"""The Python face of the dependent model: :class:`DependentModel` and its names.

The crane in the nine dependent coordinates ``q = (x1, y1, th1, x2, y2, th2, x3, y3,
th3)`` with the five constraints ``h1 .. h5`` (their table and the forces are in
:mod:`crane_lti.models.dependent.kernels`). The equations of motion are (1.85) of the
report, ``M(q) qdd + H(q, qd) = S(q) tau + W(q) lambda`` with ``W^T = dh/dq``, so
``W lambda`` is the generalized constraint force. The multipliers therefore mean
(ERRATA item 2):

==============  =====  =========================================================
name            unit   physical meaning
==============  =====  =========================================================
``lambda_x1``   N      horizontal force on the boat that keeps x1 = 0
``lambda_Ax``   N      x-force on the boat at A from the arm (the arm gets minus)
``lambda_Ay``   N      y-force on the boat at A from the arm (the arm gets minus)
``lambda_th``   N m    torque on the rod from the arm in the prismatic guide
``lambda_n``    N      force on the rod from the arm along n(th2), normal to the
                       sliding axis (the arm gets minus)
==============  =====  =========================================================

:class:`DependentModel` evaluates the compiled kernels over batches and gives the
names, consistent initial conditions and the maps to and from ``(y1, th1, th2, s)``.
"""

from __future__ import annotations

import numpy as np

from crane_lti.checks import as_array
from crane_lti.errors import ConvergenceError
from crane_lti.models.dependent.kernels import (
    batch_eval,
    constraints_kernel,
    convective_kernel,
    forces_kernel,
    input_matrix_kernel,
    jacobian_kernel,
    kernel_parameters,
    mass_matrix_kernel,
    potential_kernel,
    project_kernel,
    reduced_accelerations,
    reduced_jacobian_kernel,
    slide_kernel,
    to_reduced_kernel,
)
from crane_lti.models.geometry import COORDS, INPUTS, Kinematics
from crane_lti.params import CraneParams

__all__ = [
    "DEPENDENT_COORDS",
    "CONSTRAINTS",
    "MULTIPLIERS",
    "MULTIPLIER_UNITS",
    "MULTIPLIER_MEANINGS",
    "DependentModel",
]

#: Dependent coordinates, in order.
DEPENDENT_COORDS: tuple[str, ...] = ("x1", "y1", "th1", "x2", "y2", "th2", "x3", "y3", "th3")
#: Constraint names, in order.
CONSTRAINTS: tuple[str, ...] = ("h1", "h2", "h3", "h4", "h5")
#: Multiplier names, in the order of the constraints.
MULTIPLIERS: tuple[str, ...] = ("lambda_x1", "lambda_Ax", "lambda_Ay", "lambda_th", "lambda_n")
#: Multiplier units.
MULTIPLIER_UNITS: tuple[str, ...] = ("N", "N", "N", "N m", "N")
#: One-line physical meaning of each multiplier (sign convention of (1.85)).
MULTIPLIER_MEANINGS: tuple[str, ...] = (
    "horizontal force on the boat keeping x1 = 0",
    "x-force on the boat at joint A from the arm",
    "y-force on the boat at joint A from the arm",
    "torque on the rod from the arm (prismatic guide, h4)",
    "force on the rod from the arm normal to the sliding axis (h5)",
)


class DependentModel:
    """The crane in the nine dependent coordinates with five constraints.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: :class:`CraneParams` defaults).

    Attributes
    ----------
    coords : tuple of str
        ``("x1", "y1", "th1", "x2", "y2", "th2", "x3", "y3", "th3")``.
    states : tuple of str
        ``coords`` followed by ``x1_dot, ...``.
    inputs : tuple of str
        ``("Fw1", "Fw2", "M", "F")``.
    multipliers, multiplier_units : tuple of str
        Names and units of the five Lagrange multipliers, in the order of ``h``.
    reduced_coords : tuple of str
        ``("y1", "th1", "th2", "s")``.

    Notes
    -----
    Array arguments may carry leading batch axes: ``q`` (..., 9), ``qd`` (..., 9),
    ``x`` (..., 18), ``u`` (..., 4). The compiled kernels evaluate one state at a
    time; these wrappers loop over a batch in Python (about 1 us per state). The
    simulator's integrator calls the kernels from compiled code, without Python.

    Examples
    --------
    >>> dm = DependentModel()
    >>> x = dm.from_reduced([0.0, 0.0, 0.3, 20.0], [0.0, 0.0, 0.1, 0.0])
    >>> float(abs(dm.constraints(x[:9])).max()) < 1e-12
    True
    """

    coords: tuple[str, ...] = DEPENDENT_COORDS
    states: tuple[str, ...] = DEPENDENT_COORDS + tuple(c + "_dot" for c in DEPENDENT_COORDS)
    inputs: tuple[str, ...] = INPUTS
    multipliers: tuple[str, ...] = MULTIPLIERS
    multiplier_units: tuple[str, ...] = MULTIPLIER_UNITS
    reduced_coords: tuple[str, ...] = COORDS
    n = 9

    def __init__(self, params: CraneParams | None = None) -> None:
        if params is None:
            params = CraneParams()
        if not isinstance(params, CraneParams):
            raise TypeError(f"params must be a CraneParams, got {type(params).__name__}")
        self.params = params
        self.kin = Kinematics(params)
        self._P = kernel_parameters(params)

    def __repr__(self) -> str:
        return "DependentModel(coords=(x1, y1, th1, x2, y2, th2, x3, y3, th3), 5 constraints)"

    def replace(self, **changes: float) -> DependentModel:
        """The same model with some parameters changed.

        Parameters
        ----------
        **changes : float
            New values by :class:`CraneParams` field name.
        """
        return DependentModel(self.params.replace(**changes))

    @property
    def kernel_params(self) -> np.ndarray:
        """The flat parameter vector of the compiled kernels (a copy)."""
        return self._P.copy()

    # ------------------------------------------------------------------ helpers
    def _map(self, fn, shape_out, *arrays):
        """Apply a per-state kernel over the leading axes of the arrays."""
        lead = np.broadcast_shapes(*[a.shape[:-1] for a in arrays])
        flat = [
            np.ascontiguousarray(np.broadcast_to(a, lead + a.shape[-1:]).reshape(-1, a.shape[-1]))
            for a in arrays
        ]
        out = np.empty((flat[0].shape[0],) + shape_out)
        for k in range(out.shape[0]):
            fn(*[f[k] for f in flat], self._P, out[k])
        return out.reshape(lead + shape_out)

    def _inputs(self, u, lead) -> np.ndarray:
        if u is None:
            return np.zeros(tuple(lead) + (4,))
        return as_array(u, "u", 4, real=True)

    # ------------------------------------------------------------------ terms
    def constraints(self, q) -> np.ndarray:
        """Constraint values h(q), shape (..., 5), in m, m, m, rad, m.

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(constraints_kernel, (5,), as_array(q, "q", 9, real=True))

    def constraint_jacobian(self, q) -> np.ndarray:
        """``W^T(q) = dh/dq``, shape (..., 5, 9).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(jacobian_kernel, (5, 9), as_array(q, "q", 9, real=True))

    def convective(self, q, qd) -> np.ndarray:
        """``w_bar = (dW^T/dt) qd`` (exact), shape (..., 5): ``hdd = W^T qdd + w_bar``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Dependent coordinates and rates.
        """
        q = as_array(q, "q", 9, real=True)
        return self._map(convective_kernel, (5,), q, as_array(qd, "qd", 9, real=True))

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix M(q), shape (..., 9, 9), of (1.22)-(1.27) with the load at P.

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(mass_matrix_kernel, (9, 9), as_array(q, "q", 9, real=True))

    def input_matrix(self, q) -> np.ndarray:
        """Input matrix S(q), shape (..., 9, 4), columns (Fw1, Fw2, M, F).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(input_matrix_kernel, (9, 4), as_array(q, "q", 9, real=True))

    def forces(self, q, qd) -> dict[str, np.ndarray]:
        """The terms of H(q, qd) by origin, each (..., 9), left-hand side.

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Coordinates and rates.

        Returns
        -------
        dict
            ``{"inertial", "gravity", "springs", "dampers"}``; their sum is :meth:`H`.
        """
        q = as_array(q, "q", 9, real=True)
        qd = as_array(qd, "qd", 9, real=True)

        def both(qk, qdk, P, out):
            H = np.empty(9)
            forces_kernel(qk, qdk, P, H, out)

        parts = self._map(both, (4, 9), q, qd)
        names = ("inertial", "gravity", "springs", "dampers")
        return {k: parts[..., i, :] for i, k in enumerate(names)}

    def H(self, q, qd) -> np.ndarray:
        """``H(q, qd)``: inertial + gravity + springs - dissipative forces, (..., 9).

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Dependent coordinates and rates.
        """
        return sum(self.forces(q, qd).values())

    def solve(self, x, u=None, alpha: float = 0.0, beta: float = 0.0):
        """Accelerations and multipliers from the 14 x 14 system (1.104).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        u : array_like, shape (..., 4), optional
            Inputs (Fw1, Fw2, M, F); zero if omitted.
        alpha, beta : float, optional
            Baumgarte parameters (0: the plain acceleration-level constraint).

        Returns
        -------
        qdd : numpy.ndarray, shape (..., 9)
        lam : numpy.ndarray, shape (..., 5)
            Multipliers named by :attr:`multipliers`.
        """
        x = as_array(x, "x", 18, real=True)
        u = self._inputs(u, x.shape[:-1])
        alpha, beta = _check_baumgarte(alpha, beta)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        X = np.ascontiguousarray(np.broadcast_to(x, lead + (18,)).reshape(-1, 18))
        U = np.ascontiguousarray(np.broadcast_to(u, lead + (4,)).reshape(-1, 4))
        qdd, lam, _, _ = batch_eval(
            np.ascontiguousarray(X[:, :9]), np.ascontiguousarray(X[:, 9:]), U, self._P, alpha, beta
        )
        return qdd.reshape(lead + (9,)), lam.reshape(lead + (5,))

    def state_derivative(self, x, u=None, alpha: float = 10.0, beta: float = 1.0) -> np.ndarray:
        """``xdot = (qd, qdd)`` with Baumgarte stabilization, shape (..., 18).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States.
        u : array_like, shape (..., 4), optional
            Inputs; zero if omitted.
        alpha, beta : float, optional
            Baumgarte parameters (defaults 10 and 1).

        Returns
        -------
        numpy.ndarray
        """
        x = as_array(x, "x", 18, real=True)
        qdd, _ = self.solve(x, u, alpha, beta)
        return np.concatenate([np.broadcast_to(x[..., 9:], qdd.shape), qdd], axis=-1)

    def kinetic_energy(self, x) -> np.ndarray:
        """``T = qd^T M qd / 2`` [J], shape (...).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        M = self.mass_matrix(x[..., :9])
        qd = x[..., 9:]
        return 0.5 * np.einsum("...a,...ab,...b->...", qd, M, qd)

    def potential_energy(self, q) -> np.ndarray:
        """Gravity and spring energy [J], shape (...) (sea level, zero-length springs).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        return self._map(potential_kernel, (1,), q)[..., 0]

    def energy(self, x) -> np.ndarray:
        """Total mechanical energy ``T + V`` [J], shape (...).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        return self.kinetic_energy(x) + self.potential_energy(x[..., :9])

    # ------------------------------------------------------------------ maps
    @staticmethod
    def extension(q) -> np.ndarray:
        """Telescope extension ``s = (r_CM3 - r_CM2) . e(th2)`` [m], shape (...).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        flat = np.ascontiguousarray(q.reshape(-1, 9))
        out = np.array([slide_kernel(flat[k])[0] for k in range(flat.shape[0])])
        return out.reshape(q.shape[:-1])

    def to_reduced(self, x) -> np.ndarray:
        """Dependent state (..., 18) -> reduced state ``(y1, th1, th2, s, rates)`` (..., 8).

        ``s = (r_CM3 - r_CM2) . e(th2)`` and ``sdot`` its exact time derivative.

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        return self._map(lambda y, P, out: to_reduced_kernel(y, out), (8,), x)

    def from_reduced(self, q, qd=None) -> np.ndarray:
        """Consistent dependent state from reduced coordinates and rates.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            ``(y1, th1, th2, s)``.
        qd : array_like, shape (..., 4), optional
            Their rates (zero if omitted).

        Returns
        -------
        numpy.ndarray, shape (..., 18)
            ``(q, qd)`` in dependent coordinates, with ``h = 0`` and ``W^T qd = 0``
            to rounding.
        """
        q = as_array(q, "q", 4, real=True)
        qd = np.zeros_like(q) if qd is None else as_array(qd, "qd", 4, real=True)
        q, qd = np.broadcast_arrays(q, qd)
        poses = self.kin.body_poses(q)
        J = self.kin.jacobians(q, ["CM1", "CM2", "CM3"])  # (..., 3, 2, 4)
        vel = np.einsum("...pij,...j->...pi", J, qd)
        rates = np.stack([qd[..., 1], qd[..., 2], qd[..., 2]], axis=-1)
        v = np.concatenate([vel, rates[..., None]], axis=-1).reshape(q.shape[:-1] + (9,))
        return np.concatenate([poses, v], axis=-1)

    def reduced_accelerations(self, q, qd, u=None) -> np.ndarray:
        """Accelerations of the reduced coordinates ``(y1, th1, th2, s)``, compiled.

        The reduced model's :meth:`crane_lti.CraneModel.accelerations` (free telescope)
        computed by the dependent model: the consistent dependent state, the 14 x 14
        system (1.104) without Baumgarte terms, and the second time derivative of
        ``(y1, th1, th2, s)(q)`` (compiled kernel :func:`reduced_accelerations`, about
        1 us per state, plus this wrapper's checks).

        Parameters
        ----------
        q, qd : array_like, shape (..., 4)
            Reduced coordinates ``(y1, th1, th2, s)`` and their rates.
        u : array_like, shape (..., 4), optional
            Inputs (Fw1, Fw2, M, F); zero if omitted.

        Returns
        -------
        numpy.ndarray, shape (..., 4)

        Raises
        ------
        FloatingPointError
            If the system of a state is singular or not finite.
        """
        q = as_array(q, "q", 4, real=True)
        qd = as_array(qd, "qd", 4, real=True)
        u = self._inputs(u, q.shape[:-1])
        lead = np.broadcast_shapes(q.shape[:-1], qd.shape[:-1], u.shape[:-1])
        flat = [np.ascontiguousarray(np.broadcast_to(a, lead + (4,)).reshape(-1, 4),
                                     dtype=float) for a in (q, qd, u)]
        out = np.empty((flat[0].shape[0], 4))
        for k in range(out.shape[0]):
            if not reduced_accelerations(flat[0][k], flat[1][k], flat[2][k], self._P, out[k]):
                raise FloatingPointError(f"the equations of motion of state {k} are singular "
                                         "or not finite")
        return out.reshape(lead + (4,))

    def project(self, x, tol: float = 1e-13, max_iter: int = 20) -> np.ndarray:
        """Project states onto the constraint manifold (positions, then velocities).

        Mass-weighted (the kinetic-energy metric): the nearest consistent state.

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd), possibly inconsistent.
        tol : float, optional
            Position tolerance ``max |h| <= tol``.
        max_iter : int, optional
            Newton iterations allowed.

        Returns
        -------
        numpy.ndarray, shape (..., 18)

        Raises
        ------
        crane_lti.errors.ConvergenceError
            If Newton's method does not reach ``tol`` in ``max_iter`` iterations.
        """

        x = as_array(x, "x", 18, real=True)
        out = np.array(x, dtype=float, copy=True)
        flat = out.reshape(-1, 18)
        for k in range(flat.shape[0]):
            y = np.ascontiguousarray(flat[k])
            if project_kernel(y, self._P, float(tol), int(max_iter)) < 0:
                raise ConvergenceError(
                    f"projection onto h(q) = 0 did not reach |h| <= {tol} in {max_iter} "
                    f"iterations (state {k}); is x near the constraint manifold?"
                )
            flat[k] = y
        return out

    def reduced_jacobian(self, q) -> np.ndarray:
        """Jacobian of ``(y1, th1, th2, s)`` with respect to q, shape (..., 4, 9).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        return self._map(lambda qk, P, out: reduced_jacobian_kernel(qk, out), (4, 9), q)


def _check_baumgarte(alpha, beta) -> tuple[float, float]:
    for name, v in (("alpha", alpha), ("beta", beta)):
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a real number >= 0, got {v!r}") from None
        if not np.isfinite(fv) or fv < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    return float(alpha), float(beta)
