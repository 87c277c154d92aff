"""The simulation core: result and statistics types, limits, closed loops, kernels."""

import dataclasses

import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
from crane_lti.cases.scenarios import seed_initial_state, seed_inputs
from crane_lti.errors import SimulationError
from crane_lti.models.dependent import PARAM_LAYOUT, Slot, kernel_parameters
from crane_lti.models.dependent.kernels import _solve_state, _solve_state_dense
from crane_lti.simulation import (
    DOP853,
    InputGrid,
    LoopSpec,
    SimOptions,
    SolverStats,
    Status,
    dependent_args,
    dependent_rhs,
    integrate,
    simulate,
)

DM = cl.DependentModel()


@pytest.fixture(scope="module")
def short():
    return simulate(DM, (0.0, 2.0), seed_initial_state(), seed_inputs(), t_eval=[0.0, 1.0, 2.0])


def test_result_is_frozen_compares_by_identity_and_unpacks(short):
    with pytest.raises(dataclasses.FrozenInstanceError):
        short.t = None
    assert short != dataclasses.replace(short) and short == short
    t, q = short
    assert t is short.t and q is short.q
    st = short.stats
    assert isinstance(st, SolverStats)
    assert st.method == "dop853" and st.t_reached == 2.0 and st.n_rejected >= 0  # "auto"
    assert st["nrejected"] == st.n_rejected and "nfev" in st and st.get("bogus") is None
    # 12 new evaluations per attempt (stages 2-12 and the derivative at the new point),
    # 3 extra stages of the dense output in each step that holds an output time (t = 1,
    # t = 2: two steps), 2 for the initial state and the initial step selection
    assert st.nfev == 2 + 12 * (st.nsteps + st.n_rejected) + 3 * 2
    dp5 = simulate(DM, (0.0, 2.0), seed_initial_state(), seed_inputs(), t_eval=[0.0, 1.0, 2.0],
                   options=SimOptions(method="dopri5")).stats
    assert dp5.nfev == 2 + 6 * (dp5.nsteps + dp5.n_rejected)  # 6 new stages per attempt
    with pytest.raises(ValueError, match="unknown solver statistic"):
        st["bogus"]


def test_max_steps_on_every_path_with_partial_result():
    x0 = seed_initial_state()
    for model, method in ((DM, "dopri5"), (DM, "dop853"), (DM, "RK45"), (cl.CraneModel(), "RK45"),
                          (cl.CraneModel(), "Radau")):
        with pytest.raises(SimulationError, match="maximum number of steps") as e:
            simulate(model, (0.0, 300.0), x0, seed_inputs(),
                     options=SimOptions(method=method, max_steps=20))
        err = e.value
        assert 0.0 < err.t_reached < 300.0 and np.isfinite(err.t_reached)
        part = err.partial
        assert part.stats.t_reached == err.t_reached and part.t[-1] == err.t_reached
        assert part.stats.nsteps + (part.stats.n_rejected or 0) == 20


def test_t_eval_bounds_memory_on_scipy_path():
    r = simulate(cl.CraneModel(), (0.0, 30.0), seed_initial_state(), seed_inputs(),
                 t_eval=[0.0, 15.0, 30.0], options=SimOptions(method="DOP853"))
    assert r.t.tolist() == [0.0, 15.0, 30.0] and r.stats.nsteps > 3
    assert r.stats.n_rejected is not None


def test_dop853_compiled_equals_scipy_dop853_on_the_dependent_model():
    """Exact inputs on both sides (constant): the compiled and scipy runs agree."""
    x0 = seed_initial_state()
    u = [5e7, 5e7, 8e7, 1e7]
    te = np.linspace(0.0, 20.0, 21)
    a = simulate(DM, (0.0, 20.0), x0, u, t_eval=te,
                 options=SimOptions(method="dop853", rtol=1e-9, atol=1e-9))
    b = simulate(DM, (0.0, 20.0), x0, u, t_eval=te,
                 options=SimOptions(method="DOP853", rtol=1e-9, atol=1e-9))
    assert a.stats.nsteps == b.stats.nsteps and a.stats.n_rejected == b.stats.n_rejected
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-9)


