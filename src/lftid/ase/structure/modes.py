"""Normal modes of the reduced structure: massless freedoms condensed statically, then ``eigh``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

__all__ = ["normal_modes"]


def normal_modes(K: np.ndarray, M: np.ndarray, Ta: np.ndarray, names: Sequence[str],
                 n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_modes`` lowest modes of ``K phi = omega^2 M phi``, mass-normalised.

    Degrees of freedom without mass are condensed statically first (exact
    for them); each mode is signed so that its largest component (on all
    degrees of freedom) is positive.

    Parameters
    ----------
    K, M : ndarray, shape (nd, nd)
        Stiffness and mass on the free independent degrees of freedom.
    Ta : ndarray, shape (nf, nd)
        Their map to all degrees of freedom.
    names : sequence of str, length nd
        Their names (for the messages).
    n_modes : int

    Returns
    -------
    lam : ndarray, shape (n_modes,)
        ``omega^2`` [rad^2/s^2] (negative round-off set to 0).
    full : ndarray, shape (nf, n_modes)
        The mode shapes on all degrees of freedom.
    """
    nd = K.shape[0]
    if not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f"`n_modes` must be a positive integer; got {n_modes!r}.")
    scale = max(np.max(np.abs(np.diag(M))), np.finfo(float).tiny)
    massless = np.diag(M) <= 1e-14 * scale
    mm = np.flatnonzero(~massless)
    ss = np.flatnonzero(massless)
    if n_modes > mm.size:
        raise ValueError(
            f"`n_modes` = {n_modes}, but the model has only {mm.size} degrees of freedom "
            "with mass."
        )
    if ss.size:
        Kss = K[np.ix_(ss, ss)]
        try:
            G = -scipy.linalg.solve(Kss, K[np.ix_(ss, mm)], assume_a="sym")
        except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning):
            bad = [names[i] for i in ss]
            raise ValueError(
                f"degrees of freedom {bad} have neither mass nor stiffness; fix them or add "
                "a spring or a mass."
            ) from None
        Kc = K[np.ix_(mm, mm)] + K[np.ix_(mm, ss)] @ G
    else:
        G = np.zeros((0, mm.size))
        Kc = K[np.ix_(mm, mm)]
    Mc = M[np.ix_(mm, mm)]
    Kc = 0.5 * (Kc + Kc.T)
    try:
        lam, phi = scipy.linalg.eigh(Kc, Mc, subset_by_index=[0, n_modes - 1])
    except np.linalg.LinAlgError as exc:
        raise ValueError(f"the mass matrix is not positive definite ({exc}).") from None
    lam = np.where(lam < 0.0, 0.0, lam)
    Phi = np.zeros((nd, n_modes))
    Phi[mm] = phi
    Phi[ss] = G @ phi
    full = Ta @ Phi
    big = np.argmax(np.abs(full), axis=0)
    sign = np.sign(full[big, np.arange(n_modes)])
    sign[sign == 0] = 1.0
    full *= sign
    return lam, full
