"""The sampled-data loop (crane_lti.simulation.sampled): exactness of the hold, the
dependent plant against the linear loop, sensors, actuators, delay, errors."""

import copy
import dataclasses
import re

import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers import bias, combine, design_compensator, dlqr, harmonics
from crane_lti.controllers.compensator import linear_loop
from crane_lti.controllers.protocol import LinearController, LoopContext
from crane_lti.errors import DivergenceError
from crane_lti.models.waves import report_wave_forces
from crane_lti.simulation import Actuators, LoopSpec, Sensors, SimOptions

TS = 0.1
STATES = ("y1", "th1", "th2", "s", "y1_dot", "th1_dot", "th2_dot", "s_dot")
MEASURED = ("y1", "th1", "th2", "s")


@pytest.fixture(scope="module")
def op():
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0})
    lin = cl.linearize(model, tr)
    return model, tr, lin


@pytest.fixture(scope="module")
def gain(op):
    """A discrete LQR state feedback u = u0 - K (x - x0) as a LinearController."""
    _, tr, lin = op
    K = np.asarray(dlqr(lin, ("M", "F"), Ts=TS).K)
    x_op = np.concatenate([tr.q, np.zeros(4)])
    return K, LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 8)), C=np.zeros((2, 0)),
                               Dy=-K, Ts=TS, measured=STATES, commands=("M", "F"),
                               y_op=x_op, u_op=tr.u[2:])


def _exo():
    return combine(bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5))


@pytest.fixture(scope="module")
def compensator(op):
    return design_compensator(op[2], _exo()).controller


@pytest.fixture(scope="module")
def compensator_delayed(op):
    return design_compensator(op[2], _exo(), delay=1).controller


def _sampled_matrices(lin):
    d = control.sample_system(lin.ss(), TS, method="zoh")
    return np.asarray(d.A), np.asarray(d.B)


def _recursion(lin, ctrl, dx0, n, delay=0, dist=None):
    """Reference: the controller on the zero-order-hold sampled plant (numpy)."""
    Ad, Bd = _sampled_matrices(lin)
    x_op = lin.x0()
    u0 = np.asarray(lin.u0, dtype=float)
    ctrl = copy.deepcopy(ctrl)
    idx = [STATES.index(m) for m in ctrl.measured]
    ctrl.reset(LoopContext(TS, 0.0, tuple(ctrl.measured), ("M", "F"), u0[2:].copy(), delay))
    x, held, nxt = dx0.copy(), u0[2:].copy(), u0[2:].copy()
    X, U = [], []
    for k in range(n):
        X.append(x.copy())
        cmd = ctrl.update(k, (x_op + x)[idx], held)
        if delay:
            held, nxt = nxt, cmd
        else:
            held = cmd
        U.append(held.copy())
        du = np.zeros(4)
        du[2:] = held - u0[2:]
        if dist is not None:
            du[:2] = dist
        x = Ad @ x + Bd @ du
    return np.array(X), np.array(U)


# ------------------------------------------------------------------------ exactness
def test_hold_exact_static_gain_python_control(op, gain):
    """LinearPlant + discrete gain == control.feedback of the zoh-sampled plant (1e-9)."""
    _, _, lin = op
    K, ctrl = gain
    Ad, Bd = _sampled_matrices(lin)
    Pd = control.ss(Ad, Bd[:, 2:], np.eye(8), np.zeros((8, 2)), TS)
    cl_d = control.feedback(Pd, control.ss([], [], [], K, TS))
    dx0 = np.array([0.005, 0.0002, 0.001, 0.01, 0.0, 0.0, 0.0, 0.0])
    N = 101
    ref = control.initial_response(cl_d, np.arange(N) * TS, dx0).states.T
    res = cl.simulate(lin.plant(), (0.0, (N - 1) * TS), lin.x0() + dx0, controller=ctrl,
                      options=SimOptions(rtol=1e-12, atol=1e-12))
    assert np.allclose(res.t, np.arange(N) * TS, rtol=0, atol=1e-12)
    X = np.column_stack([res.q, res.qdot]) - lin.x0()
    peak = np.abs(ref).max(axis=0)
    assert np.max(np.abs(X - ref) / peak) < 1e-9
    assert not res["M_saturated"].any() and not res["F_saturated"].any()
    # the recorded commands are the gain on the sampled states
    assert np.allclose(res["M_cmd"], lin.u0[2] - (ref @ K.T)[:, 0], rtol=1e-9)
    Xr, _ = _recursion(lin, ctrl, dx0, N)
    assert np.max(np.abs(Xr - ref) / peak) < 1e-9


