"""The study's HTML page (``report.html``): its tables beside the paper's, the figures, verdicts.

Built from ``results.json`` (what :func:`lftid.studies.uav.run_study` returns),
not from ``report.md``: the numbers are formatted here, the figures the study
saved in its folder are embedded as ``data:`` URIs, and the verdicts are
read from the measured results (:mod:`.verdict`, :mod:`.responses`,
:mod:`.histories`). The skeleton and style are the result pages'
(:mod:`lftid.report.page`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lftid.io.atomic import atomic_write_text
from lftid.io.jsonable import to_jsonable
from lftid.report.html import REPORT_FILE
from lftid.report.page import (
    Markup,
    badge,
    cell,
    details,
    document,
    escape,
    heading,
    img_file,
    source_line,
    table,
)

from .paper import (
    PAPER_BE_UNIT,
    PAPER_FLUTTER,
    PAPER_MEAN_SQUARE,
    PAPER_TABLE3,
    PAPER_TABLE4,
)
from .settings import _SHORT, METHODS, StudySettings, _slug

__all__ = ["render_uav_page", "write_uav_page"]

TITLE = "The paper's numerical study (section VI) on the generic UAV"

#: The colour of each verdict word the study writes.
_VERDICT_CLASS = {"holds": "ok", "met": "ok", "does not hold": "bad", "not met": "bad",
                  "partly": "warn", "mixed": "warn", "equal": "none", "not testable": "none"}
_CLAIMS = {"wider_range": "the third-order methods converge from a wider range than QL2",
           "fewer_steps": "they need fewer steps than QL2",
           "kogan_wider_than_th": "Kogan converges from a wider range than TH",
           "kogan_fewer_steps_than_th": "Kogan needs fewer steps than TH"}
_SETS = {"paper_grid": "the paper's be grid", "line": "the finer be grid",
         "line_extra": "the finer be grid, second th", "map": "the 2-D map"}


class _Figures:
    """The study's figures, embedded once each; those no section shows go last."""

    def __init__(self, folder: Path, listed: Sequence[str]) -> None:
        self.folder = folder
        self.listed = list(listed)
        self.shown: set[str] = set()
        self.missing: list[str] = []

    def __call__(self, name: str, alt: str | None = None) -> str:
        """The figure ``name`` of the folder as an embedded image; "" when there is none."""
        if name in self.shown:
            return ""
        self.shown.add(name)
        if not (self.folder / name).is_file():
            if name in self.listed:
                self.missing.append(name)
            return ""
        return img_file(self.folder / name, alt or name)

    def rest(self) -> list[str]:
        """The listed figures no section showed."""
        return [self(n) for n in self.listed if n not in self.shown]


def render_uav_page(folder: str | Path, doc: Mapping[str, Any], page_folder: str | Path
                    ) -> str:
    """The HTML text of the UAV study's page.

    Parameters
    ----------
    folder : path
        The study folder: its figures are embedded.
    doc : mapping
        The content of its ``results.json``.
    page_folder : path
        Where the page goes (its links to ``results.json`` and ``report.md``
        are relative to it).
    """
    folder = Path(folder)
    fig = _Figures(folder, doc.get("figures") or [])
    version, cls, command = _version(doc)
    body = [f"<h1>{escape(TITLE)}</h1>",
            source_line(folder, page_folder, ("results.json", "report.md"),
                        extra=[str(badge(version, cls))]),
            "<p>The protocol of the paper's section VI repeated on lftid's beam-stick model "
            "of a generic UAV (<code>lftid.cases.generic_uav</code>); written by "
            f"<code>{escape(command)}</code>. The paper's own rows are shaded beside ours; "
            "its UAV is not public, so its numbers are of another aircraft and agree with "
            "ours in kind, not digit for digit.</p>"]
    for part in (_summary, _settings, _model, _responses, _data, _table2, _table3, _table4,
                 _aids, _known_x0, _histories, _conclusions):
        body += part(doc, fig)
    rest = [r for r in fig.rest() if r]  # before the warnings: they list what is missing
    body += _warnings(doc, fig)
    if rest:
        body += [heading("Other figures"), *rest]
    body += _timings(doc)
    return document(f"lftid demo: {TITLE}", body, contents=True)


