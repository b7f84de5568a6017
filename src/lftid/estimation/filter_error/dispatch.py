""":func:`lftid.estimate` with ``noise="process"``: its options checked and mapped here."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ...models.base import Model
from ...record import Record
from ..procedures import get_procedure
from ..result import Estimate
from .estimator import ParamsLike, estimate_filter_error

__all__ = ["NOISE_MODELS", "check_noise", "estimate_from_options"]


#: The values of ``estimate(noise=...)``.
NOISE_MODELS = ("measurement", "process")


def check_noise(noise: object, process_noise: object) -> bool:
    """Whether ``estimate(noise=..., process_noise=...)`` asks for the filter error method.

    Raises
    ------
    ValueError
        ``noise`` is not one of :data:`NOISE_MODELS`, or ``process_noise``
        is given with ``noise="measurement"``.
    """
    if noise not in NOISE_MODELS:
        raise ValueError(f"`noise` must be one of {list(NOISE_MODELS)}, got {noise!r}.")
    if noise == "measurement" and process_noise is not None:
        raise ValueError("`process_noise` is given but `noise` is 'measurement'; pass "
                         "noise='process' for the filter error method.")
    return noise == "process"


def estimate_from_options(model: Model, records: Record | Sequence[Record], guess: ParamsLike,
                          *, process_noise: object, free: Sequence[str] | None, x0: object,
                          estimate_x0: object, method: object, weights: object, refine: int,
                          tol: float, max_steps: int, callback: Callable | None,
                          gain: str = "steady", noise_starts: int = 1) -> Estimate:
    """:func:`lftid.estimate` with ``noise="process"``: its options mapped onto this method.

    ``weights`` must be None or ``"ml"`` (``R`` is estimated, diagonal);
    ``max_steps`` bounds the linear solves as it does for output error.
    """
    if weights is not None and not (isinstance(weights, str) and weights == "ml"):
        raise ValueError("with noise='process' the innovation covariance R is estimated: "
                         "`weights` must be None or 'ml' (give a fixed R as "
                         "`noise_covariance` to lftid.estimate_filter_error).")
    steps = 1 if get_procedure(method).name == "ql2" else 2
    return estimate_filter_error(model, records, guess, process_noise=process_noise,
                                 free=free, x0=x0, estimate_x0=estimate_x0, method=method,
                                 refine=refine, tol=tol,
                                 max_iterations=max(1, int(max_steps) // steps),
                                 callback=callback, gain=gain, noise_starts=noise_starts)
