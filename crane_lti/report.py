"""Reproduction of the report's results: ``results.json`` and a Markdown report.

This module gathers results computed elsewhere in the package and writes them out,
each table with our value beside the value the report prints. It computes no physics
of its own.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from .equilibria import calibrate_kw, find_equilibria, nearest
from .linearize import equilibrium_residual
from .modal import asymptotes, eigen_analysis, frequency_sensitivities, frf, undamped_modes
from .nonlinear import CraneModel
from .params import CraneParams

__all__ = ["REPORT", "problem1_results", "problem2_results", "reproduce", "seed_scenario_results"]

#: Values as printed in the source report (the first reference; see ERRATA.md).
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


def problem2_results(params: CraneParams | None = None) -> tuple[dict, dict]:
    """Everything of the report's Problem 2 (sections 2.1, 2.2) and the free-s check.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: PARAMETERS.md).

    Returns
    -------
    results : dict
        JSON-able dictionary (key ``problem2`` of results.json).
    objects : dict
        The result objects (model, equilibria, linearization, modal results) for
        figures and the Markdown report.
    """
    params = CraneParams() if params is None else params
    model = CraneModel(params, lock_s=params.s0)
    kw = calibrate_kw(model)
    eqs = find_equilibria(model)
    first = nearest(eqs, REPORT["equilibria"][0])
    lin = first.linear
    eig = eigen_analysis(lin)
    modes = undamped_modes(lin)
    damped = frf(lin, "M", "y1", FRF_GRID, damped=True)
    undamped = frf(lin, "M", "y1", FRF_GRID, damped=False)
    asym = asymptotes(lin, "M", "y1", damped=True)
    sens = frequency_sensitivities(model, first, params=SENSITIVITY_PARAMS)
    free = CraneModel(params)
    free_eqs = find_equilibria(free)
    ref = dict(zip(model.coords, first.q, strict=True))
    free_first = nearest(free_eqs, ref, stable_only=True)
    printed_res, _ = equilibrium_residual(model, REPORT["equilibria"][0])
    from .inverse import problem2_3_results

    inverse = problem2_3_results(params)
    results = {
        "kw": kw,
        "equilibria": [e.as_dict() for e in eqs],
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
            "static_gain": float(asym.static_gain[0, 0]),
        },
        "residual_at_printed_point": printed_res,
        "frequency_sensitivities": {
            "params": list(sens.params),
            "omega": sens.omega.tolist(),
            "normalized": sens.normalized.tolist(),
            "absolute": sens.absolute.tolist(),
            "equilibrium_resolved": sens.resolved,
        },
        "wave_forces_2_3": inverse,
        "free_s": {
            "equilibria": [e.as_dict() for e in free_eqs],
            "eigenvalues": [_c(z) for z in free_first.eigenvalues],
            "reference_equilibrium": free_first.as_dict(),
        },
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


def problem1_results(params: CraneParams | None = None) -> tuple[dict, dict]:
    """Problem 1: structure (1.1, 1.8, 1.9) and the seed scenario (1.7).

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: PARAMETERS.md).

    Returns
    -------
    results : dict
        JSON-able dictionary (key ``problem1`` of results.json).
    objects : dict
        The result objects for figures and the Markdown report.
    """
    from .dependent import MULTIPLIER_MEANINGS, MULTIPLIER_UNITS, MULTIPLIERS, DependentModel
    from .scenarios import compare_stabilizations, seed_initial_state, seed_inputs
    from .simulation import simulate as run
    from .structure import actuation_analysis, check_minimal_coordinates, degrees_of_freedom

    params = CraneParams() if params is None else params
    dm = DependentModel(params)
    x0 = seed_initial_state(params)
    t_eval = np.arange(0.0, 301.0, 1.0)
    runs = compare_stabilizations(dm, (0.0, 300.0), x0, seed_inputs(), t_eval=t_eval)
    seed = runs["baumgarte"]["result"]
    reduced = run(CraneModel(params), (0.0, 300.0), x0, seed_inputs(), t_eval=t_eval,
                  method="DOP853", rtol=1e-10, atol=1e-10)
    agreement = {}
    for c in ("y1", "th1", "th2", "s"):
        span = float(np.ptp(reduced[c])) or 1.0
        agreement[c] = float(np.max(np.abs(seed[c] - reduced[c])) / span)
    dof = degrees_of_freedom(dm)
    act = actuation_analysis(dm)
    checks = {
        "q_alt": check_minimal_coordinates(["y1", "th1", "y2", "th3"], dm),
        "q_red": check_minimal_coordinates(["y1", "th1", "th2", "s"], dm),
    }
    results = {
        "seed_scenario": seed_scenario_results(params, result=seed),
        "initial_state": x0.tolist(),
        "multipliers": [
            {"name": n, "unit": u, "meaning": m}
            for n, u, m in zip(MULTIPLIERS, MULTIPLIER_UNITS, MULTIPLIER_MEANINGS, strict=True)
        ],
        "stabilization": {
            k: {kk: v for kk, v in r.items() if kk != "result"} for k, r in runs.items()
        },
        "reduced_vs_dependent_max_rel_error": agreement,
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
    objects = {"seed": seed, "reduced": reduced, "runs": runs, "dof": dof, "actuation": act,
               "checks": checks}
    return results, objects


# ---------------------------------------------------------------------- Markdown


def _table(header: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _fmt(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}"


def _fmt_c(z: complex) -> str:
    return f"{z.real:.4f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4f}i"


def _matrix_rows(ours: np.ndarray, printed: np.ndarray, scale: float) -> list[list[str]]:
    rows = []
    for i in range(ours.shape[0]):
        rows.append(
            [
                " ".join(f"{np.round(v / scale, 4) + 0.0:8.4f}" for v in ours[i]),
                " ".join(f"{np.round(v / scale, 4) + 0.0:8.4f}" for v in printed[i]),
            ]
        )
    return rows


def _problem2_markdown(res: dict, obj: dict, figs: dict[str, str]) -> str:
    model = obj["model"]
    lin = obj["linear"]
    out = ["## Problem 2 (s locked at s0)", ""]
    out += [
        "### 2.1a Buoyancy stiffness",
        "",
        _table(["quantity", "ours", "report"], [["kw [N/m]", _fmt(res["kw"]), "3.2e+07"]]),
        "",
    ]
    out += ["### 2.1b All equilibria (M = 0, th1 in [-pi/2, pi/2], th2 in [-pi, pi])", ""]
    rows = []
    for e in obj["equilibria"]:
        listed = [r for r in REPORT["equilibria"] if np.allclose(e.q, r, atol=1e-5)]
        printed = (
            "(" + ", ".join(f"{v:.6g}" for v in listed[0]) + ")" if listed else "**missed**"
        )
        rows.append(
            [_fmt(e.q[0]), _fmt(e.q[1]), _fmt(e.q[2]), f"{e.residual:.2e}", e.verdict, printed]
        )
    out += [
        _table(["y1 [m]", "th1 [rad]", "th2 [rad]", "residual [SI]", "stability",
                "report (y1, th1, th2)"], rows),
        "",
        f"The report lists 2 equilibria; the model has {len(obj['equilibria'])} in the box. "
        "Residuals are the norm of the static force at the unrounded solution. "
        f"At the report's rounded point the residual is {res['residual_at_printed_point']:.3g}"
        " N m (the report prints 2.49e-8; ERRATA 9).",
        "",
    ]
    if "fig2_1" in figs:
        out += [f"![Figure 2.1: equilibrium configurations]({figs['fig2_1']})", ""]
    out += [f"### 2.2b Linearization at q_e = {np.array2string(lin.q0, precision=6)}", ""]
    for name, scale, unit in (("M", 1e9, "1e9"), ("D", 1e10, "1e10"), ("K", 1e10, "1e10")):
        out += [
            f"{name}_l / {unit}:",
            "",
            _table(["ours", "report"], _matrix_rows(getattr(lin, name), REPORT[name], scale)),
            "",
        ]
    out += [f"S_l for input M: {(np.round(lin.S[:, 2], 12) + 0.0).tolist()} (report [0, -1, 1])",
            ""]
    eig = obj["eig"]
    ours = sorted(eig.eigenvalues, key=lambda z: (z.real, -z.imag))
    printed = sorted(REPORT["eigenvalues"], key=lambda z: (z.real, -z.imag))
    out += ["### 2.2c Eigenvalues", ""]
    out += [
        _table(
            ["ours", "report", "wn [rad/s]", "zeta"],
            [
                [_fmt_c(z), _fmt_c(r), f"{abs(z):.4f}", f"{-z.real / abs(z):.4f}"]
                for z, r in zip(ours, printed, strict=True)
            ],
        ),
        "",
        f"Verdict: {eig.stability}. The last pair is -0.0393 +/- 0.09715i; the report "
        "prints 0.0972 (ERRATA 6).",
        "",
    ]
    modes = obj["modes"]
    out += ["### 2.2d Undamped modes", ""]
    rows = []
    for i in range(model.n):
        shape = modes.shapes[:, i]
        rows.append(
            [i + 1, f"{modes.omega[i]:.4f}", f"{REPORT['frequencies'][i]:.4f}",
             f"{modes.omega[i] / (2 * np.pi):.4f}", f"{REPORT['frequencies_hz'][i]:.4f}",
             "[" + ", ".join(f"{v:.3f}" for v in shape) + "]",
             "[" + ", ".join(f"{v:.3f}" for v in REPORT["mode_shapes"][i]) + "]",
             modes.dominant[i]]
        )
    out += [
        _table(["mode", "w ours", "w report", "f ours [Hz]", "f report", "shape ours",
                "shape report", "dominant"], rows),
        "",
        "Shapes are normalized to max |.| = 1 with the largest entry positive; the report's "
        "mode 2 is the same mode with the opposite sign.",
        "",
    ]
    if "fig2_2" in figs:
        out += [f"![Figure 2.2: undamped mode shapes]({figs['fig2_2']})", ""]
    asym = obj["asymptotes"]
    out += ["### 2.2e-g FRF from M to y1", ""]
    if "fig2_3" in figs:
        out += [f"![Figure 2.3: FRF M -> y1]({figs['fig2_3']})", ""]
    out += [
        _table(
            ["asymptote", "ours [dB/dec]", "report [dB/dec]"],
            [["low frequency", f"{asym.low_slope[0, 0]:.0f}", "0"],
             ["high frequency", f"{asym.high_slope[0, 0]:.0f}", "-40"]],
        ),
        "",
        f"Static gain |K^-1 S| = {abs(asym.static_gain[0, 0]):.4g} m/(N m).",
        "",
    ]
    sens = obj["sensitivities"]
    out += [
        "### 2.2h Sensitivity of the natural frequencies (p / w) dw/dp",
        "",
        _table(
            ["parameter"] + [f"mode {i + 1} ({d}, {w:.4f} rad/s)" for i, (d, w) in
                             enumerate(zip(sens.dominant, sens.omega, strict=True))],
            [[p] + [f"{v:+.4f}" for v in sens.normalized[i]] for i, p in enumerate(sens.params)],
        ),
        "",
        "Total derivatives: the equilibrium is re-solved for each perturbed parameter "
        "(dampers do not enter undamped frequencies). With the default parameters a "
        "stiffer buoyancy (kw) raises the pitch and heave frequencies, as section 2.2h "
        "says, but *lowers* the arm mode; a wider hull (b) raises pitch and lowers the "
        "arm mode; m1 and J1 lower the mode they dominate.",
        "",
    ]
    table = res["wave_forces_2_3"]["table"]
    rows = []
    for sig, items in table.items():
        for key, v in items.items():
            rows.append([sig, key, f"{v['ours']:.5g}", f"{v['report']:.5g}"])
    out += [
        "### 2.3 Wave forces from the measured boat motion",
        "",
        "y1 = 1.55 + 1.16 sin(0.2 t - pi/4), th1 = -0.06 + 0.09 sin(0.2 t + pi/6) "
        "(offsets reconstructed in PARAMETERS.md), th2(0) = -0.0623, th2'(0) = -0.0011, "
        "M = 0, s locked. th2 is integrated from its own row of the model (not (2.34), "
        "which has y1_dot for y1_ddot and drops M: ERRATA 3, 8); the boat rows then give "
        "(Fw1, Fw2).",
        "",
        _table(["signal", "statistic", "ours", "report"], rows),
        "",
        "Means are time averages over [0, 300] s, amplitudes half peak-to-peak, periods "
        "the spacing of upward zero crossings (the report's 31.41 s is 10 pi = 31.416 s "
        "truncated). The amplitudes and the final th2 reproduce the report; its means do "
        "not, under any plain average we tried.",
        "",
    ]
    if "fig2_4" in figs:
        out += [f"![Figure 2.4: wave forces and th2]({figs['fig2_4']})", ""]
    ff = obj["free_first"]
    out += [
        "### The 4-DOF model (s free, all inputs zero)",
        "",
        _table(
            ["y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "residual", "stability"],
            [[_fmt(e.q[0]), _fmt(e.q[1]), _fmt(e.q[2]), _fmt(e.q[3]), f"{e.residual:.2e}",
              e.verdict] for e in obj["free_equilibria"]],
        ),
        "",
        "Eigenvalues at the stable equilibrium nearest the first Problem 2 one: "
        + ", ".join(_fmt_c(z) for z in ff.eigenvalues),
        "",
    ]
    return "\n".join(out)


def _problem1_markdown(res: dict, obj: dict, figs: dict[str, str]) -> str:
    seed = res["seed_scenario"]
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
        "### 1.7 Seed scenario (300 s, Baumgarte alpha = 10, beta = 1)",
        "",
        "Start at rest at the stable 4-DOF equilibrium "
        f"{np.round(res['initial_state'][:4], 6).tolist()} (y1, th1, th2, s); wave forces "
        "Fw1 = 1e8 sin^2(0.1 t + pi/4), Fw2 = 1e8 sin^2(0.1 t); M and F ramp to 8e7 N m and "
        "1e7 N over [15, 50] s. The torque exceeds every restoring moment, so the arm keeps "
        "turning (th2 unwrapped; PARAMETERS.md).",
        "",
        _table(
            ["at t = 300 s", "y1 [m]", "th1 [rad]", "th2 [rad]", "s [m]", "xP [m]", "yP [m]"],
            [["value"] + [f"{seed[k][-1]:.6g}" for k in ("y1", "th1", "th2", "s", "xP", "yP")]],
        ),
        "",
        _table(
            ["stabilization", "max abs(h)", "RHS evaluations", "wall time [s]", "report"],
            [
                [k, f"{r['max_abs_h']:.2e}", r["nfev"], f"{r['wall_time_s']:.3f}",
                 "O(1e-5) in the caption of Fig. 1.3, O(1e-6) in the text (ERRATA 4)"
                 if k == "baumgarte" else ""]
                for k, r in res["stabilization"].items()
            ],
        ),
        "",
        "Reduced (y1, th1, th2, s) against dependent (9 coordinates) simulation, max error "
        "relative to the range of each coordinate: "
        + ", ".join(f"{k} {v:.1e}" for k, v in res["reduced_vs_dependent_max_rel_error"].items()),
        "",
        "Multipliers (sign convention of (1.85), W^T = dh/dq; ERRATA 2 swaps the report's "
        "lambda4, lambda5):",
        "",
        _table(["multiplier", "unit", "meaning", "at t = 300 s"],
               [[m["name"], m["unit"], m["meaning"], f"{seed['lambda'][i][-1]:.4g}"]
                for i, m in enumerate(res["multipliers"])]),
        "",
    ]
    for key, caption in (("fig1_1", "coordinates"), ("fig1_2", "Lagrange multipliers"),
                         ("fig1_3", "constraint violations")):
        if key in figs:
            out += [f"![Figure {key[3]}.{key[5]}: {caption}]({figs[key]})", ""]
    return "\n".join(out)


def _differences_markdown(p1: dict, p2: dict, obj2: dict) -> str:
    """Where our results differ from what the report prints, with our numbers."""
    missed = sum(
        1 for e in p2["equilibria"]
        if not any(np.allclose([e["y1"], e["th1"], e["th2"]], r, atol=1e-5)
                   for r in REPORT["equilibria"])
    )
    w_max = max(p2["undamped_frequencies"])
    free_lin = obj2["free_first"].linear
    from .modal import undamped_modes

    w_free = float(np.nanmax(undamped_modes(free_lin).omega))
    baum = p1["stabilization"]["baumgarte"]["max_abs_h"]
    proj = p1["stabilization"]["projection"]["max_abs_h"]
    lam5 = sorted(REPORT["eigenvalues"], key=lambda z: abs(z))[0]
    ours5 = sorted((complex(*z) for z in p2["eigenvalues"]), key=abs)[0]
    inv = p2["wave_forces_2_3"]["table"]
    low_fit = obj2["frf_damped"].fitted_slopes()[0][0, 0]
    items = [
        f"2.1b (ERRATA 7): the model has {len(p2['equilibria'])} equilibria in the stated "
        f"ranges; the report lists 2 and misses {missed}, among them a second stable one "
        "with the arm pointing aft.",
        "2.2a (ERRATA 9): the residual at the printed, rounded point is "
        f"{p2['residual_at_printed_point']:.3g} N m, not 2.49e-8; at the unrounded "
        f"solution it is {p2['equilibria'][0]['residual']:.2g} (SI: N and N m).",
        f"(2.23): K22 = {obj2['linear'].K[1, 1]:.6g} is printed truncated as 1.2533e10 "
        "(rounding gives 1.2534e10).",
        f"2.2c (ERRATA 6): the slowest pair is {ours5.real:.4f} +/- {abs(ours5.imag):.5f}i; "
        f"the report prints {abs(lam5.imag):.4f}.",
        "2.2d: mode 2 is printed with the opposite sign (a mode's sign is arbitrary; we "
        "make the largest entry +1).",
        f"2.2g: on the report's grid the damped FRF M -> y1 has a fitted low-frequency slope "
        f"of {low_fit:.1f} dB/decade, not 0: a lightly damped zero pair near 0.02 rad/s "
        "(non-minimum phase) sits there; the 0 dB/decade asymptote holds below ~1e-3 rad/s.",
        "2.2h: with the equilibrium re-solved, more mass *raises* the arm frequency and a "
        "stiffer buoyancy lowers it (sensitivity table above).",
        f"1.7 (ERRATA 5): alpha = 10 is not omega0/5: the largest undamped frequency is "
        f"{w_max:.4f} rad/s (Problem 2) and {w_free:.4f} rad/s (s free).",
        f"1.7 (ERRATA 4): max |h| with Baumgarte (10, 1) is {baum:.1e} at our default "
        f"tolerances (1e-8), {proj:.1e} with projection; the report says O(1e-5) and "
        "O(1e-6) in two places.",
        "1.7 (ERRATA 2): lambda4 belongs to h4 = th3 - th2 (a torque), lambda5 to h5 (a "
        "force normal to the sliding axis); the report swaps them. (1.104) prints the "
        "block [M W; W^T 0], which flips every multiplier's sign against (1.85); we solve "
        "[M -W; W^T 0].",
        "1.9 (ERRATA 1): q_alt = (y1, th1, y2, th3) is invalid because s cannot be "
        f"recovered ({p1['minimal_coordinates']['q_alt']['message']}); the report's "
        "(1.108)-(1.109) use l2 for l1 and drop a sign.",
        "2.3 (ERRATA 3, 8): (2.34) multiplies y1_dot where y1_ddot belongs and drops M; we "
        "integrate th2 from the model's own row. The means are not reproduced: ours "
        f"{inv['Fw1']['mean']['ours']:.4g}, {inv['Fw2']['mean']['ours']:.4g} N and "
        f"{inv['th2']['mean']['ours']:.4g} rad against 5.34e7, 4.99e7 N and -0.05768 rad; "
        "the amplitudes and the final th2 are. The period 31.41 s is 10 pi truncated.",
    ]
    return "\n".join(["## Where we differ from the printed report", ""]
                     + [f"- {it}" for it in items]) + "\n"


def _save(fig, out: Path, name: str) -> str:
    path = out / "figures" / f"{name}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return f"figures/{name}.png"


def _problem2_figures(obj: dict, out: Path) -> dict[str, str]:
    from .plotting import linear as plots

    figs = {}
    figs["fig2_1"] = _save(plots.plot_equilibria(obj["model"], obj["equilibria"]), out, "fig2_1")
    figs["fig2_2"] = _save(plots.plot_mode_shapes(obj["modes"]), out, "fig2_2")
    figs["fig2_3"] = _save(
        plots.plot_frf(
            obj["frf_damped"], obj["frf_undamped"], labels=["damped", "undamped"],
            resonances=obj["modes"].omega, asymptotes=obj["asymptotes"],
        ),
        out,
        "fig2_3",
    )
    from .plotting.inverse import plot_wave_forces

    figs["fig2_4"] = _save(plot_wave_forces(obj["inverse"]), out, "fig2_4")
    return figs


def _problem1_figures(obj: dict, out: Path) -> dict[str, str]:
    from .plotting.simulation import plot_seed_figures

    figs = plot_seed_figures(obj["seed"])
    return {f"fig1_{i + 1}": _save(f, out, f"fig1_{i + 1}") for i, f in enumerate(figs)}


def reproduce(
    out_dir: str | Path,
    params: CraneParams | None = None,
    *,
    figures: bool = True,
) -> dict:
    """Reproduce the report's results into ``out_dir``.

    Writes ``results.json`` and ``report.md`` (with ``figures/*.png``).

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if needed).
    params : CraneParams, optional
        Parameters (default: PARAMETERS.md).
    figures : bool, optional
        Also draw the figures.

    Returns
    -------
    dict
        The content of results.json.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params = CraneParams() if params is None else params
    t0 = time.perf_counter()
    p1, obj1 = problem1_results(params)
    p2, obj2 = problem2_results(params)
    results: dict[str, Any] = {"params": params.as_dict(), "problem1": p1, "problem2": p2}
    figs = {}
    if figures:
        figs.update(_problem1_figures(obj1, out))
        figs.update(_problem2_figures(obj2, out))
    md = [
        "# crane_lti: reproduction of the report",
        "",
        "Our values beside the values printed in the report "
        "(`shared/seed/000_5cd69c0b3e84197c.txt`). Parameters: `shared/PARAMETERS.md`.",
        "",
        _problem1_markdown(p1, obj1, figs),
        "",
        _problem2_markdown(p2, obj2, figs),
        "",
        _differences_markdown(p1, p2, obj2),
    ]
    results["wall_time_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(results, indent=1))
    (out / "report.md").write_text("\n".join(md) + "\n")
    return results


def seed_scenario_results(params=None, result=None) -> dict:
    """The seed scenario of section 1.7 as plain JSON-able data (``problem1.seed_scenario``).

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).
    result : SimulationResult, optional
        An existing :func:`crane_lti.scenarios.seed_scenario_simulation` result to
        convert (default: run it).

    Returns
    -------
    dict
        ``t`` (0 to 300 s every 1 s), ``y1``, ``th1``, ``th2`` (unwrapped), ``s``,
        ``xP``, ``yP``, ``lambda`` (5 lists, order of ``MULTIPLIERS``),
        ``h_norm_max`` (max over time of the Euclidean norm of h), ``rhs_evals``,
        ``wall_time_s``.
    """
    from .scenarios import seed_scenario_simulation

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
