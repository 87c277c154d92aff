"""The recommended robust design against the earlier JONSWAP design, on plants and seas
neither knows (a short uncertainty Monte Carlo: 4 draws of Uncertainty.default(), 200 s,
one sample of loop delay in the plant)."""

from dataclasses import replace

import numpy as np
import pytest

from crane_lti.cases.compensation_cases import jonswap_design
from crane_lti.cases.robust_study import robust_scenario
from crane_lti.validation import run_monte_carlo
from crane_lti.validation.runner import RunSpec, run_closed_loop
from crane_lti.validation.specs import DesignSpec

RUNS, DURATION, SEED = 4, 200.0, 18


def earlier() -> dict:
    """The earlier JONSWAP design, knowing the run's sea like the recommended one."""
    return {k: v for k, v in jonswap_design().items() if k not in ("Hs", "Tp", "gamma")}


def _worst(parameters: dict, design_delay: int | None = None) -> tuple[float, int]:
    sc = robust_scenario("jonswap", parameters, duration=DURATION)
    if design_delay is not None:
        sc = replace(sc, design=DesignSpec(delay=design_delay))
    mc = run_monte_carlo(run_closed_loop, RunSpec(sc), RUNS, SEED, progress=False)
    assert mc.n_completed == RUNS
    att = [r["attenuation_db"] for r in mc.runs]
    return float(np.min(att)), sum(bool(r["stable"]) for r in mc.runs)


@pytest.fixture(scope="module")
def recommended():
    return _worst({})


def test_the_recommended_design_holds_every_draw(recommended):
    worst, stable = recommended
    assert stable == RUNS and worst > 20.0


def test_it_beats_the_earlier_design_without_the_delay(recommended):
    """The earlier design (no delay in its model) saturate-locks on the delayed plant."""
    worst, stable = _worst(earlier(), design_delay=0)
    assert stable < RUNS and recommended[0] > worst + 20.0


def test_it_beats_the_earlier_design_with_the_delay(recommended):
    """With the delay modelled the earlier design holds, but its worst case is lower."""
    worst, stable = _worst(earlier())
    assert stable == RUNS and recommended[0] > worst
