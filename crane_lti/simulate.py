"""One simulation call for the dependent (9-coordinate) and the reduced models.

:func:`simulate` integrates either

* a :class:`~crane_lti.dependent.DependentModel` (state ``(q, qd)``, 18 values), with
  Baumgarte stabilization of the 14 x 14 system (1.104) and/or projection onto the
  constraint manifold after every step, or
* a :class:`~crane_lti.nonlinear.CraneModel` (reduced, with or without ``lock_s``),

and returns a :class:`SimulationResult` with names, that saves to npz/CSV and plots
the report's figures 1.1-1.3.

Integrators
-----------
``method="dopri5"`` is a compiled (numba) adaptive Dormand-Prince 5(4) integrator with
the same tableau, error norm, step-size control and 4th-order dense output as
:class:`scipy.integrate.RK45`, running the whole time loop without Python. It needs
open-loop inputs, which it samples once on a uniform grid (``input_dt``, default
2 ms) and interpolates linearly (exact for ramps whose corners lie on the grid,
``O(input_dt^2 u'')`` for smooth inputs). The inputs are also evaluated at the grid
midpoints: if the interpolation errs there by more than ``INPUT_TOL`` (1e-3) of the
inputs' magnitude (a step, a kink off the grid, an under-resolved oscillation),
``"auto"`` runs scipy's RK45 with the exact inputs instead and ``"dopri5"`` raises.
The interpolation error is in ``stats["input_interp_error"]`` and the inputs recorded
in the result are those applied.
``"RK45"``, ``"DOP853"``, ``"Radau"``, ``"BDF"`` and ``"LSODA"`` use
:func:`scipy.integrate.solve_ivp` with the compiled right-hand side and the Python
input callable evaluated exactly, which is also the path for closed-loop inputs
``u(t, x)``. ``method="auto"`` (default) picks ``"dopri5"`` when it can (dependent
model, open-loop inputs) and ``"RK45"`` otherwise.
"""

from __future__ import annotations

import csv
import inspect
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit
from scipy.integrate import RK45, solve_ivp

from .dependent import (
    CONSTRAINTS,
    DEPENDENT_COORDS,
    MULTIPLIER_UNITS,
    MULTIPLIERS,
    DependentModel,
    _batch_eval,
    _check_baumgarte,
    _project,
    _rhs,
    _to_reduced,
)
from .errors import SimulationError
from .geometry import COORDS, INPUTS, POINTS, Kinematics
from .linearize import LinearPlant
from .nonlinear import CraneModel
from .validation import check_names

__all__ = [
    "METHODS",
    "STABILIZATIONS",
    "SimulationError",
    "SimulationResult",
    "simulate",
    "seed_initial_state",
    "seed_scenario_results",
    "seed_scenario_simulation",
    "compare_stabilizations",
    "PROBLEM2_EQUILIBRIUM",
]

#: Accepted values of ``method``.
METHODS: tuple[str, ...] = ("auto", "dopri5", "RK45", "DOP853", "Radau", "BDF", "LSODA")
#: Accepted values of ``stabilization`` (dependent model only).
STABILIZATIONS: tuple[str, ...] = ("baumgarte", "projection", "both", "none")
_SCIPY_METHODS = METHODS[2:]


# =================================================================================
# Compiled Dormand-Prince 5(4) loop for the dependent model
# =================================================================================
_C = np.ascontiguousarray(RK45.C, dtype=float)
_A = np.ascontiguousarray(RK45.A, dtype=float)
_B = np.ascontiguousarray(RK45.B, dtype=float)
_E = np.ascontiguousarray(RK45.E, dtype=float)
_PD = np.ascontiguousarray(RK45.P, dtype=float)  # dense output, (7, 4)

_STATUS = {
    0: "the solver reached the end of the time span",
    1: "the step size became smaller than the floating-point resolution of t",
    2: "the right-hand side was singular or not finite",
    3: "the projection onto the constraint manifold did not converge",
    4: "the maximum number of steps was exceeded",
    5: "not every output time of t_eval was reached",
}


@njit(cache=True)
def _u_at(t, tu0, dtu, U, out):
    """Linear interpolation of inputs sampled on a uniform grid."""
    n = U.shape[0]
    x = (t - tu0) / dtu
    i = int(math.floor(x))
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    w = x - i
    for j in range(U.shape[1]):
        out[j] = (1.0 - w) * U[i, j] + w * U[i + 1, j]


@njit(cache=True)
def _f(t, y, tu0, dtu, U, P, alpha, beta, dy, u):
    _u_at(t, tu0, dtu, U, u)
    return _rhs(y, u, P, alpha, beta, dy)


@njit(cache=True)
def _rms(v, scale):
    acc = 0.0
    for i in range(v.shape[0]):
        r = v[i] / scale[i]
        acc += r * r
    return math.sqrt(acc / v.shape[0])


