"""Limits at the command line: memory, a folder in use, a full disk, absurd samples.

Each is bad input (exit code 2) reported as one line ``lftid: error: ...``
naming what is at fault, before or instead of a traceback.
"""

from __future__ import annotations

import errno
import json
import os
import socket

import pytest
from click.testing import CliRunner

from lftid.cli import cli
from lftid.io import atomic
from lftid.io.lock import LOCK_FILE

GRID = """
[sweep]
workers = 0
[sweep.grid]
"estimate.guess.be" = [0.8, 3.0]
"""


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def one_line_error(res) -> str:
    assert res.exit_code == 2, res.output
    assert res.stderr.startswith("lftid: error: ") and res.stderr.count("\n") == 1
    assert "Traceback" not in res.stderr
    return res.stderr


# -- memory -----------------------------------------------------------------------------------


def test_estimate_with_refine_one_million_is_refused_before_it_runs(tmp_path, cubic_toml):
    cfg = tmp_path / "big.toml"
    cfg.write_text(cubic_toml() + "refine = 1000000\n")
    err = one_line_error(run("estimate", cfg, "--out", tmp_path / "o", "--memory-limit",
                             "4GiB"))
    assert err.startswith("lftid: error: estimate: refine = 1000000 on 81 samples makes "
                          "80,000,000 integration steps")
    assert "above the limit of 4.0 GiB (the memory_limit given); lower refine" in err
    assert not (tmp_path / "o" / "result.json").exists()


def test_the_limit_comes_from_estimate_memory_limit_and_the_option_overrides_it(tmp_path,
                                                                                 cubic_toml):
    cfg = tmp_path / "big.toml"
    cfg.write_text(cubic_toml() + "refine = 1000\nmemory_limit = \"1 MiB\"\n")
    err = one_line_error(run("estimate", cfg, "--out", tmp_path / "o"))
    assert "above the limit of 1.0 MiB (the memory_limit given)" in err
    res = run("estimate", cfg, "--out", tmp_path / "o", "--memory-limit", "none", "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["converged"]


def test_a_memory_limit_that_is_not_a_size_is_a_usage_error(tmp_path, cubic_toml):
    cfg = tmp_path / "a.toml"
    cfg.write_text(cubic_toml())
    res = run("estimate", cfg, "--out", tmp_path / "o", "--memory-limit", "lots")
    assert res.exit_code == 2 and "Invalid value for '--memory-limit'" in res.stderr
    cfg.write_text(cubic_toml() + "memory_limit = \"lots\"\n")
    err = one_line_error(run("estimate", cfg, "--out", tmp_path / "o"))
    assert "estimate.memory_limit: must be a number of bytes, a size such as '8 GiB'" in err


# -- a folder in use ----------------------------------------------------------------------------


def _sweep_config(tmp_path, cubic_toml):
    """A small sweep's configuration file and the folder it is run into."""
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10) + GRID)
    return cfg, tmp_path / "s"


def test_a_sweep_into_a_folder_another_sweep_holds_is_refused_naming_it(tmp_path, cubic_toml,
                                                                        held_elsewhere):
    cfg, out = _sweep_config(tmp_path, cubic_toml)
    proc = held_elsewhere(out)
    for args in (["sweep", cfg], ["sweep", cfg, "--force"], ["demo", "--cubic"]):
        err = one_line_error(run(*args, "--out", out))
        assert f"{out} is in use: its lock {out / LOCK_FILE} is held by pid {proc.pid} on " \
               f"{socket.gethostname()}" in err
        assert "--tag" in err and "choose another --out" in err
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE]  # nothing cleared, nothing run


def test_a_sweep_takes_over_the_stale_lock_of_a_killed_sweep_saying_so(tmp_path, cubic_toml,
                                                                        held_elsewhere):
    cfg, out = _sweep_config(tmp_path, cubic_toml)
    proc = held_elsewhere(out)
    proc.kill()
    proc.wait()
    res = run("sweep", cfg, "--out", out, "--json")
    assert res.exit_code == 0, res.stderr
    assert f"lftid: took over the stale lock {out / LOCK_FILE} of pid {proc.pid}" in res.stderr
    assert json.loads(res.stdout)["n_ran"] == 2
    assert not (out / LOCK_FILE).exists()  # released at the end


# -- a full disk --------------------------------------------------------------------------------


def test_a_full_disk_is_one_line_naming_the_file_and_the_free_space(tmp_path, cubic_toml,
                                                                    monkeypatch):
    cfg = tmp_path / "a.toml"
    cfg.write_text(cubic_toml(n_samples=41, max_steps=10))
    real = os.fsync

    def fsync(fd):
        # the folder's marker is written; the results meet a full disk
        if any((tmp_path / "o").glob(".result.json.*.tmp")):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(atomic.os, "fsync", fsync)
    err = one_line_error(run("estimate", cfg, "--out", tmp_path / "o"))
    assert err.startswith(f"lftid: error: cannot write {tmp_path / 'o' / 'result.json'}: no "
                          "space left on the device (")
    assert f"free in {tmp_path / 'o'}); free some space" in err
    assert not list((tmp_path / "o").glob(".*.tmp"))


# -- absurd samples -----------------------------------------------------------------------------


def _estimate_csv(tmp_path, monkeypatch, rows: list[str]) -> str:
    """`lftid estimate` of the cubic damper on d.csv (rows `t,F,pos,vel`): its error line."""
    (tmp_path / "d.csv").write_text("t,F,pos,vel\n" + "\n".join(rows) + "\n")
    (tmp_path / "rec.toml").write_text(
        "[model]\nbenchmark = 'cubic_damper'\n[[record]]\nfile = 'd.csv'\n"
        "[estimate]\nguess = {k = 3.0, be = 0.8}\n")
    monkeypatch.chdir(tmp_path)
    return one_line_error(run("estimate", "rec.toml", "--out", tmp_path / "o"))


@pytest.mark.parametrize("value, what", [("1e308", "absurdly large sample (1e+308)"),
                                         ("-1e200", "absurdly large sample (-1e+200)")])
def test_a_huge_value_in_a_csv_record_names_the_file_channel_line_and_time(tmp_path, value,
                                                                           what, monkeypatch):
    rows = [f"{0.1 * i:.1f},0,{0.5 if i == 0 else 0.4},0" for i in range(6)]
    rows[3] = f"0.3,0,{value},0"
    err = _estimate_csv(tmp_path, monkeypatch, rows)
    assert f"d.csv: output 'pos' (channel 'pos') has an {what} at row 3 (line 5), t = 0.3 s" \
        in err
    assert "diverged" not in err


def test_a_csv_record_with_a_gap_is_refused_naming_its_lines_never_integrated(tmp_path,
                                                                              monkeypatch):
    times = [0.1 * i for i in range(6)] + [30.5 + 0.1 * i for i in range(6)]
    err = _estimate_csv(tmp_path, monkeypatch, [f"{t:.1f},0,0.5,0" for t in times])
    assert ("d.csv: the time channel 't' jumps by 30 s from t = 0.5 s at row 5 (line 7) to "
            "t = 30.5 s at row 6 (line 8)") in err
    assert "never integrated across" in err
