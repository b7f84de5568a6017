"""The fixed integration grid and the compiled-loop switch (a re-export).

The code lives in :mod:`lftid.numerics.grid` (:class:`Grid`,
:class:`EvaluationPoints`, :func:`hermite_midpoints`) and
:mod:`lftid.numerics.compiled` (:func:`use_compiled` and its companions);
``lftid.grid`` keeps every name importable where it was.
"""

from .numerics.compiled import (
    compile_kernels,
    compiled_available,
    compiled_enabled,
    use_compiled,
)
from .numerics.grid import EvaluationPoints, Grid, hermite_midpoints

__all__ = ["EvaluationPoints", "Grid", "compile_kernels", "compiled_available",
           "compiled_enabled", "hermite_midpoints", "use_compiled"]
