"""Actuators of the sampled-data loop: saturation, rate limits, first-order lag, stroke.

At sample k the controller's total command ``u_c`` (trim included) goes through

1. **saturation** on the total: ``|u| <= limit`` (defaults ``|M| <= 2e8 N m``,
   ``|F| <= 3e7 N``);
2. **rate limit** (optional): ``|u_k - u_{k-1}| <= rate * Ts`` against the previous applied
   command. Saturating first keeps the result inside the limits.

The result is the **applied** command ``u_k``: held over the sample and fed back to the
controller (its estimator then sees saturation, not the lag). An optional **first-order
lag** per actuator, ``tau du_a/dt = u_k - u_a``, is what reaches the plant. Over a sample
with the held ``u_k`` its exact solution is::

    u_a(t) = u_k + (u_a(t_k) - u_k) exp(-(t - t_k) / tau)

(:meth:`Actuators.lag_output`; :meth:`Actuators.lag_step` is the update to the next
sample). A loop may instead fold the lag into the plant as extra states with that
differential equation. ``tau = 0`` means no lag.

**Stroke** limits of the rod (``s`` range and ``|ds/dt|``) are not enforced by the
actuator: :func:`stroke_report` says whether and when a trajectory hit them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_array, as_float

__all__ = [
    "DEFAULT_LIMITS",
    "Actuators",
    "StrokeReport",
    "stroke_report",
]

#: Default limits on the total commands: |M| [N m], |F| [N].
DEFAULT_LIMITS: dict[str, float] = {"M": 2e8, "F": 3e7}


def _vector(value, n: int, name: str, default: float, inf_ok: bool) -> np.ndarray:
    if value is None:
        arr = np.full(n, default)
    else:
        raw = np.asarray(value)
        if raw.dtype == bool or not np.issubdtype(raw.dtype, np.number):
            raise TypeError(f"{name} must be real numbers, got {value!r}")
        arr = raw.astype(float).reshape(-1)
        if arr.size == 1:
            arr = np.full(n, float(arr[0]))
        if arr.shape != (n,):
            raise ValueError(f"{name} must be a scalar or have {n} values, got {arr.shape}")
    for v in arr:
        as_float(float(v), name, low=0.0, low_open=name != "time_constants", allow_inf=inf_ok)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Actuators:
    """Saturation, rate limits and lags of the commanded inputs.

    Parameters
    ----------
    names : sequence of str, optional
        Commands, in order (default ``("M", "F")``).
    limits : float or sequence, optional
        Bounds on ``|u|`` of the total command (> 0, inf for none); default 2e8 N m
        for M and 3e7 N for F, inf for other names.
    rate_limits : float or sequence, optional
        Bounds on ``|du/dt|`` [unit/s] (> 0, inf for none, the default), applied per
        sample as ``|u_k - u_{k-1}| <= rate Ts``.
    time_constants : float or sequence, optional
        Lag time constants tau [s] (>= 0; 0 = no lag, the default).

    Raises
    ------
    ValueError
        For a bound <= 0, a negative tau or wrong lengths.
    """

    names: Sequence[str] = ("M", "F")
    limits: object = None
    rate_limits: object = None
    time_constants: object = None

    def __post_init__(self) -> None:
        names = (self.names,) if isinstance(self.names, str) else tuple(self.names)
        if not names or len(set(names)) != len(names):
            raise ValueError(f"names must be distinct command names, got {self.names!r}")
        object.__setattr__(self, "names", names)
        n = len(names)
        if self.limits is None:
            lim = np.array([DEFAULT_LIMITS.get(k, np.inf) for k in names])
            lim.setflags(write=False)
        else:
            lim = _vector(self.limits, n, "limits", np.inf, True)
        object.__setattr__(self, "limits", lim)
        object.__setattr__(
            self, "rate_limits", _vector(self.rate_limits, n, "rate_limits", np.inf, True)
        )
        object.__setattr__(
            self, "time_constants", _vector(self.time_constants, n, "time_constants", 0.0, False)
        )

    def _u(self, u, name: str) -> np.ndarray:
        return as_array(u, name, len(self.names), real=True)

    def apply(self, u_command, u_previous, Ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The applied command of one sample: saturation, then the rate limit.

        Parameters
        ----------
        u_command : array_like, shape (n,)
            Controller's total command.
        u_previous : array_like, shape (n,)
            Command applied over the previous sample (the rate limit's reference).
        Ts : float
            Sample period [s], > 0.

        Returns
        -------
        u_applied : numpy.ndarray, shape (n,)
        saturated : numpy.ndarray of bool, shape (n,)
            Where ``|u_command|`` exceeded its limit.
        rate_limited : numpy.ndarray of bool, shape (n,)
            Where the rate limit was active.
        """
        uc = self._u(u_command, "u_command")
        up = self._u(u_previous, "u_previous")
        Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        saturated = np.abs(uc) > self.limits
        u = np.clip(uc, -self.limits, self.limits)
        step = self.rate_limits * Ts
        rate_limited = np.abs(u - up) > step
        u = np.clip(u, up - step, up + step)
        return u, saturated, rate_limited

    def lag_output(self, u_lag, u_applied, dt) -> np.ndarray:
        """Exact lag output ``u_c + (u_a - u_c) exp(-dt / tau)`` after ``dt`` of a held command.

        Parameters
        ----------
        u_lag : array_like, shape (n,)
            Lag output at the start of the sample ``u_a(t_k)``.
        u_applied : array_like, shape (n,)
            Held applied command ``u_c``.
        dt : float or array_like, shape (m,)
            Times since the start of the sample [s], >= 0.

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)`` for a scalar ``dt``, else ``(m, n)``. Without a lag (tau = 0)
            the output is ``u_c``.
        """
        ua = self._u(u_lag, "u_lag")
        uc = self._u(u_applied, "u_applied")
        d = as_array(dt, "dt", real=True)
        if np.any(d < 0):
            raise ValueError("dt must be >= 0 s")
        tau = self.time_constants
        dd = d[..., None]
        with np.errstate(divide="ignore"):
            decay = np.where(tau > 0, np.exp(-dd / np.where(tau > 0, tau, 1.0)), 0.0)
        return uc + (ua - uc) * decay

    def lag_step(self, u_lag, u_applied, Ts: float) -> np.ndarray:
        """Lag output at the next sample, exact for the held command.

        Parameters
        ----------
        u_lag : array_like, shape (n,)
            Lag output at this sample.
        u_applied : array_like, shape (n,)
            Command held over the sample.
        Ts : float
            Sample period [s], > 0.

        Returns
        -------
        numpy.ndarray, shape (n,)
        """
        Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        return self.lag_output(u_lag, u_applied, Ts)

    @property
    def has_lag(self) -> bool:
        """True if any actuator has a lag (tau > 0)."""
        return bool(np.any(self.time_constants > 0))

    def as_dict(self) -> dict:
        """Plain description for results files (inf written as None)."""

        def plain(a):
            return [None if np.isinf(v) else float(v) for v in a]

        return {
            "names": list(self.names),
            "limits": plain(self.limits),
            "rate_limits": plain(self.rate_limits),
            "time_constants": self.time_constants.tolist(),
        }


