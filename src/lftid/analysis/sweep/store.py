"""The sweep folder: the task list, one file per finished run, resuming, the summary.

Layout::

    sweep.json        the tasks (label and fingerprint of each) and the caller's meta
    runs/<i>.json     each finished run, written atomically as soon as it completes
    result.json       the summary, once every run has finished (lftid.io.results)
    arrays.npz        the convergence map's arrays
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...io.atomic import atomic_write_text
from ...io.jsonable import to_jsonable
from ...io.results import save_result
from .result import SweepResult
from .tasks import SweepError, SweepTask

__all__ = ["MANIFEST_FILE", "RUNS_DIR", "SWEEP_SCHEMA", "SWEEP_SCHEMA_VERSION", "prepare_folder",
           "run_path", "write_run", "write_summary"]

SWEEP_SCHEMA = "lftid.sweep"
SWEEP_SCHEMA_VERSION = 1
#: The task list of a sweep folder.
MANIFEST_FILE = "sweep.json"
#: The folder of the finished runs, one JSON file each.
RUNS_DIR = "runs"
#: What a run file must hold to be read back.
_RUN_KEYS = ("index", "label", "fingerprint", "status", "converged", "estimate", "error")


def run_path(folder: Path, i: int) -> Path:
    """The file of run ``i``."""
    return folder / RUNS_DIR / f"{i:06d}.json"


def write_run(folder: Path, i: int, run: Mapping[str, Any]) -> None:
    """Write finished run ``i`` (atomically: a file that exists is complete)."""
    atomic_write_text(run_path(folder, i), json.dumps(to_jsonable(run)))


def prepare_folder(folder: Path, tasks: Sequence[SweepTask], fps: Sequence[str], resume: bool,
                   meta: Mapping[str, Any] | None) -> dict[int, dict[str, Any]]:
    """Check the folder against the tasks, write the task list; return the finished runs.

    Raises
    ------
    SweepError
        When the folder holds another sweep, or finished runs and not ``resume``.
    """
    manifest = folder / MANIFEST_FILE
    runs_dir = folder / RUNS_DIR
    if manifest.is_file():
        _check_manifest(folder, manifest, fps)
    elif runs_dir.is_dir() and any(runs_dir.glob("*.json")):
        raise SweepError(f"{folder} holds run files but no {MANIFEST_FILE}; choose another "
                         "folder.")
    finished = _finished_runs(folder, fps)
    if finished and not resume:
        raise SweepError(f"{folder} already holds {len(finished)} finished run(s) of this "
                         f"sweep ({len(fps)} in all); resume it (--resume, or resume=True), "
                         "start it afresh (--force), or choose another folder.")
    if not manifest.is_file():
        doc = {"schema": SWEEP_SCHEMA, "schema_version": SWEEP_SCHEMA_VERSION,
               "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
               "n_tasks": len(tasks),
               "tasks": [{"index": i, "label": dict(t.label), "fingerprint": fp}
                         for i, (t, fp) in enumerate(zip(tasks, fps, strict=True))],
               **(dict(meta) if meta else {})}
        atomic_write_text(manifest, json.dumps(to_jsonable(doc), indent=1))
    return finished


def _check_manifest(folder: Path, manifest: Path, fps: Sequence[str]) -> None:
    try:
        doc = json.loads(manifest.read_text(encoding="utf-8"))
        old = [t["fingerprint"] for t in doc["tasks"]]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"{manifest} is unreadable ({exc}); choose another folder.") from None
    if old != list(fps):
        raise SweepError(f"{folder} holds another sweep ({len(old)} runs, made from "
                         f"different tasks or settings); choose another folder, or clear "
                         "this one (--force).")


def _finished_runs(folder: Path, fps: Sequence[str]) -> dict[int, dict[str, Any]]:
    runs_dir = folder / RUNS_DIR
    finished: dict[int, dict[str, Any]] = {}
    if not runs_dir.is_dir():
        return finished
    for stale in runs_dir.glob(".*.tmp"):
        # Left by a write that an interruption cut short; the run reruns.
        with contextlib.suppress(OSError):
            stale.unlink()
    for i, fp in enumerate(fps):
        run = _read_run(run_path(folder, i))
        if run is not None and run.get("fingerprint") == fp and run.get("index") == i:
            finished[i] = run
    return finished


def _read_run(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        run = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None  # damaged outside lftid (writes are atomic): run it again
    if not isinstance(run, dict) or any(k not in run for k in _RUN_KEYS):
        return None
    return run


def write_summary(folder: Path, result: SweepResult, meta: Mapping[str, Any] | None) -> None:
    """``result.json`` and ``arrays.npz`` of a finished sweep (``meta["config"]`` with it)."""
    summary = result.summary()
    cmap = result.convergence_map()
    arrays = {"map/steps": cmap.steps, "map/status": np.array(cmap.status.tolist(), dtype=str),
              "map/other_solution": cmap.other_solution}
    config = (meta or {}).get("config")
    save_result(folder, "sweep", summary, arrays=arrays, config=config)
