"""One robust gain for the payload / rod-length polytope of the trimmed crane."""

import math

import control
import numpy as np
import pytest

from crane_lti.controllers import StateFeedback, lqr
from crane_lti.controllers.regions import decay_rate_region
from crane_lti.controllers.robust import (
    check_robust_gain,
    parameter_vertices,
    robust_region_feedback,
    trimmed_linearization,
)
from crane_lti.errors import ConvergenceError
from crane_lti.params import CraneParams

ALPHA = 0.05
TS = 0.1
RANGES = {"mL": (0.4e6, 0.6e6), "s": (18.0, 24.0)}


@pytest.fixture(scope="module")
def vertices():
    pts = parameter_vertices(RANGES)
    lins = [trimmed_linearization(CraneParams().replace(mL=p["mL"]), th2=0.3, s=p["s"])
            for p in pts]
    return pts, lins


@pytest.fixture(scope="module")
def interior():
    rng = np.random.default_rng(20261212)
    return [{"mL": float(rng.uniform(*RANGES["mL"])), "s": float(rng.uniform(*RANGES["s"]))}
            for _ in range(100)]


@pytest.fixture(scope="module")
def interior_lins(interior):
    return [trimmed_linearization(CraneParams().replace(mL=p["mL"]), th2=0.3, s=p["s"])
            for p in interior]


@pytest.fixture(scope="module")
def robust(vertices):
    return robust_region_feedback(vertices[1], decay_rate_region(ALPHA))


def test_vertices():
    pts = parameter_vertices(RANGES)
    assert len(pts) == 4
    assert {(p["mL"], p["s"]) for p in pts} == {(0.4e6, 18.0), (0.4e6, 24.0), (0.6e6, 18.0),
                                               (0.6e6, 24.0)}
    with pytest.raises(ValueError, match="low <= high"):
        parameter_vertices({"mL": (1.0, 0.0)})


def test_trimmed_linearization_is_the_pose():
    lin = trimmed_linearization(th2=0.3, s=22.0)
    assert lin.q0[2] == pytest.approx(0.3) and lin.q0[3] == pytest.approx(22.0)
    assert lin.u0[2] == pytest.approx(3.23e7, rel=2e-3)  # trim M of the scenario
    assert lin.u0[3] == pytest.approx(1.30e7, rel=5e-3)  # trim F


def test_open_loop_misses_the_decay_rate(vertices, interior_lins):
    # the open loop is stable at the nominal pose but slower than the decay rate asked
    nominal = trimmed_linearization(th2=0.3, s=22.0)
    e_nom = np.linalg.eigvals(nominal.A)
    assert e_nom.real.max() < 0
    assert e_nom.real.max() > -ALPHA
    worst_open = [np.linalg.eigvals(lin.A).real.max() for lin in vertices[1] + interior_lins]
    assert min(worst_open) > -ALPHA  # no parameter point meets it without feedback


def test_robust_gain_at_vertices(vertices, robust):
    assert len(robust.vertex_eigenvalues) == 4
    for lin, e in zip(vertices[1], robust.vertex_eigenvalues, strict=True):
        e_check = np.linalg.eigvals(lin.A - lin.B[:, 2:] @ robust.K)  # independent
        assert e_check.real.max() <= -ALPHA + 1e-7
        np.testing.assert_allclose(np.sort_complex(e_check), np.sort_complex(e), atol=1e-9)
    # one common Lyapunov matrix: A_cl^T P + P A_cl + 2 alpha P <= 0 at every vertex
    for lin in vertices[1]:
        Acl = lin.A - lin.B[:, 2:] @ robust.K
        d = 1 / np.sqrt(np.diag(robust.P))  # compare in a diagonal scaling of P
        lyap = (Acl.T @ robust.P + robust.P @ Acl + 2 * ALPHA * robust.P) * np.outer(d, d)
        assert np.linalg.eigvalsh(0.5 * (lyap + lyap.T)).max() <= 1e-8
        assert np.linalg.eigvalsh(robust.P * np.outer(d, d)).min() > 0


def test_robust_gain_at_random_interior_points(robust, interior, interior_lins):
    eigs = check_robust_gain(robust, interior)  # re-trims and re-linearizes each point
    assert len(eigs) == 100
    assert max(e.real.max() for e in eigs) <= -ALPHA
    for lin, e in zip(interior_lins[:5], eigs[:5], strict=True):
        np.testing.assert_allclose(np.sort_complex(robust.closed_loop_eigenvalues(lin)),
                                   np.sort_complex(e), atol=1e-9)


def test_a_stable_open_loop_gain_fails_the_check(interior):
    # a zero gain (the stable open loop) must not pass the interior check
    fb = lqr(trimmed_linearization(th2=0.3, s=22.0))
    zero = StateFeedback(K=0 * fb.K, inputs=fb.inputs, states=fb.states,
                         eigenvalues=fb.eigenvalues, P=None, Q=None, R=None, method="zero",
                         plant=fb.plant)
    with pytest.raises(ConvergenceError, match="outside the region"):
        check_robust_gain(zero, interior[:3], decay_rate_region(ALPHA))


def test_discrete_robust_gain(vertices, interior_lins):
    sampled = [control.sample_system(lin.ss(inputs=["M", "F"]), TS) for lin in vertices[1]]
    radius = math.exp(-ALPHA * TS)
    assert max(np.abs(np.linalg.eigvals(s.A)).max() for s in sampled) > radius
    fb = robust_region_feedback(sampled, decay_rate_region(ALPHA, TS))
    assert fb.dt == TS
    for s in sampled:
        assert np.abs(np.linalg.eigvals(s.A - s.B @ fb.K)).max() <= radius + 1e-7
    rng = np.random.default_rng(3)
    for lin in rng.choice(np.array(interior_lins, dtype=object), 20, replace=False):
        sd = control.sample_system(lin.ss(inputs=["M", "F"]), TS)
        assert np.abs(fb.closed_loop_eigenvalues(sd)).max() <= radius


def test_mismatched_plants(vertices):
    sd = control.sample_system(vertices[1][0].ss(inputs=["M", "F"]), TS)
    with pytest.raises(ValueError, match="dt"):
        robust_region_feedback([vertices[1][0], sd], decay_rate_region(ALPHA))
    with pytest.raises(ValueError, match="non-empty"):
        robust_region_feedback([], decay_rate_region(ALPHA))
