"""The paper's numerical study (section VI) on our generic UAV: ``lftid demo``.

:func:`run_study` repeats the protocol of the paper's section VI (MATH.md
section 7) on :func:`lftid.cases.generic_uav.generic_uav` and writes a
report folder (``report.md`` with tables and PNG figures, ``results.json``):

1. responses (the paper's Figs. 4-6): pitch rate for several linear hinge
   damping coefficients, and the pitch rate and aileron rotation of the
   nonlinear (cubic) plant, which settle into a limit cycle;
2. the data (Figs. 7-8): the 0-0.05 s fragment, 101 samples, of the response
   to an actuator step of 0.1 rad from ``x0 = 0.02 x(0.01)``, ``x(t)`` the
   step response from rest;
3. Table 2: sup norms of the output sensitivities ``dy/dz0`` at the initial
   guesses (``th = 1.5 th_true``, ``be0 = 2 be_true``, ``x0 = 0``);
4. Table 3: the three sets of estimated initial conditions (none; the six
   modal states with the largest sup norms; those without the 2nd and 3rd
   of them, as the paper drops its 2nd and 3rd) and the ``"auto"`` choice;
5. Table 4: steps to convergence of QL2, tangent hyperbolas and Kogan over
   guesses of ``be`` (the paper's grid and a finer one) at
   ``th = 1.5 th_true`` and initial-condition set 3; maps of the outcome over
   a two-dimensional grid of guesses; the same with the globalization aids
   of :mod:`lftid.estimation.globalization`;
   the aids again with the data's initial state given and none estimated
   (``known_x0``): on our data IC set 3 has a solution that fits better
   than the one near the truth, so the globalization target ("reaches the truth")
   is judged where the truth is the least-squares solution;
6. Figs. 9-10: iteration histories;
7. the paper's Table 4 beside ours, and whether its conclusions hold here,
   computed from the measured numbers.

Every sweep writes its finished runs to ``out/sweeps/`` as they complete;
``run_study(..., resume=True)`` (``lftid demo --resume``) reads them back
after an interruption instead of running them again.

Outcome of a run. The "correct solution" of an initial-condition set is the
estimate reached from the true parameters (a tight Kogan run): with some
initial states fixed at zero it differs a little from the truth, as in the
paper's Table 3. A run *converged to the truth* when it converged within
``truth_rtol`` (relative, every parameter) of it; *converged elsewhere*
when it converged to anything else (those solutions are listed with their
``J/N``); otherwise it *diverged* (any other status: diverged, step limit,
stalled, singular, failed).

The two-dimensional map varies ``th1`` and ``th2`` by one common factor
(the paper's guess is ``th0 = 1.5 th_true``, one factor on the vector)
against ``be``, both log-spaced; its default range, 0.3x-3x for ``th`` and
0.3x-5x for ``be``, holds the globalization target's 0.3x-3x and the paper's be grid.

The many independent estimations run on Dask through
:func:`lftid.analysis.sweep.sweep`, on a small local cluster (two worker
processes by default: the engine is bound by the interpreter lock, so
threads would not run in parallel).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import math
import os
import shutil
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from lftid.analysis.identifiability import sensitivity
from lftid.analysis.sweep import ConvergenceMap, SweepTask, kept_environment, sweep
from lftid.cases.generic_uav import (
    PAPER_MODE_NAMES,
    UAV_BE_TRUE,
    GenericUAV,
    generic_uav,
    uav_flutter,
    uav_hinge_lock,
    uav_lock_number,
    uav_mode_table,
)
from lftid.estimation import estimate
from lftid.estimation.globalization import Continuation, observed_states
from lftid.estimation.result import Estimate
from lftid.io.atomic import atomic_write_text
from lftid.io.jsonable import to_jsonable
from lftid.record import Record
from lftid.report.plots import plot_convergence_map, plot_sensitivity, save_png
from lftid.simulate import simulate
from lftid.status import Status

__all__ = [
    "AIDS",
    "FINE_CONTINUATION",
    "METHODS",
    "PAPER_BE_UNIT",
    "PAPER_FLUTTER",
    "PAPER_MEAN_SQUARE",
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "StudySettings",
    "classify",
    "run_study",
]

#: The three procedures the paper compares, in its order.
METHODS: tuple[str, ...] = ("ql2", "tangent-hyperbolas", "kogan")
_SHORT = {"ql2": "QL2", "tangent-hyperbolas": "TH", "kogan": "Kogan"}

#: Windows of the "fine continuation" aid, fractions of the 0.05 s record.
#: A window before the last only has to bring the guesses near the next
#: window's solution: 20 steps at most.
FINE_CONTINUATION = Continuation((0.1, 0.2, 0.35, 0.5, 0.75, 1.0), max_steps=20)

#: Bounds of the "+bounds" aids on ``be`` [N m s^3]: the hinge damping must
#: dissipate (be > 0), and an upper limit of 6 be_true keeps the cubic damper's
#: stiffness within the fixed grid's reach.
BE_BOUNDS: tuple[float, float] = (1e-4 * UAV_BE_TRUE, 6.0 * UAV_BE_TRUE)

#: The paper's be [N m s^3 as printed] per our be [N m s^3]: the paper's
#: be = 10 read in NASTRAN's mm-tonne-s units is 10 N mm s^3 = 0.01 N m s^3
#: (docs/generic_uav.md, "The hinge damper"). Tables print be in both.
PAPER_BE_UNIT = 1000.0

#: Globalization aids as keyword arguments of :func:`lftid.estimate`.
AIDS: dict[str, Callable[[], dict[str, Any]]] = {
    "plain": dict,
    "backtracking": lambda: {"damping": True},
    "LM": lambda: {"levenberg_marquardt": True},
    "backtracking+LM": lambda: {"damping": True, "levenberg_marquardt": True},
    # the hinge damping must dissipate (be > 0), and an
    # upper limit keeps the cubic damper's stiffness within the fixed grid's reach
    "backtracking+LM+bounds": lambda: {"damping": True, "levenberg_marquardt": True,
                                       "bounds": {"be": BE_BOUNDS}},
    "continuation": lambda: {"continuation": Continuation()},
    "continuation+backtracking+LM+bounds": lambda: {
        "continuation": Continuation(), "damping": True, "levenberg_marquardt": True,
        "bounds": {"be": BE_BOUNDS}},
    # a first window of 5 ms: the phase error that wrong stiffnesses th build up
    # in the 36 Hz flutter modes stays under a quarter cycle there even at 3x th
    "fine continuation+backtracking+LM+bounds": lambda: {
        "continuation": FINE_CONTINUATION, "damping": True, "levenberg_marquardt": True,
        "bounds": {"be": BE_BOUNDS}},
    "segments(4)": lambda: {"segments": 4},
}

#: Integrator of the limit-cycle simulations (``simulate(method=...)``), on a
#: 2000 Hz grid.
LCO_INTEGRATOR = "RK4"

#: The paper's Table 1: the names of its 14 modes.
PAPER_TABLE1: tuple[str, ...] = PAPER_MODE_NAMES

#: The paper's open-loop flutter point (Mach 0).
PAPER_FLUTTER: dict[str, float] = {"speed": 39.8, "frequency_hz": 37.6}

#: The paper's mean square of the measured pitch rate [s^-2].
PAPER_MEAN_SQUARE = 7.4838e-3

#: The paper's Table 2: (component, sup norm), ranked. The symbols of
#: components 39-41 are lost in the text extraction of the paper; they are
#: read here from their printed subscripts (39 ``be``, 40 ``th1``, 41 ``th2``).
PAPER_TABLE2: tuple[tuple[str, float], ...] = (
    ("xi14", 3.64e1), ("xi12", 2.04e1), ("xi13", 1.31e1), ("xi10", 8.78), ("xi9", 8.31),
    ("xi8", 7.42), ("xa5", 5.74), ("xa4", 5.38), ("xi11", 3.86), ("xi7", 2.64), ("xi6", 2.30),
    ("dc", 1.99), ("xa2", 1.30), ("xa3", 1.18), ("xa7", 6.85e-1), ("xi5", 6.52e-1),
    ("xa1", 5.61e-1), ("xa6", 5.52e-1), ("xid14", 1.09e-1), ("be", 9.20e-2), ("xi4", 7.58e-2),
    ("xid2", 7.03e-2), ("xi2", 6.86e-2), ("xid12", 6.38e-2), ("xid13", 3.65e-2),
    ("xi3", 3.23e-2), ("xid10", 3.14e-2), ("xid9", 2.74e-2), ("xid6", 2.46e-2),
    ("xid8", 2.33e-2), ("dcd", 2.32e-2), ("xid7", 1.96e-2), ("th1", 1.47e-2),
    ("xid11", 1.26e-2), ("xid5", 7.60e-3), ("th2", 3.85e-3), ("xid3", 2.79e-3),
    ("xid1", 1.56e-3), ("xid4", 7.76e-4), ("dcdd", 6.65e-5), ("xi1", 0.0),
)

#: The paper's Table 3 (MATH.md section 7): set -> (states, th1, th2, be, J/N, Rcond).
PAPER_TABLE3: dict[str, dict[str, Any]] = {
    "1": {"states": [], "th1": -3.4467e4, "th2": -5.5484e4, "be": 9.3846, "J/N": 1.4295e-6,
          "rcond": 4.9758e-3},
    "2": {"states": ["xi14", "xi12", "xi13", "xi10", "xi9", "xi8"], "th1": -3.4437e4,
          "th2": -5.6075e4, "be": 9.9442, "J/N": 2.0426e-7, "rcond": 1.5652e-10},
    "3": {"states": ["xi14", "xi10", "xi9", "xi8"], "th1": -3.4668e4, "th2": -5.4130e4,
          "be": 9.9451, "J/N": 2.3535e-7, "rcond": 6.3137e-10},
}

#: The paper's Table 4: steps to convergence (IC set 3, th = 1.5 th_true) for
#: be0 = 5, 20, 25, ..., 50 (true be = 10): "D" diverged, "*" converged to
#: the other solution th = (-3.768e4, -4.586e4), be = 20.75, J/N = 3.0838e-6.
PAPER_TABLE4: dict[str, Any] = {
    "be0": (5.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0),
    "be_true": 10.0,
    "ql2": ("D", "10", "9", "17*", "15*", "18*", "D", "D"),
    "tangent-hyperbolas": ("D", "9", "9", "6", "9", "16*", "12*", "10*"),
    "kogan": ("D", "6", "7", "7", "8", "8", "18*", "14*"),
    "other_solution": {"th1": -3.768e4, "th2": -4.586e4, "be": 20.75, "J/N": 3.0838e-6},
}



# ---------------------------------------------------------------------------------------
# settings


def _factors(start: float, stop: float, step: float) -> tuple[float, ...]:
    n = round((stop - start) / step) + 1
    return tuple(round(start + i * step, 10) for i in range(n))


@dataclass(frozen=True)
class StudySettings:
    """Grid sizes and options of the study.

    Guesses are multiples of the true values: ``th`` factors scale both
    ``th1`` and ``th2``; ``be`` factors multiply the true ``be``.

    Attributes
    ----------
    th_factor : float
        The ``th`` guess of Tables 2-4 (the paper: 1.5).
    be_paper : tuple of float
        The paper's be grid, 5, 20, 25, ..., 50 with a true be of 10.
    be_line : tuple of float
        The finer be grid of Table 4 and of the aid comparison (contains
        ``be_paper``); the paper's range and the target's, 0.5x to 5x.
    be_table2 : float
        ``be0`` of Table 2 and of Table 3's Rcond (the paper: 20 = 2x).
    th_extra : float or None
        A second ``th`` factor for Table 4, inside our model's convergence
        region (see the 2-D map), so that the be axis also shows something
        where the paper's 1.5 gives only divergence; None: not run.
    map_size : int
        Points per axis of the 2-D map.
    map_th, map_be : (float, float)
        Ranges of the map's factors (log-spaced).
    aids : tuple of str
        Keys of :data:`AIDS` compared with the plain procedures in the
        paper's protocol (IC set 3 from x0 = 0).
    known_x0_aids : tuple of str
        The same with the data's initial state known; that protocol runs on
        the be line and the coarse map only.
    aid_map_stride : int
        Every aid runs on every ``aid_map_stride``-th point of each map axis
        (the coarse map); the plain procedures and the best aid on all of
        them.
    known_x0 : bool
        Also compare the aids with the data's initial state given (none
        estimated): the protocol where the truth is the least-squares
        solution, on which the globalization target is judged besides IC set 3.
    max_steps, tol : int, float
        Of every estimation (the paper's stopping rule: ``tol = 1e-3``).
    truth_rtol : float
        "Converged to the truth": every parameter within this relative
        distance of the correct solution.
    response_duration, lco_duration : float
        Lengths of the linear (Fig. 4) and nonlinear (Figs. 5-6) responses [s].
    lco_be_factors : tuple of float
        Multiples of the true ``be`` at which the limit cycle is measured
        (must contain 1).
    """

    th_factor: float = 1.5
    be_paper: tuple[float, ...] = (0.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    be_line: tuple[float, ...] = _factors(0.5, 5.0, 0.25)
    be_table2: float = 2.0
    th_extra: float | None = 1.1
    map_size: int = 15
    map_th: tuple[float, float] = (0.3, 3.0)
    map_be: tuple[float, float] = (0.3, 5.0)
    aids: tuple[str, ...] = ("backtracking+LM", "backtracking+LM+bounds", "continuation",
                             "continuation+backtracking+LM+bounds")
    known_x0_aids: tuple[str, ...] = ("fine continuation+backtracking+LM+bounds",)
    aid_map_stride: int = 2
    known_x0: bool = True
    max_steps: int = 50
    tol: float = 1e-3
    truth_rtol: float = 1e-2
    response_duration: float = 1.0
    lco_duration: float = 3.0
    lco_be_factors: tuple[float, ...] = (0.5, 1.0, 2.0, 5.0)

    def __post_init__(self) -> None:
        missing = [b for b in self.be_paper if not any(math.isclose(b, v) for v in self.be_line)]
        if missing:
            raise ValueError(f"`be_line` must contain `be_paper`; missing {missing}.")
        unknown = [a for a in (*self.aids, *self.known_x0_aids) if a not in AIDS or a == "plain"]
        if unknown:
            raise ValueError(f"unknown `aids` {unknown}; choose from {list(AIDS)[1:]}.")
        if self.map_size < 2:
            raise ValueError(f"`map_size` must be >= 2, got {self.map_size}.")
        if not any(math.isclose(f, 1.0) for f in self.lco_be_factors):
            raise ValueError(f"`lco_be_factors` must contain 1; got {self.lco_be_factors}.")
        if self.aid_map_stride < 1:
            raise ValueError(f"`aid_map_stride` must be >= 1, got {self.aid_map_stride}.")

    @classmethod
    def quick(cls) -> StudySettings:
        """A much smaller study (tests): the paper's grid only, a 3 x 3 map, one aid."""
        return cls(be_line=cls.be_paper, th_extra=None, map_size=3, aids=("LM",),
                   known_x0_aids=("LM",),
                   response_duration=0.2, lco_duration=0.4, lco_be_factors=(1.0, 4.0))

    @property
    def map_th_factors(self) -> np.ndarray:
        return np.geomspace(*self.map_th, self.map_size)

    @property
    def map_be_factors(self) -> np.ndarray:
        return np.geomspace(*self.map_be, self.map_size)

    def on_coarse_map(self, th: float, be: float) -> bool:
        """Whether a map point is one of the coarse map's (where every aid runs)."""
        k = self.aid_map_stride
        return (any(math.isclose(th, v) for v in self.map_th_factors[::k])
                and any(math.isclose(be, v) for v in self.map_be_factors[::k]))


# ---------------------------------------------------------------------------------------
# outcome of a run


def classify(run: Mapping[str, Any], correct: Mapping[str, float], rtol: float) -> str:
    """``"truth"``, ``"elsewhere"`` or ``"diverged"`` for one sweep run.

    Parameters
    ----------
    run : mapping
        A run of :func:`lftid.analysis.sweep.sweep` (``converged``, ``estimate``).
    correct : mapping of str to float
        The correct solution (the estimate reached from the true parameters).
    rtol : float
        Largest relative distance, per parameter, of a run "at the truth".
    """
    est = run.get("estimate")
    if not run.get("converged") or not est:
        return "diverged"
    p = est["params"]
    if all(k in p and abs(p[k] - v) <= rtol * abs(v) for k, v in correct.items()):
        return "truth"
    return "elsewhere"


@dataclass
class _Outcome:
    """What the study keeps of one run."""

    grid: str
    aid: str
    method: str
    th: float
    be: float
    status: str
    outcome: str
    steps: int
    cost: float
    params: dict[str, float]
    n_simulations: int
    wall_time: float
    iterations: int = 0
    other: str = ""
    same_as_plain: bool | None = None
    plain_outcome: str = ""

    def cell(self, mark_letters: bool) -> str:
        """Table text: steps, steps with ``*`` (elsewhere), or a letter for the status."""
        if self.outcome == "truth":
            return str(self.steps)
        if self.outcome == "elsewhere":
            return f"{self.steps}*" + (self.other if mark_letters else "")
        return Status.letter_of(self.status)


# ---------------------------------------------------------------------------------------
# the scheduler


@contextlib.contextmanager
def _cluster(workers: int | None, notes: list[str]) -> Iterator[Any]:
    """A small local Dask cluster for the sweeps (``workers=0``: a plain loop)."""
    if workers == 0:
        yield "serial"
        return
    n = workers or min(2, os.cpu_count() or 1)
    from distributed import Client, LocalCluster

    # A free port for the dashboard (None would mean the default, maybe taken).
    kw: dict[str, Any] = dict(dashboard_address=":0", silence_logs=logging.ERROR)
    cluster = None
    with kept_environment():
        # Runs that diverge overflow on purpose; the outcome is their status, so
        # the workers' RuntimeWarnings are noise. Spawned workers read the filter
        # from the environment when they start.
        os.environ["PYTHONWARNINGS"] = "ignore::RuntimeWarning"
        if n > 1:
            try:
                cluster = LocalCluster(processes=True, n_workers=n, threads_per_worker=1, **kw)
            except Exception as exc:  # no subprocesses here: threads still work
                notes.append(f"worker processes could not start ({type(exc).__name__}); "
                             "the sweeps ran on threads of this process")
        if cluster is None:
            cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=n, **kw)
    with cluster, Client(cluster) as client:
        yield client


