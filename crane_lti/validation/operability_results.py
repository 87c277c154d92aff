"""An operability study's results: the run table, the operability per pose, the files.

From the records of the runs (:func:`~crane_lti.validation.operability.study_records`):

* :func:`study_table`: one row per run, sorted by grid index, with :data:`RUN_COLUMNS`
  (``meets_criterion`` evaluated here from the study's criterion, so a new criterion
  needs no new runs);
* :func:`pose_operability`: per pose, the operability (the probability-weighted share of
  the scatter cells where every run of every heading meets the criterion), the same per
  heading weighted by the heading weights, and the limiting Hs per Tp (the largest Hs
  whose cell and all smaller ones meet it; None if the smallest does not);
* :func:`write_results`: ``runs.csv`` (and ``runs.parquet`` with pyarrow),
  ``summary.json``, the figures and ``summary.md``, each written atomically.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from crane_lti.outputs import atomic_path, atomic_write_json, atomic_write_text
from crane_lti.plotting.operability import operability_figures
from crane_lti.validation.operability_summary import operability_summary
from crane_lti.validation.study_file import Study
from crane_lti.validation.summary import write_summary

__all__ = ["RUN_COLUMNS", "pose_operability", "study_table",
           "write_results"]

#: The identity columns of a run (what it is), in table order.
IDENTITY = ("th2", "s", "mL", "Hs", "Tp", "gamma", "heading", "seed")
#: What a record keeps of a run's results.
RESULT_KEYS = ("rms_closed", "reference", "rms_reference", "attenuation_db", "peak_M",
               "peak_F", "saturated_fraction", "stable", "peak_closed", "stroke_hit",
               "wall_s")
#: The columns of runs.csv, in order (``index``: the run's grid index, ``--cell INDEX``).
RUN_COLUMNS = ("index", *IDENTITY, "rms_closed", "reference", "rms_reference",
               "attenuation_db", "peak_M", "peak_F", "saturated_fraction", "stable",
               "meets_criterion", "wall_s", "error", "peak_closed", "stroke_hit")
#: Units of the columns (summary.json ``units``).
UNITS = {"th2": "rad", "s": "m", "mL": "kg", "Hs": "m", "Tp": "s", "gamma": "1",
         "heading": "rad", "rms_closed": "m", "rms_reference": "m", "attenuation_db": "dB",
         "peak_M": "N m", "peak_F": "N", "saturated_fraction": "1", "wall_s": "s",
         "peak_closed": "m"}


def study_table(study: Study, records: dict[int, dict]) -> list[dict]:
    """The table of the finished runs: one dict per run with :data:`RUN_COLUMNS`, by index.

    Parameters
    ----------
    study : Study
        The study (its criterion decides ``meets_criterion``).
    records : dict
        ``{index: record}`` (:func:`~crane_lti.validation.operability.study_records`).

    Returns
    -------
    list of dict
    """
    rows = []
    for i in sorted(records):
        rec = records[i]
        row = {"index": i, **rec["identity"], **dict.fromkeys(RESULT_KEYS),
               **(rec["result"] or {}), "error": rec["error"]}
        row["meets_criterion"] = study.criterion.meets(row)
        rows.append({k: row.get(k) for k in RUN_COLUMNS})
    return rows


def _grid(study: Study, rows: list[dict], key: str, fill) -> np.ndarray:
    """A column on the grid ``(poses, Hs, Tp, headings, seeds)`` (``fill`` where absent)."""
    a = np.full(study.shape, fill, dtype=type(fill))
    for r in rows:
        v = r[key]
        a[np.unravel_index(r["index"], study.shape)] = fill if v is None else v
    return a


def pose_operability(study: Study, rows: list[dict]) -> list[dict]:
    """Per pose: operability [%], per-heading operability [%], limiting Hs per Tp.

    A run without a row, or with an error, does not meet the criterion.

    Parameters
    ----------
    study : Study
        The study (scatter probabilities, heading weights).
    rows : list of dict
        :func:`study_table`.

    Returns
    -------
    list of dict
        ``{"th2", "s", "mL", "operability_percent", "operability_by_heading_percent",
        "limiting_Hs": {str(Tp): Hs or None}, "cells_ok": [[bool]] (Hs x Tp)}``.
    """
    meets = _grid(study, rows, "meets_criterion", False)
    cell_ok = meets.all(axis=(3, 4))
    heading_ok = meets.all(axis=4)
    w = np.asarray(study.heading_weights)
    out = []
    for p, pose in enumerate(study.poses):
        ok = cell_ok[p]
        limiting = {}
        for j, tp in enumerate(study.Tp):
            fails = ~ok[:, j]
            first = int(np.argmax(fails)) if fails.any() else len(study.Hs)
            limiting[str(float(tp))] = study.Hs[first - 1] if first > 0 else None
        by_heading = (study.probability[:, :, None] * w * heading_ok[p]).sum()
        out.append({"th2": pose["th2"], "s": pose["s"], "mL": pose["mL"],
                    "operability_percent": float(100.0 * (study.probability * ok).sum()),
                    "operability_by_heading_percent": float(100.0 * by_heading),
                    "limiting_Hs": limiting, "cells_ok": ok.tolist()})
    return out


def _csv_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return str(v)


def _write_tables(rows: list[dict], out: Path) -> list[str]:
    """runs.csv, and runs.parquet when pyarrow is installed; the names written."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(RUN_COLUMNS)
    w.writerows([[_csv_cell(r[k]) for k in RUN_COLUMNS] for r in rows])
    atomic_write_text(out / "runs.csv", buf.getvalue())
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return ["runs.csv"]
    table = pa.Table.from_pylist(rows)
    with atomic_path(out / "runs.parquet") as tmp:
        pq.write_table(table, tmp)
    return ["runs.csv", "runs.parquet"]


