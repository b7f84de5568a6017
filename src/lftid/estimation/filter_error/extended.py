"""The extended Kalman filter of the filter error method: a gain at every sample.

The steady-state filter (:mod:`.gain`) has one gain and one innovation
covariance for the whole record. Where the process noise's effect depends on
the state (a cubic stiffness: the local Jacobian, hence the spread of the
prediction error, changes with the amplitude), one covariance cannot
represent it and the estimates are biased (docs/filter-error.md). The
extended filter (FEM.md: "an extended filter relinearizes at every sample")
carries the prediction-error covariance along the record instead:

    S_k     = C_k P_k C_k' + R_m                 C_k = dg/dx at x~_k
    K_k     = P_k C_k' S_k^-1
    P^_k    = P_k - K_k S_k K_k'
    P_{k+1} = T_k P^_k T_k' + Q_k,                P_0 = 0

``T_k`` is the derivative of the RK4 prediction over the sample interval
at its stage states (the exact linearization of the discrete mean map, the
same matrix the sensitivities use, :func:`.predictor._sample_maps`);
``Q_k`` is the noise integral ``int Phi F F' Phi' ds`` over the interval,
as RK4 of ``Q' = A Q + Q A' + F F'`` from zero on the same stages. (A
trapezoidal rule was tried first. Its ``Q_qq``, which grows as ``dt^3``
through the coupling, is to leading order ``F^2 Ma^2 dt^3 / 2`` against the
integral's ``/ 3``; on a 60 s cubic record it put ``F_alpha`` 0.24 of its
bound from an independent extended filter's estimate, against 0.001 with
RK4.) ``P_0 = 0``: the
initial state is given or estimated, not drawn. ``R_m`` is the
measurement-noise covariance (diagonal), an unknown here: the innovation
covariance is ``S_k``, not a constant ``R`` with a closed-form update.

What is differentiated
----------------------
Within an iteration ``T_k`` and ``C_k`` are taken at the reference
trajectory (the previous iterate's filter, as the steady-state gain's
linearization point is). Their dependence on the parameters at those states
is exact (:meth:`~lftid.models.base.Model.jacobian_derivative`, through the
RK4 polynomial of ``T_k``), and so is everything that follows from them:
``dP_k``, ``dS_k``, ``dK_k`` by the recursion above differentiated, for
the parameters, the entries of ``F`` and of ``R_m``. Their dependence
through the states is neglected. At the estimate the reference is the
estimate's own filter, so the filter is the extended Kalman filter; the
term left out of the score, ``sum_k dL_k/dS_k dS_k/dx dx/dp``, has zero
mean at the truth because ``E[nu_k nu_k' | past] = S_k`` makes
``E[dL_k/dS_k | past] = 0`` while ``dS_k/dx dx/dp`` depends on the past
only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...models.base import Model
from ...numerics.compiled import compile_kernels, compiled_enabled
from ...numerics.grid import EvaluationPoints, Grid

__all__ = ["StagePoints", "TimeVaryingGain", "second_order_forcing", "stage_points",
           "time_varying_gain", "transition_maps"]


@dataclass(frozen=True)
class TimeVaryingGain:
    """The extended filter's gains and covariances along one record.

    Attributes
    ----------
    K : ndarray, shape (N, n, r)
        Gain ``K_k`` of each correction.
    S : ndarray, shape (N, r, r)
        Innovation covariance ``S_k``.
    P : ndarray, shape (N, n, n)
        Prediction-error covariance ``P_k`` before each correction.
    dK, dS : ndarray, shapes (N, c, n, r), (N, c, r, r), or None
        Their derivatives by the unknowns, where asked for.
    """

    K: np.ndarray
    S: np.ndarray
    P: np.ndarray
    dK: np.ndarray | None = None
    dS: np.ndarray | None = None


def _rk4_transition(A: np.ndarray, dA: np.ndarray | None, h: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray | None]:
    """RK4 of ``S' = fx S`` from the identity over each step, and its derivative.

    ``A`` (steps, 4, n, n) holds ``fx`` at the four stage points, ``dA``
    (steps, cw, 4, n, n) its derivatives by the parameters; the polynomial is
    that of :func:`.predictor._rk4_affine`.
    """
    n = A.shape[-1]
    eye = np.eye(n)
    hh = h[:, None, None]
    A0, A1, A2, A3 = (A[:, i] for i in range(4))
    t1 = A0
    t2 = A1 @ (eye + 0.5 * hh * t1)
    t3 = A2 @ (eye + 0.5 * hh * t2)
    t4 = A3 @ (eye + hh * t3)
    T = eye + hh / 6.0 * (t1 + 2.0 * t2 + 2.0 * t3 + t4)
    if dA is None:
        return T, None
    hc = h[:, None, None, None]
    B = [A0[:, None], A1[:, None], A2[:, None], A3[:, None]]
    d1 = dA[:, :, 0]
    d2 = dA[:, :, 1] @ (eye + 0.5 * hh * t1)[:, None] + B[1] @ (0.5 * hc * d1)
    d3 = dA[:, :, 2] @ (eye + 0.5 * hh * t2)[:, None] + B[2] @ (0.5 * hc * d2)
    d4 = dA[:, :, 3] @ (eye + hh * t3)[:, None] + B[3] @ (hc * d3)
    return T, hc / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)


def _lyapunov_rk4(A: np.ndarray, dA: np.ndarray | None, h: np.ndarray, Q: np.ndarray,
                  dQ: np.ndarray | None, FF: np.ndarray, dFF: np.ndarray | None,
                  record: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """One RK4 step of ``Q' = A Q + Q A' + F F'`` for a stack of steps, and its derivative.

    ``A`` (K, 4, n, n) and ``dA`` (K, c, 4, n, n) as in :func:`_rk4_transition`,
    ``Q`` (K, n, n), ``dQ`` (K, c, n, n), ``FF`` (n, n) and ``dFF`` (c, n, n)
    the noise intensity and its derivatives; ``h`` (K,) the step lengths.
    ``record`` (K, 4, n, n), where given, receives the four stage values.
    """
    hh = h[:, None, None]
    hc = h[:, None, None, None]

    def lyap(Ai: np.ndarray, X: np.ndarray) -> np.ndarray:
        Y = Ai @ X
        return Y + np.swapaxes(Y, -1, -2)

    coef = (0.5, 0.5, 1.0)
    ks, dks = [], []
    X, dX = Q, dQ
    for i in range(4):
        if record is not None:
            record[:, i] = X
        Ai = A[:, i]
        k = lyap(Ai, X) + FF
        ks.append(k)
        if dA is not None:
            dk = lyap(Ai[:, None], dX) + lyap(dA[:, :, i], X[:, None]) + dFF
            dks.append(dk)
        if i < 3:
            X = Q + coef[i] * hh * k
            if dA is not None:
                dX = dQ + coef[i] * hc * dk
    Q_new = Q + hh / 6.0 * (ks[0] + 2.0 * ks[1] + 2.0 * ks[2] + ks[3])
    if dA is None:
        return Q_new, None
    return Q_new, dQ + hc / 6.0 * (dks[0] + 2.0 * dks[1] + 2.0 * dks[2] + dks[3])


@dataclass(frozen=True)
class StagePoints:
    """The reference's RK4 stages of every sample interval, with ``fx`` there.

    Attributes
    ----------
    t, x, u : ndarray, shapes (M,), (M, n), (M, m_u)
        Times, states and inputs of the ``M = 4 m (N - 1)`` stages, in the
        order [interval, step within it, stage].
    A : ndarray, shape (N - 1, m, 4, n, n)
        ``df/dx`` at each of them.
    h : ndarray, shape (N - 1, m)
        The step lengths [s].
    rows : slice
        The steps of the grid they cover (the rows of ``stages``).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    A: np.ndarray
    h: np.ndarray
    rows: slice


