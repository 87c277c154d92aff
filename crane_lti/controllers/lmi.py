"""State-feedback synthesis by linear matrix inequalities (cvxpy, CLARABEL).

Sign convention: ``u = -K x`` as for :func:`~crane_lti.controllers.lqr`, so with the
LMI variables ``X = X^T > 0`` and ``Y`` the gain is ``K = -Y X^-1`` and
``(A - B K) X + X (A - B K)^T = A X + X A^T + B Y + Y^T B^T``.

* :func:`lmi_decay`: a guaranteed decay rate ``alpha``,
  ``A X + X A^T + B Y + Y^T B^T + 2 alpha X < 0``, i.e. every closed-loop
  eigenvalue has ``Re <= -alpha``. With ``minimize_gain`` (default) also
  ``X >= I`` and ``[[kappa I, Y], [Y^T, X]] >= 0``, minimizing ``kappa``: then
  ``||K_s||_2 <= sqrt(kappa)`` for the gain in scaled units.
* :func:`hinf_state_feedback`: the bounded-real-lemma LMI for the closed loop from
  the disturbances ``w`` (wave forces) to ``z = (performance outputs, weighted
  inputs)``, minimizing ``gamma``; the achieved ``||T_zw||_inf`` is evaluated
  independently on a frequency grid (:func:`peak_gain`) and by a Hamiltonian test.

**Scaling.** The crane's B has entries 1e-10 .. 1e-8 per N or N m: the LMIs are set
up in scaled variables ``x = T_x x_s``, ``u = T_u u_s`` (``T`` = maximum deviations of
:data:`MAX_DEVIATION`: e.g. M in units of 2e7 N m, th2 of 0.05 rad), the wave
forces in units of 1e6 N and the performance outputs in units of their maximum
deviations, so that CLARABEL sees numbers of order one. The H-infinity ``gamma`` is
therefore the dimensionless gain from normalized wave forces to normalized
performance. Gains are returned in SI units. SCS was seen to report "optimal" with
a destabilizing gain, hence CLARABEL and an eigenvalue check after every solve.

**Certificates.** Every solve goes through :func:`~crane_lti.controllers.sdp.solve_certified`:
the solver's point is accepted, at status "optimal" or "optimal_inaccurate" (which of
the two CLARABEL reports depends on the machine's BLAS kernel), only when it meets
every constraint to :data:`~crane_lti.controllers.sdp.CERTIFICATE_RTOL`.
:func:`lmi_decay` poses its LMI at ``alpha + DECAY_BACKOFF max(1, alpha)`` and then
proves the rate at ``alpha`` itself from the returned ``X, Y``
(:func:`decay_certificate`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize_scalar

from crane_lti.checks import as_array, as_bool, as_float, as_int, check_names
from crane_lti.controllers._plant import (
    active_inputs,
    as_plant,
    check_deviations,
    fmt_eigs,
    max_deviation,
)
from crane_lti.controllers.observers import DISTURBANCES
from crane_lti.controllers.sdp import solve_certified
from crane_lti.controllers.statefeedback import (
    ACTUATORS,
    StateFeedback,
    check_stabilizable,
    scale_info,
    scaled,
    unscale_gain,
)
from crane_lti.errors import ConvergenceError

__all__ = ["DECAY_BACKOFF", "HinfStateFeedback", "decay_certificate", "lmi_decay",
           "hinf_state_feedback", "peak_gain", "hamiltonian_bound"]

#: Default performance outputs of the H-infinity design: load height and pitch.
PERFORMANCE: tuple[str, ...] = ("yP", "th1")

#: :func:`lmi_decay` poses its LMI at ``alpha + DECAY_BACKOFF * max(1, alpha)`` and
#: verifies it at ``alpha``. The gain-minimizing design sits on the boundary
#: ``max Re(eig) = -alpha``, and CLARABEL's point meets the LMI only to its accuracy:
#: up to 9e-6 in the LMI's units on the crane (``||X||`` up to 6e4, relative residual
#: 7e-11), which is up to 4e-6 1/s in the decay rate, on one side or the other
#: depending on the BLAS kernel. With ``X >= I`` the back-off leaves the LMI at
#: ``alpha`` a slack of at least ``2 DECAY_BACKOFF``, twice the largest residual seen.
DECAY_BACKOFF: float = 1e-5


def sym(M):
    return 0.5 * (M + M.T)


def gain_problem(cons: list, X, Y, minimize_gain: bool):
    """The LMI problem on ``cons``, minimizing ``kappa`` with ``[[kappa I, Y], [Y^T, X]] >= 0``.

    Without ``minimize_gain`` a feasibility problem (``kappa`` is None). Appends to ``cons``.
    """
    import cvxpy as cp

    if not minimize_gain:
        return cp.Problem(cp.Minimize(0), cons), None
    m = Y.shape[0]
    kappa = cp.Variable()
    cons.append(sym(cp.bmat([[kappa * np.eye(m), Y], [Y.T, X]])) >> 0)
    return cp.Problem(cp.Minimize(kappa), cons), kappa


def lmi_gain(X, Y) -> tuple[np.ndarray, np.ndarray]:
    """The solved ``X`` (symmetrized) and the scaled gain ``K_s = -Y X^-1``."""
    Xv = 0.5 * (X.value + X.value.T)
    return Xv, -np.linalg.solve(Xv, Y.value.T).T


def lyapunov_si(Xv: np.ndarray, Tx: np.ndarray) -> np.ndarray:
    """``P = X^-1`` in SI units from the scaled ``X``."""
    return np.linalg.inv(Xv) / np.outer(Tx, Tx)


def decay_certificate(A: np.ndarray, B: np.ndarray, X: np.ndarray, Y: np.ndarray,
                      alpha: float) -> float:
    """The decay rate that an LMI point ``(X, Y)`` proves for ``K = -Y X^-1``.

    With ``M = A X + B Y + (A X + B Y)^T + 2 alpha X`` and ``mu`` its largest
    eigenvalue plus the rounding bound of evaluating it (``n eps`` times the sizes of
    its terms), every eigenvalue ``lambda`` of ``A - B K`` (left eigenvector ``w``)
    has ``2 (Re lambda + alpha) w^* X w = w^* M w <= mu |w|^2``, so
    ``Re lambda <= -alpha + mu / (2 lambda_max(X))`` when ``mu <= 0`` and
    ``<= -alpha + mu / (2 lambda_min(X))`` otherwise.

    Parameters
    ----------
    A, B : numpy.ndarray
        State and input matrices (scaled units of the LMI).
    X, Y : numpy.ndarray
        The point (``X`` symmetric positive definite).
    alpha : float
        The decay rate the inequality is evaluated at [1/s].

    Returns
    -------
    float
        The proven rate (``>= alpha`` exactly when the decay LMI at ``alpha`` holds
        with ``X > 0``); ``-inf`` if ``X`` is not positive definite.
    """
    X = 0.5 * (X + X.T)
    lam_x = np.linalg.eigvalsh(X)
    if not lam_x[0] > 0:
        return -math.inf
    AX = A @ X + B @ Y
    M = AX + AX.T + 2 * alpha * X
    rounding = X.shape[0] * np.finfo(float).eps * (
        2 * np.linalg.norm(A @ X, 2) + 2 * np.linalg.norm(B @ Y, 2) + 2 * alpha * lam_x[-1])
    mu = float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1]) + rounding
    return alpha - mu / (2 * (lam_x[-1] if mu <= 0 else lam_x[0]))


def lmi_decay(
    lin,
    alpha: float,
    inputs: Sequence[str] | str | None = None,
    *,
    minimize_gain: bool = True,
    margin: float = 1e-6,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
    solver: str = "CLARABEL",
    solver_options: Mapping | None = None,
) -> StateFeedback:
    """State feedback with a guaranteed decay rate: ``Re(eig(A - B K)) <= -alpha``.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    alpha : float
        Decay rate [1/s], >= 0.
    inputs : str or sequence of str, optional
        Actuated inputs (default as in :func:`lqr`).
    minimize_gain : bool, optional
        Normalize ``X >= I`` and minimize the bound ``kappa`` on the squared scaled
        gain (default). If False, only feasibility with ``X >= I`` is asked for and
        the gain can be large.
    margin : float, optional
        The strict inequality is imposed as ``<= -margin I`` (scaled units), in
        (0, 1e-2]. The LMI is posed at ``alpha + DECAY_BACKOFF max(1, alpha)``
        (:data:`DECAY_BACKOFF`, 1e-5) so that the rate ``alpha`` itself is proven
        despite the solver's residual.
    max_states, max_inputs : mapping, optional
        Maximum-deviation overrides for the scaling.
    solver : str, optional
        cvxpy solver (default ``"CLARABEL"``).
    solver_options : mapping, optional
        Keyword arguments for ``problem.solve``.

    Returns
    -------
    StateFeedback
        ``method="lmi-decay"``; ``P = X^-1`` in SI units is a Lyapunov matrix of the
        closed loop (``A_cl^T P + P A_cl + 2 alpha P <= 0``); ``info`` holds ``alpha``,
        ``kappa`` (bound on the squared scaled gain), ``scaled_gain_norm``,
        ``solve_time`` [s], ``status`` ("optimal" or "optimal_inaccurate"),
        ``certificate_residual`` (the largest relative constraint residual) and
        ``certified_alpha`` (the rate the returned ``X, Y`` prove, ``>= alpha``).

    Raises
    ------
    ValueError
        Bad ``alpha``, unknown names, a plant that is not stabilizable.
    InfeasibleError
        The solver finds the LMI infeasible (``alpha`` not achievable).
    ConvergenceError
        Any other status, a point that fails the certificate
        (:func:`~crane_lti.controllers.sdp.solve_certified`) or does not prove the rate
        ``alpha``, or a closed loop that misses it.
    """
    import cvxpy as cp

    alpha = as_float(alpha, "alpha", low=0.0)
    minimize_gain = as_bool(minimize_gain, "minimize_gain")
    margin = as_float(margin, "margin", low=0.0, low_open=True, high=1e-2)
    plant = as_plant(lin)
    names = active_inputs(plant, inputs, ACTUATORS)
    max_states = check_deviations(max_states, plant.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    Tx, Tu, As, Bs = scaled(plant, names, max_states, max_inputs)
    check_stabilizable(As, Bs, names, full=False)
    n, m = Bs.shape
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    lyap = As @ X + Bs @ Y
    posed = alpha + DECAY_BACKOFF * max(1.0, alpha)
    cons = [X >> np.eye(n), sym(lyap + lyap.T + 2 * posed * X) << -margin * np.eye(n)]
    problem, kappa = gain_problem(cons, X, Y, minimize_gain)
    what = f"lmi_decay(alpha={alpha:g})"
    run = solve_certified(problem, solver, solver_options, what)
    Xv, Ks = lmi_gain(X, Y)
    certified = decay_certificate(As, Bs, Xv, Y.value, alpha)
    if not certified >= alpha:
        raise ConvergenceError(
            f"{what}: solver {solver} returned status {run.status!r} but its X, Y prove "
            f"only the decay rate {certified:.8g} < alpha = {alpha:g} (the decay LMI at "
            f"alpha is violated; certificate residual {run.residual:.3g})")
    K, eigs = unscale_gain(plant, names, Ks, Tx, Tu)
    tol = 1e-6 * max(1.0, alpha)
    if not eigs.real.max() <= -alpha + tol:
        raise ConvergenceError(
            f"lmi_decay: solver {solver} reported {run.status!r} but the closed loop has max "
            f"Re(eig) = {eigs.real.max():.6g} > -alpha = {-alpha:g}: {fmt_eigs(eigs)}"
        )
    P = lyapunov_si(Xv, Tx)
    info = {
        "alpha": alpha, "kappa": None if kappa is None else float(kappa.value),
        "scaled_gain_norm": float(np.linalg.norm(Ks, 2)), "solve_time": run.solve_time,
        "status": run.status, "solver": solver, "certificate_residual": run.residual,
        "certified_alpha": certified,
        **scale_info(plant.states, names, Tx, Tu),
    }
    return StateFeedback(K=K, inputs=tuple(names), states=plant.states, eigenvalues=eigs,
                         P=P, Q=None, R=None, method="lmi-decay", plant=plant, info=info)


def _frequency_grid(A: np.ndarray, n_points: int) -> np.ndarray:
    lam = np.abs(np.linalg.eigvals(A))
    lam = lam[lam > 0]
    lo = (lam.min() if lam.size else 1.0) / 100.0
    hi = (lam.max() if lam.size else 1.0) * 100.0
    return np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), n_points)])


def _sigma_max(A, B, C, D, w: np.ndarray) -> np.ndarray:
    """Largest singular value of C (jwI - A)^-1 B + D on a grid, vectorized."""
    n = A.shape[0]
    Z = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
    G = C[None] @ np.linalg.solve(Z, np.broadcast_to(B, (w.size,) + B.shape)) + D[None]
    return np.linalg.svd(G, compute_uv=False)[:, 0]


def peak_gain(sys, omega=None, *, n_points: int = 2000) -> tuple[float, float]:
    """Peak of the largest singular value over frequency: the H-infinity norm estimate.

    Evaluated on a logarithmic grid (vectorized over frequencies, including 0) and
    refined by a bounded scalar search around the grid maximum. A lower bound of the
    true norm, accurate to the refinement tolerance; no bisection. The H-infinity norm
    exists for asymptotically stable systems only: for a system with an eigenvalue
    on or right of the imaginary axis the result is ``inf``.

    Parameters
    ----------
    sys : control.StateSpace or tuple
        Continuous-time system, or its matrices ``(A, B, C, D)``.
    omega : array_like, optional
        Frequencies [rad/s], finite and >= 0 (default: ``n_points`` log-spaced points
        from 1/100 of the smallest to 100 times the largest eigenvalue magnitude, and 0).
    n_points : int, optional
        Grid size when ``omega`` is not given, in [2, 100000].

    Returns
    -------
    peak : float
        ``max_w sigma_max(G(jw))``; ``inf`` if the system is not asymptotically stable.
    omega_peak : float
        Frequency of the peak [rad/s]; for an unstable or marginal system, the
        ``|imag|`` of its rightmost eigenvalue.

    Raises
    ------
    ValueError
        Bad ``n_points`` or ``omega``, or non-finite matrices of mismatched shapes.
    """

    n_points = as_int(n_points, "n_points", low=2, high=100_000)
    if isinstance(sys, tuple):
        A, B, C, D = (np.atleast_2d(as_array(v, name, real=True))
                      for v, name in zip(sys, "ABCD", strict=True))
    else:
        A, B, C, D = (np.asarray(v, dtype=float) for v in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or \
            D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(f"peak_gain: matrices of mismatched shapes A {A.shape}, B {B.shape}, "
                         f"C {C.shape}, D {D.shape}")
    ev = np.linalg.eigvals(A) if n else np.zeros(0)
    if ev.size and not ev.real.max() < -1e-12 * max(1.0, float(np.abs(ev).max())):
        return math.inf, float(abs(ev[np.argmax(ev.real)].imag))
    if omega is None:
        w = _frequency_grid(A, n_points)
    else:
        w = as_array(omega, "omega", real=True).ravel()
        if w.size == 0 or np.any(w < 0) or w.size > 100_000:
            raise ValueError(f"omega must be 1 to 100000 frequencies >= 0 rad/s, got {w.size} "
                             f"values, min {w.min() if w.size else 'none'}")
    s = _sigma_max(A, B, C, D, w)
    k = int(np.argmax(s))
    peak, wpk = float(s[k]), float(w[k])
    lo, hi = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -_sigma_max(A, B, C, D, np.array([x]))[0],
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if -res.fun > peak:
            peak, wpk = float(-res.fun), float(res.x)
    return peak, wpk


def hamiltonian_bound(A, B, C, gamma: float, rtol: float = 1e-8) -> bool:
    """True if ``||C (sI - A)^-1 B||_inf < gamma`` for stable A (Hamiltonian test).

    The Hamiltonian ``[[A, B B^T / gamma^2], [-C^T C, -A^T]]`` has no eigenvalue on
    the imaginary axis exactly when the norm is below ``gamma`` (D = 0).

    Parameters
    ----------
    A, B, C : array_like
        Matrices of a stable, strictly proper system.
    gamma : float
        Candidate bound, > 0.
    rtol : float, optional
        Real parts below ``rtol`` times the largest eigenvalue magnitude count as zero,
        in (0, 1e-2].
    """
    gamma = as_float(gamma, "gamma", low=0.0, low_open=True)
    rtol = as_float(rtol, "rtol", low=0.0, low_open=True, high=1e-2)
    A, B, C = (np.asarray(v, dtype=float) for v in (A, B, C))
    H = np.block([[A, B @ B.T / gamma**2], [-C.T @ C, -A.T]])
    ev = np.linalg.eigvals(H)
    return bool(np.all(np.abs(ev.real) > rtol * max(1.0, np.abs(ev).max())))


@dataclass(frozen=True, repr=False, eq=False)
class HinfStateFeedback(StateFeedback):
    """An H-infinity state feedback with the achieved gain from w to z.

    It has every attribute of :class:`StateFeedback` (``K``, ``inputs``, ``states``,
    ``eigenvalues``, ``P`` = ``X^-1`` in SI, ``Q`` and ``R`` (None), ``method`` =
    ``"hinf"``, ``plant``, ``info``) and those below.

    Attributes
    ----------
    gamma : float
        The LMI's bound on ``||T_zw||_inf`` (scaled, dimensionless).
    peak : float
        ``||T_zw||_inf`` evaluated on a frequency grid (:func:`peak_gain`).
    peak_frequency : float
        Where the peak is [rad/s].
    disturbances : tuple of str
        The inputs ``w``.
    performance : tuple of str
        The outputs in ``z`` (followed by the weighted actuated inputs).
    input_weight : float
        Weight of the scaled inputs in ``z``.
    performance_scale : numpy.ndarray
        Maximum deviations dividing the performance outputs.
    disturbance_scale : numpy.ndarray
        Units of the disturbances (their maximum values).
    """

    gamma: float = float("nan")
    peak: float = float("nan")
    peak_frequency: float = float("nan")
    disturbances: tuple[str, ...] = ()
    performance: tuple[str, ...] = ()
    input_weight: float = 1.0
    performance_scale: np.ndarray | None = None
    disturbance_scale: np.ndarray | None = None

    def __repr__(self) -> str:
        return (f"HinfStateFeedback(w={self.disturbances} -> z={self.performance}, "
                f"gamma={self.gamma:.6g}, peak={self.peak:.6g})")

    def performance_loop(self, name: str = "T_zw"):
        """The scaled closed loop from normalized ``w`` to normalized ``z``.

        Parameters
        ----------
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
            Inputs ``w`` (in units of ``disturbance_scale``); outputs the performance
            outputs (in units of ``performance_scale``) and ``<input>_weighted``
            (``input_weight * u / u_max``); states in SI. Its H-infinity norm is
            ``peak`` <= ``gamma``.
        """

        p = self.plant
        Cz = p.C(list(self.performance)) / self.performance_scale[:, None]
        Tu = np.array([self.info["input_scale"][i] for i in self.inputs])
        Cu = -self.input_weight * self.K / Tu[:, None]
        Bw = p.B[:, p.input_columns(self.disturbances)] * self.disturbance_scale[None, :]
        C = np.vstack([Cz, Cu])
        outs = list(self.performance) + [f"{i}_weighted" for i in self.inputs]
        return control.ss(self.A_cl, Bw, C, np.zeros((C.shape[0], Bw.shape[1])),
                          states=list(self.states), inputs=list(self.disturbances),
                          outputs=outs, name=name)


def hinf_state_feedback(
    lin,
    disturbances: Sequence[str] | str = DISTURBANCES,
    performance: Sequence[str] | str = PERFORMANCE,
    inputs: Sequence[str] | str | None = None,
    *,
    input_weight: float = 1.0,
    margin: float = 1e-7,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
    max_outputs: Mapping[str, float] | None = None,
    solver: str = "CLARABEL",
    solver_options: Mapping | None = None,
) -> HinfStateFeedback:
    """H-infinity state feedback from the wave forces to a performance output.

    Minimizes ``gamma`` subject to the bounded-real-lemma LMI (``X > 0``)::

        [[A X + X A^T + B Y + Y^T B^T,  B_w,     (C_z X + D_zu Y)^T],
         [B_w^T,                        -gamma I, 0                 ],
         [C_z X + D_zu Y,               0,        -gamma I          ]] < 0

    with ``z = (y_perf / y_max, input_weight * u / u_max)`` and ``w = d / d_max``,
    and returns ``K = -Y X^-1``. The achieved norm is evaluated independently
    (:func:`peak_gain` on the closed loop, and :func:`hamiltonian_bound`).

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    disturbances : str or sequence of str, optional
        Inputs ``w`` (default ``Fw1, Fw2``), scaled by their maximum values (1e6 N).
    performance : str or sequence of str, optional
        Outputs in ``z`` (default ``yP, th1``), scaled by their maximum deviations.
    inputs : str or sequence of str, optional
        Actuated inputs (default as in :func:`lqr`).
    input_weight : float, optional
        Weight of the scaled inputs in ``z`` (> 0; makes the problem regular).
    margin : float, optional
        The strict inequality is imposed as ``<= -margin I``, in (0, 1e-2].
    max_states, max_inputs, max_outputs : mapping, optional
        Maximum-deviation overrides for states, actuated inputs, and for the
        disturbances and performance outputs.
    solver : str, optional
        cvxpy solver (default ``"CLARABEL"``).
    solver_options : mapping, optional
        Keyword arguments for ``problem.solve``.

    Returns
    -------
    HinfStateFeedback
        ``method="hinf"``, ``gamma``, ``peak`` (grid), ``info["solve_time"]``,
        ``info["status"]``, ``info["certificate_residual"]``,
        ``info["hamiltonian_ok"]`` (norm below ``gamma (1 + 1e-4)``),
        ``info["open_loop_peak"]`` (the same norm with ``K = 0``).

    Raises
    ------
    ValueError
        Unknown or overlapping names, bad weights, unstabilizable plant.
    ConvergenceError
        If the solver status is neither "optimal" nor "optimal_inaccurate", its point
        fails the certificate (:func:`~crane_lti.controllers.sdp.solve_certified`), the
        closed loop is not stable, or the evaluated norm exceeds ``gamma`` by more than
        1e-4 (relative).
    """
    import cvxpy as cp

    plant = as_plant(lin)
    names = active_inputs(plant, inputs, ACTUATORS)
    disturbances = check_names(disturbances, plant.inputs, "disturbance input")
    plant.input_columns(disturbances, "disturbance input")
    if set(disturbances) & set(names):
        raise ValueError(f"an input cannot be both actuated and a disturbance: "
                         f"{sorted(set(disturbances) & set(names))}")
    performance = check_names(performance, plant.output_names, "performance output")
    input_weight = as_float(input_weight, "input_weight", low=0.0, low_open=True)
    margin = as_float(margin, "margin", low=0.0, low_open=True, high=1e-2)
    max_states = check_deviations(max_states, plant.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    max_outputs = check_deviations(max_outputs, list(disturbances) + list(performance),
                                   "max_outputs")
    Tx, Tu, As, Bs = scaled(plant, names, max_states, max_inputs)
    check_stabilizable(As, Bs, names, full=False)
    Tw = np.array([max_deviation(d, max_outputs) for d in disturbances])
    Tz = np.array([max_deviation(o, max_outputs) for o in performance])
    Bw = plant.B[:, plant.input_columns(disturbances)] * Tw[None, :] / Tx[:, None]
    Cp = plant.C(performance) * Tx[None, :] / Tz[:, None]
    n, m = Bs.shape
    q, p = Bw.shape[1], Cp.shape[0]
    Cz = np.vstack([Cp, np.zeros((m, n))])
    Dzu = np.vstack([np.zeros((p, m)), input_weight * np.eye(m)])
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    gamma = cp.Variable()
    L = As @ X + Bs @ Y
    Z = Cz @ X + Dzu @ Y
    big = cp.bmat([
        [L + L.T, Bw, Z.T],
        [Bw.T, -gamma * np.eye(q), np.zeros((q, p + m))],
        [Z, np.zeros((p + m, q)), -gamma * np.eye(p + m)],
    ])
    N = n + q + p + m
    cons = [X >> margin * np.eye(n), sym(big) << -margin * np.eye(N)]
    problem = cp.Problem(cp.Minimize(gamma), cons)
    run = solve_certified(problem, solver, solver_options, "hinf_state_feedback")
    Xv, Ks = lmi_gain(X, Y)
    K, eigs = unscale_gain(plant, names, Ks, Tx, Tu)
    if not eigs.real.max() < 0:
        raise ConvergenceError(f"hinf_state_feedback: solver {solver} reported "
                               f"{run.status!r} but the closed loop is unstable: "
                               f"{fmt_eigs(eigs)}")
    g = float(gamma.value)
    Acl_s = As - Bs @ Ks
    Ccl_s = Cz - Dzu @ Ks
    peak, wpk = peak_gain((Acl_s, Bw, Ccl_s, np.zeros((p + m, q))))
    ham = hamiltonian_bound(Acl_s, Bw, Ccl_s, g * (1 + 1e-4))
    if peak > g * (1 + 1e-4) or not ham:
        raise ConvergenceError(f"hinf_state_feedback: achieved norm {peak:.6g} exceeds the "
                               f"LMI bound gamma = {g:.6g}")
    P = lyapunov_si(Xv, Tx)
    open_peak, _ = peak_gain((As, Bw, Cz, np.zeros((p + m, q))))
    info = {
        "open_loop_peak": open_peak, "solve_time": run.solve_time, "status": run.status,
        "solver": solver, "certificate_residual": run.residual,
        "hamiltonian_ok": ham, "scaled_gain_norm": float(np.linalg.norm(Ks, 2)),
        **scale_info(plant.states, names, Tx, Tu),
    }
    return HinfStateFeedback(
        K=K, inputs=tuple(names), states=plant.states, eigenvalues=eigs, P=P, Q=None,
        R=None, method="hinf", plant=plant, info=info, gamma=g, peak=peak,
        peak_frequency=wpk, disturbances=tuple(disturbances), performance=tuple(performance),
        input_weight=input_weight, performance_scale=Tz, disturbance_scale=Tw,
    )
