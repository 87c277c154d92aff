"""Bad and extreme input, class by class: a clear error, a warning, or a checked result.

``CASES`` is the single list of cases: ``test_case`` runs each one and checks its
behaviour, and ``test_docs_table_matches_the_cases`` checks that the table of
``docs/bad_input.md`` is exactly the one rendered from ``CASES``, so that the
documentation cannot drift. After changing ``CASES`` run
``python tests/test_bad_input.py`` to rewrite the table.
"""

from __future__ import annotations

import functools
import os
import re
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
from crane_lti.cli import main
from crane_lti.errors import (
    ConvergenceError,
    IncompleteSearchWarning,
    NotAnEquilibriumError,
    OperatingPointError,
    OperatingPointWarning,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "bad_input.md"
BEGIN, END = "<!-- cases: begin -->", "<!-- cases: end -->"
PRINTED = (-0.008309, -0.057657, -0.028829)  # the report's first Problem 2 equilibrium


@functools.cache
def p2_model() -> cl.CraneModel:
    return cl.CraneModel(lock_s=20.0)


@functools.cache
def p2_eqs():
    return cl.find_equilibria(p2_model())


@functools.cache
def p2_lin() -> cl.LinearModel:
    return cl.nearest(p2_eqs(), PRINTED).linear


@functools.cache
def heavy_load_eqs():
    p = cl.CraneParams()
    return cl.find_equilibria(cl.CraneModel(p.replace(mL=2 * p.mL), lock_s=p.s0))


def _check_p2_complete(eqs) -> None:
    assert len(eqs) == 8 and eqs.complete and eqs.new[-1] == 0
    q = np.array([e.q for e in eqs])
    d = np.abs(q[:, None, :] - q[None, :, :]).max(axis=-1) + np.eye(8)
    assert d.min() > 1e-3  # no duplicates


def _fe_tol_min():
    _check_p2_complete(cl.find_equilibria(p2_model(), tol=1e-10))


def _fe_n16():
    eqs = cl.find_equilibria(p2_model(), n_starts=16)
    _check_p2_complete(eqs)
    assert eqs.starts == (16, 16, 32) and eqs.distinct[0] == 5  # 16 starts alone: 5 of 8


def _fe_default_p2():
    eqs = p2_eqs()
    _check_p2_complete(eqs)
    assert eqs.starts == (512, 512)


def _fe_default_free():
    eqs = cl.find_equilibria(cl.CraneModel())
    assert len(eqs) == 8 and eqs.complete and eqs.starts == (512, 512)


def _nearest_warn():
    m = cl.match_equilibrium(heavy_load_eqs(), PRINTED, stable_only=True, on_far="warn")
    assert m.moved and m.equilibrium.stable
    assert m.deviation["th2"] == pytest.approx(-np.pi / 2 - PRINTED[2], abs=1e-6)
    assert m.distance == pytest.approx(0.246, abs=5e-4)


def _nearest_close():
    m = cl.match_equilibrium(p2_eqs(), PRINTED, stable_only=True)
    assert not m.moved and m.distance < 1e-6 and m.equilibrium is cl.nearest(p2_eqs(), PRINTED)


def _nearest_own_tol():
    m = cl.match_equilibrium(p2_eqs(), PRINTED, True, tol={"th2": 1e-6, "y1": 1e-6})
    assert not m.moved and m.tol["th2"] == 1e-6 and abs(m.deviation["th2"]) < 1e-6


def _no_stable():
    model = cl.CraneModel(cl.CraneParams(dw=0.0, dt=0.0, d=0.0), lock_s=20.0)
    cl.choose_operating_point(model, PRINTED)


def _peak_gain_unstable():
    peak, w = ct.peak_gain((np.array([[0.5, 1.0], [0.0, -1.0]]), np.eye(2), np.eye(2),
                            np.zeros((2, 2))))
    assert peak == np.inf and w == 0.0


def _hinf_fw1():
    ct.hinf_state_feedback(p2_lin(), inputs=("M", "Fw1"), disturbances=("Fw2",))


def _cli(*argv):
    def run():
        main(list(argv))
    return run


def _cli_out_file(tmp: Path):
    f = tmp / "results.txt"
    f.write_text("")
    main(["reproduce", "--out", str(f)])


def _cli_out_below_file(tmp: Path):
    f = tmp / "results.txt"
    f.write_text("")
    main(["reproduce", "--out", str(f / "sub")])


@dataclass(frozen=True)
class Case:
    """One bad input: where, what, the expected behaviour and a fragment of its message."""

    id: str
    where: str
    input: str
    behaviour: str  # "error <Exception>", "warning <Warning>" or "result"
    message: str  # fragment of the error or warning message, or what the result holds
    run: Callable


C = Case
CASES: tuple[Case, ...] = (
    # --- multistart equilibria: counts, tolerances, bounds, completeness
    C("fe_tol_zero", "find_equilibria", "tol=0 (was: 463 duplicates of 8)", "error ValueError",
      "tol must be >= 1e-10 and <= 0.001, got 0",
      lambda: cl.find_equilibria(p2_model(), tol=0)),
    C("fe_tol_ten", "find_equilibria", "tol=10 (was: all merged into 1)", "error ValueError",
      "tol must be >= 1e-10 and <= 0.001, got 10",
      lambda: cl.find_equilibria(p2_model(), tol=10)),
    C("fe_tol_min", "find_equilibria", "tol=1e-10 (finest accepted)", "result",
      "the 8 equilibria, no duplicates", _fe_tol_min),
    C("fe_n16", "find_equilibria", "n_starts=16 (was: 5 of 8, no warning)", "result",
      "all 8: batches of 16, 16, 32 starts, the last finds nothing new", _fe_n16),
    C("fe_n16_capped", "find_equilibria", "n_starts=16, max_starts=16", "warning "
      "IncompleteSearchWarning", "may be incomplete: batches of [16] starts found [5] distinct",
      lambda: cl.find_equilibria(p2_model(), n_starts=16, max_starts=16)),
    C("fe_default_p2", "find_equilibria", "defaults, Problem 2 model", "result",
      "8 equilibria, complete (512 + 512 starts)", _fe_default_p2),
    C("fe_default_free", "find_equilibria", "defaults, free-s model", "result",
      "8 equilibria, complete (512 + 512 starts)", _fe_default_free),
    C("fe_n_huge", "find_equilibria", "n_starts=10**12 (was: MemoryError)", "error ValueError",
      "n_starts must be >= 2 and <= 65536",
      lambda: cl.find_equilibria(p2_model(), n_starts=10**12)),
    C("fe_n_float", "find_equilibria", "n_starts=16.5", "error TypeError",
      "n_starts must be an integer", lambda: cl.find_equilibria(p2_model(), n_starts=16.5)),
    C("fe_max_below", "find_equilibria", "max_starts=8 < n_starts", "error ValueError",
      "max_starts must be >= 512", lambda: cl.find_equilibria(p2_model(), max_starts=8)),
    C("fe_seed", "find_equilibria", "seed=-1", "error ValueError", "seed must be >= 0",
      lambda: cl.find_equilibria(p2_model(), seed=-1)),
    C("fe_bounds_nan", "find_equilibria", "bounds={'th2': (nan, 1)}", "error ValueError",
      "bounds['th2'] lo must be finite",
      lambda: cl.find_equilibria(p2_model(), bounds={"th2": (np.nan, 1.0)})),
    C("fe_bounds_s", "find_equilibria", "bounds={'s': (-5, 10)} (rod through the joint)",
      "error ValueError", "bounds['s'] lo must be >= 0",
      lambda: cl.find_equilibria(cl.CraneModel(), bounds={"s": (-5.0, 10.0)})),
    C("solve_rtol", "solve_equilibrium", "rtol=0", "error ValueError", "rtol must be > 0",
      lambda: cl.solve_equilibrium(p2_model(), PRINTED, rtol=0.0)),
    # --- choosing an equilibrium for a target pose
    C("nearest_far", "nearest", "mL doubled, stable_only, printed pose (was: 1.54 rad off, "
      "silently)", "error OperatingPointError", "th2 -1.542 (tol 0.628)",
      lambda: cl.nearest(heavy_load_eqs(), PRINTED, stable_only=True)),
    C("nearest_warn", "match_equilibrium", "the same, on_far='warn'",
      "warning OperatingPointWarning", "off the target's branch", _nearest_warn),
    C("nearest_close", "match_equilibrium", "printed pose, defaults", "result",
      "scaled distance < 1e-6, not moved", _nearest_close),
    C("nearest_own_tol", "match_equilibrium", "printed pose, tol={'th2': 1e-6, 'y1': 1e-6}",
      "result", "within the tolerances given (the printed digits)", _nearest_own_tol),
    C("nearest_tight_tol", "nearest", "printed pose, tol={'th2': 1e-8}",
      "error OperatingPointError", "th2 +4.249e-07 (tol 1e-08)",
      lambda: cl.nearest(p2_eqs(), PRINTED, tol={"th2": 1e-8})),
    C("nearest_unstable_branch", "nearest", "stable_only, target th2 = pi/2 (an unstable "
      "equilibrium there)", "error OperatingPointError", "an unstable equilibrium lies nearer",
      lambda: cl.nearest(p2_eqs(), {"th2": np.pi / 2}, stable_only=True)),
    C("nearest_tol_neg", "nearest", "tol={'th2': -1}", "error ValueError",
      "tol['th2'] must be > 0", lambda: cl.nearest(p2_eqs(), PRINTED, tol={"th2": -1.0})),
    C("nearest_tol_name", "nearest", "tol={'s': 1} on the s-locked model", "error ValueError",
      "unknown coordinate name(s) ['s']",
      lambda: cl.nearest(p2_eqs(), PRINTED, tol={"s": 1.0})),
    C("nearest_on_far", "nearest", "on_far='loud'", "error ValueError",
      "on_far must be one of", lambda: cl.nearest(p2_eqs(), PRINTED, on_far="loud")),
    C("nearest_nan", "nearest", "q={'th2': nan}", "error ValueError",
      "q['th2'] must be finite", lambda: cl.nearest(p2_eqs(), {"th2": np.nan})),
    C("cop_no_stable", "choose_operating_point", "no dampers: no stable equilibrium",
      "error OperatingPointError", "no stable equilibrium among the 8 found", _no_stable),
    # --- equilibrium test of the linearization
    C("lin_rtol_huge", "linearize", "rtol=1e6 at a point with residual 6.9e8 N (was: "
      "accepted)", "error ValueError", "rtol must be > 0 and <= 0.01, got 1000000.0",
      lambda: cl.linearize(p2_model(), [0.0, 0.0, 0.3], rtol=1e6)),
    C("lin_rtol_max", "linearize", "rtol=1e-2 at that point", "error NotAnEquilibriumError",
      "is not an equilibrium", lambda: cl.linearize(p2_model(), [0.0, 0.0, 0.3], rtol=1e-2)),
    C("lin_rtol_neg", "linearize", "rtol=-1e-8 (was: 'not an equilibrium')",
      "error ValueError", "rtol must be > 0",
      lambda: cl.linearize(p2_model(), p2_eqs()[0], rtol=-1e-8)),
    C("lin_affine", "linearize", "affine=1", "error TypeError", "affine must be True or False",
      lambda: cl.linearize(p2_model(), p2_eqs()[0], affine=1)),
    # --- physical validity
    C("lock_neg", "CraneModel", "lock_s=-30", "error ValueError", "lock_s must be >= 0",
      lambda: cl.CraneModel(lock_s=-30.0)),
    C("param_bool", "CraneParams", "m1=True (was: a 1 kg boat)", "error TypeError",
      "CraneParams.m1 must be a real number, got True", lambda: cl.CraneParams(m1=True)),
    C("param_str", "CraneParams", "kw='3e7'", "error TypeError",
      "CraneParams.kw must be a real number", lambda: cl.CraneParams(kw="3e7")),
    C("param_neg", "CraneParams", "s0=-1", "error ValueError", "CraneParams.s0 must be >= 0",
      lambda: cl.CraneParams(s0=-1.0)),
    C("trim_s_neg", "trim", "fixed={'th2': 0.3, 's': -5}", "error ValueError",
      "fixed['s'] must be >= 0",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3, "s": -5.0})),
    C("trim_guess_s", "trim", "guess={'s': -1}", "error ValueError", "guess['s'] must be >= 0",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3}, free_inputs="M",
                      guess={"s": -1.0})),
    C("trim_tol", "trim", "tol=0.5", "error ValueError", "tol must be > 0 and <= 0.01",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3, "s": 22.0}, tol=0.5)),
    C("calib_s", "calibrate_kw", "s=-1 on the free-s model", "error ValueError",
      "s must be >= 0", lambda: cl.calibrate_kw(cl.CraneModel(), s=-1.0)),
    C("peak_unstable", "peak_gain", "unstable A (was: a finite 'norm')", "result",
      "(inf, |imag| of the rightmost eigenvalue)", _peak_gain_unstable),
    C("peak_points", "peak_gain", "n_points=10**9", "error ValueError",
      "n_points must be >= 2 and <= 100000",
      lambda: ct.peak_gain(p2_lin().ss(), n_points=10**9)),
    C("hamiltonian_gamma", "hamiltonian_bound", "gamma=0", "error ValueError",
      "gamma must be > 0", lambda: ct.lmi.hamiltonian_bound(np.eye(1), np.eye(1), np.eye(1),
                                                            0.0)),
    C("lqr_fw1", "lqr", "inputs='Fw1'", "error ValueError",
      "inputs: ['Fw1'] are wave forces (disturbances), not actuators",
      lambda: ct.lqr(p2_lin(), inputs="Fw1")),
    C("place_fw2", "place_poles", "inputs=('M', 'Fw2')", "error ValueError",
      "inputs: ['Fw2'] are wave forces",
      lambda: ct.place_poles(p2_lin(), -np.arange(1.0, 7.0), inputs=("M", "Fw2"))),
    C("decay_fw1", "lmi_decay", "inputs='Fw1'", "error ValueError",
      "inputs: ['Fw1'] are wave forces", lambda: ct.lmi_decay(p2_lin(), 0.1, inputs="Fw1")),
    C("hinf_fw1", "hinf_state_feedback", "inputs=('M', 'Fw1')", "error ValueError",
      "inputs: ['Fw1'] are wave forces", _hinf_fw1),
    C("lqg_fw2", "lqg", "inputs='Fw2'", "error ValueError", "inputs: ['Fw2'] are wave forces",
      lambda: ct.lqg(p2_lin(), outputs=("y1", "th1", "th2"), inputs="Fw2")),
    # --- tolerances, counts and thresholds of the analyses and designs
    C("decay_margin", "lmi_decay", "margin=-1", "error ValueError", "margin must be > 0",
      lambda: ct.lmi_decay(p2_lin(), 0.1, margin=-1.0)),
    C("decay_alpha", "lmi_decay", "alpha=True", "error TypeError",
      "alpha must be a real number", lambda: ct.lmi_decay(p2_lin(), True)),
    C("place_flag", "place_poles", "allow_unstable='yes'", "error TypeError",
      "allow_unstable must be True or False",
      lambda: ct.place_poles(p2_lin(), -np.arange(1.0, 7.0), allow_unstable="yes")),
    C("kalman_rank", "kalman", "rank_tol=-1", "error ValueError", "rank_tol must be > 0",
      lambda: ct.kalman(p2_lin(), outputs=("y1", "th1", "th2"), rank_tol=-1.0)),
    C("luenberger_rank", "luenberger", "rank_tol=2", "error ValueError",
      "rank_tol must be > 0 and <= 0.01",
      lambda: ct.luenberger(p2_lin(), ("y1", "th1", "th2"), -np.arange(1.0, 7.0),
                            rank_tol=2.0)),
    C("eig_tol", "eigen_analysis", "tol=-1", "error ValueError", "tol must be >= 0",
      lambda: cl.eigen_analysis(p2_lin(), tol=-1.0)),
    C("table_digits", "EigenAnalysis.table", "digits=-1", "error ValueError",
      "digits must be >= 0 and <= 17", lambda: cl.eigen_analysis(p2_lin()).table(digits=-1)),
    C("asym_rtol", "asymptotes", "rtol=1", "error ValueError", "rtol must be > 0 and <= 0.01",
      lambda: cl.asymptotes(p2_lin(), rtol=1.0)),
    C("frf_size", "frf", "2e6 frequencies", "error ValueError", "at most 1000000",
      lambda: cl.frf(p2_lin(), w=np.linspace(0.1, 1.0, 2_000_000))),
    C("slopes_span", "FrequencyResponse.fitted_slopes", "span_decades=0", "error ValueError",
      "span_decades must be > 0",
      lambda: cl.frf(p2_lin(), w=np.logspace(-2, 1, 50)).fitted_slopes(0.0)),
    C("sens_step", "frequency_sensitivities", "rel_step=0.5", "error ValueError",
      "rel_step must be > 0 and < 0.01",
      lambda: cl.frequency_sensitivities(p2_model(), p2_eqs()[0], rel_step=0.5)),
    C("dof_samples", "degrees_of_freedom", "n_samples=10**9", "error ValueError",
      "n_samples must be >= 1 and <= 10000",
      lambda: cl.degrees_of_freedom(n_samples=10**9)),
    C("dof_seed", "degrees_of_freedom", "seed=-1", "error ValueError", "seed must be >= 0",
      lambda: cl.degrees_of_freedom(seed=-1)),
    C("actuation_samples", "actuation_analysis", "n_samples=2.5", "error TypeError",
      "n_samples must be an integer", lambda: cl.actuation_analysis(n_samples=2.5)),
    C("wave_rtol", "reconstruct_wave_forces", "rtol=1", "error ValueError",
      "rtol must be > 0 and <= 0.01",
      lambda: cl.reconstruct_wave_forces(p2_model(), cl.measured_motion_2_3(),
                                         np.linspace(0, 1, 3), [0.0], rtol=1.0)),
    C("wave_step", "reconstruct_wave_forces", "max_step=0", "error ValueError",
      "max_step must be > 0",
      lambda: cl.reconstruct_wave_forces(p2_model(), cl.measured_motion_2_3(),
                                         np.linspace(0, 1, 3), [0.0], max_step=0.0)),
    C("wave_dt", "problem2_3_results", "dt=1e-9 (3e11 samples)", "error ValueError",
      "dt must be >= 3e-05", lambda: cl.problem2_3_results(dt=1e-9)),
    C("spline_k", "motion_from_samples", "k=True", "error TypeError", "k must be an integer",
      lambda: cl.motion_from_samples(np.linspace(0, 1, 10), np.zeros(10), np.zeros(10),
                                     k=True)),
    # --- command line (errors: one line on stderr, exit status 1)
    C("cli_set_twice", "crane-lti", "--set kw=1e7 --set kw=2e7 (was: the last one won)",
      "error SystemExit", "--set kw given more than once",
      _cli("equilibria", "--set", "kw=1e7", "--set", "kw=2e7")),
    C("cli_set_bad", "crane-lti", "--set m1=-3", "error SystemExit",
      "crane-lti: error: --set: CraneParams.m1 must be > 0", _cli("equilibria", "--set",
                                                                  "m1=-3")),
    C("cli_set_text", "crane-lti", "--set m1=heavy", "error SystemExit",
      "--set m1: 'heavy' is not a number", _cli("equilibria", "--set", "m1=heavy")),
    C("cli_option", "crane-lti", "an unknown command", "error SystemExit",
      "crane-lti: error: argument command: invalid choice", _cli("bogus")),
    C("cli_out_file", "crane-lti reproduce", "--out names a file (was: traceback after all "
      "the computing)", "error SystemExit", "exists and is not a folder", _cli_out_file),
    C("cli_out_below_file", "crane-lti reproduce", "--out below a file", "error SystemExit",
      "cannot create the folder", _cli_out_below_file),
    C("cli_debug", "crane-lti", "--debug --set m1=-3", "error _CliError",
      "CraneParams.m1 must be > 0", _cli("--debug", "equilibria", "--set", "m1=-3")),
    # ---- issue 16: monte carlo
    C("mc_run_raises", "run_monte_carlo", "run 3 of 6 raises (was: every finished run lost)",
      "result", "run 3 recorded (index, seed, error), the 5 others kept, RunFailureWarning",
      lambda: (lambda res: np.testing.assert_equal(
          ([(f.run, f.seed, f.kind) for f in res.failures], [r["run"] for r in res.runs]),
          ([(3, cl.spawn_seeds(16, 6)[3], "error")], [0, 1, 2, 4, 5])))(_bounded_mc(
              {cl.spawn_seeds(16, 6)[3]: "raise"}, 6, 16, workers=2))),
    C("mc_worker_dies", "run_monte_carlo", "run 3's worker exits (was: BrokenProcessPool, no "
      "run named)", "result", "run 3 'crashed' (WorkerDiedError, exit code), others kept",
      lambda: np.testing.assert_equal([(f.run, f.kind, f.error_type) for f in _bounded_mc(
          {cl.spawn_seeds(16, 6)[3]: "exit"}, 6, 16, workers=2).failures],
          [(3, "crashed", "WorkerDiedError")])),
    C("mc_run_hangs", "run_monte_carlo", "run 3 hangs, run_timeout_s=2 (was: all hung)",
      "result", "run 3 'timed_out', its worker killed, others kept",
      lambda: np.testing.assert_equal([(f.run, f.kind) for f in _bounded_mc(
          {cl.spawn_seeds(16, 6)[3]: "hang"}, 6, 16, workers=2, run_timeout_s=2.0).failures],
          [(3, "timed_out")])),
    C("mc_all_fail", "run_monte_carlo", "every run raises", "result",
      "MonteCarloError: no run finished: 2 of 2 runs failed: run 0 (seed ...)",
      lambda: pytest.raises(cl.MonteCarloError, cl.run_monte_carlo, cl.fault_run,
                            dict.fromkeys(cl.spawn_seeds(1, 2), "raise"), 2, 1, workers=1,
                            progress=False).match(r"^no run finished: 2 of 2 runs failed: "
                                                  r"run 0 \(seed \d+\): error: ")),
    C("mc_run_timeout", "run_monte_carlo", "run_timeout_s=0", "error ValueError",
      "run_timeout_s must be > 0",
      lambda: cl.run_monte_carlo(cl.fault_run, {}, 2, 1, run_timeout_s=0.0)),
    C("mc_journal_folder", "run_monte_carlo", "journal= a folder", "error ValueError",
      "is a folder, not a file",
      lambda: cl.run_monte_carlo(cl.fault_run, {}, 2, 1, journal=DOC.parent)),
    C("mc_agg_text", "MonteCarloResult.aggregate", "a column holds a string in run 1 (was: "
      "column silently dropped)", "result", "kept, n=1, non_numeric=[1]",
      lambda: np.testing.assert_equal(cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11, "x": "a"})).aggregate()["x"],
          {"n": 1, "mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0, "non_numeric": [1]})),
    C("mc_agg_missing", "MonteCarloResult.aggregate", "a column missing in run 1 (was: "
      "column silently dropped)", "result", "kept, n=1, missing=[1]",
      lambda: np.testing.assert_equal(cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11})).aggregate()["x"],
          {"n": 1, "mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0, "missing": [1]})),
    C("mc_agg_nonfinite", "MonteCarloResult.aggregate", "NaN in run 1, inf in run 2 (was: "
      "null in results.json, no flag)", "result", "left out and named: nan=[1], inf=[2]",
      lambda: np.testing.assert_equal(
          [cl.MonteCarloResult(0, (10, 11, 12), tuple(
              {"run": i, "seed": 10 + i, "x": v} for i, v in enumerate((1.0, np.nan, np.inf)))
          ).aggregate()["x"][k] for k in ("n", "nan", "inf")], [1, [1], [2]])),
    C("mc_agg_strict", "MonteCarloResult.aggregate", "strict=True, a string in run 1",
      "error ValueError", "column 'x' is non-numeric in run 1 (seed 11): 'a'",
      lambda: cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11, "x": "a"})).aggregate(
          strict=True)),
    C("mc_dask_unreachable", "open_executor", "a dask address where nothing listens (was: "
      "a wait, then an error without the address)", "result",
      "ConnectionError: cannot connect to the dask scheduler at 'tcp://127.0.0.1:1': nothing "
      "answers there",
      lambda: pytest.raises(ConnectionError, cl.open_executor(
          "dask", address="tcp://127.0.0.1:1", connect_timeout_s=2.0).__enter__).match(
          "dask scheduler at 'tcp://127.0.0.1:1': nothing answers there")),
    C("mc_connect_timeout", "open_executor", "connect_timeout_s=0", "error ValueError",
      "connect_timeout_s must be > 0",
      lambda: cl.open_executor("dask", connect_timeout_s=0.0).__enter__()),
    C("mc_pool_workers", "WorkerPool", "workers=0", "error ValueError",
      "workers must be >= 1", lambda: cl.WorkerPool(0)),
)


