"""Disturbance (exosystem) models of the wave forces, and the regulator equations.

An :class:`Exosystem` is a continuous-time model of signals that enter the plant at
named inputs (wave forces ``Fw1``, ``Fw2``, or input biases on ``M``, ``F``)::

    dw/dt = S w + G n,    d = H w,    E[n n^T] = intensity (white noise)

Building blocks, combined with :func:`combine`:

* :func:`bias` (``S = 0``): a constant, a random walk when driven by noise;
* :func:`harmonics`: sinusoids at given frequencies (``[[0, w], [-w, 0]]`` blocks);
  the report's forces ``1e8 sin^2(0.1 t + phi)`` are a mean plus a 0.2 rad/s harmonic;
* :func:`shaping_filter`: white noise through a low-order resonator fitted to a
  spectrum by :func:`fit_spectrum` (least squares on the log spectrum).

:func:`regulator_equations` solves ``Pi S = A Pi + B Gamma + E``,
``0 = C Pi + D Gamma + F`` (Francis); the same algebra holds in continuous time
(``dx = A x + B u + E w``, ``dw = S w``) and in discrete time (``x+``, ``w+``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from scipy.integrate import trapezoid

from crane_lti.checks import as_array, as_float, as_int, check_names
from crane_lti.errors import ConvergenceError
from crane_lti.models.geometry import INPUTS
from crane_lti.models.waves import jonswap_spectrum
from crane_lti.params import CraneParams

__all__ = [
    "Exosystem",
    "ShapingFit",
    "bias",
    "combine",
    "fit_spectrum",
    "harmonics",
    "jonswap_force_filter",
    "regulator_equations",
    "shaping_filter",
]


@dataclass(frozen=True, eq=False)
class Exosystem:
    """A linear model of disturbance signals (continuous time).

    Attributes
    ----------
    S : numpy.ndarray, shape (nw, nw)
        Exosystem matrix.
    H : numpy.ndarray, shape (nd, nw)
        Output map to the disturbance signals.
    G : numpy.ndarray, shape (nw, nn)
        Input matrix of the driving white noise.
    intensity : numpy.ndarray, shape (nn, nn)
        Intensity of the white noise (``E[n(t) n(s)^T] = intensity delta(t - s)``).
    signals : tuple of str
        Plant inputs the signals enter (rows of H).
    states : tuple of str
        State names.
    recipe : tuple of dict
        How it was built (for controller files).
    """

    S: np.ndarray
    H: np.ndarray
    G: np.ndarray
    intensity: np.ndarray
    signals: tuple[str, ...]
    states: tuple[str, ...]
    recipe: tuple[dict, ...] = ()

    @property
    def n(self) -> int:
        """Number of exosystem states."""
        return len(self.states)

    def discrete(self, Ts: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact sampling: ``w[k+1] = S_d w[k] + noise``, ``cov noise = Q_d`` (Van Loan).

        Parameters
        ----------
        Ts : float
            Sample period [s].

        Returns
        -------
        S_d, Q_d : numpy.ndarray
        """
        Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        return scipy.linalg.expm(self.S * Ts), van_loan(self.S, self.G @ self.intensity
                                                         @ self.G.T, Ts)


def van_loan(A: np.ndarray, Qc: np.ndarray, Ts: float) -> np.ndarray:
    """Covariance ``int_0^Ts e^{A t} Qc e^{A^T t} dt`` of sampled white noise (Van Loan).

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        State matrix.
    Qc : numpy.ndarray, shape (n, n)
        Noise intensity on the states (``G W G^T``).
    Ts : float
        Sample period [s].
    """
    n = A.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    Mx = np.block([[-A, Qc], [np.zeros((n, n)), A.T]]) * Ts
    E = scipy.linalg.expm(Mx)
    Ad_T = E[n:, n:]
    Qd = Ad_T.T @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def _signals(signals) -> list[str]:

    signals = check_names(signals, INPUTS, "disturbance signal")
    if not signals or len(set(signals)) != len(signals):
        raise ValueError(f"signals must be distinct and non-empty, got {signals}")
    return signals


def _sigmas(value, signals: Sequence[str], what: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (len(signals),))
    return np.array([as_float(v, f"{what}[{s!r}]", low=0.0) for v, s in zip(arr, signals,
                                                                           strict=True)])


