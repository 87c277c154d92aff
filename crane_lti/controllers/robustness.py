"""Robustness of a given controller over an uncertainty set of the crane.

:func:`robustness_report` takes a discrete controller (a
:class:`~crane_lti.controllers.protocol.LinearController`, a
:class:`~crane_lti.controllers.compensator.Compensator` or an
:class:`~crane_lti.controllers.exact.ExactOutputController`, of which the linear form is
analysed: :func:`linear_form`) and an :class:`~crane_lti.uncertainty.Uncertainty`, and
evaluates the linearized sampled loop at

* the nominal point (the design's parameters, no lag, the given delay),
* every vertex of the set (CraneParams ranges, lag and delay at their ends),
* ``n_interior`` seeded interior points,
* with ``search=True``, the worst point of a bounded local search of the spectral radius
  ``max |z|`` over the box (Powell's method, at most :data:`SEARCH_EVALUATIONS` loops),
  started from the worst vertex, the delay fixed at that vertex's.

At each point the plant is the crane trimmed with free ``M``, ``F`` and linearized
(:func:`~crane_lti.controllers.robust.trimmed_linearization`), the loop
:func:`~crane_lti.controllers.loops.feedback_loop`, its spectral radius that of
``closed_loop().A``. Margins (``FeedbackLoop.margins()``: MIMO and loop-at-a-time disk
margins and delay margins at the plant input; loop-at-a-time disk margins at the
output, ``FeedbackLoop.loop_at_a_time_output``) are computed at the nominal point, the
worst vertex and the searched worst point (one ``margins()`` of the compensation loop
takes about 3 s). At every vertex the delay margin is also swept directly
(:func:`extra_delay_samples`).

Extra delays (:func:`loop_with_extra_delay`) are sample delays at the actuator inputs
appended to the plant side; the controller and its memory of the applied command are
left as they are, as the margins break the loop. A point's own loop delay (0 to
``MAX_LOOP_DELAY`` samples) is ``feedback_loop``'s, on the controller's side.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import control
import numpy as np
import scipy.optimize

from crane_lti.checks import as_bool, as_float, as_int
from crane_lti.controllers.compensator import Compensator
from crane_lti.controllers.exact import ExactOutputController
from crane_lti.controllers.flags import (
    DEFAULT_THRESHOLDS,
    Flag,
    Thresholds,
    margin_flags,
    pole_flags,
)
from crane_lti.controllers.loops import FeedbackLoop, feedback_loop
from crane_lti.controllers.margins import LoopMargins
from crane_lti.controllers.protocol import MAX_LOOP_DELAY, LinearController, as_controller
from crane_lti.controllers.robust import trimmed_linearization
from crane_lti.controllers.scheduled import ScheduledController
from crane_lti.params import CraneParams
from crane_lti.uncertainty import UncertainPoint, Uncertainty

__all__ = ["EvaluatedPoint", "PointMargins", "RobustnessReport", "extra_delay_samples",
           "linear_form", "loop_with_extra_delay", "robustness_report",
           "spectral_radius"]

#: Loops the local search may evaluate.
SEARCH_EVALUATIONS: int = 60
#: What an evaluated point can be.
POINT_KINDS: tuple[str, ...] = ("nominal", "vertex", "interior", "search")


# ------------------------------------------------------------------ loops
def linear_form(controller) -> LinearController:
    """The linear discrete controller analysed for ``controller``.

    Parameters
    ----------
    controller : LinearController, Compensator, ExactOutputController or control.StateSpace
        A compensator gives its ``controller``; an exact-output controller its linear
        form (:meth:`ExactOutputController.linear_controller
        <crane_lti.controllers.exact.ExactOutputController.linear_controller>`: the exact
        load point linearizes to ``C_P x``, the dynamics correction vanishes to first
        order); a discrete named StateSpace maps measured deviations to commands.

    Returns
    -------
    LinearController

    Raises
    ------
    TypeError
        For anything else.
    """
    if isinstance(controller, LinearController):
        return controller
    if isinstance(controller, ExactOutputController):
        return controller.linear_controller()
    if isinstance(controller, Compensator):
        return controller.controller
    if isinstance(controller, ScheduledController):  # its weights frozen at the reference
        return controller.linear_controller()
    if isinstance(controller, control.StateSpace) and controller.dt not in (None, 0):
        return as_controller(controller)
    raise TypeError("controller must be a LinearController, a Compensator, an "
                    "ExactOutputController or a discrete named control.StateSpace, got "
                    f"{type(controller).__name__}")


def spectral_radius(loop: FeedbackLoop) -> float:
    """``max |z|`` of the closed loop's eigenvalues (``closed_loop().A``).

    Parameters
    ----------
    loop : FeedbackLoop
        A sampled loop.

    Returns
    -------
    float
        0 for a loop without states.
    """
    A = np.asarray(loop.closed_loop().A, dtype=float)
    return float(np.abs(np.linalg.eigvals(A)).max()) if A.size else 0.0


def loop_with_extra_delay(loop: FeedbackLoop, k: int) -> FeedbackLoop:
    """The loop with ``k`` more samples of pure delay at the actuator inputs.

    A shift register of ``k`` samples per command is appended to the plant side (states
    ``<command>_extra<j>_delayed``); the controller side is unchanged (its memory of the
    applied command reads the command as before). The loop is still broken at the
    commands' entry, now that of the delay registers.

    Parameters
    ----------
    loop : FeedbackLoop
        A sampled loop.
    k : int
        Extra samples (>= 0).

    Returns
    -------
    FeedbackLoop
        ``delay`` is ``loop.delay + k``.

    Raises
    ------
    ValueError
        For a continuous loop.
    """
    k = as_int(k, "k", low=0)
    if k == 0:
        return loop
    if not loop.dt:
        raise ValueError("extra sample delays need a sampled loop")
    P = loop.plant
    A, B, C, D = (np.asarray(getattr(P, m), dtype=float) for m in "ABCD")
    n, nd, nu = A.shape[0], len(loop.disturbances), len(loop.commands)
    N = n + k * nu
    Aa = np.zeros((N, N))
    Aa[:n, :n], Aa[:n, N - nu:] = A, B[:, nd:]  # the last register drives the plant
    for j in range(1, k):  # register j+1 holds register j of the previous sample
        Aa[n + j * nu:n + (j + 1) * nu, n + (j - 1) * nu:n + j * nu] = np.eye(nu)
    Ba = np.zeros((N, nd + nu))
    Ba[:n, :nd], Ba[n:n + nu, nd:] = B[:, :nd], np.eye(nu)
    Ca = np.hstack([C, np.zeros((C.shape[0], k * nu))])
    Ca[:, N - nu:] = D[:, nd:]
    Da = np.hstack([D[:, :nd], np.zeros((D.shape[0], nu))])
    states = list(P.state_labels) + [f"{c}_extra{j}_delayed" for j in range(1, k + 1)
                                     for c in loop.commands]
    plant = control.ss(Aa, Ba, Ca, Da, loop.dt, states=states, inputs=list(P.input_labels),
                       outputs=list(P.output_labels), name=P.name)
    return replace(loop, plant=plant, delay=loop.delay + k)


def extra_delay_samples(loop: FeedbackLoop, max_extra: int = MAX_LOOP_DELAY) -> int:
    """The largest ``k <= max_extra`` with the loop stable for every ``0..k`` extra samples.

    Parameters
    ----------
    loop : FeedbackLoop
        A sampled loop.
    max_extra : int, optional
        Most extra samples tried.

    Returns
    -------
    int
        -1 if the loop is unstable as it is; ``max_extra`` if it stays stable up to it
        (a lower bound then).
    """
    max_extra = as_int(max_extra, "max_extra", low=0)
    for k in range(max_extra + 1):
        if not spectral_radius(loop_with_extra_delay(loop, k)) < 1.0:
            return k - 1
    return max_extra


# ------------------------------------------------------------------ points
def _pct(u: float) -> str:
    return f"{100.0 * u:+.3g} %"


@dataclass(frozen=True)
class EvaluatedPoint:
    """One point of the set where the loop was evaluated.

    Attributes
    ----------
    kind : str
        ``"nominal"``, ``"vertex"``, ``"interior"`` or ``"search"``.
    index : int
        Its place among the points of its kind (vertices in the order of
        :meth:`Uncertainty.vertices <crane_lti.uncertainty.Uncertainty.vertices>`).
    relative : dict
        ``{CraneParams field: u}``, ``p = p_nominal (1 + u)``.
    lag : float or None
        Actuator time constant [s] (None or 0: none).
    delay : int
        Loop delay [samples].
    rho : float
        Spectral radius of the closed loop, ``max |z|``.
    extra_delay_samples : int or None
        Vertices: extra samples of delay the loop tolerates (:func:`extra_delay_samples`).
    point : UncertainPoint
        The point in absolute values.
    """

    kind: str
    index: int
    relative: dict
    lag: float | None
    delay: int
    rho: float
    extra_delay_samples: int | None = None
    point: UncertainPoint = field(default_factory=UncertainPoint)

    @property
    def stable(self) -> bool:
        """``rho < 1``."""
        return bool(self.rho < 1.0)

    @property
    def label(self) -> str:
        """E.g. ``"vertex 17 (k1 -10 %, d +30 %, lag 0.1 s, delay 1)"``."""
        if self.kind == "nominal":
            return "nominal"
        parts = [f"{k} {_pct(u)}" for k, u in self.relative.items()]
        if self.lag is not None:
            parts.append(f"lag {self.lag:.3g} s")
        parts.append(f"delay {self.delay}")
        index = "" if self.kind == "search" else f" {self.index}"
        return f"{self.kind}{index} ({', '.join(parts)})"

    def same_place(self, other: EvaluatedPoint) -> bool:
        """Whether another point is the same plant and loop (coordinates, lag, delay).

        Parameters
        ----------
        other : EvaluatedPoint
            The other point.

        Returns
        -------
        bool
        """
        return (self.relative == other.relative and self.lag == other.lag
                and self.delay == other.delay)

    def as_dict(self) -> dict:
        """JSON-ready (non-finite numbers as None).

        Returns
        -------
        dict
        """
        return _plain({"kind": self.kind, "index": self.index, "label": self.label,
                       "relative": self.relative, "lag": self.lag, "delay": self.delay,
                       "rho": self.rho, "stable": self.stable,
                       "extra_delay_samples": self.extra_delay_samples,
                       "point": self.point.as_dict()})


def _plain(value):
    """Plain JSON types; NaN and infinities as None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    return None if isinstance(value, float) and not np.isfinite(value) else value


