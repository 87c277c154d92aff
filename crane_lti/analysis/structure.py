"""Structure of the crane model: degrees of freedom, actuation, minimal coordinates.

Sections 1.1, 1.8 and 1.9 of the report, computed from the constraint Jacobian of the
dependent model (:mod:`crane_lti.models.dependent`) at random configurations rather than
stated:

* :func:`degrees_of_freedom` - ``n = 9 - rank W^T(q)`` (and Grübler's count);
* :func:`actuation_analysis` - the rank ``p`` of the generalized forces of the
  actuators in minimal coordinates, and whether the crane is underactuated;
* :func:`check_minimal_coordinates` - whether a proposed set of coordinates is a
  valid set of minimal coordinates (``[h; z]`` has a full-rank Jacobian with respect
  to q), and if not, which of ``(y1, th1, th2, s)`` it cannot recover and which
  implicit relation ties the proposed coordinates together.

A configuration is "random" on the constraint manifold: random ``(y1, th1, th2, s)``
mapped to the dependent coordinates. Ranks use singular values of row-normalized
matrices with a relative threshold, and the generic (largest) rank over the samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_int, check_names
from crane_lti.models.dependent import DEPENDENT_COORDS, DependentModel
from crane_lti.models.geometry import COORDS, INPUTS

__all__ = [
    "DofResult",
    "ActuationResult",
    "MinimalCoordinateCheck",
    "degrees_of_freedom",
    "actuation_analysis",
    "check_minimal_coordinates",
    "random_configurations",
    "null_space_basis",
    "CANDIDATE_NAMES",
]

_RANK_TOL = 1e-9
#: Most random configurations drawn by one analysis.
MAX_SAMPLES = 10_000
#: Names a candidate coordinate may have: a dependent coordinate, or the extension s.
CANDIDATE_NAMES: tuple[str, ...] = DEPENDENT_COORDS + ("s",)


def _model(model: DependentModel | None) -> DependentModel:
    if model is None:
        return DependentModel()
    if not isinstance(model, DependentModel):
        raise TypeError(f"model must be a DependentModel, got {type(model).__name__}")
    return model


def _check_samples(n_samples) -> int:
    return as_int(n_samples, "n_samples", low=1, high=MAX_SAMPLES)


def _rank(A: np.ndarray, tol: float = _RANK_TOL) -> int:
    """Numerical rank of A with rows scaled to unit norm (mixed units)."""
    norms = np.linalg.norm(A, axis=-1, keepdims=True)
    B = A / np.where(norms > 0, norms, 1.0)
    sv = np.linalg.svd(B, compute_uv=False)
    return int(np.sum(sv > tol * max(sv[0], 1.0))) if sv.size else 0


def random_configurations(model: DependentModel | None = None, n_samples: int = 8,
                          seed: int = 0) -> np.ndarray:
    """Random consistent configurations (n_samples, 9) on the constraint manifold.

    Parameters
    ----------
    model : DependentModel, optional
        The model (default parameters if omitted).
    n_samples : int, optional
        Number of configurations.
    seed : int, optional
        Random seed, >= 0.

    Returns
    -------
    numpy.ndarray
        Dependent coordinates with ``h(q) = 0``: y1 in [-2, 2] m, th1 in [-0.5, 0.5],
        th2 in [-pi, pi], s in [5, 35] m, uniformly.
    """
    model = _model(model)
    n_samples = _check_samples(n_samples)
    rng = np.random.default_rng(as_int(seed, "seed", low=0))
    lo = np.array([-2.0, -0.5, -np.pi, 5.0])
    hi = np.array([2.0, 0.5, np.pi, 35.0])
    qr = lo + (hi - lo) * rng.random((n_samples, 4))
    return model.from_reduced(qr)[:, :9]


def _candidate_gradients(model: DependentModel, q: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Rows d z_i / d q (k, 9) of candidate coordinates at one configuration."""
    R = model.reduced_jacobian(q)  # rows y1, th1, th2, s
    rows = []
    for n in names:
        if n == "s":
            rows.append(R[3])
        else:
            e = np.zeros(9)
            e[DEPENDENT_COORDS.index(n)] = 1.0
            rows.append(e)
    return np.array(rows).reshape(len(names), 9)


# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class DofResult:
    """Degrees of freedom from the constraint Jacobian.

    Attributes
    ----------
    n_coords : int
        Dependent coordinates (9).
    n_constraints : int
        Constraint equations (5).
    ranks : tuple of int
        ``rank W^T(q)`` at each sampled configuration.
    dof : int
        ``n_coords - max(ranks)``.
    gruebler : int
        Grübler's count ``3 N_bodies - N_constraints``.
    independent : bool
        True if the constraints are independent everywhere sampled (rank = 5).
    """

    n_coords: int
    n_constraints: int
    ranks: tuple[int, ...]
    dof: int
    gruebler: int
    independent: bool


