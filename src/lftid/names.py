"""Names of signals, parameters and keys: defaults, validation, "did you mean".

The lowest layer of the package: records, models, configuration and the
command line all name things, and all check and suggest names the same way,
and show the values they name the same way in messages (:func:`shown`).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["KeyedError", "check_names", "default_names", "shown", "suggest"]


def default_names(prefix: str, count: int) -> tuple[str, ...]:
    """Names ``prefix1 .. prefixN`` used when the user gives none."""
    return tuple(f"{prefix}{i + 1}" for i in range(count))


def check_names(names: Sequence[str] | None, count: int, prefix: str,
                what: str) -> tuple[str, ...]:
    """Validate a list of signal names, or make default ones.

    Parameters
    ----------
    names : sequence of str or None
        The names given; None makes ``prefix1 .. prefixN``.
    count : int
        How many there must be.
    prefix : str
        Prefix of the default names.
    what : str
        What they name (``"states"``, ``"inputs"``...), for the error message.

    Raises
    ------
    ValueError
        Wrong count or repeated names.
    """
    if names is None:
        return default_names(prefix, count)
    if isinstance(names, str):
        names = [names]
    names = tuple(str(n) for n in names)
    if len(names) != count:
        raise ValueError(f"`{what}` has {len(names)} names; the model has {count} {what}.")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"`{what}` repeats the names {dup}.")
    return names


def suggest(name: object, known: Iterable[object]) -> str:
    """``" (did you mean 'x'?)"`` for the known name closest to `name`, or ``""``."""
    match = difflib.get_close_matches(str(name), [str(k) for k in known], n=1)
    return f" (did you mean {match[0]!r}?)" if match else ""


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, np.generic | np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return tuple(_plain(v) for v in value)
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def shown(value: Any) -> str:
    """``repr(value)`` as a message shows it: numbers plain (``4.9``, not ``np.float64(4.9)``).

    numpy 2 writes its scalars as ``np.float64(4.9)``; a message meant for the
    user says ``4.9``. Floats keep their shortest exact form (``repr``), so two
    close values stay apart.
    """
    return repr(_plain(value))


class KeyedError(ValueError):
    """Bad input at a key path of a configuration (``record[0].file: ...``).

    The base of the configuration's and the analyses' input errors, which
    the command line reports as one line with exit code 2.

    Attributes
    ----------
    key : str
        The key path at fault (empty for the input as a whole).
    problem : str
        What is wrong, in words.
    """

    def __init__(self, key: str, problem: str):
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}" if key else problem)
