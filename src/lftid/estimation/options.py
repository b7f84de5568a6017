"""The options of an estimation, in one place: their defaults and their checks.

:func:`lftid.estimate`, the engine's stopping rules and the configuration's
``[estimate]`` table all take their defaults from :data:`DEFAULTS`, so that
a default changed here changes everywhere (the paper's stopping rule:
``tol = 1e-3`` on the relative change of the parameters).
:class:`EstimateOptions` is the frozen, checked form of the keyword
arguments of :func:`lftid.estimate`: the checks that need no model are made
once, when it is built; the aids given as ``True`` or a count become their
objects. :class:`Stopping` and :class:`Analysis` are the parts the engine
reads.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..names import shown
from .budget import parse_memory_limit
from .covariance import coloured_convention
from .globalization import Backtracking, Blend, Continuation, LevenbergMarquardt, Segments
from .strategy import AUTO, Auto

__all__ = ["DEFAULTS", "Analysis", "EstimateDefaults", "EstimateOptions", "Stopping"]


@dataclass(frozen=True)
class EstimateDefaults:
    """Default options of :func:`lftid.estimate` (see its docstring for each).

    Attributes
    ----------
    method : str
        The procedure (``"ql2"``, the classic quasi-linearization).
    estimate_x0 : str
        Which initial states to estimate (``"none"``).
    refine : int
        Integration substeps per sample interval of the fixed RK4 grid.
    max_step : float or None
        Longest integration step [s] (``None``: the sample interval / refine).
    tol : float
        The paper's stopping rule: largest relative change of the estimated
        parameters over an iteration.
    stop : str
        ``"parameters"`` (the paper's rule) or ``"cost"``.
    cost_tol : float
        Relative change of ``J/N`` for ``stop="cost"``.
    max_steps : int
        Most linear least-squares solves.
    blowup : float
        Diverged when ``J/N`` exceeds this multiple of the initial one.
    coloured_residuals : bool or str
        Correct the Cramer-Rao bounds for coloured residuals: ``True`` or
        ``"morelli-klein"``, ``"sidpac"`` (:mod:`.covariance`).
    rcond_warning : float
        Warn when the Rcond of ``V`` falls below it.
    auto_rcond : float
        Smallest scaled Rcond kept by ``estimate_x0="auto"``.
    start : str
        The first trajectory (``"simulation"``, the paper's).
    aids : str
        ``"auto"``: the automatic strategy of :mod:`.strategy` (the plain
        procedure first; aids and restarts only where it fails);
        ``"none"``: the paper's procedures exactly.
    """

    method: str = "ql2"
    estimate_x0: str = "none"
    refine: int = 4
    max_step: float | None = None
    tol: float = 1e-3
    stop: str = "parameters"
    cost_tol: float = 1e-8
    max_steps: int = 100
    blowup: float = 1e8
    coloured_residuals: bool = False
    rcond_warning: float = 1e-12
    auto_rcond: float = 1e-10
    start: str = "simulation"
    aids: str = "auto"


#: The defaults every entry point uses.
DEFAULTS = EstimateDefaults()


@dataclass(frozen=True)
class Stopping:
    """Stopping and divergence rules.

    Attributes
    ----------
    rule : {"parameters", "cost"}
        ``"parameters"`` (the paper's): max relative change of the estimated
        parameters over an iteration ``<= tol``. ``"cost"``: relative change
        of the linear solution's ``J/N`` over an iteration ``<= cost_tol``.
    tol, cost_tol : float
    max_steps : int
        Most linear least-squares solves.
    blowup : float
        Diverged when ``J/N`` of a step exceeds ``blowup`` times the initial one.
    bounds : dict of str to (float, float)
        Diverged when an estimated parameter leaves its bounds.
    """

    rule: str = DEFAULTS.stop
    tol: float = DEFAULTS.tol
    cost_tol: float = DEFAULTS.cost_tol
    max_steps: int = DEFAULTS.max_steps
    blowup: float = DEFAULTS.blowup
    bounds: dict[str, tuple[float, float]] | None = None


@dataclass(frozen=True)
class Analysis:
    """What to compute besides the estimate.

    Attributes
    ----------
    ml : bool
        Maximum-likelihood weighting, ``Q = R^-1`` renewed every iteration.
    coloured : str or None
        The convention of the coloured-residual correction of the Cramer-Rao
        bounds (:data:`~.covariance.COLOURED_CONVENTIONS`); ``None``: white.
    rcond_warning : float
        Warn when the Rcond of the scaled V falls below this.
    auto_x0 : float or None
        ``estimate_x0="auto"``: least Rcond of the scaled V allowed.
    """

    ml: bool = False
    coloured: str | None = None
    rcond_warning: float = DEFAULTS.rcond_warning
    auto_x0: float | None = None


@dataclass(frozen=True)
class EstimateOptions:
    """The keyword arguments of :func:`lftid.estimate`, checked (see its docstring).

    Built by :func:`lftid.estimate` from its keywords; the defaults are those
    of :data:`DEFAULTS`. ``damping=True`` and ``levenberg_marquardt=True``
    become :class:`Backtracking` and :class:`LevenbergMarquardt` with their
    defaults, ``segments=n`` a :class:`Segments` of ``n``; ``False`` is
    ``None``. The checks that need the model (names, bounds against the
    guesses, weights against the outputs) are made where the problem is
    built.

    Raises
    ------
    ValueError, TypeError
        An option out of its range or of the wrong kind.
    """

    free: Sequence[str] | None = None
    x0: Any = None
    estimate_x0: Any = DEFAULTS.estimate_x0
    method: Any = DEFAULTS.method
    weights: Any = None
    refine: int = DEFAULTS.refine
    max_step: float | None = DEFAULTS.max_step
    tol: float = DEFAULTS.tol
    stop: str = DEFAULTS.stop
    cost_tol: float = DEFAULTS.cost_tol
    max_steps: int = DEFAULTS.max_steps
    bounds: Mapping[str, tuple[float, float]] | None = None
    blowup: float = DEFAULTS.blowup
    coloured_residuals: bool | str = DEFAULTS.coloured_residuals
    rcond_warning: float = DEFAULTS.rcond_warning
    auto_rcond: float = DEFAULTS.auto_rcond
    damping: Backtracking | None = None
    levenberg_marquardt: LevenbergMarquardt | None = None
    segments: Segments | None = None
    start: str | Blend = DEFAULTS.start
    continuation: Continuation | None = None
    aids: Any = DEFAULTS.aids
    memory_limit: Any = None
    # states fed in from their measurements (lftid.estimation.measured)
    measured_states: Any = None
    callback: Callable[[Any], None] | None = field(default=None, compare=False)
    per_record: Any = None
    # "process": the filter error method (lftid.estimation.filter_error), F's guess,
    # and its filter: "steady" or "extended"
    noise: str = "measurement"
    process_noise: Any = None
    gain: str = "steady"
    noise_starts: int = 1

    def __post_init__(self):
        # bytes; None: the default share of the memory available (see .budget)
        object.__setattr__(self, "memory_limit", parse_memory_limit(self.memory_limit))
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise ValueError("`max_steps` must be a positive integer, got "
                             f"{shown(self.max_steps)}.")
        object.__setattr__(self, "max_steps", int(self.max_steps))
        if self.continuation is not None and not isinstance(self.continuation, Continuation):
            raise TypeError("`continuation` must be a Continuation.")
        object.__setattr__(self, "segments", _segments(self.segments))
        object.__setattr__(self, "damping", _aid(self.damping, Backtracking, "damping"))
        object.__setattr__(self, "levenberg_marquardt",
                           _aid(self.levenberg_marquardt, LevenbergMarquardt,
                                "levenberg_marquardt"))
        object.__setattr__(self, "aids", _strategy(self.aids))
        coloured_convention(self.coloured_residuals)  # a clear error for a bad value
        if self.aids == "none" and self.explicit_aids:
            given = ", ".join(self.explicit_aids)
            raise ValueError(f"`aids='none'` asks for the plain procedure, but {given} "
                             f"{'is' if len(self.explicit_aids) == 1 else 'are'} given too; "
                             "leave `aids` at its default to use the aids given.")

    @property
    def explicit_aids(self) -> list[str]:
        """The aids given one by one (they replace the automatic choice)."""
        given = [k for k in ("damping", "levenberg_marquardt", "segments", "continuation")
                 if getattr(self, k) is not None]
        return given + (["start"] if self.start != "simulation" else [])

    def without(self, **changes: Any) -> EstimateOptions:
        """The options with aids taken off (``changes``), for a driver's inner runs.

        What is left runs as given: where no aid is left, the plain
        procedure (never the automatic strategy again).
        """
        out = replace(self, **changes)
        return out if out.explicit_aids else replace(out, aids="none")

    @property
    def strategy(self) -> Auto | None:
        """The automatic strategy to run, or None (plain, or the aids given)."""
        return self.aids if isinstance(self.aids, Auto) and not self.explicit_aids else None

    def check(self) -> None:
        """The checks of the numbers, in the order :func:`lftid.estimate` has made them."""
        for name, value in (("tol", self.tol), ("cost_tol", self.cost_tol),
                            ("blowup", self.blowup)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"`{name}` must be a positive number, got {shown(value)}.")
        if self.stop not in ("parameters", "cost"):
            raise ValueError(f"`stop` must be 'parameters' or 'cost', got {self.stop!r}.")
        if self.ml and self.weights != "ml":
            raise ValueError(f"`weights` must be an array or 'ml', got {self.weights!r}.")
        for name, value in (("rcond_warning", self.rcond_warning),
                            ("auto_rcond", self.auto_rcond)):
            if not (np.isfinite(value) and 0 < value < 1):
                raise ValueError(f"`{name}` must be in (0, 1), got {shown(value)}.")

    @property
    def ml(self) -> bool:
        """Maximum-likelihood weighting (``weights="ml"``)."""
        return isinstance(self.weights, str)

    @property
    def auto_x0(self) -> bool:
        """``estimate_x0="auto"``."""
        return isinstance(self.estimate_x0, str) and self.estimate_x0 == "auto"

    @property
    def globalized(self) -> bool:
        """Whether a merit test on the re-simulated cost judges the steps."""
        return self.damping is not None or self.levenberg_marquardt is not None

    def stopping(self, bounds: dict[str, tuple[float, float]] | None) -> Stopping:
        """The engine's stopping rules, with the bounds checked against the model."""
        return Stopping(rule=self.stop, tol=float(self.tol), cost_tol=float(self.cost_tol),
                        max_steps=int(self.max_steps), blowup=float(self.blowup),
                        bounds=bounds)

    def analysis(self) -> Analysis:
        """What the engine computes besides the estimate."""
        return Analysis(ml=self.ml, coloured=coloured_convention(self.coloured_residuals),
                        rcond_warning=float(self.rcond_warning),
                        auto_x0=float(self.auto_rcond) if self.auto_x0 else None)


def _aid(value: object, cls: type, name: str) -> object:
    if value is True:
        return cls()
    if value is None or value is False:
        return None
    if not isinstance(value, cls):
        raise TypeError(f"`{name}` must be a {cls.__name__} or True.")
    return value


def _strategy(value: object) -> Auto | str:
    if isinstance(value, Auto):
        return value
    if value == "auto":
        return AUTO
    if value == "none":
        return "none"
    raise ValueError(f"`aids` must be 'auto', 'none' or an Auto, got {value!r}.")


def _segments(value: object) -> Segments | None:
    if value is None or value is False:
        return None
    return value if isinstance(value, Segments) else Segments(count=int(value))
