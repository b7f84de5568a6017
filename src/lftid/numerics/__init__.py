"""The numerical machinery under the simulator and the estimator.

* :mod:`~lftid.numerics.grid`: the fixed integration grid and its evaluation points;
* :mod:`~lftid.numerics.rk4`: the one RK4 stepping contract, as a Python loop
  over a stage function and as compiled loops;
* :mod:`~lftid.numerics.compiled`: the switch between the compiled (numba)
  and the numpy loops.
"""

from .compiled import compiled_available, compiled_enabled, use_compiled
from .grid import EvaluationPoints, Grid, hermite_midpoints
from .rk4 import ARRAYS, FLOATS, StateAlgebra, rk4_fixed

__all__ = ["ARRAYS", "FLOATS", "EvaluationPoints", "Grid", "StateAlgebra",
           "compiled_available", "compiled_enabled", "hermite_midpoints", "rk4_fixed",
           "use_compiled"]
