"""Checks of the arguments that build models and elements, with messages that name them.

The names, orders, positive numbers and arrays an element is built or
evaluated with; and the physical bounds that a model or an element declares
on its parameters: a half-gap is not negative, a damper does not feed energy
in. Such knowledge is part of the model, declared where the parameter is
(``Cubic("be", bounds=(0, inf))``, ``LFTModel(..., bounds=...)``) and read by
:attr:`lftid.models.base.Model.parameter_bounds`; the automatic strategy of
:func:`lftid.estimate` keeps its aided steps within them.
"""

from __future__ import annotations

import keyword
import math
import numbers
from collections.abc import Sequence

import numpy as np

from ..names import shown

__all__ = ["check_bounds"]


def _check_order(order: object) -> int:
    if isinstance(order, bool) or order not in (0, 1, 2):
        raise ValueError(f"`order` must be 0, 1 or 2, got {order!r}.")
    return int(order)  # type: ignore[call-overload]


def _check_name(value: object, what: str) -> str:
    if not isinstance(value, str):
        raise TypeError(f"`{what}` must be a string, got {type(value).__name__} {value!r}.")
    if not value.isidentifier() or keyword.iskeyword(value):
        raise ValueError(f"`{what}` must be a valid identifier, got {value!r}.")
    return value


def _check_names(values: object, what: str, count: int | None = None) -> tuple[str, ...]:
    """A tuple of distinct identifier names; a single string is one name."""
    if isinstance(values, str):
        values = (values,)
    if not isinstance(values, Sequence):
        raise TypeError(f"`{what}` must be a sequence of strings, got "
                        f"{type(values).__name__} {values!r}.")
    names = tuple(_check_name(v, what) for v in values)
    if count is not None and len(names) != count:
        raise ValueError(f"`{what}` must have {count} names, got {len(names)}: {list(names)}.")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"`{what}` repeats the names {dup}: {list(names)}.")
    return names


def _check_positive(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{what}` must be a real number, got {type(value).__name__} "
                        f"{value!r}.")
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"`{what}` must be finite and > 0, got {shown(value)}.")
    return v


def _check_array(value: object, shape: tuple[int | None, ...], what: str) -> np.ndarray:
    """A float array of the given shape (``None`` matches any length)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != len(shape) or any(s is not None and s != a
                                     for s, a in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + \
            ("," if len(shape) == 1 else "") + ")"
        raise ValueError(f"`{what}` must have shape {want}, got {arr.shape}.")
    return arr


def check_bounds(bounds: object, names: Sequence[str], what: str = "bounds"
                 ) -> tuple[tuple[str, float, float], ...]:
    """Declared bounds as ``((name, low, high), ...)``, checked against ``names``.

    Parameters
    ----------
    bounds : None, (low, high), or mapping of name to (low, high)
        A single pair is allowed where there is one parameter. ``low`` may be
        ``-inf`` and ``high`` ``inf``.
    names : sequence of str
        The parameters the bounds may name.

    Raises
    ------
    ValueError, TypeError
        Naming the parameter and the bad pair.
    """
    if bounds is None:
        return ()
    if isinstance(bounds, tuple) and all(isinstance(b, tuple) and len(b) == 3
                                         for b in bounds):
        bounds = {b[0]: (b[1], b[2]) for b in bounds}  # already in the checked form
    if not hasattr(bounds, "items"):
        if len(names) != 1:
            raise TypeError(f"`{what}` must map parameter names {list(names)} to "
                            f"(low, high) pairs, got {shown(bounds)}.")
        bounds = {names[0]: bounds}
    out = []
    for name, pair in bounds.items():
        if name not in names:
            raise ValueError(f"`{what}` names {name!r}, which is not one of the parameters "
                             f"{list(names)}.")
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ValueError(f"`{what}[{name!r}]` must be a pair (low, high), got "
                             f"{shown(pair)}.") from None
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise ValueError(f"`{what}[{name!r}]` = {shown(pair)}: low must be below high.")
        out.append((str(name), lo, hi))
    return tuple(out)
