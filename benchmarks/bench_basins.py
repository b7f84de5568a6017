"""Basins of convergence per problem family: the plain procedures against ``aids="auto"``.

For every family of :mod:`lftid.cases.families` (typical sections of 2 and 3
DOF with cubic and freeplay hinges, the cubic damper, a pendulum, HFB-320
from perturbed starts, the generic UAV), a 7 x 7 grid of guesses from 0.5x
to 2x the truth on the family's two axes, initial states estimated from
zero and from the measured states, QL2, tangent hyperbolas and Kogan, each
plain (``aids="none"``) and with the default strategy (``aids="auto"``):

* the fraction of starts that reach the truth (``Family.reached_truth``);
* median steps, nonlinear simulations and CPU seconds of the runs that did;
* the invariant: on every cell where the plain procedure converged to a
  point within the bounds the model declares, the default ends at exactly
  the same point (violations are counted and must be 0).

For the generic UAV also the paper's eight guesses (th = 1.5 th_true, be
from 0.5 to 5 be_true) with the default.

Results go to ``benchmarks/out/basins.json``, written atomically after every
block, so an interrupted run resumes where it stopped (``--fresh`` starts
over). Run: ``.venv/bin/python benchmarks/bench_basins.py [--n 7]
[--families ...] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from lftid.cases.families import FAMILY_NAMES, family
from lftid.io.atomic import atomic_write_text

METHODS = ("ql2", "tangent-hyperbolas", "kogan")
SHORT = {"ql2": "QL2", "tangent-hyperbolas": "TH", "kogan": "Kogan"}
OUT = Path(__file__).resolve().parent / "out"
#: The paper's guesses of Table 4 (th = 1.5 th_true, be = be_paper x be_true).
UAV_PAPER_BE = (0.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)


def _one(fam, guess, start, method, aids):
    t0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = fam.run(guess, method, start, max_steps=100, aids=aids)
    return res, time.process_time() - t0


def block(name: str, x0_mode: str, method: str, n: int) -> dict:
    """One family, one initial-state start, one method: the plain and the auto map."""
    fam = family(name)
    x0 = x0_mode
    f = fam.factors(n)
    cells = []
    for a in f:
        for b in f:
            g = fam.guess(float(a), float(b))
            plain, t_plain = _one(fam, g, x0, method, "none")
            auto, t_auto = _one(fam, g, x0, method, "auto")
            same = auto.params == plain.params
            # the invariant: a plain solution within the model's declared bounds is kept
            physical = all(lo <= plain.params[k] <= hi
                           for k, (lo, hi) in fam.model.parameter_bounds.items())
            cells.append({
                "a": float(a), "b": float(b),
                "plain": {"truth": bool(fam.reached_truth(plain)), "status": str(plain.status),
                          "steps": plain.n_steps, "sims": plain.n_simulations, "cpu": t_plain},
                "auto": {"truth": bool(fam.reached_truth(auto)), "status": str(auto.status),
                         "steps": auto.n_steps, "sims": auto.n_simulations, "cpu": t_auto,
                         "stage": auto.attempts[-1].name if auto.attempts else "",
                         "restart": any("found by restart" in w for w in auto.warnings)},
                "plain_params": plain.params,
                "invariant": (not plain.converged) or (not physical) or same})
    return {"family": name, "x0": x0_mode, "method": method, "n": n, "cells": cells}


def uav_paper_guesses() -> dict:
    """The generic UAV from the paper's eight guesses, with the default strategy."""
    fam = family("generic-uav")
    out = {}
    for method in METHODS:
        rows = []
        for be in UAV_PAPER_BE:
            g = dict(fam.truth)
            for k in fam.free:
                g[k] = fam.truth[k] * (be if k == "be" else 1.5)
            res, cpu = _one(fam, g, "zero", method, "auto")
            rows.append({"be": be, "truth": bool(fam.reached_truth(res)),
                         "steps": res.n_steps, "stage": res.attempts[-1].name, "cpu": cpu})
        out[method] = rows
    return out


def summarise(b: dict) -> dict:
    cells = b["cells"]
    row = {}
    for mode in ("plain", "auto"):
        hit = [c[mode] for c in cells if c[mode]["truth"]]
        row[mode] = {"fraction": len(hit) / len(cells),
                     "steps": float(np.median([h["steps"] for h in hit])) if hit else None,
                     "sims": float(np.median([h["sims"] for h in hit])) if hit else None,
                     "cpu": float(np.median([h["cpu"] for h in hit])) if hit else None}
    row["violations"] = sum(not c["invariant"] for c in cells)
    row["restarts"] = sum(c["auto"]["restart"] for c in cells)
    return row