def bias(signals: Sequence[str] | str = ("Fw1", "Fw2"), drift=0.0) -> Exosystem:
    """Constant biases (random walks if ``drift > 0``) on named inputs.

    Parameters
    ----------
    signals : str or sequence of str, optional
        Inputs (default ``Fw1, Fw2``; ``M``, ``F`` give input-bias states).
    drift : float or sequence of float, optional
        Random-walk intensity square root [unit / sqrt(s)] per signal (default 0:
        constant; a positive value lets an observer track the bias).

    Returns
    -------
    Exosystem
        States ``<signal>_bias``.
    """
    signals = _signals(signals)
    q = _sigmas(drift, signals, "drift")
    n = len(signals)
    return Exosystem(S=np.zeros((n, n)), H=np.eye(n), G=np.eye(n), intensity=np.diag(q**2),
                     signals=tuple(signals), states=tuple(f"{s}_bias" for s in signals),
                     recipe=({"kind": "bias", "signals": list(signals),
                              "drift": q.tolist()},))


def harmonics(signals: Sequence[str] | str = ("Fw1", "Fw2"), omegas=(0.2,),
              drift=0.0) -> Exosystem:
    """Sinusoids of unknown amplitude and phase at given frequencies on named inputs.

    Each signal and frequency ``w`` has two states ``(c, s)`` with
    ``d/dt (c, s) = (w s, -w c)`` and the signal ``c``.

    Parameters
    ----------
    signals : str or sequence of str, optional
        Inputs (default ``Fw1, Fw2``).
    omegas : sequence of float, optional
        Frequencies [rad/s], > 0 (default 0.2, the report's sin^2 forces).
    drift : float or sequence of float, optional
        Noise intensity square root per signal on both states (default 0).

    Returns
    -------
    Exosystem
        States ``<signal>_c<i>``, ``<signal>_s<i>``.
    """
    signals = _signals(signals)
    om = np.atleast_1d(np.asarray(omegas, dtype=float))
    if om.ndim != 1 or om.size == 0:
        raise ValueError(f"omegas must be a non-empty sequence of frequencies, got {omegas!r}")
    om = np.array([as_float(w, "omegas", low=0.0, low_open=True) for w in om])
    q = _sigmas(drift, signals, "drift")
    blocks, H, names, qs = [], [], [], []
    for j, s in enumerate(signals):
        for i, w in enumerate(om):
            blocks.append(np.array([[0.0, w], [-w, 0.0]]))
            names += [f"{s}_c{i}", f"{s}_s{i}"]
            qs += [q[j], q[j]]
            H.append((j, 2 * (j * len(om) + i)))
    S = scipy.linalg.block_diag(*blocks)
    Hm = np.zeros((len(signals), S.shape[0]))
    for j, col in H:
        Hm[j, col] = 1.0
    return Exosystem(S=S, H=Hm, G=np.eye(S.shape[0]), intensity=np.diag(np.square(qs)),
                     signals=tuple(signals), states=tuple(names),
                     recipe=({"kind": "harmonics", "signals": list(signals),
                              "omegas": om.tolist(), "drift": q.tolist()},))


@dataclass(frozen=True, eq=False)
class ShapingFit:
    """A shaping filter ``G(s) = num(s) / den(s)`` with ``|G(j w)|^2 / pi ~ S(w)``.

    Driven by unit-intensity white noise, the filter's output has the one-sided
    spectrum ``|G(j w)|^2 / pi`` (variance ``int_0^inf S dw``).

    Attributes
    ----------
    num, den : numpy.ndarray
        Polynomial coefficients, highest power first.
    order : int
        2 or 4.
    params : dict
        Gain ``k``, natural frequencies ``omega`` and damping ratios ``zeta``.
    log_rms_error : float
        RMS of the natural-log error over the fitted points.
    """

    num: np.ndarray
    den: np.ndarray
    order: int
    params: dict
    log_rms_error: float

    def spectrum(self, omega) -> np.ndarray:
        """One-sided spectrum ``|G(j w)|^2 / pi`` of the filter driven by unit white noise.

        Parameters
        ----------
        omega : array_like
            Frequencies [rad/s].
        """
        jw = 1j * np.asarray(omega, dtype=float)
        return np.abs(np.polyval(self.num, jw) / np.polyval(self.den, jw)) ** 2 / np.pi


