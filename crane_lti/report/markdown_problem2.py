"""The Problem 2 section of ``report.md`` (s locked at s0) and the 4-DOF check.

Each subsection (2.1a to 2.3, the 4-DOF model) is worded from the results of
:func:`~crane_lti.report.results.problem2_results`; every comparison with a printed value
is a :class:`~crane_lti.report.claims.Claim` kept in the run's
:class:`~crane_lti.report.context.ReportContext`.
"""

from __future__ import annotations

import numpy as np

from crane_lti.report.claims import (
    clean_zero,
    compare,
    fixed,
    fmt,
    fmt_complex,
    fmt_tuple,
    half_unit,
    print_tolerance,
    table_lines,
)
from crane_lti.report.context import ReportContext
from crane_lti.report.printed import REPORT
from crane_lti.report.results import REPORT_TOL

__all__ = ["problem2_markdown"]

#: Tolerance of a coordinate printed to 6 decimals.
TOL_Q = print_tolerance(6)
#: The printed matrices of 2.2b: name, scale and the scale as printed.
MATRICES = (("M", 1e9, "1e9"), ("D", 1e10, "1e10"), ("K", 1e10, "1e10"))
#: The sign of (p / w) dw/dp that section 2.2.8 (part h) claims, by parameter.
SENSITIVITY_SIGNS = {"kw": 1.0, "k1": 1.0, "m1": -1.0, "m2": -1.0, "m3": -1.0,
                     "J1": -1.0, "J2": -1.0}


def _figure(figs: dict[str, str], key: str, caption: str) -> list[str]:
    return [f"![{caption}]({figs[key]})", ""] if key in figs else []


def _kw(res: dict, ctx: ReportContext) -> list[str]:
    """2.1a: the buoyancy stiffness."""
    return [
        "### 2.1a Buoyancy stiffness",
        "",
        *table_lines(["quantity", "ours", "report"], [["kw [N/m]", fmt(res["kw"]), "3.2e+07"]]),
        "",
        ctx.say(compare("2.1a kw", "problem2.kw", res["kw"], REPORT["kw"], half_unit(3.2e7),
                        "N/m", "2.1a buoyancy stiffness kw", fmt(res["kw"]), "3.2e7",
                        ctx.unlike())),
        "",
    ]


def _equilibria(obj: dict, ctx: ReportContext) -> list[str]:
    """2.1b: every equilibrium in the box beside the printed ones, and their count."""
    eqs = obj["equilibria"]
    scale_q = max(1.0, float(np.max(np.abs([e.q for e in eqs]))))
    rows = []
    for e in eqs:
        listed = [r for r in REPORT["equilibria"] if np.max(np.abs(np.subtract(e.q, r))) <= TOL_Q]
        printed = fmt_tuple(listed[0]) if listed else "not listed"
        rows.append([fmt(e.q[0], 6, scale_q), fmt(e.q[1], 6, scale_q),
                     fmt(e.q[2], 6, scale_q), f"{e.residual:.2e}", e.verdict, printed])
    n_listed = sum(1 for r in rows if r[-1] != "not listed")
    return [
        "### 2.1b All equilibria (M = 0, th1 in [-pi/2, pi/2], th2 in [-pi, pi])",
        "",
        *table_lines(["y1 [m]", "th1 [rad]", "th2 [rad]", "residual [N, N m]", "stability",
                      "report (y1, th1, th2)"], rows),
        "",
        ctx.say(compare("2.1b count", "problem2.equilibria", [len(eqs)],
                        [len(REPORT["equilibria"])], 0.0, "",
                        "2.1b number of equilibria in the box", str(len(eqs)),
                        str(len(REPORT["equilibria"])), ctx.unlike()))
        + f" {n_listed} of ours match a printed one to its 6 decimals, "
        f"{len(eqs) - n_listed} are not in the report's list.",
        "",
    ]


