"""Outcomes counted by grid value: a sweep's summary that fits a terminal.

A convergence map (:mod:`.maps`) shows every run of a two-key grid; a grid
of three keys or more, or of many values, has no such table that fits a
terminal (as one row of runs it was hundreds of columns wide). The tally
counts, for each grid key and each of its values, the runs, those that
converged, those that converged to another solution than the best one
(``*``) and those that did not converge, by status letter; then the same
for all runs.
"""

from __future__ import annotations

import re
import textwrap
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from ...status import Status
from .maps import _best_solution, _fmt, _is_other, label_axes

__all__ = ["tally_text", "wrapped"]

#: Widest value shown; a longer one is cut (the result files keep it whole).
_VALUE_WIDTH = 30


def wrapped(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width`` columns (a legend, a note).

    Lines break after a comma or a semicolon where they can, so that a
    legend's entries ("M max steps") stay whole.
    """
    lines: list[str] = []
    for part in re.split(r"(?<=[,;]) ", text):
        if lines and len(lines[-1]) + 1 + len(part) <= width:
            lines[-1] += " " + part
        else:
            lines += textwrap.wrap(part, width, break_on_hyphens=False) or [""]
    return lines or [""]


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[:width - 3] + "..."


def _counts(runs: Sequence[Mapping[str, Any]], ref: Mapping[str, float] | None,
            rtol: float) -> tuple[int, int, int, str]:
    """Runs, converged, converged elsewhere, and the others by letter (``"D 2, M 1"``)."""
    conv = [r for r in runs if r["converged"]]
    other = sum(_is_other(r, ref, rtol) for r in conv)
    letters = Counter(Status.letter_of(str(r["status"])) for r in runs if not r["converged"])
    rest = ", ".join(f"{k} {n}" for k, n in sorted(letters.items()))
    return len(runs), len(conv), other, rest


def tally_text(runs: Sequence[Mapping[str, Any]], width: int = 100,
               rtol: float = 0.05) -> str:
    """For each grid key and value: how many runs converged, as lines of ``width`` columns.

    Parameters
    ----------
    runs : sequence of dict
        The runs of a sweep (``label``, ``status``, ``converged``,
        ``estimate``), as :class:`~lftid.analysis.sweep.SweepResult` holds them.
    width : int
        Longest line [columns].
    rtol : float
        As for :func:`~lftid.analysis.sweep.maps.convergence_map`: beyond
        this relative distance from the best converged run, a converged run
        found another solution.
    """
    ref = _best_solution(runs)
    vw = min(_VALUE_WIDTH, width - 40)
    head = f"{'':<{vw + 2}}{'runs':>6}{'converged':>11}{'* other':>9}  not converged"

    def row(name: str, group: Sequence[Mapping[str, Any]]) -> str:
        n, c, o, rest = _counts(group, ref, rtol)
        return _cut(f"{name:<{vw + 2}}{n:>6}{c:>11}{o:>9}  {rest}".rstrip(), width)

    lines = [_cut(head, width)]
    for key, values in label_axes(runs).items():
        lines.append(_cut(key, width))
        for v in values:
            group = [r for r in runs if r["label"].get(key) == v]
            lines.append(row("  " + _cut(_fmt(v), vw), group))
    lines.append(row("all runs", runs))
    letters = ", ".join(f"{s.letter} {s.value.replace('_', ' ')}" for s in Status if s.letter)
    lines += wrapped(f"(runs by grid value; * other: converged to another solution than the "
                     f"best run's; not converged: {letters})", width)
    return "\n".join(lines)
