"""Tests of crane_lti.analysis.modal and crane_lti.plotting.linear (report section 2.2c-h)."""

from __future__ import annotations

import dataclasses

import control
import matplotlib
import numpy as np
import pytest
import scipy.optimize

from crane_lti import CraneModel
from crane_lti.analysis.frequency import (
    LENGTH_PARAMS,
    MASS_PARAMS,
    STIFFNESS_PARAMS,
    FrequencyResponse,
    asymptotes,
    frequency_sensitivities,
    frf,
)
from crane_lti.analysis.linearization import linearize
from crane_lti.analysis.modal import EigenAnalysis, eigen_analysis, undamped_modes
from crane_lti.errors import ConvergenceError

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from crane_lti.plotting.linear import (  # noqa: E402
    plot_bode,
    plot_eigenvalues,
    plot_equilibria,
    plot_frf,
    plot_mode_shapes,
)

Q_REPORT = [-0.008309, -0.057657, -0.028829]


def _solve(model: CraneModel, guess) -> np.ndarray:
    q, info, ier, msg = scipy.optimize.fsolve(
        model.static_force, guess, xtol=1e-14, full_output=True
    )
    assert np.linalg.norm(model.static_force(q)) < 1e-3, msg
    return q


@pytest.fixture(scope="module")
def model() -> CraneModel:
    return CraneModel(lock_s=20.0)


@pytest.fixture(scope="module")
def q1(model) -> np.ndarray:
    return _solve(model, Q_REPORT)


@pytest.fixture(scope="module")
def lin(model, q1):
    return linearize(model, q1)


@pytest.fixture(scope="module")
def modes(lin):
    return undamped_modes(lin)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# ------------------------------------------------------------------- eigenvalues
def test_eigenvalues_match_report(lin):
    ea = eigen_analysis(lin)
    lam = ea.eigenvalues
    # sorted by increasing wn, +imag first (the report lists them in reverse order)
    expected = [
        -0.0393 + 0.0971j, -0.0393 - 0.0971j,
        -0.5301 + 0.9995j, -0.5301 - 0.9995j,
        -0.7336 + 1.2465j, -0.7336 - 1.2465j,
    ]
    np.testing.assert_array_equal(np.round(lam.real, 4), np.real(expected))
    np.testing.assert_array_equal(np.round(lam.imag, 4), np.imag(expected))
    # ERRATA 6: the report prints 0.0972; to five decimals it is 0.09715
    assert abs(lam[0].imag - 0.09715) < 5e-6
    assert round(lam[0].imag, 4) == 0.0971 != 0.0972
    assert ea.stable and ea.stability == "asymptotically stable"
    np.testing.assert_allclose(
        np.sort_complex(lam), np.sort_complex(control.poles(lin.ss("M", "y1"))), rtol=1e-12
    )


def test_damping_ratios_consistent_with_eigenvalues(lin):
    lam, wn, zeta = eigen_analysis(lin)
    np.testing.assert_allclose(wn, np.abs(lam), rtol=1e-14)
    np.testing.assert_allclose(zeta * wn, -lam.real, rtol=1e-12)
    np.testing.assert_allclose(wn * np.sqrt(1 - zeta**2), np.abs(lam.imag), rtol=1e-10)
    assert np.all(np.diff(wn) >= 0)
    assert np.all(lam[0::2].imag > 0)
    np.testing.assert_allclose(lam[0::2], np.conj(lam[1::2]), rtol=1e-14)
    np.testing.assert_allclose(np.round(zeta[0::2], 4), [0.3750, 0.4685, 0.5072])


def test_damped_mode_shapes_are_eigenvectors(lin):
    ea = eigen_analysis(lin)
    A = lin.A
    for k, lam in enumerate(ea.eigenvalues):
        phi = ea.shapes[:, k]
        v = np.concatenate([phi, lam * phi])
        np.testing.assert_allclose(A @ v, lam * v, atol=1e-10 * np.abs(lam))
        assert np.max(np.abs(phi)) == pytest.approx(1.0, abs=1e-15)
        assert phi[np.argmax(np.abs(phi))] == 1.0
    assert ea.dominant == ("rod+load", "rod+load", "boat", "boat", "boat", "boat")


