"""Issue 16: bounds checked before work, the wall-time limit on every path, and the
sampled loop's checks of what its controller returns.

The wall clock is replaced by a fake one (``crane_lti.simulation.bounds.now``) that the
test (or its controller) advances, so the limits are checked without waiting and the
assertions are on the allocation refused or on the time checked, never on wall time.
"""

import dataclasses
import re
import tracemalloc
import warnings
from typing import ClassVar

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.cases.scenarios import seed_initial_state, seed_inputs
from crane_lti.errors import SimulationError, SlowControllerWarning
from crane_lti.models.waves import hull_wave_forces, jonswap_sea, report_wave_forces
from crane_lti.simulation import LoopSpec, Sensors, SimOptions, bounds
from crane_lti.simulation.bounds import (
    MAX_GRID_POINTS,
    MAX_LOOP_SAMPLES,
    NOISE_CHUNK,
    WallClock,
    loop_periods,
)
from crane_lti.simulation.inputs import InputGrid, Inputs
from crane_lti.simulation.sampled import wave_grid
from crane_lti.simulation.sampled.values import Noise

MEASURED = ("y1", "th1", "th2", "s")
DM = cl.DependentModel()


class FakeClock:
    """A wall clock that moves only when told (``advance``) or by ``step`` per call."""

    def __init__(self, step: float = 0.0) -> None:
        self.t, self.step, self.calls = 0.0, step, 0

    def __call__(self) -> float:
        self.calls += 1
        self.t += self.step
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


@pytest.fixture
def clock(monkeypatch):
    fake = FakeClock()
    monkeypatch.setattr(bounds, "now", fake)
    return fake


@pytest.fixture(scope="module")
def trim_u():
    tr = cl.trim(cl.CraneModel(), fixed={"th2": 0.3, "s": 22.0})
    return tr


class Hold:
    """A stateless controller holding ``u``; ``on_update(k)`` runs in every update."""

    measured = MEASURED
    commands = ("M", "F")
    state_names = ()

    def __init__(self, u, Ts=0.1, on_update=None, bad=None, state=None):
        self.u_op = np.asarray(u, dtype=float)
        self.Ts, self.on_update, self.bad, self._state = Ts, on_update, bad or {}, state
        self.k = -1

    def reset(self, context):
        self.k = -1

    def update(self, k, y, u_applied):
        self.k = k
        if self.on_update is not None:
            self.on_update(k)
        return self.bad.get(k, self.u_op.copy())

    @property
    def state(self):
        if self._state is not None and self.k >= 2:  # the state before update 3
            return self._state
        return np.zeros(len(self.state_names))


class CountingSensors(Sensors):
    """Sensors that note the shape of every draw (the noise is drawn through measure)."""

    draws: ClassVar[list] = []

    def measure(self, y_true, rng):
        CountingSensors.draws.append(np.shape(y_true))
        return super().measure(y_true, rng)


# ------------------------------------------------------------------- sensor noise
def test_noise_in_chunks_is_the_one_draw():
    """Chunk by chunk from the same generator: exactly the numbers of one draw."""
    sens = Sensors(MEASURED, sigma=[0.01, 3e-4, 1e-4, 1e-3], bias={"s": 0.2})
    n = 3 * NOISE_CHUNK + 17
    noise = Noise(sens, np.random.default_rng(2024), n)
    chunked = np.array([noise.at(k) for k in range(n)])
    one = sens.measure(np.zeros((n, 4)), np.random.default_rng(2024))
    assert np.array_equal(chunked, one)
    assert noise.rows_drawn == n


