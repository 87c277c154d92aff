"""Constrained MPC (OSQP): LQR equality, bounds, rate limits, soft and hard constraints."""

import dataclasses
import json

import control
import numpy as np
import pytest

from crane_lti.controllers import DiscreteController, LoopContext
from crane_lti.controllers.mpc import MPC, FilterEstimator, MPCSettings
from crane_lti.controllers.robust import trimmed_linearization
from crane_lti.controllers.sdp import solve_certified
from crane_lti.errors import ConvergenceError, InfeasibleError

TS = 0.1
MEASURED = ["y1", "th1", "th2", "s"]
LIMITS = np.array([2e8, 3e7])
SETTINGS = {f.name for f in dataclasses.fields(MPCSettings)}


@pytest.fixture(scope="module")
def design():
    lin = trimmed_linearization(th2=0.3, s=22.0)
    sysd = control.sample_system(lin.ss(inputs=["M", "F"], outputs=MEASURED), TS)
    CP = lin.output_matrix(["xP", "yP"])
    n = sysd.nstates
    Q = CP.T @ CP / 0.01**2 + 1e-2 * np.eye(n)
    R = np.diag(1.0 / LIMITS**2)
    return {"lin": lin, "A": sysd.A, "B": sysd.B, "C": sysd.C, "Q": Q, "R": R,
            "u_op": lin.u0[2:], "y_op": lin.q0, "n": n}


def make(d, **kw):
    """An MPC of the design; keywords of MPCSettings go to its settings."""
    args = dict(Ts=TS, measured=MEASURED, commands=["M", "F"], C=d["C"],
                L=np.zeros((d["n"], 4)), u_op=d["u_op"], y_op=d["y_op"],
                state_names=list(d["lin"].states))
    options = dict(u_min=-LIMITS, u_max=LIMITS)
    A, B = kw.pop("A", d["A"]), kw.pop("B", d["B"])
    for k, v in kw.items():
        (options if k in SETTINGS else args)[k] = v
    return MPC(A, B, d["Q"], d["R"], settings=MPCSettings(**options), **args)


def dlqr_gain(d):
    # python-control's dlqr (slycot) on inputs in units of the limits, back to SI
    Ks, _, _ = control.dlqr(d["A"], d["B"] * LIMITS, d["Q"], d["R"] * np.outer(LIMITS, LIMITS))
    return Ks * LIMITS[:, None]


def test_unconstrained_equals_dlqr(design):
    mpc = make(design)
    K = dlqr_gain(design)
    np.testing.assert_allclose(mpc.lqr_gain, K, rtol=0, atol=1e-7 * np.abs(K).max())
    np.testing.assert_allclose(mpc.unconstrained_gain(), K, rtol=0, atol=1e-7 * np.abs(K).max())
    rng = np.random.default_rng(1)
    for _ in range(10):
        x = rng.normal(size=design["n"]) * 2e-5
        sol = mpc.solve(x)
        assert sol.status == "solved"
        du_lqr = -K @ x
        # constraints inactive over the whole plan
        assert np.all(np.abs(sol.plan) < 0.9 * LIMITS)
        assert np.abs(sol.u - design["u_op"] - du_lqr).max() <= 1e-6 * np.abs(du_lqr).max()


