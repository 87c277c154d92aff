"""State feedback ``u = u0 - K (x - x0)``: LQR and pole placement.

:func:`lqr` solves the continuous algebraic Riccati equation with
:func:`control.lqr` (no solver of our own) on the scaled plant and returns a
:class:`StateFeedback` with the gain in SI units, named by inputs (rows) and states
(columns), the Riccati solution, the closed-loop eigenvalues and the closed loop as a
named :class:`control.StateSpace`. :func:`place_poles` wraps :func:`control.place`
with checks on the requested poles.

Default weights follow Bryson's rule: ``Q = diag(1 / x_max^2)``,
``R = diag(1 / u_max^2)`` with the maximum deviations of
:data:`crane_lti.controllers.MAX_DEVIATION` (y1 0.5 m, th1 0.02 rad, th2 0.05 rad,
s 0.5 m, the same per second for the rates; M 2e7 N m, F 1e6 N), overridable with
``max_states`` / ``max_inputs``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from crane_lti.checks import as_bool, check_names
from crane_lti.controllers._plant import (
    Plant,
    active_inputs,
    as_plant,
    check_deviations,
    fmt_eigs,
    sort_eigs,
    uncontrollable_modes,
    weight,
)
from crane_lti.errors import ConvergenceError

__all__ = ["StateFeedback", "lqr", "place_poles", "riccati_residual", "ACTUATORS"]

#: The actuated inputs of the crane; the wave forces Fw1, Fw2 are disturbances.
ACTUATORS: tuple[str, ...] = ("M", "F")


@dataclass(frozen=True, repr=False, eq=False)
class StateFeedback:
    """A static state feedback ``u = u0 - K (x - x0)`` on a linear plant.

    Unpacks like :func:`control.lqr`: ``K, P, E = lqr(...)``.

    Attributes
    ----------
    K : numpy.ndarray, shape (m, n)
        Gain in SI units; rows are ``inputs``, columns ``states``.
    inputs : tuple of str
        Actuated inputs (rows of K).
    states : tuple of str
        States (columns of K).
    eigenvalues : numpy.ndarray
        Eigenvalues of ``A - B_u K``, sorted by real part, descending.
    P : numpy.ndarray or None
        Riccati solution (``lqr``) or Lyapunov matrix (LMI designs), SI units.
    Q, R : numpy.ndarray or None
        Weights used (``lqr``).
    method : str
        ``"lqr"``, ``"place"``, ``"lmi-decay"`` or ``"hinf"``.
    plant : Plant
        The plant it was designed for (A, B of all inputs, names, operating point).
    info : dict
        Solver details (e.g. status, solve time, gain bound).
    """

    K: np.ndarray
    inputs: tuple[str, ...]
    states: tuple[str, ...]
    eigenvalues: np.ndarray
    P: np.ndarray | None
    Q: np.ndarray | None
    R: np.ndarray | None
    method: str
    plant: Plant
    info: dict = field(default_factory=dict)

    def __iter__(self):
        """Unpack as ``(K, P, eigenvalues)`` like :func:`control.lqr`."""
        return iter((self.K, self.P, self.eigenvalues))

    def __repr__(self) -> str:
        return (f"StateFeedback({self.method}, inputs={self.inputs}, "
                f"max Re(eig)={self.eigenvalues.real.max():.4g})")

    @property
    def B_u(self) -> np.ndarray:
        """Columns of the plant's B of the actuated inputs, (n, m)."""
        return self.plant.B[:, self.plant.input_columns(self.inputs)]

    @property
    def A_cl(self) -> np.ndarray:
        """Closed-loop state matrix ``A - B_u K``."""
        return self.plant.A - self.B_u @ self.K

    @property
    def x0(self) -> np.ndarray:
        """Operating state the feedback regulates to."""
        return self.plant.x0

    @property
    def u0(self) -> np.ndarray:
        """Operating inputs (all plant inputs)."""
        return self.plant.u0

    def gain(self, input: str, state: str) -> float:
        """One gain entry by name, e.g. ``fb.gain("M", "th2")`` [SI].

        Parameters
        ----------
        input : str
            Row (an actuated input).
        state : str
            Column (a state).
        """
        check_names(input, self.inputs, "input")
        check_names(state, self.states, "state")
        return float(self.K[self.inputs.index(input), self.states.index(state)])

    def as_dict(self) -> dict:
        """``{input: {state: gain}}`` (JSON-able)."""
        return {i: {s: float(self.K[a, b]) for b, s in enumerate(self.states)}
                for a, i in enumerate(self.inputs)}

    def table(self) -> str:
        """The gain as a text table, inputs by states."""
        head = "input  " + " ".join(f"{s:>11s}" for s in self.states)
        rows = [f"{i:6s} " + " ".join(f"{v:11.4g}" for v in row)
                for i, row in zip(self.inputs, self.K, strict=True)]
        return "\n".join([head, *rows])

    def control(self, x) -> np.ndarray:
        """Absolute inputs (all plant inputs) ``u0 + E (-K (x - x0))``, batched.

        Parameters
        ----------
        x : array_like, shape (..., n)
            States.

        Returns
        -------
        numpy.ndarray, shape (..., m_all)
            Every plant input; the non-actuated ones stay at their operating value.
        """
        x = np.asarray(x, dtype=float)
        du = -(x - self.x0) @ self.K.T
        u = np.broadcast_to(self.u0, x.shape[:-1] + self.u0.shape).copy()
        u[..., self.plant.input_columns(self.inputs)] += du
        return u

    def to_iosys(self, name: str = "state_feedback"):
        """The feedback in absolute signals as a static :class:`control.NonlinearIOSystem`.

        ``u = u0 - K (x - x0)``: inputs named like the states, outputs like the actuated
        inputs, so :func:`control.interconnect` closes it by signal name with the
        nonlinear crane, ``CraneModel.to_iosys()`` (whose outputs are its states), in
        the crane's own absolute states and inputs (docs/guide.md).

        Parameters
        ----------
        name : str, optional
            System name.

        Returns
        -------
        control.NonlinearIOSystem
            No states; inputs :attr:`states`, outputs :attr:`inputs`.
        """
        K = self.K.copy()
        x0 = self.x0.copy()
        u0 = self.u0[self.plant.input_columns(self.inputs)].copy()

        def outfcn(t, x, u, params):
            return u0 - K @ (np.asarray(u, dtype=float) - x0)

        return control.nlsys(None, outfcn, inputs=list(self.states), outputs=list(self.inputs),
                             name=name)

    def closed_loop(
        self,
        disturbances: Sequence[str] | str | None = None,
        outputs: Sequence[str] | str | None = None,
        name: str = "closed_loop",
    ):
        """The closed loop ``dx = (A - B_u K) x + B_d d`` as a named StateSpace.

        Parameters
        ----------
        disturbances : str or sequence of str, optional
            Plant inputs kept as closed-loop inputs (default: every input that is not
            actuated, e.g. ``Fw1, Fw2``; if none is left, the actuated inputs as
            additive input disturbances ``u = -K x + d``).
        outputs : str or sequence of str, optional
            Plant outputs (states, point coordinates such as ``yP``) followed, by
            default, by the actuated inputs ``u = -K x`` (outputs named like them).
            Default: the states and the actuated inputs.
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
            States named like the plant's; deviation variables around ``x0``.
        """

        p = self.plant
        if disturbances is None:
            disturbances = [i for i in p.inputs if i not in self.inputs] or list(self.inputs)
        disturbances = check_names(disturbances, p.inputs, "disturbance input")
        cols = p.input_columns(disturbances, "disturbance input")
        if outputs is None:
            outputs = list(self.states) + list(self.inputs)
        outputs = check_names(outputs, tuple(p.output_names) + self.inputs, "output")
        ucols = p.input_columns(self.inputs)
        rows_C, rows_D = [], []
        for o in outputs:
            if o in p.output_names:
                Dall = p.D([o])
                rows_C.append(p.C([o])[0] - Dall[0, ucols] @ self.K)
                rows_D.append(Dall[0, cols])
            else:
                k = self.inputs.index(o)
                rows_C.append(-self.K[k])
                rows_D.append(np.array([1.0 if d == o else 0.0 for d in disturbances]))
        return control.ss(
            self.A_cl, p.B[:, cols], np.array(rows_C), np.array(rows_D),
            states=list(self.states), inputs=list(disturbances), outputs=list(outputs),
            name=name,
        )


