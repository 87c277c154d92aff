"""Closed-loop analysis: loops of plants and controllers, FRFs, S and T, margins."""

import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.analysis.frequency import frf
from crane_lti.analysis.modal import DiscreteEigenAnalysis, eigen_analysis
from crane_lti.controllers import LinearController, lqg, lqr
from crane_lti.controllers.loops import closed_loop, feedback_loop
from crane_lti.controllers.margins import balanced_realization, balancing_scale

TS = 0.1
MEAS = ("y1", "th1", "th2", "s", "y1_dot", "th1_dot", "th2_dot", "s_dot")


@pytest.fixture(scope="module")
def lin():
    """The crane at the compensation pose th2 = 0.3, s = 22 (trimmed M, F)."""
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    return cl.linearize(model, tr.q, tr.u)


def _dlqr(lin, Ts=TS):
    Pd = control.sample_system(lin.ss(["M", "F"]), Ts, "zoh")
    Tx = np.array([0.5, 0.02, 0.05, 0.5] * 2)
    K, _, _ = control.dlqr(Pd.A, Pd.B, np.diag(Tx**-2), np.diag([2e7**-2, 1e6**-2]))
    return K


@pytest.fixture(scope="module")
def dlqr_controller(lin):
    K = _dlqr(lin)
    return LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 8)), C=np.zeros((2, 0)),
                            Dy=-K, Ts=TS, measured=MEAS, commands=("M", "F"),
                            y_op=lin.x0(), u_op=lin.u0[2:])


@pytest.fixture(scope="module")
def dynamic_controller(lin):
    """A discrete controller with states and applied-command feedback (Bu, Du != 0)."""
    rng = np.random.default_rng(3)
    K = _dlqr(lin)
    A = np.diag([0.5, -0.3])
    By = 1e-3 * rng.standard_normal((2, 8))
    Bu = 1e-9 * rng.standard_normal((2, 2))
    C = 1e5 * rng.standard_normal((2, 2))
    Du = np.array([[0.1, 0.02], [-0.05, 0.2]])
    return LinearController(A=A, By=By, Bu=Bu, C=C, Dy=-K, Du=Du, Ts=TS, measured=MEAS,
                            commands=("M", "F"), y_op=lin.x0(), u_op=lin.u0[2:])


def _match(a, b):
    """Largest distance of a greedy matching of two eigenvalue sets."""
    a, err = list(np.asarray(a, dtype=complex)), 0.0
    assert len(a) == len(b)
    for z in np.asarray(b, dtype=complex):
        k = int(np.argmin(np.abs(np.array(a) - z)))
        err = max(err, abs(a.pop(k) - z))
    return err


def _rel(H, G):
    return np.max(np.abs(H - G)) / np.max(np.abs(G))


def _by_interconnect(lin, ctrl, delay, lag):
    """The sampled loop assembled by python-control from named blocks (independent)."""
    n = lin.ss().nstates
    plant = lin.ss(["Fw1", "Fw2", "M", "F"], list(MEAS) + ["xP", "yP"])
    A, B, C, D = (np.asarray(getattr(plant, k)) for k in "ABCD")
    states = list(plant.state_labels)
    if lag is not None:
        A = np.block([[A, B[:, 2:]], [np.zeros((2, n)), -np.eye(2) / lag]])
        B = np.block([[B[:, :2], np.zeros((n, 2))], [np.zeros((2, 2)), np.eye(2) / lag]])
        C = np.hstack([C, np.zeros((C.shape[0], 2))])
        states += ["M_act", "F_act"]
    pc = control.ss(A, B, C, D, inputs=["Fw1", "Fw2", "v_M", "v_F"],
                    outputs=list(plant.output_labels), states=states, name="P")
    pd = control.sample_system(pc, TS, "zoh", name="Pd")
    noisy = control.ss([], [], [], np.hstack([np.eye(8), np.eye(8)]), TS,
                       inputs=list(MEAS) + [f"{m}_noise" for m in MEAS],
                       outputs=[f"{m}_meas" for m in MEAS], name="noise")
    k = ctrl.ss()
    K = control.ss(k.A, k.B, k.C, k.D, TS, inputs=[f"{m}_meas" for m in MEAS]
                   + ["a_M", "a_F"], outputs=["c_M", "c_F"], name="K")
    z1 = control.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)), TS,
                    inputs=["v_M", "v_F"], outputs=["a_M", "a_F"], name="memory")
    blocks = [pd, noisy, K, z1]
    if delay:  # a shift register of delay samples: c[k] reaches v at k + delay
        Ad = np.eye(2 * delay, k=-2)
        Bd, Cd = np.eye(2 * delay, 2), np.eye(2, 2 * delay, k=2 * delay - 2)
        blocks.append(control.ss(Ad, Bd, Cd, np.zeros((2, 2)), TS, inputs=["c_M", "c_F"],
                                 outputs=["v_M", "v_F"], name="delay"))
    else:
        blocks.append(control.ss([], [], [], np.eye(2), TS, inputs=["c_M", "c_F"],
                                 outputs=["v_M", "v_F"], name="hold"))
    return control.interconnect(
        blocks, inplist=["Fw1", "Fw2"] + [f"{m}_noise" for m in MEAS],
        outlist=["xP", "yP", "v_M", "v_F"], check_unused=False)


