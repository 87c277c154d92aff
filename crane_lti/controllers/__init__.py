"""Controller synthesis for the linearized crane.

* :mod:`.statefeedback`: :func:`lqr` (Bryson's-rule defaults), :func:`place_poles`.
* :mod:`.observers`: :func:`kalman` (Kalman-Bucy, explicit disturbance matrix),
  :func:`luenberger`.
* :mod:`.outputfeedback`: :func:`lqg`, :func:`output_feedback` (dynamic controller, closed loop).
* :mod:`.lmi`: :func:`lmi_decay` (guaranteed decay rate, bounded gain),
  :func:`hinf_state_feedback` (wave forces to a performance output), :func:`peak_gain`.
* :mod:`.regions`: :func:`region_state_feedback` (poles in LMI regions: decay rate,
  damping cone, disk and intersections; continuous or discrete).
* :mod:`.robust`: :func:`robust_region_feedback` (one gain for a polytope of plants).
* :mod:`.sdp`: :func:`~crane_lti.controllers.sdp.solve_certified`, the one solve of every LMI
  design above: "optimal" or "optimal_inaccurate" accepted only with a verified
  certificate (the constraints at the returned point).
* :mod:`.mpc` (a package): :class:`MPC` (constrained MPC, OSQP, with a filter-form
  estimator) and its :class:`MPCSettings` (horizon, terminal weight, constraints, solver
  options); :mod:`.mpc.problem` (the condensed QP), :mod:`.mpc.solver` (OSQP, polish,
  status), :mod:`.mpc.estimator` (:class:`FilterEstimator`), :mod:`.mpc.controller`
  (:class:`MPC`, :class:`MPCSolution`, :class:`ClippedLinearController`).
* :mod:`.loops`: :func:`feedback_loop` / :func:`closed_loop` (continuous or sampled
  loops, delay, actuator lag): :class:`FeedbackLoop`, open and closed loop, loop
  transfer, sensitivities.
* :mod:`.margins`: :class:`LoopMargins` (loop-at-a-time gain, phase and delay margins,
  disk margins), :class:`WaveResponse` (with :class:`BandAttenuation`),
  :func:`balanced_realization`.
* :mod:`.flags`: pole labels by physical meaning (:func:`pole_labels`) and flags of low
  damping, thin margins and unstable loops (:func:`loop_flags`) against
  :data:`DEFAULT_THRESHOLDS`.
* :mod:`.discrete`: :func:`sample_plant`, :func:`dlqr` (weights by signal name),
  :func:`dkalman` (filter and predictor forms).
* :mod:`.disturbance`: wave-force exosystems (:func:`bias`, :func:`harmonics`,
  :func:`shaping_filter` from :func:`fit_spectrum`), :func:`regulator_equations`.
* :mod:`.compensator`: :func:`design_compensator` (discrete LQG with the wave model and
  feedforward), :func:`predicted_rms`, :func:`linear_loop`.
* :mod:`.exact`: :func:`exact_output_controller` (the exact load point in the feedback
  and, with ``dynamics=True``, the model's nonlinear dynamics cancelled on the commands:
  :class:`DynamicsCorrection`).
* :mod:`.robustness`: :func:`robustness_report` (a controller over an
  :class:`~crane_lti.uncertainty.Uncertainty`: spectral radius at the nominal point, the
  vertices, interior points and a searched worst point; disk margins at the plant input
  and output, delay margins by phase and by a direct sweep; flags):
  :class:`RobustnessReport`.
* :mod:`.scheduled`: :class:`ScheduledController` (designs on a grid of poses run in
  parallel, their commands blended bilinearly by the pose: bumpless), :class:`PoseReference`.
* :mod:`.servo`: :func:`design_servo` (internal-model servo with anti-windup).
* :mod:`.files`: :func:`save_controller`, :func:`load_controller`.

Every function accepts a :class:`~crane_lti.analysis.linearization.LinearModel` or a named
:class:`control.StateSpace`; gains carry the signal names.
"""

from __future__ import annotations

from crane_lti.controllers import (
    _plant,
    compensator,
    discrete,
    disturbance,
    exact,
    files,
    flags,
    lmi,
    loops,
    margins,
    mpc,
    observers,
    outputfeedback,
    protocol,
    regions,
    robust,
    robustness,
    scheduled,
    sdp,
    servo,
    statefeedback,
)
from crane_lti.controllers._plant import *  # noqa: F403
from crane_lti.controllers.compensator import *  # noqa: F403
from crane_lti.controllers.discrete import *  # noqa: F403
from crane_lti.controllers.disturbance import *  # noqa: F403
from crane_lti.controllers.exact import *  # noqa: F403
from crane_lti.controllers.files import *  # noqa: F403
from crane_lti.controllers.flags import *  # noqa: F403
from crane_lti.controllers.lmi import *  # noqa: F403
from crane_lti.controllers.loops import *  # noqa: F403
from crane_lti.controllers.margins import *  # noqa: F403
from crane_lti.controllers.mpc import *  # noqa: F403
from crane_lti.controllers.observers import *  # noqa: F403
from crane_lti.controllers.outputfeedback import *  # noqa: F403
from crane_lti.controllers.protocol import *  # noqa: F403
from crane_lti.controllers.regions import *  # noqa: F403
from crane_lti.controllers.robust import *  # noqa: F403
from crane_lti.controllers.robustness import *  # noqa: F403
from crane_lti.controllers.scheduled import *  # noqa: F403
from crane_lti.controllers.sdp import *  # noqa: F403
from crane_lti.controllers.servo import *  # noqa: F403
from crane_lti.controllers.statefeedback import *  # noqa: F403

__all__ = [
    *_plant.__all__,
    *statefeedback.__all__,
    *observers.__all__,
    *outputfeedback.__all__,
    *lmi.__all__,
    *regions.__all__,
    *robust.__all__,
    *sdp.__all__,
    *mpc.__all__,
    *loops.__all__,
    *margins.__all__,
    *flags.__all__,
    *discrete.__all__,
    *disturbance.__all__,
    *compensator.__all__,
    *exact.__all__,
    *robustness.__all__,
    *scheduled.__all__,
    *servo.__all__,
    *protocol.__all__,
    *files.__all__,
]
