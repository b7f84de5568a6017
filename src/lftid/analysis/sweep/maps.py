"""Convergence maps: the outcome of each run of a sweep on a two-way grid (Table 4)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...status import Status

__all__ = ["ConvergenceMap", "convergence_map", "label_axes", "legend"]


@dataclass(frozen=True)
class ConvergenceMap:
    """Outcome of each run on a two-way grid (the paper's Table 4).

    Attributes
    ----------
    row_key, col_key : str
        What the rows and the columns vary (``"run"`` when the grid is not a
        product of two axes).
    rows, cols : list
        Their values.
    steps : ndarray, shape (nrows, ncols)
        Steps to convergence; NaN where the run did not converge or is absent.
    status : ndarray of str, shape (nrows, ncols)
        The run's status ("" where absent).
    other_solution : ndarray of bool, shape (nrows, ncols)
        Converged, but to parameters more than ``rtol`` (relative) away from
        the converged run of lowest cost: a different local minimum.
    """

    row_key: str
    col_key: str
    rows: list[Any]
    cols: list[Any]
    steps: np.ndarray
    status: np.ndarray
    other_solution: np.ndarray

    def cell_text(self, i: int, j: int) -> str:
        """``"7"``, ``"9*"`` (another solution), ``"D"`` (diverged), ``"M"``, ``"E"``..."""
        st = str(self.status[i, j])
        if not st:
            return ""
        if st == Status.CONVERGED:
            return f"{int(self.steps[i, j])}" + ("*" if self.other_solution[i, j] else "")
        return Status.letter_of(st)

    def text(self) -> str:
        """The map as a plain-text table, with the legend below it."""
        w = max([len(_fmt(c)) for c in self.cols] + [4]) + 1
        rw = max([len(_fmt(r)) for r in self.rows] + [len(self.row_key), 4]) + 1
        lines = [f"{self.row_key:<{rw}}" + "".join(f"{_fmt(c):>{w}}" for c in self.cols)
                 + f"   ({self.col_key})"]
        for i, r in enumerate(self.rows):
            lines.append(f"{_fmt(r):<{rw}}" + "".join(f"{self.cell_text(i, j):>{w}}"
                                                       for j in range(len(self.cols))))
        lines.append(f"({legend()})")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {"row_key": self.row_key, "col_key": self.col_key, "rows": list(self.rows),
                "cols": list(self.cols),
                "steps": [[None if np.isnan(v) else int(v) for v in r] for r in self.steps],
                "status": self.status.tolist(), "other_solution": self.other_solution.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ConvergenceMap:
        steps = np.array([[np.nan if v is None else v for v in r] for r in d["steps"]],
                         dtype=float).reshape(len(d["rows"]), len(d["cols"]))
        return cls(d["row_key"], d["col_key"], list(d["rows"]), list(d["cols"]), steps,
                   np.array(d["status"], dtype=object).reshape(steps.shape),
                   np.array(d["other_solution"], dtype=bool).reshape(steps.shape))


def legend() -> str:
    """What a map's cells say, one letter per status (:class:`lftid.status.Status`)."""
    letters = ", ".join(f"{s.letter} {s.value.replace('_', ' ')}" for s in Status if s.letter)
    return f"steps to convergence; * another solution; {letters}"


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def label_axes(runs: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """Each label key of the runs and its values, in order of first appearance."""
    out: dict[str, list[Any]] = {}
    for r in runs:
        for k, v in r["label"].items():
            vals = out.setdefault(k, [])
            if v not in vals:
                vals.append(v)
    return out


def convergence_map(runs: Sequence[Mapping[str, Any]], rows: str | None = None,
                    cols: str | None = None, rtol: float = 0.05) -> ConvergenceMap:
    """Outcome of every run on a grid: rows and columns are two label keys.

    Parameters
    ----------
    runs : sequence of dict
        The runs of a sweep (``label``, ``status``, ``converged``,
        ``estimate``, ``index``), in task order.
    rows, cols : str, optional
        Label keys; by default the first and the last key of the labels (a
        single row for a one-key sweep). When the runs do not fill a product
        of the two axes, every run is one column of a single row.
    rtol : float
        Relative distance of the parameters from the best converged run
        beyond which a converged run found another solution.
    """
    axes = label_axes(runs)
    keys = list(axes) or ["run"]
    cols = cols or keys[-1]
    rows = rows or (keys[0] if len(keys) > 1 else None)
    ref = _best_solution(runs)
    full_product = (len(keys) <= 2 and all(k in axes for k in (rows, cols) if k)
                    and len(runs) == (len(axes[rows]) if rows else 1) * len(axes[cols]))
    if full_product:
        rvals = axes[rows] if rows else [""]
        cvals = axes[cols]
        pos = {(r["label"].get(rows, "") if rows else "", r["label"][cols]): r for r in runs}
        grid = [[pos.get((rv, cv)) for cv in cvals] for rv in rvals]
        rkey, ckey = rows or "", cols
    else:
        rvals, cvals = [""], [r["index"] for r in runs]
        grid = [list(runs)]
        rkey, ckey = "", "run"
    shape = (len(rvals), len(cvals))
    steps = np.full(shape, np.nan)
    status = np.full(shape, "", dtype=object)
    other = np.zeros(shape, dtype=bool)
    for i, line in enumerate(grid):
        for j, run in enumerate(line):
            if run is None:
                continue
            status[i, j] = str(run["status"])
            if run["converged"]:
                steps[i, j] = run["estimate"]["n_steps"]
                other[i, j] = _is_other(run, ref, rtol)
    return ConvergenceMap(rkey, ckey, list(rvals), list(cvals), steps, status, other)


def _best_solution(runs: Sequence[Mapping[str, Any]]) -> dict[str, float] | None:
    conv = [r for r in runs if r["converged"] and r["estimate"]]
    if not conv:
        return None
    best = min(conv, key=lambda r: r["estimate"]["cost"])
    e = best["estimate"]
    return {k: e["params"][k] for k in e["free_parameters"]}


def _is_other(run: Mapping[str, Any], ref: Mapping[str, float] | None, rtol: float) -> bool:
    if ref is None:
        return False
    p = run["estimate"]["params"]
    for k, v in ref.items():
        if k in p and abs(p[k] - v) > rtol * max(abs(v), 1e-12):
            return True
    return False