def test_run_draws_the_noise_in_chunks_with_the_same_numbers(trim_u):
    """6001 samples: two draws (4096 + 1905), the numbers of the one draw of before."""
    sigma = [0.01, 3e-4, 1e-4, 1e-3]
    sens = CountingSensors(MEASURED, sigma=sigma)
    CountingSensors.draws.clear()
    lin_x0 = cl.linearize(cl.CraneModel(), trim_u).x0()
    res = cl.simulate(DM, (0.0, 600.0), lin_x0, controller=Hold(trim_u.u[2:]),
                      loop=LoopSpec(sensors=sens, seed=2024))
    assert CountingSensors.draws == [(NOISE_CHUNK, 4), (6001 - NOISE_CHUNK, 4)]
    err = np.column_stack([res[f"{m}_meas"] - res[m] for m in MEASURED])
    ref = Sensors(MEASURED, sigma=sigma).measure(np.zeros((6001, 4)),
                                                 np.random.default_rng(2024))
    assert np.allclose(err, ref, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------- Ts = 1e-9
def test_ts_1e9_over_600_s_is_refused_before_allocating(trim_u):
    """6e11 samples: refused with the limit and the memory, nothing allocated."""
    ctrl = Hold(trim_u.u[2:], Ts=1e-9)
    x0 = cl.linearize(cl.CraneModel(), trim_u).x0()
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=re.escape(
                "the span (0, 600) s at Ts = 1e-09 s is 6e+11 samples, more than "
                f"MAX_LOOP_SAMPLES = {MAX_LOOP_SAMPLES}")) as info:
            cl.simulate(DM, (0.0, 600.0), x0, controller=ctrl)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "TiB at 948 B each" in str(info.value) and "\n" not in str(info.value)
    assert peak < 2_000_000, peak  # the refusal allocated nothing of the run


def test_ts_1e9_run_is_stopped_by_the_wall_time_with_bounded_noise(trim_u, clock):
    """1e6 + 1 samples of 1 ns with noise; every update 'takes' 0.25 s: the limit of
    1 s stops the run at the check of sample 5, and one chunk of noise was drawn (not
    the 1e6 samples up front that kept a 1 ns controller growing)."""
    sens = CountingSensors(MEASURED, sigma=[0.01, 3e-4, 1e-4, 1e-3])
    CountingSensors.draws.clear()
    ctrl = Hold(trim_u.u[2:], Ts=1e-9, on_update=lambda k: clock.advance(0.25))
    x0 = cl.linearize(cl.CraneModel(), trim_u).x0()
    with pytest.raises(SimulationError, match=re.escape(
            "the wall-time limit of 1 s was reached at t = 5e-09 s")) as info:
        cl.simulate(DM, (0.0, 1e-3), x0, controller=ctrl,
                    loop=LoopSpec(sensors=sens, seed=1),
                    options=SimOptions(max_wall_time_s=1.0))
    assert info.value.t_reached == pytest.approx(5e-9, rel=1e-12)
    part = info.value.partial
    assert part.signals["commands"].t.size == 5 and ctrl.k == 4
    assert CountingSensors.draws == [(NOISE_CHUNK, 4)]


# ------------------------------------------------------------------- wall time, every path
def test_compiled_open_loop_checks_the_clock_every_step_chunk(monkeypatch, clock):
    """A timed open-loop run in calls of at most STEP_CHUNK steps: the same steps as
    without the cap, the clock checked after every call."""
    import crane_lti.simulation.runs as runs

    x0 = seed_initial_state()
    te = np.arange(0.0, 61.0)
    opts = SimOptions(max_wall_time_s=1e6)
    monkeypatch.setattr(runs, "STEP_CHUNK", 10 ** 9)
    whole = cl.simulate(DM, (0.0, 60.0), x0, seed_inputs(), t_eval=te, options=opts)
    calls = clock.calls
    monkeypatch.setattr(runs, "STEP_CHUNK", 5)
    capped = cl.simulate(DM, (0.0, 60.0), x0, seed_inputs(), t_eval=te, options=opts)
    n = whole.stats.nsteps + whole.stats.n_rejected
    assert capped.stats.nsteps == whole.stats.nsteps and np.array_equal(capped.q, whole.q)
    assert clock.calls - calls >= n / 5 > calls  # a check per 5 steps (was: per chunk)
    # a clock moving 1 s per reading: the limit of 3.5 s stops the run at the 4th check
    clock.step = 1.0
    with pytest.raises(SimulationError, match="wall-time limit of 3.5 s") as info:
        cl.simulate(DM, (0.0, 60.0), x0, seed_inputs(), t_eval=te,
                    options=SimOptions(max_wall_time_s=3.5))
    st = info.value.partial.stats
    assert st.nsteps + st.n_rejected <= 4 * 5 and info.value.t_reached < 60.0


