"""Equilibria, trimming and calibration of the reduced model.

* :func:`find_equilibria` lists *all* equilibria in a box: a quasi-random multistart
  of batched Newton iterations (every start at once, exact complex-step Jacobians),
  polished one by one with :func:`scipy.optimize.root`, deduplicated (angles modulo
  2 pi), each with its residual, eigenvalues and stability verdict.
* :func:`trim` finds the inputs and free coordinates that hold a chosen pose, by
  bounded least squares (square or not), reporting the residual and active bounds.
* :func:`calibrate_kw` solves for the buoyancy stiffness that floats the boat at a
  given heave and pitch (section 2.1a).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, root
from scipy.stats import qmc

from crane_lti.analysis.derivatives import complex_step_jacobian
from crane_lti.analysis.linearization import RTOL_MAX, LinearModel, equilibrium_residual, linearize
from crane_lti.checks import as_bool, as_float, as_int, check_names
from crane_lti.errors import (
    ConvergenceError,
    IncompleteSearchWarning,
    OperatingPointError,
    OperatingPointWarning,
)
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

__all__ = [
    "Equilibrium",
    "EquilibriumList",
    "EquilibriumMatch",
    "TrimResult",
    "choose_operating_point",
    "coordinate_scales",
    "default_bounds",
    "find_equilibria",
    "make_equilibrium",
    "match_equilibrium",
    "nearest",
    "solve_equilibrium",
    "trim",
    "calibrate_kw",
]

_ANGLES = ("th1", "th2")
#: Largest number of multistart points (memory: batched Jacobians of this many starts).
MAX_STARTS = 2**16
#: Accepted range of the merge tolerance of :func:`find_equilibria` (scaled units).
TOL_RANGE = (1e-10, 1e-3)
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

    The unit of the scaled distances of :func:`find_equilibria` (merge tolerance) and
    :func:`nearest`: y1 by 2 L (twice the crane's height plus the static sinkage),
    th1 by pi, th2 by 2 pi, s by 2 (l2 + l4).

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


def _check_bounds(model: CraneModel, bounds: Mapping[str, Sequence[float]] | None):
    box = default_bounds(model)
    if bounds is not None:
        if not isinstance(bounds, Mapping):
            raise TypeError(f"bounds must be a dict {{coordinate: (lo, hi)}}, got {bounds!r}")
        check_names(list(bounds), model.coords, "coordinate")
        for name, lim in bounds.items():
            try:
                a, b = lim
            except (TypeError, ValueError):
                raise ValueError(
                    f"bounds[{name!r}] must be finite (lo, hi) with lo < hi, got {lim!r}"
                ) from None
            lo = as_float(a, f"bounds[{name!r}] lo", low=0.0 if name == "s" else None)
            hi = as_float(b, f"bounds[{name!r}] hi")
            if not lo < hi:
                raise ValueError(
                    f"bounds[{name!r}] must be finite (lo, hi) with lo < hi, got {lim!r}"
                )
            box[name] = (lo, hi)
    lo = np.array([box[c][0] for c in model.coords])
    hi = np.array([box[c][1] for c in model.coords])
    return lo, hi


def _check_u(u) -> np.ndarray:
    u = np.zeros(4) if u is None else np.asarray(u, dtype=float)
    if u.shape != (4,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be 4 finite inputs (Fw1, Fw2, M, F), got {u!r}")
    return u


def _static_jacobian(model: CraneModel, Q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Static stiffness d(static residual)/dq for a batch Q (k, n) -> (k, n, n)."""
    return complex_step_jacobian(lambda Z: model.static_residual(Z, u), Q)


def _newton_batch(model, Q, u, iters: int = 40, max_step: float = 0.5):
    """Damped Newton on all starts at once; returns final points."""
    for _ in range(iters):
        g = model.static_residual(Q, u)
        J = _static_jacobian(model, Q, u)
        dq = -np.einsum("kij,kj->ki", np.linalg.pinv(J, rcond=1e-13), g)
        scale = np.maximum(1.0, np.max(np.abs(dq), axis=1) / max_step)
        Q = Q + dq / scale[:, None]
    return Q


