"""Basin maps of the procedures with each globalization aid given explicitly.

For the cubic-damping oscillator (30 s record, noise sd 0.01) a 15 x 15 grid
of guesses of (k, be) from 0.3x to 3x the truth, log-spaced; for each
procedure and each aid: the fraction of starts that converge to the truth,
the median steps and the median number of nonlinear re-simulations. The
maps are saved to ``benchmarks/out/basins_cubic.png``. The default strategy
(``aids="auto"``) on this and the other families: ``bench_basins.py``.

Run: ``.venv/bin/python benchmarks/bench_aids_cubic.py [--n 15]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from lftid import Record, estimate, simulate
from lftid.cases.cubic_damper import (
    CUBIC_DAMPER_TRUE,
    CUBIC_DAMPER_X0,
    cubic_damper,
)
from lftid.estimation.globalization import Blend, Continuation
from lftid.studies.uav import FINE_CONTINUATION

AIDS = {
    "plain": {"aids": "none"},
    "auto (the default)": {"aids": "auto"},
    "backtracking": {"damping": True},
    "LM": {"levenberg_marquardt": True},
    "backtracking+LM": {"damping": True, "levenberg_marquardt": True},
    "segments(6)": {"segments": 6},
    "measured start": {"start": "measured"},
    "blend(0.5)": {"start": Blend(0.5)},
    "continuation": {"continuation": Continuation()},
    # the best combination on the generic UAV (lftid demo, x0 known)
    "fine cont.+bt+LM": {"continuation": FINE_CONTINUATION, "damping": True,
                         "levenberg_marquardt": True},
}
METHODS = ("ql2", "tangent-hyperbolas", "kogan")


def main(n: int = 15, out: Path = Path("benchmarks/out"),
         only: list[str] | None = None) -> None:
    aids = {k: v for k, v in AIDS.items() if not only or k in only}
    model = cubic_damper()
    t = np.linspace(0, 30, 301)
    data = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0,
                    Record(t, 2.0 * np.sin(1.3 * t))).to_record(noise=0.01, seed=3)
    ref = estimate(model, data, CUBIC_DAMPER_TRUE, x0=CUBIC_DAMPER_X0, estimate_x0="all",
                   method="kogan", tol=1e-9)
    truth = np.array([ref.params["k"], ref.params["be"]])
    scale = np.geomspace(0.3, 3.0, n)
    print(f"Basins: cubic-damping oscillator, 30 s, {n} x {n} guesses of (k, be) in "
          "0.3x-3x the truth, x0 estimated; converged-to-truth fraction, median steps, "
          "median re-simulations")
    print(f"{'method':<20}{'aid':<18}{'to truth':>9}{'steps':>7}{'sims':>6}{'time [s]':>10}")
    maps = {}
    for method in METHODS:
        for aid, kw in aids.items():
            hit = np.zeros((n, n), dtype=bool)
            steps, sims = [], []
            t0 = time.perf_counter()
            for i, fk in enumerate(scale):
                for j, fb in enumerate(scale):
                    r = estimate(model, data, {"k": 4.0 * fk, "be": 0.5 * fb},
                                 x0=CUBIC_DAMPER_X0, estimate_x0="all", method=method,
                                 max_steps=80, **kw)
                    ok = r.converged and np.allclose([r.params["k"], r.params["be"]], truth,
                                                     rtol=1e-4)
                    hit[j, i] = ok
                    if ok:
                        steps.append(r.n_steps)
                        sims.append(r.n_simulations)
            maps[method, aid] = hit
            print(f"{method:<20}{aid:<18}{hit.mean():>9.2f}"
                  f"{np.median(steps) if steps else float('nan'):>7.0f}"
                  f"{np.median(sims) if sims else float('nan'):>6.0f}"
                  f"{time.perf_counter() - t0:>10.1f}", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(METHODS), len(aids), figsize=(2.2 * len(aids) + 1, 6.6),
                             sharex=True, sharey=True, squeeze=False)
    for a, method in enumerate(METHODS):
        for b, aid in enumerate(aids):
            ax = axes[a, b]
            ax.pcolormesh(scale, scale, maps[method, aid], cmap="Greens", vmin=0, vmax=1.2,
                          shading="nearest")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.plot(1, 1, "k+")
            if a == 0:
                ax.set_title(aid, fontsize=8)
            if b == 0:
                ax.set_ylabel(f"{method}\nbe guess / truth", fontsize=8)
            if a == len(METHODS) - 1:
                ax.set_xlabel("k guess / truth", fontsize=8)
    fig.suptitle("Converged to the truth (green), cubic-damping oscillator")
    # what the colours and the marker mean, on the figure itself (vmax 1.2 as drawn)
    greens = plt.get_cmap("Greens")
    fig.legend(handles=[Patch(color=greens(1 / 1.2), label="converged to the truth"),
                        Patch(facecolor=greens(0.0), edgecolor="0.6",
                              label="did not (elsewhere, diverged or stopped)"),
                        Line2D([], [], color="k", marker="+", ls="", label="the truth")],
               loc="lower center", ncols=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(out / "basins_cubic.png", dpi=80)
    print(f"maps: {out / 'basins_cubic.png'}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=15)
    ap.add_argument("--only", nargs="*", choices=list(AIDS), default=None,
                    help="run these aids only (default: all)")
    args = ap.parse_args()
    main(args.n, only=args.only)
