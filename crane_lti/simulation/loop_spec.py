"""The closed-loop hardware and timing of a simulation, in one frozen object.

:class:`LoopSpec` is ``simulate(..., controller=ctrl, loop=LoopSpec(...))``: the
saturation of a continuous controller, how to read a callable ``inputs``, and the
sensors, actuators, delay, noise seed and initial command of the sampled-data loop
(:mod:`crane_lti.simulation.sampled`). It is checked when made; what depends on the
controller (its measured signals and commands) is checked by the run. The computation
delay is 0 to :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY` (5) samples (the
constant lives with the loop's timing in :mod:`crane_lti.controllers.protocol`, which the
linearized loops share; ``crane_lti.MAX_LOOP_DELAY``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_array, as_bool, as_float, as_int
from crane_lti.controllers.protocol import MAX_LOOP_DELAY
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.sensors import Sensors

__all__ = ["LoopSpec", "UPDATE_BUDGET_S"]

#: Default wall time of one update of a sampled controller [s] (``LoopSpec``): the
#: package's controllers take 8-15 us (the compensator) to a few ms (the MPC).
UPDATE_BUDGET_S = 1.0


@dataclass(frozen=True, eq=False)
class LoopSpec:
    """Closed-loop hardware and timing (see :func:`crane_lti.simulation.simulate`).

    Parameters
    ----------
    saturation : mapping, optional
        Continuous controller only: ``{input: max |u|}`` or ``{input: (lo, hi)}`` limits
        on the absolute feedback of actuated inputs (before the open-loop inputs are
        added). A sampled controller takes ``actuators`` instead.
    feedback : bool, optional
        Open or continuous loop: force a callable ``inputs`` to be read as ``u(t, x)``
        (True) or ``u(t)`` (False); default: from its number of required arguments.
    sensors : Sensors, optional
        Sampled controller only: the sensors (default noise-free sensors of
        ``controller.measured``).
    actuators : Actuators, optional
        Sampled controller only: saturation, rate limits and lags (default
        ``Actuators(controller.commands)``: ``|M| <= 2e8 N m``, ``|F| <= 3e7 N`` on the
        total command).
    delay : int, optional
        Sampled controller only: computation delay in samples, 0 (default) to
        :data:`~crane_lti.controllers.protocol.MAX_LOOP_DELAY` (5): the command
        computed at ``t_k`` is held over ``[t_{k+delay}, t_{k+delay+1})``; before that
        the initial command is held.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator, optional
        Sampled controller only: the source of the sensor noise (reproducible by seed).
    u_initial : array_like, optional
        Sampled controller only: total command applied before sample 0 (order of
        ``controller.commands``); default the controller's ``u_op``, else the trim.
        Stored as a tuple of floats.
    update_budget_s : float, optional
        Sampled controller only: the wall time one ``controller.update`` may take [s]
        (> 0, inf: no budget; default :data:`UPDATE_BUDGET_S` = 1 s). An update that
        takes longer warns once per run
        (:class:`~crane_lti.errors.SlowControllerWarning`, naming the controller and the
        sample; the first update, which may compile or cache, is not timed); the run
        goes on (``SimOptions(max_wall_time_s=...)`` stops it).

    Raises
    ------
    ValueError, TypeError
        Naming the field and the accepted values.
    """

    saturation: Mapping | None = None
    feedback: bool | None = None
    sensors: Sensors | None = None
    actuators: Actuators | None = None
    delay: int = 0
    seed: object = None
    u_initial: tuple[float, ...] | None = None
    update_budget_s: float = UPDATE_BUDGET_S

    def __post_init__(self) -> None:
        if self.saturation is not None and not isinstance(self.saturation, Mapping):
            raise TypeError("saturation must be a mapping {input: max |u| or (lo, hi)}")
        if self.feedback is not None:
            object.__setattr__(self, "feedback", as_bool(self.feedback, "feedback"))
        if self.sensors is not None and not isinstance(self.sensors, Sensors):
            raise TypeError(f"sensors must be a Sensors, got {type(self.sensors).__name__}")
        if self.actuators is not None and not isinstance(self.actuators, Actuators):
            raise TypeError(f"actuators must be an Actuators, got "
                            f"{type(self.actuators).__name__}")
        object.__setattr__(self, "delay",
                           as_int(self.delay, "delay", low=0, high=MAX_LOOP_DELAY))
        object.__setattr__(self, "seed", _check_seed(self.seed))
        if self.u_initial is not None:
            u = as_array(self.u_initial, "u_initial", real=True).reshape(-1)
            object.__setattr__(self, "u_initial", tuple(float(v) for v in u))
        object.__setattr__(self, "update_budget_s", as_float(
            self.update_budget_s, "update_budget_s", low=0.0, low_open=True, allow_inf=True))

    @property
    def sampled_only(self) -> list[str]:
        """The fields given that only a sampled-data loop takes."""
        given = [k for k in ("sensors", "actuators", "seed", "u_initial")
                 if getattr(self, k) is not None]
        return (given + (["delay"] if self.delay != 0 else [])
                + (["update_budget_s"] if self.update_budget_s != UPDATE_BUDGET_S else []))

    def rng(self) -> np.random.Generator:
        """The noise source of one run: ``numpy.random.default_rng(seed)``."""
        return np.random.default_rng(self.seed)


def _check_seed(seed):
    if seed is None or isinstance(seed, np.random.SeedSequence | np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise TypeError("seed must be None, an int >= 0, a numpy.random.SeedSequence or a "
                        f"numpy.random.Generator, got {seed!r}")
    return int(seed)
