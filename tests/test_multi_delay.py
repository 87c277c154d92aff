"""Loop delays of more than one sample: the sampled loop (0..5), the linearized loop
(0..5), linear_loop (0..5) and the design model (0..2)."""

import copy

import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers import (
    MAX_DESIGN_DELAY,
    MAX_LOOP_DELAY,
    bias,
    combine,
    delay_state_names,
    delayed_signal,
    design_compensator,
    dlqr,
    exact_output_controller,
    feedback_loop,
    harmonics,
    load_controller,
    sample_plant,
    save_controller,
    state_group,
)
from crane_lti.controllers.compensator import linear_loop
from crane_lti.controllers.protocol import LinearController
from crane_lti.simulation import Actuators, LoopSpec

TS = 0.1
STATES = ("y1", "th1", "th2", "s", "y1_dot", "th1_dot", "th2_dot", "s_dot")
MEASURED = ("y1", "th1", "th2", "s")
FORCE = {"Fw1": 2e6, "Fw2": -1e6}  # constant wave-force deviations [N]


@pytest.fixture(scope="module")
def lin():
    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": 0.3, "s": 22.0}))


def _exo():
    return combine(bias(("Fw1", "Fw2"), drift=1e5), harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5))


@pytest.fixture(scope="module")
def comp2(lin):
    return design_compensator(lin, _exo(), delay=2)


@pytest.fixture(scope="module")
def gain(lin):
    """A discrete LQR state feedback (no delay in its design) as a LinearController."""
    K = np.asarray(dlqr(lin, ("M", "F"), Ts=TS).K)
    return K, LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 8)), C=np.zeros((2, 0)),
                               Dy=-K, Ts=TS, measured=STATES, commands=("M", "F"),
                               y_op=lin.x0(), u_op=lin.u0[2:])


class _Sequence:
    """A known command sequence: from sample k on, the given command (M, F)."""

    measured, commands, state_names = MEASURED, ("M", "F"), ()

    def __init__(self, steps, u_op):
        self.steps = {k: np.asarray(v, dtype=float) for k, v in steps.items()}
        self.u_op, self.Ts = np.asarray(u_op, dtype=float), TS

    def reset(self, context):
        self.context, self.seen = context, []
        self.u = np.asarray(context.u_initial, dtype=float).copy()

    def update(self, k, y, u_applied):
        self.seen.append(np.array(u_applied, dtype=float))
        self.u = self.steps.get(k, self.u)
        return self.u.copy()

    @property
    def state(self):
        return np.zeros(0)


def _sequence_run(lin, delay, actuators=None):
    ctrl = _Sequence({1: [4e7, 1.4e7], 3: [3.5e7, 1.35e7], 6: [3.2e7, 1.2e7]}, lin.u0[2:])
    res = cl.simulate(lin.plant(), (0.0, 1.5), lin.x0(), controller=ctrl,
                      loop=LoopSpec(delay=delay, u_initial=[3.3e7, 1.31e7],
                                    actuators=actuators))
    return res, ctrl


# ------------------------------------------------------------------------ sampled loop
@pytest.mark.parametrize("delay", [0, 1, 2, 3, MAX_LOOP_DELAY])
def test_sampled_hold_is_the_applied_command_shifted(lin, delay):
    """Delay d: the command limited at t_k is held over [t_{k+d}, t_{k+d+1}), u_initial
    before; the controller sees what was held over the previous sample (bit for bit)."""
    res, ctrl = _sequence_run(lin, delay)
    app = np.column_stack([res["M_applied"], res["F_applied"]])
    held = res.u[:, 2:]
    assert res.t.size == app.shape[0] == 16
    assert np.all(held[:delay] == [3.3e7, 1.31e7])
    assert np.array_equal(held[delay:], app[:app.shape[0] - delay])
    assert np.all(ctrl.seen[0] == [3.3e7, 1.31e7])
    assert np.array_equal(np.array(ctrl.seen[1:]), held[:-1])
    assert ctrl.context.delay == delay


