"""Equilibria (all of them), trimming and kw calibration."""

import numpy as np
import pytest
from scipy.optimize import brentq

from crane_lti import (
    ConvergenceError,
    CraneModel,
    CraneParams,
    calibrate_kw,
    find_equilibria,
    nearest,
    trim,
)

BETA = 1e6


def report_equations(q, p=None):
    """(2.5)-(2.7) as printed in the report, SI units."""
    p = CraneParams() if p is None else p
    y1, t1, t2 = q
    kw, k1 = p.kw, p.k1
    return np.array(
        [
            2 * kw * y1 - 10 * kw * np.cos(t1) + 320 * BETA,
            -200 * BETA * np.sin(t1)
            + 200 * kw * np.sin(2 * t1)
            + 625 * k1 * np.cos(t1 - t2)
            + 10 * kw * np.sin(t1) * y1,
            725 * BETA * np.cos(t2) - 625 * k1 * np.cos(t1 - t2),
        ]
    )


def analytic_equilibria():
    """Closed-form reduction of (2.5)-(2.7) for the default parameters.

    625 k1 = 725 beta, so (2.7) is cos th2 = cos(th1 - th2): th1 = 0 or th1 = 2 th2
    (mod 2 pi). (2.5) gives y1 = 5 cos th1 - 5. th1 = 0 leaves cos th2 = 0; th1 = 2 th2
    leaves a scalar equation in th1 for th2 = th1/2 and th2 = th1/2 +- pi.
    """
    sols = [(0.0, 0.0, np.pi / 2), (0.0, 0.0, -np.pi / 2)]
    grid = np.linspace(-np.pi / 2, np.pi / 2, 20001)
    for shift in (0.0, np.pi):

        def f(t1, shift=shift):
            t2 = t1 / 2 + shift
            y1 = 5 * np.cos(t1) - 5
            return report_equations((y1, t1, t2))[1] / 1e8

        vals = f(grid)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:], strict=True):
            if fa * fb < 0:
                t1 = brentq(f, a, b, xtol=1e-15)
                t2 = (t1 / 2 + shift + np.pi) % (2 * np.pi) - np.pi
                sols.append((5 * np.cos(t1) - 5, t1, t2))
    return np.array(sols)


@pytest.fixture(scope="module")
def p2_equilibria():
    return find_equilibria(CraneModel(lock_s=20.0))


def test_report_equilibria_found(p2_equilibria):
    first = nearest(p2_equilibria, [-0.008309, -0.057657, -0.028829])
    np.testing.assert_allclose(first.q, [-0.008309, -0.057657, -0.028829], atol=0.5e-6)
    assert first.stable
    second = nearest(p2_equilibria, [0, 0, np.pi / 2])
    np.testing.assert_allclose(second.q, [0, 0, np.pi / 2], atol=1e-9)
    assert second.verdict == "unstable"


def test_all_equilibria_equal_closed_form(p2_equilibria):
    exact = analytic_equilibria()
    assert len(exact) == 8
    found = np.array([e.q for e in p2_equilibria])
    assert len(found) == len(exact)
    for q in exact:
        d = np.abs(found - q)
        d[:, 1:] = np.abs((found[:, 1:] - q[1:] + np.pi) % (2 * np.pi) - np.pi)
        assert np.min(np.max(d, axis=1)) < 1e-9, q
    for e in p2_equilibria:
        r = report_equations(e.q)
        assert np.linalg.norm(r) < 1e-5  # N, N m (measured 4e-8 .. 1e-6)
        assert e.residual < 1e-5


def test_marginal_verdict_without_dampers():
    """No dampers: the stable equilibrium becomes a centre (eigenvalues on the axis)."""
    model = CraneModel(CraneParams(dw=0.0, dt=0.0, d=0.0), lock_s=20.0)
    eq = nearest(find_equilibria(model), [-0.008309, -0.057657, -0.028829])
    assert eq.verdict == "marginal" and not eq.stable
    assert np.max(np.abs(eq.eigenvalues.real)) < 1e-9


def test_default_box_follows_the_buoyancy_sinkage():
    """A soft buoyancy sinks the boat deep: the default box still holds the equilibria."""
    p = CraneParams(kw=3e6)
    eqs = find_equilibria(CraneModel(p, lock_s=20.0))
    level = nearest(eqs, {"y1": -p.g * p.total_mass / (2 * p.kw) + p.h1, "th1": 0.0})
    # heave balance (2.5) with kw: 2 kw (y1 - h1 cos th1) + g m = 0
    assert level["y1"] == pytest.approx(p.h1 * np.cos(level["th1"]) - p.g * p.total_mass /
                                        (2 * p.kw), rel=1e-9)


