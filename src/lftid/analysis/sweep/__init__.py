"""Sweeps: many independent estimations (grids of guesses, Monte Carlo seeds) on Dask.

A sweep is a list of :class:`SweepTask` objects, each one call of
:func:`lftid.estimate`; :func:`sweep` runs them and returns a
:class:`SweepResult` whose runs are in task order, whatever order they
finished in.

Where they run (``scheduler=``):

* ``None`` or ``"local"`` (default): a Dask ``LocalCluster`` started for the
  sweep and closed after it, in this process (``processes=False``: one
  worker with ``workers`` threads) or as ``workers`` worker processes;
* ``"tcp://host:port"``: an existing Dask cluster (its workers must import
  lftid and see the data files at the same paths);
* a ``distributed.Client``: used as it is, left open;
* ``"serial"``: a plain loop in this process, no Dask.

Every task is deterministic (noise comes from explicit seeds), so the runs
are identical whatever the scheduler; only the wall-clock times differ.

Resuming. With ``out=DIR`` the sweep writes ``DIR/sweep.json`` (the list of
tasks with a fingerprint of each) before it starts, and each finished run to
its own file ``DIR/runs/<index>.json`` as soon as it completes, atomically.
An interrupted sweep (Ctrl-C, a crash, a killed job) is resumed with
``resume=True``: the runs whose files are there and match their task's
fingerprint are read back, never run again; only the others run. A folder
holding a different sweep is refused, and so is a folder with finished runs
when ``resume`` is not given (nothing is overwritten by accident). When
every run has finished, ``DIR/result.json`` and ``DIR/arrays.npz`` hold the
summary (:mod:`lftid.io.results`), which ``lftid report DIR`` turns into a
page with the convergence map.

Tasks are picklable: a task built from a configuration carries only the
configuration (plain data) and builds its model and records in the worker;
a task built from objects carries the model and records, which pickle (the
sympy-compiled functions are rebuilt on load).

The modules: :mod:`.tasks` (what one run is, making and running tasks),
:mod:`.client` (the one Dask cluster setup, :func:`local_cluster`),
:mod:`.store` (the folder: run files, resuming, fingerprints checked),
:mod:`.runner` (:func:`sweep`), :mod:`.maps` (:class:`ConvergenceMap`) and
:mod:`.result` (:class:`SweepResult`).
"""

from .client import kept_environment, local_cluster
from .maps import ConvergenceMap
from .result import SweepResult
from .runner import sweep
from .store import MANIFEST_FILE, RUNS_DIR, SWEEP_SCHEMA, SWEEP_SCHEMA_VERSION
from .tasks import SweepError, SweepTask, guess_grid, run_task, tasks_from_config

__all__ = [
    "MANIFEST_FILE",
    "RUNS_DIR",
    "SWEEP_SCHEMA",
    "SWEEP_SCHEMA_VERSION",
    "ConvergenceMap",
    "SweepError",
    "SweepResult",
    "SweepTask",
    "guess_grid",
    "kept_environment",
    "local_cluster",
    "run_task",
    "sweep",
    "tasks_from_config",
]
