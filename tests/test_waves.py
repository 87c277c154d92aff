"""Waves: JONSWAP statistics, the periodogram, hull forces, records that do not repeat."""

import pickle
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, signal

from crane_lti.cases.scenarios import seed_inputs
from crane_lti.errors import HullModelValidityError, HullModelValidityWarning
from crane_lti.models.geometry import Kinematics
from crane_lti.models.waves import (
    Sea,
    WaveForces,
    hull_wave_forces,
    jonswap_sea,
    jonswap_spectrum,
    regular_sea,
    report_wave_forces,
)
from crane_lti.params import CraneParams

T3H = np.arange(0.0, 3 * 3600.0, 0.25)
VALIDITY_DOC = Path(__file__).resolve().parents[1] / "docs" / "waves.md"


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_hm0_of_a_3h_record_within_2_percent(gamma):
    sea = jonswap_sea(2.0, 10.0, gamma, seed=11)
    eta = sea.elevation(0.0, T3H)
    hm0 = 4.0 * np.std(eta)
    assert abs(hm0 / 2.0 - 1.0) < 0.02
    # and the record's variance is the discrete m0 (cross terms average out over 3 h)
    assert abs(np.var(eta) / sea.m0 - 1.0) < 0.02


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_exact_m0_scaling(gamma):
    sea = jonswap_sea(2.0, 10.0, gamma, seed=3, exact_m0=True)
    assert sea.m0 == pytest.approx(2.0**2 / 16, rel=1e-12)
    assert sea.hm0 == pytest.approx(2.0, rel=1e-12)


def test_spectrum_normalization_and_peak():
    Hs, Tp = 2.0, 10.0
    wp = 2 * np.pi / Tp

    def m0(gamma):
        return integrate.quad(
            lambda w: jonswap_spectrum(w, Hs, Tp, gamma), 1e-3, 60.0, points=[wp], limit=400
        )[0]

    # gamma = 1 is Pierson-Moskowitz: m0 = Hs^2/16 exactly
    assert m0(1.0) == pytest.approx(Hs**2 / 16, rel=1e-7)
    # the standard normalization: Hm0/Hs = 1.0012 at 3.3, 0.991 at 7
    assert 4 * np.sqrt(m0(3.3)) / Hs == pytest.approx(1.0012, abs=1e-4)
    assert 4 * np.sqrt(m0(7.0)) / Hs == pytest.approx(0.9912, abs=1e-4)
    # peak at wp, enhanced by gamma (times the normalization)
    w = np.linspace(0.3, 1.5, 24001)
    s = jonswap_spectrum(w, Hs, Tp, 3.3)
    assert w[np.argmax(s)] == pytest.approx(wp, abs=1e-4)
    ratio = jonswap_spectrum(wp, Hs, Tp, 3.3) / jonswap_spectrum(wp, Hs, Tp, 1.0)
    assert ratio == pytest.approx(3.3 * (1 - 0.287 * np.log(3.3)), rel=1e-12)
    assert jonswap_spectrum(0.0, Hs, Tp) == 0.0


def test_periodogram_follows_the_spectrum():
    sea = jonswap_sea(2.0, 10.0, 3.3, seed=5)
    fs = 2.0  # Nyquist 6.28 rad/s, above the highest component (5.03 rad/s)
    eta = sea.elevation(0.0, T3H[::2])
    f, pxx = signal.welch(eta, fs=fs, nperseg=2048)
    w, s_meas = 2 * np.pi * f, pxx / (2 * np.pi)  # m^2/Hz -> m^2 s/rad
    s_true = sea.spectrum(w)
    edges = np.arange(0.4, 2.0, 0.1)  # about 8.5 components per band
    errors = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = (w >= lo) & (w < hi)
        if s_true[band].mean() < 0.05 * s_true.max():
            continue
        errors.append(s_meas[band].mean() / s_true[band].mean() - 1.0)
    errors = np.array(errors)
    assert errors.size >= 6
    assert np.abs(errors).max() < 0.15, errors
    assert np.abs(errors).mean() < 0.08, errors
    # total variance of the periodogram equals that of the record
    assert integrate.trapezoid(s_meas, w) == pytest.approx(np.var(eta), rel=0.02)


