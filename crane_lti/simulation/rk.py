"""The compiled kernels of one Runge-Kutta step that do not call the right-hand side.

Shared by every integrator loop built from :mod:`crane_lti.simulation.loop` (each
loop module imports them by this absolute path, so that a generated copy of the loop
in the cache folder links the same cached kernels).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["combine", "dense", "error_norm", "no_guard", "no_post", "rms_norm"]


@njit(cache=True)
def rms_norm(x):  # pragma: no cover - compiled
    """RMS norm as scipy's ``common.norm``: ``|x|_2 / sqrt(n)``, with BLAS ``dot``."""
    return np.sqrt(np.dot(x, x)) / x.shape[0] ** 0.5


@njit(cache=True)
def no_post(y, args):  # pragma: no cover - compiled
    """The post-step map of a loop without one: nothing, zero iterations."""
    return 0


@njit(cache=True)
def no_guard(t, y, args, limits):  # pragma: no cover - compiled
    """The guard of a loop without one: always inside."""
    return True


@njit(cache=True)
def combine(K, coef, s, y, h, out, tmp):  # pragma: no cover - compiled
    """out = y + h * sum_{j<s} coef[j] K[j], summed by BLAS as scipy's ``rk_step``."""
    np.dot(K[:s].T, coef[:s], tmp)
    for i in range(y.shape[0]):
        out[i] = y[i] + tmp[i] * h


@njit(cache=True)
def error_norm(tab, K, h, scale, err5, err3):  # pragma: no cover - compiled
    """The error norm of a step: ``RungeKutta._estimate_error_norm`` or DOP853's."""
    n = scale.shape[0]
    np.dot(K.T, tab.E, err5)
    if tab.kind == 0:
        for i in range(n):
            err5[i] = err5[i] * h / scale[i]
        return rms_norm(err5)
    np.dot(K.T, tab.E3, err3)
    for i in range(n):
        err5[i] /= scale[i]
        err3[i] /= scale[i]
    e5 = np.sqrt(np.dot(err5, err5)) ** 2
    e3 = np.sqrt(np.dot(err3, err3)) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    return abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * scale.shape[0])


@njit(cache=True)
def dense(tab, KX, y, h, theta, out, F):  # pragma: no cover - compiled
    """Dense output at t + theta h into out (KX holds the step's stages)."""
    n = y.shape[0]
    if tab.kind == 0:
        for i in range(n):
            acc = 0.0
            for j in range(tab.P.shape[0]):
                p = tab.P[j]
                acc += KX[j, i] * theta * (p[0] + theta * (p[1] + theta * (p[2] + theta * p[3])))
            out[i] = y[i] + h * acc
        return
    # DOP853: the interpolating polynomial F (7, n), built once per step by the loop
    for i in range(n):
        v = 0.0
        for k in range(F.shape[0] - 1, -1, -1):
            v += F[k, i]
            if (F.shape[0] - 1 - k) % 2 == 0:
                v *= theta
            else:
                v *= 1.0 - theta
        out[i] = v + y[i]
