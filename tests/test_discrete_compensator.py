"""Discrete LQG compensation: design, exact-output variant, H2 prediction, offset, delay."""

import dataclasses

import numpy as np
import pytest

from crane_lti.controllers.compensator import (
    compensation_weights,
    compensator_closed_loop,
    design_compensator,
    linear_loop,
    predicted_rms,
)
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.exact import ExactOutputController, exact_output_controller
from crane_lti.controllers.protocol import DiscreteController, LinearController

NOISE = [0.01, 3e-4, 1e-4, 1e-3]


def waves(t):
    return {"Fw1": 1e8 * np.sin(0.1 * t + np.pi / 4) ** 2, "Fw2": 1e8 * np.sin(0.1 * t) ** 2}


def wave_model(input_bias=True):
    parts = [bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5)]
    if input_bias:
        parts.append(bias(("M", "F"), drift=(1e5, 1e4)))
    return combine(*parts)


@pytest.fixture(scope="module")
def lin(lin_wave_trim):
    return lin_wave_trim


@pytest.fixture(scope="module")
def comp(lin):
    return design_compensator(lin, wave_model())


def test_compensation_preset_weights(lin):
    Q, R = compensation_weights(lin)
    assert Q == {"xP": 1e4, "yP": 1e4}
    M0, F0 = lin.u0[2], lin.u0[3]
    assert F0 == pytest.approx(1.30e7, rel=0.01)
    assert R["F"] == pytest.approx(1 / (3e7 - F0) ** 2, rel=1e-12)  # +1.7e7 N left
    assert R["M"] == pytest.approx(1 / (2e8 - M0) ** 2, rel=1e-12)  # about 1.7e8 N m
    with pytest.raises(ValueError, match="headroom"):
        compensation_weights(lin, limits={"F": 1e7})


def test_design_is_a_named_linear_controller(comp, lin):
    c = comp.controller
    assert isinstance(c, LinearController) and isinstance(c, DiscreteController)
    assert c.measured == ("y1", "th1", "th2", "s") and c.commands == ("M", "F")
    assert c.Ts == 0.1
    np.testing.assert_allclose(c.y_op, lin.q0)
    np.testing.assert_allclose(c.u_op, lin.u0[2:])
    assert c.recipe["name"] == "discrete_lqg_compensator"
    assert comp.info["regulator_residual"] < 1e-9
    assert "Fw1_c0_pred" in c.state_names
    ss = c.ss()
    assert ss.dt == 0.1 and ss.input_labels[-2:] == ["M_applied", "F_applied"]


def test_separation_closed_loop_eigenvalues(comp):
    """Loop eigenvalues = regulator, estimator, exosystem (and the du_prev zeros)."""
    A = compensator_closed_loop(comp)["A"]
    got = np.linalg.eigvals(A)
    Sd = comp.model.A[np.ix_(comp.exo_index, comp.exo_index)]
    want = np.concatenate([comp.regulator.eigenvalues, comp.kalman.eigenvalues,
                           np.linalg.eigvals(Sd), np.zeros(2)])
    # match each wanted eigenvalue to a computed one
    for w in want:
        assert np.min(np.abs(got - w)) < 1e-5


@pytest.mark.parametrize("form,delay", [("filter", 0), ("predictor", 0), ("filter", 1)])
def test_exact_controller_with_a_linear_map_equals_the_linear_controller(lin, form, delay):
    comp = design_compensator(lin, wave_model(), form=form, delay=delay)
    Cz = lin.output_matrix(["xP", "yP"])
    z_op = comp.z_op
    x_op = lin.x0()
    ex = exact_output_controller(comp, lambda x: z_op + Cz @ (x - x_op))
    assert isinstance(ex, ExactOutputController)
    lc = comp.controller
    rng = np.random.default_rng(3)
    lc.reset()
    ex.reset()
    u_app = lc.u_op.copy()
    for k in range(50):
        y = lc.y_op + rng.standard_normal(4) * [0.1, 0.01, 0.01, 0.1]
        u1, u2 = lc.update(k, y, u_app), ex.update(k, y, u_app)
        np.testing.assert_allclose(u2, u1, rtol=1e-9, atol=1e-9 * np.abs(u1).max())
        u_app = u1 + rng.standard_normal(2) * [1e6, 1e5]  # e.g. saturation
    np.testing.assert_allclose(ex.state, lc.state, rtol=1e-9, atol=1e-9)


