"""The uncertainty set, the [design] / [plant] separation and the references of a run."""

import json
import math
import pickle

import numpy as np
import pytest

from crane_lti.controllers.robust import parameter_vertices
from crane_lti.errors import ScenarioError
from crane_lti.params import CraneParams
from crane_lti.uncertainty import KEYS, Uncertainty, box_vertices
from crane_lti.validation.runner import (
    RunSpec,
    design_controller,
    design_key,
    realize,
    run_closed_loop,
)
from crane_lti.validation.scenario_file import parse_scenario

DEFAULT = Uncertainty.default()


def test_default_set_is_the_issue_set():
    r = DEFAULT.ranges
    assert r["kw"] == (-0.2, 0.2) and r["dw"] == (-0.3, 0.3) and r["m1"] == (-0.05, 0.05)
    assert r["J1"] == (-0.1, 0.1) and r["k1"] == (-0.1, 0.1) and r["d"] == (-0.3, 0.3)
    assert r["mL"] == (-0.2, 0.2) and r["lag"] == (0.0, 0.1)
    assert r["Hs"] == (1.0, 4.0) and r["Tp"] == (9.0, 13.0) and r["gamma"] == (1.0, 7.0)
    assert r["heading"] == (0.0, math.pi)


@pytest.mark.parametrize("seed", [0, 1, 17, 2**40])
def test_draws_are_reproducible_and_inside_the_ranges(seed):
    nominal = CraneParams().replace(mL=0.6e6)
    a, b = DEFAULT.draw(seed, nominal), DEFAULT.draw(seed, nominal)
    assert a == b and a.seed == seed
    base = nominal.as_dict()
    for k, (lo, hi) in DEFAULT.params.items():
        u = a.params[k] / base[k] - 1.0
        assert lo - 1e-12 <= u <= hi + 1e-12, k  # relative to the given nominal
    assert 0.0 <= a.lag <= 0.1 and a.delay is None
    assert 1.0 <= a.sea["Hs"] <= 4.0 and 9.0 <= a.sea["Tp"] <= 13.0
    assert 1.0 <= a.sea["gamma"] <= 7.0 and a.sea["heading"] in (0.0, math.pi)
    assert a.crane_params(nominal).mL == a.params["mL"]
    json.dumps(a.as_dict())


def test_draws_are_uniform_and_independent_per_key():
    """Means and a correlation over 2000 draws (sampling error ~ 1/sqrt(2000) = 0.022)."""
    unc = Uncertainty(k1=(-0.1, 0.1), lag=(0.0, 0.1), delay=(1, 2), heading=(0.0, 1.0, 2.0))
    pts = [unc.draw(s) for s in range(2000)]
    k1 = np.array([p.params["k1"] for p in pts]) / CraneParams().k1 - 1.0
    lag = np.array([p.lag for p in pts])
    assert abs(k1.mean()) < 0.1 * 4 * 0.022 / math.sqrt(3)
    assert abs(lag.mean() - 0.05) < 0.1 * 4 * 0.022 / math.sqrt(3)
    assert abs(np.corrcoef(k1, lag)[0, 1]) < 4 * 0.022
    assert {p.delay for p in pts} == {1, 2}
    assert sorted({p.sea["heading"] for p in pts}) == [0.0, 1.0, 2.0]
    # a key's draws do not depend on the other keys of the set
    alone = Uncertainty(k1=(-0.1, 0.1))
    assert all(alone.draw(s).params["k1"] == pts[s].params["k1"] for s in range(50))


def test_vertices_and_interior_points():
    unc = Uncertainty(k1=(-0.1, 0.1), mL=(-0.2, 0.2), lag=(0.0, 0.1), delay=(1, 2),
                      Hs=(1.0, 4.0))
    v = unc.vertices()
    assert len(v) == 16 and all(p.sea == {} for p in v)
    p0 = CraneParams()
    assert {(p.params["k1"], p.params["mL"]) for p in v} == {
        (p0.k1 * a, p0.mL * b) for a in (0.9, 1.1) for b in (0.8, 1.2)}
    assert {(p.lag, p.delay) for p in v} == {(0.0, 1), (0.0, 2), (0.1, 1), (0.1, 2)}
    assert len(DEFAULT.vertices()) == 2**8
    box = {"mL": (0.4e6, 0.6e6), "s": (18.0, 24.0)}
    assert parameter_vertices(box) == box_vertices(box)
    inner = unc.interior(5, seed=3)
    assert inner == unc.interior(5, seed=3) and len({p.seed for p in inner}) == 5


def test_round_trips_and_bad_ranges():
    assert Uncertainty(**DEFAULT.as_dict()) == DEFAULT
    assert pickle.loads(pickle.dumps(DEFAULT)) == DEFAULT
    assert Uncertainty.from_table(DEFAULT.as_dict()) == DEFAULT
    assert "Hs" not in DEFAULT.drop("Hs", "Tp").ranges and "kw" in DEFAULT.drop("Hs").ranges
    assert set(DEFAULT.ranges) <= set(KEYS)
    with pytest.raises(ValueError, match="low <= high"):
        Uncertainty(k1=(0.1, -0.1))
    with pytest.raises(TypeError, match="delay must be an integer"):
        Uncertainty(delay=(0.5, 1))
    with pytest.raises(ScenarioError, match="uncertainty.lag"):
        Uncertainty.from_table({"lag": [0.0, 20.0]})


