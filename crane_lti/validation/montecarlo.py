"""Monte Carlo: N runs with seeds spawned from one SeedSequence, isolated, on any executor.

``run_monte_carlo(run_one, spec, n_runs, seed)`` spawns ``n_runs`` children of
``numpy.random.SeedSequence(seed)``, reduces each to one integer (``generate_state``; the
integer is what a run and its results record, so a single realization can be made again
alone), and calls ``run_one(spec, seed_i) -> dict`` for each, on

* a :class:`~crane_lti.validation.WorkerPool` of ``workers`` processes (default), or one
  passed in: its workers end with this process, a run that raises, whose worker dies
  or that runs past ``run_timeout_s`` is recorded and the others go on;
* any :class:`concurrent.futures.Executor` passed in (a run that raises is recorded; a
  late run is recorded and abandoned; the unfinished runs of a process pool that breaks
  are rerun on a fresh WorkerPool), or
* a :class:`dask.distributed.Client` passed in (``client.submit``; a run that raises or
  whose worker dies is recorded, a late one abandoned).

A run that did not finish is a :class:`~crane_lti.validation.RunFailure` (index, seed,
kind, error) in :attr:`MonteCarloResult.failures`; the finished runs are kept, and
written one JSON line each as they finish when a ``journal`` file is given. Some runs
failing warns (:class:`~crane_lti.validation.RunFailureWarning`); all of them failing
raises :class:`~crane_lti.validation.MonteCarloError`.

A tqdm progress bar counts finished runs. Results are ordered by run index, so the same
seed gives the same per-run table whatever the executor and the number of workers.
``run_one`` must be a picklable top-level callable (importable by the workers).

The aggregate (:meth:`MonteCarloResult.aggregate`) states for each column how many runs
it covers (``n``) and names by run index the runs it leaves out: ``missing`` (no such
key), ``non_numeric`` (a string, None, a list, ...), ``nan`` and ``inf`` (non-finite
values, which a results file could not hold as numbers); ``strict=True`` refuses them.
"""

from __future__ import annotations

import concurrent.futures
import math
import numbers
import os
import socket
import threading
import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from crane_lti.checks import as_bool, as_float, as_int
from crane_lti.models.waves import jonswap_sea
from crane_lti.validation.isolation import (
    Journal,
    MonteCarloError,
    RunFailure,
    RunFailureWarning,
    drive_executor,
    drive_worker_pool,
    failure_summary,
    slots,
)
from crane_lti.validation.workers import WorkerPool

__all__ = [
    "CONNECT_TIMEOUT_S",
    "RUN_TIMEOUT_S",
    "MonteCarloResult",
    "open_executor",
    "run_monte_carlo",
    "sea_statistics",
    "spawn_seeds",
]

#: Default wall-time limit of one Monte Carlo run [s] (one hour: generous; a 600 s
#: validation run takes minutes).
RUN_TIMEOUT_S = 3600.0
#: Default time to connect to a dask scheduler [s].
CONNECT_TIMEOUT_S = 10.0
#: Longest wait for a LocalCluster's workers to be running before it is closed [s].
SETTLE_S = 30.0
_FLAGS = ("missing", "non_numeric", "nan", "inf")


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


def _is_column(key: str) -> bool:
    """Seeds (``seed`` and keys ending in ``_seed``) are identifiers, not columns."""
    return key not in ("run", "seed") and not key.endswith("_seed")


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, str)


