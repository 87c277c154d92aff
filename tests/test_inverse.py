"""Inverse dynamics of section 2.3: round trips against forward simulations, and the table.

Round trip: simulate the model with known wave forces (the seed scenario's Fw1, Fw2),
sample its boat motion, reconstruct the forces and compare with those applied.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from crane_lti import CraneModel, CraneParams
from crane_lti.analysis.inverse import (
    motion_from_samples,
    reconstruct_wave_forces,
    signal_statistics,
)
from crane_lti.cases.problem2_3 import REPORT_2_3, problem2_3_results
from crane_lti.cases.scenarios import measured_motion_2_3, seed_inputs

CASES = {
    # name: (lock_s, final M, final F, duration)
    "locked": (20.0, 0.0, 0.0, 100.0),
    "free": (None, 0.0, 0.0, 60.0),
    "free_MF": (None, 2e7, 5e6, 60.0),
}


class Forward:
    """A forward simulation and its boat motion as a callable of the dense output."""

    def __init__(self, lock_s, torque, force, duration):
        self.model = CraneModel(lock_s=lock_s)
        n = self.model.n
        self.u = seed_inputs(torque=torque, force=force)
        x0 = np.zeros(2 * n)
        x0[2] = -0.03  # th2
        if n == 4:
            x0[3] = 21.0  # s, off its equilibrium
        x0[n + 2] = 0.002  # th2 rate
        self.x0 = x0
        self.duration = duration
        self.sol = solve_ivp(
            lambda t, x: self.model.state_derivative(x, self.u(t)), (0.0, duration), x0,
            method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True,
        )
        assert self.sol.success

    def motion(self, t):
        n = self.model.n
        x = self.sol.sol(t).T
        qdd = self.model.state_derivative(x, self.u(t))[..., n:]
        return x[..., :2], x[..., n : n + 2], qdd[..., :2]

    def known_inputs(self):
        return {"M": lambda t: self.u(t)[..., 2], "F": lambda t: self.u(t)[..., 3]}

    def free0(self):
        n = self.model.n
        return self.x0[2:n], self.x0[n + 2 :]


_FORWARD: dict[str, Forward] = {}


def forward(name: str) -> Forward:
    if name not in _FORWARD:
        _FORWARD[name] = Forward(*CASES[name])
    return _FORWARD[name]


def _force_error(res, fwd: Forward) -> np.ndarray:
    """|reconstructed - applied| / max|applied|, per time, worst of Fw1, Fw2."""
    u = fwd.u(res.t)
    err = np.abs(np.column_stack([res.Fw1, res.Fw2]) - u[:, :2])
    return err.max(axis=1) / np.max(np.abs(u[:, :2]))


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_round_trip_callable(case):
    fwd = forward(case)
    model = fwd.model
    n = model.n
    t = np.linspace(0.0, fwd.duration, 1201)
    free0, rate0 = fwd.free0()
    res = reconstruct_wave_forces(
        model, fwd.motion, t, free0, rate0, inputs=fwd.known_inputs(), rtol=1e-11
    )
    assert res.free_coords == (("th2",) if n == 3 else ("th2", "s"))
    err = _force_error(res, fwd)
    assert err.max() < 1e-6
    # the free coordinates follow the forward simulation
    x = fwd.sol.sol(t).T
    np.testing.assert_allclose(res.q, x[:, :n], rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.qd, x[:, n:], rtol=0, atol=1e-8)
    # and the complete (q, qd, qdd, u) satisfies the model's equations at every time
    r = model.residual(res.q, res.qd, res.qdd, res.u)
    scale = np.abs(model.H(res.q, res.qd)).max()
    assert np.abs(r).max() < 1e-9 * scale
    # known inputs are carried through unchanged
    np.testing.assert_array_equal(res.u[:, 2:], fwd.u(t)[:, 2:])
    # the forces change in time: this is not a trivially constant reconstruction
    assert np.ptp(res.Fw1) > 0.5e8 and np.ptp(res.Fw2) > 0.5e8


@pytest.mark.slow
def test_round_trip_sampled_spline():
    """Quintic spline through samples every h seconds: what accuracy does it reach?

    Measured (locked model, seed waves, 100 s): with h = 0.1 s the worst relative force
    error is 5.6e-5, at the two ends of the record (free end conditions of the spline);
    away from the ends (5 s margin) it is 2.0e-8. Halving h divides the interior error by
    about 25 (order h^4 or better for the second derivative of a quintic spline).
    """
    fwd = forward("locked")
    t = np.linspace(0.0, fwd.duration, 1001)
    free0, rate0 = fwd.free0()
    inner = (t >= 5.0) & (t <= fwd.duration - 5.0)
    errs = {}
    for h in (0.2, 0.1):
        ts = np.arange(0.0, fwd.duration + h / 2, h)
        q, _, _ = fwd.motion(ts)
        res = reconstruct_wave_forces(fwd.model, (ts, q[:, 0], q[:, 1]), t, free0, rate0)
        errs[h] = _force_error(res, fwd)
    assert errs[0.1].max() < 2e-4
    assert errs[0.1][inner].max() < 1e-7
    assert errs[0.2][inner].max() > 8 * errs[0.1][inner].max()  # converges, order >= 3
    # the spline callable built explicitly equals the tuple form
    ts = np.arange(0.0, fwd.duration + 0.05, 0.1)
    q, qd, qdd = fwd.motion(ts)
    m = motion_from_samples(ts, q[:, 0], q[:, 1])
    mq, mqd, mqdd = m(ts)
    np.testing.assert_allclose(mq, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mqd[10:-10], qd[10:-10], rtol=0, atol=1e-6)
    np.testing.assert_allclose(mqdd[10:-10], qdd[10:-10], rtol=0, atol=1e-5)


def test_problem2_3_table_reproduces_printed_amplitudes():
    out = problem2_3_results()
    json.dumps(out)  # JSON-able
    tab = out["table"]

    def printed(value, sig):
        return float(f"{value:.{sig}g}")

    assert printed(tab["Fw1"]["amplitude"]["ours"], 3) == REPORT_2_3["Fw1"]["amplitude"]
    assert printed(tab["Fw2"]["amplitude"]["ours"], 3) == REPORT_2_3["Fw2"]["amplitude"]
    assert printed(tab["th2"]["amplitude"]["ours"], 4) == REPORT_2_3["th2"]["amplitude"]
    assert printed(tab["th2"]["final"]["ours"], 3) == REPORT_2_3["th2"]["final"]
    # period and frequency of the forces are those of the prescribed motion (0.2 rad/s)
    for sig in ("Fw1", "Fw2"):
        assert tab[sig]["frequency"]["ours"] == pytest.approx(0.2, rel=1e-4)
        assert tab[sig]["period"]["ours"] == pytest.approx(2 * np.pi / 0.2, rel=1e-4)
        for key in REPORT_2_3[sig]:
            assert tab[sig][key]["report"] == REPORT_2_3[sig][key]
    # the series: every second over [0, 300], consistent with the statistics
    s = out["series"]
    assert s["t"] == [float(k) for k in range(301)]
    assert all(len(v) == 301 for v in s.values())
    assert s["th2"][0] == pytest.approx(-0.0623, abs=1e-15)
    assert s["th2"][-1] == pytest.approx(tab["th2"]["final"]["ours"], abs=1e-15)
    q, _, _ = measured_motion_2_3()(np.array(s["t"]))
    np.testing.assert_allclose(s["y1"], q[:, 0], atol=1e-15)
    # the reported means are not ours; the mean force sum is fixed by the weight and
    # buoyancy: mean(Fw1 + Fw2) ~ mean(2 kw yH) + g m_tot, within the inertial terms
    p = CraneParams()
    th1 = np.array(s["th1"])
    static_sum = np.mean(2 * p.kw * (np.array(s["y1"]) - p.h1 * np.cos(th1))) + p.g * p.total_mass
    mean_sum = tab["Fw1"]["mean"]["ours"] + tab["Fw2"]["mean"]["ours"]
    assert mean_sum == pytest.approx(static_sum, rel=5e-3)  # measured 2.1e-3


def test_problem2_3_th2_equals_corrected_report_equation():
    """th2 from the model equals th2 from (2.34) re-typed with y1dd (ERRATA 3), M = 0."""
    p = CraneParams()
    b = 1e6
    motion = measured_motion_2_3()

    def rhs(t, z):
        (y1, th1), (y1d, th1d), (y1dd, th1dd) = motion(t)
        th2, th2d = z
        acc = (
            -72.5 * b * np.cos(th2) * y1dd + 725 * b * np.sin(th1 - th2) * th1dd
            + 725 * b * np.cos(th1 - th2) * th1d**2 + p.dt * (th1d - th2d)
            - 725 * b * np.cos(th2) + 625 * p.k1 * np.cos(th1 - th2)
        ) / (3809 * b)
        return [th2d, acc]

    t = np.linspace(0.0, 300.0, 601)
    ref = solve_ivp(rhs, (0, 300), [-0.0623, -0.0011], method="DOP853", t_eval=t,
                    rtol=1e-11, atol=1e-13)
    res = reconstruct_wave_forces(CraneModel(lock_s=20.0), motion, t, [-0.0623], [-0.0011])
    np.testing.assert_allclose(res.coordinate("th2"), ref.y[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.rate("th2"), ref.y[1], rtol=0, atol=1e-9)
    # every row of the model's equations holds with the reconstructed forces, M = F = 0
    model = CraneModel(lock_s=20.0)
    u = np.column_stack([res.Fw1, res.Fw2, np.zeros((t.size, 2))])
    r = model.residual(res.q, res.qd, res.qdd, u)
    assert np.max(np.abs(r)) < 1e-9 * np.max(np.abs(u))


def test_summary_statistics_on_a_known_signal():
    t = np.linspace(0.0, 100.0, 100001)
    x = 3.0 + 2.0 * np.sin(0.5 * t + 0.3)
    st = signal_statistics(t, x)
    # the mean of a non-integer number of periods is not exactly 3: compare with the
    # closed-form time average
    exact_mean = 3.0 + 2.0 * (np.cos(0.3) - np.cos(50.3)) / (0.5 * 100.0)
    assert st["mean"] == pytest.approx(exact_mean, rel=1e-9)
    assert st["amplitude"] == pytest.approx(2.0, rel=1e-8)
    assert st["period"] == pytest.approx(4 * np.pi, rel=1e-3)
    assert st["frequency"] == pytest.approx(0.5, rel=1e-3)
    assert st["final"] == x[-1]
    assert np.isnan(signal_statistics(t[:10], x[:10])["period"])


def test_result_unpacks_summary_window_and_plot():
    motion = measured_motion_2_3()
    t = np.linspace(0.0, 100.0, 1001)
    res = reconstruct_wave_forces(CraneModel(lock_s=20.0), motion, t, [-0.0623], [-0.0011])
    tt, f1, f2 = res
    assert tt is res.t and f1 is res.Fw1 and f2 is res.Fw2
    full, late = res.summary(), res.summary(t_start=50.0)
    assert set(full) == {"Fw1", "Fw2", "th2"}
    assert late["th2"]["t_start"] == 50.0 and full["th2"]["t_start"] == 0.0
    with pytest.raises(ValueError, match="fewer than two samples"):
        res.summary(t_start=200.0)
    with pytest.raises(ValueError, match="unknown coordinate name"):
        res.coordinate("th3")
    from matplotlib.figure import Figure

    fig = res.plot(title="2.3")
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    np.testing.assert_array_equal(fig.axes[2].lines[0].get_ydata(), res.coordinate("th2"))
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), res.Fw1 / 1e6)
    from crane_lti.plotting.inverse import plot_wave_forces

    out = {"series": {"t": [0, 1, 2], "Fw1": [1, 2, 3], "Fw2": [3, 2, 1], "th2": [0, 0, 1]}}
    assert len(plot_wave_forces(out).axes) == 3
    with pytest.raises(ValueError, match="no series"):
        plot_wave_forces({"series": {"t": [0, 1]}})


# ------------------------------------------------------------------------ bad inputs


@pytest.fixture
def locked():
    return CraneModel(lock_s=20.0)


T_SHORT = np.linspace(0.0, 10.0, 11)


def test_rejects_unknown_or_wave_inputs(locked):
    with pytest.raises(ValueError, match=r"unknown input name\(s\) \['Q'\]"):
        reconstruct_wave_forces(locked, measured_motion_2_3(), T_SHORT, [0.0], inputs={"Q": 1})
    with pytest.raises(ValueError, match="unknowns of the reconstruction"):
        reconstruct_wave_forces(locked, measured_motion_2_3(), T_SHORT, [0.0],
                                inputs={"Fw1": 1.0})
    with pytest.raises(ValueError, match="input M must be finite"):
        reconstruct_wave_forces(locked, measured_motion_2_3(), T_SHORT, [0.0],
                                inputs={"M": np.nan})


def test_rejects_wrong_shapes(locked):
    mo = measured_motion_2_3()
    with pytest.raises(ValueError, match=r"free0 must have shape \(1,\).*\(th2\)"):
        reconstruct_wave_forces(locked, mo, T_SHORT, [0.0, 20.0])
    with pytest.raises(ValueError, match=r"free0 must have shape \(2,\).*\(th2, s\)"):
        reconstruct_wave_forces(CraneModel(), mo, T_SHORT, [0.0])
    with pytest.raises(ValueError, match=r"free_rate0 must have shape \(1,\)"):
        reconstruct_wave_forces(locked, mo, T_SHORT, [0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        reconstruct_wave_forces(locked, mo, T_SHORT[::-1], [0.0])
    with pytest.raises(ValueError, match="t must be one-dimensional"):
        reconstruct_wave_forces(locked, mo, T_SHORT[:, None], [0.0])

    def bad_shape(t):
        q, qd, qdd = mo(t)
        return q[..., :1], qd, qdd

    with pytest.raises(ValueError, match="q_boat of shape"):
        reconstruct_wave_forces(locked, bad_shape, T_SHORT, [0.0])
    with pytest.raises(TypeError, match="motion must be"):
        reconstruct_wave_forces(locked, 3.0, T_SHORT, [0.0])
    with pytest.raises(TypeError, match="model must be a CraneModel"):
        reconstruct_wave_forces(CraneParams(), mo, T_SHORT, [0.0])
    with pytest.raises(ValueError, match="same length"):
        motion_from_samples(T_SHORT, np.zeros(11), np.zeros(10))


def test_rejects_non_finite_data(locked):
    mo = measured_motion_2_3()

    def nan_after_5(t):
        q, qd, qdd = mo(t)
        qdd = np.where(np.asarray(t)[..., None] > 5.0, np.nan, qdd)
        return q, qd, qdd

    with pytest.raises(ValueError, match="non-finite qdd_boat"):
        reconstruct_wave_forces(locked, nan_after_5, T_SHORT, [0.0])
    y = np.zeros(11)
    y[3] = np.nan
    with pytest.raises(ValueError, match="y1 contains non-finite"):
        reconstruct_wave_forces(locked, (T_SHORT, y, np.zeros(11)), T_SHORT, [0.0])
    with pytest.raises(ValueError, match="free0 contains non-finite"):
        reconstruct_wave_forces(locked, mo, T_SHORT, [np.nan])
    with pytest.raises(ValueError, match="outside the sampled interval"):
        reconstruct_wave_forces(locked, (T_SHORT, np.zeros(11), np.zeros(11)),
                                np.linspace(0, 20, 5), [0.0])


def test_failed_integration_reports_solver_message_and_time(locked):
    # at t ~ 1e16 s adjacent floats are 2 s apart, far coarser than the steps the arm
    # dynamics need: the solver genuinely fails, at once
    t = 1e16 + np.array([0.0, 1000.0])
    with pytest.raises(RuntimeError, match=r"\(th2\) failed at t = 1e\+16 s \(of 1\.0+1e\+16 s\)"
                       r": Required step size") as exc:
        reconstruct_wave_forces(locked, measured_motion_2_3(), t, [0.0])
    assert "spacing between numbers" in str(exc.value)
