"""Controllers: closed forms, Riccati residuals, separation, LMIs, nonlinear closed loop."""

import inspect

import control
import numpy as np
import pytest

import crane_lti.controllers as ct
from crane_lti import (
    ConvergenceError,
    CraneModel,
    find_equilibria,
    linearize,
    nearest,
    solve_equilibrium,
    trim,
)
from crane_lti.controllers._plant import MAX_DEVIATION
from crane_lti.controllers.sdp import ACCEPTED_STATUSES, CERTIFICATE_RTOL
from crane_lti.simulation.continuous import simulate_closed_loop


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def lin3():
    """Problem 2 model (s locked) at its stable equilibrium."""
    model = CraneModel(lock_s=20.0)
    return linearize(model, solve_equilibrium(model, [-0.0083, -0.0577, -0.0288]))


@pytest.fixture(scope="module")
def crane4():
    """4-DOF model at its stable equilibrium, found among all equilibria."""
    model = CraneModel()
    eq = nearest(find_equilibria(model), {"th2": -0.03}, stable_only=True)
    return model, eq, linearize(model, eq)


@pytest.fixture(scope="module")
def lin4(crane4):
    return crane4[2]


@pytest.fixture(scope="module")
def upright():
    """Problem 2 model at the unstable upright pose: heave decouples from the arm."""
    model = CraneModel(lock_s=20.0)
    return linearize(model, [0.0, 0.0, np.pi / 2])


def scalar_plant(a=0.7, b=2.0, g=3.0):
    """dx = a x + g w + b u, y = x (named)."""
    return control.ss([[a]], [[g, b]], [[1.0]], [[0.0, 0.0]], states=["x"],
                      inputs=["w", "u"], outputs=["x"])


# ----------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("a", [-1.3, 0.0, 0.7])
def test_lqr_scalar_closed_form(a):
    b, q, r = 2.0, 5.0, 0.3
    fb = ct.lqr(scalar_plant(a=a, b=b), inputs="u", Q=q, R=r)
    root = np.sqrt(a**2 + b**2 * q / r)
    P = r * (a + root) / b**2
    assert fb.P[0, 0] == pytest.approx(P, rel=1e-12)
    assert fb.K[0, 0] == pytest.approx(b * P / r, rel=1e-12)
    assert fb.eigenvalues[0] == pytest.approx(-root, rel=1e-12)
    K, P2, E = fb  # unpacks like control.lqr
    assert K is fb.K and P2 is fb.P and E is fb.eigenvalues


def test_lqr_double_integrator_closed_form():
    sys = control.ss([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 0, states=["q", "q_dot"],
                     inputs=["u"], outputs=["q", "q_dot"])
    fb = ct.lqr(sys, "u", Q=np.eye(2), R=1.0)
    np.testing.assert_allclose(fb.K, [[1.0, np.sqrt(3.0)]], rtol=1e-12)
    np.testing.assert_allclose(fb.P, [[np.sqrt(3), 1], [1, np.sqrt(3)]], rtol=1e-12)


@pytest.mark.parametrize("a", [-1.3, 0.7])
def test_kalman_scalar_closed_form(a):
    g, qn, rn = 3.0, 0.5, 0.02
    ob = ct.kalman(scalar_plant(a=a, g=g), outputs="x", disturbances="w", Qn=qn, Rn=rn)
    root = np.sqrt(a**2 + g**2 * qn / rn)
    assert ob.P[0, 0] == pytest.approx(rn * (a + root), rel=1e-12)
    assert ob.L[0, 0] == pytest.approx(a + root, rel=1e-12)
    assert ob.eigenvalues[0] == pytest.approx(-root, rel=1e-12)
    assert ob.form == "continuous"
    np.testing.assert_array_equal(ob.G, [[g]])


# ----------------------------------------------------------------------------- LQR on the crane
@pytest.mark.parametrize("which", ["lin3", "lin4"])
def test_lqr_crane_riccati_and_eigenvalues(which, request):
    lin = request.getfixturevalue(which)
    fb = ct.lqr(lin)
    expected_inputs = ("M",) if which == "lin3" else ("M", "F")
    assert fb.inputs == expected_inputs
    assert fb.K.shape == (len(expected_inputs), 2 * lin.n)
    assert fb.states == lin.states
    Bu = lin.B[:, [lin.inputs.index(i) for i in fb.inputs]]
    assert ct.riccati_residual(lin.A, Bu, fb.Q, fb.R, fb.P) < 1e-9
    assert fb.info["riccati_residual"] < 1e-9
    np.testing.assert_allclose(fb.K, np.linalg.solve(fb.R, Bu.T @ fb.P), rtol=1e-8,
                               atol=1e-8 * np.abs(fb.K).max())
    assert fb.eigenvalues.real.max() < 0
    np.testing.assert_allclose(np.sort_complex(fb.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(lin.A - Bu @ fb.K)), rtol=1e-9)
    sys = fb.closed_loop()
    assert sys.state_labels == list(lin.states)
    assert sys.input_labels == [i for i in lin.inputs if i not in fb.inputs]
    assert sys.output_labels == list(lin.states) + list(fb.inputs)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(sys.A)),
                               np.sort_complex(fb.eigenvalues), rtol=1e-9)
    assert fb.gain("M", "th2") == fb.K[0, lin.states.index("th2")]
    assert fb.as_dict()["M"]["th2"] == fb.gain("M", "th2")