def _printed_equilibrium(i: int, m: dict, coords, ctx: ReportContext) -> list[str]:
    """2.1b: whether the ``i``-th printed equilibrium has a counterpart in this run."""
    near = [m["nearest"][c] for c in coords]
    worst = (f"largest deviation {m['tol_ratio']:.3g} of its coordinate's tolerance "
             f"({REPORT_TOL} of the search box width)")
    if m["counterpart"]:
        kind = "stable" if m["nearest"]["stable"] else "unstable"
        text = (f"The printed equilibrium {fmt_tuple(m['printed'])} has a counterpart in "
                f"this run, {fmt_tuple(near, 6, 1.0)} ({kind}), at scaled distance "
                f"{m['scaled_distance']:.3g}: {worst}, <= 1.")
    else:
        text = (f"The printed equilibrium {fmt_tuple(m['printed'])} has no counterpart for "
                f"these parameters (branch lost): the nearest equilibrium, "
                f"{fmt_tuple(near, 6, 1.0)}, is at scaled distance {m['scaled_distance']:.3g}: "
                f"{worst}, > 1.")
    claim = compare(f"2.1b printed equilibrium {i + 1}",
                    f"problem2.printed_equilibria.{i}.tol_ratio",
                    [m["tol_ratio"]], [0.0], 1.0, "", "", "", "")
    return [ctx.say_as(claim, text), ""]


def _residual(res: dict, figs: dict[str, str], ctx: ReportContext) -> list[str]:
    """2.2a: the static residual at the printed point, and Figure 2.1."""
    r = res["residual_at_printed_point"]
    return [
        ctx.say(compare("2.2a residual", "problem2.residual_at_printed_point", r, 2.49e-8,
                        half_unit(2.49e-8), "N m",
                        "2.2a residual norm of the static equations at the printed, rounded "
                        "point", f"{r:.3g}", "2.49e-8", ctx.unlike()))
        + " Residuals in the table are at the unrounded solutions.",
        "",
        *_figure(figs, "fig2_1", "Figure 2.1: equilibrium configurations"),
    ]


def _operating_point(res: dict, lin, ctx: ReportContext) -> list[str]:
    """2.2b: the operating point, by the rule, and whether it moved."""
    op = res["operating_point"]
    out = [f"### 2.2b Linearization at q_e = {fmt_tuple(lin.q0)}", "",
           f"Operating point: {op['rule']}.", "",
           ctx.say(compare("2.2b operating point", "problem2.linearization.q0", lin.q0,
                           REPORT["equilibria"][0], TOL_Q, "",
                           "2.2b operating point (y1, th1, th2)", fmt_tuple(lin.q0),
                           fmt_tuple(REPORT["equilibria"][0]), ctx.unlike())),
           ""]
    if op["moved"]:
        out += [f"**The operating point moved to another branch:** {op['reason']} (scaled "
                f"distance {op['scaled_distance']:.3g}), so the matrices, eigenvalues and modes "
                "below describe another pose than the printed ones.", ""]
    return out


def _matrix_rows(ours: np.ndarray, printed: np.ndarray, scale: float) -> list[list[str]]:
    def row(values) -> str:
        return " ".join(f"{fixed(v / scale, 4):>8}" for v in values)

    return [[row(ours[i]), row(printed[i])] for i in range(ours.shape[0])]


def _entry_notes(ours: np.ndarray, printed: np.ndarray, scale: float) -> str:
    """Each entry that differs from the printed one, and whether it is a truncation."""
    bad = np.argwhere(np.abs(ours / scale - printed / scale) > print_tolerance(4))
    notes = []
    for i, j in bad:
        v, p = ours[i, j] / scale, printed[i, j] / scale
        how = ("truncated, not rounded" if abs(np.trunc(v * 1e4) / 1e4 - p) < 1e-12
               else "not a rounding of ours")
        notes.append(f"entry ({i + 1}, {j + 1}): ours {fmt(v, 6, 1.0)}, printed {p:.4f} "
                     f"({how})")
    return "; ".join(notes)