# ---------------------------------------------------------------------------------------
# the study


@dataclass
class _Study:
    """State shared by the stages of the study."""

    out: Path
    settings: StudySettings
    quiet: bool
    resume: bool = False
    reused: int = 0
    uav: GenericUAV = field(init=False)
    truth: dict[str, float] = field(init=False)
    record: Record = field(init=False)
    x0_true: np.ndarray = field(init=False)
    results: dict[str, Any] = field(default_factory=dict)
    md: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)

    # -- helpers ------------------------------------------------------------------

    @property
    def sweeps(self) -> Path:
        """Where the sweeps keep their finished runs until the study ends."""
        return self.out / "sweeps"

    def say(self, text: str = "") -> None:
        if not self.quiet:
            print(text, flush=True)

    def figure(self, fig: Figure, name: str) -> str:
        save_png(fig, self.out / name)
        self.figures.append(name)
        return name

    def guess(self, th: float, be: float) -> dict[str, float]:
        t = self.truth
        return {"th1": th * t["th1"], "th2": th * t["th2"], "be": be * t["be"]}

    def options(self, states: Sequence[str], method: str, aid: str = "plain",
                x0: np.ndarray | None = None, **extra: Any) -> dict[str, Any]:
        s = self.settings
        x0 = np.zeros(self.uav.lft.n_states) if x0 is None else x0
        opts = dict(x0=x0, estimate_x0=list(states),
                    method=method, max_steps=s.max_steps, tol=s.tol)
        opts.update(AIDS[aid]())
        opts.update(extra)
        return opts

    def estimate(self, guess: Mapping[str, float], states: Sequence[str], method: str,
                 aid: str = "plain", **extra: Any) -> Estimate:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return estimate(self.uav.lft, self.record, guess,
                            **self.options(states, method, aid, **extra))


def run_study(out: str | os.PathLike = "lftid-report", quick: bool = False, quiet: bool = False,
              workers: int | None = None, *, settings: StudySettings | None = None,
              resume: bool = False) -> dict[str, Any]:
    """Run the paper's section VI study on the generic UAV and write the report.

    Parameters
    ----------
    out : path-like
        Report folder: ``report.md``, ``results.json`` and the PNG figures.
    quick : bool
        A much smaller study (the paper's be grid only, a 3 x 3 map, one
        aid, short responses): for tests, well under a minute.
    quiet : bool
        Print nothing (by default the tables are printed as they are made).
    workers : int, optional
        Dask workers for the sweeps (default ``min(2, cpu_count)`` worker
        processes; 0 runs them in a plain loop here).
    settings : StudySettings, optional
        Overrides ``quick``.
    resume : bool
        Continue an interrupted study in ``out``. Every sweep writes each
        finished estimation to ``out/sweeps/`` as it completes; with
        ``resume`` those are read back instead of run again (a sweep whose
        tasks differ, e.g. other settings, is refused). Without it an old
        ``out/sweeps/`` is cleared first. A finished study removes the
        folder: its results are in ``results.json``.

    Returns
    -------
    dict
        The content of ``results.json``: every table, each run's outcome,
        the aid comparison, the verdict on the paper's conclusions and the
        timings.
    """
    t_start = time.perf_counter()
    s = settings or (StudySettings.quick() if quick else StudySettings())
    st = _Study(Path(out), s, quiet, resume=resume)
    st.out.mkdir(parents=True, exist_ok=True)
    if not resume:
        shutil.rmtree(st.sweeps, ignore_errors=True)
    st.say(f"lftid demo: the paper's section VI study on the generic UAV "
           f"({'quick' if quick and settings is None else 'full'} version) -> {st.out}")

    def stage(name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        res = fn()
        st.timings[name] = round(time.perf_counter() - t0, 3)
        return res

    stage("model", lambda: _build(st))
    stage("responses", lambda: _responses(st))
    stage("data", lambda: _data(st))
    sets = stage("table2", lambda: _table2(st))
    correct = stage("table3", lambda: _table3(st, sets))
    paper = _Protocol("", "IC set 3 from x0 = 0", tuple(sets["3"]), None, correct,
                      "IC set 3 from x0 = 0: the paper's protocol", s.aids)
    with _cluster(workers, st.notes) as scheduler:
        outcomes = stage("table4_and_maps", lambda: _sweeps(st, scheduler, paper))
        if s.known_x0:
            stage("aids_known_x0", lambda: _sweeps(st, scheduler, _known_x0_protocol(st)))
    stage("histories", lambda: _histories(st, sets["3"], correct, outcomes))
    stage("verdict", lambda: _verdict(st, outcomes))
    st.timings["total"] = round(time.perf_counter() - t_start, 3)
    st.results["timings"] = st.timings
    st.results["notes"] = st.notes
    st.results["figures"] = st.figures
    st.results["settings"] = _clean(asdict(s))
    st.results["quick"] = bool(quick and settings is None)
    st.results["runs_read_back"] = st.reused
    if st.reused:
        st.notes.append(f"{st.reused} estimations were read back from an interrupted run "
                        "(resume), so the timings count only the rest")
    doc = _write(st)
    # every result is in results.json now; the per-run files were for --resume
    shutil.rmtree(st.sweeps, ignore_errors=True)
    st.say(f"\nwall time {st.timings['total']:.1f} s; report: {st.out / 'report.md'}")
    return doc


# ---------------------------------------------------------------------------------------
# stages


def _build(st: _Study) -> None:
    st.uav = generic_uav()
    st.truth = dict(st.uav.true_parameters)
    m = st.uav.lft
    st.results["model"] = {"n_states": m.n_states, "states": list(m.state_names),
                           "parameters": list(m.parameter_names), "truth": dict(st.truth),
                           "V": st.uav.V, "frequencies_hz": [float(f) for f in
                                                             st.uav.frequencies],
                           "be_paper_units": st.truth["be"] * PAPER_BE_UNIT,
                           **_lock(st.uav)}
    lk = st.results["model"]
    st.md += ["# The paper's numerical study (section VI) on the generic UAV", "",
              "Generated by `lftid demo` (`lftid.studies.uav.run_study`). The "
              "paper's UAV is not public; this is the same protocol on our beam-stick model "
              "(`lftid.cases.generic_uav`, 38 states, V = "
              f"{st.uav.V:g} m/s). True parameters: th1 = {st.truth['th1']:.5g}, "
              f"th2 = {st.truth['th2']:.5g} [1/s^2], be = {st.truth['be']:g} N m s^3 = "
              f"{st.truth['be'] * PAPER_BE_UNIT:g} N mm s^3 (the paper: th1 = -3.4548e4, "
              "th2 = -5.4927e4, be = 10, which we read in NASTRAN's mm-tonne-s units as "
              "N mm s^3; `docs/generic_uav.md`, \"The hinge damper\"). Values of be are "
              "printed in N mm s^3, the paper's numbers, unless marked N m s^3. Lock number "
              "of the damper (its moment at the peak commanded hinge rate, "
              f"{lk['peak_commanded_hinge_rate']:.3g} rad/s, over the actuator's authority "
              f"k_act u0 = {lk['actuator_authority']:.3g} N m): {lk['lock_number']:.3g}, from "
              f"{min(lk['lock_number_paper_grid']):.3g} to "
              f"{max(lk['lock_number_paper_grid']):.3g} over the paper's be grid; be = 10 N m "
              f"s^3 would give {lk['lock_number_if_be_were_10_N_m_s3']:.3g}, an aileron locked "
              "to the wing.", ""]
    _table1(st)


def _lock(uav: GenericUAV) -> dict[str, Any]:
    """The damper's lock number and its pieces, at the truth and over the paper's be grid."""
    lock = uav_hinge_lock(uav.true_parameters["be"], design=uav.design)
    grid = [f * uav.true_parameters["be"] for f in StudySettings.be_paper]
    return {"lock_number": lock.number, "peak_commanded_hinge_rate": lock.peak_rate,
            "actuator_authority": lock.authority, "damper_moment": lock.damper_moment,
            "lock_number_paper_grid": [uav_lock_number(b, design=uav.design) for b in grid],
            "lock_number_if_be_were_10_N_m_s3": uav_lock_number(10.0, design=uav.design)}


def _table1(st: _Study) -> None:
    """Table 1 (the modes, ours beside the paper's) and the open-loop flutter point."""
    rows = uav_mode_table(st.uav.design)
    table = []
    for r in rows:
        k = r["mode"] - 1
        table.append({"mode": r["mode"], "frequency_hz": r["frequency"],
                      "description": r["description"],
                      "paper_description": PAPER_TABLE1[k] if k < len(PAPER_TABLE1) else ""})
    speeds = np.arange(20.0, 60.0 + 1e-9, 1.0)
    flutter: dict[str, Any] = {"paper": dict(PAPER_FLUTTER)}
    for key, method in (("pk", "pk"), ("state_space", "state-space")):
        res = uav_flutter(speeds, method=method, design=st.uav.design)
        mode = res.flutter_mode
        if mode is not None and method == "pk":
            mode += 2  # the p-k branches are the elastic modes, mode3 onwards
        flutter[key] = {"speed": res.flutter_speed, "frequency_hz": res.flutter_frequency,
                        "mode": None if mode is None else int(mode) + 1,
                        "message": res.message}
    st.results["table1"] = table
    st.results["flutter"] = flutter
    pk, ss = flutter["pk"], flutter["state_space"]
    st.md += ["## Table 1: the modes", "",
              "Our 14 symmetric modes beside the paper's (its Table 1 gives names only; "
              "its modes 8 and 9 are at about 29.6 and 37.3 Hz, from sqrt(-th_true)/2 pi).",
              "", _md_table(["mode", "ours [Hz]", "ours", "paper"],
                            [[str(r["mode"]), f"{r['frequency_hz']:.2f}", r["description"],
                              r["paper_description"]] for r in table]), "",
              f"Open-loop flutter at Mach 0, sea level: p-k on the exact strip theory "
              f"{pk['speed']:.2f} m/s, {pk['frequency_hz']:.2f} Hz (mode {pk['mode']}); "
              f"eigenvalues of the 38-state model (RFA) {ss['speed']:.2f} m/s, "
              f"{ss['frequency_hz']:.2f} Hz (the paper: {PAPER_FLUTTER['speed']} m/s, "
              f"{PAPER_FLUTTER['frequency_hz']} Hz, between the aileron mode and the third "
              f"wing-bending mode). The study's model is at {st.uav.V:g} m/s, beyond it.", ""]
    st.say(f"Flutter (p-k): {pk['speed']:.2f} m/s, {pk['frequency_hz']:.2f} Hz; state space "
           f"{ss['speed']:.2f} m/s, {ss['frequency_hz']:.2f} Hz (paper "
           f"{PAPER_FLUTTER['speed']} m/s, {PAPER_FLUTTER['frequency_hz']} Hz)")


def _step_record(t: np.ndarray) -> Record:
    return Record(t, np.full((t.size, 1), 0.1), inputs=["uac"])


def _hinge_rotation(uav: GenericUAV, sim: Any) -> tuple[np.ndarray, str]:
    """The aileron rotation relative to the wing [rad] along a simulation."""
    fn = getattr(uav, "hinge_rotation", None)
    if callable(fn):
        return np.asarray(fn(sim.x)), "aileron rotation relative to the wing [rad]"
    # Older model versions: integrate the damper's input p (eq. 46), from zero.
    p = np.asarray(sim.p)[:, 0]
    rot = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(sim.t))])
    return rot, "aileron rotation relative to the wing, from its initial value [rad]"


