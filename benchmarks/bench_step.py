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
code measured in the same run.

Then the step against its hardware floor (issue 17): the chain of the
(n, n) @ (n, c) products of the RK4 grid (four per step: k2, k3, k4 and
the derivative at the step's end, the next step's k1), run as a numba
loop of ``np.dot`` in the same process, timed alternately with the
compiled step, the minimum of each over the repeats; and against the
same chain by the kernel's own product (the register-blocked loop of
:func:`lftid.numerics.linear_rk4._rows_product`, which is faster than BLAS
at these sizes, so that the step is also measured against the best product
the package has). ``--before SRC``
times the same in a second process on the package at ``SRC`` (a checkout's
``src`` of the code before); without it the numbers the issue recorded
before the speed work are printed, marked as such.
``--products`` times the propagation's product alone against BLAS over
sizes (the numbers in :func:`lftid.numerics.linear_rk4._rows_product`).
Usage: ``python benchmarks/bench_step.py [--quick] [--before SRC] [--products]``.
"""

from __future__ import annotations

import os

# Multi-threaded OpenBLAS is 10-20x slower than one thread for the mid-size
# products of a step on the 2-core machines this project runs on; set the
# variable yourself to measure another setting.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import gc
import json
import subprocess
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
from lftid.numerics.heap import retained_heap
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


#: Issue 17's record of the step before its speed work (generic UAV, 101 samples,
#: another machine): step [ms], floor [ms].
ISSUE_BEFORE = {"samples": 101, "step": "4.3-4.6", "floor": 0.72, "ratio": 6.0}


def _floor_chain():
    """The floor's loop, compiled: ``reps`` products ``M @ Y``, each on the last's result."""
    import numba

    @numba.njit(cache=True, nogil=True)
    def chain(M: np.ndarray, Y: np.ndarray, reps: int) -> None:
        a, b = Y.copy(), np.empty_like(Y)
        for _ in range(reps // 2):
            np.dot(M, a, b)
            np.dot(M, b, a)

    return chain


def _kernel_product():
    """The propagation's compiled product, :func:`lftid.numerics.linear_rk4._rows_product`."""
    from lftid.numerics import linear_rk4
    from lftid.numerics.rk4 import kernels

    kernels()  # compiles the kernel's helpers, _rows_product among them
    return linear_rk4._rows_product


