"""Input handling of the compiled integrator: steps are not blurred silently."""

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.cases.scenarios import seed_inputs
from crane_lti.simulation import SimOptions


@pytest.fixture(scope="module")
def x0():
    return cl.seed_initial_state()


def step(t):
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + (4,))
    out[..., 3] = 1e7 * (t >= 0.2501)
    return out


def test_step_input_runs_with_exact_inputs_under_auto(x0):
    dm = cl.DependentModel()
    t = np.array([0.25, 0.2502, 1.0])
    res = cl.simulate(dm, (0.0, 1.0), x0, step, t_eval=t,
                      options=SimOptions(rtol=1e-10, atol=1e-10))
    assert res.stats["method"] == "RK45" and "not resolved" in res.stats["input_check"]
    # the applied input is the step itself, not a 2 ms ramp
    assert res.u[1, 3] == 1e7 and res.u[0, 3] == 0.0
    ref = cl.simulate(dm, (0.0, 1.0), x0, step, t_eval=t,
                      options=SimOptions(rtol=1e-10, atol=1e-10, method="DOP853", max_step=1e-3))
    np.testing.assert_allclose(res.reduced[-1], ref.reduced[-1], rtol=1e-6, atol=1e-9)


def test_step_input_refused_by_explicit_dopri5_and_projection(x0):
    dm = cl.DependentModel()
    with pytest.raises(ValueError, match="not resolved by linear interpolation"):
        cl.simulate(dm, (0.0, 1.0), x0, step, options=SimOptions(method="dopri5"))
    with pytest.raises(ValueError, match="not resolved by linear interpolation"):
        cl.simulate(dm, (0.0, 1.0), x0, step, options=SimOptions(stabilization="projection"))


def test_smooth_inputs_pass_the_check_off_grid(x0):
    dm = cl.DependentModel()
    t = np.linspace(0.0, 60.0, 7) + 0.0013  # off the 2 ms input grid
    t[-1] = 60.0
    res = cl.simulate(dm, (0.0, 60.0), x0, seed_inputs(), t_eval=t)
    assert res.stats["method"] == "dop853"  # "auto" on an open-loop dependent model
    assert res.stats["input_interp_error"] < 1e-6
    # the applied inputs off the grid equal the exact inputs to the interpolation error
    np.testing.assert_allclose(res.u, seed_inputs()(t), rtol=0, atol=1e-6 * 1e8)


def test_tolerances_and_non_finite_right_hand_side(x0):
    dm = cl.DependentModel()
    with pytest.raises(ValueError, match="atol must be a number > 0"):
        cl.simulate(dm, (0.0, 1.0), x0, None, options=SimOptions(atol=0.0))
    with pytest.raises(ValueError, match="rtol must be >= "):
        cl.simulate(dm, (0.0, 1.0), x0, None, options=SimOptions(rtol=1e-30))
    with pytest.raises(cl.SimulationError, match="simulation failed"):
        cl.simulate(dm, (0.0, 1.0), x0, lambda t: np.full(4, 1e308) * np.ones_like(t)[..., None])


def test_result_unpacks_and_knows_t(x0):
    res = cl.simulate(cl.DependentModel(), (0.0, 2.0), x0, seed_inputs(), t_eval=[0.0, 1.0, 2.0])
    t, q = res
    assert t is res.t and q.shape == (3, 9)
    assert "t" in res and "lambda_n" in res and "zz" not in res
    np.testing.assert_array_equal(res["t"], t)


def test_inverse_rejects_bad_tolerances():
    from crane_lti.cases.scenarios import measured_motion_2_3

    model = cl.CraneModel(lock_s=20.0)
    with pytest.raises(ValueError, match="rtol must be > 0"):
        cl.reconstruct_wave_forces(model, measured_motion_2_3(), [0.0, 1.0], [0.0], rtol=-1)
