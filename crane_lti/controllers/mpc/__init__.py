"""Constrained model predictive control on a discrete model, solved by OSQP.

The design model is in deviations from an operating point (trim)::

    x[k+1] = A x[k] + B (u[k] - u_op),      y[k] = y_op + C x[k]

``u`` are the *commands* (e.g. ``M`` [N m], ``F`` [N]); ``x`` may include disturbance
states (an augmented wave model: uncontrollable rows of ``A``, zero rows of ``B``), so
that the prediction carries the estimated disturbance forward. At every sample
:class:`MPC` minimizes over ``du_0 .. du_{N-1}`` (``du = u - u_op``)::

    sum_{k<N} x_k^T Q x_k + du_k^T R du_k  +  x_N^T P x_N  +  soft-constraint penalty

subject to

* input bounds on the TOTAL command ``u_min <= u_op + du_k <= u_max`` (trim included);
* optional rate limits ``|u_k - u_{k-1}| <= rate_max Ts`` (``u_{-1}`` = the command
  applied over the previous sample);
* optional output constraints ``z_min <= Cz x_k <= z_max`` (k = 1..N, deviations),
  soft by default: slack ``e_k >= 0`` on both sides, penalty
  ``soft_l2 * ||e||^2 + soft_l1 * sum(e)`` (an L1 weight above the constraints'
  multipliers makes the soft constraint exact when it can be met); ``soft=False``
  makes them hard (the QP may then be infeasible).

The model, its estimator and the weights ``Q``, ``R`` are the arguments of
:class:`MPC`; the horizon ``N``, ``P``, the constraints and the solver options are an
:class:`MPCSettings` (``MPC(..., settings=MPCSettings(horizon=20, u_max=...))``).

``P`` defaults to the discrete Riccati solution of ``(A, B, Q, R)`` (of its leading
``n_regulated`` block when the model carries disturbance states), so that without
active constraints the first move equals the discrete LQR ``du = -K x``
(:attr:`MPC.lqr_gain`) exactly.

**The QP** (:mod:`.problem`) is condensed (the states are eliminated:
``X = Phi x_0 + Gamma U``), built once in scaled inputs (each command divided by its
half-range) as scipy.sparse CSC matrices. **The solver** (:mod:`.solver`) whitens it
(OSQP is given ``w = Lc^T U`` with ``H = Lc Lc^T``: an identity Hessian; the condensed
Hessian of the crane has a condition number near 1e7, on which ADMM ends far from the
optimum) and sets it up once in OSQP; each sample only updates ``q`` and the bounds
``l, u`` and solves warm-started (the previous solution). OSQP's answer is then
polished on its active set by an exact KKT solve, kept only if it satisfies the KKT
conditions (so an inactive-constraint solve is exact). The wall time of every solve is
recorded (:meth:`MPC.solve_stats`: median, p99).

**Estimator** (:mod:`.estimator`). :meth:`MPC.update` runs the filter-form observer
given by its gain ``L`` (e.g. a discrete Kalman filter's current-estimate gain)::

    x_pred = A x_filt[k-1] + B (u_applied[k-1] - u_op)      (x_pred = x_init at k = 0)
    x_filt = x_pred + L (y[k] - y_op - C x_pred)

then solves the QP from ``x_filt`` (:attr:`MPC.state`) and returns the first move.
Feeding the *applied* command to the predictor makes the estimator see saturation
(anti-windup of any integrating disturbance state).

**Failures.** With ``on_failure="raise"`` (default) a solve that does not end
``solved`` raises :class:`~crane_lti.errors.InfeasibleError` (primal infeasible) or
:class:`~crane_lti.errors.ConvergenceError` (anything else): no silent result. With
``on_failure="fallback"`` the command is the documented safe fallback
``clip(u_op - K x_filt, u_min, u_max)`` (the unconstrained first move, i.e. the
discrete LQR, clipped to the input bounds; rate limits and output constraints are
not enforced then), and :attr:`MPC.failures` counts such samples.

Modules: :mod:`.settings` (:class:`MPCSettings`), :mod:`.problem` (the QP's matrices),
:mod:`.solver` (OSQP, polish, status), :mod:`.estimator` (:class:`FilterEstimator`),
:mod:`.controller` (:class:`MPC`, :class:`MPCSolution`,
:class:`ClippedLinearController`), :mod:`.compensated` (:func:`compensator_mpc`: an MPC
on a compensator's model, estimator and operating point).
"""

from __future__ import annotations

from crane_lti.controllers.mpc import compensated, controller, estimator, settings
from crane_lti.controllers.mpc.compensated import *  # noqa: F403
from crane_lti.controllers.mpc.controller import *  # noqa: F403
from crane_lti.controllers.mpc.estimator import *  # noqa: F403
from crane_lti.controllers.mpc.settings import *  # noqa: F403

__all__ = [*controller.__all__, *settings.__all__, *estimator.__all__, *compensated.__all__]
