"""Closed-loop scenario files (TOML) for ``crane-lti validate SCENARIO.toml --out DIR``.

A scenario names the plant, the operating point, the controller, the waves, the sensors,
the actuators, the duration and metric window, the number of runs, the seed and the
executor. :func:`load_scenario` reads a file (:mod:`tomllib`), :func:`parse_scenario` a
dictionary; both return a frozen, picklable :class:`Scenario` with every value checked.
A bad file raises :class:`~crane_lti.errors.ScenarioError` naming the key (dotted, e.g.
``waves.Hs``) and the accepted values; unknown keys are errors too.

Example (every key but ``controller`` has the compensation scenario's default)::

    duration = 600.0          # s
    window = [300.0, 600.0]   # s; default the second half
    runs = 8
    seed = 2024

    [plant]                   # the true plant
    model = "dependent"       # dependent | reduced | reduced_locked
    params = { mL = 0.6e6 }   # CraneParams overrides (the design does not see them)
    delay = 1                 # loop delay [samples], 0-5; default controller.delay

    [design]                  # what the design knows (every key optional)
    params = { mL = 0.5e6 }   # CraneParams overrides of the nominal CraneParams()
    delay = 1                 # samples the design models, 0-2; default controller.delay
    waves = { kind = "jonswap", Hs = 2.0, Tp = 10.0 }   # default: the run's own sea

    [uncertainty]             # drawn per run from its seed (crane_lti.Uncertainty)
    k1 = [-0.1, 0.1]          # CraneParams fields: relative, p = p_plant (1 + u)
    lag = [0.0, 0.1]          # s, on M and F
    Hs = [1.0, 4.0]           # sea state: absolute
    heading = [0.0, 3.141592653589793]   # values, one drawn with equal weight

    [operating_point]
    th2 = 0.3                 # rad
    s = 22.0                  # m (the locked s of reduced_locked)

    [controller]
    recipe = "compensator"    # compensator | dlqr | mpc, or: file = "ctrl.json" (relative)
    Ts = 0.1
    delay = 1                 # samples, 0-2: the plant's delay and the design's alike
    parameters = { }

    [waves]
    kind = "jonswap"          # report | regular | jonswap
    Hs = 2.0
    Tp = 10.0
    gamma = 3.3
    validity = "warn"         # warn | error | ignore: a sea mostly above 1 rad/s (hull model)

    [sensors]
    names = ["y1", "th1", "th2", "s"]
    sigma = [0.01, 3e-4, 1e-4, 1e-3]

    [actuators]
    limits = [2e8, 3e7]       # |M| N m, |F| N
    time_constants = [0.05, 0.05]   # s, the real lags (the design models [design] ones)

    [maneuver]                # optional: a load transfer (crane_lti.Maneuver rules)
    waypoints = [[60.0, 0.3, 22.0], [150.0, 0.6, 24.0]]   # [t, th2, s] (s, rad, m)
    profile = "jerk_limited"  # jerk_limited | cubic; recipe "compensator", scheduled
                              # over a grid covering the path (controller.parameters
                              # grid_th2 = [...], grid_s = [...] set it)

    [executor]
    kind = "process"          # process | dask
    workers = 2
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path

from crane_lti.checks import as_bool, as_float, as_int
from crane_lti.controllers.discrete import MAX_DESIGN_DELAY
from crane_lti.controllers.protocol import MAX_LOOP_DELAY
from crane_lti.errors import ScenarioError
from crane_lti.models.hull_validity import VALIDITIES
from crane_lti.models.waves import SAMPLINGS
from crane_lti.params import CraneParams
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.maneuver import Maneuver
from crane_lti.simulation.sensors import DEFAULT_SIGNALS, Sensors
from crane_lti.uncertainty import SEA_KEYS, Uncertainty
from crane_lti.validation.maneuver_metrics import AFTER_DELAY_S
from crane_lti.validation.recipes import RECIPES
from crane_lti.validation.specs import (
    EXECUTORS,
    MAX_RUNS,
    MODELS,
    WAVE_KINDS,
    ActuatorSpec,
    ControllerSpec,
    DesignSpec,
    ExecutorSpec,
    Scenario,
    WaveSpec,
    check_duration,
)

__all__ = ["load_scenario", "parse_scenario", "read_toml"]

_TOP = (
    "name", "description", "duration", "window", "runs", "seed", "plant",
    "operating_point", "controller", "waves", "sensors", "actuators", "executor", "design",
    "uncertainty", "maneuver",
)
_WAVE_KEYS = {
    "report": ("kind", "amplitude", "frequency"),
    "regular": ("kind", "amplitude", "omega", "phase", "heading", "sampling", "half_length",
                "validity"),
    "jonswap": (
        "kind", "Hs", "Tp", "gamma", "n_components", "omega_range", "jitter", "exact_m0",
        "heading", "sampling", "half_length", "validity",
    ),
}


# ---------------------------------------------------------------------------- helpers
def _keys(section: Mapping, accepted: Sequence[str], where: str) -> None:
    bad = [k for k in section if k not in accepted]
    if bad:
        key = f"{where}.{bad[0]}" if where else bad[0]
        raise ScenarioError(key, f"unknown key; accepted keys: {', '.join(accepted)}")


def _section(data: Mapping, name: str) -> Mapping:
    value = data.get(name, {})
    if not isinstance(value, Mapping):
        raise ScenarioError(name, f"must be a table ([{name}]), got {value!r}")
    return value


def _number(value, name: str, **limits) -> float:
    try:
        return as_float(value, name, **limits)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(name, str(exc)) from None


def _float(section: Mapping, key: str, where: str, default=None, **limits) -> float:
    value = section.get(key, default)
    name = f"{where}.{key}" if where else key
    if value is None:
        raise ScenarioError(name, "is required")
    return _number(value, name, **limits)


def _int(section: Mapping, key: str, where: str, default: int, **limits) -> int:
    name = f"{where}.{key}" if where else key
    try:
        return as_int(section.get(key, default), name, **limits)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(name, str(exc)) from None


def _bool(section: Mapping, key: str, where: str, default: bool) -> bool:
    name = f"{where}.{key}"
    try:
        return as_bool(section.get(key, default), name)
    except TypeError as exc:
        raise ScenarioError(name, str(exc)) from None


def _choice(section: Mapping, key: str, where: str, accepted: Sequence[str], default) -> str:
    value = section.get(key, default)
    if value not in accepted:
        raise ScenarioError(
            f"{where}.{key}", f"must be one of {', '.join(accepted)}; got {value!r}"
        )
    return value


def _pair(value, name: str) -> tuple[float, float]:
    if (
        not isinstance(value, Sequence)
        or isinstance(value, str)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise ScenarioError(name, f"must be a pair of numbers [low, high], got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ScenarioError(name, f"must be finite with high > low, got {value!r}")
    return lo, hi


# ---------------------------------------------------------------------------- specs
def _overrides(sec: Mapping, where: str) -> dict:
    """CraneParams overrides of a table's ``params`` (each field checked on its own)."""
    overrides = sec.get("params", {})
    if not isinstance(overrides, Mapping):
        raise ScenarioError(where, f"must be a table of CraneParams fields, got {overrides!r}")
    _keys(overrides, CraneParams.names(), where)
    values = {}
    for k in overrides:
        values[k] = _float(overrides, k, where)
        try:  # one field at a time, so the error names it
            CraneParams(**{k: values[k]})
        except ValueError as exc:
            raise ScenarioError(f"{where}.{k}", str(exc)) from None
    return values


