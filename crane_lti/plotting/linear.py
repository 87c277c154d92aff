"""Plots of the linear analysis (report figures 2.1-2.3).

Every function draws results produced elsewhere -- point positions from
:class:`~crane_lti.models.geometry.Kinematics`, :class:`~crane_lti.analysis.modal.UndampedModes`,
:class:`~crane_lti.analysis.frequency.FrequencyResponse`,
:class:`~crane_lti.analysis.modal.EigenAnalysis` --
computes no physics, and returns the :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from crane_lti.models.geometry import POINTS

__all__ = [
    "plot_equilibria",
    "plot_mode_shapes",
    "plot_bode",
    "plot_frf",
    "plot_eigenvalues",
    "signal_unit",
    "channel_unit",
]


def _q_of(eq) -> np.ndarray:
    return np.asarray(eq.q if hasattr(eq, "q") else eq, dtype=float)


def _nz(v: float, decimals: int) -> float:
    """``v`` rounded, with ``-0`` made ``0`` (no negative zeros in labels)."""
    return float(np.round(v, decimals)) + 0.0


def _q_label(coords: Sequence[str], q: np.ndarray) -> str:
    parts = []
    for name, v in zip(coords, q, strict=True):
        if name.startswith("th"):
            parts.append(f"{name} = {_nz(v, 4):.4f} rad ({_nz(np.degrees(v), 2):.2f} deg)")
        else:
            parts.append(f"{name} = {_nz(v, 4):.4f} m")
    return "\n".join(parts)


_SIGNAL_UNITS = {"y1": "m", "th1": "rad", "th2": "rad", "s": "m", "Fw1": "N", "Fw2": "N",
                 "M": "N m", "F": "N"}


def signal_unit(name: str) -> str:
    """SI unit of a coordinate, rate, point coordinate or input name.

    Parameters
    ----------
    name : str
        E.g. ``"y1"``, ``"th2_dot"``, ``"yP"``, ``"M"``.

    Returns
    -------
    str
    """
    if name in _SIGNAL_UNITS:
        return _SIGNAL_UNITS[name]
    if name.endswith("_dot"):
        return _SIGNAL_UNITS.get(name[:-4], "m") + "/s"
    return "m"  # point coordinates xP, yH1, ...


def channel_unit(output: str, input: str) -> str:
    """Unit of a frequency response from ``input`` to ``output``, e.g. ``m/(N m)``.

    Parameters
    ----------
    output : str
        Output name.
    input : str
        Input name.

    Returns
    -------
    str
    """
    den = signal_unit(input)
    den = f"({den})" if " " in den else den
    return f"{signal_unit(output)}/{den}"


_LABEL_OFFSETS = {"H1": (-14, -10), "H2": (4, -10), "A": (-12, -2), "B": (-12, 4),
                  "CM2": (5, -11), "P": (5, 5)}


def plot_equilibria(
    model,
    equilibria: Sequence,
    *,
    titles: Sequence[str] | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Draw configurations to scale, one panel each (report Figure 2.1).

    The hull is the rectangle between the keel line H1-H2 and the level of CM1; the
    pedestal CM1-A and mast A-B are on the boat; the arm A-CM2 (thick), the rod
    CM2-CM3-P, the load at P, the cable B-CM2 (dashed) and the sea level ``y = 0``.

    Parameters
    ----------
    model : CraneModel
        Gives the coordinate names and the positions (``model.kin``).
    equilibria : sequence
        Configurations: objects with ``.q`` (e.g. ``Equilibrium``) or arrays ``q``.
    titles : sequence of str, optional
        Panel titles (default ``"equilibrium i"``); the q values are always shown.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in (default: a new one).

    Returns
    -------
    matplotlib.figure.Figure
    """
    qs = [_q_of(e) for e in equilibria]
    if not qs:
        raise ValueError("no configurations to draw")
    if titles is not None and len(titles) != len(qs):
        raise ValueError(f"{len(titles)} titles for {len(qs)} configurations")
    ncols = min(len(qs), 4)
    nrows = -(-len(qs) // ncols)
    fig = fig or plt.figure(figsize=(4.5 * ncols, 4.5 * nrows), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in grid[len(qs) :]:
        ax.set_visible(False)
    axes = grid[: len(qs)]
    for k, (ax, q) in enumerate(zip(axes, qs, strict=True)):
        pos = model.kin.positions(model.full_coordinates(q))
        P = {name: pos[i] for i, name in enumerate(POINTS)}
        up = P["CM1"] - 0.5 * (P["H1"] + P["H2"])  # keel -> CM1, in the boat frame
        hull = np.array([P["H1"], P["H2"], P["H2"] + up, P["H1"] + up, P["H1"]])
        ax.fill(hull[:, 0], hull[:, 1], color="0.85", ec="k", lw=1.2, label="boat")
        ax.plot(*np.array([P["CM1"], P["A"], P["B"]]).T, "k-", lw=2, label="mast")
        ax.plot(*np.array([P["A"], P["CM2"]]).T, "-", color="C0", lw=5, label="arm")
        ax.plot(*np.array([P["CM2"], P["CM3"], P["P"]]).T, "-", color="C1", lw=3,
                label="rod")
        ax.plot(*np.array([P["B"], P["CM2"]]).T, "--", color="C2", lw=1.2, label="cable")
        ax.plot(*P["P"], "s", color="C3", ms=9, label="load")
        cms = np.array([P["CM1"], P["CM2"], P["CM3"]])
        ax.plot(cms[:, 0], cms[:, 1], "o", mfc="w", mec="k", ms=5, label="CM")
        for name, offset in _LABEL_OFFSETS.items():
            ax.annotate(name, P[name], textcoords="offset points", xytext=offset, fontsize=8)
        ax.axhline(0.0, color="C9", lw=1.0, label="sea level")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        head = titles[k] if titles is not None else f"equilibrium {k + 1}"
        ax.set_title(f"{head}\n{_q_label(model.coords, q)}", fontsize=9)
        ax.grid(True, lw=0.3)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside right upper", fontsize=8, frameon=False)
    return fig


def plot_mode_shapes(modes, *, fig: Figure | None = None) -> Figure:
    """Bar plot of each normalized undamped mode over the coordinates (Figure 2.2).

    Parameters
    ----------
    modes : UndampedModes
        From :func:`crane_lti.analysis.modal.undamped_modes`.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per mode.
    """
    n_modes = modes.shapes.shape[1]
    fig = fig or plt.figure(figsize=(3.2 * n_modes, 3.4), layout="constrained")
    axes = fig.subplots(1, n_modes, squeeze=False, sharey=True)[0]
    x = np.arange(len(modes.coords))
    for i, ax in enumerate(axes):
        ax.bar(x, modes.shapes[:, i], color=[f"C{j}" for j in x])
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xticks(x, [f"{c} [{signal_unit(c)}]" for c in modes.coords])
        ax.set_ylim(-1.1, 1.1)
        ax.set_title(
            f"mode {i + 1}: {modes.omega[i]:.4f} rad/s\n({modes.dominant[i]} dominant)",
            fontsize=9,
        )
        ax.grid(True, axis="y", lw=0.3)
        ax.set_ylabel("amplitude, max |.| = 1 [unit of each bar]", fontsize=8)
    return fig


def _as_list(responses) -> list:
    if len(responses) == 1 and isinstance(responses[0], list | tuple):
        responses = responses[0]
    if not responses:
        raise ValueError("no frequency responses to plot")
    for r in responses:
        if not hasattr(r, "H") or not hasattr(r, "w"):
            raise TypeError(
                f"responses: expected FrequencyResponse objects, got {type(r).__name__}; "
                "compute one first, e.g. frf(sys, None, None) for a named StateSpace "
                "(plots compute no physics)")
    return list(responses)


def _label(r, label: str | None, several: bool) -> str | None:
    if label is not None:
        return label
    system = getattr(r, "system", None)  # the StateSpace's name, e.g. a closed loop
    if system:
        return system
    return ("damped" if r.damped else "undamped (D = 0)") if several else None


def _mark(ax, resonances) -> None:
    if resonances is not None:
        for w in np.atleast_1d(resonances):
            ax.axvline(w, color="0.5", ls=":", lw=1.0)


def plot_bode(
    *responses,
    labels: Sequence[str] | None = None,
    resonances=None,
    deg: bool = True,
    fig: Figure | None = None,
) -> Figure:
    """Bode plot (magnitude in dB, phase) of one or more frequency responses.

    MIMO responses give a grid: two rows (magnitude, phase) per output, one column per
    input. All responses must have the same outputs and inputs.

    Parameters
    ----------
    *responses : FrequencyResponse or control.StateSpace
        One or more responses (or a single list of them), overlaid; a named
        StateSpace (e.g. a closed loop) is evaluated from all its inputs to all its
        outputs with :func:`crane_lti.analysis.modal.frf`.
    labels : sequence of str, optional
        Legend entries (default ``"damped"`` / ``"undamped (D = 0)"`` when several
        responses are drawn; a single response has no legend).
    resonances : array_like, optional
        Frequencies [rad/s] marked by dotted vertical lines (e.g. ``modes.omega``).
    deg : bool, optional
        Phase in degrees (default) or radians.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rs = _as_list(responses)
    first = rs[0]
    for r in rs[1:]:
        if r.outputs != first.outputs or r.inputs != first.inputs:
            raise ValueError("all responses must have the same outputs and inputs")
    if labels is not None and len(labels) != len(rs):
        raise ValueError(f"{len(labels)} labels for {len(rs)} responses")
    n_out, n_in = len(first.outputs), len(first.inputs)
    fig = fig or plt.figure(figsize=(4.5 * n_in, 3.6 * n_out), layout="constrained")
    axes = fig.subplots(2 * n_out, n_in, squeeze=False, sharex=True)
    for k, r in enumerate(rs):
        mag = r.magnitude_db
        ph = np.angle(r.H)  # wrapped to (-pi, pi]: no drift to -540 deg
        ph = np.degrees(ph) if deg else ph
        lab = _label(r, None if labels is None else labels[k], len(rs) > 1)
        for i in range(n_out):
            for j in range(n_in):
                axes[2 * i, j].semilogx(r.w, mag[i, j], label=lab)
                axes[2 * i + 1, j].semilogx(r.w, ph[i, j], label=lab)
    for i, out in enumerate(first.outputs):
        for j, inp in enumerate(first.inputs):
            am, ap = axes[2 * i, j], axes[2 * i + 1, j]
            am.set_title(f"{inp} -> {out}", fontsize=9)
            am.set_ylabel(f"|H| [dB re 1 {channel_unit(out, inp)}]")
            ap.set_ylabel("phase [deg]" if deg else "phase [rad]")
            if deg:
                ap.set_ylim(-190, 190)
                ap.set_yticks([-180, -90, 0, 90, 180])
            else:
                ap.set_ylim(-3.3, 3.3)
            for ax in (am, ap):
                _mark(ax, resonances)
                ax.grid(True, which="both", lw=0.3)
    for j in range(n_in):
        axes[-1, j].set_xlabel("w [rad/s]")
    if len(rs) > 1 or labels is not None:
        handles, names = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, names, loc="outside right upper", fontsize=8, frameon=False)
    return fig


def plot_frf(
    *responses,
    output: str | None = None,
    input: str | None = None,
    labels: Sequence[str] | None = None,
    resonances=None,
    asymptotes=None,
    fig: Figure | None = None,
) -> Figure:
    """Log-log magnitude of one channel of one or more responses (Figure 2.3).

    Parameters
    ----------
    *responses : FrequencyResponse
        E.g. the damped and the undamped response of ``M -> y1`` (or one list).
    output, input : str, optional
        The channel (may be omitted if the responses have only one).
    labels : sequence of str, optional
        Legend entries (default ``"damped"`` / ``"undamped (D = 0)"`` when several
        responses are drawn; a single response has no legend).
    resonances : array_like, optional
        Frequencies [rad/s] marked by dotted vertical lines.
    asymptotes : Asymptotes, optional
        If given, its low- and high-frequency asymptotes of the channel are drawn
        dashed over the frequency range of the first response.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    rs = _as_list(responses)
    if labels is not None and len(labels) != len(rs):
        raise ValueError(f"{len(labels)} labels for {len(rs)} responses")
    fig = fig or plt.figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.subplots()
    for k, r in enumerate(rs):
        ax.loglog(r.w, np.abs(r.response(output, input)),
                  label=_label(r, None if labels is None else labels[k], len(rs) > 1))
    out = output or rs[0].outputs[0]
    inp = input or rs[0].inputs[0]
    if asymptotes is not None:
        i, j = asymptotes.outputs.index(out), asymptotes.inputs.index(inp)
        w = rs[0].w
        for kind, slope, style in (("low", asymptotes.low_slope[i, j], "k--"),
                                   ("high", asymptotes.high_slope[i, j], "k-.")):
            if np.isfinite(slope):  # no asymptote where the channel vanishes
                line = (asymptotes.low if kind == "low" else asymptotes.high)(w)[i, j]
                ax.loglog(w, np.abs(line), style, lw=0.8,
                          label=f"{kind} ({_nz(slope, 0):+.0f} dB/decade)")
        mags = np.concatenate([np.abs(r.response(output, input)) for r in rs])
        mags = mags[np.isfinite(mags) & (mags > 0)]
        ax.set_ylim(mags.min() / 3, mags.max() * 3)
    _mark(ax, resonances)
    ax.set_xlabel("w [rad/s]")
    ax.set_ylabel(f"|H| [{channel_unit(out, inp)}]")
    ax.set_title(f"FRF {inp} -> {out}", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    return fig


def plot_eigenvalues(*analyses, labels: Sequence[str] | None = None,
                     fig: Figure | None = None) -> Figure:
    """Eigenvalues of the state matrix in the complex plane.

    Parameters
    ----------
    *analyses : EigenAnalysis
        One or more results of :func:`crane_lti.analysis.modal.eigen_analysis`.
    labels : sequence of str, optional
        Legend entries.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in.

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    if not analyses:
        raise ValueError("no eigenvalues to plot")
    fig = fig or plt.figure(figsize=(5.5, 4.5), layout="constrained")
    ax = fig.subplots()
    for k, ea in enumerate(analyses):
        lam = ea.eigenvalues
        ax.plot(lam.real, lam.imag, "x", ms=8,
                label=None if labels is None else labels[k])
    ax.axvline(0.0, color="k", lw=0.6)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("Re [1/s]")
    ax.set_ylabel("Im [rad/s]")
    ax.grid(True, lw=0.3)
    if labels is not None:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    return fig