@pytest.mark.parametrize("delay", [0, 1])
def test_hold_exact_controller_with_state(op, compensator, compensator_delayed, delay):
    """An observer (14 states, 16 with the delay) + gain on the LinearPlant under a
    constant force equals the numpy recursion on the sampled matrices and linear_loop
    (1e-9 of the peak)."""
    _, _, lin = op
    ctrl = compensator_delayed if delay else compensator
    N = 81
    dist = np.array([2e6, -1e6])
    res = cl.simulate(lin.plant(), (0.0, (N - 1) * TS), lin.x0(), {"Fw1": 2e6, "Fw2": -1e6},
                      controller=ctrl, loop=LoopSpec(delay=delay),
                      options=SimOptions(rtol=1e-12, atol=1e-12))
    Xr, Ur = _recursion(lin, ctrl, np.zeros(8), N, delay, dist)
    X = np.column_stack([res.q, res.qdot]) - lin.x0()
    peak = np.abs(Xr).max(axis=0)
    assert np.max(np.abs(X - Xr) / np.maximum(peak, 1e-300)) < 1e-9
    dU = Ur - lin.u0[2:]
    assert np.max(np.abs(res.u[:, 2:] - Ur) / np.abs(dU).max(axis=0)) < 1e-9
    # an independent recursion: linear_loop of crane_lti.controllers
    ll = linear_loop(lin, copy.deepcopy(ctrl), (N - 1) * TS,
                     lambda t: {"Fw1": 2e6, "Fw2": -1e6}, delay=delay)
    assert np.max(np.abs(res.u[:, 2:] - ll.u) / np.abs(dU).max(axis=0)) < 1e-9
    # controller states at the sample times (before the update of that sample)
    assert res.signals["controller_states"].values.shape == (N, len(ctrl.state_names))
    assert np.all(res.signals["controller_states"].values[0] == 0.0)


def test_discrete_statespace_controller(op):
    """A discrete named StateSpace is accepted (as_controller); a zero gain with zero
    operating point commands M = F = 0, the open loop with zero inputs."""
    _, _, lin = op
    ss = control.ss([], [], [], np.zeros((2, 4)), TS, inputs=list(MEASURED),
                    outputs=["M", "F"])
    x0 = lin.x0()
    res = cl.simulate(lin.plant(), (0.0, 2.0), x0, controller=ss,
                      options=SimOptions(rtol=1e-11, atol=1e-11))
    ref = cl.simulate(lin.plant(), (0.0, 2.0), x0, np.zeros(4), t_eval=res.t,
                      options=SimOptions(rtol=1e-11, atol=1e-11))
    assert np.allclose(res.q, ref.q, rtol=0, atol=1e-8)
    assert np.all(res["M"] == 0.0) and np.all(res["F_applied"] == 0.0)
    assert "controller_states" not in res.signals