def _plant(data: Mapping) -> tuple[str, CraneParams, int | None]:
    sec = _section(data, "plant")
    _keys(sec, ("model", "params", "delay"), "plant")
    model = _choice(sec, "model", "plant", MODELS, "dependent")
    delay = (_int(sec, "delay", "plant", 0, low=0, high=MAX_LOOP_DELAY) if "delay" in sec
             else None)
    return model, CraneParams(**_overrides(sec, "plant.params")), delay


def _design(data: Mapping) -> DesignSpec:
    sec = _section(data, "design")
    _keys(sec, ("params", "delay", "time_constants", "waves"), "design")
    delay = (_int(sec, "delay", "design", 0, low=0, high=MAX_DESIGN_DELAY) if "delay" in sec
             else None)
    tc = None
    if "time_constants" in sec:
        v = sec["time_constants"]
        if isinstance(v, str) or not isinstance(v, Sequence) or len(v) != 2:
            raise ScenarioError("design.time_constants", f"must be [M, F] in s, got {v!r}")
        tc = tuple(_number(x, f"design.time_constants[{i}]", low=0.0) for i, x in enumerate(v))
    waves = None
    if "waves" in sec:
        if not isinstance(sec["waves"], Mapping):
            raise ScenarioError("design.waves", "must be a table with the [waves] keys, got "
                                f"{sec['waves']!r}")
        waves = _waves({"waves": sec["waves"]}, "design.waves")
    return DesignSpec(params=_overrides(sec, "design.params"), delay=delay,
                      time_constants=tc, waves=waves)


