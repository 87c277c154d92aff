"""The MPC's state estimator: a filter-form (current-estimate) observer with a given gain."""

from __future__ import annotations

import numpy as np

from crane_lti.checks import as_array
from crane_lti.controllers.mpc.shapes import matrix, vector

__all__ = ["FilterEstimator"]


class FilterEstimator:
    """Filter-form (current-estimate) observer with a given gain.

    ``x_pred = A x_filt[k-1] + B (u_applied - u_op)`` (``x_init`` at the first
    sample), ``x_filt = x_pred + L (y - y_op - C x_pred)``; deviations from the
    operating point.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Discrete state matrix.
    B : array_like, shape (n, m)
        Input matrix of the commands.
    C : array_like, shape (ny, n)
        Measurement matrix.
    L : array_like, shape (n, ny)
        Filter gain (e.g. ``P C^T (C P C^T + V)^-1`` of a discrete Kalman filter,
        ``P`` its a-priori covariance).
    y_op : array_like, shape (ny,)
        Measured signals at the operating point (totals).
    u_op : array_like, shape (m,)
        Commands at the operating point (totals).
    x_init : array_like, shape (n,), optional
        Prediction at the first sample (default zero: at the operating point).
    """

    def __init__(self, A, B, C, L, y_op, u_op, x_init=None) -> None:
        self.A = as_array(A, "A", real=True)
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {self.A.shape}")
        self.B = as_array(B, "B", real=True).reshape(n, -1)
        m = self.B.shape[1]
        self.C = as_array(C, "C", real=True).reshape(-1, n)
        ny = self.C.shape[0]
        self.L = matrix(L, "L", (n, ny))
        self.y_op = vector(y_op, "y_op", ny, 0.0)
        self.u_op = vector(u_op, "u_op", m, 0.0)
        self.x_init = vector(x_init, "x_init", n, 0.0)
        self.reset()

    def reset(self) -> None:
        """Back to the first sample (the next step predicts ``x_init``)."""
        self._x = None

    def step(self, y, u_applied) -> np.ndarray:
        """One sample: predict with the applied command, correct with ``y``.

        Parameters
        ----------
        y : array_like, shape (ny,)
            Measured signals (totals).
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals); unused at the first.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The filtered estimate (deviations).
        """
        y = np.asarray(y, dtype=float)
        if self._x is None:
            x_pred = self.x_init.copy()
        else:
            x_pred = self.A @ self._x + self.B @ (np.asarray(u_applied, dtype=float) - self.u_op)
        self._x = x_pred + self.L @ (y - self.y_op - self.C @ x_pred)
        return self._x.copy()

    @property
    def state(self) -> np.ndarray:
        """The current filtered estimate (``x_init`` before the first sample)."""
        return (self.x_init if self._x is None else self._x).copy()
