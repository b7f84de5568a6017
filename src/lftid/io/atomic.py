"""Atomic file writes: write to a temporary file beside the target, then rename.

A crash never leaves a half-written result: the target holds either the old
content or the new one. The file gets the permissions the user's umask
gives a new file (``0o666 & ~umask``, 0644 under the usual umask 022), as
``open()`` would: results are shared, not private.

A full disk (``ENOSPC``) or an exhausted quota (``EDQUOT``) is a
:class:`DiskFullError` that names the file being written and the space left
there, the temporary file removed: not a traceback.
"""

from __future__ import annotations

import errno
import os
import secrets
import shutil
from pathlib import Path

__all__ = ["DiskFullError", "atomic_write_bytes", "atomic_write_text"]

#: Tries at a free temporary name before giving up (a clash is already unlikely).
_TRIES = 100
#: The errors of a file system without room for the write.
_NO_ROOM = {errno.ENOSPC: "no space left on the device",
            errno.EDQUOT: "the disk quota is exhausted"}


class DiskFullError(OSError):
    """A result that could not be written for want of room; the message names the file.

    An :class:`OSError` with the ``errno`` of the failure (``ENOSPC`` or
    ``EDQUOT``) and ``filename`` the file being written.
    """

    def __init__(self, code: int, path: Path):
        self.message = (f"cannot write {path}: {_NO_ROOM[code]} ({_free(path.parent)} free "
                        f"in {path.parent}); free some space, or write the results elsewhere "
                        "(--out).")
        super().__init__(code, self.message, str(path))

    def __str__(self) -> str:
        return self.message


def _free(folder: Path) -> str:
    """The free space of ``folder``'s file system, for a message."""
    try:
        size = float(shutil.disk_usage(folder).free)
    except OSError:
        return "unknown space"
    for unit, scale in (("GiB", 1024 ** 3), ("MiB", 1024 ** 2), ("KiB", 1024)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size:.0f} bytes"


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
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = _temporary(path)
    except OSError as exc:
        if exc.errno in _NO_ROOM:
            raise DiskFullError(exc.errno, path) from exc
        raise
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno in _NO_ROOM:
            raise DiskFullError(exc.errno, path) from exc
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))
