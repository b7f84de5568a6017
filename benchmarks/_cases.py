"""Test cases shared by the benchmarks (private helper, not part of the package).

* :func:`ase38`: a synthetic 38-state aeroservoelastic LFT built to resemble
  the paper's generic UAV (MATH.md section 7): 14 lightly damped modes from
  about 1 Hz to 200 Hz (rigid heave and pitch made stiff by the aerodynamics),
  7 aerodynamic lag states, a third-order actuator, one output (pitch rate),
  a cubic hinge damper ``q = be p^3`` on the aileron hinge rate, and the
  parameters ``th1``, ``th2`` (the stiffness diagonal of the two modes of the
  flutter pair, the paper's ``A(22, 8)`` and ``A(23, 9)``) and ``be``. Used
  when :mod:`lftid.cases.generic_uav` does not exist yet.
* :func:`cubic_case`, :func:`hfb320_case`: the package's own benchmarks.

Each case is a :class:`Case`: model, record, truth, guesses, initial state and
the initial states to estimate.
"""

from __future__ import annotations

import functools
import os
import sys
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lftid import AffineMatrix, Cubic, LFTModel, Record, simulate

OUT = Path(__file__).resolve().parent / "out"


def out_dir() -> Path:
    """``benchmarks/out``, made on first use with a .gitignore that keeps it out of git."""
    OUT.mkdir(exist_ok=True)
    (OUT / ".gitignore").write_text("*\n")
    return OUT


@dataclass
class Case:
    """One identification problem."""

    name: str
    model: object
    record: Record
    true: dict[str, float]
    guess: dict[str, float]
    x0: np.ndarray
    estimate_x0: list[str] | str = "none"
    free: list[str] | None = None
    options: dict = field(default_factory=dict)


# -- the synthetic aeroservoelastic model ---------------------------------------------------

ASE_TRUE = {"th1": -(2 * np.pi * 36.0) ** 2, "th2": -(2 * np.pi * 39.0) ** 2, "be": 10.0}
#: 20% off in the stiffnesses, 60% in the damper, the spread of the paper's Table 4.
ASE_GUESS = {"th1": 0.9 * ASE_TRUE["th1"], "th2": 1.1 * ASE_TRUE["th2"], "be": 16.0}


