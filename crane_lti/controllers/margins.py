"""Stability margins and wave responses of a loop broken at the actuator inputs.

What :class:`~crane_lti.controllers.loops.FeedbackLoop` measures of itself:

* :func:`loop_margins` (``FeedbackLoop.margins()``): per channel, the loop-at-a-time
  gain and phase margins (:func:`control.stability_margins` on the frequency data of
  :func:`~crane_lti.analysis.frequency.frf`), the smallest distance to -1, the delay
  margin ``min (pm mod 360) / wgc`` over all gain crossovers and the SISO disk margin;
  for all channels together, the MIMO balanced disk margin (:func:`control.disk_margins`
  of the :func:`balanced_realization` of the loop): :class:`LoopMargins`;
* :class:`WaveResponse` (``FeedbackLoop.wave_response()``): the open- and closed-loop
  frequency responses from the wave forces to the load point, the attenuation at each
  frequency and, to quote, over a wave band (:meth:`WaveResponse.band_attenuation`:
  energy-weighted by a sea's spectrum, and the worst frequency in the band:
  :class:`BandAttenuation`); Bode plots with phase, an unstable open loop marked.

The loops (``L = -K P``, negative-feedback convention) are built in
:mod:`crane_lti.controllers.loops`; this module only evaluates them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import control
import numpy as np
import scipy.integrate
import scipy.linalg

from crane_lti.analysis.frequency import FrequencyResponse, frf
from crane_lti.checks import as_float
from crane_lti.plotting.closedloop import plot_open_closed

__all__ = ["BandAttenuation", "LoopMargins", "WaveResponse", "balanced_realization",
           "balancing_scale"]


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
        """The SISO loop of one channel with the others closed (a balanced realization)."""

    def loop_transfer(self) -> control.StateSpace:
        """The MIMO loop at the actuator inputs (a balanced realization)."""


def balancing_scale(sys: control.StateSpace) -> np.ndarray:
    """The diagonal state scaling ``t_x`` (powers of two) that balances a system.

    ``[[A, B], [C, D]]`` (padded with zero rows or columns to a square matrix when the
    numbers of inputs and outputs differ: a zero row or column is left alone) is
    balanced by :func:`scipy.linalg.matrix_balance` without permutations; ``t_x`` is
    the part of its scaling that belongs to the states. The states of the balanced
    realization are ``x' = x / t_x``.

    Parameters
    ----------
    sys : control.StateSpace
        A system (continuous or discrete).

    Returns
    -------
    numpy.ndarray, shape (n_states,)
        Powers of two (the scaling itself is exact); empty for a static gain.
    """
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    if n == 0:
        return np.ones(0)
    m, p = B.shape[1], C.shape[0]
    k = max(m, p)
    S = np.zeros((n + k, n + k))
    S[:n, :n], S[:n, n:n + m], S[n:n + p, :n], S[n:n + p, n:n + m] = A, B, C, D
    _, (t, _) = scipy.linalg.matrix_balance(S, permute=False, separate=True)
    return np.asarray(t[:n], dtype=float)


def balanced_realization(sys: control.StateSpace, name: str | None = None
                         ) -> control.StateSpace:
    """The same system in the diagonal state scaling that balances it.

    With ``t_x`` of :func:`balancing_scale` the states are ``x = t_x x'``:
    ``A' = A t_x / t_x``, ``B' = B / t_x``, ``C' = C t_x``, ``D`` as it is: the same
    transfer function, the same eigenvalues (a diagonal similarity by powers of two).
    python-control's frequency response (slycot's ``tb05ad``) of the crane's loops
    (states in m and rad next to estimator and command states in N and N m) is off by
    up to 100 % of the peak, by an amount that changes with the BLAS kernel; of the
    balanced realization it agrees with :func:`~crane_lti.analysis.frequency.frf` to
    1e-8 of each point (and ``frf`` itself is more accurate on it: 5e-11 instead of
    1.4e-7 at the wave model's resonance of the compensation loop).

    Parameters
    ----------
    sys : control.StateSpace
        A system (continuous or discrete), named or not.
    name : str, optional
        Name of the result (default ``<sys.name>_balanced``).

    Returns
    -------
    control.StateSpace
        The balanced realization: same transfer function, ``dt``, input and output names;
        the states keep their names in the scaled coordinates.
    """
    if sys.nstates == 0:
        return sys
    tx = balancing_scale(sys)
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    return control.ss(A * tx[None, :] / tx[:, None], B / tx[:, None], C * tx[None, :], D,
                      sys.dt if sys.dt else 0, states=list(sys.state_labels),
                      inputs=list(sys.input_labels), outputs=list(sys.output_labels),
                      name=f"{sys.name}_balanced" if name is None else name)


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


def _outside(n: int, dt: float) -> str:
    """``"2 poles outside the unit circle"`` (discrete) or ``"1 pole in the right half-plane"``."""
    where = "outside the unit circle" if dt else "in the right half-plane"
    return f"{n} pole{'' if n == 1 else 's'} {where}"


@dataclass(frozen=True, eq=False)
class BandAttenuation:
    """The wave attenuation of a loop over a frequency band: numbers a person can quote.

    Attributes
    ----------
    outputs, inputs : tuple of str
        Channels (rows: outputs, columns: inputs of the arrays).
    band : (float, float)
        The band [rad/s].
    weighting : str
        ``"flat"`` (``|H|^2`` averaged over the band) or ``"spectrum"`` (weighted by
        the given input spectrum).
    energy : float or None
        Fraction of the spectrum's energy in the band when the band came from the
        spectrum (else None).
    energy_db : numpy.ndarray, shape (n_out, n_in)
        ``10 log10 (int S |H_open|^2 dw / int S |H_closed|^2 dw)`` over the band [dB]:
        the ratio of the RMS responses, open over closed loop, to that input alone with
        a spectrum ``S`` (positive: the loop attenuates).
    worst_db : numpy.ndarray, shape (n_out, n_in)
        The smallest attenuation ``20 log10 (|H_open| / |H_closed|)`` on the grid in
        the band [dB].
    worst_frequency : numpy.ndarray, shape (n_out, n_in)
        Where it is [rad/s].
    open_unstable : int
        Poles of the open loop outside the unit circle (or in the right half-plane): an
        unstable reference when > 0.
    dt : float
        Sample period [s] (0: continuous).
    name : str
        Name of the loop.
    """

    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    band: tuple[float, float]
    weighting: str
    energy: float | None
    energy_db: np.ndarray
    worst_db: np.ndarray
    worst_frequency: np.ndarray
    open_unstable: int
    dt: float
    name: str

    def table(self) -> str:
        """One row per channel: energy-weighted and worst attenuation in the band.

        Returns
        -------
        str
        """
        what = ("the input spectrum" if self.weighting == "spectrum" else "flat")
        if self.energy is not None:
            what += f", {100 * self.energy:g} % of its energy"
        head = ["channel", "band [dB]", "worst [dB]", "at w [rad/s]"]
        rows = [[f"{u} -> {o}", _fmt(self.energy_db[i, j], ".2f"),
                 _fmt(self.worst_db[i, j], ".2f"), _fmt(self.worst_frequency[i, j], ".4g")]
                for i, o in enumerate(self.outputs) for j, u in enumerate(self.inputs)]
        text = (f"wave attenuation of {self.name!r}, open over closed loop, in "
                f"{self.band[0]:.4g} .. {self.band[1]:.4g} rad/s (weighting: {what})\n"
                + _table(head, rows))
        if self.open_unstable:
            text += (f"\nopen loop unstable ({_outside(self.open_unstable, self.dt)}): "
                     "attenuation relative to an unstable reference")
        return text

    def __repr__(self) -> str:
        return self.table()

    def as_dict(self) -> dict:
        """JSON-ready: band, weighting and per channel ``"Fw1->xP"`` the three numbers.

        Returns
        -------
        dict
        """
        return {"band": [float(b) for b in self.band], "weighting": self.weighting,
                "energy": self.energy, "open_unstable": int(self.open_unstable),
                "channels": {f"{u}->{o}": {"energy_db": float(self.energy_db[i, j]),
                                           "worst_db": float(self.worst_db[i, j]),
                                           "worst_frequency": float(self.worst_frequency[i, j])}
                             for i, o in enumerate(self.outputs)
                             for j, u in enumerate(self.inputs)}}


def _weights(spectrum, w: np.ndarray) -> np.ndarray | None:
    """The spectrum on the grid: None (flat), a Sea (``.spectrum``), a callable or values."""
    if spectrum is None:
        return None
    if callable(getattr(spectrum, "spectrum", None)):
        spectrum = spectrum.spectrum
    S = np.asarray(spectrum(w) if callable(spectrum) else spectrum, dtype=float)
    if S.shape != w.shape or not np.all(np.isfinite(S)) or np.any(S < 0) or not S.any():
        raise ValueError(f"spectrum must give {w.size} finite values >= 0, not all zero, "
                         f"on the grid of the response (got shape {S.shape})")
    return S


def _energy_band(S: np.ndarray, w: np.ndarray, energy: float) -> tuple[float, float]:
    """The central band holding ``energy`` of ``int S dw`` (from (1-e)/2 to (1+e)/2)."""
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (S[1:] + S[:-1]) * np.diff(w))])
    cum /= cum[-1]
    lo, hi = np.interp([(1 - energy) / 2, (1 + energy) / 2], cum, w)
    return float(lo), float(hi)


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
    open_unstable : int
        Poles of the open loop outside the unit circle (or in the right half-plane);
        its response is then not a steady state, and it is marked in plots and tables.
    dt : float
        Sample period [s] (0: continuous).
    """

    open: FrequencyResponse
    closed: FrequencyResponse
    name: str
    open_unstable: int = 0
    dt: float = 0.0

    @property
    def open_label(self) -> str:
        """``"open loop"``, or ``"open loop (unstable: k poles outside the unit circle)"``."""
        if not self.open_unstable:
            return "open loop"
        return f"open loop (unstable: {_outside(self.open_unstable, self.dt)})"

    def attenuation_db(self) -> np.ndarray:
        """``20 log10 (|H_open| / |H_closed|)`` [dB] at every frequency, (n_out, n_in, n_w).

        For numbers to quote see :meth:`band_attenuation`.

        Returns
        -------
        numpy.ndarray
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            return 20.0 * np.log10(np.abs(self.open.H) / np.abs(self.closed.H))

    def band_attenuation(self, spectrum=None, band: tuple[float, float] | None = None,
                         energy: float = 0.9) -> BandAttenuation:
        """The attenuation over a wave band, energy-weighted, and the worst frequency in it.

        Parameters
        ----------
        spectrum : Sea, callable or array_like, optional
            The input spectrum ``S(w)`` weighting the band: a
            :class:`~crane_lti.models.waves.Sea` (its ``.spectrum``), a callable of
            ``w`` [rad/s] (e.g. ``lambda w: jonswap_spectrum(w, Hs=2, Tp=10)``) or
            values on the response's grid; any units (only its shape counts). Default:
            flat. The wave *elevation* spectrum weights the band approximately (the
            forces are ``kw eta + dw deta/dt`` at each hull point).
        band : (float, float), optional
            The band [rad/s]; default: with a spectrum the central band holding
            ``energy`` of its energy on the grid, else the whole grid.
        energy : float, optional
            Fraction of the spectrum's energy in the default band (0.9: from the 5 % to
            the 95 % point of its cumulative energy).

        Returns
        -------
        BandAttenuation
            ``energy_db``, ``worst_db``, ``worst_frequency`` per channel; ``.table()``.

        Raises
        ------
        ValueError
            A spectrum of the wrong size or negative, a band outside the grid or with
            fewer than 3 grid points.
        """
        w = np.asarray(self.open.w, dtype=float)
        energy = as_float(energy, "energy", low=0.0, high=1.0, low_open=True)
        S = _weights(spectrum, w)
        if band is not None:
            lo, hi = (float(b) for b in band)
            if not (w[0] <= lo < hi <= w[-1]):
                raise ValueError(f"band must be (low, high) within the grid {w[0]:.4g} .. "
                                 f"{w[-1]:.4g} rad/s, got {band!r}")
        else:
            lo, hi = (float(w[0]), float(w[-1])) if S is None else _energy_band(S, w, energy)
        sel = (w >= lo) & (w <= hi)
        if sel.sum() < 3:
            raise ValueError(f"the band {lo:.4g} .. {hi:.4g} rad/s holds {sel.sum()} grid "
                             "points: give a finer grid (wave_response(w=...)) or a wider band")
        ws, Sw = w[sel], (np.ones(sel.sum()) if S is None else S[sel])
        po = scipy.integrate.trapezoid(Sw * np.abs(self.open.H[..., sel]) ** 2, ws, axis=-1)
        pc = scipy.integrate.trapezoid(Sw * np.abs(self.closed.H[..., sel]) ** 2, ws, axis=-1)
        att = self.attenuation_db()[..., sel]
        k = np.argmin(np.where(np.isnan(att), np.inf, att), axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            energy_db = 10.0 * np.log10(po / pc)
        return BandAttenuation(
            outputs=self.open.outputs, inputs=self.open.inputs, band=(lo, hi),
            weighting="flat" if S is None else "spectrum",
            energy=None if (band is not None or S is None) else energy,
            energy_db=energy_db, worst_db=np.take_along_axis(att, k[..., None], -1)[..., 0],
            worst_frequency=ws[k], open_unstable=self.open_unstable, dt=self.dt,
            name=self.name)

    def plot(self, fig=None, *, phase: bool = True, band: tuple[float, float] | None = None):
        """Bode plots, open versus closed loop: ``|H|`` [m/N] and phase, one column per input.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            Figure to draw in.
        phase : bool, optional
            With the phase rows (default).
        band : (float, float), optional
            A band to shade [rad/s] (e.g. ``band_attenuation(sea).band``).

        Returns
        -------
        matplotlib.figure.Figure
            The open loop is labelled :attr:`open_label` (dashed, and a note heading the
            legend, when unstable).
        """
        note = None
        if self.open_unstable:
            note = (f"open loop unstable ({_outside(self.open_unstable, self.dt)}): "
                    "its response is not a steady state")
        return plot_open_closed(self.open, self.closed, title=self.name, fig=fig,
                                open_label=self.open_label, phase=phase, band=band, note=note)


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
        # the disk margins from python-control's frequency response of the balanced
        # realization (of the loop as assembled it is inaccurate with a lag or a delay)
        loop_alpha.append(float(control.disk_margins(Lj, w, skew=0.0)[0]))
    L = loop.loop_transfer()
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
