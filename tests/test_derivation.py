"""Independent derivation of the reduced equations of motion, checked against the model.

The equations are derived here with sympy from the report's own formulas, typed anew in
this file (nothing is taken from :mod:`crane_lti.models.geometry`):

* positions (1.30), (1.31), (1.34), (1.37), (1.44)-(1.45), (1.49);
* kinetic energy (1.40) and potential energy (1.54), with the cable length (1.50);
* virtual work of section 1.5: wave forces vertical at H1, H2; buoyancy dampers dw at
  H1, H2; motor torque M on th2 with its reaction on th1; rotational damper dt on
  th2 - th1; telescope force F and damper d along the arm axis between CM2 and CM3
  (F_d = -d sdot with sdot from (1.83));
* Lagrange's equations ``d/dt dT/dqd - dT/dq + dV/dq = Q_nc``.

The locked model substitutes ``s = s_lock`` (a constant) before differentiating, so
its three equations are Lagrange's equations in (y1, th1, th2) proper. The Problem 2
equations (7a)-(7c), as far as section 2.2 prints them, are checked numerically as well.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from crane_lti import CraneModel, CraneParams

BETA = 1e6
S_LOCK = 20.0
PARAM_NAMES = CraneParams.names()

# ---------------------------------------------------------------------------- sympy model

_P = {n: sp.Symbol(n, real=True) for n in PARAM_NAMES}
_Q = sp.symbols("y1 th1 th2 s", real=True)
_QD = sp.symbols("y1d th1d th2d sd", real=True)
_QDD = sp.symbols("y1dd th1dd th2dd sdd", real=True)
_U = sp.symbols("Fw1 Fw2 M F", real=True)


@dataclasses.dataclass
class Derived:
    """Lambdified terms of the independently derived equations of motion."""

    n: int
    M: object
    inertial: object
    gravity: object
    springs: object
    dampers: object
    S: object
    T: object
    V: object

    def args(self, q, qd, u, params: CraneParams) -> list[float]:
        return [*q, *qd, *u, *(getattr(params, n) for n in PARAM_NAMES)]


def _derive(lock_s: float | None) -> Derived:
    p = _P
    y1, th1, th2, s = _Q
    th1d, th2d = _QD[1], _QD[2]
    if lock_s is not None:
        s = sp.Float(lock_s)  # a constant: not a coordinate, no rate, no virtual motion
    n = 4 if lock_s is None else 3
    q, qd = list(_Q[:n]), list(_QD[:n])
    Fw1, Fw2, Mm, F = _U

    e = sp.Matrix([sp.cos(th2), sp.sin(th2)])  # e_1^2 = e_1^3
    # positions typed from the report
    r1 = sp.Matrix([0, y1])  # (1.30)
    r2 = sp.Matrix(
        [-p["h2"] * sp.sin(th1) + p["l1"] * sp.cos(th2),
         y1 + p["h2"] * sp.cos(th1) + p["l1"] * sp.sin(th2)]
    )  # (1.31)
    r3 = r2 + s * e  # (1.34)
    rP = r2 + (s + p["l4"]) * e  # (1.37)
    yH1 = y1 - p["b"] * sp.sin(th1) - p["h1"] * sp.cos(th1)  # (1.44)
    yH2 = y1 + p["b"] * sp.sin(th1) - p["h1"] * sp.cos(th1)  # (1.45)
    rB = sp.Matrix(
        [-(p["h2"] + p["l1"]) * sp.sin(th1), y1 + (p["h2"] + p["l1"]) * sp.cos(th1)]
    )  # (1.49)

    def vel(expr):
        return sp.Matrix(expr).jacobian(q) * sp.Matrix(qd)

    v1, v2, v3, vP = vel(r1), vel(r2), vel(r3), vel(rP)
    T = (
        p["m1"] * (v1.dot(v1)) / 2
        + p["J1"] * th1d**2 / 2
        + p["m2"] * v2.dot(v2) / 2
        + p["J2"] * th2d**2 / 2
        + p["m3"] * v3.dot(v3) / 2
        + p["J3"] * th2d**2 / 2
        + p["mL"] * vP.dot(vP) / 2
    )  # (1.40)
    Vg = p["g"] * (p["m1"] * r1[1] + p["m2"] * r2[1] + p["m3"] * r3[1] + p["mL"] * rP[1])
    cable = r2 - rB  # (1.50)
    Vk = (
        p["kw"] * (yH1**2 + yH2**2) / 2
        + p["k1"] * cable.dot(cable) / 2
        + p["k2"] * (s - p["l2"] - p["l4"]) ** 2 / 2
    )  # (1.54)

    # virtual work: delta r = (dr/dq) delta q, so Q_j is the coefficient of delta q_j
    dq = sp.symbols(f"dq0:{n}", real=True)

    def virt(expr):
        if isinstance(expr, sp.MatrixBase):
            return expr.jacobian(q) * sp.Matrix(dq)
        return sum(sp.diff(expr, c) * dc for c, dc in zip(q, dq, strict=True))

    def rate(expr):
        return sum(sp.diff(expr, c) * v for c, v in zip(q, qd, strict=True))

    yH1d, yH2d = rate(yH1), rate(yH2)
    s_rate = (v3 - v2).dot(e)  # (1.83)
    F_d = -p["d"] * s_rate
    d_rel = dq[2] - dq[1]
    W_inputs = (
        Fw1 * virt(yH1) + Fw2 * virt(yH2) + Mm * d_rel + F * e.dot(virt(r3) - virt(r2))
    )
    W_diss = (
        -p["dw"] * yH1d * virt(yH1)
        - p["dw"] * yH2d * virt(yH2)
        - p["dt"] * (th2d - th1d) * d_rel
        + F_d * e.dot(virt(r3) - virt(r2))
    )
    Q_in = sp.Matrix([sp.diff(W_inputs, dqi) for dqi in dq])
    Q_diss = sp.Matrix([sp.diff(W_diss, dqi) for dqi in dq])

    # Lagrange: d/dt dT/dqd - dT/dq = M qdd + inertial
    pT = sp.Matrix([sp.diff(T, v) for v in qd])
    M = pT.jacobian(qd)
    inertial = pT.jacobian(q) * sp.Matrix(qd) - sp.Matrix([sp.diff(T, c) for c in q])
    gravity = sp.Matrix([sp.diff(Vg, c) for c in q])
    springs = sp.Matrix([sp.diff(Vk, c) for c in q])
    S = Q_in.jacobian(list(_U))

    args = [*_Q[:n], *_QD[:n], *_U, *(p[k] for k in PARAM_NAMES)]

    def lam(expr):
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    return Derived(
        n=n,
        M=lam(M),
        inertial=lam(inertial),
        gravity=lam(gravity),
        springs=lam(springs),
        dampers=lam(-Q_diss),
        S=lam(S),
        T=lam(T),
        V=lam(Vg + Vk),
    )


@functools.cache
def derived(lock_s: float | None) -> Derived:
    return _derive(lock_s)


def _random_params(rng: np.random.Generator) -> CraneParams:
    """A parameter set far from the defaults (every value scaled by 0.5 ... 2)."""
    base = CraneParams().as_dict()
    return CraneParams(**{k: v * rng.uniform(0.5, 2.0) for k, v in base.items()})


PARAM_SETS = {"default": CraneParams(), "random": _random_params(np.random.default_rng(7))}
LOCKS = {"free": None, "locked": S_LOCK}


def _samples(rng: np.random.Generator, n: int, count: int):
    """Random states, rates, accelerations and inputs (well away from special points)."""
    q = np.column_stack(
        [rng.uniform(-2, 2, count), rng.uniform(-0.5, 0.5, count), rng.uniform(-3, 3, count),
         rng.uniform(10, 30, count)]
    )[:, :n]
    qd = rng.normal(0, 0.5, (count, n))
    qdd = rng.normal(0, 0.5, (count, n))
    u = rng.normal(0, 1e7, (count, 4))
    return q, qd, qdd, u


def _assert_close(a, b, rel=1e-10):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(np.max(np.abs(b)), 1.0)
    np.testing.assert_allclose(a, b, rtol=0, atol=rel * scale)


# ----------------------------------------------------------------- report formulas check


def test_typed_report_velocities_match_derivatives():
    """The report's velocity formulas (1.32)-(1.39) are the derivatives of its positions."""
    p = _P
    y1, th1, th2, s = _Q
    y1d, th1d, th2d, sd = _QD
    t = sp.Symbol("t")
    f = {c: sp.Function(str(c))(t) for c in _Q}
    sub_back = {sp.diff(f[c], t): v for c, v in zip(_Q, _QD, strict=True)}
    sub_back.update({f[c]: c for c in _Q})

    def ddt(expr):
        return sp.diff(expr.subs({c: f[c] for c in _Q}), t).subs(sub_back)

    x2 = -p["h2"] * sp.sin(th1) + p["l1"] * sp.cos(th2)
    y2 = y1 + p["h2"] * sp.cos(th1) + p["l1"] * sp.sin(th2)
    x2d = -p["h2"] * sp.cos(th1) * th1d - p["l1"] * sp.sin(th2) * th2d  # (1.32)
    y2d = y1d - p["h2"] * sp.sin(th1) * th1d + p["l1"] * sp.cos(th2) * th2d  # (1.33)
    x3d = x2d + sd * sp.cos(th2) - s * sp.sin(th2) * th2d  # (1.35)
    y3d = y2d + sd * sp.sin(th2) + s * sp.cos(th2) * th2d  # (1.36)
    xPd = x2d + sd * sp.cos(th2) - (s + p["l4"]) * sp.sin(th2) * th2d  # (1.38)
    yPd = y2d + sd * sp.sin(th2) + (s + p["l4"]) * sp.cos(th2) * th2d  # (1.39)
    pairs = [
        (x2, x2d), (y2, y2d),
        (x2 + s * sp.cos(th2), x3d), (y2 + s * sp.sin(th2), y3d),
        (x2 + (s + p["l4"]) * sp.cos(th2), xPd), (y2 + (s + p["l4"]) * sp.sin(th2), yPd),
    ]
    for pos, v in pairs:
        assert sp.simplify(ddt(pos) - v) == 0
    # the cable length of (1.50) is 2 l1^2 (1 + sin(th1 - th2)), as PARAMETERS.md uses
    L2 = (x2 + (p["h2"] + p["l1"]) * sp.sin(th1)) ** 2 + (
        y2 - y1 - (p["h2"] + p["l1"]) * sp.cos(th1)
    ) ** 2
    assert sp.simplify(sp.expand_trig(L2 - 2 * p["l1"] ** 2 * (1 + sp.sin(th1 - th2)))) == 0


