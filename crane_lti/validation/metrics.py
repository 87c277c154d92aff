"""Metrics of a closed-loop run (the load-motion compensation scenario).

Over a window (default the second half of the run):

* ``rms_ref``, ``peak_ref``: RMS and peak of ``|P - P_ref|`` [m], ``P_ref`` the load point
  at the trimmed pose;
* ``rms_mean``, ``peak_mean``: the same of ``|P - P_mean|``, ``P_mean`` the mean of P over
  the window;
* ``attenuation_db = 20 log10(rms_mean of the open loop with M, F held at trim on the same
  waves / rms_ref of the closed loop)`` when the open-loop metrics are given;
* ``peak_M``, ``peak_F``: largest ``|M|`` [N m], ``|F|`` [N]; ``saturated_fraction``: the
  fraction of samples with any command saturated;
* ``max_h``: largest ``|h(q)|`` of the constraint residuals, over the WHOLE run (a
  numerical-health check, not a performance figure);
* the "stable" verdict of the signals (one definition for the toolbox):
  ``growth_ratio = RMS |P - P_ref|`` over the second half of the window / over its first
  half (with the default window, the last quarter of the run over the third) at most
  ``1.5 x max(1, the reference's own growth)``, and no saturation lock
  (:func:`saturation_lock`: no 10 s span with a command saturated in >= 90 % of its
  samples). The run adds what the signals cannot show: the run finished (no divergence)
  and the linearized sampled loop of its own plant, delay and lag has spectral radius < 1
  (:func:`~crane_lti.validation.run_closed_loop`).

Means over time (RMS, ``P_mean``) are trapezoidal time averages, exact on any grid for the
piecewise-linear interpolant of the samples; the fraction saturated counts samples.
Inputs are plain arrays, so the metrics do not depend on the simulation result type.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import trapezoid

from crane_lti.checks import as_array, as_float

__all__ = [
    "LOCK_FRACTION",
    "LOCK_SPAN",
    "STABLE_RATIO",
    "Metrics",
    "attenuation_db",
    "compute_metrics",
    "growth_ratio",
    "saturation_lock",
]

#: A run is "stable" if RMS |P - P_ref| over the window's second half / first half is at
#: most this times ``max(1, the reference's own growth)``.
STABLE_RATIO = 1.5
#: A saturation lock: a span of this many seconds ...
LOCK_SPAN = 10.0
#: ... with a command saturated in at least this fraction of its samples.
LOCK_FRACTION = 0.9


def _time_mean(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Trapezoidal time average of v (n, ...) over t (n,); the value itself if n == 1."""
    if t.size == 1:
        return v[0]
    return trapezoid(v, t, axis=0) / (t[-1] - t[0])


