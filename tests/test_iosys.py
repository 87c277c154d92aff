"""The crane as a python-control system: ``CraneModel.to_iosys()`` with ``find_eqpt``,
``linearize``, ``input_output_response`` and ``interconnect`` with toolbox controllers.

Every comparison is against the toolbox's own result, with a tolerance derived from
what python-control does:

* ``control.find_eqpt`` (``scipy.optimize.root``) and the toolbox's solvers each stop
  near the root; two approximate roots differ by ``J^-1 (r_a - r_b)`` to first order
  (``J`` the exact Jacobian of the static residual ``r``), so the distance is bounded
  by the two Newton corrections (factor 2 for the second-order term);
* ``control.linearize`` takes forward differences with the absolute step ``H = 1e-6``
  in every state and input (``NonlinearIOSystem.linearize(eps=1e-6)``); column ``j``
  then errs by ``H/2 d2f/dz_j2`` (Taylor) plus rounding. The second derivatives are
  central differences of the toolbox's exact (complex-step) Jacobians at neighbouring
  points, so the tolerance is python-control's own truncation error, predicted
  (twice it), plus rounding;
* eigenvalues of the differenced closed loop move from the exact ones by at most
  ``|w_i|^T |dA| |v_i| / |w_i^H v_i|`` to first order (left and right eigenvectors
  ``w_i``, ``v_i``; ``|dA|`` bounded entry by entry as above), twice that allowed;
* ``control.input_output_response`` (scipy RK45) and ``simulate`` (DOP853) each hold
  the error per step of every state below a few ``rtol |x_i| + atol``; the states are
  coupled, so the global error of any one is in units of the largest, the extension
  ``s`` = 20 m: ``100 (rtol max|x| + atol)`` is allowed (the 10 s runs at 1e-10 differ
  by 7e-9 at most, 1/30 of it; RK45 alone errs by 3.3 ``(rtol |s| + atol)`` against a
  1e-13 reference when this was written).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

import crane_lti as cl
from crane_lti.analysis.linearization import equilibrium_residual
from crane_lti.controllers.loops import feedback_loop

H = 1e-6  # python-control's linearize step (NonlinearIOSystem.linearize eps default)
EPS = np.finfo(float).eps
REST = np.array([0.0, 0.0, 0.0, 20.0])  # a guess: the crane at rest, arm level
GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide.md"


@pytest.fixture(scope="module")
def crane():
    """The 4-DOF crane at its stable equilibrium near the rest guess (zero inputs)."""
    model = cl.CraneModel()
    q = cl.solve_equilibrium(model, REST)
    return model, q, cl.linearize(model, q)


# ------------------------------------------------------------------ helpers
def _newton(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.solve(J, r))


def _curvature(jac, z0: np.ndarray, delta: float = 1e-4) -> np.ndarray:
    """``d/dz_j`` of column j of the exact Jacobian ``jac(z)``: the ``d2F/dz_j2`` that
    sets a forward difference's error (central differences of exact Jacobians; their own
    error, ``delta^2`` times the fourth derivative, is far below the tolerance)."""
    n = z0.size
    F2 = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = delta
        F2[:, j] = (jac(z0 + e)[:, j] - jac(z0 - e)[:, j]) / (2.0 * delta)
    return F2


def _fd_tolerance(jac, z0: np.ndarray, model, q) -> np.ndarray:
    """Elementwise bound on the error of python-control's forward difference of ``jac``.

    Truncation ``H/2 |d2F/dz_j2|``, doubled; the step as represented, ``fl(z_j + H) -
    z_j`` differs from the ``H`` python-control divides by (``|z_j|`` up to 20 m);
    rounding of ``F``: a few eps of the gravity (and equal spring) accelerations,
    ``max |M^-1 g-terms|`` = 10 m/s^2 here, over ``H``, 50 eps allowed (5e-9 measured
    in the worst entry, 1.1e-7 allowed).
    """
    A = jac(z0)
    step = np.abs(((z0 + H) - z0) - H) / H
    g_acc = np.abs(np.linalg.solve(model.mass_matrix(q), model.forces(q, 0 * q)["gravity"]))
    return H * np.abs(_curvature(jac, z0)) + np.abs(A) * step[None, :] + 50 * EPS * g_acc.max() / H


def _plant_jacobian(model, fixed_u):
    """Exact ``A(x)`` of the open-loop crane at the inputs ``fixed_u`` (complex step)."""
    return lambda x: cl.linearize(model, x, fixed_u, affine=True).A


def _pairs(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices pairing each eigenvalue of ``a`` with its nearest partner in ``b``."""
    return linear_sum_assignment(np.abs(a[:, None] - b[None, :]))


