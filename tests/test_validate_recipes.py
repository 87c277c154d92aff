"""Controller recipes of scenarios, and controller files of every kind (MPC included)."""

import json

import numpy as np
import pytest
from tolerance import assert_same_commands

from crane_lti.controllers import LoopContext
from crane_lti.controllers.compensator import compensation_weights, design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.exact import ExactOutputController
from crane_lti.controllers.files import (
    ControllerFileError,
    controller_from_dict,
    controller_to_dict,
    load_controller,
    save_controller,
)
from crane_lti.controllers.mpc import MPC
from crane_lti.controllers.protocol import LinearController
from crane_lti.errors import ScenarioError
from crane_lti.params import CraneParams
from crane_lti.validation.recipes import RECIPES, build_controller
from crane_lti.validation.runner import design_context, design_controller, operating_point
from crane_lti.validation.scenario_file import parse_scenario

#: The recipe's earlier defaults (the recommended ones are recipes.RECOMMENDED).
PLAIN = {"tolerance": 0.01, "drift": 1e5, "bias_drift": [1e5, 1e4], "input_omegas": [],
         "noise_factor": 1.0, "exact_output": False, "exact_dynamics": False}


def scenario(recipe="compensator", parameters=None, waves=None, **extra):
    data = {"controller": {"recipe": recipe, "parameters": parameters or {}, **extra.pop(
        "controller", {})}}
    if waves is not None:
        data["waves"] = waves
    data.update(extra)
    return parse_scenario(data)


def _drive(ctrl, n=30, seed=0):
    """Commands of a controller fed the same pseudo-random measurements."""
    rng = np.random.default_rng(seed)
    ctrl.reset(LoopContext(Ts=0.1, t0=0.0, measured=ctrl.measured, commands=ctrl.commands,
                           u_initial=np.asarray(ctrl.u_op)))
    y_op = np.asarray(getattr(ctrl, "y_op", None) if not isinstance(ctrl, MPC)
                      else ctrl.estimator.y_op)
    u = np.asarray(ctrl.u_op, dtype=float)
    out = []
    for k in range(n):
        y = y_op + rng.normal(size=y_op.size) * [0.05, 2e-3, 1e-3, 5e-3][: y_op.size]
        u = ctrl.update(k, y, u)
        out.append(u)
    return np.array(out)


def test_registry_names():
    assert set(RECIPES) == {"compensator", "dlqr", "mpc", "file"}


def test_compensator_recipe_is_design_compensator_with_the_named_wave_model():
    sc = scenario(parameters={**PLAIN, "wave_model": "harmonics", "omegas": [0.2, 0.4]},
                  waves={"kind": "report"})
    ctrl, lin = design_controller(sc)
    exo = combine(bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2, 0.4),
                  drift=1e5), bias(("M", "F"), drift=(1e5, 1e4)))
    Q, R = compensation_weights(lin)
    ref = design_compensator(lin, exo, Q=Q, R=R).controller
    for k in ("A", "By", "Bu", "C", "Dy", "Du"):
        np.testing.assert_array_equal(getattr(ctrl, k), getattr(ref, k))
    # the report waves' default is the same model: sin^2(0.1 t) at 0.2 rad/s, + 0.4 rad/s
    auto, _ = design_controller(scenario(parameters=PLAIN, waves={"kind": "report"}))
    np.testing.assert_array_equal(auto.A, ctrl.A)
    assert auto.recipe["exosystem"][1]["omegas"] == [0.2, 0.4]


def test_no_parameters_is_the_recommended_design_and_parameters_adjust_it():
    """recipe = "compensator" alone: RECOMMENDED by wave model; a key given wins."""
    from crane_lti.validation.recipes import RECOMMENDED

    js, _ = design_controller(scenario())
    assert isinstance(js, ExactOutputController) and js.dynamics is not None
    exo = js.recipe["exosystem"]
    assert [r["kind"] for r in exo] == ["bias", "shaping_filter", "bias"]
    assert exo[2]["drift"] == list(RECOMMENDED["jonswap"]["bias_drift"])
    assert len(exo[1]["den"]) == 3  # order 2
    rep, _ = design_controller(scenario(waves={"kind": "report"}))
    exo = rep.recipe["exosystem"]
    assert exo[1]["omegas"] == [0.2, 0.4] and exo[1]["drift"] == [3e5, 3e5]
    assert exo[3] == {"kind": "harmonics", "signals": ["M", "F"], "omegas": [0.2, 0.4],
                      "drift": [1e5, 1e4]}
    assert rep.recipe["Q"]["xP"] == pytest.approx(1 / 0.01**2)
    adjusted, _ = design_controller(scenario(parameters={"tolerance": 0.05},
                                             waves={"kind": "report"}))
    assert adjusted.recipe["Q"]["xP"] == pytest.approx(1 / 0.05**2)
    assert adjusted.recipe["exosystem"][1]["drift"] == [3e5, 3e5]
    # the design's noise: 10 x the sensors' for the report's waves, 2 x for a sea; an
    # explicit table is taken as it is
    assert rep.recipe["noise"] == pytest.approx([0.1, 3e-3, 1e-3, 1e-2], rel=1e-12)
    assert js.recipe["noise"] == pytest.approx([0.02, 6e-4, 2e-4, 2e-3], rel=1e-12)
    given = {"y1": 0.05, "th1": 1e-3, "th2": 1e-3, "s": 1e-3}
    own, _ = design_controller(scenario(parameters={"noise": given}))
    assert own.recipe["noise"] == [0.05, 1e-3, 1e-3, 1e-3]
    plain, _ = design_controller(scenario(parameters={**PLAIN, "jonswap_order": 2}))
    assert isinstance(plain, LinearController)
    assert len(plain.recipe["exosystem"]) == 3 and plain.recipe["Q"]["xP"] == 1e4


