"""Closed-loop simulation of a state feedback on the nonlinear reduced model.

``u(t, x) = sat(u0 - K (x - x0)) + d(t)``: the static feedback of a
:class:`~crane_lti.controllers.StateFeedback` (designed on a linearization at
``(x0, u0)``), optional saturation of the actuated inputs, and open-loop disturbances
(e.g. wave forces) added to all inputs; integrated with
:func:`scipy.integrate.solve_ivp`. An :class:`~crane_lti.controllers.LQGController`
is simulated with its estimator: ``d x_hat = A_c x_hat + L (y(x) - y(x0))``,
``u = sat(u0 - K x_hat) + d(t)``, where ``y(x)`` are the nonlinear model's outputs
(the estimator assumes the unsaturated command).

A static feedback runs through :func:`crane_lti.simulate.simulate`, so it can be
validated on the reduced model (``CraneModel``, ``LinearPlant``) and on the full
9-coordinate crane (``DependentModel``, with its multipliers and constraint drift in
:attr:`ClosedLoopResult.simulation`). An LQG controller adds estimator states and is
integrated here with :func:`scipy.integrate.solve_ivp` on the reduced models.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..dependent import DependentModel
from ..errors import ConvergenceError
from ..geometry import COORDS, INPUTS
from ..nonlinear import SecondOrderSystem
from ..simulate import SimulationResult, simulate
from ..validation import check_names
from .lqg import LQGController
from .statefeedback import StateFeedback

__all__ = ["ClosedLoopResult", "simulate_closed_loop"]


@dataclass(frozen=True, repr=False, eq=False)
class ClosedLoopResult:
    """Time histories of a closed-loop simulation, with names.

    Unpacks as ``t, x, u = result``.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    x : numpy.ndarray, shape (N, n)
        States (absolute), columns ``states``.
    u : numpy.ndarray, shape (N, 4)
        Applied inputs (absolute, after saturation, with disturbances), columns
        ``inputs``.
    states, inputs : tuple of str
        Names.
    nfev : int
        Right-hand-side evaluations.
    x_hat : numpy.ndarray or None
        Estimated state deviations ``x_hat`` (N, n) of an LQG controller, else None.
    simulation : SimulationResult or None
        The full simulation result of a static feedback (for a ``DependentModel``:
        multipliers, ``h(q(t))``, solver statistics), else None.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    nfev: int
    x_hat: np.ndarray | None = None
    simulation: SimulationResult | None = None

    def __iter__(self):
        """Unpack as ``(t, x, u)``."""
        return iter((self.t, self.x, self.u))

    def __repr__(self) -> str:
        return f"ClosedLoopResult({self.t.size} samples, t = {self.t[0]:g} .. {self.t[-1]:g} s)"

    def state(self, name: str) -> np.ndarray:
        """One state history by name.

        Parameters
        ----------
        name : str
            State name, e.g. ``"th2"``.
        """
        check_names(name, self.states, "state")
        return self.x[:, self.states.index(name)]

    def input(self, name: str) -> np.ndarray:
        """One applied input history by name.

        Parameters
        ----------
        name : str
            Input name, e.g. ``"M"``.
        """
        check_names(name, self.inputs, "input")
        return self.u[:, self.inputs.index(name)]


def _disturbance(disturbance, inputs: tuple[str, ...]) -> Callable[[float], np.ndarray]:
    m = len(inputs)
    if disturbance is None:
        return lambda t: np.zeros(m)
    if isinstance(disturbance, Mapping):
        check_names(list(disturbance), inputs, "disturbance input")
        items = [(inputs.index(k), v) for k, v in disturbance.items()]
        for k, v in disturbance.items():
            if not callable(v) and not np.isfinite(float(v)):
                raise ValueError(f"disturbance[{k!r}] must be finite or callable, got {v!r}")

        def d(t):
            out = np.zeros(m)
            for i, v in items:
                out[i] = v(t) if callable(v) else v
            return out

        return d
    if callable(disturbance):
        def d(t):
            out = np.asarray(disturbance(t), dtype=float)
            if out.shape != (m,):
                raise ValueError(f"disturbance(t) must return shape ({m},) for {inputs}, "
                                 f"got {out.shape}")
            return out

        return d
    raise TypeError("disturbance must be None, a mapping {input: value or f(t)} or a "
                    "callable d(t) -> array of all inputs")


def _saturation(saturation, fb: StateFeedback, m: int):
    """Lower and upper limits of all absolute inputs (infinite where not given)."""
    lo, hi = np.full(m, -np.inf), np.full(m, np.inf)
    if saturation is None:
        return lo, hi
    if not isinstance(saturation, Mapping):
        raise TypeError("saturation must be a mapping {input: max |u| or (lo, hi)}")
    check_names(list(saturation), fb.inputs, "actuated input")
    for k, v in saturation.items():
        i = fb.plant.inputs.index(k)
        if np.ndim(v) == 0:
            v = float(v)
            if not v > 0:
                raise ValueError(f"saturation[{k!r}] must be > 0, got {v!r}")
            lo[i], hi[i] = -v, v
        else:
            lo[i], hi[i] = (float(a) for a in v)
            if not lo[i] < hi[i]:
                raise ValueError(f"saturation[{k!r}] must be (lo, hi) with lo < hi, got {v!r}")
    return lo, hi


