"""Controller recipes of a scenario: names -> design functions -> a DiscreteController.

A recipe designs a controller of the sampled-data protocol for the plant linearized at
the scenario's operating point, from the scenario's ``[controller]`` table::

    [controller]
    recipe = "compensator"       # compensator | dlqr | mpc | file
    Ts = 0.1
    parameters = { wave_model = "jonswap", exact_output = true }

Every recipe gets a :class:`DesignContext` (the linearization, ``Ts``, delay, the
measured signals and their noise, the actuator limits, the waves) and a parameter table,
checks the table (unknown keys and bad values raise :class:`~crane_lti.errors.ScenarioError`
naming ``controller.parameters.<key>`` and the accepted values) and returns the controller.

``compensator``
    :func:`~crane_lti.controllers.design_compensator`: discrete LQG with a model of the
    wave forces and regulator feedforward. ``wave_model``: ``"harmonics"`` (bias plus
    sinusoids at ``omegas``; default for report and regular waves, at the wave frequency
    and its double), ``"jonswap"`` (bias plus a shaping filter fitted to the force
    spectrum ``(kw^2 + dw^2 w^2) S(w)`` of :func:`~crane_lti.models.waves.jonswap_spectrum`;
    default for JONSWAP waves) or ``"bias"``; ``input_bias`` adds bias states on the
    commands (offset-free under a wrong trim), ``input_omegas`` harmonics on them (what
    the nonlinear crane adds at twice the wave frequency); ``exact_output`` regulates the exact
    load point ``P(q_hat)`` of the kinematics (:func:`exact_output_controller`);
    ``exact_dynamics`` also cancels the model's nonlinear dynamics on the commands
    (:class:`~crane_lti.controllers.DynamicsCorrection`; with or without ``exact_output``).
``dlqr``
    Discrete LQR on the load point plus a Kalman filter with a random-walk estimate of
    the wave forces (and of command biases): the compensator with ``wave_model="bias"``
    (``exact_output``, ``exact_dynamics`` as there).
``mpc``
    :class:`~crane_lti.controllers.MPC` on the compensator's sampled model (plant plus
    wave model, with the design's delay, its filter-form Kalman gain), bounds = the
    actuator limits, rate limits from the actuators; ``horizon``, ``on_failure``.
``file``
    :func:`~crane_lti.controllers.load_controller` of ``path`` with the plant checks
    (a scenario's ``controller.file`` uses it).

Common parameters: ``tolerance`` (load-point deviation weighted as one, 0.01 m),
``regulated`` (default ``xP, yP``; ``yP`` with the rod locked), ``noise`` (measurement
sigmas of the design, default the sensors'), ``noise_factor`` (the design's sigmas are
``noise`` times this, default 1: a slower, more delay-tolerant estimator). The design
model's parameters are the scenario's ``[design] params`` (not a recipe parameter).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import as_bool, as_float, as_int
from crane_lti.controllers.compensator import NOISE, compensation_weights, design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics, jonswap_force_filter
from crane_lti.controllers.exact import exact_output_controller
from crane_lti.controllers.files import load_controller
from crane_lti.controllers.mpc import compensator_mpc
from crane_lti.errors import ScenarioError
from crane_lti.validation.specs import WaveSpec

__all__ = ["RECIPES", "RECOMMENDED", "DesignContext", "build_controller", "compensator_for",
           "recommended"]

#: Wave models of the compensator recipes.
WAVE_MODELS = ("auto", "harmonics", "jonswap", "bias")
FORMS = ("filter", "predictor")
ON_FAILURE = ("raise", "fallback")


@dataclass(frozen=True, eq=False)
class DesignContext:
    """What a recipe designs for.

    Attributes
    ----------
    lin : LinearModel
        Linearization of the design model at the trimmed operating point.
    Ts : float
        Sample period [s].
    delay : int
        Computation delay of the loop (0 or 1).
    measured : tuple of str
        Measured signals (the sensors').
    noise : dict
        Sensor noise standard deviations by signal.
    limits : dict
        ``{command: max |u|}`` of the actuators (total command).
    rate_limits : dict
        ``{command: max |du/dt|}`` (inf for none).
    waves : WaveSpec
        The scenario's waves.
    base_dir : pathlib.Path or None
        Directory of the scenario file (for relative paths).
    time_constants : dict or None
        ``{command: tau}`` [s] of the actuator lags the design models (``[design]
        time_constants``; default none).
    trim : callable or None
        ``trim({field: factor})`` -> ``{input: value}``: the trim inputs [N m, N] of the
        design's crane at the same pose with those ``CraneParams`` fields scaled (e.g.
        ``{"mL": 1.2}``), for ``payload_margin``; None where no trim can be computed.
    """

    lin: LinearModel
    Ts: float
    delay: int
    measured: tuple[str, ...]
    noise: dict
    limits: dict
    rate_limits: dict
    waves: WaveSpec
    base_dir: object = None
    time_constants: dict | None = None
    trim: Callable[[Mapping[str, float]], Mapping[str, float]] | None = None

    @property
    def locked(self) -> bool:
        """True if the design model has the rod locked (no coordinate s)."""
        return "s" not in self.lin.coords

    @property
    def commands(self) -> tuple[str, ...]:
        """``M, F``, or ``M`` alone with the rod locked."""
        return ("M",) if self.locked else ("M", "F")


# ----------------------------------------------------------------------------- checks
def _key(key: str) -> str:
    return f"controller.parameters.{key}"


def _check_keys(params: Mapping, accepted, recipe: str) -> None:
    if not isinstance(params, Mapping):
        raise ScenarioError("controller.parameters", f"must be a table, got {params!r}")
    bad = [k for k in params if k not in accepted]
    if bad:
        raise ScenarioError(
            _key(bad[0]),
            f"unknown parameter of recipe {recipe!r}; accepted: {', '.join(sorted(accepted))}",
        )


def _num(params: Mapping, key: str, default, **limits) -> float:
    try:
        return as_float(params.get(key, default), _key(key), **limits)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(_key(key), str(exc)) from None


def _flag(params: Mapping, key: str, default: bool) -> bool:
    try:
        return as_bool(params.get(key, default), _key(key))
    except TypeError as exc:
        raise ScenarioError(_key(key), str(exc)) from None


def _choice(params: Mapping, key: str, accepted, default) -> str:
    value = params.get(key, default)
    if value not in accepted:
        raise ScenarioError(_key(key), f"must be one of {', '.join(accepted)}; got {value!r}")
    return value


def _numbers(params: Mapping, key: str, default, n: int | None = None) -> tuple[float, ...]:
    value = params.get(key, default)
    values = value if isinstance(value, list | tuple) else [value]
    if not values or (n is not None and len(values) != n):
        size = "a non-empty list" if n is None else f"{n} values"
        raise ScenarioError(_key(key), f"must be {size} of numbers > 0, got {value!r}")
    out = []
    for i, v in enumerate(values):
        try:
            out.append(as_float(v, f"{_key(key)}[{i}]", low=0.0, low_open=True))
        except (TypeError, ValueError) as exc:
            raise ScenarioError(_key(key), str(exc)) from None
    return tuple(out)


def _names(params: Mapping, key: str, default: tuple[str, ...], accepted) -> tuple[str, ...]:
    value = params.get(key, list(default))
    if (
        not isinstance(value, list | tuple)
        or not value
        or not all(isinstance(v, str) and v in accepted for v in value)
    ):
        raise ScenarioError(
            _key(key), f"must be a list of names from {', '.join(accepted)}; got {value!r}"
        )
    return tuple(value)


def _noise(ctx: DesignContext, params: Mapping) -> dict[str, float]:
    """The design's measurement sigmas: ``noise`` (default the sensors') x ``noise_factor``."""
    factor = _num(params, "noise_factor", 1.0, low=0.0, low_open=True, high=1e3)
    return {k: factor * v for k, v in _base_noise(ctx, params).items()}


def _base_noise(ctx: DesignContext, params: Mapping) -> dict[str, float]:
    given = params.get("noise")
    if given is not None:
        if not isinstance(given, Mapping) or set(given) != set(ctx.measured):
            raise ScenarioError(_key("noise"), "must be a table with one sigma per measured "
                                f"signal ({', '.join(ctx.measured)}); got {given!r}")
        return {k: _num(given, k, None, low=0.0, low_open=True) for k in ctx.measured}
    out = {}
    for name in ctx.measured:
        sigma = float(ctx.noise.get(name, 0.0))
        if sigma <= 0:
            sigma = NOISE.get(name, 0.0)
        if sigma <= 0:
            raise ScenarioError(_key("noise"), f"the sensor {name!r} has no noise, which a "
                                f"Kalman filter cannot use: give noise = {{{name} = sigma}}")
        out[name] = sigma
    return out


# ----------------------------------------------------------------------------- wave models
_WAVE_KEYS = ("wave_model", "omegas", "jonswap_order", "Hs", "Tp", "gamma", "drift",
              "input_bias", "bias_drift", "input_omegas")
_DESIGN_KEYS = ("tolerance", "regulated", "noise", "noise_factor", "form",
                "payload_margin")
_EXACT_KEYS = ("exact_output", "exact_dynamics")


def _default_omegas(waves: WaveSpec) -> tuple[float, ...]:
    p = waves.parameters
    if waves.kind == "report":
        w = 2.0 * p["frequency"]  # sin^2(w t) oscillates at 2 w
    elif waves.kind == "regular":
        w = p["omega"]
    else:
        raise ScenarioError(_key("omegas"), "is required with wave_model = 'harmonics' and "
                            "JONSWAP waves (frequencies in rad/s)")
    return (w, 2.0 * w)  # the second harmonic: second-order kinematics and dynamics


def _jonswap_filter(ctx: DesignContext, params: Mapping):
    """The shaping filter of the forces ``(kw^2 + dw^2 w^2) S(w)`` of a JONSWAP sea.

    ``Hs``, ``Tp``, ``gamma`` default to the scenario's sea; ``jonswap_order`` 2 or 4.
    """
    wp = ctx.waves.parameters if ctx.waves.kind == "jonswap" else {}
    for k in ("Hs", "Tp"):
        if k not in params and k not in wp:
            raise ScenarioError(_key(k), "is required for wave_model = 'jonswap' when the "
                                "scenario's waves are not JONSWAP")
    Hs = _num(params, "Hs", wp.get("Hs"), low=0.0, low_open=True)
    Tp = _num(params, "Tp", wp.get("Tp"), low=0.0, low_open=True)
    gamma = _num(params, "gamma", wp.get("gamma", 3.3), low=1.0, high=10.0)
    try:
        order = as_int(params.get("jonswap_order", 2), _key("jonswap_order"), low=2, high=4)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(_key("jonswap_order"), str(exc)) from None
    if order not in (2, 4):
        raise ScenarioError(_key("jonswap_order"), f"must be one of 2, 4; got {order}")
    return jonswap_force_filter(ctx.lin.model.params, Hs, Tp, gamma, order)


def _wave_kind(ctx: DesignContext, params: Mapping) -> str:
    """``wave_model`` resolved: ``auto`` is ``jonswap`` for JONSWAP waves, else ``harmonics``."""
    kind = _choice(params, "wave_model", WAVE_MODELS, "auto")
    if kind == "auto":
        kind = "jonswap" if ctx.waves.kind == "jonswap" else "harmonics"
    return kind


def wave_model(ctx: DesignContext, params: Mapping):
    """The exosystem of a compensator recipe (wave forces and command biases).

    Parameters
    ----------
    ctx : DesignContext
        The design context.
    params : mapping
        The recipe's parameters (``wave_model``, ``omegas``, ``jonswap_order``, ``Hs``,
        ``Tp``, ``gamma``, ``drift``, ``input_bias``, ``bias_drift``, ``input_omegas``).

    Returns
    -------
    Exosystem
    """
    kind = _wave_kind(ctx, params)
    drift = _num(params, "drift", 1e5, low=0.0, low_open=True)
    parts = [bias(("Fw1", "Fw2"), drift=drift)]
    if kind == "harmonics":
        omegas = (_numbers(params, "omegas", None) if "omegas" in params
                  else _default_omegas(ctx.waves))
        parts.append(harmonics(("Fw1", "Fw2"), omegas, drift=drift))
    elif kind == "jonswap":
        parts.append(_jonswap_filter(ctx, params))
    bd = _numbers(params, "bias_drift", [1e5, 1e4][: len(ctx.commands)], len(ctx.commands))
    if _flag(params, "input_bias", True):
        parts.append(bias(ctx.commands, drift=bd))
    if params.get("input_omegas"):
        parts.append(harmonics(ctx.commands, _numbers(params, "input_omegas", None), drift=bd))
    return combine(*parts)


def _compensator(ctx: DesignContext, params: Mapping, wave: str | None = None):
    params = dict(params)
    if wave is not None:
        params["wave_model"] = wave
    tolerance = _num(params, "tolerance", 0.01, low=0.0, low_open=True)
    outputs = ctx.lin.model.output_names()
    regulated = _names(params, "regulated", ("yP",) if ctx.locked else ("xP", "yP"), outputs)
    if len(regulated) != len(ctx.commands):
        raise ScenarioError(_key("regulated"), f"must name {len(ctx.commands)} output(s), as "
                            f"many as the commands {', '.join(ctx.commands)}; got {regulated}")
    Q, R = compensation_weights(ctx.lin, limits={c: ctx.limits[c] for c in ctx.commands},
                                tolerance=tolerance, regulated=regulated,
                                trims=_payload_trims(ctx, params))
    form = _choice(params, "form", FORMS, "filter")
    return design_compensator(
        ctx.lin, wave_model(ctx, params), Ts=ctx.Ts, measured=ctx.measured,
        noise=_noise(ctx, params), inputs=ctx.commands, regulated=regulated, Q=Q, R=R,
        form=form, delay=ctx.delay, time_constants=ctx.time_constants)


def _payload_trims(ctx: DesignContext, params: Mapping) -> list:
    """The trims at a load ``payload_margin`` heavier and lighter (none for margin 0)."""
    m = _num(params, "payload_margin", 0.0, low=0.0, high=0.9)
    if m == 0.0:
        return []
    if ctx.trim is None:
        raise ScenarioError(_key("payload_margin"), "needs the trim of the design's crane "
                            "with another load, which this design context cannot compute")
    return [ctx.trim({"mL": 1.0 + m}), ctx.trim({"mL": 1.0 - m})]


def _exact(comp, params: Mapping):
    """The compensator's controller: linear, or with the exact output and/or dynamics."""
    output = _flag(params, "exact_output", False)
    dynamics = _flag(params, "exact_dynamics", False)
    if not (output or dynamics):
        return comp.controller
    try:
        return exact_output_controller(comp, None if output else "linear", dynamics=dynamics)
    except ValueError as exc:  # e.g. the model's inputs cannot represent its dynamics
        raise ScenarioError(_key("exact_dynamics" if dynamics else "exact_output"),
                            str(exc)) from None