def test_lqr_bryson_defaults_and_overrides(lin4):
    fb = ct.lqr(lin4)
    np.testing.assert_allclose(np.diag(fb.Q), [1 / MAX_DEVIATION[s] ** 2 for s in lin4.states])
    np.testing.assert_allclose(np.diag(fb.R), [1 / MAX_DEVIATION["M"] ** 2,
                                               1 / MAX_DEVIATION["F"] ** 2])
    tight = ct.lqr(lin4, max_states={"th2": 0.005})
    assert tight.Q[2, 2] == pytest.approx(1 / 0.005**2)
    assert abs(tight.gain("M", "th2")) > abs(fb.gain("M", "th2"))
    # scaling is exact: an explicit Q, R gives the same gain whatever the scaling
    other = ct.lqr(lin4, Q=fb.Q, R=fb.R, max_states={s: 1.0 for s in lin4.states},
                   max_inputs={"M": 1.0, "F": 1.0})
    np.testing.assert_allclose(other.K, fb.K, rtol=1e-6)


def test_lqr_on_named_statespace_equals_linear_model(lin3):
    fb = ct.lqr(lin3)
    fb_ss = ct.lqr(lin3.ss(inputs=["Fw1", "Fw2", "M"]), inputs="M", Q=fb.Q, R=fb.R)
    np.testing.assert_allclose(fb_ss.K, fb.K, rtol=1e-10)


def test_lqr_input_without_effect(lin3):
    """With the telescope locked F has a zero column of B: dropped by default, refused if asked."""
    assert ct.lqr(lin3).inputs == ("M",)
    with pytest.raises(ValueError, match=r"\['F'\] have no effect"):
        ct.lqr(lin3, inputs=("M", "F"))


def test_lqr_bad_arguments(lin4):
    n = 2 * lin4.n
    with pytest.raises(ValueError, match="unknown input"):
        ct.lqr(lin4, inputs=("M", "T"))
    with pytest.raises(ValueError, match=r"Q must have shape \(8, 8\)"):
        ct.lqr(lin4, Q=np.eye(3))
    with pytest.raises(ValueError, match="Q must be symmetric"):
        ct.lqr(lin4, Q=np.eye(n) + np.triu(np.ones((n, n)), 1))
    with pytest.raises(ValueError, match="Q must be symmetric positive semidefinite"):
        ct.lqr(lin4, Q=-np.eye(n))
    with pytest.raises(ValueError, match="R must be symmetric positive definite"):
        ct.lqr(lin4, R=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="Q contains non-finite"):
        ct.lqr(lin4, Q=np.full((n, n), np.nan))
    with pytest.raises(ValueError, match="unknown max_states"):
        ct.lqr(lin4, max_states={"th9": 1.0})
    with pytest.raises(ValueError, match="max deviation"):
        ct.lqr(lin4, max_inputs={"M": -1.0})
    with pytest.raises(TypeError):
        ct.lqr(lin4, wieghts=1)  # unknown keyword rejected
    with pytest.raises(TypeError, match="LinearModel or a control.StateSpace"):
        ct.lqr(np.eye(2))


