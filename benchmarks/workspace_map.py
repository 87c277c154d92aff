"""Cost of the workspace map: the analysis alone and with the design at every pose.

Printed, one line each:

* :func:`crane_lti.workspace_analysis` (trims, headroom, eigenvalues, PBH margins) on a
  6 x 6 grid of (th2, s), per pose;
* :func:`crane_lti.report.workspace_section.workspace_section` (the map of the default
  design, its figure) at the ``quick`` (3 x 3) and ``full`` (5 x 4) levels of
  ``crane-lti reproduce``: the time the workspace section adds to a run;
* the feasible and unstable poses of the full grid.

The last line is a JSON object. ``python benchmarks/workspace_map.py``.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

import crane_lti as cl
from crane_lti.report.workspace_section import GRIDS, workspace_section
from crane_lti.simulation.actuators import DEFAULT_LIMITS


def main() -> dict:
    out: dict = {}
    th2, s = np.linspace(0.0, 0.8, 6), np.linspace(18.0, 28.0, 6)
    tic = time.perf_counter()
    ws = cl.workspace_analysis(th2, s, limits=DEFAULT_LIMITS)
    out["analysis_s_per_pose"] = (time.perf_counter() - tic) / ws.feasible.size
    print(f"workspace_analysis 6 x 6: {out['analysis_s_per_pose'] * 1e3:.2f} ms per pose")
    for level in GRIDS:
        with tempfile.TemporaryDirectory() as d:
            tic = time.perf_counter()
            res, _ = workspace_section(cl.CraneParams(), level, Path(d))
            out[f"section_{level}_s"] = time.perf_counter() - tic
        print(f"workspace section, {level} ({len(res['th2'])} x {len(res['s'])}): "
              f"{out[f'section_{level}_s']:.2f} s ({res['n_designed']} designs)")
    out["feasible"] = [(p["th2"], p["s"]) for p in res["poses"] if p["feasible"]]
    out["unstable"] = [(p["th2"], p["s"]) for p in res["poses"] if p["unstable"]]
    print("full grid, open-loop unstable (th2, s):", out["unstable"])
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
