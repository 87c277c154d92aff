"""The MPC recipe with the loop's delay in its prediction model (issue 18)."""

import json

import numpy as np
import pytest

from crane_lti.cases.compensation_cases import headline_design
from crane_lti.controllers.files import controller_from_dict, controller_to_dict
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.protocol import LoopContext
from crane_lti.validation.runner import RunSpec, run_closed_loop
from crane_lti.validation.scenario_file import parse_scenario


def _scenario(delay: int, duration: float = 60.0):
    return parse_scenario({
        "duration": duration, "waves": {"kind": "report"},
        "controller": {"recipe": "mpc", "delay": delay,
                       "parameters": {"horizon": 8, "tolerance": 0.01}}})


@pytest.fixture(scope="module")
def delayed():
    return headline_design(_scenario(1))


def test_the_prediction_model_carries_the_delay(delayed):
    mpc = delayed.controller
    assert mpc.settings.delay == 1
    nr = mpc.n_regulated
    assert nr == delayed.compensator.plant.n
    # the regulated block: the plant's states, then the delay states the command enters
    assert [s for s in mpc.state_names[:nr] if s.endswith("_prev")] == ["M_prev", "F_prev"]
    assert not any(s.endswith("_prev") for s in mpc.state_names[nr:])


def test_its_unconstrained_move_is_the_compensators_delayed_lqr(delayed):
    """Without active constraints the MPC is the compensator's LQR of the delayed model
    (to the 1e-6 regularization of the plant states in the MPC's Q: rtol 1e-5)."""
    mpc, comp = delayed.controller, delayed.compensator
    K = mpc.unconstrained_gain()[:, :mpc.n_regulated]
    np.testing.assert_allclose(K, comp.regulator.K, rtol=1e-5,
                               atol=1e-5 * np.abs(comp.regulator.K).max())


def test_its_unconstrained_move_stabilizes_the_delayed_loop(delayed):
    """The unconstrained first move, back in the compensator's state order, closes a
    stable loop with one sample of delay (and would not be the same without it)."""
    loop = feedback_loop(delayed.lin, delayed.linear, delay=1)
    rho = max(abs(np.linalg.eigvals(np.asarray(loop.closed_loop().A))))
    assert rho < 1.0


def test_a_delayed_run_is_stable_and_compensates():
    r = run_closed_loop(RunSpec(_scenario(1)), 3)
    assert r["delay"] == r["design_delay"] == 1
    assert r["stable"] and r["mpc_failures"] == 0 and r["attenuation_db"] > 20.0


def test_the_delay_is_checked_and_kept_in_files(delayed):
    mpc = delayed.controller
    ctx = dict(Ts=0.1, t0=0.0, measured=mpc.measured, commands=mpc.commands,
               u_initial=np.asarray(mpc.u_op))
    with pytest.raises(ValueError, match="delay of 0 sample"):
        mpc.reset(LoopContext(**ctx, delay=0))
    mpc.reset(LoopContext(**ctx, delay=1))
    doc = json.loads(json.dumps(controller_to_dict(mpc, plant=delayed.lin)))
    back = controller_from_dict(doc, plant=delayed.lin)
    assert back.settings.delay == 1
    clipped = mpc.clipped_linear()
    assert clipped.delay == 1
    with pytest.raises(ValueError, match="assumes 1"):
        clipped.reset(LoopContext(**ctx, delay=0))


def test_an_older_mpc_file_without_delay_loads_as_undelayed():
    design = headline_design(_scenario(0))
    doc = json.loads(json.dumps(controller_to_dict(design.controller, plant=design.lin)))
    assert "delay" not in doc["mpc"]  # an undelayed MPC keeps the older form
    back = controller_from_dict(doc, plant=design.lin)
    assert back.settings.delay == 0
    np.testing.assert_array_equal(back.A, design.controller.A)
