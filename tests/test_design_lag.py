"""Actuator lags in the design model: ``lagged_plant``, ``design_compensator(time_constants)``
and ``[design] time_constants`` of scenario files."""
import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers import (
    design_compensator,
    exact_output_controller,
    lagged_plant,
    load_controller,
    save_controller,
)
from crane_lti.controllers.disturbance import harmonics
from crane_lti.errors import ScenarioError
from crane_lti.validation.runner import (
    RunSpec,
    design_context,
    design_controller,
    design_key,
    run_closed_loop,
)
from crane_lti.validation.scenario_file import parse_scenario

TAU = {"M": 0.05, "F": 0.1}


@pytest.fixture(scope="module")
def lin():
    m = cl.CraneModel()
    return cl.linearize(m, cl.trim(m, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F")))


def test_lagged_plant_is_the_plant_behind_first_order_lags(lin):
    """G_lag(s) = G(s) diag(1, 1, 1/(tau_M s + 1), 1/(tau_F s + 1)), exactly."""
    p = lagged_plant(lin, TAU)
    assert p.states[-2:] == ("M_act", "F_act") and p.n == lin.A.shape[0] + 2
    np.testing.assert_array_equal(p.x0[-2:], np.asarray(lin.u0)[[2, 3]])
    eig = np.sort_complex(np.linalg.eigvals(p.A))
    want = np.sort_complex(np.r_[np.linalg.eigvals(lin.A), -1 / 0.05, -1 / 0.1])
    np.testing.assert_allclose(eig, want, rtol=1e-9, atol=1e-12)
    g0 = lin.ss(inputs=list(lin.inputs), outputs=["xP", "yP"])
    g1 = p.ss(list(lin.inputs), ["xP", "yP"])
    for w in (0.05, 0.6, 3.0):
        lag = np.diag([1.0, 1.0, 1 / (1j * w * 0.05 + 1), 1 / (1j * w * 0.1 + 1)])
        h0 = np.asarray(control.evalfr(g0, 1j * w)) @ lag
        np.testing.assert_allclose(np.asarray(control.evalfr(g1, 1j * w)), h0, rtol=1e-8)
    assert lagged_plant(lin, {"M": 0.0, "F": 0.0}).n == lin.A.shape[0]  # no lag: as it was


@pytest.mark.parametrize("tc, match", [({"M": -0.1}, r"time_constants\['M'\]"),
                                       ({"M": float("nan")}, r"time_constants\['M'\]"),
                                       ({"X": 0.1}, "time_constants input"),
                                       ([0.1, 0.1], "mapping")])
def test_lagged_plant_bad_input(lin, tc, match):
    with pytest.raises((TypeError, ValueError), match=match):
        lagged_plant(lin, tc)


@pytest.fixture(scope="module")
def designs(lin):
    exo = harmonics(("Fw1", "Fw2"), [0.6, 0.8], drift=1e5)
    return {tau: design_compensator(lin, exo, delay=1, time_constants={"M": tau, "F": tau})
            for tau in (0.0, 0.2)}


def test_the_lag_design_models_the_lag_and_its_exact_form_linearizes_to_it(designs):
    c = designs[0.2]
    assert c.model.states[8:10] == ("M_act", "F_act")
    assert c.controller.recipe["time_constants"] == {"M": 0.2, "F": 0.2}
    assert designs[0.0].model.n == c.model.n - 2
    assert c.info["regulator_residual"] < 1e-10
    ex = exact_output_controller(c, dynamics=True)
    lc = ex.linear_controller()
    for k in ("A", "By", "C", "Dy", "Bu", "Du"):
        np.testing.assert_array_equal(getattr(lc, k), getattr(c.controller, k))


def test_the_lag_design_round_trips_through_a_file(lin, designs, tmp_path):
    ex = exact_output_controller(designs[0.2], dynamics=True)
    path = save_controller(ex, tmp_path / "lag.json", plant=lin)
    back = load_controller(path, plant=lin)
    for k, v in ex.matrices.items():
        np.testing.assert_array_equal(back.matrices[k], v)
    x = np.zeros(ex.matrices["A"].shape[0])
    x[[0, 8]] = 0.1, 1e6  # a heave and an applied torque off the trim: same command
    np.testing.assert_allclose(back.command_deviation(x), ex.command_deviation(x), rtol=1e-12)


def _scenario(tau, dtc=None, recipe="compensator", duration=120.0):
    data = {"duration": duration, "controller": {"recipe": recipe, "delay": 1},
            "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0},
            "actuators": {"time_constants": [tau, tau]}}
    if dtc is not None:
        data["design"] = {"time_constants": [dtc, dtc]}
    return parse_scenario(data)


def test_design_time_constants_reach_the_design_and_only_it():
    blind, aware = _scenario(0.2), _scenario(0.2, 0.2)
    assert design_context(aware).time_constants == {"M": 0.2, "F": 0.2}
    assert design_context(blind).time_constants is None
    assert design_context(_scenario(0.2, 0.0)).time_constants is None
    assert design_key(aware) != design_key(blind)
    assert design_key(_scenario(0.1, 0.2)) == design_key(aware)  # the plant's lag: not
    ctrl, _ = design_controller(aware)
    assert "M_act_hat" in ctrl.state_names and ctrl.recipe["time_constants"] == {"M": 0.2,
                                                                           "F": 0.2}


def test_design_time_constants_are_checked():
    with pytest.raises(ScenarioError, match=r"design.time_constants\[1\]"):
        parse_scenario({"controller": {"recipe": "compensator"},
                        "design": {"time_constants": [0.1, -0.1]}})


def test_a_known_lag_modelled_recovers_the_attenuation():
    """Nominal plant with a 0.2 s lag on M and F (measured 2026-12-24, 600 s, seeds 1-3:
    lag-blind 25.6 / 27.6 / 23.8 dB, lag-aware 39.7 / 41.1 / 38.1 dB); here 120 s, one seed."""
    blind = run_closed_loop(RunSpec(_scenario(0.2)), 2)
    aware = run_closed_loop(RunSpec(_scenario(0.2, 0.2)), 2)
    assert aware["stable"] and blind["stable"]
    assert aware["attenuation_db"] > blind["attenuation_db"] + 6.0


def test_the_mpc_recipe_models_the_design_lag():
    """60 s on the 0.2 s lag plant (measured 2026-12-24: lag-aware 28.5 dB, stable;
    lag-blind 17.8 dB, not stable)."""
    aware = run_closed_loop(RunSpec(_scenario(0.2, 0.2, "mpc", 60.0)), 1)
    blind = run_closed_loop(RunSpec(_scenario(0.2, None, "mpc", 60.0)), 1)
    assert aware["stable"] and aware["mpc_failures"] == 0
    assert aware["attenuation_db"] > blind["attenuation_db"] + 6.0