def _check_eigenvalues(A_fd: np.ndarray, A_exact: np.ndarray, tol_A: np.ndarray, reference):
    """Eigenvalues of ``A_fd`` against those of ``A_exact`` and the toolbox's ``reference``.

    First-order perturbation, entry by entry: ``|d lambda_i| <= |w_i|^T |dA| |v_i| /
    |w_i^H v_i|`` (``w_i``, ``v_i`` left and right eigenvectors) with ``|dA| <= tol_A``;
    twice that allowed for the second-order term (``||dA||^2 / gap``, 1e-8 here).
    """
    lam, vl, vr = scipy.linalg.eig(A_exact, left=True, right=True)
    bound = 2.0 * (np.einsum("ji,jk,ki->i", np.abs(vl), tol_A, np.abs(vr))
                   / np.abs(np.sum(vl.conj() * vr, axis=0)))
    # the toolbox's list is the eigenvalues of the exact matrix: rounding only
    reference = np.asarray(reference, dtype=complex)
    r, c = _pairs(lam, reference)
    np.testing.assert_allclose(reference[c], lam[r], rtol=0, atol=1e-9 * np.abs(lam).max())
    got = np.linalg.eigvals(A_fd)
    r, c = _pairs(lam, got)
    assert np.all(np.abs(got[c] - lam[r]) <= bound[r]), (np.abs(got[c] - lam[r]), bound[r])


# ------------------------------------------------------------------ find_eqpt
def test_find_eqpt_reaches_the_toolbox_equilibrium(crane):
    model, q, lin = crane
    sys = model.to_iosys()
    xe, ue = control.find_eqpt(sys, np.r_[REST, np.zeros(4)], np.zeros(4))
    assert xe is not None
    np.testing.assert_array_equal(ue, 0.0)
    # an equilibrium by the toolbox's own criterion (solve_equilibrium's default rtol)
    res, scale = equilibrium_residual(model, xe[:4])
    assert res < 1e-9 * scale
    assert np.abs(xe[4:]).max() < 1e-20  # rates: the root finder keeps them ~0
    # J = dr/dq = K at zero inputs (the exact stiffness of the linearization)
    tol = 2 * (_newton(lin.K, model.static_residual(xe[:4]))
               + _newton(lin.K, model.static_residual(q))) + 4 * EPS * np.abs(q)
    assert np.all(np.abs(xe[:4] - q) <= tol), (xe[:4] - q, tol)
    cl.linearize(model, xe[:4])  # accepted as an equilibrium (no NotAnEquilibriumError)


def test_find_eqpt_trims_a_pose_like_trim():
    """Hold th2 = 0.3, s = 22 (outputs), free M and F, wave forces zero: ``trim``."""
    model = cl.CraneModel()
    pose = model.to_iosys(outputs=["th2", "s"])
    xt, ut = control.find_eqpt(pose, [0, 0, 0.3, 22.0, 0, 0, 0, 0], np.zeros(4),
                               y0=[0.3, 22.0], iu=[0, 1], ix=[4, 5, 6, 7], idx=[4, 5, 6, 7])
    assert xt is not None
    np.testing.assert_array_equal(ut[:2], 0.0)
    np.testing.assert_array_equal(xt[4:], 0.0)
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    res, scale = equilibrium_residual(model, xt[:4], ut)
    assert res < 1e-9 * scale
    # unknowns z = (q, M, F), equations R = (static residual, th2 - 0.3, s - 22):
    # J = dR/dz = [[K, -S_MF], [e_th2, 0], [e_s, 0]], exact at the trim
    lin = cl.linearize(model, tr.q, tr.u)
    J = np.block([[lin.K, -lin.S[:, 2:]], [np.eye(4)[2:], np.zeros((2, 2))]])

    def R(q, u):
        return np.r_[model.static_residual(q, u), q[2] - 0.3, q[3] - 22.0]

    z_io, z_tr = np.r_[xt[:4], ut[2:]], np.r_[tr.q, tr.u[2:]]
    tol = (2 * (_newton(J, R(xt[:4], ut)) + _newton(J, R(tr.q, tr.u)))
           + 4 * EPS * np.abs(z_tr))
    assert np.all(np.abs(z_io - z_tr) <= tol), (z_io - z_tr, tol)


