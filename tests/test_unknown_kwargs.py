"""Unknown keyword arguments are rejected, never swallowed."""

import numpy as np
import pytest

import crane_lti as cl

MODEL = cl.CraneModel(lock_s=20.0)
Q = np.array([0.0, 0.0, np.pi / 2])

CALLS = {
    "CraneModel": lambda: cl.CraneModel(bogus=1),
    "CraneParams.replace": lambda: cl.CraneParams().replace(bogus=1.0),
    "find_equilibria": lambda: cl.find_equilibria(MODEL, bogus=1),
    "trim": lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3}, bogus=1),
    "linearize": lambda: cl.linearize(MODEL, Q, bogus=1),
    "frf": lambda: cl.frf(cl.linearize(MODEL, Q), bogus=1),
    "simulate": lambda: cl.simulate(MODEL, (0.0, 1.0), np.r_[Q, 0, 0, 0], bogus=1),
    "seed_scenario_simulation": lambda: cl.seed_scenario_simulation(bogus=1),
    "lqr": lambda: cl.lqr(cl.linearize(MODEL, Q), bogus=1),
    "reconstruct_wave_forces": lambda: cl.reconstruct_wave_forces(
        MODEL, lambda t: None, [0.0, 1.0], [0.0], bogus=1
    ),
}


@pytest.mark.parametrize("name", list(CALLS))
def test_unknown_keyword_is_rejected(name):
    with pytest.raises(TypeError, match="bogus"):
        CALLS[name]()