# ------------------------------------------------------------ model == sympy derivation


@pytest.mark.parametrize("pname", list(PARAM_SETS))
@pytest.mark.parametrize("lock", list(LOCKS))
def test_model_equals_sympy_derivation(lock, pname):
    params = PARAM_SETS[pname]
    lock_s = LOCKS[lock]
    der = derived(lock_s)
    model = CraneModel(params, lock_s=lock_s)
    n = model.n
    assert der.n == n
    rng = np.random.default_rng(11)
    q, qd, qdd, u = _samples(rng, n, 25)
    forces = model.forces(q, qd)
    M_model = model.mass_matrix(q)
    S_model = model.input_matrix(q)
    acc_model = model.accelerations(q, qd, u)
    T_model = model.kinetic_energy(q, qd)
    V_model = model.potential_energy(q)
    for k in range(len(q)):
        a = der.args(q[k], qd[k], u[k], params)
        M = np.array(der.M(*a), dtype=float)
        S = np.array(der.S(*a), dtype=float)
        parts = {
            name: np.array(getattr(der, name)(*a), dtype=float).ravel()
            for name in ("inertial", "gravity", "springs", "dampers")
        }
        H = sum(parts.values())
        _assert_close(M_model[k], M)
        _assert_close(S_model[k], S)
        for name, value in parts.items():
            # compare each term with the scale of the whole H so that tiny terms pass
            scale = max(np.max(np.abs(H)), 1.0)
            np.testing.assert_allclose(forces[name][k], value, rtol=0, atol=1e-10 * scale,
                                       err_msg=name)
        _assert_close(model.H(q[k], qd[k]), H)
        acc = np.linalg.solve(M, S @ u[k] - H)
        _assert_close(acc_model[k], acc, rel=1e-9)
        # the residual vanishes at the independently computed accelerations
        res = model.residual(q[k], qd[k], acc, u[k])
        assert np.max(np.abs(res)) <= 1e-9 * max(np.max(np.abs(H)), np.max(np.abs(S @ u[k])))
        assert T_model[k] == pytest.approx(float(der.T(*a)), rel=1e-11)
        assert V_model[k] == pytest.approx(float(der.V(*a)), rel=1e-11, abs=1e-3)
        # a generic residual (not at the solution) also matches
        _assert_close(model.residual(q[k], qd[k], qdd[k], u[k]), M @ qdd[k] + H - S @ u[k])


