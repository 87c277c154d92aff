"""Discrete LQR and Kalman filter on the sampled plant (crane_lti.controllers.discrete)."""

import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers.discrete import (
    dkalman,
    dlqr,
    kalman_gains,
    named_weight,
    sample_plant,
)

MEASURED = ("y1", "th1", "th2", "s")


@pytest.fixture(scope="module")
def lin():
    model = cl.CraneModel()
    return cl.linearize(model, cl.trim(model, fixed={"th2": 0.3, "s": 22.0}))


def test_sampled_plant_is_control_sample_system(lin):
    d = sample_plant(lin, 0.1)
    ref = control.sample_system(lin.ss(), 0.1, method="zoh")
    np.testing.assert_allclose(d.A, ref.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d.B, ref.B, rtol=1e-12, atol=1e-22)
    assert d.states == lin.states and d.Ts == 0.1
    np.testing.assert_allclose(d.C(["xP", "yP"]), lin.output_matrix(["xP", "yP"]))


def test_one_sample_delay_shifts_the_response(lin):
    d0, d1 = sample_plant(lin, 0.1), sample_plant(lin, 0.1, delay=1)
    assert d1.states[-2:] == ("M_prev", "F_prev")
    cols = d0.input_columns(["M", "F"])
    u = np.zeros((30, 2))
    u[3:, 0] = 1e6
    u[7:, 1] = 1e5
    x0, x1 = np.zeros(d0.n), np.zeros(d1.n)
    z0, z1 = [], []
    for k in range(30):
        z0.append(d0.C(["xP", "yP"]) @ x0)
        z1.append(d1.C(["xP", "yP"]) @ x1)
        x0 = d0.A @ x0 + d0.B[:, cols] @ u[k]
        x1 = d1.A @ x1 + d1.B[:, cols] @ u[k]
    z0, z1 = np.array(z0), np.array(z1)
    np.testing.assert_allclose(z1[1:], z0[:-1], rtol=1e-12, atol=1e-15)
    assert np.abs(z0).max() > 1e-3


def _scalar_plant(a=-0.3, b=2.0):
    return control.ss([[a]], [[b]], [[1.0]], [[0.0]], states=["x"], inputs=["u"],
                      outputs=["x"])


def test_dlqr_equals_the_scalar_riccati_closed_form():
    a_c, b_c, Ts, q, r = -0.3, 2.0, 0.2, 3.0, 0.5
    fb = dlqr(_scalar_plant(a_c, b_c), "u", Q={"x": q}, R={"u": r}, Ts=Ts)
    a = np.exp(a_c * Ts)
    b = b_c * (a - 1) / a_c
    # b^2 P^2 + (r (1 - a^2) - q b^2) P - q r = 0, positive root
    c1 = r * (1 - a * a) - q * b * b
    P = (-c1 + np.sqrt(c1 * c1 + 4 * b * b * q * r)) / (2 * b * b)
    K = a * b * P / (r + b * b * P)
    assert fb.P[0, 0] == pytest.approx(P, rel=1e-12)
    assert fb.K[0, 0] == pytest.approx(K, rel=1e-12)
    assert fb.eigenvalues[0] == pytest.approx(a - b * K, rel=1e-12)
    K2, P2, E2 = fb
    assert K2 is fb.K


def test_dlqr_on_the_crane_agrees_with_control_dlqr(lin):
    Q = {"xP": 1 / 0.01**2, "yP": 1 / 0.01**2}
    R = {"M": 1 / 2e8**2, "F": 1 / 3e7**2}
    fb = dlqr(lin, ("M", "F"), Q, R)
    d = sample_plant(lin, 0.1)
    Cz = d.C(["xP", "yP"])
    # direct SI solve on a diagonally scaled copy of the same problem
    Tu = np.array([2e8, 3e7])
    Bs = d.B[:, d.input_columns(["M", "F"])] * Tu
    Qx = Cz.T @ np.diag([1e4, 1e4]) @ Cz
    Ks, Ps, _ = control.dlqr(d.A, Bs, 0.5 * (Qx + Qx.T), np.eye(2))
    np.testing.assert_allclose(fb.K, Ks * Tu[:, None], rtol=1e-6,
                               atol=1e-9 * np.abs(fb.K).max())
    assert np.abs(fb.eigenvalues).max() < 1
    assert fb.info["riccati_residual"] < 1e-9


