"""Per-step time and peak memory: before (the original code) and after, in one run.

Cases: the generic UAV (38 states; the synthetic
38-state LFT of ``_cases.py`` where it does not exist) on the paper's 101
samples with its three parameters free, and the same model on a long record
of 20 000 samples (10 s, into the limit cycle) with 10 free components (the
3 parameters and 7 initial states).
For each it times

* the nonlinear fixed-grid simulation (the initial trajectory and the final
  re-simulation of every estimation), and
* one quasi-linearization step: linearise, propagate the particular
  solution and the free columns, form the output sensitivities and solve
  the least-squares problem,

with three implementations: the original code (``_reference.py``: dense
(E, n, n) Jacobians, per-step Python loops), the package's numpy loops and
the package's compiled loops (numba). Peak memory is what tracemalloc sees
during the call (numpy's arrays included). Ratios are against the original
code measured in the same run. Usage: ``python benchmarks/bench_step.py
[--quick]``.
"""

from __future__ import annotations

import os

# Multi-threaded OpenBLAS is 10-20x slower than one thread for the mid-size
# products of a step on the 2-core machines this project runs on; set the
# variable yourself to measure another setting.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import gc
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _reference as ref
import numpy as np
from _cases import Case, best_time, machine_note, peak_memory, say, table, uav_case

from lftid import estimate
from lftid.estimation.linearize import Trajectory
from lftid.estimation.lstsq import SingularInformationError, solve_step
from lftid.estimation.procedures import QL2
from lftid.estimation.sensitivity import step_sensitivity
from lftid.grid import Grid, compiled_available, use_compiled
from lftid.simulate import integrate_fixed


def _paths() -> list[tuple[str, object]]:
    out = [("original", None), ("numpy", False)]
    if compiled_available():
        out.append(("numba", True))
    return out


class StepBench:
    """One case set up on the estimator's grid at the initial guesses."""

    def __init__(self, case: Case, refine: int = 4):
        self.case = case
        m = case.model
        self.grid = Grid.from_samples(case.record.t, refine=refine)
        self.ev = self.grid.evaluation_points(case.record)
        self.w = m.parameter_vector(case.guess)
        self.x0 = np.asarray(case.x0, dtype=float)
        self.w_free = np.arange(m.n_parameters)
        names = [] if case.estimate_x0 == "none" else case.estimate_x0
        self.x_free = np.array(sorted(m.state_names.index(s) for s in names), dtype=int)
        xn, xm, ok, msg = integrate_fixed(m, self.w, self.x0, self.grid, self.ev)
        if not ok:
            raise RuntimeError(msg)
        self.ref = Trajectory(self.ev.states(xn, xm), self.w)
        self.y = case.record.y
        self.labels = [f"c{i}" for i in range(self.w_free.size + self.x_free.size)]

    def simulate(self, path: object) -> None:
        fn = ref.integrate_fixed if path is None else integrate_fixed
        fn(self.case.model, self.w, self.x0, self.grid, self.ev)

    def step(self, path: object) -> None:
        # step_sensitivity looks its helpers up at call time: the original
        # code runs through the same function when patched in.
        if path is None:
            with ref.patched():
                s = step_sensitivity(self.case.model, QL2, self.grid, self.ev, self.ref,
                                     self.x0, self.w_free, self.x_free)
        else:
            s = step_sensitivity(self.case.model, QL2, self.grid, self.ev, self.ref, self.x0,
                                 self.w_free, self.x_free)
        A = s.Yz.reshape(-1, s.Yz.shape[2])
        b = (self.y - s.y_part).reshape(-1)
        try:
            solve_step(A, b, self.labels)
        except SingularInformationError:
            pass  # the scaling benchmark frees unidentifiable states; the solve was timed

    def run(self, path: object, what: str, repeat: int) -> tuple[float, float]:
        fn = self.simulate if what == "simulation" else self.step
        ctx = use_compiled(bool(path)) if path is not None else _nullcontext()
        with ctx:
            if path is not None:
                fn(path)  # warm: compilation (the original code has nothing to warm)
            gc.collect()
            t = best_time(lambda: fn(path), repeat=repeat)
            gc.collect()
            mem = peak_memory(lambda: fn(path))
        return t, mem


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def bench_case(case: Case, repeat: int) -> list[list[object]]:
    b = StepBench(case)
    rows = []
    say(f"\n{case.name}: n = {case.model.n_states}, {case.record.n_samples} samples, "
        f"{b.grid.n_steps} RK4 steps, {b.w_free.size + b.x_free.size} free components")
    for what in ("simulation", "step"):
        base_t = base_m = None
        for label, path in _paths():
            t, mem = b.run(path, what, repeat if path is not None else 1)
            if path is None:
                base_t, base_m = t, mem
            rows.append([case.name.split(",")[0] + f" N={case.record.n_samples}", what, label,
                         t * 1e3, base_t / t, mem, base_m / mem])
            say(f"  {what:10s} {label:8s} {t * 1e3:10.2f} ms  {mem:9.1f} MiB")
    return rows


def bench_estimation(case: Case) -> list[list[object]]:
    """Guess to convergence, ql2 and kogan, original code vs the package's fastest path."""
    rows = []
    kw = dict(x0=case.x0, estimate_x0=case.estimate_x0, tol=1e-6)
    for method in ("ql2", "kogan"):
        times = {}
        for label, path in _paths():
            if path is False:
                continue
            def run(path=path, method=method):
                if path is None:
                    with ref.patched():
                        return estimate(case.model, case.record, case.guess, method=method,
                                        **kw)
                with use_compiled(path):
                    return estimate(case.model, case.record, case.guess, method=method, **kw)
            res = run()
            times[label] = best_time(run, repeat=1 if path is None else 3)
            rows.append([method, label, res.n_steps, res.status, times[label],
                         times["original"] / times[label]])
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 000 samples for the long record")
    args = ap.parse_args(argv)
    say(f"bench_step: numba {'on' if compiled_available() else 'not installed'}; "
        f"{machine_note()}")
    short = uav_case(101)
    long_n = 2000 if args.quick else 20000
    t0 = time.perf_counter()
    long = uav_case(long_n, n_free_x0=7)
    say(f"(long record made in {time.perf_counter() - t0:.1f} s)")
    rows = bench_case(short, repeat=5) + bench_case(long, repeat=2)
    say("\nPer call: time and peak memory, ratios = original / this path (higher is better)\n")
    say(table(rows, ["case", "what", "path", "time [ms]", "speed-up", "peak [MiB]",
                     "memory ratio"]))
    say(f"\nWhole estimation on {short.name}, from the guesses {short.guess}:\n")
    say(table(bench_estimation(short), ["method", "path", "steps", "status", "time [s]",
                                        "speed-up"]))


if __name__ == "__main__":
    main()