# ---------------------------------------------------------------- eigen_analysis, frf
def test_eigen_analysis_of_a_sampled_system_maps_back_to_the_continuous_poles(lin):
    ct = lin.ss(["M"], ["y1"])
    ea_c = eigen_analysis(ct)
    ea_d = eigen_analysis(control.sample_system(ct, TS, "zoh"))
    assert isinstance(ea_d, DiscreteEigenAnalysis)
    assert not isinstance(ea_c, DiscreteEigenAnalysis)
    # z = exp(lambda Ts): wn and zeta of ln(z)/Ts are those of the continuous poles
    np.testing.assert_allclose(ea_d.wn, ea_c.wn, rtol=1e-9)
    np.testing.assert_allclose(ea_d.zeta, ea_c.zeta, rtol=1e-7)
    np.testing.assert_allclose(ea_d.magnitude, np.exp(ea_c.eigenvalues.real * TS),
                               rtol=1e-12)
    np.testing.assert_allclose(ea_d.s, ea_c.eigenvalues, rtol=1e-9)
    assert ea_c.stable and ea_d.stable
    assert ea_c.coords == tuple(ct.state_labels)
    assert "|z|" in ea_d.table() and "dt = 0.1 s" in ea_d.table()


def test_eigen_analysis_of_a_linear_model_equals_its_state_space(lin):
    a, b = eigen_analysis(lin), eigen_analysis(lin.ss())
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-12)
    # a StateSpace's shapes are whole eigenvectors, normalized over all states
    A = lin.ss().A
    assert np.max(np.abs(A @ b.shapes - b.shapes * b.eigenvalues)) < 1e-9
    assert np.allclose(np.abs(b.shapes).max(axis=0), 1.0)
    assert b.shapes.shape == (2 * lin.n, 2 * lin.n) and b.coords == lin.states


def test_discrete_verdict_and_pole_at_zero():
    sys = control.ss(np.diag([0.0, 0.5, -1.0]), np.ones((3, 1)), np.ones((1, 3)), 0, 0.2)
    ea = eigen_analysis(sys)
    assert ea.stability == "marginal (linearization inconclusive)"
    k = int(np.argmin(np.abs(ea.eigenvalues)))
    assert np.isinf(ea.wn[k]) and ea.zeta[k] == 1.0
    assert eigen_analysis(control.ss([[1.5]], [[1]], [[1]], 0, 0.2)).stability == "unstable"
    assert eigen_analysis(control.ss([[0.5]], [[1]], [[1]], 0, 0.2)).stable


def _assert_channels_close(H, G, rtol):
    for i in range(H.shape[0]):
        for j in range(H.shape[1]):
            scale = np.max(np.abs(G[i, j])) or 1.0
            assert np.max(np.abs(H[i, j] - G[i, j])) <= rtol * scale, (i, j)


def test_frf_of_closed_loops_equals_control_frequency_response(lin, dlqr_controller):
    w = np.logspace(-2, 1, 300)
    loops = [
        closed_loop(lin, lqr(lin)),
        closed_loop(lin, dlqr_controller),
        closed_loop(lin, dlqr_controller, delay=1, lag=0.1),
    ]
    for sys in loops:
        r = frf(sys, None, None, w)
        # python-control evaluates with slycot tb05ad on the Hessenberg form, which loses
        # digits on the badly scaled lag loop as assembled (actuator states in N next to
        # states in m): the loops are returned balanced (7e-14 here)
        ref = control.frequency_response(sys, w)
        _assert_channels_close(r.H, ref.magnitude * np.exp(1j * ref.phase), 1e-12)
        assert r.outputs == tuple(sys.output_labels) and r.system == sys.name


