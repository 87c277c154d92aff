"""Monte Carlo: N runs with seeds spawned from one SeedSequence, on any executor.

``run_monte_carlo(run_one, spec, n_runs, seed)`` spawns ``n_runs`` children of
``numpy.random.SeedSequence(seed)``, reduces each to one integer (``generate_state``; the
integer is what a run and its results record, so a single realization can be made again
alone), and calls ``run_one(spec, seed_i) -> dict`` for each, on

* a :class:`concurrent.futures.ProcessPoolExecutor` of ``workers`` processes (default),
* any :class:`concurrent.futures.Executor` passed in, or
* a :class:`dask.distributed.Client` passed in (``client.submit`` and
  ``distributed.as_completed``: dask futures do not work with
  :func:`concurrent.futures.as_completed`).

A tqdm progress bar counts completed runs. Results are ordered by run index, so the same
seed gives the same per-run table whatever the executor and the number of workers.
``run_one`` must be a picklable top-level callable (importable by the workers).
"""

from __future__ import annotations

import concurrent.futures
import math
import numbers
import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from crane_lti.checks import as_bool, as_float, as_int
from crane_lti.models.waves import jonswap_sea

__all__ = [
    "MonteCarloResult",
    "open_executor",
    "run_monte_carlo",
    "sea_statistics",
    "spawn_seeds",
]


def spawn_seeds(seed: int, n_runs: int) -> tuple[int, ...]:
    """Integer seeds of ``n_runs`` children spawned from ``SeedSequence(seed)``.

    Parameters
    ----------
    seed : int
        Root seed (>= 0).
    n_runs : int
        Number of children (>= 1).

    Returns
    -------
    tuple of int
        One 64-bit integer per child (``child.generate_state(1, numpy.uint64)``).
    """
    seed = as_int(seed, "seed", low=0)
    n_runs = as_int(n_runs, "n_runs", low=1)
    children = np.random.SeedSequence(seed).spawn(n_runs)
    return tuple(int(c.generate_state(1, np.uint64)[0]) for c in children)


def _is_dask_client(obj) -> bool:
    return type(obj).__module__.startswith("distributed") and hasattr(obj, "gather")


@dataclass(frozen=True)
class MonteCarloResult:
    """Per-run results and their aggregate.

    Attributes
    ----------
    seed : int
        Root seed of the SeedSequence.
    seeds : tuple of int
        Seed of each run, in run order.
    runs : tuple of dict
        Each run's dictionary (with ``run`` index and ``seed`` added), in run order.
    """

    seed: int
    seeds: tuple[int, ...]
    runs: tuple[dict, ...]

    @property
    def columns(self) -> tuple[str, ...]:
        """Keys whose values are real numbers in every run (the table's columns); seeds
        (``seed`` and keys ending in ``_seed``) are identifiers, not columns."""
        keys = [k for k in self.runs[0] if k not in ("run", "seed") and not k.endswith("_seed")]
        return tuple(
            k
            for k in keys
            if all(
                isinstance(r.get(k), numbers.Real) and not isinstance(r.get(k), str)
                for r in self.runs
            )
        )

    def table(self) -> dict[str, np.ndarray]:
        """The per-run table: ``run``, ``seed`` and every numeric column, as arrays."""
        out = {
            "run": np.array([r["run"] for r in self.runs]),
            "seed": np.array([r["seed"] for r in self.runs], dtype=np.uint64),
        }
        for k in self.columns:
            out[k] = np.array([float(r[k]) for r in self.runs])
        return out

    def aggregate(self) -> dict[str, dict[str, float]]:
        """Mean, standard deviation (ddof 1; 0 for one run), min and max of each column."""
        agg = {}
        for k in self.columns:
            v = np.array([float(r[k]) for r in self.runs])
            agg[k] = {
                "mean": float(np.mean(v)),
                "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                "min": float(np.min(v)),
                "max": float(np.max(v)),
            }
        return agg

    def to_dict(self) -> dict:
        """Seeds, per-run dictionaries and the aggregate, for a results file."""
        return {
            "seed": self.seed,
            "n_runs": len(self.runs),
            "seeds": list(self.seeds),
            "runs": [dict(r) for r in self.runs],
            "aggregate": self.aggregate(),
        }


def _collect(futures_by_index, as_completed, bar) -> dict[int, dict]:
    index = {f: i for i, f in futures_by_index.items()}
    done: dict[int, dict] = {}
    for fut in as_completed(list(futures_by_index.values())):
        done[index[fut]] = fut.result()
        bar.update(1)
    return done


