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
resolved configuration (plain data) and builds its model and records in the
worker; a task built from objects carries the model and records, which
pickle (the sympy-compiled functions are rebuilt on load).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import itertools
import json
import logging
import os
import time
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..estimation.result import jsonable
from ..io.atomic import atomic_write_text
from ..status import Status

__all__ = [
    "MANIFEST_FILE",
    "RUNS_DIR",
    "ConvergenceMap",
    "SweepError",
    "SweepResult",
    "SweepTask",
    "guess_grid",
    "kept_environment",
    "run_task",
    "sweep",
    "tasks_from_config",
]

SWEEP_SCHEMA = "lftid.sweep"
SWEEP_SCHEMA_VERSION = 1
#: The task list of a sweep folder.
MANIFEST_FILE = "sweep.json"
#: The folder of the finished runs, one JSON file each.
RUNS_DIR = "runs"



class SweepError(ValueError):
    """A sweep that cannot start: a folder holding another sweep, a bad scheduler."""


# ---------------------------------------------------------------------------------------
# tasks


@dataclass(frozen=True)
class SweepTask:
    """One estimation of a sweep.

    Give either ``config`` (a resolved configuration, see
    :mod:`lftid.config`: the worker builds the model and the records from
    it) or ``model``, ``records`` and ``guess`` (objects, pickled to the
    worker), with ``options`` the other keyword arguments of
    :func:`lftid.estimate`.

    Attributes
    ----------
    label : dict
        What sets this run apart, e.g. ``{"estimate.guess.be": 20.0}``;
        shown in tables and maps.
    config : dict, optional
    model : Model, optional
    records : tuple of Record
    guess : dict, optional
    options : dict
    """

    label: dict[str, Any]
    config: dict[str, Any] | None = None
    model: Any = None
    records: tuple[Any, ...] = ()
    guess: dict[str, float] | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.label, Mapping):
            raise TypeError(f"`label` must be a mapping, got {type(self.label).__name__}.")
        if self.config is not None:
            if self.model is not None or self.records or self.guess is not None:
                raise ValueError("give either `config` or `model`, `records` and `guess`, "
                                 "not both.")
        elif self.model is None or not self.records or self.guess is None:
            raise ValueError("a task needs `config`, or `model`, `records` and `guess`.")
        if "callback" in self.options:
            raise ValueError("`options` cannot hold a callback: runs report through "
                             "sweep(on_result=...).")

    @classmethod
    def from_objects(cls, model: Any, records: Any, guess: Mapping[str, float], *,
                     label: Mapping[str, Any], **options: Any) -> SweepTask:
        """A task from a model, its records and the guesses (``options`` for estimate)."""
        from ..record import Record

        recs = (records,) if isinstance(records, Record) else tuple(records)
        return cls(dict(label), model=model, records=recs, guess=dict(guess), options=options)

    def fingerprint(self) -> str:
        """A hash of everything that determines the run (for resuming)."""
        if self.config is not None:
            cfg = {k: v for k, v in self.config.items() if k != "source"}
            content: Any = {"label": self.label, "config": cfg}
        else:
            content = {"label": self.label, "guess": self.guess,
                       "options": jsonable(self.options),
                       "model": _model_fingerprint(self.model, self.guess),
                       "records": [_record_fingerprint(r) for r in self.records]}
        text = json.dumps(jsonable(content), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def _model_fingerprint(model: Any, guess: Mapping[str, float] | None) -> dict[str, Any]:
    out: dict[str, Any] = {"type": type(model).__qualname__,
                           "names": [list(getattr(model, a, ())) for a in
                                     ("state_names", "input_names", "output_names",
                                      "parameter_names")]}
    # The model's values at a fixed point stand for its content, which has no
    # stable serialised form (sympy expressions, compiled functions).
    try:
        n, m = model.n_states, model.n_inputs
        t = np.array([0.0, 1.0])
        x = np.vstack([np.full(n, 0.3), np.full(n, -0.7)])
        u = np.vstack([np.full(m, 0.2), np.full(m, 0.9)])
        with np.errstate(all="ignore"):
            ev = model.evaluate(t, x, model.parameter_vector(guess), u)
        out["values"] = [np.format_float_scientific(v, precision=12)
                         for v in np.concatenate([ev.f.ravel(), ev.h.ravel()])]
    except Exception:  # a model that cannot be evaluated there keeps its names only
        out["values"] = None
    return out


def _record_fingerprint(rec: Any) -> dict[str, Any]:
    h = hashlib.sha256()
    for a in (rec.t, rec.u, rec.y if rec.y is not None else np.zeros(0),
              rec.mask if rec.mask is not None else np.zeros(0, bool)):
        h.update(np.ascontiguousarray(a).tobytes())
    return {"name": rec.name, "inputs": list(rec.input_names),
            "outputs": list(rec.output_names), "interpolation": rec.interpolation,
            "data": h.hexdigest()}


def tasks_from_config(config: Any, *, check: bool = True) -> list[SweepTask]:
    """The tasks of a configuration's ``[sweep]`` grid, in grid order.

    Parameters
    ----------
    config : Config
        From :func:`lftid.config.load_config`, with a ``[sweep]`` table.
    check : bool
        Build every run's model and records here, so that a bad value in the
        grid is reported before anything runs (a :class:`ConfigError` naming
        the run).

    Raises
    ------
    ConfigError, DataError
    """
    from ..config import ConfigError

    tasks = []
    for ov in config.sweep_overrides():
        label = ", ".join(f"{k} = {v!r}" for k, v in ov.items())
        try:
            sub = config.with_overrides(ov)
            data = sub.build().config if check else sub.data
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.problem} (in the sweep run {label})") from None
        tasks.append(SweepTask(dict(ov), config=data))
    return tasks


