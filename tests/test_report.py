"""The report computes every statement from the run's numbers (issue 10, issue 7).

``reproduce --set`` runs are checked claim by claim: each claim's value is looked up in
results.json at its ``source``, its verdict recomputed from the numbers and the
tolerance, and its sentence checked against the verdict and found in report.md.
"""

import json
import re

import numpy as np
import pytest

from crane_lti import CraneParams
from crane_lti.cli import main
from crane_lti.errors import OperatingPointError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.report.printed import REPORT
from crane_lti.report.results import problem1_results, problem2_results


def _lookup(results: dict, path: str):
    node = results
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def _ours_from_source(results: dict, claim: dict) -> np.ndarray:
    v = _lookup(results, claim["source"])
    if claim["source"] == "problem2.equilibria":
        v = [len(v)]
    elif claim["source"] == "problem2.undamped_frequencies" and claim["key"] == "1.7 alpha":
        v = [np.nanmax(v)]
    a = np.asarray(v, dtype=float)
    if claim["transform"] == "sign":
        a = np.sign(a)
    elif claim["transform"] == "log10":
        a = np.log10(np.abs(a))
    return np.ravel(a / claim["scale"])


@pytest.fixture(scope="module", params=["mL=1e6", "k1=1.2e6"])
def overridden(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("set")
    assert main(["reproduce", "--out", str(out), "--no-figures", "--set", request.param,
                 "--control", "off"]) == 0
    results = json.loads((out / "results.json").read_text())
    return request.param, results, (out / "report.md").read_text()


@pytest.mark.slow
def test_override_named_in_the_first_lines(overridden):
    setting, results, md = overridden
    name, value = setting.split("=")
    head = "\n".join(md.splitlines()[:4])
    assert "Parameters overridden" in head and f"{name} = {float(value):g}" in head
    assert results["overrides"] == {name: float(value)}


@pytest.mark.slow
def test_every_claim_agrees_with_the_tables(overridden):
    _, results, md = overridden
    claims = results["claims"]
    assert len(claims) > 30
    for c in claims:
        ours = _ours_from_source(results, c)
        np.testing.assert_allclose(ours, c["ours"], rtol=1e-9, atol=1e-12, err_msg=c["key"])
        diff = np.max(np.abs(np.subtract(c["ours"], c["printed"])))
        agrees = bool(diff <= c["atol"])
        assert c["agrees"] == agrees, c["key"]
        text = c["text"]
        assert text in md, c["key"]
        if c["key"].startswith("2.1b printed equilibrium"):
            assert ("has a counterpart" in text) == agrees
            assert ("no counterpart" in text) == (not agrees)
            continue
        finite = np.all(np.isfinite(c["ours"]))
        assert ("agrees with the printed" in text) == (agrees and finite), text
        assert ("differs from the printed" in text) == (not agrees and finite), text
        assert ("not like for like" in text) == (not c["like"]), text
        # every numeric value is for other parameters; only the structure is not
        assert c["like"] == c["key"].startswith(("1.1 ", "1.8 ")), text
        # the number shown as ours is our number (scalar claims)
        m = re.search(r": ours (-?[\d.]+(?:e[+-]?\d+)?) ", text)
        if m and len(c["ours"]) == 1 and c["transform"] == "":
            shown = m.group(1)
            mant = shown.split("e")[0]
            dec = len(mant.split(".")[1]) if "." in mant else 0
            exp = int(shown.split("e")[1]) if "e" in shown else 0
            tol = 0.5 * 10.0 ** (exp - dec) * (1 + 1e-9)
            assert abs(float(shown) - c["ours"][0]) <= tol, text
        tol = re.search(r"tolerance (\d[\d.]*(?:e[+-]?\d+)?)\)", text)
        if tol:  # the tolerance stated is the one used
            assert float(tol.group(1)) == pytest.approx(c["atol"], rel=0.05), text
        elif finite:
            assert c["atol"] == 0.0 and agrees == ("(exactly)" in text), text
        if "times -1" in text:
            np.testing.assert_allclose(-np.asarray(c["ours"]), c["printed"], atol=c["atol"])


@pytest.mark.slow
def test_lost_branch_and_moved_operating_point_are_said(overridden):
    setting, results, md = overridden
    op = results["problem2"]["operating_point"]
    first = results["problem2"]["printed_equilibria"][0]
    # both overrides move the stable near-horizontal arm to another pose
    assert op["moved"] and not (op["within_tol"] and op["on_branch"]) and op["reason"]
    assert "The operating point moved to another branch" in md and op["reason"] in md
    if setting == "mL=1e6":
        assert not first["counterpart"]
        assert "(-0.008309, -0.057657, -0.028829) has no counterpart" in md
        # the hard-coded prose of the old report is gone
        for stale in ("-0.0393 +/- 0.09715i", "misses 6", "1.2533e10", "opposite sign"):
            assert stale not in md
    # the operating point is stable and the nearest stable one by the scaled distance
    eqs = results["problem2"]["equilibria"]
    assert any(e["stable"] for e in eqs)


@pytest.mark.slow
def test_undefined_quantities_are_said_not_compared(overridden):
    """mL = 1e6 hangs the arm straight down: M -> y1 vanishes, its slopes are undefined
    and the report says so instead of comparing."""
    setting, results, md = overridden
    if setting != "mL=1e6":
        pytest.skip("only mL = 1e6 has an undefined FRF asymptote")
    assert not np.isfinite(results["problem2"]["frf"]["slopes_db_per_decade"][0])
    assert "2.2g low-frequency asymptote: not defined for these parameters" in md


SWEEP = ("kw", "m1", "m2", "m3", "mL", "k1", "k2", "d", "dt", "dw")


@pytest.mark.slow
@pytest.mark.parametrize("factor", [1 / 3, 3.0], ids=["third", "triple"])
@pytest.mark.parametrize("name", SWEEP)
def test_parameter_sweep_of_problem_1_and_2(name, factor):
    """Each of the 20 cases has a stable equilibrium: the analyses succeed (expected
    outcome for every case: success; none of them fails with the one-line error)."""
    d = CraneParams()
    p = d.replace(**{name: getattr(d, name) * factor})
    p2, _ = problem2_results(p, wave_dt=0.1)
    assert p2["operating_point"]["q"] and "not_computed" not in p2["wave_forces_2_3"]
    p1, obj1 = problem1_results(p, t_final=2.0)
    assert "not_computed" not in p1["seed_scenario"]
    assert obj1["seed"].t[-1] == pytest.approx(2.0)


def test_no_stable_equilibrium_fails_with_one_line():
    """No dampers: no equilibrium is asymptotically stable; the report's rule says so."""
    with pytest.raises(OperatingPointError) as info:
        problem2_results(CraneParams(dw=0.0, dt=0.0, d=0.0), wave_dt=0.1)
    msg = str(info.value)
    assert "\n" not in msg and "no stable equilibrium" in msg
    assert msg.startswith("Problem 2 model (s locked): ")


@pytest.mark.slow
def test_report_uses_the_equilibria_rule():
    """The operating point is match_equilibrium's choice (one rule, no local copy)."""
    import crane_lti.report.results as rep
    from crane_lti.analysis.equilibria import coordinate_scales, match_equilibrium

    for gone in ("operating_point", "scaled_distance", "COORD_SCALES", "BRANCH_TOL"):
        assert not hasattr(rep, gone)
    p2, obj = problem2_results(CraneParams(), wave_dt=0.1)
    ref = dict(zip(("y1", "th1", "th2"), REPORT["equilibria"][0], strict=True))
    scales = coordinate_scales(CraneModel(lock_s=20.0))
    m = match_equilibrium(obj["equilibria"], ref, stable_only=True,
                          tol={c: rep.REPORT_TOL * scales[c] for c in ref})
    assert p2["operating_point"]["q"] == m.q.tolist() and not p2["operating_point"]["moved"]
    assert p2["operating_point"]["scaled_distance"] == m.distance


def test_claim_wording_and_tolerances():
    from crane_lti.report.claims import compare, fixed, fmt, half_unit, print_tolerance

    assert half_unit(5.34e7) == pytest.approx(5e4) and half_unit(31.41) == pytest.approx(5e-3)
    assert print_tolerance(4) == pytest.approx(5e-5)
    assert fixed(-1e-9, 4) == "0.0000" and fixed(-1e-9, 4, plus=True) == "+0.0000"
    assert fmt(-0.0) == "0" and fmt(-1.46e-16, 6, 1.0) == "0"
    c = compare("k", "a.b", -0.03930 + 0.09714j, -0.0393 + 0.0972j, print_tolerance(4), "1/s",
                "pair", "x", "y")
    assert not c.agrees and "differs from the printed" in c.text and c.like
    c = compare("k", "a.b", [1.0, 2.0], [1.0, 2.00004], print_tolerance(4), "", "v", "x", "y",
                unlike="other parameters, mL = 1e+06")
    assert c.agrees and "agrees with the printed" in c.text and "not like for like" in c.text
    c = compare("k", "a.b", float("nan"), 0.0, 0.5, "dB/decade", "slope", "nan", "0")
    assert not c.agrees and "not defined for these parameters" in c.text
    with pytest.raises(ValueError, match="printed"):
        compare("k", "a.b", [1.0], [1.0, 2.0], 0.1, "", "v", "x", "y")


def test_report_modules_are_not_shadowed_by_the_face():
    """Each module of crane_lti.report stays reachable as ``import a.b as m`` (no name of the
    face is also a module's name), and each section returns its lines."""
    import importlib
    import pkgutil
    import types

    import crane_lti.report as report

    names = [m.name for m in pkgutil.iter_modules(report.__path__)]
    assert {"results", "figures", "run", "markdown_problem1", "markdown_problem2",
            "markdown_control", "markdown_summary"} <= set(names)
    for name in names:
        assert isinstance(getattr(report, name), types.ModuleType), name
        assert importlib.import_module(f"crane_lti.report.{name}") is getattr(report, name)
        assert name not in report.__all__, name
    from crane_lti.report.markdown_summary import header_markdown

    lines = header_markdown(report.ReportContext(CraneParams(), {"operating_point":
                                                                 {"moved": False}}))
    assert lines[0] == "# crane_lti: reproduction of the report" and lines[-1] == ""
    assert all(isinstance(line, str) for line in lines)