def test_sampled_rate_limit_acts_on_the_computed_commands(lin):
    """The actuator limits act on the commands as computed (before the delay): the
    applied sequence does not depend on the delay, the held one is shifted."""
    act = Actuators(("M", "F"), rate_limits=(2e7, 5e6))
    ref, _ = _sequence_run(lin, 0, act)
    assert ref["M_rate_limited"].any()
    for d in (2, 3):
        res, _ = _sequence_run(lin, d, act)
        assert np.array_equal(res["M_applied"], ref["M_applied"])
        assert np.array_equal(res.u[d:, 2:], ref.u[:-d, 2:])


def test_loop_spec_delay_range():
    assert LoopSpec(delay=MAX_LOOP_DELAY).delay == 5
    with pytest.raises(ValueError, match=r"delay must be >= 0 and <= 5, got 6"):
        LoopSpec(delay=6)
    with pytest.raises(ValueError, match=r"delay must be >= 0 and <= 5, got -1"):
        LoopSpec(delay=-1)


# ------------------------------------------------------------------------ linearized loop
def _scalar_loop(delay, a=0.9, b=0.5, k=0.6):
    P = control.ss([[a]], [[0.0, b]], [[1.0]], [[0.0, 0.0]], TS, inputs=["w", "u"],
                   outputs=["x"], states=["x"], name="p")
    K = control.ss([], [], [], [[-k]], TS, inputs=["x"], outputs=["u"])
    return feedback_loop(P, K, delay=delay)


@pytest.mark.parametrize("delay", range(MAX_LOOP_DELAY + 1))
def test_scalar_characteristic_polynomial(delay):
    """x+ = a x + b u, u = -k x computed d samples before it acts: the closed-loop
    characteristic polynomial is z^d (z - a) + b k."""
    a, b, k = 0.9, 0.5, 0.6
    A = np.asarray(_scalar_loop(delay, a, b, k).closed_loop(balanced=False).A)
    assert A.shape == (delay + 1, delay + 1)
    expected = np.polyadd(np.r_[1.0, -a, np.zeros(delay)], [b * k])
    assert np.allclose(np.poly(A), expected, rtol=0, atol=1e-12)


def test_delay_state_names():
    assert delay_state_names(("M", "F"), 0) == []
    assert delay_state_names(("M", "F"), 1) == ["M_delayed", "F_delayed"]
    assert delay_state_names(("M",), 3) == ["M_delayed", "M_delayed2", "M_delayed3"]
    ctrl = _scalar_loop(3).controller
    assert list(ctrl.state_labels) == ["u_delayed", "u_delayed2", "u_delayed3"]
    for name in ("M_delayed", "M_delayed2", "controller_F_delayed5", "M_prev", "F_prev2",
                 "M_prev2_hat", "M_applied_prev"):
        assert state_group(name) == ("actuator", None), name


def _by_hand(lin, K, delay):
    """[x; p_1 .. p_d]: x+ = Ad x + Bd p_d, p_1+ = -K x, p_j+ = p_(j-1) (numpy)."""
    d = control.sample_system(lin.ss(), TS, method="zoh")
    Ad, Bu = np.asarray(d.A), np.asarray(d.B)[:, 2:]
    n, m = 8, 2
    N = n + delay * m
    A = np.zeros((N, N))
    A[:n, :n] = Ad
    if delay == 0:
        A[:n, :n] -= Bu @ K
        return A
    A[:n, N - m:] = Bu
    A[n:n + m, :n] = -K
    for j in range(1, delay):
        A[n + j * m:n + (j + 1) * m, n + (j - 1) * m:n + j * m] = np.eye(m)
    return A


@pytest.mark.parametrize("delay", range(MAX_LOOP_DELAY + 1))
def test_crane_loop_equals_shift_registers_by_hand(lin, gain, delay):
    """The crane with an LQR gain and d samples of delay: the loop's poles are those of
    the plant augmented by hand with d shift registers."""
    K, ctrl = gain
    loop = feedback_loop(lin, ctrl, delay=delay)
    A = np.asarray(loop.closed_loop(balanced=False).A)
    ref = _by_hand(lin, K, delay)
    ev, ev_ref = np.linalg.eigvals(A), np.linalg.eigvals(ref)
    assert ev.size == ev_ref.size
    assert np.max(np.abs(ev)) == pytest.approx(np.max(np.abs(ev_ref)), rel=1e-9)
    # every pole has a partner (sets of eigenvalues, to 1e-7)
    assert np.max(np.min(np.abs(ev[:, None] - ev_ref[None, :]), axis=1)) < 1e-7
    assert list(loop.controller.state_labels) == delay_state_names(("M", "F"), delay)