def simulate_closed_loop(
    model: SecondOrderSystem | DependentModel,
    controller: StateFeedback | LQGController,
    x0,
    t_span,
    disturbance=None,
    *,
    saturation: Mapping | None = None,
    t_eval=None,
    method: str = "RK45",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float = np.inf,
) -> ClosedLoopResult:
    """Simulate the nonlinear model under the state feedback ``u0 - K (x - x0)``.

    Parameters
    ----------
    model : CraneModel, LinearPlant or DependentModel
        The plant (the same coordinates as the controller's linearization; a
        ``DependentModel`` is the full crane, read in ``(y1, th1, th2, s)``).
    controller : StateFeedback or LQGController
        A static feedback (from :func:`lqr`, :func:`place_poles`, the LMI designs),
        or an observer-based controller (:func:`lqg`), whose estimate starts at the
        operating point (``x_hat = 0``) and is driven by the model's outputs.
    x0 : array_like, shape (2n,)
        Initial state (absolute), in the reduced states of the controller.
    t_span : (float, float)
        Start and end time [s].
    disturbance : mapping or callable, optional
        Open-loop inputs added to all inputs: ``{"Fw1": 1e5, "Fw2": f}`` with values
        or functions of t, or ``d(t) -> array (4,)``.
    saturation : mapping, optional
        ``{input: max |u - 0|}`` or ``{input: (lo, hi)}``: limits on the absolute
        feedback input of actuated inputs (applied before the disturbance).
    t_eval : array_like, optional
        Output times (default: the integrator's steps).
    method : str, optional
        :func:`scipy.integrate.solve_ivp` method.
    rtol, atol : float, optional
        Integration tolerances.
    max_step : float, optional
        Largest step [s].

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    ValueError
        Mismatched states, bad ``x0``, ``t_span``, disturbance or saturation.
    ConvergenceError
        If the integrator fails.
    """
    lqg = controller if isinstance(controller, LQGController) else None
    if lqg is not None:
        controller = lqg.regulator
    if not isinstance(controller, StateFeedback):
        raise TypeError("controller must be a StateFeedback or an LQGController, got "
                        f"{type(controller).__name__}")
    dependent = isinstance(model, DependentModel)
    if not (dependent or isinstance(model, SecondOrderSystem)):
        raise TypeError("model must be a CraneModel, LinearPlant or DependentModel, got "
                        f"{type(model).__name__}")
    if dependent:
        states = COORDS + tuple(c + "_dot" for c in COORDS)
        inputs = INPUTS
        if lqg is not None:
            raise ValueError("an LQG controller is simulated on the reduced models "
                             "(CraneModel, LinearPlant); use its regulator on a DependentModel")
    else:
        states, inputs = tuple(model.states), tuple(model.inputs)
    if states != tuple(controller.states) or inputs != tuple(controller.plant.inputs):
        raise ValueError(f"controller states {controller.states} do not match the model's "
                         f"{states}")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (len(states),) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be {len(states)} finite states, got shape {x0.shape}")
    t0, t1 = (float(v) for v in t_span)
    if not t1 > t0:
        raise ValueError(f"t_span must be (t0, t1) with t1 > t0, got {t_span!r}")
    d = _disturbance(disturbance, inputs)
    lo, hi = _saturation(saturation, controller, len(inputs))

    n = x0.size
    if lqg is None:
        def u_of(t, z):
            return np.clip(controller.control(z), lo, hi) + d(t)

        res = simulate(model, (t0, t1), x0, u_of, method=method, rtol=rtol, atol=atol,
                       max_step=max_step, t_eval=t_eval)
        X = res.reduced if dependent else np.concatenate([res.q, res.qdot], axis=1)
        return ClosedLoopResult(t=res.t, x=X, u=res.u, states=states, inputs=inputs,
                                nfev=int(res.stats["nfev"]), simulation=res)
    ctrl = lqg.controller
    Ac, Lc = np.asarray(ctrl.A), np.asarray(ctrl.B)
    meas = list(lqg.observer.outputs)
    y0 = model.outputs(controller.x0, meas)
    xref = controller.x0

    def u_of(t, z):
        # the regulator acts on the estimate: u0 - K x_hat
        return np.clip(controller.control(xref + z[n:]), lo, hi) + d(t)

    def rhs(t, z):
        x, xh = z[:n], z[n:]
        dy = model.outputs(x, meas) - y0
        return np.concatenate([model.state_derivative(x, u_of(t, z)), Ac @ xh + Lc @ dy])

    z0 = np.concatenate([x0, np.zeros(n)])
    sol = solve_ivp(rhs, (t0, t1), z0, method=method, rtol=rtol, atol=atol,
                    max_step=max_step, t_eval=t_eval)
    if not sol.success:
        raise ConvergenceError(f"simulate_closed_loop: {method} failed: {sol.message}")
    Z = sol.y.T
    U = np.array([u_of(t, z) for t, z in zip(sol.t, Z, strict=True)])
    return ClosedLoopResult(t=sol.t, x=Z[:, :n], u=U, states=states, inputs=inputs,
                            nfev=int(sol.nfev), x_hat=Z[:, n:])
