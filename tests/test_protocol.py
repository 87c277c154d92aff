"""The discrete controller protocol: LinearController against python-control."""

import control
import numpy as np
import pytest

from crane_lti.controllers.protocol import (
    DiscreteController,
    LinearController,
    LoopContext,
    as_controller,
)


def _random_controller(rng, nx=3, ny=2, nu=2):
    A = rng.normal(size=(nx, nx)) * 0.3
    return dict(
        A=A, By=rng.normal(size=(nx, ny)), Bu=rng.normal(size=(nx, nu)),
        C=rng.normal(size=(nu, nx)), Dy=rng.normal(size=(nu, ny)), Du=rng.normal(size=(nu, nu)),
    )


def test_linear_controller_equals_control_forced_response():
    rng = np.random.default_rng(1)
    m = _random_controller(rng)
    y_op, u_op = np.array([1.0, -2.0]), np.array([3.0, 4.0])
    ctrl = LinearController(**m, Ts=0.1, measured=("y1", "th1"), commands=("M", "F"),
                            y_op=y_op, u_op=u_op)
    assert isinstance(ctrl, DiscreteController)
    n = 40
    Y = y_op + rng.normal(size=(n, 2))
    Uapp = u_op + rng.normal(size=(n, 2))  # u_applied passed at sample k (previous sample's)
    ctrl.reset(LoopContext(0.1, 0.0, ("y1", "th1", "s"), ("M", "F"), u_op))
    out = np.array([ctrl.update(k, Y[k], Uapp[k]) for k in range(n)])
    sys = ctrl.ss()
    assert sys.input_labels == ["y1", "th1", "M_applied", "F_applied"]
    resp = control.forced_response(sys, T=np.arange(n) * 0.1,
                                   U=np.hstack([Y - y_op, Uapp - u_op]).T)
    np.testing.assert_allclose(out - u_op, resp.outputs.T, rtol=1e-12, atol=1e-12)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.state, np.zeros(3))


def test_static_gain_and_statespace_adapter():
    K = np.array([[1.0, 2.0], [3.0, 4.0]])
    sys = control.ss([], [], [], -K, 0.1, inputs=["y1", "th1"], outputs=["M", "F"])
    ctrl = as_controller(sys, y_op=[0.5, 0.0], u_op=[10.0, 20.0])
    assert ctrl.state_names == ()
    u = ctrl.update(0, np.array([1.5, 1.0]), np.zeros(2))
    np.testing.assert_allclose(u, [10.0, 20.0] - K @ [1.0, 1.0])


def test_bad_input():
    with pytest.raises(ValueError, match="discrete"):
        as_controller(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    with pytest.raises(TypeError, match="DiscreteController"):
        as_controller(object())
    with pytest.raises(ValueError, match="Ts"):
        LinearController(A=[[0.0]], By=[[1.0]], C=[[1.0]], Dy=[[0.0]], Ts=0.0,
                         measured=("y1",), commands=("M",), y_op=[0.0], u_op=[0.0])
    with pytest.raises(ValueError, match="By must have shape"):
        LinearController(A=[[0.0]], By=[[1.0, 2.0]], C=[[1.0]], Dy=[[0.0]], Ts=0.1,
                         measured=("y1",), commands=("M",), y_op=[0.0], u_op=[0.0])
    ctrl = LinearController(A=[[0.0]], By=[[1.0]], C=[[1.0]], Dy=[[0.0]], Ts=0.1,
                            measured=("y1",), commands=("M",), y_op=[0.0], u_op=[0.0])
    with pytest.raises(ValueError, match="Ts = 0.2"):
        ctrl.reset(LoopContext(0.2, 0.0, ("y1",), ("M",), np.zeros(1)))
    with pytest.raises(ValueError, match="unknown measured signal"):
        ctrl.reset(LoopContext(0.1, 0.0, ("th1",), ("M",), np.zeros(1)))