# ------------------------------------------------------------------------ nonlinear plants
@pytest.mark.slow
def test_dependent_second_order_in_wave_amplitude(op, compensator):
    """Dependent plant vs the exact sampled linear loop: error ~ amplitude^2; the
    dependent and reduced plants agree to 1e-6 of the swing."""
    model, tr, lin = op
    dm = cl.DependentModel()
    x0 = lin.x0()
    errs, swing = [], None
    for A in (2e5, 4e5, 8e5):
        wf = report_wave_forces(A, 0.3)
        tight = SimOptions(rtol=1e-11, atol=1e-11)
        kw = dict(controller=compensator, options=tight)
        dep = cl.simulate(dm, (0.0, 40.0), x0, wf, controller=compensator,
                          options=dataclasses.replace(tight, method="dop853"))
        lp = cl.simulate(lin.plant(), (0.0, 40.0), x0, wf, **kw)
        errs.append(np.max(np.abs(dep.reduced[:, :4] - lp.reduced[:, :4]), axis=0).max())
        if A == 8e5:
            red = cl.simulate(model, (0.0, 40.0), x0, wf, **kw)
            swing = np.ptp(dep.reduced[:, :4], axis=0)
            diff = np.max(np.abs(dep.reduced[:, :4] - red.reduced[:, :4]), axis=0)
            assert np.all(diff <= 1e-6 * swing), (diff, swing)
    r1, r2 = errs[1] / errs[0], errs[2] / errs[1]
    # measured: 2.06e-7, 8.25e-7, 3.30e-6 m (ratios 3.998, 4.000); reduced: 8e-8 of the swing
    assert 3.8 < r1 < 4.2 and 3.8 < r2 < 4.2, (errs, r1, r2)


def test_lag_reaches_the_plant_exactly(op):
    """A first-order lag: result.u equals Actuators.lag_output, and the dependent plant
    equals an open-loop run with the exact lagged input (scipy, exact inputs)."""
    _, tr, lin = op
    ctrl = _Sequence({5: [4e7, 1.4e7], 12: [3.0e7, 1.2e7]}, tr.u[2:])
    act = Actuators(time_constants=[0.25, 0.4])
    dm = cl.DependentModel()
    te = np.linspace(0.0, 2.0, 201)
    res = cl.simulate(dm, (0.0, 2.0), lin.x0(), controller=ctrl, t_eval=te,
                      loop=LoopSpec(actuators=act), options=SimOptions(rtol=1e-10, atol=1e-10))
    held = res["M_applied"], res["F_applied"]
    Tk = res.signal_times("M_applied")
    # the lag state at the samples, from Actuators.lag_step
    lag = [tr.u[2:].copy()]
    for k in range(Tk.size - 1):
        lag.append(act.lag_step(lag[-1], [held[0][k], held[1][k]], TS))
    lag = np.array(lag)

    def u_exact(t):
        k = int(np.searchsorted(Tk, t, side="right")) - 1
        out = np.zeros(4)
        out[2:] = act.lag_output(lag[k], [held[0][k], held[1][k]], t - Tk[k])
        return out

    U = np.array([u_exact(t) for t in te])
    assert np.allclose(res.u, U, rtol=1e-12, atol=1e-3)
    ref = cl.simulate(dm, (0.0, 2.0), lin.x0(), u_exact, t_eval=te,
                      options=SimOptions(method="RK45", rtol=1e-10, atol=1e-10, max_step=TS / 4))
    assert np.max(np.abs(res.reduced - ref.reduced)) < 1e-7
    # the controller saw the applied (held) command, not the lag output
    assert np.allclose(ctrl.seen[1:], np.column_stack(held)[:-1])


# ------------------------------------------------------------------------ sensors
def test_noise_std_and_seed(op):
    _, tr, lin = op
    sigma = [0.01, 3e-4, 1e-4, 1e-3]
    sens = Sensors(MEASURED, sigma=sigma)
    hold = _hold(tr)
    dm = cl.DependentModel()
    kw = dict(controller=hold, loop=LoopSpec(sensors=sens, seed=2024))
    res = cl.simulate(dm, (0.0, 600.0), lin.x0(), **kw)
    assert res.t.size == 6001
    err = np.column_stack([res[f"{m}_meas"] - res[m] for m in MEASURED])
    assert np.allclose(err.std(axis=0) / sigma, 1.0, atol=0.05)
    assert np.allclose(err.mean(axis=0) / sigma, 0.0, atol=0.05)
    again = cl.simulate(dm, (0.0, 600.0), lin.x0(), **kw)
    assert np.array_equal(again["th2_meas"], res["th2_meas"])
    other = cl.simulate(dm, (0.0, 600.0), lin.x0(), controller=hold,
                        loop=LoopSpec(sensors=sens, seed=7))
    assert not np.allclose(other["th2_meas"], res["th2_meas"])
    # the draws of Sensors.measure with the same generator, in C order
    ref = sens.measure(np.zeros((6001, 4)), np.random.default_rng(2024))
    assert np.allclose(err, ref, rtol=1e-9, atol=1e-12)


