"""Roger's form: every element an independent linear least-squares problem at fixed roots."""

from __future__ import annotations

import numpy as np

from lftid.ase.rfa.problem import Problem

__all__ = ["roger_coefficients", "roger_common_form"]


def roger_coefficients(prob: Problem, gam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lag design ``H`` (rows, cols, 2nk, nr) and the lag coefficients ``C`` (rows, cols, nr)."""
    H = prob.lag_design(gam)
    rows, cols = H.shape[:2]
    C = np.empty((rows, cols, gam.size))
    for i in range(rows):
        for j in range(cols):
            C[i, j] = np.linalg.lstsq(H[i, j], prob.z[i, j], rcond=None)[0]
    return H, C


def roger_common_form(C: np.ndarray, gam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roger's lag terms as ``D`` (rows, nr cols), ``E`` (nr cols, cols), ``R`` (nr cols, nr cols).

    Lag state ``j * cols + c`` is root ``j``, column ``c``.
    """
    rows, cols, _ = C.shape
    D = C.transpose(0, 2, 1).reshape(rows, gam.size * cols)
    E = np.kron(np.ones((gam.size, 1)), np.eye(cols))
    R = np.kron(np.diag(-gam), np.eye(cols))
    return D, E, R
