"""The search box of the equilibria and the metric of their coordinates.

:func:`default_bounds` is the box that :func:`~crane_lti.analysis.equilibria.find_equilibria`
searches; :func:`coordinate_scales`, its widths, is the unit of every scaled distance
between poses (the merge tolerance of the search, the distance of
:func:`~crane_lti.analysis.equilibria.match_equilibrium`). Angles (th1, th2)
compare modulo 2 pi. The helpers of the package (not on its face): the check of the
constant inputs and the angle wrapping.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crane_lti.models.nonlinear import CraneModel

__all__ = ["default_bounds", "coordinate_scales"]

_ANGLES = ("th1", "th2")


def default_bounds(model: CraneModel) -> dict[str, tuple[float, float]]:
    """Default search box: th1 in [-pi/2, pi/2], th2 in [-pi, pi], y1 and s generous.

    y1 in [-L, L] with L = h1 + h2 + l1 + g m_total / (2 kw) (the crane's height plus
    the static sinkage of the buoyancy springs), s in [0, 2 (l2 + l4)].

    Parameters
    ----------
    model : CraneModel
        The model (its parameters and coordinates).

    Returns
    -------
    dict
        ``{coordinate: (lo, hi)}``.
    """
    p = model.params
    L = p.h1 + p.h2 + p.l1 + p.g * p.total_mass / (2.0 * p.kw)
    b = {"y1": (-L, L), "th1": (-np.pi / 2, np.pi / 2), "th2": (-np.pi, np.pi)}
    if "s" in model.coords:
        b["s"] = (0.0, 2.0 * (p.l2 + p.l4))
    return b


def coordinate_scales(model: CraneModel) -> dict[str, float]:
    """Scale of each coordinate: the width of its :func:`default_bounds` interval.

    The unit of the scaled distances of
    :func:`~crane_lti.analysis.equilibria.find_equilibria` (merge tolerance) and
    :func:`~crane_lti.analysis.equilibria.nearest`: y1 by 2 L (twice the crane's height
    plus the static sinkage), th1 by pi, th2 by 2 pi, s by 2 (l2 + l4).

    Parameters
    ----------
    model : CraneModel
        The model (its parameters and coordinates).

    Returns
    -------
    dict
        ``{coordinate: scale}`` [m or rad].
    """
    return {c: float(hi - lo) for c, (lo, hi) in default_bounds(model).items()}


def check_inputs(u) -> np.ndarray:
    """The constant inputs ``(Fw1, Fw2, M, F)``: 4 finite floats, zeros if None."""
    u = np.zeros(4) if u is None else np.asarray(u, dtype=float)
    if u.shape != (4,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be 4 finite inputs (Fw1, Fw2, M, F), got {u!r}")
    return u


def wrap_angles(model: CraneModel, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Shift angles by multiples of 2 pi into [lo, hi] where possible."""
    q = q.copy()
    for i, c in enumerate(model.coords):
        if c in _ANGLES:
            k = np.ceil((lo[i] - q[i]) / (2 * np.pi) - 1e-12)
            shifted = q[i] + 2 * np.pi * k
            if shifted <= hi[i] + 1e-9:
                q[i] = shifted
    return q


def wrapped_difference(coords: Sequence[str], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` with angle differences wrapped into [-pi, pi)."""
    d = np.array(a, dtype=float) - np.array(b, dtype=float)
    for i, c in enumerate(coords):
        if c in _ANGLES:
            d[..., i] = (d[..., i] + np.pi) % (2 * np.pi) - np.pi
    return d
