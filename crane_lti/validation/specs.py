"""The checked contents of a closed-loop scenario: :class:`Scenario` and its tables.

Each table of a scenario file (:mod:`crane_lti.validation.scenario_file`) becomes one
frozen, picklable spec: :class:`ControllerSpec`, :class:`WaveSpec`,
:class:`ActuatorSpec`, :class:`ExecutorSpec`; the plant, operating point and sensors are
:class:`~crane_lti.params.CraneParams`, a dict and
:class:`~crane_lti.simulation.sensors.Sensors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from crane_lti.checks import as_float, as_int
from crane_lti.models.waves import WaveForces, hull_wave_forces, jonswap_sea, regular_sea
from crane_lti.models.waves import report_wave_forces as _report_forces
from crane_lti.params import CraneParams
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.bounds import MAX_LOOP_SAMPLES, format_bytes, loop_periods
from crane_lti.simulation.maneuver import Maneuver
from crane_lti.simulation.sensors import Sensors
from crane_lti.uncertainty import Uncertainty

__all__ = [
    "EXECUTORS",
    "MAX_RUNS",
    "MODELS",
    "WAVE_KINDS",
    "ActuatorSpec",
    "ControllerSpec",
    "DesignSpec",
    "ExecutorSpec",
    "Scenario",
    "WaveSpec",
    "check_duration",
]

#: Plant models of a scenario.
MODELS = ("dependent", "reduced", "reduced_locked")
#: Wave kinds of a scenario.
WAVE_KINDS = ("report", "regular", "jonswap")
#: Executors of a scenario's runs.
EXECUTORS = ("process", "dask")
#: Most runs of a scenario: the file's ``runs``, ``crane-lti validate --runs`` and
#: ``validate(runs=...)`` (each run keeps its row of results and a seed).
MAX_RUNS = 100_000


@dataclass(frozen=True)
class ControllerSpec:
    """The controller of a scenario: a design recipe or a saved controller file.

    Attributes
    ----------
    recipe : str or None
        Name of a design recipe (the registry of the designs decides which exist).
    file : pathlib.Path or None
        A saved controller, absolute (resolved against the scenario's directory).
    parameters : dict
        Parameters of the recipe.
    Ts : float
        Sample period [s].
    delay : int
        Loop delay in samples (0 to ``MAX_DESIGN_DELAY`` = 2): the shorthand for both the
        plant's delay and the delay the design models (``[plant] delay`` and
        ``[design] delay`` override it).
    """

    recipe: str | None
    file: Path | None
    parameters: dict
    Ts: float
    delay: int


@dataclass(frozen=True)
class WaveSpec:
    """The waves of a scenario; :meth:`build` makes the forces of one realization.

    Attributes
    ----------
    kind : str
        ``report``, ``regular`` or ``jonswap``.
    parameters : dict
        The checked parameters of that kind (without ``kind``).
    """

    kind: str
    parameters: dict

    @classmethod
    def report(cls, amplitude: float = 1e8, frequency: float = 0.1) -> WaveSpec:
        """The report's forces ``amplitude sin^2(frequency t)`` at H1 and H2.

        Parameters
        ----------
        amplitude : float, optional
            Peak force [N] (a scenario file's default).
        frequency : float, optional
            ``w`` of ``sin^2(w t)`` [rad/s] (a scenario file's default).

        Returns
        -------
        WaveSpec
        """
        return cls("report", {"amplitude": float(amplitude), "frequency": float(frequency)})

    @classmethod
    def jonswap(cls, Hs: float = 2.0, Tp: float = 10.0, gamma: float = 3.3, *,
                n_components: int = 400, jitter: bool = True, exact_m0: bool = False,
                heading: float = 0.0, sampling: str = "point",
                validity: str = "warn") -> WaveSpec:
        """A JONSWAP sea (:func:`~crane_lti.models.waves.jonswap_sea`) at the hull.

        The defaults are a scenario file's.

        Parameters
        ----------
        Hs, Tp, gamma : float, optional
            Significant wave height [m], peak period [s], peak enhancement.
        n_components : int, optional
            Components of a realization.
        jitter, exact_m0 : bool, optional
            As :func:`~crane_lti.models.waves.jonswap_sea`.
        heading : float, optional
            Wave heading [rad].
        sampling : str, optional
            Hull sampling (:data:`~crane_lti.models.waves.SAMPLINGS`).
        validity : str, optional
            A realization beyond the hull model (more than 25 % of its energy above
            1 rad/s): ``warn``, ``error`` or ``ignore``
            (:func:`~crane_lti.models.waves.hull_wave_forces`).

        Returns
        -------
        WaveSpec
        """
        return cls("jonswap", {
            "Hs": float(Hs), "Tp": float(Tp), "gamma": float(gamma),
            "n_components": int(n_components), "jitter": bool(jitter),
            "exact_m0": bool(exact_m0), "heading": float(heading), "sampling": sampling,
            "validity": validity})

    def build(self, params: CraneParams, q_ref=None, seed: int | None = None) -> WaveForces:
        """The wave forces of one realization.

        Parameters
        ----------
        params : CraneParams
            Crane parameters (kw, dw, hull geometry).
        q_ref : array_like, shape (4,), optional
            Reference pose whose hull-point x are used (default th1 = 0).
        seed : int, optional
            Seed of a JONSWAP realization (required for ``jonswap``).

        Returns
        -------
        WaveForces

        Raises
        ------
        HullModelValidityError
            For a sea beyond the hull model with ``validity = "error"``
            (a :class:`~crane_lti.models.waves.hull_wave_forces` warning by default).
        """
        p = dict(self.parameters)
        if self.kind == "report":
            return _report_forces(**p)
        hull = {k: p.pop(k) for k in ("sampling", "half_length", "validity") if k in p}
        if self.kind == "regular":
            sea = regular_sea(**p)
        else:
            if seed is None:
                raise ValueError("a jonswap sea needs the seed of the realization")
            sea = jonswap_sea(seed=seed, **p)
        return hull_wave_forces(sea, params, q_ref=q_ref, **hull)


@dataclass(frozen=True)
class ActuatorSpec:
    """The actuators of a scenario and the rod's stroke limits (reported when hit).

    Attributes
    ----------
    actuators : Actuators
        Saturation, rate limits and lags of M and F.
    s_range : (float, float) or None
        Allowed rod extension [m] (default None: no limit).
    s_rate : float or None
        Allowed ``|ds/dt|`` [m/s] (default None: no limit).
    """

    actuators: Actuators
    s_range: tuple[float, float] | None = None
    s_rate: float | None = None


@dataclass(frozen=True)
class ExecutorSpec:
    """Where the runs go.

    Attributes
    ----------
    kind : str
        ``process`` (a process pool, the default) or ``dask`` (a dask.distributed
        cluster).
    workers : int
        Processes (process pool, or LocalCluster workers without ``address``; default 1).
    address : str or None
        Scheduler address of an existing dask cluster (None: start a LocalCluster).
    """

    kind: str = "process"
    workers: int = 1
    address: str | None = None


@dataclass(frozen=True)
class DesignSpec:
    """What a scenario's design knows (``[design]``), apart from what only the plant has.

    Attributes
    ----------
    params : dict
        CraneParams overrides of the nominal ``CraneParams()`` the design is made for
        (default none: the design does not see ``[plant] params``).
    delay : int or None
        Samples of loop delay the design models (0 to ``MAX_DESIGN_DELAY`` = 2; None:
        ``controller.delay``).
    time_constants : tuple of float or None
        Actuator lags ``(M, F)`` the design models [s] (None: none).
    waves : WaveSpec or None
        The sea the design's wave model is built from (None: the run's own waves, with
        an uncertain sea the drawn one: the design knows the sea state).
    """

    params: dict = field(default_factory=dict)
    delay: int | None = None
    time_constants: tuple[float, float] | None = None
    waves: WaveSpec | None = None

    def crane_params(self) -> CraneParams:
        """The design's parameters: ``CraneParams()`` with :attr:`params`.

        Returns
        -------
        CraneParams
        """
        return CraneParams(**self.params)

    def as_dict(self) -> dict:
        """The design side as a JSON-ready dict (the ``[design]`` table).

        Returns
        -------
        dict
        """
        return {"params": dict(self.params), "delay": self.delay,
                "time_constants": None if self.time_constants is None
                else list(self.time_constants),
                "waves": None if self.waves is None
                else {"kind": self.waves.kind, **self.waves.parameters}}


@dataclass(frozen=True)
class Scenario:
    """A checked closed-loop scenario (see the module docstring for the file format).

    Attributes
    ----------
    name : str
        Name (default the file's stem).
    description : str
        Free text.
    model : str
        ``dependent``, ``reduced`` or ``reduced_locked``.
    params : CraneParams
        The true plant's parameters (``[plant] params`` over ``CraneParams()``).
    operating_point : dict
        ``{"th2": rad, "s": m}`` held by the trim.
    controller : ControllerSpec
        Recipe or file.
    waves : WaveSpec
        Waves.
    sensors : Sensors
        Measured signals and their noise.
    actuators : ActuatorSpec
        Actuators and stroke limits.
    duration : float
        Length of a run [s].
    window : (float, float)
        Window of the metrics [s].
    runs : int
        Number of runs.
    seed : int
        Root seed of the runs' SeedSequence.
    executor : ExecutorSpec
        Where the runs go.
    design : DesignSpec
        What the design knows (default: the nominal plant, ``controller.delay``).
    plant_delay : int or None
        The plant's loop delay in samples (0 to ``MAX_LOOP_DELAY`` = 5; None:
        ``controller.delay``).
    uncertainty : Uncertainty or None
        What each run draws from its seed (plant parameters around :attr:`params`, lag,
        delay, sea state).
    maneuver : Maneuver or None
        A load transfer (``[maneuver]``: waypoints and profile), run by
        :func:`~crane_lti.validation.maneuver_run.run_maneuver` with the recipe
        scheduled over the path.
    source : pathlib.Path or None
        The file read.
    """

    name: str
    description: str
    model: str
    params: CraneParams
    operating_point: dict
    controller: ControllerSpec
    waves: WaveSpec
    sensors: Sensors
    actuators: ActuatorSpec
    duration: float
    window: tuple[float, float]
    runs: int
    seed: int
    executor: ExecutorSpec
    design: DesignSpec = field(default_factory=DesignSpec)
    plant_delay: int | None = None
    uncertainty: Uncertainty | None = None
    maneuver: Maneuver | None = None
    source: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # a controller file brings its own Ts: the run checks its span
        Ts = self.controller.Ts if self.controller.recipe is not None else None
        object.__setattr__(self, "duration", check_duration(self.duration, Ts))
        object.__setattr__(self, "runs", as_int(self.runs, "runs", low=1, high=MAX_RUNS))

    @property
    def loop_delay(self) -> int:
        """The plant's loop delay [samples]: ``[plant] delay``, else ``controller.delay``."""
        return self.controller.delay if self.plant_delay is None else self.plant_delay

    @property
    def design_delay(self) -> int:
        """The delay the design models [samples]: ``[design] delay``, else ``controller.delay``."""
        return self.controller.delay if self.design.delay is None else self.design.delay

    def to_dict(self) -> dict:
        """The scenario as a plain (JSON-ready) dictionary, for results files."""
        c = self.controller
        return {
            "name": self.name,
            "description": self.description,
            "plant": {"model": self.model, "params": self.params.as_dict(),
                      "delay": self.loop_delay},
            "design": {**self.design.as_dict(), "delay": self.design_delay},
            "uncertainty": None if self.uncertainty is None else self.uncertainty.as_dict(),
            "operating_point": dict(self.operating_point),
            "controller": {
                "recipe": c.recipe,
                "file": None if c.file is None else str(c.file),
                "parameters": dict(c.parameters),
                "Ts": c.Ts,
                "delay": c.delay,
            },
            "waves": {"kind": self.waves.kind, **self.waves.parameters},
            "sensors": self.sensors.as_dict(),
            "actuators": {
                **self.actuators.actuators.as_dict(),
                "s_range": None if self.actuators.s_range is None else list(self.actuators.s_range),
                "s_rate": self.actuators.s_rate,
            },
            "duration": self.duration,
            "window": list(self.window),
            "runs": self.runs,
            "seed": self.seed,
            "executor": {
                "kind": self.executor.kind,
                "workers": self.executor.workers,
                "address": self.executor.address,
            },
            "maneuver": None if self.maneuver is None else self.maneuver.as_dict(),
            "source": None if self.source is None else str(self.source),
        }


def check_duration(duration: float, Ts: float | None, name: str = "duration") -> float:
    """A run length: > 0, a whole number of sample periods ``Ts``, at most
    :data:`~crane_lti.simulation.bounds.MAX_LOOP_SAMPLES` samples (checked before any
    work; the message names ``name``, the limit and the memory).

    Parameters
    ----------
    duration : float
        Length of a run [s].
    Ts : float or None
        The controller's sample period [s] (None: only ``duration > 0`` is checked).
    name : str, optional
        The argument's name in messages.

    Returns
    -------
    float

    Raises
    ------
    ValueError, TypeError
        Naming the argument.
    """
    d = as_float(duration, name, low=0.0, low_open=True)
    if Ts is None:
        return d
    Ts = as_float(Ts, "controller.Ts", low=0.0, low_open=True)
    try:
        n = loop_periods(0.0, d, Ts)
    except ValueError:
        raise ValueError(
            f"{name} = {d:g} s is {d / Ts:.6g} sample periods of controller.Ts = {Ts:g} s: "
            f"a run is a whole number of periods (to 1e-9 relative), e.g. "
            f"{max(math.floor(d / Ts + 1e-9), 1) * Ts:g} s") from None
    if n + 1 > MAX_LOOP_SAMPLES:
        raise ValueError(
            f"{name} = {d:g} s at Ts = {Ts:g} s is {n + 1:.4g} samples, more than "
            f"MAX_LOOP_SAMPLES = {MAX_LOOP_SAMPLES} (about 1 kB each: the run would take "
            f"{format_bytes(1000.0 * (n + 1))}, the limit "
            f"{format_bytes(1000.0 * MAX_LOOP_SAMPLES)}); give a shorter duration")
    return d