@dataclass(frozen=True)
class _Setting:
    """What every point shares: the controller, nominal parameters, pose and delay."""

    controller: LinearController
    nominal: CraneParams
    th2: float
    s: float
    wave_force: float
    delay: int

    def loop(self, relative: dict, lag: float | None, delay: int) -> FeedbackLoop:
        base = self.nominal.as_dict()
        params = self.nominal.replace(**{k: base[k] * (1.0 + u) for k, u in relative.items()})
        lin = trimmed_linearization(params, th2=self.th2, s=self.s,
                                    wave_force=self.wave_force)
        return feedback_loop(lin, self.controller, delay=delay, lag=lag or None)

    def relative(self, point: UncertainPoint) -> dict:
        base = self.nominal.as_dict()
        return {k: float(v / base[k] - 1.0) for k, v in point.params.items()}

    def evaluate(self, kind: str, index: int, point: UncertainPoint, *,
                 sweep: bool = False) -> tuple[EvaluatedPoint, FeedbackLoop]:
        relative = self.relative(point)
        delay = self.delay if point.delay is None else int(point.delay)
        try:
            loop = self.loop(relative, point.lag, delay)
        except Exception as exc:
            exc.add_note(f"at the {kind} point {index} {relative}, lag {point.lag}, "
                         f"delay {delay}")
            raise
        rho = spectral_radius(loop)
        extra = extra_delay_samples(loop, MAX_LOOP_DELAY - delay) if sweep else None
        return EvaluatedPoint(kind, index, relative, point.lag, delay, rho, extra,
                              point), loop


