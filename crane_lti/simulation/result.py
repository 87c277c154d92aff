"""The one result type of every simulation, open or closed loop.

:class:`SimulationResult` is frozen and compares by identity. It unpacks as
``t, q = result``; ``result["th2"]``, ``result["lambda_Ax"]``, ``result["M"]``,
``result["xP"]`` ... return one named signal (:meth:`SimulationResult.names`). The
solver's statistics are a typed :class:`SolverStats`. A closed loop adds named signal
groups (:class:`SignalGroup`, each sampled at its own times): ``"commands"``
(``M_cmd``, ...), ``"measured"`` (``th2_meas``, ...) and ``"controller_states"``
(``xhat_y1``, ...); the sampled-data loop (:mod:`.sampled`) records them at its
sampling instants, with ``"applied"`` (``M_applied``: after saturation and rate limit)
and ``"saturated"`` (``M_saturated``, ``M_rate_limited``: flags).
"""

from __future__ import annotations

import csv
import dataclasses
import io
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crane_lti.checks import check_names
from crane_lti.models.dependent import CONSTRAINTS, MULTIPLIER_UNITS, MULTIPLIERS
from crane_lti.models.geometry import COORDS, INPUTS, POINTS, Kinematics
from crane_lti.outputs import atomic_write
from crane_lti.plotting import simulation as sp
from crane_lti.plotting.animation import animate

__all__ = ["SignalGroup", "SimulationResult", "SolverStats"]

_ALIASES = {"nrejected": "n_rejected"}


def _write_csv(fh, names: list[str], data: np.ndarray) -> None:
    """Write a header line and the rows of ``data`` as CSV to the binary file ``fh``."""
    text = io.TextIOWrapper(fh, encoding="utf-8", newline="")
    try:
        w = csv.writer(text)
        w.writerow(names)
        w.writerows(data.tolist())
    finally:
        text.detach()  # flushes; ``fh`` stays open for atomic_write


@dataclass(frozen=True)
class SolverStats:
    """Statistics and settings of one integration.

    Also readable as a mapping (``stats["nfev"]``, ``"nfev" in stats``,
    ``stats.get("method")``; ``"nrejected"`` is an alias of ``n_rejected``).

    Attributes
    ----------
    method : str
        Integrator that ran (``"dopri5"``, ``"dop853"``, ``"RK45"``, ...).
    nfev, nsteps : int
        Right-hand-side evaluations and accepted steps.
    n_rejected : int or None
        Rejected steps (None where the solver does not tell, e.g. LSODA).
    wall_time_s : float
        Input sampling and integration [s] (not compilation or post-processing).
    message : str
        The solver's message.
    t_reached : float
        Time reached [s] (the end of the span on success; never NaN).
    rtol : float
        Relative tolerance.
    atol : float or list of float
        Absolute tolerance(s).
    max_step : float
        Largest step [s].
    stabilization : str or None
        Constraint stabilization (dependent model).
    alpha, beta : float or None
        Baumgarte parameters (dependent model).
    input_dt : float or None
        Input grid spacing of the compiled path [s].
    input_interp_error : float or None
        Relative midpoint error of the input grid.
    input_check : str or None
        Why the input grid was not used (and the exact inputs were), if so.
    projection_iterations : int or None
        Newton iterations of the projections.
    njev, nlu : int or None
        Jacobian evaluations and LU decompositions (implicit scipy methods).
    """

    method: str
    nfev: int
    nsteps: int
    n_rejected: int | None
    wall_time_s: float
    message: str
    t_reached: float
    rtol: float
    atol: float | list
    max_step: float
    stabilization: str | None = None
    alpha: float | None = None
    beta: float | None = None
    input_dt: float | None = None
    input_interp_error: float | None = None
    input_check: str | None = None
    projection_iterations: int | None = None
    njev: int | None = None
    nlu: int | None = None

    def keys(self) -> tuple[str, ...]:
        """Field names (the mapping view)."""
        return tuple(f.name for f in dataclasses.fields(self))

    def items(self) -> Iterator[tuple[str, object]]:
        """``(name, value)`` pairs."""
        return ((k, getattr(self, k)) for k in self.keys())

    def __getitem__(self, key: str):
        key = _ALIASES.get(key, key)
        check_names(key, self.keys(), "solver statistic")
        return getattr(self, key)

    def __contains__(self, key: object) -> bool:
        return _ALIASES.get(key, key) in self.keys()

    def get(self, key: str, default=None):
        """``stats[key]`` or ``default``.

        Parameters
        ----------
        key : str
            A field name.
        default : object, optional
            Returned for an unknown key.
        """
        return self[key] if key in self else default


