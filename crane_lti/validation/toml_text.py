"""TOML text of a plain dictionary (what :mod:`tomllib` reads back to the same values).

Used to write a scenario file of one run of a study (``crane-lti operability --cell``):
top-level scalars and lists first, then one ``[table]`` per dictionary, with nested
dictionaries as inline tables. Floats are written with :func:`repr` (they read back
bit for bit); None values are left out.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

__all__ = ["toml_text"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else '"' + k.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()
                                if x is not None) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"toml_text: cannot write a {type(v).__name__} ({v!r})")


def toml_text(data: Mapping, header: str = "") -> str:
    """The TOML text of ``data``.

    Parameters
    ----------
    data : mapping
        Top-level keys: scalars, lists and dictionaries (a dictionary becomes a table,
        a dictionary inside it an inline table).
    header : str, optional
        A comment put first (each line prefixed with ``#``).

    Returns
    -------
    str
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    tables = []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, Mapping):
            tables.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, table in tables:
        lines += ["", f"[{_key(k)}]"]
        lines += [f"{_key(n)} = {_value(x)}" for n, x in table.items() if x is not None]
    return "\n".join(lines) + "\n"
