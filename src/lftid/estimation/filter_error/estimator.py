"""The filter error method: parameters, process noise and innovation covariance.

Each iteration (FEM.md, "the two-step iteration"):

1. ``R = 1/N sum nu nu'`` from the innovations at the current unknowns
   (skipped when ``R`` is given), with ``F`` compensated for the new ``R``
   (:func:`.noise.compensate`, ml_fem's ``fcompn``);
2. the linearized system ``A, C`` (the model's Jacobians averaged over the
   predicted states at the samples) and the steady-state gain
   (:func:`.gain.steady_gain`, exact in ``dK/dp``);
3. the steps of the procedure on the innovations with ``R`` fixed, each a
   weighted linear least-squares problem in the unknowns
   ``p = [free parameters; estimated entries of F; estimated x0]``:

   * step 1 (every procedure, "ql2" alone): Gauss-Newton,
     ``min sum (nu_k + dnu_k delta)' R^-1 (nu_k + dnu_k delta)``, with the
     exact sensitivities ``dnu/dp`` of the predictor-corrector
     (:mod:`.predictor`);
   * "kogan" (MATH.md 4.3): a second step with the sensitivities at the
     midpoint ``p_k + D/2`` of the first step ``D`` and the innovations at
     ``p_k``;
   * "tangent-hyperbolas" (MATH.md 4.2): a second step with
     ``dnu(p_k) + 1/2 d/de dnu(p_k + e D)``, the directional derivative of
     the sensitivities along ``D`` taken by a central difference of the
     exact first-order sensitivities (step ``1e-3 D``): what is
     approximated is that difference, not the gain's terms;

4. ``diag(K C) <= 1`` at the new unknowns (ml_fem's ``kcle1``): where the
   step leaves it (or leaves no steady-state gain), the step is recomputed
   with the violated rows of the linearized constraint as equalities
   (:func:`.noise.constrained_step`), and halved while still outside;
5. the step halved while it raises the cost at this ``R``
   (:func:`_descending`).

Before the first iteration ``R`` is made consistent with the guess's own
filter (:func:`_consistent_start`); ``R`` is full while ``F`` is non-zero
(:func:`_structure`).

The linearization point of the gain is the previous iterate's predicted
trajectory: within an iteration ``K`` is a function of the parameters and
``F`` alone, and its dependence through the trajectory is neglected (none
for a linear model). With ``F = 0`` the gain is zero, the innovations are
the output errors and the iteration is output error with ``Q = R^-1``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from ...grid import Grid
from ...models.base import Model
from ...numerics.heap import retained_heap
from ...numerics.threads import one_blas_thread
from ...record import Record
from ...status import Status
from ..covariance import cramer_rao, scaled_inverse, uncertainty_from
from ..lstsq import SingularInformationError, solve_step
from ..procedures import get_procedure
from ..records import as_records, outputs_for
from ..result import Estimate, StepRecord
from .bounds import information_with_r_estimated
from .extended_estimator import _RM_FLOOR, refine_extended
from .gain import GainError
from .noise import compensate, noise_structure
from .predictor import FilterRun, innovation_cost, innovation_covariance
from .problem import _gain, _labels, _Point, _rows, _runs, _Setup
from .safeguards import (
    _F_FLOOR,
    _MARGIN,
    _admissible_start,
    _consistent_start,
    _descending,
    _drop_vanishing_noise,
    _kc_limited,
    _limit_noise_step,
    _relative_change,
    _structure,
)
from .starts import best_of_starts, start_guesses

__all__ = ["estimate_filter_error"]

ParamsLike = Mapping[str, float] | Sequence[float] | np.ndarray

_TH_EPS = 1e-3  # relative step of the central difference along D (tangent hyperbolas)
#: Spread of the sample intervals, relative to their mean, taken as one interval
#: (time stamps printed to a few digits jitter by that much).
_UNIFORM = 1e-3


def _second_jacobian(s: _Setup, refs: list[np.ndarray], pt: _Point, R: np.ndarray,
                     delta: np.ndarray, runs: list[FilterRun], method: str
                     ) -> list[FilterRun]:
    """The sensitivities of the second step of Kogan or tangent hyperbolas."""
    def jac_at(d: np.ndarray) -> list[FilterRun]:
        q = pt.moved(s, d)
        g, dK, _ = _gain(s, refs, q, R, derivatives=True)
        return _runs(s, q, g, dK)

    if method == "kogan":
        return jac_at(0.5 * delta)
    plus, minus = jac_at(_TH_EPS * delta), jac_at(-_TH_EPS * delta)
    return [FilterRun(r.x_pred, r.x_filt, r.y_pred, r.nu,
                      r.dnu + 0.5 * (p.dnu - m.dnu) / (2.0 * _TH_EPS))
            for r, p, m in zip(runs, plus, minus, strict=True)]


def _setup(model: Model, records: Record | Sequence[Record], free: Sequence[str] | None,
           process_noise: object, estimate_noise: bool, estimate_x0: object, refine: int
           ) -> _Setup:
    recs = as_records(records)
    ys, grids, evs, dts = [], [], [], []
    for r, rec in enumerate(recs):
        y, mask = outputs_for(model, rec, r)
        if not np.all(mask):
            raise ValueError(f"record {r} ({rec.name!r}) has missing measurements; the filter "
                             "error method needs every output at every sample.")
        dt = np.diff(rec.t)
        if dt.size == 0 or np.ptp(dt) > _UNIFORM * dt.mean():
            raise ValueError(f"record {r} ({rec.name!r}) is not uniformly sampled (intervals "
                             f"{dt.min():.6g} to {dt.max():.6g} s); the steady-state gain needs "
                             "one sample interval.")
        dts.append(dt.mean())
        grid = Grid.from_samples(rec.t, refine=refine)
        ys.append(y)
        grids.append(grid)
        evs.append(grid.evaluation_points(rec))
    if np.ptp(dts) > _UNIFORM * np.mean(dts):
        raise ValueError(f"the records have different sample intervals {sorted(set(dts))} s; "
                         "the steady-state gain needs one.")
    if free is not None and len(set(free)) != len(free):
        raise ValueError(f"`free` repeats names: {list(free)}.")
    w_free = np.array(model.index_of("parameter", list(free)) if free is not None
                      else range(model.n_parameters), dtype=int)
    noise = noise_structure(model, process_noise, estimate_noise)
    x_free = _free_states(model, estimate_x0, len(recs))
    labels = _labels(model, w_free, noise, x_free)
    if not labels:
        raise ValueError("nothing to estimate: `free` is empty, `estimate_noise` is False and "
                         "`estimate_x0` is 'none'.")
    return _Setup(model, recs, grids, evs, ys, float(np.mean(dts)), w_free, noise, x_free,
                  labels)


def _free_states(model: Model, spec: object, n_rec: int) -> list[np.ndarray]:
    if isinstance(spec, str):
        if spec == "none":
            return [np.zeros(0, dtype=int)] * n_rec
        if spec == "all":
            return [np.arange(model.n_states)] * n_rec
        spec = [spec]
    idx = sorted(model.index_of("state", list(spec)))
    if len(set(idx)) != len(idx):
        raise ValueError(f"`estimate_x0` repeats states: {list(spec)}.")
    return [np.array(idx, dtype=int)] * n_rec


def _initial_states(model: Model, x0: object, n_rec: int) -> list[np.ndarray]:
    if isinstance(x0, Sequence) and len(x0) and isinstance(x0[0], (Mapping, Sequence,
                                                                   np.ndarray)):
        if len(x0) != n_rec:
            raise ValueError(f"`x0` gives {len(x0)} initial states; there are {n_rec} records.")
        return [model.state_vector(v, f"x0[{i}]") for i, v in enumerate(x0)]
    return [model.state_vector(x0) for _ in range(n_rec)]


def _fixed_r(R: object, r: int) -> np.ndarray | None:
    """``noise_covariance`` given as a matrix: R fixed; a structure name: None."""
    if isinstance(R, str):
        if R not in ("auto", "diagonal", "full"):
            raise ValueError("`noise_covariance` must be 'auto', 'diagonal', 'full' or an "
                             f"({r}, {r}) matrix, got {R!r}.")
        return None
    a = np.asarray(R, dtype=float)
    a = np.diag(a) if a.shape == (r,) else a
    if a.shape != (r, r) or not np.all(np.isfinite(a)) or not np.allclose(a, a.T) \
            or np.any(np.linalg.eigvalsh(a) <= 0):
        raise ValueError(f"`noise_covariance` must be a symmetric positive definite ({r}, {r}) "
                         f"matrix (or ({r},), its diagonal); got shape {a.shape}.")
    return a


def estimate_filter_error(model: Model, records: Record | Sequence[Record],
                          guess: ParamsLike, *, process_noise: object,
                          free: Sequence[str] | None = None, estimate_noise: bool = True,
                          x0: object = None, estimate_x0: str | Sequence[str] = "none",
                          method: str = "ql2", noise_covariance: object = "auto",
                          refine: int = 2, tol: float = 1e-6, max_iterations: int = 50,
                          callback: Callable[[StepRecord], None] | None = None,
                          gain: str = "steady", noise_starts: int = 1) -> Estimate:
    """Estimate parameters and process noise by the filter error method (FEM.md).

    Minimises ``J = 1/2 sum_k nu_k' R^-1 nu_k + N/2 ln det R`` over the
    parameters, the process-noise matrix ``F`` of ``x' = f(x, u, th) + F w``
    and the innovation covariance ``R``, with the innovations ``nu_k`` of a
    steady-state predictor-corrector (see the module's docstring).

    Parameters
    ----------
    model : Model
        An :class:`~lftid.LFTModel` or :class:`~lftid.StateSpaceModel`.
    records : Record or sequence of Record
        Uniformly sampled, every output measured, one sample interval.
    guess : mapping or array_like, shape (nw,)
        Initial guesses of all parameters.
    process_noise : mapping, array_like (n,) or (n, n)
        The guess of ``F`` [state units / s / sqrt(Hz)]: ``{state: value}`` or
        a diagonal, or a matrix whose non-zero pattern is the structure.
    free : sequence of str, optional
        The parameters to estimate (default all).
    estimate_noise : bool
        Estimate the non-zero entries of ``F`` (``False``: ``F`` fixed).
    x0 : mapping or array_like, or one per record, optional
        Initial-state guesses (default zero).
    estimate_x0 : {"none", "all"} or sequence of str
        Initial states to estimate, the same for every record.
    method : {"ql2", "tangent-hyperbolas", "th", "kogan"}
        The procedure (see the module's docstring for what each step does).
    noise_covariance : {"auto", "full", "diagonal"} or array_like (r, r)
        Re-estimate ``R`` each iteration with this structure, or keep it fixed.
        ``"auto"``: full while ``F`` is non-zero (process noise correlates the
        innovations of the outputs), diagonal once it is zero (the
        measurement noise of independent sensors, as output error assumes).
    refine : int
        RK4 steps per sample interval of the prediction.
    tol : float
        Converged when the largest relative change of the unknowns (and of
        the diagonal of a re-estimated ``R``) over an iteration is ``<= tol``.
    max_iterations : int
    callback : callable, optional
        Called with each :class:`~lftid.estimation.result.StepRecord`.
    gain : {"steady", "extended", "second-order"}
        ``"steady"``: one gain for the record, from the system linearized
        over it (the iteration of the module's docstring). ``"extended"``:
        that estimate, then an extended Kalman filter's likelihood maximised
        from it (:mod:`.extended_estimator`): a gain and an innovation
        covariance at every sample, for nonlinear models whose process
        noise acts differently along the record. Its unknowns add the
        measurement-noise variances ``R[output]``; ``noise_covariance`` is
        then that measurement-noise covariance, ``gain`` the mean gain.
        ``"second-order"``: the same with the prediction's mean carrying the
        second-order term ``1/2 tr(H_f P)`` (:func:`.extended.second_order_forcing`),
        which the extended filter leaves out.
    noise_starts : int
        Run the method from this many guesses of ``F`` and return the
        estimate of the lowest cost (:mod:`.starts`): the guess given, then
        each estimated entry of it 10 times larger, then each 10 times
        smaller (at most ``1 + 2 x`` entries). The likelihood can have local
        minima in ``F``; the warnings list what every start reached and say
        where the guess given ended at a higher cost. Costs that many runs;
        ``callback`` is called for the steps of each in turn.

    Returns
    -------
    Estimate
        ``process_noise`` holds ``F``'s estimated entries by label,
        ``noise_covariance`` ``R``, ``fitted`` the predicted outputs; the
        standard errors are Cramer-Rao bounds of the innovation form:
        ``(sum dnu' R^-1 dnu)^-1`` with ``R`` fixed, and with ``R``
        estimated the inverse of that information less the share ``R``'s
        own estimation takes (:mod:`.bounds`). ``cost`` is ``J/N``.

    Raises
    ------
    ValueError
        Bad options or records, naming them.
    """
    procedure = get_procedure(method)
    if gain not in ("steady", "extended", "second-order"):
        raise ValueError(f"`gain` must be 'steady', 'extended' or 'second-order', got "
                         f"{gain!r}.")
    if gain != "steady" and not isinstance(noise_covariance, str):
        raise ValueError(f"`gain={gain!r}` estimates the measurement-noise covariance; "
                         "`noise_covariance` must be 'auto', 'diagonal' or 'full'.")
    if procedure.name not in ("ql2", "tangent-hyperbolas", "kogan"):
        raise ValueError(f"the filter error method offers `method` 'ql2', 'tangent-hyperbolas' "
                         f"('th') and 'kogan', not {procedure.name!r}.")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"`max_iterations` must be a positive integer, got {max_iterations!r}.")
    if not tol > 0:
        raise ValueError(f"`tol` must be positive, got {tol!r}.")
    if noise_starts != 1:
        if not estimate_noise:
            raise ValueError("`noise_starts` > 1 starts the estimation of F from several "
                             "guesses; with estimate_noise=False F is fixed.")
        guesses = start_guesses(noise_structure(model, process_noise), noise_starts)
        return best_of_starts(lambda F: estimate_filter_error(
            model, records, guess, process_noise=F, free=free, x0=x0,
            estimate_x0=estimate_x0, method=method, noise_covariance=noise_covariance,
            refine=refine, tol=tol, max_iterations=max_iterations, callback=callback,
            gain=gain), guesses)
    s = _setup(model, records, free, process_noise, estimate_noise, estimate_x0, refine)
    R_fixed = _fixed_r(noise_covariance, model.n_outputs)
    structure = noise_covariance if isinstance(noise_covariance, str) else "fixed"
    pt = _Point(model.parameter_vector(guess, "guess"), s.noise.guess.copy(),
                _initial_states(model, x0, len(s.records)))
    guess_d = dict(zip(model.parameter_names, map(float, pt.w), strict=True))
    guess_d.update(zip(s.noise.labels, map(float, s.noise.values(pt.F)), strict=True))
    with one_blas_thread(), retained_heap(), \
            np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        est, s, pt, R, runs = _iterate(s, pt, R_fixed, structure, procedure.name, tol,
                                       int(max_iterations), callback, guess_d)
        if gain == "steady" or est.status == Status.DIVERGED:
            return est
        return refine_extended(s, pt, runs, _measurement_variances(s, pt, R, runs),
                               procedure.name, tol, int(max_iterations), est,
                               second_order=gain == "second-order")


def _measurement_variances(s: _Setup, pt: _Point, R: np.ndarray, runs: list[FilterRun]
                           ) -> np.ndarray:
    """The extended filter's first ``R_m``: ``diag(R - C P C')`` of the steady gain, floored."""
    g = _gain(s, [r.x_pred for r in runs], pt, R, derivatives=False)[0]
    return np.maximum(np.diag(g.measurement_noise), _RM_FLOOR * np.diag(R))


def _step_record(s: _Setup, pt: _Point, delta: np.ndarray, sol, R: np.ndarray, n_steps: int,
                 iteration: int, stage: int, t0: float) -> StepRecord:
    q = pt.moved(s, delta)
    params = dict(zip(s.model.parameter_names, map(float, q.w), strict=True))
    params.update(zip(s.noise.labels, map(float, s.noise.values(q.F)), strict=True))
    N = s.n_samples
    cost = 0.5 * sol.cost / N + 0.5 * float(np.linalg.slogdet(R)[1])
    return StepRecord(n_steps, iteration, stage, params, [v.tolist() for v in q.x0], cost,
                      sol.rcond, sol.rcond_scaled, time.perf_counter() - t0,
                      float(np.linalg.det(R)))


def _taken(rec: StepRecord, s: _Setup, pt: _Point) -> StepRecord:
    """``rec`` with the unknowns of the step actually taken."""
    params = dict(zip(s.model.parameter_names, map(float, pt.w), strict=True))
    params.update(zip(s.noise.labels, map(float, s.noise.values(pt.F)), strict=True))
    return replace(rec, params=params, x0=[v.tolist() for v in pt.x0])


def _iterate(s: _Setup, pt: _Point, R_fixed: np.ndarray | None, structure: str, method: str,
             tol: float, max_iterations: int, callback: Callable | None,
             guess: dict[str, float]
             ) -> tuple[Estimate, _Setup, _Point, np.ndarray, list[FilterRun]]:
    """The iteration of the module's docstring: the estimate where it ends, and its point."""
    t0 = time.perf_counter()
    warnings: list[str] = []
    pt, R, refs, g, runs, notes = _consistent_start(s, pt, R_fixed, structure)
    warnings += notes
    cost_initial = innovation_cost([r.nu for r in runs], R) / s.n_samples
    history: list[StepRecord] = []
    status, message, n_it, n_limited, n_halved = Status.MAX_STEPS, "", 0, 0, 0
    dropped: list[str] = []
    try:
        for n_it in range(1, max_iterations + 1):
            refs = [r.x_pred for r in runs]
            d_r = 0.0
            if R_fixed is None:
                R_new = innovation_covariance([r.nu for r in runs], _structure(structure, pt))
                d_r = _relative_change(np.diag(R), np.diag(R_new))
                if s.cf:
                    Fc = compensate(pt.F, g.C, R, R_new)
                    pt = _Point(pt.w, s.noise.matrix(s.noise.values(Fc)), pt.x0)
                R = R_new
                pt, note = _admissible_start(s, refs, pt, R)
                if note:
                    warnings.append(f"iteration {n_it}: {note}")
            g, dK, dKC = _gain(s, refs, pt, R, derivatives=True)
            runs = _runs(s, pt, g, dK)
            A, b = _rows(runs, R)
            j_old = innovation_cost([r.nu for r in runs], R)
            sol = solve_step(A, b, s.labels)
            history.append(_step_record(s, pt, sol.delta, sol, R, len(history) + 1, n_it, 1,
                                        t0))
            if method != "ql2":
                jac2 = _second_jacobian(s, refs, pt, R, sol.delta, runs, method)
                A = _rows(runs, R, jac2)[0]
                sol = solve_step(A, b, s.labels)
                history.append(_step_record(s, pt, sol.delta, sol, R, len(history) + 1, n_it,
                                            2, t0))
            if callback is not None:
                for rec in history[-(1 if method == "ql2" else 2):]:
                    callback(rec)
            delta = _limit_noise_step(s, pt, sol.delta)
            delta, limited = _kc_limited(s, refs, pt, R, delta, A, b, g, dKC)
            n_limited += limited
            delta, halved, at_new = _descending(s, refs, pt, R, delta, j_old)
            n_halved += halved > 0
            new = pt.moved(s, delta)
            change = _relative_change(pt.vector(s), new.vector(s))
            if delta is not sol.delta:  # the step taken: limited in F or by diag(KC) <= 1
                history[-1] = _taken(history[-1], s, new)
            pt = new
            s, pt, gone = _drop_vanishing_noise(s, pt)
            if gone:
                dropped += gone
                change = np.inf
                warnings.append(f"iteration {n_it}: {gone} fell below {_F_FLOOR:g} of the "
                                "guess and were set to 0: the data show no process noise "
                                "there")
            if gone or at_new is None:
                g = _gain(s, refs, pt, R, derivatives=False)[0]
                runs = _runs(s, pt, g, None)
            else:  # the gain and runs at the new point, as _descending found them
                g, runs = at_new
            if not np.all(np.isfinite(pt.vector(s))):
                raise FloatingPointError("the iterate became non-finite")
            if max(change, d_r) <= tol:
                status = Status.CONVERGED
                message = (f"max relative change of the unknowns {change:.3g} and of R "
                           f"{d_r:.3g} <= tol = {tol:g}")
                break
        else:
            message = f"stopped after max_iterations = {max_iterations} iterations"
    except SingularInformationError as exc:
        status = Status.SINGULAR if not history else Status.DIVERGED
        message = str(exc)
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        status, message = Status.DIVERGED, str(exc)
    if n_limited:
        warnings.append(f"the constraint diag(K C) <= 1 limited {n_limited} iteration(s)")
    if n_halved:
        warnings.append(f"the step was halved to lower the cost in {n_halved} iteration(s)")
    est = _result(s, pt, R, runs, status, message, method, n_it, history, cost_initial,
                  guess, warnings, structure)
    est.process_noise.update({k: 0.0 for k in dropped})
    return est, s, pt, R, runs


def _result(s: _Setup, pt: _Point, R: np.ndarray, runs: list[FilterRun], status: Status,
            message: str, method: str, n_it: int, history: list[StepRecord],
            cost_initial: float, guess: dict[str, float], warnings: list[str],
            structure: str) -> Estimate:
    """The estimate at ``pt``, with Cramer-Rao bounds of the innovation form."""
    model = s.model
    labels = s.labels
    c = len(labels)
    values = pt.vector(s)
    refs = [r.x_pred for r in runs]
    try:
        g, dK, _ = _gain(s, refs, pt, R, derivatives=True)
        if structure == "fixed":
            sens = _runs(s, pt, g, dK)
            L = np.linalg.inv(np.linalg.cholesky(R))
            # whitened by R: the sandwich of cramer_rao is then (sum dnu' R^-1 dnu)^-1
            unc = cramer_rao(labels, values, [np.einsum("ij,njc->nic", L, r.dnu)
                                              for r in sens],
                             [r.nu @ L.T for r in sens], [np.ones_like(r.nu, dtype=bool)
                                                          for r in sens], None)
        else:  # R estimated too: its share of the information is not the unknowns'
            V = information_with_r_estimated(s, pt, g, dK, R, _structure(structure, pt))
            unc = uncertainty_from(labels, values, V, scaled_inverse(V), R)
        cov, se, corr, flags = unc.covariance, unc.standard_errors, unc.correlation, unc.flags
        gain = g.K
        kc = np.diag(g.KC)
        bound = [f"{model.state_names[i]} ({kc[i]:.4f})" for i in np.flatnonzero(
            kc > 1.0 - 2.0 * _MARGIN)]
        if bound:
            warnings.append("diag(K C) is at its bound 1 for " + ", ".join(bound) + ": the "
                            "filter sets these states from their measurements, and the "
                            "implied measurement noise of those outputs is about zero")
    except (GainError, FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        warnings.append(f"no standard errors: the sensitivities at the estimate failed ({exc})")
        cov = corr = np.full((c, c), np.nan)
        se, flags, gain = np.full(c, np.nan), [], np.full((model.n_states, model.n_outputs),
                                                          np.nan)
    fvals = s.noise.values(pt.F)
    return Estimate(
        params=dict(zip(model.parameter_names, map(float, pt.w), strict=True)),
        x0=[v.copy() for v in pt.x0],
        free_parameters=[model.parameter_names[i] for i in s.w_free],
        free_states=[[model.state_names[i] for i in f] for f in s.x_free],
        converged=status == Status.CONVERGED, status=status, message=message, method=method,
        n_steps=len(history), n_iterations=n_it, history=history,
        cost=innovation_cost([r.nu for r in runs], R) / s.n_samples,
        cost_initial=float(cost_initial), n_samples=s.n_samples,
        state_names=list(model.state_names), output_names=list(model.output_names),
        guess=guess, fitted=[r.y_pred for r in runs],
        options=dict(noise="process", method=method, free=[model.parameter_names[i]
                                                          for i in s.w_free],
                     process_noise=pt.F.tolist(), noise_covariance=structure,
                     estimate_x0=[[model.state_names[i] for i in f] for f in s.x_free],
                     refine=int(np.diff(s.grids[0].sample_nodes[:2])[0])
                     if s.grids[0].sample_nodes.size > 1 else 1),
        labels=labels, covariance=cov,
        standard_errors=dict(zip(labels, map(float, se), strict=True)), correlation=corr,
        noise_covariance=R, det_r=float(np.linalg.det(R)), flags=list(flags),
        warnings=warnings, n_simulations=0,
        process_noise=dict(zip(s.noise.labels, map(float, fvals), strict=True)),
        gain=gain)

