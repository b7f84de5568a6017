"""The one place that starts or reaches a Dask cluster for lftid's sweeps.

:func:`local_cluster` is the small local cluster of a study (worker
processes, or a plain loop for ``workers=0``); :func:`connect` is what
:func:`lftid.analysis.sweep.sweep` runs on (a local cluster, an address, a
client given by the caller). Both start a local cluster through
:func:`_start_local`, so that they behave the same: a free dashboard port,
quiet logs, the process environment given back, the workers' expected
RuntimeWarnings silenced, and threads when processes cannot start.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
from collections.abc import Iterator
from typing import Any

from distributed import Client, LocalCluster

from .tasks import SweepError

__all__ = ["connect", "default_workers", "kept_environment", "local_cluster"]


def default_workers() -> int:
    """``min(2, CPUs)``: light on a small machine."""
    return min(2, os.cpu_count() or 1)


@contextlib.contextmanager
def kept_environment() -> Iterator[None]:
    """Give ``os.environ`` back as it was when the block ends.

    Starting a Dask ``LocalCluster`` sets ``OMP_NUM_THREADS``,
    ``MKL_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` to 1 in this process's
    environment for its workers, and leaves them set; a subprocess started
    later would then run BLAS on one thread, whose last bits differ from
    this process's (enough to change a data fingerprint). Start clusters in
    this block.
    """
    saved = dict(os.environ)
    try:
        yield
    finally:
        for k in set(os.environ) - set(saved):
            del os.environ[k]
        for k, v in saved.items():
            if os.environ.get(k) != v:
                os.environ[k] = v


@contextlib.contextmanager
def _workers_ignore_ctrl_c() -> Iterator[None]:
    """Worker processes started in the block ignore SIGINT; this process does again after.

    Ctrl-C in a terminal signals the whole process group. Left alone, every
    Dask worker process prints its own KeyboardInterrupt traceback; this
    process is the one that handles it (cancels the queued runs, closes the
    cluster, says how to resume). An ignored signal stays ignored across
    ``exec``, so the spawned workers inherit it; a Ctrl-C while the
    cluster starts (a second or two) is lost.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set in the main thread
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _start_local(n: int, processes: bool, notes: list[str] | None) -> LocalCluster:
    """A local cluster of ``n`` worker processes (one thread each), or of ``n`` threads.

    When worker processes cannot start (no subprocesses in this sandbox or
    interpreter), the cluster is one worker with ``n`` threads and a note
    says so.
    """
    # A free port for the dashboard (None would mean the default, maybe taken);
    # quiet logs: a sweep is a batch job, often on CI.
    kw: dict[str, Any] = dict(dashboard_address=":0", silence_logs=logging.ERROR)
    cluster = None
    with kept_environment():
        # Runs that diverge overflow on purpose; the outcome is their status, so
        # the workers' RuntimeWarnings are noise. Spawned workers read the filter
        # from the environment when they start.
        os.environ["PYTHONWARNINGS"] = "ignore::RuntimeWarning"
        if processes:
            try:
                with _workers_ignore_ctrl_c():
                    cluster = LocalCluster(processes=True, n_workers=n, threads_per_worker=1,
                                           **kw)
            except Exception as exc:  # no subprocesses here: threads still work
                if notes is not None:
                    notes.append(f"worker processes could not start ({type(exc).__name__}); "
                                 "the sweeps ran on threads of this process")
        if cluster is None:
            cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=n, **kw)
    return cluster


@contextlib.contextmanager
def local_cluster(workers: int | None, notes: list[str] | None = None) -> Iterator[Any]:
    """A small local Dask cluster of worker processes, closed when the block ends.

    Parameters
    ----------
    workers : int or None
        Worker processes (one thread each); None: :func:`default_workers`;
        0: no Dask, the block gets the string ``"serial"`` (which
        :func:`~lftid.analysis.sweep.sweep` takes as its scheduler); 1: one
        worker thread in this process.
    notes : list of str, optional
        Gets a line when worker processes could not start and the cluster
        runs on threads instead.

    Yields
    ------
    distributed.Client or "serial"
    """
    if workers == 0:
        yield "serial"
        return
    n = workers or default_workers()
    cluster = _start_local(n, n > 1, notes)
    with cluster, Client(cluster) as client:
        yield client


@contextlib.contextmanager
def connect(scheduler: Any, workers: int | None, processes: bool,
            timeout: float) -> Iterator[Client]:
    """The client of a sweep: a local cluster started for it, a remote one, or the caller's.

    Parameters
    ----------
    scheduler : None, "local", str or distributed.Client
        None or ``"local"``: a local cluster of ``workers`` threads (or
        processes), closed at the end; an address: that cluster's scheduler;
        a client: used as it is and left open.
    workers : int, optional
        Of the local cluster; default :func:`default_workers`.
    processes : bool
        Worker processes instead of threads for the local cluster.
    timeout : float
        Seconds to wait for a scheduler at an address.

    Raises
    ------
    SweepError
        When the scheduler at the address cannot be reached.
    """
    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is None or scheduler == "local":
        n = workers or default_workers()
        if n < 1:
            raise ValueError(f"`workers` must be >= 1, got {workers!r}.")
        cluster = _start_local(n, processes, None)
        with cluster, Client(cluster) as client:
            yield client
        return
    if not isinstance(scheduler, str):
        raise TypeError(f"`scheduler` must be None, 'local', 'serial', an address or a "
                        f"distributed.Client, got {type(scheduler).__name__}.")
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
    try:
        yield client
    finally:
        client.close()