def riccati_residual(A, B, Q, R, P, N=None) -> float:
    """Relative residual of ``A^T P + P A - (P B + N) R^-1 (B^T P + N^T) + Q = 0``.

    The norm of the residual divided by the largest norm of its four terms.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        State weight.
    R : array_like, shape (m, m)
        Input weight.
    P : array_like, shape (n, n)
        Candidate solution.
    N : array_like, shape (n, m), optional
        Cross weight (default zero).
    """
    def terms(A, B, Q, R, P, N):
        PBN = P @ B + N
        return [A.T @ P, P @ A, -PBN @ np.linalg.solve(R, PBN.T), Q]

    return relative_residual(terms, A, B, Q, R, P, N)


def relative_residual(terms, A, B, Q, R, P, N=None) -> float:
    """``||sum(terms)|| / max ||term||`` of a Riccati equation given by ``terms(A, .., N)``.

    The matrices are taken as float arrays; ``N`` None is a zero cross weight.
    """
    A, B, Q, R, P = (np.asarray(v, dtype=float) for v in (A, B, Q, R, P))
    N = np.zeros(B.shape) if N is None else np.asarray(N, dtype=float)
    parts = terms(A, B, Q, R, P, N)
    scale = max(np.linalg.norm(t) for t in parts)
    return float(np.linalg.norm(sum(parts)) / scale)


