"""Exosystem models, spectrum fitting and the regulator equations."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from crane_lti.controllers.disturbance import (
    bias,
    combine,
    fit_spectrum,
    harmonics,
    regulator_equations,
    shaping_filter,
    van_loan,
)


def jonswap(omega, Hs=2.0, Tp=10.0, gamma=3.3):
    """A small JONSWAP formula for the tests only (one-sided, m^2 s/rad)."""
    wp = 2 * np.pi / Tp
    sigma = np.where(omega <= wp, 0.07, 0.09)
    r = np.exp(-((omega - wp) ** 2) / (2 * sigma**2 * wp**2))
    S = (5 / 16) * Hs**2 * wp**4 * omega**-5.0 * np.exp(-1.25 * (wp / omega) ** 4)
    return (1 - 0.287 * np.log(gamma)) * S * gamma**r


def test_harmonics_and_bias_structure():
    exo = combine(bias(("Fw1", "Fw2")), harmonics(("Fw1",), (0.2, 0.4)))
    assert exo.signals == ("Fw1", "Fw2")
    assert exo.states == ("Fw1_bias", "Fw2_bias", "Fw1_c0", "Fw1_s0", "Fw1_c1", "Fw1_s1")
    eig = np.sort_complex(np.linalg.eigvals(exo.S))
    np.testing.assert_allclose(eig, np.sort_complex([0, 0, 0.2j, -0.2j, 0.4j, -0.4j]),
                               atol=1e-15)
    # a harmonic of amplitude a and phase phi: w(0) = (a cos phi, -a sin phi)
    a, phi, t = 3.0, 0.7, 12.3
    w0 = np.array([1.0, -2.0, a * np.cos(phi), -a * np.sin(phi), 0.0, 0.0])
    d = exo.H @ scipy.linalg.expm(exo.S * t) @ w0
    np.testing.assert_allclose(d, [1.0 + a * np.cos(0.2 * t + phi), -2.0], rtol=1e-12)
    Sd, Qd = exo.discrete(0.1)
    np.testing.assert_allclose(Sd, scipy.linalg.expm(0.1 * exo.S), rtol=1e-14)
    assert np.all(Qd == 0)


def test_van_loan_equals_the_integral():
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    Qc = np.array([[0.0, 0.0], [0.0, 1.5]])
    Ts = 0.37
    ref = scipy.integrate.quad_vec(
        lambda t: scipy.linalg.expm(A * t) @ Qc @ scipy.linalg.expm(A.T * t), 0, Ts,
        epsabs=1e-14, epsrel=1e-12)[0]
    np.testing.assert_allclose(van_loan(A, Qc, Ts), ref, rtol=1e-9, atol=1e-14)


def test_fit_recovers_a_resonator_exactly():
    k, w0, z = 2.5, 0.6, 0.15
    om = np.linspace(0.05, 3.0, 300)
    S = (k * om) ** 2 / ((w0**2 - om**2) ** 2 + (2 * z * w0 * om) ** 2) / np.pi
    fit = fit_spectrum(om, S, order=2)
    assert fit.params["k"] == pytest.approx(k, rel=1e-6)
    assert fit.params["omega"][0] == pytest.approx(w0, rel=1e-6)
    assert fit.params["zeta"][0] == pytest.approx(z, rel=1e-6)
    np.testing.assert_allclose(fit.spectrum(om), S, rtol=1e-6)


@pytest.mark.parametrize("order", [2, 4])
def test_fit_to_jonswap_and_the_variance_of_the_filter(order):
    om = np.linspace(0.2, 3.0, 400)
    fit = fit_spectrum(om, jonswap, order=order)
    assert fit.log_rms_error < (0.8 if order == 2 else 0.3)
    exo = shaping_filter(fit, ("Fw1",))
    X = scipy.linalg.solve_continuous_lyapunov(exo.S, -exo.G @ exo.intensity @ exo.G.T)
    var_model = (exo.H @ X @ exo.H.T).item()
    var_fit = scipy.integrate.quad(fit.spectrum, 0, np.inf, limit=500)[0]
    assert var_model == pytest.approx(var_fit, rel=1e-6)  # |G|^2/pi convention
    var_true = scipy.integrate.quad(jonswap, 0.1, 10.0, limit=500)[0]
    assert var_true == pytest.approx(2.0**2 / 16, rel=0.02)  # Hs = 4 sqrt(m0)
    assert var_model == pytest.approx(var_true, rel=0.15 if order == 2 else 0.03)
    wp = 2 * np.pi / 10
    assert om[np.argmax(fit.spectrum(om))] == pytest.approx(wp, rel=0.1)


def test_fourth_order_fits_jonswap_better_than_second():
    om = np.linspace(0.2, 3.0, 400)
    e2 = fit_spectrum(om, jonswap(om), order=2).log_rms_error
    e4 = fit_spectrum(om, jonswap(om), order=4).log_rms_error
    assert e4 < 0.7 * e2


def test_regulator_equations_residual_and_rejection():
    rng = np.random.default_rng(1)
    n, m, p = 4, 2, 2
    A = rng.standard_normal((n, n)) * 0.3
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    exo = combine(bias(("Fw1", "Fw2")), harmonics(("Fw1", "Fw2"), (0.2,)))
    Sd, _ = exo.discrete(0.1)
    E = rng.standard_normal((n, 2)) @ exo.H
    Pi, Gamma, res = regulator_equations(A, B, E, Sd, C)
    assert res < 1e-9
    assert np.linalg.norm(Pi @ Sd - A @ Pi - B @ Gamma - E) < 1e-9 * np.linalg.norm(E)
    assert np.linalg.norm(C @ Pi) < 1e-9 * np.linalg.norm(C) * np.linalg.norm(Pi)
    # any stabilizing K: z -> 0 for every exosystem trajectory
    import control

    K = control.dlqr(A, B, np.eye(n), np.eye(m))[0]
    x, w = np.zeros(n), rng.standard_normal(exo.n)
    for _ in range(400):
        u = Gamma @ w + K @ (Pi @ w - x)
        x, w = A @ x + B @ u + E @ w, Sd @ w
    assert np.linalg.norm(C @ x) < 1e-9 * np.linalg.norm(w)


def test_regulator_equations_reject_an_unsolvable_problem():
    # a plant zero at z = 1 (C (I - A)^-1 B = 0) cannot reject a constant
    A = np.array([[0.5, 0.0], [0.0, 0.3]])
    B = np.array([[1.0], [1.0]])
    C = np.array([[0.5, -0.7]])
    with pytest.raises(ValueError, match="transmission zero"):
        regulator_equations(A, B, np.ones((2, 1)), np.ones((1, 1)), C)
    with pytest.raises(ValueError, match="shape"):
        regulator_equations(A, B, np.ones((3, 1)), np.ones((1, 1)), C)


def test_bad_exosystem_input():
    with pytest.raises(ValueError, match="disturbance signal"):
        bias(("Fw3",))
    with pytest.raises(ValueError, match="omegas"):
        harmonics(("Fw1",), (-0.2,))
    with pytest.raises(ValueError, match="order"):
        fit_spectrum(np.linspace(0.2, 3, 50), jonswap, order=3)
    with pytest.raises(ValueError, match="omega"):
        fit_spectrum([0.3, 0.2, 0.1], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="spectrum"):
        fit_spectrum(np.linspace(0.2, 3, 50), -np.ones(50))
    with pytest.raises(TypeError, match="ShapingFit"):
        shaping_filter(None)
    with pytest.raises(ValueError, match="repeat"):
        combine(bias(("Fw1",)), bias(("Fw1",)))


def test_regulator_equations_do_not_depend_on_the_units():
    """A diagonal change of units (states over 12 decades, inputs in 1e10 units) gives
    the same solution in the new units: the equations are solved in balanced coordinates."""
    rng = np.random.default_rng(4)
    n, m = 4, 2
    A = rng.standard_normal((n, n)) * 0.3
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((m, n))
    exo = combine(bias(("Fw1", "Fw2")), harmonics(("Fw1", "Fw2"), (0.2,)))
    Sd, _ = exo.discrete(0.1)
    E = rng.standard_normal((n, 2)) @ exo.H
    Pi, Gamma, _ = regulator_equations(A, B, E, Sd, C)
    t = 10.0 ** np.linspace(-6, 6, n)  # x = t x'
    tu = 1e10                          # u = tu u'
    Pi2, Gamma2, res = regulator_equations(A / t[:, None] * t[None, :], B / t[:, None] * tu,
                                           E / t[:, None], Sd, C * t[None, :])
    assert res < 1e-9
    np.testing.assert_allclose(Pi2 * t[:, None], Pi, rtol=1e-8, atol=1e-10 * np.abs(Pi).max())
    np.testing.assert_allclose(Gamma2 * tu, Gamma, rtol=1e-8,
                               atol=1e-10 * np.abs(Gamma).max())


def test_regulator_equations_of_a_delayed_plant_with_a_stiff_input():
    """Delay states x_d+ = u next to a plant driven by B ~ 1e-10 (a command in N m): solved
    to its residual (an invariance check; the crane case that looked singular before the
    balancing is the next test)."""
    rng = np.random.default_rng(5)
    n, m = 4, 2
    A = rng.standard_normal((n, n)) * 0.3
    B = rng.standard_normal((n, m)) * 1e-10
    C = rng.standard_normal((m, n))
    Aa = np.block([[A, B], [np.zeros((m, n + m))]])
    Ba = np.vstack([np.zeros((n, m)), np.eye(m)])
    Ca = np.hstack([C, np.zeros((m, m))])
    Sd, _ = shaping_filter(fit_spectrum(np.linspace(0.2, 3.0, 200), jonswap, order=4),
                           ("Fw1",)).discrete(0.1)
    E = np.vstack([rng.standard_normal((n, Sd.shape[0])), np.zeros((m, Sd.shape[0]))])
    Pi, Gamma, res = regulator_equations(Aa, Ba, E, Sd, Ca)
    assert res < 1e-9
    scale = max(np.linalg.norm(Pi @ Sd), np.linalg.norm(Ba @ Gamma))
    assert np.linalg.norm(Pi @ Sd - Aa @ Pi - Ba @ Gamma - E) < 1e-9 * scale
    assert np.linalg.norm(Ca @ Pi) < 1e-9 * np.linalg.norm(Ca) * np.linalg.norm(Pi)


def test_jonswap_compensator_with_a_delay_in_the_design(lin_wave_trim):
    from crane_lti.controllers.compensator import design_compensator

    p = lin_wave_trim.model.params
    w = np.linspace(0.2 * 0.628, 5 * 0.628, 400)
    force = (p.kw**2 + (p.dw * w) ** 2) * jonswap(w)
    exo = combine(bias(("Fw1", "Fw2"), drift=1e5),
                  shaping_filter(fit_spectrum(w, force, order=4), ("Fw1", "Fw2")),
                  bias(("M", "F"), drift=(1e5, 1e4)))
    for delay in (0, 1):
        comp = design_compensator(lin_wave_trim, exo, delay=delay)
        assert comp.info["regulator_residual"] < 1e-9
        assert np.abs(comp.regulator.eigenvalues).max() < 1
        assert np.abs(comp.kalman.eigenvalues).max() < 1
