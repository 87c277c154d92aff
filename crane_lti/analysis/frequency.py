"""Frequency responses, asymptotes and sensitivities of a linearized crane (2.2e-h).

* :func:`frf` -- ``H(jw) = C_q G + jw C_v G``, ``G = (K - w^2 M + jw D)^-1 S``, from any
  inputs to any outputs of :meth:`CraneModel.output_names`, damped or undamped
  (``D = 0``), one batched solve over the whole frequency grid (2.2e);
* :func:`asymptotes` -- exact low- and high-frequency asymptotes from the leading
  nonzero term of the series of ``H(s)`` about ``s = 0`` and ``s = infinity`` (2.2g);
* :func:`frequency_sensitivities` -- ``d omega_i / d p`` by first-order eigenvalue
  perturbation of the undamped problem (2.2h).

The eigenvalues and modes these build on are in :mod:`crane_lti.analysis.modal`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from crane_lti.analysis.derivatives import complex_step_jacobian
from crane_lti.analysis.equilibria import solve_equilibrium
from crane_lti.analysis.linearization import LinearModel
from crane_lti.analysis.modal import (
    body_mass_matrices,
    check_frequencies,
    check_linear_model,
    dominant_coords,
    energy_shares,
    format_table,
    generalized_modes,
    state_space_dt,
)
from crane_lti.checks import as_bool, as_float, as_int, check_names
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.plotting.linear import plot_bode

__all__ = [
    "FrequencyResponse",
    "Asymptotes",
    "FrequencySensitivity",
    "frf",
    "asymptotes",
    "frequency_sensitivities",
    "MASS_PARAMS",
    "STIFFNESS_PARAMS",
    "LENGTH_PARAMS",
]

#: Parameters with the unit kg or kg m^2.
MASS_PARAMS: tuple[str, ...] = ("m1", "m2", "m3", "mL", "J1", "J2", "J3")
#: Parameters with the unit N/m (kg s^-2).
STIFFNESS_PARAMS: tuple[str, ...] = ("kw", "k1", "k2")
#: Parameters with the unit m that enter the model (``s0`` only sets a default lock).
LENGTH_PARAMS: tuple[str, ...] = ("b", "h1", "h2", "l1", "l2", "l4")



# --------------------------------------------------------------- frequency response
@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A frequency response ``H(jw)`` with names.

    Unpacks like python-control's responses: ``magnitude, phase, w = response``.

    Attributes
    ----------
    w : numpy.ndarray, shape (n_w,)
        Frequencies [rad/s].
    H : numpy.ndarray, shape (n_out, n_in, n_w), complex
        Response of each output to each input.
    outputs, inputs : tuple of str
        Names of the rows and columns of ``H``.
    damped : bool
        False for the undamped response (``D = 0``).
    system : str or None
        Name of the StateSpace it was computed from (None for a LinearModel).
    """

    w: np.ndarray
    H: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    damped: bool = True
    system: str | None = None

    def __iter__(self):
        return iter((self.magnitude, self.phase, self.w))

    @property
    def magnitude(self) -> np.ndarray:
        """``|H|``, shape (n_out, n_in, n_w)."""
        return np.abs(self.H)

    @property
    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |H|`` [dB]."""
        with np.errstate(divide="ignore"):
            return 20.0 * np.log10(np.abs(self.H))

    @property
    def phase(self) -> np.ndarray:
        """Phase [rad], unwrapped along frequency."""
        return np.unwrap(np.angle(self.H), axis=-1)

    def _index(self, output: str | None, input: str | None) -> tuple[int, int]:
        if output is None:
            if len(self.outputs) != 1:
                raise ValueError(f"several outputs {self.outputs}: name one")
            output = self.outputs[0]
        if input is None:
            if len(self.inputs) != 1:
                raise ValueError(f"several inputs {self.inputs}: name one")
            input = self.inputs[0]
        check_names(output, self.outputs, "output")
        check_names(input, self.inputs, "input")
        return self.outputs.index(output), self.inputs.index(input)

    def response(self, output: str | None = None, input: str | None = None) -> np.ndarray:
        """The complex response (n_w,) of one output to one input.

        Parameters
        ----------
        output, input : str, optional
            Names; may be omitted when there is only one.

        Returns
        -------
        numpy.ndarray
        """
        i, j = self._index(output, input)
        return self.H[i, j]

    def fitted_slopes(self, span_decades: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
        """Slopes of ``20 log10 |H|`` [dB/decade] fitted at both ends of the grid.

        Parameters
        ----------
        span_decades : float, optional
            Width of each end window in decades of ``w``; least-squares line through
            all grid points in it (at least two points are used).

        Returns
        -------
        low, high : numpy.ndarray, shape (n_out, n_in)
            Fitted slopes at the lowest and highest frequencies.
        """
        span_decades = as_float(span_decades, "span_decades", low=0.0, low_open=True)
        order = np.argsort(self.w)
        lw = np.log10(self.w[order])
        if lw.size < 2 or lw[-1] == lw[0]:
            raise ValueError("need at least two distinct frequencies to fit a slope")
        db = self.magnitude_db[..., order]

        def fit(mask: np.ndarray) -> np.ndarray:
            x = lw[mask] - lw[mask].mean()
            y = db[..., mask]
            y = y - y.mean(axis=-1, keepdims=True)
            return (y @ x) / (x @ x)

        low = lw <= lw[0] + span_decades
        low[:2] = True
        high = lw >= lw[-1] - span_decades
        high[-2:] = True
        return fit(low), fit(high)

    def peaks(self, output: str | None = None, input: str | None = None) -> np.ndarray:
        """Frequencies [rad/s] of the interior local maxima of ``|H|`` on the grid.

        Parameters
        ----------
        output, input : str, optional
            Names; may be omitted when there is only one.

        Returns
        -------
        numpy.ndarray
        """
        order = np.argsort(self.w)
        mag = np.abs(self.response(output, input))[order]
        k = np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
        return self.w[order][k]

    def plot(self, **kwargs):
        """Bode plot; see :func:`crane_lti.plotting.linear.plot_bode`.

        Parameters
        ----------
        **kwargs
            Passed to :func:`~crane_lti.plotting.linear.plot_bode`.

        Returns
        -------
        matplotlib.figure.Figure
        """

        return plot_bode(self, **kwargs)

    def __repr__(self) -> str:
        kind = "damped" if self.damped else "undamped"
        return (
            f"FrequencyResponse({kind}, outputs={self.outputs}, inputs={self.inputs}, "
            f"{self.w.size} frequencies in [{self.w.min():.4g}, {self.w.max():.4g}] rad/s)"
        )


def _names(lin: LinearModel, inputs, outputs) -> tuple[list[str], list[str], list[int]]:
    inputs = check_names(lin.inputs if inputs is None else inputs, lin.inputs, "input")
    outputs = check_names(lin.coords if outputs is None else outputs,
                          lin.model.output_names(), "output")
    if not inputs or not outputs:
        raise ValueError("at least one input and one output are needed")
    return inputs, outputs, [lin.inputs.index(i) for i in inputs]


def _frf_state_space(sys, inputs, outputs, w, damped: bool) -> FrequencyResponse:
    """``H = C (s I - A)^-1 B + D`` at ``s = jw`` (discrete: ``z = exp(jw dt)``), batched."""
    if not damped:
        raise ValueError("damped=False (D = 0) applies to a LinearModel, not a StateSpace")
    dt = state_space_dt(sys)
    ins, outs = tuple(sys.input_labels), tuple(sys.output_labels)
    inputs = check_names(ins if inputs is None else inputs, ins, "input")
    outputs = check_names(outs if outputs is None else outputs, outs, "output")
    if not inputs or not outputs:
        raise ValueError("at least one input and one output are needed")
    nyquist = np.pi / dt if dt else np.inf
    if w is None:
        w = np.logspace(-2, min(1.0, np.log10(nyquist)), 2000)
    w = check_frequencies(w)
    if w.max() > nyquist * (1 + 1e-12):
        raise ValueError(f"frequencies must be <= the Nyquist frequency pi/dt = {nyquist:.6g} "
                         f"rad/s of the discrete system, got max {w.max()!r}")
    cols = [ins.index(i) for i in inputs]
    rows = [outs.index(o) for o in outputs]
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float)[:, cols]
    C = np.asarray(sys.C, dtype=float)[rows, :]
    D = np.asarray(sys.D, dtype=float)[np.ix_(rows, cols)]
    lam = np.exp(1j * w * dt) if dt else 1j * w
    Hw = np.broadcast_to(D.astype(complex), (w.size, *D.shape)).copy()
    if A.shape[0]:
        Z = lam[:, None, None] * np.eye(A.shape[0])[None] - A[None]
        rhs = np.broadcast_to(B.astype(complex), (w.size, *B.shape))
        Hw += C @ np.linalg.solve(Z, rhs)
    return FrequencyResponse(w=w, H=np.moveaxis(Hw, 0, -1), outputs=tuple(outputs),
                             inputs=tuple(inputs), damped=True, system=sys.name)


def frf(
    lin: LinearModel | control.StateSpace,
    inputs: Sequence[str] | str | None = "M",
    outputs: Sequence[str] | str | None = "y1",
    w=None,
    *,
    damped: bool = True,
) -> FrequencyResponse:
    """Frequency response from inputs to outputs, ``H(jw)``.

    ``G(jw) = (K - w^2 M + jw D)^-1 S`` for the coordinates (``D = 0`` if
    ``damped=False``, eq. (2.29)) and ``H = C_q G + jw C_v G`` for outputs
    ``y = C_q dq + C_v dqd`` (:meth:`LinearModel.output_matrix`), solved for all
    frequencies in one batched :func:`numpy.linalg.solve`.

    A named :class:`control.StateSpace` (e.g. a closed loop from
    :func:`crane_lti.controllers.closed_loop`, continuous or discrete) gives
    ``H = C (s I - A)^-1 B + D`` at ``s = jw``, or at ``z = exp(jw dt)`` for a discrete
    one (frequencies up to the Nyquist frequency ``pi / dt``); its signal names are
    used (pass ``None`` for all of its inputs or outputs).

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linearization, or a named state space.
    inputs : str or sequence of str, optional
        Inputs among ``Fw1, Fw2, M, F`` (default ``"M"``; None: all four), or among the
        StateSpace's inputs.
    outputs : str or sequence of str, optional
        Outputs among ``lin.model.output_names()`` (coordinates, rates ``<q>_dot``,
        point coordinates such as ``yP``); default ``"y1"``, None: the coordinates
        (a StateSpace: all its outputs).
    w : array_like, optional
        Frequencies [rad/s], positive and finite (default: 2000 points log-spaced in
        [0.01, 10], the report's sweep).
    damped : bool, optional
        If False, use ``D = 0`` (the undamped FRF of the report).

    Returns
    -------
    FrequencyResponse
        ``H`` of shape (n_out, n_in, n_w).

    Raises
    ------
    ValueError
        For unknown names or bad frequencies.
    """
    lin = check_linear_model(lin, state_space=True)
    if isinstance(lin, control.StateSpace):
        return _frf_state_space(lin, inputs, outputs, w, damped)
    inputs, outputs, cols = _names(lin, inputs, outputs)
    w = np.logspace(-2, 1, 2000) if w is None else check_frequencies(w)
    n = lin.n
    C = lin.output_matrix(outputs)
    Cq, Cv = C[:, :n], C[:, n:]
    D = lin.D if damped else np.zeros_like(lin.D)
    jw = 1j * w[:, None, None]
    Z = lin.K[None] + jw * D[None] + jw**2 * lin.M[None]  # (n_w, n, n)
    rhs = np.broadcast_to(lin.S[:, cols].astype(complex), (w.size, n, len(cols)))
    G = np.linalg.solve(Z, rhs)  # (n_w, n, n_in)
    Hw = Cq @ G + jw * (Cv @ G)  # (n_w, n_out, n_in)
    return FrequencyResponse(
        w=w,
        H=np.moveaxis(Hw, 0, -1),
        outputs=tuple(outputs),
        inputs=tuple(inputs),
        damped=bool(damped),
    )


# ------------------------------------------------------------------------ asymptotes
@dataclass(frozen=True, eq=False)
class Asymptotes:
    """Exact low- and high-frequency asymptotes of ``H(s)``.

    Near ``s = 0``: ``H(s) ~ low_coeff * s^low_order``; near ``s = infinity``:
    ``H(s) ~ high_coeff * s^-high_order`` (``high_order`` is the relative degree). The
    slopes of ``20 log10 |H(jw)|`` are ``20 low_order`` and ``-20 high_order``
    dB/decade. An element whose response vanishes identically has order ``-1`` and
    NaN slopes.

    Attributes
    ----------
    outputs, inputs : tuple of str
        Names of rows and columns.
    damped : bool
        False for the undamped system.
    static_gain : numpy.ndarray, shape (n_out, n_in)
        ``H(0) = C_q K^-1 S`` (eq. of 2.2g, ``|H(0)| = |K^-1 S|`` for coordinates).
    low_order, high_order : numpy.ndarray of int, shape (n_out, n_in)
        Leading powers at the two ends.
    low_coeff, high_coeff : numpy.ndarray, shape (n_out, n_in)
        Their (real) coefficients; for a coordinate output of a force input
        ``high_order = 2`` and ``high_coeff = C_q M^-1 S``, i.e.
        ``H(jw) ~ -M^-1 S / w^2``.
    """

    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    damped: bool
    static_gain: np.ndarray
    low_order: np.ndarray
    low_coeff: np.ndarray
    high_order: np.ndarray
    high_coeff: np.ndarray

    @property
    def low_slope(self) -> np.ndarray:
        """Low-frequency slope [dB/decade]."""
        return np.where(self.low_order >= 0, 20.0 * self.low_order, np.nan)

    @property
    def high_slope(self) -> np.ndarray:
        """High-frequency slope [dB/decade]."""
        return np.where(self.high_order >= 0, -20.0 * self.high_order, np.nan)

    def low(self, w) -> np.ndarray:
        """The low-frequency asymptote evaluated at ``s = jw``, (n_out, n_in, n_w).

        Parameters
        ----------
        w : array_like
            Frequencies [rad/s] (> 0).

        Returns
        -------
        numpy.ndarray
        """
        s = 1j * check_frequencies(w)
        return self.low_coeff[..., None] * s ** np.maximum(self.low_order, 0)[..., None]

    def high(self, w) -> np.ndarray:
        """The high-frequency asymptote evaluated at ``s = jw``, (n_out, n_in, n_w).

        Parameters
        ----------
        w : array_like
            Frequencies [rad/s] (> 0).

        Returns
        -------
        numpy.ndarray
        """
        s = 1j * check_frequencies(w)
        return self.high_coeff[..., None] * s ** (-np.maximum(self.high_order, 0))[..., None]

    def __repr__(self) -> str:
        rows = []
        for i, o in enumerate(self.outputs):
            for j, u in enumerate(self.inputs):
                rows.append([
                    f"{u} -> {o}",
                    f"{self.static_gain[i, j]:.4e}",
                    f"{self.low_slope[i, j]:+.0f}",
                    f"{self.high_coeff[i, j]:.4e}",
                    f"{self.high_slope[i, j]:+.0f}",
                ])
        kind = "damped" if self.damped else "undamped"
        head = ["channel", "H(0)", "low dB/dec", "high coeff", "high dB/dec"]
        return f"Asymptotes({kind})\n" + format_table(head, rows)


def _leading_terms(
    C: np.ndarray, X0: np.ndarray, step: np.ndarray, sign: float, rtol: float
) -> tuple[np.ndarray, np.ndarray]:
    """First nonzero term of the series ``T_k = sign * C step^k X0``, k = 0..2n, per element.

    Low end: ``X0 = A^-1 B``, ``step = A^-1``, ``sign = -1`` (``T_k = -C A^-(k+1) B``).
    High end: ``X0 = B``, ``step = A``, ``sign = +1`` (Markov parameters ``C A^k B``).
    A term is zero below ``rtol * |C_i| |step^k X0_j|`` (scale-aware). By
    Cayley-Hamilton, ``2n`` vanishing terms mean the channel vanishes identically.
    Returns the index k of the first nonzero term (-1 if none) and its value.
    """
    n_out, n_in = C.shape[0], X0.shape[1]
    order = np.full((n_out, n_in), -1)
    coeff = np.zeros((n_out, n_in))
    X = X0.copy()
    cnorm = np.linalg.norm(C, axis=1)[:, None]
    for k in range(step.shape[0] + 1):  # Cayley-Hamilton: 2n terms decide
        T = sign * (C @ X)
        scale = cnorm * np.linalg.norm(X, axis=0)[None, :]
        new = (order < 0) & (np.abs(T) > rtol * scale)
        order[new] = k
        coeff[new] = T[new]
        if np.all(order >= 0):
            break
        X = step @ X
    return order, coeff


def asymptotes(
    lin: LinearModel,
    inputs: Sequence[str] | str | None = "M",
    outputs: Sequence[str] | str | None = "y1",
    *,
    damped: bool = True,
    rtol: float = 1e-10,
) -> Asymptotes:
    """Exact low- and high-frequency asymptotes (section 2.2g), for any channel.

    With ``H(s) = C (sI - A)^-1 B``:

    * ``s -> infinity``: ``H(s) = sum_k C A^k B s^-(k+1)``; the first nonzero Markov
      parameter ``C A^(r-1) B`` gives the relative degree ``r`` and a slope of
      ``-20 r`` dB/decade. For a displacement output of a force, ``C B = 0`` and
      ``C A B = C_q M^-1 S``: ``-40`` dB/decade, ``H ~ -M^-1 S / w^2``. Outputs whose
      ``C A B`` also vanishes are steeper; this is handled by the same rule.
    * ``s -> 0``: ``H(s) = -sum_k C A^-(k+1) B s^k``; the first nonzero term gives the
      low-frequency slope ``+20 k`` dB/decade (0 for a stiffness-controlled
      displacement, ``H(0) = C_q K^-1 S``).

    Parameters
    ----------
    lin : LinearModel
        The linearization (``K`` invertible for the low end).
    inputs, outputs : str or sequence of str, optional
        As in :func:`frf`.
    damped : bool, optional
        If False, ``D = 0``.
    rtol : float, optional
        A term counts as zero below ``rtol`` times its natural scale, in (0, 1e-2].

    Returns
    -------
    Asymptotes

    Raises
    ------
    ValueError
        For unknown names, or if ``K`` is singular (no finite static gain).
    """
    lin = check_linear_model(lin)
    damped = as_bool(damped, "damped")
    rtol = as_float(rtol, "rtol", low=0.0, low_open=True, high=1e-2)
    inputs, outputs, cols = _names(lin, inputs, outputs)
    n = lin.n
    D = lin.D if damped else np.zeros_like(lin.D)
    Minv = np.linalg.inv(lin.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ lin.K, -Minv @ D]])
    B = np.vstack([np.zeros((n, len(cols))), Minv @ lin.S[:, cols]])
    C = lin.output_matrix(outputs)
    if np.linalg.cond(lin.K) > 1e14:
        raise ValueError("K is (nearly) singular: no finite static gain / low asymptote")
    Ainv = np.linalg.inv(A)
    low_order, low_coeff = _leading_terms(C, Ainv @ B, Ainv, -1.0, rtol)
    high_order, high_coeff = _leading_terms(C, B, A, 1.0, rtol)
    high_order = np.where(high_order >= 0, high_order + 1, -1)
    Kinv_S = np.linalg.solve(lin.K, lin.S[:, cols])
    static = C[:, :n] @ Kinv_S
    return Asymptotes(
        outputs=tuple(outputs),
        inputs=tuple(inputs),
        damped=bool(damped),
        static_gain=static,
        low_order=low_order,
        low_coeff=low_coeff,
        high_order=high_order,
        high_coeff=high_coeff,
    )


# ---------------------------------------------------------------------- sensitivity
@dataclass(frozen=True, eq=False)
class FrequencySensitivity:
    """Sensitivities of the undamped natural frequencies to parameters.

    Attributes
    ----------
    params : tuple of str
        Parameter names (rows).
    values : numpy.ndarray, shape (n_params,)
        Nominal parameter values.
    omega : numpy.ndarray, shape (n_modes,)
        Nominal undamped frequencies [rad/s] (columns).
    dominant : tuple of str
        Dominant coordinate of each mode.
    absolute : numpy.ndarray, shape (n_params, n_modes)
        ``d omega_i / d p`` [rad/s per unit of p].
    normalized : numpy.ndarray, shape (n_params, n_modes)
        ``(p / omega_i) d omega_i / d p`` (dimensionless: % change of omega per % of p).
    relative : bool
        Whether :meth:`table` shows ``normalized`` (True) or ``absolute``.
    resolved : bool
        True if the equilibrium was re-solved for each perturbed parameter (total
        derivative), False if held fixed (partial derivative).
    """

    params: tuple[str, ...]
    values: np.ndarray
    omega: np.ndarray
    dominant: tuple[str, ...]
    absolute: np.ndarray
    normalized: np.ndarray
    relative: bool = True
    resolved: bool = True

    def __getitem__(self, name: str) -> np.ndarray:
        """Row of :attr:`normalized` (``relative``) or :attr:`absolute` for a parameter.

        Parameters
        ----------
        name : str
            A parameter of :attr:`params`.

        Returns
        -------
        numpy.ndarray, shape (n_modes,)
        """
        check_names(name, self.params, "parameter")
        row = self.params.index(name)
        return (self.normalized if self.relative else self.absolute)[row]

    def table(self, digits: int = 4) -> str:
        """Parameter x mode table of the shown sensitivities.

        Parameters
        ----------
        digits : int, optional
            Significant decimals shown.

        Returns
        -------
        str
        """
        digits = as_int(digits, "digits", low=0, high=17)
        data = self.normalized if self.relative else self.absolute
        fmt = f"{{:+.{digits}f}}" if self.relative else f"{{:+.{digits}e}}"
        rows = [[p] + [fmt.format(v) for v in data[i]] for i, p in enumerate(self.params)]
        head = ["param"] + [
            f"mode {i + 1} ({d}, {w:.4f})"
            for i, (d, w) in enumerate(zip(self.dominant, self.omega, strict=True))
        ]
        what = "(p/omega) d omega/dp" if self.relative else "d omega/dp [rad/s per unit]"
        eq = "re-solved" if self.resolved else "fixed"
        return f"{what}, equilibrium {eq}\n" + format_table(head, rows)

    def __repr__(self) -> str:
        return f"FrequencySensitivity\n{self.table()}"


def _stiffness_mass(
    model: CraneModel, q: np.ndarray, u0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Static stiffness ``d(dV/dq - S u)/dq`` (complex step) and ``M(q)`` at rest.

    At an equilibrium these are ``K`` and ``M`` of
    :func:`~crane_lti.analysis.linearization.linearize`; off it (fixed ``q`` with a
    perturbed parameter) ``K`` is the partial stiffness, without the ``dM/dq qdd`` terms
    of an affine linearization.
    """
    K = complex_step_jacobian(lambda Q: model.static_residual(Q, u0), q)
    return K, model.mass_matrix(q)


def _operating(model: CraneModel, q0_or_equilibrium) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(q0_or_equilibrium, "q"):
        q0 = np.asarray(q0_or_equilibrium.q, dtype=float)
        u = getattr(q0_or_equilibrium, "u", None)
    else:
        q0, u = np.asarray(q0_or_equilibrium, dtype=float), None
    u0 = np.zeros(4) if u is None else np.asarray(u, dtype=float)
    if q0.shape != (model.n,):
        raise ValueError(
            f"q0 must have shape ({model.n},) for coordinates {model.coords}, got {q0.shape}"
        )
    if u0.shape != (4,):
        raise ValueError(f"u must have shape (4,), got {u0.shape}")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(u0))):
        raise ValueError("q0 or u contains non-finite values")
    return q0, u0


