"""The opening and the closing section of ``report.md``: what is compared with what, and
where our results differ from the printed report."""

from __future__ import annotations

import numpy as np

from crane_lti.report.claims import compare, half_unit
from crane_lti.report.context import ReportContext

__all__ = ["differences_markdown", "header_markdown"]

#: The report's equation errors, which do not depend on the numbers of a run.
EQUATION_ERRORS = (
    "1.7: lambda4 belongs to h4 = th3 - th2 (a torque), lambda5 to h5 (a force normal "
    "to the sliding axis); the report swaps them. (1.104) prints the block "
    "[M W; W^T 0], which flips every multiplier's sign against (1.85); we solve "
    "[M -W; W^T 0].",
    "1.9: (1.108)-(1.109) use l2 for l1 and drop a sign; our check of q_alt = (y1, "
    "th1, y2, th3): {q_alt}.",
    "2.3: (2.34) multiplies y1_dot where y1_ddot belongs and drops M; we integrate th2 "
    "from the model's own row.",
)


def header_markdown(ctx: ReportContext) -> list[str]:
    """The title, the overridden parameters (if any) and what the report compares.

    Parameters
    ----------
    ctx : ReportContext
        The run's context (its overrides).

    Returns
    -------
    list of str
        The lines, ending with a blank one.
    """
    out = ["# crane_lti: reproduction of the report", ""]
    if ctx.overrides:
        out += [
            "**Parameters overridden:** "
            + ", ".join(f"{k} = {v:g} (default {ctx.defaults[k]:g})"
                        for k, v in ctx.overrides.items())
            + ". The values printed in the report are for the default parameters: every "
            "comparison below is between different parameter sets and says so.",
            "",
        ]
    out += [
        "Our values beside the values printed in the source report, *Assignment 1, "
        "4DM10 Multibody and Nonlinear Dynamics, Q2 2025, Group 17* (the sections "
        "are its sections). Parameters and their provenance: docs/parameters.md; the "
        "report's errors: docs/errata.md. Every sentence comparing a value with the "
        "report is computed from the numbers of this run, with the tolerance it "
        "states (mostly half a unit of the last printed digit).",
        "",
    ]
    return out


def differences_markdown(p1: dict, p2: dict, ctx: ReportContext) -> list[str]:
    """Where our results differ from what the report prints.

    The claims that differ (after the claim on 1.7's alpha, made here), then the
    report's equation errors, which do not depend on the numbers.

    Parameters
    ----------
    p1, p2 : dict
        ``results["problem1"]`` and ``results["problem2"]``.
    ctx : ReportContext
        The run's context with every claim of the Problem sections.

    Returns
    -------
    list of str
    """
    w_max = float(np.nanmax(p2["undamped_frequencies"]))
    ctx.claims.append(compare(
        "1.7 alpha", "problem2.undamped_frequencies", w_max, 50.0, half_unit(50.0), "rad/s",
        "1.7 alpha = 10 is called omega0/5, omega0 the largest system frequency (so "
        "omega0 = 50 rad/s); the largest undamped frequency of the Problem 2 model",
        f"{w_max:.4f}", "50", ctx.unlike(at_operating_point=True)))
    differing = [c for c in ctx.claims if not c.agrees]
    q_alt = p1["minimal_coordinates"]["q_alt"]["message"]
    items = [c.text for c in differing] + [e.format(q_alt=q_alt) for e in EQUATION_ERRORS]
    return (["## Where we differ from the printed report", "",
             f"{len(differing)} of the {len(ctx.claims)} computed comparisons of this "
             "report differ from the printed values (listed here); the report's "
             "equation errors follow.", ""]
            + [f"- {it}" for it in items])
