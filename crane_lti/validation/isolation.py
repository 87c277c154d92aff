"""Monte Carlo runs in isolation: failure records, the journal, and the executor drivers.

What :func:`~crane_lti.validation.run_monte_carlo` builds on:

* every run is called through :func:`guarded_run` in its worker: an exception of the run
  (or a return value that is not a dictionary with string keys) comes back as a failure,
  not as an exception of the whole study;
* a :class:`RunFailure` records a run that did not finish: its index, seed, ``kind``
  (``"error"``: it raised; ``"crashed"``: its worker died or the executor broke;
  ``"timed_out"``: it ran past the per-run wall-time limit) and the error;
* a journal (JSON lines) gets one line per finished run or failure as it happens
  (flushed and fsynced), so a killed study keeps what it had computed;
* the drivers submit the runs to a :class:`~crane_lti.validation.WorkerPool`, a
  :class:`concurrent.futures.Executor` or a ``dask.distributed.Client`` and turn every
  outcome into a record.

:func:`fault_run` is a run that fails on purpose (raises, exits, hangs, returns NaN) for
chosen seeds: for testing an executor's isolation.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import datetime
import json
import math
import numbers
import os
import signal
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from crane_lti.validation.workers import WorkerPool, die_with_parent

__all__ = [
    "FAILURE_KINDS",
    "MonteCarloError",
    "RunFailure",
    "RunFailureWarning",
    "fault_run",
]

#: The kinds of :class:`RunFailure`.
FAILURE_KINDS = ("error", "crashed", "timed_out")
_SHORT_LIST = 64  # a list of scalars up to this length goes into a journal line


@dataclass(frozen=True)
class RunFailure:
    """A Monte Carlo run that did not finish.

    Attributes
    ----------
    run : int
        Index of the run.
    seed : int
        Its seed (rerun it alone with ``run_one(spec, seed)``).
    kind : {"error", "crashed", "timed_out"}
        It raised; its worker died (or the executor broke); it ran past the time limit.
    error_type : str
        Name of the exception (``"KeyError"``, ``"WorkerDiedError"``, ...).
    message : str
        Its message.
    traceback : str
        The traceback in the worker ("" when there is none).
    """

    run: int
    seed: int
    kind: str
    error_type: str
    message: str
    traceback: str = ""

    def __post_init__(self) -> None:
        if self.kind not in FAILURE_KINDS:
            raise ValueError(f"kind must be one of {', '.join(FAILURE_KINDS)}, got "
                             f"{self.kind!r}")

    def describe(self) -> str:
        """One line: ``run 3 (seed 123...): timed_out: TaskTimeoutError: ...``."""
        msg = " ".join(self.message.split())
        return f"run {self.run} (seed {self.seed}): {self.kind}: {self.error_type}: {msg}"

    def to_dict(self) -> dict:
        """The record as a plain (JSON-ready) dictionary."""
        return {"run": self.run, "seed": self.seed, "kind": self.kind,
                "error_type": self.error_type, "message": self.message,
                "traceback": self.traceback}


class MonteCarloError(RuntimeError):
    """No run of a Monte Carlo finished; ``result`` holds the failures.

    Parameters
    ----------
    message : str
        The message (one line).
    result : MonteCarloResult
        The result with no run and every failure.
    """

    def __init__(self, message: str, result):
        super().__init__(message)
        self.result = result


class RunFailureWarning(UserWarning):
    """Some runs of a Monte Carlo failed (the result lists them in ``failures``)."""


def failure_summary(failures, n_requested: int, shown: int = 3) -> str:
    """``"2 of 8 runs failed: run 3 (...): ...; run 5 (...): ..."`` (one line)."""
    head = "; ".join(f.describe() for f in failures[:shown])
    more = f"; and {len(failures) - shown} more" if len(failures) > shown else ""
    return f"{len(failures)} of {n_requested} runs failed: {head}{more}"


# ----------------------------------------------------------------------------- the runs
def guarded_run(run_one: Callable, spec, seed: int, in_worker: bool = False) -> tuple:
    """Call ``run_one(spec, seed)`` in a worker; ``("ok", dict)`` or ``("error", ...)``.

    ``in_worker``: the caller is a pool worker process not started by a
    :class:`~crane_lti.validation.WorkerPool` (a plain process pool): it is made to end
    with its parent first, by the watching thread alone (the pool may have been started
    by a thread that ends before it, which the kernel's signal would take for the parent).
    """
    if in_worker:
        die_with_parent(kernel_signal=False)
    try:
        out = run_one(spec, seed)
    except (Exception, SystemExit) as exc:
        return ("error", type(exc).__name__, str(exc), traceback.format_exc())
    if not isinstance(out, Mapping) or not all(isinstance(k, str) for k in out):
        text = repr(out)
        text = text if len(text) <= 200 else text[:200] + "..."
        return ("error", "TypeError",
                f"run_one must return a dict with string keys, got {text}", "")
    return ("ok", dict(out))


def _record(i: int, seed: int, outcome: tuple) -> dict | RunFailure:
    """A run's dictionary (with ``run`` and ``seed``), or its failure."""
    if outcome[0] == "ok":
        return {"run": i, "seed": seed, **outcome[1]}
    _, name, message, tb = outcome
    return RunFailure(i, seed, "error", name, message, tb)


def _failure(i: int, seed: int, exc: BaseException) -> RunFailure:
    """The failure of a run whose future raised (its worker, not the run, failed)."""
    kind = "timed_out" if isinstance(exc, TimeoutError) else "crashed"
    return RunFailure(i, seed, kind, type(exc).__name__, " ".join(str(exc).split()) or
                      repr(exc))


# ----------------------------------------------------------------------------- journal
def _json_value(v, path: str, nonfinite: dict, omitted: list):
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real):
        f = float(v)
        if math.isfinite(f):
            return f
        nonfinite[path] = "nan" if math.isnan(f) else ("inf" if f > 0 else "-inf")
        return None
    if isinstance(v, list | tuple) and len(v) <= _SHORT_LIST and all(
            isinstance(x, numbers.Real | str | None) for x in v):
        return [_json_value(x, f"{path}[{j}]", nonfinite, omitted) for j, x in enumerate(v)]
    omitted.append(path)
    return None


