"""Figures of an operability study (``crane-lti operability``); they compute no physics.

* :func:`plot_cell_map`: per pose, the worst residual RMS of each (Hs, Tp) cell as a
  heatmap, the criterion's contour and the failing cells crossed;
* :func:`plot_operability`: the operability of each pose;
* :func:`plot_limiting_hs`: the limiting Hs versus Tp of each pose.

Every function returns the :class:`matplotlib.figure.Figure`;
:func:`operability_figures` writes them all (PNG, atomically).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from crane_lti.outputs import atomic_write

__all__ = ["operability_figures", "plot_cell_map", "plot_limiting_hs", "plot_operability"]


def _pose_label(pose: Mapping) -> str:
    return f"th2 {pose['th2']:g} rad, s {pose['s']:g} m, mL {pose['mL']:.3g} kg"


def plot_cell_map(Hs: Sequence[float], Tp: Sequence[float], rms: np.ndarray,
                  ok: np.ndarray, rms_max: float, *, title: str | None = None) -> Figure:
    """The worst RMS |P - P_ref| per sea state, the criterion's contour, failing cells.

    Parameters
    ----------
    Hs, Tp : sequence of float
        The grid [m], [s] (the cells are drawn evenly spaced, labelled by value).
    rms : numpy.ndarray, shape (len(Hs), len(Tp))
        Worst RMS over the cell's runs [m] (NaN: no finished run).
    ok : numpy.ndarray of bool, shape (len(Hs), len(Tp))
        The cells where every run meets the criterion.
    rms_max : float
        The criterion's RMS limit [m] (contoured).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rms, ok = np.asarray(rms, dtype=float), np.asarray(ok, dtype=bool)
    fig, ax = plt.subplots(figsize=(6.5, 4.8), layout="constrained")
    mesh = ax.pcolormesh(np.arange(len(Tp) + 1) - 0.5, np.arange(len(Hs) + 1) - 0.5,
                         np.ma.masked_invalid(rms), cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="worst RMS |P - P_ref| [m]")
    if len(Hs) > 1 and len(Tp) > 1 and np.isfinite(rms).any():
        finite = np.where(np.isfinite(rms), rms, np.nanmax(rms))
        ax.contour(np.arange(len(Tp)), np.arange(len(Hs)), finite, levels=[rms_max],
                   colors="w", linewidths=1.5)
    bad = np.argwhere(~ok)
    if bad.size:
        ax.plot(bad[:, 1], bad[:, 0], "x", color="r", ms=10, mew=2,
                label="fails the criterion")
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.12), fontsize=8)
    ax.set_xticks(range(len(Tp)), [f"{t:g}" for t in Tp])
    ax.set_yticks(range(len(Hs)), [f"{h:g}" for h in Hs])
    ax.set_xlabel("Tp [s]")
    ax.set_ylabel("Hs [m]")
    ax.set_title(title or f"criterion contour: RMS = {rms_max:g} m", fontsize=9)
    return fig


def plot_operability(poses: Sequence[Mapping], *, title: str | None = None) -> Figure:
    """The operability [%] of each pose (bars).

    Parameters
    ----------
    poses : sequence of mapping
        ``th2``, ``s``, ``mL``, ``operability_percent`` per pose.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(poses) + 2.0), layout="constrained")
    y = np.arange(len(poses))
    ax.barh(y, [p["operability_percent"] for p in poses], color="C0")
    ax.set_yticks(y, [_pose_label(p) for p in poses], fontsize=8)
    ax.set_xlim(0.0, 100.0)
    ax.set_xlabel("operability [%] (share of time, scatter-weighted)")
    ax.grid(alpha=0.3, axis="x")
    if title:
        ax.set_title(title)
    return fig


def plot_limiting_hs(Tp: Sequence[float], poses: Sequence[Mapping], *,
                     title: str | None = None) -> Figure:
    """The limiting Hs versus Tp of each pose (a gap where even the smallest Hs fails).

    Parameters
    ----------
    Tp : sequence of float
        The peak periods [s].
    poses : sequence of mapping
        ``limiting_Hs`` (``{str(Tp): Hs or None}``) and the pose per pose.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    for p in poses:
        hs = [p["limiting_Hs"][str(float(t))] for t in Tp]
        ax.plot(Tp, [np.nan if h is None else h for h in hs], "o-", label=_pose_label(p))
    ax.set_xlabel("Tp [s]")
    ax.set_ylabel("limiting Hs [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    finally:
        plt.close(fig)
    return path


def operability_figures(Hs, Tp, rms: np.ndarray, poses: Sequence[Mapping], rms_max: float,
                        out: str | Path, *, name: str = "") -> list[Path]:
    """Write ``cells_pose<P>.png`` per pose, ``operability.png`` and ``limiting_hs.png``.

    Parameters
    ----------
    Hs, Tp : sequence of float
        The grid [m], [s].
    rms : numpy.ndarray, shape (poses, len(Hs), len(Tp))
        Worst RMS |P - P_ref| per pose and cell [m].
    poses : sequence of mapping
        Per pose: ``th2``, ``s``, ``mL``, ``operability_percent``, ``limiting_Hs``,
        ``cells_ok``.
    rms_max : float
        The criterion's RMS limit [m].
    out : str or pathlib.Path
        The folder.
    name : str, optional
        The study's name (in the titles).

    Returns
    -------
    list of pathlib.Path
    """
    out = Path(out)
    paths = [_save(plot_cell_map(Hs, Tp, rms[p], np.asarray(pose["cells_ok"]), rms_max,
                                 title=f"{name}: {_pose_label(pose)}\nworst RMS per cell, "
                                       f"contour RMS = {rms_max:g} m"),
                   out / f"cells_pose{p}.png") for p, pose in enumerate(poses)]
    paths.append(_save(plot_operability(poses, title=f"{name}: operability per pose"),
                       out / "operability.png"))
    paths.append(_save(plot_limiting_hs(Tp, poses, title=f"{name}: limiting Hs"),
                       out / "limiting_hs.png"))
    return paths
