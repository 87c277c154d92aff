"""Exceptions raised by crane_lti."""

from __future__ import annotations

__all__ = [
    "ConvergenceError",
    "IncompleteSearchWarning",
    "NotAnEquilibriumError",
    "OperatingPointError",
    "OperatingPointWarning",
    "SimulationError",
]


class ConvergenceError(RuntimeError):
    """A solver (root finder, least squares, integrator, SDP) did not converge.

    No result is returned from a failed solve: this is raised instead, with the
    solver's own message.
    """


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


class OperatingPointError(ValueError):
    """No (stable) equilibrium matches a requested operating point within tolerance."""


class OperatingPointWarning(UserWarning):
    """The equilibrium chosen for an operating point lies off the requested one."""


class IncompleteSearchWarning(UserWarning):
    """A multistart search may have missed solutions (more starts kept finding new ones)."""