def test_locked_model_is_free_model_restricted():
    """Locked equations = free equations with s = s_lock, sd = sdd = 0, minus the s row."""
    rng = np.random.default_rng(3)
    q, qd, qdd, u = _samples(rng, 3, 10)
    free, locked = CraneModel(), CraneModel(lock_s=S_LOCK)
    qf = np.column_stack([q, np.full(len(q), S_LOCK)])
    qdf = np.column_stack([qd, np.zeros(len(q))])
    qddf = np.column_stack([qdd, np.zeros(len(q))])
    _assert_close(locked.residual(q, qd, qdd, u), free.residual(qf, qdf, qddf, u)[:, :3])


# ----------------------------------------------------------- Problem 2 numeric equations


def _problem2_terms(q, qd, params: CraneParams):
    """(7a)-(7c) as printed in section 2.2 (with ERRATA 3 for (2.34)), beta = 1e6."""
    y1, th1, th2 = q
    y1d, th1d, th2d = qd
    b = BETA
    kw, k1, dw, dt = params.kw, params.k1, params.dw, params.dt
    M = b * np.array(
        [
            [32, -20 * np.sin(th1), 72.5 * np.cos(th2)],
            [-20 * np.sin(th1), 9762.5, -725 * np.sin(th1 - th2)],
            [72.5 * np.cos(th2), -725 * np.sin(th1 - th2), 3809],
        ]
    )  # (2.12)
    static = np.array(
        [
            2 * kw * y1 - 10 * kw * np.cos(th1) + 320 * b,  # (2.5)
            -200 * b * np.sin(th1) + 200 * kw * np.sin(2 * th1)
            + 625 * k1 * np.cos(th1 - th2) + 10 * kw * np.sin(th1) * y1,  # (2.6)
            725 * b * np.cos(th2) - 625 * k1 * np.cos(th1 - th2),  # (2.7)
        ]
    )
    D = np.array(
        [
            [2 * dw, 10 * dw * np.sin(th1), 0],
            [10 * dw * np.sin(th1), dt + (250 + 200 * np.cos(2 * th1)) * dw, -dt],
            [0, -dt, dt],
        ]
    )  # (2.14)
    # velocity-quadratic term of (7c), read off (2.34): -725 beta cos(th1 - th2) th1d^2
    coriolis3 = -725 * b * np.cos(th1 - th2) * th1d**2
    return M, static, D @ np.array([y1d, th1d, th2d]), coriolis3


