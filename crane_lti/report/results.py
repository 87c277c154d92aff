"""The computed results of the report's Problems 1 and 2 (``problem1``, ``problem2`` of
results.json) and the result objects the figures and the Markdown sections are drawn from.

This module gathers results computed elsewhere in the package into JSON-able
dictionaries; it computes no physics of its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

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
from crane_lti.report.printed import REPORT
from crane_lti.simulation.front import simulate
from crane_lti.simulation.options import SimOptions

__all__ = [
    "OPERATING_POINT_RULE",
    "REPORT_TOL",
    "problem1_results",
    "problem2_results",
    "seed_scenario_results",
]

#: Frequency grid of the FRF in results.json [rad/s].
FRF_GRID = np.logspace(-2, 1, 400)
SENSITIVITY_PARAMS = ("kw", "k1", "b", "m1", "J1", "m2", "J2", "mL")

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
#: The model of Problem 2, as named in the messages.
_LOCKED = "Problem 2 model (s locked)"
_FREE = "4-DOF model (s free)"


def _c(z) -> list[float]:
    return [float(np.real(z)), float(np.imag(z))]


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


# ---------------------------------------------------------------------- Problem 2


def _operating_point(model: CraneModel, eqs: Sequence):
    """The operating point (2.2b) and each printed equilibrium's match (2.1b)."""
    printed_ref = [dict(zip(model.coords, r, strict=True)) for r in REPORT["equilibria"]]
    op = _choose(model, eqs, printed_ref[0], _LOCKED)
    matches = []
    for r, ref in zip(REPORT["equilibria"], printed_ref, strict=True):
        near = _choose(model, eqs, ref, _LOCKED, stable_only=False)
        matches.append({"printed": [float(v) for v in r], "nearest": near.equilibrium.as_dict(),
                        **_match_dict(near), "counterpart": not near.moved})
    return op, matches


def _operating_point_dict(op) -> dict:
    return {
        "rule": OPERATING_POINT_RULE,
        "q": op.equilibrium.q.tolist(),
        **_match_dict(op),
        "reason": _branch_reason(op) if op.moved else "",
    }


def _sensitivities(model: CraneModel, first) -> tuple[Any, dict]:
    """The frequency sensitivities (2.2h) and their JSON form (or why not computed)."""
    try:
        sens = frequency_sensitivities(model, first, params=SENSITIVITY_PARAMS)
    except SECTION_ERRORS as err:
        return None, _not_computed(err)
    return sens, {
        "params": list(sens.params),
        "omega": sens.omega.tolist(),
        "normalized": sens.normalized.tolist(),
        "absolute": sens.absolute.tolist(),
        "equilibrium_resolved": sens.resolved,
    }


def _free_s(params: CraneParams, model: CraneModel, first) -> tuple[list, Any, dict]:
    """The 4-DOF model's equilibria and the eigenvalues at the one nearest ``first``."""
    free = CraneModel(params)
    free_eqs = find_equilibria(free)
    ref = dict(zip(model.coords, first.q, strict=True))
    try:
        free_op = _choose(free, free_eqs, ref, _FREE)
        free_first = free_op.equilibrium
        free_res = {
            "eigenvalues": [_c(z) for z in free_first.eigenvalues],
            "reference_equilibrium": free_first.as_dict(),
            "scaled_distance": free_op.distance,
        }
    except OperatingPointError as err:
        free_first, free_res = None, _not_computed(err)
    free_res["equilibria"] = [e.as_dict() for e in free_eqs]
    return free_eqs, free_first, free_res


def _wave_forces(params: CraneParams, wave_dt: float) -> dict:
    """Section 2.3 (or why not computed)."""
    try:
        return problem2_3_results(params, dt=wave_dt)
    except SECTION_ERRORS as err:
        return _not_computed(err)


def _linearization_dict(model: CraneModel, first) -> dict:
    lin = first.linear
    return {
        "q0": first.q.tolist(),
        "M": lin.M.tolist(),
        "D": lin.D.tolist(),
        "K": lin.K.tolist(),
        "S": lin.S[:, model.inputs.index("M")].tolist(),
        "S_all": {name: lin.S[:, j].tolist() for j, name in enumerate(model.inputs)},
    }


def _modal_dict(model: CraneModel, eig, modes) -> dict:
    return {
        "eigenvalues": [_c(z) for z in eig.eigenvalues],
        "natural_frequencies": eig.wn.tolist(),
        "damping_ratios": eig.zeta.tolist(),
        "undamped_frequencies": modes.omega.tolist(),
        "mode_shapes": [modes.shapes[:, i].tolist() for i in range(model.n)],
        "mode_dominant": list(modes.dominant),
    }


