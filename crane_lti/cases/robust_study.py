"""The robust compensation study of ``crane-lti reproduce``: ``control.robust`` and
``control.robust_report_waves``.

Each design is validated on plants it does not know: every run of a Monte Carlo draws
its plant (CraneParams fields), actuator lag and, for the JONSWAP design, its sea state
from :meth:`~crane_lti.uncertainty.Uncertainty.default` (the report's waves keep their
forces: the set without the sea keys), on the dependent-coordinate model with one sample
of loop delay (``controller.delay = 1``, a real 10 Hz loop: modelled by the design too),
600 s at 10 Hz with noisy sensors. The design knows the nominal plant and the run's sea
state. Beside the runs, :func:`~crane_lti.controllers.robustness_report` gives the
linearized loop over the same set (vertices, interior points, a local search): the worst
spectral radius, the MIMO disk margin at the plant input and the delay margins.

Every run is :func:`crane_lti.validation.runner.run_closed_loop` of an uncertain
scenario; the attenuation is against the open loop (or the rigid crane where the open
loop is unstable), of ``rms_closed`` (offset to the design's target included).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from crane_lti.cases.compensation_cases import POSE, headline_scenario
from crane_lti.controllers.robustness import robustness_report
from crane_lti.params import CraneParams
from crane_lti.uncertainty import SEA_KEYS, Uncertainty
from crane_lti.validation.montecarlo import MonteCarloResult
from crane_lti.validation.runner import design_controller, wave_mean
from crane_lti.validation.specs import Scenario

__all__ = ["ROBUST_KEYS", "robust_scenario", "robust_summary"]

#: The keys of ``control.robust`` and ``control.robust_report_waves``.
ROBUST_KEYS: tuple[str, ...] = (
    "runs", "seed", "stable_runs", "attenuation_db_mean", "attenuation_db_min",
    "attenuation_db_p10", "rms_closed_max", "disk_alpha_min", "delay_margin_samples_min",
    "extra_delay_samples_min", "worst_rho", "uncertainty")


def robust_scenario(waves: str, parameters: Mapping, *, duration: float,
                    params: CraneParams | None = None, delay: int = 1) -> Scenario:
    """The uncertain scenario of a design: the default set, one sample of loop delay.

    Parameters
    ----------
    waves : {"report", "jonswap"}
        The report's forces (the set without the sea) or a JONSWAP sea (the whole set).
    parameters : mapping
        ``controller.parameters`` of the ``compensator`` recipe.
    duration : float
        Length of a run [s]; metrics over its second half.
    params : CraneParams, optional
        The nominal plant (default :class:`CraneParams`), what the design knows.
    delay : int, optional
        ``controller.delay``: the plant's loop delay and the design's (default 1).

    Returns
    -------
    Scenario
    """
    params = CraneParams() if params is None else params
    unc = Uncertainty.default()
    if waves == "report":
        unc = unc.drop(*SEA_KEYS)
    sc = headline_scenario(params, waves=waves, duration=duration, parameters=parameters,
                           delay=delay, name=f"robust_{waves}")
    return replace(sc, uncertainty=unc)


def _attenuations(mc: MonteCarloResult) -> tuple[np.ndarray, list[dict]]:
    rows = [{"run": int(r["run"]), "seed": int(r["seed"]),
             "attenuation_db": r.get("attenuation_db"), "rms_closed": r.get("rms_closed"),
             "stable": bool(r.get("stable", False)), "reference": r.get("reference"),
             "draw": r.get("draw")} for r in mc.runs]
    att = np.array([r["attenuation_db"] for r in rows if r["attenuation_db"] is not None],
                   dtype=float)
    return att, rows


def robust_summary(scenario: Scenario, mc: MonteCarloResult, *, n_interior: int = 16,
                   seed: int = 0) -> dict:
    """``control.robust``: the Monte Carlo's statistics and the loop's robustness.

    Parameters
    ----------
    scenario : Scenario
        The uncertain scenario (:func:`robust_scenario`).
    mc : MonteCarloResult
        Its runs (:func:`~crane_lti.validation.run_monte_carlo` of
        :func:`~crane_lti.validation.runner.run_closed_loop`).
    n_interior : int, optional
        Interior points of the robustness report.
    seed : int, optional
        Seed of those points.

    Returns
    -------
    dict
        :data:`ROBUST_KEYS`, ``failed`` (runs that did not finish), ``table`` (per run)
        and ``report`` (:meth:`~crane_lti.controllers.RobustnessReport.as_dict`).
    """
    att, rows = _attenuations(mc)
    rc = [r["rms_closed"] for r in rows if r["rms_closed"] is not None]
    ctrl, _ = design_controller(scenario)  # at the scenario's own (nominal) sea
    unc = scenario.uncertainty.drop(*SEA_KEYS)
    rep = robustness_report(ctrl, unc, th2=POSE["th2"], s=POSE["s"],
                            wave_force=wave_mean(scenario), delay=scenario.loop_delay,
                            n_interior=n_interior, seed=seed)
    ok = att.size > 0
    return {
        "runs": mc.n_completed, "requested": mc.n_requested, "seed": int(mc.seed),
        "failed": [f.to_dict() for f in mc.failures],
        "stable_runs": int(sum(r["stable"] for r in rows)),
        "attenuation_db_mean": float(att.mean()) if ok else None,
        "attenuation_db_min": float(att.min()) if ok else None,
        "attenuation_db_p10": float(np.percentile(att, 10)) if ok else None,
        "rms_closed_max": float(max(rc)) if rc else None,
        "disk_alpha_min": rep.disk_alpha_min,
        "delay_margin_samples_min": rep.delay_margin_samples_min,
        "extra_delay_samples_min": rep.extra_delay_samples_min,
        "worst_rho": rep.worst_rho,
        "uncertainty": scenario.uncertainty.as_dict(),
        "flags": [f.as_dict() for f in rep.flags],
        "table": rows,
    }
