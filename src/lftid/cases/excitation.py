"""Excitation signals of the simulated cases."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["schroeder_multisine"]


def schroeder_multisine(t: np.ndarray, harmonics: Sequence[int], period: float,
                        amplitude: float) -> np.ndarray:
    """A multisine with Schroeder phases (a low crest factor), of the given RMS.

    ``u(t) = amplitude sqrt(2/K) sum_i cos(2 pi k_i t / period - pi i (i + 1) / K)``
    over the ``K`` harmonics ``k_i`` of the base frequency ``1 / period``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times [s].
    harmonics : sequence of int
        The harmonics ``k_i`` excited.
    period : float
        Period of the signal [s].
    amplitude : float
        RMS of the signal, in the input's unit.

    Returns
    -------
    ndarray, shape (N,)
    """
    t = np.asarray(t, dtype=float)
    K = len(harmonics)
    out = np.zeros_like(t)
    for i, k in enumerate(harmonics):
        out += np.cos(2.0 * math.pi * k / period * t - math.pi * i * (i + 1) / K)
    return amplitude * math.sqrt(2.0 / K) * out
