"""The summary a control engineer hands on: ``summary.md`` beside results.json.

One writer for every study that produces a results dictionary (``crane-lti validate``
now; the operability and maneuver studies later): each section is a small function
from the JSON-able results to Markdown lines, and a section whose data a study does not
have is left out. :func:`validation_summary` assembles the sections of a validation run;
:func:`write_summary` writes the file atomically.

Sections of a validation run: the scenario in one table (the true plant and what the
design knows on separate rows); the controller (kind, states, Ts, delay); the
uncertainty set and each run's draw; the aggregate metrics with units, then the per-run
table; saturation and stroke against the limits; the loop's margins
(loop-at-a-time gain, phase and delay margins, MIMO disk margin); the closed-loop poles
with damping and physical labels; saturation and stroke; warnings (thin margins, low
damping, unstable open loop, wave-model validity, failed runs); the figures inline.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from crane_lti.outputs import atomic_write_text
from crane_lti.params import CraneParams

__all__ = [
    "figures_section",
    "fmt_value",
    "md_table",
    "scenario_section",
    "validation_summary",
    "write_summary",
]

#: Aggregate columns of a validation run in the order shown, with their meaning.
METRIC_ROWS: tuple[tuple[str, str], ...] = (
    ("rms_closed", "RMS |P - P_ref| (closed loop, P_ref the controller's target)"),
    ("rms_residual", "RMS |P - P_mean| (closed loop, the motion alone)"),
    ("peak_ref", "peak |P - P_ref| (closed loop)"),
    ("rms_open", "RMS |P - P_mean| (open loop, M and F at trim)"),
    ("rms_rigid", "RMS |P_rigid - P_mean| (rigid crane on the run's boat motion)"),
    ("attenuation_db", "attenuation (reference / closed RMS)"),
    ("attenuation_residual_db", "attenuation of the motion alone (reference / residual)"),
    ("growth_ratio", "growth ratio (closed loop)"),
    ("loop_rho", "max |z| of the run's linearized sampled loop"),
    ("max_h", "max constraint drift |h|"),
)
#: Aggregate columns of the actuators: saturation and stroke.
HARDWARE_ROWS: tuple[tuple[str, str], ...] = (
    ("peak_M", "peak |M| applied"),
    ("peak_F", "peak |F| applied"),
    ("saturated_fraction", "share of samples with a command saturated"),
    ("rate_limited_fraction", "share of samples rate limited"),
    ("stroke_fraction", "share of samples at the rod's stroke limit"),
)


def fmt_value(value, unit: str = "", digits: int = 4) -> str:
    """A number to ``digits`` significant digits with its unit (``-`` if missing).

    Parameters
    ----------
    value : float, int, bool, str or None
        The value; None, NaN and infinities are written as such, a string as it is.
    unit : str, optional
        Its unit (``"1"`` and ``""`` are not shown).
    digits : int, optional
        Significant digits (default 4).

    Returns
    -------
    str
    """
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        text = str(value)
    else:
        x = float(value)
        text = ("NaN" if math.isnan(x) else ("inf" if x > 0 else "-inf")) \
            if not math.isfinite(x) else f"{x:.{digits}g}"
    return f"{text} {unit}" if unit and unit != "1" else text


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table (``|`` in cells escaped).

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        The cells, one sequence per row, as long as ``header``.

    Returns
    -------
    list of str
    """
    def cell(text) -> str:
        return str(text).replace("|", "\\|")

    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"md_table: a row has {len(row)} cells, the header {len(header)}")
    lines = ["| " + " | ".join(cell(h) for h in header) + " |",
             "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return lines


def _scenario_rows(sc: Mapping) -> list[list[str]]:
    op, ctrl, waves = sc.get("operating_point", {}), sc.get("controller", {}), sc.get("waves", {})
    wave_units = {"Hs": "m", "Tp": "s", "gamma": "1", "amplitude": "N", "frequency": "rad/s",
                  "omega": "rad/s"}
    wave_text = ", ".join([str(waves.get("kind", "-"))] + [
        f"{k} = {fmt_value(waves[k], unit)}" for k, unit in wave_units.items()
        if isinstance(waves.get(k), int | float)])
    act = sc.get("actuators", {})
    limits = ", ".join(f"|{n}| <= {fmt_value(v, 'N m' if n == 'M' else 'N')}"
                       for n, v in zip(act.get("names", []), act.get("limits", []),
                                       strict=False))
    sensors = sc.get("sensors", {})
    noise = ", ".join(f"{n} {fmt_value(s, '', 2)}" for n, s in zip(
        sensors.get("names", []), sensors.get("sigma", []), strict=False))
    return [
        ["name", str(sc.get("name", "-"))],
        ["plant", str(sc.get("plant", {}).get("model", "-"))],
        ["operating point", f"th2 = {fmt_value(op.get('th2'), 'rad')}, "
                            f"s = {fmt_value(op.get('s'), 'm')}"],
        ["controller", f"{ctrl.get('recipe') or ctrl.get('file') or '-'}, "
                       f"Ts = {fmt_value(ctrl.get('Ts'), 's')}, "
                       f"delay = {ctrl.get('delay', 0)} sample(s)"],
        ["plant (true)", _plant_text(sc.get("plant", {}))],
        ["design (what it knows)", _design_text(sc.get("design") or {})],
        ["waves", wave_text or "-"],
        ["sensors (noise sigma, SI)", noise or "-"],
        ["actuators", limits or "-"],
        ["duration, metric window", f"{fmt_value(sc.get('duration'), 's')}, "
                                    f"{sc.get('window', '-')} s"],
        ["runs, seed", f"{sc.get('runs', '-')}, {sc.get('seed', '-')}"],
    ]


def _overrides_text(params: Mapping, nominal: Mapping | None) -> str:
    """The fields that differ from the nominal ones (all of them without a nominal)."""
    diff = {k: v for k, v in params.items() if nominal is None or nominal.get(k) != v}
    return ", ".join(f"{k} = {fmt_value(v)}" for k, v in diff.items()) or "nominal"


def _plant_text(plant: Mapping) -> str:
    text = _overrides_text(plant.get("params", {}), CraneParams().as_dict())
    return f"{text}; loop delay {plant.get('delay', 0)} sample(s)"


def _design_text(design: Mapping) -> str:
    params = ", ".join(f"{k} = {fmt_value(v)}" for k, v in (design.get("params") or {}).items())
    waves = design.get("waves")
    sea = "the run's own sea" if not waves else ", ".join(
        f"{k} = {fmt_value(v)}" for k, v in waves.items() if k in ("kind", "Hs", "Tp", "gamma"))
    return (f"CraneParams() with {params or 'no overrides'}; models "
            f"{design.get('delay', 0)} sample(s) of delay; sea: {sea}")


def scenario_section(results: Mapping) -> list[str]:
    """The scenario in one table."""
    sc = results.get("scenario")
    if not sc:
        return []
    return ["## Scenario", "", *md_table(["", "value"], _scenario_rows(sc)), ""]


def controller_section(results: Mapping) -> list[str]:
    """The controller: kind, states, sample period, delay, measured and commanded signals."""
    c = results.get("controller")
    if not c:
        return []
    delay = results.get("scenario", {}).get("controller", {}).get("delay", 0)
    rows = [["kind", str(c.get("kind", "-"))],
            ["states", str(c.get("states", "-"))],
            ["Ts, delay", f"{fmt_value(c.get('Ts'), 's')}, {delay} sample(s)"],
            ["measured", ", ".join(c.get("measured", []))],
            ["commands", ", ".join(c.get("commands", []))]]
    return ["## Controller", "", *md_table(["", "value"], rows), ""]


def metrics_section(results: Mapping) -> list[str]:
    """The aggregate metrics with units over the runs, then the per-run table."""
    agg, units = results.get("aggregate"), results.get("units", {})
    if not agg:
        return []
    n = results.get("n_completed", results.get("n_runs", len(results.get("runs", []))))
    rows = [[meaning, fmt_value(agg[k]["mean"], units.get(k, "")),
             fmt_value(agg[k]["min"], units.get(k, "")),
             fmt_value(agg[k]["max"], units.get(k, ""))]
            for k, meaning in METRIC_ROWS if k in agg]
    out = ["## Metrics", "", f"Over {n} run(s), in the metric window.", "",
           *md_table(["metric", "mean", "min", "max"], rows), ""]
    runs = results.get("runs", [])
    cols = [k for k in ("rms_closed", "attenuation_db", "reference", "loop_rho", "peak_M",
                        "peak_F", "stable") if runs and k in runs[0]]
    if runs and cols:
        header = ["run", "seed", *[f"{k} [{units.get(k, '-')}]" for k in cols]]
        body = [[str(r.get("run", i)), str(r.get("seed", "-")),
                 *[fmt_value(r.get(k)) for k in cols]] for i, r in enumerate(runs)]
        out += ["Per run:", "", *md_table(header, body), ""]
    return out


def uncertainty_section(results: Mapping) -> list[str]:
    """The uncertainty set and what each run drew (only for an uncertain scenario)."""
    unc = results.get("scenario", {}).get("uncertainty")
    if not unc:
        return []
    rows = [[k, "values " + ", ".join(fmt_value(x) for x in v) if k == "heading"
             else f"{fmt_value(v[0])} .. {fmt_value(v[1])}",
             "relative" if k not in ("lag", "delay", "Hs", "Tp", "gamma", "heading")
             else {"lag": "s", "delay": "samples", "Hs": "m", "Tp": "s", "gamma": "-",
                   "heading": "rad"}[k]] for k, v in unc.items()]
    out = ["## Uncertainty", "", "Each run draws its plant, lag, delay and sea from its seed "
           "(the design knows only the nominal plant and, unless [design] waves say "
           "otherwise, the drawn sea).", "", *md_table(["key", "range", "unit"], rows), ""]
    runs = [r for r in results.get("runs", []) if r.get("draw")]
    if runs:
        keys = list(runs[0]["draw"]["params"])
        body = [[str(r.get("run", "-")),
                 *[fmt_value(r["draw"]["params"][k]) for k in keys],
                 fmt_value(r["draw"].get("lag"), "s"), str(r.get("delay", "-")),
                 ", ".join(f"{k} {fmt_value(v, '', 3)}" for k, v in r["draw"]["sea"].items())
                 or "-"] for r in runs]
        out += ["Drawn per run (absolute values, SI):", "",
                *md_table(["run", *keys, "lag", "delay", "sea"], body), ""]
    return out


def hardware_section(results: Mapping) -> list[str]:
    """Saturation and stroke: peak commands against the limits, saturated shares."""
    agg, units = results.get("aggregate"), results.get("units", {})
    if not agg:
        return []
    act = results.get("scenario", {}).get("actuators", {})
    limits = dict(zip(act.get("names", []), act.get("limits", []), strict=False))
    rows = []
    for k, meaning in HARDWARE_ROWS:
        if k not in agg:
            continue
        lim = limits.get(k.removeprefix("peak_")) if k.startswith("peak_") else None
        share = f"{100 * agg[k]['max'] / lim:.0f} % of the limit" if lim else "-"
        rows.append([meaning, fmt_value(agg[k]["mean"], units.get(k, "")),
                     fmt_value(agg[k]["max"], units.get(k, "")), share])
    if not rows:
        return []
    return ["## Saturation and stroke", "",
            *md_table(["", "mean", "max", "max against the limit"], rows), ""]


def loop_section(results: Mapping) -> list[str]:
    """The design loop's margins and its least-damped closed-loop poles."""
    loop = results.get("loop")
    if not loop:
        return []
    out = ["## Loop (linear, at the operating point)", ""]
    m = loop.get("margins")
    if m:
        rows = [[ch, fmt_value(gm), fmt_value(pm, "deg"), fmt_value(dm, "s"),
                 fmt_value(dms), fmt_value(ldm)]
                for ch, gm, pm, dm, dms, ldm in zip(
                    m["channels"], m["gain_margin"], m["phase_margin"], m["delay_margin"],
                    m.get("delay_margin_samples") or [None] * len(m["channels"]),
                    m["loop_disk_margin"], strict=True)]
        out += ["Loop at a time (at the actuator inputs):", "",
                *md_table(["channel", "gain margin", "phase margin", "delay margin",
                           "delay margin [samples]", "disk margin alpha"], rows), "",
                f"MIMO disk margin: alpha = {fmt_value(m['disk_margin'])} "
                f"(+-{fmt_value(m['disk_gain_margin_db'], 'dB', 3)}, "
                f"+-{fmt_value(m['disk_phase_margin'], 'deg', 3)}) at "
                f"{fmt_value(m['disk_frequency'], 'rad/s', 3)}.", ""]
    poles = loop.get("poles")
    if poles:
        rows = [[fmt_value(p["real"]) + (f" {'+' if p['imag'] >= 0 else '-'} "
                                         f"{fmt_value(abs(p['imag']))}j"),
                 fmt_value(p.get("magnitude")), fmt_value(p.get("damping")),
                 fmt_value(p.get("frequency"), "rad/s"), str(p.get("label", "-"))]
                for p in poles]
        out += ["Least-damped closed-loop poles:", "",
                *md_table(["pole", "|z|", "damping", "frequency", "mostly"], rows), ""]
    return out


def warnings_section(results: Mapping) -> list[str]:
    """Everything flagged: thin margins, low damping, unstable open loop, the wave model,
    failed runs (each a sentence; none: says so)."""
    items = [str(w) for w in results.get("warnings", [])]
    items += [f"controller file: {w}" for w in results.get("controller", {}).get(
        "load_warnings", [])]
    items += [f"{f['what']}: {f['message']}" for f in results.get("flags", [])]
    items += [f"run {f['run']} (seed {f['seed']}) failed ({f.get('kind', 'error')}): "
              f"{f.get('error_type', '')}: {' '.join(str(f.get('message', '')).split())}"
              for f in results.get("failures", [])]
    items += [f"column {k} not aggregated over every run: {why}"
              for k, why in (results.get("not_aggregated") or {}).items()
              if k not in ("reference", "draw", "P_ref", "P_plant")]
    items += _run_warnings(results.get("runs", []))
    return ["## Warnings", "", *([f"- {w}" for w in items] or ["None."]), ""]


def _run_warnings(runs: Sequence[Mapping]) -> list[str]:
    """Runs judged against the rigid crane, runs not stable and why."""
    out = []
    rigid = [str(r.get("run")) for r in runs if r.get("reference") == "rigid"]
    if rigid:
        out.append(f"runs {', '.join(rigid)}: the held-trim open loop is unstable at the pose "
                   "or diverged; their attenuation is against the rigid crane")
    for r in runs:
        if r.get("stable", True):
            continue
        why = [w for w, bad in (
            (f"linearized loop max |z| {fmt_value(r.get('loop_rho'))} >= 1",
             (r.get("loop_rho") or 0.0) >= 1.0),
            ("saturation lock (10 s with a command saturated in >= 90 % of samples)",
             bool(r.get("saturation_lock"))),
            (f"growth ratio {fmt_value(r.get('growth_ratio'))}", True)) if bad]
        out.append(f"run {r.get('run')} (seed {r.get('seed')}) not stable: {'; '.join(why)}")
    return out


def figures_section(results: Mapping) -> list[str]:
    """The figures, inline (paths relative to the summary)."""
    figs = results.get("figures", [])
    if not figs:
        return []
    return ["## Figures", "", *[f"![{Path(f).stem}]({f})" for f in figs], ""]


def validation_summary(results: Mapping) -> str:
    """The Markdown summary of a validation run's results dictionary.

    Parameters
    ----------
    results : mapping
        What :func:`crane_lti.validation.run.validate` writes to results.json (a section
        whose data is missing is left out).

    Returns
    -------
    str
    """
    name = results.get("scenario", {}).get("name", "validation")
    lines = [f"# Validation summary: {name}", ""]
    for section in (scenario_section, controller_section, uncertainty_section,
                    metrics_section, hardware_section, loop_section, warnings_section,
                    figures_section):
        lines += section(results)
    return "\n".join(lines).rstrip() + "\n"


def write_summary(results: Mapping, out: str | Path, name: str = "summary.md", *,
                  compose: Callable[[Mapping], str] | None = None) -> Path:
    """Write the summary of ``results`` to ``out/name`` atomically.

    Parameters
    ----------
    results : mapping
        A study's results dictionary.
    out : str or pathlib.Path
        The output folder.
    name : str, optional
        The file name (default ``summary.md``).
    compose : callable, optional
        ``compose(results) -> str``, the study's assembly of the sections (default
        :func:`validation_summary`; e.g. an operability study's).

    Returns
    -------
    pathlib.Path
    """
    text = (validation_summary if compose is None else compose)(results)
    return atomic_write_text(Path(out) / name, text)
