"""Waves and the wave forces at the hull points H1, H2.

Every wave load here is a sum of cosines, so one object type describes them all:

* :class:`Sea`: a long-crested sea, ``eta(x, t) = sum_i a_i cos(w_i t - k_i cos(mu) x + phi_i)``
  with deep-water dispersion ``k_i = w_i^2 / g`` and heading ``mu`` (direction of travel,
  0 = along +x). :func:`regular_sea` builds one component, :func:`jonswap_sea` an
  irregular sea from the JONSWAP spectrum (:func:`jonswap_spectrum`) with random phases
  and jittered frequencies.
* :class:`WaveForces`: the vertical forces ``(Fw1, Fw2)`` [N] as
  ``F_j(t) = mean_j + sum_i A_ji cos(w_i t + phase_ji)``. :func:`report_wave_forces` gives
  the report's ``sin^2`` forces; :func:`hull_wave_forces` turns a :class:`Sea` into the
  hydrostatic forces ``kw eta_j + dw deta_j/dt`` at H1 and H2, with a warning (or an
  error) for a sea mostly above 1 rad/s, beyond the hull model
  (:mod:`crane_lti.models.hull_validity`).

The arrays ``WaveForces.mean``, ``amplitudes``, ``omegas`` and ``phases`` are all a compiled
integrator needs (:meth:`WaveForces.as_arrays`): the forces depend on time only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from crane_lti.checks import as_array, as_bool, as_float, as_int
from crane_lti.models.geometry import Kinematics
from crane_lti.models.hull_validity import HULL_OMEGA_MAX, check_hull_validity, energy_share_above
from crane_lti.params import CraneParams

__all__ = [
    "GRAVITY",
    "SAMPLINGS",
    "Sea",
    "WaveForces",
    "hull_wave_forces",
    "jonswap_sea",
    "jonswap_spectrum",
    "regular_sea",
    "report_wave_forces",
]

#: Gravity [m/s^2] of the deep-water dispersion relation by default: the crane model's
#: (``CraneParams().g`` = 10), so that waves and crane live in one world (pass
#: ``g=9.81`` for standard gravity). With it a 30 m wave has 1.447 rad/s.
GRAVITY = CraneParams().g
#: How the elevation drives a hull point: at the point, or averaged over its half hull.
SAMPLINGS = ("point", "half_hull")
#: Evaluate sums of cosines in chunks of this many samples (bounded memory).
_CHUNK = 4096
#: Block length of the equally spaced fast path of the sums of cosines.
_BLOCK = 512


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def _uniform_step(t: np.ndarray) -> float | None:
    """The step of an equally spaced grid (to 4 ulp of its largest time), else None."""
    if t.size < 2 * _BLOCK:
        return None
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0:
        return None
    dev = np.abs(t - (t[0] + dt * np.arange(t.size))).max()
    return dt if dev <= 4.0 * np.finfo(float).eps * np.abs(t).max() else None


def _cos_sum(t: np.ndarray, amp: np.ndarray, omega: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """``sum_i amp[j, i] cos(omega[i] t + phase[j, i])`` for every t -> ``(n_t, m)``.

    On an equally spaced grid, ``exp(i w (t_b + j dt)) = exp(i w t_b) exp(i w j dt)`` in
    blocks of :data:`_BLOCK` samples: one complex product per sample and component
    instead of a cosine and a sine (about 10 times faster, same accuracy to a few ulp).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    out = np.empty((t.size, amp.shape[0]))
    dt = _uniform_step(t)
    if dt is not None:
        # Re(z c) = Re z Re c - Im z Im c, as one real product on z viewed as floats
        coef = (amp * np.exp(1j * phase)).T  # (n, m)
        weights = np.empty((2 * omega.size, amp.shape[0]))
        weights[0::2], weights[1::2] = coef.real, -coef.imag
        inner = np.exp(1j * np.outer(dt * np.arange(_BLOCK), omega))  # (B, n)
        for start in range(0, t.size, _BLOCK):
            stop = min(start + _BLOCK, t.size)
            z = inner[: stop - start] * np.exp(1j * omega * (t[0] + dt * start))
            out[start:stop] = z.view(float) @ weights
        return out
    # cos(w t + p) = cos(w t) cos p - sin(w t) sin p: one cos and one sin per (t, i)
    ac = (amp * np.cos(phase)).T  # (n, m)
    as_ = (amp * np.sin(phase)).T
    for start in range(0, t.size, _CHUNK):
        wt = np.outer(t[start : start + _CHUNK], omega)
        out[start : start + _CHUNK] = np.cos(wt) @ ac - np.sin(wt) @ as_
    return out


