"""Operability studies (issue 19): the study file, the engine, resume, executors, the
operability count, error rows and a row rerun through ``crane-lti validate``.

Short runs (20 s, metric window 10-20 s) on a 2-pose x 2 Hs x 2 Tp grid, one heading,
one realization: the numbers are not physical results, only the same computation
done in several ways.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from crane_lti.cli import main
from crane_lti.errors import ScenarioError
from crane_lti.validation.operability import rerun_cell, run_operability, study_records
from crane_lti.validation.operability_results import RUN_COLUMNS, pose_operability, study_table
from crane_lti.validation.scatter import read_scatter_csv, scatter_on_grid
from crane_lti.validation.scenario_file import load_scenario
from crane_lti.validation.specs import MAX_RUNS
from crane_lti.validation.study_file import Criterion, load_study
from crane_lti.validation.toml_text import toml_text

ROOT = Path(__file__).resolve().parents[1]

STUDY = """\
name = "tiny"
duration = 20.0
seed = 5

[poses]
th2 = [0.3]
s = [20.0, 22.0]

[sea_states]
Hs = [1.0, 3.0]
Tp = [8.0, 10.0]
headings = [0.0]
seeds = 1

[scatter]
file = "scatter.csv"

[criterion]
rms_P_max = 0.01

[controller]
recipe = "compensator"
delay = 1

[executor]
workers = 1
"""
SCATTER = "Hs,8,10\n1,10,20\n3,30,40\n"
#: The identity columns (exact by construction) and the numbers (compared to 1e-9).
EXACT = ("index", "th2", "s", "mL", "Hs", "Tp", "gamma", "heading", "seed", "reference",
         "stable", "meets_criterion", "error", "stroke_hit")


def _write(folder: Path, study: str = STUDY, scatter: str = SCATTER) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scatter.csv").write_text(scatter)
    path = folder / "study.toml"
    path.write_text(study)
    return path


def _table(out: Path) -> list[dict]:
    study = load_study(json.loads((out / "summary.json").read_text())["source"])
    return study_table(study, study_records(study, out))


def _same_table(a: list[dict], b: list[dict]) -> None:
    """Equal tables, wall time aside: identities exactly, numbers to rtol 1e-9."""
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert {k: ra[k] for k in EXACT} == {k: rb[k] for k in EXACT}
        for k in set(RUN_COLUMNS) - set(EXACT) - {"wall_s"}:
            if ra[k] is None or rb[k] is None:
                assert ra[k] is rb[k], k
            else:
                assert math.isclose(ra[k], rb[k], rel_tol=1e-9, abs_tol=1e-15), k


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny study on one worker: its folder and table."""
    folder = tmp_path_factory.mktemp("op_ref")
    path = _write(folder)
    res = run_operability(path, folder / "out", progress=False)
    assert res["n_runs"] == 8 and res["n_failed"] == 0 and res["computed"] == 8
    return path, folder / "out", _table(folder / "out")


def test_outputs_and_columns(reference):
    _, out, rows = reference
    for name in ("runs.csv", "summary.json", "summary.md", "study.json", "operability.png",
                 "limiting_hs.png", "cells_pose0.png", "cells_pose1.png"):
        assert (out / name).is_file(), name
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == RUN_COLUMNS
    assert len(list((out / "runs").glob("*.json"))) == 8
    assert [r["index"] for r in rows] == list(range(8))
    summary = json.loads((out / "summary.json").read_text())
    assert [(p["th2"], p["s"]) for p in summary["operability"]] == [(0.3, 20.0), (0.3, 22.0)]
    assert set(summary["operability"][0]["limiting_Hs"]) == {"8.0", "10.0"}
    assert "# Operability summary: tiny" in (out / "summary.md").read_text()
    # every realization's seed is the study's spawned child, the same in every cell
    assert len({r["seed"] for r in rows}) == 1


def test_two_workers_same_table(reference, tmp_path):
    path, _, rows = reference
    run_operability(path, tmp_path / "out", workers=2, progress=False, figures=False)
    _same_table(_table(tmp_path / "out"), rows)


@pytest.mark.xdist_group("dask")
def test_dask_local_cluster_same_table(reference, tmp_path):
    pytest.importorskip("distributed")
    path, _, rows = reference
    run_operability(path, tmp_path / "out", workers=2, executor="dask", progress=False,
                    figures=False)
    _same_table(_table(tmp_path / "out"), rows)


def test_resume_after_a_kill_gives_the_same_table(reference, tmp_path):
    path, _, rows = reference
    out = tmp_path / "out"
    env = {**os.environ, "CRANE_LTI_QUIET": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "crane_lti.cli", "operability", str(path), "--out", str(out),
         "--workers", "1", "--no-progress", "--no-figures"], env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 300.0
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "runs").is_dir() and any((out / "runs").glob("[0-9]*.json")):
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = len(list((out / "runs").glob("[0-9]*.json")))
    assert 0 < before < 8, "the kill should land between the first and the last run"
    with pytest.raises(ValueError, match="--resume"):
        run_operability(path, out, progress=False)
    res = run_operability(path, out, resume=True, progress=False, figures=False)
    assert res["computed"] == 8 - before
    _same_table(_table(out), rows)
    # a resumed study with every record computes nothing and gives the table again
    again = run_operability(path, out, resume=True, progress=False, figures=False)
    assert again["computed"] == 0
    _same_table(_table(out), rows)


