"""The MPC's tuning and solver options: :class:`MPCSettings` (frozen, checked).

What the engineer must give (the design model, its estimator gain and the weights
``Q``, ``R``) is passed to :class:`~crane_lti.controllers.mpc.MPC` itself; every option
with a default is here, in the manner of do-mpc's ``MPCSettings``::

    MPC(A, B, Q, R, Ts=0.1, measured=..., commands=..., C=C, L=L, u_op=u0, y_op=y0,
        settings=MPCSettings(horizon=20, u_min=-lim, u_max=lim, n_regulated=8))

The values are checked here (types, signs, NaN); their shapes depend on the model and
are checked by the MPC. Arrays are kept as read-only float copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_array, as_bool, as_float, as_int

__all__ = ["MPCSettings"]

#: What a solve that does not end ``solved`` does (see :class:`MPCSettings`).
FAILURE_MODES: tuple[str, ...] = ("raise", "fallback")


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.flags.writeable = False
    return arr


def _bound(value, name: str) -> np.ndarray | None:
    """A bound (scalar or vector; +-inf for none), NaN refused; None stays None."""
    if value is None:
        return None
    arr = np.array(value, dtype=float)
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} must be finite or +-inf, got {arr}")
    return _frozen(arr)


@dataclass(frozen=True, eq=False, kw_only=True)
class MPCSettings:
    """Tuning and solver options of :class:`~crane_lti.controllers.mpc.MPC`.

    Attributes
    ----------
    horizon : int
        Prediction horizon ``N`` [samples], >= 1 (default 20).
    P : array_like, shape (n, n), optional
        Terminal weight (default: the discrete Riccati solution, see ``n_regulated``).
    n_regulated : int, optional
        With disturbance states appended to the model, the number of leading states
        whose Riccati solution is the terminal weight (the rest get zero); default all.
    u_min, u_max : array_like, shape (m,) or scalar, optional
        Bounds on the total command (default -inf, +inf).
    rate_max : array_like, shape (m,) or scalar, optional
        Rate limits [command units per second], > 0 (default none).
    Cz : array_like, shape (nz, n), optional
        Constrained outputs ``z = Cz x`` (deviations).
    z_min, z_max : array_like, shape (nz,), optional
        Their bounds (deviations; default -inf, +inf); they need ``Cz``.
    soft : bool, optional
        Output constraints soft (default True) or hard (the QP may then be infeasible).
    soft_l1, soft_l2 : float, optional
        Penalties on the slack (per unit of ``z``, and per unit squared); >= 0, at least
        one > 0 when soft (defaults 0 and 1e6).
    on_failure : str, optional
        ``"raise"`` (default: :class:`~crane_lti.errors.InfeasibleError` or
        :class:`~crane_lti.errors.ConvergenceError`) or ``"fallback"`` (the clipped
        discrete LQR move, counted in ``MPC.failures``).
    eps : float, optional
        OSQP absolute and relative tolerance, > 0 (default 1e-6); the solution is then
        polished on its active set (an exact KKT solve).
    max_iter : int, optional
        OSQP iteration limit, >= 1 (default 20000).
    delay : int, optional
        Samples of loop delay the model carries (0 to 2, default 0): its delay states are
        driven by the MPC's own command, so its estimator is fed the MPC's previous
        command, not the one applied; the loop's delay must equal it.

    Examples
    --------
    >>> s = MPCSettings(horizon=10, u_max=[2e8, 3e7], u_min=[-2e8, -3e7])
    >>> s.horizon, s.u_max.tolist(), s.on_failure
    (10, [200000000.0, 30000000.0], 'raise')
    >>> MPCSettings(horizon=0)
    Traceback (most recent call last):
    ...
    ValueError: horizon must be >= 1, got 0
    """

    horizon: int = 20
    P: np.ndarray | None = None
    n_regulated: int | None = None
    u_min: np.ndarray | None = None
    u_max: np.ndarray | None = None
    rate_max: np.ndarray | None = None
    Cz: np.ndarray | None = None
    z_min: np.ndarray | None = None
    z_max: np.ndarray | None = None
    soft: bool = True
    soft_l1: float = 0.0
    soft_l2: float = 1e6
    on_failure: str = "raise"
    eps: float = 1e-6
    max_iter: int = 20000
    delay: int = 0

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        put("horizon", as_int(self.horizon, "horizon", low=1))
        if self.P is not None:
            put("P", _frozen(as_array(self.P, "P", real=True)))
        if self.n_regulated is not None:
            put("n_regulated", as_int(self.n_regulated, "n_regulated", low=1))
        for name in ("u_min", "u_max", "rate_max", "z_min", "z_max"):
            put(name, _bound(getattr(self, name), name))
        if self.rate_max is not None and not np.all(self.rate_max > 0):
            raise ValueError(f"rate_max must be > 0, got {self.rate_max}")
        if self.on_failure not in FAILURE_MODES:
            raise ValueError(f"on_failure must be one of {FAILURE_MODES}, "
                             f"got {self.on_failure!r}")
        put("soft", as_bool(self.soft, "soft"))
        put("soft_l1", as_float(self.soft_l1, "soft_l1", low=0.0))
        put("soft_l2", as_float(self.soft_l2, "soft_l2", low=0.0))
        if self.Cz is None:
            if self.z_min is not None or self.z_max is not None:
                raise ValueError("z_min / z_max need Cz (the constrained outputs)")
        else:
            put("Cz", _frozen(as_array(self.Cz, "Cz", real=True)))
            if self.Cz.size and self.soft and not (self.soft_l1 > 0 or self.soft_l2 > 0):
                raise ValueError("soft constraints need soft_l1 > 0 or soft_l2 > 0")
        put("eps", as_float(self.eps, "eps", low=0.0, low_open=True))
        put("max_iter", as_int(self.max_iter, "max_iter", low=1))
        put("delay", as_int(self.delay, "delay", low=0, high=2))
