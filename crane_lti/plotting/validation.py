"""Figures of a closed-loop validation run (``crane-lti validate``).

Draws the time series returned by :func:`crane_lti.validation.runner.run_closed_loop`
with ``series=True`` (computes no physics); every function returns the
:class:`matplotlib.figure.Figure`. Legends are outside the axes, on the right.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from crane_lti.outputs import atomic_write

__all__ = ["plot_commands", "plot_load_point", "plot_waves", "validation_figures"]

_UNITS = {"M": "N m", "F": "N"}


def _legend(ax) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)


def _finish(fig: Figure, axes, title: str | None) -> Figure:
    """Grid and outside legend on every axis, time label on the last, the title."""
    for ax in axes:
        ax.grid(alpha=0.3)
        _legend(ax)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig


def plot_load_point(series: Mapping, window=None, *, title: str | None = None) -> Figure:
    """The load point's residual ``P - P_ref``: closed loop in mm, open loop in m.

    Four panels sharing the time axis: for ``xP`` and ``yP``, the open loop (M, F held
    at trim) in metres on its own axis, then the closed loop in millimetres on an axis
    scaled to the closed loop's residual alone (a millimetre residual stays visible
    beside a metre-scale open loop).

    Parameters
    ----------
    series : mapping
        ``t``, ``xP``, ``yP``, ``xP_open``, ``yP_open``, ``P_ref``.
    window : (float, float), optional
        Metric window [s], shaded.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(series["t"])
    ref = np.asarray(series["P_ref"])
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 8.5), layout="constrained")
    for k, (name, i) in enumerate((("xP", 0), ("yP", 1))):
        ax_open, ax_closed = axes[2 * k], axes[2 * k + 1]
        ax_open.plot(t, np.asarray(series[f"{name}_open"]) - ref[i], lw=0.8, color="0.5",
                     label="open loop (M, F at trim)")
        ax_open.set_ylabel(f"{name} - {name}_ref\nopen loop [m]")
        closed_mm = 1e3 * (np.asarray(series[name]) - ref[i])
        ax_closed.plot(t, closed_mm, lw=0.8, color="C0", label="closed loop")
        ax_closed.set_ylabel(f"{name} - {name}_ref\nclosed loop [mm]")
        for ax in (ax_open, ax_closed):
            if window is not None:
                ax.axvspan(*window, color="C2", alpha=0.08, label="metric window")
    return _finish(fig, axes, title)


def plot_commands(series: Mapping, *, title: str | None = None) -> Figure:
    """Commanded and applied M [N m] and F [N] with the actuator limits.

    Parameters
    ----------
    series : mapping
        ``t``, ``commands`` and ``applied`` (``{name: array}``), ``limits`` and
        ``u_trim`` (``{name: value}``).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(series["t"])
    names = list(series["applied"])
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(9, 2.8 * len(names)),
                             layout="constrained", squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        ax.plot(t, series["commands"][name], lw=0.6, color="C1", label=f"{name} command")
        ax.plot(t, series["applied"][name], lw=0.8, color="C0", label=f"{name} applied")
        ax.axhline(series["u_trim"][name], color="k", lw=0.6, ls=":", label="trim")
        lim = series["limits"].get(name)
        if lim is not None and np.isfinite(lim):
            ax.axhline(lim, color="C3", lw=0.8, ls="--", label=f"limit +/-{lim:.3g}")
            ax.axhline(-lim, color="C3", lw=0.8, ls="--")
        ax.set_ylabel(f"{name} [{_UNITS.get(name, '-')}]")
    return _finish(fig, axes[:, 0], title)


def plot_waves(series: Mapping, *, title: str | None = None) -> Figure:
    """Wave forces Fw1, Fw2 [N] and, for a sea, the elevation at H1, H2 [m].

    Parameters
    ----------
    series : mapping
        ``t``, ``forces`` (n, 2) and optionally ``elevation`` (n, 2).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(series["t"])
    has_eta = "elevation" in series
    fig, axes = plt.subplots(2 if has_eta else 1, 1, sharex=True, figsize=(9, 5 if has_eta
                             else 3), layout="constrained", squeeze=False)
    axes = axes[:, 0]
    F = np.asarray(series["forces"])
    for j, name in enumerate(("Fw1", "Fw2")):
        axes[0].plot(t, F[:, j], lw=0.7, label=name)
    axes[0].set_ylabel("wave force [N]")
    if has_eta:
        eta = np.asarray(series["elevation"])
        for j, name in enumerate(("H1", "H2")):
            axes[1].plot(t, eta[:, j], lw=0.7, label=f"elevation at {name}")
        axes[1].set_ylabel("elevation [m]")
    return _finish(fig, axes, title)


def validation_figures(series: Mapping, out_dir, *, window=None, name: str = "") -> list:
    """Write the three figures of a run as PNG files.

    Parameters
    ----------
    series : mapping
        Time series of one run.
    out_dir : str or pathlib.Path
        Folder.
    window : (float, float), optional
        Metric window [s].
    name : str, optional
        Scenario name for the titles.

    Returns
    -------
    list of pathlib.Path
        ``load_point.png``, ``inputs.png``, ``waves.png``.
    """

    out = Path(out_dir)
    paths = []
    for fname, fig in (
        ("load_point.png", plot_load_point(series, window, title=f"{name}: load point P")),
        ("inputs.png", plot_commands(series, title=f"{name}: actuator commands")),
        ("waves.png", plot_waves(series, title=f"{name}: waves")),
    ):
        path = out / fname
        try:
            atomic_write(path, lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=110))
        finally:
            plt.close(fig)
        paths.append(path)
    return paths