def stage_points(model: Model, w: np.ndarray, grid: Grid, ev: EvaluationPoints,
                 stages: np.ndarray) -> StagePoints | None:
    """:class:`StagePoints` of a reference (``stages`` (S, 4, n)); None for one sample.

    Raises
    ------
    ValueError
        The sample intervals hold different numbers of RK4 steps.
    """
    n = stages.shape[-1]
    nodes = np.asarray(grid.sample_nodes)
    N = nodes.size
    counts = np.diff(nodes)
    if counts.size and np.any(counts != counts[0]):
        raise ValueError("the extended filter needs the same number of RK4 steps in every "
                         "sample interval.")
    if N < 2:
        return None
    m = int(counts[0])
    first, steps = int(nodes[0]), m * (N - 1)
    sl = slice(first, first + steps)
    idx = np.stack([ev.start[sl], ev.mid[sl], ev.mid[sl], ev.end[sl]], axis=1).ravel()
    t, x, u = ev.t[idx], stages[sl].reshape(-1, n), ev.u[idx]
    A = model.evaluate(t, x, w, u, order=1).fx.reshape(N - 1, m, 4, n, n)
    h = np.asarray(grid.h, dtype=float)[sl].reshape(N - 1, m)
    return StagePoints(t, x, u, A, h, sl)


