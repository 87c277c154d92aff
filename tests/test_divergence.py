"""Runaway runs stop: the default envelope, checked at every step on every path."""

import dataclasses

import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
from crane_lti.cases.scenarios import seed_initial_state, seed_inputs
from crane_lti.errors import DivergenceError, SimulationError
from crane_lti.simulation import DEFAULT_ENVELOPE, Envelope, SimOptions, simulate
from crane_lti.simulation.options import REDUCED_SIGNALS

DM = cl.DependentModel()
CM = cl.CraneModel()


@pytest.fixture(scope="module")
def equilibrium_state():
    eq = cl.nearest(cl.find_equilibria(CM), [-0.008, -0.058, -0.055, 20.11])
    return eq, np.concatenate([eq.q, np.zeros(4)])


def test_default_envelope_values_and_argument_checks():
    env = Envelope()
    assert env == DEFAULT_ENVELOPE
    assert (env.th1_max, env.s_min, env.s_max, env.v_max, env.w_max) == (np.pi / 2, 0.0,
                                                                         200.0, 100.0, 20.0)
    np.testing.assert_array_equal(env.limits, [np.pi / 2, 0.0, 200.0, 100.0, 20.0])
    inside = np.array([1.0, 1.5, 40.0, 20.0, 99.0, -19.0, 19.0, -99.0])  # th2 unbounded
    assert env.violation(inside) is None
    for i, bad in ((1, -1.6), (3, -0.1), (3, 201.0), (4, 101.0), (5, 21.0), (6, -21.0),
                   (7, -101.0), (0, np.nan), (2, np.inf)):
        x = inside.copy()
        x[i] = bad
        name, value = env.violation(x)
        assert name == REDUCED_SIGNALS[i] and (value == bad or np.isnan(value))
    for kw in ({"th1_max": 0.0}, {"v_max": -1.0}, {"w_max": True}, {"s_min": 5.0, "s_max": 1.0}):
        with pytest.raises((ValueError, TypeError), match=next(iter(kw))):
            Envelope(**kw)


@pytest.mark.slow
def test_default_envelope_does_not_trip_on_the_seed_scenario():
    """300 s of the seed scenario (the arm turns, th2 is unbounded) stays far inside."""
    te = np.linspace(0.0, 300.0, 601)
    r = simulate(DM, (0.0, 300.0), seed_initial_state(), seed_inputs(), t_eval=te)
    free = simulate(DM, (0.0, 300.0), seed_initial_state(), seed_inputs(), t_eval=te,
                    options=SimOptions(envelope=None))
    # the guard stops, it never changes a step: identical runs
    assert r.stats.nsteps == free.stats.nsteps and r.stats.nfev == free.stats.nfev
    np.testing.assert_array_equal(r.q, free.q)
    red = r.reduced
    assert np.abs(red[:, 1]).max() < DEFAULT_ENVELOPE.th1_max / 5
    assert np.abs(red[:, 4:]).max() < DEFAULT_ENVELOPE.w_max / 20


def test_default_envelope_does_not_trip_on_a_rough_jonswap_sea():
    """Hs = 6 m, Tp = 12 s for 100 s: |th1| stays below a fifth of the capsize angle."""
    from crane_lti.models.waves import hull_wave_forces, jonswap_sea

    wf = hull_wave_forces(jonswap_sea(6.0, 12.0, seed=1))

    def fw(j):
        return lambda t: wf.forces(np.atleast_1d(t))[..., j].reshape(np.shape(t))

    r = simulate(DM, (0.0, 100.0), seed_initial_state(), {"Fw1": fw(0), "Fw2": fw(1)},
                 t_eval=np.linspace(0.0, 100.0, 501))
    red = r.reduced
    assert r.t[-1] == 100.0 and 0.05 < np.abs(red[:, 1]).max() < DEFAULT_ENVELOPE.th1_max / 5
    assert np.abs(red[:, [4, 7]]).max() < DEFAULT_ENVELOPE.v_max / 20


def test_destabilizing_closed_loop_stops_at_the_capsize_angle(equilibrium_state):
    """A negated LQR gain on the reduced model: the boat capsizes (formerly silently)."""
    eq, x0 = equilibrium_state
    fb = ct.lqr(cl.linearize(CM, eq))
    bad = dataclasses.replace(fb, K=-fb.K)
    x0 = x0.copy()
    x0[1] += 1e-3
    with pytest.raises(DivergenceError, match="left the envelope") as e:
        simulate(CM, (0.0, 60.0), x0, controller=bad, t_eval=np.linspace(0.0, 60.0, 61))
    err = e.value
    assert err.signal == "th1" and abs(err.value) > np.pi / 2 and np.isfinite(err.t_reached)
    assert 20.0 < err.t_reached < 60.0
    assert err.partial.stats.nsteps < 10_000 and err.partial.t[-1] <= err.t_reached
    assert f"t = {err.t_reached:.6g} s" in str(err)


