"""The control section of ``report.md``: the load-motion compensation headline, worded
from ``results["control"]`` (:func:`crane_lti.cases.compensation.control_results`).

Every judged sentence is a :class:`~crane_lti.report.control_statements.Statement`; the
tables only show numbers. No physics here.
"""

from __future__ import annotations

from collections.abc import Mapping

from crane_lti.controllers.flags import DEFAULT_THRESHOLDS
from crane_lti.report.claims import fixed, fmt, fmt_db, fmt_mm, table_lines
from crane_lti.report.control_statements import Statement, statements

__all__ = ["control_markdown"]

#: The report's-waves cases of the headline table: key in ``results["control"]``, label.
CASES = (("seed_compensation", "report's waves, exact P(q_hat) and dynamics"),
         ("seed_compensation_linear", "report's waves, linear C_P x"))
#: The variants of the exact-model table, as the table names them.
EXACT_VARIANTS = {"linear": "linear C_P x", "exact_output": "exact output",
                  "exact_output_and_dynamics": "exact output and dynamics"}
#: The control figures of report.md: name and caption.
FIGURES = (("control_load_point", "Load point, open vs closed loop"),
           ("control_commands", "Applied M and F"),
           ("control_wave_frf", "Wave forces to the load point, open vs closed loop "
                                "(linearized)"))


def _mm_bare(x) -> str:
    return fmt_mm(x).replace(" mm", "")


def _yes(flag) -> str:
    return "yes" if flag else "no"


def _intro(control: Mapping) -> list[str]:
    """The title and how the runs are made and measured."""
    w = control["window"]
    return [
        "## Load-motion compensation (closed loop on the dependent-coordinate model)",
        "",
        f"Level `{control['level']}`: runs of {fmt(control['duration'], 4)} s from rest "
        f"at the trimmed pose th2 = 0.3 rad, s = 22 m, metrics over {fmt(w[0], 4)}-"
        f"{fmt(w[1], 4)} s; 10 Hz zero-order hold; measured y1, th1, th2, s with noise "
        "1 cm, 3e-4 rad, 1e-4 rad, 1 mm; |M| <= 2e8 N m, |F| <= 3e7 N on the total "
        "command. Attenuation = 20 log10(open-loop RMS |P - P_mean| with M, F at trim / "
        "closed-loop RMS |P - P_ref|).",
        "",
    ]


def _trim_infeasible(t: Mapping) -> list[str]:
    """Why the headline was not run: the trim needs more than the limits."""
    need = ("" if t["M"] is None else
            f": it needs M = {fmt(t['M'], 4)} N m and F = {fmt(t['F'], 4)} N against "
            f"the limits {fmt(t['limits'][0], 3)} N m and {fmt(t['limits'][1], 3)} N")
    return [f"Not run with these parameters: {t['reason']}{need}."]


def _cases(control: Mapping, sts: Mapping[str, Statement]) -> list[str]:
    """The three headline cases and their targets and stability."""
    js = control["jonswap_compensation"]
    out = ["| case | RMS open [m] | RMS closed [mm] | attenuation [dB] | peak M [N m] | "
           "peak F [N] | saturated | max \\|h\\| [m] | stable |",
           "|---|---|---|---|---|---|---|---|---|"]
    rows = [(label, control[k]) for k, label in CASES]
    rows.append((f"JONSWAP (seed {js['seed']})", js))
    for name, r in rows:
        out.append(f"| {name} | {fmt(r['rms_open'], 4)} | {fixed(1e3 * r['rms_closed'], 2)} | "
                   f"{fixed(r['attenuation_db'], 1)} | {fmt(r['peak_M'], 3)} | "
                   f"{fmt(r['peak_F'], 3)} | {fixed(100 * r['saturated_fraction'], 1)} % | "
                   f"{fmt(r['h_norm_max'], 2)} | {_yes(r['stable'])} |")
    out.append("")
    for k in ("report waves exact target", "report waves exact aim",
              "report waves linear target", "report waves linear aim",
              "seed_compensation stable", "seed_compensation_linear stable",
              "jonswap_compensation stable"):
        out.append(f"- {sts[k].text}")
    return out + [""]


def _exact_model(control: Mapping) -> list[str]:
    """What the exact load point and dynamics in the loop gain (if computed)."""
    if "exact_model" not in control:
        return []
    js = control["jonswap_compensation"]
    rows = []
    for waves, label in (("report_waves", "report's waves"),
                         ("jonswap", f"JONSWAP (seed {js['seed']})")):
        for variant, r in control["exact_model"][waves].items():
            rows.append([label, EXACT_VARIANTS.get(variant, variant),
                         "n/a" if r["attenuation_db"] is None
                         else fixed(r["attenuation_db"], 1),
                         "n/a" if r["rms_closed"] is None else fixed(1e3 * r["rms_closed"], 2),
                         _yes(r["stable"])])
    return ["What the exact model in the loop gains (the same weights; exact output = "
            "the load point P(q_hat) of the kinematics in the feedback, dynamics = the "
            "model's nonlinear dynamics cancelled on M, F):",
            "",
            *table_lines(["waves", "in the loop", "attenuation [dB]", "RMS closed [mm]",
                          "stable"], rows),
            ""]


