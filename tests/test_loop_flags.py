"""Quotable closed-loop analysis: pole labels, flags, band attenuation, Bode with phase."""

import dataclasses

import control
import matplotlib
import numpy as np
import pytest

import crane_lti as cl
from crane_lti.analysis.frequency import FrequencyResponse
from crane_lti.analysis.modal import eigen_analysis
from crane_lti.controllers import lqg
from crane_lti.controllers.flags import (
    DEFAULT_THRESHOLDS,
    MODE_GROUPS,
    Flag,
    Thresholds,
    format_flags,
    label_poles,
    loop_flags,
    margin_flags,
    mode_shares,
    pole_flags,
    state_group,
    unstable_poles,
)
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.margins import LoopMargins, WaveResponse
from crane_lti.models.waves import jonswap_spectrum

matplotlib.use("Agg")
TS = 0.1
PLANT_GROUPS = ("boat heave/pitch", "arm", "rod and load")


@pytest.fixture(scope="module")
def lin():
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    return cl.linearize(model, tr.q, tr.u)


@pytest.fixture(scope="module")
def design():
    """The headline's report-waves design (as crane_lti.cases.compensation builds it)."""
    from crane_lti.cases.compensation_cases import (
        headline_design,
        headline_scenario,
        report_design,
    )

    sc = headline_scenario(cl.CraneParams(), waves="report", duration=60.0,
                           parameters=report_design())
    return headline_design(sc)


@pytest.fixture(scope="module")
def report_loop(design):
    return feedback_loop(design.lin, design.linear, name="report waves")


