"""State observers: the Kalman-Bucy filter and the Luenberger observer.

Both estimate the state of ``dx = A x + B u + G w``, ``y = C x + D u + v`` with

.. math::

    \\dot{\\hat x} = A \\hat x + B u + L (y - C \\hat x - D u),

so the estimation error obeys ``de = (A - L C) e + G w - L v``.

**Filter or predictor?** In continuous time there is a single form: the Kalman-Bucy
filter above, with ``L = P C^T R_n^-1`` and ``P`` the stabilizing solution of
``A P + P A^T - P C^T R_n^-1 C P + G Q_n G^T = 0`` (the steady-state error
covariance). The filter/predictor distinction (``x[k|k]`` with gain
``P C^T (C P C^T + R)^-1`` against ``x[k+1|k]`` with ``A`` times it) only arises for
sampled measurements, i.e. for :func:`control.dlqe` on a discretized model; it is
not offered here.

The disturbance matrix is explicit: ``G`` is made of the columns of B of the wave
forces (``disturbances=("Fw1", "Fw2")``), so ``Q_n`` is the intensity of the wave
forces in N^2 s, not a covariance on the states.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from crane_lti.checks import as_float, check_names
from crane_lti.controllers._plant import (
    POINT_DEVIATION,
    Plant,
    as_plant,
    check_deviations,
    fmt_eigs,
    matrix_rank,
    max_deviation,
    sort_eigs,
    weight,
)
from crane_lti.controllers.statefeedback import (
    ACTUATORS,
    check_poles,
    match_error,
    riccati_residual,
)
from crane_lti.errors import ConvergenceError

__all__ = ["Observer", "kalman", "luenberger", "DEFAULT_MEASUREMENTS", "DISTURBANCES",
           "measurement_noise"]

#: Default measured outputs: heave, pitch and luffing angle.
DEFAULT_MEASUREMENTS: tuple[str, ...] = ("y1", "th1", "th2")
#: The disturbance inputs of the crane (wave forces).
DISTURBANCES: tuple[str, ...] = ("Fw1", "Fw2")


def measurement_noise(name: str) -> float:
    """Default measurement noise standard deviation of an output (SI, per sqrt(Hz)).

    1e-3 rad for angles (``th*``), 1e-3 rad/s for angular rates, 1e-2 m for lengths
    and point coordinates, 1e-2 m/s for their rates; 1 for unknown signals.

    Parameters
    ----------
    name : str
        Output name.
    """
    if name.startswith("th"):
        return 1e-3
    if name in ("y1", "s", "y1_dot", "s_dot") or max_deviation(name) == POINT_DEVIATION:
        return 1e-2
    return 1.0


@dataclass(frozen=True, repr=False, eq=False)
class Observer:
    """An observer gain ``L`` with names; unpacks like :func:`control.lqe`.

    ``L, P, E = kalman(...)``.

    Attributes
    ----------
    L : numpy.ndarray, shape (n, p)
        Observer gain in SI units; rows are ``states``, columns ``outputs``.
    states : tuple of str
        States.
    outputs : tuple of str
        Measured outputs.
    C : numpy.ndarray, shape (p, n)
        Output matrix of the measurements.
    D : numpy.ndarray, shape (p, m_all)
        Feedthrough of the measurements from all plant inputs.
    eigenvalues : numpy.ndarray
        Eigenvalues of ``A - L C`` (error dynamics), sorted by real part, descending.
    P : numpy.ndarray or None
        Steady-state error covariance (Kalman), None for a Luenberger observer.
    G : numpy.ndarray or None
        Disturbance input matrix (Kalman): columns of B of ``disturbances``.
    Qn, Rn : numpy.ndarray or None
        Process (disturbance) and measurement noise intensities (Kalman).
    disturbances : tuple of str
        Inputs treated as process noise (Kalman), else empty.
    method : str
        ``"kalman"`` or ``"luenberger"``.
    form : str
        ``"continuous"``: the Kalman-Bucy filter (no filter/predictor split).
    plant : Plant
        The plant it was designed for.
    info : dict
        Details (observability rank, Riccati residual).
    """

    L: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    C: np.ndarray
    D: np.ndarray
    eigenvalues: np.ndarray
    P: np.ndarray | None
    G: np.ndarray | None
    Qn: np.ndarray | None
    Rn: np.ndarray | None
    disturbances: tuple[str, ...]
    method: str
    form: str
    plant: Plant
    info: dict = field(default_factory=dict)

    def __iter__(self):
        """Unpack as ``(L, P, eigenvalues)`` like :func:`control.lqe`."""
        return iter((self.L, self.P, self.eigenvalues))

    def __repr__(self) -> str:
        return (f"Observer({self.method}, outputs={self.outputs}, "
                f"max Re(eig)={self.eigenvalues.real.max():.4g})")

    def estimator(
        self, inputs: Sequence[str] | str | None = None, name: str = "estimator"
    ):
        """The observer as a named StateSpace from ``(u, y)`` to the estimate.

        Parameters
        ----------
        inputs : str or sequence of str, optional
            Known plant inputs fed to the observer (default: the actuated inputs
            present, ``M`` and/or ``F``; the wave forces are unknown).
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
            Inputs: ``inputs`` then the measured ``outputs``; states and outputs
            ``<state>_hat`` (deviations from the operating state).
        """

        p = self.plant
        if inputs is None:
            inputs = [i for i in ACTUATORS if i in p.inputs and i not in self.disturbances]
        inputs = check_names(inputs, p.inputs, "input")
        cols = p.input_columns(inputs)
        A_o = p.A - self.L @ self.C
        B_o = np.hstack([p.B[:, cols] - self.L @ self.D[:, cols], self.L])
        hat = [s + "_hat" for s in self.states]
        return control.ss(
            A_o, B_o, np.eye(p.n), np.zeros((p.n, B_o.shape[1])), states=hat,
            inputs=list(inputs) + list(self.outputs), outputs=hat, name=name,
        )


def _outputs(plant: Plant, outputs) -> list[str]:
    outputs = check_names(outputs, plant.output_names, "output")
    if not outputs or len(set(outputs)) != len(outputs):
        raise ValueError(f"outputs must be distinct and non-empty, got {outputs}")
    return outputs


def _check_observable(As: np.ndarray, Cs: np.ndarray, outputs, rtol: float) -> int:

    n = As.shape[0]
    rank = matrix_rank(control.obsv(As, Cs), rtol)
    if rank < n:
        # PBH: which modes are not seen
        eigs = np.linalg.eigvals(As)
        scale = np.linalg.norm(np.vstack([As, Cs]), 2)
        bad = [lam for lam in eigs
               if np.linalg.svd(np.vstack([As - lam * np.eye(n), Cs]),
                                compute_uv=False)[-1] < 1e-7 * scale]
        raise ValueError(
            f"(A, C) is not observable from outputs {list(outputs)}: observability "
            f"matrix rank {rank} of {n}; unobservable mode(s) {fmt_eigs(bad)}; measure "
            "more or other outputs"
        )
    return rank


def kalman(
    lin,
    outputs: Sequence[str] | str = DEFAULT_MEASUREMENTS,
    disturbances: Sequence[str] | str = DISTURBANCES,
    Qn=None,
    Rn=None,
    *,
    max_states: Mapping[str, float] | None = None,
    rank_tol: float = 1e-9,
) -> Observer:
    """Steady-state Kalman-Bucy filter with an explicit disturbance matrix.

    ``G`` is the columns of the plant's B of ``disturbances`` (wave forces), and
    :func:`control.lqe` is called on the scaled plant (states by their maximum
    deviations, disturbances by ``sqrt(diag Qn)``, outputs by ``sqrt(diag Rn)``),
    which is exact; L and P are returned in SI units.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    outputs : str or sequence of str, optional
        Measured outputs (states or point coordinates), default ``y1, th1, th2``.
    disturbances : str or sequence of str, optional
        Plant inputs driven by white process noise, default ``Fw1, Fw2``.
    Qn : array_like, optional
        Intensity of the disturbances (q, q) or (q,) [N^2 s]: symmetric PSD. Default
        ``diag(max deviation^2)`` = (1e6 N)^2 s per wave force.
    Rn : array_like, optional
        Measurement noise intensity (p, p) or (p,): symmetric PD. Default
        ``diag(measurement_noise(output)^2)``.
    max_states : mapping, optional
        ``{state: max deviation}`` overriding the scaling defaults.
    rank_tol : float, optional
        Relative singular-value tolerance of the observability test, in (0, 1e-2].

    Returns
    -------
    Observer
        ``method="kalman"``, ``form="continuous"``; ``info["riccati_residual"]``
        is the relative residual of the filter Riccati equation (SI).

    Raises
    ------
    ValueError
        Unknown names, bad ``Qn`` / ``Rn``, or outputs from which the state is not
        observable (the message gives the rank).
    ConvergenceError
        If the Riccati solver fails.
    """

    plant = as_plant(lin)
    outputs = _outputs(plant, outputs)
    disturbances = check_names(disturbances, plant.inputs, "disturbance input")
    gcols = plant.input_columns(disturbances, "disturbance input")
    max_states = check_deviations(max_states, plant.states, "max_states")
    p, q = len(outputs), len(disturbances)
    if Qn is None:
        Qn = np.diag([max_deviation(d) ** 2 for d in disturbances])
    Qn = weight(Qn, q, "Qn", False, disturbances)
    if Rn is None:
        Rn = np.diag([measurement_noise(o) ** 2 for o in outputs])
    Rn = weight(Rn, p, "Rn", True, outputs)
    C = plant.C(outputs)
    D = plant.D(outputs)
    G = plant.B[:, gcols]
    Tx = plant.state_scale(max_states)
    Tw = np.sqrt(np.diag(Qn))
    Tw = np.where(Tw > 0, Tw, 1.0)
    Ty = np.sqrt(np.diag(Rn))
    As = plant.A * Tx[None, :] / Tx[:, None]
    Gs = G * Tw[None, :] / Tx[:, None]
    Cs = C * Tx[None, :] / Ty[:, None]
    Qns = Qn / np.outer(Tw, Tw)
    Rns = Rn / np.outer(Ty, Ty)
    rank_tol = as_float(rank_tol, "rank_tol", low=0.0, low_open=True, high=1e-2)
    rank = _check_observable(As, Cs, outputs, rank_tol)
    try:
        Ls, Ps, _ = control.lqe(As, Gs, Cs, Qns, Rns)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise ConvergenceError(f"kalman: the Riccati solver failed: {exc}") from exc
    L = Ls * Tx[:, None] / Ty[None, :]
    P = Ps * np.outer(Tx, Tx)
    eigs = sort_eigs(np.linalg.eigvals(plant.A - L @ C))
    if not eigs.real.max() < 0:
        raise ConvergenceError(f"kalman: error dynamics not stable: {fmt_eigs(eigs)}")

    # the filter Riccati equation is the regulator one for (A^T, C^T, G Qn G^T, Rn)
    res = riccati_residual(plant.A.T, C.T, G @ Qn @ G.T, Rn, P)
    return Observer(
        L=L, states=plant.states, outputs=tuple(outputs), C=C, D=D, eigenvalues=eigs, P=P,
        G=G, Qn=Qn, Rn=Rn, disturbances=tuple(disturbances), method="kalman",
        form="continuous", plant=plant,
        info={"observability_rank": rank, "riccati_residual": res},
    )


def luenberger(
    lin,
    outputs: Sequence[str] | str,
    poles,
    *,
    max_states: Mapping[str, float] | None = None,
    rank_tol: float = 1e-9,
) -> Observer:
    """Luenberger observer placing the eigenvalues of ``A - L C``, by duality.

    ``L^T`` is the gain :func:`control.place` computes for ``(A^T, C^T)`` (on the
    scaled plant, outputs scaled by :func:`measurement_noise`).

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    outputs : str or sequence of str
        Measured outputs.
    poles : array_like, shape (n,)
        Desired error-dynamics eigenvalues (conjugate pairs, negative real parts).
    max_states : mapping, optional
        ``{state: max deviation}`` overriding the scaling defaults.
    rank_tol : float, optional
        Relative singular-value tolerance of the observability test, in (0, 1e-2].

    Returns
    -------
    Observer
        ``method="luenberger"``; ``P``, ``G``, ``Qn``, ``Rn`` are None.

    Raises
    ------
    ValueError
        Unknown names, bad poles, unobservable outputs (the message gives the rank).
    ConvergenceError
        If the achieved eigenvalues differ from the requested ones.
    """

    plant = as_plant(lin)
    outputs = _outputs(plant, outputs)
    max_states = check_deviations(max_states, plant.states, "max_states")
    p = check_poles(poles, plant.n)
    if np.any(p.real >= 0):
        raise ValueError(f"poles must have negative real parts, got {fmt_eigs(p[p.real >= 0])}")
    C = plant.C(outputs)
    Tx = plant.state_scale(max_states)
    Ty = np.array([measurement_noise(o) for o in outputs])
    As = plant.A * Tx[None, :] / Tx[:, None]
    Cs = C * Tx[None, :] / Ty[:, None]
    rank_tol = as_float(rank_tol, "rank_tol", low=0.0, low_open=True, high=1e-2)
    rank = _check_observable(As, Cs, outputs, rank_tol)
    try:
        Ls = np.asarray(control.place(As.T, Cs.T, p)).T
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"luenberger: control.place rejected the poles: {exc}") from exc
    L = Ls * Tx[:, None] / Ty[None, :]
    eigs = sort_eigs(np.linalg.eigvals(plant.A - L @ C))
    err = match_error(eigs, p)
    if err > 1e-6:
        raise ConvergenceError(f"luenberger: achieved {fmt_eigs(eigs)} for requested "
                               f"{fmt_eigs(p)} (relative error {err:.2e})")
    return Observer(
        L=L, states=plant.states, outputs=tuple(outputs), C=C, D=plant.D(outputs),
        eigenvalues=eigs, P=None, G=None, Qn=None, Rn=None, disturbances=(),
        method="luenberger", form="continuous", plant=plant,
        info={"observability_rank": rank, "placement_error": err},
    )