def _unstable_seas(iw: Mapping) -> list[str]:
    """The irregular-sea realizations that are not stable by the rule."""
    bad = [r for r in iw["table"] if not r["stable"]]
    if not bad:
        return []
    return ["- Not stable by the rule: " + "; ".join(
        f"seed {r['seed']}: growth ratio {fixed(r['growth_ratio'], 3)} (open loop "
        f"{fixed(r['growth_ratio_open'], 3)})" if r["growth_ratio"] is not None
        else f"seed {r['seed']}: diverged" for r in bad) + "."]


def _delay(control: Mapping) -> list[str]:
    """The JONSWAP design with one unmodelled sample of delay more (if computed)."""
    if "jonswap_delay_max_abs_z" not in control:
        return []
    z = control["jonswap_delay_max_abs_z"]
    d = control["design"].get("jonswap_delay", 0)
    return [f"- The JONSWAP design (load-point tolerance "
            f"{fmt(control['design']['jonswap']['tolerance'], 3)} m, {d} sample(s) of delay "
            f"modelled) with one unmodelled sample more: max |z| {fixed(z, 4)} of the "
            "linearized loop, "
            + ("stable." if z < 1 else "NOT stable (the delay cases below: the "
               "report's-waves design, and the JONSWAP design redesigned with the "
               "delay in its model).")]


def _irregular_seas(control: Mapping, sts: Mapping[str, Statement]) -> list[str]:
    """The JONSWAP realizations: attenuation and stability."""
    iw = control["irregular_waves"]
    out = [f"Irregular seas (JONSWAP Hs 2 m, Tp 10 s, gamma 3.3; {iw['runs']} realizations, "
           f"seeds spawned from SeedSequence({control['seeds']['root']})): attenuation mean "
           f"{fmt_db(iw['attenuation_db_mean'])}, min {fmt_db(iw['attenuation_db_min'])}, max "
           f"{fmt_db(iw['attenuation_db_max'])}; RMS open mean {fmt(iw['rms_open_mean'], 4)} m, "
           f"closed mean {fmt_mm(iw['rms_closed_mean'])}.",
           ""]
    for k in ("jonswap mean target", "jonswap mean aim", "irregular stable",
              "irregular stable relative"):
        out.append(f"- {sts[k].text}")
    return out + _unstable_seas(iw) + _delay(control) + [""]


def _robustness(control: Mapping, sts: Mapping[str, Statement]) -> list[str]:
    """The robustness cases."""
    rows = [[r["case"], fixed(r["attenuation_db"], 1) if r["attenuation_db"] is not None
             else "n/a", _mm_bare(r["rms_closed"]), _mm_bare(r["offset"]),
             _mm_bare(r["offset_change"]), fixed(r["max_abs_z"], 5),
             "n/a" if r["growth_ratio"] is None else
             f"{fixed(r['growth_ratio'], 3)} ({fixed(r['growth_ratio_open'], 3)})",
             _yes(r["stable"])] for r in control["robustness"]]
    return ["Robustness (the same controllers unless redesigned: the report's-waves design "
            "for the lag, payload and delay cases, the JONSWAP design for the sea cases; "
            "payload cases against the design's reference P_ref; offset change = offset "
            "minus the nominal report's-waves case's):",
            "",
            *table_lines(["case", "attenuation [dB]", "RMS closed [mm]", "offset [mm]",
                          "offset change [mm]", "max \\|z\\| (linearized)",
                          "growth ratio (open loop)", "stable"], rows),
            "", f"- {sts['robustness stable'].text}", ""]


#: The uncertainty Monte Carlos of the robustness table: key, label.
ROBUST_SETS = (("robust", "JONSWAP, sea drawn"), ("robust_report_waves", "report's waves"))


def _robust_sets(control: Mapping, sts: Mapping[str, Statement]) -> list[str]:
    """The recommended designs over the uncertainty set: runs and the loop's margins."""
    present = [(k, label) for k, label in ROBUST_SETS if k in control]
    if not present:
        return []
    rows = []
    for k, label in present:
        r = control[k]
        rows.append([label, f"{r['stable_runs']} / {r['runs']}",
                     fixed(r["attenuation_db_mean"], 1), fixed(r["attenuation_db_min"], 1),
                     fixed(r["attenuation_db_p10"], 1), _mm_bare(r["rms_closed_max"]),
                     fixed(r["disk_alpha_min"], 3), fixed(r["delay_margin_samples_min"], 2),
                     str(r["extra_delay_samples_min"]), fixed(r["worst_rho"], 5)])
    unc = control[present[0][0]]["uncertainty"]
    ranges = ", ".join(f"{k} {v[0]:g}..{v[1]:g}" if k != "heading"
                       else f"heading {', '.join(f'{x:.4g}' for x in v)}"
                       for k, v in unc.items())
    out = ["The recommended designs (the `compensator` recipe's defaults, one sample of loop "
           "delay modelled) on plants they do not know: every run draws its plant, actuator "
           f"lag and sea from the uncertainty set ({ranges}; relative for CraneParams "
           "fields; the report's waves keep their forces) and is judged against the "
           "controller's target, by the attenuation against the open loop (the rigid crane "
           "where the open loop is unstable). The margins are the linearized sampled loop's "
           "over the same set (vertices, interior points, a local search):",
           "",
           *table_lines(["design", "stable runs", "mean [dB]", "min [dB]", "p10 [dB]",
                         "max RMS closed [mm]", "MIMO disk alpha", "delay margin [samples]",
                         "extra samples at every vertex", "worst max \\|z\\|"], rows),
           ""]
    out += [f"- {st.text}" for k, st in sts.items() if k.startswith("robust")]
    for k, label in present:
        flags = control[k].get("flags") or []
        text = "; ".join(f["message"] for f in flags) if flags else "none"
        out.append(f"- Flags, {label}: {text}")
    return out + [""]