def test_predicted_rms_matches_a_monte_carlo_run_of_the_same_loop(comp):
    """Discrete Lyapunov prediction against a long simulation of the discrete loop."""
    pred = predicted_rms(comp)
    cl_ = compensator_closed_loop(comp)
    # simulate in scaled coordinates (SI entries span ~20 decades; a square root of the
    # SI noise covariance would lose the small plant-state part)
    T = cl_["scale"]
    Tn = np.concatenate([T[: comp.model.n], np.sqrt(np.diag(comp.V))])
    A = cl_["A"] * T[None, :] / T[:, None]
    G = cl_["G"] * Tn[None, :] / T[:, None]
    Cz = cl_["Cz"] * T[None, :]
    W = cl_["W"] / np.outer(Tn, Tn)
    evals, evecs = np.linalg.eigh(W)
    root = evecs * np.sqrt(np.clip(evals, 0, None))
    assert np.abs(root @ root.T - W).max() < 1e-12 * np.abs(W).max()
    rng = np.random.default_rng(7)
    runs, steps, burn = 40, 4000, 600
    X = np.zeros((A.shape[0], runs))
    acc = np.zeros(Cz.shape[0])
    for k in range(steps):
        X = A @ X + G @ (root @ rng.standard_normal((W.shape[0], runs)))
        if k >= burn:
            acc += np.sum((Cz @ X) ** 2, axis=1)
    # the exosystem states wander (random walk); z does not depend on them
    mc = np.sqrt(acc / (runs * (steps - burn)))
    assert mc[0] == pytest.approx(pred["xP"], rel=0.05)
    assert mc[1] == pytest.approx(pred["yP"], rel=0.05)
    assert np.sqrt(np.sum(mc**2)) == pytest.approx(pred["norm"], rel=0.05)


def test_predicted_rms_matches_the_controller_run_with_noise_only(comp, lin):
    """The LinearController in the linear loop with measurement noise only."""
    pred = predicted_rms(comp, process=False)["norm"]
    res = linear_loop(lin, comp.controller, 1500.0, noise=NOISE, seed=11)
    assert res.rms(100.0) == pytest.approx(pred, rel=0.05)
    assert predicted_rms(comp)["norm"] > pred


def test_headline_linear_attenuation(comp, lin):
    ol = linear_loop(lin, None, 600.0, waves)
    sel = ol.t >= 300
    rms_open = np.sqrt(np.mean(np.sum((ol.z[sel] - ol.z[sel].mean(0)) ** 2, axis=1)))
    res = linear_loop(lin, comp.controller, 600.0, waves, noise=NOISE,
                      limits={"M": 2e8, "F": 3e7})
    db = 20 * np.log10(rms_open / res.rms(300.0, 600.0))
    assert rms_open > 1.0
    assert db > 55.0
    assert np.all(np.abs(res.u) <= [2e8, 3e7])


def test_input_bias_states_remove_the_offset_of_a_wrong_trim(lin):
    """The controller believes the trim is 5e7 N m off (a payload off by 20 % is ~5e7)."""
    offsets = {}
    for input_bias in (True, False):
        comp = design_compensator(lin, wave_model(input_bias))
        wrong = dataclasses.replace(comp.controller, u_op=comp.controller.u_op + [5e7, 1e6])
        res = linear_loop(lin, wrong, 400.0, waves)
        offsets[input_bias] = np.abs(res.z[res.t >= 300].mean(axis=0)).max()
    assert offsets[True] < 1e-6
    assert offsets[False] > 1e-3


class OwnCommand:
    """The same controller told its own (unsaturated) command instead of the applied one."""

    def __init__(self, ctrl):
        self.ctrl, self.Ts = ctrl, ctrl.Ts
        self.measured, self.commands = ctrl.measured, ctrl.commands
        self.state_names = ctrl.state_names
        self.last = None

    def reset(self, context=None):
        self.ctrl.reset(context)
        self.last = None

    def update(self, k, y, u_applied):
        self.last = self.ctrl.update(k, y, u_applied if self.last is None else self.last)
        return self.last

    @property
    def state(self):
        return self.ctrl.state


