"""Simulation of models: an adaptive high-accuracy integrator and the fixed grid.

* ``integrator="RK4"`` (or ``"fixed"``): the classical Runge-Kutta method
  (:mod:`lftid.numerics.rk4`) on the grid of :mod:`lftid.numerics.grid`,
  the integrator the estimator linearises on.
* Any :func:`scipy.integrate.solve_ivp` method (``"DOP853"``, the default,
  ``"RK45"``, ``"Radau"``, ``"BDF"``, ``"LSODA"``); the stiff ones get the
  model's exact Jacobian.

The fixed-grid integrator is sequential over the steps. It dispatches on the
model's optional abilities (:class:`~lftid.models.base.Model`): a model with
an explicit loop (:meth:`~lftid.models.base.Model.explicit_loop`, an LFT
with ``D22 = 0``) is taken apart once, and each stage costs one product
with ``A`` and the scalar elements of the nonlinearity: compiled by numba
when installed (built-in elements), a lean numpy loop otherwise. A model
with a float form (:meth:`~lftid.models.base.Model.float_rhs`, a
:class:`~lftid.models.statespace.StateSpaceModel`) runs it on plain Python
floats, several times cheaper per call than numpy on one point. Other
models go through :meth:`~lftid.models.base.Model.rhs` one step at a time.
All paths give the same numbers to round-off.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .models.base import ExplicitLoop, Model
from .models.delays import bind_inputs
from .models.forcing import forced_problem
from .models.lft import LFTModel
from .models.units import check_record_units
from .numerics.compiled import compiled_enabled
from .numerics.grid import EvaluationPoints, Grid, hermite_midpoints
from .numerics.rk4 import FLOATS, kernels, rk4_fixed
from .numerics.threads import one_blas_thread
from .record import Record

__all__ = ["FIXED_INTEGRATORS", "FIXED_METHODS", "Simulation", "as_record", "integrate_fixed",
           "simulate"]

#: Names of the fixed-grid integrator.
FIXED_INTEGRATORS = ("RK4", "fixed")
#: Deprecated name of :data:`FIXED_INTEGRATORS`.
FIXED_METHODS = FIXED_INTEGRATORS
_ADAPTIVE = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")
_STIFF = ("Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class Simulation:
    """Result of :func:`simulate`.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    x : ndarray, shape (N, n)
        States at the sample times.
    y : ndarray, shape (N, r)
        Outputs (noise-free).
    p, q : ndarray, shapes (N, np), (N, nq), or None
        Loop signals of an LFT model.
    success : bool
        False when the integration failed or the state became non-finite;
        the arrays then hold NaN from the failure on.
    message : str
        What happened.
    integrator : str
        The integrator that ran (``"RK4"``, ``"DOP853"``, ...).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    p: np.ndarray | None
    q: np.ndarray | None
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    success: bool
    message: str
    integrator: str
    record: Record = field(repr=False)

    @property
    def method(self) -> str:
        """Deprecated name of :attr:`integrator` (a DeprecationWarning)."""
        warnings.warn("`Simulation.method` is deprecated; use `Simulation.integrator`.",
                      DeprecationWarning, stacklevel=2)
        return self.integrator

    def to_record(self, noise: float | Sequence[float] | None = None,
                  seed: int | None = None, rng: np.random.Generator | None = None) -> Record:
        """The input record with the simulated outputs as measurements.

        Parameters
        ----------
        noise : float or sequence of float, optional
            Standard deviation of white Gaussian measurement noise, one per
            output or one for all.
        seed, rng : optional
            Random seed or generator for the noise.
        """
        if not self.success:
            raise ValueError(f"the simulation failed ({self.message}); it has no outputs to "
                             "use as measurements.")
        y = self.y.copy()
        if noise is not None:
            rng = rng or np.random.default_rng(seed)
            sd = np.broadcast_to(np.asarray(noise, dtype=float), (y.shape[1],))
            y = y + rng.standard_normal(y.shape) * sd
        rec = self.record
        u = rec.u if rec.input_function is None else rec.input_function
        return Record(rec.t, u, y, inputs=rec.input_names, outputs=self.output_names,
                      interpolation=rec.interpolation, units=rec.units, name=rec.name,
                      max_gap=rec.max_gap)


