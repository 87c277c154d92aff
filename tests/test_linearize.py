"""Linearization: the report's matrices, exactness, and agreement with other methods."""

import control
import numpy as np
import pytest

from crane_lti import CraneModel, NotAnEquilibriumError, find_equilibria, linearize, nearest

Q_REPORT = [-0.008309, -0.057657, -0.028829]


@pytest.fixture(scope="module")
def p2():
    model = CraneModel(lock_s=20.0)
    eq = nearest(find_equilibria(model), Q_REPORT)
    return model, eq, linearize(model, eq)


def test_report_matrices_to_printed_digits(p2):
    """(2.13), (2.15), (2.23): printed with 4 decimals after scaling."""
    _, _, lin = p2
    M_rep = 1e9 * np.array(
        [[0.0320, 0.0012, 0.0725], [0.0012, 9.7625, 0.0209], [0.0725, 0.0209, 3.8090]]
    )
    D_rep = 1e10 * np.array(
        [[0.0045, -0.0013, 0], [-0.0013, 1.0350, -0.0300], [0, -0.0300, 0.0300]]
    )
    K_rep = 1e10 * np.array(
        [[0.0064, -0.0018, 0], [-0.0018, 1.2533, -0.0021], [0, -0.0021, 0.0042]]
    )
    np.testing.assert_allclose(lin.M, M_rep, atol=0.5e-4 * 1e9)
    np.testing.assert_allclose(lin.D, D_rep, atol=0.5e-4 * 1e10)
    # K22 = 1.25336e10 is printed truncated as 1.2533 (rounding gives 1.2534): one unit
    # of the last printed digit for that entry, half a unit for all others
    tol = np.full((3, 3), 0.5e-4 * 1e10)
    tol[1, 1] = 1e-4 * 1e10
    assert np.all(np.abs(lin.K - K_rep) <= tol)
    assert lin.K[1, 1] == pytest.approx(1.25336e10, abs=0.5e-5 * 1e10)
    np.testing.assert_allclose(lin.S[:, 2], [0, -1, 1], atol=1e-14)  # (2.24), input M


