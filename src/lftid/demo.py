"""The built-in demonstrations.

``lftid demo`` (and ``make demo``) runs :func:`run_demo`: the paper's
section VI study on the generic UAV (:func:`lftid.studies.uav.run_study`).
``lftid demo --cubic`` runs :func:`run_cubic_demo`, the small cubic-damping
example identified with each method.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .cases.cubic_damper import (
    CUBIC_DAMPER_GUESS,
    CUBIC_DAMPER_TRUE,
    CUBIC_DAMPER_X0,
    cubic_damper,
    cubic_damper_record,
)
from .estimation import estimate
from .io.atomic import atomic_write_text
from .studies.pages import STUDY_FILE, write_study_page
from .studies.uav import run_study

__all__ = ["DEFAULT_REPORT", "run_cubic_demo", "run_demo"]

DEMO_METHODS = ("ql2", "tangent-hyperbolas", "kogan")

#: Report folder of :func:`run_demo` when none is given.
DEFAULT_REPORT = "lftid-report"


def run_demo(out: str | os.PathLike | None = None, quiet: bool = False, *, quick: bool = False,
             workers: int | None = None, resume: bool = False,
             progress: bool | None = None, complete: bool = False) -> dict[str, Any]:
    """The paper's numerical study (section VI) on the generic UAV.

    Parameters
    ----------
    out : path, optional
        Report folder (``report.md``, ``results.json``, figures); default
        :data:`DEFAULT_REPORT`.
    quiet : bool
        Print nothing (by default the tables are printed).
    quick : bool
        A much smaller study, for tests (well under a minute).
    workers : int, optional
        Dask workers of the sweeps (default two processes; 0: no Dask).
    resume : bool
        Continue an interrupted study in ``out``: its finished estimations
        are read back, not run again.
    progress : bool, optional
        Stages and sweep progress on stderr; None: unless ``quiet``.
    complete : bool
        The complete comparison of the aids (every aid, a 15 x 15 map).

    Returns
    -------
    dict
        The content of ``results.json`` (see :func:`~lftid.studies.uav.run_study`).
    """
    return run_study(DEFAULT_REPORT if out is None else out, quick=quick, quiet=quiet,
                     workers=workers, resume=resume, progress=progress, complete=complete)


def run_cubic_demo(out: str | os.PathLike | None = None, quiet: bool = False) -> dict:
    """Identify the cubic-damping oscillator with each method and print the table.

    Parameters
    ----------
    out : path, optional
        Folder for ``results.json`` (written atomically) and its page ``report.html``.
    quiet : bool
        Print nothing.

    Returns
    -------
    dict
        ``{method: Estimate.to_dict()}``.
    """
    model = cubic_damper()
    data = cubic_damper_record(noise=0.002, seed=1)
    results = {}
    for method in DEMO_METHODS:
        res = estimate(model, data, CUBIC_DAMPER_GUESS, x0=CUBIC_DAMPER_X0,
                       estimate_x0="all", method=method)
        results[method] = res
    if not quiet:
        print("lftid demo: cubic-damping oscillator, 201 samples, noise sd 0.002")
        print(f"{'parameter':<10}{'true':>10}{'initial':>10}"
              + "".join(f"{m:>20}" for m in DEMO_METHODS))
        for name in model.parameter_names:
            print(f"{name:<10}{CUBIC_DAMPER_TRUE[name]:>10.4g}{CUBIC_DAMPER_GUESS[name]:>10.4g}"
                  + "".join(f"{results[m].params[name]:>20.6g}" for m in DEMO_METHODS))
        print(f"{'steps':<30}" + "".join(f"{results[m].n_steps:>20d}" for m in DEMO_METHODS))
        print(f"{'J/N':<30}" + "".join(f"{results[m].cost:>20.4g}" for m in DEMO_METHODS))
        print(f"{'status':<30}" + "".join(f"{results[m].status:>20}" for m in DEMO_METHODS))
    payload = {m: r.to_dict() for m, r in results.items()}
    if out is not None:
        atomic_write_text(Path(out) / STUDY_FILE, json.dumps(payload, indent=1))
        write_study_page(out, doc=payload)
    return payload