def test_stability_verdicts(model, lin):
    # the report's second equilibrium (0, 0, pi/2) is an equilibrium but unstable
    ea2 = eigen_analysis(linearize(model, [0.0, 0.0, np.pi / 2]))
    assert not ea2.stable and ea2.stability == "unstable"
    assert np.any(ea2.eigenvalues.real > 0)
    # no damping: all eigenvalues on the imaginary axis
    undamped = dataclasses.replace(lin, D=np.zeros_like(lin.D))
    ea0 = eigen_analysis(undamped)
    assert not ea0.stable and ea0.stability.startswith("marginal")
    np.testing.assert_allclose(ea0.wn[0::2], undamped_modes(lin).omega, rtol=1e-10)


def test_eigen_result_is_quiet_data(lin, capsys):
    ea = eigen_analysis(lin)
    text = repr(ea)
    assert capsys.readouterr().out == ""
    assert "-0.7336 + 1.2465i" in text and "asymptotically stable" in text
    assert "wn [rad/s]" in ea.table() and "zeta" in ea.table()
    assert isinstance(ea, EigenAnalysis)
    np.testing.assert_allclose(ea.frequency_hz, ea.wn / (2 * np.pi))


# ---------------------------------------------------------------- undamped modes
def test_undamped_frequencies_match_report(modes):
    np.testing.assert_array_equal(np.round(modes.omega, 4), [0.1047, 1.1324, 1.4464])
    np.testing.assert_array_equal(np.round(modes.frequency_hz, 4), [0.0167, 0.1802, 0.2302])
    assert modes.dominant == ("rod+load", "boat", "boat")


def test_mode_shapes_match_report_up_to_sign(modes):
    report = np.array(
        [[0.013, 0.002, 1.000], [-0.768, -1.000, 0.025], [1.000, -0.002, -0.019]]
    ).T
    for k in range(3):
        ours = np.round(modes.shapes[:, k], 3)
        assert np.array_equal(ours, report[:, k]) or np.array_equal(ours, -report[:, k])
    # our sign convention: the largest-magnitude entry is +1
    idx = np.argmax(np.abs(modes.shapes), axis=0)
    np.testing.assert_array_equal(modes.shapes[idx, range(3)], 1.0)


