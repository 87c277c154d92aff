"""robustness_report: margins and delay sweeps checked on a small loop, then the crane."""

import json
import math
import re

import control
import numpy as np
import pytest

from crane_lti.controllers.compensator import compensation_weights, design_compensator
from crane_lti.controllers.disturbance import bias, combine, harmonics
from crane_lti.controllers.exact import exact_output_controller
from crane_lti.controllers.loops import feedback_loop
from crane_lti.controllers.protocol import LinearController
from crane_lti.controllers.robust import trimmed_linearization
from crane_lti.controllers.robustness import (
    RobustnessReport,
    extra_delay_samples,
    linear_form,
    loop_with_extra_delay,
    robustness_report,
    spectral_radius,
)
from crane_lti.uncertainty import Uncertainty

TS = 0.1
# the small plant: a double pole at z = 1 and a = 0.5, P = TS (1 - a) / ((z - 1)(z - a))
A_POLE = 0.5


def small_plant(outputs=("y",)) -> control.StateSpace:
    """2 states (x1 = y, x2), inputs w (disturbance) and u, outputs y (and x2)."""
    A = [[1.0, TS], [0.0, A_POLE]]
    B = [[0.0, 0.0], [0.0, 1.0 - A_POLE]]
    C = np.eye(2)[: len(outputs)]
    return control.ss(A, B, C, np.zeros((len(outputs), 2)), TS, states=["x1", "x2"],
                      inputs=["w", "u"], outputs=list(outputs), name="small")


def static_gain(k: float, measured=("y",)) -> LinearController:
    k = np.atleast_1d(k)
    return LinearController(A=np.zeros((0, 0)), By=np.zeros((0, len(k))),
                            C=np.zeros((1, 0)), Dy=-k.reshape(1, -1), Ts=TS,
                            measured=measured, commands=("u",), y_op=np.zeros(len(k)),
                            u_op=[0.0])


def lead(k: float, b: float, c: float) -> LinearController:
    """u = -k (z - b) / (z - c) y: one state."""
    return LinearController(A=[[c]], By=[[1.0]], C=[[-k * (c - b)]], Dy=[[-k]], Ts=TS,
                            measured=("y",), commands=("u",), y_op=[0.0], u_op=[0.0])


def as_ss(ctrl: LinearController) -> control.StateSpace:
    nx = ctrl.A.shape[0]
    return control.ss(ctrl.A if nx else np.zeros((0, 0)), ctrl.By, ctrl.C, ctrl.Dy, TS,
                      inputs=list(ctrl.measured), outputs=list(ctrl.commands),
                      states=[f"k{i}" for i in range(nx)] or None, name="K")


def reference_loop(ctrl: LinearController) -> control.StateSpace:
    """L = -K P built independently of FeedbackLoop (python-control's interconnection)."""
    P = control.ss(small_plant().A, small_plant().B[:, [1]], small_plant().C,
                   [[0.0]], TS)
    K = control.ss(ctrl.A if ctrl.A.size else np.zeros((0, 0)), ctrl.By, ctrl.C, ctrl.Dy,
                   TS)
    return -(K * P)


CONTROLLERS = {"static": static_gain(2.0), "lead": lead(3.0, 0.7, 0.3)}


@pytest.mark.parametrize("kind", CONTROLLERS)
@pytest.mark.parametrize("as_statespace", [False, True])
def test_small_loop_disk_margins_agree_with_python_control(kind, as_statespace):
    ctrl = CONTROLLERS[kind]
    loop = feedback_loop(small_plant(), as_ss(ctrl) if as_statespace else ctrl)
    w = loop.default_frequencies(800)
    ref = float(control.disk_margins(reference_loop(ctrl), w, skew=0.0)[0])
    m = loop.margins(w)
    out = float(control.disk_margins(loop.loop_at_a_time_output("y"), w, skew=0.0)[0])
    # the same transfer function on the same grid, in three realizations: only the
    # rounding of the frequency responses differs (a 2-3 state loop: ~1e-14)
    assert 0.05 < ref < 2.0
    assert m.disk_margin == pytest.approx(ref, rel=1e-9)
    assert m.loop_disk_margin[0] == pytest.approx(ref, rel=1e-9)
    # SISO: the output-side loop -P K is the input-side -K P
    assert out == pytest.approx(m.loop_disk_margin[0], rel=1e-9)