def _amplitude(t: np.ndarray, y: np.ndarray) -> float:
    """Half the peak-to-peak of ``y`` about a quadratic trend (the slow mean drifts)."""
    if y.size < 4:
        return float("nan")
    trend = np.polyval(np.polyfit(t - t[0], y, 2), t - t[0])
    r = y - trend
    return 0.5 * float(np.max(r) - np.min(r))


def _frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Dominant frequency from the upward zero crossings of ``y - mean`` [Hz]."""
    z = y - y.mean()
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    if up.size < 2:
        return float("nan")
    tc = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    return float((tc.size - 1) / (tc[-1] - tc[0]))


def _flutter_growth(uav_lin: GenericUAV, be: float) -> tuple[float, float]:
    """Largest real part [1/s] and its frequency [Hz] of the plant with ``q = be p``."""
    a = uav_lin.ase
    ev = np.linalg.eigvals(a.A + be * (a.B2 @ a.C2))
    # The rigid modes sit at zero; the flutter question is about the oscillatory roots.
    osc = ev[np.abs(ev.imag) > 2 * np.pi * 1.0]
    i = int(np.argmax(osc.real))
    return float(osc[i].real), float(abs(osc[i].imag) / (2 * np.pi))


def _critical_linear_damping(uav_lin: GenericUAV) -> float:
    """The linear damping coefficient that just stabilizes the plant [N m s] (bisection)."""
    lo, hi = 0.0, 1e-3
    if _flutter_growth(uav_lin, 0.0)[0] <= 0:
        return 0.0
    while _flutter_growth(uav_lin, hi)[0] > 0 and hi < 1e6:
        lo, hi = hi, 10 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _flutter_growth(uav_lin, mid)[0] > 0 else (lo, mid)
    return hi


def _early_amplitude(t: np.ndarray, y: np.ndarray, window: float = 0.05) -> float:
    """Largest ``abs(y)`` over the first ``window`` seconds: the start of a response."""
    return float(np.max(np.abs(y[t <= window + 1e-12])))


def _responses(st: _Study) -> None:
    s = st.settings
    md = ["## 1. Responses (the paper's Figs. 4-6)", ""]
    res: dict[str, Any] = {}
    # Fig. 4: linear damping q = be p, several be around the one that stabilizes.
    lin = generic_uav(damping="linear")
    be_c = _critical_linear_damping(lin)
    values = [0.0] + [float(f"{f * be_c:.2g}") for f in (0.5, 2.0, 8.0)]
    t = np.linspace(0.0, s.response_duration, round(s.response_duration * 2000) + 1)
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    rows = []
    for k, be in enumerate(values):
        sim = simulate(lin.lft, dict(lin.true_parameters, be=be), None, _step_record(t))
        sigma, f = _flutter_growth(lin, be)
        ax.plot(t, sim.y[:, 0], lw=0.9, color=f"C{k}",
                label=f"be = {be:g} N m s (growth {sigma:+.3g} 1/s)")
        rows.append({"be": be, "growth": sigma, "frequency_hz": f,
                     "max_abs_q": float(np.nanmax(np.abs(sim.y[:, 0]))),
                     "early_max_abs_q": _early_amplitude(t, sim.y[:, 0])})
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pitch rate q [rad/s]")
    ax.set_title("Linear hinge damping q = be p: pitch rate, actuator step 0.1 rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    name = st.figure(fig, "fig4_linear_damping.png")
    early = [r["early_max_abs_q"] for r in rows]
    rising = all(b > a for a, b in itertools.pairwise(early))
    stabilizes = rows[0]["growth"] > 0 and rows[-1]["growth"] < 0
    fig4 = {"stabilizes": "holds" if stabilizes else "does not hold",
            "early_amplitude_rises": "holds" if rising else (
                "does not hold" if all(b < a for a, b in itertools.pairwise(early))
                else "partly")}
    res["linear"] = {"critical_be": be_c, "runs": rows, "verdict": fig4}
    md += [f"Linear damping `q = be p`: the plant is stable for be above {be_c:.3g} N m s "
           "(largest real part of the oscillatory eigenvalues crosses zero).", "",
           _md_table(["be [N m s]", "growth rate [1/s]", "frequency [Hz]",
                      "max abs(q) [rad/s]", "max abs(q), 0-0.05 s [rad/s]"],
                     [[f"{r['be']:g}", f"{r['growth']:+.4g}", f"{r['frequency_hz']:.4g}",
                       f"{r['max_abs_q']:.4g}", f"{r['early_max_abs_q']:.4g}"]
                      for r in rows]), "", f"![Fig. 4]({name})", "",
           f"Verdict on the paper's Fig. 4: \"increase of the damping coefficient stabilizes "
           f"the system\": **{fig4['stabilizes']}**; \"the rise of the be value increases "
           f"the oscillation amplitude at the beginning of the response\" (largest pitch rate "
           f"in the first 0.05 s, {', '.join(f'{v:.3g}' for v in early)} rad/s for the be "
           f"above): **{fig4['early_amplitude_rises']}**.", ""]
    # Figs. 5-6: the nonlinear plant, and the limit cycle against be.
    t = np.linspace(0.0, s.lco_duration, round(s.lco_duration * 2000) + 1)
    sims = {}
    for f_be in s.lco_be_factors:
        # RK4 on the 0.5 ms output grid: over 3 s it gives DOP853's cycle
        # amplitude to 2e-7 relative (tests/benchmarks/test_uav_study_full.py)
        # in an eighth of the time
        sims[f_be] = simulate(st.uav.lft, dict(st.truth, be=f_be * st.truth["be"]), None,
                              _step_record(t), method=LCO_INTEGRATOR)
    sim = next(v for k, v in sims.items() if math.isclose(k, 1.0))
    rot, rot_label = _hinge_rotation(st.uav, sim)
    quarter = t >= 0.75 * t[-1]
    half = (t >= 0.5 * t[-1]) & ~quarter
    a_late, a_mid = _amplitude(t[quarter], rot[quarter]), _amplitude(t[half], rot[half])
    q_late, q_mid = (_amplitude(t[quarter], sim.y[quarter, 0]),
                     _amplitude(t[half], sim.y[half, 0]))
    freq = _lco_frequency(t[quarter], rot[quarter])
    zoom = t >= t[-1] - min(0.2, 0.25 * t[-1])
    names = []
    for fname, y, ylabel, what, colour in (
            ("fig5_pitch_rate.png", sim.y[:, 0], "pitch rate q [rad/s]", "pitch rate", "C0"),
            ("fig6_aileron_rotation.png", rot, "rotation [rad]",
             rot_label.split(" [")[0], "C1")):
        fig = Figure(figsize=(10.0, 3.4), layout="constrained")
        ax, az = fig.subplots(1, 2, width_ratios=(2.2, 1.0))
        for a, w in ((ax, slice(None)), (az, zoom)):
            a.plot(t[w], y[w], lw=0.8, color=colour)
            a.set_xlabel("t [s]")
            a.grid(alpha=0.3)
        ax.set_ylabel(ylabel)
        ax.set_title(f"Nonlinear plant (q = be p^3, be = {st.truth['be']:g} N m s^3): {what}",
                     fontsize="medium")
        az.set_title("the last part: the limit cycle", fontsize="medium")
        names.append(st.figure(fig, fname))
    early_nl = _early_amplitude(t, sim.y[:, 0])
    larger = early_nl > max(early)
    res["nonlinear"] = {"duration": float(t[-1]), "rotation": rot_label,
                        "rotation_amplitude_third_quarter": a_mid,
                        "rotation_amplitude_last_quarter": a_late,
                        "pitch_rate_amplitude_third_quarter": q_mid,
                        "pitch_rate_amplitude_last_quarter": q_late, "frequency_hz": freq,
                        "early_max_abs_q": early_nl,
                        "early_larger_than_linear": "holds" if larger else "does not hold"}
    ratio = a_late / a_mid if a_mid else float("nan")
    md += [f"Nonlinear plant, {t[-1]:g} s from rest: about a slowly drifting mean, the "
           f"aileron rotation oscillates at {freq:.4g} Hz with amplitude {a_mid:.3g} rad in "
           f"the third quarter of the record and {a_late:.3g} rad in the last (ratio "
           f"{ratio:.3f}; the pitch rate: {q_mid:.3g} and {q_late:.3g} rad/s). A ratio near 1 "
           "with the linear plant unstable: a limit cycle.", "", f"![Fig. 5]({names[0]})", "",
           f"![Fig. 6]({names[1]})", "",
           f"Verdict on the paper's Figs. 5-6: a stable limit cycle: **"
           f"{'holds' if 0.8 <= ratio <= 1.25 else 'does not hold'}** (amplitude ratio "
           f"{ratio:.3f}); \"greater amplitude of the pitch-rate oscillations at the beginning "
           "of the response than the linear system\": **"
           f"{res['nonlinear']['early_larger_than_linear']}** (largest pitch rate in the first "
           f"0.05 s {early_nl:.3g} rad/s against at most "
           f"{max(early):.3g} rad/s for the linear dampers of Fig. 4).", ""]
    res["lco"] = _lco_table(st, t, sims, be_c, md)
    st.results["responses"] = res
    st.md += md


def _lco_frequency(t: np.ndarray, rot: np.ndarray) -> float:
    return _frequency(t, rot - np.polyval(np.polyfit(t, rot, 2), t))


def _lco_table(st: _Study, t: np.ndarray, sims: Mapping[float, Any], be_c: float,
               md: list[str]) -> dict[str, Any]:
    """Limit-cycle amplitude and frequency against be, beside the harmonic balance.

    One-harmonic balance of the cubic damper: with ``p = P sin(w t)`` the
    damper's fundamental is ``(3/4) be P^2 p``, an equivalent linear damper;
    the cycle settles where that equals the critical linear damping ``be_c``,
    so ``P = sqrt(4 be_c / (3 be))`` and the rotation amplitude is ``P / w``:
    amplitude proportional to ``be^-1/2``.
    """
    late = t >= 0.75 * t[-1]
    rows = []
    for f_be, sim in sims.items():
        be = f_be * st.truth["be"]
        rot, _ = _hinge_rotation(st.uav, sim)
        freq = _lco_frequency(t[late], rot[late])
        amp = _amplitude(t[late], rot[late])
        p_amp = _amplitude(t[late], np.asarray(sim.p)[late, 0])
        pred = math.sqrt(4.0 * be_c / (3.0 * be)) / (2 * math.pi * freq) if freq > 0 else \
            float("nan")
        rows.append({"be": be, "be_paper_units": be * PAPER_BE_UNIT, "frequency_hz": freq,
                     "rotation_amplitude": amp, "rotation_amplitude_harmonic_balance": pred,
                     "hinge_rate_amplitude": p_amp,
                     "pitch_rate_amplitude": _amplitude(t[late], sim.y[late, 0])})
    bes = np.array([r["be"] for r in rows])
    amps = np.array([r["rotation_amplitude"] for r in rows])
    ok = np.isfinite(amps) & (amps > 0)
    slope = float(np.polyfit(np.log(bes[ok]), np.log(amps[ok]), 1)[0]) if ok.sum() >= 2 \
        else float("nan")
    md += [f"The limit cycle at {st.uav.V:g} m/s against be (last quarter of {t[-1]:g} s from "
           "rest; harmonic balance: the one-harmonic prediction sqrt(4 be_c / 3 be) / w from "
           f"the critical linear damping be_c = {be_c:.3g} N m s):", "",
           _md_table(["be [N mm s^3]", "frequency [Hz]", "rotation amplitude [deg]",
                      "harmonic balance [deg]", "hinge rate amplitude [rad/s]",
                      "pitch-rate amplitude [rad/s]"],
                     [[f"{r['be_paper_units']:g}", f"{r['frequency_hz']:.4g}",
                       f"{np.degrees(r['rotation_amplitude']):.3g}",
                       f"{np.degrees(r['rotation_amplitude_harmonic_balance']):.3g}",
                       f"{r['hinge_rate_amplitude']:.3g}", f"{r['pitch_rate_amplitude']:.3g}"]
                      for r in rows]), "",
           f"Amplitude against be: slope of log amplitude on log be {slope:.3f} (harmonic "
           "balance: -0.5). The paper shows the cycle at one be only.", ""]
    return {"rows": rows, "log_slope": slope, "critical_linear_be": be_c}


def _data(st: _Study) -> None:
    m = st.uav.lft
    t01 = np.linspace(0.0, 0.01, 21)
    x001 = simulate(m, st.truth, None, _step_record(t01)).x[-1]
    st.x0_true = 0.02 * x001
    t = np.linspace(0.0, 0.05, 101)
    sim = simulate(m, st.truth, st.x0_true, _step_record(t))
    st.record = sim.to_record()
    ms = float(np.mean(sim.y[:, 0] ** 2))
    rot, _ = _hinge_rotation(st.uav, sim)
    dc0 = float(st.x0_true[m.state_names.index("dc")])
    fig = Figure(figsize=(8.0, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, sim.y[:, 0], "o-", ms=2.5, lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pitch rate q [rad/s]")
    ax.set_title("Measured data: 101 samples, x0 = 0.02 x(0.01), actuator step 0.1 rad")
    ax.grid(alpha=0.3)
    n7 = st.figure(fig, "fig7_data.png")
    fig = Figure(figsize=(8.0, 3.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, rot, lw=0.9, color="C1")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rotation [rad]")
    ax.set_title("Aileron rotation along the data")
    ax.grid(alpha=0.3)
    n8 = st.figure(fig, "fig8_data_aileron.png")
    st.results["data"] = {"n_samples": int(t.size), "duration": 0.05, "mean_square": ms,
                          "paper_mean_square": PAPER_MEAN_SQUARE, "x0": st.x0_true.tolist(),
                          "actuator_deflection_at_t0_deg": float(np.degrees(dc0))}
    st.md += ["## 2. Data (the paper's Figs. 7-8)", "",
              f"Pitch rate, 0-0.05 s, 101 samples, from x0 = 0.02 x(0.01). Mean square of the "
              f"output: **{ms:.5g} s^-2** (the paper: {PAPER_MEAN_SQUARE:.5g} s^-2; ratio "
              f"{PAPER_MEAN_SQUARE / ms if ms else float('nan'):.3g}). Initial actuator "
              f"deflection {np.degrees(dc0):.3g} deg (the paper: about 0.12 deg).", "",
              f"![Fig. 7]({n7})", "", f"![Fig. 8]({n8})", ""]
    st.say(f"\nData: mean square of the pitch rate {ms:.5g} s^-2 "
           f"(paper {PAPER_MEAN_SQUARE:.5g})")


def _table2(st: _Study) -> dict[str, list[str]]:
    s = st.settings
    m = st.uav.lft
    g = st.guess(s.th_factor, s.be_table2)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        tab = sensitivity(m, st.record, g, np.zeros(m.n_states))
    ranked = tab.ranked()
    modal = [nm for nm, _ in tab.ranked("state") if nm.startswith("xi")]
    set2 = modal[:6]
    choice = _choose_set3(st, g, set2)
    set3 = choice["chosen"]
    sets = {"1": [], "2": set2, "3": set3}
    if choice["paper_rule"] != set3:
        sets["3_paper_rule"] = choice["paper_rule"]
    index = {nm: i + 1 for i, nm in enumerate(list(m.state_names) + list(m.parameter_names))}
    rows = []
    for k in range(max(len(ranked), len(PAPER_TABLE2))):
        ours = ranked[k] if k < len(ranked) else ("", float("nan"))
        paper = PAPER_TABLE2[k] if k < len(PAPER_TABLE2) else ("", float("nan"))
        mark = " (zero)" if ours[0] in tab.unobservable else ""
        rows.append([str(k + 1), ours[0] + mark, str(index.get(ours[0], "")), f"{ours[1]:.3e}",
                     paper[0], f"{paper[1]:.3e}"])
    fig = plot_sensitivity([nm for nm, _ in ranked], [v for _, v in ranked],
                           title="Table 2: sup |dy/dz0| at the initial guesses",
                           xlabel="sup norm")
    name = st.figure(fig, "table2_sensitivity.png")
    st.results["table2"] = {"guess": g, "ranked": [{"component": nm, "sup_norm": v}
                                                   for nm, v in ranked],
                            "unobservable": list(tab.unobservable),
                            "paper": [{"component": nm, "sup_norm": v}
                                      for nm, v in PAPER_TABLE2]}
    st.results["ic_sets"] = sets
    forms = _table2_forms(dict(ranked), g)
    st.results["table2"]["parameter_forms"] = forms
    text = _md_table(["rank", "ours: component", "z no.", "sup norm", "paper: component",
                      "sup norm"], rows)
    st.md += ["## 3. Table 2: sensitivities at the initial guesses", "",
              f"`sup |dy/dz0|` per component of z0 = [x0; th; be] at th = {s.th_factor:g} "
              f"th_true, be0 = {g['be']:g}, x0 = 0 (per unit of each component, as the "
              "paper). Beside it the paper's ranking (its model is another aircraft).", "",
              text, "", f"![Table 2]({name})", "", forms["text"], "",
              "Initial-condition sets (Table 3): set 1 none; set 2 the six modal states with "
              f"the largest sup norms: {', '.join(set2)} (the paper: xi14, xi12, xi13, xi10, "
              f"xi9, xi8); set 3: " + choice["text"], ""]
    st.results["set3_choice"] = choice
    st.say("\nTable 2: sup norms of dy/dz0 at the guesses (ours | paper)\n" + text)
    return sets


def _choose_set3(st: _Study, guess: Mapping[str, float], set2: Sequence[str]) -> dict[str, Any]:
    """Set 3: the four states of set 2 whose V1 is best conditioned.

    The paper drops the 2nd and 3rd of its six states (xi12, xi13) because
    that set "provides greater Rcond than, and the same accuracy as" set 2.
    Its reason, not its positions, carries over to another model: every
    four-state subset of set 2 is tried at the guesses and the one with the
    largest Rcond of the first step's V (scaled to unit diagonal, so that
    the units of th and be do not decide) is set 3.
    """
    paper_rule = [nm for k, nm in enumerate(set2) if k not in (1, 2)]
    cands = []
    for sub in itertools.combinations(set2, 4):
        first = st.estimate(guess, list(sub), "ql2", max_steps=1)
        h = first.history[0] if first.history else None
        cands.append({"states": list(sub),
                      "rcond_scaled": h.rcond_scaled if h else float("nan"),
                      "rcond": h.rcond if h else float("nan")})
    ok = [c for c in cands if np.isfinite(c["rcond_scaled"])]
    best = max(ok, key=lambda c: c["rcond_scaled"]) if ok else {"states": paper_rule}
    rule = next(c for c in cands if c["states"] == paper_rule)
    chosen = best["states"]
    same = chosen == paper_rule
    text = (f"of the {len(cands)} four-state subsets of set 2, the one with the largest scaled "
            f"Rcond of V1 at the guesses: {', '.join(chosen)} (Rcond "
            f"{best.get('rcond_scaled', float('nan')):.3g}); the paper's positions (set 2 "
            f"without its 2nd and 3rd) give {', '.join(paper_rule)} (Rcond "
            f"{rule['rcond_scaled']:.3g})" + (", the same set." if same else
                                            ", reported as set 3_paper_rule."))
    return {"chosen": chosen, "paper_rule": paper_rule, "candidates": cands, "text": text}


def _table2_forms(sup: Mapping[str, float], guess: Mapping[str, float]) -> dict[str, Any]:
    """The parameter rows of Table 2 per unit and per relative change, beside the paper's.

    ``sup |dy/dz|`` per unit of a parameter depends on its units (be in N m
    s^3 or N mm s^3, th of size 1e4); ``sup |dy/d ln z| = |z| sup |dy/dz|``
    at the guess does not. Which form the paper's numbers are is decided by
    which puts its rows nearer ours: the spread of ``log10(paper / ours)``.
    """
    paper = dict(PAPER_TABLE2)
    rows, ratios = [], {"per_unit": [], "per_relative": []}
    for nm in ("th1", "th2", "be"):
        unit = float(sup[nm])
        rel = unit * abs(float(guess[nm]))
        rows.append({"parameter": nm, "guess": float(guess[nm]), "per_unit": unit,
                     "per_relative": rel, "paper": paper[nm]})
        if nm != "be":  # be's unit is in question (N m s^3 or N mm s^3)
            ratios["per_unit"].append(math.log10(paper[nm] / unit))
            ratios["per_relative"].append(math.log10(paper[nm] / rel))
    dist = {k: float(np.max(np.abs(v))) for k, v in ratios.items()}
    fits = min(dist, key=lambda k: dist[k])
    # Rank every component as the paper does, the parameter rows in the paper's form.
    form = {r["parameter"]: r[fits] for r in rows}
    values = {nm: form.get(nm, float(v)) for nm, v in sup.items()}
    order = sorted(values, key=lambda nm: -values[nm])
    ranks = {nm: order.index(nm) + 1 for nm in form}
    paper_rank = {nm: [c for c, _ in PAPER_TABLE2].index(nm) + 1 for nm in form}
    words = {"per_unit": "per unit", "per_relative": "per relative change (dy/d ln z)"}
    table = _md_table(["parameter", "guess", "sup abs(dy/dz) per unit",
                       "sup abs(dy/d ln z) = abs(z) sup abs(dy/dz)", "paper"],
                      [[r["parameter"], f"{r['guess']:.5g}", f"{r['per_unit']:.3e}",
                        f"{r['per_relative']:.3e}", f"{r['paper']:.3e}"] for r in rows])
    be_row = next(r for r in rows if r["parameter"] == "be")
    be_readings = {"per_unit_N_m_s3": be_row["paper"] / be_row["per_unit"],
                   "per_unit_N_mm_s3": be_row["paper"] / (be_row["per_unit"] / PAPER_BE_UNIT),
                   "per_relative": be_row["paper"] / be_row["per_relative"]}
    be_near = min(be_readings, key=lambda k: abs(math.log10(be_readings[k])))
    text = ("The parameter rows in both forms, at the guesses (be in N m s^3):\n\n" + table
            + "\n\nThe paper's th1 and th2 rows lie within a factor "
            f"{10 ** dist['per_relative']:.3g} of ours per relative change and a factor "
            f"{10 ** dist['per_unit']:.3g} per unit: its numbers fit **{words[fits]}**. Its "
            "be row is not used to decide, since be's unit is what is in "
            "question; its ratio to ours is "
            f"{be_readings['per_unit_N_m_s3']:.3g} per unit if its be is in N m s^3, "
            f"{be_readings['per_unit_N_mm_s3']:.3g} per unit if in N mm s^3 and "
            f"{be_readings['per_relative']:.3g} per relative change" + (
                f", nearest {be_near.replace('_', ' ')}" if abs(math.log10(
                    be_readings[be_near])) <= dist[fits] else
                ": no reading matches it as closely as the th rows match") +
            ". Ranked among all 41 components with the parameter rows in that form, "
            + ", ".join(f"{nm} is {ranks[nm]}" for nm in form) + " (the paper: "
            + ", ".join(f"{nm} {paper_rank[nm]}" for nm in form) + "); the table above "
            "ranks every component per unit.")
    return {"rows": rows, "log10_max_ratio": dist, "paper_form": fits, "ranks": ranks,
            "be_row_ratios": be_readings,
            "paper_ranks": paper_rank, "ranked_paper_form": [
                {"component": nm, "sup_norm": values[nm]} for nm in order], "text": text}


def _table3(st: _Study, sets: dict[str, list[str]]) -> dict[str, dict[str, float]]:
    """Correct solutions of each set (from the truth) and Rcond of V1 at the guesses."""
    s = st.settings
    g = st.guess(s.th_factor, s.be_table2)
    names = list(st.uav.lft.parameter_names)
    ms = st.results["data"]["mean_square"]
    auto = st.estimate(g, [], "ql2", max_steps=1, estimate_x0="auto")
    auto_states = list(auto.free_states[0]) if auto.free_states else []
    all_sets = dict(sets, auto=auto_states)
    correct: dict[str, dict[str, float]] = {}
    rows, out = [], {}
    for key, states in all_sets.items():
        ref = st.estimate(st.truth, states, "kogan", tol=1e-8, max_steps=100)
        if not ref.converged:  # rounding can stall so tight a test: the paper's tol then
            st.notes.append(f"the correct solution of set {key} was found with tol "
                            f"{s.tol:g} (tol 1e-8: {ref.status})")
            ref = st.estimate(st.truth, states, "kogan")
        first = st.estimate(g, states, "ql2", max_steps=1)
        paper_run = st.estimate(g, states, "kogan")
        correct[key] = {k: ref.params[k] for k in names}
        rc = first.history[0].rcond if first.history else float("nan")
        rcs = first.history[0].rcond_scaled if first.history else float("nan")
        out[key] = {"states": states, "converged": bool(ref.converged), "status": ref.status,
                    **{k: ref.params[k] for k in names}, "J/N": ref.cost,
                    "J/N_relative": ref.cost / ms,
                    "rcond_V1": rc, "rcond_V1_scaled": rcs,
                    "from_paper_guesses": {"status": paper_run.status,
                                           "steps": paper_run.n_steps,
                                           "params": dict(paper_run.params),
                                           "J/N": paper_run.cost}}
        p = PAPER_TABLE3.get(key)
        rows.append([key, ", ".join(states) or "none", f"{ref.params['th1']:.5g}",
                     f"{ref.params['th2']:.5g}", f"{ref.params['be'] * PAPER_BE_UNIT:.5g}",
                     f"{ref.cost:.4e}", f"{ref.cost / ms:.3e}",
                     f"{rc:.3e}", f"{rcs:.3e}",
                     f"{paper_run.status} ({paper_run.n_steps})",
                     "" if p is None else f"{p['th1']:.5g}, {p['th2']:.5g}, {p['be']:.5g}",
                     "" if p is None else f"{p['J/N']:.4e}",
                     "" if p is None else f"{p['J/N'] / PAPER_MEAN_SQUARE:.3e}",
                     "" if p is None else f"{p['rcond']:.3e}"])
    rows.append(["true", "", f"{st.truth['th1']:.5g}", f"{st.truth['th2']:.5g}",
                 f"{st.truth['be'] * PAPER_BE_UNIT:.5g}", "0", "0", "", "", "",
                 "-3.4548e4, -5.4927e4, 10", "0", "0", ""])
    ratio = out["1"]["J/N"] / out["2"]["J/N"] if out["2"]["J/N"] > 0 else float("nan")
    st.results["table3"] = {"sets": out, "paper": PAPER_TABLE3, "jn_ratio_set1_set2": ratio,
                            "auto_warning": [w for w in auto.warnings if "auto" in w]}
    text = _md_table(["set", "estimated x0", "th1", "th2", "be [N mm s^3]", "J/N",
                      "J/N / mean square", "Rcond V1", "Rcond V1 (scaled)",
                      "Kogan from the guesses", "paper th1, th2, be", "paper J/N",
                      "paper J/N / mean square", "paper Rcond"], rows)
    st.md += ["## 4. Table 3: estimated initial conditions", "",
              "Estimates of each set: the correct solution, reached from the true parameters "
              "(Kogan, tol 1e-8); J/N of the re-simulated model. Rcond of V1: the first "
              f"step's matrix at the guesses (th = {s.th_factor:g} th_true, be0 = {g['be']:g}, "
              "x0 = 0), 1-norm as the paper reports, and with V scaled to unit diagonal. "
              "\"Kogan from the guesses\": the status (steps) of the plain Kogan run from the "
              "paper's guesses. `auto`: `estimate_x0=\"auto\"` chosen at those guesses.", "",
              text, "",
              f"J/N of set 1 over set 2: {ratio:.3g} (the paper: 7.0).", ""]
    st.say("\nTable 3: estimated initial conditions\n" + text)
    return correct["3"]


# -- Table 4 and the maps ------------------------------------------------------------------


def _known_x0_protocol(st: _Study) -> _Protocol:
    """The data's initial state given and none estimated: the truth is the least squares."""
    ref = st.estimate(st.truth, [], "kogan", tol=1e-8, max_steps=100, x0=st.x0_true)
    correct = {k: float(v) for k, v in ref.params.items()}
    paper_set3 = st.results["table3"]["sets"]["3"]["J/N"]
    check = st.results.get("lower_solution_check")
    why = (f"On these data IC set 3 has a solution that fits better than the one near the "
           f"truth (J/N {check['other']:.3g} against {check['correct']:.3g}, section 5), so "
           "no descent method can be asked to prefer the truth there"
           if check else "IC set 3 holds most initial states at zero, so its best fit need "
           "not be the one near the truth")
    text = ("Initial state known: the data's x0 = 0.02 x(0.01) given and no initial state "
            f"estimated. {why}; with x0 known the truth is the least-squares solution (Kogan "
            f"from the truth: {ref.status}, J/N = {ref.cost:.3g}, against {paper_set3:.3g} for "
            "set 3), and the aids' reach is measured against it.")
    return _Protocol("known_x0:", "Initial state known", (),
                     np.asarray(st.x0_true, dtype=float), correct, text,
                     st.settings.known_x0_aids, full_map=False)