def _matrix(lin, name: str, scale: float, unit: str, ctx: ReportContext) -> list[str]:
    """2.2b: one of M_l, D_l, K_l beside the printed one."""
    ours, printed = getattr(lin, name), REPORT[name]
    claim = compare(f"2.2b {name}_l", f"problem2.linearization.{name}", ours / scale,
                    printed / scale, print_tolerance(4), "",
                    f"2.2b {name}_l / {unit} to the printed 4 decimals", "(table)",
                    "(table)", ctx.unlike(at_operating_point=True), scale=scale)
    text = claim.text
    if not claim.agrees:
        text = text[:-1] + "; " + _entry_notes(ours, printed, scale) + "."
    return [f"{name}_l / {unit}:", "",
            *table_lines(["ours", "report"], _matrix_rows(ours, printed, scale)), "",
            ctx.say_as(claim, text), ""]


def _input_matrix(model, lin, ctx: ReportContext) -> list[str]:
    """2.2b: the input matrix of M."""
    s_m = np.array([clean_zero(v, 1.0) for v in lin.S[:, model.inputs.index("M")]])
    return [
        ctx.say(compare("2.2b S_l", "problem2.linearization.S", s_m, [0.0, -1.0, 1.0], 1e-9, "",
                        "2.2b S_l for input M", str(s_m.tolist()), "[0, -1, 1]",
                        ctx.unlike(at_operating_point=True))),
        "",
    ]


def _linearization(res: dict, obj: dict, ctx: ReportContext) -> list[str]:
    """2.2b: the operating point, M_l, D_l, K_l and S_l."""
    lin = obj["linear"]
    out = _operating_point(res, lin, ctx)
    for name, scale, unit in MATRICES:
        out += _matrix(lin, name, scale, unit, ctx)
    return out + _input_matrix(obj["model"], lin, ctx)


def _eigenvalues(obj: dict, ctx: ReportContext) -> list[str]:
    """2.2c: the eigenvalues beside the printed ones, and each pair's claim."""
    eig = obj["eig"]
    order = sorted(range(len(eig.eigenvalues)),
                   key=lambda k: (eig.eigenvalues[k].real, -eig.eigenvalues[k].imag))
    printed = sorted(REPORT["eigenvalues"], key=lambda z: (z.real, -z.imag))
    out = [
        "### 2.2c Eigenvalues",
        "",
        *table_lines(
            ["ours [1/s]", "report [1/s]", "wn [rad/s]", "zeta"],
            [[fmt_complex(eig.eigenvalues[k], 4), fmt_complex(r, 4), f"{eig.wn[k]:.4f}",
              fixed(eig.zeta[k], 4)] for k, r in zip(order, printed, strict=True)],
        ),
        "",
        f"Verdict: {eig.stability}.",
        "",
    ]
    for k, r in zip(order, printed, strict=True):
        z = eig.eigenvalues[k]
        if z.imag < 0:
            continue
        out += [ctx.say(compare(f"2.2c eigenvalue {k + 1}", f"problem2.eigenvalues.{k}", z, r,
                                print_tolerance(4), "1/s", "2.2c eigenvalue",
                                fmt_complex(z, 4), fmt_complex(r, 4),
                                ctx.unlike(at_operating_point=True)))
                + (f" (ours to 5 decimals: {fmt_complex(z, 5)})" if z.imag > 0 else ""), ""]
    return out


def _mode_rows(model, modes) -> list[list]:
    """2.2d: one table row per undamped mode, ours beside the printed one."""
    rows = []
    for i in range(model.n):
        shape = modes.shapes[:, i]
        rows.append(
            [i + 1, f"{modes.omega[i]:.4f}", f"{REPORT['frequencies'][i]:.4f}",
             f"{modes.omega[i] / (2 * np.pi):.4f}", f"{REPORT['frequencies_hz'][i]:.4f}",
             "[" + ", ".join(fixed(v, 3) for v in shape) + "]",
             "[" + ", ".join(f"{v:.3f}" for v in REPORT["mode_shapes"][i]) + "]",
             modes.dominant[i]]
        )
    return rows


