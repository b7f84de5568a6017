"""The linear model of one quasi-linearization step (eqs. 27-28, 33, 41).

About the current iterate ``z_k = (x_k(t), w_k)`` a step replaces the model
by the linear one::

    x' = phi(z_k) + Mx (x - x_k) + Mw (w - w_k)
    y  = h(z_k)   + Hx (x - x_k) + Hw (w - w_k)

Step 1 of every procedure is the classic step, ``M = phi'(z_k)`` (eq. 27).
A later step builds ``M`` from the procedure's terms of eq. (31), frozen at
the previous step's increment ``D``:

* ``Term(1, a, g)`` adds ``a phi'(z_k + g D)`` (Kogan: ``g = 1/2``, eq. 41);
* ``Term(2, a, g)`` adds ``a/2 phi''(z_k + g D)[D]`` (tangent hyperbolas,
  eq. 33).

For an LFT model ``phi'`` is ``[MxB MthB MbeB]`` of Appendix B, computed by
the model from its structured coefficients. Its state block is kept in the
LFT's own form, ``Mx(t) = A + B2 dq/dx(t)``: a constant plus a low-rank
term (:class:`LowRankJacobian`), so that no (E, n, n) array is ever formed;
on a long record of a 38-state model that array alone would take gigabytes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.base import Model, ModelEvaluation
from ..models.lft import JacobianParts, LFTModel
from ..models.thin_products import left_times, times_transposed
from .procedures import QL2, Procedure, Term

__all__ = ["Evaluator", "LinearModel", "LowRankJacobian", "Trajectory", "linearize"]


@dataclass(frozen=True)
class Trajectory:
    """An iterate on one record's evaluation points.

    Attributes
    ----------
    x : ndarray, shape (E, n)
        States at the evaluation points (nodes, midpoints[, step ends]).
    w : ndarray, shape (nw,)
        Parameters.
    """

    x: np.ndarray
    w: np.ndarray


@dataclass(frozen=True)
class LowRankJacobian:
    """``M_e = const + left @ right[e]`` at E evaluation points, never stored densely.

    Indexing gives dense matrices (``J[e]`` is (n, n), ``J[idx]`` is
    (k, n, n)), so code written for a dense (E, n, n) array still reads it.

    Attributes
    ----------
    const : ndarray, shape (n, n)
    left : ndarray, shape (n, R)
    right : ndarray, shape (E, R, n)
    """

    const: np.ndarray
    left: np.ndarray
    right: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.right.shape[0], *self.const.shape)

    @property
    def ndim(self) -> int:
        return 3

    @property
    def rank(self) -> int:
        """``R``, the number of columns of :attr:`left`."""
        return self.left.shape[1]

    def __getitem__(self, idx: object) -> np.ndarray:
        return self.const + self.left @ self.right[idx]

    def __array__(self, dtype: object = None, copy: object = None) -> np.ndarray:
        out = self[:]
        return out if dtype is None else out.astype(dtype)

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``M_e x_e`` for every point: ``x`` (E, n) to (E, n)."""
        return x @ self.const.T + np.matmul(self.right, x[:, :, None])[:, :, 0] @ self.left.T


@dataclass(frozen=True)
class LinearModel:
    """Coefficients of the linear model of one step at the evaluation points.

    Attributes
    ----------
    f0 : ndarray, shape (E, n)
        Constant term ``phi(z_k)``.
    Mx : ndarray, shape (E, n, n), or LowRankJacobian
        Low-rank for LFT models (constant plus ``B2 dq/dx``).
    Mw : ndarray, shape (E, n, nw)
    h0 : ndarray, shape (E, r)
    Hx : ndarray, shape (E, r, n)
    Hw : ndarray, shape (E, r, nw)
    forcing : ndarray, shape (E, 1 + nw, n), optional
        ``[g0; Mw^T]`` with ``g0 = f0 - Mx x_k``, the forcing of the
        particular solution: the propagation's layout, where the
        linearisation forms it directly (an LFT's, in which ``A x_k``
        cancels); ``Mw`` is then a view of its rows.
        :func:`~.propagate.forcing` forms it otherwise.
    """

    f0: np.ndarray
    Mx: np.ndarray | LowRankJacobian
    Mw: np.ndarray
    h0: np.ndarray
    Hx: np.ndarray
    Hw: np.ndarray
    forcing: np.ndarray | None = None