# ------------------------------------------------------------------------ design model
def test_sample_plant_delay_states(lin):
    """delay=2: states M_prev, F_prev (u[k-1]), M_prev2, F_prev2 (u[k-2]); the plant is
    driven by the oldest; delay=1 is the one-sample model as it was."""
    d0, d1, d2 = (sample_plant(lin, TS, delay=d) for d in (0, 1, 2))
    assert d2.states[8:] == ("M_prev", "F_prev", "M_prev2", "F_prev2") and d2.delay == 2
    # delay 1 by the old construction: [[A, B_u], [0, 0]], the command into u_prev
    A1 = np.zeros((10, 10))
    A1[:8, :8], A1[:8, 8:] = d0.A, d0.B[:, 2:]
    B1 = np.zeros((10, 4))
    B1[:8, :2] = d0.B[:, :2]
    B1[8:, 2:] = np.eye(2)
    assert np.array_equal(d1.A, A1) and np.array_equal(d1.B, B1)
    # delay 2: a unit command at k = 0 reaches the plant over [t_2, t_3)
    x = np.zeros(12)
    u = np.zeros(4)
    u[2] = 1.0
    x = d2.A @ x + d2.B @ u
    assert np.array_equal(x[8:], [1, 0, 0, 0])
    x = d2.A @ x
    assert np.array_equal(x[8:], [0, 0, 1, 0]) and not x[:8].any()
    x = d2.A @ x
    assert np.allclose(x[:8], d0.B[:, 2], rtol=0, atol=0)
    assert delayed_signal("M_prev2") == "M" and delayed_signal("F_prev") == "F"
    assert delayed_signal("th2") == "th2" and delayed_signal("M_prev1") == "M_prev1"
    assert np.allclose(d2.operating_outputs(["M_prev2", "F_prev"]), lin.u0[[2, 3]])
    assert np.array_equal(d2.C(["F_prev2"])[0], np.eye(12)[11])


def test_design_delay_range(lin):
    assert MAX_DESIGN_DELAY == 2
    with pytest.raises(ValueError, match=r"delay must be >= 0 and <= 2, got 3"):
        sample_plant(lin, TS, delay=3)
    with pytest.raises(ValueError, match=r"delay must be >= 0 and <= 2, got 3"):
        design_compensator(lin, _exo(), delay=3)


def _separated_poles(comp):
    """Regulator poles of the design model and estimator poles (separation principle)."""
    p = comp.plant
    reg = np.linalg.eigvals(p.A - p.B[:, p.input_columns(comp.inputs)] @ comp.regulator.K)
    e = comp.estimator_matrices()
    est = np.linalg.eigvals(e["A"] @ (np.eye(e["A"].shape[0]) - e["L"] @ e["C"]))
    return np.concatenate([reg, est])


@pytest.mark.parametrize("delay", [1, 2])
def test_compensator_loop_is_its_design(lin, comp2, delay):
    """The design with delay d in the loop with delay d: stable, and its poles are the
    design model's regulator and estimator poles (the model's delay states and the
    loop's are the same chain)."""
    comp = comp2 if delay == 2 else design_compensator(lin, _exo(), delay=1)
    loop = feedback_loop(lin, comp.controller, delay=delay)
    ev = np.linalg.eigvals(np.asarray(loop.closed_loop(balanced=False).A))
    assert np.abs(ev).max() < 1
    ref = _separated_poles(comp)
    assert ev.size == ref.size
    # the delay chains are nilpotent (poles at 0 of multiplicity 2): sqrt(eps) sensitive
    assert np.max(np.min(np.abs(ev[:, None] - ref[None, :]), axis=1)) < 1e-5
    assert np.max(np.min(np.abs(ref[:, None] - ev[None, :]), axis=1)) < 1e-5
    if delay == 2:
        assert comp.model.states[-4:] == ("M_prev", "F_prev", "M_prev2", "F_prev2")
        assert loop.controller.nstates == comp.model.n + 4  # estimator + loop's chain


