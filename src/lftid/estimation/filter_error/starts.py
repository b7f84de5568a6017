"""The filter error method from several guesses of ``F``: local minima of the likelihood.

The likelihood is not convex in ``F``. On a record with one white gust
channel acting on both states (``docs/filter-error.md``), the method from
the guess ``F = [0.005, 0.005]'`` converged to a minimum where the column
lies on ``alpha'`` alone (``J/N = -9.00``, ``Mq`` half its true value);
from ``[0.005, 0.05]'`` the same record gives ``J/N = -10.56`` and the
right ``Mq``. Nothing inside one run shows that: each is a converged
minimum with its bounds.

:func:`start_guesses` makes the guesses (the given ``F``, then each
estimated entry 10 times larger, then each 10 times smaller), and
:func:`best_of_starts` picks the estimate of the lowest cost and says, in
its warnings, what every start reached.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ...status import Status
from ..result import Estimate
from .noise import NoiseStructure

__all__ = ["FACTORS", "best_of_starts", "start_guesses"]

#: The factors each estimated entry of ``F``'s guess is scaled by, in turn, for
#: the starts after the first (one entry at a time).
FACTORS = (10.0, 0.1)
#: Costs ``J/N`` closer than this (absolute; ``J/N`` is a log-likelihood per
#: sample, so 1e-6 is far below any difference that matters) are the same minimum.
SAME_COST = 1e-6


def start_guesses(structure: NoiseStructure, n_starts: int) -> list[tuple[str, np.ndarray]]:
    """``n_starts`` guesses of ``F`` (n, n), each with a description.

    The first is the guess itself; then, for each factor of :data:`FACTORS`
    and each estimated entry in turn, the guess with that entry scaled.

    Raises
    ------
    ValueError
        More starts than that makes (``1 + 2 x entries``), or none.
    """
    entries, labels = structure.entries, structure.labels
    most = 1 + len(FACTORS) * len(entries)
    if int(n_starts) != n_starts or not 1 <= n_starts <= most:
        raise ValueError(f"`noise_starts` must be an integer from 1 to {most} (the guess of F "
                         f"and each of its {len(entries)} estimated entries scaled by "
                         f"{' and '.join(f'{f:g}' for f in FACTORS)}), got {n_starts!r}.")
    out = [("the guess", structure.guess.copy())]
    for f in FACTORS:
        for (i, j), label in zip(entries, labels, strict=True):
            F = structure.guess.copy()
            F[i, j] *= f
            out.append((f"{label} x {f:g}", F))
    return out[: int(n_starts)]


def best_of_starts(run: Callable[[np.ndarray], Estimate],
                   guesses: Sequence[tuple[str, np.ndarray]]) -> Estimate:
    """Run the method from each guess of ``F``; the estimate of the lowest cost ``J/N``.

    A converged estimate is preferred to one that is not, any to a diverged
    one. Its warnings gain one line with every start's cost and status, and
    one more where the first start (the guess given) ended at a higher cost
    than the one returned: a local minimum. ``options["noise_starts"]``
    holds the same per start.
    """
    results = [(name, run(F)) for name, F in guesses]

    def rank(item: tuple[str, Estimate]) -> tuple[int, float]:
        est = item[1]
        cost = est.cost if np.isfinite(est.cost) else np.inf
        return (0 if est.converged else 1 if est.status != Status.DIVERGED else 2, cost)

    k_best = min(range(len(results)), key=lambda k: rank(results[k]))
    best = results[k_best][1]
    listed = "; ".join(f"{name}: J/N {est.cost:.6g} ({est.status})"
                       for name, est in results)
    notes = [f"the filter error method from {len(results)} guesses of F ({listed}); "
             f"returned: {results[k_best][0]}."]
    first = results[0][1]
    if k_best != 0 and (not first.converged or first.cost > best.cost + SAME_COST):
        notes.append(f"the guess of F given led to a local minimum of the likelihood or "
                     f"did not converge (J/N {first.cost:.6g}, {first.status}); the start "
                     f"{results[k_best][0]} reached J/N {best.cost:.6g}. Its estimate is "
                     "returned.")
    starts = [{"start": name, "cost": float(est.cost), "status": str(est.status),
               "process_noise": dict(est.process_noise)} for name, est in results]
    return replace(best, warnings=[*best.warnings, *notes],
                   options={**best.options, "noise_starts": starts})