def test_sampled_period_checks_the_clock_inside(monkeypatch, clock, trim_u):
    """A period of Ts = 20 s in calls of at most STEP_CHUNK steps: the same run, and a
    clock passing its limit stops it inside the first period."""
    import crane_lti.simulation.sampled.steppers as steppers

    x0 = cl.linearize(cl.CraneModel(), trim_u).x0()
    waves = report_wave_forces(1e7)
    ctrl = Hold(trim_u.u[2:], Ts=20.0)
    opts = SimOptions(max_wall_time_s=1e6)
    te = np.linspace(0.0, 40.0, 41)
    kw = dict(controller=ctrl, t_eval=te, loop=LoopSpec(update_budget_s=np.inf))
    whole = cl.simulate(DM, (0.0, 40.0), x0, waves, options=opts, **kw)
    monkeypatch.setattr(steppers, "STEP_CHUNK", 7)
    capped = cl.simulate(DM, (0.0, 40.0), x0, waves, options=opts, **kw)
    assert whole.stats.nsteps > 10 * 7
    assert capped.stats.nsteps == whole.stats.nsteps and np.array_equal(capped.q, whole.q)
    clock.step = 1.0
    with pytest.raises(SimulationError, match="wall-time limit of 5 s") as info:
        cl.simulate(DM, (0.0, 40.0), x0, waves, options=SimOptions(max_wall_time_s=5.0), **kw)
    assert 0.0 < info.value.t_reached < 20.0
    assert info.value.partial.stats.nsteps <= 7 * 7


def test_input_grid_is_sampled_in_checked_blocks(monkeypatch, clock):
    """With a limit, a long grid is sampled in blocks (the same numbers) and a slow
    input stops before anything is integrated; without one, in one call."""
    import crane_lti.simulation.inputs as inputs

    inp = Inputs(lambda t: np.stack([np.sin(0.3 * t), np.cos(t), 0 * t, 0 * t], -1))
    one = InputGrid(inp, 0.0, 50.0, 1e-3)
    monkeypatch.setattr(inputs, "GRID_BLOCK", 4000)
    wall = WallClock(1e6)
    blocks = InputGrid(inp, 0.0, 50.0, 1e-3, wall)
    assert np.array_equal(blocks.U, one.U) and blocks.error == one.error
    assert wall.checks == 2 * 13  # 50001 grid points and 50000 midpoints, 4000 a block
    clock.step = 1.0
    with pytest.raises(SimulationError, match=re.escape(
            "the wall-time limit of 2.5 s was reached while sampling the inputs (up to "
            "t = 11.999 s); nothing was integrated")):
        cl.simulate(DM, (0.0, 50.0), seed_initial_state(), inp.fn,
                    options=SimOptions(max_wall_time_s=2.5, input_dt=1e-3))


def test_wave_grid_in_blocks_is_the_same_numbers(monkeypatch, clock):
    import crane_lti.simulation.sampled.waves as waves_mod

    wf = hull_wave_forces(jonswap_sea(2.0, 10.0, 3.3, seed=5, n_components=50))
    one = wave_grid(wf, 3.0, 63.0, 2e-3)
    monkeypatch.setattr(waves_mod, "GRID_BLOCK", 1024)
    wall = WallClock(1e6)
    blocks = wave_grid(wf, 3.0, 63.0, 2e-3, wall)
    assert np.array_equal(blocks.U, one.U) and blocks.error == one.error
    assert wall.checks == 30  # 30001 rows, 1024 a block


# ------------------------------------------------------------------- sizes before work
def test_a_huge_input_grid_is_refused_before_allocating():
    cl.simulate(DM, (0.0, 1.0), seed_initial_state(), seed_inputs())  # compiled, cached
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=re.escape(
                "the input grid of (0, 1e+06) s at input_dt = 0.002 s has 5e+08 points, "
                f"more than MAX_GRID_POINTS = {MAX_GRID_POINTS} (they would take 14.9 GiB "
                "at 32 B each; the limit 256 MiB)")):
            cl.simulate(DM, (0.0, 1e6), seed_initial_state(), seed_inputs())
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2_000_000, peak


