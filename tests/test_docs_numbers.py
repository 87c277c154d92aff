"""The numbers quoted in README.md and docs/*.md are recomputed here (issue 10: "numbers
quoted in docs either come from a generated file or are checked by a test").

Each test reads the sentence from the document and recomputes its number from the
code (defaults, closed forms, eigenvalues, small designs). Measured timings and
long-run results are not recomputed: the doc must name the command that prints them
and the date (``test_measured_numbers_are_labelled``). Numbers checked elsewhere:
docs/errata.md (tests/test_docs_selfcontained.py), docs/parameters.md's table (same),
docs/bad_input.md's generated table (tests/test_bad_input.py), docs/guide.md and
README examples (tests/test_readme.py), the closed_loop_analysis.md example
(tests/test_closedloop_analysis.py).
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import crane_lti as cl

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def doc(name: str) -> str:
    """The text of a document with line breaks folded into spaces.

    Parameters
    ----------
    name : str
        Path relative to the repository root.

    Returns
    -------
    str
    """
    return re.sub(r"\s+", " ", (ROOT / name).read_text())


def quoted(name: str, phrase: str) -> None:
    """Assert that a document quotes a phrase (whitespace-insensitive).

    Parameters
    ----------
    name, phrase : str
        The document and the phrase.
    """
    assert re.sub(r"\s+", " ", phrase) in doc(name), f"{name}: {phrase!r}"


@pytest.fixture(scope="module")
def p2_equilibria():
    return cl.find_equilibria(cl.CraneModel(lock_s=20.0))


@pytest.fixture(scope="module")
def pose():
    """The compensation pose: trim at th2 = 0.3, s = 22 (M, F free), its linearization."""
    model = cl.CraneModel()
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
    return tr, cl.linearize(model, tr.q, tr.u)


# ------------------------------------------------------------------ README, simulation.md
def test_readme_equilibria_and_envelope(p2_equilibria):
    quoted("README.md", "all 8 equilibria in the default box")
    assert len(p2_equilibria) == 8
    env = cl.Envelope()
    quoted("README.md", "boat past pi/2, rod below 0 or beyond 200 m, rates beyond 100 m/s "
                        "or 20 rad/s")
    assert (env.th1_max, env.s_min, env.s_max, env.v_max, env.w_max) == (
        math.pi / 2, 0.0, 200.0, 100.0, 20.0)
    for row in ("| `th1_max` | pi/2 rad |", "| `s_min`, `s_max` | 0, 200 m |",
                "| 100 m/s |", "| 20 rad/s |"):
        quoted("docs/simulation.md", row)
    p = cl.CraneParams()
    quoted("docs/simulation.md", "ten times the unstretched rod")
    assert env.s_max == 10 * (p.l2 + p.l4)
    quoted("docs/simulation.md", "about three times the free-fall speed over 50 m")
    assert round(env.v_max / math.sqrt(2 * p.g * 50.0)) == 3
    quoted("docs/simulation.md", "about nine times the highest natural frequency (2.25 rad/s)")
    assert round(env.w_max / 2.25) == 9  # 2.25 rad/s itself: tests/test_divergence.py
    quoted("docs/simulation.md", "solves the 14 x 14 system through the 5 x 5 Schur complement")
    dof = cl.degrees_of_freedom()
    assert (dof.n_coords, dof.n_constraints) == (9, 5)  # [M -W; W^T 0] is 14 x 14


# ------------------------------------------------------------------ guide.md
def test_guide_defaults_and_structure():
    import inspect

    from crane_lti.analysis.equilibria import default_bounds
    from crane_lti.controllers import MAX_DEVIATION
    from crane_lti.simulation.inputs import INPUT_TOL

    sig = inspect.signature(cl.find_equilibria).parameters
    quoted("docs/guide.md", f"from {sig['n_starts'].default} scrambled-Sobol starts")
    quoted("docs/bad_input.md", f"Sobol points (default {sig['n_starts'].default})")
    quoted("docs/bad_input.md", f"`max_starts` (default {sig['max_starts'].default}, at most "
                                "65536)")
    quoted("docs/guide.md", "(default `th1` in [-pi/2, pi/2], `th2` in [-pi, pi], `y1` in "
                            "[-45, 45] m, `s` in [0, 40] m with the default parameters)")
    b = default_bounds(cl.CraneModel())
    np.testing.assert_allclose([b["th1"], b["th2"], b["y1"], b["s"]],
                               [(-np.pi / 2, np.pi / 2), (-np.pi, np.pi), (-45, 45), (0, 40)])
    quoted("docs/guide.md", "`calibrate_kw()` gives kw = 3.2e7 N/m")
    assert cl.calibrate_kw() == pytest.approx(3.2e7, rel=1e-6)
    quoted("docs/guide.md", "(relative static residual above 1e-8")
    assert inspect.signature(cl.linearize).parameters["rtol"].default == 1e-8
    quoted("docs/guide.md", "sampled once on a 2 ms grid")
    quoted("docs/sampled_loop.md", "on the uniform `input_dt` grid (2 ms)")
    assert cl.SimOptions().input_dt == 2e-3
    quoted("docs/guide.md", "(interpolation error above 1e-3 of the input)")
    assert INPUT_TOL == 1e-3
    quoted("docs/guide.md", "(y1 0.5 m, th1 0.02 rad, th2 0.05 rad, s 0.5 m, the same per "
                            "second for rates; Fw 1e6 N, M 2e7 N m, F 1e6 N)")
    assert {k: MAX_DEVIATION[k] for k in ("y1", "th1", "th2", "s", "y1_dot", "th2_dot",
                                          "Fw1", "Fw2", "M", "F")} == {
        "y1": 0.5, "th1": 0.02, "th2": 0.05, "s": 0.5, "y1_dot": 0.5, "th2_dot": 0.05,
        "Fw1": 1e6, "Fw2": 1e6, "M": 2e7, "F": 1e6}
    quoted("docs/guide.md", "(rank W^T = 5 at random configurations: 4 DOF)")
    dof = cl.degrees_of_freedom()
    assert dof.dof == 4 and set(dof.ranks) == {5}
    quoted("docs/guide.md", "(p = 2 actuated of n = 4: underactuated")
    act = cl.actuation_analysis()
    assert (act.p, act.n) == (2, 4)
    quoted("docs/guide.md", "rank of d[h; z]/dq is 8 and s cannot be recovered")
    chk = cl.check_minimal_coordinates(["y1", "th1", "y2", "th3"])
    assert not chk.valid and chk.rank == 8
    assert cl.check_minimal_coordinates(["y1", "th1", "th2", "s"]).valid


# ------------------------------------------------------------------ parameters.md
def test_parameters_telescope_mode_and_load_cases():
    from crane_lti.cases.scenarios import measured_motion_2_3, seed_inputs

    quoted("docs/parameters.md", "telescope mode about 2.2 rad/s")
    quoted("docs/parameters.md", "about 23 % of critical on the telescope mode")
    model = cl.CraneModel()
    lin = cl.linearize(model, cl.nearest(cl.find_equilibria(model), {"th2": -0.03},
                                         stable_only=True))
    ea = cl.eigen_analysis(lin)
    i = int(np.argmax(ea.wn))
    assert abs(ea.wn[i] - 2.2) < 0.1 and round(100 * ea.zeta[i]) == 23
    quoted("docs/parameters.md", "M ramps 0 -> 8e7 N m and F 0 -> 1e7 N over t in [15, 50] s")
    u = seed_inputs()
    for t, M, F in ((0.0, 0.0, 0.0), (15.0, 0.0, 0.0), (50.0, 8e7, 1e7), (300.0, 8e7, 1e7)):
        np.testing.assert_allclose(np.asarray(u(t))[2:], [M, F], atol=1e-6)
    quoted("docs/parameters.md", "Fw1 = 1e8 sin^2(0.1 t + pi/4) N, Fw2 = 1e8 sin^2(0.1 t) N")
    np.testing.assert_allclose(np.asarray(u(7.0))[:2],
                               [1e8 * np.sin(0.7 + np.pi / 4) ** 2, 1e8 * np.sin(0.7) ** 2])
    quoted("docs/parameters.md", "y1 = 1.55 + 1.16 sin(0.2 t - pi/4) m, th1 = -0.06 + 0.09 "
                                 "sin(0.2 t + pi/6) rad")
    q, _, _ = measured_motion_2_3()(3.0)
    np.testing.assert_allclose(np.asarray(q)[:2], [1.55 + 1.16 * np.sin(0.6 - np.pi / 4),
                                                   -0.06 + 0.09 * np.sin(0.6 + np.pi / 6)])


# ------------------------------------------------------------------ results.md, bad_input.md
def test_operating_point_tolerances():
    from crane_lti.analysis.equilibria import coordinate_scales
    from crane_lti.report.results import REPORT_TOL

    sc = coordinate_scales(cl.CraneModel())
    np.testing.assert_allclose([sc["y1"], sc["th1"], sc["th2"], sc["s"]],
                               [90.0, np.pi, 2 * np.pi, 40.0])
    quoted("docs/results.md", "y1 by 90 m, th1 by pi, th2 by 2 pi, s by 40 m")
    quoted("docs/results.md", f"`REPORT_TOL` = {REPORT_TOL:g} of each width (2.25 m of y1, "
                              "4.5 deg of th1, 9 deg of th2, 1 m of s)")
    assert [round(REPORT_TOL * sc["y1"], 2), round(math.degrees(REPORT_TOL * sc["th1"]), 1),
            round(math.degrees(REPORT_TOL * sc["th2"]), 1), REPORT_TOL * sc["s"]] == [
        2.25, 4.5, 9.0, 1.0]
    quoted("docs/bad_input.md", "0.1 of each scale (9 m on y1, 0.314 rad on th1, 0.628 rad "
                                "on th2, 4 m on s")
    assert [round(0.1 * sc[c], 3) for c in ("y1", "th1", "th2", "s")] == [9, 0.314, 0.628, 4]


# ------------------------------------------------------------------ waves.md
def test_waves_numbers():
    import scipy.integrate as si

    from crane_lti.models.waves import jonswap_spectrum, report_wave_forces

    g, Hs, Tp = 10.0, 2.0, 10.0
    wp = 2 * np.pi / Tp
    rows = re.findall(r"^\| ([\d.]+)(?: \(Tp 10 s\))? \| (\d+) \| ([\d.]+) \| (-?[\d.]+) \|$",
                      (ROOT / "docs" / "waves.md").read_text(), flags=re.M)
    assert len(rows) == 5
    L = 2 * cl.CraneParams().b  # the H1-H2 distance, 30 m
    for w, lam, phase, factor in rows:
        k = float(w) ** 2 / g
        assert round(2 * np.pi / k) == int(lam)
        assert abs(k * L - float(phase)) <= 0.6 * 10 ** -(len(phase.split(".")[1]))
        assert f"{np.sinc(k * L / 2 / np.pi):.{len(factor.split('.')[1])}f}" in (
            factor, "-" + factor, factor.lstrip("-"))
        assert np.sign(np.sinc(k * L / 2 / np.pi)) * float(factor) >= 0
    S = lambda w: jonswap_spectrum(np.atleast_1d(w), Hs, Tp, 3.3)[0]  # noqa: E731
    m0 = si.quad(S, 0, np.inf, limit=500)[0]
    quoted("docs/waves.md", "which holds 99.98 % of m0 at gamma 3.3; 0.31 to 5.03 rad/s for "
                            "Tp = 10 s")
    assert round(100 * si.quad(S, 0.5 * wp, 8 * wp, limit=500)[0] / m0, 2) == 99.98
    assert (round(0.5 * wp, 2), round(8 * wp, 2)) == (0.31, 5.03)
    quoted("docs/waves.md", "(628 s for dw = 0.01 rad/s)")
    assert round(2 * np.pi / 0.01) == 628
    # RMS hull-point force of the compensation sea, from its spectrum
    p = cl.CraneParams()
    F2 = lambda w: (p.kw**2 + (p.dw * w) ** 2) * S(w)  # noqa: E731
    point = math.sqrt(si.quad(F2, 0, np.inf, limit=500)[0])
    half = math.sqrt(si.quad(lambda w: F2(w) * np.sinc(w**2 / g * L / 2 / np.pi) ** 2, 0,
                             np.inf, limit=500)[0])
    quoted("docs/waves.md", "1.84e7 N with point sampling and 1.55e7 N with half-hull")
    assert (f"{point:.3g}", f"{half:.3g}") == ("1.84e+07", "1.55e+07")
    quoted("docs/waves.md", "`5e7 + 5e7 cos(0.2 t - pi/2)` and `5e7 + 5e7 cos(0.2 t + pi)`")
    t = np.linspace(0.0, 60.0, 7)
    np.testing.assert_allclose(report_wave_forces().forces(t),
                               np.c_[5e7 + 5e7 * np.cos(0.2 * t - np.pi / 2),
                                     5e7 + 5e7 * np.cos(0.2 * t + np.pi)], rtol=1e-12)


# ------------------------------------------------------------------ discrete_design.md
def test_compensation_trim_and_headroom(pose):
    from crane_lti.simulation.actuators import DEFAULT_LIMITS

    tr, _ = pose
    M0, F0 = tr.u[2], tr.u[3]
    quoted("docs/discrete_design.md", "the trim F is 1.30e7 N, so F has 1.7e7 N left (the "
                                      "smaller side), and M (trim 3.23e7 N m) has 1.68e8 N m")
    assert (f"{F0:.3g}", f"{M0:.3g}") == ("1.3e+07", "3.23e+07")
    head = {c: min(DEFAULT_LIMITS[c] - u, DEFAULT_LIMITS[c] + u) for c, u in
            (("M", M0), ("F", F0))}
    assert (f"{head['F']:.2g}", f"{head['M']:.3g}") == ("1.7e+07", "1.68e+08")
    for name in ("docs/sampled_loop.md", "docs/validation_engine.md"):
        quoted(name, "`|M| <= 2e8 N m`, `|F| <= 3e7 N`")
    assert DEFAULT_LIMITS == {"M": 2e8, "F": 3e7}


def test_shaping_filter_fit_numbers():
    import scipy.integrate as si

    from crane_lti.controllers import fit_spectrum
    from crane_lti.models.waves import jonswap_spectrum

    S = lambda w: jonswap_spectrum(np.atleast_1d(w), 2.0, 10.0, 3.3)  # noqa: E731
    om = np.linspace(0.2, 3.0, 400)  # as tests/test_disturbance.py
    m0 = si.quad(lambda w: S(w)[0], 0, np.inf, limit=500)[0]
    got = {}
    for order in (2, 4):
        fit = fit_spectrum(om, S, order=order)
        got[order] = (f"{fit.log_rms_error:.2f}",
                      si.quad(fit.spectrum, 0, np.inf, limit=500)[0] / m0)
    quoted("docs/discrete_design.md", "the log RMS error is 0.56 (order 2) and 0.20 (order 4) "
                                      "and the fitted variance is 94 % and 99.5 %")
    assert (got[2][0], got[4][0]) == ("0.56", "0.20")
    assert (round(100 * got[2][1]), round(100 * got[4][1], 1)) == (94, 99.5)


def test_compensator_state_counts(pose):
    from crane_lti.controllers import bias, combine, design_compensator, harmonics

    _, lin = pose
    waves = combine(bias(("Fw1", "Fw2"), drift=1e5),
                    harmonics(("Fw1", "Fw2"), (0.2,), drift=1e5))
    quoted("docs/sampled_loop.md", "ctrl = design_compensator(lin, exo).controller # Ts = "
                                   "0.1 s, 14 states")
    ctrl = design_compensator(lin, waves).controller
    assert ctrl.Ts == 0.1 and len(ctrl.state_names) == 14
    quoted("docs/discrete_design.md", "ctrl = comp.controller # LinearController (16 states)")
    with_bias = combine(waves, bias(("M", "F"), drift=(1e5, 1e4)))
    assert len(design_compensator(lin, with_bias).controller.state_names) == 16


# ------------------------------------------------------------------ mpc_lmi.md
def test_open_loop_decay_rates_of_the_robust_example(pose):
    from crane_lti.controllers.regions import CLARABEL_OPTIONS

    _, lin = pose
    quoted("docs/mpc_lmi.md", "The open loop has max Re = -0.037 1/s at the nominal pose")
    assert round(np.linalg.eigvals(lin.ss().A).real.max(), 3) == -0.037
    quoted("docs/mpc_lmi.md", "+0.029 1/s at (mL 0.6e6 kg, s 24 m)")
    model = cl.CraneModel(cl.CraneParams().replace(mL=0.6e6))
    tr = cl.trim(model, fixed={"th2": 0.3, "s": 24.0}, free_inputs=("M", "F"))
    assert round(np.linalg.eigvals(cl.linearize(model, tr.q, tr.u).ss().A).real.max(),
                 3) == 0.029
    quoted("docs/mpc_lmi.md", "CLARABEL with gap tolerances 1e-6")
    assert CLARABEL_OPTIONS["tol_gap_abs"] == CLARABEL_OPTIONS["tol_gap_rel"] == 1e-6


# ------------------------------------------------------------------ validation_engine.md
def test_scenario_and_sensor_defaults():
    from crane_lti.simulation import compensation_sensors
    from crane_lti.validation import parse_scenario

    quoted("docs/validation_engine.md", "`compensation_sensors()` is the compensation "
                                        "scenario's: 1 cm, 3e-4 rad, 1e-4 rad, 1 mm.")
    sens = compensation_sensors()
    assert tuple(sens.names) == ("y1", "th1", "th2", "s")
    np.testing.assert_allclose(sens.sigma, [0.01, 3e-4, 1e-4, 1e-3])
    sc = parse_scenario({"controller": {"recipe": "compensator"}})
    text = (ROOT / "docs" / "validation_engine.md").read_text()
    for row, value in (("| `duration` | s, > 0 | 600 |", sc.duration == 600),
                       ("| `runs` | int >= 1 | 1 |", sc.runs == 1),
                       ("| 0 |", sc.seed == 0)):
        assert row in text and value, row
    d = sc.to_dict()
    assert (d["operating_point"]["th2"], d["operating_point"]["s"]) == (0.3, 22.0)
    assert "| 0.3, 22 |" in text
    assert d["controller"]["Ts"] == 0.1 and "| {}, 0.1, 0 |" in text
    w = d["waves"]
    assert (w["kind"], w["Hs"], w["Tp"], w["gamma"]) == ("jonswap", 2.0, 10.0, 3.3)
    assert "| `jonswap` 2 m, 10 s, 3.3 |" in text


# ------------------------------------------------------------------ measured numbers
#: What marks a measured (timing or long-run) number in a paragraph.
MEASURED = re.compile(r"\bMeasured\b(?! motion)|\bmeasured (?:twice|once|on)\b|\d ?us\b|"
                      r"runs/s|per wall second|\| wall \|")
#: The label such a paragraph must carry: the command that prints the numbers, and a date.
COMMAND = re.compile(r"`(?:python (?:benchmarks|examples)/\w+\.py|python -m pytest|"
                     r"crane-lti (?:validate|reproduce))[^`]*`")
DATE = re.compile(r"\b20\d\d-\d\d-\d\d\b")


def _paragraphs(path: Path) -> list[str]:
    """Blank-line separated blocks; a table joins the paragraph or heading before it."""
    blocks = re.split(r"\n\s*\n", path.read_text())
    out: list[str] = []
    for b in blocks:
        if b.lstrip().startswith("|") and out:
            out[-1] += "\n" + b
        else:
            out.append(b)
    return out


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
def test_measured_numbers_are_labelled(path):
    """Every paragraph quoting a measured number names the command that prints it and
    the date of the measurement."""
    if path.name == "bad_input.md":
        pytest.skip("generated and tested (tests/test_bad_input.py)")
    _check_labels(path)
    for par in _paragraphs(path):
        for cmd in COMMAND.findall(par):
            script = re.match(r"`python ((?:benchmarks|examples)/\w+\.py)", cmd)
            if script:
                assert (ROOT / script.group(1)).is_file(), cmd


def test_the_label_check_can_fail(tmp_path):
    p = tmp_path / "x.md"
    p.write_text("Intro.\n\nMeasured: 0.37 s on 2 cores.\n")
    with pytest.raises(AssertionError, match="without command and date"):
        _check_labels(p)
    p.write_text("Measured by `python benchmarks/closed_loop.py` (2026-12-12): 0.37 s.\n")
    _check_labels(p)


def _check_labels(path: Path) -> None:
    """Assert that every paragraph with a measured number has a command and a date.

    Parameters
    ----------
    path : pathlib.Path
        The document.
    """
    bad = [par[:120] for par in _paragraphs(path)
           if MEASURED.search(par) and not (COMMAND.search(par) and DATE.search(par))]
    assert not bad, f"{path.name}: measured numbers without command and date: {bad}"


# ------------------------------------------------------------------ closed_loop_analysis.md
@pytest.fixture(scope="module")
def dlqr_loop_cases(pose):
    """The doc's discrete LQR (Bryson weights) and the six rows of its margin table."""
    import control

    from crane_lti.controllers import LinearController, feedback_loop

    tr, lin = pose
    Ts = 0.1
    Pd = control.sample_system(lin.ss(["M", "F"]), Ts, "zoh")
    x_max = np.array([0.5, 0.02, 0.05, 0.5] * 2)
    K, _, _ = control.dlqr(Pd.A, Pd.B, np.diag(x_max**-2), np.diag([2e7**-2, 1e6**-2]))
    ctrl = LinearController(A=np.zeros((0, 0)), By=np.zeros((0, 8)), C=np.zeros((2, 0)),
                            Dy=-K, Ts=Ts, measured=lin.states, commands=("M", "F"),
                            y_op=lin.x0(), u_op=tr.u[2:])
    cases = {"nominal": feedback_loop(lin, ctrl),
             "one-sample delay": feedback_loop(lin, ctrl, delay=1),
             "lag 0.1 s": feedback_loop(lin, ctrl, lag=0.1),
             "delay and lag": feedback_loop(lin, ctrl, delay=1, lag=0.1)}
    for name, f in (("payload -20 %", 0.8), ("payload +20 %", 1.2)):
        model = cl.CraneModel(cl.CraneParams().replace(mL=cl.CraneParams().mL * f))
        t = cl.trim(model, fixed={"th2": 0.3, "s": 22.0}, free_inputs=("M", "F"))
        cases[name] = feedback_loop(cl.linearize(model, t.q, t.u), ctrl)
    return cases