def _uncertainty(data: Mapping, waves: WaveSpec) -> Uncertainty | None:
    if "uncertainty" not in data:
        return None
    unc = Uncertainty.from_table(_section(data, "uncertainty"))
    sea = [k for k in SEA_KEYS if k in unc.ranges]
    if sea and waves.kind != "jonswap" and not (sea == ["heading"] and waves.kind == "regular"):
        raise ScenarioError(f"uncertainty.{sea[0]}", f"draws the sea state, which needs "
                            f"waves.kind = 'jonswap' (the waves are {waves.kind!r})")
    return unc


def _operating_point(data: Mapping) -> dict:
    sec = _section(data, "operating_point")
    _keys(sec, ("th2", "s"), "operating_point")
    return {
        "th2": _float(sec, "th2", "operating_point", 0.3),
        "s": _float(sec, "s", "operating_point", 22.0, low=0.0, low_open=True),
    }


def _controller_file(file, base_dir: Path | None, check_files: bool) -> Path:
    """``controller.file``, resolved against the scenario's directory."""
    if not isinstance(file, str) or not file:
        raise ScenarioError("controller.file", f"must be a path, got {file!r}")
    path = Path(file)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if check_files and not path.is_file():
        raise ScenarioError("controller.file", f"no such file: {path}")
    return path


def _controller(data: Mapping, base_dir: Path | None, check_files: bool) -> ControllerSpec:
    if "controller" not in data:
        raise ScenarioError("controller", "is required: a [controller] table with recipe or file")
    sec = _section(data, "controller")
    _keys(sec, ("recipe", "file", "parameters", "Ts", "delay"), "controller")
    recipe, file = sec.get("recipe"), sec.get("file")
    if (recipe is None) == (file is None):
        raise ScenarioError("controller", "give exactly one of recipe (a design name) or file")
    if recipe is not None and (not isinstance(recipe, str) or not recipe.strip()):
        raise ScenarioError("controller.recipe", f"must be a non-empty name, got {recipe!r}")
    if recipe is not None and recipe not in RECIPES:
        raise ScenarioError("controller.recipe",
                            f"must be one of {', '.join(RECIPES)}; got {recipe!r}")
    path = None if file is None else _controller_file(file, base_dir, check_files)
    parameters = sec.get("parameters", {})
    if not isinstance(parameters, Mapping):
        raise ScenarioError("controller.parameters", f"must be a table, got {parameters!r}")
    if "design_params" in parameters:
        raise ScenarioError("controller.parameters.design_params", "is now [design] params "
                            "(the design model's CraneParams overrides of CraneParams())")
    delay = _int(sec, "delay", "controller", 0, low=0, high=MAX_DESIGN_DELAY)
    return ControllerSpec(
        recipe=recipe,
        file=path,
        parameters=dict(parameters),
        Ts=_float(sec, "Ts", "controller", 0.1, low=0.0, low_open=True),
        delay=delay,
    )


def _report_waves(sec: Mapping, w: str = "waves") -> dict:
    d = WaveSpec.report().parameters
    return {"amplitude": _float(sec, "amplitude", w, d["amplitude"], low=0.0),
            "frequency": _float(sec, "frequency", w, d["frequency"], low=0.0, low_open=True)}


def _regular_waves(sec: Mapping, w: str = "waves") -> dict:
    return {"amplitude": _float(sec, "amplitude", w, None, low=0.0, low_open=True),
            "omega": _float(sec, "omega", w, None, low=0.0, low_open=True),
            "phase": _float(sec, "phase", w, 0.0)}


def _jonswap_waves(sec: Mapping, w: str = "waves") -> dict:
    d = WaveSpec.jonswap().parameters
    p = {"Hs": _float(sec, "Hs", w, d["Hs"], low=0.0, low_open=True),
         "Tp": _float(sec, "Tp", w, d["Tp"], low=0.0, low_open=True),
         "gamma": _float(sec, "gamma", w, d["gamma"], low=1.0, high=10.0),
         "n_components": _int(sec, "n_components", w, d["n_components"], low=1, high=100000)}
    if "omega_range" in sec:
        p["omega_range"] = _pair(sec["omega_range"], f"{w}.omega_range")
        if p["omega_range"][0] <= 0:
            raise ScenarioError(f"{w}.omega_range", "must be > 0 rad/s")
    p["jitter"] = _bool(sec, "jitter", w, d["jitter"])
    p["exact_m0"] = _bool(sec, "exact_m0", w, d["exact_m0"])
    return p