class Journal:
    """JSON lines of a Monte Carlo, one per finished run or failure, fsynced as written.

    The first line describes the study (``{"journal": "crane_lti.monte_carlo", "seed",
    "n_runs", "seeds", "started"}``); then ``{"run", "seed", "status": "ok", "result",
    "nonfinite", "omitted"}`` per finished run (non-finite numbers are written as null and
    named in ``nonfinite``; values other than numbers, strings, booleans and short lists
    of them are named in ``omitted``) or ``{"run", "seed", "status": kind, "error_type",
    "message", "traceback"}`` per failure; the last line ``{"finished": true, ...}``.
    """

    def __init__(self, path: str | os.PathLike | None, seed: int, seeds):
        self.path = None if path is None else Path(path)
        self._file = None
        if self.path is None:
            return
        if self.path.is_dir():
            raise ValueError(f"journal: {self.path} is a folder, not a file")
        if not self.path.parent.is_dir():
            raise ValueError(f"journal: the folder {self.path.parent} does not exist")
        self._file = open(self.path, "w", encoding="utf-8")
        self._write({"journal": "crane_lti.monte_carlo", "seed": int(seed),
                     "n_runs": len(seeds), "seeds": [int(s) for s in seeds],
                     "started": datetime.datetime.now(datetime.UTC).isoformat()})

    def _write(self, obj: dict) -> None:
        self._file.write(json.dumps(obj, allow_nan=False) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def record(self, rec: dict | RunFailure) -> None:
        """Append one finished run (its dictionary) or failure."""
        if self._file is None:
            return
        if isinstance(rec, RunFailure):
            d = rec.to_dict()
            self._write({"run": d.pop("run"), "seed": d.pop("seed"), "status": d.pop("kind"),
                         **d})
            return
        nonfinite: dict[str, str] = {}
        omitted: list[str] = []
        result = {k: _json_value(v, k, nonfinite, omitted) for k, v in rec.items()
                  if k not in ("run", "seed")}
        self._write({"run": int(rec["run"]), "seed": int(rec["seed"]), "status": "ok",
                     "result": {k: v for k, v in result.items() if k not in omitted},
                     "nonfinite": nonfinite, "omitted": omitted})

    def close(self, n_completed: int | None = None, n_failed: int | None = None) -> None:
        """Write the closing line (when the counts are given) and close the file."""
        if self._file is None:
            return
        try:
            if n_completed is not None:
                self._write({"finished": True, "n_completed": n_completed,
                             "n_failed": n_failed})
        finally:
            self._file.close()
            self._file = None


# ----------------------------------------------------------------------------- drivers
def drive_worker_pool(pool: WorkerPool, run_one: Callable, spec, todo: Sequence[tuple[int, int]],
                      limit: float | None, done: Callable[[int, dict | RunFailure], None]
                      ) -> None:
    """Run ``todo`` (``(run, seed)`` pairs) on a WorkerPool, which isolates a crash (only
    the run whose worker died fails) and kills a run past ``limit``."""
    futures = {pool.submit_limited(limit, guarded_run, run_one, spec, s): (i, s)
               for i, s in todo}
    try:
        for fut in concurrent.futures.as_completed(futures):
            i, s = futures[fut]
            if fut.cancelled():  # the pool was shut down under the study
                done(i, RunFailure(i, s, "crashed", "CancelledError",
                                   "the run was cancelled: its WorkerPool was shut down"))
                continue
            exc = fut.exception()
            done(i, _record(i, s, fut.result()) if exc is None else _failure(i, s, exc))
    finally:
        for fut in futures:
            fut.cancel()


def slots(executor, n: int) -> int:
    """How many runs a generic executor or a dask client runs at once (at most n)."""
    if hasattr(executor, "nthreads") and hasattr(executor, "gather"):  # dask
        try:
            return max(1, min(n, sum(executor.nthreads().values())))
        except Exception:
            return n
    return max(1, min(n, int(getattr(executor, "_max_workers", n) or n)))


def _waiter(dask: bool) -> Callable:
    if not dask:
        return lambda fs, timeout: concurrent.futures.wait(
            fs, timeout, concurrent.futures.FIRST_COMPLETED)[0]
    from distributed import wait as dask_wait

    def wait(fs, timeout):
        try:
            return dask_wait(fs, timeout=timeout, return_when="FIRST_COMPLETED").done
        except TimeoutError:
            return set()

    return wait


def drive_executor(executor, run_one: Callable, spec, todo: Sequence[tuple[int, int]],
                   limit: float | None, done: Callable[[int, dict | RunFailure], None], *,
                   dask: bool, in_worker: bool) -> list[tuple[int, int]]:
    """Run ``todo`` on a concurrent.futures executor or a dask client, as many at once as
    it has workers (so that a run's clock starts when the run starts).

    A run past ``limit`` is recorded as timed out and abandoned (a thread or a dask task
    cannot be stopped). Returns the runs left unfinished because the executor broke (a
    process pool whose worker died), for the caller to rerun on a fresh WorkerPool.
    """
    wait = _waiter(dask)
    pending = collections.deque(todo)
    running: dict = {}  # future -> (run, seed, start time)
    broken: list[tuple[int, int]] = []
    kwargs = {"pure": False} if dask else {}
    n_slots = slots(executor, len(todo))
    try:
        while pending or running:
            while pending and len(running) < n_slots and not broken:
                i, s = pending.popleft()
                try:
                    fut = executor.submit(guarded_run, run_one, spec, s, in_worker, **kwargs)
                except concurrent.futures.BrokenExecutor:
                    broken.append((i, s))
                    continue
                running[fut] = (i, s, time.monotonic())
            if broken:  # nothing more goes to a broken executor
                broken.extend(pending)
                pending.clear()
            if not running:
                break
            timeout = None if limit is None else max(
                0.0, min(t0 for _, _, t0 in running.values()) + limit - time.monotonic())
            for fut in wait(list(running), timeout):
                i, s, _ = running.pop(fut)
                try:
                    done(i, _record(i, s, fut.result()))
                except concurrent.futures.BrokenExecutor:
                    broken.append((i, s))
                except Exception as exc:  # KilledWorker, CancelledError, ...
                    done(i, _failure(i, s, exc))
            if limit is not None:
                _abandon_late(running, limit, done, executor, dask)
    finally:
        for fut in running:
            fut.cancel()
    return sorted(broken)


def _restart_dask_worker(client, fut) -> str:
    """Cancel a late dask task and restart the worker running it (its thread cannot be
    stopped otherwise); what was done, for the failure message. The worker is found
    before the cancel releases the task, which is cancelled before the restart (or the
    scheduler would give it to another worker)."""
    try:
        addrs = [w for w, keys in client.processing().items() if fut.key in keys]
        fut.cancel()
        if not addrs:
            return "cancelled; no worker was running it"
        client.restart_workers(addrs, timeout=120, raise_for_error=True)
        return f"cancelled, and its worker {addrs[0]} restarted"
    except Exception as err:  # e.g. a worker without a nanny
        return (f"cancelled; its worker could not be restarted ({type(err).__name__}: "
                f"{' '.join(str(err).split())[:120]}) and may stay busy")


def _abandon_late(running: dict, limit: float, done: Callable, executor, dask: bool) -> None:
    """Record the runs past ``limit`` as timed out and stop them: a dask task's worker is
    restarted, a process pool's workers are killed (the pool breaks: the runs it was
    running go to a fresh WorkerPool), a thread cannot be stopped and is abandoned."""
    now = time.monotonic()
    for fut, (i, s, t0) in list(running.items()):
        if now - t0 < limit or fut.done():
            continue
        del running[fut]
        if dask:
            what = _restart_dask_worker(executor, fut)
        elif isinstance(executor, concurrent.futures.ProcessPoolExecutor):
            fut.cancel()
            # (no public way to stop one task: the pool's processes, a stdlib attribute)
            for pid in list(getattr(executor, "_processes", None) or ()):
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            what = "the process pool's workers were killed"
        else:
            fut.cancel()
            what = f"abandoned: a {type(executor).__name__} cannot stop it"
        done(i, RunFailure(i, s, "timed_out", "TaskTimeoutError",
                           f"the run ran past its limit of {limit:g} s ({what})"))


# ----------------------------------------------------------------------------- test aid
def fault_run(spec: Mapping, seed: int) -> dict:
    """A run that fails on purpose for chosen seeds (to test an executor's isolation).

    Parameters
    ----------
    spec : dict
        ``{seed: fault}`` with fault one of ``"raise"`` (a RuntimeError), ``"exit"``
        (``os._exit(3)``: the worker dies), ``"hang"`` (sleeps for ever), ``"nan"``,
        ``"inf"`` (``value`` is NaN or inf), ``"text"`` (``value`` is a string),
        ``"missing"`` (no ``value``); other seeds run normally.
    seed : int
        Seed of the run.

    Returns
    -------
    dict
        ``value`` (the seed's last 6 digits / 1e6, or the fault's value) and ``pid`` (the
        worker's process id).
    """
    fault = spec.get(seed, spec.get(int(seed)))
    value = (int(seed) % 1_000_000) / 1e6
    if fault == "raise":
        raise RuntimeError(f"fault_run: raised on purpose for seed {seed}")
    if fault == "exit":
        os._exit(3)
    if fault == "hang":
        while True:
            time.sleep(1.0)
    values = {"nan": math.nan, "inf": math.inf, "text": "not a number"}
    out = {"value": values.get(fault, value), "pid": os.getpid()}
    if fault == "missing":
        del out["value"]
    return out