def test_held_input_segments_continue_the_step_size():
    """The sampled-data interface: one integrate call per hold period."""
    x0 = DM.from_reduced(seed_initial_state()[:4])
    u = np.array([5e7, 5e7, 8e7, 1e7])
    one = integrate(dependent_rhs, DOP853, x0, 0.0, 5.0,
                    dependent_args(DM.kernel_params, 10.0, 1.0, InputGrid.constant(u, 0, 5)),
                    rtol=1e-10, atol=1e-10, t_eval=[5.0])
    y, h, steps = x0, None, 0
    for k in range(10):
        grid = InputGrid.constant(u, 0.5 * k, 0.5 * (k + 1))
        r = integrate(dependent_rhs, DOP853, y, 0.5 * k, 0.5 * (k + 1),
                      dependent_args(DM.kernel_params, 10.0, 1.0, grid), rtol=1e-10, atol=1e-10,
                      t_eval=[0.5 * (k + 1)], first_step=h)
        assert r.status is Status.SUCCESS and r.t_end == 0.5 * (k + 1)
        y, h, steps = r.y_end, r.h_next, steps + r.nsteps
    np.testing.assert_allclose(y, one.y[-1], rtol=0, atol=1e-7 * np.abs(one.y[-1]).max())
    assert steps < 2 * one.nsteps + 10


def test_schur_complement_solve_equals_dense_solve():
    rng = np.random.default_rng(1)
    P = DM.kernel_params
    for _ in range(20):
        x = DM.from_reduced(rng.normal([0, 0, 0.3, 20], [1, 0.2, 1, 2]), rng.normal(size=4))
        x[:9] += 1e-4 * rng.normal(size=9)
        u = rng.normal(size=4) * [1e8, 1e8, 1e8, 1e7]
        a, la, b, lb = np.empty(9), np.empty(5), np.empty(9), np.empty(5)
        assert _solve_state(x[:9], x[9:], u, P, 10.0, 1.0, a, la)
        assert _solve_state_dense(x[:9], x[9:], u, P, 10.0, 1.0, b, lb)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
        np.testing.assert_allclose(la, lb, rtol=1e-9, atol=1e-9 * np.abs(lb).max())


def test_kernel_parameter_layout_is_one_table():
    p = cl.CraneParams()
    v = kernel_parameters(p)
    assert v.size == len(PARAM_LAYOUT) == len(Slot)
    assert [s.name for s in Slot] == [row[0] for row in PARAM_LAYOUT]
    assert v[Slot.ML] == p.mL and v[Slot.SREST] == p.l2 + p.l4
    from crane_lti.models.geometry import body_offsets

    off = body_offsets(p)
    assert (v[Slot.A2X], v[Slot.A2Y]) == off["A2"][1] and (v[Slot.PX], v[Slot.PY]) == off["P"][1]


def test_potential_energy_matches_reduced_model_energy():
    """V of the dependent model equals the reduced model's V (same offsets) up to a constant."""
    rng = np.random.default_rng(2)
    qs = rng.normal([0, 0, 0.3, 20], [0.5, 0.1, 0.5, 1], size=(5, 4))
    x = DM.from_reduced(qs)
    V = DM.potential_energy(x[:, :9])
    # finite differences of V along the reduced coordinates equal the static generalized force
    cm = cl.CraneModel()
    for q in qs[:2]:
        e = 1e-6
        grad = [(DM.potential_energy(DM.from_reduced(q + e * d)[:9])
                 - DM.potential_energy(DM.from_reduced(q - e * d)[:9])) / (2 * e)
                for d in np.eye(4)]
        np.testing.assert_allclose(grad, cm.static_force(q), rtol=1e-6,
                                   atol=1e-6 * np.abs(cm.static_force(q)).max())
    assert V.shape == (5,)


@pytest.fixture(scope="module")
def lqg_setup():
    model = cl.CraneModel()
    eq = cl.nearest(cl.find_equilibria(model), seed_initial_state()[:4])
    lin = cl.linearize(model, eq.q)
    c = ct.lqg(lin, outputs=("y1", "th1", "th2"))
    x1 = lin.x0()
    x1[lin.states.index("th2")] += 2e-3
    return model, lin, c, x1


