"""CraneParams validation and the kinematic description, checked independently."""

import re

import numpy as np
import pytest

from crane_lti import POINTS, CraneParams, Kinematics
from crane_lti.analysis.derivatives import complex_step_jacobian

RNG = np.random.default_rng(1)


def random_q(n=20):
    return np.column_stack(
        [
            RNG.normal(0, 1, n),
            RNG.uniform(-1.5, 1.5, n),
            RNG.uniform(-3, 3, n),
            RNG.uniform(5, 35, n),
        ]
    )


def test_defaults_match_parameters_md():
    p = CraneParams()
    # pinned by the Problem 2 equations (PARAMETERS.md)
    assert p.g * p.total_mass == pytest.approx(320e6)
    assert (p.m2 + p.m3 + p.mL) * p.h2 == pytest.approx(20e6)
    assert p.J1 + (p.m2 + p.m3 + p.mL) * p.h2**2 == pytest.approx(9762.5e6)
    s0 = p.s0
    first = p.m2 * p.l1 + p.m3 * (p.l1 + s0) + p.mL * (p.l1 + s0 + p.l4)
    second = p.J2 + p.J3 + p.m2 * p.l1**2 + p.m3 * (p.l1 + s0) ** 2 + p.mL * (p.l1 + s0 + p.l4) ** 2
    assert first == pytest.approx(72.5e6)
    assert second == pytest.approx(3809e6)
    assert p.kw * (p.b**2 - p.h1**2) == pytest.approx(200 * p.kw)
    assert p.k1 * p.l1**2 == pytest.approx(625 * p.k1)


@pytest.mark.parametrize(
    "field,value,msg",
    [
        ("m1", -1.0, "m1 must be > 0"),
        ("J2", 0.0, "J2 must be > 0"),
        ("kw", float("nan"), "kw must be finite"),
        ("dw", -5.0, "dw must be >= 0"),
        ("g", float("inf"), "g must be finite"),
    ],
)
def test_invalid_params_are_rejected(field, value, msg):
    with pytest.raises(ValueError, match=msg):
        CraneParams(**{field: value})
    with pytest.raises(ValueError, match=msg):
        CraneParams().replace(**{field: value})


def test_replace_rejects_unknown_field_and_non_numbers():
    with pytest.raises(TypeError, match="unknown CraneParams field"):
        CraneParams().replace(mass=1.0)
    with pytest.raises(TypeError, match="m1 must be a real number"):
        CraneParams(m1="heavy")


def test_params_are_frozen_and_replace_copies():
    p = CraneParams()
    q = p.replace(mL=1e6)
    assert p.mL == 0.5e6 and q.mL == 1e6
    with pytest.raises(AttributeError):
        p.m1 = 1.0


def test_positions_match_report_formulas():
    """(1.31), (1.34), (1.37), (1.44)-(1.45), (1.49) typed independently."""
    p = CraneParams()
    kin = Kinematics(p)
    q = random_q()
    y1, t1, t2, s = q.T
    x2 = -p.h2 * np.sin(t1) + p.l1 * np.cos(t2)
    y2 = y1 + p.h2 * np.cos(t1) + p.l1 * np.sin(t2)
    expected = {
        "CM1": (0 * y1, y1),
        "CM2": (x2, y2),
        "CM3": (x2 + s * np.cos(t2), y2 + s * np.sin(t2)),
        "P": (x2 + (s + p.l4) * np.cos(t2), y2 + (s + p.l4) * np.sin(t2)),
        "H1": (-p.b * np.cos(t1) + p.h1 * np.sin(t1), y1 - p.b * np.sin(t1) - p.h1 * np.cos(t1)),
        "H2": (p.b * np.cos(t1) + p.h1 * np.sin(t1), y1 + p.b * np.sin(t1) - p.h1 * np.cos(t1)),
        "B": (-(p.h2 + p.l1) * np.sin(t1), y1 + (p.h2 + p.l1) * np.cos(t1)),
        "A": (-p.h2 * np.sin(t1), y1 + p.h2 * np.cos(t1)),
    }
    for name, (x, y) in expected.items():
        np.testing.assert_allclose(kin.position(name, q), np.column_stack([x, y]), atol=1e-12)
    # the arm-side joint point coincides with the boat-side one
    np.testing.assert_allclose(kin.position("A2", q), kin.position("A", q), atol=1e-12)


def test_jacobians_equal_complex_step_of_positions():
    kin = Kinematics(CraneParams())
    for q in random_q(5):
        J = kin.jacobians(q)  # (9, 2, 4)
        Jcs = complex_step_jacobian(lambda Q: kin.positions(Q).reshape(len(Q), -1), q)
        np.testing.assert_allclose(J.reshape(-1, 4), Jcs, atol=1e-12)