def test_nearest_checks_the_reference_shape(p2_equilibria):
    with pytest.raises(ValueError, match="q must have shape"):
        nearest(p2_equilibria, [0.0])


def test_stability_verdicts_from_eigenvalues(p2_equilibria):
    for e in p2_equilibria:
        assert e.eigenvalues.shape == (6,)
        assert e.stable == bool(np.all(e.eigenvalues.real < 0))
    assert sum(e.stable for e in p2_equilibria) == 2
    d = p2_equilibria[0].as_dict()
    assert set(d) == {"y1", "th1", "th2", "residual", "stable"}


def test_rounded_report_point_is_not_an_exact_equilibrium():
    """ERRATA 9: the rounded point has a residual ~1.9e3 N m, not 2.49e-8."""
    r = report_equations([-0.008309, -0.057657, -0.028829])
    assert 1e3 < np.linalg.norm(r) < 3e3
    m = CraneModel(lock_s=20.0)
    assert 1e3 < np.linalg.norm(m.static_force([-0.008309, -0.057657, -0.028829])) < 3e3


def test_free_s_equilibria():
    eqs = find_equilibria(CraneModel())
    first = nearest(eqs, {"y1": -0.008309, "th1": -0.057657, "th2": -0.028829}, stable_only=True)
    p = CraneParams()
    # the telescope spring balances the rod + load weight along the arm
    s_expected = p.l2 + p.l4 - (p.m3 + p.mL) * p.g * np.sin(first["th2"]) / p.k2
    assert first["s"] == pytest.approx(s_expected, rel=1e-12)
    assert first.stable and first.eigenvalues.shape == (8,)
    assert len(eqs) >= 8


def test_bounds_that_exclude_every_equilibrium():
    model = CraneModel(lock_s=20.0)
    with pytest.raises(ConvergenceError, match="no equilibrium found"):
        find_equilibria(model, bounds={"th2": (0.2, 1.0), "th1": (0.2, 1.0)})
    with pytest.raises(ValueError, match="unknown coordinate name"):
        find_equilibria(model, bounds={"s": (0, 1)})
    with pytest.raises(ValueError, match="lo < hi"):
        find_equilibria(model, bounds={"th2": (1.0, 0.0)})
    with pytest.raises(ValueError, match="u must be 4 finite inputs"):
        find_equilibria(model, u=[0, 0, np.nan, 0])


def test_equilibria_with_inputs_and_narrow_box():
    model = CraneModel(lock_s=20.0)
    eqs = find_equilibria(model, u=[0, 0, 1e7, 0], bounds={"th2": (-0.5, 0.5), "th1": (-0.5, 0.5)})
    assert len(eqs) == 1
    assert eqs[0].residual < 1e-6


def test_trim_holds_a_pose():
    model = CraneModel()
    r = trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    assert r.exact and r.unknowns == ("y1", "th1", "M", "F")
    assert r.q[2] == 0.3 and r.q[3] == 22.0
    # the trimmed point is an equilibrium of the model under those inputs
    np.testing.assert_allclose(
        model.static_force(r.q) - model.input_matrix(r.q) @ r.u, 0, atol=1e-4
    )
    p = model.params
    # telescope balance: F = k2 (s - l2 - l4) + (m3 + mL) g sin th2
    assert r.u[3] == pytest.approx(p.k2 * (22 - p.l2 - p.l4) + (p.m3 + p.mL) * p.g * np.sin(0.3))


def test_trim_non_square_and_bounds():
    model = CraneModel()
    with pytest.raises(ConvergenceError, match="cannot be held"):
        trim(model, fixed={"th1": 0.0, "th2": 0.3, "s": 22.0})
    best = trim(model, fixed={"th1": 0.0, "th2": 0.3, "s": 22.0}, strict=False)
    assert not best.exact and best.residual > 0
    bounded = trim(model, fixed={"th2": 0.3, "s": 22.0}, bounds={"F": (0.0, 5e6)}, strict=False)
    assert bounded.active_bounds == {"F": "upper"} and bounded.u[3] == pytest.approx(5e6)
    with pytest.raises(ValueError, match="unknown input name"):
        trim(model, fixed={"th2": 0.3}, free_inputs=("Torque",))
    with pytest.raises(ValueError, match="unknown coordinate name"):
        trim(model, fixed={"phi": 0.3})


def test_calibrate_kw_section_2_1a():
    assert calibrate_kw() == pytest.approx(32e6, rel=1e-12)
    p = CraneParams(mL=1.5e6)
    assert calibrate_kw(p) == pytest.approx(p.g * p.total_mass / (2 * p.h1), rel=1e-12)
    with pytest.raises(ValueError, match="no positive kw"):
        calibrate_kw(y1=10.0)
