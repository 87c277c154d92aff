"""The operability engine: every run of a study's grid, each stored as it finishes, resumable.

:func:`run_operability` (what ``crane-lti operability STUDY.toml --out DIR`` does):

1. claims ``DIR`` (:class:`~crane_lti.outputs.OutputLock`) and writes ``study.json``, what
   the runs depend on (:meth:`~crane_lti.validation.study_file.Study.runs_key`); a folder
   holding another study is refused, the same study needs ``resume=True``;
2. reads the records already in ``DIR/runs/`` (one JSON file per finished run) and keeps
   the runs without one: with ``resume`` only the missing runs are computed;
3. designs one controller per pose (in this process, once) and ships the controller
   dictionaries to the workers with the study (:class:`CellSpec`);
4. runs :func:`run_cell` for each missing run on a :class:`~crane_lti.validation.WorkerPool`
   or a dask cluster (:func:`~crane_lti.validation.open_executor`), through the Monte
   Carlo's drivers (:mod:`crane_lti.validation.isolation`): a run that raises, crashes
   or passes the per-run time limit (:data:`~crane_lti.validation.RUN_TIMEOUT_S`) is an
   error row, the others go on; each finished run is written at once as its own record
   (:func:`~crane_lti.outputs.atomic_write_json`), a tqdm bar counts them;
5. builds the table from the records alone, sorted by grid index, and writes the outputs
   (:mod:`crane_lti.validation.operability_results`).

The table (wall time aside) is therefore the same whether the study ran in one go or was
killed and resumed, on one worker or many: each run depends only on the study and its
grid index. A pose whose design fails gives error rows for all its runs.
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from crane_lti.controllers.files import controller_to_dict
from crane_lti.outputs import OutputLock, atomic_write_json, atomic_write_text
from crane_lti.validation.isolation import RunFailure, drive_executor, drive_worker_pool
from crane_lti.validation.montecarlo import RUN_TIMEOUT_S, open_executor, spawn_seeds
from crane_lti.validation.operability_results import IDENTITY, RESULT_KEYS, write_results
from crane_lti.validation.run import validate
from crane_lti.validation.runner import (
    RunSpec,
    design_controller,
    run_closed_loop,
    with_duration,
)
from crane_lti.validation.study_file import Study, load_study
from crane_lti.validation.toml_text import toml_text

__all__ = ["CellSpec", "rerun_cell", "run_cell", "run_operability", "study_records"]

_CHUNK_PER_WORKER = 32  # runs submitted at once per worker of a process pool


@dataclass(frozen=True, eq=False)
class CellSpec:
    """What a worker needs for any run of a study (picklable).

    Attributes
    ----------
    study : Study
        The study.
    controllers : tuple of (dict or str)
        Per pose, the controller dictionary of its design, or the design's error.
    """

    study: Study
    controllers: tuple


def run_cell(spec: CellSpec, index: int) -> dict:
    """Run ``index`` of the study: its one-run scenario through
    :func:`~crane_lti.validation.runner.run_closed_loop` with the pose's design.

    Parameters
    ----------
    spec : CellSpec
        The study and its designs.
    index : int
        The run's grid index.

    Returns
    -------
    dict
        :data:`RESULT_KEYS`: ``rms_closed`` [m], ``reference``, ``rms_reference`` [m]
        (RMS of the open loop, or of the rigid crane when that is the reference),
        ``attenuation_db``, ``peak_M`` [N m], ``peak_F`` [N], ``saturated_fraction``,
        ``stable``, ``peak_closed`` (peak ``|P - P_ref|`` [m]), ``stroke_hit`` (None
        without ``s_range``), ``wall_s`` (the run's wall time in its worker [s]).
    """
    t0 = time.perf_counter()
    study = spec.study
    pose = study.identity(index)["pose"]
    doc = spec.controllers[pose]
    if isinstance(doc, str):
        raise RuntimeError(f"the design of pose {pose} failed: {doc}")
    sc = study.cell_scenario(index, check_files=False)
    res = run_closed_loop(RunSpec(sc, doc), spawn_seeds(sc.seed, 1)[0])
    ref = res["rms_open"] if res["reference"] == "open_loop" else res["rms_rigid"]
    out = {k: res.get(k) for k in RESULT_KEYS}
    out.update(rms_reference=ref, peak_closed=res["peak_ref"],
               wall_s=time.perf_counter() - t0)
    return out


def _designs(study: Study) -> tuple:
    """One design per pose (its controller dictionary, or its error as text)."""
    cells = study.n_runs // len(study.poses)
    out = []
    for p in range(len(study.poses)):
        try:
            ctrl, lin = design_controller(study.cell_scenario(p * cells))
            out.append(controller_to_dict(ctrl, plant=lin))
        except Exception as err:  # the pose's runs become error rows
            out.append(f"{type(err).__name__}: {' '.join(str(err).split())}")
    return tuple(out)


def _json_ready(v):
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def _identity(study: Study, index: int) -> dict:
    row = study.identity(index)
    return {k: row[k] for k in IDENTITY}


def _record_path(out: Path, index: int) -> Path:
    return out / "runs" / f"{index:06d}.json"


def _write_record(study: Study, out: Path, index: int, rec) -> None:
    """Store one finished run (or its failure) as its own file, atomically."""
    doc = {"index": index, "identity": _identity(study, index), "result": None, "error": None}
    if isinstance(rec, RunFailure):
        doc["error"] = f"{rec.kind}: {rec.error_type}: {' '.join(rec.message.split())}"
    else:
        doc["result"] = {k: _json_ready(rec.get(k)) for k in RESULT_KEYS}
    atomic_write_json(_record_path(out, index), doc)


def study_records(study: Study, out: str | Path) -> dict[int, dict]:
    """The records of a study's finished runs in ``out/runs/``, by grid index.

    A record whose identity is not the study's run at its index, or that cannot be read,
    is left out (with a warning): that run is computed again.

    Parameters
    ----------
    study : Study
        The study.
    out : str or pathlib.Path
        Its output folder.

    Returns
    -------
    dict
        ``{index: {"index", "identity", "result", "error"}}``.
    """
    found: dict[int, dict] = {}
    out = Path(out)
    folder = out / "runs"
    for path in sorted(folder.glob("[0-9]*.json")) if folder.is_dir() else ():
        try:
            doc = json.loads(path.read_text())
            index = int(doc["index"])
            ok = (0 <= index < study.n_runs and path.name == _record_path(out, index).name
                  and doc["identity"] == _identity(study, index))
        except (OSError, ValueError, KeyError, TypeError):
            ok = False
        if not ok:
            warnings.warn(f"{path}: not a record of this study's run; it is computed again",
                          UserWarning, stacklevel=2)
            continue
        found[index] = doc
    return found


def _claim(study: Study, out: Path, resume: bool) -> None:
    """Write ``study.json``, or check that the folder's study is this one (to resume)."""
    path = out / "study.json"
    key = json.loads(json.dumps(study.runs_key()))
    if path.is_file():
        held = json.loads(path.read_text()).get("runs_key")
        if not resume:
            raise ValueError(f"{out} holds a study already ({path}); give --resume to "
                             "finish it, or choose another --out")
        if held != key:
            diff = next((k for k in key if held is None or held.get(k) != key.get(k)), "?")
            raise ValueError(f"--resume: {out} holds another study (its {diff!r} differs "
                             "from this file's); choose another --out")
    elif (out / "runs").is_dir() and any((out / "runs").iterdir()):
        raise ValueError(f"{out}/runs holds records but no study.json; choose another --out")
    (out / "runs").mkdir(parents=True, exist_ok=True)
    if not path.is_file():
        atomic_write_json(path, {"study": "crane_lti.operability", "name": study.name,
                                 "n_runs": study.n_runs, "runs_key": key})


def _execute(spec: CellSpec, todo: list[int], ex, n_workers: int, limit, done) -> None:
    """The runs ``todo`` on a WorkerPool (in chunks: a pickled spec per queued run) or a
    dask client (the spec scattered to every worker once)."""
    pairs = [(i, i) for i in todo]  # the driver's "seed" of a run is its grid index
    if type(ex).__module__.startswith("distributed"):
        shipped = ex.scatter(spec, broadcast=True, hash=False)
        drive_executor(ex, run_cell, shipped, pairs, limit, done, dask=True, in_worker=False)
        return
    step = _CHUNK_PER_WORKER * n_workers
    for start in range(0, len(pairs), step):
        drive_worker_pool(ex, run_cell, spec, pairs[start:start + step], limit, done)


def _warm_up(spec: CellSpec, index: int) -> None:
    """A 1 s run in this process before a process pool forks its workers: they inherit
    the loaded compiled code instead of each loading it (a failure is left to the run)."""
    doc = spec.controllers[spec.study.identity(index)["pose"]]
    if isinstance(doc, str):
        return
    try:
        sc = with_duration(spec.study.cell_scenario(index, check_files=False), 1.0)
        run_closed_loop(RunSpec(sc, doc), 0)
    except Exception:  # noqa: S110 - the real run records its own error
        return


def _compute(study: Study, out: Path, todo: list[int], kind: str, n_workers: int,
             address: str | None, limit, progress: bool) -> None:
    """Design the poses and run ``todo``, storing each run as it finishes."""
    spec = CellSpec(study, _designs(study))
    if kind == "process" and min(n_workers, len(todo)) > 1:
        _warm_up(spec, todo[0])
    bar = tqdm(total=study.n_runs, initial=study.n_runs - len(todo), desc="operability",
               unit="run", disable=not progress)

    def done(i: int, rec) -> None:
        _write_record(study, out, i, rec)
        bar.update(1)

    try:
        with open_executor(kind, min(n_workers, len(todo)), address) as ex:
            _execute(spec, todo, ex, min(n_workers, len(todo)), limit, done)
    finally:
        bar.close()


def run_operability(
    study: Study | str | Path,
    out: str | Path,
    *,
    workers: int | None = None,
    executor: str | None = None,
    address: str | None = None,
    resume: bool = False,
    progress: bool = True,
    figures: bool = True,
    run_timeout_s: float | None = RUN_TIMEOUT_S,
) -> dict:
    """Run an operability study into ``out`` (see the module docstring).

    Parameters
    ----------
    study : Study, str or pathlib.Path
        A checked study or a TOML study file.
    out : str or pathlib.Path
        Output folder (created if needed), locked for the run.
    workers : int, optional
        Workers (default the study's ``[executor] workers``, else the machine's cores).
    executor : {"process", "dask"}, optional
        Where the runs go (default the study's ``[executor] kind``).
    address : str, optional
        Scheduler of a running dask cluster (``kind = "dask"`` implied).
    resume : bool, optional
        Finish the study already in ``out``: only the runs without a record are computed.
    progress : bool, optional
        Show the tqdm bar (default True).
    figures : bool, optional
        Write the figures (default True).
    run_timeout_s : float or None, optional
        Wall-time limit of one run [s] (default the Monte Carlo's, one hour).

    Returns
    -------
    dict
        What summary.json holds.

    Raises
    ------
    ValueError
        If ``out`` holds another study, or this one without ``resume``.
    OutputLockedError
        If another run holds ``out``.
    """
    study = study if isinstance(study, Study) else load_study(study)
    ex = study.executor
    kind = "dask" if address is not None else (executor or ex.kind)
    if kind not in ("process", "dask"):
        raise ValueError(f"executor must be 'process' or 'dask', got {executor!r}")
    address = address if address is not None else ex.address
    n_workers = ex.workers if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out = Path(out)
    t0 = time.perf_counter()
    with OutputLock(out, "crane-lti operability"):
        _claim(study, out, resume)
        todo = [i for i in range(study.n_runs) if i not in study_records(study, out)]
        if todo:
            _compute(study, out, todo, kind, n_workers, address, run_timeout_s, progress)
        return write_results(study, study_records(study, out), out, figures=figures,
                             computed=len(todo), wall_time_s=time.perf_counter() - t0)


def rerun_cell(study: Study | str | Path, index: int, out: str | Path, *,
               progress: bool = True) -> dict:
    """Write run ``index``'s one-run scenario file and rerun it (``crane-lti validate``).

    The file is ``out/run_<index>.toml``; the rerun goes to ``out/run_<index>/``
    (results.json, summary.md, figures). ``crane-lti validate`` of the file gives the
    row's numbers: the same scenario, design and seed.

    Parameters
    ----------
    study : Study, str or pathlib.Path
        The study.
    index : int
        The run's grid index (runs.csv ``index``).
    out : str or pathlib.Path
        The study's output folder (created if needed).
    progress : bool, optional
        Show the rerun's tqdm bar.

    Returns
    -------
    dict
        ``file`` (the scenario file), ``results`` (what validate wrote to results.json),
        ``row`` (the study's record of the run, or None if it has none yet).
    """
    study = study if isinstance(study, Study) else load_study(study)
    index = int(index)
    data = study.cell_data(index)  # (checks the index)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = atomic_write_text(out / f"run_{index}.toml", toml_text(
        data, header=f"Run {index} of the operability study {study.name!r}, as a one-run "
                     f"scenario:\ncrane-lti validate {out.name}/run_{index}.toml --out DIR "
                     "gives the row's numbers."))
    results = validate(path, out / f"run_{index}", progress=progress)
    return {"file": path, "results": results,
            "row": study_records(study, out).get(index) if (out / "study.json").is_file()
            else None}
