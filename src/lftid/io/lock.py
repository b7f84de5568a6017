"""One writer per result folder: an OS lock on ``.lftid.lock``, with who holds it.

Two sweeps (or demos) started into one folder would both run every
estimation and overwrite each other's files. :func:`hold` takes an
exclusive ``fcntl.flock`` on the folder's lock file for as long as the work
runs; a second process is refused with a :class:`LockError` that names the
holder (pid, host, command, start time) recorded in the file, and the file.

The lock is the kernel's, not the file's existence: it goes with the
holder's process, so a crash or ``kill -9`` never leaves a live-looking
lock. A file left behind by such a holder (a clean release removes it) is
stale; the next :func:`hold` takes it over and says so
(:attr:`FolderLock.taken_over`).

Within one process the lock is re-entrant: the command line takes it on the
folder before it clears or claims it, and the sweep it then runs into the
same folder takes it again without waiting on itself.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import fcntl
import json
import os
import shlex
import socket
import sys
import threading
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["LOCK_FILE", "FolderLock", "Holder", "LockError", "hold"]

#: The lock file of a result folder.
LOCK_FILE = ".lftid.lock"
#: Tries at a lock whose file a releasing holder removed under us.
_TRIES = 20
_COMMAND_CHARS = 300

_held: dict[Path, list] = {}  # folder -> [FolderLock, depth], the locks this process holds
_guard = threading.Lock()


class LockError(ValueError):
    """A folder whose lock another live process holds."""


@dataclass(frozen=True)
class Holder:
    """Who holds (or held) a folder's lock.

    Attributes
    ----------
    pid : int
    host : str
    command : str
        The holder's command line.
    started : str
        When it took the lock (ISO 8601, UTC).
    """

    pid: int
    host: str
    command: str
    started: str

    @classmethod
    def this_process(cls) -> Holder:
        command = shlex.join(sys.argv) if sys.argv and sys.argv[0] else sys.executable
        if len(command) > _COMMAND_CHARS:
            command = command[:_COMMAND_CHARS - 3] + "..."
        return cls(os.getpid(), socket.gethostname(), command,
                   _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))

    def describe(self) -> str:
        """``pid 4242 on host-1 (`lftid sweep a.toml`, since 2026-...)``."""
        return f"pid {self.pid} on {self.host} (`{self.command}`, since {self.started})"

    def alive(self) -> bool | None:
        """Whether the process runs; None where it cannot be told (another host)."""
        if self.host != socket.gethostname():
            return None
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True  # someone else's process of that pid
        return True


@dataclass
class FolderLock:
    """A held lock on a folder.

    Attributes
    ----------
    path : Path
        The lock file.
    holder : Holder
        This process, as the file records it.
    taken_over : Holder or None
        The holder of a stale lock found in the file (a crashed run).
    """

    path: Path
    holder: Holder
    taken_over: Holder | None
    _fd: int

    @property
    def note(self) -> str | None:
        """One line on the stale lock taken over, or None."""
        if self.taken_over is None:
            return None
        gone = {False: "which is no longer running", None: "on another host; its lock "
                "was free"}.get(self.taken_over.alive(), "which no longer held it")
        return (f"took over the stale lock {self.path} of {self.taken_over.describe()}, "
                f"{gone}")

    def _release(self) -> None:
        # Removed while still held, so that no later holder's file is removed;
        # one that opened this file meanwhile finds it gone and tries again.
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self._fd)


def _read_holder(fd: int) -> Holder | None:
    try:
        doc = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
        return Holder(int(doc["pid"]), str(doc["host"]), str(doc["command"]),
                      str(doc["started"]))
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (own.st_dev, own.st_ino) == (st.st_dev, st.st_ino)


def _refusal(folder: Path, path: Path, holder: Holder | None) -> LockError:
    who = holder.describe() if holder is not None else "a process that is starting"
    return LockError(f"{folder} is in use: its lock {path} is held by {who}; wait for that "
                     "run to finish (or stop it), or choose another --out.")


def _acquire(folder: Path) -> FolderLock:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILE
    for _ in range(_TRIES):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _read_holder(fd)
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _refusal(folder, path, holder) from None
            raise
        if not _same_file(fd, path):
            os.close(fd)  # released and removed between our open and our lock
            continue
        stale = _read_holder(fd)
        me = Holder.this_process()
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(asdict(me)) + "\n").encode("utf-8"), 0)
        return FolderLock(path, me, stale, fd)
    raise LockError(f"{folder}: could not take its lock {path} ({_TRIES} tries; other runs "
                    "keep taking and releasing it).")


@contextlib.contextmanager
def hold(folder: str | os.PathLike) -> Iterator[FolderLock]:
    """Hold ``folder``'s lock for the block (made, with the folder, where absent).

    Parameters
    ----------
    folder : path-like
        The result folder.

    Yields
    ------
    FolderLock
        Its ``note`` says whether a stale lock was taken over (None when this
        process already held the lock: the outer holder said it).

    Raises
    ------
    LockError
        When another live process holds it: naming that process and the file.
    """
    key = Path(folder).resolve()
    with _guard:
        entry = _held.get(key)
        if entry is not None:
            entry[1] += 1
            inner = True
        else:
            entry = _held[key] = [_acquire(Path(folder)), 1]
            inner = False
    lock = entry[0]
    try:
        yield FolderLock(lock.path, lock.holder, None, lock._fd) if inner else lock
    finally:
        with _guard:
            entry[1] -= 1
            if entry[1] == 0:
                del _held[key]
                lock._release()
