"""Closed-loop simulation of a continuous controller on the nonlinear model (legacy view).

The closed loop runs through the one simulation core:
``crane_lti.simulation.simulate(model, t_span, x0, inputs, controller=...,
loop=LoopSpec(saturation=...), options=SimOptions(...))`` (same argument order and
defaults as an open-loop run; the result is a
:class:`~crane_lti.simulation.SimulationResult` with the signal groups ``commands``,
``measured`` and ``controller_states``). :func:`simulate_closed_loop` keeps the
former signature ``(model, controller, x0, t_span, disturbance, ...)`` and tolerances
(``atol = 1e-10``) and returns the former :class:`ClosedLoopResult` view of that
result (``t, x, u = result``); an LQG controller runs on the reduced models and on
the ``DependentModel`` alike.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import check_names
from crane_lti.models.dependent import DependentModel
from crane_lti.models.geometry import COORDS
from crane_lti.simulation.front import simulate
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.simulation.options import SimOptions
from crane_lti.simulation.result import SimulationResult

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
        The full simulation result (for a ``DependentModel``: multipliers,
        ``h(q(t))``; solver statistics; the signal groups of the controller).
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


def simulate_closed_loop(
    model,
    controller,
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

    A view of ``simulate(model, t_span, x0, disturbance, controller=controller,
    t_eval=t_eval, loop=LoopSpec(saturation=saturation), options=SimOptions(method=method,
    rtol=rtol, atol=atol, max_step=max_step))``.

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
        A scipy method (``"RK45"``, ``"DOP853"``, ...).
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
    SimulationError
        If the integrator fails (a :class:`~crane_lti.errors.ConvergenceError`).
    """
    dependent = isinstance(model, DependentModel)
    states = (COORDS + tuple(c + "_dot" for c in COORDS) if dependent
              else tuple(getattr(model, "states", ())))
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (len(states),) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be {len(states)} finite states, got shape {x0.shape}")
    res = simulate(model, t_span, x0, disturbance, controller=controller, t_eval=t_eval,
                   loop=LoopSpec(saturation=saturation),
                   options=SimOptions(method=method, rtol=rtol, atol=atol, max_step=max_step))
    X = res.reduced if dependent else np.concatenate([res.q, res.qdot], axis=1)
    xh = res.signals.get("controller_states")
    return ClosedLoopResult(t=res.t, x=X, u=res.u, states=states, inputs=tuple(model.inputs),
                            nfev=int(res.stats.nfev),
                            x_hat=None if xh is None else xh.values, simulation=res)
