"""simulate(): dependent vs reduced model, constraint forces, drift, energy, errors."""

import dataclasses
import inspect
import json
import re

import numpy as np
import pytest

from crane_lti.cases.scenarios import seed_initial_state, seed_inputs, seed_scenario_simulation
from crane_lti.errors import SimulationError
from crane_lti.models.dependent import DependentModel
from crane_lti.models.geometry import Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.report.results import seed_scenario_results
from crane_lti.simulation import LoopSpec, SimOptions, SimulationResult, simulate

T_EVAL = np.arange(0.0, 301.0, 1.0)
TIGHT = SimOptions(rtol=1e-11, atol=1e-11)


@pytest.fixture(scope="module")
def x0():
    return seed_initial_state()


@pytest.fixture(scope="module")
def dep_tight(x0):
    return simulate(DependentModel(), (0.0, 300.0), x0, seed_inputs(), t_eval=T_EVAL,
                    options=dataclasses.replace(TIGHT, input_dt=1e-3))


@pytest.fixture(scope="module")
def red_tight(x0):
    return simulate(CraneModel(), (0.0, 300.0), x0, seed_inputs(), t_eval=T_EVAL,
                    options=SimOptions(method="DOP853", rtol=1e-10, atol=1e-10))


@pytest.fixture(scope="module")
def dep_default():
    return seed_scenario_simulation()


@pytest.fixture(scope="module")
def dep_projection():
    return seed_scenario_simulation(options=SimOptions(stabilization="projection"))


def _rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.ptp(b))


def test_seed_initial_state_is_stable_rest_equilibrium(x0):
    from crane_lti.analysis.equilibria import make_equilibrium

    cm = CraneModel()
    assert np.all(x0[4:] == 0.0)
    eq = make_equilibrium(cm, x0[:4])
    assert eq.stable
    assert abs(x0[3] - 20.0) < 1.0
    assert np.allclose(x0[:2], [-0.008309, -0.057657], atol=1e-3)


def test_seed_initial_state_is_nearest_stable_equilibrium(x0):
    from crane_lti.analysis.equilibria import find_equilibria, nearest

    eq = nearest(find_equilibria(CraneModel()),
                 {"y1": -0.008309, "th1": -0.057657, "th2": -0.028829}, stable_only=True)
    assert np.allclose(eq.q, x0[:4], rtol=0, atol=1e-9)


@pytest.mark.slow
def test_reduced_and_dependent_agree(dep_tight, red_tight):
    for name in ("y1", "th1", "th2", "s"):
        assert _rel_err(dep_tight[name], red_tight[name]) < 2e-8, name  # measured 2.2e-9
    # the arm turns several times: th2 is unwrapped
    assert red_tight["th2"][-1] - red_tight["th2"][0] > 4 * np.pi
    assert np.all(np.abs(np.diff(dep_tight["th2"])) < np.pi)


@pytest.mark.slow
def test_multipliers_are_joint_forces(dep_tight, red_tight):
    """lambda_A from Newton-Euler on arm + rod + load along the reduced solution."""
    p = dep_tight.params
    kin = Kinematics(p)
    q, qd, qdd = red_tight.q, red_tight.qdot, red_tight.qddot
    names = ["CM2", "CM3", "P"]
    m = np.array([p.m2, p.m3, p.mL])
    acc = np.einsum("tpij,tj->tpi", kin.jacobians(q, names), qdd) + kin.biases(q, qd, names)
    pos = kin.positions(q, ["CM2", "B", "CM3", "P"])
    cable = pos[:, 0] - pos[:, 1]  # the cable pulls CM2 towards B
    force_on_arm_at_A = (np.einsum("p,tpi->ti", m, acc) + np.array([0.0, m.sum() * p.g])
                         + p.k1 * cable)
    lam_A = -force_on_arm_at_A  # lambda_A acts on the boat
    err = np.max(np.abs(dep_tight.lam[:, 1:3] - lam_A)) / np.max(np.abs(lam_A))
    assert err < 3e-8  # measured 3.2e-9
    # the boat does not move horizontally: lambda_x1 + lambda_Ax + cable force on boat = 0
    lam_x1 = -(lam_A[:, 0] + p.k1 * cable[:, 0])
    assert np.max(np.abs(dep_tight["lambda_x1"] - lam_x1)) < 3e-8 * np.max(np.abs(lam_A))
    # rod + load, normal to the sliding axis and moment about CM3
    th2 = q[:, 2]
    n2 = np.stack([-np.sin(th2), np.cos(th2)], axis=1)
    lam_n = np.einsum("ti,ti->t", p.m3 * acc[:, 1] + p.mL * acc[:, 2], n2) + (
        (p.m3 + p.mL) * p.g * np.cos(th2))
    assert np.max(np.abs(dep_tight["lambda_n"] - lam_n)) < 3e-8 * np.max(np.abs(lam_n))
    r = pos[:, 3] - pos[:, 2]
    f = p.mL * (acc[:, 2] + np.array([0.0, p.g]))
    lam_th = (p.J3 * qdd[:, 2] + r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0])
    assert np.max(np.abs(dep_tight["lambda_th"] - lam_th)) < 3e-8 * np.max(np.abs(lam_th))