def as_record(record_or_t: Record | object, u: object = None, *,
              interpolation: str = "linear", inputs: Sequence[str] | None = None) -> Record:
    """Accept a :class:`Record` or sample times plus inputs."""
    if isinstance(record_or_t, Record):
        if u is not None:
            raise ValueError("give `u` inside the Record, not as a separate argument.")
        return record_or_t
    return Record(record_or_t, u, interpolation=interpolation, inputs=inputs)


def _check_inputs(model: Model, record: Record) -> None:
    if record.n_inputs != model.n_inputs:
        raise ValueError(f"the record has {record.n_inputs} input channels "
                         f"{list(record.input_names)}; the model has {model.n_inputs} "
                         f"{list(model.input_names)}.")
    check_record_units(model, record, f"record {record.name!r}")


def _resolve_integrator(integrator: str | None, method: str | None) -> tuple[str, str]:
    """The integrator and the keyword that named it (``method``: deprecated, with a warning)."""
    if method is None:
        return ("DOP853" if integrator is None else integrator), "integrator"
    if integrator is not None:
        raise TypeError("give the integrator as `integrator` only; `method` is its deprecated "
                        "name.")
    warnings.warn("`simulate(method=...)` is deprecated; use `integrator=` (in `estimate`, "
                  "`method` names the procedure).", DeprecationWarning, stacklevel=3)
    return method, "method"


@one_blas_thread()  # small products: see lftid.numerics.threads
def simulate(model: Model, params: Mapping[str, float] | Sequence[float] | np.ndarray | None,
             x0: Mapping[str, float] | Sequence[float] | np.ndarray | None,
             record_or_t: Record | object, u: object = None, *, integrator: str | None = None,
             rtol: float = 1e-10, atol: float = 1e-12, refine: int = 4,
             max_step: float | None = None, interpolation: str = "linear",
             method: str | None = None,
             measured_states: str | Sequence[str] | Mapping[str, str] | None = None
             ) -> Simulation:
    """Simulate a model from ``x0`` with the given inputs.

    Parameters
    ----------
    model : Model
        An :class:`~lftid.LFTModel` or :class:`~lftid.StateSpaceModel`.
    params : mapping or array_like, shape (nw,)
        Parameter values by name, or in the order of ``model.parameter_names``.
    x0 : mapping or array_like, shape (n,), optional
        Initial state (a mapping may name only some states; the rest are 0).
    record_or_t : Record or array_like, shape (N,)
        The record whose inputs drive the model, or sample times [s].
    u : array_like, shape (N, m), or callable, optional
        Inputs when ``record_or_t`` is an array of times.
    integrator : str
        ``"RK4"`` (alias ``"fixed"``) for the estimator's fixed grid, or a
        :func:`scipy.integrate.solve_ivp` method; default ``"DOP853"``.
    rtol, atol : float
        Tolerances of the adaptive integrators.
    refine, max_step : int, float
        Grid of the fixed integrator: steps per sample interval, longest
        step [s].
    interpolation : {"linear", "zoh"}
        Input rule when ``u`` is given as samples.
    method : str, optional
        Deprecated name of ``integrator`` (a DeprecationWarning): in
        :func:`~lftid.estimate`, ``method`` names the procedure.
    measured_states : str, sequence of str or mapping of str to str, optional
        States fed in from the record's channels instead of integrated, as
        in :func:`~lftid.estimate` (:mod:`lftid.models.forcing`): the
        simulation is then of the remaining states, and ``x0`` entries of
        the measured ones are ignored.

    Returns
    -------
    Simulation
    """
    integrator, keyword = _resolve_integrator(integrator, method)
    record = as_record(record_or_t, u, interpolation=interpolation)
    if measured_states is not None:
        model, (record,) = forced_problem(model, [record], measured_states)
    _check_inputs(model, record)
    model = bind_inputs(model, [record])  # a delayed model reads this record's inputs
    w = model.parameter_vector(params)
    x0v = model.state_vector(x0)
    if integrator in FIXED_INTEGRATORS:
        grid = Grid.from_samples(record.t, refine=refine, max_step=max_step)
        ev = grid.evaluation_points(record)
        x_nodes, _, ok, msg = integrate_fixed(model, w, x0v, grid, ev)
        x = x_nodes[grid.sample_nodes]
    elif integrator in _ADAPTIVE:
        x, ok, msg = _integrate_adaptive(model, w, x0v, record, integrator, rtol, atol)
    else:
        raise ValueError(f"unknown `{keyword}` {integrator!r}; choose one of "
                         f"{FIXED_INTEGRATORS + _ADAPTIVE}.")
    return _finish(model, w, record, x, ok, msg, integrator)