def _close(quoted_value: str, value: float) -> bool:
    """Whether a value rounds to the quoted digits ("inf" for an infinite value)."""
    if quoted_value == "inf":
        return bool(np.isinf(value))
    decimals = len(quoted_value.split(".")[1]) if "." in quoted_value else 0
    return abs(float(quoted_value) - value) <= 0.5001 * 10.0**-decimals


@pytest.mark.slow
def test_margin_table_of_the_compensation_pose(dlqr_loop_cases):
    text = (ROOT / "docs" / "closed_loop_analysis.md").read_text()
    num = r"([\d.]+|inf)"
    row = re.compile(rf"^\| ([^|]+?) \| ([\d.]+) \| {num} at {num}, {num} s \({num}\), {num} \| "
                     rf"{num} at {num}, {num} s \({num}\), {num} \| {num} \(\+-{num} dB, "
                     rf"\+-{num} deg\) \|$", flags=re.M)
    rows = row.findall(text)
    assert [r[0] for r in rows] == list(dlqr_loop_cases)
    for r in rows:
        loop = dlqr_loop_cases[r[0]]
        m = loop.margins()
        got = [np.abs(loop.eigen_analysis().eigenvalues).max()]
        for i in (0, 1):
            got += [m.phase_margin[i], m.gain_crossover[i], m.delay_margin[i],
                    m.delay_margin_samples[i], m.gain_margin_db[i]]
        got += [m.disk_margin, m.disk_gain_margin_db, m.disk_phase_margin]
        bad = [(q, float(v)) for q, v in zip(r[1:], got, strict=True) if not _close(q, v)]
        assert not bad, (r[0], bad)


