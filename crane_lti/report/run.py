"""``crane-lti reproduce``: the results of Problems 1 and 2 (and the control headline)
computed, drawn and written to ``results.json`` and ``report.md``.

The sections are computed by :mod:`crane_lti.report.results` and
:mod:`crane_lti.cases.compensation`, drawn by :mod:`crane_lti.report.figures` and
worded by the ``markdown_*`` modules; this module puts them together and writes them.

A run holds the output folder's :class:`~crane_lti.outputs.OutputLock` throughout, and
rewrites results.json and report.md (atomically) after each of its :data:`SECTIONS`:
until the last is done they say ``"complete": false`` and which sections are
``"missing"``, so a late failure (or a kill) keeps what was computed and says what is
not there; a section that raises is named in ``"failed"`` before the error propagates.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from crane_lti.cases.compensation import CONTROL_UNITS, LEVELS, control_results
from crane_lti.outputs import OutputLock, atomic_write_text
from crane_lti.params import CraneParams
from crane_lti.plotting.animation import frame_times
from crane_lti.report.context import ReportContext
from crane_lti.report.control_statements import statements
from crane_lti.report.figures import control_figures, problem1_figures, problem2_figures
from crane_lti.report.maneuver_section import MANEUVER_UNITS, maneuver_section
from crane_lti.report.markdown_control import control_markdown
from crane_lti.report.markdown_problem1 import problem1_markdown
from crane_lti.report.markdown_problem2 import problem2_markdown
from crane_lti.report.markdown_summary import differences_markdown, header_markdown
from crane_lti.report.results import problem1_results, problem2_results
from crane_lti.report.units import UNITS
from crane_lti.report.workspace_section import workspace_section

__all__ = ["SECTIONS", "control_section", "reproduce"]

#: The animated seed scenario: file name, frames per second, simulated s per s.
ANIMATION = ("seed_scenario.gif", 10, 10.0)

#: The sections of a run, in the order computed (``animation`` with ``animate=True``,
#: ``control``, ``workspace`` and ``maneuver`` (``results["control"]["maneuver"]``)
#: unless ``control="off"``); ``missing`` in results.json names them.
SECTIONS = ("problem1", "problem2", "animation", "control", "workspace", "maneuver")
#: The sections that run with the control level.
_CONTROL_SECTIONS = ("control", "workspace", "maneuver")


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


def _error_text(err: BaseException) -> str:
    """``"Type: message"`` on one line (just ``"Type"`` without a message)."""
    msg = " ".join(str(err).split())
    return f"{type(err).__name__}: {msg}" if msg else type(err).__name__


class _Run:
    """One reproduce run: the sections done so far, and their results.json and report.md.

    Parameters
    ----------
    out : Path
        Output folder.
    params : CraneParams
        Parameters of the run.
    sections : list of str
        The sections of this run, in order (from :data:`SECTIONS`).
    """

    def __init__(self, out: Path, params: CraneParams, sections: list[str]) -> None:
        self.out = out
        self.params = params
        self.sections = sections
        self.done: list[str] = []
        self.t0 = time.perf_counter()
        self.results: dict[str, Any] = {"params": params.as_dict()}
        self.obj1: dict = {}
        self.obj2: dict = {}
        self.figs: dict[str, str] = {}
        self.md_animation: list[str] = []
        self.md_control: list[str] = []
        self.md_workspace: list[str] = []
        self.md_maneuver: list[str] = []
        self.units: dict[str, str] = UNITS

    def missing(self) -> list[str]:
        """The sections not done (yet)."""
        return [s for s in self.sections if s not in self.done]

    def _markdown(self, ctx: ReportContext, failed: dict | None) -> list[str]:
        res = self.results
        md = header_markdown(ctx)
        missing = self.missing()
        if missing:
            why = (f"section {failed['section']} failed ({failed['error']}); " if failed
                   else "")
            md += [f"**Incomplete run:** {why}missing: {', '.join(missing)} "
                   '(results.json says `"complete": false`).', ""]
        md += self.md_animation
        if "problem1" in res:
            md += [*problem1_markdown(res["problem1"], self.obj1, self.figs, ctx), ""]
        if "problem2" in res:
            md += [*problem2_markdown(res["problem2"], self.obj2, self.figs, ctx), "",
                   *differences_markdown(res["problem1"], res["problem2"], ctx), ""]
        if "control" in res:
            md += ["", *self.md_control, ""]
        if "workspace" in res:
            md += ["", *self.md_workspace, ""]
        if "maneuver" in res.get("control", {}):
            md += ["", *self.md_maneuver, ""]
        return md

    def write(self, failed: dict | None = None) -> dict:
        """Write results.json and report.md of the sections done; return the results."""
        ctx = ReportContext(self.params, self.results.get("problem2"))
        md = self._markdown(ctx, failed)
        results = dict(self.results)
        results["overrides"] = ctx.overrides
        results["claims"] = [c.as_dict() for c in ctx.claims]
        results["units"] = self.units
        results["wall_time_s"] = time.perf_counter() - self.t0
        results["complete"] = not self.missing()
        results["missing"] = self.missing()
        if failed is not None:
            results["failed"] = failed
        atomic_write_text(self.out / "results.json", json.dumps(_json_clean(results), indent=1))
        atomic_write_text(self.out / "report.md", "\n".join(md) + "\n")
        return results

    def fail(self, section: str, err: BaseException) -> None:
        """Write what is done, with ``failed``; a failure to write is noted on ``err``."""
        # a section that raised (even in its write) is missing, with its lines
        self.results.pop(section, None)
        if section in self.done:
            self.done.remove(section)
        if section == "animation":
            self.md_animation = []
        elif section == "control":
            self.md_control, self.units = [], UNITS
        elif section == "workspace":
            self.md_workspace = []
        elif section == "maneuver":
            self.results.get("control", {}).pop("maneuver", None)
            self.md_maneuver = []
        try:
            self.write({"section": section, "error": _error_text(err)})
        except Exception as werr:  # noqa: BLE001 - reported on the original error
            err.add_note(f"(results.json and report.md of the finished sections could not "
                         f"be written: {_error_text(werr)})")


def _section(run: _Run, name: str, *, figures: bool, t_final: float, control: str) -> None:
    """Compute section ``name`` into ``run``."""
    out, params = run.out, run.params
    if name == "problem1":
        run.results["problem1"], run.obj1 = problem1_results(params, t_final=t_final)
        if figures:
            run.figs.update(problem1_figures(run.obj1, out))
    elif name == "problem2":
        run.results["problem2"], run.obj2 = problem2_results(params)
        if figures:
            run.figs.update(problem2_figures(run.obj2, out))
    elif name == "animation":
        if run.obj1["seed"] is not None:
            run.results["animation"], run.md_animation = _animation(run.obj1["seed"], out)
    elif name == "control":
        run.results["control"], run.md_control, run.units = control_section(
            params, control, out, figures)
    elif name == "workspace":  # the workspace map on the grid of the control level
        run.results["workspace"], run.md_workspace = workspace_section(
            params, control, out, figures)
    else:  # the load-transfer maneuver, into the control results
        run.results["control"]["maneuver"], run.md_maneuver = maneuver_section(
            params, out, figures, animation="animation" in run.sections)
        run.units = {**run.units, **MANEUVER_UNITS}


def reproduce(
    out_dir: str | Path,
    params: CraneParams | None = None,
    *,
    figures: bool = True,
    animate: bool = False,
    t_final: float = 300.0,
    control: str = "off",
    progress: bool = True,
) -> dict:
    """Reproduce the report's results into ``out_dir``.

    Writes ``results.json`` (with a ``units`` map and the ``claims``: every comparison
    with the printed report, its tolerance, verdict and sentence) and ``report.md``
    (with ``figures/*.png``). Both are rewritten (atomically) after each of the
    :data:`SECTIONS` of the run, with ``"complete": false`` and the ``"missing"``
    sections until the last one; a section that raises is named in ``"failed"``
    (``{"section": name, "error": "Type: message"}``), report.md says what is missing,
    and the error propagates.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if needed). It is locked for the run
        (:class:`~crane_lti.outputs.OutputLock`).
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
        :func:`control_section`; the command line runs ``"full"`` by default); with it
        the workspace map (``results["workspace"]``, on the level's grid of
        :data:`crane_lti.report.workspace_section.GRIDS`) and the load-transfer maneuver
        (``results["control"]["maneuver"]``, :mod:`crane_lti.report.maneuver_section`).
    progress : bool, optional
        A progress bar over the sections on stderr, naming the one running (default
        True; the control section adds its own bars for its cases and sea realizations).

    Returns
    -------
    dict
        The content of results.json (``"complete": true``, ``"missing": []``).

    Raises
    ------
    OutputLockedError
        If another run holds ``out_dir`` (one line naming it); nothing is computed.
    OperatingPointError
        If the Problem 2 model has no stable equilibrium (one-line message).
    ValueError
        If ``control`` is none of ``"off"``, ``"quick"``, ``"full"``.
    """
    if isinstance(control, str) and control != "off" and control not in LEVELS:
        raise ValueError(f"control must be 'off' or one of {', '.join(map(repr, LEVELS))}, "
                         f"got {control!r}")
    out = Path(out_dir)
    params = CraneParams() if params is None else params
    sections = [s for s in SECTIONS if (s != "animation" or animate)
                and (s not in _CONTROL_SECTIONS or control != "off")]
    with OutputLock(out, "crane-lti reproduce"):
        run = _Run(out, params, sections)
        results: dict = {}
        bar = tqdm(sections, desc="reproduce", unit="section", disable=not progress,
                   leave=False)
        for name in bar:
            bar.set_postfix_str(name)
            try:
                _section(run, name, figures=figures, t_final=t_final, control=control)
                run.done.append(name)
                results = run.write()
            except (Exception, KeyboardInterrupt) as err:
                run.fail(name, err)
                raise
    return results
