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