#: The recommended robust designs, the ``compensator`` recipe's defaults by wave model:
#: tuned over ``Uncertainty.default()`` with one sample of loop delay in the plant and the
#: design (benchmarks/robust_design_study.py; docs/validation_engine.md has the table).
#: Explicit parameters adjust them; the earlier defaults are reachable by theirs
#: (``tolerance = 0.01``, ``drift = 1e5``, ``bias_drift = [1e5, 1e4]``,
#: ``jonswap_order = 2``, ``input_omegas = []``, ``noise_factor = 1``,
#: ``exact_output = exact_dynamics = false``).
RECOMMENDED: dict[str, dict] = {
    # input-bias random walks x5: the bias states follow what the plant error and the
    # lag put on M, F (worst case 25.4 -> 32.5 dB over 31 runs of 600 s); order 2 does as
    # well as 4 with half the filter states; the design's noise x2: one more sample of
    # delay at every vertex of the set (0 at the 128 with a 0.1 s lag without it); the M
    # weight from the headroom at a load 20 % heavier (the set's mL range: 1.17e8 N m
    # instead of 1.68e8): every run of 3 x 64 draws stable (63 of 64 without it, the
    # torque limit in a wave group at mL +19 %, Hs 3.4 m), the mean within 0.2 dB
    "jonswap": {"jonswap_order": 2, "tolerance": 0.01, "bias_drift": (5e5, 5e4),
                "noise_factor": 2.0, "exact_output": True, "exact_dynamics": True,
                "payload_margin": 0.2},
    # the harmonics' random walk x3, the same harmonics on M, F, 0.01 m and the design's
    # noise x10: no saturation at d -30 % with a 0.1 s lag (worst 2.7 -> 46.6 dB), one
    # more sample of delay at every vertex, MIMO disk margin 0.90
    "harmonics": {"tolerance": 0.01, "drift": 3e5, "input_omegas": "the wave harmonics",
                  "noise_factor": 10.0, "exact_output": True, "exact_dynamics": True},
    "bias": {},
}


