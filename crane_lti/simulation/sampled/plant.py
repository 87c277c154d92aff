"""The plant of a sampled-data run: its initial state and its per-period stepper.

:func:`initial_state` checks ``x0`` for the model; :func:`plant_stepper` picks the path
(:mod:`crane_lti.simulation.sampled.steppers`): the compiled integrator for the
:class:`~crane_lti.models.dependent.DependentModel` with ``"dopri5"`` / ``"dop853"``
(``"auto"`` is ``"dopri5"``) when the open-loop inputs resolve on the run's input grid,
else scipy with the exact inputs (``"auto"``; a compiled method raises); scipy for
the reduced models.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from crane_lti.models.dependent import DependentModel, to_reduced_kernel
from crane_lti.models.waves import WaveForces
from crane_lti.simulation.bounds import WallClock
from crane_lti.simulation.initial import initial_dependent
from crane_lti.simulation.inputs import INPUT_TOL, InputGrid, Inputs
from crane_lti.simulation.options import COMPILED_METHODS, SCIPY_METHODS, SimOptions
from crane_lti.simulation.sampled.hardware import Hardware, check_open_loop
from crane_lti.simulation.sampled.steppers import (
    CompiledStepper,
    ScipyStepper,
    dependent_deriv,
    reduce_dependent,
    reduce_reduced,
)
from crane_lti.simulation.sampled.waves import wave_grid

__all__ = ["initial_state", "plant_stepper", "stabilization"]


def initial_state(model, x0, opts: SimOptions) -> tuple[np.ndarray, np.ndarray]:
    """The plant's initial state and its reduced state ``(y1, th1, th2, s, rates)``.

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The plant.
    x0 : array_like
        Initial state (as for :func:`~crane_lti.simulation.simulate`).
    opts : SimOptions
        Bound options (the dependent model's initial-state tolerances; a reduced model
        takes no stabilization and no compiled method).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    if isinstance(model, DependentModel):
        y = initial_dependent(model, x0, opts)
        red0 = np.empty(8)
        to_reduced_kernel(np.ascontiguousarray(y), red0)
        return y, red0
    n = model.n
    y = np.asarray(x0, dtype=float)
    if y.shape != (2 * n,):
        raise ValueError(
            f"x0 must have shape ({2 * n},) (the states {', '.join(model.states)}) for "
            f"this model, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("x0 contains non-finite values")
    if opts.stabilization is not None:
        raise ValueError("stabilization applies to the DependentModel only")
    if opts.method in COMPILED_METHODS:
        raise ValueError(
            f"method={opts.method!r} (compiled) is for the DependentModel; for this "
            f"model use one of {', '.join(SCIPY_METHODS)} (or 'auto')")
    return y, reduce_reduced(model, y)


def stabilization(opts: SimOptions) -> tuple[str, bool, float, float]:
    """``(stabilization, project, a, b)``: the dependent model's constraint treatment."""
    stab = opts.stabilization or "baumgarte"
    a, b = (opts.alpha, opts.beta) if stab in ("baumgarte", "both") else (0.0, 0.0)
    return stab, stab in ("projection", "both"), a, b


def plant_stepper(model, inp: Inputs, waves: WaveForces | None, hw: Hardware,
                  opts: SimOptions, T_s: np.ndarray, wall: WallClock):
    """The plant's per-period stepper, its method and the extra statistics.

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The plant.
    inp : Inputs
        The open-loop (disturbance) inputs.
    waves : WaveForces or None
        The same inputs as wave forces, when they are (their grid is summed exactly).
    hw : Hardware
        The commanded columns and the actuator lags.
    opts : SimOptions
        Bound options.
    T_s : numpy.ndarray
        The sample times.
    wall : WallClock
        The run's wall clock (checked while the input grid is made and inside the
        periods).

    Returns
    -------
    (CompiledStepper or ScipyStepper, str, dict)
    """
    if not isinstance(model, DependentModel):
        method = "RK45" if opts.method == "auto" else opts.method
        return ScipyStepper(model.state_derivative, inp, hw.cols, hw.inv_tau, method, opts,
                            partial(reduce_reduced, model), wall), method, {}
    stab, project, a, b = stabilization(opts)
    method = "dopri5" if opts.method == "auto" else opts.method
    extra: dict = dict(stabilization=stab, alpha=opts.alpha, beta=opts.beta)
    P = model.kernel_params
    if project and method not in COMPILED_METHODS:
        raise ValueError(f"stabilization={stab!r} needs method='dopri5' or 'dop853'; "
                         f"got method={method!r}")
    grid = None
    if method in COMPILED_METHODS:
        grid = _input_grid(inp, waves, opts, project, extra, wall)
        method = method if grid is not None else "RK45"
    if grid is None:
        return ScipyStepper(dependent_deriv(P, a, b), inp, hw.cols, hw.inv_tau, method, opts,
                            reduce_dependent, wall), method, extra
    check_open_loop(None, T_s, hw.cols, grid.U)  # also between the samples
    stepper = CompiledStepper(P, a, b, grid, hw.cols, hw.inv_tau, method, opts, project, wall)
    extra.update(input_dt=grid.dt, input_interp_error=grid.error)
    return stepper, method, extra


def _input_grid(inp: Inputs, waves, opts: SimOptions, project: bool, extra: dict,
                wall: WallClock) -> InputGrid | None:
    """The run's input grid, or None (noted in ``extra``) where ``"auto"`` falls back."""
    t0, t1 = opts.t0, opts.t1
    grid = (InputGrid(inp, t0, t1, opts.input_dt, wall) if waves is None
            else wave_grid(waves, t0, t1, opts.input_dt, wall))
    if not grid.error > INPUT_TOL:
        return grid
    msg = (f"the disturbance inputs are not resolved by linear interpolation on "
           f"a {grid.dt:.3g} s grid: relative error {grid.error:.2e} > "
           f"{INPUT_TOL:g} at the midpoints")
    if opts.method != "auto" or project:
        raise ValueError(msg + "; pass a smaller SimOptions(input_dt=...) or a scipy method")
    extra["input_check"] = msg + "; ran scipy RK45 with exact inputs"
    return None