def test_undamped_modes_solve_generalized_problem(lin, modes):
    Phi = modes.mass_normalized
    np.testing.assert_allclose(Phi.T @ lin.M @ Phi, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(
        lin.K @ Phi, lin.M @ Phi * modes.omega_squared, rtol=0, atol=1e-6 * np.abs(lin.K).max()
    )
    np.testing.assert_allclose(Phi / Phi[np.argmax(np.abs(Phi), axis=0), range(3)],
                               modes.shapes, rtol=1e-12)
    omega, shapes = modes
    assert omega is modes.omega and shapes is modes.shapes
    assert "[0.013; 0.002; 1.000]" in repr(modes)


def test_unstable_equilibrium_has_nan_frequency(model):
    m2 = undamped_modes(linearize(model, [0.0, 0.0, np.pi / 2]))
    assert m2.omega_squared[0] < 0 and np.isnan(m2.omega[0])
    assert np.all(np.isfinite(m2.omega[1:]))


def test_asymmetric_stiffness_rejected(lin):
    K = lin.K.copy()
    K[0, 1] *= 1.5
    with pytest.raises(ValueError, match="not symmetric"):
        undamped_modes(dataclasses.replace(lin, K=K))


# --------------------------------------------------------------------------- FRF
W = np.logspace(-2, 1, 400)


def test_frf_matches_python_control_mimo(lin):
    inputs, outputs = ["M", "Fw1", "Fw2"], ["y1", "yP", "th2_dot", "xP"]
    r = frf(lin, inputs, outputs, W)
    assert r.H.shape == (4, 3, W.size)
    ref = control.frequency_response(lin.ss(inputs, outputs), W, squeeze=False).complex
    scale = np.abs(ref).max(axis=-1, keepdims=True)
    np.testing.assert_allclose(r.H / scale, ref / scale, atol=1e-11)
    assert r.outputs == tuple(outputs) and r.inputs == tuple(inputs)


def test_undamped_frf_matches_python_control(lin):
    lin0 = dataclasses.replace(lin, D=np.zeros_like(lin.D))
    r = frf(lin, "M", ["y1", "th1"], W, damped=False)
    ref = control.frequency_response(lin0.ss("M", ["y1", "th1"]), W, squeeze=False).complex
    scale = np.abs(ref).max(axis=-1, keepdims=True)
    np.testing.assert_allclose(r.H / scale, ref / scale, atol=1e-10)
    # eq. (2.29): H = (K - w^2 M)^-1 S, real
    H29 = np.linalg.solve(lin.K - W[5] ** 2 * lin.M, lin.S[:, 2])
    np.testing.assert_allclose(r.H[:, 0, 5], H29[:2], rtol=1e-10)
    assert np.abs(r.H.imag).max() < 1e-12 * np.abs(r.H).max()


def test_undamped_frf_peaks_at_undamped_frequencies(lin, modes):
    w = np.logspace(-2, 1, 20001)
    ru = frf(lin, "M", "y1", w, damped=False)
    peaks = ru.peaks()
    assert peaks.size == 3
    np.testing.assert_allclose(peaks, modes.omega, rtol=1e-3)
    # damping bounds the peaks: the damped response is far below the undamped one there
    rd = frf(lin, "M", "y1", peaks)
    assert np.all(np.abs(rd.H) < 0.2 * np.abs(ru.H[..., np.searchsorted(w, peaks)]))


def test_frf_result_accessors(lin):
    r = frf(lin, w=W)
    assert (r.inputs, r.outputs, r.H.shape) == (("M",), ("y1",), (1, 1, W.size))
    mag, phase, w = r
    np.testing.assert_allclose(mag, np.abs(r.H))
    np.testing.assert_allclose(r.magnitude_db, 20 * np.log10(mag))
    np.testing.assert_allclose(np.exp(1j * phase) * mag, r.H, atol=1e-25)
    np.testing.assert_array_equal(r.response(), r.H[0, 0])
    assert "damped" in repr(r) and "400 frequencies" in repr(r)
    assert frf(lin, w=None).w.size == 2000
    rm = frf(lin, None, None, W)
    assert rm.inputs == ("Fw1", "Fw2", "M", "F") and rm.outputs == ("y1", "th1", "th2")
    with pytest.raises(ValueError, match="several outputs"):
        rm.response(input="M")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"inputs": "Torque"}, "unknown input"),
        ({"outputs": ["y1", "zP"]}, "unknown output"),
        ({"w": [0.0, 1.0]}, "> 0"),
        ({"w": [-1.0, 1.0]}, "> 0"),
        ({"w": [np.nan, 1.0]}, "NaN"),
        ({"w": np.ones((2, 3))}, "1-D"),
        ({"w": []}, "1-D"),
        ({"inputs": []}, "at least one"),
    ],
)
def test_frf_rejects_bad_arguments(lin, kwargs, match):
    with pytest.raises(ValueError, match=match):
        frf(lin, **kwargs)


def test_frf_rejects_non_linear_model_and_unknown_keywords(lin):
    with pytest.raises(TypeError, match="LinearModel"):
        frf(np.eye(3))
    with pytest.raises(TypeError):
        frf(lin, omega=W)
    with pytest.raises(TypeError, match="real numbers"):
        frf(lin, w=["a", "b"])


# -------------------------------------------------------------------- asymptotes
def test_asymptotes_exact_values(lin):
    a = asymptotes(lin, ["M", "Fw1"], ["y1", "yP"])
    Minv_S = np.linalg.solve(lin.M, lin.S)
    C = lin.output_matrix(["y1", "yP"])[:, :3]
    np.testing.assert_allclose(a.static_gain, C @ np.linalg.solve(lin.K, lin.S[:, [2, 0]]))
    np.testing.assert_allclose(a.high_coeff, C @ Minv_S[:, [2, 0]], rtol=1e-12)
    np.testing.assert_array_equal(a.low_slope, 0.0)
    np.testing.assert_array_equal(a.high_slope, -40.0)
    # the asymptotes are the limits of the FRF itself
    lo = frf(lin, ["M", "Fw1"], ["y1", "yP"], [1e-9]).H[..., 0]
    np.testing.assert_allclose(lo, a.static_gain, rtol=1e-6)
    hi = frf(lin, ["M", "Fw1"], ["y1", "yP"], [1e5]).H[..., 0]
    np.testing.assert_allclose(hi * -(1e5**2), a.high_coeff, rtol=1e-4)
    np.testing.assert_allclose(a.high([1e5])[..., 0], hi, rtol=1e-4)
    np.testing.assert_allclose(a.low([1e-9])[..., 0], lo, rtol=1e-6)
    assert "-40" in repr(a)