def test_matches_an_independent_cvxpy_formulation(design):
    # sparse formulation with the states as variables, solved by CLARABEL
    import cvxpy as cp

    d = design
    rate = np.array([5e8, 1e8])
    Cz = d["lin"].output_matrix(["yP"])
    mpc = make(d, horizon=10, rate_max=rate, Cz=Cz, z_min=[-0.02], z_max=[0.02], soft_l1=10.0,
               soft_l2=1e3)
    rng = np.random.default_rng(5)
    x0 = rng.normal(size=d["n"]) * 3e-3
    u_prev = d["u_op"] + np.array([5e7, -5e6])
    sol = mpc.solve(x0, u_prev)
    N, n, m = 10, d["n"], 2
    X = cp.Variable((N + 1, n))
    U = cp.Variable((N, m))
    E = cp.Variable((N, 1), nonneg=True)
    Ts_ = LIMITS  # scale the inputs as the MPC does (same optimum)
    cost = 0
    cons = [X[0] == x0]
    for k in range(N):
        cons.append(X[k + 1] == d["A"] @ X[k] + d["B"] @ cp.multiply(Ts_, U[k]))
        du = cp.multiply(Ts_, U[k])
        cons += [d["u_op"] + du <= LIMITS, d["u_op"] + du >= -LIMITS]
        prev = (u_prev - d["u_op"]) if k == 0 else cp.multiply(Ts_, U[k - 1])
        cons += [cp.abs(du - prev) <= rate * TS]
        z = Cz @ X[k + 1]
        cons += [z <= 0.02 + E[k], z >= -0.02 - E[k]]
        if k:
            cost += cp.quad_form(X[k], d["Q"])
        cost += cp.sum_squares(U[k])  # R = diag(1 / LIMITS^2) in scaled inputs
        cost += 1e3 * cp.sum_squares(E[k]) + 10.0 * cp.sum(E[k])
    cost += cp.quad_form(X[N], 0.5 * (mpc.P + mpc.P.T))
    problem = cp.Problem(cp.Minimize(cost), cons)
    # "optimal" or "optimal_inaccurate" depending on the BLAS kernel: the comparisons
    # below need a feasible reference, which the certificate verifies
    solve_certified(problem, "CLARABEL", None, "the reference QP")
    def cost_of(plan):  # the cost by simulation, slack = violation
        x, c = x0.copy(), 0.0
        for k in range(N):
            du = plan[k] - d["u_op"]
            if k:
                c += x @ d["Q"] @ x
            c += du @ d["R"] @ du
            x = d["A"] @ x + d["B"] @ du
            e = max(abs((Cz @ x).item()) - 0.02, 0.0)
            c += 1e3 * e**2 + 10.0 * e
        return c + x @ mpc.P @ x

    plan_ref = d["u_op"] + LIMITS * U.value
    # CLARABEL on this badly scaled sparse problem ends near, not at, the optimum (the
    # later F moves are weakly determined): the MPC's plan costs no more, and its
    # first move (the one applied) agrees to 1e-4 of the torque limit
    assert cost_of(sol.plan) <= cost_of(plan_ref) * (1 + 1e-9)
    np.testing.assert_allclose(sol.u, plan_ref[0], rtol=0, atol=1e-4 * LIMITS.max())
    np.testing.assert_allclose(sol.slack[:3, 0], E.value[:3, 0], atol=1e-3)
    assert sol.slack[0, 0] > 0.01  # the soft constraint was active
    # and it is feasible: bounds and rates of the whole plan
    steps = np.diff(np.vstack([u_prev, sol.plan]), axis=0)
    assert np.all(np.abs(steps) <= rate * TS * (1 + 1e-9))
    assert np.all(np.abs(sol.plan) <= LIMITS)


def test_never_exceeds_a_bound(design):
    mpc = make(design, u_min=[-5e7, -3e7], u_max=[5e7, 3e7])
    rng = np.random.default_rng(2)
    active = 0
    for _ in range(100):
        x = rng.normal(size=design["n"]) * 10 ** rng.uniform(-4, -1)
        sol = mpc.solve(x)
        assert np.all(sol.plan >= mpc.constraints.u_min)
        assert np.all(sol.plan <= mpc.constraints.u_max)
        active += bool(np.any(np.isclose(np.abs(sol.u), [5e7, 3e7], rtol=1e-9)))
    assert active > 20  # the bounds were really active in many cases


def test_rate_limits_respected(design):
    rate = np.array([2e8, 5e7])  # per second
    mpc = make(design, rate_max=rate)
    rng = np.random.default_rng(3)
    hit = 0
    for _ in range(30):
        x = rng.normal(size=design["n"]) * 1e-2
        u_prev = design["u_op"] + rng.uniform(-1, 1, 2) * np.array([1e8, 1e7])
        sol = mpc.solve(x, u_prev)
        steps = np.diff(np.vstack([u_prev, sol.plan]), axis=0)
        assert np.all(np.abs(steps) <= rate * TS * (1 + 1e-9) + 1e-3)
        hit += bool(np.any(np.isclose(np.abs(steps[0]), rate * TS, rtol=1e-6)))
    assert hit > 5


