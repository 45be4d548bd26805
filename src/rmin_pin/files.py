"""Output files that lose nothing: atomic writes, output folders checked before any
work starts, and a lock so that two runs never write into one folder.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rmin_pin.errors import RMinError

__all__ = ["OutputError", "atomic_write_text", "atomic_write_bytes", "output_directory",
           "directory_lock", "LOCK_NAME"]

LOCK_NAME = ".rmin-pin.lock"


class OutputError(RMinError, ValueError):
    """An output path that cannot be used (a file where a folder is needed, a folder in
    use by another run)."""


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a unique temporary file and a rename.

    A reader sees the old file or the new one, never half of it; a killed writer
    leaves the old file (and no temporary file once it is cleaned up).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """:func:`atomic_write_bytes` for text (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def output_directory(path: str | Path, option: str = "--out") -> Path:
    """Create the output folder ``path`` (with parents), or OutputError naming ``option``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{option} {path}: cannot create the folder ({exc.strerror})") from exc
    return path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def directory_lock(path: str | Path) -> Iterator[Path]:
    """Hold ``path/.rmin-pin.lock`` while a run writes into the folder ``path``.

    Raises
    ------
    OutputError
        If another live process holds the lock (the message gives its pid). A lock left
        by a dead process is taken over.
    """
    lock = Path(path) / LOCK_NAME
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and _alive(pid) and pid != os.getpid():
                raise OutputError(
                    f"{path} is in use by another run (pid {pid}); wait for it or remove {lock}"
                ) from None
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        break
    else:  # pragma: no cover - a race lost twice
        raise OutputError(f"{path}: cannot take the lock {lock}")
    try:
        yield lock
    finally:
        lock.unlink(missing_ok=True)
