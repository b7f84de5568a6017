"""HFB-320 flight test: output error and the filter error method side by side.

Estimates the eleven aerodynamic parameters of the HFB-320 longitudinal
model (Jategaonkar, Flight Vehicle System Identification, 2nd ed., test
case 4) from the real flight record in ``../shared/data/flight/hfb320/``
twice: by output error with maximum-likelihood weighting (QL2, started
from the equation-error estimate), and by the filter error method (QL2,
started from output error's estimate), with process noise on ``V``,
``alpha`` and ``q`` estimated and the innovation covariance ``R``
re-estimated; and by the filter error method with the extended Kalman
filter (``gain="extended"``: a gain at every sample, the measurement-noise
variances estimated). Prints the three sets with their Cramer-Rao bounds,
the process noise, ``diag(K C)`` of the steady-state gain (1 is the bound:
that state then follows its measurement), the measurement-noise standard
deviations the extended filter found and, per output, the fraction of
residual autocorrelation lags outside the 95 % band of white noise (0.05
if white).

Run from the repository root::

    .venv/bin/python examples/hfb320_filter_error.py
"""

from __future__ import annotations

import lftid
from lftid.analysis.residuals import residual_autocorrelation
from lftid.cases.hfb320 import HFB320_X0, hfb320_model, load_hfb320

#: The guess of the process noise [state units / sqrt(s)].
PROCESS_NOISE = {"V": 0.01, "alpha": 0.001, "q": 0.001}


def main() -> None:
    data = load_hfb320()
    record = lftid.Record(data["t"], data["u"], data["y"], inputs=data["input_names"],
                          outputs=data["output_names"], name="HFB-320 3211+pulse")
    model = hfb320_model()
    start = lftid.equation_error(model, record).params
    oe = lftid.estimate(model, record, start, x0=HFB320_X0, weights="ml", refine=2)
    fem = lftid.estimate(model, record, oe.params, x0=HFB320_X0, noise="process",
                         process_noise=PROCESS_NOISE, refine=2, max_steps=100)
    ekf = lftid.estimate(model, record, oe.params, x0=HFB320_X0, noise="process",
                         process_noise=PROCESS_NOISE, refine=2, max_steps=200,
                         gain="extended")
    print(f"output error: {oe.status}, {oe.n_steps} steps; filter error: {fem.status}, "
          f"{fem.n_iterations} iterations; extended: {ekf.status}, {ekf.n_iterations}")
    print(f"{'parameter':<10}{'output error':>22}{'filter error':>22}{'(FEM-OE)/se_OE':>16}"
          f"{'extended':>22}")
    for k in model.parameter_names:
        d = (fem.params[k] - oe.params[k]) / oe.standard_errors[k]
        print(f"{k:<10}{oe.params[k]:>12.4g} +-{oe.standard_errors[k]:<8.2g}"
              f"{fem.params[k]:>12.4g} +-{fem.standard_errors[k]:<8.2g}{d:>14.1f}"
              f"{ekf.params[k]:>14.4g} +-{ekf.standard_errors[k]:<8.2g}")
    for k, v in fem.process_noise.items():
        print(f"{k:<10}{'':>22}{v:>12.4g} +-{fem.standard_errors[k]:<8.2g}{'':>14}"
              f"{ekf.process_noise[k]:>14.4g} +-{ekf.standard_errors[k]:<8.2g}")
    for w in fem.warnings:
        if w.startswith("diag(K C) is at its bound"):
            print("note:", w)
    print("extended filter's measurement-noise sd: " + "  ".join(
        f"{o} {v:.3g}" for o, v in zip(model.output_names,
                                       ekf.noise_covariance.diagonal() ** 0.5, strict=True)))
    print("lags outside the white-noise band, per output:")
    for label, est in (("output error", oe), ("filter error", fem), ("extended", ekf)):
        frac = residual_autocorrelation(record.y - est.fitted[0], max_lag=50).fraction_outside()
        print(f"  {label:<13}" + "  ".join(f"{o} {f:.2f}" for o, f in
                                           zip(model.output_names, frac, strict=True)))


if __name__ == "__main__":
    main()