def _finish(model: Model, w: np.ndarray, record: Record, x: np.ndarray, ok: bool, msg: str,
            integrator: str) -> Simulation:
    N = record.n_samples
    finite = np.all(np.isfinite(x), axis=1)
    y = np.full((N, model.n_outputs), np.nan)
    p = q = None
    if isinstance(model, LFTModel):
        np_, nq = model.n_loop
        p, q = np.full((N, np_), np.nan), np.full((N, nq), np.nan)
    if np.any(finite):
        idx = np.flatnonzero(finite)
        uu = record.u[idx]
        with np.errstate(all="ignore"):
            y[idx] = model.output(record.t[idx], x[idx], w, uu)
            if p is not None:
                p[idx], q[idx] = model.loop(record.t[idx], x[idx], w, uu)
    return Simulation(record.t, x, y, p, q, model.state_names, model.output_names, ok, msg,
                      integrator, record)


def integrate_fixed(model: Model, w: np.ndarray, x0: np.ndarray, grid: Grid,
                    ev: EvaluationPoints,
                    rhs: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
                    ) -> tuple[np.ndarray, np.ndarray, bool, str]:
    """Classical RK4 of the nonlinear model on ``grid``.

    Parameters
    ----------
    model : Model
    w : ndarray, shape (nw,)
    x0 : ndarray, shape (n,)
    grid, ev : Grid, EvaluationPoints
    rhs : callable, optional
        ``rhs(t, x, u)`` (vectorised like :meth:`~lftid.models.base.Model.rhs`)
        in place of the model's; it always takes the generic path.

    Returns
    -------
    x_nodes : ndarray, shape (S + 1, n)
        States at the nodes (NaN from a failure on).
    x_mids : ndarray, shape (S, n)
        States at the step midpoints, the cubic Hermite dense output
        (:func:`~lftid.numerics.grid.hermite_midpoints`); NaN after a failure.
    ok : bool
    message : str
    """
    n = x0.size
    S = grid.n_steps
    h = grid.h
    f = rhs or (lambda t, x, u: model.rhs(t, x, w, u))
    x_nodes = np.full((S + 1, n), np.nan)
    x_nodes[0] = x0
    tt, uu = ev.t, ev.u
    with np.errstate(all="ignore"):
        failed = _integrate_by_ability(model, w, x0, ev, h, x_nodes) \
            if rhs is None and S > 0 else None
        if failed is None:
            failed = _integrate_generic(f, x0, ev, h, x_nodes)
        ok = failed < 0
        msg = "integration finished"
        if ok:
            if np.array_equal(ev.end[:-1], ev.start[1:]):
                # a step ends where the next starts (the input continuous at the nodes):
                # one evaluation per node serves both
                at = np.append(ev.start, ev.end[-1])
                f_nodes = f(tt[at], x_nodes, uu[at])
                f_start, f_end = f_nodes[:-1], f_nodes[1:]
            else:
                f_start = f(tt[ev.start], x_nodes[:-1], uu[ev.start])
                f_end = f(tt[ev.end], x_nodes[1:], uu[ev.end])
            x_mids = hermite_midpoints(x_nodes, f_start, f_end, h)
        else:
            msg = (f"the state became non-finite at t = {grid.nodes[failed + 1]:.6g} s "
                   "(the model is unstable or diverges at these parameters)")
            x_mids = np.full((S, n), np.nan)
    return x_nodes, x_mids, ok, msg