def test_lqr_not_stabilizable():
    # two decoupled oscillators, one unstable, the input acts on the stable one only
    A = np.array([[0, 1, 0, 0], [-1, -1, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0.0]])
    B = np.array([[0], [1.0], [0], [0]])
    sys = control.ss(A, B, np.eye(4), 0, states=["a", "a_dot", "b", "b_dot"], inputs=["u"],
                     outputs=["a", "a_dot", "b", "b_dot"])
    with pytest.raises(ValueError, match="not stabilizable"):
        ct.lqr(sys, "u")


# ----------------------------------------------------------------------------- pole placement
def test_place_poles(lin4):
    poles = [-0.3 + 0.3j, -0.3 - 0.3j, -0.6 + 1j, -0.6 - 1j, -0.8 + 1.2j, -0.8 - 1.2j,
             -1.2 + 2j, -1.2 - 2j]
    fb = ct.place_poles(lin4, poles)
    np.testing.assert_allclose(np.sort_complex(fb.eigenvalues), np.sort_complex(poles),
                               rtol=1e-6)
    Bu = lin4.B[:, [2, 3]]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(lin4.A - Bu @ fb.K)),
                               np.sort_complex(poles), rtol=1e-6)


def test_place_poles_rejects(lin4, upright):
    good = [-1, -2, -3, -4, -5, -6, -7, -8]
    with pytest.raises(ValueError, match="must be 8 values"):
        ct.place_poles(lin4, good[:7])
    with pytest.raises(ValueError, match="conjugate pairs"):
        ct.place_poles(lin4, [-1 + 1j] + good[1:])
    with pytest.raises(ValueError, match="negative real parts"):
        ct.place_poles(lin4, [0.5] + good[1:])
    # upright pose: M (a torque between boat and arm) cannot move the heave mode
    with pytest.raises(ValueError, match=r"not controllable.*rank 4 of 6"):
        ct.place_poles(upright, [-1, -2, -3, -4, -5, -6], inputs="M")


# ----------------------------------------------------------------------------- observers
@pytest.mark.parametrize("which", ["lin3", "lin4"])
def test_kalman_crane(which, request):
    lin = request.getfixturevalue(which)
    ob = ct.kalman(lin, outputs=("y1", "th1", "th2"), disturbances=("Fw1", "Fw2"))
    assert ob.L.shape == (2 * lin.n, 3) and ob.outputs == ("y1", "th1", "th2")
    np.testing.assert_array_equal(ob.G, lin.B[:, :2])
    assert ob.info["riccati_residual"] < 1e-9
    C = lin.output_matrix(["y1", "th1", "th2"])
    np.testing.assert_allclose(ob.L, ob.P @ C.T @ np.linalg.inv(ob.Rn), rtol=1e-7,
                               atol=1e-9 * np.abs(ob.L).max())
    assert ob.eigenvalues.real.max() < 0
    np.testing.assert_allclose(np.sort_complex(ob.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(lin.A - ob.L @ C)), rtol=1e-9)
    est = ob.estimator()
    assert est.input_labels[-3:] == ["y1", "th1", "th2"]
    assert est.output_labels[0] == "y1_hat"


def test_kalman_rejects(lin4, upright):
    with pytest.raises(ValueError, match="unknown output"):
        ct.kalman(lin4, outputs=("y1", "zz"))
    with pytest.raises(ValueError, match="unknown disturbance input"):
        ct.kalman(lin4, disturbances=("Fw3",))
    with pytest.raises(ValueError, match="Rn must be symmetric positive definite"):
        ct.kalman(lin4, Rn=np.zeros(3))
    with pytest.raises(ValueError, match=r"Qn must have shape \(2, 2\)"):
        ct.kalman(lin4, Qn=np.eye(3))
    # upright pose: heave alone does not see the arm and pitch
    with pytest.raises(ValueError, match=r"not observable.*rank 2 of 6"):
        ct.kalman(upright, outputs=("y1",))
    with pytest.raises(ValueError, match=r"not observable.*rank 2 of 6"):
        ct.luenberger(upright, ("y1",), [-1, -2, -3, -4, -5, -6])


