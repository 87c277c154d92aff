"""The crane in dependent coordinates: three free planar bodies and five constraints.

Coordinates ``q = (x1, y1, th1, x2, y2, th2, x3, y3, th3)`` are the poses of the
centres of mass of the vessel, the arm and the rod (section 1.2 of the report). The
five holonomic constraints are, in this order,

====  ============================================  ==============================
h     expression                                    meaning
====  ============================================  ==============================
h1    ``x1``                                        the boat does not drift
h2    ``(r_A(body 1) - r_A2(body 2))_x``            revolute joint A, x
h3    ``(r_A(body 1) - r_A2(body 2))_y``            revolute joint A, y
h4    ``th3 - th2``                                 prismatic joint, no rotation
h5    ``n(th2) . (r_CM3 - r_CM2)``                  prismatic joint, on the axis
====  ============================================  ==============================

with ``e(th) = (cos th, sin th)`` and ``n(th) = (-sin th, cos th)``. The points A, A2,
H1, H2, B and P and their body-frame offsets come from
:func:`crane_lti.geometry.body_offsets`; nothing here repeats a point's formula.

The equations of motion are (1.85) of the report,
``M(q) qdd + H(q, qd) = S(q) tau + W(q) lambda`` with ``W^T = dh/dq``, so
``W lambda`` is the generalized constraint force. The multipliers therefore mean
(ERRATA item 2):

==============  =====  =========================================================
name            unit   physical meaning
==============  =====  =========================================================
``lambda_x1``   N      horizontal force on the boat that keeps x1 = 0
``lambda_Ax``   N      x-force on the boat at A from the arm (the arm gets minus)
``lambda_Ay``   N      y-force on the boat at A from the arm (the arm gets minus)
``lambda_th``   N m    torque on the rod from the arm in the prismatic guide
``lambda_n``    N      force on the rod from the arm along n(th2), normal to the
                       sliding axis (the arm gets minus)
==============  =====  =========================================================

The forces are those of sections 1.4-1.5: gravity on every mass (the load mL is a
point mass at P on the rod, which gives the coupling terms (1.26)-(1.27) of M), the
buoyancy springs and dampers at H1 and H2, the cable k1 between B and CM2, the
telescope spring ``V = k2 (s(q) - l2 - l4)^2 / 2`` with
``s(q) = e(th2) . (r_CM3 - r_CM2)``, the telescope damper and actuator acting as a
force pair along ``e(th2)`` between CM2 and CM3 (rate ``sdot = e(th2) . (v_CM3 - v_CM2)``
as in (1.83)), the rotational damper dt and the motor torque M between boat and arm.

All per-state kernels are compiled with numba (``cache=True``); the integrator of
:mod:`crane_lti.simulate` calls them directly. :class:`DependentModel` is the Python
face: batches, names, consistent initial conditions, maps to and from
``(y1, th1, th2, s)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import COORDS, INPUTS, Kinematics, body_offsets
from .params import CraneParams
from .validation import as_array

__all__ = [
    "DEPENDENT_COORDS",
    "CONSTRAINTS",
    "MULTIPLIERS",
    "MULTIPLIER_UNITS",
    "MULTIPLIER_MEANINGS",
    "DependentModel",
]

#: Dependent coordinates, in order.
DEPENDENT_COORDS: tuple[str, ...] = ("x1", "y1", "th1", "x2", "y2", "th2", "x3", "y3", "th3")
#: Constraint names, in order.
CONSTRAINTS: tuple[str, ...] = ("h1", "h2", "h3", "h4", "h5")
#: Multiplier names, in the order of the constraints.
MULTIPLIERS: tuple[str, ...] = ("lambda_x1", "lambda_Ax", "lambda_Ay", "lambda_th", "lambda_n")
#: Multiplier units.
MULTIPLIER_UNITS: tuple[str, ...] = ("N", "N", "N", "N m", "N")
#: One-line physical meaning of each multiplier (sign convention of (1.85)).
MULTIPLIER_MEANINGS: tuple[str, ...] = (
    "horizontal force on the boat keeping x1 = 0",
    "x-force on the boat at joint A from the arm",
    "y-force on the boat at joint A from the arm",
    "torque on the rod from the arm (prismatic guide, h4)",
    "force on the rod from the arm normal to the sliding axis (h5)",
)

# ---------------------------------------------------------------------------------
# Parameter vector of the compiled kernels
# ---------------------------------------------------------------------------------
_NP = 24
(
    _M1, _J1, _M2, _J2, _M3, _J3, _ML, _G, _KW, _DW, _K1, _DT, _K2, _D, _SREST,
    _H1X, _H1Y, _H2X, _H2Y, _AX, _AY, _BX, _BY, _A2X,
) = range(_NP)
# A2y, Px, Py do not fit in the first block; append them
_A2Y, _PX, _PY = _NP, _NP + 1, _NP + 2
_NPARAM = _NP + 3


def kernel_parameters(params: CraneParams) -> np.ndarray:
    """The flat parameter vector used by the compiled kernels.

    Parameters
    ----------
    params : CraneParams
        Crane parameters.

    Returns
    -------
    numpy.ndarray, shape (27,)
        Masses, inertias, stiffnesses, dampers, the telescope spring's rest extension
        ``l2 + l4``, and the body-frame offsets of H1, H2, A, B (body 1), A2 (body 2)
        and P (body 3) taken from :func:`crane_lti.geometry.body_offsets`.
    """
    off = body_offsets(params)
    expect = {"H1": 1, "H2": 1, "A": 1, "B": 1, "A2": 2, "P": 3, "CM1": 1, "CM2": 2, "CM3": 3}
    for name, body in expect.items():
        if off[name][0] != body:
            raise ValueError(f"point {name} must be on body {body}, geometry says {off[name][0]}")
    for name in ("CM1", "CM2", "CM3"):
        if off[name][1] != (0.0, 0.0):
            raise ValueError(f"{name} must be the origin of its body frame")
    p = params
    v = np.zeros(_NPARAM)
    v[[_M1, _J1, _M2, _J2, _M3, _J3, _ML, _G]] = [p.m1, p.J1, p.m2, p.J2, p.m3, p.J3, p.mL, p.g]
    v[[_KW, _DW, _K1, _DT, _K2, _D]] = [p.kw, p.dw, p.k1, p.dt, p.k2, p.d]
    v[_SREST] = p.l2 + p.l4
    v[[_H1X, _H1Y]] = off["H1"][1]
    v[[_H2X, _H2Y]] = off["H2"][1]
    v[[_AX, _AY]] = off["A"][1]
    v[[_BX, _BY]] = off["B"][1]
    v[[_A2X, _A2Y]] = off["A2"][1]
    v[[_PX, _PY]] = off["P"][1]
    return v


# ---------------------------------------------------------------------------------
# Compiled kernels (one state at a time)
# ---------------------------------------------------------------------------------
@njit(cache=True)
def _arm(q, body, cx, cy):
    """Rotated offset R(th_body) c of a body-fixed point -> (rx, ry)."""
    th = q[3 * body + 2]
    c = np.cos(th)
    s = np.sin(th)
    return c * cx - s * cy, s * cx + c * cy


@njit(cache=True)
def _add_force(Q, body, rx, ry, fx, fy):
    """Add the generalized force of (fx, fy) at a point with arm (rx, ry) on a body."""
    Q[3 * body] += fx
    Q[3 * body + 1] += fy
    Q[3 * body + 2] += -ry * fx + rx * fy


@njit(cache=True)
def _constraints(q, P, h):
    """h(q), shape (5,)."""
    ax, ay = _arm(q, 0, P[_AX], P[_AY])
    bx, by = _arm(q, 1, P[_A2X], P[_A2Y])
    h[0] = q[0]
    h[1] = q[0] + ax - q[3] - bx
    h[2] = q[1] + ay - q[4] - by
    h[3] = q[8] - q[5]
    c2 = np.cos(q[5])
    s2 = np.sin(q[5])
    h[4] = -s2 * (q[6] - q[3]) + c2 * (q[7] - q[4])


@njit(cache=True)
def _jacobian(q, P, Wt):
    """W^T = dh/dq, shape (5, 9)."""
    Wt[:, :] = 0.0
    ax, ay = _arm(q, 0, P[_AX], P[_AY])
    bx, by = _arm(q, 1, P[_A2X], P[_A2Y])
    Wt[0, 0] = 1.0
    # revolute joint: point A on body 1 minus point A2 on body 2
    Wt[1, 0] = 1.0
    Wt[1, 2] = -ay
    Wt[1, 3] = -1.0
    Wt[1, 5] = by
    Wt[2, 1] = 1.0
    Wt[2, 2] = ax
    Wt[2, 4] = -1.0
    Wt[2, 5] = -bx
    Wt[3, 8] = 1.0
    Wt[3, 5] = -1.0
    c2 = np.cos(q[5])
    s2 = np.sin(q[5])
    dx = q[6] - q[3]
    dy = q[7] - q[4]
    Wt[4, 3] = s2
    Wt[4, 4] = -c2
    Wt[4, 5] = -c2 * dx - s2 * dy
    Wt[4, 6] = -s2
    Wt[4, 7] = c2


@njit(cache=True)
def _convective(q, qd, P, w):
    """w_bar = (d W^T / dt) qd, exact, shape (5,)."""
    ax, ay = _arm(q, 0, P[_AX], P[_AY])
    bx, by = _arm(q, 1, P[_A2X], P[_A2Y])
    w1 = qd[2]
    w2 = qd[5]
    w[0] = 0.0
    w[1] = -ax * w1 * w1 + bx * w2 * w2
    w[2] = -ay * w1 * w1 + by * w2 * w2
    w[3] = 0.0
    c2 = np.cos(q[5])
    s2 = np.sin(q[5])
    dx = q[6] - q[3]
    dy = q[7] - q[4]
    dvx = qd[6] - qd[3]
    dvy = qd[7] - qd[4]
    w[4] = -2.0 * w2 * (c2 * dvx + s2 * dvy) - w2 * w2 * (-s2 * dx + c2 * dy)


@njit(cache=True)
def _mass_matrix(q, P, M):
    """M(q), shape (9, 9): bodies plus the point load at P, (1.22)-(1.27)."""
    M[:, :] = 0.0
    M[0, 0] = P[_M1]
    M[1, 1] = P[_M1]
    M[2, 2] = P[_J1]
    M[3, 3] = P[_M2]
    M[4, 4] = P[_M2]
    M[5, 5] = P[_J2]
    mL = P[_ML]
    rx, ry = _arm(q, 2, P[_PX], P[_PY])
    M[6, 6] = P[_M3] + mL
    M[7, 7] = P[_M3] + mL
    M[8, 8] = P[_J3] + mL * (rx * rx + ry * ry)
    M[6, 8] = -mL * ry
    M[8, 6] = -mL * ry
    M[7, 8] = mL * rx
    M[8, 7] = mL * rx


@njit(cache=True)
def _input_matrix(q, P, S):
    """S(q), shape (9, 4), columns (Fw1, Fw2, M, F), (1.88)-(1.91)."""
    S[:, :] = 0.0
    r1x, r1y = _arm(q, 0, P[_H1X], P[_H1Y])
    r2x, r2y = _arm(q, 0, P[_H2X], P[_H2Y])
    # unit vertical forces at H1 and H2
    S[1, 0] = 1.0
    S[2, 0] = r1x
    S[1, 1] = 1.0
    S[2, 1] = r2x
    # motor torque on the arm, reaction on the boat
    S[2, 2] = -1.0
    S[5, 2] = 1.0
    # telescope force pair along e(th2): on the rod +, on the arm -
    c2 = np.cos(q[5])
    s2 = np.sin(q[5])
    S[3, 3] = -c2
    S[4, 3] = -s2
    S[6, 3] = c2
    S[7, 3] = s2


@njit(cache=True)
def _forces(q, qd, P, H, parts):
    """H(q, qd) (left-hand side), and its parts (4, 9): inertial, gravity, springs, dampers.

    Each part is minus the generalized force of its elements.
    """
    parts[:, :] = 0.0
    g = P[_G]
    mL = P[_ML]
    # --- inertial: only the load at P has a convective acceleration (CMs are origins)
    rx, ry = _arm(q, 2, P[_PX], P[_PY])
    w3 = qd[8]
    # H_inertial = mL J_P^T (dJ_P/dt qd) = generalized force of mL * (-R c w^2)
    Qi = parts[0]
    _add_force(Qi, 2, rx, ry, -mL * rx * w3 * w3, -mL * ry * w3 * w3)
    # --- gravity: -m g e_y on every mass
    Qg = parts[1]
    Qg[1] += P[_M1] * g
    Qg[4] += P[_M2] * g
    Qg[7] += P[_M3] * g
    _add_force(Qg, 2, rx, ry, 0.0, mL * g)
    # --- springs (H part = dV/dq)
    Qs = parts[2]
    for hx, hy in ((P[_H1X], P[_H1Y]), (P[_H2X], P[_H2Y])):
        ax, ay = _arm(q, 0, hx, hy)
        yh = q[1] + ay
        _add_force(Qs, 0, ax, ay, 0.0, P[_KW] * yh)
    bx, by = _arm(q, 0, P[_BX], P[_BY])
    cx = q[3] - (q[0] + bx)
    cy = q[4] - (q[1] + by)
    k1 = P[_K1]
    _add_force(Qs, 1, 0.0, 0.0, k1 * cx, k1 * cy)  # dV/d r_CM2
    _add_force(Qs, 0, bx, by, -k1 * cx, -k1 * cy)  # dV/d r_B
    c2 = np.cos(q[5])
    s2 = np.sin(q[5])
    dx = q[6] - q[3]
    dy = q[7] - q[4]
    s = c2 * dx + s2 * dy
    fk = P[_K2] * (s - P[_SREST])
    # ds/dq: -e2 on CM2, +e2 on CM3, n2 . (r3 - r2) on th2
    Qs[3] -= fk * c2
    Qs[4] -= fk * s2
    Qs[6] += fk * c2
    Qs[7] += fk * s2
    Qs[5] += fk * (-s2 * dx + c2 * dy)
    # --- dampers (H part = -Q_diss)
    Qd = parts[3]
    for hx, hy in ((P[_H1X], P[_H1Y]), (P[_H2X], P[_H2Y])):
        ax, ay = _arm(q, 0, hx, hy)
        ydh = qd[1] + ax * qd[2]
        _add_force(Qd, 0, ax, ay, 0.0, P[_DW] * ydh)
    rel = qd[5] - qd[2]
    Qd[5] += P[_DT] * rel
    Qd[2] -= P[_DT] * rel
    sdot = c2 * (qd[6] - qd[3]) + s2 * (qd[7] - qd[4])
    fd = P[_D] * sdot
    Qd[3] -= fd * c2
    Qd[4] -= fd * s2
    Qd[6] += fd * c2
    Qd[7] += fd * s2
    for i in range(9):
        H[i] = parts[0, i] + parts[1, i] + parts[2, i] + parts[3, i]


@njit(cache=True)
def _kkt(q, qd, u, P, alpha, beta, A, b):
    """Assemble the 14 x 14 system (1.104) and its right-hand side."""
    M = np.empty((9, 9))
    Wt = np.empty((5, 9))
    S = np.empty((9, 4))
    H = np.empty(9)
    parts = np.empty((4, 9))
    h = np.empty(5)
    w = np.empty(5)
    _mass_matrix(q, P, M)
    _jacobian(q, P, Wt)
    _input_matrix(q, P, S)
    _forces(q, qd, P, H, parts)
    _constraints(q, P, h)
    _convective(q, qd, P, w)
    # [M, -W; W^T, 0] [qdd; lambda] = [S u - H; -w_stab]: the sign of (1.85),
    # M qdd + H = S u + W lambda (the block matrix printed in (1.104) has +W, which
    # would flip the sign of lambda)
    A[:, :] = 0.0
    A[:9, :9] = M
    for i in range(5):
        for j in range(9):
            A[9 + i, j] = Wt[i, j]
            A[j, 9 + i] = -Wt[i, j]
    for i in range(9):
        acc = -H[i]
        for j in range(4):
            acc += S[i, j] * u[j]
        b[i] = acc
    for i in range(5):
        hd = 0.0
        for j in range(9):
            hd += Wt[i, j] * qd[j]
        b[9 + i] = -(w[i] + 2.0 * alpha * beta * hd + alpha * alpha * h[i])


@njit(cache=True)
def _solve_state(q, qd, u, P, alpha, beta, qdd, lam):
    """Accelerations and multipliers of one state; returns False if singular."""
    A = np.empty((14, 14))
    b = np.empty(14)
    _kkt(q, qd, u, P, alpha, beta, A, b)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        return False
    x = np.linalg.solve(A, b)
    for i in range(9):
        qdd[i] = x[i]
    for i in range(5):
        lam[i] = x[9 + i]
    return np.all(np.isfinite(x))


@njit(cache=True)
def _rhs(y, u, P, alpha, beta, dy):
    """State derivative of y = (q, qd), shape (18,)."""
    qdd = np.empty(9)
    lam = np.empty(5)
    ok = _solve_state(y[:9], y[9:], u, P, alpha, beta, qdd, lam)
    dy[:9] = y[9:]
    dy[9:] = qdd
    return ok


@njit(cache=True)
def _project(y, P, tol, max_iter):
    """Project y = (q, qd) onto h = 0 and W^T qd = 0, mass-weighted, in place.

    Positions by Newton steps ``dq = -M^-1 W (W^T M^-1 W)^-1 h`` until |h| < tol,
    then the velocities by ``qd <- qd - M^-1 W (W^T M^-1 W)^-1 W^T qd``. Returns the
    number of position iterations, or -1 if it did not converge.
    """
    q = y[:9]
    qd = y[9:]
    M = np.empty((9, 9))
    Wt = np.empty((5, 9))
    h = np.empty(5)
    A = np.zeros((14, 14))
    b = np.zeros(14)
    it = 0
    while True:
        _constraints(q, P, h)
        if np.max(np.abs(h)) <= tol:
            break
        if it >= max_iter:
            return -1
        _mass_matrix(q, P, M)
        _jacobian(q, P, Wt)
        A[:, :] = 0.0
        A[:9, :9] = M
        A[9:, :9] = Wt
        A[:9, 9:] = Wt.T
        b[:9] = 0.0
        b[9:] = -h
        x = np.linalg.solve(A, b)
        for i in range(9):
            q[i] += x[i]
        it += 1
    _mass_matrix(q, P, M)
    _jacobian(q, P, Wt)
    A[:, :] = 0.0
    A[:9, :9] = M
    A[9:, :9] = Wt
    A[:9, 9:] = Wt.T
    b[:9] = M @ qd
    b[9:] = 0.0
    x = np.linalg.solve(A, b)
    for i in range(9):
        qd[i] = x[i]
    return it


@njit(cache=True)
def _batch_eval(Q, QD, U, P, alpha, beta):
    """qdd, lambda, h, hdot for a batch (n, 9), (n, 9), (n, 4)."""
    n = Q.shape[0]
    QDD = np.empty((n, 9))
    LAM = np.empty((n, 5))
    Hc = np.empty((n, 5))
    HD = np.empty((n, 5))
    Wt = np.empty((5, 9))
    for k in range(n):
        _solve_state(Q[k], QD[k], U[k], P, alpha, beta, QDD[k], LAM[k])
        _constraints(Q[k], P, Hc[k])
        _jacobian(Q[k], P, Wt)
        HD[k] = Wt @ QD[k]
    return QDD, LAM, Hc, HD


@njit(cache=True)
def _to_reduced(y, out):
    """(q, qd) dependent (18,) -> reduced state (y1, th1, th2, s, rates) (8,)."""
    c2 = np.cos(y[5])
    s2 = np.sin(y[5])
    dx = y[6] - y[3]
    dy = y[7] - y[4]
    dvx = y[15] - y[12]
    dvy = y[16] - y[13]
    out[0] = y[1]
    out[1] = y[2]
    out[2] = y[5]
    out[3] = c2 * dx + s2 * dy
    out[4] = y[10]
    out[5] = y[11]
    out[6] = y[14]
    out[7] = c2 * dvx + s2 * dvy + y[14] * (-s2 * dx + c2 * dy)


# ---------------------------------------------------------------------------------
# Python face
# ---------------------------------------------------------------------------------
class DependentModel:
    """The crane in the nine dependent coordinates with five constraints.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: :class:`CraneParams` defaults).

    Attributes
    ----------
    coords : tuple of str
        ``("x1", "y1", "th1", "x2", "y2", "th2", "x3", "y3", "th3")``.
    states : tuple of str
        ``coords`` followed by ``x1_dot, ...``.
    inputs : tuple of str
        ``("Fw1", "Fw2", "M", "F")``.
    multipliers, multiplier_units : tuple of str
        Names and units of the five Lagrange multipliers, in the order of ``h``.
    reduced_coords : tuple of str
        ``("y1", "th1", "th2", "s")``.

    Notes
    -----
    Array arguments may carry leading batch axes: ``q`` (..., 9), ``qd`` (..., 9),
    ``x`` (..., 18), ``u`` (..., 4). The compiled kernels evaluate one state at a
    time; these wrappers loop over a batch in Python (about 1 us per state). The
    simulator's integrator calls the kernels from compiled code, without Python.

    Examples
    --------
    >>> dm = DependentModel()
    >>> x = dm.from_reduced([0.0, 0.0, 0.3, 20.0], [0.0, 0.0, 0.1, 0.0])
    >>> float(abs(dm.constraints(x[:9])).max()) < 1e-12
    True
    """

    coords: tuple[str, ...] = DEPENDENT_COORDS
    states: tuple[str, ...] = DEPENDENT_COORDS + tuple(c + "_dot" for c in DEPENDENT_COORDS)
    inputs: tuple[str, ...] = INPUTS
    multipliers: tuple[str, ...] = MULTIPLIERS
    multiplier_units: tuple[str, ...] = MULTIPLIER_UNITS
    reduced_coords: tuple[str, ...] = COORDS
    n = 9

    def __init__(self, params: CraneParams | None = None) -> None:
        if params is None:
            params = CraneParams()
        if not isinstance(params, CraneParams):
            raise TypeError(f"params must be a CraneParams, got {type(params).__name__}")
        self.params = params
        self.kin = Kinematics(params)
        self._P = kernel_parameters(params)

    def __repr__(self) -> str:
        return "DependentModel(coords=(x1, y1, th1, x2, y2, th2, x3, y3, th3), 5 constraints)"

    def replace(self, **changes: float) -> DependentModel:
        """The same model with some parameters changed.

        Parameters
        ----------
        **changes : float
            New values by :class:`CraneParams` field name.
        """
        return DependentModel(self.params.replace(**changes))

    @property
    def kernel_params(self) -> np.ndarray:
        """The flat parameter vector of the compiled kernels (a copy)."""
        return self._P.copy()

    # ------------------------------------------------------------------ helpers
    def _map(self, fn, shape_out, *arrays):
        """Apply a per-state kernel over the leading axes of the arrays."""
        lead = np.broadcast_shapes(*[a.shape[:-1] for a in arrays])
        flat = [
            np.ascontiguousarray(np.broadcast_to(a, lead + a.shape[-1:]).reshape(-1, a.shape[-1]))
            for a in arrays
        ]
        out = np.empty((flat[0].shape[0],) + shape_out)
        for k in range(out.shape[0]):
            fn(*[f[k] for f in flat], self._P, out[k])
        return out.reshape(lead + shape_out)

    def _inputs(self, u, lead) -> np.ndarray:
        if u is None:
            return np.zeros(tuple(lead) + (4,))
        return as_array(u, "u", 4, real=True)

    # ------------------------------------------------------------------ terms
    def constraints(self, q) -> np.ndarray:
        """Constraint values h(q), shape (..., 5), in m, m, m, rad, m.

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(_constraints, (5,), as_array(q, "q", 9, real=True))

    def constraint_jacobian(self, q) -> np.ndarray:
        """``W^T(q) = dh/dq``, shape (..., 5, 9).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(_jacobian, (5, 9), as_array(q, "q", 9, real=True))

    def convective(self, q, qd) -> np.ndarray:
        """``w_bar = (dW^T/dt) qd`` (exact), shape (..., 5): ``hdd = W^T qdd + w_bar``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Dependent coordinates and rates.
        """
        q = as_array(q, "q", 9, real=True)
        return self._map(_convective, (5,), q, as_array(qd, "qd", 9, real=True))

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix M(q), shape (..., 9, 9), of (1.22)-(1.27) with the load at P.

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(_mass_matrix, (9, 9), as_array(q, "q", 9, real=True))

    def input_matrix(self, q) -> np.ndarray:
        """Input matrix S(q), shape (..., 9, 4), columns (Fw1, Fw2, M, F).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        return self._map(_input_matrix, (9, 4), as_array(q, "q", 9, real=True))

    def forces(self, q, qd) -> dict[str, np.ndarray]:
        """The terms of H(q, qd) by origin, each (..., 9), left-hand side.

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Coordinates and rates.

        Returns
        -------
        dict
            ``{"inertial", "gravity", "springs", "dampers"}``; their sum is :meth:`H`.
        """
        q = as_array(q, "q", 9, real=True)
        qd = as_array(qd, "qd", 9, real=True)

        def both(qk, qdk, P, out):
            H = np.empty(9)
            _forces(qk, qdk, P, H, out)

        parts = self._map(both, (4, 9), q, qd)
        names = ("inertial", "gravity", "springs", "dampers")
        return {k: parts[..., i, :] for i, k in enumerate(names)}

    def H(self, q, qd) -> np.ndarray:
        """``H(q, qd)``: inertial + gravity + springs - dissipative forces, (..., 9).

        Parameters
        ----------
        q, qd : array_like, shape (..., 9)
            Dependent coordinates and rates.
        """
        return sum(self.forces(q, qd).values())

    def solve(self, x, u=None, alpha: float = 0.0, beta: float = 0.0):
        """Accelerations and multipliers from the 14 x 14 system (1.104).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        u : array_like, shape (..., 4), optional
            Inputs (Fw1, Fw2, M, F); zero if omitted.
        alpha, beta : float, optional
            Baumgarte parameters (0: the plain acceleration-level constraint).

        Returns
        -------
        qdd : numpy.ndarray, shape (..., 9)
        lam : numpy.ndarray, shape (..., 5)
            Multipliers named by :attr:`multipliers`.
        """
        x = as_array(x, "x", 18, real=True)
        u = self._inputs(u, x.shape[:-1])
        alpha, beta = _check_baumgarte(alpha, beta)
        lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        X = np.ascontiguousarray(np.broadcast_to(x, lead + (18,)).reshape(-1, 18))
        U = np.ascontiguousarray(np.broadcast_to(u, lead + (4,)).reshape(-1, 4))
        qdd, lam, _, _ = _batch_eval(
            np.ascontiguousarray(X[:, :9]), np.ascontiguousarray(X[:, 9:]), U, self._P, alpha, beta
        )
        return qdd.reshape(lead + (9,)), lam.reshape(lead + (5,))

    def state_derivative(self, x, u=None, alpha: float = 10.0, beta: float = 1.0) -> np.ndarray:
        """``xdot = (qd, qdd)`` with Baumgarte stabilization, shape (..., 18).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States.
        u : array_like, shape (..., 4), optional
            Inputs; zero if omitted.
        alpha, beta : float, optional
            Baumgarte parameters (defaults 10 and 1).

        Returns
        -------
        numpy.ndarray
        """
        x = as_array(x, "x", 18, real=True)
        qdd, _ = self.solve(x, u, alpha, beta)
        return np.concatenate([np.broadcast_to(x[..., 9:], qdd.shape), qdd], axis=-1)

    def kinetic_energy(self, x) -> np.ndarray:
        """``T = qd^T M qd / 2`` [J], shape (...).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        M = self.mass_matrix(x[..., :9])
        qd = x[..., 9:]
        return 0.5 * np.einsum("...a,...ab,...b->...", qd, M, qd)

    def potential_energy(self, q) -> np.ndarray:
        """Gravity and spring energy [J], shape (...) (sea level, zero-length springs).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        P = self._P
        th1, th3 = q[..., 2], q[..., 8]
        c1, s1 = np.cos(th1), np.sin(th1)

        def on_boat(c):
            return c1 * c[0] - s1 * c[1], s1 * c[0] + c1 * c[1]

        p = self.params
        off = body_offsets(p)
        V = p.g * (p.m1 * q[..., 1] + p.m2 * q[..., 4] + p.m3 * q[..., 7])
        px, py = off["P"][1]
        V = V + p.g * p.mL * (q[..., 7] + np.sin(th3) * px + np.cos(th3) * py)
        for name in ("H1", "H2"):
            _, ay = on_boat(off[name][1])
            V = V + 0.5 * p.kw * (q[..., 1] + ay) ** 2
        bx, by = on_boat(off["B"][1])
        V = V + 0.5 * p.k1 * ((q[..., 3] - q[..., 0] - bx) ** 2 + (q[..., 4] - q[..., 1] - by) ** 2)
        s = self.extension(q)
        V = V + 0.5 * p.k2 * (s - P[_SREST]) ** 2
        return V

    def energy(self, x) -> np.ndarray:
        """Total mechanical energy ``T + V`` [J], shape (...).

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        return self.kinetic_energy(x) + self.potential_energy(x[..., :9])

    # ------------------------------------------------------------------ maps
    @staticmethod
    def extension(q) -> np.ndarray:
        """Telescope extension ``s = (r_CM3 - r_CM2) . e(th2)`` [m], shape (...).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        th2 = q[..., 5]
        return np.cos(th2) * (q[..., 6] - q[..., 3]) + np.sin(th2) * (q[..., 7] - q[..., 4])

    def to_reduced(self, x) -> np.ndarray:
        """Dependent state (..., 18) -> reduced state ``(y1, th1, th2, s, rates)`` (..., 8).

        ``s = (r_CM3 - r_CM2) . e(th2)`` and ``sdot`` its exact time derivative.

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd).
        """
        x = as_array(x, "x", 18, real=True)
        return self._map(lambda y, P, out: _to_reduced(y, out), (8,), x)

    def from_reduced(self, q, qd=None) -> np.ndarray:
        """Consistent dependent state from reduced coordinates and rates.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            ``(y1, th1, th2, s)``.
        qd : array_like, shape (..., 4), optional
            Their rates (zero if omitted).

        Returns
        -------
        numpy.ndarray, shape (..., 18)
            ``(q, qd)`` in dependent coordinates, with ``h = 0`` and ``W^T qd = 0``
            to rounding.
        """
        q = as_array(q, "q", 4, real=True)
        qd = np.zeros_like(q) if qd is None else as_array(qd, "qd", 4, real=True)
        q, qd = np.broadcast_arrays(q, qd)
        poses = self.kin.body_poses(q)
        J = self.kin.jacobians(q, ["CM1", "CM2", "CM3"])  # (..., 3, 2, 4)
        vel = np.einsum("...pij,...j->...pi", J, qd)
        rates = np.stack([qd[..., 1], qd[..., 2], qd[..., 2]], axis=-1)
        v = np.concatenate([vel, rates[..., None]], axis=-1).reshape(q.shape[:-1] + (9,))
        return np.concatenate([poses, v], axis=-1)

    def project(self, x, tol: float = 1e-13, max_iter: int = 20) -> np.ndarray:
        """Project states onto the constraint manifold (positions, then velocities).

        Mass-weighted (the kinetic-energy metric): the nearest consistent state.

        Parameters
        ----------
        x : array_like, shape (..., 18)
            States (q, qd), possibly inconsistent.
        tol : float, optional
            Position tolerance ``max |h| <= tol``.
        max_iter : int, optional
            Newton iterations allowed.

        Returns
        -------
        numpy.ndarray, shape (..., 18)

        Raises
        ------
        crane_lti.errors.ConvergenceError
            If Newton's method does not reach ``tol`` in ``max_iter`` iterations.
        """
        from .errors import ConvergenceError

        x = as_array(x, "x", 18, real=True)
        out = np.array(x, dtype=float, copy=True)
        flat = out.reshape(-1, 18)
        for k in range(flat.shape[0]):
            y = np.ascontiguousarray(flat[k])
            if _project(y, self._P, float(tol), int(max_iter)) < 0:
                raise ConvergenceError(
                    f"projection onto h(q) = 0 did not reach |h| <= {tol} in {max_iter} "
                    f"iterations (state {k}); is x near the constraint manifold?"
                )
            flat[k] = y
        return out

    def reduced_jacobian(self, q) -> np.ndarray:
        """Jacobian of ``(y1, th1, th2, s)`` with respect to q, shape (..., 4, 9).

        Parameters
        ----------
        q : array_like, shape (..., 9)
            Dependent coordinates.
        """
        q = as_array(q, "q", 9, real=True)
        th2 = q[..., 5]
        c2, s2 = np.cos(th2), np.sin(th2)
        dx = q[..., 6] - q[..., 3]
        dy = q[..., 7] - q[..., 4]
        R = np.zeros(q.shape[:-1] + (4, 9))
        R[..., 0, 1] = 1.0
        R[..., 1, 2] = 1.0
        R[..., 2, 5] = 1.0
        R[..., 3, 3] = -c2
        R[..., 3, 4] = -s2
        R[..., 3, 6] = c2
        R[..., 3, 7] = s2
        R[..., 3, 5] = -s2 * dx + c2 * dy
        return R


def _check_baumgarte(alpha, beta) -> tuple[float, float]:
    for name, v in (("alpha", alpha), ("beta", beta)):
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a real number >= 0, got {v!r}") from None
        if not np.isfinite(fv) or fv < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    return float(alpha), float(beta)