# ---------------------------------------------------------------- thresholds, Flag
def test_thresholds_are_defined_once_and_checked():
    t = DEFAULT_THRESHOLDS
    assert (t.damping, t.disk_margin, t.delay_margin_samples, t.delay_margin_seconds) == (
        0.1, 0.3, 1.0, 0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.damping = 0.2
    for bad in ({"damping": 1.5}, {"disk_margin": -1.0}, {"delay_margin_samples": np.nan}):
        with pytest.raises(ValueError):
            Thresholds(**bad)
    with pytest.raises(ValueError, match="what"):
        Flag("nonsense", "M", 1.0, 0.0, "x")
    f = Flag("damping", "pole 1 (arm)", 0.05, 0.1, "low damping")
    assert str(f) == "low damping" and f.as_dict()["value"] == 0.05
    assert "- low damping" in format_flags([f]) and "no flags" in format_flags([])


# ---------------------------------------------------------------- labels
def test_state_groups_of_the_loops_state_names():
    cases = {
        "y1": "boat heave/pitch", "th1_dot": "boat heave/pitch", "th2": "arm",
        "s_dot": "rod and load", "M_actuator": "actuator", "F_applied_prev": "actuator",
        "M_delayed": "actuator", "M_prev_hat": "actuator", "Fw1_bias_pred": "wave model",
        "Fw2_s1_pred": "wave model", "Fw1_f3_pred": "wave model", "M_bias_pred": "wave model",
        "F_c0_hat": "wave model", "y1_pred": "estimator error",
        "controller_th2_dot_hat": "estimator error", "yP_im0": "controller",
        "x7": "x7",
    }
    assert {n: state_group(n)[0] for n in cases} == cases
    assert state_group("s_dot_pred") == ("estimator error", "s_dot")
    assert set(cases.values()) - {"x7"} <= set(MODE_GROUPS)


def test_separation_principle_labels_regulator_and_estimator_poles(lin):
    """LQG: the closed-loop poles are eig(A - B K) and eig(A - L C); the regulator's are
    labelled by the plant's bodies, the observer's 'estimator error'."""
    c = lqg(lin, outputs=("y1", "th1", "th2", "s"))
    ea = feedback_loop(lin, c).eigen_analysis()
    reg, obs = np.asarray(c.regulator.eigenvalues), np.asarray(c.observer.eigenvalues)
    for lam, label in zip(ea.eigenvalues, ea.dominant, strict=True):
        d_reg, d_obs = np.abs(reg - lam).min(), np.abs(obs - lam).min()
        assert min(d_reg, d_obs) < 1e-6
        if d_reg < d_obs:
            assert label in PLANT_GROUPS, (lam, label)
        else:
            assert label == "estimator error", (lam, label)
    assert {"boat heave/pitch", "rod and load"} <= set(ea.dominant)
    groups, shares = mode_shares(ea)
    np.testing.assert_allclose(shares.sum(axis=0), 1.0, rtol=1e-12)
    assert groups[:3] == PLANT_GROUPS and "estimator error" in groups


def test_participation_shares_do_not_depend_on_the_units_of_the_states(report_loop):
    """Any diagonal change of units (the same for a state and its estimate, as SI units
    are) leaves the shares as they are: they are products of right and left eigenvectors."""
    sys = report_loop.closed_loop(balanced=False)
    names = list(sys.state_labels)
    rng = np.random.default_rng(5)
    unit = {n: 10.0 ** rng.uniform(-6, 6) for n in names}
    t = np.array([unit[state_group(n)[1] or n] for n in names])  # estimate: its state's
    scaled = control.ss(sys.A * t[None, :] / t[:, None], sys.B / t[:, None],
                        sys.C * t[None, :], sys.D, sys.dt, states=names)
    a = label_poles(eigen_analysis(sys))
    b = label_poles(eigen_analysis(scaled))
    assert np.max(np.abs(a.eigenvalues - b.eigenvalues)) < 1e-12
    (ga, sa), (gb, sb) = mode_shares(a), mode_shares(b)
    assert ga == gb
    # except the nearly defective deadbeat pair at z = 0 (+-4e-8), whose eigenvectors
    # are nearly parallel (there the shares move by 0.05, the label does not)
    ok = np.abs(a.eigenvalues) > 1e-6
    assert (~ok).sum() == 2
    np.testing.assert_allclose(sa[:, ok], sb[:, ok], atol=1e-6)
    assert a.dominant == b.dominant == report_loop.eigen_analysis().dominant


def test_the_compensation_pole_table_names_physical_groups(report_loop):
    ea = report_loop.eigen_analysis()
    labels = ea.dominant
    assert set(labels) <= set(MODE_GROUPS)
    assert "M_applied_prev" not in labels  # what every pole was called before
    # the wave model's slow estimator poles at the wave frequencies, the boat's regulator
    # poles near its open-loop modes (1.15, 1.44 rad/s), estimator errors, command memory
    assert all(lab == "wave model" for lab, wn in zip(labels, ea.wn, strict=True) if wn < 0.5)
    boat = [wn for lab, wn in zip(labels, ea.wn, strict=True) if lab == "boat heave/pitch"]
    np.testing.assert_allclose(np.unique(np.round(boat, 4)), [1.1414, 1.4461])
    assert {"estimator error", "actuator"} <= set(labels)
    text = ea.table()
    assert "flag" in text.splitlines()[0] and "wave model" in text
    assert ea.notes == ("",) * len(labels)  # nothing below the thresholds here


# ---------------------------------------------------------------- pole flags
def _z_system(z, states, dt=TS):
    n = len(z)
    return control.ss(np.diag(z), np.ones((n, 1)), np.ones((1, n)), 0, dt, states=states,
                      inputs=["u"], outputs=["y"], name="toy")


def test_a_real_negative_pole_rings_at_the_nyquist_frequency():
    z = -0.835
    ea = label_poles(eigen_analysis(_z_system([z, 0.5], ["M_delayed", "y1"])))
    k = int(np.argmin(ea.eigenvalues.real))
    zeta = -np.log(abs(z)) / np.hypot(np.log(abs(z)), np.pi)  # s = ln|z|/dt + j pi/dt
    np.testing.assert_allclose(ea.zeta[k], zeta, rtol=1e-12)
    assert round(zeta, 3) == 0.057 and ea.notes[k] == "zeta < 0.1 (Nyquist)"
    assert ea.dominant[k] == "actuator" and ea.notes[1 - k] == ""
    flags = pole_flags(ea, name="toy")
    assert [f.what for f in flags] == ["damping"]
    f = flags[0]
    np.testing.assert_allclose([f.value, f.threshold], [zeta, 0.1])
    assert "Nyquist frequency pi/dt = 31.42 rad/s" in f.message and "(actuator)" in f.subject
    # the threshold decides: below 0.057 nothing is flagged
    assert pole_flags(ea, Thresholds(damping=0.05)) == []


def test_conjugate_pairs_are_flagged_once_and_instability_first():
    r, th = 0.97, 0.6
    z = [r * np.exp(1j * th), r * np.exp(-1j * th), 1.2]
    A = np.array([[r * np.cos(th), -r * np.sin(th), 0], [r * np.sin(th), r * np.cos(th), 0],
                  [0, 0, 1.2]])
    sys = control.ss(A, np.ones((3, 1)), np.ones((1, 3)), 0, TS, states=["th2", "th2_dot", "s"],
                     inputs=["u"], outputs=["y"])
    ea = label_poles(eigen_analysis(sys))
    assert _close_sets(ea.eigenvalues, z)
    flags = pole_flags(ea, name="toy")
    assert [f.what for f in flags] == ["closed_loop_unstable", "damping"]
    assert flags[0].value == pytest.approx(1.2) and "1 pole outside the unit circle: rod and load" \
        in flags[0].message
    assert flags[1].subject.startswith("poles ") and "(arm)" in flags[1].subject
    assert "unstable" in ea.notes


def _close_sets(a, b):
    return np.allclose(np.sort_complex(np.asarray(a)), np.sort_complex(np.asarray(b)))


# ---------------------------------------------------------------- margin flags
def _margins(**kw):
    base = dict(channels=("M", "F"), gain_margin=np.array([2.0, 3.0]),
                phase_margin=np.array([40.0, 50.0]), stability_margin=np.array([0.5, 0.6]),
                stability_frequency=np.array([1.0, 2.0]), phase_crossover=np.array([2.0, 4.0]),
                gain_crossover=np.array([1.0, 2.0]), delay_margin=np.array([0.5, 0.05]),
                delay_margin_samples=np.array([5.0, 0.5]),
                loop_disk_margin=np.array([0.5, 0.29]), disk_margin=0.2855,
                disk_gain_margin_db=2.5, disk_phase_margin=16.0, disk_frequency=1.06, dt=TS,
                name="toy")
    base.update(kw)
    return LoopMargins(**base)


def test_thin_margins_are_flagged_against_the_thresholds():
    flags = margin_flags(_margins())
    assert [(f.what, f.subject) for f in flags] == [
        ("disk_margin", "M, F"), ("loop_disk_margin", "F"), ("delay_margin", "F")]
    assert flags[0].value == 0.2855 and flags[0].threshold == 0.3
    assert "+-2.50 dB" in flags[0].message and "+-16.0 deg" in flags[0].message
    assert flags[2].value == 0.5 and "0.5 samples" in flags[2].message
    loose = Thresholds(disk_margin=0.25, delay_margin_samples=0.4)
    assert margin_flags(_margins(), loose) == []
    # a continuous loop: the delay margin in seconds against delay_margin_seconds
    cont = margin_flags(_margins(dt=0.0, delay_margin_samples=None))
    assert [f.value for f in cont if f.what == "delay_margin"] == [0.05]


def test_loop_flags_of_the_compensation_loop_with_a_delay(design):
    """The report-waves design with an unmodelled one-sample delay: thin F loop."""
    loop = feedback_loop(design.lin, design.linear, delay=1, name="report delay")
    m = loop.margins()
    flags = loop.flags(margins=m)
    assert flags == loop_flags(loop, margins=m)
    kinds = {(f.what, f.subject): f for f in flags}
    assert set(kinds) == {("disk_margin", "M, F"), ("loop_disk_margin", "F"),
                          ("delay_margin", "F")}
    assert kinds["disk_margin", "M, F"].value == m.disk_margin < 0.3
    assert kinds["delay_margin", "F"].value == pytest.approx(m.delay_margin_samples[1])
    assert m.delay_margin_samples[1] < 1.0
    assert loop_flags(loop, Thresholds(disk_margin=0.2, delay_margin_samples=0.5),
                      margins=m) == []


# ---------------------------------------------------------------- unstable open loop
@pytest.fixture(scope="module")
def unstable_plant_loop():
    """x' = 0.5 x + Fw1 + M, y1 = xP = x; M = -2 y1: open loop unstable, closed stable."""
    plant = control.ss([[0.5]], [[1.0, 1.0]], [[1.0], [1.0]], np.zeros((2, 2)),
                       states=["x"], inputs=["Fw1", "M"], outputs=["y1", "xP"], name="p")
    ctrl = control.ss([], [], [], [[-2.0]], inputs=["y1"], outputs=["M"])
    return feedback_loop(plant, ctrl, performance=["xP"], name="toy")


def test_an_unstable_open_loop_is_marked(unstable_plant_loop):
    loop = unstable_plant_loop
    assert unstable_poles(loop.open_loop()) == 1 and unstable_poles(loop.closed_loop()) == 0
    wr = loop.wave_response(np.logspace(-2, 1, 200))
    assert wr.open_unstable == 1
    assert wr.open_label == "open loop (unstable: 1 pole in the right half-plane)"
    flags = loop.flags()
    assert [f.what for f in flags] == ["open_loop_unstable"]
    assert "unstable reference" in flags[0].message
    ba = wr.band_attenuation(band=(0.1, 1.0))
    assert "open loop unstable (1 pole in the right half-plane)" in ba.table()
    fig = wr.plot()
    assert any("unstable" in t.get_text() for leg in fig.legends for t in leg.get_texts())
    assert "not a steady state" in fig.legends[0].get_title().get_text()
    open_line = fig.axes[0].get_lines()[0]
    assert open_line.get_linestyle() == "--"
    # |H_open| = 1/|jw - 0.5|, |H_closed| = 1/|jw + 1.5|: attenuation closed form
    w = wr.open.w
    np.testing.assert_allclose(wr.attenuation_db()[0, 0],
                               20 * np.log10(np.abs(1j * w + 1.5) / np.abs(1j * w - 0.5)),
                               rtol=1e-12)


# ---------------------------------------------------------------- band attenuation
def _response(H, w):
    return FrequencyResponse(w=w, H=np.asarray(H, dtype=complex)[None, None, :],
                             outputs=("xP",), inputs=("Fw1",))


def test_band_attenuation_closed_forms():
    w = np.linspace(0.5, 3.0, 25001)
    wr = WaveResponse(open=_response(np.ones_like(w), w), closed=_response(w, w), name="t")
    ba = wr.band_attenuation(band=(1.0, 2.0))
    a, b = w[w >= 1.0][0], w[w <= 2.0][-1]  # the grid points at the band's ends
    # flat: 10 log10(int 1 / int w^2) over [a, b] (3/7 for [1, 2]); worst at b: -6.02 dB
    np.testing.assert_allclose(ba.energy_db[0, 0], 10 * np.log10(3 * (b - a) / (b**3 - a**3)),
                               atol=1e-6)
    assert round(ba.energy_db[0, 0], 2) == round(10 * np.log10(3 / 7), 2)
    np.testing.assert_allclose(ba.worst_db[0, 0], -20 * np.log10(b), atol=1e-9)
    assert ba.worst_frequency[0, 0] == b and ba.band == (1.0, 2.0)
    assert ba.weighting == "flat" and ba.energy is None
    # a spectrum S = w^-2 weighs the band: 10 log10(int w^-2 / int 1) = -10 log10(a b)
    ba2 = wr.band_attenuation(lambda x: x**-2.0, band=(1.0, 2.0))
    np.testing.assert_allclose(ba2.energy_db[0, 0], -10 * np.log10(a * b), atol=1e-6)
    assert ba2.weighting == "spectrum"
    # the default band of a spectrum holds 90 % of its energy: a Gaussian's 5..95 % points
    sigma = 0.1
    gauss = np.exp(-((w - 1.5) ** 2) / (2 * sigma**2))
    ba3 = wr.band_attenuation(gauss)
    np.testing.assert_allclose(ba3.band, [1.5 - 1.644854 * sigma, 1.5 + 1.644854 * sigma],
                               atol=1e-4)
    assert ba3.energy == 0.9 and "90 % of its energy" in ba3.table()
    assert ba3.as_dict()["channels"]["Fw1->xP"]["energy_db"] == ba3.energy_db[0, 0]
    with pytest.raises(ValueError, match="band"):
        wr.band_attenuation(band=(0.1, 1.0))
    with pytest.raises(ValueError, match="spectrum"):
        wr.band_attenuation(-gauss)
    with pytest.raises(ValueError, match="grid points"):
        wr.band_attenuation(band=(1.0, 1.0001))


def test_band_attenuation_of_the_compensation_loop_in_the_design_sea(report_loop):
    wr = report_loop.wave_response()
    sea = cl.jonswap_sea(2.0, 10.0, 3.3, seed=1)
    ba = wr.band_attenuation(sea)
    direct = wr.band_attenuation(lambda w: jonswap_spectrum(w, 2.0, 10.0, 3.3))
    np.testing.assert_array_equal(ba.energy_db, direct.energy_db)
    lo, hi = ba.band
    assert 0.4 < lo < 2 * np.pi / 10.0 < hi < 1.5  # around the peak frequency 0.628 rad/s
    att = wr.attenuation_db()
    sel = (wr.open.w >= lo) & (wr.open.w <= hi)
    # an energy-weighted mean lies between the worst and the best frequency of the band
    assert np.all(ba.worst_db <= ba.energy_db) and np.all(ba.energy_db <= att[..., sel].max(-1))
    np.testing.assert_array_equal(ba.worst_db, att[..., sel].min(-1))
    text = ba.table()
    assert "Fw1 -> xP" in text and "weighting: the input spectrum" in text
    assert wr.open_unstable == 0 and "unstable" not in text


def test_wave_response_plot_has_phase_rows_and_a_band(report_loop):
    wr = report_loop.wave_response(np.logspace(-2, 1, 100))
    fig = wr.plot(band=(0.5, 1.2))
    assert len(fig.axes) == 2 * 2 * 2  # magnitude and phase row per output, per input
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert "|Fw1 -> xP| [m/N]" in ylabels and "phase Fw1 -> xP [deg]" in ylabels
    phase = fig.axes[2].get_lines()[0].get_ydata()  # row 1: phase of Fw1 -> xP
    np.testing.assert_allclose(phase, np.degrees(np.angle(wr.open.H[0, 0])))
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["open loop", "closed loop", "wave band"]
    assert len(wr.plot(phase=False).axes) == 4
