"""Atomic output files and output-folder locks (crane_lti.outputs)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_lti.cli import main
from crane_lti.errors import OutputLockedError
from crane_lti.outputs import (
    LOCK_NAME,
    OutputLock,
    atomic_path,
    atomic_write,
    atomic_write_json,
)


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
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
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
                          capture_output=True, text=True, check=True, timeout=60)
    (tmp_path / LOCK_NAME).write_text(json.dumps(
        {"pid": int(dead.stdout), "host": socket.gethostname(), "what": "old"}))
    with OutputLock(tmp_path) as lock:
        owner = json.loads(lock.path.read_text())
        assert owner["pid"] == os.getpid()
    (tmp_path / LOCK_NAME).write_text("garbage")  # unreadable: stale
    with OutputLock(tmp_path):
        pass


# ---- issue 16: the runs use them -------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "report_waves.toml"


def _dead_pid() -> int:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True, timeout=60)
    return int(dead.stdout)


def _stale_lock(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / LOCK_NAME).write_text(json.dumps(
        {"pid": _dead_pid(), "host": socket.gethostname(), "what": "an old run"}))


def test_atomic_path_replaces_on_success_and_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "movie.mp4"
    target.write_bytes(b"old")
    with pytest.raises(OSError, match="ffmpeg died"), atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".mp4" and tmp != target
        tmp.write_bytes(b"half")
        raise OSError("ffmpeg died")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["movie.mp4"]
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["movie.mp4"]


@pytest.fixture(scope="module")
def short_run():
    from crane_lti import DependentModel, seed_initial_state, simulate
    from crane_lti.cases.scenarios import seed_inputs

    return simulate(DependentModel(), (0.0, 2.0), seed_initial_state(), seed_inputs(),
                    t_eval=np.arange(0.0, 2.5, 0.5))


def _fail_halfway(monkeypatch, module, name: str, first):
    """Replace ``module.name`` by a writer that writes ``first(args)`` and then fails."""
    def half(*args, **kwargs):
        first(*args)
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(module, name, half)


def test_simulation_result_save_is_atomic(short_run, tmp_path, monkeypatch):
    import csv

    csv_path, npz_path = tmp_path / "sim.csv", tmp_path / "sim.npz"
    short_run.save(csv_path)
    short_run.save(npz_path)
    old_csv, old_npz = csv_path.read_bytes(), npz_path.read_bytes()
    assert old_csv.startswith(b"t,") and np.load(npz_path)["t"].size == 5

    class HalfWriter:
        def __init__(self, fh):
            self.fh = fh

        def writerow(self, row):
            self.fh.write(",".join(row) + "\r\n")

        def writerows(self, rows):
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(csv, "writer", HalfWriter)
    with pytest.raises(OSError, match="No space left"):
        short_run.save(csv_path)
    _fail_halfway(monkeypatch, np, "savez", lambda fh, *a: fh.write(b"PK\x03\x04half"))
    with pytest.raises(OSError, match="No space left"):
        short_run.save(npz_path)
    monkeypatch.undo()
    assert csv_path.read_bytes() == old_csv and npz_path.read_bytes() == old_npz
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv", "sim.npz"]
    arr = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert np.allclose(arr["t"], short_run.t)


def test_animation_gif_is_atomic(short_run, tmp_path, monkeypatch):
    from PIL import Image

    path = short_run.animate(tmp_path / "a.gif", fps=2, speed=2.0, dpi=20)
    old = path.read_bytes()
    assert Image.open(path).n_frames == 3
    _fail_halfway(monkeypatch, Image.Image, "save", lambda im, fh, *a: fh.write(b"GIF89a"))
    with pytest.raises(OSError, match="No space left"):
        short_run.animate(path, fps=2, speed=2.0, dpi=20)
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_validate_into_a_held_folder_exits_1_with_one_line(tmp_path):
    """A second ``crane-lti validate`` process into a folder held by a run: status 1."""
    with OutputLock(tmp_path, "crane-lti validate"):
        r = subprocess.run(
            [sys.executable, "-m", "crane_lti.cli", "validate", str(SCENARIO), "--out",
             str(tmp_path), "--runs", "1", "--duration", "3", "--no-progress"],
            capture_output=True, text=True, timeout=300,
            env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert (tmp_path / LOCK_NAME).exists()  # the refused run leaves our lock alone
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0
    assert r.stderr.startswith("crane-lti: error: ")
    assert f"in use by crane-lti validate (pid {os.getpid()} on" in r.stderr
    assert not (tmp_path / "results.json").exists()


def test_reproduce_into_a_held_folder_is_refused_before_computing(tmp_path, monkeypatch):
    from crane_lti.report import run as report_run

    def never(*args, **kwargs):
        raise AssertionError("computed in a locked folder")

    monkeypatch.setattr(report_run, "problem1_results", never)
    with OutputLock(tmp_path, "crane-lti reproduce"):
        with pytest.raises(SystemExit) as info:
            main(["reproduce", "--out", str(tmp_path), "--no-figures", "--control", "off"])
        with pytest.raises(OutputLockedError, match=r"in use by crane-lti reproduce \(pid"):
            report_run.reproduce(tmp_path, figures=False)
    msg = str(info.value.code)
    assert "\n" not in msg and msg.startswith("crane-lti: error: ")
    assert f"in use by crane-lti reproduce (pid {os.getpid()} on" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_stale_lock_is_taken_over_by_validate(tmp_path, monkeypatch):
    """The lock of a dead run is replaced: the run goes on (to its own error here)."""
    from crane_lti.validation import run as validation_run

    seen = {}

    def design(sc):
        seen.update(json.loads((tmp_path / LOCK_NAME).read_text()))
        raise ValueError("design stopped by the test")

    _stale_lock(tmp_path)
    monkeypatch.setattr(validation_run, "design_controller", design)
    with pytest.raises(SystemExit, match="design stopped by the test"):
        main(["validate", str(SCENARIO), "--out", str(tmp_path), "--no-progress"])
    assert seen["pid"] == os.getpid() and seen["what"] == "crane-lti validate"
    assert not (tmp_path / LOCK_NAME).exists()  # released on the error


def test_reproduce_failing_in_its_first_section_exits_1_and_says_so(tmp_path, monkeypatch):
    from crane_lti.report import run as report_run

    def boom(*args, **kwargs):
        raise ValueError("no   such\nbranch")

    _stale_lock(tmp_path)  # taken over, too
    (tmp_path / "results.json").write_text('{"old": "run"}')
    monkeypatch.setattr(report_run, "problem1_results", boom)
    with pytest.raises(SystemExit, match="crane-lti: error: no such branch"):
        main(["reproduce", "--out", str(tmp_path), "--no-figures", "--control", "off"])
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["complete"] is False and res["missing"] == ["problem1", "problem2"]
    assert res["failed"] == {"section": "problem1", "error": "ValueError: no such branch"}
    assert "problem1" not in res and res["claims"] == [] and "params" in res
    md = (tmp_path / "report.md").read_text()
    assert md.startswith("# crane_lti: reproduction of the report")
    assert ("**Incomplete run:** section problem1 failed (ValueError: no such branch); "
            "missing: problem1, problem2") in md
    assert "## Problem 1" not in md
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md", "results.json"]


def test_reproduce_keeps_the_finished_sections_of_a_late_failure(tmp_path, monkeypatch):
    """Each section rewrites results.json; a failing last section keeps the others."""
    from crane_lti.report import run as report_run

    snapshots = []
    real_problem2 = report_run.problem2_results

    def problem2(*args, **kwargs):
        snapshots.append(json.loads((tmp_path / "results.json").read_text()))
        snapshots[-1]["md"] = (tmp_path / "report.md").read_text()
        return real_problem2(*args, **kwargs)

    def control(*args, **kwargs):
        snapshots.append(json.loads((tmp_path / "results.json").read_text()))
        raise ImportError("No module named 'osqp'")

    monkeypatch.setattr(report_run, "problem2_results", problem2)
    monkeypatch.setattr(report_run, "control_results", control)
    with pytest.raises(ImportError, match="osqp"):
        report_run.reproduce(tmp_path, figures=False, t_final=5.0, control="quick")
    after1, after2 = snapshots
    assert after1["complete"] is False and after1["missing"] == ["problem2", "control",
                                                                 "workspace", "maneuver"]
    assert "problem1" in after1 and "problem2" not in after1 and "failed" not in after1
    assert "## Problem 1" in after1["md"] and "## Problem 2" not in after1["md"]
    assert "missing: problem2, control, workspace, maneuver" in after1["md"]
    assert after2["missing"] == ["control", "workspace", "maneuver"] and "problem2" in after2
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["complete"] is False and res["missing"] == ["control", "workspace", "maneuver"]
    assert res["failed"] == {"section": "control", "error": "ImportError: No module named 'osqp'"}
    assert {"problem1", "problem2", "claims", "units"} <= set(res) and "control" not in res
    assert res["problem2"] == after2["problem2"] and len(res["claims"]) > 10
    md = (tmp_path / "report.md").read_text()
    assert ("**Incomplete run:** section control failed (ImportError: No module named "
            "'osqp'); missing: control, workspace, maneuver") in md
    assert "## Problem 1" in md and "## Problem 2" in md
    assert not (tmp_path / LOCK_NAME).exists()


def test_reproduce_checks_the_control_level_first(tmp_path):
    from crane_lti.report.run import reproduce

    with pytest.raises(ValueError, match="control must be 'off' or one of 'quick', 'full'"):
        reproduce(tmp_path / "out", control="fast")
    assert not (tmp_path / "out").exists()