# ------------------------------------------------------------------ the search
class _Budget(Exception):
    """The search has used its evaluations."""


def _search(setting: _Setting, uncertainty: Uncertainty, start: EvaluatedPoint,
            budget: int = SEARCH_EVALUATIONS) -> EvaluatedPoint:
    """The worst point of a bounded Powell search of ``max |z|`` from ``start``."""
    ranges = {**uncertainty.params,
              **{k: v for k, v in uncertainty.ranges.items() if k == "lag"}}
    names = [k for k, (lo, hi) in ranges.items() if hi > lo]
    lo, hi = (np.array([ranges[k][i] for k in names]) for i in (0, 1))
    here = {**start.relative, "lag": start.lag}
    seen: list[EvaluatedPoint] = []

    def point(x) -> UncertainPoint:
        values = {**here, **dict(zip(names, lo + np.clip(x, 0.0, 1.0) * (hi - lo),
                                     strict=True))}
        base = setting.nominal.as_dict()
        return UncertainPoint(
            params={k: base[k] * (1.0 + values[k]) for k in uncertainty.params},
            lag=None if "lag" not in ranges else float(values["lag"]), delay=start.delay)

    def objective(x) -> float:
        if len(seen) >= budget:
            raise _Budget
        ev, _ = setting.evaluate("search", 0, point(x))
        seen.append(ev)
        return -ev.rho if np.isfinite(ev.rho) else -np.inf

    x0 = np.clip([(here[k] - a) / (b - a) for k, a, b in zip(names, lo, hi, strict=True)],
                 0.0, 1.0)
    if names:
        try:
            scipy.optimize.minimize(objective, x0, method="Powell",
                                    bounds=[(0.0, 1.0)] * len(names),
                                    options={"maxfev": budget, "xtol": 1e-3, "ftol": 1e-9})
        except _Budget:
            pass
    return max(seen or [replace(start, kind="search", extra_delay_samples=None)],
               key=lambda e: e.rho if np.isfinite(e.rho) else np.inf)


