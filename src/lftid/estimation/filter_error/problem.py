"""The filter error problem at a point: its setup, the unknowns, the gain and the filter runs.

:class:`_Setup` holds what an estimation keeps fixed (model, records and
their grids, the free parameters, the structure of ``F``, the estimated
initial states); :class:`_Point` the unknowns. :func:`_gain` forms the
steady-state gain of the linearized system at a point (with its exact
derivatives when asked), :func:`_runs` the predictor-corrector over every
record, :func:`_rows` the weighted least-squares rows of a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...grid import Grid
from ...models.base import Model
from ...record import Record
from ..result import x0_label
from .gain import Gain, steady_gain
from .noise import NoiseStructure
from .predictor import FilterRun, run_filter


@dataclass(frozen=True)
class _Setup:
    model: Model
    records: list[Record]
    grids: list[Grid]
    evs: list
    ys: list[np.ndarray]
    dt: float
    w_free: np.ndarray
    noise: NoiseStructure
    x_free: list[np.ndarray]
    labels: list[str]

    @property
    def n_samples(self) -> int:
        return sum(y.shape[0] for y in self.ys)

    @property
    def cw(self) -> int:
        return self.w_free.size

    @property
    def cf(self) -> int:
        return len(self.noise.entries)


@dataclass(frozen=True)
class _Point:
    """The unknowns, split: all parameters, F, each record's initial state."""

    w: np.ndarray
    F: np.ndarray
    x0: list[np.ndarray]

    def vector(self, s: _Setup) -> np.ndarray:
        return np.concatenate([self.w[s.w_free], s.noise.values(self.F)]
                              + [x[f] for x, f in zip(self.x0, s.x_free, strict=True)])

    def moved(self, s: _Setup, delta: np.ndarray) -> _Point:
        w = self.w.copy()
        w[s.w_free] += delta[:s.cw]
        F = s.noise.matrix(s.noise.values(self.F) + delta[s.cw:s.cw + s.cf])
        x0s, off = [], s.cw + s.cf
        for x, f in zip(self.x0, s.x_free, strict=True):
            x = x.copy()
            x[f] += delta[off:off + f.size]
            off += f.size
            x0s.append(x)
        return _Point(w, F, x0s)


def _linearized(s: _Setup, refs: list[np.ndarray], w: np.ndarray, derivatives: bool
                ) -> tuple[np.ndarray, np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """``A``, ``C`` averaged over the reference states, and ``(dA, dC)`` per free parameter."""
    m = s.model
    evals, ders = [], [[] for _ in (s.w_free if derivatives else ())]
    for rec, ev, grid, x in zip(s.records, s.evs, s.grids, refs, strict=True):
        idx = grid.sample_nodes
        t, u = rec.t, ev.u[idx]
        evals.append(m.evaluate(t, x, w, u, order=1))
        for j, col in enumerate(s.w_free if derivatives else ()):
            dw = np.zeros(w.size)
            dw[col] = 1.0
            ders[j].append(m.jacobian_derivative(t, x, w, u, np.zeros_like(x), dw))
    A = np.concatenate([e.fx for e in evals]).mean(axis=0)
    C = np.concatenate([e.hx for e in evals]).mean(axis=0)
    dAC = [(np.concatenate([d.dfx for d in dj]).mean(axis=0),
            np.concatenate([d.dhx for d in dj]).mean(axis=0)) for dj in ders]
    return A, C, dAC


def _gain(s: _Setup, refs: list[np.ndarray], pt: _Point, R: np.ndarray,
          derivatives: bool) -> tuple[Gain, np.ndarray | None, np.ndarray | None]:
    """The gain at ``pt``; with ``derivatives``: ``dK/dp`` (c, n, r) and ``d diag(KC)/dp``."""
    A, C, dAC = _linearized(s, refs, pt.w, derivatives)
    g = steady_gain(A, C, pt.F, R, s.dt)
    if not derivatives:
        return g, None, None
    n, r = g.K.shape
    cx = sum(f.size for f in s.x_free)
    dK = np.zeros((s.cw + s.cf + cx, n, r))
    dKC = np.zeros((n, dK.shape[0]))
    for j, (dA, dC) in enumerate(dAC):
        dK[j] = g.derivative(dA, dC, np.zeros((n, n)))
        dKC[:, j] = np.diag(dK[j] @ C + g.K @ dC)
    for k in range(s.cf):
        E = s.noise.unit(k)
        dK[s.cw + k] = g.derivative(np.zeros((n, n)), np.zeros_like(C),
                                    E @ pt.F.T + pt.F @ E.T)
        dKC[:, s.cw + k] = np.diag(dK[s.cw + k] @ C)
    return g, dK, dKC


def _runs(s: _Setup, pt: _Point, g: Gain, dK: np.ndarray | None) -> list[FilterRun]:
    """The filter over every record; the sensitivities in the global columns where asked."""
    out, off = [], s.cw + s.cf
    for r, (ev, grid, y, f) in enumerate(zip(s.evs, s.grids, s.ys, s.x_free, strict=True)):
        local = None
        if dK is not None:
            cols = np.r_[np.arange(off), off + sum(v.size for v in s.x_free[:r])
                         + np.arange(f.size)].astype(int)
            local = dK[cols]
        run = run_filter(s.model, pt.w, pt.x0[r], g.K, grid, ev, y, w_columns=s.w_free,
                         dK=local, x_columns=f)
        if dK is not None:
            full = np.zeros((*run.dnu.shape[:2], dK.shape[0]))
            full[:, :, cols] = run.dnu
            run = FilterRun(run.x_pred, run.x_filt, run.y_pred, run.nu, full, run.stages)
        out.append(run)
    return out


def _rows(runs: list[FilterRun], R: np.ndarray, jac: list[FilterRun] | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """Whitened least-squares rows: ``A = -L dnu``, ``b = L nu`` with ``L' L = R^-1``."""
    L = np.linalg.inv(np.linalg.cholesky(R))
    jac = runs if jac is None else jac
    A = np.concatenate([-np.einsum("ij,njc->nic", L, j.dnu).reshape(-1, j.dnu.shape[2])
                        for j in jac])
    b = np.concatenate([(r.nu @ L.T).reshape(-1) for r in runs])
    return A, b


def _labels(model: Model, w_free: np.ndarray, noise: NoiseStructure,
            x_free: list[np.ndarray]) -> list[str]:
    labels = [model.parameter_names[i] for i in w_free] + list(noise.labels)
    for r, f in enumerate(x_free):
        labels += [x0_label(r, model.state_names[i]) for i in f]
    return labels
