"""The pose-scheduled compensator: the grid design at a grid pose, bumpless transfer
across grid cells, and the attenuation at a frozen pose between grid poses."""

import copy
from dataclasses import replace

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers.protocol import LoopContext
from crane_lti.controllers.scheduled import PoseReference, ScheduledController, bilinear_weights
from crane_lti.simulation.maneuver import Maneuver
from crane_lti.validation.runner import design_controller, design_operating_point
from crane_lti.validation.scenario_file import parse_scenario
from crane_lti.validation.scheduling import grid_axis, pose_reference, scheduled_controller
from crane_lti.validation.workspace import WORKSPACE_SCENARIO, nominal_attenuation_db

SC = parse_scenario(WORKSPACE_SCENARIO)  # recommended compensator, 10 Hz, delay 1, JONSWAP
TH2, S = [0.3, 0.4, 0.5], [22.0, 24.0]


def at(th2, s):
    return replace(SC, operating_point={"th2": th2, "s": s})


@pytest.fixture(scope="module")
def designs():
    return scheduled_controller(SC, TH2, S).designs  # 6 designs, about 0.6 s


def _context(ctrl, u0):
    return LoopContext(Ts=ctrl.Ts, t0=0.0, measured=ctrl.measured, commands=ctrl.commands,
                       u_initial=u0, delay=1)


def _drive(ctrl, y_of_k, u0, n):
    """Run a controller on measurements y_of_k(k), its own commands fed back one sample
    late (as the applied command of a loop delay of one sample)."""
    ctrl.reset(_context(ctrl, u0))
    out, prev, applied = [], u0, u0
    for k in range(n):
        u = ctrl.update(k, y_of_k(k), applied)
        applied, prev = prev, u
        out.append(u)
    return np.array(out)


def test_weights_bilinear_and_clipped():
    w = bilinear_weights(np.array(TH2), np.array(S), 0.325, 23.0)
    assert w.sum() == pytest.approx(1.0)
    assert w[0, 0] == pytest.approx(0.375) and w[1, 1] == pytest.approx(0.125)
    assert bilinear_weights(np.array(TH2), np.array(S), 0.9, 10.0)[2, 0] == 1.0
    assert grid_axis(0.3, 0.6, 0.1) == pytest.approx([0.3, 0.4, 0.5, 0.6])
    with pytest.raises(ValueError, match="th2_grid"):
        ScheduledController([0.3, 0.3], S, [[None]], None)


@pytest.mark.parametrize("blend", ["matrices", "outputs"])
def test_equals_grid_design_at_grid_pose(designs, blend):
    pose = at(0.4, 22.0)
    sched = ScheduledController(TH2, S, designs, pose_reference(pose), blend=blend)
    own = design_controller(pose)[0]
    ref = sched.reference
    rng = np.random.default_rng(1)
    wobble = rng.standard_normal((300, 4)) * [0.02, 1e-3, 0.0, 0.0]  # th2, s at the grid

    def y(k):
        return ref.y[0] + wobble[k] + [0.1 * np.sin(0.6 * k * 0.1), 0.0, 0.0, 0.0]

    u_s = _drive(sched, y, ref.u[0], 300)
    u_o = _drive(own, y, ref.u[0], 300)
    assert np.max(np.abs(u_s - u_o) / np.abs(ref.u[0])) < 1e-9


class _Recorder:
    """A controller that records the weights and commands of the one it runs."""

    def __init__(self, ctrl):
        self.ctrl, self.W, self.U = ctrl, [], []
        self.Ts, self.measured, self.commands = ctrl.Ts, ctrl.measured, ctrl.commands
        self.state_names = ctrl.state_names

    def reset(self, context):
        self.ctrl.reset(context)

    def update(self, k, y, u):
        out = self.ctrl.update(k, y, u)
        self.W.append(self.ctrl.last_weights.reshape(-1).copy())
        self.U.append(out)
        return out

    @property
    def state(self):
        return self.ctrl.state


