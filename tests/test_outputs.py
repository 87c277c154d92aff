"""Atomic output files and output-folder locks (crane_lti.outputs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from crane_lti.errors import OutputLockedError
from crane_lti.outputs import LOCK_NAME, OutputLock, atomic_write, atomic_write_json


def test_a_write_that_fails_halfway_leaves_the_old_file_intact(tmp_path):
    path = tmp_path / "results.json"
    atomic_write_json(path, {"good": 1})

    def half(fh):
        fh.write(b'{"new": ')
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        atomic_write(path, half)
    assert json.loads(path.read_text()) == {"good": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]  # no temp left


def test_a_file_size_limit_mid_write_leaves_the_old_file_intact(tmp_path):
    """``ulimit -f 2`` (RLIMIT_FSIZE 2048 bytes) in a child: the write fails, old file kept."""
    path = tmp_path / "results.json"
    atomic_write_json(path, {"good": 1})
    code = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048))\n"
        "from crane_lti.outputs import atomic_write_json\n"
        f"atomic_write_json({str(path)!r}, {{'big': 'x' * 100000}})\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode != 0 and "File too large" in run.stderr
    assert json.loads(path.read_text()) == {"good": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]


def test_nan_is_refused_in_json(tmp_path):
    with pytest.raises(ValueError, match="JSON compliant"):
        atomic_write_json(tmp_path / "x.json", {"a": float("nan")})
    assert not (tmp_path / "x.json").exists()


def test_new_files_are_world_readable(tmp_path):
    path = atomic_write_json(tmp_path / "x.json", [1])
    assert oct(path.stat().st_mode & 0o777) == oct(0o644)


def test_a_second_run_into_a_locked_folder_is_refused_with_one_line(tmp_path):
    with OutputLock(tmp_path, "crane-lti validate"):
        with pytest.raises(OutputLockedError, match=r"in use by crane-lti validate \(pid"):
            OutputLock(tmp_path).acquire()
    assert not (tmp_path / LOCK_NAME).exists()
    with OutputLock(tmp_path):  # free again
        pass


def test_a_stale_lock_is_taken_over(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    import socket

    (tmp_path / LOCK_NAME).write_text(json.dumps(
        {"pid": int(dead.stdout), "host": socket.gethostname(), "what": "old"}))
    with OutputLock(tmp_path) as lock:
        owner = json.loads(lock.path.read_text())
        assert owner["pid"] == os.getpid()
    (tmp_path / LOCK_NAME).write_text("garbage")  # unreadable: stale
    with OutputLock(tmp_path):
        pass