def ase_model(n_modes: int = 14, n_lags: int = 7, seed: int = 3) -> LFTModel:
    """A synthetic aeroservoelastic LFT with ``2 n_modes + n_lags + 3`` states.

    The default is 38 states. Modes 7 and 8 (0-based) are the aileron and
    wing-bending modes of the flutter pair; their stiffness diagonal entries
    are ``th1`` and ``th2``. Other sizes (for the scaling benchmark) keep the
    same layout with fewer or more modes.
    """
    rng = np.random.default_rng(seed)
    nm, nl = n_modes, n_lags
    n = 2 * nm + nl + 3
    hz = np.concatenate([[1.2, 2.0, 7.0, 12.0, 18.0, 25.0, 31.0, 36.0, 39.0],
                         np.geomspace(55.0, 200.0, max(nm - 9, 0))])[:nm]
    if nm > hz.size:  # more modes than the table: spread them up to 400 Hz
        hz = np.concatenate([hz, np.geomspace(220.0, 400.0, nm - hz.size)])
    om = 2 * np.pi * hz
    zeta = np.full(nm, 0.005)  # structural damping g = 0.01
    zeta[:2] = 0.3  # the rigid modes, made stiff and damped by the aerodynamics
    iv = slice(nm, 2 * nm)  # modal velocities
    il = slice(2 * nm, 2 * nm + nl)  # lag states
    ia = 2 * nm + nl  # actuator: delta, delta', delta''
    A = np.zeros((n, n))
    A[:nm, iv] = np.eye(nm)
    # Weak, mostly local aerodynamic coupling, scaled by the modes' frequencies.
    scale = np.sqrt(np.outer(om, om))
    Q0 = 0.002 * rng.standard_normal((nm, nm)) * scale ** 2 / (1.0 + np.abs(
        np.subtract.outer(np.arange(nm), np.arange(nm))))
    Q1 = 0.001 * rng.standard_normal((nm, nm)) * scale
    A[iv, :nm] = -np.diag(om ** 2) + Q0
    A[iv, iv] = -np.diag(2 * zeta * om) + Q1
    # The flutter pair couples more strongly.
    A[nm + 7, 8] += 0.05 * om[7] * om[8]
    A[nm + 8, 7] -= 0.05 * om[7] * om[8]
    gam = 164.0 * np.geomspace(0.1, 3.0, nl)  # lag roots 2V/c b_i at 45 m/s
    A[il, il] = -np.diag(gam)
    A[il, iv] = 0.5 * rng.standard_normal((nl, nm))
    A[iv, il] = 0.02 * rng.standard_normal((nm, nl)) * om[:, None]
    # Third-order actuator (s + p1)(s^2 + 2 z w s + w^2), unit static gain.
    p1, wa, za = 2 * np.pi * 50.0, 2 * np.pi * 60.0, 0.6
    a0, a1, a2 = p1 * wa ** 2, wa ** 2 + 2 * za * wa * p1, p1 + 2 * za * wa
    A[ia, ia + 1] = A[ia + 1, ia + 2] = 1.0
    A[ia + 2, ia:ia + 3] = [-a0, -a1, -a2]
    B1 = np.zeros((n, 1))
    B1[ia + 2, 0] = a0
    # The actuator drives the aileron mode through the hinge spring.
    hinge = np.zeros(nm)
    hinge[min(7, nm - 1)] = 1.0
    hinge += 0.05 * rng.standard_normal(nm)
    A[iv, ia] = 0.5 * om[min(7, nm - 1)] ** 2 * hinge
    # Cubic hinge damper on the relative hinge rotation rate.
    C2 = np.zeros((1, n))
    C2[0, iv] = hinge
    C2[0, ia + 1] = -1.0
    B2 = np.zeros((n, 1))
    B2[iv, 0] = -2e-3 * hinge
    C1 = np.zeros((1, n))
    C1[0, iv] = 0.02 * rng.standard_normal(nm)
    C1[0, nm + 1] = 1.0  # pitch
    C1[0, nm + min(7, nm - 1)] = 0.2
    C1[0, nm + min(8, nm - 1)] = 0.2
    k1, k2 = min(7, nm - 1), min(8, nm - 1)
    Amat = AffineMatrix.with_elements(A, {"th1": (nm + k1, k1), "th2": (nm + k2, k2)}, name="A")
    states = ([f"eta{i + 1}" for i in range(nm)] + [f"deta{i + 1}" for i in range(nm)]
              + [f"lag{i + 1}" for i in range(nl)] + ["delta", "ddelta", "dddelta"])
    return LFTModel(Amat, B1=B1, B2=B2, C1=C1, C2=C2, nonlinearity=Cubic("be"),
                    states=states, inputs=["delta_c"], outputs=["q_pitch"],
                    name=f"synthetic ASE ({n} states)")


def ase_x0(model: LFTModel) -> np.ndarray:
    """A start on the flutter pair, as the paper's ``x0 = 0.02 x(0.01)`` puts it."""
    n = model.n_states
    nm = (n - 3 - 7) // 2 if n >= 38 else (n - 3) // 3
    x0 = np.zeros(n)
    names = model.state_names
    for name, val in (("deta8", 20.0), ("deta9", -8.0), ("eta8", 0.02), ("deta2", 0.5)):
        if name in names:
            x0[names.index(name)] = val
    del nm
    return x0


