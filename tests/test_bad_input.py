"""Bad and extreme input, class by class: a clear error, a warning, or a checked result.

``CASES`` is the single list of cases: ``test_case`` runs each one and checks its
behaviour, and ``test_docs_table_matches_the_cases`` checks that the table of
``docs/bad_input.md`` is exactly the one rendered from ``CASES``, so that the
documentation cannot drift. After changing ``CASES`` run
``python tests/test_bad_input.py`` to rewrite the table.
"""

from __future__ import annotations

import functools
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
from crane_lti.cli import main
from crane_lti.errors import (
    ControllerFileWarning,
    ConvergenceError,
    HullModelValidityError,
    HullModelValidityWarning,
    IncompleteSearchWarning,
    NotAnEquilibriumError,
    OperatingPointError,
    OperatingPointWarning,
    ScenarioError,
    SlowControllerWarning,
    UnstableControllerWarning,
)
from crane_lti.outputs import LOCK_NAME, OutputLock

DOC = Path(__file__).resolve().parents[1] / "docs" / "bad_input.md"
BEGIN, END = "<!-- cases: begin -->", "<!-- cases: end -->"
PRINTED = (-0.008309, -0.057657, -0.028829)  # the report's first Problem 2 equilibrium


@functools.cache
def p2_model() -> cl.CraneModel:
    return cl.CraneModel(lock_s=20.0)


@functools.cache
def p2_eqs():
    return cl.find_equilibria(p2_model())


@functools.cache
def p2_lin() -> cl.LinearModel:
    return cl.nearest(p2_eqs(), PRINTED).linear


@functools.cache
def heavy_load_eqs():
    p = cl.CraneParams()
    return cl.find_equilibria(cl.CraneModel(p.replace(mL=2 * p.mL), lock_s=p.s0))


def _check_p2_complete(eqs) -> None:
    assert len(eqs) == 8 and eqs.complete and eqs.new[-1] == 0
    q = np.array([e.q for e in eqs])
    d = np.abs(q[:, None, :] - q[None, :, :]).max(axis=-1) + np.eye(8)
    assert d.min() > 1e-3  # no duplicates


def _fe_tol_min():
    _check_p2_complete(cl.find_equilibria(p2_model(), tol=1e-10))


def _fe_n16():
    eqs = cl.find_equilibria(p2_model(), n_starts=16)
    _check_p2_complete(eqs)
    assert eqs.starts == (16, 16, 32) and eqs.distinct[0] == 5  # 16 starts alone: 5 of 8


def _fe_default_p2():
    eqs = p2_eqs()
    _check_p2_complete(eqs)
    assert eqs.starts == (512, 512)


def _fe_default_free():
    eqs = cl.find_equilibria(cl.CraneModel())
    assert len(eqs) == 8 and eqs.complete and eqs.starts == (512, 512)


def _nearest_warn():
    m = cl.match_equilibrium(heavy_load_eqs(), PRINTED, stable_only=True, on_far="warn")
    assert m.moved and m.equilibrium.stable
    assert m.deviation["th2"] == pytest.approx(-np.pi / 2 - PRINTED[2], abs=1e-6)
    assert m.distance == pytest.approx(0.246, abs=5e-4)


def _nearest_close():
    m = cl.match_equilibrium(p2_eqs(), PRINTED, stable_only=True)
    assert not m.moved and m.distance < 1e-6 and m.equilibrium is cl.nearest(p2_eqs(), PRINTED)


def _nearest_own_tol():
    m = cl.match_equilibrium(p2_eqs(), PRINTED, True, tol={"th2": 1e-6, "y1": 1e-6})
    assert not m.moved and m.tol["th2"] == 1e-6 and abs(m.deviation["th2"]) < 1e-6


def _no_stable():
    model = cl.CraneModel(cl.CraneParams(dw=0.0, dt=0.0, d=0.0), lock_s=20.0)
    cl.choose_operating_point(model, PRINTED)


def _peak_gain_unstable():
    peak, w = ct.peak_gain((np.array([[0.5, 1.0], [0.0, -1.0]]), np.eye(2), np.eye(2),
                            np.zeros((2, 2))))
    assert peak == np.inf and w == 0.0


def _hinf_fw1():
    ct.hinf_state_feedback(p2_lin(), inputs=("M", "Fw1"), disturbances=("Fw2",))


def _cli(*argv):
    def run():
        main(list(argv))
    return run


def _cli_out_file(tmp: Path):
    f = tmp / "results.txt"
    f.write_text("")
    main(["reproduce", "--out", str(f)])


def _cli_out_below_file(tmp: Path):
    f = tmp / "results.txt"
    f.write_text("")
    main(["reproduce", "--out", str(f / "sub")])


# ---- issue 16: outputs (the functions of the cases at the end of CASES)
SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "report_waves.toml"


def _out_locked(command: str):
    def run():
        with tempfile.TemporaryDirectory() as tmp, OutputLock(tmp, f"crane-lti {command}"):
            if command == "validate":
                main(["validate", str(SCENARIO), "--out", tmp, "--no-progress"])
            else:
                main(["reproduce", "--out", tmp, "--no-figures", "--control", "off"])
    return run


def _out_stale_lock():
    from crane_lti.validation import run as validation_run

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True, timeout=60)
    with tempfile.TemporaryDirectory() as tmp:
        lock = Path(tmp) / LOCK_NAME
        lock.write_text(json.dumps({"pid": int(dead.stdout), "host": socket.gethostname()}))
        owner = {}
        with mock.patch.object(validation_run, "_validate",
                               lambda *a: owner.update(json.loads(lock.read_text())) or {}):
            validation_run.validate(SCENARIO, tmp)
        assert owner["pid"] == os.getpid() and not lock.exists()


def _out_partial_reproduce():
    from crane_lti.report import run as report_run

    def stop(*args, **kwargs):
        raise ValueError("problem1 stopped by the case")

    with tempfile.TemporaryDirectory() as tmp, \
            mock.patch.object(report_run, "problem1_results", stop):
        try:
            main(["reproduce", "--out", tmp, "--no-figures", "--control", "off"])
        finally:
            res = json.loads((Path(tmp) / "results.json").read_text())
            assert not res["complete"] and res["missing"] == ["problem1", "problem2"]
            assert res["failed"]["error"] == "ValueError: problem1 stopped by the case"
            assert "missing: problem1" in (Path(tmp) / "report.md").read_text()


def _out_save_full_disk():
    import csv

    from crane_lti.cases.scenarios import seed_inputs

    res = cl.simulate(cl.DependentModel(), (0.0, 1.0), cl.seed_initial_state(), seed_inputs(),
                      t_eval=np.arange(0.0, 1.5, 0.5))

    def full(fh):
        fh.write("t,")
        raise OSError(28, "No space left on device")

    with tempfile.TemporaryDirectory() as tmp:
        path = res.save(Path(tmp) / "run.csv")
        old = path.read_bytes()
        with mock.patch.object(csv, "writer", full), \
                pytest.raises(OSError, match="No space left"):
            res.save(path)
        assert path.read_bytes() == old and os.listdir(tmp) == ["run.csv"]


