"""The MPC's quadratic program: condensed prediction, cost and constraint rows, built once.

The states are eliminated (``X = Phi x_0 + Gamma U``), the inputs are scaled (each
command divided by its half-range, :func:`input_scale`) and the output constraints by
their half-span; the variables are ``v = [U; e]`` (scaled moves ``du_0 .. du_{N-1}``,
then the soft-constraint slacks). Scaled by ``cost_scale`` (the largest diagonal entry
of the Hessian), the problem of every sample is::

    minimize   1/2 v^T Hq v + (Fq x_0 + q_lin)^T v
    subject to lo(x_0, u_prev) <= Aq v <= hi(x_0, u_prev)

with constant ``Hq``, ``Fq``, ``Aq``: each sample only recomputes the linear term and
the bounds (:meth:`CondensedQP.linear_term`, :meth:`CondensedQP.bounds`). The rows of
``Aq`` are the input bounds, the rate limits (optional), then the output constraints
(``z - e <= z_max``, ``z + e >= z_min``, ``e >= 0`` when soft; ``z_min <= z <= z_max``
when hard). How it is solved is :mod:`crane_lti.controllers.mpc.solver`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_discrete_are

from crane_lti.controllers.mpc.settings import MPCSettings
from crane_lti.controllers.mpc.shapes import vector
from crane_lti.errors import ConvergenceError

__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class MPCConstraints:
    """The MPC's constraints checked against the model's sizes (what the QP is built from).

    Attributes
    ----------
    u_min, u_max : numpy.ndarray, shape (m,)
        Bounds on the total command (+-inf for none).
    rate_max : numpy.ndarray, shape (m,), or None
        Rate limits [command units per second].
    Cz : numpy.ndarray, shape (nz, n)
        Constrained outputs (``nz = 0``: none).
    z_min, z_max : numpy.ndarray, shape (nz,)
        Their bounds (deviations).
    soft : bool
        Soft output constraints.
    soft_l1, soft_l2 : float
        Slack penalties.
    """

    u_min: np.ndarray
    u_max: np.ndarray
    rate_max: np.ndarray | None
    Cz: np.ndarray
    z_min: np.ndarray
    z_max: np.ndarray
    soft: bool
    soft_l1: float
    soft_l2: float

    @classmethod
    def from_settings(cls, settings: MPCSettings, n: int, m: int) -> MPCConstraints:
        """Broadcast and check the settings' constraints for ``n`` states, ``m`` commands.

        Parameters
        ----------
        settings : MPCSettings
            The options.
        n, m : int
            Numbers of states and commands.

        Returns
        -------
        MPCConstraints
        """
        s = settings
        u_min = vector(s.u_min, "u_min", m, -np.inf, allow_inf=True)
        u_max = vector(s.u_max, "u_max", m, np.inf, allow_inf=True)
        if not np.all(u_min < u_max):
            raise ValueError(f"u_min must be < u_max, got {u_min} and {u_max}")
        rate_max = (None if s.rate_max is None
                    else vector(s.rate_max, "rate_max", m, np.inf, allow_inf=True))
        Cz = np.zeros((0, n)) if s.Cz is None else s.Cz.reshape(-1, n)
        nz = Cz.shape[0]
        z_min = vector(s.z_min, "z_min", nz, -np.inf, allow_inf=True)
        z_max = vector(s.z_max, "z_max", nz, np.inf, allow_inf=True)
        if nz and not np.all(z_min < z_max):
            raise ValueError(f"z_min must be < z_max, got {z_min} and {z_max}")
        return cls(u_min, u_max, rate_max, Cz, z_min, z_max, s.soft, s.soft_l1, s.soft_l2)


def input_scale(u_min: np.ndarray, u_max: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Scale of each command: its half-range, or ``1 / sqrt(R_ii)`` when unbounded.

    (``B`` of the crane is ~1e-10 per N m: the QP is built in scaled inputs.)

    Parameters
    ----------
    u_min, u_max : numpy.ndarray, shape (m,)
        Bounds on the total command.
    R : numpy.ndarray, shape (m, m)
        Command weight.

    Returns
    -------
    numpy.ndarray, shape (m,)
    """
    half = 0.5 * (u_max - u_min)
    return np.where(np.isfinite(half), half, 1.0 / np.sqrt(np.diag(R)))


