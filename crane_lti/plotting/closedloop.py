"""Plots of closed-loop analysis: open versus closed loop frequency responses.

Draws results of :mod:`crane_lti.controllers.margins` (computes no physics) and
returns the :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_open_closed"]


def _unit(name: str) -> str:
    return "rad" if name.startswith("th") else "m"


def _check(open_response, closed_response, band) -> tuple[float, float] | None:
    if (open_response.outputs != closed_response.outputs
            or open_response.inputs != closed_response.inputs):
        raise ValueError("open_response and closed_response must have the same channels")
    if band is None:
        return None
    lo, hi = (float(b) for b in band)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"band must be (low, high) with 0 < low < high [rad/s], got {band!r}")
    return lo, hi


def plot_open_closed(open_response, closed_response, *, title: str | None = None,
                     fig: Figure | None = None, open_label: str = "open loop",
                     phase: bool = True, band: tuple[float, float] | None = None,
                     note: str | None = None) -> Figure:
    """Bode plot of each disturbance-to-output channel, open versus closed loop.

    Per output two rows: ``|H|`` (log-log) and, with ``phase``, the phase [deg]
    (wrapped to (-180, 180], as :func:`~crane_lti.plotting.linear.plot_bode`); one
    column per input, e.g. ``Fw1, Fw2 -> xP, yP`` in m/N; one legend to the right of
    the panels, outside the data. An unstable open loop is drawn dashed (its
    frequency response is not a steady state) under ``open_label``.

    Parameters
    ----------
    open_response, closed_response : FrequencyResponse
        The same channels, e.g. from :meth:`FeedbackLoop.wave_response`.
    title : str, optional
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.
    open_label : str, optional
        Legend entry of the open loop, e.g. ``"open loop (unstable: 2 poles outside
        the unit circle)"``; a label containing ``"unstable"`` is drawn dashed.
    phase : bool, optional
        Add the phase rows (default).
    band : (float, float), optional
        A frequency band to shade [rad/s] (e.g. the wave band of
        :meth:`WaveResponse.band_attenuation`).
    note : str, optional
        A note heading the legend (e.g. that the open loop is unstable).

    Returns
    -------
    matplotlib.figure.Figure
    """
    band = _check(open_response, closed_response, band)
    outs, ins = open_response.outputs, open_response.inputs
    per = 2 if phase else 1
    fig = fig or plt.figure(figsize=(max(4.2 * len(ins) + 2.4, 7.0),
                                     (2.0 * per + 1.2) * len(outs) + 0.4), layout="constrained")
    axes = fig.subplots(per * len(outs), len(ins), squeeze=False, sharex=True)
    style = "--" if "unstable" in open_label else "-"
    open_label = open_label.replace(" (", "\n(", 1)  # a long label on two lines
    for i, o in enumerate(outs):
        for j, u in enumerate(ins):
            ax = axes[per * i, j]
            ax.loglog(open_response.w, np.abs(open_response.H[i, j]), style, label=open_label)
            ax.loglog(closed_response.w, np.abs(closed_response.H[i, j]), label="closed loop")
            unit = "N" if u.startswith("F") else "N m"
            ax.set_ylabel(f"|{u} -> {o}| [{_unit(o)}/{unit}]")
            ax.set_title(f"{u} -> {o}", fontsize=9)
            panels = [ax]
            if phase:
                ap = axes[per * i + 1, j]
                ap.semilogx(open_response.w, np.degrees(np.angle(open_response.H[i, j])), style)
                ap.semilogx(closed_response.w, np.degrees(np.angle(closed_response.H[i, j])))
                ap.set_ylabel(f"phase {u} -> {o} [deg]")
                ap.set_ylim(-190, 190)
                ap.set_yticks([-180, -90, 0, 90, 180])
                panels.append(ap)
            for a in panels:
                a.grid(True, which="both", lw=0.3)
                if band is not None:
                    a.axvspan(*band, color="0.85", zorder=0,
                              label="wave band" if a is ax else None)
    for j in range(len(ins)):
        axes[-1, j].set_xlabel("w [rad/s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8,
               title="\n".join(textwrap.wrap(note, 34)) if note else None, title_fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
