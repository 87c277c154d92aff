"""Controller synthesis for the linearized crane.

* :mod:`.statefeedback`: :func:`lqr` (Bryson's-rule defaults), :func:`place_poles`.
* :mod:`.observers`: :func:`kalman` (Kalman-Bucy, explicit disturbance matrix),
  :func:`luenberger`.
* :mod:`.lqg`: :func:`lqg`, :func:`output_feedback` (dynamic controller, closed loop).
* :mod:`.lmi`: :func:`lmi_decay` (guaranteed decay rate, bounded gain),
  :func:`hinf_state_feedback` (wave forces to a performance output), :func:`peak_gain`.
* :mod:`.regions`: :func:`region_state_feedback` (poles in LMI regions: decay rate,
  damping cone, disk and intersections; continuous or discrete).
* :mod:`.robust`: :func:`robust_region_feedback` (one gain for a polytope of plants).
* :mod:`.sdp`: :func:`~crane_lti.controllers.sdp.solve_certified`, the one solve of every LMI
  design above: "optimal" or "optimal_inaccurate" accepted only with a verified
  certificate (the constraints at the returned point).
* :mod:`.mpc`: :class:`MPC` (constrained MPC, OSQP, with a filter-form estimator).
* :mod:`.closedloop`: :func:`simulate_closed_loop` on the nonlinear model.
* :mod:`.analysis`: :func:`feedback_loop` / :func:`closed_loop` (continuous or sampled
  loops, delay, actuator lag), sensitivities, loop-at-a-time and disk margins.
* :mod:`.discrete`: :func:`sample_plant`, :func:`dlqr` (weights by signal name),
  :func:`dkalman` (filter and predictor forms).
* :mod:`.disturbance`: wave-force exosystems (:func:`bias`, :func:`harmonics`,
  :func:`shaping_filter` from :func:`fit_spectrum`), :func:`regulator_equations`.
* :mod:`.compensator`: :func:`design_compensator` (discrete LQG with the wave model and
  feedforward), :func:`predicted_rms`, :func:`linear_loop`.
* :mod:`.exact`: :func:`exact_output_controller` (the exact load point in the feedback
  and, with ``dynamics=True``, the model's nonlinear dynamics cancelled on the commands:
  :class:`DynamicsCorrection`).
* :mod:`.servo`: :func:`design_servo` (internal-model servo with anti-windup).
* :mod:`.files`: :func:`save_controller`, :func:`load_controller`.

Every function accepts a :class:`~crane_lti.linearize.LinearModel` or a named
:class:`control.StateSpace`; gains carry the signal names.
"""

from ._plant import MAX_DEVIATION, Plant, as_plant
from .analysis import FeedbackLoop, LoopMargins, WaveResponse, closed_loop, feedback_loop
from .closedloop import ClosedLoopResult, simulate_closed_loop
from .compensator import (
    Compensator,
    LinearLoopResult,
    compensation_weights,
    design_compensator,
    linear_loop,
    predicted_rms,
)
from .discrete import (
    DiscreteKalman,
    DiscreteStateFeedback,
    SampledPlant,
    dkalman,
    dlqr,
    sample_plant,
)
from .disturbance import (
    Exosystem,
    ShapingFit,
    bias,
    combine,
    fit_spectrum,
    harmonics,
    regulator_equations,
    shaping_filter,
)
from .exact import (
    DynamicsCorrection,
    ExactOutputController,
    exact_output_controller,
    wave_force_map,
)
from .files import ControllerFileError, load_controller, save_controller
from .lmi import HinfStateFeedback, hinf_state_feedback, lmi_decay, peak_gain
from .lqg import LQGController, lqg, output_feedback
from .mpc import MPC, ClippedLinearController, FilterEstimator, MPCSolution
from .observers import Observer, kalman, luenberger, measurement_noise
from .protocol import DiscreteController, LinearController, LoopContext, as_controller
from .regions import (
    LMIRegion,
    RegionStateFeedback,
    cone_region,
    decay_rate_region,
    decay_region,
    disk_region,
    region_state_feedback,
)
from .robust import (
    RobustStateFeedback,
    check_robust_gain,
    parameter_vertices,
    robust_region_feedback,
    trimmed_linearization,
)
from .servo import ServoController, design_servo
from .statefeedback import ACTUATORS, StateFeedback, lqr, place_poles, riccati_residual

__all__ = [
    "FeedbackLoop",
    "LoopMargins",
    "WaveResponse",
    "closed_loop",
    "feedback_loop",
    "MPC",
    "ClippedLinearController",
    "FilterEstimator",
    "LMIRegion",
    "MPCSolution",
    "RegionStateFeedback",
    "RobustStateFeedback",
    "check_robust_gain",
    "cone_region",
    "decay_rate_region",
    "decay_region",
    "disk_region",
    "parameter_vertices",
    "region_state_feedback",
    "robust_region_feedback",
    "trimmed_linearization",
    "Compensator",
    "ControllerFileError",
    "DiscreteKalman",
    "DiscreteStateFeedback",
    "DynamicsCorrection",
    "ExactOutputController",
    "Exosystem",
    "LinearLoopResult",
    "SampledPlant",
    "ServoController",
    "ShapingFit",
    "bias",
    "combine",
    "compensation_weights",
    "design_compensator",
    "design_servo",
    "dkalman",
    "dlqr",
    "exact_output_controller",
    "wave_force_map",
    "fit_spectrum",
    "harmonics",
    "linear_loop",
    "load_controller",
    "predicted_rms",
    "regulator_equations",
    "sample_plant",
    "save_controller",
    "shaping_filter",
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