def test_luenberger_by_duality(lin4):
    poles = [-1, -1.5, -2, -2.5, -3 + 1j, -3 - 1j, -4, -5]
    ob = ct.luenberger(lin4, ("y1", "th1", "th2"), poles)
    C = lin4.output_matrix(["y1", "th1", "th2"])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(lin4.A - ob.L @ C)),
                               np.sort_complex(poles), rtol=1e-6)
    assert ob.P is None and ob.method == "luenberger"


# ----------------------------------------------------------------------------- LQG
@pytest.mark.parametrize("which", ["lin3", "lin4"])
def test_lqg_separation_principle(which, request):
    lin = request.getfixturevalue(which)
    c = ct.lqg(lin, outputs=("y1", "th1", "th2"))
    assert c.controller.input_labels == ["y1", "th1", "th2"]
    assert c.controller.output_labels == list(c.regulator.inputs)
    loop = c.closed_loop()
    assert loop.input_labels == ["Fw1", "Fw2"] + (["F"] if which == "lin3" else [])
    eig = np.sort_complex(np.linalg.eigvals(loop.A))
    union = np.sort_complex(np.concatenate([c.regulator.eigenvalues, c.observer.eigenvalues]))
    np.testing.assert_allclose(eig, union, rtol=1e-8, atol=1e-10)
    # the interconnection agrees with the closed loop written out by hand
    K, L, C = c.regulator.K, c.observer.L, c.observer.C
    Bu = c.regulator.B_u
    A_hand = np.block([[lin.A, -Bu @ K], [L @ C, lin.A - Bu @ K - L @ C]])
    np.testing.assert_allclose(loop.A, A_hand, rtol=1e-12, atol=1e-12 * np.abs(A_hand).max())


def test_lqg_closed_loop_names(lin4):
    c = ct.lqg(lin4)
    loop = c.closed_loop(outputs=("yP", "th1", "M"))
    assert loop.output_labels == ["yP", "th1", "M"]
    assert loop.input_labels == ["Fw1", "Fw2"]
    with pytest.raises(ValueError, match="driven by the controller"):
        c.closed_loop(disturbances=("Fw1", "M"))


# ----------------------------------------------------------------------------- LMIs
@pytest.mark.parametrize("which", ["lin3", "lin4"])
def test_lmi_decay_rate(which, request):
    lin = request.getfixturevalue(which)
    alpha = 0.3
    fb = ct.lmi_decay(lin, alpha)
    # CLARABEL's status is "optimal" or "optimal_inaccurate" depending on the BLAS
    # kernel; either is returned only with a verified certificate
    assert fb.info["status"] in ACCEPTED_STATUSES
    assert fb.info["certificate_residual"] <= CERTIFICATE_RTOL
    assert fb.info["certified_alpha"] >= alpha
    # the returned P certifies the rate, checked here in SI units independently of the
    # design's own check: P > 0 and A_cl^T P + P A_cl + 2 alpha P <= 0
    Acl = fb.A_cl
    W = Acl.T @ fb.P + fb.P @ Acl + 2 * alpha * fb.P
    d = 1 / np.sqrt(np.diag(fb.P))
    assert np.linalg.eigvalsh(fb.P * np.outer(d, d)).min() > 0
    worst = np.linalg.eigvalsh(W * np.outer(d, d)).max()
    assert worst <= 0, (
        f"lambda_max = {worst:.3g}: the LMI is posed at alpha + 1e-5, which leaves about "
        "-5e-6 here; rounding of W in this scaling is ~1e-13")
    # so the rate holds: the eigenvalue error is ~eps ||A_cl|| cond(V) < 1e-12 (cond(V)
    # ~50), far below the ~1e-5 the back-off leaves
    assert fb.eigenvalues.real.max() <= -alpha + 1e-10
    # the gain bound: [[kappa I, Y], [Y^T, X]] >= 0 holds to CERTIFICATE_RTOL relative
    assert fb.info["scaled_gain_norm"] <= np.sqrt(fb.info["kappa"]) * (1 + 1e-6)