def guess_grid(model: Any, records: Any, guess: Mapping[str, float],
               grid: Mapping[str, Sequence[float]], *, methods: Sequence[str] | None = None,
               **options: Any) -> list[SweepTask]:
    """Tasks over every combination of initial guesses (and methods).

    Parameters
    ----------
    model, records, guess
        As for :func:`lftid.estimate`; ``guess`` gives the parameters the
        grid does not vary.
    grid : mapping of str to sequence of float
        Values of the guess of each named parameter.
    methods : sequence of str, optional
        Methods to try at each point (the first axis of the grid).
    **options
        Other keyword arguments of :func:`lftid.estimate`.

    Examples
    --------
    >>> tasks = guess_grid(model, rec, {"k": 3.0, "be": 0.8},  # doctest: +SKIP
    ...                    {"be": [0.1, 0.8, 4.0]}, methods=["ql2", "kogan"])
    >>> result = sweep(tasks, scheduler="serial")  # doctest: +SKIP
    """
    axes: list[tuple[str, Sequence[Any]]] = []
    if methods is not None:
        axes.append(("method", list(methods)))
    axes += [(k, list(v)) for k, v in grid.items()]
    tasks = []
    for combo in itertools.product(*(v for _, v in axes)):
        label = dict(zip((k for k, _ in axes), combo, strict=True))
        g = dict(guess)
        opts = dict(options)
        for k, v in label.items():
            if k == "method":
                opts["method"] = v
            else:
                g[k] = float(v)
        tasks.append(SweepTask.from_objects(model, records, g, label=label, **opts))
    return tasks


def run_task(task: SweepTask) -> dict[str, Any]:
    """Run one task (in a worker): the estimate as a dict, or the error that stopped it.

    Returns
    -------
    dict
        ``status`` (the Estimate's, or ``"error"``), ``converged``,
        ``estimate`` (``Estimate.to_dict()`` or None), ``error`` (None or
        ``"Type: message"``) and ``wall_time`` [s].
    """
    t0 = time.perf_counter()
    try:
        if task.config is not None:
            from ..config import load_config

            est = load_config(task.config).build().estimate()
        else:
            from ..estimation import estimate

            est = estimate(task.model, list(task.records), task.guess, **task.options)
    except Exception as exc:  # one bad run is recorded, not allowed to stop the sweep
        return {"status": "error", "converged": False, "estimate": None,
                "error": f"{type(exc).__name__}: {exc}", "wall_time": time.perf_counter() - t0}
    return {"status": est.status, "converged": bool(est.converged), "estimate": est.to_dict(),
            "error": None, "wall_time": time.perf_counter() - t0}