def test_report_waves_scenario_is_the_headline_design_of_the_example():
    import runpy
    from pathlib import Path

    from crane_lti.validation.scenario_file import load_scenario

    root = Path(__file__).resolve().parents[1]
    ns = runpy.run_path(str(root / "examples" / "design_lqg.py"))
    comp, lin = ns["design"]()
    ctrl, lin2 = design_controller(load_scenario(root / "scenarios" / "report_waves.toml"))
    assert isinstance(ctrl, ExactOutputController)
    np.testing.assert_array_equal(lin2.q0, lin.q0)
    from crane_lti.controllers.exact import exact_output_controller

    ref = exact_output_controller(comp, dynamics=True)
    assert ctrl.dynamics is not None and "Hw" in ctrl.matrices
    assert set(ref.matrices) == set(ctrl.matrices)
    for k, v in ref.matrices.items():
        np.testing.assert_array_equal(ctrl.matrices[k], v, err_msg=k)


def test_jonswap_default_is_a_shaping_filter_and_exact_output():
    ctrl, lin = design_controller(scenario(parameters={"exact_output": True,
                                                       "jonswap_order": 4}))
    assert isinstance(ctrl, ExactOutputController)
    kinds = [r["kind"] for r in ctrl.recipe["exosystem"]]
    assert kinds == ["bias", "shaping_filter", "bias"]
    # order 4: a fourth-order filter per force
    assert len(ctrl.recipe["exosystem"][1]["den"]) == 5
    assert ctrl.measured == ("y1", "th1", "th2", "s") and ctrl.commands == ("M", "F")


def test_dlqr_recipe_has_only_bias_states_and_is_offset_free_model():
    ctrl, _ = design_controller(scenario("dlqr", {"input_bias": False}))
    assert [r["kind"] for r in ctrl.recipe["exosystem"]] == ["bias"]
    assert len(ctrl.state_names) == 8 + 2  # plant + Fw1, Fw2 biases


def test_locked_rod_designs_for_M_alone():
    sc = scenario(plant={"model": "reduced_locked"})
    assert sc.sensors.names == ("y1", "th1", "th2")
    ctrl, lin = design_controller(sc)
    assert ctrl.commands == ("M",) and lin.coords == ("y1", "th1", "th2")


def test_design_params_change_the_design_model_only():
    sc = scenario(design={"params": {"mL": 0.4e6}})
    ctrl, lin = design_controller(sc)
    assert lin.model.params.mL == 0.4e6 and sc.params.mL != 0.4e6
    assert operating_point(sc).lin.model.params.mL == sc.params.mL


def test_the_design_does_not_see_the_plant_params():
    """[plant] params are the true plant's: the design stays on CraneParams()."""
    sc = scenario(plant={"params": {"mL": 0.6e6, "k1": 1.0e6}})
    _, lin = design_controller(sc)
    assert lin.model.params == CraneParams()
    assert operating_point(sc).lin.model.params.mL == 0.6e6