def test_lmi_decay_never_returns_a_gain_that_misses_the_rate(lin3):
    """Without the gain bound, or with SCS (seen to report "optimal" with a gain that
    misses the rate), the result is checked: a returned gain always meets alpha."""
    alpha = 0.3
    free = ct.lmi_decay(lin3, alpha, minimize_gain=False)
    assert free.eigenvalues.real.max() <= -alpha + 1e-6 and free.info["kappa"] is None
    try:
        scs = ct.lmi_decay(lin3, alpha, solver="SCS")
    except ConvergenceError as exc:
        assert "closed loop" in str(exc) or "status" in str(exc)
    else:
        assert scs.eigenvalues.real.max() <= -alpha + 1e-6


def test_lmi_decay_infeasible(upright):
    """The heave mode at -0.7 cannot be moved by M at the upright pose: alpha = 1 fails."""
    assert ct.lmi_decay(upright, 0.5, "M").eigenvalues.real.max() <= -0.5 + 1e-6
    with pytest.raises(ConvergenceError, match="status"):
        ct.lmi_decay(upright, 1.0, "M")
    with pytest.raises(ValueError, match="alpha"):
        ct.lmi_decay(upright, -1.0, "M")


def test_peak_gain_closed_form():
    z = 0.1  # 1 / (s^2 + 2 z s + 1): peak 1 / (2 z sqrt(1 - z^2)) at sqrt(1 - 2 z^2)
    sys = control.ss(control.tf([1], [1, 2 * z, 1]))
    peak, w = ct.peak_gain(sys)
    assert peak == pytest.approx(1 / (2 * z * np.sqrt(1 - z**2)), rel=1e-9)
    assert w == pytest.approx(np.sqrt(1 - 2 * z**2), rel=1e-4)


@pytest.mark.parametrize("which", ["lin3", "lin4"])
def test_hinf_state_feedback_gamma(which, request):
    from crane_lti.controllers.lmi import hamiltonian_bound

    lin = request.getfixturevalue(which)
    h = ct.hinf_state_feedback(lin, disturbances=("Fw1", "Fw2"), performance=("yP", "th1"))
    assert h.eigenvalues.real.max() < 0
    assert h.info["status"] in ACCEPTED_STATUSES
    assert h.info["certificate_residual"] <= CERTIFICATE_RTOL
    T = h.performance_loop()
    assert T.input_labels == ["Fw1", "Fw2"]
    peak, _ = ct.peak_gain(T, n_points=4000)
    # achieved norm: at most gamma, and the LMI bound is tight (state feedback)
    assert peak <= h.gamma * (1 + 1e-6)
    assert peak >= h.gamma * (1 - 1e-3)
    assert peak == pytest.approx(h.peak, rel=1e-6)
    assert hamiltonian_bound(T.A, T.B, T.C, h.gamma * 1.001)
    assert not hamiltonian_bound(T.A, T.B, T.C, peak * 0.999)
    # python-control's own frequency response agrees at the peak frequency
    sv = control.singular_values_response(T, [h.peak_frequency]).magnitude.max()
    assert sv == pytest.approx(h.peak, rel=1e-9)
    # feedback helps: the open loop (K = 0) has a larger norm
    Cz = T.C[: len(h.performance)]
    open_peak, _ = ct.peak_gain((lin.A, T.B, Cz, np.zeros((Cz.shape[0], 2))))
    assert open_peak > 1.5 * h.gamma


def test_hinf_rejects(lin4):
    with pytest.raises(ValueError, match="both actuated and a disturbance"):
        ct.hinf_state_feedback(lin4, disturbances=("Fw1", "M"), inputs=("M",))
    with pytest.raises(ValueError, match="unknown performance output"):
        ct.hinf_state_feedback(lin4, performance=("yQ",))
    with pytest.raises(ValueError, match="input_weight"):
        ct.hinf_state_feedback(lin4, input_weight=0.0)