def _mode_claims(i: int, modes, row: list, ctx: ReportContext) -> list[str]:
    """2.2d: the frequency and the shape of mode ``i`` against the printed ones."""
    unlike_op = ctx.unlike(at_operating_point=True)
    out = [ctx.say(compare(f"2.2d frequency {i + 1}", f"problem2.undamped_frequencies.{i}",
                           modes.omega[i], REPORT["frequencies"][i], print_tolerance(4),
                           "rad/s", f"2.2d undamped frequency of mode {i + 1}",
                           f"{modes.omega[i]:.4f}", f"{REPORT['frequencies'][i]:.4f}",
                           unlike_op)), ""]
    shape, printed_shape = modes.shapes[:, i], np.array(REPORT["mode_shapes"][i])
    claim = compare(f"2.2d shape {i + 1}", f"problem2.mode_shapes.{i}", shape,
                    printed_shape, print_tolerance(3), "", f"2.2d shape of mode {i + 1}",
                    row[5], row[6], unlike_op)
    text = claim.text
    if not claim.agrees and np.max(np.abs(-shape - printed_shape)) <= print_tolerance(3):
        text = text[:-1] + "; the printed shape is ours times -1 (a mode's sign is " \
            "arbitrary: the same mode)."
    return out + [ctx.say_as(claim, text), ""]


def _modes(obj: dict, figs: dict[str, str], ctx: ReportContext) -> list[str]:
    """2.2d: the undamped modes, their claims and Figure 2.2."""
    model, modes = obj["model"], obj["modes"]
    rows = _mode_rows(model, modes)
    out = [
        "### 2.2d Undamped modes",
        "",
        *table_lines(["mode", "w ours [rad/s]", "w report [rad/s]", "f ours [Hz]",
                      "f report [Hz]", "shape ours [m, rad, rad]", "shape report",
                      "dominant body (kinetic energy)"], rows),
        "",
        "Shapes are normalized to max |.| = 1 with the largest entry +1. The dominant body "
        "carries the largest share of the mode's kinetic energy (boat, arm, rod with "
        "load), which compares like with like.",
        "",
    ]
    for i in range(model.n):
        out += _mode_claims(i, modes, rows[i], ctx)
    return out + _figure(figs, "fig2_2", "Figure 2.2: undamped mode shapes")


def _frf(res: dict, obj: dict, figs: dict[str, str], ctx: ReportContext) -> list[str]:
    """2.2e-g: the FRF from M to y1, its asymptotes and fitted slopes."""
    unlike_op = ctx.unlike(at_operating_point=True)
    low, high = res["frf"]["slopes_db_per_decade"]
    fit_low, fit_high = res["frf"]["fitted_slopes_db_per_decade"]
    return [
        "### 2.2e-g FRF from M to y1",
        "",
        *_figure(figs, "fig2_3", "Figure 2.3: FRF M -> y1"),
        *table_lines(
            ["asymptote", "ours [dB/decade]", "fitted on [0.01, 10] rad/s [dB/decade]",
             "report [dB/decade]"],
            [["low frequency", fixed(low, 0), fixed(fit_low, 1), "0"],
             ["high frequency", fixed(high, 0), fixed(fit_high, 1), "-40"]],
        ),
        "",
        ctx.say(compare("2.2g low slope", "problem2.frf.slopes_db_per_decade.0", low, 0.0, 0.5,
                        "dB/decade", "2.2g low-frequency asymptote", fixed(low, 0), "0",
                        unlike_op)),
        "",
        ctx.say(compare("2.2g high slope", "problem2.frf.slopes_db_per_decade.1", high, -40.0,
                        0.5, "dB/decade", "2.2g high-frequency asymptote", fixed(high, 0),
                        "-40", unlike_op)),
        "",
        ctx.say(compare("2.2g fitted low slope", "problem2.frf.fitted_slopes_db_per_decade.0",
                        fit_low, 0.0, 2.0, "dB/decade",
                        "2.2g slope fitted at the low end of the report's grid (0.01 rad/s)",
                        fixed(fit_low, 1), "0", unlike_op)),
        "",
        f"Static gain |K^-1 S| = {abs(obj['asymptotes'].static_gain[0, 0]):.4g} m/(N m); "
        f"largest |H| on the grid {max(res['frf']['abs_damped']):.4g} m/(N m) (damped).",
        "",
    ]


