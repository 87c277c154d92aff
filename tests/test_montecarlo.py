"""Monte Carlo: identical per-run results whatever the executor and the number of workers."""

import concurrent.futures
from pathlib import Path

import numpy as np
import pytest

from crane_lti.models.waves import jonswap_sea
from crane_lti.validation import MonteCarloError, WorkerPool
from crane_lti.validation.montecarlo import (
    MonteCarloResult,
    open_executor,
    run_monte_carlo,
    sea_statistics,
    spawn_seeds,
)

SPEC = {"Hs": 2.0, "Tp": 10.0, "duration": 600.0, "n_components": 100}


def _same(a: MonteCarloResult, b: MonteCarloResult) -> None:
    assert a.seeds == b.seeds
    assert a.runs == b.runs  # exact equality of every number


@pytest.fixture(scope="module")
def serial_reference():
    seeds = spawn_seeds(2024, 8)
    return [sea_statistics(SPEC, s) for s in seeds]


def test_seeds_are_spawned_children():
    seeds = spawn_seeds(5, 4)
    children = np.random.SeedSequence(5).spawn(4)
    assert seeds == tuple(int(c.generate_state(1, np.uint64)[0]) for c in children)
    assert len(set(seeds)) == 4
    # a realization made from the child equals the one made from the recorded integer
    sea_child = jonswap_sea(2.0, 10.0, seed=children[2])
    np.testing.assert_array_equal(sea_child.phases, jonswap_sea(2.0, 10.0, seed=seeds[2]).phases)


def test_process_pool_1_and_2_workers_identical(serial_reference):
    one = run_monte_carlo(sea_statistics, SPEC, 8, 2024, workers=1, progress=False)
    two = run_monte_carlo(sea_statistics, SPEC, 8, 2024, workers=2, progress=False)
    _same(one, two)
    for row, ref in zip(one.runs, serial_reference, strict=True):
        assert {k: row[k] for k in ref} == ref
    # the statistic is meaningful: Hm0 of 10-min records scatter around Hs
    agg = one.aggregate()
    assert abs(agg["hm0"]["mean"] - 2.0) < 0.25
    assert agg["hm0"]["std"] > 0
    table = one.table()
    assert set(table) == {"run", "seed", "hm0", "max_eta", "min_eta", "zero_crossing_period"}
    np.testing.assert_array_equal(table["run"], np.arange(8))
    d = one.to_dict()
    assert d["n_runs"] == 8 and d["seeds"] == list(one.seeds)
    assert d["n_completed"] == 8 and d["n_failed"] == 0 and d["failures"] == []
    assert all(a["n"] == 8 and set(a) == {"n", "mean", "std", "min", "max"}
               for a in agg.values())  # nothing left out, nothing flagged


def test_passed_executor_thread_pool_identical(serial_reference):
    with concurrent.futures.ThreadPoolExecutor(max_workers=3) as ex:
        res = run_monte_carlo(sea_statistics, SPEC, 8, 2024, executor=ex, progress=False)
    for row, ref in zip(res.runs, serial_reference, strict=True):
        assert {k: row[k] for k in ref} == ref


@pytest.mark.xdist_group("dask")
@pytest.mark.slow
def test_dask_local_cluster_identical(serial_reference):
    distributed = pytest.importorskip("distributed")
    with open_executor("dask", workers=2) as client:
        assert isinstance(client, distributed.Client)
        assert len(client.scheduler_info()["workers"]) == 2
        res = run_monte_carlo(sea_statistics, SPEC, 8, 2024, executor=client, progress=False)
    for row, ref in zip(res.runs, serial_reference, strict=True):
        assert {k: row[k] for k in ref} == ref


def test_open_executor_process_pool(serial_reference):
    with open_executor("process", workers=2) as pool:
        assert isinstance(pool, WorkerPool) and len(pool.pids()) == 2
        res = run_monte_carlo(sea_statistics, SPEC, 8, 2024, executor=pool, progress=False)
    assert [{k: r[k] for k in serial_reference[0]} for r in res.runs] == serial_reference
    # a plain process pool too (its workers are made to end with this process)
    with concurrent.futures.ProcessPoolExecutor(2) as pool:
        res = run_monte_carlo(sea_statistics, SPEC, 8, 2024, executor=pool, progress=False)
    assert [{k: r[k] for k in serial_reference[0]} for r in res.runs] == serial_reference
    with pytest.raises(ValueError, match="kind"):
        with open_executor("slurm"):
            pass
    with pytest.raises(ValueError, match="address"):
        with open_executor("process", address="tcp://x:1"):
            pass


def test_monte_carlo_bad_input():
    with pytest.raises(ValueError, match="n_runs"):
        run_monte_carlo(sea_statistics, SPEC, 0, 1)
    with pytest.raises(ValueError, match="seed"):
        run_monte_carlo(sea_statistics, SPEC, 2, -1)
    with pytest.raises(TypeError, match="executor"):
        run_monte_carlo(sea_statistics, SPEC, 2, 1, executor=object())
    with pytest.raises(TypeError, match="run_one"):
        run_monte_carlo(3, SPEC, 2, 1)
    with pytest.raises(ValueError, match="workers"):
        with concurrent.futures.ThreadPoolExecutor(1) as ex:
            run_monte_carlo(sea_statistics, SPEC, 2, 1, executor=ex, workers=2)
    with pytest.raises(MonteCarloError, match="TypeError: run_one must return a dict"):
        with concurrent.futures.ThreadPoolExecutor(1) as ex:
            run_monte_carlo(_not_a_dict, SPEC, 2, 1, executor=ex, progress=False)
    # a failing run is not swallowed: every run failing raises, naming runs and error
    with pytest.raises(MonteCarloError, match=r"no run finished: 2 of 2 runs failed: run 0 "
                                              r"\(seed \d+\): error: KeyError: 'Hs'") as info:
        with concurrent.futures.ThreadPoolExecutor(1) as ex:
            run_monte_carlo(sea_statistics, {}, 2, 1, executor=ex, progress=False)
    assert [f.run for f in info.value.result.failures] == [0, 1]
    with pytest.raises(ValueError, match="run_timeout_s must be > 0"):
        run_monte_carlo(sea_statistics, SPEC, 2, 1, run_timeout_s=0.0)
    with pytest.raises(ValueError, match="journal: .* is a folder"):
        run_monte_carlo(sea_statistics, SPEC, 2, 1, journal=Path(__file__).parent)


def _not_a_dict(spec, seed):
    return [seed]


def test_progress_bar_counts_completed_runs(monkeypatch):
    import crane_lti.validation.montecarlo as mc

    calls = {}

    class Recorder:
        def __init__(self, total, desc, unit, disable):
            calls.update(total=total, disable=disable, n=0, closed=False)

        def update(self, n):
            calls["n"] += n

        def close(self):
            calls["closed"] = True

    monkeypatch.setattr(mc, "tqdm", Recorder)
    with concurrent.futures.ThreadPoolExecutor(2) as ex:
        run_monte_carlo(sea_statistics, SPEC, 5, 3, executor=ex)
    assert calls == {"total": 5, "disable": False, "n": 5, "closed": True}