def test_fitted_slopes_approach_asymptotes(lin):
    errors = []
    for lo, hi in [(-3, 2), (-4, 3)]:
        for damped in (True, False):
            r = frf(lin, "M", "y1", np.logspace(lo, hi, 1500), damped=damped)
            low, high = r.fitted_slopes()
            errors.append((abs(low[0, 0]), abs(high[0, 0] + 40)))
    e = np.array(errors)
    assert np.all(e[:2] < 0.2) and np.all(e[2:] < 2e-3)
    assert np.all(e[2:] < e[:2] / 50)


def test_fitted_slope_on_report_grid_is_not_flat(lin):
    # a lightly damped zero pair near 0.0199 rad/s (just above the report's 0.01) makes
    # the low end of [0.01, 10] fall at about -29 dB/decade: the 0 dB/decade asymptote
    # of 2.2g is reached only below ~1e-3 rad/s
    low, high = frf(lin, "M", "y1", np.logspace(-2, 1, 2000)).fitted_slopes()
    assert -35 < low[0, 0] < -20
    zeros = control.zeros(lin.ss("M", "y1"))
    assert np.min(np.abs(np.abs(zeros) - 0.0199)) < 1e-4


def test_relative_degree_steeper_when_leading_term_vanishes(lin):
    # a chain y1 - th1 - th2 with diagonal M, D and the input on th2 only: the first
    # nonzero Markov parameter of th2 -> y1 is C A^5 B, so -120 dB/decade
    M = np.diag([2.0, 3.0, 4.0])
    K = np.array([[5.0, -1.0, 0.0], [-1.0, 6.0, -2.0], [0.0, -2.0, 7.0]])
    D = np.diag([0.3, 0.2, 0.1])
    S = np.zeros((3, 4))
    S[2, 2] = 1.0
    chain = dataclasses.replace(lin, M=M, K=K, D=D, S=S)
    a = asymptotes(chain, "M", ["y1", "th2", "y1_dot"])
    np.testing.assert_array_equal(a.high_order[:, 0], [6, 2, 5])
    np.testing.assert_array_equal(a.high_slope[:, 0], [-120.0, -40.0, -100.0])
    np.testing.assert_array_equal(a.low_slope[:, 0], [0.0, 0.0, 20.0])
    np.testing.assert_allclose(a.high_coeff[0, 0], (-1.0) * (-2.0) / (2 * 3 * 4))
    r = frf(chain, "M", ["y1", "th2", "y1_dot"], np.logspace(-4, 3, 1400))
    low, high = r.fitted_slopes()
    np.testing.assert_allclose(high[:, 0], [-120, -40, -100], atol=0.05)
    np.testing.assert_allclose(low[:, 0], [0, 0, 20], atol=0.05)
    # H ~ coeff / s^6 at high frequency
    w = np.array([1e5])
    np.testing.assert_allclose(frf(chain, "M", "y1", w).H[0, 0], a.high(w)[0, 0], rtol=1e-5)


def test_identically_zero_channel(lin):
    # s is locked: the telescope force F does nothing in the Problem 2 model
    a = asymptotes(lin, "F", "y1")
    assert a.high_order[0, 0] == -1 and np.isnan(a.high_slope[0, 0])
    assert a.low_order[0, 0] == -1 and np.isnan(a.low_slope[0, 0])


def test_asymptotes_reject_bad_names(lin):
    with pytest.raises(ValueError, match="unknown output"):
        asymptotes(lin, "M", "y9")


# ------------------------------------------------------------------- sensitivity
def _frequencies(model: CraneModel, q_guess) -> np.ndarray:
    q = _solve(model, q_guess)
    return undamped_modes(linearize(model, q)).omega


@pytest.fixture(scope="module")
def sens(model, q1):
    return frequency_sensitivities(model, q1)


@pytest.mark.parametrize("name", ["kw", "k1", "m1", "m2", "J1", "J2", "b", "l1", "g", "lock_s"])
def test_sensitivity_matches_finite_differences(model, q1, sens, name):
    # small step: mode 1 is strongly curved in the parameters (625 k1 = 725e6 exactly
    # puts the arm equilibrium th2 = th1 / 2 near a fold), h = 1e-4 p is already off
    p = model.lock_s if name == "lock_s" else getattr(model.params, name)
    h = 1e-5 * p

    def at(v):
        m = CraneModel(model.params, lock_s=v) if name == "lock_s" else model.replace(
            **{name: v}
        )
        return _frequencies(m, q1)

    fd = (at(p + h) - at(p - h)) / (2 * h)
    omega = sens.omega
    np.testing.assert_allclose(
        sens.absolute[sens.params.index(name)] * p / omega, fd * p / omega, atol=2e-6
    )


