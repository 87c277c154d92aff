"""Cold start: ``import crane_lti`` and the seed scenario's first and second ``simulate``.

Each case runs in a fresh Python process (what a notebook kernel, a Monte Carlo worker
or a CLI call pays):

* ``empty``: a numba cache folder of its own, empty (``NUMBA_CACHE_DIR`` set to a new
  temporary folder), so everything compiles;
* ``warm``: the same folder again, now filled by the first case.

Timed in the child: ``import crane_lti``; then
``crane_lti.cases.scenarios.seed_scenario_simulation()`` (300 s of the dependent model with
the default method) twice. Every printed line but the last is one case; the last line
is one JSON object ``{"import_s", "first_simulate_s", "second_simulate_s", "cache"}``
per case, as ``{"empty": {...}, "warm": {...}}``.

Run: ``python benchmarks/cold_start.py``; ``--source DIR`` runs the children on the
checkout in DIR instead (e.g. an older commit, ``git worktree add DIR <commit>``), for a
comparison in one sitting.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, time
t0 = time.perf_counter()
import crane_lti
from crane_lti.cases.scenarios import seed_scenario_simulation
t1 = time.perf_counter()
seed_scenario_simulation()
t2 = time.perf_counter()
seed_scenario_simulation()
t3 = time.perf_counter()
print(json.dumps({"import_s": round(t1 - t0, 3), "first_simulate_s": round(t2 - t1, 3),
                  "second_simulate_s": round(t3 - t2, 3)}))
"""


def run_case(cache_dir: str, label: str, source: str | None = None) -> dict:
    """One fresh process with ``NUMBA_CACHE_DIR=cache_dir``; its timings."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    if source:
        env["PYTHONPATH"] = os.pathsep.join([source, env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                         text=True, check=True, timeout=1800, cwd=source or None)
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["cache"] = label
    return row


def main(source: str | None = None) -> dict:
    """Both cases, empty then warm, in one temporary cache folder."""
    with tempfile.TemporaryDirectory(prefix="crane_lti_cold_") as tmp:
        empty = run_case(tmp, "empty", source)
        print(json.dumps(empty), flush=True)
        warm = run_case(tmp, "warm", source)
        print(json.dumps(warm), flush=True)
    return {"empty": empty, "warm": warm}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", help="a checkout to run instead of the installed package")
    print(json.dumps(main(ap.parse_args().source)))
