"""The per-sample loop of a sampled-data run.

At every sample ``k`` (see :mod:`crane_lti.simulation.sampled`): the guards (envelope,
wall time) on the state at ``t_k``, the measurement, the controller's state and update
(checked), the actuator limits and the hold (with a computation delay of ``d`` samples
the command limited at ``t_k`` is held over ``[t_{k+d}, t_{k+d+1})``), the records, then
one period of the plant (:meth:`SampleLoop.period`) and the exact lag decay over it.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from crane_lti.simulation.bounds import WallClock
from crane_lti.simulation.integrator import Status
from crane_lti.simulation.options import SimOptions
from crane_lti.simulation.sampled.hardware import Hardware, limit
from crane_lti.simulation.sampled.records import Records
from crane_lti.simulation.sampled.timing import SampleGrid

__all__ = ["SampleLoop"]


class SampleLoop:
    """The loop over the samples of one run (:meth:`run`), with its records.

    Parameters
    ----------
    hw : Hardware
        Controller, sensors, actuators (reset to this run).
    grid : SampleGrid
        Samples, period edges and output times.
    stepper : CompiledStepper or ScipyStepper
        The plant over one period.
    n_state : int
        Size of the plant's state.
    opts : SimOptions
        Bound options (the envelope).
    wall : WallClock
        The run's wall clock (checked at every sample).

    Attributes
    ----------
    rec : Records
        What the run recorded.
    k_done : int
        The last sample taken (-1 before the first).
    failure : tuple or None
        ``(kind, time, message, violation)`` of a run that stopped early, ``kind`` one of
        ``"diverged"``, ``"failed"``, ``"wall"``.
    """

    def __init__(self, hw: Hardware, grid: SampleGrid, stepper, n_state: int,
                 opts: SimOptions, wall: WallClock) -> None:
        self.hw, self.grid, self.stepper, self.opts, self.wall = hw, grid, stepper, opts, wall
        self.rec = Records(grid, hw, n_state)
        self.decay = np.exp(-np.diff(grid.edges)[:, None] * hw.inv_tau)  # lag over a period
        self.k_done = -1
        self.failure = None

    def run(self, y: np.ndarray, u_init: np.ndarray, u_init_ctrl: np.ndarray) -> SampleLoop:
        """Run from the state ``y`` with the command ``u_init`` before sample 0.

        Parameters
        ----------
        y : numpy.ndarray
            Initial state of the plant.
        u_init, u_init_ctrl : numpy.ndarray
            The command before sample 0, in actuator and in controller order.

        Returns
        -------
        SampleLoop
            Itself, run (see ``k_done`` and ``failure``).
        """
        hw, grid, rec, reduce = self.hw, self.grid, self.rec, self.stepper.reduce
        noise = hw.noise(grid.n_k)
        i_out = grid.i_first
        rec.Y[:i_out] = y
        rec.n_out = i_out
        a_prev, lag, u_fb = u_init.copy(), u_init.copy(), u_init_ctrl.copy()
        # the limited commands waiting to be held (delay d: a_{k-d}; u_init before)
        pending = deque(u_init.copy() for _ in range(hw.delay))
        for k in range(grid.n_k):
            red, t_k = reduce(y), grid.T_s[k]
            self.failure = self.guard(red, t_k)
            if self.failure is not None:
                break
            y_meas = hw.measure(red, noise, k)
            rec.XC[k] = hw.state(k, t_k)
            u_cmd = hw.command(k, t_k, y_meas, u_fb)
            u_app, sat, rate = limit(u_cmd, a_prev, hw.lim, hw.step_max)
            pending.append(u_app)
            held = pending.popleft()
            rec.put(k, y_meas, u_cmd, u_app, sat, rate, held, lag)
            a_prev, u_fb, self.k_done = u_app, hw.feedback(held), k
            if k >= grid.n_seg:
                break
            y, i_out = self.period(k, y, held, lag, i_out)
            if self.failure is not None:
                break
            if hw.has_lag:
                lag = held + (lag - held) * self.decay[k]
        return self

    def guard(self, red: np.ndarray, t_k: float):
        """The failure at sample time ``t_k`` (envelope, then wall time), or None."""
        env = self.opts.envelope
        if env is not None:
            v = env.violation(red)
            if v is not None:
                return ("diverged", t_k, f"{v[0]} = {v[1]:.6g} left the envelope at "
                        f"t = {t_k:.6g} s", v)
        if self.wall.timed and self.wall.over():
            return ("wall", t_k, self.wall.message(t_k), None)
        return None

    def period(self, k: int, y: np.ndarray, held, lag, i_out: int):
        """Integrate period ``k`` and record its outputs; returns ``(y, i_out)`` after it.

        A failure is stored in ``failure`` (with the outputs reached).
        """
        grid, rec = self.grid, self.rec
        tb, i_hi = grid.edges[k + 1], grid.i_his[k]
        r = self.stepper.step(y, grid.edges[k], tb, grid.te[i_out:i_hi], held, lag, k == 0)
        rec.append(r.y)
        if r.status is not Status.SUCCESS:
            self.failure = ("diverged" if r.status is Status.DIVERGED else "failed",
                            r.t_reached, r.message, r.violation)
            return y, i_out
        y = r.y_end
        if i_hi < grid.te.size and grid.te[i_hi] == tb:
            rec.append(y[None])
            i_hi += 1
        return y, i_hi