@dataclass(frozen=True)
class _Protocol:
    """How a set of sweeps treats the initial state, and where its results go.

    The paper's protocol (IC set 3 from x0 = 0) has the empty ``prefix``;
    another one prefixes its grid names (``"known_x0:map"``) so that its
    runs never mix with the paper's in the tables.
    """

    prefix: str
    name: str
    states: tuple[str, ...]
    x0: np.ndarray | None
    correct: dict[str, float]
    description: str
    aids: tuple[str, ...] = ()
    full_map: bool = True

    @property
    def paper(self) -> bool:
        return self.prefix == ""

    def grid(self, name: str) -> str:
        return self.prefix + name

    def file(self, name: str) -> str:
        """A figure's file name, the protocol's slug in front (none for the paper's)."""
        return f"{_slug(self.prefix)}_{name}" if self.prefix else name


def _sweeps(st: _Study, scheduler: Any, protocol: _Protocol) -> list[_Outcome]:
    s = st.settings
    m, rec, g = st.uav.lft, st.record, protocol.grid
    grids: list[tuple[str, str, str, float, float]] = []
    for method in METHODS:
        if protocol.paper:
            grids.append(("truth", "plain", method, 1.0, 1.0))
        for aid in ("plain", *protocol.aids):
            grids += [(g("line"), aid, method, s.th_factor, b) for b in s.be_line]
        if s.th_extra is not None and protocol.paper:
            grids += [("line_extra", "plain", method, s.th_extra, b) for b in s.be_line]
        grids += [(g("map"), "plain", method, float(a), float(b)) for a in s.map_th_factors
                  for b in s.map_be_factors if protocol.full_map or s.on_coarse_map(a, b)]
        grids += [(g("map"), aid, method, float(a), float(b)) for aid in protocol.aids
                  for a in s.map_th_factors for b in s.map_be_factors if s.on_coarse_map(a, b)]

    def tasks_for(specs: Sequence[tuple[str, str, str, float, float]]) -> list[SweepTask]:
        return [SweepTask.from_objects(
            m, rec, st.guess(th, be),
            label={"grid": grid, "aid": aid, "method": method, "th": th, "be": be},
            **st.options(protocol.states, method, aid, x0=protocol.x0))
            for grid, aid, method, th, be in specs]

    def run(specs: Sequence[tuple[str, str, str, float, float]], part: str) -> list[_Outcome]:
        folder = st.sweeps / f"{_slug(protocol.prefix) or 'paper'}_{part}"
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            res = sweep(tasks_for(specs), scheduler=scheduler, out=folder,
                        resume=st.resume and folder.exists())
        st.reused += len(res.reused)
        if res.reused:
            st.say(f"  {len(res.reused)} of {len(specs)} read back from {folder}")
        return [_outcome(r, protocol.correct, s.truth_rtol) for r in res.runs]

    st.say(f"\nSweeps ({protocol.name}): {len(grids)} estimations on Dask ...")
    outcomes = run(grids, "grids")
    best = _best_aid(outcomes, s, protocol)
    if best is not None and protocol.full_map:
        extra = [(g("map"), best, method, float(a), float(b)) for method in METHODS
                 for a in s.map_th_factors for b in s.map_be_factors
                 if not s.on_coarse_map(a, b)]
        st.say(f"best aid (be line and coarse map): {best}; the rest of its maps: "
               f"{len(extra)} estimations ...")
        outcomes += run(extra, "best")
    others = _mark_other_solutions(st, outcomes)
    _mark_same_as_plain(outcomes)
    if protocol.paper:
        st.results["other_solutions"] = others
        _table4(st, outcomes, protocol.correct)
        st.results["aids"] = _aid_table(st, outcomes, best, protocol)
        st.results["maps"] = _maps(st, outcomes, best, protocol)
        st.results["runs"] = [asdict(o) for o in outcomes]
    else:
        st.results["known_x0"] = {
            "description": protocol.description, "correct_solution": protocol.correct,
            "other_solutions": others, "aids": _aid_table(st, outcomes, best, protocol),
            "maps": _maps(st, outcomes, best, protocol),
            "runs": [asdict(o) for o in outcomes]}
    return outcomes