def _sensitivity_sign(i: int, p: str, expected: float, sens, ctx: ReportContext) -> str:
    """2.2h: the sign of (p / w) dw/dp of every mode against the one 2.2.8 claims."""
    ours = np.sign(sens.normalized[i])
    words = ", ".join(
        f"{'raises' if v > 0 else 'lowers'} mode {k + 1} ({sens.dominant[k]})"
        for k, v in enumerate(sens.normalized[i]))
    claim = compare(f"2.2h sign {p}", f"problem2.frequency_sensitivities.normalized.{i}",
                    ours, np.full(ours.shape, expected), 0.0, "",
                    f"2.2h sign of (p/w) dw/dp for {p}", str(ours.astype(int).tolist()),
                    str(np.full(ours.shape, int(expected)).tolist()),
                    ctx.unlike(at_operating_point=True), transform="sign")
    return ctx.say_as(claim, claim.text[:-1] + f": increasing {p} {words}.")


def _sensitivities(res: dict, obj: dict, ctx: ReportContext) -> list[str]:
    """2.2h: the normalized frequency sensitivities and their signs."""
    sens = obj["sensitivities"]
    out = ["### 2.2h Sensitivity of the natural frequencies (p / w) dw/dp", ""]
    if sens is None:
        return out + [f"Not computed for these parameters: "
                      f"{res['frequency_sensitivities']['not_computed']}.", ""]
    out += [
        *table_lines(
            ["parameter"] + [f"mode {i + 1} ({d}, {w:.4f} rad/s)" for i, (d, w) in
                             enumerate(zip(sens.dominant, sens.omega, strict=True))],
            [[p] + [fixed(v, 4, plus=True) for v in sens.normalized[i]]
             for i, p in enumerate(sens.params)],
        ),
        "",
        "Total derivatives: the equilibrium is re-solved for each perturbed parameter. "
        "Section 2.2.8 (part h) says that larger kw, k1 and smaller m1, m2, m3, J1, J2 "
        "raise the resonance frequencies (sign +1 for kw, k1 and -1 for the masses, "
        "for every mode):",
        "",
    ]
    for i, p in enumerate(sens.params):
        if p in SENSITIVITY_SIGNS:
            out += [f"- {_sensitivity_sign(i, p, SENSITIVITY_SIGNS[p], sens, ctx)}"]
    return out + [""]


def _wave_force_table(inverse: dict, ctx: ReportContext) -> tuple[list[list[str]], list]:
    """2.3: the table rows and the claims of each statistic."""
    rows, claims = [], []
    units = {"Fw1": "N", "Fw2": "N", "th2": "rad"}
    for sig, items in inverse["table"].items():
        for key, v in items.items():
            unit = {"period": "s", "frequency": "rad/s"}.get(key, units[sig])
            rows.append([sig, key, unit, f"{v['ours']:.5g}", f"{v['report']:.5g}"])
            tol = print_tolerance(3) if key == "frequency" else half_unit(v["report"])
            claims.append(compare(f"2.3 {sig} {key}",
                                  f"problem2.wave_forces_2_3.table.{sig}.{key}.ours",
                                  v["ours"], v["report"], tol, unit, f"2.3 {sig} {key}",
                                  f"{v['ours']:.5g}", f"{v['report']:.5g}", ctx.unlike()))
    return rows, claims