def _version(doc: Mapping[str, Any]) -> tuple[str, str, str]:
    """Which study this is: its label, the label's colour, the command that ran it."""
    if doc.get("quick"):
        return "quick version", "warn", "lftid demo --quick"
    # settings as results.json holds them (tuples as lists), to compare with the file's
    for label, settings, command in (("standard version", StudySettings(), "lftid demo"),
                                     ("complete version", StudySettings.complete(),
                                      "lftid demo --complete")):
        if doc.get("settings") == json.loads(json.dumps(to_jsonable(asdict(settings),
                                                                    strict=True))):
            return label, "ok", command
    return "own settings", "warn", "lftid.studies.uav.run_study(settings=...)"


# -- formatting ----------------------------------------------------------------------------


def _g(v: Any, fmt: str = ".4g") -> str:
    """A number of results.json (None where it was not finite) as a cell: ``-`` for none."""
    if v is None or isinstance(v, bool):
        return "-" if v is None else str(v)
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return format(x, fmt) if math.isfinite(x) else "-"


def _verdict(word: Any) -> Markup:
    """A verdict word as a coloured badge."""
    w = str(word) if word is not None else "not testable"
    return badge(w, _VERDICT_CLASS.get(w, "none"))


def _be(v: Any) -> str:
    """A be [N m s^3] in the paper's units [N mm s^3]."""
    return _g(None if v is None else float(v) * PAPER_BE_UNIT, ".5g")


def _p(text: str) -> str:
    return f"<p>{escape(text)}</p>"


def _verdict_line(label: str, word: Any, why: str = "") -> str:
    """A paragraph: the claim, its verdict, why."""
    return (f"<p><strong>Verdict</strong>, {escape(label)}: {_verdict(word)}"
            + (f" <span class='muted'>{escape(why)}</span>" if why else "") + "</p>")


# -- sections ------------------------------------------------------------------------------


