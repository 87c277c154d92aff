"""Operability study files (TOML) for ``crane-lti operability STUDY.toml --out DIR``.

A study is a grid of runs: every pose of ``[poses]`` (the Cartesian product of ``th2``,
``s`` and optional ``mL``) times every sea state of ``[sea_states]`` (``Hs`` x ``Tp``),
every heading and ``seeds`` realizations. :func:`load_study` reads a file,
:func:`parse_study` a dictionary; both return a frozen :class:`Study` with every value
checked (a :class:`~crane_lti.errors.ScenarioError` names the dotted key).

Each run of the grid is a one-run scenario (:meth:`Study.cell_data`): the study's
``[plant]``, ``[controller]``, ``[design]``, ``[sensors]``, ``[actuators]`` tables as in a
scenario file, the pose as ``[operating_point]`` (its ``mL`` in ``[plant] params`` and
``[design] params``: a crane weighs its load), the sea state as a JONSWAP ``[waves]``,
the design's sea ``[design] waves`` (default a JONSWAP at the middle of the Hs and Tp
ranges) and ``runs = 1`` with the row's ``seed``. The run seeds are the children of the
study's master ``seed`` (:func:`~crane_lti.validation.montecarlo.spawn_seeds`), one per
realization ``k``, the same in every cell, pose and heading (common random numbers).

Example (see ``scenarios/operability_example.toml`` and docs/operability.md)::

    name = "operability_example"
    duration = 300.0
    seed = 19

    [poses]
    th2 = [0.2, 0.3, 0.4]          # rad
    s = [22.0]                     # m
    mL = [0.5e6]                   # kg, optional

    [sea_states]
    Hs = [1.0, 2.0, 3.0]           # m, increasing
    Tp = [8.0, 10.0, 12.0]         # s, increasing
    gamma = 3.3
    headings = [0.0, 3.141592653589793]   # rad, as waves.heading
    seeds = 2                      # realizations per cell and heading

    [scatter]
    file = "scatter.csv"           # or: table = "<name>" of a shipped diagram

    [criterion]
    rms_P_max = 0.05               # m, RMS |P - P_ref| over the window
    peak_P_max = 0.2               # m, optional
    saturated_fraction_max = 0.01
    require_stable = true
    stroke = true                  # within actuators.s_range where given

    [controller]
    recipe = "compensator"
    delay = 1
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path

import numpy as np

from crane_lti.errors import ScenarioError
from crane_lti.validation.montecarlo import spawn_seeds
from crane_lti.validation.scatter import read_scatter_csv, scatter_on_grid, shipped_table
from crane_lti.validation.scenario_file import parse_scenario, read_toml
from crane_lti.validation.specs import MAX_RUNS, ExecutorSpec, Scenario

__all__ = ["Criterion", "Study", "load_study", "parse_study"]

_STUDY = ("poses", "sea_states", "scatter", "criterion")
_SCENARIO = ("plant", "controller", "design", "sensors", "actuators")
_TOP = ("name", "description", "duration", "window", "seed", "executor", *_SCENARIO, *_STUDY)
#: JONSWAP keys of [waves] that [sea_states] passes on to every run's sea.
_SEA_PASS = ("n_components", "omega_range", "jitter", "exact_m0", "sampling",
             "half_length", "validity")
_SEA = ("Hs", "Tp", "gamma", "headings", "heading_weights", "seeds", *_SEA_PASS)
_CRITERION = ("rms_P_max", "peak_P_max", "saturated_fraction_max", "require_stable",
              "stroke")


def _keys(sec: Mapping, accepted: Sequence[str], where: str) -> None:
    bad = [k for k in sec if k not in accepted]
    if bad:
        raise ScenarioError(f"{where}.{bad[0]}" if where else bad[0],
                            f"unknown key; accepted keys: {', '.join(accepted)}")


def _table(data: Mapping, name: str, required: bool = True) -> Mapping:
    if name not in data:
        if required:
            raise ScenarioError(name, f"is required: a [{name}] table")
        return {}
    if not isinstance(data[name], Mapping):
        raise ScenarioError(name, f"must be a table ([{name}]), got {data[name]!r}")
    return data[name]


def _num(v, key: str, low: float | None = None, low_open: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ScenarioError(key, f"must be a finite number, got {v!r}")
    if low is not None and (v <= low if low_open else v < low):
        raise ScenarioError(key, f"must be {'>' if low_open else '>='} {low:g}, got {v!r}")
    return float(v)


def _values(sec: Mapping, key: str, where: str, *, increasing: bool = True,
            positive: bool = True) -> tuple[float, ...]:
    """A non-empty list of numbers (> 0 and strictly increasing unless told otherwise)."""
    name = f"{where}.{key}"
    v = sec.get(key)
    if isinstance(v, str) or not isinstance(v, Sequence) or not v:
        raise ScenarioError(name, f"must be a non-empty list of numbers, got {v!r}")
    out = tuple(_num(x, f"{name}[{i}]", 0.0 if positive else None, positive)
                for i, x in enumerate(v))
    if increasing and any(b <= a for a, b in zip(out, out[1:], strict=False)):
        raise ScenarioError(name, f"must be strictly increasing, got {list(out)}")
    if len(set(out)) != len(out):
        raise ScenarioError(name, f"has a value twice: {list(out)}")
    return out


@dataclass(frozen=True)
class Criterion:
    """When a run lets the operation go ahead (``[criterion]``).

    Attributes
    ----------
    rms_P_max : float
        Largest RMS ``|P - P_ref|`` over the window [m].
    peak_P_max : float or None
        Largest peak ``|P - P_ref|`` over the window [m] (None: not checked).
    saturated_fraction_max : float
        Largest share of samples with a command saturated (default 0.01).
    require_stable : bool
        The run must be stable by the toolbox's rule (``stable``; default True).
    stroke : bool
        The rod must stay within ``actuators.s_range`` where given (default True).
    """

    rms_P_max: float
    peak_P_max: float | None = None
    saturated_fraction_max: float = 0.01
    require_stable: bool = True
    stroke: bool = True

    def meets(self, row: Mapping) -> bool:
        """Whether a run meets the criterion (a failed run does not).

        Parameters
        ----------
        row : mapping
            The run's ``rms_closed``, ``peak_closed``, ``saturated_fraction``, ``stable``,
            ``stroke_hit`` and ``error``.

        Returns
        -------
        bool
        """
        def number(k):
            v = row.get(k)
            return math.nan if v is None else float(v)

        if row.get("error"):
            return False
        ok = number("rms_closed") <= self.rms_P_max
        ok &= number("saturated_fraction") <= self.saturated_fraction_max
        if self.peak_P_max is not None:
            ok &= number("peak_closed") <= self.peak_P_max
        if self.require_stable:
            ok &= bool(row.get("stable"))
        if self.stroke:
            ok &= not bool(row.get("stroke_hit"))
        return bool(ok)

    def as_dict(self) -> dict:
        """The criterion as a JSON-ready dict."""
        return {k: getattr(self, k) for k in _CRITERION}


def _criterion(data: Mapping) -> Criterion:
    sec = _table(data, "criterion")
    _keys(sec, _CRITERION, "criterion")
    if "rms_P_max" not in sec:
        raise ScenarioError("criterion.rms_P_max", "is required (m, RMS |P - P_ref|)")
    for k in ("require_stable", "stroke"):
        if not isinstance(sec.get(k, True), bool):
            raise ScenarioError(f"criterion.{k}", f"must be true or false, got {sec[k]!r}")
    frac = _num(sec.get("saturated_fraction_max", 0.01), "criterion.saturated_fraction_max",
                0.0)
    if frac > 1:
        raise ScenarioError("criterion.saturated_fraction_max", f"must be in [0, 1], got {frac}")
    peak = sec.get("peak_P_max")
    return Criterion(
        rms_P_max=_num(sec["rms_P_max"], "criterion.rms_P_max", 0.0, True),
        peak_P_max=None if peak is None else _num(peak, "criterion.peak_P_max", 0.0, True),
        saturated_fraction_max=frac, require_stable=sec.get("require_stable", True),
        stroke=sec.get("stroke", True))


def _poses(data: Mapping, mL_plant: float) -> tuple[dict, ...]:
    sec = _table(data, "poses")
    _keys(sec, ("th2", "s", "mL"), "poses")
    th2 = _values(sec, "th2", "poses", increasing=False, positive=False)
    s = _values(sec, "s", "poses", increasing=False)
    mL = _values(sec, "mL", "poses", increasing=False) if "mL" in sec else (None,)
    return tuple({"th2": a, "s": b, "mL": mL_plant if c is None else c, "weighed": c is not None}
                 for a, b, c in product(th2, s, mL))


def _sea_states(data: Mapping) -> dict:
    sec = _table(data, "sea_states")
    _keys(sec, _SEA, "sea_states")
    out = {"Hs": _values(sec, "Hs", "sea_states"), "Tp": _values(sec, "Tp", "sea_states"),
           "gamma": _num(sec.get("gamma", 3.3), "sea_states.gamma", 1.0),
           "headings": _values(sec, "headings", "sea_states", increasing=False,
                               positive=False) if "headings" in sec else (0.0,)}
    w = (_values(sec, "heading_weights", "sea_states", increasing=False, positive=False)
         if "heading_weights" in sec else (1.0,) * len(out["headings"]))
    if len(w) != len(out["headings"]) or min(w) < 0 or sum(w) <= 0:
        raise ScenarioError("sea_states.heading_weights", f"must be {len(out['headings'])} "
                            f"numbers >= 0 (one per heading) with a positive sum, got {list(w)}")
    out["heading_weights"] = tuple(x / sum(w) for x in w)
    seeds = sec.get("seeds", 1)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ScenarioError("sea_states.seeds", f"must be an integer >= 1, got {seeds!r}")
    out["seeds"] = seeds
    out["pass"] = {k: sec[k] for k in _SEA_PASS if k in sec}
    return out


def _scatter(data: Mapping, sea: dict, base: Path | None) -> tuple[np.ndarray, str]:
    sec = _table(data, "scatter")
    _keys(sec, ("file", "table"), "scatter")
    if ("file" in sec) == ("table" in sec):
        raise ScenarioError("scatter", "give exactly one of file = \"x.csv\" or table = "
                            "\"<name>\"")
    if "table" in sec:
        table = shipped_table(sec["table"])
    else:
        f = sec["file"]
        if not isinstance(f, str) or not f:
            raise ScenarioError("scatter.file", f"must be a path, got {f!r}")
        path = Path(f) if Path(f).is_absolute() or base is None else base / f
        table = read_scatter_csv(path)
    return scatter_on_grid(table, sea["Hs"], sea["Tp"], "scatter"), table.source


_RENAMED = (("waves.", "sea_states."), ("operating_point.", "poses."))


def _parsed(data: Mapping, base: Path | None, check_files: bool) -> Scenario:
    """parse_scenario of a cell's scenario, its errors named by the study's keys."""
    try:
        return parse_scenario(data, base_dir=base, check_files=check_files)
    except ScenarioError as err:
        for old, new in _RENAMED:
            if err.key.startswith(old):
                message = str(err).split(": ", 1)[-1]
                raise ScenarioError(new + err.key[len(old):], message) from None
        raise


@dataclass(frozen=True, eq=False)
class Study:
    """A checked operability study (see the module docstring for the file format).

    Attributes
    ----------
    name, description : str
        Name (default the file's stem) and free text.
    seed : int
        The master seed: realization ``k`` of every cell has ``spawn_seeds(seed,
        seeds)[k]`` as its (one-run scenario's) seed.
    poses : tuple of dict
        ``{"th2" [rad], "s" [m], "mL" [kg], "weighed"}`` in grid order (th2, then s, then
        mL); ``weighed``: the pose gives mL (the design knows it).
    Hs, Tp : tuple of float
        The sea-state grid [m], [s], increasing.
    gamma : float
        JONSWAP peak enhancement of every sea state.
    headings, heading_weights : tuple of float
        Wave headings [rad] and their weights (normalized).
    seeds : int
        Realizations per cell and heading.
    probability : numpy.ndarray, shape (len(Hs), len(Tp))
        Probability of occurrence of each cell, normalized over the grid.
    scatter_source : str
        Where the scatter diagram comes from.
    criterion : Criterion
        When a run meets the operation's limits.
    executor : ExecutorSpec
        Where the runs go (workers default: the machine's cores).
    scenario : dict
        The scenario tables shared by every run (plant, controller, design, sensors,
        actuators, duration, window; paths absolute).
    sea_options : dict
        The other JONSWAP keys of ``[sea_states]`` (``n_components``, ``validity``, ...)
        passed on to every run's ``[waves]``.
    source : pathlib.Path or None
        The file read.
    """

    name: str
    description: str
    seed: int
    poses: tuple[dict, ...]
    Hs: tuple[float, ...]
    Tp: tuple[float, ...]
    gamma: float
    headings: tuple[float, ...]
    heading_weights: tuple[float, ...]
    seeds: int
    probability: np.ndarray
    scatter_source: str
    criterion: Criterion
    executor: ExecutorSpec
    scenario: dict
    sea_options: dict
    source: Path | None = None

    @property
    def shape(self) -> tuple[int, int, int, int, int]:
        """``(poses, Hs, Tp, headings, seeds)``: the grid's shape (index order)."""
        return (len(self.poses), len(self.Hs), len(self.Tp), len(self.headings), self.seeds)

    @property
    def n_runs(self) -> int:
        """Number of runs of the study."""
        return math.prod(self.shape)

    def run_seeds(self) -> tuple[int, ...]:
        """The seed of realization ``k`` (the same in every cell, pose and heading)."""
        return spawn_seeds(self.seed, self.seeds)

    def identity(self, index: int) -> dict:
        """What run ``index`` is.

        Parameters
        ----------
        index : int
            The run's grid index (C order over :attr:`shape`).

        Returns
        -------
        dict
            ``index``, ``pose``, ``th2``, ``s``, ``mL``, ``Hs``, ``Tp``, ``gamma``,
            ``heading``, ``seed`` and the grid indices ``i_Hs``, ``i_Tp``, ``i_heading``,
            ``k``.
        """
        if not 0 <= int(index) < self.n_runs:
            raise ValueError(f"index must be in [0, {self.n_runs - 1}] (the study's runs), "
                             f"got {index}")
        p, i, j, h, k = (int(x) for x in np.unravel_index(int(index), self.shape))
        pose = self.poses[p]
        return {"index": int(index), "pose": p, "th2": pose["th2"], "s": pose["s"],
                "mL": pose["mL"], "Hs": self.Hs[i], "Tp": self.Tp[j], "gamma": self.gamma,
                "heading": self.headings[h], "seed": self.run_seeds()[k], "i_Hs": i,
                "i_Tp": j, "i_heading": h, "k": k}

    def design_waves(self) -> dict:
        """The design's sea: ``[design] waves``, else a JONSWAP at the middle of the Hs and
        Tp ranges with the study's gamma."""
        given = self.scenario.get("design", {}).get("waves")
        if given is not None:
            return dict(given)
        return {"kind": "jonswap", "Hs": 0.5 * (self.Hs[0] + self.Hs[-1]),
                "Tp": 0.5 * (self.Tp[0] + self.Tp[-1]), "gamma": self.gamma}

    def cell_data(self, index: int) -> dict:
        """The one-run scenario of a run as a scenario-file dictionary.

        Parameters
        ----------
        index : int
            The run's grid index.

        Returns
        -------
        dict
        """
        row = self.identity(index)
        pose = self.poses[row["pose"]]
        sc = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in self.scenario.items()}
        plant, design = dict(sc.get("plant", {})), dict(sc.get("design", {}))
        if pose["weighed"]:
            plant["params"] = {**plant.get("params", {}), "mL": pose["mL"]}
            design["params"] = {**design.get("params", {}), "mL": pose["mL"]}
        design["waves"] = self.design_waves()
        waves = {"kind": "jonswap", "Hs": row["Hs"], "Tp": row["Tp"], "gamma": self.gamma,
                 "heading": row["heading"], **self.sea_options}
        return {"name": f"{self.name}_run{index}",
                "description": (f"run {index} of the operability study {self.name}: "
                                f"th2 {pose['th2']:g} rad, s {pose['s']:g} m, mL "
                                f"{pose['mL']:g} kg, Hs {row['Hs']:g} m, Tp {row['Tp']:g} s, "
                                f"heading {row['heading']:g} rad, realization {row['k']}"),
                **sc, "plant": plant, "design": design, "runs": 1, "seed": row["seed"],
                "operating_point": {"th2": pose["th2"], "s": pose["s"]}, "waves": waves,
                "executor": {"kind": "process", "workers": 1}}

    def cell_scenario(self, index: int, check_files: bool = True) -> Scenario:
        """The checked one-run :class:`Scenario` of a run.

        Parameters
        ----------
        index : int
            The run's grid index.
        check_files : bool, optional
            Require a controller file to exist (default True).

        Returns
        -------
        Scenario
        """
        return _parsed(self.cell_data(index), None, check_files)

    def runs_key(self) -> dict:
        """What the runs' numbers depend on (for resuming: equal keys, equal runs)."""
        return {"scenario": self.scenario, "poses": list(self.poses), "Hs": list(self.Hs),
                "Tp": list(self.Tp), "gamma": self.gamma, "headings": list(self.headings),
                "seeds": self.seeds, "seed": self.seed, "sea_options": self.sea_options,
                "design_waves": self.design_waves()}


def _scenario_tables(data: Mapping, base: Path | None) -> dict:
    """The tables every run shares, with a controller file's path made absolute."""
    sc = {k: data[k] for k in ("duration", "window", *_SCENARIO) if k in data}
    ctrl = sc.get("controller")
    if isinstance(ctrl, Mapping) and isinstance(ctrl.get("file"), str) and base is not None:
        if not Path(ctrl["file"]).is_absolute():
            sc["controller"] = {**ctrl, "file": str((base / ctrl["file"]).resolve())}
    return sc


def _executor(data: Mapping) -> ExecutorSpec:
    sec = _table(data, "executor", required=False)
    probe = parse_scenario({"controller": {"recipe": "compensator"},
                            "executor": {"workers": os.cpu_count() or 1, **sec}})
    return probe.executor


def parse_study(data: Mapping, *, base_dir: str | Path | None = None,
                check_files: bool = True) -> Study:
    """Check a study given as a dictionary (e.g. parsed TOML).

    Parameters
    ----------
    data : dict
        The study (see the module docstring).
    base_dir : str or pathlib.Path, optional
        Directory that relative paths (scatter and controller files) are resolved against.
    check_files : bool, optional
        Require a controller file to exist (default True).

    Returns
    -------
    Study

    Raises
    ------
    ScenarioError
        Naming the key (dotted, e.g. ``sea_states.Hs``) and the accepted values.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("", f"must be a table of keys, got {type(data).__name__}")
    if "runs" in data:
        raise ScenarioError("runs", "is not a study key: each cell and heading runs "
                            "sea_states.seeds realizations")
    _keys(data, _TOP, "")
    base = None if base_dir is None else Path(base_dir)
    name, description = data.get("name", "operability"), data.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise ScenarioError("name" if not isinstance(name, str) else "description",
                            "must be a string")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("seed", f"must be an integer >= 0, got {seed!r}")
    sea = _sea_states(data)
    probability, source = _scatter(data, sea, base)
    tables = _scenario_tables(data, base)
    plant = _parsed({**tables, "controller": tables.get("controller", {})}, base, check_files)
    study = Study(
        name=name, description=description, seed=seed, poses=_poses(data, plant.params.mL),
        Hs=sea["Hs"], Tp=sea["Tp"], gamma=sea["gamma"], headings=sea["headings"],
        heading_weights=sea["heading_weights"], seeds=sea["seeds"], probability=probability,
        scatter_source=source, criterion=_criterion(data), executor=_executor(data),
        scenario=tables, sea_options=sea["pass"])
    if study.n_runs > MAX_RUNS:
        raise ScenarioError("sea_states.seeds", f"the study has {study.n_runs} runs "
                            f"({' x '.join(map(str, study.shape))} poses x Hs x Tp x headings "
                            f"x seeds), more than MAX_RUNS = {MAX_RUNS}")
    cells = math.prod(study.shape[1:])
    for p in range(len(study.poses)):  # every pose's scenario, checked before any work
        study.cell_scenario(p * cells, check_files)
    return study


def load_study(path: str | Path, *, check_files: bool = True) -> Study:
    """Read and check a TOML study file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (its ``name`` defaults to the file's stem).
    check_files : bool, optional
        Require a controller file to exist (default True).

    Returns a :class:`Study` whose ``source`` is the file; raises
    :class:`~crane_lti.errors.ScenarioError` for a file that is not valid TOML or an
    invalid key, FileNotFoundError for a missing file.
    """
    path = Path(path)
    study = parse_study(read_toml(path), base_dir=path.parent, check_files=check_files)
    object.__setattr__(study, "source", path.resolve())
    return study