def test_jittered_record_does_not_repeat():
    dw = 0.01
    rep = 2 * np.pi / dw  # 628 s
    kw = dict(n_components=300, omega_range=(9.5 * dw, 309.5 * dw), seed=2)
    t = np.arange(0.0, 600.0, 0.5)
    equal = jonswap_sea(2.0, 10.0, 3.3, jitter=False, **kw)
    # bin centres at integer multiples of dw: the record repeats every 2 pi / dw
    np.testing.assert_allclose(equal.elevation(0.0, t + rep), equal.elevation(0.0, t), atol=1e-9)
    jittered = jonswap_sea(2.0, 10.0, 3.3, **kw)
    a, b = jittered.elevation(0.0, t), jittered.elevation(0.0, t + rep)
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.3


def test_seed_reproducibility():
    a = jonswap_sea(2.0, 10.0, seed=42)
    b = jonswap_sea(2.0, 10.0, seed=42)
    c = jonswap_sea(2.0, 10.0, seed=43)
    np.testing.assert_array_equal(a.phases, b.phases)
    np.testing.assert_array_equal(a.omegas, b.omegas)
    assert not np.allclose(a.phases, c.phases)
    assert a.seed == 42
    fresh = jonswap_sea(2.0, 10.0)
    again = jonswap_sea(2.0, 10.0, seed=fresh.seed)
    np.testing.assert_array_equal(fresh.phases, again.phases)
    child = np.random.SeedSequence(7).spawn(3)[2]
    from_child = jonswap_sea(2.0, 10.0, seed=child)
    np.testing.assert_array_equal(
        jonswap_sea(2.0, 10.0, seed=from_child.seed).phases, from_child.phases
    )


@pytest.mark.parametrize("sampling", ["point", "half_hull"])
def test_hull_forces_are_kw_eta_plus_dw_eta_dot(sampling):
    params = CraneParams()
    q_ref = np.array([0.3, 0.02, 0.3, 22.0])
    sea = jonswap_sea(2.0, 10.0, seed=9, n_components=120)
    wf = hull_wave_forces(sea, params, q_ref=q_ref, sampling=sampling)
    x = Kinematics(params).positions(q_ref, ["H1", "H2"])[:, 0]
    np.testing.assert_allclose(wf.hull_x, x)
    assert x[0] == pytest.approx(-params.b * np.cos(0.02) + params.h1 * np.sin(0.02))
    t = np.linspace(0.0, 200.0, 801)
    F = wf.forces(t)
    L = 0.0
    if sampling == "half_hull":
        L = wf.half_length
        assert L == pytest.approx(x[1] - x[0])
    for j in range(2):
        if sampling == "point":
            eta = sea.elevation(x[j], t)
            eta_dot = sea.elevation_rate(x[j], t)
        else:
            eta = sea.mean_elevation(x[j], t, L)
            h = 1e-4
            eta_dot = (sea.mean_elevation(x[j], t + h, L) - sea.mean_elevation(x[j], t - h, L))
            eta_dot /= 2 * h
        expected = params.kw * eta + params.dw * eta_dot
        np.testing.assert_allclose(F[:, j], expected, atol=1e-6 * np.abs(expected).max())
        np.testing.assert_allclose(wf.hull_elevation(t)[:, j], eta, atol=1e-12)


def test_elevation_rate_and_force_rate_match_finite_differences():
    sea = jonswap_sea(2.0, 10.0, seed=1, n_components=80)
    t = np.linspace(0.0, 100.0, 201)
    h = 1e-5
    fd = (sea.elevation(3.0, t + h) - sea.elevation(3.0, t - h)) / (2 * h)
    np.testing.assert_allclose(sea.elevation_rate(3.0, t), fd, atol=1e-7)
    wf = hull_wave_forces(sea)
    fd = (wf.forces(t + h) - wf.forces(t - h)) / (2 * h)
    np.testing.assert_allclose(wf.rates(t), fd, atol=1e-6 * np.abs(fd).max())


def test_mean_elevation_is_the_interval_average():
    sea = jonswap_sea(2.0, 8.0, seed=4, n_components=60, heading=0.4)
    xs = np.linspace(-30.0, 0.0, 3001)
    for t in (0.0, 13.7):
        numeric = integrate.trapezoid(sea.elevation(xs, t), xs) / 30.0
        assert sea.mean_elevation(-15.0, t, 30.0) == pytest.approx(numeric, abs=1e-6)
    assert sea.mean_elevation(2.0, 1.0, 0.0) == pytest.approx(sea.elevation(2.0, 1.0))


