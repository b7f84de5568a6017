"""The filter error method with the extended filter: scoring on its likelihood.

With a gain per sample (:mod:`.extended`) the innovation covariance is
``S_k = C_k P_k C_k' + R_m``, and the cost is the negative log-likelihood

    L = 1/2 sum_k (nu_k' S_k^-1 nu_k + ln det S_k)

over ``p = [free parameters; estimated entries of F; diagonal of R_m;
estimated x0]``. ``R_m`` has no closed-form update here, so its variances
are unknowns of the step like the rest.

The step (every procedure's first step, "ql2" alone) is Fisher scoring,
solved as weighted least squares (:func:`~lftid.estimation.lstsq.solve_step`)
on two sets of rows per sample, with ``L_k' L_k = S_k^-1``:

    innovations  a = -L_k dnu_k,                  b = L_k nu_k
    covariance   a = vec(L_k dS_k L_k') / sqrt 2, b = vec(L_k nu_k nu_k' L_k' - I) / sqrt 2

``A'A`` is then the Fisher information ``sum dnu' S^-1 dnu + 1/2 tr(S^-1
dS_i S^-1 dS_j)`` and ``A'b`` minus the gradient of ``L`` along the
reference (what that leaves out: :mod:`.extended`): the step takes the
expected information for the Hessian, as Gauss-Newton does for output
error. "kogan" (MATH.md 4.3) takes a second step
with the rows' ``a`` at the midpoint ``p + D/2`` of the first step ``D``,
"tangent-hyperbolas" (MATH.md 4.2) with ``a(p) + 1/2 d/de a(p + e D)`` by
a central difference; the weights ``L_k`` and ``b`` stay those at ``p``.
The step is halved while it raises ``L``; a variance of ``R_m`` it would take
below :data:`_RM_BOUND` of that output's steady-state innovation variance is
held there (the data do not separate that output's measurement noise from
the process noise: the counterpart of the steady method's ``diag(K C) <= 1``),
with a warning. The Cramer-Rao bounds are ``(A'A)^-1`` at the estimate.

The iteration starts from the steady-state method's estimate (which brings
the safeguards that make it converge from poor guesses), with ``R_m`` the
measurement-noise covariance its gain implies (``R - C P C'``, floored).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...status import Status
from ..covariance import scaled_inverse, uncertainty_from
from ..lstsq import SingularInformationError, solve_step
from ..result import Estimate, StepRecord
from .extended import (
    TimeVaryingGain,
    second_order_forcing,
    stage_points,
    time_varying_gain,
    transition_maps,
)
from .predictor import FilterRun, run_filter
from .problem import _Point, _Setup

__all__ = ["likelihood", "refine_extended"]

_TH_EPS = 1e-3  # relative step of the central difference along D (tangent hyperbolas)
_HALVINGS = 12
_RM_FLOOR = 1e-3  # R_m's start is at least this fraction of the innovation variance
#: R_m's variances are held at or above this fraction of the steady-state innovation
#: variance: below it the filter follows that measurement (the steady method's bound
#: diag(K C) = 1), and S_k, which is R_m at the first sample, loses its conditioning.
_RM_BOUND = 1e-4


@dataclass(frozen=True)
class _XPoint:
    """The unknowns of the extended filter: a steady-state point and ``R_m``'s diagonal."""

    base: _Point
    rm: np.ndarray

    def vector(self, s: _Setup) -> np.ndarray:
        v = self.base.vector(s)
        k = s.cw + s.cf
        return np.concatenate([v[:k], self.rm, v[k:]])

    def moved(self, s: _Setup, delta: np.ndarray) -> _XPoint:
        k, r = s.cw + s.cf, self.rm.size
        return _XPoint(self.base.moved(s, np.r_[delta[:k], delta[k + r:]]),
                       self.rm + delta[k:k + r])


@dataclass(frozen=True)
class _Filtered:
    run: FilterRun
    gain: TimeVaryingGain


def _labels(s: _Setup) -> list[str]:
    k = s.cw + s.cf
    rl = [f"R[{nm}]" for nm in s.model.output_names]
    return s.labels[:k] + rl + s.labels[k:]


