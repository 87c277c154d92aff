"""Figure 2.4: reconstructed wave forces and the arm angle against time.

Draws a :class:`crane_lti.analysis.inverse.WaveForceResult` or the ``series`` of
:func:`crane_lti.cases.problem2_3.problem2_3_results`; computes no physics.
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_wave_forces"]


def _series(data) -> dict[str, np.ndarray]:
    if isinstance(data, Mapping):
        series = data.get("series", data)
        missing = {"t", "Fw1", "Fw2", "th2"} - set(series)
        if missing:
            raise ValueError(f"data has no series {sorted(missing)}")
        return {k: np.asarray(series[k], dtype=float) for k in ("t", "Fw1", "Fw2", "th2")}
    try:
        return {"t": data.t, "Fw1": data.Fw1, "Fw2": data.Fw2, "th2": data.coordinate("th2")}
    except AttributeError:
        raise TypeError(
            "data must be a WaveForceResult or a dict with a 'series' of t, Fw1, Fw2, th2, "
            f"got {type(data).__name__}"
        ) from None


def plot_wave_forces(data, fig=None, title: str | None = None):
    """Plot Fw1(t), Fw2(t) and th2(t) in three stacked panels (the report's Figure 2.4).

    Parameters
    ----------
    data : WaveForceResult or dict
        A reconstruction result, or the dict of
        :func:`~crane_lti.cases.problem2_3.problem2_3_results` (its ``series`` is drawn).
    fig : matplotlib.figure.Figure, optional
        Figure to draw into (default: a new one).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """

    s = _series(data)
    if fig is None:
        fig = plt.figure(figsize=(8, 7))
    axes = fig.subplots(3, 1, sharex=True)
    specs = [
        ("Fw1", s["Fw1"] / 1e6, "Fw1 [MN]", "C0"),
        ("Fw2", s["Fw2"] / 1e6, "Fw2 [MN]", "C1"),
        ("th2", s["th2"], "th2 [rad]", "C2"),
    ]
    for ax, (name, values, label, color) in zip(axes, specs, strict=True):
        ax.plot(s["t"], values, color=color, label=name)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("wave force at H1")
    axes[1].set_title("wave force at H2")
    axes[2].set_title("arm angle")
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
