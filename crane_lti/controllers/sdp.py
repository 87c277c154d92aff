"""Solving the toolbox's LMI problems (cvxpy) and verifying their certificates.

Every SDP of :mod:`crane_lti.controllers` (:func:`~crane_lti.controllers.lmi_decay`,
:func:`~crane_lti.controllers.hinf_state_feedback`, the pole regions of
:mod:`~crane_lti.controllers.regions` and the robust gains of
:mod:`~crane_lti.controllers.robust`) is solved by :func:`solve_certified`. The solver's
status alone does not decide: an interior-point solver such as CLARABEL ends
``"optimal"`` or ``"optimal_inaccurate"`` depending on the last bits of its linear
algebra (the BLAS kernel the machine picks changes them), so the returned point is
verified instead. Its *certificate* is the problem's own constraints evaluated at
the returned values: for a matrix inequality ``F(X, Y) >= 0`` the smallest eigenvalue
of ``F`` must be at least ``-rtol`` times the size of ``F`` (the sum of the spectral
norms of its terms, the scale of its rounding), for an elementwise constraint its
largest violation likewise. A point that meets this is a feasible design to that
accuracy whatever the status said; ``"optimal_inaccurate"`` then only means that the
objective (a gain bound, ``gamma``) is optimal to the solver's reduced gap tolerance
(5e-5 for CLARABEL), and the bound it returns is still a valid bound of the design.

Statuses: ``"infeasible"`` / ``"infeasible_inaccurate"`` raise
:class:`~crane_lti.errors.InfeasibleError`; ``"optimal"`` and
``"optimal_inaccurate"`` are accepted when the certificate holds to
:data:`CERTIFICATE_RTOL` and raise :class:`~crane_lti.errors.ConvergenceError`
(naming the status, the constraint and its residual) when it does not; any other
status raises ConvergenceError.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from crane_lti.errors import ConvergenceError, InfeasibleError

__all__ = ["ACCEPTED_STATUSES", "CERTIFICATE_RTOL", "CertifiedSolve", "certificate_residuals",
           "constraint_residual", "solve_certified"]

#: Relative tolerance of a certificate: a constraint ``F >= 0`` is met when
#: ``lambda_min(F) >= -CERTIFICATE_RTOL * (sum of the spectral norms of F's terms)``.
#: CLARABEL ends "optimal" when its residuals, on its own equilibrated data, are below
#: ``tol_feas`` (1e-8 by default, 1e-7 in the regions' options); measured on the
#: original data that is up to 3.3e-8 relative on the test suite's problems (a 2-state
#: region problem; 1e-10 on the crane's decay LMIs, 5e-9 on its H-infinity LMI) on
#: every BLAS kernel tried. "optimal_inaccurate" promises only the reduced ``1e-4``.
#: 1e-6 accepts every CLARABEL point seen with a factor 30 and refuses a point whose
#: residual is at that reduced tolerance; the designs' own checks (the decay rate at
#: ``alpha``, the poles in the regions, the achieved norm against ``gamma``) follow.
CERTIFICATE_RTOL: float = 1e-6

#: Statuses whose point is verified (and, when its certificate holds, accepted).
ACCEPTED_STATUSES: tuple[str, ...] = ("optimal", "optimal_inaccurate")


@dataclass(frozen=True)
class CertifiedSolve:
    """The outcome of :func:`solve_certified`.

    Attributes
    ----------
    status : str
        The solver's status (``"optimal"`` or ``"optimal_inaccurate"``).
    solve_time : float
        Wall time of the solve [s].
    residual : float
        The largest relative residual over the constraints (:func:`constraint_residual`;
        0 when every constraint holds exactly).
    """

    status: str
    solve_time: float
    residual: float


def _terms(expr) -> list:
    """The top-level additive terms of a cvxpy expression (the expression itself if none)."""
    from cvxpy.atoms.affine.add_expr import AddExpression

    return list(expr.args) if isinstance(expr, AddExpression) else [expr]


def _size(value) -> float:
    """Spectral norm of a matrix value, largest magnitude of a vector or scalar."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 2 and min(v.shape) > 0:
        return float(np.linalg.norm(v, 2))
    return float(np.abs(v).max()) if v.size else 0.0


