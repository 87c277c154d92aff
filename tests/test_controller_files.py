"""Controller files: bit-exact round trip and plant checks."""

import json

import numpy as np
import pytest
from tolerance import assert_same_commands

import crane_lti as cl
from crane_lti.controllers.compensator import design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.files import ControllerFileError, load_controller, save_controller
from crane_lti.controllers.protocol import LinearController

MATRICES = ("A", "By", "Bu", "C", "Dy", "Du", "y_op", "u_op", "x0")


def _lin(th2=0.3):
    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": th2, "s": 22.0},
                                       u=[5e7, 5e7, 0, 0]))


@pytest.fixture(scope="module")
def lin():
    return _lin()


@pytest.fixture(scope="module")
def ctrl(lin):
    exo = combine(bias(("Fw1", "Fw2", "M", "F"), drift=1e5), harmonics(drift=1e5))
    return design_compensator(lin, exo).controller


def test_round_trip_is_bit_exact(ctrl, lin, tmp_path):
    path = save_controller(ctrl, tmp_path / "c.json", plant=lin)
    back = load_controller(path, plant=lin)
    for k in MATRICES:
        a, b = getattr(ctrl, k), getattr(back, k)
        assert a.shape == b.shape and np.array_equal(a, b), k
    assert back.Ts == ctrl.Ts
    assert (back.measured, back.commands, back.state_names) == (
        ctrl.measured, ctrl.commands, ctrl.state_names)
    assert back.recipe == json.loads(json.dumps(ctrl.recipe))
    # and it runs the same (to the last bits: the loaded arrays may have another layout)
    ctrl.reset()
    back.reset()
    y = ctrl.y_op + 0.01
    assert_same_commands(back.update(0, y, back.u_op), ctrl.update(0, y, ctrl.u_op),
                         what="loaded vs designed LinearController")


def test_static_gain_round_trip(tmp_path):
    c = LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 1)), C=np.zeros((1, 0)),
                         Dy=[[-1.5e7]], Ts=0.05, measured=("th2",), commands=("M",),
                         y_op=[0.3], u_op=[3.2e7], recipe={"name": "static"})
    back = load_controller(save_controller(c, tmp_path / "s.json"))
    assert back.A.shape == (0, 0) and np.array_equal(back.Dy, c.Dy)


def test_plant_mismatch_is_a_clear_error(ctrl, lin, tmp_path):
    path = save_controller(ctrl, tmp_path / "c.json", plant=lin)
    with pytest.raises(ControllerFileError, match="operating point"):
        load_controller(path, plant=_lin(0.25))
    locked = cl.CraneModel(lock_s=22.0)
    lin3 = cl.linearize(locked, cl.trim(locked, fixed={"th2": 0.3}, free_inputs=("M",)))
    with pytest.raises(ControllerFileError, match="output"):
        load_controller(path, plant=lin3)
    # without a stored plant description the operating point is still checked
    path2 = save_controller(ctrl, tmp_path / "c2.json")
    with pytest.raises(ControllerFileError, match="y_op"):
        load_controller(path2, plant=_lin(0.25))
    assert isinstance(load_controller(path2, plant=lin), LinearController)


def test_not_a_controller_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{\"format\": \"other\"}")
    with pytest.raises(ControllerFileError, match="not a crane_lti controller"):
        load_controller(p)
    p.write_text("not json")
    with pytest.raises(ControllerFileError, match="JSON"):
        load_controller(p)
    with pytest.raises(TypeError, match="LinearController"):
        save_controller(object(), tmp_path / "y.json")


def test_exact_output_controller_round_trip(lin, tmp_path):
    from crane_lti.controllers.exact import exact_output_controller

    exo = combine(bias(("Fw1", "Fw2", "M", "F"), drift=1e5), harmonics(drift=1e5))
    ex = exact_output_controller(design_compensator(lin, exo))
    path = save_controller(ex, tmp_path / "exact.json", plant=lin)
    with pytest.raises(ControllerFileError, match="plant="):
        load_controller(path)
    back = load_controller(path, plant=lin)
    for k, v in ex.matrices.items():
        assert np.array_equal(v, back.matrices[k]), k
    assert back.recipe["exact_output"] is True and back.regulated == ("xP", "yP")
    ex.reset()
    back.reset()
    rng = np.random.default_rng(0)
    u = ex.u_op.copy()
    runs = []
    for k in range(20):
        y = ex.y_op + rng.standard_normal(4) * [0.5, 0.02, 0.05, 0.5]
        u1, u2 = ex.update(k, y, u), back.update(k, y, u)
        runs.append((u1, u2))
        u = u1
    # the stored matrices are bit-exact (above); the runs agree to the last bits only:
    # the design's B is F-ordered and its Cz strided, the loaded ones C-ordered, and
    # OpenBLAS sums the two layouts in another order on some kernels (6e-16 seen)
    designed, loaded = (np.array(r) for r in zip(*runs, strict=True))
    assert_same_commands(loaded, designed, what="loaded vs designed ExactOutputController")
    with pytest.raises(ControllerFileError, match="operating point"):
        load_controller(path, plant=_lin(0.25))


