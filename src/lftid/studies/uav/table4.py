"""Table 4: steps to convergence on the paper's grid of ``be`` guesses, ours beside the
paper's, on every count, and the check of a solution that fits better.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lftid.analysis.sweep import ConvergenceMap
from lftid.report.plots import plot_convergence_map
from lftid.simulate import simulate
from lftid.status import Status

from .outcomes import _line, _Outcome
from .paper import PAPER_BE_UNIT, PAPER_TABLE4
from .report import _md_table
from .settings import _SHORT, METHODS, StudySettings
from .state import _Study


def _table4(st: _Study, outcomes: Sequence[_Outcome], correct: dict[str, float]) -> None:
    """Section 5, Table 4: steps to convergence on the paper's grid and the finer ones."""
    s = st.settings
    be_true = st.truth["be"]
    letters = len(st.results["other_solutions"]) > 1
    md = ["## 5. Table 4: steps to convergence", "",
          f"Initial-condition set 3, th = {s.th_factor:g} th_true, x0 = 0. Cells: steps to "
          "convergence to the correct solution; `n*` converged elsewhere (letters: which "
          "other solution, listed below); D diverged, M step limit, L stalled, S singular, F "
          "failed, E error. Steps are linear least-squares solves (a third-order iteration "
          "has two), as the paper counts them.", "",
          "Correct solution (set 3, from the truth): " + ", ".join(
              f"{k} = {v:.6g}" for k, v in correct.items()) + ".", ""]
    truth_rows = [[_SHORT[mt], *(f"{o.cell(letters)} ({o.outcome})" if o else "" for o in
                                 _line(outcomes, "truth", "plain", mt, [1.0]))]
                  for mt in METHODS]
    md += ["From the true parameters (a check):", "",
           _md_table(["method", "outcome"], truth_rows), ""]
    # The paper's grid, ours beside the paper's.
    head = ["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_paper)]
    side = []
    for mt in METHODS:
        side.append([f"{_SHORT[mt]} (paper)", *PAPER_TABLE4[mt]])
        side.append([f"**{_SHORT[mt]} (ours)**", *(o.cell(letters) if o else "" for o in
                                                   _line(outcomes, "line", "plain", mt,
                                                         s.be_paper))])
    side_text = _md_table(head, side)
    md += [f"The paper's grid of be0 [N mm s^3] (true be = {be_true * PAPER_BE_UNIT:g} N mm "
           f"s^3 = {be_true:g} N m s^3; the paper's true be is 10), ours beside the paper's:",
           "", side_text, "", *_table4_counts(outcomes, s, be_true)]
    fine = {}
    for grid, th in (("line", s.th_factor), ("line_extra", s.th_extra)):
        if th is None or (grid == "line" and len(s.be_line) == len(s.be_paper)):
            continue
        rows = [[_SHORT[mt], *(o.cell(letters) if o else "" for o in
                               _line(outcomes, grid, "plain", mt, s.be_line))] for mt in METHODS]
        text = _md_table(["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_line)],
                         rows)
        cmap = _line_map(outcomes, grid, s.be_line, be_true)
        same = _same_outcome(cmap)
        if same is None:
            name = st.figure(plot_convergence_map(cmap, title=f"Table 4: th = {th:g} th_true"),
                             f"table4_{grid}.png")
            picture = f"![Table 4]({name})"
        else:
            # a figure of one colour and one letter says nothing the sentence does not
            picture = f"Every run on this grid ended the same: {same}; no figure is drawn."
        fine[grid] = {"th": th, "be0": [b * be_true for b in s.be_line],
                      "cells": {mt: r[1:] for mt, r in zip(METHODS, rows, strict=True)}}
        md += [f"Finer be grid, th = {th:g} th_true" + (
            " (a second th guess inside our model's region of convergence)"
            if grid == "line_extra" else "") + ":", "", text, "", picture, ""]
        if grid == "line":
            st.say(f"\nTable 4 (th = {th:g} th_true), ours beside the paper's\n" + side_text)
        st.say(f"\nTable 4, finer be grid, th = {th:g} th_true\n" + text)
    others = st.results["other_solutions"]
    if others:
        md += ["Other solutions reached (each with its J/N; the paper's: th = (-3.768e4, "
               "-4.586e4), be = 20.75, J/N = 3.0838e-6):", "",
               _md_table(["id", "th1", "th2", "be [N mm s^3]", "J/N", "runs"],
                         [[o["id"], f"{o['params']['th1']:.5g}", f"{o['params']['th2']:.5g}",
                           f"{o['params']['be'] * PAPER_BE_UNIT:.5g}", f"{o['J/N']:.4e}",
                           str(o["n_runs"])]
                          for o in others[:12]]), ""]
        lower = [o for o in others if o["J/N"] < st.results["table3"]["sets"]["3"]["J/N"]]
        if lower:
            check = _adaptive_check(st, correct, min(lower, key=lambda o: o["J/N"]))
            st.results["lower_solution_check"] = check
            md += [f"Solution(s) {', '.join(o['id'] for o in lower)} fit the data better "
                   "(lower J/N) than the correct solution: with set 3's initial states, the "
                   "minimum near the truth is not the lowest one on these data (the paper's "
                   "other solution had a J/N 13 times larger than its correct one). "
                   f"Re-simulated with DOP853 (rtol 1e-11) from its own initial states, "
                   f"solution {check['id']} has J/N = {check['other']:.4e} against "
                   f"{check['correct']:.4e} for the correct solution.", ""]
        if len(others) > 12:
            md += [f"... and {len(others) - 12} more (results.json).", ""]
    else:
        md += ["No run converged to another solution.", ""]
    st.results["table4"] = {
        "paper_grid": {"be0": [b * be_true for b in s.be_paper],
                       "ours": {mt: [o.cell(letters) if o else "" for o in
                                     _line(outcomes, "line", "plain", mt, s.be_paper)]
                                for mt in METHODS},
                       "paper": {mt: list(PAPER_TABLE4[mt]) for mt in METHODS}},
        "lines": fine,
        "truth_start": {mt: o.outcome for mt in METHODS
                        for o in _line(outcomes, "truth", "plain", mt, [1.0]) if o},
        "correct_solution": correct}
    st.md += md


def _table4_counts(outcomes: Sequence[_Outcome], s: StudySettings, be_true: float) -> list[str]:
    """The paper's grid with every count of each run: steps / iterations / simulations / CPU."""
    rows = []
    for mt in METHODS:
        cells = []
        for o in _line(outcomes, "line", "plain", mt, s.be_paper):
            if o is None or o.outcome == "diverged":
                cells.append("" if o is None else o.cell(False))
                continue
            mark = "*" if o.outcome == "elsewhere" else ""
            cells.append(f"{o.steps}{mark} / {o.iterations} / {o.n_simulations} / "
                         f"{o.wall_time:.2f}")
        rows.append([_SHORT[mt], *cells])
    head = ["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_paper)]
    return ["Every count of the same runs: steps / iterations / nonlinear simulations / CPU "
            "time of the run on one worker [s]. The paper counts steps: \"the number of steps "
            "(not iterations) required for convergence of the algorithm should be considered "
            "for comparison of computational effectiveness of the methods. The number of "
            "steps for various initial guesses of the parameter be is presented in Table 4\" "
            "(section VI.C): Table 4 counts steps, and a third-order iteration is two of "
            "them. Section 10 states the paper's conclusions on each count.", "",
            _md_table(head, rows), ""]


def _adaptive_check(st: _Study, correct: Mapping[str, float],
                    other: Mapping[str, Any]) -> dict[str, Any]:
    """Mean-square residuals of two set-3 solutions, re-simulated by an adaptive solver.

    So that "fits better" is not an artefact of the estimator's fixed grid:
    each solution is refined once more (Kogan, tight tolerance) for its
    initial states, then simulated by DOP853.
    """
    states = st.results["ic_sets"]["3"]
    out: dict[str, Any] = {"id": other["id"]}
    for key, params in (("correct", correct), ("other", other["params"])):
        est = st.estimate(params, states, "kogan", tol=1e-10, max_steps=30)
        sim = simulate(st.uav.lft, est.params, est.x0[0], st.record, rtol=1e-11, atol=1e-14)
        out[key] = float(np.mean((sim.y[:, 0] - st.record.y[:, 0]) ** 2))
        out[key + "_params"] = dict(est.params)
    return out


def _same_outcome(cmap: ConvergenceMap) -> str | None:
    """The one outcome of every cell, in words (``"D (diverged)"``); None if they differ."""
    cells = {cmap.cell_text(i, j) for i in range(len(cmap.rows)) for j in range(len(cmap.cols))}
    if len(cells) != 1:
        return None
    cell, status = cells.pop(), str(cmap.status.flat[0])
    if status == Status.CONVERGED:
        where = "another solution" if cmap.other_solution.flat[0] else "the correct solution"
        return f"{cell} (converged to {where} in {int(cmap.steps.flat[0])} steps)"
    return f"{cell} ({status.replace('_', ' ')})" if status else "no run"


def _line_map(outcomes: Sequence[_Outcome], grid: str, be: Sequence[float],
              be_true: float) -> ConvergenceMap:
    """The runs along a be line as a convergence map (methods by be guesses)."""
    shape = (len(METHODS), len(be))
    steps = np.full(shape, np.nan)
    status = np.full(shape, "", dtype=object)
    other = np.zeros(shape, dtype=bool)
    for i, mt in enumerate(METHODS):
        for j, o in enumerate(_line(outcomes, grid, "plain", mt, be)):
            if o is None:
                continue
            status[i, j] = o.status
            if o.outcome != "diverged":
                steps[i, j] = o.steps
                other[i, j] = o.outcome == "elsewhere"
    return ConvergenceMap("method", "be0 [N mm s^3]", [_SHORT[m] for m in METHODS],
                          [round(b * be_true * PAPER_BE_UNIT, 6) for b in be], steps, status,
                          other)