def test_sensitivity_peaks_and_wave_attenuation(dlqr_loop_cases):
    loop = dlqr_loop_cases["nominal"]
    w = loop.default_frequencies()
    quoted("docs/closed_loop_analysis.md", "`||S||_inf = 2.39`, `||T||_inf = 2.42`")
    peaks = [np.linalg.svd(np.moveaxis(cl.frf(G, None, None, w).H, -1, 0),
                           compute_uv=False).max()
             for G in (loop.sensitivity(), loop.complementary_sensitivity())]
    assert [round(p, 2) for p in peaks] == [2.39, 2.42]
    quoted("docs/closed_loop_analysis.md", "changes `|Fw -> P|` by only -1.6 to +8.1 dB")
    att = loop.wave_response(np.array([0.2])).attenuation_db()[..., 0]
    assert (round(-att.max(), 1), round(-att.min(), 1)) == (-1.6, 8.1) or (
        round(att.min(), 1), round(att.max(), 1)) == (-1.6, 8.1)


def test_numerical_notes_of_the_loop_analysis(pose, dlqr_loop_cases):
    import control

    tr, lin = pose
    Pd = control.sample_system(lin.ss(["M", "F"]), 0.1, "zoh")
    x_max = np.array([0.5, 0.02, 0.05, 0.5] * 2)
    K, _, E = control.dlqr(Pd.A, Pd.B, np.diag(x_max**-2), np.diag([2e7**-2, 1e6**-2]))
    quoted("docs/closed_loop_analysis.md", "differ from `eig(A - B K)` by less than 1e-8 "
                                           "here (3e-9 to 7.5e-9 depending on the BLAS kernel")
    gap = np.abs(np.sort_complex(E) - np.sort_complex(np.linalg.eigvals(Pd.A - Pd.B @ K)))
    # a difference at the rounding level of the Riccati pencil (3.1e-9 .. 7.5e-9 on the
    # OpenBLAS kernels tried): a bound, with a floor showing that the two do differ
    assert 1e-12 < gap.max() < 1e-8, gap.max()
    quoted("docs/closed_loop_analysis.md", "evaluation is off by tens of percent of a "
                                           "channel's peak")
    loop = dlqr_loop_cases["delay and lag"]
    G, w = loop.closed_loop(balanced=False), loop.default_frequencies()
    H = cl.frf(G, None, None, w).H
    Hp = np.asarray(control.frequency_response(G, w).complex).reshape(H.shape)
    assert (np.abs(Hp - H).max(axis=-1) / np.abs(H).max(axis=-1)).max() > 0.1
    quoted("docs/closed_loop_analysis.md", "python-control agrees with `frf` to 1e-12 of "
                                           "each channel's peak on these loops")
    G = loop.closed_loop()  # balanced, as returned
    Hp = np.asarray(control.frequency_response(G, w).complex).reshape(H.shape)
    assert (np.abs(Hp - H).max(axis=-1) / np.abs(H).max(axis=-1)).max() < 1e-12


