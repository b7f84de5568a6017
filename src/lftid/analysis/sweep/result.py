"""What a sweep returns: :class:`SweepResult`, its runs in task order."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...estimation.result import Estimate
from .maps import ConvergenceMap, convergence_map, label_axes
from .tally import tally_text, wrapped
from .tasks import SweepTask

__all__ = ["SweepResult"]


@dataclass(frozen=True)
class SweepResult:
    """The runs of a sweep, in task order.

    Attributes
    ----------
    tasks : tuple of SweepTask
    runs : tuple of dict
        What :func:`run_task` returned for each task, with its ``index``,
        ``label`` and ``fingerprint``.
    ran : tuple of int
        Indices of the runs done by this call, in the order they finished.
    reused : tuple of int
        Indices of the runs read back from the folder (``resume=True``).
    out : Path or None
        The sweep folder.
    """

    tasks: tuple[SweepTask, ...]
    runs: tuple[dict[str, Any], ...]
    ran: tuple[int, ...]
    reused: tuple[int, ...]
    out: Path | None = None

    @property
    def n_converged(self) -> int:
        return sum(bool(r["converged"]) for r in self.runs)

    def estimates(self) -> list[Estimate | None]:
        """The :class:`~lftid.Estimate` of each run (None for a run that raised)."""
        return [None if r["estimate"] is None else Estimate.from_dict(r["estimate"])
                for r in self.runs]

    def axes(self) -> dict[str, list[Any]]:
        """Each label key and its values, in order of first appearance."""
        return label_axes(self.runs)

    def table(self) -> list[dict[str, Any]]:
        """One row per run: index, label values, status, steps, cost, parameters."""
        rows = []
        for r in self.runs:
            est = r["estimate"] or {}
            row = {"index": r["index"], **r["label"], "status": r["status"],
                   "converged": r["converged"], "n_steps": est.get("n_steps"),
                   "cost": est.get("cost"), "wall_time": r.get("wall_time")}
            row.update({f"param.{k}": v for k, v in (est.get("params") or {}).items()})
            if r.get("error"):
                row["error"] = r["error"]
            rows.append(row)
        return rows

    def convergence_map(self, rows: str | None = None, cols: str | None = None,
                        rtol: float = 0.05) -> ConvergenceMap:
        """Outcome of every run on a grid: rows and columns are two label keys.

        By default the first and the last key of the labels (a single row for
        a one-key sweep). When the runs do not fill a product of the two
        axes, every run is one column of a single row.
        """
        return convergence_map(self.runs, rows, cols, rtol)

    def text(self, width: int = 100) -> str:
        """The outcome as plain text of at most ``width`` columns, for a terminal.

        The convergence map where it is a grid of one or two keys that fits;
        otherwise (three keys or more, a grid too wide) the runs counted by
        grid value (:func:`~lftid.analysis.sweep.tally.tally_text`).
        """
        cmap = self.convergence_map()
        *table, _legend = cmap.text().splitlines()
        if cmap.col_key != "run" and max(len(line) for line in table) <= width:
            return "\n".join([*table, *wrapped(_legend, width)])
        return tally_text(self.runs, width)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: counts, axes, the table and the convergence map."""
        return {"n_runs": len(self.runs), "n_converged": self.n_converged,
                "n_ran": len(self.ran), "n_reused": len(self.reused), "axes": self.axes(),
                "table": self.table(), "map": self.convergence_map().to_dict()}
