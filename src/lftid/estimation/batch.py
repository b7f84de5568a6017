"""Many starts of one estimation at once: :func:`estimate_many`.

A basin map or a multi-start study runs hundreds of estimations of one
model on one record set that differ only in their guesses. Run one by one
(:func:`lftid.estimate` in a loop), a small model pays numpy's cost per
call once per start and step. Here the starts advance in lock-step: each
step linearises, propagates and solves the least-squares problem of every
start still running in one batched call (:mod:`.batch_sensitivity`,
:mod:`.batch_lstsq`), and each start is judged by the engine's own rules
(:mod:`.engine`: the divergence test, the stopping rule, the step record),
so that it stops on its own criterion and leaves the batch, and its
:class:`~.result.Estimate` is the one :func:`lftid.estimate` returns for
its guess. The start (the simulation at the guesses) and the end (the
re-simulation and the Cramer-Rao bounds) are those of a run alone.

The batched path runs the plain procedures (``aids="none"``: QL2, tangent
hyperbolas, Kogan or any :class:`~.procedures.Procedure`). Options it does
not batch run start by start through :func:`lftid.estimate`, with the same
results: see :data:`BATCHED_ONLY_WITHOUT`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..models.base import Model
from ..models.delays import InputDelays
from ..models.lft import IllPosedLoopError
from ..numerics.heap import retained_heap
from ..numerics.threads import one_blas_thread
from ..record import Record
from ..status import Status
from .batch_linearize import ManyEvaluator
from .batch_lstsq import solve_steps
from .batch_sensitivity import ManySensitivity, step_sensitivity_many
from .engine import (
    _accept,
    _begin,
    _Candidate,
    _ended,
    _iterate,
    _rcond_checked,
    _result,
    _step_record,
    _Stop,
)
from .estimate import _check_memory, _prepare, estimate
from .lstsq import SingularInformationError
from .options import EstimateOptions
from .records import as_records
from .result import Estimate
from .sensitivity import CHUNK_STEPS
from .state import IterationState, Problem

__all__ = ["BATCHED_ONLY_WITHOUT", "BATCH_BYTES", "BATCH_MIN", "auto_batch_size",
           "estimate_many"]

#: The options under which :func:`estimate_many` runs start by start (each
#: through :func:`lftid.estimate`, the same results, no saving).
BATCHED_ONLY_WITHOUT = ("aids='auto' or an Auto", "damping", "levenberg_marquardt", "segments",
                        "continuation", "start other than 'simulation'", "weights='ml'",
                        "estimate_x0='auto'", "per_record", "measured_states",
                        "noise='process'", "a model with input delays",
                        "a record longer than CHUNK_STEPS integration steps")


def estimate_many(model: Model, records: Record | Sequence[Record], guesses: object, *,
                  names: Sequence[str] | None = None, batch_size: int | None = None,
                  **options: object) -> list[Estimate]:
    """Estimate from many guesses at once; one :class:`Estimate` per guess.

    Parameters
    ----------
    model : Model
        An :class:`~lftid.LFTModel` or :class:`~lftid.StateSpaceModel`.
    records : Record or sequence of Record
        The measured maneuvers, shared by every start.
    guesses : sequence of mapping, or array_like, shape (B, k)
        The starts: one mapping of parameter guesses per start (as
        :func:`lftid.estimate`'s ``guess``), or a 2-D array with one row
        per start and one column per name of ``names`` (without ``names``:
        every parameter, in the order of ``model.parameter_names``).
    names : sequence of str, optional
        With an array of guesses: the parameter of each column (every
        parameter of the model, in any order).
    batch_size : int, optional
        Most starts advanced together. Default: as many as keep one step's
        linear models within :data:`BATCH_BYTES`, and at least
        :data:`BATCH_MIN` (:func:`auto_batch_size`): a larger batch runs
        slower once its arrays leave the cache.
    **options
        The keywords of :func:`lftid.estimate`; ``aids`` defaults to
        ``"none"`` here (the plain procedure, which is what runs batched).

    Returns
    -------
    list of Estimate
        In the order of ``guesses``; each equal to
        ``lftid.estimate(model, records, guess, **options)`` (its iterates,
        costs, status and standard errors; the elapsed times differ).

    Raises
    ------
    ValueError
        An empty ``guesses``, an array of the wrong shape, a guess that
        misses a parameter (the message names the guess and the name), or
        any error :func:`lftid.estimate` gives for these options.
    TypeError
        A keyword :func:`lftid.estimate` does not take.

    Notes
    -----
    Runs start by start (through :func:`lftid.estimate`) with any of
    :data:`BATCHED_ONLY_WITHOUT`. The first call in a new environment
    compiles the batched kernels (numba, cached on disk after).
    """
    options.setdefault("aids", "none")
    guess_list = _guesses(model, guesses, names, options.get("per_record") is not None)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(
            batch_size, (int, np.integer)) or batch_size < 1):
        raise ValueError(f"`batch_size` must be a positive integer or None, got "
                         f"{batch_size!r}.")
    try:
        opts = EstimateOptions(**options)
    except TypeError as exc:
        raise TypeError(f"estimate_many: {exc}") from None
    recs = as_records(records)
    if _start_by_start(model, recs, opts):
        return [estimate(model, records, g, **options) for g in guess_list]
    with one_blas_thread(), retained_heap():
        _check_memory(model, recs, opts)
        prepared = []
        for i, g in enumerate(guess_list):
            try:
                prepared.append(_prepare(model, recs, g, opts))
            except ValueError as exc:
                raise ValueError(f"guesses[{i}]: {exc}") from None
        if any(rp.grid.n_steps > CHUNK_STEPS for rp in prepared[0][0].records):
            return [estimate(model, records, g, **options) for g in guess_list]
        size = int(batch_size) if batch_size is not None else auto_batch_size(prepared[0][0])
        out: list[Estimate] = []
        for k in range(0, len(prepared), size):
            out += _run_batch(prepared[k:k + size])
        return out


#: The bytes one batched step's linear models may take (:func:`auto_batch_size`): a few
#: MB, so that the batch's arrays stay in the caches between the numpy calls of a step.
#: Measured (7 x 7 maps, CPU, best of 3, a shared machine): the cubic damper ran 1.26x,
#: 1.32x and 1.19x faster than serially with 10, 20 and 49 starts a batch; 3 MiB gives 15.
BATCH_BYTES = 3 * 2**20
#: The fewest starts a batch takes by default: a large LFT whose estimated ``th`` are
#: single entries steps them together with one BLAS product per stage
#: (:func:`~lftid.numerics.linear_rk4_batch.rk4_linear_shared_kernel`), which pays for
#: the batch's arrays leaving the cache. Measured on the generic UAV (7 x 7 map): 1.07x,
#: 1.15x, 1.21x and 1.09x with 1, 4, 8 and 16 starts a batch.
BATCH_MIN = 8


def auto_batch_size(problem: Problem, limit: int = 256) -> int:
    """Starts per batch: ``BATCH_BYTES`` over one start's linear-model arrays, at least
    :data:`BATCH_MIN`, at most ``limit``.

    One start's step holds, at each of its E evaluation points, about
    ``n (4 + c + r)`` values (``Mx``'s low-rank factors, the forcing,
    the output rows; ``c`` estimated components, ``r`` outputs).
    """
    n = problem.model.n_states
    c = problem.w_free.size + max(rp.x_free.size for rp in problem.records)
    per_start = sum(8 * rp.ev.t.size * n * (4 + c + problem.model.n_outputs)
                    for rp in problem.records)
    return int(min(limit, max(BATCH_MIN, BATCH_BYTES // max(per_start, 1))))


def _guesses(model: Model, guesses: object, names: Sequence[str] | None,
             copies: bool = False) -> list[object]:
    """The guesses as a list of one mapping (or vector) per start, checked.

    ``copies``: parameters have per-record copies (a vector may be longer).
    """
    if isinstance(guesses, Mapping) or isinstance(guesses, str):
        raise ValueError("`guesses` must be a sequence of guesses (one mapping per start) or a "
                         f"2-D array; got a single {type(guesses).__name__}.")
    if names is not None:
        try:
            arr = np.asarray(guesses, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("`names` goes with a 2-D array of guesses (one row per start); "
                             "give mappings without `names`.") from None
        names = [str(v) for v in names]
        if arr.ndim != 2 or arr.shape[1] != len(names):
            raise ValueError(f"`guesses` must be a 2-D array of shape (starts, {len(names)}) "
                             f"for names {names}; got shape {arr.shape}.")
        if arr.shape[0] == 0:
            raise ValueError("`guesses` is empty: give at least one start.")
        unknown = [n for n in names if n not in model.parameter_names]
        if unknown:
            raise ValueError(f"`names` {unknown} are not parameters of the model "
                             f"{list(model.parameter_names)}.")
        return [dict(zip(names, map(float, row), strict=True)) for row in arr]
    try:
        out = list(guesses)
    except TypeError:
        raise ValueError(f"`guesses` must be a sequence of mappings or a 2-D array with "
                         f"`names`; got {type(guesses).__name__}.") from None
    if not out:
        raise ValueError("`guesses` is empty: give at least one start.")
    for i, g in enumerate(out):
        if isinstance(g, Mapping):
            missing = [n for n in model.parameter_names if n not in g]
            if missing:
                raise ValueError(f"guesses[{i}] has no value for {missing}; every parameter "
                                 "needs a guess (fixed ones stay at it).")
        elif np.ndim(g) != 1 or (np.size(g) != model.n_parameters and not copies):
            raise ValueError(f"guesses[{i}] must be a mapping of parameter names or a vector "
                             f"of {model.n_parameters} values {list(model.parameter_names)}; "
                             f"got {g!r}.")
    return out


def _start_by_start(model: Model, recs: list[Record], opts: EstimateOptions) -> bool:
    """Whether the options ask for what the batched path does not do."""
    return bool(opts.aids != "none" or opts.explicit_aids or opts.ml or opts.auto_x0
                or opts.per_record is not None or opts.measured_states is not None
                or opts.noise != "measurement" or isinstance(model, InputDelays))


def _run_batch(prepared: list[tuple[Problem, dict, dict]]) -> list[Estimate]:
    """Run the starts in lock-step; each leaves when its own rule ends it."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        states = []
        for problem, _g, _o in prepared:
            first = IterationState(problem, problem.w.copy(), tuple(problem.x0),
                                   tuple(np.zeros((rp.ev.t.size, problem.model.n_states))
                                         for rp in problem.records))
            states.append(_begin(first, "simulation"))
        live = [i for i, s in enumerate(states) if s.status is None]
        while live:
            going = []
            for i in live:
                s = states[i]
                st, spi = s.problem.stopping, s.problem.procedure.steps_per_iteration
                if s.n_steps + spi > st.max_steps:  # as engine._one_iteration
                    states[i] = replace(s, status=Status.MAX_STEPS, message=(
                        f"stopped after {s.n_steps} steps: the step limit max_steps = "
                        f"{st.max_steps} leaves no room for another iteration"))
                else:
                    states[i] = replace(s, n_iterations=s.n_iterations + 1)
                    going.append(i)
            if not going:
                break
            for i, (s, cand, err) in zip(going, _iterate_many([states[i] for i in going]),
                                         strict=True):
                if err is not None:
                    states[i] = _ended(s, err)
                    continue
                try:
                    states[i] = _accept(s, cand)
                except (_Stop, SingularInformationError, IllPosedLoopError,
                        FloatingPointError) as exc:
                    states[i] = _ended(s, exc)
            live = [i for i in going if states[i].status is None]
        return [_result(s, g, o) for s, (_p, g, o) in zip(states, prepared, strict=True)]


def _iterate_many(states: list[IterationState]
                  ) -> list[tuple[IterationState, _Candidate | None, Exception | None]]:
    """:func:`.engine._iterate` for every start, each step batched over them.

    A start whose step fails (singular, non-finite) leaves the iteration
    with its error; the others go on.
    """
    P = states[0].problem
    model, procedure = P.model, P.procedure
    spi = procedure.steps_per_iteration
    cw = P.w_free.size
    out: list = [None] * len(states)
    cur = list(states)
    members = list(range(len(states)))
    mevs = [ManyEvaluator(model, rp.ev.t, rp.ev.u, np.stack([s.x[r] for s in states]),
                          np.stack([s.problem.w_of(r, s.w) for s in states]))
            for r, rp in enumerate(P.records)]
    X0 = [np.stack([s.x0[r] for s in states]) for r in range(len(P.records))]
    inc: list[tuple[np.ndarray, np.ndarray]] | None = None
    stage_ws: list[list[np.ndarray]] = [[] for _ in states]
    for stage in range(1, spi + 1):
        try:
            sens = [step_sensitivity_many(model, procedure, rp.grid, rp.ev, mevs[r], X0[r],
                                          P.w_columns(r), rp.x_free,
                                          None if inc is None else inc[r][0],
                                          None if inc is None else inc[r][1])
                    for r, rp in enumerate(P.records)]
        except (SingularInformationError, FloatingPointError, IllPosedLoopError):
            # A model evaluation that fails for one start (an ill-posed loop) fails the
            # batched call: this iteration then runs start by start, from its beginning.
            for i in members:
                out[i] = _iterate(states[i])
            return out
        A, b = _assemble_many(P, sens)
        sols = solve_steps(A, b, P.labels())
        going, new_inc = [], [([], []) for _ in P.records]
        for j, i in enumerate(members):
            sol = sols[j]
            if isinstance(sol, Exception):
                out[i] = (cur[i], None, sol)
                continue
            s = replace(cur[i], n_steps=cur[i].n_steps + 1)
            w_new = s.w.copy()
            w_new[P.w_free] += sol.delta[:cw]
            stage_ws[i].append(w_new)
            new_x, new_x0, lin_res = [], [], []
            for r, rp in enumerate(P.records):
                d_r = P.record_delta(r, sol.delta)
                x0n = s.x0[r].copy()
                x0n[rp.x_free] += d_r[d_r.size - rp.x_free.size:]
                new_x0.append(x0n)
                new_x.append(sens[r].states(j, rp.ev, d_r))
                lin_res.append(rp.y - sens[r].y_part[j] - sens[r].Yz[j] @ d_r)
            rec = _step_record(s, stage, w_new, new_x0, sol, lin_res)
            s = _rcond_checked(replace(s, history=(*s.history, rec)), sol)
            if P.callback is not None:
                P.callback(rec)
            cur[i] = s
            if stage == spi:
                out[i] = (s, _Candidate(w_new, new_x0, new_x, stage_ws[i],
                                        sol.cost / P.n_samples), None)
                continue
            # Later steps keep z_k as the reference and x0_k as the start.
            going.append(j)
            for r in range(len(P.records)):
                new_inc[r][0].append(new_x[r] - mevs[r].X[j])
                new_inc[r][1].append(P.w_of(r, w_new) - mevs[r].W[j])
        if stage == spi or not going:
            break
        members = [members[j] for j in going]
        for r, mev in enumerate(mevs):
            mev.keep(going)
            X0[r] = X0[r][going]
        inc = [(np.stack(dx), np.stack(dw)) for dx, dw in new_inc]
    return out


def _assemble_many(P: Problem, sens: list[ManySensitivity]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`.engine._assemble` with a batch axis (no continuity rows: one shooting)."""
    ctot = int(P.column_offsets()[-1])
    blocks_A, blocks_b = [], []
    for r, (rp, s) in enumerate(zip(P.records, sens, strict=True)):
        B = s.Yz.shape[0]
        LY = np.einsum("nij,bnjc->bnic", rp.sqrt_weight, s.Yz)
        blocks_A.append(P.embed(r, LY).reshape(B, -1, ctot))
        res = np.where(rp.mask, rp.y - s.y_part, 0.0)
        blocks_b.append(np.einsum("nij,bnj->bni", rp.sqrt_weight, res).reshape(B, -1))
    return np.concatenate(blocks_A, axis=1), np.concatenate(blocks_b, axis=1)
