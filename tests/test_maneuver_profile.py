"""Maneuver profiles: continuity as promised, the closed-form bounds, the waypoint rules.

Continuity is checked by finite differences of the evaluated pose (central differences
of step h: error ~ h^2 p''' ~ 1e-8 relative for h = 1e-4 s on segments of 10 s and more)
and by the one-sided limits at every waypoint (a jump shows as a difference of order
the quantity itself; continuity as one of order h times its derivative). The jerk bound
``60 |D| / T^3`` of the jerk-limited profile is compared with the maximum of the jerk
sampled densely (it is attained at the segments' ends, so the sampled maximum equals it
to rounding) and with a finite difference of the acceleration.
"""

import json
import math

import numpy as np
import pytest

from crane_lti.errors import ScenarioError
from crane_lti.simulation.maneuver import Maneuver, check_waypoints

OP = {"th2": 0.3, "s": 22.0}
WP = [[10.0, 0.3, 22.0], [70.0, 0.6, 24.0], [100.0, 0.6, 24.0], [130.0, 0.45, 21.0]]
H = 1e-4


@pytest.mark.parametrize("profile", ["jerk_limited", "cubic"])
def test_waypoints_are_reached_at_rest_and_held_outside(profile):
    m = Maneuver(WP, profile, OP)
    W = np.array(WP)
    r = m.evaluate(W[:, 0])
    np.testing.assert_allclose(r.pose, W[:, 1:], atol=1e-12)
    np.testing.assert_allclose(r.rate, 0.0, atol=1e-15)
    before, after = m.evaluate([-5.0, 0.0, 9.999]), m.evaluate([130.0, 500.0])
    np.testing.assert_allclose(before.pose, [[0.3, 22.0]] * 3, atol=1e-9)
    np.testing.assert_allclose(after.pose, [[0.45, 21.0]] * 2, atol=1e-12)
    assert not before.rate.any() and not after.acc.any()


@pytest.mark.parametrize("profile", ["jerk_limited", "cubic"])
def test_rate_and_acceleration_are_the_derivatives(profile):
    m = Maneuver(WP, profile, OP)
    t = np.linspace(10.5, 129.5, 400)
    t = t[np.min(np.abs(t[:, None] - np.array(WP)[:, 0]), axis=1) > 10 * H]
    r, rp, rm = m.evaluate(t), m.evaluate(t + H), m.evaluate(t - H)
    for lower, up_p, up_m in [(r.rate, rp.pose, rm.pose), (r.acc, rp.rate, rm.rate),
                              (r.jerk, rp.acc, rm.acc)]:
        for j in range(2):
            scale = np.abs(lower[:, j]).max()
            np.testing.assert_allclose((up_p[:, j] - up_m[:, j]) / (2 * H), lower[:, j],
                                       atol=1e-6 * scale)


def _across(m: Maneuver, t: float, h: float = 1e-6):
    """Changes across ``t`` from ``t - h`` to ``t + h``, and what continuity allows:
    ``2 h`` times the peak of the next derivative (a jump is of the order of the
    quantity itself, ~1e3 times more here)."""
    r = m.evaluate([t - h, t + h])
    b = m.bounds()
    allowed = {k: 2 * h * np.array([b[c][nxt] for c in ("th2", "s")]) * (1 + 1e-6) + 1e-13
               for k, nxt in (("pose", "rate"), ("rate", "acc"), ("acc", "jerk"))}
    jumps = {k: np.abs(np.diff(getattr(r, k), axis=0))[0] for k in allowed}
    return jumps, allowed


def test_jerk_limited_is_continuous_to_the_acceleration_at_every_waypoint():
    m = Maneuver(WP, "jerk_limited", OP)
    for t in np.array(WP)[:, 0]:
        jumps, allowed = _across(m, t)
        for k in ("pose", "rate", "acc"):
            assert np.all(jumps[k] <= allowed[k]), (t, k, jumps[k], allowed[k])
        np.testing.assert_allclose(m.evaluate([t]).acc, 0.0, atol=1e-15)


def test_cubic_has_a_continuous_rate_and_an_acceleration_jump():
    m = Maneuver(WP, "cubic", OP)
    for t in np.array(WP)[:, 0]:
        jumps, allowed = _across(m, t)
        assert np.all(jumps["pose"] <= allowed["pose"])
        assert np.all(jumps["rate"] <= allowed["rate"])
    t = WP[1][0]
    r = m.evaluate([t - 1e-6, t + 1e-6])
    D_in, D_out = np.array(WP[1][1:]) - WP[0][1:], np.array(WP[2][1:]) - WP[1][1:]
    # acc -> -6 D_in / T_in^2 from the left, 6 D_out / T_out^2 = 0 from the right
    np.testing.assert_allclose(r.acc[0], -6 * D_in / 60.0**2, rtol=1e-4)
    np.testing.assert_allclose(r.acc[1], 6 * D_out / 30.0**2, atol=1e-12)
    assert np.all(_across(m, t)[0]["acc"] > 100 * _across(m, t)[1]["acc"])