def test_resume_refuses_another_study(reference, tmp_path):
    path, out, _ = reference
    other = _write(tmp_path / "other", STUDY.replace("seed = 5", "seed = 6"))
    with pytest.raises(ValueError, match="another study.*'seed'"):
        run_operability(other, out, resume=True, progress=False)


def test_a_failing_run_is_an_error_row(tmp_path):
    """A sea beyond the hull model with validity = "error" raises in its worker: that run
    is a row with its error, the other runs go on."""
    study = STUDY.replace("s = [20.0, 22.0]", "s = [22.0]").replace(
        "Hs = [1.0, 3.0]\nTp = [8.0, 10.0]", 'Hs = [1.0]\nTp = [3.0, 10.0]\nvalidity = "error"')
    study += '\n[design]\nwaves = { kind = "jonswap", Hs = 1.0, Tp = 10.0 }\n'
    path = _write(tmp_path, study, "Hs,3,10\n1,1,1\n")
    res = run_operability(path, tmp_path / "out", workers=2, progress=False, figures=False)
    rows = _table(tmp_path / "out")
    assert res["n_failed"] == 1 and res["failures"][0]["index"] == 0
    assert "HullModelValidityError" in rows[0]["error"] and rows[0]["rms_closed"] is None
    assert rows[0]["meets_criterion"] is False
    assert rows[1]["error"] is None and rows[1]["rms_closed"] > 0
    csv_text = (tmp_path / "out" / "runs.csv").read_text()
    assert "HullModelValidityError" in csv_text
    assert "## Failed runs" in (tmp_path / "out" / "summary.md").read_text()


def test_operability_equals_the_hand_count(tmp_path):
    """Hand-made records on a 3 Hs x 2 Tp grid, 2 headings, 2 seeds, uneven scatter."""
    study_text = STUDY.replace("s = [20.0, 22.0]", "s = [22.0]").replace(
        "Hs = [1.0, 3.0]", "Hs = [1.0, 2.0, 3.0]").replace(
        "headings = [0.0]\nseeds = 1",
        "headings = [0.0, 3.141592653589793]\nheading_weights = [3.0, 1.0]\nseeds = 2")
    # counts: Tp 8 column 10, 20, 30; Tp 10 column 5, 15, 20 (a cell outside is ignored)
    path = _write(tmp_path, study_text, "Hs,8,10,14\n1,10,5,99\n2,20,15,99\n3,30,20,99\n"
                                        "4,1,1,1\n")
    with pytest.warns(UserWarning, match="outside the grid"):
        study = load_study(path)
    assert study.probability.sum() == pytest.approx(1.0)
    # RMS per (Hs, Tp): fails (> 0.01) at Hs 3 Tp 8 (one seed of one heading), at Hs 2
    # Tp 10 in heading pi only, and Hs 1 Tp 10 one run unstable
    fail = {(2, 0, 0, 1): "rms", (1, 1, 1, 0): "rms", (1, 1, 1, 1): "rms",
            (0, 1, 0, 0): "unstable"}
    records = {}
    for index in range(study.n_runs):
        row = study.identity(index)
        key = (row["i_Hs"], row["i_Tp"], row["i_heading"], row["k"])
        ident = {k: row[k] for k in ("th2", "s", "mL", "Hs", "Tp", "gamma", "heading", "seed")}
        records[index] = {"index": index, "identity": ident, "error": None, "result": {
            "rms_closed": 0.02 if fail.get(key) == "rms" else 0.005, "saturated_fraction": 0.0,
            "stable": fail.get(key) != "unstable", "peak_closed": 0.01, "stroke_hit": None}}
    ops = pose_operability(study, study_table(study, records))[0]
    # cells ok: Tp 8: Hs 1, 2 (10 + 20); Tp 10: Hs 3 only (20); of a total 100
    assert ops["operability_percent"] == pytest.approx(50.0)
    # by heading (weights 3/4, 1/4): heading 0 fails Tp 8 Hs 3 (30) and Tp 10 Hs 1 (5);
    # heading pi fails Tp 10 Hs 2 (15) only
    assert ops["operability_by_heading_percent"] == pytest.approx(0.75 * 65 + 0.25 * 85)
    assert ops["limiting_Hs"] == {"8.0": 2.0, "10.0": None}
    # a tighter criterion: nothing meets it
    study = replace(study, criterion=Criterion(rms_P_max=0.001))
    assert pose_operability(study, study_table(study, records))[0]["operability_percent"] == 0


