"""Measured orders of convergence of every procedure, noise-free and noisy.

For each test system, the order of one iteration (the slope of log e1
against log e0 from guesses 0.5-4 % off the converged solution of the same
data; :func:`lftid.analysis.convergence.local_order`). On noise-free
(zero-residual) data the paper's orders should appear; on noisy data a
least-squares quasi-linearization keeps a residual term and its rate
degrades towards linear. Printed as a table.

Run: ``.venv/bin/python benchmarks/bench_orders.py``.
"""

from __future__ import annotations

import numpy as np

from lftid import Cubic, LFTModel, Record, StateSpaceModel, SymbolicMatrix, estimate, simulate
from lftid.analysis.convergence import local_order
from lftid.cases.cubic_damper import cubic_damper

METHODS = ("ql2", "tangent-hyperbolas", "kogan", "kogan-eq42", "trapezoidal")


def systems():
    A = SymbolicMatrix([["0", "1"], ["-a**2", "-2*z*a"]], parameters=["a", "z"])
    nonaffine = LFTModel(A, B1=SymbolicMatrix([["0"], ["a**2"]], parameters=["a"]),
                         B2=[[0], [-1]], C1=SymbolicMatrix([["1", "0"], ["0", "1/a"]],
                                                           parameters=["a"]),
                         C2=[[0, 1]], nonlinearity=Cubic("be"), inputs=["u"])
    pendulum = StateSpaceModel({"th": "om", "om": "-gl*sin(th) - c*om + b*u"},
                               {"th": "th", "om": "om"}, inputs=["u"],
                               parameters=["gl", "c", "b"])
    return {
        "cubic-damping LFT": (cubic_damper(), {"k": 4.0, "be": 0.5}, [0.5, 0.0]),
        "non-affine LFT": (nonaffine, {"a": 2.0, "z": 0.1, "be": 0.5}, [0.5, 0.0]),
        "pendulum (state space)": (pendulum, {"gl": 9.0, "c": 0.3, "b": 2.0}, [1.0, 0.0]),
    }


def main() -> None:
    t = np.linspace(0.0, 10.0, 101)
    print("Observed order of one iteration (slope of log e1 on log e0, e0 = 0.5-4 %)")
    print(f"{'system':<24}{'data':<12}" + "".join(f"{m:>20}" for m in METHODS))
    for name, (model, true, x0) in systems().items():
        clean = simulate(model, true, x0, Record(t, 2.0 * np.sin(1.3 * t)),
                         rtol=1e-12, atol=1e-14).to_record()
        for label, data in (("noise-free", clean),
                            ("noise 2%", clean.with_outputs(
                                clean.y + 0.02 * np.std(clean.y, axis=0)
                                * np.random.default_rng(1).standard_normal(clean.y.shape)))):
            sol = estimate(model, data, true, x0=x0, method="kogan", refine=8, tol=1e-12)
            cells = []
            for m in METHODS:
                o = local_order(model, data, sol.params, m, deltas=(0.04, 0.02, 0.01, 0.005),
                                x0=x0, refine=8)
                cells.append(f"{o.order:>20.2f}")
            print(f"{name:<24}{label:<12}" + "".join(cells), flush=True)


if __name__ == "__main__":
    main()
