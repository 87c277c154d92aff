"""The workspace map with a design: per pose the recipe's nominal attenuation and margins.

:func:`workspace_map` is :func:`~crane_lti.analysis.workspace.workspace_analysis` (trims,
headroom, open-loop stability, structure) over a grid of poses, plus, at every feasible
pose, the scenario's recipe designed at that pose (:func:`design_context` with the
pose's trim and linearization, :func:`build_controller`) and its nominal linear loop
(:func:`~crane_lti.controllers.loops.feedback_loop`, the scenario's loop delay, no lag,
the design's own parameters):

* ``rho``: the spectral radius of the closed loop (stable when < 1);
* ``disk_alpha``: the MIMO disk margin at the plant input, and ``delay_margin_s`` the
  smallest loop-at-a-time delay margin [s], on a grid of ``n_omega`` frequencies
  (``FeedbackLoop.margins``; the grid minimum, an upper bound of the exact margin);
* ``attenuation_db``: the nominal attenuation, *linear and in the frequency domain*
  (not the H2 prediction of ``predicted_rms``, which has no reference, nor a
  simulation): ``10 log10 (int S_F |H_rigid|^2 / int S_F |H_closed|^2)`` summed over
  the load point ``xP, yP`` and the two hull forces, taken independent with the force
  spectrum ``S_F = (kw^2 + dw^2 w^2) S(w)`` of the design's JONSWAP sea (the model the
  design's shaping filter fits) on 600 frequencies in ``[0.2, 5] w_p``; ``H_closed``
  the closed loop's response of the load point, ``H_rigid`` that of the rigid crane
  riding the closed loop's boat motion (``d(xP, yP)/d(y1, th1)`` times its ``y1``,
  ``th1``): the runner's reference, valid where the open loop is unstable. For regular
  or the report's waves the ratio is taken at the wave frequency alone.

A pose where the trim exceeds a limit, the design fails or the controller has no linear
form (an MPC) keeps its analysis and gets NaN design numbers and the reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.integrate

from crane_lti.analysis.workspace import WorkspaceAnalysis, workspace_analysis
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.robustness import linear_form, spectral_radius
from crane_lti.errors import ConvergenceError, ScenarioError
from crane_lti.models.waves import jonswap_spectrum
from crane_lti.validation.recipes import build_controller
from crane_lti.validation.runner import (
    check_trim_limits,
    design_context,
    design_scenario,
    operating_point,
    wave_mean,
)
from crane_lti.validation.scenario_file import load_scenario, parse_scenario
from crane_lti.validation.specs import Scenario

__all__ = ["WORKSPACE_SCENARIO", "WorkspaceMap", "nominal_attenuation_db", "workspace_map"]

#: The default design of the map: the recommended compensator on the reduced crane at
#: 10 Hz with one sample of delay, JONSWAP Hs 2 m, Tp 10 s (the compensation scenario's).
WORKSPACE_SCENARIO: dict = {
    "name": "workspace", "plant": {"model": "reduced"},
    "operating_point": {"th2": 0.3, "s": 22.0},
    "controller": {"recipe": "compensator", "Ts": 0.1, "delay": 1},
    "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0, "gamma": 3.3},
}
_DESIGN_FIELDS = ("attenuation_db", "rho", "disk_alpha", "delay_margin_s")
_UNITS = {"attenuation_db": "dB", "rho": "1", "disk_alpha": "1", "delay_margin_s": "s",
          "seconds": "s"}


@dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """The workspace map: the analysis and, per pose, the design's numbers.

    Attributes
    ----------
    analysis : WorkspaceAnalysis
        Trims, headroom, stability, structure.
    recipe : dict
        ``{"recipe", "parameters", "Ts", "delay", "waves"}`` of the design.
    attenuation_db, rho, disk_alpha, delay_margin_s : numpy.ndarray
        (n_mL, n_th2, n_s): module docstring (NaN where not designed).
    reason : numpy.ndarray of object
        ``""`` where designed, else why not.
    seconds : float
        Wall time of the map [s].
    """

    analysis: WorkspaceAnalysis
    recipe: dict
    attenuation_db: np.ndarray
    rho: np.ndarray
    disk_alpha: np.ndarray
    delay_margin_s: np.ndarray
    reason: np.ndarray
    seconds: float

    @property
    def designed(self) -> np.ndarray:
        """Poses with a design (bool array)."""
        return np.asarray(self.reason == "", dtype=bool)

    def pose(self, k: int, i: int, j: int) -> dict:
        """One pose as a JSON-able dict: the analysis' fields, the design's, the reason.

        Parameters
        ----------
        k : int
            Index along ``mL``.
        i : int
            Index along ``th2``.
        j : int
            Index along ``s``.

        Returns
        -------
        dict
            :meth:`WorkspaceAnalysis.pose` with ``attenuation_db``, ``rho``,
            ``disk_alpha``, ``delay_margin_s`` and ``design_reason``.
        """
        out = self.analysis.pose(k, i, j)
        for name in _DESIGN_FIELDS:
            v = float(getattr(self, name)[k, i, j])
            out[name] = v if math.isfinite(v) else None
        out["design_reason"] = str(self.reason[k, i, j])
        return out

    def as_dict(self) -> dict:
        """JSON-able: the analysis, the recipe, units and one record per pose."""
        a = self.analysis.as_dict()
        a["units"] = {**a["units"], **_UNITS}
        a["poses"] = [self.pose(k, i, j) for k, i, j, *_ in self.analysis.poses()]
        return {**a, "recipe": self.recipe, "n_designed": int(self.designed.sum()),
                "seconds": self.seconds}

    def table(self) -> str:
        """One row per pose: trim F, feasibility, open-loop max Re, design dB, margins."""
        rows = [f"{'mL [kg]':>9} {'th2 [rad]':>9} {'s [m]':>7} {'F [N]':>10} {'feas':>4} "
                f"{'max Re':>8} {'dB':>7} {'rho':>7} {'disk':>6} {'dm [s]':>7}"]
        for k, i, j, m, a, b in self.analysis.poses():
            p = self.pose(k, i, j)
            nums = " ".join(format(np.nan if p[n] is None else p[n], f)
                            for n, f in (("F", "10.3e"), ("max_real", "+8.4f")))
            des = " ".join(format(np.nan if p[n] is None else p[n], f)
                           for n, f in (("attenuation_db", "7.2f"), ("rho", "7.4f"),
                                        ("disk_alpha", "6.3f"), ("delay_margin_s", "7.3f")))
            feas = "yes" if p["feasible"] else "no"
            rows.append(f"{m:9.4g} {a:9.3f} {b:7.2f} {nums.split()[0]:>10} {feas:>4} "
                        f"{nums.split()[1]:>8} {des}"
                        + (f"  ({p['design_reason']})" if p["design_reason"] else ""))
        return "\n".join(rows)

    def __repr__(self) -> str:
        a = self.analysis
        return (f"WorkspaceMap({a.mL.size} x {a.th2.size} x {a.s.size} poses, "
                f"{int(a.feasible.sum())} feasible, {int(a.unstable.sum())} open-loop "
                f"unstable, {int(self.designed.sum())} designed, {self.seconds:.1f} s)")


def _force_spectrum(params, waves) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [rad/s] and the hull force spectrum of the design's sea (or its one
    frequency, weight 1, for regular and report waves)."""
    p = waves.parameters
    if waves.kind == "jonswap":
        wp = 2.0 * math.pi / p["Tp"]
        w = np.linspace(0.2 * wp, 5.0 * wp, 600)
        S = (params.kw**2 + (params.dw * w) ** 2) * jonswap_spectrum(w, p["Hs"], p["Tp"],
                                                                      p.get("gamma", 3.3))
        return w, S
    w0 = 2.0 * p["frequency"] if waves.kind == "report" else p["omega"]
    return np.array([w0]), np.array([1.0])


