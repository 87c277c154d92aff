"""The MPC as a DiscreteController: :class:`MPC`, its :class:`MPCSolution`, and the
:class:`ClippedLinearController` it is compared with.

:class:`MPC` checks the design model, builds the QP once
(:class:`~crane_lti.controllers.mpc.problem.CondensedQP`) and its solver
(:class:`~crane_lti.controllers.mpc.solver.OSQPSolver`), and at every sample runs its
:class:`~crane_lti.controllers.mpc.estimator.FilterEstimator`, solves and returns the
first move; the options are an :class:`~crane_lti.controllers.mpc.settings.MPCSettings`.
The formulation is described in :mod:`crane_lti.controllers.mpc`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import fields

import numpy as np

from crane_lti.checks import as_array, as_float, as_int
from crane_lti.controllers._plant import weight
from crane_lti.controllers.mpc.estimator import FilterEstimator
from crane_lti.controllers.mpc.problem import (
    CondensedQP,
    MPCConstraints,
    input_scale,
    regulator_gain,
    terminal_weight,
)
from crane_lti.controllers.mpc.settings import MPCSettings
from crane_lti.controllers.mpc.shapes import matrix, vector
from crane_lti.controllers.mpc.solver import OSQPSolver, QPResult, failure_error
from crane_lti.controllers.protocol import LoopContext, check_context
from crane_lti.errors import ConvergenceError

__all__ = ["MPC", "MPCSolution", "ClippedLinearController"]

#: Keywords ``MPC()`` took before the options moved to :class:`MPCSettings`, with their
#: name there (the new names are refused too, with the same hint).
MOVED_KEYWORDS: dict[str, str] = {"N": "horizon",
                                  **{f.name: f.name for f in fields(MPCSettings)}}


def _moved_keywords_error(keywords: Mapping) -> TypeError:
    name = next(iter(keywords))
    if name in MOVED_KEYWORDS:
        return TypeError(f"MPC() got the keyword {name}: pass "
                         f"settings=MPCSettings({MOVED_KEYWORDS[name]}=...)")
    return TypeError(f"MPC() got an unexpected keyword argument {name!r}")


class MPCSolution:
    """One solve of the MPC's QP.

    Attributes
    ----------
    u : numpy.ndarray, shape (m,)
        First command (total, trim included): what is applied.
    plan : numpy.ndarray, shape (N, m)
        The planned commands (totals) over the horizon.
    slack : numpy.ndarray, shape (N, nz)
        Soft-constraint slack per step (zeros without soft constraints).
    predicted : numpy.ndarray, shape (N + 1, n)
        Predicted states (deviations), ``predicted[0]`` the initial state.
    status : str
        OSQP status (``"solved"`` on success; ``"fallback: <status>"`` if the safe
        fallback was used).
    iterations : int
        ADMM iterations.
    solve_time : float
        Wall time of the OSQP update and solve [s].
    cost : float
        Optimal cost (without the constant ``x_0^T Q x_0``), SI.
    """

    def __init__(self, u, plan, slack, predicted, status, iterations, solve_time, cost):
        self.u = u
        self.plan = plan
        self.slack = slack
        self.predicted = predicted
        self.status = status
        self.iterations = iterations
        self.solve_time = solve_time
        self.cost = cost

    def __repr__(self) -> str:
        return (f"MPCSolution(status={self.status!r}, u={self.u}, iterations="
                f"{self.iterations}, solve_time={1e3 * self.solve_time:.3f} ms)")


class MPC:
    """Constrained MPC with its own filter-form estimator (a DiscreteController).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Discrete state matrix of the design model (deviations).
    B : array_like, shape (n, m)
        Input matrix of the commands.
    Q : array_like, shape (n, n) or (n,)
        State weight (symmetric PSD; SI units of the model's states).
    R : array_like, shape (m, m) or (m,)
        Command weight (symmetric PD).
    Ts : float
        Sample period [s] (> 0).
    measured : sequence of str
        Names of the measured signals (rows of ``C``).
    commands : sequence of str
        Names of the commands (columns of ``B``).
    C : array_like, shape (ny, n)
        Measurement matrix of the estimator.
    L : array_like, shape (n, ny)
        Filter gain of the estimator.
    u_op : array_like, shape (m,)
        Commands at the operating point (trim), totals.
    y_op : array_like, shape (ny,)
        Measured signals at the operating point, totals.
    state_names : sequence of str, optional
        Names of the model states (default ``x0, x1, ...``).
    x_init : array_like, shape (n,), optional
        Estimator prediction at the first sample (default zero).
    settings : MPCSettings, optional
        Horizon, terminal weight, constraints, failure mode and solver options
        (default ``MPCSettings()``).
    **moved
        The options that moved to :class:`MPCSettings` (``N``, now ``horizon``, ``P``,
        ``u_min`` ...): a :class:`TypeError` names their new place.

    Attributes
    ----------
    settings : MPCSettings
        The options.
    constraints : MPCConstraints
        The constraints checked against the model (bounds as arrays of ``m`` entries).
    P : numpy.ndarray, shape (n, n)
        Terminal weight (the settings' or the Riccati solution).
    n_regulated : int
        Number of regulated (leading) states.
    lqr_gain : numpy.ndarray, shape (m, n_regulated)
        The unconstrained discrete LQR gain, ``du = -K x[:n_regulated]``.
    estimator : FilterEstimator
        The estimator.
    qp : CondensedQP
        The QP (built once).
    failures : int
        Samples that used the fallback since the last reset.
    last : MPCSolution or None
        The last solve.
    """

    def __init__(
        self,
        A,
        B,
        Q,
        R,
        *,
        Ts: float,
        measured: Sequence[str],
        commands: Sequence[str],
        C,
        L,
        u_op,
        y_op,
        state_names: Sequence[str] | None = None,
        x_init=None,
        settings: MPCSettings | None = None,
        **moved,
    ) -> None:
        if moved:
            raise _moved_keywords_error(moved)
        if settings is None:
            settings = MPCSettings()
        elif not isinstance(settings, MPCSettings):
            raise TypeError(f"settings must be an MPCSettings, got {type(settings).__name__}")
        self.settings = settings
        self._set_model(A, B, Ts, measured, commands, state_names)
        n, m = self.B.shape
        self.Q = weight(Q, n, "Q", False, self.state_names)
        self.R = weight(R, m, "R", True, self.commands)
        self.u_op = vector(u_op, "u_op", m, 0.0)
        self.constraints = MPCConstraints.from_settings(settings, n, m)
        self._set_weights()
        self.estimator = FilterEstimator(self.A, self.B, C, L, y_op, self.u_op, x_init)
        if self.estimator.C.shape[0] != len(self.measured):
            raise ValueError(f"measured must name the {self.estimator.C.shape[0]} rows of C, "
                             f"got {self.measured}")
        self.qp = CondensedQP(self.A, self.B, self.Q, self.R, self.P, N=settings.horizon,
                              Ts=self.Ts, u_op=self.u_op, Tu=self._Tu,
                              constraints=self.constraints)
        self._solver = OSQPSolver(self.qp, eps=settings.eps, max_iter=settings.max_iter)
        self.reset()

    def _set_model(self, A, B, Ts, measured, commands, state_names) -> None:
        self.A = as_array(A, "A", real=True)
        n = self.A.shape[0] if self.A.ndim == 2 else -1
        if self.A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {self.A.shape}")
        self.B = as_array(B, "B", real=True)
        if self.B.ndim != 2 or self.B.shape[0] != n:
            raise ValueError(f"B must have shape ({n}, m), got {self.B.shape}")
        m = self.B.shape[1]
        self.Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        self.measured = tuple(measured)
        self.commands = tuple(commands)
        if len(self.commands) != m:
            raise ValueError(f"commands must name the {m} columns of B, got {self.commands}")
        self.state_names = (tuple(f"x{i}" for i in range(n)) if state_names is None
                            else tuple(state_names))
        if len(self.state_names) != n:
            raise ValueError(f"state_names must have {n} names, got {len(self.state_names)}")

    def _set_weights(self) -> None:
        """Input scale, terminal weight and the discrete LQR gain."""
        s, c, n = self.settings, self.constraints, self.A.shape[0]
        self.n_regulated = n if s.n_regulated is None else as_int(s.n_regulated,
                                                                 "n_regulated", low=1, high=n)
        self._Tu = input_scale(c.u_min, c.u_max, self.R)
        if s.P is None:
            self.P = terminal_weight(self.A, self.B, self.Q, self.R, self._Tu,
                                     self.n_regulated)
        else:
            self.P = weight(s.P, n, "P", False, self.state_names)
        self.lqr_gain = regulator_gain(self.A, self.B, self.R, self.P, self._Tu,
                                       self.n_regulated)

    # ------------------------------------------------------------------ the QP
    def unconstrained_gain(self) -> np.ndarray:
        """Gain ``K_N`` of the unconstrained first move ``du_0 = -K_N x`` (all states).

        Equal to ``[lqr_gain, 0]`` with the default terminal weight and no disturbance
        states; with disturbance states its last columns are the feedforward of the
        predicted disturbance over the horizon.
        """
        return self.qp.unconstrained_gain()

    def solve(self, x, u_prev=None) -> MPCSolution:
        """Solve the QP from the state ``x`` (deviations).

        Parameters
        ----------
        x : array_like, shape (n,)
            Initial state (deviations from the operating point).
        u_prev : array_like, shape (m,), optional
            Command applied over the previous sample (totals), for the rate limits
            (default ``u_op``).

        Returns
        -------
        MPCSolution

        Raises
        ------
        InfeasibleError, ConvergenceError
            With ``on_failure="raise"``, if OSQP does not end ``solved``.
        """
        x = as_array(x, "x", real=True).reshape(-1)
        if x.shape != (self.A.shape[0],):
            raise ValueError(f"x must have {self.A.shape[0]} entries, got {x.shape}")
        u_prev = self.u_op if u_prev is None else vector(u_prev, "u_prev", len(self.u_op), 0)
        lo, hi = self.qp.bounds(x, u_prev)
        res = self._solver.solve(self.qp.linear_term(x), lo, hi)
        self.solve_times.append(res.solve_time)
        sol = self._solution(x, res) if res.solved else self._failure(x, res)
        self.last = sol
        return sol

    def _solution(self, x: np.ndarray, res: QPResult) -> MPCSolution:
        qp, c = self.qp, self.constraints
        plan = self.u_op[None, :] + qp.moves(res.v)
        # the solver's tolerance: project the first move onto the bounds (<= eps)
        viol = np.maximum(plan[0] - c.u_max, c.u_min - plan[0])
        if np.any(viol > 100 * self.settings.eps * qp.Tu):
            raise ConvergenceError(f"MPC: OSQP solution violates the input bounds by {viol}")
        plan = np.clip(plan, c.u_min, c.u_max)
        return MPCSolution(plan[0].copy(), plan, qp.slack(res.v), qp.predicted(x, res.v),
                           res.status, res.iterations, res.solve_time,
                           res.objective * qp.cost_scale)

    def _failure(self, x: np.ndarray, res: QPResult) -> MPCSolution:
        """Raise (``on_failure="raise"``) or the clipped discrete LQR move (``"fallback"``)."""
        if self.settings.on_failure == "raise":
            raise failure_error(res)
        self.failures += 1
        c, N = self.constraints, self.settings.horizon
        u = np.clip(self.u_op - self.lqr_gain @ x[:self.n_regulated], c.u_min, c.u_max)
        return MPCSolution(u, np.tile(u, (N, 1)), np.zeros((N, c.Cz.shape[0])),
                           np.tile(x, (N + 1, 1)), f"fallback: {res.status}", res.iterations,
                           res.solve_time, float("nan"))

    # ------------------------------------------------------------------ protocol
    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the estimator, the failure counter and the timing; check the loop.

        Parameters
        ----------
        context : LoopContext, optional
            The run: its sample period must be ``Ts``; its ``measured`` / ``commands``
            must contain this controller's; ``delay`` must be 0; ``u_initial`` seeds
            the rate limit.
        """
        self.estimator.reset()
        self.failures = 0
        self.solve_times: list[float] = []
        self.last: MPCSolution | None = None
        self._u_prev = self.u_op.copy()
        if context is None:
            return
        check_context(self, context)
        if context.delay != self.settings.delay:
            raise ValueError(f"the loop has a computation delay of {context.delay} sample(s); "
                             f"this MPC's prediction model has {self.settings.delay} "
                             "(MPCSettings.delay: design it with the loop's delay)")
        ui = np.asarray(context.u_initial, dtype=float).reshape(-1)
        self._u_prev = np.array([ui[list(context.commands).index(c)] for c in self.commands])

    def update(self, k: int, y, u_applied) -> np.ndarray:
        """One sample: estimate, solve, return the first move (total command).

        Parameters
        ----------
        k : int
            Sample index (unused: time invariant).
        y : array_like, shape (ny,)
            Measured signals (totals), order of ``measured``.
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals).

        Returns
        -------
        numpy.ndarray, shape (m,)
        """
        u_applied = np.asarray(u_applied, dtype=float).reshape(-1)
        # with a delay in the model its delay states take the MPC's own last command
        u_model = self._u_prev if self.settings.delay else u_applied
        x = self.estimator.step(y, u_model)
        u = self.solve(x, u_model).u
        self._u_prev = u.copy()
        return u

    @property
    def state(self) -> np.ndarray:
        """The state estimate (deviations), shape ``(n,)``."""
        return self.estimator.state

    def solve_stats(self) -> dict:
        """Solve-time statistics of the samples since the last reset.

        Returns
        -------
        dict
            ``n``, ``median_ms``, ``p99_ms``, ``max_ms``, ``failures``.
        """
        t = np.asarray(self.solve_times) * 1e3
        if not t.size:
            return {"n": 0, "median_ms": float("nan"), "p99_ms": float("nan"),
                    "max_ms": float("nan"), "failures": self.failures}
        return {"n": int(t.size), "median_ms": float(np.median(t)),
                "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max()),
                "failures": self.failures}

    def clipped_linear(self) -> ClippedLinearController:
        """The unconstrained first move with the same estimator, clipped to the bounds.

        The linear design MPC is compared with: ``u = clip(u_op - K_N x_filt)`` with
        ``K_N`` = :meth:`unconstrained_gain`.
        """
        c = self.constraints
        return ClippedLinearController(self.unconstrained_gain(), self.estimator_copy(),
                                       Ts=self.Ts, measured=self.measured,
                                       commands=self.commands, u_min=c.u_min,
                                       u_max=c.u_max, state_names=self.state_names,
                                       delay=self.settings.delay)

    def estimator_copy(self) -> FilterEstimator:
        """A fresh estimator with the same matrices."""
        e = self.estimator
        return FilterEstimator(e.A, e.B, e.C, e.L, e.y_op, e.u_op, e.x_init)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        """A JSON-able description from which :meth:`from_dict` rebuilds the MPC.

        The format (``type "mpc"``, ``version 1``) is that of the MPC before its options
        moved to :class:`MPCSettings` (``N`` is the horizon): files of either age load.
        """
        e, c, s = self.estimator, self.constraints, self.settings

        def lst(a):
            return np.asarray(a, dtype=float).tolist()

        def bound(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        out = {
            "type": "mpc", "version": 1, "Ts": self.Ts, "N": s.horizon,
            "measured": list(self.measured), "commands": list(self.commands),
            "state_names": list(self.state_names),
            "A": lst(self.A), "B": lst(self.B), "Q": lst(self.Q), "R": lst(self.R),
            "P": lst(self.P), "n_regulated": self.n_regulated,
            "C": lst(e.C), "L": lst(e.L), "u_op": lst(self.u_op), "y_op": lst(e.y_op),
            "x_init": lst(e.x_init),
            "u_min": [None if v == -np.inf else float(v) for v in c.u_min],
            "u_max": bound(c.u_max),
            "rate_max": None if c.rate_max is None else bound(c.rate_max),
            "Cz": lst(c.Cz), "z_min": bound(c.z_min), "z_max": bound(c.z_max),
            "soft": s.soft, "soft_l1": s.soft_l1, "soft_l2": s.soft_l2,
            "on_failure": s.on_failure, "eps": s.eps, "max_iter": s.max_iter,
        }
        if s.delay:  # absent for none: files of an undelayed MPC keep their old form
            out["delay"] = s.delay
        return out

    @classmethod
    def from_dict(cls, data: Mapping) -> MPC:
        """Rebuild an MPC from :meth:`to_dict` output.

        Parameters
        ----------
        data : mapping
            The dictionary (e.g. loaded from JSON).
        """
        if data.get("type") != "mpc" or data.get("version") != 1:
            raise ValueError(f"not an MPC description (type 'mpc', version 1): "
                             f"type={data.get('type')!r}, version={data.get('version')!r}")

        def bound(v, sign):
            if v is None:
                return None
            return [sign * np.inf if b is None else b for b in v]

        nz = len(data["Cz"])
        settings = MPCSettings(
            horizon=data["N"], P=data["P"], n_regulated=data["n_regulated"],
            u_min=bound(data["u_min"], -1), u_max=bound(data["u_max"], 1),
            rate_max=bound(data["rate_max"], 1), Cz=data["Cz"] if nz else None,
            z_min=bound(data["z_min"], -1) if nz else None,
            z_max=bound(data["z_max"], 1) if nz else None, soft=data["soft"],
            soft_l1=data["soft_l1"], soft_l2=data["soft_l2"],
            on_failure=data["on_failure"], eps=data["eps"], max_iter=data["max_iter"],
            delay=data.get("delay", 0),
        )
        return cls(
            data["A"], data["B"], data["Q"], data["R"], Ts=data["Ts"],
            measured=data["measured"], commands=data["commands"], C=data["C"], L=data["L"],
            u_op=data["u_op"], y_op=data["y_op"], state_names=data["state_names"],
            x_init=data["x_init"], settings=settings,
        )


class ClippedLinearController:
    """A linear state feedback on a filter-form estimate, clipped to input bounds.

    ``u = clip(u_op - K x_filt, u_min, u_max)``; the estimator is fed the applied
    command, which is its anti-windup.

    Parameters
    ----------
    K : array_like, shape (m, n)
        Gain on the estimate (deviations).
    estimator : FilterEstimator
        The estimator (its ``u_op`` is the operating command).
    Ts : float
        Sample period [s].
    measured, commands : sequence of str
        Signal names.
    u_min, u_max : array_like, shape (m,)
        Bounds on the total command (+-inf for none).
    state_names : sequence of str
        Names of the estimator's states.
    delay : int, optional
        Samples of loop delay in the estimator's model (its delay states take the
        controller's own previous command; default 0).
    """

    def __init__(self, K, estimator: FilterEstimator, *, Ts: float, measured, commands,
                 u_min, u_max, state_names, delay: int = 0) -> None:
        self.estimator = estimator
        n = estimator.A.shape[0]
        m = estimator.B.shape[1]
        self.K = matrix(K, "K", (m, n))
        self.Ts = as_float(Ts, "Ts", low=0.0, low_open=True)
        self.measured = tuple(measured)
        self.commands = tuple(commands)
        self.state_names = tuple(state_names)
        self.u_min = vector(u_min, "u_min", m, -np.inf, allow_inf=True)
        self.u_max = vector(u_max, "u_max", m, np.inf, allow_inf=True)
        self.delay = as_int(delay, "delay", low=0, high=2)
        self._u_last = self.estimator.u_op.copy()

    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the estimator; check the loop's sample period and names.

        Parameters
        ----------
        context : LoopContext, optional
            The run.
        """
        self.estimator.reset()
        self._u_last = self.estimator.u_op.copy()
        if context is None:
            return
        check_context(self, context)
        if context.delay != self.delay:
            raise ValueError(f"the loop has a computation delay of {context.delay} sample(s); "
                             f"this controller's estimator assumes {self.delay}")

    def update(self, k: int, y, u_applied) -> np.ndarray:
        """One sample: estimate and return the clipped command (totals).

        Parameters
        ----------
        k : int
            Sample index (unused).
        y : array_like, shape (ny,)
            Measured signals (totals).
        u_applied : array_like, shape (m,)
            Command applied over the previous sample (totals).
        """
        x = self.estimator.step(y, self._u_last if self.delay else u_applied)
        self._u_last = np.clip(self.estimator.u_op - self.K @ x, self.u_min, self.u_max)
        return self._u_last.copy()

    @property
    def state(self) -> np.ndarray:
        """The state estimate (deviations)."""
        return self.estimator.state
