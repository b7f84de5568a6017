"""HFB-320 flight test: maximum-likelihood output-error estimation by quasi-linearization.

Estimates the eleven aerodynamic parameters of the HFB-320 longitudinal model
(Jategaonkar, Flight Vehicle System Identification, 2nd ed., test case 4)
from the real flight record in ``../shared/data/flight/hfb320/``, with each
method, maximum-likelihood weighting (R re-estimated at every iteration)
and Cramer-Rao bounds, started from the equation-error (regression)
estimate on the measured states, which needs no guess. Prints the start,
the estimates, standard errors, correlations above 0.9, det(R) and the
steps; saves a plot of measured against model outputs.

Run from the repository root::

    .venv/bin/python examples/hfb320_estimation.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import lftid
from lftid.cases.hfb320 import HFB320_X0, hfb320_model, load_hfb320

METHODS = ("ql2", "tangent-hyperbolas", "kogan")


def main(out: Path) -> None:
    data = load_hfb320()
    record = lftid.Record(data["t"], data["u"], data["y"], inputs=data["input_names"],
                          outputs=data["output_names"], name="HFB-320 3211+pulse")
    model = hfb320_model()
    start = lftid.equation_error(model, record).params
    results = {m: lftid.estimate(model, record, start, x0=HFB320_X0, method=m,
                                 weights="ml", refine=2) for m in METHODS}
    print("HFB-320 longitudinal, 601 samples, 11 parameters, x0 fixed, ML weighting")
    head = f"{'parameter':<8}{'eq. error':>11}" + "".join(f"{m:>24}" for m in METHODS)
    print(head)
    for k in model.parameter_names:
        cells = "".join(f"{results[m].params[k]:>12.5g} ±{results[m].standard_errors[k]:<9.2g}"
                        for m in METHODS)
        print(f"{k:<8}{start[k]:>11.4g}{cells}")
    print(f"{'steps':<19}" + "".join(f"{results[m].n_steps:>24d}" for m in METHODS))
    print(f"{'det(R)':<19}" + "".join(f"{results[m].det_r:>24.5g}" for m in METHODS))
    best = results["kogan"]
    labels = best.labels
    corr = best.correlation
    pairs = [(labels[i], labels[j], corr[i, j]) for i in range(len(labels))
             for j in range(i + 1, len(labels)) if abs(corr[i, j]) > 0.9]
    print("correlations above 0.9 (kogan):",
          ", ".join(f"{a}/{b} {c:+.3f}" for a, b, c in pairs) or "none")
    for f in best.flags:
        print("flag:", f)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(7, 1, figsize=(8, 12), sharex=True)
    units = data["output_units"]
    for i, (ax, name) in enumerate(zip(axes, model.output_names, strict=True)):
        ax.plot(record.t, record.y[:, i], "k", lw=1.0, label="measured")
        ax.plot(record.t, best.fitted[0][:, i], "r--", lw=1.0, label="model (kogan)")
        ax.set_ylabel(f"{name} [{units[i]}]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("HFB-320: measured and identified model outputs")
    fig.tight_layout()
    path = out / "hfb320_fit.png"
    fig.savefig(path, dpi=90)
    print(f"plot: {path}")
    (out / "hfb320_kogan.json").write_text(best.to_json())
    print(f"result: {out / 'hfb320_kogan.json'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("hfb320-out"))
