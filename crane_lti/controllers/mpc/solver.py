"""The MPC's QP solver: OSQP on whitened variables, a polish on the active set, the status.

OSQP (ADMM) converges slowly on the ill-conditioned condensed Hessian (condition number
near 1e7 for the crane), on which it ends far from the optimum. :class:`OSQPSolver`
therefore solves in whitened variables ``v = W w``, ``W = Lc^-T`` with
``Hq = Lc Lc^T``, so that OSQP sees the identity Hessian (same constraint rows and
duals, ``A v = (A W) w``); not possible if ``Hq`` is singular (a pure L1 slack penalty),
then OSQP gets the problem as it is. It is set up once and warm-started; each sample
updates ``q``, ``l`` and ``u``. A ``solved`` answer is polished on its active set by an
exact KKT solve (:func:`polish`), kept only if it satisfies the KKT conditions. Any
other status is reported (:class:`QPResult`), and :func:`failure_error` names it:
:class:`~crane_lti.errors.InfeasibleError` (primal infeasible) or
:class:`~crane_lti.errors.ConvergenceError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from crane_lti.controllers.mpc.problem import CondensedQP
from crane_lti.errors import ConvergenceError, InfeasibleError

__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class QPResult:
    """One solve of the QP.

    Attributes
    ----------
    v : numpy.ndarray or None
        The (polished) solution; None unless ``solved``.
    status : str
        OSQP's status.
    solved : bool
        Whether the status is ``solved``.
    infeasible : bool
        Whether OSQP found the problem primal infeasible (or nearly so).
    iterations : int
        ADMM iterations.
    solve_time : float
        Wall time of the update and the solve [s].
    objective : float
        OSQP's objective value (NaN unless ``solved``).
    """

    v: np.ndarray | None
    status: str
    solved: bool
    infeasible: bool
    iterations: int
    solve_time: float
    objective: float


class OSQPSolver:
    """OSQP set up once for a :class:`~crane_lti.controllers.mpc.problem.CondensedQP`.

    Parameters
    ----------
    qp : CondensedQP
        The problem.
    eps : float
        Absolute and relative tolerance.
    max_iter : int
        Iteration limit.
    """

    def __init__(self, qp: CondensedQP, *, eps: float, max_iter: int) -> None:
        import osqp

        self.qp = qp
        try:
            Lc = np.linalg.cholesky(qp.Hq)
        except np.linalg.LinAlgError:
            self._W = None
            Pw, Aw = sp.triu(sp.csc_matrix(qp.Hq), format="csc"), qp.Aq
        else:
            self._W = np.linalg.inv(Lc.T)
            Pw = sp.identity(qp.nv, format="csc")
            Aw = qp.Aqd @ self._W
            Aw[np.abs(Aw) < 1e-14 * np.abs(Aw).max()] = 0.0
            Aw = sp.csc_matrix(Aw)
        self._osqp = osqp.OSQP()
        self._osqp.setup(Pw, np.zeros(qp.nv), Aw, qp.lo.copy(), qp.hi.copy(), eps_abs=eps,
                         eps_rel=eps, eps_prim_inf=1e-7, eps_dual_inf=1e-7, polishing=False,
                         warm_starting=True, max_iter=max_iter, verbose=False)

    def solve(self, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> QPResult:
        """Update the linear term and the bounds, solve warm-started, polish.

        Parameters
        ----------
        q : numpy.ndarray, shape (nv,)
            Linear term (of the QP's variables ``v``).
        lo, hi : numpy.ndarray
            Constraint bounds.

        Returns
        -------
        QPResult
        """
        import osqp

        t0 = time.perf_counter()
        qw = q if self._W is None else self._W.T @ q
        self._osqp.update(q=qw, l=lo, u=hi)
        res = self._osqp.solve(raise_error=False)
        elapsed = time.perf_counter() - t0
        status, code, iters = str(res.info.status), res.info.status_val, int(res.info.iter)
        if code != osqp.SolverStatus.OSQP_SOLVED:
            infeasible = code in (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE,
                                  osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)
            return QPResult(None, status, False, infeasible, iters, elapsed, float("nan"))
        v = np.asarray(res.x, dtype=float)
        if self._W is not None:
            v = self._W @ v
        v = polish(self.qp, v, np.asarray(res.y, dtype=float), lo, hi, q)
        return QPResult(v, status, True, False, iters, elapsed, float(res.info.obj_val))


def polish(qp: CondensedQP, v, y, lo, hi, q) -> np.ndarray:
    """Re-solve on OSQP's active set (its KKT system, dense); keep it if optimal.

    OSQP's own polishing prints to stdout even with ``verbose=False``; this is the
    same step: rows with ``A v - l < -y`` (lower) or ``u - A v < y`` (upper) are
    taken as equalities and the equality-constrained QP is solved exactly. The
    result replaces ``v`` only if it satisfies the KKT conditions: every
    constraint (to 1e-9 of the scaled bounds) and multipliers of the right sign
    (then it is the exact optimum). Without active constraints this is the exact
    unconstrained minimizer (the discrete LQR move).

    Parameters
    ----------
    qp : CondensedQP
        The problem.
    v, y : numpy.ndarray
        OSQP's primal and dual solution (``v`` in the QP's variables).
    lo, hi : numpy.ndarray
        Constraint bounds.
    q : numpy.ndarray
        Linear term.

    Returns
    -------
    numpy.ndarray
        The polished solution, or ``v``.
    """
    Aq = qp.Aqd
    z = Aq @ v
    low = (z - lo) < -y
    upp = (hi - z) < y
    act = np.flatnonzero(low | upp)
    b = np.where(low[act], lo[act], hi[act])
    H = qp.Hq
    nv = v.size
    Aa = Aq[act]
    K = np.block([[H, Aa.T], [Aa, np.zeros((act.size, act.size))]])
    try:
        sol = np.linalg.solve(K, np.concatenate([-q, b]))
    except np.linalg.LinAlgError:
        return v
    w, lam = sol[:nv], sol[nv:]
    if not np.all(np.isfinite(sol)):
        return v
    zw = Aq @ w
    tol = 1e-9 * np.maximum(1.0, np.abs(zw))
    if np.any(zw < lo - tol) or np.any(zw > hi + tol):
        return v
    ltol = 1e-9 * max(1.0, float(np.abs(lam).max(initial=0.0)))
    eq = lo[act] == hi[act]
    if np.any(lam[low[act] & ~eq] > ltol) or np.any(lam[upp[act] & ~eq] < -ltol):
        return v
    return w


def failure_error(result: QPResult) -> InfeasibleError | ConvergenceError:
    """The error of a solve that did not end ``solved``.

    Parameters
    ----------
    result : QPResult
        The solve.

    Returns
    -------
    InfeasibleError or ConvergenceError
        :class:`~crane_lti.errors.InfeasibleError` if OSQP found the problem primal
        infeasible (hard constraints that cannot be met), else
        :class:`~crane_lti.errors.ConvergenceError`.
    """
    status = result.status
    if result.infeasible:
        return InfeasibleError(f"MPC: the QP is infeasible (OSQP status {status!r}): "
                               "hard constraints cannot be met", status, "OSQP")
    return ConvergenceError(f"MPC: OSQP ended with status {status!r} after "
                            f"{result.iterations} iterations")
