"""Scatter diagrams: the probability of occurrence of each sea state (Hs, Tp) of a study.

A scatter diagram is a table of counts or probabilities over significant wave height
``Hs`` [m] (rows) and peak period ``Tp`` [s] (columns). :func:`read_scatter_csv` reads
one from a CSV file (first row ``Hs,<Tp1>,<Tp2>,...``, then one row per Hs
``<Hs>,<p1>,<p2>,...``) and :func:`scatter_on_grid` takes the probabilities of a
study's grid from it: every grid cell must be in the table (headers matched within
:data:`MATCH_TOL`), table cells outside the grid are dropped with a warning, and the
result is normalized over the grid's cells.

:func:`scatter_from_records` bins a record of sea states (hourly hindcast or buoy
values of Hs and Tz or Tp) into such a table; :func:`write_scatter_csv` writes one.

:data:`SHIPPED_TABLES` names the diagrams shipped with the package (``[scatter] table =
"<name>"``, read by :func:`shipped_table`): ``"ec_benchmark_A"``, ten years (1996-2005)
of hourly Hs and Tz of an NDBC buoy, dataset A of the OMAE 2019 benchmark on
environmental contours, binned by :func:`scatter_from_records` (docs/operability.md;
``examples/scatter_from_hindcast.py`` rebuilds it from the published file).
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from crane_lti.checks import as_array, as_float
from crane_lti.errors import ScenarioError
from crane_lti.outputs import atomic_write_text

__all__ = ["MATCH_TOL", "SHIPPED_TABLES", "ScatterTable", "read_scatter_csv",
           "scatter_from_records", "scatter_on_grid", "shipped_table", "tz_over_tp",
           "write_scatter_csv"]

#: Tolerance of matching a grid value to a table header [m or s].
MATCH_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ScatterTable:
    """Counts or probabilities of sea states over Hs (rows) and Tp (columns).

    Attributes
    ----------
    Hs : numpy.ndarray, shape (n,)
        Significant wave heights of the rows [m].
    Tp : numpy.ndarray, shape (m,)
        Peak periods of the columns [s].
    p : numpy.ndarray, shape (n, m)
        Counts or probabilities (>= 0, finite).
    source : str
        Where the table comes from (a file, or the publication).
    """

    Hs: np.ndarray
    Tp: np.ndarray
    p: np.ndarray
    source: str = ""


#: Published scatter diagrams shipped with the package: name -> source (the table is
#: ``crane_lti/validation/data/<name>.csv``).
SHIPPED_TABLES: dict[str, str] = {
    "ec_benchmark_A": (
        "dataset A of the OMAE 2019 benchmarking exercise on environmental contours "
        "(Haselsteiner et al. 2019, OMAE2019-96523; github.com/ec-benchmark-organizers/"
        "ec-benchmark): 82805 hourly sea states 1996-2005 of an NDBC buoy (Hs, Tz); "
        "Hs classes of 1 m labelled by their upper limit, Tp = Tz / tz_over_tp(3.3) in "
        "classes of 2 s labelled by their centre; counts of hours"),
}


def shipped_table(name: str, key: str = "scatter.table") -> ScatterTable:
    """A shipped scatter diagram by name (:data:`SHIPPED_TABLES`).

    Parameters
    ----------
    name : str
        Its name.
    key : str, optional
        The study key, for the message.

    Returns
    -------
    ScatterTable
        The shipped table; an unknown name is a ScenarioError listing the shipped ones.
    """
    if name not in SHIPPED_TABLES:
        raise ScenarioError(key, f"no shipped scatter diagram {name!r} (shipped: "
                            f"{', '.join(SHIPPED_TABLES)}; or give file = \"x.csv\")")
    text = resources.files("crane_lti.validation").joinpath(f"data/{name}.csv").read_text(
        encoding="utf-8")
    table = _parse_scatter(text, f"shipped table {name}", key)
    return ScatterTable(table.Hs, table.Tp, table.p, SHIPPED_TABLES[name])


def _cell(text: str, where: str, key: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ScenarioError(key, f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise ScenarioError(key, f"{where}: must be finite and >= 0, got {text!r}")
    return v


def read_scatter_csv(path: str | Path, key: str = "scatter.file") -> ScatterTable:
    """Read a scatter diagram from CSV (``Hs,<Tp1>,...`` then ``<Hs>,<p1>,...`` rows).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    key : str, optional
        The study key, for the messages.

    Returns
    -------
    ScatterTable

    Raises
    ------
    ScenarioError
        For a missing file, a bad header, a row of the wrong length, a value that is not a
        finite number >= 0, or a repeated Hs or Tp.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(key, f"no such file: {path}")
    return _parse_scatter(path.read_text(encoding="utf-8"), str(path), key)


