"""A compiled explicit Runge-Kutta integrator, generic over a compiled right-hand side.

The integrator reproduces :class:`scipy.integrate.RK45` and
:class:`scipy.integrate.DOP853` step for step (same tableaus, read from scipy; same
RMS error norm, safety factor 0.9, step factors in [0.2, 10], initial step of
``scipy.integrate._ivp.common.select_initial_step``, minimum step
``10 |nextafter(t, inf) - t|``, the two embedded estimates of DOP853 and the same
dense output), but runs the whole time loop in numba.

Interface
---------
The right-hand side is any ``numba.njit`` function, passed as a first-class argument::

    @njit
    def rhs(t, y, args, dy) -> bool:   # writes y'(t) into dy; False if not finite

``args`` is anything numba can pass (a tuple of arrays and floats). An optional
post-step map ``post(y, args) -> int`` (in place; returns its iteration count, or -1
on failure) is applied after every accepted step and to every dense output, e.g. a
projection onto a constraint manifold; pass ``post=None`` for none.

:func:`integrate` integrates from ``t0`` to ``t1`` and returns an
:class:`IntegratorResult`. One call is one time interval: to continue from
``t_k`` to ``t_{k+1}`` (a sampled-data loop with an input held in ``args``), call
it again with ``y0 = res.y_end``, ``first_step = res.h_next`` and the output times
in ``(t_k, t_{k+1}]``; the state, the step size and the step statistics carry
over, and only the requested output times are stored (bounded memory).
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.integrate import RK45
from scipy.integrate._ivp import dop853_coefficients as _dop

__all__ = [
    "Tableau",
    "DOPRI5",
    "DOP853",
    "TABLEAUS",
    "Status",
    "IntegratorResult",
    "integrate",
]


class Tableau(NamedTuple):
    """An explicit embedded Runge-Kutta pair with dense output, as data.

    Attributes
    ----------
    C, A, B : numpy.ndarray
        Nodes (s,), coefficients (s, s) and weights (s,) of the s stages.
    E, E3 : numpy.ndarray, shape (s + 1,)
        Error estimate(s) over the stages and the FSAL stage: ``E`` for a single
        estimate, or the 5th- and 3rd-order estimates ``E`` (E5) and ``E3`` of DOP853.
    P : numpy.ndarray
        Dense output: ``(s + 1, 4)`` polynomial coefficients (Dormand-Prince 5), or
        the ``D`` matrix (4, 16) of DOP853.
    A_extra, C_extra : numpy.ndarray
        Extra stages of the DOP853 dense output ((3, 16) and (3,)); empty otherwise.
    error_order : int
        Order of the error estimator (the step exponent is ``-1 / (error_order + 1)``).
    kind : int
        0: one estimate, polynomial dense output; 1: DOP853 (two estimates, extra
        dense-output stages).
    """

    C: np.ndarray
    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    E3: np.ndarray
    P: np.ndarray
    A_extra: np.ndarray
    C_extra: np.ndarray
    error_order: int
    kind: int


def _c(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


#: Dormand-Prince 5(4), the tableau of :class:`scipy.integrate.RK45`.
DOPRI5 = Tableau(_c(RK45.C), _c(RK45.A), _c(RK45.B), _c(RK45.E), np.zeros(7), _c(RK45.P),
                 np.zeros((0, 0)), np.zeros(0), 4, 0)
_NS = _dop.N_STAGES
#: Dormand-Prince 8(5,3), the tableau of :class:`scipy.integrate.DOP853`.
DOP853 = Tableau(_c(_dop.C[:_NS]), _c(_dop.A[:_NS, :_NS]), _c(_dop.B), _c(_dop.E5),
                 _c(_dop.E3), _c(_dop.D), _c(_dop.A[_NS + 1:]), _c(_dop.C[_NS + 1:]), 7, 1)
#: Tableaus by method name.
TABLEAUS: dict[str, Tableau] = {"dopri5": DOPRI5, "dop853": DOP853}


class Status(IntEnum):
    """Why :func:`integrate` stopped."""

    SUCCESS = 0  #: reached the end of the interval
    STEP_TOO_SMALL = 1  #: the step became smaller than the resolution of t
    RHS_FAILED = 2  #: the right-hand side was singular or not finite at a step
    POST_FAILED = 3  #: the post-step map (projection) did not converge
    MAX_STEPS = 4  #: the step limit (accepted plus rejected) was reached
    OUTPUT_MISSED = 5  #: not every requested output time was reached
    DIVERGED = 6  #: a signal left its envelope (set by the run paths)
    WALL_TIME = 7  #: the wall-time limit was reached (set by the run paths)

    @property
    def message(self) -> str:
        """One-line description."""
        return _MESSAGES[self]


_MESSAGES = {
    Status.SUCCESS: "the solver reached the end of the time span",
    Status.STEP_TOO_SMALL: "the step size became smaller than the floating-point resolution of t",
    Status.RHS_FAILED: "the right-hand side was singular or not finite",
    Status.POST_FAILED: "the projection onto the constraint manifold did not converge",
    Status.MAX_STEPS: "the maximum number of steps was exceeded",
    Status.OUTPUT_MISSED: "not every output time of t_eval was reached",
    Status.DIVERGED: "a signal left its envelope",
    Status.WALL_TIME: "the wall-time limit was reached",
}


class IntegratorResult(NamedTuple):
    """What :func:`integrate` returns.

    Attributes
    ----------
    t : numpy.ndarray, shape (n_out,)
        Output times: ``t_eval``, or ``t0`` and every accepted step if it was empty.
    y : numpy.ndarray, shape (n_out, n)
        States at ``t``.
    status : Status
        Why it stopped.
    t_end : float
        Time reached (``t1`` on success; the last accepted time otherwise; never NaN).
    y_end : numpy.ndarray, shape (n,)
        State at ``t_end``.
    h_next : float
        Step size proposed for a continuation.
    nfev, nsteps, n_rejected, n_post : int
        Right-hand-side evaluations, accepted and rejected steps, post-map iterations.
    """

    t: np.ndarray
    y: np.ndarray
    status: Status
    t_end: float
    y_end: np.ndarray
    h_next: float
    nfev: int
    nsteps: int
    n_rejected: int
    n_post: int


@njit(cache=True)
def _norm(x):
    """RMS norm as scipy's ``common.norm``: ``|x|_2 / sqrt(n)``, with BLAS ``dot``."""
    return np.sqrt(np.dot(x, x)) / x.shape[0] ** 0.5


