"""The load cases of the report: the seed scenario (section 1.7) and the measured
boat motion of section 2.3 (``docs/parameters.md``).

The input functions return plain callables of time that accept scalars or arrays, so
they serve the simulators, the inverse dynamics and the plots alike.
:func:`seed_initial_state`, :func:`seed_scenario_simulation` and
:func:`compare_stabilizations` set up and run the seed scenario; the Problem 2
equilibrium it starts from is written once, :data:`PROBLEM2_EQUILIBRIUM`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from crane_lti.analysis.equilibria import solve_equilibrium
from crane_lti.checks import check_names
from crane_lti.models.dependent import DependentModel
from crane_lti.models.nonlinear import CraneModel
from crane_lti.simulation.front import simulate
from crane_lti.simulation.options import STABILIZATIONS, SimOptions
from crane_lti.simulation.result import SimulationResult

__all__ = ["ramp", "seed_inputs", "MeasuredMotion", "measured_motion_2_3",
           "PROBLEM2_EQUILIBRIUM", "seed_initial_state", "seed_scenario_simulation",
           "compare_stabilizations"]

#: The first Problem 2 equilibrium (y1, th1, th2), as printed in the report.
PROBLEM2_EQUILIBRIUM = (-0.008309, -0.057657, -0.028829)


def ramp(t, t0: float, t1: float, final: float) -> np.ndarray:
    """Linear ramp from 0 at ``t0`` to ``final`` at ``t1``, held afterwards.

    Parameters
    ----------
    t : float or array_like
        Time [s].
    t0, t1 : float
        Start and end of the ramp [s], ``t1 > t0``.
    final : float
        Value reached at ``t1`` and held.

    Returns
    -------
    numpy.ndarray
        Same shape as ``t``.
    """
    if not t1 > t0:
        raise ValueError(f"ramp needs t1 > t0, got t0={t0!r}, t1={t1!r}")
    return final * np.clip((np.asarray(t, dtype=float) - t0) / (t1 - t0), 0.0, 1.0)


def seed_inputs(
    wave_amplitude: float = 1e8,
    wave_frequency: float = 0.1,
    torque: float = 8e7,
    force: float = 1e7,
    ramp_window: tuple[float, float] = (15.0, 50.0),
) -> Callable[[np.ndarray], np.ndarray]:
    """Inputs ``u(t) = (Fw1, Fw2, M, F)`` of the seed scenario of section 1.7.

    ``Fw1 = A sin^2(w t + pi/4)``, ``Fw2 = A sin^2(w t)``; M and F ramp linearly from 0
    over ``ramp_window`` and are held afterwards.

    Parameters
    ----------
    wave_amplitude : float, optional
        A [N].
    wave_frequency : float, optional
        w [rad/s].
    torque : float, optional
        Final motor torque M [N m].
    force : float, optional
        Final telescope force F [N].
    ramp_window : tuple of float, optional
        (start, end) of the M and F ramps [s].

    Returns
    -------
    callable
        ``u(t)`` returning shape ``t.shape + (4,)``.
    """
    t0, t1 = ramp_window

    def u(t):
        t = np.asarray(t, dtype=float)
        return np.stack(
            [
                wave_amplitude * np.sin(wave_frequency * t + np.pi / 4) ** 2,
                wave_amplitude * np.sin(wave_frequency * t) ** 2,
                ramp(t, t0, t1, torque),
                ramp(t, t0, t1, force),
            ],
            axis=-1,
        )

    return u


@dataclass(frozen=True)
class MeasuredMotion:
    """Harmonic boat motion ``y1 = y0 + ay sin(w t + py)``, ``th1 = t0 + at sin(w t + pt)``.

    Parameters
    ----------
    y_offset, y_amplitude, y_phase : float
        Heave offset [m], amplitude [m] and phase [rad].
    th_offset, th_amplitude, th_phase : float
        Pitch offset [rad], amplitude [rad] and phase [rad].
    omega : float
        Frequency [rad/s].
    """

    y_offset: float
    y_amplitude: float
    y_phase: float
    th_offset: float
    th_amplitude: float
    th_phase: float
    omega: float

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boat coordinates and their first and second derivatives, exact.

        Parameters
        ----------
        t : float or array_like
            Time [s].

        Returns
        -------
        q, qd, qdd : numpy.ndarray
            Each of shape ``t.shape + (2,)``, columns (y1, th1).
        """
        t = np.asarray(t, dtype=float)
        w = self.omega
        py = w * t + self.y_phase
        pt = w * t + self.th_phase
        q = np.stack(
            [
                self.y_offset + self.y_amplitude * np.sin(py),
                self.th_offset + self.th_amplitude * np.sin(pt),
            ],
            axis=-1,
        )
        qd = np.stack(
            [w * self.y_amplitude * np.cos(py), w * self.th_amplitude * np.cos(pt)], axis=-1
        )
        qdd = np.stack(
            [-(w**2) * self.y_amplitude * np.sin(py), -(w**2) * self.th_amplitude * np.sin(pt)],
            axis=-1,
        )
        return q, qd, qdd


