"""Where the two-point hull model of the wave forces holds: waves longer than the hull.

:func:`~crane_lti.models.waves.hull_wave_forces` drives the buoyancy springs at H1 and H2
with the elevation at (or averaged about) two hull points. That is valid for waves much
longer than the hull, below about :data:`HULL_OMEGA_MAX` = 1 rad/s (a 63 m wave at
g = 10, about twice the H1-H2 distance). A sea is judged by the share of its elevation energy
``m0 = sum_i a_i^2 / 2`` carried by components above that frequency: more than
:data:`HULL_SHARE_MAX` (25 %) is warned (:class:`~crane_lti.errors.HullModelValidityWarning`)
or, with ``validity="error"``, an error (:class:`~crane_lti.errors.HullModelValidityError`).
A regular sea has the share 0 or 1: its one frequency is below or above the limit. The
JONSWAP spectrum of Hs 2 m, Tp 10 s, gamma 3.3 has 11.6 % of m0 above 1 rad/s (its
realizations of 400 components 11.0 % to 11.9 % over 200 seeds); Tp 8 s has 24.8 %
(realizations 23.6 % to 25.6 %: some warn), Tp 7.5 s 30.4 %. The rule judges the
realization whose forces are computed.
"""

from __future__ import annotations

import warnings

import numpy as np

from crane_lti.errors import HullModelValidityError, HullModelValidityWarning

__all__ = [
    "HULL_OMEGA_MAX",
    "HULL_SHARE_MAX",
    "VALIDITIES",
    "check_hull_validity",
    "energy_share_above",
]

#: Upper frequency [rad/s] of the two-point hull model (waves much longer than the hull).
HULL_OMEGA_MAX = 1.0
#: Largest share of a sea's elevation energy above :data:`HULL_OMEGA_MAX` taken quietly.
HULL_SHARE_MAX = 0.25
#: What a sea beyond the hull model's validity does: warn (default), raise, or pass.
VALIDITIES = ("warn", "error", "ignore")


def energy_share_above(amplitudes, omegas, omega: float = HULL_OMEGA_MAX) -> float:
    """Share of the elevation energy ``sum a_i^2 / 2`` in components with ``w_i > omega``.

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Component amplitudes [m].
    omegas : array_like, shape (n,)
        Their angular frequencies [rad/s].
    omega : float, optional
        The frequency [rad/s] (default :data:`HULL_OMEGA_MAX`).

    Returns
    -------
    float
        In [0, 1]; 0 for a sea without energy.
    """
    energy = 0.5 * np.asarray(amplitudes, dtype=float) ** 2
    total = float(energy.sum())
    if not total > 0:
        return 0.0
    return float(energy[np.asarray(omegas, dtype=float) > omega].sum() / total)


def _message(share: float, omegas: np.ndarray, validity: str) -> str:
    lo, hi = float(omegas.min()), float(omegas.max())
    span = (f"its one frequency is {lo:.4g} rad/s" if lo == hi
            else f"its components span {lo:.4g} to {hi:.4g} rad/s")
    limit = f"more than {100.0 * HULL_SHARE_MAX:g} %"
    if validity == "error":
        rule = f"with validity='error' {limit} is an error; 'warn' or 'ignore' accepts the sea"
    else:
        rule = f"{limit} is warned; validity='error' makes it an error, 'ignore' accepts the sea"
    return (f"hull_wave_forces: {100.0 * share:.1f} % of the sea's elevation energy lies "
            f"above {HULL_OMEGA_MAX:g} rad/s ({span}), outside the two-point hull model, "
            f"valid below about {HULL_OMEGA_MAX:g} rad/s (waves much longer than the hull): "
            f"its forces are not meaningful there; {rule} (waves.validity in a scenario "
            "file)")


def check_hull_validity(amplitudes, omegas, validity: str = "warn", *,
                        stacklevel: int = 2) -> float:
    """Check that a sea lies mostly inside the hull model's validity (below 1 rad/s).

    Parameters
    ----------
    amplitudes : array_like, shape (n,)
        Component amplitudes [m] of the sea.
    omegas : array_like, shape (n,)
        Their angular frequencies [rad/s].
    validity : {"warn", "error", "ignore"}, optional
        What more than :data:`HULL_SHARE_MAX` of the energy above :data:`HULL_OMEGA_MAX`
        does: a :class:`~crane_lti.errors.HullModelValidityWarning` (default), a
        :class:`~crane_lti.errors.HullModelValidityError`, or nothing.
    stacklevel : int, optional
        Of the warning, counted from the caller of this function (default 2: the caller).

    Returns
    -------
    float
        The share of the energy above :data:`HULL_OMEGA_MAX`, in [0, 1].

    Raises
    ------
    HullModelValidityError
        With ``validity="error"``, naming the share, the sea's frequencies and the limit.
    ValueError
        For an unknown ``validity``.
    """
    if not isinstance(validity, str) or validity not in VALIDITIES:
        raise ValueError(f"validity must be one of {', '.join(VALIDITIES)}; got {validity!r}")
    share = energy_share_above(amplitudes, omegas)
    if share > HULL_SHARE_MAX and validity != "ignore":
        msg = _message(share, np.asarray(omegas, dtype=float).reshape(-1), validity)
        if validity == "error":
            raise HullModelValidityError(msg, share)
        warnings.warn(msg, HullModelValidityWarning, stacklevel=stacklevel + 1)
    return share