def _out_control_level():
    from crane_lti.report.run import reproduce

    with tempfile.TemporaryDirectory() as tmp:
        try:
            reproduce(Path(tmp) / "out", control="fast")
        finally:
            assert not (Path(tmp) / "out").exists()  # refused before anything
# ---- issue 16: controller files (helpers of the cases at the end of CASES)
@functools.cache
def _cf_lin() -> cl.LinearModel:
    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": 0.3, "s": 22.0},
                                       u=[5e7, 5e7, 0, 0]))


def _cf_doc(A=((0.5, 0.1), (0.0, 0.8)), plant=None, described=False) -> dict:
    """The file of a small 2-state controller (th2 -> M) at the trim of ``plant``
    (described in the file with ``described``)."""
    y_op, u_op = [0.3], [3.2e7]
    if plant is not None:
        y_op = [float(plant.model.outputs(plant.x0(), ["th2"])[0])]
        u_op = [float(plant.u0[plant.inputs.index("M")])]
    c = ct.LinearController(A=np.array(A, dtype=float), By=[[1.0], [0.5]], C=[[-2.0, 1.0]],
                            Dy=[[-1.5e7]], Ts=0.1, measured=("th2",), commands=("M",),
                            y_op=y_op, u_op=u_op, recipe={"name": "by hand"})
    return json.loads(json.dumps(ct.controller_to_dict(c, plant=plant if described
                                                        else None)))


def _cf_file(make, plant=None):
    """A case: load_controller of ctrl.json as make(path) gives it (a dict, text or bytes;
    None: make wrote it), for ``plant()`` if given."""
    def run():
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "ctrl.json"
            content = make(path)
            if isinstance(content, dict):
                content = json.dumps(content)
            if isinstance(content, str):
                path.write_text(content)
            elif isinstance(content, bytes):
                path.write_bytes(content)
            return ct.load_controller(path, plant=None if plant is None else plant())
    return run


def _cf_edit(edit):
    """make(): the small controller's file after ``edit(doc)``."""
    def make(path):
        doc = _cf_doc()
        edit(doc)
        return doc
    return make


def _cf_text(old: str, new: str):
    """make(): the small controller's JSON text with ``old`` replaced by ``new``."""
    return lambda path: json.dumps(_cf_doc()).replace(old, new, 1)


def _cf_round_trip():
    lin = _cf_lin()
    doc = _cf_doc(plant=lin, described=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = _cf_file(lambda p: doc, _cf_lin)()
    assert back.load_warnings == () and np.array_equal(back.A, [[0.5, 0.1], [0.0, 0.8]])
    assert ct.controller_to_dict(back, plant=lin) == doc


def _cf_huge(path: Path) -> None:
    with path.open("wb") as fh:
        fh.truncate(64 * 2**20 + 1)  # sparse: no disk used


def _cf_cli():
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "sc.toml").write_text('[controller]\nfile = "ctrl.json"\n')
        doc = _cf_doc()
        doc.pop("matrices")
        (Path(tmp) / "ctrl.json").write_text(json.dumps(doc))
        main(["validate", str(Path(tmp) / "sc.toml"), "--out", str(Path(tmp) / "out"),
              "--no-progress", "--no-figures"])
# ---- issue 16: waves and parameters (helpers)
def _default_sea_quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("error", HullModelValidityWarning)
        wf = cl.hull_wave_forces(cl.jonswap_sea(2.0, 10.0, 3.3, seed=2024))
    assert round(100 * wf.sea.energy_share_above(), 1) == 11.2


def _scenario_validity_bad():
    from crane_lti.validation.scenario_file import parse_scenario

    parse_scenario({"controller": {"recipe": "compensator"}, "waves": {"validity": "loud"}})
# ---- issue 16 helpers: bounds and the sampled loop
@functools.cache
def loop_lin() -> cl.LinearModel:
    """The free-s crane trimmed at th2 = 0.3 rad, s = 22 m (a sampled loop's plant)."""
    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": 0.3, "s": 22.0}))


class _Hold:
    """A discrete controller holding the trim; ``bad`` replaces update's value at k = 3."""

    measured, commands, state_names = ("y1", "th1", "th2", "s"), ("M", "F"), ()

    def __init__(self, Ts=0.1, bad=None, state=None, on_update=None):
        self.u_op = np.asarray(loop_lin().u0[2:], dtype=float)
        self.Ts, self.bad, self._state, self.on_update, self.k = Ts, bad, state, on_update, -1

    def reset(self, context):
        self.k = -1

    def update(self, k, y, u_applied):
        self.k = k
        if self.on_update is not None:
            self.on_update(k)
        return self.bad if (k == 3 and self.bad is not None) else self.u_op.copy()

    @property
    def state(self):
        return self._state if (self._state is not None and self.k >= 2) else np.zeros(0)


def _delay_gain() -> ct.LinearController:
    """A zero static gain on the measured signals (a discrete controller of a loop)."""
    return ct.LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 4)), C=np.zeros((2, 0)),
                               Dy=np.zeros((2, 4)), Ts=0.1, measured=("y1", "th1", "th2", "s"),
                               commands=("M", "F"), y_op=np.zeros(4), u_op=np.zeros(2))


