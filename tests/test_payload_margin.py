"""payload_margin: the compensator's torque weight from the headroom at a heavier load."""

from __future__ import annotations

import pytest

from crane_lti.cases.robust_study import robust_scenario
from crane_lti.controllers.compensator import ACTUATOR_LIMITS, compensation_weights
from crane_lti.errors import ScenarioError
from crane_lti.params import CraneParams
from crane_lti.validation.metrics import STABLE_RATIO
from crane_lti.validation.recipes import RECOMMENDED
from crane_lti.validation.runner import (
    DesignTrim,
    RunSpec,
    design_context,
    design_controller,
    design_operating_point,
    operating_point,
    run_closed_loop,
)

# the draw of Uncertainty.default() (reproduce's robust study) whose torque saturates in a
# wave group: mL +19 %, kw -18 %, k1 -7 %, lag 0.053 s, Hs 3.4 m, Tp 9.9 s
SATURATING_DRAW = 2054507984444221888


@pytest.fixture(scope="module")
def scenario():
    return robust_scenario("jonswap", {}, duration=600.0)


def test_the_headroom_is_the_least_over_the_trims(scenario):
    lin = design_context(scenario).lin
    u0 = dict(zip(("Fw1", "Fw2", "M", "F"), lin.u0, strict=True))
    heavy = {"M": u0["M"] + 5e7}
    Q, R = compensation_weights(lin, trims=[heavy, {"M": u0["M"] - 1e7}])
    assert R["M"] == pytest.approx(1.0 / (ACTUATOR_LIMITS["M"] - abs(heavy["M"])) ** 2,
                                   rel=1e-12)
    _, R0 = compensation_weights(lin)
    assert R["F"] == R0["F"]                   # F is not named by a trim: its own headroom
    assert R0["M"] == pytest.approx(1.0 / (ACTUATOR_LIMITS["M"] - abs(u0["M"])) ** 2,
                                    rel=1e-12)
    with pytest.raises(ValueError, match="no headroom"):
        compensation_weights(lin, trims=[{"M": 2.5e8}])


def test_design_trim_is_the_trim_of_the_scaled_crane(scenario):
    trim = DesignTrim(scenario)
    assert list(trim({"mL": 1.0}).values()) == pytest.approx(
        list(design_operating_point(scenario).u), rel=1e-12, abs=1e-6)
    heavy = operating_point(scenario, CraneParams(mL=1.2 * CraneParams().mL)).u
    assert trim({"mL": 1.2})["M"] == pytest.approx(float(heavy[2]), rel=1e-12)
    assert trim({"mL": 1.2})["M"] > trim({"mL": 1.0})["M"] > trim({"mL": 0.8})["M"]


def test_the_recommended_jonswap_design_uses_it():
    assert RECOMMENDED["jonswap"]["payload_margin"] == 0.2


@pytest.mark.parametrize("bad", [-0.1, 0.95, "x"])
def test_a_bad_margin_names_the_key(scenario, bad):
    sc = robust_scenario("jonswap", {"payload_margin": bad}, duration=60.0)
    with pytest.raises(ScenarioError) as err:
        design_controller(sc)
    assert err.value.key == "controller.parameters.payload_margin"


@pytest.mark.slow
def test_the_margin_keeps_the_saturating_draw_stable(scenario):
    """Without the margin the torque saturates in a wave group and the closed loop's
    growth ratio passes the allowed 1.5 x the rigid crane's (1.61 vs 1.60, measured
    2026-12-24); with it the ratio is 1.51. The margins to the rule (0.7 % and 5 %) are
    far above what last-bit differences of a stable loop move."""
    out = {}
    for margin in (0.0, 0.2):
        sc = robust_scenario("jonswap", {"payload_margin": margin}, duration=600.0)
        out[margin] = run_closed_loop(RunSpec(sc), SATURATING_DRAW)
    allowed = STABLE_RATIO * max(1.0, out[0.0]["growth_ratio_rigid"])  # its reference
    assert out[0.0]["reference"] == out[0.2]["reference"] == "rigid"
    assert out[0.0]["growth_ratio"] > allowed and not out[0.0]["stable"]
    assert out[0.2]["growth_ratio"] < 0.97 * allowed and out[0.2]["stable"]
    assert out[0.2]["attenuation_db"] > out[0.0]["attenuation_db"] - 0.5
