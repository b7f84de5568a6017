"""Atomic file writes: write to a temporary file beside the target, then rename.

A crash never leaves a half-written result: the target holds either the old
content or the new one. The file gets the permissions the user's umask
gives a new file (``0o666 & ~umask``, 0644 under the usual umask 022), as
``open()`` would: results are shared, not private.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text"]

#: Tries at a free temporary name before giving up (a clash is already unlikely).
_TRIES = 100


def _temporary(path: Path) -> tuple[int, Path]:
    """A new temporary file beside ``path``, open for writing; its descriptor and path.

    ``tempfile.mkstemp`` would create it with mode 0600 whatever the umask;
    ``os.open`` with 0o666 lets the kernel apply the umask, as for any new file.
    """
    for _ in range(_TRIES):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary file name for {path.name}.")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _temporary(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))