def test_frf_of_the_lag_loop_equals_extended_precision(lin, dlqr_controller):
    import mpmath

    sys = closed_loop(lin, dlqr_controller, delay=1, lag=0.1, noise=False)
    w = 0.3
    z = np.exp(1j * w * TS)
    n = sys.nstates
    mpmath.mp.dps = 40
    M = mpmath.matrix([[mpmath.mpc(complex(z * (i == j) - sys.A[i, j])) for j in range(n)]
                       for i in range(n)])
    X = mpmath.inverse(M) * mpmath.matrix(sys.B.tolist())
    H = mpmath.matrix(sys.C.tolist()) * X
    H = np.array([[complex(H[i, j]) for j in range(sys.ninputs)]
                  for i in range(sys.noutputs)]) + sys.D
    _assert_channels_close(frf(sys, None, None, [w]).H, H[:, :, None], 1e-12)


def test_frf_state_space_rejects_bad_arguments(lin, dlqr_controller):
    sys = closed_loop(lin, dlqr_controller)
    with pytest.raises(ValueError, match="Nyquist"):
        frf(sys, "Fw1", "xP", [1.0, 40.0])
    with pytest.raises(ValueError, match="output"):
        frf(sys, "Fw1", "nope")
    with pytest.raises(ValueError, match="damped"):
        frf(sys, "Fw1", "xP", damped=False)
    with pytest.raises(TypeError, match="StateSpace"):
        eigen_analysis(np.eye(2))


# ---------------------------------------------------------------- loops
def test_continuous_loops_equal_the_designs_closed_loops(lin):
    fb = lqr(lin)
    loop = closed_loop(lin, fb, noise=False)
    ref = fb.closed_loop(["Fw1", "Fw2"], ["xP", "yP", "M", "F"])
    w = np.logspace(-2, 1, 50)
    assert _rel(frf(loop, None, None, w).H, frf(ref, None, None, w).H) < 1e-10
    c = lqg(lin, outputs=("y1", "th1", "th2", "s"))
    loop = feedback_loop(lin, c, noise=False)
    ref = c.closed_loop(["Fw1", "Fw2"], ["xP", "yP", "M", "F"])
    assert _match(loop.eigen_analysis().eigenvalues, np.linalg.eigvals(ref.A)) < 1e-8
    assert _rel(frf(loop.closed_loop(), None, None, w).H, frf(ref, None, None, w).H) < 1e-9
    # separation principle: regulator and observer eigenvalues
    assert _match(loop.eigen_analysis().eigenvalues, c.eigenvalues) < 1e-6


@pytest.mark.parametrize("delay,lag", [(0, None), (1, None), (0, 0.1), (1, 0.1), (2, None),
                                       (3, 0.1), (5, None)])
def test_sampled_loop_equals_python_control_interconnect(lin, dynamic_controller, delay,
                                                         lag):
    loop = feedback_loop(lin, dynamic_controller, delay=delay, lag=lag)
    mine = loop.closed_loop()
    ref = _by_interconnect(lin, dynamic_controller, delay, lag)
    assert mine.nstates == ref.nstates
    assert _match(np.linalg.eigvals(mine.A), np.linalg.eigvals(ref.A)) < 1e-9
    w = np.logspace(-2, np.log10(0.99 * np.pi / TS), 60)
    assert _rel(frf(mine, None, None, w).H, frf(ref, None, None, w).H) < 1e-9
    assert mine.input_labels[:2] == ["Fw1", "Fw2"]
    assert mine.output_labels == ["xP", "yP", "M", "F"]
    assert mine.dt == TS


def test_dlqr_loop_eigenvalues_equal_dlqr_and_robustness_cases_are_stable(lin,
                                                                         dlqr_controller):
    Pd = control.sample_system(lin.ss(["M", "F"]), TS, "zoh")
    _, _, E = control.dlqr(Pd.A, Pd.B, np.diag(np.array([0.5, 0.02, 0.05, 0.5] * 2) ** -2),
                           np.diag([2e7**-2, 1e6**-2]))
    ea = feedback_loop(lin, dlqr_controller).eigen_analysis()
    K = -dlqr_controller.Dy
    assert _match(ea.eigenvalues, np.linalg.eigvals(Pd.A - Pd.B @ K)) < 1e-12
    assert _match(ea.eigenvalues, E) < 1e-7  # dlqr's E (from its pencil) to ~1e-8
    for delay, lag in [(1, None), (0, 0.1), (1, 0.1)]:
        assert feedback_loop(lin, dlqr_controller, delay=delay, lag=lag).eigen_analysis().stable
    # payload +-20 %: the same controller on the re-trimmed plant
    for f in (0.8, 1.2):
        model = cl.CraneModel().replace(mL=cl.CraneParams().mL * f)
        tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
        assert feedback_loop(cl.linearize(model, tr.q, tr.u),
                             dlqr_controller).eigen_analysis().stable


