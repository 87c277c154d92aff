"""``summary.md`` of a maneuver run of ``crane-lti validate``.

The sections of :mod:`crane_lti.validation.summary` that a maneuver has (the scenario,
the figures) and its own: the path (waypoints, profile, peaks, the scheduling grid) and
the metrics of :mod:`crane_lti.validation.maneuver_metrics` over the runs, then per run.
"""

from __future__ import annotations

from collections.abc import Mapping

from crane_lti.validation.maneuver_metrics import MANEUVER_METRICS
from crane_lti.validation.summary import figures_section, fmt_value, md_table, scenario_section

__all__ = ["maneuver_path_section", "maneuver_runs_section", "summarize_maneuver"]

_MEANING = {
    "rms_track_m": "RMS |P - P_ref(t)| from the first to the last waypoint",
    "max_track_m": "max |P - P_ref(t)| from the first to the last waypoint",
    "rms_after_m": "RMS |P - P_ref| from 30 s after the last waypoint to the end",
    "settling_time_s": "settling time after the last waypoint",
    "attenuation_after_db": "attenuation after arrival (rigid crane / closed RMS)",
    "peak_M": "peak |M| applied", "peak_F": "peak |F| applied",
    "saturated_fraction": "share of samples with a command saturated",
    "stable": "share of stable runs",
}


def maneuver_path_section(results: Mapping) -> list[str]:
    """The waypoints, the profile and its peaks, the scheduling grid.

    Parameters
    ----------
    results : mapping
        A maneuver run's results (empty lines if it has none of this section's data).

    Returns
    -------
    list of str
    """
    m = results.get("maneuver")
    if not m:
        return []
    rows = [[fmt_value(t, "s"), fmt_value(a, "rad"), fmt_value(s, "m")]
            for t, a, s in m["waypoints"]]
    b = m["bounds"]
    return ["## Maneuver", "", *md_table(["t", "th2", "s"], rows), "",
            f"Profile `{m['profile']}` ({m['continuity']}); peaks: th2 rate "
            f"{fmt_value(b['th2']['rate'], 'rad/s')}, s rate {fmt_value(b['s']['rate'], 'm/s')}.",
            f"Scheduled over th2 {m['grid']['th2']} rad x s {m['grid']['s']} m.", ""]


def maneuver_runs_section(results: Mapping) -> list[str]:
    """The metrics over the runs (mean, min, max), then per run.

    Parameters
    ----------
    results : mapping
        A maneuver run's results (empty lines if it has none of this section's data).

    Returns
    -------
    list of str
    """
    agg, units = results.get("aggregate", {}), results.get("units", {})
    rows = [[_MEANING[k], fmt_value(agg[k]["mean"], units.get(k, "")),
             fmt_value(agg[k]["min"], units.get(k, "")),
             fmt_value(agg[k]["max"], units.get(k, ""))]
            for k in MANEUVER_METRICS if k in agg]
    out = ["## Metrics", "", f"Over {results.get('n_completed', 0)} run(s).", "",
           *md_table(["metric", "mean", "min", "max"], rows), ""]
    runs = results.get("runs", [])
    if runs:
        cols = [k for k in MANEUVER_METRICS if k in runs[0]]
        body = [[str(r.get("run", i)), str(r.get("seed", "-")),
                 *[fmt_value(r.get(k)) for k in cols]] for i, r in enumerate(runs)]
        out += ["Per run:", "", *md_table(["run", "seed", *cols], body), ""]
    if results.get("n_failed"):
        out += [f"{results['n_failed']} run(s) failed (results.json: failures).", ""]
    return out


def summarize_maneuver(results: Mapping) -> str:
    """The Markdown summary of a maneuver run's results dictionary.

    Parameters
    ----------
    results : mapping
        What ``crane-lti validate`` writes for a scenario with a ``[maneuver]``.

    Returns
    -------
    str
    """
    name = results.get("scenario", {}).get("name", "maneuver")
    lines = [f"# Maneuver summary: {name}", ""]
    for section in (scenario_section, maneuver_path_section, maneuver_runs_section,
                    figures_section):
        lines += section(results)
    return "\n".join(lines).rstrip() + "\n"
