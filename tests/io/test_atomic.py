"""Atomic writes: the file appears whole, with the permissions the user's umask gives."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from lftid.io import atomic
from lftid.io.atomic import DiskFullError, atomic_write_bytes, atomic_write_text


@pytest.fixture
def umask():
    """Set the process umask for one test, and give the old one back after it."""
    old = os.umask(0o022)
    try:
        yield os.umask
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)],
                         ids=["umask 022", "umask 077", "umask 002"])
def test_an_atomic_write_follows_the_umask(tmp_path, umask, mask, mode):
    umask(mask)
    text = atomic_write_text(tmp_path / "result.json", "{}")
    data = atomic_write_bytes(tmp_path / "arrays.npz", b"\x00")
    assert stat.S_IMODE(text.stat().st_mode) == mode
    assert stat.S_IMODE(data.stat().st_mode) == mode


def test_an_atomic_write_replaces_the_file_and_leaves_no_temporary_file(tmp_path, umask):
    target = tmp_path / "report.html"
    atomic_write_text(target, "old")
    atomic_write_text(target, "new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


class _FullFile:
    """A file whose every write meets a full disk."""

    def __init__(self, fh):
        self.fh = fh

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()

    def write(self, data):
        raise OSError(errno.ENOSPC, "No space left on device")


@pytest.fixture(params=["write ENOSPC", "fsync EDQUOT"])
def full_disk(request, monkeypatch):
    """Writes that fail as on a full disk (at the write) or a spent quota (at the fsync)."""
    if request.param == "write ENOSPC":
        real = os.fdopen
        monkeypatch.setattr(atomic.os, "fdopen", lambda fd, mode: _FullFile(real(fd, mode)))
        return errno.ENOSPC, "no space left on the device"

    def fsync(fd):
        raise OSError(errno.EDQUOT, "Disk quota exceeded")

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    return errno.EDQUOT, "the disk quota is exhausted"


def test_a_full_disk_names_the_file_and_the_free_space_and_leaves_no_temporary(tmp_path,
                                                                               full_disk):
    code, words = full_disk
    target = tmp_path / "out" / "result.json"
    with pytest.raises(DiskFullError) as info:
        atomic_write_text(target, "{}")
    msg = str(info.value)
    assert msg.startswith(f"cannot write {target}: {words} (")
    assert f"free in {target.parent}); free some space, or write the results elsewhere" in msg
    assert info.value.errno == code and info.value.filename == str(target)
    assert isinstance(info.value, OSError)
    assert sorted(p.name for p in target.parent.iterdir()) == []  # temporary removed


def test_other_write_errors_pass_unchanged(tmp_path, monkeypatch):
    def fsync(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    with pytest.raises(OSError) as info:
        atomic_write_bytes(tmp_path / "a.bin", b"x")
    assert not isinstance(info.value, DiskFullError) and info.value.errno == errno.EIO
    assert list(tmp_path.iterdir()) == []