def test_anti_windup_by_construction_under_tight_torque_limits(comp, lin):
    ol = linear_loop(lin, None, 600.0, waves)
    sel = ol.t >= 300
    rms_open = np.sqrt(np.mean(np.sum((ol.z[sel] - ol.z[sel].mean(0)) ** 2, axis=1)))
    limits = {"M": 5e7, "F": 3e7}
    res = linear_loop(lin, comp.controller, 600.0, waves, noise=NOISE, limits=limits)
    sat = np.mean(np.abs(res.u[:, 0]) >= 5e7 - 1)
    assert sat > 0.05  # the limit is active
    assert res.rms(450, 600) < 1.5 * res.rms(300, 450)
    own = linear_loop(lin, OwnCommand(comp.controller), 600.0, waves, noise=NOISE,
                      limits=limits)
    db, db_own = (20 * np.log10(rms_open / r.rms(300, 600)) for r in (res, own))
    assert db > db_own + 10.0  # the estimator fed with u_applied does not wind up


def test_delay_design_runs_with_a_delayed_loop(lin):
    comp = design_compensator(lin, wave_model(), delay=1)
    assert comp.model.states[-2:] == ("M_prev", "F_prev")
    A = compensator_closed_loop(comp)["A"]
    rest = np.setdiff1d(np.arange(A.shape[0]), comp.exo_index)
    assert np.abs(np.linalg.eigvals(A[np.ix_(rest, rest)])).max() < 1
    pred = predicted_rms(comp, process=False)["norm"]
    res = linear_loop(lin, comp.controller, 1500.0, noise=NOISE, seed=5, delay=1)
    assert res.rms(100.0) == pytest.approx(pred, rel=0.05)
    ol = linear_loop(lin, None, 600.0, waves)
    sel = ol.t >= 300
    rms_open = np.sqrt(np.mean(np.sum((ol.z[sel] - ol.z[sel].mean(0)) ** 2, axis=1)))
    res = linear_loop(lin, comp.controller, 600.0, waves, noise=NOISE, delay=1,
                      limits={"M": 2e8, "F": 3e7})
    assert 20 * np.log10(rms_open / res.rms(300.0, 600.0)) > 50.0


def test_exact_output_controller_uses_the_kinematics(comp, lin):
    ex = exact_output_controller(comp)
    assert isinstance(ex, DiscreteController)
    assert ex.recipe["exact_output"] is True
    # at a pose away from the trim the exact and linear load points differ
    x = lin.x0().copy()
    x[2] += 0.1
    z_exact = lin.model.outputs(x, ["xP", "yP"]) - comp.z_op
    z_lin = lin.output_matrix(["xP", "yP"]) @ (x - lin.x0())
    assert np.abs(z_exact - z_lin).max() > 1e-2
    xh = np.zeros(comp.model.n)
    xh[2] = 0.1
    du_exact = ex.command_deviation(xh)
    lin_map = exact_output_controller(comp, lambda xt: comp.z_op + lin.output_matrix(
        ["xP", "yP"]) @ (xt - lin.x0()))
    assert np.abs(du_exact - lin_map.command_deviation(xh)).max() > 1e3


def test_bad_design_input(lin):
    with pytest.raises(TypeError, match="Exosystem"):
        design_compensator(lin, None)
    with pytest.raises(ValueError, match="form"):
        design_compensator(lin, wave_model(), form="current")
    with pytest.raises(ValueError, match="output"):
        design_compensator(lin, wave_model(), measured=("y1", "xQ"))
    with pytest.raises(ValueError, match="noise"):
        design_compensator(lin, wave_model(), noise=[0.01])
    with pytest.raises(TypeError):
        design_compensator(lin, wave_model(), bogus=1)