def test_output_loop_at_a_time_closes_the_other_sensor():
    """Broken at y with x2 closed: l = G11 - G12 G21 / (1 + G22), G = -P K."""
    plant, ctrl = small_plant(("y", "x2")), static_gain([2.0, 0.5], ("y", "x2"))
    loop = feedback_loop(plant, ctrl)
    z = np.exp(1j * np.array([0.1, 1.0, 10.0]) * TS)
    A, B, C = plant.A, plant.B[:, [1]], plant.C
    for zk in z:
        P = C @ np.linalg.solve(zk * np.eye(2) - A, B)
        G = -P @ ctrl.Dy
        want = G[0, 0] - G[0, 1] * G[1, 0] / (1.0 + G[1, 1])
        Lo = loop.loop_at_a_time_output("y")
        got = complex(control.evalfr(Lo, zk))
        assert got == pytest.approx(want, rel=1e-10)  # rounding of a 2-state solve
    assert np.isclose(spectral_radius(loop), np.abs(np.linalg.eigvals(
        np.asarray(loop.closed_loop().A))).max(), rtol=0, atol=0)


def test_delay_margin_in_samples_agrees_with_a_direct_sweep():
    loop = feedback_loop(small_plant(), static_gain(3.3))
    dm = float(loop.margins().delay_margin_samples[0])  # 2.74 samples
    n = math.floor(dm)
    # away from an integer, so that the grid's interpolation of the crossover (4000
    # points: dm to about 1e-6) cannot move it across one
    assert 0.15 < dm - n < 0.85 and 1 <= n < 4
    assert spectral_radius(loop_with_extra_delay(loop, n)) < 1.0
    assert spectral_radius(loop_with_extra_delay(loop, n + 1)) > 1.0
    assert extra_delay_samples(loop, 5) == n
    assert extra_delay_samples(loop, n - 1) == n - 1  # a lower bound when capped


def test_extra_delay_is_feedback_loops_delay_for_a_memoryless_controller():
    plant, ctrl = small_plant(), lead(3.0, 0.7, 0.3)
    one = feedback_loop(plant, ctrl, delay=1)
    appended = loop_with_extra_delay(feedback_loop(plant, ctrl, delay=0), 1)
    eig = [np.sort_complex(np.linalg.eigvals(np.asarray(lp.closed_loop(balanced=False).A)))
           for lp in (one, appended)]
    np.testing.assert_allclose(eig[0], eig[1], atol=1e-12)  # same loop, other state order
    three = feedback_loop(plant, ctrl, delay=3)
    # three samples on the controller's side, or one there and two on the plant's: the
    # same characteristic polynomial, other realizations (eigenvalues to rounding)
    assert three.delay == 3
    assert spectral_radius(three) == pytest.approx(
        spectral_radius(loop_with_extra_delay(one, 2)), rel=1e-12)


# ------------------------------------------------------------------ the crane
def exosystem():
    return combine(bias(("Fw1", "Fw2"), drift=1e5),
                   harmonics(("Fw1", "Fw2"), (0.2, 0.4), drift=1e5),
                   bias(("M", "F"), drift=(1e5, 1e4)),
                   harmonics(("M", "F"), (0.4,), drift=(1e5, 1e4)))


SMALL = Uncertainty(k1=(-0.1, 0.1), mL=(-0.2, 0.2))


@pytest.fixture(scope="module")
def lin():
    return trimmed_linearization()


