"""Command line: ``crane-lti reproduce --out DIR``, ``crane-lti validate SCENARIO.toml
--out DIR``, ``crane-lti operability STUDY.toml --out DIR`` and small analysis commands.

Every error ends the command with one line on stderr (``crane-lti: error: ...``) and
exit status 1; ``--debug`` shows the Python traceback instead. The output folder of
``reproduce`` is checked (a folder, creatable and writable) before any computing.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from crane_lti.analysis.equilibria import find_equilibria
from crane_lti.errors import ConvergenceError, OutputLockedError
from crane_lti.models.nonlinear import CraneModel
from crane_lti.params import CraneParams
from crane_lti.report.run import reproduce
from crane_lti.validation.isolation import MonteCarloError
from crane_lti.validation.operability import rerun_cell, run_operability
from crane_lti.validation.run import validate
from crane_lti.validation.scenario_file import load_scenario
from crane_lti.validation.specs import MAX_RUNS
from crane_lti.validation.study_file import load_study

__all__ = ["main"]

#: Errors reported as one line (anything else is a bug and keeps its traceback).
_USER_ERRORS = (
    ValueError, TypeError, ArithmeticError, ConvergenceError, OSError, MemoryError,
    np.linalg.LinAlgError, OutputLockedError, MonteCarloError,
)


class _CliError(Exception):
    """An error of the command line itself (bad option, unusable output folder)."""


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return text or type(err).__name__


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 1."""

    def error(self, message: str):  # noqa: D102 - argparse hook
        raise SystemExit(f"{self.prog}: error: {_one_line(Exception(message))}")


def _params(overrides: Sequence[str]) -> CraneParams:
    changes: dict[str, float] = {}
    given: dict[str, str] = {}
    for item in overrides:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise _CliError(f"--set expects NAME=VALUE, got {item!r}")
        if name in given:
            raise _CliError(f"--set {name} given more than once ({given[name]} and {value}); "
                            "give each parameter once")
        given[name] = value
        try:
            changes[name] = float(value)
        except ValueError:
            raise _CliError(f"--set {name}: {value!r} is not a number") from None
    try:
        return CraneParams().replace(**changes)
    except (TypeError, ValueError) as err:
        raise _CliError(f"--set: {err}") from None


def _check_out(path: str) -> Path:
    """The output folder: created if missing, and writable; checked before computing."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise _CliError(f"--out {path}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _CliError(f"--out {path}: cannot create the folder ({err.strerror})") from None
    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        raise _CliError(f"--out {path}: the folder is not writable ({err.strerror})") from None
    return out


def _positive(value: str, option: str, kind=int):
    try:
        v = kind(value)
    except ValueError:
        raise _CliError(f"{option}: {value!r} is not a {kind.__name__}") from None
    if not (math.isfinite(v) and v > 0):
        raise _CliError(f"{option}: must be > 0 (finite), got {value}")
    return v


def _validate(args) -> int:
    runs = None if args.runs is None else _positive(args.runs, "--runs")
    if runs is not None and runs > MAX_RUNS:  # (before the output folder is made)
        raise _CliError(f"--runs: must be <= {MAX_RUNS} (MAX_RUNS, as a scenario file's runs), "
                        f"got {args.runs}")
    out = _check_out(args.out)
    workers = None if args.workers is None else _positive(args.workers, "--workers")
    duration = None if args.duration is None else _positive(args.duration, "--duration", float)
    path = Path(args.scenario)
    if not path.is_file():
        raise _CliError(f"{args.scenario}: no such scenario file")

    scenario = load_scenario(path)
    res = validate(scenario, out, runs=runs, workers=workers, duration=duration,
                   figures=not args.no_figures, progress=not args.no_progress)
    agg = res["aggregate"]

    def show(key, fmt):
        a = agg.get(key)
        return "n/a" if a is None or a["mean"] is None else fmt.format(a["mean"])

    failed = f", {res['n_failed']} failed (results.json: failures)" if res.get("n_failed") \
        else ""
    head = f"wrote {out}/results.json: {res.get('n_completed', res['n_runs'])} run(s){failed}, "
    if "maneuver" in res:  # a load transfer: tracking, after arrival
        print(f"{head}maneuver RMS |P - P_ref(t)| {show('rms_track_m', '{:.4f}')} m, after "
              f"arrival {show('rms_after_m', '{:.4f}')} m, "
              f"{show('attenuation_after_db', '{:.1f}')} dB, stable "
              f"{show('stable', '{:.0%}')}, in {res['wall_time_s']:.1f} s")
        return 0
    print(f"{head}attenuation "
          f"{show('attenuation_db', '{:.1f}')} dB, RMS |P - P_ref| "
          f"{show('rms_ref', '{:.4f}')} m, stable {show('stable', '{:.0%}')}, "
          f"in {res['wall_time_s']:.1f} s")
    return 0


def _cell(study, args, out: Path) -> int:
    """``--cell INDEX``: write that run's scenario file and rerun it."""
    try:
        index = int(args.cell)
    except ValueError:
        raise _CliError(f"--cell: {args.cell!r} is not an integer") from None
    if not 0 <= index < study.n_runs:
        raise _CliError(f"--cell: must be in [0, {study.n_runs - 1}] (the study's runs), "
                        f"got {args.cell}")
    res = rerun_cell(study, index, out, progress=not args.no_progress)
    rms = res["results"]["runs"][0]["rms_closed"] if res["results"]["runs"] else None
    row = res["row"]
    was = "" if row is None or row["result"] is None else \
        f" (the study's row: {row['result']['rms_closed']:.6g} m)"
    print(f"wrote {res['file']} and reran it into {out}/run_{index}: rms_closed "
          f"{'failed' if rms is None else f'{rms:.6g} m'}{was}")
    return 0


