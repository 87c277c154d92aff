"""Where compiled code is cached: a user cache folder, never the installed package.

numba writes the machine code of every ``cache=True`` function next to its source
(``__pycache__``) unless ``numba.config.CACHE_DIR`` is set. Inside an installed
package those files outlive ``pip uninstall`` (pip does not know them) and a folder of
them left where the package was shadows a later editable install as an empty
namespace package. :func:`configure` is therefore run by ``import crane_lti`` before
any compiled function of the package is defined:

* if the user has set ``NUMBA_CACHE_DIR``, numba uses it as it is;
* otherwise ``numba.config.CACHE_DIR`` is set to :func:`cache_dir`, a folder of the
  user's cache (``$CRANE_LTI_CACHE_DIR``, else ``$XDG_CACHE_HOME/crane_lti`` or
  ``~/.cache/crane_lti``; ``~/Library/Caches/crane_lti`` on macOS,
  ``%LOCALAPPDATA%\\crane_lti`` on Windows) keyed by the package version and a hash of
  the sources of its compiled modules. numba checks a cached function against its own
  file only, not against the functions it calls; the key makes a change of any
  compiled module start a new folder, so nothing stale is ever loaded. Setting
  ``numba.config.CACHE_DIR`` (not the environment) also holds when numba was imported
  before ``crane_lti``.

:func:`loops_dir` holds the generated integrator loops
(:func:`crane_lti.simulation.integrator.compiled_loop`), always under the keyed folder.
Folders of other keys unused for :data:`PRUNE_AFTER_DAYS` days are removed.

When a compiled function has no machine code in the cache for this machine (a first
run, a new version, a new CPU), :func:`note_compiling` prints one line to stderr, once
per process, before it is compiled: ``crane_lti: compiling the simulator once for this
machine (...; cached in <folder>) ...``, so that a first call that compiles for minutes
does not look hung. ``CRANE_LTI_QUIET=1`` (:data:`QUIET_ENV`) silences it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numba

__all__ = [
    "PRUNE_AFTER_DAYS",
    "QUIET_ENV",
    "cache_dir",
    "configure",
    "has_cached_code",
    "loops_dir",
    "note_compiling",
    "prune",
    "source_key",
]

#: Cache folders of other keys (other versions or sources) unused this long are removed.
PRUNE_AFTER_DAYS = 14
_PACKAGE = Path(__file__).resolve().parent
_STAMP = ".last_used"
_STATE: dict[str, Path] = {}
#: Environment variable that silences the note of :func:`note_compiling` when set to
#: anything but ``""`` or ``"0"``.
QUIET_ENV = "CRANE_LTI_QUIET"
_NOTED: set[str] = set()


def source_key(package: Path | None = None) -> str:
    """Version and hash of the package's compiled modules (the files that use numba).

    Parameters
    ----------
    package : pathlib.Path, optional
        Folder of the sources (default: this package).

    Returns
    -------
    str
        ``"<version>-<16 hex digits>"``: the same for the same sources and numba.
    """

    try:
        ver = version("crane-lti")
    except PackageNotFoundError:  # pragma: no cover - run from a checkout, not installed
        ver = "src"
    root = _PACKAGE if package is None else Path(package)
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            h.update(str(path.relative_to(root)).encode())
            h.update(text)
    return f"{ver}-{h.hexdigest()[:16]}"


def _user_cache_root() -> Path:
    env = os.environ.get("CRANE_LTI_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32":  # pragma: no cover - platform
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "crane_lti"
    if sys.platform == "darwin":  # pragma: no cover - platform
        return Path.home() / "Library" / "Caches" / "crane_lti"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "crane_lti"


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def prune(root: Path, keep: Path) -> None:
    """Remove the folders in ``root`` other than ``keep`` unused for :data:`PRUNE_AFTER_DAYS`.

    Parameters
    ----------
    root : pathlib.Path
        Folder of the keyed cache folders.
    keep : pathlib.Path
        The folder in use (never removed).
    """
    limit = time.time() - PRUNE_AFTER_DAYS * 86400.0
    try:
        siblings = [p for p in root.iterdir() if p.is_dir() and p != keep]
    except OSError:  # pragma: no cover - a vanished folder
        return
    for p in siblings:
        stamp = p / _STAMP
        try:
            used = stamp.stat().st_mtime if stamp.exists() else p.stat().st_mtime
        except OSError:  # pragma: no cover - removed meanwhile
            continue
        if used < limit:
            shutil.rmtree(p, ignore_errors=True)


def cache_dir() -> Path:
    """The keyed cache folder of this package (created; see the module notes).

    Returns
    -------
    pathlib.Path
        ``<root>/<source_key()>``; ``<root>`` is ``$NUMBA_CACHE_DIR/crane_lti`` when the
        user set ``NUMBA_CACHE_DIR``, else the user cache folder; a folder in the
        temporary directory if neither is writable.
    """
    if "dir" in _STATE:
        return _STATE["dir"]
    user = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(user) / "crane_lti" if user else _user_cache_root()
    if not _writable(root):
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        root = Path(tempfile.gettempdir()) / f"crane_lti-cache-{uid}"
        root.mkdir(parents=True, exist_ok=True)
    path = root / source_key()
    path.mkdir(parents=True, exist_ok=True)
    try:
        (path / _STAMP).touch()
    except OSError:  # pragma: no cover - read-only after all
        pass
    prune(root, path)
    _STATE["dir"] = path
    return path


def loops_dir() -> Path:
    """Folder of the generated integrator loops (under :func:`cache_dir`).

    Returns
    -------
    pathlib.Path
    """
    path = cache_dir() / "loops"
    path.mkdir(parents=True, exist_ok=True)
    return path


def has_cached_code(dispatcher) -> bool | None:
    """Whether numba's disk cache holds machine code of a function for this machine.

    Reads the function's cache index (a small file; nothing is compiled or loaded): True
    if it lists an overload compiled for this machine's target (numba's ``magic_tuple``:
    architecture, CPU name and features), False if the index is missing, stale (the
    source changed) or of other machines only.

    Parameters
    ----------
    dispatcher : numba dispatcher
        A function compiled with ``cache=True``.

    Returns
    -------
    bool or None
        None when it cannot tell: not a caching dispatcher (``cache=False``, the JIT
        disabled) or numba internals that moved.
    """
    try:
        index = dispatcher._cache._cache_file._load_index()
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except Exception:  # noqa: BLE001 - numba internals: unknown, not an error
        return None
    return any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic for key in index)


def note_compiling(dispatcher, what: str = "the simulator",
                   duration: str = "20 s to a few minutes") -> bool:
    """Print one line to stderr before ``dispatcher`` compiles, once per process.

    Nothing is printed if :func:`has_cached_code` finds its machine code (or cannot
    tell), if a note was printed already in this process, or if ``CRANE_LTI_QUIET`` is
    set (to anything but ``""`` or ``"0"``).

    Parameters
    ----------
    dispatcher : numba dispatcher
        The function about to be called for the first time in this process.
    what : str, optional
        What compiles, for the message.
    duration : str, optional
        How long it takes, for the message.

    Returns
    -------
    bool
        Whether the note was printed.
    """
    if _NOTED or os.environ.get(QUIET_ENV, "") not in ("", "0"):
        return False
    if has_cached_code(dispatcher) is not False:
        return False
    _NOTED.add(what)
    print(f"crane_lti: compiling {what} once for this machine ({duration}; cached in "
          f"{cache_dir()}; {QUIET_ENV}=1 silences this) ...", file=sys.stderr, flush=True)
    return True


def configure() -> Path | None:
    """Point numba's cache at :func:`cache_dir` unless the user set ``NUMBA_CACHE_DIR``.

    Idempotent; run when this module is imported, which ``import crane_lti`` does first,
before any compiled function of the package is defined.

    Returns
    -------
    pathlib.Path or None
        The folder numba caches into now, or None if ``NUMBA_CACHE_DIR`` rules.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    path = cache_dir() / "numba"
    path.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(path)
    return path


configure()
