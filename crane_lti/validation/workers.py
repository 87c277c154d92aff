"""Worker processes that end with their parent, and a pool whose tasks are isolated.

:func:`die_with_parent` makes the calling (worker) process end when its parent does: on
Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (the kernel kills the worker at once, even in
the middle of compiled code), and on every platform a daemon thread that polls
``os.getppid()`` and calls ``os._exit`` when the parent has gone. A killed
``crane-lti reproduce`` or ``validate`` (even ``SIGKILL``) leaves no worker behind.

:class:`WorkerPool` is a :class:`concurrent.futures.Executor` of worker processes that
call :func:`die_with_parent` first, with each task isolated:

* a task that raises sets its future's exception (the worker goes on);
* a worker that dies (``os._exit``, a signal, the out-of-memory killer) fails only the
  future of the task it was running, with :class:`WorkerDiedError` (exit code, pid), and
  a new worker replaces it;
* :meth:`WorkerPool.submit_limited` gives a task a wall-time limit, counted from the
  moment a worker takes it: past it the worker is killed, the future fails with
  :class:`TaskTimeoutError` and a new worker replaces it.

The workers are started (and restarted) by the pool's manager thread, which lives as long
as the pool: on Linux the parent-death signal follows the thread that started a worker.
The start method is ``fork`` on Linux (a worker inherits what this process has already
imported and compiled) and ``spawn`` elsewhere.
"""

from __future__ import annotations

import atexit
import collections
import concurrent.futures
import contextlib
import ctypes
import itertools
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
import time
import traceback
import weakref
from collections.abc import Callable

from crane_lti.checks import as_bool, as_float, as_int

__all__ = [
    "ORPHAN_EXIT_CODE",
    "TaskTimeoutError",
    "WorkerDiedError",
    "WorkerPool",
    "die_with_parent",
]

#: Exit status of a worker that ended because its parent had gone.
ORPHAN_EXIT_CODE = 75
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_POLL_S = 0.5  # the parent watch's period [s]
#: {this process's pid: (the parent pid it watches, kernel signal set)}
_watching: dict[int, tuple[int, bool]] = {}
_live_pools: weakref.WeakSet = weakref.WeakSet()


class WorkerDiedError(RuntimeError):
    """A worker process died while it ran a task (the task's future holds this)."""


class TaskTimeoutError(TimeoutError):
    """A task ran past its wall-time limit; its worker was killed."""


