"""The sections of an operability study's ``summary.md`` (written by the one summary
writer, :func:`~crane_lti.validation.summary.write_summary`).

The study (grid, scatter, criterion), the scenario of run 0 (the tables every run
shares), the operability per pose, the limiting Hs per Tp, the failed runs and the
figures; built from summary.json's dictionary with the summary's helpers.
"""

from __future__ import annotations

from collections.abc import Mapping

from crane_lti.validation.summary import (
    figures_section,
    fmt_value,
    md_table,
    scenario_section,
)

__all__ = ["operability_summary"]

_SHOWN_FAILURES = 10


def _study_section(res: Mapping) -> list[str]:
    g, c = res["grid"], res["criterion"]
    crit = [f"RMS |P - P_ref| <= {fmt_value(c['rms_P_max'], 'm')}"]
    if c.get("peak_P_max") is not None:
        crit.append(f"peak |P - P_ref| <= {fmt_value(c['peak_P_max'], 'm')}")
    crit.append(f"saturated share <= {fmt_value(c['saturated_fraction_max'])}")
    if c.get("require_stable"):
        crit.append("stable")
    if c.get("stroke"):
        crit.append("rod within actuators.s_range (where given)")
    rows = [["Hs [m]", ", ".join(fmt_value(v) for v in g["Hs"])],
            ["Tp [s]", ", ".join(fmt_value(v) for v in g["Tp"])],
            ["gamma", fmt_value(g["gamma"])],
            ["headings [rad] (weights)", ", ".join(
                f"{fmt_value(h)} ({fmt_value(w)})"
                for h, w in zip(g["headings"], g["heading_weights"], strict=True))],
            ["realizations per cell and heading", str(g["seeds"])],
            ["master seed", str(g["seed"])],
            ["scatter diagram", str(res["scatter"]["source"])],
            ["criterion (every run of a cell, every heading)", "; ".join(crit)],
            ["runs", f"{res['n_runs']} ({res['n_completed']} finished, {res['n_failed']} "
                     f"failed; {res['computed']} computed by this invocation)"]]
    return ["## Study", "", *md_table(["", "value"], rows), ""]


def _operability_section(res: Mapping) -> list[str]:
    rows = [[fmt_value(p["th2"], "rad"), fmt_value(p["s"], "m"), fmt_value(p["mL"], "kg"),
             f"{p['operability_percent']:.1f} %", f"{p['operability_by_heading_percent']:.1f} %"]
            for p in res["operability"]]
    head = ["th2", "s", "mL", "operability", "by heading (weighted)"]
    tps = list(res["operability"][0]["limiting_Hs"]) if res["operability"] else []
    lim = [[f"{fmt_value(p['th2'])}, {fmt_value(p['s'])}, {fmt_value(p['mL'])}",
            *[fmt_value(p["limiting_Hs"][t], "m") for t in tps]] for p in res["operability"]]
    return ["## Operability", "",
            "Share of time (scatter probability) of the cells where every run of every "
            "heading meets the criterion; by heading: each heading's share weighted by its "
            "weight.", "", *md_table(head, rows), "",
            "Limiting Hs per Tp (largest Hs whose cell and all smaller ones meet it; - "
            "if the smallest does not):", "",
            *md_table(["pose (th2, s, mL)", *[f"Tp {float(t):g} s" for t in tps]], lim), ""]


def _failures_section(res: Mapping) -> list[str]:
    fails = res.get("failures") or []
    if not fails:
        return []
    lines = [f"- run {f['index']}: {f['error']}" for f in fails[:_SHOWN_FAILURES]]
    if len(fails) > _SHOWN_FAILURES:
        lines.append(f"- and {len(fails) - _SHOWN_FAILURES} more (runs.csv: error)")
    return ["## Failed runs", "", "A failed run does not meet the criterion.", "", *lines, ""]


def operability_summary(results: Mapping) -> str:
    """The Markdown summary of an operability study's summary.json dictionary.

    Parameters
    ----------
    results : mapping
        What :func:`~crane_lti.validation.operability.run_operability` returns.

    Returns
    -------
    str
    """
    lines = [f"# Operability summary: {results.get('study', 'operability')}", ""]
    if results.get("description"):
        lines += [results["description"], ""]
    lines += _study_section(results)
    scen = scenario_section(results)
    if scen:
        lines += ["Every run is a one-run scenario like run 0's "
                  "(`crane-lti operability STUDY --out DIR --cell INDEX` writes it):", ""]
        lines += scen
    for section in (_operability_section, _failures_section, figures_section):
        lines += section(results)
    return "\n".join(lines).rstrip() + "\n"