def _simulate_loop(loop, n, force):
    """The linearized closed loop (SI states) under constant disturbance deviations."""
    sys = loop.closed_loop(balanced=False)
    A, B, C = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    w = np.zeros(B.shape[1])
    w[[list(sys.input_labels).index(k) for k in force]] = list(force.values())
    x, out = np.zeros(A.shape[0]), []
    for _ in range(n):
        out.append(C @ x)
        x = A @ x + B @ w
    return np.array(out), list(sys.output_labels)


@pytest.mark.parametrize("delay", [2, 3])
def test_linear_loop_agrees_with_the_linearized_loop(lin, comp2, delay):
    """linear_loop with delay d == the recursion of feedback_loop(..., delay=d)."""
    n = 60
    ll = linear_loop(lin, copy.deepcopy(comp2.controller), (n - 1) * TS,
                     lambda t: {k: lin.u0[i] + v for i, (k, v) in enumerate(FORCE.items())},
                     delay=delay)
    out, names = _simulate_loop(feedback_loop(lin, comp2.controller, delay=delay), n, FORCE)
    z = out[:, [names.index("xP"), names.index("yP")]]
    du = out[:, [names.index("M"), names.index("F")]]
    assert np.max(np.abs(ll.z - z)) < 1e-9 * np.abs(z).max()
    assert np.max(np.abs(ll.u - lin.u0[2:] - du)) < 1e-9 * np.abs(du).max()
    assert np.all(ll.u[:delay] == lin.u0[2:])


def test_exact_controller_two_sample_design(lin, comp2):
    """The exact-output controller of a delay-2 design: with the linear output map it is
    the linear controller; with the exact kinematics and dynamics it holds the load on
    the nonlinear crane with two samples of delay."""
    lin_map = exact_output_controller(comp2, "linear")
    assert lin_map.delay == 2
    n = 60
    force = lambda t: {"Fw1": lin.u0[0] + 2e6, "Fw2": lin.u0[1] - 1e6}  # noqa: E731
    ref = linear_loop(lin, copy.deepcopy(comp2.controller), (n - 1) * TS, force, delay=2)
    got = linear_loop(lin, lin_map, (n - 1) * TS, force, delay=2)
    assert np.max(np.abs(got.u - ref.u)) < 1e-9 * np.abs(ref.u - lin.u0[2:]).max()
    ctrl = exact_output_controller(comp2, dynamics=True)
    dx = np.zeros(8)
    dx[2] = 0.02  # th2 off by 0.02 rad
    res = cl.simulate(cl.CraneModel(), (0.0, 30.0), lin.x0() + dx, controller=ctrl,
                      loop=LoopSpec(delay=2))
    P = np.column_stack([res["xP"], res["yP"]])
    P_ref = lin.model.outputs(lin.x0(), ("xP", "yP"))
    err = np.linalg.norm(P - P_ref, axis=1)
    # from 1 m to about 2 mm in 30 s, still decaying (the slow wave-model modes)
    assert err[-1] < 3e-3 * err.max() and err[-1] < 0.9 * err[-20]


def test_exact_controller_file_with_two_samples(lin, comp2, tmp_path):
    """A controller file keeps a design delay of 2 (and runs the same)."""
    ctrl = exact_output_controller(comp2, dynamics=True)
    back = load_controller(save_controller(ctrl, tmp_path / "c.json", plant=lin), plant=lin)
    assert back.delay == 2
    ctrl.reset()
    back.reset()
    y = ctrl.y_op + 0.01
    for k in range(3):
        u = ctrl.update(k, y, ctrl.u_op)
        assert np.allclose(back.update(k, y, back.u_op), u, rtol=1e-12, atol=0)
