"""Running a sweep: :func:`sweep`, serially or on Dask, writing each run as it finishes."""

from __future__ import annotations

import contextlib
import os
import uuid
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from distributed import as_completed
from tqdm import tqdm

from ...io.lock import hold
from .client import connect
from .result import SweepResult
from .store import prepare_folder, write_run, write_summary
from .tasks import SweepError, SweepTask, run_task

__all__ = ["sweep"]


def sweep(tasks: Sequence[SweepTask], *, scheduler: Any = None, workers: int | None = None,
          processes: bool = False, out: str | os.PathLike | None = None, resume: bool = False,
          progress: bool = False, on_result: Callable[[int, dict[str, Any]], None] | None = None,
          meta: Mapping[str, Any] | None = None, timeout: float = 10.0) -> SweepResult:
    """Run independent estimations, on Dask by default.

    Parameters
    ----------
    tasks : sequence of SweepTask
        The runs (see :func:`tasks_from_config` and :func:`guess_grid`).
    scheduler : None, "local", "serial", str or distributed.Client
        Where to run them (see :mod:`lftid.analysis.sweep`). Default: a
        local in-process Dask cluster.
    workers : int, optional
        Threads (or processes) of the local cluster; default
        ``min(2, cpu_count)``, which keeps it light on a small machine.
        0: no Dask, the runs in a plain loop in this process (as
        ``scheduler="serial"``, and as :func:`local_cluster` takes it).
    processes : bool
        Local cluster of worker processes instead of threads.
    out : path-like, optional
        Sweep folder: each finished run is written there as it completes.
    resume : bool
        Continue the sweep in ``out``: finished runs are read back, not run.
    progress : bool
        Show a progress bar (tqdm, on stderr).
    on_result : callable, optional
        ``on_result(index, run)``, called in this process after each run is
        finished (and written). An exception it raises stops the sweep;
        the runs written so far are kept.
    meta : mapping, optional
        Stored in the folder's files (e.g. ``{"config": resolved}``).
    timeout : float
        Seconds to wait for an existing scheduler to answer.

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        When ``out`` holds another sweep, or finished runs and not
        ``resume``; when the scheduler cannot be reached; for ``workers=0``
        with a cluster's address or client.
    LockError
        When another process runs a sweep into ``out`` (its lock, held for
        the whole sweep: :mod:`lftid.io.lock`); a stale lock of a crashed
        run is taken over with a warning.
    """
    tasks = tuple(tasks)
    for i, t in enumerate(tasks):
        if not isinstance(t, SweepTask):
            raise TypeError(f"`tasks[{i}]` must be a SweepTask, got {type(t).__name__}.")
    if resume and out is None:
        raise ValueError("`resume` needs the sweep folder `out`.")
    scheduler = _scheduler(scheduler, workers)
    folder = Path(out) if out is not None else None
    with hold(folder) if folder is not None else contextlib.nullcontext() as lock:
        if lock is not None and lock.note:
            warnings.warn(f"lftid sweep: {lock.note}", stacklevel=2)
        return _sweep(tasks, scheduler, workers, processes, folder, resume, progress,
                      on_result, meta, timeout)


def _sweep(tasks: tuple[SweepTask, ...], scheduler: Any, workers: int | None, processes: bool,
           folder: Path | None, resume: bool, progress: bool,
           on_result: Callable[[int, dict[str, Any]], None] | None,
           meta: Mapping[str, Any] | None, timeout: float) -> SweepResult:
    """:func:`sweep` with its arguments checked and its folder locked."""
    fps = [t.fingerprint() for t in tasks]
    runs: list[dict[str, Any] | None] = [None] * len(tasks)
    reused: list[int] = []
    if folder is not None:
        for i, run in prepare_folder(folder, tasks, fps, resume, meta).items():
            runs[i] = run
            reused.append(i)
    pending = [i for i in range(len(tasks)) if runs[i] is None]
    ran: list[int] = []
    bar = tqdm(total=len(tasks), initial=len(reused), unit="run", desc="lftid sweep",
               leave=False, disable=not progress)

    def finish(i: int, run: dict[str, Any]) -> None:
        run = {"index": i, "label": dict(tasks[i].label), "fingerprint": fps[i], **run}
        if folder is not None:
            write_run(folder, i, run)
        runs[i] = run
        ran.append(i)
        bar.update(1)
        bar.set_postfix_str(f"last: {run['status']}")
        if on_result is not None:
            on_result(i, run)

    with bar:
        if pending and isinstance(scheduler, str) and scheduler == "serial":
            for i in pending:
                finish(i, run_task(tasks[i]))
        elif pending:
            with connect(scheduler, workers, processes, timeout) as client:
                _on_dask(client, tasks, pending, finish)
    done = tuple(r for r in runs if r is not None)
    result = SweepResult(tasks, done, tuple(ran), tuple(reused), folder)
    if folder is not None:
        write_summary(folder, result, meta)
    return result


def _scheduler(scheduler: Any, workers: int | None) -> Any:
    """The scheduler to use: ``"serial"`` for ``workers=0``, else the one given."""
    if workers != 0:
        return scheduler
    if scheduler is None or (isinstance(scheduler, str) and scheduler in ("local", "serial")):
        return "serial"
    where = scheduler if isinstance(scheduler, str) else type(scheduler).__name__
    raise SweepError(f"workers = 0 runs the sweep in this process, without Dask; it cannot "
                     f"go with the scheduler {where} (leave workers out, or the scheduler).")


def _on_dask(client: Any, tasks: Sequence[SweepTask], pending: Sequence[int],
             finish: Callable[[int, dict[str, Any]], None]) -> None:
    """Submit the pending tasks; hand each run to ``finish`` as it completes."""
    futures = {client.submit(run_task, tasks[i], pure=False,
                             key=f"lftid-run-{i}-{uuid.uuid4().hex[:8]}"): i for i in pending}
    try:
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                run = fut.result()
            except Exception as exc:  # the cluster failed the task, not lftid
                raise SweepError(
                    f"run {i} failed on the Dask cluster ({type(exc).__name__}: "
                    f"{exc}); the finished runs are kept, resume to continue.") from exc
            finish(i, run)
    finally:
        # Interrupted or failed: what is still queued is not wanted any more.
        client.cancel([f for f in futures if not f.done()])