@dataclass(frozen=True)
class MonteCarloResult:
    """Per-run results, the runs that failed, and the aggregate.

    Attributes
    ----------
    seed : int
        Root seed of the SeedSequence.
    seeds : tuple of int
        Seed of each requested run, in run order.
    runs : tuple of dict
        Each finished run's dictionary (with ``run`` index and ``seed`` added), in run
        order.
    failures : tuple of RunFailure
        The runs that did not finish (raised, crashed, timed out), in run order.
    """

    seed: int
    seeds: tuple[int, ...]
    runs: tuple[dict, ...]
    failures: tuple[RunFailure, ...] = ()

    @property
    def n_requested(self) -> int:
        """Number of runs asked for."""
        return len(self.seeds)

    @property
    def n_completed(self) -> int:
        """Number of runs that finished (the aggregate covers at most these)."""
        return len(self.runs)

    @property
    def n_failed(self) -> int:
        """Number of runs that did not finish."""
        return len(self.failures)

    @property
    def columns(self) -> tuple[str, ...]:
        """Keys holding a real number (booleans included) in at least one finished run,
        in order of first appearance; seeds are identifiers, not columns."""
        seen: dict[str, None] = {}
        for r in self.runs:
            for k, v in r.items():
                if _is_column(k) and k not in seen and _is_number(v):
                    seen[k] = None
        return tuple(seen)

    def not_aggregated(self) -> dict[str, str]:
        """Keys of the finished runs that are never a number, with their value types."""
        cols = set(self.columns)
        out: dict[str, str] = {}
        for r in self.runs:
            for k, v in r.items():
                if _is_column(k) and k not in cols and k not in out:
                    out[k] = type(v).__name__
        return out

    def _column(self, key: str) -> tuple[list[float], dict[str, list[int]]]:
        """The finite values of a column and the runs left out, by reason."""
        values: list[float] = []
        flags: dict[str, list[int]] = {f: [] for f in _FLAGS}
        for r in self.runs:
            if key not in r:
                flags["missing"].append(r["run"])
            elif not _is_number(r[key]):
                flags["non_numeric"].append(r["run"])
            elif math.isnan(float(r[key])):
                flags["nan"].append(r["run"])
            elif math.isinf(float(r[key])):
                flags["inf"].append(r["run"])
            else:
                values.append(float(r[key]))
        return values, {f: v for f, v in flags.items() if v}

    def table(self) -> dict[str, np.ndarray]:
        """The per-run table of the finished runs: ``run``, ``seed`` and every column, as
        arrays (NaN where a run has no number)."""
        out = {
            "run": np.array([r["run"] for r in self.runs], dtype=int),
            "seed": np.array([r["seed"] for r in self.runs], dtype=np.uint64),
        }
        for k in self.columns:
            out[k] = np.array([float(r[k]) if _is_number(r.get(k)) else math.nan
                               for r in self.runs])
        return out

    def aggregate(self, strict: bool = False) -> dict[str, dict]:
        """Statistics of each column over the runs where it is a finite number.

        Parameters
        ----------
        strict : bool, optional
            Refuse (ValueError naming the column and the run) a column missing, not a
            number or non-finite in a finished run, instead of flagging it (default
            False).

        Returns
        -------
        dict
            ``{column: {"n", "mean", "std", "min", "max"}}``: ``n`` the runs covered,
            ``std`` with ddof 1 (0 for one value), None for all four without a value; and,
            only when non-empty, ``missing``, ``non_numeric``, ``nan``, ``inf``: the
            indices of the runs left out for that reason.
        """
        strict = as_bool(strict, "strict")
        agg = {}
        for k in self.columns:
            values, flags = self._column(k)
            if strict and flags:
                reason, runs = next(iter(flags.items()))
                r = next(r for r in self.runs if r["run"] == runs[0])
                held = "" if reason == "missing" else f": {r[k]!r}"
                raise ValueError(
                    f"aggregate: column {k!r} is {reason.replace('_', '-')} in run "
                    f"{runs[0]} (seed {r['seed']}){held}"
                    + (f" and {sum(map(len, flags.values())) - 1} more" if
                       sum(map(len, flags.values())) > 1 else ""))
            v = np.array(values)
            agg[k] = {"n": int(v.size), **({
                "mean": float(np.mean(v)),
                "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                "min": float(np.min(v)),
                "max": float(np.max(v)),
            } if v.size else dict.fromkeys(("mean", "std", "min", "max"))), **flags}
        return agg

    def to_dict(self) -> dict:
        """Seeds, counts, per-run dictionaries, failures and the aggregate, for a results
        file."""
        return {
            "seed": self.seed,
            "n_runs": self.n_requested,
            "n_completed": self.n_completed,
            "n_failed": self.n_failed,
            "seeds": list(self.seeds),
            "runs": [dict(r) for r in self.runs],
            "failures": [f.to_dict() for f in self.failures],
            "aggregate": self.aggregate(),
            "not_aggregated": self.not_aggregated(),
        }


def _execute(executor, n_workers: int, run_one, spec, seeds, limit, done) -> None:
    """Run every seed on the executor (or a WorkerPool of ``n_workers`` of our own)."""
    todo = list(enumerate(seeds))
    if executor is None:
        with WorkerPool(n_workers) as pool:
            drive_worker_pool(pool, run_one, spec, todo, limit, done)
        return
    if isinstance(executor, WorkerPool):
        drive_worker_pool(executor, run_one, spec, todo, limit, done)
        return
    broken = drive_executor(
        executor, run_one, spec, todo, limit, done, dask=_is_dask_client(executor),
        in_worker=isinstance(executor, concurrent.futures.ProcessPoolExecutor))
    if broken:  # a worker of a process pool died: the unfinished runs, on a fresh pool
        with WorkerPool(min(len(broken), slots(executor, len(seeds)))) as pool:
            drive_worker_pool(pool, run_one, spec, broken, limit, done)