def test_short_wave_drives_h1_h2_in_phase_but_averages_out():
    params = CraneParams()
    g = params.g
    w = np.sqrt(2 * np.pi * g / 30.0)  # 30 m wavelength: 1.447 rad/s
    assert w == pytest.approx(1.447, abs=1e-3)
    sea = regular_sea(1.0, w)
    t = np.linspace(0.0, 30.0, 301)
    # beyond the hull model's validity (1 rad/s) on purpose: ignored here, warned by default
    point = hull_wave_forces(sea, params, validity="ignore").forces(t)
    np.testing.assert_allclose(point[:, 0], point[:, 1], atol=1e-6 * np.abs(point).max())
    avg = hull_wave_forces(sea, params, sampling="half_hull", validity="ignore").forces(t)
    assert np.abs(avg).max() < 1e-9 * np.abs(point).max()
    # a long wave (0.3 rad/s) is nearly unaffected by the averaging
    long_sea = regular_sea(1.0, 0.3)
    p = hull_wave_forces(long_sea, params).forces(t)
    a = hull_wave_forces(long_sea, params, sampling="half_hull").forces(t)
    z = 0.3**2 / g * 30.0 / 2
    np.testing.assert_allclose(a, np.sin(z) / z * p, atol=1e-9 * np.abs(p).max())
    assert np.sin(z) / z > 0.996


def test_regular_wave_travels_along_heading():
    sea = regular_sea(0.5, 0.6, 0.3)
    c = sea.omegas[0] / sea.wavenumbers[0]  # phase speed
    x, t = np.linspace(-20, 20, 9), 3.0
    np.testing.assert_allclose(sea.elevation(x + c * 2.0, t + 2.0), sea.elevation(x, t), atol=1e-12)
    back = regular_sea(0.5, 0.6, 0.3, heading=np.pi)
    np.testing.assert_allclose(back.elevation(-x, t), sea.elevation(x, t), atol=1e-12)
    beam = regular_sea(0.5, 0.6, 0.3, heading=np.pi / 2)
    np.testing.assert_allclose(beam.elevation(x, t), beam.elevation(0.0, t), atol=1e-12)
    assert sea.elevation(0.0, 0.0) == pytest.approx(0.5 * np.cos(0.3))


def test_report_forces_equal_the_seed_scenario_waves():
    t = np.linspace(0.0, 300.0, 1201)
    wf = report_wave_forces()
    np.testing.assert_allclose(wf.forces(t), seed_inputs()(t)[:, :2], rtol=0, atol=1e-6)
    assert wf.forces(5.0).shape == (2,)
    assert wf.seed is None
    with pytest.raises(ValueError, match="not made by a sea"):
        wf.hull_elevation(t)


def test_arrays_for_a_compiled_integrator():
    wf = hull_wave_forces(jonswap_sea(2.0, 10.0, seed=8, n_components=50))
    arr = wf.as_arrays()
    t = np.linspace(0.0, 50.0, 11)
    manual = np.array(
        [
            [
                arr["mean"][j]
                + sum(
                    arr["amplitudes"][j, i] * np.cos(arr["omegas"][i] * tk + arr["phases"][j, i])
                    for i in range(arr["omegas"].size)
                )
                for j in range(2)
            ]
            for tk in t
        ]
    )
    np.testing.assert_allclose(wf.forces(t), manual, rtol=1e-12, atol=1e-3)
    # the scalar fast path (a solver's right-hand side) equals the array path
    for tk, row in zip(t, manual, strict=True):
        np.testing.assert_allclose(wf.forces(float(tk)), row, rtol=1e-12, atol=1e-3)
        np.testing.assert_allclose(wf.forces(np.float64(tk)), row, rtol=1e-12, atol=1e-3)
    with pytest.raises(ValueError, match="non-finite"):
        wf.forces(float("nan"))
    assert all(a.flags.c_contiguous and a.dtype == float for a in arr.values())
    d = wf.as_dict()
    assert d["sea"]["seed"] == 8 and d["sampling"] == "point" and d["hull_x"] == [-15.0, 15.0]


