"""The filter error method: estimation with process and measurement noise (FEM.md).

``gain`` (the steady-state gain and its exact derivatives), ``predictor``
(the predictor-corrector over a record, its innovations and their
sensitivities), ``noise`` (``F`` as unknowns, its compensation, the
``diag(K C) <= 1`` step), ``problem`` (the unknowns, the gain and the filter runs at a
point), ``safeguards`` (what keeps the iteration admissible and descending),
``estimator`` (the iteration), ``extended`` and ``extended_estimator``
(the extended Kalman filter, ``gain="extended"``), ``states`` (the filter's
states at an estimate) and ``dispatch`` (``lftid.estimate(noise="process")``).
"""

from .estimator import estimate_filter_error
from .gain import Gain, GainError, sampled_system, steady_gain
from .predictor import FilterRun, innovation_cost, innovation_covariance, run_filter
from .states import FilterStates, filter_states

__all__ = ["FilterRun", "FilterStates", "Gain", "GainError", "estimate_filter_error",
           "filter_states", "innovation_cost", "innovation_covariance", "run_filter",
           "sampled_system", "steady_gain"]
