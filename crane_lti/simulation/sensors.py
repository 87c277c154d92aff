"""Sensors of the sampled-data loop: named outputs with Gaussian noise, bias and quantization.

``y_meas = Q(y_true + bias + sigma * n)``, ``n ~ N(0, 1)`` drawn from a
:class:`numpy.random.Generator` passed in (so a run is reproducible by its seed), ``Q``
rounding to the nearest multiple of ``quantum`` (ties to even, as :func:`numpy.round`;
none where ``quantum`` is 0). The noise draws fill
the array in C order: one call on ``(n_samples, n_signals)`` gives the same numbers as
``n_samples`` calls on one sample each, so a loop measuring sample by sample and a batch
evaluation agree.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from crane_lti.checks import as_array, check_names

__all__ = ["DEFAULT_SIGNALS", "Sensors", "compensation_sensors"]

#: Measured signals by default.
DEFAULT_SIGNALS: tuple[str, ...] = ("y1", "th1", "th2", "s")


def _per_signal(value, names: tuple[str, ...], what: str) -> np.ndarray:
    """A scalar, a sequence (one per signal) or a ``{name: value}`` mapping -> (n,) >= 0."""
    n = len(names)
    if value is None:
        arr = np.zeros(n)
    elif isinstance(value, Mapping):
        check_names(list(value), names, f"{what} signal")
        arr = np.array([float(value.get(k, 0.0)) for k in names])
    else:
        arr = as_array(value, what, real=True).reshape(-1)
        if arr.size == 1:
            arr = np.full(n, float(arr[0]))
        if arr.shape != (n,):
            raise ValueError(f"{what} must be a scalar or have {n} values, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Sensors:
    """Noisy, biased, quantized measurements of named signals.

    Parameters
    ----------
    names : sequence of str, optional
        Measured signals (default ``y1, th1, th2, s``; any output of the model, e.g.
        ``xP``, ``yP`` or rates ``th2_dot``: :meth:`check` compares them with the model's).
    sigma : float, sequence or dict, optional
        Noise standard deviations in each signal's unit (>= 0; default 0).
    bias : float, sequence or dict, optional
        Constant offsets (default 0).
    quantum : float, sequence or dict, optional
        Quantization steps (>= 0; 0 = none, the default).

    Raises
    ------
    ValueError
        For repeated names, negative sigma or quantum, or wrong lengths.
    """

    names: Sequence[str] = DEFAULT_SIGNALS
    sigma: object = None
    bias: object = None
    quantum: object = None

    def __post_init__(self) -> None:
        names = (self.names,) if isinstance(self.names, str) else tuple(self.names)
        if not names or any(not isinstance(n, str) or not n for n in names):
            raise ValueError(f"names must be non-empty strings, got {self.names!r}")
        if len(set(names)) != len(names):
            raise ValueError(f"names must not repeat, got {names}")
        object.__setattr__(self, "names", names)
        sigma = _per_signal(self.sigma, names, "sigma")
        quantum = _per_signal(self.quantum, names, "quantum")
        if np.any(sigma < 0):
            raise ValueError(f"sigma must be >= 0, got {sigma.tolist()}")
        if np.any(quantum < 0):
            raise ValueError(f"quantum must be >= 0, got {quantum.tolist()}")
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "bias", _per_signal(self.bias, names, "bias"))
        object.__setattr__(self, "quantum", quantum)

    def check(self, available: Sequence[str]) -> None:
        """Raise if a measured signal is not one of the model's outputs.

        Parameters
        ----------
        available : sequence of str
            The model's output names (e.g. ``CraneModel.output_names()``).
        """
        check_names(self.names, tuple(available), "measured signal")

    def measure(self, y_true, rng: np.random.Generator) -> np.ndarray:
        """Measurements of the true signals.

        Parameters
        ----------
        y_true : array_like, shape (..., n)
            True values, columns in the order of :attr:`names`.
        rng : numpy.random.Generator
            Source of the noise (e.g. ``numpy.random.default_rng(seed)``).

        Returns
        -------
        numpy.ndarray
            Same shape as ``y_true``.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        y = as_array(y_true, "y_true", len(self.names), real=True)
        out = y + self.bias + self.sigma * rng.standard_normal(y.shape)
        q = self.quantum
        if np.any(q > 0):
            safe = np.where(q > 0, q, 1.0)
            out = np.where(q > 0, np.round(out / safe) * safe, out)
        return out

    def as_dict(self) -> dict:
        """Plain description for results files."""
        return {
            "names": list(self.names),
            "sigma": self.sigma.tolist(),
            "bias": self.bias.tolist(),
            "quantum": self.quantum.tolist(),
        }


def compensation_sensors() -> Sensors:
    """The compensation scenario's sensors: y1, th1, th2, s with noise 1 cm, 3e-4 rad,
    1e-4 rad, 1 mm (standard deviations), no bias, no quantization.

    Returns
    -------
    Sensors
    """
    return Sensors(DEFAULT_SIGNALS, sigma=[0.01, 3e-4, 1e-4, 1e-3])