class _FakeClock:
    """The wall clock, moved only by the controller of the case (no waiting)."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _loop(t1=1.0, **kw):
    lin = loop_lin()
    return cl.simulate(lin.plant(), (0.0, t1), lin.x0(), controller=_Hold(**kw))


def _scenario(**keys):
    return cl.parse_scenario({"controller": {"recipe": "compensator"}, **keys})


def _replace(obj, **changes):
    from dataclasses import replace

    return replace(obj, **changes)


def _cli_runs():
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        main(["validate", str(Path(__file__).parents[1] / "scenarios" / "report_waves.toml"),
              "--out", str(Path(tmp) / "out"), "--runs", "1000000000"])


def _wall_1ns():
    """Ts = 1e-9 over 1 ms (1e6 samples) with noise, each update 'taking' 0.25 s on a fake
    clock: max_wall_time_s = 1 stops it at sample 5; one chunk of noise was drawn."""
    from unittest import mock

    from crane_lti.errors import SimulationError
    from crane_lti.simulation import LoopSpec, SimOptions, bounds, compensation_sensors

    clock = _FakeClock()
    ctrl = _Hold(Ts=1e-9, on_update=lambda k: setattr(clock, "t", clock.t + 0.25))
    lin = loop_lin()
    with mock.patch.object(bounds, "now", clock), pytest.raises(SimulationError) as info:
        cl.simulate(cl.DependentModel(), (0.0, 1e-3), lin.x0(), controller=ctrl,
                    loop=LoopSpec(sensors=compensation_sensors(), seed=1),
                    options=SimOptions(max_wall_time_s=1.0))
    assert "wall-time limit of 1 s was reached at t = 5e-09 s" in str(info.value)
    assert ctrl.k == 4 and info.value.partial.signals["measured"].t.size == 5


def _slow_update():
    from unittest import mock

    from crane_lti.simulation import bounds

    clock = _FakeClock()
    with mock.patch.object(bounds, "now", clock):
        _loop(on_update=lambda k: setattr(clock, "t", clock.t + (10.0 if k == 2 else 0.0)))



@dataclass(frozen=True)
class Case:
    """One bad input: where, what, the expected behaviour and a fragment of its message."""

    id: str
    where: str
    input: str
    behaviour: str  # "error <Exception>", "warning <Warning>" or "result"
    message: str  # fragment of the error or warning message, or what the result holds
    run: Callable


C = Case
CASES: tuple[Case, ...] = (
    # --- multistart equilibria: counts, tolerances, bounds, completeness
    C("fe_tol_zero", "find_equilibria", "tol=0 (was: 463 duplicates of 8)", "error ValueError",
      "tol must be >= 1e-10 and <= 0.001, got 0",
      lambda: cl.find_equilibria(p2_model(), tol=0)),
    C("fe_tol_ten", "find_equilibria", "tol=10 (was: all merged into 1)", "error ValueError",
      "tol must be >= 1e-10 and <= 0.001, got 10",
      lambda: cl.find_equilibria(p2_model(), tol=10)),
    C("fe_tol_min", "find_equilibria", "tol=1e-10 (finest accepted)", "result",
      "the 8 equilibria, no duplicates", _fe_tol_min),
    C("fe_n16", "find_equilibria", "n_starts=16 (was: 5 of 8, no warning)", "result",
      "all 8: batches of 16, 16, 32 starts, the last finds nothing new", _fe_n16),
    C("fe_n16_capped", "find_equilibria", "n_starts=16, max_starts=16", "warning "
      "IncompleteSearchWarning", "may be incomplete: batches of [16] starts found [5] distinct",
      lambda: cl.find_equilibria(p2_model(), n_starts=16, max_starts=16)),
    C("fe_default_p2", "find_equilibria", "defaults, Problem 2 model", "result",
      "8 equilibria, complete (512 + 512 starts)", _fe_default_p2),
    C("fe_default_free", "find_equilibria", "defaults, free-s model", "result",
      "8 equilibria, complete (512 + 512 starts)", _fe_default_free),
    C("fe_n_huge", "find_equilibria", "n_starts=10**12 (was: MemoryError)", "error ValueError",
      "n_starts must be >= 2 and <= 65536",
      lambda: cl.find_equilibria(p2_model(), n_starts=10**12)),
    C("fe_n_float", "find_equilibria", "n_starts=16.5", "error TypeError",
      "n_starts must be an integer", lambda: cl.find_equilibria(p2_model(), n_starts=16.5)),
    C("fe_max_below", "find_equilibria", "max_starts=8 < n_starts", "error ValueError",
      "max_starts must be >= 512", lambda: cl.find_equilibria(p2_model(), max_starts=8)),
    C("fe_seed", "find_equilibria", "seed=-1", "error ValueError", "seed must be >= 0",
      lambda: cl.find_equilibria(p2_model(), seed=-1)),
    C("fe_bounds_nan", "find_equilibria", "bounds={'th2': (nan, 1)}", "error ValueError",
      "bounds['th2'] lo must be finite",
      lambda: cl.find_equilibria(p2_model(), bounds={"th2": (np.nan, 1.0)})),
    C("fe_bounds_s", "find_equilibria", "bounds={'s': (-5, 10)} (rod through the joint)",
      "error ValueError", "bounds['s'] lo must be >= 0",
      lambda: cl.find_equilibria(cl.CraneModel(), bounds={"s": (-5.0, 10.0)})),
    C("solve_rtol", "solve_equilibrium", "rtol=0", "error ValueError", "rtol must be > 0",
      lambda: cl.solve_equilibrium(p2_model(), PRINTED, rtol=0.0)),
    # --- choosing an equilibrium for a target pose
    C("nearest_far", "nearest", "mL doubled, stable_only, printed pose (was: 1.54 rad off, "
      "silently)", "error OperatingPointError", "th2 -1.542 (tol 0.628)",
      lambda: cl.nearest(heavy_load_eqs(), PRINTED, stable_only=True)),
    C("nearest_warn", "match_equilibrium", "the same, on_far='warn'",
      "warning OperatingPointWarning", "off the target's branch", _nearest_warn),
    C("nearest_close", "match_equilibrium", "printed pose, defaults", "result",
      "scaled distance < 1e-6, not moved", _nearest_close),
    C("nearest_own_tol", "match_equilibrium", "printed pose, tol={'th2': 1e-6, 'y1': 1e-6}",
      "result", "within the tolerances given (the printed digits)", _nearest_own_tol),
    C("nearest_tight_tol", "nearest", "printed pose, tol={'th2': 1e-8}",
      "error OperatingPointError", "th2 +4.249e-07 (tol 1e-08)",
      lambda: cl.nearest(p2_eqs(), PRINTED, tol={"th2": 1e-8})),
    C("nearest_unstable_branch", "nearest", "stable_only, target th2 = pi/2 (an unstable "
      "equilibrium there)", "error OperatingPointError", "an unstable equilibrium lies nearer",
      lambda: cl.nearest(p2_eqs(), {"th2": np.pi / 2}, stable_only=True)),
    C("nearest_tol_neg", "nearest", "tol={'th2': -1}", "error ValueError",
      "tol['th2'] must be > 0", lambda: cl.nearest(p2_eqs(), PRINTED, tol={"th2": -1.0})),
    C("nearest_tol_name", "nearest", "tol={'s': 1} on the s-locked model", "error ValueError",
      "unknown coordinate name(s) ['s']",
      lambda: cl.nearest(p2_eqs(), PRINTED, tol={"s": 1.0})),
    C("nearest_on_far", "nearest", "on_far='loud'", "error ValueError",
      "on_far must be one of", lambda: cl.nearest(p2_eqs(), PRINTED, on_far="loud")),
    C("nearest_nan", "nearest", "q={'th2': nan}", "error ValueError",
      "q['th2'] must be finite", lambda: cl.nearest(p2_eqs(), {"th2": np.nan})),
    C("cop_no_stable", "choose_operating_point", "no dampers: no stable equilibrium",
      "error OperatingPointError", "no stable equilibrium among the 8 found", _no_stable),
    # --- equilibrium test of the linearization
    C("lin_rtol_huge", "linearize", "rtol=1e6 at a point with residual 6.9e8 N (was: "
      "accepted)", "error ValueError", "rtol must be > 0 and <= 0.01, got 1000000.0",
      lambda: cl.linearize(p2_model(), [0.0, 0.0, 0.3], rtol=1e6)),
    C("lin_rtol_max", "linearize", "rtol=1e-2 at that point", "error NotAnEquilibriumError",
      "is not an equilibrium", lambda: cl.linearize(p2_model(), [0.0, 0.0, 0.3], rtol=1e-2)),
    C("lin_rtol_neg", "linearize", "rtol=-1e-8 (was: 'not an equilibrium')",
      "error ValueError", "rtol must be > 0",
      lambda: cl.linearize(p2_model(), p2_eqs()[0], rtol=-1e-8)),
    C("lin_affine", "linearize", "affine=1", "error TypeError", "affine must be True or False",
      lambda: cl.linearize(p2_model(), p2_eqs()[0], affine=1)),
    # --- physical validity
    C("lock_neg", "CraneModel", "lock_s=-30", "error ValueError", "lock_s must be >= 0",
      lambda: cl.CraneModel(lock_s=-30.0)),
    C("param_bool", "CraneParams", "m1=True (was: a 1 kg boat)", "error TypeError",
      "CraneParams.m1 must be a real number, got True", lambda: cl.CraneParams(m1=True)),
    C("param_str", "CraneParams", "kw='3e7'", "error TypeError",
      "CraneParams.kw must be a real number", lambda: cl.CraneParams(kw="3e7")),
    C("param_neg", "CraneParams", "s0=-1", "error ValueError", "CraneParams.s0 must be >= 0",
      lambda: cl.CraneParams(s0=-1.0)),
    C("trim_s_neg", "trim", "fixed={'th2': 0.3, 's': -5}", "error ValueError",
      "fixed['s'] must be >= 0",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3, "s": -5.0})),
    C("trim_guess_s", "trim", "guess={'s': -1}", "error ValueError", "guess['s'] must be >= 0",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3}, free_inputs="M",
                      guess={"s": -1.0})),
    C("trim_tol", "trim", "tol=0.5", "error ValueError", "tol must be > 0 and <= 0.01",
      lambda: cl.trim(cl.CraneModel(), fixed={"th2": 0.3, "s": 22.0}, tol=0.5)),
    C("calib_s", "calibrate_kw", "s=-1 on the free-s model", "error ValueError",
      "s must be >= 0", lambda: cl.calibrate_kw(cl.CraneModel(), s=-1.0)),
    C("peak_unstable", "peak_gain", "unstable A (was: a finite 'norm')", "result",
      "(inf, |imag| of the rightmost eigenvalue)", _peak_gain_unstable),
    C("peak_points", "peak_gain", "n_points=10**9", "error ValueError",
      "n_points must be >= 2 and <= 100000",
      lambda: ct.peak_gain(p2_lin().ss(), n_points=10**9)),
    C("hamiltonian_gamma", "hamiltonian_bound", "gamma=0", "error ValueError",
      "gamma must be > 0", lambda: ct.lmi.hamiltonian_bound(np.eye(1), np.eye(1), np.eye(1),
                                                            0.0)),
    C("lqr_fw1", "lqr", "inputs='Fw1'", "error ValueError",
      "inputs: ['Fw1'] are wave forces (disturbances), not actuators",
      lambda: ct.lqr(p2_lin(), inputs="Fw1")),
    C("place_fw2", "place_poles", "inputs=('M', 'Fw2')", "error ValueError",
      "inputs: ['Fw2'] are wave forces",
      lambda: ct.place_poles(p2_lin(), -np.arange(1.0, 7.0), inputs=("M", "Fw2"))),
    C("decay_fw1", "lmi_decay", "inputs='Fw1'", "error ValueError",
      "inputs: ['Fw1'] are wave forces", lambda: ct.lmi_decay(p2_lin(), 0.1, inputs="Fw1")),
    C("hinf_fw1", "hinf_state_feedback", "inputs=('M', 'Fw1')", "error ValueError",
      "inputs: ['Fw1'] are wave forces", _hinf_fw1),
    C("lqg_fw2", "lqg", "inputs='Fw2'", "error ValueError", "inputs: ['Fw2'] are wave forces",
      lambda: ct.lqg(p2_lin(), outputs=("y1", "th1", "th2"), inputs="Fw2")),
    # --- tolerances, counts and thresholds of the analyses and designs
    C("decay_margin", "lmi_decay", "margin=-1", "error ValueError", "margin must be > 0",
      lambda: ct.lmi_decay(p2_lin(), 0.1, margin=-1.0)),
    C("decay_alpha", "lmi_decay", "alpha=True", "error TypeError",
      "alpha must be a real number", lambda: ct.lmi_decay(p2_lin(), True)),
    C("place_flag", "place_poles", "allow_unstable='yes'", "error TypeError",
      "allow_unstable must be True or False",
      lambda: ct.place_poles(p2_lin(), -np.arange(1.0, 7.0), allow_unstable="yes")),
    C("kalman_rank", "kalman", "rank_tol=-1", "error ValueError", "rank_tol must be > 0",
      lambda: ct.kalman(p2_lin(), outputs=("y1", "th1", "th2"), rank_tol=-1.0)),
    C("luenberger_rank", "luenberger", "rank_tol=2", "error ValueError",
      "rank_tol must be > 0 and <= 0.01",
      lambda: ct.luenberger(p2_lin(), ("y1", "th1", "th2"), -np.arange(1.0, 7.0),
                            rank_tol=2.0)),
    C("eig_tol", "eigen_analysis", "tol=-1", "error ValueError", "tol must be >= 0",
      lambda: cl.eigen_analysis(p2_lin(), tol=-1.0)),
    C("table_digits", "EigenAnalysis.table", "digits=-1", "error ValueError",
      "digits must be >= 0 and <= 17", lambda: cl.eigen_analysis(p2_lin()).table(digits=-1)),
    C("asym_rtol", "asymptotes", "rtol=1", "error ValueError", "rtol must be > 0 and <= 0.01",
      lambda: cl.asymptotes(p2_lin(), rtol=1.0)),
    C("frf_size", "frf", "2e6 frequencies", "error ValueError", "at most 1000000",
      lambda: cl.frf(p2_lin(), w=np.linspace(0.1, 1.0, 2_000_000))),
    C("slopes_span", "FrequencyResponse.fitted_slopes", "span_decades=0", "error ValueError",
      "span_decades must be > 0",
      lambda: cl.frf(p2_lin(), w=np.logspace(-2, 1, 50)).fitted_slopes(0.0)),
    C("sens_step", "frequency_sensitivities", "rel_step=0.5", "error ValueError",
      "rel_step must be > 0 and < 0.01",
      lambda: cl.frequency_sensitivities(p2_model(), p2_eqs()[0], rel_step=0.5)),
    C("dof_samples", "degrees_of_freedom", "n_samples=10**9", "error ValueError",
      "n_samples must be >= 1 and <= 10000",
      lambda: cl.degrees_of_freedom(n_samples=10**9)),
    C("dof_seed", "degrees_of_freedom", "seed=-1", "error ValueError", "seed must be >= 0",
      lambda: cl.degrees_of_freedom(seed=-1)),
    C("actuation_samples", "actuation_analysis", "n_samples=2.5", "error TypeError",
      "n_samples must be an integer", lambda: cl.actuation_analysis(n_samples=2.5)),
    C("wave_rtol", "reconstruct_wave_forces", "rtol=1", "error ValueError",
      "rtol must be > 0 and <= 0.01",
      lambda: cl.reconstruct_wave_forces(p2_model(), cl.measured_motion_2_3(),
                                         np.linspace(0, 1, 3), [0.0], rtol=1.0)),
    C("wave_step", "reconstruct_wave_forces", "max_step=0", "error ValueError",
      "max_step must be > 0",
      lambda: cl.reconstruct_wave_forces(p2_model(), cl.measured_motion_2_3(),
                                         np.linspace(0, 1, 3), [0.0], max_step=0.0)),
    C("wave_dt", "problem2_3_results", "dt=1e-9 (3e11 samples)", "error ValueError",
      "dt must be >= 3e-05", lambda: cl.problem2_3_results(dt=1e-9)),
    C("spline_k", "motion_from_samples", "k=True", "error TypeError", "k must be an integer",
      lambda: cl.motion_from_samples(np.linspace(0, 1, 10), np.zeros(10), np.zeros(10),
                                     k=True)),
    # --- command line (errors: one line on stderr, exit status 1)
    C("cli_set_twice", "crane-lti", "--set kw=1e7 --set kw=2e7 (was: the last one won)",
      "error SystemExit", "--set kw given more than once",
      _cli("equilibria", "--set", "kw=1e7", "--set", "kw=2e7")),
    C("cli_set_bad", "crane-lti", "--set m1=-3", "error SystemExit",
      "crane-lti: error: --set: CraneParams.m1 must be > 0", _cli("equilibria", "--set",
                                                                  "m1=-3")),
    C("cli_set_text", "crane-lti", "--set m1=heavy", "error SystemExit",
      "--set m1: 'heavy' is not a number", _cli("equilibria", "--set", "m1=heavy")),
    C("cli_option", "crane-lti", "an unknown command", "error SystemExit",
      "crane-lti: error: argument command: invalid choice", _cli("bogus")),
    C("cli_out_file", "crane-lti reproduce", "--out names a file (was: traceback after all "
      "the computing)", "error SystemExit", "exists and is not a folder", _cli_out_file),
    C("cli_out_below_file", "crane-lti reproduce", "--out below a file", "error SystemExit",
      "cannot create the folder", _cli_out_below_file),
    C("cli_debug", "crane-lti", "--debug --set m1=-3", "error _CliError",
      "CraneParams.m1 must be > 0", _cli("--debug", "equilibria", "--set", "m1=-3")),
    # ---- issue 16: outputs
    C("out_locked_validate", "crane-lti validate", "--out DIR in use by another run (was: "
      "both exit 0, one result set lost)", "error SystemExit",
      "is in use by crane-lti validate (pid", _out_locked("validate")),
    C("out_locked_reproduce", "crane-lti reproduce", "--out DIR in use by another run",
      "error SystemExit", "is in use by crane-lti reproduce (pid", _out_locked("reproduce")),
    C("out_stale_lock", "validate", "the lock file of a run whose process is gone", "result",
      "taken over (our pid), released at the end", _out_stale_lock),
    C("out_partial_reproduce", "crane-lti reproduce", "a section raises: results.json and "
      "report.md keep the finished ones, say complete false, missing and failed (was: "
      "neither written)", "error SystemExit", "crane-lti: error: problem1 stopped by the case",
      _out_partial_reproduce),
    C("out_save_full_disk", "SimulationResult.save", "the disk fills during the write (was: "
      "a truncated file)", "result", "the previous file unchanged, no temporary file left",
      _out_save_full_disk),
    C("out_control_level", "reproduce", "control='fast' (was: refused after Problems 1 and 2)",
      "error ValueError", "control must be 'off' or one of 'quick', 'full', got 'fast'",
      _out_control_level),
    # ---- issue 16: controller files (every error names the file and the dotted key)
    C("cf_round_trip", "load_controller", "a file of save_controller", "result",
      "loads unchanged (rewritten identical), no warning", _cf_round_trip),
    C("cf_missing_key", "load_controller", "no `matrices` (was: KeyError traceback)",
      "error ControllerFileError", "ctrl.json: matrices: missing; required keys: format, "
      "version, kind, Ts", _cf_file(_cf_edit(lambda d: d.pop("matrices")))),
    C("cf_deep", "load_controller", "JSON nested 100000 deep (was: RecursionError "
      "traceback)", "error ControllerFileError", "ctrl.json: nested 100000 levels deep, "
      "more than the 64 levels", _cf_file(lambda p: "[" * 100_000 + "]" * 100_000)),
    C("cf_string_number", "load_controller", "matrix entries as strings `[\"0.5\", ...]` "
      "(was: loaded as numbers)", "error ControllerFileError",
      "matrices.A.data[0]: must be a number, got '0.5' (a string)",
      _cf_file(_cf_edit(lambda d: d["matrices"]["A"].update(
          data=[str(v) for v in d["matrices"]["A"]["data"]])))),
    C("cf_bool_number", "load_controller", "`\"Ts\": true`", "error ControllerFileError",
      "Ts: must be a number, got true (a boolean)",
      _cf_file(_cf_edit(lambda d: d.update(Ts=True)))),
    C("cf_inf", "load_controller", "an entry `1e999` (inf)", "error ControllerFileError",
      "x0[1]: must be finite, got inf",
      _cf_file(_cf_text('"x0": [0.0, 0.0]', '"x0": [0.0, 1e999]'))),
    C("cf_nan", "load_controller", "an entry `NaN` (not JSON)", "error ControllerFileError",
      "not a JSON controller file (NaN is not a JSON number",
      _cf_file(_cf_text('"x0": [0.0, 0.0]', '"x0": [NaN, 0.0]'))),
    C("cf_unknown_key", "load_controller", "an unknown top-level key (was: ignored)",
      "error ControllerFileError", "gain: unknown key; accepted keys: format, version, kind, "
      "Ts, measured, commands, state_names, y_op, u_op, x0, matrices, recipe, plant",
      _cf_file(_cf_edit(lambda d: d.update(gain=3.0)))),
    C("cf_extra_matrix", "load_controller", "an extra matrix `K` (was: ignored)",
      "error ControllerFileError", "matrices.K: unknown key; accepted keys: A, By, Bu, C, "
      "Dy, Du", _cf_file(_cf_edit(lambda d: d["matrices"].update(K=d["matrices"]["A"])))),
    C("cf_shape", "load_controller", "`By` with 3 rows for 2 states",
      "error ControllerFileError", "matrices.By: must have shape [2, 1] (states x measured), "
      "got [3, 1]", _cf_file(_cf_edit(lambda d: d["matrices"].update(
          By={"shape": [3, 1], "data": [1.0, 0.5, 0.0]})))),
    C("cf_twice", "load_controller", "`Ts` given twice (was: the second won)",
      "error ControllerFileError", "the key 'Ts' is given twice in one table",
      _cf_file(lambda p: json.dumps(_cf_doc())[:-1] + ', "Ts": 0.2}')),
    C("cf_no_plant", "load_controller", "no `plant` section (was: the states check skipped "
      "silently)", "error ControllerFileError", "ctrl.json: plant: missing; required keys",
      _cf_file(_cf_edit(lambda d: d.pop("plant")))),
    C("cf_plant_null", "load_controller", "`\"plant\": null` (saved without plant=), loaded "
      "with plant=", "warning ControllerFileWarning", "plant: null (saved without plant=): "
      "the plant's states and operating coordinates cannot be compared",
      _cf_file(lambda p: _cf_doc(plant=_cf_lin()), _cf_lin)),
    C("cf_pickle", "load_controller", "a pickle file (was: 'utf-8' codec can't decode, no "
      "path)", "error ControllerFileError", "ctrl.json: not a JSON controller file (a Python "
      "pickle?", _cf_file(lambda p: b"\x80\x04\x95" + bytes(16))),
    C("cf_binary", "load_controller", "a binary file", "error ControllerFileError",
      "ctrl.json: not a JSON controller file (not UTF-8 text: byte 0x89 at offset 0",
      _cf_file(lambda p: b"\x89PNG\r\n\x1a\n" + bytes(8))),
    C("cf_huge", "load_controller", "64 MiB + 1 byte", "error ControllerFileError",
      "67108865 bytes, more than the 67108864 bytes (64 MiB)",
      _cf_file(_cf_huge)),
    C("cf_unstable", "load_controller", "spectral radius 3.37 (was: loaded without a word)",
      "warning UnstableControllerWarning", "spectral radius 3.37 > 1",
      _cf_file(lambda p: _cf_doc(A=((3.37, 0.0), (0.0, 0.2))))),
    C("cf_cli", "crane-lti validate", "a scenario whose controller.file has no `matrices`",
      "error SystemExit", "ctrl.json: matrices: missing; required keys", _cf_cli),
    # ---- issue 16: waves and parameters
    C("waves_far", "hull_wave_forces", "jonswap_sea(2, 10, omega_range=(100, 1000)) (was: "
      "-62.9 dB and 'stable 100 %' in a scenario, quietly)", "warning HullModelValidityWarning",
      "100.0 % of the sea's elevation energy lies above 1 rad/s (its components span 101.4 "
      "to 998.6 rad/s)",
      lambda: cl.hull_wave_forces(cl.jonswap_sea(2.0, 10.0, seed=0,
                                                 omega_range=(100.0, 1000.0)))),
    C("waves_short_tp", "hull_wave_forces", "jonswap_sea(2, 0.05) (was: 7.7e9 N forces at up "
      "to 1004 rad/s, quietly)", "warning HullModelValidityWarning",
      "span 64.33 to 1004 rad/s), outside the two-point hull model",
      lambda: cl.hull_wave_forces(cl.jonswap_sea(2.0, 0.05, seed=0))),
    C("waves_regular_fast", "hull_wave_forces", "regular_sea(1, 2): one 2 rad/s wave",
      "warning HullModelValidityWarning", "its one frequency is 2 rad/s",
      lambda: cl.hull_wave_forces(cl.regular_sea(1.0, 2.0))),
    C("waves_default_quiet", "hull_wave_forces", "jonswap_sea(2, 10, 3.3), the default sea",
      "result", "no warning: 11.2 % of m0 above 1 rad/s (seed 2024; the spectrum 11.6 %)",
      _default_sea_quiet),
    C("waves_validity_error", "hull_wave_forces", "jonswap_sea(2, 7.5), validity='error'",
      "error HullModelValidityError", "30.2 % of the sea's elevation energy lies above 1 rad/s",
      lambda: cl.hull_wave_forces(cl.jonswap_sea(2.0, 7.5, seed=1), validity="error")),
    C("waves_validity_bad", "hull_wave_forces", "validity='loud'", "error ValueError",
      "validity must be one of warn, error, ignore; got 'loud'",
      lambda: cl.hull_wave_forces(cl.regular_sea(1.0, 0.5), validity="loud")),
    C("scenario_validity_bad", "parse_scenario", "waves.validity = 'loud'",
      "error ScenarioError", "scenario key 'waves.validity': must be one of warn, error, "
      "ignore", _scenario_validity_bad),
    C("param_meaningless", "CraneParams", "mL=1e308 (was: inf weights, nan downstream)",
      "error ValueError", "CraneParams.mL = 1e+308 kg is physically meaningless: accepted "
      "[0, 1e+12] kg", lambda: cl.CraneParams(mL=1e308)),
    C("param_kw_tiny", "CraneParams", "kw=1e-9", "error ValueError",
      "CraneParams.kw = 1e-09 N/m is physically meaningless: accepted [1e-06, 1e+14] N/m",
      lambda: cl.CraneParams(kw=1e-9)),
    C("cli_set_meaningless", "crane-lti reproduce", "--set mL=1e308 (was: a scipy "
      "RuntimeWarning, then 'no positive kw floats the boat ... kw=nan')", "error SystemExit",
      "crane-lti: error: --set: CraneParams.mL = 1e+308 kg is physically meaningless",
      _cli("reproduce", "--out", os.devnull, "--set", "mL=1e308")),
    # ---- issue 16: bounds and the sampled loop
    C("runs_file", "parse_scenario", "runs = 10**9", "error ValueError",
      "'runs': runs must be >= 1 and <= 100000", lambda: _scenario(runs=10**9)),
    C("runs_cli", "crane-lti validate", "--runs 1000000000 (was: accepted)", "error SystemExit",
      "--runs: must be <= 100000 (MAX_RUNS, as a scenario file's runs)", _cli_runs),
    C("runs_replace", "Scenario", "replace(scenario, runs=10**9), as validate(runs=...)",
      "error ValueError", "runs must be >= 1 and <= 100000",
      lambda: _replace(_scenario(), runs=10**9)),
    C("duration_huge", "parse_scenario", "duration = 1e12 (was: 'Unable to allocate 72.8 TiB')",
      "error ValueError", "duration = 1e+12 s at Ts = 0.1 s is 1e+13 samples, more than "
      "MAX_LOOP_SAMPLES = 2000000 (about 1 kB each", lambda: _scenario(duration=1e12)),
    C("duration_periods", "parse_scenario", "duration = 2.05 at Ts = 0.1", "error ValueError",
      "duration = 2.05 s is 20.5 sample periods of controller.Ts = 0.1 s",
      lambda: _scenario(duration=2.05)),
    C("span_samples", "simulate", "Ts = 1e-9 over (0, 600) (was: 8 GB and growing)",
      "error ValueError", "the span (0, 600) s at Ts = 1e-09 s is 6e+11 samples, more than "
      "MAX_LOOP_SAMPLES = 2000000", lambda: _loop(600.0, Ts=1e-9)),
    C("span_wall_1ns", "simulate", "Ts = 1e-9 over (0, 1e-3), max_wall_time_s=1, a fake clock",
      "result", "stopped at sample 5 (the clock checked at every sample); one chunk of noise "
      "(4096 samples) drawn, not 1e6", _wall_1ns),
    C("span_periods", "simulate", "(0, 2.05) at Ts = 0.1 (was: stopped at 2.0, silently)",
      "error ValueError", "t_span = (0, 2.05) s is 20.5 sample periods of Ts = 0.1 s",
      lambda: _loop(2.05)),
    C("span_short", "simulate", "(0, 0.05) at Ts = 0.1 (was: one sample at t = 0)",
      "error ValueError", "t_span = (0, 0.05) s is 0.5 sample periods of Ts = 0.1 s",
      lambda: _loop(0.05)),
    C("grid_points", "simulate", "open loop over (0, 1e6) s (a 5e8-point input grid)",
      "error ValueError", "has 5e+08 points, more than MAX_GRID_POINTS = 8388608 (they would "
      "take 14.9 GiB", lambda: cl.simulate(cl.DependentModel(), (0.0, 1e6),
                                            cl.seed_initial_state(), cl.seed_inputs())),
    C("t_eval_size", "simulate", "t_eval of 10**7 + 1 times", "error ValueError",
      "t_eval has 1e+07 times, more than MAX_OUTPUT_TIMES = 10000000",
      lambda: cl.simulate(cl.DependentModel(), (0.0, 1.0), cl.seed_initial_state(),
                          t_eval=np.linspace(0.0, 1.0, 10**7 + 1))),
    C("cmd_bool", "simulate", "update returns [True, False] (was: M = 1 N m, F = 0)",
      "error TypeError", "_Hold.update at sample k = 3 (t = 0.3 s) gave booleans [True, False]",
      lambda: _loop(bad=[True, False])),
    C("cmd_complex", "simulate", "update returns complex values (was: a ComplexWarning)",
      "error TypeError", "_Hold.update at sample k = 3 (t = 0.3 s) gave complex values",
      lambda: _loop(bad=np.array([3.3e7 + 1e3j, 1.3e7]))),
    C("cmd_string", "simulate", "update returns ['3e7', 1.3e7] (was: 'could not convert "
      "string to float')", "error TypeError", "_Hold.update at sample k = 3 (t = 0.3 s) gave "
      "['3e7', 13000000.0] (dtype <U32), not numbers", lambda: _loop(bad=["3e7", 1.3e7])),
    C("cmd_length", "simulate", "update returns 1 value for M, F", "error ValueError",
      "(shape (1,)); expected 2 finite real numbers (M, F)", lambda: _loop(bad=[3.3e7])),
    C("state_length", "simulate", "state of length 1, no state_names (was: broadcast into "
      "the records)", "error ValueError", "_Hold.state at sample k = 3 (t = 0.3 s) has shape "
      "(1,); expected 0 real numbers", lambda: _loop(state=np.zeros(1))),
    C("slow_update", "simulate", "an update taking 10 s (a fake clock; was: unbounded, "
      "silently)", "warning SlowControllerWarning", "_Hold.update at sample k = 2 (t = 0.2 s) "
      "took 10 s, more than LoopSpec(update_budget_s=1)", _slow_update),
    C("update_budget", "LoopSpec", "update_budget_s=0", "error ValueError",
      "update_budget_s must be", lambda: cl.LoopSpec(update_budget_s=0.0)),
    # ---- loop delays: a loop 0 to MAX_LOOP_DELAY = 5 samples, a design model 0 to 2
    C("loop_delay", "LoopSpec", "delay=6 (more than MAX_LOOP_DELAY = 5)", "error ValueError",
      "delay must be >= 0 and <= 5, got 6", lambda: cl.LoopSpec(delay=6)),
    C("loop_delay_linearized", "feedback_loop", "delay=6 (more than MAX_LOOP_DELAY = 5)",
      "error ValueError", "delay must be >= 0 and <= 5, got 6",
      lambda: ct.feedback_loop(loop_lin(), _delay_gain(), delay=6)),
    C("design_delay", "sample_plant", "delay=3 (more than MAX_DESIGN_DELAY = 2)",
      "error ValueError", "delay must be >= 0 and <= 2, got 3",
      lambda: ct.sample_plant(loop_lin(), 0.1, delay=3)),
    C("design_delay_compensator", "design_compensator", "delay=3 (more than "
      "MAX_DESIGN_DELAY = 2)", "error ValueError", "delay must be >= 0 and <= 2, got 3",
      lambda: ct.design_compensator(loop_lin(), ct.bias(("Fw1", "Fw2"), drift=1e5), delay=3)),
    # ---- issue 18: the uncertainty set
    C("uncertainty_key", "Uncertainty", "an unknown key (not a CraneParams field, lag, "
      "delay, Hs, Tp, gamma, heading)", "error TypeError", "unknown uncertainty key 'mX'",
      lambda: cl.Uncertainty(mX=(0.0, 0.1))),
    C("uncertainty_relative", "Uncertainty", "k1=(-1.5, 0.1): a parameter below zero",
      "error ValueError", "k1 is a relative range [low, high] with low > -1",
      lambda: cl.Uncertainty(k1=(-1.5, 0.1))),
    C("uncertainty_order", "Uncertainty", "lag=(0.1, 0.0)", "error ValueError",
      "lag must be [low, high] with low <= high", lambda: cl.Uncertainty(lag=(0.1, 0.0))),
    C("uncertainty_delay", "Uncertainty", "delay=(0, 9): more than MAX_LOOP_DELAY",
      "error ValueError", "delay must lie in [0, 5]", lambda: cl.Uncertainty(delay=(0, 9))),
    C("uncertainty_heading", "Uncertainty", "heading=() (no value to draw)", "error ValueError",
      "heading must be a non-empty list", lambda: cl.Uncertainty(heading=())),
    C("uncertainty_seed", "Uncertainty.draw", "seed=-1", "error ValueError",
      "seed must be >= 0", lambda: cl.Uncertainty.default().draw(-1)),
    C("mpc_delay", "MPCSettings", "delay=3 (more than MAX_DESIGN_DELAY = 2)", "error ValueError",
      "delay must be >= 0 and <= 2, got 3", lambda: ct.MPCSettings(delay=3)),
    # ---- issue 16: monte carlo
    C("mc_run_raises", "run_monte_carlo", "run 3 of 6 raises (was: every finished run lost)",
      "result", "run 3 recorded (index, seed, error), the 5 others kept, RunFailureWarning",
      lambda: (lambda res: np.testing.assert_equal(
          ([(f.run, f.seed, f.kind) for f in res.failures], [r["run"] for r in res.runs]),
          ([(3, cl.spawn_seeds(16, 6)[3], "error")], [0, 1, 2, 4, 5])))(_bounded_mc(
              {cl.spawn_seeds(16, 6)[3]: "raise"}, 6, 16, workers=2))),
    C("mc_worker_dies", "run_monte_carlo", "run 3's worker exits (was: BrokenProcessPool, no "
      "run named)", "result", "run 3 'crashed' (WorkerDiedError, exit code), others kept",
      lambda: np.testing.assert_equal([(f.run, f.kind, f.error_type) for f in _bounded_mc(
          {cl.spawn_seeds(16, 6)[3]: "exit"}, 6, 16, workers=2).failures],
          [(3, "crashed", "WorkerDiedError")])),
    C("mc_run_hangs", "run_monte_carlo", "run 3 hangs, run_timeout_s=2 (was: all hung)",
      "result", "run 3 'timed_out', its worker killed, others kept",
      lambda: np.testing.assert_equal([(f.run, f.kind) for f in _bounded_mc(
          {cl.spawn_seeds(16, 6)[3]: "hang"}, 6, 16, workers=2, run_timeout_s=2.0).failures],
          [(3, "timed_out")])),
    C("mc_all_fail", "run_monte_carlo", "every run raises", "result",
      "MonteCarloError: no run finished: 2 of 2 runs failed: run 0 (seed ...)",
      lambda: pytest.raises(cl.MonteCarloError, cl.run_monte_carlo, cl.fault_run,
                            dict.fromkeys(cl.spawn_seeds(1, 2), "raise"), 2, 1, workers=1,
                            progress=False).match(r"^no run finished: 2 of 2 runs failed: "
                                                  r"run 0 \(seed \d+\): error: ")),
    C("mc_run_timeout", "run_monte_carlo", "run_timeout_s=0", "error ValueError",
      "run_timeout_s must be > 0",
      lambda: cl.run_monte_carlo(cl.fault_run, {}, 2, 1, run_timeout_s=0.0)),
    C("mc_journal_folder", "run_monte_carlo", "journal= a folder", "error ValueError",
      "is a folder, not a file",
      lambda: cl.run_monte_carlo(cl.fault_run, {}, 2, 1, journal=DOC.parent)),
    C("mc_agg_text", "MonteCarloResult.aggregate", "a column holds a string in run 1 (was: "
      "column silently dropped)", "result", "kept, n=1, non_numeric=[1]",
      lambda: np.testing.assert_equal(cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11, "x": "a"})).aggregate()["x"],
          {"n": 1, "mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0, "non_numeric": [1]})),
    C("mc_agg_missing", "MonteCarloResult.aggregate", "a column missing in run 1 (was: "
      "column silently dropped)", "result", "kept, n=1, missing=[1]",
      lambda: np.testing.assert_equal(cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11})).aggregate()["x"],
          {"n": 1, "mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0, "missing": [1]})),
    C("mc_agg_nonfinite", "MonteCarloResult.aggregate", "NaN in run 1, inf in run 2 (was: "
      "null in results.json, no flag)", "result", "left out and named: nan=[1], inf=[2]",
      lambda: np.testing.assert_equal(
          [cl.MonteCarloResult(0, (10, 11, 12), tuple(
              {"run": i, "seed": 10 + i, "x": v} for i, v in enumerate((1.0, np.nan, np.inf)))
          ).aggregate()["x"][k] for k in ("n", "nan", "inf")], [1, [1], [2]])),
    C("mc_agg_strict", "MonteCarloResult.aggregate", "strict=True, a string in run 1",
      "error ValueError", "column 'x' is non-numeric in run 1 (seed 11): 'a'",
      lambda: cl.MonteCarloResult(0, (10, 11), (
          {"run": 0, "seed": 10, "x": 1.0}, {"run": 1, "seed": 11, "x": "a"})).aggregate(
          strict=True)),
    C("mc_dask_unreachable", "open_executor", "a dask address where nothing listens (was: "
      "a wait, then an error without the address)", "result",
      "ConnectionError: cannot connect to the dask scheduler at 'tcp://127.0.0.1:1': nothing "
      "answers there",
      lambda: pytest.raises(ConnectionError, cl.open_executor(
          "dask", address="tcp://127.0.0.1:1", connect_timeout_s=2.0).__enter__).match(
          "dask scheduler at 'tcp://127.0.0.1:1': nothing answers there")),
    C("mc_connect_timeout", "open_executor", "connect_timeout_s=0", "error ValueError",
      "connect_timeout_s must be > 0",
      lambda: cl.open_executor("dask", connect_timeout_s=0.0).__enter__()),
    C("mc_pool_workers", "WorkerPool", "workers=0", "error ValueError",
      "workers must be >= 1", lambda: cl.WorkerPool(0)),
)


def _bounded_mc(faults: dict, *args, **kwargs):
    """Issue 16: ``run_monte_carlo(fault_run, faults, ...)`` warning RunFailureWarning, in
    a daemon thread joined within 120 s (a bug fails the case instead of hanging)."""
    import threading

    box: dict = {}

    def target():
        try:
            box["res"] = pytest.warns(cl.RunFailureWarning, cl.run_monte_carlo, cl.fault_run,
                                      faults, *args, progress=False, **kwargs)
        except BaseException as exc:  # noqa: B036 - raised below
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(120.0)
    assert not t.is_alive(), "the Monte Carlo did not end within 120 s"
    if "error" in box:
        raise box["error"]
    return box["res"]

EXCEPTIONS = {
    cls.__name__: cls for cls in (
        ValueError, TypeError, SystemExit, ConvergenceError, NotAnEquilibriumError,
        OperatingPointError, ct.ControllerFileError,
    )
}
WARNINGS = {cls.__name__: cls for cls in (IncompleteSearchWarning, OperatingPointWarning,
                                          ControllerFileWarning, UnstableControllerWarning)}
# ---- issue 16: waves and parameters
EXCEPTIONS.update({cls.__name__: cls for cls in (HullModelValidityError, ScenarioError)})
WARNINGS[HullModelValidityWarning.__name__] = HullModelValidityWarning
WARNINGS[SlowControllerWarning.__name__] = SlowControllerWarning


def _call(case: Case, tmp_path: Path):
    if case.run in (_cli_out_file, _cli_out_below_file):
        return case.run(tmp_path)
    return case.run()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_case(case: Case, tmp_path: Path):
    kind, _, name = case.behaviour.partition(" ")
    if kind == "error":
        if name == "_CliError":
            with pytest.raises(Exception, match=re.escape(case.message)) as info:
                _call(case, tmp_path)
            assert type(info.value).__name__ == "_CliError"
            return
        with pytest.raises(EXCEPTIONS[name], match=re.escape(case.message)) as info:
            _call(case, tmp_path)
        assert "\n" not in str(info.value), "an error message is one line"
        if name == "SystemExit":
            assert str(info.value.code).startswith("crane-lti")
    elif kind == "warning":
        with pytest.warns(WARNINGS[name], match=re.escape(case.message)):
            _call(case, tmp_path)
    else:
        assert kind == "result" and not name
        with warnings.catch_warnings():
            warnings.simplefilter("error", IncompleteSearchWarning)
            _call(case, tmp_path)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="permissions do not bind root")
def test_cli_unwritable_out_folder(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(SystemExit, match="not writable|cannot create"):
            main(["reproduce", "--out", str(locked)])
    finally:
        locked.chmod(0o700)


def test_cli_errors_exit_with_status_one(tmp_path):
    """As a process: one line on stderr and status 1, before any computing."""
    import subprocess

    f = tmp_path / "file"
    f.write_text("")
    r = subprocess.run([sys.executable, "-m", "crane_lti.cli", "reproduce", "--out", str(f)],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "exists and is not a folder" in r.stderr


def render_table() -> str:
    """The Markdown table of ``CASES`` (the body of docs/bad_input.md between markers)."""

    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    rows = ["| case | function | input | behaviour | message (fragment) or result |",
            "|---|---|---|---|---|"]
    for c in CASES:
        rows.append(f"| `{c.id}` | `{c.where}` | {cell(c.input)} | {cell(c.behaviour)} | "
                    f"{cell(c.message)} |")
    return "\n".join(rows)


def _doc_table(text: str) -> str:
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[start:stop].strip()


def test_docs_table_matches_the_cases():
    assert _doc_table(DOC.read_text()) == render_table(), (
        "docs/bad_input.md is out of date: run python tests/test_bad_input.py")


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


if __name__ == "__main__":
    text = DOC.read_text()
    start, stop = text.index(BEGIN) + len(BEGIN), text.index(END)
    DOC.write_text(text[:start] + "\n" + render_table() + "\n" + text[stop:])
    print(f"wrote {DOC}")