def test_lqg_runs_on_the_dependent_model_through_the_core(lqg_setup):
    model, lin, c, x1 = lqg_setup
    t = np.linspace(0.0, 20.0, 41)
    red = simulate(model, (0.0, 20.0), x1, {"Fw1": 5e4}, controller=c, t_eval=t,
                   options=SimOptions(atol=1e-10))
    dep = simulate(DM, (0.0, 20.0), x1, {"Fw1": 5e4}, controller=c, t_eval=t,
                   options=SimOptions(atol=1e-10))
    swing = np.abs(red.reduced[:, :4] - lin.x0()[:4]).max(axis=0)
    assert np.all(np.abs(dep.reduced[:, :4] - red.reduced[:, :4]).max(axis=0) <= 1e-5 * swing)
    for r in (red, dep):
        assert set(r.signals) == {"commands", "measured", "controller_states"}
        assert "xhat_th2" in r.names() and "th2_meas" in r.names() and "M_cmd" in r.names()
        np.testing.assert_allclose(r["th2_meas"], r["th2"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(r["M"], r["M_cmd"], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(dep["xhat_th2"], red["xhat_th2"], rtol=0,
                               atol=1e-5 * np.abs(red["xhat_th2"]).max())
    # the legacy view is the same run
    legacy = cl.simulate_closed_loop(DM, c, x1, (0.0, 20.0), {"Fw1": 5e4}, t_eval=t)
    np.testing.assert_allclose(legacy.x_hat, dep.signals["controller_states"].values,
                               rtol=0, atol=1e-9 * np.abs(legacy.x_hat).max())


def test_controller_argument_checks(lqg_setup):
    model, lin, c, x1 = lqg_setup
    with pytest.raises(ValueError, match="saturation applies to a controller"):
        simulate(model, (0.0, 1.0), x1, loop=LoopSpec(saturation={"M": 1.0}))
    with pytest.raises(ValueError, match="closed-loop u"):
        simulate(model, (0.0, 1.0), x1, lambda t, x: np.zeros(4), controller=c)
    with pytest.raises(ValueError, match="closed-loop inputs"):
        simulate(DM, (0.0, 1.0), x1, controller=c.regulator, options=SimOptions(method="dop853"))
    with pytest.raises(TypeError, match="controller must be"):
        simulate(model, (0.0, 1.0), x1, controller="lqr")


@pytest.mark.parametrize("model, method", [(DM, "dopri5"), (DM, "dop853"),
                                           pytest.param(DM, "RK45", marks=pytest.mark.slow),
                                           pytest.param(cl.CraneModel(), "RK45",
                                                        marks=pytest.mark.slow)])
def test_envelope_stops_a_run_with_time_signal_value_and_partial_result(model, method):
    """The seed scenario swings th2 by about 0.5 rad and s by more than 0.1 m."""
    from crane_lti.errors import DivergenceError

    x0 = seed_initial_state()
    env = cl.Envelope(s_min=x0[3] - 0.05, s_max=x0[3] + 0.05)
    te = np.arange(0.0, 300.5, 0.5)
    with pytest.raises(DivergenceError, match=r"s = .* left the envelope") as e:
        simulate(model, (0.0, 300.0), x0, seed_inputs(), t_eval=te,
                 options=SimOptions(method=method, envelope=env))
    err = e.value
    assert err.signal == "s" and abs(err.value - x0[3]) > 0.05
    part = err.partial
    assert 0.0 < err.t_reached < 300.0 and part.t[-1] <= err.t_reached
    # inside the envelope up to the last output stored
    assert np.all(np.abs(part["s"][:-1] - x0[3]) <= 0.05 + 1e-12)
    full = simulate(model, (0.0, 300.0), x0, seed_inputs(), t_eval=te,
                    options=SimOptions(method=method))
    k = part.t.size
    np.testing.assert_allclose(part["s"], full["s"][:k], rtol=0, atol=1e-6)


def test_guards_keep_the_result_and_check_arguments():
    x0 = seed_initial_state()
    te = np.linspace(0.0, 20.0, 21)
    free = simulate(DM, (0.0, 20.0), x0, seed_inputs(), t_eval=te)
    wide = simulate(DM, (0.0, 20.0), x0, seed_inputs(), t_eval=te,
                    options=SimOptions(envelope=cl.Envelope(th1_max=1.0), max_wall_time_s=1e6))
    np.testing.assert_allclose(wide.q, free.q, rtol=1e-6, atol=1e-9)  # chunked: other steps
    with pytest.raises(SimulationError, match="wall-time limit"):
        simulate(cl.CraneModel(), (0.0, 300.0), x0, seed_inputs(),
                 options=SimOptions(max_wall_time_s=1e-3))
    with pytest.raises(TypeError, match="envelope must be an Envelope"):
        simulate(DM, (0.0, 1.0), x0, options=SimOptions(envelope={"th1_max": 0.1}))
    with pytest.raises(ValueError, match="max_wall_time_s"):
        simulate(DM, (0.0, 1.0), x0, options=SimOptions(max_wall_time_s=0.0))