def test_too_many_output_times_are_refused(monkeypatch):
    import crane_lti.simulation.options as options

    monkeypatch.setattr(options, "MAX_OUTPUT_TIMES", 100)
    with pytest.raises(ValueError, match=re.escape(
            "t_eval has 101 times, more than MAX_OUTPUT_TIMES = 100")):
        cl.simulate(DM, (0.0, 1.0), seed_initial_state(), t_eval=np.linspace(0, 1, 101))
    cl.simulate(DM, (0.0, 1.0), seed_initial_state(), t_eval=np.linspace(0, 1, 100))


def test_loop_periods():
    assert loop_periods(0.0, 600.0, 0.1) == 6000
    assert loop_periods(7.3, 7.3 + 1e5, 0.05) == 2_000_000
    for t1 in (2.05, 0.05, 0.1 * (1 + 1e-8)):
        with pytest.raises(ValueError, match="whole number of periods"):
            loop_periods(0.0, t1, 0.1)


# ------------------------------------------------------------------- what update returns
BAD = [
    ("booleans", [True, False], TypeError, "gave booleans [True, False], not numbers"),
    ("complex", np.array([3.3e7 + 1j, 1.3e7]), TypeError, "gave complex values"),
    ("string", ["3e7", 1.3e7], TypeError, "dtype <U32), not numbers"),
    ("none", None, TypeError, "gave None (dtype object), not numbers"),
    ("ragged", [[1.0, 2.0], [3.0]], TypeError, "not an array of numbers"),
    ("short", [3.3e7], ValueError, "(shape (1,)); expected 2 finite real numbers (M, F)"),
    ("nan", [np.nan, 1.3e7], ValueError, "expected 2 finite real numbers (M, F)"),
]


@pytest.mark.parametrize("case", BAD, ids=[b[0] for b in BAD])
def test_bad_commands_name_the_sample_and_the_controller(case, trim_u):
    _, value, err, text = case
    lin = cl.linearize(cl.CraneModel(), trim_u)
    ctrl = Hold(trim_u.u[2:], bad={3: value})
    with pytest.raises(err, match=re.escape(text)) as info:
        cl.simulate(lin.plant(), (0.0, 1.0), lin.x0(), controller=ctrl)
    assert str(info.value).startswith("Hold.update at sample k = 3 (t = 0.3 s) gave ")


def test_integer_commands_are_numbers(trim_u):
    lin = cl.linearize(cl.CraneModel(), trim_u)
    u = np.round(trim_u.u[2:]).astype(int)
    res = cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(), controller=Hold(u, bad={2: list(u)}))
    assert np.array_equal(res["M_cmd"], np.full(6, float(u[0])))


@pytest.mark.parametrize("state,err,text", [
    (np.zeros(1), ValueError, "has shape (1,); expected 2 real numbers (its state_names: "
                              "a, b)"),
    (np.array([1j, 0.0]), TypeError, "gave complex values"),
    (np.array([True, False]), TypeError, "gave booleans"),
])
def test_bad_controller_states_name_the_sample(state, err, text, trim_u):
    """A state of the wrong length was broadcast into the records; now an error."""
    lin = cl.linearize(cl.CraneModel(), trim_u)
    ctrl = Hold(trim_u.u[2:], state=state)
    ctrl.state_names = ("a", "b")
    with pytest.raises(err, match=re.escape(text)) as info:
        cl.simulate(lin.plant(), (0.0, 1.0), lin.x0(), controller=ctrl)
    assert str(info.value).startswith("Hold.state at sample k = 3 (t = 0.3 s) ")


