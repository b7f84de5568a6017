"""Problem families for basins of convergence: data, a truth and a grid of poor guesses.

A :class:`Family` is one identification problem: a model, its records
(simulated with noise, or real), the true parameters and initial states,
the parameters estimated, and a 7 x 7 grid of poor guesses: the parameters
of :attr:`Family.axes` ``[0]`` multiplied by a factor ``a``, those of
``axes[1]`` by ``b``, both over :meth:`Family.factors` (0.5x-2x,
log-spaced), every other estimated parameter by its
:attr:`Family.fixed_scale`. A run reaches the truth
(:meth:`Family.reached_truth`) when it converged within ``rtol`` of
:attr:`Family.reference`, the least-squares solution of the family's data
next to the truth (for simulated data it differs from the truth by the
noise's scatter only; for real data it is the truth).

The families (:data:`FAMILY_NAMES`, built by :func:`family`):

* ``"cubic-damper"``: :mod:`~lftid.cases.cubic_damper`, 30 s, 601 samples,
  noise 0.01 [m, m/s]; ``k`` x a, ``be`` x b.
* ``"section2-cubic"``, ``"section2-freeplay"``, ``"section3-cubic"``,
  ``"section3-freeplay"``: the typical sections of
  :mod:`~lftid.cases.sections`, 4 s at 100 Hz, noise
  :data:`~lftid.cases.sections.SECTION_NOISE`; the two springs of the
  linear part x a, x b (``kh, ka`` for 2 DOF, ``ka, kb`` for 3 DOF), the
  element's parameters at twice the truth (cubic) or the gap at 1.5 times
  it and its spring at the truth (freeplay).
* ``"pendulum"``: :mod:`~lftid.cases.pendulum`, 10 s at 40 Hz, noise
  0.005 rad; ``w2`` x a, ``c`` x b.
* ``"hfb320"``: the HFB-320 flight test (:mod:`~lftid.cases.hfb320`, real
  data, needs the shared data folder); the six lift and drag derivatives
  ``CD*, CL*`` x a, the five pitching-moment derivatives ``Cm*`` x b; the
  initial state held at ``HFB320_X0`` and none estimated, maximum-
  likelihood weighting (the book's and ``examples/hfb320.toml``'s setup).
  Its truth is the estimate from ``HFB320_START`` at ``tol = 1e-8``.
* ``"generic-uav"``: the paper's protocol on the generic UAV
  (:mod:`~lftid.cases.generic_uav`, 38 states, 101 noise-free samples of
  the pitch rate): ``th1`` and ``th2`` x a (the paper's ``th`` of Table 4),
  ``be`` x b. (With ``th1`` x a, ``th2`` x b and ``be`` at twice the truth
  plain Kogan converged from three of four probed guesses, (a, b) = (0.5,
  0.5), (0.5, 2) and (1, 0.5), to other minima of 9 to 70 times the
  reference's ``J/N``, which the automatic strategy keeps by its invariant);
  the four initial states of the study's IC set 3 (``xi14, xi13, xi7,
  xi12``, chosen by the study by Rcond; docs/uav-study.md, "Table 3") estimated from
  zero, the other 34 held at zero. Its reference is that set's correct
  solution (Kogan from the truth at ``tol = 1e-8``, as the study's Table 3),
  ``be`` 13 % below the truth. Building it takes some 10 s.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ..estimation import estimate
from ..estimation.result import Estimate
from ..models.base import Model
from ..record import Record
from .cubic_damper import CUBIC_DAMPER_TRUE, CUBIC_DAMPER_X0, cubic_damper, cubic_damper_record
from .generic_uav import generic_uav, uav_paper_data
from .hfb320 import HFB320_START, HFB320_X0, hfb320_model, load_hfb320
from .pendulum import (
    PENDULUM_NOISE,
    PENDULUM_TRUE,
    PENDULUM_X0,
    pendulum,
    pendulum_record,
)
from .sections import (
    SECTION_NOISE,
    section_model,
    section_record,
    section_truth,
    section_x0,
)

__all__ = ["FAMILY_NAMES", "Family", "family"]

#: The initial states of the generic UAV's IC set 3 (the study's choice).
UAV_IC_SET3 = ("xi14", "xi13", "xi7", "xi12")


def _frozen(mapping: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping))


def _vectors(arrays: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    out = []
    for a in arrays:
        v = np.array(a, dtype=float)
        v.setflags(write=False)
        out.append(v)
    return tuple(out)


@dataclass(frozen=True, eq=False)
class Family:
    """One identification problem with a defined grid of poor guesses.

    Attributes
    ----------
    name : str
        E.g. ``"section2-cubic"``.
    description : str
        One line, for tables.
    model : Model
    records : tuple of Record
    truth : mapping of str to float
        True value of every model parameter (for real data a tight
        reference estimate, see the module docstring); the grid's guesses
        are multiples of it.
    x0_true : tuple of ndarray, each shape (n,)
        The true initial state of each record.
    free : tuple of str
        The estimated parameters.
    axes : (tuple of str, tuple of str)
        The parameters multiplied by the first and by the second grid factor.
    fixed_scale : mapping of str to float
        The multipliers of the truth of the other free parameters (1 where
        absent).
    estimate_x0 : str or tuple of str
        The initial states estimated (``"all"``, ``"none"`` or names), the
        same for every record.
    reference : mapping of str to float, optional
        The least-squares solution next to the truth, what
        :meth:`reached_truth` measures against; default :attr:`truth`.
    rtol : float
        Default tolerance of :meth:`reached_truth`, relative to the
        reference: far above the spread of the converged runs around it
        (below 5e-4 on every family's grid, 2e-5 but for the flight test
        and the UAV) and far below the distance to the other stationary
        points found there (6 % and more, all with a larger cost).
    x0_given : tuple of ndarray, optional
        The value of the initial states that are not estimated, per record
        (default zeros).
    measured : tuple of str, optional
        The states an output measures directly: by default those with an
        output of the same name (true of every built-in family).
    options : mapping
        Other keywords of :func:`lftid.estimate` that belong to the problem
        (``weights="ml"`` for the flight test); :meth:`run` passes them.
    """

    name: str
    description: str
    model: Model
    records: tuple[Record, ...]
    truth: Mapping[str, float]
    x0_true: tuple[np.ndarray, ...]
    free: tuple[str, ...]
    axes: tuple[tuple[str, ...], tuple[str, ...]]
    fixed_scale: Mapping[str, float]
    estimate_x0: str | tuple[str, ...] = "all"
    reference: Mapping[str, float] | None = None
    rtol: float = 1e-2
    x0_given: tuple[np.ndarray, ...] | None = None
    measured: tuple[str, ...] | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        m = self.model
        names = set(m.parameter_names)
        set_ = functools.partial(object.__setattr__, self)
        set_("records", tuple(self.records))
        set_("free", tuple(self.free))
        set_("axes", (tuple(self.axes[0]), tuple(self.axes[1])))
        if not isinstance(self.estimate_x0, str):
            set_("estimate_x0", tuple(self.estimate_x0))
        missing = names - set(self.truth)
        if missing:
            raise ValueError(f"{self.name}: `truth` lacks {sorted(missing)}.")
        on_axes = [p for ax in self.axes for p in ax]
        bad = [p for p in (*self.free, *self.fixed_scale) if p not in names]
        bad += [p for p in on_axes if p not in self.free]
        bad += [p for p in self.fixed_scale if p in on_axes or p not in self.free]
        if bad or len(set(on_axes)) != len(on_axes):
            raise ValueError(f"{self.name}: `axes` and `fixed_scale` must name distinct free "
                             f"parameters of the model; check {sorted(set(bad))}.")
        n = len(self.records)
        given = self.x0_given if self.x0_given is not None else [np.zeros(m.n_states)] * n
        if len(self.x0_true) != n or len(given) != n:
            raise ValueError(f"{self.name}: one `x0_true` and `x0_given` per record.")
        set_("x0_true", _vectors(self.x0_true))
        set_("x0_given", _vectors(given))
        ref = self.truth if self.reference is None else self.reference
        set_("truth", _frozen({k: float(v) for k, v in self.truth.items()}))
        set_("reference", _frozen({k: float(v) for k, v in ref.items()}))
        set_("fixed_scale", _frozen(self.fixed_scale))
        set_("options", _frozen(self.options))
        if self.measured is None:
            set_("measured", tuple(s for s in m.state_names if s in m.output_names))
        odd = [s for s in self.measured or () if s not in m.state_names
               or any(s not in rec.output_names for rec in self.records)]
        if odd:
            raise ValueError(f"{self.name}: `measured` names {odd}, which are not states "
                             "measured by an output of the same name in every record.")

    # -- the grid ----------------------------------------------------------------------

    def factors(self, n: int = 7) -> np.ndarray:
        """The grid's factors on each axis: ``np.geomspace(0.5, 2.0, n)``."""
        return np.geomspace(0.5, 2.0, n)

    def guess(self, a: float, b: float) -> dict[str, float]:
        """The guess at grid point ``(a, b)``.

        The truth, with the parameters of ``axes[0]`` multiplied by ``a``,
        those of ``axes[1]`` by ``b``, the other free ones by their
        :attr:`fixed_scale`; parameters that are not free stay at the truth.
        """
        out = dict(self.truth)
        for p in self.axes[0]:
            out[p] *= a
        for p in self.axes[1]:
            out[p] *= b
        for p, s in self.fixed_scale.items():
            out[p] *= s
        return out

    def _x0_estimated(self, r: int) -> np.ndarray:
        """Mask of the estimated initial states of record ``r``."""
        names = self.model.state_names
        e = self.estimate_x0
        if e == "all":
            return np.ones(len(names), dtype=bool)
        if e == "none":
            return np.zeros(len(names), dtype=bool)
        return np.array([s in e for s in names])

    def x0_from_zero(self) -> list[np.ndarray]:
        """Per record: the estimated initial states at zero, the others at :attr:`x0_given`."""
        assert self.x0_given is not None
        return [np.where(self._x0_estimated(r), 0.0, self.x0_given[r])
                for r in range(len(self.records))]

    def x0_from_truth(self) -> list[np.ndarray]:
        """Per record: the estimated initial states at :attr:`x0_true`, the others at
        :attr:`x0_given`."""
        assert self.x0_given is not None
        return [np.where(self._x0_estimated(r), self.x0_true[r], self.x0_given[r])
                for r in range(len(self.records))]

    def x0_from_measurements(self) -> list[np.ndarray]:
        """Per record: :meth:`x0_from_zero`, with the estimated states an output
        measures (:attr:`measured`) at that output's first measured sample."""
        out = self.x0_from_zero()
        states = self.model.state_names
        for r, rec in enumerate(self.records):
            est = self._x0_estimated(r)
            for s in self.measured or ():
                i, j = states.index(s), rec.output_names.index(s)
                if est[i] and rec.y is not None:
                    ok = np.flatnonzero(rec.mask[:, j]) if rec.mask is not None else [0]
                    if len(ok):
                        out[r][i] = rec.y[ok[0], j]
        return out

    # -- runs --------------------------------------------------------------------------

    def tolerance(self, rtol: float | None = None) -> dict[str, float]:
        """The absolute tolerance per free parameter: ``rtol |reference|``."""
        rt = self.rtol if rtol is None else float(rtol)
        assert self.reference is not None
        return {p: rt * abs(self.reference[p]) for p in self.free}

    def reached_truth(self, estimate: Estimate, rtol: float | None = None) -> bool:
        """Whether a run converged to the reference (the truth for real data).

        Converged, and every free parameter within ``rtol`` (default
        :attr:`rtol`) of the reference, relative.
        """
        if not estimate.converged:
            return False
        assert self.reference is not None
        tol = self.tolerance(rtol)
        return all(math.isfinite(estimate.params[p])
                   and abs(estimate.params[p] - self.reference[p]) <= tol[p]
                   for p in self.free)

    def run(self, guess: Mapping[str, float], method: str = "kogan", start: str = "zero",
            **keywords: Any) -> Estimate:
        """One estimation of the family's free parameters, overflow warnings silenced.

        Parameters
        ----------
        guess : mapping of str to float
            The parameter guesses: ``family.guess(a, b)`` for a point of
            the grid, :attr:`truth` for a start at the truth.
        method : str
            The procedure.
        start : {"zero", "measured", "true"}
            The initial-state guesses: :meth:`x0_from_zero`,
            :meth:`x0_from_measurements` or :meth:`x0_from_truth`.
        **keywords
            Further keywords of :func:`lftid.estimate` (they override
            :attr:`options`).

        Returns
        -------
        Estimate
        """
        x0s: dict[str, Callable[[], list[np.ndarray]]] = {
            "zero": self.x0_from_zero, "measured": self.x0_from_measurements,
            "true": self.x0_from_truth}
        if start not in x0s:
            raise ValueError(f"`start` must be one of {list(x0s)}, got {start!r}.")
        est_x0 = self.estimate_x0 if isinstance(self.estimate_x0, str) else \
            list(self.estimate_x0)
        opts = {**self.options, **keywords}
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return estimate(self.model, list(self.records), dict(guess), free=self.free,
                            x0=x0s[start](), estimate_x0=est_x0, method=method, **opts)