def _check_executor(executor, workers, n_runs: int) -> int:
    """The number of workers of our own pool (0 when an executor is passed)."""
    if executor is not None and workers is not None:
        raise ValueError("workers is only used without an executor (the default process pool)")
    if executor is None:
        return min(n_runs, os.cpu_count() or 1) if workers is None else as_int(
            workers, "workers", low=1, high=1024)
    if not (_is_dask_client(executor) or isinstance(executor, concurrent.futures.Executor)):
        raise TypeError(
            "executor must be a concurrent.futures.Executor or a dask.distributed.Client, "
            f"got {type(executor).__name__}")
    return 0


def run_monte_carlo(
    run_one: Callable[[object, int], Mapping],
    spec,
    n_runs: int,
    seed: int,
    *,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
    run_timeout_s: float | None = RUN_TIMEOUT_S,
    journal: str | os.PathLike | None = None,
) -> MonteCarloResult:
    """Run ``run_one(spec, seed_i)`` for ``n_runs`` spawned seeds, each run isolated.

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
    executor : WorkerPool, concurrent.futures.Executor or dask.distributed.Client, optional
        Where to run; default a new :class:`~crane_lti.validation.WorkerPool` of
        ``workers`` processes (shut down afterwards). A passed executor or client is left
        running.
    workers : int, optional
        Processes of the default pool (default ``min(n_runs, os.cpu_count())``); only
        without ``executor``.
    progress : bool, optional
        Show a tqdm bar counting finished runs (default True).
    run_timeout_s : float or None, optional
        Wall-time limit of one run [s] (default :data:`RUN_TIMEOUT_S`, one hour); None for
        none. A run past it is recorded as timed out: a WorkerPool kills its worker, a
        process pool is killed (the rest go to a fresh WorkerPool), a dask worker is
        restarted, a thread is abandoned (it cannot be stopped).
    journal : str or os.PathLike, optional
        A file (overwritten) that gets one JSON line per finished run or failure as it
        happens, fsynced (see :class:`crane_lti.validation.isolation.Journal`).

    Returns
    -------
    MonteCarloResult
        The finished runs and the failures (a :class:`RunFailureWarning` names them).

    Raises
    ------
    MonteCarloError
        If no run finished (its ``result`` holds the failures).
    TypeError
        If ``run_one`` is not callable or the executor is of an unknown kind.
    """
    if not callable(run_one):
        raise TypeError(f"run_one must be callable, got {run_one!r}")
    seeds = spawn_seeds(seed, n_runs)
    progress = as_bool(progress, "progress")
    limit = None if run_timeout_s is None else as_float(run_timeout_s, "run_timeout_s",
                                                         low=0.0, low_open=True)
    n_workers = _check_executor(executor, workers, n_runs)
    log = Journal(journal, seed, seeds)
    finished: dict[int, dict | RunFailure] = {}
    bar = tqdm(total=n_runs, desc="Monte Carlo", unit="run", disable=not progress)

    def done(i: int, rec: dict | RunFailure) -> None:
        finished[i] = rec
        log.record(rec)
        bar.update(1)

    complete = False
    try:
        _execute(executor, n_workers, run_one, spec, seeds, limit, done)
        complete = True
    finally:
        bar.close()
        n_failed = sum(isinstance(r, RunFailure) for r in finished.values())
        log.close(len(finished) - n_failed if complete else None, n_failed)
    res = MonteCarloResult(
        seed=int(seed), seeds=seeds,
        runs=tuple(finished[i] for i in sorted(finished) if isinstance(finished[i], dict)),
        failures=tuple(finished[i] for i in sorted(finished)
                       if isinstance(finished[i], RunFailure)))
    if not res.runs:
        raise MonteCarloError(f"no run finished: {failure_summary(res.failures, n_runs)}", res)
    if res.failures:
        warnings.warn(failure_summary(res.failures, n_runs), RunFailureWarning, stacklevel=2)
    return res


