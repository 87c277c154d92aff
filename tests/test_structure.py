"""Sections 1.1, 1.8, 1.9: DOF, actuation and minimal coordinates from the Jacobian."""

import numpy as np
import pytest

from crane_lti.analysis.structure import (
    actuation_analysis,
    check_minimal_coordinates,
    degrees_of_freedom,
    null_space_basis,
    random_configurations,
)
from crane_lti.models.dependent import DependentModel
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams


def test_degrees_of_freedom():
    r = degrees_of_freedom(n_samples=12, seed=3)
    assert r.dof == 4 == r.gruebler
    assert r.independent and set(r.ranks) == {5}
    assert r.n_coords == 9 and r.n_constraints == 5


def test_random_configurations_are_consistent():
    dm = DependentModel()
    Q = random_configurations(dm, 6, seed=1)
    assert np.max(np.abs(dm.constraints(Q))) < 1e-12


def test_null_space_basis_spans_admissible_velocities():
    dm = DependentModel()
    qr = np.array([0.3, -0.1, 1.2, 18.0])
    T = null_space_basis(dm, qr)
    q = dm.from_reduced(qr)[:9]
    assert np.max(np.abs(dm.constraint_jacobian(q) @ T)) < 1e-12
    assert np.linalg.matrix_rank(T) == 4
    # virtual work: T^T S is the reduced model's input matrix
    assert np.allclose(T.T @ dm.input_matrix(q), CraneModel().input_matrix(qr), atol=1e-9)


def test_actuation_analysis():
    a = actuation_analysis()
    assert (a.p, a.n) == (2, 4)
    assert a.underactuated
    assert a.actuators == ("M", "F") and a.disturbances == ("Fw1", "Fw2")
    assert "underactuated" in a.summary()
    # counting the wave forces as actuators would make all four directions actuated
    full = actuation_analysis(disturbances=())
    assert full.p == 4 and not full.underactuated
    # only the motor: p = 1
    assert actuation_analysis(disturbances=("Fw1", "Fw2", "F")).p == 1
    with pytest.raises(ValueError, match="unknown input name"):
        actuation_analysis(disturbances=("waves",))


@pytest.mark.parametrize("params", [CraneParams(), CraneParams().replace(l1=18.0, h2=7.0)])
def test_q_alt_is_not_minimal_s_unrecoverable(params):
    r = check_minimal_coordinates(["y1", "th1", "y2", "th3"], DependentModel(params))
    assert not r.valid
    assert r.rank == 8
    assert r.unrecoverable == ("s",)
    # the implicit relation of (1.109): dy2 = dy1 - h2 sin th1 dth1 + l1 cos th3 dth3
    assert np.isclose(r.relation["y1"], -r.relation["y2"])
    assert "cannot recover s" in r.message


def test_report_coordinates_are_minimal():
    r = check_minimal_coordinates(["y1", "th1", "th2", "s"])
    assert r.valid and r.rank == 9 and r.unrecoverable == () and r.relation == {}
    # the boat drift x1 is fixed by h1: it cannot replace th1
    bad = check_minimal_coordinates(["x1", "y1", "th2", "s"])
    assert not bad.valid and bad.unrecoverable == ("th1",)
    # too few coordinates
    few = check_minimal_coordinates(["y1", "th1", "th2"])
    assert not few.valid and few.unrecoverable == ("s",) and "3 coordinates" in few.message


def test_bad_names():
    with pytest.raises(ValueError, match="unknown coordinate name"):
        check_minimal_coordinates(["y1", "th1", "phi", "s"])
    with pytest.raises(ValueError, match="repeated"):
        check_minimal_coordinates(["y1", "y1", "th2", "s"])
    with pytest.raises(ValueError, match="n_samples"):
        degrees_of_freedom(n_samples=0)
    with pytest.raises(TypeError, match="DependentModel"):
        degrees_of_freedom(CraneModel())
