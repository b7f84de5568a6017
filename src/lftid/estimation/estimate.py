"""The public entry point: :func:`estimate`."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..grid import Grid
from ..models.base import Model
from ..record import Record
from .engine import Analysis, Problem, RecordProblem, Stopping, run
from .globalization import Backtracking, Blend, Continuation, LevenbergMarquardt, Segments
from .options import DEFAULTS
from .procedures import Procedure, get_procedure
from .result import Estimate, StepRecord

__all__ = ["estimate"]

ParamsLike = Mapping[str, float] | Sequence[float] | np.ndarray


def estimate(model: Model, records: Record | Sequence[Record], guess: ParamsLike, *,
             free: Sequence[str] | None = None,
             x0: ParamsLike | Sequence[ParamsLike] | None = None,
             estimate_x0: str | Sequence[str] | Sequence[Sequence[str]] = DEFAULTS.estimate_x0,
             method: str | Procedure = DEFAULTS.method, weights: object = None,
             refine: int = DEFAULTS.refine, max_step: float | None = None,
             tol: float = DEFAULTS.tol, stop: str = DEFAULTS.stop,
             cost_tol: float = DEFAULTS.cost_tol, max_steps: int = DEFAULTS.max_steps,
             bounds: Mapping[str, tuple[float, float]] | None = None,
             blowup: float = DEFAULTS.blowup, coloured_residuals: bool = False,
             rcond_warning: float = DEFAULTS.rcond_warning,
             auto_rcond: float = DEFAULTS.auto_rcond, damping: Backtracking | bool | None = None,
             levenberg_marquardt: LevenbergMarquardt | bool | None = None,
             segments: Segments | int | None = None, start: str | Blend = DEFAULTS.start,
             continuation: Continuation | None = None,
             callback: Callable[[StepRecord], None] | None = None) -> Estimate:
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
    guess : mapping or array_like, shape (nw,)
        Initial guesses of all parameters (fixed ones stay at these values).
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
    coloured_residuals : bool
        Correct the Cramer-Rao bounds for coloured residuals (Morelli-Klein).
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
    callback : callable, optional
        Called with each :class:`StepRecord` (for progress bars).

    Returns
    -------
    Estimate
        ``converged`` and ``status`` say whether and why it stopped; a
        diverging iteration returns ``converged=False`` and never raises.

    Examples
    --------
    >>> res = estimate(model, record, {"k": 1.5, "be": 20.0}, method="kogan")  # doctest: +SKIP
    >>> print(res.summary())  # doctest: +SKIP
    """
    if int(max_steps) != max_steps or max_steps < 1:
        raise ValueError(f"`max_steps` must be a positive integer, got {max_steps!r}.")
    args = dict(free=free, estimate_x0=estimate_x0, method=method, weights=weights,
                refine=refine, max_step=max_step, tol=tol, stop=stop, cost_tol=cost_tol,
                max_steps=int(max_steps), bounds=bounds, blowup=blowup,
                coloured_residuals=coloured_residuals, rcond_warning=rcond_warning,
                auto_rcond=auto_rcond, damping=damping,
                levenberg_marquardt=levenberg_marquardt, start=start, callback=callback)
    if continuation is not None:
        if not isinstance(continuation, Continuation):
            raise TypeError("`continuation` must be a Continuation.")
        return _with_continuation(model, _as_records(records), guess, x0, continuation,
                                  dict(args, segments=segments))
    if segments is not None and segments is not False:
        seg = segments if isinstance(segments, Segments) else Segments(count=int(segments))
        return _with_segments(model, _as_records(records), guess, x0, seg, args)
    problem, guess_d, options = _prepare(model, records, guess, x0, **args)
    return run(problem, guess_d, options, start=start)


