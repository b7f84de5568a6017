"""Step time against samples, states and free components, with log-log exponents.

One quasi-linearization step (linearise, propagate,
sensitivities, least squares) of the synthetic aeroservoelastic LFT, timed
with the package's fastest path (numba when installed, else the numpy
loops) and, where it finishes in seconds, the original code
(``_reference.py``), varying one size at a time:

* samples N (38 states, 10 free components),
* states n (9 to 40 structural modes, n = 28 to 90; 401 samples, the 3
  parameters free),
* free components c (38 states, 2 001 samples; parameters, then initial states).

It prints a table, the exponent ``a`` of a least-squares fit
``time ~ size^a`` per series, and saves ``benchmarks/out/scaling.png``.
Usage: ``python benchmarks/bench_scaling.py [--quick]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see bench_step.py

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _cases import ase_case, best_time, machine_note, out_dir, say, table
from bench_step import StepBench

from lftid.grid import compiled_available


def _time(case, path, repeat=3) -> float:
    b = StepBench(case)
    b.run(path, "step", 1)  # warm
    return best_time(lambda: b.step(path), repeat=repeat)


def _with_free(case, c: int):
    """Free the 3 parameters and then ``c - 3`` initial states (or fewer parameters)."""
    m = case.model
    case.free = list(m.parameter_names[:min(c, 3)])
    order = np.argsort(-np.abs(case.x0) - 1e-9 * np.arange(case.x0.size))
    case.estimate_x0 = [m.state_names[i] for i in order[:max(c - 3, 0)]] or "none"
    return case


class _FreeBench(StepBench):
    def __init__(self, case):
        super().__init__(case)
        self.w_free = np.arange(len(case.free))
        self.labels = [f"c{i}" for i in range(self.w_free.size + self.x_free.size)]


def series(quick: bool) -> dict[str, list[tuple[int, float, float]]]:
    fast = True if compiled_available() else False
    out: dict[str, list[tuple[int, float, float]]] = {"samples": [], "states": [], "free": []}
    Ns = (101, 401, 1601, 6401) if quick else (101, 401, 1601, 6401, 20001)
    for N in Ns:
        case = ase_case(N, n_free_x0=7)
        t_fast = _time(case, fast)
        t_ref = _time(case, None, 1) if N <= 6401 else np.nan
        out["samples"].append((N, t_fast, t_ref))
        say(f"  N = {N:6d}: {t_fast * 1e3:9.2f} ms (original {t_ref * 1e3:9.2f} ms)")
    modes = (9, 14, 20, 30) if quick else (9, 14, 20, 30, 40)
    for nm in modes:
        case = ase_case(401, n_modes=nm)
        t_fast = _time(case, fast)
        t_ref = _time(case, None, 1)
        out["states"].append((case.model.n_states, t_fast, t_ref))
        say(f"  n = {case.model.n_states:6d}: {t_fast * 1e3:9.2f} ms (original "
            f"{t_ref * 1e3:9.2f} ms)")
    cs = (1, 3, 6, 11, 21) if quick else (1, 3, 6, 11, 21, 41)
    base = ase_case(2001)
    for c in cs:
        case = _with_free(base, c)
        b = _FreeBench(case)
        b.run(fast, "step", 1)
        t_fast = best_time(lambda b=b: b.step(fast), repeat=3)
        t_ref = best_time(lambda b=b: b.step(None), repeat=1)
        out["free"].append((c, t_fast, t_ref))
        say(f"  c = {c:6d}: {t_fast * 1e3:9.2f} ms (original {t_ref * 1e3:9.2f} ms)")
    return out


def exponent(sizes, times) -> float:
    ok = np.isfinite(times)
    return float(np.polyfit(np.log(np.asarray(sizes)[ok]), np.log(np.asarray(times)[ok]), 1)[0])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer and smaller sizes")
    args = ap.parse_args(argv)
    fast_name = "numba" if compiled_available() else "numpy"
    say(f"bench_scaling: fast path = {fast_name}; {machine_note()}")
    data = series(args.quick)
    rows, fits = [], []
    labels = {"samples": "samples N", "states": "states n", "free": "free components c"}
    for key, pts in data.items():
        sizes = [p[0] for p in pts]
        tf = np.array([p[1] for p in pts])
        tr = np.array([p[2] for p in pts])
        for s, a, b in pts:
            rows.append([labels[key], s, a * 1e3, b * 1e3, b / a])
        # Exponents over the larger half too: fixed costs flatten the small end.
        half = slice(len(sizes) // 2, None)
        fits.append([labels[key], exponent(sizes, tf), exponent(sizes[half], tf[half]),
                     exponent(sizes, tr)])
    say(f"\nStep time ({fast_name} path vs the original code)\n")
    say(table(rows, ["series", "size", f"{fast_name} [ms]", "original [ms]", "speed-up"]))
    say("\nFitted exponents a in time ~ size^a\n")
    say(table(fits, ["series", f"{fast_name}, all", f"{fast_name}, larger half",
                     "original, all"]))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        say("(matplotlib missing: no plot)")
        return
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (key, pts) in zip(axes, data.items(), strict=True):
        s = [p[0] for p in pts]
        ax.loglog(s, [p[1] * 1e3 for p in pts], "o-", label=f"lftid ({fast_name})")
        ax.loglog(s, [p[2] * 1e3 for p in pts], "s--", label="original code")
        ax.set_xlabel(labels[key])
        ax.set_ylabel("step time [ms]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("One quasi-linearization step, synthetic 38-state ASE LFT")
    fig.tight_layout()
    path = out_dir() / "scaling.png"
    fig.savefig(path, dpi=110)
    say(f"\nsaved {path}")


if __name__ == "__main__":
    main()
