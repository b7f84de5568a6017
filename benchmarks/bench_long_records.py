"""Long records: time and peak memory of an estimation against the record's length.

The cubic damper (:mod:`lftid.cases.cubic_damper`, ``F = 2 sin(1.3 t)``,
20 samples per second, the default ``refine = 4``) from the README's
guesses, with the default aids. Each length is run four times in the
same process, so that the ratios are of the same machine and load: as the
package runs it (the linear model of a step formed a chunk of
:data:`~lftid.estimation.sensitivity.CHUNK_STEPS` steps at a time, the
propagation of this 2-state model by loops,
:data:`~lftid.estimation.propagate.SMALL_LOOPS`, compiled for its sizes
from :data:`~lftid.estimation.sensitivity.SIZED_FROM` steps on); with the
loops that read the sizes from the arrays (the kernel before the sized
one); with the propagation's products as BLAS calls (the kernel before
the loops); and with the whole
record as one chunk (the behaviour before chunks: every evaluation point's
coefficients held at once). All must reach the same estimates.

Also timed: generating the built-in record itself with the adaptive
reference integrator (DOP853, rtol 1e-10, restarted at every sample of the
sampled input), which is linear in the number of samples.

Memory is the :mod:`tracemalloc` peak of the estimation (Python's
allocations, numpy arrays included; the interpreter, numpy and numba
themselves are not counted) and the process's maximum resident set.

Usage: ``python benchmarks/bench_long_records.py [--quick] [--samples N ...]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see bench_step.py

import argparse
import resource
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _cases import machine_note, say, table

from lftid import Record, estimate, simulate
from lftid.cases.cubic_damper import (
    CUBIC_DAMPER_GUESS,
    CUBIC_DAMPER_TRUE,
    CUBIC_DAMPER_X0,
    cubic_damper,
    cubic_damper_record,
)
from lftid.estimation import propagate, sensitivity


def _record(n: int) -> Record:
    """Noise-free outputs of the fixed-grid simulation (the estimator's own grid: the
    truth is then the exact minimum), for lengths the adaptive generator takes long on."""
    t = np.arange(n) * 0.05
    rec = Record(t, 2.0 * np.sin(1.3 * t), inputs=["F"])
    return simulate(cubic_damper(), CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec,
                    integrator="RK4").to_record()


def _run(rec: Record, chunk: int | None, loops: bool = True, sized_from: int | None = None
         ) -> tuple[float, float, dict]:
    saved, saved_sized = sensitivity.CHUNK_STEPS, sensitivity.SIZED_FROM
    if chunk is not None:
        sensitivity.CHUNK_STEPS = chunk
    if sized_from is not None:
        sensitivity.SIZED_FROM = sized_from
    propagate.SMALL_LOOPS = loops
    tracemalloc.start()
    try:
        t0 = time.process_time()
        est = estimate(cubic_damper(), rec, CUBIC_DAMPER_GUESS)
        elapsed = time.process_time() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        sensitivity.CHUNK_STEPS, sensitivity.SIZED_FROM = saved, saved_sized
        propagate.SMALL_LOOPS = True
    if not est.converged:
        raise SystemExit(f"{rec.n_samples} samples: {est.status}: {est.message}")
    return elapsed, peak, est.params


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 000 samples only")
    ap.add_argument("--samples", type=int, nargs="*", help="record lengths")
    args = ap.parse_args()
    lengths = args.samples or ([20_000] if args.quick else [20_000, 200_000])
    say(machine_note())
    _run(_record(2_000), None)  # compile and warm the caches
    _run(_record(2_000), None, loops=False)
    t0 = time.process_time()
    _run(_record(2_000), None, sized_from=0)  # the loops compiled for the sizes
    say(f"the propagation compiled for this model's sizes: {time.process_time() - t0:.1f} s "
        f"of CPU (a 2 000-sample estimation included; from numba's disk cache after the "
        f"first run); used from {sensitivity.SIZED_FROM:,} integration steps")
    rows = []
    for n in lengths:
        rec = _record(n)
        t_c, m_c, p_c = _run(rec, None)
        t_g, _m_g, p_g = _run(rec, None, sized_from=10**15)
        t_b, _m_b, p_b = _run(rec, None, loops=False)
        t_w, m_w, p_w = _run(rec, 10**12)
        for what, p in (("generic-loops", p_g), ("BLAS-kernel", p_b), ("whole", p_w)):
            same = max(abs(p_c[k] / p[k] - 1.0) for k in p_c)
            if same > 1e-10:
                raise SystemExit(f"{n} samples: chunked and {what} estimates differ by "
                                 f"{same:.1e}")
        rows.append([f"{n:,}", f"{t_c:.2f}", f"{t_g:.2f}", f"{t_g / t_c:.2f}", f"{t_b:.2f}",
                     f"{t_b / t_c:.2f}", f"{t_w:.2f}",
                     f"{t_w / t_c:.2f}", f"{m_c / 2**20:.0f}", f"{m_w / 2**20:.0f}",
                     f"{m_w / m_c:.2f}"])
    say(table(rows, ["samples", "time [s]", "generic loops [s]", "ratio", "BLAS kernel [s]",
                     "ratio", "one chunk [s]",
                     "ratio", "peak [MiB]", "one chunk [MiB]", "ratio"]))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    say(f"max resident set of the process: {rss:.0f} MiB")
    n_gen = 2_000 if args.quick else 20_000
    t0 = time.process_time()
    cubic_damper_record(n_samples=n_gen, duration=n_gen / 20)
    gen = time.process_time() - t0
    say(f"built-in record, {n_gen:,} samples by the adaptive reference integrator: "
        f"{gen:.1f} s ({1e3 * gen / n_gen:.2f} ms per sample)")


if __name__ == "__main__":
    main()