def test_sensors_points_and_rates(op):
    """Measured xP, yP and rates are the true signals (Kinematics) at the samples."""
    _, tr, lin = op
    sens = Sensors(MEASURED + ("xP", "yP", "th2_dot"), bias={"xP": 0.5}, quantum={"yP": 0.01})
    res = cl.simulate(cl.DependentModel(), (0.0, 3.0), lin.x0(), report_wave_forces(1e7),
                      controller=_hold(tr), loop=LoopSpec(sensors=sens))
    assert np.allclose(res["xP_meas"], res["xP"] + 0.5, rtol=0, atol=1e-12)
    assert np.allclose(res["yP_meas"], np.round(res["yP"] / 0.01) * 0.01, rtol=0, atol=1e-12)
    assert np.allclose(res["th2_dot_meas"], res["th2_dot"], rtol=0, atol=1e-15)


# ------------------------------------------------------------------------ actuators, delay
def test_saturation_and_rate_limit(op):
    _, tr, lin = op
    ctrl = _Sequence({3: [5e8, -1e9]}, tr.u[2:])
    act = Actuators(rate_limits=[1e8, np.inf])
    res = cl.simulate(lin.plant(), (0.0, 3.0), lin.x0(), controller=ctrl,
                      loop=LoopSpec(actuators=act))
    M, F = res["M_applied"], res["F_applied"]
    # F saturates at -3e7 at once; M ramps by 1e7 per sample from the trim up to 2e8
    assert np.all(F[3:] == -3e7) and np.all(res["F_saturated"][3:])
    expect = np.minimum(tr.u[2] + 1e7 * np.arange(1, 28), 2e8)
    assert np.allclose(M[3:30], expect, rtol=1e-12)
    assert np.all(res["M_rate_limited"][3:19]) and not res["M_rate_limited"][29]
    assert np.all(res["M_saturated"][3:]) and not res["M_saturated"][2]
    assert np.array_equal(res["M"], M) and np.all(res["M_cmd"][3:] == 5e8)
    # the same as Actuators.apply, sample by sample
    prev = tr.u[2:].copy()
    for k in range(res.t.size):
        u, s, r = act.apply([res["M_cmd"][k], res["F_cmd"][k]], prev, TS)
        assert np.array_equal(u, [M[k], F[k]])
        assert s[0] == res["M_saturated"][k] and r[0] == res["M_rate_limited"][k]
        prev = u


def test_delay_one_sample(op):
    """With delay=1 the command of sample k acts over [t_k+1, t_k+2); u_initial before."""
    _, tr, lin = op
    ctrl = _Sequence({2: [4e7, 1.4e7], 4: [3.5e7, 1.35e7]}, tr.u[2:])
    u_init = [3.3e7, 1.31e7]
    res = cl.simulate(lin.plant(), (0.0, 1.0), lin.x0(), controller=ctrl,
                      loop=LoopSpec(delay=1, u_initial=u_init))
    app = np.column_stack([res["M_applied"], res["F_applied"]])
    assert np.allclose(res.u[0, 2:], u_init)
    assert np.allclose(res.u[1:, 2:], app[:-1])
    assert np.allclose(ctrl.seen[0], u_init)
    assert np.allclose(ctrl.seen[1:], res.u[:-1, 2:])
    assert ctrl.context.delay == 1 and ctrl.context.Ts == TS


