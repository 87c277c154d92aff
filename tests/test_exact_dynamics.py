"""The exact-dynamics correction: its defining identity, order, files, recipes and effect."""

import dataclasses

import numpy as np
import pytest
from tolerance import assert_same_commands

import crane_lti as cl
from crane_lti.controllers import LoopContext
from crane_lti.controllers.compensator import design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.exact import (
    DynamicsCorrection,
    ExactOutputController,
    exact_output_controller,
    wave_force_map,
)
from crane_lti.controllers.files import controller_from_dict, controller_to_dict
from crane_lti.errors import ScenarioError
from crane_lti.validation.runner import design_controller
from crane_lti.validation.scenario_file import parse_scenario


@pytest.fixture(scope="module")
def lin(lin_wave_trim):
    return lin_wave_trim


@pytest.fixture(scope="module")
def comp(lin):
    exo = combine(bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5),
                  bias(("M", "F"), drift=(1e5, 1e4)))
    return design_compensator(lin, exo)


def _state(lin, scale, rng):
    """A state and inputs away from the operating point by ``scale`` (metres, radians)."""
    dx = rng.standard_normal(2 * lin.n) * scale * np.array([1, 0.05, 0.05, 1] * 2)
    du = rng.standard_normal(4) * scale * np.array([1e7, 1e7, 5e7, 1e7])
    return lin.x0() + dx, lin.u0 + du


def test_linear_model_driven_by_du_plus_d_has_the_models_accelerations(lin):
    corr = DynamicsCorrection(lin, ("M", "F"))
    rng = np.random.default_rng(1)
    for scale in (0.1, 1.0, 3.0):
        x, u = _state(lin, scale, rng)
        d = corr(x, u)
        n = lin.n
        q, qd = x[:n], x[n:]
        du = u - lin.u0
        du[corr.columns] += d
        qdd_lin = np.linalg.solve(lin.M, lin.S @ du - lin.D @ (qd - lin.qd0)
                                  - lin.K @ (q - lin.q0))
        qdd = lin.model.accelerations(q, qd, u)
        np.testing.assert_allclose(qdd_lin, qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())
        np.testing.assert_array_equal(corr.command_part(d), d[2:])


def test_correction_is_of_second_order_and_zero_at_the_operating_point(lin):
    corr = DynamicsCorrection(lin, ("M", "F"))
    d0 = corr(lin.x0(), lin.u0)
    assert np.abs(d0).max() < 1e-6 * np.abs(lin.u0).max()
    rng = np.random.default_rng(2)
    dx = rng.standard_normal(2 * lin.n) * np.array([1, 0.05, 0.05, 1] * 2)
    du = np.array([1e7, -1e7, 3e7, 5e6])
    eps = 1e-2
    d1 = corr(lin.x0() + eps * dx, lin.u0 + eps * du)
    d2 = corr(lin.x0() + 2 * eps * dx, lin.u0 + 2 * eps * du)
    ratio = np.linalg.norm(d2) / np.linalg.norm(d1)
    assert ratio == pytest.approx(4.0, rel=0.05)  # quadratic, no linear part


def test_correction_of_a_linear_model_is_zero(lin):
    own = dataclasses.replace(lin, model=lin.plant())  # the linear model as the "model"
    corr = DynamicsCorrection(own, ("M", "F"))
    x, u = _state(lin, 2.0, np.random.default_rng(3))
    assert np.abs(corr(x, u)).max() < 1e-6 * np.abs(u).max()


def test_locked_model_has_one_command():
    model = cl.CraneModel(lock_s=22.0)
    lin = cl.linearize(model, cl.trim(model, fixed={"th2": 0.3}, u=[5e7, 5e7, 0, 0]))
    corr = DynamicsCorrection(lin, ("M",))
    x, u = lin.x0().copy(), lin.u0
    x[1] += 0.02
    x[2] += 0.05
    d = corr(x, u)
    assert d.shape == (3,) and np.abs(d).max() > 0
    with pytest.raises(ValueError, match="as many wave forces and commands as coordinates"):
        DynamicsCorrection(lin, ("M", "F"))


