"""The dependent (9-coordinate) model against the reduced model and against identities."""

import numpy as np
import pytest

from crane_lti.errors import ConvergenceError
from crane_lti.models.dependent import MULTIPLIERS, DependentModel, kernel_parameters
from crane_lti.models.geometry import Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

# a deliberately odd parameter set, so that nothing can hide behind the defaults
ODD = CraneParams().replace(b=13.0, h1=4.0, h2=9.0, l1=22.0, l2=12.0, l4=6.5, mL=0.8e6,
                            J3=30e6, k2=4e6, d=2e6, dw=1e7)


def _random_states(rng, n):
    q = rng.normal(size=(n, 4)) * [1.0, 0.3, 2.0, 3.0] + [0.0, 0.0, 0.0, 20.0]
    qd = rng.normal(size=(n, 4)) * [0.5, 0.1, 0.3, 0.5]
    u = rng.normal(size=(n, 4)) * [1e8, 1e8, 1e8, 1e7]
    return q, qd, u


@pytest.fixture(params=[CraneParams(), ODD], ids=["default", "odd"])
def models(request):
    return DependentModel(request.param), CraneModel(request.param)


def _dependent_acceleration(kin: Kinematics, q, qd, qdd):
    """Accelerations of (CM1, CM2, CM3, th1, th2, th3) from a reduced motion."""
    names = ["CM1", "CM2", "CM3"]
    acc = np.einsum("...pij,...j->...pi", kin.jacobians(q, names), qdd) + kin.biases(q, qd, names)
    ang = np.stack([qdd[..., 1], qdd[..., 2], qdd[..., 2]], axis=-1)[..., None]
    return np.concatenate([acc, ang], axis=-1).reshape(q.shape[:-1] + (9,))