@dataclass(frozen=True, eq=False)
class SignalGroup:
    """Named signals sampled at their own times (a closed loop's commands, ...).

    Attributes
    ----------
    t : numpy.ndarray, shape (n_k,)
        Times [s].
    values : numpy.ndarray, shape (n_k, n_signals)
        Values, columns ``names``.
    names : tuple of str
        Signal names (unique across a result).
    """

    t: np.ndarray
    values: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.values.shape != (self.t.size, len(self.names)):
            raise ValueError(f"values must have shape ({self.t.size}, {len(self.names)}), "
                             f"got {self.values.shape}")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulated trajectory with names.

    Attributes
    ----------
    t : numpy.ndarray, shape (n_t,)
        Times [s].
    q, qdot, qddot : numpy.ndarray, shape (n_t, n)
        Coordinates named by ``coords``, their rates and accelerations.
    coords : tuple of str
        ``x1 .. th3`` (dependent) or ``y1, th1, th2[, s]`` (reduced).
    u : numpy.ndarray, shape (n_t, 4)
        Inputs applied (Fw1, Fw2, M, F).
    lam : numpy.ndarray or None, shape (n_t, 5)
        Lagrange multipliers (dependent model), named by ``multipliers`` with
        ``multiplier_units``; sign convention of (1.85).
    h, hdot : numpy.ndarray or None, shape (n_t, 5)
        Constraint values ``h(q(t))`` and rates ``W^T qdot`` (dependent model).
    reduced : numpy.ndarray, shape (n_t, 8)
        ``(y1, th1, th2, s)`` and rates, for either model (a locked s is constant).
    model : str
        ``"dependent"`` or ``"reduced"``.
    stats : SolverStats
        Solver statistics and settings.
    params : CraneParams
        Parameters of the model simulated.
    inputs : tuple of str
        Input names ``(Fw1, Fw2, M, F)``.
    multipliers, multiplier_units : tuple of str
        Multiplier names and units (dependent model).
    reduced_coords : tuple of str
        ``(y1, th1, th2, s)``, the names of the first four columns of ``reduced``.
    signals : mapping of str to SignalGroup
        Closed loop: ``"commands"``, ``"measured"``, ``"controller_states"`` (and for
        the sampled-data loop ``"applied"``, ``"saturated"``; empty for an open loop);
        their names are accepted by ``result[name]``.

    Notes
    -----
    ``result["th2"]``, ``result["lambda_Ax"]``, ``result["M"]``, ``result["xP"]``,
    ``result["h5"]``, ``result["s_dot"]`` ... return one signal; see :meth:`names`.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    coords: tuple[str, ...]
    u: np.ndarray
    reduced: np.ndarray
    model: str
    stats: SolverStats
    params: object = field(repr=False)
    lam: np.ndarray | None = None
    h: np.ndarray | None = None
    hdot: np.ndarray | None = None
    inputs: tuple[str, ...] = INPUTS
    multipliers: tuple[str, ...] = MULTIPLIERS
    multiplier_units: tuple[str, ...] = MULTIPLIER_UNITS
    reduced_coords: tuple[str, ...] = COORDS
    signals: Mapping[str, SignalGroup] = field(default_factory=dict)

    # ------------------------------------------------------------------ signals
    @property
    def max_abs_h(self) -> float:
        """``max_t max_i |h_i(q(t))|`` (nan for the reduced model)."""
        return float(np.max(np.abs(self.h))) if self.h is not None else float("nan")

    @property
    def h_norm(self) -> np.ndarray | None:
        """``|h(q(t))|`` (Euclidean) at each time, or None."""
        return None if self.h is None else np.linalg.norm(self.h, axis=1)

    def names(self) -> tuple[str, ...]:
        """Every signal name that ``result[name]`` accepts."""
        own = self.coords + tuple(c + "_dot" for c in self.coords)
        own += tuple(c + "_ddot" for c in self.coords)
        red = tuple(c for c in COORDS + tuple(c + "_dot" for c in COORDS) if c not in own)
        pts = tuple(f"{c}{p}" for p in POINTS for c in ("x", "y"))
        extra = self.inputs + pts
        if self.lam is not None:
            extra += self.multipliers + CONSTRAINTS + tuple(c + "_dot" for c in CONSTRAINTS)
        for group in self.signals.values():
            extra += group.names
        return own + red + extra

    def signal_times(self, name: str) -> np.ndarray:
        """The times of a named signal (``t``, or its signal group's own times).

        Parameters
        ----------
        name : str
            A name of :meth:`names`.
        """
        check_names(name, self.names(), "signal")
        for group in self.signals.values():
            if name in group.names:
                return group.t
        return self.t

    def __iter__(self):
        """Unpack like python-control's time responses: ``t, q = result``."""
        return iter((self.t, self.q))

    def __contains__(self, name: object) -> bool:
        return name == "t" or name in self.names()

    def __getitem__(self, name: str) -> np.ndarray:
        """Time history of a named signal (``"t"``, coordinates, rates, inputs, points,
        multipliers, constraints), shape (n_t,); arrays are time-major.

        Parameters
        ----------
        name : str
            A name of :meth:`names` or ``"t"``.
        """
        if name == "t":
            return self.t
        check_names(name, self.names(), "signal")
        if name in self.coords:
            return self.q[:, self.coords.index(name)]
        if name.endswith("_ddot") and name[:-5] in self.coords:
            return self.qddot[:, self.coords.index(name[:-5])]
        if name.endswith("_dot") and name[:-4] in self.coords:
            return self.qdot[:, self.coords.index(name[:-4])]
        red = COORDS + tuple(c + "_dot" for c in COORDS)
        if name in red:
            return self.reduced[:, red.index(name)]
        if name in self.inputs:
            return self.u[:, self.inputs.index(name)]
        if name in self.multipliers:
            return self.lam[:, self.multipliers.index(name)]
        if name in CONSTRAINTS:
            return self.h[:, CONSTRAINTS.index(name)]
        if name.endswith("_dot") and name[:-4] in CONSTRAINTS:
            return self.hdot[:, CONSTRAINTS.index(name[:-4])]
        for group in self.signals.values():
            if name in group.names:
                return group.values[:, group.names.index(name)]
        pos = self.point_positions([name[1:]])
        return pos[:, 0, "xy".index(name[0])]

    def point_positions(self, names: Sequence[str] | None = None) -> np.ndarray:
        """Positions (n_t, n_points, 2) of named points from ``(y1, th1, th2, s)``.

        Parameters
        ----------
        names : sequence of str, optional
            Points of :data:`crane_lti.models.geometry.POINTS` (default: all).
        """
        return Kinematics(self.params).positions(self.reduced[:, :4], names)

    # ------------------------------------------------------------------ output
    def columns(self) -> dict[str, np.ndarray]:
        """All stored signals as ``{name: (n_t,) array}``, starting with ``t``."""
        out = {"t": self.t}
        for name in self.names():
            if name[:1] in "xy" and name[1:] in POINTS and name not in self.coords:
                continue
            if self.signal_times(name) is not self.t:
                continue
            out[name] = self[name]
        return out

    def save(self, path: str | Path) -> Path:
        """Save to ``.npz`` (arrays and statistics) or ``.csv`` (one column per signal).

        The file is written atomically (:func:`crane_lti.outputs.atomic_write`): a write
        that fails halfway leaves a previous file of that name as it was.

        Parameters
        ----------
        path : str or Path
            File name; the suffix chooses the format.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        ValueError
            If the suffix is neither ``.npz`` nor ``.csv``.
        """
        path = Path(path)
        cols = self.columns()
        if path.suffix == ".npz":
            stats = {f"stats_{k}": np.asarray(v if v is not None else np.nan)
                     for k, v in self.stats.items()}
            for key, group in self.signals.items():
                stats[f"{key}_t"] = group.t
                for i, n in enumerate(group.names):
                    stats[n] = group.values[:, i]
            arrays = {**cols, **stats, "model": np.asarray(self.model),
                      "coords": np.asarray(self.coords)}
            atomic_write(path, lambda fh: np.savez(fh, **arrays))
        elif path.suffix == ".csv":
            names = list(cols)
            data = np.column_stack([cols[n] for n in names])
            atomic_write(path, lambda fh: _write_csv(fh, names, data))
        else:
            raise ValueError(f"path must end in .npz or .csv, got {path.name!r}")
        return path

    def animate(self, path: str | Path, *, fps: int = 10, speed: float = 10.0, sea=None,
                elevation=None, dpi: int = 80) -> Path:
        """Write an animation of this run (GIF, or MP4 where ffmpeg exists).

        Delegates to :func:`crane_lti.plotting.animation.animate`: boat, mast, arm,
        cable, rod and load from the one kinematic description, the sea surface and a
        time stamp.

        Parameters
        ----------
        path : str or Path
            Output file, ``.gif`` or ``.mp4``.
        fps : int, optional
            Frames per second (1 to 60).
        speed : float, optional
            Simulated seconds per second of animation (> 0).
        sea : crane_lti.models.waves.Sea or crane_lti.models.waves.WaveForces, optional
            The sea of a run with waves (its elevation is drawn); default flat.
        elevation : callable, optional
            ``eta(x, t)`` [m] instead of ``sea``.
        dpi : int, optional
            Resolution of the frames.

        Returns
        -------
        Path
            The file written.

        Examples
        --------
        >>> res.animate("crane.gif", fps=10, speed=10.0)  # doctest: +SKIP
        """

        return animate(self, path, fps=fps, speed=speed, elevation=elevation, dpi=dpi,
                       sea=sea)

    def plot(self, kind: str = "coordinates", **kwargs):
        """Plot figure 1.1 (``"coordinates"``), 1.2 (``"multipliers"``) or 1.3
        (``"constraints"``); see :mod:`crane_lti.plotting.simulation`.

        Parameters
        ----------
        kind : str, optional
            Which figure.
        **kwargs
            Passed to the plotting function (``plot_coordinates(overlay=, labels=)``,
            ``plot_constraints(log=)``).

        Returns
        -------
        matplotlib.figure.Figure
        """

        funcs = {"coordinates": sp.plot_coordinates, "multipliers": sp.plot_multipliers,
                 "constraints": sp.plot_constraints}
        check_names(kind, tuple(funcs), "plot kind")
        return funcs[kind](self, **kwargs)
