"""``crane-lti validate``: the example scenarios run, results.json and figures, errors."""

import json
import math
import runpy
import tomllib
from pathlib import Path

import pytest

from crane_lti.cli import main
from crane_lti.validation import spawn_seeds

ROOT = Path(__file__).resolve().parents[1]
#: The scenario files (an operability study, with [poses], is not one: tests/test_operability.py)
SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.toml")
                   if not {"poses", "maneuver"} & set(tomllib.loads(p.read_text())))
#: Maneuver scenarios (their metrics: tests/test_maneuver_run.py).
MANEUVERS = sorted(p for p in (ROOT / "scenarios").glob("*.toml")
                   if "maneuver" in tomllib.loads(p.read_text()))
COLUMNS = ("rms_ref", "peak_ref", "rms_mean", "rms_open", "attenuation_db", "peak_M",
           "saturated_fraction", "growth_ratio", "stable")


def validate(path, out, *extra):
    return main(["validate", str(path), "--out", str(out), "--no-progress", *extra])


def _scenario(path):
    """A scenario run on a dask executor starts a LocalCluster: slow, and in the one
    xdist group of such tests (conftest.py)."""
    dask = tomllib.loads(path.read_text()).get("executor", {}).get("kind") == "dask"
    marks = [pytest.mark.slow, pytest.mark.xdist_group("dask")] if dask else []
    return pytest.param(path, id=path.stem, marks=marks)


@pytest.mark.parametrize("path", MANEUVERS, ids=[p.stem for p in MANEUVERS])
def test_example_maneuvers_refuse_a_run_too_short(path, tmp_path):
    """``--duration`` shorter than the maneuver and its after window: one line naming
    the key (the full runs: tests/test_maneuver_run.py and reproduce)."""
    with pytest.raises(SystemExit, match="duration"):
        validate(path, tmp_path, "--duration", "3", "--runs", "1", "--workers", "1")


@pytest.mark.parametrize("path", [_scenario(p) for p in SCENARIOS])
def test_example_scenarios_run(path, tmp_path, capsys):
    assert validate(path, tmp_path, "--duration", "3", "--runs", "1", "--workers", "1") == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"wrote {tmp_path}/results.json: 1 run(s), attenuation")
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["scenario"]["name"] == path.stem and res["scenario"]["duration"] == 3.0
    assert res["scenario"]["window"] == [1.5, 3.0]
    (run,) = res["runs"]
    assert run["seed"] == run["wave_seed"] == res["seeds"][0]
    assert res["seeds"] == list(spawn_seeds(res["scenario"]["seed"], 1))
    for key in COLUMNS:
        assert key in run and key in res["aggregate"] and key in res["units"]
    assert res["units"]["attenuation_db"] == "dB" and res["units"]["peak_M"] == "N m"
    # 3 s are the start transient: the numbers are finite, their size is for long runs
    assert run["rms_open"] > 0 and run["rms_ref"] > 0 and math.isfinite(run["attenuation_db"])
    assert res["controller"]["Ts"] == res["scenario"]["controller"]["Ts"]
    for fig in ("load_point.png", "inputs.png", "waves.png"):
        assert (tmp_path / fig).stat().st_size > 10_000
    assert res["figures"] == ["load_point.png", "inputs.png", "waves.png"]
    summary = (tmp_path / "summary.md").read_text()
    assert summary.startswith(f"# Validation summary: {path.stem}")
    for heading in ("## Scenario", "## Controller", "## Metrics", "## Warnings",
                    "![load_point](load_point.png)"):
        assert heading in summary
    assert f"| attenuation (reference / closed RMS) | {run['attenuation_db']:.4g} dB |" in summary


def test_several_runs_aggregate(tmp_path):
    path = ROOT / "scenarios" / "report_waves.toml"
    assert validate(path, tmp_path, "--duration", "3", "--runs", "2", "--workers", "1",
                    "--no-figures") == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["n_runs"] == 2 and len(res["runs"]) == 2
    a = [r["rms_ref"] for r in res["runs"]]
    agg = res["aggregate"]["rms_ref"]
    assert agg["mean"] == pytest.approx(sum(a) / 2) and agg["min"] == min(a)
    assert a[0] != a[1]  # the sensor noise differs by seed (the report's waves do not)
    assert not (tmp_path / "inputs.png").exists()


