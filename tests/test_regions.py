"""Pole-region state feedback (LMI regions): every closed-loop pole in the region."""

import math

import control
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.controllers.regions import (
    cone_region,
    decay_rate_region,
    decay_region,
    disk_region,
    region_state_feedback,
)
from crane_lti.controllers.sdp import ACCEPTED_STATUSES, CERTIFICATE_RTOL
from crane_lti.errors import ConvergenceError, InfeasibleError

TOL = 1e-6


@pytest.fixture(scope="module")
def lin():
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0})
    return cl.linearize(model, tr.q, tr.u)


@pytest.fixture(scope="module")
def sysd(lin):
    return control.sample_system(lin.ss(inputs=["M", "F"]), 0.1)


def _eigs(fb):
    """Closed-loop eigenvalues recomputed from the returned gain (not fb.eigenvalues)."""
    B = fb.plant.B[:, [fb.plant.inputs.index(i) for i in fb.inputs]]
    return np.linalg.eigvals(fb.plant.A - B @ fb.K)


def test_region_characteristic_functions():
    z = np.array([-1 + 0j, -0.01 + 0.5j, 0.2 + 0j, -2 + 1.9j, -2 + 2.1j])
    assert decay_region(0.1).contains(z).tolist() == [True, False, False, True, True]
    # cone of half-angle pi/4: |Im| < -Re
    assert cone_region(math.pi / 4).contains(z).tolist() == [True, False, False, True, False]
    assert disk_region(-1.0, 1.0).contains(z).tolist() == [True, False, False, False, False]
    # closed form of the decay region's characteristic function: 2 (alpha + Re z)
    np.testing.assert_allclose(decay_region(0.3).value(z), 2 * (0.3 + z.real), atol=1e-14)
    # disk: f = |z - c| - r
    np.testing.assert_allclose(disk_region(0.5, 0.2).value(z), np.abs(z - 0.5) - 0.2,
                               atol=1e-12)
    assert decay_rate_region(0.05, 0.1).name == disk_region(0.0, math.exp(-0.005)).name


@pytest.mark.parametrize("alpha", [0.1, 0.3])
def test_decay_region(lin, alpha):
    assert np.linalg.eigvals(lin.A).real.max() > -alpha  # not met by the open loop
    fb = region_state_feedback(lin, decay_region(alpha))
    assert _eigs(fb).real.max() <= -alpha + TOL
    # "optimal" or "optimal_inaccurate" (BLAS-kernel dependent), either with its
    # certificate verified
    assert fb.info["status"] in ACCEPTED_STATUSES
    assert fb.info["certificate_residual"] <= CERTIFICATE_RTOL


def test_cone_region(lin):
    theta = math.pi / 4
    e_open = np.linalg.eigvals(lin.A)
    assert np.any(np.abs(e_open.imag) > -e_open.real)  # open loop outside the cone
    fb = region_state_feedback(lin, cone_region(theta), minimize_gain=False)
    e = _eigs(fb)
    assert np.all(np.abs(e.imag) <= math.tan(theta) * (-e.real) + TOL)
    assert np.all(e.real < 0)


def test_disk_region(lin):
    fb = region_state_feedback(lin, disk_region(-1.0, 0.9))
    assert np.all(np.abs(_eigs(fb) + 1.0) <= 0.9 + TOL)


def test_intersection(lin):
    theta = math.pi / 4
    fb = region_state_feedback(lin, [decay_region(0.1), cone_region(theta), disk_region(-1, 2)])
    e = _eigs(fb)
    assert e.real.max() <= -0.1 + TOL
    assert np.all(np.abs(e.imag) <= math.tan(theta) * (-e.real) + TOL)
    assert np.all(np.abs(e + 1) <= 2 + TOL)
    assert fb.info["region_value"] <= TOL


@pytest.mark.parametrize("center,radius", [(0.0, 0.99), (0.5, 0.45)])
def test_discrete_disk(sysd, center, radius):
    assert np.abs(np.linalg.eigvals(sysd.A) - center).max() > radius
    fb = region_state_feedback(sysd, disk_region(center, radius))
    assert fb.dt == 0.1
    assert np.all(np.abs(_eigs(fb) - center) <= radius + TOL)
    cl_sys = fb.closed_loop(disturbances=["M"], outputs=["th2"])
    assert cl_sys.dt == 0.1
    np.testing.assert_allclose(np.sort_complex(cl_sys.poles()), np.sort_complex(_eigs(fb)),
                               atol=1e-9)


def test_discrete_intersection(sysd):
    fb = region_state_feedback(sysd, [disk_region(0.0, 0.99), disk_region(0.9, 0.2)])
    e = _eigs(fb)
    assert np.all(np.abs(e) <= 0.99 + TOL)
    assert np.all(np.abs(e - 0.9) <= 0.2 + TOL)


def test_infeasible_specification_raises():
    # the mode at -1 is uncontrollable: a decay rate of 2 cannot be met
    sys = control.ss(np.diag([-1.0, 1.0]), [[0.0], [1.0]], np.eye(2), 0,
                     states=["a", "b"], inputs=["u"], outputs=["a", "b"])
    with pytest.raises(InfeasibleError, match="infeasible") as info:
        region_state_feedback(sys, decay_region(2.0))
    assert info.value.status == "infeasible"
    assert isinstance(info.value, ConvergenceError)
    fb = region_state_feedback(sys, decay_region(0.5))  # feasible: the same plant
    assert _eigs(fb).real.max() <= -0.5 + TOL


def test_bad_arguments(lin):
    with pytest.raises(ValueError, match="theta"):
        cone_region(2.0)
    with pytest.raises(ValueError, match="radius"):
        disk_region(0.0, 0.0)
    with pytest.raises(TypeError, match="regions"):
        region_state_feedback(lin, [0.1])
    with pytest.raises(ValueError, match="margin"):
        region_state_feedback(lin, decay_region(0.1), margin=0.0)
