"""One BLAS thread for lftid's work: its products are small and many.

An estimation multiplies matrices of a few tens of rows thousands of times
(the RK4 chain of the propagation, the linearisation). A multithreaded BLAS
(OpenBLAS 0.3.31 threads such products) then spends more time waking its
threads than multiplying: on the generic UAV one plain Kogan estimation took
0.35 s with the default threads and 0.14 s with one, on 2 cores. Parallel
work in lftid is across estimations (the sweeps' Dask workers), never
inside one. :func:`one_blas_thread` limits BLAS to one thread for the
duration of a call, through threadpoolctl, and restores the user's setting
after.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from threadpoolctl import ThreadpoolController

__all__ = ["one_blas_thread"]

_CONTROLLER: ThreadpoolController | None = None


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the body with one BLAS thread; the thread counts before are restored after."""
    global _CONTROLLER
    if _CONTROLLER is None:  # inspecting the loaded libraries costs milliseconds: once
        _CONTROLLER = ThreadpoolController()
    with _CONTROLLER.limit(limits=1, user_api="blas"):
        yield