@njit(cache=True, error_model="numpy")
def _dopri5(y0, t0, t1, t_eval, tu0, dtu, U, P, alpha, beta, project, proj_tol,
            rtol, atol, max_step, first_step, max_steps):
    """Integrate the dependent model; returns outputs, status and statistics."""
    n = y0.shape[0]
    u = np.empty(U.shape[1])
    K = np.empty((7, n))
    y = y0.copy()
    ytmp = np.empty(n)
    ynew = np.empty(n)
    scale = np.empty(n)
    errv = np.empty(n)
    dense = t_eval.shape[0] > 0
    cap = t_eval.shape[0] if dense else 1024
    T_out = np.empty(cap)
    Y_out = np.empty((cap, n))
    n_out = 0
    i_eval = 0
    nfev = 0
    nsteps = 0
    nrej = 0
    nproj = 0
    t = t0
    status = 0
    if project:
        if _project(y, P, proj_tol, 50) < 0:
            return T_out[:0], Y_out[:0], 3, t, nfev, nsteps, nrej, nproj
    ok = _f(t, y, tu0, dtu, U, P, alpha, beta, K[0], u)
    nfev += 1
    if not ok:
        return T_out[:0], Y_out[:0], 2, t, nfev, nsteps, nrej, nproj
    # outputs at t0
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
    # initial step (Hairer, Norsett & Wanner; as scipy's select_initial_step)
    if first_step > 0.0:
        h = first_step
    else:
        for i in range(n):
            scale[i] = atol[i] + abs(y[i]) * rtol
        d0 = _rms(y, scale)
        d1 = _rms(K[0], scale)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        h0 = min(h0, interval)
        for i in range(n):
            ytmp[i] = y[i] + h0 * K[0, i]
        ok = _f(t + h0, ytmp, tu0, dtu, U, P, alpha, beta, K[1], u)
        nfev += 1
        for i in range(n):
            errv[i] = K[1, i] - K[0, i]
        d2 = _rms(errv, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** 0.2
        h = min(100.0 * h0, h1)
    h = min(h, interval, max_step)
    eps = np.finfo(np.float64).eps
    while t < t1:
        if nsteps + nrej >= max_steps:
            status = 4
            break
        min_step = 10.0 * eps * max(abs(t), abs(t1))
        if not h >= min_step:  # also catches a NaN step
            status = 1
            break
        if h > max_step:
            h = max_step
        last = False
        if t + h > t1 or t1 - (t + h) < min_step:
            h = t1 - t
            last = True
        rejected = False
        while True:
            # stages 2..6
            bad = False
            for s in range(1, 6):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += _A[s, j] * K[j, i]
                    ytmp[i] = y[i] + h * acc
                ok = _f(t + _C[s] * h, ytmp, tu0, dtu, U, P, alpha, beta, K[s], u)
                nfev += 1
                if not ok:
                    bad = True
                    break
            if not bad:
                for i in range(n):
                    acc = 0.0
                    for j in range(6):
                        acc += _B[j] * K[j, i]
                    ynew[i] = y[i] + h * acc
                ok = _f(t + h, ynew, tu0, dtu, U, P, alpha, beta, K[6], u)
                nfev += 1
                bad = not ok
            if bad:
                err = np.inf
            else:
                for i in range(n):
                    acc = 0.0
                    for j in range(7):
                        acc += _E[j] * K[j, i]
                    errv[i] = h * acc
                    scale[i] = atol[i] + max(abs(y[i]), abs(ynew[i])) * rtol
                err = _rms(errv, scale)
            if err < 1.0:
                if err == 0.0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * err ** -0.2)
                if rejected:
                    factor = min(1.0, factor)
                break
            nrej += 1
            rejected = True
            last = False
            if not np.isfinite(err):
                h *= 0.2
            else:
                h *= max(0.2, 0.9 * err ** -0.2)
            if not h >= min_step:
                status = 1 if not bad else 2
                break
        if status != 0:
            break
        t_new = t1 if last else t + h
        # dense output at requested times in (t, t_new]
        if dense:
            while i_eval < t_eval.shape[0] and t_eval[i_eval] <= t_new:
                theta = (t_eval[i_eval] - t) / h
                for i in range(n):
                    acc = 0.0
                    for j in range(7):
                        kj = K[j, i]
                        acc += kj * theta * (_PD[j, 0] + theta * (_PD[j, 1] + theta * (
                            _PD[j, 2] + theta * _PD[j, 3])))
                    Y_out[n_out, i] = y[i] + h * acc
                T_out[n_out] = t_eval[i_eval]
                if project:
                    if _project(Y_out[n_out], P, proj_tol, 50) < 0:
                        status = 3
                        break
                n_out += 1
                i_eval += 1
            if status != 0:
                break
        y[:] = ynew
        t = t_new
        nsteps += 1
        if project:
            it = _project(y, P, proj_tol, 50)
            if it < 0:
                status = 3
                break
            nproj += it
            ok = _f(t, y, tu0, dtu, U, P, alpha, beta, K[0], u)
            nfev += 1
            if not ok:
                status = 2
                break
        else:
            K[0] = K[6]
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
    return T_out[:n_out], Y_out[:n_out], status, t, nfev, nsteps, nrej, nproj


#: Largest relative midpoint error of the linear input interpolation of ``"dopri5"``.
INPUT_TOL = 1e-3


def _interpolation_error(inp, TU: np.ndarray, U: np.ndarray) -> float:
    """Relative error of linear interpolation at the midpoints of the input grid."""
    if U.shape[0] < 2:
        return 0.0
    mid = 0.5 * (TU[:-1] + TU[1:])
    err = np.max(np.abs(inp.sample(mid) - (0.5 * U[:-1] + 0.5 * U[1:])), axis=0)
    scale = np.maximum(np.max(np.abs(U), axis=0), 1e-300)
    return float(np.max(np.where(err > 0, err / scale, 0.0)))


@njit(cache=True)
def _sample_inputs(T, tu0, dtu, U):
    out = np.empty((T.shape[0], U.shape[1]))
    for k in range(T.shape[0]):
        _u_at(T[k], tu0, dtu, U, out[k])
    return out


