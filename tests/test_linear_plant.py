"""One simulation call for the linear model and the nonlinear plant."""

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.simulation import SimOptions


@pytest.fixture(scope="module")
def setup():
    model = cl.CraneModel()
    x0 = cl.seed_initial_state()
    lin = cl.linearize(model, cl.make_equilibrium(model, x0[:4]))
    return model, lin, x0


def _run(model, x0, amplitude):
    def u(t):
        return amplitude * np.array([1e6 * np.sin(0.3 * t), 0.0, 1e6, 1e5])

    t = np.arange(0.0, 60.5, 0.5)
    return cl.simulate(model, (0.0, 60.0), x0, u, t_eval=t,
                       options=SimOptions(method="DOP853", rtol=1e-10, atol=1e-12))


@pytest.mark.slow
def test_linear_and_nonlinear_overlay_and_error_is_second_order(setup):
    model, lin, x0 = setup
    errors = []
    for a in (0.5, 0.25):
        nl = _run(model, x0, a)
        li = _run(lin.plant(), x0, a)
        assert li.coords == nl.coords == ("y1", "th1", "th2", "s")
        d = max(np.max(np.abs(nl[c] - li[c])) / np.ptp(nl[c]) for c in ("th1", "th2", "s"))
        errors.append(d)
    assert errors[0] < 0.02  # small inputs: the linear model tracks the plant
    # the linearization error is quadratic in the amplitude: relative error halves
    assert 1.7 < errors[0] / errors[1] < 2.3


def test_affine_plant_keeps_the_drift():
    """Off equilibrium the plant reproduces the model's derivative at x0, and to first
    order around it."""
    model = cl.CraneModel(lock_s=20.0)
    x0 = np.array([0.2, 0.1, 0.4, 0.01, -0.02, 0.03])
    u0 = np.array([1e7, 2e7, 3e7, 0.0])
    lin = cl.linearize(model, x0, u0, affine=True)
    plant = lin.plant()
    np.testing.assert_allclose(plant.state_derivative(x0, u0), model.state_derivative(x0, u0),
                               rtol=1e-12, atol=1e-15)
    dx = 1e-5 * np.array([1.0, -2.0, 1.5, 3.0, 1.0, -1.0])
    du = np.array([1e3, 0.0, -2e3, 0.0])
    err = plant.state_derivative(x0 + dx, u0 + du) - model.state_derivative(x0 + dx, u0 + du)
    assert np.max(np.abs(err)) < 1e-8  # second order in the step


def test_linear_plant_at_rest_stays_at_the_operating_point(setup):
    _, lin, x0 = setup
    res = cl.simulate(lin.plant(), (0.0, 10.0), x0, None, t_eval=[0.0, 10.0],
                      options=SimOptions(method="DOP853"))
    np.testing.assert_allclose(res.q[-1], lin.q0, atol=1e-12)