def _tcp_probe(address: str, timeout: float) -> None:
    """Refuse at once a ``tcp://`` or ``tls://host:port`` (or ``host:port``) where nothing
    listens."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        rest = address
    elif scheme not in ("tcp", "tls"):
        return  # another protocol: dask alone can tell
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]") or "localhost", int(port)),
                                 timeout=timeout).close()
    except OSError as err:
        raise ConnectionError(
            f"cannot connect to the dask scheduler at {address!r}: nothing answers there "
            f"({type(err).__name__}: {' '.join(str(err).split())})") from err


def _connect(address: str, timeout: float):
    """A dask Client of the scheduler at ``address``, or one ConnectionError naming it.

    The Client is made in a helper thread given ``timeout`` + 5 s: dask's own timeout
    does not cover a peer that accepts the connection and then says nothing (or speaks
    another protocol, which dask reads as a frame length: "Unable to allocate 3.07 EiB").
    """
    from distributed import Client

    _tcp_probe(address, timeout)
    box: dict = {}
    lock = threading.Lock()

    def connect() -> None:
        try:
            client = Client(address, timeout=timeout)
        except BaseException as err:  # noqa: B036 - raised below, in the caller
            box["error"] = err
            return
        with lock:
            if box.get("abandoned"):
                client.close()
            else:
                box["client"] = client

    helper = threading.Thread(target=connect, daemon=True, name="crane-lti-dask-connect")
    helper.start()
    helper.join(timeout + 5.0)
    with lock:
        if "client" in box:
            return box["client"]
        box["abandoned"] = True
    err = box.get("error")
    text = ("no answer (is it a dask scheduler?)" if err is None else
            f"{type(err).__name__}: {' '.join(str(err).split())}")
    if isinstance(err, MemoryError):  # another protocol's bytes read as a frame length
        text = f"it answers, but not as a dask scheduler: {text}"
    text = text if len(text) <= 200 else text[:200] + "..."
    raise ConnectionError(
        f"cannot connect to the dask scheduler at {address!r} within {timeout:g} s ({text})"
    ) from err


@contextmanager
def open_executor(kind: str = "process", workers: int = 1, address: str | None = None, *,
                  connect_timeout_s: float = CONNECT_TIMEOUT_S) -> Iterator:
    """An executor for :func:`run_monte_carlo`, closed on exit (e.g. from a scenario file).

    Parameters
    ----------
    kind : {"process", "dask"}, optional
        A :class:`~crane_lti.validation.WorkerPool`, or a
        :class:`dask.distributed.Client`.
    workers : int, optional
        Processes of the pool, or workers of the LocalCluster started when ``address`` is
        None (one thread each; they end with this process too).
    address : str, optional
        Scheduler address of a running dask cluster (``kind="dask"`` only).
    connect_timeout_s : float, optional
        Longest wait to connect to ``address`` [s] (default :data:`CONNECT_TIMEOUT_S`).

    Yields
    ------
    WorkerPool or dask.distributed.Client

    Raises
    ------
    ValueError
        For an unknown kind, or an address without ``kind="dask"``.
    ConnectionError
        If the scheduler at ``address`` cannot be reached in ``connect_timeout_s``.
    ImportError
        For ``kind="dask"`` without dask.distributed (the ``cluster`` extra).
    """
    workers = as_int(workers, "workers", low=1, high=1024)
    connect_timeout_s = as_float(connect_timeout_s, "connect_timeout_s", low=0.0,
                                 low_open=True)
    if kind == "process":
        if address is not None:
            raise ValueError("address is only used with kind='dask'")
        with WorkerPool(workers) as pool:
            yield pool
    elif kind == "dask":
        from distributed import Client, LocalCluster

        if address is not None:
            with _connect(address, connect_timeout_s) as client:
                yield client
        else:
            # the preload makes each worker process end with this one (die_with_parent)
            with LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                preload=["crane_lti.validation.workers"],
            ) as cluster, Client(cluster) as client:
                try:
                    yield client
                finally:
                    _settle(client, workers)
    else:
        raise ValueError(f"kind must be one of process, dask; got {kind!r}")


def _settle(client, workers: int) -> None:
    """Wait until a LocalCluster's workers are up before it closes.

    A nanny restarting a worker (after a crash, a timed-out run, ``restart``) cannot be
    closed before its new process has started (dask.distributed asserts "can only join a
    started process", seen on a loaded machine); waiting up to :data:`SETTLE_S` for every
    worker avoids it. A cluster that does not come back in time is closed anyway, with a
    warning.
    """
    try:
        client.wait_for_workers(workers, timeout=SETTLE_S)
    except (TimeoutError, OSError) as exc:
        warnings.warn(f"dask LocalCluster: {workers} worker(s) not running after "
                      f"{SETTLE_S:g} s ({type(exc).__name__}); closing it anyway",
                      RuntimeWarning, stacklevel=3)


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
