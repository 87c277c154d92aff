"""A controller designed on the linearization, validated on the full 9-coordinate crane."""

import numpy as np
import pytest

import crane_lti as cl


@pytest.fixture(scope="module")
def design():
    model = cl.CraneModel()
    eq = cl.nearest(cl.find_equilibria(model), {"th2": -0.03}, stable_only=True)
    lin = cl.linearize(model, eq)
    return model, lin, cl.lqr(lin)


@pytest.mark.slow
def test_lqr_on_dependent_model_matches_reduced_and_keeps_constraints(design):
    model, lin, fb = design
    pulse = {"Fw1": lambda t: 2e6 * (t < 5.0), "Fw2": lambda t: 1e6 * (t < 5.0)}
    t = np.linspace(0.0, 60.0, 121)
    kw = dict(t_eval=t, rtol=1e-9, atol=1e-9, max_step=0.05)
    full = cl.simulate_closed_loop(cl.DependentModel(), fb, lin.x0(), (0.0, 60.0), pulse, **kw)
    red = cl.simulate_closed_loop(model, fb, lin.x0(), (0.0, 60.0), pulse, **kw)
    assert full.states == red.states == lin.states
    swing = np.ptp(red.x, axis=0)
    swing[swing == 0] = 1.0
    # the two formulations of the nonlinear crane agree under feedback
    assert np.max(np.abs(full.x - red.x) / swing) < 1e-5
    # the full crane keeps its joints (Baumgarte) and the multipliers are available
    assert full.simulation.max_abs_h < 1e-6
    assert full.simulation.lam.shape == (t.size, 5)
    # the disturbance is rejected: back at the equilibrium
    np.testing.assert_allclose(full.x[-1], lin.x0(), atol=1e-3 * np.max(np.abs(swing)))
    # and the applied inputs are the feedback law plus the disturbance
    u_fb = np.array([fb.control(x) for x in full.x])
    assert np.allclose(full.u[t >= 5.0], u_fb[t >= 5.0], rtol=1e-9, atol=1e-3)


def test_lqg_runs_on_the_dependent_model(design):
    """Formerly refused; LQG now runs through the one core on the full crane too."""
    model, lin, _ = design
    ctrl = cl.lqg(lin, outputs=("y1", "th1", "th2"))
    x1 = lin.x0()
    x1[lin.states.index("th2")] += 1e-3
    t = np.linspace(0.0, 1.0, 11)
    full = cl.simulate_closed_loop(cl.DependentModel(), ctrl, x1, (0.0, 1.0), t_eval=t)
    red = cl.simulate_closed_loop(model, ctrl, x1, (0.0, 1.0), t_eval=t)
    assert np.abs(full.x - red.x).max() <= 1e-6 * np.abs(red.x - lin.x0()).max()
    assert np.abs(full.x_hat - red.x_hat).max() <= 1e-6 * np.abs(red.x_hat).max()