def _attenuation_db(loop, lin, w: np.ndarray, S: np.ndarray) -> float:
    """Rigid-crane over closed-loop RMS of the load point [dB] (module docstring)."""
    H = loop.wave_response(w).closed.H  # (xP, yP, y1, th1) x (Fw1, Fw2) x w
    J = lin.output_matrix(["xP", "yP"])[:, [lin.states.index("y1"), lin.states.index("th1")]]
    H_rigid = np.einsum("ab,bjw->ajw", J, H[2:4])
    power = [np.sum(np.abs(X) ** 2, axis=(0, 1)) * S for X in (H_rigid, H[:2])]
    if w.size == 1:
        ref, closed = power[0][0], power[1][0]
    else:
        ref, closed = (scipy.integrate.trapezoid(p, w) for p in power)
    return float(10.0 * np.log10(ref / closed))


def nominal_attenuation_db(scenario: Scenario, controller) -> tuple[float, float]:
    """A controller's nominal attenuation at the scenario's pose (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The pose, the design's parameters and sea, the loop delay.
    controller : DiscreteController
        Anything with a linear form (:func:`~crane_lti.controllers.linear_form`), e.g. a
        :class:`~crane_lti.controllers.ScheduledController` frozen at its reference.

    Returns
    -------
    attenuation_db : float
        Rigid-crane over closed-loop RMS of the load point [dB].
    rho : float
        Spectral radius of the nominal loop.
    """
    op = operating_point(design_scenario(scenario), scenario.design.crane_params())
    loop = feedback_loop(op.lin, linear_form(controller), delay=scenario.loop_delay,
                         performance=("xP", "yP", "y1", "th1"))
    w, S = _force_spectrum(scenario.design.crane_params(), design_scenario(scenario).waves)
    return _attenuation_db(loop, op.lin, w, S), spectral_radius(loop)


