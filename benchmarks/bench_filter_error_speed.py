"""The filter error method's predictor: the compiled loop against the Python one, same run.

One filter error estimation (``noise="process"``, QL2, ``F`` on ``alpha'``
and ``R`` estimated, from the truth 5 % high) of the cubic short-period LFT
(:func:`lftid.cases.short_period.short_period_cubic`, ``F_alpha = 0.03``) on
records of 10 and 60 s at 50 Hz, timed with the compiled predictor-corrector
of an explicit-loop LFT
(:mod:`lftid.estimation.filter_error.compiled_predictor`) and with the loops
off (``use_compiled(False)``: the Python loop over the samples it replaces),
alternately, the least CPU time of each over the repeats. Both must give the
same estimates (1e-10). The linear short-period model, a state-space model
whose predictor runs on Python floats either way, is timed too, for scale.
``--gain extended`` times the extended Kalman filter's estimate instead
(``gain="extended"``: the steady-state estimate, then the extended filter
from it; its covariance recursion is compiled too).

Usage: ``python benchmarks/bench_filter_error_speed.py [--repeats 3]
[--gain steady|extended]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see bench_step.py

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _cases import machine_note, say, table

import lftid
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    SHORT_PERIOD_TRUE,
    SHORT_PERIOD_X0,
    short_period,
    short_period_cubic,
    short_period_records,
)
from lftid.numerics.compiled import use_compiled

#: ``gain`` of the estimates timed (``--gain``).
GAIN = {"gain": "steady"}


def _estimate(model: lftid.Model, rec: lftid.Record, truth: dict) -> lftid.Estimate:
    guess = {k: 1.05 * v for k, v in truth.items()}
    return lftid.estimate(model, rec, guess, x0=SHORT_PERIOD_X0, noise="process",
                          process_noise={"alpha": 0.005}, **GAIN)


def _timed(model: lftid.Model, rec: lftid.Record, truth: dict, compiled: bool
           ) -> tuple[float, lftid.Estimate]:
    with use_compiled(compiled):
        t0 = time.process_time()
        est = _estimate(model, rec, truth)
        return time.process_time() - t0, est


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--gain", choices=("steady", "extended"), default="steady")
    args = ap.parse_args()
    GAIN["gain"] = args.gain
    say(machine_note())
    say(f"gain = {args.gain!r}")
    rows = []
    for name, model, truth, variant in (
            ("cubic (LFT)", short_period_cubic(), SHORT_PERIOD_CUBIC_TRUE, "cubic"),
            ("linear (state space)", short_period(), SHORT_PERIOD_TRUE, "linear")):
        for duration in (10.0, 60.0):
            rec = short_period_records(1, variant=variant, process_noise=0.03,
                                       n_samples=round(50 * duration) + 1, duration=duration,
                                       seed=2026)[0]
            _timed(model, rec, truth, True)  # compile and warm
            fast, slow = float("inf"), float("inf")
            for _ in range(args.repeats):
                t, e_fast = _timed(model, rec, truth, True)
                fast = min(fast, t)
                t, e_slow = _timed(model, rec, truth, False)
                slow = min(slow, t)
            if not (e_fast.converged and e_slow.converged):
                raise SystemExit(f"{name}, {duration:g} s: not converged")
            diff = max(abs(e_fast.params[k] / e_slow.params[k] - 1.0) for k in truth)
            if diff > 1e-10:
                raise SystemExit(f"{name}, {duration:g} s: the estimates differ by {diff:.1e}")
            rows.append([name, f"{duration:g}", e_fast.n_iterations, f"{fast:.2f}",
                         f"{slow:.2f}", f"{slow / fast:.1f}", f"{diff:.0e}"])
    say(table(rows, ["model", "record [s]", "iterations", "compiled [s]", "Python loop [s]",
                     "ratio", "estimates differ"]))


if __name__ == "__main__":
    main()