def _parse_scatter(text: str, where: str, key: str) -> ScatterTable:
    """A scatter table from CSV text (``where`` names it in the messages)."""
    rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    if len(rows) < 2 or rows[0][0].strip() != "Hs" or len(rows[0]) < 2:
        raise ScenarioError(key, f"{where}: the first row must be Hs,<Tp1>,<Tp2>,... and one "
                            "row per Hs must follow")
    Tp = [_cell(c, f"{where} header column {j + 2}", key) for j, c in enumerate(rows[0][1:])]
    Hs, p = [], []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise ScenarioError(key, f"{where} row {i}: {len(row)} cells, the header has "
                                f"{len(rows[0])}")
        Hs.append(_cell(row[0], f"{where} row {i} (Hs)", key))
        p.append([_cell(c, f"{where} row {i} column {j + 2}", key)
                  for j, c in enumerate(row[1:])])
    for name, values in (("Hs", Hs), ("Tp", Tp)):
        if len(set(values)) != len(values):
            raise ScenarioError(key, f"{where}: a {name} value is repeated: {values}")
    return ScatterTable(np.array(Hs), np.array(Tp), np.array(p), where)


def _match(grid, header: np.ndarray, name: str, key: str) -> list[int]:
    """The table index of each grid value (within MATCH_TOL)."""
    out = []
    for v in grid:
        hit = np.flatnonzero(np.abs(header - v) <= MATCH_TOL)
        if hit.size == 0:
            raise ScenarioError(key, f"the grid's {name} = {v:g} is not in the scatter "
                                f"table (its {name}: {', '.join(f'{h:g}' for h in header)})")
        out.append(int(hit[0]))
    return out


def scatter_on_grid(table: ScatterTable, Hs, Tp, key: str = "scatter") -> np.ndarray:
    """The probabilities of a study's grid cells, normalized over the grid.

    Parameters
    ----------
    table : ScatterTable
        The scatter diagram.
    Hs, Tp : sequence of float
        The grid's significant wave heights [m] and peak periods [s].
    key : str, optional
        The study key, for the messages.

    Returns
    -------
    numpy.ndarray, shape (len(Hs), len(Tp))
        Probabilities summing to 1.

    Raises
    ------
    ScenarioError
        If a grid value is not in the table, or the grid's cells hold no probability.

    Warns
    -----
    UserWarning
        If the table has cells outside the grid (they are ignored).
    """
    rows, cols = _match(Hs, table.Hs, "Hs", key), _match(Tp, table.Tp, "Tp", key)
    p = table.p[np.ix_(rows, cols)]
    outside = table.p.size - p.size
    if outside:
        mass = float(table.p.sum() - p.sum())
        warnings.warn(f"{key}: {outside} cell(s) of the scatter table lie outside the grid "
                      f"and are ignored (their share: {mass / table.p.sum():.3g} of the "
                      "table)" if table.p.sum() > 0 else f"{key}: {outside} cell(s) ignored",
                      UserWarning, stacklevel=2)
    total = float(p.sum())
    if not total > 0:
        raise ScenarioError(key, "the grid's cells have no probability in the scatter table")
    return p / total


