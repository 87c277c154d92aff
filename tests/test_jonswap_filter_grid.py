"""The JONSWAP force filter and the compensator designed on it over the range of seas.

Seas Hs 1-4 m, Tp 9-13 s, gamma 1-7 (``CraneParams()``, order 4 as in
``jonswap_design``). The filter fit is checked on a fine grid (cheap: a least-squares
fit each); the whole design (``compensator`` recipe) on a coarser one plus the seas
of a Monte Carlo that once failed. Those designs failed because the realization from
``control.ss(tf)`` carried round-off entries (~1e-17) into the output row. The
compensator scales a filter state by the signal's size over its output entry, so its
scaled Kalman Riccati equation became singular. The tests assert properties, not
numbers.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.linalg

from crane_lti.cases.compensation_cases import headline_scenario, jonswap_design
from crane_lti.controllers.disturbance import fit_spectrum, jonswap_force_filter
from crane_lti.models.waves import jonswap_spectrum
from crane_lti.params import CraneParams
from crane_lti.validation.recipes import build_controller
from crane_lti.validation.runner import design_context, design_linearization

#: The Monte Carlo sea that ended in a NaN in solve_discrete_are, and its neighbours.
EDGE = [(1.1762, 10.4329, g) for g in (5.3803, 5.3804, 5.381)]
#: Seas whose designs failed the same way before the fix (a scan of the grid).
FAILED_BEFORE = [(1.0, 10.0, 3.5), (1.0, 10.5, 1.5), (1.0, 11.0, 2.5)]
FINE = list(itertools.product(np.linspace(1.0, 4.0, 7), np.linspace(9.0, 13.0, 9),
                              np.linspace(1.0, 7.0, 13))) + EDGE + FAILED_BEFORE
COARSE = list(itertools.product((1.0, 4.0), (9.0, 11.0, 13.0), (1.0, 3.0, 5.0, 7.0)))
#: Full designs: the coarse grid without delay, its extreme gammas and the seas that
#: failed with a one-sample delay too (each design takes ~0.3 s).
DESIGNS = ([(0, s) for s in COARSE + EDGE + FAILED_BEFORE]
           + [(1, s) for s in COARSE + EDGE + FAILED_BEFORE if s[2] in (1.0, 7.0)
              or s in EDGE + FAILED_BEFORE])

# Tolerances of the order-4 fit. The worst point of FINE has a log RMS of 0.33, a
# linear relative L2 of 0.26, variance within 3.2% and the peak within 3.6%.
# The two resonators cannot follow the gamma peak or the w^-5 tail exactly. The
# variance is what the Kalman filter and the H2 prediction use.
LOG_RMS = 0.4  # natural log: RMS factor e^0.4 ~ 1.5 over the points above the floor
LINEAR_L2 = 0.35  # ||S_fit - S|| / ||S|| on the 400 fitted frequencies
VARIANCE = 0.05  # relative error of the force variance int S dw over the band
PEAK = 0.05  # relative error of the peak frequency


def _sea_id(sea) -> str:
    """A test id of a sea ``(Hs, Tp, gamma)``."""
    return "Hs{:.5g}-Tp{:.6g}-g{:.5g}".format(*sea)


def _force(params: CraneParams, Hs: float, Tp: float, gamma: float):
    """The frequencies and force spectrum ``jonswap_force_filter`` fits."""
    wp = 2.0 * math.pi / Tp
    omega = np.linspace(0.2 * wp, 5.0 * wp, 400)
    return omega, (params.kw**2 + (params.dw * omega) ** 2) * jonswap_spectrum(
        omega, Hs, Tp, gamma)


def _response(exo, omega: np.ndarray) -> np.ndarray:
    """``|H (jw - S)^-1 G|^2 / pi`` of a one-signal exosystem."""
    return np.array([abs((exo.H @ np.linalg.solve(1j * w * np.eye(exo.n) - exo.S,
                                                  exo.G)).item()) ** 2
                     for w in omega]) / np.pi


def _check_realization(exo) -> None:
    """Stable, finite, an exact one-entry output row, equal stationary state variances."""
    assert np.all(np.isfinite(exo.S)) and np.all(np.isfinite(exo.G))
    assert np.linalg.eigvals(exo.S).real.max() < 0
    assert np.count_nonzero(exo.H) == 1 and np.max(np.abs(exo.H)) == pytest.approx(1.0)
    X = scipy.linalg.solve_continuous_lyapunov(exo.S, -exo.G @ exo.G.T)
    np.testing.assert_allclose(np.diag(X), (exo.H @ X @ exo.H.T).item(), rtol=1e-8)


@pytest.mark.parametrize("sea", FINE, ids=_sea_id)
def test_fit_is_stable_well_scaled_and_matches_the_force_spectrum(sea):
    p = CraneParams()
    omega, S = _force(p, *sea)
    fit = fit_spectrum(omega, S, 4)
    Sf = fit.spectrum(omega)
    assert np.all(np.isfinite(fit.den)) and np.all(np.roots(fit.den).real < 0)
    assert fit.log_rms_error < LOG_RMS
    assert np.linalg.norm(Sf - S) / np.linalg.norm(S) < LINEAR_L2
    assert np.trapezoid(Sf, omega) == pytest.approx(np.trapezoid(S, omega), rel=VARIANCE)
    assert omega[np.argmax(Sf)] == pytest.approx(omega[np.argmax(S)], rel=PEAK)
    exo = jonswap_force_filter(p, *sea, order=4, names=("Fw1",))
    _check_realization(exo)
    np.testing.assert_allclose(_response(exo, omega[::20]), Sf[::20], rtol=1e-9)


@pytest.fixture(scope="module")
def contexts():
    """The design contexts of the JONSWAP headline scenario, by computation delay."""
    out = {}
    for delay in (0, 1):
        sc = headline_scenario(params=CraneParams(), duration=60.0, waves="jonswap",
                               parameters=jonswap_design(), delay=delay)
        out[delay] = design_context(sc, design_linearization(sc))
    return out


@pytest.mark.parametrize(("delay", "sea"), DESIGNS,
                         ids=[f"delay{d}-{_sea_id(s)}" for d, s in DESIGNS])
def test_the_compensator_designs_over_the_range_of_seas(contexts, delay, sea):
    p = jonswap_design()
    p.update(Hs=float(sea[0]), Tp=float(sea[1]), gamma=float(sea[2]))
    assert build_controller("compensator", contexts[delay], p) is not None