def test_accelerations_match_reduced_model(models):
    dm, cm = models
    q, qd, u = _random_states(np.random.default_rng(1), 20)
    x = dm.from_reduced(q, qd)
    qdd_dep, _ = dm.solve(x, u)
    qdd_red = cm.accelerations(q, qd, u)
    ref = _dependent_acceleration(cm.kin, q, qd, qdd_red)
    assert np.max(np.abs(qdd_dep - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_baumgarte_terms_vanish_on_manifold(models):
    dm, _ = models
    q, qd, u = _random_states(np.random.default_rng(2), 5)
    x = dm.from_reduced(q, qd)
    a, _ = dm.solve(x, u, 0.0, 0.0)
    b, _ = dm.solve(x, u, 10.0, 1.0)
    assert np.allclose(a, b, rtol=0, atol=1e-9 * np.max(np.abs(a)))


def test_energies_match_reduced_model(models):
    dm, cm = models
    q, qd, _ = _random_states(np.random.default_rng(3), 10)
    x = dm.from_reduced(q, qd)
    e_dep = dm.energy(x)
    e_red = cm.energy(np.concatenate([q, qd], axis=-1))
    assert np.allclose(e_dep, e_red, rtol=1e-12, atol=0)
    assert np.allclose(dm.kinetic_energy(x), cm.kinetic_energy(q, qd), rtol=1e-12)


def test_mass_matrix_entries_of_report(models):
    dm, _ = models
    p = dm.params
    th3 = 0.7
    q = np.array([0.1, -0.2, 0.05, 3.0, 20.0, 0.4, 15.0, 30.0, th3])
    M = dm.mass_matrix(q)
    assert np.allclose(M, M.T)
    # (1.22)-(1.27) with the load at P = CM3 + l4 e(th3)
    assert M[0, 0] == p.m1 and M[1, 1] == p.m1 and M[2, 2] == p.J1
    assert M[3, 3] == p.m2 and M[4, 4] == p.m2 and M[5, 5] == p.J2
    assert M[6, 6] == p.m3 + p.mL and M[7, 7] == p.m3 + p.mL
    assert np.isclose(M[8, 8], p.J3 + p.mL * p.l4**2)
    assert np.isclose(M[6, 8], -p.mL * p.l4 * np.sin(th3))
    assert np.isclose(M[7, 8], p.mL * p.l4 * np.cos(th3))
    assert np.count_nonzero(M) == 9 + 4


def test_constraint_jacobian_central_differences(models):
    dm, _ = models
    rng = np.random.default_rng(4)
    q = rng.normal(size=9) * 5
    Wt = dm.constraint_jacobian(q)
    eps = 1e-6
    fd = np.stack([(dm.constraints(q + eps * e) - dm.constraints(q - eps * e)) / (2 * eps)
                   for e in np.eye(9)], axis=1)
    assert np.max(np.abs(Wt - fd)) < 1e-7 * max(1.0, np.max(np.abs(Wt)))


def test_convective_term_exact(models):
    """hdd along q(t) = q + qd t + qdd t^2/2 equals W^T qdd + w_bar (central differences)."""
    dm, _ = models
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.normal(size=9) * 5, rng.normal(size=9), rng.normal(size=9)
    tau = 1e-3

    def h(t):
        return dm.constraints(q + qd * t + 0.5 * qdd * t**2)

    hdd_fd = (h(tau) - 2 * h(0.0) + h(-tau)) / tau**2
    hdd = dm.constraint_jacobian(q) @ qdd + dm.convective(q, qd)
    assert np.max(np.abs(hdd - hdd_fd)) < 2e-6 * max(1.0, np.max(np.abs(hdd)))  # 1.8e-7


def test_conservative_forces_are_gradient_of_potential(models):
    dm, _ = models
    rng = np.random.default_rng(6)
    q = rng.normal(size=9) * [1, 1, 0.3, 5, 5, 2, 5, 5, 2] + [0, 0, 0, 20, 20, 0, 35, 30, 0]
    f = dm.forces(q, np.zeros(9))
    grad = f["gravity"] + f["springs"]
    assert np.allclose(f["inertial"], 0.0) and np.allclose(f["dampers"], 0.0)
    eps = 1e-5
    fd = np.array([(dm.potential_energy(q + eps * e) - dm.potential_energy(q - eps * e)) / (2 * eps)
                   for e in np.eye(9)])
    assert np.max(np.abs(grad - fd)) < 1e-6 * np.max(np.abs(grad))


def test_input_and_damper_power_match_reduced_model(models):
    """Virtual work: qd_dep^T S_dep = qd_red^T S_red, and the same for the dampers."""
    dm, cm = models
    q, qd, _ = _random_states(np.random.default_rng(7), 10)
    x = dm.from_reduced(q, qd)
    p_dep = np.einsum("ti,tij->tj", x[:, 9:], dm.input_matrix(x[:, :9]))
    p_red = np.einsum("ti,tij->tj", qd, cm.input_matrix(q))
    assert np.allclose(p_dep, p_red, rtol=1e-12, atol=1e-9 * np.max(np.abs(p_red)))
    d_dep = np.einsum("ti,ti->t", x[:, 9:], dm.forces(x[:, :9], x[:, 9:])["dampers"])
    d_red = np.einsum("ti,ti->t", qd, cm.forces(q, qd)["dampers"])
    assert np.allclose(d_dep, d_red, rtol=1e-10)
    assert np.all(d_dep >= 0)  # dampers dissipate


def test_maps_round_trip(models):
    dm, _ = models
    q, qd, _ = _random_states(np.random.default_rng(8), 10)
    x = dm.from_reduced(q, qd)
    assert np.max(np.abs(dm.constraints(x[:, :9]))) < 1e-12
    hd = np.einsum("tij,tj->ti", dm.constraint_jacobian(x[:, :9]), x[:, 9:])
    assert np.max(np.abs(hd)) < 1e-12
    assert np.allclose(dm.to_reduced(x), np.concatenate([q, qd], axis=1), rtol=0, atol=1e-12)
    assert np.allclose(dm.from_reduced(dm.to_reduced(x)[:, :4], dm.to_reduced(x)[:, 4:]), x,
                       rtol=0, atol=1e-12)
    # the reduced Jacobian maps dependent rates to reduced rates
    R = dm.reduced_jacobian(x[:, :9])
    assert np.allclose(np.einsum("tij,tj->ti", R, x[:, 9:]), qd, atol=1e-12)


def test_projection(models):
    dm, _ = models
    q, qd, _ = _random_states(np.random.default_rng(9), 4)
    x = dm.from_reduced(q, qd)
    assert np.allclose(dm.project(x), x, rtol=0, atol=1e-12)  # consistent: unchanged
    noisy = x + np.random.default_rng(10).normal(size=x.shape) * 1e-3
    xp = dm.project(noisy)
    assert np.max(np.abs(dm.constraints(xp[:, :9]))) < 1e-12
    hd = np.einsum("tij,tj->ti", dm.constraint_jacobian(xp[:, :9]), xp[:, 9:])
    assert np.max(np.abs(hd)) < 1e-10
    # the velocity step is mass-orthogonal to the manifold: M dqd lies in range(W)
    for k in range(xp.shape[0]):
        Wt = dm.constraint_jacobian(xp[k, :9])
        step = dm.mass_matrix(xp[k, :9]) @ (xp[k, 9:] - noisy[k, 9:])
        coef, *_ = np.linalg.lstsq(Wt.T, step, rcond=None)
        assert np.linalg.norm(Wt.T @ coef - step) < 1e-9 * np.linalg.norm(step)
    with pytest.raises(ConvergenceError, match="projection"):
        dm.project(noisy[0], max_iter=0)


def test_kernel_parameters_follow_geometry():
    p = ODD
    v = kernel_parameters(p)
    assert v.shape == (27,)
    # changing an offset in the parameters changes the model: nothing is hard-coded
    a = DependentModel(p).mass_matrix(np.zeros(9))
    b = DependentModel(p.replace(l4=2.0)).mass_matrix(np.zeros(9))
    assert not np.allclose(a, b)


def test_names_and_bad_inputs():
    dm = DependentModel()
    assert dm.multipliers == MULTIPLIERS == (
        "lambda_x1", "lambda_Ax", "lambda_Ay", "lambda_th", "lambda_n")
    assert dm.multiplier_units == ("N", "N", "N", "N m", "N")
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 9\)"):
        dm.constraints(np.zeros(8))
    with pytest.raises(ValueError, match="x contains non-finite"):
        dm.solve(np.full(18, np.nan))
    with pytest.raises(ValueError, match="u must have shape"):
        dm.solve(np.zeros(18), np.zeros(3))
    with pytest.raises(ValueError, match="alpha"):
        dm.solve(np.zeros(18), None, alpha=-1.0)
    with pytest.raises(TypeError, match="params must be a CraneParams"):
        DependentModel({"m1": 1.0})
