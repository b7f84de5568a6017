"""Freed memory kept between the steps of an estimation (:mod:`lftid.numerics.heap`)."""

from __future__ import annotations

import resource
import threading

import numpy as np
import pytest

from lftid.numerics import heap

GLIBC = heap._LIBC is not None
SIZE = 8 * 1024 * 1024  # bytes: over glibc's default mmap threshold, under ours


def _faults_of_a_second_allocation() -> int:
    """Minor page faults of touching an 8 MiB array allocated after one just freed.

    Two are allocated and freed first: the first free after a retained heap
    hands its excess back to the system (glibc's trim), the second settles."""
    for _ in range(2):
        a = np.ones(SIZE // 8)
        del a
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    b = np.ones(SIZE // 8)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    del b
    return after - before


def _faults_of_freeing_a_step(size: int) -> int:
    """Page faults of the second of two 'steps' that each allocate 24 arrays of ``size``
    bytes (a step's temporaries), touch them and free them."""
    counts = []
    for _ in range(2):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        arrays = [np.ones(size // 8) for _ in range(24)]
        counts.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
        del arrays
    return counts[1]


@pytest.mark.skipif(not GLIBC, reason="glibc's malloc is not this process's")
def test_a_steps_freed_arrays_are_reused_without_page_faults_inside():
    """192 MiB of 8 MiB arrays freed at once: glibc hands it back to the system (over its
    trim threshold) and faults it in again; inside, the next step reuses it."""
    pages = 24 * SIZE // resource.getpagesize()
    with heap.retained_heap():
        inside = _faults_of_freeing_a_step(SIZE)
    assert inside < pages // 20, (inside, pages)


@pytest.mark.skipif(not GLIBC, reason="glibc's malloc is not this process's")
def test_after_the_call_a_large_freed_block_is_still_reused():
    """The thresholds are left at glibc's dynamic ceiling, not at its start values
    (which would map and fault every 8 MiB block afresh)."""
    pages = SIZE // resource.getpagesize()
    with heap.retained_heap():
        pass
    assert _faults_of_a_second_allocation() < pages // 20


def test_nested_and_concurrent_calls_restore_only_when_the_last_ends():
    assert not heap.retaining()
    with heap.retained_heap():
        with heap.retained_heap():
            assert heap.retaining() == GLIBC
        assert heap.retaining() == GLIBC
        inside: list[bool] = []
        t = threading.Thread(target=lambda: inside.append(_enter_and_report()))
        t.start()
        t.join()
        assert inside == [GLIBC] and heap.retaining() == GLIBC
    assert not heap.retaining()


def _enter_and_report() -> bool:
    with heap.retained_heap():
        return heap.retaining()


def test_the_environment_variable_turns_it_off(monkeypatch):
    """Read when the module loads (``heap._libc``): with ``LFTID_RETAIN_HEAP=0`` there is
    no libc to set, and the context then does nothing."""
    monkeypatch.setenv("LFTID_RETAIN_HEAP", "0")
    assert heap._libc() is None
    monkeypatch.setattr(heap, "_LIBC", heap._libc())
    with heap.retained_heap():
        assert not heap.retaining()
    monkeypatch.setenv("LFTID_RETAIN_HEAP", "1")
    assert (heap._libc() is not None) == GLIBC


def test_an_exception_inside_still_restores():
    with pytest.raises(RuntimeError, match="boom"), heap.retained_heap():
        raise RuntimeError("boom")
    assert not heap.retaining()
