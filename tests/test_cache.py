"""numba's cache lives in a user cache folder keyed by the sources, never in the package.

The subprocess tests run ``python -c`` with the environment of this process (so they
share its cache folder: warm after the first compilation) and check where numba wrote,
and that a second process loads the integrator loop from the disk cache instead of
compiling it (``cache_hits``, no ``cache_misses``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest

import crane_lti
from crane_lti import cache
from crane_lti.simulation.integrator import compiled_loop
from crane_lti.simulation.rhs import dependent_guard, dependent_rhs

PACKAGE = Path(crane_lti.__file__).resolve().parent

CHILD = r"""
import json, sys
import numpy as np
{pre}
import crane_lti, numba
from crane_lti import cache
from crane_lti import DependentModel, simulate
from crane_lti.simulation.integrator import compiled_loop
from crane_lti.simulation.rhs import dependent_guard, dependent_rhs
res = simulate(DependentModel(), (0.0, 0.5), np.array([0.0, 0.0, 0.3, 22.0, 0, 0, 0, 0]),
               np.zeros(4))
st = compiled_loop(dependent_rhs, None, dependent_guard).stats
print(json.dumps({{"numba_dir": numba.config.CACHE_DIR, "cache_dir": str(cache.cache_dir()),
                  "hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "th2": float(res["th2"][-1])}}))
"""


def _child(env: dict, pre: str = "") -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD.format(pre=pre)], env=env,
                         capture_output=True, text=True, timeout=900, cwd=os.getcwd())
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(extra)
    return env


def _numba_files_newer_than(root: Path, t0: float) -> list[Path]:
    return [p for pat in ("*.nbi", "*.nbc") for p in root.rglob(pat)
            if p.stat().st_mtime >= t0]


def test_this_process_caches_outside_the_package():
    if os.environ.get("NUMBA_CACHE_DIR"):
        pytest.skip("NUMBA_CACHE_DIR is set: numba uses it as it is")
    where = Path(numba.config.CACHE_DIR).resolve()
    assert where == (cache.cache_dir() / "numba").resolve()
    assert PACKAGE not in where.parents, "the numba cache must not be inside the package"
    assert cache.source_key() in str(where)


def test_a_fresh_process_writes_no_cache_file_into_the_package_and_hits_the_cache():
    """Two fresh processes: nothing lands under the package; the second one loads the
    integrator loop from the disk cache (a hit, no compilation)."""
    t0 = time.time() - 1.0
    first = _child(_env())
    second = _child(_env(), pre="import numba  # numba first: the folder must still hold")
    assert _numba_files_newer_than(PACKAGE, t0) == [], "numba wrote into the package"
    for run in (first, second):
        assert Path(run["numba_dir"]).resolve() == (Path(run["cache_dir"]) / "numba").resolve()
        assert PACKAGE not in Path(run["numba_dir"]).resolve().parents
    assert second["hits"] >= 1 and second["misses"] == 0, second
    # exact by construction: the same compiled code on the same inputs in one machine
    assert first["th2"] == second["th2"]


def test_a_user_numba_cache_dir_is_respected(tmp_path):
    run = _child(_env(NUMBA_CACHE_DIR=str(tmp_path)))
    assert Path(run["numba_dir"]) == tmp_path
    # the generated loops go to a keyed folder under the user's cache folder
    assert Path(run["cache_dir"]).parent == tmp_path / "crane_lti"
    assert list(tmp_path.rglob("*.nbi")), "numba wrote nothing into NUMBA_CACHE_DIR"


def test_source_key_follows_the_compiled_sources(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "kern.py").write_text("from numba import njit\n")
    (pkg / "plain.py").write_text("x = 1\n")
    k0 = cache.source_key(pkg)
    (pkg / "plain.py").write_text("x = 2\n")  # not compiled: same key
    assert cache.source_key(pkg) == k0
    (pkg / "kern.py").write_text("from numba import njit  # changed\n")
    assert cache.source_key(pkg) != k0
    assert cache.source_key() == cache.source_key(PACKAGE)


def test_prune_removes_only_old_folders_of_other_keys(tmp_path):
    keep, recent, old = tmp_path / "keep", tmp_path / "recent", tmp_path / "old"
    for p in (keep, recent, old):
        p.mkdir()
        (p / ".last_used").touch()
    past = time.time() - (cache.PRUNE_AFTER_DAYS + 1) * 86400.0
    os.utime(old / ".last_used", (past, past))
    os.utime(keep / ".last_used", (past, past))  # the folder in use is never removed
    cache.prune(tmp_path, keep)
    assert keep.exists() and recent.exists() and not old.exists()


def test_loops_of_package_functions_are_files_others_are_in_memory():
    run = compiled_loop(dependent_rhs, None, dependent_guard)
    assert compiled_loop(dependent_rhs, None, dependent_guard) is run  # memoized
    path = Path(run.py_func.__code__.co_filename)
    assert path.parent == cache.loops_dir() and path.exists()

    @numba.njit
    def toy(t, y, args, dy):
        dy[0] = -y[0]
        return True

    mem = compiled_loop(toy)
    assert mem.py_func.__code__.co_filename == "<crane_lti integrator loop>"
    from crane_lti.simulation import DOP853, integrate

    r = integrate(toy, DOP853, np.array([1.0]), 0.0, 1.0, (), rtol=1e-10, atol=1e-12)
    # closed form exp(-1); DOP853 at rtol 1e-10 keeps about 1e-10 relative
    assert abs(r.y_end[0] - np.exp(-1.0)) < 1e-9