def test_bad_input(lin, comp):
    with pytest.raises(ValueError, match="as many wave forces and commands as coordinates"):
        DynamicsCorrection(lin, ("M",))
    with pytest.raises(ValueError, match=r"unknown command name\(s\) \['torque'\]"):
        DynamicsCorrection(lin, ("M", "torque"))
    with pytest.raises(ValueError, match="commands must be distinct inputs"):
        DynamicsCorrection(lin, ("M", "M"))
    with pytest.raises(ValueError, match="one state and one input vector"):
        DynamicsCorrection(lin, ("M", "F"), compiled=False)(np.zeros((2, 8)), np.zeros((2, 4)))
    with pytest.raises(TypeError, match="LinearModel"):
        DynamicsCorrection(lin.ss(), ("M", "F"))
    with pytest.raises(TypeError, match="dynamics must be True or False"):
        exact_output_controller(comp, dynamics="yes")
    with pytest.raises(ValueError, match="output_map must be a callable, 'linear' or None"):
        exact_output_controller(comp, "exact")
    ss_comp = design_compensator(lin.ss(outputs=list(lin.states) + ["xP", "yP"]),
                                 comp.exosystem)
    with pytest.raises(TypeError, match="dynamics=True needs a Compensator designed on a "
                       "LinearModel"):
        exact_output_controller(ss_comp, lambda x: np.zeros(2), np.zeros(8), dynamics=True)


def _drive(ctrl, n=40, seed=0, clip=None):
    rng = np.random.default_rng(seed)
    ctrl.reset(LoopContext(Ts=0.1, t0=0.0, measured=ctrl.measured, commands=ctrl.commands,
                           u_initial=np.asarray(ctrl.u_op)))
    u = np.asarray(ctrl.u_op, dtype=float)
    out = []
    for k in range(n):
        y = ctrl.y_op + rng.standard_normal(4) * [0.5, 0.02, 0.02, 0.5]
        u = ctrl.update(k, y, u)
        if clip is not None:
            u = np.clip(u, -clip, clip)
        out.append(u)
    return np.array(out)


def test_controller_cancels_the_command_part(comp, lin):
    plain = exact_output_controller(comp)
    dyn = exact_output_controller(comp, dynamics=True)
    assert dyn.recipe["exact_dynamics"] is True and plain.recipe["exact_dynamics"] is False
    assert dyn.recipe["output_map"] == "exact"
    xh = np.zeros(comp.model.n)
    xh[1], xh[2], xh[6] = 0.02, 0.05, 0.01  # th1, th2, th2_dot
    du = dyn.command_deviation(xh)
    np.testing.assert_array_equal(du, plain.command_deviation(xh))
    u = lin.u0.copy()
    u[:2] += wave_force_map(comp) @ xh
    u[2:] = comp.u_op + du
    ref = DynamicsCorrection(lin, ("M", "F"))(lin.x0() + xh[:8], u)[2:]
    np.testing.assert_allclose(dyn.correction(xh, du), ref, rtol=1e-12)
    assert np.abs(ref).max() > 1e3  # the correction is not negligible at this pose
    # driven by the same measurements, the commands differ by the corrections
    a, b = _drive(plain), _drive(dyn)
    assert np.abs(a - b).max() > 1e3


def test_dynamics_on_the_linear_model_equals_the_controller_without(comp, lin):
    own = dataclasses.replace(lin, model=lin.plant())
    c2 = dataclasses.replace(comp, source=own)
    a = _drive(exact_output_controller(c2, "linear"), clip=None)
    b = _drive(exact_output_controller(c2, "linear", dynamics=True), clip=None)
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-6 * np.abs(a).max())
    np.testing.assert_allclose(_drive(comp.controller), a, rtol=1e-9,
                               atol=1e-6 * np.abs(a).max())


@pytest.mark.parametrize("output", [None, "linear"])
def test_file_round_trip(comp, lin, output):
    ctrl = exact_output_controller(comp, output, dynamics=True)
    doc = controller_to_dict(ctrl, plant=lin)
    assert doc["recipe"]["exact_dynamics"] is True and "Hw" in doc["matrices"]
    back = controller_from_dict(doc, plant=lin)
    assert isinstance(back, ExactOutputController) and back.dynamics is not None
    assert back.recipe["output_map"] == ("exact" if output is None else "linear")
    # the same matrices in another layout: equal to the last bits (2.5e-12 seen per
    # command value, 2.4e-14 of a command's scale)
    assert_same_commands(_drive(back), _drive(ctrl), what=f"file round trip, {output}")


def test_custom_output_map_is_not_written(comp, lin):
    ctrl = exact_output_controller(comp, lambda x: comp.z_op, dynamics=True)
    assert ctrl.recipe["output_map"] == "custom"
    with pytest.raises(ValueError, match="custom output_map"):
        controller_to_dict(ctrl, plant=lin)


