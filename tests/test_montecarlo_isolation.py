"""Issue 16, "nothing lost, nothing runaway": Monte Carlo runs isolated, workers that end
with their parent, an aggregate that says what it covers, a dask address that is named.

Every test that starts processes bounds its wait (a thread join, a subprocess timeout, a
polling deadline), so that a bug fails the test instead of hanging the suite.
"""

from __future__ import annotations

import concurrent.futures
import json
import math
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

import pytest

from crane_lti.validation import (
    MonteCarloError,
    MonteCarloResult,
    RunFailure,
    RunFailureWarning,
    TaskTimeoutError,
    WorkerDiedError,
    WorkerPool,
    fault_run,
    open_executor,
    run_monte_carlo,
    spawn_seeds,
)

ROOT = Path(__file__).resolve().parents[1]
SEED, N = 16, 6
SEEDS = spawn_seeds(SEED, N)
KINDS = {"raise": "error", "exit": "crashed", "hang": "timed_out"}
LIMIT_S = 3.0  # the per-run limit of the tests where a run hangs
BOUND_S = 240.0  # the longest any Monte Carlo here may take before the test fails


def _bounded(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` in a thread joined with a timeout: (value, warnings)."""
    box: dict = {}

    def target():
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                box["value"] = fn(*args, **kwargs)
            box["warnings"] = [str(w.message) for w in caught
                               if issubclass(w.category, RunFailureWarning)]
        except BaseException as exc:  # noqa: B036 - re-raised in the test's thread
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(BOUND_S)
    assert not t.is_alive(), f"{fn.__name__} did not end within {BOUND_S} s"
    if "error" in box:
        raise box["error"]
    return box["value"], box["warnings"]


def _expected(i: int) -> dict:
    """Run i of fault_run without a fault, computed here."""
    out = fault_run({}, SEEDS[i])
    out.pop("pid")
    return {"run": i, "seed": SEEDS[i], **out}


def _check_kept(res: MonteCarloResult, failed: dict[int, str]) -> None:
    """The runs not in ``failed`` ({run: kind}) are kept exactly; the others are named."""
    assert res.n_requested == N and res.seeds == SEEDS
    assert [(f.run, f.seed, f.kind) for f in res.failures] == [
        (i, SEEDS[i], kind) for i, kind in sorted(failed.items())]
    assert [{k: v for k, v in r.items() if k != "pid"} for r in res.runs] == [
        _expected(i) for i in range(N) if i not in failed]
    assert res.n_completed == N - len(failed) and res.n_failed == len(failed)
    assert res.aggregate()["value"]["n"] == N - len(failed)


# ----------------------------------------------------------------------------- run 3
@pytest.mark.parametrize("fault", ["raise", "exit", "hang"])
def test_run_3_raises_exits_or_hangs_and_the_other_runs_are_kept(fault, tmp_path):
    journal = tmp_path / "runs.jsonl"
    res, warned = _bounded(run_monte_carlo, fault_run, {SEEDS[3]: fault}, N, SEED,
                           workers=2, progress=False, run_timeout_s=LIMIT_S, journal=journal)
    _check_kept(res, {3: KINDS[fault]})
    (f,) = res.failures
    assert f.error_type == {"raise": "RuntimeError", "exit": "WorkerDiedError",
                            "hang": "TaskTimeoutError"}[fault]
    if fault == "raise":
        assert f"raised on purpose for seed {SEEDS[3]}" in f.message
        assert "fault_run" in f.traceback  # the worker's traceback travels with it
    elif fault == "exit":
        assert "exit code 3" in f.message
    else:
        assert f"limit of {LIMIT_S:g} s" in f.message and "killed" in f.message
    # the warning names run 3 and its seed
    assert len(warned) == 1 and f"run 3 (seed {SEEDS[3]})" in warned[0]
    assert warned[0].startswith("1 of 6 runs failed")
    # the journal: a header, a line per run as it finished, the closing line
    lines = [json.loads(x) for x in journal.read_text().splitlines()]
    assert lines[0]["journal"] == "crane_lti.monte_carlo" and lines[0]["seeds"] == list(SEEDS)
    assert lines[-1] == {"finished": True, "n_completed": 5, "n_failed": 1}
    body = sorted(lines[1:-1], key=lambda x: x["run"])
    assert [x["run"] for x in body] == list(range(N))
    assert body[3]["status"] == KINDS[fault] and body[3]["seed"] == SEEDS[3]
    assert all(body[i]["result"]["value"] == _expected(i)["value"] for i in (0, 1, 2, 4, 5))


def test_a_raise_an_exit_and_a_hang_in_one_study():
    faults = {SEEDS[1]: "raise", SEEDS[3]: "exit", SEEDS[4]: "hang"}
    res, warned = _bounded(run_monte_carlo, fault_run, faults, N, SEED, workers=2,
                           progress=False, run_timeout_s=LIMIT_S)
    _check_kept(res, {1: "error", 3: "crashed", 4: "timed_out"})
    assert warned[0].startswith("3 of 6 runs failed: run 1")


@pytest.mark.parametrize("fault", ["raise", "exit", "hang"])
def test_a_passed_process_pool_isolates_run_3_too(fault):
    """A plain ProcessPoolExecutor: a death breaks it, and the unfinished runs rerun on
    a fresh WorkerPool, where the crash is its run's alone; a late run's pool is killed."""
    with concurrent.futures.ProcessPoolExecutor(2) as pool:
        res, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[3]: fault}, N, SEED,
                          executor=pool, progress=False, run_timeout_s=LIMIT_S)
    _check_kept(res, {3: KINDS[fault]})


def test_a_thread_pool_records_a_run_that_raises():
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        res, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[3]: "raise"}, N, SEED,
                          executor=pool, progress=False)
    _check_kept(res, {3: "error"})


@pytest.mark.xdist_group("dask")
@pytest.mark.slow
def test_a_dask_local_cluster_isolates_run_3():
    pytest.importorskip("distributed")
    with open_executor("dask", workers=2) as client:
        res, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[3]: "raise"}, N, SEED,
                          executor=client, progress=False)
        _check_kept(res, {3: "error"})
        # a worker death: dask retries the task on other workers, then gives up on it
        res, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[3]: "exit"}, N, SEED,
                          executor=client, progress=False, run_timeout_s=BOUND_S / 2)
        _check_kept(res, {3: "crashed"})
        assert res.failures[0].error_type == "KilledWorker"
    # a hang, last in the study: it is cancelled and its worker restarted
    with open_executor("dask", workers=2) as client:
        res, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[5]: "hang"}, N, SEED,
                          executor=client, progress=False, run_timeout_s=20.0)
        _check_kept(res, {5: "timed_out"})
        assert "restarted" in res.failures[0].message


def test_every_run_failing_raises_with_the_failures(tmp_path):
    faults = dict.fromkeys(SEEDS[:3], "raise")
    with pytest.raises(MonteCarloError, match=r"^no run finished: 3 of 3 runs failed: "
                                              rf"run 0 \(seed {SEEDS[0]}\): error: ") as info:
        _bounded(run_monte_carlo, fault_run, faults, 3, SEED, workers=2, progress=False,
                 journal=tmp_path / "j.jsonl")
    assert [f.run for f in info.value.result.failures] == [0, 1, 2]
    assert "\n" not in str(info.value)
    last = json.loads((tmp_path / "j.jsonl").read_text().splitlines()[-1])
    assert last == {"finished": True, "n_completed": 0, "n_failed": 3}


def test_results_are_the_same_with_and_without_a_failure():
    """Bit for bit: a failing run changes no other run's numbers, on 1 or 2 workers."""
    clean, _ = _bounded(run_monte_carlo, fault_run, {}, N, SEED, workers=1, progress=False)
    failing, _ = _bounded(run_monte_carlo, fault_run, {SEEDS[2]: "exit"}, N, SEED,
                          workers=2, progress=False)
    strip = [{k: v for k, v in r.items() if k != "pid"} for r in clean.runs]
    assert [r for r in strip if r["run"] != 2] == [
        {k: v for k, v in r.items() if k != "pid"} for r in failing.runs]


# ----------------------------------------------------------------------------- the pool
def _sleep_then_pid(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def test_worker_pool_isolates_each_task():
    with WorkerPool(2) as pool:
        first = set(pool.pids())
        assert len(first) == 2
        ok = pool.submit(_sleep_then_pid, 0.0)
        bad = pool.submit(int, "x")
        dies = pool.submit(os._exit, 4)
        late = pool.submit_limited(1.0, time.sleep, 600)
        assert ok.result(BOUND_S) in first
        with pytest.raises(ValueError, match="invalid literal"):
            bad.result(BOUND_S)
        with pytest.raises(WorkerDiedError, match="exit code 4"):
            dies.result(BOUND_S)
        with pytest.raises(TaskTimeoutError, match="limit of 1 s"):
            late.result(BOUND_S)
        # the dead and the killed worker were replaced: the pool still has 2, and works
        after = set(pool.pids())
        assert len(after) == 2 and after != first
        assert pool.submit(_sleep_then_pid, 0.0).result(BOUND_S) in after
        with pytest.raises(Exception, match="pickle"):
            pool.submit(lambda: 1)  # not picklable: refused at once
    with pytest.raises(RuntimeError, match="shut down"):
        pool.submit(int, "1")
    for pid in after:
        assert _gone_within(pid, 30.0), "shutdown left a worker running"


def test_worker_pool_terminates_on_an_exception():
    with pytest.raises(KeyboardInterrupt):
        with WorkerPool(1) as pool:
            busy = pool.submit(time.sleep, 600)
            (pid,) = pool.pids()
            deadline = time.monotonic() + BOUND_S
            while not busy.running() and time.monotonic() < deadline:
                time.sleep(0.01)
            raise KeyboardInterrupt
    assert _gone_within(pid, 30.0)
    with pytest.raises(WorkerDiedError, match="terminated"):
        busy.result(5.0)


# ----------------------------------------------------------------------------- SIGKILL
def _alive(pid: int) -> bool:
    """Whether pid is a live process (a zombie waiting for its reaper is dead)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rpartition(")")[2].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def _gone_within(pid: int, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not _alive(pid):
            return True
        time.sleep(0.1)
    return not _alive(pid)


PARENTS = {
    # a WorkerPool, its two workers busy: one asleep, one in a long C call that holds
    # the GIL (no thread of the worker can run: only the kernel's signal ends it)
    "worker_pool": """
        pool = WorkerPool(2)
        pids = list(pool.pids())
        pool.submit(time.sleep, 600)
        pool.submit(sum, range(10**13))
        time.sleep(1.0)
    """,
    # a plain process pool with die_with_parent as its initializer
    "process_pool_initializer": """
        pool = concurrent.futures.ProcessPoolExecutor(1, initializer=die_with_parent)
        pids = [pool.submit(os.getpid).result()]
        pool.submit(time.sleep, 600)
    """,
    # a plain process pool that run_monte_carlo has used (its runs set the watch)
    "process_pool_after_monte_carlo": """
        pool = concurrent.futures.ProcessPoolExecutor(1)
        res = run_monte_carlo(fault_run, {}, 2, 0, executor=pool, progress=False)
        pids = sorted({r["pid"] for r in res.runs})
        pool.submit(time.sleep, 600)
    """,
    # the control: an unprotected process pool's worker outlives its parent (the bug)
    "unprotected_process_pool": """
        pool = concurrent.futures.ProcessPoolExecutor(1)
        pids = [pool.submit(os.getpid).result()]
        pool.submit(time.sleep, 600)
    """,
    # a dask LocalCluster of open_executor (its workers preload die_with_parent), one
    # worker in a long C call that holds the GIL (dask's own watch of its parent, a
    # thread, cannot run there)
    "dask_local_cluster": """
        ctx = open_executor("dask", workers=2)
        client = ctx.__enter__()
        pids = sorted(client.run(os.getpid).values())
        client.submit(sum, range(10**13), pure=False)
        client.submit(time.sleep, 600, pure=False)
        time.sleep(1.0)
    """,
}


def _parent_script(body: str) -> str:
    return textwrap.dedent("""
        import concurrent.futures, json, os, sys, time
        from crane_lti.validation import (WorkerPool, die_with_parent, fault_run,
                                          open_executor, run_monte_carlo)

        if __name__ == "__main__":
    """) + textwrap.indent(textwrap.dedent(body), "    ") + textwrap.indent(
        'print(json.dumps(pids), flush=True)\ntime.sleep(600)\n', "    ")


def _start_parent(tmp_path: Path, body: str) -> tuple[subprocess.Popen, list[int]]:
    script = tmp_path / "parent.py"
    script.write_text(_parent_script(body))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    box: dict = {}
    reader = threading.Thread(target=lambda: box.setdefault("line", proc.stdout.readline()),
                              daemon=True)
    reader.start()
    reader.join(BOUND_S)
    if not box.get("line"):
        proc.kill()
        _, err = proc.communicate(timeout=30)
        pytest.fail(f"the parent did not report its workers: {err[-2000:]}")
    return proc, json.loads(box["line"])


@pytest.mark.parametrize("parent", [
    "worker_pool", "process_pool_initializer", "process_pool_after_monte_carlo",
    "unprotected_process_pool",
    pytest.param("dask_local_cluster", marks=[pytest.mark.slow,
                                              pytest.mark.xdist_group("dask")]),
])
@pytest.mark.skipif(os.name != "posix", reason="SIGKILL is POSIX")
def test_workers_end_when_their_parent_is_killed(parent, tmp_path):
    if parent == "dask_local_cluster":
        pytest.importorskip("distributed")
    proc, pids = _start_parent(tmp_path, PARENTS[parent])
    try:
        assert pids and all(_alive(p) for p in pids)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        control = parent == "unprotected_process_pool"
        gone = {p: _gone_within(p, 5.0 if control else 30.0) for p in pids}
        if control:
            # the test can tell: without the watch, the worker is left running
            assert not any(gone.values()), "the control's worker died: the test is blind"
        else:
            assert all(gone.values()), f"workers left running: {gone}"
    finally:
        for p in pids:  # (a survivor holds the parent's output pipes open)
            if _alive(p):
                os.kill(p, signal.SIGKILL)
        proc.kill()
        proc.communicate(timeout=30)


def test_a_killed_study_keeps_its_finished_runs_in_the_journal(tmp_path):
    """SIGKILL the parent while run 5 hangs: runs 0-4 are in the journal, no worker
    is left, and every line is whole JSON."""
    journal = tmp_path / "runs.jsonl"
    body = f"""
        seeds = __import__("crane_lti").validation.spawn_seeds({SEED}, {N})
        pool = WorkerPool(2)
        pids = list(pool.pids())
        import threading
        threading.Thread(target=run_monte_carlo, args=(fault_run, {{seeds[5]: "hang"}},
                         {N}, {SEED}), kwargs=dict(executor=pool, progress=False,
                         journal={str(journal)!r}), daemon=True).start()
        while not os.path.exists({str(journal)!r}) or open({str(journal)!r}).read().count(
                "\\n") < 6:
            time.sleep(0.05)
    """
    proc, pids = _start_parent(tmp_path, body)
    try:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        assert all(_gone_within(p, 30.0) for p in pids)
    finally:
        for p in pids:  # (a survivor holds the parent's output pipes open)
            if _alive(p):
                os.kill(p, signal.SIGKILL)
        proc.kill()
        proc.communicate(timeout=30)
    lines = [json.loads(x) for x in journal.read_text().splitlines()]
    assert "finished" not in lines[-1]
    assert sorted(x["run"] for x in lines[1:]) == [0, 1, 2, 3, 4]
    assert all(x["status"] == "ok" and x["result"]["value"] == _expected(x["run"])["value"]
               for x in lines[1:])


# ----------------------------------------------------------------------------- aggregate
def _result(*rows: dict) -> MonteCarloResult:
    runs = tuple({"run": i, "seed": 100 + i, **r} for i, r in enumerate(rows))
    return MonteCarloResult(seed=0, seeds=tuple(100 + i for i in range(len(rows))),
                            runs=runs)


def test_the_aggregate_states_its_runs_and_flags_what_it_leaves_out():
    res = _result({"a": 1.0, "b": 1.0, "c": 1.0, "d": 2.0, "ok": True},
                  {"a": 3.0, "b": "high", "c": math.nan, "ok": False},
                  {"a": 5.0, "b": None, "c": math.inf, "d": 4.0, "ok": True},
                  {"a": 7.0, "b": 2.0, "c": -math.inf, "d": [1, 2], "ok": True})
    agg = res.aggregate()
    assert agg["a"] == {"n": 4, "mean": 4.0, "std": pytest.approx(2.581988897),
                        "min": 1.0, "max": 7.0}
    assert agg["b"] == {"n": 2, "mean": 1.5, "std": pytest.approx(0.7071067812), "min": 1.0,
                        "max": 2.0, "non_numeric": [1, 2]}
    assert agg["c"] == {"n": 1, "mean": 1.0, "std": 0.0, "min": 1.0, "max": 1.0,
                        "nan": [1], "inf": [2, 3]}
    assert agg["d"] == {"n": 2, "mean": 3.0, "std": pytest.approx(1.414213562), "min": 2.0,
                        "max": 4.0, "missing": [1], "non_numeric": [3]}
    assert agg["ok"]["mean"] == 0.75 and agg["ok"]["n"] == 4
    assert math.isnan(res.table()["c"][1]) and math.isnan(res.table()["d"][3])
    # strict: refused, naming the column, the run and its seed
    with pytest.raises(ValueError, match=r"column 'b' is non-numeric in run 1 \(seed 101\): "
                                         r"'high' and 1 more"):
        res.aggregate(strict=True)
    with pytest.raises(ValueError, match=r"column 'c' is nan in run 1 \(seed 101\)"):
        _result({"c": 1.0}, {"c": math.nan}).aggregate(strict=True)
    with pytest.raises(ValueError, match=r"column 'd' is missing in run 1 \(seed 101\)$"):
        _result({"d": 1.0}, {}).aggregate(strict=True)
    assert _result({"a": 1.0}, {"a": 2.0}).aggregate(strict=True)["a"]["n"] == 2
    # a column with no finite value has no statistics, and says so
    assert _result({"e": math.nan}).aggregate()["e"] == {
        "n": 0, "mean": None, "std": None, "min": None, "max": None, "nan": [0]}
    d = _result({"a": 1.0, "name": "x"}).to_dict()
    assert d["not_aggregated"] == {"name": "str"}
    assert (d["n_runs"], d["n_completed"], d["n_failed"]) == (1, 1, 0)


def test_nan_and_inf_of_a_run_are_flagged_in_the_results(tmp_path):
    journal = tmp_path / "runs.jsonl"
    faults = {SEEDS[1]: "nan", SEEDS[2]: "inf", SEEDS[4]: "text", SEEDS[5]: "missing"}
    res, _ = _bounded(run_monte_carlo, fault_run, faults, N, SEED, workers=2,
                      progress=False, journal=journal)
    assert res.n_failed == 0
    agg = res.aggregate()["value"]
    assert (agg["n"], agg["nan"], agg["inf"], agg["non_numeric"], agg["missing"]) == (
        2, [1], [2], [4], [5])
    assert agg["mean"] == pytest.approx((_expected(0)["value"] + _expected(3)["value"]) / 2)
    lines = {x["run"]: x for x in map(json.loads, journal.read_text().splitlines()[1:-1])}
    assert lines[1]["nonfinite"] == {"value": "nan"} and lines[1]["result"]["value"] is None
    assert lines[2]["nonfinite"] == {"value": "inf"}
    # the journal is strict JSON (no NaN or Infinity tokens)
    assert "NaN" not in journal.read_text() and "Infinity" not in journal.read_text()


def test_run_failure_record():
    f = RunFailure(3, 12, "timed_out", "TaskTimeoutError", "past\nits limit")
    assert f.describe() == "run 3 (seed 12): timed_out: TaskTimeoutError: past its limit"
    assert f.to_dict()["kind"] == "timed_out"
    with pytest.raises(ValueError, match="kind must be one of"):
        RunFailure(3, 12, "lost", "X", "y")


# ----------------------------------------------------------------------------- dask address
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_dask_address_is_named():
    pytest.importorskip("distributed")
    addr = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(ConnectionError, match=f"dask scheduler at '{addr}': nothing answers"):
        with open_executor("dask", address=addr, connect_timeout_s=2.0):
            pass


@pytest.mark.parametrize("reply", [b"HTTP/1.1 200 OK\r\n\r\nnot dask" * 8, None],
                         ids=["another_protocol", "silent"])
def test_a_dask_address_that_is_not_a_scheduler_is_named(reply):
    """Another protocol (dask read its bytes as a 3 EiB frame) or a peer that accepts and
    says nothing (dask waited for ever): one ConnectionError naming the address."""
    pytest.importorskip("distributed")
    server = socket.create_server(("127.0.0.1", 0))
    conns = []

    def serve():
        while True:
            try:
                c, _ = server.accept()
            except OSError:
                return
            conns.append(c)
            if reply is not None:
                c.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    addr = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        with pytest.raises(ConnectionError, match=f"dask scheduler at '{addr}' within 2 s"):
            _bounded(lambda: open_executor("dask", address=addr,
                                           connect_timeout_s=2.0).__enter__())
    finally:
        server.close()
        for c in conns:
            c.close()
