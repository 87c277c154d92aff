"""Controller files: bit-exact round trip and plant checks."""

import json
import re
import warnings

import numpy as np
import pytest
from tolerance import assert_same_commands

import crane_lti as cl
from crane_lti.controllers.compensator import design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.files import ControllerFileError, load_controller, save_controller
from crane_lti.controllers.protocol import LinearController
from crane_lti.errors import ControllerFileWarning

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
    with pytest.warns(ControllerFileWarning, match="plant: null"):  # states not comparable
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


# ---------------------------------------------------------------- issue 16: strict files

def _small(A=((0.5, 0.1), (0.0, 0.8)), recipe=None) -> LinearController:
    """A 2-state controller from th2 to M (no plant needed)."""
    return LinearController(A=np.array(A, dtype=float), By=[[1.0], [0.5]], Bu=[[0.0], [0.1]],
                            C=[[-2.0, 1.0]], Dy=[[-1.5e7]], Du=[[0.0]], Ts=0.1,
                            measured=("th2",), commands=("M",), y_op=[0.3], u_op=[3.2e7],
                            recipe={"name": "by hand"} if recipe is None else recipe)


def _doc(ctrl=None, **kw) -> dict:
    from crane_lti.controllers.files import controller_to_dict

    return json.loads(json.dumps(controller_to_dict(_small() if ctrl is None else ctrl, **kw)))


def _write(tmp_path, content, name="ctrl.json"):
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content if isinstance(content, str) else json.dumps(content))
    return p


def _refused(tmp_path, content, match, **kw):
    """load_controller refuses the file: a ControllerFileError naming it, one line."""
    p = _write(tmp_path, content)
    with pytest.raises(ControllerFileError, match=match) as info:
        load_controller(p, **kw)
    assert str(info.value).startswith(f"{p}: ") and "\n" not in str(info.value)
    return info.value


@pytest.mark.parametrize("key", ["matrices", "x0", "plant", "recipe", "Ts", "measured"])
def test_a_missing_key_is_named_with_the_required_ones(tmp_path, key):
    doc = _doc()
    del doc[key]
    err = _refused(tmp_path, doc, rf"ctrl\.json: {key}: missing; required keys: format, ")
    assert err.key == key and "matrices, recipe, plant" in str(err)


def test_the_exact_and_mpc_schemas_name_their_own_keys(ctrl, lin, tmp_path):
    from crane_lti.controllers.exact import exact_output_controller
    from crane_lti.controllers.files import controller_to_dict
    from crane_lti.controllers.mpc import MPC

    exo = combine(bias(("Fw1", "Fw2", "M", "F"), drift=1e5), harmonics(drift=1e5))
    ex = json.loads(json.dumps(controller_to_dict(
        exact_output_controller(design_compensator(lin, exo)), plant=lin)))
    del ex["x_op"]
    _refused(tmp_path, ex, r"x_op: missing; required keys: .*regulated", plant=lin)
    mpc = MPC.from_dict(OLD_MPC_FILE["mpc"])
    doc = json.loads(json.dumps(controller_to_dict(mpc)))
    del doc["mpc"]["N"]
    _refused(tmp_path, doc, r"ctrl\.json: mpc\.N: missing")
    bare = dict(OLD_MPC_FILE["mpc"], K=[[1.0]])  # a bare MPC.to_dict() file
    _refused(tmp_path, bare, r"ctrl\.json: K: unknown key; accepted keys: type, version, Ts")
    doc = json.loads(json.dumps(OLD_MPC_FILE))
    doc["mpc"]["A"][1][2] = "0.1"
    _refused(tmp_path, doc, r"mpc\.A\[1\]\[2\]: must be a number, got '0\.1' \(a string\)")
    doc = json.loads(json.dumps(OLD_MPC_FILE))
    doc["mpc"]["Ts"] = 0.2
    _refused(tmp_path, doc, r"mpc\.Ts: differs from the file's Ts")
    doc = json.loads(json.dumps(OLD_MPC_FILE))
    doc["mpc"]["on_failure"] = "explode"
    _refused(tmp_path, doc, r"mpc\.on_failure: must be one of raise, fallback")


def test_deep_nesting_is_refused_before_parsing(tmp_path):
    for text in ("[" * 100_000 + "]" * 100_000, '{"a": ' * 100_000 + "1" + "}" * 100_000):
        _refused(tmp_path, text, "nested 100000 levels deep, more than the 64 levels")
    # brackets inside strings do not count
    doc = _doc(_small(recipe={"name": "[[[[" * 100 + "{{" * 100}))
    assert load_controller(_write(tmp_path, doc)).recipe["name"].startswith("[[[[")


