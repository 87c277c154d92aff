"""The compiled right-hand sides the integrator runs: the dependent model's interface.

``dependent_rhs(t, y, args, dy)`` is :func:`crane_lti.models.dependent.state_rhs` with the
inputs interpolated on an :class:`~crane_lti.simulation.inputs.InputGrid`;
``dependent_project(y, args)`` the projection onto the constraint manifold (the
integrator's post-step map); ``dependent_guard(t, y, args, limits)`` the envelope
check (the integrator's guard). ``args`` is built by :func:`dependent_args`:

====  ==========  ==========================================================
slot  name        meaning
====  ==========  ==========================================================
0     P           kernel parameters (:func:`crane_lti.models.dependent.kernel_parameters`)
1     alpha       Baumgarte alpha (0 without)
2     beta        Baumgarte beta
3     tu0         input grid start [s]
4     dtu         input grid spacing [s]
5     U           inputs on the grid (n, 4); two equal rows hold an input constant
6     proj_tol    position tolerance of the projection
7     u           scratch (4,)
====  ==========  ==========================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit

from crane_lti.models.dependent import project_kernel, state_rhs, to_reduced_kernel
from crane_lti.simulation.inputs import InputGrid, interp_inputs
from crane_lti.simulation.options import envelope_index

__all__ = ["dependent_args", "dependent_guard", "dependent_project", "dependent_rhs"]


@njit(cache=True)
def dependent_rhs(t, y, args, dy):  # pragma: no cover - compiled
    """``dy = f(t, y)`` of the dependent model with gridded inputs (compiled)."""
    u = args[7]
    interp_inputs(t, args[3], args[4], args[5], u)
    return state_rhs(y, u, args[0], args[1], args[2], dy)


@njit(cache=True)
def dependent_project(y, args):  # pragma: no cover - compiled
    """Project y onto h = 0, W^T qd = 0 in place; iterations or -1 (compiled)."""
    return project_kernel(y, args[0], args[6], 50)


@njit(cache=True)
def dependent_guard(t, y, args, limits):  # pragma: no cover - compiled
    """Whether the reduced state of y is inside the envelope ``limits`` (compiled).

    The integrator's guard: :func:`~crane_lti.simulation.options.envelope_index` on
    the reduced coordinates and rates of the dependent state.
    """
    red = np.empty(8)
    to_reduced_kernel(y[:18], red)
    return envelope_index(red, limits) < 0


def dependent_args(P: np.ndarray, alpha: float, beta: float, grid: InputGrid,
                   projection_tol: float = 1e-12) -> tuple:
    """The ``args`` tuple of :func:`dependent_rhs` and :func:`dependent_project`.

    Parameters
    ----------
    P : numpy.ndarray
        Kernel parameters of the model.
    alpha, beta : float
        Baumgarte parameters (0, 0: none).
    grid : InputGrid
        The inputs (:meth:`InputGrid.constant` for a held input).
    projection_tol : float, optional
        Position tolerance of the projection.

    Returns
    -------
    tuple
    """
    return (np.ascontiguousarray(P, dtype=float), float(alpha), float(beta), float(grid.t0),
            float(grid.dt), grid.U, float(projection_tol), np.empty(4))