def _outcome(run: Mapping[str, Any], correct: Mapping[str, float], rtol: float) -> _Outcome:
    lab = run["label"]
    est = run.get("estimate") or {}
    return _Outcome(grid=lab["grid"], aid=lab["aid"], method=lab["method"], th=float(lab["th"]),
                    be=float(lab["be"]), status=run["status"],
                    outcome=classify(run, correct, rtol), steps=int(est.get("n_steps", 0)),
                    cost=float(est.get("cost", float("nan"))),
                    params=dict(est.get("params") or {}),
                    n_simulations=int(est.get("n_simulations", 0)),
                    wall_time=float(run.get("wall_time") or 0.0),
                    iterations=int(est.get("n_iterations", 0)))


def _score(outs: Sequence[_Outcome]) -> tuple[float, float]:
    hit = [o for o in outs if o.outcome == "truth"]
    sims = float(np.median([o.n_simulations for o in hit])) if hit else float("inf")
    return (len(hit) / max(len(outs), 1), -sims)


def _best_aid(outcomes: Sequence[_Outcome], s: StudySettings,
              protocol: _Protocol) -> str | None:
    """The aid with the largest share of starts reaching the truth, be line and coarse map.

    Ties go to the fewer re-simulations of the runs that reached it.
    """
    if not protocol.aids:
        return None
    scores = {a: _score([o for o in outcomes if o.aid == a and (
        o.grid == protocol.grid("line") or (o.grid == protocol.grid("map")
                                            and s.on_coarse_map(o.th, o.be)))])
        for a in protocol.aids}
    return max(protocol.aids, key=lambda a: scores[a])


