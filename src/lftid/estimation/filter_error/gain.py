"""The steady-state gain of the filter error method, and its exact derivatives.

FEM.md: the predictor-corrector uses one gain ``K`` for the whole record,
from the system linearized once per iteration (``A = df/dx``, ``C = dg/dx``
averaged over the samples of the reference trajectory, Jategaonkar's choice
for nonlinear models; exact for a linear one).

What is solved, and why
-----------------------
The unknowns are those of the innovation form (Maine and Iliff): the
process-noise distribution ``F`` and the innovation covariance ``R``
(the ``R`` of the cost ``J = 1/2 sum nu' R^-1 nu + N/2 ln det R``), not the
measurement-noise covariance ``G G'``. With the sampled system

    Phi = expm(A dt),   Qd = int_0^dt expm(A s) F F' expm(A s)' ds   (Van Loan)

the one-step prediction-error covariance ``P`` of the steady-state Kalman
filter satisfies exactly

    P = Phi (P - P C' R^-1 C P) Phi' + Qd,        K = P C' R^-1          (1)

since the innovation covariance is ``C P C' + G G' = R``. This is the exact
discrete counterpart of ml_fem's first-order continuous Riccati equation
``A P + P A' - P C' R^-1 C P / dt + F F' = 0`` (which it approaches as
``dt -> 0``); we solve the discrete one because it is exact for the sampled
data and can be checked against :func:`scipy.linalg.solve_discrete_are`
(the measurement-noise covariance it implies is ``G G' = R - C P C'``).
Equation (1) is not a standard DARE (its denominator is ``R``, not
``R + C P C'``): it is solved by Newton's method on its ``n^2`` unknowns,
from the DARE solution with ``G G' = R``, which lies above it.

``diag(K C) <= 1`` is the condition that ``G G' = R - C P C'`` keeps a
non-negative diagonal (FEM.md; ml_fem's ``kcle1``); where Newton's method
finds no solution of (1) the filter has no admissible gain and
:class:`GainError` is raised.

Derivatives
-----------
``dK/dp`` is exact (not finite differences of the Riccati solution as in
ml_fem): (1) differentiated is a linear equation in ``dP`` with the same
operator as the Newton step, and ``dPhi``, ``dQd`` come from the Frechet
derivative of the Van Loan exponential (:func:`scipy.linalg.expm_frechet`).
``dA/dth`` and ``dC/dth`` are the averaged directional derivatives of the
model's Jacobians (:class:`~lftid.models.base.JacobianDerivative`), at the
*fixed* reference states: the dependence of the linearization point on the
parameters is neglected (none for a linear model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, expm_frechet, lu_factor, lu_solve, solve_discrete_are

__all__ = ["Gain", "GainError", "sampled_system", "steady_gain"]

_NEWTON_TOL = 1e-14
_NEWTON_MAX = 60


class GainError(ValueError):
    """No steady-state gain: equation (1) has no admissible solution.

    The process noise ``F`` is too large for the innovation covariance ``R``
    (``C P C'`` would exceed ``R``, ``diag(K C) > 1``).
    """


@dataclass(frozen=True)
class Gain:
    """A steady-state gain and what it was computed from.

    Attributes
    ----------
    K : ndarray, shape (n, r)
        Gain of the correction ``x^ = x~ + K nu``.
    P : ndarray, shape (n, n)
        Covariance of the one-step prediction error ``x - x~``.
    Phi, Qd : ndarray, shape (n, n)
        The sampled system: transition matrix and process-noise covariance.
    A, C : ndarray, shapes (n, n), (r, n)
        The linearized system.
    R : ndarray, shape (r, r)
        Innovation covariance.
    dt : float
        Sample interval [s].
    FF : ndarray, shape (n, n)
        ``F F'``.
    """

    K: np.ndarray
    P: np.ndarray
    Phi: np.ndarray
    Qd: np.ndarray
    A: np.ndarray
    C: np.ndarray
    R: np.ndarray
    dt: float
    FF: np.ndarray
    _lu: tuple | None = None

    @property
    def KC(self) -> np.ndarray:
        """``K C`` (n, n); its diagonal must stay ``<= 1``."""
        return self.K @ self.C

    @property
    def measurement_noise(self) -> np.ndarray:
        """``G G' = R - C P C'``, the measurement-noise covariance the gain implies."""
        return self.R - self.C @ self.P @ self.C.T

    def derivative(self, dA: np.ndarray, dC: np.ndarray, dFF: np.ndarray,
                   dR: np.ndarray | None = None) -> np.ndarray:
        """``dK`` (n, r) for changes ``dA`` (n, n), ``dC`` (r, n), ``d(F F')``, ``dR`` (r, r).

        The exact derivative of (1): ``L(dP) = -dG`` with the Newton operator
        ``L``. ``dR`` (default none: ``R`` fixed) enters (1) through
        ``d(R^-1) = -R^-1 dR R^-1`` and the gain through ``K = P C' R^-1``.
        """
        n = self.A.shape[0]
        if self._lu is None:  # F = 0: K = 0 whatever A, C and R
            dQd = _van_loan_derivative(self, dA, dFF)[1]
            if not np.any(dQd):
                return np.zeros_like(self.K)
            raise GainError("the derivative of a zero gain along a process noise needs the "
                            "Riccati operator; use the gain at a non-zero F.")
        dPhi, dQd = _van_loan_derivative(self, dA, dFF)
        P, Phi, C, Ri = self.P, self.Phi, self.C, np.linalg.inv(self.R)
        Pf = P - P @ C.T @ Ri @ C @ P
        dM = P @ dC.T @ Ri @ C @ P
        dG = dPhi @ Pf @ Phi.T + Phi @ Pf @ dPhi.T - Phi @ (dM + dM.T) @ Phi.T + dQd
        dRi = np.zeros_like(Ri) if dR is None else -Ri @ dR @ Ri
        if dR is not None:
            dG -= Phi @ P @ C.T @ dRi @ C @ P @ Phi.T
        dP = lu_solve(self._lu, -dG.reshape(-1, order="F")).reshape(n, n, order="F")
        dP = 0.5 * (dP + dP.T)
        return (dP @ C.T + P @ dC.T) @ Ri + P @ C.T @ dRi


def sampled_system(A: np.ndarray, F: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``Phi = expm(A dt)`` and ``Qd`` by Van Loan's method.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    F : ndarray, shape (n, n)
        Process-noise distribution (``F F'`` is the spectral density of ``F w``).
    dt : float
        Sample interval [s].
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = F @ F.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def _van_loan_derivative(g: Gain, dA: np.ndarray, dFF: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    n = g.A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -g.A, g.FF, g.A.T
    dM = np.zeros_like(M)
    dM[:n, :n], dM[:n, n:], dM[n:, n:] = -dA, dFF, dA.T
    E, dE = expm_frechet(M * g.dt, dM * g.dt)
    dPhi = dE[n:, n:].T
    dQd = dPhi @ E[:n, n:] + g.Phi @ dE[:n, n:]
    return dPhi, 0.5 * (dQd + dQd.T)


def steady_gain(A: np.ndarray, C: np.ndarray, F: np.ndarray, R: np.ndarray, dt: float) -> Gain:
    """Solve (1) for the steady-state gain.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State Jacobian of the linearized model [1/s].
    C : ndarray, shape (r, n)
        Output Jacobian.
    F : ndarray, shape (n, n)
        Process-noise distribution.
    R : ndarray, shape (r, r)
        Innovation covariance (symmetric positive definite).
    dt : float
        Sample interval [s].

    Raises
    ------
    GainError
        (1) has no solution with ``R - C P C'`` positive semi-definite.
    """
    A, C, F, R = (np.asarray(a, dtype=float) for a in (A, C, F, R))
    n, r = A.shape[0], C.shape[0]
    Phi, Qd = sampled_system(A, F, dt)
    if not np.any(F):
        return Gain(np.zeros((n, r)), np.zeros((n, n)), Phi, Qd, A, C, R, float(dt), F @ F.T)
    Ri = np.linalg.inv(R)
    try:
        P = solve_discrete_are(Phi.T, C.T, Qd, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise GainError(f"the Riccati equation of the sampled system has no solution ({exc})"
                        ) from None
    eye = np.eye(n * n)
    kron_phi = np.kron(Phi, Phi)
    for _ in range(_NEWTON_MAX):
        M = P @ C.T @ Ri @ C  # K C
        G = Phi @ (P - M @ P) @ Phi.T + Qd - P
        L = kron_phi @ (eye - np.kron(M, np.eye(n)) - np.kron(np.eye(n), M)) - eye
        dP = np.linalg.solve(L, -G.reshape(-1, order="F")).reshape(n, n, order="F")
        P = P + 0.5 * (dP + dP.T)
        if not np.all(np.isfinite(P)):
            break
        if np.max(np.abs(dP)) <= _NEWTON_TOL * max(np.max(np.abs(P)), 1e-300):
            break
    else:
        raise GainError("Newton's method on the innovation-form Riccati equation did not "
                        "converge: the process noise F is too large for the innovation "
                        "covariance R")
    K = P @ C.T @ Ri
    Rm = R - C @ P @ C.T
    if not np.all(np.isfinite(P)) or np.any(np.diag(Rm) < -1e-10 * np.diag(R)) \
            or np.any(np.linalg.eigvalsh(0.5 * (P + P.T)) < -1e-10 * max(np.abs(P).max(), 1.0)):
        raise GainError(f"no admissible steady-state gain: C P C' exceeds R (diag(K C) = "
                        f"{np.round(np.diag(K @ C), 4).tolist()}); the process noise F is too "
                        "large for the innovation covariance R")
    M = K @ C
    L = kron_phi @ (eye - np.kron(M, np.eye(n)) - np.kron(np.eye(n), M)) - eye
    return Gain(K, P, Phi, Qd, A, C, R, float(dt), F @ F.T, lu_factor(L))