def test_sensitivities_add_to_identity_and_match_python_control(lin, dlqr_controller):
    for loop in (feedback_loop(lin, dlqr_controller, delay=1),
                 feedback_loop(lin, lqg(lin, outputs=("y1", "th1", "th2", "s")))):
        w = np.logspace(-3, np.log10(0.99 * np.pi / TS), 400)
        S = frf(loop.sensitivity(), None, None, w).H
        T = frf(loop.complementary_sensitivity(), None, None, w).H
        assert np.max(np.abs(S + T - np.eye(2)[:, :, None])) < 1e-10
        L = loop.loop_transfer()
        S_ref = frf(control.feedback(control.ss([], [], [], np.eye(2), L.dt), L), None, None,
                    w).H
        T_ref = frf(control.feedback(L, control.ss([], [], [], np.eye(2), L.dt)), None, None,
                    w).H
        assert _rel(S, S_ref) < 1e-8 and _rel(T, T_ref) < 1e-8
        assert loop.sensitivity().input_labels == ["M", "F"]


# ---------------------------------------------------------------- margins
def _siso(A, B, C, dt=0):
    return control.ss(A, B, C, 0, dt, inputs=["u"], outputs=["y"], states=None, name="P")


def test_margins_of_k_over_s_plus_1_cubed_equal_closed_forms():
    k = 4.0
    P = control.ss(control.tf([1], [1, 3, 3, 1]))
    P = _siso(P.A, P.B, P.C)
    K = control.ss([], [], [], [[-k]], inputs=["y"], outputs=["u"])
    loop = feedback_loop(P, K)
    m = loop.margins()
    wgc = np.sqrt(k ** (2 / 3) - 1)
    pm = 180 - 3 * np.degrees(np.arctan(wgc))
    np.testing.assert_allclose(m.gain_margin, [8 / k], rtol=1e-5)
    np.testing.assert_allclose(m.phase_crossover, [np.sqrt(3)], rtol=1e-5)
    np.testing.assert_allclose(m.gain_crossover, [wgc], rtol=1e-5)
    np.testing.assert_allclose(m.phase_margin, [pm], rtol=1e-5)
    np.testing.assert_allclose(m.delay_margin, [np.radians(pm) / wgc], rtol=1e-5)
    assert m.delay_margin_samples is None
    # disk margin (balanced, sigma = 0): alpha = 1 / max |S - 1/2| on the grid
    w = loop.default_frequencies()
    S = 1 / (1 + k / (1j * w + 1) ** 3)
    np.testing.assert_allclose(m.disk_margin, 1 / np.max(np.abs(S - 0.5)), rtol=1e-8)
    np.testing.assert_allclose(m.loop_disk_margin, [m.disk_margin], rtol=1e-8)
    np.testing.assert_allclose(m.stability_margin, [1 / np.max(np.abs(S))], rtol=1e-12)
    # sigma = 1 (python-control's skew=1) is the disk 1 / ||S||_inf
    alpha_s = control.disk_margins(loop.loop_transfer(), w, skew=1.0)[0]
    np.testing.assert_allclose(alpha_s, m.stability_margin[0], rtol=1e-8)
    assert "GM [dB]" in m.table() and "u" in m.table()


def test_disk_margin_of_an_integrator_loop_is_two():
    # L = k/s: S - 1/2 = (s - k) / (2 (s + k)) has modulus 1/2 at every frequency
    P = _siso([[0.0]], [[1.0]], [[1.0]])
    K = control.ss([], [], [], [[-3.0]], inputs=["y"], outputs=["u"])
    m = feedback_loop(P, K).margins()
    np.testing.assert_allclose(m.disk_margin, 2.0, rtol=1e-9)
    assert m.disk_gain_margin_db > 100  # [0, inf]: infinite up to rounding of 1 - alpha/2
    np.testing.assert_allclose(m.disk_phase_margin, 90.0, rtol=1e-9)
    np.testing.assert_allclose(m.phase_margin, [90.0], rtol=1e-6)
    np.testing.assert_allclose(m.gain_crossover, [3.0], rtol=1e-6)