def _prepare(model: Model, records, guess, x0, *, free, estimate_x0, method, weights, refine,
             max_step, tol, stop, cost_tol, max_steps, bounds, blowup, coloured_residuals,
             rcond_warning, auto_rcond, damping, levenberg_marquardt, start, callback):
    """Validate the arguments and build the engine's problem."""
    procedure = get_procedure(method)
    recs = _as_records(records)
    w = model.parameter_vector(guess, "guess")
    w_free = np.array(model.index_of("parameter", list(free)) if free is not None
                      else range(model.n_parameters), dtype=int)
    if free is not None and len(set(free)) != len(free):
        raise ValueError(f"`free` repeats names: {list(free)}.")
    x0s = _initial_states(model, x0, len(recs))
    auto = isinstance(estimate_x0, str) and estimate_x0 == "auto"
    x_free = _free_states(model, "none" if auto else estimate_x0, len(recs))
    if w_free.size == 0 and all(f.size == 0 for f in x_free) and not auto:
        raise ValueError("nothing to estimate: `free` is empty and `estimate_x0` is 'none'.")
    bounds = _check_bounds(model, bounds, w)
    for name, value in (("tol", tol), ("cost_tol", cost_tol), ("blowup", blowup)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"`{name}` must be a positive number, got {value!r}.")
    if stop not in ("parameters", "cost"):
        raise ValueError(f"`stop` must be 'parameters' or 'cost', got {stop!r}.")
    ml = isinstance(weights, str)
    if ml and weights != "ml":
        raise ValueError(f"`weights` must be an array or 'ml', got {weights!r}.")
    weight_list = _weights_per_record(None if ml else weights, len(recs))
    problems = []
    for r, rec in enumerate(recs):
        y, mask = _outputs_for(model, rec, r)
        grid = Grid.from_samples(rec.t, refine=refine, max_step=max_step)
        ev = grid.evaluation_points(rec)
        L = _sqrt_weights(weight_list[r], rec.n_samples, model.n_outputs, mask, r)
        problems.append(RecordProblem(rec, grid, ev, L, x_free[r], x0s[r].copy(),
                                      np.zeros((ev.t.size, model.n_states)), y, mask))
    stopping = Stopping(rule=stop, tol=float(tol), cost_tol=float(cost_tol),
                        max_steps=int(max_steps), blowup=float(blowup), bounds=bounds)
    for name, value in (("rcond_warning", rcond_warning), ("auto_rcond", auto_rcond)):
        if not (np.isfinite(value) and 0 < value < 1):
            raise ValueError(f"`{name}` must be in (0, 1), got {value!r}.")
    analysis = Analysis(ml=ml, coloured=bool(coloured_residuals),
                        rcond_warning=float(rcond_warning),
                        auto_x0=float(auto_rcond) if auto else None)
    if damping is True:
        damping = Backtracking()
    if levenberg_marquardt is True:
        levenberg_marquardt = LevenbergMarquardt()
    if damping not in (None, False) and not isinstance(damping, Backtracking):
        raise TypeError("`damping` must be a Backtracking or True.")
    if levenberg_marquardt not in (None, False) and not isinstance(levenberg_marquardt,
                                                                    LevenbergMarquardt):
        raise TypeError("`levenberg_marquardt` must be a LevenbergMarquardt or True.")
    problem = Problem(model, procedure, problems, w.copy(), w_free, stopping, analysis, callback,
                      damping=damping or None, regularization=levenberg_marquardt or None)
    options = dict(method=procedure.name, free=[model.parameter_names[i] for i in w_free],
                   estimate_x0="auto" if auto else [[model.state_names[i] for i in f]
                                                    for f in x_free],
                   x0=[v.tolist() for v in x0s], refine=refine, max_step=max_step, tol=tol,
                   stop=stop, cost_tol=cost_tol, max_steps=max_steps, bounds=bounds,
                   blowup=blowup, weights="ml" if ml else ("given" if weights is not None
                                                            else "identity"),
                   coloured_residuals=bool(coloured_residuals), auto_x0=auto,
                   damping=repr(damping) if damping else None,
                   levenberg_marquardt=repr(levenberg_marquardt) if levenberg_marquardt
                   else None, start=repr(start))
    guess_d = dict(zip(model.parameter_names, map(float, w), strict=True))
    return problem, guess_d, options


def _merge(first: Estimate, final: Estimate, note: str) -> Estimate:
    """The final estimate, with the history and counts of a preliminary phase in front."""
    hist = [replace(h, step=i + 1) for i, h in enumerate(first.history + final.history)]
    return replace(final, history=hist, n_steps=first.n_steps + final.n_steps,
                   n_iterations=first.n_iterations + final.n_iterations, guess=first.guess,
                   n_simulations=first.n_simulations + final.n_simulations,
                   cost_initial=first.cost_initial,
                   warnings=[note, *first.warnings, *final.warnings])


def _with_continuation(model, recs: list[Record], guess, x0, cont: Continuation,
                       args: dict) -> Estimate:
    """Fit the first fractions of the records, each from the previous estimate."""
    g, x0g, prev, notes = guess, x0, None, []
    for frac in cont.fractions:
        part = recs if frac == 1.0 else [_window(r, frac) for r in recs]
        window_args = args if frac == 1.0 or cont.max_steps is None else dict(
            args, max_steps=min(cont.max_steps, args["max_steps"]))
        res = estimate(model, part, g, x0=x0g, **window_args)
        notes.append(f"{frac:g}: {res.status} in {res.n_steps} steps")
        if frac < 1.0 and res.converged:
            g, x0g = res.params, [v.copy() for v in res.x0]
        prev = res if prev is None else _merge(prev, res, "")
    return replace(prev, warnings=["continuation over the record length: " + "; ".join(notes)]
                   + [w for w in prev.warnings if w])


def _window(rec: Record, frac: float) -> Record:
    t_end = rec.t[0] + frac * (rec.t[-1] - rec.t[0])
    n = max(3, int(np.searchsorted(rec.t, t_end, side="right")))
    return _slice(rec, 0, n)


