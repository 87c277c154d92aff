"""Load-transfer maneuvers in the validation engine: the [maneuver] table's rules in
scenario files (errors name the key) and one short maneuver on the reduced model."""

import json

import pytest

from crane_lti.cli import main
from crane_lti.errors import ScenarioError
from crane_lti.validation.maneuver_metrics import MANEUVER_METRICS, settling_time
from crane_lti.validation.maneuver_run import maneuver_grid_of
from crane_lti.validation.scenario_file import load_scenario

BASE = """
duration = {duration}
runs = 1
seed = 7
[plant]
model = "{model}"
[operating_point]
th2 = 0.3
s = 22.0
[controller]
recipe = "{recipe}"
Ts = 0.1
delay = 1
{parameters}
[waves]
kind = "jonswap"
Hs = 2.0
Tp = 10.0
[executor]
workers = 1
[maneuver]
{maneuver}
"""
LUFF = 'waypoints = [[5.0, 0.3, 22.0], [35.0, 0.4, 23.0]]'


def scenario(tmp_path, maneuver=LUFF, model="reduced", recipe="compensator", duration=80.0,
             parameters=""):
    path = tmp_path / "man.toml"
    path.write_text(BASE.format(maneuver=maneuver, model=model, recipe=recipe,
                                duration=duration, parameters=parameters))
    return load_scenario(path)


@pytest.mark.parametrize("table, key, match", [
    (LUFF + '\nspeed = 2.0', "maneuver.speed", "unknown key"),
    ('waypoints = [[5.0, 0.35, 22.0], [35.0, 0.4, 23.0]]', "maneuver.waypoints",
     "operating point"),
    ('waypoints = [[5.0, 0.3, 22.0], [5.0, 0.4, 23.0]]', "maneuver.waypoints",
     "strictly increasing"),
    ('waypoints = [[-1.0, 0.3, 22.0], [5.0, 0.4, 23.0]]', "maneuver.waypoints", ">= 0"),
    ('waypoints = [[5.0, 0.3, 22.0]]', "maneuver.waypoints", "at least 2"),
    ('waypoints = [[5.0, 0.3, 22.0], [5.0, 0.4]]', "maneuver.waypoints", "three"),
    (LUFF + '\nprofile = "linear"', "maneuver.profile", "jerk_limited, cubic"),
    ('profile = "cubic"', "maneuver.waypoints", "required"),
    ('waypoints = [[5.0, 0.3, 22.0], [95.0, 0.4, 23.0]]', "maneuver.waypoints",
     "after the end of the run"),
    ('waypoints = [[5.0, 0.3, 22.0], [55.0, 0.4, 23.0]]', "maneuver.waypoints",
     "after-arrival window's 30 s"),
])
def test_waypoint_rules_name_the_key(tmp_path, table, key, match):
    with pytest.raises(ScenarioError, match=match) as err:
        scenario(tmp_path, maneuver=table)
    assert err.value.key == key


def test_locked_rod_refuses_moving_s_and_other_recipes(tmp_path):
    with pytest.raises(ScenarioError, match="reduced_locked") as err:
        scenario(tmp_path, model="reduced_locked")
    assert err.value.key == "maneuver.waypoints"
    sc = scenario(tmp_path, model="reduced_locked",
                  maneuver='waypoints = [[5.0, 0.3, 22.0], [35.0, 0.4, 22.0]]')
    assert maneuver_grid_of(sc) == ([0.3, 0.4], [22.0])
    with pytest.raises(ScenarioError) as err:
        scenario(tmp_path, recipe="dlqr")
    assert err.value.key == "controller.recipe"


def test_grid_from_parameters_and_its_checks(tmp_path):
    sc = scenario(tmp_path)
    assert maneuver_grid_of(sc) == ([0.3, 0.4], [22.0, 23.0])
    assert sc.to_dict()["maneuver"]["profile"] == "jerk_limited"
    sc = scenario(tmp_path, parameters="parameters = { grid_th2 = [0.3, 0.35, 0.4] }")
    assert maneuver_grid_of(sc)[0] == [0.3, 0.35, 0.4]
    sc = scenario(tmp_path, parameters="parameters = { grid_th2 = [0.3, 0.35] }")
    with pytest.raises(ScenarioError, match="cover") as err:
        maneuver_grid_of(sc)
    assert err.value.key == "controller.parameters.grid_th2"


def test_settling_time_of_a_decaying_error():
    import numpy as np

    t = np.arange(0.0, 100.0, 0.1)
    e = 0.01 + np.where(t < 40.0, 0.0, 0.5 * np.exp(-(t - 40.0) / 2.0))
    ts = settling_time(t, e, 40.0, 0.015)
    assert 2.0 < ts < 8.0
    assert settling_time(t, np.full(t.shape, 1.0), 40.0, 0.5) is None


