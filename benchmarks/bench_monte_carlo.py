"""Monte Carlo check of the Cramer-Rao bounds (identifiability and uncertainty).

The cubic-damping LFT with known parameters, white measurement noise, many
noise realizations: the sample standard deviation of each estimate must
agree with the mean Cramer-Rao bound within 20 %, and the mean estimate
must lie within two standard errors (of the mean) of the truth.

Run: ``.venv/bin/python benchmarks/bench_monte_carlo.py [--runs 200]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lftid import estimate
from lftid.cases.cubic_damper import (
    CUBIC_DAMPER_GUESS,
    CUBIC_DAMPER_TRUE,
    CUBIC_DAMPER_X0,
    cubic_damper,
    cubic_damper_record,
)


def main(runs: int = 200, noise: float = 0.02, method: str = "kogan") -> bool:
    model = cubic_damper()
    clean = cubic_damper_record(n_samples=201)
    rng = np.random.default_rng(12345)
    labels = ["k", "be", "x0[0].pos", "x0[0].vel"]
    truth = np.array([CUBIC_DAMPER_TRUE["k"], CUBIC_DAMPER_TRUE["be"],
                      CUBIC_DAMPER_X0["pos"], CUBIC_DAMPER_X0["vel"]])
    est, ses, steps = [], [], []
    t0 = time.perf_counter()
    for _ in range(runs):
        data = clean.with_outputs(clean.y + noise * rng.standard_normal(clean.y.shape))
        res = estimate(model, data, CUBIC_DAMPER_GUESS, x0=CUBIC_DAMPER_X0, estimate_x0="all",
                       method=method, weights="ml")
        if not res.converged:
            print("run did not converge:", res.message)
            continue
        est.append([res.params["k"], res.params["be"], *res.x0[0]])
        ses.append([res.standard_errors[k] for k in labels])
        steps.append(res.n_steps)
    elapsed = time.perf_counter() - t0
    est, ses = np.array(est), np.array(ses)
    n = len(est)
    sd = est.std(axis=0, ddof=1)
    cr = ses.mean(axis=0)
    mean = est.mean(axis=0)
    z = (mean - truth) / (sd / np.sqrt(n))
    print(f"Monte Carlo: cubic-damping LFT, {n}/{runs} converged runs ({method}, ML weighting),"
          f" noise sd {noise}, {elapsed:.1f} s, median steps {int(np.median(steps))}")
    print(f"{'component':<12}{'truth':>10}{'mean est.':>12}{'sample sd':>12}{'mean CRB':>12}"
          f"{'sd/CRB':>8}{'bias/SEM':>10}")
    ok = True
    for i, lab in enumerate(labels):
        ratio = sd[i] / cr[i]
        ok &= bool(abs(ratio - 1) <= 0.2 and abs(z[i]) <= 2)
        print(f"{lab:<12}{truth[i]:>10.4g}{mean[i]:>12.6g}{sd[i]:>12.4g}{cr[i]:>12.4g}"
              f"{ratio:>8.3f}{z[i]:>10.2f}")
    print("PASS" if ok else "FAIL", "(sd within 20% of the CRB, mean within 2 SEM of the truth)")
    return ok


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--noise", type=float, default=0.02)
    ap.add_argument("--method", default="kogan")
    args = ap.parse_args()
    raise SystemExit(0 if main(args.runs, args.noise, args.method) else 1)