def test_kalman_gain_equals_control_dlqe_and_the_forms_are_related(lin):
    noise = {"y1": 0.01, "th1": 3e-4, "th2": 1e-4, "s": 1e-3}
    kf = dkalman(lin, MEASURED, noise, {"Fw1": 1e6, "Fw2": 1e6})
    d = sample_plant(lin, 0.1)
    G = d.B[:, d.input_columns(["Fw1", "Fw2"])] * 1e6
    C = d.C(MEASURED)
    V = np.diag([0.01**2, 3e-4**2, 1e-4**2, 1e-3**2])
    # scale the reference problem (states) so that dlqe is well conditioned in SI
    Tx = np.array([0.5, 0.02, 0.05, 0.5] * 2)
    L, P, _ = control.dlqe(d.A * Tx / Tx[:, None], G / Tx[:, None], C * Tx, np.eye(2), V)
    L, P = L * Tx[:, None], P * np.outer(Tx, Tx)
    np.testing.assert_allclose(kf.L_predictor, L, rtol=1e-6, atol=1e-9 * np.abs(L).max())
    np.testing.assert_allclose(kf.P, P, rtol=1e-6, atol=1e-9 * np.abs(P).max())
    # the documented relations
    np.testing.assert_allclose(kf.L_predictor, d.A @ kf.L_filter, rtol=1e-12,
                               atol=1e-14 * np.abs(L).max())
    Lf = kf.P @ C.T @ np.linalg.inv(C @ kf.P @ C.T + V)
    np.testing.assert_allclose(kf.L_filter, Lf, rtol=1e-8, atol=1e-12 * np.abs(Lf).max())
    np.testing.assert_allclose(kf.P_filter, (np.eye(8) - Lf @ C) @ kf.P, rtol=1e-8,
                               atol=1e-12 * np.abs(kf.P).max())
    assert kf.gain("filter") is kf.L_filter and kf.gain("predictor") is kf.L_predictor
    assert np.abs(kf.eigenvalues).max() < 1


def test_kalman_gains_scalar_closed_form():
    a, c, w, v = 0.9, 1.0, 0.5, 0.2
    kf = kalman_gains([[a]], [[1.0]], [[c]], [[w]], [[v]])
    # P = a^2 P v / (P + v) + w  ->  P^2 + (v (1 - a^2) - w) P - w v = 0
    c1 = v * (1 - a * a) - w
    P = (-c1 + np.sqrt(c1 * c1 + 4 * w * v)) / 2
    assert kf.P[0, 0] == pytest.approx(P, rel=1e-12)
    assert kf.L_filter[0, 0] == pytest.approx(P / (P + v), rel=1e-12)
    assert kf.L_predictor[0, 0] == pytest.approx(a * P / (P + v), rel=1e-12)


def test_named_weight_and_bad_input(lin):
    np.testing.assert_array_equal(named_weight({"b": 2.0}, ["a", "b"], "Q"), np.diag([0, 2.0]))
    with pytest.raises(ValueError, match="Q signal"):
        named_weight({"zz": 1.0}, ["a", "b"], "Q")
    with pytest.raises(ValueError, match="Q"):
        named_weight({"a": -1.0}, ["a", "b"], "Q")
    with pytest.raises(ValueError, match="Ts"):
        sample_plant(lin, 0.0)
    with pytest.raises(ValueError, match="delay must be >= 0 and <= 2, got 3"):
        sample_plant(lin, 0.1, delay=3)
    with pytest.raises(ValueError, match="output"):
        dlqr(lin, ("M", "F"), Q={"xQ": 1.0})
    with pytest.raises(ValueError, match="noise"):
        dkalman(lin, MEASURED, [0.01, 0.01], {"Fw1": 1e6})
    with pytest.raises(ValueError, match="form"):
        dkalman(lin, MEASURED, [0.01] * 4, {"Fw1": 1e6}).gain("current")
    with pytest.raises(TypeError):
        dlqr(lin, bogus=1)