# ------------------------------------------------------------------ linearize
def test_control_linearize_is_the_exact_linearization_plus_its_truncation_error(crane):
    model, q, lin = crane
    x0 = lin.x0()
    ref = control.linearize(model.to_iosys(), x0, lin.u0, copy_names=True)
    assert list(ref.state_labels) == list(lin.states)
    jac = _plant_jacobian(model, lin.u0)
    tol = _fd_tolerance(jac, x0, model, q)
    dA = ref.A - lin.A
    assert np.all(np.abs(dA) <= tol), np.max(np.abs(dA) - tol)
    # and the difference is python-control's truncation error H/2 d2f/dx2, as predicted
    # (what remains is rounding and the H^2 term: 5e-9 measured, against 4.7e-5 in all)
    pred = H / 2 * _curvature(jac, x0)
    assert f"{np.abs(dA).max():.1e}" == "4.7e-05"
    assert "`eps/2 d2f/dx2`, 4.7e-5 here" in " ".join(GUIDE.read_text().split())
    assert np.abs(dA - pred).max() < 50 * EPS * 10.0 / H
    # B: f is affine in u at fixed x, so the forward difference has no truncation error;
    # at zero inputs the rounding is that of the tiny static residual: 1e-12 of B
    np.testing.assert_allclose(ref.B, lin.B, rtol=0, atol=1e-12 * np.abs(lin.B).max())


@pytest.mark.parametrize("waves,low,high", [(0.0, 1e-3, 3e-3), (5e7, 3e-2, 8e-2)])
def test_control_linearize_b_is_rounding_limited_at_large_inputs(waves, low, high):
    """docs/guide.md: at a trimmed pose (inputs 1e7-5e7 N) the step 1e-6 is 1e-13 of the
    inputs, and B's M column errs by about 0.2 % (0.16 %), with the waves about 5 %
    (5.2 %); the ranges are the doc's "about", the error is rounding."""
    model = cl.CraneModel()
    r = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, u=[waves, waves, 0.0, 0.0])
    lin = cl.linearize(model, r.q, r.u)
    B = control.linearize(model.to_iosys(), lin.x0(), lin.u0).B
    err = np.abs(B - lin.B).max(axis=0) / np.abs(lin.B).max(axis=0)
    assert low < err[2] < high, err
    assert "`M` column errs by about 0.2 %, under the mean wave force 5e7 N by about 5 %" in (
        " ".join(GUIDE.read_text().split()))


# ------------------------------------------------------------------ input_output_response
def _ramp(t):
    """M ramps to 5e6 N m over 2 s and holds, F steps to 1e5 N (kink on the grid)."""
    t = np.asarray(t, dtype=float)
    M = 5e6 * np.clip(t / 2.0, 0.0, 1.0)
    return np.stack([0 * t, 0 * t, M, np.full_like(t, 1e5)], axis=-1)


def test_input_output_response_agrees_with_simulate(crane):
    model, q, lin = crane
    x0, tol = lin.x0(), 1e-10
    T = np.linspace(0.0, 10.0, 501)  # the inputs are piecewise linear on this grid
    resp = control.input_output_response(model.to_iosys(), T, _ramp(T).T, x0,
                                         solve_ivp_kwargs={"rtol": tol, "atol": tol})
    sim = cl.simulate(model, (0.0, 10.0), x0, _ramp, t_eval=T,
                      options=cl.SimOptions(method="DOP853", rtol=tol, atol=tol))
    X = np.hstack([sim.q, sim.qdot])
    np.testing.assert_array_equal(resp.time, sim.t)
    bound = 100 * (tol * np.abs(X).max() + tol)
    assert np.abs(resp.states.T - X).max() <= bound
    assert np.ptp(X[:, 2]) > 1e3 * bound  # the arm moves: 0.039 rad, far above the bound
    np.testing.assert_allclose(resp.inputs.T, sim.u, rtol=1e-15, atol=1e-9)


# ------------------------------------------------------------------ interconnect
def test_state_feedback_iosys_is_the_feedback_in_absolute_signals(crane):
    model, q, _ = crane
    r = cl.trim(model, fixed={"th2": 0.3, "s": 22.0})
    lin = cl.linearize(model, r.q, r.u)  # nonzero operating inputs M, F
    fb = cl.lqr(lin)
    sys = fb.to_iosys()
    assert sys.nstates == 0 and sys.name == "state_feedback"
    assert list(sys.input_labels) == list(model.states)
    assert list(sys.output_labels) == ["M", "F"]
    x = lin.x0() + 0.01 * np.arange(8)
    np.testing.assert_allclose(sys.output(0.0, [], x), fb.control(x)[2:], rtol=1e-14)
    np.testing.assert_allclose(sys.output(0.0, [], lin.x0()), r.u[2:], rtol=1e-15)


