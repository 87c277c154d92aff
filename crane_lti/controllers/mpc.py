"""Constrained model predictive control on a discrete model, solved by OSQP.

The design model is in deviations from an operating point (trim)::

    x[k+1] = A x[k] + B (u[k] - u_op),      y[k] = y_op + C x[k]

``u`` are the *commands* (e.g. ``M`` [N m], ``F`` [N]); ``x`` may include disturbance
states (an augmented wave model: uncontrollable rows of ``A``, zero rows of ``B``), so
that the prediction carries the estimated disturbance forward. At every sample
:class:`MPC` minimizes over ``du_0 .. du_{N-1}`` (``du = u - u_op``)::

    sum_{k<N} x_k^T Q x_k + du_k^T R du_k  +  x_N^T P x_N  +  soft-constraint penalty

subject to

* input bounds on the TOTAL command ``u_min <= u_op + du_k <= u_max`` (trim included);
* optional rate limits ``|u_k - u_{k-1}| <= rate_max Ts`` (``u_{-1}`` = the command
  applied over the previous sample);
* optional output constraints ``z_min <= Cz x_k <= z_max`` (k = 1..N, deviations),
  soft by default: slack ``e_k >= 0`` on both sides, penalty
  ``soft_l2 * ||e||^2 + soft_l1 * sum(e)`` (an L1 weight above the constraints'
  multipliers makes the soft constraint exact when it can be met); ``soft=False``
  makes them hard (the QP may then be infeasible).

``P`` defaults to the discrete Riccati solution of ``(A, B, Q, R)`` (of its leading
``n_regulated`` block when the model carries disturbance states), so that without
active constraints the first move equals the discrete LQR ``du = -K x``
(:attr:`MPC.lqr_gain`) exactly.

**The QP** is condensed (the states are eliminated: ``X = Phi x_0 + Gamma U``), built
once in scaled inputs (each command divided by its half-range) and whitened (OSQP is
given ``w = Lc^T U`` with ``H = Lc Lc^T``: an identity Hessian; the condensed Hessian
of the crane has a condition number near 1e7, on which ADMM ends far from the
optimum) as scipy.sparse CSC matrices, and set up once in OSQP; each sample only
updates ``q`` and the bounds ``l, u`` and solves warm-started (the previous solution).
OSQP's answer is then polished on its active set by an exact KKT solve, kept only if
it satisfies the KKT conditions (so an inactive-constraint solve is exact). The wall
time of every solve is recorded (:meth:`MPC.solve_stats`: median, p99).

**Estimator.** :meth:`MPC.update` runs the filter-form observer given by its gain
``L`` (e.g. a discrete Kalman filter's current-estimate gain)::

    x_pred = A x_filt[k-1] + B (u_applied[k-1] - u_op)      (x_pred = x_init at k = 0)
    x_filt = x_pred + L (y[k] - y_op - C x_pred)

then solves the QP from ``x_filt`` (:attr:`MPC.state`) and returns the first move.
Feeding the *applied* command to the predictor makes the estimator see saturation
(anti-windup of any integrating disturbance state).

**Failures.** With ``on_failure="raise"`` (default) a solve that does not end
``solved`` raises :class:`~crane_lti.errors.InfeasibleError` (primal infeasible) or
:class:`~crane_lti.errors.ConvergenceError` (anything else): no silent result. With
``on_failure="fallback"`` the command is the documented safe fallback
``clip(u_op - K x_filt, u_min, u_max)`` (the unconstrained first move, i.e. the
discrete LQR, clipped to the input bounds; rate limits and output constraints are
not enforced then), and :attr:`MPC.failures` counts such samples.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_discrete_are

from crane_lti.checks import as_array, as_bool, as_float, as_int
from crane_lti.controllers._plant import weight
from crane_lti.controllers.protocol import LoopContext, check_context
from crane_lti.errors import ConvergenceError, InfeasibleError

__all__ = ["MPC", "MPCSolution", "FilterEstimator", "ClippedLinearController"]

_FAILURE_MODES = ("raise", "fallback")


def _matrix(value, name: str, shape: tuple[int, int]) -> np.ndarray:
    arr = as_array(value, name, real=True)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def _vector(value, name: str, n: int, default: float, allow_inf: bool = False) -> np.ndarray:
    if value is None:
        return np.full(n, default)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape == (1,) and n > 1:
        arr = np.full(n, arr[0])
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {arr.shape}")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ValueError(f"{name} must be finite{' or +-inf' if allow_inf else ''}, got {arr}")
    return arr


class FilterEstimator:
    """Filter-form (current-estimate) observer with a given gain.

    ``x_pred = A x_filt[k-1] + B (u_applied - u_op)`` (``x_init`` at the first
    sample), ``x_filt = x_pred + L (y - y_op - C x_pred)``; deviations from the
    operating point.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Discrete state matrix.
    B : array_like, shape (n, m)
        Input matrix of the commands.
    C : array_like, shape (ny, n)
        Measurement matrix.
    L : array_like, shape (n, ny)
        Filter gain (e.g. ``P C^T (C P C^T + V)^-1`` of a discrete Kalman filter,
        ``P`` its a-priori covariance).
    y_op : array_like, shape (ny,)
        Measured signals at the operating point (totals).
    u_op : array_like, shape (m,)
        Commands at the operating point (totals).
    x_init : array_like, shape (n,), optional
        Prediction at the first sample (default zero: at the operating point).
    """

    def __init__(self, A, B, C, L, y_op, u_op, x_init=None) -> None:
        self.A = as_array(A, "A", real=True)
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {self.A.shape}")
        self.B = as_array(B, "B", real=True).reshape(n, -1)
        m = self.B.shape[1]
        self.C = as_array(C, "C", real=True).reshape(-1, n)
        ny = self.C.shape[0]
        self.L = _matrix(L, "L", (n, ny))
        self.y_op = _vector(y_op, "y_op", ny, 0.0)
        self.u_op = _vector(u_op, "u_op", m, 0.0)
        self.x_init = _vector(x_init, "x_init", n, 0.0)
        self.reset()

    def reset(self) -> None:
        """Back to the first sample (the next step predicts ``x_init``)."""
        self._x = None

    def step(self, y, u_applied) -> np.ndarray:
        """One sample: predict with the applied command, correct with ``y``.

        Parameters
        ----------
        y : array_like, shape (ny,)
            Measured signals (totals).
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals); unused at the first.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The filtered estimate (deviations).
        """
        y = np.asarray(y, dtype=float)
        if self._x is None:
            x_pred = self.x_init.copy()
        else:
            x_pred = self.A @ self._x + self.B @ (np.asarray(u_applied, dtype=float) - self.u_op)
        self._x = x_pred + self.L @ (y - self.y_op - self.C @ x_pred)
        return self._x.copy()

    @property
    def state(self) -> np.ndarray:
        """The current filtered estimate (``x_init`` before the first sample)."""
        return (self.x_init if self._x is None else self._x).copy()


class MPCSolution:
    """One solve of the MPC's QP.

    Attributes
    ----------
    u : numpy.ndarray, shape (m,)
        First command (total, trim included): what is applied.
    plan : numpy.ndarray, shape (N, m)
        The planned commands (totals) over the horizon.
    slack : numpy.ndarray, shape (N, nz)
        Soft-constraint slack per step (zeros without soft constraints).
    predicted : numpy.ndarray, shape (N + 1, n)
        Predicted states (deviations), ``predicted[0]`` the initial state.
    status : str
        OSQP status (``"solved"`` on success; ``"fallback: <status>"`` if the safe
        fallback was used).
    iterations : int
        ADMM iterations.
    solve_time : float
        Wall time of the OSQP update and solve [s].
    cost : float
        Optimal cost (without the constant ``x_0^T Q x_0``), SI.
    """

    def __init__(self, u, plan, slack, predicted, status, iterations, solve_time, cost):
        self.u = u
        self.plan = plan
        self.slack = slack
        self.predicted = predicted
        self.status = status
        self.iterations = iterations
        self.solve_time = solve_time
        self.cost = cost

    def __repr__(self) -> str:
        return (f"MPCSolution(status={self.status!r}, u={self.u}, iterations="
                f"{self.iterations}, solve_time={1e3 * self.solve_time:.3f} ms)")


class MPC:
    """Constrained MPC with its own filter-form estimator (a DiscreteController).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Discrete state matrix of the design model (deviations).
    B : array_like, shape (n, m)
        Input matrix of the commands.
    Q : array_like, shape (n, n) or (n,)
        State weight (symmetric PSD; SI units of the model's states).
    R : array_like, shape (m, m) or (m,)
        Command weight (symmetric PD).
    Ts : float
        Sample period [s] (> 0).
    measured : sequence of str
        Names of the measured signals (rows of ``C``).
    commands : sequence of str
        Names of the commands (columns of ``B``).
    C : array_like, shape (ny, n)
        Measurement matrix of the estimator.
    L : array_like, shape (n, ny)
        Filter gain of the estimator.
    u_op : array_like, shape (m,)
        Commands at the operating point (trim), totals.
    y_op : array_like, shape (ny,)
        Measured signals at the operating point, totals.
    N : int, optional
        Horizon (default 20), >= 1.
    P : array_like, shape (n, n), optional
        Terminal weight (default: discrete Riccati solution, see ``n_regulated``).
    n_regulated : int, optional
        With disturbance states appended to the model, the number of leading states
        whose Riccati solution is the terminal weight (the rest get zero); default all.
    u_min, u_max : array_like, shape (m,), optional
        Bounds on the total command (default -inf, +inf).
    rate_max : array_like, shape (m,), optional
        Rate limits [command units per second] (default none).
    Cz : array_like, shape (nz, n), optional
        Constrained outputs ``z = Cz x`` (deviations).
    z_min, z_max : array_like, shape (nz,), optional
        Their bounds (deviations; default -inf, +inf).
    soft : bool, optional
        Output constraints soft (default True) or hard.
    soft_l1, soft_l2 : float, optional
        Penalties on the slack (per unit of ``z``, and per unit squared); >= 0, at least
        one > 0 when soft (defaults 0 and 1e6).
    state_names : sequence of str, optional
        Names of the model states (default ``x0, x1, ...``).
    x_init : array_like, shape (n,), optional
        Estimator prediction at the first sample (default zero).
    on_failure : str, optional
        ``"raise"`` (default) or ``"fallback"`` (see the module docstring).
    eps : float, optional
        OSQP absolute and relative tolerance (default 1e-6); the solution is then
        polished on its active set (an exact KKT solve, see ``_polish``).
    max_iter : int, optional
        OSQP iteration limit (default 20000).
    """

    def __init__(
        self,
        A,
        B,
        Q,
        R,
        *,
        Ts: float,
        measured: Sequence[str],
        commands: Sequence[str],
        C,
        L,
        u_op,
        y_op,
        N: int = 20,
        P=None,
        n_regulated: int | None = None,
        u_min=None,
        u_max=None,
        rate_max=None,
        Cz=None,
        z_min=None,
        z_max=None,
        soft: bool = True,
        soft_l1: float = 0.0,
        soft_l2: float = 1e6,
        state_names: Sequence[str] | None = None,
        x_init=None,
        on_failure: str = "raise",
        eps: float = 1e-6,
        max_iter: int = 20000,
    ) -> None:
        import osqp

        self.A = as_array(A, "A", real=True)
        n = self.A.shape[0] if self.A.ndim == 2 else -1
        if self.A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {self.A.shape}")
        self.B = as_array(B, "B", real=True)
        if self.B.ndim != 2 or self.B.shape[0] != n:
            raise ValueError(f"B must have shape ({n}, m), got {self.B.shape}")
        m = self.B.shape[1]
        self.Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        self.measured = tuple(measured)
        self.commands = tuple(commands)
        if len(self.commands) != m:
            raise ValueError(f"commands must name the {m} columns of B, got {self.commands}")
        self.state_names = (tuple(f"x{i}" for i in range(n)) if state_names is None
                            else tuple(state_names))
        if len(self.state_names) != n:
            raise ValueError(f"state_names must have {n} names, got {len(self.state_names)}")
        self.Q = weight(Q, n, "Q", False, self.state_names)
        self.R = weight(R, m, "R", True, self.commands)
        self.N = as_int(N, "N", low=1)
        self.u_op = _vector(u_op, "u_op", m, 0.0)
        self.u_min = _vector(u_min, "u_min", m, -np.inf, allow_inf=True)
        self.u_max = _vector(u_max, "u_max", m, np.inf, allow_inf=True)
        if not np.all(self.u_min < self.u_max):
            raise ValueError(f"u_min must be < u_max, got {self.u_min} and {self.u_max}")
        self.rate_max = None if rate_max is None else _vector(rate_max, "rate_max", m, np.inf,
                                                              allow_inf=True)
        if self.rate_max is not None and not np.all(self.rate_max > 0):
            raise ValueError(f"rate_max must be > 0, got {self.rate_max}")
        if on_failure not in _FAILURE_MODES:
            raise ValueError(f"on_failure must be one of {_FAILURE_MODES}, got {on_failure!r}")
        self.on_failure = on_failure
        self.soft = as_bool(soft, "soft")
        self.soft_l1 = as_float(soft_l1, "soft_l1", low=0.0)
        self.soft_l2 = as_float(soft_l2, "soft_l2", low=0.0)
        if Cz is None:
            if z_min is not None or z_max is not None:
                raise ValueError("z_min / z_max need Cz (the constrained outputs)")
            self.Cz = np.zeros((0, n))
        else:
            self.Cz = as_array(Cz, "Cz", real=True).reshape(-1, n)
        nz = self.Cz.shape[0]
        self.z_min = _vector(z_min, "z_min", nz, -np.inf, allow_inf=True)
        self.z_max = _vector(z_max, "z_max", nz, np.inf, allow_inf=True)
        if nz and not np.all(self.z_min < self.z_max):
            raise ValueError(f"z_min must be < z_max, got {self.z_min} and {self.z_max}")
        if nz and self.soft and not (self.soft_l1 > 0 or self.soft_l2 > 0):
            raise ValueError("soft constraints need soft_l1 > 0 or soft_l2 > 0")
        self.eps = as_float(eps, "eps", low=0.0, low_open=True)
        self.max_iter = as_int(max_iter, "max_iter", low=1)
        self.n_regulated = n if n_regulated is None else as_int(n_regulated, "n_regulated",
                                                                 low=1, high=n)
        nr = self.n_regulated
        half = 0.5 * (self.u_max - self.u_min)
        # inputs in units of their half-range (B of the crane is ~1e-10 per N m)
        self._Tu = np.where(np.isfinite(half), half, 1.0 / np.sqrt(np.diag(self.R)))
        Tu = self._Tu
        if P is None:
            try:
                Pr = solve_discrete_are(self.A[:nr, :nr], self.B[:nr] * Tu[None, :],
                                        self.Q[:nr, :nr], self.R * np.outer(Tu, Tu))
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise ConvergenceError(
                    f"MPC: the discrete Riccati equation of the leading {nr} states failed "
                    f"({exc}); with disturbance states pass n_regulated, or give P") from exc
            self.P = np.zeros((n, n))
            self.P[:nr, :nr] = 0.5 * (Pr + Pr.T)
        else:
            self.P = weight(P, n, "P", False, self.state_names)
        Ar, Br, Pr = self.A[:nr, :nr], self.B[:nr], self.P[:nr, :nr]
        #: unconstrained discrete LQR gain of the regulated states, du = -K x[:nr]
        Brs, Rs = Br * Tu[None, :], self.R * np.outer(Tu, Tu)
        self.lqr_gain = np.linalg.solve(Rs + Brs.T @ Pr @ Brs, Brs.T @ Pr @ Ar) * Tu[:, None]
        self.estimator = FilterEstimator(self.A, self.B, C, L, y_op, self.u_op, x_init)
        if self.estimator.C.shape[0] != len(self.measured):
            raise ValueError(f"measured must name the {self.estimator.C.shape[0]} rows of C, "
                             f"got {self.measured}")
        self._build()
        self._osqp = osqp.OSQP()
        self._osqp.setup(self._Pw, np.zeros(self._nv), self._Aw, self._l0.copy(),
                         self._u0.copy(), eps_abs=self.eps, eps_rel=self.eps,
                         eps_prim_inf=1e-7, eps_dual_inf=1e-7, polishing=False,
                         warm_starting=True, max_iter=self.max_iter, verbose=False)
        self.failures = 0
        self.solve_times: list[float] = []
        self._u_prev = self.u_op.copy()
        self.last: MPCSolution | None = None

    # ------------------------------------------------------------------ the QP
    def _build(self) -> None:
        A, B, N = self.A, self.B, self.N
        n, m = B.shape
        nz = self.Cz.shape[0]
        Bs = B * self._Tu[None, :]
        # Phi (N+1) blocks of A^k, Gamma lower block-triangular A^(k-1-j) B
        Phi = np.zeros(((N + 1) * n, n))
        Phi[:n] = np.eye(n)
        for k in range(1, N + 1):
            Phi[k * n:(k + 1) * n] = A @ Phi[(k - 1) * n:k * n]
        Gam = np.zeros(((N + 1) * n, N * m))
        for k in range(1, N + 1):
            Gam[k * n:(k + 1) * n] = A @ Gam[(k - 1) * n:k * n]
            Gam[k * n:(k + 1) * n, (k - 1) * m:k * m] = Bs
        self._Phi, self._Gam = Phi, Gam
        Qb = sp.block_diag([self.Q] * (N - 1) + [self.P]).toarray()  # x_1 .. x_N
        Gx, Px = Gam[n:], Phi[n:]
        H = Gx.T @ Qb @ Gx + np.kron(np.eye(N), self.R * np.outer(self._Tu, self._Tu))
        F = Gx.T @ Qb @ Px
        use_slack = nz > 0 and self.soft
        ns = nz * N if use_slack else 0
        self._Tz = np.ones(nz)
        if nz:
            span = self.z_max - self.z_min
            self._Tz = np.where(np.isfinite(span), 0.5 * span, 1.0)
        nv = N * m + ns
        Hfull = np.zeros((nv, nv))
        Hfull[:N * m, :N * m] = H
        lin_slack = np.zeros(nv)
        if ns:
            tz = np.tile(self._Tz, N)
            Hfull[N * m:, N * m:] = np.diag(self.soft_l2 * tz**2)
            lin_slack[N * m:] = self.soft_l1 * tz
        self._cost_scale = float(max(np.abs(np.diag(Hfull)).max(), 1e-300))
        self._H, self._F = H, F
        self._Pq = sp.triu(sp.csc_matrix(2.0 * Hfull / self._cost_scale), format="csc")
        self._q_lin = lin_slack / self._cost_scale
        self._Fq = np.zeros((nv, n))
        self._Fq[:N * m] = 2.0 * F / self._cost_scale
        rows, lo, hi = [], [], []
        # 1. input bounds (scaled deviations)
        I_u = sp.hstack([sp.eye(N * m), sp.csc_matrix((N * m, ns))])
        rows.append(I_u)
        lo.append(np.tile((self.u_min - self.u_op) / self._Tu, N))
        hi.append(np.tile((self.u_max - self.u_op) / self._Tu, N))
        self._rate_rows = None
        if self.rate_max is not None:
            D = sp.eye(N * m) - sp.eye(N * m, k=-m)
            self._rate_rows = (sum(r.shape[0] for r in rows), N * m)
            rows.append(sp.hstack([D, sp.csc_matrix((N * m, ns))]))
            dmax = np.tile(self.rate_max * self.Ts / self._Tu, N)
            lo.append(-dmax)
            hi.append(dmax.copy())
        self._z_rows = None
        if nz:
            Cblk = sp.block_diag([self.Cz / self._Tz[:, None]] * N).toarray()
            CG = Cblk @ Gx
            self._CPhi = Cblk @ Px
            self._z_rows = (sum(r.shape[0] for r in rows), nz * N)
            zmin = np.tile(self.z_min / self._Tz, N)
            zmax = np.tile(self.z_max / self._Tz, N)
            if use_slack:
                E = sp.eye(ns)
                rows.append(sp.hstack([sp.csc_matrix(CG), -E]))  # z - e <= zmax
                lo.append(np.full(ns, -np.inf))
                hi.append(zmax)
                rows.append(sp.hstack([sp.csc_matrix(CG), E]))  # z + e >= zmin
                lo.append(zmin)
                hi.append(np.full(ns, np.inf))
                rows.append(sp.hstack([sp.csc_matrix((ns, N * m)), E]))  # e >= 0
                lo.append(np.zeros(ns))
                hi.append(np.full(ns, np.inf))
            else:
                rows.append(sp.csc_matrix(CG))
                lo.append(zmin)
                hi.append(zmax)
        self._Aq = sp.vstack(rows, format="csc")
        self._Aqd = self._Aq.toarray()
        self._Hq = 2.0 * Hfull / self._cost_scale
        # OSQP (ADMM) converges slowly on the ill-conditioned condensed Hessian (cond
        # ~1e7 for the crane): solve in whitened variables v = W w, W = Lc^-T with
        # Hq = Lc Lc^T, so that OSQP sees the identity Hessian (same constraint rows and
        # duals, A v = (A W) w). Not possible if Hq is singular (pure L1 slack penalty).
        try:
            Lc = np.linalg.cholesky(self._Hq)
        except np.linalg.LinAlgError:
            self._W = None
            self._Pw, self._Aw = self._Pq, self._Aq
        else:
            self._W = np.linalg.inv(Lc.T)
            self._Pw = sp.identity(nv, format="csc")
            Aw = self._Aqd @ self._W
            Aw[np.abs(Aw) < 1e-14 * np.abs(Aw).max()] = 0.0
            self._Aw = sp.csc_matrix(Aw)
        self._l0 = np.concatenate(lo)
        self._u0 = np.concatenate(hi)
        self._nv, self._ns = nv, ns

    def _bounds(self, x: np.ndarray, u_prev: np.ndarray):
        lo, hi = self._l0.copy(), self._u0.copy()
        m = self.B.shape[1]
        if self._rate_rows is not None:
            r0 = self._rate_rows[0]
            shift = (u_prev - self.u_op) / self._Tu
            lo[r0:r0 + m] += shift
            hi[r0:r0 + m] += shift
        if self._z_rows is not None:
            z0 = self._CPhi @ x
            r0, nzN = self._z_rows
            if self._ns:
                hi[r0:r0 + nzN] -= z0
                lo[r0 + nzN:r0 + 2 * nzN] -= z0
            else:
                lo[r0:r0 + nzN] -= z0
                hi[r0:r0 + nzN] -= z0
        return lo, hi

    def _polish(self, v, y, lo, hi, q) -> np.ndarray:
        """Re-solve on OSQP's active set (its KKT system, dense); keep it if optimal.

        OSQP's own polishing prints to stdout even with ``verbose=False``; this is the
        same step: rows with ``A v - l < -y`` (lower) or ``u - A v < y`` (upper) are
        taken as equalities and the equality-constrained QP is solved exactly. The
        result replaces ``v`` only if it satisfies the KKT conditions: every
        constraint (to 1e-9 of the scaled bounds) and multipliers of the right sign
        (then it is the exact optimum). Without active constraints this is the exact
        unconstrained minimizer (the discrete LQR move).
        """
        Aq = self._Aqd
        z = Aq @ v
        low = (z - lo) < -y
        upp = (hi - z) < y
        act = np.flatnonzero(low | upp)
        b = np.where(low[act], lo[act], hi[act])
        H = self._Hq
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

    def unconstrained_gain(self) -> np.ndarray:
        """Gain ``K_N`` of the unconstrained first move ``du_0 = -K_N x`` (all states).

        Equal to ``[lqr_gain, 0]`` with the default terminal weight and no disturbance
        states; with disturbance states its last columns are the feedforward of the
        predicted disturbance over the horizon.
        """
        m = self.B.shape[1]
        G = np.linalg.solve(self._H, self._F)[:m]
        return G * self._Tu[:, None]

    def solve(self, x, u_prev=None) -> MPCSolution:
        """Solve the QP from the state ``x`` (deviations).

        Parameters
        ----------
        x : array_like, shape (n,)
            Initial state (deviations from the operating point).
        u_prev : array_like, shape (m,), optional
            Command applied over the previous sample (totals), for the rate limits
            (default ``u_op``).

        Returns
        -------
        MPCSolution

        Raises
        ------
        InfeasibleError, ConvergenceError
            With ``on_failure="raise"``, if OSQP does not end ``solved``.
        """
        import osqp

        x = as_array(x, "x", real=True).reshape(-1)
        if x.shape != (self.A.shape[0],):
            raise ValueError(f"x must have {self.A.shape[0]} entries, got {x.shape}")
        u_prev = self.u_op if u_prev is None else _vector(u_prev, "u_prev", len(self.u_op), 0)
        lo, hi = self._bounds(x, u_prev)
        q = self._Fq @ x + self._q_lin
        t0 = time.perf_counter()
        qw = q if self._W is None else self._W.T @ q
        self._osqp.update(q=qw, l=lo, u=hi)
        res = self._osqp.solve(raise_error=False)
        elapsed = time.perf_counter() - t0
        self.solve_times.append(elapsed)
        N, m = self.N, self.B.shape[1]
        status = str(res.info.status)
        if res.info.status_val != osqp.SolverStatus.OSQP_SOLVED:
            return self._failure(x, status, res.info.status_val, int(res.info.iter), elapsed)
        v = np.asarray(res.x, dtype=float)
        if self._W is not None:
            v = self._W @ v
        v = self._polish(v, np.asarray(res.y, dtype=float), lo, hi, q)
        du = v[:N * m].reshape(N, m) * self._Tu[None, :]
        plan = self.u_op[None, :] + du
        # the solver's tolerance: project the first move onto the bounds (<= eps)
        viol = np.maximum(plan[0] - self.u_max, self.u_min - plan[0])
        if np.any(viol > 100 * self.eps * self._Tu):
            raise ConvergenceError(f"MPC: OSQP solution violates the input bounds by {viol}")
        plan = np.clip(plan, self.u_min, self.u_max)
        slack = (v[N * m:].reshape(N, -1) * self._Tz[None, :] if self._ns
                 else np.zeros((N, self.Cz.shape[0])))
        pred = (self._Phi @ x + self._Gam @ v[:N * m]).reshape(N + 1, -1)
        cost = float(res.info.obj_val) * self._cost_scale
        sol = MPCSolution(plan[0].copy(), plan, slack, pred, status, int(res.info.iter),
                          elapsed, cost)
        self.last = sol
        return sol

    def _failure(self, x, status, status_val, iters, elapsed) -> MPCSolution:
        import osqp

        if self.on_failure == "raise":
            infeasible = status_val in (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE,
                                        osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)
            if infeasible:
                raise InfeasibleError(f"MPC: the QP is infeasible (OSQP status {status!r}): "
                                      "hard constraints cannot be met", status, "OSQP")
            raise ConvergenceError(f"MPC: OSQP ended with status {status!r} after {iters} "
                                   "iterations")
        self.failures += 1
        nr = self.n_regulated
        u = np.clip(self.u_op - self.lqr_gain @ x[:nr], self.u_min, self.u_max)
        plan = np.tile(u, (self.N, 1))
        sol = MPCSolution(u, plan, np.zeros((self.N, self.Cz.shape[0])),
                          np.tile(x, (self.N + 1, 1)), f"fallback: {status}", iters, elapsed,
                          float("nan"))
        self.last = sol
        return sol

    # ------------------------------------------------------------------ protocol
    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the estimator, the failure counter and the timing; check the loop.

        Parameters
        ----------
        context : LoopContext, optional
            The run: its sample period must be ``Ts``; its ``measured`` / ``commands``
            must contain this controller's; ``delay`` must be 0; ``u_initial`` seeds
            the rate limit.
        """
        self.estimator.reset()
        self.failures = 0
        self.solve_times = []
        self.last = None
        self._u_prev = self.u_op.copy()
        if context is None:
            return
        check_context(self, context)
        if context.delay != 0:
            raise ValueError(f"the loop has a computation delay of {context.delay} sample(s); "
                             "this MPC's prediction model has none (augment the model with "
                             "the delayed command to use one)")
        ui = np.asarray(context.u_initial, dtype=float).reshape(-1)
        self._u_prev = np.array([ui[list(context.commands).index(c)] for c in self.commands])

    def update(self, k: int, y, u_applied) -> np.ndarray:
        """One sample: estimate, solve, return the first move (total command).

        Parameters
        ----------
        k : int
            Sample index (unused: time invariant).
        y : array_like, shape (ny,)
            Measured signals (totals), order of ``measured``.
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals).

        Returns
        -------
        numpy.ndarray, shape (m,)
        """
        u_applied = np.asarray(u_applied, dtype=float).reshape(-1)
        x = self.estimator.step(y, u_applied)
        return self.solve(x, u_applied).u

    @property
    def state(self) -> np.ndarray:
        """The state estimate (deviations), shape ``(n,)``."""
        return self.estimator.state

    def solve_stats(self) -> dict:
        """Solve-time statistics of the samples since the last reset.

        Returns
        -------
        dict
            ``n``, ``median_ms``, ``p99_ms``, ``max_ms``, ``failures``.
        """
        t = np.asarray(self.solve_times) * 1e3
        if not t.size:
            return {"n": 0, "median_ms": float("nan"), "p99_ms": float("nan"),
                    "max_ms": float("nan"), "failures": self.failures}
        return {"n": int(t.size), "median_ms": float(np.median(t)),
                "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max()),
                "failures": self.failures}

    def clipped_linear(self) -> ClippedLinearController:
        """The unconstrained first move with the same estimator, clipped to the bounds.

        The linear design MPC is compared with: ``u = clip(u_op - K_N x_filt)`` with
        ``K_N`` = :meth:`unconstrained_gain`.
        """
        return ClippedLinearController(self.unconstrained_gain(), self.estimator_copy(),
                                       Ts=self.Ts, measured=self.measured,
                                       commands=self.commands, u_min=self.u_min,
                                       u_max=self.u_max, state_names=self.state_names)

    def estimator_copy(self) -> FilterEstimator:
        """A fresh estimator with the same matrices."""
        e = self.estimator
        return FilterEstimator(e.A, e.B, e.C, e.L, e.y_op, e.u_op, e.x_init)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        """A JSON-able description from which :meth:`from_dict` rebuilds the MPC."""
        e = self.estimator

        def lst(a):
            return np.asarray(a, dtype=float).tolist()

        def bound(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        return {
            "type": "mpc", "version": 1, "Ts": self.Ts, "N": self.N,
            "measured": list(self.measured), "commands": list(self.commands),
            "state_names": list(self.state_names),
            "A": lst(self.A), "B": lst(self.B), "Q": lst(self.Q), "R": lst(self.R),
            "P": lst(self.P), "n_regulated": self.n_regulated,
            "C": lst(e.C), "L": lst(e.L), "u_op": lst(self.u_op), "y_op": lst(e.y_op),
            "x_init": lst(e.x_init),
            "u_min": [None if v == -np.inf else float(v) for v in self.u_min],
            "u_max": bound(self.u_max),
            "rate_max": None if self.rate_max is None else bound(self.rate_max),
            "Cz": lst(self.Cz), "z_min": bound(self.z_min), "z_max": bound(self.z_max),
            "soft": self.soft, "soft_l1": self.soft_l1, "soft_l2": self.soft_l2,
            "on_failure": self.on_failure, "eps": self.eps, "max_iter": self.max_iter,
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> MPC:
        """Rebuild an MPC from :meth:`to_dict` output.

        Parameters
        ----------
        data : mapping
            The dictionary (e.g. loaded from JSON).
        """
        if data.get("type") != "mpc" or data.get("version") != 1:
            raise ValueError(f"not an MPC description (type 'mpc', version 1): "
                             f"type={data.get('type')!r}, version={data.get('version')!r}")

        def bound(v, sign):
            if v is None:
                return None
            return [sign * np.inf if b is None else b for b in v]

        nz = len(data["Cz"])
        return cls(
            data["A"], data["B"], data["Q"], data["R"], Ts=data["Ts"],
            measured=data["measured"], commands=data["commands"], C=data["C"], L=data["L"],
            u_op=data["u_op"], y_op=data["y_op"], N=data["N"], P=data["P"],
            n_regulated=data["n_regulated"], u_min=bound(data["u_min"], -1),
            u_max=bound(data["u_max"], 1), rate_max=bound(data["rate_max"], 1),
            Cz=data["Cz"] if nz else None, z_min=bound(data["z_min"], -1) if nz else None,
            z_max=bound(data["z_max"], 1) if nz else None, soft=data["soft"],
            soft_l1=data["soft_l1"], soft_l2=data["soft_l2"],
            state_names=data["state_names"], x_init=data["x_init"],
            on_failure=data["on_failure"], eps=data["eps"], max_iter=data["max_iter"],
        )


class ClippedLinearController:
    """A linear state feedback on a filter-form estimate, clipped to input bounds.

    ``u = clip(u_op - K x_filt, u_min, u_max)``; the estimator is fed the applied
    command, which is its anti-windup.

    Parameters
    ----------
    K : array_like, shape (m, n)
        Gain on the estimate (deviations).
    estimator : FilterEstimator
        The estimator (its ``u_op`` is the operating command).
    Ts : float
        Sample period [s].
    measured, commands : sequence of str
        Signal names.
    u_min, u_max : array_like, shape (m,)
        Bounds on the total command (+-inf for none).
    state_names : sequence of str
        Names of the estimator's states.
    """

    def __init__(self, K, estimator: FilterEstimator, *, Ts: float, measured, commands,
                 u_min, u_max, state_names) -> None:
        self.estimator = estimator
        n = estimator.A.shape[0]
        m = estimator.B.shape[1]
        self.K = _matrix(K, "K", (m, n))
        self.Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        self.measured = tuple(measured)
        self.commands = tuple(commands)
        self.state_names = tuple(state_names)
        self.u_min = _vector(u_min, "u_min", m, -np.inf, allow_inf=True)
        self.u_max = _vector(u_max, "u_max", m, np.inf, allow_inf=True)

    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the estimator; check the loop's sample period and names.

        Parameters
        ----------
        context : LoopContext, optional
            The run.
        """
        self.estimator.reset()
        if context is None:
            return
        check_context(self, context)
        if context.delay != 0:
            raise ValueError(f"the loop has a computation delay of {context.delay} sample(s); "
                             "this controller's estimator assumes none")

    def update(self, k: int, y, u_applied) -> np.ndarray:
        """One sample: estimate and return the clipped command (totals).

        Parameters
        ----------
        k : int
            Sample index (unused).
        y : array_like, shape (ny,)
            Measured signals (totals).
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals).
        """
        x = self.estimator.step(y, u_applied)
        return np.clip(self.estimator.u_op - self.K @ x, self.u_min, self.u_max)

    @property
    def state(self) -> np.ndarray:
        """The state estimate (deviations)."""
        return self.estimator.state