def recommended(ctx: DesignContext, params: Mapping) -> dict:
    """The ``compensator`` recipe's parameters: :data:`RECOMMENDED` under ``params``.

    Parameters
    ----------
    ctx : DesignContext
        What to design for (its waves pick the wave model of ``wave_model = "auto"``; the
        input harmonics are the wave harmonics, ``omegas`` or their default).
    params : mapping
        The given parameters (they win).

    Returns
    -------
    dict
    """
    kind = _wave_kind(ctx, params)
    out = dict(RECOMMENDED[kind])
    if "bias_drift" in out:
        out["bias_drift"] = list(out["bias_drift"][: len(ctx.commands)])
    if "noise" in params:  # sigmas given: as given unless a factor is given too
        out.pop("noise_factor", None)
    if out.get("input_omegas") == "the wave harmonics":
        out["input_omegas"] = list(_numbers(params, "omegas", None) if "omegas" in params
                                   else _default_omegas(ctx.waves))
    return {**out, **params}


def compensator_for(ctx: DesignContext, params: Mapping, recipe: str = "compensator"):
    """The :class:`~crane_lti.controllers.Compensator` behind a recipe's controller.

    (The recipes return its controller; this is the whole design, e.g. for
    :func:`~crane_lti.controllers.predicted_rms`.)

    Parameters
    ----------
    ctx : DesignContext
        What to design for.
    params : mapping
        The recipe's parameters (``exact_output`` and ``exact_dynamics`` are ignored here;
        an MPC's ``horizon`` and ``on_failure`` must be left out).
    recipe : {"compensator", "mpc"}, optional
        Whose compensator: the ``compensator`` recipe's (under :data:`RECOMMENDED`) or
        the one an ``mpc`` recipe predicts with (the plain defaults).

    Returns
    -------
    Compensator
    """
    if recipe not in ("compensator", "mpc"):
        raise ValueError(f"recipe must be 'compensator' or 'mpc', got {recipe!r}")
    _check_keys(params, _WAVE_KEYS + _DESIGN_KEYS + _EXACT_KEYS, recipe)
    return _compensator(ctx, recommended(ctx, params) if recipe == "compensator" else params)


