"""The switch between the compiled (numba) and the numpy integration loops.

The fixed-grid loops of :mod:`lftid.numerics.rk4` run compiled by numba when
it is installed (the optional ``fast`` extra) and as numpy loops otherwise;
:func:`use_compiled` switches between the two (the environment variable
``LFTID_NO_NUMBA=1`` starts with the numpy loops). The two give the same
numbers to round-off.
"""

from __future__ import annotations

import importlib.util
import os
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["compile_kernels", "compiled_available", "compiled_enabled", "use_compiled"]


def _numba_found() -> bool:
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # a broken install, or an import blocked on purpose
        return False


_NUMBA_FOUND = _numba_found()
# A mutable cell, so that use_compiled changes it for every module that asks.
_compiled = {"on": _NUMBA_FOUND and os.environ.get("LFTID_NO_NUMBA", "").strip()
             in ("", "0")}


def compiled_available() -> bool:
    """Whether numba is installed, so that the integration loops can be compiled."""
    return _NUMBA_FOUND


def compiled_enabled() -> bool:
    """Whether the integration loops currently run compiled (see :func:`use_compiled`)."""
    return _compiled["on"]


@contextmanager
def use_compiled(enabled: bool) -> Iterator[None]:
    """Run the integration loops compiled (numba) or as numpy loops inside a ``with`` block.

    Parameters
    ----------
    enabled : bool
        ``True`` needs numba installed.

    Raises
    ------
    ImportError
        ``enabled=True`` without numba.
    """
    if enabled and not _NUMBA_FOUND:
        raise ImportError("the compiled loops need numba: pip install 'lftid[fast]'.")
    before = _compiled["on"]
    _compiled["on"] = bool(enabled)
    try:
        yield
    finally:
        _compiled["on"] = before


def compile_kernels(namespace: dict, helpers: tuple[str, ...], kernels: tuple[str, ...],
                    fastmath: dict[str, set[str]] | None = None
                    ) -> dict[str, Callable] | None:
    """njit-compile functions of a module on first use; None where numba cannot load.

    The ``helpers`` are compiled first and rebound in ``namespace`` (the
    module's globals), because a compiled kernel can only call compiled
    functions; they stay callable from Python (the plain function is their
    ``py_func``). Returns the compiled kernels by name. numba's on-disk
    cache keeps the compilation across processes. A numba that is installed
    but does not import (say, too old for this numpy) turns the compiled
    loops off with a warning. ``fastmath`` gives numba's fastmath flags of
    the helpers that may reassociate (by name; none otherwise).
    """
    global _NUMBA_FOUND
    try:
        import numba  # here, not at the top: optional, and slow to import
    except ImportError as exc:
        _NUMBA_FOUND = False
        _compiled["on"] = False
        warnings.warn(f"numba is installed but does not load ({exc}); lftid runs its numpy "
                      "loops instead.", stacklevel=3)
        return None
    flags = fastmath or {}
    for name in helpers:
        fn = namespace[name]
        if not isinstance(fn, numba.core.registry.CPUDispatcher):
            namespace[name] = numba.njit(cache=True, nogil=True,
                                         fastmath=flags.get(name, False))(fn)
    return {name: numba.njit(cache=True, nogil=True)(namespace[name]) for name in kernels}
