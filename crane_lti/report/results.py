"""Reproduction of the report's results: ``results.json`` and a Markdown report.

This module gathers results computed elsewhere in the package and writes them out,
each table with our value beside the value the report prints. It computes no physics
of its own.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from crane_lti.analysis.equilibria import (
    calibrate_kw,
    coordinate_scales,
    find_equilibria,
    match_equilibrium,
)
from crane_lti.analysis.frequency import asymptotes, frequency_sensitivities, frf
from crane_lti.analysis.linearization import equilibrium_residual
from crane_lti.analysis.modal import eigen_analysis, undamped_modes
from crane_lti.analysis.structure import (
    actuation_analysis,
    check_minimal_coordinates,
    degrees_of_freedom,
)
from crane_lti.cases.problem2_3 import problem2_3_results
from crane_lti.cases.scenarios import compare_stabilizations, seed_inputs, seed_scenario_simulation
from crane_lti.checks import as_float
from crane_lti.errors import (
    ConvergenceError,
    NotAnEquilibriumError,
    OperatingPointError,
    SimulationError,
)
from crane_lti.models.dependent import (
    MULTIPLIER_MEANINGS,
    MULTIPLIER_UNITS,
    MULTIPLIERS,
    DependentModel,
)
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.plotting import linear as plots
from crane_lti.plotting.animation import frame_times
from crane_lti.plotting.inverse import plot_wave_forces
from crane_lti.plotting.simulation import plot_seed_figures
from crane_lti.report.claims import (
    Claim,
    clean_zero,
    compare,
    fixed,
    fmt,
    fmt_complex,
    half_unit,
    print_tolerance,
)
from crane_lti.report.control import control_section
from crane_lti.simulation.front import simulate as run

__all__ = [
    "REPORT",
    "UNITS",
    "OperatingPointError",
    "OPERATING_POINT_RULE",
    "REPORT_TOL",
    "problem1_results",
    "problem2_results",
    "reproduce",
    "seed_scenario_results",
]

#: Values as printed in the source report (see docs/errata.md).
REPORT: dict[str, Any] = {
    "kw": 32e6,
    "equilibria": [(-0.008309, -0.057657, -0.028829), (0.0, 0.0, np.pi / 2)],
    "M": 1e9 * np.array(
        [[0.0320, 0.0012, 0.0725], [0.0012, 9.7625, 0.0209], [0.0725, 0.0209, 3.8090]]
    ),
    "D": 1e10 * np.array([[0.0045, -0.0013, 0], [-0.0013, 1.0350, -0.0300], [0, -0.0300, 0.0300]]),
    "K": 1e10 * np.array([[0.0064, -0.0018, 0], [-0.0018, 1.2533, -0.0021], [0, -0.0021, 0.0042]]),
    "eigenvalues": [
        -0.7336 + 1.2465j, -0.7336 - 1.2465j, -0.5301 + 0.9995j, -0.5301 - 0.9995j,
        -0.0393 + 0.0972j, -0.0393 - 0.0972j,
    ],
    "frequencies": [0.1047, 1.1324, 1.4464],
    "frequencies_hz": [0.0167, 0.1802, 0.2302],
    "mode_shapes": [[0.013, 0.002, 1.000], [-0.768, -1.000, 0.025], [1.000, -0.002, -0.019]],
}

#: Frequency grid of the FRF in results.json [rad/s].
FRF_GRID = np.logspace(-2, 1, 400)
SENSITIVITY_PARAMS = ("kw", "k1", "b", "m1", "J1", "m2", "J2", "mL")


def _c(z) -> list[float]:
    return [float(np.real(z)), float(np.imag(z))]


#: The rule by which the report picks the operating point it linearizes: the one rule of
#: :func:`~crane_lti.analysis.equilibria.match_equilibrium` (also behind
#: :func:`~crane_lti.analysis.equilibria.choose_operating_point` and ``nearest``).
OPERATING_POINT_RULE = (
    "the asymptotically stable equilibrium nearest to the printed one by the scaled distance "
    "of crane_lti.analysis.equilibria.match_equilibrium (each coordinate divided by the width "
    "of the "
    "default search box, angles modulo 2 pi); it is on the printed point's branch if every "
    "coordinate lies within its tolerance (0.025 of that width: 2.25 m of y1, 4.5 deg of th1, "
    "9 deg of th2, 1 m of s) and no equilibrium, stable or not, lies nearer"
)
#: Tolerance of the report's matches, as a fraction of each coordinate's scale
#: (:func:`~crane_lti.analysis.equilibria.coordinate_scales`): a quarter of the default of
#: :func:`~crane_lti.analysis.equilibria.match_equilibrium`, because the report compares with
#: printed values (a pose 0.6 rad away has other matrices and modes).
REPORT_TOL = 0.025
#: Errors after which a section of the report is not computed (the run goes on).
SECTION_ERRORS = (ConvergenceError, NotAnEquilibriumError, SimulationError, ValueError)


def _choose(model: CraneModel, equilibria: Sequence, reference: Mapping[str, float],
            what: str, stable_only: bool = True):
    """:func:`~crane_lti.analysis.equilibria.match_equilibrium` with :data:`REPORT_TOL` (no warning:
    the report says when the point moved).

    Raises
    ------
    OperatingPointError
        If no equilibrium is asymptotically stable (one line naming the model).
    """
    scales = coordinate_scales(model)
    tol = {c: REPORT_TOL * scales[c] for c in reference}
    try:
        return match_equilibrium(equilibria, reference, stable_only, tol=tol, on_far="ignore")
    except OperatingPointError as err:
        raise OperatingPointError(f"{what}: {err}") from err


def _branch_reason(match) -> str:
    """Why a match is off the target's branch, in words."""
    if not match.within_tol:
        out = [f"{c} {match.deviation[c]:+.4g} (tolerance {match.tol[c]:.3g})"
               for c in match.deviation if abs(match.deviation[c]) > match.tol[c]]
        return "its deviation from the printed equilibrium exceeds the tolerance: " + ", ".join(
            out)
    return "an unstable equilibrium lies nearer the printed one (its own branch is unstable)"