def measured_motion_2_3() -> MeasuredMotion:
    """The measured motion of section 2.3 (offsets reconstructed: docs/parameters.md).

    ``y1 = 1.55 + 1.16 sin(0.2 t - pi/4)``, ``th1 = -0.06 + 0.09 sin(0.2 t + pi/6)``.
    """
    return MeasuredMotion(1.55, 1.16, -np.pi / 4, -0.06, 0.09, np.pi / 6, 0.2)


def seed_initial_state(params=None) -> np.ndarray:
    """Rest state at the static equilibrium of the 4-DOF model with zero inputs.

    The equilibrium reached from ``(q_e, s = 20 - 2 sin th2)``, q_e the first Problem 2
    equilibrium: the stable one nearest to it (checked against
    :func:`crane_lti.analysis.equilibria.find_equilibria` in the tests).

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).

    Returns
    -------
    numpy.ndarray, shape (8,)
        ``(y1, th1, th2, s, 0, 0, 0, 0)``.

    Raises
    ------
    ConvergenceError
        If the root finder fails.
    """

    y1, th1, th2 = PROBLEM2_EQUILIBRIUM
    q = solve_equilibrium(CraneModel(params), [y1, th1, th2, 20.0 - 2.0 * np.sin(th2)])
    return np.concatenate([q, np.zeros(4)])


def seed_scenario_simulation(params=None, *, t_eval=None,
                             options: SimOptions | None = None) -> SimulationResult:
    """Simulate the seed scenario (300 s, output every 1 s) on the dependent model.

    300 s from rest at :func:`seed_initial_state`, inputs :func:`seed_inputs`,
    Baumgarte ``alpha = 10, beta = 1`` and the default tolerances of
    :func:`crane_lti.simulation.simulate`.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (defaults if omitted).
    t_eval : array_like, optional
        Output times (default every 1 s, 0 to 300 s).
    options : SimOptions, optional
        The numerics (e.g. ``SimOptions(stabilization="projection", rtol=1e-10)``).

    Returns
    -------
    SimulationResult
    """

    t_eval = np.arange(0.0, 301.0, 1.0) if t_eval is None else t_eval
    return simulate(DependentModel(params), (0.0, 300.0), seed_initial_state(params),
                    seed_inputs(), t_eval=t_eval, options=options)


def compare_stabilizations(
    model,
    t_span: tuple[float, float],
    x0,
    inputs=None,
    stabilizations: Sequence[str] = ("baumgarte", "projection", "none"),
    *,
    t_eval=None,
    options: SimOptions | None = None,
) -> dict[str, dict]:
    """Run the same simulation with several stabilizations and tabulate the drift.

    Parameters
    ----------
    model : DependentModel
        The dependent model.
    t_span : (float, float)
        Time span [s].
    x0 : array_like
        Initial state (see :func:`crane_lti.simulation.simulate`).
    inputs : optional
        Inputs (see :func:`crane_lti.simulation.simulate`).
    stabilizations : sequence of str, optional
        Values of ``stabilization`` to compare (from ``STABILIZATIONS``).
    t_eval : array_like, optional
        Output times (see :func:`crane_lti.simulation.simulate`).
    options : SimOptions, optional
        The other numerics (``rtol``, ``method``, ...); its ``stabilization`` is
        replaced by each of ``stabilizations``.

    Returns
    -------
    dict
        ``{stabilization: {"max_abs_h", "max_abs_hdot", "nfev", "nsteps",
        "wall_time_s", "result"}}``.
    """

    if not isinstance(model, DependentModel):
        raise TypeError(f"model must be a DependentModel, got {type(model).__name__}")
    check_names(list(stabilizations), STABILIZATIONS, "stabilization")
    options = SimOptions() if options is None else options
    out = {}
    for stab in stabilizations:
        r = simulate(model, t_span, x0, inputs, t_eval=t_eval,
                     options=replace(options, stabilization=stab))
        out[stab] = {
            "max_abs_h": r.max_abs_h,
            "max_abs_hdot": float(np.max(np.abs(r.hdot))),
            "nfev": r.stats.nfev,
            "nsteps": r.stats.nsteps,
            "wall_time_s": r.stats.wall_time_s,
            "result": r,
        }
    return out