def test_discrete_delay_margin_of_an_integrator_loop():
    # L(z) = k / (z - 1); with a one-sample delay L(z) = k / (z (z - 1))
    k, T = 0.5, 0.2
    P = _siso([[1.0]], [[1.0]], [[1.0]], dt=T)
    K = LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 1)), C=np.zeros((1, 0)),
                         Dy=[[-k]], Ts=T, measured=("y",), commands=("u",), y_op=[0.0],
                         u_op=[0.0])
    wT = 2 * np.arcsin(k / 2)  # |L| = k / (2 sin(wT/2)) = 1
    m0 = feedback_loop(P, K).margins()
    pm0 = np.pi / 2 - wT / 2
    np.testing.assert_allclose(m0.gain_crossover, [wT / T], rtol=1e-5)
    np.testing.assert_allclose(m0.phase_margin, [np.degrees(pm0)], rtol=1e-5)
    np.testing.assert_allclose(m0.delay_margin_samples, [pm0 / wT], rtol=1e-5)
    m1 = feedback_loop(P, K, delay=1).margins()
    pm1 = np.pi / 2 - 3 * wT / 2
    np.testing.assert_allclose(m1.phase_margin, [np.degrees(pm1)], rtol=1e-5)
    np.testing.assert_allclose(m1.delay_margin, [pm1 / wT * T], rtol=1e-5)
    np.testing.assert_allclose(m1.delay_margin_samples, [pm1 / wT], rtol=1e-5)
    # the delay uses up exactly one sample of the margin
    np.testing.assert_allclose(m0.delay_margin_samples - m1.delay_margin_samples, 1.0,
                               rtol=1e-5)
    # phase crossover of z^-1 k/(z-1) at wT = pi/3, where |L| = k: GM = 1/k
    np.testing.assert_allclose(m1.phase_crossover, [np.pi / 3 / T], rtol=1e-5)
    np.testing.assert_allclose(m1.gain_margin, [1 / k], rtol=1e-5)
    # closed-loop poles: z^2 - z + k = 0
    ea = feedback_loop(P, K, delay=1).eigen_analysis()
    assert _match(ea.eigenvalues, np.roots([1, -1, k])) < 1e-12
    assert "[samples]" in m1.table()


def test_crane_margins_are_consistent(lin, dlqr_controller):
    loop = feedback_loop(lin, dlqr_controller)
    m = loop.margins()
    assert m.channels == ("M", "F")
    for c, wgc, pm in zip(m.channels, m.gain_crossover, m.phase_margin, strict=True):
        Lj = frf(loop.loop_at_a_time(c), c, c, [wgc]).H[0, 0, 0]
        assert abs(abs(Lj) - 1) < 1e-4  # a gain crossover
        assert abs(180 + np.degrees(np.angle(Lj)) - pm) < 1e-2
    # a disk margin alpha guarantees the phase margin 2 atan(alpha / 2) loop by loop
    assert np.all(m.phase_margin >= np.degrees(2 * np.arctan(m.loop_disk_margin / 2)) - 1e-6)
    assert 0 < m.disk_margin <= m.loop_disk_margin.min() + 1e-9


@pytest.mark.parametrize("delay, lag", [(0, None), (1, None), (0, 0.1), (1, 0.1)])
def test_disk_margins_equal_those_of_the_exact_frequency_response(lin, dlqr_controller,
                                                                   delay, lag):
    """The disk margins from AB13MD on ``frf`` of S - I/2 (an independent evaluation).

    python-control's frequency response of the loop as built (a lag: states in N next to
    states in m) was off by 0.7 to 30 % with a delay or a lag, by an amount that changed
    with the BLAS kernel (one-sample delay: alpha 1.2631 .. 1.2642, delay and lag 1.090
    .. 1.271); margins() evaluates the balanced realization, which agrees with frf to
    1e-12, so the margins agree to 1e-13 (seen), asserted to 1e-9.
    """
    from slycot import ab13md

    loop = feedback_loop(lin, dlqr_controller, delay=delay, lag=lag)
    w = loop.default_frequencies()
    m = loop.margins()
    Sh = np.moveaxis(frf(loop.sensitivity(), None, None, w).H, -1, 0) - 0.5 * np.eye(2)
    mu = [ab13md(Sh[i], np.array([1, 1]), np.array([2, 2]))[0] for i in range(w.size)]
    np.testing.assert_allclose(m.disk_margin, 1 / max(mu), rtol=1e-9)
    siso = [1 / np.abs(1 / (1 + frf(loop.loop_at_a_time(c), c, c, w).H[0, 0]) - 0.5).max()
            for c in loop.commands]
    np.testing.assert_allclose(m.loop_disk_margin, siso, rtol=1e-9)


