"""The numerics of a simulation, in one frozen object checked once.

:class:`SimOptions` is ``simulate(..., options=SimOptions(...))``: the method, the
tolerances, the steps, the stabilization, the input grid and the guards, checked when
made through :mod:`crane_lti.checks` (one message format). :meth:`SimOptions.bind`
adds what one run knows (time span, output times, number of states); the run paths
read only the bound options.

Guards: an :class:`Envelope` (on by default, :data:`DEFAULT_ENVELOPE`: capsize angle
``|th1|``, a range of ``s``, bounds on the rates, finite values) and a wall-time
limit. The envelope is checked on the initial state and after every accepted step on
every path: the scipy path in Python, the compiled path by the compiled
:func:`envelope_index` through the integrator's ``guard`` (so no excursion between
outputs is missed). With a wall-time limit the compiled path integrates in
:data:`GUARD_CHUNKS` chunks, each in integrator calls of at most
:data:`~crane_lti.simulation.bounds.STEP_CHUNK` steps (continuing with ``h_next``: the
same steps), and checks the clock after each call (see
:mod:`crane_lti.simulation.bounds`). A violation raises
:class:`~crane_lti.errors.DivergenceError` (time, signal, value) or
:class:`~crane_lti.errors.SimulationError` (wall time), with the partial result.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from crane_lti.checks import as_bool, as_float, as_int, check_names, check_span
from crane_lti.simulation.bounds import MAX_OUTPUT_TIMES, check_size

__all__ = ["METHODS", "STABILIZATIONS", "SCIPY_METHODS", "COMPILED_METHODS", "SimOptions",
           "Envelope", "DEFAULT_ENVELOPE", "REDUCED_SIGNALS", "envelope_index", "GUARD_CHUNKS"]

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
    a bound off; ``SimOptions(envelope=None)`` switches the check off entirely.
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


@dataclass(frozen=True)
class SimOptions:
    """The numerics of a simulation, checked once when made (frozen).

    ``simulate(model, t_span, x0, inputs, options=SimOptions(rtol=1e-10))``; the
    defaults are :func:`crane_lti.simulation.simulate`'s. A variant is
    ``dataclasses.replace(options, method="RK45")`` (checked again).

    Parameters
    ----------
    method : str, optional
        One of :data:`METHODS`: ``"dopri5"`` / ``"dop853"`` compiled (dependent model,
        open loop, gridded inputs), a scipy method with the exact inputs, or ``"auto"``
        (default: ``"dop853"`` for an open-loop dependent model whose inputs resolve on
        the input grid: at the same tolerance it errs 2.7 times less than ``"dopri5"``
        on the seed scenario and is faster, docs/simulation.md; else ``"RK45"``; a
        sampled-data loop: ``"dopri5"``). See :mod:`crane_lti.simulation`.
    rtol : float, optional
        Relative tolerance (>= 100 eps; default 1e-8).
    atol : float or sequence of float, optional
        Absolute tolerance (> 0; default 1e-8), scalar or one per state (the length is
        checked by the run, which knows the number of states).
    max_step : float, optional
        Largest step [s] (> 0, inf allowed, the default).
    first_step : float, optional
        First step [s]; chosen automatically if omitted.
    stabilization : str, optional
        Dependent model only: ``"baumgarte"`` (default), ``"projection"`` (no Baumgarte
        terms; positions and velocities projected onto the constraint manifold after
        every step and at every output time), ``"both"`` or ``"none"``.
    alpha, beta : float, optional
        Baumgarte parameters of (1.101) (defaults 10 and 1; >= 0).
    project_initial : bool, optional
        Project an inconsistent dependent x0 onto the constraints instead of raising.
    consistency_tol : float, optional
        Largest ``|h|`` and ``|W^T qdot|`` accepted in a dependent x0 (default 1e-8).
    projection_tol : float, optional
        Position tolerance ``max |h|`` of the projection (default 1e-12).
    input_dt : float, optional
        Sampling interval of open-loop inputs for the compiled methods [s] (default
        2e-3; linear interpolation in between, checked at the midpoints against
        ``INPUT_TOL``).
    max_steps : int, optional
        Step limit (accepted plus rejected where the solver tells; accepted for the
        implicit scipy methods; default 1e7).
    envelope : Envelope or None, optional
        Divergence envelope (capsize angle ``|th1|``, range of ``s``, rate bounds,
        finite values), checked on the initial state and after every accepted step on
        every path; default :data:`DEFAULT_ENVELOPE` (limits no legitimate run comes
        near, see :class:`Envelope`); None: no check.
    max_wall_time_s : float, optional
        Wall-time limit of the run [s] (default: none): one clock from before the input
        grid is sampled, checked at least every second of wall time on every path
        (:class:`~crane_lti.simulation.bounds.WallClock`).

    Attributes
    ----------
    t0, t1, t_eval, atol_array
        Set by :meth:`bind` for one run (None until then; not compared): the time
        span, the checked output times and ``atol`` as one value per state.

    Raises
    ------
    ValueError, TypeError
        Naming the option and the accepted range.
    """

    method: str = "auto"
    rtol: float = 1e-8
    atol: float | tuple[float, ...] = 1e-8
    max_step: float = np.inf
    first_step: float | None = None
    stabilization: str | None = None
    alpha: float = 10.0
    beta: float = 1.0
    project_initial: bool = False
    consistency_tol: float = 1e-8
    projection_tol: float = 1e-12
    input_dt: float = 2e-3
    max_steps: int = 10_000_000
    envelope: Envelope | None = DEFAULT_ENVELOPE
    max_wall_time_s: float = np.inf
    t0: float | None = field(default=None, kw_only=True, repr=False, compare=False)
    t1: float | None = field(default=None, kw_only=True, repr=False, compare=False)
    t_eval: np.ndarray | None = field(default=None, kw_only=True, repr=False, compare=False)
    atol_array: np.ndarray | None = field(default=None, kw_only=True, repr=False,
                                          compare=False)

    def __post_init__(self) -> None:
        check_names(self.method, METHODS, "method")
        if self.stabilization is not None:
            check_names(self.stabilization, STABILIZATIONS, "stabilization")
        first = self.first_step
        checked = dict(
            rtol=as_float(self.rtol, "rtol", low=100 * np.finfo(float).eps),
            atol=_check_atol(self.atol),
            max_step=as_float(self.max_step, "max_step", low=0.0, low_open=True,
                              allow_inf=True),
            first_step=None if first is None else as_float(first, "first_step", low=0.0,
                                                           low_open=True),
            alpha=as_float(self.alpha, "alpha", low=0.0),
            beta=as_float(self.beta, "beta", low=0.0),
            project_initial=as_bool(self.project_initial, "project_initial"),
            consistency_tol=as_float(self.consistency_tol, "consistency_tol", low=0.0,
                                     low_open=True),
            projection_tol=as_float(self.projection_tol, "projection_tol", low=0.0,
                                    low_open=True),
            input_dt=as_float(self.input_dt, "input_dt", low=0.0, low_open=True),
            max_steps=as_int(self.max_steps, "max_steps", low=1),
            envelope=_check_envelope(self.envelope),
            max_wall_time_s=as_float(self.max_wall_time_s, "max_wall_time_s", low=0.0,
                                     low_open=True, allow_inf=True),
        )
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def bind(self, n_state: int, t_span, t_eval=None) -> SimOptions:
        """These options for one run: its time span, output times and number of states.

        Parameters
        ----------
        n_state : int
            Number of states (for ``atol``).
        t_span : (float, float)
            Time span [s].
        t_eval : array_like, optional
            Output times inside ``t_span``, increasing; at most
            :data:`~crane_lti.simulation.bounds.MAX_OUTPUT_TIMES`.

        Returns
        -------
        SimOptions
            With ``t0``, ``t1``, ``t_eval`` and ``atol_array`` set.

        Raises
        ------
        ValueError
            For a bad span, bad or too many output times or ``atol`` of the wrong
            length.
        """
        t0, t1 = check_span(t_span)
        atol = np.asarray(self.atol, dtype=float)
        atol = np.full(n_state, float(atol)) if atol.ndim == 0 else atol
        if atol.shape != (n_state,):
            raise ValueError(f"atol must be a number > 0 or {n_state} of them, got "
                             f"{self.atol!r}")
        return replace(self, t0=t0, t1=t1, t_eval=_check_t_eval(t_eval, t0, t1, n_state),
                       atol_array=atol)

    @property
    def atol_given(self) -> float | list:
        """``atol`` as given: a number, or a list of one per state (for the statistics)."""
        return self.atol if np.ndim(self.atol) == 0 else list(np.asarray(self.atol))

    @property
    def guarded(self) -> bool:
        """Whether an envelope or a wall-time limit is set."""
        return self.envelope is not None or np.isfinite(self.max_wall_time_s)

    @property
    def timed(self) -> bool:
        """Whether a wall-time limit is set."""
        return bool(np.isfinite(self.max_wall_time_s))


def _check_atol(atol) -> float | tuple[float, ...]:
    """A number > 0, or a tuple of them (one per state)."""
    text = f"atol must be a number > 0 or one per state, got {atol!r}"
    if isinstance(atol, bool | np.bool_):
        raise TypeError(text)
    try:
        arr = np.asarray(atol, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(text) from None
    if arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(text)
    return float(arr) if arr.ndim == 0 else tuple(float(a) for a in arr)


def _check_t_eval(t_eval, t0: float, t1: float, n_state: int) -> np.ndarray | None:
    """Output times: a non-empty, strictly increasing 1-D array inside ``(t0, t1)``, of at
    most ``MAX_OUTPUT_TIMES`` times (the states, rates and accelerations at each)."""
    if t_eval is None:
        return None
    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
        raise ValueError("t_eval must be a non-empty 1-D array of finite times")
    check_size(t_eval.size, MAX_OUTPUT_TIMES, "MAX_OUTPUT_TIMES", "t_eval has", "times",
               8 * (3 * n_state + 4), "give fewer output times (the run stores the state "
               "only at t_eval)")
    if np.any(np.diff(t_eval) <= 0):
        raise ValueError("t_eval must be strictly increasing")
    if t_eval[0] < t0 or t_eval[-1] > t1:
        raise ValueError(f"t_eval must lie within t_span = ({t0}, {t1})")
    return t_eval


def _check_envelope(envelope):
    if envelope is None or isinstance(envelope, Envelope):
        return envelope
    raise TypeError(f"envelope must be an Envelope or None, got {type(envelope).__name__}")
