"""Metrics of a load-transfer maneuver run (the names of ``crane-lti validate``'s results).

With ``e(t) = |P(t) - P_ref(t)|`` (the load point against the reference pose's load
point with the boat at that pose's trim), ``t_first``, ``t_last`` the first and last
waypoint times and ``T`` the end of the run:

``rms_track_m``, ``max_track_m``
    RMS and maximum of ``e`` over ``[t_first, t_last]`` (time-weighted, trapezoidal).
``rms_after_m``
    RMS of ``e`` over ``[t_last + 30 s, T]`` (:data:`AFTER_DELAY_S`).
``settling_time_s``
    The earliest ``t_s >= t_last`` from which the 10 s moving RMS of ``e`` (over
    ``[t, t + 10 s]``, :data:`SETTLE_WINDOW_S`) stays below ``1.5 rms_after_m``
    (:data:`SETTLE_FACTOR`), minus ``t_last``; None if it never does.
``attenuation_after_db``
    ``20 log10`` of the reference's RMS ``|P_rigid - mean|`` over the RMS
    ``|P - P_ref|`` in the after window: the reference of the issue "Robust
    compensation" (the rigid crane at the final pose riding the run's own boat motion,
    valid where the held-trim open loop is unstable).
``peak_M``, ``peak_F``, ``saturated_fraction``
    The applied commands' peaks and the fraction of samples with a saturated command,
    over the whole run.
``stable``
    No growth in the after window (:func:`~crane_lti.validation.compute_metrics`' rule
    against the rigid crane's) and the linearized loop at the final pose stable (its
    spectral radius ``< 1``, when known).
"""

from __future__ import annotations

import numpy as np

from crane_lti.validation.metrics import compute_metrics

__all__ = ["AFTER_DELAY_S", "MANEUVER_METRICS", "SETTLE_FACTOR", "SETTLE_WINDOW_S",
           "compute_maneuver_metrics", "settling_time"]

#: The after-arrival window starts this long after the last waypoint [s].
AFTER_DELAY_S: float = 30.0
#: Length of the moving RMS of the settling time [s] and its threshold factor.
SETTLE_WINDOW_S: float = 10.0
SETTLE_FACTOR: float = 1.5
#: The metric names, in results.json's order.
MANEUVER_METRICS: tuple[str, ...] = (
    "rms_track_m", "max_track_m", "rms_after_m", "settling_time_s", "attenuation_after_db",
    "peak_M", "peak_F", "saturated_fraction", "stable")


def _rms(t: np.ndarray, e: np.ndarray) -> float:
    if t.size < 2:
        raise ValueError("a metric window holds fewer than 2 samples")
    return float(np.sqrt(np.trapezoid(e**2, t) / (t[-1] - t[0])))


def settling_time(t: np.ndarray, e: np.ndarray, t_last: float, level: float) -> float | None:
    """When the forward 10 s moving RMS of ``e`` stays below ``level``, after ``t_last``.

    Parameters
    ----------
    t, e : numpy.ndarray
        Times [s] and the tracking error [m].
    t_last : float
        Time of the last waypoint [s].
    level : float
        The threshold [m] (``1.5 rms_after_m``).

    Returns
    -------
    float or None
        Seconds after ``t_last``; None if the moving RMS is above ``level`` at its end.
    """
    starts = t[(t >= t_last) & (t + SETTLE_WINDOW_S <= t[-1] + 1e-9)]
    if starts.size == 0:
        return None
    c = np.concatenate([[0.0], np.cumsum(0.5 * (e[1:] ** 2 + e[:-1] ** 2) * np.diff(t))])
    i0 = np.searchsorted(t, starts)
    i1 = np.searchsorted(t, starts + SETTLE_WINDOW_S - 1e-9)
    mrms = np.sqrt((c[i1] - c[i0]) / np.maximum(t[i1] - t[i0], 1e-12))
    above = np.flatnonzero(mrms >= level)
    if above.size == 0:
        return float(starts[0] - t_last)
    if above[-1] == starts.size - 1:
        return None
    return float(starts[above[-1] + 1] - t_last)


def compute_maneuver_metrics(t, P, P_ref_t, P_rigid, waypoint_times, *, M=None, F=None,
                     saturated=None, loop_rho: float | None = None) -> dict:
    """The metrics of the module docstring.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times [s].
    P, P_ref_t : array_like, shape (n, 2)
        The load point and its reference [m].
    P_rigid : array_like, shape (n, 2)
        The rigid crane at the final pose on the run's boat motion [m].
    waypoint_times : array_like
        The waypoints' times [s].
    M, F : array_like, optional
        Applied commands [N m], [N].
    saturated : array_like of bool, optional
        Per-sample saturation flags (any command).
    loop_rho : float, optional
        Spectral radius of the linearized loop at the final pose.

    Returns
    -------
    dict
        :data:`MANEUVER_METRICS` and ``window_after`` [s].
    """
    t, P, Pr = (np.asarray(a, dtype=float) for a in (t, P, P_ref_t))
    e = np.linalg.norm(P - Pr, axis=1)
    t0, t1 = float(waypoint_times[0]), float(waypoint_times[-1])
    mv = (t >= t0) & (t <= t1)
    after = (t1 + AFTER_DELAY_S, float(t[-1]))
    if after[0] >= after[1]:
        raise ValueError(f"the run ends at {after[1]:g} s, before the after-arrival window "
                         f"starts ({AFTER_DELAY_S:g} s after the last waypoint, {t1:g} s)")
    rigid = compute_metrics(t, P_rigid[:, 0], P_rigid[:, 1], Pr[-1], window=after)
    closed = compute_metrics(t, P[:, 0], P[:, 1], Pr[-1], window=after, open_loop=rigid)
    whole = compute_metrics(t, P[:, 0], P[:, 1], Pr[-1], M=M, F=F, saturated=saturated,
                            window=(float(t[0]), float(t[-1])))
    rms_after = closed.rms_ref
    return {
        "rms_track_m": _rms(t[mv], e[mv]), "max_track_m": float(e[mv].max()),
        "rms_after_m": rms_after,
        "settling_time_s": settling_time(t, e, t1, SETTLE_FACTOR * rms_after),
        "attenuation_after_db": closed.attenuation_db, "peak_M": whole.peak_M,
        "peak_F": whole.peak_F, "saturated_fraction": whole.saturated_fraction,
        "stable": bool(closed.stable and (loop_rho is None or loop_rho < 1.0)),
        "window_after": list(after),
    }
