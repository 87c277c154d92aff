"""The workspace map's figure: feasible and unstable regions, the design's dB and margins.

Draws the dictionary of :meth:`WorkspaceMap.as_dict
<crane_lti.validation.workspace.WorkspaceMap.as_dict>` (or of
:meth:`WorkspaceAnalysis.as_dict <crane_lti.analysis.workspace.WorkspaceAnalysis.as_dict>`,
or the ``workspace`` section of results.json), computing no physics.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

__all__ = ["plot_workspace"]


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around grid points (midpoints; half a step beyond the ends)."""
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _grid(data: Mapping, field: str, k: int) -> np.ndarray:
    """The field on the (th2, s) grid of payload index ``k`` (NaN for None)."""
    th2, s, mL = data["th2"], data["s"], data["mL"]
    out = np.full((len(th2), len(s)), np.nan)
    for p in data["poses"]:
        if p["mL"] == mL[k] and field in p and p[field] is not None:
            out[th2.index(p["th2"]), s.index(p["s"])] = float(p[field])
    return out


def _regions(ax, data: Mapping, k: int, hatch: bool = True) -> None:
    """Infeasible cells grey, open-loop unstable cells hatched (or not), the poses as dots."""
    th2, s = np.asarray(data["th2"]), np.asarray(data["s"])
    xe, ye = _edges(s), _edges(th2)
    infeasible = _grid(data, "feasible", k) == 0
    unstable = _grid(data, "unstable", k) == 1
    ax.pcolormesh(xe, ye, np.where(infeasible, 1.0, np.nan), cmap="Greys", vmin=0, vmax=1.6,
                  alpha=0.6, shading="flat", zorder=2)
    for i, j in zip(*np.nonzero(unstable & hatch), strict=True):
        ax.add_patch(Rectangle((xe[j], ye[i]), xe[j + 1] - xe[j], ye[i + 1] - ye[i],
                               fill=False, hatch="//", edgecolor="red", linewidth=0.6,
                               zorder=3))
    S, T = np.meshgrid(s, th2)
    ax.plot(S.ravel(), T.ravel(), "k.", ms=3, zorder=4)
    ax.set_xlabel("s [m]")
    ax.set_ylabel("th2 [rad]")
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])


def _contours(ax, data: Mapping, field: str, k: int, fmt: str | None, **kwargs) -> None:
    Z = _grid(data, field, k)
    if Z.shape[0] < 2 or Z.shape[1] < 2 or np.isfinite(Z).sum() < 3:
        return
    cs = ax.contour(np.asarray(data["s"]), np.asarray(data["th2"]), Z, zorder=5, **kwargs)
    if fmt is not None:
        ax.clabel(cs, fmt=fmt, fontsize=7)


def plot_workspace(data: Mapping, *, mL_index: int = 0, title: str | None = None) -> Figure:
    """Two panels over (s, th2): the envelope, and the design's attenuation and margins.

    Left: infeasible poses (a trim beyond an actuator limit) grey, open-loop unstable
    poses hatched red, contours of the largest open-loop real part [1/s] and of the trim
    F headroom [N]. Right: the same regions, the design's nominal attenuation [dB] as
    filled contours and its MIMO disk margin as contour lines.

    Parameters
    ----------
    data : mapping
        ``as_dict()`` of a workspace map (or analysis).
    mL_index : int, optional
        Which payload mass of the map (default the first).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not 0 <= mL_index < len(data["mL"]):
        raise ValueError(f"mL_index must be in [0, {len(data['mL']) - 1}], got {mL_index!r}")
    with plt.rc_context({"hatch.linewidth": 1.5}):
        return _figure(data, mL_index, title)


def _figure(data: Mapping, k: int, title: str | None) -> Figure:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True, layout="constrained")
    _regions(ax1, data, k)
    _contours(ax1, data, "max_real", k, "%+.3f", colors="tab:red", linewidths=0.8)
    _contours(ax1, data, "headroom_F", k, "%.2g", colors="tab:blue", linewidths=0.8,
              linestyles="dashed")
    ax1.set_title("envelope: max Re [1/s] (red), F headroom [N] (blue)", fontsize=9)
    Z = _grid(data, "attenuation_db", k)
    if Z.shape[0] >= 2 and Z.shape[1] >= 2 and np.isfinite(Z).sum() >= 3:
        cf = ax2.contourf(np.asarray(data["s"]), np.asarray(data["th2"]), Z, levels=12,
                          cmap="viridis", zorder=0)
        fig.colorbar(cf, ax=ax2, label="nominal attenuation [dB]")
    _regions(ax2, data, k, hatch=False)
    _contours(ax2, data, "disk_alpha", k, "%.2f", colors="white", linewidths=0.8)
    _contours(ax2, data, "max_real", k, None, levels=[0.0], colors="red", linewidths=2.0)
    ax2.set_title("design: attenuation [dB] (fill), disk margin (white), open-loop "
                  "stability border (red)", fontsize=9)
    handles = [Patch(facecolor="0.6", alpha=0.6, label="infeasible trim"),
               Patch(facecolor="none", edgecolor="tab:red", hatch="//",
                     label="open loop unstable")]
    ax1.legend(handles=handles, loc="upper left", fontsize=8)
    ax2.legend(handles=[Patch(facecolor="0.6", alpha=0.6, label="infeasible trim"),
                        Line2D([], [], color="red", lw=2.0,
                               label="open-loop stability border (max Re = 0)")],
               loc="upper left", fontsize=8)
    mL = data["mL"][k]
    fig.suptitle(title or f"workspace map, mL = {mL:.4g} kg")
    return fig