def tz_over_tp(gamma: float) -> float:
    """Ratio of the mean zero-crossing period to the peak period of a JONSWAP sea.

    ``Tz / Tp = 0.6673 + 0.05037 gamma - 0.006230 gamma^2 + 0.0003341 gamma^3``
    (DNV-RP-C205's fit for the JONSWAP spectrum, 1 <= gamma < 7): 0.7118 at gamma = 1 (the
    Pierson-Moskowitz spectrum's exact ``(1.25 pi)^(-1/4) = 0.7104`` within 0.2 %), 0.7777
    at gamma = 3.3.

    Parameters
    ----------
    gamma : float
        Peak enhancement factor, 1 to 7.

    Returns
    -------
    float
    """
    g = as_float(gamma, "gamma", low=1.0, high=7.0)
    return 0.6673 + 0.05037 * g - 0.006230 * g**2 + 0.0003341 * g**3


def scatter_from_records(Hs, T, *, period: str = "Tz", gamma: float = 3.3,
                         Hs_step: float = 1.0, Tp_step: float = 2.0,
                         source: str = "") -> ScatterTable:
    """Bin a record of sea states into a scatter diagram of counts.

    Rows are the Hs classes ``((k - 1) Hs_step, k Hs_step]`` labelled by their upper limit
    ``k Hs_step`` (a cell is run at the worst Hs of its class; Hs = 0 falls in the first);
    columns the Tp classes ``[j Tp_step, (j + 1) Tp_step)`` labelled by their centre
    ``(j + 1/2) Tp_step``. The table spans the occupied classes (rows from the first class
    up, columns from the first occupied one).

    Parameters
    ----------
    Hs : array_like, shape (n,)
        Significant wave heights [m], finite and >= 0.
    T : array_like, shape (n,)
        The periods [s], > 0: zero-crossing periods (``period = "Tz"``, converted with
        :func:`tz_over_tp` at ``gamma``) or peak periods (``"Tp"``).
    period : {"Tz", "Tp"}, optional
        What ``T`` holds.
    gamma : float, optional
        JONSWAP peak enhancement of the conversion (default 3.3).
    Hs_step, Tp_step : float, optional
        Class widths [m], [s] (default 1 m and 2 s).
    source : str, optional
        Where the record comes from.

    Returns
    -------
    ScatterTable
        Counts of records per cell.
    """
    hs = as_array(Hs, "Hs", real=True)
    t = as_array(T, "T", real=True)
    if hs.ndim != 1 or t.shape != hs.shape or hs.size == 0:
        raise ValueError(f"Hs, T: must be 1-D of one non-zero length, got shapes {hs.shape} "
                         f"and {t.shape}")
    if period not in ("Tz", "Tp"):
        raise ValueError(f"period: must be 'Tz' or 'Tp', got {period!r}")
    if not (np.all(np.isfinite(hs)) and np.all(hs >= 0)):
        raise ValueError("Hs: every value must be finite and >= 0")
    if not (np.all(np.isfinite(t)) and np.all(t > 0)):
        raise ValueError("T: every value must be finite and > 0")
    dh = as_float(Hs_step, "Hs_step", low=0.0, low_open=True)
    dt = as_float(Tp_step, "Tp_step", low=0.0, low_open=True)
    tp = t / tz_over_tp(gamma) if period == "Tz" else t
    rows = np.maximum(np.ceil(hs / dh).astype(int), 1) - 1
    cols = np.floor(tp / dt).astype(int)
    c0 = int(cols.min())
    p = np.zeros((int(rows.max()) + 1, int(cols.max()) - c0 + 1))
    np.add.at(p, (rows, cols - c0), 1.0)
    Hs_lab = dh * np.arange(1, p.shape[0] + 1)
    Tp_lab = dt * (np.arange(c0, c0 + p.shape[1]) + 0.5)
    return ScatterTable(Hs_lab, Tp_lab, p, source)


def write_scatter_csv(table: ScatterTable, path: str | Path) -> Path:
    """Write a scatter table as CSV (the format :func:`read_scatter_csv` reads), atomically.

    Parameters
    ----------
    table : ScatterTable
        The table.
    path : str or pathlib.Path
        The file.

    Returns
    -------
    pathlib.Path
    """
    lines = ["Hs," + ",".join(f"{v:.12g}" for v in table.Tp)]
    lines += [f"{h:.12g}," + ",".join(f"{v:.12g}" for v in row)
              for h, row in zip(table.Hs, table.p, strict=True)]
    return atomic_write_text(path, "\n".join(lines) + "\n")