# ---------------------------------------------------------------- balanced loops
@pytest.fixture(scope="module")
def compensation_loops():
    """The headline's compensation loops, built as crane_lti.cases.compensation builds them.

    The report's-waves and JONSWAP designs on their design linearization, and the
    report's-waves design with a one-sample delay and a 0.1 s actuator lag.
    """
    from crane_lti.cases.compensation_cases import (
        headline_design,
        headline_scenario,
        jonswap_design,
        report_design,
    )

    out = {}
    for waves, par in (("report", report_design()), ("jonswap", jonswap_design())):
        sc = headline_scenario(cl.CraneParams(), waves=waves, duration=60.0, parameters=par)
        d = headline_design(sc)
        out[waves] = feedback_loop(d.lin, d.linear, name=f"{waves} waves")
        if waves == "report":
            out["report delay and lag"] = feedback_loop(d.lin, d.linear, delay=1, lag=0.1,
                                                        name="report delay lag")
    return out


LOOPS = ("closed_loop", "open_loop", "loop_transfer", "sensitivity",
         "complementary_sensitivity")


def _peak_rel(H, G):
    """Largest error of each channel relative to that channel's peak."""
    return max(np.max(np.abs(H[i, j] - G[i, j])) / np.max(np.abs(G[i, j]))
               for i in range(G.shape[0]) for j in range(G.shape[1]))


@pytest.mark.parametrize("key", ["report", "jonswap", "report delay and lag"])
def test_python_control_agrees_with_the_toolbox_on_the_balanced_loops(compensation_loops,
                                                                      key):
    """python-control's own frequency_response, stability_margins (of its frequency data)
    and disk_margins of the loops as returned give the toolbox's numbers to 1e-6."""
    loop = compensation_loops[key]
    w = loop.default_frequencies()
    m = loop.margins()
    for method in LOOPS:
        G = getattr(loop, method)()
        H = frf(G, None, None, w).H
        Hp = np.asarray(control.frequency_response(G, w).complex).reshape(H.shape)
        assert _peak_rel(Hp, H) < 1e-6, method  # seen: up to 7e-8
    for i, c in enumerate(loop.commands):
        Lj = loop.loop_at_a_time(c)
        H = frf(Lj, c, c, w).H[0, 0]
        Hp = np.asarray(control.frequency_response(Lj, w).complex).ravel()
        assert np.max(np.abs(Hp - H) / np.abs(H)) < 1e-6  # every point; seen 1e-8
        gm, pm, sm, wpc, wgc, _ = control.stability_margins(control.frd(Lj, w))
        np.testing.assert_allclose([gm, pm, wpc, wgc],
                                   [m.gain_margin[i], m.phase_margin[i], m.phase_crossover[i],
                                    m.gain_crossover[i]], rtol=1e-6)
        # python-control minimizes |1 + L| between the grid points: the toolbox's value
        # on a fine grid around its grid minimum
        wf = m.stability_frequency[i] * np.linspace(0.99, 1.01, 20001)
        fine = np.abs(1 + frf(Lj, c, c, wf).H[0, 0]).min()
        np.testing.assert_allclose(sm, fine, rtol=1e-6)
        assert sm <= m.stability_margin[i] * (1 + 1e-12)
        alpha = control.disk_margins(Lj, w, skew=0.0)[0]
        np.testing.assert_allclose(alpha, m.loop_disk_margin[i], rtol=1e-12)
    alpha, dgm, dpm = control.disk_margins(loop.loop_transfer(), w, skew=0.0)
    np.testing.assert_allclose([alpha, dgm, dpm], [m.disk_margin, m.disk_gain_margin_db,
                                                   m.disk_phase_margin], rtol=1e-12)


