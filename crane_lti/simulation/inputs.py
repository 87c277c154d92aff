"""Inputs of a simulation: one normal form, grid sampling and its midpoint check.

``inputs`` may be None (zero), constants (shape (4,)), a callable ``u(t)`` (open
loop, vectorized over t if it can be), a callable ``u(t, x)`` (closed loop) or a dict
``{name: number or u_name(t)}``. :class:`Inputs` holds the normal form:
``value(t[, x])`` for the exact values, ``sample(T)`` for a grid.

The compiled integrator takes open-loop inputs sampled on a uniform grid and
interpolated linearly (:func:`interp_inputs`, compiled). :func:`interpolation_error`
measures that interpolation at the grid midpoints, relative to the inputs' magnitude;
above :data:`INPUT_TOL` the grid does not resolve the inputs (a step or kink off the
grid, an under-resolved oscillation).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping

import numpy as np
from numba import njit

from crane_lti.checks import as_float, check_names
from crane_lti.errors import InputError, SimulationError
from crane_lti.models.geometry import INPUTS
from crane_lti.simulation.bounds import GRID_BLOCK, MAX_GRID_POINTS, WallClock, check_size

__all__ = ["INPUT_TOL", "Inputs", "InputGrid", "grid_points", "interp_inputs",
           "interpolation_error", "sample_timed"]

#: Largest relative midpoint error of the linear input interpolation of the grid.
INPUT_TOL = 1e-3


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


class Inputs:
    """Normalized inputs ``(Fw1, Fw2, M, F)``: exact values and grid sampling.

    Parameters
    ----------
    inputs : None, callable, dict or array_like
        See the module notes.
    feedback : bool, optional
        Treat a callable as ``u(t, x)`` (True) or ``u(t)`` (False); default: from its
        number of required arguments.
    what : str, optional
        What the inputs are, in error messages (e.g. ``"disturbance input"``).

    Raises
    ------
    TypeError, ValueError
        For inputs of none of the accepted forms.
    """

    def __init__(self, inputs, feedback: bool | None = None, what: str = "input") -> None:
        self.const: np.ndarray | None = None
        self.fn: Callable | None = None
        self.parts: dict[int, float | Callable] | None = None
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
            check_names(list(inputs), INPUTS, what)
            self.parts = {}
            for name, v in inputs.items():
                self.parts[INPUTS.index(name)] = (
                    v if callable(v) else as_float(v, f"inputs[{name!r}]"))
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
            raise ValueError("LoopSpec(feedback=True) needs inputs to be a callable u(t, x)")

    @staticmethod
    def _check(val, t) -> np.ndarray:
        arr = np.asarray(val, dtype=float)
        if arr.shape != (4,):
            raise InputError(
                f"inputs must return shape (4,) (Fw1, Fw2, M, F) at a time t, got shape "
                f"{arr.shape} at t={t}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"inputs returned non-finite values {arr.tolist()} at t={t}")
        return arr

    def value(self, t: float, x: np.ndarray | None = None) -> np.ndarray:
        """Exact inputs at one time (``x``: the state, for closed-loop inputs).

        Parameters
        ----------
        t : float
            Time [s].
        x : numpy.ndarray, optional
            State passed to a closed-loop ``u(t, x)``.
        """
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

    def _vectorized(self, T: np.ndarray) -> np.ndarray | None:
        """All times at once, or None if the callable does not vectorize."""
        try:
            if self.parts is not None:
                out = np.zeros((T.size, 4))
                for j, v in self.parts.items():
                    out[:, j] = np.broadcast_to(v(T) if callable(v) else v, T.shape)
            else:
                out = np.asarray(self.fn(T), dtype=float)
        except (TypeError, ValueError, IndexError):  # a scalar-only callable
            return None
        return out if out.shape == (T.size, 4) else None

    def sample(self, T: np.ndarray) -> np.ndarray:
        """Open-loop values at times T -> (len(T), 4), vectorized when possible.

        Parameters
        ----------
        T : numpy.ndarray, shape (n,)
            Times [s].
        """
        if self.const is not None:
            return np.tile(self.const, (T.size, 1))
        out = self._vectorized(T)
        if out is None:
            out = np.array([self.value(float(t)) for t in T])
        bad = ~np.all(np.isfinite(out), axis=1)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise InputError(f"inputs returned non-finite values {out[k].tolist()} at t={T[k]}")
        return out


def grid_points(t0: float, t1: float, dt: float) -> int:
    """Points of the uniform input grid of ``[t0, t1]`` at spacing <= ``dt``, checked.

    Parameters
    ----------
    t0, t1 : float
        Interval [s].
    dt : float
        Largest grid spacing [s] (``SimOptions.input_dt``).

    Returns
    -------
    int

    Raises
    ------
    ValueError
        Above :data:`~crane_lti.simulation.bounds.MAX_GRID_POINTS`, before allocating:
        the count, the limit and the memory.
    """
    n = max(math.ceil((t1 - t0) / dt), 1) + 1
    return check_size(n, MAX_GRID_POINTS, "MAX_GRID_POINTS",
                      f"the input grid of ({t0:g}, {t1:g}) s at input_dt = {dt:g} s has", "points",
                      32,
                      "give a shorter span, a larger SimOptions(input_dt=...) or a scipy "
                      "method (exact inputs, no grid)")


def sample_timed(inputs: Inputs, T: np.ndarray, wall: WallClock | None,
                 what: str = "sampling the inputs", t_start: float | None = None) -> np.ndarray:
    """``inputs.sample(T)``, in blocks of ``GRID_BLOCK`` times with the clock checked
    between them when ``wall`` has a limit (the same numbers for elementwise inputs).

    Parameters
    ----------
    inputs : Inputs
        Open-loop inputs.
    T : numpy.ndarray
        Times [s].
    wall : WallClock or None
        The run's wall clock.
    what : str, optional
        What is being done, for the message.
    t_start : float, optional
        Start of the run (the time reached of the error; default ``T[0]``).

    Returns
    -------
    numpy.ndarray, shape (len(T), 4)

    Raises
    ------
    SimulationError
        When the wall-time limit is passed (nothing integrated yet: no partial result).
    """
    if wall is None or not wall.timed or T.size <= GRID_BLOCK:
        return inputs.sample(T)
    out = np.empty((T.size, 4))
    for a in range(0, T.size, GRID_BLOCK):
        b = min(a + GRID_BLOCK, T.size)
        out[a:b] = inputs.sample(T[a:b])
        if wall.over():
            msg = wall.message_before(what, float(T[b - 1]))
            raise SimulationError(msg, float(T[0] if t_start is None else t_start), msg)
    return out


class InputGrid:
    """Open-loop inputs sampled on a uniform grid for the compiled integrator.

    Parameters
    ----------
    inputs : Inputs
        Open-loop inputs.
    t0, t1 : float
        Interval [s].
    dt : float
        Largest grid spacing [s].
    wall : WallClock, optional
        The run's wall clock: with a limit, the grid and its check are sampled in blocks
        with the clock checked between them.

    Attributes
    ----------
    t0, dt : float
        Start and spacing of the grid.
    U : numpy.ndarray, shape (n, 4)
        Values on the grid.
    error : float
        :func:`interpolation_error` of the grid.

    Raises
    ------
    ValueError
        For a grid of more than :data:`~crane_lti.simulation.bounds.MAX_GRID_POINTS`
        points (before allocating).
    SimulationError
        When the wall-time limit is passed while sampling.
    """

    def __init__(self, inputs: Inputs, t0: float, t1: float, dt: float,
                 wall: WallClock | None = None) -> None:
        n_u = grid_points(t0, t1, dt)
        T = np.linspace(t0, t1, n_u)
        self.t0 = t0
        self.dt = (t1 - t0) / (n_u - 1)
        self.U = np.ascontiguousarray(sample_timed(inputs, T, wall))
        self.error = interpolation_error(inputs, T, self.U, wall)

    @classmethod
    def constant(cls, u: np.ndarray, t0: float, t1: float) -> InputGrid:
        """A held input on ``[t0, t1]`` (zero-order hold of a sampled-data loop).

        Parameters
        ----------
        u : numpy.ndarray, shape (4,)
            The held inputs.
        t0, t1 : float
            Interval [s].
        """
        g = cls.__new__(cls)
        g.t0, g.dt = t0, t1 - t0
        g.U = np.ascontiguousarray(np.tile(np.asarray(u, dtype=float), (2, 1)))
        g.error = 0.0
        return g

    def at(self, T: np.ndarray) -> np.ndarray:
        """The interpolated (applied) inputs at times T, (len(T), 4).

        Parameters
        ----------
        T : numpy.ndarray
            Times [s].
        """
        out = np.empty((len(T), 4))
        for k, t in enumerate(np.asarray(T, dtype=float)):
            interp_inputs(t, self.t0, self.dt, self.U, out[k])
        return out


def interpolation_error(inputs: Inputs, T: np.ndarray, U: np.ndarray,
                        wall: WallClock | None = None) -> float:
    """Relative error of linear interpolation at the midpoints of the input grid.

    Parameters
    ----------
    inputs : Inputs
        The exact inputs.
    T : numpy.ndarray, shape (n,)
        Grid times.
    U : numpy.ndarray, shape (n, 4)
        Values on the grid.
    wall : WallClock, optional
        With a limit: the midpoints sampled in blocks, the clock checked between them.

    Returns
    -------
    float
        ``max |u(mid) - interpolated| / max |u|`` over the inputs.
    """
    if U.shape[0] < 2:
        return 0.0
    mid = 0.5 * (T[:-1] + T[1:])
    exact = sample_timed(inputs, mid, wall, "checking the input grid at its midpoints",
                         float(T[0]))
    err = np.max(np.abs(exact - (0.5 * U[:-1] + 0.5 * U[1:])), axis=0)
    scale = np.maximum(np.max(np.abs(U), axis=0), 1e-300)
    return float(np.max(np.where(err > 0, err / scale, 0.0)))


@njit(cache=True)
def interp_inputs(t, tu0, dtu, U, out):  # pragma: no cover - compiled
    """Linear interpolation of inputs sampled on a uniform grid (compiled)."""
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
