"""Figures 1.1-1.3 of the report from a :class:`~crane_lti.simulation.SimulationResult`.

* :func:`plot_coordinates` - figure 1.1, the coordinates (boat blue, arm red, rod
  green); with ``overlay`` (or for a reduced result) the reduced coordinates
  ``y1, th1, th2, s`` of several results on top of each other.
* :func:`plot_multipliers` - figure 1.2, the five Lagrange multipliers with units.
* :func:`plot_constraints` - figure 1.3, the constraint violations ``h(q(t))``.

These functions draw stored arrays only; they compute no physics.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

__all__ = [
    "DRIFT_FLOOR",
    "plot_coordinates",
    "plot_multipliers",
    "plot_constraints",
    "plot_seed_figures",
]

_BODY_COLORS = ("tab:blue", "tab:red", "tab:green")
_UNITS = {"y1": "m", "th1": "rad", "th2": "rad", "s": "m"}


def _figure(n_rows: int, title: str, height: float = 2.0):

    fig, axes = plt.subplots(n_rows, 1, sharex=True, figsize=(8, height * n_rows + 0.8),
                             squeeze=False)
    fig.suptitle(title)
    return fig, list(axes[:, 0])


def _need_dependent(result, what: str) -> None:
    if result.lam is None:
        raise ValueError(
            f"{what} exist only for a DependentModel result; this result is of the "
            f"{result.model} model"
        )


def plot_coordinates(result, overlay: Sequence | object | None = None, labels=None):
    """Figure 1.1: coordinates over time.

    Parameters
    ----------
    result : SimulationResult
        A dependent or reduced result.
    overlay : SimulationResult or sequence of them, optional
        Further results drawn on the same axes (reduced coordinates).
    labels : sequence of str, optional
        Legend labels of ``result`` and the overlays (default: their model kinds).

    Returns
    -------
    matplotlib.figure.Figure
        For a dependent result without overlay: three panels (x, y, theta) with the
        boat in blue, the arm in red and the rod in green. Otherwise four panels
        ``y1, th1, th2, s``.
    """
    if overlay is None and result.lam is not None:
        fig, axes = _figure(3, "Generalized coordinates q(t) (figure 1.1)")
        for b in range(3):
            for k, (ax, sym, unit) in enumerate(zip(axes, ("x", "y", "th"), ("m", "m", "rad"),
                                                    strict=True)):
                name = f"{sym}{b + 1}"
                ax.plot(result.t, result[name], color=_BODY_COLORS[b], label=name,
                        linestyle=("-", "--", ":")[k])
                ax.set_ylabel(f"{sym} [{unit}]")
        for ax in axes:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                      frameon=False)
            ax.grid(True, alpha=0.3)
        axes[-1].set_xlabel("t [s]")
        fig.tight_layout()
        return fig
    others = [] if overlay is None else (list(overlay) if isinstance(overlay, Sequence)
                                         else [overlay])
    runs = [result] + others
    if labels is None:
        labels = [f"{r.model} ({r.stats.get('method')})" for r in runs]
    fig, axes = _figure(4, "Reduced coordinates (y1, th1, th2, s)")
    for i, (r, lab) in enumerate(zip(runs, labels, strict=True)):
        for ax, name in zip(axes, ("y1", "th1", "th2", "s"), strict=True):
            ax.plot(r.t, r[name], label=lab, linestyle=("-", "--", ":", "-.")[i % 4])
            ax.set_ylabel(f"{name} [{_UNITS[name]}]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                   frameon=False)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_multipliers(result):
    """Figure 1.2: the Lagrange multipliers (constraint forces) over time.

    Parameters
    ----------
    result : SimulationResult
        A dependent-model result.

    Returns
    -------
    matplotlib.figure.Figure
        Five panels, one per multiplier, labelled with name and unit.

    Raises
    ------
    ValueError
        For a reduced-model result (it has no multipliers).
    """
    _need_dependent(result, "multipliers")
    fig, axes = _figure(5, "Lagrange multipliers lambda(t) (figure 1.2)", height=1.6)
    for i, (ax, name, unit) in enumerate(zip(axes, result.multipliers, result.multiplier_units,
                                             strict=True)):
        ax.plot(result.t, result.lam[:, i], color=f"C{i}")
        ax.set_ylabel(f"{name}\n[{unit}]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def _floor_label(n_low: int, n_zero: int) -> str:
    """Legend entry of the samples drawn on the floor of figure 1.3."""
    samples = "1 sample" if n_low == 1 else f"{n_low} samples"
    zeros = "1 exact zero" if n_zero == 1 else f"{n_zero} exact zeros"
    return f"{samples} below 2.2e-16 ({zeros})"


#: Floor of the logarithmic axis of figure 1.3: values below it (exact zeros
#: included) are drawn on the floor and said so in the legend.
DRIFT_FLOOR = float(np.finfo(float).eps)


def plot_constraints(result, log: bool = True):
    """Figure 1.3: constraint violations ``h(q(t))``.

    On the logarithmic axis (default) ``|h_i|`` is drawn with a floor at machine
    precision (2.2e-16, dotted line): samples below it, exact zeros included, sit on
    the floor as markers, and each legend entry gives the number of exact zeros. One
    panel per constraint, so all five histories stay legible; the legend is outside
    the data.

    Parameters
    ----------
    result : SimulationResult
        A dependent-model result.
    log : bool, optional
        Plot ``|h_i|`` on a logarithmic axis (default) instead of signed values.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        For a reduced-model result (it has no constraints).
    """
    _need_dependent(result, "constraint violations")
    stab = result.stats.get("stabilization")
    n = result.h.shape[1]
    fig, axes = _figure(n, f"Constraint violations h(q(t)) (figure 1.3), {stab}: "
                           f"max |h| = {result.max_abs_h:.2e}", height=1.3)
    units = ("m", "m", "m", "rad", "m")
    top = max(float(np.max(np.abs(result.h))), DRIFT_FLOOR) * 10
    for i, ax in enumerate(axes):
        h = result.h[:, i]
        name = f"h{i + 1}"
        if log:
            a = np.abs(h)
            zeros = int(np.count_nonzero(a == 0.0))
            low = a < DRIFT_FLOOR
            ax.semilogy(result.t, np.maximum(a, DRIFT_FLOOR), color=f"C{i}", lw=0.9,
                        label=f"|{name}|")
            if np.any(low):
                ax.semilogy(result.t[low], np.full(int(low.sum()), DRIFT_FLOOR), "v",
                            color=f"C{i}", ms=3,
                            label=_floor_label(int(low.sum()), zeros))
            ax.axhline(DRIFT_FLOOR, color="0.4", ls=":", lw=0.8)
            ax.set_ylim(DRIFT_FLOOR / 3, top)
            ax.set_ylabel(f"|{name}| [{units[i]}]")
        else:
            ax.plot(result.t, h, color=f"C{i}", label=name)
            ax.set_ylabel(f"{name} [{units[i]}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small",
                  frameon=False)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_seed_figures(result):
    """Figures 1.1, 1.2 and 1.3 of a dependent-model result, in a list.

    Parameters
    ----------
    result : SimulationResult
        A dependent-model result.

    Returns
    -------
    list of matplotlib.figure.Figure
    """
    return [plot_coordinates(result), plot_multipliers(result), plot_constraints(result)]