def test_problem2_printed_equations_equal_locked_model():
    params = CraneParams()
    model = CraneModel(params, lock_s=params.s0)
    assert params.s0 == S_LOCK
    rng = np.random.default_rng(5)
    q, qd, qdd, u = _samples(rng, 3, 20)
    u[:, 3] = 0.0
    for k in range(len(q)):
        M, static, damp, cor3 = _problem2_terms(q[k], qd[k], params)
        _assert_close(model.mass_matrix(q[k]), M, rel=1e-12)
        _assert_close(model.static_force(q[k]), static, rel=1e-12)
        _assert_close(model.forces(q[k], qd[k])["dampers"], damp, rel=1e-12)
        # row (7c) completely, as solved in (2.34) with y1dd (ERRATA 3) and M (ERRATA 8)
        row3 = M[2] @ qdd[k] + cor3 + damp[2] + static[2] - u[k, 2]
        res = model.residual(q[k], qd[k], qdd[k], u[k])
        assert res[2] == pytest.approx(row3, rel=1e-10, abs=1e-10 * np.max(np.abs(M[2])))
    # the input matrix: F_w1 + F_w2 in (7a), arms a1, a2 of (2.36) in (7b), M as (2.24)
    th1 = q[:, 1]
    S = model.input_matrix(q)
    a1 = -params.b * np.cos(th1) + params.h1 * np.sin(th1)
    a2 = params.b * np.cos(th1) + params.h1 * np.sin(th1)
    np.testing.assert_allclose(S[:, 0, :2], 1.0, atol=1e-15)
    np.testing.assert_allclose(S[:, 1, 0], a1, atol=1e-13)
    np.testing.assert_allclose(S[:, 1, 1], a2, atol=1e-13)
    np.testing.assert_allclose(S[:, 2, :2], 0.0, atol=1e-15)
    np.testing.assert_allclose(S[:, :, 2], np.tile([0.0, -1.0, 1.0], (len(q), 1)), atol=1e-15)
    np.testing.assert_allclose(S[:, :, 3], 0.0, atol=1e-15)


