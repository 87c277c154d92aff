"""The LMI solves: a status is accepted only with a verified certificate (sdp.py)."""

import cvxpy as cp
import numpy as np
import pytest

import crane_lti as cl
import crane_lti.controllers as ct
from crane_lti.controllers.lmi import decay_certificate
from crane_lti.controllers.regions import decay_region, region_state_feedback
from crane_lti.controllers.sdp import (
    CERTIFICATE_RTOL,
    constraint_residual,
    solve_certified,
)
from crane_lti.errors import ConvergenceError, InfeasibleError


@pytest.fixture(scope="module")
def lin3():
    model = cl.CraneModel(lock_s=20.0)
    return cl.linearize(model, cl.solve_equilibrium(model, [-0.0083, -0.0577, -0.0288]))


def test_constraint_residual_closed_forms():
    X = cp.Variable((2, 2), symmetric=True)
    x = cp.Variable(2)
    X.value = np.diag([2.0, -1e-3])
    x.value = np.array([1.5, 0.0])
    # X >= 0: lambda_min = -1e-3 against ||X|| = 2
    assert constraint_residual(X >> 0) == pytest.approx(1e-3 / 2.0, rel=1e-12)
    # X >= I: lambda_min(X - I) = -1.001 against ||X|| + ||I|| = 3
    assert constraint_residual(X >> np.eye(2)) == pytest.approx(1.001 / 3.0, rel=1e-12)
    assert constraint_residual(X << 3 * np.eye(2)) == 0.0
    # x <= 1: violation 0.5 against max|x| + 1 = 2.5
    assert constraint_residual(x <= 1.0) == pytest.approx(0.5 / 2.5, rel=1e-12)
    assert constraint_residual(x >= -1.0) == 0.0
    X.value = None
    assert constraint_residual(X >> 0) == np.inf  # no point: nothing is certified


def test_decay_certificate_closed_form():
    """A = diag(-1, -2), K = 0: the rate proven by X = I is the slowest mode's, 1."""
    A, B = np.diag([-1.0, -2.0]), np.zeros((2, 1))
    for alpha in (0.0, 0.3, 0.99):
        assert decay_certificate(A, B, np.eye(2), np.zeros((1, 2)), alpha) == \
            pytest.approx(1.0, rel=1e-12)
    # a rate above the slowest mode is not proven; X not positive definite proves nothing
    assert decay_certificate(A, B, np.eye(2), np.zeros((1, 2)), 1.5) < 1.5
    assert decay_certificate(A, B, -np.eye(2), np.zeros((1, 2)), 0.3) == -np.inf


def _forced(monkeypatch, status, perturb):
    """Make every cvxpy solve end with ``status``, its point moved by ``perturb`` relative."""
    real = cp.Problem.solve
    rng = np.random.default_rng(0)

    def solve(self, *args, **kwargs):
        out = real(self, *args, **kwargs)
        assert self.status == "optimal" or self.status == "optimal_inaccurate"
        for v in self.variables():
            noise = rng.standard_normal(v.shape)
            if v.attributes.get("symmetric"):
                noise = noise + noise.T
            v.value = v.value + perturb * np.linalg.norm(v.value) * noise / np.linalg.norm(
                noise)
        self._status = status
        return out

    monkeypatch.setattr(cp.Problem, "solve", solve)


def _designs(lin3):
    return {
        "lmi_decay": lambda: ct.lmi_decay(lin3, 0.3),
        "hinf": lambda: ct.hinf_state_feedback(lin3, disturbances=("Fw1", "Fw2"),
                                               performance=("yP", "th1")),
        "region": lambda: region_state_feedback(lin3, decay_region(0.3)),
    }


@pytest.mark.parametrize("design", ["lmi_decay", "hinf", "region"])
def test_inaccurate_status_with_a_good_point_is_accepted(lin3, monkeypatch, design):
    _forced(monkeypatch, "optimal_inaccurate", 0.0)
    fb = _designs(lin3)[design]()
    assert fb.info["status"] == "optimal_inaccurate"
    assert fb.info["certificate_residual"] <= CERTIFICATE_RTOL
    assert fb.eigenvalues.real.max() < 0


@pytest.mark.parametrize("design", ["lmi_decay", "hinf", "region"])
@pytest.mark.parametrize("status", ["optimal_inaccurate", "optimal"])
def test_a_point_that_fails_its_certificate_raises(lin3, monkeypatch, design, status):
    """A point off by 1e-3 of its norm violates the active constraints by far more than
    CERTIFICATE_RTOL (1e-6): refused whatever the status, with the residual named."""
    _forced(monkeypatch, status, 1e-3)
    with pytest.raises(ConvergenceError, match=rf"returned status '{status}' but its "
                       r"solution fails the certificate: constraint \d+ \(PSD.*violated by "
                       r"[0-9.e+-]+ relative to its terms \(tolerance 1e-06\)"):
        _designs(lin3)[design]()


def test_other_statuses():
    x = cp.Variable()
    with pytest.raises(InfeasibleError, match="status 'infeasible'") as info:
        solve_certified(cp.Problem(cp.Minimize(x), [x >= 1, x <= 0]), "CLARABEL", None, "toy")
    assert info.value.status == "infeasible"
    with pytest.raises(ConvergenceError, match="status 'unbounded' \\(no solution to verify"):
        solve_certified(cp.Problem(cp.Minimize(x), [x <= 0]), "CLARABEL", None, "toy")
    run = solve_certified(cp.Problem(cp.Minimize(x), [x >= 1]), "CLARABEL", None, "toy")
    assert run.status == "optimal" and run.residual <= CERTIFICATE_RTOL
    assert x.value == pytest.approx(1.0, abs=1e-7)