def ase_case(n_samples: int = 101, duration: float | None = None, n_modes: int = 14,
             n_lags: int = 7, n_free_x0: int = 0, noise: float = 0.0) -> Case:
    """The synthetic ASE model on ``n_samples`` samples 0.5 ms apart.

    The short record is the paper's: an actuator step of 0.1 rad over 0.05 s.
    Longer records get a multisine command so that the response stays
    excited (and bounded) over many seconds. ``n_free_x0`` initial states
    (the modal velocities with the largest initial values first) are estimated.
    """
    model = ase_model(n_modes, n_lags)
    dt = 5e-4
    duration = duration or dt * (n_samples - 1)
    t = np.linspace(0.0, duration, n_samples)
    if n_samples <= 201:
        u = np.full(n_samples, 0.1)
    else:
        f = np.array([3.0, 11.0, 23.0, 37.0])
        u = 0.03 * np.sin(2 * np.pi * np.outer(t, f) + np.arange(4)).sum(axis=1)
    rec = Record(t, u, inputs=["delta_c"], name=f"ase-{n_samples}")
    x0 = ase_x0(model)
    # Short records from the high-accuracy integrator, independent of the
    # estimator's grid; a long one from a fine RK4 grid (it only times steps).
    sim = simulate(model, ASE_TRUE, x0, rec) if n_samples <= 201 else \
        simulate(model, ASE_TRUE, x0, rec, integrator="RK4", refine=8)
    if not sim.success:
        raise RuntimeError(f"the synthetic ASE record failed: {sim.message}")
    rec = sim.to_record(noise=noise or None, seed=1)
    order = np.argsort(-np.abs(x0) - 1e-9 * np.arange(x0.size))
    free_x0 = [model.state_names[i] for i in order[:n_free_x0]]
    return Case(f"ASE {model.n_states} states, {n_samples} samples", model, rec, dict(ASE_TRUE),
                dict(ASE_GUESS), x0, free_x0 if n_free_x0 else "none")


@functools.lru_cache(maxsize=1)
def _generic_uav():
    """The generic UAV (seconds to build: strip theory, RFA), once per process; None if absent."""
    try:
        from lftid.cases.generic_uav import generic_uav
    except ImportError:
        return None
    return generic_uav()


def generic_uav_available() -> bool:
    return _generic_uav() is not None


def uav_case(n_samples: int = 101, n_free_x0: int = 0) -> Case:
    """The generic UAV (:mod:`lftid.cases.generic_uav`) on the paper's data protocol.

    An actuator step of 0.1 rad from ``x0 = 0.02 x(0.01)`` (``x`` the step
    response from rest), sampled every 0.5 ms: the paper's 0-0.05 s
    fragment for 101 samples; longer records run into the limit cycle. The
    initial state is known unless ``n_free_x0`` states are estimated (the
    largest initial values first). Guesses ``th = 1.2 th_true``,
    ``be = 2 be_true``. Falls back to :func:`ase_case` while the generic UAV
    does not exist.
    """
    uav = _generic_uav()
    if uav is None:
        return ase_case(n_samples, n_free_x0=n_free_x0)
    model, true = uav.lft, dict(uav.true_parameters)
    step = model.input_names[0]
    t01 = np.linspace(0.0, 0.01, 21)
    x001 = simulate(model, true, None, Record(t01, np.full(21, 0.1), inputs=[step])).x[-1]
    x0 = 0.02 * x001
    t = np.linspace(0.0, 5e-4 * (n_samples - 1), n_samples)
    rec = Record(t, np.full(n_samples, 0.1), inputs=[step], name=f"uav-{n_samples}")
    sim = simulate(model, true, x0, rec) if n_samples <= 201 else \
        simulate(model, true, x0, rec, integrator="RK4", refine=8)
    if not sim.success:
        raise RuntimeError(f"the generic UAV record failed: {sim.message}")
    order = np.argsort(-np.abs(x0) - 1e-9 * np.arange(x0.size))
    free_x0 = [model.state_names[i] for i in order[:n_free_x0]]
    # The paper's Table 2 guesses (1.5 th, 2 be) lead every method, lftid's and
    # least_squares', elsewhere with x0 known; 1.2 th keeps the nominal run
    # one that all of them solve. The guess grids go further.
    guess = {"th1": 1.2 * true["th1"], "th2": 1.2 * true["th2"], "be": 2.0 * true["be"]}
    return Case(f"generic UAV, {n_samples} samples", model, sim.to_record(), true, guess, x0,
                free_x0 if n_free_x0 else "none")