def degrees_of_freedom(model: DependentModel | None = None, n_samples: int = 8,
                       seed: int = 0) -> DofResult:
    """Number of degrees of freedom, ``9 - rank W^T(q)`` at random configurations.

    Parameters
    ----------
    model : DependentModel, optional
        The model (default parameters if omitted).
    n_samples : int, optional
        Number of random configurations on the constraint manifold.
    seed : int, optional
        Random seed, >= 0.

    Returns
    -------
    DofResult
        ``dof`` is 4 for the crane.
    """
    model = _model(model)
    Q = random_configurations(model, n_samples, seed)
    Wt = model.constraint_jacobian(Q)
    ranks = tuple(_rank(W) for W in Wt)
    n_c = Wt.shape[1]
    return DofResult(n_coords=9, n_constraints=n_c, ranks=ranks, dof=9 - max(ranks),
                     gruebler=3 * 3 - n_c, independent=min(ranks) == n_c)


# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ActuationResult:
    """Actuation of the crane in minimal coordinates (section 1.8).

    Attributes
    ----------
    n : int
        Degrees of freedom.
    actuators : tuple of str
        Inputs that are control inputs (M, F).
    disturbances : tuple of str
        Inputs that are not controllable (the wave forces Fw1, Fw2).
    p : int
        Rank of the actuators' generalized forces in minimal coordinates (2).
    rank_all_inputs : int
        The same rank with the disturbances included.
    underactuated : bool
        ``p < n``.
    """

    n: int
    actuators: tuple[str, ...]
    disturbances: tuple[str, ...]
    p: int
    rank_all_inputs: int
    underactuated: bool

    def summary(self) -> str:
        """One line: ``p = 2 < n = 4: underactuated (disturbances: Fw1, Fw2)``."""
        rel = "<" if self.p < self.n else "="
        kind = "underactuated" if self.underactuated else "fully actuated"
        return (f"p = {self.p} {rel} n = {self.n}: {kind} (actuators: "
                f"{', '.join(self.actuators)}; disturbances: {', '.join(self.disturbances)})")


def null_space_basis(model: DependentModel, q_reduced) -> np.ndarray:
    """``T(q) = d q_dep / d (y1, th1, th2, s)``, shape (..., 9, 4): ``qdot = T qd_red``.

    Its columns span the null space of ``W^T`` (the admissible velocities).

    Parameters
    ----------
    model : DependentModel
        The model.
    q_reduced : array_like, shape (..., 4)
        Reduced coordinates.

    Returns
    -------
    numpy.ndarray
    """
    q_reduced = np.asarray(q_reduced, dtype=float)
    cols = [model.from_reduced(q_reduced, np.broadcast_to(e, q_reduced.shape))[..., 9:]
            for e in np.eye(4)]
    return np.stack(cols, axis=-1)


def actuation_analysis(model: DependentModel | None = None,
                       disturbances: Sequence[str] = ("Fw1", "Fw2"),
                       n_samples: int = 8, seed: int = 0) -> ActuationResult:
    """Count the independent actuators and decide whether the crane is underactuated.

    The generalized forces of the inputs in minimal coordinates are
    ``T(q)^T S(q)`` (virtual work, T from :func:`null_space_basis`); ``p`` is the rank
    of its actuator columns at random configurations.

    Parameters
    ----------
    model : DependentModel, optional
        The model (default parameters if omitted).
    disturbances : sequence of str, optional
        Inputs that are disturbances, not actuators (default: the wave forces).
    n_samples : int, optional
        Number of random configurations.
    seed : int, optional
        Random seed, >= 0.

    Returns
    -------
    ActuationResult
        ``p = 2``, ``n = 4``, underactuated, disturbances ``Fw1, Fw2`` for the crane.
    """
    model = _model(model)
    dist = tuple(check_names(list(disturbances), INPUTS, "input"))
    act = tuple(n for n in INPUTS if n not in dist)
    dof = degrees_of_freedom(model, n_samples, seed).dof
    rng = np.random.default_rng(as_int(seed, "seed", low=0))
    lo = np.array([-2.0, -0.5, -np.pi, 5.0])
    hi = np.array([2.0, 0.5, np.pi, 35.0])
    qr = lo + (hi - lo) * rng.random((_check_samples(n_samples), 4))
    T = null_space_basis(model, qr)
    S = model.input_matrix(model.from_reduced(qr)[:, :9])
    Sr = np.einsum("tij,tik->tjk", T, S)  # (t, 4, 4): reduced generalized forces
    idx = [INPUTS.index(n) for n in act]
    p = max(_rank(Sr[k][:, idx].T) for k in range(len(qr))) if idx else 0
    p_all = max(_rank(Sr[k].T) for k in range(len(qr)))
    return ActuationResult(n=dof, actuators=act, disturbances=dist, p=p, rank_all_inputs=p_all,
                           underactuated=p < dof)


# ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class MinimalCoordinateCheck:
    """Verdict on a proposed set of minimal coordinates.

    Attributes
    ----------
    coords : tuple of str
        The proposed coordinates.
    valid : bool
        True if they are as many as the degrees of freedom and, with ``h(q) = 0``,
        determine q locally (full-rank Jacobian of ``[h; z]``) at the sampled
        configurations.
    dof : int
        Degrees of freedom.
    rank : int
        Generic rank of ``d[h; z]/dq`` (9 when valid).
    unrecoverable : tuple of str
        Reduced coordinates ``(y1, th1, th2, s)`` whose gradient lies outside the row
        space of ``d[h; z]/dq``: they cannot be recovered from ``z``.
    relation : dict
        For an invalid set of ``dof`` coordinates: the coefficients ``c`` of the
        implicit relation ``sum c_i dz_i = 0`` on the manifold (normalized), i.e. the
        coordinates that are not independent. Empty otherwise.
    message : str
        A sentence saying why.
    """

    coords: tuple[str, ...]
    valid: bool
    dof: int
    rank: int
    unrecoverable: tuple[str, ...]
    relation: dict
    message: str


def check_minimal_coordinates(coords: Sequence[str], model: DependentModel | None = None,
                              n_samples: int = 8, seed: int = 0) -> MinimalCoordinateCheck:
    """Is ``coords`` a valid set of minimal coordinates? If not, what is missing?

    Parameters
    ----------
    coords : sequence of str
        Proposed coordinates, each a dependent coordinate (``x1 .. th3``) or ``s``.
    model : DependentModel, optional
        The model (default parameters if omitted).
    n_samples : int, optional
        Number of random configurations on the manifold.
    seed : int, optional
        Random seed, >= 0.

    Returns
    -------
    MinimalCoordinateCheck

    Raises
    ------
    ValueError
        For an unknown or repeated coordinate name.

    Examples
    --------
    >>> check_minimal_coordinates(["y1", "th1", "y2", "th3"]).unrecoverable
    ('s',)
    >>> check_minimal_coordinates(["y1", "th1", "th2", "s"]).valid
    True
    """
    model = _model(model)
    coords = tuple(check_names(list(coords), CANDIDATE_NAMES, "coordinate"))
    if len(set(coords)) != len(coords):
        raise ValueError(f"coords has repeated names: {list(coords)}")
    dof = degrees_of_freedom(model, n_samples, seed).dof
    Q = random_configurations(model, n_samples, seed)
    Wt = model.constraint_jacobian(Q)
    R = model.reduced_jacobian(Q)
    best = None
    for k in range(Q.shape[0]):
        G = np.vstack([Wt[k], _candidate_gradients(model, Q[k], coords)])
        r = _rank(G)
        if best is None or r > best[0]:
            best = (r, k, G)
    rank, k, G = best
    # which reduced coordinates lie outside the row space of G (scaled rows)?
    norms = np.linalg.norm(G, axis=1, keepdims=True)
    Gn = G / np.where(norms > 0, norms, 1.0)
    unrec = []
    for j, name in enumerate(COORDS):
        g = R[k, j]
        c, *_ = np.linalg.lstsq(Gn.T, g, rcond=None)
        if np.linalg.norm(Gn.T @ c - g) > 1e-7 * np.linalg.norm(g):
            unrec.append(name)
    relation: dict = {}
    if rank < 9 and len(coords) == dof:
        # Z = dz/dq T: candidates against (y1, th1, th2, s); its left null vector is the
        # implicit relation between the candidates on the manifold
        qr = model.to_reduced(np.concatenate([Q[k], np.zeros(9)]))[:4]
        T = null_space_basis(model, qr)
        Z = _candidate_gradients(model, Q[k], coords) @ T
        U, sv, _ = np.linalg.svd(Z)
        c = U[:, -1]
        c = c / c[np.argmax(np.abs(c))]
        relation = {n: float(v) for n, v in zip(coords, c, strict=True) if abs(v) > 1e-9}
    valid = rank == 9 and len(coords) == dof
    if valid:
        msg = (f"valid: with h(q) = 0, ({', '.join(coords)}) determine all 9 coordinates "
               f"(rank of d[h; z]/dq = 9, {dof} coordinates for {dof} DOF)")
    else:
        parts = []
        if len(coords) != dof:
            parts.append(f"{len(coords)} coordinates for {dof} degrees of freedom")
        if rank < 9:
            parts.append(f"rank of d[h; z]/dq is {rank} < 9")
        if unrec:
            parts.append(f"cannot recover {', '.join(unrec)}")
        if relation:
            parts.append("the proposed coordinates are tied by a relation in "
                         f"{', '.join(relation)}")
        msg = "invalid: " + "; ".join(parts)
    return MinimalCoordinateCheck(coords=coords, valid=valid, dof=dof, rank=rank,
                                  unrecoverable=tuple(unrec), relation=relation, message=msg)
