"""Inverse dynamics of section 2.3: wave forces from measured boat motion.

The boat coordinates ``(y1, th1)`` are prescribed by a measurement. The remaining,
free coordinates (``th2``, and ``s`` unless the model locks it) follow from their own
equations of motion driven by that prescribed motion and by the known inputs ``M``,
``F``; the wave forces ``(Fw1, Fw2)`` are then whatever the boat rows need.

Write the model's equations ``M(q) qdd + H(q, qd) = S(q) u`` with the coordinates split
into boat ``b`` and free ``f`` and the inputs into waves ``w = (Fw1, Fw2)`` and known
``k = (M, F)``. With the boat motion known, the unknowns at each instant are the free
accelerations and the wave forces, and the equations are linear in them:

.. math::

    \\begin{bmatrix} M_{:,f} & -S_{:,w} \\end{bmatrix}
    \\begin{bmatrix} \\ddot q_f \\\\ u_w \\end{bmatrix}
    = S_{:,k} u_k - H(q, \\dot q) - M_{:,b} \\ddot q_b .

The waves act on the boat only (``S_{f,w} = 0``), so this square system is block
triangular: its free rows are the equations of motion of the free coordinates
(integrated in time with :func:`scipy.integrate.solve_ivp`) and its boat rows, given
``qdd_f``, are the 2x2 system ``S_{b,w} u_w = M_{b,:} qdd + H_b - S_{b,k} u_k`` of
(2.35)-(2.36). Everything comes from the model's own ``mass_matrix``, ``H`` and
``input_matrix``: no equation is typed again here (the report's (2.34) has a velocity
where an acceleration belongs and drops ``M``; see ERRATA 3 and 8).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp, trapezoid
from scipy.interpolate import make_interp_spline

from crane_lti.checks import as_float, as_int, check_names
from crane_lti.models.nonlinear import CraneModel
from crane_lti.plotting.inverse import plot_wave_forces

__all__ = [
    "BOAT_COORDS",
    "KNOWN_INPUTS",
    "MAX_SAMPLES",
    "WAVE_INPUTS",
    "SampledMotion",
    "WaveForceResult",
    "motion_from_samples",
    "reconstruct_wave_forces",
    "signal_statistics",
]

#: Most output times of a wave-force reconstruction (memory: 10 doubles each).
MAX_SAMPLES = 10_000_000

#: The prescribed (measured) coordinates.
BOAT_COORDS: tuple[str, ...] = ("y1", "th1")
#: The reconstructed inputs.
WAVE_INPUTS: tuple[str, ...] = ("Fw1", "Fw2")
#: Inputs that must be known (default zero).
KNOWN_INPUTS: tuple[str, ...] = ("M", "F")

Motion = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


# ----------------------------------------------------------------------------- motion


def _finite_1d(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return arr


class SampledMotion:
    """Boat motion from samples, differentiated by an interpolating spline.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s], strictly increasing.
    y1, th1 : array_like, shape (N,)
        Sampled heave [m] and pitch [rad].
    k : int, optional
        Spline degree (odd, >= 3; default 5, whose second derivative is still
        three times differentiable, so the integrator sees a smooth forcing).

    Notes
    -----
    The spline interpolates the samples; no smoothing is done, so noisy measurements
    should be filtered first. The error of the second derivative, which the wave forces
    are most sensitive to, scales like ``dt**(k-1)`` for smooth motion.
    """

    def __init__(self, t, y1, th1, k: int = 5) -> None:
        k = as_int(k, "k")
        t = _finite_1d(t, "t")
        y1 = _finite_1d(y1, "y1")
        th1 = _finite_1d(th1, "th1")
        if not (y1.shape == th1.shape == t.shape):
            raise ValueError(
                f"t, y1 and th1 must have the same length, got {t.shape}, {y1.shape}, "
                f"{th1.shape}"
            )
        if k not in (3, 5, 7):
            raise ValueError(f"spline degree k must be 3, 5 or 7, got {k!r}")
        if t.size < k + 1:
            raise ValueError(f"need at least {k + 1} samples for a degree-{k} spline")
        if np.any(np.diff(t) <= 0):
            raise ValueError("sample times t must be strictly increasing")
        self.t_min, self.t_max = float(t[0]), float(t[-1])
        self.k = k
        self._spline = make_interp_spline(t, np.column_stack([y1, th1]), k=k)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boat coordinates and their first two derivatives at ``t``.

        Parameters
        ----------
        t : float or array_like
            Times [s] within the sampled interval (no extrapolation).

        Returns
        -------
        q, qd, qdd : numpy.ndarray
            Each of shape ``t.shape + (2,)``, columns (y1, th1).
        """
        t = np.asarray(t, dtype=float)
        span = self.t_max - self.t_min
        tol = 1e-12 * max(span, 1.0)
        if np.any(t < self.t_min - tol) or np.any(t > self.t_max + tol):
            raise ValueError(
                f"time outside the sampled interval [{self.t_min}, {self.t_max}] s "
                "(no extrapolation)"
            )
        return self._spline(t), self._d1(t), self._d2(t)


