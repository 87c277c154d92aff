"""Bounds checked before a run allocates, and the wall clock the run paths check.

A run refuses, before it allocates or computes anything, a request that would take
absurd memory, naming the limit and the memory the request implies:

* :data:`MAX_LOOP_SAMPLES` samples of a sampled-data loop (the span over ``Ts``); the
  span must also be a whole number of sample periods (to 1e-9 relative,
  :func:`loop_periods`);
* :data:`MAX_OUTPUT_TIMES` output times (``t_eval``);
* :data:`MAX_GRID_POINTS` points of the input grid of the compiled integrator (the span
  over ``input_dt``).

:class:`WallClock` is the wall-time limit of one run (``SimOptions(max_wall_time_s)``):
started with the run, checked by every path at least every second of wall time (the
sampled loop at every sample, the compiled integrator between chunks of at most
:data:`STEP_CHUNK` steps, scipy after every step, the input grids between blocks of
:data:`GRID_BLOCK` points). It reads :func:`now` (``time.perf_counter``) through this
module, so a test can replace the clock (``monkeypatch.setattr(bounds, "now", fake)``)
and check the limit without waiting.
"""

from __future__ import annotations

import math
import time

__all__ = [
    "GRID_BLOCK",
    "MAX_GRID_POINTS",
    "MAX_LOOP_SAMPLES",
    "MAX_OUTPUT_TIMES",
    "NOISE_CHUNK",
    "STEP_CHUNK",
    "WallClock",
    "check_size",
    "format_bytes",
    "loop_periods",
    "now",
]

#: Most samples of a sampled-data loop: 2e6 (55 h at Ts = 0.1 s, 33 min at 1 kHz). Its
#: records and result take about 1 kB per sample for the 14-state compensator on the
#: dependent model (measured, docs/sampled_loop.md): about 2 GB at the limit.
MAX_LOOP_SAMPLES = 2_000_000
#: Most output times of a run (``t_eval``): 1e7, as for a wave-force reconstruction; the
#: states alone take 8 B per state and time (1.4 GB for the dependent model's 18).
MAX_OUTPUT_TIMES = 10_000_000
#: Most points of an input grid of the compiled integrator: 2**23 (4.7 h at the default
#: ``input_dt`` of 2 ms), 32 B each (256 MiB; its midpoint check about as much again).
MAX_GRID_POINTS = 2 ** 23
#: Samples of sensor noise drawn at once (the noise of a run is drawn chunk by chunk:
#: the same numbers as one draw, memory independent of the span).
NOISE_CHUNK = 4096
#: Points of an input grid sampled between two checks of the wall clock (a timed run
#: whose grid has more: 524 s at 2 ms; about 0.1 s for a JONSWAP sea of 400 components,
#: 1 s for a Python callable of 4 us). A grid of at most one block is sampled in one
#: call, as without a limit.
GRID_BLOCK = 2 ** 18
#: Most steps of the compiled integrator between two checks of the wall clock (a timed
#: run; about 0.3 s for the dependent model with DOP853, 26 us per step).
STEP_CHUNK = 10_000

#: The wall clock of every limit (replaceable in tests).
now = time.perf_counter


def format_bytes(n: float) -> str:
    """``n`` bytes as text with a binary unit, e.g. ``'72.8 TiB'``.

    Parameters
    ----------
    n : float
        Bytes.

    Returns
    -------
    str
    """
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")
    v, i = float(n), 0
    while v >= 1024.0 and i < len(units) - 1:
        v /= 1024.0
        i += 1
    return f"{v:.0f} {units[i]}" if i == 0 else f"{v:.3g} {units[i]}"


def check_size(n: float, limit: int, limit_name: str, what: str, unit: str,
               bytes_each: float, hint: str) -> int:
    """Raise before allocating ``n`` items of ``bytes_each`` bytes above ``limit``.

    Parameters
    ----------
    n : float
        Items asked for (may be huge or a float: nothing is allocated).
    limit : int
        Most items accepted.
    limit_name : str
        The limit's name (e.g. ``"MAX_LOOP_SAMPLES"``).
    what : str
        The start of the message (e.g. ``"the span (0, 1e+12) s at Ts = 0.1 s is"``).
    unit : str
        What is counted, plural (``"samples"``).
    bytes_each : float
        Memory per item [B].
    hint : str
        What to do instead.

    Returns
    -------
    int
        ``n`` as an int.

    Raises
    ------
    ValueError
        One line naming the count, the limit and the memory both imply.
    """
    if not n <= limit:
        raise ValueError(
            f"{what} {n:.4g} {unit}, more than {limit_name} = {limit} (they would take "
            f"{format_bytes(n * bytes_each)} at {bytes_each:.0f} B each; the limit "
            f"{format_bytes(limit * bytes_each)}); {hint}")
    return int(n)


def loop_periods(t0: float, t1: float, Ts: float) -> int:
    """Number of sample periods of ``(t0, t1)`` at ``Ts``: whole (1e-9 relative), >= 1.

    Parameters
    ----------
    t0, t1 : float
        Time span [s], ``t1 > t0``.
    Ts : float
        Sampling period [s], > 0.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        For a span that is not a whole number of periods, one line naming the span and
        ``Ts``.
    """
    span = t1 - t0
    x = span / Ts
    n = round(x) if math.isfinite(x) else 0
    if n < 1 or abs(span - n * Ts) > 1e-9 * span:
        raise ValueError(
            f"t_span = ({t0:g}, {t1:g}) s is {x:.6g} sample periods of Ts = {Ts:g} s: a "
            f"sampled-data loop runs a whole number of periods (to 1e-9 relative); give "
            f"an end time t0 + N Ts, e.g. {t0 + max(math.floor(x + 1e-9), 1) * Ts:g} s")
    return n


class WallClock:
    """The wall-time limit of one run, started when made.

    Parameters
    ----------
    limit : float
        ``SimOptions.max_wall_time_s`` [s] (inf: none).

    Attributes
    ----------
    limit : float
        The limit [s].
    tic : float
        :func:`now` when made.
    checks : int
        How many times :meth:`over` was asked.
    """

    def __init__(self, limit: float) -> None:
        self.limit = float(limit)
        self.tic = now()
        self.checks = 0

    @property
    def timed(self) -> bool:
        """Whether there is a limit."""
        return math.isfinite(self.limit)

    def elapsed(self) -> float:
        """Wall time since the start [s]."""
        return now() - self.tic

    def over(self) -> bool:
        """Whether the limit is passed (counted in ``checks``)."""
        self.checks += 1
        return now() - self.tic > self.limit

    def message(self, t: float) -> str:
        """The failure message at simulated time ``t``."""
        return f"the wall-time limit of {self.limit:g} s was reached at t = {t:.6g} s"

    def message_before(self, what: str, t: float) -> str:
        """The failure message before the integration: while doing ``what``, up to ``t``."""
        return (f"the wall-time limit of {self.limit:g} s was reached while {what} (up to "
                f"t = {t:.6g} s); nothing was integrated")
