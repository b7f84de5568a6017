"""Rational function approximation of generalized aerodynamic forces.

The tabulated generalized aerodynamic force matrix ``Q(ik)`` (rows: the
generalized forces, columns: the structural, control and gust modes) is
approximated by the rational function of MATH.md eq. (12),

    Q(sb) = A0 + A1 sb + A2 sb^2 + D (I sb - R)^-1 E sb,

in the non-dimensional Laplace variable ``sb = s b / V`` (``b`` reference
semichord [m], ``V`` airspeed [m/s]); on the imaginary axis ``s = i omega``
gives ``sb = i k`` with the reduced frequency ``k = omega b / V``. ``R`` is
diagonal with the negative lag roots ``-gamma_l`` (in reduced frequency), so
the lag states ``xa`` obey ``xa' = (V/b) R xa + E xi'`` in the state-space
model of eq. (13).

Two classical forms are fitted by :func:`fit_rfa`:

* **Roger** (``method="roger"``): ``Q = A0 + A1 sb + A2 sb^2 +
  sum_j A_{j+2} sb / (sb + gamma_j)``, one lag state per column (mode) per
  root. In the common ``A0..A2, D, E, R`` form the lag states are ordered
  root-major (state ``j * cols + c`` is root ``j``, column ``c``):
  ``D = [A3 A4 ...]`` (rows, nr cols), ``E = kron(ones((nr, 1)), I_cols)``,
  ``R = kron(diag(-gamma), I_cols)``. With fixed roots every element is an
  independent linear least-squares problem.
* **Karpel's minimum state** (``method="minimum-state"``): ``nlag`` lag
  states shared by all elements, ``D`` (rows, nlag) and ``E`` (nlag, cols)
  found by alternating least squares.

Both can optimise the lag roots (a bounded search on their logarithms:
L-BFGS-B with the exact gradient of the fitted cost, or Nelder-Mead),
enforce ``Q(0)`` exactly and fix ``A2``.

The package, one module per concept:

* :mod:`~lftid.ase.rfa.result`: :class:`RFAResult` and eq. (12) itself;
* :mod:`~lftid.ase.rfa.problem`: the weights and the weighted least-squares
  problem of one table with the polynomial terms projected out (variable
  projection: the fits solve only for the lag coefficients, the polynomial
  part is recovered once at the end);
* :mod:`~lftid.ase.rfa.roger`: Roger's fit at fixed roots;
* :mod:`~lftid.ase.rfa.minimum_state`: Karpel's alternating least squares
  and the joint refinement (:func:`scipy.optimize.least_squares`);
* :mod:`~lftid.ase.rfa.lags`: the default roots, the fit at fixed roots and
  the search for the roots;
* :mod:`~lftid.ase.rfa.fit`: :func:`fit_rfa` and its settings
  :class:`RFAOptions`.
"""

from lftid.ase.rfa.fit import RFAOptions, fit_rfa
from lftid.ase.rfa.lags import default_lag_roots
from lftid.ase.rfa.result import RFAResult

__all__ = ["RFAOptions", "RFAResult", "default_lag_roots", "fit_rfa"]