# -- the package's benchmarks ---------------------------------------------------------------


def cubic_case(smooth_input: bool = False) -> Case:
    """The package's cubic damper; ``smooth_input``: ``F = 2 sin(1.3 t)`` as a function.

    With sampled inputs (the package's record) an adaptive integrator sees a
    kink at every sample; the smooth variant is the fair one for the
    solve_ivp baselines.
    """
    from lftid.cases.cubic_damper import (
        CUBIC_DAMPER_GUESS,
        CUBIC_DAMPER_TRUE,
        CUBIC_DAMPER_X0,
        cubic_damper,
        cubic_damper_record,
    )
    model = cubic_damper()
    if smooth_input:
        t = np.linspace(0.0, 10.0, 201)
        rec = Record(t, lambda tq: 2.0 * np.sin(1.3 * tq)[:, None], inputs=["F"], n_inputs=1,
                     name="cubic damper")
        rec = simulate(model, CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, rec).to_record()
    else:
        rec = cubic_damper_record()
    return Case("cubic damper", model, rec, dict(CUBIC_DAMPER_TRUE),
                dict(CUBIC_DAMPER_GUESS), model.state_vector(CUBIC_DAMPER_X0))


def hfb320_case() -> Case:
    from lftid.cases.hfb320 import (
        HFB320_START,
        HFB320_X0,
        hfb320_model,
        load_hfb320,
    )
    d = load_hfb320()
    model = hfb320_model()
    rec = Record(d["t"], d["u"], d["y"], inputs=d["input_names"], outputs=d["output_names"],
                 name="hfb320")
    return Case("HFB-320", model, rec, dict(HFB320_START), dict(HFB320_START),
                model.state_vector(HFB320_X0), )


# -- measuring ------------------------------------------------------------------------------


def best_time(fn: Callable[[], object], repeat: int = 3, min_time: float = 0.0) -> float:
    """Best CPU time of ``repeat`` calls [s] (more calls while under ``min_time``).

    CPU time of this process (``time.process_time``), not wall time: the
    machines are shared, and another job's load would otherwise show as
    ours. The code measured is single-threaded (OPENBLAS_NUM_THREADS=1), so
    on an idle machine the two agree.
    """
    best, total, k = np.inf, 0.0, 0
    while k < repeat or total < min_time:
        t0 = time.process_time()
        fn()
        dt = time.process_time() - t0
        best, total, k = min(best, dt), total + dt, k + 1
    return best


def machine_note() -> str:
    """Load average and BLAS threads, printed at the top of every benchmark."""
    try:
        load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        load = "?"
    return (f"{os.cpu_count()} CPUs, load average {load}, "
            f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; times are CPU "
            "times of this process")


def peak_memory(fn: Callable[[], object]) -> float:
    """Peak memory traced by tracemalloc during one call [MiB] (numpy arrays included)."""
    tracemalloc.start()
    try:
        fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / 2 ** 20


def table(rows: list[list[object]], header: list[str]) -> str:
    """A plain-text table, numbers to 3-4 significant digits."""
    def fmt(v: object) -> str:
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
        return str(v)
    cells = [[fmt(v) for v in r] for r in [header, *rows]]
    width = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, width, strict=True)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in width))
    return "\n".join(lines)


def say(*args: object) -> None:
    print(*args, flush=True)
    sys.stdout.flush()