def test_mpc_recipe_bounds_and_file_round_trip(tmp_path):
    sc = scenario("mpc", {"horizon": 8}, waves={"kind": "report"},
                  actuators={"limits": [1e8, 3e7], "rate_limits": [5e8, 1e8]})
    mpc, lin = design_controller(sc)
    assert isinstance(mpc, MPC) and mpc.settings.horizon == 8
    assert mpc.settings.on_failure == "fallback"
    np.testing.assert_array_equal(mpc.constraints.u_max, [1e8, 3e7])
    np.testing.assert_array_equal(mpc.constraints.rate_max, [5e8, 1e8])
    path = save_controller(mpc, tmp_path / "mpc.json", plant=lin)
    back = load_controller(path, plant=lin)
    assert isinstance(back, MPC) and back.recipe["name"] == "mpc"
    # the loaded matrices are the stored numbers in C order: the run agrees to the last
    # bits (5.4e-14 of a command's scale seen), see tolerance.RUN_RTOL
    assert_same_commands(_drive(back), _drive(mpc), what="MPC file round trip")
    # a bare MPC.to_dict() file loads too
    (tmp_path / "bare.json").write_text(json.dumps(mpc.to_dict()))
    assert_same_commands(_drive(load_controller(tmp_path / "bare.json")), _drive(mpc),
                         what="bare MPC.to_dict file")


@pytest.mark.parametrize("recipe", ["compensator", "dlqr"])
def test_every_kind_round_trips_through_a_dict(recipe):
    for exact in (False, True):
        ctrl, lin = design_controller(scenario(recipe, {"exact_output": exact}))
        doc = json.loads(json.dumps(controller_to_dict(ctrl, plant=lin)))
        back = controller_from_dict(doc, plant=lin)
        assert type(back) is type(ctrl)
        assert_same_commands(_drive(back), _drive(ctrl), what=f"{recipe}, exact={exact}")


def test_loading_checks_the_plant(tmp_path):
    ctrl, lin = design_controller(scenario())
    path = save_controller(ctrl, tmp_path / "c.json", plant=lin)
    other = operating_point(scenario(operating_point={"th2": 0.4, "s": 22.0})).lin
    with pytest.raises(ControllerFileError, match="operating point|q0"):
        load_controller(path, plant=other)
    locked = operating_point(scenario(plant={"model": "reduced_locked"})).lin
    with pytest.raises(ControllerFileError, match="output|states"):
        load_controller(path, plant=locked)
    with pytest.raises(TypeError, match="LinearController, ExactOutputController, MPC"):
        save_controller(object(), tmp_path / "x.json")


def test_file_recipe_checks_Ts_and_sensors(tmp_path):
    ctrl, lin = design_controller(scenario(parameters=PLAIN))
    path = save_controller(ctrl, tmp_path / "c.json", plant=lin)
    sc = scenario(controller={"Ts": 0.2}, parameters={"path": str(path)})
    with pytest.raises(ScenarioError, match="controller.Ts"):
        build_controller("file", design_context(sc, lin), {"path": str(path)})
    ok = scenario(parameters={})
    loaded = build_controller("file", design_context(ok, lin), {"path": str(path)})
    assert isinstance(loaded, LinearController)
    with pytest.raises(ScenarioError, match="controller.parameters.path.*no such file"):
        build_controller("file", design_context(ok, lin), {"path": str(tmp_path / "none.json")})


def test_a_file_scenario_carries_the_load_warnings_of_its_controller(tmp_path):
    """An unstable controller file loads (a warning), and the controller the run gets
    carries the message for results.json (``load_warnings``)."""
    from crane_lti.errors import UnstableControllerWarning

    ctrl, lin = design_controller(scenario(parameters=PLAIN))
    doc = json.loads(json.dumps(controller_to_dict(ctrl, plant=lin)))
    rho = np.abs(np.linalg.eigvals(ctrl.A)).max()
    doc["matrices"]["A"]["data"] = [v * 3.37 / rho for v in doc["matrices"]["A"]["data"]]
    (tmp_path / "unstable.json").write_text(json.dumps(doc))
    sc = parse_scenario({"controller": {"file": str(tmp_path / "unstable.json")}})
    with pytest.warns(UnstableControllerWarning, match=r"unstable\.json: .*radius 3\.37 > 1"):
        loaded, _ = design_controller(sc)
    assert len(loaded.load_warnings) == 1 and "spectral radius 3.37" in loaded.load_warnings[0]
    designed, _ = design_controller(scenario())
    assert not hasattr(designed, "load_warnings")  # a recipe's design: nothing loaded