def test_soft_output_constraint(design):
    d = design
    Cz = d["lin"].output_matrix(["yP"])
    x0 = np.zeros(d["n"])
    x0[4] = 0.05  # heave rate: the load point moves
    free = make(d)
    z_free = (free.solve(x0).predicted[1:] @ Cz.T)[:, 0]
    zmax = 0.5 * np.abs(z_free).max()
    soft = make(d, Cz=Cz, z_min=[-zmax], z_max=[zmax], soft_l1=1e4, soft_l2=1e6)
    sol = soft.solve(x0)
    z = (sol.predicted[1:] @ Cz.T)[:, 0]
    # the slack is exactly the violation, and the constrained plan violates less
    np.testing.assert_allclose(sol.slack[:, 0], np.maximum(np.abs(z) - zmax, 0), atol=1e-6)
    assert np.abs(z).max() < np.abs(z_free).max()
    # a loose soft constraint changes nothing: zero slack, same move as unconstrained
    loose = make(d, Cz=Cz, z_min=[-10.0], z_max=[10.0])
    s2 = loose.solve(x0)
    assert np.all(s2.slack == 0) or np.abs(s2.slack).max() < 1e-9
    np.testing.assert_allclose(s2.u, free.solve(x0).u, rtol=0, atol=1e-6 * LIMITS.max())


def test_infeasible_hard_constraint(design):
    d = design
    Cz = d["lin"].output_matrix(["th1"])
    x0 = np.zeros(d["n"])
    x0[1] = 0.01  # pitch 10 mrad; the bounded inputs cannot bring it to 0.1 mrad in 0.1 s
    kw = dict(Cz=Cz, z_min=[-1e-4], z_max=[1e-4], soft=False)
    hard = make(d, **kw)
    with pytest.raises(InfeasibleError, match="infeasible") as info:
        hard.solve(x0)
    assert "infeasible" in info.value.status
    fb = make(d, on_failure="fallback", **kw)
    sol = fb.solve(x0)
    assert fb.failures == 1 and sol.status.startswith("fallback")
    np.testing.assert_allclose(sol.u, np.clip(d["u_op"] - fb.lqr_gain @ x0, -LIMITS, LIMITS))
    # trim outside the rate window of the bounds: also infeasible
    rl = make(d, rate_max=[1e6, 1e6])
    with pytest.raises(InfeasibleError):
        rl.solve(np.zeros(d["n"]), u_prev=[3e8, 0.0])


def test_protocol_loop_equals_lqg_by_hand(design):
    d = design
    n = d["n"]
    # a filter gain from python-control's dlqe (a-priori covariance P -> filter form)
    G = np.eye(n)
    _, Pk, _ = control.dlqe(d["A"], G, d["C"], 1e-8 * np.eye(n), np.diag([1e-4, 1e-7, 1e-8,
                                                                            1e-6]))
    Lf = Pk @ d["C"].T @ np.linalg.inv(d["C"] @ Pk @ d["C"].T + np.diag([1e-4, 1e-7, 1e-8,
                                                                        1e-6]))
    mpc = make(d, L=Lf, u_min=[-1e12, -1e12], u_max=[1e12, 1e12])
    assert isinstance(mpc, DiscreteController)
    ctx = LoopContext(Ts=TS, t0=0.0, measured=tuple(MEASURED), commands=("M", "F"),
                      u_initial=d["u_op"])
    mpc.reset(ctx)
    K = mpc.lqr_gain
    x = np.zeros(n)
    x[0] = 0.01
    xh = xh_pred = np.zeros(n)
    u_prev = d["u_op"].copy()
    for k in range(40):
        y = d["y_op"] + d["C"] @ x
        u = mpc.update(k, y, u_prev)
        if k:
            xh_pred = d["A"] @ xh + d["B"] @ (u_prev - d["u_op"])
        xh = xh_pred + Lf @ (y - d["y_op"] - d["C"] @ xh_pred)
        np.testing.assert_allclose(mpc.state, xh, rtol=0, atol=1e-12)
        u_ref = d["u_op"] - K @ xh
        assert np.abs(u - u_ref).max() <= 1e-6 * max(np.abs(u_ref - d["u_op"]).max(), 1.0)
        x = d["A"] @ x + d["B"] @ (u - d["u_op"])
        u_prev = u
    stats = mpc.solve_stats()
    assert stats["n"] == 40 and stats["failures"] == 0
    assert stats["p99_ms"] >= stats["median_ms"] > 0
    with pytest.raises(ValueError, match="Ts"):
        mpc.reset(LoopContext(Ts=0.2, t0=0.0, measured=tuple(MEASURED), commands=("M", "F"),
                              u_initial=d["u_op"]))
    with pytest.raises(ValueError, match="delay"):
        mpc.reset(LoopContext(Ts=TS, t0=0.0, measured=tuple(MEASURED), commands=("M", "F"),
                              u_initial=d["u_op"], delay=1))


