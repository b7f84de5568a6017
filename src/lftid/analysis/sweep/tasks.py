"""The runs of a sweep: :class:`SweepTask`, the ways to make them, and running one.

A task is either built from a configuration (plain data, validated again
and built in the worker) or from objects (a model, records and guesses,
pickled to the worker).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ...estimation import estimate
from ...io.jsonable import to_jsonable
from ...record import Record
from ...status import Status

__all__ = ["SweepError", "SweepTask", "guess_grid", "run_task", "tasks_from_config"]


class SweepError(ValueError):
    """A sweep that cannot start: a folder holding another sweep, a bad scheduler."""


class _Configuration(Protocol):
    """What a sweep needs of a configuration (:class:`lftid.config.Config`).

    A protocol rather than an import: the configuration sits above the
    analysis layer and builds on it.
    """

    data: dict[str, Any]

    def build(self) -> Any: ...

    def with_overrides(self, overrides: Mapping[str, Any]) -> _Configuration: ...

    def sweep_overrides(self) -> list[dict[str, Any]]: ...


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
        The resolved configuration (what the fingerprint and the sweep
        folder record).
    model : Model, optional
    records : tuple of Record
    guess : dict, optional
    options : dict
    spec : Config, optional
        With ``config``: the validated configuration object the worker
        builds and estimates (anything with ``build().estimate()``, such as
        :class:`lftid.config.Config`, which pickles as plain data).
        :func:`tasks_from_config` sets it; a task made by hand from a
        resolved mapping gives ``spec=lftid.config.load_config(mapping)``.
    """

    label: dict[str, Any]
    config: dict[str, Any] | None = None
    model: Any = None
    records: tuple[Any, ...] = ()
    guess: dict[str, float] | None = None
    options: dict[str, Any] = field(default_factory=dict)
    spec: Any = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.label, Mapping):
            raise TypeError(f"`label` must be a mapping, got {type(self.label).__name__}.")
        if self.config is not None:
            if self.model is not None or self.records or self.guess is not None:
                raise ValueError("give either `config` or `model`, `records` and `guess`, "
                                 "not both.")
            if self.spec is None or not callable(getattr(self.spec, "build", None)):
                raise ValueError("a task made from `config` needs `spec`, the validated "
                                 "configuration (lftid.config.load_config(config)); "
                                 "tasks_from_config sets it.")
        elif self.model is None or not self.records or self.guess is None:
            raise ValueError("a task needs `config`, or `model`, `records` and `guess`.")
        if "callback" in self.options:
            raise ValueError("`options` cannot hold a callback: runs report through "
                             "sweep(on_result=...).")

    @classmethod
    def from_objects(cls, model: Any, records: Any, guess: Mapping[str, float], *,
                     label: Mapping[str, Any], **options: Any) -> SweepTask:
        """A task from a model, its records and the guesses (``options`` for estimate)."""
        recs = (records,) if isinstance(records, Record) else tuple(records)
        return cls(dict(label), model=model, records=recs, guess=dict(guess), options=options)

    def fingerprint(self) -> str:
        """A hash of everything that determines the run (for resuming)."""
        if self.config is not None:
            cfg = {k: v for k, v in self.config.items() if k != "source"}
            if "memory_limit" in (cfg.get("estimate") or {}):
                # a resource limit, not part of the run: a sweep resumes under another one
                cfg["estimate"] = {k: v for k, v in cfg["estimate"].items()
                                   if k != "memory_limit"}
            content: Any = {"label": self.label, "config": cfg}
        else:
            content = {"label": self.label, "guess": self.guess,
                       "options": to_jsonable(self.options),
                       "model": _model_fingerprint(self.model, self.guess),
                       "records": [_record_fingerprint(r) for r in self.records]}
        text = json.dumps(to_jsonable(content), sort_keys=True, default=str)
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


def tasks_from_config(config: _Configuration, *, check: bool = True) -> list[SweepTask]:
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
    tasks = []
    for ov in config.sweep_overrides():
        label = ", ".join(f"{k} = {v!r}" for k, v in ov.items())
        try:
            sub = config.with_overrides(ov)
            data = sub.build().config if check else sub.data
        except ValueError as exc:
            raise _in_run(exc, label) from None
        tasks.append(SweepTask(dict(ov), config=data, spec=sub))
    return tasks


def _in_run(exc: ValueError, label: str) -> ValueError:
    """The configuration's error (``key``, ``problem``), saying which run it is in.

    Any other ValueError is returned as it is.
    """
    key, problem = getattr(exc, "key", None), getattr(exc, "problem", None)
    if key is None or problem is None:
        return exc
    return type(exc)(key, f"{problem} (in the sweep run {label})")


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
            est = task.spec.build().estimate()
        else:
            est = estimate(task.model, list(task.records), task.guess, **task.options)
    except Exception as exc:  # one bad run is recorded, not allowed to stop the sweep
        return {"status": Status.ERROR.value, "converged": False, "estimate": None,
                "error": f"{type(exc).__name__}: {exc}", "wall_time": time.perf_counter() - t0}
    return {"status": est.status, "converged": bool(est.converged), "estimate": est.to_dict(),
            "error": None, "wall_time": time.perf_counter() - t0}