def _limit(control: Mapping) -> list[str]:
    """The H2 prediction of each case against the RMS achieved."""
    limit = control["limit"]
    rows = [[k, _mm_bare(v["rms_predicted"]), _mm_bare(v["rms_achieved"]),
             "n/a" if not v["rms_achieved"] else
             fixed(v["rms_achieved"] / v["rms_predicted"], 2)] for k, v in limit.items()]
    out = ["How close to the limit (H2 prediction of the linear sampled loop with the wave "
           "model and the sensor noise; the report's waves are deterministic, so only the "
           "noise enters there):",
           "",
           *table_lines(["case", "predicted RMS [mm]", "achieved RMS [mm]",
                         "achieved / predicted"], rows)]
    below = [k for k, v in limit.items()
             if v["rms_achieved"] is not None and v["rms_achieved"] < v["rms_predicted"]]
    if below:
        out += ["", f"- Achieved below predicted ({', '.join(below)}): in a sea the prediction "
                "takes the design's own wave model (its shaping filter driven by white noise) "
                "as the sea, broader than the record; what it predicts from the sensor noise "
                "alone is the floor of such a loop."]
    return out + [""]


def _mpc(control: Mapping, sts: Mapping[str, Statement]) -> list[str]:
    """MPC against the clipped linear design under tighter torque limits."""
    mp = control["mpc"]
    rows = [[fmt(lim, 3), fixed(mp["attenuation_db_mpc"][i], 2),
             fixed(mp["attenuation_db_linear"][i], 2),
             f"{fixed(100 * mp['saturated_fraction_mpc'][i], 1)} %",
             f"{fixed(100 * mp['saturated_fraction_linear'][i], 1)} %",
             f"{_yes(mp['stable_mpc'][i])}, {_yes(mp['stable_linear'][i])}"]
            for i, lim in enumerate(mp["limits_M"])]
    out = ["Saturation: MPC (horizon 20, OSQP, the compensator's wave estimator) and the "
           "clipped linear C_P x design, report's waves:",
           "",
           *table_lines(["|M| limit [N m]", "MPC [dB]", "clipped linear [dB]", "MPC saturated",
                         "linear saturated", "stable (MPC, linear)"], rows),
           ""]
    out += [f"- {s.text}" for s in sts.values() if s.key.startswith("mpc ")]
    out.append(f"- MPC solve time per sample: median {fmt(mp['solve_ms_median'], 3)} ms, p99 "
               f"{fmt(mp['solve_ms_p99'], 3)} ms (largest over the limits).")
    return out + [""]


def _loop_flags(control: Mapping) -> list[str]:
    """The design loops' flags (the toolbox's thresholds, ``flags.DEFAULT_THRESHOLDS``)."""
    flags = control.get("loop_flags")
    if flags is None:
        return []
    th = DEFAULT_THRESHOLDS
    out = [f"Flags of the two design loops (closed-loop damping < {th.damping:g}, MIMO disk "
           f"margin alpha < {th.disk_margin:g}, delay margin < {th.delay_margin_samples:g} "
           "sample, unstable poles):"]
    for name, items in flags.items():
        text = "; ".join(f["message"] for f in items) if items else "none"
        out.append(f"- {name.replace('_', ' ')}: {text}")
    return out + [""]


def _figures(figs: Mapping[str, str]) -> list[str]:
    out = []
    for name, caption in FIGURES:
        if name in figs:
            out += [f"![{caption}]({figs[name]})", ""]
    return out


def control_markdown(control: Mapping, figs: Mapping[str, str] | None = None) -> list[str]:
    """The control section of report.md.

    Parameters
    ----------
    control : mapping
        ``results["control"]``.
    figs : mapping, optional
        ``{name: relative path}`` from :func:`crane_lti.report.figures.control_figures`.

    Returns
    -------
    list of str
        The lines of the section.
    """
    md = _intro(control)
    if "trim_infeasible" in control:
        return md + _trim_infeasible(control["trim_infeasible"])
    sts = {s.key: s for s in statements(control)}
    return (md + _cases(control, sts) + _exact_model(control) + _irregular_seas(control, sts)
            + _robustness(control, sts) + _robust_sets(control, sts) + _limit(control)
            + _mpc(control, sts)
            + _loop_flags(control) + _figures(figs or {}))
