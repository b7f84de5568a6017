"""Plain JSON data from the package's objects: the one converter every writer uses."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["to_jsonable"]


def to_jsonable(obj: Any, *, strict: bool = False) -> Any:
    """Nested mappings, sequences, numpy arrays and scalars as plain JSON types.

    Parameters
    ----------
    obj : any
        Mappings (keys become strings), lists and tuples (become lists),
        numpy arrays and scalars, complex numbers (``{"real", "imag"}``),
        paths (strings), objects with ``to_dict()`` (converted by it);
        anything else becomes its ``repr``.
    strict : bool
        Non-finite floats become None, so that ``json.dumps(...,
        allow_nan=False)`` accepts the result (files other tools read);
        otherwise they are kept (Python's JSON writes ``NaN``).

    Returns
    -------
    dict, list, str, int, float, bool or None
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v, strict=strict) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v, strict=strict) for v in obj]
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            return {"real": to_jsonable(obj.real.tolist(), strict=strict),
                    "imag": to_jsonable(obj.imag.tolist(), strict=strict)}
        return to_jsonable(obj.tolist(), strict=strict)
    if isinstance(obj, (complex, np.complexfloating)):
        return {"real": to_jsonable(float(obj.real), strict=strict),
                "imag": to_jsonable(float(obj.imag), strict=strict)}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return None if strict and not math.isfinite(v) else v
    if isinstance(obj, str) or obj is None:
        return obj
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict(), strict=strict)
    return repr(obj)
