"""Controller files as strict as scenario files: the limits, the parser and the schema.

:func:`read_json` reads a controller file within limits: at most :data:`MAX_BYTES`
bytes, UTF-8 text (a binary or pickle file is refused by name), nested at most
:data:`MAX_DEPTH` levels (counted on the text before parsing, so that no
``RecursionError`` can come out of the parser), no ``NaN``/``Infinity`` literals (not
JSON) and no key given twice in one table (the second would silently win).

:func:`check_document` checks a controller dictionary (what
:func:`~crane_lti.controllers.files.controller_to_dict` writes) before any object is
built, one schema per kind (``LinearController``, ``ExactOutputController``, ``MPC``):
the required keys are there and no other (an unknown key is refused with the accepted
list), numbers are JSON numbers (not strings, not booleans) and finite, names are
strings, vectors and matrices have the shapes the signal names and the state matrix
give, and the ``plant`` section (required; ``null`` for a controller saved without a
plant) has its own keys. Every error is a :class:`ControllerFileError` naming the file
and the dotted key (``ctrl.json: matrices.A: ...``).

:func:`state_matrix` is the matrix whose spectral radius tells whether the controller
alone is stable: ``A`` of a linear controller, the estimator's recursion of an
exact-output controller (``A (I - L C)``, with a design delay ``- B F (I - Lu C)``), and
none for an MPC (its ``A`` is the prediction model; its loop closes through the QP).
"""

from __future__ import annotations

import json
import math
import numbers
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from crane_lti.controllers.discrete import MAX_DESIGN_DELAY
from crane_lti.controllers.mpc.settings import FAILURE_MODES

__all__ = [
    "FORMAT",
    "KINDS",
    "MAX_BYTES",
    "MAX_DEPTH",
    "RADIUS_TOL",
    "VERSION",
    "ControllerFileError",
    "check_document",
    "check_mpc_table",
    "read_json",
    "state_matrix",
]

#: Format tag written in every controller file.
FORMAT = "crane_lti.controller"
#: Version of the format this code writes and reads.
VERSION = 1
#: Controller kinds a file can hold.
KINDS = ("LinearController", "ExactOutputController", "MPC")
#: Largest controller file read [bytes] (64 MiB).
MAX_BYTES = 64 * 2**20
#: Deepest nesting of lists and tables in a controller file.
MAX_DEPTH = 64
#: A spectral radius above ``1 + RADIUS_TOL`` is unstable (an integrator's 1 is not).
RADIUS_TOL = 1e-9

_COMMON_HEAD = ("format", "version", "kind", "Ts", "measured", "commands")
#: Top-level keys of each kind, in the order the writer puts them.
TOP_KEYS = {
    "LinearController": (*_COMMON_HEAD, "state_names", "y_op", "u_op", "x0", "matrices",
                         "recipe", "plant"),
    "ExactOutputController": (*_COMMON_HEAD, "regulated", "state_names", "delay", "y_op",
                              "u_op", "x_op", "z_op", "matrices", "recipe", "plant"),
    "MPC": (*_COMMON_HEAD, "state_names", "y_op", "u_op", "mpc", "recipe", "plant"),
}
_LINEAR_MATRICES = ("A", "By", "Bu", "C", "Dy", "Du")
_EXACT_MATRICES = ("A", "B", "C", "L", "Lu", "F", "Cz")
_MPC_KEYS = ("type", "version", "Ts", "N", "measured", "commands", "state_names", "A", "B",
             "Q", "R", "P", "n_regulated", "C", "L", "u_op", "y_op", "x_init", "u_min",
             "u_max", "rate_max", "Cz", "z_min", "z_max", "soft", "soft_l1", "soft_l2",
             "on_failure", "eps", "max_iter")
_PLANT_KEYS = ("states", "inputs", "outputs", "q0", "u0")
_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_NOT_BRACKET = re.compile(r"[^\[\]{}]+")


