"""An extended Kalman filter's likelihood against the filter error method, on the cubic plant.

A check of a hypothesis, not a method of the package: the filter error
method's bias on the cubic short-period plant at the severe level
(docs/filter-error.md) is said to come from the process noise's
state-dependent covariance, which one steady-state gain cannot represent. An
extended Kalman filter follows it: between samples it integrates the mean
``m' = f(m)`` and the covariance ``P' = A(m) P + P A(m)' + F F'`` (``A`` the
Jacobian at the mean, ``Ma + 3 Ma3 alpha^2`` in it) by the same RK4 steps,
and at each sample it corrects with ``S = P + R_m``, ``K = P S^-1`` (both
states measured). Its negative log-likelihood, ``1/2 sum (nu' S^-1 nu + ln
det S)``, is maximised over the six parameters, ``ln F_alpha`` and the two
``ln`` measurement variances by scipy's L-BFGS-B (finite-difference
gradients) from the filter error method's estimate of the same record.
Both estimators run on the same realizations; the table gives each one's
bias and ``sem`` and their paired difference.

``--second-order`` propagates the mean with the cubic's expectation under
the prediction's spread, ``Ma3 (m^3 + 3 m P_aa)``, in place of ``Ma3 m^3``
(a second-order filter): a test of what the extended filter's own ``Ma``
bias is.

Usage: ``python benchmarks/bench_ekf_check.py [--runs 50] [--seed 2031]
[--refine 16] [--level 0.03] [--duration 60] [--second-order]``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see bench_step.py

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numba
import numpy as np
from _cases import machine_note, say, table
from scipy.optimize import minimize

import lftid
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    SHORT_PERIOD_X0,
    short_period_cubic,
    short_period_records,
)

NAMES = ["Za", "Ma", "Mq", "Zd", "Md", "Ma3"]


@numba.njit(cache=True)
def _f(p: np.ndarray, a: float, q: float, u: float, Paa: float) -> tuple[float, float]:
    """The right-hand side at the mean; with ``Paa > 0`` the cubic's expectation under
    the spread, ``E[alpha^3] = m^3 + 3 m P_aa`` (a second-order filter's mean)."""
    return (p[0] * a + q + p[3] * u,
            p[1] * a + p[5] * (a * a * a + 3.0 * a * Paa) + p[2] * q + p[4] * u)


@numba.njit(cache=True)
def _dP(p: np.ndarray, a: float, P: np.ndarray, F2: float) -> np.ndarray:
    """``A P + P A' + diag(F2, 0)`` with ``A = [[Za, 1], [Ma + 3 Ma3 a^2, Mq]]``."""
    A = np.array([[p[0], 1.0], [p[1] + 3.0 * p[5] * a * a, p[2]]])
    out = A @ P + P @ A.T
    out[0, 0] += F2
    return out


@numba.njit(cache=True)
def ekf_nll(p: np.ndarray, F2: float, r: np.ndarray, u: np.ndarray, y: np.ndarray,
            h: float, refine: int, second: float = 0.0) -> float:
    """The EKF's negative log-likelihood (up to a constant); inf where it fails."""
    N = y.shape[0]
    m = np.zeros(2)
    P = np.zeros((2, 2))
    hs = h / refine
    J = 0.0
    for k in range(N):
        S = P.copy()
        S[0, 0] += r[0]
        S[1, 1] += r[1]
        det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
        if not det > 0.0:
            return np.inf
        Si = np.array([[S[1, 1], -S[0, 1]], [-S[1, 0], S[0, 0]]]) / det
        nu = y[k] - m
        J += 0.5 * (nu @ Si @ nu + np.log(det))
        K = P @ Si
        m = m + K @ nu
        P = P - K @ P
        P = 0.5 * (P + P.T)
        if k == N - 1:
            break
        du = (u[k + 1] - u[k]) / refine
        for i in range(refine):
            u0 = u[k] + i * du
            a, q = m[0], m[1]
            k1 = _f(p, a, q, u0, second * P[0, 0])
            c1 = _dP(p, a, P, F2)
            a2, q2 = a + 0.5 * hs * k1[0], q + 0.5 * hs * k1[1]
            P2 = P + 0.5 * hs * c1
            k2 = _f(p, a2, q2, u0 + 0.5 * du, second * P2[0, 0])
            c2 = _dP(p, a2, P2, F2)
            a3, q3 = a + 0.5 * hs * k2[0], q + 0.5 * hs * k2[1]
            P3 = P + 0.5 * hs * c2
            k3 = _f(p, a3, q3, u0 + 0.5 * du, second * P3[0, 0])
            c3 = _dP(p, a3, P3, F2)
            a4, q4 = a + hs * k3[0], q + hs * k3[1]
            P4 = P + hs * c3
            k4 = _f(p, a4, q4, u0 + du, second * P4[0, 0])
            c4 = _dP(p, a4, P4, F2)
            m = np.array([a + hs / 6.0 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
                          q + hs / 6.0 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])])
            P = P + hs / 6.0 * (c1 + 2.0 * (c2 + c3) + c4)
        if not (np.isfinite(m[0]) and np.isfinite(m[1])):
            return np.inf
    return J


