"""One simulation core for the dependent (9-coordinate) and the reduced models.

Layout (one job per module):

==================  =================================================================
module              job
==================  =================================================================
``front``           :func:`simulate`: bind the :class:`SimOptions` to the run, then
                    dispatch (orchestration)
``options``         :class:`SimOptions` (the numerics, checked when made),
                    :class:`Envelope`, ``METHODS``
``loop_spec``       :class:`LoopSpec` (closed-loop hardware and timing: saturation,
                    feedback, sensors, actuators, delay, seed, u_initial)
``inputs``          :class:`Inputs` (normal form of ``inputs``), :class:`InputGrid`
                    (uniform sampling, compiled interpolation, midpoint check)
``integrator``      the compiled Runge-Kutta integrator, generic over a compiled
                    right-hand side: tableaus ``DOPRI5``, ``DOP853`` as data,
                    :class:`Status`, :class:`IntegratorResult`
``rhs``             the dependent model's compiled right-hand side and projection
``runs``            run paths: compiled, and scipy's solvers stepped with bounded
                    output and a step limit
``initial``         the dependent initial state of a run (reduced or dependent ``x0``)
``feedback``        continuous controllers in the loop (static feedback, LQG)
``continuous``      :func:`simulate_closed_loop`, the former closed-loop view
                    (:class:`ClosedLoopResult`) of a continuous controller's run
``sensors``         :class:`Sensors` (noise, bias, quantization, delay), loop hardware
``actuators``       :class:`Actuators` (saturation, rate limits, lag), loop hardware
``sampled``         the sampled-data loop of discrete controllers (zero-order hold,
                    sensors, actuators, delay; docs/sampled_loop.md), a package
                    split by job: ``run`` (:func:`simulate_sampled`, the
                    orchestration), ``hardware`` (controller, sensors, actuators
                    checked once), ``timing`` (sample grid), ``plant`` (initial
                    state, choice of stepper), ``steppers`` (compiled and scipy
                    per-period steppers), ``waves`` (the run's wave-force grid),
                    ``loop`` (the per-sample loop), ``records`` (records, result)
``maneuver``        :class:`Maneuver`: waypoint rules and the pose profiles of a
                    load-transfer maneuver (jerk-limited quintic or cubic; pure)
``result``          :class:`SimulationResult`, :class:`SolverStats`,
                    :class:`SignalGroup` (results/IO)
==================  =================================================================

Methods
-------
``"dopri5"`` and ``"dop853"`` run the compiled integrator on the dependent model: the
tableaus, error norms, step-size control and dense output of scipy's ``RK45`` and
``DOP853``, step for step (tested), without Python in the time loop. Open-loop inputs
are sampled once on a uniform grid (``input_dt``, default 2 ms) and interpolated
linearly; the grid is checked at its midpoints (``INPUT_TOL`` = 1e-3 of the inputs'
magnitude): if it does not resolve the inputs, ``"auto"`` runs scipy's RK45 with the
exact inputs instead and a compiled method raises. ``"RK45"``, ``"DOP853"``,
``"Radau"``, ``"BDF"``, ``"LSODA"`` step scipy's solvers with the compiled model
kernels and the exact Python inputs (also the path of closed loops ``u(t, x)`` and of
controllers). ``"auto"`` (default) is ``"dop853"`` when it can, else ``"RK45"`` (the
sampled-data loop: ``"dopri5"``).

Sampled-data loops (the interface for them)
-------------------------------------------
"Integrate the dependent model from ``t_k`` to ``t_k+1`` with the input ``u_k`` held,
continuing the step size, appending outputs at requested times" is one call::

    grid = InputGrid.constant(u_k, t_k, t_k1)
    args = dependent_args(model.kernel_params, alpha, beta, grid)
    r = integrate(dependent_rhs, DOP853, y_k, t_k, t_k1, args, rtol=..., atol=...,
                  t_eval=times_in_(t_k, t_k1], first_step=h_prev)
    y_k1, h_prev = r.y_end, r.h_next       # r.t, r.y: the outputs; r.status: a Status

(``post=dependent_project`` adds the projection.) :mod:`.sampled` is that loop:
``simulate(model, t_span, x0, waves, controller=discrete_controller,
loop=LoopSpec(sensors=..., actuators=..., delay=..., seed=...))``; its
:class:`SimulationResult` has the signal groups ``commands``, ``applied``,
``saturated``, ``measured`` and ``controller_states`` at the sampling instants
(:class:`SignalGroup`).
"""

from __future__ import annotations

from crane_lti.simulation import (
    actuators,
    continuous,
    front,
    inputs,
    integrator,
    loop_spec,
    maneuver,
    options,
    result,
    rhs,
    sensors,
)
from crane_lti.simulation.actuators import *  # noqa: F403
from crane_lti.simulation.continuous import *  # noqa: F403
from crane_lti.simulation.front import *  # noqa: F403
from crane_lti.simulation.inputs import *  # noqa: F403
from crane_lti.simulation.integrator import *  # noqa: F403
from crane_lti.simulation.loop_spec import *  # noqa: F403
from crane_lti.simulation.maneuver import *  # noqa: F403
from crane_lti.simulation.options import *  # noqa: F403
from crane_lti.simulation.result import *  # noqa: F403
from crane_lti.simulation.rhs import *  # noqa: F403
from crane_lti.simulation.sensors import *  # noqa: F403

__all__ = [
    *front.__all__,
    *options.__all__,
    *loop_spec.__all__,
    *inputs.__all__,
    *integrator.__all__,
    *result.__all__,
    *rhs.__all__,
    *sensors.__all__,
    *actuators.__all__,
    *continuous.__all__,
    *maneuver.__all__,
]
