"""Scatter diagrams: the probability of occurrence of each sea state (Hs, Tp) of a study.

A scatter diagram is a table of counts or probabilities over significant wave height
``Hs`` [m] (rows) and peak period ``Tp`` [s] (columns). :func:`read_scatter_csv` reads
one from a CSV file (first row ``Hs,<Tp1>,<Tp2>,...``, then one row per Hs
``<Hs>,<p1>,<p2>,...``) and :func:`scatter_on_grid` takes the probabilities of a
study's grid from it: every grid cell must be in the table (headers matched within
:data:`MATCH_TOL`), table cells outside the grid are dropped with a warning, and the
result is normalized over the grid's cells.

:data:`SHIPPED_TABLES` holds the published diagrams shipped with the package (``[scatter]
table = "<name>"``): none yet (see docs/operability.md: no published table is shipped
whose every value could be checked against its source; give ``file =``).
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crane_lti.errors import ScenarioError

__all__ = ["MATCH_TOL", "SHIPPED_TABLES", "ScatterTable", "read_scatter_csv",
           "scatter_on_grid", "shipped_table"]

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


#: Published scatter diagrams shipped with the package, by name (none yet).
SHIPPED_TABLES: dict[str, ScatterTable] = {}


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
        have = ", ".join(SHIPPED_TABLES) or "none is shipped yet: give file = \"x.csv\""
        raise ScenarioError(key, f"no shipped scatter diagram {name!r} ({have})")
    return SHIPPED_TABLES[name]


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
    with path.open(newline="", encoding="utf-8") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if len(rows) < 2 or rows[0][0].strip() != "Hs" or len(rows[0]) < 2:
        raise ScenarioError(key, f"{path}: the first row must be Hs,<Tp1>,<Tp2>,... and one "
                            "row per Hs must follow")
    Tp = [_cell(c, f"{path} header column {j + 2}", key) for j, c in enumerate(rows[0][1:])]
    Hs, p = [], []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise ScenarioError(key, f"{path} row {i}: {len(row)} cells, the header has "
                                f"{len(rows[0])}")
        Hs.append(_cell(row[0], f"{path} row {i} (Hs)", key))
        p.append([_cell(c, f"{path} row {i} column {j + 2}", key)
                  for j, c in enumerate(row[1:])])
    for name, values in (("Hs", Hs), ("Tp", Tp)):
        if len(set(values)) != len(values):
            raise ScenarioError(key, f"{path}: a {name} value is repeated: {values}")
    return ScatterTable(np.array(Hs), np.array(Tp), np.array(p), str(path))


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