def motion_from_samples(t, y1, th1, k: int = 5) -> SampledMotion:
    """Boat motion callable from sampled ``y1(t)``, ``th1(t)``; see :class:`SampledMotion`.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times [s], strictly increasing.
    y1, th1 : array_like, shape (N,)
        Sampled heave [m] and pitch [rad].
    k : int, optional
        Spline degree (3, 5 or 7; default 5).

    Returns
    -------
    SampledMotion
    """
    return SampledMotion(t, y1, th1, k=k)


def _as_motion(motion) -> Motion:
    if callable(motion):
        return motion
    if isinstance(motion, tuple | list) and len(motion) == 3:
        return motion_from_samples(*motion)
    raise TypeError(
        "motion must be a callable t -> (q_boat, qd_boat, qdd_boat) or a tuple of "
        f"sampled arrays (t, y1, th1), got {type(motion).__name__}"
    )


def _eval_motion(motion: Motion, t: np.ndarray):
    try:
        out = motion(t)
        q, qd, qdd = (np.asarray(a, dtype=float) for a in out)
    except (TypeError, ValueError) as exc:
        if "outside the sampled interval" in str(exc):
            raise
        raise ValueError(
            f"motion(t) must return three arrays (q, qd, qdd) of shape t.shape + (2,): {exc}"
        ) from exc
    shape = np.shape(t) + (2,)
    for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
        if a.shape != shape:
            raise ValueError(
                f"motion(t) returned {name}_boat of shape {a.shape}, expected {shape} "
                "(columns y1, th1)"
            )
        if not np.all(np.isfinite(a)):
            bad = np.atleast_1d(t)[np.any(~np.isfinite(a.reshape(-1, 2)), axis=-1)]
            raise ValueError(
                f"motion returned non-finite {name}_boat (first at t = {bad[0]:g} s)"
            )
    return q, qd, qdd


# ----------------------------------------------------------------------------- inputs


def _known_inputs(inputs: Mapping | None) -> Callable[[np.ndarray], np.ndarray]:
    """Normalize ``{"M": value or f(t), "F": ...}`` to a function t -> (..., 2)."""
    if inputs is None:
        inputs = {}
    if not isinstance(inputs, Mapping):
        raise TypeError(
            f"inputs must be a mapping {{'M': ..., 'F': ...}}, got {type(inputs).__name__}"
        )
    wave = [n for n in inputs if n in WAVE_INPUTS]
    if wave:
        raise ValueError(f"{wave} are the unknowns of the reconstruction, not known inputs")
    check_names(list(inputs), KNOWN_INPUTS, "input")
    parts = []
    for name in KNOWN_INPUTS:
        value = inputs.get(name, 0.0)
        if callable(value):
            parts.append(value)
        else:
            v = float(value)
            if not np.isfinite(v):
                raise ValueError(f"input {name} must be finite, got {value!r}")
            parts.append(v)

    def known(t: np.ndarray) -> np.ndarray:
        cols = []
        for name, part in zip(KNOWN_INPUTS, parts, strict=True):
            v = np.broadcast_to(
                np.asarray(part(t) if callable(part) else part, dtype=float), np.shape(t)
            )
            if not np.all(np.isfinite(v)):
                raise ValueError(f"input {name}(t) is not finite")
            cols.append(v)
        return np.stack(cols, axis=-1)

    return known


# ----------------------------------------------------------------------------- core


