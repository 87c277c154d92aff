"""The search for equilibria, the operating-point rule and the buoyancy calibration.

* :func:`find_equilibria` lists *all* equilibria in a box: a quasi-random multistart
  of batched Newton iterations (every start at once, exact complex-step Jacobians),
  polished one by one with :func:`solve_equilibrium` (:func:`scipy.optimize.root`),
  deduplicated (angles modulo 2 pi), each with its residual, eigenvalues and stability
  verdict; the starts double until a batch finds nothing new.
* :func:`choose_operating_point` is the documented rule: the search, then the stable
  equilibrium nearest a target (:func:`~crane_lti.analysis.equilibria.match_equilibrium`).
* :func:`calibrate_kw` solves for the buoyancy stiffness that floats the boat at a
  given heave and pitch (section 2.1a).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.optimize import root
from scipy.stats import qmc

from crane_lti.analysis.derivatives import complex_step_jacobian
from crane_lti.analysis.equilibria.box import (
    check_inputs,
    coordinate_scales,
    default_bounds,
    wrap_angles,
    wrapped_difference,
)
from crane_lti.analysis.equilibria.selection import (
    Equilibrium,
    EquilibriumList,
    EquilibriumMatch,
    make_equilibrium,
    match_equilibrium,
)
from crane_lti.analysis.linearization import RTOL_MAX, equilibrium_residual
from crane_lti.checks import as_float, as_int, check_names
from crane_lti.errors import ConvergenceError, IncompleteSearchWarning
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

__all__ = [
    "solve_equilibrium",
    "find_equilibria",
    "choose_operating_point",
    "calibrate_kw",
]

#: Largest number of multistart points (memory: batched Jacobians of this many starts).
MAX_STARTS = 2**16
#: Accepted range of the merge tolerance of :func:`find_equilibria` (scaled units).
TOL_RANGE = (1e-10, 1e-3)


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


def _same(model: CraneModel, a: np.ndarray, b: np.ndarray, tol: np.ndarray) -> bool:
    """Same point: every wrapped difference below ``tol`` (per coordinate)."""
    return bool(np.all(np.abs(wrapped_difference(model.coords, a, b)) < tol))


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
    u = check_inputs(u)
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
        q = wrap_angles(model, q, lo, hi)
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
    u = check_inputs(u)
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
                qs = wrap_angles(model, solve_equilibrium(model, q, u), lo, hi)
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