def _set_parent_death_signal() -> bool:
    """``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux; False where it is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(_POLL_S)
    os._exit(ORPHAN_EXIT_CODE)


def die_with_parent(parent_pid: int | None = None, *, kernel_signal: bool = True) -> bool:
    """Make this (worker) process end when its parent process ends.

    Call it first thing in a worker process (a pool initializer, a dask worker plugin);
    never in a main program, which it would tie to its shell. Calling it again in the same
    process does nothing.

    Parameters
    ----------
    parent_pid : int, optional
        The parent to outlive no longer (default ``os.getppid()``). If it is not this
        process's parent any more (it has already died), the process exits at once.
    kernel_signal : bool, optional
        Also ask the kernel (Linux) to kill this process when its parent ends (default
        True): immediate, even in compiled code that holds the GIL. The kernel's signal
        follows the parent's *thread* that started this process: leave it on only when
        that thread lives as long as the worker (a WorkerPool's manager thread, a pool
        made and used by one long-lived thread).

    Returns
    -------
    bool
        True if the kernel's parent-death signal is set, False if only the watching
        thread (``os.getppid()`` polled every 0.5 s) ends the process.
    """
    ppid = os.getppid() if parent_pid is None else as_int(parent_pid, "parent_pid", low=1)
    if os.getpid() in _watching:  # (a forked child inherits the dict: keyed by pid)
        return _watching[os.getpid()][1]
    kernel = as_bool(kernel_signal, "kernel_signal") and _set_parent_death_signal()
    if os.getppid() != ppid:  # the parent died before the watch began
        os._exit(ORPHAN_EXIT_CODE)
    _watching[os.getpid()] = (ppid, kernel)
    threading.Thread(target=_watch_parent, args=(ppid,), daemon=True,
                     name="crane-lti-parent-watch").start()
    return kernel


def dask_setup(worker) -> None:
    """dask preload hook: ``LocalCluster(preload=["crane_lti.validation.workers"])`` makes
    each worker process end with the process that started the cluster."""
    die_with_parent()


def _worker_main(conn, parent_pid: int) -> None:
    """A worker: take ``(task id, pickled call)``, send back ``(task id, ok, payload)``."""
    die_with_parent(parent_pid)
    # Ctrl-C goes to the whole process group: the parent handles it and ends the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            os._exit(0)
        if msg is None:
            return
        task_id, blob = msg
        try:
            fn, args, kwargs = pickle.loads(blob)
            reply = (task_id, True, fn(*args, **kwargs))
        except BaseException as exc:  # noqa: B036 - sent to the parent, which raises it
            reply = (task_id, False, _error_payload(exc))
        try:
            conn.send(reply)
        except Exception as exc:  # the result does not pickle
            conn.send((task_id, False, _error_payload(exc)))


def _error_payload(exc: BaseException) -> tuple:
    tb = "".join(traceback.format_exception(exc))
    try:
        pickled = pickle.dumps(exc)
    except Exception:
        pickled = None
    return pickled, type(exc).__name__, str(exc), tb


def _raise_from_payload(payload: tuple) -> BaseException:
    pickled, name, message, tb = payload
    exc = None
    if pickled is not None:
        with contextlib.suppress(Exception):
            exc = pickle.loads(pickled)
    if not isinstance(exc, BaseException):
        exc = RuntimeError(f"{name}: {message}")
    exc.__cause__ = _RemoteTraceback(tb)
    return exc


class _RemoteTraceback(Exception):
    def __init__(self, tb: str):
        super().__init__(tb)

    def __str__(self) -> str:
        return f"\n\nin the worker process:\n{self.args[0]}"


class _Worker:
    """One process, its connection and the task it runs."""

    def __init__(self, ctx, parent_pid: int):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, parent_pid),
                                   name="crane-lti-worker")
        self.process.start()
        child.close()
        # (task id, future, deadline on time.monotonic() or None, limit [s] or None)
        self.task: tuple[int, concurrent.futures.Future, float | None, float | None] | None
        self.task = None

    def kill(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.process.kill()
        self.process.join(10.0)
        self.conn.close()


class WorkerPool(concurrent.futures.Executor):
    """A process pool whose workers die with this process and whose tasks are isolated.

    See the module docstring. Use it as a context manager: leaving the block normally
    waits for the submitted tasks; leaving it with an exception (Ctrl-C included) kills
    the workers at once.

    Parameters
    ----------
    workers : int
        Number of worker processes (1 to 1024).
    start_method : {"fork", "spawn"}, optional
        How workers start (default ``fork`` on Linux, ``spawn`` elsewhere).
    """

    def __init__(self, workers: int, *, start_method: str | None = None):
        self.workers = as_int(workers, "workers", low=1, high=1024)
        if start_method is None:
            start_method = "fork" if sys.platform.startswith("linux") else "spawn"
        if start_method not in ("fork", "spawn"):
            raise ValueError(f"start_method must be 'fork' or 'spawn', got {start_method!r}")
        self._ctx = multiprocessing.get_context(start_method)
        self._pid = os.getpid()
        self._lock = threading.RLock()  # (future callbacks may submit again)
        self._queue: collections.deque = collections.deque()
        self._ids = itertools.count()
        self._wake_r, self._wake_w = self._ctx.Pipe(duplex=False)
        self._closing = False
        self._killing = False
        self._started = threading.Event()
        self._crew: list[_Worker] = []
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._manage, daemon=True,
                                        name="crane-lti-WorkerPool")
        self._thread.start()
        _live_pools.add(self)

    # ------------------------------------------------------------------ public face
    def submit(self, fn: Callable, /, *args, **kwargs) -> concurrent.futures.Future:
        """Run ``fn(*args, **kwargs)`` in a worker, without a time limit.

        Parameters
        ----------
        fn : callable
            A picklable callable (a top-level function).
        *args, **kwargs
            Its arguments (picklable).

        Returns
        -------
        concurrent.futures.Future
        """
        return self._submit(None, fn, args, kwargs)

    def submit_limited(self, time_limit_s: float | None, fn: Callable, /, *args,
                       **kwargs) -> concurrent.futures.Future:
        """Run ``fn(*args, **kwargs)`` in a worker, killed after ``time_limit_s`` seconds.

        Parameters
        ----------
        time_limit_s : float or None
            Wall-time limit [s] (> 0) from the moment a worker takes the task; None for
            none. Past it the worker is killed and the future fails with
            :class:`TaskTimeoutError`.
        fn : callable
            A picklable callable (a top-level function).
        *args, **kwargs
            Its arguments (picklable).

        Returns
        -------
        concurrent.futures.Future
        """
        if time_limit_s is not None:
            time_limit_s = as_float(time_limit_s, "time_limit_s", low=0.0, low_open=True)
        return self._submit(time_limit_s, fn, args, kwargs)

    def pids(self, timeout: float = 60.0) -> tuple[int, ...]:
        """Process ids of the live workers (waiting until they have started).

        Parameters
        ----------
        timeout : float, optional
            Longest wait for the workers to start [s] (default 60).

        Returns
        -------
        tuple of int
        """
        if not self._started.wait(as_float(timeout, "timeout", low=0.0)):
            raise TimeoutError(f"the {self.workers} workers did not start within {timeout} s")
        with self._lock:
            return tuple(w.process.pid for w in self._crew if w.process.is_alive())

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop taking tasks; the workers end after the queued tasks.

        Parameters
        ----------
        wait : bool, optional
            Wait until the tasks have finished and the workers have ended (default True).
        cancel_futures : bool, optional
            Cancel the tasks no worker has taken yet (default False).
        """
        with self._lock:
            self._closing = True
            if cancel_futures:
                while self._queue:
                    self._queue.popleft()[1].cancel()
        self._wake()
        if wait and threading.current_thread() is not self._thread:
            self._thread.join()

    def terminate(self) -> None:
        """Kill the workers now: running tasks fail with :class:`WorkerDiedError`, queued
        ones are cancelled."""
        with self._lock:
            self._closing = self._killing = True
            while self._queue:
                self._queue.popleft()[1].cancel()
        self._wake()
        if threading.current_thread() is not self._thread:  # (not from a future callback)
            self._thread.join(60.0)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.shutdown(wait=True)
        else:
            self.terminate()
        return False

    # ------------------------------------------------------------------ internals
    def _submit(self, limit, fn, args, kwargs) -> concurrent.futures.Future:
        blob = pickle.dumps((fn, args, kwargs))  # a picklability error is raised here
        fut: concurrent.futures.Future = concurrent.futures.Future()
        with self._lock:
            if self._closing:
                raise RuntimeError("cannot submit to a WorkerPool that is shut down")
            if self._error is not None:
                raise RuntimeError("the WorkerPool's manager failed") from self._error
            self._queue.append((next(self._ids), fut, blob, limit))
        self._wake()
        return fut

    def _wake(self) -> None:
        with self._lock, contextlib.suppress(OSError):
            self._wake_w.send_bytes(b"w")

    def _manage(self) -> None:
        try:
            with self._lock:
                self._crew = [_Worker(self._ctx, self._pid) for _ in range(self.workers)]
            self._started.set()
            while self._step():
                pass
        except BaseException as exc:  # noqa: B036 - failed futures carry it
            self._error = exc
            self._fail_all(exc)
        finally:
            self._started.set()
            self._stop_workers()

    def _step(self) -> bool:
        """Dispatch, wait, collect once; False when the pool has finished."""
        with self._lock:
            if self._killing:
                self._fail_all(WorkerDiedError("the WorkerPool was terminated"))
                return False
            self._dispatch()
            busy = [w for w in self._crew if w.task is not None]
            if self._closing and not self._queue and not busy:
                return False
        deadlines = [w.task[2] for w in busy if w.task[2] is not None]
        timeout = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
        objs = [self._wake_r] + [w.conn for w in busy] + [w.process.sentinel
                                                         for w in self._crew]
        ready = set(multiprocessing.connection.wait(objs, timeout))
        while self._wake_r.poll():
            self._wake_r.recv_bytes()
        with self._lock:
            for w in list(self._crew):
                self._collect(w, ready)
        return True

    def _dispatch(self) -> None:
        for w in self._crew:
            if not self._queue:
                return
            if w.task is not None:
                continue
            task_id, fut, blob, limit = self._queue.popleft()
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                w.conn.send((task_id, blob))
            except OSError:  # the idle worker had died: the task goes to its successor
                self._queue.appendleft((task_id, fut, blob, limit))
                self._replace(w)
                continue
            w.task = (task_id, fut, None if limit is None else time.monotonic() + limit,
                      limit)

    def _collect(self, w: _Worker, ready: set) -> None:
        if w.task is not None and w.conn in ready:
            try:
                task_id, ok, payload = w.conn.recv()
            except (EOFError, OSError):
                pass  # it died: its sentinel says so below
            else:
                fut = w.task[1]
                w.task = None
                if ok:
                    fut.set_result(payload)
                else:
                    fut.set_exception(_raise_from_payload(payload))
                return
        if w.task is not None and w.task[2] is not None and time.monotonic() >= w.task[2]:
            fut, limit = w.task[1], w.task[3]
            pid = w.process.pid
            w.task = None
            self._replace(w)
            fut.set_exception(TaskTimeoutError(
                f"the task ran past its limit of {limit:g} s; its worker (pid {pid}) was "
                "killed"))
            return
        if w.process.sentinel in ready or not w.process.is_alive():
            w.process.join(10.0)
            code, pid = w.process.exitcode, w.process.pid
            task, w.task = w.task, None
            self._replace(w)
            if task is not None:
                task[1].set_exception(WorkerDiedError(
                    f"the worker process (pid {pid}) died running the task (exit code "
                    f"{code}{_signal_name(code)})"))

    def _replace(self, w: _Worker) -> None:
        w.kill()
        i = self._crew.index(w)
        if self._closing and not self._queue:
            self._crew.pop(i)
        else:
            self._crew[i] = _Worker(self._ctx, self._pid)

    def _fail_all(self, exc: BaseException) -> None:
        for w in self._crew:
            if w.task is not None and not w.task[1].done():
                w.task[1].set_exception(exc)
            w.task = None
        while self._queue:
            fut = self._queue.popleft()[1]
            if not fut.cancel() and not fut.done():
                fut.set_exception(exc)

    def _stop_workers(self) -> None:
        with self._lock:
            crew, self._crew = self._crew, []
            self._closing = True
        for w in crew:
            if not self._killing:
                with contextlib.suppress(OSError):
                    w.conn.send(None)
                w.process.join(10.0)
            w.kill()
        self._wake_r.close()
        with self._lock:
            self._wake_w.close()


@atexit.register
def _terminate_live_pools() -> None:
    """At exit, kill the workers of pools left open (before multiprocessing joins them)."""
    for pool in list(_live_pools):
        pool.terminate()


def _signal_name(code: int | None) -> str:
    if code is None or code >= 0:
        return ""
    try:
        return f", {signal.Signals(-code).name}"
    except ValueError:
        return ""