# ------------------------------------------------------------------ margins
@dataclass(frozen=True, eq=False)
class PointMargins:
    """Stability margins of the loop at one point.

    Attributes
    ----------
    point : EvaluatedPoint
        Where.
    disk_alpha : float
        MIMO balanced disk margin at the plant input (``M``, ``F`` together).
    loop_alpha_input : dict
        ``{command: alpha}``: loop-at-a-time disk margins at the plant input.
    loop_alpha_output : dict
        ``{measured signal: alpha}``: loop-at-a-time disk margins at the plant output.
    delay_margin_s : float
        Smallest phase-based delay margin over the input channels [s].
    delay_margin_samples : float
        The same in samples.
    zeta_min : float
        Smallest closed-loop damping ratio.
    margins : LoopMargins
        The input-side margins in full.
    seconds : float
        Time taken by ``margins()`` [s].
    """

    point: EvaluatedPoint
    disk_alpha: float
    loop_alpha_input: dict
    loop_alpha_output: dict
    delay_margin_s: float
    delay_margin_samples: float
    zeta_min: float
    margins: LoopMargins
    seconds: float

    def as_dict(self) -> dict:
        """JSON-ready (non-finite numbers as None).

        Returns
        -------
        dict
        """
        return _plain({"point": self.point.label, "kind": self.point.kind,
                       "rho": self.point.rho, "disk_alpha": self.disk_alpha,
                       "loop_alpha_input": self.loop_alpha_input,
                       "loop_alpha_output": self.loop_alpha_output,
                       "delay_margin_s": self.delay_margin_s,
                       "delay_margin_samples": self.delay_margin_samples,
                       "zeta_min": self.zeta_min, "seconds": self.seconds})


