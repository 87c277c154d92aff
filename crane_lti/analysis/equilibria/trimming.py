"""Trimming: the inputs and free coordinates that hold a chosen pose.

:func:`trim` solves the static equations for the free inputs and the coordinates not
held, by bounded least squares (square or not), and reports the residual and the
active bounds in a :class:`TrimResult`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from crane_lti.analysis.derivatives import complex_step_jacobian
from crane_lti.analysis.equilibria.box import check_inputs
from crane_lti.analysis.linearization import RTOL_MAX, equilibrium_residual
from crane_lti.checks import as_bool, as_float, check_names
from crane_lti.errors import ConvergenceError
from crane_lti.models.nonlinear import CraneModel

__all__ = ["TrimResult", "trim"]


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
    check_names(list(fixed), model.coords, "coordinate")
    free_inputs = check_names(free_inputs, model.inputs, "input")
    u0 = check_inputs(u)
    tol = as_float(tol, "tol", low=0.0, low_open=True, high=RTOL_MAX)
    strict = as_bool(strict, "strict")
    fixed = {name: as_float(v, f"fixed[{name!r}]", low=0.0 if name == "s" else None)
             for name, v in fixed.items()}
    free_coords = [c for c in model.coords if c not in fixed]
    unknowns = free_coords + free_inputs
    if not unknowns:
        raise ValueError("nothing to solve for: every coordinate fixed and no free input")
    lo, hi = _unknown_bounds(unknowns, bounds)
    z0 = _initial_guess(model, free_coords, free_inputs, u0, guess, lo, hi)
    problem = _TrimProblem(model, fixed, free_coords, free_inputs, u0)
    zscale = problem.zscale
    sol = least_squares(
        problem.fun, z0 / zscale, jac=problem.jac, bounds=(lo / zscale, hi / zscale),
        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000,
    )
    if sol.status <= 0:
        raise ConvergenceError(f"trim: least squares did not converge: {sol.message}")
    Q, U = problem.assemble(sol.x * zscale)
    q, uu = Q[0], U[0]
    res, scale = equilibrium_residual(model, q, uu)
    rel = res / max(scale, 1.0)
    active = _active_bounds(unknowns, sol.active_mask)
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


def _unknown_bounds(unknowns: list[str], bounds: Mapping[str, Sequence[float]] | None):
    """``(lo, hi)`` arrays of the unknowns: ``bounds`` checked, +-inf where not given."""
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
    return lo, hi


def _initial_guess(model: CraneModel, free_coords: list[str], free_inputs: list[str],
                   u0: np.ndarray, guess: Mapping[str, float] | None, lo: np.ndarray,
                   hi: np.ndarray) -> np.ndarray:
    """The starting unknowns: ``guess`` (checked; default 0, s its rest length) and the
    given free inputs, clipped into the bounds."""
    p = model.params
    g0 = {"s": p.l2 + p.l4}
    if guess is not None:
        check_names(list(guess), free_coords, "free coordinate")
        g0.update({c: as_float(v, f"guess[{c!r}]", low=0.0 if c == "s" else None)
                   for c, v in guess.items()})
    z0 = np.array(
        [g0.get(c, 0.0) for c in free_coords] + [u0[model.inputs.index(i)] for i in free_inputs]
    )
    return np.clip(z0, np.where(np.isfinite(lo), lo, z0), np.where(np.isfinite(hi), hi, z0))


class _TrimProblem:
    """The scaled least-squares problem of :func:`trim`: unknowns -> static residual.

    The unknowns (free coordinates, then free inputs) are divided by ``zscale`` (1 for
    a coordinate, ``g m_total (h1 + h2 + l1)`` for an input) and the residual by the
    static force scale ``g m_total``, so that the problem is well posed.
    """

    def __init__(self, model: CraneModel, fixed: dict[str, float], free_coords: list[str],
                 free_inputs: list[str], u0: np.ndarray) -> None:
        p = model.params
        self.model = model
        self.fixed = fixed
        self.u0 = u0
        self.n_free = len(free_coords)
        self.force_scale = p.g * p.total_mass
        length = p.h1 + p.h2 + p.l1
        self.zscale = np.array([1.0] * len(free_coords)
                               + [self.force_scale * length] * len(free_inputs))
        self.icoord = [model.coords.index(c) for c in free_coords]
        self.iinput = [model.inputs.index(i) for i in free_inputs]

    def assemble(self, Z):
        """Coordinates (k, n) and inputs (k, 4) of unknowns Z (k, n_unknowns) or (n_unknowns,)."""
        model = self.model
        Z = np.atleast_2d(Z)
        Q = np.empty((Z.shape[0], model.n), dtype=Z.dtype)
        for c, v in self.fixed.items():
            Q[:, model.coords.index(c)] = v
        Q[:, self.icoord] = Z[:, : self.n_free]
        U = np.broadcast_to(self.u0, (Z.shape[0], 4)).astype(Z.dtype)
        U[:, self.iinput] = Z[:, self.n_free :]
        return Q, U

    def residual(self, Z):
        """Static residual over the force scale, (k, n), of unknowns Z (unscaled)."""
        Q, U = self.assemble(Z)
        return self.model.static_residual(Q, U) / self.force_scale

    def fun(self, zs):
        """The residual of scaled unknowns ``zs`` (n_unknowns,)."""
        return self.residual(zs * self.zscale)[0]

    def jac(self, zs):
        """Its exact Jacobian (complex step)."""
        return complex_step_jacobian(lambda Z: self.residual(Z * self.zscale), zs)


def _active_bounds(unknowns: list[str], active_mask: np.ndarray) -> dict[str, str]:
    """``{name: "lower" | "upper"}`` of the unknowns that ended on a bound."""
    active = {}
    for i, name in enumerate(unknowns):
        if active_mask[i] < 0:
            active[name] = "lower"
        elif active_mask[i] > 0:
            active[name] = "upper"
    return active
