"""An uncertainty set of the crane: what the plant and the sea may be, as one object.

:class:`Uncertainty` holds ranges, with the syntax of a scenario file's
``[uncertainty]`` table and of the constructor alike::

    [uncertainty]
    kw = [-0.2, 0.2]       # CraneParams fields: relative ranges, p = p_nominal (1 + u)
    k1 = [-0.1, 0.1]
    lag = [0.0, 0.1]       # s: actuator time constant, one value per run, on M and F
    delay = [1, 2]         # samples of loop delay, integers, inclusive
    Hs = [1.0, 4.0]        # sea state: absolute ranges (m, s, -)
    Tp = [9.0, 13.0]
    gamma = [1.0, 7.0]
    heading = [0.0, 3.141592653589793]   # a list of values, one drawn with equal weight

    Uncertainty(kw=(-0.2, 0.2), k1=(-0.1, 0.1), lag=(0.0, 0.1), heading=(0.0, math.pi))

* :meth:`Uncertainty.draw` draws one plant and sea from a seed: independent uniform
  draws, each key from its own stream (``SeedSequence(seed, spawn_key=(2, i))``, ``i``
  the key's place in :data:`KEYS`), so that adding a key to a set leaves the draws of
  the others unchanged, and the draw is the same on any machine and process.
* :meth:`Uncertainty.vertices` are the corners: every CraneParams range at both ends,
  ``lag`` and ``delay`` at their extremes (the sea is not a corner: a design knows its
  sea state); :meth:`Uncertainty.interior` seeded points inside.
* :meth:`Uncertainty.default` is the crane's realistic set (see there).

Every point is an :class:`UncertainPoint` (absolute values, JSON-ready by
:meth:`UncertainPoint.as_dict`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from crane_lti.checks import as_float, as_int
from crane_lti.errors import ScenarioError
from crane_lti.params import CraneParams

__all__ = ["KEYS", "SEA_KEYS", "UncertainPoint", "Uncertainty", "box_vertices"]

#: Keys of the loop: actuator lag [s] and loop delay [samples].
LOOP_KEYS: tuple[str, ...] = ("lag", "delay")
#: Keys of the sea state: Hs [m], Tp [s], gamma [-] (ranges), heading [rad] (values).
SEA_KEYS: tuple[str, ...] = ("Hs", "Tp", "gamma", "heading")
#: Every key an uncertainty set accepts, in the order of their random streams.
KEYS: tuple[str, ...] = CraneParams.names() + LOOP_KEYS + SEA_KEYS
#: Accepted absolute ranges: lag [s], delay [samples], Hs [m], Tp [s], gamma [-].
LIMITS: dict[str, tuple[float, float]] = {
    "lag": (0.0, 10.0), "delay": (0, 5), "Hs": (0.0, 30.0), "Tp": (1.0, 30.0),
    "gamma": (1.0, 10.0)}
#: Spawn key of the uncertainty streams (the sea realization uses the seed itself, the
#: sensor noise spawn key 1).
STREAM = 2


def box_vertices(ranges: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The ``2^p`` corners of a box (a range with ``low == high`` gives one value).

    Parameters
    ----------
    ranges : mapping
        ``{name: (low, high)}``.

    Returns
    -------
    list of dict
        ``{name: value}`` per vertex, the first name varying slowest.

    Raises
    ------
    ValueError
        For a range that is not ``(low, high)`` with finite ``low <= high``.
    """
    lims = []
    for k, r in ranges.items():
        if isinstance(r, str) or not isinstance(r, Sequence) or len(r) != 2:
            raise ValueError(f"ranges[{k!r}] must be (low, high), got {r!r}")
        lo, hi = (as_float(v, f"ranges[{k!r}]") for v in r)
        if not lo <= hi:
            raise ValueError(f"ranges[{k!r}] must be (low, high) with low <= high, got {r!r}")
        lims.append((lo,) if lo == hi else (lo, hi))
    return [dict(zip(ranges, c, strict=True)) for c in itertools.product(*lims)]


