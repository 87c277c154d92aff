"""The internal-model servo: set points of th2 and s, integral action, anti-windup."""

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers.compensator import linear_loop
from crane_lti.controllers.protocol import DiscreteController
from crane_lti.controllers.servo import design_servo


@pytest.fixture(scope="module")
def lin():
    m = cl.CraneModel()
    return cl.linearize(m, cl.trim(m, fixed={"th2": 0.3, "s": 22.0}))


def _step(lin, servo, limits=None, t_end=300.0):
    servo.set_reference({"th2": 0.35, "s": 23.0})
    return linear_loop(lin, servo, t_end, outputs=("th2", "s"), limits=limits)


def test_set_points_are_reached_without_offset(lin):
    servo = design_servo(lin)
    assert isinstance(servo, DiscreteController)
    assert servo.reference == pytest.approx({"th2": 0.3, "s": 22.0})
    res = _step(lin, servo)
    np.testing.assert_allclose(res.z[-1], [0.05, 1.0], rtol=1e-9)
    assert servo.reference == {"th2": 0.35, "s": 23.0}  # reset keeps the set points


def test_integral_action_removes_a_wrong_trim(lin):
    servo = design_servo(lin)
    servo.u_op = servo.u_op + np.array([5e7, 1e6])  # a trim 5e7 N m and 1e6 N off
    res = _step(lin, servo)
    np.testing.assert_allclose(res.z[-1], [0.05, 1.0], rtol=1e-8)


def test_an_internal_model_at_a_frequency_rejects_that_harmonic(lin):
    def wave(t):
        return {"Fw1": 1e6 * np.sin(0.2 * t), "Fw2": 0.0}

    err = {}
    for om in ((0.0,), (0.0, 0.2)):
        servo = design_servo(lin, omegas=om)
        res = linear_loop(lin, servo, 600.0, wave, outputs=("th2", "s"))
        err[len(om)] = np.abs(res.z[res.t > 400]).max(axis=0)
    assert np.all(err[2] < 1e-3 * err[1])


def test_back_calculation_prevents_windup(lin):
    """With the torque limited the step saturates M; anti-windup cuts the overshoot."""
    over = {}
    for aw in (1.0, 0.0):
        res = _step(lin, design_servo(lin, aw=aw), limits={"M": 6e7, "F": 3e7})
        assert np.abs(res.u[:, 0]).max() == pytest.approx(6e7)
        np.testing.assert_allclose(res.z[-1], [0.05, 1.0], rtol=1e-6)
        over[aw] = res.z[:, 0].max() / 0.05 - 1
    assert over[1.0] < 0.2 * over[0.0]
    assert over[0.0] > 0.2


def test_bad_servo_input(lin):
    with pytest.raises(ValueError, match="tracked output"):
        design_servo(lin, tracked=("xP",))
    with pytest.raises(ValueError, match="aw"):
        design_servo(lin, aw=2.0)
    with pytest.raises(ValueError, match="omegas"):
        design_servo(lin, omegas=(-1.0,))
    servo = design_servo(lin)
    with pytest.raises(ValueError, match="tracked output"):
        servo.set_reference({"y1": 1.0})
    with pytest.raises(TypeError):
        design_servo(lin, bogus=1)