def _design_pose(sc: Scenario, params, n_omega: int) -> dict:
    """Design the recipe at the scenario's pose and evaluate its nominal loop."""
    op = operating_point(design_scenario(sc), params)
    try:
        check_trim_limits(sc, op)
        ctx = design_context(sc, op.lin)
        ctrl = build_controller(sc.controller.recipe, ctx, sc.controller.parameters)
        lf = linear_form(ctrl)
    except TypeError as exc:
        return {"reason": f"no linear loop: {exc}"}
    except ScenarioError as exc:  # the trim exceeds a limit, or a bad recipe parameter
        return {"reason": str(exc)}
    except (ConvergenceError, ValueError, np.linalg.LinAlgError) as exc:
        return {"reason": f"design failed: {type(exc).__name__}: {exc}"}
    loop = feedback_loop(op.lin, lf, delay=sc.loop_delay,
                         performance=("xP", "yP", "y1", "th1"))
    rho = spectral_radius(loop)
    if not rho < 1.0:
        return {"rho": rho, "reason": f"the nominal loop is unstable (rho = {rho:.4f})"}
    top = math.log10(0.999 * math.pi / loop.dt)
    m = loop.margins(np.logspace(-3, top, n_omega))
    w, S = _force_spectrum(params, design_scenario(sc).waves)
    return {"rho": rho, "disk_alpha": float(m.disk_margin),
            "delay_margin_s": float(np.min(m.delay_margin)),
            "attenuation_db": _attenuation_db(loop, op.lin, w, S), "reason": ""}


def _scenario(scenario) -> Scenario:
    if scenario is None:
        return parse_scenario(WORKSPACE_SCENARIO)
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | Path):
        return load_scenario(scenario)
    if isinstance(scenario, Mapping):
        return parse_scenario(scenario)
    raise TypeError("scenario must be a Scenario, a TOML file, a scenario dict or None, got "
                    f"{type(scenario).__name__}")


def workspace_map(th2: Sequence[float], s: Sequence[float], *, scenario=None,
                  mL: Sequence[float] | None = None, design: bool = True,
                  n_omega: int = 400) -> WorkspaceMap:
    """The workspace map: analysis over a grid of poses and the recipe's design at each.

    Parameters
    ----------
    th2 : sequence of float
        Luffing angles [rad], strictly increasing.
    s : sequence of float
        Rod extensions [m], > 0, strictly increasing.
    scenario : Scenario, str, pathlib.Path or dict, optional
        The design: recipe, parameters, Ts, delay, sensors, actuator limits, sea and
        ``[design] params`` (default :data:`WORKSPACE_SCENARIO`); its operating point is
        replaced by each pose. The plant model must be ``reduced`` or ``dependent``
        (the design model is the reduced crane with the rod free).
    mL : sequence of float, optional
        Payload masses [kg] (default the design parameters').
    design : bool, optional
        Design at each feasible pose (default True); False: the analysis alone.
    n_omega : int, optional
        Frequencies of the margins' grid, 50 to 10000 (default 400).

    Returns
    -------
    WorkspaceMap

    Raises
    ------
    ValueError
        Bad axes, a locked-rod scenario, a bad ``n_omega``.
    """
    tic = time.perf_counter()
    sc = _scenario(scenario)
    if sc.model == "reduced_locked":
        raise ValueError("scenario: the workspace map moves s; give plant model 'reduced' "
                         "or 'dependent', not 'reduced_locked'")
    if isinstance(n_omega, bool) or not isinstance(n_omega, int) or not 50 <= n_omega <= 10000:
        raise ValueError(f"n_omega must be an integer in [50, 10000], got {n_omega!r}")
    base = sc.design.crane_params()
    act = sc.actuators.actuators
    limits = {n: float(v) for n, v in zip(act.names, act.limits, strict=True)}
    analysis = workspace_analysis(th2, s, limits=limits, mL=mL, params=base,
                                  measured=tuple(sc.sensors.names),
                                  wave_force=wave_mean(design_scenario(sc)))
    shape = analysis.M.shape
    out = {name: np.full(shape, np.nan) for name in _DESIGN_FIELDS}
    reason = np.full(shape, "not designed (design=False)" if not design else "", dtype=object)
    for k, i, j, m, a, b in analysis.poses():
        if not design:
            continue
        if analysis.reason[k, i, j]:
            reason[k, i, j] = analysis.reason[k, i, j]
            continue
        pose_sc = replace(sc, operating_point={"th2": a, "s": b})
        cell = _design_pose(pose_sc, base.replace(mL=m), n_omega)
        reason[k, i, j] = cell.pop("reason")
        for name, v in cell.items():
            out[name][k, i, j] = v
    recipe = {"recipe": sc.controller.recipe, "parameters": dict(sc.controller.parameters),
              "Ts": sc.controller.Ts, "delay": sc.loop_delay,
              "waves": {"kind": sc.waves.kind, **sc.waves.parameters}}
    return WorkspaceMap(analysis=analysis, recipe=recipe, reason=reason,
                        seconds=time.perf_counter() - tic, **out)