def test_biases_equal_second_derivative_along_a_path():
    """p(q(t)) with q(t) = q + qd t + a t^2/2: p'' = J a + bias(q, qd)."""
    kin = Kinematics(CraneParams())
    h = 1e-4
    for q in random_q(5):
        qd = RNG.normal(0, 0.3, 4)
        a = RNG.normal(0, 0.3, 4)
        path = [kin.positions(q + qd * t + 0.5 * a * t**2) for t in (-h, 0.0, h)]
        second = (path[0] - 2 * path[1] + path[2]) / h**2
        pred = np.einsum("pij,j->pi", kin.jacobians(q), a) + kin.biases(q, qd)
        np.testing.assert_allclose(pred, second, atol=2e-6)


def test_batches_and_names():
    kin = Kinematics(CraneParams())
    Q = random_q(6).reshape(2, 3, 4)
    assert kin.positions(Q).shape == (2, 3, len(POINTS), 2)
    assert kin.jacobians(Q, ["P", "H1"]).shape == (2, 3, 2, 2, 4)
    assert kin.body_poses(Q).shape == (2, 3, 9)
    with pytest.raises(ValueError, match="unknown point name"):
        kin.positions(Q, ["Q"])
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        kin.positions(np.zeros(5))
    with pytest.raises(ValueError, match="q contains non-finite"):
        kin.jacobians([np.nan, 0, 0, 20])
    with pytest.raises(ValueError, match="qd contains non-finite"):
        kin.biases(np.zeros(4), [0, np.inf, 0, 0])


# ------------------------------------------------------------------ physical ranges
def test_physical_ranges_cover_every_field_and_hold_the_defaults():
    from crane_lti.params import PHYSICAL_RANGES

    assert set(PHYSICAL_RANGES) == set(CraneParams.names())
    for name, value in CraneParams().as_dict().items():
        low, high, _ = PHYSICAL_RANGES[name]
        assert low <= value <= high and high >= 100 * value and low <= value / 100, name


@pytest.mark.parametrize(
    "field,value,msg",
    [
        ("mL", 1e308, "CraneParams.mL = 1e+308 kg is physically meaningless: accepted "
                      "[0, 1e+12] kg"),
        ("m1", 2e12, "CraneParams.m1 = 2e+12 kg is physically meaningless: accepted "
                     "(0, 1e+12] kg"),
        ("J1", 1e19, "CraneParams.J1 = 1e+19 kg m^2 is physically meaningless"),
        ("b", 1e5, "CraneParams.b = 100000 m is physically meaningless: accepted (0, 10000] m"),
        ("s0", 2e4, "accepted [0, 10000] m"),
        ("kw", 1e-9, "CraneParams.kw = 1e-09 N/m is physically meaningless: accepted "
                     "[1e-06, 1e+14] N/m"),
        ("k2", 1e15, "CraneParams.k2 = 1e+15 N/m is physically meaningless"),
        ("dw", 1e300, "CraneParams.dw = 1e+300 N s/m is physically meaningless"),
        ("dt", 1e19, "accepted [0, 1e+18] N m s/rad"),
        ("g", 1e4, "CraneParams.g = 10000 m/s^2 is physically meaningless: accepted "
                   "(0, 1000] m/s^2"),
    ],
)
def test_physically_meaningless_values_are_named(field, value, msg):
    with pytest.raises(ValueError, match=re.escape(msg)):
        CraneParams(**{field: value})
    with pytest.raises(ValueError, match=re.escape(msg)):
        CraneParams().replace(**{field: value})


def test_the_range_ends_are_accepted_and_keep_the_model_finite():
    from crane_lti import CraneModel
    from crane_lti.params import PHYSICAL_RANGES

    q = np.array([0.1, 0.1, 0.3, 22.0])
    highest = {k: high for k, (_, high, _) in PHYSICAL_RANGES.items()}
    soft = {**highest, "kw": 1e-6, "k1": 1e-6, "k2": 1e-6}  # heaviest on the softest springs
    lowest = {k: low if low > 0 or k in ("mL", "l2", "l4", "s0", "dw", "dt", "d") else 1e-300
              for k, (low, _, _) in PHYSICAL_RANGES.items()}
    for values in (highest, soft, lowest):
        p = CraneParams(**values)
        sinkage = p.total_mass * p.g / (2.0 * p.kw)
        assert np.isfinite(p.total_mass * p.g) and np.isfinite(sinkage) and sinkage <= 2e21
        assert np.all(np.isfinite(CraneModel(p).static_force(q)))
    # the sign rules keep their own messages
    with pytest.raises(ValueError, match=re.escape("CraneParams.mL must be >= 0")):
        CraneParams(mL=-1e308)


def test_parameters_md_tabulates_the_physical_ranges():
    from pathlib import Path

    from crane_lti.params import PHYSICAL_RANGES

    text = (Path(__file__).resolve().parents[1] / "docs" / "parameters.md").read_text()
    nonnegative = ("mL", "l2", "l4", "s0", "dw", "dt", "d")
    for name, (low, high, unit) in PHYSICAL_RANGES.items():
        opening = "[" if low > 0 or name in nonnegative else "("
        row = f"| `{name}` | {opening}{low:g}, {high:g}] | {unit} |"
        assert row in text, row
        with pytest.raises(ValueError, match="physically meaningless"):
            CraneParams(**{name: high * 1.5})
