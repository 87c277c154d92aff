"""The control section of ``report.md``: sentences computed from ``results["control"]``.

Every sentence that judges a number (a target met or missed, a count of stable cases, a
comparison of two designs) is a :class:`Statement` made from the values at its
``source`` in results.json, and results.json keeps the statements, so a test can
re-check each one. Figures are drawn by :mod:`crane_lti.plotting.compensation` and
:meth:`crane_lti.controllers.WaveResponse.plot`. No physics here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

from crane_lti.cases.compensation import CONTROL_UNITS, control_results
from crane_lti.plotting.compensation import plot_commands, plot_load_point
from crane_lti.report.claims import fixed, fmt

__all__ = ["TARGETS", "Statement", "control_figures", "control_markdown", "control_section",
           "statements"]

#: Targets of issue 9 [dB]: (required, aim).
TARGETS: dict[str, tuple[float, float]] = {"report_waves": (40.0, 50.0),
                                           "jonswap": (30.0, 35.0)}
#: MPC may be worse than the clipped linear design by at most this [dB].
MPC_SLACK_DB = 0.5


@dataclass(frozen=True)
class Statement:
    """A judged sentence of the control section.

    Attributes
    ----------
    key : str
        Identifier.
    source : str
        Dotted path of the judged value in ``results["control"]``.
    value : float or None
        The value.
    bound : float
        The bound it is judged against.
    relation : str
        ``">="``, ``"<="`` or ``"<"``.
    met : bool
        ``value relation bound``.
    text : str
        The sentence.
    """

    key: str
    source: str
    value: float | None
    bound: float
    relation: str
    met: bool
    text: str

    def as_dict(self) -> dict:
        """JSON-able dictionary."""
        return asdict(self)


RELATIONS: dict[str, Callable[[float, float], bool]] = {
    ">=": lambda a, b: a >= b, "<=": lambda a, b: a <= b, "<": lambda a, b: a < b}


def judge(value, relation: str, bound: float) -> bool:
    """``value relation bound``; False for a missing value.

    Parameters
    ----------
    value : float or None
        The value.
    relation : str
        One of :data:`RELATIONS`.
    bound : float
        The bound.

    Returns
    -------
    bool
    """
    return value is not None and bool(RELATIONS[relation](float(value), float(bound)))


def _get(control: Mapping, path: str):
    v = control
    for part in path.split("."):
        v = v[int(part)] if isinstance(v, list) else v[part]
    return v


def _db(x) -> str:
    return "n/a" if x is None else f"{fixed(x, 1)} dB"


def _mm(x) -> str:
    return "n/a" if x is None else f"{fixed(1e3 * x, 2)} mm"


def _target(control, key, source, target, what) -> list[Statement]:
    need, aim = TARGETS[target]
    v = _get(control, source)
    out = []
    for k, b, word in ((f"{key} target", need, "target"), (f"{key} aim", aim, "aim")):
        met = judge(v, ">=", b)
        out.append(Statement(k, source, v, b, ">=", met,
                             f"{what}: {_db(v)}, {'meets' if met else 'misses'} the "
                             f"{fmt(b, 3)} dB {word}."))
    return out


def statements(control: Mapping) -> list[Statement]:
    """The judged sentences of the control section.

    Parameters
    ----------
    control : mapping
        ``results["control"]`` (from :func:`crane_lti.cases.compensation.control_results`).

    Returns
    -------
    list of Statement
    """
    if "trim_infeasible" in control:
        return []
    st: list[Statement] = []
    st += _target(control, "report waves exact", "seed_compensation.attenuation_db",
                  "report_waves",
                  "Report's waves, exact load point P(q_hat) and dynamics in the loop")
    st += _target(control, "report waves linear", "seed_compensation_linear.attenuation_db",
                  "report_waves", "Report's waves, linear C_P x in the loop")
    st += _target(control, "jonswap mean", "irregular_waves.attenuation_db_mean", "jonswap",
                  f"JONSWAP, mean over {control['irregular_waves']['runs']} realizations")
    for src in ("seed_compensation", "seed_compensation_linear", "jonswap_compensation"):
        st.append(Statement(f"{src} stable", f"{src}.growth_ratio",
                            _get(control, f"{src}.growth_ratio"), 1.5, "<=",
                            bool(control[src]["stable"]),
                            f"{src}: {'stable' if control[src]['stable'] else 'NOT stable'} "
                            f"(growth ratio {fixed(control[src]['growth_ratio'], 3)}, "
                            f"max |z| {fixed(control[src]['max_abs_z'], 5)})."))
    iw = control["irregular_waves"]
    st.append(Statement("irregular stable", "irregular_waves.stable_runs", iw["stable_runs"],
                        iw["runs"], ">=", iw["stable_runs"] >= iw["runs"],
                        f"{iw['stable_runs']} of {iw['runs']} irregular-sea realizations "
                        "are stable by the rule (growth ratio <= 1.5, every |z| < 1)."))
    st.append(Statement("irregular stable relative", "irregular_waves.stable_runs_relative",
                        iw["stable_runs_relative"], iw["runs"], ">=",
                        iw["stable_runs_relative"] >= iw["runs"],
                        f"{iw['stable_runs_relative']} of {iw['runs']} are stable when the "
                        "growth ratio is judged against the open loop's on the same waves "
                        "(closed <= 1.5 max(1, open): the sea itself grows in some "
                        "windows)."))
    rob = control["robustness"]
    n_ok = sum(bool(r["stable"]) for r in rob)
    st.append(Statement("robustness stable", "robustness", n_ok, len(rob), ">=",
                        n_ok >= len(rob), f"{n_ok} of {len(rob)} robustness cases are stable."))
    mp = control["mpc"]
    for i, lim in enumerate(mp["limits_M"]):
        a, b = mp["attenuation_db_mpc"][i], mp["attenuation_db_linear"][i]
        ok0 = judge(a, ">=", 0.0)
        st.append(Statement(f"mpc {lim:g} >= 0 dB", f"mpc.attenuation_db_mpc.{i}", a, 0.0,
                            ">=", ok0, f"|M| <= {fmt(lim, 3)} N m: MPC {_db(a)}, "
                            f"{'at least' if ok0 else 'below'} 0 dB."))
        short = None if a is None or b is None else b - a
        ok = judge(short, "<=", MPC_SLACK_DB)
        st.append(Statement(f"mpc {lim:g} vs clipped", f"mpc.attenuation_db_mpc.{i}", short,
                            MPC_SLACK_DB, "<=", ok,
                            f"|M| <= {fmt(lim, 3)} N m: MPC {_db(a)} against the clipped "
                            f"linear design {_db(b)}: "
                            + ("within" if ok else "NOT within")
                            + f" {MPC_SLACK_DB:g} dB of it or better."))
    return st


def _table(header, rows) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows])


def control_markdown(control: Mapping, figs: Mapping[str, str] | None = None) -> str:
    """The control section of report.md.

    Parameters
    ----------
    control : mapping
        ``results["control"]``.
    figs : mapping, optional
        ``{name: relative path}`` from :func:`control_figures`.

    Returns
    -------
    str
    """
    figs = figs or {}
    md = ["## Load-motion compensation (closed loop on the dependent-coordinate model)", ""]
    w = control["window"]
    md.append(f"Level `{control['level']}`: runs of {fmt(control['duration'], 4)} s from rest "
              f"at the trimmed pose th2 = 0.3 rad, s = 22 m, metrics over {fmt(w[0], 4)}-"
              f"{fmt(w[1], 4)} s; 10 Hz zero-order hold; measured y1, th1, th2, s with noise "
              "1 cm, 3e-4 rad, 1e-4 rad, 1 mm; |M| <= 2e8 N m, |F| <= 3e7 N on the total "
              "command. Attenuation = 20 log10(open-loop RMS |P - P_mean| with M, F at trim / "
              "closed-loop RMS |P - P_ref|).")
    md.append("")
    if "trim_infeasible" in control:
        t = control["trim_infeasible"]
        need = ("" if t["M"] is None else
                f": it needs M = {fmt(t['M'], 4)} N m and F = {fmt(t['F'], 4)} N against "
                f"the limits {fmt(t['limits'][0], 3)} N m and {fmt(t['limits'][1], 3)} N")
        md.append(f"Not run with these parameters: {t['reason']}{need}.")
        return "\n".join(md) + "\n"
    sts = {s.key: s for s in statements(control)}
    sc, sl, js = (control[k] for k in ("seed_compensation", "seed_compensation_linear",
                                       "jonswap_compensation"))
    iw = control["irregular_waves"]
    md += ["| case | RMS open [m] | RMS closed [mm] | attenuation [dB] | peak M [N m] | "
           "peak F [N] | saturated | max \\|h\\| [m] | stable |", "|---|---|---|---|---|---|"
           "---|---|---|"]
    for name, r in (("report's waves, exact P(q_hat) and dynamics", sc),
                    ("report's waves, linear C_P x", sl), (f"JONSWAP (seed {js['seed']})", js)):
        md.append(f"| {name} | {fmt(r['rms_open'], 4)} | {fixed(1e3 * r['rms_closed'], 2)} | "
                  f"{fixed(r['attenuation_db'], 1)} | {fmt(r['peak_M'], 3)} | "
                  f"{fmt(r['peak_F'], 3)} | {fixed(100 * r['saturated_fraction'], 1)} % | "
                  f"{fmt(r['h_norm_max'], 2)} | {'yes' if r['stable'] else 'no'} |")
    md.append("")
    for k in ("report waves exact target", "report waves exact aim",
              "report waves linear target", "report waves linear aim",
              "seed_compensation stable", "seed_compensation_linear stable",
              "jonswap_compensation stable"):
        md.append(f"- {sts[k].text}")
    md.append("")
    if "exact_model" in control:
        md.append("What the exact model in the loop gains (the same weights; exact output = "
                  "the load point P(q_hat) of the kinematics in the feedback, dynamics = the "
                  "model's nonlinear dynamics cancelled on M, F):")
        md.append("")
        names = {"linear": "linear C_P x", "exact_output": "exact output",
                 "exact_output_and_dynamics": "exact output and dynamics"}
        rows = []
        for waves, label in (("report_waves", "report's waves"),
                             ("jonswap", f"JONSWAP (seed {js['seed']})")):
            for variant, r in control["exact_model"][waves].items():
                rows.append([label, names.get(variant, variant),
                             "n/a" if r["attenuation_db"] is None
                             else fixed(r["attenuation_db"], 1),
                             "n/a" if r["rms_closed"] is None else fixed(1e3 * r["rms_closed"], 2),
                             "yes" if r["stable"] else "no"])
        md += _table(["waves", "in the loop", "attenuation [dB]", "RMS closed [mm]", "stable"],
                     rows)
        md.append("")
    md.append(f"Irregular seas (JONSWAP Hs 2 m, Tp 10 s, gamma 3.3; {iw['runs']} realizations, "
              f"seeds spawned from SeedSequence({control['seeds']['root']})): attenuation mean "
              f"{_db(iw['attenuation_db_mean'])}, min {_db(iw['attenuation_db_min'])}, max "
              f"{_db(iw['attenuation_db_max'])}; RMS open mean {fmt(iw['rms_open_mean'], 4)} m, "
              f"closed mean {_mm(iw['rms_closed_mean'])}.")
    md.append("")
    for k in ("jonswap mean target", "jonswap mean aim", "irregular stable",
              "irregular stable relative"):
        md.append(f"- {sts[k].text}")
    bad = [r for r in iw["table"] if not r["stable"]]
    if bad:
        md.append("- Not stable by the rule: " + "; ".join(
            f"seed {r['seed']}: growth ratio {fixed(r['growth_ratio'], 3)} (open loop "
            f"{fixed(r['growth_ratio_open'], 3)})" if r["growth_ratio"] is not None
            else f"seed {r['seed']}: diverged" for r in bad) + ".")
    if "jonswap_delay_max_abs_z" in control:
        z = control["jonswap_delay_max_abs_z"]
        md.append(f"- The JONSWAP design (load-point tolerance "
                  f"{fmt(control['design']['jonswap']['tolerance'], 3)} m) with an unmodelled "
                  f"one-sample delay: max |z| {fixed(z, 4)} of the linearized loop, "
                  + ("stable." if z < 1 else "NOT stable (the delay cases below: the "
                     "report's-waves design, and the JONSWAP design redesigned with the "
                     "delay in its model)."))
    md.append("")
    md.append("Robustness (the same controllers unless redesigned: the report's-waves design "
              "for the lag, payload and delay cases, the JONSWAP design for the sea cases; "
              "payload cases against the design's reference P_ref; offset change = offset "
              "minus the nominal report's-waves case's):")
    md.append("")
    md += _table(["case", "attenuation [dB]", "RMS closed [mm]", "offset [mm]",
                  "offset change [mm]", "max \\|z\\| (linearized)", "growth ratio (open loop)",
                  "stable"],
                 [[r["case"], fixed(r["attenuation_db"], 1) if r["attenuation_db"] is not None
                   else "n/a", _mm(r["rms_closed"]).replace(" mm", ""),
                   _mm(r["offset"]).replace(" mm", ""),
                   _mm(r["offset_change"]).replace(" mm", ""), fixed(r["max_abs_z"], 5),
                   "n/a" if r["growth_ratio"] is None else
                   f"{fixed(r['growth_ratio'], 3)} ({fixed(r['growth_ratio_open'], 3)})",
                   "yes" if r["stable"] else "no"] for r in control["robustness"]])
    md += ["", f"- {sts['robustness stable'].text}", ""]
    md.append("How close to the limit (H2 prediction of the linear sampled loop with the wave "
              "model and the sensor noise; the report's waves are deterministic, so only the "
              "noise enters there):")
    md.append("")
    md += _table(["case", "predicted RMS [mm]", "achieved RMS [mm]", "achieved / predicted"],
                 [[k, _mm(v["rms_predicted"]).replace(" mm", ""),
                   _mm(v["rms_achieved"]).replace(" mm", ""),
                   "n/a" if not v["rms_achieved"] else
                   fixed(v["rms_achieved"] / v["rms_predicted"], 2)]
                  for k, v in control["limit"].items()])
    below = [k for k, v in control["limit"].items()
             if v["rms_achieved"] is not None and v["rms_achieved"] < v["rms_predicted"]]
    if below:
        md += ["", f"- Achieved below predicted ({', '.join(below)}): in a sea the prediction "
               "takes the design's own wave model (its shaping filter driven by white noise) "
               "as the sea, broader than the record; what it predicts from the sensor noise "
               "alone is the floor of such a loop."]
    md.append("")
    mp = control["mpc"]
    md.append("Saturation: MPC (horizon 20, OSQP, the compensator's wave estimator) and the "
              "clipped linear C_P x design, report's waves:")
    md.append("")
    md += _table(["|M| limit [N m]", "MPC [dB]", "clipped linear [dB]", "MPC saturated",
                  "linear saturated", "stable (MPC, linear)"],
                 [[fmt(lim, 3), fixed(mp["attenuation_db_mpc"][i], 2),
                   fixed(mp["attenuation_db_linear"][i], 2),
                   f"{fixed(100 * mp['saturated_fraction_mpc'][i], 1)} %",
                   f"{fixed(100 * mp['saturated_fraction_linear'][i], 1)} %",
                   f"{'yes' if mp['stable_mpc'][i] else 'no'}, "
                   f"{'yes' if mp['stable_linear'][i] else 'no'}"]
                  for i, lim in enumerate(mp["limits_M"])])
    md.append("")
    for s in sts.values():
        if s.key.startswith("mpc "):
            md.append(f"- {s.text}")
    md.append(f"- MPC solve time per sample: median {fmt(mp['solve_ms_median'], 3)} ms, p99 "
              f"{fmt(mp['solve_ms_p99'], 3)} ms (largest over the limits).")
    md.append("")
    for name, caption in (("control_load_point", "Load point, open vs closed loop"),
                          ("control_commands", "Applied M and F"),
                          ("control_wave_frf", "Wave forces to the load point, open vs closed "
                                               "loop (linearized)")):
        if name in figs:
            md.append(f"![{caption}]({figs[name]})")
            md.append("")
    return "\n".join(md) + "\n"


def control_figures(data: Mapping, out: Path | None, save: Callable) -> dict[str, str]:
    """Draw the control figures and save each with ``save(fig, out, name)``.

    Parameters
    ----------
    data : mapping
        ``series`` and ``loops`` from :func:`crane_lti.cases.compensation.control_results`.
    out : Path or None
        Output folder (passed to ``save``).
    save : callable
        ``save(fig, out, name) -> relative path`` (closes the figure).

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


def control_section(params, level: str, out: Path, save, units: dict, figures: bool = True):
    """``results["control"]``, the markdown section and the units map for ``reproduce``.

    Parameters
    ----------
    params : CraneParams
        Parameters of the run.
    level : str
        ``"quick"`` or ``"full"`` (:data:`crane_lti.cases.compensation.LEVELS`).
    out : Path
        Output folder (figures go to ``out/figures``).
    save : callable
        ``save(fig, out, name) -> str``, the report's figure writer.
    units : dict
        The report's units map.
    figures : bool, optional
        Draw the figures.

    Returns
    -------
    control : dict
        With its ``statements``.
    markdown : str
    units : dict
        The report's units map extended by :data:`crane_lti.cases.compensation.CONTROL_UNITS`.
    """

    control, data = control_results(params, level)
    figs = control_figures(data, out, save) if figures and data else {}
    control["statements"] = [s.as_dict() for s in statements(control)]
    return control, control_markdown(control, figs), {**units, **CONTROL_UNITS}