def _match_dict(match) -> dict:
    """The JSON form of an :class:`~crane_lti.analysis.equilibria.EquilibriumMatch`."""
    return {
        "scaled_distance": match.distance,
        "deviation": match.deviation,
        "tol": match.tol,
        "tol_ratio": max(abs(match.deviation[c]) / match.tol[c] for c in match.deviation),
        "within_tol": match.within_tol,
        "on_branch": match.on_branch,
        "moved": match.moved,
    }


def _not_computed(err: Exception) -> dict:
    return {"not_computed": " ".join(str(err).split())}


def problem2_results(params: CraneParams | None = None, *,
                     wave_dt: float = 0.01) -> tuple[dict, dict]:
    """Everything of the report's Problem 2 (sections 2.1, 2.2, 2.3) and the free-s check.

    Sections that cannot be computed for the parameters (for instance no statically
    stable pose for the frequency sensitivities) hold ``{"not_computed": message}``.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: the defaults of docs/parameters.md).
    wave_dt : float, optional
        Time step [s] of the section 2.3 reconstruction (0.01 in the report; a coarser
        step makes parameter sweeps fast).

    Returns
    -------
    results : dict
        JSON-able dictionary (key ``problem2`` of results.json).
    objects : dict
        The result objects (model, equilibria, linearization, modal results) for
        figures and the Markdown report.

    Raises
    ------
    OperatingPointError
        If the Problem 2 model has no stable equilibrium.
    """
    params = CraneParams() if params is None else params
    model = CraneModel(params, lock_s=params.s0)
    kw = calibrate_kw(model)
    eqs = find_equilibria(model)
    printed_ref = [dict(zip(model.coords, r, strict=True)) for r in REPORT["equilibria"]]
    op = _choose(model, eqs, printed_ref[0], "Problem 2 model (s locked)")
    first = op.equilibrium
    matches = []
    for r, ref in zip(REPORT["equilibria"], printed_ref, strict=True):
        near = _choose(model, eqs, ref, "Problem 2 model (s locked)", stable_only=False)
        matches.append({"printed": [float(v) for v in r], "nearest": near.equilibrium.as_dict(),
                        **_match_dict(near), "counterpart": not near.moved})
    lin = first.linear
    eig = eigen_analysis(lin)
    modes = undamped_modes(lin)
    damped = frf(lin, "M", "y1", FRF_GRID, damped=True)
    undamped = frf(lin, "M", "y1", FRF_GRID, damped=False)
    asym = asymptotes(lin, "M", "y1", damped=True)
    try:
        sens = frequency_sensitivities(model, first, params=SENSITIVITY_PARAMS)
        sens_res = {
            "params": list(sens.params),
            "omega": sens.omega.tolist(),
            "normalized": sens.normalized.tolist(),
            "absolute": sens.absolute.tolist(),
            "equilibrium_resolved": sens.resolved,
        }
    except SECTION_ERRORS as err:
        sens, sens_res = None, _not_computed(err)
    free = CraneModel(params)
    free_eqs = find_equilibria(free)
    ref = dict(zip(model.coords, first.q, strict=True))
    try:
        free_op = _choose(free, free_eqs, ref, "4-DOF model (s free)")
        free_first = free_op.equilibrium
        free_res = {
            "eigenvalues": [_c(z) for z in free_first.eigenvalues],
            "reference_equilibrium": free_first.as_dict(),
            "scaled_distance": free_op.distance,
        }
    except OperatingPointError as err:
        free_first, free_res = None, _not_computed(err)
    free_res["equilibria"] = [e.as_dict() for e in free_eqs]
    printed_res, _ = equilibrium_residual(model, REPORT["equilibria"][0])

    try:
        inverse = problem2_3_results(params, dt=wave_dt)
    except SECTION_ERRORS as err:
        inverse = _not_computed(err)
    fitted = damped.fitted_slopes()
    results = {
        "kw": kw,
        "equilibria": [e.as_dict() for e in eqs],
        "printed_equilibria": matches,
        "operating_point": {
            "rule": OPERATING_POINT_RULE,
            "q": first.q.tolist(),
            **_match_dict(op),
            "reason": _branch_reason(op) if op.moved else "",
        },
        "linearization": {
            "q0": first.q.tolist(),
            "M": lin.M.tolist(),
            "D": lin.D.tolist(),
            "K": lin.K.tolist(),
            "S": lin.S[:, model.inputs.index("M")].tolist(),
            "S_all": {name: lin.S[:, j].tolist() for j, name in enumerate(model.inputs)},
        },
        "eigenvalues": [_c(z) for z in eig.eigenvalues],
        "natural_frequencies": eig.wn.tolist(),
        "damping_ratios": eig.zeta.tolist(),
        "undamped_frequencies": modes.omega.tolist(),
        "mode_shapes": [modes.shapes[:, i].tolist() for i in range(model.n)],
        "mode_dominant": list(modes.dominant),
        "frf": {
            "w": FRF_GRID.tolist(),
            "abs_undamped": np.abs(undamped.H[0, 0]).tolist(),
            "abs_damped": np.abs(damped.H[0, 0]).tolist(),
            "slopes_db_per_decade": [float(asym.low_slope[0, 0]), float(asym.high_slope[0, 0])],
            "fitted_slopes_db_per_decade": [float(fitted[0][0, 0]), float(fitted[1][0, 0])],
            "static_gain": float(asym.static_gain[0, 0]),
        },
        "residual_at_printed_point": printed_res,
        "frequency_sensitivities": sens_res,
        "wave_forces_2_3": inverse,
        "free_s": free_res,
    }
    objects = {
        "model": model,
        "equilibria": eqs,
        "first": first,
        "linear": lin,
        "eig": eig,
        "modes": modes,
        "frf_damped": damped,
        "frf_undamped": undamped,
        "asymptotes": asym,
        "sensitivities": sens,
        "free_equilibria": free_eqs,
        "free_first": free_first,
        "inverse": inverse,
    }
    return results, objects