# =================================================================================
# Result
# =================================================================================
@dataclass
class SimulationResult:
    """A simulated trajectory with names.

    Attributes
    ----------
    t : numpy.ndarray, shape (n_t,)
        Times [s].
    q, qdot, qddot : numpy.ndarray, shape (n_t, n)
        Coordinates named by ``coords``, their rates and accelerations.
    coords : tuple of str
        ``x1 .. th3`` (dependent) or ``y1, th1, th2[, s]`` (reduced).
    u : numpy.ndarray, shape (n_t, 4)
        Inputs applied (Fw1, Fw2, M, F).
    lam : numpy.ndarray or None, shape (n_t, 5)
        Lagrange multipliers (dependent model), named by ``multipliers`` with
        ``multiplier_units``; sign convention of (1.85).
    h, hdot : numpy.ndarray or None, shape (n_t, 5)
        Constraint values ``h(q(t))`` and rates ``W^T qdot`` (dependent model).
    reduced : numpy.ndarray, shape (n_t, 8)
        ``(y1, th1, th2, s)`` and rates, for either model (a locked s is constant).
    model : str
        ``"dependent"`` or ``"reduced"``.
    stats : dict
        ``nfev`` (right-hand-side evaluations), ``nsteps``, ``nrejected``,
        ``wall_time_s`` (input sampling and integration; not compilation or
        post-processing), ``method``, ``rtol``, ``atol``, ``max_step``,
        ``stabilization``, ``alpha``, ``beta``, ``input_dt``, ``message``.
    params : CraneParams
        Parameters of the model simulated.
    inputs : tuple of str
        Input names ``(Fw1, Fw2, M, F)``.
    multipliers, multiplier_units : tuple of str
        Multiplier names and units (dependent model).
    reduced_coords : tuple of str
        ``(y1, th1, th2, s)``, the names of the first four columns of ``reduced``.

    Notes
    -----
    ``result["th2"]``, ``result["lambda_Ax"]``, ``result["M"]``, ``result["xP"]``,
    ``result["h5"]``, ``result["s_dot"]`` ... return one signal; see :meth:`names`.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    coords: tuple[str, ...]
    u: np.ndarray
    reduced: np.ndarray
    model: str
    stats: dict
    params: object = field(repr=False)
    lam: np.ndarray | None = None
    h: np.ndarray | None = None
    hdot: np.ndarray | None = None
    inputs: tuple[str, ...] = INPUTS
    multipliers: tuple[str, ...] = MULTIPLIERS
    multiplier_units: tuple[str, ...] = MULTIPLIER_UNITS
    reduced_coords: tuple[str, ...] = COORDS

    # ------------------------------------------------------------------ signals
    @property
    def max_abs_h(self) -> float:
        """``max_t max_i |h_i(q(t))|`` (nan for the reduced model)."""
        return float(np.max(np.abs(self.h))) if self.h is not None else float("nan")

    @property
    def h_norm(self) -> np.ndarray | None:
        """``|h(q(t))|`` (Euclidean) at each time, or None."""
        return None if self.h is None else np.linalg.norm(self.h, axis=1)

    def names(self) -> tuple[str, ...]:
        """Every signal name that ``result[name]`` accepts."""
        own = self.coords + tuple(c + "_dot" for c in self.coords)
        own += tuple(c + "_ddot" for c in self.coords)
        red = tuple(c for c in COORDS + tuple(c + "_dot" for c in COORDS) if c not in own)
        pts = tuple(f"{c}{p}" for p in POINTS for c in ("x", "y"))
        extra = self.inputs + pts
        if self.lam is not None:
            extra += self.multipliers + CONSTRAINTS + tuple(c + "_dot" for c in CONSTRAINTS)
        return own + red + extra

    def __iter__(self):
        """Unpack like python-control's time responses: ``t, q = result``."""
        return iter((self.t, self.q))

    def __contains__(self, name: object) -> bool:
        return name == "t" or name in self.names()

    def __getitem__(self, name: str) -> np.ndarray:
        """Time history of a named signal (``"t"``, coordinates, rates, inputs, points,
        multipliers, constraints), shape (n_t,); arrays are time-major.

        Parameters
        ----------
        name : str
            A name of :meth:`names` or ``"t"``.
        """
        if name == "t":
            return self.t
        check_names(name, self.names(), "signal")
        if name in self.coords:
            return self.q[:, self.coords.index(name)]
        if name.endswith("_ddot") and name[:-5] in self.coords:
            return self.qddot[:, self.coords.index(name[:-5])]
        if name.endswith("_dot") and name[:-4] in self.coords:
            return self.qdot[:, self.coords.index(name[:-4])]
        red = COORDS + tuple(c + "_dot" for c in COORDS)
        if name in red:
            return self.reduced[:, red.index(name)]
        if name in self.inputs:
            return self.u[:, self.inputs.index(name)]
        if name in self.multipliers:
            return self.lam[:, self.multipliers.index(name)]
        if name in CONSTRAINTS:
            return self.h[:, CONSTRAINTS.index(name)]
        if name.endswith("_dot") and name[:-4] in CONSTRAINTS:
            return self.hdot[:, CONSTRAINTS.index(name[:-4])]
        pos = self.point_positions([name[1:]])
        return pos[:, 0, "xy".index(name[0])]

    def point_positions(self, names: Sequence[str] | None = None) -> np.ndarray:
        """Positions (n_t, n_points, 2) of named points from ``(y1, th1, th2, s)``.

        Parameters
        ----------
        names : sequence of str, optional
            Points of :data:`crane_lti.geometry.POINTS` (default: all).
        """
        return Kinematics(self.params).positions(self.reduced[:, :4], names)

    # ------------------------------------------------------------------ output
    def columns(self) -> dict[str, np.ndarray]:
        """All stored signals as ``{name: (n_t,) array}``, starting with ``t``."""
        out = {"t": self.t}
        for name in self.names():
            if name[:1] in "xy" and name[1:] in POINTS and name not in self.coords:
                continue
            out[name] = self[name]
        return out

    def save(self, path: str | Path) -> Path:
        """Save to ``.npz`` (arrays and statistics) or ``.csv`` (one column per signal).

        Parameters
        ----------
        path : str or Path
            File name; the suffix chooses the format.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        ValueError
            If the suffix is neither ``.npz`` nor ``.csv``.
        """
        path = Path(path)
        cols = self.columns()
        if path.suffix == ".npz":
            stats = {f"stats_{k}": np.asarray(v if v is not None else np.nan)
                     for k, v in self.stats.items()}
            np.savez(path, **cols, **stats, model=np.asarray(self.model),
                     coords=np.asarray(self.coords))
        elif path.suffix == ".csv":
            names = list(cols)
            data = np.column_stack([cols[n] for n in names])
            with path.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(names)
                w.writerows(data.tolist())
        else:
            raise ValueError(f"path must end in .npz or .csv, got {path.name!r}")
        return path

    def plot(self, kind: str = "coordinates", **kwargs):
        """Plot figure 1.1 (``"coordinates"``), 1.2 (``"multipliers"``) or 1.3
        (``"constraints"``); see :mod:`crane_lti.plotting.simulation`.

        Parameters
        ----------
        kind : str, optional
            Which figure.
        **kwargs
            Passed to the plotting function (``plot_coordinates(overlay=, labels=)``,
            ``plot_constraints(log=)``).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .plotting import simulation as sp

        funcs = {"coordinates": sp.plot_coordinates, "multipliers": sp.plot_multipliers,
                 "constraints": sp.plot_constraints}
        check_names(kind, tuple(funcs), "plot kind")
        return funcs[kind](self, **kwargs)


# =================================================================================
# Input handling
# =================================================================================
def _arity(fn: Callable) -> int:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return 1
    req = [p for p in sig.parameters.values()
           if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty]
    if any(p.kind == p.VAR_POSITIONAL for p in sig.parameters.values()):
        return max(len(req), 1)
    return len(req)


class _Inputs:
    """Normalized inputs: ``value(t, x) -> (4,)`` plus vectorized sampling."""

    def __init__(self, inputs, feedback: bool | None) -> None:
        self.const = None
        self.fn = None
        self.parts = None
        if inputs is None:
            self.const = np.zeros(4)
            self.feedback = False
        elif callable(inputs):
            self.fn = inputs
            ar = _arity(inputs)
            if feedback is None:
                if ar not in (1, 2):
                    raise TypeError(
                        "inputs must be a callable u(t) or u(t, x); got a callable with "
                        f"{ar} required arguments"
                    )
                feedback = ar == 2
            self.feedback = bool(feedback)
        elif isinstance(inputs, Mapping):
            check_names(list(inputs), INPUTS, "input")
            self.parts = {}
            for name, v in inputs.items():
                if callable(v):
                    self.parts[INPUTS.index(name)] = v
                else:
                    try:
                        fv = float(v)
                    except (TypeError, ValueError):
                        raise TypeError(
                            f"inputs[{name!r}] must be a number or a callable of t, got {v!r}"
                        ) from None
                    if not np.isfinite(fv):
                        raise ValueError(f"inputs[{name!r}] must be finite, got {v!r}")
                    self.parts[INPUTS.index(name)] = fv
            self.feedback = False
        else:
            arr = np.asarray(inputs, dtype=float)
            if arr.shape != (4,):
                raise ValueError(
                    "inputs must be None, a callable u(t) or u(t, x), a dict "
                    f"{{name: value or u(t)}} or constant values of shape (4,); got shape "
                    f"{arr.shape}"
                )
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"inputs contains non-finite values: {arr.tolist()}")
            self.const = arr
            self.feedback = False
        if feedback and self.fn is None:
            raise ValueError("feedback=True needs inputs to be a callable u(t, x)")

    @staticmethod
    def _check(val, t) -> np.ndarray:
        arr = np.asarray(val, dtype=float)
        if arr.shape != (4,):
            raise ValueError(
                f"inputs must return shape (4,) (Fw1, Fw2, M, F) at a time t, got shape "
                f"{arr.shape} at t={t}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"inputs returned non-finite values {arr.tolist()} at t={t}")
        return arr

    def value(self, t: float, x: np.ndarray | None = None) -> np.ndarray:
        if self.const is not None:
            return self.const
        if self.parts is not None:
            out = np.zeros(4)
            for j, v in self.parts.items():
                out[j] = v(t) if callable(v) else v
            return self._check(out, t)
        if self.feedback:
            return self._check(self.fn(t, x), t)
        return self._check(self.fn(t), t)

    def sample(self, T: np.ndarray) -> np.ndarray:
        """Open-loop values at times T -> (len(T), 4), vectorized when possible."""
        if self.const is not None:
            return np.tile(self.const, (T.size, 1))
        try:
            if self.parts is not None:
                out = np.zeros((T.size, 4))
                for j, v in self.parts.items():
                    out[:, j] = np.broadcast_to(v(T) if callable(v) else v, T.shape)
            else:
                out = np.asarray(self.fn(T), dtype=float)
            if out.shape != (T.size, 4):
                raise ValueError
        except Exception:  # not vectorized: evaluate one time at a time
            out = np.array([self.value(float(t)) for t in T])
        bad = ~np.all(np.isfinite(out), axis=1)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise ValueError(f"inputs returned non-finite values {out[k].tolist()} at t={T[k]}")
        return out


# =================================================================================
# simulate
# =================================================================================
def _check_span(t_span) -> tuple[float, float]:
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be (t0, t1) in s, got {t_span!r}") from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        raise ValueError(f"t_span must be finite with t1 > t0, got {t_span!r}")
    return t0, t1


def _check_positive(name: str, v, allow_inf: bool = False, allow_zero: bool = False) -> float:
    try:
        fv = float(v)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {v!r}") from None
    ok = (fv >= 0 if allow_zero else fv > 0) and (np.isfinite(fv) or (allow_inf and fv == np.inf))
    if not ok:
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {rng}{' (inf allowed)' if allow_inf else ''}, got {v!r}")
    return fv


def _initial_dependent(model: DependentModel, x0, project_initial: bool, tol: float):
    x0 = np.asarray(x0, dtype=float)
    if x0.shape == (8,):
        if not np.all(np.isfinite(x0)):
            raise ValueError("x0 contains non-finite values")
        return model.from_reduced(x0[:4], x0[4:])
    if x0.shape != (18,):
        raise ValueError(
            "x0 must have shape (8,) (y1, th1, th2, s and rates) or (18,) (dependent q, "
            f"qdot) for a DependentModel, got shape {x0.shape}"
        )
    if not np.all(np.isfinite(x0)):
        raise ValueError("x0 contains non-finite values")
    if project_initial:
        return model.project(x0)
    h = model.constraints(x0[:9])
    hd = model.constraint_jacobian(x0[:9]) @ x0[9:]
    err = max(float(np.max(np.abs(h))), float(np.max(np.abs(hd))))
    if err > tol:
        raise ValueError(
            f"x0 is not consistent with the constraints: max |h| = {np.max(np.abs(h)):.3e}, "
            f"max |W^T qdot| = {np.max(np.abs(hd)):.3e} > consistency_tol = {tol:g}; pass "
            "project_initial=True to project it, or give reduced coordinates (shape (8,))"
        )
    return x0.copy()


_WARM = {"done": False}


def _warmup(model: DependentModel) -> None:
    """Compile (or load from cache) the integrator once per process."""
    if _WARM["done"]:
        return
    y0 = model.from_reduced(np.array([0.0, 0.0, 0.0, 20.0]))
    U = np.zeros((2, 4))
    for proj in (False, True):
        _dopri5(y0, 0.0, 1e-3, np.empty(0), 0.0, 1e-3, U, model._P, 10.0, 1.0, proj, 1e-12,
                1e-6, np.full(18, 1e-6), np.inf, 0.0, 100)
        _dopri5(y0, 0.0, 1e-3, np.array([0.0, 1e-3]), 0.0, 1e-3, U, model._P, 10.0, 1.0, proj,
                1e-12, 1e-6, np.full(18, 1e-6), np.inf, 0.0, 100)
    _WARM["done"] = True


def simulate(
    model: DependentModel | CraneModel | LinearPlant,
    t_span: tuple[float, float],
    x0,
    inputs=None,
    *,
    method: str = "auto",
    rtol: float = 1e-8,
    atol: float | Sequence[float] = 1e-8,
    max_step: float = np.inf,
    first_step: float | None = None,
    t_eval=None,
    stabilization: str | None = None,
    alpha: float = 10.0,
    beta: float = 1.0,
    project_initial: bool = False,
    consistency_tol: float = 1e-8,
    projection_tol: float = 1e-12,
    input_dt: float = 2e-3,
    feedback: bool | None = None,
    max_steps: int = 10_000_000,
) -> SimulationResult:
    """Simulate the dependent or the reduced model.

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The 9-coordinate model, or the reduced model (any ``lock_s``).
    t_span : (float, float)
        Start and end time [s].
    x0 : array_like
        Initial state. For a :class:`CraneModel`: its state (q, qd), shape (2n,). For a
        :class:`DependentModel`: either reduced ``(y1, th1, th2, s, rates)`` (shape
        (8,), mapped to a consistent dependent state) or dependent ``(q, qdot)``
        (shape (18,)), which must satisfy the constraints (see ``consistency_tol``)
        unless ``project_initial`` is True.
    inputs : None, callable, dict or array_like, optional
        ``(Fw1, Fw2, M, F)``: zero (None), constants (shape (4,)), a callable ``u(t)``
        (open loop; vectorized over t if possible), a callable ``u(t, x)`` (closed loop;
        ``x`` is the reduced state ``(y1, th1, th2, s, rates)``, or the
        :class:`CraneModel`'s own state), or a dict ``{name: number or u_name(t)}``
        with the missing inputs zero.
    method : str, optional
        One of :data:`METHODS`; see the module notes. Default ``"auto"``.
    rtol : float, optional
        Relative tolerance (> 0).
    atol : float or array_like, optional
        Absolute tolerance (> 0), scalar or one per state.
    max_step : float, optional
        Largest step [s] (> 0, inf allowed).
    first_step : float, optional
        First step [s]; chosen automatically if omitted.
    t_eval : array_like, optional
        Output times inside ``t_span``, increasing; default: every accepted step.
    stabilization : str, optional
        Dependent model only: ``"baumgarte"`` (default), ``"projection"`` (no Baumgarte
        terms; positions and velocities projected onto the constraint manifold after
        every step and at every output time), ``"both"`` or ``"none"``.
    alpha, beta : float, optional
        Baumgarte parameters of (1.101) (defaults 10 and 1; >= 0).
    project_initial : bool, optional
        Project an inconsistent dependent x0 onto the constraints instead of raising.
    consistency_tol : float, optional
        Largest ``|h|`` and ``|W^T qdot|`` accepted in a dependent x0.
    projection_tol : float, optional
        Position tolerance ``max |h|`` of the projection.
    input_dt : float, optional
        Sampling interval of open-loop inputs for ``method="dopri5"`` [s] (linear
        interpolation in between, checked at the midpoints against ``INPUT_TOL``;
        see the module notes).
    feedback : bool, optional
        Force the callable ``inputs`` to be treated as ``u(t, x)`` (True) or ``u(t)``
        (False); default: from its number of required arguments.
    max_steps : int, optional
        Step limit of ``"dopri5"`` (accepted plus rejected).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        If the solver fails; with its message and the time reached.
    ValueError, TypeError
        For a bad argument; the message names it and the accepted values.

    Examples
    --------
    >>> from crane_lti.dependent import DependentModel
    >>> from crane_lti.scenarios import seed_inputs
    >>> from crane_lti.simulate import seed_initial_state, simulate
    >>> dm = DependentModel()
    >>> x0 = seed_initial_state()
    >>> res = simulate(dm, (0.0, 10.0), x0, seed_inputs(), t_eval=np.arange(0.0, 10.5, 1.0))
    >>> res.q.shape, res.lam.shape
    ((11, 9), (11, 5))
    """
    if isinstance(model, DependentModel):
        kind = "dependent"
    elif isinstance(model, CraneModel | LinearPlant):
        kind = "reduced"
    else:
        raise TypeError(
            "model must be a DependentModel, a CraneModel or a LinearPlant, got "
            f"{type(model).__name__}"
        )
    check_names(method, METHODS, "method")
    if stabilization is not None:
        check_names(stabilization, STABILIZATIONS, "stabilization")
    t0, t1 = _check_span(t_span)
    rtol = _check_positive("rtol", rtol)
    if rtol < 100 * np.finfo(float).eps:
        raise ValueError(f"rtol must be >= {100 * np.finfo(float).eps:.2e} (100 eps), got {rtol!r}")
    atol_arr = np.asarray(atol, dtype=float)
    n_state = 18 if kind == "dependent" else 2 * model.n
    if atol_arr.ndim == 0:
        atol_arr = np.full(n_state, float(atol_arr))
    if atol_arr.shape != (n_state,) or not np.all(np.isfinite(atol_arr)) or np.any(atol_arr <= 0):
        raise ValueError(f"atol must be a number > 0 or {n_state} of them, got {atol!r}")
    max_step = _check_positive("max_step", max_step, allow_inf=True)
    if first_step is not None:
        first_step = _check_positive("first_step", first_step)
    alpha, beta = _check_baumgarte(alpha, beta)
    input_dt = _check_positive("input_dt", input_dt)
    consistency_tol = _check_positive("consistency_tol", consistency_tol)
    projection_tol = _check_positive("projection_tol", projection_tol)
    if not isinstance(max_steps, int | np.integer) or max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
            raise ValueError("t_eval must be a non-empty 1-D array of finite times")
        if np.any(np.diff(t_eval) <= 0):
            raise ValueError("t_eval must be strictly increasing")
        if t_eval[0] < t0 or t_eval[-1] > t1:
            raise ValueError(f"t_eval must lie within t_span = ({t0}, {t1})")
    inp = _Inputs(inputs, feedback)

    if kind == "reduced":
        if stabilization is not None:
            raise ValueError(
                "stabilization applies to the DependentModel only; leave it None for a "
                "CraneModel"
            )
        if method == "dopri5":
            raise ValueError(
                "method='dopri5' (compiled) is for the DependentModel; for a CraneModel use "
                f"one of {', '.join(_SCIPY_METHODS)} (or 'auto')"
            )
        return _simulate_reduced(model, (t0, t1), x0, inp, "RK45" if method == "auto" else method,
                                 rtol, atol_arr, max_step, first_step, t_eval)

    x0d = _initial_dependent(model, x0, project_initial, consistency_tol)
    if stabilization is None:
        stabilization = "baumgarte"
    project = stabilization in ("projection", "both")
    a, b = (alpha, beta) if stabilization in ("baumgarte", "both") else (0.0, 0.0)
    auto = method == "auto"
    if auto:
        method = "RK45" if inp.feedback else "dopri5"
    if inp.feedback and method == "dopri5":
        raise ValueError(
            "closed-loop inputs u(t, x) need a scipy method "
            f"({', '.join(_SCIPY_METHODS)}); method='dopri5' takes open-loop inputs u(t)"
        )
    if project and method != "dopri5":
        raise ValueError(
            f"stabilization={stabilization!r} needs method='dopri5' (projection after each "
            f"step); got method={method!r}"
        )
    stats = dict(method=method, rtol=rtol, atol=atol if np.ndim(atol) == 0 else list(atol_arr),
                 max_step=max_step, stabilization=stabilization, alpha=alpha, beta=beta,
                 input_dt=None)
    P = model._P
    if method == "dopri5":
        _warmup(model)
        tic = time.perf_counter()  # input sampling and integration
        n_u = max(int(math.ceil((t1 - t0) / input_dt)), 1) + 1
        TU = np.linspace(t0, t1, n_u)
        U = np.ascontiguousarray(inp.sample(TU))
        dtu = (t1 - t0) / (n_u - 1)
        interp_err = _interpolation_error(inp, TU, U)
        if interp_err > INPUT_TOL:
            msg = (f"the inputs are not resolved by linear interpolation on a {dtu:.3g} s "
                   f"grid: relative error {interp_err:.2e} > {INPUT_TOL:g} at the midpoints "
                   "(a step or kink off the grid?)")
            if not auto or project:
                raise ValueError(msg + "; pass a smaller input_dt or a scipy method, e.g. "
                                 "method='RK45' with max_step below the input's time scale")
            method = "RK45"
            stats.update(method=method, input_check=msg + "; ran scipy RK45 with exact inputs")
    if method == "dopri5":
        te = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval)
        T, Y, status, t_r, nfev, nsteps, nrej, nproj = _dopri5(
            np.ascontiguousarray(x0d), t0, t1, te, t0, dtu, U, P, a, b, project,
            projection_tol, rtol, np.ascontiguousarray(atol_arr), max_step,
            0.0 if first_step is None else first_step, int(max_steps))
        wall = time.perf_counter() - tic
        if status != 0:
            raise SimulationError(
                f"simulation failed at t = {t_r:.6g} s of ({t0}, {t1}): {_STATUS[status]}",
                t_r, _STATUS[status])
        Uo = _sample_inputs(T, t0, dtu, U)
        stats.update(nfev=int(nfev), nsteps=int(nsteps), nrejected=int(nrej), wall_time_s=wall,
                     message=_STATUS[0], input_dt=dtu, projection_iterations=int(nproj),
                     input_interp_error=interp_err)
    else:
        Y, T, Uo, stats_ivp, wall = _run_scipy_dependent(model, (t0, t1), x0d, inp, method, a, b,
                                                        rtol, atol_arr, max_step, first_step,
                                                        t_eval)
        stats.update(stats_ivp, wall_time_s=wall)
    Q = np.ascontiguousarray(Y[:, :9])
    QD = np.ascontiguousarray(Y[:, 9:])
    QDD, LAM, Hc, HD = _batch_eval(Q, QD, np.ascontiguousarray(Uo), P, a, b)
    red = model.to_reduced(Y)
    return SimulationResult(t=T, q=Q, qdot=QD, qddot=QDD, coords=DEPENDENT_COORDS, u=Uo,
                            reduced=red, model="dependent", stats=stats, params=model.params,
                            lam=LAM, h=Hc, hdot=HD)


class _Solution:
    """``t`` and ``y`` (n_state, n_t) of a solve_ivp run at the output times."""

    def __init__(self, t, y):
        self.t = t
        self.y = y


def _ivp(fun, t_span, y0, method, rtol, atol, max_step, first_step, t_eval):
    # dense output instead of t_eval, so that the number of steps is known
    kw = dict(method=method, rtol=rtol, atol=atol, max_step=max_step,
              dense_output=t_eval is not None)
    if first_step is not None:
        kw["first_step"] = first_step
    tic = time.perf_counter()
    try:
        sol = solve_ivp(fun, t_span, y0, **kw)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as err:
        if "inputs returned" in str(err):
            raise
        raise SimulationError(f"simulation failed in ({t_span[0]}, {t_span[1]}): {err}",
                              float("nan"), str(err)) from err
    if sol.status == 0 and t_eval is not None:
        out = _Solution(t_eval, sol.sol(t_eval))
    else:
        out = _Solution(sol.t, sol.y)
    wall = time.perf_counter() - tic
    if sol.status != 0:
        t_r = float(sol.t[-1]) if sol.t.size else t_span[0]
        raise SimulationError(
            f"simulation failed at t = {t_r:.6g} s of {t_span}: {sol.message}", t_r, sol.message)
    st = dict(nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu),
              nsteps=int(sol.t.size - 1), nrejected=None, message=sol.message)
    return out, st, wall


def _run_scipy_dependent(model, t_span, x0, inp, method, a, b, rtol, atol, max_step, first_step,
                         t_eval):
    P = model._P
    red = np.empty(8)

    def fun(t, y):
        y = np.ascontiguousarray(y)
        if inp.feedback:
            _to_reduced(y, red)
            u = inp.value(t, red.copy())
        else:
            u = inp.value(t)
        dy = np.empty(18)
        if not _rhs(y, u, P, a, b, dy):
            raise FloatingPointError(f"singular or non-finite right-hand side at t={t}")
        return dy

    _warmup(model)
    sol, st, wall = _ivp(fun, t_span, x0, method, rtol, atol, max_step, first_step, t_eval)
    Y = np.ascontiguousarray(sol.y.T)
    if inp.feedback:
        R = model.to_reduced(Y)
        U = np.array([inp.value(t, r) for t, r in zip(sol.t, R, strict=True)])
    else:
        U = np.array([inp.value(t) for t in sol.t])
    return Y, sol.t, U, st, wall


def _simulate_reduced(model: CraneModel | LinearPlant, t_span, x0, inp, method, rtol, atol,
                      max_step, first_step, t_eval) -> SimulationResult:
    n = model.n
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * n,):
        raise ValueError(
            f"x0 must have shape ({2 * n},) (the states {', '.join(model.states)}) for this "
            f"CraneModel, got shape {x0.shape}"
        )
    if not np.all(np.isfinite(x0)):
        raise ValueError("x0 contains non-finite values")

    def fun(t, x):
        u = inp.value(t, x) if inp.feedback else inp.value(t)
        return model.state_derivative(x, u)

    sol, st, wall = _ivp(fun, t_span, x0, method, rtol, atol, max_step, first_step, t_eval)
    X = sol.y.T
    if inp.feedback:
        U = np.array([inp.value(t, x) for t, x in zip(sol.t, X, strict=True)])
    else:
        U = np.array([inp.value(t) for t in sol.t])
    Q, QD = X[:, :n], X[:, n:]
    QDD = model.accelerations(Q, QD, U)
    qf = model.full_coordinates(Q)
    qdf = np.concatenate([QD, np.zeros((QD.shape[0], 4 - n))], axis=1)
    stats = dict(method=method, rtol=rtol, atol=list(atol), max_step=max_step,
                 stabilization=None, alpha=None, beta=None, input_dt=None, wall_time_s=wall,
                 **st)
    return SimulationResult(t=sol.t, q=Q, qdot=QD, qddot=QDD, coords=model.coords, u=U,
                            reduced=np.concatenate([qf, qdf], axis=1), model="reduced",
                            stats=stats, params=model.params)


def compare_stabilizations(
    model: DependentModel,
    t_span: tuple[float, float],
    x0,
    inputs=None,
    stabilizations: Sequence[str] = ("baumgarte", "projection", "none"),
    **options,
) -> dict[str, dict]:
    """Run the same simulation with several stabilizations and tabulate the drift.

    Parameters
    ----------
    model : DependentModel
        The dependent model.
    t_span : (float, float)
        Time span [s].
    x0 : array_like
        Initial state (see :func:`simulate`).
    inputs : optional
        Inputs (see :func:`simulate`).
    stabilizations : sequence of str, optional
        Values of ``stabilization`` to compare (from :data:`STABILIZATIONS`).
    **options
        Further keyword arguments of :func:`simulate` (``rtol``, ``t_eval``, ...).

    Returns
    -------
    dict
        ``{stabilization: {"max_abs_h", "max_abs_hdot", "nfev", "nsteps",
        "wall_time_s", "result"}}``.
    """
    if not isinstance(model, DependentModel):
        raise TypeError(f"model must be a DependentModel, got {type(model).__name__}")
    check_names(list(stabilizations), STABILIZATIONS, "stabilization")
    out = {}
    for stab in stabilizations:
        r = simulate(model, t_span, x0, inputs, stabilization=stab, **options)
        out[stab] = {
            "max_abs_h": r.max_abs_h,
            "max_abs_hdot": float(np.max(np.abs(r.hdot))),
            "nfev": r.stats["nfev"],
            "nsteps": r.stats["nsteps"],
            "wall_time_s": r.stats["wall_time_s"],
            "result": r,
        }
    return out


# =================================================================================
# Seed scenario
# =================================================================================
#: The first Problem 2 equilibrium (y1, th1, th2), as printed in the report.
PROBLEM2_EQUILIBRIUM = (-0.008309, -0.057657, -0.028829)


def seed_initial_state(params=None) -> np.ndarray:
    """Rest state at the static equilibrium of the 4-DOF model with zero inputs.

    The equilibrium reached from ``(q_e, s = 20 - 2 sin th2)``, q_e the first Problem 2
    equilibrium: the stable one nearest to it (checked against
    :func:`crane_lti.equilibria.find_equilibria` in the tests).

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).

    Returns
    -------
    numpy.ndarray, shape (8,)
        ``(y1, th1, th2, s, 0, 0, 0, 0)``.

    Raises
    ------
    ConvergenceError
        If the root finder fails.
    """
    from .equilibria import solve_equilibrium

    y1, th1, th2 = PROBLEM2_EQUILIBRIUM
    q = solve_equilibrium(CraneModel(params), [y1, th1, th2, 20.0 - 2.0 * np.sin(th2)])
    return np.concatenate([q, np.zeros(4)])


def seed_scenario_results(params=None, result: SimulationResult | None = None) -> dict:
    """The seed scenario of section 1.7 as plain JSON-able data (``problem1.seed_scenario``).

    300 s from rest at :func:`seed_initial_state`, inputs
    :func:`crane_lti.scenarios.seed_inputs`, dependent model with Baumgarte
    ``alpha = 10, beta = 1`` and the default tolerances of :func:`simulate`.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).
    result : SimulationResult, optional
        An existing :func:`seed_scenario_simulation` result to convert (default: run it).

    Returns
    -------
    dict
        ``t`` (0 to 300 s every 1 s), ``y1``, ``th1``, ``th2`` (unwrapped), ``s``,
        ``xP``, ``yP``, ``lambda`` (5 lists, order of :data:`MULTIPLIERS`),
        ``h_norm_max`` (max over time of the Euclidean norm of h), ``rhs_evals``,
        ``wall_time_s``.
    """
    res = seed_scenario_simulation(params) if result is None else result
    d = {k: res[k].tolist() for k in ("y1", "th1", "th2", "s", "xP", "yP")}
    return {
        "t": res.t.tolist(),
        **d,
        "lambda": [res.lam[:, i].tolist() for i in range(5)],
        "h_norm_max": float(np.max(res.h_norm)),
        "rhs_evals": int(res.stats["nfev"]),
        "wall_time_s": float(res.stats["wall_time_s"]),
    }


def seed_scenario_simulation(params=None, **options) -> SimulationResult:
    """Simulate the seed scenario (300 s, output every 1 s) on the dependent model.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).
    **options
        Passed to :func:`simulate` (e.g. ``stabilization``, ``rtol``).

    Returns
    -------
    SimulationResult
    """
    from .scenarios import seed_inputs

    options.setdefault("t_eval", np.arange(0.0, 301.0, 1.0))
    return simulate(DependentModel(params), (0.0, 300.0), seed_initial_state(params),
                    seed_inputs(), **options)