# -- the families -------------------------------------------------------------------------

def _reference(fam: Family, start: str = "true") -> dict[str, float]:
    """The least-squares solution next to the truth: QL2 from the truth, tol 1e-8."""
    res = fam.run(fam.truth, "ql2", start, tol=1e-8, max_steps=100)
    if not res.converged:
        res = fam.run(fam.truth, "ql2", start, tol=1e-6, max_steps=100)
    if not res.converged:
        raise RuntimeError(f"{fam.name}: no reference solution from the truth "
                           f"({res.status}: {res.message}).")
    return {k: float(v) for k, v in res.params.items()}


def _with_reference(fam: Family, start: str = "true") -> Family:
    return dataclasses.replace(fam, reference=_reference(fam, start))


def _cubic_damper() -> Family:
    model = cubic_damper()
    rec = cubic_damper_record(noise=0.01, seed=1, n_samples=601, duration=30.0)
    return _with_reference(Family(
        "cubic-damper", "oscillator with a cubic damper (LFT, 2 states), 30 s, noise 0.01",
        model, (rec,), CUBIC_DAMPER_TRUE, (model.state_vector(CUBIC_DAMPER_X0),),
        ("k", "be"), (("k",), ("be",)), {}))


_SECTIONS = {
    "section2-cubic": ("2-DOF section, cubic pitch damper (LFT, 4 states), 4 s, 100 Hz",
                       (("kh",), ("ka",)), {"be": 2.0}),
    "section2-freeplay": ("2-DOF section, freeplay pitch spring (LFT, 4 states), 4 s, 100 Hz",
                          (("kh",), ("ka",)), {"delta": 1.5}),
    "section3-cubic": ("3-DOF section, cubic flap damper (LFT, 6 states), 4 s, 100 Hz",
                       (("ka",), ("kb",)), {"be": 2.0}),
    "section3-freeplay": ("3-DOF section, freeplay flap spring (LFT, 6 states), 4 s, 100 Hz",
                          (("ka",), ("kb",)), {"delta": 1.5}),
}