@pytest.mark.parametrize(
    "recipe, parameters, extra, key, accepted",
    [
        ("lqg", {}, {}, "controller.recipe", "compensator, dlqr, mpc, file"),
        ("compensator", {"wave": 1}, {}, "controller.parameters.wave", "wave_model"),
        ("compensator", {"wave_model": "pm"}, {}, "controller.parameters.wave_model",
         "auto, harmonics, jonswap, bias"),
        ("compensator", {"wave_model": "harmonics"}, {}, "controller.parameters.omegas",
         "rad/s"),
        ("compensator", {"omegas": [0.2, -1.0], "wave_model": "harmonics"}, {},
         "controller.parameters.omegas", ">"),
        ("compensator", {"jonswap_order": 3}, {}, "controller.parameters.jonswap_order",
         "2, 4"),
        ("compensator", {"form": "smoother"}, {}, "controller.parameters.form",
         "filter, predictor"),
        ("compensator", {"regulated": ["xP"]}, {}, "controller.parameters.regulated", "2"),
        ("compensator", {"tolerance": 0}, {}, "controller.parameters.tolerance", "> 0"),
        ("compensator", {"exact_output": 1}, {}, "controller.parameters.exact_output",
         "True or False"),
        ("dlqr", {"omegas": [0.2]}, {}, "controller.parameters.omegas", "exact_output"),
        ("mpc", {"horizon": 0}, {}, "controller.parameters.horizon", ">= 1"),
        ("mpc", {"on_failure": "ignore"}, {}, "controller.parameters.on_failure",
         "raise, fallback"),
        ("compensator", {"Hs": 2.0, "wave_model": "jonswap"}, {"waves": {"kind": "report"}},
         "controller.parameters.Tp", "required"),
    ],
)
def test_bad_recipe_parameters_name_the_key(recipe, parameters, extra, key, accepted):
    with pytest.raises(ScenarioError) as info:  # unknown recipes: when the file is read
        design_controller(scenario(recipe, parameters, **extra))
    assert info.value.key == key
    assert accepted in str(info.value)


def test_mpc_recipe_is_compensator_mpc_of_the_recipe_compensator():
    """The recipe is a thin wrapper: the same MPC from controllers.mpc.compensator_mpc."""
    from crane_lti.controllers.mpc import compensator_mpc, compensator_weights
    from crane_lti.validation.recipes import compensator_for
    from crane_lti.validation.runner import design_context

    sc = scenario("mpc", {"horizon": 8, "tolerance": 0.02}, waves={"kind": "report"},
                  actuators={"limits": [1e8, 3e7], "rate_limits": [5e8, 1e8]})
    mpc, lin = design_controller(sc)
    ctx = design_context(sc)
    comp = compensator_for(ctx, {"tolerance": 0.02}, "mpc")
    direct = compensator_mpc(comp, lin, {"M": 1e8, "F": 3e7}, Ts=0.1, tolerance=0.02,
                             horizon=8, rate_limits={"M": 5e8, "F": 1e8})
    assert_same_commands(_drive(direct), _drive(mpc), what="recipe vs compensator_mpc")
    Q, R = compensator_weights(comp, lin, {"M": 1e8, "F": 3e7}, 0.02)
    nr = comp.plant.n
    assert np.all(Q[nr:, :] == 0.0) and np.all(Q[:, nr:] == 0.0)
    np.testing.assert_allclose(np.diag(Q)[:nr] >= 1e-6, True)
    assert R.shape == (2, 2) and np.all(np.diag(R) > 0)


def test_jonswap_force_filter_fits_the_force_spectrum_and_checks_its_arguments():
    from crane_lti import CraneParams, jonswap_spectrum
    from crane_lti.controllers.disturbance import jonswap_force_filter

    p = CraneParams()
    exo = jonswap_force_filter(p, 2.0, 10.0, order=4)
    assert exo.signals == ("Fw1", "Fw2") and exo.S.shape == (8, 8)  # order 4 per force
    # |G(j w_p)|^2 = pi S_F(w_p): the fitted filter carries the force spectrum at the peak
    num, den = (np.asarray(exo.recipe[0][k]) for k in ("num", "den"))
    wp = 2.0 * np.pi / 10.0
    target = (p.kw**2 + (p.dw * wp) ** 2) * jonswap_spectrum(np.array([wp]), 2.0, 10.0, 3.3)
    fitted = np.abs(np.polyval(num, 1j * wp) / np.polyval(den, 1j * wp)) ** 2 / np.pi
    np.testing.assert_allclose(fitted, target[0], rtol=0.25)
    # the force grows with the buoyancy damper: dw = 0 gives a smaller spectrum
    low = jonswap_force_filter(p.replace(dw=0.0), 2.0, 10.0, order=4)
    num0, den0 = (np.asarray(low.recipe[0][k]) for k in ("num", "den"))
    g0 = np.abs(np.polyval(num0, 1j * wp) / np.polyval(den0, 1j * wp)) ** 2 / np.pi
    assert g0 < fitted
    with pytest.raises(ValueError, match="order must be one of 2, 4"):
        jonswap_force_filter(p, 2.0, 10.0, order=3)
    with pytest.raises(ValueError, match="Hs"):
        jonswap_force_filter(p, -1.0, 10.0)
