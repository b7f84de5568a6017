"""Cramer-Rao bounds of the filter error estimate, the innovation covariance estimated beside it.

The unknowns ``psi = [free parameters; entries of F; estimated x0]`` are
estimated together with the innovation covariance ``R``. The innovations
depend on ``R`` through the gain ``K = P C' R^-1`` (``P`` from the Riccati
equation, which holds ``R`` too), so ``R`` is not only the innovations'
covariance: the information of ``psi`` with ``R`` held, ``sum dnu' R^-1
dnu``, overstates what the data hold wherever ``psi`` and ``R`` trade off,
``F`` above all (the gain depends on about ``F^2 / R``; on the short-period
Monte Carlo at the severe level the spread of ``F_alpha`` was 1.35 times its
bound with ``R`` held, 1.05 times with ``R`` known). The bounds are the
``psi`` block of the inverse of the joint Fisher information of ``psi`` and
``rho``, the free entries of ``R`` (Gaussian innovations):

``I_ab = sum_k (dnu_k/da)' R^-1 (dnu_k/db) + N/2 tr(R^-1 dR/da R^-1 dR/db)``

(the second term for ``rho`` alone), that is the inverse of the Schur
complement ``I_pp - I_pr I_rr^-1 I_rp``. ``dnu/drho`` runs through the same
predictor-corrector sensitivities as ``F``'s columns, ``dK/drho`` from the
differentiated Riccati equation (:meth:`~.gain.Gain.derivative`).
"""

from __future__ import annotations

import numpy as np

from .gain import Gain
from .predictor import run_filter
from .problem import _Point, _Setup


def r_directions(structure: str, r: int) -> list[np.ndarray]:
    """The unit changes of ``R``'s free entries: ``(r, r)`` symmetric matrices.

    ``"diagonal"``: the ``r`` variances; ``"full"``: the ``r (r + 1) / 2``
    entries on and above the diagonal (an off-diagonal one moves both places).
    """
    out = []
    for i in range(r):
        for j in range(i, r if structure == "full" else i + 1):
            E = np.zeros((r, r))
            E[i, j] = E[j, i] = 1.0
            out.append(E)
    return out


def information_with_r_estimated(s: _Setup, pt: _Point, g: Gain, dK: np.ndarray,
                                 R: np.ndarray, structure: str) -> np.ndarray:
    """The information of ``psi`` once ``R`` (of ``structure``) is estimated too.

    Parameters
    ----------
    s, pt : the problem and the estimate.
    g : Gain
        The gain at the estimate.
    dK : ndarray, shape (c, n, r)
        ``dK/dpsi`` for the ``c`` unknowns ``psi`` (problem.py's layout).
    R : ndarray, shape (r, r)
        The innovation covariance at the estimate.
    structure : {"diagonal", "full"}
        The entries of ``R`` that are estimated.

    Returns
    -------
    ndarray, shape (c, c)
        ``I_pp - I_pr I_rr^-1 I_rp`` (see the module's docstring).
    """
    n, r = g.K.shape
    dirs = r_directions(structure, r)
    q = len(dirs)
    zeros = (np.zeros((n, n)), np.zeros((r, n)), np.zeros((n, n)))
    dKr = np.stack([g.derivative(*zeros, dR=E) for E in dirs]) if q else np.zeros((0, n, r))
    L = np.linalg.inv(np.linalg.cholesky(R))
    c, off = dK.shape[0], s.cw + s.cf
    info = np.zeros((c + q, c + q))
    x_start = off
    for ev, grid, y, f, x0 in zip(s.evs, s.grids, s.ys, s.x_free, pt.x0, strict=True):
        # the filter's columns: psi's parameters and F, R's entries, this record's x0
        xcols = x_start + np.arange(f.size)
        x_start += f.size
        local = np.concatenate([dK[:off], dKr, dK[xcols]])
        run = run_filter(s.model, pt.w, x0, g.K, grid, ev, y, w_columns=s.w_free, dK=local,
                         x_columns=f)
        J = np.einsum("ij,njc->nic", L, run.dnu).reshape(-1, local.shape[0])
        glob = np.r_[np.arange(off), c + np.arange(q), xcols].astype(int)
        info[np.ix_(glob, glob)] += J.T @ J
    Ri = np.linalg.inv(R)
    for a, Ea in enumerate(dirs):
        for b, Eb in enumerate(dirs):
            info[c + a, c + b] += 0.5 * s.n_samples * np.trace(Ri @ Ea @ Ri @ Eb)
    Ipp, Ipr, Irr = info[:c, :c], info[:c, c:], info[c:, c:]
    return Ipp - Ipr @ np.linalg.solve(Irr, Ipr.T) if q else Ipp
