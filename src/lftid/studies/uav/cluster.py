"""The study's own small local Dask cluster for its sweeps.

Kept apart so that it can give way to a shared local-cluster helper.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from typing import Any

from distributed import Client, LocalCluster

from lftid.analysis.sweep import kept_environment


@contextlib.contextmanager
def _cluster(workers: int | None, notes: list[str]) -> Iterator[Any]:
    """A small local Dask cluster for the sweeps (``workers=0``: a plain loop).

    Parameters
    ----------
    workers : int or None
        Worker processes (None: ``min(2, cpu_count)``; 0: no Dask, the
        scheduler ``"serial"``).
    notes : list of str
        Where a fallback to threads is noted for the report.

    Yields
    ------
    distributed.Client or str
        The ``scheduler`` argument of :func:`lftid.analysis.sweep.sweep`.
    """
    if workers == 0:
        yield "serial"
        return
    n = workers or min(2, os.cpu_count() or 1)
    # A free port for the dashboard (None would mean the default, maybe taken).
    kw: dict[str, Any] = dict(dashboard_address=":0", silence_logs=logging.ERROR)
    cluster = None
    with kept_environment():
        # Runs that diverge overflow on purpose; the outcome is their status, so
        # the workers' RuntimeWarnings are noise. Spawned workers read the filter
        # from the environment when they start.
        os.environ["PYTHONWARNINGS"] = "ignore::RuntimeWarning"
        if n > 1:
            try:
                cluster = LocalCluster(processes=True, n_workers=n, threads_per_worker=1, **kw)
            except Exception as exc:  # no subprocesses here: threads still work
                notes.append(f"worker processes could not start ({type(exc).__name__}); "
                             "the sweeps ran on threads of this process")
        if cluster is None:
            cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=n, **kw)
    with cluster, Client(cluster) as client:
        yield client
