"""The compiled reduced accelerations (dependent kernels) against the reduced model."""

import copy
import dataclasses
import pickle

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers.exact import DynamicsCorrection
from crane_lti.models.dependent import DependentModel, kernel_parameters, reduced_accelerations
from crane_lti.models.dependent.kernels import _from_reduced
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

# a deliberately odd parameter set (as in test_dependent), and other loads at P
ODD = CraneParams().replace(b=13.0, h1=4.0, h2=9.0, l1=22.0, l2=12.0, l4=6.5, mL=0.8e6,
                            J3=30e6, k2=4e6, d=2e6, dw=1e7)
PARAMS = [CraneParams(), ODD, CraneParams().replace(mL=0.0), CraneParams().replace(mL=2.5e6)]
IDS = ["default", "odd", "no_load", "heavy_load"]


def _random_states(rng, n):
    """Reduced states and inputs well away from any trim."""
    q = rng.normal(size=(n, 4)) * [1.0, 0.3, 2.0, 3.0] + [0.0, 0.0, 0.0, 20.0]
    qd = rng.normal(size=(n, 4)) * [0.5, 0.1, 0.3, 0.5]
    u = rng.normal(size=(n, 4)) * [1e8, 1e8, 1e8, 1e7]
    return q, qd, u


@pytest.mark.parametrize("params", PARAMS, ids=IDS)
def test_compiled_dependent_state_equals_the_python_map(params):
    dm = DependentModel(params)
    P = kernel_parameters(params)
    q, qd, _ = _random_states(np.random.default_rng(1), 20)
    ref = dm.from_reduced(q, qd)
    y = np.empty(18)
    for k in range(len(q)):
        _from_reduced(q[k], qd[k], P, y)
        np.testing.assert_allclose(y, ref[k], rtol=0, atol=1e-12 * np.abs(ref[k]).max())
        # consistent: on the manifold, with admissible rates, and back to the same state
        assert np.abs(dm.constraints(y[:9])).max() < 1e-12 * np.abs(y[:9]).max()
        assert np.abs(dm.constraint_jacobian(y[:9]) @ y[9:]).max() < 1e-12 * np.abs(y).max()
        np.testing.assert_allclose(dm.to_reduced(y), np.concatenate([q[k], qd[k]]),
                                   rtol=0, atol=1e-12 * np.abs(y).max())


@pytest.mark.parametrize("params", PARAMS, ids=IDS)
def test_reduced_accelerations_equal_the_reduced_model(params):
    dm, cm = DependentModel(params), CraneModel(params)
    P = kernel_parameters(params)
    q, qd, u = _random_states(np.random.default_rng(2), 30)
    ref = cm.accelerations(q, qd, u)
    out = np.empty(4)
    for k in range(len(q)):
        assert reduced_accelerations(q[k], qd[k], u[k], P, out)
        np.testing.assert_allclose(out, ref[k], rtol=1e-9, atol=1e-9 * np.abs(ref[k]).max())
    batch = dm.reduced_accelerations(q, qd, u)
    assert batch.shape == (30, 4)
    np.testing.assert_allclose(batch, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    # the s acceleration is not a coordinate's: it carries the w2 terms of the slide
    assert np.abs(ref[:, 3]).max() > 1e-3


def test_reduced_accelerations_batches_and_checks():
    dm, cm = DependentModel(), CraneModel()
    q, qd, _ = _random_states(np.random.default_rng(3), 5)
    # broadcasting, u omitted (zero inputs)
    got = dm.reduced_accelerations(q, qd[0])
    np.testing.assert_allclose(got, cm.accelerations(q, qd[0]), rtol=1e-9,
                               atol=1e-9 * np.abs(got).max())
    assert dm.reduced_accelerations(q[0], qd[0]).shape == (4,)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        dm.reduced_accelerations(q[:, :3], qd)
    with pytest.raises(ValueError, match="qd contains non-finite"):
        dm.reduced_accelerations(q[0], [0.0, np.nan, 0.0, 0.0])
    with pytest.raises(FloatingPointError, match="singular or not finite"):
        dm.reduced_accelerations(q[0], qd[0], [1e308, -1e308, 1e308, 1e308])


@pytest.fixture(scope="module")
def lin(lin_wave_trim):
    return lin_wave_trim


def test_dynamics_correction_compiled_and_python_paths_agree(lin):
    fast = DynamicsCorrection(lin, ("M", "F"))
    slow = DynamicsCorrection(lin, ("M", "F"), compiled=False)
    assert fast.compiled and not slow.compiled
    rng = np.random.default_rng(4)
    for scale in (0.3, 1.0, 3.0):
        for _ in range(5):
            dx = rng.standard_normal(2 * lin.n) * scale * np.array([1, 0.05, 0.05, 1] * 2)
            du = rng.standard_normal(4) * scale * np.array([1e7, 1e7, 5e7, 1e7])
            x, u = lin.x0() + dx, lin.u0 + du
            a, b = fast(x, u), slow(x, u)
            assert np.abs(b).max() > 1e3  # a real correction, not rounding
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    # at the operating point both are rounding of the trim forces
    assert np.abs(fast(lin.x0(), lin.u0)).max() < 1e-6 * np.abs(lin.u0).max()
    # list inputs are accepted like arrays; the result is a fresh array
    d1 = fast(list(x), list(u))
    d2 = fast(x, u)
    np.testing.assert_array_equal(d1, d2)
    assert d1 is not d2 and not np.shares_memory(d1, d2)


def test_dynamics_correction_falls_back_to_the_model(lin):
    own = dataclasses.replace(lin, model=lin.plant())  # a linear plant as the model
    assert not DynamicsCorrection(own, ("M", "F")).compiled
    locked = cl.CraneModel(lock_s=22.0)
    lin3 = cl.linearize(locked, cl.trim(locked, fixed={"th2": 0.3}, u=[5e7, 5e7, 0, 0]))
    assert not DynamicsCorrection(lin3, ("M",)).compiled
    with pytest.raises(TypeError, match="compiled must be True or False"):
        DynamicsCorrection(lin, ("M", "F"), compiled=1)


def test_dynamics_correction_compiled_checks_its_arguments(lin):
    fast = DynamicsCorrection(lin, ("M", "F"))
    x, u = lin.x0(), lin.u0
    with pytest.raises(ValueError, match=r"x must have shape \(\.\.\., 8\)"):
        fast(x[:6], u)
    with pytest.raises(ValueError, match=r"x must have shape \(8,\) and u shape \(4,\)"):
        fast(np.stack([x, x]), u)
    with pytest.raises(ValueError, match="u contains non-finite"):
        fast(x, np.array([np.inf, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="x contains non-finite"):
        fast(np.where(np.arange(8) == 3, np.nan, x), u)
    with pytest.raises(TypeError, match="u must be numeric"):
        fast(x, ["a", "b", "c", "d"])


def test_dynamics_correction_survives_pickle_and_copy(lin):
    fast = DynamicsCorrection(lin, ("M", "F"))
    x, u = lin.x0() + np.array([0.5, 0.02, -0.03, 0.4, 0.1, 0.0, 0.01, -0.2]), lin.u0 + 1e6
    ref = fast(x, u)
    for other in (pickle.loads(pickle.dumps(fast)), copy.deepcopy(fast)):
        assert other.compiled
        np.testing.assert_array_equal(other(x, u), ref)
        np.testing.assert_array_equal(other(lin.x0(), lin.u0), fast(lin.x0(), lin.u0))