def test_symbolic_forms_of_the_report(p2):
    """(2.12), (2.14), (2.19)-(2.22) evaluated at the equilibrium, all entries exact."""
    model, eq, lin = p2
    p = model.params
    beta = 1e6
    y1, t1, t2 = eq.q
    M = beta * np.array(
        [
            [32, -20 * np.sin(t1), 72.5 * np.cos(t2)],
            [-20 * np.sin(t1), 9762.5, -725 * np.sin(t1 - t2)],
            [72.5 * np.cos(t2), -725 * np.sin(t1 - t2), 3809],
        ]
    )
    dw, dt, kw, k1 = p.dw, p.dt, p.kw, p.k1
    D = np.array(
        [
            [2 * dw, 10 * dw * np.sin(t1), 0],
            [10 * dw * np.sin(t1), dt + (250 + 200 * np.cos(2 * t1)) * dw, -dt],
            [0, -dt, dt],
        ]
    )
    K22 = (
        -200 * beta * np.cos(t1)
        + 400 * kw * np.cos(2 * t1)
        - 625 * k1 * np.sin(t1 - t2)
        + 10 * kw * np.cos(t1) * y1
    )
    K23 = 625 * k1 * np.sin(t1 - t2)
    K33 = -725 * beta * np.sin(t2) - 625 * k1 * np.sin(t1 - t2)
    K = np.array(
        [[2 * kw, 10 * kw * np.sin(t1), 0], [10 * kw * np.sin(t1), K22, K23], [0, K23, K33]]
    )
    np.testing.assert_allclose(lin.M, M, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(lin.D, D, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(lin.K, K, rtol=1e-10, atol=1e-3)


def test_symmetry(p2):
    _, _, lin = p2
    np.testing.assert_allclose(lin.M, lin.M.T, rtol=1e-14)
    np.testing.assert_allclose(lin.K, lin.K.T, rtol=1e-12, atol=1e-4)
    np.testing.assert_allclose(lin.D, lin.D.T, rtol=1e-14)


def test_free_s_model_matrices_symmetric_at_equilibrium():
    model = CraneModel()
    eq = nearest(
        find_equilibria(model), {"y1": Q_REPORT[0], "th1": Q_REPORT[1], "th2": Q_REPORT[2]}
    )
    lin = linearize(model, eq)
    np.testing.assert_allclose(lin.K, lin.K.T, rtol=1e-10, atol=1e-3)
    assert np.all(np.linalg.eigvalsh(lin.M) > 0)


@pytest.mark.parametrize("lock", [20.0, None])
def test_matches_central_differences(lock):
    model = CraneModel(lock_s=lock)
    rng = np.random.default_rng(3)
    n = model.n
    x0 = np.concatenate([[0.2, 0.1, 0.4, 21.0][:n], rng.normal(0, 0.1, n)])
    u0 = np.array([1e7, 2e7, 3e7, 1e6])
    lin = linearize(model, x0, u0, affine=True)
    scale = np.concatenate([np.ones(n), 0.1 * np.ones(n)])
    A_fd = np.empty((2 * n, 2 * n))
    for j in range(2 * n):
        h = 1e-5 * scale[j]
        e = np.zeros(2 * n)
        e[j] = h
        A_fd[:, j] = (model.state_derivative(x0 + e, u0) - model.state_derivative(x0 - e, u0)) / (
            2 * h
        )
    np.testing.assert_allclose(lin.A, A_fd, rtol=1e-6, atol=1e-8 * np.abs(lin.A).max())
    B_fd = np.empty((2 * n, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e3
        B_fd[:, j] = (model.state_derivative(x0, u0 + e) - model.state_derivative(x0, u0 - e)) / 2e3
    np.testing.assert_allclose(lin.B, B_fd, rtol=1e-7, atol=1e-9 * np.abs(lin.B).max())
    np.testing.assert_allclose(lin.drift, model.state_derivative(x0, u0), rtol=1e-14)


def test_matches_control_linearize(p2):
    model, eq, lin = p2
    sys = model.to_iosys()
    x0 = np.concatenate([eq.q, np.zeros(3)])
    ref = control.linearize(sys, x0, np.zeros(4), copy_names=True)
    assert list(ref.state_labels) == list(lin.states)
    # control.linearize: one-sided differences, absolute step 1e-6 -> ~1e-5 relative
    np.testing.assert_allclose(ref.A, lin.A, rtol=1e-4, atol=1e-6 * np.abs(lin.A).max())
    np.testing.assert_allclose(ref.B, lin.B, rtol=1e-3, atol=1e-6 * np.abs(lin.B).max())


def test_linear_system_linearizes_to_itself(p2):
    _, eq, lin = p2
    again = linearize(lin.plant(), lin.q0, lin.u0)
    for name in "MDKS":
        np.testing.assert_allclose(getattr(again, name), getattr(lin, name), rtol=1e-14, atol=1e-20)
    # and away from the operating point: a linear model has the same matrices everywhere
    x = np.concatenate([lin.q0 + 0.1, 0.01 * np.ones(3)])
    far = linearize(lin.plant(), x, lin.u0 + 1e6, affine=True)
    np.testing.assert_allclose(far.K, lin.K, rtol=1e-14)
    np.testing.assert_allclose(far.A, lin.A, rtol=1e-12, atol=1e-20)


def test_ss_names_and_outputs(p2):
    model, eq, lin = p2
    sys = lin.ss(inputs="M", outputs=["y1", "xP", "yP"])
    assert list(sys.input_labels) == ["M"]
    assert list(sys.output_labels) == ["y1", "xP", "yP"]
    assert list(sys.state_labels) == ["y1", "th1", "th2", "y1_dot", "th1_dot", "th2_dot"]
    # linearized xP, yP: d(position)/d(q) from the kinematics
    J = model.kin.jacobians(model.full_coordinates(eq.q), "P")[0][:, :3]
    np.testing.assert_allclose(sys.C[1:, :3], J, atol=1e-12)
    full = lin.ss()
    assert full.noutputs == 6 and full.ninputs == 4
    with pytest.raises(ValueError, match="unknown input name"):
        lin.ss(inputs="Torque")
    with pytest.raises(ValueError, match="unknown output name"):
        lin.ss(outputs="zP")


def test_rejects_non_equilibrium_and_bad_shapes():
    model = CraneModel(lock_s=20.0)
    with pytest.raises(NotAnEquilibriumError, match="not an equilibrium"):
        linearize(model, [0.1, 0.0, 0.0])
    with pytest.raises(NotAnEquilibriumError, match="nonzero rates"):
        linearize(model, [0, 0, np.pi / 2, 0, 0, 0.1])
    with pytest.raises(ValueError, match="shape"):
        linearize(model, [0.0, 0.0])
    with pytest.raises(ValueError, match="non-finite"):
        linearize(model, [np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="u0 must have shape"):
        linearize(model, [0, 0, np.pi / 2], u0=[0, 0])
    with pytest.raises(TypeError, match="model must be"):
        linearize("crane", [0, 0, 0])


def test_to_iosys_names_and_point_outputs():
    model = CraneModel()
    sys = model.to_iosys(outputs=["th2", "xP", "yP", "yH1"])
    assert list(sys.input_labels) == ["Fw1", "Fw2", "M", "F"]
    assert list(sys.state_labels)[:4] == ["y1", "th1", "th2", "s"]
    x = np.array([0.1, 0.05, 0.3, 21.0, 0, 0, 0, 0])
    y = sys.output(0.0, x, np.zeros(4))
    pos = model.kin.positions(x[:4], ["P", "H1"])
    np.testing.assert_allclose(y, [0.3, pos[0, 0], pos[0, 1], pos[1, 1]], rtol=1e-14)
    np.testing.assert_allclose(
        sys.dynamics(0.0, x, np.ones(4)), model.state_derivative(x, np.ones(4)), rtol=1e-14
    )
    with pytest.raises(ValueError, match="unknown output name"):
        model.to_iosys(outputs=["zP"])
