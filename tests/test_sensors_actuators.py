"""Sensors (noise, bias, quantization, seeds) and actuators (saturation, rate, lag, stroke)."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from crane_lti.models.nonlinear import CraneModel
from crane_lti.simulation import Actuators, Sensors, compensation_sensors, stroke_report

# ---------------------------------------------------------------------------- sensors


def _truth(n=6000):
    t = np.arange(n) * 0.1
    return np.stack([np.sin(0.1 * t), 0.01 * np.cos(0.3 * t), 0.3 + 0 * t, 22 + 0.1 * t], -1)


def test_noise_standard_deviations_within_5_percent():
    sensors = compensation_sensors()
    y = _truth()
    meas = sensors.measure(y, np.random.default_rng(1))
    std = (meas - y).std(axis=0)
    np.testing.assert_allclose(std, [0.01, 3e-4, 1e-4, 1e-3], rtol=0.05)
    # zero mean within 4 standard errors
    assert np.all(np.abs((meas - y).mean(axis=0)) < 4 * sensors.sigma / np.sqrt(6000))


def test_reproducible_by_seed_and_sample_by_sample_equals_batch():
    sensors = compensation_sensors()
    y = _truth(200)
    a = sensors.measure(y, np.random.default_rng(7))
    b = sensors.measure(y, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    c = sensors.measure(y, np.random.default_rng(8))
    assert not np.allclose(a, c)
    rng = np.random.default_rng(7)
    one_by_one = np.array([sensors.measure(row, rng) for row in y])
    np.testing.assert_array_equal(one_by_one, a)


def test_bias_and_quantization_exact():
    s = Sensors(("xP", "th2_dot"), bias={"xP": 0.25}, quantum=[0.1, 0.0])
    y = np.array([[1.01, 0.123456], [1.04, -0.5], [-0.36, 2.0]])
    out = s.measure(y, np.random.default_rng(0))
    np.testing.assert_allclose(out[:, 0], [1.3, 1.3, -0.1], atol=1e-15)
    np.testing.assert_array_equal(out[:, 1], y[:, 1])
    # quantization after noise: every value a multiple of the quantum
    fine = Sensors(("y1",), sigma=0.03, quantum=0.01)
    q = fine.measure(_truth()[:, :1], np.random.default_rng(2))
    np.testing.assert_allclose(q / 0.01, np.round(q / 0.01), atol=1e-9)
    assert s.as_dict()["bias"] == [0.25, 0.0]


def test_sensor_names_checked_against_the_model():
    model = CraneModel()
    Sensors(("y1", "xP", "yP", "s_dot")).check(model.output_names())
    with pytest.raises(ValueError, match="zP"):
        Sensors(("y1", "zP")).check(model.output_names())


def test_sensor_bad_input():
    with pytest.raises(ValueError, match="sigma"):
        Sensors(sigma=[-1.0, 0, 0, 0])
    with pytest.raises(ValueError, match="sigma"):
        Sensors(sigma=[1.0, 2.0])
    with pytest.raises(ValueError, match="quantum"):
        Sensors(quantum=-0.1)
    with pytest.raises(ValueError, match="repeat"):
        Sensors(("y1", "y1"))
    with pytest.raises(ValueError, match="bias signal"):
        Sensors(bias={"yy": 1.0})
    with pytest.raises(TypeError, match="Generator"):
        Sensors().measure(np.zeros(4), 3)
    with pytest.raises(ValueError, match="y_true"):
        Sensors().measure(np.zeros(3), np.random.default_rng())


# ---------------------------------------------------------------------------- actuators


def test_saturation_on_the_total_command():
    act = Actuators()
    np.testing.assert_array_equal(act.limits, [2e8, 3e7])
    u, sat, rate = act.apply([3e8, -1e7], [0.0, 0.0], 0.1)
    np.testing.assert_array_equal(u, [2e8, -1e7])
    np.testing.assert_array_equal(sat, [True, False])
    assert not rate.any()
    u, sat, _ = act.apply([-2.5e8, -4e7], [0.0, 0.0], 0.1)
    np.testing.assert_array_equal(u, [-2e8, -3e7])
    assert sat.all()


def test_rate_limit_per_sample_on_a_ramp_command():
    act = Actuators(rate_limits=[1e7, 1e6])  # N m/s, N/s
    Ts = 0.1
    u_prev = np.array([0.0, 0.0])
    applied = []
    for _ in range(30):
        u_prev, _, rate = act.apply([5e6, -3e5], u_prev, Ts)
        applied.append(u_prev)
    applied = np.array(applied)
    # M: 1e6 per sample until 5e6 (5 samples); F: 1e5 per sample until -3e5 (3 samples)
    np.testing.assert_allclose(applied[:6, 0], [1e6, 2e6, 3e6, 4e6, 5e6, 5e6])
    np.testing.assert_allclose(applied[:4, 1], [-1e5, -2e5, -3e5, -3e5])
    # saturation first: the result never leaves the limits
    act2 = Actuators(limits=[1.0, 1.0], rate_limits=[100.0, 100.0])
    u, sat, rate = act2.apply([5.0, -5.0], [0.9, -0.9], 0.1)
    np.testing.assert_array_equal(u, [1.0, -1.0])
    assert sat.all() and not rate.any()


def test_lag_exact_against_the_ode():
    act = Actuators(time_constants=[0.1, 0.0])
    Ts = 0.1
    ua = np.array([0.0, 0.0])
    uc = np.array([1e7, 2e6])
    # closed form after one sample: 1 - e^-1 of the step
    step = act.lag_step(ua, uc, Ts)
    assert step[0] == pytest.approx(1e7 * (1 - np.exp(-1.0)), rel=1e-14)
    assert step[1] == 2e6  # no lag
    # against an integration of tau du/dt = uc - u over a sample, at intermediate times
    dt = np.linspace(0.0, Ts, 11)
    sol = solve_ivp(
        lambda t, u: (uc[0] - u) / 0.1, (0.0, Ts), [3e6], t_eval=dt, rtol=1e-12, atol=1e-3
    )
    out = act.lag_output([3e6, 0.0], uc, dt)
    assert out.shape == (11, 2)
    np.testing.assert_allclose(out[:, 0], sol.y[0], rtol=1e-9)
    # sample-by-sample steps equal the formula over the whole time
    u = ua.copy()
    for _ in range(7):
        u = act.lag_step(u, uc, Ts)
    assert u[0] == pytest.approx(1e7 * (1 - np.exp(-7.0)), rel=1e-12)
    assert act.has_lag and not Actuators().has_lag


def test_stroke_report():
    t = np.linspace(0.0, 10.0, 101)
    s = 22.0 + 3.0 * np.sin(t)
    sd = 3.0 * np.cos(t)
    rep = stroke_report(t, s, sd, s_range=(19.0, 24.5))
    assert rep.hit
    assert rep.first_time == pytest.approx(t[np.argmax(s > 24.5)])
    assert rep.s_max == pytest.approx(s.max()) and rep.max_rate == pytest.approx(3.0)
    assert rep.fraction == pytest.approx(np.mean(s > 24.5))
    ok = stroke_report(t, s, sd, s_range=(18.0, 26.0), max_rate=3.5)
    assert not ok.hit and ok.first_time is None and ok.fraction == 0.0
    fast = stroke_report(t, s, sd, max_rate=2.0)
    assert fast.hit and fast.first_time == 0.0
    assert set(rep.to_dict()) == {"hit", "first_time", "fraction", "s_min", "s_max", "max_rate"}


def test_actuator_bad_input():
    with pytest.raises(ValueError, match="limits"):
        Actuators(limits=[0.0, 1.0])
    with pytest.raises(ValueError, match="time_constants"):
        Actuators(time_constants=-0.1)
    with pytest.raises(ValueError, match="rate_limits"):
        Actuators(rate_limits=[1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="limits"):
        Actuators(limits=True)
    with pytest.raises(ValueError, match="Ts"):
        Actuators().apply([0, 0], [0, 0], 0.0)
    with pytest.raises(ValueError, match="u_command"):
        Actuators().apply([0, 0, 0], [0, 0], 0.1)
    with pytest.raises(ValueError, match="dt"):
        Actuators().lag_output([0, 0], [0, 0], -1.0)
    with pytest.raises(ValueError, match="max_rate needs"):
        stroke_report([0, 1], [20, 21], max_rate=1.0)
    with pytest.raises(ValueError, match="s_range"):
        stroke_report([0, 1], [20, 21], s_range=(22.0, 21.0))
    assert Actuators(limits=[np.inf, 1.0]).as_dict()["limits"] == [None, 1.0]


def test_docs_validation_engine_examples_run():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "validation_engine.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "docs/validation_engine.md", "exec"), {})


def _documented_callables():
    import inspect

    import crane_lti.models.waves as wv
    import crane_lti.simulation.actuators as act
    import crane_lti.simulation.sensors as sen
    import crane_lti.validation as cl

    for mod in (cl, sen, act, wv):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj, obj
            elif inspect.isclass(obj):
                if "__init__" in vars(obj):  # not an exception's inherited (*args, **kwargs)
                    yield f"{name}.__init__", obj, obj.__init__
                for mname, meth in vars(obj).items():
                    if not mname.startswith("_") and inspect.isfunction(meth):
                        yield f"{name}.{mname}", meth, meth


@pytest.mark.parametrize("name,owner,func", list(_documented_callables()))
def test_closedloop_and_waves_parameters_documented(name, owner, func):
    import inspect

    doc = inspect.getdoc(owner) or ""
    assert doc, name
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name}: {missing}"
