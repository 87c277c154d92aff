"""run_closed_loop: the wiring of one validation run, and reproducibility by seed."""

import concurrent.futures
import pickle

import numpy as np
import pytest

from crane_lti.controllers.files import controller_to_dict
from crane_lti.models.geometry import Kinematics
from crane_lti.models.nonlinear import CraneModel
from crane_lti.models.waves import jonswap_sea
from crane_lti.simulation import LoopSpec, SimOptions, simulate
from crane_lti.validation import run_monte_carlo, spawn_seeds
from crane_lti.validation.metrics import attenuation_db, compute_metrics
from crane_lti.validation.runner import (
    RunSpec,
    design_controller,
    noise_seed,
    operating_point,
    run_closed_loop,
)
from crane_lti.validation.scenario_file import parse_scenario

# a short scenario on the reduced model (scipy per sample: no compilation in workers)
SHORT = {
    "duration": 8.0,
    "plant": {"model": "reduced"},
    "controller": {"recipe": "compensator"},
    "waves": {"kind": "jonswap", "Hs": 2.0, "Tp": 10.0, "n_components": 60},
}


@pytest.fixture(scope="module")
def short():
    return parse_scenario(SHORT)


@pytest.fixture(scope="module")
def spec(short):
    ctrl, lin = design_controller(short)
    return RunSpec(short, controller_to_dict(ctrl, plant=lin))


def test_operating_point_is_the_trim(short):
    op = operating_point(short)
    assert op.q[2] == pytest.approx(0.3, abs=1e-12) and op.q[3] == pytest.approx(22.0)
    np.testing.assert_array_equal(op.u[:2], [0.0, 0.0])  # a sea has zero mean force
    np.testing.assert_allclose(op.P_ref, Kinematics(short.params).positions(op.q, ["P"])[0])
    # the report's forces: trimmed at their mean 5e7 N each
    rep = operating_point(parse_scenario({**SHORT, "waves": {"kind": "report"}}))
    np.testing.assert_array_equal(rep.u[:2], [5e7, 5e7])


def test_run_matches_an_independent_simulation(short, spec):
    """The run's numbers from simulate + compute_metrics called directly."""
    seed = 77
    out = run_closed_loop(spec, seed)
    op = operating_point(short)
    model = CraneModel(short.params)
    sea = jonswap_sea(2.0, 10.0, 3.3, seed=seed, n_components=60)
    assert out["wave_seed"] == seed and out["noise_seed"] == noise_seed(seed) != seed
    ctrl, _ = design_controller(short)
    waves = short.waves.build(short.params, q_ref=op.q, seed=seed)
    np.testing.assert_array_equal(waves.sea.phases, sea.phases)
    x0 = np.concatenate([op.q, np.zeros(4)])
    res = simulate(model, (0.0, 8.0), x0, waves, controller=ctrl,
                   loop=LoopSpec(sensors=short.sensors, actuators=short.actuators.actuators,
                                 seed=noise_seed(seed), u_initial=op.u[2:]))
    # open loop: M, F held at the trim, the waves as plain inputs (no controller at all)
    def u_open(t):
        F = waves.forces(t)
        return np.concatenate([F, op.u[2:]]) if np.ndim(t) == 0 else np.column_stack(
            [F, np.broadcast_to(op.u[2:], (np.size(t), 2))])

    ol = simulate(model, (0.0, 8.0), x0, u_open, t_eval=res.t, loop=LoopSpec(feedback=False),
                  options=SimOptions(rtol=1e-10, atol=1e-10))
    m_open = compute_metrics(ol.t, ol["xP"], ol["yP"], op.P_ref)
    m = compute_metrics(res.t, res["xP"], res["yP"], op.P_ref, M=res["M_applied"],
                        F=res["F_applied"], open_loop=m_open)
    assert out["rms_ref"] == pytest.approx(m.rms_ref, rel=1e-12)
    assert out["peak_M"] == pytest.approx(m.peak_M, rel=1e-12)
    assert out["rms_open"] == pytest.approx(m_open.rms_mean, rel=1e-5)
    assert out["attenuation_db"] == pytest.approx(
        attenuation_db(out["rms_open"], out["rms_ref"]), rel=1e-12)
    assert out["attenuation_db"] == pytest.approx(m.attenuation_db, abs=1e-4)
    assert out["saturated_fraction"] == 0.0 and out["max_h"] is None


def test_same_seed_same_numbers_designed_here_or_in_the_run(short, spec):
    a = run_closed_loop(spec, 5)
    b = run_closed_loop(RunSpec(short), 5)  # the run designs it (cached per process)
    c = run_closed_loop(RunSpec(short), 6)
    assert a == b
    assert c["rms_ref"] != a["rms_ref"] and c["wave_seed"] == 6
    assert pickle.loads(pickle.dumps(spec)).scenario.to_dict() == short.to_dict()


@pytest.mark.slow
def test_series_of_one_seed(spec, short):
    s = RunSpec(short, spec.controller, series_seed=9)
    out = run_closed_loop(s, 9)
    ser = out.pop("series")
    assert out == run_closed_loop(spec, 9)
    assert ser["t"].shape == ser["xP"].shape == ser["xP_open"].shape
    assert ser["forces"].shape == (ser["t"].size, 2) and ser["elevation"].shape[1] == 2
    assert set(ser["applied"]) == {"M", "F"} and ser["limits"] == {"M": 2e8, "F": 3e7}
    assert "series" not in run_closed_loop(s, 10)


@pytest.mark.xdist_group("dask")
@pytest.mark.slow
def test_monte_carlo_is_the_same_on_1_and_2_processes_and_dask(spec):
    n = 3
    with concurrent.futures.ProcessPoolExecutor(1) as ex:
        one = run_monte_carlo(run_closed_loop, spec, n, 11, executor=ex, progress=False)
    with concurrent.futures.ProcessPoolExecutor(2) as ex:
        two = run_monte_carlo(run_closed_loop, spec, n, 11, executor=ex, progress=False)
    # exact by construction on one machine: every worker rebuilds the controller from
    # the same dictionary and runs the same BLAS kernel (1 or 2 OpenBLAS threads give
    # the same bits at these sizes); across machines the runs differ in the last digits
    assert one.runs == two.runs
    assert [r["wave_seed"] for r in one.runs] == list(spawn_seeds(11, n))
    assert len({r["rms_ref"] for r in one.runs}) == n
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dask = run_monte_carlo(run_closed_loop, spec, n, 11, executor=client, progress=False)
    assert dask.runs == one.runs