class Evaluator:
    """Model evaluations about one iterate, cached by where they are taken.

    For an LFT model the cache holds the low-rank parts of the Jacobians
    (:meth:`parts`), so that it never holds (E, n, n) arrays either. One
    evaluator serves the steps of one iteration (see :func:`linearize`).

    Parameters
    ----------
    model : Model
    t, u : ndarray, shapes (E,), (E, m)
        Evaluation points and their inputs.
    ref : Trajectory
        The iterate ``z_k``.
    """

    def __init__(self, model: Model, t: np.ndarray, u: np.ndarray, ref: Trajectory):
        self.model, self.t, self.u, self.ref = model, t, u, ref
        # an LFT, or a model that forwards an LFT's parts (lftid.models.forcing)
        self.structured = isinstance(model, LFTModel) or bool(
            getattr(model, "has_jacobian_parts", False))
        self._cache: dict[tuple[float, float], ModelEvaluation] = {}
        self._parts: dict[tuple[float, float], JacobianParts] = {}

    def _point(self, g_x: float, g_w: float, D: Trajectory | None
               ) -> tuple[np.ndarray, np.ndarray]:
        x = self.ref.x if g_x == 0.0 else self.ref.x + g_x * D.x
        w = self.ref.w if g_w == 0.0 else self.ref.w + g_w * D.w
        return x, w

    def at(self, g_x: float, g_w: float, D: Trajectory | None, order: int) -> ModelEvaluation:
        """``model.evaluate`` at ``x_k + g_x D.x``, ``w_k + g_w D.w`` (cached)."""
        key = (g_x, g_w)
        ev = self._cache.get(key)
        if ev is None or (order >= 1 and ev.fx is None):
            x, w = self._point(g_x, g_w, D)
            ev = self.model.evaluate(self.t, x, w, self.u, order=order)
            self._cache[key] = ev
        return ev

    def parts(self, g_x: float, g_w: float, D: Trajectory | None,
              values: bool = True) -> JacobianParts:
        """The LFT's low-rank Jacobian parts at ``z_k + g D``.

        ``values=False``: the Jacobians alone will do (``f`` and ``h`` are
        not formed unless an earlier call asked for them).
        """
        key = (g_x, g_w)
        pt = self._parts.get(key)
        if pt is None or (values and pt.f is None):
            x, w = self._point(g_x, g_w, D)
            pt = self.model.jacobian_parts(self.t, x, w, self.u, values=values)
            self._parts[key] = pt
        return pt


#: Deprecated private name of :class:`Evaluator`, kept while other modules move over.


def linearize(model: Model, procedure: Procedure, t: np.ndarray, u: np.ndarray,
              ref: Trajectory, increment: Trajectory | None,
              evaluator: Evaluator | None = None) -> LinearModel:
    """Linear model of a step about ``ref``.

    Parameters
    ----------
    model : Model
    procedure : Procedure
        Its terms define the step; with ``increment=None`` (step 1) the
        classic QL step is taken whatever the procedure.
    t, u : ndarray, shapes (E,), (E, m)
        Evaluation points and their inputs.
    ref : Trajectory
        The iterate ``z_k``.
    increment : Trajectory or None
        ``D = z_{k+1,s-1} - z_k`` of the previous step.
    evaluator : optional
        Reuse evaluations about the same ``ref`` across the steps of one
        iteration (step 1's ``phi'(z_k)`` serves later steps at ``g = 0``).
    """
    ev = evaluator or Evaluator(model, t, u, ref)
    terms: tuple[Term, ...] = QL2.terms if increment is None else procedure.terms
    if ev.structured:
        return _linearize_lft(model, terms, t, u, ref, increment, ev)
    base = ev.at(0.0, 0.0, None, order=1)
    f0 = np.zeros_like(base.f)
    h0 = np.zeros_like(base.h)
    Mx = np.zeros_like(base.fx)
    Mw = np.zeros_like(base.fw)
    Hx = np.zeros_like(base.hx)
    Hw = np.zeros_like(base.hw)
    for term in terms:
        a = term.weight
        if term.derivative == 0:
            f0 += a * base.f
            h0 += a * base.h
        elif term.derivative == 1:
            e = ev.at(term.at, term.at, increment, order=1)
            Mx += a * e.fx
            Hx += a * e.hx
            if term.parameter_state_at is None:
                Mw += a * e.fw
                Hw += a * e.hw
            else:
                e2 = ev.at(term.parameter_state_at, term.at, increment, order=1)
                Mw += a * e2.fw
                Hw += a * e2.hw
        else:
            x = ref.x if term.at == 0.0 else ref.x + term.at * increment.x
            w = ref.w if term.at == 0.0 else ref.w + term.at * increment.w
            dj = model.jacobian_derivative(t, x, w, u, increment.x, increment.w)
            c = 0.5 * a  # 1/j! with j = 2, one factor frozen at D (eq. 33)
            Mx += c * dj.dfx
            Mw += c * dj.dfw
            Hx += c * dj.dhx
            Hw += c * dj.dhw
    return LinearModel(f0, Mx, Mw, h0, Hx, Hw)