def _wave_forces(res: dict, figs: dict[str, str], ctx: ReportContext) -> list[str]:
    """2.3: the wave forces reconstructed from the measured boat motion, and Figure 2.4."""
    inverse = res["wave_forces_2_3"]
    out = ["### 2.3 Wave forces from the measured boat motion", ""]
    if "not_computed" in inverse:
        out += [f"Not computed for these parameters: {inverse['not_computed']}.", ""]
    else:
        rows, claims = _wave_force_table(inverse, ctx)
        out += [
            "y1 = 1.55 + 1.16 sin(0.2 t - pi/4), th1 = -0.06 + 0.09 sin(0.2 t + pi/6) "
            "(offsets reconstructed: docs/parameters.md), th2(0) = -0.0623, th2'(0) = "
            "-0.0011, M = 0, s locked. th2 is integrated from its own row of the model, "
            "not from (2.34) (docs/errata.md); the boat rows then give (Fw1, Fw2). Means "
            "are time averages over [0, 300] s, amplitudes half peak-to-peak, periods the "
            "spacing of upward zero crossings.",
            "",
            *table_lines(["signal", "statistic", "unit", "ours", "report"], rows),
            "",
        ]
        out += [f"- {ctx.say(c)}" for c in claims] + [""]
    return out + _figure(figs, "fig2_4", "Figure 2.4: wave forces and th2")


def _free_s(res: dict, obj: dict) -> list[str]:
    """The 4-DOF model: its equilibria, and the eigenvalues near the operating point."""
    ff = obj["free_first"]
    scale4 = max(1.0, float(np.max(np.abs([e.q for e in obj["free_equilibria"]]))))
    out = [
        "### The 4-DOF model (s free, all inputs zero)",
        "",
        *table_lines(
            ["y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "residual [N, N m]", "stability"],
            [[fmt(e.q[0], 6, scale4), fmt(e.q[1], 6, scale4), fmt(e.q[2], 6, scale4),
              fmt(e.q[3], 6, scale4), f"{e.residual:.2e}", e.verdict]
             for e in obj["free_equilibria"]],
        ),
        "",
    ]
    if ff is None:
        return out + [f"No eigenvalues: {res['free_s']['not_computed']}.", ""]
    return out + ["Eigenvalues [1/s] at the stable equilibrium nearest the Problem 2 operating "
                  f"point (scaled distance {res['free_s']['scaled_distance']:.3g}): "
                  + ", ".join(fmt_complex(z, 4) for z in ff.eigenvalues), ""]


def problem2_markdown(res: dict, obj: dict, figs: dict[str, str],
                      ctx: ReportContext) -> list[str]:
    """The Problem 2 section of report.md.

    Parameters
    ----------
    res, obj : dict
        Results and result objects of :func:`~crane_lti.report.results.problem2_results`.
    figs : dict
        ``{figure key: relative path}`` of the figures drawn (may be empty).
    ctx : ReportContext
        The run's context; the claims made here are added to it.

    Returns
    -------
    list of str
    """
    out = ["## Problem 2 (s locked at s0)", ""]
    out += _kw(res, ctx)
    out += _equilibria(obj, ctx)
    for i, m in enumerate(res["printed_equilibria"]):
        out += _printed_equilibrium(i, m, obj["model"].coords, ctx)
    out += _residual(res, figs, ctx)
    out += _linearization(res, obj, ctx)
    out += _eigenvalues(obj, ctx)
    out += _modes(obj, figs, ctx)
    out += _frf(res, obj, figs, ctx)
    out += _sensitivities(res, obj, ctx)
    out += _wave_forces(res, figs, ctx)
    out += _free_s(res, obj)
    return out