def transition_maps(model: Model, w: np.ndarray, grid: Grid, ev: EvaluationPoints,
                    stages: np.ndarray, FF: np.ndarray, *,
                    derivatives: tuple[np.ndarray, int, np.ndarray] | None = None,
                    points: StagePoints | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``T_k`` and ``Q_k`` of every sample interval at the given stage states, and derivatives.

    ``T_k`` is RK4 of ``S' = fx S`` from the identity over the interval's
    steps, ``Q_k`` RK4 of ``Q' = fx Q + Q fx' + F F'`` from zero, both with
    ``fx`` at the reference's stage states: the prediction-error covariance
    grows as ``P -> T_k P T_k' + Q_k``.

    Parameters
    ----------
    model : Model
    w : ndarray, shape (nw,)
    grid, ev : Grid, EvaluationPoints
    stages : ndarray, shape (S, 4, n)
        The RK4 stage states of the reference (:attr:`.predictor.FilterRun.stages`).
    FF : ndarray, shape (n, n)
        ``F F'``.
    derivatives : (w_columns, c, dFF), optional
        Differentiate by ``c`` unknowns: the parameters ``w_columns`` (cw,)
        are the first ``cw`` of them; ``dFF`` (c, n, n) is ``d(F F')`` by each.
    points : StagePoints, optional
        :func:`stage_points` of the same reference, where already formed.

    Returns
    -------
    T, Q : ndarray, shape (N-1, n, n)
    dT, dQ : ndarray, shape (N-1, c, n, n), or None
    """
    n = stages.shape[-1]
    c = derivatives[1] if derivatives is not None else 0
    sp = points if points is not None else stage_points(model, w, grid, ev, stages)
    if sp is None:
        z, dz = np.zeros((0, n, n)), np.zeros((0, c, n, n))
        return z, z, (dz if derivatives else None), (dz if derivatives else None)
    N1, m = sp.h.shape
    steps = N1 * m
    t, x, u = sp.t, sp.x, sp.u
    A = sp.A.reshape(steps, 4, n, n)
    dA = None
    if derivatives is not None:
        w_columns, _, dFF = derivatives
        dA = np.zeros((steps, c, 4, n, n))
        zero = np.zeros_like(x)
        for j, col in enumerate(w_columns):
            dw = np.zeros(w.size)
            dw[col] = 1.0
            dA[:, j] = model.jacobian_derivative(t, x, w, u, zero, dw).dfx.reshape(
                steps, 4, n, n)
    Ts, dTs = _rk4_transition(A, dA, sp.h.reshape(-1))
    # the m steps of every interval at once: index [interval, step within it]
    A, h, Ts = sp.A, sp.h, Ts.reshape(N1, m, n, n)
    if dA is not None:
        dA, dTs = dA.reshape(N1, m, *dA.shape[1:]), dTs.reshape(N1, m, *dTs.shape[1:])
    T = Ts[:, 0]
    dT = None if dTs is None else dTs[:, 0]
    Q = np.zeros((N1, n, n))
    dQ = None if dA is None else np.zeros((N1, c, n, n))
    Q, dQ = _lyapunov_rk4(A[:, 0], None if dA is None else dA[:, 0], h[:, 0], Q, dQ, FF,
                          None if dA is None else dFF)
    for i in range(1, m):
        if dT is not None:
            dT = dTs[:, i] @ T[:, None] + Ts[:, i][:, None] @ dT
        T = Ts[:, i] @ T
        Q, dQ = _lyapunov_rk4(A[:, i], None if dA is None else dA[:, i], h[:, i], Q, dQ, FF,
                              None if dA is None else dFF)
    return T, 0.5 * (Q + np.swapaxes(Q, -1, -2)), dT, dQ


def second_order_forcing(model: Model, w: np.ndarray, grid: Grid, ev: EvaluationPoints,
                         stages: np.ndarray, gain: TimeVaryingGain, FF: np.ndarray,
                         points: StagePoints | None = None) -> np.ndarray:
    """The second-order filter's mean correction ``1/2 sum_ij d2f/dx_i dx_j P_ij`` at the stages.

    The expectation of ``f`` under a spread ``P`` of the state is, to second
    order, ``f(m) + 1/2 tr(H_f P)``; the extended filter keeps ``f(m)``. For
    a cubic stiffness ``Ma3 alpha^3`` the term is ``3 Ma3 m P_aa``: a
    stiffness linear in ``alpha`` that an estimate of ``Ma`` would take up.
    ``P`` at the stages is that of the RK4 steps of ``P' = A P + P A' + F F'``
    from the corrected covariance ``P^_k`` (its stage values, as for the
    mean; a linear interpolation between ``P^_k`` and ``P_{k+1}`` was tried
    first and moved the likelihood by 0.8 % of the term's effect on it);
    ``H_f P`` comes from the model's Jacobian derivative along ``P``'s
    eigenvectors scaled by the roots of their eigenvalues (signed), at the
    reference's stage states.

    Parameters
    ----------
    model, w, grid, ev : as for :func:`transition_maps`
    stages : ndarray, shape (S, 4, n)
        The reference's RK4 stage states.
    gain : TimeVaryingGain
        The filter along that reference (its ``P``, ``K`` and ``S``).
    FF : ndarray, shape (n, n)
        ``F F'``.
    points : StagePoints, optional
        :func:`stage_points` of the same reference, where already formed.

    Returns
    -------
    ndarray, shape (S, 4, n)
        The term to add to the right-hand side at each stage
        (:func:`~.predictor.run_filter`'s ``forcing``).
    """
    n = stages.shape[-1]
    out = np.zeros_like(stages)
    sp = points if points is not None else stage_points(model, w, grid, ev, stages)
    if sp is None:
        return out
    N1, m = sp.h.shape
    K, S, P = gain.K, gain.S, gain.P
    P = (P - K @ S @ np.swapaxes(K, -1, -2))[:-1]                 # P^_k, (N-1, n, n)
    Pst = np.empty((N1, m, 4, n, n))
    for i in range(m):  # the RK4 steps of every interval at once, their stage values kept
        P = _lyapunov_rk4(sp.A[:, i], None, sp.h[:, i], P, None, FF, None, record=Pst[:, i])[0]
    Pt = Pst.reshape(-1, n, n)
    t, x, u = sp.t, sp.x, sp.u
    # P = sum_j sign_j r_j r_j' (a stage value of P need not be positive semi-definite,
    # and tr(H P) is linear in P: the signs are kept, not clipped)
    lam, vec = np.linalg.eigh(0.5 * (Pt + np.swapaxes(Pt, -1, -2)))
    root = vec * np.sqrt(np.abs(lam))[:, None, :]
    zero_w = np.zeros(w.size)
    c = np.zeros((x.shape[0], n))
    for j in range(n):
        col = root[:, :, j]
        if not np.any(col):
            continue
        dfx = model.jacobian_derivative(t, x, w, u, col, zero_w).dfx
        c += 0.5 * np.sign(lam[:, j])[:, None] * np.einsum("kij,kj->ki", dfx, col)
    out[sp.rows] = c.reshape(N1 * m, 4, n)
    return out


def time_varying_gain(T: np.ndarray, Q: np.ndarray, C: np.ndarray, Rm: np.ndarray, *,
                      dT: np.ndarray | None = None, dQ: np.ndarray | None = None,
                      dC: np.ndarray | None = None, dRm: np.ndarray | None = None
                      ) -> TimeVaryingGain:
    """The recursion of the module's docstring along one record, with its derivatives.

    Parameters
    ----------
    T, Q : ndarray, shape (N-1, n, n)
        Transition and noise covariance of each sample interval
        (:func:`transition_maps`).
    C : ndarray, shape (N, r, n)
        Output Jacobian at each predicted state.
    Rm : ndarray, shape (r, r)
        Measurement-noise covariance.
    dT, dQ : ndarray, shape (N-1, c, n, n), optional
        Their derivatives by each of the ``c`` unknowns (zero where they do
        not depend on one); with ``dC`` (N, c, r, n) and ``dRm`` (c, r, r)
        asks for the derivatives.

    Raises
    ------
    FloatingPointError
        ``S_k`` is singular or ``P_k`` non-finite (the sample is named).
    """
    N, r, n = C.shape
    derivs = dT is not None
    K, S, P_all = np.empty((N, n, r)), np.empty((N, r, r)), np.empty((N, n, n))
    c = dT.shape[1] if derivs else 0
    dK = np.empty((N, c, n, r)) if derivs else None
    dS = np.empty((N, c, r, r)) if derivs else None
    kernel = _kernel()
    if kernel is not None:  # the same operations, compiled: the loop's numpy calls on
        # 2 x 2 matrices cost 40 times their arithmetic
        z4, z3 = np.zeros((max(N - 1, 0), c, n, n)), np.zeros((c, r, r))
        args = [np.ascontiguousarray(a, dtype=float) for a in (
            T, Q, C, Rm, dT if derivs else z4, dQ if derivs else z4,
            dC if derivs else np.zeros((N, c, r, n)), dRm if derivs else z3)]
        outs = (K, S, P_all, dK if derivs else np.empty((N, 0, n, r)),
                dS if derivs else np.empty((N, 0, r, r)))
        failed = int(kernel(*args, derivs, *outs))
        if failed >= 0:
            raise FloatingPointError(f"the extended filter's covariance became singular or "
                                     f"non-finite at sample {failed}")
        return TimeVaryingGain(K, S, P_all, dK, dS)
    P = np.zeros((n, n))
    dP = np.zeros((c, n, n))
    for k in range(N):
        Ck = C[k]
        PCt = P @ Ck.T
        Sk = Ck @ PCt + Rm
        # S = C P C' + R_m is positive definite with R_m (the caller keeps its variances
        # positive): one inverse, no factorization (which doubled the loop's cost)
        Si = np.linalg.inv(Sk)
        if not np.all(np.isfinite(Si)):
            raise FloatingPointError(f"the extended filter's innovation covariance is "
                                     f"singular at sample {k}")
        Kk = PCt @ Si
        P_all[k], S[k], K[k] = P, Sk, Kk
        Pf = P - Kk @ PCt.T
        if derivs:
            dCk = dC[k]
            dPCt = dP @ Ck.T + P @ dCk.transpose(0, 2, 1)         # (c, n, r)
            X = dCk @ PCt
            dSk = X + X.transpose(0, 2, 1) + Ck @ dP @ Ck.T + dRm
            dKk = dPCt @ Si - Kk @ dSk @ Si
            dS[k], dK[k] = dSk, dKk
            Y = dPCt @ Kk.T
            dPf = dP - Y - Y.transpose(0, 2, 1) + Kk @ dSk @ Kk.T
        if k == N - 1:
            break
        Tk = T[k]
        P = Tk @ Pf @ Tk.T + Q[k]
        P = 0.5 * (P + P.T)
        if derivs:
            Z = dT[k] @ Pf @ Tk.T
            dP = Z + Z.transpose(0, 2, 1) + Tk @ dPf @ Tk.T + dQ[k]
            # symmetrized as P is: the recursion amplifies an antisymmetric part
            # ((I + K C) X (I - K C)' for dP = X), which round-off seeds
            dP = 0.5 * (dP + dP.transpose(0, 2, 1))
        if not np.all(np.isfinite(P)):
            raise FloatingPointError(f"the extended filter's covariance became non-finite "
                                     f"after sample {k}")
    return TimeVaryingGain(K, S, P_all, dK, dS)


def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` of 2-D arrays by loops (compiled: small matrices, no BLAS call)."""
    out = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


def _sym(A: np.ndarray) -> np.ndarray:
    return 0.5 * (A + A.T)


def recursion_kernel(T: np.ndarray, Q: np.ndarray, C: np.ndarray, Rm: np.ndarray,
                     dT: np.ndarray, dQ: np.ndarray, dC: np.ndarray, dRm: np.ndarray,
                     derivs: bool, K: np.ndarray, S: np.ndarray, P_all: np.ndarray,
                     dK: np.ndarray, dS: np.ndarray) -> int:
    """:func:`time_varying_gain`'s loop, compiled; -1, or the sample where it failed.

    The same equations in the same order as the numpy loop (products by
    :func:`_mm`), filling ``K, S, P_all`` and, with ``derivs``, ``dK, dS``.
    """
    N, n = C.shape[0], C.shape[2]
    c = dT.shape[1]
    P = np.zeros((n, n))
    dP = np.zeros((c, n, n))
    dPf = np.zeros((c, n, n))
    for k in range(N):
        Ck = C[k]
        Ct = Ck.T.copy()
        PCt = _mm(P, Ct)
        Sk = _mm(Ck, PCt) + Rm
        Si = np.linalg.inv(Sk)
        if not np.all(np.isfinite(Si)):
            return k
        Kk = _mm(PCt, Si)
        P_all[k] = P
        S[k] = Sk
        K[k] = Kk
        Pf = P - _mm(Kk, PCt.T.copy())
        if derivs:
            Kt = Kk.T.copy()
            for j in range(c):
                dCk = dC[k, j]
                dPCt = _mm(dP[j], Ct) + _mm(P, dCk.T.copy())
                X = _mm(dCk, PCt)
                dSk = X + X.T + _mm(_mm(Ck, dP[j]), Ct) + dRm[j]
                KdS = _mm(Kk, dSk)
                dK[k, j] = _mm(dPCt, Si) - _mm(KdS, Si)
                dS[k, j] = dSk
                Y = _mm(dPCt, Kt)
                dPf[j] = dP[j] - Y - Y.T + _mm(KdS, Kt)
        if k == N - 1:
            break
        Tk = T[k]
        Tt = Tk.T.copy()
        P = _sym(_mm(_mm(Tk, Pf), Tt) + Q[k])
        if derivs:
            for j in range(c):
                Z = _mm(_mm(dT[k, j], Pf), Tt)
                dP[j] = _sym(Z + Z.T + _mm(_mm(Tk, dPf[j]), Tt) + dQ[k, j])
        if not np.all(np.isfinite(P)):
            return k
    return -1


_COMPILED: dict = {}


def _kernel():
    """:func:`recursion_kernel` compiled on first use; None where the compiled loops are off."""
    if not compiled_enabled():
        return None
    if not _COMPILED:
        compiled = compile_kernels(globals(), ("_mm", "_sym"), ("recursion_kernel",))
        if compiled is None:
            return None
        _COMPILED.update(compiled)
    return _COMPILED["recursion_kernel"]
