"""Plots of closed-loop analysis: open versus closed loop frequency responses.

Draws results of :mod:`crane_lti.controllers.margins` (computes no physics) and
returns the :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_open_closed"]


def _unit(name: str) -> str:
    return "rad" if name.startswith("th") else "m"


def plot_open_closed(open_response, closed_response, *, title: str | None = None,
                     fig: Figure | None = None) -> Figure:
    """``|H|`` of each disturbance-to-output channel, open versus closed loop, log-log.

    One panel per output (rows) and input (columns), e.g. ``Fw1, Fw2 -> xP, yP`` in
    m/N; one legend to the right of the panels, outside the data.

    Parameters
    ----------
    open_response, closed_response : FrequencyResponse
        The same channels, e.g. from :meth:`FeedbackLoop.wave_response`.
    title : str, optional
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if (open_response.outputs != closed_response.outputs
            or open_response.inputs != closed_response.inputs):
        raise ValueError("open_response and closed_response must have the same channels")
    outs, ins = open_response.outputs, open_response.inputs
    fig = fig or plt.figure(figsize=(4.2 * len(ins) + 1.6, 3.2 * len(outs)),
                            layout="constrained")
    axes = fig.subplots(len(outs), len(ins), squeeze=False, sharex=True)
    for i, o in enumerate(outs):
        for j, u in enumerate(ins):
            ax = axes[i, j]
            ax.loglog(open_response.w, np.abs(open_response.H[i, j]), label="open loop")
            ax.loglog(closed_response.w, np.abs(closed_response.H[i, j]), label="closed loop")
            unit = "N" if u.startswith("F") else "N m"
            ax.set_ylabel(f"|{u} -> {o}| [{_unit(o)}/{unit}]")
            ax.set_title(f"{u} -> {o}", fontsize=9)
            ax.grid(True, which="both", lw=0.3)
    for j in range(len(ins)):
        axes[-1, j].set_xlabel("w [rad/s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