def problem1_results(params: CraneParams | None = None, *,
                     t_final: float = 300.0) -> tuple[dict, dict]:
    """Problem 1: structure (1.1, 1.8, 1.9) and the seed scenario (1.7).

    The seed scenario starts at rest at the 4-DOF operating point (the rule of
    :data:`OPERATING_POINT_RULE` applied to the printed Problem 2 equilibrium). If
    there is none, or the simulation fails, ``seed_scenario`` holds
    ``{"not_computed": message}`` and the structure results are still returned.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: the defaults of docs/parameters.md).
    t_final : float, optional
        End of the seed scenario [s] (300 in the report; shorter runs make parameter
        sweeps fast).

    Returns
    -------
    results : dict
        JSON-able dictionary (key ``problem1`` of results.json).
    objects : dict
        The result objects for figures and the Markdown report (``seed`` is None if
        the scenario was not computed).
    """

    params = CraneParams() if params is None else params
    t_final = as_float(t_final, "t_final", low=0.0, low_open=True)
    dm = DependentModel(params)
    dof = degrees_of_freedom(dm)
    act = actuation_analysis(dm)
    checks = {
        "q_alt": check_minimal_coordinates(["y1", "th1", "y2", "th3"], dm),
        "q_red": check_minimal_coordinates(["y1", "th1", "th2", "s"], dm),
    }
    results: dict[str, Any] = {
        "multipliers": [
            {"name": n, "unit": u, "meaning": m}
            for n, u, m in zip(MULTIPLIERS, MULTIPLIER_UNITS, MULTIPLIER_MEANINGS, strict=True)
        ],
        "dof": {"dof": dof.dof, "ranks": list(dof.ranks), "gruebler": dof.gruebler},
        "actuation": {
            "n": act.n, "p": act.p, "actuators": list(act.actuators),
            "disturbances": list(act.disturbances), "underactuated": act.underactuated,
        },
        "minimal_coordinates": {
            k: {"coords": list(v.coords), "valid": v.valid,
                "unrecoverable": list(v.unrecoverable), "message": v.message}
            for k, v in checks.items()
        },
    }
    objects: dict[str, Any] = {"seed": None, "reduced": None, "runs": None, "dof": dof,
                               "actuation": act, "checks": checks}
    reference = dict(zip(("y1", "th1", "th2"), REPORT["equilibria"][0], strict=True))
    t_eval = np.arange(0.0, np.floor(t_final) + 1.0, 1.0)
    t_eval = t_eval[t_eval <= t_final]
    try:
        free = CraneModel(params)
        start = _choose(free, find_equilibria(free), reference, "4-DOF model (s free)")
        distance = start.distance
        x0 = np.concatenate([start.q, np.zeros(4)])
        runs = compare_stabilizations(dm, (0.0, t_final), x0, seed_inputs(), t_eval=t_eval)
        seed = runs["baumgarte"]["result"]
        reduced = run(CraneModel(params), (0.0, t_final), x0, seed_inputs(), t_eval=t_eval,
                      method="DOP853", rtol=1e-10, atol=1e-10)
    except SECTION_ERRORS as err:
        results["seed_scenario"] = _not_computed(err)
        return results, objects
    agreement = {}
    for c in ("y1", "th1", "th2", "s"):
        span = float(np.ptp(reduced[c])) or 1.0
        agreement[c] = float(np.max(np.abs(seed[c] - reduced[c])) / span)
    results.update({
        "seed_scenario": seed_scenario_results(params, result=seed),
        "t_final": t_final,
        "initial_state": x0.tolist(),
        "initial_state_scaled_distance": distance,
        "stabilization": {
            k: {kk: v for kk, v in r.items() if kk != "result"} for k, r in runs.items()
        },
        "reduced_vs_dependent_max_rel_error": agreement,
    })
    objects.update({"seed": seed, "reduced": reduced, "runs": runs})
    return results, objects


# ---------------------------------------------------------------------- Markdown


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _fmt(x: float, digits: int = 6, scale: float | None = None) -> str:
    return fmt(x, digits, scale)


def _fmt_c(z: complex) -> str:
    return fmt_complex(z, 4)


def _tuple(values, digits: int = 6, scale: float | None = None) -> str:
    return "(" + ", ".join(_fmt(v, digits, scale) for v in values) + ")"


def _matrix_rows(ours: np.ndarray, printed: np.ndarray, scale: float) -> list[list[str]]:
    def row(values) -> str:
        return " ".join(f"{fixed(v / scale, 4):>8}" for v in values)

    return [[row(ours[i]), row(printed[i])] for i in range(ours.shape[0])]


class _Context:
    """What the Markdown writer needs to word every comparison: the claims so far,
    and why the printed values may not be like for like."""

    def __init__(self, params: CraneParams, p2: dict) -> None:
        defaults = CraneParams().as_dict()
        self.overrides = {k: v for k, v in params.as_dict().items() if defaults.get(k) != v}
        self.defaults = defaults
        self.claims: list[Claim] = []
        self.moved = bool(p2["operating_point"]["moved"])
        self.params_unlike = (
            "other parameters, " + ", ".join(f"{k} = {v:g}" for k, v in self.overrides.items())
            if self.overrides else ""
        )

    def unlike(self, at_operating_point: bool = False) -> str:
        reasons = [self.params_unlike] if self.params_unlike else []
        if at_operating_point and self.moved:
            reasons.append("another equilibrium branch")
        return "; ".join(reasons)

    def say(self, claim: Claim) -> str:
        self.claims.append(claim)
        return claim.text


