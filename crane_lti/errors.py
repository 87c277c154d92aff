"""Exceptions raised by crane_lti."""

from __future__ import annotations

__all__ = ["ConvergenceError", "NotAnEquilibriumError"]


class ConvergenceError(RuntimeError):
    """A solver (root finder, least squares, integrator, SDP) did not converge.

    No result is returned from a failed solve: this is raised instead, with the
    solver's own message.
    """


class NotAnEquilibriumError(ValueError):
    """An operating point asked to be an equilibrium is not one."""