def test_recipe_flag():
    with pytest.raises(ScenarioError, match="controller.parameters.exact_dynamics"):
        design_controller(parse_scenario({"controller": {"recipe": "compensator",
                                                         "parameters": {"exact_dynamics": "yes"}}}))
    sc = parse_scenario({"controller": {"recipe": "compensator", "parameters": {
        "wave_model": "jonswap", "exact_output": False, "exact_dynamics": True}}})
    ctrl, lin = design_controller(sc)
    assert isinstance(ctrl, ExactOutputController) and ctrl.dynamics is not None
    assert ctrl.recipe["output_map"] == "linear"  # the correction alone
    both, _ = design_controller(parse_scenario({"controller": {"recipe": "dlqr", "parameters": {
        "exact_output": True, "exact_dynamics": True}}}))
    assert both.recipe["output_map"] == "exact" and both.dynamics is not None
    # the effect on the nonlinear crane: tests/test_examples_design.py (the study script)


def _reference_run(ctrl, n=30, seed=1, clip=3e6):
    """The controller's update written out (the module docstring's recursion), saturating."""
    m = ctrl.matrices
    rng = np.random.default_rng(seed)
    ctrl.reset()
    s = np.zeros(m["A"].shape[0])
    xh_prev = None
    u_app = ctrl.u_op.copy()
    for k in range(n):
        y = ctrl.y_op + rng.standard_normal(4) * [0.5, 0.02, 0.02, 0.5]
        u = ctrl.update(k, y, u_app)
        dy = y - ctrl.y_op
        if ctrl.delay == 0:
            du_app = u_app - ctrl.u_op
            if xh_prev is not None:
                du_app = du_app + ctrl.correction(xh_prev, du_app)
            xp = s + m["B"] @ du_app
        else:
            xp = s
        innov = dy - m["C"] @ xp
        xh = xp + m["Lu"] @ innov
        du = ctrl.command_deviation(xh)
        s = m["A"] @ (xp + m["L"] @ innov) + (m["B"] @ du if ctrl.delay else 0.0)
        # with a design delay d: at x[k+d|k], the prediction x[k+1|k] run d - 1 samples
        at = xh if ctrl.delay == 0 else np.linalg.matrix_power(m["A"], ctrl.delay - 1) @ s
        d = ctrl.correction(at, du)
        np.testing.assert_allclose(u, ctrl.u_op + du - d, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(ctrl.state, s, rtol=1e-12, atol=1e-12 * np.abs(s).max())
        assert np.abs(d).max() > 0  # the correction is active
        xh_prev = xh
        u_app = np.clip(u, ctrl.u_op - clip, ctrl.u_op + clip)  # saturation: applied != u


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_update_is_the_documented_recursion(lin, comp, delay):
    c = comp if delay == 0 else design_compensator(lin, comp.exosystem, delay=delay)
    dyn = exact_output_controller(c, dynamics=True)
    assert dyn.delay == delay
    _reference_run(dyn)
    # reset clears the state and the last correction: the same run again, bit for bit
    # (exact by construction: one object, its own arrays, the same inputs and kernels)
    a, b = _drive(dyn, seed=4), _drive(dyn, seed=4)
    np.testing.assert_array_equal(a, b)


def test_old_controller_files_load_without_the_new_recipe_keys(comp, lin):
    doc = controller_to_dict(exact_output_controller(comp), plant=lin)
    for k in ("output_map", "exact_dynamics"):
        doc["recipe"].pop(k)
    doc["plant"].pop("params")
    back = controller_from_dict(doc, plant=lin)
    assert back.dynamics is None and back.recipe["output_map"] == "exact"
    assert_same_commands(_drive(back), _drive(exact_output_controller(comp)),
                         what="old file vs new design")


def test_controller_files_refuse_a_bad_recipe_or_another_model(comp, lin):
    from crane_lti.controllers.files import ControllerFileError

    doc = controller_to_dict(exact_output_controller(comp, dynamics=True), plant=lin)
    bad = {**doc, "recipe": {**doc["recipe"], "exact_dynamics": "no"}}
    with pytest.raises(ControllerFileError, match="recipe.exact_dynamics: must be true or "
                       "false"):
        controller_from_dict(bad, plant=lin)
    with pytest.raises(ControllerFileError, match="recipe of an exact-output controller"):
        controller_from_dict({**doc, "recipe": None}, plant=lin)
    # the same trim, other damping: the controller's dynamics would silently change
    other = cl.linearize(lin.model.replace(dw=2.0 * lin.model.params.dw),
                         cl.trim(lin.model.replace(dw=2.0 * lin.model.params.dw),
                                 fixed={"th2": 0.3, "s": 22.0}, u=[5e7, 5e7, 0, 0]))
    np.testing.assert_allclose(other.q0, lin.q0, rtol=1e-9)
    with pytest.raises(ControllerFileError, match=r"other parameters than the plant's: \['dw'\]"):
        controller_from_dict(doc, plant=other)