@dataclass(frozen=True)
class StrokeReport:
    """Whether a rod trajectory left its stroke range or exceeded its rate limit.

    Attributes
    ----------
    hit : bool
        True if either limit was exceeded.
    first_time : float or None
        First time [s] a limit was exceeded.
    fraction : float
        Fraction of samples outside a limit.
    s_min, s_max : float
        Extremes of s reached [m].
    max_rate : float
        Largest ``|ds/dt|`` [m/s] (nan without rates).
    """

    hit: bool
    first_time: float | None
    fraction: float
    s_min: float
    s_max: float
    max_rate: float

    def to_dict(self) -> dict:
        """The report as a plain dictionary."""
        return {
            "hit": self.hit,
            "first_time": self.first_time,
            "fraction": self.fraction,
            "s_min": self.s_min,
            "s_max": self.s_max,
            "max_rate": self.max_rate,
        }


def stroke_report(
    t, s, s_dot=None, s_range: Sequence[float] | None = None, max_rate: float | None = None
) -> StrokeReport:
    """Check a rod trajectory against stroke limits.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times [s], increasing.
    s : array_like, shape (n,)
        Rod extension [m].
    s_dot : array_like, shape (n,), optional
        Its rate [m/s] (needed with ``max_rate``).
    s_range : (float, float), optional
        Allowed ``(s_min, s_max)`` [m].
    max_rate : float, optional
        Allowed ``|ds/dt|`` [m/s], > 0.

    Returns
    -------
    StrokeReport
    """
    t = as_array(t, "t", real=True).reshape(-1)
    s = as_array(s, "s", real=True).reshape(-1)
    if s.shape != t.shape or t.size == 0:
        raise ValueError(f"t and s must be non-empty and of one length, got {t.size}, {s.size}")
    bad = np.zeros(t.size, dtype=bool)
    if s_range is not None:
        try:
            lo, hi = (float(v) for v in s_range)
        except (TypeError, ValueError):
            raise ValueError(f"s_range must be (s_min, s_max) in m, got {s_range!r}") from None
        hi = as_float(hi, "s_range[1]", low=as_float(lo, "s_range[0]"), low_open=True)
        bad |= (s < lo) | (s > hi)
    rate = np.nan
    if s_dot is not None:
        sd = as_array(s_dot, "s_dot", real=True).reshape(-1)
        if sd.shape != t.shape:
            raise ValueError(f"s_dot must have {t.size} values, got {sd.size}")
        rate = float(np.abs(sd).max())
    if max_rate is not None:
        if s_dot is None:
            raise ValueError("max_rate needs s_dot")
        bad |= np.abs(sd) > as_float(max_rate, "max_rate", low=0.0, low_open=True)
    first = float(t[np.argmax(bad)]) if bad.any() else None
    return StrokeReport(
        hit=bool(bad.any()),
        first_time=first,
        fraction=float(bad.mean()),
        s_min=float(s.min()),
        s_max=float(s.max()),
        max_rate=rate,
    )