def test_flag_thresholds_quoted_in_the_loop_analysis():
    from crane_lti.controllers.flags import DEFAULT_THRESHOLDS, MODE_GROUPS

    text = doc("docs/closed_loop_analysis.md")
    rows = dict(re.findall(r"\| `(\w+)` \| ([\d.]+) \| ", text))
    t = DEFAULT_THRESHOLDS
    assert {k: float(v) for k, v in rows.items()} == {
        "damping": t.damping, "disk_margin": t.disk_margin,
        "delay_margin_samples": t.delay_margin_samples,
        "delay_margin_seconds": t.delay_margin_seconds}
    # the balanced disk alpha = 0.3: gain (1 + a/2) / (1 - a/2), phase 2 atan(a/2)
    a = t.disk_margin
    quoted("docs/closed_loop_analysis.md", "`alpha < 0.3` (`+-2.6 dB`, `+-17 deg`)")
    assert (round(20 * np.log10((1 + a / 2) / (1 - a / 2)), 1),
            round(np.degrees(2 * np.arctan(a / 2)))) == (2.6, 17)
    table = (ROOT / "docs" / "closed_loop_analysis.md").read_text().split(
        "| label | states |\n| --- | --- |\n", 1)[1].split("\n\n", 1)[0]
    labels = [line.split(" | ")[0].removeprefix("| ") for line in table.splitlines()]
    assert tuple(labels) == MODE_GROUPS