@dataclass(frozen=True)
class UncertainPoint:
    """One point of an uncertainty set, in absolute values.

    Attributes
    ----------
    params : dict
        ``{CraneParams field: value}`` of the uncertain fields (SI).
    lag : float or None
        Actuator time constant on M and F [s] (None: not uncertain).
    delay : int or None
        Loop delay [samples] (None: not uncertain).
    sea : dict
        The drawn ``Hs`` [m], ``Tp`` [s], ``gamma``, ``heading`` [rad] (those in the set).
    seed : int or None
        The seed it was drawn from (None for a vertex).
    """

    params: dict = field(default_factory=dict)
    lag: float | None = None
    delay: int | None = None
    sea: dict = field(default_factory=dict)
    seed: int | None = None

    def crane_params(self, nominal: CraneParams | None = None) -> CraneParams:
        """The plant's parameters: ``nominal`` with this point's fields.

        Parameters
        ----------
        nominal : CraneParams, optional
            Default :class:`CraneParams`.

        Returns
        -------
        CraneParams
        """
        return (CraneParams() if nominal is None else nominal).replace(**self.params)

    def as_dict(self) -> dict:
        """The point as a JSON-ready dict (``params``, ``lag``, ``delay``, ``sea``, ``seed``).

        Returns
        -------
        dict
        """
        return {"params": dict(self.params), "lag": self.lag, "delay": self.delay,
                "sea": dict(self.sea), "seed": self.seed}


def _range(key: str, value) -> tuple[float, float]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValueError(f"{key} must be [low, high], got {value!r}")
    lo, hi = (as_float(v, key) for v in value)
    if not lo <= hi:
        raise ValueError(f"{key} must be [low, high] with low <= high, got {value!r}")
    return lo, hi


def _check(key: str, value) -> tuple:
    """The checked range (or list of headings) of one key."""
    if key == "heading":
        if isinstance(value, str) or not isinstance(value, Sequence) or not value:
            raise ValueError(f"heading must be a non-empty list of angles [rad], got {value!r}")
        return tuple(as_float(v, f"heading[{i}]") for i, v in enumerate(value))
    lo, hi = _range(key, value)
    if key in CraneParams.names():
        if lo <= -1.0:
            raise ValueError(f"{key} is a relative range [low, high] with low > -1 "
                             f"(p = p_nominal (1 + u)), got {list(value)}")
        return lo, hi
    a, b = LIMITS[key]
    if key == "delay":
        lo, hi = (as_int(v, "delay") for v in value)
    if not (a <= lo and hi <= b):
        raise ValueError(f"{key} must lie in [{a:g}, {b:g}], got {list(value)}")
    return lo, hi


