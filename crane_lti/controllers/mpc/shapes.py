"""Shape checks of the MPC's arrays: a matrix of a given shape, a vector of n entries.

Used by the modules of :mod:`crane_lti.controllers.mpc` only (nothing public).
"""

from __future__ import annotations

import numpy as np

from crane_lti.checks import as_array

__all__: list[str] = []


def matrix(value, name: str, shape: tuple[int, int]) -> np.ndarray:
    """A real matrix of the given shape (a vector is a column when ``shape[1] == 1``).

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        Its name in error messages.
    shape : tuple of int
        The required shape.

    Returns
    -------
    numpy.ndarray
    """
    arr = as_array(value, name, real=True)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def vector(value, name: str, n: int, default: float, allow_inf: bool = False) -> np.ndarray:
    """A real vector of ``n`` entries (a single entry is repeated; None: ``default``).

    Parameters
    ----------
    value : array_like or None
        The input.
    name : str
        Its name in error messages.
    n : int
        The required number of entries.
    default : float
        Every entry when ``value`` is None.
    allow_inf : bool, optional
        Accept +-inf entries (bounds); NaN is never accepted.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    if value is None:
        return np.full(n, default)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape == (1,) and n > 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {arr.shape}")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ValueError(f"{name} must be finite{' or +-inf' if allow_inf else ''}, got {arr}")
    return arr