def _recipe_compensator(ctx: DesignContext, params: Mapping):
    _check_keys(params, _WAVE_KEYS + _DESIGN_KEYS + _EXACT_KEYS, "compensator")
    params = recommended(ctx, params)
    return _exact(_compensator(ctx, params), params)


def _recipe_dlqr(ctx: DesignContext, params: Mapping):
    _check_keys(params, _DESIGN_KEYS + ("drift", "input_bias", "bias_drift") + _EXACT_KEYS,
                "dlqr")
    return _exact(_compensator(ctx, params, wave="bias"), params)


def _mpc_options(ctx: DesignContext, params: Mapping) -> tuple[int, str]:
    """``horizon`` and ``on_failure`` of the mpc recipe (checked; the prediction model
    carries the design's delay, ``ctx.delay``)."""
    try:
        N = as_int(params.get("horizon", 20), _key("horizon"), low=1, high=200)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(_key("horizon"), str(exc)) from None
    return N, _choice(params, "on_failure", ON_FAILURE, "fallback")


def _recipe_mpc(ctx: DesignContext, params: Mapping):
    _check_keys(params, _WAVE_KEYS + ("tolerance", "regulated", "noise", "noise_factor",
                                      "horizon", "on_failure"), "mpc")
    N, on_failure = _mpc_options(ctx, params)
    comp = _compensator(ctx, params)
    mpc = compensator_mpc(comp, ctx.lin, {c: ctx.limits[c] for c in ctx.commands}, Ts=ctx.Ts,
                          tolerance=_num(params, "tolerance", 0.01, low=0.0, low_open=True),
                          horizon=N, rate_limits=ctx.rate_limits, on_failure=on_failure)
    mpc.recipe = {"name": "mpc", "horizon": N, "on_failure": on_failure,
                  "compensator": comp.controller.recipe}
    return mpc


