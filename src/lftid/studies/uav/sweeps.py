"""Stage 5, the sweeps: every grid of guesses of a protocol run on Dask, then Table 4,
the aids and the maps made from their outcomes.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from lftid.analysis.sweep import RUNS_DIR, SweepTask, sweep

from .aids import _aid_table, _maps
from .outcomes import _best_aid, _mark_other_solutions, _mark_same_as_plain, _Outcome, _outcome
from .settings import METHODS, _Protocol, _slug
from .state import _Study
from .table4 import _table4


def _known_x0_protocol(st: _Study) -> _Protocol:
    """The data's initial state given and none estimated: the truth is the least squares."""
    ref = st.estimate(st.truth, [], "kogan", tol=1e-8, max_steps=100, x0=st.x0_true)
    correct = {k: float(v) for k, v in ref.params.items()}
    paper_set3 = st.results["table3"]["sets"]["3"]["J/N"]
    check = st.results.get("lower_solution_check")
    why = (f"On these data IC set 3 has a solution that fits better than the one near the "
           f"truth (J/N {check['other']:.3g} against {check['correct']:.3g}, section 5), so "
           "no descent method can be asked to prefer the truth there"
           if check else "IC set 3 holds most initial states at zero, so its best fit need "
           "not be the one near the truth")
    text = ("Initial state known: the data's x0 = 0.02 x(0.01) given and no initial state "
            f"estimated. {why}; with x0 known the truth is the least-squares solution (Kogan "
            f"from the truth: {ref.status}, J/N = {ref.cost:.3g}, against {paper_set3:.3g} for "
            "set 3), and the aids' reach is measured against it.")
    return _Protocol("known_x0:", "Initial state known", (),
                     np.asarray(st.x0_true, dtype=float), correct, text,
                     st.settings.known_x0_aids, full_map=False)


def _sweeps(st: _Study, scheduler: Any, protocol: _Protocol) -> list[_Outcome]:
    """Every sweep of a protocol, then its tables and maps; returns the runs' outcomes."""
    s = st.settings
    m, rec, g = st.uav.lft, st.record, protocol.grid
    grids: list[tuple[str, str, str, float, float]] = []
    for method in METHODS:
        if protocol.paper:
            grids.append(("truth", "plain", method, 1.0, 1.0))
        for aid in ("plain", *protocol.aids):
            grids += [(g("line"), aid, method, s.th_factor, b) for b in s.be_line]
        if s.th_extra is not None and protocol.paper:
            grids += [("line_extra", "plain", method, s.th_extra, b) for b in s.be_line]
        grids += [(g("map"), "plain", method, float(a), float(b)) for a in s.map_th_factors
                  for b in s.map_be_factors if protocol.full_map or s.on_coarse_map(a, b)]
        grids += [(g("map"), aid, method, float(a), float(b)) for aid in protocol.aids
                  for a in s.map_th_factors for b in s.map_be_factors if s.on_coarse_map(a, b)]

    def tasks_for(specs: Sequence[tuple[str, str, str, float, float]]) -> list[SweepTask]:
        return [SweepTask.from_objects(
            m, rec, st.guess(th, be),
            label={"grid": grid, "aid": aid, "method": method, "th": th, "be": be},
            **st.options(protocol.states, method, aid, x0=protocol.x0))
            for grid, aid, method, th, be in specs]

    def run(specs: Sequence[tuple[str, str, str, float, float]], part: str,
            desc: str) -> list[_Outcome]:
        folder = st.sweeps / f"{_slug(protocol.prefix) or 'paper'}_{part}"
        resume = st.resume and folder.exists()
        # the runs a resumed sweep will read back (a sweep of other tasks is refused)
        done = len(list((folder / RUNS_DIR).glob("*.json"))) if resume else 0
        with (warnings.catch_warnings(), np.errstate(all="ignore"),
              st.bar(len(specs), desc, initial=min(done, len(specs))) as bar):
            warnings.simplefilter("ignore", RuntimeWarning)
            res = sweep(tasks_for(specs), scheduler=scheduler, out=folder, resume=resume,
                        on_result=lambda _, run: bar.update(1, run["status"]))
        st.reused += len(res.reused)
        if res.reused:
            st.say(f"  {len(res.reused)} of {len(specs)} read back from {folder}")
        return [_outcome(r, protocol.correct, s.truth_rtol) for r in res.runs]

    st.say(f"\nSweeps ({protocol.name}): {len(grids)} estimations on Dask ...")
    outcomes = run(grids, "grids", f"sweeps, {protocol.name}")
    best = _best_aid(outcomes, s, protocol)
    if best is not None and protocol.full_map and s.best_aid_whole_map:
        extra = [(g("map"), best, method, float(a), float(b)) for method in METHODS
                 for a in s.map_th_factors for b in s.map_be_factors
                 if not s.on_coarse_map(a, b)]
        st.say(f"best aid (be line and coarse map): {best}; the rest of its maps: "
               f"{len(extra)} estimations ...")
        outcomes += run(extra, "best", f"sweeps, {protocol.name}, {best} on the whole map")
    others = _mark_other_solutions(list(m.parameter_names), outcomes)
    _mark_same_as_plain(outcomes)
    if protocol.paper:
        st.results["other_solutions"] = others
        _table4(st, outcomes, protocol.correct)
        st.results["aids"] = _aid_table(st, outcomes, best, protocol)
        st.results["maps"] = _maps(st, outcomes, best, protocol)
        st.results["runs"] = [asdict(o) for o in outcomes]
    else:
        st.results["known_x0"] = {
            "description": protocol.description, "correct_solution": protocol.correct,
            "other_solutions": others, "aids": _aid_table(st, outcomes, best, protocol),
            "maps": _maps(st, outcomes, best, protocol),
            "runs": [asdict(o) for o in outcomes]}
    return outcomes