def test_filter_estimator_first_sample():
    est = FilterEstimator(np.eye(2), np.ones((2, 1)), [[1.0, 0.0]], [[0.5], [0.0]], [1.0],
                          [2.0])
    x = est.step([3.0], [100.0])  # x_pred = 0 at the first sample: u unused
    np.testing.assert_allclose(x, [1.0, 0.0])
    x = est.step([3.0], [3.0])  # x_pred = [1, 0] + [1, 1]
    np.testing.assert_allclose(x, [2.0 + 0.5 * (2.0 - 2.0), 1.0])


def test_round_trip_to_dict(design):
    mpc = make(design, rate_max=[1e9, 1e8], Cz=design["lin"].output_matrix(["yP"]),
               z_min=[-0.1], z_max=[0.1])
    data = json.loads(json.dumps(mpc.to_dict()))
    back = MPC.from_dict(data)
    x = np.random.default_rng(4).normal(size=design["n"]) * 1e-3
    np.testing.assert_allclose(back.solve(x).u, mpc.solve(x).u, rtol=1e-12, atol=1e-3)
    with pytest.raises(ValueError, match="not an MPC"):
        MPC.from_dict({"type": "lqg"})


def test_bad_arguments(design):
    with pytest.raises(ValueError, match="u_min"):
        make(design, u_min=[1.0, 1.0], u_max=[0.0, 0.0])
    with pytest.raises(ValueError, match="horizon"):
        make(design, horizon=0)
    with pytest.raises(ValueError, match="on_failure"):
        make(design, on_failure="ignore")
    with pytest.raises(ValueError, match="Cz"):
        make(design, z_max=[1.0])
    with pytest.raises(ConvergenceError, match="Riccati"):
        make(design, A=np.diag([1.0] * 8), B=np.zeros((8, 2)))  # not stabilizable