# ------------------------------------------------------------------------- identities


@pytest.mark.parametrize("lock", list(LOCKS))
def test_mass_matrix_symmetric_positive_definite(lock):
    rng = np.random.default_rng(2)
    for params in PARAM_SETS.values():
        model = CraneModel(params, lock_s=LOCKS[lock])
        q, *_ = _samples(rng, model.n, 200)
        M = model.mass_matrix(q)
        scale = np.max(np.abs(M), axis=(-2, -1), keepdims=True)
        assert np.all(np.abs(M - np.swapaxes(M, -1, -2)) <= 1e-15 * scale)
        eig = np.linalg.eigvalsh(M)
        assert np.all(eig > 0)
        np.linalg.cholesky(M)  # raises if not positive definite


@pytest.mark.slow
@pytest.mark.parametrize("lock", list(LOCKS))
def test_energy_conserved_without_dampers(lock):
    params = CraneParams().replace(dw=0.0, dt=0.0, d=0.0)
    model = CraneModel(params, lock_s=LOCKS[lock])
    n = model.n
    x0 = np.array([0.3, 0.08, 0.4, 22.0, 0.05, -0.02, 0.03, 0.2])
    x0 = np.concatenate([x0[:n], x0[4 : 4 + n]])
    t_eval = np.linspace(0.0, 300.0, 301)
    sol = solve_ivp(
        lambda t, x: model.state_derivative(x), (0.0, 300.0), x0, method="DOP853",
        rtol=1e-12, atol=1e-12, t_eval=t_eval,
    )
    assert sol.success, sol.message
    X = sol.y.T
    E = model.energy(X)
    Tk = model.kinetic_energy(X[:, :n], X[:, n:])
    # the motion is far from equilibrium: energy sloshes between T and V
    assert Tk.max() - Tk.min() > 0.5 * Tk.max() > 0
    drift = np.max(np.abs(E - E[0]))
    # stricter than relative to |E0|: relative to the energy that is actually exchanged
    assert drift <= 1e-9 * Tk.max()
    assert drift <= 1e-9 * abs(E[0])


@pytest.mark.parametrize("lock", list(LOCKS))
def test_energy_rate_equals_input_minus_damper_power(lock):
    """dE/dt along the motion = qd . S u - qd . dampers term, and the damper power equals
    the independent -(dw yH1d^2 + dw yH2d^2 + dt (th2d - th1d)^2 + d sd^2) <= 0."""
    params = PARAM_SETS["random"]
    model = CraneModel(params, lock_s=LOCKS[lock])
    n = model.n
    rng = np.random.default_rng(9)
    q, qd, _, u = _samples(rng, n, 30)
    x = np.concatenate([q, qd], axis=-1)
    xdot = model.state_derivative(x, u)
    h = 1e-20
    dEdt = model.energy(x + 1j * h * xdot).imag / h  # complex step: exact directional rate
    dampers = model.forces(q, qd)["dampers"]
    S = model.input_matrix(q)
    p_in = np.einsum("ka,kaj,kj->k", qd, S, u)
    p_damp = np.einsum("ka,ka->k", qd, dampers)
    scale = np.abs(p_in) + np.abs(p_damp)
    np.testing.assert_allclose(dEdt, p_in - p_damp, rtol=0, atol=1e-9 * scale.max())
    # independent damper power, from the sympy derivation's point velocities
    der = derived(LOCKS[lock])
    for k in range(len(q)):
        a = der.args(q[k], qd[k], u[k], params)
        indep = float(np.ravel(der.dampers(*a)) @ qd[k])
        assert p_damp[k] == pytest.approx(indep, rel=1e-10)
    assert np.all(p_damp >= 0)  # dampers only remove energy