def _section(name: str) -> Family:
    description, axes, fixed = _SECTIONS[name]
    key = name.replace("-", "_")
    model = section_model(key)
    rec = section_record(key, noise=SECTION_NOISE[key], seed=1)
    truth = section_truth(key)
    return _with_reference(Family(
        name, description, model, (rec,), truth, (model.state_vector(section_x0(key)),),
        tuple(truth), axes, fixed))


def _pendulum() -> Family:
    model = pendulum()
    rec = pendulum_record(noise=PENDULUM_NOISE, seed=1)
    return _with_reference(Family(
        "pendulum", "damped forced pendulum, swings to 150 deg (sympy, 2 states), 10 s, 40 Hz",
        model, (rec,), PENDULUM_TRUE, (model.state_vector(PENDULUM_X0),), ("w2", "c"),
        (("w2",), ("c",)), {}))


#: The HFB-320's derivatives of the force equations (grid factor a) and of
#: the pitching moment (factor b).
HFB320_AXES = (("CD0", "CDV", "CDal", "CL0", "CLV", "CLal"),
               ("Cm0", "CmV", "Cmal", "Cmq", "Cmde"))



def _hfb320() -> Family:
    d = load_hfb320()
    rec = Record(d["t"], d["u"], d["y"], inputs=d["input_names"], outputs=d["output_names"],
                 units=dict(zip((*d["input_names"], *d["output_names"]),
                                (*d["input_units"], *d["output_units"]), strict=True)),
                 name="HFB-320 flight test")
    model = hfb320_model()
    x0 = model.state_vector(HFB320_X0)
    start = Family("hfb320", "", model, (rec,), HFB320_START, (x0,), tuple(HFB320_START),
                   HFB320_AXES, {}, "none", x0_given=(x0,), options={"weights": "ml"})
    res = start.run(HFB320_START, "kogan", tol=1e-8, max_steps=100)
    if not res.converged:
        raise RuntimeError(f"hfb320: the reference estimate did not converge ({res.message}).")
    return Family("hfb320", "HFB-320 flight test, 11 derivatives, ML weights (sympy, 4 states), "
                  "60 s real data", model, (rec,), res.params, (x0,), tuple(HFB320_START),
                  HFB320_AXES, {}, "none", x0_given=(x0,),
                  options={"weights": "ml"})


