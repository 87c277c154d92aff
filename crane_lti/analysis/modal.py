"""Modal analysis of a linearized crane (report section 2.2c, d): eigenvalues and modes.

Everything here works on a :class:`~crane_lti.analysis.linearization.LinearModel`
``M dqdd + D dqd + K dq = S du`` and returns quiet result objects (data with names, a
readable ``repr`` and, where it makes sense, a ``.plot()``):

* :func:`eigen_analysis` -- eigenvalues of the state matrix ``A`` with natural
  frequency ``wn = |lambda|``, damping ratio ``zeta = -Re(lambda) / |lambda|``, a
  stability verdict and the damped mode shapes (eigenvectors of ``A``) (2.2c);
* :func:`undamped_modes` -- the generalized symmetric problem
  ``K phi = w^2 M phi`` (:func:`scipy.linalg.eigh`) (2.2d);
Frequency responses, asymptotes and sensitivities (2.2e-h) live in
:mod:`crane_lti.analysis.frequency` (importable from here too):

* :func:`frf` -- ``H(jw) = C_q G + jw C_v G``, ``G = (K - w^2 M + jw D)^-1 S``, from any
  inputs to any outputs of :meth:`CraneModel.output_names`, damped or undamped
  (``D = 0``), one batched solve over the whole frequency grid (2.2e);
* :func:`asymptotes` -- exact low- and high-frequency asymptotes from the leading
  nonzero term of the series of ``H(s)`` about ``s = 0`` and ``s = infinity`` (2.2g);
* :func:`frequency_sensitivities` -- ``d omega_i / d p`` by first-order eigenvalue
  perturbation of the undamped problem (2.2h).

Conventions
-----------
Eigenvalues of ``A`` are sorted by increasing natural frequency, the member of a
complex-conjugate pair with positive imaginary part first (the report lists them in
decreasing order). Mode shapes are columns, normalized to ``max |phi_k| = 1`` with the
largest-magnitude entry made real and positive, so a shape is unique (the report's
shapes agree up to a sign). Undamped modes are sorted by increasing frequency.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import as_float, as_int
from crane_lti.models.nonlinear import CraneModel

__all__ = [
    "EigenAnalysis",
    "DiscreteEigenAnalysis",
    "UndampedModes",
    "eigen_analysis",
    "undamped_modes",
    "MODE_BODIES",
    "body_mass_matrices",
    "energy_shares",
]

# ---------------------------------------------------------------------------- helpers
def check_linear_model(lin, state_space: bool = False):
    if state_space and isinstance(lin, control.StateSpace):
        state_space_dt(lin)
        return lin
    if not isinstance(lin, LinearModel):
        also = " or a named control.StateSpace (e.g. a closed loop)" if state_space else ""
        raise TypeError(
            f"expected a LinearModel (from crane_lti.analysis.linearization.linearize){also}, got "
            f"{type(lin).__name__}"
        )
    return lin


def state_space_dt(sys) -> float:
    """Sample period of a StateSpace: 0 for continuous time, ``dt > 0`` for discrete."""
    if control.isctime(sys, strict=True):
        return 0.0
    dt = sys.dt
    if isinstance(dt, bool) or not (isinstance(dt, int | float) and dt > 0):
        raise ValueError(f"a discrete-time StateSpace needs a numeric sample period dt > 0, "
                         f"got dt = {dt!r}")
    return float(dt)


def _normalize_columns(V: np.ndarray) -> np.ndarray:
    """Scale each column so that its largest-magnitude entry is exactly +1."""
    V = np.array(V, copy=True)
    k = np.argmax(np.abs(V), axis=0)
    cols = np.arange(V.shape[1])
    V = V / V[k, cols][None, :]
    V[k, cols] = 1.0  # exactly, also for complex columns
    return V


#: Bodies by which a mode is labelled: the share of the mode's kinetic energy each one
#: carries (the load point moves with the rod).
MODE_BODIES: tuple[str, ...] = ("boat", "arm", "rod+load")


def body_mass_matrices(model, q) -> np.ndarray | None:
    """Mass matrix of each body of :data:`MODE_BODIES` at ``q``; they sum to ``M(q)``.

    Parameters
    ----------
    model : CraneModel or other SecondOrderSystem
        The model; a model without the crane's kinematics (e.g. a ``LinearPlant``)
        gives None.
    q : array_like, shape (n,)
        Coordinates of the model.

    Returns
    -------
    numpy.ndarray, shape (3, n, n), or None
        ``T_b = 1/2 qd^T M_b qd`` is the kinetic energy of body b.
    """
    if not isinstance(model, CraneModel):
        return None
    p = model.params
    qf = np.asarray(model.full_coordinates(np.asarray(q, dtype=float)), dtype=float)
    J = model.kin.jacobians(qf, ["CM1", "CM2", "CM3", "P"])
    free = [("y1", "th1", "th2", "s").index(c) for c in model.coords]

    def point(k: int, m: float) -> np.ndarray:
        return m * J[k].T @ J[k]

    def rot(idx: int, inertia: float) -> np.ndarray:
        out = np.zeros((4, 4))
        out[idx, idx] = inertia
        return out

    full = np.array([
        point(0, p.m1) + rot(1, p.J1),
        point(1, p.m2) + rot(2, p.J2),
        point(2, p.m3) + point(3, p.mL) + rot(2, p.J3),
    ])
    return full[:, free][:, :, free]


def energy_shares(body_mass: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """Share of each mode's kinetic energy carried by each body.

    Parameters
    ----------
    body_mass : numpy.ndarray, shape (3, n, n)
        From :func:`body_mass_matrices`.
    shapes : numpy.ndarray, shape (n, n_modes)
        Mode shapes as columns (complex allowed: ``Re(phi^H M_b phi)``).

    Returns
    -------
    numpy.ndarray, shape (3, n_modes)
        Columns sum to 1.
    """
    t = np.real(np.einsum("ai,bac,ci->bi", np.conj(shapes), body_mass, shapes))
    return t / t.sum(axis=0, keepdims=True)


def dominant_coords(shapes: np.ndarray, coords: Sequence[str],
              shares: np.ndarray | None = None) -> tuple[str, ...]:
    if shares is not None:
        return tuple(MODE_BODIES[i] for i in np.argmax(shares, axis=0))
    return tuple(coords[i] for i in np.argmax(np.abs(shapes), axis=0))


#: Most frequencies of one response (memory: a batched solve per frequency).
MAX_FREQUENCIES = 1_000_000


def _shares_of(lin, shapes: np.ndarray) -> np.ndarray | None:
    mb = body_mass_matrices(lin.model, lin.q0)
    return None if mb is None else energy_shares(mb, shapes)


def check_frequencies(w) -> np.ndarray:
    try:
        w = np.asarray(w, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"frequencies must be real numbers in rad/s, got {w!r}") from None
    if w.ndim == 0:
        w = w[None]
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"frequencies must be a non-empty 1-D array, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("frequencies contain NaN or inf")
    if w.size > MAX_FREQUENCIES:
        raise ValueError(f"frequencies: {w.size} values, at most {MAX_FREQUENCIES} are accepted")
    if np.any(w <= 0):
        raise ValueError(
            f"frequencies must be > 0 rad/s (use asymptotes() for the static gain), "
            f"got min {w.min()!r}"
        )
    return w


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    cols = list(zip(header, *rows, strict=True))
    widths = [max(len(c) for c in col) for col in cols]
    line = "  ".join(h.rjust(wd) for h, wd in zip(header, widths, strict=True))
    sep = "  ".join("-" * wd for wd in widths)
    body = ["  ".join(c.rjust(wd) for c, wd in zip(r, widths, strict=True)) for r in rows]
    return "\n".join([line, sep, *body])


def _fmt_complex(z: complex, digits: int = 4) -> str:
    sign = "+" if z.imag >= 0 else "-"
    return f"{z.real:.{digits}f} {sign} {abs(z.imag):.{digits}f}i"


# ---------------------------------------------------------------------- eigenvalues
@dataclass(frozen=True, eq=False)
class EigenAnalysis:
    """Eigenvalues of the state matrix, with frequency, damping and mode shapes.

    Unpacks like ``eigenvalues, wn, zeta = result``.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (2n,), complex
        Eigenvalues of ``A`` [1/s], sorted by increasing ``wn``, positive imaginary
        part first within a conjugate pair.
    wn : numpy.ndarray, shape (2n,)
        Natural frequencies ``|lambda|`` [rad/s].
    zeta : numpy.ndarray, shape (2n,)
        Damping ratios ``-Re(lambda) / |lambda|`` (NaN for ``lambda = 0``).
    shapes : numpy.ndarray, shape (n, 2n), complex
        Damped mode shapes: the coordinate part of each eigenvector of ``A``, scaled so
        that its largest-magnitude entry is ``1``.
    coords : tuple of str
        Coordinate names (rows of ``shapes``).
    stable : bool
        True if every eigenvalue has ``Re(lambda) < -tol`` (asymptotically stable).
    stability : str
        ``"asymptotically stable"``, ``"marginal (linearization inconclusive)"`` or
        ``"unstable"``.
    tol : float
        Tolerance on ``Re(lambda)`` used for the verdict.
    energy_shares : numpy.ndarray or None, shape (3, 2n)
        Share of each mode's kinetic energy carried by the boat, the arm and the rod
        with the load (:data:`MODE_BODIES`); None for a model without the crane's
        kinematics.
    labels : tuple of str or None
        What each eigenvalue is, given by the caller (e.g. the physical labels of a
        closed loop's poles, :func:`crane_lti.controllers.flags.pole_labels`); when
        given, :attr:`dominant` returns them.
    notes : tuple of str or None
        A note per eigenvalue (e.g. ``"zeta < 0.1"``, empty for none); when given, the
        table has a ``flag`` column.
    """

    eigenvalues: np.ndarray
    wn: np.ndarray
    zeta: np.ndarray
    shapes: np.ndarray
    coords: tuple[str, ...]
    stable: bool
    stability: str
    tol: float
    energy_shares: np.ndarray | None = None
    labels: tuple[str, ...] | None = None
    notes: tuple[str, ...] | None = None

    def __iter__(self):
        return iter((self.eigenvalues, self.wn, self.zeta))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies ``wn / (2 pi)`` [Hz]."""
        return self.wn / (2 * np.pi)

    @property
    def damped_frequency(self) -> np.ndarray:
        """Damped frequencies ``|Im(lambda)|`` [rad/s]."""
        return np.abs(self.eigenvalues.imag)

    @property
    def dominant(self) -> tuple[str, ...]:
        """Body carrying the largest share of each mode's kinetic energy (the
        coordinate with the largest ``|shape|`` if the shares are unknown); the
        :attr:`labels` if given."""
        if self.labels is not None:
            return tuple(self.labels)
        return dominant_coords(self.shapes, self.coords, self.energy_shares)

    def _with_notes(self, head: list[str], rows: list[list[str]]) -> str:
        """The table, with a ``flag`` column when :attr:`notes` are given."""
        if self.notes is not None:
            head = [*head, "flag"]
            rows = [[*r, n] for r, n in zip(rows, self.notes, strict=True)]
        return format_table(head, rows)

    def table(self, digits: int = 4) -> str:
        """The eigenvalues as a text table (eigenvalue, wn, f, zeta, dominant[, flag]).

        Parameters
        ----------
        digits : int, optional
            Decimals shown.

        Returns
        -------
        str
        """
        digits = as_int(digits, "digits", low=0, high=17)
        rows = [
            [
                str(i + 1),
                _fmt_complex(lam, digits),
                f"{wn:.{digits}f}",
                f"{wn / (2 * np.pi):.{digits}f}",
                f"{z:.{digits}f}",
                dom,
            ]
            for i, (lam, wn, z, dom) in enumerate(
                zip(self.eigenvalues, self.wn, self.zeta, self.dominant, strict=True)
            )
        ]
        head = ["#", "eigenvalue [1/s]", "wn [rad/s]", "f [Hz]", "zeta", "dominant"]
        return self._with_notes(head, rows) + f"\n{self.stability}"

    def __repr__(self) -> str:
        return f"EigenAnalysis(coords={self.coords})\n{self.table()}"


@dataclass(frozen=True, eq=False)
class DiscreteEigenAnalysis(EigenAnalysis):
    """Eigenvalues ``z`` of a discrete-time state matrix, with their s-plane equivalents.

    ``wn`` and ``zeta`` are those of ``s = ln(z) / dt`` (principal branch; a pole at
    ``z = 0``, e.g. of a delay state, has ``wn = inf`` and ``zeta = 1``); stability is
    ``|z| < 1 - tol``. Unpacks like :class:`EigenAnalysis`.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, complex
        Eigenvalues ``z`` of ``A`` (dimensionless), sorted by increasing ``wn``.
    wn, zeta : numpy.ndarray
        Natural frequency [rad/s] and damping ratio of ``s = ln(z) / dt``.
    shapes : numpy.ndarray, complex
        Eigenvectors (rows: ``coords``), largest entry ``1``.
    coords : tuple of str
        State names.
    stable, stability, tol
        Verdict on ``|z|`` (see :class:`EigenAnalysis`), tolerance on ``|z| - 1``.
    dt : float
        Sample period [s].
    energy_shares : None
        Not defined for a state space (no body kinematics).
    labels, notes : tuple of str or None
        See :class:`EigenAnalysis`.
    """

    dt: float = 1.0

    @property
    def magnitude(self) -> np.ndarray:
        """``|z|`` of each eigenvalue."""
        return np.abs(self.eigenvalues)

    @property
    def s(self) -> np.ndarray:
        """Equivalent continuous eigenvalues ``ln(z) / dt`` [1/s] (``-inf`` for z = 0)."""
        return _s_of_z(self.eigenvalues, self.dt)

    @property
    def damped_frequency(self) -> np.ndarray:
        """Damped frequencies ``|Im(ln(z) / dt)|`` [rad/s]."""
        return np.abs(self.s.imag)

    def table(self, digits: int = 4) -> str:
        """The eigenvalues as a text table (z, |z|, s, wn, f, zeta, dominant[, flag]).

        Parameters
        ----------
        digits : int, optional
            Decimals shown.

        Returns
        -------
        str
        """
        rows = [
            [
                str(i + 1),
                _fmt_complex(z, digits),
                f"{abs(z):.{digits}f}",
                _fmt_complex(s, digits) if np.isfinite(s) else "-inf",
                f"{wn:.{digits}f}",
                f"{wn / (2 * np.pi):.{digits}f}",
                f"{zt:.{digits}f}",
                dom,
            ]
            for i, (z, s, wn, zt, dom) in enumerate(
                zip(self.eigenvalues, self.s, self.wn, self.zeta, self.dominant, strict=True)
            )
        ]
        head = ["#", "z", "|z|", "ln(z)/dt [1/s]", "wn [rad/s]", "f [Hz]", "zeta",
                "dominant"]
        return (self._with_notes(head, rows)
                + f"\n{self.stability} (dt = {self.dt:g} s, max |z| = "
                  f"{self.magnitude.max(initial=0.0):.{digits + 2}f})")

    def __repr__(self) -> str:
        return f"DiscreteEigenAnalysis(dt={self.dt:g}, states={self.coords})\n{self.table()}"


def _s_of_z(z: np.ndarray, dt: float) -> np.ndarray:
    """``ln(z) / dt`` (principal branch), ``-inf`` for ``z = 0``, without NaN warnings."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore"):
        return np.log(np.abs(z)) / dt + 1j * (np.angle(z) / dt)


def eigen_analysis(lin, *, tol: float | None = None) -> EigenAnalysis:
    """Eigenvalues, natural frequencies, damping ratios and damped modes of ``lin.A``.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        A linearization (see :func:`crane_lti.analysis.linearization.linearize`), or a named
        state space such as a closed loop (continuous or discrete). For a StateSpace
        the shapes are over all its states; a discrete one gives a
        :class:`DiscreteEigenAnalysis` (``z``, ``|z|`` and ``s = ln(z) / dt``).
    tol : float, optional
        An eigenvalue counts as having negative real part if ``Re(lambda) < -tol``
        (discrete: ``|z| < 1 - tol``); default ``1e-9 * max(1, max |lambda|)``
        (discrete: ``1e-9``).

    Returns
    -------
    EigenAnalysis

    Examples
    --------
    >>> from crane_lti import CraneModel, linearize, solve_equilibrium
    >>> model = CraneModel(lock_s=20.0)
    >>> q = solve_equilibrium(model, [-0.0083, -0.0577, -0.0288])
    >>> ea = eigen_analysis(linearize(model, q))
    >>> ea.stable, complex(np.round(ea.eigenvalues[0], 4))  # lowest frequency first
    (True, (-0.0393+0.0971j))
    """
    lin = check_linear_model(lin, state_space=True)
    if isinstance(lin, control.StateSpace):
        A = np.asarray(lin.A, dtype=float)
        coords, n_rows, dt = tuple(lin.state_labels), A.shape[0], state_space_dt(lin)
    else:
        A, coords, n_rows, dt = lin.A, tuple(lin.coords), lin.n, 0.0
    lam, V = np.linalg.eig(A)
    s = _s_of_z(lam, dt) if dt else lam
    wn = np.abs(s)
    order = np.lexsort((-s.imag, wn))
    lam, s, V, wn = lam[order], s[order], V[:, order], wn[order]
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -s.real / np.where(wn > 0, wn, 1.0), np.nan)
    zeta = np.where(np.isinf(wn), 1.0, zeta)
    shapes = _normalize_columns(V[:n_rows, :])
    if dt:
        tol = 1e-9 if tol is None else as_float(tol, "tol", low=0.0)
        margin = np.abs(lam) - 1.0
    else:
        tol = (1e-9 * max(1.0, float(wn.max(initial=0.0))) if tol is None
               else as_float(tol, "tol", low=0.0))
        margin = lam.real
    if np.all(margin < -tol):
        verdict, stable = "asymptotically stable", True
    elif np.any(margin > tol):
        verdict, stable = "unstable", False
    else:
        verdict, stable = "marginal (linearization inconclusive)", False
    shares = None if dt or isinstance(lin, control.StateSpace) else _shares_of(lin, shapes)
    fields = dict(eigenvalues=lam, wn=wn, zeta=zeta, shapes=shapes, coords=coords,
                  stable=stable, stability=verdict, tol=float(tol))
    if dt:
        return DiscreteEigenAnalysis(**fields, dt=dt)
    return EigenAnalysis(**fields, energy_shares=shares)


# ------------------------------------------------------------------- undamped modes
@dataclass(frozen=True, eq=False)
class UndampedModes:
    """Undamped modes: ``K phi = omega^2 M phi``.

    Unpacks like ``omega, shapes = modes``.

    Attributes
    ----------
    omega_squared : numpy.ndarray, shape (n,)
        Eigenvalues ``omega^2`` [rad^2/s^2], increasing; negative for a statically
        unstable direction.
    omega : numpy.ndarray, shape (n,)
        Undamped natural frequencies [rad/s]; NaN where ``omega^2 < 0``.
    shapes : numpy.ndarray, shape (n, n)
        Mode shapes as columns, ``max |phi| = 1`` with the largest-magnitude entry
        ``+1``.
    mass_normalized : numpy.ndarray, shape (n, n)
        The same modes scaled to ``phi^T M phi = 1`` (same sign as ``shapes``).
    coords : tuple of str
        Coordinate names (rows of the shapes).
    energy_shares : numpy.ndarray or None, shape (3, n)
        Share of each mode's kinetic energy carried by the boat, the arm and the rod
        with the load (:data:`MODE_BODIES`); None for a model without the crane's
        kinematics.
    """

    omega_squared: np.ndarray
    omega: np.ndarray
    shapes: np.ndarray
    mass_normalized: np.ndarray
    coords: tuple[str, ...]
    energy_shares: np.ndarray | None = None

    def __iter__(self):
        return iter((self.omega, self.shapes))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies ``omega / (2 pi)`` [Hz]."""
        return self.omega / (2 * np.pi)

    @property
    def dominant(self) -> tuple[str, ...]:
        """Body carrying the largest share of each mode's kinetic energy (boat, arm,
        rod+load); the coordinate with the largest ``|phi|`` if the shares are unknown."""
        return dominant_coords(self.shapes, self.coords, self.energy_shares)

    def table(self, digits: int = 4) -> str:
        """The modes as a text table (omega, f, shape, dominant coordinate).

        Parameters
        ----------
        digits : int, optional
            Decimals of the frequencies (shapes always with 3, as in the report).

        Returns
        -------
        str
        """
        digits = as_int(digits, "digits", low=0, high=17)
        rows = [
            [
                str(i + 1),
                f"{w:.{digits}f}",
                f"{w / (2 * np.pi):.{digits}f}",
                "[" + "; ".join(f"{v:.3f}" for v in self.shapes[:, i]) + "]",
                self.dominant[i],
            ]
            for i, w in enumerate(self.omega)
        ]
        head = ["mode", "omega [rad/s]", "f [Hz]", "shape [" + "; ".join(self.coords) + "]",
                "dominant"]
        return format_table(head, rows)

    def __repr__(self) -> str:
        return f"UndampedModes(coords={self.coords})\n{self.table()}"


def _symmetric(X: np.ndarray, name: str, rtol: float = 1e-8) -> np.ndarray:
    asym = np.abs(X - X.T).max()
    if asym > rtol * max(np.abs(X).max(), np.finfo(float).tiny):
        raise ValueError(
            f"{name} is not symmetric (max |{name} - {name}^T| = {asym:.3e}); the undamped "
            "modal problem needs a conservative linearization at an equilibrium"
        )
    return 0.5 * (X + X.T)


def generalized_modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``omega^2`` (increasing) and M-orthonormal modes of symmetric ``(K, M)``."""
    w2, Phi = scipy.linalg.eigh(_symmetric(K, "K"), _symmetric(M, "M"))
    # sign convention of the normalized shapes, applied to the M-normalized ones too
    k = np.argmax(np.abs(Phi), axis=0)
    Phi = Phi * np.sign(Phi[k, np.arange(Phi.shape[1])])[None, :]
    return w2, Phi


def undamped_modes(lin: LinearModel) -> UndampedModes:
    """Undamped natural frequencies and mode shapes, ``K phi = omega^2 M phi``.

    Parameters
    ----------
    lin : LinearModel
        A linearization at an equilibrium (``K`` and ``M`` symmetric).

    Returns
    -------
    UndampedModes

    Raises
    ------
    ValueError
        If ``K`` or ``M`` is not symmetric.

    Notes
    -----
    Solved with :func:`scipy.linalg.eigh`, so the modes are real and M-orthogonal. Each
    shape is scaled to ``max |phi| = 1`` with its largest-magnitude entry positive; the
    report's shapes (2.26)-(2.28) agree with these up to a sign.
    """
    lin = check_linear_model(lin)
    w2, Phi = generalized_modes(lin.K, lin.M)
    with np.errstate(invalid="ignore"):
        omega = np.where(w2 >= 0, np.sqrt(np.abs(w2)), np.nan)
    return UndampedModes(
        omega_squared=w2,
        omega=omega,
        shapes=_normalize_columns(Phi),
        mass_normalized=Phi,
        coords=tuple(lin.coords),
        energy_shares=_shares_of(lin, Phi),
    )
