"""One loop for every quasi-linearization procedure (MATH.md sections 3 and 4).

An iteration of a procedure runs its steps (:attr:`Procedure.steps_per_iteration`):
each step linearises the model about the current iterate (:mod:`.linearize`),
propagates the particular solution and the estimated columns of the
fundamental matrix (:mod:`.propagate`, :mod:`.sensitivity`) and solves the
least-squares problem of eq. (30) (:mod:`.lstsq`). The new iterate is the
linear solution itself (eq. 29), not a re-simulation. The loop never names
a method.

With maximum-likelihood weighting the weighting ``Q = R^-1`` is renewed at
the start of every iteration from the residuals of the current iterate,
with ``R`` diagonal, as the output-error method does for outputs of unlike
units; ``det(R)`` is then the cost that matters and is reported.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..grid import EvaluationPoints, Grid
from ..models.base import Model
from ..models.lft import IllPosedLoopError
from ..record import Record
from ..simulate import integrate_fixed
from .covariance import Uncertainty, cramer_rao, noise_covariance
from .globalization import Backtracking, LevenbergMarquardt
from .linearize import Trajectory, _Evaluator
from .lstsq import SingularInformationError, StepSolution, solve_step
from .options import DEFAULTS
from .procedures import QL2, Procedure
from .result import Estimate, StepRecord, x0_label
from .selection import choose_initial_states
from .sensitivity import StepSensitivity, step_sensitivity
from .starting import StartFailed, starting_trajectories

__all__ = ["Problem", "RecordProblem", "Stopping", "run"]


@dataclass(frozen=True)
class Stopping:
    """Stopping and divergence rules.

    Attributes
    ----------
    rule : {"parameters", "cost"}
        ``"parameters"`` (the paper's): max relative change of the estimated
        parameters over an iteration ``<= tol``. ``"cost"``: relative change
        of the linear solution's ``J/N`` over an iteration ``<= cost_tol``.
    tol, cost_tol : float
    max_steps : int
        Most linear least-squares solves.
    blowup : float
        Diverged when ``J/N`` of a step exceeds ``blowup`` times the initial one.
    bounds : dict of str to (float, float)
        Diverged when an estimated parameter leaves its bounds.
    """

    rule: str = DEFAULTS.stop
    tol: float = DEFAULTS.tol
    cost_tol: float = DEFAULTS.cost_tol
    max_steps: int = DEFAULTS.max_steps
    blowup: float = DEFAULTS.blowup
    bounds: dict[str, tuple[float, float]] | None = None


@dataclass(frozen=True)
class Analysis:
    """What to compute besides the estimate.

    Attributes
    ----------
    ml : bool
        Maximum-likelihood weighting, ``Q = R^-1`` renewed every iteration.
    coloured : bool
        Correct the Cramer-Rao bounds for coloured residuals.
    rcond_warning : float
        Warn when the Rcond of the scaled V falls below this.
    auto_x0 : float or None
        ``estimate_x0="auto"``: least Rcond of the scaled V allowed.
    """

    ml: bool = False
    coloured: bool = False
    rcond_warning: float = 1e-12
    auto_x0: float | None = None


@dataclass
class RecordProblem:
    """One record's part of the problem and its current iterate."""

    record: Record
    grid: Grid
    ev: EvaluationPoints
    sqrt_weight: np.ndarray  # (N, r, r): L_i with Q_i = L_i' L_i, zero rows where missing
    x_free: np.ndarray  # indices of the estimated initial states
    x0: np.ndarray  # (n,) current initial state
    x: np.ndarray  # (E, n) current trajectory at the evaluation points
    y: np.ndarray  # (N, r) measurements, 0 where missing
    mask: np.ndarray  # (N, r) True where measured


@dataclass
class Problem:
    model: Model
    procedure: Procedure
    records: list[RecordProblem]
    w: np.ndarray
    w_free: np.ndarray
    stopping: Stopping
    analysis: Analysis
    callback: Callable[[StepRecord], None] | None = None
    damping: Backtracking | None = None
    regularization: LevenbergMarquardt | None = None
    #: continuity of multiple shooting: (segment, next segment, row weights (n,))
    continuity: list[tuple[int, int, np.ndarray]] = field(default_factory=list)
    penalty: float = 1.0
    penalty_growth: float = 1.0
    n_simulations: int = 0

    @property
    def n_samples(self) -> int:
        return sum(rp.record.n_samples for rp in self.records)

    def column_offsets(self) -> np.ndarray:
        """Where each record's initial-state columns start among the unknowns.

        The unknowns are the shared parameters (``offsets[0]`` of them), then
        the estimated initial states of record r in
        ``offsets[r]:offsets[r + 1]``.
        """
        return np.cumsum([self.w_free.size] + [rp.x_free.size for rp in self.records])

    def embed(self, r: int, Y: np.ndarray) -> np.ndarray:
        """Record r's columns ``[parameters, its states]`` placed among all unknowns."""
        off = self.column_offsets()
        cw = self.w_free.size
        full = np.zeros((*Y.shape[:-1], int(off[-1])))
        full[..., :cw] = Y[..., :cw]
        full[..., off[r]:off[r + 1]] = Y[..., cw:]
        return full

    def labels(self) -> list[str]:
        names = [self.model.parameter_names[i] for i in self.w_free]
        for r, rp in enumerate(self.records):
            names += [x0_label(r, self.model.state_names[i]) for i in rp.x_free]
        return names


class _Stop(Exception):
    def __init__(self, status: str, message: str):
        super().__init__(message)
        self.status, self.message = status, message


def _weighted(rp: RecordProblem, residual: np.ndarray) -> np.ndarray:
    """``L_i e_i`` for every sample, missing measurements left out."""
    return np.einsum("nij,nj->ni", rp.sqrt_weight, np.where(rp.mask, residual, 0.0))


def _weighted_cost(rp: RecordProblem, y_model: np.ndarray) -> float:
    if not np.all(np.isfinite(y_model[rp.mask])):
        return np.inf
    e = _weighted(rp, rp.y - y_model)
    return float(np.sum(e * e))


def _set_ml_weights(problem: Problem, residuals: Sequence[np.ndarray]) -> np.ndarray:
    """``Q = R^-1`` with diagonal ``R`` from the residuals; returns ``R``."""
    R = noise_covariance(residuals, [rp.mask for rp in problem.records])
    L = np.diag(1.0 / np.sqrt(np.diag(R)))
    for rp in problem.records:
        rp.sqrt_weight = L[None, :, :] * rp.mask[:, None, :]
    return R


def _det_r(residuals: Sequence[np.ndarray], problem: Problem) -> float:
    return float(np.prod(np.diag(noise_covariance(residuals,
                                                  [rp.mask for rp in problem.records]))))


def simulate_cost(problem: Problem, w: np.ndarray, x0s: Sequence[np.ndarray]
                  ) -> tuple[float, list[np.ndarray], list[np.ndarray]]:
    """J/N of the nonlinear model on the estimator's grid; outputs and trajectories."""
    model = problem.model
    total, fitted, trajs, ends = 0.0, [], [], []
    problem.n_simulations += 1
    for rp, x0 in zip(problem.records, x0s, strict=True):
        x_nodes, x_mids, ok, msg = integrate_fixed(model, w, x0, rp.grid, rp.ev)
        if not ok:
            raise _Stop("failed", f"record {rp.record.name!r}: {msg}")
        s = rp.grid.sample_nodes
        y = model.output(rp.record.t, x_nodes[s], w, rp.ev.u[s])
        total += _weighted_cost(rp, y)
        fitted.append(y)
        trajs.append(rp.ev.states(x_nodes, x_mids))
        ends.append(x_nodes[-1])
    for a, b, scale in problem.continuity:
        gap = problem.penalty * scale * (ends[a] - x0s[b])
        total += float(gap @ gap)
    return total / problem.n_samples, fitted, trajs


def _sensitivities(problem: Problem, refs: list[Trajectory], increments: list[Trajectory] | None,
                   evaluators: list[_Evaluator] | None = None) -> list[StepSensitivity]:
    model = problem.model
    out = []
    for r, rp in enumerate(problem.records):
        out.append(step_sensitivity(model, problem.procedure, rp.grid, rp.ev, refs[r], rp.x0,
                                    problem.w_free, rp.x_free,
                                    None if increments is None else increments[r],
                                    None if evaluators is None else evaluators[r]))
    return out


def _assemble(problem: Problem, sens: list[StepSensitivity]) -> tuple[np.ndarray, np.ndarray]:
    """Stack the weighted rows of all records; parameters are shared columns.

    With multiple shooting, each continuity condition ``x_s(t_end) = x0_{s+1}``
    adds penalty rows; both sides are linear in the unknowns of the step.
    """
    cw = problem.w_free.size
    offsets = problem.column_offsets()
    ctot = int(offsets[-1])
    blocks_A, blocks_b = [], []
    for r, (rp, s) in enumerate(zip(problem.records, sens, strict=True)):
        LY = np.einsum("nij,njc->nic", rp.sqrt_weight, s.Yz)
        blocks_A.append(problem.embed(r, LY).reshape(-1, ctot))
        blocks_b.append(_weighted(rp, rp.y - s.y_part).reshape(-1))
    n = problem.model.n_states
    for a, b, scale in problem.continuity:
        wgt = problem.penalty * scale[:, None]
        end = sens[a].propagation.nodes[-1]  # (n, 1 + c_a): x_end = end[:, 0] + end[:, 1:] d_a
        rows = np.zeros((n, ctot))
        rows[:, :cw] = end[:, 1:1 + cw]
        rows[:, offsets[a]:offsets[a + 1]] = end[:, 1 + cw:]
        nxt = problem.records[b]
        rows[nxt.x_free, offsets[b] + np.arange(nxt.x_free.size)] -= 1.0
        blocks_A.append(wgt * rows)
        blocks_b.append(-(problem.penalty * scale) * (end[:, 0] - nxt.x0))
    A, b = np.concatenate(blocks_A), np.concatenate(blocks_b)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        raise FloatingPointError("the linearised model produced non-finite sensitivities or "
                                 "residuals (the trajectory diverged)")
    return A, b


def _record_deltas(problem: Problem, delta: np.ndarray) -> list[np.ndarray]:
    """Split the solution into ``[parameters; initial states]`` of each record."""
    cw = problem.w_free.size
    off = problem.column_offsets()
    return [np.concatenate([delta[:cw], delta[off[r]:off[r + 1]]])
            for r in range(len(problem.records))]


def _choose_x0(problem: Problem, rcond_min: float) -> str:
    """``estimate_x0="auto"``: pick each record's initial states at the guesses."""
    n = problem.model.n_states
    refs = [Trajectory(rp.x, problem.w) for rp in problem.records]
    notes = []
    for r, (rp, ref) in enumerate(zip(problem.records, refs, strict=True)):
        s = step_sensitivity(problem.model, QL2, rp.grid, rp.ev, ref, rp.x0, problem.w_free,
                             np.arange(n))
        LY = np.einsum("nij,njc->nic", rp.sqrt_weight, s.Yz).reshape(-1, s.Yz.shape[2])
        cw = problem.w_free.size
        chosen, rconds = choose_initial_states(LY[:, :cw], LY[:, cw:], rcond_min)
        rp.x_free = np.sort(chosen)
        names = [problem.model.state_names[i] for i in chosen]
        notes.append(f"record {rp.record.name or r}: {names} (scaled Rcond "
                     f"{rconds[-1] if rconds else float('nan'):.3g})")
    return "estimate_x0='auto' chose " + "; ".join(notes)


@dataclass
class _Candidate:
    """The outcome of one iteration of the procedure (all its steps)."""

    w: np.ndarray
    x0: list[np.ndarray]
    x: list[np.ndarray]
    stage_ws: list[np.ndarray]
    cost_lin: float


def _iterate(problem: Problem, w: np.ndarray, lam: float, history: list[StepRecord],
             counters: dict, warnings: list[str], t_start: float) -> _Candidate:
    """Run the steps of one iteration from the current iterate; record each step."""
    model = problem.model
    proc = problem.procedure
    an = problem.analysis
    cw = problem.w_free.size
    refs = [Trajectory(rp.x, w) for rp in problem.records]
    evaluators = [_Evaluator(model, rp.ev.t, rp.ev.u, ref)
                  for rp, ref in zip(problem.records, refs, strict=True)]
    x0_ref = [rp.x0.copy() for rp in problem.records]
    increments = None
    stage_ws: list[np.ndarray] = []
    for stage in range(1, proc.steps_per_iteration + 1):
        sens = _sensitivities(problem, refs, increments, evaluators)
        sol: StepSolution = solve_step(*_assemble(problem, sens), problem.labels(),
                                       levenberg_marquardt=lam)
        counters["steps"] += 1
        w_new = w.copy()
        w_new[problem.w_free] += sol.delta[:cw]
        stage_ws.append(w_new)
        new_x, new_x0, lin_res = [], [], []
        for r, (rp, d_r) in enumerate(zip(problem.records, _record_deltas(problem, sol.delta),
                                          strict=True)):
            x0n = x0_ref[r].copy()
            x0n[rp.x_free] += d_r[cw:]
            new_x0.append(x0n)
            new_x.append(sens[r].propagation.states(rp.ev, d_r))
            lin_res.append(rp.y - sens[r].y_part - sens[r].Yz @ d_r)
        cost_lin = sol.cost / problem.n_samples
        rec = StepRecord(counters["steps"], counters["iterations"], stage,
                         dict(zip(model.parameter_names, map(float, w_new), strict=True)),
                         [v.tolist() for v in new_x0], cost_lin, sol.rcond, sol.rcond_scaled,
                         time.perf_counter() - t_start, _det_r(lin_res, problem))
        history.append(rec)
        if sol.rcond_scaled < an.rcond_warning and not counters["warned"]:
            counters["warned"] = True
            warnings.append(
                f"Rcond of V fell to {sol.rcond:.3g} (scaled {sol.rcond_scaled:.3g}, "
                f"below {an.rcond_warning:g}) at step {counters['steps']}: some estimated "
                "components are barely identifiable; see lftid.sensitivity")
        if problem.callback is not None:
            problem.callback(rec)
        if stage < proc.steps_per_iteration:
            # Later steps keep z_k as the reference and x0_k as the start.
            increments = [Trajectory(xn - ref.x, w_new - ref.w)
                          for xn, ref in zip(new_x, refs, strict=True)]
    return _Candidate(w_new, new_x0, new_x, stage_ws, cost_lin)


def _within_bounds(problem: Problem, w: np.ndarray) -> bool:
    names = problem.model.parameter_names
    return all(lo <= w[names.index(k)] <= hi
               for k, (lo, hi) in (problem.stopping.bounds or {}).items())


def _nonlinear_cost(problem: Problem, w: np.ndarray, x0s: list[np.ndarray]):
    """Merit of a point: the re-simulated cost (inf where the simulation fails)."""
    try:
        cost, _, trajs = simulate_cost(problem, w, x0s)
    except (_Stop, IllPosedLoopError):
        return np.inf, None
    return (cost if np.isfinite(cost) else np.inf), trajs


def _globalize(problem: Problem, w: np.ndarray, cand: _Candidate, merit: float,
               counters: dict) -> tuple[str, np.ndarray, list[np.ndarray], list[np.ndarray],
                                        float]:
    """Accept, damp or reject a candidate by the re-simulated cost.

    Returns ``(verdict, w, x0s, trajectories, merit)`` with verdict
    ``"full"`` (the undamped step, trajectory = the linear solution as in
    the plain procedure), ``"damped"`` (trajectory = the re-simulation at
    the shortened step) or ``"rejected"``.
    """
    x0_k = [rp.x0 for rp in problem.records]
    tol = 1e-10 * max(merit, 1e-300) if np.isfinite(merit) else 0.0
    if _within_bounds(problem, cand.w):
        m_new, _ = _nonlinear_cost(problem, cand.w, cand.x0)
        if m_new <= merit + tol:
            return "full", cand.w, cand.x0, cand.x, m_new
    if problem.damping is not None:
        alpha = problem.damping.shrink
        while alpha >= problem.damping.min_step:
            w_a = w + alpha * (cand.w - w)
            x0_a = [a + alpha * (b - a) for a, b in zip(x0_k, cand.x0, strict=True)]
            if _within_bounds(problem, w_a):
                m_a, trajs = _nonlinear_cost(problem, w_a, x0_a)
                if m_a <= merit + tol and trajs is not None:
                    counters["damped"] += 1
                    return "damped", w_a, x0_a, trajs, m_a
            alpha *= problem.damping.shrink
    return "rejected", w, x0_k, [rp.x for rp in problem.records], merit


def run(problem: Problem, guess: dict[str, float], options: dict,
        start: object = "simulation") -> Estimate:
    """Iterate the procedure until a stopping rule holds.

    Overflow on a diverging iterate is expected and is detected by explicit
    finiteness checks, which end the run with a reason; numpy's floating-point
    warnings are therefore silenced here.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _run(problem, guess, options, start)


def _run(problem: Problem, guess: dict[str, float], options: dict, start: object) -> Estimate:
    model = problem.model
    proc = problem.procedure
    st = problem.stopping
    an = problem.analysis
    history: list[StepRecord] = []
    warnings: list[str] = []
    t_start = time.perf_counter()
    status, message = "max_steps", ""
    counters = {"steps": 0, "iterations": 0, "warned": False, "damped": 0, "rejected": 0}
    w = problem.w.copy()
    cost_prev = np.inf
    globalized = problem.damping is not None or problem.regularization is not None
    lm = problem.regularization
    # The aids act only where the plain step fails its test: lambda starts at 0
    # and the step at full length, so a start from which the plain procedure
    # descends follows the plain procedure's path.
    lam = 0.0
    try:
        try:
            fitted, note = starting_trajectories(problem, w, start)
        except StartFailed as exc:
            raise _Stop("failed", str(exc)) from None
        if an.ml:
            _set_ml_weights(problem, [rp.y - f for rp, f in zip(problem.records, fitted,
                                                                 strict=True)])
        cost_initial = sum(_weighted_cost(rp, f) for rp, f in
                           zip(problem.records, fitted, strict=True)) / problem.n_samples
        if note:
            warnings.append(note)
        # divergence is judged against the larger of the start's cost and the
        # cost of a zero model (a start from the data itself may fit it exactly)
        blowup_ref = max(cost_initial, sum(float(np.sum(_weighted(rp, rp.y) ** 2))
                                           for rp in problem.records) / problem.n_samples)
        if an.auto_x0 is not None:
            warnings.append(_choose_x0(problem, an.auto_x0))
        merit = _nonlinear_cost(problem, w, [rp.x0 for rp in problem.records])[0] \
            if globalized else np.inf
    except _Stop as stop:
        return _result(problem, guess, history, "failed",
                       f"the initial trajectory (simulation at the guesses) failed: "
                       f"{stop.message}", 0, 0, np.nan, options, warnings)
    except IllPosedLoopError as exc:
        return _result(problem, guess, history, "failed", f"at the guesses: {exc}", 0, 0,
                       np.nan, options, warnings)
    try:
        while True:
            if counters["steps"] + proc.steps_per_iteration > st.max_steps:
                status = "max_steps"
                message = (f"stopped after {counters['steps']} steps: the step limit "
                           f"max_steps = {st.max_steps} leaves no room for another iteration")
                break
            counters["iterations"] += 1
            if an.ml and counters["iterations"] > 1:
                s = [rp.grid.sample_nodes for rp in problem.records]
                _set_ml_weights(problem, [
                    rp.y - model.output(rp.record.t, rp.x[si], w, rp.ev.u[si])
                    for rp, si in zip(problem.records, s, strict=True)])
                if globalized:
                    merit = _nonlinear_cost(problem, w, [rp.x0 for rp in problem.records])[0]
            x0_before = [rp.x0.copy() for rp in problem.records]
            try:
                cand = _iterate(problem, w, lam, history, counters, warnings, t_start)
            except (SingularInformationError, FloatingPointError):
                # A regularised step can pass where the plain one is singular or
                # overflows: with Levenberg-Marquardt that is a rejected iteration.
                if lm is None or lam * lm.increase > lm.maximum:
                    raise
                counters["rejected"] += 1
                lam = max(lam * lm.increase, lm.initial)
                continue
            if not globalized:
                _check_divergence(problem, cand.w, cand.x, cand.cost_lin, blowup_ref)
                verdict, w_acc, x0_acc, x_acc = "full", cand.w, cand.x0, cand.x
            else:
                if not (np.all(np.isfinite(cand.w)) and all(np.all(np.isfinite(x))
                                                            for x in cand.x)):
                    verdict, w_acc, x0_acc, x_acc = "rejected", w, None, None
                elif lam == 0.0 and _within_bounds(problem, cand.w) and _converged(
                        st, w, cand.stage_ws, problem, cost_prev, cand.cost_lin, x0_before,
                        cand.x0)[0]:
                    # A plain step within the stopping tolerance ends the iteration as
                    # it would end the plain procedure; the merit test would only see
                    # the round-off of re-simulating at the minimum.
                    verdict, w_acc, x0_acc, x_acc = "full", cand.w, cand.x0, cand.x
                    merit_new = merit
                else:
                    verdict, w_acc, x0_acc, x_acc, merit_new = _globalize(
                        problem, w, cand, merit, counters)
                if verdict == "rejected":
                    counters["rejected"] += 1
                    if lm is not None and lam * lm.increase <= lm.maximum:
                        lam = max(lam * lm.increase, lm.initial)
                        continue
                    raise _Stop("stalled", "no step along the update lowers the re-simulated "
                                           "cost (a local minimum of the merit, or a guess "
                                           "the aids cannot rescue)")
                merit = merit_new
                if lm is not None:
                    lam = lam * lm.decrease if lam * lm.decrease >= lm.minimum else 0.0
            for rp, xn, x0n in zip(problem.records, x_acc, x0_acc, strict=True):
                rp.x, rp.x0 = xn, x0n
            w_old, w = w, w_acc
            if verdict == "damped":
                cost_prev = np.inf
                continue  # a damped step is never a converged one
            done, why = _converged(st, w_old, cand.stage_ws, problem, cost_prev,
                                   cand.cost_lin, x0_before, x0_acc)
            cost_prev = cand.cost_lin
            if problem.continuity:
                problem.penalty *= problem.penalty_growth
            if done:
                status, message = "converged", why
                break
    except _Stop as stop:
        status, message = stop.status, stop.message
    except SingularInformationError as exc:
        if counters["steps"] == 0:
            status, message = "singular", str(exc)
        else:
            # V was regular at the guess: the iterate has run into a region
            # where the outputs no longer tell the parameters apart.
            status = "diverged"
            message = f"V became numerically singular at step {counters['steps'] + 1}: {exc}"
    except IllPosedLoopError as exc:
        status, message = "failed", str(exc)
    except FloatingPointError as exc:
        status, message = "diverged", str(exc)
    problem.w = w
    if globalized:
        warnings.append(f"globalization: {counters['damped']} damped and "
                        f"{counters['rejected']} rejected iterations, "
                        f"{problem.n_simulations} re-simulations")
    return _result(problem, guess, history, status, message, counters["steps"],
                   counters["iterations"], cost_initial, options, warnings)


def _check_divergence(problem: Problem, w: np.ndarray, xs: list[np.ndarray], cost: float,
                      reference: float) -> None:
    st = problem.stopping
    names = problem.model.parameter_names
    if not np.all(np.isfinite(w)) or not all(np.all(np.isfinite(x)) for x in xs):
        raise _Stop("diverged", "the iterate became non-finite")
    if not np.isfinite(cost):
        raise _Stop("diverged", "the cost of the linear solution is not finite")
    if cost > st.blowup * max(reference, 1e-300):
        raise _Stop("diverged", f"the cost J/N = {cost:.3g} grew beyond {st.blowup:g} times "
                                f"its initial value {reference:.3g}")
    for name, (lo, hi) in (st.bounds or {}).items():
        v = w[names.index(name)]
        if not lo <= v <= hi:
            raise _Stop("diverged", f"parameter {name} = {v:.6g} left its bounds [{lo:g}, {hi:g}]")


def _converged(st: Stopping, w_old: np.ndarray, stage_ws: list[np.ndarray], problem: Problem,
               cost_prev: float, cost: float, x0_old: list[np.ndarray],
               x0_new: list[np.ndarray]) -> tuple[bool, str]:
    """The stopping rule, applied to every step of the iteration.

    The paper's rule compares the iterate with the previous one. A
    multi-step iteration can leave ``z_k`` in its first step and come back
    close to it in its second; requiring every step's change to be small
    keeps that from passing for convergence.
    """
    free = problem.w_free
    if st.rule == "cost":
        if np.isfinite(cost_prev):
            rel = abs(cost - cost_prev) / max(abs(cost_prev), 1e-300)
            if rel <= st.cost_tol:
                return True, f"relative change of J/N {rel:.3g} <= cost_tol = {st.cost_tol:g}"
        return False, ""
    if free.size:
        denom = np.abs(w_old[free])
        denom = np.where(denom > 0, denom, 1.0)
        rel = max(float(np.max(np.abs(wn[free] - w_old[free]) / denom)) for wn in stage_ws)
        what = "parameters"
    else:
        diffs = [np.abs(x0n[rp.x_free] - x0o[rp.x_free]) / np.maximum(np.abs(x0o[rp.x_free]),
                                                                       1e-12)
                 for rp, x0o, x0n in zip(problem.records, x0_old, x0_new, strict=True)
                 if rp.x_free.size]
        rel = float(max((np.max(d) for d in diffs), default=0.0))
        what = "initial states"
    if rel <= st.tol:
        return True, f"max relative change of the estimated {what} {rel:.3g} <= tol = {st.tol:g}"
    return False, ""


def _uncertainty(problem: Problem, w: np.ndarray, x0s: list[np.ndarray],
                 trajs: list[np.ndarray], fitted: list[np.ndarray]) -> Uncertainty:
    """Cramer-Rao bounds from the sensitivities of the re-simulated model."""
    for rp, x0, x in zip(problem.records, x0s, trajs, strict=True):
        rp.x0, rp.x = x0, x
    refs = [Trajectory(x, w) for x in trajs]
    sens = _sensitivities(problem, refs, None)
    residuals = [rp.y - f for rp, f in zip(problem.records, fitted, strict=True)]
    Yz = [problem.embed(r, s.Yz) for r, s in enumerate(sens)]
    values = np.concatenate([w[problem.w_free]] + [x0[rp.x_free] for rp, x0 in
                                                   zip(problem.records, x0s, strict=True)])
    weights = None if problem.analysis.ml else [
        np.einsum("nki,nkj->nij", rp.sqrt_weight, rp.sqrt_weight) for rp in problem.records]
    return cramer_rao(problem.labels(), values, Yz, residuals,
                      [rp.mask for rp in problem.records], weights,
                      coloured=problem.analysis.coloured)


def _result(problem: Problem, guess: dict[str, float], history: list[StepRecord], status: str,
            message: str, n_steps: int, n_iter: int, cost_initial: float, options: dict,
            warnings: list[str]) -> Estimate:
    model = problem.model
    w = problem.w
    x0s = [rp.x0.copy() for rp in problem.records]
    labels = problem.labels()
    c = len(labels)
    unc = None
    try:
        cost, fitted, trajs = simulate_cost(problem, w, x0s)
    except (_Stop, IllPosedLoopError) as exc:
        cost = np.inf
        fitted = [np.full((rp.record.n_samples, model.n_outputs), np.nan)
                  for rp in problem.records]
        if status == "converged":
            status, message = "failed", f"converged, but re-simulation failed: {exc}"
    else:
        try:
            unc = _uncertainty(problem, w, x0s, trajs, fitted)
        except (IllPosedLoopError, np.linalg.LinAlgError, ValueError) as exc:
            warnings.append(f"no standard errors: the sensitivities at the estimate failed "
                            f"({exc})")
    residuals = [rp.y - f for rp, f in zip(problem.records, fitted, strict=True)]
    R = noise_covariance(residuals, [rp.mask for rp in problem.records])
    nan_cc = np.full((c, c), np.nan)
    if problem.analysis.ml:
        cost_ml = float(np.prod(np.diag(R)))
    else:
        cost_ml = float("nan")
    return Estimate(
        params=dict(zip(model.parameter_names, map(float, w), strict=True)),
        x0=x0s,
        free_parameters=[model.parameter_names[i] for i in problem.w_free],
        free_states=[[model.state_names[i] for i in rp.x_free] for rp in problem.records],
        converged=status == "converged", status=status, message=message,
        method=problem.procedure.name, n_steps=n_steps, n_iterations=n_iter, history=history,
        cost=float(cost), cost_initial=float(cost_initial), n_samples=problem.n_samples,
        state_names=list(model.state_names), output_names=list(model.output_names),
        guess=dict(guess), fitted=fitted, options=options,
        labels=labels,
        covariance=unc.covariance if unc else nan_cc,
        standard_errors=dict(zip(labels, map(float, unc.standard_errors), strict=True))
        if unc else {k: float("nan") for k in labels},
        correlation=unc.correlation if unc else nan_cc,
        noise_covariance=R, det_r=cost_ml, flags=list(unc.flags) if unc else [],
        warnings=warnings, n_simulations=problem.n_simulations)