def scaled(plant: Plant, inputs: list[str], max_states, max_inputs):
    Tx = plant.state_scale(max_states)
    Tu = plant.input_scale(inputs, max_inputs)
    cols = plant.input_columns(inputs)
    As = plant.A * Tx[None, :] / Tx[:, None]
    Bs = plant.B[:, cols] * Tu[None, :] / Tx[:, None]
    return Tx, Tu, As, Bs


def closed_loop_eigs(plant, inputs, K: np.ndarray) -> np.ndarray:
    """Sorted eigenvalues of ``A - B_u K`` (SI gain ``K`` on the actuated ``inputs``).

    ``plant`` is a :class:`Plant` or a sampled plant (``A``, ``B``, ``input_columns``).
    """
    Bu = plant.B[:, plant.input_columns(inputs)]
    return sort_eigs(np.linalg.eigvals(plant.A - Bu @ K))


def unscale_gain(plant, inputs, Ks: np.ndarray, Tx: np.ndarray, Tu: np.ndarray):
    """The SI gain of a gain ``Ks`` in scaled units, and its closed-loop eigenvalues."""
    K = Ks * Tu[:, None] / Tx[None, :]
    return K, closed_loop_eigs(plant, inputs, K)


def scale_info(states, inputs, Tx: np.ndarray, Tu: np.ndarray) -> dict:
    """``state_scale`` and ``input_scale`` entries of a design's ``info``."""
    return {"state_scale": dict(zip(states, Tx.tolist(), strict=True)),
            "input_scale": dict(zip(inputs, Tu.tolist(), strict=True))}


def check_stabilizable(As, Bs, inputs, full: bool) -> None:
    bad = uncontrollable_modes(As, Bs)
    if full and bad.size:
        raise ValueError(
            f"(A, B) is not controllable from inputs {inputs}: PBH rank drops at "
            f"{bad.size} eigenvalue(s) {fmt_eigs(bad)} (rank {As.shape[0] - bad.size} of "
            f"{As.shape[0]}); these modes cannot be moved"
        )
    unstable = bad[bad.real >= -1e-12 * max(1.0, np.abs(np.linalg.eigvals(As)).max())]
    if unstable.size:
        raise ValueError(
            f"(A, B) is not stabilizable from inputs {inputs}: mode(s) {fmt_eigs(unstable)} "
            "are uncontrollable and not asymptotically stable"
        )