def constraint_residual(constraint) -> float:
    """Violation of a cvxpy constraint at the variables' values, relative to its terms.

    For a matrix inequality (``PSD``: ``F >= 0`` with ``F = lhs - rhs``) the violation
    is ``max(0, -lambda_min(sym(F)))``; for any other constraint the largest entry of
    cvxpy's ``violation()``. It is divided by the sum of the sizes (spectral norm for
    matrices, largest magnitude otherwise) of ``F``'s additive terms, the scale of the
    rounding in ``F``: e.g. ``A X + X A^T + 2 alpha X + margin I`` is measured against
    ``||A X + X A^T + 2 alpha X|| + margin``.

    Parameters
    ----------
    constraint : cvxpy.constraints.Constraint
        A constraint of a solved problem.

    Returns
    -------
    float
        The relative violation (0 if met); ``inf`` if the variables have no value or
        the value is not finite.
    """
    from cvxpy.constraints.psd import PSD

    expr = constraint.expr
    value = expr.value
    if value is None or not np.all(np.isfinite(value)):
        return float("inf")
    if isinstance(constraint, PSD):
        F = np.asarray(value, dtype=float)
        violation = max(0.0, -float(np.linalg.eigvalsh(0.5 * (F + F.T))[0]))
    else:
        violation = max(0.0, float(np.max(constraint.violation())))
    if violation == 0.0:
        return 0.0
    scale = sum(_size(t.value) for t in _terms(expr))
    return violation / scale if scale > 0 else float("inf")


def certificate_residuals(problem) -> list[float]:
    """:func:`constraint_residual` of every constraint of a solved cvxpy problem.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem, after ``solve``.

    Returns
    -------
    list of float
        One relative residual per constraint, in the order of ``problem.constraints``.
    """
    return [constraint_residual(c) for c in problem.constraints]


def solve_certified(problem, solver: str, solver_options: Mapping | None, what: str, *,
              rtol: float = CERTIFICATE_RTOL) -> CertifiedSolve:
    """Solve an LMI problem and verify the returned point against its constraints.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem (its constraints are the certificate).
    solver : str
        cvxpy solver name, e.g. ``"CLARABEL"``.
    solver_options : mapping or None
        Keyword arguments for ``problem.solve``.
    what : str
        The design, for messages (e.g. ``"lmi_decay(alpha=0.3)"``).
    rtol : float, optional
        Tolerance of :func:`constraint_residual` (default :data:`CERTIFICATE_RTOL`).

    Returns
    -------
    CertifiedSolve
        Status, solve time and the largest residual.

    Raises
    ------
    InfeasibleError
        The solver reports the problem infeasible (its ``status`` attribute).
    ConvergenceError
        The solver fails or ends with another status than those of
        :data:`ACCEPTED_STATUSES`, or its point violates a constraint by more than
        ``rtol`` (the message names the status, the constraint and the residual).
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # cvxpy warns at "optimal_inaccurate"; the certificate below decides instead
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver, **dict(solver_options or {}))
    except cp.error.SolverError as exc:
        raise ConvergenceError(f"{what}: solver {solver} failed: {exc}") from exc
    elapsed = time.perf_counter() - t0
    status = problem.status
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        raise InfeasibleError(f"{what}: solver {solver} returned status {status!r}: "
                              "the specification cannot be met", status, solver)
    if status not in ACCEPTED_STATUSES:
        raise ConvergenceError(f"{what}: solver {solver} returned status {status!r} "
                               "(no solution to verify)")
    residuals = certificate_residuals(problem)
    k = int(np.argmax(residuals)) if residuals else 0
    worst = residuals[k] if residuals else 0.0
    if not worst <= rtol:
        raise ConvergenceError(
            f"{what}: solver {solver} returned status {status!r} but its solution fails "
            f"the certificate: constraint {k} ({type(problem.constraints[k]).__name__}, "
            f"shape {problem.constraints[k].shape}) is violated by {worst:.3g} relative "
            f"to its terms (tolerance {rtol:g})")
    return CertifiedSolve(status=status, solve_time=elapsed, residual=float(worst))