def _summary(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Every verdict of the page in one table, each with the section it comes from."""
    rows: list[list[Any]] = []
    lin = (doc.get("responses") or {}).get("linear", {}).get("verdict", {})
    nl = (doc.get("responses") or {}).get("nonlinear", {})
    if lin:
        rows += [["Fig. 4", "more damping stabilizes the system", _verdict(lin.get("stabilizes"))],
                 ["Fig. 4", "more damping, larger early oscillations",
                  _verdict(lin.get("early_amplitude_rises"))]]
    if nl:
        rows += [["Figs. 5-6", "a stable limit cycle", _verdict(_lco_holds(nl))],
                 ["Figs. 5-6", "larger early pitch rate than the linear plants",
                  _verdict(nl.get("early_larger_than_linear"))]]
    if (doc.get("ic_sets") or {}).get("2"):
        rows.append(["Table 2", "the six most sensitive modal states are the paper's set 2",
                     _verdict(_set2_agrees(doc)[0])])
    ratio = (doc.get("table3") or {}).get("jn_ratio_set1_set2")
    if ratio is not None:
        rows.append(["Table 3", "estimating initial states (set 2) lowers J/N (paper: 7x)",
                     _verdict("holds" if ratio > 1 else "does not hold")])
    for claim, word in ((doc.get("verdict") or {}).get("overall") or {}).items():
        rows.append(["Table 4, maps", _CLAIMS.get(claim, claim), _verdict(word)])
    for where, aids in (("aids", doc.get("aids")),
                        ("aids, x0 known", (doc.get("known_x0") or {}).get("aids"))):
        target = (aids or {}).get("target") or {}
        if target.get("met") is not None:
            rows.append([where, "the globalization target",
                         _verdict("met" if target["met"] else "not met")])
    for key, label in _history_claims(doc.get("histories") or {}):
        rows.append(["Figs. 9-10", label, _verdict(key)])
    if not rows:
        return []
    return [heading("Verdicts"), "<p>Whether the paper's findings hold on our model, "
            "computed from the measured runs; each is explained in its section.</p>",
            table(["where", "the paper's finding", "on our model"], rows, left=(0, 1))]


def _set2_agrees(doc: Mapping[str, Any]) -> tuple[str, str]:
    """Whether our set 2 (the six modal states of largest sup norm) is the paper's, and why."""
    ours = list((doc.get("ic_sets") or {}).get("2") or [])
    paper = list(PAPER_TABLE3["2"]["states"])
    common = [nm for nm in ours if nm in paper]
    word = ("holds" if sorted(ours) == sorted(paper) else "partly" if common
            else "does not hold")
    return word, (f"{len(common)} of the paper's {len(paper)} in ours: ours "
                  f"{', '.join(ours) or 'none'}; the paper's {', '.join(paper)}")


def _lco_holds(nl: Mapping[str, Any]) -> str:
    """The limit cycle is stable when its amplitude keeps within 25 % from quarter to quarter."""
    mid, late = nl.get("rotation_amplitude_third_quarter"), nl.get(
        "rotation_amplitude_last_quarter")
    if not mid or late is None:
        return "not testable"
    return "holds" if 0.8 <= late / mid <= 1.25 else "does not hold"


def _history_claims(hist: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The verdicts on Figs. 9-10 from the starts the study picked (:mod:`.histories`)."""
    out = []
    f9, f10 = hist.get("fig9_history_correct.png"), hist.get("fig10_history_other.png")
    if f9:
        out.append(("holds" if f9.get("why") == "every method converges to the correct "
                    "solution" else "does not hold",
                    "a start from which every method reaches the correct solution"))
    if f10:
        out.append(("holds" if "another solution" in str(f10.get("why")) else "does not hold",
                    "a start from which methods converge to another solution"))
    return out


def _settings(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    s = doc.get("settings") or {}
    rows = [[k, ", ".join(_g(x, "g") for x in v) if isinstance(v, list) else _g(v, "g")]
            for k, v in s.items()]
    out = [heading("Settings"), table(["setting", "value"], rows, left=(0, 1))]
    if doc.get("runs_read_back"):
        out.append(_p(f"{doc['runs_read_back']} estimations were read back from an "
                      "interrupted run (lftid demo --resume)."))
    return out


def _model(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """The model, Table 1 (the modes) and the flutter point, each beside the paper's."""
    m = doc.get("model") or {}
    truth = m.get("truth") or {}
    out = [heading("The model and Table 1"),
           _p(f"{m.get('n_states', '?')} states, V = {_g(m.get('V'), 'g')} m/s. True "
              f"parameters: th1 = {_g(truth.get('th1'), '.5g')}, th2 = "
              f"{_g(truth.get('th2'), '.5g')} [1/s^2], be = {_g(truth.get('be'), 'g')} N m s^3 "
              f"= {_be(truth.get('be'))} N mm s^3 (the paper: -3.4548e4, -5.4927e4, 10 in "
              f"N mm s^3). Lock number of the hinge damper: {_g(m.get('lock_number'), '.3g')}.")]
    modes = doc.get("table1") or []
    if modes:
        out.append("<h3>Table 1: the modes</h3>")
        out.append(table(["mode", "ours [Hz]", "ours", "paper"],
                         [[r.get("mode"), _g(r.get("frequency_hz"), ".2f"),
                           r.get("description", ""), r.get("paper_description", "")]
                          for r in modes], left=(2, 3)))
    fl = doc.get("flutter") or {}
    if fl:
        paper = fl.get("paper") or PAPER_FLUTTER
        rows = [[label, _g(fl[k].get("speed"), ".2f"), _g(fl[k].get("frequency_hz"), ".2f"),
                 cell(fl[k].get("mode"))] for k, label in
                (("pk", "ours: p-k, exact strip theory"),
                 ("state_space", "ours: eigenvalues of the model (RFA)")) if k in fl]
        rows.append(["the paper", _g(paper.get("speed"), "g"), _g(paper.get("frequency_hz"),
                                                                     "g"), ""])
        out += ["<h3>Open-loop flutter (Mach 0, sea level)</h3>",
                table(["", "speed [m/s]", "frequency [Hz]", "mode"], rows, left=(0,),
                      row_class=[None] * (len(rows) - 1) + ["paper"])]
        pk = (fl.get("pk") or {}).get("speed")
        if pk is not None and paper.get("speed"):
            off = abs(pk / paper["speed"] - 1.0)
            out.append(_verdict_line("flutter speed near the paper's (within 10 %)",
                                     "holds" if off <= 0.1 else "does not hold",
                                     f"p-k {pk:.2f} m/s against {paper['speed']:g} m/s, "
                                     f"{100 * off:.0f} % apart"))
    return out


def _responses(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Figs. 4-6: the linear dampers, the limit cycle and its amplitude against be."""
    res = doc.get("responses") or {}
    if not res:
        return []
    lin, nl, lco = res.get("linear") or {}, res.get("nonlinear") or {}, res.get("lco") or {}
    out = [heading("Responses (the paper's Figs. 4-6)")]
    if lin:
        out.append(_p(f"Linear damping q = be p: the plant is stable for be above "
                      f"{_g(lin.get('critical_be'), '.3g')} N m s."))
        out.append(table(["be [N m s]", "growth rate [1/s]", "frequency [Hz]",
                          "max abs(q) [rad/s]", "max abs(q), 0-0.05 s [rad/s]"],
                         [[_g(r.get("be"), "g"), _g(r.get("growth"), "+.4g"),
                           _g(r.get("frequency_hz")), _g(r.get("max_abs_q")),
                           _g(r.get("early_max_abs_q"))] for r in lin.get("runs", [])]))
        out.append(fig("fig4_linear_damping.png", "Fig. 4"))
        v = lin.get("verdict") or {}
        out.append(_verdict_line("increase of the damping coefficient stabilizes the system",
                                 v.get("stabilizes")))
        out.append(_verdict_line("the rise of be increases the early oscillation amplitude",
                                 v.get("early_amplitude_rises")))
    if nl:
        mid, late = (nl.get("rotation_amplitude_third_quarter"),
                     nl.get("rotation_amplitude_last_quarter"))
        out.append(_p(f"Nonlinear plant, {_g(nl.get('duration'), 'g')} s from rest: the "
                      f"aileron rotation oscillates at {_g(nl.get('frequency_hz'))} Hz, "
                      f"amplitude {_g(mid, '.3g')} rad in the third quarter of the record and "
                      f"{_g(late, '.3g')} rad in the last."))
        out += [fig("fig5_pitch_rate.png", "Fig. 5"), fig("fig6_aileron_rotation.png", "Fig. 6")]
        out.append(_verdict_line("a stable limit cycle", _lco_holds(nl),
                                 "amplitude ratio of the last quarter to the third within "
                                 "0.8-1.25"))
        out.append(_verdict_line("greater early pitch-rate oscillations than the linear "
                                 "system", nl.get("early_larger_than_linear"),
                                 f"largest pitch rate in the first 0.05 s "
                                 f"{_g(nl.get('early_max_abs_q'), '.3g')} rad/s"))
    if lco.get("rows"):
        out.append("<h3>The limit cycle against be</h3>")
        out.append(table(["be [N mm s^3]", "frequency [Hz]", "rotation amplitude [deg]",
                          "harmonic balance [deg]", "hinge rate amplitude [rad/s]",
                          "pitch-rate amplitude [rad/s]"],
                         [[_g(r.get("be_paper_units"), "g"), _g(r.get("frequency_hz")),
                           _g(_deg(r.get("rotation_amplitude")), ".3g"),
                           _g(_deg(r.get("rotation_amplitude_harmonic_balance")), ".3g"),
                           _g(r.get("hinge_rate_amplitude"), ".3g"),
                           _g(r.get("pitch_rate_amplitude"), ".3g")] for r in lco["rows"]]))
        out.append(_p(f"Slope of log amplitude on log be: {_g(lco.get('log_slope'), '.3f')} "
                      "(harmonic balance: -0.5). The paper shows the cycle at one be only."))
    return out


def _deg(rad: Any) -> float | None:
    return None if rad is None else math.degrees(float(rad))


def _data(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    d = doc.get("data") or {}
    if not d:
        return []
    ms, paper = d.get("mean_square"), d.get("paper_mean_square", PAPER_MEAN_SQUARE)
    return [heading("Data (the paper's Figs. 7-8)"),
            _p(f"Pitch rate, 0-{_g(d.get('duration'), 'g')} s, {d.get('n_samples', '?')} "
               f"samples; initial actuator deflection "
               f"{_g(d.get('actuator_deflection_at_t0_deg'), '.3g')} deg (the paper: about "
               "0.12 deg)."),
            table(["", "mean square of the pitch rate [s^-2]"],
                  [["ours", _g(ms, ".5g")], ["the paper", _g(paper, ".5g")]], left=(0,),
                  row_class=[None, "paper"]),
            fig("fig7_data.png", "Fig. 7"), fig("fig8_data_aileron.png", "Fig. 8")]


def _table2(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Table 2, ranked, ours beside the paper's; the parameter rows in both forms."""
    t2 = doc.get("table2") or {}
    if not t2:
        return []
    ours, paper = t2.get("ranked") or [], t2.get("paper") or []
    zero = set(t2.get("unobservable") or [])
    rows = []
    for k in range(max(len(ours), len(paper))):
        o = ours[k] if k < len(ours) else {}
        p = paper[k] if k < len(paper) else {}
        name = o.get("component", "") + (" (zero)" if o.get("component") in zero else "")
        rows.append([k + 1, name, _g(o.get("sup_norm"), ".3e"), p.get("component", ""),
                     _g(p.get("sup_norm"), ".3e")])
    g = t2.get("guess") or {}
    out = [heading("Table 2: sensitivities at the initial guesses"),
           _p(f"sup |dy/dz0| per component of z0 = [x0; th; be] at th1 = "
              f"{_g(g.get('th1'), '.5g')}, th2 = {_g(g.get('th2'), '.5g')}, be0 = "
              f"{_g(g.get('be'), 'g')} N m s^3, x0 = 0, per unit of each component; the "
              "paper's ranking beside ours (its model is another aircraft)."),
           table(["rank", "ours: component", "sup norm", "paper: component", "sup norm"],
                 rows, left=(1, 3)),
           fig("table2_sensitivity.png", "Table 2")]
    forms = t2.get("parameter_forms") or {}
    if forms.get("rows"):
        words = {"per_unit": "per unit", "per_relative": "per relative change (dy/d ln z)"}
        dist = forms.get("log10_max_ratio") or {}
        out += ["<h3>The parameter rows per unit and per relative change</h3>",
                table(["parameter", "guess", "sup |dy/dz| per unit",
                       "sup |dy/d ln z| = |z| sup |dy/dz|", "paper"],
                      [[r.get("parameter"), _g(r.get("guess"), ".5g"),
                        _g(r.get("per_unit"), ".3e"), _g(r.get("per_relative"), ".3e"),
                        _g(r.get("paper"), ".3e")] for r in forms["rows"]], left=(0,)),
                _p(f"The paper's th rows fit ours {words.get(forms.get('paper_form'), '?')}: "
                   "within a factor " + ", ".join(f"{_g(10 ** v, '.3g')} {words.get(k, k)}"
                                                  for k, v in dist.items() if v is not None)
                   + ". Ranked among all components with the parameter rows in that form: "
                   + ", ".join(f"{nm} {r} (the paper: {forms.get('paper_ranks', {}).get(nm)})"
                               for nm, r in (forms.get("ranks") or {}).items()) + ".")]
    sets = doc.get("ic_sets") or {}
    if sets:
        out += ["<h3>The initial-condition sets of Table 3</h3>",
                table(["set", "estimated initial states"],
                      [[k, ", ".join(v) or "none"] for k, v in sets.items()], left=(0, 1))]
        word, why = _set2_agrees(doc)
        out.append(_verdict_line("the six modal states of largest sup norm (set 2) are the "
                                 "paper's", word, why))
        choice = doc.get("set3_choice") or {}
        if choice.get("text"):
            out.append(_p("Set 3: " + str(choice["text"])))
    return out


def _table3(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Table 3: each set's correct solution, J/N and Rcond, the paper's row under ours."""
    t3 = doc.get("table3") or {}
    sets = t3.get("sets") or {}
    if not sets:
        return []
    paper = t3.get("paper") or {}
    ms = (doc.get("data") or {}).get("mean_square")
    rows, cls = [], []
    for key, s in sets.items():
        run = s.get("from_paper_guesses") or {}
        rows.append([f"{key} (ours)", ", ".join(s.get("states") or []) or "none",
                     _g(s.get("th1"), ".5g"), _g(s.get("th2"), ".5g"), _be(s.get("be")),
                     _g(s.get("J/N"), ".4e"), _g(s.get("J/N_relative"), ".3e"),
                     _g(s.get("rcond_V1"), ".3e"),
                     f"{run.get('status', '')} ({run.get('steps', '')})"])
        cls.append(None)
        p = paper.get(key)
        if p:
            rows.append([f"{key} (paper)", ", ".join(p.get("states") or []) or "none",
                         _g(p.get("th1"), ".5g"), _g(p.get("th2"), ".5g"),
                         _g(p.get("be"), ".5g"), _g(p.get("J/N"), ".4e"),
                         _g(p["J/N"] / PAPER_MEAN_SQUARE if p.get("J/N") is not None
                            else None, ".3e"), _g(p.get("rcond"), ".3e"), ""])
            cls.append("paper")
    ratio = t3.get("jn_ratio_set1_set2")
    out = [heading("Table 3: estimated initial conditions"),
           _p("Each set's correct solution (reached from the true parameters, Kogan, tol 1e-8) "
              "and J/N of the re-simulated model; Rcond of V1: the first step's matrix at the "
              "guesses (1-norm, as the paper reports); the last column: the status (steps) of "
              "the plain Kogan run from the paper's guesses. be in N mm s^3"
              + (f"; mean square of our data {_g(ms, '.5g')} s^-2." if ms else ".")),
           table(["set", "estimated x0", "th1", "th2", "be", "J/N", "J/N / mean square",
                  "Rcond V1", "Kogan from the guesses"], rows, left=(0, 1, 8), row_class=cls),
           _verdict_line("estimating the initial states of set 2 lowers J/N",
                         "not testable" if ratio is None else
                         "holds" if ratio > 1 else "does not hold",
                         f"J/N of set 1 over set 2: {_g(ratio, '.3g')} (the paper: 7.0)")]
    warn = t3.get("auto_warning") or []
    if warn:
        out.append(_p("estimate_x0=\"auto\" at the guesses: " + "; ".join(map(str, warn))))
    return out


def _table4(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Table 4: steps to convergence on the paper's grid, ours under the paper's per method."""
    t4 = doc.get("table4") or {}
    grid = t4.get("paper_grid") or {}
    if not grid:
        return []
    be0 = grid.get("be0") or []
    head = ["method", *(_be(b) for b in be0)]
    rows, cls = [], []
    for mt in METHODS:
        rows.append([f"{_SHORT[mt]} (paper)", *_paper_cells(mt, be0)])
        cls.append("paper")
        rows.append([f"{_SHORT[mt]} (ours)", *grid.get("ours", {}).get(mt, [])])
        cls.append(None)
    correct = t4.get("correct_solution") or {}
    out = [heading("Table 4: steps to convergence"),
           _p("Initial-condition set 3, th = 1.5 th_true, x0 = 0; columns: the be guess in "
              "N mm s^3. Cells: steps to the correct solution; n* converged elsewhere "
              "(letters: which other solution); D diverged, M step limit, L stalled, S "
              "singular, F failed, E error. Steps are linear least-squares solves, as the "
              "paper counts them."),
           table(head, rows, left=(0,), row_class=cls)]
    if correct:
        out.append(_p("Correct solution (set 3, from the truth): " + ", ".join(
            f"{k} = {_g(v, '.6g')}" for k, v in correct.items()) + "."))
    start = t4.get("truth_start") or {}
    if start:
        out.append(table(["from the true parameters", *(_SHORT.get(m, m) for m in start)],
                         [["outcome", *(badge(v, "ok" if v == "truth" else "bad")
                                        for v in start.values())]], left=(0,)))
    claims = ((doc.get("verdict") or {}).get("paper_grid") or {}).get("claims") or {}
    for claim, word in claims.items():
        out.append(_verdict_line(f"on the paper's grid, {_CLAIMS.get(claim, claim)}", word))
    for name, line in (t4.get("lines") or {}).items():
        cells = line.get("cells") or {}
        out += [f"<h3>Finer be grid, th = {escape(_g(line.get('th'), 'g'))} th_true</h3>",
                table(["method", *(_be(b) for b in line.get("be0") or [])],
                      [[_SHORT.get(m, m), *c] for m, c in cells.items()], left=(0,)),
                fig(f"table4_{name}.png", f"Table 4, {name}")]
    out += _other_solutions(doc)
    return out


def _paper_cells(method: str, be0: Sequence[float]) -> list[str]:
    """The paper's Table 4 cells at our guesses ``be0`` [N m s^3] ("" where it has none).

    Matched by value in the paper's units, so that a study on part of the
    paper's grid still puts each of its cells under the right guess.
    """
    paper = dict(zip(PAPER_TABLE4["be0"], PAPER_TABLE4[method], strict=True))
    return [next((c for b, c in paper.items() if math.isclose(b, v * PAPER_BE_UNIT,
                                                              rel_tol=1e-6)), "")
            for v in be0]


def _other_solutions(doc: Mapping[str, Any]) -> list[str]:
    others = doc.get("other_solutions") or []
    if not others:
        return [_p("No run converged to another solution.")]
    out = ["<h3>Other solutions reached</h3>",
           table(["id", "th1", "th2", "be [N mm s^3]", "J/N", "runs"],
                 [[o.get("id"), _g(o["params"].get("th1"), ".5g"),
                   _g(o["params"].get("th2"), ".5g"), _be(o["params"].get("be")),
                   _g(o.get("J/N"), ".4e"), o.get("n_runs")] for o in others[:12]]
                 + [["the paper's", _g(PAPER_TABLE4["other_solution"]["th1"], ".5g"),
                     _g(PAPER_TABLE4["other_solution"]["th2"], ".5g"),
                     _g(PAPER_TABLE4["other_solution"]["be"], ".5g"),
                     _g(PAPER_TABLE4["other_solution"]["J/N"], ".4e"), ""]],
                 row_class=[None] * len(others[:12]) + ["paper"])]
    if len(others) > 12:
        out.append(_p(f"... and {len(others) - 12} more (results.json)."))
    check = doc.get("lower_solution_check")
    if check:
        out.append(_p(f"Solution {check.get('id')} fits the data better than the correct "
                      f"solution: re-simulated with DOP853 (rtol 1e-11), J/N = "
                      f"{_g(check.get('other'), '.4e')} against "
                      f"{_g(check.get('correct'), '.4e')}."))
    return out


def _aid_rows(aids: Mapping[str, Any]) -> str:
    """The aid comparison: each aid's share of starts reaching the truth per grid and method."""
    rows = []
    for d in aids.get("rows") or []:
        sp, kp = d.get("same_as_plain") or [0, 0], d.get("truth_kept") or [0, 0]
        rows.append([d.get("grid"), d.get("aid"), _SHORT.get(d.get("method"), d.get("method")),
                     f"{d.get('truth')}/{d.get('n')}", _g(d.get("fraction_truth"), ".2f"),
                     d.get("elsewhere"), _g(d.get("median_steps"), "g"),
                     _g(d.get("median_simulations"), "g"),
                     f"{sp[0]}/{sp[1]}" if sp[1] else "-", f"{kp[0]}/{kp[1]}" if kp[1] else "-",
                     _g(d.get("mean_wall_time"), ".2f")])
    return table(["grid", "aid", "method", "to truth", "fraction", "elsewhere", "median steps",
                  "median re-sims", "same as plain", "truth kept", "s/run"], rows, left=(0, 1))


def _aid_section(aids: Mapping[str, Any], fig: _Figures, prefix: str) -> list[str]:
    """An aid table, its best aid and target, the coarse maps and the maps of the best aid."""
    best = aids.get("best")
    target = aids.get("target") or {}
    out = [_aid_rows(aids),
           _p(f"Best aid (largest share reaching the truth on the be line and the coarse map, "
              f"then fewer re-simulations): {best or 'none run'}.")]
    if target.get("met") is not None:
        out.append(_verdict_line("the globalization target", "met" if target["met"]
                                 else "not met", str(target.get("text", ""))))
    out.append(fig(f"{prefix}maps_aids_coarse.png", "every aid on the coarse map"))
    for aid in ("plain",) + ((best,) if best else ()):
        out.append(fig(f"{prefix}map_{_slug(aid)}.png", f"map, {aid}"))
    return out


def _aids(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    aids = doc.get("aids") or {}
    if not aids:
        return []
    return [heading("Globalization aids and maps of the convergence region"),
            _p("Green: converged to the correct solution (the number: steps); orange: "
               "converged elsewhere; grey: diverged. +: the truth; x: the paper's guess. "
               "\"same as plain\": of the starts where the plain procedure converged, those "
               "where the aided run reached the same solution; \"truth kept\": of the starts "
               "where the plain procedure reached the truth, those where the aided run did."),
            *_aid_section(aids, fig, "")]


def _known_x0(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    k = doc.get("known_x0") or {}
    if not k:
        return []
    return [heading("Globalization aids with the initial state known"),
            _p(str(k.get("description", ""))), *_aid_section(k.get("aids") or {}, fig,
                                                              "known_x0_")]


def _histories(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    hist = doc.get("histories") or {}
    if not hist:
        return []
    out = [heading("Iteration histories (the paper's Figs. 9-10)")]
    for name, h in hist.items():
        if not isinstance(h, Mapping):
            continue
        runs = h.get("runs") or {}
        out.append(_p(f"Start th = {_g(h.get('th'), '.3g')} th_true, be0 = "
                      f"{_be(h.get('be0'))} N mm s^3 ({h.get('why', '')}): " + "; ".join(
                          f"{_SHORT.get(m, m)} {r.get('status')} in {r.get('steps')} steps"
                          for m, r in runs.items()) + "."))
        out.append(fig(name, name))
    for word, label in _history_claims(hist):
        out.append(_verdict_line(label, word))
    return out


def _conclusions(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    """Section 10: each claim on each set of starts, and the medians behind the cost claims."""
    v = doc.get("verdict") or {}
    sets = [k for k in _SETS if k in v]
    if not sets:
        return []
    rows = [[_CLAIMS.get(c, c), *(_verdict(v[k]["claims"].get(c)) for k in sets),
             _verdict((v.get("overall") or {}).get(c))] for c in _CLAIMS]
    out = [heading("The paper's conclusions, tested"),
           _p("Measured on the plain procedures, per set of starts (\"not testable\": no run "
              "of the methods compared reached the correct solution there; \"equal\": the "
              "same count or median; \"mixed\": the sets disagree)."),
           table(["claim", *(_SETS[k] for k in sets), "overall"], rows, left=(0,))]
    counts = []
    for k in sets:
        c = v[k].get("comparison") or {}
        t = c.get("truth") or {}
        counts.append([_SETS[k], c.get("n"), *(t.get(m) for m in METHODS)])
    out.append(table(["starts", "n", *(f"{_SHORT[m]} to the truth" for m in METHODS)], counts,
                     left=(0,)))
    by = []
    for k in sets:
        for count, cc in (v[k].get("by_count") or {}).items():
            med = (cc.get("comparison") or {}).get("steps") or {}
            meds = "; ".join(f"{_SHORT[a]} {_g(d.get(a), '.3g')} vs {_SHORT[b]} "
                             f"{_g(d.get(b), '.3g')} (n = {d['n']})"
                             for key, a, b in (("th_vs_ql2", "tangent-hyperbolas", "ql2"),
                                               ("kogan_vs_ql2", "kogan", "ql2"),
                                               ("kogan_vs_th", "kogan", "tangent-hyperbolas"))
                             if (d := med.get(key) or {}).get("n"))
            claims = cc.get("claims") or {}
            by.append([_SETS[k], count, _verdict(claims.get("fewer_steps")),
                       _verdict(claims.get("kogan_fewer_steps_than_th")), meds or "-"])
    if by:
        out.append(details("the cost claims on each count (steps are the paper's)", table(
            ["starts", "count", "third order cheaper than QL2", "Kogan cheaper than TH",
             "medians"], by, left=(0, 1, 4))))
    return out


def _warnings(doc: Mapping[str, Any], fig: _Figures) -> list[str]:
    notes = [str(n) for n in doc.get("notes") or []]
    notes += [f"figure {n} is listed in results.json but missing from the folder"
              for n in fig.missing]
    if not notes:  # said, so that a reader does not wonder whether they were left out
        return [heading("Warnings"), _p("None: the study left no notes.")]
    return [heading("Warnings"),
            "<ul class='warnings'>" + "".join(f"<li>{escape(n)}</li>" for n in notes) + "</ul>"]


def _timings(doc: Mapping[str, Any]) -> list[str]:
    t = doc.get("timings") or {}
    if not t:
        return []
    return [heading("Timings"), table(["stage", "wall time [s]"],
                                      [[k, _g(v, ".1f")] for k, v in t.items()], left=(0,))]


def write_uav_page(folder: str | Path, doc: Mapping[str, Any],
                   out: str | Path | None = None) -> Path:
    """Write ``report.html`` of the study in ``folder`` (``doc``: its results.json) to ``out``.

    ``out`` defaults to the study folder; returns the page.
    """
    target = Path(out) if out is not None else Path(folder)
    return atomic_write_text(target / REPORT_FILE, render_uav_page(folder, doc, target))