@pytest.mark.slow
def test_constraint_drift_baumgarte_and_projection(dep_default, dep_projection, red_tight):
    base = dep_default.max_abs_h
    proj = dep_projection.max_abs_h
    print(f"max |h|: Baumgarte {base:.3e}, projection {proj:.3e}")
    assert proj < 1e-10
    assert base < 4e-8  # measured 4.0e-9 at rtol = atol = 1e-8
    assert dep_projection.stats["stabilization"] == "projection"
    # both options solve the same problem
    for name in ("y1", "th1", "th2", "s"):
        assert _rel_err(dep_default[name], red_tight[name]) < 1e-6  # measured 4.5e-8
        assert _rel_err(dep_projection[name], red_tight[name]) < 1e-6


@pytest.mark.slow
def test_compare_stabilizations(x0):
    from crane_lti.cases.scenarios import compare_stabilizations

    table = compare_stabilizations(DependentModel(), (0.0, 100.0), x0, seed_inputs(),
                                   t_eval=np.arange(0.0, 101.0))
    assert set(table) == {"baumgarte", "projection", "none"}
    for row in table.values():
        print({k: v for k, v in row.items() if k != "result"})
    assert table["projection"]["max_abs_h"] < 1e-10
    # without any stabilization the drift is largest
    assert table["none"]["max_abs_h"] > table["baumgarte"]["max_abs_h"]
    assert table["none"]["max_abs_h"] > table["projection"]["max_abs_h"]


def test_energy_conserved_without_dampers_and_inputs(x0):
    p = DependentModel().params.replace(dw=0.0, dt=0.0, d=0.0)
    dm = DependentModel(p)
    x = seed_initial_state(p)
    x[:4] += [0.5, 0.05, 0.5, 1.0]
    res = simulate(dm, (0.0, 300.0), x, None, t_eval=np.arange(0.0, 300.5, 0.5), options=TIGHT)
    X = np.concatenate([res.q, res.qdot], axis=1)
    E = dm.energy(X)
    T = dm.kinetic_energy(X)
    drift = np.max(np.abs(E - E[0]))
    print(f"energy drift: {drift / abs(E[0]):.2e} of |E0|, {drift / T.max():.2e} of max T")
    assert T.max() > 1e6  # it moves
    assert drift / abs(E[0]) < 1e-8
    assert drift / T.max() < 4e-9  # measured 3.5e-10


def test_locked_reduced_model_and_names(x0):
    cm = CraneModel(lock_s=20.0)
    xl = np.array([x0[0], x0[1], x0[2], 0, 0, 0])
    res = simulate(cm, (0.0, 20.0), xl, seed_inputs(), t_eval=np.arange(0.0, 21.0))
    assert res.coords == ("y1", "th1", "th2")
    assert np.all(res["s"] == 20.0) and np.all(res["s_dot"] == 0.0)
    assert res.lam is None and np.isnan(res.max_abs_h)
    with pytest.raises(ValueError, match="unknown signal"):
        res["lambda_Ax"]


