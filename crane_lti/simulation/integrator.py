"""A compiled explicit Runge-Kutta integrator, generic over a compiled right-hand side.

The integrator reproduces :class:`scipy.integrate.RK45` and
:class:`scipy.integrate.DOP853` step for step (same tableaus, read from scipy; same
RMS error norm, safety factor 0.9, step factors in [0.2, 10], initial step of
``scipy.integrate._ivp.common.select_initial_step``, minimum step
``10 |nextafter(t, inf) - t|``, the two embedded estimates of DOP853 and the same
dense output), but runs the whole time loop in numba.

The time loop is written once (:mod:`crane_lti.simulation.loop`) over the right-hand
side, the post-step map and the guard as module globals; :func:`compiled_loop` makes
one compiled loop per such triple. For the package's own right-hand sides the loop is
a generated module in the cache folder, cached on disk by numba, so a new process
(a notebook kernel, a pool worker, a CLI call) loads it in well under a second instead
of compiling it; a right-hand side from elsewhere (a user's, a test's) compiles once
per process. (Passing the right-hand side as a first-class argument, as before, made
every process compile: numba keys such a specialization by the dispatcher object of
one process and refuses to cache a dispatcher passed as a value.)

Interface
---------
The right-hand side is any ``numba.njit`` function::

    @njit
    def rhs(t, y, args, dy) -> bool:   # writes y'(t) into dy; False if not finite

``args`` is anything numba can pass (a tuple of arrays and floats). An optional
post-step map ``post(y, args) -> int`` (in place; returns its iteration count, or -1
on failure) is applied after every accepted step and to every dense output, e.g. a
projection onto a constraint manifold; pass ``post=None`` for none. An optional
guard ``guard(t, y, args, limits) -> bool`` is called on the initial state and after
every accepted step: False stops the run with ``Status.DIVERGED`` there (a divergence
envelope checked at every step, without changing the steps).

:func:`integrate` integrates from ``t0`` to ``t1`` and returns an
:class:`IntegratorResult`. One call is one time interval: to continue from
``t_k`` to ``t_{k+1}`` (a sampled-data loop with an input held in ``args``), call
it again with ``y0 = res.y_end``, ``first_step = res.h_next`` and the output times
in ``(t_k, t_{k+1}]``; the state, the step size and the step statistics carry
over, and only the requested output times are stored (bounded memory).
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
import types
from enum import IntEnum
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.integrate import RK45
from scipy.integrate._ivp import dop853_coefficients as _dop

from crane_lti.cache import loops_dir, note_compiling
from crane_lti.outputs import atomic_write_text
from crane_lti.simulation.rk import no_guard, no_post

__all__ = [
    "Tableau",
    "DOPRI5",
    "DOP853",
    "TABLEAUS",
    "Status",
    "IntegratorResult",
    "integrate",
    "compiled_loop",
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


def _loop_text() -> str:
    text = Path(__file__).with_name("loop.py").read_text(encoding="utf-8")
    for marker in (_FUNCTIONS, _CACHE_OFF):
        if text.count(marker) != 1:  # the copies would silently keep the placeholders
            raise RuntimeError(f"simulation/loop.py must hold the line {marker!r} once")
    return text


def _importable(fn) -> tuple[str, str] | None:
    """``(module, name)`` of a dispatcher defined at the top of a crane_lti module."""
    py = getattr(fn, "py_func", None)
    mod = getattr(py, "__module__", "") or ""
    name = getattr(py, "__name__", "")
    if not mod.startswith("crane_lti.") or getattr(sys.modules.get(mod), name, None) is not fn:
        return None
    return mod, name


def _cached_loop(names: tuple[tuple[str, str], ...]):
    """The loop module of package functions: a generated file, cached by numba."""
    imports = "\n".join(f"from {m} import {n} as {alias}"
                         for (m, n), alias in zip(names, ("rhs", "post", "guard"), strict=True))
    text = _loop_text()
    text = text.replace(_FUNCTIONS, imports).replace(_CACHE_OFF, "CACHE = True")
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    modname = f"crane_lti_loop_{names[0][1]}_{digest}"
    if modname in sys.modules:
        return sys.modules[modname]
    path = loops_dir() / f"{modname}.py"
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        atomic_write_text(path, text)  # other processes may be reading it
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    spec.loader.exec_module(module)
    note_compiling(module.run)  # one line on stderr if this machine has no compiled copy
    return module


def _memory_loop(rhs, post, guard):
    """The loop module of other functions: executed in memory, compiled per process."""
    module = types.ModuleType(f"crane_lti_loop_{getattr(rhs, '__name__', 'rhs')}")
    module.__dict__.update(rhs=rhs, post=post, guard=guard)
    code = _loop_text().replace(_FUNCTIONS, "").replace("from __future__ import annotations", "")
    exec(compile(code, "<crane_lti integrator loop>", "exec"), module.__dict__)  # noqa: S102
    return module


def compiled_loop(rhs, post=None, guard=None):
    """The compiled integrator loop of one right-hand side, post-step map and guard.

    One loop per triple and process (memoized). For functions defined at the top of a
    ``crane_lti`` module the loop is a generated module in the cache folder
    (:func:`crane_lti.cache.loops_dir`) that numba caches on disk, so a new process
    loads it instead of compiling it (if the cache has no copy for this machine, one line
    on stderr says so first, once per process: :func:`crane_lti.cache.note_compiling`);
    for other functions it compiles once per process (see :mod:`crane_lti.simulation.loop`).

    Parameters
    ----------
    rhs : numba dispatcher
        ``rhs(t, y, args, dy) -> bool``.
    post : numba dispatcher, optional
        ``post(y, args) -> int``; default none.
    guard : numba dispatcher, optional
        ``guard(t, y, args, limits) -> bool``; default none.

    Returns
    -------
    numba dispatcher
        ``run(use_post, tableau, y0, t0, t1, t_eval, args, rtol, atol, max_step,
        first_step, max_steps, limits)`` returning the raw tuple of
        :func:`integrate`'s fields.
    """
    post = no_post if post is None else post
    guard = no_guard if guard is None else guard
    key = (rhs, post, guard)
    if key in _LOOPS:
        return _LOOPS[key]
    names = tuple(_importable(f) for f in key)
    if all(n is not None for n in names):
        module = _cached_loop(names)
    else:
        module = _memory_loop(rhs, post, guard)
    _LOOPS[key] = module.run
    return module.run


_FUNCTIONS = "rhs = post = guard = None  # <functions>"
_CACHE_OFF = "CACHE = False  # <cache>"
_LOOPS: dict = {}


def integrate(rhs, tableau: Tableau, y0, t0: float, t1: float, args, *, rtol: float,
              atol, t_eval=None, max_step: float = np.inf, first_step: float | None = None,
              max_steps: int = 10_000_000, post=None, guard=None,
              limits=None) -> IntegratorResult:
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
    guard : numba dispatcher, optional
        ``guard(t, y, args, limits) -> bool``: False stops the run with
        :attr:`Status.DIVERGED` at that time (``t_end``, ``y_end``). Called on the
        initial state and after every accepted step (after ``post``); it does not
        change the steps taken.
    limits : numpy.ndarray, optional
        Passed to ``guard`` (e.g. the envelope's bounds).

    Returns
    -------
    IntegratorResult
    """
    y0 = np.ascontiguousarray(y0, dtype=float)
    atol = np.array(np.broadcast_to(np.asarray(atol, dtype=float), y0.shape))  # writable
    te = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval, dtype=float)
    lim = np.zeros(0) if limits is None else np.ascontiguousarray(limits, float)
    run = compiled_loop(rhs, post, guard)
    out = run(post is not None, tableau, y0, float(t0), float(t1), te, args, float(rtol), atol,
              float(max_step), 0.0 if first_step is None else float(first_step),
              int(max_steps), lim)
    T, Y, status, t_end, y_end, h_next, nfev, nsteps, nrej, npost = out
    return IntegratorResult(T, Y, Status(int(status)), float(t_end), y_end, float(h_next),
                            int(nfev), int(nsteps), int(nrej), int(npost))