def test_default_u_initial_is_the_trim(op):
    """A controller without u_op starts from the trim of the initial pose."""
    _, tr, lin = op
    ctrl = _Sequence({}, None)
    cl.simulate(cl.DependentModel(), (0.0, 0.2), lin.x0(), controller=ctrl)
    assert np.allclose(ctrl.context.u_initial, tr.u[2:], rtol=1e-8)
    assert np.allclose(ctrl.seen[0], tr.u[2:], rtol=1e-8)


def test_fine_t_eval_and_whole_periods_only(op, gain):
    """Output times inside the periods; a span that is not a whole number of sample
    periods is refused (it used to stop at the last sample, or return one sample)."""
    _, _, lin = op
    _, ctrl = gain
    te = np.linspace(0.0, 1.0, 21)
    res = cl.simulate(lin.plant(), (0.0, 1.0), lin.x0() + 0.01, controller=ctrl, t_eval=te,
                      options=SimOptions(rtol=1e-11, atol=1e-11))
    assert np.array_equal(res.t, te)
    assert res.signal_times("M_cmd").size == 11
    # the fine output at the samples equals a run with the default output times
    base = cl.simulate(lin.plant(), (0.0, 1.0), lin.x0() + 0.01, controller=ctrl,
                       options=SimOptions(rtol=1e-11, atol=1e-11))
    assert np.allclose(res.q[::2], base.q, rtol=0, atol=1e-9)
    for t1, periods, example in ((2.05, "20.5", "2 s"), (0.05, "0.5", "0.1 s"),
                                 (1.0 + 1e-6, "10", "1 s")):
        with pytest.raises(ValueError, match=re.escape(
                f"is {periods} sample periods of Ts = 0.1 s")) as info:
            cl.simulate(lin.plant(), (0.0, t1), lin.x0(), controller=ctrl)
        assert f"t_span = (0, {t1:g}) s" in str(info.value) and example in str(info.value)
    # within 1e-9 of the span: the last sample is t1 itself
    res = cl.simulate(lin.plant(), (0.0, 1.0 + 5e-10), lin.x0(), controller=ctrl)
    assert res.t.size == 11 and res.t[-1] == 1.0 + 5e-10


# ------------------------------------------------------------------------ guards, errors
def test_divergence_partial_result(op):
    _, _, lin = op
    falling = _Sequence({0: [0.0, 0.0]}, None)
    env = cl.Envelope(s_min=20.0, s_max=30.0)  # without M, F the rod drops to 19.4 m
    with pytest.raises(DivergenceError) as info:
        cl.simulate(cl.DependentModel(), (0.0, 60.0), lin.x0(), controller=falling,
                    loop=LoopSpec(u_initial=[0.0, 0.0]), options=SimOptions(envelope=env))
    err = info.value
    assert 0.0 < err.t_reached < 60.0 and err.signal == "s"
    assert err.partial is not None and err.partial.t[-1] <= err.t_reached + 1e-12
    assert err.partial.signals["commands"].t[-1] <= err.t_reached + 1e-12


