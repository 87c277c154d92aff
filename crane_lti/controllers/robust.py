"""One robust state-feedback gain for a polytope of operating points (common Lyapunov).

For plants ``(A_i, B_i)`` at the vertices of a parameter box (e.g. payload ``mL`` and
rod length ``s`` of the crane trimmed at ``th2 = 0.3``), :func:`robust_region_feedback`
finds one gain ``K`` and one ``X > 0`` with the region LMIs of
:mod:`crane_lti.controllers.regions` at every vertex. If the plant matrices depend
affinely on the parameters this guarantees the region for every convex combination;
the crane's linearizations are not affine in ``(mL, s)``, so the guarantee is checked,
not assumed: :func:`check_robust_gain` re-trims and re-linearizes at given parameter
values (e.g. random interior points) and returns the closed-loop eigenvalues there.

The decay rate of the issue, every closed-loop pole with ``Re <= -0.05 1/s`` (or
``|z| <= exp(-0.05 Ts)`` in discrete time), is ``decay_rate_region(0.05[, Ts])``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.analysis.equilibria import trim
from crane_lti.analysis.linearization import LinearModel, linearize
from crane_lti.checks import as_float, check_names
from crane_lti.controllers._plant import active_inputs, check_deviations, fmt_eigs, sort_eigs
from crane_lti.controllers.lmi import lyapunov_si
from crane_lti.controllers.regions import (
    LMIRegion,
    as_design_plant,
    as_regions,
    check_in_regions,
    synthesize,
)
from crane_lti.controllers.statefeedback import (
    ACTUATORS,
    StateFeedback,
    closed_loop_eigs,
    scale_info,
    scaled,
)
from crane_lti.errors import ConvergenceError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.uncertainty import box_vertices

__all__ = [
    "RobustStateFeedback",
    "check_robust_gain",
    "parameter_vertices",
    "robust_region_feedback",
    "trimmed_linearization",
]


def trimmed_linearization(
    params: CraneParams | None = None,
    *,
    th2: float = 0.3,
    s: float = 22.0,
    wave_force: float = 0.0,
) -> LinearModel:
    """Trim the crane at ``(th2, s)`` with free ``M, F`` and linearize there.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default :class:`CraneParams`).
    th2 : float, optional
        Luffing angle of the pose [rad].
    s : float, optional
        Rod extension of the pose [m], > 0.
    wave_force : float, optional
        Constant wave force at each of H1, H2 [N] the trim holds (e.g. 5e7, the mean of
        the report's waves).

    Returns
    -------
    LinearModel
        Linearization at the trimmed equilibrium (``u0`` holds the trim ``M``, ``F``).
    """
    th2 = as_float(th2, "th2")
    s = as_float(s, "s", low=0.0, low_open=True)
    wave_force = as_float(wave_force, "wave_force")
    model = CraneModel(params if params is not None else CraneParams())
    u = np.array([wave_force, wave_force, 0.0, 0.0])
    tr = trim(model, fixed={"th2": th2, "s": s}, free_inputs=("M", "F"), u=u)
    return linearize(model, tr.q, tr.u)


def parameter_vertices(ranges: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The ``2^p`` corners of a box of parameters (:func:`crane_lti.uncertainty.box_vertices`).

    The corners of an :class:`~crane_lti.uncertainty.Uncertainty` in absolute values are
    its :meth:`~crane_lti.uncertainty.Uncertainty.vertices`, made by the same function.

    Parameters
    ----------
    ranges : mapping
        ``{name: (low, high)}``, e.g. ``{"mL": (0.4e6, 0.6e6), "s": (18, 24)}``.

    Returns
    -------
    list of dict
        ``{name: value}`` per vertex (a range with ``low == high`` gives one value).
    """
    return box_vertices(ranges)


def _crane_linearization(point: Mapping[str, float], th2: float, s: float,
                         wave_force: float) -> LinearModel:
    check_names(list(point), ["mL", "s", "th2"], "polytope parameter")
    params = CraneParams().replace(mL=point["mL"]) if "mL" in point else CraneParams()
    return trimmed_linearization(params, th2=point.get("th2", th2), s=point.get("s", s),
                                 wave_force=wave_force)


@dataclass(frozen=True, repr=False, eq=False)
class RobustStateFeedback(StateFeedback):
    """One state feedback for several plants, with a common Lyapunov matrix.

    It has every attribute of :class:`StateFeedback` (``K``, ``inputs``, ``states``,
    ``eigenvalues`` (of the first plant), ``P`` = ``X^-1`` in SI (common to all
    plants), ``Q``, ``R`` (None), ``method`` = ``"lmi-robust"``, ``plant`` (the first
    plant), ``info``) and those below.

    Attributes
    ----------
    regions : tuple of LMIRegion
        The regions met at every vertex.
    dt : float or None
        Sample period [s] of a discrete design, else None.
    vertex_eigenvalues : tuple of numpy.ndarray
        Closed-loop eigenvalues at each vertex plant.
    """

    regions: tuple[LMIRegion, ...] = ()
    dt: float | None = None
    vertex_eigenvalues: tuple[np.ndarray, ...] = ()

    def __repr__(self) -> str:
        worst = max(float(e.real.max()) for e in self.vertex_eigenvalues)
        return (f"RobustStateFeedback({len(self.vertex_eigenvalues)} vertices, "
                f"regions={[r.name for r in self.regions]}, worst max Re(eig)={worst:.4g})")

    def closed_loop_eigenvalues(self, lin) -> np.ndarray:
        """Eigenvalues of ``A - B_u K`` for another plant with the same states and inputs.

        Parameters
        ----------
        lin : LinearModel or control.StateSpace
            A plant (continuous, or discrete with the same ``dt``).
        """
        plant, dt = as_design_plant(lin)
        if (dt is None) != (self.dt is None) or (dt is not None and
                                                 not np.isclose(dt, self.dt)):
            raise ValueError(f"the plant has dt = {dt!r}, the design dt = {self.dt!r}")
        if plant.states != self.states:
            raise ValueError(f"the plant's states {plant.states} differ from {self.states}")
        return closed_loop_eigs(plant, self.inputs, self.K)


def robust_region_feedback(
    plants: Sequence,
    regions,
    inputs: Sequence[str] | str | None = None,
    *,
    minimize_gain: bool = True,
    margin: float = 1e-6,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
    solver: str = "CLARABEL",
    solver_options: Mapping | None = None,
) -> RobustStateFeedback:
    """One gain ``K`` placing the closed-loop poles of every plant in the regions.

    Parameters
    ----------
    plants : sequence of LinearModel or control.StateSpace
        The vertex plants: same states and inputs, all continuous or all discrete with
        one sample period.
    regions : LMIRegion or sequence of LMIRegion
        The specification (intersection), e.g. ``decay_rate_region(0.05)``.
    inputs : str or sequence of str, optional
        Actuated inputs (default as in :func:`~crane_lti.controllers.lqr`).
    minimize_gain : bool, optional
        Minimize the bound on the squared scaled gain (default), else feasibility only.
    margin : float, optional
        Strict inequalities imposed as ``<= -margin I`` (scaled units), > 0.
    max_states, max_inputs : mapping, optional
        Maximum-deviation overrides for the (common) scaling.
    solver : str, optional
        cvxpy solver (default ``"CLARABEL"``).
    solver_options : mapping, optional
        Keyword arguments for ``problem.solve``.

    Returns
    -------
    RobustStateFeedback
        With the eigenvalues at every vertex, each verified to lie in every region.

    Raises
    ------
    ValueError
        Fewer than one plant, mismatched names or sample periods.
    InfeasibleError
        No common ``(X, Y)`` exists (solver status in the message and attribute).
    ConvergenceError
        Other solver failures, or a vertex closed loop outside a region.
    """
    regions = as_regions(regions)
    margin = as_float(margin, "margin", low=0.0, low_open=True)
    if isinstance(plants, str) or not isinstance(plants, Sequence) or not plants:
        raise ValueError("plants must be a non-empty sequence of linear plants")
    views = [as_design_plant(p) for p in plants]
    first, dt = views[0]
    for k, (p, d) in enumerate(views[1:], start=1):
        if (d is None) != (dt is None) or (d is not None and not np.isclose(d, dt)):
            raise ValueError(f"plants[{k}] has dt = {d!r}, plants[0] dt = {dt!r}")
        if p.states != first.states or p.inputs != first.inputs:
            raise ValueError(f"plants[{k}] has states {p.states} / inputs {p.inputs}, "
                             f"plants[0] {first.states} / {first.inputs}")
    names = active_inputs(first, inputs, ACTUATORS)
    max_states = check_deviations(max_states, first.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    views_scaled = [scaled(p, names, max_states, max_inputs) for p, _ in views]
    Tx, Tu = views_scaled[0][0], views_scaled[0][1]
    what = f"robust_region_feedback({len(views)} plants, {[r.name for r in regions]})"
    Ks, Xv, info = synthesize([s[2] for s in views_scaled], [s[3] for s in views_scaled], regions,
                              minimize_gain=minimize_gain, margin=margin, solver=solver,
                              solver_options=solver_options, what=what)
    K = Ks * Tu[:, None] / Tx[None, :]
    vertex_eigs = []
    worst = -np.inf
    for k, (p, _) in enumerate(views):
        eigs = closed_loop_eigs(p, names, K)
        worst = max(worst, check_in_regions(eigs, regions, f"{what} at plants[{k}]"))
        vertex_eigs.append(eigs)
    info.update(region_value=worst, scaled_gain_norm=float(np.linalg.norm(Ks, 2)),
                **scale_info(first.states, names, Tx, Tu))
    P = lyapunov_si(Xv, Tx)
    return RobustStateFeedback(
        K=K, inputs=tuple(names), states=first.states, eigenvalues=vertex_eigs[0], P=P,
        Q=None, R=None, method="lmi-robust", plant=first, info=info, regions=regions, dt=dt,
        vertex_eigenvalues=tuple(vertex_eigs),
    )


def check_robust_gain(
    feedback: StateFeedback,
    points: Sequence[Mapping[str, float]],
    regions=None,
    *,
    th2: float = 0.3,
    s: float = 22.0,
    wave_force: float = 0.0,
) -> list[np.ndarray]:
    """Closed-loop eigenvalues of a gain on the crane re-trimmed at parameter values.

    At each point the crane is trimmed and linearized afresh
    (:func:`trimmed_linearization`): no interpolation between vertices.

    Parameters
    ----------
    feedback : StateFeedback
        A continuous-time gain on the states of :class:`CraneModel` (8 states).
    points : sequence of mapping
        ``{"mL": ..., "s": ..., "th2": ...}`` (any of them; others at the defaults).
    regions : LMIRegion or sequence of LMIRegion, optional
        If given, raise :class:`~crane_lti.errors.ConvergenceError` when an
        eigenvalue leaves a region (the default: the feedback's own ``regions``).
    th2, s : float, optional
        Pose when the point does not give it [rad, m].
    wave_force : float, optional
        Constant wave force the trim holds at each hull point [N].

    Returns
    -------
    list of numpy.ndarray
        Closed-loop eigenvalues per point.
    """
    if getattr(feedback, "dt", None) is not None:
        raise ValueError("check_robust_gain takes a continuous-time gain; for a discrete "
                         "one use RobustStateFeedback.closed_loop_eigenvalues on sampled plants")
    if regions is None:
        regions = getattr(feedback, "regions", ()) or None
    regions = as_regions(regions) if regions is not None else ()
    out = []
    for k, pt in enumerate(points):
        lin = _crane_linearization(pt, th2, s, wave_force)
        if lin.states != feedback.states:
            raise ValueError(f"the feedback's states {feedback.states} are not the crane's "
                             f"{lin.states}")
        Bu = lin.B[:, [lin.inputs.index(i) for i in feedback.inputs]]
        eigs = sort_eigs(np.linalg.eigvals(lin.A - Bu @ feedback.K))
        if regions:
            try:
                check_in_regions(eigs, regions, f"check_robust_gain at {dict(pt)}")
            except ConvergenceError as exc:
                raise ConvergenceError(f"point {k}: {exc}; eigenvalues {fmt_eigs(eigs)}") \
                    from None
        out.append(eigs)
    return out
