"""The time grid of a sampled-data run: sample times, period edges, output times."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SampleGrid"]


class SampleGrid:
    """Sample times ``t_k = t0 + k Ts`` in ``[t0, t1]``, the period edges and the outputs.

    If ``t1`` is not on the sample grid (to 1e-9 of ``Ts``) the last period is shorter.

    Parameters
    ----------
    t0, t1 : float
        Time span [s].
    Ts : float
        Sampling period [s].
    t_eval : numpy.ndarray or None
        Output times (checked); None: the sample times.

    Attributes
    ----------
    T_s : numpy.ndarray
        The sample times.
    edges : numpy.ndarray
        The period edges (``T_s``, and ``t1`` if it is off the grid).
    n_k, n_seg : int
        Number of samples and of periods.
    te : numpy.ndarray
        The output times.
    i_first : int
        Number of outputs at ``t0``.
    i_his : numpy.ndarray
        Number of outputs before each period's end.
    """

    def __init__(self, t0: float, t1: float, Ts: float, t_eval) -> None:
        N = int(math.floor((t1 - t0) / Ts + 1e-9))
        T_s = t0 + Ts * np.arange(N + 1)
        if abs(T_s[-1] - t1) <= 1e-9 * Ts:
            T_s[-1] = t1
            edges = T_s
        else:
            edges = np.append(T_s, t1)
        self.t0, self.t1 = t0, t1
        self.T_s, self.edges = T_s, edges
        self.n_k, self.n_seg = T_s.size, edges.size - 1
        self.te = T_s.copy() if t_eval is None else t_eval
        self.i_first = int(np.searchsorted(self.te, t0, side="right"))  # outputs at t0
        self.i_his = np.searchsorted(self.te, edges[1:], side="left")