def _model(theta: np.ndarray, order: int):
    k = np.exp(theta[0])
    num = np.array([k, 0.0]) if order == 2 else np.array([k, 0.0, 0.0])
    den = np.array([1.0])
    for i in range(order // 2):
        w, z = np.exp(theta[1 + 2 * i]), np.exp(theta[2 + 2 * i])
        den = np.polymul(den, [1.0, 2 * z * w, w * w])
    return num, den


def _check_fit(theta: np.ndarray, resid: np.ndarray) -> None:
    """Raise :class:`ConvergenceError` unless the fit is finite with positive w, z (stable)."""
    with np.errstate(over="ignore", under="ignore"):
        values = np.exp(theta)
    if not (np.all(np.isfinite(resid)) and np.all(np.isfinite(values)) and np.all(values > 0)):
        raise ConvergenceError("fit_spectrum: the fit is not finite or not stable "
                               f"(log parameters {np.array2string(theta, precision=3)})")


def fit_spectrum(omega, spectrum: np.ndarray | Callable | None = None, order: int = 2, *,
                 floor: float = 1e-3) -> ShapingFit:
    """Fit a resonator shaping filter to a one-sided spectrum by least squares on its log.

    Order 2: ``G(s) = k s / (s^2 + 2 z w0 s + w0^2)``; order 4:
    ``G(s) = k s^2 / ((s^2 + 2 z1 w1 s + w1^2)(s^2 + 2 z2 w2 s + w2^2))``.

    Parameters
    ----------
    omega : array_like
        Frequencies [rad/s], > 0, increasing.
    spectrum : array_like or callable, optional
        ``S(omega)`` sampled at ``omega`` or a function of omega (one-sided, e.g.
        N^2 s/rad for a force); must be >= 0.
    order : int, optional
        2 (default) or 4.
    floor : float, optional
        Points below ``floor * max(S)`` are left out of the log fit (default 1e-3).

    Returns
    -------
    ShapingFit

    Raises
    ------
    ValueError
        Bad frequencies or spectrum, or fewer points than parameters.
    ConvergenceError
        If the least-squares fit fails or ends on non-finite or unstable parameters.
    """
    om = as_array(omega, "omega", real=True).reshape(-1)
    if om.size < 3 or np.any(om <= 0) or np.any(np.diff(om) <= 0):
        raise ValueError("omega must hold at least 3 increasing frequencies > 0 rad/s")
    if spectrum is None:
        raise ValueError("spectrum must be given: sampled values or a callable S(omega)")
    Sv = np.asarray(spectrum(om) if callable(spectrum) else spectrum, dtype=float).reshape(-1)
    if Sv.shape != om.shape:
        raise ValueError(f"spectrum must have shape {om.shape}, got {Sv.shape}")
    if not np.all(np.isfinite(Sv)) or np.any(Sv < 0) or not Sv.max() > 0:
        raise ValueError("spectrum must be finite, >= 0 and not all zero")
    order = as_int(order, "order", low=2, high=4)
    if order == 3:
        raise ValueError("order must be 2 or 4, got 3")
    floor = as_float(floor, "floor", low=0.0, high=1.0, low_open=True, high_open=True)
    keep = Sv > floor * Sv.max()
    if keep.sum() < 2 * order:
        raise ValueError(f"only {keep.sum()} points above the floor; need {2 * order}")
    w_, S_ = om[keep], Sv[keep]
    target = np.log(np.pi * S_)
    wp = float(om[np.argmax(Sv)])
    # variance matching gives the initial gain: for order 2, int |G|^2 dw = pi k^2/(4 z w0)
    var = float(trapezoid(Sv, om))
    if order == 2:
        theta0 = np.array([0.5 * np.log(4 * 0.2 * wp * var), np.log(wp), np.log(0.2)])
    else:
        theta0 = np.array([0.0, np.log(wp * 0.9), np.log(0.3), np.log(wp * 1.1), np.log(0.3)])
        num, den = _model(theta0, 4)
        g = np.abs(np.polyval(num, 1j * wp) / np.polyval(den, 1j * wp)) ** 2
        theta0[0] = 0.5 * np.log(np.pi * Sv.max() / g)

    def resid(theta):
        num, den = _model(theta, order)
        jw = 1j * w_
        return np.log(np.abs(np.polyval(num, jw) / np.polyval(den, jw)) ** 2) - target

    sol = scipy.optimize.least_squares(resid, theta0, method="lm", xtol=1e-12, ftol=1e-12)
    if not sol.success:
        raise ConvergenceError(f"fit_spectrum: least squares failed: {sol.message}")
    _check_fit(sol.x, sol.fun)
    num, den = _model(sol.x, order)
    params = {"k": float(np.exp(sol.x[0])),
              "omega": [float(np.exp(sol.x[1 + 2 * i])) for i in range(order // 2)],
              "zeta": [float(np.exp(sol.x[2 + 2 * i])) for i in range(order // 2)]}
    return ShapingFit(num=num, den=den, order=order, params=params,
                      log_rms_error=float(np.sqrt(np.mean(sol.fun**2))))


def _resonator(omega: float, zeta: float) -> np.ndarray:
    """State matrix of ``s / (s^2 + 2 z w s + w^2)`` in the states ``(w q, dq/dt)``."""
    return np.array([[0.0, omega], [-omega, -2.0 * zeta * omega]])


def _realization(fit: ShapingFit) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A well-scaled state-space realization ``(A, B, C)`` of a fitted shaping filter.

    A cascade of the resonator sections (gain ``k`` at the input of the first, each
    section's ``dq/dt`` driving the next): its structural zeros are exact, so every
    state but the last is absent from ``C``. A diagonal similarity then gives each state
    the output's stationary variance under unit white noise (``C`` is one entry, 1), the
    magnitude a state scaling by the output's size assumes.

    Parameters
    ----------
    fit : ShapingFit
        From :func:`fit_spectrum` (its ``params``: ``k``, ``omega``, ``zeta``).

    Returns
    -------
    A : numpy.ndarray, shape (order, order)
    B : numpy.ndarray, shape (order, 1)
    C : numpy.ndarray, shape (1, order)
    """
    sections = list(zip(fit.params["omega"], fit.params["zeta"], strict=True))
    A = scipy.linalg.block_diag(*(_resonator(w, z) for w, z in sections))
    for i in range(1, len(sections)):
        A[2 * i + 1, 2 * i - 1] = 1.0  # the section's input is the previous dq/dt
    B = np.zeros((A.shape[0], 1))
    B[1, 0] = fit.params["k"]
    C = np.zeros((1, A.shape[0]))
    C[0, -1] = 1.0
    X = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    t = np.sqrt(np.diag(X) / X[-1, -1])
    if not np.all(np.isfinite(t)) or not np.all(t > 0):
        raise ConvergenceError(f"shaping_filter: no stationary covariance (fit {fit.params})")
    return A * t[None, :] / t[:, None], B / t[:, None], C * t[None, :]


def shaping_filter(fit: ShapingFit, signals: Sequence[str] | str = ("Fw1", "Fw2"),
                   scale=1.0) -> Exosystem:
    """Independent copies of a fitted shaping filter, one per signal, as an exosystem.

    Parameters
    ----------
    fit : ShapingFit
        From :func:`fit_spectrum`.
    signals : str or sequence of str, optional
        Inputs (default ``Fw1, Fw2``).
    scale : float or sequence of float, optional
        Factor on each signal (default 1): its spectrum is ``scale^2`` times the fit.

    Returns
    -------
    Exosystem
        States ``<signal>_f<i>``, driven by unit-intensity white noise per signal: a
        cascade of the fit's resonator sections, each state scaled to the stationary
        variance of the (unscaled) output, which is its last state.

    Raises
    ------
    TypeError
        If ``fit`` is not a :class:`ShapingFit`.
    ConvergenceError
        If the filter has no stationary covariance.
    """
    if not isinstance(fit, ShapingFit):
        raise TypeError(f"fit must be a ShapingFit (from fit_spectrum), got {type(fit).__name__}")
    signals = _signals(signals)
    sc = _sigmas(scale, signals, "scale")

    A1, B1, C1 = _realization(fit)
    m = A1.shape[0]
    ns = len(signals)
    S = scipy.linalg.block_diag(*([A1] * ns))
    G = scipy.linalg.block_diag(*([B1] * ns))
    H = scipy.linalg.block_diag(*[c * C1 for c in sc])
    names = tuple(f"{s}_f{i}" for s in signals for i in range(m))
    return Exosystem(S=S, H=H, G=G, intensity=np.eye(ns), signals=tuple(signals),
                     states=names,
                     recipe=({"kind": "shaping_filter", "signals": list(signals),
                              "num": fit.num.tolist(), "den": fit.den.tolist(),
                              "scale": sc.tolist()},))


def combine(*exosystems: Exosystem) -> Exosystem:
    """Sum of exosystems: block-diagonal states, signals added where they coincide.

    Parameters
    ----------
    *exosystems : Exosystem
        The parts (at least one).

    Returns
    -------
    Exosystem
    """
    if not exosystems or not all(isinstance(e, Exosystem) for e in exosystems):
        raise TypeError("combine takes one or more Exosystem")
    signals: list[str] = []
    for e in exosystems:
        signals += [s for s in e.signals if s not in signals]
    S = scipy.linalg.block_diag(*[e.S for e in exosystems])
    G = scipy.linalg.block_diag(*[e.G for e in exosystems])
    W = scipy.linalg.block_diag(*[e.intensity for e in exosystems])
    H = np.zeros((len(signals), S.shape[0]))
    col = 0
    for e in exosystems:
        for i, s in enumerate(e.signals):
            H[signals.index(s), col:col + e.n] += e.H[i]
        col += e.n
    states = tuple(s for e in exosystems for s in e.states)
    if len(set(states)) != len(states):
        raise ValueError(f"exosystem state names repeat: {states}")
    return Exosystem(S=S, H=H, G=G, intensity=W, signals=tuple(signals), states=states,
                     recipe=tuple(r for e in exosystems for r in e.recipe))


def regulator_equations(A, B, E, S, C, D=None, F=None, *, rtol: float = 1e-9):
    """Solve the regulator (Francis) equations for the feedforward ``u = Gamma w + ...``.

    ``Pi S = A Pi + B Gamma + E`` and ``C Pi + D Gamma + F = 0``.

    With ``u = Gamma w + K (Pi w - x)`` the regulated output ``z = C x + D u + F w``
    goes to zero for every exosystem trajectory, for any stabilizing K. The linear
    system is solved in Kronecker form in balanced coordinates (a diagonal similarity
    of the states from :func:`scipy.linalg.matrix_balance` of ``[[A, B], [C, D]]``, one
    of the exosystem from that of ``S``; inputs in SI units next to states such as a
    delayed command would otherwise make it look singular), its rows and columns scaled.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Plant state matrix (continuous or discrete).
    B : array_like, shape (n, m)
        Control input matrix.
    E : array_like, shape (n, nw)
        Exosystem-to-state coupling.
    S : array_like, shape (nw, nw)
        Exosystem matrix.
    C : array_like, shape (p, n)
        Regulated output map.
    D : array_like, shape (p, m), optional
        Regulated output feedthrough (default zero).
    F : array_like, shape (p, nw), optional
        Direct exosystem term in the regulated output (default zero).
    rtol : float, optional
        Largest accepted relative residual (default 1e-9).

    Returns
    -------
    Pi : numpy.ndarray, shape (n, nw)
    Gamma : numpy.ndarray, shape (m, nw)
    residual : float
        Relative residual of both equations.

    Raises
    ------
    ValueError
        Inconsistent shapes, or no unique solution (a transmission zero of
        ``(A, B, C, D)`` at an exosystem eigenvalue, or fewer inputs than outputs).
    """
    A, B, E, S, C = (np.atleast_2d(as_array(v, nm, real=True))
                     for v, nm in ((A, "A"), (B, "B"), (E, "E"), (S, "S"), (C, "C")))
    n, m = B.shape
    nw, p = S.shape[0], C.shape[0]
    D = np.zeros((p, m)) if D is None else np.atleast_2d(as_array(D, "D", real=True))
    F = np.zeros((p, nw)) if F is None else np.atleast_2d(as_array(F, "F", real=True))
    for nm, M, shape in (("A", A, (n, n)), ("E", E, (n, nw)), ("S", S, (nw, nw)),
                         ("C", C, (p, n)), ("D", D, (p, m)), ("F", F, (p, nw))):
        if M.shape != shape:
            raise ValueError(f"{nm} must have shape {shape}, got {M.shape}")
    if m != p:
        raise ValueError(f"the regulator equations need as many inputs as regulated "
                         f"outputs (got {m} inputs, {p} outputs)")
    A0, B0, E0, S0, C0, D0, F0 = A, B, E, S, C, D, F
    # balanced coordinates: x = tx x', u = tu u', z = tu z', w = tw w'
    _, (t, _) = scipy.linalg.matrix_balance(np.block([[A, B], [C, D]]), permute=False,
                                            separate=True)
    tx, tu = t[:n], t[n:]
    _, (tw, _) = scipy.linalg.matrix_balance(S, permute=False, separate=True)
    A = A / tx[:, None] * tx[None, :]
    B = B / tx[:, None] * tu[None, :]
    C = C / tu[:, None] * tx[None, :]
    D = D / tu[:, None] * tu[None, :]
    E = E / tx[:, None] * tw[None, :]
    S = S / tw[:, None] * tw[None, :]
    F = F / tu[:, None] * tw[None, :]
    In, Iw = np.eye(n), np.eye(nw)
    # column-major vec: vec(Pi S) = (S^T kron I) vec Pi, vec(A Pi) = (I kron A) vec Pi
    top = np.hstack([np.kron(S.T, In) - np.kron(Iw, A), -np.kron(Iw, B)])
    bot = np.hstack([np.kron(Iw, C), np.kron(Iw, D)])
    Mx = np.vstack([top, bot])
    rhs = np.concatenate([E.reshape(-1, order="F"), -F.reshape(-1, order="F")])
    cs = np.linalg.norm(Mx, axis=0)
    cs = np.where(cs > 0, cs, 1.0)
    rs = np.linalg.norm(Mx, axis=1)
    rs = np.where(rs > 0, rs, 1.0)
    Ms = Mx / cs[None, :] / rs[:, None]
    cond = np.linalg.cond(Ms)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(
            f"the regulator equations have no unique solution (condition number {cond:.3e}):"
            " the plant has a transmission zero at an exosystem eigenvalue "
            f"{np.round(np.linalg.eigvals(S), 6).tolist()}"
        )
    sol = np.linalg.solve(Ms, rhs / rs) / cs
    Pi = sol[: n * nw].reshape((n, nw), order="F") * tx[:, None] / tw[None, :]
    Gamma = sol[n * nw:].reshape((m, nw), order="F") * tu[:, None] / tw[None, :]
    A, B, E, S, C, D, F = A0, B0, E0, S0, C0, D0, F0
    r1 = Pi @ S - A @ Pi - B @ Gamma - E
    r2 = C @ Pi + D @ Gamma + F
    s1 = max(np.linalg.norm(Pi @ S), np.linalg.norm(A @ Pi), np.linalg.norm(B @ Gamma),
             np.linalg.norm(E), 1e-300)
    s2 = max(np.linalg.norm(C @ Pi), np.linalg.norm(D @ Gamma), np.linalg.norm(F), 1e-300)
    # the second equation is judged against the size of C Pi's terms, C times |Pi|
    s2 = max(s2, np.linalg.norm(C) * np.linalg.norm(Pi))
    res = max(np.linalg.norm(r1) / s1, np.linalg.norm(r2) / s2)
    if not res < rtol:
        raise ConvergenceError(f"regulator equations: relative residual {res:.3e} > {rtol:g}")
    return Pi, Gamma, float(res)


def jonswap_force_filter(params: CraneParams, Hs: float, Tp: float, gamma: float = 3.3,
                         order: int = 2, names: Sequence[str] = ("Fw1", "Fw2")) -> Exosystem:
    """The shaping filter of the hull wave forces of a JONSWAP sea.

    The force spectrum ``(kw^2 + dw^2 w^2) S(w)`` (the buoyancy spring and damper acting
    on the JONSWAP elevation spectrum ``S``) on 400 frequencies in ``[0.2, 5] w_p``,
    fitted by :func:`fit_spectrum` and realized by :func:`shaping_filter`.

    Parameters
    ----------
    params : CraneParams
        The crane's parameters (``kw``, ``dw``).
    Hs : float
        Significant wave height [m], > 0.
    Tp : float
        Peak period [s], > 0.
    gamma : float, optional
        Peak enhancement factor (default 3.3).
    order : {2, 4}, optional
        Order of the fitted filter (default 2).
    names : sequence of str, optional
        The disturbance inputs the filter drives (default ``("Fw1", "Fw2")``).

    Returns
    -------
    Exosystem

    Raises
    ------
    ValueError
        Bad ``Hs``, ``Tp`` or ``order``.
    ConvergenceError
        If the fit fails (the message names ``Hs``, ``Tp``, ``gamma``).
    """
    Hs = as_float(Hs, "Hs", low=0.0, low_open=True)
    Tp = as_float(Tp, "Tp", low=0.0, low_open=True)
    if order not in (2, 4):
        raise ValueError(f"order must be one of 2, 4; got {order!r}")
    wp = 2.0 * math.pi / Tp
    omega = np.linspace(0.2 * wp, 5.0 * wp, 400)
    force = (params.kw**2 + (params.dw * omega) ** 2) * jonswap_spectrum(omega, Hs, Tp, gamma)
    try:
        return shaping_filter(fit_spectrum(omega, force, order), tuple(names))
    except ConvergenceError as exc:
        raise ConvergenceError(f"jonswap_force_filter (Hs {Hs:g} m, Tp {Tp:g} s, gamma "
                               f"{gamma:g}, order {order}): {exc}") from exc

