"""The operating envelope of the reduced crane: trims, headroom, stability, structure.

:func:`workspace_analysis` trims the reduced model (:func:`~crane_lti.trim`, free ``M``
and ``F``, the rod free) at every pose of a grid of ``(th2, s)`` (optionally of payload
masses ``mL`` too) and reports, per pose:

* the trim ``M`` [N m], ``F`` [N] and the headroom to the actuator limits,
  ``h_u = limit_u - |u|`` (negative: the trim alone exceeds the limit by ``-h_u``); a
  pose is *feasible* when both headrooms are >= 0. An infeasible trim is data here,
  never an exception;
* open-loop stability of the held trim (commands fixed at the trim): the largest real
  part of the eigenvalues of ``A`` [1/s] and, for that eigenvalue, its mode shape over
  the coordinates ``y1, th1, th2, s`` (phase-aligned, largest component +1);
* structure, with the commands scaled to their limits (``B_u diag(limit)``):

  - ``ctrb_margin``: the PBH test of ``(A, B_MF)``,
    ``min_i sigma_min([A - lambda_i I, B]) / max(|A|, |B|)`` over the eigenvalues;
    controllable when it exceeds :data:`WORKSPACE_RANK_TOL`;
  - ``obsv_margin``: the same of ``(A, C_meas)`` with the sensors' signals;
  - ``load_point_controllable``: the output controllability of ``(xP, yP)`` from
    ``(M, F)``, rank 2 of ``C_P [B, A B, ..., A^(n-1) B]`` (each block scaled by
    ``|A|^-k``; singular values over the largest above :data:`WORKSPACE_RANK_TOL`);
  - ``load_point_observable``: the rows of ``C_P`` lie in the row space of the
    observability matrix of the sensors (same tolerance).

A pose whose trim does not converge is marked with the reason and NaN numbers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.analysis.equilibria.trimming import trim
from crane_lti.analysis.linearization import linearize
from crane_lti.checks import as_float, check_names
from crane_lti.errors import ConvergenceError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams

__all__ = ["WORKSPACE_RANK_TOL", "WORKSPACE_MAX_POSES", "WorkspaceAnalysis", "pose_structure",
           "workspace_analysis"]

#: Relative singular-value tolerance of the rank tests (the PBH margins and ranks).
WORKSPACE_RANK_TOL: float = 1e-9
#: Most poses of one map (trims are about 3 ms each; a design per pose costs more).
WORKSPACE_MAX_POSES: int = 10_000
#: The commands the map trims for, with the units of their headroom.
COMMANDS: tuple[str, ...] = ("M", "F")
_UNITS = {"th2": "rad", "s": "m", "mL": "kg", "M": "N m", "F": "N", "headroom_M": "N m",
          "headroom_F": "N", "max_real": "1/s", "mode_imag": "rad/s", "ctrb_margin": "1",
          "obsv_margin": "1"}


@dataclass(frozen=True, eq=False)
class WorkspaceAnalysis:
    """The map of the envelope over a grid ``(mL, th2, s)``; arrays (n_mL, n_th2, n_s).

    Attributes
    ----------
    th2, s, mL : numpy.ndarray
        The grid axes [rad], [m], [kg].
    limits : dict
        ``{command: max |u|}`` [N m, N].
    M, F : numpy.ndarray
        Trim commands [N m], [N].
    headroom_M, headroom_F : numpy.ndarray
        ``limit - |u|`` [N m], [N] (negative: infeasible).
    feasible : numpy.ndarray of bool
        Both headrooms >= 0 (False where the trim failed).
    max_real : numpy.ndarray
        Largest real part of the open-loop eigenvalues [1/s].
    mode_imag : numpy.ndarray
        Imaginary part of that eigenvalue [rad/s].
    mode_shape : numpy.ndarray, shape (n_mL, n_th2, n_s, 4)
        Its shape over ``coords`` (real part after phase alignment, largest +1).
    ctrb_margin, obsv_margin : numpy.ndarray
        PBH margins (module docstring).
    load_point_controllable, load_point_observable : numpy.ndarray of bool
        Output controllability of ``(xP, yP)`` from ``(M, F)``; observability from the
        sensors.
    measured : tuple of str
        The sensors' signals.
    coords : tuple of str
        ``y1, th1, th2, s``.
    reason : numpy.ndarray of object
        ``""``, or why a pose has no numbers (the trim failed).
    """

    th2: np.ndarray
    s: np.ndarray
    mL: np.ndarray
    limits: dict
    M: np.ndarray
    F: np.ndarray
    headroom_M: np.ndarray
    headroom_F: np.ndarray
    feasible: np.ndarray
    max_real: np.ndarray
    mode_imag: np.ndarray
    mode_shape: np.ndarray
    ctrb_margin: np.ndarray
    obsv_margin: np.ndarray
    load_point_controllable: np.ndarray
    load_point_observable: np.ndarray
    measured: tuple[str, ...]
    coords: tuple[str, ...]
    reason: np.ndarray

    @property
    def unstable(self) -> np.ndarray:
        """Open loop unstable at the held trim: ``max_real > 0`` (bool array)."""
        with np.errstate(invalid="ignore"):
            return np.asarray(self.max_real > 0.0)

    def poses(self):
        """Every pose as ``(k, i, j, mL, th2, s)`` (indices and values)."""
        for k, m in enumerate(self.mL):
            for i, a in enumerate(self.th2):
                for j, b in enumerate(self.s):
                    yield k, i, j, float(m), float(a), float(b)

    def pose(self, k: int, i: int, j: int) -> dict:
        """The numbers of one pose, JSON-able with named fields.

        Parameters
        ----------
        k, i, j : int
            Indices along ``mL``, ``th2``, ``s``.

        Returns
        -------
        dict
        """
        idx = (k, i, j)
        out = {"mL": float(self.mL[k]), "th2": float(self.th2[i]), "s": float(self.s[j])}
        for name in ("M", "F", "headroom_M", "headroom_F", "max_real", "mode_imag",
                     "ctrb_margin", "obsv_margin"):
            out[name] = _num(getattr(self, name)[idx])
        out.update(feasible=bool(self.feasible[idx]), unstable=bool(self.unstable[idx]),
                   load_point_controllable=bool(self.load_point_controllable[idx]),
                   load_point_observable=bool(self.load_point_observable[idx]),
                   mode_shape={c: _num(v) for c, v in zip(self.coords, self.mode_shape[idx],
                                                          strict=True)},
                   reason=str(self.reason[idx]))
        return out

    def as_dict(self) -> dict:
        """JSON-able: the axes, limits, units, tolerance and one record per pose."""
        return {"th2": self.th2.tolist(), "s": self.s.tolist(), "mL": self.mL.tolist(),
                "limits": dict(self.limits), "measured": list(self.measured),
                "rank_tol": WORKSPACE_RANK_TOL, "units": dict(_UNITS),
                "n_feasible": int(self.feasible.sum()),
                "n_unstable": int(self.unstable.sum()),
                "poses": [self.pose(k, i, j) for k, i, j, *_ in self.poses()]}

    def table(self) -> str:
        """One row per pose: trim, headroom, feasibility, stability, structure."""
        head = (f"{'mL [kg]':>9} {'th2 [rad]':>9} {'s [m]':>7} {'M [N m]':>10} {'F [N]':>10} "
                f"{'hF [N]':>10} {'feas':>4} {'max Re [1/s]':>12} {'ctrb':>8} {'obsv':>8}")
        rows = [head]
        for k, i, j, m, a, b in self.poses():
            p = self.pose(k, i, j)
            rows.append(f"{m:9.4g} {a:9.3f} {b:7.2f} {_fmt(p['M'], '10.3e')} "
                        f"{_fmt(p['F'], '10.3e')} {_fmt(p['headroom_F'], '10.3e')} "
                        f"{'yes' if p['feasible'] else 'no':>4} "
                        f"{_fmt(p['max_real'], '+12.4f')} {_fmt(p['ctrb_margin'], '8.1e')} "
                        f"{_fmt(p['obsv_margin'], '8.1e')}"
                        + (f"  {p['reason']}" if p["reason"] else ""))
        return "\n".join(rows)

    def __repr__(self) -> str:
        return (f"WorkspaceAnalysis({self.mL.size} x {self.th2.size} x {self.s.size} poses, "
                f"{int(self.feasible.sum())} feasible, {int(self.unstable.sum())} unstable)")


def _fmt(v: float | None, spec: str) -> str:
    return format(np.nan if v is None else v, spec)


def _num(v) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def _axis(values, name: str, low: float | None = None, low_open: bool = False) -> np.ndarray:
    """A grid axis: finite numbers, strictly increasing (the message names the index)."""
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty list of numbers, got {values!r}")
    for i, v in enumerate(arr):
        as_float(v, f"{name}[{i}]", low=low, low_open=low_open)
    bad = np.flatnonzero(np.diff(arr) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{name} must be strictly increasing: {name}[{i}] = {arr[i]:g} "
                         f"<= {name}[{i - 1}] = {arr[i - 1]:g}")
    return arr


def _pbh_margin(A: np.ndarray, X: np.ndarray, rows: bool) -> float:
    """``min_i sigma_min([A - l_i I, X])`` (or stacked ``[A - l_i I; X]``), normalized."""
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(X, 2), 1e-300)
    worst = np.inf
    for lam in np.linalg.eigvals(A):
        P = A - lam * np.eye(n)
        T = np.vstack([P, X]) if rows else np.hstack([P, X])
        worst = min(worst, np.linalg.svd(T, compute_uv=False)[-1] / scale)
    return float(worst)


def _rank(T: np.ndarray) -> int:
    sv = np.linalg.svd(T, compute_uv=False)
    return int(np.sum(sv > WORKSPACE_RANK_TOL * sv[0])) if sv.size and sv[0] > 0 else 0


def pose_structure(lin, measured: Sequence[str], limits: Mapping[str, float]) -> dict:
    """Controllability and observability of one linearization (module docstring).

    Parameters
    ----------
    lin : LinearModel
        Linearization at a trim (free ``s``: inputs ``M``, ``F``).
    measured : sequence of str
        The sensors' signals (state names).
    limits : mapping
        ``{command: limit}`` scaling the command columns.

    Returns
    -------
    dict
        ``ctrb_margin``, ``obsv_margin``, ``load_point_controllable``,
        ``load_point_observable``.
    """
    A = lin.A
    n = A.shape[0]
    B = lin.B[:, [lin.inputs.index(c) for c in COMMANDS]] * np.array(
        [limits[c] for c in COMMANDS])
    C = lin.output_matrix(list(measured))
    CP = lin.output_matrix(["xP", "yP"])
    a = max(np.linalg.norm(A, 2), 1e-300)
    krylov = np.hstack([np.linalg.matrix_power(A / a, k) @ B for k in range(n)])
    obs = np.vstack([C @ np.linalg.matrix_power(A / a, k) for k in range(n)])
    return {"ctrb_margin": _pbh_margin(A, B, rows=False),
            "obsv_margin": _pbh_margin(A, C, rows=True),
            "load_point_controllable": _rank(CP @ krylov) == CP.shape[0],
            "load_point_observable": _rank(np.vstack([obs, CP])) == _rank(obs)}


def _mode(lin) -> tuple[float, float, np.ndarray]:
    """Largest real part, its imaginary part and its coordinate shape."""
    lam, V = np.linalg.eig(lin.A)
    k = int(np.argmax(lam.real))
    v = V[: lin.n, k]
    m = int(np.argmax(np.abs(v)))
    shape = (v * np.exp(-1j * np.angle(v[m]))).real / max(np.abs(v[m]), 1e-300)
    return float(lam[k].real), float(abs(lam[k].imag)), shape


def _analyse_pose(model: CraneModel, th2: float, s: float, wave_force: float,
                  limits: Mapping[str, float], measured: Sequence[str]) -> dict:
    """The numbers of one pose (a failed trim: the reason and no numbers)."""
    u = np.array([wave_force, wave_force, 0.0, 0.0])
    try:
        tr = trim(model, fixed={"th2": th2, "s": s}, free_inputs=COMMANDS, u=u)
    except ConvergenceError as exc:
        return {"reason": f"trim failed: {exc}"}
    lin = linearize(model, tr.q, tr.u)
    M, F = (float(tr.u[model.inputs.index(c)]) for c in COMMANDS)
    max_real, imag, shape = _mode(lin)
    return {"M": M, "F": F, "headroom_M": limits["M"] - abs(M),
            "headroom_F": limits["F"] - abs(F), "max_real": max_real, "mode_imag": imag,
            "mode_shape": shape, **pose_structure(lin, measured, limits), "reason": ""}


def workspace_analysis(th2: Sequence[float], s: Sequence[float], *,
                       limits: Mapping[str, float], mL: Sequence[float] | None = None,
                       params: CraneParams | None = None,
                       measured: Sequence[str] | None = None,
                       wave_force: float = 0.0) -> WorkspaceAnalysis:
    """Trim, headroom, stability and structure over a grid of poses.

    Parameters
    ----------
    th2 : sequence of float
        Luffing angles [rad], finite, strictly increasing.
    s : sequence of float
        Rod extensions [m], > 0, strictly increasing.
    limits : mapping
        ``{"M": max |M| [N m], "F": max |F| [N]}``, each > 0 (e.g.
        :data:`crane_lti.simulation.actuators.DEFAULT_LIMITS`).
    mL : sequence of float, optional
        Payload masses [kg], > 0, strictly increasing (default: that of ``params``).
    params : CraneParams, optional
        Parameters (default :class:`CraneParams`).
    measured : sequence of str, optional
        The sensors' signals (default all coordinates ``y1, th1, th2, s``).
    wave_force : float, optional
        Constant wave force at each of H1, H2 held by the trim [N] (0 for a sea).

    Returns
    -------
    WorkspaceAnalysis

    Raises
    ------
    ValueError
        Bad axes (the message names the argument and index), limits or names; more than
        :data:`WORKSPACE_MAX_POSES` poses.
    """
    params = CraneParams() if params is None else params
    if not isinstance(params, CraneParams):
        raise TypeError(f"params must be a CraneParams, got {type(params).__name__}")
    th2_ax, s_ax = _axis(th2, "th2"), _axis(s, "s", low=0.0, low_open=True)
    m_ax = _axis([params.mL] if mL is None else mL, "mL", low=0.0, low_open=True)
    shape = (m_ax.size, th2_ax.size, s_ax.size)
    if np.prod(shape) > WORKSPACE_MAX_POSES:
        raise ValueError(f"the grid has {int(np.prod(shape))} poses, more than "
                         f"WORKSPACE_MAX_POSES = {WORKSPACE_MAX_POSES}: give coarser th2, s "
                         "or mL")
    limits = _limits(limits)
    coords = CraneModel(params).coords
    measured = tuple(check_names(list(coords if measured is None else measured),
                                 CraneModel(params).states, "measured signal"))
    wave_force = as_float(wave_force, "wave_force")
    cells = {}
    for k, m in enumerate(m_ax):
        model = CraneModel(params.replace(mL=float(m)))
        for i, a in enumerate(th2_ax):
            for j, b in enumerate(s_ax):
                cells[k, i, j] = _analyse_pose(model, float(a), float(b), wave_force, limits,
                                               measured)
    return _assemble(cells, shape, th2_ax, s_ax, m_ax, limits, measured, coords)


def _limits(limits: Mapping[str, float]) -> dict:
    if not isinstance(limits, Mapping) or set(limits) != set(COMMANDS):
        raise ValueError(f"limits must be {{'M': N m, 'F': N}} (each > 0), got {limits!r}")
    return {c: as_float(limits[c], f"limits[{c!r}]", low=0.0, low_open=True)
            for c in COMMANDS}


def _assemble(cells: dict, shape, th2_ax, s_ax, m_ax, limits, measured, coords
              ) -> WorkspaceAnalysis:
    """The arrays of the map from the per-pose dictionaries."""
    nan = np.full(shape, np.nan)
    arrays = {name: nan.copy() for name in ("M", "F", "headroom_M", "headroom_F", "max_real",
                                            "mode_imag", "ctrb_margin", "obsv_margin")}
    flags = {name: np.zeros(shape, dtype=bool)
             for name in ("load_point_controllable", "load_point_observable")}
    mode_shape = np.full(shape + (len(coords),), np.nan)
    reason = np.full(shape, "", dtype=object)
    for idx, cell in cells.items():
        reason[idx] = cell["reason"]
        if cell["reason"]:
            continue
        for name in arrays:
            arrays[name][idx] = cell[name]
        for name in flags:
            flags[name][idx] = cell[name]
        mode_shape[idx] = cell["mode_shape"]
    with np.errstate(invalid="ignore"):
        feasible = (arrays["headroom_M"] >= 0) & (arrays["headroom_F"] >= 0)
    return WorkspaceAnalysis(th2=th2_ax, s=s_ax, mL=m_ax, limits=limits, feasible=feasible,
                             mode_shape=mode_shape, measured=measured, coords=tuple(coords),
                             reason=reason, **arrays, **flags)