# ------------------------------------------------------------------ nonlinear closed loop
def test_nonlinear_closed_loop_pulse_settles_back(crane4):
    model, eq, lin = crane4
    assert eq.stable and eq["th2"] == pytest.approx(-0.0552, abs=1e-3)
    fb = ct.lqr(lin)
    x0 = lin.x0()
    pulse = {"Fw1": lambda t: 2e5 * (t < 5.0), "Fw2": lambda t: -2e5 * (t < 5.0)}
    r = simulate_closed_loop(model, fb, x0, (0.0, 80.0), pulse,
                                t_eval=np.linspace(0, 80, 161))
    dev = np.abs(r.x - x0) / np.array([MAX_DEVIATION[s] for s in lin.states])
    assert dev.max() > 1e-3  # the pulse does move the crane
    assert dev[-1].max() < 1e-6 * dev.max() + 1e-9  # and it settles back
    assert r.input("Fw1")[0] == 2e5 and r.input("Fw1")[-1] == 0.0


def test_nonlinear_and_linear_closed_loops_agree(crane4):
    """Step of the wave forces (1e5 N, 1% of the buoyancy scale): within 1% of the swing."""
    model, eq, lin = crane4
    fb = ct.lqr(lin)
    x0 = lin.x0()
    t = np.linspace(0, 40, 401)
    step = np.array([1e5, 0.5e5])
    r = simulate_closed_loop(model, fb, x0, (0, 40), {"Fw1": step[0], "Fw2": step[1]},
                                t_eval=t)
    lin_resp = control.forced_response(fb.closed_loop(disturbances=("Fw1", "Fw2")), t,
                                       np.repeat(step[:, None], t.size, axis=1))
    dx_lin = lin_resp.states.T
    dx = r.x - x0
    swing = np.abs(dx_lin).max(axis=0)
    assert np.all(np.abs(dx - dx_lin).max(axis=0) <= 1e-2 * swing)
    # steady state: -(A - B K)^-1 B_d d
    ss = -np.linalg.solve(fb.A_cl, lin.B[:, :2] @ step)
    np.testing.assert_allclose(dx[-1], ss, rtol=2e-2, atol=1e-3 * swing.max())
    # initial perturbation of the arm angle by 2 mrad
    x1 = x0.copy()
    x1[lin.states.index("th2")] += 2e-3
    r1 = simulate_closed_loop(model, fb, x1, (0, 40), t_eval=t)
    ini = control.initial_response(fb.closed_loop(disturbances=("Fw1", "Fw2")), t, x1 - x0)
    swing1 = np.abs(ini.states.T).max(axis=0)
    assert np.all(np.abs(r1.x - x0 - ini.states.T).max(axis=0) <= 1e-2 * swing1)


def test_simulation_of_the_linear_plant_matches_the_linear_closed_loop(lin4):
    """The loop itself (no nonlinearity): LinearPlant under the feedback = forced_response."""
    fb = ct.lqr(lin4)
    t = np.linspace(0, 30, 301)
    x1 = lin4.x0()
    x1[lin4.states.index("th1")] += 1e-3
    r = simulate_closed_loop(lin4.plant(), fb, x1, (0, 30), {"Fw2": 2e5}, t_eval=t,
                                rtol=1e-10, atol=1e-12)
    ref = control.forced_response(fb.closed_loop(disturbances=("Fw1", "Fw2")), t,
                                  np.vstack([np.zeros(t.size), np.full(t.size, 2e5)]),
                                  X0=x1 - lin4.x0())
    dx = ref.states.T
    assert np.abs(r.x - lin4.x0() - dx).max(axis=0).max() <= 1e-6 * np.abs(dx).max()
    # the inputs recorded are those applied: u0 - K (x - x0) plus the disturbance
    np.testing.assert_allclose(r.input("M"), lin4.u0[2] - (r.x - lin4.x0()) @ fb.K[0],
                               rtol=1e-12, atol=1e-6)