def test_numbers_are_json_numbers_and_finite(tmp_path):
    doc = _doc()
    doc["matrices"]["A"]["data"] = [str(v) for v in doc["matrices"]["A"]["data"]]
    _refused(tmp_path, doc, r"ctrl\.json: matrices\.A\.data\[0\]: must be a number, got '0\.5'")
    doc = _doc()
    doc["Ts"] = True
    _refused(tmp_path, doc, r"Ts: must be a number, got true \(a boolean\)")
    doc = _doc()
    doc["y_op"] = [False]
    _refused(tmp_path, doc, r"y_op\[0\]: must be a number, got false")
    text = json.dumps(_doc()).replace('"x0": [0.0, 0.0]', '"x0": [0.0, 1e999]')
    _refused(tmp_path, text, r"x0\[1\]: must be finite, got inf")
    text = json.dumps(_doc()).replace('"x0": [0.0, 0.0]', '"x0": [NaN, 0.0]')
    _refused(tmp_path, text, re.escape("not a JSON controller file (NaN is not a JSON number"))
    text = json.dumps(_doc()).replace('"name": "by hand"', '"name": "by hand", "w": 1e999')
    _refused(tmp_path, text, r"recipe\.w: must be finite")
    doc = _doc()
    doc["matrices"]["A"]["shape"] = [2.0, 2]
    _refused(tmp_path, doc, r"matrices\.A\.shape\[0\]: must be an integer, got 2\.0")


def test_unknown_keys_and_extra_matrices_are_refused_with_the_accepted_list(tmp_path):
    doc = _doc()
    doc["gain"] = 3
    _refused(tmp_path, doc, r"ctrl\.json: gain: unknown key; accepted keys: format, version, "
             r"kind, Ts, measured, commands, state_names, y_op, u_op, x0, matrices, recipe, "
             r"plant$")
    doc = _doc()
    doc["matrices"]["K"] = doc["matrices"]["A"]
    _refused(tmp_path, doc, r"matrices\.K: unknown key; accepted keys: A, By, Bu, C, Dy, Du$")
    doc = _doc()
    doc["matrices"]["A"]["rows"] = 2
    _refused(tmp_path, doc, r"matrices\.A\.rows: unknown key; accepted keys: shape, data")
    text = json.dumps(_doc())[:-1] + ', "Ts": 0.2}'  # the same key twice
    _refused(tmp_path, text, "the key 'Ts' is given twice")


def test_shapes_must_agree(tmp_path):
    doc = _doc()
    doc["matrices"]["A"]["data"] = doc["matrices"]["A"]["data"][:3]
    _refused(tmp_path, doc, r"matrices\.A\.data: has 3 values; shape \[2, 2\] needs 4")
    doc = _doc()
    doc["matrices"]["By"] = {"shape": [3, 1], "data": [1.0, 0.5, 0.0]}
    _refused(tmp_path, doc, r"matrices\.By: must have shape \[2, 1\] \(states x measured\), "
             r"got \[3, 1\]")
    doc = _doc()
    doc["x0"] = [0.0]
    _refused(tmp_path, doc, r"x0: must have 2 entries, got 1")
    doc = _doc()
    doc["measured"] = ["th2", "th2"]
    _refused(tmp_path, doc, r"measured: names \['th2'\] appear more than once")


