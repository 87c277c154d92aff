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
    """Jacobian ``df/dx`` at ``x`` by the complex step, in one batched call of ``f``.

    Parameters
    ----------
    f : callable
        Maps a batch ``(k, n)`` of (complex) points to ``(k, m)`` values; must be
        analytic (no ``abs``, comparisons or ``real`` inside).
    x : array_like, shape (n,)
        The point.

    Returns
    -------
    numpy.ndarray, shape (m, n)
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = x[None, :] + 1j * _H * np.eye(n)
    return (np.asarray(f(X)).imag / _H).T