# ---------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class ConvergenceMap:
    """Outcome of each run on a two-way grid (the paper's Table 4).

    Attributes
    ----------
    row_key, col_key : str
        What the rows and the columns vary (``"run"`` when the grid is not a
        product of two axes).
    rows, cols : list
        Their values.
    steps : ndarray, shape (nrows, ncols)
        Steps to convergence; NaN where the run did not converge or is absent.
    status : ndarray of str, shape (nrows, ncols)
        The run's status ("" where absent).
    other_solution : ndarray of bool, shape (nrows, ncols)
        Converged, but to parameters more than ``rtol`` (relative) away from
        the converged run of lowest cost: a different local minimum.
    """

    row_key: str
    col_key: str
    rows: list[Any]
    cols: list[Any]
    steps: np.ndarray
    status: np.ndarray
    other_solution: np.ndarray

    def cell_text(self, i: int, j: int) -> str:
        """``"7"``, ``"9*"`` (another solution), ``"D"`` (diverged), ``"M"``, ``"E"``..."""
        st = str(self.status[i, j])
        if not st:
            return ""
        if st == "converged":
            return f"{int(self.steps[i, j])}" + ("*" if self.other_solution[i, j] else "")
        return Status.letter_of(st)

    def to_dict(self) -> dict[str, Any]:
        return {"row_key": self.row_key, "col_key": self.col_key, "rows": list(self.rows),
                "cols": list(self.cols),
                "steps": [[None if np.isnan(v) else int(v) for v in r] for r in self.steps],
                "status": self.status.tolist(), "other_solution": self.other_solution.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ConvergenceMap:
        steps = np.array([[np.nan if v is None else v for v in r] for r in d["steps"]],
                         dtype=float).reshape(len(d["rows"]), len(d["cols"]))
        return cls(d["row_key"], d["col_key"], list(d["rows"]), list(d["cols"]), steps,
                   np.array(d["status"], dtype=object).reshape(steps.shape),
                   np.array(d["other_solution"], dtype=bool).reshape(steps.shape))


@dataclass(frozen=True)
class SweepResult:
    """The runs of a sweep, in task order.

    Attributes
    ----------
    tasks : tuple of SweepTask
    runs : tuple of dict
        What :func:`run_task` returned for each task, with its ``index``,
        ``label`` and ``fingerprint``.
    ran : tuple of int
        Indices of the runs done by this call, in the order they finished.
    reused : tuple of int
        Indices of the runs read back from the folder (``resume=True``).
    out : Path or None
        The sweep folder.
    """

    tasks: tuple[SweepTask, ...]
    runs: tuple[dict[str, Any], ...]
    ran: tuple[int, ...]
    reused: tuple[int, ...]
    out: Path | None = None

    @property
    def n_converged(self) -> int:
        return sum(bool(r["converged"]) for r in self.runs)

    def estimates(self) -> list[Any]:
        """The :class:`~lftid.Estimate` of each run (None for a run that raised)."""
        from ..estimation.result import Estimate

        return [None if r["estimate"] is None else Estimate.from_dict(r["estimate"])
                for r in self.runs]

    def axes(self) -> dict[str, list[Any]]:
        """Each label key and its values, in order of first appearance."""
        out: dict[str, list[Any]] = {}
        for r in self.runs:
            for k, v in r["label"].items():
                vals = out.setdefault(k, [])
                if v not in vals:
                    vals.append(v)
        return out

    def table(self) -> list[dict[str, Any]]:
        """One row per run: index, label values, status, steps, cost, parameters."""
        rows = []
        for r in self.runs:
            est = r["estimate"] or {}
            row = {"index": r["index"], **r["label"], "status": r["status"],
                   "converged": r["converged"], "n_steps": est.get("n_steps"),
                   "cost": est.get("cost"), "wall_time": r.get("wall_time")}
            row.update({f"param.{k}": v for k, v in (est.get("params") or {}).items()})
            if r.get("error"):
                row["error"] = r["error"]
            rows.append(row)
        return rows

    def convergence_map(self, rows: str | None = None, cols: str | None = None,
                        rtol: float = 0.05) -> ConvergenceMap:
        """Outcome of every run on a grid: rows and columns are two label keys.

        By default the first and the last key of the labels (a single row for
        a one-key sweep). When the runs do not fill a product of the two
        axes, every run is one column of a single row.
        """
        axes = self.axes()
        keys = list(axes)
        if not keys:
            keys = ["run"]
        cols = cols or keys[-1]
        rows = rows or (keys[0] if len(keys) > 1 else None)
        ref = _best_solution(self.runs)
        full_product = (len(keys) <= 2 and all(k in axes for k in (rows, cols) if k)
                        and len(self.runs) == (len(axes[rows]) if rows else 1) * len(axes[cols]))
        if full_product:
            rvals = axes[rows] if rows else [""]
            cvals = axes[cols]
            pos = {(r["label"].get(rows, "") if rows else "", r["label"][cols]): r
                   for r in self.runs}
            grid = [[pos.get((rv, cv)) for cv in cvals] for rv in rvals]
            rkey, ckey = rows or "", cols
        else:
            rvals, cvals = [""], [r["index"] for r in self.runs]
            grid = [list(self.runs)]
            rkey, ckey = "", "run"
        shape = (len(rvals), len(cvals))
        steps = np.full(shape, np.nan)
        status = np.full(shape, "", dtype=object)
        other = np.zeros(shape, dtype=bool)
        for i, line in enumerate(grid):
            for j, run in enumerate(line):
                if run is None:
                    continue
                status[i, j] = run["status"]
                if run["converged"]:
                    steps[i, j] = run["estimate"]["n_steps"]
                    other[i, j] = _is_other(run, ref, rtol)
        return ConvergenceMap(rkey, ckey, list(rvals), list(cvals), steps, status, other)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: counts, axes, the table and the convergence map."""
        return {"n_runs": len(self.runs), "n_converged": self.n_converged,
                "n_ran": len(self.ran), "n_reused": len(self.reused), "axes": self.axes(),
                "table": self.table(), "map": self.convergence_map().to_dict()}


def _best_solution(runs: Sequence[Mapping[str, Any]]) -> dict[str, float] | None:
    conv = [r for r in runs if r["converged"] and r["estimate"]]
    if not conv:
        return None
    best = min(conv, key=lambda r: r["estimate"]["cost"])
    e = best["estimate"]
    return {k: e["params"][k] for k in e["free_parameters"]}


def _is_other(run: Mapping[str, Any], ref: Mapping[str, float] | None, rtol: float) -> bool:
    if ref is None:
        return False
    p = run["estimate"]["params"]
    for k, v in ref.items():
        if k in p and abs(p[k] - v) > rtol * max(abs(v), 1e-12):
            return True
    return False


# ---------------------------------------------------------------------------------------
# running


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
        Where to run them (see the module docstring). Default: a local
        in-process Dask cluster.
    workers : int, optional
        Threads (or processes) of the local cluster; default
        ``min(2, cpu_count)``, which keeps it light on a small machine.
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
        ``resume``; when the scheduler cannot be reached.
    """
    tasks = tuple(tasks)
    for i, t in enumerate(tasks):
        if not isinstance(t, SweepTask):
            raise TypeError(f"`tasks[{i}]` must be a SweepTask, got {type(t).__name__}.")
    if resume and out is None:
        raise ValueError("`resume` needs the sweep folder `out`.")
    fps = [t.fingerprint() for t in tasks]
    runs: list[dict[str, Any] | None] = [None] * len(tasks)
    reused: list[int] = []
    folder = Path(out) if out is not None else None
    if folder is not None:
        for i, run in _prepare_folder(folder, tasks, fps, resume, meta).items():
            runs[i] = run
            reused.append(i)
    pending = [i for i in range(len(tasks)) if runs[i] is None]
    ran: list[int] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), initial=len(reused), unit="run", desc="lftid sweep",
                   leave=False)

    def finish(i: int, run: dict[str, Any]) -> None:
        run = {"index": i, "label": dict(tasks[i].label), "fingerprint": fps[i], **run}
        if folder is not None:
            _write_run(folder, i, run)
        runs[i] = run
        ran.append(i)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"last: {run['status']}")
        if on_result is not None:
            on_result(i, run)

    try:
        if pending and _is_serial(scheduler):
            for i in pending:
                finish(i, run_task(tasks[i]))
        elif pending:
            from distributed import as_completed

            with _client(scheduler, workers, processes, timeout) as client:
                futures = {client.submit(run_task, tasks[i], pure=False,
                                         key=f"lftid-run-{i}-{uuid.uuid4().hex[:8]}"): i
                           for i in pending}
                try:
                    for fut in as_completed(futures):
                        i = futures[fut]
                        try:
                            run = fut.result()
                        except Exception as exc:  # the cluster failed the task, not lftid
                            raise SweepError(
                                f"run {i} failed on the Dask cluster ({type(exc).__name__}: "
                                f"{exc}); the finished runs are kept, resume to continue."
                            ) from exc
                        finish(i, run)
                finally:
                    client.cancel([f for f in futures if not f.done()])
    finally:
        if bar is not None:
            bar.close()
    done = tuple(r for r in runs if r is not None)
    result = SweepResult(tasks, done, tuple(ran), tuple(reused), folder)
    if folder is not None:
        _write_summary(folder, result, meta)
    return result