def test_closed_loop_inputs_agree_between_models(x0):
    """A PD controller on th2 and s closes the loop around both models."""
    ref = x0[:4] + [0.0, 0.0, 0.3, 1.0]

    def controller(t, x):
        e = x[:4] - ref
        return np.array([0.0, 0.0, -2e8 * e[2] - 3e8 * x[6], -5e6 * e[3] - 2e6 * x[7]])

    te = np.linspace(0.0, 30.0, 31)
    a = simulate(DependentModel(), (0.0, 30.0), x0, controller, t_eval=te,
                 options=SimOptions(rtol=1e-10, atol=1e-10))
    b = simulate(CraneModel(), (0.0, 30.0), x0, controller, t_eval=te,
                 options=SimOptions(rtol=1e-10, atol=1e-10))
    assert a.stats["method"] == "RK45"
    for name in ("y1", "th1", "th2", "s"):
        assert _rel_err(a[name], b[name]) < 1e-6
    # the loop acts (a PD without gravity compensation leaves an offset)
    assert abs(a["th2"][-1] - ref[2]) < 0.5 * abs(a["th2"][0] - ref[2])
    # the inputs recorded are those the controller gave at the recorded states
    assert np.allclose(a.u, [controller(t, r) for t, r in zip(a.t, a.reduced, strict=True)])


def test_scipy_methods_and_compiled_agree(x0):
    dm = DependentModel()
    te = np.linspace(0.0, 20.0, 21)
    base = simulate(dm, (0.0, 20.0), x0, seed_inputs(), t_eval=te,
                    options=SimOptions(rtol=1e-10, atol=1e-10, input_dt=1e-3))
    assert base.stats["method"] == "dop853"  # "auto" on an open-loop dependent model
    for method in ("RK45", "DOP853", "Radau"):
        r = simulate(dm, (0.0, 20.0), x0, seed_inputs(), t_eval=te,
                     options=SimOptions(method=method, rtol=1e-9, atol=1e-9))
        assert r.stats["method"] == method
        for name in ("y1", "th1", "th2", "s"):
            assert _rel_err(r[name], base[name]) < 1e-5, (method, name)


def test_default_output_is_every_step(x0):
    res = simulate(DependentModel(), (0.0, 5.0), x0, seed_inputs())
    assert res.t[0] == 0.0 and res.t[-1] == 5.0
    assert res.t.size == res.stats["nsteps"] + 1


def test_result_contents_and_stats(dep_default):
    r = dep_default
    assert isinstance(r, SimulationResult)
    assert r.q.shape == (301, 9) and r.lam.shape == (301, 5) and r.h.shape == (301, 5)
    for key in ("nfev", "nsteps", "nrejected", "wall_time_s", "method", "rtol", "atol"):
        assert key in r.stats
    assert r.stats["nfev"] > 6 * r.stats["nsteps"]
    # inputs applied equal the scenario's inputs (sampled and interpolated)
    assert np.allclose(r.u, seed_inputs()(r.t), rtol=0, atol=1e-6 * 1e8)
    # named signals
    assert np.array_equal(r["x2"], r.q[:, 3])
    assert np.array_equal(r["lambda_n"], r.lam[:, 4])
    assert np.array_equal(r["h3"], r.h[:, 2])
    assert np.allclose(r["xP"], Kinematics(r.params).positions(r.reduced[:, :4], ["P"])[:, 0, 0])


def test_save_npz_and_csv(dep_default, tmp_path):
    r = dep_default
    f = r.save(tmp_path / "sim.npz")
    data = np.load(f)
    assert np.array_equal(data["th2"], r["th2"])
    assert np.array_equal(data["lambda_Ax"], r["lambda_Ax"])
    assert int(data["stats_nfev"]) == r.stats["nfev"]
    g = r.save(tmp_path / "sim.csv")
    arr = np.genfromtxt(g, delimiter=",", names=True)
    assert np.allclose(arr["s"], r["s"], rtol=1e-15) and np.allclose(arr["t"], r.t)
    with pytest.raises(ValueError, match=r"\.npz or \.csv"):
        r.save(tmp_path / "sim.txt")


@pytest.mark.slow
def test_plots(dep_default, red_tight):
    import matplotlib

    matplotlib.use("Agg")
    from crane_lti.plotting.simulation import plot_coordinates, plot_seed_figures

    figs = plot_seed_figures(dep_default)
    assert len(figs) == 3
    assert len(figs[0].axes) >= 3 and len(figs[1].axes) >= 1
    fig = plot_coordinates(red_tight, overlay=dep_default)
    assert len(fig.axes) == 4
    with pytest.raises(ValueError, match="multipliers"):
        red_tight.plot("multipliers")


