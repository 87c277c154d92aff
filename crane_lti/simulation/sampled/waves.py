"""The wave forces of a sampled-data run: open-loop inputs and the run's input grid.

:func:`wave_grid` sums the forces of a :class:`~crane_lti.models.waves.WaveForces` on
the uniform ``input_dt`` grid of the whole run once (compiled, :func:`_cos_grid`), with
an analytic bound of the linear interpolation error; :func:`wave_inputs` is the same
forces as exact open-loop inputs (the scipy path and the checks).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from crane_lti.errors import SimulationError
from crane_lti.models.waves import WaveForces
from crane_lti.simulation.bounds import GRID_BLOCK, WallClock
from crane_lti.simulation.inputs import InputGrid, Inputs, grid_points

__all__ = ["wave_grid", "wave_inputs"]


def wave_inputs(waves: WaveForces) -> Inputs:
    """The open-loop inputs ``(Fw1, Fw2, 0, 0)`` of wave forces (vectorized over t).

    Parameters
    ----------
    waves : WaveForces
        The forces at H1, H2.

    Returns
    -------
    Inputs
    """

    def u(t):
        f = waves.forces(t)
        if np.ndim(f) == 1:
            return np.array([f[0], f[1], 0.0, 0.0])
        out = np.zeros((f.shape[0], 4))
        out[:, :2] = f
        return out

    return Inputs(u, False, "disturbance input")


@njit(cache=True, fastmath={"reassoc", "contract"})
def _cos_grid(mean, amp, omega, phase, t0, dt, k0, out):  # pragma: no cover - compiled
    """``out[k, j] = mean[j] + sum_i amp[j, i] cos(omega[i] (t0 + (k0 + k) dt) + phase[j, i])``.

    ``exp(i w t)`` advances by one complex rotation per sample, restarted from ``cos``
    and ``sin`` every 512 samples (the blocks of ``WaveForces.forces``' fast path), so
    the rounding does not accumulate; the sum over components is vectorized. Rows from
    ``k0`` (a multiple of 512) are the same numbers as those rows of one call from 0.
    """
    n = out.shape[0]
    m = omega.size
    cr = amp * np.cos(phase)
    ci = amp * np.sin(phase)
    rr = np.cos(omega * dt)
    ri = np.sin(omega * dt)
    zr = np.empty(m)
    zi = np.empty(m)
    for start in range(0, n, 512):
        tb = t0 + dt * (k0 + start)
        for i in range(m):
            zr[i] = math.cos(omega[i] * tb)
            zi[i] = math.sin(omega[i] * tb)
        for k in range(start, min(start + 512, n)):
            s0 = 0.0
            s1 = 0.0
            for i in range(m):
                a = zr[i]
                b = zi[i]
                s0 += cr[0, i] * a - ci[0, i] * b
                s1 += cr[1, i] * a - ci[1, i] * b
                zr[i] = a * rr[i] - b * ri[i]
                zi[i] = a * ri[i] + b * rr[i]
            out[k, 0] = mean[0] + s0
            out[k, 1] = mean[1] + s1


def wave_grid(waves: WaveForces, t0: float, t1: float, dt: float,
              wall: WallClock | None = None) -> InputGrid:
    """Wave forces on the uniform input grid, with a bound of the interpolation error.

    The forces ``mean + sum_i a_i cos(w_i t + p_i)`` of :meth:`WaveForces.as_arrays` are
    summed on the equally spaced grid by :func:`_cos_grid` (compiled; equal to
    :meth:`WaveForces.forces` to 1e-13 relative, tested, about 5 times faster than its
    numpy fast path for 400 components). Linear interpolation of ``a cos(w t + p)``
    between samples ``dt`` apart errs by at most ``|a| (1 - cos(w dt / 2))`` (at the
    midpoints), so the error of the sum is at most
    ``sum_i |a_i| (1 - cos(w_i dt / 2))``; this bound over the largest ``|F_j|`` on the
    grid is ``error`` (checked against ``INPUT_TOL`` as for any input grid, without
    evaluating the forces at the midpoints).

    Parameters
    ----------
    waves : WaveForces
        The forces.
    t0, t1 : float
        Interval [s].
    dt : float
        Largest grid spacing [s].
    wall : WallClock, optional
        The run's wall clock: with a limit, checked after every ``GRID_BLOCK`` rows (the
        same numbers).

    Returns
    -------
    InputGrid
        Columns ``Fw1, Fw2`` the forces, ``M, F`` zero.

    Raises
    ------
    ValueError
        For more than :data:`~crane_lti.simulation.bounds.MAX_GRID_POINTS` points.
    SimulationError
        When the wall-time limit is passed.
    """
    n_u = grid_points(t0, t1, dt)
    grid = InputGrid.__new__(InputGrid)
    grid.t0, grid.dt = t0, (t1 - t0) / (n_u - 1)
    U = np.zeros((n_u, 4))
    w = waves.as_arrays()
    F = np.empty((n_u, 2))
    step = n_u if wall is None or not wall.timed else GRID_BLOCK
    for a in range(0, n_u, step):
        _cos_grid(w["mean"], w["amplitudes"], w["omegas"], w["phases"], float(t0), grid.dt,
                  a, F[a:a + step])
        if step < n_u and wall.over():
            msg = wall.message_before("summing the wave forces on their grid",
                                      t0 + grid.dt * min(a + step, n_u - 1))
            raise SimulationError(msg, float(t0), msg)
    U[:, :2] = F
    grid.U = U
    bound = np.abs(waves.amplitudes) @ (1.0 - np.cos(waves.omegas * grid.dt / 2.0))
    scale = np.maximum(np.abs(U[:, :2]).max(axis=0), 1e-300)
    grid.error = float(np.max(np.where(bound > 0, bound / scale, 0.0)))
    return grid
