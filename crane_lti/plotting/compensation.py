"""Plots of the compensation headline: the load point and the commands, open versus closed.

Draws the time series that :func:`crane_lti.cases.compensation.control_results` returns
(``data["series"][case]``, as made by :func:`crane_lti.validation.runner.run_closed_loop`)
and computes no physics. Every axis carries its unit.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_commands", "plot_load_point"]


def _finish(fig: Figure, ax, title: str | None) -> Figure:
    """One figure legend (the handles of ``ax``) outside on the right, and the title."""
    h, lab = ax.get_legend_handles_labels()
    fig.legend(h, lab, loc="outside right upper", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_load_point(series: Mapping[str, Mapping], *, title: str | None = None) -> Figure:
    """``xP - xP_ref`` and ``yP - yP_ref`` over time, open loop and each closed loop.

    Parameters
    ----------
    series : mapping
        ``{label: series}`` with ``t``, ``xP``, ``yP``, ``xP_open``, ``yP_open``,
        ``P_ref``; the open loop is drawn once (from the first).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not series:
        raise ValueError("series must hold at least one run")
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.5), layout="constrained", sharex="col")
    first = next(iter(series.values()))
    t0 = np.asarray(first["t"])
    ref0 = np.asarray(first["P_ref"], dtype=float)
    for i, c in enumerate(("xP", "yP")):
        axes[i, 0].plot(t0, np.asarray(first[f"{c}_open"]) - ref0[i], color="0.5", lw=0.8,
                        label="open loop (M, F at trim)")
        for label, s in series.items():
            t = np.asarray(s["t"])
            ref = np.asarray(s["P_ref"], dtype=float)
            axes[i, 0].plot(t, np.asarray(s[c]) - ref[i], lw=0.8, label=label)
            axes[i, 1].plot(t, (np.asarray(s[c]) - ref[i]) * 1e3, lw=0.8, label=label)
        axes[i, 0].set_ylabel(f"{c} - {c}_ref [m]")
        axes[i, 1].set_ylabel(f"{c} - {c}_ref [mm]")
        axes[i, 1].set_title("closed loop only", fontsize=9)
        for ax in axes[i]:
            ax.grid(True, lw=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return _finish(fig, axes[0, 0], title)


def plot_commands(series: Mapping[str, Mapping], *, title: str | None = None) -> Figure:
    """Applied M and F of each closed loop, with the trim and the limits.

    Parameters
    ----------
    series : mapping
        ``{label: series}`` with ``t``, ``applied`` (``{"M", "F"}``), ``limits`` and
        ``u_trim``.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not series:
        raise ValueError("series must hold at least one run")
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), layout="constrained", sharex=True)
    first = next(iter(series.values()))
    for ax, c, unit in zip(axes, ("M", "F"), ("N m", "N"), strict=True):
        for label, s in series.items():
            ax.plot(np.asarray(s["t"]), np.asarray(s["applied"][c]), lw=0.8, label=label)
        lim = float(first["limits"][c])
        ax.axhline(float(first["u_trim"][c]), color="0.4", ls=":", lw=0.8, label="trim")
        for v in (-lim, lim):
            ax.axhline(v, color="r", ls="--", lw=0.8, label="limit" if v > 0 else None)
        ax.set_ylabel(f"{c} applied [{unit}]")
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("t [s]")
    return _finish(fig, axes[0], title)