def _with_param(model: CraneModel, name: str, value: float) -> CraneModel:
    if name == "lock_s":
        return CraneModel(model.params, lock_s=value)
    return model.replace(**{name: value})


def frequency_sensitivities(
    model: CraneModel,
    q0_or_equilibrium,
    params: Sequence[str] | str | None = None,
    *,
    relative: bool = True,
    resolve: bool = True,
    rel_step: float = 1e-6,
) -> FrequencySensitivity:
    """Sensitivity of each undamped natural frequency to each parameter (2.2h).

    First-order eigenvalue perturbation of ``K phi = omega^2 M phi``:

    .. math::

        \\frac{d(\\omega_i^2)}{dp} = \\frac{\\phi_i^T (K' - \\omega_i^2 M') \\phi_i}
        {\\phi_i^T M \\phi_i}, \\qquad
        \\frac{d\\omega_i}{dp} = \\frac{1}{2\\omega_i}\\frac{d(\\omega_i^2)}{dp},

    with ``K' = dK/dp`` and ``M' = dM/dp`` by central differences of the exact
    (complex-step) linearization in the parameter, step ``rel_step * |p|``
    (``CraneParams`` is real-valued, so no complex step in ``p``). With
    ``resolve=True`` (default) the equilibrium is re-solved (Newton, same inputs ``u``)
    at each perturbed parameter, so ``K'`` contains the shift of the equilibrium: this is
    the total derivative of the frequencies of the perturbed crane.

    Parameters
    ----------
    model : CraneModel
        The model.
    q0_or_equilibrium : Equilibrium or array_like, shape (n,)
        The operating point (an object with ``.q`` and optionally ``.u``, or ``q0``
        with zero inputs).
    params : str or sequence of str, optional
        Names of :class:`CraneParams` fields, and ``"lock_s"`` for a locked model
        (default: masses, inertias, stiffnesses, lengths and ``g``; dampers do not
        change undamped frequencies).
    relative : bool, optional
        Whether the result's :meth:`~FrequencySensitivity.table` and ``[name]`` show
        the normalized sensitivities (both are always stored).
    resolve : bool, optional
        Re-solve the equilibrium for each perturbed parameter (True) or keep ``q0``.
    rel_step : float, optional
        Relative finite-difference step in the parameter.

    Returns
    -------
    FrequencySensitivity

    Raises
    ------
    ValueError
        For unknown parameter names or a bad operating point.
    ConvergenceError
        If a perturbed equilibrium cannot be re-solved.

    Notes
    -----
    Dimensional analysis gives exact identities for the normalized sensitivities
    ``S_p`` of every mode (with the equilibrium re-solved): time scaling
    ``sum_{k} S_k + S_g = 1/2``; mass scaling ``sum_{m, J} S + sum_k S = 0``; length
    scaling ``sum_{lengths, lock_s} S + 2 sum_J S + S_g = 0``. Hence
    ``sum_{m, J} S = S_g - 1/2``: the masses alone give ``-1/2`` only without gravity
    stiffness (scaling masses with ``g -> g / c`` gives exactly ``omega / sqrt(c)``).
    """
    if not isinstance(model, CraneModel):
        raise TypeError(f"model must be a CraneModel, got {type(model).__name__}")
    relative = as_bool(relative, "relative")
    resolve = as_bool(resolve, "resolve")
    rel_step = as_float(rel_step, "rel_step", low=0.0, low_open=True, high=1e-2, high_open=True)
    accepted = CraneParams.names() + (("lock_s",) if model.lock_s is not None else ())
    if params is None:
        params = MASS_PARAMS + STIFFNESS_PARAMS + LENGTH_PARAMS + ("g",)
        params += ("lock_s",) if model.lock_s is not None else ()
    params = check_names(params, accepted, "parameter")
    q0, u0 = _operating(model, q0_or_equilibrium)
    if resolve:
        q0 = solve_equilibrium(model, q0, u0)
    K0, M0 = _stiffness_mass(model, q0, u0)
    w2, Phi = generalized_modes(K0, M0)
    if np.any(w2 <= 0):
        raise ValueError(
            f"operating point is not statically stable (omega^2 = {w2}); frequencies "
            "and their sensitivities are undefined"
        )
    omega = np.sqrt(w2)
    defaults = CraneParams()
    nonneg = {"mL", "l2", "l4", "dw", "dt", "d"}

    def matrices(name: str, value: float) -> tuple[np.ndarray, np.ndarray]:
        m = _with_param(model, name, value)
        q = solve_equilibrium(m, q0, u0) if resolve else q0
        return _stiffness_mass(m, q, u0)

    absolute = np.zeros((len(params), omega.size))
    values = np.zeros(len(params))
    for i, name in enumerate(params):
        p = float(model.lock_s if name == "lock_s" else getattr(model.params, name))
        values[i] = p
        ref = abs(p) if p != 0 else abs(float(getattr(defaults, name, 1.0))) or 1.0
        h = rel_step * ref
        if name in nonneg and p - h < 0:  # one-sided at the bound
            Kp, Mp = matrices(name, p + h)
            dK, dM = (Kp - K0) / h, (Mp - M0) / h
        else:
            Kp, Mp = matrices(name, p + h)
            Km, Mm = matrices(name, p - h)
            dK, dM = (Kp - Km) / (2 * h), (Mp - Mm) / (2 * h)
        dw2 = np.einsum("ai,ab,bi->i", Phi, dK, Phi) - w2 * np.einsum(
            "ai,ab,bi->i", Phi, dM, Phi
        )  # Phi is M-orthonormal
        absolute[i] = dw2 / (2 * omega)
    normalized = absolute * values[:, None] / omega[None, :]
    return FrequencySensitivity(
        params=tuple(params),
        values=values,
        omega=omega,
        dominant=dominant_coords(Phi, model.coords,
                                 energy_shares(body_mass_matrices(model, q0), Phi)),
        absolute=absolute,
        normalized=normalized,
        relative=bool(relative),
        resolved=bool(resolve),
    )