def test_nonlinear_lqg_matches_linear_lqg(crane4):
    """LQG (measuring y1, th1, th2) on the nonlinear model against the linear loop."""
    model, _, lin = crane4
    c = ct.lqg(lin, outputs=("y1", "th1", "th2"))
    t = np.linspace(0, 60, 301)
    x1 = lin.x0()
    x1[lin.states.index("th2")] += 2e-3
    r = simulate_closed_loop(model, c, x1, (0, 60), {"Fw1": 5e4}, t_eval=t)
    loop = c.closed_loop(disturbances=("Fw1", "Fw2"))
    ref = control.forced_response(loop, t, np.vstack([np.full(t.size, 5e4), np.zeros(t.size)]),
                                  X0=np.concatenate([x1 - lin.x0(), np.zeros(2 * lin.n)]))
    n = 2 * lin.n
    dx_lin, xh_lin = ref.states[:n].T, ref.states[n:].T
    swing = np.abs(dx_lin).max(axis=0)
    assert np.all(np.abs(r.x - lin.x0() - dx_lin).max(axis=0) <= 2e-2 * swing)
    assert np.abs(r.x_hat - xh_lin).max() <= 2e-2 * np.abs(xh_lin).max()


def test_affine_linearization_refused():
    model = CraneModel(lock_s=20.0)
    lin = linearize(model, [0.0, 0.0, 0.3], affine=True)
    with pytest.raises(ValueError, match="nonzero drift"):
        ct.lqr(lin)


def test_trimmed_pose_with_saturation():
    """LQR at a trimmed pose (u0 != 0), saturated torque: returns to the pose."""
    model = CraneModel()
    tr = trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    lin = linearize(model, tr.q, tr.u)
    fb = ct.lqr(lin)
    x1 = lin.x0()
    x1[lin.states.index("th2")] += 0.01
    u0 = tr.u[2]
    lo, hi = u0 - 2e6, u0 + 2e6  # the unsaturated feedback would ask for about -4e6
    r = simulate_closed_loop(model, fb, x1, (0, 60), saturation={"M": (lo, hi)},
                                t_eval=np.linspace(0, 60, 121))
    M = r.input("M")
    assert np.all((M >= lo) & (M <= hi))
    assert M[0] == lo  # the limit was active
    assert abs(r.state("th2")[-1] - 0.3) < 1e-5
    assert r.input("M")[-1] == pytest.approx(u0, rel=1e-4)


def test_simulate_closed_loop_rejects(lin3, lin4, crane4):
    model, _, _ = crane4
    fb3 = ct.lqr(lin3)
    fb4 = ct.lqr(lin4)
    with pytest.raises(ValueError, match="do not match"):
        simulate_closed_loop(model, fb3, lin4.x0(), (0, 1))
    with pytest.raises(ValueError, match="unknown disturbance input"):
        simulate_closed_loop(model, fb4, lin4.x0(), (0, 1), {"Fw9": 1.0})
    with pytest.raises(ValueError, match="unknown actuated input"):
        simulate_closed_loop(model, fb4, lin4.x0(), (0, 1), saturation={"Fw1": 1.0})
    with pytest.raises(ValueError, match="t_span"):
        simulate_closed_loop(model, fb4, lin4.x0(), (1, 0))
    with pytest.raises(ValueError, match="x0"):
        simulate_closed_loop(model, fb4, lin4.x0()[:3], (0, 1))


# ----------------------------------------------------------------------------- docs
def _public():
    for name in ct.__all__:
        obj = getattr(ct, name)
        if inspect.isfunction(obj):
            yield name, obj, obj
        elif inspect.isclass(obj):
            for mname, meth in vars(obj).items():
                if not mname.startswith("_") and inspect.isfunction(meth):
                    yield f"{name}.{mname}", meth, meth


@pytest.mark.parametrize("name,owner,func", list(_public()), ids=[c[0] for c in _public()])
def test_controllers_documented(name, owner, func):
    doc = inspect.getdoc(owner) or ""
    assert doc, f"{name} has no docstring"
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name}: parameters not documented: {missing}"