def _rms_distance(t: np.ndarray, P: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    d2 = np.sum((P - ref) ** 2, axis=-1)
    return float(np.sqrt(_time_mean(t, d2))), float(np.sqrt(d2.max()))


def attenuation_db(open_loop_rms: float, closed_loop_rms: float) -> float:
    """``20 log10(open_loop_rms / closed_loop_rms)`` [dB]; inf if the closed loop is exact.

    Parameters
    ----------
    open_loop_rms : float
        RMS ``|P - P_mean|`` of the open loop [m], > 0.
    closed_loop_rms : float
        RMS ``|P - P_ref|`` of the closed loop [m], >= 0.

    Returns
    -------
    float
    """
    ol = as_float(open_loop_rms, "open_loop_rms", low=0.0, low_open=True)
    cl = as_float(closed_loop_rms, "closed_loop_rms", low=0.0)
    return math.inf if cl == 0.0 else 20.0 * math.log10(ol / cl)


def _window(t: np.ndarray, window) -> tuple[float, float]:
    t0, t1 = float(t[0]), float(t[-1])
    if window is None:
        return 0.5 * (t0 + t1), t1
    try:
        lo, hi = (float(v) for v in window)
    except (TypeError, ValueError):
        raise ValueError(f"window must be (t_start, t_end) in s, got {window!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and t0 <= lo < hi <= t1):
        raise ValueError(
            f"window must satisfy {t0:g} <= t_start < t_end <= {t1:g} (the run), got {window!r}"
        )
    return lo, hi


def growth_ratio(t, xP, yP, P_ref: Sequence[float], window: Sequence[float] | None = None
                 ) -> float:
    """RMS ``|P - P_ref|`` over the second half of the window / over its first half.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times [s], increasing.
    xP, yP : array_like, shape (n,)
        Load point [m].
    P_ref : (float, float)
        Reference load point [m].
    window : (float, float), optional
        Window [s] (default the second half of the run: the last quarter over the third).

    Returns
    -------
    float
        The ratio (1.0 if both RMS are zero, inf if only the first half's is).
    """
    t, P, ref = _check(t, xP, yP, P_ref)
    lo, hi = _window(t, window)
    mid = 0.5 * (lo + hi)
    h1 = (t >= lo) & (t <= mid)
    h2 = (t >= mid) & (t <= hi)
    if h1.sum() < 2 or h2.sum() < 2:
        raise ValueError("growth_ratio needs at least 2 samples in each half of the window")
    r1, _ = _rms_distance(t[h1], P[h1], ref)
    r2, _ = _rms_distance(t[h2], P[h2], ref)
    if r1 == 0.0:
        return 1.0 if r2 == 0.0 else math.inf
    return r2 / r1


def saturation_lock(t, saturated, *, span: float = LOCK_SPAN,
                    fraction: float = LOCK_FRACTION) -> bool:
    """True if some ``span`` seconds of the run hold a saturated command in ``>= fraction``
    of their samples (the loop sits in saturation: its growth ratio says nothing).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], strictly increasing.
    saturated : array_like of bool, shape (n,) or (n, m)
        Saturation flags per sample (any command counts).
    span : float, optional
        Length of a span [s] (default :data:`LOCK_SPAN`).
    fraction : float, optional
        Fraction of its samples (default :data:`LOCK_FRACTION`).

    Returns
    -------
    bool
        False for a run shorter than ``span``.
    """
    t = as_array(t, "t", real=True).reshape(-1)
    s = np.asarray(saturated)
    if s.dtype != bool or s.shape[0] != t.size or s.ndim > 2:
        raise ValueError(f"saturated must be booleans of shape ({t.size},) or ({t.size}, m)")
    span = as_float(span, "span", low=0.0, low_open=True)
    fraction = as_float(fraction, "fraction", low=0.0, high=1.0, low_open=True)
    s = s.reshape(t.size, -1).any(axis=1)
    count = np.concatenate([[0], np.cumsum(s)])
    start = np.flatnonzero(t + span <= t[-1] * (1 + 1e-12))  # spans inside the run
    if start.size == 0:
        return False
    end = np.searchsorted(t, t[start] + span * (1 + 1e-12), side="right")
    n = end - start
    return bool(np.any(count[end] - count[start] >= fraction * n))


def _check(t, xP, yP, P_ref):
    t = as_array(t, "t", real=True).reshape(-1)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must have at least 2 strictly increasing times")
    xP = as_array(xP, "xP", real=True).reshape(-1)
    yP = as_array(yP, "yP", real=True).reshape(-1)
    if xP.shape != t.shape or yP.shape != t.shape:
        raise ValueError(f"xP and yP must have {t.size} values, got {xP.size}, {yP.size}")
    ref = as_array(P_ref, "P_ref", 2, real=True).reshape(2)
    return t, np.stack([xP, yP], axis=-1), ref


@dataclass(frozen=True)
class Metrics:
    """Metrics of one run; see the module docstring for the definitions.

    Attributes
    ----------
    window : (float, float)
        Window [s] of the metrics.
    n_samples : int
        Samples in the window.
    rms_ref, peak_ref : float
        RMS and peak of ``|P - P_ref|`` [m].
    rms_mean, peak_mean : float
        RMS and peak of ``|P - P_mean|`` [m].
    P_mean : (float, float)
        Mean load point over the window [m].
    peak_M, peak_F : float or None
        Largest ``|M|`` [N m] and ``|F|`` [N] (None if not given).
    saturated_fraction : float or None
        Fraction of samples with any command saturated.
    max_h : float or None
        Largest ``|h(q)|`` over the whole run.
    attenuation_db : float or None
        Attenuation against the open loop [dB] (None without the open loop).
    growth_ratio : float
        RMS ``|P - P_ref|`` over the second half of the window / its first half.
    saturation_lock : bool or None
        A 10 s span with a command saturated in >= 90 % of its samples (None without
        saturation flags).
    stable : bool
        ``growth_ratio <= 1.5 max(1, reference growth)`` and no saturation lock.
    """

    window: tuple[float, float]
    n_samples: int
    rms_ref: float
    peak_ref: float
    rms_mean: float
    peak_mean: float
    P_mean: tuple[float, float]
    peak_M: float | None
    peak_F: float | None
    saturated_fraction: float | None
    max_h: float | None
    attenuation_db: float | None
    growth_ratio: float
    saturation_lock: bool | None
    stable: bool

    def to_dict(self) -> dict:
        """The metrics as a plain (JSON-ready) dictionary."""
        out = asdict(self)
        out["window"] = list(self.window)
        out["P_mean"] = list(self.P_mean)
        return out


def compute_metrics(
    t,
    xP,
    yP,
    P_ref: Sequence[float],
    *,
    M=None,
    F=None,
    saturated=None,
    h=None,
    window: Sequence[float] | None = None,
    open_loop: Metrics | None = None,
) -> Metrics:
    """Metrics of a run from its sampled signals.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times [s], strictly increasing.
    xP, yP : array_like, shape (n,)
        Load point [m].
    P_ref : (float, float)
        Load point at the trimmed pose [m].
    M, F : array_like, shape (n,), optional
        Applied torque [N m] and force [N].
    saturated : array_like of bool, shape (n,) or (n, n_commands), optional
        Saturation flags per sample (any command).
    h : array_like, shape (n,) or (n, n_constraints), optional
        Constraint residuals ``h(q)`` (dependent model).
    window : (float, float), optional
        Window [s]; default the second half of the run.
    open_loop : Metrics, optional
        Metrics of the reference (the open loop with M, F at trim on the same waves, or
        the rigid crane on the same boat motion; same window): the attenuation is taken
        against its ``rms_mean`` and the growth ratio allowed up to
        ``1.5 max(1, its growth_ratio)``.

    Returns
    -------
    Metrics
    """
    t, P, ref = _check(t, xP, yP, P_ref)
    lo, hi = _window(t, window)
    sel = (t >= lo) & (t <= hi)
    if sel.sum() < 2:
        raise ValueError(f"the window {lo:g}..{hi:g} s holds fewer than 2 samples")
    tw, Pw = t[sel], P[sel]
    rms_ref, peak_ref = _rms_distance(tw, Pw, ref)
    P_mean = _time_mean(tw, Pw)
    rms_mean, peak_mean = _rms_distance(tw, Pw, P_mean)

    def peak(v, name):
        if v is None:
            return None
        v = as_array(v, name, real=True).reshape(-1)
        if v.shape != t.shape:
            raise ValueError(f"{name} must have {t.size} values, got {v.size}")
        return float(np.abs(v[sel]).max())

    sat_frac = None
    if saturated is not None:
        s = np.asarray(saturated)
        if s.dtype != bool or s.shape[0] != t.size or s.ndim > 2:
            raise ValueError(f"saturated must be booleans of shape ({t.size},) or ({t.size}, m)")
        s = s.reshape(t.size, -1).any(axis=1)
        sat_frac = float(s[sel].mean())
    lock = None if saturated is None else saturation_lock(t, saturated)
    max_h = None
    if h is not None:
        hh = as_array(h, "h", real=True)
        if hh.shape[0] != t.size:
            raise ValueError(f"h must have {t.size} rows, got {hh.shape}")
        max_h = float(np.abs(hh).max())
    att = None
    if open_loop is not None:
        if not isinstance(open_loop, Metrics):
            raise TypeError(f"open_loop must be Metrics, got {type(open_loop).__name__}")
        att = attenuation_db(open_loop.rms_mean, rms_ref)
    ratio = growth_ratio(t, P[:, 0], P[:, 1], ref, window=(lo, hi))
    allowed = STABLE_RATIO * (1.0 if open_loop is None else max(1.0, open_loop.growth_ratio))
    return Metrics(
        window=(lo, hi),
        n_samples=int(sel.sum()),
        rms_ref=rms_ref,
        peak_ref=peak_ref,
        rms_mean=rms_mean,
        peak_mean=peak_mean,
        P_mean=(float(P_mean[0]), float(P_mean[1])),
        peak_M=peak(M, "M"),
        peak_F=peak(F, "F"),
        saturated_fraction=sat_frac,
        max_h=max_h,
        attenuation_db=att,
        growth_ratio=ratio,
        saturation_lock=lock,
        stable=bool(ratio <= allowed and not lock),
    )
