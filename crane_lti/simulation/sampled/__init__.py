"""The sampled-data loop: a discrete controller at ``Ts`` with a zero-order hold.

:func:`simulate_sampled` runs what :func:`crane_lti.simulation.simulate` does when its
``controller`` is a :class:`~crane_lti.controllers.protocol.DiscreteController` (or a
discrete named :class:`control.StateSpace`, via
:func:`~crane_lti.controllers.protocol.as_controller`). One sample ``k`` at
``t_k = t0 + k Ts`` (the timing of :mod:`crane_lti.controllers.protocol`)::

    y_k        = Sensors.measure(outputs(x(t_k)), rng)         # true outputs + noise
    u_cmd_k    = controller.update(k, y_k[measured], u_fb_k)    # u_fb_k: applied over
                                                                #   [t_{k-1}, t_k)
    a_k, sat_k, rate_k = Actuators.apply(u_cmd_k, a_{k-1}, Ts)   # saturation, rate limit
    held_k     = a_{k-d}  (delay d = 0 .. MAX_LOOP_DELAY)       # held over [t_k, t_k+1)
    plant input over [t_k, t_k+1):  Actuators.lag_output(lag_k, held_k, t - t_k)
    lag_{k+1}  = Actuators.lag_step(lag_k, held_k, Ts)

with ``a_j = u_initial`` for ``j < 0``, ``lag_0 = u_initial`` (with delay ``d`` the
command limited at ``t_k`` is held over ``[t_{k+d}, t_{k+d+1})``, ``u_initial`` over the
first ``d`` periods; ``LoopSpec(delay=...)``) and ``u_fb_k = held_{k-1}``
(``u_initial`` at ``k = 0``): the controller sees what the plant got over the previous
sample after the limits, not the lagged actuator output. Between samples the plant is
integrated with the open-loop inputs (the waves) plus the held (or lagged) commands:

* :class:`~crane_lti.models.dependent.DependentModel` with ``"dopri5"`` / ``"dop853"``: the
  compiled integrator, one call per sample period continuing the step size, with the
  compiled right-hand side :func:`sampled_rhs` (the wave forces precomputed once on the
  uniform ``input_dt`` grid of the whole run and interpolated linearly; the held
  command and its exact lag evaluated in compiled code): no Python inside a period.
* :class:`~crane_lti.models.nonlinear.CraneModel`,
  :class:`~crane_lti.analysis.linearization.LinearPlant`
  (and the DependentModel with a scipy method): one scipy run per sample period
  (:func:`~crane_lti.simulation.runs.run_scipy`) with the exact inputs.

Commands replace the open-loop values of the inputs they command: a nonzero open-loop
``M`` or ``F`` on a commanded input is an error (add a bias to the controller instead).

Bounds (:mod:`crane_lti.simulation.bounds`): the span is a whole number of sample
periods of at most ``MAX_LOOP_SAMPLES`` samples, checked before anything is allocated;
the sensor noise is drawn ``NOISE_CHUNK`` samples at a time (the same numbers as one
draw); ``max_wall_time_s`` is checked at every sample and, inside a long period, between
calls of at most ``STEP_CHUNK`` steps; an update longer than
``LoopSpec(update_budget_s)`` warns once per run.

Layout (one job per module):

==============  ======================================================================
module          job
==============  ======================================================================
``run``         :func:`simulate_sampled`: the orchestration of the modules below
``hardware``    :class:`Hardware`: controller, sensors, actuators checked once; the
                measurement, the controller's state and update (checked, timed), the
                actuator limits of every sample
``values``      the checks of what the controller returns (naming the sample and
                the controller) and the sensor noise drawn in chunks
``timing``      :class:`SampleGrid`: sample times (a whole number of periods, at most
                ``MAX_LOOP_SAMPLES``), output times
``plant``       the initial state and the choice of the per-period stepper (compiled
                or scipy; the input grid and its fallback)
``steppers``    the compiled and the scipy per-period steppers, :func:`sampled_rhs`
                and its compiled loop (``warmup``: the entry point of the compiled
                specialization)
``waves``       the wave forces of the run: exact inputs and the compiled grid
``loop``        :class:`SampleLoop`: the per-sample loop (guards, command, hold, one
                period of the plant)
``records``     what the loop records, and the :class:`SimulationResult` made of it
==============  ======================================================================
"""

from __future__ import annotations

from crane_lti.simulation.sampled import hardware, run, steppers, waves
from crane_lti.simulation.sampled.hardware import *  # noqa: F403
from crane_lti.simulation.sampled.run import *  # noqa: F403
from crane_lti.simulation.sampled.steppers import *  # noqa: F403
from crane_lti.simulation.sampled.waves import *  # noqa: F403

__all__ = [*run.__all__, *hardware.__all__, *steppers.__all__, *waves.__all__]