def _hull(sec: Mapping, w: str = "waves") -> dict:
    """Heading, hull sampling and the hull model's validity rule of a sea (regular or JONSWAP)."""
    d = WaveSpec.jonswap().parameters
    p = {"heading": _float(sec, "heading", w, d["heading"]),
         "sampling": _choice(sec, "sampling", w, SAMPLINGS, d["sampling"])}
    if "half_length" in sec:
        if p["sampling"] != "half_hull":
            raise ScenarioError(f"{w}.half_length", "is only used with sampling = 'half_hull'")
        p["half_length"] = _float(sec, "half_length", w, None, low=0.0, low_open=True)
    p["validity"] = _choice(sec, "validity", w, VALIDITIES, d["validity"])
    return p


def _waves(data: Mapping, where: str = "waves") -> WaveSpec:
    sec = _section(data, "waves")
    kind = _choice(sec, "kind", where, WAVE_KINDS, "jonswap")
    _keys(sec, _WAVE_KEYS[kind], where)
    if kind == "report":
        return WaveSpec(kind, _report_waves(sec, where))
    p = _regular_waves(sec, where) if kind == "regular" else _jonswap_waves(sec, where)
    return WaveSpec(kind, {**p, **_hull(sec, where)})


def _per_signal(sec: Mapping, key: str, n: int):
    value = sec.get(key)
    if value is None:
        return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, Mapping):
        return {k: _float(value, k, f"sensors.{key}") for k in value}
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == n:
        return [_number(v, f"sensors.{key}[{i}]") for i, v in enumerate(value)]
    raise ScenarioError(
        f"sensors.{key}", f"must be a number, a list of {n} numbers or a table by signal"
    )


def _sensors(data: Mapping, locked: bool = False) -> Sensors:
    sec = _section(data, "sensors")
    _keys(sec, ("names", "sigma", "bias", "quantum"), "sensors")
    default = [n for n in DEFAULT_SIGNALS if not (locked and n == "s")]
    names = sec.get("names", default)
    if (
        not isinstance(names, Sequence)
        or isinstance(names, str)
        or not names
        or not all(isinstance(n, str) for n in names)
    ):
        raise ScenarioError("sensors.names", f"must be a list of signal names, got {names!r}")
    sigmas = dict(zip(DEFAULT_SIGNALS, (0.01, 3e-4, 1e-4, 1e-3), strict=True))
    default_sigma = [sigmas[n] for n in names] if list(names) == default else None
    sigma = _per_signal(sec, "sigma", len(names))
    try:
        return Sensors(
            tuple(names),
            sigma=default_sigma if "sigma" not in sec else sigma,
            bias=_per_signal(sec, "bias", len(names)),
            quantum=_per_signal(sec, "quantum", len(names)),
        )
    except (TypeError, ValueError) as exc:
        raise ScenarioError("sensors", str(exc)) from None


def _actuators(data: Mapping) -> ActuatorSpec:
    sec = _section(data, "actuators")
    accepted = ("limits", "rate_limits", "time_constants", "s_range", "s_rate")
    _keys(sec, accepted, "actuators")
    kwargs = {}
    for key in ("limits", "rate_limits", "time_constants"):
        if key not in sec:
            continue
        value = sec[key]
        values = value if isinstance(value, Sequence) and not isinstance(value, str) else [value]
        if len(values) not in (1, 2):
            raise ScenarioError(f"actuators.{key}", f"must be a number or [M, F], got {value!r}")
        kwargs[key] = [
            _number(v, f"actuators.{key}[{i}]", low=0.0, low_open=key != "time_constants")
            for i, v in enumerate(values)
        ]
    s_range = _pair(sec["s_range"], "actuators.s_range") if "s_range" in sec else None
    s_rate = (
        _float(sec, "s_rate", "actuators", None, low=0.0, low_open=True)
        if "s_rate" in sec
        else None
    )
    return ActuatorSpec(Actuators(("M", "F"), **kwargs), s_range, s_rate)


def _executor(data: Mapping) -> ExecutorSpec:
    sec = _section(data, "executor")
    _keys(sec, ("kind", "workers", "address"), "executor")
    kind = _choice(sec, "kind", "executor", EXECUTORS, "process")
    address = sec.get("address")
    if address is not None and (kind != "dask" or not isinstance(address, str) or not address):
        raise ScenarioError(
            "executor.address", "must be a scheduler address string, with kind = 'dask'"
        )
    return ExecutorSpec(kind, _int(sec, "workers", "executor", 1, low=1, high=1024), address)