def test_seed_scenario_results_dict():
    d = seed_scenario_results()
    assert list(d) == ["t", "y1", "th1", "th2", "s", "xP", "yP", "lambda", "h_norm_max",
                       "rhs_evals", "wall_time_s"]
    assert d["t"] == list(np.arange(0.0, 301.0, 1.0))
    assert len(d["lambda"]) == 5 and all(len(v) == 301 for v in d["lambda"])
    assert d["h_norm_max"] < 5e-8 and d["rhs_evals"] > 0  # measured 4.8e-9
    json.dumps(d)


# ------------------------------------------------------------------------ errors
def test_inconsistent_initial_state_rejected_or_projected(x0):
    dm = DependentModel()
    xd = dm.from_reduced(x0[:4], x0[4:])
    bad = xd.copy()
    bad[3] += 1e-3
    with pytest.raises(ValueError, match="project_initial"):
        simulate(dm, (0.0, 1.0), bad)
    res = simulate(dm, (0.0, 1.0), bad, options=SimOptions(project_initial=True))
    assert np.max(np.abs(dm.constraints(res.q[0]))) < 1e-12
    with pytest.raises(ValueError, match=r"x0 must have shape \(8,\)"):
        simulate(dm, (0.0, 1.0), np.zeros(9))
    with pytest.raises(ValueError, match=r"x0 must have shape \(8,\)"):
        simulate(CraneModel(), (0.0, 1.0), np.zeros(6))


def test_bad_arguments(x0):
    dm = DependentModel()
    with pytest.raises(ValueError, match="non-finite"):
        simulate(dm, (0.0, 1.0), x0, lambda t: np.where(np.asarray(t)[..., None] > 0.5, np.nan, 0)
                 * np.ones(4))
    with pytest.raises(ValueError, match="non-finite"):
        simulate(dm, (0.0, 1.0), x0, lambda t, x: np.full(4, np.inf))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        simulate(dm, (0.0, 1.0), x0, lambda t: np.zeros(3))
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        simulate(dm, (0.0, 1.0), x0, np.zeros(5))
    with pytest.raises(ValueError, match="unknown input name"):
        simulate(dm, (0.0, 1.0), x0, {"Fw3": 1.0})
    with pytest.raises(ValueError, match="unknown method"):
        simulate(dm, (0.0, 1.0), x0, options=SimOptions(method="euler"))
    with pytest.raises(ValueError, match="unknown stabilization"):
        simulate(dm, (0.0, 1.0), x0, options=SimOptions(stabilization="penalty"))
    with pytest.raises(TypeError, match="tolerance"):
        simulate(dm, (0.0, 1.0), x0, tolerance=1e-6)
    with pytest.raises(ValueError, match="rtol"):
        simulate(dm, (0.0, 1.0), x0, options=SimOptions(rtol=0.0))
    with pytest.raises(ValueError, match="t_span"):
        simulate(dm, (1.0, 0.0), x0)
    with pytest.raises(ValueError, match="t_eval"):
        simulate(dm, (0.0, 1.0), x0, t_eval=[0.0, 2.0])
    with pytest.raises(ValueError, match="closed-loop"):
        simulate(dm, (0.0, 1.0), x0, lambda t, x: np.zeros(4), options=SimOptions(method="dopri5"))
    with pytest.raises(ValueError, match="stabilization='projection' needs method='dopri5'"):
        simulate(dm, (0.0, 1.0), x0, options=SimOptions(method="RK45", stabilization="projection"))
    with pytest.raises(TypeError, match="model must be"):
        simulate("crane", (0.0, 1.0), x0)


#: The 22 former keywords of simulate and where each lives now.
FORMER = {**dict.fromkeys(("method", "rtol", "atol", "max_step", "first_step", "stabilization",
                           "alpha", "beta", "project_initial", "consistency_tol",
                           "projection_tol", "input_dt", "max_steps", "envelope",
                           "max_wall_time_s"), "options=SimOptions"),
          **dict.fromkeys(("saturation", "feedback", "sensors", "actuators", "delay", "seed",
                           "u_initial"), "loop=LoopSpec")}