class Uncertainty:
    """An uncertainty set of the crane (see the module docstring for the keys).

    Parameters
    ----------
    **ranges
        ``field = (low, high)`` relative for CraneParams fields (``low > -1``);
        ``lag = (low, high)`` [s] in [0, 10]; ``delay = (low, high)`` whole samples in
        [0, 5]; ``Hs`` [m] in [0, 30], ``Tp`` [s] in [1, 30], ``gamma`` in [1, 10];
        ``heading = (angle, ...)`` [rad], one value drawn with equal weight.

    Raises
    ------
    ValueError
        Naming the key and the accepted range.
    TypeError
        For an unknown key (naming it and the accepted ones) or a non-integer delay.
    """

    __slots__ = ("_ranges",)

    def __init__(self, **ranges) -> None:
        bad = [k for k in ranges if k not in KEYS]
        if bad:
            raise TypeError(f"unknown uncertainty key {bad[0]!r}; accepted: CraneParams "
                            f"fields, {', '.join(LOOP_KEYS + SEA_KEYS)}")
        self._ranges = {k: _check(k, ranges[k]) for k in KEYS if k in ranges}

    @classmethod
    def default(cls) -> Uncertainty:
        """The crane's realistic set.

        kw +-20 %, dw +-30 %, m1 +-5 %, J1 +-10 %, k1 +-10 %, d +-30 %, mL +-20 %,
        actuator lag 0-0.1 s, Hs 1-4 m, Tp 9-13 s (the hull model's validity: at Tp 7 s,
        39 % of the elevation energy lies above 1 rad/s), gamma 1-7, heading +x and -x.

        Returns
        -------
        Uncertainty
        """
        return cls(kw=(-0.2, 0.2), dw=(-0.3, 0.3), m1=(-0.05, 0.05), J1=(-0.1, 0.1),
                   k1=(-0.1, 0.1), d=(-0.3, 0.3), mL=(-0.2, 0.2), lag=(0.0, 0.1),
                   Hs=(1.0, 4.0), Tp=(9.0, 13.0), gamma=(1.0, 7.0), heading=(0.0, math.pi))

    @classmethod
    def from_table(cls, table: Mapping, where: str = "uncertainty") -> Uncertainty:
        """The set of a scenario file's ``[uncertainty]`` table.

        Parameters
        ----------
        table : mapping
            ``{key: [low, high]}`` (``heading``: a list of values).
        where : str, optional
            The table's key in messages.

        Returns
        -------
        Uncertainty

        Raises
        ------
        ScenarioError
            Naming ``<where>.<key>`` and the accepted range.
        """
        if not isinstance(table, Mapping):
            raise ScenarioError(where, f"must be a table of ranges, got {table!r}")
        for k, v in table.items():
            try:
                cls(**{k: v})
            except (TypeError, ValueError) as exc:
                raise ScenarioError(f"{where}.{k}", str(exc)) from None
        return cls(**table)

    # ------------------------------------------------------------------ contents
    @property
    def ranges(self) -> dict:
        """``{key: (low, high)}`` (``heading``: the values), in :data:`KEYS` order."""
        return dict(self._ranges)

    @property
    def params(self) -> dict[str, tuple[float, float]]:
        """The relative ranges of the CraneParams fields."""
        return {k: v for k, v in self._ranges.items() if k in CraneParams.names()}

    def drop(self, *keys: str) -> Uncertainty:
        """The set without ``keys`` (e.g. the sea: ``drop(*SEA_KEYS)``).

        Parameters
        ----------
        *keys : str
            Keys to leave out (absent ones are ignored).

        Returns
        -------
        Uncertainty
        """
        return Uncertainty(**{k: v for k, v in self._ranges.items() if k not in keys})

    def as_dict(self) -> dict:
        """The set as a JSON-ready table (the scenario file's syntax; round trip).

        Returns
        -------
        dict
        """
        return {k: list(v) for k, v in self._ranges.items()}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Uncertainty) and self._ranges == other._ranges

    def __hash__(self) -> int:
        return hash(tuple(self._ranges.items()))

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._ranges.items())
        return f"Uncertainty({inner})"

    def __getstate__(self):
        return self._ranges

    def __setstate__(self, state) -> None:
        self._ranges = state

    # ------------------------------------------------------------------ points
    def _point(self, values: Mapping, nominal: CraneParams, seed: int | None) -> UncertainPoint:
        base = nominal.as_dict()
        return UncertainPoint(
            params={k: base[k] * (1.0 + values[k]) for k in self.params},
            lag=None if "lag" not in values else float(values["lag"]),
            delay=None if "delay" not in values else int(values["delay"]),
            sea={k: float(values[k]) for k in SEA_KEYS if k in values}, seed=seed)

    def draw(self, seed: int, nominal: CraneParams | None = None) -> UncertainPoint:
        """One plant and sea drawn from ``seed`` (independent uniform draws per key).

        Parameters
        ----------
        seed : int
            The run's seed (>= 0).
        nominal : CraneParams, optional
            The nominal parameters the relative ranges scale (default CraneParams()).

        Returns
        -------
        UncertainPoint
        """
        seed = as_int(seed, "seed", low=0)
        nominal = CraneParams() if nominal is None else nominal
        values = {}
        for k, r in self._ranges.items():
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAM,
                                                                               KEYS.index(k))))
            if k == "heading":
                values[k] = r[int(rng.integers(len(r)))]
            elif k == "delay":
                values[k] = int(rng.integers(r[0], r[1] + 1))
            else:
                values[k] = float(rng.uniform(r[0], r[1]))
        return self._point(values, nominal, seed)

    def vertices(self, nominal: CraneParams | None = None) -> list[UncertainPoint]:
        """The corners: every CraneParams range at both ends, lag and delay at extremes.

        Parameters
        ----------
        nominal : CraneParams, optional
            The nominal parameters (default CraneParams()).

        Returns
        -------
        list of UncertainPoint
            ``2^p`` points (a range of zero width counts once), no sea.
        """
        nominal = CraneParams() if nominal is None else nominal
        box = {k: v for k, v in self._ranges.items() if k not in SEA_KEYS}
        return [self._point(v, nominal, None) for v in box_vertices(box)]

    def interior(self, n: int, seed: int = 0,
                 nominal: CraneParams | None = None) -> list[UncertainPoint]:
        """``n`` seeded points drawn inside the set (seeds spawned from ``seed``).

        Parameters
        ----------
        n : int
            Number of points (>= 0).
        seed : int, optional
            Root seed.
        nominal : CraneParams, optional
            The nominal parameters (default CraneParams()).

        Returns
        -------
        list of UncertainPoint
        """
        n = as_int(n, "n", low=0)
        seeds = np.random.SeedSequence(as_int(seed, "seed", low=0)).generate_state(n)
        return [self.draw(int(s), nominal) for s in seeds]