def _slice(rec: Record, i0: int, i1: int, drop_first: bool = False) -> Record:
    y = None if rec.y is None else np.where(rec.mask, rec.y, np.nan)[i0:i1].copy()
    if drop_first and y is not None:
        y[0] = np.nan  # a shared boundary sample counts once, in the segment before
    u = rec._u_fun if rec._u_fun is not None else rec.u[i0:i1]
    return Record(rec.t[i0:i1], u, y, inputs=rec.input_names, outputs=rec.output_names,
                  interpolation=rec.interpolation, missing="drop", units=rec.units,
                  name=rec.name)


def _with_segments(model, recs: list[Record], guess, x0, seg: Segments, args: dict) -> Estimate:
    """Multiple shooting: estimate on segments with continuity penalties, then polish."""
    from ..simulate import integrate_fixed

    w = model.parameter_vector(guess, "guess")
    x0s = _initial_states(model, x0, len(recs))
    parts, x0_parts, free_parts, links, owners = [], [], [], [], []
    first_free = _free_states(model, args["estimate_x0"], len(recs)) \
        if args["estimate_x0"] != "auto" else [np.arange(model.n_states)] * len(recs)
    for r, rec in enumerate(recs):
        count = min(seg.count, max(1, (rec.n_samples - 1) // 2))
        cuts = np.linspace(0, rec.n_samples - 1, count + 1).round().astype(int)
        x_start = x0s[r]
        for s_i in range(count):
            part = _slice(rec, cuts[s_i], cuts[s_i + 1] + 1, drop_first=s_i > 0)
            if s_i > 0:
                links.append((len(parts) - 1, len(parts)))
            parts.append(part)
            owners.append(r)
            x0_parts.append(x_start.copy())
            free_parts.append([model.state_names[i] for i in first_free[r]] if s_i == 0
                              else list(model.state_names))
            # the next segment starts where this one's simulation at the guesses ends
            grid = Grid.from_samples(part.t, refine=args["refine"], max_step=args["max_step"])
            xn, _, ok, _ = integrate_fixed(model, w, x_start, grid, grid.evaluation_points(part))
            if ok and np.all(np.abs(xn[-1]) < 1e6 * (1 + np.abs(x0s[r]).max())):
                x_start = xn[-1]
    seg_args = dict(args, estimate_x0=free_parts)
    problem, guess_d, options = _prepare(model, parts, guess, x0_parts, **seg_args)
    n_tot = problem.n_samples
    rms = np.sqrt(np.mean(np.asarray(x0_parts) ** 2, axis=0))
    rms = np.where(rms > 1e-6 * max(rms.max(), 1e-300), rms, max(rms.max(), 1.0))
    scale = seg.penalty * np.sqrt(n_tot / max(len(links), 1)) / rms
    problem.continuity = [(a, b, scale) for a, b in links]
    problem.penalty_growth = seg.growth
    options["segments"] = repr(seg)
    res = run(problem, guess_d, options, start=args["start"])
    note = (f"multiple shooting: {len(parts)} segments, {res.status} in {res.n_steps} steps"
            f" ({res.message})")
    if not seg.polish or res.status not in ("converged", "max_steps"):
        return replace(res, warnings=[note, *res.warnings])
    first = [owners.index(r) for r in range(len(recs))]
    polish_args = dict(args, start="simulation")
    final = estimate(model, recs, res.params, x0=[res.x0[i] for i in first], **polish_args)
    return _merge(res, final, note + "; then single-shooting polish")


def _as_records(records: Record | Sequence[Record]) -> list[Record]:
    if isinstance(records, Record):
        return [records]
    recs = list(records)
    if not recs:
        raise ValueError("`records` is empty.")
    for i, r in enumerate(recs):
        if not isinstance(r, Record):
            raise TypeError(f"`records[{i}]` must be a Record, got {type(r).__name__}.")
    return recs


def _outputs_for(model: Model, rec: Record, r: int) -> tuple[np.ndarray, np.ndarray]:
    if rec.y is None:
        raise ValueError(f"record {r} ({rec.name!r}) has no measured outputs `y`.")
    if rec.n_inputs != model.n_inputs:
        raise ValueError(f"record {r} ({rec.name!r}) has {rec.n_inputs} inputs "
                         f"{list(rec.input_names)}; the model has {model.n_inputs} "
                         f"{list(model.input_names)}.")
    if rec.n_outputs != model.n_outputs:
        raise ValueError(f"record {r} ({rec.name!r}) has {rec.n_outputs} outputs "
                         f"{list(rec.output_names)}; the model has {model.n_outputs} "
                         f"{list(model.output_names)}.")
    order = np.arange(model.n_outputs)
    if set(rec.output_names) == set(model.output_names):
        order = np.array([rec.output_names.index(nm) for nm in model.output_names])
    y = np.where(rec.mask, rec.y, 0.0)[:, order]
    return y, rec.mask[:, order]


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


def _check_bounds(model: Model, bounds: Mapping | None, w: np.ndarray) -> dict | None:
    if bounds is None:
        return None
    out = {}
    for name, b in bounds.items():
        (i,) = model.index_of("parameter", [name])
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
