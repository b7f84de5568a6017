"""Freed memory kept for the next step of an estimation (glibc's malloc thresholds).

Every quasi-linearization step allocates the same large arrays again: the
forcing and Jacobian factors at every evaluation point, the propagated
columns at every node. glibc's malloc maps a block over its mmap threshold
fresh from the kernel and hands freed memory at the top of the heap back
once it exceeds the trim threshold, so each step pays the page faults of
touching its arrays for the first time, again. On the generic UAV at 2 000
samples (8 000 RK4 steps, 11 columns) that was a quarter of a step: 109 ms
against 82 ms with the thresholds below (``benchmarks/bench_step.py``).

:func:`retained_heap` raises both thresholds for the duration of a call
(:data:`MMAP_THRESHOLD`, :data:`TRIM_THRESHOLD`). When the outermost such
call ends it leaves them where glibc's own dynamic adjustment ends up after
large blocks have been freed (:data:`AFTER`: the mmap threshold at its
ceiling, trimming at twice that). Setting a threshold turns that adjustment
off for the rest of the process, so it is set to its ceiling rather than
to the start values, which would map every block over 128 KiB afresh. Free
memory above 64 MiB at the top of the heap then goes back to the system at
the next ``free``, as glibc does; nothing forces it back at once
(``malloc_trim`` would, and the next estimation would fault it in again: a
map of 75 UAV estimations took 2.21 s with it and 1.88 s without).
Elsewhere than on glibc (macOS, Windows, musl) it does nothing;
``LFTID_RETAIN_HEAP=0`` turns it off.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import platform
import threading
from collections.abc import Iterator

__all__ = ["AFTER", "MMAP_THRESHOLD", "TRIM_THRESHOLD", "retained_heap", "retaining"]

#: Blocks up to this size come from the heap, whose pages stay mapped between
#: steps [bytes]; glibc's largest allowed value on 64-bit systems.
MMAP_THRESHOLD = 32 * 1024 * 1024
#: Freed memory at the top of the heap kept for reuse, up to this much [bytes].
TRIM_THRESHOLD = 256 * 1024 * 1024
#: ``(mmap, trim)`` thresholds after the outermost call: glibc's dynamic ones at
#: their ceiling [bytes].
AFTER = (MMAP_THRESHOLD, 2 * MMAP_THRESHOLD)
# mallopt's parameter numbers (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3

_lock = threading.Lock()
_depth = 0


def _libc() -> ctypes.CDLL | None:
    if os.environ.get("LFTID_RETAIN_HEAP", "").strip() == "0":
        return None
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
    except OSError:
        return None
    return libc if hasattr(libc, "mallopt") else None


_LIBC = _libc()


def retaining() -> bool:
    """Whether the thresholds are raised now (a :func:`retained_heap` call is running)."""
    return _LIBC is not None and _depth > 0


@contextlib.contextmanager
def retained_heap() -> Iterator[None]:
    """Run the body with freed memory kept for reuse; nested and concurrent calls share it."""
    global _depth
    if _LIBC is None:
        yield
        return
    with _lock:
        if _depth == 0:
            _LIBC.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)
            _LIBC.mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                _LIBC.mallopt(_M_MMAP_THRESHOLD, AFTER[0])
                _LIBC.mallopt(_M_TRIM_THRESHOLD, AFTER[1])
