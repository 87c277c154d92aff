"""Physical parameters of the floating telescopic crane.

The defaults are those of ``docs/parameters.md``: every value that the report's
Problem 2 equations (7a)-(7c) pin down exactly, plus plausible chosen values for the
rest. They are defaults, never constants: every field can be overridden with
:meth:`CraneParams.replace` or at construction.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType

from crane_lti.checks import as_float

__all__ = ["PHYSICAL_RANGES", "CraneParams"]

#: Fields that must be strictly positive (masses, inertias, stiffnesses, lengths, g).
_POSITIVE = (
    "m1", "J1", "m2", "J2", "m3", "J3", "b", "h1", "h2", "l1",
    "kw", "k1", "k2", "g",
)
#: Fields that must be non-negative (dampers, a point load, offsets that may vanish).
_NONNEGATIVE = ("mL", "l2", "l4", "s0", "dw", "dt", "d")
#: The physical range of each field beyond its sign: (lowest, highest, unit). Generous
#: (1e12 kg is over a thousand times the heaviest ship), they keep the derived quantities
#: finite (weights at most 4e15 N, static sinkage at most 2e21 m); outside them a value is
#: physically meaningless (``mL = 1e308`` overflows the weights to inf).
#: docs/parameters.md tabulates them.
PHYSICAL_RANGES: Mapping[str, tuple[float, float, str]] = MappingProxyType({
    **dict.fromkeys(("m1", "m2", "m3", "mL"), (0.0, 1e12, "kg")),
    **dict.fromkeys(("J1", "J2", "J3"), (0.0, 1e18, "kg m^2")),
    **dict.fromkeys(("b", "h1", "h2", "l1", "l2", "l4", "s0"), (0.0, 1e4, "m")),
    **dict.fromkeys(("kw", "k1", "k2"), (1e-6, 1e14, "N/m")),
    **dict.fromkeys(("dw", "d"), (0.0, 1e14, "N s/m")),
    "dt": (0.0, 1e18, "N m s/rad"),
    "g": (0.0, 1e3, "m/s^2"),
})


def _physical(name: str, value: float) -> None:
    """Raise for a value of the right sign outside the field's physical range."""
    low, high, unit = PHYSICAL_RANGES[name]
    if low <= value <= high:
        return
    opening = "[" if low > 0.0 or name in _NONNEGATIVE else "("
    raise ValueError(
        f"CraneParams.{name} = {value:g} {unit} is physically meaningless: accepted "
        f"{opening}{low:g}, {high:g}] {unit}"
    )


@dataclass(frozen=True)
class CraneParams:
    """Parameters of the crane, in SI units.

    Parameters
    ----------
    m1, J1 : float
        Mass [kg] and pitch inertia about CM1 [kg m^2] of the vessel (body 1).
    m2, J2 : float
        Mass [kg] and inertia about CM2 [kg m^2] of the luffing arm (body 2).
    m3, J3 : float
        Mass [kg] and inertia about CM3 [kg m^2] of the telescopic rod (body 3).
    mL : float
        Point load at P [kg].
    b : float
        Half distance between the buoyancy points H1, H2 [m].
    h1 : float
        Depth of H1, H2 below CM1 in the boat frame [m].
    h2 : float
        Height of the revolute joint A above CM1 in the boat frame [m].
    l1 : float
        Distance A -> CM2 along the arm; B is l1 above A on the boat [m].
    l2, l4 : float
        Telescope offsets [m]: the spring k2 is unstretched at s = l2 + l4, and P lies
        l4 beyond CM3 along the arm.
    s0 : float
        Extension at which the Problem 2 model locks the rod [m].
    kw, dw : float
        Buoyancy spring [N/m] and damper [N s/m] at each of H1, H2.
    k1 : float
        Cable spring between B and CM2 (zero unstretched length) [N/m].
    dt : float
        Rotational damper at the revolute joint [N m s/rad].
    k2, d : float
        Telescope spring [N/m] and damper [N s/m].
    g : float
        Gravitational acceleration [m/s^2].

    Raises
    ------
    TypeError
        If a value is not a real number (booleans and strings are rejected).
    ValueError
        If a value is not finite, a mass, inertia, stiffness or main
        length is not > 0, or a damper, load or offset is < 0; or if it lies outside
        its physical range (:data:`PHYSICAL_RANGES`, e.g. masses at most 1e12 kg,
        stiffnesses in [1e-6, 1e14] N/m): "physically meaningless". The message names
        the field, its value and the accepted range.

    Examples
    --------
    >>> p = CraneParams()
    >>> p.kw
    32000000.0
    >>> CraneParams().replace(mL=1e6).mL
    1000000.0
    """

    m1: float = 30.0e6
    J1: float = 9562.5e6
    m2: float = 1.0e6
    J2: float = 900.0e6
    m3: float = 0.5e6
    J3: float = 21.5e6
    mL: float = 0.5e6
    b: float = 15.0
    h1: float = 5.0
    h2: float = 10.0
    l1: float = 25.0
    l2: float = 15.0
    l4: float = 5.0
    s0: float = 20.0
    kw: float = 32.0e6
    dw: float = 22.4e6
    k1: float = 1.16e6
    dt: float = 3.0e8
    k2: float = 5.0e6
    d: float = 1.0e6
    g: float = 10.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            name = f"CraneParams.{f.name}"
            if f.name in _POSITIVE:
                value = as_float(value, name, low=0.0, low_open=True)
            elif f.name in _NONNEGATIVE:
                value = as_float(value, name, low=0.0)
            else:  # pragma: no cover - every field is in one of the lists
                value = as_float(value, name)
            _physical(f.name, value)
            object.__setattr__(self, f.name, value)

    def replace(self, **changes: float) -> CraneParams:
        """Return a copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : float
            New values by field name.

        Returns
        -------
        CraneParams
            The new parameter set.

        Raises
        ------
        TypeError
            If a name is not a field of :class:`CraneParams`.
        """
        unknown = set(changes) - set(self.names())
        if unknown:
            raise TypeError(
                f"unknown CraneParams field(s) {sorted(unknown)}; "
                f"accepted: {', '.join(self.names())}"
            )
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Names of all parameters, in declaration order."""
        return tuple(f.name for f in fields(cls))

    def as_dict(self) -> dict[str, float]:
        """All parameters as a plain ``{name: value}`` dictionary."""
        return {n: getattr(self, n) for n in self.names()}

    @property
    def total_mass(self) -> float:
        """m1 + m2 + m3 + mL [kg]."""
        return self.m1 + self.m2 + self.m3 + self.mL
