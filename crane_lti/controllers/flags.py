"""What a closed-loop analysis should say out loud: pole labels and flags.

* **Pole labels by physical meaning.** :func:`pole_labels` names each closed-loop pole
  after the group of states that carries the largest share of its eigenvector:
  ``boat heave/pitch`` (``y1``, ``th1`` and their rates), ``arm`` (``th2``), ``rod and
  load`` (``s``), ``actuator`` (actuator lag, the applied-command memory and the
  computation delay of :mod:`crane_lti.controllers.loops`: ``<command>_actuator``,
  ``_applied_prev``, ``_delayed``, ``_delayed2``, ..., a design model's ``_prev``,
  ``_prev2``), ``wave model`` (the
  controller's disturbance-model states: wave forces and input biases, ``Fw1_bias``,
  ``Fw1_c0``, ``Fw1_f2``, ``M_bias`` and their estimates), ``estimator error`` (the
  estimates ``<state>_pred`` / ``<state>_hat`` of plant states, taken as errors
  ``x_hat - x``) and ``controller`` (other controller states, e.g. a servo's internal
  model ``<signal>_im<j>``); a state of none of these keeps its own name. The share of
  a group is its part of the pole's participation factors ``|l_ki r_ik|`` (right times
  left eigenvector: independent of the states' units and of balancing, so metres,
  radians and newton metres compare).
* **Flags** for low damping and thin margins, against :class:`Thresholds` defined once
  here (:data:`DEFAULT_THRESHOLDS`: closed-loop damping ``zeta < 0.1``, MIMO or
  loop-at-a-time disk margin ``alpha < 0.3``, delay margin below one sample, or 0.1 s
  for a continuous loop), and for an unstable closed or open loop:
  :func:`loop_flags` of a :class:`~crane_lti.controllers.FeedbackLoop`, or
  :func:`pole_flags`, :func:`margin_flags`, :func:`open_loop_flags` of results already
  computed. Each :class:`Flag` names what is flagged, its value, the threshold and a
  one-line message.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import control
import numpy as np

from crane_lti.analysis.modal import DiscreteEigenAnalysis, EigenAnalysis
from crane_lti.checks import as_float
from crane_lti.controllers.margins import LoopMargins

__all__ = [
    "DEFAULT_THRESHOLDS",
    "FLAG_KINDS",
    "MODE_GROUPS",
    "Flag",
    "Thresholds",
    "format_flags",
    "label_poles",
    "loop_flags",
    "margin_flags",
    "mode_shares",
    "open_loop_flags",
    "pole_flags",
    "pole_labels",
    "state_group",
    "unstable_poles",
]


# ------------------------------------------------------------------ thresholds
@dataclass(frozen=True)
class Thresholds:
    """When a closed-loop analysis raises a flag (one set for the whole toolbox).

    Attributes
    ----------
    damping : float
        A closed-loop pole with damping ratio ``zeta`` below this is flagged (0.1:
        an oscillation that decays by less than half in a period).
    disk_margin : float
        A balanced disk margin ``alpha`` below this (MIMO, or of one loop with the
        others closed) is flagged (0.3: gain ``+-2.6 dB``, phase ``+-17 deg``).
    delay_margin_samples : float
        A sampled loop whose delay margin is below this many samples is flagged (1: one
        unmodelled sample of computation delay destabilizes it).
    delay_margin_seconds : float
        The same for a continuous loop [s] (0.1 s, the headline's sample period).
    """

    damping: float = 0.1
    disk_margin: float = 0.3
    delay_margin_samples: float = 1.0
    delay_margin_seconds: float = 0.1

    def __post_init__(self) -> None:
        as_float(self.damping, "damping", low=0.0, high=1.0)
        as_float(self.disk_margin, "disk_margin", low=0.0)
        as_float(self.delay_margin_samples, "delay_margin_samples", low=0.0)
        as_float(self.delay_margin_seconds, "delay_margin_seconds", low=0.0)


#: The thresholds of the toolbox: the pole table, :func:`loop_flags`, the summary and
#: the report use these unless given others.
DEFAULT_THRESHOLDS = Thresholds()

#: What a :class:`Flag` can be about.
FLAG_KINDS: tuple[str, ...] = ("closed_loop_unstable", "damping", "disk_margin",
                               "loop_disk_margin", "delay_margin", "open_loop_unstable")


@dataclass(frozen=True)
class Flag:
    """One thing a loop analysis flags.

    Attributes
    ----------
    what : str
        One of :data:`FLAG_KINDS`.
    subject : str
        What it is about: the loop's name, a channel (``"M"``), the channels together
        (``"M, F"``) or poles (``"poles 27-28 (actuator)"``).
    value : float
        The value flagged (``zeta``, ``alpha``, samples or seconds, ``max |z|`` or
        ``max Re(s)``, a number of poles).
    threshold : float
        The threshold it is compared with.
    message : str
        One line a person can quote.
    """

    what: str
    subject: str
    value: float
    threshold: float
    message: str

    def __post_init__(self) -> None:
        if self.what not in FLAG_KINDS:
            raise ValueError(f"what must be one of {FLAG_KINDS}, got {self.what!r}")

    def __str__(self) -> str:
        return self.message

    def as_dict(self) -> dict:
        """The flag as a JSON-ready dict (``what``, ``subject``, ``value``, ...).

        Returns
        -------
        dict
        """
        return {"what": self.what, "subject": self.subject, "value": float(self.value),
                "threshold": float(self.threshold), "message": self.message}


def _samples(n: float) -> str:
    return f"{n:g} sample" + ("" if n == 1 else "s")


def format_flags(flags: Sequence[Flag], thresholds: Thresholds = DEFAULT_THRESHOLDS) -> str:
    """The flags one per line, or a line saying there are none (with the thresholds).

    Parameters
    ----------
    flags : sequence of Flag
        E.g. from :func:`loop_flags`.
    thresholds : Thresholds, optional
        Named in the line printed when nothing is flagged.

    Returns
    -------
    str
    """
    if not flags:
        t = thresholds
        return (f"no flags (closed-loop zeta >= {t.damping:g}, disk alpha >= "
                f"{t.disk_margin:g}, delay margin >= {_samples(t.delay_margin_samples)} or "
                f"{t.delay_margin_seconds:g} s, stable closed and open loop)")
    return "\n".join(f"- {f.message}" for f in flags)


# ------------------------------------------------------------------ pole labels
#: The groups a closed-loop pole is labelled with (a state of none of them keeps its
#: own name).
MODE_GROUPS: tuple[str, ...] = ("boat heave/pitch", "arm", "rod and load", "actuator",
                                "wave model", "estimator error", "controller")
_COORDINATE_GROUPS = {"y1": "boat heave/pitch", "th1": "boat heave/pitch", "th2": "arm",
                      "s": "rod and load"}
_ESTIMATE = ("_pred", "_hat")
_COMMAND_STATE = re.compile(
    r"^(?P<signal>.+?)_(actuator|applied_prev|delayed(\d+)?|prev(\d+)?|command)$")
_DISTURBANCE_STATE = re.compile(r"^(?P<signal>.+?)_(bias|[csf]\d+)$")
_INTERNAL_MODEL = re.compile(r"^.+_im\d+$")


def state_group(name: str) -> tuple[str, str | None]:
    """The group of one state of a loop, and the plant state it estimates.

    Parameters
    ----------
    name : str
        A state name of a closed loop (a controller's state may carry the prefix
        ``controller_``).

    Returns
    -------
    group : str
        One of :data:`MODE_GROUPS`, or ``name`` itself for a state of none of them.
    estimated : str or None
        For an estimate of a plant state (``y1_pred``, ``s_dot_hat``) the plant state
        (``y1``, ``s_dot``), else None.

    Examples
    --------
    >>> state_group("th2_dot"), state_group("Fw1_c0_pred"), state_group("M_applied_prev")
    (('arm', None), ('wave model', None), ('actuator', None))
    >>> state_group("y1_pred")
    ('estimator error', 'y1')
    >>> state_group("M_delayed2"), state_group("controller_F_prev2_hat")
    (('actuator', None), ('actuator', None))
    """
    base = name.removeprefix("controller_")
    estimate = next((s for s in _ESTIMATE if base.endswith(s)), None)
    if estimate is not None:
        base = base[: -len(estimate)]
    coordinate = base.removesuffix("_dot")
    if coordinate in _COORDINATE_GROUPS:
        if estimate is not None:
            return "estimator error", base
        return _COORDINATE_GROUPS[coordinate], None
    if _COMMAND_STATE.match(base):
        return "actuator", None
    if _DISTURBANCE_STATE.match(base):
        return "wave model", None
    if _INTERNAL_MODEL.match(base):
        return "controller", None
    return name, None


def mode_shares(eigen: EigenAnalysis) -> tuple[tuple[str, ...], np.ndarray]:
    """Share of each pole carried by each group of states (participation factors).

    The participation of state ``i`` in pole ``k`` is ``|l_ki r_ik|`` (``r_k`` the right
    and ``l_k`` the left eigenvector, ``l_k r_k = 1``): independent of the units of
    the states. It is taken in coordinates where the estimates of plant states are
    estimation errors ``x_hat - x`` (a pole of the regulator moves ``x`` and ``x_hat``
    together, one of the estimator moves the error), and summed over each group of
    :func:`state_group`. The estimate and its state must therefore be in the same
    units: SI states (``loop.closed_loop(balanced=False)``), not the balanced
    realization, which scales them differently.

    Parameters
    ----------
    eigen : EigenAnalysis
        Of a closed loop in its SI states (a named StateSpace with the loop's state
        names, e.g. ``eigen_analysis(loop.closed_loop(balanced=False))``, as
        :meth:`FeedbackLoop.eigen_analysis` does): ``shapes`` are whole eigenvectors.

    Returns
    -------
    groups : tuple of str
        The groups present, in the order of :data:`MODE_GROUPS` (then other names).
    shares : numpy.ndarray, shape (n_groups, n_poles)
        Columns sum to 1.
    """
    info = [state_group(c) for c in eigen.coords]
    V = np.asarray(eigen.shapes, dtype=complex)
    if V.shape != (len(info), len(info)):
        raise ValueError("eigen.shapes must be whole eigenvectors over eigen.coords "
                         "(the eigen analysis of a StateSpace)")
    index = {c: i for i, c in enumerate(eigen.coords)}
    E = V.copy()
    for i, (_, estimated) in enumerate(info):
        if estimated is not None and estimated in index:
            E[i] = V[i] - V[index[estimated]]
    # left eigenvectors: the rows of E^-1, computed with the rows of E equilibrated (a
    # change of units, which leaves the products as they are); pinv for an exactly
    # defective pole (parallel eigenvectors)
    rows = np.abs(E).max(axis=1, keepdims=True)
    E = E / np.where(rows > 0, rows, 1.0)
    try:
        left = np.linalg.inv(E)
    except np.linalg.LinAlgError:
        left = np.linalg.pinv(E)
    P = np.abs(left.T * E)
    present = [g for g in MODE_GROUPS if any(i[0] == g for i in info)]
    present += list(dict.fromkeys(i[0] for i in info if i[0] not in MODE_GROUPS))
    shares = np.array([P[[k for k, i in enumerate(info) if i[0] == g]].sum(axis=0)
                       for g in present]).reshape(len(present), V.shape[1])
    total = shares.sum(axis=0, keepdims=True)
    return tuple(present), shares / np.where(total > 0, total, 1.0)


def pole_labels(eigen: EigenAnalysis) -> tuple[str, ...]:
    """The physical label of each pole: the group with the largest share (:func:`mode_shares`).

    Parameters
    ----------
    eigen : EigenAnalysis
        Of a closed loop in its SI states.

    Returns
    -------
    tuple of str
    """
    groups, shares = mode_shares(eigen)
    if not groups:
        return ()
    return tuple(groups[i] for i in np.argmax(shares, axis=0))


def _real_negative(eigen: EigenAnalysis) -> np.ndarray:
    """Discrete poles on the negative real axis (ringing at the Nyquist frequency)."""
    z = np.asarray(eigen.eigenvalues, dtype=complex)
    if not isinstance(eigen, DiscreteEigenAnalysis):
        return np.zeros(z.shape, dtype=bool)
    return (z.real < 0) & (np.abs(z.imag) <= 1e-12 * np.maximum(np.abs(z), 1e-300))


def _pole_notes(eigen: EigenAnalysis, thresholds: Thresholds) -> tuple[str, ...]:
    if isinstance(eigen, DiscreteEigenAnalysis):
        margin = np.abs(eigen.eigenvalues) - 1.0
    else:
        margin = np.asarray(eigen.eigenvalues).real
    ringing = _real_negative(eigen)
    notes = []
    for k, zeta in enumerate(eigen.zeta):
        if margin[k] >= -eigen.tol:
            notes.append("unstable" if margin[k] > eigen.tol else "marginal")
        elif np.isfinite(zeta) and zeta < thresholds.damping:
            notes.append(f"zeta < {thresholds.damping:g}" + (" (Nyquist)" if ringing[k] else ""))
        else:
            notes.append("")
    return tuple(notes)


def label_poles(eigen: EigenAnalysis, thresholds: Thresholds = DEFAULT_THRESHOLDS
                ) -> EigenAnalysis:
    """The eigen analysis with physical labels and a note per flagged pole.

    Parameters
    ----------
    eigen : EigenAnalysis
        Of a closed loop in its SI states.
    thresholds : Thresholds, optional
        The damping threshold of the notes.

    Returns
    -------
    EigenAnalysis
        The same (or :class:`DiscreteEigenAnalysis`) with ``labels`` (the ``dominant``
        column of the table) and ``notes`` (its ``flag`` column: ``unstable``,
        ``marginal``, ``zeta < 0.1``, ``(Nyquist)`` on the negative real axis).
    """
    return replace(eigen, labels=pole_labels(eigen), notes=_pole_notes(eigen, thresholds))


# ------------------------------------------------------------------ flags
def unstable_poles(sys: control.StateSpace, tol: float = 1e-9) -> int:
    """Number of poles outside the unit circle (discrete) or in the right half-plane.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete.
    tol : float, optional
        ``|z| > 1 + tol``, or ``Re(s) > tol max(1, max |s|)``.

    Returns
    -------
    int
    """
    lam = np.linalg.eigvals(np.asarray(sys.A, dtype=float)) if sys.nstates else np.zeros(0)
    if control.isctime(sys, strict=True):
        return int(np.sum(lam.real > tol * max(1.0, float(np.abs(lam).max(initial=0.0)))))
    return int(np.sum(np.abs(lam) > 1.0 + tol))


def _outside(n: int, discrete: bool) -> str:
    """``"2 poles outside the unit circle"`` or ``"1 pole in the right half-plane"``."""
    where = "outside the unit circle" if discrete else "in the right half-plane"
    return f"{n} pole{'' if n == 1 else 's'} {where}"


def _pole_subject(eigen: EigenAnalysis, k: int, labels: Sequence[str]) -> tuple[str, int]:
    """``"pole k"`` or ``"poles k-(k+1)"`` for a conjugate pair, and the pair's size."""
    lam = np.asarray(eigen.eigenvalues, dtype=complex)
    pair = (k + 1 < lam.size and lam[k].imag > 0
            and abs(lam[k + 1] - np.conj(lam[k])) <= 1e-9 * max(abs(lam[k]), 1.0))
    name = f"poles {k + 1}-{k + 2}" if pair else f"pole {k + 1}"
    return f"{name} ({labels[k]})", 2 if pair else 1


def pole_flags(eigen: EigenAnalysis, thresholds: Thresholds = DEFAULT_THRESHOLDS, *,
               name: str = "closed loop") -> list[Flag]:
    """Flags of the closed-loop poles: instability and damping below the threshold.

    Parameters
    ----------
    eigen : EigenAnalysis
        Of the closed loop (labelled by :func:`label_poles`, or labelled here).
    thresholds : Thresholds, optional
        ``thresholds.damping``.
    name : str, optional
        Name of the loop, in the messages.

    Returns
    -------
    list of Flag
        ``closed_loop_unstable`` (at most one), then one ``damping`` flag per pole or
        conjugate pair with ``zeta < thresholds.damping`` (lowest first).
    """
    discrete = isinstance(eigen, DiscreteEigenAnalysis)
    labels = eigen.labels if eigen.labels is not None else pole_labels(eigen)
    lam = np.asarray(eigen.eigenvalues, dtype=complex)
    flags = []
    beyond = _beyond(eigen)
    if not eigen.stable and lam.size:
        worst = float(np.abs(lam).max() if discrete else lam.real.max())
        what = "max |z|" if discrete else "max Re(s)"
        groups = ", ".join(dict.fromkeys(labels[k] for k in np.flatnonzero(beyond)))
        flags.append(Flag("closed_loop_unstable", name, worst, 1.0 if discrete else 0.0,
                          f"{name}: closed loop {eigen.stability} ({what} = {worst:.6g}; "
                          f"{_outside(int(beyond.sum()), discrete)}"
                          + (f": {groups})" if groups else ")")))
    ringing, low, k = _real_negative(eigen), [], 0
    while k < lam.size:
        subject, size = _pole_subject(eigen, k, labels)
        zeta = float(eigen.zeta[k])
        if not beyond[k] and np.isfinite(zeta) and zeta < thresholds.damping:
            where = (f"z = {lam[k].real:.4g}" if discrete and ringing[k] else
                     f"{'z' if discrete else 's'} = {lam[k]:.4g}")
            extra = (f", rings at the Nyquist frequency pi/dt = {np.pi / eigen.dt:.4g} rad/s"
                     if ringing[k] else f", wn = {eigen.wn[k]:.4g} rad/s")
            low.append(Flag("damping", subject, zeta, thresholds.damping,
                            f"{name}: {subject} at {where}: damping zeta = {zeta:.3f} < "
                            f"{thresholds.damping:g}{extra}"))
        k += size
    return flags + sorted(low, key=lambda f: f.value)


def _beyond(eigen: EigenAnalysis) -> np.ndarray:
    """Poles on or beyond the stability boundary (within the analysis' tolerance)."""
    lam = np.asarray(eigen.eigenvalues, dtype=complex)
    if isinstance(eigen, DiscreteEigenAnalysis):
        return np.abs(lam) - 1.0 >= -eigen.tol
    return lam.real >= -eigen.tol


def margin_flags(margins: LoopMargins, thresholds: Thresholds = DEFAULT_THRESHOLDS
                 ) -> list[Flag]:
    """Flags of thin margins: MIMO and loop-at-a-time disk margins, delay margins.

    Parameters
    ----------
    margins : LoopMargins
        E.g. ``loop.margins()``.
    thresholds : Thresholds, optional
        ``disk_margin``, ``delay_margin_samples`` (sampled) or ``delay_margin_seconds``.

    Returns
    -------
    list of Flag
        ``disk_margin`` (MIMO), ``loop_disk_margin`` and ``delay_margin`` per channel.
    """
    m, t, flags = margins, thresholds, []
    both = ", ".join(m.channels)
    if m.disk_margin < t.disk_margin:
        flags.append(Flag("disk_margin", both, m.disk_margin, t.disk_margin,
                          f"{m.name}: MIMO disk margin ({both} together) alpha = "
                          f"{m.disk_margin:.4f} < {t.disk_margin:g} (gain "
                          f"+-{m.disk_gain_margin_db:.2f} dB, phase "
                          f"+-{m.disk_phase_margin:.1f} deg, at {m.disk_frequency:.4g} rad/s)"))
    for i, c in enumerate(m.channels):
        a = float(m.loop_disk_margin[i])
        if a < t.disk_margin:
            flags.append(Flag("loop_disk_margin", c, a, t.disk_margin,
                              f"{m.name}: disk margin of loop {c} (others closed) alpha = "
                              f"{a:.4f} < {t.disk_margin:g}"))
        d = float(m.delay_margin[i])
        if m.dt:
            value, limit = d / m.dt, t.delay_margin_samples
            text = f"{value:.3g} samples ({d:.4g} s) < {_samples(limit)}"
        else:
            value, limit = d, t.delay_margin_seconds
            text = f"{value:.4g} s < {limit:g} s"
        if value < limit:
            flags.append(Flag("delay_margin", c, value, limit,
                              f"{m.name}: delay margin of loop {c} = {text}"))
    return flags


def open_loop_flags(n_unstable: int, *, dt: float, name: str) -> list[Flag]:
    """The flag of an unstable open loop (the reference of open-versus-closed comparisons).

    Parameters
    ----------
    n_unstable : int
        Open-loop poles outside the unit circle (or in the right half-plane).
    dt : float
        Sample period [s] (0: continuous).
    name : str
        Name of the loop.

    Returns
    -------
    list of Flag
        Empty for a stable open loop.
    """
    if n_unstable <= 0:
        return []
    return [Flag("open_loop_unstable", name, float(n_unstable), 0.0,
                 f"{name}: open loop (commands held at the operating point) unstable: "
                 f"{_outside(n_unstable, bool(dt))}; the open-versus-closed "
                 "comparison is against an unstable reference")]


class AnalysedLoop(Protocol):
    """What :func:`loop_flags` reads of a loop (a ``FeedbackLoop``)."""

    name: str

    @property
    def dt(self) -> float:
        """Sample period [s] (0: continuous)."""

    def eigen_analysis(self, tol: float | None = None, thresholds: Thresholds = ...
                       ) -> EigenAnalysis:
        """The closed-loop poles, labelled."""

    def margins(self, omega=None) -> LoopMargins:
        """The margins at the actuator inputs."""

    def open_loop(self) -> control.StateSpace:
        """The plant side with the commands held."""


def loop_flags(loop: AnalysedLoop, thresholds: Thresholds = DEFAULT_THRESHOLDS, *,
               margins: LoopMargins | None = None, eigen: EigenAnalysis | None = None,
               omega=None) -> list[Flag]:
    """Every flag of a loop: closed-loop stability and damping, margins, open loop.

    Parameters
    ----------
    loop : FeedbackLoop
        The loop.
    thresholds : Thresholds, optional
        Default :data:`DEFAULT_THRESHOLDS`.
    margins : LoopMargins, optional
        ``loop.margins(omega)`` if not given (about 2 s for the headline's loops).
    eigen : EigenAnalysis, optional
        ``loop.eigen_analysis()`` if not given.
    omega : array_like, optional
        Grid of the margins computed here [rad/s].

    Returns
    -------
    list of Flag
        :func:`pole_flags`, then :func:`margin_flags`, then :func:`open_loop_flags`.
    """
    eigen = loop.eigen_analysis(thresholds=thresholds) if eigen is None else eigen
    margins = loop.margins(omega) if margins is None else margins
    return (pole_flags(eigen, thresholds, name=loop.name) + margin_flags(margins, thresholds)
            + open_loop_flags(unstable_poles(loop.open_loop()), dt=loop.dt, name=loop.name))
