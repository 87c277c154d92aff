"""A first call that must compile says so: one line on stderr, once per process.

``crane_lti.cache.note_compiling`` prints ``crane_lti: compiling the simulator once for
this machine (...) ...`` before a package integrator loop compiles when numba's disk
cache has no machine code of it for this machine (``has_cached_code``), once per
process, unless ``CRANE_LTI_QUIET`` is set. The subprocess test starts a fresh process
on an empty cache folder (``CRANE_LTI_CACHE_DIR``), which compiles two loops (with and
without projection) and prints the note once, then a second process on the same folder,
which loads them and prints nothing.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numba
import numpy as np
import pytest

from crane_lti import DependentModel, cache, simulate
from crane_lti.simulation.integrator import compiled_loop
from crane_lti.simulation.rhs import dependent_guard, dependent_rhs

NOTE = "crane_lti: compiling the simulator once for this machine"

CHILD = r"""
import numpy as np
from crane_lti import DependentModel, SimOptions, simulate
x0 = np.array([0.0, 0.0, 0.3, 22.0, 0.0, 0.0, 0.0, 0.0])
simulate(DependentModel(), (0.0, 0.2), x0, np.zeros(4))
simulate(DependentModel(), (0.0, 0.2), x0, np.zeros(4),
         options=SimOptions(stabilization="projection"))
print("done")
"""


def _child(cache_root) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", cache.QUIET_ENV)}
    env["CRANE_LTI_CACHE_DIR"] = str(cache_root)
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                         text=True, timeout=1800, cwd=os.getcwd())
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("done")
    return out


@pytest.mark.slow
def test_the_note_appears_once_when_compiling_and_not_when_cached(tmp_path):
    cold = _child(tmp_path)  # empty folder: both loops compile
    notes = [line for line in cold.stderr.splitlines() if line.startswith(NOTE)]
    assert len(notes) == 1, cold.stderr[-3000:]
    assert str(tmp_path) in notes[0] and f"{cache.QUIET_ENV}=1" in notes[0]
    warm = _child(tmp_path)  # the same folder: loaded from the disk cache
    assert NOTE not in warm.stderr, warm.stderr[-3000:]


def _uncompiled() -> SimpleNamespace:
    """A stand-in dispatcher whose cache index is empty (nothing compiled yet)."""
    index = SimpleNamespace(_load_index=dict)
    codegen = SimpleNamespace(magic_tuple=lambda: ("arch", "cpu", "features"))
    return SimpleNamespace(_cache=SimpleNamespace(_cache_file=index),
                           targetctx=SimpleNamespace(codegen=lambda: codegen))


@pytest.mark.parametrize("quiet,printed", [(None, True), ("0", True), ("", True),
                                           ("1", False), ("yes", False)])
def test_note_once_per_process_unless_quiet(quiet, printed, monkeypatch, capsys):
    monkeypatch.setattr(cache, "_NOTED", set())
    if quiet is None:
        monkeypatch.delenv(cache.QUIET_ENV, raising=False)
    else:
        monkeypatch.setenv(cache.QUIET_ENV, quiet)
    assert cache.has_cached_code(_uncompiled()) is False
    assert cache.note_compiling(_uncompiled()) is printed
    assert cache.note_compiling(_uncompiled()) is False  # once per process at most
    err = capsys.readouterr().err
    assert err.count(NOTE) == int(printed)
    if printed:
        assert err.count("\n") == 1 and err.rstrip().endswith("...")
        # docs/simulation.md quotes the line as printed
        line = err.strip().replace(str(cache.cache_dir()), "<folder>")
        assert f"    {line}\n" in (Path(__file__).parents[1] / "docs" / "simulation.md").read_text()


def test_has_cached_code_reads_numba_cache_index(monkeypatch, capsys):
    # a loop of this process after a run: its machine code is in the disk cache
    simulate(DependentModel(), (0.0, 0.01), np.array([0.0, 0.0, 0.3, 22.0, 0, 0, 0, 0]),
             np.zeros(4))
    run = compiled_loop(dependent_rhs, None, dependent_guard)
    assert cache.has_cached_code(run) is True
    capsys.readouterr()  # the run may have compiled (and said so) on a cold cache
    monkeypatch.setattr(cache, "_NOTED", set())
    monkeypatch.delenv(cache.QUIET_ENV, raising=False)
    assert cache.note_compiling(run) is False and capsys.readouterr().err == ""

    @numba.njit  # not cached: numba cannot tell, so no note
    def plain(x):
        return x + 1.0

    assert cache.has_cached_code(plain) is None
    assert cache.has_cached_code(object()) is None
