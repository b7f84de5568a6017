"""A result folder as one self-contained HTML page (``lftid report RESULT``).

The page has no external references: the figures are PNG images embedded as
base64 data, the style sheet is inline. It shows the status, the tables of
estimates, the figures of :mod:`lftid.report.plots` and the options and
resolved configuration that repeat the run. The skeleton, style and pieces are
:mod:`lftid.report.page`'s, shared with the study pages (:mod:`lftid.studies.pages`).
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.residuals import residual_autocorrelation
from ..analysis.sweep.maps import ConvergenceMap, legend
from ..io.atomic import atomic_write_text
from ..io.results import Result, load_result
from ..io.tomltext import to_toml
from . import plots
from .page import cell as _cell
from .page import details as _details
from .page import document
from .page import img as _img
from .page import num as _num
from .page import status_line as _status_line
from .page import table as _table

__all__ = ["REPORT_FILE", "render_report", "write_report"]

REPORT_FILE = "report.html"


def write_report(path: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """Write the HTML page of a result folder.

    Parameters
    ----------
    path : path-like
        The result folder (or its ``result.json``).
    out : path-like, optional
        Folder for ``report.html``; default: the result folder.

    Returns
    -------
    Path
        The page.

    Raises
    ------
    ResultError
        When the folder cannot be read.
    """
    result = load_result(path)
    folder = Path(out) if out is not None else result.path
    return atomic_write_text(folder / REPORT_FILE, render_report(result))


def render_report(result: Result) -> str:
    """The HTML text of the page for a loaded result."""
    doc = result.data
    cfg = result.config or {}
    title = cfg.get("name") or result.path.name
    body: list[str] = [f"<h1>lftid {html.escape(result.kind)}: {html.escape(str(title))}</h1>"]
    meta = [f"lftid {doc.get('lftid_version', '?')}", f"written {doc.get('created', '?')}",
            f"folder <code>{html.escape(str(result.path))}</code>"]
    body.append(f"<p class='muted'>{' &middot; '.join(meta)}</p>")
    if cfg.get("description"):
        body.append(f"<p>{html.escape(str(cfg['description']))}</p>")
    section: Callable[[Result], list[str]] = {
        "estimate": _estimate_section, "simulate": _simulate_section,
        "sweep": _sweep_section, "identifiability": _generic_section,
        "flutter": _generic_section}[result.kind]
    body += section(result)
    if result.records:
        body.append("<h2>Records</h2>")
        body.append(_table(["record", "samples", "t [s]", "inputs", "outputs"],
                           [[r.get("name", ""), r.get("n_samples", ""),
                             "{:g} to {:g}".format(*r.get("t_range", [np.nan, np.nan])),
                             ", ".join(_with_units(r.get("inputs", []), r.get("units", {}))),
                             ", ".join(_with_units(r.get("outputs", []), r.get("units", {})))]
                            for r in result.records], left=(0, 3, 4)))
    if cfg:
        body.append("<h2>Configuration</h2>")
        again = f"lftid {result.kind} {result.path / 'config.toml'}" + (
            " --out NEW_FOLDER" if result.kind == "sweep" else "")
        body.append("<p>The resolved configuration (defaults filled in, paths absolute); "
                    f"<code>{html.escape(again)}</code> repeats the run.</p>")
        body.append(_details("configuration", f"<pre>{html.escape(_to_toml(cfg))}</pre>"))
    return document(f"lftid {result.kind}: {title}", body)


# -- sections ------------------------------------------------------------------------------


def _estimate_section(result: Result) -> list[str]:
    est = result.data["estimate"]
    out = [_status_line(est.get("status", "?"), est.get("message", ""))]
    out.append(_table(["method", "steps", "iterations", "J/N initial", "J/N final",
                       "samples"],
                      [[est["method"], est["n_steps"], est["n_iterations"],
                        _num(est["cost_initial"]), _num(est["cost"]), est["n_samples"]]]))
    if est.get("det_r") is not None and np.isfinite(est.get("det_r") or np.nan):
        out.append(f"<p>Maximum-likelihood weighting: det(R) = {_num(est['det_r'])}</p>")
    out.append("<h2>Estimates</h2>")
    free = set(est["free_parameters"])
    se = est.get("standard_errors") or {}
    units = _model_units(result.config)
    rows = [[_with_units([k], units)[0], _num(est["guess"].get(k)), _num(v),
             _num(se.get(k)) if k in free else "", _relative(se.get(k), v) if k in free else "",
             "estimated" if k in free else "fixed"]
            for k, v in est["params"].items()]
    out.append(_table(["parameter", "guess", "estimate", "std. error", "rel.", ""], rows,
                      left=(0, 5)))
    xrows = []
    for r, names in enumerate(est["free_states"]):
        for nm in names:
            i = est["state_names"].index(nm)
            v = est["x0"][r][i]
            s = se.get(f"x0[{r}].{nm}")
            xrows.append([r, nm, _num(v), _num(s), _relative(s, v)])
    if xrows:
        out.append("<h3>Estimated initial states</h3>")
        out.append(_table(["record", "state", "estimate", "std. error", "rel."], xrows,
                          left=(1,)))
    out += _process_noise(est)
    out += _uncertainty(est)
    notes = list(est.get("flags") or []) + list(est.get("warnings") or [])
    if notes:
        out.append("<ul>" + "".join(f"<li>{html.escape(str(n))}</li>" for n in notes)
                   + "</ul>")
    out.append("<h2>Fit</h2>")
    out += _record_figures(result, est["output_names"], fitted_label="model")
    arrays = result.arrays
    if "history/params" in arrays:
        out.append("<h2>Convergence</h2>")
        names = [str(n) for n in arrays["history/param_names"]]
        out.append(_img(plots.plot_parameter_history(arrays["history/params"], names,
                                                     free=est["free_parameters"]),
                        "parameters per step"))
        out.append(_img(plots.plot_cost_history(arrays["history/cost"]), "cost per step"))
    hist = est.get("history", [])
    if hist:
        out.append(_details("steps", _table(
            ["step", "iteration", "stage", "J/N (linear)", "Rcond", "Rcond (scaled)", "time [s]"],
            [[h["step"], h["iteration"], h["stage"], _num(h["cost"]), _num(h["rcond"]),
              _num(h["rcond_scaled"]), f"{h['time']:.3f}"] for h in hist])))
    out.append(_details("estimation options",
                        f"<pre>{html.escape(json.dumps(est.get('options', {}), indent=1))}"
                        "</pre>"))
    return out


def _process_noise(est: Mapping[str, Any]) -> list[str]:
    """The filter error method's own results: ``F``, the innovation covariance, the gain."""
    F = est.get("process_noise") or {}
    if not F:
        return []
    se = est.get("standard_errors") or {}
    outs, states = list(est["output_names"]), list(est["state_names"])
    gain = (est.get("options") or {}).get("gain", "steady")
    extended = gain in ("extended", "second-order")
    rows = dict(F)
    R = np.asarray(est.get("noise_covariance") or [], dtype=float)
    if extended and R.shape == (len(outs), len(outs)):  # its variances are unknowns too
        rows.update({f"R[{o}]": float(R[i, i]) for i, o in enumerate(outs)})
    out = ["<h2>Process noise (filter error method)</h2>",
           "<p>The residuals are the innovations of the "
           + ((("second-order filter (an extended Kalman filter whose prediction keeps the "
                "second-order mean term)" if gain == "second-order" else
                "extended Kalman filter") + " (a gain and an innovation covariance at every "
               "sample; <code>R</code> is the measurement-noise covariance)") if extended
              else "steady-state filter")
           + ". An entry of <code>F</code> with no standard error was set to 0: the data show "
           "no process noise there.</p>",
           _table(["entry", "estimate", "std. error", "rel."],
                  [[k, _num(v), _num(se.get(k)), _relative(se.get(k), v) if k in se else ""]
                   for k, v in rows.items()], left=(0,))]
    if R.shape == (len(outs), len(outs)):
        out.append("<h3>" + ("Measurement-noise" if extended else "Innovation")
                   + " covariance R</h3>")
        out.append(_table(["", *outs], [[o, *(_num(v) for v in row)]
                                        for o, row in zip(outs, R, strict=True)], left=(0,)))
    K = np.asarray(est.get("gain") or [], dtype=float)
    if K.shape == (len(states), len(outs)):
        out.append("<h3>" + ("Mean gain K over the record" if extended else
                             "Steady-state gain K") + " (state per output)</h3>")
        out.append(_table(["", *outs], [[x, *(_num(v) for v in row)]
                                        for x, row in zip(states, K, strict=True)], left=(0,)))
    return out