@pytest.mark.parametrize("name", sorted(FORMER))
def test_a_former_keyword_names_its_new_place(name, x0):
    assert len(FORMER) == 22
    text = f"simulate() got the keyword {name}: pass {FORMER[name]}({name}=...)"
    with pytest.raises(TypeError, match=re.escape(text)):
        simulate(DependentModel(), (0.0, 1.0), x0, **{name: None})


def test_the_groups_hold_the_former_keywords():
    from dataclasses import fields

    grouped = {f.name: "options=SimOptions" for f in fields(SimOptions) if not f.kw_only}
    grouped |= {f.name: "loop=LoopSpec" for f in fields(LoopSpec)}
    added = {"update_budget_s": "loop=LoopSpec"}  # fields newer than the keywords
    assert grouped == FORMER | added
    assert set(inspect.signature(simulate).parameters) == {
        "model", "t_span", "x0", "inputs", "controller", "t_eval", "loop", "options",
        "kwargs"}
    with pytest.raises(TypeError, match="unexpected keyword argument 'tolerance'.*"
                                        "the keyword rtol: pass options"):
        simulate(DependentModel(), (0.0, 1.0), seed_initial_state(), tolerance=1, rtol=1)


def test_options_and_loop_are_checked_frozen_values():
    o = SimOptions(rtol=1e-9, atol=[1e-8] * 18, max_steps=np.int64(5))
    assert o.atol == (1e-8,) * 18 and type(o.max_steps) is int
    assert dataclasses.replace(o, method="RK45").rtol == 1e-9
    assert SimOptions() == SimOptions() and hash(SimOptions()) == hash(SimOptions())
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.rtol = 1.0
    with pytest.raises(ValueError, match="rtol"):
        dataclasses.replace(o, rtol=-1.0)
    with pytest.raises(ValueError, match="atol must be a number > 0 or 18 of them"):
        simulate(DependentModel(), (0.0, 1.0), seed_initial_state(),
                 options=SimOptions(atol=[1e-8] * 8))
    for bad, err in ((dict(atol=True), TypeError), (dict(atol=0.0), ValueError),
                     (dict(max_steps=0), ValueError), (dict(envelope={}), TypeError),
                     (dict(project_initial=1), TypeError), (dict(input_dt=0.0), ValueError)):
        with pytest.raises(err, match=next(iter(bad))):
            SimOptions(**bad)
    loop = LoopSpec(u_initial=np.array([1.0, 2.0]), seed=np.int64(3))
    assert loop.u_initial == (1.0, 2.0) and loop.seed == 3 and loop.sampled_only == [
        "seed", "u_initial"]
    for bad, err in ((dict(saturation=[1.0]), TypeError), (dict(feedback="yes"), TypeError),
                     (dict(sensors="xP"), TypeError), (dict(actuators=("M",)), TypeError),
                     (dict(delay=6), ValueError), (dict(seed=-1), TypeError),
                     (dict(u_initial=[np.nan]), ValueError)):
        with pytest.raises(err, match=next(iter(bad))):
            LoopSpec(**bad)
    with pytest.raises(TypeError, match="options must be a SimOptions"):
        simulate(DependentModel(), (0.0, 1.0), seed_initial_state(), options={"rtol": 1e-6})
    with pytest.raises(TypeError, match="loop must be a LoopSpec"):
        simulate(DependentModel(), (0.0, 1.0), seed_initial_state(), loop=SimOptions())


def test_dict_inputs_equal_callable(x0):
    dm = DependentModel()
    te = np.linspace(0.0, 10.0, 11)
    u = seed_inputs()
    a = simulate(dm, (0.0, 10.0), x0, u, t_eval=te)
    b = simulate(dm, (0.0, 10.0), x0, {"Fw1": lambda t: u(t)[..., 0], "Fw2": lambda t: u(t)[..., 1],
                                       "M": lambda t: u(t)[..., 2], "F": lambda t: u(t)[..., 3]},
                 t_eval=te)
    assert np.array_equal(a.q, b.q)
    # a callable of scalar t only (not vectorized) still works, sampled one t at a time
    c = simulate(dm, (0.0, 10.0), x0, lambda t: [float(v) for v in u(float(t))], t_eval=te)
    # scalar vs SIMD sin: inputs equal to the last bits; a last-bit change can shift the
    # adaptive step sequence (seen on OpenBLAS's Haswell kernel: 1.5e-9 m), so the runs
    # agree to the integration error (rtol = 1e-8: about 1e-8 of each range), not bit for bit
    span = np.ptp(a.q, axis=0).max()
    assert np.max(np.abs(a.q - c.q)) < 1e-7 * span, np.max(np.abs(a.q - c.q)) / span
    # constant inputs
    d = simulate(dm, (0.0, 10.0), x0, [0.0, 0.0, 1e7, 1e6], t_eval=te)
    assert np.all(d.u == [0.0, 0.0, 1e7, 1e6])