def test_interconnect_with_lqr_matches_the_toolbox_closed_loop(crane):
    model, q, lin = crane
    fb = cl.lqr(lin)
    plant = model.to_iosys(outputs=[*model.states, "xP", "yP"])
    loop = control.interconnect([plant, fb.to_iosys()], inplist=["Fw1", "Fw2"],
                                outlist=["xP", "yP", "M", "F"], inputs=["Fw1", "Fw2"],
                                outputs=["xP", "yP", "M", "F"])
    x0 = lin.x0()
    assert np.abs(loop.dynamics(0.0, x0, [0.0, 0.0])).max() < 1e-10  # still the equilibrium
    A_fd = control.linearize(loop, x0, [0.0, 0.0]).A

    def jac(x):  # exact closed-loop Jacobian A(x, u(x)) - B_u(x) K, u(x) = u0 - K (x - x0)
        point = cl.linearize(model, x, fb.control(x), affine=True)
        return point.A - point.B[:, 2:] @ fb.K

    tol = _fd_tolerance(jac, x0, model, q)
    assert np.all(np.abs(A_fd - fb.A_cl) <= tol)
    _check_eigenvalues(A_fd, fb.A_cl, tol, fb.eigenvalues)
    _check_eigenvalues(A_fd, fb.A_cl, tol, feedback_loop(lin, fb).eigen_analysis().eigenvalues)


def test_interconnect_with_lqg_matches_the_toolbox_closed_loop(crane):
    model, q, lin = crane
    meas = ("y1", "th1", "yP")  # yP: a nonlinear output, offset y0 = yP(x0) in to_iosys
    ctrl = cl.lqg(lin, outputs=meas)
    sys = ctrl.to_iosys()
    assert list(sys.state_labels) == [f"{s}_hat" for s in model.states]
    assert list(sys.input_labels) == list(meas) and list(sys.output_labels) == ["M", "F"]
    plant = model.to_iosys(outputs=list(meas) + ["xP"])
    loop = control.interconnect([plant, sys], inplist=["Fw1", "Fw2"],
                                outlist=["xP", "yP", "M", "F"], inputs=["Fw1", "Fw2"],
                                outputs=["xP", "yP", "M", "F"])
    z0 = np.r_[lin.x0(), np.zeros(8)]
    assert np.abs(loop.dynamics(0.0, z0, [0.0, 0.0])).max() < 1e-10
    A_fd = control.linearize(loop, z0, [0.0, 0.0]).A
    Ac, Lg, Cc = (np.asarray(m, dtype=float) for m in (ctrl.controller.A, ctrl.controller.B,
                                                        ctrl.controller.C))

    def jac(z):  # exact: plant at u = u0 + Cc x_hat; estimator Ac x_hat + L (y(x) - y0)
        x, xhat = z[:8], z[8:]
        u = lin.u0.copy()
        u[2:] += Cc @ xhat
        point = cl.linearize(model, x, u, affine=True)
        return np.block([[point.A, point.B[:, 2:] @ Cc],
                         [Lg @ point.output_matrix(list(meas)), Ac]])

    A_exact = ctrl.closed_loop().A
    np.testing.assert_allclose(jac(z0), A_exact, rtol=0, atol=1e-12 * np.abs(A_exact).max())
    tol = _fd_tolerance(jac, z0, model, q)
    assert np.all(np.abs(A_fd - A_exact) <= tol)
    _check_eigenvalues(A_fd, A_exact, tol, ctrl.eigenvalues)  # separation: regulator, observer
    _check_eigenvalues(A_fd, A_exact, tol, feedback_loop(lin, ctrl).eigen_analysis().eigenvalues)


def test_closed_loop_iosys_simulates_like_simulate_closed_loop(crane):
    """The nonlinear closed loop of ``interconnect`` under a wave-force step, against
    ``simulate`` with the same state feedback in the loop (both scipy RK45-class)."""
    model, q, lin = crane
    fb = cl.lqr(lin)
    plant = model.to_iosys()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every output is used: no python-control warning
        loop = control.interconnect([plant, fb.to_iosys()], inplist=["Fw1", "Fw2"],
                                    outlist=list(model.states), inputs=["Fw1", "Fw2"],
                                    outputs=list(model.states))
    tol, T = 1e-10, np.linspace(0.0, 10.0, 201)
    W = np.array([1e5, 5e4])
    resp = control.input_output_response(loop, T, np.repeat(W[:, None], T.size, axis=1),
                                         lin.x0(), solve_ivp_kwargs={"rtol": tol, "atol": tol})
    sim = cl.simulate(model, (0.0, 10.0), lin.x0(), np.r_[W, 0.0, 0.0], controller=fb,
                      t_eval=T, options=cl.SimOptions(method="DOP853", rtol=tol, atol=tol))
    X = np.hstack([sim.q, sim.qdot])
    bound = 100 * (tol * np.abs(X).max() + tol)
    assert np.abs(resp.states.T - X).max() <= bound
    assert np.ptp(X[:, 0]) > 1e3 * bound  # the heave responds, far above the bound
