"""The workspace section of ``crane-lti reproduce``: ``results["workspace"]`` and its
lines in report.md.

:func:`crane_lti.validation.workspace.workspace_map` of the default design
(:data:`~crane_lti.validation.workspace.WORKSPACE_SCENARIO`, with the run's parameters)
on the grid of the control level (:data:`GRIDS`), its figure and a short summary.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from crane_lti.params import CraneParams
from crane_lti.plotting.workspace import plot_workspace
from crane_lti.report.figures import save_figure
from crane_lti.validation.workspace import WORKSPACE_SCENARIO, workspace_map

__all__ = ["GRIDS", "workspace_markdown", "workspace_section"]

#: The map's grid ``(th2 [rad], s [m])`` per control level.
GRIDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "quick": ((0.0, 0.4, 0.8), (18.0, 23.0, 28.0)),
    "full": ((0.0, 0.2, 0.4, 0.6, 0.8), (18.0, 21.0, 24.0, 27.0)),
}


def _scenario(params: CraneParams) -> dict:
    """The default design with the run's parameter overrides (plant and design)."""
    base = CraneParams().as_dict()
    over = {k: v for k, v in params.as_dict().items() if v != base[k]}
    return {**WORKSPACE_SCENARIO, "plant": {**WORKSPACE_SCENARIO["plant"], "params": over},
            "design": {"params": over}}


def workspace_section(params: CraneParams, level: str, out: Path,
                      figures: bool = True) -> tuple[dict, list[str]]:
    """``results["workspace"]`` and the lines of its section.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    level : str
        A key of :data:`GRIDS` (the control level).
    out : Path
        Output folder (the figure goes to ``out/figures/workspace.png``).
    figures : bool, optional
        Draw the figure.

    Returns
    -------
    dict, list of str
    """
    if level not in GRIDS:
        raise ValueError(f"level must be one of {', '.join(GRIDS)}, got {level!r}")
    th2, s = GRIDS[level]
    result = workspace_map(th2, s, scenario=_scenario(params)).as_dict()
    result["level"] = level
    fig = save_figure(plot_workspace(result), out, "workspace") if figures else None
    return result, workspace_markdown(result, fig)


def _poses(data: Mapping, key: str, value: bool = True) -> str:
    """The poses whose ``key`` is ``value``, as ``(th2, s)`` pairs."""
    ps = [p for p in data["poses"] if p[key] == value]
    return ", ".join(f"({p['th2']:g}, {p['s']:g})" for p in ps) or "none"


def workspace_markdown(data: Mapping, figure: str | None = None) -> list[str]:
    """The section's lines from ``results["workspace"]``.

    Parameters
    ----------
    data : mapping
        ``results["workspace"]``.
    figure : str, optional
        Relative path of the figure.

    Returns
    -------
    list of str
    """
    designed = [p for p in data["poses"] if p["design_reason"] == ""]
    db = np.array([p["attenuation_db"] for p in designed], dtype=float)
    alpha = np.array([p["disk_alpha"] for p in designed], dtype=float)
    lim = data["limits"]
    lines = ["## Workspace map", "",
             f"Trim of the reduced crane (free M, F) on a {len(data['th2'])} x "
             f"{len(data['s'])} grid of (th2 [rad], s [m]), limits |M| <= {lim['M']:.3g} N m, "
             f"|F| <= {lim['F']:.3g} N; the recipe `{data['recipe']['recipe']}` designed at "
             f"every feasible pose ({data['seconds']:.1f} s).", "",
             f"- infeasible trims (th2, s): {_poses(data, 'feasible', False)}",
             f"- open-loop unstable at the held trim (th2, s): {_poses(data, 'unstable')}"]
    if designed:
        lines.append(f"- {len(designed)} designs: nominal attenuation {db.min():.1f} to "
                     f"{db.max():.1f} dB (linear, against the rigid crane), MIMO disk "
                     f"margin >= {alpha.min():.2f}")
    if figure:
        lines += ["", f"![workspace map]({figure})"]
    return lines