def test_example_design_mpc(tmp_path):
    import importlib.util
    from pathlib import Path

    from crane_lti.controllers.files import load_controller

    path = Path(__file__).resolve().parents[1] / "examples" / "design_mpc.py"
    spec = importlib.util.spec_from_file_location("design_mpc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out_file = tmp_path / "mpc.json"
    out = mod.main(["--out", str(out_file), "--t-end", "40", "--limits", "5e7"])
    mpc = load_controller(out_file)  # the file of save_controller (kind "MPC")
    assert isinstance(mpc, MPC) and mpc.settings.horizon == 20 and mpc.Ts == TS
    assert mpc.commands == ("M", "F")
    np.testing.assert_allclose(mpc.constraints.u_max, [2e8, 3e7])
    (case,) = out["cases"]
    assert case["peak_M_mpc"] <= 5e7 * (1 + 1e-12)
    assert case["failures"] == 0
    assert np.isfinite(case["attenuation_db_mpc"]) and np.isfinite(case["attenuation_db_linear"])
    # the waves are attenuated even in this short run (measured: about 35 dB)
    assert case["attenuation_db_mpc"] > 10


#: The keywords MPC() took before its options moved to MPCSettings, with their new name.
OLD_KEYWORDS = {"N": "horizon", "P": "P", "n_regulated": "n_regulated", "u_min": "u_min",
                "u_max": "u_max", "rate_max": "rate_max", "Cz": "Cz", "z_min": "z_min",
                "z_max": "z_max", "soft": "soft", "soft_l1": "soft_l1", "soft_l2": "soft_l2",
                "on_failure": "on_failure", "eps": "eps", "max_iter": "max_iter"}


@pytest.mark.parametrize("old", list(OLD_KEYWORDS))
def test_a_moved_keyword_names_its_new_place(design, old):
    d = design
    new = OLD_KEYWORDS[old]
    with pytest.raises(TypeError) as info:
        MPC(d["A"], d["B"], d["Q"], d["R"], Ts=TS, measured=MEASURED, commands=["M", "F"],
            C=d["C"], L=np.zeros((d["n"], 4)), u_op=d["u_op"], y_op=d["y_op"], **{old: 1})
    assert str(info.value) == (f"MPC() got the keyword {old}: pass "
                               f"settings=MPCSettings({new}=...)")
    assert new in SETTINGS


def test_every_option_is_a_setting_and_the_new_names_are_refused_too(design):
    # delay (issue 18) is new: never a keyword of MPC
    assert SETTINGS == set(OLD_KEYWORDS.values()) | {"horizon", "delay"}
    d = design
    with pytest.raises(TypeError, match=r"keyword horizon: pass settings=MPCSettings\(horizon"):
        MPC(d["A"], d["B"], d["Q"], d["R"], Ts=TS, measured=MEASURED, commands=["M", "F"],
            C=d["C"], L=np.zeros((d["n"], 4)), u_op=d["u_op"], y_op=d["y_op"], horizon=5)
    with pytest.raises(TypeError, match="unexpected keyword argument 'bogus'"):
        make(d, bogus=1)
    with pytest.raises(TypeError, match="settings must be an MPCSettings"):
        MPC(d["A"], d["B"], d["Q"], d["R"], Ts=TS, measured=MEASURED, commands=["M", "F"],
            C=d["C"], L=np.zeros((d["n"], 4)), u_op=d["u_op"], y_op=d["y_op"],
            settings={"horizon": 5})


def test_settings_are_frozen_checked_copies():
    from crane_lti.controllers import MPCSettings as exported

    assert exported is MPCSettings
    bound = np.array([2e8, 3e7])
    s = MPCSettings(u_max=bound, horizon=np.int64(7))
    bound[0] = 0.0  # the settings keep their own copy
    assert s.u_max.tolist() == [2e8, 3e7] and s.horizon == 7 and type(s.horizon) is int
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.horizon = 3
    with pytest.raises(ValueError, match="read-only"):
        s.u_max[0] = 1.0
    assert dataclasses.replace(s, eps=1e-5).u_max.tolist() == [2e8, 3e7]
    with pytest.raises(TypeError):
        MPCSettings(20)  # keywords only
    bad = [({"rate_max": [1.0, 0.0]}, "rate_max must be > 0"),
           ({"u_min": [np.nan, 0.0]}, "u_min must be finite or"),
           ({"z_max": [1.0]}, "z_min / z_max need Cz"),
           ({"Cz": [[1.0, 0.0]], "soft_l2": 0.0}, "soft_l1 > 0 or soft_l2 > 0"),
           ({"soft_l1": -1.0}, "soft_l1"), ({"eps": 0.0}, "eps"), ({"max_iter": 0}, "max_iter"),
           ({"n_regulated": 0}, "n_regulated"), ({"on_failure": "ignore"}, "on_failure"),
           ({"P": [[np.inf]]}, "P")]
    for kw, msg in bad:
        with pytest.raises(ValueError, match=msg):
            MPCSettings(**kw)
    # a hard constraint needs no penalty
    assert MPCSettings(Cz=[[1.0, 0.0]], soft=False, soft_l2=0.0).soft is False


def test_settings_checked_against_the_model(design):
    with pytest.raises(ValueError, match="n_regulated"):
        make(design, n_regulated=design["n"] + 1)
    with pytest.raises(ValueError, match="u_max must have 2 entries"):
        make(design, u_max=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="z_min must be < z_max"):
        make(design, Cz=design["lin"].output_matrix(["yP"]), z_min=[1.0], z_max=[0.0])
    mpc = make(design, u_min=-1e8, u_max=1e8)  # a scalar bound applies to every command
    np.testing.assert_array_equal(mpc.constraints.u_max, [1e8, 1e8])
