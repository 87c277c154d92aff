"""The synthesis scripts in examples/ run and write loadable controller files."""

import runpy
from pathlib import Path

import pytest

from crane_lti.controllers.files import load_controller

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_design_lqg_writes_a_loadable_controller(tmp_path):
    ns = runpy.run_path(str(EXAMPLES / "design_lqg.py"))
    out = ns["main"](["--out", str(tmp_path / "lqg.json"),
                      "--out-exact", str(tmp_path / "lqg_exact.json")])
    comp, lin = ns["design"]()
    ctrl = load_controller(out["path"], plant=lin)
    exact = load_controller(out["path_exact"], plant=lin)
    assert exact.recipe["exact_output"] is True and exact.recipe["exact_dynamics"] is True
    assert exact.dynamics is not None
    assert ctrl.measured == ("y1", "th1", "th2", "s") and ctrl.Ts == 0.1
    assert out["attenuation_db"] > 55.0
    assert out["rms_closed"] == pytest.approx(out["predicted_noise"]["norm"], rel=0.15)


def test_exact_dynamics_study_runs_and_the_correction_helps(capsys):
    ns = runpy.run_path(str(EXAMPLES / "exact_dynamics_study.py"))
    rows = ns["main"](["--hs", "2", "--duration", "60", "--seed", "3", "--tolerances"])
    assert len(rows) == 4 and "| Hs [m] |" in capsys.readouterr().out
    by = {(r["noise"], r["dynamics"]): r for r in rows}
    assert len({r["rms_open"] for r in rows}) == 1  # the same sea in every run
    assert by[(False, True)]["rms_closed"] < 0.5 * by[(False, False)]["rms_closed"]
    assert by[(True, True)]["rms_closed"] < by[(True, False)]["rms_closed"]
