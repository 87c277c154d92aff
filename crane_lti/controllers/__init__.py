"""Controller synthesis for the linearized crane.

* :mod:`.statefeedback`: :func:`lqr` (Bryson's-rule defaults), :func:`place_poles`.
* :mod:`.observers`: :func:`kalman` (Kalman-Bucy, explicit disturbance matrix),
  :func:`luenberger`.
* :mod:`.lqg`: :func:`lqg`, :func:`output_feedback` (dynamic controller, closed loop).
* :mod:`.lmi`: :func:`lmi_decay` (guaranteed decay rate, bounded gain),
  :func:`hinf_state_feedback` (wave forces to a performance output), :func:`peak_gain`.
* :mod:`.closedloop`: :func:`simulate_closed_loop` on the nonlinear model.
* :mod:`.analysis`: :func:`feedback_loop` / :func:`closed_loop` (continuous or sampled
  loops, delay, actuator lag), sensitivities, loop-at-a-time and disk margins.

Every function accepts a :class:`~crane_lti.linearize.LinearModel` or a named
:class:`control.StateSpace`; gains carry the signal names.
"""

from ._plant import MAX_DEVIATION, Plant, as_plant
from .analysis import FeedbackLoop, LoopMargins, WaveResponse, closed_loop, feedback_loop
from .closedloop import ClosedLoopResult, simulate_closed_loop
from .lmi import HinfStateFeedback, hinf_state_feedback, lmi_decay, peak_gain
from .lqg import LQGController, lqg, output_feedback
from .observers import Observer, kalman, luenberger, measurement_noise
from .protocol import DiscreteController, LinearController, LoopContext, as_controller
from .statefeedback import ACTUATORS, StateFeedback, lqr, place_poles, riccati_residual

__all__ = [
    "FeedbackLoop",
    "LoopMargins",
    "WaveResponse",
    "closed_loop",
    "feedback_loop",
    "DiscreteController",
    "LinearController",
    "LoopContext",
    "as_controller",
    "ACTUATORS",
    "MAX_DEVIATION",
    "ClosedLoopResult",
    "HinfStateFeedback",
    "LQGController",
    "Observer",
    "Plant",
    "StateFeedback",
    "as_plant",
    "hinf_state_feedback",
    "kalman",
    "lmi_decay",
    "lqg",
    "lqr",
    "luenberger",
    "measurement_noise",
    "output_feedback",
    "peak_gain",
    "place_poles",
    "riccati_residual",
    "simulate_closed_loop",
]
