"""``crane-lti reproduce``: the results of Problems 1 and 2 (and the control headline)
computed, drawn and written to ``results.json`` and ``report.md``.

The sections are computed by :mod:`crane_lti.report.results` and
:mod:`crane_lti.cases.compensation`, drawn by :mod:`crane_lti.report.figures` and
worded by the ``markdown_*`` modules; this module puts them together and writes them.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from crane_lti.cases.compensation import CONTROL_UNITS, control_results
from crane_lti.outputs import atomic_write_text
from crane_lti.params import CraneParams
from crane_lti.plotting.animation import frame_times
from crane_lti.report.context import ReportContext
from crane_lti.report.control_statements import statements
from crane_lti.report.figures import control_figures, problem1_figures, problem2_figures
from crane_lti.report.markdown_control import control_markdown
from crane_lti.report.markdown_problem1 import problem1_markdown
from crane_lti.report.markdown_problem2 import problem2_markdown
from crane_lti.report.markdown_summary import differences_markdown, header_markdown
from crane_lti.report.results import problem1_results, problem2_results
from crane_lti.report.units import UNITS

__all__ = ["control_section", "reproduce"]

#: The animated seed scenario: file name, frames per second, simulated s per s.
ANIMATION = ("seed_scenario.gif", 10, 10.0)


def _json_clean(value):
    """Plain JSON types with every ``-0.0`` written as ``0.0``."""
    if isinstance(value, dict):
        return {k: _json_clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_clean(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) + 0.0
    return value


def _animation(seed, out: Path) -> tuple[dict, list[str]]:
    """Write the animated seed scenario: its ``results["animation"]`` and its lines."""
    name, fps, speed = ANIMATION
    tic = time.perf_counter()
    seed.animate(out / name, fps=fps, speed=speed)
    entry = {"path": name, "fps": fps, "speed": speed,
             "frames": len(frame_times(seed.t, fps, speed)),
             "wall_time_s": time.perf_counter() - tic}
    return entry, [f"Animation of the seed scenario ({speed:g} s of simulated time per "
                   f"second): [{name}]({name}).", ""]


def control_section(params: CraneParams, level: str, out: Path,
                    figures: bool = True) -> tuple[dict, list[str], dict]:
    """``results["control"]``, the markdown section and the units map for ``reproduce``.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    level : str
        ``"quick"`` or ``"full"`` (:data:`crane_lti.cases.compensation.LEVELS`).
    out : Path
        Output folder (figures go to ``out/figures``).
    figures : bool, optional
        Draw the figures.

    Returns
    -------
    control : dict
        With its ``statements``.
    markdown : list of str
        The lines of the section.
    units : dict
        :data:`~crane_lti.report.units.UNITS` extended by
        :data:`crane_lti.cases.compensation.CONTROL_UNITS`.
    """
    control, data = control_results(params, level)
    figs = control_figures(data, out) if figures and data else {}
    control["statements"] = [s.as_dict() for s in statements(control)]
    return control, control_markdown(control, figs), {**UNITS, **CONTROL_UNITS}


def reproduce(
    out_dir: str | Path,
    params: CraneParams | None = None,
    *,
    figures: bool = True,
    animate: bool = False,
    t_final: float = 300.0,
    control: str = "off",
) -> dict:
    """Reproduce the report's results into ``out_dir``.

    Writes ``results.json`` (with a ``units`` map and the ``claims``: every comparison
    with the printed report, its tolerance, verdict and sentence) and ``report.md``
    (with ``figures/*.png``).

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if needed).
    params : CraneParams, optional
        Parameters (default: the defaults of docs/parameters.md); overrides are named
        in the first lines of report.md.
    figures : bool, optional
        Also draw the figures.
    animate : bool, optional
        Also write ``seed_scenario.gif``, the animated seed scenario.
    t_final : float, optional
        End of the seed scenario [s].
    control : str, optional
        The load-motion compensation headline (``results["control"]``, a section of
        report.md): ``"off"`` (default here), ``"quick"`` or ``"full"`` (see
        :func:`control_section`; the command line runs ``"full"`` by default).

    Returns
    -------
    dict
        The content of results.json.

    Raises
    ------
    OperatingPointError
        If the Problem 2 model has no stable equilibrium (one-line message).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params = CraneParams() if params is None else params
    t0 = time.perf_counter()
    p1, obj1 = problem1_results(params, t_final=t_final)
    p2, obj2 = problem2_results(params)
    results: dict[str, Any] = {"params": params.as_dict(), "problem1": p1, "problem2": p2}
    figs = {**problem1_figures(obj1, out), **problem2_figures(obj2, out)} if figures else {}
    ctx = ReportContext(params, p2)
    md = header_markdown(ctx)
    if animate and obj1["seed"] is not None:
        results["animation"], lines = _animation(obj1["seed"], out)
        md += lines
    md += [*problem1_markdown(p1, obj1, figs, ctx), "", *problem2_markdown(p2, obj2, figs, ctx),
           "", *differences_markdown(p1, p2, ctx), ""]
    units = UNITS
    if control != "off":
        results["control"], md_control, units = control_section(params, control, out, figures)
        md += ["", *md_control, ""]
    results["overrides"] = ctx.overrides
    results["claims"] = [c.as_dict() for c in ctx.claims]
    results["units"] = units
    results["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out / "results.json", json.dumps(_json_clean(results), indent=1))
    atomic_write_text(out / "report.md", "\n".join(md) + "\n")
    return results
