"""The folder lock: one live writer per result folder, the holder named, stale locks taken over."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from lftid.io.folders import claim
from lftid.io.lock import LOCK_FILE, LockError, hold


@pytest.fixture
def holder(tmp_path, held_elsewhere):
    """A second process holding ``tmp_path / "out"``'s lock: (Popen, folder)."""
    folder = tmp_path / "out"
    return held_elsewhere(folder), folder


def test_a_folder_held_by_a_live_process_is_refused_naming_the_holder_and_the_file(holder):
    proc, folder = holder
    with pytest.raises(LockError) as info:
        with hold(folder):
            pass
    msg = str(info.value)
    assert msg.startswith(f"{folder} is in use: its lock {folder / LOCK_FILE} is held by "
                          f"pid {proc.pid} on {socket.gethostname()} (`")
    assert "--tag" in msg and ", since 20" in msg  # the holder's command line and start
    assert "choose another --out" in msg and "\n" not in msg


def test_the_lock_of_a_killed_holder_is_free_and_taken_over_saying_so(holder):
    proc, folder = holder
    proc.kill()
    proc.wait()
    with hold(folder) as lock:
        assert lock.taken_over is not None and lock.taken_over.pid == proc.pid
        assert lock.note.startswith(f"took over the stale lock {folder / LOCK_FILE} of pid "
                                    f"{proc.pid} on {socket.gethostname()}")
        assert lock.note.endswith("which is no longer running")
        assert json.loads((folder / LOCK_FILE).read_text())["pid"] == os.getpid()


def test_a_stale_lock_file_of_a_dead_pid_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / LOCK_FILE).write_text(json.dumps(
        {"pid": dead.pid, "host": socket.gethostname(), "command": "lftid sweep old.toml",
         "started": "2026-01-01T00:00:00+00:00"}))
    with hold(tmp_path) as lock:
        assert "`lftid sweep old.toml`, since 2026-01-01T00:00:00+00:00" in lock.note
        assert "no longer running" in lock.note


def test_a_clean_release_removes_the_lock_file_and_leaves_no_stale_note(tmp_path):
    with hold(tmp_path) as lock:
        assert lock.taken_over is None and lock.note is None
        assert (tmp_path / LOCK_FILE).is_file()
    assert not (tmp_path / LOCK_FILE).exists()
    with hold(tmp_path) as again:
        assert again.note is None


def test_the_lock_is_reentrant_within_one_process(tmp_path):
    with hold(tmp_path) as outer, hold(tmp_path / ".") as inner:
        assert inner.path == outer.path and inner.note is None
    assert not (tmp_path / LOCK_FILE).exists()


def test_the_lock_file_does_not_make_a_folder_foreign(tmp_path):
    with hold(tmp_path):
        assert claim(tmp_path, "sweep") == []