def test_recipe_defaults_quoted_in_the_docs():
    src = (ROOT / "crane_lti" / "validation" / "recipes.py").read_text()
    quoted("docs/validation_engine.md", "`drift` (1e5 N/sqrt(s))")
    assert '_num(params, "drift", 1e5' in src
    quoted("docs/validation_engine.md", "`bias_drift` ([1e5, 1e4])")
    assert '"bias_drift", [1e5, 1e4]' in src
    quoted("docs/validation_engine.md", "`tolerance` (0.01 m of P")
    assert '_num(params, "tolerance", 0.01' in src
    quoted("docs/validation_engine.md", "over 0.2-5 times the peak frequency")
    dist = (ROOT / "crane_lti" / "controllers" / "disturbance.py").read_text()
    assert "jonswap_force_filter(" in src and "np.linspace(0.2 * wp, 5.0 * wp, 400)" in dist
    quoted("docs/validation_engine.md", "`horizon` (20)")
    assert re.search(r'"horizon",\s*20\b', src)


# ------------------------------------------------------------------ provenance, small facts
def test_parameter_provenance_identities():
    """docs/parameters.md: each "pinned" value reproduces the report's (7a)-(7c) number."""
    p = cl.CraneParams()
    text = doc("docs/parameters.md")
    for phrase, ours, printed in (
            ("M22 = 9762.5e6 = J1 + (m2+m3+mL) h2^2", p.J1 + (p.m2 + p.m3 + p.mL) * p.h2**2,
             9762.5e6),
            ("J2 + J3 = 921.5e6", p.J2 + p.J3, 921.5e6),
            ("200 kw sin 2th1 = kw (b^2 - h1^2) sin 2th1", p.b**2 - p.h1**2, 200.0),
            ("-10 kw cos th1 = -2 kw h1 cos th1", 2 * p.h1, 10.0),
            ("M12 = -20e6 sin th1", (p.m2 + p.m3 + p.mL) * p.h2, 20e6),
            ("625 k1 cos(th1 - th2) = k1 l1^2", p.l1**2, 625.0),
            ("kw = 32 beta", p.kw / 1e6, 32.0),
            ("320e6 = g (m1+m2+m3+mL)", p.g * (p.m1 + p.m2 + p.m3 + p.mL), 320e6),
            ("s0 = l2 + l4", p.l2 + p.l4, p.s0)):
        assert phrase in text, phrase
        assert ours == pytest.approx(printed, rel=1e-12), phrase