def _point_margins(ev: EvaluatedPoint, loop: FeedbackLoop, omega) -> PointMargins:
    tic = time.perf_counter()
    m = loop.margins(omega)
    seconds = time.perf_counter() - tic
    w = loop.default_frequencies() if omega is None else np.asarray(omega, dtype=float)
    out = {y: float(control.disk_margins(loop.loop_at_a_time_output(y), w, skew=0.0)[0])
           for y in loop.measured}
    zeta = np.asarray(loop.eigen_analysis().zeta, dtype=float)
    return PointMargins(
        point=ev, disk_alpha=float(m.disk_margin),
        loop_alpha_input={c: float(a) for c, a in zip(m.channels, m.loop_disk_margin,
                                                      strict=True)},
        loop_alpha_output=out, delay_margin_s=float(np.min(m.delay_margin)),
        delay_margin_samples=float(np.min(m.delay_margin_samples)),
        zeta_min=float(np.nanmin(zeta, initial=np.inf)), margins=m,
        seconds=seconds)


# ------------------------------------------------------------------ the report
def _of_kind(points: Sequence[EvaluatedPoint], kind: str) -> tuple[EvaluatedPoint, ...]:
    return tuple(p for p in points if p.kind == kind)


def _fmt(v: float, spec: str = ".3f") -> str:
    if np.isnan(v):
        return "-"
    return format(v, spec) if np.isfinite(v) else ("inf" if v > 0 else "-inf")