def _operability(args) -> int:
    path = Path(args.study)
    if not path.is_file():
        raise _CliError(f"{args.study}: no such study file")
    workers = None if args.workers is None else _positive(args.workers, "--workers")
    if args.address is not None and not args.address.strip():
        raise _CliError("--address: must be a scheduler address, e.g. tcp://host:8786")
    out = _check_out(args.out)
    study = load_study(path)
    if args.cell is not None:
        return _cell(study, args, out)
    res = run_operability(study, out, workers=workers, address=args.address,
                          resume=args.resume, progress=not args.no_progress,
                          figures=not args.no_figures)
    ops = ", ".join(f"{p['operability_percent']:.1f} %" for p in res["operability"])
    failed = f", {res['n_failed']} failed (runs.csv: error)" if res["n_failed"] else ""
    print(f"wrote {out}/runs.csv and {out}/summary.json: {res['n_runs']} run(s) "
          f"({res['computed']} computed){failed}; operability per pose: {ops}; "
          f"in {res['wall_time_s']:.1f} s")
    return 0


def _run(args) -> int:
    if args.command == "validate":
        return _validate(args)
    if args.command == "operability":
        return _operability(args)
    params = _params(args.set)
    if args.command == "reproduce":
        _check_out(args.out)

        results = reproduce(args.out, params, figures=not args.no_figures,
                            animate=args.animate, control=args.control)
        print(f"wrote {args.out}/results.json and {args.out}/report.md "
              f"in {results['wall_time_s']:.1f} s")
        return 0

    model = CraneModel(params, lock_s=None if args.free_s else params.s0)
    json.dump([e.as_dict() for e in find_equilibria(model)], sys.stdout, indent=1)
    print()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crane-lti`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (0).

    Raises
    ------
    SystemExit
        On any error, with a one-line message (printed on stderr, exit status 1);
        with ``--debug`` the original exception propagates with its traceback.
    """
    parser = _Parser(prog="crane-lti", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    rep = sub.add_parser("reproduce", help="reproduce the report's results into a folder")
    rep.add_argument("--out", required=True, help="output folder (created if missing)")
    rep.add_argument("--no-figures", action="store_true", help="skip the figures")
    rep.add_argument("--animate", action="store_true", help="also write seed_scenario.gif")
    rep.add_argument("--control", choices=("full", "quick", "off"), default="full",
                     help="load-motion compensation headline: full (600 s runs, 50 sea "
                          "realizations, MPC at 4 torque limits; a few minutes on 2 cores), "
                          "quick (short runs) or off")
    eq = sub.add_parser("equilibria", help="list all equilibria (JSON)")
    eq.add_argument("--free-s", action="store_true", help="telescope free (4 DOF)")
    val = sub.add_parser("validate", help="run a closed-loop scenario (TOML) into a folder")
    val.add_argument("scenario", help="scenario file (TOML), e.g. scenarios/report_waves.toml")
    val.add_argument("--out", required=True, help="output folder (created if missing)")
    val.add_argument("--runs", help=f"number of runs, 1 to {MAX_RUNS} (default: the scenario's)")
    val.add_argument("--workers", help="executor workers (default: the scenario's)")
    val.add_argument("--duration", help="length of each run [s] (window: its second half)")
    val.add_argument("--no-figures", action="store_true", help="skip the figures")
    val.add_argument("--no-progress", action="store_true", help="no progress bar")
    op = sub.add_parser("operability", help="run an operability (workability) study over "
                        "poses and a scatter diagram of sea states (TOML) into a folder")
    op.add_argument("study", help="study file (TOML), e.g. scenarios/operability_example.toml")
    op.add_argument("--out", required=True, help="output folder (created if missing)")
    op.add_argument("--workers", help="workers (default: the study's, else the cores)")
    op.add_argument("--address", help="scheduler of a running dask cluster, e.g. "
                    "tcp://host:8786 (implies the dask executor)")
    op.add_argument("--resume", action="store_true",
                    help="finish the study in --out: compute only the runs without a record")
    op.add_argument("--cell", metavar="INDEX", help="write run INDEX's one-run scenario "
                    "file into --out and rerun it (crane-lti validate of it)")
    op.add_argument("--no-figures", action="store_true", help="skip the figures")
    op.add_argument("--no-progress", action="store_true", help="no progress bar")
    for p in (rep, eq):
        p.add_argument(
            "--set", action="append", default=[], metavar="NAME=VALUE",
            help="override a parameter, e.g. --set kw=3e7 (each parameter once)",
        )
    args = parser.parse_args(argv)
    try:
        return _run(args)
    except (_CliError, *_USER_ERRORS) as err:
        if args.debug:
            raise
        raise SystemExit(f"crane-lti: error: {_one_line(err)}") from None


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