def test_the_loops_as_assembled_fool_python_control(compensation_loops):
    """Why the loops are balanced (docs/closed_loop_analysis.md, numerical notes): the same
    evaluation of the SI-state realization is off by orders of magnitude."""
    import mpmath

    loop = compensation_loops["report"]
    w = loop.default_frequencies()
    raw = loop.loop_at_a_time("M", balanced=False)
    H = frf(loop.loop_at_a_time("M"), "M", "M", w).H[0, 0]
    Hp = np.asarray(control.frequency_response(raw, w).complex).ravel()
    k = int(np.argmax(np.abs(H)))
    assert round(np.abs(H[k]), -3) == 15000 and 0.39 < w[k] < 0.41
    assert np.abs(Hp).max() < 1e-2 * np.abs(H).max()  # seen: 0.06
    alpha = control.disk_margins(loop.loop_transfer(balanced=False), w, skew=0.0)[0]
    assert abs(alpha - loop.margins().disk_margin) > 0.1  # seen: 0.18 instead of 0.48
    # frf of the balanced loop at the peak against 40-digit arithmetic
    mpmath.mp.dps = 40
    n, z = raw.nstates, np.exp(1j * w[k] * TS)
    M = mpmath.matrix([[mpmath.mpc(complex(z * (i == j) - raw.A[i, j])) for j in range(n)]
                       for i in range(n)])
    X = mpmath.lu_solve(M, mpmath.matrix(raw.B.tolist()))
    exact = complex((mpmath.matrix(raw.C.tolist()) * X)[0, 0]) + raw.D[0, 0]
    assert abs(H[k] - exact) < 1e-9 * abs(exact)  # seen 5e-11 (as assembled: 1.4e-7)


@pytest.mark.parametrize("method", LOOPS + ("loop_at_a_time",))
def test_balanced_loops_are_the_same_loops_in_scaled_states(compensation_loops, method):
    """A diagonal similarity by powers of two: names, D, eigenvalues, responses kept."""
    loop = compensation_loops["report delay and lag"]
    args = ("F",) if method == "loop_at_a_time" else ()
    b = getattr(loop, method)(*args)
    r = getattr(loop, method)(*args, balanced=False)
    assert b.name == r.name and b.dt == r.dt
    assert (b.state_labels, b.input_labels, b.output_labels) == (
        r.state_labels, r.input_labels, r.output_labels)
    t = balancing_scale(r)
    assert np.all(np.log2(t) == np.round(np.log2(t))) and np.ptp(np.log2(t)) >= 3
    np.testing.assert_array_equal(b.A, r.A * t[None, :] / t[:, None])
    np.testing.assert_array_equal(b.B, r.B / t[:, None])
    np.testing.assert_array_equal(b.C, r.C * t[None, :])
    np.testing.assert_array_equal(b.D, r.D)
    # (repeated eigenvalues, e.g. of the two lag states, move by rounding: 5e-12 seen)
    assert _match(np.linalg.eigvals(b.A), np.linalg.eigvals(r.A)) < 1e-9
    w = np.logspace(-2, np.log10(0.99 * np.pi / TS), 200)
    assert _peak_rel(frf(b, None, None, w).H, frf(r, None, None, w).H) < 1e-8


def test_balancing_a_non_square_system_and_a_static_gain():
    rng = np.random.default_rng(7)
    A = np.diag([-1.0, -2.0, -3.0])
    S = np.diag([1e-6, 1.0, 1e6])  # states in wildly different units
    A = np.linalg.inv(S) @ (A + 0.1 * rng.standard_normal((3, 3))) @ S
    sys = control.ss(A, np.linalg.inv(S) @ rng.standard_normal((3, 1)),
                     rng.standard_normal((2, 3)) @ S, np.zeros((2, 1)), name="g")
    b = balanced_realization(sys)
    assert b.name == "g_balanced" and balanced_realization(sys, name="h").name == "h"
    assert np.abs(np.log2(balancing_scale(sys))).max() > 10  # it did rescale
    assert np.abs(b.A).max() < 1e-3 * np.abs(sys.A).max()
    w = np.logspace(-2, 2, 50)
    assert _rel(frf(b, None, None, w).H, frf(sys, None, None, w).H) < 1e-12
    k = control.ss([], [], [], [[2.0]])
    assert balanced_realization(k) is k and balancing_scale(k).size == 0


