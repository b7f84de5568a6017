"""Progress on stderr: a bar on a terminal, lines in a log, nothing when quiet."""

from __future__ import annotations

import io

import pytest

from lftid.progress import Progress, format_duration, progress_mode


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_mode_is_a_bar_on_a_terminal_lines_elsewhere_and_off_when_quiet():
    assert progress_mode(None, stream=_Terminal()) == "bar"
    assert progress_mode(None, stream=io.StringIO()) == "lines"
    assert progress_mode(None, quiet=True, stream=_Terminal()) == "off"
    assert progress_mode(True, quiet=True, stream=io.StringIO()) == "lines"
    assert progress_mode(False, stream=_Terminal()) == "off"


def test_lines_say_runs_done_rate_and_time_left_then_the_total_time():
    out = io.StringIO()
    with Progress(4, "sweeps", "lines", interval=0.0, stream=out) as p:
        for _ in range(4):
            p.update(1, "converged")
    lines = out.getvalue().splitlines()
    assert lines[0].strip() == "sweeps: 0/4 runs (0 %)"
    assert "2/4 runs (50 %)" in lines[2] and "runs/s" in lines[2] and "left" in lines[2]
    assert "4/4 runs (100 %)" in lines[-1] and "done in" in lines[-1]
    assert len(lines) == 5  # the first line, one per run, nothing more on close


def test_lines_are_spaced_by_the_interval_and_an_interrupted_stage_says_where_it_stopped():
    out = io.StringIO()
    p = Progress(1000, "sweeps", "lines", interval=3600.0, stream=out)
    for _ in range(10):
        p.update()
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "10/1000" in lines[1]


def test_runs_read_back_count_as_done_but_not_in_the_rate():
    out = io.StringIO()
    p = Progress(10, "sweeps", "lines", initial=6, interval=0.0, stream=out)
    assert "6/10" in out.getvalue() and "runs/s" not in out.getvalue()
    p.update()
    assert p.rate > 0 and p.remaining is not None and p.remaining > 0
    p.close()


def test_bar_on_a_terminal_and_nothing_when_off():
    term = _Terminal()
    with Progress(3, "sweeps", "bar", stream=term) as p:
        p.update(3, "converged")
    assert "sweeps:" in term.getvalue() and "/3 [" in term.getvalue()
    off = io.StringIO()
    with Progress(3, "sweeps", "off", stream=off) as p:
        p.update(3)
    assert off.getvalue() == ""
    with pytest.raises(ValueError, match="`mode`"):
        Progress(3, "sweeps", "verbose")


def test_durations_read_as_seconds_minutes_hours():
    assert format_duration(42.4) == "42 s"
    assert format_duration(185) == "3 min 05 s"
    assert format_duration(3720) == "1 h 02 min"
