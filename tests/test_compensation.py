"""The compensation headline (crane_lti.cases.compensation, crane_lti.cases.compensation_cases,
crane_lti.report.markdown_control).

Short runs (60 s, 2 sea realizations, 2 torque limits): the structure and the identities
of ``results["control"]``; the full headline runs in ``crane-lti reproduce``.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_lti import CraneParams
from crane_lti.cases.compensation import LEVELS, HeadlineLevel, control_results, trim_check
from crane_lti.cases.compensation_cases import (
    TOLERANCE,
    headline_design,
    headline_scenario,
    jonswap_design,
    max_abs_z,
    report_design,
)
from crane_lti.cases.robust_study import ROBUST_KEYS
from crane_lti.cli import main
from crane_lti.report.control_statements import TARGETS, _get, judge, statements
from crane_lti.report.markdown_control import control_markdown
from crane_lti.validation import parse_scenario, spawn_seeds

ROOT = Path(__file__).resolve().parents[1]
LEVEL = HeadlineLevel("test", 60.0, 2, (2e8, 5e7), seed=7, robust_runs=2, robust_interior=1)
CASE_FIELDS = ("rms_open", "rms_closed", "attenuation_db", "peak_M", "peak_F",
               "saturated_fraction", "h_norm_max")


@pytest.fixture(scope="module")
def headline():
    control, data = control_results(level=LEVEL, progress=False)
    return json.loads(json.dumps(control)), data


@pytest.mark.slow
def test_every_key_of_the_issue_is_there(headline):
    c, _ = headline
    for k in ("seed_compensation", "seed_compensation_linear", "jonswap_compensation"):
        assert set(CASE_FIELDS) <= set(c[k]), k
    assert set(c["irregular_waves"]) >= {"runs", "stable_runs", "rms_open_mean",
                                         "rms_closed_mean", "attenuation_db_min",
                                         "attenuation_db_mean"}
    assert {r["case"] for r in c["robustness"]} == {
        "lag 0.1 s", "payload -20 %", "payload +20 %", "delay 1 sample",
        "delay 1 sample (redesigned)", "sea Tp 8 s", "sea Tp 12 s", "Ts 0.05 s (redesigned)",
        "Ts 0.2 s (redesigned)", "sea, delay 1 sample (redesigned)"}
    for r in c["robustness"]:
        assert set(r) >= {"case", "attenuation_db", "stable"}
    for v in c["limit"].values():
        assert v["rms_predicted"] > 0 and v["rms_achieved"] > 0
    mp = c["mpc"]
    assert mp["limits_M"] == [2e8, 5e7]
    for k in ("attenuation_db_mpc", "attenuation_db_linear", "stable_mpc", "stable_linear"):
        assert len(mp[k]) == 2
    assert mp["solve_ms_p99"] >= mp["solve_ms_median"] > 0
    assert "trim_infeasible" not in c
    for k in ("robust", "robust_report_waves"):
        r = c[k]
        assert set(r) >= set(ROBUST_KEYS) and r["runs"] == len(r["table"]) == 2
        att = [row["attenuation_db"] for row in r["table"]]
        assert r["attenuation_db_min"] == min(att) and r["attenuation_db_mean"] == (
            pytest.approx(sum(att) / 2, rel=1e-12))
        assert r["attenuation_db_min"] <= r["attenuation_db_p10"] <= r["attenuation_db_mean"]
        assert all(row["draw"]["lag"] is not None for row in r["table"])
    assert "Hs" in c["robust"]["uncertainty"] and "Hs" not in c["robust_report_waves"][
        "uncertainty"]


@pytest.mark.slow
def test_attenuation_is_the_ratio_of_the_rms(headline):
    c, _ = headline
    for k in ("seed_compensation", "seed_compensation_linear", "jonswap_compensation"):
        r = c[k]
        assert r["attenuation_db"] == pytest.approx(
            20 * math.log10(r["rms_open"] / r["rms_closed"]), abs=1e-9)
        assert r["saturated_fraction"] == 0.0  # the headline designs stay inside the limits
        assert r["peak_M"] < 2e8 and r["peak_F"] < 3e7
        assert r["h_norm_max"] < 1e-6


@pytest.mark.slow
def test_exact_model_rows_are_the_cases(headline):
    c, _ = headline
    em = c["exact_model"]
    assert set(em) == {"report_waves", "jonswap"}
    for waves, full, linear in (("report_waves", "seed_compensation", "seed_compensation_linear"),
                                ("jonswap", "jonswap_compensation", None)):
        assert set(em[waves]) == {"linear", "exact_output", "exact_output_and_dynamics"}
        for k in ("attenuation_db", "rms_closed", "stable"):
            assert em[waves]["exact_output_and_dynamics"][k] == c[full][k]
            if linear:
                assert em[waves]["linear"][k] == c[linear][k]
    # the exact parts do not lose against the linear design on the same waves
    for waves in em:
        assert (em[waves]["exact_output_and_dynamics"]["rms_closed"]
                < em[waves]["linear"]["rms_closed"])


@pytest.mark.slow
def test_the_exact_load_point_beats_the_linear_one(headline):
    c, _ = headline
    assert c["seed_compensation"]["attenuation_db"] > c["seed_compensation_linear"][
        "attenuation_db"]
    # the same design: the same H2 prediction
    assert c["limit"]["seed_compensation"]["rms_predicted"] == pytest.approx(
        c["limit"]["seed_compensation_linear"]["rms_predicted"], rel=1e-12)


@pytest.mark.slow
def test_stable_flag_is_the_issue_rule(headline):
    c, _ = headline
    for r in [c["seed_compensation"], c["jonswap_compensation"], *c["robustness"]]:
        assert r["stable"] == (r["growth_ratio"] <= 1.5 and r["max_abs_z"] < 1.0)


@pytest.mark.slow
def test_monte_carlo_summary_and_seeds(headline):
    c, _ = headline
    iw = c["irregular_waves"]
    seeds = list(spawn_seeds(LEVEL.seed, LEVEL.realizations))
    assert c["seeds"]["irregular_waves"] == seeds
    assert [r["seed"] for r in iw["table"]] == seeds
    att = [r["attenuation_db"] for r in iw["table"]]
    assert iw["runs"] == 2 and iw["attenuation_db_min"] == min(att)
    assert iw["attenuation_db_mean"] == pytest.approx(np.mean(att), abs=1e-12)
    assert iw["rms_open_mean"] == pytest.approx(np.mean([r["rms_open"] for r in iw["table"]]))
    # the single JONSWAP case is the first realization, rerun with its series
    assert c["jonswap_compensation"]["seed"] == seeds[0]
    assert c["jonswap_compensation"]["rms_closed"] == pytest.approx(iw["table"][0]["rms_closed"],
                                                                    rel=1e-9)


@pytest.mark.slow
def test_payload_cases_are_offset_free(headline):
    c, _ = headline
    rob = {r["case"]: r for r in c["robustness"]}
    for k in ("payload -20 %", "payload +20 %"):
        # the input-bias states remove the wrong trim (3.2e7 -> -1.8e7 / 8.3e7 N m)
        assert rob[k]["offset"] < 5e-3, rob[k]


@pytest.mark.slow
def test_statements_recheck_against_their_source(headline):
    c, _ = headline
    sts = statements(c)
    assert sts
    for s in sts:
        if s.source != "robustness" and "vs clipped" not in s.key:
            assert _get(c, s.source) == s.value, s.key
        assert s.met == judge(s.value, s.relation, s.bound), s.key
    by = {s.key: s for s in sts}
    v = c["seed_compensation"]["attenuation_db"]
    assert by["report waves exact target"].met == (v >= TARGETS["report_waves"][0])
    md = "\n".join(control_markdown(c))
    for s in sts:
        assert s.text in md


@pytest.mark.slow
def test_figures_have_units(headline, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import re

    import matplotlib.pyplot as plt

    from crane_lti.report.figures import control_figures

    _, data = headline
    drawn = []

    def keep(fig, out, name):
        drawn.append((name, fig))
        return f"figures/{name}.png"

    figs = control_figures(data, tmp_path, keep)
    assert set(figs) == {"control_load_point", "control_commands", "control_load_point_jonswap",
                         "control_wave_frf"}
    unit = re.compile(r"\[[^\]]+\]")
    for name, fig in drawn:
        for ax in fig.axes:
            assert unit.search(ax.get_ylabel()), (name, ax.get_ylabel())
            if ax.get_xlabel():
                assert unit.search(ax.get_xlabel()), (name, ax.get_xlabel())
        plt.close(fig)


def test_trim_infeasible_is_reported_not_raised():
    heavy = CraneParams().replace(mL=1e6)
    bad = trim_check(heavy)
    assert bad is not None and abs(bad["M"]) > 2e8
    c, data = control_results(heavy, LEVEL, progress=False)
    assert c["trim_infeasible"]["M"] == pytest.approx(bad["M"]) and data == {}
    assert "Not run with these parameters" in "\n".join(control_markdown(c))
    assert statements(c) == []
    assert trim_check(CraneParams()) is None


def test_the_headline_weights_survive_a_one_sample_delay():
    """Why TOLERANCE = 0.5 m: with 0.01 m the same controller loses stability."""
    p = CraneParams()
    robust = headline_scenario(p, waves="report", duration=60.0, parameters=report_design())
    fragile = headline_scenario(p, waves="report", duration=60.0,
                                parameters=report_design(tolerance=0.01))
    assert TOLERANCE == 0.5
    assert max_abs_z(headline_design(robust), robust, 1, 0.0) < 1.0
    assert max_abs_z(headline_design(fragile), fragile, 1, 0.0) > 1.0


def test_the_typed_cases_are_their_scenario_file():
    """headline_scenario builds what the scenario parser makes of the same table."""
    p = CraneParams()
    true = p.replace(mL=0.8 * p.mL)
    typed = headline_scenario(true, waves="jonswap", duration=60.0, parameters=jonswap_design(),
                              design_params=p, Tp=8.0, lag=0.1, delay=1, limit_M=5e7)
    parsed = parse_scenario({
        "name": "headline", "duration": 60.0, "window": [30.0, 60.0],
        "plant": {"model": "dependent", "params": true.as_dict()},
        "operating_point": {"th2": 0.3, "s": 22.0},
        "controller": {"recipe": "compensator", "Ts": 0.1, "delay": 1,
                       "parameters": jonswap_design()},
        "design": {"params": p.as_dict()},
        "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 8.0, "gamma": 3.3},
        "actuators": {"limits": [5e7, 3e7], "time_constants": [0.1, 0.1]},
    })
    assert json.dumps(typed.to_dict()) == json.dumps(parsed.to_dict())
    report = headline_scenario(p, waves="report", duration=60.0, parameters=report_design())
    assert report.waves == parse_scenario({"waves": {"kind": "report"},
                                           "controller": {"recipe": "compensator"}}).waves


def test_recipe_equals_the_example_design():
    """The recipe with input harmonics is examples/design_lqg.py's design."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import design_lqg
    finally:
        sys.path.pop(0)
    comp, _ = design_lqg.design()
    sc = headline_scenario(CraneParams(), waves="report", duration=60.0,
                           parameters=report_design(exact=False, tolerance=0.01))
    ours = headline_design(sc).controller
    ref = comp.controller
    for k in ("A", "By", "Bu", "C", "Dy", "Du"):
        a, b = getattr(ours, k), getattr(ref, k)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(b).max())), k


def test_levels_and_bad_level():
    assert LEVELS["full"].duration == 600.0 and LEVELS["full"].realizations == 50
    assert LEVELS["full"].mpc_limits == (2e8, 1e8, 7e7, 5e7)
    with pytest.raises(ValueError, match="level must be one of"):
        control_results(level="medium")
    with pytest.raises(ValueError, match="duration"):
        HeadlineLevel("x", 5.0, 1, (2e8,))
    with pytest.raises(ValueError, match="mpc_limits"):
        HeadlineLevel("x", 60.0, 1, ())


@pytest.mark.slow
def test_cli_control_option(tmp_path):
    with pytest.raises(SystemExit, match="--control"):
        main(["reproduce", "--out", str(tmp_path), "--control", "medium"])
    out = tmp_path / "heavy"
    assert main(["reproduce", "--out", str(out), "--no-figures", "--set", "mL=1e6",
                 "--control", "quick"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["control"]["level"] == "quick" and "trim_infeasible" in res["control"]
    assert "control.trim_infeasible.M" in res["units"]
    assert "Not run with these parameters" in (out / "report.md").read_text()