def _bounded_mc(faults: dict, *args, **kwargs):
    """Issue 16: ``run_monte_carlo(fault_run, faults, ...)`` warning RunFailureWarning, in
    a daemon thread joined within 120 s (a bug fails the case instead of hanging)."""
    import threading

    box: dict = {}

    def target():
        try:
            box["res"] = pytest.warns(cl.RunFailureWarning, cl.run_monte_carlo, cl.fault_run,
                                      faults, *args, progress=False, **kwargs)
        except BaseException as exc:  # noqa: B036 - raised below
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(120.0)
    assert not t.is_alive(), "the Monte Carlo did not end within 120 s"
    if "error" in box:
        raise box["error"]
    return box["res"]

EXCEPTIONS = {
    cls.__name__: cls for cls in (
        ValueError, TypeError, SystemExit, ConvergenceError, NotAnEquilibriumError,
        OperatingPointError,
    )
}
WARNINGS = {cls.__name__: cls for cls in (IncompleteSearchWarning, OperatingPointWarning)}


def _call(case: Case, tmp_path: Path):
    if case.run in (_cli_out_file, _cli_out_below_file):
        return case.run(tmp_path)
    return case.run()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case: Case, tmp_path: Path):
    kind, _, name = case.behaviour.partition(" ")
    if kind == "error":
        if name == "_CliError":
            with pytest.raises(Exception, match=re.escape(case.message)) as info:
                _call(case, tmp_path)
            assert type(info.value).__name__ == "_CliError"
            return
        with pytest.raises(EXCEPTIONS[name], match=re.escape(case.message)) as info:
            _call(case, tmp_path)
        assert "\n" not in str(info.value), "an error message is one line"
        if name == "SystemExit":
            assert str(info.value.code).startswith("crane-lti")
    elif kind == "warning":
        with pytest.warns(WARNINGS[name], match=re.escape(case.message)):
            _call(case, tmp_path)
    else:
        assert kind == "result" and not name
        with warnings.catch_warnings():
            warnings.simplefilter("error", IncompleteSearchWarning)
            _call(case, tmp_path)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="permissions do not bind root")