def _filter(s: _Setup, q: _XPoint, refs: list[FilterRun], derivatives: bool,
            second_order: bool = False) -> list[_Filtered]:
    """The extended filter over every record, linearized along ``refs``.

    ``second_order``: the prediction's mean gains the second-order term
    (:func:`.extended.second_order_forcing`), formed along ``refs`` and
    held fixed in the sensitivities (a known input within the iteration).
    """
    m, pt, r = s.model, q.base, q.rm.size
    n = m.n_states
    cwf = s.cw + s.cf
    c = cwf + r + sum(f.size for f in s.x_free)
    FF = pt.F @ pt.F.T
    out, x_off = [], cwf + r
    for i, (ev, grid, y, f, ref) in enumerate(zip(s.evs, s.grids, s.ys, s.x_free, refs,
                                                  strict=True)):
        nodes = grid.sample_nodes
        t, u = ev.t[nodes], ev.u[nodes]
        cl = cwf + r + f.size  # this record's columns: [w, F, R_m, its x0]
        dFF = np.zeros((cl, n, n))
        for k in range(s.cf):
            E = s.noise.unit(k)
            dFF[s.cw + k] = E @ pt.F.T + pt.F @ E.T
        sp = stage_points(m, pt.w, grid, ev, ref.stages)  # one evaluation serves both uses
        T, Q, dT, dQ = transition_maps(m, pt.w, grid, ev, ref.stages, FF,
                                       derivatives=(s.w_free, cl, dFF) if derivatives
                                       else None, points=sp)
        C = m.evaluate(t, ref.x_pred, pt.w, u, order=1).hx
        kw: dict = {}
        if derivatives:
            N = y.shape[0]
            dC = np.zeros((N, cl, *C.shape[1:]))
            zero = np.zeros_like(ref.x_pred)
            for j, col in enumerate(s.w_free):
                dw = np.zeros(pt.w.size)
                dw[col] = 1.0
                dC[:, j] = m.jacobian_derivative(t, ref.x_pred, pt.w, u, zero, dw).dhx
            dRm = np.zeros((cl, r, r))
            dRm[cwf + np.arange(r), np.arange(r), np.arange(r)] = 1.0
            kw = dict(dT=dT, dQ=dQ, dC=dC, dRm=dRm)
        tv = time_varying_gain(T, Q, C, np.diag(q.rm), **kw)
        forcing = second_order_forcing(m, pt.w, grid, ev, ref.stages, tv, FF, points=sp) \
            if second_order else None
        run = run_filter(m, pt.w, pt.x0[i], tv.K, grid, ev, y, w_columns=s.w_free,
                         dK=tv.dK, x_columns=f, forcing=forcing)
        if derivatives:  # to the global columns
            cols = np.r_[np.arange(cwf + r), x_off + np.arange(f.size)].astype(int)
            dnu = np.zeros((*run.dnu.shape[:2], c))
            dnu[:, :, cols] = run.dnu
            dS = np.zeros((tv.dS.shape[0], c, r, r))
            dS[:, cols] = tv.dS
            run = FilterRun(run.x_pred, run.x_filt, run.y_pred, run.nu, dnu, run.stages)
            tv = TimeVaryingGain(tv.K, tv.S, tv.P, None, dS)
        x_off += f.size
        out.append(_Filtered(run, tv))
    return out


def _weights(fs: list[_Filtered]) -> list[np.ndarray]:
    """``L_k`` with ``L_k' L_k = S_k^-1`` (N, r, r) of every record."""
    return [np.linalg.inv(np.linalg.cholesky(f.gain.S)) for f in fs]


def likelihood(fs: list[_Filtered]) -> float:
    """``L = 1/2 sum (nu' S^-1 nu + ln det S)`` over every record."""
    total = 0.0
    for f, L in zip(fs, _weights(fs), strict=True):
        e = np.einsum("kij,kj->ki", L, f.run.nu)
        total += 0.5 * float(np.sum(e * e)) - float(np.sum(np.log(np.abs(
            np.diagonal(L, axis1=1, axis2=2)))))
    return total