def _mark_other_solutions(st: _Study, outcomes: Sequence[_Outcome]) -> list[dict[str, Any]]:
    """Group the converged-elsewhere runs by their solution: letters a, b, ...

    Returns the solutions, most often reached first.
    """
    names = list(st.uav.lft.parameter_names)
    groups: list[dict[str, Any]] = []
    for o in outcomes:
        if o.outcome != "elsewhere":
            continue
        for gr in groups:
            if all(abs(o.params[k] - gr["params"][k]) <= 2e-2 * max(abs(gr["params"][k]), 1e-12)
                   for k in names):
                gr["runs"].append(o)
                break
        else:
            groups.append({"params": {k: o.params[k] for k in names}, "runs": [o]})
    groups.sort(key=lambda gr: -len(gr["runs"]))
    listed = []
    for k, gr in enumerate(groups):
        letter = _letters(k)
        best = min(gr["runs"], key=lambda o: o.cost)
        for o in gr["runs"]:
            o.other = letter
        listed.append({"id": letter, "params": dict(best.params), "J/N": best.cost,
                       "n_runs": len(gr["runs"]),
                       "J/N_range": [min(o.cost for o in gr["runs"]),
                                     max(o.cost for o in gr["runs"])]})
    return listed


def _letters(k: int) -> str:
    s = ""
    k += 1
    while k:
        k, r = divmod(k - 1, 26)
        s = chr(97 + r) + s
    return s


def _mark_same_as_plain(outcomes: Sequence[_Outcome]) -> None:
    """Where the plain run converged, did the aided one reach the same solution?"""
    plain = {(o.grid, o.method, o.th, o.be): o for o in outcomes if o.aid == "plain"}
    for o in outcomes:
        p = plain.get((o.grid, o.method, o.th, o.be))
        if o.aid == "plain" or p is None:
            continue
        o.plain_outcome = p.outcome
        if p.outcome == "diverged":
            continue
        o.same_as_plain = o.outcome != "diverged" and all(
            abs(o.params[k] - v) <= 1e-2 * abs(v) for k, v in p.params.items())


def _line(outcomes: Sequence[_Outcome], grid: str, aid: str, method: str,
          be: Sequence[float]) -> list[_Outcome | None]:
    pos = {o.be: o for o in outcomes if o.grid == grid and o.aid == aid and o.method == method}
    return [next((v for k, v in pos.items() if math.isclose(k, b)), None) for b in be]


def _table4(st: _Study, outcomes: Sequence[_Outcome], correct: dict[str, float]) -> None:
    s = st.settings
    be_true = st.truth["be"]
    letters = len(st.results["other_solutions"]) > 1
    md = ["## 5. Table 4: steps to convergence", "",
          f"Initial-condition set 3, th = {s.th_factor:g} th_true, x0 = 0. Cells: steps to "
          "convergence to the correct solution; `n*` converged elsewhere (letters: which "
          "other solution, listed below); D diverged, M step limit, L stalled, S singular, F "
          "failed, E error. Steps are linear least-squares solves (a third-order iteration "
          "has two), as the paper counts them.", "",
          "Correct solution (set 3, from the truth): " + ", ".join(
              f"{k} = {v:.6g}" for k, v in correct.items()) + ".", ""]
    truth_rows = [[_SHORT[mt], *(f"{o.cell(letters)} ({o.outcome})" if o else "" for o in
                                 _line(outcomes, "truth", "plain", mt, [1.0]))]
                  for mt in METHODS]
    md += ["From the true parameters (a check):", "",
           _md_table(["method", "outcome"], truth_rows), ""]
    # The paper's grid, ours beside the paper's.
    head = ["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_paper)]
    side = []
    for mt in METHODS:
        side.append([f"{_SHORT[mt]} (paper)", *PAPER_TABLE4[mt]])
        side.append([f"**{_SHORT[mt]} (ours)**", *(o.cell(letters) if o else "" for o in
                                                   _line(outcomes, "line", "plain", mt,
                                                         s.be_paper))])
    side_text = _md_table(head, side)
    md += [f"The paper's grid of be0 [N mm s^3] (true be = {be_true * PAPER_BE_UNIT:g} N mm "
           f"s^3 = {be_true:g} N m s^3; the paper's true be is 10), ours beside the paper's:",
           "", side_text, "", *_table4_counts(outcomes, s, be_true)]
    fine = {}
    for grid, th in (("line", s.th_factor), ("line_extra", s.th_extra)):
        if th is None or (grid == "line" and len(s.be_line) == len(s.be_paper)):
            continue
        rows = [[_SHORT[mt], *(o.cell(letters) if o else "" for o in
                               _line(outcomes, grid, "plain", mt, s.be_line))] for mt in METHODS]
        text = _md_table(["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_line)],
                         rows)
        cmap = _line_map(outcomes, grid, s.be_line, be_true)
        name = st.figure(plot_convergence_map(cmap, title=f"Table 4: th = {th:g} th_true"),
                         f"table4_{grid}.png")
        fine[grid] = {"th": th, "be0": [b * be_true for b in s.be_line],
                      "cells": {mt: r[1:] for mt, r in zip(METHODS, rows, strict=True)}}
        md += [f"Finer be grid, th = {th:g} th_true" + (
            " (a second th guess inside our model's region of convergence)"
            if grid == "line_extra" else "") + ":", "", text, "", f"![Table 4]({name})", ""]
        if grid == "line":
            st.say(f"\nTable 4 (th = {th:g} th_true), ours beside the paper's\n" + side_text)
        st.say(f"\nTable 4, finer be grid, th = {th:g} th_true\n" + text)
    others = st.results["other_solutions"]
    if others:
        md += ["Other solutions reached (each with its J/N; the paper's: th = (-3.768e4, "
               "-4.586e4), be = 20.75, J/N = 3.0838e-6):", "",
               _md_table(["id", "th1", "th2", "be [N mm s^3]", "J/N", "runs"],
                         [[o["id"], f"{o['params']['th1']:.5g}", f"{o['params']['th2']:.5g}",
                           f"{o['params']['be'] * PAPER_BE_UNIT:.5g}", f"{o['J/N']:.4e}",
                           str(o["n_runs"])]
                          for o in others[:12]]), ""]
        lower = [o for o in others if o["J/N"] < st.results["table3"]["sets"]["3"]["J/N"]]
        if lower:
            check = _adaptive_check(st, correct, min(lower, key=lambda o: o["J/N"]))
            st.results["lower_solution_check"] = check
            md += [f"Solution(s) {', '.join(o['id'] for o in lower)} fit the data better "
                   "(lower J/N) than the correct solution: with set 3's initial states, the "
                   "minimum near the truth is not the lowest one on these data (the paper's "
                   "other solution had a J/N 13 times larger than its correct one). "
                   f"Re-simulated with DOP853 (rtol 1e-11) from its own initial states, "
                   f"solution {check['id']} has J/N = {check['other']:.4e} against "
                   f"{check['correct']:.4e} for the correct solution.", ""]
        if len(others) > 12:
            md += [f"... and {len(others) - 12} more (results.json).", ""]
    else:
        md += ["No run converged to another solution.", ""]
    st.results["table4"] = {
        "paper_grid": {"be0": [b * be_true for b in s.be_paper],
                       "ours": {mt: [o.cell(letters) if o else "" for o in
                                     _line(outcomes, "line", "plain", mt, s.be_paper)]
                                for mt in METHODS},
                       "paper": {mt: list(PAPER_TABLE4[mt]) for mt in METHODS}},
        "lines": fine,
        "truth_start": {mt: o.outcome for mt in METHODS
                        for o in _line(outcomes, "truth", "plain", mt, [1.0]) if o},
        "correct_solution": correct}
    st.md += md


#: The counts of a run that Table 4 can hold, with their names in the report.
COUNTS: dict[str, str] = {"steps": "steps (linear least-squares solves)",
                          "iterations": "iterations", "n_simulations": "nonlinear simulations",
                          "wall_time": "CPU time [s]"}


def _table4_counts(outcomes: Sequence[_Outcome], s: StudySettings, be_true: float) -> list[str]:
    """The paper's grid with every count of each run: steps / iterations / simulations / CPU."""
    rows = []
    for mt in METHODS:
        cells = []
        for o in _line(outcomes, "line", "plain", mt, s.be_paper):
            if o is None or o.outcome == "diverged":
                cells.append("" if o is None else o.cell(False))
                continue
            mark = "*" if o.outcome == "elsewhere" else ""
            cells.append(f"{o.steps}{mark} / {o.iterations} / {o.n_simulations} / "
                         f"{o.wall_time:.2f}")
        rows.append([_SHORT[mt], *cells])
    head = ["method", *(f"{b * be_true * PAPER_BE_UNIT:g}" for b in s.be_paper)]
    return ["Every count of the same runs: steps / iterations / nonlinear simulations / CPU "
            "time of the run on one worker [s]. The paper counts steps: \"the number of steps "
            "(not iterations) required for convergence of the algorithm should be considered "
            "for comparison of computational effectiveness of the methods. The number of "
            "steps for various initial guesses of the parameter be is presented in Table 4\" "
            "(section VI.C): Table 4 counts steps, and a third-order iteration is two of "
            "them. Section 10 states the paper's conclusions on each count.", "",
            _md_table(head, rows), ""]


def _adaptive_check(st: _Study, correct: Mapping[str, float],
                    other: Mapping[str, Any]) -> dict[str, Any]:
    """Mean-square residuals of two set-3 solutions, re-simulated by an adaptive solver.

    So that "fits better" is not an artefact of the estimator's fixed grid:
    each solution is refined once more (Kogan, tight tolerance) for its
    initial states, then simulated by DOP853.
    """
    states = st.results["ic_sets"]["3"]
    out: dict[str, Any] = {"id": other["id"]}
    for key, params in (("correct", correct), ("other", other["params"])):
        est = st.estimate(params, states, "kogan", tol=1e-10, max_steps=30)
        sim = simulate(st.uav.lft, est.params, est.x0[0], st.record, rtol=1e-11, atol=1e-14)
        out[key] = float(np.mean((sim.y[:, 0] - st.record.y[:, 0]) ** 2))
        out[key + "_params"] = dict(est.params)
    return out


def _line_map(outcomes: Sequence[_Outcome], grid: str, be: Sequence[float],
              be_true: float) -> ConvergenceMap:
    shape = (len(METHODS), len(be))
    steps = np.full(shape, np.nan)
    status = np.full(shape, "", dtype=object)
    other = np.zeros(shape, dtype=bool)
    for i, mt in enumerate(METHODS):
        for j, o in enumerate(_line(outcomes, grid, "plain", mt, be)):
            if o is None:
                continue
            status[i, j] = o.status
            if o.outcome != "diverged":
                steps[i, j] = o.steps
                other[i, j] = o.outcome == "elsewhere"
    return ConvergenceMap("method", "be0 [N mm s^3]", [_SHORT[m] for m in METHODS],
                          [round(b * be_true * PAPER_BE_UNIT, 6) for b in be], steps, status,
                          other)


def _stats(outs: Sequence[_Outcome]) -> dict[str, Any]:
    hit = [o for o in outs if o.outcome == "truth"]
    same = [o.same_as_plain for o in outs if o.same_as_plain is not None]
    kept = [o.outcome == "truth" for o in outs if o.plain_outcome == "truth"]
    return {"n": len(outs), "truth": len(hit),
            "elsewhere": sum(o.outcome == "elsewhere" for o in outs),
            "fraction_truth": len(hit) / len(outs) if outs else float("nan"),
            "median_steps": float(np.median([o.steps for o in hit])) if hit else float("nan"),
            "median_simulations": float(np.median([o.n_simulations for o in hit]))
            if hit else float("nan"),
            "mean_wall_time": float(np.mean([o.wall_time for o in outs])) if outs
            else float("nan"),
            "same_as_plain": [sum(same), len(same)], "truth_kept": [sum(kept), len(kept)]}


def _aid_table(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
               protocol: _Protocol) -> dict[str, Any]:
    s, g = st.settings, protocol.grid
    rows, data = [], []
    n_coarse = len(s.map_th_factors[::s.aid_map_stride])
    coarse = f"map {n_coarse}x{n_coarse}"
    full = f"map {s.map_size}x{s.map_size}"
    tables = [("line", ("plain", *protocol.aids)), (coarse, ("plain", *protocol.aids))]
    if protocol.full_map:
        tables.append((full, ("plain",) + ((best,) if best else ())))
    for grid, aids in tables:
        for aid in aids:
            for mt in METHODS:
                outs = [o for o in outcomes if o.aid == aid and o.method == mt and (
                    o.grid == g(grid) or (o.grid == g("map") and grid == full) or (
                        o.grid == g("map") and grid == coarse
                        and s.on_coarse_map(o.th, o.be)))]
                if not outs:
                    continue
                d = _stats(outs)
                d.update(grid=grid, aid=aid, method=mt)
                data.append(d)
                sp = f"{d['same_as_plain'][0]}/{d['same_as_plain'][1]}" \
                    if d["same_as_plain"][1] else "-"
                kp = f"{d['truth_kept'][0]}/{d['truth_kept'][1]}" \
                    if d["truth_kept"][1] else "-"
                rows.append([grid, aid, _SHORT[mt], f"{d['truth']}/{d['n']}",
                             f"{d['fraction_truth']:.2f}", str(d["elsewhere"]),
                             _num(d["median_steps"]), _num(d["median_simulations"]), sp, kp,
                             f"{d['mean_wall_time']:.2f}"])
    measured = observed_states(st.uav.lft, st.uav.lft.parameter_vector(st.truth),
                               st.uav.lft.n_inputs)
    target = _target(st, outcomes, best, protocol)
    result = {"rows": data, "best": best, "target": target,
              "grids": {"line": "line", "coarse_map": coarse, "map": full},
              "measured_start_applicable": bool(measured)}
    text = _md_table(["grid", "aid", "method", "to truth", "fraction", "elsewhere",
                      "median steps", "median re-sims", "same as plain", "truth kept",
                      "s/run"], rows)
    head = (["## 6. Globalization aids", ""] if protocol.paper else
            ["## 8. Globalization aids with the initial state known", "",
             protocol.description, ""])
    st.md += [*head,
              f"`line`: th = {s.th_factor:g} th_true, be0 from {min(s.be_line):g}x to "
              f"{max(s.be_line):g}x the truth ({len(s.be_line)} guesses); `{full}`: the "
              f"grid of section 7{'' if protocol.full_map else ', not run here'}; `{coarse}`: "
              + ("its points" if s.aid_map_stride == 1 else
                 f"one point in {s.aid_map_stride} along each of its axes")
              + ", where every aid runs. Median steps and "
              "re-simulations over the runs that reached the truth; \"same as plain\": of the "
              "starts where the plain procedure converged, those where the aided run reached "
              "the same solution; \"truth kept\": of the starts where the plain procedure "
              "reached the truth, those where the aided run reached it too. Best aid "
              "(largest share reaching the truth on the line and "
              f"the coarse map together, then fewer re-simulations): **{best}**." +
              ("" if measured else " `start=\"measured\"` does not apply: the pitch rate is "
               "not one of the model's states."), "", text, "",
              target["text"], ""]
    st.say(f"\nGlobalization aids ({protocol.name})\n" + text + "\n" + target["text"])
    name = _coarse_maps_figure(st, outcomes, protocol)
    st.md += ["Every aid on the coarse map (same colours as section 7):", "",
              f"![aids on the coarse map]({name})", ""]
    return result


def _target(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
            protocol: _Protocol) -> dict[str, Any]:
    """The globalization target: the truth from the paper's whole grid and 90 % of the map."""
    s = st.settings
    if best is None:
        return {"text": "No aid was run.", "met": None}
    n = s.map_size if protocol.full_map else len(s.map_th_factors[::s.aid_map_stride])
    res, parts = {}, []
    for mt in METHODS:
        line = [o for o in _line(outcomes, protocol.grid("line"), best, mt, s.be_paper) if o]
        grid = [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == best
                and o.method == mt]
        n_line = sum(o.outcome == "truth" for o in line)
        frac = sum(o.outcome == "truth" for o in grid) / len(grid) if grid else float("nan")
        res[mt] = {"paper_grid": [n_line, len(line)], "map_fraction": frac,
                   "met": n_line == len(line) and frac >= 0.9}
        parts.append(f"{_SHORT[mt]} {n_line}/{len(line)} of the paper's grid and "
                     f"{100 * frac:.0f} % of the {n} x {n} map")
    met = any(v["met"] for v in res.values())
    text = (f"The globalization target (the best aid reaches the truth from every guess of the "
            f"paper's grid and from at least 90 % of the map): with {best}, " + "; ".join(parts) +
            (": met." if met else ": not met."))
    return {"per_method": res, "met": met, "text": text, "map_size": n}


def _map_panel(ax: Any, st: _Study, outs: Sequence[_Outcome], ths: np.ndarray,
               bes: np.ndarray, title: str, numbers: bool = True) -> dict[str, Any]:
    """One method's outcome over the map's guesses; returns the arrays drawn."""
    s = st.settings
    be_true = st.truth["be"]
    code = np.zeros((bes.size, ths.size))
    steps = np.full((bes.size, ths.size), np.nan)
    for o in outs:
        i = int(np.argmin(np.abs(np.log(bes / o.be))))
        j = int(np.argmin(np.abs(np.log(ths / o.th))))
        code[i, j] = {"truth": 2, "elsewhere": 1}.get(o.outcome, 0)
        steps[i, j] = o.steps if o.outcome == "truth" else np.nan
    # cell edges halfway in log space: the guesses are log-spaced; be in the paper's units
    be_true = be_true * PAPER_BE_UNIT
    xe, ye = _log_edges(ths), _log_edges(bes * be_true)
    ax.pcolormesh(xe, ye, code, shading="flat", vmin=0, vmax=2,
                  cmap=ListedColormap(["0.82", "#f5a742", "#3a9d4a"]))
    if np.isfinite(steps).any():
        ax.pcolormesh(xe, ye, np.ma.masked_invalid(steps), shading="flat",
                      cmap="Greens", alpha=0.55, vmin=0, vmax=np.nanmax(steps) * 1.3)
        if numbers:
            for i, j in zip(*np.nonzero(np.isfinite(steps)), strict=True):
                ax.text(ths[j], bes[i] * be_true, str(int(steps[i, j])), ha="center",
                        va="center", fontsize=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = [v for v in (0.1, 0.2, 0.3, 0.5, 1, 2, 3, 5, 10) if ths[0] <= v <= ths[-1]]
    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
    ax.set_xticks([], minor=True)
    bt = [v for v in (1, 2, 3, 5, 10, 20, 30, 50, 100, 200)
          if bes[0] * be_true <= v <= bes[-1] * be_true]
    ax.set_yticks(bt, [f"{v:g}" for v in bt])
    ax.set_yticks([], minor=True)
    ax.plot(1.0, be_true, "k+", ms=10, mew=1.5)
    ax.plot(s.th_factor, s.be_table2 * be_true, "kx", ms=8, mew=1.5)
    ax.set_title(title, fontsize="medium")
    return {"code": code.tolist(),
            "steps": [[None if not np.isfinite(v) else int(v) for v in r] for r in steps]}


def _map_legend(fig: Figure) -> None:
    """What the colours and markers of a convergence map mean, on the figure itself."""
    handles = [Patch(color="#3a9d4a", label="converged to the truth (number: steps)"),
               Patch(color="#f5a742", label="converged elsewhere"),
               Patch(color="0.82", label="diverged or stopped"),
               Line2D([], [], color="k", marker="+", ls="", ms=9, label="the truth"),
               Line2D([], [], color="k", marker="x", ls="", ms=7, label="the paper's guess")]
    fig.legend(handles=handles, loc="outside lower center", ncols=5, fontsize="small",
               frameon=False)


def _log_edges(centres: np.ndarray) -> np.ndarray:
    """Edges of cells centred (in log space) on increasing positive ``centres``."""
    c = np.log(np.asarray(centres, dtype=float))
    if c.size == 1:
        return np.exp(c + np.array([-0.5, 0.5]))
    mid = 0.5 * (c[1:] + c[:-1])
    return np.exp(np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]]))


