"""The cases of the compensation headline, as typed scenarios and designs.

The compensation scenario (trim at th2 = 0.3 rad, s = 22 m; 10 Hz zero-order hold;
measured y1, th1, th2, s with noise 1 cm, 3e-4 rad, 1e-4 rad, 1 mm; |M| <= 2e8 N m,
|F| <= 3e7 N on the total command; metrics over the second half of each run) is built
by :func:`headline_scenario` directly from the specs of
:mod:`crane_lti.validation.specs`; :func:`headline_design` designs its controller by the
recipes of :mod:`crane_lti.validation.recipes`; :func:`headline_cases` lists every
closed-loop case of :func:`crane_lti.cases.compensation.control_results`:

* ``headline``: the report's waves with the exact model (the load point ``P(q_hat)``
  and the nonlinear dynamics cancelled on M, F) and with the linear ``C_P x``; one
  JONSWAP realization;
* ``exact_model``: the exact load point alone (report's waves, JONSWAP) and the linear
  JONSWAP design;
* ``robustness``: the same controllers with an actuator lag, a payload of +-20 %, a
  one-sample delay, a sea of Tp 8 s and 12 s, and redesigns (the delay in the design,
  also for JONSWAP; Ts 0.05 s and 0.2 s);
* ``saturation``: MPC and the clipped linear design at each torque limit of the level.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from crane_lti.controllers.compensator import Compensator, linear_controller
from crane_lti.controllers.files import controller_to_dict
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.mpc import mpc_state_order
from crane_lti.controllers.protocol import LinearController
from crane_lti.params import CraneParams
from crane_lti.simulation.actuators import Actuators
from crane_lti.simulation.sensors import compensation_sensors
from crane_lti.validation.recipes import compensator_for
from crane_lti.validation.runner import (
    RunSpec,
    design_context,
    design_controller,
    design_linearization,
    operating_point,
)
from crane_lti.validation.specs import (
    ActuatorSpec,
    ControllerSpec,
    DesignSpec,
    ExecutorSpec,
    Scenario,
    WaveSpec,
)

__all__ = [
    "JONSWAP_DELAY",
    "LIMITS",
    "MPC_HORIZON",
    "POSE",
    "SEA",
    "TOLERANCE",
    "TOLERANCE_JONSWAP",
    "TOLERANCE_MPC",
    "TS",
    "Case",
    "Design",
    "clipped_design",
    "headline_cases",
    "headline_design",
    "headline_scenario",
    "jonswap_design",
    "max_abs_z",
    "mpc_design",
    "report_design",
    "robust_design",
]

#: The pose of the compensation scenario [rad, m].
POSE: dict[str, float] = {"th2": 0.3, "s": 22.0}
#: Actuator limits on the total command: |M| [N m], |F| [N].
LIMITS: tuple[float, float] = (2.0e8, 3.0e7)
#: Load-point deviation weighted as one in the headline designs [m]. Chosen so that the
#: same controller keeps every ``|z| < 1`` with an unmodelled one-sample computation
#: delay (with 0.01 m the regulator alone loses that: max |z| 1.71 with the delay).
TOLERANCE: float = 0.5
#: Load-point tolerance of the JONSWAP design [m]: the robust 0.5 m costs about 9 dB in
#: the sea (35.1 against 44.1 dB on one 600 s run, ``examples/exact_dynamics_study.py``);
#: this design is not robust to an unmodelled one-sample delay (reported).
TOLERANCE_JONSWAP: float = 0.01
#: Load-point tolerance of the saturation study [m] (MPC and the clipped linear design
#: with the same weights; aggressive, so that the torque limits bind).
TOLERANCE_MPC: float = 0.01
#: MPC horizon [samples].
MPC_HORIZON: int = 20
#: Sample period of the headline [s].
TS: float = 0.1
#: Loop delay of the JONSWAP headline [samples]: a real 10 Hz loop's, modelled by the design.
JONSWAP_DELAY: int = 1
#: The JONSWAP sea of the scenario.
SEA: dict[str, float] = {"Hs": 2.0, "Tp": 10.0, "gamma": 3.3}


# ----------------------------------------------------------------------------- designs
def report_design(*, exact: bool = True, tolerance: float = TOLERANCE,
                  dynamics: bool | None = None) -> dict:
    """Recipe parameters of the headline compensator for the report's waves (every
    parameter explicit, so the recipe's recommended defaults do not change it).

    Bias and 0.2 + 0.4 rad/s harmonics of Fw1, Fw2, input biases and a 0.4 rad/s
    harmonic on M, F (the second-order kinematics and dynamics act at twice the wave
    frequency), compensation weights with ``tolerance``.

    Parameters
    ----------
    exact : bool, optional
        The exact model in the loop (default: the load point ``P(q_hat)`` of the
        kinematics and the nonlinear dynamics cancelled on the commands,
        :class:`~crane_lti.controllers.DynamicsCorrection`) or the linear design
        (``C_P x``).
    tolerance : float, optional
        Load-point deviation weighted as one [m].
    dynamics : bool, optional
        The dynamics correction on its own (default: as ``exact``); ``exact=True,
        dynamics=False`` is the exact load point with the linear dynamics.

    Returns
    -------
    dict
        ``controller.parameters`` of the ``compensator`` recipe.
    """
    return {"wave_model": "harmonics", "omegas": [0.2, 0.4], "input_omegas": [0.4],
            "tolerance": float(tolerance), "drift": 1e5, "bias_drift": [1e5, 1e4],
            "noise_factor": 1.0, "exact_output": bool(exact),
            "exact_dynamics": bool(exact if dynamics is None else dynamics)}


def jonswap_design(*, Tp: float = SEA["Tp"], exact: bool = True,
                   tolerance: float = TOLERANCE_JONSWAP, dynamics: bool | None = None) -> dict:
    """Recipe parameters of the earlier JONSWAP compensator (order-4 shaping filter of the
    forces; every parameter explicit: the recommended design is :func:`robust_design`).

    Parameters
    ----------
    Tp : float, optional
        Peak period the design assumes [s].
    exact : bool, optional
        The exact load point and dynamics in the loop (default), as in
        :func:`report_design`.
    tolerance : float, optional
        Load-point deviation weighted as one [m].
    dynamics : bool, optional
        The dynamics correction on its own (default: as ``exact``).

    Returns
    -------
    dict
        ``controller.parameters`` of the ``compensator`` recipe.
    """
    return {"wave_model": "jonswap", "jonswap_order": 4, "Hs": SEA["Hs"], "Tp": float(Tp),
            "gamma": SEA["gamma"], "tolerance": float(tolerance), "drift": 1e5,
            "bias_drift": [1e5, 1e4], "noise_factor": 1.0, "exact_output": bool(exact),
            "exact_dynamics": bool(exact if dynamics is None else dynamics)}


def robust_design(waves: str) -> dict:
    """Recipe parameters of the recommended robust design: the recipe's defaults.

    ``recipe = "compensator"`` with no parameters is the design tuned over
    :meth:`~crane_lti.uncertainty.Uncertainty.default` with one sample of loop delay
    (see :mod:`crane_lti.validation.recipes`); the headline's robust study uses it.

    Parameters
    ----------
    waves : {"report", "jonswap"}
        The waves (the recipe picks the wave model from them).

    Returns
    -------
    dict
        ``controller.parameters`` (empty: the defaults).
    """
    if waves not in ("report", "jonswap"):
        raise ValueError(f"waves must be 'report' or 'jonswap', got {waves!r}")
    return {}


def mpc_design() -> dict:
    """Recipe parameters of the saturation study's MPC (the ``mpc`` recipe).

    The report's-waves model of :func:`report_design` with the tolerance
    :data:`TOLERANCE_MPC` and the horizon :data:`MPC_HORIZON` (the MPC has no exact
    output or dynamics).

    Returns
    -------
    dict
        ``controller.parameters`` of the ``mpc`` recipe.
    """
    par = report_design(exact=False, tolerance=TOLERANCE_MPC)
    del par["exact_output"], par["exact_dynamics"]
    return {**par, "horizon": MPC_HORIZON}


def headline_scenario(params: CraneParams, *, waves: str, duration: float,
                      parameters: Mapping, design_params: CraneParams | None = None,
                      Ts: float = TS, delay: int = 0, lag: float = 0.0,
                      limit_M: float = LIMITS[0], Tp: float = SEA["Tp"],
                      recipe: str = "compensator", name: str = "headline",
                      design_delay: int | None = None) -> Scenario:
    """A case of the compensation scenario on the dependent-coordinate model.

    Parameters
    ----------
    params : CraneParams
        Parameters of the plant.
    waves : {"report", "jonswap"}
        The report's ``1e8 sin^2`` forces or the JONSWAP sea :data:`SEA` (peak ``Tp``).
    duration : float
        Length of the run [s]; metrics over its second half.
    parameters : mapping
        ``controller.parameters`` of the recipe (e.g. :func:`report_design`).
    design_params : CraneParams, optional
        Parameters of the design model (default the plant's: ``[design] params``).
    Ts : float, optional
        Sample period [s].
    delay : int, optional
        Computation delay of the loop [samples].
    lag : float, optional
        Time constant of a first-order lag on M and F [s] (0: none).
    limit_M : float, optional
        Torque limit |M| [N m] (|F| is limited to ``LIMITS[1]``).
    Tp : float, optional
        Peak period of the JONSWAP sea [s].
    recipe : str, optional
        Recipe of the controller.
    name : str, optional
        Name of the scenario.
    design_delay : int, optional
        Delay the design models [samples] (default ``delay``: the design knows it).

    Returns
    -------
    Scenario
    """
    if waves not in ("report", "jonswap"):
        raise ValueError(f"waves must be 'report' or 'jonswap', got {waves!r}")
    wave = (WaveSpec.report() if waves == "report"
            else WaveSpec.jonswap(Hs=SEA["Hs"], Tp=Tp, gamma=SEA["gamma"]))
    par = dict(parameters)
    design = DesignSpec(params=(params if design_params is None else design_params).as_dict(),
                        delay=None if design_delay is None else int(design_delay))
    actuators = Actuators(("M", "F"), limits=[float(limit_M), LIMITS[1]],
                          time_constants=[float(lag), float(lag)] if lag else None)
    d = float(duration)
    return Scenario(
        name=name, description="", model="dependent", params=params,
        operating_point=dict(POSE),
        controller=ControllerSpec(recipe=recipe, file=None, parameters=par, Ts=float(Ts),
                                  delay=int(delay)),
        waves=wave, sensors=compensation_sensors(), actuators=ActuatorSpec(actuators),
        duration=d, window=(d / 2, d), runs=1, seed=0, executor=ExecutorSpec(), design=design)


@dataclass(frozen=True, eq=False)
class Design:
    """A designed controller, its compensator and the document the runs rebuild it from.

    Attributes
    ----------
    controller : DiscreteController
        The designed controller.
    compensator : Compensator
        The compensator behind it (for :func:`~crane_lti.controllers.predicted_rms`).
    linear : LinearController
        Its linear part (the MPC: its unconstrained first move), for the linear loops.
    doc : dict
        The controller as a document (:func:`~crane_lti.controllers.controller_to_dict`).
    lin : LinearModel
        The design linearization.
    """

    controller: object
    compensator: Compensator
    linear: LinearController
    doc: dict
    lin: object


def _compensator_parameters(scenario: Scenario) -> dict:
    """The recipe's parameters less the MPC's own (the compensator behind the MPC)."""
    return {k: v for k, v in scenario.controller.parameters.items()
            if k not in ("horizon", "on_failure")}


def headline_design(scenario: Scenario) -> Design:
    """The controller of a case, designed by its recipe, with its compensator.

    Parameters
    ----------
    scenario : Scenario
        The case (recipe ``compensator`` or ``mpc``).

    Returns
    -------
    Design
    """
    ctrl, lin = design_controller(scenario)
    comp = compensator_for(design_context(scenario, lin), _compensator_parameters(scenario),
                           scenario.controller.recipe)
    if scenario.controller.recipe == "mpc":
        # the MPC's unconstrained first move with the compensator's estimator (the MPC's
        # states in mpc_state_order: back to the compensator's)
        F = np.zeros_like(comp.F)
        F[:, mpc_state_order(comp)] = ctrl.unconstrained_gain()
        linear = linear_controller(replace(comp, F=F), {"name": "mpc_unconstrained"})
    else:
        linear = comp.controller
    return Design(ctrl, comp, linear, controller_to_dict(ctrl, plant=lin), lin)


def clipped_design(scenario: Scenario) -> Design:
    """The linear ``C_P x`` compensator of the same weights (clipped by the actuators).

    Parameters
    ----------
    scenario : Scenario
        The case (its recipe's parameters less the MPC's own are the compensator's).

    Returns
    -------
    Design
    """
    par = _compensator_parameters(scenario)
    lin = design_linearization(scenario)
    ctx = design_context(scenario, lin)
    comp = compensator_for(ctx, par, "mpc")  # the MPC's compensator, linear C_P x
    ctrl = comp.controller
    return Design(ctrl, comp, comp.controller, controller_to_dict(ctrl, plant=lin), lin)


def max_abs_z(design: Design, scenario: Scenario, delay: int = 0, lag: float = 0.0) -> float:
    """Largest ``|z|`` of the linearized sampled loop of a design on a case's plant.

    Parameters
    ----------
    design : Design
        The controller (its linear part).
    scenario : Scenario
        The case: its plant's linearization at the trim.
    delay : int, optional
        Computation delay [samples].
    lag : float, optional
        Actuator lag [s] (0: none).

    Returns
    -------
    float
    """
    lin_true = operating_point(scenario).lin
    loop = feedback_loop(lin_true, design.linear, delay=delay, lag=lag or None)
    return float(np.abs(np.linalg.eigvals(np.asarray(loop.closed_loop(balanced=False).A))).max())


# ----------------------------------------------------------------------------- cases
@dataclass(frozen=True, eq=False)
class Case:
    """One closed-loop case of the headline.

    Attributes
    ----------
    scenario : Scenario
        What runs.
    design : Design
        The controller it runs.
    seed : int
        Seed of the run.
    group : str
        ``headline``, ``exact_model``, ``robustness``, ``mpc`` or ``clipped``.
    series : bool
        The run returns its time series.
    P_ref : numpy.ndarray or None
        Reference of the metrics (default the run's trimmed load point; the payload
        cases are judged against the nominal one).
    """

    scenario: Scenario
    design: Design
    seed: int
    group: str
    series: bool = True
    P_ref: np.ndarray | None = None

    @property
    def delay(self) -> int:
        """Computation delay of the loop [samples]."""
        return self.scenario.controller.delay

    @property
    def lag(self) -> float:
        """Actuator lag [s] (the same on M and F; 0: none)."""
        return float(np.max(self.scenario.actuators.actuators.time_constants))

    @property
    def spec(self) -> RunSpec:
        """The run (the design as a document; the series if ``series``)."""
        return RunSpec(self.scenario, controller=self.design.doc,
                       series_seed=self.seed if self.series else None)

    def max_abs_z(self) -> float:
        """Largest ``|z|`` of the case's linearized loop (its lag, payload or delay)."""
        return max_abs_z(self.design, self.scenario, self.delay, self.lag)


def headline_cases(params: CraneParams, *, duration: float, seed: int, jonswap_seed: int,
                   mpc_limits: Sequence[float]) -> dict[str, Case]:
    """Every closed-loop case of the headline, designed (in this process).

    Parameters
    ----------
    params : CraneParams
        Parameters of the plant the designs are made for.
    duration : float
        Length of every run [s]; metrics over its second half.
    seed : int
        Seed of the report's-waves and saturation runs.
    jonswap_seed : int
        Seed of the JONSWAP runs (the sea realization).
    mpc_limits : sequence of float
        Torque limits [N m] of the saturation study.

    Returns
    -------
    dict
        :class:`Case` by name, in run order: ``seed_compensation``,
        ``seed_compensation_linear``, ``jonswap_compensation`` (``headline``), the
        ``exact_model`` variants, the ``robustness`` cases, ``mpc <limit>`` and
        ``clipped <limit>``.
    """
    sc = partial(headline_scenario, params=params, duration=duration)
    cases = _headline(sc, seed, jonswap_seed)
    cases.update(_robustness(sc, params, cases))
    cases.update(_saturation(sc, seed, mpc_limits))
    return cases


def _headline(sc: Callable[..., Scenario], seed: int, js_seed: int) -> dict[str, Case]:
    """The report's waves (exact, linear), JONSWAP, and what each exact part gains."""
    s_exact = sc(waves="report", parameters=report_design(exact=True))
    # the JONSWAP headline: the recommended design, one sample of loop delay (10 Hz I/O)
    s_js = sc(waves="jonswap", parameters=robust_design("jonswap"), delay=JONSWAP_DELAY)

    def variant(waves: str, parameters: dict) -> Design:
        delay = JONSWAP_DELAY if waves == "jonswap" else 0
        return headline_design(sc(waves=waves, parameters=parameters, delay=delay))

    return {  # designed in this order
        "seed_compensation": Case(s_exact, headline_design(s_exact), seed, "headline"),
        "seed_compensation_linear": Case(s_exact, variant("report", report_design(exact=False)),
                                         seed, "headline"),
        "jonswap_compensation": Case(s_js, headline_design(s_js), js_seed, "headline"),
        "seed_compensation_output_only": Case(
            s_exact, variant("report", report_design(dynamics=False)), seed, "exact_model",
            series=False),
        "jonswap_compensation_output_only": Case(
            s_js, variant("jonswap", {"exact_dynamics": False}), js_seed, "exact_model",
            series=False),
        "jonswap_compensation_linear": Case(
            s_js, variant("jonswap", {"exact_output": False, "exact_dynamics": False}),
            js_seed, "exact_model", series=False),
    }


def _robustness(sc: Callable[..., Scenario], params: CraneParams,
                nominal: Mapping[str, Case]) -> dict[str, Case]:
    """The same controllers on perturbed plants and seas, and redesigns."""
    exact, js = nominal["seed_compensation"], nominal["jonswap_compensation"]
    seed, js_seed = exact.seed, js.seed
    P_nominal = operating_point(exact.scenario).P_ref
    cases = {"lag 0.1 s": Case(sc(waves="report", parameters=report_design(), lag=0.1),
                               exact.design, seed, "robustness")}
    for f, txt in ((0.8, "-20 %"), (1.2, "+20 %")):
        s_pay = sc(params=params.replace(mL=params.mL * f), waves="report",
                   parameters=report_design(), design_params=params)
        cases[f"payload {txt}"] = Case(s_pay, exact.design, seed, "robustness",
                                       P_ref=P_nominal)
    s_del = sc(waves="report", parameters=report_design(), delay=1)
    cases["delay 1 sample"] = Case(s_del, exact.design, seed, "robustness")
    cases["delay 1 sample (redesigned)"] = Case(s_del, headline_design(s_del), seed,
                                                "robustness")
    for Tp in (8.0, 12.0):
        cases[f"sea Tp {Tp:g} s"] = Case(
            sc(waves="jonswap", parameters=robust_design("jonswap"), Tp=Tp,
               delay=JONSWAP_DELAY), js.design, js_seed, "robustness")
    # the earlier JONSWAP design is not robust to an unmodelled delay: redesigned with it
    s_js_del = sc(waves="jonswap", parameters=jonswap_design(), delay=1)
    cases["sea, delay 1 sample (redesigned)"] = Case(s_js_del, headline_design(s_js_del),
                                                     js_seed, "robustness")
    for Ts in (0.05, 0.2):
        s_ts = sc(waves="report", parameters=report_design(), Ts=Ts)
        cases[f"Ts {Ts:g} s (redesigned)"] = Case(s_ts, headline_design(s_ts), seed,
                                                  "robustness")
    return cases


def _saturation(sc: Callable[..., Scenario], seed: int, limits: Sequence[float]) -> dict[str, Case]:
    """MPC and the clipped linear design of the same weights at each torque limit."""
    cases = {}
    for lim in limits:
        s_mpc = sc(waves="report", parameters=mpc_design(), recipe="mpc", limit_M=lim)
        cases[f"mpc {lim:g}"] = Case(s_mpc, headline_design(s_mpc), seed, "mpc", series=False)
        cases[f"clipped {lim:g}"] = Case(s_mpc, clipped_design(s_mpc), seed, "clipped",
                                         series=False)
    return cases