def test_solver_failure_raises_with_time_reached(x0):
    with pytest.raises(SimulationError, match=r"failed at t = .*maximum number of steps") as e:
        simulate(DependentModel(), (0.0, 300.0), x0, seed_inputs(),
                 options=SimOptions(max_steps=50))
    assert 0.0 < e.value.t_reached < 300.0


def test_blow_up_raises_not_truncated(x0):
    with pytest.raises(SimulationError, match="(failed|diverged) at t =") as e:
        simulate(DependentModel(), (0.0, 10.0), x0, [0.0, 0.0, 1e300, 0.0])
    assert np.isfinite(e.value.t_reached) and e.value.partial.stats.nsteps < 100


def test_every_output_time_reached(x0):
    te = np.array([0.0, 0.1, 0.2, 0.1 + 0.2])
    res = simulate(DependentModel(), (0.0, 0.1 + 0.2), x0, seed_inputs(), t_eval=te)
    assert np.array_equal(res.t, te)
    res = simulate(DependentModel(), (0.0, 0.3), x0, seed_inputs(), t_eval=np.linspace(0, 0.3, 7),
                   options=SimOptions(stabilization="projection"))
    assert res.t.size == 7 and res.max_abs_h < 1e-12


def test_default_method_error_as_documented():
    """docs/simulation.md's table of the default method: auto is DOP853 at 1e-8; the
    error on this machine's BLAS kernel lies in the quoted range across kernels (within
    a factor 1.5: DOP853's step sequence, and so its error, moves with the kernel's
    summation order), DOP853 at 1e-8 errs less than DP5 at 1e-8, and the drifts (the
    same on every kernel tried) and evaluation counts hold to 15 % and 2 %."""
    import re
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "simulation.md").read_text()
    dm = DependentModel()
    x0, u, te = seed_initial_state(), seed_inputs(), np.arange(0.0, 301.0)
    tight = simulate(dm, (0.0, 300.0), x0, u, t_eval=te,
                     options=SimOptions(method="dop853", rtol=1e-11, atol=1e-11))
    ref = tight.reduced[:, :4]
    scale = np.ptp(ref, axis=0)
    rows = {"DP5, 1e-8": ("dopri5", 1e-8), "**DOP853, 1e-8": ("auto", None),
            "DOP853, 1e-7": ("dop853", 1e-7)}
    num = r"([0-9.]+e-[0-9]+)"
    errors = {}
    for label, (method, tol) in rows.items():
        kw = {} if tol is None else dict(rtol=tol, atol=tol)
        r = simulate(dm, (0.0, 300.0), x0, u, t_eval=te, options=SimOptions(method=method, **kw))
        err = float(np.max(np.abs(r.reduced[:, :4] - ref) / scale))
        errors[label] = err
        m = re.search(re.escape(label) + r"[^|]*\| " + num + r"(?: to " + num + r")? \| "
                      + num + r" \| ([0-9,]+) \|", doc)
        assert m, f"row {label!r} missing in docs/simulation.md"
        lo, hi = float(m[1]), float(m[2] or m[1])
        q_drift, q_nfev = float(m[3]), int(m[4].replace(",", ""))
        assert lo / 1.5 <= err <= 1.5 * hi, (label, err, lo, hi)
        assert abs(r.max_abs_h - q_drift) < 0.15 * q_drift, (label, r.max_abs_h, q_drift)
        assert abs(r.stats.nfev - q_nfev) < 0.02 * q_nfev, (label, r.stats.nfev, q_nfev)
        if method == "auto":
            assert r.stats.method == "dop853" and r.stats.rtol == 1e-8
    assert errors["**DOP853, 1e-8"] < errors["DP5, 1e-8"], errors