def _rows(fs: list[_Filtered], jac: list[_Filtered] | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """The scoring rows of the module's docstring (``a`` from ``jac``, default ``fs``)."""
    jac = fs if jac is None else jac
    As, bs = [], []
    h = np.sqrt(0.5)
    for f, j, L in zip(fs, jac, _weights(fs), strict=True):
        N, r, c = j.run.dnu.shape
        e = np.einsum("kij,kj->ki", L, f.run.nu)
        a1 = -(L @ j.run.dnu)
        M = L[:, None] @ j.gain.dS @ L[:, None].transpose(0, 1, 3, 2)     # (N, c, r, r)
        a2 = h * M.reshape(N, c, r * r).transpose(0, 2, 1)
        b2 = h * (e[:, :, None] * e[:, None, :] - np.eye(r)).reshape(N, r * r)
        As.append(np.concatenate([a1, a2], axis=1).reshape(-1, c))
        bs.append(np.concatenate([e, b2], axis=1).reshape(-1))
    return np.concatenate(As), np.concatenate(bs)


def _second_rows(s: _Setup, q: _XPoint, refs: list[FilterRun], fs: list[_Filtered],
                 delta: np.ndarray, method: str, second: bool) -> np.ndarray:
    if method == "kogan":
        return _rows(fs, _filter(s, q.moved(s, 0.5 * delta), refs, True, second))[0]
    A0 = _rows(fs)[0]
    Ap = _rows(fs, _filter(s, q.moved(s, _TH_EPS * delta), refs, True, second))[0]
    Am = _rows(fs, _filter(s, q.moved(s, -_TH_EPS * delta), refs, True, second))[0]
    return A0 + 0.5 * (Ap - Am) / (2.0 * _TH_EPS)


def _values(s: _Setup, q: _XPoint, labels: list[str]) -> dict[str, float]:
    return dict(zip(labels, map(float, q.vector(s)), strict=True))


def refine_extended(s: _Setup, pt: _Point, refs: list[FilterRun], rm: np.ndarray,
                    method: str, tol: float, max_iterations: int, start: Estimate,
                    second_order: bool = False) -> Estimate:
    """The iteration of the module's docstring from a steady-state estimate.

    Parameters
    ----------
    s : _Setup
    pt : _Point
        The steady-state estimate's unknowns.
    refs : list of FilterRun
        Its filter runs (with their stages): the first linearization.
    rm : ndarray, shape (r,)
        The first ``R_m`` diagonal.
    method : {"ql2", "tangent-hyperbolas", "kogan"}
    tol, max_iterations : as for :func:`.estimator.estimate_filter_error`
    start : Estimate
        The steady-state estimate: its history and warnings are carried.
    second_order : bool
        The second-order filter's mean (``gain="second-order"``,
        :func:`.extended.second_order_forcing`) in place of the extended
        filter's.
    """
    t0 = time.perf_counter()
    so = bool(second_order)
    name = "second-order filter" if so else "extended filter"
    labels = _labels(s)
    floor = _RM_BOUND * np.diag(np.asarray(start.noise_covariance, dtype=float))
    q = _XPoint(pt, np.maximum(np.asarray(rm, dtype=float), floor))
    held: set[int] = set()
    history = list(start.history)
    warnings = [*start.warnings, f"the {name} started from the steady-state "
                f"estimate after {start.n_iterations} iterations"]
    status, message, n_it = Status.MAX_STEPS, "", 0
    fs = _filter(s, q, refs, False, so)
    try:
        for n_it in range(1, max_iterations + 1):
            refs = [f.run for f in fs]
            fs = _filter(s, q, refs, True, so)
            L0 = likelihood(fs)
            A, b = _rows(fs)
            sol = solve_step(A, b, labels)
            if method != "ql2":
                sol = solve_step(_second_rows(s, q, refs, fs, sol.delta, method, so), b,
                                 labels)
            delta, new_fs, new = sol.delta, None, q
            for _ in range(_HALVINGS):
                new = q.moved(s, delta)
                low = new.rm < floor
                if np.any(low):  # held at the bound
                    held.update(np.flatnonzero(low).tolist())
                    new = _XPoint(new.base, np.maximum(new.rm, floor))
                if np.all(new.rm > 0):
                    try:
                        cand = _filter(s, new, refs, False, so)
                        if likelihood(cand) <= L0 + 1e-12 * abs(L0):
                            new_fs = cand
                            break
                    except (FloatingPointError, np.linalg.LinAlgError):
                        pass
                delta = 0.5 * delta
            if new_fs is None:
                raise FloatingPointError(f"no step along the scoring direction of iteration "
                                         f"{n_it} lowers the likelihood ({_HALVINGS} "
                                         "halvings)")
            old = q.vector(s)
            q, fs = new, new_fs
            v = q.vector(s)
            change = float(np.max(np.abs(v - old) / np.where(np.abs(old) > 0, np.abs(old),
                                                               1.0)))
            history.append(StepRecord(len(history) + 1, start.n_iterations + n_it,
                                      1 if method == "ql2" else 2,
                                      _values(s, q, labels), [x.tolist() for x in q.base.x0],
                                      likelihood(fs) / s.n_samples, sol.rcond,
                                      sol.rcond_scaled, time.perf_counter() - t0,
                                      float(np.prod(q.rm))))
            if change <= tol:
                status = Status.CONVERGED
                message = (f"{name}: max relative change of the unknowns "
                           f"{change:.3g} <= tol = {tol:g}")
                break
        else:
            message = f"{name}: stopped after max_iterations = {max_iterations}"
    except SingularInformationError as exc:
        status, message = Status.DIVERGED, f"{name}: {exc}"
    except (FloatingPointError, np.linalg.LinAlgError) as exc:
        status, message = Status.DIVERGED, f"{name}: {exc}"
    at_bound = [s.model.output_names[i] for i in sorted(held) if q.rm[i] <= floor[i] * 1.000001]
    if at_bound:
        warnings.append("the measurement-noise variance of " + ", ".join(at_bound) + " is held "
                        f"at its lower bound ({_RM_BOUND:g} of the innovation variance): the "
                        "data do not separate that output's measurement noise from the process "
                        "noise, and the filter follows its measurement (the steady-state "
                        "method's diag(K C) = 1)")
    return _result(s, q, [f.run for f in fs], status, message, method, n_it, history, start,
                   warnings, labels, so)


def _result(s: _Setup, q: _XPoint, refs: list[FilterRun], status: Status, message: str,
            method: str, n_it: int, history: list[StepRecord], start: Estimate,
            warnings: list[str], labels: list[str], so: bool) -> Estimate:
    """The estimate at ``q``, with the bounds ``(A'A)^-1`` of the scoring rows there."""
    model, c = s.model, len(labels)
    values = q.vector(s)
    fs = _filter(s, q, refs, False, so)
    try:
        fd = _filter(s, q, [f.run for f in fs], True, so)
        A = _rows(fd)[0]
        V = A.T @ A
        unc = uncertainty_from(labels, values, V, scaled_inverse(V), np.diag(q.rm))
        cov, se, corr, flags = unc.covariance, unc.standard_errors, unc.correlation, unc.flags
        fs = fd
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        warnings.append(f"no standard errors: the sensitivities at the estimate failed ({exc})")
        cov = corr = np.full((c, c), np.nan)
        se, flags = np.full(c, np.nan), []
    pt = q.base
    options = dict(start.options, gain="second-order" if so else "extended",
                   process_noise=pt.F.tolist())
    return Estimate(
        params=dict(zip(model.parameter_names, map(float, pt.w), strict=True)),
        x0=[v.copy() for v in pt.x0], free_parameters=list(start.free_parameters),
        free_states=[list(f) for f in start.free_states],
        converged=status == Status.CONVERGED, status=status, message=message, method=method,
        n_steps=len(history), n_iterations=start.n_iterations + n_it, history=history,
        cost=likelihood(fs) / s.n_samples, cost_initial=start.cost_initial,
        n_samples=s.n_samples, state_names=list(model.state_names),
        output_names=list(model.output_names), guess=dict(start.guess),
        fitted=[f.run.y_pred for f in fs], options=options, labels=labels, covariance=cov,
        standard_errors=dict(zip(labels, map(float, se), strict=True)), correlation=corr,
        noise_covariance=np.diag(q.rm), det_r=float(np.prod(q.rm)), flags=list(flags),
        warnings=warnings, n_simulations=0,
        # entries the steady-state iteration set to 0 stay in, at 0
        process_noise={**start.process_noise, **dict(zip(s.noise.labels, map(
            float, s.noise.values(pt.F)), strict=True))},
        gain=np.mean(np.concatenate([f.gain.K for f in fs]), axis=0))
