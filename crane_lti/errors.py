"""Exceptions raised by crane_lti."""

from __future__ import annotations

__all__ = [
    "ConvergenceError",
    "IncompleteSearchWarning",
    "InfeasibleError",
    "NotAnEquilibriumError",
    "OperatingPointError",
    "OperatingPointWarning",
    "ScenarioError",
    "SimulationError",
]


class ConvergenceError(RuntimeError):
    """A solver (root finder, least squares, integrator, SDP) did not converge.

    No result is returned from a failed solve: this is raised instead, with the
    solver's own message.
    """


class InfeasibleError(ConvergenceError):
    """An optimization problem (SDP, QP) has no solution: the specification cannot be met.

    Parameters
    ----------
    message : str
        What was asked and the solver's status.
    status : str
        The solver's status.
    solver : str
        The solver's name.

    Attributes
    ----------
    status : str
        The solver's status (e.g. ``"infeasible"``, ``"primal infeasible"``).
    solver : str
        The solver's name.
    """

    def __init__(self, message: str, status: str, solver: str) -> None:
        super().__init__(message)
        self.status = status
        self.solver = solver


class NotAnEquilibriumError(ValueError):
    """An operating point asked to be an equilibrium is not one."""


class SimulationError(ConvergenceError):
    """The integrator failed; no (truncated) result is returned.

    Attributes
    ----------
    t_reached : float
        Time reached [s] when the solver stopped.
    solver_message : str
        The solver's own message.
    """

    def __init__(self, message: str, t_reached: float, solver_message: str) -> None:
        super().__init__(message)
        self.t_reached = t_reached
        self.solver_message = solver_message


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the key and the accepted values.

    Attributes
    ----------
    key : str
        Dotted key of the offending entry (e.g. ``"waves.kind"``), or ``""`` for the file.
    """

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"scenario key {key!r}: {message}" if key else f"scenario: {message}")
        self.key = key
        self._message = message

    def __reduce__(self):
        return (type(self), (self.key, self._message))
class OperatingPointError(ValueError):
    """No (stable) equilibrium matches a requested operating point within tolerance."""


class OperatingPointWarning(UserWarning):
    """The equilibrium chosen for an operating point lies off the requested one."""


class IncompleteSearchWarning(UserWarning):
    """A multistart search may have missed solutions (more starts kept finding new ones)."""
