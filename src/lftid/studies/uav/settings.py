"""What the study runs: the procedures, the globalization aids, the grid sizes
(:class:`StudySettings`) and the protocols (how a set of sweeps treats the
initial state).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from lftid.cases.generic_uav import UAV_BE_TRUE
from lftid.estimation.globalization import Continuation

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

#: Globalization aids as keyword arguments of :func:`lftid.estimate`.
AIDS: dict[str, Callable[[], dict[str, Any]]] = {
    "plain": lambda: {"aids": "none"},
    # lftid's default: the plain procedure, aids and restarts only where it fails
    "auto": lambda: {"aids": "auto"},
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

#: Integrator of the limit-cycle simulations (``simulate(integrator=...)``), on a
#: 2000 Hz grid.
LCO_INTEGRATOR = "RK4"


def _factors(start: float, stop: float, step: float) -> tuple[float, ...]:
    """``start, start + step, ..., stop``, rounded so that grid values compare equal."""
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
        Points per axis of the 2-D map (11; 15 in :meth:`complete`).
    map_th, map_be : (float, float)
        Ranges of the map's factors (log-spaced).
    aids : tuple of str
        Keys of :data:`AIDS` compared with the plain procedures in the
        paper's protocol (IC set 3 from x0 = 0): lftid's default strategy
        and the explicit aid that did best in the complete comparison.
    known_x0_aids : tuple of str
        The same with the data's initial state known; that protocol runs on
        the be line and the coarse map only.
    aid_map_stride : int
        Every aid runs on every ``aid_map_stride``-th point of each map axis
        (the coarse map); the plain procedures on all of them.
    best_aid_whole_map : bool
        Also run the best aid on the rest of the map, and judge the
        globalization target there (:meth:`complete`); otherwise it is judged
        on the coarse map.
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
    map_size: int = 11
    map_th: tuple[float, float] = (0.3, 3.0)
    map_be: tuple[float, float] = (0.3, 5.0)
    # lftid's default strategy and the best explicit aid of the complete comparison
    aids: tuple[str, ...] = ("auto", "continuation+backtracking+LM+bounds")
    known_x0_aids: tuple[str, ...] = ("fine continuation+backtracking+LM+bounds",)
    aid_map_stride: int = 2
    best_aid_whole_map: bool = False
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
    def complete(cls) -> StudySettings:
        """The complete comparison (``lftid demo --complete``): a 15 x 15 map, five aids.

        About three times the default's estimations (2535 against some 1200).
        """
        return cls(map_size=15, aids=("auto", "backtracking+LM", "backtracking+LM+bounds",
                                      "continuation", "continuation+backtracking+LM+bounds"),
                   best_aid_whole_map=True)

    @classmethod
    def quick(cls) -> StudySettings:
        """A much smaller study (tests): the paper's grid only, a 3 x 3 map, one aid."""
        return cls(be_line=cls.be_paper, th_extra=None, map_size=3, aids=("LM",),
                   known_x0_aids=("LM",), best_aid_whole_map=True,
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


def _slug(name: str) -> str:
    """``name`` as a file-name part: lower case, other characters as ``_``."""
    return "".join(c if c.isalnum() else "_" for c in name).strip("_").lower()
