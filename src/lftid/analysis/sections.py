"""Analyses set up from a section of the configuration: their input errors and options.

``[identifiability]`` and ``[flutter]`` pass a table of ``options`` on to
a library function; a key it does not take is the user's mistake, named by
its key path, not a crash inside lftid.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from ..names import KeyedError

__all__ = ["SectionError", "check_call"]


class SectionError(KeyedError):
    """A section of the configuration that the analysis cannot use (bad input).

    Attributes
    ----------
    key : str
        The key path at fault, e.g. ``flutter.options.tol``.
    problem : str
        What is wrong, in words.
    """


def check_call(fn: Callable[..., Any], key: str, *args: Any, **kwargs: Any) -> None:
    """Check that ``fn(*args, **kwargs)`` fits the signature of ``fn``, before the call.

    Parameters
    ----------
    fn : callable
        A Python function of lftid (its signature can always be read; when it
        cannot, that is a bug and the ``ValueError`` or ``TypeError`` of
        :func:`inspect.signature` propagates).
    key : str
        The key path the keyword arguments come from, for the message.

    Raises
    ------
    SectionError
        Naming an unknown keyword (``key.name``) or a missing argument.
    """
    sig = inspect.signature(fn)
    params = sig.parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    known = sorted(n for n, p in params.items()
                   if p.kind in (inspect.Parameter.KEYWORD_ONLY,
                                 inspect.Parameter.POSITIONAL_OR_KEYWORD))
    for name in kwargs:
        if not takes_any and name not in params:
            raise SectionError(f"{key}.{name}", f"not an option of {fn.__module__}."
                                                f"{fn.__qualname__} (its options are {known}).")
    try:
        sig.bind(*args, **kwargs)
    except TypeError as exc:
        raise SectionError(key, f"{exc} ({fn.__qualname__} takes {known}).") from None

