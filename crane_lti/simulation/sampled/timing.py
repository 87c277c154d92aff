"""The time grid of a sampled-data run: sample times, period edges, output times."""

from __future__ import annotations

import numpy as np

from crane_lti.simulation.bounds import MAX_LOOP_SAMPLES, check_size, loop_periods

__all__ = ["SampleGrid"]


class SampleGrid:
    """Sample times ``t_k = t0 + k Ts``, ``k = 0 .. N``, with ``t_N = t1``, and the outputs.

    The span must be a whole number ``N`` of sample periods (to 1e-9 relative; the last
    sample is ``t1`` itself) and ``N + 1`` at most :data:`MAX_LOOP_SAMPLES`, checked
    before anything is allocated (:func:`~crane_lti.simulation.bounds.loop_periods`).

    Parameters
    ----------
    t0, t1 : float
        Time span [s].
    Ts : float
        Sampling period [s].
    t_eval : numpy.ndarray or None
        Output times (checked); None: the sample times.
    bytes_per_sample : float, optional
        Memory of the run's records per sample [B] (for the message of the limit).

    Attributes
    ----------
    T_s : numpy.ndarray
        The sample times.
    edges : numpy.ndarray
        The period edges (the sample times).
    n_k, n_seg : int
        Number of samples and of periods (``n_k - 1``).
    te : numpy.ndarray
        The output times.
    i_first : int
        Number of outputs at ``t0``.
    i_his : numpy.ndarray
        Number of outputs before each period's end.

    Raises
    ------
    ValueError
        For a span that is not a whole number of periods, or too many samples.
    """

    def __init__(self, t0: float, t1: float, Ts: float, t_eval,
                 bytes_per_sample: float = 8.0) -> None:
        n = loop_periods(t0, t1, Ts)
        check_size(n + 1, MAX_LOOP_SAMPLES, "MAX_LOOP_SAMPLES",
                   f"the span ({t0:g}, {t1:g}) s at Ts = {Ts:g} s is", "samples",
                   bytes_per_sample,
                   "give a shorter span or a longer Ts")
        T_s = t0 + Ts * np.arange(n + 1)
        T_s[-1] = t1
        self.t0, self.t1 = t0, t1
        self.T_s = self.edges = T_s
        self.n_k, self.n_seg = T_s.size, T_s.size - 1
        self.te = T_s.copy() if t_eval is None else t_eval
        self.i_first = int(np.searchsorted(self.te, t0, side="right"))  # outputs at t0
        self.i_his = np.searchsorted(self.te, T_s[1:], side="left")