@dataclass(frozen=True, eq=False)
class RobustnessReport:
    """The robustness of a controller over an uncertainty set.

    Margins of a point whose closed loop is unstable count as zero in the minima (the
    loop has no margin left); their own numbers are kept in :attr:`margins`.

    Attributes
    ----------
    points : tuple of EvaluatedPoint
        Every point evaluated: nominal, vertices, interior points, the search's worst.
    worst_rho : float
        Largest spectral radius ``max |z|`` over them.
    worst_point : EvaluatedPoint
        Where.
    rho_nominal : float
        At the nominal point.
    margins : tuple of PointMargins
        At the nominal point, the worst vertex and the searched worst point.
    disk_alpha_min : float
        Smallest MIMO disk margin at the plant input over :attr:`margins`.
    loop_disk_alpha_input_min, loop_disk_alpha_output_min : float
        Smallest loop-at-a-time disk margins at the plant input and output.
    delay_margin_s_min : float
        Smallest phase-based delay margin [s].
    delay_margin_samples_min : float
        The same in samples.
    extra_delay_samples_min : int or None
        Smallest number of extra samples of delay a vertex tolerates (direct sweep, up
        to ``5 - delay``; -1: a vertex unstable as it is; None: no vertices).
    flags : tuple of Flag
        Unstable points, thin margins, low damping at the worst point.
    uncertainty : Uncertainty
        The set.
    thresholds : Thresholds
        The thresholds of the flags.
    settings : dict
        ``th2``, ``s``, ``wave_force``, ``delay``, ``n_interior``, ``seed``, ``search``.
    timings : dict
        Seconds: ``points`` (nominal, vertices with sweeps, interior), ``search``,
        ``margins`` (the margin points, with the output side and damping),
        ``margins_call`` (one ``margins()``, the mean), ``total``.
    """

    points: tuple[EvaluatedPoint, ...]
    worst_rho: float
    worst_point: EvaluatedPoint
    rho_nominal: float
    margins: tuple[PointMargins, ...]
    disk_alpha_min: float
    loop_disk_alpha_input_min: float
    loop_disk_alpha_output_min: float
    delay_margin_s_min: float
    delay_margin_samples_min: float
    extra_delay_samples_min: int | None
    flags: tuple[Flag, ...]
    uncertainty: Uncertainty
    thresholds: Thresholds = DEFAULT_THRESHOLDS
    settings: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def table(self) -> str:
        """Markdown: one row per margin point, then the vertex sweep and the flags.

        Returns
        -------
        str
        """
        head = ("| point | max abs(z) | disk alpha (MIMO) | loop alpha in | loop alpha out "
                "| delay margin [s] | [samples] |\n|---|---|---|---|---|---|---|")
        rows = [head]
        for pm in self.margins:
            ins = ", ".join(f"{c} {_fmt(a)}" for c, a in pm.loop_alpha_input.items())
            outs = ", ".join(f"{c} {_fmt(a)}" for c, a in pm.loop_alpha_output.items())
            note = "" if pm.point.stable else " (unstable)"
            rows.append(f"| {pm.point.label}{note} | {_fmt(pm.point.rho, '.6f')} | "
                        f"{_fmt(pm.disk_alpha)} | {ins} | {outs} | "
                        f"{_fmt(pm.delay_margin_s, '.4g')} | "
                        f"{_fmt(pm.delay_margin_samples, '.3g')} |")
        counts = {k: len(_of_kind(self.points, k)) for k in POINT_KINDS}
        lines = ["\n".join(rows), "",
                 f"{len(self.points)} points ({', '.join(f'{n} {k}' for k, n in counts.items())}"
                 f"): worst max abs(z) = {self.worst_rho:.6f} at {self.worst_point.label}; "
                 f"nominal {self.rho_nominal:.6f}."]
        vertices = [p for p in _of_kind(self.points, "vertex") if p.extra_delay_samples is not None]
        if vertices:
            worst = min(vertices, key=lambda p: p.extra_delay_samples)
            lines.append(f"Vertex delay sweep: the fewest extra samples of delay a vertex "
                         f"tolerates: {self.extra_delay_samples_min} (at {worst.label}; "
                         f"-1: unstable as it is; at most {MAX_LOOP_DELAY} samples in all).")
        lines += ["", "Flags:"] + ([f"- {f.message}" for f in self.flags] or ["- none"])
        return "\n".join(lines)

    def as_dict(self) -> dict:
        """JSON-ready: the set, the points, the margins, the minima, the flags.

        Non-finite numbers (an infinite delay margin: no gain crossover) are None.

        Returns
        -------
        dict
        """
        return _plain({
            "uncertainty": self.uncertainty.as_dict(), "settings": self.settings,
            "worst_rho": self.worst_rho, "worst_point": self.worst_point.label,
            "rho_nominal": self.rho_nominal,
            "disk_alpha_min": self.disk_alpha_min,
            "loop_disk_alpha_input_min": self.loop_disk_alpha_input_min,
            "loop_disk_alpha_output_min": self.loop_disk_alpha_output_min,
            "delay_margin_s_min": self.delay_margin_s_min,
            "delay_margin_samples_min": self.delay_margin_samples_min,
            "extra_delay_samples_min": self.extra_delay_samples_min,
            "margins": [m.as_dict() for m in self.margins],
            "points": [p.as_dict() for p in self.points],
            "flags": [f.as_dict() for f in self.flags], "timings": self.timings})

    def __repr__(self) -> str:
        n_vertex = len(_of_kind(self.points, "vertex"))
        return (f"RobustnessReport({len(self.points)} points, {n_vertex} vertices: worst "
                f"max|z| = {self.worst_rho:.6g} at {self.worst_point.label}, nominal "
                f"{self.rho_nominal:.6g}, disk alpha min {_fmt(self.disk_alpha_min, '.4g')}, "
                f"extra delay min {self.extra_delay_samples_min}, {len(self.flags)} flags)")


# ------------------------------------------------------------------ flags
def _unstable_flags(points: Sequence[EvaluatedPoint]) -> list[Flag]:
    """One flag per kind of point with unstable ones: the worst, and how many."""
    flags = []
    for kind in POINT_KINDS:
        of = _of_kind(points, kind)
        bad = [p for p in of if not p.stable]
        if not bad:
            continue
        worst = max(bad, key=lambda p: p.rho if np.isfinite(p.rho) else np.inf)
        more = f"; {len(bad)} of {len(of)} {kind} points unstable" if len(of) > 1 else ""
        flags.append(Flag("closed_loop_unstable", worst.label, worst.rho, 1.0,
                          f"{worst.label}: closed loop unstable (max |z| = "
                          f"{worst.rho:.6g}){more}"))
    return flags


