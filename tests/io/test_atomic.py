"""Atomic writes: the file appears whole, with the permissions the user's umask gives."""

from __future__ import annotations

import os
import stat

import pytest

from lftid.io.atomic import atomic_write_bytes, atomic_write_text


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
