"""Animation of a simulation result: boat, mast, arm, cable, rod, load and sea surface.

Every point drawn comes from the one kinematic description
(:meth:`SimulationResult.point_positions`, i.e. :class:`crane_lti.models.geometry.Kinematics`);
this module draws, it computes no physics. GIF via Pillow, MP4 via ffmpeg where it is
installed; either is written atomically (a temporary file in the target's folder, then
renamed: :mod:`crane_lti.outputs`), so a failed or interrupted animation leaves a
previous file of that name as it was.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from crane_lti.checks import as_float, as_int
from crane_lti.models.geometry import POINTS
from crane_lti.models.waves import Sea, WaveForces
from crane_lti.outputs import atomic_path, atomic_write

__all__ = ["animate", "frame_times", "sea_elevation"]


def frame_times(t: np.ndarray, fps: int, speed: float) -> np.ndarray:
    """Simulation times of the frames: ``speed`` simulated seconds per wall second.

    Parameters
    ----------
    t : numpy.ndarray
        Times of the result [s].
    fps : int
        Frames per second of the animation.
    speed : float
        Simulated seconds per second of animation.

    Returns
    -------
    numpy.ndarray
        ``t[0], t[0] + speed / fps, ...`` up to ``t[-1]``.
    """
    step = speed / fps
    n = int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    return t[0] + step * np.arange(n)


def sea_elevation(sea) -> Callable[[np.ndarray, float], np.ndarray] | None:
    """The elevation callable ``eta(x, t)`` of a sea, or None for flat water.

    Parameters
    ----------
    sea : crane_lti.models.waves.Sea or crane_lti.models.waves.WaveForces
        A sea, or wave forces (their ``sea``; None for the report's forces).

    Returns
    -------
    callable or None
    """

    if isinstance(sea, WaveForces):
        sea = sea.sea
        if sea is None:
            return None
    if not isinstance(sea, Sea):
        raise TypeError(f"sea must be a Sea or WaveForces, got {type(sea).__name__}")
    return sea.elevation


def animate(
    result,
    path: str | Path,
    *,
    fps: int = 10,
    speed: float = 10.0,
    elevation: Callable[[np.ndarray, float], np.ndarray] | None = None,
    dpi: int = 80,
    sea=None,
) -> Path:
    """Write an animation of a simulation result (GIF, or MP4 where ffmpeg exists).

    Parameters
    ----------
    result : SimulationResult
        Any result of :func:`crane_lti.simulation.simulate` (reduced or dependent model).
    path : str or Path
        Output file; ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg).
    fps : int, optional
        Frames per second (1 to 60).
    speed : float, optional
        Simulated seconds per second of animation (> 0); the frames are the result
        interpolated at ``t0 + k speed / fps``.
    elevation : callable, optional
        Sea surface ``eta(x, t)`` [m] for x [m] (array) and t [s]; default flat
        (``eta = 0``).
    dpi : int, optional
        Resolution of the frames (the figure is 6.4 x 4.8 inches).
    sea : crane_lti.models.waves.Sea or crane_lti.models.waves.WaveForces, optional
        The sea of a run with waves: its :meth:`~crane_lti.models.waves.Sea.elevation` is drawn
        (a ``WaveForces`` from :func:`~crane_lti.models.waves.hull_wave_forces` carries its
        sea; the report's forces have none: flat). Not together with ``elevation``.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        For another suffix, or ``.mp4`` without ffmpeg.
    """

    matplotlib.use("Agg", force=False)
    from matplotlib.animation import FFMpegWriter, FuncAnimation

    path = Path(path)
    fps = as_int(fps, "fps", low=1, high=60)
    speed = as_float(speed, "speed", low=0.0, low_open=True)
    dpi = as_int(dpi, "dpi", low=20, high=400)
    if path.suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ValueError("path: .mp4 needs ffmpeg on the PATH; use a .gif")
    elif path.suffix != ".gif":
        raise ValueError(f"path must end in .gif or .mp4, got {path.name!r}")
    if elevation is not None and not callable(elevation):
        raise TypeError("elevation must be a callable eta(x, t) [m] or None")
    if sea is not None:
        if elevation is not None:
            raise ValueError("pass sea or elevation, not both")
        elevation = sea_elevation(sea)
    times = frame_times(result.t, fps, speed)
    pos = result.point_positions()  # (n_t, n_points, 2)
    frames = np.empty((times.size,) + pos.shape[1:])
    for i in range(pos.shape[1]):
        for k in range(2):
            frames[:, i, k] = np.interp(times, result.t, pos[:, i, k])
    P = {name: frames[:, i] for i, name in enumerate(POINTS)}
    up = P["CM1"] - 0.5 * (P["H1"] + P["H2"])
    xs = frames[..., 0]
    ys = frames[..., 1]
    pad = 5.0
    xlim = (xs.min() - pad, xs.max() + pad)
    ylim = (min(ys.min(), -10.0) - pad, ys.max() + pad)
    sea_x = np.linspace(*xlim, 200)

    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=dpi, layout="constrained")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    sea, = ax.plot([], [], color="C9", lw=1.2, label="sea surface")
    hull, = ax.fill([], [], color="0.8", ec="k", lw=1.0, label="boat")
    mast, = ax.plot([], [], "k-", lw=2, label="mast")
    arm, = ax.plot([], [], "-", color="C0", lw=4, label="arm")
    cable, = ax.plot([], [], "--", color="C2", lw=1.0, label="cable")
    rod, = ax.plot([], [], "-", color="C1", lw=2.5, label="rod")
    load, = ax.plot([], [], "s", color="C3", ms=8, label="load")
    stamp = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)

    def seg(*names: str, k: int) -> tuple[np.ndarray, np.ndarray]:
        pts = np.array([P[n][k] for n in names])
        return pts[:, 0], pts[:, 1]

    def draw(k: int):
        eta = np.zeros_like(sea_x) if elevation is None else np.broadcast_to(
            np.asarray(elevation(sea_x, float(times[k])), dtype=float), sea_x.shape)
        sea.set_data(sea_x, eta)
        corners = np.array([P["H1"][k], P["H2"][k], P["H2"][k] + up[k], P["H1"][k] + up[k]])
        hull.set_xy(corners)
        mast.set_data(*seg("CM1", "A", "B", k=k))
        arm.set_data(*seg("A", "CM2", k=k))
        cable.set_data(*seg("B", "CM2", k=k))
        rod.set_data(*seg("CM2", "CM3", "P", k=k))
        load.set_data([P["P"][k][0]], [P["P"][k][1]])
        stamp.set_text(f"t = {times[k]:6.1f} s")
        return sea, hull, mast, arm, cable, rod, load, stamp

    try:
        if path.suffix == ".mp4":
            anim = FuncAnimation(fig, draw, frames=times.size, blit=False)
            with atomic_path(path) as tmp:  # ffmpeg writes to a path: a temporary one
                anim.save(tmp, writer=FFMpegWriter(fps=fps), dpi=dpi)
        else:
            _save_gif(fig, draw, times.size, fps, path)
    finally:
        plt.close(fig)
    return path


def _save_gif(fig, draw: Callable[[int], object], n: int, fps: int, path: Path) -> None:
    """Render the frames on the Agg canvas and write them with Pillow (one palette)."""
    from PIL import Image

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")  # lay out once: the axes do not change
    images = []
    palette = None
    for k in range(n):
        draw(k)
        fig.canvas.draw()
        rgb = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        if palette is None:
            palette = rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    atomic_write(path, lambda fh: images[0].save(
        fh, format="GIF", save_all=True, append_images=images[1:],
        duration=round(1000 / fps), loop=0, optimize=False))