class ControllerFileError(ValueError):
    """A controller file that cannot be read, or that does not match the plant.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (or where an in-memory dictionary came from).
    key : str
        Dotted key of the offending entry (e.g. ``"matrices.A"``), or ``""`` for the
        file as a whole.
    message : str
        What is wrong and what is accepted.

    Attributes
    ----------
    path : str
        The file.
    key : str
        The key.
    """

    def __init__(self, path, key: str, message: str) -> None:
        super().__init__(f"{path}: {key}: {message}" if key else f"{path}: {message}")
        self.path = str(path)
        self.key = key
        self._message = message

    def __reduce__(self):
        return (type(self), (self.path, self.key, self._message))


# ---------------------------------------------------------------------- reading

def _nesting_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` outside strings (text that is not JSON may
    count wrong; the parser refuses it then)."""
    brackets = _NOT_BRACKET.sub("", _STRING.sub("", text))
    if not brackets:
        return 0
    b = np.frombuffer(brackets.encode("ascii"), dtype=np.uint8)
    steps = np.where((b == ord("[")) | (b == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


def read_json(path: str | Path) -> object:
    """The parsed JSON of a controller file, read within the limits.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    object
        What the file holds (a dict for a controller file).

    Raises
    ------
    ControllerFileError
        The file cannot be read, exceeds :data:`MAX_BYTES` or :data:`MAX_DEPTH`, is not
        UTF-8 text (a binary or pickle file) or not JSON, has a ``NaN``/``Infinity``
        literal or a key twice in one table.
    """
    path = Path(path)
    try:
        size = path.stat().st_size
        if size <= MAX_BYTES:
            with path.open("rb") as fh:
                data = fh.read(MAX_BYTES + 1)
            size = len(data)
    except OSError as exc:
        raise ControllerFileError(path, "", f"cannot read the file ({exc.strerror or exc})"
                                  ) from None
    if size > MAX_BYTES:
        raise ControllerFileError(path, "", f"{size} bytes, more than the {MAX_BYTES} bytes "
                                  f"({MAX_BYTES / 2**20:g} MiB) a controller file may have")
    if data[:1] == b"\x80":
        raise ControllerFileError(path, "", "not a JSON controller file (a Python pickle? "
                                  "controller files are the JSON of save_controller)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ControllerFileError(
            path, "", f"not a JSON controller file (not UTF-8 text: byte "
            f"{data[exc.start]:#04x} at offset {exc.start}; a binary or pickle file?)"
        ) from None
    depth = _nesting_depth(text)
    if depth > MAX_DEPTH:
        raise ControllerFileError(path, "", f"nested {depth} levels deep, more than the "
                                  f"{MAX_DEPTH} levels a controller file may have")

    def pairs(items):
        table = {}
        for k, v in items:
            if k in table:
                raise ControllerFileError(path, "", f"the key {k!r} is given twice in one "
                                          "table (the second would silently win)")
            table[k] = v
        return table

    def constant(name):
        raise ControllerFileError(path, "", f"not a JSON controller file ({name} is not a "
                                  "JSON number; non-finite values are refused)")

    try:
        return json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
    except ControllerFileError:
        raise
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, too many digits
        raise ControllerFileError(path, "", f"not a JSON controller file ({exc})") from None


# ---------------------------------------------------------------------- values

def _join(key: str, sub) -> str:
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    return f"{key}.{sub}" if key else str(sub)


def _shown(value) -> str:
    """A value for a message: its JSON spelling (short) and what it is."""
    if value is None:
        return "null"
    if isinstance(value, bool | np.bool_):
        return f"{str(bool(value)).lower()} (a boolean)"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"{text!r} (a string)"
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list | tuple):
        return f"a list of {len(value)}"
    return repr(value)[:40]


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)


class _Reader:
    """Checks of one document, each error naming the file and the dotted key."""

    def __init__(self, path) -> None:
        self.path = path

    def fail(self, key: str, message: str):
        raise ControllerFileError(self.path, key, message)

    def table(self, value, key: str, required: Sequence[str],
              optional: Sequence[str] = ()) -> Mapping:
        if not isinstance(value, Mapping):
            self.fail(key, f"must be a table (a JSON object), got {_shown(value)}")
        accepted = (*required, *optional)
        for k in value:
            if k not in accepted:
                self.fail(_join(key, k), f"unknown key; accepted keys: {', '.join(accepted)}")
        for k in required:
            if k not in value:
                self.fail(_join(key, k), f"missing; required keys: {', '.join(required)}")
        return value

    def number(self, value, key: str, *, positive: bool = False) -> float:
        if not _is_number(value):
            self.fail(key, f"must be a number, got {_shown(value)}")
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            self.fail(key, f"must be finite, got {_shown(value)}")
        if positive and not x > 0:
            self.fail(key, f"must be > 0, got {_shown(value)}")
        return x

    def integer(self, value, key: str, low: int | None = None,
                high: int | None = None) -> int:
        if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
            self.fail(key, f"must be an integer, got {_shown(value)}")
        if (low is not None and value < low) or (high is not None and value > high):
            rng = (f">= {low}" if high is None else str(low) if low == high
                   else f"in {low}..{high}")
            self.fail(key, f"must be {rng}, got {value}")
        return int(value)

    def boolean(self, value, key: str) -> bool:
        if not isinstance(value, bool | np.bool_):
            self.fail(key, f"must be true or false, got {_shown(value)}")
        return bool(value)

    def sequence(self, value, key: str, n: int | None = None) -> Sequence:
        if isinstance(value, np.ndarray) and value.ndim >= 1:  # an in-memory dictionary
            value = value.tolist()
        if not isinstance(value, list | tuple):
            self.fail(key, f"must be a list, got {_shown(value)}")
        if n is not None and len(value) != n:
            self.fail(key, f"must have {n} entries, got {len(value)}")
        return value

    def names(self, value, key: str, n: int | None = None, *,
              unique: bool = False) -> list[str]:
        seq = self.sequence(value, key, n)
        for i, v in enumerate(seq):
            if not isinstance(v, str):
                self.fail(_join(key, i), f"must be a name (a string), got {_shown(v)}")
        if unique and len(set(seq)) != len(seq):
            twice = sorted({v for v in seq if seq.count(v) > 1})
            self.fail(key, f"names {twice} appear more than once")
        return list(seq)

    def vector(self, value, key: str, n: int | None = None, *,
               nullable: bool = False) -> np.ndarray:
        """Numbers (``null`` for +-inf with ``nullable``): a float array."""
        seq = self.sequence(value, key, n)
        if not nullable and all(type(v) is float or type(v) is int for v in seq):
            try:
                arr = np.array(seq, dtype=float)
            except OverflowError:
                arr = None
            if arr is not None and np.all(np.isfinite(arr)):
                return arr
        out = np.empty(len(seq))
        for i, v in enumerate(seq):
            out[i] = np.nan if (nullable and v is None) else self.number(v, _join(key, i))
        return out

    def rows(self, value, key: str, n_rows: int | None, n_cols: int) -> np.ndarray:
        """A matrix as a list of rows (the MPC's form)."""
        seq = self.sequence(value, key, n_rows)
        out = np.empty((len(seq), n_cols))
        for i, row in enumerate(seq):
            out[i] = self.vector(row, _join(key, i), n_cols)
        return out

    def flat_matrix(self, value, key: str) -> np.ndarray:
        """``{"shape": [rows, cols], "data": [row-major numbers]}``."""
        m = self.table(value, key, ("shape", "data"))
        shape = self.sequence(m["shape"], _join(key, "shape"), 2)
        r, c = (self.integer(v, _join(_join(key, "shape"), i), low=0)
                for i, v in enumerate(shape))
        data = self.vector(m["data"], _join(key, "data"))
        if data.size != r * c:
            self.fail(_join(key, "data"), f"has {data.size} values; shape [{r}, {c}] needs "
                      f"{r * c}")
        return data.reshape(r, c)

    def shape(self, arr: np.ndarray, key: str, shape: tuple[int, int], why: str) -> None:
        if arr.shape != shape:
            self.fail(key, f"must have shape {list(shape)} ({why}), got {list(arr.shape)}")

    def finite_tree(self, value, key: str) -> None:
        """Every number of a free-form table (a recipe) finite (no recursion)."""
        stack = [(value, key)]
        while stack:
            v, k = stack.pop()
            if isinstance(v, Mapping):
                stack.extend((sub, _join(k, str(name))) for name, sub in v.items())
            elif isinstance(v, list | tuple):
                stack.extend((sub, _join(k, i)) for i, sub in enumerate(v))
            elif _is_number(v) and not isinstance(v, numbers.Integral):
                self.number(v, k)


# ---------------------------------------------------------------------- schemas

def _check_head(r: _Reader, doc) -> str:
    if not isinstance(doc, Mapping) or doc.get("format") != FORMAT:
        tag = doc.get("format") if isinstance(doc, Mapping) else None
        r.fail("", f"not a crane_lti controller file (format tag {tag!r}, expected "
               f"{FORMAT!r})")
    version = doc.get("version")
    if isinstance(version, bool) or version != VERSION:
        r.fail("version", f"unsupported version {version!r} (this reads version {VERSION})")
    kind = doc.get("kind")
    if kind not in KINDS:
        r.fail("kind", f"must be one of {', '.join(KINDS)}; got {kind!r}")
    r.table(doc, "", TOP_KEYS[kind])
    return kind


def _check_common(r: _Reader, doc: Mapping) -> tuple[int, int]:
    r.number(doc["Ts"], "Ts", positive=True)
    ny = len(r.names(doc["measured"], "measured", unique=True))
    nu = len(r.names(doc["commands"], "commands", unique=True))
    r.names(doc["state_names"], "state_names")
    r.vector(doc["y_op"], "y_op", ny)
    r.vector(doc["u_op"], "u_op", nu)
    recipe = doc["recipe"]
    if recipe is not None:
        if not isinstance(recipe, Mapping):
            r.fail("recipe", f"must be a table or null, got {_shown(recipe)}")
        r.finite_tree(recipe, "recipe")
    _check_plant_section(r, doc["plant"])
    return ny, nu


def _check_plant_section(r: _Reader, plant) -> None:
    if plant is None:  # saved without plant=: nothing to check it against
        return
    r.table(plant, "plant", _PLANT_KEYS, ("params",))
    r.names(plant["states"], "plant.states")
    inputs = r.names(plant["inputs"], "plant.inputs")
    r.names(plant["outputs"], "plant.outputs")
    r.vector(plant["q0"], "plant.q0")
    r.vector(plant["u0"], "plant.u0", len(inputs))
    if "params" in plant:
        params = plant["params"]
        if not isinstance(params, Mapping):
            r.fail("plant.params", f"must be a table, got {_shown(params)}")
        for name, v in params.items():
            r.number(v, f"plant.params.{name}")


def _check_linear(r: _Reader, doc: Mapping, ny: int, nu: int) -> dict[str, np.ndarray]:
    mats = r.table(doc["matrices"], "matrices", _LINEAR_MATRICES)
    m = {k: r.flat_matrix(mats[k], f"matrices.{k}") for k in _LINEAR_MATRICES}
    A = m["A"]
    nx = A.shape[0]
    r.shape(A, "matrices.A", (nx, nx), "square")
    expect = {"By": ((nx, ny), "states x measured"), "Bu": ((nx, nu), "states x commands"),
              "C": ((nu, nx), "commands x states"), "Dy": ((nu, ny), "commands x measured"),
              "Du": ((nu, nu), "commands x commands")}
    for k, (shape, why) in expect.items():
        r.shape(m[k], f"matrices.{k}", shape, why)
    r.names(doc["state_names"], "state_names", nx)
    r.vector(doc["x0"], "x0", nx)
    return m


def _check_exact_recipe(r: _Reader, recipe, mats: Mapping) -> None:
    if not isinstance(recipe, Mapping):
        r.fail("recipe", f"the recipe of an exact-output controller must be a table, got "
               f"{_shown(recipe)}")
    for key in ("exact_output", "exact_dynamics"):
        if key in recipe:
            r.boolean(recipe[key], f"recipe.{key}")
    kind = recipe.get("output_map", "exact")
    if kind not in ("exact", "linear"):
        r.fail("recipe.output_map", f"must be 'exact' or 'linear' (a file rebuilds only "
               f"these), got {_shown(kind)}")
    dynamics = bool(recipe.get("exact_dynamics", False))
    if dynamics and "Hw" not in mats:
        r.fail("matrices.Hw", "missing: recipe.exact_dynamics is true and needs it")
    if not dynamics and "Hw" in mats:
        r.fail("matrices.Hw", "given, but recipe.exact_dynamics is not true (it would be "
               "ignored)")


def _check_exact(r: _Reader, doc: Mapping, ny: int, nu: int) -> dict[str, np.ndarray]:
    mats = r.table(doc["matrices"], "matrices", _EXACT_MATRICES, ("Hw",))
    _check_exact_recipe(r, doc["recipe"], mats)
    m = {k: r.flat_matrix(v, f"matrices.{k}") for k, v in mats.items()}
    na = m["A"].shape[0]
    nz = len(r.names(doc["regulated"], "regulated", unique=True))
    n = r.vector(doc["x_op"], "x_op").size
    if n > na:
        r.fail("x_op", f"has {n} states, more than the estimator's {na}")
    # Cz spans the plant states: x_op's, then a design's actuator-lag states, if any
    ncz = m["Cz"].shape[1] if m["Cz"].ndim == 2 and n <= m["Cz"].shape[1] <= na else n
    expect = {"A": ((na, na), "square"), "B": ((na, nu), "estimator states x commands"),
              "C": ((ny, na), "measured x estimator states"),
              "L": ((na, ny), "estimator states x measured"),
              "Lu": ((na, ny), "estimator states x measured"),
              "F": ((nu, na), "commands x estimator states"),
              "Cz": ((nz, ncz), "regulated x plant states (x_op's, then any lag states)"),
              "Hw": ((2, na), "wave forces Fw1, Fw2 x estimator states")}
    for k, arr in m.items():
        r.shape(arr, f"matrices.{k}", *expect[k])
    r.names(doc["state_names"], "state_names", na)
    r.integer(doc["delay"], "delay", 0, MAX_DESIGN_DELAY)
    r.vector(doc["z_op"], "z_op", nz)
    return m


def check_mpc_table(data, path="controller", prefix: str = "mpc") -> None:
    """Check an MPC description (:meth:`~crane_lti.controllers.mpc.MPC.to_dict`).

    Parameters
    ----------
    data : mapping
        The description.
    path : str or pathlib.Path, optional
        Where it came from, for the messages.
    prefix : str, optional
        Its key in the file (``"mpc"``; ``""`` for a bare ``MPC.to_dict`` file).

    Raises
    ------
    ControllerFileError
        Naming the key.
    """
    _check_mpc_table(_Reader(path), data, prefix)


def _check_mpc_table(r: _Reader, data, prefix: str) -> None:
    d = r.table(data, prefix, _MPC_KEYS, ("delay",))  # delay: absent in older files (0)

    def k(name):
        return _join(prefix, name)

    if d["type"] != "mpc":
        r.fail(k("type"), f"must be 'mpc', got {_shown(d['type'])}")
    r.integer(d["version"], k("version"), 1, 1)
    r.number(d["Ts"], k("Ts"), positive=True)
    r.integer(d["N"], k("N"), low=1)
    r.integer(d["n_regulated"], k("n_regulated"), low=0)
    r.integer(d["max_iter"], k("max_iter"), low=1)
    if "delay" in d:
        r.integer(d["delay"], k("delay"), 0, 2)
    for name in ("soft_l1", "soft_l2", "eps"):
        r.number(d[name], k(name))
    r.boolean(d["soft"], k("soft"))
    if d["on_failure"] not in FAILURE_MODES:
        r.fail(k("on_failure"), f"must be one of {', '.join(FAILURE_MODES)}; got "
               f"{_shown(d['on_failure'])}")
    ny = len(r.names(d["measured"], k("measured"), unique=True))
    m = len(r.names(d["commands"], k("commands"), unique=True))
    n = len(r.names(d["state_names"], k("state_names")))
    for name, shape in (("A", (n, n)), ("B", (n, m)), ("Q", (n, n)), ("R", (m, m)),
                        ("P", (n, n)), ("C", (ny, n)), ("L", (n, ny))):
        r.rows(d[name], k(name), *shape)
    nz = r.rows(d["Cz"], k("Cz"), None, n).shape[0]
    for name, size in (("u_op", m), ("y_op", ny), ("x_init", n)):
        r.vector(d[name], k(name), size)
    for name, size in (("u_min", m), ("u_max", m), ("z_min", nz), ("z_max", nz)):
        r.vector(d[name], k(name), size, nullable=True)
    if d["rate_max"] is not None:
        r.vector(d["rate_max"], k("rate_max"), m, nullable=True)


def _check_mpc(r: _Reader, doc: Mapping) -> None:
    _check_mpc_table(r, doc["mpc"], "mpc")
    inner = doc["mpc"]

    def plain(v):
        return [float(x) if _is_number(x) else x for x in v] if isinstance(v, list | tuple) \
            else float(v)

    for key in ("Ts", "measured", "commands", "state_names", "y_op", "u_op"):
        if plain(inner[key]) != plain(doc[key]):
            r.fail(f"mpc.{key}", f"differs from the file's {key} ({_shown(inner[key])} vs "
                   f"{_shown(doc[key])})")


def check_document(doc, path="controller") -> dict[str, np.ndarray]:
    """Check a controller dictionary against the schema of its kind.

    Parameters
    ----------
    doc : object
        What :func:`~crane_lti.controllers.files.controller_to_dict` writes (or a
        file's parsed JSON).
    path : str or pathlib.Path, optional
        Where it came from, for the messages.

    Returns
    -------
    dict of numpy.ndarray
        The matrices (empty for an MPC).

    Raises
    ------
    ControllerFileError
        The first violation, naming the file and the dotted key.
    """
    r = _Reader(path)
    kind = _check_head(r, doc)
    ny, nu = _check_common(r, doc)
    if kind == "LinearController":
        return _check_linear(r, doc, ny, nu)
    if kind == "ExactOutputController":
        return _check_exact(r, doc, ny, nu)
    _check_mpc(r, doc)
    return {}


def state_matrix(doc: Mapping, mats: Mapping[str, np.ndarray]) -> np.ndarray | None:
    """The controller's own state recursion (see the module docstring), or None (MPC).

    Parameters
    ----------
    doc : mapping
        A checked controller dictionary.
    mats : mapping
        Its matrices (from :func:`check_document`).

    Returns
    -------
    numpy.ndarray or None
    """
    if doc["kind"] == "LinearController":
        return mats["A"]
    if doc["kind"] == "ExactOutputController":
        A, B, C, L, Lu, F = (mats[k] for k in ("A", "B", "C", "L", "Lu", "F"))
        eye = np.eye(A.shape[0])
        rec = A @ (eye - L @ C)
        return rec - B @ F @ (eye - Lu @ C) if doc["delay"] else rec
    return None
