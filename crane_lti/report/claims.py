"""Statements of the reproduction report, made from numbers (data -> sentences).

Every sentence of ``report.md`` that compares a value of the run with a value printed
in the source report is a :class:`Claim`: the two numbers, the tolerance, the verdict
computed from them, and the sentence worded from the verdict. ``results.json`` stores
the claims, so a test can re-check each one against the tables.

The rule for a verdict: ``agrees`` if ``|ours - printed| <= atol`` element-wise (for
complex values on the real and imaginary parts separately). ``atol`` is half a unit of
the last printed digit unless a claim says otherwise.

The number formats and the Markdown table of every section of ``report.md`` are here too.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from decimal import Decimal
from typing import Any

import numpy as np

__all__ = ["Claim", "compare", "fmt", "fmt_complex", "fmt_tuple", "fmt_db", "fmt_mm", "clean_zero",
           "fixed", "print_tolerance", "half_unit", "table_lines"]


def clean_zero(x: float, scale: float = 1.0, rel: float = 1e-12) -> float:
    """``x`` with round-off zeros (``|x| <= rel * scale``) and ``-0.0`` made ``0.0``.

    Parameters
    ----------
    x : float
        Value.
    scale : float, optional
        Magnitude that ``x`` is compared with.
    rel : float, optional
        Relative threshold below which ``x`` counts as zero.

    Returns
    -------
    float
    """
    x = float(x)
    if abs(x) <= rel * abs(scale):
        return 0.0
    return x + 0.0


def fmt(x: float, digits: int = 6, scale: float | None = None) -> str:
    """``x`` to ``digits`` significant digits, round-off zeros printed as ``0``.

    Parameters
    ----------
    x : float
        Value.
    digits : int, optional
        Significant digits.
    scale : float, optional
        Magnitude for the round-off test (default ``|x|``, i.e. only ``-0`` is fixed).

    Returns
    -------
    str
    """
    v = clean_zero(x, abs(x) if scale is None else scale)
    text = f"{v:.{digits}g}"
    return "0" if text in ("-0", "0") else text


def fixed(x: float, decimals: int, plus: bool = False) -> str:
    """``x`` with ``decimals`` decimals, rounded first so that no ``-0.00`` is printed.

    Parameters
    ----------
    x : float
        Value (NaN prints as ``nan``).
    decimals : int
        Decimals.
    plus : bool, optional
        Print a ``+`` for non-negative values.

    Returns
    -------
    str
    """
    v = float(np.round(float(x), decimals)) + 0.0
    return f"{v:{'+' if plus else ''}.{decimals}f}"


def fmt_complex(z: complex, decimals: int = 4) -> str:
    """``a + bi`` with ``decimals`` decimals and no negative zeros.

    Parameters
    ----------
    z : complex
        Value.
    decimals : int, optional
        Decimals of both parts.

    Returns
    -------
    str
    """
    re = np.round(z.real, decimals) + 0.0
    im = np.round(z.imag, decimals) + 0.0
    return f"{re:.{decimals}f} {'+' if im >= 0 else '-'} {abs(im):.{decimals}f}i"


def fmt_tuple(values, digits: int = 6, scale: float | None = None) -> str:
    """``(a, b, ...)`` with each value written by :func:`fmt`.

    Parameters
    ----------
    values : iterable of float
        Values.
    digits : int, optional
        Significant digits.
    scale : float, optional
        Magnitude for the round-off test of :func:`fmt`.

    Returns
    -------
    str
    """
    return "(" + ", ".join(fmt(v, digits, scale) for v in values) + ")"


def fmt_db(x: float | None) -> str:
    """``x`` in dB with one decimal (``"n/a"`` for a missing value).

    Parameters
    ----------
    x : float or None
        Value [dB].

    Returns
    -------
    str
    """
    return "n/a" if x is None else f"{fixed(x, 1)} dB"


def fmt_mm(x: float | None) -> str:
    """``x`` [m] in mm with two decimals (``"n/a"`` for a missing value).

    Parameters
    ----------
    x : float or None
        Value [m].

    Returns
    -------
    str
    """
    return "n/a" if x is None else f"{fixed(1e3 * x, 2)} mm"


def table_lines(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """The lines of a Markdown table.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequences
        Cells of each row (written with ``str``).

    Returns
    -------
    list of str
        The header line, the rule and one line per row.
    """
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])


def half_unit(printed: float) -> float:
    """Half a unit of the last significant digit of a printed number.

    Parameters
    ----------
    printed : float
        The number as printed (e.g. ``5.34e7`` gives ``5e5``, ``31.41`` gives
        ``0.005``).

    Returns
    -------
    float
    """

    exponent = Decimal(f"{float(printed):.6g}").normalize().as_tuple().exponent
    return 0.5 * 10.0 ** int(exponent) * (1 + 1e-9)


def print_tolerance(decimals: int) -> float:
    """Half a unit of the last of ``decimals`` printed decimals (plus round-off slack).

    Parameters
    ----------
    decimals : int
        Decimals printed.

    Returns
    -------
    float
    """
    return 0.5 * 10.0 ** (-decimals) * (1 + 1e-9)


@dataclass(frozen=True)
class Claim:
    """One comparison of the run with the printed report, and its sentence.

    Attributes
    ----------
    key : str
        Identifier (``"2.2c eigenvalue 5"``).
    source : str
        Dotted path of ``ours`` in results.json (list items by index).
    ours, printed : list of float
        Our values and the printed ones (complex values as ``[re, im]`` pairs,
        flattened).
    atol : float
        Tolerance on each element.
    unit : str
        Unit of the values.
    agrees : bool
        ``max |ours - printed| <= atol``.
    like : bool
        False when the run's parameters or operating point differ from the report's,
        so that the two numbers describe different things (the sentence says so).
    text : str
        The sentence of the report.
    scale : float
        ``ours`` is the value at ``source`` divided by ``scale``.
    transform : str
        Applied to the value at ``source`` before scaling: ``""`` (none), ``"sign"``
        or ``"log10"`` (of the absolute value).
    """

    key: str
    source: str
    ours: list[float]
    printed: list[float]
    atol: float
    unit: str
    agrees: bool
    like: bool
    text: str = field(default="")
    scale: float = 1.0
    transform: str = ""

    def as_dict(self) -> dict:
        """JSON-able dictionary of the claim."""
        return asdict(self)


def _flat(v) -> list[float]:
    a = np.asarray(v)
    if np.iscomplexobj(a):
        a = np.stack([a.real, a.imag], axis=-1)
    return [clean_zero(x) for x in np.ravel(a).astype(float)]


def compare(
    key: str,
    source: str,
    ours,
    printed,
    atol: float,
    unit: str,
    what: str,
    shown_ours: str,
    shown_printed: str,
    unlike: str = "",
    scale: float = 1.0,
    transform: str = "",
) -> Claim:
    """Compare our value with the printed one and word the verdict.

    Parameters
    ----------
    key : str
        Identifier of the claim.
    source : str
        Path of our value in results.json.
    ours, printed : float, complex or array_like
        Values of the same shape.
    atol : float
        Tolerance per element.
    unit : str
        Unit (for the sentence).
    what : str
        What is compared (``"the slowest eigenvalue pair"``).
    shown_ours, shown_printed : str
        The values as shown in the tables.
    unlike : str, optional
        Why the two values are not like for like (other parameters, another
        operating point); empty if they are. The sentence says it.
    scale : float, optional
        ``ours`` is the value at ``source`` divided by this.
    transform : str, optional
        ``""``, ``"sign"`` or ``"log10"``: how ``ours`` follows from ``source``.

    Returns
    -------
    Claim
    """
    o, p = _flat(ours), _flat(printed)
    if len(o) != len(p):
        raise ValueError(f"{key}: {len(o)} values against {len(p)} printed")
    diff = float(np.max(np.abs(np.subtract(o, p)))) if o else 0.0
    agrees = bool(diff <= atol)
    u = f" {unit}" if unit else ""
    if not np.all(np.isfinite(o)):
        text = (f"{what}: not defined for these parameters (ours is {shown_ours}), so it "
                f"cannot be compared with the printed {shown_printed}{u}")
    elif agrees:
        text = f"{what}: ours {shown_ours}{u} agrees with the printed {shown_printed}{u}"
        text += f" (tolerance {atol:.2g})" if atol > 0 else " (exactly)"
    else:
        text = (f"{what}: ours {shown_ours}{u} differs from the printed {shown_printed}{u} "
                f"(largest difference {diff:.3g}{u}")
        text += f", tolerance {atol:.2g})" if atol > 0 else ")"
    if unlike:
        text += f" (not like for like: {unlike})"
    return Claim(key, source, o, p, float(atol), unit, bool(agrees), not unlike, text + ".",
                 float(scale), transform)
