"""Checks of user input shared by all modules: one message format everywhere."""

from __future__ import annotations

import numpy as np

__all__ = ["as_array"]


def as_array(value, name: str, last: int | None = None, *, real: bool = False) -> np.ndarray:
    """Convert to a numeric array, checking finiteness and the length of the last axis.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        Its name in error messages.
    last : int, optional
        Required length of the last axis.
    real : bool, optional
        Convert to float (default: float or complex arrays pass unchanged, which the
        complex-step derivatives rely on).

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    TypeError
        If the value is not numeric.
    ValueError
        If the shape is wrong or a value is NaN or infinite.
    """
    arr = np.asarray(value)
    numeric = np.issubdtype(arr.dtype, np.floating) or np.issubdtype(
        arr.dtype, np.complexfloating
    )
    if real or not numeric:
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be numeric, got {value!r}") from None
    if last is not None and (arr.ndim == 0 or arr.shape[-1] != last):
        raise ValueError(f"{name} must have shape (..., {last}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return arr
