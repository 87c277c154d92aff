"""The checked options of one simulation, in one frozen object.

:func:`check_options` turns the keyword arguments of
:func:`crane_lti.simulation.simulate` into :class:`SimOptions` through
:mod:`crane_lti.checks` (one message format); the run paths read only this.

Guards: an :class:`Envelope` (on by default, :data:`DEFAULT_ENVELOPE`: capsize angle
``|th1|``, a range of ``s``, bounds on the rates, finite values) and a wall-time
limit. The envelope is checked on the initial state and after every accepted step on
every path: the scipy path in Python, the compiled path by the compiled
:func:`envelope_index` through the integrator's ``guard`` (so no excursion between
outputs is missed). With a wall-time limit the compiled path integrates in
:data:`GUARD_CHUNKS` chunks (one integrator call per chunk, continuing with
``h_next``) and checks the clock at each chunk end. A violation raises
:class:`~crane_lti.errors.DivergenceError` (time, signal, value) or
:class:`~crane_lti.errors.SimulationError` (wall time), with the partial result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from crane_lti.checks import as_bool, as_float, as_int, check_names, check_span

__all__ = ["METHODS", "STABILIZATIONS", "SCIPY_METHODS", "COMPILED_METHODS", "SimOptions",
           "Envelope", "DEFAULT_ENVELOPE", "REDUCED_SIGNALS", "envelope_index", "check_options",
           "GUARD_CHUNKS"]

#: Chunks of the compiled path when a wall-time limit is set.
GUARD_CHUNKS = 100

#: Accepted values of ``method``.
METHODS: tuple[str, ...] = ("auto", "dopri5", "dop853", "RK45", "DOP853", "Radau", "BDF",
                            "LSODA")
#: The compiled integrator's tableaus.
COMPILED_METHODS: tuple[str, ...] = ("dopri5", "dop853")
#: Methods run by scipy's solvers with the exact (Python) inputs.
SCIPY_METHODS: tuple[str, ...] = ("RK45", "DOP853", "Radau", "BDF", "LSODA")
#: Accepted values of ``stabilization`` (dependent model only).
STABILIZATIONS: tuple[str, ...] = ("baumgarte", "projection", "both", "none")


#: Names of the reduced state the envelope reads.
REDUCED_SIGNALS: tuple[str, ...] = ("y1", "th1", "th2", "s", "y1dot", "th1dot", "th2dot",
                                    "sdot")


@dataclass(frozen=True)
class Envelope:
    """Bounds a simulation must stay in (checked on the reduced state at every step).

    The defaults are physical limits that no legitimate run of the crane comes near
    (measured: the seed scenario, JONSWAP seas up to Hs = 6 m, Tp = 12 s and the report's
    waves, 300 s each, stay within a fifth of each bound: ``|th1| <= 0.27`` rad, ``s`` in
    [19.5, 25] m, ``|y1dot| <= 2.5`` m/s, ``|sdot| <= 0.8`` m/s, angular rates below
    0.32 rad/s) and that a diverging run crosses within a few steps. ``th2`` is not bounded (the arm
    may turn any number of times); ``y1`` only has to stay finite.

    The rate bounds are the energy bound: the kinetic energy of the run is at most
    ``(1/2) (m_total v_max^2 + J w_max^2)``; the work the inputs can do is not known
    before the run (the inputs are arbitrary callables), so a bound on energy growth
    is a bound on the rates relative to a physical scale: ``v_max`` = 100 m/s is
    about three times the free-fall speed over the crane's 50 m height
    (``sqrt(2 g 50 m)`` = 32 m/s) and ``w_max`` = 20 rad/s is three turns of the arm per
    second, about nine times the highest natural frequency of the crane (2.25 rad/s).

    Parameters
    ----------
    th1_max : float, optional
        Capsize angle: largest ``|th1|`` [rad] (default pi/2: the hull on its side; every
        equilibrium of the default box has ``|th1| < 1.49``).
    s_min : float, optional
        Smallest telescope extension ``s`` [m] (default 0: the rod through the joint).
    s_max : float, optional
        Largest extension [m] (default 200, ten times the unstretched rod).
    v_max : float, optional
        Largest ``|y1dot|`` and ``|sdot|`` [m/s] (default 100).
    w_max : float, optional
        Largest ``|th1dot|`` and ``|th2dot|`` [rad/s] (default 20).

    Notes
    -----
    Non-finite values of any reduced signal are always a violation. ``inf`` switches
    a bound off; ``envelope=None`` in :func:`crane_lti.simulation.simulate` switches the
    check off entirely.
    """

    th1_max: float = float(np.pi / 2)
    s_min: float = 0.0
    s_max: float = 200.0
    v_max: float = 100.0
    w_max: float = 20.0

    def __post_init__(self) -> None:
        as_float(self.th1_max, "th1_max", low=0.0, low_open=True, allow_inf=True)
        as_float(self.s_min, "s_min", allow_inf=True)
        as_float(self.s_max, "s_max", allow_inf=True)
        as_float(self.v_max, "v_max", low=0.0, low_open=True, allow_inf=True)
        as_float(self.w_max, "w_max", low=0.0, low_open=True, allow_inf=True)
        if not self.s_min < self.s_max:
            raise ValueError(f"s_min must be < s_max, got {self.s_min!r}, {self.s_max!r}")

    @property
    def limits(self) -> np.ndarray:
        """``[th1_max, s_min, s_max, v_max, w_max]``, the array of :func:`envelope_index`."""
        return np.array([self.th1_max, self.s_min, self.s_max, self.v_max, self.w_max],
                        dtype=float)

    def violation(self, red) -> tuple[str, float] | None:
        """The first violated bound of a reduced state ``(y1, th1, th2, s, rates)``.

        Parameters
        ----------
        red : array_like, shape (8,)
            Reduced state.

        Returns
        -------
        (str, float) or None
            Signal name and value, or None inside the envelope.
        """
        red = np.ascontiguousarray(red, dtype=float)
        i = envelope_index(red, self.limits)
        return None if i < 0 else (REDUCED_SIGNALS[i], float(red[i]))


@njit(cache=True)
def envelope_index(red, limits):  # pragma: no cover - compiled
    """Index of the first reduced signal outside the envelope, or -1 (compiled).

    Parameters
    ----------
    red : numpy.ndarray, shape (8,)
        Reduced state ``(y1, th1, th2, s, y1dot, th1dot, th2dot, sdot)``.
    limits : numpy.ndarray, shape (5,)
        :attr:`Envelope.limits`.

    Returns
    -------
    int
    """
    for i in range(8):
        if not np.isfinite(red[i]):
            return i
    if abs(red[1]) > limits[0]:
        return 1
    if red[3] < limits[1] or red[3] > limits[2]:
        return 3
    if abs(red[4]) > limits[3]:
        return 4
    if abs(red[7]) > limits[3]:
        return 7
    if abs(red[5]) > limits[4]:
        return 5
    if abs(red[6]) > limits[4]:
        return 6
    return -1


#: The default envelope of every simulation.
DEFAULT_ENVELOPE = Envelope()
#: :attr:`Envelope.limits` of no envelope (every bound infinite): a guard that never trips.
NO_LIMITS = np.array([np.inf, -np.inf, np.inf, np.inf, np.inf])


@dataclass(frozen=True, eq=False)
class SimOptions:
    """Checked options of one simulation (see :func:`crane_lti.simulation.simulate`).

    Attributes
    ----------
    t0, t1 : float
        Time span [s].
    method : str
        One of :data:`METHODS`.
    rtol : float
        Relative tolerance.
    atol : numpy.ndarray, shape (n_state,)
        Absolute tolerances.
    atol_given : float or list of float
        ``atol`` as given (for the statistics).
    max_step : float
        Largest step [s].
    first_step : float or None
        First step [s].
    t_eval : numpy.ndarray or None
        Output times.
    stabilization : str or None
        Dependent model: one of :data:`STABILIZATIONS`.
    alpha, beta : float
        Baumgarte parameters.
    project_initial : bool
        Project an inconsistent dependent x0.
    consistency_tol, projection_tol : float
        Tolerances of the initial state check and of the projection.
    input_dt : float
        Input grid spacing of the compiled path [s].
    feedback : bool or None
        How to read a callable ``inputs``.
    max_steps : int
        Step limit (accepted plus rejected, where the solver tells).
    envelope : Envelope or None
        Divergence envelope.
    max_wall_time_s : float
        Wall-time limit of the integration [s].
    """

    t0: float
    t1: float
    method: str
    rtol: float
    atol: np.ndarray
    atol_given: float | list
    max_step: float
    first_step: float | None
    t_eval: np.ndarray | None
    stabilization: str | None
    alpha: float
    beta: float
    project_initial: bool
    consistency_tol: float
    projection_tol: float
    input_dt: float
    feedback: bool | None
    max_steps: int
    envelope: Envelope | None = None
    max_wall_time_s: float = np.inf

    @property
    def guarded(self) -> bool:
        """Whether an envelope or a wall-time limit is set."""
        return self.envelope is not None or np.isfinite(self.max_wall_time_s)

    @property
    def timed(self) -> bool:
        """Whether a wall-time limit is set."""
        return bool(np.isfinite(self.max_wall_time_s))


def check_options(n_state: int, t_span, *, method, rtol, atol, max_step, first_step, t_eval,
                  stabilization, alpha, beta, project_initial, consistency_tol,
                  projection_tol, input_dt, feedback, max_steps, envelope=DEFAULT_ENVELOPE,
                  max_wall_time_s=np.inf) -> SimOptions:
    """Check every option of :func:`crane_lti.simulation.simulate` once.

    Parameters
    ----------
    n_state : int
        Number of states (for ``atol``).
    t_span : (float, float)
        Time span [s].
    method, rtol, atol, max_step, first_step, t_eval, stabilization : optional
        See :func:`crane_lti.simulation.simulate`.
    alpha, beta, project_initial, consistency_tol, projection_tol : optional
        See :func:`crane_lti.simulation.simulate`.
    input_dt, feedback, max_steps, envelope, max_wall_time_s : optional
        See :func:`crane_lti.simulation.simulate`.

    Returns
    -------
    SimOptions

    Raises
    ------
    ValueError, TypeError
        Naming the argument and the accepted range.
    """
    check_names(method, METHODS, "method")
    if stabilization is not None:
        check_names(stabilization, STABILIZATIONS, "stabilization")
    t0, t1 = check_span(t_span)
    eps100 = 100 * np.finfo(float).eps
    rtol = as_float(rtol, "rtol", low=eps100)
    if isinstance(atol, bool | np.bool_):
        raise TypeError(f"atol must be a number > 0 or {n_state} of them, got {atol!r}")
    atol_arr = np.asarray(atol, dtype=float)
    if atol_arr.ndim == 0:
        atol_arr = np.full(n_state, float(atol_arr))
    if atol_arr.shape != (n_state,) or not np.all(np.isfinite(atol_arr)) or np.any(atol_arr <= 0):
        raise ValueError(f"atol must be a number > 0 or {n_state} of them, got {atol!r}")
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
            raise ValueError("t_eval must be a non-empty 1-D array of finite times")
        if np.any(np.diff(t_eval) <= 0):
            raise ValueError("t_eval must be strictly increasing")
        if t_eval[0] < t0 or t_eval[-1] > t1:
            raise ValueError(f"t_eval must lie within t_span = ({t0}, {t1})")
    return SimOptions(
        t0=t0, t1=t1, method=method, rtol=rtol, atol=atol_arr,
        atol_given=atol if np.ndim(atol) == 0 else list(atol_arr),
        max_step=as_float(max_step, "max_step", low=0.0, low_open=True, allow_inf=True),
        first_step=None if first_step is None else as_float(first_step, "first_step", low=0.0,
                                                            low_open=True),
        t_eval=t_eval, stabilization=stabilization,
        alpha=as_float(alpha, "alpha", low=0.0), beta=as_float(beta, "beta", low=0.0),
        project_initial=as_bool(project_initial, "project_initial"),
        consistency_tol=as_float(consistency_tol, "consistency_tol", low=0.0, low_open=True),
        projection_tol=as_float(projection_tol, "projection_tol", low=0.0, low_open=True),
        input_dt=as_float(input_dt, "input_dt", low=0.0, low_open=True),
        feedback=None if feedback is None else as_bool(feedback, "feedback"),
        max_steps=as_int(max_steps, "max_steps", low=1),
        envelope=_check_envelope(envelope),
        max_wall_time_s=as_float(max_wall_time_s, "max_wall_time_s", low=0.0, low_open=True,
                                 allow_inf=True),
    )


def _check_envelope(envelope):
    if envelope is None or isinstance(envelope, Envelope):
        return envelope
    raise TypeError(f"envelope must be an Envelope or None, got {type(envelope).__name__}")
