"""Command line: ``crane-lti reproduce --out DIR`` and small analysis commands."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from .params import CraneParams

__all__ = ["main"]


def _params(overrides: Sequence[str]) -> CraneParams:
    changes = {}
    for item in overrides:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--set expects NAME=VALUE, got {item!r}")
        try:
            changes[name.strip()] = float(value)
        except ValueError:
            raise SystemExit(f"--set {name}: {value!r} is not a number") from None
    try:
        return CraneParams().replace(**changes)
    except (TypeError, ValueError) as err:
        raise SystemExit(f"--set: {err}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``crane-lti`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(prog="crane-lti", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="reproduce the report's results into a folder")
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--no-figures", action="store_true", help="skip the figures")
    rep.add_argument("--animate", action="store_true", help="also write seed_scenario.gif")
    eq = sub.add_parser("equilibria", help="list all equilibria (JSON)")
    eq.add_argument("--free-s", action="store_true", help="telescope free (4 DOF)")
    for p in (rep, eq):
        p.add_argument(
            "--set", action="append", default=[], metavar="NAME=VALUE",
            help="override a parameter, e.g. --set kw=3e7 (repeatable)",
        )
    args = parser.parse_args(argv)
    params = _params(args.set)
    if args.command == "reproduce":
        from .report import OperatingPointError, reproduce

        try:
            results = reproduce(args.out, params, figures=not args.no_figures,
                                animate=args.animate)
        except OperatingPointError as err:
            raise SystemExit(f"crane-lti reproduce: {err}") from None
        print(f"wrote {args.out}/results.json and {args.out}/report.md "
              f"in {results['wall_time_s']:.1f} s")
        return 0
    from .equilibria import find_equilibria
    from .nonlinear import CraneModel

    model = CraneModel(params, lock_s=None if args.free_s else params.s0)
    json.dump([e.as_dict() for e in find_equilibria(model)], sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