def terminal_weight(A, B, Q, R, Tu: np.ndarray, n_regulated: int) -> np.ndarray:
    """The discrete Riccati solution of the leading ``n_regulated`` states (zero elsewhere).

    Parameters
    ----------
    A, B, Q, R : numpy.ndarray
        Model and weights (SI).
    Tu : numpy.ndarray, shape (m,)
        Input scale (:func:`input_scale`), in which the Riccati equation is solved.
    n_regulated : int
        Number of leading (regulated) states.

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Raises
    ------
    ConvergenceError
        If the Riccati solver fails (e.g. disturbance states included in the regulated
        block).
    """
    nr, n = n_regulated, A.shape[0]
    try:
        Pr = solve_discrete_are(A[:nr, :nr], B[:nr] * Tu[None, :], Q[:nr, :nr],
                                R * np.outer(Tu, Tu))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ConvergenceError(
            f"MPC: the discrete Riccati equation of the leading {nr} states failed "
            f"({exc}); with disturbance states pass n_regulated, or give P") from exc
    P = np.zeros((n, n))
    P[:nr, :nr] = 0.5 * (Pr + Pr.T)
    return P


def regulator_gain(A, B, R, P, Tu: np.ndarray, n_regulated: int) -> np.ndarray:
    """The unconstrained discrete LQR gain of the regulated states, ``du = -K x[:nr]``.

    Parameters
    ----------
    A, B, R, P : numpy.ndarray
        Model, command weight and terminal weight (SI).
    Tu : numpy.ndarray, shape (m,)
        Input scale.
    n_regulated : int
        Number of leading (regulated) states.

    Returns
    -------
    numpy.ndarray, shape (m, n_regulated)
    """
    nr = n_regulated
    Ar, Br, Pr = A[:nr, :nr], B[:nr], P[:nr, :nr]
    Brs, Rs = Br * Tu[None, :], R * np.outer(Tu, Tu)
    return np.linalg.solve(Rs + Brs.T @ Pr @ Brs, Brs.T @ Pr @ Ar) * Tu[:, None]


def prediction_matrices(A: np.ndarray, Bs: np.ndarray, N: int):
    """``Phi`` ((N+1) blocks of ``A^k``) and ``Gamma`` (lower block-triangular ``A^(k-1-j) B``).

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix.
    Bs : numpy.ndarray, shape (n, m)
        Input matrix of the scaled inputs.
    N : int
        Horizon.

    Returns
    -------
    Phi : numpy.ndarray, shape ((N + 1) n, n)
    Gamma : numpy.ndarray, shape ((N + 1) n, N m)
    """
    n, m = Bs.shape
    Phi = np.zeros(((N + 1) * n, n))
    Phi[:n] = np.eye(n)
    for k in range(1, N + 1):
        Phi[k * n:(k + 1) * n] = A @ Phi[(k - 1) * n:k * n]
    Gam = np.zeros(((N + 1) * n, N * m))
    for k in range(1, N + 1):
        Gam[k * n:(k + 1) * n] = A @ Gam[(k - 1) * n:k * n]
        Gam[k * n:(k + 1) * n, (k - 1) * m:k * m] = Bs
    return Phi, Gam