def _rows_chain():
    """The same chain with the kernel's own product (columns as rows, ``Y^T`` (c, n)):
    lftid's register-blocked loop, faster than BLAS at these sizes."""
    import numba

    product = _kernel_product()

    @numba.njit(nogil=True)
    def chain(M: np.ndarray, Yt: np.ndarray, reps: int) -> None:
        a, b = Yt.copy(), np.empty_like(Yt)
        for _ in range(reps // 2):
            product(M, a, b)
            product(M, b, a)

    return chain


def floor_and_step(b: StepBench, repeat: int) -> tuple[float, float, float]:
    """``(floor, rows floor, step)`` [s], the minimum of ``repeat`` alternate calls of each.

    The floor multiplies an orthogonal (n, n) matrix (the columns keep their
    scale: no overflow, no subnormals) into (n, c), 4 S times (S RK4 steps),
    by BLAS (``np.dot``); the rows floor does the same products with the
    kernel's own register-blocked loop.
    """
    n = b.case.model.n_states
    c = 1 + b.w_free.size + b.x_free.size
    M = np.linalg.qr(np.random.default_rng(0).standard_normal((n, n)))[0].copy()
    Y = np.random.default_rng(1).standard_normal((n, c))
    Yt = Y.T.copy()
    chain, rows, reps = _floor_chain(), _rows_chain(), 4 * b.grid.n_steps
    best_f = best_r = best_s = np.inf
    # the step as `estimate` runs it: with freed memory kept between steps
    with use_compiled(True), retained_heap():
        chain(M, Y, reps)
        rows(M, Yt, reps)
        b.step(True)
        for _ in range(repeat):
            best_f = min(best_f, best_time(lambda: chain(M, Y, reps), repeat=1))
            best_r = min(best_r, best_time(lambda: rows(M, Yt, reps), repeat=1))
            best_s = min(best_s, best_time(lambda: b.step(True), repeat=1))
    return best_f, best_r, best_s


def _floor_cases(quick: bool) -> list[tuple[Case, int]]:
    long_n = 2000 if quick else 20000
    return [(uav_case(101), 200), (uav_case(long_n, n_free_x0=7), 5)]


def floor_rows(quick: bool) -> list[dict[str, object]]:
    """Floor and step of the generic UAV at 101 and 20 000 samples (2 000 with ``quick``)."""
    rows = []
    for case, repeat in _floor_cases(quick):
        b = StepBench(case)
        f, r, t = floor_and_step(b, repeat)
        rows.append({"samples": case.record.n_samples, "n": case.model.n_states,
                     "c": 1 + b.w_free.size + b.x_free.size, "steps": b.grid.n_steps,
                     "floor": f, "rows_floor": r, "step": t, "repeat": repeat})
    return rows


def _before_rows(src: str, quick: bool) -> list[dict[str, object]]:
    """:func:`floor_rows` in a second process, on the package at ``src``."""
    env = {**os.environ, "PYTHONPATH": src}
    cmd = [sys.executable, __file__, "--floor-json", *(["--quick"] if quick else [])]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def bench_floor(quick: bool, before: str | None) -> None:
    if not compiled_available():
        say("\nstep / floor: the floor is a numba loop; numba is not installed.")
        return
    rows = floor_rows(quick)
    prev = {r["samples"]: r for r in _before_rows(before, quick)} if before else {}
    say("\nOne QL2 step against its floor (the chain of (n, n) @ (n, c) products of the RK4 "
        "grid, numba np.dot, same process) and against the same chain by the kernel's own "
        "product (rows floor), minimum over alternate repeats:\n")
    out = []
    for r in rows:
        p = prev.get(r["samples"])
        out.append([r["samples"], r["n"], r["c"], r["steps"], r["repeat"], r["floor"] * 1e3,
                    r["rows_floor"] * 1e3, r["step"] * 1e3, r["step"] / r["floor"],
                    r["step"] / r["rows_floor"],
                    "-" if p is None else p["step"] * 1e3,
                    "-" if p is None else p["floor"] * 1e3,
                    "-" if p is None else p["step"] / p["floor"]])
    say(table(out, ["samples", "n", "c", "RK4 steps", "repeats", "floor [ms]",
                    "rows floor [ms]", "step [ms]", "step/floor", "step/rows floor",
                    "before [ms]", "its floor [ms]", "before/floor"]))
    if before:
        say(f"(before: the package at {before}, its floor measured in its own process)")
    else:
        say(f"(before: not run here; issue 17 recorded, at {ISSUE_BEFORE['samples']} samples "
            f"on another machine, a step of {ISSUE_BEFORE['step']} ms against a floor of "
            f"{ISSUE_BEFORE['floor']} ms, step/floor = {ISSUE_BEFORE['ratio']}; "
            "--before SRC measures it in this run)")


def bench_products() -> None:
    """The propagation's product against BLAS's, one (c, n + R) @ (n + R, n) product."""
    import numba

    rows_product = _kernel_product()

    @numba.njit(nogil=True)
    def by_blas(X: np.ndarray, MU: np.ndarray, A: np.ndarray, out: np.ndarray, reps: int):
        for _ in range(reps):
            np.dot(X, MU, out)

    @numba.njit(nogil=True)
    def by_rows(X: np.ndarray, MU: np.ndarray, A: np.ndarray, out: np.ndarray, reps: int):
        for _ in range(reps):
            rows_product(A, X, out)

    out_rows = []
    for n, R in ((20, 2), (38, 1), (60, 2), (100, 2), (200, 4)):
        for c in (1, 2, 3, 4, 6, 8, 11, 12, 21, 40):
            rng = np.random.default_rng(c + n)
            X, MU = rng.standard_normal((c, n + R)), rng.standard_normal((n + R, n))
            A, out = MU.T.copy(), np.empty((c, n))
            reps = max(20, int(2e7 / (c * n * (n + R))))
            times = []
            for fn in (by_blas, by_rows):
                fn(X, MU, A, out, 1)
                np.testing.assert_allclose(out, X @ MU, rtol=1e-12, atol=1e-12)
                args = (X, MU, A, out, reps)
                times.append(best_time(lambda fn=fn, args=args: fn(*args), repeat=5) / reps)
            out_rows.append([n, R, c, times[0] * 1e9, times[1] * 1e9, times[0] / times[1]])
    say("\nOne product of the propagation, (c, n + R) @ (n + R, n): BLAS (np.dot) against the "
        "kernel's register-blocked loop (used from 2 columns), best of 5:\n")
    say(table(out_rows, ["n", "R", "c", "BLAS [ns]", "loop [ns]", "BLAS / loop"]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 000 samples for the long record")
    ap.add_argument("--before", metavar="SRC", help="the package before (a checkout's src), "
                    "timed against its floor in a second process")
    ap.add_argument("--floor-json", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--floor-only", action="store_true",
                    help="only the step against its floor")
    ap.add_argument("--products", action="store_true",
                    help="only the propagation's product against BLAS, over sizes")
    args = ap.parse_args(argv)
    if args.products:
        if compiled_available():
            bench_products()
        return
    if args.floor_json:  # the second process of --before
        print(json.dumps(floor_rows(args.quick)))
        return
    say(f"bench_step: numba {'on' if compiled_available() else 'not installed'}; "
        f"{machine_note()}")
    bench_floor(args.quick, args.before)
    if args.floor_only:
        return
    short = uav_case(101)
    long_n = 2000 if args.quick else 20000
    t0 = time.perf_counter()
    long = uav_case(long_n, n_free_x0=7)
    say(f"(long record made in {time.perf_counter() - t0:.1f} s)")
    # the short case: enough repeats for its minimum to settle (5 read 3.3-3.8 ms, 50 2.4 ms)
    rows = bench_case(short, repeat=50) + bench_case(long, repeat=2)
    say("\nPer call: time and peak memory, ratios = original / this path (higher is better)\n")
    say(table(rows, ["case", "what", "path", "time [ms]", "speed-up", "peak [MiB]",
                     "memory ratio"]))
    say(f"\nWhole estimation on {short.name}, from the guesses {short.guess}:\n")
    say(table(bench_estimation(short), ["method", "path", "steps", "status", "time [s]",
                                        "speed-up"]))


if __name__ == "__main__":
    main()