def _wrap_angles(model: CraneModel, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Shift angles by multiples of 2 pi into [lo, hi] where possible."""
    q = q.copy()
    for i, c in enumerate(model.coords):
        if c in _ANGLES:
            k = np.ceil((lo[i] - q[i]) / (2 * np.pi) - 1e-12)
            shifted = q[i] + 2 * np.pi * k
            if shifted <= hi[i] + 1e-9:
                q[i] = shifted
    return q


def _wrapped_difference(coords: Sequence[str], a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` with angle differences wrapped into [-pi, pi)."""
    d = np.array(a, dtype=float) - np.array(b, dtype=float)
    for i, c in enumerate(coords):
        if c in _ANGLES:
            d[..., i] = (d[..., i] + np.pi) % (2 * np.pi) - np.pi
    return d


def _same(model: CraneModel, a: np.ndarray, b: np.ndarray, tol: np.ndarray) -> bool:
    """Same point: every wrapped difference below ``tol`` (per coordinate)."""
    return bool(np.all(np.abs(_wrapped_difference(model.coords, a, b)) < tol))


def _classify(eigs: np.ndarray, tol: float = 1e-9) -> str:
    scale = max(1.0, float(np.max(np.abs(eigs))))
    top = float(np.max(eigs.real))
    if top < -tol * scale:
        return "stable"
    if top > tol * scale:
        return "unstable"
    return "marginal"


def solve_equilibrium(model: CraneModel, guess, u=None, *, rtol: float = 1e-9) -> np.ndarray:
    """Solve ``dV/dq(q) = S(q) u`` from a guess (``scipy.optimize.root``, exact Jacobian).

    Parameters
    ----------
    model : CraneModel
        The model.
    guess : array_like, shape (n,)
        Starting coordinates.
    u : array_like, shape (4,), optional
        Constant inputs (zero if omitted).
    rtol : float, optional
        Relative static residual accepted, in (0, 1e-2].

    Returns
    -------
    numpy.ndarray, shape (n,)
        The equilibrium coordinates.

    Raises
    ------
    ConvergenceError
        If the root finder fails or the residual stays above ``rtol``.
    """
    u = _check_u(u)
    guess = np.asarray(guess, dtype=float)
    if guess.shape != (model.n,) or not np.all(np.isfinite(guess)):
        raise ValueError(
            f"guess must be {model.n} finite coordinates {model.coords}, got {guess!r}"
        )

    def fun(q):
        return model.static_residual(q, u)

    def jac(q):
        return complex_step_jacobian(lambda Z: model.static_residual(Z, u), q)

    rtol = as_float(rtol, "rtol", low=0.0, low_open=True, high=RTOL_MAX)
    sol = root(fun, guess, jac=jac, method="hybr", options={"xtol": 1e-14})
    res, scale = equilibrium_residual(model, sol.x, u)
    if not np.all(np.isfinite(sol.x)) or res > rtol * max(scale, 1.0):
        raise ConvergenceError(
            f"no equilibrium found from {guess.tolist()} with u={u.tolist()}: {sol.message} "
            f"(residual {res:.3e})"
        )
    return sol.x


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
    u = _check_u(u)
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


def _batch_candidates(model, starts, u, lo, hi, tol):
    """Damped Newton on a batch of starts; distinct converged points (not polished)."""
    Q = _newton_batch(model, starts, u)
    with np.errstate(all="ignore"):
        g = model.static_residual(Q, u)
    ok = np.all(np.isfinite(Q), axis=1) & np.all(np.isfinite(g), axis=1) & (
        np.linalg.norm(g, axis=1) < 1e-3 * model.params.g * model.params.total_mass
    )
    candidates: list[np.ndarray] = []
    for q in Q[ok]:
        q = _wrap_angles(model, q, lo, hi)
        if not any(_same(model, q, c, tol) for c in candidates):
            candidates.append(q)
    return candidates


def find_equilibria(
    model: CraneModel,
    u=None,
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    n_starts: int = 512,
    max_starts: int = 16384,
    seed: int = 0,
    tol: float = 1e-6,
) -> EquilibriumList:
    """All equilibria of the model in a box, with residual, eigenvalues and stability.

    Parameters
    ----------
    model : CraneModel
        The model (any locking).
    u : array_like, shape (4,), optional
        Constant inputs (Fw1, Fw2, M, F); zero if omitted.
    bounds : dict, optional
        ``{coordinate: (lo, hi)}`` overriding :func:`default_bounds`
        (th1 in [-pi/2, pi/2], th2 in [-pi, pi]); finite, ``lo < hi``, and
        ``lo >= 0`` for the extension s.
    n_starts : int, optional
        Quasi-random (Sobol) starting points of the first batch, rounded up to a power
        of 2, in [2, 65536].
    max_starts : int, optional
        Largest total number of starts, in [n_starts, 65536] (see Notes).
    seed : int, optional
        Seed (>= 0) of the scrambled Sobol sequence (results are deterministic).
    tol : float, optional
        Two solutions are the same equilibrium if every coordinate differs by less
        than ``tol`` times its scale (:func:`coordinate_scales`, angles modulo
        2 pi). In [1e-10, 1e-3]: finer would keep rounding duplicates of one root,
        coarser could merge distinct roots.

    Returns
    -------
    EquilibriumList
        Stable ones first, then by distance from q = 0; its attributes ``starts``,
        ``distinct``, ``new`` (per batch) and ``complete`` say how complete it is.

    Raises
    ------
    ConvergenceError
        If no equilibrium lies in the box.
    ValueError
        For unknown coordinate names, malformed bounds or inputs, counts or
        tolerances out of range (the message names the argument).
    TypeError
        For a model that is not a CraneModel, or non-numeric arguments.

    Warns
    -----
    IncompleteSearchWarning
        If the doubling of the starts still found new equilibria when ``max_starts``
        was reached: the list may be incomplete (the message gives the distinct and
        new roots per batch).

    Notes
    -----
    Every start of a batch is iterated at once (damped Newton with exact Jacobians);
    converged points are polished with ``scipy.optimize.root`` (``hybr``) and kept only
    if it reports success, the relative residual is below 1e-9 and the point lies in
    the box. The first batch has ``n_starts`` points; each further batch, the next
    points of the same Sobol sequence, doubles the total, until a batch finds no
    equilibrium not found before (``complete``) or the total would exceed
    ``max_starts`` (warning). The default (512, then 512 more) is complete for the
    default box: the 8 equilibria of the Problem 2 model and the 8 of the free-s model.
    """
    if not isinstance(model, CraneModel):
        raise TypeError(f"model must be a CraneModel, got {type(model).__name__}")
    u = _check_u(u)
    lo, hi = _check_bounds(model, bounds)
    n_starts = as_int(n_starts, "n_starts", low=2, high=MAX_STARTS)
    max_starts = as_int(max_starts, "max_starts", low=n_starts, high=MAX_STARTS)
    seed = as_int(seed, "seed", low=0)
    tol = as_float(tol, "tol", low=TOL_RANGE[0], high=TOL_RANGE[1])
    scales = coordinate_scales(model)
    tol_q = tol * np.array([scales[c] for c in model.coords])
    m = int(np.ceil(np.log2(n_starts)))
    engine = qmc.Sobol(model.n, scramble=True, seed=seed)

    found: list[Equilibrium] = []
    starts, distinct, new = [], [], []
    total = 0
    while True:
        size = 2**m if total == 0 else total
        if total + size > max(max_starts, 2**m):
            break
        batch = qmc.scale(engine.random_base2(m) if total == 0 else engine.random(size), lo, hi)
        total += size
        this: list[np.ndarray] = []
        n_new = 0
        for q in _batch_candidates(model, batch, u, lo, hi, tol_q):
            try:
                qs = _wrap_angles(model, solve_equilibrium(model, q, u), lo, hi)
            except ConvergenceError:
                continue
            if not (np.all(qs >= lo - 1e-9) and np.all(qs <= hi + 1e-9)):
                continue
            if any(_same(model, qs, t, tol_q) for t in this):
                continue
            this.append(qs)
            if not any(_same(model, qs, e.q, tol_q) for e in found):
                found.append(make_equilibrium(model, qs, u))
                n_new += 1
        starts.append(size)
        distinct.append(len(this))
        new.append(n_new)
        if len(starts) > 1 and n_new == 0:
            break
    complete = len(starts) > 1 and new[-1] == 0
    if not found:
        box = {c: (float(a), float(b)) for c, a, b in zip(model.coords, lo, hi, strict=True)}
        raise ConvergenceError(
            f"no equilibrium found in the box {box} for inputs u={u.tolist()} "
            f"({total} starts); widen bounds or change the inputs"
        )
    if not complete:
        warnings.warn(
            f"find_equilibria: the list of {len(found)} equilibria may be incomplete: "
            f"batches of {starts} starts found {distinct} distinct roots, {new} new; "
            f"raise max_starts (now {max_starts})",
            IncompleteSearchWarning,
            stacklevel=2,
        )
    found.sort(key=lambda e: (not e.stable, float(np.linalg.norm(e.q))))
    return EquilibriumList(found, starts=starts, distinct=distinct, new=new, complete=complete)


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
        return _wrapped_difference(names, e.q[idx], target)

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


def choose_operating_point(
    model: CraneModel,
    target,
    *,
    stable_only: bool = True,
    u=None,
    bounds: Mapping[str, Sequence[float]] | None = None,
    tol: Mapping[str, float] | None = None,
    on_far: str = "raise",
    equilibria: Sequence[Equilibrium] | None = None,
) -> EquilibriumMatch:
    """The operating point a report or scenario linearizes: the documented rule.

    All equilibria in the box are found (:func:`find_equilibria`, complete by
    doubling), and the asymptotically stable one nearest to ``target`` is chosen by
    the scaled distance of :func:`match_equilibrium` (each coordinate divided by its
    default box width; angles modulo 2 pi). If it lies outside ``tol`` the target's
    branch was lost (``moved``), and also if an unstable equilibrium lies nearer the
    target (the target's own branch is unstable): an error by default, a warning or
    nothing on request.

    Parameters
    ----------
    model : CraneModel
        The model.
    target : array_like or dict
        Target pose, e.g. the printed equilibrium ``(y1, th1, th2)`` or
        ``{"th2": 0.3, "s": 22.0}``.
    stable_only : bool, optional
        Choose among asymptotically stable equilibria only (default True).
    u : array_like, shape (4,), optional
        Constant inputs (zero if omitted).
    bounds : dict, optional
        Search box (see :func:`find_equilibria`).
    tol : dict, optional
        ``{coordinate: tolerance}`` [m, rad] (default 0.1 of each scale).
    on_far : {"raise", "warn", "ignore"}, optional
        Behaviour when the chosen point is ``moved`` (off the target's branch).
    equilibria : sequence of Equilibrium, optional
        Equilibria already found for this model and inputs (skips the search).

    Returns
    -------
    EquilibriumMatch
        ``.equilibrium`` the point, ``.distance`` the scaled distance, ``.moved``
        whether it lies off the target, ``.equilibria`` all of them.

    Raises
    ------
    OperatingPointError
        If no stable equilibrium exists in the box, or (``on_far="raise"``) the
        chosen one is ``moved``. One line, naming the target and the distance.
    ConvergenceError
        If no equilibrium at all lies in the box.

    Examples
    --------
    >>> from crane_lti import CraneModel, choose_operating_point
    >>> op = choose_operating_point(CraneModel(lock_s=20.0), (-0.008309, -0.057657, -0.028829))
    >>> op.moved, round(op.equilibrium["th2"], 6)
    (False, -0.028829)
    """
    if not isinstance(model, CraneModel):
        raise TypeError(f"model must be a CraneModel, got {type(model).__name__}")
    eqs = find_equilibria(model, u, bounds) if equilibria is None else equilibria
    return match_equilibrium(eqs, target, stable_only, tol=tol, on_far=on_far)


@dataclass(frozen=True, eq=False)
class TrimResult:
    """Result of :func:`trim`.

    Attributes
    ----------
    q : numpy.ndarray
        Coordinates of the trimmed pose (fixed and solved ones).
    u : numpy.ndarray
        Inputs (Fw1, Fw2, M, F): the free ones solved, the others as given.
    coords : tuple of str
        Coordinate names.
    inputs : tuple of str
        Input names.
    residual : float
        Norm of the static residual [N, N m].
    relative_residual : float
        Residual over the scale of the static forces.
    exact : bool
        True if the pose is held exactly (relative residual below ``tol``).
    active_bounds : dict
        ``{name: "lower" | "upper"}`` for unknowns that ended on a bound.
    unknowns : tuple of str
        The names solved for.
    """

    q: np.ndarray
    u: np.ndarray
    coords: tuple[str, ...]
    inputs: tuple[str, ...]
    residual: float
    relative_residual: float
    exact: bool
    active_bounds: dict[str, str]
    unknowns: tuple[str, ...]

    def as_dict(self) -> dict:
        """JSON-able dictionary of coordinates, inputs and residual."""
        d = {c: float(v) for c, v in zip(self.coords, self.q, strict=True)}
        d.update({i: float(v) for i, v in zip(self.inputs, self.u, strict=True)})
        d.update(residual=self.residual, exact=self.exact, active_bounds=self.active_bounds)
        return d


def trim(
    model: CraneModel,
    fixed: Mapping[str, float],
    free_inputs: Sequence[str] | str = ("M", "F"),
    u=None,
    *,
    guess: Mapping[str, float] | None = None,
    bounds: Mapping[str, Sequence[float]] | None = None,
    tol: float = 1e-9,
    strict: bool = True,
) -> TrimResult:
    """Inputs and remaining coordinates that hold a chosen pose (bounded least squares).

    Parameters
    ----------
    model : CraneModel
        The model.
    fixed : dict
        ``{coordinate: value}`` held, e.g. ``{"th2": 0.3, "s": 22.0}`` (finite; an
        extension s >= 0).
    free_inputs : str or sequence of str, optional
        Inputs to solve for (default M and F).
    u : array_like, shape (4,), optional
        Values of the other inputs (zero if omitted); free entries are initial guesses.
    guess : dict, optional
        Initial guesses for free coordinates (default: 0, s: its rest length).
    bounds : dict, optional
        ``{name: (lo, hi)}`` for any unknown (coordinate or free input); ``lo`` may be
        ``-inf`` and ``hi`` ``inf``.
    tol : float, optional
        Relative residual under which the pose counts as held exactly, in (0, 1e-2].
    strict : bool, optional
        If True (default) raise when the pose cannot be held exactly; if False return
        the least-squares best fit with ``exact=False``.

    Returns
    -------
    TrimResult

    Raises
    ------
    ConvergenceError
        If the optimizer fails, or (``strict``) the residual stays above ``tol``.
    ValueError
        Unknown names, a coordinate both fixed and bounded, non-finite values.

    Examples
    --------
    >>> from crane_lti import CraneModel, trim
    >>> r = trim(CraneModel(), fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    >>> r.exact
    True
    """
    if not isinstance(fixed, Mapping):
        raise TypeError(f"fixed must be a dict {{coordinate: value}}, got {fixed!r}")
    fixed = dict(fixed)
    check_names(list(fixed), model.coords, "coordinate")
    free_inputs = check_names(free_inputs, model.inputs, "input")
    u0 = _check_u(u)
    tol = as_float(tol, "tol", low=0.0, low_open=True, high=RTOL_MAX)
    strict = as_bool(strict, "strict")
    for name, v in fixed.items():
        fixed[name] = as_float(v, f"fixed[{name!r}]", low=0.0 if name == "s" else None)
    free_coords = [c for c in model.coords if c not in fixed]
    unknowns = free_coords + free_inputs
    if not unknowns:
        raise ValueError("nothing to solve for: every coordinate fixed and no free input")
    lo = np.full(len(unknowns), -np.inf)
    hi = np.full(len(unknowns), np.inf)
    if bounds is not None:
        check_names(list(bounds), unknowns, "unknown (free coordinate or free input)")
        for name, lim in bounds.items():
            i = unknowns.index(name)
            try:
                a, b = lim
            except (TypeError, ValueError):
                raise ValueError(f"bounds[{name!r}] must be (lo, hi), got {lim!r}") from None
            lo[i] = -np.inf if a == -np.inf else as_float(a, f"bounds[{name!r}] lo")
            hi[i] = as_float(b, f"bounds[{name!r}] hi", allow_inf=True)
            if not lo[i] < hi[i]:
                raise ValueError(f"bounds[{name!r}] must have lo < hi, got {lim!r}")
    p = model.params
    g0 = {"s": p.l2 + p.l4}
    if guess is not None:
        check_names(list(guess), free_coords, "free coordinate")
        g0.update({c: as_float(v, f"guess[{c!r}]", low=0.0 if c == "s" else None)
                   for c, v in guess.items()})
    z0 = np.array(
        [g0.get(c, 0.0) for c in free_coords] + [u0[model.inputs.index(i)] for i in free_inputs]
    )
    z0 = np.clip(z0, np.where(np.isfinite(lo), lo, z0), np.where(np.isfinite(hi), hi, z0))
    # scale unknowns and residuals so that the least-squares problem is well posed
    force_scale = p.g * p.total_mass
    length = p.h1 + p.h2 + p.l1
    zscale = np.array([1.0] * len(free_coords) + [force_scale * length] * len(free_inputs))
    icoord = [model.coords.index(c) for c in free_coords]
    iinput = [model.inputs.index(i) for i in free_inputs]

    def assemble(Z):
        Z = np.atleast_2d(Z)
        Q = np.empty((Z.shape[0], model.n), dtype=Z.dtype)
        for c, v in fixed.items():
            Q[:, model.coords.index(c)] = v
        Q[:, icoord] = Z[:, : len(free_coords)]
        U = np.broadcast_to(u0, (Z.shape[0], 4)).astype(Z.dtype)
        U[:, iinput] = Z[:, len(free_coords) :]
        return Q, U

    def resid(Z):
        Q, U = assemble(Z)
        return model.static_residual(Q, U) / force_scale

    def fun(zs):
        return resid(zs * zscale)[0]

    def jac(zs):
        return complex_step_jacobian(lambda Z: resid(Z * zscale), zs)

    sol = least_squares(
        fun, z0 / zscale, jac=jac, bounds=(lo / zscale, hi / zscale), xtol=1e-15, ftol=1e-15,
        gtol=1e-15, max_nfev=2000,
    )
    if sol.status <= 0:
        raise ConvergenceError(f"trim: least squares did not converge: {sol.message}")
    z = sol.x * zscale
    Q, U = assemble(z)
    q, uu = Q[0], U[0]
    res, scale = equilibrium_residual(model, q, uu)
    rel = res / max(scale, 1.0)
    active = {}
    for i, name in enumerate(unknowns):
        if sol.active_mask[i] < 0:
            active[name] = "lower"
        elif sol.active_mask[i] > 0:
            active[name] = "upper"
    exact = bool(rel < tol)
    if strict and not exact:
        raise ConvergenceError(
            f"trim: the pose {fixed} cannot be held with free inputs {free_inputs}: "
            f"static residual {res:.3e} (relative {rel:.3e} > tol={tol:g}); active bounds "
            f"{active or 'none'}; pass strict=False for the least-squares best fit"
        )
    return TrimResult(
        q=q, u=uu, coords=model.coords, inputs=model.inputs, residual=res,
        relative_residual=rel, exact=exact, active_bounds=active, unknowns=tuple(unknowns),
    )


def calibrate_kw(
    model: CraneModel | CraneParams | None = None,
    y1: float = 0.0,
    th1: float = 0.0,
    th2: float = 0.0,
    s: float | None = None,
) -> float:
    """Buoyancy stiffness kw for which the boat floats at heave ``y1``, pitch ``th1``.

    Section 2.1a: the heave equation of equilibrium is linear in kw,
    ``G(kw) = a + b kw``; it is evaluated for two values of kw and solved.

    Parameters
    ----------
    model : CraneModel or CraneParams, optional
        Model or parameters (default: Problem 2 model with s locked at s0).
    y1, th1 : float, optional
        Floating condition (default: level at y1 = 0).
    th2 : float, optional
        Arm angle used to evaluate the heave equation (it does not enter at th1 = 0).
    s : float, optional
        Telescope extension for a free-s model (default s0), >= 0.

    Returns
    -------
    float
        kw [N/m].

    Raises
    ------
    ValueError
        If no positive kw floats the boat at that heave and pitch.
    """
    if model is None:
        model = CraneModel(lock_s=CraneParams().s0)
    elif isinstance(model, CraneParams):
        model = CraneModel(model, lock_s=model.s0)
    pose = {
        "y1": as_float(y1, "y1"), "th1": as_float(th1, "th1"), "th2": as_float(th2, "th2"),
        "s": model.params.s0 if s is None else as_float(s, "s", low=0.0),
    }
    q = np.array([pose[c] for c in model.coords], dtype=float)
    i = model.coords.index("y1")
    g1 = model.replace(kw=1.0).static_force(q)[i]
    g2 = model.replace(kw=2.0).static_force(q)[i]
    slope = g2 - g1
    if slope == 0:
        raise ValueError(f"the heave equation does not depend on kw at {pose}")
    kw = 1.0 - g1 / slope
    if not kw > 0:
        raise ValueError(
            f"no positive kw floats the boat at y1={y1}, th1={th1}: solution kw={kw:.6g}; "
            "the buoyancy points must lie below sea level"
        )
    return float(kw)