#: Pairs of estimates at least this correlated are listed under the matrix.
STRONG_CORRELATION = 0.9


def _uncertainty(est: Mapping[str, Any]) -> list[str]:
    """The estimates' 95 % intervals, their correlation matrix and its strong pairs."""
    labels = list(est.get("labels") or [])
    se = est.get("standard_errors") or {}
    if not labels or not all(k in se for k in labels):
        return []
    values, guesses = [], []
    for k in labels:
        if k.startswith("x0[") and "]." in k:
            r, nm = int(k[3:k.index("]")]), k[k.index("].") + 2:]
            values.append(_float(est["x0"][r][est["state_names"].index(nm)]))
            guesses.append(np.nan)
        else:
            values.append(_float(est["params"].get(k)))
            guesses.append(_float(est["guess"].get(k)))
    std = [_float(se[k]) for k in labels]
    if not np.all(np.isfinite(std)):
        return ["<h2>Uncertainty</h2>", "<p>The Cramer-Rao bounds could not be formed: the "
                "information matrix is singular (see the notes below).</p>"]
    out = ["<h2>Uncertainty</h2>",
           "<p>Cramer-Rao standard errors; an interval that reaches 0 is a parameter the "
           "data do not distinguish from zero.</p>",
           _img(plots.plot_parameter_intervals(labels, values, std, guesses=guesses),
                "95 % intervals of the estimates")]
    rho = np.asarray(est.get("correlation") or [], dtype=float)
    if len(labels) >= 2 and rho.shape == (len(labels), len(labels)):
        out.append(_img(plots.plot_correlation(rho, labels, threshold=STRONG_CORRELATION),
                        "correlation of the estimates"))
        pairs = [(labels[i], labels[j], rho[i, j]) for i in range(len(labels))
                 for j in range(i) if abs(rho[i, j]) >= STRONG_CORRELATION]
        if pairs:
            out.append(_table(["first", "second", "correlation"],
                              [[a, b, f"{v:+.3f}"] for a, b, v in
                               sorted(pairs, key=lambda p: -abs(p[2]))], left=(0, 1)))
        else:
            out.append(f"<p>No pair of estimates is correlated beyond "
                       f"|rho| = {STRONG_CORRELATION:g}.</p>")
    return out


