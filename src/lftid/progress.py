"""Progress of long work on stderr: a bar on a terminal, a line now and then in a log.

A study or a sweep runs for minutes; a user watching a terminal wants a bar
with the runs done, the rate and the time left, and one reading a CI log or
``make demo > log`` wants a line every so often that says the same, not a
bar redrawn thousands of times with carriage returns. :class:`Progress`
does either (or nothing), through tqdm for the bar.

``mode`` comes from :func:`progress_mode`: ``"bar"`` where the stream is a
terminal, ``"lines"`` elsewhere, ``"off"`` when asked for quiet.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Literal, TextIO

from tqdm import tqdm

__all__ = ["Progress", "ProgressMode", "format_duration", "progress_mode"]

ProgressMode = Literal["bar", "lines", "off"]


def progress_mode(progress: bool | None, quiet: bool = False,
                  stream: TextIO | None = None) -> ProgressMode:
    """How to show progress on ``stream`` (default stderr).

    Parameters
    ----------
    progress : bool or None
        ``False``: nothing; ``True``: shown even when ``quiet``; ``None``:
        shown unless ``quiet``.
    quiet : bool
        The command prints nothing on stdout.
    stream : text stream, optional
        Where progress goes; a terminal gets a bar, anything else lines.
    """
    if progress is False or (quiet and progress is None):
        return "off"
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return "bar" if callable(isatty) and isatty() else "lines"


def format_duration(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"``, ``"1 h 02 min"``."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Runs done out of a total, with rate and time left, for one stage.

    Parameters
    ----------
    total : int
        Units of work of the stage (e.g. estimations).
    desc : str
        The stage, as the first words of each bar or line.
    mode : {"bar", "lines", "off"}
        See :func:`progress_mode`.
    unit : str
        What is counted (``"run"``).
    initial : int
        Units already done (read back when resuming); they do not count in
        the rate.
    interval : float
        Seconds between two lines in ``"lines"`` mode (the first line is
        written at once, the last when the stage ends).
    stream : text stream, optional
        Default stderr.

    Examples
    --------
    >>> with Progress(3, "sweeps", mode="off") as p:
    ...     for _ in range(3):
    ...         p.update()
    >>> p.done
    3
    """

    def __init__(self, total: int, desc: str, mode: ProgressMode, *, unit: str = "run",
                 initial: int = 0, interval: float = 15.0, stream: TextIO | None = None):
        if mode not in ("bar", "lines", "off"):
            raise ValueError(f"`mode` must be 'bar', 'lines' or 'off', got {mode!r}.")
        self.total, self.desc, self.mode, self.unit = int(total), desc, mode, unit
        self.done = self.initial = int(initial)
        self.interval = float(interval)
        self.stream = sys.stderr if stream is None else stream
        self._t0 = time.monotonic()
        self._last = -float("inf")
        self._bar: tqdm | None = None
        if mode == "bar":
            self._bar = tqdm(total=self.total, initial=self.initial, desc=desc, unit=unit,
                             file=self.stream, leave=False, dynamic_ncols=True)
        elif mode == "lines":
            self._line(force=True)

    @property
    def rate(self) -> float:
        """Units per second since the start (those read back not counted)."""
        dt = time.monotonic() - self._t0
        return (self.done - self.initial) / dt if dt > 0 else 0.0

    @property
    def remaining(self) -> float | None:
        """Estimated seconds left, None before the first unit is done."""
        r = self.rate
        return (self.total - self.done) / r if r > 0 else None

    def text(self) -> str:
        """``"sweeps: 120/2535 runs (5 %), 3.1 runs/s, about 13 min 00 s left"``."""
        pct = 100.0 * self.done / self.total if self.total else 100.0
        parts = [f"{self.desc}: {self.done}/{self.total} {self.unit}s ({pct:.0f} %)"]
        if self.done > self.initial:
            parts.append(f"{self.rate:.2g} {self.unit}s/s")
            left = self.remaining
            if left is not None and self.done < self.total:
                parts.append(f"about {format_duration(left)} left")
        elapsed = time.monotonic() - self._t0
        if self.done >= self.total:
            parts.append(f"done in {format_duration(elapsed)}")
        return ", ".join(parts)

    def update(self, n: int = 1, status: str | None = None) -> None:
        """``n`` more units done; ``status`` (e.g. of the last run) shown on the bar."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
            if status:
                self._bar.set_postfix_str(f"last: {status}", refresh=False)
        elif self.mode == "lines":
            self._line(force=self.done >= self.total)

    def _line(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last >= self.interval:
            self._last = now
            print(f"  {self.text()}", file=self.stream, flush=True)

    def close(self) -> None:
        """End the stage: the bar is removed, a last line written if anything is new."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "lines" and self.done < self.total:
            self._line(force=True)
        self.mode = "off"

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