# ---------------------------------------------------------------- wave response, checks
def test_wave_response_and_plots(lin, dlqr_controller):
    import matplotlib

    matplotlib.use("Agg")
    from crane_lti.plotting.linear import plot_bode

    loop = feedback_loop(lin, dlqr_controller)
    wr = loop.wave_response(np.logspace(-2, 1, 100))
    assert wr.open.inputs == ("Fw1", "Fw2") and wr.closed.outputs == ("xP", "yP")
    ol = frf(control.sample_system(lin.ss(["Fw1", "Fw2"], ["xP", "yP"]), TS, "zoh"), None,
             None, wr.open.w)
    assert _rel(wr.open.H, ol.H) < 1e-10
    assert wr.attenuation_db().shape == (2, 2, 100)
    fig = wr.plot()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "|Fw1 -> xP| [m/N]" in labels and len(fig.legends) == 1
    fig2 = plot_bode(frf(loop.closed_loop(), None, None))
    assert len(fig2.axes) == 2 * 4 * 10
    with pytest.raises(TypeError, match="responses: expected FrequencyResponse"):
        plot_bode(loop.closed_loop())


def test_feedback_loop_rejects_bad_arguments(lin, dlqr_controller):
    with pytest.raises(ValueError, match="delay must be >= 0 and <= 5, got 6"):
        feedback_loop(lin, dlqr_controller, delay=6)
    with pytest.raises(ValueError, match="delay"):
        feedback_loop(lin, lqr(lin), delay=1)
    with pytest.raises(ValueError, match="lag"):
        feedback_loop(lin, dlqr_controller, lag=0.0)
    with pytest.raises(ValueError, match="disturbance"):
        feedback_loop(lin, dlqr_controller, disturbances=["Fw3"])
    with pytest.raises(ValueError, match="driven by the controller"):
        feedback_loop(lin, dlqr_controller, disturbances=["M"])
    with pytest.raises(TypeError, match="controller"):
        feedback_loop(lin, object())
    with pytest.raises(TypeError, match="plant"):
        feedback_loop(np.eye(2), dlqr_controller)
    Pd = control.sample_system(lin.ss(), 0.2, "zoh")
    with pytest.raises(ValueError, match="sampled at"):
        feedback_loop(Pd, dlqr_controller)
    with pytest.raises(TypeError, match="bogus"):
        feedback_loop(lin, dlqr_controller, bogus=1)
    with pytest.raises(ValueError, match="channel"):
        feedback_loop(lin, dlqr_controller).loop_at_a_time("Fw1")


def test_a_sampled_plant_gives_the_same_loop(lin, dlqr_controller):
    Pd = control.sample_system(lin.ss(None, list(MEAS) + ["xP", "yP"]), TS, "zoh")
    a = closed_loop(Pd, dlqr_controller)
    b = closed_loop(lin, dlqr_controller)
    np.testing.assert_allclose(a.A, b.A, rtol=1e-12, atol=1e-12)


def test_continuous_lqr_loop_satisfies_the_kalman_inequality(lin):
    # (I + L)^H R (I + L) >= R at every frequency for an LQR loop broken at its inputs:
    # this fails for a wrong sign or a wrong break point of loop_transfer
    fb = lqr(lin)
    loop = feedback_loop(lin, fb)
    w = np.logspace(-3, 2, 500)
    L = frf(loop.loop_transfer(), None, None, w).H
    R = fb.R
    for k in range(w.size):
        RD = np.eye(2) + L[:, :, k]
        gap = np.linalg.eigvalsh(RD.conj().T @ R @ RD - R)
        assert gap.min() >= -1e-9 * np.abs(R).max()
    m = loop.margins()
    # Safonov-Athans (diagonal R): each channel tolerates gains with Re > 1/2, so the
    # Nyquist curve of every loop stays out of the unit disk around -1, PM >= 60 deg
    assert np.all(m.stability_margin >= 1 - 1e-6)
    assert np.all(m.phase_margin >= 60.0)


def test_the_documentation_example_runs_and_prints_its_numbers(capsys):
    import pathlib

    import matplotlib

    matplotlib.use("Agg")
    text = (pathlib.Path(__file__).parents[1] / "docs" / "closed_loop_analysis.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "closed_loop_analysis.md", "exec"), {})
    out = capsys.readouterr().out
    assert "max |z| = 0.977498" in out  # the damping table, as in the documentation
    assert "69.30" in out and "137.40" in out and "alpha = 1.3082" in out
    assert "no flags (closed-loop zeta >= 0.1, disk alpha >= 0.3, delay margin >= 1 sample" \
        in out
    assert "wave attenuation of 'dlqr'" in out and "Fw2 -> yP" in out