def test_a_row_reruns_through_validate(reference, tmp_path):
    path, out, rows = reference
    res = rerun_cell(path, 3, tmp_path, progress=False)
    sc = load_scenario(res["file"])
    assert sc.runs == 1 and sc.seed == rows[3]["seed"]
    assert sc.operating_point == {"th2": rows[3]["th2"], "s": rows[3]["s"]}
    assert (sc.waves.parameters["Hs"], sc.waves.parameters["Tp"]) == (rows[3]["Hs"],
                                                                      rows[3]["Tp"])
    assert res["results"]["runs"][0]["rms_closed"] == pytest.approx(rows[3]["rms_closed"],
                                                                    rel=1e-9)
    # the command line: crane-lti validate of the written file
    assert main(["validate", str(res["file"]), "--out", str(tmp_path / "v"), "--no-progress",
                 "--no-figures"]) == 0
    again = json.loads((tmp_path / "v" / "results.json").read_text())["runs"][0]
    assert again["rms_closed"] == pytest.approx(rows[3]["rms_closed"], rel=1e-9)


def test_cli_operability_cell_and_errors(reference, tmp_path, capsys):
    path, _, rows = reference
    assert main(["operability", str(path), "--out", str(tmp_path), "--cell", "1",
                 "--no-progress"]) == 0
    assert f"{rows[1]['rms_closed']:.6g} m" in capsys.readouterr().out
    with pytest.raises(SystemExit, match=r"--cell: must be in \[0, 7\]"):
        main(["operability", str(path), "--out", str(tmp_path), "--cell", "8"])
    with pytest.raises(SystemExit, match="--workers: must be > 0"):
        main(["operability", str(path), "--out", str(tmp_path), "--workers", "0"])
    with pytest.raises(SystemExit, match="no such study file"):
        main(["operability", str(tmp_path / "nope.toml"), "--out", str(tmp_path)])


@pytest.mark.parametrize(("change", "key"), [
    (("name = \"tiny\"", "name = \"tiny\"\nruns = 4"), "runs"),
    (("Hs = [1.0, 3.0]", "Hs = [3.0, 1.0]"), "sea_states.Hs"),
    (("Hs = [1.0, 3.0]", "Hs = [1.0, -3.0]"), "sea_states.Hs[1]"),
    (("Tp = [8.0, 10.0]", "Tp = [8.0, 12.0]"), "scatter"),
    (("rms_P_max = 0.01", "rms_max = 0.01"), "criterion.rms_max"),
    (("rms_P_max = 0.01", "rms_P_max = 0.01\nsaturated_fraction_max = 2.0"),
     "criterion.saturated_fraction_max"),
    (("seeds = 1", "seeds = 0"), "sea_states.seeds"),
    (("seeds = 1", f"seeds = {MAX_RUNS}"), "sea_states.seeds"),
    (("seeds = 1", "seeds = 1\nn_components = 0"), "sea_states.n_components"),
    (("s = [20.0, 22.0]", "s = [20.0, 0.0]"), "poses.s[1]"),
    (("headings = [0.0]", "headings = [0.0]\nheading_weights = [1.0, 2.0]"),
     "sea_states.heading_weights"),
    (('file = "scatter.csv"', 'table = "north_atlantic"'), "scatter.table"),
    (('file = "scatter.csv"', 'file = "missing.csv"'), "scatter.file"),
    (("recipe = \"compensator\"", "recipe = \"nope\""), "controller.recipe"),
])
def test_bad_study_keys_are_named(tmp_path, change, key):
    path = _write(tmp_path, STUDY.replace(*change))
    with pytest.raises(ScenarioError) as err:
        load_study(path)
    assert err.value.key == key


@pytest.mark.parametrize(("text", "match"), [
    ("Hs,8,10\n1,1,x\n", "not a number"), ("Tp,8,10\n1,1,1\n", "first row must be Hs"),
    ("Hs,8,10\n1,1\n", "2 cells"), ("Hs,8,10\n1,1,-1\n", ">= 0"),
    ("Hs,8,8\n1,1,1\n", "repeated")])
def test_bad_scatter_csv_is_refused(tmp_path, text, match):
    (tmp_path / "s.csv").write_text(text)
    with pytest.raises(ScenarioError, match=match):
        read_scatter_csv(tmp_path / "s.csv")


def test_scatter_headers_match_within_tolerance(tmp_path):
    (tmp_path / "s.csv").write_text("Hs,8.0000000001,10\n1,1,3\n")  # within 1e-9 of 8
    table = read_scatter_csv(tmp_path / "s.csv")
    assert scatter_on_grid(table, [1.0], [8.0, 10.0]).tolist() == [[0.25, 0.75]]


def test_toml_text_round_trips():
    import tomllib

    data = {"name": "a \"b\"", "x": 0.1 + 0.2, "n": 2**63 + 5, "flag": True,
            "t": {"v": [1.0, 2.5], "inner": {"kind": "jonswap", "Hs": 1e-3}}}
    assert tomllib.loads(toml_text(data, header="two\nlines")) == data


def test_the_example_study_loads():
    study = load_study(ROOT / "scenarios" / "operability_example.toml")
    assert study.shape == (3, 5, 5, 2, 2) and study.n_runs == 300
    assert study.probability.sum() == pytest.approx(1.0)
    assert np.all(study.probability >= 0)
