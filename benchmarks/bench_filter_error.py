"""Output error and the filter error method under process noise: bias, spread, CRB, Monte Carlo.

The short-period case (:mod:`lftid.cases.short_period`): ``R``
realizations at each turbulence level, white process noise of intensity
``F_alpha`` on ``alpha'`` [rad/sqrt(s)] (0, the baseline, then light,
moderate and severe) and white measurement noise of
``SHORT_PERIOD_NOISE`` on ``alpha`` and ``q``, simulated by
:func:`lftid.simulate_realizations` (Strang-split stochastic RK4, 4 steps
per sample; the unstable variant in closed loop, the recorded elevator
its input, a digital stability augmentation feeding back the measured
alpha and q). Each realization is estimated by output error,
``lftid.estimate(..., weights="ml")`` from the truth 5 % high, the initial
state known. Per parameter it prints the bias (mean estimate - truth), the
sample standard deviation of the estimates, the mean Cramer-Rao bound (the
estimates' own standard errors), their ratio ``sd/CRB`` and that ratio
against the baseline's (``F_alpha = 0``, the same realizations' seeds, in
the same run): how far output error's white-residual bounds understate its
spread once process noise is present. ``rmse/CRB`` counts the bias too.

The filter error method (``FEM``, ``lftid.estimate(..., noise="process")``)
runs on the same records from the same guesses, with ``F`` on ``alpha'``
alone estimated from ``F_alpha = 0.005`` at every level (the truth nowhere)
and the innovation covariance ``R`` estimated; its table has the row
``F[alpha]`` too. ``sem`` is the standard error of the mean estimate
(``sd / sqrt(n)``), so ``bias/sem`` within +-2 is unbiased at about 95 %.
The last table of a level compares the first two estimators: the ratio
of their sample spreads and of their mean bounds. ``EKF`` (not run by
default: ``--estimators OE,FEM,EKF``) is the filter error method with the
extended Kalman filter, ``gain="extended"``; ``EKF2`` the same with the
second-order mean, ``gain="second-order"``.

Usage: ``python benchmarks/bench_filter_error.py [--quick] [--runs 100]
[--variant linear|cubic|unstable] [--plain] [--levels 0,0.003,0.01,0.03]
[--estimators OE,FEM] [--exact 501] [--duration 10] [--feedback measured|true]
[--refine 4] [--noise-at-samples [linear|local]] [--gust] [--seed 2026]
[--noise-starts N]``
(``--plain``: output error with ``aids="none"``, a failed run is not retried; on the unstable
variant the automatic aids make a run at the severe level take minutes).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see bench_step.py

import argparse
import sys
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _cases import machine_note, say, table

from lftid import Model, Record, estimate, simulate_realizations
from lftid.cases.short_period import (
    SHORT_PERIOD_CUBIC_TRUE,
    SHORT_PERIOD_NOISE,
    SHORT_PERIOD_TRUE,
    SHORT_PERIOD_UNSTABLE_TRUE,
    SHORT_PERIOD_X0,
    short_period,
    short_period_cubic,
    short_period_input,
    short_period_records,
)
from lftid.estimation.filter_error import sampled_system

#: Process-noise intensities on alpha' [rad/sqrt(s)]: baseline, light, moderate, severe.
#: At 0.01 the stationary alpha the noise drives has an RMS of 0.0046 rad, a third of
#: the elevator's response (0.014 rad).
LEVELS = (0.0, 0.003, 0.01, 0.03)
VARIANTS = {"linear": (short_period, SHORT_PERIOD_TRUE),
            "cubic": (short_period_cubic, SHORT_PERIOD_CUBIC_TRUE),
            "unstable": (short_period, SHORT_PERIOD_UNSTABLE_TRUE)}


@dataclass(frozen=True)
class Fit:
    """One estimate: parameters, their standard errors (the CRB), converged or not."""

    params: Mapping[str, float]
    se: Mapping[str, float]
    converged: bool


#: Keywords of lftid.estimate shared by the estimators (``--plain``: aids="none").
OPTIONS: dict[str, object] = {}


def output_error(model: Model, record: Record, guess: Mapping[str, float]) -> Fit:
    """Output error, ML weights (the noise covariance estimated), the initial state known."""
    res = estimate(model, record, dict(guess), x0=SHORT_PERIOD_X0, weights="ml", **OPTIONS)
    return Fit(res.params, res.standard_errors, res.converged)


#: The filter error method's guess of ``F_alpha`` [rad/sqrt(s)] at every level: not
#: the truth anywhere (at the baseline it must decay to 0).
F_GUESS = 0.005
#: The label of the estimated process-noise entry in the tables.
F_LABEL = "F[alpha]"
#: ``--gust``: F is one column on both states, guessed as ``F_GUESS [1, 1]'`` (only the
#: relative sign of its entries is assumed); the tables leave its entries out.
PROCESS_GUESS: dict[str, object] = {"process_noise": {"alpha": F_GUESS}}


def filter_error(model: Model, record: Record, guess: Mapping[str, float]) -> Fit:
    """The filter error method: the parameters and ``F_alpha``, ``R`` estimated, x0 known.

    ``F`` acts on ``alpha'`` alone, as in the data. An entry that the data do not
    support is set to 0 (its estimate is then 0 and it has no standard error).
    """
    res = estimate(model, record, dict(guess), x0=SHORT_PERIOD_X0, noise="process",
                   **PROCESS_GUESS, **OPTIONS)
    params = {**res.params, **res.process_noise}
    return Fit(params, res.standard_errors, res.converged)


def extended_filter_error(model: Model, record: Record, guess: Mapping[str, float]) -> Fit:
    """The filter error method with the extended Kalman filter (``gain="extended"``).

    As :func:`filter_error`, then the extended filter's likelihood from that
    estimate, with the measurement-noise variances estimated too.
    """
    res = estimate(model, record, dict(guess), x0=SHORT_PERIOD_X0, noise="process",
                   gain="extended", **PROCESS_GUESS, **OPTIONS)
    params = {**res.params, **res.process_noise}
    return Fit(params, res.standard_errors, res.converged)


def second_order_filter_error(model: Model, record: Record, guess: Mapping[str, float]
                              ) -> Fit:
    """:func:`extended_filter_error` with the second-order mean (``gain="second-order"``)."""
    res = estimate(model, record, dict(guess), x0=SHORT_PERIOD_X0, noise="process",
                   gain="second-order", **PROCESS_GUESS, **OPTIONS)
    params = {**res.params, **res.process_noise}
    return Fit(params, res.standard_errors, res.converged)


#: The estimators compared, by the name their columns carry.
ESTIMATORS: dict[str, Callable[[Model, Record, Mapping[str, float]], Fit]] = {
    "OE": output_error,
    "FEM": filter_error,
    "EKF": extended_filter_error,
    "EKF2": second_order_filter_error,
}


def records(variant: str, level: float, runs: int, seed: int = 2026, duration: float = 10.0,
            feedback: str = "measured", refine: int = 4, at_samples: str | None = None
            ) -> list[Record]:
    """``runs`` realizations of the variant's data with process noise ``level``.

    The unstable variant is flown in closed loop under a digital stability
    augmentation, its records holding the elevator the airframe saw
    (:func:`lftid.cases.short_period.short_period_records`; ``feedback``:
    the measured or, to show why that matters, the true state fed back).
    ``refine``: the stochastic RK4 steps per sample of the open-loop variants;
    ``at_samples``: their process noise added at the samples only, with the
    linear part's covariance (``"linear"``) or the local Jacobian's (``"local"``).
    """
    kw = dict(feedback=feedback) if variant == "unstable" else dict(
        refine=refine, noise_at_samples=at_samples)
    return short_period_records(runs, variant=variant, process_noise=level,
                                noise=SHORT_PERIOD_NOISE, seed=seed,
                                n_samples=round(50 * duration) + 1, duration=duration, **kw)


def gust_records(variant: str, level: float, runs: int, seed: int = 2026,
                 duration: float = 10.0, refine: int = 4) -> list[Record]:
    """The open-loop variants in a gust that acts through the aerodynamic angle.

    A white vertical gust of angle ``alpha_g`` (intensity ``level``
    [rad/sqrt(s)]) enters where ``alpha`` does in the aerodynamic terms,
    ``Za (alpha + alpha_g)`` and ``Ma (alpha + alpha_g)``: the process noise
    is one channel, ``F = level [Za, Ma]'``, on both states at once. The
    input, measurement noise and initial state are those of
    :func:`records`.
    """
    build, truth = VARIANTS[variant]
    n = round(50 * duration) + 1
    base = short_period_records(1, variant=variant, noise=None, n_samples=n,
                                duration=duration)[0]
    F = level * np.array([[truth["Za"]], [truth["Ma"]]])
    sims = simulate_realizations(build(), dict(truth), SHORT_PERIOD_X0,
                                 Record(base.t, base.u, inputs=["de"]), process_noise=F,
                                 measurement_noise=SHORT_PERIOD_NOISE, n_realizations=runs,
                                 seed=seed, refine=refine)
    return [sim.to_record() for sim in sims if sim.success]


def exact_records(level: float, runs: int, n_samples: int = 501, seed: int = 2026
                  ) -> list[Record]:
    """The open-loop linear plant sampled exactly: a cross-check of the simulator.

    ``x_{k+1} = Phi x_k + Gam u_k + w_k``, ``w_k ~ N(0, Qd)`` with ``Qd`` by Van
    Loan's integral and the elevator held over each sample (zero-order hold
    records): the discrete model the filter error method assumes, with no
    integration error in the data. ``n_samples`` at 50 Hz. (The unstable
    variant's records are made so already.)
    """
    tr = SHORT_PERIOD_TRUE
    A = np.array([[tr["Za"], 1.0], [tr["Ma"], tr["Mq"]]])
    B = np.array([tr["Zd"], tr["Md"]])
    Phi, Qd = sampled_system(A, np.diag([level, 0.0]), 0.02)
    Gam = np.linalg.solve(A, (Phi - np.eye(2)) @ B)
    t = 0.02 * np.arange(n_samples)
    u = short_period_input(t)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(runs):
        w = rng.multivariate_normal(np.zeros(2), Qd, size=n_samples)
        x, X = np.zeros(2), np.empty((n_samples, 2))
        for k in range(n_samples):
            X[k] = x
            x = Phi @ x + Gam * u[k] + w[k]
        y = X + rng.normal(0.0, SHORT_PERIOD_NOISE, size=(n_samples, 2))
        out.append(Record(t, u[:, None], y, inputs=["de"], outputs=["alpha", "q"],
                          interpolation="zoh"))
    return out


@dataclass(frozen=True)
class Stats:
    """Monte Carlo statistics of one estimator at one level, per parameter.

    ``bias``, ``sd`` and ``crb`` are nan for a parameter the estimator does
    not estimate; ``crb`` averages the standard errors where they exist.
    """

    n: int
    bias: np.ndarray
    sd: np.ndarray
    crb: np.ndarray

    @property
    def sem(self) -> np.ndarray:
        """Standard error of the mean estimate (of the bias): ``sd / sqrt(n)``."""
        return self.sd / np.sqrt(self.n)

    @property
    def ratio(self) -> np.ndarray:
        return self.sd / self.crb

    @property
    def rmse_ratio(self) -> np.ndarray:
        return np.sqrt(self.bias**2 + self.sd**2) / self.crb


def monte_carlo(fit: Callable[[Model, Record, Mapping[str, float]], Fit], model: Model,
                recs: list[Record], truth: Mapping[str, float],
                extra: Mapping[str, float]) -> Stats:
    """Estimate every record from the model's truth 5 % high; the statistics of the converged.

    ``extra`` holds the true values of unknowns beyond the model's parameters
    (``F_alpha``), reported where the estimator returns them. A run that
    raises counts as not converged.
    """
    names = [*truth, *extra]
    guess = {k: 1.05 * v for k, v in truth.items()}
    est, se = [], []
    for rec in recs:
        try:
            f = fit(model, rec, guess)
        except (ValueError, FloatingPointError, ArithmeticError, np.linalg.LinAlgError):
            continue
        if f.converged:
            est.append([f.params.get(k, np.nan) for k in names])
            se.append([f.se.get(k, np.nan) for k in names])
    est, se = np.array(est), np.array(se)
    if len(est) < 2:
        nan = np.full(len(names), np.nan)
        return Stats(len(est), nan, nan, nan)
    tv = np.array([{**truth, **extra}[k] for k in names])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-nan columns: not estimated
        crb = np.nanmean(se, axis=0)
    return Stats(len(est), est.mean(axis=0) - tv, est.std(axis=0, ddof=1), crb)


def main(runs: int = 100, variant: str = "linear", levels: tuple[float, ...] = LEVELS,
         estimators: tuple[str, ...] = ("OE", "FEM"), exact: int = 0,
         duration: float = 10.0, feedback: str = "measured", seed: int = 2026,
         refine: int = 4, at_samples: str | None = None, gust: bool = False) -> None:
    if exact and variant != "linear":
        raise ValueError("--exact samples the open-loop linear plant (the unstable variant's "
                         "records are sampled exactly already); use --variant linear")
    build, truth = VARIANTS[variant]
    model = build()
    names = [*truth] if gust else [*truth, F_LABEL]
    if gust:
        PROCESS_GUESS["process_noise"] = np.array([[F_GUESS, 0.0], [F_GUESS, 0.0]])
    data = f"sampled exactly, {exact} samples" if exact else f"{duration:g} s at 50 Hz"
    if variant == "unstable":
        data += f", digital loop, the {feedback} state fed back"
    elif not exact:
        data += f", {refine} simulation steps per sample"
        if at_samples:
            data += f", the process noise added at the samples ({at_samples} covariance)"
        if gust:
            data += (", the process noise a white gust angle through Za and Ma (F = level "
                     "[Za, Ma]'; FEM estimates F's column from [0.005, 0.005]')")
    if PROCESS_GUESS.get("noise_starts", 1) != 1:
        data += f", the filter error method from {PROCESS_GUESS['noise_starts']} guesses of F"
    say(f"Filter-error benchmark: short period ({variant}), {runs} realizations per level, "
        f"{data}, measurement noise {SHORT_PERIOD_NOISE}; guesses: the truth 5 % "
        f"high, FEM's F_alpha {F_GUESS:g}")
    say(machine_note())
    base: dict[str, Stats] = {}
    np.seterr(invalid="ignore", divide="ignore")  # 0/0 where an entry of F vanished
    for level in levels:
        t0 = time.process_time()
        recs = (exact_records(level, runs, exact, seed=seed) if exact else
                gust_records(variant, level, runs, seed, duration, refine) if gust else
                records(variant, level, runs, seed=seed, duration=duration, feedback=feedback,
                        refine=refine, at_samples=at_samples))
        t_sim = time.process_time() - t0
        stats = {}
        for name in estimators:
            t1 = time.process_time()
            stats[name] = monte_carlo(ESTIMATORS[name], model, recs, truth, {F_LABEL: level})
            say(f"\nF_alpha = {level:g} rad/sqrt(s): {name} converged on {stats[name].n}/"
                f"{len(recs)} finite realizations ({runs - len(recs)} diverged in "
                f"simulation); simulation {t_sim:.1f} s, estimation "
                f"{time.process_time() - t1:.1f} s CPU")
        if level == levels[0]:
            base = stats
        for name, s in stats.items():
            rows = []
            for i, k in enumerate(names):
                if np.isnan(s.bias[i]):
                    continue
                rel = s.ratio[i] / base[name].ratio[i] if name in base else float("nan")
                rows.append([k, {**truth, F_LABEL: level}[k], s.bias[i], s.sem[i],
                             s.bias[i] / s.sem[i], s.sd[i], s.crb[i], s.ratio[i],
                             s.rmse_ratio[i], rel])
            say(f"{name}, F_alpha = {level:g}, n = {s.n}:")
            say(table(rows, ["param", "truth", "bias", "sem", "bias/sem", "sd", "mean CRB",
                             "sd/CRB", "rmse/CRB", "sd/CRB vs F=0"]))
        if len(stats) > 1:
            a, b = list(stats)[:2]
            rows = [[k, stats[b].sd[i] / stats[a].sd[i], stats[b].crb[i] / stats[a].crb[i]]
                    for i, k in enumerate(truth)]
            say(f"{b} against {a}, F_alpha = {level:g}:")
            say(table(rows, ["param", f"sd {b}/{a}", f"mean CRB {b}/{a}"]))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--quick", action="store_true", help="20 realizations per level")
    ap.add_argument("--variant", choices=sorted(VARIANTS), default="linear")
    ap.add_argument("--plain", action="store_true",
                    help='the plain procedure (aids="none"): a failure is not retried')
    ap.add_argument("--levels", type=lambda s: tuple(float(v) for v in s.split(",")),
                    default=LEVELS, help="comma-separated F_alpha, the first the baseline")
    ap.add_argument("--estimators", type=lambda s: tuple(s.split(",")),
                    default=("OE", "FEM"), help="comma-separated, of " + ",".join(ESTIMATORS))
    ap.add_argument("--duration", type=float, default=10.0,
                    help="record length [s] at 50 Hz (default 10)")
    ap.add_argument("--exact", type=int, default=0, metavar="N_SAMPLES",
                    help="the linear plant sampled exactly (Van Loan, zero-order hold), "
                         "N_SAMPLES at 50 Hz, instead of the stochastic simulation")
    ap.add_argument("--feedback", choices=("measured", "true"), default="measured",
                    help="--variant unstable: its augmentation feeds back the measured "
                         "alpha, q (default) or the true state")
    ap.add_argument("--seed", type=int, default=2026,
                    help="seed of the realizations (default 2026: the numbers of the docs)")
    ap.add_argument("--refine", type=int, default=4,
                    help="stochastic RK4 steps per sample of the open-loop simulation "
                         "(default 4: the numbers of the docs)")
    ap.add_argument("--noise-at-samples", nargs="?", const="linear", default=None,
                    choices=("linear", "local"),
                    help="open-loop variants: the process noise added at the samples only "
                         "(x_{k+1} = the noise-free motion over the interval + w_k), not "
                         "white within each interval; w_k's covariance that of the linear "
                         "part (default) or of the Jacobian at x_k ('local')")
    ap.add_argument("--noise-starts", type=int, default=1, metavar="N",
                    help="the filter error method from N guesses of F (noise_starts; "
                         "default 1)")
    ap.add_argument("--gust", action="store_true",
                    help="open-loop variants: the process noise a white gust angle entering "
                         "through Za and Ma (one channel on both states), F's column "
                         "estimated")
    args = ap.parse_args()
    if args.gust and (args.variant == "unstable" or args.exact or args.noise_at_samples):
        ap.error("--gust applies to the open-loop simulation (not --exact, "
                 "--noise-at-samples or the unstable variant)")
    if args.refine < 1 or (args.refine != 4 and args.variant == "unstable"):
        ap.error("--refine must be a positive integer and applies to the open-loop variants "
                 "(the unstable one is sampled exactly)")
    if args.noise_at_samples and (args.variant == "unstable" or args.exact):
        ap.error("--noise-at-samples applies to the open-loop simulation (not --exact, not "
                 "the unstable variant)")
    if args.exact and args.variant != "linear":
        ap.error("--exact samples the open-loop linear plant (the unstable variant's records "
                 "are sampled exactly already); use --variant linear")
    if args.plain:
        OPTIONS["aids"] = "none"
    if args.noise_starts != 1:
        PROCESS_GUESS["noise_starts"] = args.noise_starts
    main(20 if args.quick else args.runs, args.variant, args.levels, args.estimators, args.exact,
         args.duration, args.feedback, args.seed, args.refine, args.noise_at_samples,
         args.gust)