def _simulate_section(result: Result) -> list[str]:
    sim = result.data["simulate"]
    ok = bool(sim.get("success"))
    msgs = "; ".join(r.get("message", "") for r in sim.get("runs", []))
    out = [_status_line("success" if ok else "failed", msgs)]
    names = sim["runs"][0]["output_names"] if sim.get("runs") else []
    out.append("<h2>Simulated outputs</h2>")
    out += _record_figures(result, names, fitted_label="simulated")
    if sim.get("files"):
        out.append("<p>Simulated records: " + ", ".join(
            f"<code>{html.escape(f)}</code>" for f in sim["files"]) + "</p>")
    return out


def _sweep_section(result: Result) -> list[str]:
    sw = result.data["sweep"]
    n, nc = sw["n_runs"], sw["n_converged"]
    cls = "ok" if nc == n else ("warn" if nc else "bad")
    out = [f"<p><span class='status {cls}'>{nc} of {n} runs converged</span></p>"]
    axes = sw.get("axes", {})
    if axes:
        out.append(_table(["varied", "values"],
                          [[k, ", ".join(_fmt(v) for v in vals)] for k, vals in axes.items()],
                          left=(0, 1)))
    cmap = ConvergenceMap.from_dict(sw["map"])
    out.append("<h2>Convergence map</h2>")
    out.append(f"<p class='muted'>{html.escape(legend().capitalize())}.</p>")
    out.append(_img(plots.plot_convergence_map(cmap)))
    head = [cmap.row_key or ""] + [_fmt(c) for c in cmap.cols]
    rows_html = []
    for i, rv in enumerate(cmap.rows):
        cells = [f"<th class='l'>{html.escape(_fmt(rv))}</th>"]
        for j in range(len(cmap.cols)):
            conv = np.isfinite(cmap.steps[i, j])
            cells.append(f"<td class='map {'conv' if conv else 'fail'}'>"
                         f"{html.escape(cmap.cell_text(i, j))}</td>")
        rows_html.append("<tr>" + "".join(cells) + "</tr>")
    out.append(f"<table><tr>{''.join(f'<th>{html.escape(h)}</th>' for h in head)}</tr>"
               + "".join(rows_html) + f"</table><p class='muted'>columns: "
               f"{html.escape(cmap.col_key)}</p>")
    table = sw.get("table", [])
    if table:
        keys = [k for k in table[0] if k not in ("error",)]
        out.append("<h2>Runs</h2>")
        out.append(_table(keys, [[_cell(r.get(k)) for k in keys] for r in table],
                          left=tuple(i for i, k in enumerate(keys) if k == "status")))
        errors = [r for r in table if r.get("error")]
        if errors:
            out.append(_details("errors", _table(["run", "error"],
                                                 [[r["index"], r["error"]] for r in errors],
                                                 left=(1,))))
    return out