def _integrate_by_ability(model: Model, w: np.ndarray, x0: np.ndarray, ev: EvaluationPoints,
                          h: np.ndarray, x_nodes: np.ndarray) -> int | None:
    """The fast path the model's abilities allow; None where it has none."""
    loop = model.explicit_loop(w)
    if loop is not None:
        return _integrate_explicit_loop(loop, x0, ev, h, x_nodes)
    s = ev.start[0]
    fn = model.float_rhs(check=(float(ev.t[s]), x0, w, ev.u[s]))
    if fn is not None:
        return _integrate_floats(fn, x0, w, ev, h, x_nodes)
    return None


def _integrate_generic(f: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                       x0: np.ndarray, ev: EvaluationPoints, h: np.ndarray,
                       x_nodes: np.ndarray) -> int:
    """RK4 through the model's vectorised rhs, one point per call; the failed step or -1."""
    tt, uu = ev.t, ev.u

    def stage(e: int, x: np.ndarray) -> np.ndarray:
        return f(tt[e:e + 1], x, uu[e:e + 1])

    return rk4_fixed(stage, x0[None, :], ev.start, ev.mid, ev.end, h, x_nodes)


def _integrate_floats(fn: Callable[..., list[float]], x0: np.ndarray, w: np.ndarray,
                      ev: EvaluationPoints, h: np.ndarray, x_nodes: np.ndarray) -> int:
    """RK4 of a model's float form (:meth:`~lftid.models.base.Model.float_rhs`)."""
    tt, uu = ev.t.tolist(), ev.u.tolist()
    wl = [float(v) for v in w]
    failed = [math.nan] * x0.size

    def stage(e: int, x: list[float]) -> list[float]:
        try:
            return fn(tt[e], *x, *wl, *uu[e])
        except (ArithmeticError, ValueError, TypeError):
            # math raises where numpy gives inf or nan (TypeError: a complex power)
            return failed

    return rk4_fixed(stage, [float(v) for v in x0], ev.start.tolist(), ev.mid.tolist(),
                     ev.end.tolist(), h.tolist(), x_nodes, algebra=FLOATS)


def _integrate_explicit_loop(loop: ExplicitLoop, x0: np.ndarray, ev: EvaluationPoints,
                             h: np.ndarray, x_nodes: np.ndarray) -> int:
    """RK4 of ``x' = A x + B1 u + B2 f(C2 x + D21 u)``: compiled where it can be."""
    idx = [np.asarray(a, dtype=np.int64) for a in (ev.start, ev.mid, ev.end)]
    u = np.ascontiguousarray(ev.u, dtype=float)
    forms = loop.scalar_forms
    compiled = kernels() if forms is not None and compiled_enabled() else None
    if compiled is not None:
        codes = np.array([code for code, _ in forms], dtype=np.int64)
        offsets = np.cumsum([0] + [len(c) for _, c in forms]).astype(np.int64)
        par = np.array([v for _, c in forms for v in c], dtype=float)
        return int(compiled["rk4_lft_kernel"](
            loop.A, loop.B1, loop.B2, loop.C2, loop.D21, u, codes, offsets, par,
            np.ascontiguousarray(x0, dtype=float), *idx, h, x_nodes))
    A, B2, C2 = loop.A, loop.B2, loop.C2
    # The input terms of every point at once: a numpy call per stage costs more.
    Bu, Du = u @ loop.B1.T, u @ loop.D21.T
    q_of = loop.point_q()

    def stage(e: int, x: np.ndarray) -> np.ndarray:
        return A @ x + Bu[e] + B2 @ q_of(C2 @ x + Du[e])

    return rk4_fixed(stage, np.array(x0, dtype=float), *idx, h, x_nodes)