def _times(t) -> tuple[np.ndarray, bool]:
    arr = as_array(t, "t", real=True)
    if arr.ndim > 1:
        raise ValueError(f"t must be a scalar or a 1-D array of times [s], got shape {arr.shape}")
    return arr.reshape(-1), arr.ndim == 0


def jonswap_spectrum(omega, Hs: float, Tp: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP wave spectrum ``S(omega)`` [m^2 s/rad] (one-sided, in angular frequency).

    ``S = A_g 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4) gamma^r``, with ``wp = 2 pi / Tp``,
    ``r = exp(-(w - wp)^2 / (2 sigma^2 wp^2))``, ``sigma = 0.07`` for ``w <= wp`` and 0.09
    above, and the standard normalization ``A_g = 1 - 0.287 ln(gamma)`` (DNV-RP-C205). With
    it ``4 sqrt(m0)`` is only approximately ``Hs``: 1.0000 Hs at gamma 1, 1.0012 Hs at 3.3,
    0.991 Hs at 7 (use ``jonswap_sea(..., exact_m0=True)`` for an exact ``m0``).

    Parameters
    ----------
    omega : float or array_like
        Angular frequencies [rad/s], >= 0 (S(0) = 0).
    Hs : float
        Significant wave height [m], > 0.
    Tp : float
        Peak period [s], > 0.
    gamma : float, optional
        Peak enhancement factor, in [1, 10] (1 is Pierson-Moskowitz).

    Returns
    -------
    numpy.ndarray
        ``S(omega)``, same shape as ``omega``.

    Raises
    ------
    ValueError
        If an argument is out of range.
    """
    Hs = as_float(Hs, "Hs", low=0.0, low_open=True)
    Tp = as_float(Tp, "Tp", low=0.0, low_open=True)
    gamma = as_float(gamma, "gamma", low=1.0, high=10.0)
    w = as_array(omega, "omega", real=True)
    if np.any(w < 0):
        raise ValueError("omega must be >= 0 rad/s")
    wp = 2.0 * np.pi / Tp
    out = np.zeros_like(w)
    pos = w > 0
    wq = w[pos]
    sigma = np.where(wq <= wp, 0.07, 0.09)
    r = np.exp(-0.5 * ((wq - wp) / (sigma * wp)) ** 2)
    out[pos] = (
        (1.0 - 0.287 * np.log(gamma))
        * 5.0
        / 16.0
        * Hs**2
        * wp**4
        * wq**-5.0
        * np.exp(-1.25 * (wp / wq) ** 4)
        * gamma**r
    )
    return out


@dataclass(frozen=True, eq=False)
class Sea:
    """A long-crested sea: a sum of regular deep-water waves travelling along ``heading``.

    ``eta(x, t) = sum_i a_i cos(w_i t - k_i cos(heading) x + phi_i)``, ``k_i = w_i^2 / g``.

    Attributes
    ----------
    amplitudes : numpy.ndarray, shape (n,)
        Component amplitudes ``a_i`` [m] (>= 0).
    omegas : numpy.ndarray, shape (n,)
        Angular frequencies ``w_i`` [rad/s] (> 0).
    phases : numpy.ndarray, shape (n,)
        Phases ``phi_i`` [rad].
    heading : float
        Direction of travel [rad] from +x (0: along +x, pi: along -x, pi/2: beam sea,
        all x in phase).
    g : float
        Gravity of the dispersion relation [m/s^2].
    seed : int or None
        Entropy of the random draw (a :class:`numpy.random.SeedSequence` entropy) that
        made the phases and frequencies; None for a deterministic sea.
    kind : str
        ``"regular"``, ``"jonswap"`` or ``"custom"``.
    spectrum_params : dict
        ``{"Hs", "Tp", "gamma"}`` of a JONSWAP sea (empty otherwise).
    """

    amplitudes: np.ndarray
    omegas: np.ndarray
    phases: np.ndarray
    heading: float = 0.0
    g: float = GRAVITY
    seed: int | None = None
    kind: str = "custom"
    spectrum_params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = as_array(self.amplitudes, "amplitudes", real=True).reshape(-1)
        w = as_array(self.omegas, "omegas", real=True).reshape(-1)
        p = as_array(self.phases, "phases", real=True).reshape(-1)
        if not (a.shape == w.shape == p.shape) or a.size == 0:
            raise ValueError(
                "amplitudes, omegas and phases must be non-empty and of one length, got "
                f"{a.size}, {w.size}, {p.size}"
            )
        if np.any(a < 0):
            raise ValueError("amplitudes must be >= 0 m")
        if np.any(w <= 0):
            raise ValueError("omegas must be > 0 rad/s")
        object.__setattr__(self, "amplitudes", _frozen(a))
        object.__setattr__(self, "omegas", _frozen(w))
        object.__setattr__(self, "phases", _frozen(p))
        object.__setattr__(self, "heading", as_float(self.heading, "heading"))
        object.__setattr__(self, "g", as_float(self.g, "g", low=0.0, low_open=True))
        object.__setattr__(self, "spectrum_params", dict(self.spectrum_params))

    # ------------------------------------------------------------------ properties
    @property
    def wavenumbers(self) -> np.ndarray:
        """Deep-water wavenumbers ``k_i = w_i^2 / g`` [rad/m]."""
        return self.omegas**2 / self.g

    @property
    def m0(self) -> float:
        """Variance of the elevation ``sum a_i^2 / 2`` [m^2]."""
        return float(0.5 * np.sum(self.amplitudes**2))

    @property
    def hm0(self) -> float:
        """Spectral significant wave height ``4 sqrt(m0)`` [m]."""
        return float(4.0 * np.sqrt(self.m0))

    def energy_share_above(self, omega: float = HULL_OMEGA_MAX) -> float:
        """Share of the elevation energy ``m0`` in components above a frequency.

        Parameters
        ----------
        omega : float, optional
            The frequency [rad/s]; default 1 rad/s, the two-point hull model's limit
            (:mod:`crane_lti.models.hull_validity`).

        Returns
        -------
        float
            ``sum a_i^2 / 2`` over ``w_i > omega``, divided by :attr:`m0` (0 without energy).
        """
        return energy_share_above(self.amplitudes, self.omegas, omega)

    @property
    def components(self) -> dict[str, np.ndarray]:
        """The components as arrays: ``amplitude`` [m], ``omega`` [rad/s], ``phase`` [rad],
        ``wavenumber`` [rad/m]."""
        return {
            "amplitude": self.amplitudes.copy(),
            "omega": self.omegas.copy(),
            "phase": self.phases.copy(),
            "wavenumber": self.wavenumbers,
        }

    def as_dict(self) -> dict:
        """Plain description for results files: kind, parameters, seed, heading, size."""
        return {
            "kind": self.kind,
            **self.spectrum_params,
            "seed": self.seed,
            "heading": self.heading,
            "g": self.g,
            "n_components": int(self.omegas.size),
            "hm0": self.hm0,
        }

    # ------------------------------------------------------------------ evaluation
    def spectrum(self, omega) -> np.ndarray:
        """The target spectrum ``S(omega)`` [m^2 s/rad] the sea was drawn from.

        Parameters
        ----------
        omega : float or array_like
            Angular frequencies [rad/s].

        Returns
        -------
        numpy.ndarray

        Raises
        ------
        ValueError
            For a regular or custom sea (a line spectrum: see :attr:`components`).
        """
        if self.kind != "jonswap":
            raise ValueError(
                f"a {self.kind} sea has a line spectrum, not a density; use .components"
            )
        return jonswap_spectrum(omega, **self.spectrum_params)

    def _kx(self) -> np.ndarray:
        """Wavenumbers along x, ``k cos(heading)`` [rad/m]."""
        return self.wavenumbers * np.cos(self.heading)

    def _averaged(self, length: float) -> np.ndarray:
        """Amplitudes averaged over an interval of ``length``: ``a sin(z)/z``, z = k' L/2."""
        return self.amplitudes * np.sinc(self._kx() * length / (2.0 * np.pi))

    def _local(self, x: float, length: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Amplitudes and phases of the elevation at x (averaged over ``length``)."""
        return self._averaged(length), self.phases - self._kx() * x

    def _eval(self, x, t, length: float, rate: bool) -> np.ndarray:
        xa = as_array(x, "x", real=True)
        ta = as_array(t, "t", real=True)
        xb, tb = np.broadcast_arrays(xa, ta)
        shape = xb.shape
        xf, tf = xb.reshape(-1), tb.reshape(-1)
        kx = self._kx()
        amp = self._averaged(length)
        if rate:
            amp = amp * self.omegas
        out = np.empty(xf.size)
        for start in range(0, xf.size, _CHUNK):
            sl = slice(start, start + _CHUNK)
            theta = np.outer(tf[sl], self.omegas) - np.outer(xf[sl], kx) + self.phases
            out[sl] = (-np.sin(theta) if rate else np.cos(theta)) @ amp
        return out.reshape(shape)

    def elevation(self, x, t) -> np.ndarray:
        """Wave elevation ``eta(x, t)`` [m].

        Parameters
        ----------
        x : float or array_like
            Horizontal position [m].
        t : float or array_like
            Time [s]; broadcast against ``x``.

        Returns
        -------
        numpy.ndarray
            Shape of ``broadcast(x, t)``.
        """
        return self._eval(x, t, 0.0, rate=False)

    def elevation_rate(self, x, t) -> np.ndarray:
        """Rate ``d eta / dt (x, t)`` [m/s], exact.

        Parameters
        ----------
        x : float or array_like
            Horizontal position [m].
        t : float or array_like
            Time [s]; broadcast against ``x``.

        Returns
        -------
        numpy.ndarray
        """
        return self._eval(x, t, 0.0, rate=True)

    def mean_elevation(self, x, t, length: float) -> np.ndarray:
        """Elevation averaged over ``[x - length/2, x + length/2]`` [m], closed form.

        Each component's average is the component at ``x`` times
        ``sinc = sin(k' L/2) / (k' L/2)``, ``k' = k cos(heading)``.

        Parameters
        ----------
        x : float or array_like
            Centre of the interval [m].
        t : float or array_like
            Time [s]; broadcast against ``x``.
        length : float
            Interval length L [m], >= 0 (0 gives :meth:`elevation`).

        Returns
        -------
        numpy.ndarray
        """
        length = as_float(length, "length", low=0.0)
        return self._eval(x, t, length, rate=False)


def regular_sea(
    amplitude: float,
    omega: float,
    phase: float = 0.0,
    *,
    heading: float = 0.0,
    g: float = GRAVITY,
) -> Sea:
    """A regular (single-component) sea ``eta = a cos(w t - k x cos(heading) + phase)``.

    Parameters
    ----------
    amplitude : float
        Elevation amplitude a [m], > 0.
    omega : float
        Angular frequency [rad/s], > 0.
    phase : float, optional
        Phase at x = 0, t = 0 [rad].
    heading : float, optional
        Direction of travel [rad] from +x.
    g : float, optional
        Gravity of the dispersion relation [m/s^2].

    Returns
    -------
    Sea
    """
    a = as_float(amplitude, "amplitude", low=0.0, low_open=True)
    w = as_float(omega, "omega", low=0.0, low_open=True)
    p = as_float(phase, "phase")
    return Sea([a], [w], [p], heading=heading, g=g, kind="regular")


def jonswap_sea(
    Hs: float,
    Tp: float,
    gamma: float = 3.3,
    *,
    seed: int | np.random.SeedSequence | None = None,
    n_components: int = 400,
    omega_range: Sequence[float] | None = None,
    jitter: bool = True,
    exact_m0: bool = False,
    heading: float = 0.0,
    g: float = GRAVITY,
) -> Sea:
    """A long-crested irregular sea drawn from the JONSWAP spectrum.

    ``omega_range`` is cut into ``n_components`` bins of width ``dw``. Each component has a
    uniformly random phase and, with ``jitter``, a frequency uniformly random inside its
    bin (so the record does not repeat; equally spaced frequencies repeat every
    ``2 pi / dw``), and amplitude ``a_i = sqrt(2 S(w_i) dw)``.

    Parameters
    ----------
    Hs : float
        Significant wave height [m], > 0.
    Tp : float
        Peak period [s], > 0.
    gamma : float, optional
        Peak enhancement factor, in [1, 10].
    seed : int or numpy.random.SeedSequence, optional
        Seed of the phases and frequencies. None draws fresh entropy; the entropy used is
        kept in :attr:`Sea.seed` either way, so every realization can be made again.
    n_components : int, optional
        Number of components, in [1, 100000].
    omega_range : (float, float), optional
        Frequency band [rad/s]; default ``(0.5 wp, 8 wp)``, ``wp = 2 pi / Tp``, which holds
        99.97 % of m0 at gamma 3.3.
    jitter : bool, optional
        Random frequencies inside their bins (default True); False puts them at the bin
        centres (a record that repeats every ``2 pi / dw``).
    exact_m0 : bool, optional
        Scale the amplitudes so that ``m0 = Hs^2 / 16`` exactly (default False: the
        discretized spectrum as it is).
    heading : float, optional
        Direction of travel [rad] from +x.
    g : float, optional
        Gravity of the dispersion relation [m/s^2].

    Returns
    -------
    Sea

    Raises
    ------
    ValueError
        If an argument is out of range.
    """
    Hs = as_float(Hs, "Hs", low=0.0, low_open=True)
    Tp = as_float(Tp, "Tp", low=0.0, low_open=True)
    gamma = as_float(gamma, "gamma", low=1.0, high=10.0)
    n = as_int(n_components, "n_components", low=1, high=100000)
    jitter = as_bool(jitter, "jitter")
    exact_m0 = as_bool(exact_m0, "exact_m0")
    wp = 2.0 * np.pi / Tp
    if omega_range is None:
        lo, hi = 0.5 * wp, 8.0 * wp
    else:
        try:
            lo, hi = omega_range
        except (TypeError, ValueError):
            raise ValueError(
                f"omega_range must be (low, high) in rad/s, got {omega_range!r}"
            ) from None
        lo = as_float(lo, "omega_range[0]", low=0.0, low_open=True)
        hi = as_float(hi, "omega_range[1]", low=lo, low_open=True)
    if isinstance(seed, np.random.SeedSequence):
        # a spawned child is reduced to one integer, so the seed kept reproduces it
        seed = seed.entropy if not seed.spawn_key else int(seed.generate_state(1, np.uint64)[0])
    elif seed is None:
        seed = np.random.SeedSequence().entropy
    seed = as_int(seed, "seed", low=0)
    rng = np.random.default_rng(seed)
    dw = (hi - lo) / n
    offsets = rng.uniform(0.0, 1.0, n) if jitter else np.full(n, 0.5)
    omegas = lo + (np.arange(n) + offsets) * dw
    phases = rng.uniform(0.0, 2.0 * np.pi, n)
    amps = np.sqrt(2.0 * jonswap_spectrum(omegas, Hs, Tp, gamma) * dw)
    if exact_m0:
        amps *= Hs / (4.0 * np.sqrt(0.5 * np.sum(amps**2)))
    return Sea(
        amps,
        omegas,
        phases,
        heading=heading,
        g=g,
        seed=seed,
        kind="jonswap",
        spectrum_params={"Hs": Hs, "Tp": Tp, "gamma": gamma},
    )


@dataclass(frozen=True, eq=False)
class WaveForces:
    """Vertical wave forces ``(Fw1, Fw2)`` [N] at H1, H2 as a sum of cosines.

    ``F_j(t) = mean[j] + sum_i amplitudes[j, i] cos(omegas[i] t + phases[j, i])``.

    Attributes
    ----------
    mean : numpy.ndarray, shape (2,)
        Constant parts [N].
    amplitudes : numpy.ndarray, shape (2, n)
        Amplitudes [N] (may be negative after half-hull averaging).
    omegas : numpy.ndarray, shape (n,)
        Angular frequencies [rad/s].
    phases : numpy.ndarray, shape (2, n)
        Phases [rad].
    kind : str
        ``"report"`` or ``"sea"``.
    sea : Sea or None
        The sea the forces come from (None for the report's forces).
    sampling : str or None
        ``"point"`` or ``"half_hull"`` for forces from a sea.
    hull_x : numpy.ndarray or None, shape (2,)
        x [m] of H1, H2 where the elevation is taken.
    half_length : float or None
        Length [m] of each half hull of ``"half_hull"`` sampling.
    """

    mean: np.ndarray
    amplitudes: np.ndarray
    omegas: np.ndarray
    phases: np.ndarray
    kind: str = "sea"
    sea: Sea | None = None
    sampling: str | None = None
    hull_x: np.ndarray | None = None
    half_length: float | None = None

    def __post_init__(self) -> None:
        mean = as_array(self.mean, "mean", real=True).reshape(-1)
        w = as_array(self.omegas, "omegas", real=True).reshape(-1)
        amp = as_array(self.amplitudes, "amplitudes", real=True)
        ph = as_array(self.phases, "phases", real=True)
        if mean.shape != (2,) or amp.shape != (2, w.size) or ph.shape != (2, w.size):
            raise ValueError(
                f"mean must have shape (2,), amplitudes and phases (2, {w.size}); got "
                f"{mean.shape}, {amp.shape}, {ph.shape}"
            )
        if np.any(w < 0):
            raise ValueError("omegas must be >= 0 rad/s")
        for name, value in (("mean", mean), ("amplitudes", amp), ("omegas", w), ("phases", ph)):
            object.__setattr__(self, name, _frozen(value))
        if self.hull_x is not None:
            object.__setattr__(self, "hull_x", _frozen(self.hull_x))
        # cos(w t + p) = cos(w t) cos p - sin(w t) sin p: the scalar path's matrices
        object.__setattr__(self, "_ac", self.amplitudes * np.cos(self.phases))
        object.__setattr__(self, "_as", self.amplitudes * np.sin(self.phases))

    @property
    def seed(self) -> int | None:
        """Seed (entropy) of the sea realization, None if deterministic."""
        return None if self.sea is None else self.sea.seed

    def forces(self, t) -> np.ndarray:
        """Forces ``(Fw1, Fw2)`` [N] at times t.

        Parameters
        ----------
        t : float or array_like, shape (n_t,)
            Times [s].

        Returns
        -------
        numpy.ndarray
            Shape ``(n_t, 2)``, or ``(2,)`` for a scalar t.
        """
        if isinstance(t, float | int) and not isinstance(t, bool) and math.isfinite(t):
            wt = self.omegas * t  # scalar fast path (about 10 us): a solver's right-hand side
            return self.mean + self._ac @ np.cos(wt) - self._as @ np.sin(wt)
        tf, scalar = _times(t)
        out = self.mean + _cos_sum(tf, self.amplitudes, self.omegas, self.phases)
        return out[0] if scalar else out

    def rates(self, t) -> np.ndarray:
        """Time derivatives ``d(Fw1, Fw2)/dt`` [N/s], exact.

        Parameters
        ----------
        t : float or array_like, shape (n_t,)
            Times [s].

        Returns
        -------
        numpy.ndarray
            Shape ``(n_t, 2)``, or ``(2,)`` for a scalar t.
        """
        tf, scalar = _times(t)
        out = _cos_sum(tf, self.amplitudes * self.omegas, self.omegas, self.phases + np.pi / 2)
        return out[0] if scalar else out

    def hull_elevation(self, t) -> np.ndarray:
        """The elevation [m] that drives H1 and H2 (at the point, or half-hull average).

        Parameters
        ----------
        t : float or array_like, shape (n_t,)
            Times [s].

        Returns
        -------
        numpy.ndarray
            Shape ``(n_t, 2)``, or ``(2,)`` for a scalar t.

        Raises
        ------
        ValueError
            For the report's forces (not made by a sea).
        """
        if self.sea is None:
            raise ValueError("the report's wave forces are not made by a sea: no elevation")
        tf, scalar = _times(t)
        length = self.half_length if self.sampling == "half_hull" else 0.0
        out = np.stack([self.sea._eval(x, tf, length, rate=False) for x in self.hull_x], -1)
        return out[0] if scalar else out

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Plain float arrays for a compiled integrator.

        ``F_j(t) = mean[j] + sum_i amplitudes[j, i] cos(omegas[i] t + phases[j, i])``.

        Returns
        -------
        dict
            ``mean`` (2,), ``amplitudes`` (2, n), ``omegas`` (n,), ``phases`` (2, n),
            C-contiguous float64 copies.
        """
        return {
            "mean": np.ascontiguousarray(self.mean, dtype=float).copy(),
            "amplitudes": np.ascontiguousarray(self.amplitudes, dtype=float).copy(),
            "omegas": np.ascontiguousarray(self.omegas, dtype=float).copy(),
            "phases": np.ascontiguousarray(self.phases, dtype=float).copy(),
        }

    def as_dict(self) -> dict:
        """Plain description for results files (kind, sampling, hull x, sea and seed)."""
        out: dict = {"kind": self.kind, "n_components": int(self.omegas.size)}
        if self.sea is not None:
            out.update(
                sampling=self.sampling,
                hull_x=[float(v) for v in self.hull_x],
                half_length=self.half_length,
                sea=self.sea.as_dict(),
            )
        return out


def report_wave_forces(amplitude: float = 1e8, frequency: float = 0.1) -> WaveForces:
    """The report's forces alone: ``Fw1 = A sin^2(w t + pi/4)``, ``Fw2 = A sin^2(w t)``.

    As cosines: ``A/2 + A/2 cos(2 w t - pi/2)`` and ``A/2 + A/2 cos(2 w t + pi)``.

    Parameters
    ----------
    amplitude : float, optional
        A [N], >= 0.
    frequency : float, optional
        w [rad/s], > 0 (the forces oscillate at 2 w).

    Returns
    -------
    WaveForces
    """
    A = as_float(amplitude, "amplitude", low=0.0)
    w = as_float(frequency, "frequency", low=0.0, low_open=True)
    return WaveForces(
        mean=[A / 2, A / 2],
        amplitudes=[[A / 2], [A / 2]],
        omegas=[2.0 * w],
        phases=[[-np.pi / 2], [np.pi]],
        kind="report",
    )


def hull_wave_forces(
    sea: Sea,
    params: CraneParams | None = None,
    *,
    q_ref=None,
    sampling: str = "point",
    half_length: float | None = None,
    validity: str = "warn",
) -> WaveForces:
    """Hydrostatic wave forces ``Fw_j = kw eta_j + dw d(eta_j)/dt`` at H1 and H2.

    ``eta_j`` is the elevation at the reference x of hull point j (``"point"``) or its
    average over the half hull of length ``half_length`` centred there (``"half_hull"``).
    The x of H1, H2 are those of the reference pose ``q_ref`` (from
    :class:`~crane_lti.models.geometry.Kinematics`), held fixed: the forces are then a function
    of time alone. Their motion with the pitch (``h1 sin(th1)``, about 5 cm per 0.01 rad)
    shifts the wave phase by ``k dx``, a product of wave and motion amplitudes, second
    order like the rest of linear wave theory.

    Parameters
    ----------
    sea : Sea
        The sea.
    params : CraneParams, optional
        Crane parameters (kw, dw and the hull geometry); default :class:`CraneParams`.
    q_ref : array_like, shape (4,), optional
        Reference pose (y1, th1, th2, s) whose hull-point x are used; default all zero
        (th1 = 0: H1, H2 at x = -b, +b).
    sampling : {"point", "half_hull"}, optional
        Elevation at the hull points (valid for waves much longer than the hull, below
        about 1 rad/s) or averaged over each half hull (default ``"point"``).
    half_length : float, optional
        Length [m] of each half hull for ``"half_hull"``; default the H1-H2 distance
        (halves that meet at the midship and end ``b`` beyond H1 and H2).
    validity : {"warn", "error", "ignore"}, optional
        When more than 25 % of the sea's elevation energy lies above 1 rad/s, outside the
        two-point hull model (:mod:`crane_lti.models.hull_validity`): a
        :class:`~crane_lti.errors.HullModelValidityWarning` (default), an error, or nothing.

    Returns
    -------
    WaveForces

    Raises
    ------
    HullModelValidityError
        With ``validity="error"`` for a sea beyond the hull model (a ValueError).
    ValueError
        For an unknown sampling, validity or a bad length.
    """
    if not isinstance(sea, Sea):
        raise TypeError(f"sea must be a Sea, got {type(sea).__name__}")
    params = CraneParams() if params is None else params
    if not isinstance(params, CraneParams):
        raise TypeError(f"params must be CraneParams, got {type(params).__name__}")
    if sampling not in SAMPLINGS:
        raise ValueError(f"sampling must be one of {', '.join(SAMPLINGS)}; got {sampling!r}")
    q = np.zeros(4) if q_ref is None else as_array(q_ref, "q_ref", 4, real=True).reshape(4)
    x = Kinematics(params).positions(q, ["H1", "H2"])[:, 0]
    if sampling == "half_hull":
        length = (
            float(abs(x[1] - x[0]))
            if half_length is None
            else as_float(half_length, "half_length", low=0.0, low_open=True)
        )
    else:
        if half_length is not None:
            raise ValueError("half_length is only used with sampling='half_hull'")
        length = 0.0
    check_hull_validity(sea.amplitudes, sea.omegas, validity, stacklevel=2)
    w = sea.omegas
    gain = np.hypot(params.kw, params.dw * w)
    lag = np.arctan2(params.dw * w, params.kw)
    amps, phases = [], []
    for xj in x:
        a, p = sea._local(float(xj), length)
        amps.append(a * gain)
        phases.append(p + lag)
    return WaveForces(
        mean=[0.0, 0.0],
        amplitudes=np.array(amps),
        omegas=w,
        phases=np.array(phases),
        kind="sea",
        sea=sea,
        sampling=sampling,
        hull_x=x,
        half_length=length if sampling == "half_hull" else None,
    )
