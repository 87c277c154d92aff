"""Scenario files: the examples parse, defaults are the compensation scenario, bad files fail."""

import copy
import json
import pickle
import tomllib
from pathlib import Path

import numpy as np
import pytest

from crane_lti.errors import ScenarioError
from crane_lti.models.waves import WaveForces, jonswap_sea, report_wave_forces
from crane_lti.params import CraneParams
from crane_lti.validation.scenario_file import Scenario, load_scenario, parse_scenario
from crane_lti.validation.specs import WaveSpec

#: The scenario files (an operability study, with [poses], is not one: tests/test_operability.py)
SCENARIOS = sorted(p for p in (Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml")
                   if "poses" not in tomllib.loads(p.read_text()))
MINIMAL = {"controller": {"recipe": "compensator"}}


def test_there_are_example_scenarios():
    assert len(SCENARIOS) >= 4


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_example_scenarios_parse_and_build(path):
    sc = load_scenario(path)
    assert isinstance(sc, Scenario) and sc.name == path.stem and sc.source == path.resolve()
    waves = sc.waves.build(sc.params, seed=123)
    assert isinstance(waves, WaveForces)
    F = waves.forces(np.linspace(0.0, 10.0, 11))
    assert F.shape == (11, 2) and np.all(np.isfinite(F))
    json.dumps(sc.to_dict())
    assert pickle.loads(pickle.dumps(sc)).to_dict() == sc.to_dict()


def test_compensation_example_values():
    sc = load_scenario(next(p for p in SCENARIOS if p.stem == "compensation_jonswap"))
    assert sc.model == "dependent" and sc.runs == 8 and sc.seed == 2024
    assert sc.window == (300.0, 600.0) and sc.duration == 600.0
    np.testing.assert_array_equal(sc.sensors.sigma, [0.01, 3e-4, 1e-4, 1e-3])
    assert sc.executor.kind == "process" and sc.executor.workers == 2
    assert sc.controller.recipe == "compensator" and sc.controller.Ts == 0.1
    wf = sc.waves.build(sc.params, seed=5)
    ref = jonswap_sea(2.0, 10.0, 3.3, seed=5)
    np.testing.assert_array_equal(wf.sea.phases, ref.phases)


def test_defaults_are_the_compensation_scenario():
    sc = parse_scenario(MINIMAL)
    assert sc.model == "dependent" and sc.params == CraneParams()
    assert sc.operating_point == {"th2": 0.3, "s": 22.0}
    assert sc.waves.kind == "jonswap"
    assert sc.waves.parameters["Hs"] == 2.0 and sc.waves.parameters["Tp"] == 10.0
    assert sc.waves.parameters["gamma"] == 3.3
    np.testing.assert_array_equal(sc.sensors.sigma, [0.01, 3e-4, 1e-4, 1e-3])
    np.testing.assert_array_equal(sc.actuators.actuators.limits, [2e8, 3e7])
    assert sc.duration == 600.0 and sc.window == (300.0, 600.0)
    assert sc.runs == 1 and sc.executor.kind == "process" and sc.controller.delay == 0
    with pytest.raises(ValueError, match="seed"):
        sc.waves.build(sc.params)


def test_the_typed_wave_specs_are_the_file_defaults():
    assert parse_scenario(MINIMAL).waves == WaveSpec.jonswap()
    assert parse_scenario({**MINIMAL, "waves": {"kind": "report"}}).waves == WaveSpec.report()
    tp8 = parse_scenario({**MINIMAL, "waves": {"kind": "jonswap", "Tp": 8.0}}).waves
    assert tp8 == WaveSpec.jonswap(Tp=8.0)
    assert list(tp8.parameters) == list(WaveSpec.jonswap().parameters)


def test_report_and_overrides():
    data = {**MINIMAL, "waves": {"kind": "report"}, "plant": {"params": {"mL": 6e5}}}
    sc = parse_scenario(data)
    assert sc.params.mL == 6e5
    t = np.linspace(0, 50, 51)
    forces = sc.waves.build(sc.params).forces(t)
    np.testing.assert_array_equal(forces, report_wave_forces().forces(t))


def test_controller_file_resolved_against_the_scenario(tmp_path):
    (tmp_path / "ctrl.npz").write_bytes(b"x")
    text = '[controller]\nfile = "ctrl.npz"\nTs = 0.05\n'
    (tmp_path / "s.toml").write_text(text)
    sc = load_scenario(tmp_path / "s.toml")
    assert sc.controller.file == tmp_path / "ctrl.npz" and sc.controller.recipe is None
    (tmp_path / "t.toml").write_text('[controller]\nfile = "missing.npz"\n')
    with pytest.raises(ScenarioError, match="controller.file"):
        load_scenario(tmp_path / "t.toml")
    unchecked = load_scenario(tmp_path / "t.toml", check_files=False)
    assert unchecked.controller.file.name == "missing.npz"
    (tmp_path / "bad.toml").write_text("duration = = 3\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(tmp_path / "bad.toml")


def _with(path: str, value):
    data = copy.deepcopy(MINIMAL)
    *parents, last = path.split(".")
    d = data
    for p in parents:
        d = d.setdefault(p, {})
    d[last] = value
    return data


BAD = [
    ("waves.kind", "calm", "waves.kind", "report, regular, jonswap"),
    ("plant.model", "full", "plant.model", "dependent, reduced, reduced_locked"),
    ("bogus", 1, "bogus", "accepted keys"),
    ("waves.Hs", -1.0, "waves.Hs", "> 0"),
    ("waves.gamma", 20.0, "waves.gamma", "<= 10"),
    ("waves.sampling", "strip", "waves.sampling", "point, half_hull"),
    ("waves.half_length", 10.0, "waves.half_length", "half_hull"),
    ("waves.n_components", 2.5, "waves.n_components", "integer"),
    ("waves.jitter", 1, "waves.jitter", "True or False"),
    ("waves.omega_range", [2.0, 1.0], "waves.omega_range", "high > low"),
    ("plant.params.mL", -1.0, "plant.params.mL", ">= 0"),
    ("plant.params.bogus", 1.0, "plant.params.bogus", "accepted keys"),
    ("plant.params", 3, "plant.params", "table"),
    ("operating_point.s", 0.0, "operating_point.s", "> 0"),
    ("operating_point.th3", 0.0, "operating_point.th3", "th2, s"),
    ("sensors.sigma", [1.0, 2.0], "sensors.sigma", "list of 4"),
    ("sensors.sigma", [0.1, -0.1, 0.0, 0.0], "sensors", "sigma"),
    ("sensors.names", "y1", "sensors.names", "list"),
    ("actuators.limits", [0.0, 1.0], "actuators.limits[0]", "> 0"),
    ("actuators.time_constants", [0.1, 0.1, 0.1], "actuators.time_constants", "[M, F]"),
    ("actuators.s_range", [30.0, 20.0], "actuators.s_range", "high > low"),
    ("window", [100.0, 700.0], "window", "duration"),
    ("runs", 0, "runs", ">= 1"),
    ("seed", -1, "seed", ">= 0"),
    ("executor.kind", "slurm", "executor.kind", "process, dask"),
    ("executor.address", "tcp://x:8786", "executor.address", "dask"),
    ("executor.workers", 0, "executor.workers", ">= 1"),
    ("controller.delay", 3, "controller.delay", "<= 2"),
    ("plant.delay", 6, "plant.delay", "<= 5"),
    ("design.delay", 3, "design.delay", "<= 2"),
    ("design.params", {"mX": 1.0}, "design.params.mX", "mL"),
    ("design.params", {"mL": -1.0}, "design.params.mL", ">= 0"),
    ("design.time_constants", [0.1], "design.time_constants", "[M, F]"),
    ("design.waves", {"kind": "jonswap", "Hs": -1.0}, "design.waves.Hs", "> 0"),
    ("design.extra", 1, "design.extra", "params, delay"),
    ("uncertainty.k1", [-0.1], "uncertainty.k1", "[low, high]"),
    ("uncertainty.k1", [-1.5, 0.1], "uncertainty.k1", "low > -1"),
    ("uncertainty.delay", [0, 9], "uncertainty.delay", "[0, 5]"),
    ("uncertainty.gamma", [0.5, 3.0], "uncertainty.gamma", "[1, 10]"),
    ("uncertainty.heading", [], "uncertainty.heading", "non-empty"),
    ("uncertainty.mX", [0.0, 0.1], "uncertainty.mX", "unknown"),
    ("controller.parameters", {"design_params": {"mL": 1.0}},
     "controller.parameters.design_params", "[design] params"),
    ("controller.Ts", 0.0, "controller.Ts", "> 0"),
    ("controller.file", "c.npz", "controller", "exactly one"),
    ("controller.recipe", "", "controller.recipe", "non-empty"),
    ("controller.recipe", "lqg", "controller.recipe", "compensator, dlqr, mpc, file"),
    ("duration", "long", "duration", "real number"),
]


@pytest.mark.parametrize("path,value,key,accepted", BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_scenarios_name_the_key_and_the_accepted_values(path, value, key, accepted):
    with pytest.raises(ScenarioError, match=accepted.replace("[", r"\[").replace("]", r"\]")) as e:
        parse_scenario(_with(path, value), check_files=False)
    assert e.value.key == key
    assert repr(key) in str(e.value)


def test_regular_wave_needs_amplitude_and_controller_is_required():
    with pytest.raises(ScenarioError, match="waves.amplitude") as e:
        parse_scenario({**MINIMAL, "waves": {"kind": "regular", "omega": 0.5}})
    assert "required" in str(e.value)
    with pytest.raises(ScenarioError, match="controller"):
        parse_scenario({})
    with pytest.raises(ScenarioError, match="waves.Hs"):
        parse_scenario({**MINIMAL, "waves": {"kind": "regular", "amplitude": 1.0, "omega": 0.5,
                                             "Hs": 2.0}})
    err = pickle.loads(pickle.dumps(ScenarioError("waves.kind", "bad")))
    assert err.key == "waves.kind" and str(err) == "scenario key 'waves.kind': bad"


def test_locked_rod_measures_no_s_by_default():
    sc = parse_scenario({**MINIMAL, "plant": {"model": "reduced_locked"}})
    assert sc.sensors.names == ("y1", "th1", "th2")
    np.testing.assert_array_equal(sc.sensors.sigma, [0.01, 3e-4, 1e-4])


def test_examples_are_valid_toml_with_known_sections():
    for path in SCENARIOS:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
        assert "controller" in data


# ------------------------------------------------------------------ issue 16: waves.validity
def test_waves_validity_key():
    import re
    import warnings

    from crane_lti.errors import HullModelValidityError, HullModelValidityWarning

    assert parse_scenario(MINIMAL).waves.parameters["validity"] == "warn"
    regular = {"kind": "regular", "amplitude": 1.0, "omega": 2.0}
    for value in ("warn", "error", "ignore"):
        sc = parse_scenario({**MINIMAL, "waves": {**regular, "validity": value}})
        assert sc.waves.parameters["validity"] == value
        assert pickle.loads(pickle.dumps(sc)).waves == sc.waves
        assert sc.to_dict()["waves"]["validity"] == value
    sc = parse_scenario({**MINIMAL, "waves": {**regular, "validity": "error"}})
    with pytest.raises(HullModelValidityError, match=re.escape("100.0 %")):
        sc.waves.build(sc.params)
    sc = parse_scenario({**MINIMAL, "waves": {**regular, "validity": "ignore"}})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = sc.waves.build(sc.params)
    with pytest.warns(HullModelValidityWarning, match="its one frequency is 2 rad/s"):
        loud = parse_scenario({**MINIMAL, "waves": regular}).waves.build(sc.params)
    np.testing.assert_array_equal(quiet.amplitudes, loud.amplitudes)
    # the scenario: omega_range = [100, 1000] rad/s
    far = parse_scenario({**MINIMAL, "waves": {"kind": "jonswap", "omega_range": [100, 1000]}})
    with pytest.warns(HullModelValidityWarning, match=re.escape("span 1")):
        far.waves.build(far.params, seed=3)
    with pytest.raises(ScenarioError, match="must be one of warn, error, ignore") as e:
        parse_scenario({**MINIMAL, "waves": {"validity": "loud"}})
    assert e.value.key == "waves.validity"
    with pytest.raises(ScenarioError, match="accepted keys") as e:  # no sea: no hull model
        parse_scenario({**MINIMAL, "waves": {"kind": "report", "validity": "error"}})
    assert e.value.key == "waves.validity"


def test_example_scenarios_and_typed_specs_build_quietly():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for path in SCENARIOS:
            sc = load_scenario(path)
            sc.waves.build(sc.params, seed=2024)
        for Tp in (10.0, 12.0):
            WaveSpec.jonswap(Tp=Tp).build(CraneParams(), seed=2024)
    assert WaveSpec.jonswap(validity="ignore").parameters["validity"] == "ignore"


def test_physically_meaningless_plant_parameters_name_the_key():
    with pytest.raises(ScenarioError, match="physically meaningless") as e:
        parse_scenario({**MINIMAL, "plant": {"params": {"mL": 1e308}}})
    assert e.value.key == "plant.params.mL" and "accepted [0, 1e+12] kg" in str(e.value)
def test_runs_and_duration_bounds():
    """Issue 16: MAX_RUNS is the file's cap and Scenario's (replace, as validate(runs=));
    a recipe's duration is a whole number of Ts, at most MAX_LOOP_SAMPLES samples."""
    import dataclasses

    from crane_lti.validation.specs import MAX_RUNS

    base = {"controller": {"recipe": "compensator", "Ts": 0.05}}
    assert parse_scenario({**base, "runs": MAX_RUNS}).runs == MAX_RUNS
    with pytest.raises(ScenarioError, match=r"'runs': runs must be >= 1 and <= 100000"):
        parse_scenario({**base, "runs": MAX_RUNS + 1})
    sc = parse_scenario({**base, "duration": 99999.95})  # 2e6 samples: the limit
    with pytest.raises(ValueError, match=r"runs must be >= 1 and <= 100000, got 1000000000"):
        dataclasses.replace(sc, runs=10**9)
    with pytest.raises(ScenarioError, match=r"'duration': duration = 100000 s at Ts = 0.05 s is "
                                            r"2e\+06 samples, more than MAX_LOOP_SAMPLES"):
        parse_scenario({**base, "duration": 100000.0})  # one sample more
    with pytest.raises(ScenarioError, match=r"duration = 3.01 s is 60.2 sample periods of "
                                            r"controller.Ts = 0.05 s.*e.g. 3 s"):
        parse_scenario({**base, "duration": 3.01})
    with pytest.raises(ValueError, match=r"duration = 1e\+07 s at Ts = 0.05 s is 2e\+08"):
        dataclasses.replace(sc, duration=1e7)
    # a controller file brings its own Ts: only duration > 0 here, the run checks its span
    f = {"controller": {"file": "ctrl.json"}, "duration": 3.01}
    assert parse_scenario(f, check_files=False).duration == 3.01
