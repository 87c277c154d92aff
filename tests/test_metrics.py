"""Metrics of a run against closed forms."""

import json
import math

import numpy as np
import pytest

from crane_lti.validation.metrics import (
    Metrics,
    attenuation_db,
    compute_metrics,
    growth_ratio,
)

REF = (30.0, 25.0)


def _orbit(t, A=0.3, B=0.2, c=0.0, w=2 * np.pi / 10):
    return REF[0] + c + A * np.cos(w * t), REF[1] + B * np.sin(w * t)


def test_rms_and_peaks_of_an_orbit_closed_form():
    t = np.linspace(0.0, 600.0, 6001)
    xP, yP = _orbit(t, c=0.05)
    m = compute_metrics(t, xP, yP, REF)
    assert m.window == (300.0, 600.0) and m.n_samples == 3001
    # over whole periods: |P - P_ref|^2 = (c + A cos)^2 + B^2 sin^2
    assert m.rms_ref == pytest.approx(math.sqrt(0.05**2 + (0.3**2 + 0.2**2) / 2), rel=1e-9)
    assert m.rms_mean == pytest.approx(math.sqrt((0.3**2 + 0.2**2) / 2), rel=1e-9)
    np.testing.assert_allclose(m.P_mean, (REF[0] + 0.05, REF[1]), atol=1e-12)
    assert m.peak_ref == pytest.approx(0.35, rel=1e-12)
    assert m.peak_mean == pytest.approx(0.3, rel=1e-12)
    assert m.stable and m.growth_ratio == pytest.approx(1.0, rel=1e-9)
    assert m.attenuation_db is None and m.peak_M is None and m.max_h is None


def test_default_window_ignores_the_transient_and_nonuniform_grid_agrees():
    t = np.linspace(0.0, 600.0, 6001)
    xP, yP = _orbit(t)
    xP = xP + np.where(t < 300.0, 5.0, 0.0)  # a large transient in the first half only
    m = compute_metrics(t, xP, yP, REF)
    assert m.rms_ref == pytest.approx(math.sqrt((0.3**2 + 0.2**2) / 2), rel=1e-9)
    # a non-uniform grid (time-weighted means) gives the same within discretization
    tn = np.sort(np.r_[np.linspace(300.0, 600.0, 20001), np.linspace(300.0, 450.0, 7001)])
    tn = np.unique(tn)
    xn, yn = _orbit(tn)
    mn = compute_metrics(tn, xn, yn, REF, window=(300.0, 600.0))
    assert mn.rms_ref == pytest.approx(m.rms_ref, rel=1e-6)
    # an explicit window
    m2 = compute_metrics(t, xP, yP, REF, window=(100.0, 200.0))
    assert m2.rms_ref == pytest.approx(math.sqrt(25 + 0.3**2 / 2 + 0.2**2 / 2), rel=1e-3)


def test_commands_saturation_and_constraints():
    t = np.linspace(0.0, 100.0, 1001)
    xP, yP = _orbit(t)
    M = 3.2e7 + 1e7 * np.sin(t)
    M[10] = 9e8  # first half: outside the window
    F = -1.3e7 + 0 * t
    sat = np.zeros((t.size, 2), dtype=bool)
    sat[600:650, 1] = True
    sat[640:700, 0] = True
    h = np.zeros((t.size, 6))
    h[5, 2] = -3e-9  # first half: max_h is over the whole run
    m = compute_metrics(t, xP, yP, REF, M=M, F=F, saturated=sat, h=h)
    assert m.peak_M == pytest.approx(np.abs(M[500:]).max())
    assert m.peak_F == pytest.approx(1.3e7)
    assert m.saturated_fraction == pytest.approx(100 / 501)
    assert m.max_h == pytest.approx(3e-9)
    d = m.to_dict()
    json.dumps(d)
    assert d["saturated_fraction"] == m.saturated_fraction and d["window"] == [50.0, 100.0]


def test_attenuation():
    assert attenuation_db(1.0, 0.1) == pytest.approx(20.0)
    assert attenuation_db(0.5, 0.5) == 0.0
    assert attenuation_db(1.0, 0.0) == math.inf
    t = np.linspace(0.0, 600.0, 6001)
    open_loop = compute_metrics(t, *_orbit(t, A=1.0, B=0.0), REF)
    closed = compute_metrics(t, *_orbit(t, A=0.01, B=0.0, c=0.0), REF, open_loop=open_loop)
    assert closed.attenuation_db == pytest.approx(40.0, rel=1e-9)
    with pytest.raises(TypeError, match="open_loop"):
        compute_metrics(t, *_orbit(t), REF, open_loop={"rms_mean": 1.0})
    with pytest.raises(ValueError, match="open_loop_rms"):
        attenuation_db(0.0, 1.0)


def test_growth_ratio_closed_form_and_verdict():
    t = np.linspace(0.0, 600.0, 60001)
    for a in (math.log(2.0) / 150.0, -0.01, 0.0005):
        xP = REF[0] + np.exp(a * t)  # |P - P_ref| = e^{a t}

        def ms(t0, t1, a=a):
            return (math.exp(2 * a * t1) - math.exp(2 * a * t0)) / (2 * a * (t1 - t0))

        expected = math.sqrt(ms(450, 600) / ms(300, 450))
        ratio = growth_ratio(t, xP, REF[1] + 0 * t, REF)
        assert ratio == pytest.approx(expected, rel=1e-6)
        m = compute_metrics(t, xP, REF[1] + 0 * t, REF)
        assert m.growth_ratio == pytest.approx(ratio)
        assert m.stable == (expected <= 1.5)
    assert growth_ratio(t, REF[0] + 0 * t, REF[1] + 0 * t, REF) == 1.0


def test_metrics_bad_input():
    t = np.linspace(0.0, 10.0, 101)
    x, y = _orbit(t)
    with pytest.raises(ValueError, match="window"):
        compute_metrics(t, x, y, REF, window=(5.0, 20.0))
    with pytest.raises(ValueError, match="window"):
        compute_metrics(t, x, y, REF, window=5.0)
    with pytest.raises(ValueError, match="xP"):
        compute_metrics(t, x[:-1], y, REF)
    with pytest.raises(ValueError, match="increasing"):
        compute_metrics(t[::-1], x, y, REF)
    with pytest.raises(ValueError, match="saturated"):
        compute_metrics(t, x, y, REF, saturated=np.zeros(101))
    with pytest.raises(ValueError, match="M must"):
        compute_metrics(t, x, y, REF, M=np.zeros(5))
    with pytest.raises(ValueError, match="P_ref"):
        compute_metrics(t, x, y, (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="non-finite"):
        compute_metrics(t, np.where(t > 5, np.nan, x), y, REF)
    assert isinstance(compute_metrics(t, x, y, REF), Metrics)
