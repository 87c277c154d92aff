"""An MPC on a compensator's model: its wave model, estimator and operating point.

:func:`compensator_mpc` replaces the compensator's LQR by a constrained MPC: the same
sampled plant with its disturbance model, the same filter-form Kalman gain, the same
operating point; the cost weighs the regulated outputs against a tolerance and the
commands as the compensation preset does (:func:`compensation_weights`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.controllers.compensator import Compensator, compensation_weights
from crane_lti.controllers.discrete import delayed_signal
from crane_lti.controllers.mpc.controller import MPC
from crane_lti.controllers.mpc.settings import MPCSettings

__all__ = ["compensator_mpc", "compensator_weights", "mpc_state_order"]


def mpc_state_order(comp: Compensator) -> np.ndarray:
    """The compensator model's states in the MPC's order: plant and delay states first.

    The MPC's terminal weight is the Riccati solution of its leading ``n_regulated``
    states, which must hold every state the command reaches: the plant's and, with a
    delay in the model, its delay states (which the design model puts after the
    disturbance states). Without a delay this is the identity.

    Parameters
    ----------
    comp : Compensator
        The design.

    Returns
    -------
    numpy.ndarray
        Indices into ``comp.model.states``: ``[plant, delay, disturbance]``.
    """
    return np.concatenate([comp.plant_index, comp.exo_index]).astype(int)


def compensator_weights(comp: Compensator, lin: LinearModel, limits: Mapping[str, float],
                        tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """``Q`` and ``R`` of an MPC on the compensator's model.

    ``Q`` (in :func:`mpc_state_order`) weighs the regulated outputs against ``tolerance``
    on the plant's and delay states (plus 1e-6 on the plant states' diagonal) and is zero
    on the disturbance states; ``R`` is the
    compensation preset's command weight (:func:`compensation_weights`).

    Parameters
    ----------
    comp : Compensator
        The compensator (its model, regulated outputs and commands).
    lin : LinearModel
        The linearization it was designed on.
    limits : mapping
        ``{command: limit}`` of every command of ``lin`` (N m, N).
    tolerance : float
        The regulated outputs' tolerance [m].

    Returns
    -------
    Q, R : numpy.ndarray
    """
    model, nr = comp.model, comp.plant.n
    Cz = model.C(comp.regulated)[:, mpc_state_order(comp)][:, :nr]
    Q = np.zeros((model.n, model.n))
    # 1e-6 on the plant's states (m, rad and their rates); none on the delay states:
    # they are commands (N m, N), which R already weighs (1e-6 (2e8 N m)^2 would swamp it)
    reg = np.array([0.0 if delayed_signal(s) != s else 1e-6 for s in comp.plant.states])
    Q[:nr, :nr] = Cz.T @ Cz / tolerance**2 + np.diag(reg)
    _, Rw = compensation_weights(lin, limits=dict(limits), tolerance=tolerance,
                                 regulated=comp.regulated)
    return Q, np.diag([Rw[c] for c in comp.inputs])


def compensator_mpc(comp: Compensator, lin: LinearModel, limits: Mapping[str, float], *,
                    Ts: float, tolerance: float = 0.01, horizon: int = 20,
                    rate_limits: Mapping[str, float] | None = None,
                    on_failure: str = "fallback") -> MPC:
    """A constrained MPC on the compensator's model, estimator and operating point.

    Parameters
    ----------
    comp : Compensator
        The compensator (:func:`~crane_lti.controllers.compensator.design_compensator`).
    lin : LinearModel
        The linearization it was designed on.
    limits : mapping
        ``{command: limit}`` of every command of ``lin``: the weights use all of them,
        the input bounds ``|u| <= limit`` those of ``comp.inputs``.
    Ts : float
        Sample period [s] (the compensator's).
    tolerance : float, optional
        The regulated outputs' tolerance [m] (default 0.01).
    horizon : int, optional
        Prediction horizon in samples (default 20).
    rate_limits : mapping, optional
        ``{command: rate limit}`` (per second); none by default.
    on_failure : str, optional
        ``MPCSettings.on_failure`` (default ``"fallback"``).

    Returns
    -------
    MPC
        In :func:`mpc_state_order`; with a delay in the compensator's model
        (``design_compensator(..., delay=1)``) it carries it (``settings.delay``) and
        runs in a loop with that delay.
    """
    model = comp.model
    rate_limits = {} if rate_limits is None else rate_limits
    Q, R = compensator_weights(comp, lin, limits, tolerance)
    lim = np.array([limits[c] for c in comp.inputs])
    rate = np.array([rate_limits.get(c, np.inf) for c in comp.inputs])
    settings = MPCSettings(horizon=horizon, n_regulated=comp.plant.n, u_min=-lim, u_max=lim,
                           rate_max=None if np.all(np.isinf(rate)) else rate,
                           on_failure=on_failure, delay=model.delay)
    cols = model.input_columns(comp.inputs)
    p = mpc_state_order(comp)
    return MPC(model.A[np.ix_(p, p)], model.B[p][:, cols], Q, R, Ts=Ts, measured=comp.measured,
               commands=comp.inputs, C=model.C(comp.measured)[:, p],
               L=comp.kalman.L_filter[p], u_op=comp.u_op, y_op=comp.y_op,
               state_names=[model.states[i] for i in p], settings=settings)