def table(results: dict) -> str:
    lines = [f"{'family':<20}{'x0':<9}{'method':<7}{'plain':>7}{'auto':>7}{'steps':>7}"
             f"{'sims':>6}{'cpu [s]':>9}{'restarts':>9}{'invariant':>10}"]
    for key in sorted(results["blocks"]):
        b = results["blocks"][key]
        s = summarise(b)
        a = s["auto"]
        lines.append(f"{b['family']:<20}{b['x0']:<9}{SHORT[b['method']]:<7}"
                     f"{100 * s['plain']['fraction']:>6.0f}%{100 * a['fraction']:>6.0f}%"
                     f"{a['steps'] or float('nan'):>7.0f}{a['sims'] or float('nan'):>6.0f}"
                     f"{a['cpu'] or float('nan'):>9.2f}{s['restarts']:>9}"
                     f"{'ok' if s['violations'] == 0 else str(s['violations']) + ' bad':>10}")
    return "\n".join(lines)


def markdown(results: dict) -> str:
    """The table of docs/convergence.md: per family and method, plain and default, x0 from zero."""
    lines = ["| family | method | plain: to truth | default: to truth | default: median "
             "steps / sims / CPU [s] | restarts | invariant |", "|---|---|---|---|---|---|---|"]
    seen = []
    for key in results["blocks"]:
        fam = key.split("|")[0]
        if fam not in seen:
            seen.append(fam)
    for fam in seen:
        for x0 in ("zero", "measured"):
            for mt in METHODS:
                b = next((v for k, v in results["blocks"].items()
                          if k.startswith(f"{fam}|{x0}|{mt}|")), None)
                if b is None:
                    continue
                sm = summarise(b)
                n = len(b["cells"])
                a = sm["auto"]
                cost = (f"{a['steps']:.0f} / {a['sims']:.0f} / {a['cpu']:.2f}"
                        if a["steps"] is not None else "-")
                label = fam if x0 == "zero" else f"{fam} (x0 from the data)"
                lines.append(f"| {label} | {SHORT[mt]} | "
                             f"{round(sm['plain']['fraction'] * n)}/{n} | "
                             f"{round(a['fraction'] * n)}/{n} | {cost} | {sm['restarts']} | "
                             f"{'holds' if sm['violations'] == 0 else 'VIOLATED'} |")
    return "\n".join(lines)


def main(n: int = 7, names: tuple[str, ...] = FAMILY_NAMES, workers: int = 2,
         fresh: bool = False, starts: tuple[str, ...] = ("zero", "measured"),
         path: Path = OUT / "basins.json") -> dict:
    OUT.mkdir(exist_ok=True)
    (OUT / ".gitignore").write_text("*\n")
    results = {"blocks": {}, "uav_paper": None}
    if path.exists() and not fresh:
        results = json.loads(path.read_text())
    todo = [(nm, x0, mt) for x0 in starts for nm in names for mt in METHODS
            if f"{nm}|{x0}|{mt}|{n}" not in results["blocks"]
            # HFB-320's initial state is measured and not estimated: one start
            and not (nm == "hfb320" and x0 == "measured")]
    print(f"Basins: {len(todo)} blocks of {n} x {n} guesses to run "
          f"({len(results['blocks'])} done before)", flush=True)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(block, nm, x0, mt, n): (nm, x0, mt) for nm, x0, mt in todo}
        uav = (pool.submit(uav_paper_guesses) if "generic-uav" in names
               and results.get("uav_paper") is None else None)
        for fut, (nm, x0, mt) in futures.items():
            results["blocks"][f"{nm}|{x0}|{mt}|{n}"] = fut.result()
            atomic_write_text(path, json.dumps(results))
            frac = summarise(fut.result())["auto"]["fraction"]
            print(f"  {nm} {x0} {SHORT[mt]}: auto {100 * frac:.0f}%", flush=True)
        if uav is not None:
            results["uav_paper"] = uav.result()
            atomic_write_text(path, json.dumps(results))
    print(table(results))
    print(markdown(results))
    if results.get("uav_paper"):
        for mt, rows in results["uav_paper"].items():
            print(f"generic UAV, the paper's 8 guesses, {SHORT[mt]} auto: "
                  f"{sum(r['truth'] for r in rows)}/8 to the truth, steps "
                  f"{[r['steps'] for r in rows]}")
    return results


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=7)
    ap.add_argument("--families", nargs="*", default=list(FAMILY_NAMES))
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--fresh", action="store_true", help="ignore earlier results")
    ap.add_argument("--starts", nargs="*", default=["zero", "measured"],
                    choices=["zero", "measured"], help="initial-state guesses")
    ap.add_argument("--out", type=Path, default=OUT / "basins.json",
                    help="the results file (resumed unless --fresh)")
    args = ap.parse_args()
    main(args.n, tuple(args.families), args.workers, args.fresh, tuple(args.starts), args.out)
