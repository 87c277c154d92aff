"""Stability margins and wave responses of a loop broken at the actuator inputs.

What :class:`~crane_lti.controllers.loops.FeedbackLoop` measures of itself:

* :func:`loop_margins` (``FeedbackLoop.margins()``): per channel, the loop-at-a-time
  gain and phase margins (:func:`control.stability_margins` on the frequency data of
  :func:`~crane_lti.analysis.frequency.frf`), the smallest distance to -1, the delay
  margin ``min (pm mod 360) / wgc`` over all gain crossovers and the SISO disk margin;
  for all channels together, the MIMO balanced disk margin (:func:`control.disk_margins`
  of the :func:`balanced_realization` of the loop): :class:`LoopMargins`;
* :class:`WaveResponse` (``FeedbackLoop.wave_response()``): the open- and closed-loop
  frequency responses from the wave forces to the load point and the attenuation.

The loops (``L = -K P``, negative-feedback convention) are built in
:mod:`crane_lti.controllers.loops`; this module only evaluates them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import control
import numpy as np
import scipy.linalg

from crane_lti.analysis.frequency import FrequencyResponse, frf
from crane_lti.plotting.closedloop import plot_open_closed

__all__ = ["LoopMargins", "WaveResponse", "balanced_realization"]


class BrokenLoop(Protocol):
    """What :func:`loop_margins` reads of a loop (a ``FeedbackLoop``)."""

    commands: tuple[str, ...]
    name: str

    @property
    def dt(self) -> float:
        """Sample period [s] (0: continuous)."""

    def default_frequencies(self, n: int = 4000) -> np.ndarray:
        """The default grid [rad/s]."""

    def loop_at_a_time(self, channel: str) -> control.StateSpace:
        """The SISO loop of one channel with the others closed."""

    def loop_transfer(self) -> control.StateSpace:
        """The MIMO loop at the actuator inputs."""


def balanced_realization(sys: control.StateSpace) -> control.StateSpace:
    """The same system in the diagonal state scaling that balances it.

    ``[[A, B], [C, D]]`` is balanced by :func:`scipy.linalg.matrix_balance` (powers of
    two, so the scaling itself is exact); its state part ``t_x`` gives the states
    ``x = t_x x'``: ``A' = A t_x / t_x``, ``B' = B / t_x``, ``C' = C t_x``, ``D`` as it
    is, the same transfer function. python-control's frequency response
    (slycot's ``tb05ad``) of the crane's loops with an actuator lag or a delay (states
    in N next to states in m) is off by 0.7 to 30 % of the peak, by an amount that
    changes with the BLAS kernel; of the balanced realization it agrees with
    :func:`~crane_lti.analysis.frequency.frf` to 1e-12.

    Parameters
    ----------
    sys : control.StateSpace
        A system (continuous or discrete), named or not.

    Returns
    -------
    control.StateSpace
        The balanced realization: same transfer function, ``dt``, input and output names;
        the states keep their names in the scaled coordinates.
    """
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    if n == 0:
        return sys
    _, (t, _) = scipy.linalg.matrix_balance(np.block([[A, B], [C, D]]), permute=False,
                                            separate=True)
    tx = t[:n]
    return control.ss(A * tx[None, :] / tx[:, None], B / tx[:, None], C * tx[None, :], D,
                      sys.dt if sys.dt else 0, states=list(sys.state_labels),
                      inputs=list(sys.input_labels), outputs=list(sys.output_labels),
                      name=f"{sys.name}_balanced")


def _fmt(v: float, spec: str) -> str:
    """A number for a table: ``inf``/``-inf`` as such, NaN (none found) as ``-``."""
    if np.isnan(v):
        return "-"
    return format(v, spec) if np.isfinite(v) else ("inf" if v > 0 else "-inf")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))
    sep = "  ".join("-" * w for w in widths)
    body = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join([line, sep, *body])


def _grid(omega, dt: float) -> np.ndarray:
    """The frequencies ``omega`` checked: 1-D, >= 2 points, finite, > 0, <= pi/dt."""
    w = np.asarray(omega, dtype=float)
    if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError(f"omega must be a 1-D array of at least 2 finite frequencies > 0 "
                         f"rad/s, got {omega!r}")
    if dt and w.max() > np.pi / dt * (1 + 1e-12):
        raise ValueError(f"omega must be <= the Nyquist frequency pi/dt = {np.pi / dt:.6g} "
                         f"rad/s, got max {w.max()!r}")
    return w


def _delay_margin(pm_deg, wgc) -> float:
    """Smallest delay that closes a gain crossover's phase gap: ``min (pm mod 360) / wgc``."""
    pm_deg, wgc = np.atleast_1d(pm_deg).astype(float), np.atleast_1d(wgc).astype(float)
    ok = np.isfinite(pm_deg) & np.isfinite(wgc) & (wgc > 0)
    if not np.any(ok):
        return float("inf")
    return float(np.min(np.deg2rad(np.mod(pm_deg[ok], 360.0)) / wgc[ok]))


@dataclass(frozen=True, eq=False)
class LoopMargins:
    """Stability margins at the actuator inputs.

    Attributes
    ----------
    channels : tuple of str
        The loops (actuator inputs), one entry of each array per channel.
    gain_margin : numpy.ndarray
        Loop-at-a-time gain margin (factor; inf when the phase never crosses -180 deg).
    phase_margin : numpy.ndarray
        Loop-at-a-time phase margin [deg] (inf without a gain crossover).
    stability_margin : numpy.ndarray
        Smallest distance of the Nyquist curve to -1 on the grid, ``1 / max |S_j|``.
    stability_frequency : numpy.ndarray
        Where it occurs [rad/s].
    phase_crossover, gain_crossover : numpy.ndarray
        Frequencies of the gain and phase margins [rad/s] (NaN if none).
    delay_margin : numpy.ndarray
        Smallest extra delay that destabilizes the loop [s]: ``min (pm mod 360) / wgc``
        over all gain crossovers.
    delay_margin_samples : numpy.ndarray or None
        The same in samples (``delay_margin / dt``) for a sampled loop.
    loop_disk_margin : numpy.ndarray
        SISO balanced disk margin ``alpha`` of each loop with the others closed.
    disk_margin : float
        MIMO balanced (``sigma = 0``) disk margin ``alpha = 1 / max mu(S - I/2)``
        (simultaneous independent perturbations of all channels).
    disk_gain_margin_db : float
        Gain margin of that disk [dB] (the gain may change by ``+-`` this).
    disk_phase_margin : float
        Phase margin of that disk [deg].
    disk_frequency : float
        Frequency of the smallest disk margin on the grid [rad/s].
    dt : float
        Sample period [s] (0: continuous).
    name : str
        Name of the loop.
    """

    channels: tuple[str, ...]
    gain_margin: np.ndarray
    phase_margin: np.ndarray
    stability_margin: np.ndarray
    stability_frequency: np.ndarray
    phase_crossover: np.ndarray
    gain_crossover: np.ndarray
    delay_margin: np.ndarray
    delay_margin_samples: np.ndarray | None
    loop_disk_margin: np.ndarray
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin: float
    disk_frequency: float
    dt: float
    name: str

    @property
    def gain_margin_db(self) -> np.ndarray:
        """Loop-at-a-time gain margins [dB]."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(self.gain_margin)

    def table(self) -> str:
        """Loop-at-a-time margins, one row per channel, and the MIMO disk margin.

        Returns
        -------
        str
        """
        head = ["loop", "GM [dB]", "w_pc [rad/s]", "PM [deg]", "w_gc [rad/s]",
                "delay margin [s]"]
        if self.dt:
            head.append("[samples]")
        head += ["1/Ms", "disk alpha"]
        rows = []
        for i, c in enumerate(self.channels):
            r = [c, _fmt(self.gain_margin_db[i], ".2f"), _fmt(self.phase_crossover[i], ".4g"),
                 _fmt(self.phase_margin[i], ".2f"), _fmt(self.gain_crossover[i], ".4g"),
                 _fmt(self.delay_margin[i], ".4g")]
            if self.dt:
                r.append(_fmt(self.delay_margin_samples[i], ".3g"))
            r += [_fmt(self.stability_margin[i], ".3f"), _fmt(self.loop_disk_margin[i], ".3f")]
            rows.append(r)
        kind = f"sampled, dt = {self.dt:g} s" if self.dt else "continuous"
        mimo = (f"MIMO disk margin ({', '.join(self.channels)} together): alpha = "
                f"{self.disk_margin:.4f} at {self.disk_frequency:.4g} rad/s, gain "
                f"+-{self.disk_gain_margin_db:.2f} dB, phase +-{self.disk_phase_margin:.2f} deg")
        return f"margins of {self.name!r} at the actuator inputs ({kind})\n" + _table(
            head, rows) + "\n" + mimo

    def __repr__(self) -> str:
        return self.table()


@dataclass(frozen=True, eq=False)
class WaveResponse:
    """Frequency responses from the wave forces to the load point, open and closed loop.

    Attributes
    ----------
    open, closed : FrequencyResponse
        Disturbances to performance signals [m/N], commands held at the operating point
        and with the controller.
    name : str
        Name of the loop.
    """

    open: FrequencyResponse
    closed: FrequencyResponse
    name: str

    def attenuation_db(self) -> np.ndarray:
        """``20 log10 (|H_open| / |H_closed|)`` [dB], shape (n_out, n_in, n_w).

        Returns
        -------
        numpy.ndarray
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            return 20.0 * np.log10(np.abs(self.open.H) / np.abs(self.closed.H))

    def plot(self, fig=None):
        """Open versus closed loop ``|H|`` [m/N], one panel per channel, legend outside.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            Figure to draw in.

        Returns
        -------
        matplotlib.figure.Figure
        """

        return plot_open_closed(self.open, self.closed, title=self.name, fig=fig)


def loop_margins(loop: BrokenLoop, omega=None) -> LoopMargins:
    """Loop-at-a-time gain, phase and delay margins, and MIMO disk margins of a loop.

    Parameters
    ----------
    loop : FeedbackLoop
        The loop (see :meth:`~crane_lti.controllers.loops.FeedbackLoop.margins`).
    omega : array_like, optional
        Frequencies [rad/s] (default ``loop.default_frequencies()``).

    Returns
    -------
    LoopMargins
    """
    w = loop.default_frequencies() if omega is None else _grid(omega, loop.dt)
    gm, pm, sm, wpc, wgc, wms, dm, loop_alpha = ([] for _ in range(8))
    for c in loop.commands:
        Lj = loop.loop_at_a_time(c)
        # frequency data on the grid (python-control's 'poly' method converts to a
        # transfer function, which is inaccurate for a loop of this order and scale)
        Lw = control.frd(frf(Lj, c, c, w).H[0, 0], w, smooth=True)
        g, p, _, wp, wg, _ = control.stability_margins(Lw)
        _, pa, _, _, wga, _ = control.stability_margins(Lw, returnall=True)
        dist = np.abs(1.0 + Lw.frdata[0, 0])  # distance of the Nyquist curve to -1
        gm.append(float(g))
        pm.append(float(p))
        sm.append(float(dist.min()))
        wpc.append(float(wp))
        wgc.append(float(wg))
        wms.append(float(w[int(np.argmin(dist))]))
        dm.append(_delay_margin(pa, wga))
        # the disk margins from python-control's frequency response of a balanced
        # realization: of the loop as built it is inaccurate with a lag or a delay
        loop_alpha.append(float(control.disk_margins(balanced_realization(Lj), w,
                                                     skew=0.0)[0]))
    L = balanced_realization(loop.loop_transfer())
    alpha, dgm, dpm = control.disk_margins(L, w, skew=0.0)
    a_all = control.disk_margins(L, w, skew=0.0, returnall=True)[0]
    dm = np.array(dm)
    return LoopMargins(
        channels=loop.commands,
        gain_margin=np.array(gm),
        phase_margin=np.array(pm),
        stability_margin=np.array(sm),
        stability_frequency=np.array(wms),
        phase_crossover=np.array(wpc),
        gain_crossover=np.array(wgc),
        delay_margin=dm,
        delay_margin_samples=dm / loop.dt if loop.dt else None,
        loop_disk_margin=np.array(loop_alpha),
        disk_margin=float(alpha),
        disk_gain_margin_db=float(dgm),
        disk_phase_margin=float(dpm),
        disk_frequency=float(w[int(np.argmin(a_all))]),
        dt=loop.dt,
        name=loop.name,
    )