def run_monte_carlo(
    run_one: Callable[[object, int], Mapping],
    spec,
    n_runs: int,
    seed: int,
    *,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
) -> MonteCarloResult:
    """Run ``run_one(spec, seed_i)`` for ``n_runs`` spawned seeds on an executor.

    Parameters
    ----------
    run_one : callable
        Picklable top-level function ``(spec, seed) -> dict`` (string keys).
    spec : object
        Picklable description of the run, passed unchanged to every call.
    n_runs : int
        Number of runs (>= 1).
    seed : int
        Root seed (>= 0) of the SeedSequence the run seeds are spawned from.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where to run; default a new ProcessPoolExecutor of ``workers`` processes (shut
        down afterwards). A passed executor or client is left running.
    workers : int, optional
        Processes of the default pool (default ``min(n_runs, os.cpu_count())``); only
        without ``executor``.
    progress : bool, optional
        Show a tqdm bar counting completed runs (default True).

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    TypeError
        If ``run_one`` is not callable, the executor is of an unknown kind, or a run does
        not return a dict.
    """
    if not callable(run_one):
        raise TypeError(f"run_one must be callable, got {run_one!r}")
    seeds = spawn_seeds(seed, n_runs)
    progress = as_bool(progress, "progress")
    if executor is not None and workers is not None:
        raise ValueError("workers is only used without an executor (the default process pool)")
    own = executor is None
    if own:
        n_workers = min(n_runs, os.cpu_count() or 1) if workers is None else as_int(
            workers, "workers", low=1
        )
        executor = concurrent.futures.ProcessPoolExecutor(max_workers=n_workers)
    elif not (_is_dask_client(executor) or isinstance(executor, concurrent.futures.Executor)):
        raise TypeError(
            "executor must be a concurrent.futures.Executor or a dask.distributed.Client, "
            f"got {type(executor).__name__}"
        )
    bar = tqdm(total=n_runs, desc="Monte Carlo", unit="run", disable=not progress)
    futures: dict = {}
    try:
        if _is_dask_client(executor):
            from distributed import as_completed as dask_as_completed

            for i, s in enumerate(seeds):
                futures[i] = executor.submit(run_one, spec, s, pure=False)
            done = _collect(futures, dask_as_completed, bar)
        else:
            for i, s in enumerate(seeds):
                futures[i] = executor.submit(run_one, spec, s)
            done = _collect(futures, concurrent.futures.as_completed, bar)
    finally:
        bar.close()
        for f in futures.values():
            f.cancel()
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    runs = []
    for i, s in enumerate(seeds):
        r = done[i]
        if not isinstance(r, Mapping) or not all(isinstance(k, str) for k in r):
            raise TypeError(f"run_one must return a dict with string keys, run {i} gave {r!r}")
        runs.append({"run": i, "seed": s, **r})
    return MonteCarloResult(seed=int(seed), seeds=seeds, runs=tuple(runs))


@contextmanager
def open_executor(kind: str = "process", workers: int = 1, address: str | None = None) -> Iterator:
    """An executor for :func:`run_monte_carlo`, closed on exit (e.g. from a scenario file).

    Parameters
    ----------
    kind : {"process", "dask"}, optional
        A :class:`concurrent.futures.ProcessPoolExecutor`, or a
        :class:`dask.distributed.Client`.
    workers : int, optional
        Processes of the pool, or workers of the LocalCluster started when ``address`` is
        None (one thread each).
    address : str, optional
        Scheduler address of a running dask cluster (``kind="dask"`` only).

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor or dask.distributed.Client

    Raises
    ------
    ValueError
        For an unknown kind, or an address without ``kind="dask"``.
    ImportError
        For ``kind="dask"`` without dask.distributed (the ``cluster`` extra).
    """
    workers = as_int(workers, "workers", low=1)
    if kind == "process":
        if address is not None:
            raise ValueError("address is only used with kind='dask'")
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            yield pool
    elif kind == "dask":
        from distributed import Client, LocalCluster

        if address is not None:
            with Client(address) as client:
                yield client
        else:
            with LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster, Client(cluster) as client:
                yield client
    else:
        raise ValueError(f"kind must be one of process, dask; got {kind!r}")


def sea_statistics(spec: Mapping, seed: int) -> dict:
    """A cheap example run: statistics of one JONSWAP elevation record at x = 0.

    Parameters
    ----------
    spec : dict
        ``Hs`` [m], ``Tp`` [s], optional ``gamma`` (3.3), ``duration`` [s] (600), ``dt``
        [s] (0.5), ``n_components`` (200).
    seed : int
        Seed of the realization.

    Returns
    -------
    dict
        ``hm0`` (4 std of the record) [m], ``max_eta`` [m], ``min_eta`` [m],
        ``zero_crossing_period`` [s] (mean up-crossing period of the record).
    """

    duration = as_float(spec.get("duration", 600.0), "duration", low=0.0, low_open=True)
    dt = as_float(spec.get("dt", 0.5), "dt", low=0.0, low_open=True)
    sea = jonswap_sea(
        spec["Hs"],
        spec["Tp"],
        spec.get("gamma", 3.3),
        seed=seed,
        n_components=spec.get("n_components", 200),
    )
    t = np.arange(0.0, duration, dt)
    eta = sea.elevation(0.0, t)
    up = np.count_nonzero((eta[:-1] < 0) & (eta[1:] >= 0))
    return {
        "hm0": float(4.0 * np.std(eta)),
        "max_eta": float(eta.max()),
        "min_eta": float(eta.min()),
        "zero_crossing_period": duration / up if up else math.inf,
    }