def test_sensitivity_scaling_identities(sens):
    S = {p: sens.normalized[i] for i, p in enumerate(sens.params)}
    mass = sum(S[p] for p in MASS_PARAMS)
    inertia = sum(S[p] for p in ("J1", "J2", "J3"))
    stiff = sum(S[p] for p in STIFFNESS_PARAMS)
    length = sum(S[p] for p in LENGTH_PARAMS) + S["lock_s"]
    # time unit: k and g scale as 1/T^2 -> omega as 1/T
    np.testing.assert_allclose(stiff + S["g"], 0.5, atol=1e-7)
    # mass unit: masses, inertias and stiffnesses (kg/s^2) together -> omega unchanged
    np.testing.assert_allclose(mass + stiff, 0.0, atol=1e-7)
    # length unit: lengths, J (kg m^2) twice, g (m/s^2) -> omega unchanged
    np.testing.assert_allclose(length + 2 * inertia + S["g"], 0.0, atol=1e-7)
    # masses and inertias by c with g by 1/c: omega / sqrt(c) exactly ...
    np.testing.assert_allclose(mass - S["g"], -0.5, atol=1e-7)
    # ... but masses alone do not give -1/2: gravity stiffness scales with the masses,
    # and for the arm mode the (re-solved) equilibrium shift even reverses the sign
    np.testing.assert_allclose(mass + 0.5, S["g"], atol=1e-7)
    assert mass[0] > 0 and abs(mass[1] + 0.5) > 0.5 and abs(mass[2] + 0.5) < 0.01


def test_sensitivity_fixed_equilibrium_and_dampers(model, q1):
    fixed = frequency_sensitivities(model, q1, ("kw", "k1", "k2", "g", "dw", "dt", "d"),
                                    resolve=False, relative=False)
    assert not fixed.resolved and not fixed.relative
    np.testing.assert_allclose(fixed.normalized[:4].sum(axis=0), 0.5, atol=1e-7)
    np.testing.assert_array_equal(fixed.absolute[4:], 0.0)  # dampers, locked telescope
    np.testing.assert_array_equal(fixed["dw"], 0.0)
    assert "d omega/dp" in fixed.table() and "fixed" in repr(fixed)


def test_sensitivity_free_telescope_identities():
    free = CraneModel()
    q = _solve(free, [*Q_REPORT, 20.0])
    s = frequency_sensitivities(free, q, MASS_PARAMS + STIFFNESS_PARAMS + ("g",))
    assert s.omega.size == 4
    S = dict(zip(s.params, s.normalized, strict=True))
    np.testing.assert_allclose(sum(S[p] for p in STIFFNESS_PARAMS) + S["g"], 0.5, atol=1e-6)
    assert np.all(np.abs(S["k2"]) > 0)  # the telescope spring matters once s is free


@dataclasses.dataclass
class _Eq:
    q: np.ndarray
    u: np.ndarray


def test_sensitivity_accepts_equilibrium_like_objects(model, q1, sens):
    s = frequency_sensitivities(model, _Eq(q1, np.zeros(4)), ("kw",))
    np.testing.assert_allclose(s["kw"], sens["kw"], rtol=1e-10)


def test_sensitivity_rejects_bad_arguments(model, q1):
    with pytest.raises(ValueError, match="unknown parameter"):
        frequency_sensitivities(model, q1, ("kw", "mass"))
    with pytest.raises(ValueError, match="shape"):
        frequency_sensitivities(model, [0.0, 0.0], ("kw",))
    with pytest.raises(ValueError, match="non-finite"):
        frequency_sensitivities(model, [np.nan, 0.0, 0.0], ("kw",))
    with pytest.raises(ValueError, match="rel_step"):
        frequency_sensitivities(model, q1, ("kw",), rel_step=0.5)
    with pytest.raises(ValueError, match="not statically stable"):
        frequency_sensitivities(model, [0.0, 0.0, np.pi / 2], ("kw",))
    with pytest.raises(ValueError, match="unknown parameter"):
        frequency_sensitivities(CraneModel(), [*q1, 20.0], ("lock_s",))
    with pytest.raises(TypeError, match="CraneModel"):
        frequency_sensitivities("crane", q1)
    # 1e12 N m exceeds every restoring moment: no equilibrium to re-solve
    with pytest.raises(ConvergenceError, match="no equilibrium found"):
        frequency_sensitivities(model, _Eq(q1, np.array([0.0, 0.0, 1e12, 0.0])), ("kw",))