@pytest.mark.parametrize("lock", list(LOCKS))
def test_batch_equals_loop(lock):
    model = CraneModel(PARAM_SETS["random"], lock_s=LOCKS[lock])
    n = model.n
    rng = np.random.default_rng(4)
    q, qd, qdd, u = _samples(rng, n, 12)
    shape = (3, 4)
    Q, QD, QDD, U = (a.reshape(*shape, -1) for a in (q, qd, qdd, u))
    X = np.concatenate([Q, QD], axis=-1)
    batch = {
        "M": model.mass_matrix(Q),
        "H": model.H(Q, QD),
        "S": model.input_matrix(Q),
        "acc": model.accelerations(Q, QD, U),
        "res": model.residual(Q, QD, QDD, U),
        "xdot": model.state_derivative(X, U),
        "E": model.energy(X),
        **{f"f_{k}": v for k, v in model.forces(Q, QD).items()},
    }
    for i in range(shape[0]):
        for j in range(shape[1]):
            single = {
                "M": model.mass_matrix(Q[i, j]),
                "H": model.H(Q[i, j], QD[i, j]),
                "S": model.input_matrix(Q[i, j]),
                "acc": model.accelerations(Q[i, j], QD[i, j], U[i, j]),
                "res": model.residual(Q[i, j], QD[i, j], QDD[i, j], U[i, j]),
                "xdot": model.state_derivative(X[i, j], U[i, j]),
                "E": model.energy(X[i, j]),
                **{f"f_{k}": v for k, v in model.forces(Q[i, j], QD[i, j]).items()},
            }
            for key, value in single.items():
                assert np.shape(value) == batch[key].shape[2:], key
                np.testing.assert_allclose(batch[key][i, j], value, rtol=1e-13, atol=1e-6,
                                           err_msg=key)


# ----------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize("lock", list(LOCKS))
def test_bad_states_rejected(lock):
    model = CraneModel(lock_s=LOCKS[lock])
    n = model.n
    q = np.zeros(n)
    bad = q.copy()
    bad[1] = np.nan
    with pytest.raises(ValueError, match="q.*non-finite"):
        model.mass_matrix(bad)
    with pytest.raises(ValueError, match="qd.*non-finite"):
        model.H(q, np.full(n, np.inf))
    with pytest.raises(ValueError, match="x.*non-finite"):
        model.state_derivative(np.concatenate([bad, q]))
    with pytest.raises(ValueError, match=rf"q must have shape \(\.\.\., {n}\)"):
        model.mass_matrix(np.zeros(n + 1))
    with pytest.raises(ValueError, match=rf"x must have shape \(\.\.\., {2 * n}\)"):
        model.state_derivative(np.zeros(n))
    with pytest.raises(ValueError, match=r"u must have shape \(\.\.\., 4\)"):
        model.accelerations(q, q, np.zeros(3))


@pytest.mark.parametrize("field", ["m1", "mL", "J3", "kw", "dt"])
def test_negative_parameter_rejected_with_its_name(field):
    with pytest.raises(ValueError, match=rf"CraneParams\.{field} must be"):
        CraneParams(**{field: -1.0})
    with pytest.raises(ValueError, match=rf"CraneParams\.{field} must be"):
        CraneParams().replace(**{field: -1.0})


def test_unknown_parameter_rejected_with_its_name():
    with pytest.raises(TypeError, match="unknown CraneParams field.*'m4'"):
        CraneParams().replace(m4=1.0)
    with pytest.raises(TypeError, match="unknown CraneParams field.*'kw2'"):
        CraneModel().replace(kw2=1.0)
    with pytest.raises(ValueError, match=r"CraneParams\.m1 must be finite"):
        CraneParams(m1=float("nan"))
