"""The initial state of a dependent-model run, from reduced or dependent coordinates."""

from __future__ import annotations

import numpy as np

from crane_lti.models.dependent import DependentModel
from crane_lti.simulation.options import SimOptions

__all__ = ["initial_dependent"]


def initial_dependent(model: DependentModel, x0, opts: SimOptions) -> np.ndarray:
    """The dependent initial state (18,) of ``x0``: reduced (8,) or dependent (18,).

    A dependent ``x0`` is projected onto the constraints with ``opts.project_initial``,
    else checked against ``opts.consistency_tol``.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape == (8,):
        if not np.all(np.isfinite(x0)):
            raise ValueError("x0 contains non-finite values")
        return model.from_reduced(x0[:4], x0[4:])
    if x0.shape != (18,):
        raise ValueError(
            "x0 must have shape (8,) (y1, th1, th2, s and rates) or (18,) (dependent q, "
            f"qdot) for a DependentModel, got shape {x0.shape}"
        )
    if not np.all(np.isfinite(x0)):
        raise ValueError("x0 contains non-finite values")
    if opts.project_initial:
        return model.project(x0)
    h = model.constraints(x0[:9])
    hd = model.constraint_jacobian(x0[:9]) @ x0[9:]
    err = max(float(np.max(np.abs(h))), float(np.max(np.abs(hd))))
    if err > opts.consistency_tol:
        raise ValueError(
            f"x0 is not consistent with the constraints: max |h| = {np.max(np.abs(h)):.3e}, "
            f"max |W^T qdot| = {np.max(np.abs(hd)):.3e} > consistency_tol = "
            f"{opts.consistency_tol:g}; pass options=SimOptions(project_initial=True) to "
            "project it, or give reduced coordinates (shape (8,))"
        )
    return x0.copy()