# ------------------------------------------------------------------------- plots
def test_plot_equilibria(model, q1):
    fig = plot_equilibria(model, [q1, [0.0, 0.0, np.pi / 2]])
    assert isinstance(fig, matplotlib.figure.Figure)
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.get_aspect() == 1.0
        # mast, arm, rod, cable, load, CMs, sea level
        assert len(ax.lines) == 7
        assert "th2" in ax.get_title()
    assert "-1.65 deg" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="titles"):
        plot_equilibria(model, [q1], titles=["a", "b"])


def test_plot_mode_shapes(modes):
    fig = plot_mode_shapes(modes)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert len(ax.patches) == 3
        assert [t.get_text() for t in ax.get_xticklabels()] == ["y1 [m]", "th1 [rad]", "th2 [rad]"]
    assert "rod+load" in fig.axes[0].get_title()


def test_plot_bode_and_frf(lin, modes):
    rd = frf(lin, "M", "y1", W)
    ru = frf(lin, "M", "y1", W, damped=False)
    fig = plot_bode(rd, ru, resonances=modes.omega)
    assert len(fig.axes) == 2
    assert all(len(ax.lines) == 2 + 3 for ax in fig.axes)
    fig = frf(lin, ["M", "Fw1"], ["y1", "yP"], W).plot()
    assert len(fig.axes) == 8
    fig = plot_frf(rd, ru, resonances=modes.omega, asymptotes=asymptotes(lin))
    (ax,) = fig.axes
    assert len(ax.lines) == 2 + 2 + 3
    assert ax.get_xscale() == ax.get_yscale() == "log"
    with pytest.raises(ValueError, match="same outputs"):
        plot_bode(rd, frf(lin, "Fw1", "y1", W))
    fig = plot_eigenvalues(eigen_analysis(lin), labels=["eq 1"])
    assert len(fig.axes) == 1 and len(fig.axes[0].lines[0].get_xdata()) == 6


def test_frequency_response_type(lin):
    assert isinstance(frf(lin, w=W), FrequencyResponse)


def _public_callables():
    import inspect

    import crane_lti.analysis.modal as modal
    import crane_lti.plotting.linear as plotting

    for mod in (modal, plotting):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if inspect.isfunction(meth) and not meth_name.startswith("_"):
                        yield f"{mod.__name__}.{name}.{meth_name}", meth


@pytest.mark.parametrize(("qualname", "func"), list(_public_callables()))
def test_every_argument_is_documented(qualname, func):
    import inspect

    doc = inspect.getdoc(func) or ""
    params = [p for p in inspect.signature(func).parameters.values() if p.name != "self"]
    if params:
        assert "Parameters\n----------" in doc, qualname
    for p in params:
        token = ("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD
                 else "") + p.name
        assert any(
            line.split(" : ")[0].strip().split(", ").count(token) for line in doc.splitlines()
        ), f"{qualname}: argument {token!r} not documented"


def test_mode_labels_compare_kinetic_energy_of_bodies():
    """Body mass matrices sum to M(q); shares sum to 1 and label each mode by a body."""
    from crane_lti.analysis.modal import MODE_BODIES, body_mass_matrices

    for lock in (20.0, None):
        model = CraneModel(lock_s=lock)
        eq = cl_nearest_stable(model)
        mb = body_mass_matrices(model, eq.q)
        np.testing.assert_allclose(mb.sum(axis=0), model.mass_matrix(eq.q), rtol=1e-12,
                                   atol=1e-12 * np.abs(model.mass_matrix(eq.q)).max())
        modes = undamped_modes(linearize(model, eq))
        np.testing.assert_allclose(modes.energy_shares.sum(axis=0), 1.0, atol=1e-12)
        assert set(modes.dominant) <= set(MODE_BODIES)
        # the arm-swing mode (lowest) is carried by the rod with its load, not by "s"
        assert modes.dominant[0] == "rod+load"


def cl_nearest_stable(model):
    from crane_lti import find_equilibria, nearest

    return nearest(find_equilibria(model), {"th2": -0.03}, stable_only=True)