def _recipe_file(ctx: DesignContext, params: Mapping):
    """The controller of a file, checked against the plant, ``Ts`` and the sensors.

    A file that loads with a warning (an unstable controller, no plant description)
    returns a controller whose ``load_warnings`` holds the messages, for the run's
    results; a bad file raises :class:`~crane_lti.controllers.ControllerFileError`
    naming the file and the key.
    """
    _check_keys(params, ("path",), "file")
    path = params.get("path")
    if not isinstance(path, str | Path) or not str(path):
        raise ScenarioError(_key("path"), f"must be the path of a controller file, got {path!r}")
    path = Path(path)
    if not path.is_absolute() and ctx.base_dir is not None:
        path = Path(ctx.base_dir) / path
    if not path.is_file():
        raise ScenarioError(_key("path"), f"no such file: {path}")
    ctrl = load_controller(path, plant=ctx.lin)
    if not math.isclose(float(ctrl.Ts), ctx.Ts, rel_tol=1e-9):
        raise ScenarioError("controller.Ts", f"the controller file {path.name} runs at Ts = "
                            f"{ctrl.Ts:g} s; the scenario has Ts = {ctx.Ts:g} s")
    missing = [m for m in ctrl.measured if m not in ctx.measured]
    if missing:
        raise ScenarioError("sensors.names", f"the controller file {path.name} measures "
                            f"{', '.join(missing)}, which the sensors do not")
    return ctrl


#: Recipe names and their design functions ``(DesignContext, parameters) -> controller``.
RECIPES: dict[str, Callable] = {
    "compensator": _recipe_compensator,
    "dlqr": _recipe_dlqr,
    "mpc": _recipe_mpc,
    "file": _recipe_file,
}


def build_controller(recipe: str, ctx: DesignContext, parameters: Mapping | None = None):
    """Design (or load) the controller of a recipe.

    Parameters
    ----------
    recipe : str
        A name of :data:`RECIPES`.
    ctx : DesignContext
        What to design for.
    parameters : mapping, optional
        The recipe's parameters (``controller.parameters`` of the scenario).

    Returns
    -------
    DiscreteController
        A LinearController, ExactOutputController or MPC.

    Raises
    ------
    ScenarioError
        For an unknown recipe or a bad parameter (naming the key and accepted values).
    """
    if recipe not in RECIPES:
        raise ScenarioError("controller.recipe",
                            f"must be one of {', '.join(RECIPES)}; got {recipe!r}")
    if not isinstance(ctx, DesignContext):
        raise TypeError(f"ctx must be a DesignContext, got {type(ctx).__name__}")
    return RECIPES[recipe](ctx, {} if parameters is None else parameters)
