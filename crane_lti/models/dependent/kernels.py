"""The compiled kernels of the dependent model: one state at a time, numba.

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
:func:`crane_lti.models.geometry.body_offsets` (read into the parameter vector by
:func:`kernel_parameters`); nothing here repeats a point's formula.

The equations of motion are (1.85) of the report,
``M(q) qdd + H(q, qd) = S(q) tau + W(q) lambda`` with ``W^T = dh/dq``, so
``W lambda`` is the generalized constraint force (the multipliers' meaning is in
:mod:`crane_lti.models.dependent.model`).

The forces are those of sections 1.4-1.5: gravity on every mass (the load mL is a
point mass at P on the rod, which gives the coupling terms (1.26)-(1.27) of M), the
buoyancy springs and dampers at H1 and H2, the cable k1 between B and CM2, the
telescope spring ``V = k2 (s(q) - l2 - l4)^2 / 2`` with
``s(q) = e(th2) . (r_CM3 - r_CM2)``, the telescope damper and actuator acting as a
force pair along ``e(th2)`` between CM2 and CM3 (rate ``sdot = e(th2) . (v_CM3 - v_CM2)``
as in (1.83)), the rotational damper dt and the motor torque M between boat and arm.

All kernels are compiled with numba (``cache=True``); the integrator of
:mod:`crane_lti.simulation` calls them directly (:func:`state_rhs` is the
compiled right-hand-side interface). :func:`reduced_accelerations` reads the
same equations in reduced coordinates: the accelerations of ``(y1, th1, th2, s)``
of the reduced model, compiled (the fast path of
:class:`crane_lti.controllers.exact.DynamicsCorrection`). The terms' kernels
(``*_kernel``) write into arrays given by the caller: the batched Python face,
:class:`crane_lti.models.dependent.DependentModel`, loops over them.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit

from crane_lti.models.geometry import body_offsets
from crane_lti.params import CraneParams

__all__ = [
    "PARAM_LAYOUT",
    "Slot",
    "N_KERNEL_PARAMS",
    "kernel_parameters",
    "slide_kernel",
    "constraints_kernel",
    "jacobian_kernel",
    "convective_kernel",
    "mass_matrix_kernel",
    "input_matrix_kernel",
    "forces_kernel",
    "potential_kernel",
    "reduced_jacobian_kernel",
    "state_rhs",
    "project_kernel",
    "batch_eval",
    "to_reduced_kernel",
    "reduced_accelerations",
]

# ---------------------------------------------------------------------------------
# Parameter vector of the compiled kernels: one table, named slots
# ---------------------------------------------------------------------------------
#: Layout of :func:`kernel_parameters`: ``(slot, CraneParams field or point offset,
#: meaning)`` in order. The compiled kernels read ``P[Slot.NAME]``.
PARAM_LAYOUT: tuple[tuple[str, str, str], ...] = (
    ("M1", "m1", "vessel mass [kg]"),
    ("J1", "J1", "vessel inertia [kg m^2]"),
    ("M2", "m2", "arm mass [kg]"),
    ("J2", "J2", "arm inertia [kg m^2]"),
    ("M3", "m3", "rod mass [kg]"),
    ("J3", "J3", "rod inertia [kg m^2]"),
    ("ML", "mL", "load mass at P [kg]"),
    ("G", "g", "gravity [m/s^2]"),
    ("KW", "kw", "buoyancy stiffness at H1 and H2 [N/m]"),
    ("DW", "dw", "buoyancy damping at H1 and H2 [N s/m]"),
    ("K1", "k1", "cable stiffness B-CM2 [N/m]"),
    ("DT", "dt", "rotational damper boat-arm [N m s]"),
    ("K2", "k2", "telescope spring [N/m]"),
    ("D", "d", "telescope damper [N s/m]"),
    ("SREST", "l2 + l4", "telescope spring rest extension [m]"),
    ("H1X", "H1", "offset of H1 on body 1, x [m]"),
    ("H1Y", "H1", "offset of H1 on body 1, y [m]"),
    ("H2X", "H2", "offset of H2 on body 1, x [m]"),
    ("H2Y", "H2", "offset of H2 on body 1, y [m]"),
    ("AX", "A", "offset of A on body 1, x [m]"),
    ("AY", "A", "offset of A on body 1, y [m]"),
    ("BX", "B", "offset of B on body 1, x [m]"),
    ("BY", "B", "offset of B on body 1, y [m]"),
    ("A2X", "A2", "offset of A on body 2, x [m]"),
    ("A2Y", "A2", "offset of A on body 2, y [m]"),
    ("PX", "P", "offset of P on body 3, x [m]"),
    ("PY", "P", "offset of P on body 3, y [m]"),
)
#: Named slots of the kernel parameter vector, generated from :data:`PARAM_LAYOUT`.
Slot = IntEnum("Slot", [(row[0], i) for i, row in enumerate(PARAM_LAYOUT)])
_S = Slot
#: Length of the kernel parameter vector.
N_KERNEL_PARAMS = len(PARAM_LAYOUT)
_POINT_BODY = {"H1": 1, "H2": 1, "A": 1, "B": 1, "A2": 2, "P": 3}


def kernel_parameters(params: CraneParams) -> np.ndarray:
    """The flat parameter vector used by the compiled kernels.

    Parameters
    ----------
    params : CraneParams
        Crane parameters.

    Returns
    -------
    numpy.ndarray, shape (N_KERNEL_PARAMS,)
        In the order of :data:`PARAM_LAYOUT` (read by :class:`Slot`): masses,
        inertias, stiffnesses, dampers, the telescope spring's rest extension
        ``l2 + l4``, and the body-frame offsets of H1, H2, A, B (body 1), A2 (body 2)
        and P (body 3) taken from :func:`crane_lti.models.geometry.body_offsets`.
    """
    off = body_offsets(params)
    for name, body in {**_POINT_BODY, "CM1": 1, "CM2": 2, "CM3": 3}.items():
        if off[name][0] != body:
            raise ValueError(f"point {name} must be on body {body}, geometry says {off[name][0]}")
    for name in ("CM1", "CM2", "CM3"):
        if off[name][1] != (0.0, 0.0):
            raise ValueError(f"{name} must be the origin of its body frame")
    v = np.zeros(N_KERNEL_PARAMS)
    for i, (slot, source, _) in enumerate(PARAM_LAYOUT):
        if source in _POINT_BODY:
            v[i] = off[source][1]["XY".index(slot[-1])]
        elif source == "l2 + l4":
            v[i] = params.l2 + params.l4
        else:
            v[i] = getattr(params, source)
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
def _rod(q):
    """The sliding axis and the rod's offset: ``(cos th2, sin th2, dx, dy)``, with
    ``(dx, dy) = r_CM3 - r_CM2``."""
    return np.cos(q[5]), np.sin(q[5]), q[6] - q[3], q[7] - q[4]


@njit(cache=True)
def slide_kernel(q):
    """The one formula of the extension: ``s = e(th2) . (r_CM3 - r_CM2)`` and the normal
    offset ``n(th2) . (r_CM3 - r_CM2)`` (= h5 and ``ds/dth2``)."""
    c2, s2, dx, dy = _rod(q)
    return c2 * dx + s2 * dy, -s2 * dx + c2 * dy


@njit(cache=True)
def constraints_kernel(q, P, h):
    """h(q), shape (5,)."""
    ax, ay = _arm(q, 0, P[_S.AX], P[_S.AY])
    bx, by = _arm(q, 1, P[_S.A2X], P[_S.A2Y])
    h[0] = q[0]
    h[1] = q[0] + ax - q[3] - bx
    h[2] = q[1] + ay - q[4] - by
    h[3] = q[8] - q[5]
    h[4] = slide_kernel(q)[1]


@njit(cache=True)
def jacobian_kernel(q, P, Wt):
    """W^T = dh/dq, shape (5, 9)."""
    Wt[:, :] = 0.0
    ax, ay = _arm(q, 0, P[_S.AX], P[_S.AY])
    bx, by = _arm(q, 1, P[_S.A2X], P[_S.A2Y])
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
    c2, s2, _, _ = _rod(q)
    Wt[4, 3] = s2
    Wt[4, 4] = -c2
    Wt[4, 5] = -slide_kernel(q)[0]
    Wt[4, 6] = -s2
    Wt[4, 7] = c2


@njit(cache=True)
def convective_kernel(q, qd, P, w):
    """w_bar = (d W^T / dt) qd, exact, shape (5,)."""
    ax, ay = _arm(q, 0, P[_S.AX], P[_S.AY])
    bx, by = _arm(q, 1, P[_S.A2X], P[_S.A2Y])
    w1 = qd[2]
    w2 = qd[5]
    w[0] = 0.0
    w[1] = -ax * w1 * w1 + bx * w2 * w2
    w[2] = -ay * w1 * w1 + by * w2 * w2
    w[3] = 0.0
    c2, s2, _, _ = _rod(q)
    dvx = qd[6] - qd[3]
    dvy = qd[7] - qd[4]
    w[4] = -2.0 * w2 * (c2 * dvx + s2 * dvy) - w2 * w2 * slide_kernel(q)[1]


@njit(cache=True)
def mass_matrix_kernel(q, P, M):
    """M(q), shape (9, 9): bodies plus the point load at P, (1.22)-(1.27)."""
    M[:, :] = 0.0
    M[0, 0] = P[_S.M1]
    M[1, 1] = P[_S.M1]
    M[2, 2] = P[_S.J1]
    M[3, 3] = P[_S.M2]
    M[4, 4] = P[_S.M2]
    M[5, 5] = P[_S.J2]
    mL = P[_S.ML]
    rx, ry = _arm(q, 2, P[_S.PX], P[_S.PY])
    M[6, 6] = P[_S.M3] + mL
    M[7, 7] = P[_S.M3] + mL
    M[8, 8] = P[_S.J3] + mL * (rx * rx + ry * ry)
    M[6, 8] = -mL * ry
    M[8, 6] = -mL * ry
    M[7, 8] = mL * rx
    M[8, 7] = mL * rx


@njit(cache=True)
def input_matrix_kernel(q, P, S):
    """S(q), shape (9, 4), columns (Fw1, Fw2, M, F), (1.88)-(1.91)."""
    S[:, :] = 0.0
    r1x, r1y = _arm(q, 0, P[_S.H1X], P[_S.H1Y])
    r2x, r2y = _arm(q, 0, P[_S.H2X], P[_S.H2Y])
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
def forces_kernel(q, qd, P, H, parts):
    """H(q, qd) (left-hand side), and its parts (4, 9): inertial, gravity, springs, dampers.

    Each part is minus the generalized force of its elements.
    """
    parts[:, :] = 0.0
    g = P[_S.G]
    mL = P[_S.ML]
    # --- inertial: only the load at P has a convective acceleration (CMs are origins)
    rx, ry = _arm(q, 2, P[_S.PX], P[_S.PY])
    w3 = qd[8]
    # H_inertial = mL J_P^T (dJ_P/dt qd) = generalized force of mL * (-R c w^2)
    Qi = parts[0]
    _add_force(Qi, 2, rx, ry, -mL * rx * w3 * w3, -mL * ry * w3 * w3)
    # --- gravity: -m g e_y on every mass
    Qg = parts[1]
    Qg[1] += P[_S.M1] * g
    Qg[4] += P[_S.M2] * g
    Qg[7] += P[_S.M3] * g
    _add_force(Qg, 2, rx, ry, 0.0, mL * g)
    # --- springs (H part = dV/dq)
    Qs = parts[2]
    for hx, hy in ((P[_S.H1X], P[_S.H1Y]), (P[_S.H2X], P[_S.H2Y])):
        ax, ay = _arm(q, 0, hx, hy)
        yh = q[1] + ay
        _add_force(Qs, 0, ax, ay, 0.0, P[_S.KW] * yh)
    bx, by = _arm(q, 0, P[_S.BX], P[_S.BY])
    cx = q[3] - (q[0] + bx)
    cy = q[4] - (q[1] + by)
    k1 = P[_S.K1]
    _add_force(Qs, 1, 0.0, 0.0, k1 * cx, k1 * cy)  # dV/d r_CM2
    _add_force(Qs, 0, bx, by, -k1 * cx, -k1 * cy)  # dV/d r_B
    c2, s2, _, _ = _rod(q)
    s, nd = slide_kernel(q)
    fk = P[_S.K2] * (s - P[_S.SREST])
    # ds/dq: -e2 on CM2, +e2 on CM3, n2 . (r3 - r2) on th2
    Qs[3] -= fk * c2
    Qs[4] -= fk * s2
    Qs[6] += fk * c2
    Qs[7] += fk * s2
    Qs[5] += fk * nd
    # --- dampers (H part = -Q_diss)
    Qd = parts[3]
    for hx, hy in ((P[_S.H1X], P[_S.H1Y]), (P[_S.H2X], P[_S.H2Y])):
        ax, ay = _arm(q, 0, hx, hy)
        ydh = qd[1] + ax * qd[2]
        _add_force(Qd, 0, ax, ay, 0.0, P[_S.DW] * ydh)
    rel = qd[5] - qd[2]
    Qd[5] += P[_S.DT] * rel
    Qd[2] -= P[_S.DT] * rel
    sdot = c2 * (qd[6] - qd[3]) + s2 * (qd[7] - qd[4])
    fd = P[_S.D] * sdot
    Qd[3] -= fd * c2
    Qd[4] -= fd * s2
    Qd[6] += fd * c2
    Qd[7] += fd * s2
    for i in range(9):
        H[i] = parts[0, i] + parts[1, i] + parts[2, i] + parts[3, i]


@njit(cache=True)
def _assemble(q, qd, P):
    """M, W^T, S, H, h and the convective term w_bar of one state (the kernels' inputs)."""
    M = np.empty((9, 9))
    Wt = np.empty((5, 9))
    S = np.empty((9, 4))
    H = np.empty(9)
    parts = np.empty((4, 9))
    h = np.empty(5)
    w = np.empty(5)
    mass_matrix_kernel(q, P, M)
    jacobian_kernel(q, P, Wt)
    input_matrix_kernel(q, P, S)
    forces_kernel(q, qd, P, H, parts)
    constraints_kernel(q, P, h)
    convective_kernel(q, qd, P, w)
    return M, Wt, S, H, h, w


# The steps of _solve_state, the integrator's hot path: inlined by numba
# (inline="always"), so that the split costs no call.
@njit(cache=True, inline="always")
def _applied_force(H, S, u, f):
    """``f = S u - H`` (9,): the applied generalized force of one state."""
    for i in range(9):
        acc = -H[i]
        for j in range(4):
            acc += S[i, j] * u[j]
        f[i] = acc


@njit(cache=True, inline="always")
def _stabilized(w, hd, h, alpha, beta):
    """``-(w_bar + 2 alpha beta hdot + alpha^2 h)`` of one constraint: the right-hand side
    of its row in (1.104), with Baumgarte's terms."""
    return -(w + 2.0 * alpha * beta * hd + alpha * alpha * h)


@njit(cache=True)
def _kkt(q, qd, u, P, alpha, beta, A, b):
    """Assemble the 14 x 14 system (1.104) and its right-hand side."""
    M, Wt, S, H, h, w = _assemble(q, qd, P)
    # [M, -W; W^T, 0] [qdd; lambda] = [S u - H; -w_stab]: the sign of (1.85),
    # M qdd + H = S u + W lambda (the block matrix printed in (1.104) has +W, which
    # would flip the sign of lambda)
    A[:, :] = 0.0
    A[:9, :9] = M
    for i in range(5):
        for j in range(9):
            A[9 + i, j] = Wt[i, j]
            A[j, 9 + i] = -Wt[i, j]
    _applied_force(H, S, u, b[:9])
    for i in range(5):
        hd = 0.0
        for j in range(9):
            hd += Wt[i, j] * qd[j]
        b[9 + i] = _stabilized(w[i], hd, h[i], alpha, beta)


@njit(cache=True)
def _solve_state_dense(q, qd, u, P, alpha, beta, qdd, lam):
    """:func:`_solve_state` by a dense LU of the 14 x 14 system (reference)."""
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


@njit(cache=True, inline="always")
def _inverse_mass(M, Mi):
    """``M^-1`` into ``Mi`` (9, 9, zeros on entry); False if body 3's block is singular.

    M is block diagonal: bodies 1 and 2 diagonal, body 3 a 3 x 3 block with the load,
    inverted by cofactors (its determinant must be > 0).
    """
    for i in range(6):
        Mi[i, i] = 1.0 / M[i, i]
    a, b, c = M[6, 6], M[6, 7], M[6, 8]
    d, e, g = M[7, 7], M[7, 8], M[8, 8]
    c00 = d * g - e * e
    c01 = c * e - b * g
    c02 = b * e - c * d
    det = a * c00 + b * c01 + c * c02
    if not (det > 0.0):
        return False
    Mi[6, 6] = c00 / det
    Mi[6, 7] = c01 / det
    Mi[6, 8] = c02 / det
    Mi[7, 7] = (a * g - c * c) / det
    Mi[7, 8] = (b * c - a * e) / det
    Mi[8, 8] = (a * d - b * b) / det
    Mi[7, 6] = Mi[6, 7]
    Mi[8, 6] = Mi[6, 8]
    Mi[8, 7] = Mi[7, 8]
    return True


@njit(cache=True, inline="always")
def _mass_weighted(Mi, Wt, f, X, z):
    """``X = M^-1 W`` (9, 5) and ``z = M^-1 f`` (9,), by the blocks of ``M^-1``."""
    for i in range(9):
        lo, hi = (6, 9) if i >= 6 else (i, i + 1)  # the block of row i
        acc = 0.0
        for k in range(lo, hi):
            acc += Mi[i, k] * f[k]
        z[i] = acc
        for j in range(5):
            acc = 0.0
            for k in range(lo, hi):
                acc += Mi[i, k] * Wt[j, k]
            X[i, j] = acc


@njit(cache=True, inline="always")
def _schur(Wt, X, z, qd, h, w, alpha, beta, G, r):
    """The Schur complement ``G = W^T M^-1 W`` (5, 5) and its right-hand side (5,)
    ``r = -(w_bar + 2 alpha beta hdot + alpha^2 h) - W^T M^-1 f``."""
    for i in range(5):
        hd = 0.0
        wz = 0.0
        for k in range(9):
            hd += Wt[i, k] * qd[k]
            wz += Wt[i, k] * z[k]
        r[i] = _stabilized(w[i], hd, h[i], alpha, beta) - wz
        for j in range(5):
            acc = 0.0
            for k in range(9):
                acc += Wt[i, k] * X[k, j]
            G[i, j] = acc


@njit(cache=True, inline="always")
def _cholesky_solve(G, r, x):
    """Solve ``G x = r`` (5 x 5, symmetric); False if G is not positive definite.

    ``G = L L^T`` in place in the lower triangle of ``G``, then the two triangular
    solves into ``x`` (left untouched if G is not positive definite).
    """
    for j in range(5):
        acc = G[j, j]
        for k in range(j):
            acc -= G[j, k] * G[j, k]
        if not (acc > 0.0):
            return False
        G[j, j] = np.sqrt(acc)
        for i in range(j + 1, 5):
            acc = G[i, j]
            for k in range(j):
                acc -= G[i, k] * G[j, k]
            G[i, j] = acc / G[j, j]
    for i in range(5):
        acc = r[i]
        for k in range(i):
            acc -= G[i, k] * x[k]
        x[i] = acc / G[i, i]
    for i in range(4, -1, -1):
        acc = x[i]
        for k in range(i + 1, 5):
            acc -= G[k, i] * x[k]
        x[i] = acc / G[i, i]
    return True


@njit(cache=True)
def _solve_state(q, qd, u, P, alpha, beta, qdd, lam):
    """Accelerations and multipliers of one state; returns False if singular.

    The system (1.104) by its block structure: M is block diagonal, so ``M^-1`` is
    explicit (:func:`_inverse_mass`) and the multipliers solve the 5 x 5 Schur
    complement ``W^T M^-1 W lam = r - W^T M^-1 f`` (:func:`_schur`, Cholesky), then
    ``qdd = M^-1 (f + W lam)``; ``f = S u - H``,
    ``r = -(w_bar + 2 alpha beta hdot + alpha^2 h)``.
    """
    M, Wt, S, H, h, w = _assemble(q, qd, P)
    f = np.empty(9)
    _applied_force(H, S, u, f)
    Mi = np.zeros((9, 9))
    if not _inverse_mass(M, Mi):
        return False
    X = np.empty((9, 5))  # M^-1 W
    z = np.empty(9)  # M^-1 f
    _mass_weighted(Mi, Wt, f, X, z)
    G = np.empty((5, 5))
    r = np.empty(5)
    _schur(Wt, X, z, qd, h, w, alpha, beta, G, r)
    if not _cholesky_solve(G, r, lam):
        return False
    ok = True
    for i in range(9):
        acc = z[i]
        for j in range(5):
            acc += X[i, j] * lam[j]
        qdd[i] = acc
        ok = ok and np.isfinite(acc)
    return ok


@njit(cache=True)
def state_rhs(y, u, P, alpha, beta, dy):
    """The compiled right-hand side of the dependent model (one state).

    Writes ``(qd, qdd)`` of ``y = (q, qd)`` (18,) under inputs ``u`` (4,) into ``dy``
    (18,), with Baumgarte parameters ``alpha, beta`` and the kernel parameters ``P``
    (:func:`kernel_parameters`); returns False if the system was singular or not
    finite. :mod:`crane_lti.simulation` integrates it.
    """
    qdd = np.empty(9)
    lam = np.empty(5)
    ok = _solve_state(y[:9], y[9:], u, P, alpha, beta, qdd, lam)
    dy[:9] = y[9:]
    dy[9:] = qdd
    return ok


@njit(cache=True)
def project_kernel(y, P, tol, max_iter):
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
        constraints_kernel(q, P, h)
        if np.max(np.abs(h)) <= tol:
            break
        if it >= max_iter:
            return -1
        mass_matrix_kernel(q, P, M)
        jacobian_kernel(q, P, Wt)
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
    mass_matrix_kernel(q, P, M)
    jacobian_kernel(q, P, Wt)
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
def batch_eval(Q, QD, U, P, alpha, beta):
    """qdd, lambda, h, hdot for a batch (n, 9), (n, 9), (n, 4)."""
    n = Q.shape[0]
    QDD = np.empty((n, 9))
    LAM = np.empty((n, 5))
    Hc = np.empty((n, 5))
    HD = np.empty((n, 5))
    Wt = np.empty((5, 9))
    for k in range(n):
        _solve_state(Q[k], QD[k], U[k], P, alpha, beta, QDD[k], LAM[k])
        constraints_kernel(Q[k], P, Hc[k])
        jacobian_kernel(Q[k], P, Wt)
        HD[k] = Wt @ QD[k]
    return QDD, LAM, Hc, HD


@njit(cache=True)
def to_reduced_kernel(y, out):
    """(q, qd) dependent (18,) -> reduced state (y1, th1, th2, s, rates) (8,)."""
    c2, s2, _, _ = _rod(y[:9])
    s, nd = slide_kernel(y[:9])
    out[0] = y[1]
    out[1] = y[2]
    out[2] = y[5]
    out[3] = s
    out[4] = y[10]
    out[5] = y[11]
    out[6] = y[14]
    out[7] = c2 * (y[15] - y[12]) + s2 * (y[16] - y[13]) + y[14] * nd


@njit(cache=True)
def reduced_jacobian_kernel(q, R):
    """d(y1, th1, th2, s)/dq, (4, 9)."""
    c2, s2, _, _ = _rod(q)
    R[:, :] = 0.0
    R[0, 1] = 1.0
    R[1, 2] = 1.0
    R[2, 5] = 1.0
    R[3, 3] = -c2
    R[3, 4] = -s2
    R[3, 6] = c2
    R[3, 7] = s2
    R[3, 5] = slide_kernel(q)[1]


@njit(cache=True)
def _from_reduced(q4, qd4, P, y):
    """Consistent dependent state ``y = (q, qd)`` (18,) of a reduced state (4,), (4,).

    The placement of :mod:`crane_lti.models.geometry` in the kernels' slots: CM1 = (0, y1);
    CM2 such that the arm's A2 is on the boat's A; CM3 = CM2 + s e(th2); th3 = th2.
    The rates are the time derivatives of these positions, so ``h = 0`` and
    ``W^T qd = 0`` to rounding. The batched Python reference is
    :meth:`~crane_lti.models.dependent.DependentModel.from_reduced`.
    """
    for i in range(18):
        y[i] = 0.0
    y[1] = q4[0]
    y[2] = q4[1]
    y[5] = q4[2]
    y[8] = q4[2]
    s, sd = q4[3], qd4[3]
    w1, w2 = qd4[1], qd4[2]
    ax, ay = _arm(y, 0, P[_S.AX], P[_S.AY])  # CM1 -> A on the boat
    bx, by = _arm(y, 1, P[_S.A2X], P[_S.A2Y])  # CM2 -> A2 on the arm
    ex, ey = _arm(y, 1, 1.0, 0.0)  # e(th2)
    # positions (x1 = 0 by h1)
    y[3] = ax - bx
    y[4] = q4[0] + ay - by
    y[6] = y[3] + s * ex
    y[7] = y[4] + s * ey
    # rates: d/dt R(th) c = th_dot * perp(R(th) c)
    y[10] = qd4[0]
    y[11] = w1
    y[12] = -w1 * ay + w2 * by
    y[13] = qd4[0] + w1 * ax - w2 * bx
    y[14] = w2
    y[15] = y[12] + sd * ex - s * w2 * ey
    y[16] = y[13] + sd * ey + s * w2 * ex
    y[17] = w2


@njit(cache=True)
def reduced_accelerations(q4, qd4, u4, P, out):
    """The reduced model's accelerations ``(y1, th1, th2, s)_ddot`` by the dependent model.

    Compiled, one state: the consistent dependent state of ``(q4, qd4)``
    (:func:`_from_reduced`), its accelerations by :func:`_solve_state` (no Baumgarte
    terms: on the manifold they vanish), then the reduced ones: ``y1, th1, th2`` are
    dependent coordinates; ``s = e(th2) . (r_CM3 - r_CM2)`` (:func:`slide_kernel`) has
    ``s_ddot = R qdd + Rdot qd`` with ``R`` = :func:`reduced_jacobian_kernel` and
    ``Rdot qd = 2 w2 n(th2) . (v_CM3 - v_CM2) - w2^2 s``. The same physics as
    :meth:`crane_lti.CraneModel.accelerations` with a free telescope (tested to
    rounding). No argument checks: the checked, batched face is
    :meth:`~crane_lti.models.dependent.DependentModel.reduced_accelerations`.

    Parameters
    ----------
    q4, qd4 : numpy.ndarray, shape (4,)
        Reduced coordinates ``(y1, th1, th2, s)`` and rates (float64, contiguous).
    u4 : numpy.ndarray, shape (4,)
        Inputs ``(Fw1, Fw2, M, F)``.
    P : numpy.ndarray, shape (N_KERNEL_PARAMS,)
        Kernel parameters (:func:`kernel_parameters`).
    out : numpy.ndarray, shape (4,)
        Written with the accelerations.

    Returns
    -------
    bool
        False if the system was singular or a result not finite.
    """
    y = np.empty(18)
    _from_reduced(q4, qd4, P, y)
    q = y[:9]
    qd = y[9:]
    qdd = np.empty(9)
    lam = np.empty(5)
    ok = _solve_state(q, qd, u4, P, 0.0, 0.0, qdd, lam)
    R = np.empty((4, 9))
    reduced_jacobian_kernel(q, R)
    c2, s2, _, _ = _rod(q)
    s = slide_kernel(q)[0]
    w2 = qd[5]
    nv = -s2 * (qd[6] - qd[3]) + c2 * (qd[7] - qd[4])
    for i in range(4):
        acc = 0.0
        for j in range(9):
            acc += R[i, j] * qdd[j]
        out[i] = acc
    out[3] += 2.0 * w2 * nv - w2 * w2 * s
    return ok and np.isfinite(out[3])


@njit(cache=True)
def potential_kernel(q, P, out):
    """Gravity and spring energy of one state (sea level, zero-length springs)."""
    g = P[_S.G]
    V = g * (P[_S.M1] * q[1] + P[_S.M2] * q[4] + P[_S.M3] * q[7])
    rx, ry = _arm(q, 2, P[_S.PX], P[_S.PY])
    V += g * P[_S.ML] * (q[7] + ry)
    for hx, hy in ((P[_S.H1X], P[_S.H1Y]), (P[_S.H2X], P[_S.H2Y])):
        _, ay = _arm(q, 0, hx, hy)
        V += 0.5 * P[_S.KW] * (q[1] + ay) ** 2
    bx, by = _arm(q, 0, P[_S.BX], P[_S.BY])
    V += 0.5 * P[_S.K1] * ((q[3] - q[0] - bx) ** 2 + (q[4] - q[1] - by) ** 2)
    s = slide_kernel(q)[0]
    V += 0.5 * P[_S.K2] * (s - P[_S.SREST]) ** 2
    out[0] = V

