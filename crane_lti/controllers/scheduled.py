"""Pose-scheduled compensation: designs on a grid of poses, blended by the pose.

A :class:`ScheduledController` holds one discrete design per pose of a grid
``th2_i x s_j`` (e.g. the ``compensator`` recipe designed at each pose: the same recipe,
so the same state order) and, at every sample, the bilinear weights ``w_ij(pose)`` of
the scheduling pose in the grid cell around it (clipped to the grid's box; continuous,
piecewise bilinear, summing to one; the pose is the measured ``th2``, ``s`` or the
reference's). Everything works in deviations from a **reference trim** ``(y_ref, u_ref,
x_ref)`` (:class:`PoseReference`: a fixed pose, or the trims along a maneuver's path,
its feedforward): the command is ``u = u_ref(t) + du``.

What is interpolated (:mod:`crane_lti.controllers.blending`)
    ``blend = "matrices"`` (default): one estimator and gain whose matrices are
    ``sum w_ij (A, B, C, L, Lu, F, C_z, K_z)_ij``. Well defined because every grid design
    has the same augmented state (plant deviations, the pose-independent wave model,
    command biases, delay states) in the same order: the blend acts on one state, which
    is continuous across cells, with matrices continuous in the pose, so the transfer
    is **bumpless**. ``blend = "outputs"``: every design runs in parallel on the same
    (shifted) measurement and applied command, their command deviations are blended.
    Both give the grid design at a grid pose (weight one).

Frozen at a pose, the linearization is the blend with frozen weights
(:meth:`ScheduledController.linear_controller`): the weights' derivative multiplies
terms that vanish at the reference trim. There is no switching: crossing into another
cell changes no state and no matrix discontinuously, and the weights move with the
pose by at most ``|d th2| / spacing_th2 + |d s| / spacing_s`` per sample (tested:
the command step at a cell crossing is no larger than the run's largest step
elsewhere, and the command is Lipschitz in the pose at a cell boundary). Measured
(docs/workspace.md): midway between grid poses 0.1 rad apart the matrix blend loses at
most 1.5 dB of nominal attenuation against a design made there, the output blend 2.2 dB.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_array, check_names
from crane_lti.controllers.blending import BLENDS, MatrixBlend, OutputBlend
from crane_lti.controllers.protocol import LinearController, LoopContext, check_context

__all__ = ["SCHEDULES", "PoseReference", "ScheduledController", "bilinear_weights"]

#: What the weights are computed from: the measured ``th2``, ``s`` of the sample, or
#: the reference pose of its time.
SCHEDULES: tuple[str, ...] = ("measured", "reference")


@dataclass(frozen=True, eq=False)
class PoseReference:
    """The reference trim along time: pose, measured signals and commands.

    Linear in time between the samples ``t``, held before the first and after the last.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Times [s], strictly increasing (one time: a constant reference).
    pose : numpy.ndarray, shape (n, 2)
        ``th2`` [rad], ``s`` [m].
    y : numpy.ndarray, shape (n, ny)
        Measured signals at the trim of the pose (totals).
    u : numpy.ndarray, shape (n, nu)
        Commands at the trim of the pose (totals, the feedforward).
    x : numpy.ndarray, shape (n, 2 n_q), optional
        The design model's state at the trim, with the path's rates (totals; what the
        exact load point and dynamics of a matrix blend are evaluated about).
    """

    t: np.ndarray
    pose: np.ndarray
    y: np.ndarray
    u: np.ndarray
    x: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = as_array(self.t, "t", real=True).reshape(-1)
        n = t.size
        if n < 1 or np.any(np.diff(t) <= 0):
            raise ValueError(f"t must be one or more strictly increasing times [s], got {t}")
        arrays = {"pose": self.pose, "y": self.y, "u": self.u}
        if self.x is not None:
            arrays["x"] = self.x
        for name, v in arrays.items():
            a = as_array(v, name, real=True)
            a = a.reshape(n, -1) if a.size % n == 0 and a.size else a
            if a.ndim != 2 or a.shape[0] != n:
                raise ValueError(f"{name} must have one row per time ({n}), got {a.shape}")
            object.__setattr__(self, name, a)
        if self.pose.shape[1] != 2:
            raise ValueError(f"pose must have 2 columns (th2, s), got {self.pose.shape[1]}")
        object.__setattr__(self, "t", t)

    @classmethod
    def constant(cls, pose, y, u, x=None) -> PoseReference:
        """A reference that holds one trim.

        Parameters
        ----------
        pose : array_like, shape (2,)
            ``th2`` [rad], ``s`` [m].
        y, u : array_like
            Measured signals and commands at the trim (totals).
        x : array_like, optional
            The trim state.
        """
        rows = [None if v is None else np.reshape(v, (1, -1)) for v in (pose, y, u, x)]
        return cls(np.zeros(1), *rows)

    def at(self, t: float) -> tuple:
        """``pose, y, u, x`` at a time (linear between samples, held outside).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple
            ``pose, y, u, x`` (``x`` None if not given).
        """
        vals = (self.pose, self.y, self.u, self.x)
        if self.t.size == 1 or t <= self.t[0]:
            return tuple(None if v is None else v[0] for v in vals)
        if t >= self.t[-1]:
            return tuple(None if v is None else v[-1] for v in vals)
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        a = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        return tuple(None if v is None else (1.0 - a) * v[k] + a * v[k + 1] for v in vals)


def _axis_weights(axis: np.ndarray, v: float) -> np.ndarray:
    """Hat-function weights of ``v`` on a strictly increasing axis (clipped to its ends)."""
    w = np.zeros(axis.size)
    if axis.size == 1 or v <= axis[0]:
        w[0] = 1.0
        return w
    if v >= axis[-1]:
        w[-1] = 1.0
        return w
    i = int(np.searchsorted(axis, v, side="right")) - 1
    a = (v - axis[i]) / (axis[i + 1] - axis[i])
    w[i], w[i + 1] = 1.0 - a, a
    return w


def bilinear_weights(th2_grid: np.ndarray, s_grid: np.ndarray, th2: float,
                     s: float) -> np.ndarray:
    """Bilinear weights of a pose on a grid, shape ``(n_th2, n_s)``, summing to one.

    Parameters
    ----------
    th2_grid, s_grid : numpy.ndarray
        Strictly increasing axes [rad], [m].
    th2, s : float
        The pose [rad], [m]; outside the grid it is clipped to the grid's box.

    Returns
    -------
    numpy.ndarray
        Non-negative; at most four nonzero (the cell around the pose).
    """
    return np.outer(_axis_weights(th2_grid, float(th2)), _axis_weights(s_grid, float(s)))


def _axis(values, name: str) -> np.ndarray:
    a = as_array(values, name, real=True).reshape(-1)
    if a.size < 1 or np.any(np.diff(a) <= 0):
        raise ValueError(f"{name} must be one or more strictly increasing values, got {a}")
    return a


class ScheduledController:
    """Designs on a grid of poses, blended by the pose (module docstring).

    Parameters
    ----------
    th2_grid : sequence of float
        Luffing angles of the grid [rad], strictly increasing.
    s_grid : sequence of float
        Extensions of the grid [m], strictly increasing.
    designs : sequence of sequences
        ``designs[i][j]``: the discrete controller designed at ``(th2_grid[i],
        s_grid[j])``; all with the same ``Ts``, ``measured``, ``commands`` and states
        (one recipe): :class:`~crane_lti.controllers.ExactOutputController` or
        :class:`~crane_lti.controllers.LinearController`.
    reference : PoseReference
        The reference trim over time (with ``x`` for exact-output designs blended by
        matrices).
    schedule : {"measured", "reference"}, optional
        Weights from the measured ``th2``, ``s`` (default; ``s`` of the reference when it
        is not measured and the grid has one ``s``) or the reference pose.
    blend : {"matrices", "outputs"}, optional
        What is interpolated (default ``"matrices"``).
    recipe : dict, optional
        How it was designed (kept in results).

    Attributes
    ----------
    last_weights : numpy.ndarray, shape (n_th2, n_s)
        The weights of the last update.

    Raises
    ------
    ValueError
        Bad axes, a grid of designs of another shape, designs that differ in ``Ts`` or
        signals, a reference of other sizes, an unknown ``schedule`` or ``blend``.
    """

    def __init__(self, th2_grid: Sequence[float], s_grid: Sequence[float], designs,
                 reference: PoseReference, schedule: str = "measured",
                 blend: str = "matrices", recipe: dict | None = None) -> None:
        self.th2_grid, self.s_grid = _axis(th2_grid, "th2_grid"), _axis(s_grid, "s_grid")
        shape = (self.th2_grid.size, self.s_grid.size)
        if len(designs) != shape[0] or any(len(row) != shape[1] for row in designs):
            raise ValueError(f"designs must be {shape[0]} x {shape[1]} (th2 x s), got "
                             f"{[len(r) for r in designs]}")
        flat = [d for row in designs for d in row]
        first = flat[0]
        if any(not np.isclose(d.Ts, first.Ts, rtol=1e-12) or d.measured != first.measured
               or d.commands != first.commands or d.state_names != first.state_names
               for d in flat):
            raise ValueError("every grid design must have the same Ts, measured signals, "
                             "commands and states (one recipe)")
        self.Ts, self.measured, self.commands = first.Ts, first.measured, first.commands
        self.reference = _check_reference(reference, len(self.measured), len(self.commands))
        for name, value, accepted in (("schedule", schedule, SCHEDULES),
                                      ("blend", blend, BLENDS)):
            if value not in accepted:
                raise ValueError(f"{name} must be one of {', '.join(accepted)}, got "
                                 f"{value!r}")
        if schedule == "measured":  # s only if the grid has more than one
            check_names(("th2", "s") if self.s_grid.size > 1 else ("th2",), self.measured,
                        "measured signal")
        self.schedule, self.blend = schedule, blend
        self.engine = MatrixBlend(flat) if blend == "matrices" else OutputBlend(flat)
        if blend == "matrices" and self.engine.exact and reference.x is None:
            raise ValueError("reference must give the trim state x for exact-output "
                             "designs blended by matrices")
        self.designs = [list(row) for row in designs]
        self.recipe = {"name": "scheduled", "th2_grid": self.th2_grid.tolist(),
                       "s_grid": self.s_grid.tolist(), "schedule": schedule, "blend": blend,
                       **(recipe or {})}
        self.state_names = self.engine.state_names(
            [f"g{i}_{j}" for i in range(shape[0]) for j in range(shape[1])])
        self._t0 = 0.0
        self.last_weights = np.zeros(shape)

    def reset(self, context: LoopContext | None = None) -> None:
        """Reset the state (every design's, for an output blend).

        Parameters
        ----------
        context : LoopContext, optional
            The run (its ``t0`` anchors the reference's time).
        """
        self._t0 = 0.0 if context is None else float(context.t0)
        if context is not None:
            check_context(self, context)
        self.engine.reset(context)
        self.last_weights = np.zeros((self.th2_grid.size, self.s_grid.size))

    def weights(self, pose: Sequence[float]) -> np.ndarray:
        """The grid's weights at a pose (:func:`bilinear_weights`).

        Parameters
        ----------
        pose : sequence of float
            ``(th2, s)`` [rad, m].
        """
        return bilinear_weights(self.th2_grid, self.s_grid, pose[0], pose[1])

    def update(self, k: int, y: np.ndarray, u_applied: np.ndarray) -> np.ndarray:
        """One sample: the weights at the pose, the blend's command (totals).

        Parameters
        ----------
        k, y, u_applied
            As :meth:`DiscreteController.update
            <crane_lti.controllers.protocol.DiscreteController.update>`; ``t0 + k Ts`` is
            the reference's time.
        """
        y = np.asarray(y, dtype=float)
        ref_pose, y_ref, u_ref, x_ref = self.reference.at(self._t0 + k * self.Ts)
        pose = ref_pose if self.schedule == "reference" else (
            y[self.measured.index("th2")],
            y[self.measured.index("s")] if "s" in self.measured else ref_pose[1])
        w = self.weights(pose)
        self.last_weights = w
        du = self.engine.step(k, y, np.asarray(u_applied, dtype=float), w.reshape(-1),
                              y_ref, u_ref, x_ref)
        return u_ref + du

    @property
    def state(self) -> np.ndarray:
        """The blend's state (an output blend: the designs' states stacked)."""
        return self.engine.state

    def linear_controller(self, pose: Sequence[float] | None = None,
                          t: float | None = None) -> LinearController:
        """The linearization at a frozen pose: the blend with its weights frozen.

        Parameters
        ----------
        pose : sequence of float, optional
            ``(th2, s)`` of the weights (default the reference pose at ``t``).
        t : float, optional
            Time of the reference trim (default the reference's first time).

        Returns
        -------
        LinearController
            About the reference trim at ``t``.
        """
        t = self.reference.t[0] if t is None else float(t)
        ref_pose, y_ref, u_ref, _ = self.reference.at(t)
        w = self.weights(ref_pose if pose is None else pose).reshape(-1)
        return LinearController(**self.engine.linear(w), Ts=self.Ts, measured=self.measured,
                                commands=self.commands, y_op=y_ref, u_op=u_ref,
                                state_names=self.state_names, recipe=dict(self.recipe))


def _check_reference(reference, ny: int, nu: int) -> PoseReference:
    if not isinstance(reference, PoseReference):
        raise TypeError(f"reference must be a PoseReference, got {type(reference).__name__}")
    if reference.y.shape[1] != ny or reference.u.shape[1] != nu:
        raise ValueError(f"reference must give {ny} measured signals and {nu} commands, got "
                         f"{reference.y.shape[1]} and {reference.u.shape[1]}")
    return reference
