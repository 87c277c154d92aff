"""The figure of a load-transfer maneuver run: path, tracking error in mm, commands.

Draws the series of :func:`crane_lti.validation.maneuver_run.run_maneuver` (computes no
physics); returns the :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from crane_lti.outputs import atomic_write

__all__ = ["maneuver_figure", "plot_maneuver"]

_UNITS = {"M": "N m", "F": "N"}


def plot_maneuver(series: Mapping, *, title: str | None = None) -> Figure:
    """Pose and reference, ``|P - P_ref(t)|`` [mm], the applied commands and limits.

    Parameters
    ----------
    series : mapping
        ``t``, ``pose`` and ``pose_ref`` ((n, 2): th2 [rad], s [m]), ``P``, ``P_ref``
        ((n, 2) [m]), ``applied`` and ``limits`` (``{command: ...}``),
        ``waypoint_times`` and ``window_after`` [s].
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.asarray(series["t"])
    names = list(series["applied"])
    fig, axes = plt.subplots(3 + len(names), 1, sharex=True, figsize=(9, 2.2 * (3 + len(names))),
                             layout="constrained")
    pose, ref = np.asarray(series["pose"]), np.asarray(series["pose_ref"])
    for ax, j, label in ((axes[0], 0, "th2 [rad]"), (axes[1], 1, "s [m]")):
        ax.plot(t, pose[:, j], lw=0.8, color="C0", label="plant")
        ax.plot(t, ref[:, j], lw=0.8, ls="--", color="k", label="reference")
        ax.set_ylabel(label)
    err = 1e3 * np.linalg.norm(np.asarray(series["P"]) - np.asarray(series["P_ref"]), axis=1)
    axes[2].plot(t, err, lw=0.7, color="C0", label="|P - P_ref(t)|")
    axes[2].set_ylabel("error [mm]")
    for ax, name in zip(axes[3:], names, strict=True):
        ax.plot(t, series["applied"][name], lw=0.7, color="C0", label=f"{name} applied")
        lim = series["limits"].get(name)
        if lim is not None and np.isfinite(lim):
            ax.axhline(lim, color="C3", lw=0.8, ls="--", label=f"limit +/-{lim:.3g}")
            ax.axhline(-lim, color="C3", lw=0.8, ls="--")
        ax.set_ylabel(f"{name} [{_UNITS.get(name, '-')}]")
    tw = series["waypoint_times"]
    for ax in axes:
        ax.axvspan(tw[0], tw[-1], color="C1", alpha=0.08, label="moving")
        ax.axvspan(*series["window_after"], color="C2", alpha=0.08, label="after arrival")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig


def maneuver_figure(series: Mapping, out_dir, *, name: str = "") -> Path:
    """Write :func:`plot_maneuver` as ``maneuver.png`` into a folder.

    Parameters
    ----------
    series : mapping
        The series of one run.
    out_dir : str or pathlib.Path
        Folder.
    name : str, optional
        Scenario name for the title.

    Returns
    -------
    pathlib.Path
    """
    path = Path(out_dir) / "maneuver.png"
    fig = plot_maneuver(series, title=f"{name}: maneuver" if name else None)
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    finally:
        plt.close(fig)
    return path
