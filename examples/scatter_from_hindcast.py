"""Build a scatter diagram from a record of hourly sea states (how the shipped one is made).

An operability study weighs each (Hs, Tp) cell by how often it occurs. A metocean
record (a buoy or a hindcast: one row per hour with Hs and Tz or Tp) becomes a scatter
table with :func:`crane_lti.validation.scatter_from_records`; ``[scatter] file = "..."``
of a study file then reads the CSV written here.

The shipped table ``ec_benchmark_A`` (``[scatter] table = "ec_benchmark_A"``) is this
script run on dataset A of the OMAE 2019 benchmarking exercise on environmental contours
(Haselsteiner et al. 2019; the file ``datasets/A.txt`` of
github.com/ec-benchmark-organizers/ec-benchmark, also ``datasets/ec-benchmark_dataset_A.txt``
of github.com/virocon-organization/virocon; NDBC data, 1996-2005, 82805 hours)::

    python examples/scatter_from_hindcast.py ec-benchmark_dataset_A.txt \
        crane_lti/validation/data/ec_benchmark_A.csv

The input is text with a header line and ``time; Hs (m); Tz (s)`` rows (``;`` or ``,``
separated; ``--period Tp`` if the third column holds peak periods).
"""

from __future__ import annotations

import argparse

import numpy as np

from crane_lti.validation.scatter import scatter_from_records, write_scatter_csv


def main(argv: list[str] | None = None) -> None:
    """Read the record, bin it, write the CSV and print its marginals."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("record", help="hourly sea states: time; Hs [m]; Tz or Tp [s]")
    ap.add_argument("out", help="the scatter CSV to write")
    ap.add_argument("--period", choices=("Tz", "Tp"), default="Tz")
    ap.add_argument("--gamma", type=float, default=3.3, help="JONSWAP gamma of Tz -> Tp")
    args = ap.parse_args(argv)
    with open(args.record, encoding="utf-8") as fh:
        delim = ";" if ";" in fh.readline() else ","
    data = np.loadtxt(args.record, delimiter=delim, skiprows=1, usecols=(1, 2))
    table = scatter_from_records(data[:, 0], data[:, 1], period=args.period,
                                 gamma=args.gamma, source=args.record)
    write_scatter_csv(table, args.out)
    print(f"{int(table.p.sum())} records; Hs classes (upper limits) {table.Hs.tolist()} m; "
          f"Tp classes (centres) {table.Tp.tolist()} s")
    print("share per Tp class:", np.round(table.p.sum(axis=0) / table.p.sum(), 4).tolist())


if __name__ == "__main__":
    main()