def _generic_uav() -> Family:
    uav = generic_uav()
    x0, sim = uav_paper_data(uav)
    m = uav.lft
    fam = Family("generic-uav", "generic UAV, paper's protocol, IC set 3 from 0 (LFT, 38 "
                 "states), 0.05 s", m, (sim.to_record(),), uav.true_parameters, (x0,),
                 # the paper's guesses: th1 and th2 by one factor (Table 4's th), be by the other
                 ("th1", "th2", "be"), (("th1", "th2"), ("be",)), {}, UAV_IC_SET3)
    res = fam.run(fam.truth, "kogan", "zero", tol=1e-8, max_steps=100)
    if not res.converged:
        raise RuntimeError(f"generic-uav: no reference solution ({res.message}).")
    return dataclasses.replace(fam, reference=res.params)


_BUILDERS: dict[str, Callable[[], Family]] = {
    "cubic-damper": _cubic_damper,
    **{k: functools.partial(_section, k) for k in _SECTIONS},
    "pendulum": _pendulum,
    "hfb320": _hfb320,
    "generic-uav": _generic_uav,
}

#: The names :func:`family` builds.
FAMILY_NAMES: tuple[str, ...] = tuple(_BUILDERS)


@functools.cache
def family(name: str) -> Family:
    """The family ``name`` (one of :data:`FAMILY_NAMES`), built once and cached.

    Building simulates the data and finds the reference solution (some
    0.1-1 s; the flight test about 4 s, the generic UAV some 10 s).

    Raises
    ------
    ValueError
        For an unknown name.
    FileNotFoundError
        For ``"hfb320"`` where the shared data folder is absent.
    """
    if name not in _BUILDERS:
        raise ValueError(f"unknown family {name!r}; the families are {list(FAMILY_NAMES)}.")
    return _BUILDERS[name]()