class CondensedQP:
    """The MPC's QP in condensed, scaled form (see the module docstring).

    Parameters
    ----------
    A, B : numpy.ndarray
        The design model (deviations), shapes (n, n) and (n, m).
    Q, R, P : numpy.ndarray
        State, command and terminal weights (SI).
    N : int
        Horizon.
    Ts : float
        Sample period [s] (of the rate limits).
    u_op : numpy.ndarray, shape (m,)
        Commands at the operating point (totals).
    Tu : numpy.ndarray, shape (m,)
        Input scale (:func:`input_scale`).
    constraints : MPCConstraints
        The constraints.

    Attributes
    ----------
    Phi, Gam : numpy.ndarray
        Prediction ``X = Phi x_0 + Gam U`` (scaled ``U``), ``X = [x_0; ..; x_N]``.
    H, F : numpy.ndarray
        Condensed cost ``U^T H U + 2 x_0^T F^T U`` of the moves (scaled, not divided).
    Hq, Fq, q_lin : numpy.ndarray
        The QP's Hessian, the linear term's gain on ``x_0`` and its constant part.
    Aq : scipy.sparse.csc_matrix
        Constraint rows (``Aqd``: the same, dense); ``lo``, ``hi``: their bounds at
        ``x_0 = 0``, ``u_prev = u_op``.
    nv, ns : int
        Numbers of variables and of slacks.
    Tu, Tz : numpy.ndarray
        Scales of the inputs and of the constrained outputs.
    cost_scale : float
        The cost is ``cost_scale`` times the QP's objective.
    """

    def __init__(self, A, B, Q, R, P, *, N: int, Ts: float, u_op: np.ndarray,
                 Tu: np.ndarray, constraints: MPCConstraints) -> None:
        n, m = B.shape
        c = constraints
        self.N, self.m, self.u_op, self.Tu = N, m, u_op, Tu
        self.Phi, self.Gam = prediction_matrices(A, B * Tu[None, :], N)
        Gx, Px = self.Gam[n:], self.Phi[n:]  # x_1 .. x_N
        Qb = sp.block_diag([Q] * (N - 1) + [P]).toarray()
        self.H = Gx.T @ Qb @ Gx + np.kron(np.eye(N), R * np.outer(Tu, Tu))
        self.F = Gx.T @ Qb @ Px
        nz = c.Cz.shape[0]
        self.ns = nz * N if nz > 0 and c.soft else 0
        self.nv = N * m + self.ns
        self.Tz = np.ones(nz)
        if nz:
            span = c.z_max - c.z_min
            self.Tz = np.where(np.isfinite(span), 0.5 * span, 1.0)
        self._cost(c, n)
        self._rows(c, Ts, Gx, Px)

    def _cost(self, c: MPCConstraints, n: int) -> None:
        N, m, nv, ns = self.N, self.m, self.nv, self.ns
        Hfull = np.zeros((nv, nv))
        Hfull[:N * m, :N * m] = self.H
        lin_slack = np.zeros(nv)
        if ns:
            tz = np.tile(self.Tz, N)
            Hfull[N * m:, N * m:] = np.diag(c.soft_l2 * tz**2)
            lin_slack[N * m:] = c.soft_l1 * tz
        self.cost_scale = float(max(np.abs(np.diag(Hfull)).max(), 1e-300))
        self.q_lin = lin_slack / self.cost_scale
        self.Fq = np.zeros((nv, n))
        self.Fq[:N * m] = 2.0 * self.F / self.cost_scale
        self.Hq = 2.0 * Hfull / self.cost_scale

    def _rows(self, c: MPCConstraints, Ts: float, Gx: np.ndarray, Px: np.ndarray) -> None:
        N, m, ns = self.N, self.m, self.ns
        nz = c.Cz.shape[0]
        # 1. input bounds (scaled deviations)
        rows = [sp.hstack([sp.eye(N * m), sp.csc_matrix((N * m, ns))])]
        lo = [np.tile((c.u_min - self.u_op) / self.Tu, N)]
        hi = [np.tile((c.u_max - self.u_op) / self.Tu, N)]
        self.rate_rows = None
        if c.rate_max is not None:  # 2. rate limits, the first relative to u_prev
            D = sp.eye(N * m) - sp.eye(N * m, k=-m)
            self.rate_rows = (sum(r.shape[0] for r in rows), N * m)
            rows.append(sp.hstack([D, sp.csc_matrix((N * m, ns))]))
            dmax = np.tile(c.rate_max * Ts / self.Tu, N)
            lo.append(-dmax)
            hi.append(dmax.copy())
        self.z_rows = None
        if nz:  # 3. output constraints, relative to the free response Phi x_0
            Cblk = sp.block_diag([c.Cz / self.Tz[:, None]] * N).toarray()
            CG = sp.csc_matrix(Cblk @ Gx)
            self.CPhi = Cblk @ Px
            self.z_rows = (sum(r.shape[0] for r in rows), nz * N)
            zmin, zmax = np.tile(c.z_min / self.Tz, N), np.tile(c.z_max / self.Tz, N)
            if ns:
                E, inf = sp.eye(ns), np.full(ns, np.inf)
                rows += [sp.hstack([CG, -E]), sp.hstack([CG, E]),  # z - e <= zmax, z + e >= zmin
                         sp.hstack([sp.csc_matrix((ns, N * m)), E])]  # e >= 0
                lo += [-inf, zmin, np.zeros(ns)]
                hi += [zmax, inf, inf.copy()]
            else:
                rows.append(CG)
                lo.append(zmin)
                hi.append(zmax)
        self.Aq = sp.vstack(rows, format="csc")
        self.Aqd = self.Aq.toarray()
        self.lo, self.hi = np.concatenate(lo), np.concatenate(hi)

    def bounds(self, x: np.ndarray, u_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The constraint bounds ``lo, hi`` of one sample.

        Parameters
        ----------
        x : numpy.ndarray, shape (n,)
            Initial state (deviations).
        u_prev : numpy.ndarray, shape (m,)
            Command applied over the previous sample (totals), for the rate limits.

        Returns
        -------
        lo, hi : numpy.ndarray
        """
        lo, hi = self.lo.copy(), self.hi.copy()
        m = self.m
        if self.rate_rows is not None:
            r0 = self.rate_rows[0]
            shift = (u_prev - self.u_op) / self.Tu
            lo[r0:r0 + m] += shift
            hi[r0:r0 + m] += shift
        if self.z_rows is not None:
            z0 = self.CPhi @ x
            r0, nzN = self.z_rows
            if self.ns:
                hi[r0:r0 + nzN] -= z0
                lo[r0 + nzN:r0 + 2 * nzN] -= z0
            else:
                lo[r0:r0 + nzN] -= z0
                hi[r0:r0 + nzN] -= z0
        return lo, hi

    def linear_term(self, x: np.ndarray) -> np.ndarray:
        """The QP's linear term ``Fq x + q_lin`` of one sample.

        Parameters
        ----------
        x : numpy.ndarray, shape (n,)
            Initial state (deviations).

        Returns
        -------
        numpy.ndarray, shape (nv,)
        """
        return self.Fq @ x + self.q_lin

    def unconstrained_gain(self) -> np.ndarray:
        """Gain ``K_N`` of the unconstrained first move ``du_0 = -K_N x`` (SI).

        Returns
        -------
        numpy.ndarray, shape (m, n)
        """
        G = np.linalg.solve(self.H, self.F)[:self.m]
        return G * self.Tu[:, None]

    def moves(self, v: np.ndarray) -> np.ndarray:
        """The planned command deviations ``du`` (SI) of a solution, shape (N, m).

        Parameters
        ----------
        v : numpy.ndarray, shape (nv,)
            A solution.

        Returns
        -------
        numpy.ndarray
        """
        N, m = self.N, self.m
        return v[:N * m].reshape(N, m) * self.Tu[None, :]

    def slack(self, v: np.ndarray) -> np.ndarray:
        """The soft-constraint slack (units of ``z``) of a solution, shape (N, nz).

        Zeros without soft constraints.

        Parameters
        ----------
        v : numpy.ndarray, shape (nv,)
            A solution.

        Returns
        -------
        numpy.ndarray
        """
        N, m = self.N, self.m
        return (v[N * m:].reshape(N, -1) * self.Tz[None, :] if self.ns
                else np.zeros((N, self.Tz.size)))

    def predicted(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The predicted states (deviations) of a solution, shape (N + 1, n).

        Parameters
        ----------
        x : numpy.ndarray, shape (n,)
            Initial state.
        v : numpy.ndarray, shape (nv,)
            A solution.

        Returns
        -------
        numpy.ndarray
        """
        N, m = self.N, self.m
        return (self.Phi @ x + self.Gam @ v[:N * m]).reshape(N + 1, -1)
