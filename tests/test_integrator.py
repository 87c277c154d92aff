"""The compiled Runge-Kutta integrator on its own: exact solutions and scipy, step for step."""

import numpy as np
import pytest
from numba import njit
from scipy.integrate import DOP853 as ScipyDOP853
from scipy.integrate import RK45 as ScipyRK45
from scipy.linalg import expm

from crane_lti.simulation.integrator import DOP853, DOPRI5, Status, integrate

A = np.array([[0.0, 1.0, 0.0], [-4.0, -0.3, 0.5], [0.0, -0.2, -1.0]])
W0, ZETA, WF, F0 = 2.0, 0.05, 1.3, 0.7


@njit
def linear(t, y, args, dy):
    a = args[0]
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(y.shape[0]):
            acc += a[i, j] * y[j]
        dy[i] = acc
    return True


@njit
def oscillator(t, y, args, dy):
    w0, zeta, wf, f0 = args
    dy[0] = y[1]
    dy[1] = -2.0 * zeta * w0 * y[1] - w0 * w0 * y[0] + f0 * np.cos(wf * t)
    return True


@njit
def failing(t, y, args, dy):
    dy[0] = np.nan if t > args[0] else -y[0]
    return dy[0] == dy[0]


def oscillator_exact(t):
    """x'' + 2 z w0 x' + w0^2 x = F cos(wf t), x(0) = 1, x'(0) = 0."""
    wd = W0 * np.sqrt(1 - ZETA**2)
    amp = F0 / complex(W0**2 - WF**2, 2 * ZETA * W0 * WF)
    xp = (amp * np.exp(1j * WF * np.asarray(t))).real
    xp0, vp0 = amp.real, (1j * WF * amp).real
    c1 = 1.0 - xp0
    c2 = (0.0 - vp0 + ZETA * W0 * c1) / wd
    return np.exp(-ZETA * W0 * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t)) + xp


def scipy_run(cls, fun, y0, t1, rtol, atol):
    s = cls(fun, 0.0, y0, t1, rtol=rtol, atol=atol)
    ts, ys = [0.0], [y0]
    while s.status == "running":
        s.step()
        ts.append(s.t)
        ys.append(s.y.copy())
    assert s.status == "finished"
    nstages = s.n_stages
    attempts = (s.nfev - 2) // nstages
    assert (s.nfev - 2) % nstages == 0
    return np.array(ts), np.array(ys), s.nfev, len(ts) - 1, attempts - (len(ts) - 1)


CASES = [
    ("linear", linear, (A,), np.array([1.0, 0.0, -0.5]), lambda t, y: A @ y),
    ("oscillator", oscillator, (W0, ZETA, WF, F0), np.array([1.0, 0.0]),
     lambda t, y: np.array([y[1], -2 * ZETA * W0 * y[1] - W0**2 * y[0] + F0 * np.cos(WF * t)])),
]


@pytest.mark.parametrize("tab, cls", [(DOPRI5, ScipyRK45), (DOP853, ScipyDOP853)],
                         ids=["dopri5", "dop853"])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_same_steps_as_scipy(tab, cls, case, tol):
    _, rhs, args, y0, pyfun = case
    t1 = 20.0
    ts, ys, nfev, nsteps, nrej = scipy_run(cls, pyfun, y0, t1, tol, tol)
    res = integrate(rhs, tab, y0, 0.0, t1, args, rtol=tol, atol=tol)
    assert res.status is Status.SUCCESS
    assert (res.nsteps, res.n_rejected, res.nfev) == (nsteps, nrej, nfev)
    assert nsteps > 10
    np.testing.assert_allclose(res.t, ts, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.y, ys, rtol=0, atol=1e-12)
    assert res.t_end == t1
    np.testing.assert_array_equal(res.y_end, res.y[-1])


@pytest.mark.parametrize("tab, method", [(DOPRI5, "RK45"), (DOP853, "DOP853")])
@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_dense_output_as_scipy_and_exact(tab, method, case):
    from scipy.integrate import solve_ivp

    name, rhs, args, y0, pyfun = case
    te = np.linspace(0.5, 20.0, 57)  # (scipy also spends 3 DOP853 evaluations for t0 alone)
    ref = solve_ivp(pyfun, (0.0, 20.0), y0, method=method, rtol=1e-10, atol=1e-10, t_eval=te)
    res = integrate(rhs, tab, y0, 0.0, 20.0, args, rtol=1e-10, atol=1e-10, t_eval=te)
    np.testing.assert_array_equal(res.t, te)
    np.testing.assert_allclose(res.y, ref.y.T, rtol=0, atol=1e-12)
    exact = (np.array([expm(A * t) @ y0 for t in te]) if name == "linear"
             else oscillator_exact(te)[:, None])
    np.testing.assert_allclose(res.y[:, :exact.shape[1]], exact, rtol=0, atol=1e-7)
    if method == "DOP853":  # three extra evaluations per step with outputs, as scipy
        assert res.nfev == ref.nfev


def test_continuation_equals_one_call():
    """Two calls, the second starting from y_end with h_next, take the same steps."""
    one = integrate(oscillator, DOPRI5, np.array([1.0, 0.0]), 0.0, 10.0, (W0, ZETA, WF, F0),
                    rtol=1e-9, atol=1e-9)
    k = one.nsteps // 2
    tk = one.t[k]
    a = integrate(oscillator, DOPRI5, np.array([1.0, 0.0]), 0.0, tk, (W0, ZETA, WF, F0),
                  rtol=1e-9, atol=1e-9)
    assert a.nsteps == k and a.t_end == tk
    b = integrate(oscillator, DOPRI5, a.y_end, tk, 10.0, (W0, ZETA, WF, F0), rtol=1e-9,
                  atol=1e-9, first_step=a.h_next, t_eval=[10.0])
    np.testing.assert_allclose(b.y[-1], one.y[-1], rtol=0, atol=1e-12)
    assert a.nsteps + b.nsteps == one.nsteps


def test_failures_are_named_and_t_end_finite():
    res = integrate(failing, DOPRI5, np.array([1.0]), 0.0, 5.0, (2.0,), rtol=1e-8, atol=1e-8)
    assert res.status is Status.STEP_TOO_SMALL
    assert 1.9 < res.t_end <= 2.0 and np.isfinite(res.t_end)
    assert res.status.message.startswith("the step size")
    lim = integrate(oscillator, DOP853, np.array([1.0, 0.0]), 0.0, 100.0, (W0, ZETA, WF, F0),
                    rtol=1e-10, atol=1e-10, max_steps=7)
    assert lim.status is Status.MAX_STEPS and lim.nsteps + lim.n_rejected == 7
    assert 0.0 < lim.t_end < 100.0