def _coarse_maps_figure(st: _Study, outcomes: Sequence[_Outcome], protocol: _Protocol) -> str:
    """Every aid (columns) and method (rows) on the coarse map."""
    s = st.settings
    k = s.aid_map_stride
    ths, bes = s.map_th_factors[::k], s.map_be_factors[::k]
    aids = ("plain", *protocol.aids)
    fig = Figure(figsize=(2.3 * len(aids) + 0.8, 6.8), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(METHODS), len(aids), sharex=True, sharey=True))
    for a, mt in enumerate(METHODS):
        for b, aid in enumerate(aids):
            outs = [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == aid
                    and o.method == mt and s.on_coarse_map(o.th, o.be)]
            n = sum(o.outcome == "truth" for o in outs)
            _map_panel(axes[a, b], st, outs, ths, bes,
                       f"{_SHORT[mt]}, {_wrap(aid)}: {n}/{len(outs)}", numbers=False)
            axes[a, b].title.set_fontsize("small")
        axes[a, 0].set_ylabel("be guess [N mm s^3]")
    for b in range(len(aids)):
        axes[-1, b].set_xlabel("th guess / th_true")
    _map_legend(fig)
    return st.figure(fig, protocol.file("maps_aids_coarse.png"))


def _maps(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
          protocol: _Protocol) -> dict[str, Any]:
    s = st.settings
    k = 1 if protocol.full_map else s.aid_map_stride
    ths, bes = s.map_th_factors[::k], s.map_be_factors[::k]
    result: dict[str, Any] = {"th_factors": ths.tolist(), "be_factors": bes.tolist(),
                              "axes": "code[i][j]: be factor i, th factor j; 2 truth, "
                                      "1 elsewhere, 0 diverged"}
    legend = (f"Guesses: th1 and th2 scaled by one factor ({s.map_th[0]:g}x-{s.map_th[1]:g}x) "
              f"against be ({s.map_be[0]:g}x-{s.map_be[1]:g}x the truth), both log-spaced, "
              f"{ths.size} x {bes.size}; {protocol.name}. Green: "
              "converged to the correct solution (darker: more steps, the number in the "
              "cell); orange: converged elsewhere; grey: diverged. +: the truth; x: the "
              "paper's guess (1.5 th_true, 2 be_true).")
    md = (["## 7. Maps of the convergence region", "", legend, ""] if protocol.paper else
          ["Maps with the initial state known, without and with the best aid:", "", legend,
           ""])
    for aid in ("plain",) + ((best,) if best else ()):
        fig = Figure(figsize=(12.0, 4.2), layout="constrained")
        axes = fig.subplots(1, len(METHODS), sharey=True)
        store = {}
        for ax, mt in zip(axes, METHODS, strict=True):
            outs = [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == aid
                    and o.method == mt]
            d = _stats(outs)
            store[mt] = _map_panel(ax, st, outs, ths, bes,
                                   f"{_SHORT[mt]}: {d['truth']}/{d['n']} to the truth",
                                   numbers=s.map_size <= 16)
            ax.set_xlabel("th guess / th_true")
        axes[0].set_ylabel("be guess [N mm s^3]")
        fig.suptitle(f"{protocol.name}; {aid}", fontsize="medium")
        _map_legend(fig)
        name = st.figure(fig, protocol.file(f"map_{_slug(aid)}.png"))
        result[aid] = store
        md += [f"![map {aid}]({name})", ""]
    st.md += md
    return result


def _wrap(name: str, width: int = 22) -> str:
    """An aid's name broken at its ``+`` into lines of about ``width`` characters."""
    lines = [""]
    for part in name.split("+"):
        if lines[-1] and len(lines[-1]) + len(part) + 1 > width:
            lines[-1] += "+"
            lines.append(part)
        else:
            lines[-1] += ("+" if lines[-1] else "") + part
    return "\n".join(lines)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_").lower()


# -- Figs. 9-10 ----------------------------------------------------------------------------