def ekf_estimate(rec: lftid.Record, start: np.ndarray, refine: int, second: float = 0.0
                 ) -> np.ndarray:
    """The EKF likelihood's maximum from ``start`` = [6 parameters, F, r_alpha, r_q]
    (``second = 1``: the second-order filter's mean, :func:`_f`)."""
    u = np.ascontiguousarray(rec.u[:, 0])
    y = np.ascontiguousarray(rec.y)
    h = float(rec.t[1] - rec.t[0])
    scale = np.abs(start[:6])

    def cost(z: np.ndarray) -> float:
        p = z[:6] * scale
        return ekf_nll(p, float(np.exp(2 * z[6])), np.exp(z[7:]), u, y, h, refine, second)

    z0 = np.r_[start[:6] / scale, np.log(start[6]), np.log(start[7:])]
    res = minimize(cost, z0, method="L-BFGS-B", options=dict(maxiter=500, ftol=1e-13,
                                                              gtol=1e-7))
    return np.r_[res.x[:6] * scale, np.exp(res.x[6])]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--seed", type=int, default=2031)
    ap.add_argument("--refine", type=int, default=16, help="simulation steps per sample")
    ap.add_argument("--level", type=float, default=0.03, help="F_alpha [rad/sqrt(s)]")
    ap.add_argument("--duration", type=float, default=60.0, help="record length [s]")
    ap.add_argument("--ekf-refine", type=int, default=2,
                    help="the EKF's RK4 steps per sample (the filter error method's refine)")
    ap.add_argument("--second-order", action="store_true",
                    help="the mean propagated with E[alpha^3] = m^3 + 3 m P_aa (a "
                         "second-order filter) in place of the extended filter's m^3")
    args = ap.parse_args()
    say(machine_note())
    recs = short_period_records(args.runs, variant="cubic", process_noise=args.level,
                                n_samples=round(50 * args.duration) + 1,
                                duration=args.duration, seed=args.seed, refine=args.refine)
    model = short_period_cubic()
    guess = {k: 1.05 * v for k, v in SHORT_PERIOD_CUBIC_TRUE.items()}
    truth = np.array([SHORT_PERIOD_CUBIC_TRUE[k] for k in NAMES] + [args.level])
    fem, ekf = [], []
    t0 = time.process_time()
    for rec in recs:
        e = lftid.estimate(model, rec, guess, x0=SHORT_PERIOD_X0, noise="process",
                           process_noise={"alpha": 0.005})
        if not e.converged:
            continue
        v = np.array([e.params[k] for k in NAMES] + [e.process_noise["F[alpha]"]])
        Rm = np.maximum(np.diag(e.noise_covariance) * 0.5, 1e-12)  # a start for R_m
        fem.append(v)
        ekf.append(ekf_estimate(rec, np.r_[v, Rm], args.ekf_refine,
                                1.0 if args.second_order else 0.0))
    fem, ekf = np.array(fem), np.array(ekf)
    n = fem.shape[0]
    say(f"cubic short period, F_alpha = {args.level:g}, {args.duration:g} s, {args.refine} "
        f"simulation steps per sample, seed {args.seed}: {n} of {len(recs)} realizations "
        f"(the filter error method converged), {time.process_time() - t0:.0f} s CPU; the "
        + ("second-order filter's mean (E[alpha^3] = m^3 + 3 m P_aa) in the EKF columns"
           if args.second_order else "extended filter's mean (m^3) in the EKF columns"))
    def sem(x: np.ndarray) -> float:
        return float(x.std(ddof=1) / np.sqrt(n))

    rows = []
    for i, k in enumerate([*NAMES, "F[alpha]"]):
        bf, be = fem[:, i] - truth[i], ekf[:, i] - truth[i]
        d = ekf[:, i] - fem[:, i]
        rows.append([k, truth[i], bf.mean(), bf.mean() / sem(bf), be.mean(),
                     be.mean() / sem(be), d.mean(), d.mean() / sem(d),
                     ekf[:, i].std(ddof=1) / fem[:, i].std(ddof=1)])
    say(table(rows, ["param", "truth", "FEM bias", "bias/sem", "EKF bias", "bias/sem",
                     "EKF - FEM", "diff/sem", "sd EKF/FEM"]))


if __name__ == "__main__":
    main()
