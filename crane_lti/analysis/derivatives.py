"""Exact first derivatives by the complex step.

For an analytic function ``f``, ``f'(x) = Im f(x + i h) / h + O(h^2)`` with no
subtractive cancellation, so ``h = 1e-30`` gives derivatives exact to rounding.
All model functions of crane_lti accept complex arrays and batches, so a whole
Jacobian is one batched call.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["complex_step_jacobian"]

_H = 1e-30


def complex_step_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """Jacobian ``df/dx`` at ``x`` (or at each of a batch of points), in one call of ``f``.

    Parameters
    ----------
    f : callable
        Maps a batch ``(k, n)`` of (complex) points to ``(k, m)`` values; must be
        analytic (no ``abs``, comparisons or ``real`` inside).
    x : array_like, shape (n,) or (b, n)
        The point, or a batch of points.

    Returns
    -------
    numpy.ndarray, shape (m, n), or (b, m, n) for a batch
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    X = x[..., None, :] + 1j * _H * np.eye(n)  # (..., n perturbations, n)
    F = np.asarray(f(X.reshape(-1, n))).imag / _H  # (... * n, m)
    F = F.reshape(x.shape[:-1] + (n, -1))
    return np.swapaxes(F, -1, -2)