# ------------------------------------------------------------------- update budget
def test_slow_update_warns_once_naming_the_sample(trim_u, clock):
    lin = cl.linearize(cl.CraneModel(), trim_u)

    def slow(k):
        clock.advance(10.0 if k in (2, 4) else 0.01)

    with pytest.warns(SlowControllerWarning, match=re.escape(
            "Hold.update at sample k = 2 (t = 0.2 s) took 10 s, more than "
            "LoopSpec(update_budget_s=1)")) as record:
        cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(), controller=Hold(trim_u.u[2:],
                                                                       on_update=slow))
    assert len([w for w in record if w.category is SlowControllerWarning]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", SlowControllerWarning)
        cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(),
                    controller=Hold(trim_u.u[2:], on_update=slow),
                    loop=LoopSpec(update_budget_s=np.inf))
        cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(),
                    controller=Hold(trim_u.u[2:], on_update=slow),
                    loop=LoopSpec(update_budget_s=20.0))
        # the first update (which may compile or cache) is not timed
        cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(), controller=Hold(
            trim_u.u[2:], on_update=lambda k: clock.advance(10.0 if k == 0 else 0.0)))
    with pytest.raises(ValueError, match="update_budget_s must be"):
        LoopSpec(update_budget_s=0.0)
    with pytest.raises(ValueError, match="update_budget_s apply to a sampled-data loop"):
        cl.simulate(lin.plant(), (0.0, 0.5), lin.x0(), loop=LoopSpec(update_budget_s=2.0))
    assert dataclasses.replace(LoopSpec(), update_budget_s=3).update_budget_s == 3.0


# ------------------------------------------------------------------- the docs
def _quoted(name: str, phrase: str) -> None:
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / name).read_text()
    assert re.sub(r"\s+", " ", phrase) in re.sub(r"\s+", " ", text), (name, phrase)


def test_docs_quote_the_bounds_and_their_messages(trim_u):
    from crane_lti.simulation.bounds import GRID_BLOCK, STEP_CHUNK
    from crane_lti.simulation.loop_spec import UPDATE_BUDGET_S
    from crane_lti.validation.specs import MAX_RUNS

    assert (MAX_LOOP_SAMPLES, bounds.MAX_OUTPUT_TIMES, MAX_GRID_POINTS) == (2e6, 1e7, 2 ** 23)
    assert (NOISE_CHUNK, GRID_BLOCK, STEP_CHUNK, MAX_RUNS) == (4096, 2 ** 18, 10_000, 100_000)
    assert UPDATE_BUDGET_S == 1.0
    _quoted("simulation.md", "each chunk in calls of at most `STEP_CHUNK` = 10000 steps")
    _quoted("simulation.md", "a grid of more than `GRID_BLOCK` = 2^18 points (524 s at 2 ms)")
    _quoted("simulation.md", "| `MAX_GRID_POINTS` | 2^23 = 8388608 |")
    _quoted("sampled_loop.md", "drawn `NOISE_CHUNK` = 4096 samples at a time")
    with pytest.raises(ValueError) as info:
        cl.simulate(DM, (0.0, 600.0), np.zeros(8), controller=Hold(trim_u.u[2:], Ts=1e-9))
    _quoted("sampled_loop.md", f"`ValueError: {info.value}`")
    with pytest.raises(ValueError) as info:
        cl.simulate(DM, (0.0, 1e6), seed_initial_state(), seed_inputs())
    _quoted("simulation.md", f"`ValueError: {info.value}`")
    with pytest.raises(ValueError) as info:
        cl.parse_scenario({"controller": {"recipe": "compensator"}, "duration": 1e12})
    _quoted("validation_engine.md", f"`{info.value}`")
    lin = cl.linearize(cl.CraneModel(), trim_u)
    with pytest.raises(TypeError) as info:
        cl.simulate(lin.plant(), (0.0, 1.0), lin.x0(),
                    controller=Hold(trim_u.u[2:], bad={3: [True, False]}))
    _quoted("sampled_loop.md", f"`TypeError: {info.value}`")
    with pytest.raises(ValueError) as info:
        cl.simulate(lin.plant(), (0.0, 2.05), lin.x0(), controller=Hold(trim_u.u[2:]))
    _quoted("sampled_loop.md", f"`ValueError: {info.value}`")
