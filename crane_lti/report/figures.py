"""The figures of ``crane-lti reproduce``: the figure writer and the figure sets of
Problem 1, Problem 2 and the control section.

The plots are drawn by :mod:`crane_lti.plotting` (no physics here); each set saves its
figures with a writer ``save(fig, out, name) -> relative path`` (default
:func:`save_figure`), so a test can keep the figures instead.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from crane_lti.outputs import atomic_write
from crane_lti.plotting import linear as plots
from crane_lti.plotting.compensation import plot_commands, plot_load_point
from crane_lti.plotting.inverse import plot_wave_forces
from crane_lti.plotting.simulation import plot_seed_figures

__all__ = ["control_figures", "problem1_figures", "problem2_figures", "save_figure"]

#: ``save(fig, out, name) -> path relative to out`` (closes the figure).
SaveFigure = Callable[[Figure, Path | None, str], str]


def save_figure(fig: Figure, out: Path, name: str) -> str:
    """Write ``fig`` to ``out/figures/<name>.png`` atomically and close it.

    The PNG is written to a temporary file in the same folder, then moved over the
    target (:func:`crane_lti.outputs.atomic_write`), so a reader never sees a
    half-written figure.

    Parameters
    ----------
    fig : Figure
        The figure (closed afterwards, also on error).
    out : Path
        Output folder (``figures/`` is created in it if needed).
    name : str
        File name without the extension.

    Returns
    -------
    str
        ``figures/<name>.png``, the path relative to ``out``.
    """
    path = Path(out) / "figures" / f"{name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110,
                                                  bbox_inches="tight"))
    finally:
        plt.close(fig)
    return f"figures/{name}.png"


def problem1_figures(obj: Mapping, out: Path | None,
                     save: SaveFigure = save_figure) -> dict[str, str]:
    """Figures 1.1-1.3 of the seed scenario (none if it was not computed).

    Parameters
    ----------
    obj : mapping
        The result objects of :func:`~crane_lti.report.results.problem1_results`.
    out : Path or None
        Output folder (passed to ``save``).
    save : callable, optional
        The figure writer.

    Returns
    -------
    dict
        ``{"fig1_1": relative path, ...}``.
    """
    if obj["seed"] is None:
        return {}
    figs = plot_seed_figures(obj["seed"])
    return {f"fig1_{i + 1}": save(f, out, f"fig1_{i + 1}") for i, f in enumerate(figs)}


def problem2_figures(obj: Mapping, out: Path | None,
                     save: SaveFigure = save_figure) -> dict[str, str]:
    """Figures 2.1-2.3 and, if section 2.3 was computed, Figure 2.4.

    Parameters
    ----------
    obj : mapping
        The result objects of :func:`~crane_lti.report.results.problem2_results`.
    out : Path or None
        Output folder (passed to ``save``).
    save : callable, optional
        The figure writer.

    Returns
    -------
    dict
        ``{"fig2_1": relative path, ...}``.
    """
    figs = {}
    figs["fig2_1"] = save(plots.plot_equilibria(obj["model"], obj["equilibria"]), out, "fig2_1")
    figs["fig2_2"] = save(plots.plot_mode_shapes(obj["modes"]), out, "fig2_2")
    figs["fig2_3"] = save(
        plots.plot_frf(
            obj["frf_damped"], obj["frf_undamped"], labels=["damped", "undamped (D = 0)"],
            resonances=obj["modes"].omega, asymptotes=obj["asymptotes"],
        ),
        out,
        "fig2_3",
    )
    if "not_computed" not in obj["inverse"]:
        figs["fig2_4"] = save(plot_wave_forces(obj["inverse"]), out, "fig2_4")
    return figs


def control_figures(data: Mapping, out: Path | None,
                    save: SaveFigure = save_figure) -> dict[str, str]:
    """The control figures: load point and commands, and the wave-force FRF.

    Parameters
    ----------
    data : mapping
        ``series`` and ``loops`` from :func:`crane_lti.cases.compensation.control_results`.
    out : Path or None
        Output folder (passed to ``save``).
    save : callable, optional
        The figure writer.

    Returns
    -------
    dict
        ``{name: relative path}``.
    """
    figs: dict[str, str] = {}
    series = data.get("series", {})
    labels = {"seed_compensation": "report's waves, exact P(q_hat) and dynamics",
              "seed_compensation_linear": "report's waves, linear C_P x",
              "jonswap_compensation": "JONSWAP, exact P(q_hat) and dynamics"}
    rw = {labels[k]: series[k] for k in ("seed_compensation", "seed_compensation_linear")
          if k in series}
    if rw:
        figs["control_load_point"] = save(
            plot_load_point(rw, title="Load point, report's waves"), out, "control_load_point")
        figs["control_commands"] = save(plot_commands(rw, title="Commands, report's waves"),
                                        out, "control_commands")
    if "jonswap_compensation" in series:
        figs["control_load_point_jonswap"] = save(
            plot_load_point({labels["jonswap_compensation"]: series["jonswap_compensation"]},
                            title="Load point, JONSWAP"), out, "control_load_point_jonswap")
    loop = data.get("loops", {}).get("report_waves")
    if loop is not None:
        figs["control_wave_frf"] = save(loop.wave_response().plot(), out, "control_wave_frf")
    return figs