def _margin_flags(pm: PointMargins, loop_name: str, thresholds: Thresholds) -> list[Flag]:
    """Thin margins of a stable margin point, subjects naming the point."""
    label = pm.point.label
    flags = [replace(f, subject=f"{label}: {f.subject}",
                     message=f.message.replace(f"{loop_name}: ", f"{label}: ", 1))
             for f in margin_flags(pm.margins, thresholds)]
    for y, a in pm.loop_alpha_output.items():
        if a < thresholds.disk_margin:
            flags.append(Flag("loop_disk_margin", f"{label}: output {y}", a,
                              thresholds.disk_margin,
                              f"{label}: disk margin of the loop at the output {y} (others "
                              f"closed) alpha = {a:.4f} < {thresholds.disk_margin:g}"))
    return flags


def _sweep_flag(vertices: Sequence[EvaluatedPoint], thresholds: Thresholds) -> list[Flag]:
    limit = thresholds.delay_margin_samples
    short = [p for p in vertices if p.extra_delay_samples is not None
             and p.extra_delay_samples < limit]
    if not short:
        return []
    worst = min(short, key=lambda p: p.extra_delay_samples)
    k = worst.extra_delay_samples
    what = ("unstable without extra delay" if k < 0
            else f"stable with at most {k} extra sample(s) of delay")
    return [Flag("delay_margin", worst.label, float(k), limit,
                 f"{worst.label}: {what} (direct sweep; {len(short)} of "
                 f"{len(vertices)} vertices tolerate fewer than {limit:g} extra sample(s))")]


def _damping_flags(ev: EvaluatedPoint, loop: FeedbackLoop,
                   thresholds: Thresholds) -> list[Flag]:
    flags = pole_flags(loop.eigen_analysis(thresholds=thresholds), thresholds,
                       name=ev.label)
    return [f for f in flags if f.what == "damping"]


# ------------------------------------------------------------------ the call
def _check_args(controller, uncertainty, delay, thresholds, nominal):
    ctrl = linear_form(controller)
    for name, value, kind in (("uncertainty", uncertainty, Uncertainty),
                              ("thresholds", thresholds, Thresholds),
                              ("nominal", nominal, CraneParams | None)):
        if not isinstance(value, kind):
            raise TypeError(f"{name} must be a {kind}, got {type(value).__name__}")
    delay = 0 if delay is None else as_int(delay, "delay", low=0, high=MAX_LOOP_DELAY)
    return ctrl, delay, CraneParams() if nominal is None else nominal


def _margin_points(points, search: EvaluatedPoint | None) -> list[int]:
    """Nominal, worst vertex, the searched point, the worst point: each place once."""
    vertices = [i for i, p in enumerate(points) if p.kind == "vertex"]
    chosen = [0]
    if vertices:
        chosen.append(max(vertices, key=lambda i: points[i].rho))
    if search is not None:
        chosen.append(len(points) - 1)
    chosen.append(int(np.argmax([p.rho for p in points])))
    out: list[int] = []
    for i in chosen:
        if not any(points[i].same_place(points[j]) for j in out):
            out.append(i)
    return out


def _minimum(margins: Sequence[PointMargins], value) -> float:
    """The smallest of ``value(pm)`` over the margin points, 0 for an unstable one."""
    values = [float(value(pm)) if pm.point.stable else 0.0 for pm in margins]
    return float(min(values)) if values else float("nan")


