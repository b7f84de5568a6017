"""The HTML page of a study folder (what ``lftid demo`` writes), beside ``lftid report``'s.

A *study folder* holds the ``results.json`` of ``lftid demo`` (the paper's
study on the generic UAV, :mod:`lftid.studies.uav`, full or ``--quick``) or of
``lftid demo --cubic`` (the cubic-damping oscillator identified by each
method); a *result folder* holds the ``result.json`` of the other commands
(:mod:`lftid.io.results`). :func:`write_any_report` writes ``report.html`` for
either, :func:`study_kind` tells a study folder's kind. The pages share their
skeleton and style with the result pages (:mod:`lftid.report.page`) and are
built from ``results.json`` itself, not from ``report.md``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lftid.cases.cubic_damper import CUBIC_DAMPER_GUESS, CUBIC_DAMPER_TRUE
from lftid.estimation.result import Estimate
from lftid.io.atomic import atomic_write_text
from lftid.io.results import (
    KINDS,
    RESULT_FILE,
    ResultError,
    load_result,
    unfinished_sweep_hint,
)
from lftid.report import plots
from lftid.report.html import REPORT_FILE, write_report
from lftid.report.page import (
    badge,
    document,
    escape,
    img,
    num,
    source_line,
    status_line,
    table,
)

from .uav.page import render_uav_page

__all__ = ["STUDIES", "STUDY_FILE", "render_study_page", "study_kind", "write_any_report",
           "write_study_page"]

#: What ``lftid demo`` writes: the file a study folder is known by.
STUDY_FILE = "results.json"
#: The kinds of study folder: ``uav`` (``lftid demo``, ``--quick``) and ``cubic``.
STUDIES = ("uav", "cubic")
#: Keys every ``results.json`` of the UAV study has (:func:`lftid.studies.uav.run_study`).
_UAV_KEYS = ("model", "table2", "table3", "table4", "verdict", "settings")
_METHOD_NAMES = {"ql2": "QL2", "tangent-hyperbolas": "TH", "kogan": "Kogan"}


def study_kind(doc: Any) -> str | None:
    """``"uav"``, ``"cubic"`` or None: which study wrote the ``results.json`` content ``doc``."""
    if not isinstance(doc, Mapping) or not doc:
        return None
    if all(k in doc for k in _UAV_KEYS):
        return "uav"
    # the cubic demo's file is {method: Estimate.to_dict()}
    if all(k in _METHOD_NAMES and isinstance(v, Mapping) and v.get("schema") == "lftid.estimate"
           for k, v in doc.items()):
        return "cubic"
    return None


def load_study(path: str | os.PathLike) -> tuple[str, dict[str, Any]]:
    """The kind and the content of a study folder's ``results.json``.

    Raises
    ------
    ResultError
        When the file is missing, is not JSON, or is of no study this lftid writes.
    """
    file = Path(path) / STUDY_FILE
    try:
        doc = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultError(f"{path}: not a study folder (no {STUDY_FILE}).") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultError(f"{file}: not valid JSON: {exc}") from None
    except OSError as exc:
        raise ResultError(f"{file}: cannot read it: {exc}") from None
    kind = study_kind(doc)
    if kind is None:
        raise ResultError(f"{file}: not the results of `lftid demo` (neither the UAV study's, "
                          f"with {', '.join(_UAV_KEYS)}, nor the cubic demo's, one estimate "
                          f"per method).")
    return kind, doc


def write_study_page(path: str | os.PathLike, out: str | os.PathLike | None = None,
                     doc: Mapping[str, Any] | None = None) -> Path:
    """Write ``report.html`` of a study folder.

    Parameters
    ----------
    path : path-like
        The study folder (its ``results.json`` and figures).
    out : path-like, optional
        Folder for ``report.html``; default: the study folder.
    doc : mapping, optional
        The content of ``results.json``, when the caller has it (the study's
        last step); read from the folder otherwise.

    Returns
    -------
    Path
        The page.
    """
    folder = Path(path)
    if doc is None:
        _, doc = load_study(folder)
    target = Path(out) if out is not None else folder
    return atomic_write_text(target / REPORT_FILE, render_study_page(folder, doc, target))


def render_study_page(folder: str | os.PathLike, doc: Mapping[str, Any],
                      page_folder: str | os.PathLike | None = None) -> str:
    """The HTML text of a study folder's page.

    ``page_folder`` is where the page will be (the links to the folder's
    files are relative to it); default: the study folder.
    """
    folder = Path(folder)
    here = Path(page_folder) if page_folder is not None else folder
    kind = study_kind(doc)
    if kind == "uav":
        return render_uav_page(folder, doc, here)
    if kind == "cubic":
        return _cubic_page(folder, doc, here)
    raise ResultError(f"{folder}: not the results of `lftid demo`.")


def write_any_report(path: str | os.PathLike, out: str | os.PathLike | None = None
                     ) -> tuple[str, Path]:
    """Write ``report.html`` of a result folder or a study folder; returns (kind, page).

    The kind is a result's (:data:`lftid.io.results.KINDS`) or ``"study"``.

    Raises
    ------
    ResultError
        When ``path`` is neither; the message names the files looked for.
    """
    p = Path(path)
    folder = p.parent if p.is_file() else p
    if (p.is_file() and p.name != STUDY_FILE) or (folder / RESULT_FILE).is_file():
        res = load_result(p)
        return res.kind, write_report(res.path, out)
    if (folder / STUDY_FILE).is_file():
        return "study", write_study_page(folder, out)
    raise ResultError(
        f"{folder}: not a result folder: found neither {RESULT_FILE} (written by `lftid "
        f"{'`, `lftid '.join(KINDS)}`) nor {STUDY_FILE} (written by `lftid demo`)."
        + unfinished_sweep_hint(folder))


# -- the cubic demo ------------------------------------------------------------------------


def _cubic_page(folder: Path, doc: Mapping[str, Any], here: Path) -> str:
    """``lftid demo --cubic``: each method's estimates beside the truth and the guess."""
    runs = {m: Estimate.from_dict(d) for m, d in doc.items()}
    names = list(next(iter(runs.values())).params)
    ok = all(r.converged for r in runs.values())
    body = ["<h1>lftid demo --cubic: the cubic-damping oscillator</h1>",
            source_line(folder, here, (STUDY_FILE,)),
            "<p>The oscillator with a cubic damper (the built-in <code>cubic_damper</code> "
            "case) identified from its simulated record by each quasi-linearization "
            "procedure, from the same guess, the initial state estimated.</p>",
            status_line("converged" if ok else "not converged",
                        "every method" if ok else "a method did not converge",
                        "ok" if ok else "bad")]
    head = ["", "true", "guess", *(_METHOD_NAMES[m] for m in runs)]
    rows: list[list[Any]] = [[nm, num(CUBIC_DAMPER_TRUE.get(nm), ".6g"),
                              num(CUBIC_DAMPER_GUESS.get(nm), ".6g"),
                              *(num(r.params[nm], ".6g") for r in runs.values())]
                             for nm in names]
    rows += [["steps", "", "", *(r.n_steps for r in runs.values())],
             ["iterations", "", "", *(r.n_iterations for r in runs.values())],
             ["J/N", "", "", *(num(r.cost, ".4g") for r in runs.values())],
             ["status", "", "", *(badge(r.status, "ok" if r.converged else "bad")
                                  for r in runs.values())]]
    body += ["<h2>Estimates</h2>", table(head, rows, left=(0,))]
    body.append("<h2>Convergence</h2>")
    for m, r in runs.items():
        hist = r.parameter_history
        body.append(img(plots.plot_parameter_history(
            np.column_stack([hist[nm] for nm in names]), names,
            title=f"{_METHOD_NAMES[m]}: parameters per step, relative to the estimate"),
            f"{_METHOD_NAMES[m]} parameter history"))
    notes = [f"{_METHOD_NAMES[m]}: {w}" for m, r in runs.items()
             for w in [*(f.text for f in r.flags), *r.warnings]]
    if notes:
        body += ["<h2>Warnings</h2>", "<ul class='warnings'>"
                 + "".join(f"<li>{escape(n)}</li>" for n in notes) + "</ul>"]
    return document("lftid demo --cubic", body)
