"""What the sampled-data loop takes from its controller and its sensors, checked.

* :func:`command_values` and :func:`state_values`: the slow path of the per-sample
  checks of :class:`~crane_lti.simulation.sampled.hardware.Hardware` (a command or a
  state that is not already a float array of the right shape): booleans, complex
  values, non-numeric values and wrong lengths are refused with an error naming the
  sample ``k``, its time and the controller's type.
* :class:`Noise`: the sensor noise of a run, drawn :data:`NOISE_CHUNK` samples at a
  time from the run's generator, in order: the same numbers as one draw for every
  sample (:meth:`Sensors.measure <crane_lti.simulation.sensors.Sensors.measure>` fills
  in C order), in memory independent of the span.
"""

from __future__ import annotations

import numpy as np

from crane_lti.simulation.bounds import NOISE_CHUNK
from crane_lti.simulation.sensors import Sensors

__all__ = ["Noise", "command_values", "sample_text", "state_values"]


def sample_text(ctrl, what: str, k: int, t: float) -> str:
    """``'LinearController.update at sample k = 3 (t = 0.3 s)'``: where a value came from.

    Parameters
    ----------
    ctrl : object
        The controller.
    what : str
        The method or attribute (``"update"``, ``"state"``).
    k : int
        The sample.
    t : float
        Its time [s].

    Returns
    -------
    str
    """
    return f"{type(ctrl).__name__}.{what} at sample k = {k} (t = {t:.6g} s)"


def _numbers(raw, where: str, expected: str) -> np.ndarray:
    """``raw`` as a float array; TypeError for booleans, complex or non-numeric values."""
    try:
        arr = np.asarray(raw)
    except (TypeError, ValueError) as err:  # ragged sequences
        raise TypeError(f"{where} gave {raw!r}, not an array of numbers ({err}); "
                        f"expected {expected}") from None
    kind = arr.dtype.kind
    if kind == "b":
        raise TypeError(f"{where} gave booleans {raw!r}, not numbers; expected {expected}")
    if kind == "c":
        raise TypeError(f"{where} gave complex values {raw!r}; expected {expected}")
    if kind not in "iuf":
        raise TypeError(f"{where} gave {raw!r} (dtype {arr.dtype}), not numbers; expected "
                        f"{expected}")
    return arr.astype(float)


def command_values(raw, ctrl, k: int, t: float, commands: tuple[str, ...]) -> np.ndarray:
    """A controller's command of sample ``k`` as ``(m,)`` finite floats, or a clear error.

    Parameters
    ----------
    raw : object
        What ``controller.update`` returned.
    ctrl : object
        The controller.
    k : int
        The sample.
    t : float
        Its time [s].
    commands : tuple of str
        The commanded inputs.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    TypeError
        For booleans, complex or non-numeric values.
    ValueError
        For a wrong length or non-finite values.
    """
    m = len(commands)
    where = sample_text(ctrl, "update", k, t)
    expected = f"{m} finite real numbers ({', '.join(commands)})"
    u = raw if isinstance(raw, np.ndarray) and raw.dtype == np.float64 else _numbers(
        raw, where, expected)
    if u.shape != (m,) or not np.isfinite(u).all():
        raise ValueError(f"{where} gave {raw!r} (shape {u.shape}); expected {expected}")
    return u


def state_values(raw, ctrl, k: int, t: float, names: tuple[str, ...]) -> np.ndarray:
    """A controller's state at sample ``k`` as ``(n,)`` floats, or a clear error.

    Parameters
    ----------
    raw : object
        ``controller.state``.
    ctrl : object
        The controller.
    k : int
        The sample.
    t : float
        Its time [s].
    names : tuple of str
        ``controller.state_names``.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    TypeError
        For booleans, complex or non-numeric values.
    ValueError
        For a length other than ``len(names)``.
    """
    n = len(names)
    where = sample_text(ctrl, "state", k, t)
    shown = ", ".join(names[:4]) + (", ..." if n > 4 else "")
    expected = f"{n} real numbers (its state_names: {shown or 'none'})"
    x = _numbers(raw, where, expected)
    if x.shape != (n,):
        raise ValueError(f"{where} has shape {x.shape}; expected {expected}")
    return x


class Noise:
    """The sensor noise of a run, drawn ``NOISE_CHUNK`` samples at a time.

    Parameters
    ----------
    sensors : Sensors
        The sensors (noise and bias; no quantization).
    rng : numpy.random.Generator
        The run's generator.
    n_k : int
        Samples of the run.

    Attributes
    ----------
    rows_drawn : int
        Samples drawn so far.
    """

    def __init__(self, sensors: Sensors, rng: np.random.Generator, n_k: int) -> None:
        self.sensors, self.rng, self.n_k = sensors, rng, n_k
        self.start = 0
        self.block = np.empty((0, len(sensors.names)))
        self.rows_drawn = 0

    def at(self, k: int) -> np.ndarray:
        """The noise (and bias) of sample ``k``; ``k`` counts up from 0 by one."""
        i = k - self.start
        if i >= self.block.shape[0]:
            rows = min(NOISE_CHUNK, self.n_k - k)
            self.block = self.sensors.measure(np.zeros((rows, self.block.shape[1])), self.rng)
            self.start, i = k, 0
            self.rows_drawn += rows
        return self.block[i]