def test_small_quoted_facts(pose):
    import inspect

    from crane_lti.models.waves import jonswap_sea
    from crane_lti.simulation.options import GUARD_CHUNKS

    quoted("docs/waves.md", "`dx ~ h1 th1` (about 5 cm for 0.01 rad of pitch: 0.002 rad at "
                            "the peak frequency)")
    dx = cl.CraneParams().h1 * 0.01
    assert round(dx, 2) == 0.05 and round((2 * np.pi / 10) ** 2 / 10 * dx, 3) == 0.002
    quoted("docs/waves.md", "(default `L` = the H1-H2 distance, 30 m")
    assert 2 * cl.CraneParams().b == 30.0
    quoted("docs/waves.md", "n_components=400")
    assert inspect.signature(jonswap_sea).parameters["n_components"].default == 400
    quoted("docs/simulation.md", "the compiled path integrates in 100 chunks")
    assert GUARD_CHUNKS == 100
    quoted("docs/closed_loop_analysis.md", "4000 points from 1e-3 rad/s to 100 rad/s or "
                                           "0.999 pi/Ts")
    _, lin = pose
    from crane_lti.controllers import feedback_loop, lqr

    w = feedback_loop(lin, lqr(lin)).default_frequencies()
    assert (w.size, w[0], w[-1]) == (4000, pytest.approx(1e-3), pytest.approx(100.0))


def test_animation_numbers_of_the_benchmark_note():
    import inspect

    from crane_lti.plotting.animation import animate, frame_times

    quoted("docs/validation.md", "(301 frames, 512 x 384, fps 10, speed 10)")
    assert len(frame_times(np.arange(0.0, 301.0, 1.0), 10, 10.0)) == 301
    dpi = inspect.signature(animate).parameters["dpi"].default
    src = inspect.getsource(animate)
    assert "figsize=(6.4, 4.8)" in src and (round(6.4 * dpi), round(4.8 * dpi)) == (512, 384)