@pytest.fixture(scope="module")
def comp(lin):
    """The headline's report-waves compensator (tolerance 0.5 m), designed with delay 1."""
    Q, R = compensation_weights(lin, tolerance=0.5)
    return design_compensator(lin, exosystem(), delay=1, Q=Q, R=R)


@pytest.fixture(scope="module")
def report(comp):
    return robustness_report(comp.controller, SMALL, delay=1, n_interior=4, seed=3)


def test_crane_report_points(report, comp, lin):
    assert isinstance(report, RobustnessReport)
    vertices = [p for p in report.points if p.kind == "vertex"]
    assert len(vertices) == 4 and all(np.isfinite(p.rho) for p in vertices)
    assert [p.kind for p in report.points].count("interior") == 4
    want = max(abs(np.linalg.eigvals(feedback_loop(lin, comp.controller,
                                                   delay=1).closed_loop().A)))
    # the same computation (the same loop, the same eigenvalue call)
    assert report.rho_nominal == pytest.approx(want, rel=1e-12, abs=0)
    assert all(report.worst_rho >= p.rho for p in report.points)
    (found,) = [p for p in report.points if p.kind == "search"]
    for k, u in found.relative.items():  # relative values recomputed: rounding 1e-15
        lo, hi = SMALL.params[k]
        assert lo - 1e-12 <= u <= hi + 1e-12
    assert found.delay == 1
    assert all(p.extra_delay_samples is not None and p.extra_delay_samples >= 0
               for p in vertices)


def test_crane_report_margins_and_dict(report):
    kinds = [pm.point.kind for pm in report.margins]
    assert kinds[0] == "nominal" and "vertex" in kinds
    assert 0.0 < report.disk_alpha_min < 1.0
    assert report.loop_disk_alpha_output_min > 0.0
    assert report.delay_margin_samples_min == pytest.approx(report.delay_margin_s_min / TS)
    assert set(report.margins[0].loop_alpha_output) == {"y1", "th1", "th2", "s"}
    text = json.dumps(report.as_dict(), allow_nan=False)
    assert json.loads(text)["uncertainty"] == {"k1": [-0.1, 0.1], "mL": [-0.2, 0.2]}
    table = report.table()
    assert "| nominal |" in table and "Vertex delay sweep" in table
    assert "RobustnessReport(10 points, 4 vertices" in repr(report)


def test_exact_output_controller_analysed_in_its_linear_form(comp):
    exact = exact_output_controller(comp, dynamics=True)
    c, e = comp.controller, linear_form(exact)
    for k in ("A", "By", "Bu", "C", "Dy", "Du"):
        np.testing.assert_array_equal(getattr(e, k), getattr(c, k))  # the same formulas
    assert linear_form(comp) is c
    with pytest.raises(TypeError, match="LinearController, a Compensator, an "
                                        "ExactOutputController"):
        robustness_report(object(), SMALL)


def test_design_without_delay_analysed_with_one_is_flagged(lin):
    """Tolerance 0.01 m, designed for no delay: one sample makes max |z| about 1.7."""
    Q, R = compensation_weights(lin, tolerance=0.01)
    comp0 = design_compensator(lin, exosystem(), delay=0, Q=Q, R=R)
    w = np.logspace(-3, np.log10(0.999 * np.pi / TS), 400)  # margins only checked flagged
    rep = robustness_report(comp0.controller, Uncertainty(k1=(-0.1, 0.1)), delay=1,
                            n_interior=0, search=False, omega=w)
    assert rep.rho_nominal > 1.5
    what = {f.what for f in rep.flags}
    assert "closed_loop_unstable" in what and "delay_margin" in what
    (unstable,) = [f for f in rep.flags if f.what == "closed_loop_unstable"
                   and f.subject != "nominal"]
    assert re.fullmatch(r"vertex [01] \(k1 [+-]10 %, delay 1\)", unstable.subject)
    assert "2 of 2 vertex points unstable" in unstable.message
    assert rep.extra_delay_samples_min == -1 and rep.disk_alpha_min == 0.0