def _header(ctx: _Context) -> list[str]:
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


def _problem2_markdown(res: dict, obj: dict, figs: dict[str, str], ctx: _Context) -> str:
    model = obj["model"]
    lin = obj["linear"]
    say = ctx.say
    unlike = ctx.unlike()
    unlike_op = ctx.unlike(at_operating_point=True)
    out = ["## Problem 2 (s locked at s0)", ""]
    out += [
        "### 2.1a Buoyancy stiffness",
        "",
        _table(["quantity", "ours", "report"], [["kw [N/m]", _fmt(res["kw"]), "3.2e+07"]]),
        "",
        say(compare("2.1a kw", "problem2.kw", res["kw"], REPORT["kw"], half_unit(3.2e7),
                    "N/m", "2.1a buoyancy stiffness kw", _fmt(res["kw"]), "3.2e7",
                    unlike)),
        "",
    ]
    out += ["### 2.1b All equilibria (M = 0, th1 in [-pi/2, pi/2], th2 in [-pi, pi])", ""]
    rows = []
    scale_q = max(1.0, float(np.max(np.abs([e.q for e in obj["equilibria"]]))))
    tol_q = print_tolerance(6)
    for e in obj["equilibria"]:
        listed = [r for r in REPORT["equilibria"]
                  if np.max(np.abs(np.subtract(e.q, r))) <= tol_q]
        printed = _tuple(listed[0]) if listed else "not listed"
        rows.append([_fmt(e.q[0], 6, scale_q), _fmt(e.q[1], 6, scale_q),
                     _fmt(e.q[2], 6, scale_q), f"{e.residual:.2e}", e.verdict, printed])
    out += [
        _table(["y1 [m]", "th1 [rad]", "th2 [rad]", "residual [N, N m]", "stability",
                "report (y1, th1, th2)"], rows),
        "",
    ]
    n_listed = sum(1 for r in rows if r[-1] != "not listed")
    out += [
        say(compare("2.1b count", "problem2.equilibria", [len(obj["equilibria"])],
                    [len(REPORT["equilibria"])], 0.0, "",
                    "2.1b number of equilibria in the box", str(len(obj["equilibria"])),
                    str(len(REPORT["equilibria"])), unlike))
        + f" {n_listed} of ours match a printed one to its 6 decimals, "
        f"{len(obj['equilibria']) - n_listed} are not in the report's list.",
        "",
    ]
    for i, m in enumerate(res["printed_equilibria"]):
        near = [m["nearest"][c] for c in model.coords]
        worst = (f"largest deviation {m['tol_ratio']:.3g} of its coordinate's tolerance "
                 f"({REPORT_TOL} of the search box width)")
        if m["counterpart"]:
            kind = "stable" if m["nearest"]["stable"] else "unstable"
            text = (f"The printed equilibrium {_tuple(m['printed'])} has a counterpart in "
                    f"this run, {_tuple(near, 6, 1.0)} ({kind}), at scaled distance "
                    f"{m['scaled_distance']:.3g}: {worst}, <= 1.")
        else:
            text = (f"The printed equilibrium {_tuple(m['printed'])} has no counterpart for "
                    f"these parameters (branch lost): the nearest equilibrium, "
                    f"{_tuple(near, 6, 1.0)}, is at scaled distance {m['scaled_distance']:.3g}: "
                    f"{worst}, > 1.")
        claim = compare(f"2.1b printed equilibrium {i + 1}",
                        f"problem2.printed_equilibria.{i}.tol_ratio",
                        [m["tol_ratio"]], [0.0], 1.0, "", "", "", "")
        ctx.claims.append(Claim(**{**claim.as_dict(), "text": text}))
        out += [text, ""]
    out += [
        say(compare("2.2a residual", "problem2.residual_at_printed_point",
                    res["residual_at_printed_point"], 2.49e-8, half_unit(2.49e-8), "N m",
                    "2.2a residual norm of the static equations at the printed, rounded "
                    "point", f"{res['residual_at_printed_point']:.3g}", "2.49e-8", unlike))
        + " Residuals in the table are at the unrounded solutions.",
        "",
    ]
    if "fig2_1" in figs:
        out += [f"![Figure 2.1: equilibrium configurations]({figs['fig2_1']})", ""]
    op = res["operating_point"]
    out += [f"### 2.2b Linearization at q_e = {_tuple(lin.q0)}", "",
            f"Operating point: {op['rule']}.", ""]
    out += [
        say(compare("2.2b operating point", "problem2.linearization.q0", lin.q0,
                    REPORT["equilibria"][0], tol_q, "", "2.2b operating point (y1, th1, th2)",
                    _tuple(lin.q0), _tuple(REPORT["equilibria"][0]), unlike)),
        "",
    ]
    if op["moved"]:
        out += [f"**The operating point moved to another branch:** {op['reason']} (scaled "
                f"distance {op['scaled_distance']:.3g}), so the matrices, eigenvalues and modes "
                "below describe another pose than the printed ones.", ""]
    for name, scale, unit in (("M", 1e9, "1e9"), ("D", 1e10, "1e10"), ("K", 1e10, "1e10")):
        ours, printed = getattr(lin, name), REPORT[name]
        out += [f"{name}_l / {unit}:", "",
                _table(["ours", "report"], _matrix_rows(ours, printed, scale)), ""]
        claim = compare(f"2.2b {name}_l", f"problem2.linearization.{name}", ours / scale,
                        printed / scale, print_tolerance(4), "",
                        f"2.2b {name}_l / {unit} to the printed 4 decimals", "(table)",
                        "(table)", unlike_op, scale=scale)
        text = claim.text
        if not claim.agrees:
            bad = np.argwhere(np.abs(ours / scale - printed / scale) > print_tolerance(4))
            notes = []
            for i, j in bad:
                v, p = ours[i, j] / scale, printed[i, j] / scale
                how = ("truncated, not rounded" if abs(np.trunc(v * 1e4) / 1e4 - p) < 1e-12
                       else "not a rounding of ours")
                notes.append(f"entry ({i + 1}, {j + 1}): ours {fmt(v, 6, 1.0)}, printed {p:.4f} "
                             f"({how})")
            text = text[:-1] + "; " + "; ".join(notes) + "."
        ctx.claims.append(Claim(**{**claim.as_dict(), "text": text}))
        out += [text, ""]
    s_m = np.array([clean_zero(v, 1.0) for v in lin.S[:, model.inputs.index("M")]])
    out += [
        say(compare("2.2b S_l", "problem2.linearization.S", s_m, [0.0, -1.0, 1.0], 1e-9, "",
                    "2.2b S_l for input M", str(s_m.tolist()), "[0, -1, 1]", unlike_op)),
        "",
    ]
    eig = obj["eig"]
    order = sorted(range(len(eig.eigenvalues)),
                   key=lambda k: (eig.eigenvalues[k].real, -eig.eigenvalues[k].imag))
    printed = sorted(REPORT["eigenvalues"], key=lambda z: (z.real, -z.imag))
    out += ["### 2.2c Eigenvalues", ""]
    out += [
        _table(
            ["ours [1/s]", "report [1/s]", "wn [rad/s]", "zeta"],
            [[_fmt_c(eig.eigenvalues[k]), _fmt_c(r), f"{eig.wn[k]:.4f}",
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
        out += [say(compare(f"2.2c eigenvalue {k + 1}", f"problem2.eigenvalues.{k}", z, r,
                            print_tolerance(4), "1/s", "2.2c eigenvalue", _fmt_c(z),
                            _fmt_c(r), unlike_op))
                + (f" (ours to 5 decimals: {fmt_complex(z, 5)})" if z.imag > 0 else ""), ""]
    modes = obj["modes"]
    out += ["### 2.2d Undamped modes", ""]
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
    out += [
        _table(["mode", "w ours [rad/s]", "w report [rad/s]", "f ours [Hz]", "f report [Hz]",
                "shape ours [m, rad, rad]", "shape report", "dominant body (kinetic energy)"],
               rows),
        "",
        "Shapes are normalized to max |.| = 1 with the largest entry +1. The dominant body "
        "carries the largest share of the mode's kinetic energy (boat, arm, rod with "
        "load), which compares like with like.",
        "",
    ]
    for i in range(model.n):
        out += [say(compare(f"2.2d frequency {i + 1}", f"problem2.undamped_frequencies.{i}",
                            modes.omega[i], REPORT["frequencies"][i], print_tolerance(4),
                            "rad/s", f"2.2d undamped frequency of mode {i + 1}",
                            f"{modes.omega[i]:.4f}", f"{REPORT['frequencies'][i]:.4f}",
                            unlike_op)), ""]
        shape, printed_shape = modes.shapes[:, i], np.array(REPORT["mode_shapes"][i])
        claim = compare(f"2.2d shape {i + 1}", f"problem2.mode_shapes.{i}", shape,
                        printed_shape, print_tolerance(3), "", f"2.2d shape of mode {i + 1}",
                        rows[i][5], rows[i][6], unlike_op)
        text = claim.text
        if not claim.agrees and np.max(np.abs(-shape - printed_shape)) <= print_tolerance(3):
            text = text[:-1] + "; the printed shape is ours times -1 (a mode's sign is " \
                "arbitrary: the same mode)."
        ctx.claims.append(Claim(**{**claim.as_dict(), "text": text}))
        out += [text, ""]
    if "fig2_2" in figs:
        out += [f"![Figure 2.2: undamped mode shapes]({figs['fig2_2']})", ""]
    asym = obj["asymptotes"]
    out += ["### 2.2e-g FRF from M to y1", ""]
    if "fig2_3" in figs:
        out += [f"![Figure 2.3: FRF M -> y1]({figs['fig2_3']})", ""]
    low, high = res["frf"]["slopes_db_per_decade"]
    fit_low, fit_high = res["frf"]["fitted_slopes_db_per_decade"]
    out += [
        _table(
            ["asymptote", "ours [dB/decade]", "fitted on [0.01, 10] rad/s [dB/decade]",
             "report [dB/decade]"],
            [["low frequency", fixed(low, 0), fixed(fit_low, 1), "0"],
             ["high frequency", fixed(high, 0), fixed(fit_high, 1), "-40"]],
        ),
        "",
        say(compare("2.2g low slope", "problem2.frf.slopes_db_per_decade.0", low, 0.0, 0.5,
                    "dB/decade", "2.2g low-frequency asymptote", fixed(low, 0), "0",
                    unlike_op)),
        "",
        say(compare("2.2g high slope", "problem2.frf.slopes_db_per_decade.1", high, -40.0,
                    0.5, "dB/decade", "2.2g high-frequency asymptote", fixed(high, 0),
                    "-40", unlike_op)),
        "",
        say(compare("2.2g fitted low slope", "problem2.frf.fitted_slopes_db_per_decade.0",
                    fit_low, 0.0, 2.0, "dB/decade",
                    "2.2g slope fitted at the low end of the report's grid (0.01 rad/s)",
                    fixed(fit_low, 1), "0", unlike_op)),
        "",
        f"Static gain |K^-1 S| = {abs(asym.static_gain[0, 0]):.4g} m/(N m); largest |H| on "
        f"the grid {max(res['frf']['abs_damped']):.4g} m/(N m) (damped).",
        "",
    ]
    sens = obj["sensitivities"]
    out += ["### 2.2h Sensitivity of the natural frequencies (p / w) dw/dp", ""]
    if sens is None:
        out += [f"Not computed for these parameters: "
                f"{res['frequency_sensitivities']['not_computed']}.", ""]
    else:
        out += [
            _table(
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
            expected = {"kw": 1.0, "k1": 1.0, "m1": -1.0, "m2": -1.0, "m3": -1.0,
                        "J1": -1.0, "J2": -1.0}.get(p)
            if expected is None:
                continue
            ours = np.sign(sens.normalized[i])
            words = ", ".join(
                f"{'raises' if v > 0 else 'lowers'} mode {k + 1} ({sens.dominant[k]})"
                for k, v in enumerate(sens.normalized[i]))
            claim = compare(f"2.2h sign {p}", f"problem2.frequency_sensitivities.normalized.{i}",
                            ours, np.full(ours.shape, expected), 0.0, "",
                            f"2.2h sign of (p/w) dw/dp for {p}", str(ours.astype(int).tolist()),
                            str(np.full(ours.shape, int(expected)).tolist()), unlike_op,
                            transform="sign")
            text = claim.text[:-1] + f": increasing {p} {words}."
            ctx.claims.append(Claim(**{**claim.as_dict(), "text": text}))
            out += [f"- {text}"]
        out += [""]
    inverse = res["wave_forces_2_3"]
    out += ["### 2.3 Wave forces from the measured boat motion", ""]
    if "not_computed" in inverse:
        out += [f"Not computed for these parameters: {inverse['not_computed']}.", ""]
    else:
        rows = []
        units = {"Fw1": "N", "Fw2": "N", "th2": "rad"}
        claims = []
        for sig, items in inverse["table"].items():
            for key, v in items.items():
                unit = {"period": "s", "frequency": "rad/s"}.get(key, units[sig])
                rows.append([sig, key, unit, f"{v['ours']:.5g}", f"{v['report']:.5g}"])
                tol = print_tolerance(3) if key == "frequency" else half_unit(v["report"])
                claims.append(compare(f"2.3 {sig} {key}",
                                      f"problem2.wave_forces_2_3.table.{sig}.{key}.ours",
                                      v["ours"], v["report"], tol, unit, f"2.3 {sig} {key}",
                                      f"{v['ours']:.5g}", f"{v['report']:.5g}", unlike))
        out += [
            "y1 = 1.55 + 1.16 sin(0.2 t - pi/4), th1 = -0.06 + 0.09 sin(0.2 t + pi/6) "
            "(offsets reconstructed: docs/parameters.md), th2(0) = -0.0623, th2'(0) = "
            "-0.0011, M = 0, s locked. th2 is integrated from its own row of the model, "
            "not from (2.34) (docs/errata.md); the boat rows then give (Fw1, Fw2). Means "
            "are time averages over [0, 300] s, amplitudes half peak-to-peak, periods the "
            "spacing of upward zero crossings.",
            "",
            _table(["signal", "statistic", "unit", "ours", "report"], rows),
            "",
        ]
        out += [f"- {say(c)}" for c in claims] + [""]
    if "fig2_4" in figs:
        out += [f"![Figure 2.4: wave forces and th2]({figs['fig2_4']})", ""]
    ff = obj["free_first"]
    scale4 = max(1.0, float(np.max(np.abs([e.q for e in obj["free_equilibria"]]))))
    out += [
        "### The 4-DOF model (s free, all inputs zero)",
        "",
        _table(
            ["y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "residual [N, N m]", "stability"],
            [[_fmt(e.q[0], 6, scale4), _fmt(e.q[1], 6, scale4), _fmt(e.q[2], 6, scale4),
              _fmt(e.q[3], 6, scale4), f"{e.residual:.2e}", e.verdict]
             for e in obj["free_equilibria"]],
        ),
        "",
    ]
    if ff is None:
        out += [f"No eigenvalues: {res['free_s']['not_computed']}.", ""]
    else:
        out += ["Eigenvalues [1/s] at the stable equilibrium nearest the Problem 2 operating "
                f"point (scaled distance {res['free_s']['scaled_distance']:.3g}): "
                + ", ".join(_fmt_c(z) for z in ff.eigenvalues), ""]
    return "\n".join(out)


def _problem1_markdown(res: dict, obj: dict, figs: dict[str, str], ctx: _Context) -> str:
    say = ctx.say
    unlike = ctx.unlike()
    out = ["## Problem 1 (s free, dependent coordinates)", ""]
    dof, act, checks = obj["dof"], obj["actuation"], obj["checks"]
    out += [
        "### 1.1, 1.8, 1.9 Structure",
        "",
        _table(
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
        say(compare("1.1 dof", "problem1.dof.dof", dof.dof, 4, 0.0, "", "1.1 degrees of "
                    "freedom", str(dof.dof), "4")),
        "",
        say(compare("1.8 actuators", "problem1.actuation.p", act.p, 2, 0.0, "",
                    "1.8 number of actuated inputs", str(act.p), "2")),
        "",
    ]
    seed = res["seed_scenario"]
    t_final = res.get("t_final", 300.0)
    out += [f"### 1.7 Seed scenario ({t_final:g} s, Baumgarte alpha = 10, beta = 1)", ""]
    if "not_computed" in seed:
        out += [f"Not computed for these parameters: {seed['not_computed']}.", ""]
        return "\n".join(out)
    out += [
        "Start at rest at the 4-DOF operating point "
        f"{_tuple(res['initial_state'][:4])} (y1, th1, th2, s; scaled distance "
        f"{res['initial_state_scaled_distance']:.3g} from the printed Problem 2 pose); wave "
        "forces Fw1 = 1e8 sin^2(0.1 t + pi/4), Fw2 = 1e8 sin^2(0.1 t); M and F ramp to "
        "8e7 N m and 1e7 N over [15, 50] s (th2 unwrapped; docs/parameters.md).",
        "",
        _table(
            [f"at t = {t_final:g} s", "y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "xP [m]",
             "yP [m]"],
            [["value"] + [_fmt(seed[k][-1]) for k in ("y1", "th1", "th2", "s", "xP", "yP")]],
        ),
        "",
        _table(
            ["stabilization", "max abs(h) [m, rad]", "RHS evaluations", "wall time [s]"],
            [[k, f"{r['max_abs_h']:.2e}", r["nfev"], f"{r['wall_time_s']:.3f}"]
             for k, r in res["stabilization"].items()],
        ),
        "",
        say(compare("1.7 drift caption", "problem1.stabilization.baumgarte.max_abs_h",
                    np.log10(res["stabilization"]["baumgarte"]["max_abs_h"]), -5.0, 0.5, "",
                    "1.7 order of magnitude (log10) of max |h| with Baumgarte (10, 1), "
                    "against the caption of Fig. 1.3",
                    f"{np.log10(res['stabilization']['baumgarte']['max_abs_h']):.1f}", "-5",
                    unlike, transform="log10"))
        + " The text of 1.7 says O(1e-6) instead.",
        "",
        "Reduced (y1, th1, th2, s) against dependent (9 coordinates) simulation, max error "
        "relative to the range of each coordinate: "
        + ", ".join(f"{k} {v:.1e}" for k, v in res["reduced_vs_dependent_max_rel_error"].items()),
        "",
        "Multipliers (sign convention of (1.85), W^T = dh/dq; the report swaps lambda4 "
        "and lambda5):",
        "",
        _table(["multiplier", "unit", "meaning", f"at t = {t_final:g} s"],
               [[m["name"], m["unit"], m["meaning"], f"{seed['lambda'][i][-1]:.4g}"]
                for i, m in enumerate(res["multipliers"])]),
        "",
    ]
    for key, caption in (("fig1_1", "coordinates"), ("fig1_2", "Lagrange multipliers"),
                         ("fig1_3", "constraint violations")):
        if key in figs:
            out += [f"![Figure {key[3]}.{key[5]}: {caption}]({figs[key]})", ""]
    return "\n".join(out)


def _differences_markdown(p1: dict, p2: dict, ctx: _Context) -> str:
    """Where our results differ from what the report prints: the claims that differ,
    then the report's equation errors, which do not depend on the numbers."""
    w_max = float(np.nanmax(p2["undamped_frequencies"]))
    ctx.claims.append(compare(
        "1.7 alpha", "problem2.undamped_frequencies", w_max, 50.0, half_unit(50.0), "rad/s",
        "1.7 alpha = 10 is called omega0/5, omega0 the largest system frequency (so "
        "omega0 = 50 rad/s); the largest undamped frequency of the Problem 2 model",
        f"{w_max:.4f}", "50", ctx.unlike(at_operating_point=True)))
    differing = [c for c in ctx.claims if not c.agrees]
    items = [c.text for c in differing]
    items += [
        "1.7: lambda4 belongs to h4 = th3 - th2 (a torque), lambda5 to h5 (a force normal "
        "to the sliding axis); the report swaps them. (1.104) prints the block "
        "[M W; W^T 0], which flips every multiplier's sign against (1.85); we solve "
        "[M -W; W^T 0].",
        "1.9: (1.108)-(1.109) use l2 for l1 and drop a sign; our check of q_alt = (y1, "
        f"th1, y2, th3): {p1['minimal_coordinates']['q_alt']['message']}.",
        "2.3: (2.34) multiplies y1_dot where y1_ddot belongs and drops M; we integrate th2 "
        "from the model's own row.",
    ]
    return "\n".join(["## Where we differ from the printed report", "",
                      f"{len(differing)} of the {len(ctx.claims)} computed comparisons of this "
                      "report differ from the printed values (listed here); the report's "
                      "equation errors follow.", ""]
                     + [f"- {it}" for it in items]) + "\n"


def _save(fig, out: Path, name: str) -> str:
    path = out / "figures" / f"{name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")

    plt.close(fig)
    return f"figures/{name}.png"


def _problem2_figures(obj: dict, out: Path) -> dict[str, str]:

    figs = {}
    figs["fig2_1"] = _save(plots.plot_equilibria(obj["model"], obj["equilibria"]), out, "fig2_1")
    figs["fig2_2"] = _save(plots.plot_mode_shapes(obj["modes"]), out, "fig2_2")
    figs["fig2_3"] = _save(
        plots.plot_frf(
            obj["frf_damped"], obj["frf_undamped"], labels=["damped", "undamped (D = 0)"],
            resonances=obj["modes"].omega, asymptotes=obj["asymptotes"],
        ),
        out,
        "fig2_3",
    )
    if "not_computed" not in obj["inverse"]:

        figs["fig2_4"] = _save(plot_wave_forces(obj["inverse"]), out, "fig2_4")
    return figs


def _problem1_figures(obj: dict, out: Path) -> dict[str, str]:
    if obj["seed"] is None:
        return {}

    figs = plot_seed_figures(obj["seed"])
    return {f"fig1_{i + 1}": _save(f, out, f"fig1_{i + 1}") for i, f in enumerate(figs)}


#: Units of the entries of results.json, by dotted path (``*`` for every list item or
#: key). Entries not listed are dimensionless (counts, flags, names, ratios).
UNITS: dict[str, str] = {
    "params": "SI (see docs/parameters.md: kg, kg m^2, m, N/m, N s/m, N m s/rad, m/s^2)",
    "wall_time_s": "s",
    "problem1.initial_state": "m, rad, rad, m, m/s, rad/s, rad/s, m/s",
    "problem1.t_final": "s",
    "animation.wall_time_s": "s",
    "animation.speed": "simulated s per s",
    "animation.fps": "1/s",
    "problem1.seed_scenario.t": "s",
    "problem1.seed_scenario.y1": "m",
    "problem1.seed_scenario.th1": "rad",
    "problem1.seed_scenario.th2": "rad",
    "problem1.seed_scenario.s": "m",
    "problem1.seed_scenario.xP": "m",
    "problem1.seed_scenario.yP": "m",
    "problem1.seed_scenario.lambda": "N, N, N, N m, N (lambda_x1, lambda_Ax, lambda_Ay, "
                                     "lambda_th, lambda_n)",
    "problem1.seed_scenario.h_norm_max": "m (h4 in rad)",
    "problem1.seed_scenario.wall_time_s": "s",
    "problem1.stabilization.*.max_abs_h": "m (h4 in rad)",
    "problem1.stabilization.*.max_abs_hdot": "m/s (h4 in rad/s)",
    "problem1.stabilization.*.wall_time_s": "s",
    "problem2.kw": "N/m",
    "problem2.equilibria.*.y1": "m",
    "problem2.equilibria.*.th1": "rad",
    "problem2.equilibria.*.th2": "rad",
    "problem2.equilibria.*.residual": "N, N m (norm of the static force)",
    "problem2.operating_point.q": "m, rad, rad",
    "problem2.linearization.q0": "m, rad, rad",
    "problem2.linearization.M": "kg, kg m, kg m^2 (rows/columns y1, th1, th2)",
    "problem2.linearization.D": "N s/m, N s, N m s/rad",
    "problem2.linearization.K": "N/m, N, N m/rad",
    "problem2.linearization.S": "m/m = 1, rad (generalized force per N m of M)",
    "problem2.eigenvalues": "1/s ([re, im] pairs)",
    "problem2.natural_frequencies": "rad/s",
    "problem2.undamped_frequencies": "rad/s",
    "problem2.mode_shapes": "m, rad, rad (normalized to max |.| = 1)",
    "problem2.frf.w": "rad/s",
    "problem2.frf.abs_undamped": "m/(N m)",
    "problem2.frf.abs_damped": "m/(N m)",
    "problem2.frf.slopes_db_per_decade": "dB/decade",
    "problem2.frf.fitted_slopes_db_per_decade": "dB/decade",
    "problem2.frf.static_gain": "m/(N m)",
    "problem2.residual_at_printed_point": "N, N m",
    "problem2.frequency_sensitivities.omega": "rad/s",
    "problem2.frequency_sensitivities.absolute": "rad/s per unit of the parameter",
    "problem2.wave_forces_2_3.table.Fw1": "N (period s, frequency rad/s)",
    "problem2.wave_forces_2_3.table.Fw2": "N (period s, frequency rad/s)",
    "problem2.wave_forces_2_3.table.th2": "rad",
    "problem2.free_s.equilibria.*.s": "m",
    "problem2.free_s.eigenvalues": "1/s ([re, im] pairs)",
}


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
        :mod:`crane_lti.report.control`; the command line runs ``"full"`` by default).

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
    figs = {}
    if figures:
        figs.update(_problem1_figures(obj1, out))
        figs.update(_problem2_figures(obj2, out))
    ctx = _Context(params, p2)
    md = _header(ctx)
    if animate and obj1["seed"] is not None:
        tic = time.perf_counter()
        obj1["seed"].animate(out / "seed_scenario.gif", fps=10, speed=10.0)

        results["animation"] = {"path": "seed_scenario.gif", "fps": 10, "speed": 10.0,
                                "frames": len(frame_times(obj1["seed"].t, 10, 10.0)),
                                "wall_time_s": time.perf_counter() - tic}
        md += ["Animation of the seed scenario (10 s of simulated time per second): "
               "[seed_scenario.gif](seed_scenario.gif).", ""]
    md += [
        _problem1_markdown(p1, obj1, figs, ctx),
        "",
        _problem2_markdown(p2, obj2, figs, ctx),
        "",
        _differences_markdown(p1, p2, ctx),
    ]
    units = UNITS
    if control != "off":

        results["control"], md_control, units = control_section(params, control, out, _save,
                                                                  UNITS, figures)
        md += ["", md_control]
    results["overrides"] = ctx.overrides
    results["claims"] = [c.as_dict() for c in ctx.claims]
    results["units"] = units
    results["wall_time_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(_json_clean(results), indent=1))
    (out / "report.md").write_text("\n".join(md) + "\n")
    return results


def seed_scenario_results(params=None, result=None) -> dict:
    """The seed scenario of section 1.7 as plain JSON-able data (``problem1.seed_scenario``).

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).
    result : SimulationResult, optional
        An existing :func:`crane_lti.cases.scenarios.seed_scenario_simulation` result to
        convert (default: run it).

    Returns
    -------
    dict
        ``t`` (0 to 300 s every 1 s), ``y1``, ``th1``, ``th2`` (unwrapped), ``s``,
        ``xP``, ``yP``, ``lambda`` (5 lists, order of ``MULTIPLIERS``),
        ``h_norm_max`` (max over time of the Euclidean norm of h), ``rhs_evals``,
        ``wall_time_s``.
    """

    res = seed_scenario_simulation(params) if result is None else result
    d = {k: res[k].tolist() for k in ("y1", "th1", "th2", "s", "xP", "yP")}
    return {
        "t": res.t.tolist(),
        **d,
        "lambda": [res.lam[:, i].tolist() for i in range(5)],
        "h_norm_max": float(np.max(res.h_norm)),
        "rhs_evals": int(res.stats.nfev),
        "wall_time_s": float(res.stats.wall_time_s),
    }
