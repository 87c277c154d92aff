"""The command line reproduces the report's results into a folder."""

import json

import numpy as np
import pytest

from crane_lti import CraneModel, CraneParams, find_equilibria
from crane_lti.cli import main


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    assert main(["reproduce", "--out", str(out), "--control", "quick"]) == 0
    return out, json.loads((out / "results.json").read_text())


@pytest.mark.slow
def test_problem2_keys_and_values(reproduced):
    _, res = reproduced
    p2 = res["problem2"]
    assert p2["kw"] == pytest.approx(32e6)
    eqs = p2["equilibria"]
    assert len(eqs) == 8
    assert all(set(e) == {"y1", "th1", "th2", "residual", "stable"} for e in eqs)
    first = min(eqs, key=lambda e: abs(e["th2"] + 0.028829) + abs(e["th1"] + 0.057657))
    assert (round(first["y1"], 6), round(first["th1"], 6), round(first["th2"], 6)) == (
        -0.008309,
        -0.057657,
        -0.028829,
    )
    lin = p2["linearization"]
    assert np.array(lin["M"]).shape == (3, 3) and lin["S"] == pytest.approx([0, -1, 1])
    eig = np.array([complex(*z) for z in p2["eigenvalues"]])
    assert sorted(np.round(eig.real, 4)) == sorted([-0.7336] * 2 + [-0.5301] * 2 + [-0.0393] * 2)
    np.testing.assert_allclose(p2["undamped_frequencies"], [0.1047, 1.1324, 1.4464], atol=5e-5)
    assert p2["undamped_frequencies"] == sorted(p2["undamped_frequencies"])
    assert len(p2["mode_shapes"]) == 3 and all(max(map(abs, m)) == 1.0 for m in p2["mode_shapes"])
    frf = p2["frf"]
    np.testing.assert_allclose(frf["w"], np.logspace(-2, 1, 400))
    assert len(frf["abs_undamped"]) == len(frf["abs_damped"]) == 400
    free = p2["free_s"]
    assert all(
        set(e) == {"y1", "th1", "th2", "s", "residual", "stable"} for e in free["equilibria"]
    )
    assert len(free["eigenvalues"]) == 8
    assert all(z[0] < 0 for z in free["eigenvalues"])


@pytest.mark.slow
def test_problem1_keys_and_values(reproduced):
    _, res = reproduced
    seed = res["problem1"]["seed_scenario"]
    assert set(seed) >= {
        "t",
        "y1",
        "th1",
        "th2",
        "s",
        "xP",
        "yP",
        "lambda",
        "h_norm_max",
        "rhs_evals",
        "wall_time_s",
    }
    np.testing.assert_allclose(seed["t"], np.arange(0.0, 301.0, 1.0))
    assert all(len(seed[k]) == 301 for k in ("y1", "th1", "th2", "s", "xP", "yP"))
    assert len(seed["lambda"]) == 5 and all(len(v) == 301 for v in seed["lambda"])
    assert 0 < seed["h_norm_max"] < 1e-6 and seed["rhs_evals"] > 0
    assert seed["th2"][-1] > 2 * np.pi  # the arm turns: th2 unwrapped
    p1 = res["problem1"]
    assert p1["stabilization"]["projection"]["max_abs_h"] < 1e-10
    assert max(p1["reduced_vs_dependent_max_rel_error"].values()) < 1e-6
    assert p1["dof"]["dof"] == 4 and p1["actuation"]["p"] == 2
    assert p1["minimal_coordinates"]["q_alt"]["unrecoverable"] == ["s"]


@pytest.mark.slow
def test_markdown_report_and_figures(reproduced):
    out, _ = reproduced
    md = (out / "report.md").read_text()
    assert "| ours | report |" in md and "not listed" in md
    assert "## Where we differ from the printed report" in md
    assert "2.1b number of equilibria in the box: ours 8 differs from the printed 2" in md
    res = json.loads((out / "results.json").read_text())
    assert res["units"]["problem2.kw"] == "N/m" and res["units"]["problem2.frf.w"] == "rad/s"
    assert "-0.0000" not in md and "e-16 |" not in md
    for fig in ("fig1_1", "fig1_2", "fig1_3", "fig2_1", "fig2_2", "fig2_3", "fig2_4"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
        assert f"figures/{fig}.png" in md


def test_parameter_override_and_bad_values(tmp_path, capsys):
    assert main(["equilibria", "--set", "mL=0.6e6"]) == 0
    eqs = json.loads(capsys.readouterr().out)
    p = CraneParams(mL=0.6e6)
    expected = find_equilibria(CraneModel(p, lock_s=p.s0))
    assert len(eqs) == len(expected) >= 2
    assert {round(e["th2"], 6) for e in eqs} == {round(e["th2"], 6) for e in expected}
    with pytest.raises(SystemExit, match="m1 must be > 0"):
        main(["equilibria", "--set", "m1=-3"])
    with pytest.raises(SystemExit, match="unknown CraneParams field"):
        main(["equilibria", "--set", "mass=3"])


@pytest.mark.slow
def test_no_stable_equilibrium_is_one_line_and_quick(tmp_path):
    """kw = 1e5 (1/320 of the default) leaves no stable pose: one clear line."""
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--out", str(tmp_path), "--no-figures", "--set", "kw=1e5"])
    msg = str(info.value)
    assert "\n" not in msg and "no stable equilibrium" in msg


@pytest.mark.slow
def test_results_json_has_no_negative_zero(reproduced):
    out, _ = reproduced
    text = (out / "results.json").read_text()
    assert "-0.0," not in text and "-0.0]" not in text and "-0.0\n" not in text


@pytest.mark.slow
def test_control_headline_in_results_and_report(reproduced):
    out, res = reproduced
    c = res["control"]
    assert c["level"] == "quick" and c["duration"] == 90.0
    for key in ("seed_compensation", "jonswap_compensation", "irregular_waves", "robustness",
                "limit", "seeds", "mpc", "statements"):
        assert key in c, key
    assert res["units"]["control.mpc.solve_ms_median"] == "ms"
    md = (out / "report.md").read_text()
    assert "## Load-motion compensation" in md
    for s in c["statements"]:
        assert s["text"] in md
    for name in ("control_load_point", "control_commands", "control_wave_frf"):
        assert (out / "figures" / f"{name}.png").is_file()