@pytest.fixture(scope="module")
def crossing(designs):
    """A closed-loop luff 0.35 -> 0.45 rad, s 22 -> 23 m in 30 s on the reduced crane in
    JONSWAP Hs 2 m, 10 Hz, one sample of delay, noise: the measured th2 crosses the grid
    line 0.4 rad (about 2.5 s of simulation)."""
    sc0 = at(0.35, 22.0)
    man = Maneuver([[5.0, 0.35, 22.0], [35.0, 0.45, 23.0]], operating_point=sc0.operating_point)
    ref = pose_reference(sc0, man, dt=1.0)
    rec = _Recorder(ScheduledController(TH2, S, designs, ref))
    op = design_operating_point(sc0)
    waves = SC.waves.build(SC.params, q_ref=op.q, seed=3)
    res = cl.simulate(cl.CraneModel(SC.params), (0.0, 40.0), np.concatenate([op.q, np.zeros(4)]),
                      waves, controller=rec,
                      loop=cl.LoopSpec(sensors=SC.sensors, actuators=SC.actuators.actuators,
                                       delay=1, seed=5, u_initial=ref.u[0]))
    return rec, res, man


def test_bumpless_across_cells(crossing):
    """No command jump where the pose crosses between grid cells: the largest command
    change per sample within 1 s of the crossing is at most the largest elsewhere in the
    run (the compensator's own wave-rate changes); the blended command is Lipschitz in
    the pose at the cell boundary (a copy of the controller evaluated at th2 = 0.4 -+ e:
    the difference shrinks with e, 1e-3 -> 1e-6 rad by >= 100x)."""
    rec, res, man = crossing
    U, W = np.array(rec.U), np.array(rec.W)
    dU = np.abs(np.diff(U, axis=0))
    th2 = W.reshape(-1, 3, 2).sum(axis=2) @ np.array(TH2)
    k = np.flatnonzero(np.diff(np.sign(th2 - 0.4)))[0]
    near = np.zeros(len(dU), bool)
    near[max(k - 10, 0):k + 10] = True
    assert np.all(dU[near].max(axis=0) <= dU[~near].max(axis=0))
    ctrl = rec.ctrl
    y = np.array([res["y1"][-1], res["th1"][-1], 0.4, 22.5])
    u = U[-1]
    gaps = []
    for eps in (1e-3, 1e-6):
        a, b = copy.deepcopy(ctrl), copy.deepcopy(ctrl)
        gaps.append(np.abs(a.update(len(U), y - [0, 0, eps, 0], u)
                           - b.update(len(U), y + [0, 0, eps, 0], u)))
    assert np.all(gaps[1] <= 1e-2 * gaps[0] + 1e-6)


def test_short_maneuver_tracks(crossing):
    """The same run: the load point follows P_ref(t) within 2 cm RMS during the move."""
    rec, res, man = crossing
    t = np.asarray(res.t)[::10]
    P = np.stack([res["xP"], res["yP"]], -1)[::10]
    sel = (t >= 5.0) & (t <= 35.0)
    Pref = np.array([design_operating_point(at(*p)).P_ref for p in man.evaluate(t[sel]).pose])
    err = np.linalg.norm(P[sel] - Pref, axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.02


@pytest.mark.parametrize("blend", ["matrices", "outputs"])
def test_frozen_pose_within_3db_of_its_own_design(designs, blend):
    """Midway between grid poses (0.45 rad, 23 m) the blend, linearized with its weights
    frozen, attenuates within 3 dB of the recipe designed at that pose (measured -1.5 dB
    by matrices, -2.0 dB by outputs)."""
    pose = at(0.45, 23.0)
    sched = ScheduledController(TH2, S, designs, pose_reference(pose), blend=blend)
    a_s, rho_s = nominal_attenuation_db(pose, sched)
    a_o, rho_o = nominal_attenuation_db(pose, design_controller(pose)[0])
    assert rho_s < 1.0 and rho_o < 1.0
    assert a_s > a_o - 3.0


def test_path_reference_is_the_trim_at_rest():
    man = Maneuver([[0.0, 0.3, 22.0], [20.0, 0.4, 23.0]], operating_point=SC.operating_point)
    ref = pose_reference(SC, man, dt=5.0)
    assert ref.t.tolist() == [0.0, 5.0, 10.0, 15.0, 20.0]
    end = design_operating_point(at(0.4, 23.0))
    assert ref.u[-1] == pytest.approx(end.u[2:], rel=1e-12)
    assert ref.pose[2] == pytest.approx([0.35, 22.5])
    mid = design_operating_point(at(0.35, 22.5))
    # mid-path: the trim plus the profile's inertial and damping terms
    r = man.evaluate(10.0)
    lin = mid.lin
    force = (lin.M @ np.r_[0, 0, r.acc[0]] + lin.D @ np.r_[0, 0, r.rate[0]])[2:]
    assert ref.u[2] == pytest.approx(mid.u[2:] + force, rel=1e-9)
    assert ref.x[2, 6:] == pytest.approx(r.rate[0])
    assert isinstance(ref, PoseReference)