def _frf_dict(damped, undamped, asym) -> dict:
    fitted = damped.fitted_slopes()
    return {
        "w": FRF_GRID.tolist(),
        "abs_undamped": np.abs(undamped.H[0, 0]).tolist(),
        "abs_damped": np.abs(damped.H[0, 0]).tolist(),
        "slopes_db_per_decade": [float(asym.low_slope[0, 0]), float(asym.high_slope[0, 0])],
        "fitted_slopes_db_per_decade": [float(fitted[0][0, 0]), float(fitted[1][0, 0])],
        "static_gain": float(asym.static_gain[0, 0]),
    }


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
    op, matches = _operating_point(model, eqs)
    first = op.equilibrium
    lin = first.linear
    eig, modes = eigen_analysis(lin), undamped_modes(lin)
    damped = frf(lin, "M", "y1", FRF_GRID, damped=True)
    undamped = frf(lin, "M", "y1", FRF_GRID, damped=False)
    asym = asymptotes(lin, "M", "y1", damped=True)
    sens, sens_res = _sensitivities(model, first)
    free_eqs, free_first, free_res = _free_s(params, model, first)
    printed_res, _ = equilibrium_residual(model, REPORT["equilibria"][0])
    inverse = _wave_forces(params, wave_dt)
    results = {
        "kw": kw,
        "equilibria": [e.as_dict() for e in eqs],
        "printed_equilibria": matches,
        "operating_point": _operating_point_dict(op),
        "linearization": _linearization_dict(model, first),
        **_modal_dict(model, eig, modes),
        "frf": _frf_dict(damped, undamped, asym),
        "residual_at_printed_point": printed_res,
        "frequency_sensitivities": sens_res,
        "wave_forces_2_3": inverse,
        "free_s": free_res,
    }
    objects = {
        "model": model, "equilibria": eqs, "first": first, "linear": lin, "eig": eig,
        "modes": modes, "frf_damped": damped, "frf_undamped": undamped, "asymptotes": asym,
        "sensitivities": sens, "free_equilibria": free_eqs, "free_first": free_first,
        "inverse": inverse,
    }
    return results, objects


# ---------------------------------------------------------------------- Problem 1


def _structure(dm: DependentModel) -> tuple[dict, dict]:
    """Sections 1.1, 1.8, 1.9: the multipliers, DOF, actuation and minimal coordinates."""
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
    return results, objects


def _seed_runs(params: CraneParams, dm: DependentModel, t_final: float) -> dict:
    """The seed scenario by each stabilization and by the reduced model, from rest at the
    4-DOF operating point.

    Raises
    ------
    OperatingPointError, ConvergenceError, SimulationError, ValueError
        If there is no start or a simulation fails.
    """
    reference = dict(zip(("y1", "th1", "th2"), REPORT["equilibria"][0], strict=True))
    t_eval = np.arange(0.0, np.floor(t_final) + 1.0, 1.0)
    t_eval = t_eval[t_eval <= t_final]
    free = CraneModel(params)
    start = _choose(free, find_equilibria(free), reference, _FREE)
    x0 = np.concatenate([start.q, np.zeros(4)])
    runs = compare_stabilizations(dm, (0.0, t_final), x0, seed_inputs(), t_eval=t_eval)
    reduced = simulate(CraneModel(params), (0.0, t_final), x0, seed_inputs(), t_eval=t_eval,
                       options=SimOptions(method="DOP853", rtol=1e-10, atol=1e-10))
    return {"distance": start.distance, "x0": x0, "runs": runs,
            "seed": runs["baumgarte"]["result"], "reduced": reduced}


def _agreement(seed, reduced) -> dict[str, float]:
    """Max error of the dependent against the reduced run, relative to each range."""
    agreement = {}
    for c in ("y1", "th1", "th2", "s"):
        span = float(np.ptp(reduced[c])) or 1.0
        agreement[c] = float(np.max(np.abs(seed[c] - reduced[c])) / span)
    return agreement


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
    results, objects = _structure(dm)
    try:
        runs = _seed_runs(params, dm, t_final)
    except SECTION_ERRORS as err:
        results["seed_scenario"] = _not_computed(err)
        return results, objects
    seed = runs["seed"]
    results.update({
        "seed_scenario": seed_scenario_results(params, result=seed),
        "t_final": t_final,
        "initial_state": runs["x0"].tolist(),
        "initial_state_scaled_distance": runs["distance"],
        "stabilization": {
            k: {kk: v for kk, v in r.items() if kk != "result"}
            for k, r in runs["runs"].items()
        },
        "reduced_vs_dependent_max_rel_error": _agreement(seed, runs["reduced"]),
    })
    objects.update({"seed": seed, "reduced": runs["reduced"], "runs": runs["runs"]})
    return results, objects


def seed_scenario_results(params: CraneParams | None = None, result=None) -> dict:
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
