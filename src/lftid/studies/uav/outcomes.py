"""The outcome of one run (truth, elsewhere, diverged) and what the study keeps of it."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lftid.status import Status

from .settings import StudySettings, _Protocol


def classify(run: Mapping[str, Any], correct: Mapping[str, float], rtol: float) -> str:
    """``"truth"``, ``"elsewhere"`` or ``"diverged"`` for one sweep run.

    Parameters
    ----------
    run : mapping
        A run of :func:`lftid.analysis.sweep.sweep` (``converged``, ``estimate``).
    correct : mapping of str to float
        The correct solution (the estimate reached from the true parameters).
    rtol : float
        Largest relative distance, per parameter, of a run "at the truth".
    """
    est = run.get("estimate")
    if not run.get("converged") or not est:
        return "diverged"
    p = est["params"]
    if all(k in p and abs(p[k] - v) <= rtol * abs(v) for k, v in correct.items()):
        return "truth"
    return "elsewhere"


@dataclass
class _Outcome:
    """What the study keeps of one run."""

    grid: str
    aid: str
    method: str
    th: float
    be: float
    status: str
    outcome: str
    steps: int
    cost: float
    params: dict[str, float]
    n_simulations: int
    wall_time: float
    iterations: int = 0
    other: str = ""
    same_as_plain: bool | None = None
    plain_outcome: str = ""

    def cell(self, mark_letters: bool) -> str:
        """Table text: steps, steps with ``*`` (elsewhere), or a letter for the status."""
        if self.outcome == "truth":
            return str(self.steps)
        if self.outcome == "elsewhere":
            return f"{self.steps}*" + (self.other if mark_letters else "")
        return Status.letter_of(self.status)


def _outcome(run: Mapping[str, Any], correct: Mapping[str, float], rtol: float) -> _Outcome:
    """What the study keeps of one sweep run, classified against ``correct``."""
    lab = run["label"]
    est = run.get("estimate") or {}
    return _Outcome(grid=lab["grid"], aid=lab["aid"], method=lab["method"], th=float(lab["th"]),
                    be=float(lab["be"]), status=run["status"],
                    outcome=classify(run, correct, rtol), steps=int(est.get("n_steps", 0)),
                    cost=float(est.get("cost", float("nan"))),
                    params=dict(est.get("params") or {}),
                    n_simulations=int(est.get("n_simulations", 0)),
                    wall_time=float(run.get("wall_time") or 0.0),
                    iterations=int(est.get("n_iterations", 0)))


def _score(outs: Sequence[_Outcome]) -> tuple[float, float]:
    """Share of ``outs`` reaching the truth, then minus their median re-simulations."""
    hit = [o for o in outs if o.outcome == "truth"]
    sims = float(np.median([o.n_simulations for o in hit])) if hit else float("inf")
    return (len(hit) / max(len(outs), 1), -sims)


def _best_aid(outcomes: Sequence[_Outcome], s: StudySettings,
              protocol: _Protocol) -> str | None:
    """The aid with the largest share of starts reaching the truth, be line and coarse map.

    Ties go to the fewer re-simulations of the runs that reached it.
    """
    if not protocol.aids:
        return None
    scores = {a: _score([o for o in outcomes if o.aid == a and (
        o.grid == protocol.grid("line") or (o.grid == protocol.grid("map")
                                            and s.on_coarse_map(o.th, o.be)))])
        for a in protocol.aids}
    return max(protocol.aids, key=lambda a: scores[a])


def _mark_other_solutions(names: Sequence[str],
                          outcomes: Sequence[_Outcome]) -> list[dict[str, Any]]:
    """Group the converged-elsewhere runs by their solution: letters a, b, ...

    Two runs reached the same solution when every parameter of ``names``
    agrees within 2 %. Returns the solutions, most often reached first.
    """
    groups: list[dict[str, Any]] = []
    for o in outcomes:
        if o.outcome != "elsewhere":
            continue
        for gr in groups:
            if all(abs(o.params[k] - gr["params"][k]) <= 2e-2 * max(abs(gr["params"][k]), 1e-12)
                   for k in names):
                gr["runs"].append(o)
                break
        else:
            groups.append({"params": {k: o.params[k] for k in names}, "runs": [o]})
    groups.sort(key=lambda gr: -len(gr["runs"]))
    listed = []
    for k, gr in enumerate(groups):
        letter = _letters(k)
        best = min(gr["runs"], key=lambda o: o.cost)
        for o in gr["runs"]:
            o.other = letter
        listed.append({"id": letter, "params": dict(best.params), "J/N": best.cost,
                       "n_runs": len(gr["runs"]),
                       "J/N_range": [min(o.cost for o in gr["runs"]),
                                     max(o.cost for o in gr["runs"])]})
    return listed


def _letters(k: int) -> str:
    """The ``k``-th id of another solution: a, b, ..., z, aa, ab, ..."""
    s = ""
    k += 1
    while k:
        k, r = divmod(k - 1, 26)
        s = chr(97 + r) + s
    return s


def _mark_same_as_plain(outcomes: Sequence[_Outcome]) -> None:
    """Where the plain run converged, did the aided one reach the same solution?"""
    plain = {(o.grid, o.method, o.th, o.be): o for o in outcomes if o.aid == "plain"}
    for o in outcomes:
        p = plain.get((o.grid, o.method, o.th, o.be))
        if o.aid == "plain" or p is None:
            continue
        o.plain_outcome = p.outcome
        if p.outcome == "diverged":
            continue
        o.same_as_plain = o.outcome != "diverged" and all(
            abs(o.params[k] - v) <= 1e-2 * abs(v) for k, v in p.params.items())


def _line(outcomes: Sequence[_Outcome], grid: str, aid: str, method: str,
          be: Sequence[float]) -> list[_Outcome | None]:
    """The runs of one grid, aid and method at the guesses ``be`` (None where none ran)."""
    pos = {o.be: o for o in outcomes if o.grid == grid and o.aid == aid and o.method == method}
    return [next((v for k, v in pos.items() if math.isclose(k, b)), None) for b in be]


#: The counts of a run that Table 4 can hold, with their names in the report.
COUNTS: dict[str, str] = {"steps": "steps (linear least-squares solves)",
                          "iterations": "iterations", "n_simulations": "nonlinear simulations",
                          "wall_time": "CPU time [s]"}


def _stats(outs: Sequence[_Outcome]) -> dict[str, Any]:
    """Counts, medians and agreements with the plain runs over a set of runs."""
    hit = [o for o in outs if o.outcome == "truth"]
    same = [o.same_as_plain for o in outs if o.same_as_plain is not None]
    kept = [o.outcome == "truth" for o in outs if o.plain_outcome == "truth"]
    return {"n": len(outs), "truth": len(hit),
            "elsewhere": sum(o.outcome == "elsewhere" for o in outs),
            "fraction_truth": len(hit) / len(outs) if outs else float("nan"),
            "median_steps": float(np.median([o.steps for o in hit])) if hit else float("nan"),
            "median_simulations": float(np.median([o.n_simulations for o in hit]))
            if hit else float("nan"),
            "mean_wall_time": float(np.mean([o.wall_time for o in outs])) if outs
            else float("nan"),
            "same_as_plain": [sum(same), len(same)], "truth_kept": [sum(kept), len(kept)]}
