"""Every figure of ``reproduce``: labels with units, finite axis limits, legends outside
the data, no negative zeros; the animation's frame count and size."""

import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from crane_lti import CraneParams  # noqa: E402
from crane_lti.report.figures import problem1_figures, problem2_figures  # noqa: E402
from crane_lti.report.results import problem1_results, problem2_results  # noqa: E402

UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def figures():
    import matplotlib.pyplot as plt

    _, obj1 = problem1_results(CraneParams(), t_final=60.0)
    _, obj2 = problem2_results(CraneParams(), wave_dt=0.1)
    captured = []

    def keep(fig, out, name):
        captured.append((name, fig))
        return f"figures/{name}.png"

    problem1_figures(obj1, None, keep)
    problem2_figures(obj2, None, keep)
    yield captured
    for _, fig in captured:
        plt.close(fig)


@pytest.mark.slow
def test_every_reproduce_figure_is_there(figures):
    assert [n for n, _ in figures] == ["fig1_1", "fig1_2", "fig1_3", "fig2_1", "fig2_2",
                                       "fig2_3", "fig2_4"]


@pytest.mark.slow
def test_axes_have_units_finite_limits_and_outside_legends(figures):
    for name, fig in figures:
        fig.canvas.draw()
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            assert UNIT.search(ax.get_ylabel()), (name, ax.get_ylabel())
            if ax.get_xlabel():
                assert UNIT.search(ax.get_xlabel()), (name, ax.get_xlabel())
            lo, hi = ax.get_ylim()
            assert np.isfinite([lo, hi]).all() and hi > lo, name
            leg = ax.get_legend()
            if leg is not None:  # a legend does not cover the data: it is outside
                lb = leg.get_window_extent()
                ab = ax.get_window_extent()
                assert lb.x0 >= ab.x1 - 1 or lb.y0 >= ab.y1 - 1, name
            texts = [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
            texts += [t.get_text() for t in ax.get_yticklabels()]
            assert not any(re.search(r"-0\.0+(?!\d*[1-9])\b", t) for t in texts), name
        if fig._suptitle is not None:
            assert "-0.0000" not in fig._suptitle.get_text()


@pytest.mark.slow
def test_drift_axis_floor_and_all_five_histories(figures):
    fig = dict(figures)["fig1_3"]
    axes = [ax for ax in fig.axes if ax.get_yscale() == "log"]
    assert len(axes) == 5
    eps = np.finfo(float).eps
    for ax in axes:
        lo, hi = ax.get_ylim()
        assert eps / 10 < lo < eps and hi < 1.0  # no 1e-314 floor, no 1e6 ceiling
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            if y.size > 2:
                assert y.min() >= eps * (1 - 1e-12)


def test_frf_has_channel_unit_and_wrapped_phase():
    from crane_lti import CraneModel, find_equilibria, frf, linearize, nearest
    from crane_lti.plotting.linear import plot_bode, plot_frf

    model = CraneModel(lock_s=20.0)
    lin = linearize(model, nearest(find_equilibria(model), [-0.0083, -0.0577, -0.0288]))
    H = frf(lin, "M", "y1", np.logspace(-2, 1, 200))
    fig = plot_frf(H)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "|H| [m/(N m)]" and ax.get_legend() is None
    bode = plot_bode(H)
    phase = bode.axes[1].get_lines()[0].get_ydata()
    assert np.all(phase >= -180.0) and np.all(phase <= 180.0)


def test_animation_frame_count_and_size(tmp_path):
    from PIL import Image

    from crane_lti import DependentModel, seed_initial_state, simulate
    from crane_lti.cases.scenarios import seed_inputs
    from crane_lti.plotting.animation import animate, frame_times

    res = simulate(DependentModel(), (0.0, 10.0), seed_initial_state(), seed_inputs(),
                   t_eval=np.arange(0.0, 10.5, 0.5))
    path = animate(res, tmp_path / "a.gif", fps=5, speed=2.0, dpi=40,
                   elevation=lambda x, t: 0.5 * np.sin(0.1 * x - t))
    im = Image.open(path)
    assert im.n_frames == len(frame_times(res.t, 5, 2.0)) == 26
    assert im.size == (256, 192)  # 6.4 x 4.8 inches at 40 dpi
    with pytest.raises(ValueError, match="gif or .mp4"):
        animate(res, tmp_path / "a.avi")
    with pytest.raises(ValueError, match="fps"):
        animate(res, tmp_path / "a.gif", fps=0)


def test_result_animate_draws_the_sea_of_a_run_with_waves(tmp_path):
    from PIL import Image, ImageChops

    from crane_lti import DependentModel, seed_initial_state, simulate
    from crane_lti.models.waves import hull_wave_forces, jonswap_sea, report_wave_forces
    from crane_lti.plotting.animation import frame_times, sea_elevation

    wf = hull_wave_forces(jonswap_sea(4.0, 10.0, seed=3))
    res = simulate(DependentModel(), (0.0, 4.0), seed_initial_state(),
                   {"Fw1": lambda t: wf.forces(np.atleast_1d(t))[..., 0].reshape(np.shape(t)),
                    "Fw2": lambda t: wf.forces(np.atleast_1d(t))[..., 1].reshape(np.shape(t))},
                   t_eval=np.arange(0.0, 4.25, 0.25))
    wavy = res.animate(tmp_path / "sea.gif", fps=4, speed=2.0, dpi=40, sea=wf)
    flat = res.animate(tmp_path / "flat.gif", fps=4, speed=2.0, dpi=40)
    a, b = Image.open(wavy), Image.open(flat)
    assert a.n_frames == b.n_frames == len(frame_times(res.t, 4, 2.0)) == 9
    assert a.size == b.size == (256, 192)
    assert ImageChops.difference(a.convert("RGB"), b.convert("RGB")).getbbox() is not None
    assert sea_elevation(wf) == wf.sea.elevation and sea_elevation(report_wave_forces()) is None
    with pytest.raises(TypeError, match="sea must be"):
        res.animate(tmp_path / "x.gif", sea=1.0)
    with pytest.raises(ValueError, match="not both"):
        res.animate(tmp_path / "x.gif", sea=wf, elevation=wf.sea.elevation)


def test_drift_floor_legend_counts():
    """The floor markers' legend says how many samples sit on the floor and how many of
    them are exact zeros, in words that agree in number."""
    from crane_lti.plotting.simulation import _floor_label

    assert _floor_label(1, 1) == "1 sample below 2.2e-16 (1 exact zero)"
    assert _floor_label(289, 0) == "289 samples below 2.2e-16 (0 exact zeros)"


def test_save_figure_writes_atomically_and_closes(tmp_path):
    import matplotlib.pyplot as plt

    from crane_lti.report.figures import save_figure

    fig = plt.figure()
    fig.add_subplot().plot([0, 1], [0, 1])
    assert save_figure(fig, tmp_path, "a") == "figures/a.png"
    assert (tmp_path / "figures" / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == ["a.png"]

    class Broken(type(fig)):
        def savefig(self, fname, **kwargs):
            fname.write(b"half")  # a file object: the writer's temporary file
            raise OSError("disk full")

    broken = plt.figure(FigureClass=Broken)
    with pytest.raises(OSError, match="disk full"):
        save_figure(broken, tmp_path, "a")
    # the earlier figure is intact and no temporary file is left behind
    assert (tmp_path / "figures" / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == ["a.png"]
    assert not plt.fignum_exists(broken.number)