def _scenario(**extra):
    data = {"duration": 60.0, "controller": {"recipe": "compensator", "delay": 1},
            "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0}}
    data.update(extra)
    return parse_scenario(data)


def test_a_plant_only_change_leaves_the_controller_identical():
    base = _scenario()
    plant = _scenario(plant={"params": {"k1": 1.1e6, "mL": 0.6e6}, "delay": 2},
                      actuators={"time_constants": [0.1, 0.1]})
    assert design_key(base) == design_key(plant)
    a, _ = design_controller(base)
    b, _ = design_controller(plant)
    assert set(a.matrices) == set(b.matrices)
    for k, v in a.matrices.items():
        np.testing.assert_array_equal(v, b.matrices[k])  # the same computation
    np.testing.assert_array_equal(a.x_op, b.x_op)
    assert plant.loop_delay == 2 and plant.design_delay == 1
    design = _scenario(design={"params": {"mL": 0.6e6}})
    assert design_key(design) != design_key(base)


def test_realize_draws_the_run_plant_and_keeps_the_design_side():
    sc = _scenario(plant={"params": {"mL": 0.6e6}},
                   uncertainty={"mL": [-0.2, 0.2], "lag": [0.05, 0.1], "delay": [0, 2],
                                "Hs": [1.0, 4.0]})
    run, pt = realize(sc, 11)
    assert run.uncertainty is None and pt == sc.uncertainty.draw(11, sc.params)
    assert run.params.mL == pt.params["mL"] and 0.48e6 <= run.params.mL <= 0.72e6
    assert np.all(run.actuators.actuators.time_constants == pt.lag)
    assert run.loop_delay == pt.delay and run.design_delay == 1
    assert run.waves.parameters["Hs"] == pt.sea["Hs"]
    assert run.design == sc.design
    with pytest.raises(ScenarioError, match="uncertainty.Hs"):
        _scenario(waves={"kind": "report"}, uncertainty={"Hs": [1.0, 2.0]})


def test_an_unstable_open_loop_reports_the_rigid_crane_reference():
    """th2 0.5 rad, s 30 m: the held-trim open loop is unstable (eigenvalue +0.064 1/s)."""
    sc = _scenario(operating_point={"th2": 0.5, "s": 30.0}, duration=120.0,
                   actuators={"limits": [2e8, 1e8]})
    r = run_closed_loop(RunSpec(sc), 3)
    assert r["open_loop_unstable"] and r["reference"] == "rigid"
    assert r["attenuation_db"] == pytest.approx(
        20 * math.log10(r["rms_rigid"] / r["rms_closed"]), rel=1e-12)
    assert r["rms_residual"] <= r["rms_closed"] and r["stable"]
    nominal = run_closed_loop(RunSpec(_scenario()), 3)
    assert not nominal["open_loop_unstable"] and nominal["reference"] == "open_loop"
    assert nominal["attenuation_db"] == pytest.approx(
        20 * math.log10(nominal["rms_open"] / nominal["rms_closed"]), rel=1e-12)


def test_the_target_is_the_design_trim_not_the_plant_trim():
    """A perturbed plant floats elsewhere: P_ref is where the controller holds P."""
    sc = _scenario(plant={"params": {"kw": 0.8 * CraneParams().kw, "m1": 1.05 *
                                     CraneParams().m1}})
    r = run_closed_loop(RunSpec(sc), 5)
    gap = np.hypot(*np.subtract(r["P_ref"], r["P_plant"]))
    assert gap > 0.1  # the boat sits lower: the plant's trim point moves by decimetres
    # the controller holds its own target: the offset is a small part of rms_closed
    assert r["rms_closed"] < 0.2 * gap and r["rms_closed"] >= r["rms_residual"]


def test_the_delay_range_is_the_loop_s():
    """uncertainty (layer 0) cannot import the loop's limit: the two agree."""
    from crane_lti.controllers.protocol import MAX_LOOP_DELAY
    from crane_lti.uncertainty import LIMITS

    assert LIMITS["delay"] == (0, MAX_LOOP_DELAY)


def test_stable_needs_the_run_loop_rho_and_no_saturation_lock():
    """An unmodelled sample of delay: max |z| 1.706, M saturated; the growth ratio passes."""
    sc = _scenario(controller={"recipe": "compensator", "delay": 0}, plant={"delay": 1})
    r = run_closed_loop(RunSpec(sc), 3)
    assert r["delay"] == 1 and r["design_delay"] == 0
    assert r["loop_rho"] > 1.5 and r["saturation_lock"] and not r["stable"]
    assert r["growth_ratio"] < 1.5  # the old rule alone would have said "stable"
    ok = run_closed_loop(RunSpec(_scenario()), 3)
    assert ok["loop_rho"] < 1.0 and ok["stable"] and not ok["saturation_lock"]


def test_validate_records_each_run_draw_and_summarises_the_set(tmp_path):
    from crane_lti.validation import validate

    sc = _scenario(runs=2, plant={"params": {"mL": 0.6e6}},
                   uncertainty={"k1": [-0.1, 0.1], "lag": [0.0, 0.1], "Hs": [1.0, 3.0]})
    res = validate(sc, tmp_path, duration=30.0, workers=1, figures=False, progress=False)
    draws = [r["draw"] for r in res["runs"]]
    assert [d["seed"] for d in draws] == [r["seed"] for r in res["runs"]]
    for r, d in zip(res["runs"], draws, strict=True):
        assert d == sc.uncertainty.draw(r["seed"], sc.params).as_dict()
    assert res["scenario"]["design"]["params"] == {} and res["scenario"]["plant"]["delay"] == 1
    assert res["operating_point"]["P_ref"] != res["operating_point"]["P_plant"]
    text = (tmp_path / "summary.md").read_text()
    assert "## Uncertainty" in text and "design (what it knows)" in text
    assert json.loads((tmp_path / "results.json").read_text())["runs"][0]["draw"] == draws[0]
