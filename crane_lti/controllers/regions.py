"""Pole-region state feedback: LMI regions of Chilali and Gahinet (cvxpy, CLARABEL).

An *LMI region* is ``D = {z in C : f_D(z) = L + M z + M^T conj(z) < 0}`` with ``L``
symmetric (Chilali & Gahinet, IEEE TAC 41(3), 1996). Every eigenvalue of a matrix
``A_cl`` lies in ``D`` if and only if there is ``X = X^T > 0`` with::

    [L_ij X + M_ij A_cl X + M_ji (A_cl X)^T]_ij < 0        (block matrix, i, j = 1..d)

With the state feedback ``u = -K x`` and ``Y = -K X`` the product ``A_cl X = A X + B Y``
is linear in ``(X, Y)``, so a region (or the intersection of several, one ``X`` for
all) is one SDP; ``K = -Y X^-1``. The regions provided:

* :func:`decay_region`: ``Re z < -alpha`` (``L = 2 alpha``, ``M = 1``);
* :func:`cone_region`: the damping cone ``|Im z| < tan(theta) (-Re z)`` of half-angle
  ``theta`` about the negative real axis (damping ratio ``>= cos theta``);
* :func:`disk_region`: ``|z - c| < r`` with a real centre ``c`` (in discrete time,
  ``disk_region(0, r)`` is ``|z| < r``);
* :func:`decay_rate_region`: ``Re s <= -alpha`` in continuous time, or its sampled
  image ``|z| <= exp(-alpha Ts)`` in discrete time.

:func:`region_state_feedback` designs on a continuous plant (a
:class:`~crane_lti.analysis.linearization.LinearModel` or a continuous named
:class:`control.StateSpace`) or a discrete one (a named discrete StateSpace, e.g. from
:func:`control.sample_system`: the regions are then in the z-plane). The SDP is set up
in the scaled variables of :mod:`crane_lti.controllers.lmi` (a similarity transform,
which leaves the region membership unchanged) and, after every solve, the closed-loop
eigenvalues are checked against each region's characteristic function ``f_D``: a
solver that reports "optimal" with a gain that misses the region (SCS was seen to)
raises :class:`~crane_lti.errors.ConvergenceError`; an infeasible specification raises
:class:`~crane_lti.errors.InfeasibleError` with the solver status. The solve is
:func:`~crane_lti.controllers.sdp.solve_certified`: "optimal" and "optimal_inaccurate" are
accepted only when the returned point meets every region LMI to its certificate
tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np

from crane_lti.checks import as_float
from crane_lti.controllers._plant import Plant, active_inputs, as_plant, check_deviations, fmt_eigs
from crane_lti.controllers.lmi import gain_problem, lmi_gain, lyapunov_si, sym
from crane_lti.controllers.sdp import solve_certified
from crane_lti.controllers.statefeedback import (
    ACTUATORS,
    StateFeedback,
    check_stabilizable,
    scale_info,
    scaled,
    unscale_gain,
)
from crane_lti.errors import ConvergenceError

__all__ = [
    "LMIRegion",
    "RegionStateFeedback",
    "cone_region",
    "decay_rate_region",
    "decay_region",
    "disk_region",
    "region_state_feedback",
]


#: CLARABEL settings used when no ``solver_options`` are given: its default gap
#: tolerance (1e-8) ends as "optimal_inaccurate" on the crane's cone constraints; the
#: gain is verified by the closed-loop eigenvalues afterwards in any case.
CLARABEL_OPTIONS: dict = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-7,
                          "max_iter": 500}


@dataclass(frozen=True, eq=False)
class LMIRegion:
    """An LMI region ``{z : L + M z + M^T conj(z) < 0}``.

    Attributes
    ----------
    L : numpy.ndarray, shape (d, d)
        Symmetric real matrix.
    M : numpy.ndarray, shape (d, d)
        Real matrix.
    name : str
        Short description, e.g. ``"Re z < -0.05"``.
    """

    L: np.ndarray
    M: np.ndarray
    name: str

    def value(self, z) -> np.ndarray:
        """Largest eigenvalue of the characteristic function ``f_D(z)`` (< 0 inside).

        Parameters
        ----------
        z : complex or array_like of complex
            Points of the complex plane.

        Returns
        -------
        numpy.ndarray
            One value per point, same shape as ``z``.
        """
        z = np.asarray(z, dtype=complex)
        F = (self.L[None] + self.M[None] * z.reshape(-1, 1, 1)
             + self.M.T[None] * np.conj(z).reshape(-1, 1, 1))
        return np.linalg.eigvalsh(F)[:, -1].reshape(z.shape)

    def contains(self, z, tol: float = 0.0) -> np.ndarray:
        """True where ``f_D(z) <= tol`` (``tol >= 0`` admits the boundary).

        Parameters
        ----------
        z : complex or array_like of complex
            Points of the complex plane.
        tol : float, optional
            Tolerance on the largest eigenvalue of ``f_D``.
        """
        return self.value(z) <= tol


def decay_region(alpha: float) -> LMIRegion:
    """The half plane ``Re z < -alpha`` (a decay rate ``alpha`` in continuous time).

    Parameters
    ----------
    alpha : float
        Decay rate [1/s], finite (negative values allow ``Re z`` up to ``-alpha``).
    """
    alpha = as_float(alpha, "alpha")
    return LMIRegion(L=np.array([[2.0 * alpha]]), M=np.array([[1.0]]),
                     name=f"Re z < {-alpha:g}")


def cone_region(theta: float) -> LMIRegion:
    """The damping cone ``|Im z| < tan(theta) (-Re z)``: damping ratio ``> cos(theta)``.

    Parameters
    ----------
    theta : float
        Half-angle [rad] about the negative real axis, ``0 < theta < pi/2``.
    """
    theta = as_float(theta, "theta", low=0.0, high=math.pi / 2, low_open=True, high_open=True)
    s, c = math.sin(theta), math.cos(theta)
    return LMIRegion(L=np.zeros((2, 2)), M=np.array([[s, c], [-c, s]]),
                     name=f"cone theta = {theta:g} rad (damping > {c:.4g})")


def disk_region(center: float, radius: float) -> LMIRegion:
    """The disk ``|z - center| < radius`` (real centre: the region is symmetric).

    Parameters
    ----------
    center : float
        Real centre.
    radius : float
        Radius, > 0.
    """
    center = as_float(center, "center")
    radius = as_float(radius, "radius", low=0.0, low_open=True)
    return LMIRegion(L=np.array([[-radius, -center], [-center, -radius]]),
                     M=np.array([[0.0, 1.0], [0.0, 0.0]]),
                     name=f"|z - {center:g}| < {radius:g}")


def decay_rate_region(alpha: float, dt: float | None = None) -> LMIRegion:
    """A decay rate ``alpha``: ``Re s < -alpha``, or ``|z| < exp(-alpha dt)`` if sampled.

    Parameters
    ----------
    alpha : float
        Decay rate [1/s], >= 0.
    dt : float, optional
        Sample period [s] (> 0) of a discrete-time design; None for continuous time.
    """
    alpha = as_float(alpha, "alpha", low=0.0)
    if dt is None:
        return decay_region(alpha)
    dt = as_float(dt, "dt", low=0.0, low_open=True)
    return disk_region(0.0, math.exp(-alpha * dt))


def as_regions(regions) -> tuple[LMIRegion, ...]:
    """One region or a sequence of them (their intersection), checked.

    Parameters
    ----------
    regions : LMIRegion or sequence of LMIRegion
        The specification.
    """
    if isinstance(regions, LMIRegion):
        return (regions,)
    if isinstance(regions, Sequence) and not isinstance(regions, str):
        out = tuple(regions)
        if out and all(isinstance(r, LMIRegion) for r in out):
            return out
    raise TypeError("regions must be an LMIRegion or a non-empty sequence of them "
                    f"(decay_region, cone_region, disk_region), got {regions!r}")


def as_design_plant(lin) -> tuple[Plant, float | None]:
    """A plant for state-feedback design and its sample period (None if continuous).

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        Continuous plant, or a named discrete StateSpace (``dt > 0``).
    """

    if isinstance(lin, control.StateSpace) and control.isdtime(lin, strict=True):
        dt = lin.dt
        if dt is True or not dt > 0:
            raise ValueError(f"a discrete plant needs a sample period dt > 0, got {dt!r}")
        A = np.asarray(lin.A, dtype=float)
        plant = Plant(A=A, B=np.asarray(lin.B, dtype=float), states=tuple(lin.state_labels),
                      inputs=tuple(lin.input_labels), output_names=tuple(lin.output_labels),
                      x0=np.zeros(A.shape[0]), u0=np.zeros(lin.ninputs), source=lin)
        return plant, float(dt)
    return as_plant(lin), None


def _region_lmi(region: LMIRegion, X, AX):
    import cvxpy as cp

    d = region.L.shape[0]
    blocks = [[region.L[i, j] * X + region.M[i, j] * AX + region.M[j, i] * AX.T
               for j in range(d)] for i in range(d)]
    return sym(cp.bmat(blocks))


def synthesize(As_list, Bs_list, regions, *, minimize_gain: bool, margin: float,
               solver: str, solver_options, what: str):
    """Solve the region SDP with one ``(X, Y)`` for every ``(A, B)`` (scaled units).

    Parameters
    ----------
    As_list, Bs_list : sequence of numpy.ndarray
        Scaled state and input matrices (one pair per plant).
    regions : tuple of LMIRegion
        Intersection asked for.
    minimize_gain : bool
        Impose ``X >= I`` and minimize the bound ``kappa`` on ``||K_s||^2``.
    margin : float
        The strict inequalities are imposed as ``<= -margin I``.
    solver : str
        cvxpy solver.
    solver_options : mapping or None
        Keyword arguments for ``problem.solve`` (None: :data:`CLARABEL_OPTIONS` for
        CLARABEL).
    what : str
        Name used in error messages.

    Returns
    -------
    Ks : numpy.ndarray
        Scaled gain.
    X : numpy.ndarray
        Scaled Lyapunov matrix.
    info : dict
        ``kappa``, ``solve_time``, ``status``, ``solver``, ``certificate_residual``
        (:func:`~crane_lti.controllers.sdp.solve_certified`).
    """
    import cvxpy as cp

    n, m = Bs_list[0].shape
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    cons = [X >> np.eye(n)] if minimize_gain else [X >> margin * np.eye(n)]
    for As, Bs in zip(As_list, Bs_list, strict=True):
        AX = As @ X + Bs @ Y
        for r in regions:
            d = r.L.shape[0]
            cons.append(_region_lmi(r, X, AX) << -margin * np.eye(d * n))
    problem, kappa = gain_problem(cons, X, Y, minimize_gain)
    if solver_options is None and solver == "CLARABEL":
        solver_options = CLARABEL_OPTIONS
    run = solve_certified(problem, solver, solver_options, what)
    Xv, Ks = lmi_gain(X, Y)
    info = {"kappa": None if kappa is None else float(kappa.value),
            "solve_time": run.solve_time, "status": run.status, "solver": solver,
            "certificate_residual": run.residual}
    return Ks, Xv, info


def check_in_regions(eigs: np.ndarray, regions, what: str, rtol: float = 1e-6) -> float:
    """Raise ConvergenceError unless every eigenvalue is in every region (to ``rtol``).

    Parameters
    ----------
    eigs : numpy.ndarray
        Closed-loop eigenvalues.
    regions : tuple of LMIRegion
        The specification.
    what : str
        Name used in the message.
    rtol : float, optional
        Tolerance on ``f_D``, relative to ``max(1, |z|, ||L||)``.

    Returns
    -------
    float
        The largest ``f_D(z)`` over eigenvalues and regions (negative inside).
    """
    worst = -np.inf
    for r in regions:
        val = r.value(eigs)
        tol = rtol * np.maximum(1.0, np.maximum(np.abs(eigs), np.abs(r.L).max()))
        bad = val > tol
        worst = max(worst, float(val.max()))
        if np.any(bad):
            raise ConvergenceError(
                f"{what}: the solver reported optimal but closed-loop eigenvalue(s) "
                f"{fmt_eigs(eigs[bad])} lie outside the region {r.name}"
            )
    return worst


@dataclass(frozen=True, repr=False, eq=False)
class RegionStateFeedback(StateFeedback):
    """A state feedback ``u = u0 - K (x - x0)`` with its poles in LMI regions.

    It has every attribute of :class:`StateFeedback` (``K``, ``inputs``, ``states``,
    ``eigenvalues``, ``P`` = ``X^-1`` in SI, ``Q``, ``R`` (None), ``method`` =
    ``"lmi-region"``, ``plant``, ``info``) and those below.

    Attributes
    ----------
    regions : tuple of LMIRegion
        The regions (intersection) every closed-loop eigenvalue lies in.
    dt : float or None
        Sample period [s] of a discrete design (eigenvalues in the z-plane), else None.
    """

    regions: tuple[LMIRegion, ...] = ()
    dt: float | None = None

    def __repr__(self) -> str:
        kind = "continuous" if self.dt is None else f"dt={self.dt:g}"
        return (f"RegionStateFeedback({kind}, inputs={self.inputs}, regions="
                f"{[r.name for r in self.regions]})")

    def closed_loop(
        self,
        disturbances: Sequence[str] | str | None = None,
        outputs: Sequence[str] | str | None = None,
        name: str = "closed_loop",
    ):
        """The closed loop as a named StateSpace (discrete with ``dt`` if sampled).

        Parameters
        ----------
        disturbances : str or sequence of str, optional
            See :meth:`StateFeedback.closed_loop`.
        outputs : str or sequence of str, optional
            See :meth:`StateFeedback.closed_loop`.
        name : str, optional
            System name.
        """

        sys = super().closed_loop(disturbances, outputs, name)
        if self.dt is None:
            return sys
        return control.ss(sys.A, sys.B, sys.C, sys.D, self.dt, states=sys.state_labels,
                          inputs=sys.input_labels, outputs=sys.output_labels, name=name)


def region_state_feedback(
    lin,
    regions,
    inputs: Sequence[str] | str | None = None,
    *,
    minimize_gain: bool = True,
    margin: float = 1e-6,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
    solver: str = "CLARABEL",
    solver_options: Mapping | None = None,
) -> RegionStateFeedback:
    """State feedback placing every closed-loop eigenvalue in LMI regions.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        Continuous plant, or a named discrete StateSpace (regions in the z-plane).
    regions : LMIRegion or sequence of LMIRegion
        The region, or several whose intersection is asked for (one Lyapunov matrix).
    inputs : str or sequence of str, optional
        Actuated inputs (default as in :func:`~crane_lti.controllers.lqr`).
    minimize_gain : bool, optional
        Impose ``X >= I`` and minimize the bound on the squared scaled gain (default);
        otherwise feasibility only.
    margin : float, optional
        Strict inequalities are imposed as ``<= -margin I`` (scaled units), > 0.
    max_states, max_inputs : mapping, optional
        Maximum-deviation overrides for the scaling.
    solver : str, optional
        cvxpy solver (default ``"CLARABEL"``).
    solver_options : mapping, optional
        Keyword arguments for ``problem.solve`` (default for CLARABEL:
        :data:`CLARABEL_OPTIONS`).

    Returns
    -------
    RegionStateFeedback
        ``info`` holds ``kappa``, ``scaled_gain_norm``, ``solve_time``, ``status``,
        ``solver`` and ``region_value`` (largest ``f_D`` over the eigenvalues).

    Raises
    ------
    ValueError, TypeError
        Bad regions, names or margin; a plant that is not stabilizable.
    InfeasibleError
        The solver finds the specification infeasible (``status`` attribute).
    ConvergenceError
        Any other solver failure, or a closed loop outside a region after "optimal".

    Examples
    --------
    >>> import crane_lti as cl
    >>> from crane_lti.controllers.regions import (region_state_feedback, decay_region,
    ...                                            cone_region)
    >>> model = cl.CraneModel(lock_s=20.0)
    >>> lin = cl.linearize(model, cl.solve_equilibrium(model, [-0.008, -0.058, -0.029]))
    >>> fb = region_state_feedback(lin, [decay_region(0.2), cone_region(0.8)])
    >>> bool(fb.eigenvalues.real.max() <= -0.2 + 1e-6)
    True
    """
    regions = as_regions(regions)
    margin = as_float(margin, "margin", low=0.0, low_open=True)
    plant, dt = as_design_plant(lin)
    names = active_inputs(plant, inputs, ACTUATORS)
    max_states = check_deviations(max_states, plant.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    Tx, Tu, As, Bs = scaled(plant, names, max_states, max_inputs)
    if dt is None:
        check_stabilizable(As, Bs, names, full=False)
    what = f"region_state_feedback({[r.name for r in regions]})"
    Ks, Xv, info = synthesize([As], [Bs], regions, minimize_gain=minimize_gain, margin=margin,
                              solver=solver, solver_options=solver_options, what=what)
    K, eigs = unscale_gain(plant, names, Ks, Tx, Tu)
    info["region_value"] = check_in_regions(eigs, regions, what)
    info.update(scaled_gain_norm=float(np.linalg.norm(Ks, 2)),
                **scale_info(plant.states, names, Tx, Tu))
    P = lyapunov_si(Xv, Tx)
    return RegionStateFeedback(
        K=K, inputs=tuple(names), states=plant.states, eigenvalues=eigs, P=P, Q=None, R=None,
        method="lmi-region", plant=plant, info=info, regions=regions, dt=dt,
    )