def test_the_plant_section_is_required_and_warns_when_null(tmp_path):
    doc = _doc()
    del doc["plant"]
    _refused(tmp_path, doc, r"plant: missing")
    lin = _lin()
    th2 = float(lin.model.outputs(lin.x0(), ["th2"])[0])
    c = LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 1)), C=np.zeros((1, 0)),
                         Dy=[[-1.5e7]], Ts=0.1, measured=("th2",), commands=("M",),
                         y_op=[th2], u_op=[lin.u0[lin.inputs.index("M")]])
    path = save_controller(c, tmp_path / "noplant.json")  # plant: null
    with pytest.warns(ControllerFileWarning, match=r"noplant\.json: plant: null"):
        back = load_controller(path, plant=lin)
    assert len(back.load_warnings) == 1 and "cannot be compared" in back.load_warnings[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_controller(path).load_warnings == ()  # no plant given: nothing to say
        described = save_controller(c, tmp_path / "plant.json", plant=lin)
        assert load_controller(described, plant=lin).load_warnings == ()
    doc = json.loads(described.read_text())
    doc["plant"]["q0"][0] = "0"
    _refused(tmp_path, doc, r"plant\.q0\[0\]: must be a number, got '0'")


def test_binary_pickle_and_huge_files_are_refused_by_name(tmp_path):
    import pickle

    _refused(tmp_path, pickle.dumps(_doc()),
             re.escape("not a JSON controller file (a Python pickle?"))
    _refused(tmp_path, bytes(range(256)), r"not a JSON controller file \(not UTF-8 text")
    _refused(tmp_path, "", "not a JSON controller file")
    _refused(tmp_path, "[1, 2]", "not a crane_lti controller file")
    from crane_lti.controllers.file_schema import MAX_BYTES

    big = tmp_path / "big.json"
    with big.open("wb") as fh:
        fh.truncate(MAX_BYTES + 1)  # sparse: no disk used
    with pytest.raises(ControllerFileError, match=f"{MAX_BYTES + 1} bytes, more than"):
        load_controller(big)
    with pytest.raises(ControllerFileError, match=r"missing\.json: cannot read the file"):
        load_controller(tmp_path / "missing.json")


def test_an_unstable_controller_warns_and_carries_the_warning(tmp_path):
    from crane_lti.errors import UnstableControllerWarning

    path = save_controller(_small(A=[[3.37, 0.0], [0.0, 0.2]]), tmp_path / "unstable.json")
    with pytest.warns(UnstableControllerWarning, match=r"unstable\.json: .*spectral radius "
                      r"3\.37 > 1"):
        back = load_controller(path)
    assert np.array_equal(back.A, [[3.37, 0.0], [0.0, 0.2]])  # loaded, not refused
    assert len(back.load_warnings) == 1 and "3.37" in back.load_warnings[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # stable, and an integrator's radius 1: no warning
        for A in ([[0.5, 0.1], [0.0, 0.8]], [[1.0, 0.1], [0.0, 1.0]]):
            p = save_controller(_small(A=A), tmp_path / "ok.json")
            assert load_controller(p).load_warnings == ()


@pytest.mark.parametrize("delay", [0, 1])
def test_the_exact_controllers_radius_is_its_estimators(lin, tmp_path, delay):
    from crane_lti.controllers.exact import exact_output_controller
    from crane_lti.controllers.file_schema import RADIUS_TOL, check_document, state_matrix
    from crane_lti.controllers.files import controller_to_dict

    exo = combine(bias(("Fw1", "Fw2", "M", "F"), drift=1e5), harmonics(drift=1e5))
    comp = design_compensator(lin, exo, delay=delay)
    ex = exact_output_controller(comp)
    doc = controller_to_dict(ex, plant=lin)
    assert doc["delay"] == delay
    # the model A has the exosystem's modes on the unit circle; the recursion is that of
    # the linear controller of the same design (with a delay: two modes at 1 + 1.6e-15,
    # which RADIUS_TOL does not call unstable)
    rec = state_matrix(doc, check_document(doc))
    np.testing.assert_allclose(rec, comp.controller.A, rtol=1e-9, atol=1e-12)
    assert np.abs(np.linalg.eigvals(rec)).max() <= 1.0 + RADIUS_TOL
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_controller(save_controller(ex, tmp_path / "ex.json", plant=lin),
                               plant=lin).load_warnings == ()


def test_controller_file_errors_pickle_with_their_key():
    import pickle

    err = ControllerFileError("c.json", "matrices.A", "must be a table")
    back = pickle.loads(pickle.dumps(err))
    assert (str(back), back.key, back.path) == ("c.json: matrices.A: must be a table",
                                                "matrices.A", "c.json")


def test_the_cli_reports_a_bad_controller_file_in_one_line(tmp_path):
    """Missing keys and deep nesting (once KeyError and RecursionError tracebacks)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "sc.toml").write_text('[controller]\nfile = "ctrl.json"\n')
    doc = _doc()
    del doc["matrices"]
    for content, message in ((doc, "ctrl.json: matrices: missing"),
                             ("[" * 100_000 + "]" * 100_000, "levels deep")):
        _write(tmp_path, content)
        r = subprocess.run([sys.executable, "-m", "crane_lti.cli", "validate",
                            str(tmp_path / "sc.toml"), "--out", str(tmp_path / "out"),
                            "--no-progress", "--no-figures"],
                           capture_output=True, text=True, timeout=300,
                           env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
        assert r.returncode == 1 and r.stdout == "", r.stderr
        assert r.stderr.strip().count("\n") == 0 and message in r.stderr, r.stderr
        assert r.stderr.startswith("crane-lti: error: ") and "Traceback" not in r.stderr