@njit(cache=True)
def _no_post(y, args):  # pragma: no cover - compiled
    return 0


@njit(cache=True)
def _combine(K, coef, s, y, h, out, tmp):
    """out = y + h * sum_{j<s} coef[j] K[j], summed by BLAS as scipy's ``rk_step``."""
    np.dot(K[:s].T, coef[:s], tmp)
    for i in range(y.shape[0]):
        out[i] = y[i] + tmp[i] * h


@njit(cache=True)
def _error_norm(tab, K, h, scale, err5, err3):
    # the operations of RungeKutta._estimate_error_norm / DOP853._estimate_error_norm
    n = scale.shape[0]
    np.dot(K.T, tab.E, err5)
    if tab.kind == 0:
        for i in range(n):
            err5[i] = err5[i] * h / scale[i]
        return _norm(err5)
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
def _dense(tab, rhs, args, KX, t, y, ynew, fnew, h, theta, out, F):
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
    # DOP853: the interpolating polynomial F (7, n), built once per step by _dop_prepare
    for i in range(n):
        v = 0.0
        for k in range(F.shape[0] - 1, -1, -1):
            v += F[k, i]
            if (F.shape[0] - 1 - k) % 2 == 0:
                v *= theta
            else:
                v *= 1.0 - theta
        out[i] = v + y[i]


@njit(cache=True)
def _dop_prepare(tab, rhs, args, KX, t, y, ynew, fnew, h, F, ytmp, tmp):
    """Extra stages and the interpolant of a DOP853 step; returns evaluations or -1."""
    n = y.shape[0]
    ns = tab.A.shape[0] + 1
    nev = 0
    for m in range(tab.A_extra.shape[0]):
        s = ns + m
        _combine(KX, tab.A_extra[m], s, y, h, ytmp, tmp)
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