def _point_rhs(model: Model, w: np.ndarray, t0: float, x0: np.ndarray, u0: np.ndarray
               ) -> Callable[[float, np.ndarray, np.ndarray], np.ndarray]:
    """``phi(t, x, u)`` at one point, shapes (n,) and (m,), by the cheapest form the
    model has (the same abilities as the fixed grid's; the same numbers to round-off)."""
    loop = model.explicit_loop(w)
    if loop is not None:
        A, B1, B2, C2, D21, q_of = loop.A, loop.B1, loop.B2, loop.C2, loop.D21, loop.point_q()

        def explicit(tk: float, xk: np.ndarray, uk: np.ndarray) -> np.ndarray:
            return A @ xk + B1 @ uk + B2 @ q_of(C2 @ xk + D21 @ uk)
        return explicit
    fn = model.float_rhs(check=(t0, np.asarray(x0, dtype=float), w, u0))
    if fn is not None:
        wl = [float(v) for v in w]

        def floats(tk: float, xk: np.ndarray, uk: np.ndarray) -> np.ndarray:
            try:
                return np.array(fn(float(tk), *xk.tolist(), *wl, *uk.tolist()))
            except (ArithmeticError, ValueError, TypeError):
                return np.full(xk.size, np.nan)
        return floats

    def generic(tk: float, xk: np.ndarray, uk: np.ndarray) -> np.ndarray:
        return model.rhs(np.array([tk]), xk[None, :], w, uk[None, :])[0]
    return generic


def _integrate_adaptive(model: Model, w: np.ndarray, x0: np.ndarray, record: Record,
                        integrator: str, rtol: float, atol: float
                        ) -> tuple[np.ndarray, bool, str]:
    """solve_ivp over the record; restarted at every sample of a sampled input.

    A sampled input is continuous but kinked (linear) or jumps (zero-order
    hold) at the samples; an error estimator does not see a kink, so each
    sample interval is integrated on its own, with the input of that
    interval alone.
    """
    t = record.t
    x = np.full((t.size, x0.size), np.nan)
    x[0] = x0
    held = record.has_discontinuous_input
    point = _point_rhs(model, w, float(t[0]), x0, record.input_at(t[:1])[0])
    # The input within one sample interval in closed form (np.interp's formula):
    # interpolating over the whole record at every call made the run quadratic in N.
    u_s = np.asarray(record.u, dtype=float)
    slope = np.zeros_like(u_s) if held else np.diff(u_s, axis=0) / np.diff(t)[:, None]

    def make(lo: float, i: int = 0):
        if record.input_function is not None or record.n_inputs == 0:
            def uof(tk: float) -> np.ndarray:
                return record.input_at(np.array([tk]))[0]
        else:
            # Within [t_i, t_i+1] a held input keeps its value at t_i (right limit).
            u_i, s_i = u_s[i], slope[min(i, slope.shape[0] - 1)]

            def uof(tk: float) -> np.ndarray:
                return u_i if held else s_i * (tk - lo) + u_i

        def fun(tk, xk):
            return point(tk, xk, uof(tk))

        def jac(tk, xk):
            return model.evaluate(np.array([tk]), xk[None, :], w, uof(tk)[None, :],
                                  order=1).fx[0]
        return fun, jac

    with np.errstate(all="ignore"):
        if record.input_function is not None or record.n_inputs == 0:
            fun, jac = make(t[0])
            kw = dict(method=integrator, rtol=rtol, atol=atol, t_eval=t)
            if integrator in _STIFF:
                kw["jac"] = jac
            sol = solve_ivp(fun, (t[0], t[-1]), x0, **kw)
            x[: sol.y.shape[1]] = sol.y.T
            if not sol.success or not np.all(np.isfinite(x)):
                return x, False, f"solve_ivp failed near t = {sol.t[-1]:.6g} s: {sol.message}"
            return x, True, "integration finished"
        xk = x0
        for i in range(t.size - 1):
            fun, jac = make(t[i], i)
            kw = dict(method=integrator, rtol=rtol, atol=atol)
            if integrator in _STIFF:
                kw["jac"] = jac
            sol = solve_ivp(fun, (t[i], t[i + 1]), xk, **kw)
            if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
                return x, False, f"solve_ivp failed at t = {sol.t[-1]:.6g} s: {sol.message}"
            xk = sol.y[:, -1]
            x[i + 1] = xk
    return x, True, "integration finished"
