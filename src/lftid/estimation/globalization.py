"""Aids that widen the convergence range: composable options of :func:`lftid.estimate`.

The paper widens the range by raising the order of the procedure. These
aids work with every procedure (QL2, tangent hyperbolas, Kogan, a user's),
each a small object, in the spirit of optimistix (a damped or regularised
descent is a new combination, not a new loop):

* :class:`Backtracking`: the update of ``z0`` is damped, its length chosen
  by a monotonicity test on the cost of the *re-simulated nonlinear* model
  (step halving, as output-error codes do). Bounds on parameters shorten
  the step too.
* :class:`LevenbergMarquardt`: a term ``lambda diag(V)`` added to the
  normal equations of eq. (30) (appended rows of the least-squares
  problem); ``lambda`` grows after an iteration that does not lower the
  re-simulated cost and shrinks after one that does.
* :class:`Segments`: multiple-shooting quasi-linearization. Each record is
  cut into segments with their own initial states; continuity between
  segments enters as penalty rows whose weight grows every iteration, and
  a final single-shooting polish from the segmented solution makes the
  trajectory exactly continuous.
* ``start="measured"`` or ``start=Blend(beta)``: the first trajectory takes
  the states that an output observes directly from the measurements,
  instead of from the simulation at the guesses (which may diverge). A
  quasi-linearization iterate is a whole trajectory, so it may start from
  data; an output-error method cannot.
* :class:`Continuation`: fit a short window of the record first, then
  extend it.

An aid leaves the fixed point alone: where the plain procedure converges,
the aided one converges to the same solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..names import shown

__all__ = ["Backtracking", "Blend", "Continuation", "LevenbergMarquardt", "Segments",
           "observed_states"]


@dataclass(frozen=True)
class Backtracking:
    """Step length of the update by a monotonicity test on the nonlinear cost.

    Parameters
    ----------
    shrink : float
        Factor applied to the step length after a failed test.
    min_step : float
        Smallest step length tried; below it the iteration stops as stalled.
    """

    shrink: float = 0.5
    min_step: float = 1.0 / 256.0

    def __post_init__(self):
        if not 0 < self.shrink < 1:
            raise ValueError(f"Backtracking.shrink must be in (0, 1), got {shown(self.shrink)}.")
        if not 0 < self.min_step <= 1:
            raise ValueError("Backtracking.min_step must be in (0, 1], got "
                             f"{shown(self.min_step)}.")


@dataclass(frozen=True)
class LevenbergMarquardt:
    """A Levenberg-Marquardt term ``lambda diag(V)`` in the least squares of eq. (30).

    Parameters
    ----------
    initial : float
        ``lambda`` after the first rejected iteration. While the plain steps
        lower the re-simulated cost ``lambda`` stays 0, so the aid leaves
        the procedure's path alone where it descends.
    increase, decrease : float
        Factors applied after a rejected and an accepted iteration.
    minimum, maximum : float
        Below ``minimum`` ``lambda`` returns to 0; beyond ``maximum`` the
        iteration stops as stalled.
    """

    initial: float = 1e-2
    increase: float = 10.0
    decrease: float = 0.2
    minimum: float = 1e-12
    maximum: float = 1e8

    def __post_init__(self):
        if not (self.initial > 0 and self.increase > 1 and 0 < self.decrease < 1):
            raise ValueError("LevenbergMarquardt needs initial > 0, increase > 1 and "
                             "0 < decrease < 1.")


@dataclass(frozen=True)
class Segments:
    """Multiple-shooting quasi-linearization.

    Parameters
    ----------
    count : int
        Segments per record (each at least two sample intervals long).
    penalty : float
        Initial weight of the continuity rows, relative to the scale of the
        states at the start.
    growth : float
        Factor by which the penalty grows every iteration.
    polish : bool
        Finish with the plain procedure on the whole record from the
        segmented solution, so that the trajectory is exactly continuous.
    """

    count: int = 4
    penalty: float = 1.0
    growth: float = 10.0
    polish: bool = True

    def __post_init__(self):
        if int(self.count) != self.count or self.count < 1:
            raise ValueError("Segments.count must be a positive integer, got "
                             f"{shown(self.count)}.")
        if not (self.penalty > 0 and self.growth >= 1):
            raise ValueError("Segments needs penalty > 0 and growth >= 1.")


@dataclass(frozen=True)
class Blend:
    """Start from ``(1 - beta) x_simulated + beta x_measured`` for the observed states."""

    beta: float = 0.5

    def __post_init__(self):
        if not 0 <= self.beta <= 1:
            raise ValueError(f"Blend.beta must be in [0, 1], got {shown(self.beta)}.")


@dataclass(frozen=True)
class Continuation:
    """Fit growing windows of each record: the given fractions of its duration.

    Parameters
    ----------
    fractions : tuple of float
        Window lengths as fractions of each record's duration, increasing,
        the last 1 (the whole record).
    max_steps : int, optional
        Most steps in each window before the last, which gets the
        estimation's ``max_steps``. A window only has to bring the guesses
        near the next one's solution; default: the estimation's own limit.
    """

    fractions: tuple[float, ...] = (0.25, 0.5, 1.0)
    max_steps: int | None = None

    def __post_init__(self):
        f = tuple(float(v) for v in self.fractions)
        if not f or any(not 0 < v <= 1 for v in f) or list(f) != sorted(f) or f[-1] != 1.0:
            raise ValueError("Continuation.fractions must increase within (0, 1] and end at 1.")
        object.__setattr__(self, "fractions", f)
        if self.max_steps is not None and (int(self.max_steps) != self.max_steps
                                           or self.max_steps < 1):
            raise ValueError("Continuation.max_steps must be a positive integer or None, got "
                             f"{shown(self.max_steps)}.")


def observed_states(model, w: np.ndarray, n_inputs: int) -> dict[int, int]:
    """Outputs that are exactly one state: ``{output index: state index}``.

    Checked numerically at two random points (an output that equals a state
    there, and whose Jacobian is that unit row, is taken to observe it).
    """
    rng = np.random.default_rng(0)
    n, r = model.n_states, model.n_outputs
    x = rng.normal(size=(2, n)) + 1.5
    u = rng.normal(size=(2, n_inputs))
    t = np.zeros(2)
    try:
        ev = model.evaluate(t, x, w, u, order=1)
    except (ValueError, ArithmeticError):
        return {}
    out = {}
    for i in range(r):
        for j in range(n):
            unit = np.zeros(n)
            unit[j] = 1.0
            if (np.allclose(ev.h[:, i], x[:, j], rtol=1e-12, atol=1e-12)
                    and np.allclose(ev.hx[:, i, :], unit, atol=1e-12)
                    and np.allclose(ev.hw[:, i, :], 0.0, atol=1e-12)):
                out[i] = j
                break
    return out