def test_cli_unwritable_out_folder(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(SystemExit, match="not writable|cannot create"):
            main(["reproduce", "--out", str(locked)])
    finally:
        locked.chmod(0o700)


def test_cli_errors_exit_with_status_one(tmp_path):
    """As a process: one line on stderr and status 1, before any computing."""
    import subprocess

    f = tmp_path / "file"
    f.write_text("")
    r = subprocess.run([sys.executable, "-m", "crane_lti.cli", "reproduce", "--out", str(f)],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "exists and is not a folder" in r.stderr


def render_table() -> str:
    """The Markdown table of ``CASES`` (the body of docs/bad_input.md between markers)."""

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    rows = ["| case | function | input | behaviour | message (fragment) or result |",
            "|---|---|---|---|---|"]
    for c in CASES:
        rows.append(f"| `{c.id}` | `{c.where}` | {cell(c.input)} | {cell(c.behaviour)} | "
                    f"{cell(c.message)} |")
    return "\n".join(rows)


def _doc_table(text: str) -> str:
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[start:stop].strip()


def test_docs_table_matches_the_cases():
    assert _doc_table(DOC.read_text()) == render_table(), (
        "docs/bad_input.md is out of date: run python tests/test_bad_input.py")


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


if __name__ == "__main__":
    text = DOC.read_text()
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    DOC.write_text(text[:start] + "\n" + render_table() + "\n" + text[stop:])
    print(f"wrote {DOC}")
