"""Continuous controllers in the loop: a static state feedback and LQG.

:func:`controller_loop` turns a :class:`~crane_lti.controllers.StateFeedback` or an
:class:`~crane_lti.controllers.LQGController` into what the run paths need:

* a static feedback is a closed-loop input ``u(t, x) = sat(u0 - K (x - x0)) + d(t)``
  (``x`` the reduced state; ``d`` the open-loop ``inputs``, e.g. wave forces);
* LQG adds the estimator states ``x_hat``: ``d x_hat = A_c x_hat + L (y(x) - y(x0))``,
  ``u = sat(u0 - K x_hat) + d(t)`` with ``y(x)`` the measured outputs of the reduced
  state (the estimator assumes the unsaturated command).

The signals recorded are ``"commands"`` (``<input>_cmd``, the saturated feedback
part), ``"measured"`` (``<output>_meas``, LQG) and ``"controller_states"``
(``xhat_<state>``, LQG).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from crane_lti.checks import as_float, check_names
from crane_lti.controllers.outputfeedback import LQGController
from crane_lti.controllers.statefeedback import StateFeedback
from crane_lti.models.geometry import COORDS
from crane_lti.models.nonlinear import CraneModel
from crane_lti.simulation.result import SignalGroup

__all__ = ["ControllerLoop", "controller_loop"]


def _saturation(saturation, fb, m: int):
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
            v = as_float(v, f"saturation[{k!r}]", low=0.0, low_open=True)
            lo[i], hi[i] = -v, v
        else:
            lo[i], hi[i] = (as_float(a, f"saturation[{k!r}]") for a in v)
            if not lo[i] < hi[i]:
                raise ValueError(f"saturation[{k!r}] must be (lo, hi) with lo < hi, got {v!r}")
    return lo, hi


class ControllerLoop:
    """A continuous controller ready for the run paths (see the module notes).

    Parameters
    ----------
    regulator : StateFeedback
        The state feedback (of an LQG: its regulator).
    lqg : LQGController or None
        The LQG controller, if any.
    lo, hi : numpy.ndarray
        Saturation limits of all inputs.
    disturbance : callable
        ``d(t) -> (4,)``, the open-loop inputs.
    outputs : callable or None
        ``outputs(x_reduced, names) -> y`` of the plant (LQG).
    """

    def __init__(self, regulator, lqg, lo, hi, disturbance: Callable, outputs) -> None:
        self.regulator = regulator
        self.lqg = lqg
        self.lo, self.hi = lo, hi
        self.d = disturbance
        self.n = len(regulator.states)
        self.cmd_names = tuple(f"{i}_cmd" for i in regulator.plant.inputs)
        if lqg is None:
            self.n_extra = 0
            return
        ctrl = lqg.controller
        self.Ac, self.Lc = np.asarray(ctrl.A), np.asarray(ctrl.B)
        self.meas = tuple(lqg.observer.outputs)
        self.outputs = outputs
        self.y0 = outputs(regulator.x0, list(self.meas))
        self.n_extra = self.n

    def command(self, x_red: np.ndarray, xhat: np.ndarray | None = None) -> np.ndarray:
        """The saturated feedback (all plant inputs, absolute).

        Parameters
        ----------
        x_red : numpy.ndarray
            Reduced state (static feedback).
        xhat : numpy.ndarray, optional
            Estimate (LQG).
        """
        x = x_red if self.lqg is None else self.regulator.x0 + xhat
        return np.clip(self.regulator.control(x), self.lo, self.hi)

    def estimator_rate(self, x_red: np.ndarray, xhat: np.ndarray) -> np.ndarray:
        """``A_c x_hat + L (y(x) - y(x0))``.

        Parameters
        ----------
        x_red : numpy.ndarray
            Reduced state.
        xhat : numpy.ndarray
            Estimate.
        """
        dy = self.outputs(x_red, list(self.meas)) - self.y0
        return self.Ac @ xhat + self.Lc @ dy

    def signals(self, T: np.ndarray, X_red: np.ndarray, Xhat: np.ndarray | None) -> dict:
        """The recorded signal groups at the output times.

        Parameters
        ----------
        T : numpy.ndarray
            Output times.
        X_red : numpy.ndarray
            Reduced states at T.
        Xhat : numpy.ndarray or None
            Estimates at T (LQG).
        """
        cmds = np.array([self.command(x, None if Xhat is None else xh)
                         for x, xh in zip(X_red, X_red if Xhat is None else Xhat, strict=True)])
        out = {"commands": SignalGroup(T, cmds.reshape(T.size, -1), self.cmd_names)}
        if self.lqg is not None:
            Y = self.outputs(X_red, list(self.meas)).reshape(T.size, -1)
            out["measured"] = SignalGroup(T, Y, tuple(f"{m}_meas" for m in self.meas))
            out["controller_states"] = SignalGroup(
                T, Xhat, tuple(f"xhat_{s}" for s in self.regulator.states))
        return out


def controller_loop(controller, model, saturation, disturbance: Callable,
                    dependent: bool) -> ControllerLoop:
    """Check a controller against the model and wrap it.

    Parameters
    ----------
    controller : StateFeedback or LQGController
        The controller.
    model : CraneModel, LinearPlant or DependentModel
        The plant.
    saturation : mapping or None
        ``{input: max |u|}`` or ``{input: (lo, hi)}`` on the absolute feedback.
    disturbance : callable
        ``d(t) -> (4,)``.
    dependent : bool
        Whether the model is the DependentModel (read in ``y1, th1, th2, s``).

    Returns
    -------
    ControllerLoop

    Raises
    ------
    TypeError, ValueError
        For a controller of another type or other states.
    """

    lqg = controller if isinstance(controller, LQGController) else None
    reg = lqg.regulator if lqg is not None else controller
    if not isinstance(reg, StateFeedback):
        raise TypeError("controller must be a StateFeedback or an LQGController, got "
                        f"{type(controller).__name__}")
    if dependent:
        states = COORDS + tuple(c + "_dot" for c in COORDS)
        inputs = model.inputs
        plant_out = CraneModel(model.params).outputs
    else:
        states, inputs = tuple(model.states), tuple(model.inputs)
        plant_out = model.outputs
    if states != tuple(reg.states) or tuple(inputs) != tuple(reg.plant.inputs):
        raise ValueError(f"controller states {reg.states} do not match the model's {states}")
    lo, hi = _saturation(saturation, reg, len(inputs))
    return ControllerLoop(reg, lqg, lo, hi, disturbance, plant_out)
