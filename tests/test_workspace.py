"""The workspace map: feasible and unstable regions against direct trims and eigenvalues.

On a coarse 3 x 3 grid of (th2, s) the map's feasible region (|M| <= 2e8 N m,
|F| <= 3e7 N at the trim) and unstable region (an open-loop eigenvalue with a positive
real part at the held trim) are recomputed here independently: :func:`crane_lti.trim`
and the eigenvalues of ``M^-1 K``, ``M^-1 D`` assembled by hand from
:func:`crane_lti.linearize`. The grid avoids the borders of both regions by a margin
(|max Re| >= 4e-3 1/s, |headroom| >= 2e6 N) far above the eigenvalue error of an
8 x 8 matrix of norm ~10 (~1e-12), so a match is not luck of rounding.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import crane_lti as cl
from crane_lti.analysis.workspace import workspace_analysis
from crane_lti.simulation.actuators import DEFAULT_LIMITS

ROOT = Path(__file__).resolve().parents[1]
TH2 = (0.0, 0.3, 0.6)
S = (18.0, 23.0, 28.0)


def _direct(th2: float, s: float, params=None):
    model = cl.CraneModel(params)
    r = cl.trim(model, fixed={"th2": th2, "s": s}, free_inputs=("M", "F"))
    lin = cl.linearize(model, r.q, r.u)
    n = lin.n
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.D)]])
    M, F = r.u[2], r.u[3]
    feasible = abs(M) <= DEFAULT_LIMITS["M"] and abs(F) <= DEFAULT_LIMITS["F"]
    return feasible, float(np.linalg.eigvals(A).real.max()), M, F


@pytest.fixture(scope="module")
def ws():
    return workspace_analysis(TH2, S, limits=DEFAULT_LIMITS)


def test_feasible_and_unstable_regions_match_direct_trims_and_eigenvalues(ws):
    for _, i, j, _, a, b in ws.poses():
        feasible, max_real, M, F = _direct(a, b)
        assert ws.feasible[0, i, j] == feasible, (a, b)
        assert ws.unstable[0, i, j] == (max_real > 0), (a, b)
        assert abs(max_real) > 4e-3  # the grid stays off the stability border
        assert ws.max_real[0, i, j] == pytest.approx(max_real, abs=1e-9)
        assert ws.M[0, i, j] == pytest.approx(M, rel=1e-9)
        assert ws.F[0, i, j] == pytest.approx(F, rel=1e-9, abs=1e-3)
        assert ws.headroom_F[0, i, j] == pytest.approx(3e7 - abs(F), abs=1e-3)
    # the regions themselves (rows th2, columns s), as measured on this grid
    assert ws.feasible[0].tolist() == [[True, True, False]] * 3
    assert ws.unstable[0].tolist() == [[False, False, False], [False, False, True],
                                       [False, True, True]]


def test_structure_and_mode_shape(ws):
    assert ws.load_point_controllable.all() and ws.load_point_observable.all()
    assert (ws.ctrb_margin > 1e-6).all() and (ws.obsv_margin > 1e-6).all()
    # the unstable mode is real: luffing and extension together, s largest
    k = (0, 2, 2)
    assert ws.mode_imag[k] == pytest.approx(0.0, abs=1e-9)
    assert np.abs(ws.mode_shape[k]).max() == pytest.approx(1.0)
    assert ws.mode_shape[k][ws.coords.index("s")] == pytest.approx(1.0)
    assert abs(ws.mode_shape[k][ws.coords.index("th2")]) > 0.1


def test_an_unobservable_sensor_set_is_seen():
    w = workspace_analysis([0.3], [22.0], limits=DEFAULT_LIMITS, measured=["y1"])
    assert w.obsv_margin[0, 0, 0] < 1e-9 or not w.load_point_observable[0, 0, 0]


def test_infeasible_trims_are_data_and_json(ws):
    d = json.loads(json.dumps(ws.as_dict()))
    assert d["n_feasible"] == 6 and d["n_unstable"] == 3
    worst = [p for p in d["poses"] if p["th2"] == 0.6 and p["s"] == 28.0][0]
    assert not worst["feasible"] and worst["headroom_F"] < 0 and worst["reason"] == ""
    assert d["units"]["headroom_F"] == "N"
    assert "no" in ws.table()


def test_payload_axis():
    w = workspace_analysis([0.3], [22.0], limits=DEFAULT_LIMITS, mL=[2.5e5, 5e5, 1e6])
    assert w.F.shape == (3, 1, 1)
    # the trim F grows with the payload at a fixed pose
    assert np.all(np.diff(w.F[:, 0, 0]) > 0)
    p = cl.CraneParams().replace(mL=1e6)
    assert w.F[2, 0, 0] == pytest.approx(_direct(0.3, 22.0, p)[3], rel=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"th2": [0.3, 0.3]}, r"th2 must be strictly increasing: th2\[1\]"),
    ({"s": [22.0, -1.0]}, r"s\[1\]"),
    ({"th2": []}, "th2 must be a non-empty"),
    ({"limits": {"M": 2e8}}, "limits must be"),
    ({"limits": {"M": 2e8, "F": 0.0}}, r"limits\['F'\]"),
    ({"mL": [0.0]}, r"mL\[0\]"),
    ({"measured": ["xx"]}, "measured signal"),
])
def test_bad_input_names_the_argument(kwargs, match):
    args = {"th2": [0.3], "s": [22.0], "limits": DEFAULT_LIMITS, **kwargs}
    th2, s = args.pop("th2"), args.pop("s")
    with pytest.raises(ValueError, match=match):
        workspace_analysis(th2, s, **args)


def test_a_scenario_at_an_infeasible_pose_fails_with_one_line(tmp_path):
    from crane_lti.cli import main

    text = (ROOT / "scenarios" / "compensation_jonswap.toml").read_text()
    text = text.replace("th2 = 0.3\ns = 22.0", "th2 = 0.5\ns = 30.0")
    assert "th2 = 0.5\ns = 30.0" in text
    path = tmp_path / "far.toml"
    path.write_text(text)
    with pytest.raises(SystemExit) as err:
        main(["validate", str(path), "--out", str(tmp_path / "out"), "--no-progress"])
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.endswith("operating_point': th2=0.5 rad, s=30 m: trim F = 5.48e+07 N exceeds "
                        "the actuator limit 3e+07 N (headroom needed 2.48e+07 N)")


@pytest.fixture(scope="module")
def wmap():
    from crane_lti.validation.workspace import workspace_map

    return workspace_map([0.3, 0.6], [22.0, 28.0])


def test_the_map_designs_at_feasible_poses_and_records_why_not(wmap):
    a = wmap.analysis
    assert a.feasible[0].tolist() == [[True, False], [True, False]]
    assert wmap.designed[0].tolist() == [[True, False], [True, False]]
    for j in (0, 1):
        msg = wmap.reason[0, j, 1]
        assert "trim F =" in msg and "exceeds the actuator limit 3e+07 N" in msg
        assert np.isnan(wmap.attenuation_db[0, j, 1])
    # designed poses: a stable nominal loop with margins; the unstable open loop at
    # (0.6, 22) is stabilized
    assert a.unstable[0, 1, 0]
    ok = wmap.designed
    assert (wmap.rho[ok] < 1).all() and (wmap.disk_alpha[ok] > 0.3).all()
    assert (wmap.delay_margin_s[ok] > 0.1).all() and (wmap.attenuation_db[ok] > 20).all()
    d = json.loads(json.dumps(wmap.as_dict()))
    assert d["n_designed"] == 2 and d["units"]["attenuation_db"] == "dB"
    assert d["poses"][0]["design_reason"] == "" and d["poses"][1]["attenuation_db"] is None
    assert "exceeds" in wmap.table()


def test_the_map_design_is_the_scenario_design_at_that_pose(wmap):
    """The recipe at (0.6, 22) through the runner (design_controller of the scenario at
    that pose) gives the same loop: the same spectral radius to rounding."""
    from dataclasses import replace

    from crane_lti.controllers.loops import feedback_loop
    from crane_lti.controllers.robustness import linear_form, spectral_radius
    from crane_lti.validation.runner import design_controller
    from crane_lti.validation.scenario_file import parse_scenario
    from crane_lti.validation.workspace import WORKSPACE_SCENARIO

    sc = replace(parse_scenario(WORKSPACE_SCENARIO), operating_point={"th2": 0.6, "s": 22.0})
    ctrl, lin = design_controller(sc)
    loop = feedback_loop(lin, linear_form(ctrl), delay=sc.loop_delay)
    assert spectral_radius(loop) == pytest.approx(wmap.rho[0, 1, 0], abs=1e-12)


def test_map_bad_input():
    from crane_lti.validation.workspace import WORKSPACE_SCENARIO, workspace_map

    locked = {**WORKSPACE_SCENARIO, "plant": {"model": "reduced_locked"}}
    with pytest.raises(ValueError, match="not 'reduced_locked'"):
        workspace_map([0.3], [22.0], scenario=locked)
    with pytest.raises(ValueError, match=r"n_omega must be an integer in \[50, 10000\]"):
        workspace_map([0.3], [22.0], n_omega=10)
    with pytest.raises(TypeError, match="scenario must be"):
        workspace_map([0.3], [22.0], scenario=3)
    m = workspace_map([0.3], [22.0], design=False)
    assert not m.designed.any() and m.reason[0, 0, 0].startswith("not designed")


def test_the_figure_draws_the_map_and_the_analysis(wmap, ws, tmp_path):
    import matplotlib.pyplot as plt

    from crane_lti.plotting.workspace import plot_workspace

    for data in (wmap.as_dict(), ws.as_dict(), json.loads(json.dumps(wmap.as_dict()))):
        fig = plot_workspace(data)
        ax1, ax2 = fig.axes[:2]
        assert ax1.get_xlabel() == "s [m]" and ax1.get_ylabel() == "th2 [rad]"
        fig.savefig(tmp_path / "w.png", dpi=40)
        plt.close(fig)
    # the hatched cells are the unstable poses of the analysis
    fig = plot_workspace(ws.as_dict())
    hatched = [p for p in fig.axes[0].patches if p.get_hatch()]
    assert len(hatched) == int(ws.unstable.sum())
    plt.close(fig)
    with pytest.raises(ValueError, match="mL_index must be in"):
        plot_workspace(ws.as_dict(), mL_index=1)
