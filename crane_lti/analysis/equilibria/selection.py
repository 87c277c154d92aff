"""Equilibria and the choice among them: the result types and the one matching rule.

* :class:`Equilibrium` (a point with its residual, eigenvalues, verdict and
  linearization), built by :func:`make_equilibrium`; :class:`EquilibriumList`, the
  list of a search with how complete it is.
* :func:`match_equilibrium` chooses the equilibrium nearest a target pose (scaled
  distance of :func:`~crane_lti.analysis.equilibria.coordinate_scales`, angles modulo
  2 pi) and reports it as an :class:`EquilibriumMatch`; :func:`nearest` returns the
  point only.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from crane_lti.analysis.equilibria.box import check_inputs, coordinate_scales, wrapped_difference
from crane_lti.analysis.linearization import LinearModel, linearize
from crane_lti.checks import as_bool, as_float, check_names
from crane_lti.errors import OperatingPointError, OperatingPointWarning
from crane_lti.models.nonlinear import CraneModel

__all__ = [
    "Equilibrium",
    "EquilibriumList",
    "EquilibriumMatch",
    "make_equilibrium",
    "match_equilibrium",
    "nearest",
]

#: Default tolerance of :func:`nearest`, as a fraction of each coordinate's scale.
NEAREST_TOL = 0.1


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A static equilibrium ``dV/dq(q) = S(q) u`` with its stability.

    Attributes
    ----------
    q : numpy.ndarray, shape (n,)
        Coordinates, named by ``coords``.
    u : numpy.ndarray, shape (4,)
        Inputs (Fw1, Fw2, M, F) held constant.
    coords : tuple of str
        Coordinate names.
    residual : float
        Norm of the static residual at ``q`` [N, N m] (SI, unrounded ``q``).
    eigenvalues : numpy.ndarray
        Eigenvalues of the linearized state matrix, sorted by real part, descending.
    verdict : str
        ``"stable"`` (all real parts < 0), ``"unstable"`` (one > 0) or ``"marginal"``.
    linear : LinearModel
        The linearization at this point.
    """

    q: np.ndarray
    u: np.ndarray
    coords: tuple[str, ...]
    residual: float
    eigenvalues: np.ndarray
    verdict: str
    linear: LinearModel = field(repr=False)

    @property
    def stable(self) -> bool:
        """True if asymptotically stable (all eigenvalues in the open left half plane)."""
        return self.verdict == "stable"

    def __getitem__(self, name: str) -> float:
        """Coordinate value by name, e.g. ``eq["th2"]``."""
        check_names(name, self.coords, "coordinate")
        return float(self.q[self.coords.index(name)])

    def as_dict(self) -> dict:
        """JSON-able dictionary: coordinates by name, ``residual`` and ``stable``."""
        d = {c: float(v) for c, v in zip(self.coords, self.q, strict=True)}
        d["residual"] = self.residual
        d["stable"] = self.stable
        return d

    def __repr__(self) -> str:
        qs = ", ".join(f"{c}={v:.6g}" for c, v in zip(self.coords, self.q, strict=True))
        return f"Equilibrium({qs}; residual={self.residual:.2e}, {self.verdict})"


def _classify(eigs: np.ndarray, tol: float = 1e-9) -> str:
    scale = max(1.0, float(np.max(np.abs(eigs))))
    top = float(np.max(eigs.real))
    if top < -tol * scale:
        return "stable"
    if top > tol * scale:
        return "unstable"
    return "marginal"


def make_equilibrium(model: CraneModel, q, u=None) -> Equilibrium:
    """Build an :class:`Equilibrium` at ``q`` (checked) with eigenvalues and verdict.

    Parameters
    ----------
    model : CraneModel
        The model.
    q : array_like, shape (n,)
        An equilibrium (the static residual must vanish to rounding).
    u : array_like, shape (4,), optional
        Constant inputs (zero if omitted).

    Returns
    -------
    Equilibrium

    Raises
    ------
    NotAnEquilibriumError
        If ``q`` is not an equilibrium.
    """
    u = check_inputs(u)
    lin = linearize(model, np.asarray(q, dtype=float), u)
    eigs = np.linalg.eigvals(lin.A)
    eigs = eigs[np.lexsort((eigs.imag, -eigs.real))]
    return Equilibrium(
        q=lin.q0,
        u=u,
        coords=model.coords,
        residual=lin.residual,
        eigenvalues=eigs,
        verdict=_classify(eigs),
        linear=lin,
    )


class EquilibriumList(list):
    """The list returned by :func:`find_equilibria`, with how complete it is.

    A plain list of :class:`Equilibrium` (stable ones first) with attributes.

    Parameters
    ----------
    items : iterable of Equilibrium
        The equilibria.
    starts, distinct, new : sequence of int
        Per batch: starting points, distinct roots found, roots first found.
    complete : bool
        Whether the last doubling found nothing new.

    Attributes
    ----------
    starts : tuple of int
        Number of starting points of each batch (the first ``n_starts``, then each
        batch doubles the total).
    distinct : tuple of int
        Distinct equilibria found by each batch alone.
    new : tuple of int
        Equilibria first found by each batch.
    complete : bool
        True if the last batch (a doubling of the starts) found no new equilibrium.
    """

    def __init__(self, items, *, starts=(), distinct=(), new=(), complete=True) -> None:
        super().__init__(items)
        self.starts = tuple(starts)
        self.distinct = tuple(distinct)
        self.new = tuple(new)
        self.complete = bool(complete)

    @property
    def n_starts(self) -> int:
        """Total number of starting points used."""
        return int(sum(self.starts))


