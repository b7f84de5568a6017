"""Measured orders of convergence of the procedures.

The paper claims second order for QL2 and third order for tangent
hyperbolas and Kogan. These are measurements to repeat, not facts to
assume, so lftid measures them in two ways:

* :func:`local_order`: the order of the iteration map itself. From a
  solution ``w*``, guesses ``w0 = w* (1 + delta d)`` for several ``delta``
  are each given *one* iteration; the slope of ``log e1`` against
  ``log delta`` is the order ``q`` of ``e1 = C e0^q``. This stays clear of
  the rounding floor, which a history of a few super-linear iterates hits
  after two or three of them.
* :func:`history_orders`: the classic ratios
  ``log(e_{k+1}/e_k) / log(e_k/e_{k-1})`` along one run's iterations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..estimation.estimate import estimate
from ..estimation.procedures import Procedure, get_procedure
from ..estimation.result import Estimate

__all__ = ["OrderMeasurement", "history_orders", "local_order"]


@dataclass(frozen=True)
class OrderMeasurement:
    """Errors after one iteration against the size of the initial error.

    Attributes
    ----------
    deltas : ndarray, shape (K,)
        Relative size of the initial parameter error.
    errors : ndarray, shape (K,)
        Max relative parameter error after one iteration.
    order : float
        Least-squares slope of ``log(errors)`` on ``log(initial errors)``.
    """

    method: str
    deltas: np.ndarray
    initial_errors: np.ndarray
    errors: np.ndarray
    order: float


def _relative_error(w: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(w - ref) / np.maximum(np.abs(ref), 1e-300)))


def local_order(model, records, solution: Mapping[str, float], method: str | Procedure,
                deltas: Sequence[float] = (0.08, 0.04, 0.02, 0.01), direction=None,
                floor: float = 1e-10, **kwargs) -> OrderMeasurement:
    """Measure the order of one iteration of ``method`` about ``solution``.

    Parameters
    ----------
    model, records
        As for :func:`lftid.estimate`.
    solution : mapping
        The converged parameters ``w*`` (from a tight run of the same problem).
    method : str or Procedure
    deltas : sequence of float
        Relative sizes of the initial error.
    direction : array_like, shape (nw_free,), optional
        Direction of the initial error (default alternating +1, -1, ...).
    floor : float
        Errors below this are rounding, not convergence, and are left out.
    **kwargs
        Passed to :func:`lftid.estimate` (``free``, ``x0``, ``refine``, ...).
    """
    proc = get_procedure(method)
    free = list(kwargs.pop("free", None) or model.parameter_names)
    ref = np.array([solution[k] for k in free])
    d = np.array(direction if direction is not None else
                 [(-1.0) ** i for i in range(len(free))], dtype=float)
    init, errs = [], []
    for delta in deltas:
        guess = dict(solution)
        for k, v in zip(free, ref * (1.0 + delta * d), strict=True):
            guess[k] = float(v)
        # one plain iteration: the order is the procedure's own
        res = estimate(model, records, guess, free=free, method=proc,
                       max_steps=proc.steps_per_iteration, **{"aids": "none", **kwargs})
        w1 = np.array([res.history[-1].params[k] for k in free]) if res.history else ref * np.nan
        init.append(_relative_error(ref * (1.0 + delta * d), ref))
        errs.append(_relative_error(w1, ref))
    init_a, errs_a = np.array(init), np.array(errs)
    ok = np.isfinite(errs_a) & (errs_a > floor)
    order = float(np.polyfit(np.log(init_a[ok]), np.log(errs_a[ok]), 1)[0]) if ok.sum() >= 2 \
        else float("nan")
    return OrderMeasurement(proc.name, np.asarray(deltas, dtype=float), init_a, errs_a, order)


def history_orders(result: Estimate, solution: Mapping[str, float],
                   floor: float = 1e-10) -> list[float]:
    """Order estimates from the iterations of one run, against ``solution``."""
    names = result.free_parameters
    ref = np.array([solution[k] for k in names])
    steps = max(h.stage for h in result.history) if result.history else 1
    ends = [h for h in result.history if h.stage == steps]
    e = [_relative_error(np.array([result.guess[k] for k in names]), ref)]
    e += [_relative_error(np.array([h.params[k] for k in names]), ref) for h in ends]
    return [float(np.log(e[i + 1] / e[i]) / np.log(e[i] / e[i - 1]))
            for i in range(1, len(e) - 1) if e[i + 1] > floor and e[i] < e[i - 1]]