def _cell_rms(study: Study, rows: list[dict]) -> np.ndarray:
    """The worst RMS |P - P_ref| of each cell (over headings and seeds; NaN if none)."""
    rms = _grid(study, rows, "rms_closed", math.nan)
    with np.errstate(invalid="ignore"):
        worst = np.max(rms, axis=(3, 4))
    return worst


def write_results(study: Study, records: dict[int, dict], out: str | Path, *,
                  figures: bool = True, computed: int = 0, wall_time_s: float = 0.0) -> dict:
    """Write runs.csv (runs.parquet), summary.json, the figures and summary.md.

    Parameters
    ----------
    study : Study
        The study.
    records : dict
        Its records by index.
    out : str or pathlib.Path
        The output folder.
    figures : bool, optional
        Write the figures (default True).
    computed : int, optional
        Runs computed by this invocation (the others were resumed).
    wall_time_s : float, optional
        Wall time of this invocation [s].

    Returns
    -------
    dict
        What summary.json holds.
    """
    out = Path(out)
    rows = study_table(study, records)
    failed = [{"index": r["index"], "error": r["error"]} for r in rows if r["error"]]
    poses = pose_operability(study, rows)
    results = {
        "study": study.name, "description": study.description,
        "source": None if study.source is None else str(study.source),
        "n_runs": study.n_runs, "n_completed": len(rows) - len(failed),
        "n_failed": len(failed), "n_missing": study.n_runs - len(rows), "computed": computed,
        "criterion": study.criterion.as_dict(), "units": UNITS,
        "grid": {"Hs": list(study.Hs), "Tp": list(study.Tp), "gamma": study.gamma,
                 "headings": list(study.headings),
                 "heading_weights": list(study.heading_weights), "seeds": study.seeds,
                 "seed": study.seed, "run_seeds": list(study.run_seeds()),
                 "shape": ["poses", "Hs", "Tp", "headings", "seeds"]},
        "scatter": {"source": study.scatter_source,
                    "probability": study.probability.tolist()},
        "operability": poses, "failures": failed,
        "scenario": study.cell_scenario(0, check_files=False).to_dict(),
        "tables": _write_tables(rows, out), "wall_time_s": wall_time_s,
    }
    if figures:
        paths = operability_figures(study.Hs, study.Tp, _cell_rms(study, rows), poses,
                                    study.criterion.rms_P_max, out, name=study.name)
        results["figures"] = [p.name for p in paths]
    atomic_write_json(out / "summary.json", results)
    write_summary(results, out, compose=operability_summary)
    return results