def test_bad_input_errors():
    with pytest.raises(ValueError, match="Hs"):
        jonswap_sea(0.0, 10.0)
    with pytest.raises(ValueError, match="gamma"):
        jonswap_sea(2.0, 10.0, 0.5)
    with pytest.raises(ValueError, match="gamma"):
        jonswap_spectrum(1.0, 2.0, 10.0, 11.0)
    with pytest.raises(ValueError, match="Tp"):
        jonswap_spectrum(1.0, 2.0, -1.0)
    with pytest.raises(ValueError, match="n_components"):
        jonswap_sea(2.0, 10.0, n_components=0)
    with pytest.raises(ValueError, match="omega_range"):
        jonswap_sea(2.0, 10.0, omega_range=(1.0, 0.5))
    with pytest.raises(ValueError, match="omega_range"):
        jonswap_sea(2.0, 10.0, omega_range=3.0)
    with pytest.raises(TypeError, match="jitter"):
        jonswap_sea(2.0, 10.0, jitter=1)
    with pytest.raises(ValueError, match="seed"):
        jonswap_sea(2.0, 10.0, seed=-1)
    with pytest.raises(ValueError, match="omega"):
        jonswap_spectrum(-1.0, 2.0, 10.0)
    with pytest.raises(ValueError, match="sampling"):
        hull_wave_forces(regular_sea(1.0, 0.5), sampling="strip")
    with pytest.raises(ValueError, match="half_length"):
        hull_wave_forces(regular_sea(1.0, 0.5), half_length=10.0)
    with pytest.raises(TypeError, match="sea"):
        hull_wave_forces("calm")
    with pytest.raises(ValueError, match="one length"):
        Sea([1.0, 2.0], [0.5], [0.0])
    with pytest.raises(ValueError, match="omegas"):
        Sea([1.0], [0.0], [0.0])
    with pytest.raises(ValueError, match="amplitude"):
        regular_sea(-1.0, 0.5)
    with pytest.raises(ValueError, match="line spectrum"):
        regular_sea(1.0, 0.5).spectrum(0.5)
    with pytest.raises(ValueError, match="t must be"):
        report_wave_forces().forces(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="shape"):
        WaveForces([0.0], [[1.0]], [1.0], [[0.0]])
    with pytest.raises(ValueError, match="length"):
        regular_sea(1.0, 0.5).mean_elevation(0.0, 0.0, -1.0)


@pytest.mark.parametrize("t0", [0.0, 1234.5])
def test_equally_spaced_fast_path_equals_the_direct_sum(t0):
    from crane_lti.models import waves

    wf = hull_wave_forces(jonswap_sea(2.0, 10.0, seed=8, n_components=300))
    t = t0 + np.arange(0.0, 300.0, 0.05)  # 6000 samples: the block path
    assert waves._uniform_step(t) is not None
    sub = t[::53]
    assert waves._uniform_step(sub) is None  # short grid: the direct path
    fast = wf.forces(t)[::53]
    direct = wf.forces(sub)
    np.testing.assert_allclose(fast, direct, rtol=0, atol=1e-12 * np.abs(direct).max())
    jittered = t + np.r_[0.0, 1e-7, np.zeros(t.size - 2)]
    assert waves._uniform_step(jittered) is None


def _python_blocks(name):
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / name).read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_docs_waves_examples_run():
    blocks = _python_blocks("waves.md")
    assert blocks
    for code in blocks:
        exec(compile(code, "docs/waves.md", "exec"), {})


# ------------------------------------------------------------------ hull model validity
def _spectrum_share(Tp: float, omega: float = 1.0) -> float:
    S = lambda w: jonswap_spectrum(np.atleast_1d(w), 2.0, Tp, 3.3)[0]  # noqa: E731
    return integrate.quad(S, omega, np.inf, limit=500)[0] / integrate.quad(
        S, 0.0, np.inf, limit=500)[0]


def test_energy_share_above_1_rad_s_of_the_compensation_sea():
    """JONSWAP Hs 2, Tp 10, gamma 3.3: 11.6 % of m0 above 1 rad/s, quiet at the hull."""
    assert round(100 * _spectrum_share(10.0), 1) == 11.6
    # the default discretization (400 jittered components in 0.5 wp .. 8 wp), seed 0 and
    # the report's Monte Carlo seeds: what a realization holds
    assert round(100 * jonswap_sea(2.0, 10.0, 3.3, seed=0).energy_share_above(), 2) == 11.75
    shares = [jonswap_sea(2.0, 10.0, 3.3, seed=s).energy_share_above() for s in range(200)]
    assert (round(100 * min(shares), 1), round(100 * max(shares), 1)) == (11.0, 11.9)
    tp8 = [jonswap_sea(2.0, 8.0, 3.3, seed=s).energy_share_above() for s in range(200)]
    assert round(100 * _spectrum_share(8.0), 1) == 24.8
    assert (round(100 * min(tp8), 1), round(100 * max(tp8), 1)) == (23.6, 25.6)
    assert round(100 * _spectrum_share(7.5), 1) == 30.4
    from crane_lti.cases.compensation import LEVELS
    from crane_lti.validation.montecarlo import spawn_seeds

    report_seed = spawn_seeds(LEVELS["full"].seed, 1)[0]  # the report's JONSWAP runs
    assert report_seed == spawn_seeds(LEVELS["quick"].seed, 1)[0]
    report_tp8 = jonswap_sea(2.0, 8.0, 3.3, seed=report_seed)
    assert round(100 * report_tp8.energy_share_above(), 1) == 24.9
    with warnings.catch_warnings():
        warnings.simplefilter("error", HullModelValidityWarning)
        for seed in (0, 2024, report_seed):
            for sampling in ("point", "half_hull"):
                hull_wave_forces(jonswap_sea(2.0, 10.0, 3.3, seed=seed), sampling=sampling)
        hull_wave_forces(report_tp8)
        hull_wave_forces(regular_sea(1.0, 1.0))  # at the limit: not above it