def test_bad_arguments(op, gain):
    model, tr, lin = op
    _, ctrl = gain
    x0 = lin.x0()
    with pytest.raises(ValueError, match="sampled-data loop"):
        cl.simulate(model, (0.0, 1.0), x0, loop=LoopSpec(sensors=Sensors()))
    with pytest.raises(ValueError, match="delay"):
        cl.simulate(model, (0.0, 1.0), x0, loop=LoopSpec(delay=1))
    with pytest.raises(ValueError, match="actuators="):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl, loop=LoopSpec(saturation={"M": 1e8}))
    with pytest.raises(ValueError, match="commands replace"):
        cl.simulate(model, (0.0, 1.0), x0, {"M": 1e6}, controller=ctrl)
    with pytest.raises(ValueError, match="delay"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl, loop=LoopSpec(delay=6))
    with pytest.raises(TypeError, match="seed"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl, loop=LoopSpec(seed=1.5))
    with pytest.raises(ValueError, match="actuators"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl,
                    loop=LoopSpec(actuators=Actuators(("M",))))
    with pytest.raises(ValueError, match="sensors measure only"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl,
                    loop=LoopSpec(sensors=Sensors(MEASURED)))
    with pytest.raises(ValueError, match="measured signal"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl,
                    loop=LoopSpec(sensors=Sensors(STATES + ("zP",))))
    with pytest.raises(ValueError, match="u_initial"):
        cl.simulate(model, (0.0, 1.0), x0, controller=ctrl, loop=LoopSpec(u_initial=[1.0]))
    with pytest.raises(ValueError, match="dt > 0"):
        cl.simulate(model, (0.0, 1.0), x0, controller=control.ss([], [], [], np.zeros((2, 4)),
                                                                  inputs=list(MEASURED),
                                                                  outputs=["M", "F"]))
    with pytest.raises(ValueError, match="Ts"):
        cl.simulate(model, (0.0, 1.0), x0, controller=_Sequence({}, tr.u[2:], Ts=0.0))


def test_wave_grid_bound():
    """The wave grid holds WaveForces.forces; its error bound is >= the midpoint error."""
    from crane_lti.models.waves import hull_wave_forces, jonswap_sea
    from crane_lti.simulation.inputs import InputGrid
    from crane_lti.simulation.sampled import wave_grid, wave_inputs

    wf = hull_wave_forces(jonswap_sea(2.0, 10.0, 3.3, seed=5, n_components=50))
    for dt, t0 in ((2e-3, 0.0), (0.05, 7.3)):
        g = wave_grid(wf, t0, t0 + 30.0, dt)
        ref = InputGrid(wave_inputs(wf), t0, t0 + 30.0, dt)
        assert np.max(np.abs(g.U - ref.U)) < 1e-12 * np.abs(ref.U).max()
        assert g.dt == ref.dt and np.all(g.U[:, 2:] == 0.0)
        # an upper bound (the sum of |a_i| terms), not far above (measured: 3.3x)
        assert ref.error <= g.error <= 10.0 * ref.error, (ref.error, g.error)


def test_wave_forces_as_open_loop_inputs():
    wf = report_wave_forces(1e7, 0.2)
    dm = cl.DependentModel()
    from crane_lti.cases.scenarios import seed_initial_state

    x0 = seed_initial_state()
    a = cl.simulate(dm, (0.0, 5.0), x0, wf, t_eval=np.linspace(0, 5, 11))
    b = cl.simulate(dm, (0.0, 5.0), x0, {"Fw1": lambda t: wf.forces(t)[..., 0],
                                         "Fw2": lambda t: wf.forces(t)[..., 1]},
                    t_eval=np.linspace(0, 5, 11))
    assert np.allclose(a.q, b.q, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------ helpers
class _Sequence:
    """A known command sequence: from sample k on, the given command (M, F)."""

    measured = MEASURED
    commands = ("M", "F")
    state_names = ()

    def __init__(self, steps, u_op, Ts=TS):
        self.steps = {k: np.asarray(v, dtype=float) for k, v in steps.items()}
        if u_op is not None:
            self.u_op = np.asarray(u_op, dtype=float)
        self.Ts = Ts

    def reset(self, context):
        if not np.isclose(context.Ts, self.Ts):
            raise ValueError(f"Ts mismatch: {context.Ts} vs {self.Ts}")
        self.context = context
        self.u = np.asarray(context.u_initial, dtype=float).copy()
        self.seen = []

    def update(self, k, y, u_applied):
        self.seen.append(np.array(u_applied, dtype=float))
        if k in self.steps:
            self.u = self.steps[k]
        return self.u.copy()

    @property
    def state(self):
        return np.zeros(0)


def _hold(tr):
    """A stateless controller holding the trim."""
    return LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 4)), C=np.zeros((2, 0)),
                            Dy=np.zeros((2, 4)), Ts=TS, measured=MEASURED,
                            commands=("M", "F"), y_op=tr.q, u_op=tr.u[2:])