def _low_rank_product(Delta: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x @ Delta.T`` (E, n) for a constant ``Delta`` (n, n) that is mostly zero.

    The difference of two state matrices whose parameters are single elements
    (``A(th_k) - A(th_k + D/2)`` of Kogan's step) has a handful of non-zero
    entries: by index. A dense one: one BLAS product.
    """
    rows, cols = np.nonzero(Delta)
    if rows.size > Delta.shape[0]:
        return x @ Delta.T
    out = np.zeros_like(x)
    np.add.at(out, (slice(None), rows), x[:, cols] * Delta[rows, cols])
    return out


def _linearize_lft(model: LFTModel, terms: tuple[Term, ...], t: np.ndarray, u: np.ndarray,
                   ref: Trajectory, increment: Trajectory | None,
                   ev: Evaluator) -> LinearModel:
    """:func:`linearize` for an LFT model, with ``Mx`` as a :class:`LowRankJacobian`.

    Every term of eq. (31) contributes a constant matrix and low-rank
    factors: ``a phi'`` gives ``a A + (a B2) dq/dx``, ``a/2 phi''[D]`` gives
    ``a/2 (dA + dB2 dq/dx + B2 d(dq/dx))``. The sums are those of the dense
    path, regrouped.

    ``Mw`` is built transposed, (E, nw, n) rows of a buffer whose row 0 is
    the particular solution's forcing ``g0 = f0 - Mx x_k`` (eq. 29): the
    layout the propagation consumes (:func:`~.propagate.forcing`). In ``g0``
    the state matrix cancels, ``f0 = a0 (A x_k + B1 u + B2 q)`` against
    ``Mx x_k = const x_k + left (right x_k)``: it is formed as
    ``a0 (B1 u + B2 q) + (a0 A - const) x_k - left (right x_k)``, where
    ``a0 A - const`` is zero (QL2) or a few entries (the element
    parameters' share in Kogan's and tangent hyperbolas' steps).
    """
    n, nw = model.n_states, model.n_parameters
    x = ref.x
    base = ev.parts(0.0, 0.0, None)
    E = base.f.shape[0]
    a0 = sum(term.weight for term in terms if term.derivative == 0)
    f0 = base.f if a0 == 1.0 else a0 * base.f
    h0 = base.h if a0 == 1.0 else a0 * base.h
    F = np.zeros((E, 1 + nw, n))  # [g0; Mw^T]
    MwT = F[:, 1:]
    const = np.zeros((n, n))
    lefts: list[np.ndarray] = []
    rights: list[np.ndarray] = []
    Hx: np.ndarray | None = None
    Hw: np.ndarray | None = None
    for term in terms:
        a = term.weight
        if term.derivative == 0:
            continue
        if term.derivative == 1:
            e = ev.parts(term.at, term.at, increment, values=False)
            qx = e.qz[:, :, :n]
            const += a * e.A
            lefts.append(a * e.B2)
            rights.append(qx)
            Hx = _accumulate(Hx, a, e.C1 + left_times(e.D12, qx))
            e2 = e if term.parameter_state_at is None else \
                ev.parts(term.parameter_state_at, term.at, increment, values=False)
            qw = e2.qz[:, :, n:]
            _add_transposed(MwT, a, e2.Mth, e2.B2, qw)
            Hw = _accumulate(Hw, a, _pad_theta(e2.Hth, nw) + left_times(e2.D12, qw))
        else:
            w = ref.w if term.at == 0.0 else ref.w + term.at * increment.w
            xa = x if term.at == 0.0 else x + term.at * increment.x
            dp = model.jacobian_derivative_parts(t, xa, w, u, increment.x, increment.w)
            c = 0.5 * a  # 1/j! with j = 2, one factor frozen at D (eq. 33)
            qx, dqx = dp.qz[:, :, :n], dp.dqz[:, :, :n]
            qw, dqw = dp.qz[:, :, n:], dp.dqz[:, :, n:]
            const += c * dp.dA
            lefts += [c * dp.dB2, c * dp.B2]
            rights += [qx, dqx]
            _add_transposed(MwT, c, dp.dMth, dp.dB2, qw, dp.B2, dqw)
            Hx = _accumulate(Hx, c, dp.dC1 + left_times(dp.dD12, qx)
                             + left_times(dp.D12, dqx))
            Hw = _accumulate(Hw, c, _pad_theta(dp.dHth, nw) + left_times(dp.dD12, qw)
                             + left_times(dp.D12, dqw))
    if Hx is None:  # no derivative term
        Hx, Hw = np.zeros((E, model.n_outputs, n)), np.zeros((E, model.n_outputs, nw))
    left = np.concatenate(lefts, axis=1) if lefts else np.zeros((n, 0))
    right = np.concatenate(rights, axis=1) if rights else np.zeros((E, 0, n))
    g0 = F[:, 0]
    g0[:] = base.f_in if a0 == 1.0 else a0 * base.f_in
    delta = a0 * base.A - const
    if delta.any():  # zero in a QL2 step: no pass over the points
        g0 += _low_rank_product(delta, x)
    if left.shape[1]:
        # einsum: a broadcast matmul of (R, n) by (n, 1) costs a call per point
        g0 -= times_transposed(np.einsum("erj,ej->er", right, x), left)
    return LinearModel(f0, LowRankJacobian(const, left, right), MwT.transpose(0, 2, 1), h0, Hx,
                       Hw, forcing=F)


def _accumulate(acc: np.ndarray | None, a: float, part: np.ndarray) -> np.ndarray:
    """``acc + a part``, in place; ``a part`` itself for the first term (``acc`` None).

    ``part`` is the caller's temporary, scaled in place: no zero array to add
    to, no copy for ``a = 1`` (passes over all points, on long records).
    """
    if a != 1.0:
        part *= a
    if acc is None:
        return part
    acc += part
    return acc


def _add_transposed(MwT: np.ndarray, a: float, Mth: np.ndarray, *pairs: np.ndarray) -> None:
    """``MwT += a ([Mth, 0] + sum K Z)^T`` for the pairs ``(K (n, k), Z (E, k, nw))``.

    ``MwT`` is (E, nw, n); ``Mth`` (E, n, d) a view of its (E, d, n) transpose.
    """
    d = Mth.shape[2]
    part = np.zeros_like(MwT)
    part[:, :d] = Mth.transpose(0, 2, 1)
    for K, Z in zip(pairs[::2], pairs[1::2], strict=True):
        part += np.tensordot(Z, K, axes=(1, 1))  # (E, nw, n)
    if a != 1.0:
        part *= a
    MwT += part


def _pad_theta(Kth: np.ndarray, nw: int) -> np.ndarray:
    """``[Kth, 0]``: the theta columns, zero for the nonlinearity's parameters."""
    out = np.zeros((*Kth.shape[:2], nw))
    out[:, :, : Kth.shape[2]] = Kth
    return out
