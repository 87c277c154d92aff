"""Unknown keyword arguments are rejected, never swallowed.

In the style of python-control's ``kwargs_test``: :func:`test_every_kwargs_function_is_tested`
walks the public API and fails when a function or method that accepts ``**kwargs`` has
no entry in :data:`CALLS` (a call with an unknown keyword that must raise TypeError).
"""

import inspect

import matplotlib
import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
import crane_lti.simulation as sim

matplotlib.use("Agg")

MODEL = cl.CraneModel(lock_s=20.0)
Q = np.array([0.0, 0.0, np.pi / 2])
DM = cl.DependentModel()


def _short_dependent_run():
    return cl.simulate(DM, (0.0, 0.2), cl.seed_initial_state(), t_eval=[0.0, 0.1, 0.2])


def _wave_force_result():
    from crane_lti.cases.scenarios import measured_motion_2_3

    motion = measured_motion_2_3()
    t = np.linspace(0.0, 2.0, 5)
    return cl.reconstruct_wave_forces(MODEL, motion, t, [-0.0623], [-0.0011])


CALLS = {
    "CraneModel": lambda: cl.CraneModel(bogus=1),
    "CraneModel.replace": lambda: MODEL.replace(bogus=1.0),
    "CraneParams.replace": lambda: cl.CraneParams().replace(bogus=1.0),
    "Uncertainty": lambda: cl.Uncertainty(bogus=(0.0, 1.0)),
    "DependentModel.replace": lambda: DM.replace(bogus=1.0),
    "find_equilibria": lambda: cl.find_equilibria(MODEL, bogus=1),
    "trim": lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3}, bogus=1),
    "linearize": lambda: cl.linearize(MODEL, Q, bogus=1),
    "frf": lambda: cl.frf(cl.linearize(MODEL, Q), bogus=1),
    "FrequencyResponse.plot": lambda: cl.frf(cl.linearize(MODEL, Q)).plot(bogus=1),
    "simulate": lambda: cl.simulate(MODEL, (0.0, 1.0), np.r_[Q, 0, 0, 0], bogus=1),
    "SimulationResult.plot": lambda: _short_dependent_run().plot("coordinates", bogus=1),
    "seed_scenario_simulation": lambda: cl.seed_scenario_simulation(bogus=1),
    "compare_stabilizations": lambda: cl.compare_stabilizations(
        DM, (0.0, 0.1), cl.seed_initial_state(), bogus=1),
    "lqr": lambda: cl.lqr(cl.linearize(MODEL, Q), bogus=1),
    "MPC": lambda: ct.MPC([[0.9]], [[1.0]], [1.0], [1.0], Ts=0.1, measured=["y"],
                          commands=["u"], C=[[1.0]], L=[[0.5]], u_op=[0.0], y_op=[0.0],
                          bogus=1),
    "reconstruct_wave_forces": lambda: cl.reconstruct_wave_forces(
        MODEL, lambda t: None, [0.0, 1.0], [0.0], bogus=1
    ),
    "WaveForceResult.plot": lambda: _wave_force_result().plot(bogus=1),
}


def _kwargs_callables():
    """``(name, function)`` of every public function or method taking ``**kwargs``."""
    seen = set()
    for module in (cl, ct, sim):
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj):
                cands = [(name, obj)]
            elif inspect.isclass(obj):
                cands = [(name, obj.__init__)] + [
                    (f"{name}.{k}", v) for klass in obj.__mro__
                    if klass.__module__.startswith("crane_lti")
                    for k, v in vars(klass).items()
                    if inspect.isfunction(v) and not k.startswith("_")]
            else:
                continue
            for qual, f in cands:
                if not inspect.isfunction(f) or not f.__module__.startswith("crane_lti"):
                    continue
                params = inspect.signature(f).parameters.values()
                if f not in seen and any(p.kind == p.VAR_KEYWORD for p in params):
                    seen.add(f)
                    yield qual.replace(".__init__", ""), f


#: Functions whose ``**kwargs`` are passed on to a callable the user gives, as
#: ``concurrent.futures.Executor.submit`` does: they cannot know its keywords.
PASS_THROUGH = {"WorkerPool.submit", "WorkerPool.submit_limited"}


def test_every_kwargs_function_is_tested():
    found = dict(_kwargs_callables())
    assert "simulate" in found  # **kwargs only to name the new place of a former keyword
    assert PASS_THROUGH <= set(found)
    missing = sorted(set(found) - set(CALLS) - PASS_THROUGH)
    assert not missing, f"functions taking **kwargs without an unknown-keyword test: {missing}"
    assert len(found) >= 7


@pytest.mark.parametrize("name", list(CALLS))
def test_unknown_keyword_is_rejected(name):
    with pytest.raises(TypeError, match="bogus"):
        CALLS[name]()