# not cached on disk: the right-hand side is an argument, and numba's cache key of a
# function argument is the dispatcher object of one process, so an entry never hits in
# another process, the index grows with every process, and saving a new entry with
# stale keys in it fails ("ReferenceError: underlying object has vanished")
@njit(cache=False, error_model="numpy")
def _integrate(rhs, post, use_post, tab, y0, t0, t1, t_eval, args, rtol, atol, max_step,
               first_step, max_steps):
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
    dense = t_eval.shape[0] > 0
    cap = t_eval.shape[0] if dense else 1024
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
    ok = rhs(t, y, args, K[0])
    nfev += 1
    if not ok:
        return T_out[:0], Y_out[:0], 2, t, y, h, nfev, nsteps, nrej, npost
    if dense:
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
        d0 = _norm(y / scale)
        d1 = _norm(K[0] / scale)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        h0 = min(h0, interval)
        for i in range(n):
            ytmp[i] = y[i] + h0 * K[0, i]
        rhs(t + h0, ytmp, args, K[1])
        nfev += 1
        d2 = _norm((K[1] - K[0]) / scale) / h0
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
                _combine(K, tab.A[s], s, y, hs, ytmp, tmp)
                ok = rhs(t + tab.C[s] * hs, ytmp, args, K[s])
                nfev += 1
                if not ok:
                    bad = True
                    break
            if not bad:
                _combine(K, tab.B, ns, y, hs, ynew, tmp)
                ok = rhs(t + hs, ynew, args, K[ns])
                nfev += 1
                bad = not ok
            if bad:
                err = np.inf
            else:
                for i in range(n):
                    scale[i] = atol[i] + max(abs(y[i]), abs(ynew[i])) * rtol
                err = _error_norm(tab, K, hs, scale, tmp, tmp2)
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
        if dense and i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
            if tab.kind == 1:
                nev = _dop_prepare(tab, rhs, args, KX, t, y, ynew, fnew, hs, F, ytmp, tmp)
                if nev < 0:
                    status = 2
                    break
                nfev += nev
            while i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
                theta = (t_eval[i_eval] - t) / hs
                _dense(tab, rhs, args, KX, t, y, ynew, fnew, hs, theta, Y_out[n_out], F)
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
            ok = rhs(t, y, args, K[0])
            nfev += 1
            if not ok:
                status = 2
                break
        else:
            K[0] = fnew
        if not dense:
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
        h *= factor
    if status == 0 and dense and n_out != t_eval.shape[0]:
        status = 5
    return T_out[:n_out], Y_out[:n_out], status, t, y, h, nfev, nsteps, nrej, npost


def integrate(rhs, tableau: Tableau, y0, t0: float, t1: float, args, *, rtol: float,
              atol, t_eval=None, max_step: float = np.inf, first_step: float | None = None,
              max_steps: int = 10_000_000, post=None) -> IntegratorResult:
    """Integrate ``y' = rhs(t, y, args)`` from ``t0`` to ``t1`` (compiled loop).

    Arguments are not re-checked here (the simulation front end checks them);
    this is the numerical core.

    Parameters
    ----------
    rhs : numba dispatcher
        ``rhs(t, y, args, dy) -> bool`` (see the module notes).
    tableau : Tableau
        :data:`DOPRI5` or :data:`DOP853`.
    y0 : numpy.ndarray, shape (n,)
        Initial state.
    t0, t1 : float
        Interval, ``t1 > t0``.
    args : tuple
        Passed to ``rhs`` and ``post``.
    rtol : float
        Relative tolerance.
    atol : float or numpy.ndarray, shape (n,)
        Absolute tolerance.
    t_eval : array_like, optional
        Increasing output times in ``[t0, t1]``; default: ``t0`` and every step.
    max_step : float, optional
        Largest step.
    first_step : float, optional
        First step (e.g. ``h_next`` of a previous call); default: chosen as scipy does.
    max_steps : int, optional
        Limit on accepted plus rejected steps.
    post : numba dispatcher, optional
        Post-step map ``post(y, args) -> int`` (in place).

    Returns
    -------
    IntegratorResult
    """
    y0 = np.ascontiguousarray(y0, dtype=float)
    atol = np.array(np.broadcast_to(np.asarray(atol, dtype=float), y0.shape))  # writable
    te = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
    out = _integrate(rhs, _no_post if post is None else post, post is not None, tableau, y0,
                     float(t0), float(t1), te, args, float(rtol), atol,
                     float(max_step), 0.0 if first_step is None else float(first_step),
                     int(max_steps))
    T, Y, status, t_end, y_end, h_next, nfev, nsteps, nrej, npost = out
    return IntegratorResult(T, Y, Status(int(status)), float(t_end), y_end, float(h_next),
                            int(nfev), int(nsteps), int(nrej), int(npost))