class _Split:
    """Index bookkeeping and the batched linear solve of the module docstring."""

    def __init__(self, model: CraneModel) -> None:
        if not isinstance(model, CraneModel):
            raise TypeError(f"model must be a CraneModel, got {type(model).__name__}")
        self.model = model
        self.boat = np.array([model.coords.index(c) for c in BOAT_COORDS])
        self.free = np.array([i for i, c in enumerate(model.coords) if c not in BOAT_COORDS])
        self.free_names = tuple(model.coords[i] for i in self.free)
        self.wave = np.array([model.inputs.index(n) for n in WAVE_INPUTS])
        self.known = np.array([model.inputs.index(n) for n in KNOWN_INPUTS])

    def assemble(self, qb, qdb, qf, qdf):
        n = self.model.n
        shape = np.broadcast_shapes(qb.shape[:-1], qf.shape[:-1])
        q = np.empty(shape + (n,))
        qd = np.empty(shape + (n,))
        q[..., self.boat], q[..., self.free] = qb, qf
        qd[..., self.boat], qd[..., self.free] = qdb, qdf
        return q, qd

    def solve(self, q, qd, qddb, uk):
        """Free accelerations (..., nf) and wave forces (..., 2), batched."""
        m = self.model
        M = m.mass_matrix(q)
        S = m.input_matrix(q)
        rhs = (
            np.einsum("...aj,...j->...a", S[..., self.known], uk)
            - m.H(q, qd)
            - np.einsum("...ab,...b->...a", M[..., self.boat], qddb)
        )
        A = np.concatenate([M[..., self.free], -S[..., self.wave]], axis=-1)
        try:
            z = np.linalg.solve(A, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise ValueError(
                "the wave forces are not determined: the 2x2 system of the boat rows is "
                "singular (cos th1 = 0?)"
            ) from None
        nf = len(self.free)
        return z[..., :nf], z[..., nf:]


def signal_statistics(t, x) -> dict[str, float]:
    """Mean, amplitude, period and final value of a sampled signal.

    Parameters
    ----------
    t, x : array_like, shape (N,)
        Times [s] and values.

    Returns
    -------
    dict
        ``mean`` (time average, trapezoidal), ``amplitude`` (half peak-to-peak),
        ``period`` (mean spacing of the upward zero crossings of ``x - mean``, linearly
        interpolated; NaN with fewer than two), ``frequency`` (``2 pi / period``,
        rad/s), ``final`` (last value), ``t_start`` and ``t_end``.
    """
    t = _finite_1d(t, "t")
    x = _finite_1d(x, "x")
    if t.shape != x.shape or t.size < 2:
        raise ValueError(f"t and x must have the same length >= 2, got {t.shape}, {x.shape}")
    mean = float(trapezoid(x, t) / (t[-1] - t[0]))
    r = x - mean
    up = np.nonzero((r[:-1] < 0) & (r[1:] >= 0))[0]
    tc = t[up] - r[up] * (t[up + 1] - t[up]) / (r[up + 1] - r[up])
    period = float((tc[-1] - tc[0]) / (len(tc) - 1)) if len(tc) >= 2 else float("nan")
    return {
        "mean": mean,
        "amplitude": float(0.5 * (x.max() - x.min())),
        "period": period,
        "frequency": float(2 * np.pi / period) if np.isfinite(period) else float("nan"),
        "final": float(x[-1]),
        "t_start": float(t[0]),
        "t_end": float(t[-1]),
    }


@dataclass(frozen=True)
class WaveForceResult:
    """Wave forces reconstructed from a boat motion, with the free coordinates.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    Fw1, Fw2 : numpy.ndarray, shape (N,)
        Reconstructed wave forces at H1 and H2 [N].
    q, qd, qdd : numpy.ndarray, shape (N, n)
        All coordinates of the model, their rates and accelerations (boat ones as
        prescribed, free ones integrated).
    u : numpy.ndarray, shape (N, 4)
        The complete inputs ``(Fw1, Fw2, M, F)``: with ``q, qd, qdd`` they satisfy the
        model's equations of motion.
    coords : tuple of str
        Names of the columns of ``q``.
    free_coords : tuple of str
        The integrated coordinates (``("th2",)`` or ``("th2", "s")``).
    solver : dict
        ``method``, ``rtol``, ``atol``, ``nfev``, ``message`` of the integration.

    Examples
    --------
    The result unpacks like a tuple ``(t, Fw1, Fw2)``:

    >>> from crane_lti.cases.scenarios import measured_motion_2_3
    >>> res = reconstruct_wave_forces(CraneModel(lock_s=20.0), measured_motion_2_3(),
    ...                               np.linspace(0.0, 10.0, 11), [-0.0623], [-0.0011])
    >>> t, Fw1, Fw2 = res
    >>> Fw1.shape, res.free_coords
    ((11,), ('th2',))
    """

    t: np.ndarray
    Fw1: np.ndarray
    Fw2: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    coords: tuple[str, ...]
    free_coords: tuple[str, ...]
    solver: dict = field(default_factory=dict)

    def __iter__(self):
        return iter((self.t, self.Fw1, self.Fw2))

    def coordinate(self, name: str) -> np.ndarray:
        """Time history of one coordinate, e.g. ``"th2"``.

        Parameters
        ----------
        name : str
            A name of :attr:`coords`.

        Returns
        -------
        numpy.ndarray, shape (N,)
        """
        check_names(name, self.coords, "coordinate")
        return self.q[:, self.coords.index(name)]

    def rate(self, name: str) -> np.ndarray:
        """Time history of the rate of one coordinate.

        Parameters
        ----------
        name : str
            A name of :attr:`coords`.

        Returns
        -------
        numpy.ndarray, shape (N,)
        """
        check_names(name, self.coords, "coordinate")
        return self.qd[:, self.coords.index(name)]

    def summary(self, t_start: float | None = None) -> dict[str, dict[str, float]]:
        """Statistics of the forces and the free coordinates.

        Parameters
        ----------
        t_start : float, optional
            Only use samples with ``t >= t_start`` (e.g. to drop a transient).
            Default: all.

        Returns
        -------
        dict
            ``{"Fw1": stats, "Fw2": stats, "th2": stats[, "s": stats]}`` with the keys
            of :func:`signal_statistics`.
        """
        sel = np.ones(self.t.shape, dtype=bool) if t_start is None else self.t >= t_start
        if np.count_nonzero(sel) < 2:
            raise ValueError(f"fewer than two samples at t >= t_start = {t_start}")
        out = {
            "Fw1": signal_statistics(self.t[sel], self.Fw1[sel]),
            "Fw2": signal_statistics(self.t[sel], self.Fw2[sel]),
        }
        for name in self.free_coords:
            out[name] = signal_statistics(self.t[sel], self.coordinate(name)[sel])
        return out

    def plot(self, **kwargs):
        """Figure 2.4: Fw1, Fw2 and th2 against time; see
        :func:`crane_lti.plotting.inverse.plot_wave_forces`.

        Parameters
        ----------
        **kwargs
            Passed on to :func:`~crane_lti.plotting.inverse.plot_wave_forces`.

        Returns
        -------
        matplotlib.figure.Figure
        """
        return plot_wave_forces(self, **kwargs)


def reconstruct_wave_forces(
    model: CraneModel,
    motion,
    t,
    free0,
    free_rate0=None,
    inputs: Mapping | None = None,
    *,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float = np.inf,
) -> WaveForceResult:
    """Reconstruct the wave forces Fw1(t), Fw2(t) from the boat motion y1(t), th1(t).

    Parameters
    ----------
    model : CraneModel
        The crane model, free (coordinates y1, th1, th2, s) or with s locked.
    motion : callable or tuple
        Either ``motion(t) -> (q_boat, qd_boat, qdd_boat)``, each of shape
        ``t.shape + (2,)`` with columns (y1, th1) (e.g.
        :func:`crane_lti.cases.scenarios.measured_motion_2_3`), or sampled arrays
        ``(t_samples, y1, th1)``, differentiated by a quintic interpolating spline
        (:func:`motion_from_samples`; build it yourself for another degree).
    t : array_like, shape (N,)
        Output times [s], strictly increasing, N >= 2; ``t[0]`` is the initial time.
    free0 : array_like, shape (n_free,)
        Initial free coordinates: ``(th2,)`` for the locked model, ``(th2, s)`` else.
    free_rate0 : array_like, shape (n_free,), optional
        Their initial rates (default zero).
    inputs : mapping, optional
        Known inputs ``{"M": value or f(t), "F": value or f(t)}`` [N m, N]; missing
        ones are zero. ``f`` must accept arrays of times. With the rod locked, F has
        no effect (the lock takes it up), as in the model's input matrix.
    method : str, optional
        :func:`scipy.integrate.solve_ivp` method (default ``"DOP853"``).
    rtol, atol : float, optional
        Integration tolerances (defaults those of the report, 1e-10 and 1e-12);
        rtol in (0, 1e-2], atol > 0.
    max_step : float, optional
        Largest integration step [s], > 0 (default unbounded).

    Returns
    -------
    WaveForceResult

    Raises
    ------
    ValueError
        For wrong shapes, non-finite data, non-increasing times, unknown input names,
        a singular boat system.
    RuntimeError
        If the integration fails; the message gives the solver's message and the time
        reached.

    Examples
    --------
    >>> from crane_lti import CraneModel
    >>> from crane_lti.cases.scenarios import measured_motion_2_3
    >>> res = reconstruct_wave_forces(CraneModel(lock_s=20.0), measured_motion_2_3(),
    ...                               np.linspace(0, 300, 3001), [-0.0623], [-0.0011])
    >>> round(res.summary()["Fw1"]["amplitude"] / 1e7, 2)
    4.62
    """
    split = _Split(model)
    motion = _as_motion(motion)
    known = _known_inputs(inputs)
    t = _finite_1d(t, "t")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing with at least two times")
    nf = len(split.free)
    names = ", ".join(split.free_names)
    free0 = np.atleast_1d(np.asarray(free0, dtype=float))
    if free0.shape != (nf,):
        raise ValueError(f"free0 must have shape ({nf},) for the free coordinates ({names}), "
                         f"got {free0.shape}")
    if free_rate0 is None:
        free_rate0 = np.zeros(nf)
    free_rate0 = np.atleast_1d(np.asarray(free_rate0, dtype=float))
    if free_rate0.shape != (nf,):
        raise ValueError(f"free_rate0 must have shape ({nf},) for the rates of ({names}), "
                         f"got {free_rate0.shape}")
    for label, arr in (("free0", free0), ("free_rate0", free_rate0)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{label} contains non-finite values (NaN or inf)")
    rtol = as_float(rtol, "rtol", low=0.0, low_open=True, high=1e-2)
    atol = as_float(atol, "atol", low=0.0, low_open=True)
    max_step = as_float(max_step, "max_step", low=0.0, low_open=True, allow_inf=True)
    if t.size > MAX_SAMPLES:
        raise ValueError(f"t has {t.size} times; at most {MAX_SAMPLES} are stored")

    def rhs(time, z):
        qb, qdb, qddb = _eval_motion(motion, np.asarray(time))
        q, qd = split.assemble(qb, qdb, z[:nf], z[nf:])
        qddf, _ = split.solve(q, qd, qddb, known(np.asarray(time)))
        return np.concatenate([z[nf:], qddf])

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.concatenate([free0, free_rate0]), method=method,
        dense_output=True, rtol=rtol, atol=atol, max_step=max_step,
    )
    if not sol.success:
        reached = sol.t[-1] if sol.t.size else t[0]
        raise RuntimeError(
            f"integration of the free coordinates ({names}) failed at t = {reached:.15g} s "
            f"(of {t[-1]:.15g} s): {sol.message}"
        )
    z = sol.sol(t).T
    # all times at once: boat motion, model terms and the (n x n) solves, batched
    qb, qdb, qddb = _eval_motion(motion, t)
    uk = known(t)
    q, qd = split.assemble(qb, qdb, z[:, :nf], z[:, nf:])
    qddf, fw = split.solve(q, qd, qddb, uk)
    qdd = np.empty_like(q)
    qdd[:, split.boat], qdd[:, split.free] = qddb, qddf
    u = np.empty((t.size, 4))
    u[:, split.wave], u[:, split.known] = fw, uk
    return WaveForceResult(
        t=t, Fw1=fw[:, 0], Fw2=fw[:, 1], q=q, qd=qd, qdd=qdd, u=u,
        coords=model.coords, free_coords=split.free_names,
        solver={"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev),
                "message": str(sol.message)},
    )
