""":func:`simulate_sampled`: the sampled-data loop of a discrete controller, orchestrated."""

from __future__ import annotations

from crane_lti.models.waves import WaveForces
from crane_lti.simulation.bounds import WallClock
from crane_lti.simulation.inputs import Inputs, sample_timed
from crane_lti.simulation.loop_spec import LoopSpec
from crane_lti.simulation.options import SimOptions
from crane_lti.simulation.result import SimulationResult
from crane_lti.simulation.sampled.hardware import Hardware, check_open_loop
from crane_lti.simulation.sampled.loop import SampleLoop
from crane_lti.simulation.sampled.plant import initial_state, plant_stepper
from crane_lti.simulation.sampled.records import finish, sampled_result
from crane_lti.simulation.sampled.timing import SampleGrid
from crane_lti.simulation.sampled.waves import wave_inputs

__all__ = ["simulate_sampled"]


def simulate_sampled(model, x0, inputs, controller, loop: LoopSpec,
                     opts: SimOptions) -> SimulationResult:
    """Run the sampled-data loop (see :mod:`crane_lti.simulation.sampled` and ``simulate``).

    Parameters
    ----------
    model : DependentModel, CraneModel or LinearPlant
        The plant.
    x0 : array_like
        Initial state (as for :func:`~crane_lti.simulation.simulate`).
    inputs : None, dict, callable, array_like or WaveForces
        Open-loop (disturbance) inputs; commanded inputs must be zero in them.
    controller : DiscreteController or control.StateSpace
        The controller (a StateSpace through :func:`as_controller`).
    loop : LoopSpec
        Sensors (default: noise-free sensors of ``controller.measured``), actuators
        (default ``Actuators(controller.commands)``: |M| <= 2e8 N m, |F| <= 3e7 N),
        delay, noise seed and ``u_initial``: the total command applied before sample 0
        (order of ``controller.commands``); default the controller's ``u_op`` if it
        has one, else the plant's trim (``LinearPlant``: its ``u0``; otherwise
        :func:`crane_lti.trim` of the reduced model holding the initial th2 and s).
    opts : SimOptions
        Bound options (:meth:`SimOptions.bind`); ``t_eval`` None means the sample
        times.

    Returns
    -------
    SimulationResult
        With the signal groups ``commands``, ``applied``, ``saturated``, ``measured``
        and ``controller_states``.
    """
    wall = WallClock(opts.max_wall_time_s)
    hw = Hardware(controller, model, loop)
    waves = inputs if isinstance(inputs, WaveForces) else None
    inp = (wave_inputs(waves) if waves is not None
           else Inputs(inputs, False, "disturbance input"))
    n_state = 18 if opts.atol_array is None else opts.atol_array.size
    grid = SampleGrid(opts.t0, opts.t1, hw.Ts, opts.t_eval,
                      sample_bytes(n_state, len(hw.commands), len(hw.sensors.names)))
    if waves is None:  # (wave forces are zero on M and F)
        check_open_loop(inp, grid.T_s, hw.cols,
                        sample_timed(inp, grid.T_s, wall, "sampling the inputs"))
    y, red0 = initial_state(model, x0, opts)
    u_init_ctrl, u_init = hw.start(model, loop.u_initial, red0, opts.t0)
    stepper, method, extra = plant_stepper(model, inp, waves, hw, opts, grid.T_s, wall)
    run = SampleLoop(hw, grid, stepper, y.size, opts, wall).run(y, u_init, u_init_ctrl)
    result = sampled_result(model, hw, grid, run.rec, stepper, run.k_done, run.failure,
                            method, extra, opts, wall)
    return finish(result, run.failure, opts)


def sample_bytes(n_state: int, m: int, n_meas: int) -> int:
    """Memory of one sample's records and result [B] (without the controller's states).

    Parameters
    ----------
    n_state : int
        The plant's states.
    m : int
        Commands.
    n_meas : int
        Measured signals.

    Returns
    -------
    int
        8 B per value: the state at the sample and in the result with its derivatives
        (about 4 n_state + 30 values), 5 m command values, the measurements, the sample
        time and its output time; one byte per saturation flag (948 B for the dependent
        model, two commands and four sensors; measured: about 1 kB per sample with the
        compensator's 14 states, docs/sampled_loop.md).
    """
    return 8 * (4 * n_state + 30 + 5 * m + n_meas + 2) + 2 * m
