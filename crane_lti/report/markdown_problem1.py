"""The Problem 1 section of ``report.md`` (s free, dependent coordinates).

Structure (1.1, 1.8, 1.9) and the seed scenario (1.7), worded from the results of
:func:`~crane_lti.report.results.problem1_results`.
"""

from __future__ import annotations

import numpy as np

from crane_lti.report.claims import compare, fmt, fmt_tuple, table_lines
from crane_lti.report.context import ReportContext

__all__ = ["problem1_markdown"]

#: The seed scenario's figures: key and caption.
SEED_FIGURES = (("fig1_1", "coordinates"), ("fig1_2", "Lagrange multipliers"),
                ("fig1_3", "constraint violations"))


def _structure(obj: dict, ctx: ReportContext) -> list[str]:
    """1.1, 1.8, 1.9: DOF, actuation and the minimal coordinates."""
    dof, act, checks = obj["dof"], obj["actuation"], obj["checks"]
    return [
        "### 1.1, 1.8, 1.9 Structure",
        "",
        *table_lines(
            ["question", "ours", "report"],
            [
                ["DOF (9 - rank W^T)", f"{dof.dof} (rank {max(dof.ranks)} at "
                 f"{len(dof.ranks)} random configurations)", "4 (Grübler)"],
                ["actuation", act.summary(), "p = 2 < n = 4, underactuated"],
                ["q_alt = (y1, th1, y2, th3)", checks["q_alt"].message,
                 "not valid (reason given: y2 is determined by y1, th1, th3)"],
                ["q = (y1, th1, th2, s)", checks["q_red"].message, "valid"],
            ],
        ),
        "",
        ctx.say(compare("1.1 dof", "problem1.dof.dof", dof.dof, 4, 0.0, "", "1.1 degrees of "
                        "freedom", str(dof.dof), "4")),
        "",
        ctx.say(compare("1.8 actuators", "problem1.actuation.p", act.p, 2, 0.0, "",
                        "1.8 number of actuated inputs", str(act.p), "2")),
        "",
    ]


def _seed_tables(res: dict, seed, t_final: float) -> list[str]:
    """The seed scenario's start, its final state and the stabilizations."""
    return [
        "Start at rest at the 4-DOF operating point "
        f"{fmt_tuple(res['initial_state'][:4])} (y1, th1, th2, s; scaled distance "
        f"{res['initial_state_scaled_distance']:.3g} from the printed Problem 2 pose); wave "
        "forces Fw1 = 1e8 sin^2(0.1 t + pi/4), Fw2 = 1e8 sin^2(0.1 t); M and F ramp to "
        "8e7 N m and 1e7 N over [15, 50] s (th2 unwrapped; docs/parameters.md).",
        "",
        *table_lines(
            [f"at t = {t_final:g} s", "y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "xP [m]",
             "yP [m]"],
            [["value"] + [fmt(seed[k][-1]) for k in ("y1", "th1", "th2", "s", "xP", "yP")]],
        ),
        "",
        *table_lines(
            ["stabilization", "max abs(h) [m, rad]", "RHS evaluations", "wall time [s]"],
            [[k, f"{r['max_abs_h']:.2e}", r["nfev"], f"{r['wall_time_s']:.3f}"]
             for k, r in res["stabilization"].items()],
        ),
        "",
    ]


def _drift(res: dict, ctx: ReportContext) -> list[str]:
    """The constraint drift with Baumgarte against the caption of Fig. 1.3."""
    log_h = np.log10(res["stabilization"]["baumgarte"]["max_abs_h"])
    return [
        ctx.say(compare("1.7 drift caption", "problem1.stabilization.baumgarte.max_abs_h",
                        log_h, -5.0, 0.5, "",
                        "1.7 order of magnitude (log10) of max |h| with Baumgarte (10, 1), "
                        "against the caption of Fig. 1.3", f"{log_h:.1f}", "-5",
                        ctx.unlike(), transform="log10"))
        + " The text of 1.7 says O(1e-6) instead.",
        "",
    ]


def _agreement_and_multipliers(res: dict, seed, t_final: float) -> list[str]:
    """The reduced against the dependent run, and the multipliers at the end."""
    return [
        "Reduced (y1, th1, th2, s) against dependent (9 coordinates) simulation, max error "
        "relative to the range of each coordinate: "
        + ", ".join(f"{k} {v:.1e}" for k, v in res["reduced_vs_dependent_max_rel_error"].items()),
        "",
        "Multipliers (sign convention of (1.85), W^T = dh/dq; the report swaps lambda4 "
        "and lambda5):",
        "",
        *table_lines(["multiplier", "unit", "meaning", f"at t = {t_final:g} s"],
                     [[m["name"], m["unit"], m["meaning"], f"{seed['lambda'][i][-1]:.4g}"]
                      for i, m in enumerate(res["multipliers"])]),
        "",
    ]


def _seed_scenario(res: dict, figs: dict[str, str], ctx: ReportContext) -> list[str]:
    """1.7: the seed scenario (or why it was not computed) and its figures."""
    seed = res["seed_scenario"]
    t_final = res.get("t_final", 300.0)
    out = [f"### 1.7 Seed scenario ({t_final:g} s, Baumgarte alpha = 10, beta = 1)", ""]
    if "not_computed" in seed:
        return out + [f"Not computed for these parameters: {seed['not_computed']}.", ""]
    out += _seed_tables(res, seed, t_final)
    out += _drift(res, ctx)
    out += _agreement_and_multipliers(res, seed, t_final)
    for key, caption in SEED_FIGURES:
        if key in figs:
            out += [f"![Figure {key[3]}.{key[5]}: {caption}]({figs[key]})", ""]
    return out


def problem1_markdown(res: dict, obj: dict, figs: dict[str, str],
                      ctx: ReportContext) -> list[str]:
    """The Problem 1 section of report.md.

    Parameters
    ----------
    res, obj : dict
        Results and result objects of :func:`~crane_lti.report.results.problem1_results`.
    figs : dict
        ``{figure key: relative path}`` of the figures drawn (may be empty).
    ctx : ReportContext
        The run's context; the claims made here are added to it.

    Returns
    -------
    list of str
    """
    out = ["## Problem 1 (s free, dependent coordinates)", ""]
    out += _structure(obj, ctx)
    out += _seed_scenario(res, figs, ctx)
    return out