def test_the_issues_seas_warn_naming_the_share_and_the_frequencies():
    with pytest.warns(HullModelValidityWarning, match=re.escape(
            "100.0 % of the sea's elevation energy lies above 1 rad/s (its components "
            "span 101.4 to 998.6 rad/s)")) as rec:
        hull_wave_forces(jonswap_sea(2.0, 10.0, seed=0, omega_range=(100.0, 1000.0)))
    assert rec[0].filename == __file__  # the warning points at the caller
    assert "more than 25 % is warned; validity='error' makes it an error" in str(rec[0].message)
    with pytest.warns(HullModelValidityWarning, match=re.escape("span 64.33 to 1004 rad/s")):
        wf = hull_wave_forces(jonswap_sea(2.0, 0.05, seed=0))
    assert np.abs(wf.forces(np.arange(0.0, 10.0, 1e-3))).max() > 5e9  # the issue's 7.7e9 N
    with pytest.warns(HullModelValidityWarning, match=re.escape("its one frequency is 1.01 rad/s")):
        hull_wave_forces(regular_sea(1.0, 1.01), sampling="half_hull")


def test_validity_error_and_ignore():
    sea = jonswap_sea(2.0, 7.5, seed=1)
    share = sea.energy_share_above()
    with pytest.raises(HullModelValidityError, match=re.escape(f"{100 * share:.1f} %")) as e:
        hull_wave_forces(sea, validity="error")
    assert isinstance(e.value, ValueError) and e.value.share == share > 0.25
    assert "with validity='error' more than 25 % is an error" in str(e.value)
    back = pickle.loads(pickle.dumps(e.value))  # raised in a worker process, re-raised here
    assert type(back) is HullModelValidityError and back.share == share
    assert str(back) == str(e.value)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = hull_wave_forces(sea, validity="ignore")
    with pytest.warns(HullModelValidityWarning):
        loud = hull_wave_forces(sea)
    np.testing.assert_array_equal(quiet.amplitudes, loud.amplitudes)  # numbers unchanged
    np.testing.assert_array_equal(quiet.phases, loud.phases)
    ok = jonswap_sea(2.0, 10.0, seed=1)
    np.testing.assert_array_equal(hull_wave_forces(ok, validity="error").amplitudes,
                                  hull_wave_forces(ok).amplitudes)
    for bad in ("loud", None, True):
        with pytest.raises(ValueError, match="validity must be one of warn, error, ignore"):
            hull_wave_forces(ok, validity=bad)


def test_the_share_limit_is_25_percent_of_m0():
    at = Sea([1.0, 1.0, 1.0, 1.0], [0.5, 0.6, 0.7, 2.0], [0.0] * 4)  # 1/4 above 1 rad/s
    assert at.energy_share_above() == 0.25
    over = Sea([1.0, 1.0, 1.0, 1.1], [0.5, 0.6, 0.7, 2.0], [0.0] * 4)
    assert over.energy_share_above() == pytest.approx(1.21 / 4.21)
    assert over.energy_share_above(3.0) == 0.0 and over.energy_share_above(0.1) == 1.0
    assert Sea([0.0], [2.0], [0.0]).energy_share_above() == 0.0  # no energy, no share
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hull_wave_forces(at)
    with pytest.warns(HullModelValidityWarning, match=re.escape("28.7 %")):
        hull_wave_forces(over)


def test_docs_waves_validity_numbers():
    text = " ".join(VALIDITY_DOC.read_text().split())
    for quote in ("11.6 % for JONSWAP Hs 2 m, Tp 10 s, gamma 3.3",
                  "11.0 % to 11.9 % over 200 seeds", "24.8 %", "23.6 % to 25.6 %", "30.4 %",
                  "more than 25 %", "`validity=\"error\"`", "peaks above 5e9 N",
                  "the report's Tp 8 s run, 24.9 %, is quiet",
                  "(63 m waves at g = 10, about twice the H1-H2 distance)"):
        assert quote in text, quote
    p = CraneParams()
    assert round(2 * np.pi * p.g / 1.0**2) == 63 and round(63 / (2 * p.b)) == 2