def test_predictor_form_equals_the_delay_design_in_a_delayed_loop(lin):
    """Same information (y up to k-1 for the command over [t_k, t_k+1)), same optimum."""
    pred = design_compensator(lin, wave_model(), form="predictor").controller
    dly = design_compensator(lin, wave_model(), delay=1).controller
    a = linear_loop(lin, pred, 100.0, waves, noise=NOISE, seed=2)
    b = linear_loop(lin, dly, 100.0, waves, noise=NOISE, seed=2, delay=1)
    np.testing.assert_allclose(a.z, b.z, rtol=0, atol=1e-8 * np.abs(a.z).max())
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9 * np.abs(a.u).max())


@pytest.mark.parametrize("Ts", [0.05, 0.2])
def test_redesign_at_other_sample_periods(lin, Ts):
    comp = design_compensator(lin, wave_model(), Ts=Ts)
    assert comp.controller.Ts == Ts
    assert comp.info["dlqr_residual"] < 1e-8 and comp.info["kalman_residual"] < 1e-8
    assert predicted_rms(comp, process=False)["norm"] < 0.01


def test_shaping_filter_design_prediction_equals_the_full_lyapunov_solution(lin):
    """A stable (shaping-filter) wave model: the whole loop is stable, so the covariance
    of the full loop (one discrete Lyapunov equation) must equal the Sylvester-reduced
    prediction."""
    import scipy.linalg

    from crane_lti.controllers.disturbance import fit_spectrum, shaping_filter

    om = np.linspace(0.2, 3.0, 200)
    wp = 2 * np.pi / 10
    S = om**-5.0 * np.exp(-1.25 * (wp / om) ** 4)  # a Pierson-Moskowitz shape
    fit = fit_spectrum(om, S / S.max(), order=2)
    exo = combine(shaping_filter(fit, ("Fw1", "Fw2"), scale=3e6), bias(("M", "F"),
                                                                       drift=(1e5, 1e4)))
    comp = design_compensator(lin, exo)
    pred = predicted_rms(comp)
    cl_ = compensator_closed_loop(comp)
    T = cl_["scale"]
    # keep the input-bias random walks out: they are marginal; only the filter is stable
    W = cl_["W"].copy()
    bias_states = [comp.exo_index[i] for i, s in enumerate(comp.exosystem.states)
                   if s.endswith("_bias")]
    W[np.ix_(bias_states, bias_states)] = 0.0
    W[bias_states, :] = 0.0
    W[:, bias_states] = 0.0
    keep = np.setdiff1d(np.arange(cl_["A"].shape[0]), bias_states)
    A = (cl_["A"] * T[None, :] / T[:, None])[np.ix_(keep, keep)]
    G = (cl_["G"] / T[:, None])[keep]
    Cz = (cl_["Cz"] * T[None, :])[:, keep]
    assert np.abs(np.linalg.eigvals(A)).max() < 1
    X = scipy.linalg.solve_discrete_lyapunov(A, G @ W @ G.T)
    full = np.sqrt(np.diag(Cz @ X @ Cz.T))
    comp_nb = dataclasses.replace(comp, Qd=comp.Qd.copy())
    comp_nb.Qd[np.ix_(bias_states, bias_states)] = 0.0
    comp_nb.Qd[bias_states, :] = 0.0
    comp_nb.Qd[:, bias_states] = 0.0
    red = predicted_rms(comp_nb)
    np.testing.assert_allclose(full, [red["xP"], red["yP"]], rtol=1e-6)
    assert pred["norm"] > red["norm"] > 0


def test_linear_controller_is_the_designs_and_takes_another_gain(comp):
    from crane_lti.controllers.compensator import linear_controller

    same = linear_controller(comp)
    for k in ("A", "By", "Bu", "C", "Dy", "Du"):
        np.testing.assert_array_equal(getattr(same, k), getattr(comp.controller, k))
    assert same.recipe == comp.controller.recipe
    other = linear_controller(dataclasses.replace(comp, F=2.0 * comp.F), {"name": "double"})
    np.testing.assert_array_equal(other.A, comp.controller.A)  # the same estimator
    np.testing.assert_allclose(other.C, 2.0 * comp.controller.C, rtol=1e-12, atol=0)
    assert other.recipe == {"name": "double"}