def _error(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as info:
        main(list(argv))
    msg = str(info.value.code)
    assert "\n" not in msg and msg.startswith("crane-lti: error: ")
    return msg


def test_errors_are_one_line(tmp_path, capsys):
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    # the output folder is checked first, before the scenario is even read
    msg = _error(capsys, "validate", str(tmp_path / "none.toml"), "--out", str(afile))
    assert "--out" in msg and "not a folder" in msg
    msg = _error(capsys, "validate", str(tmp_path / "none.toml"), "--out", str(tmp_path))
    assert "no such scenario file" in msg
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\nrecipe = "compensator"\n[waves]\nkind = "calm"\n')
    msg = _error(capsys, "validate", str(bad), "--out", str(tmp_path))
    assert "'waves.kind'" in msg and "report, regular, jonswap" in msg
    bad.write_text('[controller]\nrecipe = "compensator"\nparameters = { wave_model = 3 }\n')
    msg = _error(capsys, "validate", str(bad), "--out", str(tmp_path))
    assert "'controller.parameters.wave_model'" in msg and "harmonics, jonswap" in msg
    good = ROOT / "scenarios" / "report_waves.toml"
    assert "--runs" in _error(capsys, "validate", str(good), "--out", str(tmp_path), "--runs",
                              "0")
    assert "--duration" in _error(capsys, "validate", str(good), "--out", str(tmp_path),
                                  "--duration", "nan")
    assert not (tmp_path / "results.json").exists()


def test_synthesis_scripts_then_validate(tmp_path):
    """examples/design_lqg.py and design_mpc.py write files that validate loads."""
    lqg = runpy.run_path(str(ROOT / "examples" / "design_lqg.py"))
    lqg["main"](["--out", str(tmp_path / "lqg.json"),
                 "--out-exact", str(tmp_path / "lqg_exact.json")])
    mpc = runpy.run_path(str(ROOT / "examples" / "design_mpc.py"))
    mpc["main"](["--out", str(tmp_path / "mpc.json"), "--t-end", "10", "--limits", "2e8"])
    kinds = {}
    for name in ("lqg.json", "lqg_exact.json", "mpc.json"):
        sc = tmp_path / f"{name}.toml"
        sc.write_text(f'name = "{name}"\nduration = 3.0\n[controller]\nfile = "{name}"\n'
                      '[waves]\nkind = "report"\n')
        out = tmp_path / name.replace(".json", "")
        assert validate(sc, out, "--workers", "1", "--no-figures") == 0
        res = json.loads((out / "results.json").read_text())
        kinds[name] = res["controller"]["kind"]
        assert res["runs"][0]["rms_open"] > res["runs"][0]["rms_ref"]
    assert kinds == {"lqg.json": "LinearController", "lqg_exact.json": "ExactOutputController",
                     "mpc.json": "MPC"}
    # report_waves.toml designs the same headline controller by recipe: identical runs
    assert validate(ROOT / "scenarios" / "report_waves.toml", tmp_path / "recipe",
                    "--duration", "3", "--no-figures") == 0
    by_recipe = json.loads((tmp_path / "recipe" / "results.json").read_text())["runs"]
    by_file = json.loads((tmp_path / "lqg_exact" / "results.json").read_text())["runs"]
    assert by_recipe == by_file
    # a file designed for another operating point is refused, naming what differs
    sc = tmp_path / "other.toml"
    sc.write_text('[controller]\nfile = "lqg.json"\n[operating_point]\nth2 = 0.4\n'
                  '[waves]\nkind = "report"\n')
    with pytest.raises(SystemExit, match="designed at q0"):
        validate(sc, tmp_path / "other")


def test_runs_and_duration_bounded_before_any_work(capsys, tmp_path):
    """Issue 16: --runs has the file's cap (MAX_RUNS) and is checked before the output
    folder is made; a huge --duration names the sample limit and the memory."""
    good = ROOT / "scenarios" / "report_waves.toml"
    out = tmp_path / "new"
    msg = _error(capsys, "validate", str(good), "--out", str(out), "--runs", "1000000000")
    assert "--runs: must be <= 100000 (MAX_RUNS" in msg and not out.exists()
    msg = _error(capsys, "validate", str(good), "--out", str(out), "--duration", "1e12")
    assert "duration = 1e+12 s at Ts = 0.1 s is 1e+13 samples, more than MAX_LOOP_SAMPLES" in msg
    assert "Unable to allocate" not in msg and "8.88 PiB" in msg
    msg = _error(capsys, "validate", str(good), "--out", str(out), "--duration", "2.05")
    assert "duration = 2.05 s is 20.5 sample periods of controller.Ts = 0.1 s" in msg
    assert not (out / "results.json").exists()