@pytest.mark.parametrize("profile", ["jerk_limited", "cubic"])
def test_closed_form_peaks(profile):
    m = Maneuver(WP, profile, OP)
    b = m.bounds()
    t = np.linspace(0.0, 140.0, 1_400_001)
    r = m.evaluate(t)
    for j, c in enumerate(("th2", "s")):
        assert np.abs(r.rate[:, j]).max() == pytest.approx(b[c]["rate"], rel=1e-8)
        assert np.abs(r.acc[:, j]).max() == pytest.approx(b[c]["acc"], rel=1e-6)
        assert np.abs(r.jerk[:, j]).max() <= b[c]["jerk"] * (1 + 1e-12)
        assert np.abs(r.jerk[:, j]).max() == pytest.approx(b[c]["jerk"], rel=1e-6)
    if profile == "jerk_limited":
        # 60 |D| / T^3 of the segment that sets it: s, 24 -> 21 m in 30 s
        assert b["s"]["jerk"] == pytest.approx(60 * 3.0 / 30.0**3)
        assert b["th2"]["rate"] == pytest.approx(15 / 8 * 0.3 / 60.0)
        assert b["th2"]["acc"] == pytest.approx(10 / math.sqrt(3) * 0.15 / 30.0**2)
        # the jerk from finite differences of the acceleration stays within the bound
        fd = np.diff(r.acc, axis=0) / np.diff(t)[:, None]
        assert np.abs(fd[:, 1]).max() <= b["s"]["jerk"] * (1 + 1e-6)


def test_as_dict_table_and_samples_are_json():
    m = Maneuver(WP, operating_point=OP)
    d = json.loads(json.dumps(m.as_dict()))
    assert d["profile"] == "jerk_limited" and d["units"]["bounds"]["s"]["jerk"] == "m/s^3"
    s = json.loads(json.dumps(m.evaluate([0.0, 40.0]).as_dict()))
    assert s["units"]["th2"]["rate"] == "rad/s" and len(s["s"]["pose"]) == 2
    assert "jerk" in m.table() and "th2 [rad]" in m.evaluate([1.0]).table()
    assert m.duration == 130.0


@pytest.mark.parametrize(("waypoints", "match"), [
    ([[10.0, 0.3, 22.0]], "at least 2 waypoints"),
    ([[0.0, 0.3, 22.0], [0.0, 0.4, 22.0]],
     r"strictly increasing: waypoints\[1\] t = 0 s <= waypoints\[0\] t = 0 s"),
    ([[0.0, 0.3, 22.0], [5.0, 0.4, 22.0], [4.0, 0.4, 22.0]], r"waypoints\[2\] t = 4 s"),
    ([[-1.0, 0.3, 22.0], [5.0, 0.4, 22.0]], r"waypoints\[0\]: the first time must be >= 0"),
    ([[0.0, 0.35, 22.0], [5.0, 0.4, 22.0]], "first pose must be the operating point: th2"),
    ([[0.0, 0.3, 23.0], [5.0, 0.4, 22.0]], "operating_point s = 22 m"),
    ([[0.0, 0.3, 22.0], [5.0, 0.4]], r"waypoints\[1\] must be three finite numbers"),
    ([[0.0, 0.3, 22.0], [5.0, float("nan"), 22.0]], r"waypoints\[1\]"),
    ([[0.0, 0.3, 22.0], [5.0, 0.4, -1.0]], r"waypoints\[1\]: s must be > 0"),
    ([[0.0, 0.3, 22.0], ["a", 0.4, 22.0]], r"waypoints\[1\] must be \[t, th2, s\]"),
    ("abc", "must be a list"),
])
def test_waypoint_rules(waypoints, match):
    with pytest.raises(ValueError, match=match):
        check_waypoints(waypoints, OP)


def test_profile_and_table_errors():
    with pytest.raises(ValueError, match="profile must be one of jerk_limited, cubic"):
        Maneuver(WP, "linear", OP)
    ok = Maneuver.from_table({"waypoints": WP, "profile": "cubic"}, OP)
    assert ok.profile == "cubic"
    for table, key in [({"waypoints": WP, "speed": 1}, "maneuver.speed"),
                       ({"profile": "cubic"}, "maneuver.waypoints"),
                       ({"waypoints": WP, "profile": "x"}, "maneuver.profile"),
                       ({"waypoints": [[0.0, 0.1, 22.0], [1.0, 0.3, 22.0]]},
                        "maneuver.waypoints")]:
        with pytest.raises(ScenarioError, match=key) as err:
            Maneuver.from_table(table, OP)
        assert err.value.key == key
    with pytest.raises(ValueError, match="t must be finite"):
        ok.evaluate([np.inf])
