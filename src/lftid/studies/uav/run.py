"""The study from start to end: :func:`run_study` and its sequence of stages."""

from __future__ import annotations

import os
import shutil
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from lftid.analysis.sweep import local_cluster
from lftid.io.lock import hold
from lftid.progress import format_duration, progress_mode

from .data import _data
from .histories import _histories
from .report import _clean, _write
from .responses import _responses
from .settings import StudySettings, _Protocol
from .state import _Study
from .sweeps import _known_x0_protocol, _sweeps
from .tables import _build, _table2, _table3
from .verdict import _verdict

#: The stages of the study in their order, as progress names them.
_STAGES = {
    "model": "model and flutter (Table 1)",
    "responses": "linear and limit-cycle responses (Figs. 4-6)",
    "data": "the identification data",
    "table2": "initial-state sensitivities (Table 2)",
    "table3": "initial-state sets (Table 3)",
    "table4_and_maps": "sweeps of the paper's protocol (Table 4, aids, maps)",
    "aids_known_x0": "sweeps with the initial state known",
    "histories": "iteration histories",
    "verdict": "the paper's conclusions",
}


def run_study(out: str | os.PathLike = "lftid-report", quick: bool = False, quiet: bool = False,
              workers: int | None = None, *, settings: StudySettings | None = None,
              resume: bool = False, progress: bool | None = None,
              complete: bool = False) -> dict[str, Any]:
    """Run the paper's section VI study on the generic UAV and write the report.

    Parameters
    ----------
    out : path-like
        Report folder: ``report.md``, ``results.json`` and the PNG figures.
    quick : bool
        A much smaller study (the paper's be grid only, a 3 x 3 map, one
        aid, short responses): for tests, well under a minute.
    quiet : bool
        Print nothing (by default the tables are printed as they are made).
    workers : int, optional
        Dask workers for the sweeps (default ``min(2, cpu_count)`` worker
        processes; 0 runs them in a plain loop here).
    settings : StudySettings, optional
        Overrides ``quick`` and ``complete``.
    resume : bool
        Continue an interrupted study in ``out``. Every sweep writes each
        finished estimation to ``out/sweeps/`` as it completes; with
        ``resume`` those are read back instead of run again (a sweep whose
        tasks differ, e.g. other settings, is refused). Without it an old
        ``out/sweeps/`` is cleared first. A finished study removes the
        folder: its results are in ``results.json``.

    Returns
    -------
    dict
        The content of ``results.json``: every table, each run's outcome,
        the aid comparison, the verdict on the paper's conclusions and the
        timings.

    Raises
    ------
    LockError
        When another process runs a study (or a sweep) into ``out``
        (:mod:`lftid.io.lock`).
    """
    if quick and complete:
        raise ValueError("`quick` and `complete` exclude each other.")
    # held for the whole study: a second study into `out` would clear its sweeps
    with hold(out) as lock:
        if lock.note:
            warnings.warn(f"lftid demo: {lock.note}", stacklevel=2)
        return _run(Path(out), quick, quiet, workers, settings, resume, progress, complete)


def _run(out: Path, quick: bool, quiet: bool, workers: int | None,
         settings: StudySettings | None, resume: bool, progress: bool | None,
         complete: bool) -> dict[str, Any]:
    """:func:`run_study` in its locked folder."""
    t_start = time.perf_counter()
    version = ("custom" if settings is not None else "quick" if quick else
               "complete" if complete else "standard")
    s = settings or (StudySettings.quick() if quick else
                     StudySettings.complete() if complete else StudySettings())
    st = _Study(out, s, quiet, resume=resume, progress=progress_mode(progress, quiet))
    st.out.mkdir(parents=True, exist_ok=True)
    if not resume:
        shutil.rmtree(st.sweeps, ignore_errors=True)
    st.say(f"lftid demo: the paper's section VI study on the generic UAV "
           f"({version} version) -> {st.out}")

    stages = list(_STAGES) if s.known_x0 else [k for k in _STAGES if k != "aids_known_x0"]

    def stage(name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        k = stages.index(name) + 1
        st.note_progress(f"[{k}/{len(stages)}] {_STAGES[name]} ...")
        res = fn()
        st.timings[name] = round(time.perf_counter() - t0, 3)
        st.note_progress(f"[{k}/{len(stages)}] {_STAGES[name]}: done in "
                         f"{format_duration(st.timings[name])} (study so far "
                         f"{format_duration(time.perf_counter() - t_start)})")
        return res

    stage("model", lambda: _build(st))
    stage("responses", lambda: _responses(st))
    stage("data", lambda: _data(st))
    sets = stage("table2", lambda: _table2(st))
    correct = stage("table3", lambda: _table3(st, sets))
    paper = _Protocol("", "IC set 3 from x0 = 0", tuple(sets["3"]), None, correct,
                      "IC set 3 from x0 = 0: the paper's protocol", s.aids)
    with local_cluster(workers, st.notes) as scheduler:
        outcomes = stage("table4_and_maps", lambda: _sweeps(st, scheduler, paper))
        if s.known_x0:
            stage("aids_known_x0", lambda: _sweeps(st, scheduler, _known_x0_protocol(st)))
    stage("histories", lambda: _histories(st, sets["3"], correct, outcomes))
    stage("verdict", lambda: _verdict(st, outcomes))
    st.timings["total"] = round(time.perf_counter() - t_start, 3)
    st.results["timings"] = st.timings
    st.results["notes"] = st.notes
    st.results["figures"] = st.figures
    st.results["settings"] = _clean(asdict(s))
    st.results["quick"] = version == "quick"
    st.results["version"] = version
    st.results["runs_read_back"] = st.reused
    if st.reused:
        st.notes.append(f"{st.reused} estimations were read back from an interrupted run "
                        "(resume), so the timings count only the rest")
    doc = _write(st)
    # every result is in results.json now; the per-run files were for --resume
    shutil.rmtree(st.sweeps, ignore_errors=True)
    st.say(f"\nwall time {st.timings['total']:.1f} s; report: {st.out / 'report.md'}")
    return doc