def _histories(st: _Study, states: list[str], correct: dict[str, float],
               outcomes: Sequence[_Outcome]) -> None:
    s = st.settings
    plain = [o for o in outcomes if o.aid == "plain" and o.grid != "truth"]
    starts: dict[tuple[float, float], dict[str, str]] = {}
    for o in plain:
        starts.setdefault((o.th, o.be), {})[o.method] = o.outcome
    paper = (s.th_factor, s.be_table2)

    def distance(k: tuple[float, float]) -> float:
        return math.hypot(math.log(k[0] / paper[0]), math.log(k[1] / paper[1]))

    all_truth = [k for k, v in starts.items()
                 if len(v) == len(METHODS) and all(x == "truth" for x in v.values())]
    n_else = {k: sum(x == "elsewhere" for x in v.values()) for k, v in starts.items()}
    most = max(n_else.values(), default=0)
    md = ["## 9. Iteration histories (the paper's Figs. 9-10)", ""]
    picks = []
    if all_truth:
        picks.append(("fig9_history_correct.png", min(all_truth, key=distance),
                      "every method converges to the correct solution"))
    else:
        md += ["No start on the grids sends all three methods to the correct solution; "
               "Fig. 9 shows the paper's start.", ""]
        picks.append(("fig9_history_correct.png", paper, "the paper's start"))
    if most > 0:
        k = min((k for k, v in n_else.items() if v == most), key=distance)
        picks.append(("fig10_history_other.png", k,
                      f"{most} method(s) converge to another solution"))
    else:
        md += ["No run converged to another solution; Fig. 10 shows the paper's start.", ""]
        picks.append(("fig10_history_other.png", paper, "the paper's start"))
    hist = {}
    for name, (th, be), why in picks:
        runs = {mt: st.estimate(st.guess(th, be), states, mt) for mt in METHODS}
        fig = _history_figure(runs, correct, f"th = {th:.3g} th_true, be0 = "
                              f"{be * st.truth['be'] * PAPER_BE_UNIT:.3g} N mm s^3: {why}")
        st.figure(fig, name)
        hist[name] = {"th": th, "be0": be * st.truth["be"], "why": why,
                      "runs": {mt: {"status": r.status, "steps": r.n_steps,
                                    "params": [h.params for h in r.history],
                                    "J/N": [h.cost for h in r.history]}
                               for mt, r in runs.items()}}
        md += [f"Start th = {th:.3g} th_true, be0 = {be * st.truth['be'] * PAPER_BE_UNIT:.3g} "
               f"N mm s^3 ({why}): "
               + "; ".join(f"{_SHORT[mt]} {r.status} in {r.n_steps} steps"
                           for mt, r in runs.items()) + ".", "", f"![{name}]({name})", ""]
    fig9 = picks[0][2] == "every method converges to the correct solution"
    fig10 = most > 0
    verdict = (f"Verdict on the paper's Figs. 9-10: a start from which every method reaches "
               f"the correct solution: **{'holds' if fig9 else 'does not hold'}**; a start "
               "from which methods converge to another solution (the paper: QL2 and TH): **"
               + ("holds" if fig10 else "does not hold") + "**"
               + (f" ({most} of 3 methods at the start shown)." if fig10 else "."))
    hist["verdict"] = verdict
    md += [verdict, ""]
    st.results["histories"] = hist
    st.md += md


def _history_figure(runs: Mapping[str, Estimate], correct: Mapping[str, float],
                    title: str) -> Figure:
    names = list(correct)
    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for k, (mt, r) in enumerate(runs.items()):
        ph = r.parameter_history
        # markers and dashes differ per method: converging runs lie on one another
        style = dict(marker="os^"[k % 3], ls=("-", "--", ":")[k % 3], ms=4 - k % 3, lw=1.0,
                     color=f"C{k}", label=_SHORT.get(mt, mt), mfc="none" if k else None)
        for ax, nm in zip(axes, names, strict=False):
            ax.plot(np.arange(ph[nm].size), ph[nm] / correct[nm], **style)
        cost = np.array([r.cost_initial] + [h.cost for h in r.history])
        ok = np.isfinite(cost) & (cost > 0)
        axes[3].semilogy(np.arange(cost.size)[ok], cost[ok], **style)
    for ax, nm in zip(axes, names, strict=False):
        ax.axhline(1.0, color="0.3", lw=0.6)
        ax.set_ylabel(f"{nm} / correct")
        ax.set_xlabel("step (0: guess)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    axes[3].set_ylabel("J/N")
    axes[3].set_xlabel("step (0: guess)")
    axes[3].grid(alpha=0.3, which="both")
    axes[3].legend(fontsize="small")
    fig.suptitle(title)
    return fig


# -- the paper's conclusions ---------------------------------------------------------------


def _compare(outs: Sequence[_Outcome], count: str = "steps") -> dict[str, Any]:
    """Starts reaching the truth and the median of one count per method over a set of starts.

    ``count`` is a field of the runs (:data:`COUNTS`); the medians are over
    the starts where both methods compared reach the truth.
    """
    by = {mt: {(o.th, o.be): o for o in outs if o.method == mt} for mt in METHODS}
    counts = {mt: sum(o.outcome == "truth" for o in by[mt].values()) for mt in METHODS}
    anywhere = {mt: sum(o.outcome != "diverged" for o in by[mt].values()) for mt in METHODS}

    def steps(a: str, b: str) -> dict[str, Any]:
        common = [k for k in by[a] if k in by[b] and by[a][k].outcome == "truth"
                  and by[b][k].outcome == "truth"]
        if not common:
            return {"n": 0}
        return {"n": len(common),
                a: float(np.median([getattr(by[a][k], count) for k in common])),
                b: float(np.median([getattr(by[b][k], count) for k in common]))}

    return {"n": len(by["ql2"]), "truth": counts, "converged": anywhere, "count": count,
            "steps": {"th_vs_ql2": steps("tangent-hyperbolas", "ql2"),
                      "kogan_vs_ql2": steps("kogan", "ql2"),
                      "kogan_vs_th": steps("kogan", "tangent-hyperbolas")}}


def _claims(c: dict[str, Any]) -> dict[str, str]:
    """``holds`` / ``does not hold`` / ``partly`` / ``not testable`` for each claim."""
    t = c["truth"]
    q, th, kg = t["ql2"], t["tangent-hyperbolas"], t["kogan"]

    def steps_claim(key: str, fast: str, slow: str) -> str:
        d = c["steps"][key]
        if not d["n"]:
            return "not testable"
        if d[fast] == d[slow]:
            return "equal"
        return "holds" if d[fast] < d[slow] else "does not hold"

    if q == th == kg == 0:
        wider = "not testable"
    else:
        wins = (th > q) + (kg > q)
        wider = {2: "holds", 1: "partly"}.get(wins, "does not hold")
    s1, s2 = steps_claim("th_vs_ql2", "tangent-hyperbolas", "ql2"), \
        steps_claim("kogan_vs_ql2", "kogan", "ql2")
    fewer = s1 if s1 == s2 else ("partly" if "holds" in (s1, s2) else
                                 ("does not hold" if "does not hold" in (s1, s2)
                                  else "equal" if "equal" in (s1, s2) else "not testable"))
    kr = "not testable" if th == kg == 0 else (
        "holds" if kg > th else "equal" if kg == th else "does not hold")
    ks = steps_claim("kogan_vs_th", "kogan", "tangent-hyperbolas")
    return {"wider_range": wider, "fewer_steps": fewer, "kogan_wider_than_th": kr,
            "kogan_fewer_steps_than_th": ks}


def _describe(name: str, c: dict[str, Any], v: dict[str, str]) -> str:
    t = c["truth"]
    n = c["n"]
    parts = [f"{name} ({n} starts): QL2 reaches the correct solution from {t['ql2']}, "
             f"TH from {t['tangent-hyperbolas']}, Kogan from {t['kogan']} (converged anywhere: "
             f"{c['converged']['ql2']}, {c['converged']['tangent-hyperbolas']}, "
             f"{c['converged']['kogan']})"]
    for key, a, b in (("th_vs_ql2", "tangent-hyperbolas", "ql2"),
                      ("kogan_vs_ql2", "kogan", "ql2"),
                      ("kogan_vs_th", "kogan", "tangent-hyperbolas")):
        d = c["steps"][key]
        if d["n"]:
            parts.append(f"median steps {_SHORT[a]} {d[a]:g} vs {_SHORT[b]} {d[b]:g} over the "
                         f"{d['n']} starts where both do")
    return "; ".join(parts) + (f". Wider range: {v['wider_range']}; fewer steps: "
                               f"{v['fewer_steps']}; Kogan ahead of TH in range: "
                               f"{v['kogan_wider_than_th']}, in steps: "
                               f"{v['kogan_fewer_steps_than_th']}.")


def _verdict(st: _Study, outcomes: Sequence[_Outcome]) -> None:
    s = st.settings
    sets: list[tuple[str, str, list[_Outcome]]] = []
    paper_be = [b for b in s.be_line if any(math.isclose(b, p) for p in s.be_paper)]
    sets.append(("paper_grid", f"the paper's grid at th = {s.th_factor:g} th_true",
                 [o for o in outcomes if o.grid == "line" and o.aid == "plain"
                  and any(math.isclose(o.be, b) for b in paper_be)]))
    if len(s.be_line) > len(s.be_paper):
        sets.append(("line", f"the finer be grid at th = {s.th_factor:g} th_true",
                     [o for o in outcomes if o.grid == "line" and o.aid == "plain"]))
    if s.th_extra is not None:
        sets.append(("line_extra", f"the finer be grid at th = {s.th_extra:g} th_true",
                     [o for o in outcomes if o.grid == "line_extra" and o.aid == "plain"]))
    sets.append(("map", f"the {s.map_size} x {s.map_size} map",
                 [o for o in outcomes if o.grid == "map" and o.aid == "plain"]))
    verdict: dict[str, Any] = {}
    sentences = []
    for key, name, outs in sets:
        c = _compare(outs)
        v = _claims(c)
        by_count = {}
        for count in COUNTS:
            cc = _compare(outs, count)
            by_count[count] = {"comparison": cc, "claims": _claims(cc)}
        verdict[key] = {"comparison": c, "claims": v, "by_count": by_count}
        sentences.append(_describe(name[0].upper() + name[1:], c, v))
    overall = {}
    for claim in ("wider_range", "fewer_steps", "kogan_wider_than_th",
                  "kogan_fewer_steps_than_th"):
        seen = [verdict[k]["claims"][claim] for k, _, _ in sets
                if verdict[k]["claims"][claim] != "not testable"]
        overall[claim] = ("not testable" if not seen else seen[0] if len(set(seen)) == 1
                          else "mixed")
    verdict["overall"] = overall
    words = {"wider_range": "the third-order methods converge from a wider range of guesses "
                            "than QL2",
             "fewer_steps": "they need fewer steps than QL2",
             "kogan_wider_than_th": "Kogan converges from a wider range than tangent "
                                    "hyperbolas",
             "kogan_fewer_steps_than_th": "Kogan needs fewer steps than tangent hyperbolas"}
    summary = "; ".join(f"{words[k]}: **{v}**" for k, v in overall.items())
    paragraph = ("Do the paper's conclusions hold on our model? Measured on the plain "
                 "procedures, per set of starts (\"not testable\": no run of the methods "
                 "compared reached the correct solution there; \"equal\": the same count or "
                 "median; \"mixed\": the sets disagree). "
                 + " ".join(sentences) + f" Overall: {summary}.")
    verdict["paragraph"] = paragraph
    rows = []
    for key, name, _ in sets:
        for count, label in COUNTS.items():
            cc = verdict[key]["by_count"][count]
            med = {k: d for k, d in cc["comparison"]["steps"].items()}
            meds = "; ".join(
                f"{_SHORT[a]} {d[a]:.3g} vs {_SHORT[b]} {d[b]:.3g} (n = {d['n']})"
                for k, (a, b) in (("th_vs_ql2", ("tangent-hyperbolas", "ql2")),
                                  ("kogan_vs_ql2", ("kogan", "ql2")),
                                  ("kogan_vs_th", ("kogan", "tangent-hyperbolas")))
                for d in [med[k]] if d["n"])
            rows.append([name, label, cc["claims"]["fewer_steps"],
                         cc["claims"]["kogan_fewer_steps_than_th"], meds or "-"])
    by_count_text = _md_table(["starts", "count", "third order cheaper than QL2",
                               "Kogan cheaper than TH", "medians"], rows)
    verdict["by_count_table"] = by_count_text
    st.results["verdict"] = verdict
    st.md += ["## 10. The paper's conclusions, tested", "", paragraph, "",
              "The cost claims on each count (the range claims do not depend on the count): "
              "steps are the paper's count (section 5).", "", by_count_text, ""]
    st.say("\n" + paragraph + "\n\n" + by_count_text)


# -- output --------------------------------------------------------------------------------


def _write(st: _Study) -> dict[str, Any]:
    """Write ``results.json`` and ``report.md``; returns what ``results.json`` holds."""
    t = st.timings
    st.md += ["## Timings", "",
              _md_table(["stage", "wall time [s]"], [[k, f"{v:.1f}"] for k, v in t.items()]),
              ""]
    if st.notes:
        st.md += ["Notes: " + "; ".join(st.notes) + ".", ""]
    doc = _clean(st.results)
    atomic_write_text(st.out / "results.json", json.dumps(doc, indent=1, allow_nan=False))
    atomic_write_text(st.out / "report.md", "\n".join(st.md))
    return doc


def _md_table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(str(h) for h in head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _num(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:g}"


def _clean(obj: Any) -> Any:
    """JSON-ready: numpy scalars and arrays to Python, non-finite floats to None."""
    return to_jsonable(obj, strict=True)