@dataclass(frozen=True, eq=False)
class EquilibriumMatch:
    """The equilibrium chosen for a target pose, with how far it lies from it.

    Attributes
    ----------
    equilibrium : Equilibrium
        The nearest candidate (by :attr:`distance`).
    target : dict
        ``{coordinate: value}`` asked for.
    deviation : dict
        ``{coordinate: equilibrium - target}`` over the target's coordinates [m, rad]
        (angle differences wrapped into [-pi, pi)).
    distance : float
        Scaled distance ``sqrt(sum((deviation_c / scale_c)^2))``, with
        ``scale_c`` from :func:`coordinate_scales` (default box widths).
    tol : dict
        ``{coordinate: tolerance}`` [m, rad] on ``|deviation|``.
    within_tol : bool
        True if every ``|deviation_c| <= tol_c``.
    on_branch : bool
        True if no equilibrium of ``equilibria`` (stable or not) lies nearer the
        target than the chosen one: with ``stable_only``, False means the target's own
        branch is unstable and a stable point elsewhere was chosen.
    stable_only : bool
        Whether only asymptotically stable candidates were considered.
    n_candidates : int
        Number of candidates considered.
    equilibria : EquilibriumList or tuple of Equilibrium
        All equilibria it was chosen from (stable or not), as given (the
        :class:`EquilibriumList` of :func:`choose_operating_point`, with its
        completeness).
    """

    equilibrium: Equilibrium
    target: dict[str, float]
    deviation: dict[str, float]
    distance: float
    tol: dict[str, float]
    within_tol: bool
    on_branch: bool
    stable_only: bool
    n_candidates: int
    equilibria: Sequence[Equilibrium] = field(repr=False)

    @property
    def moved(self) -> bool:
        """True if the chosen point is off the target's branch: outside ``tol``, or an
        (unstable) equilibrium lies nearer the target."""
        return not (self.within_tol and self.on_branch)

    @property
    def q(self) -> np.ndarray:
        """Coordinates of the chosen equilibrium."""
        return self.equilibrium.q

    def describe(self) -> str:
        """One line: target, chosen point, deviations against tolerances."""
        kind = "stable " if self.stable_only else ""
        devs = ", ".join(
            f"{c} {self.deviation[c]:+.4g} (tol {self.tol[c]:.3g})" for c in self.deviation
        )
        tgt = ", ".join(f"{c}={v:.6g}" for c, v in self.target.items())
        branch = "" if self.on_branch else "; an unstable equilibrium lies nearer"
        return (
            f"nearest {kind}equilibrium to ({tgt}) is {self.equilibrium!r}: deviation {devs}; "
            f"scaled distance {self.distance:.3g}{branch}"
        )


_ON_FAR = ("raise", "warn", "ignore")


def _scales_of(e: Equilibrium) -> dict[str, float]:
    model = e.linear.model
    if isinstance(model, CraneModel):
        return coordinate_scales(model)
    return {c: 1.0 for c in e.coords}