def _maneuver(data: Mapping, model: str, controller: ControllerSpec,
              duration: float) -> Maneuver | None:
    """``[maneuver]``: the waypoint rules (:class:`Maneuver`), s fixed on reduced_locked,
    the last waypoint and the after-arrival window inside the run, the compensator recipe
    (scheduled over the path)."""
    if "maneuver" not in data:
        return None
    man = Maneuver.from_table(data["maneuver"], _operating_point(data))
    W = man.waypoints
    if model == "reduced_locked" and W[:, 2].max() > W[:, 2].min():
        raise ScenarioError("maneuver.waypoints", "moves s, which plant model "
                            "'reduced_locked' holds: give model 'reduced' or 'dependent'")
    if not man.duration + AFTER_DELAY_S < duration:
        raise ScenarioError("maneuver.waypoints", f"the last waypoint t = {man.duration:g} s "
                            f"plus the after-arrival window's {AFTER_DELAY_S:g} s is after "
                            f"the end of the run (duration = {duration:g} s)")
    if controller.recipe != "compensator":
        raise ScenarioError("controller.recipe", "a [maneuver] is run by the compensator "
                            "recipe scheduled over its path: give recipe = 'compensator'")
    return man


def parse_scenario(
    data: Mapping, *, base_dir: str | Path | None = None, check_files: bool = True
) -> Scenario:
    """Check a scenario given as a dictionary (e.g. parsed TOML).

    Parameters
    ----------
    data : dict
        The scenario (see the module docstring).
    base_dir : str or pathlib.Path, optional
        Directory that relative file paths are resolved against.
    check_files : bool, optional
        Require a controller file to exist (default True).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the key and the accepted values.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("", f"must be a table of keys, got {type(data).__name__}")
    base = None if base_dir is None else Path(base_dir)
    _keys(data, _TOP, "")
    name = data.get("name", "scenario")
    description = data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        bad = "name" if not isinstance(name, str) else "description"
        raise ScenarioError(bad, "must be a string")
    model, params, plant_delay = _plant(data)
    duration = _float(data, "duration", "", 600.0, low=0.0, low_open=True)
    if "window" in data:
        window = _pair(data["window"], "window")
        if not (0.0 <= window[0] and window[1] <= duration):
            raise ScenarioError("window", f"must lie inside [0, duration = {duration:g}] s")
    else:
        window = (0.5 * duration, duration)
    controller = _controller(data, base, check_files)
    try:  # before any work: a whole number of periods, a bounded number of samples
        check_duration(duration, controller.Ts if controller.recipe is not None else None)
    except ValueError as err:
        raise ScenarioError("duration", str(err)) from None
    waves = _waves(data)
    return Scenario(
        name=name,
        description=description,
        model=model,
        params=params,
        operating_point=_operating_point(data),
        controller=controller,
        waves=waves,
        sensors=_sensors(data, locked=model == "reduced_locked"),
        actuators=_actuators(data),
        duration=duration,
        window=window,
        runs=_int(data, "runs", "", 1, low=1, high=MAX_RUNS),
        seed=_int(data, "seed", "", 0, low=0),
        executor=_executor(data),
        design=_design(data),
        plant_delay=plant_delay,
        uncertainty=_uncertainty(data, waves),
        maneuver=_maneuver(data, model, controller, duration),
    )


def read_toml(path: str | Path) -> dict:
    """The dictionary of a TOML file, ``name`` defaulting to the file's stem.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (not valid TOML: a :class:`~crane_lti.errors.ScenarioError`).
    """
    path = Path(path)
    with path.open("rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError("", f"{path} is not valid TOML: {exc}") from None
    data.setdefault("name", path.stem)
    return data


def load_scenario(path: str | Path, *, check_files: bool = True) -> Scenario:
    """Read and check a TOML scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    check_files : bool, optional
        Require a controller file to exist (default True).

    Returns
    -------
    Scenario
        With ``name`` defaulting to the file's stem and ``source`` the file.

    Raises
    ------
    ScenarioError
        If the file is not valid TOML or a key is invalid.
    FileNotFoundError
        If the file does not exist.
    """
    path = Path(path)
    data = read_toml(path)
    scenario = parse_scenario(data, base_dir=path.parent, check_files=check_files)
    object.__setattr__(scenario, "source", path.resolve())
    return scenario

