"""Whether the paper's conclusions hold on our model, computed from the measured runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .outcomes import COUNTS, _Outcome
from .report import _md_table
from .settings import _SHORT, METHODS
from .state import _Study


def _compare(outs: Sequence[_Outcome], count: str = "steps") -> dict[str, Any]:
    """Starts reaching the truth and the median of one count per method over a set of starts.

    ``count`` is a field of the runs (:data:`COUNTS`); the medians are over
    the starts where both methods compared reach the truth.
    """
    by = {mt: {(o.th, o.be): o for o in outs if o.method == mt} for mt in METHODS}
    counts = {mt: sum(o.outcome == "truth" for o in by[mt].values()) for mt in METHODS}
    anywhere = {mt: sum(o.outcome != "diverged" for o in by[mt].values()) for mt in METHODS}

    def steps(a: str, b: str) -> dict[str, Any]:
        common = [k for k in by[a] if k in by[b] and by[a][k].outcome == "truth"
                  and by[b][k].outcome == "truth"]
        if not common:
            return {"n": 0}
        return {"n": len(common),
                a: float(np.median([getattr(by[a][k], count) for k in common])),
                b: float(np.median([getattr(by[b][k], count) for k in common]))}

    return {"n": len(by["ql2"]), "truth": counts, "converged": anywhere, "count": count,
            "steps": {"th_vs_ql2": steps("tangent-hyperbolas", "ql2"),
                      "kogan_vs_ql2": steps("kogan", "ql2"),
                      "kogan_vs_th": steps("kogan", "tangent-hyperbolas")}}


def _claims(c: dict[str, Any]) -> dict[str, str]:
    """``holds`` / ``does not hold`` / ``partly`` / ``not testable`` for each claim."""
    t = c["truth"]
    q, th, kg = t["ql2"], t["tangent-hyperbolas"], t["kogan"]

    def steps_claim(key: str, fast: str, slow: str) -> str:
        d = c["steps"][key]
        if not d["n"]:
            return "not testable"
        if d[fast] == d[slow]:
            return "equal"
        return "holds" if d[fast] < d[slow] else "does not hold"

    if q == th == kg == 0:
        wider = "not testable"
    else:
        wins = (th > q) + (kg > q)
        wider = {2: "holds", 1: "partly"}.get(wins, "does not hold")
    s1, s2 = steps_claim("th_vs_ql2", "tangent-hyperbolas", "ql2"), \
        steps_claim("kogan_vs_ql2", "kogan", "ql2")
    fewer = s1 if s1 == s2 else ("partly" if "holds" in (s1, s2) else
                                 ("does not hold" if "does not hold" in (s1, s2)
                                  else "equal" if "equal" in (s1, s2) else "not testable"))
    kr = "not testable" if th == kg == 0 else (
        "holds" if kg > th else "equal" if kg == th else "does not hold")
    ks = steps_claim("kogan_vs_th", "kogan", "tangent-hyperbolas")
    return {"wider_range": wider, "fewer_steps": fewer, "kogan_wider_than_th": kr,
            "kogan_fewer_steps_than_th": ks}


def _describe(name: str, c: dict[str, Any], v: dict[str, str]) -> str:
    """One sentence per set of starts: the counts and medians behind the claims."""
    t = c["truth"]
    n = c["n"]
    parts = [f"{name} ({n} starts): QL2 reaches the correct solution from {t['ql2']}, "
             f"TH from {t['tangent-hyperbolas']}, Kogan from {t['kogan']} (converged anywhere: "
             f"{c['converged']['ql2']}, {c['converged']['tangent-hyperbolas']}, "
             f"{c['converged']['kogan']})"]
    for key, a, b in (("th_vs_ql2", "tangent-hyperbolas", "ql2"),
                      ("kogan_vs_ql2", "kogan", "ql2"),
                      ("kogan_vs_th", "kogan", "tangent-hyperbolas")):
        d = c["steps"][key]
        if d["n"]:
            parts.append(f"median steps {_SHORT[a]} {d[a]:g} vs {_SHORT[b]} {d[b]:g} over the "
                         f"{d['n']} starts where both do")
    return "; ".join(parts) + (f". Wider range: {v['wider_range']}; fewer steps: "
                               f"{v['fewer_steps']}; Kogan ahead of TH in range: "
                               f"{v['kogan_wider_than_th']}, in steps: "
                               f"{v['kogan_fewer_steps_than_th']}.")


def _verdict(st: _Study, outcomes: Sequence[_Outcome]) -> None:
    """Section 10: the paper's conclusions, tested on each set of starts and count."""
    s = st.settings
    sets: list[tuple[str, str, list[_Outcome]]] = []
    paper_be = [b for b in s.be_line if any(math.isclose(b, p) for p in s.be_paper)]
    sets.append(("paper_grid", f"the paper's grid at th = {s.th_factor:g} th_true",
                 [o for o in outcomes if o.grid == "line" and o.aid == "plain"
                  and any(math.isclose(o.be, b) for b in paper_be)]))
    if len(s.be_line) > len(s.be_paper):
        sets.append(("line", f"the finer be grid at th = {s.th_factor:g} th_true",
                     [o for o in outcomes if o.grid == "line" and o.aid == "plain"]))
    if s.th_extra is not None:
        sets.append(("line_extra", f"the finer be grid at th = {s.th_extra:g} th_true",
                     [o for o in outcomes if o.grid == "line_extra" and o.aid == "plain"]))
    sets.append(("map", f"the {s.map_size} x {s.map_size} map",
                 [o for o in outcomes if o.grid == "map" and o.aid == "plain"]))
    verdict: dict[str, Any] = {}
    sentences = []
    for key, name, outs in sets:
        c = _compare(outs)
        v = _claims(c)
        by_count = {}
        for count in COUNTS:
            cc = _compare(outs, count)
            by_count[count] = {"comparison": cc, "claims": _claims(cc)}
        verdict[key] = {"comparison": c, "claims": v, "by_count": by_count}
        sentences.append(_describe(name[0].upper() + name[1:], c, v))
    overall = {}
    for claim in ("wider_range", "fewer_steps", "kogan_wider_than_th",
                  "kogan_fewer_steps_than_th"):
        seen = [verdict[k]["claims"][claim] for k, _, _ in sets
                if verdict[k]["claims"][claim] != "not testable"]
        overall[claim] = ("not testable" if not seen else seen[0] if len(set(seen)) == 1
                          else "mixed")
    verdict["overall"] = overall
    words = {"wider_range": "the third-order methods converge from a wider range of guesses "
                            "than QL2",
             "fewer_steps": "they need fewer steps than QL2",
             "kogan_wider_than_th": "Kogan converges from a wider range than tangent "
                                    "hyperbolas",
             "kogan_fewer_steps_than_th": "Kogan needs fewer steps than tangent hyperbolas"}
    summary = "; ".join(f"{words[k]}: **{v}**" for k, v in overall.items())
    paragraph = ("Do the paper's conclusions hold on our model? Measured on the plain "
                 "procedures, per set of starts (\"not testable\": no run of the methods "
                 "compared reached the correct solution there; \"equal\": the same count or "
                 "median; \"mixed\": the sets disagree). "
                 + " ".join(sentences) + f" Overall: {summary}.")
    verdict["paragraph"] = paragraph
    rows = []
    for key, name, _ in sets:
        for count, label in COUNTS.items():
            cc = verdict[key]["by_count"][count]
            med = {k: d for k, d in cc["comparison"]["steps"].items()}
            meds = "; ".join(
                f"{_SHORT[a]} {d[a]:.3g} vs {_SHORT[b]} {d[b]:.3g} (n = {d['n']})"
                for k, (a, b) in (("th_vs_ql2", ("tangent-hyperbolas", "ql2")),
                                  ("kogan_vs_ql2", ("kogan", "ql2")),
                                  ("kogan_vs_th", ("kogan", "tangent-hyperbolas")))
                for d in [med[k]] if d["n"])
            rows.append([name, label, cc["claims"]["fewer_steps"],
                         cc["claims"]["kogan_fewer_steps_than_th"], meds or "-"])
    by_count_text = _md_table(["starts", "count", "third order cheaper than QL2",
                               "Kogan cheaper than TH", "medians"], rows)
    verdict["by_count_table"] = by_count_text
    st.results["verdict"] = verdict
    st.md += ["## 10. The paper's conclusions, tested", "", paragraph, "",
              "The cost claims on each count (the range claims do not depend on the count): "
              "steps are the paper's count (section 5).", "", by_count_text, ""]
    st.say("\n" + paragraph + "\n\n" + by_count_text)