def test_huge_force_on_the_reduced_model_stops_in_a_few_steps(equilibrium_state):
    _, x0 = equilibrium_state
    for method in ("RK45", "Radau"):
        with pytest.warns(RuntimeWarning) if method == "RK45" else _no_warning():
            with pytest.raises(SimulationError) as e:
                simulate(CM, (0.0, 100.0), x0, [0.0, 0.0, 0.0, 1e300],
                         options=SimOptions(method=method))
        err = e.value
        assert np.isfinite(err.t_reached) and 0.0 <= err.t_reached < 1.0
        assert err.partial.stats.nsteps < 100


def test_huge_initial_rates_on_the_dependent_model_stop_at_t0(equilibrium_state):
    eq, _ = equilibrium_state
    x0 = np.concatenate([eq.q, np.full(4, 1e8)])
    for method in ("dopri5", "dop853", "RK45"):
        with pytest.raises(DivergenceError) as e:
            simulate(DM, (0.0, 10.0), x0, options=SimOptions(method=method))
        err = e.value
        assert err.t_reached == 0.0 and err.signal == "y1dot" and err.value == 1e8
        assert err.partial.stats.nsteps == 0 and err.partial.t.tolist() == [0.0]


@pytest.mark.parametrize("method, timed", [("dopri5", False), ("dop853", False),
                                           ("dopri5", True),
                                           pytest.param("RK45", False, marks=pytest.mark.slow)])
def test_envelope_checked_at_every_step_not_only_at_outputs(method, timed):
    """The seed arm rate crosses 0.2 rad/s between the only two outputs (t = 0, 300 s)."""
    env = Envelope(w_max=0.2)
    kw = {"max_wall_time_s": 1e6} if timed else {}
    with pytest.raises(DivergenceError, match="th2dot") as e:
        simulate(DM, (0.0, 300.0), seed_initial_state(), seed_inputs(), t_eval=[0.0, 300.0],
                 options=SimOptions(envelope=env, method=method, **kw))
    err = e.value
    assert err.signal == "th2dot" and abs(err.value) > 0.2 and 0.0 < err.t_reached < 300.0
    assert err.partial.t.tolist() == [0.0]  # the second output was never reached
    # detected at the first accepted step beyond the bound: every step before is inside
    free = simulate(DM, (0.0, 300.0), seed_initial_state(), seed_inputs(),
                    options=SimOptions(envelope=None, method=method))
    w = np.abs(free.reduced[:, 6])
    k = int(np.argmax(w > 0.2))
    if timed:  # the chunked run takes other steps (cut at the chunk ends)
        assert abs(free.t[k] - err.t_reached) < 1.0
    else:
        assert free.t[k] == err.t_reached and np.all(w[:k] <= 0.2)


def test_max_steps_honoured_on_the_other_paths(equilibrium_state):
    eq, x0 = equilibrium_state
    fb = ct.lqr(cl.linearize(CM, eq))
    lp = cl.LinearPlant(cl.linearize(CM, eq))
    for model, method, ctl in ((CM, "BDF", None), (CM, "LSODA", None), (CM, "RK45", fb),
                               (lp, "RK45", None)):
        with pytest.raises(SimulationError, match="maximum number of steps") as e:
            simulate(model, (0.0, 300.0), x0, seed_inputs(), controller=ctl,
                     options=SimOptions(method=method, max_steps=15))
        assert np.isfinite(e.value.t_reached) and e.value.partial.stats.nsteps <= 15


def test_long_run_memory_is_what_t_eval_asks_for():
    """3000 s of the dependent model at rest: outputs are t_eval, not every step."""
    x0 = DM.from_reduced(np.array([0.0, 0.0, 1.2, 20.0]))
    te = np.linspace(0.0, 3000.0, 31)
    r = simulate(DM, (0.0, 3000.0), x0, t_eval=te, options=SimOptions(rtol=1e-6, atol=1e-6))
    assert r.stats.nsteps > 10 * te.size
    assert r.t.shape == (31,) and r.q.shape == (31, 9) and r.reduced.shape == (31, 8)
    assert r.u.shape == (31, 4) and r.lam.shape == (31, 5)


class _no_warning:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_envelope_scales_quoted_in_the_docs(equilibrium_state):
    """docs/simulation.md: every equilibrium has |th1| < 1.49 < pi/2; the highest natural
    frequency of the 4-DOF model is 2.25 rad/s, about a tenth of w_max."""
    eq, _ = equilibrium_state
    th1 = [abs(e.q[1]) for e in cl.find_equilibria(CM)]
    assert max(th1) < 1.49 < DEFAULT_ENVELOPE.th1_max
    w = cl.undamped_modes(cl.linearize(CM, eq)).omega
    assert round(float(w.max()), 2) == 2.25
    assert 8 < DEFAULT_ENVELOPE.w_max / w.max() < 10
