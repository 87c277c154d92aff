"""The integrator's time loop, written once over three compiled functions.

This module is the *source* of every integrator loop: :func:`run` (and the DOP853
extra stages :func:`dop_prepare`) call the module globals ``rhs``, ``post`` and
``guard`` directly. :func:`crane_lti.simulation.integrator.compiled_loop` makes one
copy of this file per right-hand side, with the line marked ``# <functions>`` replaced
by the imports of that right-hand side, post-step map and guard and ``CACHE = True``:

* for functions of this package, the copy is a file in the cache folder
  (:func:`crane_lti.cache.loops_dir`), imported as a module, so numba caches the
  compiled loop on disk like any ``cache=True`` function (a loop whose right-hand side
  is a global is keyed by its own signature only; passing the right-hand side as an
  argument would key it by the dispatcher object of one process, and a dispatcher
  passed as a value is a "dynamic global" that numba refuses to cache);
* for other functions (a user's or a test's right-hand side), the copy is executed in
  memory with the functions as its globals and compiles once per process.

Imported as it is, the module is the loop of nothing (``rhs = post = guard = None``);
it is read as text, never called. The kernels that do not call the right-hand side
live in :mod:`crane_lti.simulation.rk`. :func:`run` is one numba kernel of about 190
lines (the whole time loop: step, error control, dense output, post map, guard, output
buffers), kept in one piece because a loop split into compiled calls per step costs a
call per stage.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from crane_lti.simulation.rk import combine, dense, error_norm, rms_norm

__all__ = ["run", "dop_prepare"]

rhs = post = guard = None  # <functions>
CACHE = False  # <cache>


@njit(cache=CACHE)
def dop_prepare(tab, args, KX, t, y, ynew, fnew, h, F, ytmp, tmp):  # pragma: no cover
    """Extra stages and the interpolant of a DOP853 step; returns evaluations or -1."""
    n = y.shape[0]
    ns = tab.A.shape[0] + 1
    nev = 0
    for m in range(tab.A_extra.shape[0]):
        s = ns + m
        combine(KX, tab.A_extra[m], s, y, h, ytmp, tmp)
        ok = rhs(t + tab.C_extra[m] * h, ytmp, args, KX[s])
        nev += 1
        if not ok:
            return -1
    for i in range(n):
        dy = ynew[i] - y[i]
        F[0, i] = dy
        F[1, i] = h * KX[0, i] - dy
        F[2, i] = 2.0 * dy - h * (fnew[i] + KX[0, i])
    for r in range(tab.P.shape[0]):
        for i in range(n):
            acc = 0.0
            for j in range(KX.shape[0]):
                acc += tab.P[r, j] * KX[j, i]
            F[3 + r, i] = h * acc
    return nev


@njit(cache=CACHE, error_model="numpy")
def run(use_post, tab, y0, t0, t1, t_eval, args, rtol, atol, max_step, first_step, max_steps,
        limits):  # pragma: no cover - compiled
    """Integrate ``rhs`` from t0 to t1 (see :func:`crane_lti.simulation.integrate`)."""
    n = y0.shape[0]
    ns = tab.A.shape[0]
    n_ext = ns + 1 + tab.A_extra.shape[0]
    KX = np.empty((n_ext, n))
    K = KX[:ns + 1]
    F = np.empty((7, n))
    y = y0.copy()
    ytmp = np.empty(n)
    ynew = np.empty(n)
    fnew = np.empty(n)
    scale = np.empty(n)
    tmp = np.empty(n)
    tmp2 = np.empty(n)
    has_eval = t_eval.shape[0] > 0
    cap = t_eval.shape[0] if has_eval else 1024
    T_out = np.empty(cap)
    Y_out = np.empty((cap, n))
    n_out = 0
    i_eval = 0
    nfev = 0
    nsteps = 0
    nrej = 0
    npost = 0
    t = t0
    status = 0
    h = 0.0
    if use_post:
        it = post(y, args)
        if it < 0:
            return T_out[:0], Y_out[:0], 3, t, y, h, nfev, nsteps, nrej, npost
        npost += it
    if not guard(t, y, args, limits):  # the initial state is the partial result
        if not has_eval or t_eval[0] <= t0:
            T_out[0] = t0
            Y_out[0] = y
            return T_out[:1], Y_out[:1], 6, t, y, h, nfev, nsteps, nrej, npost
        return T_out[:0], Y_out[:0], 6, t, y, h, nfev, nsteps, nrej, npost
    ok = rhs(t, y, args, K[0])
    nfev += 1
    if not ok:
        return T_out[:0], Y_out[:0], 2, t, y, h, nfev, nsteps, nrej, npost
    if has_eval:
        while i_eval < t_eval.shape[0] and t_eval[i_eval] <= t0:
            T_out[n_out] = t_eval[i_eval]
            Y_out[n_out] = y
            n_out += 1
            i_eval += 1
    else:
        T_out[0] = t0
        Y_out[0] = y
        n_out = 1
    interval = t1 - t0
    if first_step > 0.0:
        h = first_step
    else:  # scipy.integrate._ivp.common.select_initial_step
        for i in range(n):
            scale[i] = atol[i] + abs(y[i]) * rtol
        d0 = rms_norm(y / scale)
        d1 = rms_norm(K[0] / scale)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        h0 = min(h0, interval)
        for i in range(n):
            ytmp[i] = y[i] + h0 * K[0, i]
        rhs(t + h0, ytmp, args, K[1])
        nfev += 1
        d2 = rms_norm((K[1] - K[0]) / scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / (tab.error_order + 1))
        h = min(100.0 * h0, h1, interval, max_step)
    exponent = -1.0 / (tab.error_order + 1)
    while t < t1:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h > max_step:
            h = max_step
        elif h < min_step:
            h = min_step
        rejected = False
        factor = 1.0
        while True:
            if nsteps + nrej >= max_steps:
                status = 4
                break
            if not h >= min_step:
                status = 1
                break
            t_new = t + h
            if t_new > t1:
                t_new = t1
            hs = t_new - t
            h = abs(hs)
            bad = False
            for s in range(1, ns):
                combine(K, tab.A[s], s, y, hs, ytmp, tmp)
                ok = rhs(t + tab.C[s] * hs, ytmp, args, K[s])
                nfev += 1
                if not ok:
                    bad = True
                    break
            if not bad:
                combine(K, tab.B, ns, y, hs, ynew, tmp)
                ok = rhs(t + hs, ynew, args, K[ns])
                nfev += 1
                bad = not ok
            if bad:
                err = np.inf
            else:
                for i in range(n):
                    scale[i] = atol[i] + max(abs(y[i]), abs(ynew[i])) * rtol
                err = error_norm(tab, K, hs, scale, tmp, tmp2)
            if err < 1.0:
                if err == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * err ** exponent)
                if rejected:
                    factor = min(1.0, factor)
                break
            nrej += 1
            rejected = True
            if np.isfinite(err):
                h *= max(0.2, 0.9 * err ** exponent)
            else:
                h *= 0.2
        if status != 0:
            break
        for i in range(n):
            fnew[i] = K[ns, i]
        if has_eval and i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
            if tab.kind == 1:
                nev = dop_prepare(tab, args, KX, t, y, ynew, fnew, hs, F, ytmp, tmp)
                if nev < 0:
                    status = 2
                    break
                nfev += nev
            while i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
                theta = (t_eval[i_eval] - t) / hs
                dense(tab, KX, y, hs, theta, Y_out[n_out], F)
                T_out[n_out] = t_eval[i_eval]
                if use_post:
                    if post(Y_out[n_out], args) < 0:
                        status = 3
                        break
                n_out += 1
                i_eval += 1
            if status != 0:
                break
        y[:] = ynew
        t = t_new
        nsteps += 1
        if use_post:
            it = post(y, args)
            if it < 0:
                status = 3
                break
            npost += it
        if not guard(t, y, args, limits):
            status = 6
        if use_post and status == 0:
            ok = rhs(t, y, args, K[0])
            nfev += 1
            if not ok:
                status = 2
                break
        elif not use_post:
            K[0] = fnew
        if not has_eval:
            if n_out == T_out.shape[0]:
                T2 = np.empty(2 * n_out)
                Y2 = np.empty((2 * n_out, n))
                T2[:n_out] = T_out
                Y2[:n_out] = Y_out
                T_out = T2
                Y_out = Y2
            T_out[n_out] = t
            Y_out[n_out] = y
            n_out += 1
        if status != 0:
            break
        h *= factor
    if status == 0 and has_eval and n_out != t_eval.shape[0]:
        status = 5
    return T_out[:n_out], Y_out[:n_out], status, t, y, h, nfev, nsteps, nrej, npost