def robustness_report(controller, uncertainty: Uncertainty, *, th2: float = 0.3,
                      s: float = 22.0, wave_force: float = 0.0, delay: int | None = None,
                      n_interior: int = 16, seed: int = 0, search: bool = True,
                      thresholds: Thresholds = DEFAULT_THRESHOLDS,
                      nominal: CraneParams | None = None, omega=None) -> RobustnessReport:
    """Stability, margins and flags of a controller over an uncertainty set.

    Parameters
    ----------
    controller : LinearController, Compensator or ExactOutputController
        A discrete controller (its linear form: :func:`linear_form`).
    uncertainty : Uncertainty
        The set (its CraneParams ranges, ``lag`` and ``delay``; the sea is ignored).
    th2 : float, optional
        Luffing angle of the pose [rad].
    s : float, optional
        Rod extension of the pose [m].
    wave_force : float, optional
        Constant wave force at H1, H2 the trim holds [N].
    delay : int, optional
        Loop delay [samples] of the nominal point and of points without one of the set
        (default 0).
    n_interior : int, optional
        Seeded interior points (:meth:`Uncertainty.interior
        <crane_lti.uncertainty.Uncertainty.interior>`).
    seed : int, optional
        Their root seed.
    search : bool, optional
        Search the box for the largest ``max |z|`` from the worst vertex (at most
        :data:`SEARCH_EVALUATIONS` loops).
    thresholds : Thresholds, optional
        Of the flags.
    nominal : CraneParams, optional
        The nominal parameters (default CraneParams()).
    omega : array_like, optional
        Frequency grid of the margins [rad/s] (default the loop's).

    Returns
    -------
    RobustnessReport

    Raises
    ------
    TypeError
        For a controller of another type, or arguments of the wrong types.
    """
    tic = time.perf_counter()
    ctrl, delay, nominal = _check_args(controller, uncertainty, delay, thresholds, nominal)
    n_interior = as_int(n_interior, "n_interior", low=0)
    search = as_bool(search, "search")
    setting = _Setting(ctrl, nominal, as_float(th2, "th2"), as_float(s, "s"),
                       as_float(wave_force, "wave_force"), delay)
    evaluated = [setting.evaluate("nominal", 0, UncertainPoint())]
    evaluated += [setting.evaluate("vertex", i, p, sweep=True)
                  for i, p in enumerate(uncertainty.vertices(nominal))]
    evaluated += [setting.evaluate("interior", i, p)
                  for i, p in enumerate(uncertainty.interior(n_interior, seed, nominal))]
    points, loops = [e for e, _ in evaluated], [lp for _, lp in evaluated]
    t_points = time.perf_counter() - tic
    found = None
    if search:
        vertices = [p for p in points if p.kind == "vertex"] or points[:1]
        found = _search(setting, uncertainty, max(vertices, key=lambda p: p.rho))
        points.append(found)
        loops.append(setting.loop(found.relative, found.lag, found.delay))
    t_search = time.perf_counter() - tic - t_points
    chosen = _margin_points(points, found)
    margins = [_point_margins(points[i], loops[i], omega) for i in chosen]
    t_margins = time.perf_counter() - tic - t_points - t_search
    worst = int(np.argmax([p.rho for p in points]))
    vertices = [p for p in points if p.kind == "vertex"]
    flags = _unstable_flags(points)
    for i, pm in zip(chosen, margins, strict=True):
        if pm.point.stable:
            flags += _margin_flags(pm, loops[i].name, thresholds)
    flags += _sweep_flag(vertices, thresholds)
    flags += _damping_flags(points[worst], loops[worst], thresholds)
    extra = [p.extra_delay_samples for p in vertices]
    total = time.perf_counter() - tic
    return RobustnessReport(
        points=tuple(points), worst_rho=points[worst].rho, worst_point=points[worst],
        rho_nominal=points[0].rho, margins=tuple(margins),
        disk_alpha_min=_minimum(margins, lambda pm: pm.disk_alpha),
        loop_disk_alpha_input_min=_minimum(margins, lambda pm: min(pm.loop_alpha_input.values())),
        loop_disk_alpha_output_min=_minimum(margins,
                                            lambda pm: min(pm.loop_alpha_output.values())),
        delay_margin_s_min=_minimum(margins, lambda pm: pm.delay_margin_s),
        delay_margin_samples_min=_minimum(margins, lambda pm: pm.delay_margin_samples),
        extra_delay_samples_min=min(extra) if extra else None, flags=tuple(flags),
        uncertainty=uncertainty, thresholds=thresholds,
        settings={"th2": setting.th2, "s": setting.s, "wave_force": setting.wave_force,
                  "delay": delay, "n_interior": n_interior, "seed": seed, "search": search},
        timings={"points": t_points, "search": t_search,
                 "margins": t_margins,
                 "margins_call": float(np.mean([pm.seconds for pm in margins])),
                 "total": total})