def _is_serial(scheduler: Any) -> bool:
    return isinstance(scheduler, str) and scheduler == "serial"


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
def _client(scheduler: Any, workers: int | None, processes: bool,
            timeout: float) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is None or scheduler == "local":
        n = workers or min(2, os.cpu_count() or 1)
        if n < 1:
            raise ValueError(f"`workers` must be >= 1, got {workers!r}.")
        # Quiet logs and a free port for the dashboard: a sweep is a batch job, often on CI.
        kw: dict[str, Any] = dict(processes=processes, dashboard_address=":0",
                                  silence_logs=logging.ERROR)
        if processes:
            kw.update(n_workers=n, threads_per_worker=1)
        else:
            kw.update(n_workers=1, threads_per_worker=n)
        with kept_environment():
            cluster = LocalCluster(**kw)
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


# -- the folder ---------------------------------------------------------------------------


def _run_path(folder: Path, i: int) -> Path:
    return folder / RUNS_DIR / f"{i:06d}.json"


def _write_run(folder: Path, i: int, run: Mapping[str, Any]) -> None:
    atomic_write_text(_run_path(folder, i), json.dumps(jsonable(run)))


def _prepare_folder(folder: Path, tasks: Sequence[SweepTask], fps: Sequence[str], resume: bool,
                    meta: Mapping[str, Any] | None) -> dict[int, dict[str, Any]]:
    """Check the folder against the tasks; return the finished runs found there."""
    manifest = folder / MANIFEST_FILE
    runs_dir = folder / RUNS_DIR
    if manifest.is_file():
        try:
            doc = json.loads(manifest.read_text(encoding="utf-8"))
            old = [t["fingerprint"] for t in doc["tasks"]]
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
            raise SweepError(f"{manifest} is unreadable ({exc}); choose another folder.") \
                from None
        if old != list(fps):
            raise SweepError(f"{folder} holds another sweep ({len(old)} runs, made from "
                             f"different tasks or settings); choose another folder or delete "
                             "this one.")
    elif runs_dir.is_dir() and any(runs_dir.glob("*.json")):
        raise SweepError(f"{folder} holds run files but no {MANIFEST_FILE}; choose another "
                         "folder.")
    finished: dict[int, dict[str, Any]] = {}
    if runs_dir.is_dir():
        for stale in runs_dir.glob(".*.tmp"):
            # Left by a write that an interruption cut short; the run reruns.
            with contextlib.suppress(OSError):
                stale.unlink()
        for i, fp in enumerate(fps):
            run = _read_run(_run_path(folder, i))
            if run is not None and run.get("fingerprint") == fp and run.get("index") == i:
                finished[i] = run
    if finished and not resume:
        raise SweepError(f"{folder} already holds {len(finished)} finished run(s) of this "
                         f"sweep ({len(fps)} in all); resume it (--resume, or resume=True), "
                         "or choose another folder.")
    if not manifest.is_file():
        doc = {"schema": SWEEP_SCHEMA, "schema_version": SWEEP_SCHEMA_VERSION,
               "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
               "n_tasks": len(tasks),
               "tasks": [{"index": i, "label": dict(t.label), "fingerprint": fp}
                         for i, (t, fp) in enumerate(zip(tasks, fps, strict=True))],
               **({k: v for k, v in meta.items()} if meta else {})}
        atomic_write_text(manifest, json.dumps(jsonable(doc), indent=1))
    return finished


def _read_run(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        run = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None  # damaged outside lftid (writes are atomic): run it again
    needed = ("index", "label", "fingerprint", "status", "converged", "estimate", "error")
    if not isinstance(run, dict) or any(k not in run for k in needed):
        return None
    return run


def _write_summary(folder: Path, result: SweepResult, meta: Mapping[str, Any] | None) -> None:
    from ..io.results import save_result

    summary = result.summary()
    cmap = result.convergence_map()
    arrays = {"map/steps": cmap.steps, "map/status": np.array(cmap.status.tolist(), dtype=str),
              "map/other_solution": cmap.other_solution}
    config = (meta or {}).get("config")
    save_result(folder, "sweep", summary, arrays=arrays, config=config)