def test_short_maneuver_on_the_reduced_model(tmp_path, capsys):
    """A luff 0.3 -> 0.4 rad with s 22 -> 23 m in 30 s, held to 80 s, in JONSWAP Hs 2 m
    at 10 Hz with one sample of delay and noise: the engine's metrics under the issue's
    names, the grid in results.json, the load point within 2 cm RMS along the path."""
    scenario(tmp_path)
    assert main(["validate", str(tmp_path / "man.toml"), "--out", str(tmp_path / "out"),
                 "--no-progress"]) == 0
    assert "maneuver RMS |P - P_ref(t)|" in capsys.readouterr().out
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    assert res["figures"] == ["maneuver.png"] and (tmp_path / "out" / "maneuver.png").is_file()
    run = res["runs"][0]
    assert set(MANEUVER_METRICS) <= set(run) and set(MANEUVER_METRICS) - {"stable"} <= set(
        res["aggregate"])
    assert res["maneuver"]["grid"] == {"th2": [0.3, 0.4], "s": [22.0, 23.0]}
    assert run["stable"] and run["rms_track_m"] < 0.02 and run["rms_after_m"] < 0.02
    assert run["attenuation_after_db"] > 20.0 and run["saturated_fraction"] < 0.05
    assert res["n_completed"] == 1
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert summary.startswith("# Maneuver summary: ") and "## Maneuver" in summary
    assert "from the first to the last waypoint" in summary and "## Metrics" in summary


def test_reproduce_maneuver_section_keys():
    """reproduce's ``control.maneuver``: the issue's keys; the scheduled design after
    arrival within 3 dB of the static design at the final pose on the same sea (measured
    35.5 against 35.4 dB), the tracking within 2 cm RMS, stable."""
    from crane_lti.params import CraneParams
    from crane_lti.report.maneuver_section import MANEUVER_UNITS, maneuver_section

    data, md = maneuver_section(CraneParams())
    assert MANEUVER_UNITS["control.maneuver.rms_track_m"] == "m"
    keys = {"waypoints", "rms_track_m", "max_track_m", "rms_after_m", "settling_time_s",
            "attenuation_after_db", "attenuation_static_db", "peak_M", "peak_F",
            "saturated_fraction", "stable"}
    assert keys <= set(data)
    assert data["waypoints"] == [[60.0, 0.3, 22.0], [150.0, 0.6, 24.0]]
    assert data["grid"] == {"th2": [0.3, 0.4, 0.5, 0.6], "s": [22.0, 24.0]}
    assert abs(data["attenuation_after_db"] - data["attenuation_static_db"]) < 3.0
    assert data["rms_track_m"] < 0.02 and data["stable"]
    assert data["peak_F"] <= 3e7 and md[0] == "## Load-transfer maneuver"


def test_reproduce_maneuver_not_run_when_the_path_is_infeasible():
    from crane_lti.params import CraneParams
    from crane_lti.report.maneuver_section import maneuver_section

    data, md = maneuver_section(CraneParams().replace(mL=1e6))
    assert "trim M" in data["not_run"] and "Not run with these parameters" in md[-1]


def test_controller_cache_follows_the_maneuver(tmp_path):
    from crane_lti.validation.maneuver_run import maneuver_controller

    a = maneuver_controller(scenario(tmp_path))
    b = maneuver_controller(scenario(tmp_path, maneuver=LUFF.replace("23.0]]", "22.0]]")))
    assert a.reference.pose[-1, 1] == 23.0 and b.reference.pose[-1, 1] == 22.0


def test_locked_rod_luff_runs(tmp_path):
    """A luff alone on the rod-locked model: scheduled over th2 by the measured th2 (the
    rod's s is not measured there), stable."""
    from crane_lti.validation.maneuver_run import run_maneuver
    from crane_lti.validation.runner import RunSpec

    sc = scenario(tmp_path, model="reduced_locked", duration=60.0,
                  maneuver='waypoints = [[5.0, 0.3, 22.0], [25.0, 0.35, 22.0]]')
    out = run_maneuver(RunSpec(sc), 3)
    assert out["grid"] == {"th2": [0.3, 0.35], "s": [22.0]}
    assert out["stable"] and out["peak_F"] is None


def test_reproduce_maneuver_animation(tmp_path):
    """``maneuver.gif``: the reproduce run animated with its sea (a few frames here)."""
    from crane_lti.params import CraneParams
    from crane_lti.report.maneuver_section import maneuver_animation

    entry = maneuver_animation(CraneParams(), tmp_path, fps=1, speed=60.0)
    assert entry["path"] == "maneuver.gif" and (tmp_path / "maneuver.gif").stat().st_size > 1e4