def match_equilibrium(
    equilibria: Sequence[Equilibrium],
    q,
    stable_only: bool = False,
    *,
    tol: Mapping[str, float] | None = None,
    on_far: str = "raise",
) -> EquilibriumMatch:
    """The equilibrium nearest to a target pose, with its deviation and distance.

    The distance is scaled per coordinate by :func:`coordinate_scales` (the widths of
    the default box: y1 by 2 L, th1 by pi, th2 by 2 pi, s by 2 (l2 + l4)), so that
    metres and radians compare; angle differences are taken modulo 2 pi. The match
    is accepted (not ``moved``) if each coordinate lies within its tolerance and no
    equilibrium at all (stable or not) lies nearer the target than the chosen one.

    Parameters
    ----------
    equilibria : sequence of Equilibrium
        Candidates (e.g. from :func:`find_equilibria`).
    q : array_like or dict
        Target coordinates (all of them), or a dict ``{name: value}`` comparing only
        those names.
    stable_only : bool, optional
        Consider only asymptotically stable equilibria.
    tol : dict, optional
        ``{coordinate: tolerance}`` [m, rad], > 0, on ``|equilibrium - target|``;
        coordinates not given get 0.1 times their scale (9 m on y1, 0.314 rad on
        th1, 0.628 rad on th2, 4 m on s with the default parameters).
    on_far : {"raise", "warn", "ignore"}, optional
        What to do when the nearest candidate is ``moved`` (outside ``tol``, or an
        unstable equilibrium lies nearer the target): raise
        :class:`~crane_lti.errors.OperatingPointError` (default), warn with
        :class:`~crane_lti.errors.OperatingPointWarning`, or return it silently
        (``moved`` is True in both latter cases).

    Returns
    -------
    EquilibriumMatch

    Raises
    ------
    OperatingPointError
        If there is no (stable) candidate, or the nearest is ``moved`` and ``on_far``
        is ``"raise"``.
    ValueError
        Malformed target, tolerances or ``on_far``.
    """
    stable_only = as_bool(stable_only, "stable_only")
    if on_far not in _ON_FAR:
        raise ValueError(f"on_far must be one of {_ON_FAR}, got {on_far!r}")
    if not isinstance(equilibria, EquilibriumList):
        equilibria = tuple(equilibria)
    if not equilibria:
        raise OperatingPointError("no equilibrium to choose from (empty list)")
    coords = equilibria[0].coords
    if isinstance(q, Mapping):
        check_names(list(q), coords, "coordinate")
        ref = {c: as_float(v, f"q[{c!r}]") for c, v in q.items()}
        if not ref:
            raise ValueError("q must name at least one coordinate")
    else:
        qa = np.asarray(q, dtype=float)
        if qa.shape != (len(coords),):
            raise ValueError(
                f"q must have shape ({len(coords)},) for coordinates "
                f"{coords}, or be a dict of some of them; got shape {qa.shape}"
            )
        ref = {c: as_float(float(v), f"q[{c!r}]") for c, v in zip(coords, qa, strict=True)}
    scales = _scales_of(equilibria[0])
    tols = {c: NEAREST_TOL * scales[c] for c in ref}
    if tol is not None:
        if not isinstance(tol, Mapping):
            raise TypeError(f"tol must be a dict {{coordinate: tolerance}}, got {tol!r}")
        check_names(list(tol), coords, "coordinate")
        for c, v in tol.items():
            v = as_float(v, f"tol[{c!r}]", low=0.0, low_open=True)
            if c in tols:
                tols[c] = v
    pool = [e for e in equilibria if e.stable or not stable_only]
    if not pool:
        verdicts = sorted({e.verdict for e in equilibria})
        raise OperatingPointError(
            f"no stable equilibrium among the {len(equilibria)} found "
            f"(verdicts: {', '.join(verdicts)})"
        )
    names = list(ref)
    idx = [coords.index(c) for c in names]
    target = np.array([ref[c] for c in names])
    w = np.array([scales[c] for c in names])

    def deviation(e: Equilibrium) -> np.ndarray:
        return wrapped_difference(names, e.q[idx], target)

    devs = [deviation(e) for e in pool]
    dists = [float(np.sqrt(np.sum((d / w) ** 2))) for d in devs]
    k = int(np.argmin(dists))
    dev = {c: float(v) for c, v in zip(names, devs[k], strict=True)}
    closest = min(float(np.sqrt(np.sum((deviation(e) / w) ** 2))) for e in equilibria)
    match = EquilibriumMatch(
        equilibrium=pool[k],
        target=ref,
        deviation=dev,
        distance=dists[k],
        tol=tols,
        within_tol=all(abs(dev[c]) <= tols[c] for c in names),
        on_branch=bool(dists[k] <= closest + 1e-12),
        stable_only=stable_only,
        n_candidates=len(pool),
        equilibria=equilibria,
    )
    if match.moved and on_far == "raise":
        raise OperatingPointError(
            f"{match.describe()}: off the target's branch; pass tol= to widen the "
            "tolerance, or on_far='warn'"
        )
    if match.moved and on_far == "warn":
        warnings.warn(f"{match.describe()}: off the target's branch", OperatingPointWarning,
                      stacklevel=2)
    return match


def nearest(
    equilibria: Sequence[Equilibrium],
    q,
    stable_only: bool = False,
    *,
    tol: Mapping[str, float] | None = None,
    on_far: str = "raise",
) -> Equilibrium:
    """The equilibrium nearest to ``q`` (scaled distance), checked against a tolerance.

    :func:`match_equilibrium` without the report: the same rule and arguments, the
    chosen :class:`Equilibrium` only (the error or warning gives the distance).

    Parameters
    ----------
    equilibria : sequence of Equilibrium
        Candidates (e.g. from :func:`find_equilibria`).
    q : array_like or dict
        Reference coordinates (all of them), or a dict ``{name: value}`` comparing only
        those names.
    stable_only : bool, optional
        Consider only asymptotically stable equilibria.
    tol : dict, optional
        ``{coordinate: tolerance}`` [m, rad] (default 0.1 of each coordinate's scale,
        see :func:`match_equilibrium`).
    on_far : {"raise", "warn", "ignore"}, optional
        Behaviour when the nearest candidate is off the target's branch (outside
        ``tol``, or an unstable equilibrium lies nearer; default: raise
        :class:`~crane_lti.errors.OperatingPointError`).

    Returns
    -------
    Equilibrium

    Raises
    ------
    OperatingPointError
        No (stable) candidate, or the nearest is off the target's branch
        (``on_far="raise"``).
    """
    return match_equilibrium(equilibria, q, stable_only, tol=tol, on_far=on_far).equilibrium
