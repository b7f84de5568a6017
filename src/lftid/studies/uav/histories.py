"""Figs. 9-10: iteration histories from a start where every method reaches the truth and
from one where some converge elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from . import figures
from .outcomes import _Outcome
from .paper import PAPER_BE_UNIT
from .settings import _SHORT, METHODS
from .state import _Study


def _histories(st: _Study, states: list[str], correct: dict[str, float],
               outcomes: Sequence[_Outcome]) -> None:
    """Figs. 9-10: the histories from the start nearest the paper's of each kind."""
    s = st.settings
    plain = [o for o in outcomes if o.aid == "plain" and o.grid != "truth"]
    starts: dict[tuple[float, float], dict[str, str]] = {}
    for o in plain:
        starts.setdefault((o.th, o.be), {})[o.method] = o.outcome
    paper = (s.th_factor, s.be_table2)

    def distance(k: tuple[float, float]) -> float:
        return math.hypot(math.log(k[0] / paper[0]), math.log(k[1] / paper[1]))

    all_truth = [k for k, v in starts.items()
                 if len(v) == len(METHODS) and all(x == "truth" for x in v.values())]
    n_else = {k: sum(x == "elsewhere" for x in v.values()) for k, v in starts.items()}
    most = max(n_else.values(), default=0)
    md = ["## 9. Iteration histories (the paper's Figs. 9-10)", ""]
    picks = []
    if all_truth:
        picks.append(("fig9_history_correct.png", min(all_truth, key=distance),
                      "every method converges to the correct solution"))
    else:
        md += ["No start on the grids sends all three methods to the correct solution; "
               "Fig. 9 shows the paper's start.", ""]
        picks.append(("fig9_history_correct.png", paper, "the paper's start"))
    if most > 0:
        k = min((k for k, v in n_else.items() if v == most), key=distance)
        picks.append(("fig10_history_other.png", k,
                      f"{most} method(s) converge to another solution"))
    else:
        md += ["No run converged to another solution; Fig. 10 shows the paper's start.", ""]
        picks.append(("fig10_history_other.png", paper, "the paper's start"))
    hist = {}
    for name, (th, be), why in picks:
        runs = {mt: st.estimate(st.guess(th, be), states, mt) for mt in METHODS}
        fig = figures.history(runs, correct, f"th = {th:.3g} th_true, be0 = "
                              f"{be * st.truth['be'] * PAPER_BE_UNIT:.3g} N mm s^3: {why}")
        st.figure(fig, name)
        hist[name] = {"th": th, "be0": be * st.truth["be"], "why": why,
                      "runs": {mt: {"status": r.status, "steps": r.n_steps,
                                    "params": [h.params for h in r.history],
                                    "J/N": [h.cost for h in r.history]}
                               for mt, r in runs.items()}}
        md += [f"Start th = {th:.3g} th_true, be0 = {be * st.truth['be'] * PAPER_BE_UNIT:.3g} "
               f"N mm s^3 ({why}): "
               + "; ".join(f"{_SHORT[mt]} {r.status} in {r.n_steps} steps"
                           for mt, r in runs.items()) + ".", "", f"![{name}]({name})", ""]
    fig9 = picks[0][2] == "every method converges to the correct solution"
    fig10 = most > 0
    verdict = (f"Verdict on the paper's Figs. 9-10: a start from which every method reaches "
               f"the correct solution: **{'holds' if fig9 else 'does not hold'}**; a start "
               "from which methods converge to another solution (the paper: QL2 and TH): **"
               + ("holds" if fig10 else "does not hold") + "**"
               + (f" ({most} of 3 methods at the start shown)." if fig10 else "."))
    hist["verdict"] = verdict
    md += [verdict, ""]
    st.results["histories"] = hist
    st.md += md
