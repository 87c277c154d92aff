"""Output files that are never half-written, and output folders one run owns at a time.

Every file the package writes goes through :func:`atomic_write` (or its text and JSON
forms): the bytes go to a temporary file in the target's folder, are flushed to disk,
and the temporary file is renamed over the target (``os.replace``, atomic on POSIX and
Windows). A write that fails halfway (a full disk, a file-size limit, a kill) leaves the
previous file as it was, and no temporary file behind. A writer that only takes a file
name (ffmpeg) writes to the temporary path of :func:`atomic_path` instead.

:class:`OutputLock` claims an output folder for one run: a lock file ``.crane_lti.lock``
holding the owner's pid and host; a second run into the same folder is refused with one
line naming the owner, and a lock whose owner process no longer exists (on this host) is
stale and taken over.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from crane_lti.errors import OutputLockedError

__all__ = [
    "LOCK_NAME",
    "OutputLock",
    "atomic_path",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_text",
]

#: Name of the lock file in an output folder.
LOCK_NAME = ".crane_lti.lock"


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], Any], *,
                 mode: int = 0o644) -> Path:
    """Write a file through ``write(fh)`` into a temporary file, then rename it.

    Parameters
    ----------
    path : str or Path
        The target file (its folder must exist).
    write : callable
        ``write(fh)`` writes the contents to the binary file object ``fh``.
    mode : int, optional
        Permission bits of the new file (default ``0o644``; ``mkstemp`` alone gives 0600).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path, *, mode: int = 0o644) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that only takes a file name.

    For writers that open the file themselves (ffmpeg, for instance): the body writes to
    the path yielded (in the target's folder, with the target's suffix, so that a
    writer choosing the format by suffix still does); on success it is renamed over
    ``path``; if the body raises, it is deleted and ``path`` is left as it was.

    Parameters
    ----------
    path : str or Path
        The target file (its folder must exist).
    mode : int, optional
        Permission bits of the new file (default ``0o644``).

    Yields
    ------
    Path
        The temporary path to write to (it exists, empty).
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                                dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    data = text.encode(encoding)
    return atomic_write(path, lambda fh: fh.write(data))


def atomic_write_json(path: str | Path, obj: Any, *, indent: int = 1,
                      allow_nan: bool = False) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically; the encoding is done first.

    ``allow_nan=False`` (default) refuses NaN and infinities (``ValueError``): strict JSON
    has no such numbers, so a result that holds them must say so explicitly.
    """
    text = json.dumps(obj, indent=indent, allow_nan=allow_nan)
    return atomic_write_text(path, text)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's live process
        return True
    return True


class OutputLock:
    """Claim an output folder for one run (a context manager).

    Parameters
    ----------
    folder : str or Path
        The output folder (created if needed).
    what : str, optional
        What runs, for the messages (default ``"crane-lti"``).

    Raises
    ------
    OutputLockedError
        If another live process on this host holds the folder (or one on another host:
        its liveness cannot be checked, so its lock is honoured; delete the lock file to
        override).
    """

    def __init__(self, folder: str | Path, what: str = "crane-lti") -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.what = what
        self._held = False

    def _owner(self) -> dict | None:
        try:
            owner = json.loads(self.path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return {"pid": None, "host": None}  # unreadable: treated as stale below
        return owner if isinstance(owner, dict) else {"pid": None, "host": None}

    def _stale(self, owner: dict) -> bool:
        pid, host = owner.get("pid"), owner.get("host")
        if not isinstance(pid, int) or not isinstance(host, str):
            return True
        return host == socket.gethostname() and not _alive(pid)

    def acquire(self) -> OutputLock:
        """Take the lock (a stale one is replaced); see the class for the errors."""
        self.folder.mkdir(parents=True, exist_ok=True)
        me = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "what": self.what})
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                if owner is None:
                    continue  # released meanwhile: try again
                if not self._stale(owner):
                    raise OutputLockedError(
                        f"{self.folder} is in use by {owner.get('what', 'a run')} (pid "
                        f"{owner['pid']} on {owner['host']}); wait for it, choose another "
                        f"--out, or delete {self.path} if that run is gone") from None
                self.path.unlink(missing_ok=True)  # stale: its owner is gone
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(me)
            self._held = True
            return self
        raise OutputLockedError(f"could not lock {self.folder}: {self.path} keeps changing")

    def release(self) -> None:
        """Give the lock back (only if this object holds it)."""
        if self._held:
            self.path.unlink(missing_ok=True)
            self._held = False

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