def _generic_section(result: Result) -> list[str]:
    """Identifiability and flutter results: a ranking chart and tables where the data
    has them, and the payload itself."""
    payload = result.data[result.kind]
    out: list[str] = []
    arr = result.arrays
    if result.kind == "flutter" and all(k in arr for k in ("speeds", "damping", "frequency")):
        found = bool(payload.get("found"))
        out.append(_status_line("flutter found" if found else "no flutter",
                                str(payload.get("message", "")), "bad" if found else "ok"))
        out.append(_table(["flutter speed [m/s]", "frequency [Hz]", "branch", "method",
                           "rho [kg/m^3]"],
                          [[_num(payload.get("flutter_speed")),
                            _num(payload.get("flutter_frequency")),
                            _cell(payload.get("flutter_mode")), _cell(payload.get("method")),
                            _num(payload.get("rho"))]]))
        out.append(_img(plots.plot_flutter(
            arr["speeds"], arr["damping"], arr["frequency"],
            flutter_speed=_float(payload.get("flutter_speed")),
            flutter_frequency=_float(payload.get("flutter_frequency")))))
    ranking = _find_ranking(payload)
    if ranking is not None:
        names, values, label = ranking
        out.append("<h2>Ranking</h2>")
        out.append(_img(plots.plot_sensitivity(names, values, xlabel=label)))
    for key, value in (payload.items() if isinstance(payload, Mapping) else []):
        if isinstance(value, list) and value and all(isinstance(r, Mapping) for r in value):
            keys = list(value[0])
            out.append(f"<h2>{html.escape(str(key))}</h2>")
            out.append(_table(keys, [[_cell(r.get(k)) for k in keys] for r in value]))
    out.append(_details(result.kind, f"<pre>{html.escape(json.dumps(payload, indent=1))}"
                                     "</pre>"))
    return out


def _find_ranking(payload: Any) -> tuple[list[str], list[float], str] | None:
    """Parameter names and one number each, under common key names, if present."""
    if not isinstance(payload, Mapping):
        return None
    names = next((payload[k] for k in ("parameters", "names", "labels")
                  if isinstance(payload.get(k), list)), None)
    if not names:
        return None
    for k, label in (("sup_norms", "sup |dy/dz0|"), ("sensitivity", "sensitivity"),
                     ("sensitivities", "sensitivity"), ("norms", "norm"),
                     ("scores", "score")):
        v = payload.get(k)
        if isinstance(v, list) and len(v) == len(names) and \
                all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return [str(n) for n in names], [float(x) for x in v], label
    return None


# -- pieces --------------------------------------------------------------------------------


def _record_figures(result: Result, names: Sequence[str], fitted_label: str) -> list[str]:
    out = []
    for r, desc in enumerate(result.records):
        try:
            arr = result.record(r)
        except ValueError:
            continue
        units = desc.get("units", {})
        rname = desc.get("name", f"record {r}")
        if "fitted" in arr:
            out.append(f"<h3>{html.escape(str(rname))}</h3>")
            out.append(_img(plots.plot_fit(arr["t"], arr.get("measured"), arr["fitted"],
                                           names, units=units,
                                           title=f"measured and {fitted_label} outputs"),
                            f"measured and {fitted_label} outputs"))
        if "residuals" in arr:
            res = arr["residuals"]
            ok = np.isfinite(res)
            rms = [float(np.sqrt(np.mean(res[ok[:, j], j] ** 2))) if ok[:, j].any() else
                   float("nan") for j in range(res.shape[1])]
            out.append(_img(plots.plot_residuals(arr["t"], res, names, units=units,
                                                 title="residuals (measured - model)"),
                            "residuals"))
            acf = residual_autocorrelation(res)
            out.append(_img(plots.plot_residual_autocorrelation(
                acf, names, float(np.median(np.diff(arr["t"]))),
                title="residual autocorrelation (white: within the band)"),
                "residual autocorrelation"))
            outside = acf.fraction_outside()
            out.append(_table(["output", "RMS residual", "lags outside the white band"],
                              [[_with_units([n], units)[0], _num(v), f"{100 * f:.0f} %"]
                               for n, v, f in zip(names, rms, outside, strict=False)],
                              left=(0,)))
    return out


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _relative(se: Any, v: Any) -> str:
    try:
        return f"{100.0 * abs(float(se) / float(v)):.1f}%"
    except (TypeError, ValueError, ZeroDivisionError):
        return ""


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _with_units(names: Sequence[str], units: Mapping[str, str]) -> list[str]:
    return [f"{n} [{units[n]}]" if units.get(n) else str(n) for n in names]


def _model_units(cfg: Mapping[str, Any] | None) -> dict[str, str]:
    """The units the configured model declares (an LFT's [model] or [model.statespace])."""
    m = (cfg or {}).get("model") or {}
    return {**(m.get("units") or {}), **((m.get("statespace") or {}).get("units") or {})}


def _to_toml(cfg: Mapping[str, Any]) -> str:
    try:
        return to_toml(cfg)
    except TypeError:
        return json.dumps(cfg, indent=1)