def lqr(
    lin,
    inputs: Sequence[str] | str | None = None,
    Q=None,
    R=None,
    *,
    N=None,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
) -> StateFeedback:
    """Continuous-time LQR ``min int x^T Q x + u^T R u + 2 x^T N u dt``.

    The Riccati equation is solved by :func:`control.lqr` on the plant scaled by the
    maximum deviations (``x = T_x x_s``, ``u = T_u u_s``), which is exact and keeps
    the solver's numbers of order one; gain and Riccati solution are returned in SI.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant (a StateSpace needs named states and inputs).
    inputs : str or sequence of str, optional
        Actuated inputs. Default: those of ``M, F`` that act on the plant (with the
        telescope locked F has a zero column of B and is dropped); for a StateSpace
        with neither, all its inputs. An input asked for explicitly that has no
        effect raises ``ValueError``.
    Q : array_like, shape (n, n) or (n,), optional
        State weight, symmetric positive semidefinite (SI). Default: Bryson's rule.
    R : array_like, shape (m, m) or (m,), optional
        Input weight, symmetric positive definite (SI). Default: Bryson's rule.
    N : array_like, shape (n, m), optional
        Cross weight (default zero).
    max_states : mapping, optional
        ``{state: max deviation}`` overriding :data:`MAX_DEVIATION` for Bryson's rule
        and the scaling.
    max_inputs : mapping, optional
        ``{input: max value}``, likewise.

    Returns
    -------
    StateFeedback
        ``method="lqr"``; ``info["riccati_residual"]`` is the relative residual of
        the Riccati equation in SI units.

    Raises
    ------
    ValueError
        Unknown names, inputs with no effect, bad weights (the message names the
        argument), or a plant that is not stabilizable from the inputs.
    ConvergenceError
        If the Riccati solver fails.

    Examples
    --------
    >>> import crane_lti as cl
    >>> from crane_lti.controllers import lqr
    >>> model = cl.CraneModel(lock_s=20.0)
    >>> lin = cl.linearize(model, cl.solve_equilibrium(model, [-0.008, -0.058, -0.029]))
    >>> fb = lqr(lin)                          # M only: F does nothing with s locked
    >>> fb.inputs, bool(fb.eigenvalues.real.max() < 0)
    (('M',), True)
    """

    plant = as_plant(lin)
    names = active_inputs(plant, inputs, ACTUATORS)
    max_states = check_deviations(max_states, plant.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    n, m = plant.n, len(names)
    Tx, Tu, As, Bs = scaled(plant, names, max_states, max_inputs)
    Q = np.diag(1.0 / Tx**2) if Q is None else weight(Q, n, "Q", False, plant.states)
    R = np.diag(1.0 / Tu**2) if R is None else weight(R, m, "R", True, names)
    if N is None:
        N = np.zeros((n, m))
    N = np.asarray(N, dtype=float)
    if N.shape != (n, m) or not np.all(np.isfinite(N)):
        raise ValueError(f"N must be a finite ({n}, {m}) matrix, got shape {N.shape}")
    check_stabilizable(As, Bs, names, full=False)
    Qs = Q * np.outer(Tx, Tx)
    Rs = R * np.outer(Tu, Tu)
    Ns = N * np.outer(Tx, Tu)
    try:
        Ks, Ps, _ = control.lqr(As, Bs, Qs, Rs, Ns)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise ConvergenceError(f"lqr: the Riccati solver failed: {exc}") from exc
    K, eigs = unscale_gain(plant, names, Ks, Tx, Tu)
    P = Ps / np.outer(Tx, Tx)
    if not eigs.real.max() < 0:
        raise ConvergenceError(f"lqr: closed loop not stable, eigenvalues {fmt_eigs(eigs)}")
    Bu = plant.B[:, plant.input_columns(names)]
    info = {
        "riccati_residual": riccati_residual(plant.A, Bu, Q, R, P, N),
        **scale_info(plant.states, names, Tx, Tu),
        "N": N,
    }
    return StateFeedback(K=K, inputs=tuple(names), states=plant.states, eigenvalues=eigs,
                         P=P, Q=Q, R=R, method="lqr", plant=plant, info=info)


def check_poles(poles, n: int, what: str = "poles") -> np.ndarray:
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if p.ndim != 1 or p.size != n:
        raise ValueError(f"{what} must be {n} values (one per state), got {p.size}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} must be finite, got {p}")
    cplx = p[np.abs(p.imag) > 1e-12 * np.maximum(1.0, np.abs(p))]
    for z in cplx:
        if np.min(np.abs(cplx - np.conj(z))) > 1e-9 * max(1.0, abs(z)):
            raise ValueError(f"{what} must come in complex-conjugate pairs; {z} has no conjugate")
    return p


def place_poles(
    lin,
    poles,
    inputs: Sequence[str] | str | None = None,
    *,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
    allow_unstable: bool = False,
) -> StateFeedback:
    """State feedback placing the closed-loop eigenvalues, via :func:`control.place`.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    poles : array_like, shape (n,)
        Desired eigenvalues of ``A - B_u K``: one per state, complex ones in conjugate
        pairs; a pole may be repeated at most ``len(inputs)`` times.
    inputs : str or sequence of str, optional
        Actuated inputs, as for :func:`lqr`.
    max_states, max_inputs : mapping, optional
        Scaling overrides (see :func:`lqr`); the gain does not depend on them.
    allow_unstable : bool, optional
        Accept poles with a non-negative real part (default: reject them).

    Returns
    -------
    StateFeedback
        ``method="place"``, ``P``, ``Q``, ``R`` are None;
        ``info["placement_error"]`` is the largest distance between requested and
        achieved eigenvalues, relative to their magnitude.

    Raises
    ------
    ValueError
        Wrong pole count, unpaired complex poles, unstable poles, uncontrollable
        plant (the message gives the rank), unknown names.
    ConvergenceError
        If the achieved eigenvalues differ from the requested ones by more than 1e-6
        (relative).
    """

    plant = as_plant(lin)
    names = active_inputs(plant, inputs, ACTUATORS)
    max_states = check_deviations(max_states, plant.states, "max_states")
    max_inputs = check_deviations(max_inputs, names, "max_inputs")
    allow_unstable = as_bool(allow_unstable, "allow_unstable")
    p = check_poles(poles, plant.n)
    if not allow_unstable and np.any(p.real >= 0):
        raise ValueError(f"poles must have negative real parts (allow_unstable=True to "
                         f"accept others), got {fmt_eigs(p[p.real >= 0])}")
    Tx, Tu, As, Bs = scaled(plant, names, max_states, max_inputs)
    check_stabilizable(As, Bs, names, full=True)
    try:
        Ks = np.asarray(control.place(As, Bs, p))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"place_poles: control.place rejected the poles: {exc}") from exc
    K, eigs = unscale_gain(plant, names, Ks, Tx, Tu)
    err = match_error(eigs, p)
    if err > 1e-6:
        raise ConvergenceError(f"place_poles: achieved {fmt_eigs(eigs)} for requested "
                               f"{fmt_eigs(p)} (relative error {err:.2e})")
    return StateFeedback(K=K, inputs=tuple(names), states=plant.states, eigenvalues=eigs,
                         P=None, Q=None, R=None, method="place", plant=plant,
                         info={"placement_error": err, "requested": sort_eigs(p)})


def match_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative distance of a greedy matching between two eigenvalue sets."""
    a = list(np.asarray(a, dtype=complex))
    err = 0.0
    for z in np.asarray(b, dtype=complex):
        k = int(np.argmin([abs(z - w) for w in a]))
        err = max(err, abs(z - a[k]) / max(1.0, abs(z)))
        a.pop(k)
    return err
