"""Exceptions raised by crane_lti."""

from __future__ import annotations

__all__ = [
    "ControllerFileWarning",
    "ConvergenceError",
    "DivergenceError",
    "HullModelValidityError",
    "HullModelValidityWarning",
    "IncompleteSearchWarning",
    "InfeasibleError",
    "InputError",
    "NotAnEquilibriumError",
    "OperatingPointError",
    "OperatingPointWarning",
    "OutputLockedError",
    "ScenarioError",
    "SimulationError",
    "SlowControllerWarning",
    "UnstableControllerWarning",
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
    """The integrator failed; no (truncated) result is returned as a success.

    Parameters
    ----------
    message : str
        What failed, where (time) and why.
    t_reached, solver_message, partial
        As the attributes.

    Attributes
    ----------
    t_reached : float
        Time reached [s] when the solver stopped.
    solver_message : str
        The solver's own message.
    partial : object or None
        The result up to ``t_reached`` (a ``SimulationResult``), when available.
    """

    def __init__(self, message: str, t_reached: float, solver_message: str,
                 partial: object | None = None) -> None:
        super().__init__(message)
        self.t_reached = t_reached
        self.solver_message = solver_message
        self.partial = partial


class InputError(ValueError):
    """User-supplied inputs returned a wrong shape or non-finite values."""


class DivergenceError(SimulationError):
    """A simulated signal left its envelope (e.g. the capsize angle); carries the partial
    result up to the last accepted time.

    Parameters
    ----------
    message : str
        What left the envelope, when, with which value.
    t_reached : float
        Time [s] at which the violation was detected.
    signal : str
        The signal (``"th1"``, ``"s"``).
    value : float
        Its value there.
    partial : object or None
        The result up to ``t_reached``.
    """

    def __init__(self, message: str, t_reached: float, signal: str, value: float,
                 partial: object | None = None) -> None:
        super().__init__(message, t_reached, message, partial)
        self.signal = signal
        self.value = value


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the key and the accepted values.

    Parameters
    ----------
    key : str
        Dotted key of the offending entry (e.g. ``"waves.kind"``), or ``""`` for the file.
    message : str
        What is wrong and what is accepted.

    Attributes
    ----------
    key : str
        The key.
    """

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"scenario key {key!r}: {message}" if key else f"scenario: {message}")
        self.key = key
        self._message = message

    def __reduce__(self):
        return (type(self), (self.key, self._message))


class HullModelValidityError(ValueError):
    """A sea lies outside the validity of the two-point hull model (``validity="error"``).

    Parameters
    ----------
    message : str
        The share of the sea's elevation energy above the limit, the sea's frequencies and
        the limit.
    share : float
        That share, in [0, 1].

    Attributes
    ----------
    share : float
        The share of the elevation energy (``m0``) above the limit frequency.
    """

    def __init__(self, message: str, share: float) -> None:
        super().__init__(message)
        self.share = share

    def __reduce__(self):
        return (type(self), (str(self), self.share))


class HullModelValidityWarning(UserWarning):
    """A sea lies largely outside the validity of the two-point hull model (above 1 rad/s)."""


class OperatingPointError(ValueError):
    """No (stable) equilibrium matches a requested operating point within tolerance."""


class OperatingPointWarning(UserWarning):
    """The equilibrium chosen for an operating point lies off the requested one."""


class IncompleteSearchWarning(UserWarning):
    """A multistart search may have missed solutions (more starts kept finding new ones)."""


class SlowControllerWarning(RuntimeWarning):
    """A controller's update took longer than its budget (``LoopSpec(update_budget_s)``).

    Warned once per run, naming the controller, the sample and the time it took; the run
    goes on (``SimOptions(max_wall_time_s=...)`` bounds it).
    """


class OutputLockedError(RuntimeError):
    """An output folder is in use by another run (its lock file names the owner).

    See :class:`crane_lti.outputs.OutputLock`.
    """


class ControllerFileWarning(UserWarning):
    """A controller file loads, but part of it could not be checked or deserves a look.

    E.g. a file saved without ``plant=`` loaded for a plant: its states and operating
    coordinates cannot be compared (only its signals, ``y_op`` and ``u_op``).
    """


class UnstableControllerWarning(ControllerFileWarning):
    """A loaded controller is unstable on its own (spectral radius of its state matrix > 1).

    A warning, not a refusal: an unstable controller can stabilize a loop.
    """
