"""Checks of user input shared by all modules: one message format everywhere."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

__all__ = [
    "as_array",
    "as_bool",
    "as_float",
    "as_int",
    "check_names",
    "check_span",
]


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


def check_names(names: Sequence[str] | str, accepted: Sequence[str], what: str) -> list[str]:
    """Return ``names`` as a list, raising if one is not in ``accepted``.

    Parameters
    ----------
    names : str or sequence of str
        Names asked for.
    accepted : sequence of str
        The names that exist.
    what : str
        What the names are (used in the error message, e.g. ``"input"``).

    Returns
    -------
    list of str
        The names, in the order given.

    Raises
    ------
    ValueError
        If a name is unknown; the message lists the accepted names.
    """
    if isinstance(names, str):
        names = [names]
    names = list(names)
    bad = [n for n in names if n not in accepted]
    if bad:
        raise ValueError(
            f"unknown {what} name(s) {bad}; accepted: {', '.join(accepted)}"
        )
    return names


def _range_text(low, high, low_open, high_open) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    return " and ".join(parts) if parts else "finite"


def as_float(
    value,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """A real scalar in a range, or a clear error naming the argument.

    Parameters
    ----------
    value : float
        The input; booleans are rejected (``True`` is not 1 kg).
    name : str
        Its name in error messages.
    low, high : float, optional
        Bounds of the accepted range.
    low_open, high_open : bool, optional
        Exclude the bound itself (``> low`` rather than ``>= low``).
    allow_inf : bool, optional
        Accept ``+inf`` (e.g. "no limit") when ``high`` is None.

    Returns
    -------
    float

    Raises
    ------
    TypeError
        If the value is not a real number (or is a bool).
    ValueError
        If it is NaN, infinite (unless allowed) or outside the range.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    fv = float(value)
    rng = _range_text(low, high, low_open, high_open)
    inf_ok = allow_inf and fv == math.inf and high is None
    if math.isnan(fv) or (math.isinf(fv) and not inf_ok):
        extra = " (inf allowed)" if allow_inf else ""
        raise ValueError(f"{name} must be finite and {rng}{extra}, got {value!r}")
    bad_low = low is not None and (fv <= low if low_open else fv < low)
    bad_high = high is not None and (fv >= high if high_open else fv > high)
    if bad_low or bad_high:
        extra = " (inf allowed)" if allow_inf else ""
        raise ValueError(f"{name} must be {rng}{extra}, got {value!r}")
    return fv


def as_int(value, name: str, *, low: int | None = None, high: int | None = None) -> int:
    """An integer in ``[low, high]``, or a clear error naming the argument.

    Parameters
    ----------
    value : int
        The input; booleans and non-integral floats are rejected.
    name : str
        Its name in error messages.
    low, high : int, optional
        Inclusive bounds.

    Returns
    -------
    int

    Raises
    ------
    TypeError
        If the value is not an integer.
    ValueError
        If it is outside ``[low, high]``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    iv = int(value)
    if (low is not None and iv < low) or (high is not None and iv > high):
        raise ValueError(f"{name} must be {_range_text(low, high, False, False)}, got {value!r}")
    return iv


def as_bool(value, name: str) -> bool:
    """A boolean flag (``True``/``False`` only), or a clear error naming the argument.

    Parameters
    ----------
    value : bool
        The input.
    name : str
        Its name in error messages.

    Returns
    -------
    bool

    Raises
    ------
    TypeError
        If the value is not a bool.
    """
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_span(t_span, name: str = "t_span") -> tuple[float, float]:
    """A time span ``(t0, t1)`` [s], finite with ``t1 > t0``.

    Parameters
    ----------
    t_span : (float, float)
        Start and end time [s].
    name : str, optional
        Its name in error messages.

    Returns
    -------
    (float, float)

    Raises
    ------
    ValueError
        If it is not two finite numbers with ``t1 > t0``.
    """
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (t0, t1) in s, got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ValueError(f"{name} must be finite with t1 > t0, got {t_span!r}")
    return t0, t1