def test_numpy_nan_is_not_written_silently():
    """A numpy NaN or inf is refused like a Python one (not written as NaN/Infinity)."""
    from crane_lti.controllers.files import _jsonable

    for bad in (float("nan"), np.float64("nan"), np.float32("inf"), [1.0, np.float64("-inf")]):
        with pytest.raises(ValueError, match="non-finite"):
            _jsonable(bad)
    assert _jsonable({"a": np.float64(1.5), "b": [np.int64(2), None]}) == {"a": 1.5, "b": [2, None]}


def test_run_tolerance_still_sees_a_single_precision_copy(ctrl):
    """RUN_RTOL (1e-9) lets the last bits differ but not a float32 copy of the matrices."""
    import dataclasses

    rounded = dataclasses.replace(ctrl, **{k: getattr(ctrl, k).astype(np.float32).astype(float)
                                           for k in ("A", "By", "Bu", "C", "Dy", "Du")})

    def run(c):
        c.reset()
        rng = np.random.default_rng(3)
        u, out = c.u_op, []
        for k in range(20):
            u = c.update(k, c.y_op + rng.standard_normal(c.y_op.size) * 0.01, u)
            out.append(u)
        return np.array(out)

    assert_same_commands(run(ctrl), run(ctrl))
    with pytest.raises(AssertionError, match="runs differ by"):
        assert_same_commands(run(rounded), run(ctrl), what="float32 copy")


#: An MPC file as written before the MPC's options moved to MPCSettings (horizon "N",
#: bounds, rate limits, soft output constraint, fallback; infinite bounds as null).
OLD_MPC_FILE = {
    "format": "crane_lti.controller", "version": 1, "kind": "MPC", "Ts": 0.1,
    "measured": ["p", "v"], "commands": ["u1", "u2"], "state_names": ["p", "v", "d"],
    "y_op": [0.0, 0.5], "u_op": [1.0, 0.0],
    "mpc": {
        "type": "mpc", "version": 1, "Ts": 0.1, "N": 5, "measured": ["p", "v"],
        "commands": ["u1", "u2"], "state_names": ["p", "v", "d"],
        "A": [[1.0, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]],
        "B": [[0.005, 0.0], [0.1, 0.02], [0.0, 0.0]],
        "Q": [[1.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]],
        "R": [[0.01, 0.0], [0.0, 0.1]],
        "P": [[2.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.0]], "n_regulated": 2,
        "C": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], "L": [[0.5, 0.0], [0.0, 0.4], [0.1, 0.2]],
        "u_op": [1.0, 0.0], "y_op": [0.0, 0.5], "x_init": [0.0, 0.0, 0.1],
        "u_min": [-1.0, -2.0], "u_max": [3.0, None], "rate_max": [10.0, None],
        "Cz": [[1.0, 0.0, 0.0]], "z_min": [-0.2], "z_max": [0.2], "soft": True,
        "soft_l1": 5.0, "soft_l2": 100.0, "on_failure": "fallback", "eps": 1e-07,
        "max_iter": 4000,
    },
    "recipe": {"name": "by hand"}, "plant": None,
}

#: Its commands for four measurements, computed by the MPC that wrote it.
OLD_MPC_COMMANDS = [[0.0, -0.015250713010354383], [0.06893089178431, -0.010618665995943261],
                    [0.23597598581155632, -0.00949424156278598],
                    [1.2046384833817871, 0.0037465744785099998]]


def test_an_mpc_file_of_the_old_form_loads_and_is_written_back_unchanged(tmp_path):
    from crane_lti.controllers.files import controller_to_dict
    from crane_lti.controllers.mpc import MPC

    path = tmp_path / "old_mpc.json"
    path.write_text(json.dumps(OLD_MPC_FILE))
    mpc = load_controller(path)
    assert isinstance(mpc, MPC) and mpc.recipe == {"name": "by hand"}
    s = mpc.settings
    assert (s.horizon, s.n_regulated, s.on_failure, s.eps, s.max_iter) == (
        5, 2, "fallback", 1e-7, 4000)
    np.testing.assert_array_equal(mpc.constraints.u_max, [3.0, np.inf])
    np.testing.assert_array_equal(mpc.constraints.rate_max, [10.0, np.inf])
    u, out = np.array([1.0, 0.0]), []
    for y in ([0.3, 0.5], [0.25, 0.3], [0.1, 0.6], [-0.1, 0.4]):
        u = mpc.update(0, y, u)
        assert mpc.last.status == "solved"
        out.append(u)
    # the first move is on the rate limit of u1 (1 per sample)
    assert out[0][0] == pytest.approx(0.0, abs=1e-12)
    assert_same_commands(np.array(out), np.array(OLD_MPC_COMMANDS), what="old MPC file")
    assert controller_to_dict(mpc) == OLD_MPC_FILE  # the format is unchanged
