"""The public entry point: :func:`estimate`."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..grid import Grid
from ..models.base import Model
from ..models.delays import InputDelays, bind_inputs
from ..numerics.heap import retained_heap
from ..numerics.threads import one_blas_thread
from ..record import Record
from .aids import Bounds, first_segment_states, step_aids, with_continuation, with_segments
from .budget import check_budget, estimate_budget
from .engine import Problem, RecordProblem, run, simulated_cost
from .equation_error import equation_error
from .filter_error.dispatch import check_noise, estimate_from_options
from .globalization import Backtracking, Blend, Continuation, LevenbergMarquardt, Segments
from .measured import forced_estimation
from .options import DEFAULTS, EstimateOptions
from .procedures import Procedure, get_procedure
from .records import as_records as _as_records
from .records import outputs_for as _outputs_for
from .result import Estimate, StepRecord
from .sharing import PerRecordSpec, Sharing, resolve_sharing
from .strategy import Auto, run_auto

__all__ = ["estimate", "estimate_with"]

ParamsLike = Mapping[str, float] | Sequence[float] | np.ndarray


#: The ``guess`` that asks for the equation-error start.
EQUATION_ERROR = "equation-error"


def estimate(model: Model, records: Record | Sequence[Record], guess: ParamsLike | str, *,
             free: Sequence[str] | None = None,
             x0: ParamsLike | Sequence[ParamsLike] | None = None,
             estimate_x0: str | Sequence[str] | Sequence[Sequence[str]] = DEFAULTS.estimate_x0,
             method: str | Procedure = DEFAULTS.method, weights: object = None,
             refine: int = DEFAULTS.refine, max_step: float | None = DEFAULTS.max_step,
             tol: float = DEFAULTS.tol, stop: str = DEFAULTS.stop,
             cost_tol: float = DEFAULTS.cost_tol, max_steps: int = DEFAULTS.max_steps,
             bounds: Mapping[str, tuple[float, float]] | None = None,
             blowup: float = DEFAULTS.blowup,
             coloured_residuals: bool | str = DEFAULTS.coloured_residuals,
             rcond_warning: float = DEFAULTS.rcond_warning,
             auto_rcond: float = DEFAULTS.auto_rcond, damping: Backtracking | bool | None = None,
             levenberg_marquardt: LevenbergMarquardt | bool | None = None,
             segments: Segments | int | None = None, start: str | Blend = DEFAULTS.start,
             continuation: Continuation | None = None, aids: str | Auto = DEFAULTS.aids,
             memory_limit: float | str | None = None,
             callback: Callable[[StepRecord], None] | None = None,
             per_record: PerRecordSpec = None,
             measured_states: str | Sequence[str] | Mapping[str, str] | None = None,
             noise: str = "measurement", process_noise: object = None,
             gain: str = "steady", noise_starts: int = 1) -> Estimate:
    """Estimate parameters and initial states by quasi-linearization.

    Minimises ``J = sum_i (y_i - yM_i)' Q_i (y_i - yM_i)`` (MATH.md eq. 5)
    over the estimated components of ``z0 = [x0; th; be]``.

    Parameters
    ----------
    model : Model
        An :class:`~lftid.LFTModel` or :class:`~lftid.StateSpaceModel`.
    records : Record or sequence of Record
        Measured maneuvers; parameters are shared, initial states are per
        record. Sample times need not be uniform.
    guess : mapping or array_like, shape (nw,), or "equation-error"
        Initial guesses of all parameters (fixed ones stay at these values).
        ``"equation-error"``: every parameter from
        :func:`~lftid.estimation.equation_error.equation_error` on these
        records with its defaults (every state must be measured), a start
        that needs no guess; the fixed ones stay at those values.
    free : sequence of str, optional
        The parameters to estimate (default: all).
    x0 : mapping, array_like or a sequence of them, optional
        Initial-state guesses: one for all records or one per record
        (default zero, as in the paper).
    estimate_x0 : {"none", "all", "auto"} or sequence of str, or one per record
        Which initial states to estimate. ``"auto"`` chooses them at the
        guesses by a rank-revealing (pivoted QR) order of their
        sensitivities, keeping the Rcond of the scaled V above ``auto_rcond``
        (:mod:`lftid.estimation.selection`); the choice is in
        ``Estimate.warnings`` and ``free_states``.
    method : str or Procedure
        ``"ql2"``, ``"tangent-hyperbolas"`` (``"th"``), ``"kogan"``,
        ``"kogan-eq42"``, ``"trapezoidal"`` or a user :class:`Procedure`.
    weights : array_like or "ml", optional
        ``Q``: shape (r,) (diagonal) or (r, r) for every sample, (N, r) or
        (N, r, r) per sample, or a list of those per record. Default identity.
        ``"ml"``: maximum-likelihood weighting for unknown measurement noise,
        ``Q = R^-1`` with diagonal ``R`` re-estimated from the residuals at
        every iteration; ``det(R)`` is reported.
    refine, max_step : int, float
        Integration grid: steps per sample interval, longest step [s].
    tol : float
        ``stop="parameters"``: converged when the max relative change of the
        estimated parameters over an iteration is ``<= tol`` (the paper: 1e-3).
    stop : {"parameters", "cost"}
        Stopping rule; ``"cost"`` uses the relative change of ``J/N``, ``<= cost_tol``.
    max_steps : int
        Most linear least-squares solves.
    bounds : mapping of str to (float, float), optional
        Bounds on parameters; leaving them counts as divergence.
    blowup : float
        Diverged when ``J/N`` exceeds ``blowup`` times its initial value.
    coloured_residuals : bool or str
        Correct the Cramer-Rao bounds for coloured residuals: ``True`` or
        ``"morelli-klein"`` (the textbook formula), ``"sidpac"`` (SIDPAC's
        ``m_colores``: unbiased lags, the same block at -k); see
        :mod:`lftid.estimation.covariance`.
    rcond_warning : float
        Warn when the Rcond of V (columns scaled to unit norm) falls below this.
    auto_rcond : float
        Threshold of ``estimate_x0="auto"``.
    damping : Backtracking or bool, optional
        Damp the update by a monotonicity test on the re-simulated cost
        (:mod:`lftid.estimation.globalization`); ``True`` for the defaults.
    levenberg_marquardt : LevenbergMarquardt or bool, optional
        Add an adaptive Levenberg-Marquardt term to eq. (30).
    segments : Segments or int, optional
        Multiple-shooting quasi-linearization with this many segments per record.
    start : {"simulation", "measured"} or Blend
        The first trajectory: the simulation at the guesses (the paper), or
        the measured outputs for the states they observe, or a blend.
    continuation : Continuation, optional
        Fit growing windows of the records, each from the previous estimate.
    aids : {"auto", "none"} or Auto
        ``"auto"`` (the default): the plain procedure, and only where it
        does not converge, aids chosen from the problem's structure, then
        restarts (:mod:`lftid.estimation.strategy`); where the plain
        procedure converges its result is returned unchanged.
        ``"none"``: the paper's procedures exactly. Aids given one by one
        (``damping``, ``levenberg_marquardt``, ``segments``, ``start``,
        ``continuation``) replace the automatic choice.
    memory_limit : float or str, optional
        Refuse the run, before it allocates anything, when its estimated
        peak memory is above this: bytes, a size such as ``"8 GiB"``, or
        ``"none"`` (no limit). Default: half the memory available when it
        starts (:mod:`lftid.estimation.budget`).
    callback : callable, optional
        Called with each :class:`StepRecord` (for progress bars).
    per_record : sequence of str or mapping, optional
        Parameters that belong to one record (:mod:`lftid.estimation.sharing`):
        ``["bias_q"]`` gives every record its own copy ``"bias_q[<record>]"``
        (the record's name, or its index where names repeat);
        ``{"bias_q": ["maneuver 1", 2]}`` gives those records (by name or
        index) copies and the others one shared ``"bias_q"``. Copies are
        reported in ``params``, ``standard_errors`` and the correlations;
        ``guess``, ``free`` and ``bounds`` take a parameter's name for all
        its copies or a copy's own name. Default: all shared.
    measured_states : str, sequence of str or mapping of str to str, optional
        States taken from their measurements instead of integrated
        (SIDPAC's ``ims``): each is fed in as a known forcing function from
        the record channel of its name, or ``{state: channel}`` (an output,
        else an input of the record), interpolated like the inputs. An
        output channel so used is no longer fitted. The result's states and
        outputs are the remaining ones; ``x0`` entries of measured states
        are ignored; by default, parameters acting only on their equations
        are held at their guesses (:mod:`lftid.estimation.measured`).
    noise : {"measurement", "process"}
        ``"process"``: the filter error method
        (:func:`~lftid.estimation.filter_error.estimate_filter_error`), with
        ``free``, ``x0``, ``estimate_x0``, ``method`` (QL2, tangent
        hyperbolas or Kogan), ``refine``, ``tol``, ``max_steps`` and
        ``callback`` as here; the aids and ``weights`` do not apply.
    process_noise : mapping or array_like, optional
        With ``noise="process"``: the guess of the process-noise matrix F,
        ``{state: value}``, a diagonal (n,) or a matrix (n, n) whose
        non-zero entries are estimated.
    gain : {"steady", "extended", "second-order"}
        With ``noise="process"``: one steady-state gain for the record, or
        an extended Kalman filter (a gain at every sample, for nonlinear
        models whose process noise acts differently along the record; it
        starts from the steady-state estimate and also estimates the
        measurement-noise variances ``R[output]``), or that filter with the
        second-order term of the prediction's mean.
    noise_starts : int
        With ``noise="process"``: the filter error method from this many
        guesses of F (the one given, then each estimated entry 10x larger,
        then 10x smaller), the estimate of the lowest cost returned and
        every start's cost in the warnings: the likelihood can have local
        minima in F (:mod:`lftid.estimation.filter_error.starts`).

    Returns
    -------
    Estimate
        ``converged`` and ``status`` say whether and why it stopped; a
        diverging iteration returns ``converged=False`` and never raises.

    Raises
    ------
    MemoryLimitError
        The run would need more memory than ``memory_limit`` (a
        ``ValueError``; the message names refine, the samples and the sizes).
    ValueError, TypeError
        Options that do not fit the model or the records.

    Examples
    --------
    >>> res = estimate(model, record, {"k": 1.5, "be": 20.0}, method="kogan")  # doctest: +SKIP
    >>> print(res.summary())  # doctest: +SKIP
    """
    if check_noise(noise, process_noise):
        unsupported = [k for k, v in (("per_record", per_record),
                                      ("measured_states", measured_states),
                                      ("a model with input delays",
                                       isinstance(model, InputDelays))) if v]
        if unsupported:
            raise ValueError(f"noise='process' (the filter error method) does not take "
                             f"{' or '.join(unsupported)}; leave it out or use "
                             "noise='measurement'.")
        with one_blas_thread(), retained_heap():
            return estimate_from_options(
                model, records, guess, process_noise=process_noise, free=free, x0=x0,
                estimate_x0=estimate_x0, method=method, weights=weights, refine=refine,
                tol=tol, max_steps=max_steps, callback=callback, gain=gain,
                noise_starts=noise_starts)
    if gain != "steady":
        raise ValueError(f"`gain` = {gain!r} chooses the filter of noise='process'; with "
                         "noise='measurement' there is none (leave it out).")
    if noise_starts != 1:
        raise ValueError(f"`noise_starts` = {noise_starts!r} starts the filter error method "
                         "from several guesses of F; with noise='measurement' there is no F "
                         "(leave it out).")
    opts = EstimateOptions(
        free=free, x0=x0, estimate_x0=estimate_x0, method=method, weights=weights,
        refine=refine, max_step=max_step, tol=tol, stop=stop, cost_tol=cost_tol,
        max_steps=max_steps, bounds=bounds, blowup=blowup,
        coloured_residuals=coloured_residuals, rcond_warning=rcond_warning,
        auto_rcond=auto_rcond, damping=damping, levenberg_marquardt=levenberg_marquardt,
        segments=segments, start=start, continuation=continuation, aids=aids,
        memory_limit=memory_limit, measured_states=measured_states, callback=callback,
        per_record=per_record, noise=noise, process_noise=process_noise, gain=gain,
        noise_starts=noise_starts)
    with one_blas_thread(), retained_heap():
        return estimate_with(model, records, guess, opts)


def estimate_with(model: Model, records: Record | Sequence[Record], guess: ParamsLike | str,
                  options: EstimateOptions) -> Estimate:
    """:func:`estimate` with its keywords gathered in an :class:`EstimateOptions`.

    The drivers of the aids (continuation, multiple shooting) call it again
    on windows or segments of the records, with options derived by
    :func:`dataclasses.replace`.
    """
    if options.noise != "measurement":
        # the filter error method has its own driver; this one is output error
        raise ValueError(f"estimate_with runs output error; noise={options.noise!r} is "
                         "estimate(..., noise='process').")
    if options.measured_states is not None:
        # the forced problem (lftid.models.forcing), estimated as any other
        forced = forced_estimation(model, records, options.measured_states, guess,
                                   free=options.free, estimate_x0=options.estimate_x0,
                                   weights=options.weights)
        return forced.report(estimate_with(forced.model, forced.records, guess, replace(
            options, measured_states=None, **forced.options)))

    def solve(recs: list[Record], g: object, x0: object, o: EstimateOptions) -> Estimate:
        return estimate_with(model, recs, g, replace(o, x0=x0))

    # a delayed model reads the records' inputs (and its delay bounds are checked)
    model = bind_inputs(model, _as_records(records), options.bounds)
    _check_memory(model, records, options)
    if isinstance(guess, str):
        if guess != EQUATION_ERROR:
            raise ValueError(f"`guess` must be a mapping, an array or {EQUATION_ERROR!r}; got "
                             f"{guess!r}.")
        guess = equation_error(model, records).params

    if options.strategy is not None:
        return _estimate_auto(model, records, guess, options, options.strategy)
    if options.continuation is not None:
        return with_continuation(_as_records(records), guess, options.x0, options, solve)
    if options.segments is not None:
        recs = _as_records(records)
        sharing = resolve_sharing(model, recs, options.per_record)
        w = sharing.vector(model, guess)
        x0s = _initial_states(model, options.x0, len(recs))
        first_free = first_segment_states(
            options.estimate_x0, lambda spec: _free_states(model, spec, len(recs)),
            model.n_states, len(recs))

        def prepare(parts: list[Record], x0_parts: list, o: EstimateOptions,
                    owners: list[int]):
            return _prepare(model, parts, guess, replace(o, x0=x0_parts),
                            sharing.for_parts(owners))

        return with_segments(model, recs, [sharing.w_of(r, w) for r in range(len(recs))],
                             x0s, first_free, options, prepare, run, solve)
    problem, guess_d, opts = _prepare(model, records, guess, options)
    return run(problem, guess_d, opts, start=options.start)


def _check_memory(model: Model, records: Record | Sequence[Record],
                  options: EstimateOptions) -> None:
    """Refuse, before any grid is made, a run past the memory limit (:mod:`.budget`)."""
    refine, max_step = options.refine, options.max_step
    try:
        if isinstance(refine, bool) or int(refine) != refine or refine < 1 or (
                max_step is not None and not max_step > 0):
            return  # Grid.from_samples says what is wrong with them
    except (TypeError, ValueError):
        return
    recs = _as_records(records)
    procedure = get_procedure(options.method)
    free = options.free
    cw = model.n_parameters if free is None else len(free)
    cx = model.n_states if options.auto_x0 else max(
        f.size for f in _free_states(model, options.estimate_x0, len(recs)))
    budget = estimate_budget(model, recs, procedure, refine=int(refine), max_step=max_step,
                             n_free_parameters=cw, n_free_states=cx)
    check_budget(budget, options.memory_limit, refine=int(refine), max_step=max_step)


def _estimate_auto(model: Model, records: Record | Sequence[Record], guess: ParamsLike,
                   options: EstimateOptions, settings: Auto) -> Estimate:
    """``aids="auto"``: the stages of :func:`.strategy.run_auto` on this problem."""
    recs = _as_records(records)
    plain = replace(options, aids="none")
    # the problem is checked (and bad input reported) before anything runs
    problem, _, _ = _prepare(model, recs, guess, plain)
    w = problem.w
    x0s = _initial_states(model, options.x0, len(recs))
    # with estimate_x0="auto" the estimated states are chosen later: none start measured
    estimated = [[] for _ in recs] if options.auto_x0 else [
        list(f) for f in _free_states(model, options.estimate_x0, len(recs))]
    names = problem.parameter_names

    def solve(wv: np.ndarray, x0v: list[np.ndarray], o: EstimateOptions) -> Estimate:
        g = dict(zip(names, map(float, wv), strict=True))
        return estimate_with(model, recs, g, replace(o, x0=[v.copy() for v in x0v]))

    return run_auto(settings, model, recs, w, x0s, [int(i) for i in problem.w_free],
                    estimated, plain, solve, lambda wv: simulated_cost(problem, wv, x0s),
                    sharing=problem.sharing)


def _prepare(model: Model, records: Record | Sequence[Record], guess: ParamsLike,
             opts: EstimateOptions, sharing: Sharing | None = None
             ) -> tuple[Problem, dict[str, float], dict]:
    """Check the options against the model and build the engine's problem.

    ``sharing``: that of the records the ones given are parts of (multiple
    shooting); default, that of ``opts.per_record`` on these records.
    Returns the problem, the guesses by name and the options as
    ``Estimate.options`` records them.
    """
    procedure = get_procedure(opts.method)
    recs = _as_records(records)
    free = opts.free
    if sharing is None:
        sharing = resolve_sharing(model, recs, opts.per_record)
    w = sharing.vector(model, guess)
    if free is not None and len(set(free)) != len(free):
        raise ValueError(f"`free` repeats names: {list(free)}.")
    w_free = (sharing.free(model, free) if not sharing.shared_only else
              np.array(model.index_of("parameter", list(free)) if free is not None
                       else range(model.n_parameters), dtype=int))
    x0s = _initial_states(model, opts.x0, len(recs))
    auto = opts.auto_x0
    x_free = _free_states(model, "none" if auto else opts.estimate_x0, len(recs))
    if w_free.size == 0 and all(f.size == 0 for f in x_free) and not auto:
        raise ValueError("nothing to estimate: `free` is empty and `estimate_x0` is 'none'.")
    bounds = _check_bounds(model, opts.bounds, w, sharing)
    opts.check()
    weight_list = _weights_per_record(None if opts.ml else opts.weights, len(recs))
    problems = []
    for r, rec in enumerate(recs):
        y, mask = _outputs_for(model, rec, r)
        grid = Grid.from_samples(rec.t, refine=opts.refine, max_step=opts.max_step)
        ev = grid.evaluation_points(rec)
        L = _sqrt_weights(weight_list[r], rec.n_samples, model.n_outputs, mask, r)
        problems.append(RecordProblem(rec, grid, ev, L, x_free[r], y, mask))
    stopping = opts.stopping(bounds)
    problem = Problem(model, procedure, tuple(problems), w.copy(),
                      tuple(v.copy() for v in x0s), w_free, stopping, opts.analysis(),
                      step_aids(opts.damping, opts.levenberg_marquardt,
                                Bounds(sharing.names, bounds)),
                      opts.callback, sharing=None if sharing.shared_only else sharing)
    recorded = _recorded_options(model, opts, procedure, w_free, x_free, x0s, bounds,
                                 sharing.names)
    if not sharing.shared_only:
        recorded.update(per_record=sharing.per_record,
                        record_parameters=sharing.record_parameters(model))
    return problem, dict(zip(sharing.names, map(float, w), strict=True)), recorded


def _recorded_options(model: Model, opts: EstimateOptions, procedure: Procedure,
                      w_free: np.ndarray, x_free: list[np.ndarray], x0s: list[np.ndarray],
                      bounds: dict | None, names: Sequence[str]) -> dict:
    """The options as ``Estimate.options`` keeps them, for repeating the run."""
    return dict(method=procedure.name, free=[names[i] for i in w_free],
                estimate_x0="auto" if opts.auto_x0 else [[model.state_names[i] for i in f]
                                                         for f in x_free],
                x0=[v.tolist() for v in x0s], refine=opts.refine, max_step=opts.max_step,
                tol=opts.tol, stop=opts.stop, cost_tol=opts.cost_tol,
                max_steps=opts.max_steps, bounds=bounds, blowup=opts.blowup,
                weights="ml" if opts.ml else ("given" if opts.weights is not None
                                              else "identity"),
                coloured_residuals=opts.analysis().coloured or False, auto_x0=opts.auto_x0,
                damping=repr(opts.damping) if opts.damping else None,
                levenberg_marquardt=repr(opts.levenberg_marquardt)
                if opts.levenberg_marquardt else None, start=repr(opts.start),
                aids=opts.aids if isinstance(opts.aids, str) else repr(opts.aids))


def _initial_states(model: Model, x0: object, n_rec: int) -> list[np.ndarray]:
    if x0 is None or isinstance(x0, Mapping):
        return [model.state_vector(x0) for _ in range(n_rec)]
    arr = np.asarray(x0, dtype=object)
    if arr.ndim == 1 and not isinstance(x0[0], (Mapping, Sequence, np.ndarray)):
        return [model.state_vector(x0) for _ in range(n_rec)]
    if len(x0) != n_rec:
        raise ValueError(f"`x0` gives {len(x0)} initial states; there are {n_rec} records.")
    return [model.state_vector(v, f"x0[{i}]") for i, v in enumerate(x0)]


def _free_states(model: Model, spec: object, n_rec: int) -> list[np.ndarray]:
    def one(s: object) -> np.ndarray:
        if isinstance(s, str):
            if s == "none":
                return np.zeros(0, dtype=int)
            if s == "all":
                return np.arange(model.n_states)
            s = [s]
        idx = model.index_of("state", list(s))
        if len(set(idx)) != len(idx):
            raise ValueError(f"`estimate_x0` repeats states: {list(s)}.")
        return np.array(sorted(idx), dtype=int)

    if isinstance(spec, str) or (isinstance(spec, Sequence) and all(isinstance(v, str)
                                                                   for v in spec)):
        if isinstance(spec, str) and spec not in ("none", "all") \
                and spec not in model.state_names:
            raise ValueError(f"`estimate_x0` must be 'none', 'all', a list of state names or "
                             f"one such list per record; got {spec!r}.")
        return [one(spec) for _ in range(n_rec)]
    spec = list(spec)
    if len(spec) != n_rec:
        raise ValueError(f"`estimate_x0` gives {len(spec)} lists; there are {n_rec} records.")
    return [one(s) for s in spec]


def _check_bounds(model: Model, bounds: Mapping | None, w: np.ndarray,
                  sharing: Sharing) -> dict | None:
    if bounds is None:
        return None
    names = list(sharing.names)
    if not sharing.shared_only:
        bounds = sharing.expand(model, bounds, "bounds")
    out = {}
    for name, b in bounds.items():
        i = names.index(name) if name in names else model.index_of("parameter", [name])[0]
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"`bounds[{name!r}]` must be a pair (low, high), got {b!r}.") \
                from None
        if not lo < hi:
            raise ValueError(f"`bounds[{name!r}]` = {b!r}: low must be below high.")
        if not lo <= w[i] <= hi:
            raise ValueError(f"the guess {name} = {w[i]:g} is outside its bounds [{lo:g}, "
                             f"{hi:g}].")
        out[name] = (lo, hi)
    return out


def _weights_per_record(weights: object, n_rec: int) -> list[object]:
    if isinstance(weights, (list, tuple)) and len(weights) == n_rec and n_rec > 1 and all(
            w is None or np.ndim(w) >= 1 for w in weights) and not np.isscalar(weights[0]):
        return list(weights)
    return [weights] * n_rec


def _sqrt_weights(Q: object, N: int, r: int, mask: np.ndarray, rec: int) -> np.ndarray:
    """``L_i`` with ``L_i' L_i = Q_i``, rows and columns of missing samples zeroed."""
    name = f"weights (record {rec})"
    if Q is None:
        Qf = np.broadcast_to(np.eye(r), (N, r, r)).copy()
    else:
        Qa = np.asarray(Q, dtype=float)
        if Qa.shape == (r,):
            Qf = np.broadcast_to(np.diag(Qa), (N, r, r)).copy()
        elif Qa.shape == (r, r):
            Qf = np.broadcast_to(Qa, (N, r, r)).copy()
        elif Qa.shape == (N, r):
            Qf = np.einsum("ni,ij->nij", Qa, np.eye(r))
        elif Qa.shape == (N, r, r):
            Qf = Qa.copy()
        else:
            raise ValueError(f"`{name}` has shape {Qa.shape}; expected ({r},), ({r}, {r}), "
                             f"({N}, {r}) or ({N}, {r}, {r}).")
        if not np.all(np.isfinite(Qf)):
            raise ValueError(f"`{name}` has non-finite entries.")
        if not np.allclose(Qf, np.swapaxes(Qf, 1, 2)):
            raise ValueError(f"`{name}` must be symmetric.")
    Qf = Qf * mask[:, :, None] * mask[:, None, :]
    lam, vec = np.linalg.eigh(Qf)
    if np.any(lam < -1e-12 * np.maximum(1.0, np.abs(lam).max(axis=1, keepdims=True))):
        i = int(np.flatnonzero(np.any(lam < 0, axis=1))[0])
        raise ValueError(f"`{name}` must be positive semi-definite; sample {i} has eigenvalue "
                         f"{lam[i].min():.3g}.")
    return np.sqrt(np.clip(lam, 0.0, None))[:, :, None] * np.swapaxes(vec, 1, 2)
