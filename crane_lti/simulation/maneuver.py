"""Load-transfer maneuvers: the waypoint rules and the pose profiles between them.

A maneuver is a list of waypoints ``[[t, th2, s], ...]`` (s, rad, m), e.g. the
``waypoints`` of a scenario's ``[maneuver]`` table:

* at least two waypoints, each three finite numbers, ``s > 0``;
* times strictly increasing, the first ``t >= 0``;
* the first pose equal to the operating point (``th2``, ``s`` within
  :data:`MANEUVER_POSE_TOL`), when one is given;
* the pose is held at the first waypoint before its time and at the last one after
  its time; the path comes to rest (zero rate) at every waypoint.

Between two waypoints ``(t_k, p_k)``, ``(t_k+1, p_k+1)`` each coordinate follows, with
``T = t_k+1 - t_k``, ``D = p_k+1 - p_k`` and ``tau = (t - t_k) / T``:

``"jerk_limited"`` (default): the quintic minimum-jerk segment
    ``p = p_k + D (10 tau^3 - 15 tau^4 + 6 tau^5)``: position, rate and acceleration
    continuous everywhere, rate and acceleration zero at every waypoint. The jerk
    ``D / T^3 (60 - 360 tau + 360 tau^2)`` is bounded, its largest magnitude
    ``|j|max = 60 |D| / T^3`` (at the segment's ends; it jumps there from 0, which a
    finite jerk allows); the peak rate is ``15/8 |D| / T`` (at ``tau = 1/2``) and the
    peak acceleration ``10 / sqrt(3) |D| / T^2`` (at ``tau = 1/2 -+ sqrt(3)/6``).
``"cubic"``
    ``p = p_k + D (3 tau^2 - 2 tau^3)``: position and rate continuous, rate zero at the
    waypoints; the acceleration ``D / T^2 (6 - 12 tau)`` jumps at the waypoints (peak
    ``6 |D| / T^2``), the jerk is ``-12 D / T^3`` inside a segment (an impulse at the
    waypoints); peak rate ``3/2 |D| / T``.

:meth:`Maneuver.evaluate` gives the pose, rate, acceleration and jerk at any times;
:meth:`Maneuver.bounds` the closed-form peaks per coordinate. The module is pure: no
plant, no trim (the feedforward along the path is built on it elsewhere).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from crane_lti.errors import ScenarioError

__all__ = ["MANEUVER_COORDS", "MANEUVER_POSE_TOL", "MANEUVER_PROFILES", "Maneuver",
           "ManeuverSamples", "check_waypoints"]

#: The profiles and their continuity.
MANEUVER_PROFILES: dict[str, str] = {
    "jerk_limited": "position, rate and acceleration continuous; bounded jerk 60 |D| / T^3",
    "cubic": "position and rate continuous",
}
#: The coordinates a waypoint moves, after its time.
MANEUVER_COORDS: tuple[str, ...] = ("th2", "s")
#: How close the first waypoint must be to the operating point [rad, m].
MANEUVER_POSE_TOL: float = 1e-9
_UNITS = {"th2": "rad", "s": "m"}
#: Peaks over a segment of |rate| T / |D|, |acc| T^2 / |D|, |jerk| T^3 / |D| (inside).
_PEAKS = {"jerk_limited": (15.0 / 8.0, 10.0 / math.sqrt(3.0), 60.0),
          "cubic": (1.5, 6.0, 12.0)}


def _row(row, i: int, name: str) -> tuple[float, float, float]:
    try:
        vals = [float(v) for v in row]
    except (TypeError, ValueError):
        raise ValueError(f"{name}[{i}] must be [t, th2, s] (s, rad, m), got {row!r}") from None
    if len(vals) != 3 or isinstance(row, str) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{name}[{i}] must be three finite numbers [t, th2, s] (s, rad, m), "
                         f"got {row!r}")
    if vals[2] <= 0:
        raise ValueError(f"{name}[{i}]: s must be > 0 m, got {vals[2]:g}")
    return vals[0], vals[1], vals[2]


def check_waypoints(waypoints, operating_point: Mapping[str, float] | None = None,
                    name: str = "waypoints") -> np.ndarray:
    """The waypoints checked against the rules of the module docstring.

    Parameters
    ----------
    waypoints : sequence of [t, th2, s]
        Times [s], luffing angles [rad], extensions [m].
    operating_point : mapping, optional
        ``{"th2": rad, "s": m}``: the first waypoint's pose must equal it.
    name : str, optional
        The argument's name in messages (e.g. ``"maneuver.waypoints"``).

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Read-only.

    Raises
    ------
    ValueError
        Naming the waypoint's index, its values and the rule broken.
    """
    if isinstance(waypoints, str | bytes) or not hasattr(waypoints, "__len__"):
        raise ValueError(f"{name} must be a list of [t, th2, s], got {waypoints!r}")
    if len(waypoints) < 2:
        raise ValueError(f"{name} must have at least 2 waypoints [t, th2, s], got "
                         f"{len(waypoints)}")
    W = np.array([_row(r, i, name) for i, r in enumerate(waypoints)])
    if W[0, 0] < 0:
        raise ValueError(f"{name}[0]: the first time must be >= 0 s, got {W[0, 0]:g}")
    for i in range(1, len(W)):
        if not W[i, 0] > W[i - 1, 0]:
            raise ValueError(f"{name}: times must be strictly increasing: {name}[{i}] t = "
                             f"{W[i, 0]:g} s <= {name}[{i - 1}] t = {W[i - 1, 0]:g} s")
    if operating_point is not None:
        for j, c in enumerate(MANEUVER_COORDS, start=1):
            op = float(operating_point[c])
            if abs(W[0, j] - op) > MANEUVER_POSE_TOL:
                raise ValueError(
                    f"{name}[0]: the first pose must be the operating point: {c} = "
                    f"{W[0, j]:g} {_UNITS[c]}, operating_point {c} = {op:g} {_UNITS[c]}")
    W.setflags(write=False)
    return W


@dataclass(frozen=True, eq=False)
class ManeuverSamples:
    """A maneuver's pose at given times; arrays (n_t, 2), columns ``coords``.

    Attributes
    ----------
    t : numpy.ndarray, shape (n_t,)
        Times [s].
    pose, rate, acc, jerk : numpy.ndarray
        ``th2, s`` [rad, m], their rates [rad/s, m/s], accelerations [rad/s^2, m/s^2]
        and jerks [rad/s^3, m/s^3] (inside segments; impulses of the cubic profile at
        the waypoints are not included).
    coords : tuple of str
        ``("th2", "s")``.
    """

    t: np.ndarray
    pose: np.ndarray
    rate: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    coords: tuple[str, ...] = MANEUVER_COORDS

    def as_dict(self) -> dict:
        """JSON-able: ``t`` and per coordinate its pose, rate, acceleration, jerk."""
        out: dict = {"t": self.t.tolist(), "units": {"t": "s"}}
        for j, c in enumerate(self.coords):
            u = _UNITS[c]
            out[c] = {"pose": self.pose[:, j].tolist(), "rate": self.rate[:, j].tolist(),
                      "acc": self.acc[:, j].tolist(), "jerk": self.jerk[:, j].tolist()}
            out["units"][c] = {"pose": u, "rate": f"{u}/s", "acc": f"{u}/s^2",
                               "jerk": f"{u}/s^3"}
        return out

    def table(self) -> str:
        """One row per time: pose and rate."""
        rows = [f"{'t [s]':>9} {'th2 [rad]':>10} {'s [m]':>9} {'th2_dot':>10} {'s_dot':>10}"]
        rows += [f"{t:9.3f} {p[0]:10.5f} {p[1]:9.4f} {r[0]:10.3e} {r[1]:10.3e}"
                 for t, p, r in zip(self.t, self.pose, self.rate, strict=True)]
        return "\n".join(rows)


def _shape(profile: str, tau: np.ndarray):
    """Normalized position, rate, acc, jerk of a rest-to-rest segment at ``tau``."""
    if profile == "jerk_limited":
        return (tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2,
                60 * tau - 180 * tau**2 + 120 * tau**3, 60 - 360 * tau + 360 * tau**2)
    return (tau**2 * (3 - 2 * tau), 6 * tau * (1 - tau), 6 - 12 * tau,
            np.full_like(tau, -12.0))


@dataclass(frozen=True, eq=False)
class Maneuver:
    """Waypoints and a profile (module docstring).

    Parameters
    ----------
    waypoints : sequence of [t, th2, s]
        Checked by :func:`check_waypoints`.
    profile : {"jerk_limited", "cubic"}, optional
        The profile (:data:`MANEUVER_PROFILES`).
    operating_point : mapping, optional
        ``{"th2", "s"}`` the first waypoint must equal.
    """

    waypoints: np.ndarray
    profile: str = "jerk_limited"
    operating_point: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        if self.profile not in MANEUVER_PROFILES:
            raise ValueError(f"profile must be one of {', '.join(MANEUVER_PROFILES)}; got "
                             f"{self.profile!r}")
        op = self.operating_point
        W = check_waypoints(self.waypoints, op)
        object.__setattr__(self, "waypoints", W)
        if op is not None:
            object.__setattr__(self, "operating_point",
                               {c: float(op[c]) for c in MANEUVER_COORDS})

    @classmethod
    def from_table(cls, table: Mapping, operating_point: Mapping[str, float]) -> Maneuver:
        """A scenario's ``[maneuver]`` table (``waypoints``, ``profile``).

        Parameters
        ----------
        table : mapping
            The table.
        operating_point : mapping
            The scenario's ``[operating_point]``.

        Returns
        -------
        Maneuver

        Raises
        ------
        ScenarioError
            Naming ``maneuver.<key>`` and what is accepted.
        """
        if not isinstance(table, Mapping):
            raise ScenarioError("maneuver", f"must be a table, got {table!r}")
        bad = [k for k in table if k not in ("waypoints", "profile")]
        if bad:
            raise ScenarioError(f"maneuver.{bad[0]}", "unknown key; accepted: profile, "
                                "waypoints")
        if "waypoints" not in table:
            raise ScenarioError("maneuver.waypoints", "is required: [[t, th2, s], ...]")
        profile = table.get("profile", "jerk_limited")
        if profile not in MANEUVER_PROFILES:
            raise ScenarioError("maneuver.profile", "must be one of "
                                f"{', '.join(MANEUVER_PROFILES)}; got {profile!r}")
        try:
            W = check_waypoints(table["waypoints"], operating_point, "maneuver.waypoints")
        except ValueError as exc:
            raise ScenarioError("maneuver.waypoints", str(exc)) from None
        return cls(W, profile, operating_point)

    @property
    def duration(self) -> float:
        """Time of the last waypoint [s]."""
        return float(self.waypoints[-1, 0])

    def evaluate(self, t) -> ManeuverSamples:
        """Pose, rate, acceleration and jerk at times ``t``.

        Parameters
        ----------
        t : float or array_like
            Times [s], finite (any, also before the first and after the last waypoint).

        Returns
        -------
        ManeuverSamples
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ValueError(f"t must be finite times [s] (a scalar or 1-D), got shape "
                             f"{t.shape}")
        W = self.waypoints
        tw, P = W[:, 0], W[:, 1:]
        k = np.clip(np.searchsorted(tw, t, side="right") - 1, 0, len(tw) - 2)
        T = (tw[k + 1] - tw[k])[:, None]
        D = P[k + 1] - P[k]
        tau = np.clip((t - tw[k]) / T[:, 0], 0.0, 1.0)[:, None]
        inside = ((t > tw[0]) & (t < tw[-1]))[:, None]
        s0, s1, s2, s3 = _shape(self.profile, tau)
        pose = P[k] + D * s0
        return ManeuverSamples(t=t, pose=pose, rate=np.where(inside, D * s1 / T, 0.0),
                               acc=np.where(inside, D * s2 / T**2, 0.0),
                               jerk=np.where(inside, D * s3 / T**3, 0.0))

    def bounds(self) -> dict:
        """Closed-form peaks of ``|rate|``, ``|acc|``, ``|jerk|`` per coordinate.

        Returns
        -------
        dict
            ``{coord: {"rate", "acc", "jerk"}}`` [unit/s, unit/s^2, unit/s^3]: the
            maxima over the segments of ``c |D| / T^k`` (module docstring).
        """
        W = self.waypoints
        T = np.diff(W[:, 0])
        D = np.abs(np.diff(W[:, 1:], axis=0))
        cr, ca, cj = _PEAKS[self.profile]
        return {c: {"rate": float(np.max(cr * D[:, j] / T)),
                    "acc": float(np.max(ca * D[:, j] / T**2)),
                    "jerk": float(np.max(cj * D[:, j] / T**3))}
                for j, c in enumerate(MANEUVER_COORDS)}

    def as_dict(self) -> dict:
        """JSON-able: waypoints, profile, its continuity, the bounds and units."""
        return {"waypoints": self.waypoints.tolist(), "profile": self.profile,
                "continuity": MANEUVER_PROFILES[self.profile], "bounds": self.bounds(),
                "units": {"waypoints": ["s", "rad", "m"], "bounds": {
                    c: {"rate": f"{u}/s", "acc": f"{u}/s^2", "jerk": f"{u}/s^3"}
                    for c, u in _UNITS.items()}}}

    def table(self) -> str:
        """The waypoints and the peaks of the profile."""
        rows = [f"maneuver ({self.profile}: {MANEUVER_PROFILES[self.profile]})",
                f"{'t [s]':>9} {'th2 [rad]':>10} {'s [m]':>9}"]
        rows += [f"{t:9.3f} {a:10.5f} {b:9.4f}" for t, a, b in self.waypoints]
        for c, b in self.bounds().items():
            u = _UNITS[c]
            rows.append(f"peak {c}: rate {b['rate']:.4g} {u}/s, acc {b['acc']:.4g} {u}/s^2, "
                        f"jerk {b['jerk']:.4g} {u}/s^3")
        return "\n".join(rows)
