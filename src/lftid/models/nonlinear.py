"""Static nonlinear blocks `q = f(p, be)` with exact first and second derivatives.

The nonlinear block of an LFT model (MATH.md section 1, eqs. 8-11) maps the
loop signal `p` (np) to `q` (nq) with unknown parameters `be` (e). Classic
quasi-linearization needs the Jacobians `Np = df/dp` and `Nbe = df/dbe`
(MATH.md section 3, eqs. A5-A7); the tangent-hyperbolas step also needs the
second derivatives `d2f/dp2`, `d2f/dp dbe` and `d2f/dbe2` (MATH.md 4.2,
eqs. 35-39). All of them are exact here, never finite differences, because
the order of convergence of the estimator depends on it.

Two layers:

* scalar elements (:class:`ScalarElement`): one channel, scalar `p` to scalar
  `q`, with analytic derivatives for the built-ins of
  :mod:`lftid.models.elements` (:class:`Linear`, :class:`Cubic`,
  :class:`Polynomial`, :class:`OddPower`, :class:`SmoothSaturation`,
  :class:`CoulombViscous`, :class:`Freeplay`; importable from here too) and
  sympy derivatives for user formulas (:class:`SympyElement`);
* vector nonlinearities (:class:`Nonlinearity`), which :class:`LFTModel
  <lftid.models.lft.LFTModel>` consumes: :class:`Elementwise` (one scalar
  element per channel) and :class:`SympyNonlinearity` (a general coupled map).

Every evaluation is vectorised over the `N` time points held along axis 0.
"""

from __future__ import annotations

import itertools
import numbers
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy

from lftid.models.base import default_names
from lftid.models.checks import (
    _check_array,
    _check_name,
    _check_names,
    _check_order,
    check_bounds,
)
from lftid.models.elements import (
    CoulombViscous,
    Cubic,
    Freeplay,
    Linear,
    OddPower,
    Polynomial,
    ScalarElement,
    ScalarEvaluation,
    SmoothSaturation,
)
from lftid.models.symbolic import CompiledArray, as_expression, symbols_of

__all__ = [
    "CoulombViscous",
    "Cubic",
    "Elementwise",
    "Freeplay",
    "Linear",
    "Nonlinearity",
    "NonlinearityEvaluation",
    "OddPower",
    "Polynomial",
    "ScalarElement",
    "ScalarEvaluation",
    "SmoothSaturation",
    "SympyElement",
    "SympyNonlinearity",
    "as_nonlinearity",
]


# -- sympy-defined maps -------------------------------------------------------------------


class _SymbolicMap:
    """`q = f(p, be)` from sympy expressions, derivatives compiled on first use.

    Values, the Jacobian in `v = [p; be]` and its Hessian are compiled
    separately, so that a simulation (order 0) does not pay for the Hessian.
    """

    def __init__(self, exprs: Sequence[sympy.Expr], p_syms: Sequence[sympy.Symbol],
                 be_syms: Sequence[sympy.Symbol]):
        self.exprs = list(exprs)
        self.p_syms = list(p_syms)
        self.be_syms = list(be_syms)
        self._compiled: dict[int, CompiledArray] = {}

    def _get(self, order: int) -> CompiledArray:
        if order not in self._compiled:
            v = self.p_syms + self.be_syms
            if order == 0:
                arr: object = self.exprs
            elif order == 1:
                arr = [[sympy.diff(f, vi) for vi in v] for f in self.exprs]
            else:
                arr = [[[sympy.diff(f, vi, vj) for vj in v] for vi in v] for f in self.exprs]
            self._compiled[order] = CompiledArray(arr, [self.p_syms, self.be_syms],
                                                  [True, False])
        return self._compiled[order]

    def __call__(self, p: np.ndarray, be: np.ndarray, order: int) -> list[np.ndarray]:
        """Values (N, nq), Jacobian (N, nq, np+e), Hessian (N, nq, np+e, np+e)."""
        return [self._get(j)(p, be) for j in range(order + 1)]


def _parse_all(exprs: Sequence[object], local: dict[str, sympy.Symbol],
               what: str) -> list[sympy.Expr]:
    out = []
    for i, e in enumerate(exprs):
        expr = as_expression(e, local, f"`{what}`[{i}]" if len(exprs) > 1 else f"`{what}`")
        if not isinstance(expr, sympy.Expr):
            raise TypeError(f"`{what}`: {e!r} is not a scalar expression.")
        out.append(expr)
    return out


def _disjoint(p_names: tuple[str, ...], be_names: tuple[str, ...], p_arg: str) -> None:
    common = sorted(set(p_names) & set(be_names))
    if common:
        raise ValueError(f"the names {common} are both in `{p_arg}` and in `parameters`.")


@dataclass(frozen=True)
class SympyElement(ScalarElement):
    """A scalar element from a user formula; derivatives by sympy.

    Parameters
    ----------
    expr : str or sympy.Expr
        `f` in the input symbol ``p`` and the names in ``parameters``; any other
        name is an error.
    p : str
        Name of the input symbol.
    parameters : sequence of str
        Names of the parameters `be`, in order.
    bounds : (float, float) or mapping of str to (float, float), optional
        Physical bounds on the parameters (see
        :meth:`~lftid.models.elements.ScalarElement.parameter_bounds`).

    Examples
    --------
    >>> el = SympyElement("a*sin(p) + b*p", parameters=("a", "b"))
    """

    expr: Any
    p: str = "p"
    parameters: tuple[str, ...] = ()
    bounds: Any = None
    _map: _SymbolicMap = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        p_name = _check_name(self.p, "p")
        names = _check_names(self.parameters, "parameters")
        _disjoint((p_name,), names, "p")
        p_sym, *be_syms = symbols_of((p_name, *names))
        local = {str(s): s for s in (p_sym, *be_syms)}
        (expr,) = _parse_all([self.expr], local, "expr")
        object.__setattr__(self, "expr", expr)
        object.__setattr__(self, "parameters", names)
        object.__setattr__(self, "_map", _SymbolicMap([expr], [p_sym], be_syms))
        object.__setattr__(self, "bounds", check_bounds(self.bounds, names) or None)

    def __reduce__(self) -> tuple[type, tuple[Any, ...]]:
        # The compiled lambdas cannot be pickled; rebuild them on load.
        return (type(self), (self.expr, self.p, self.parameters, self.bounds))

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.parameters

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        res = self._map(p[:, None], be, order)
        q = res[0][:, 0]
        if order == 0:
            return ScalarEvaluation(q)
        J = res[1][:, 0]
        if order == 1:
            return ScalarEvaluation(q, J[:, 0], J[:, 1:])
        H = res[2][:, 0]
        return ScalarEvaluation(q, J[:, 0], J[:, 1:], H[:, 0, 0], H[:, 0, 1:], H[:, 1:, 1:])


# -- vector nonlinearities ------------------------------------------------------------------


@dataclass(frozen=True)
class NonlinearityEvaluation:
    """Value and exact derivatives of `q = f(p, be)` at N points.

    Attributes
    ----------
    q : ndarray, shape (N, nq)
        Value.
    q_p : ndarray, shape (N, nq, np), or None
        `Np = df/dp` (MATH.md section 3); None when ``order < 1``.
    q_be : ndarray, shape (N, nq, e), or None
        `Nbe = df/dbe`; None when ``order < 1``.
    q_pp : ndarray, shape (N, nq, np, np), or None
        `d2f/dp2` (MATH.md 4.2); None when ``order < 2``.
    q_pbe : ndarray, shape (N, nq, np, e), or None
        `d2f/dp dbe`; None when ``order < 2``.
    q_bebe : ndarray, shape (N, nq, e, e), or None
        `d2f/dbe2`; None when ``order < 2``.
    """

    q: np.ndarray
    q_p: np.ndarray | None = None
    q_be: np.ndarray | None = None
    q_pp: np.ndarray | None = None
    q_pbe: np.ndarray | None = None
    q_bebe: np.ndarray | None = None


class Nonlinearity(ABC):
    """The static nonlinear block `q = f(p, be)` of an LFT model (MATH.md section 1).

    Implementers provide :attr:`n_in` (np), :attr:`n_out` (nq),
    :attr:`parameter_names` (the `be` names, length e) and :meth:`evaluate`,
    vectorised over N time points with exact derivatives.
    """

    parameter_names: tuple[str, ...]

    @property
    @abstractmethod
    def n_in(self) -> int:
        """Number of inputs `np` (length of `p`)."""

    @property
    @abstractmethod
    def n_out(self) -> int:
        """Number of outputs `nq` (length of `q`)."""

    @property
    def n_parameters(self) -> int:
        """Number of parameters `e`."""
        return len(self.parameter_names)

    @abstractmethod
    def evaluate(self, p: np.ndarray, be: np.ndarray, order: int = 0) -> NonlinearityEvaluation:
        """Value and, up to ``order``, exact derivatives at N points.

        Parameters
        ----------
        p : ndarray, shape (N, np)
            Inputs of the element.
        be : ndarray, shape (e,)
            Parameters, in the order of :attr:`parameter_names`.
        order : {0, 1, 2}
            Highest derivative order returned.

        Returns
        -------
        NonlinearityEvaluation
        """

    def parameter_bounds(self) -> dict[str, tuple[float, float]]:
        """Physical bounds on the parameters ``be`` by name (none by default)."""
        return {}

    def scalar_forms(self, be: np.ndarray) -> list[tuple[int, list[float]]] | None:
        """Each output's scalar formula ``(code, c)`` at ``be`` (e,), or None (the default).

        An optional ability: where every output ``q_i`` is a built-in scalar
        element of ``p_i`` alone (:meth:`ScalarElement.scalar_form`), the
        fixed-grid integrator evaluates the loop on floats (compiled).
        """
        return None

    def _check_inputs(self, p: object, be: object, order: object
                      ) -> tuple[np.ndarray, np.ndarray, int]:
        order = _check_order(order)
        return (_check_array(p, (None, self.n_in), "p"),
                _check_array(be, (self.n_parameters,), "be"), order)


class Elementwise(Nonlinearity):
    """One scalar element per channel: `q_i = f_i(p_i, be_i)`, np = nq.

    The parameters are the elements' parameters concatenated, so `df/dp` is
    diagonal, `df/dbe` is block diagonal, and the second derivatives are
    nonzero only on the channel's own entries.

    Parameters
    ----------
    elements : ScalarElement or sequence of ScalarElement
        The channels' elements, in order. Parameter names must not repeat
        across elements (give each element its own names).
    """

    def __init__(self, elements: ScalarElement | Sequence[ScalarElement]):
        if isinstance(elements, ScalarElement):
            elements = (elements,)
        if isinstance(elements, str) or not isinstance(elements, Sequence):
            raise TypeError(f"`elements` must be a ScalarElement or a sequence of them, got "
                            f"{type(elements).__name__}.")
        if not elements:
            raise ValueError("`elements` is empty; give at least one ScalarElement.")
        for i, el in enumerate(elements):
            if not isinstance(el, ScalarElement):
                raise TypeError(f"`elements`[{i}] is a {type(el).__name__} {el!r}, not a "
                                f"ScalarElement.")
        self._elements = tuple(elements)
        names = tuple(n for el in self._elements for n in el.parameter_names)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"`elements`: the parameter names {dup} are used by more than one "
                             f"element; give each element distinct names, e.g. "
                             f"Linear(parameter='k1').")
        self._names = names
        offsets = np.cumsum([0] + [el.n_parameters for el in self._elements])
        self._slices = tuple(slice(int(a), int(b))
                             for a, b in itertools.pairwise(offsets))

    @property
    def elements(self) -> tuple[ScalarElement, ...]:
        """The scalar elements, one per channel."""
        return self._elements

    def parameter_bounds(self) -> dict[str, tuple[float, float]]:
        """The bounds every element declares, by parameter name."""
        return {k: v for el in self._elements for k, v in el.parameter_bounds().items()}

    @property
    def parameter_slices(self) -> tuple[slice, ...]:
        """Where each element's parameters sit in `be`, one slice per channel."""
        return self._slices

    def scalar_forms(self, be: np.ndarray) -> list[tuple[int, list[float]]] | None:
        """Every channel's :meth:`~ScalarElement.scalar_form` at ``be`` (e,), or None."""
        be = np.asarray(be, dtype=float)
        forms = [el.scalar_form(be[sl]) for el, sl in zip(self._elements, self._slices,
                                                           strict=True)]
        return None if any(f is None for f in forms) else forms

    @property
    def parameter_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self._names

    @property
    def n_in(self) -> int:
        return len(self._elements)

    @property
    def n_out(self) -> int:
        return len(self._elements)

    def __repr__(self) -> str:
        return f"Elementwise({list(self._elements)!r})"

    def evaluate(self, p: np.ndarray, be: np.ndarray, order: int = 0) -> NonlinearityEvaluation:
        p, be, order = self._check_inputs(p, be, order)
        n, m, e = p.shape[0], self.n_in, self.n_parameters
        q = np.empty((n, m))
        if order >= 1:
            q_p, q_be = np.zeros((n, m, m)), np.zeros((n, m, e))
        if order >= 2:
            q_pp, q_pbe, q_bebe = (np.zeros((n, m, m, m)), np.zeros((n, m, m, e)),
                                   np.zeros((n, m, e, e)))
        # A loop over channels, not over samples: each element is vectorised in N.
        for i, (el, sl) in enumerate(zip(self._elements, self._slices, strict=True)):
            r = el._evaluate(p[:, i], be[sl], order)
            q[:, i] = r.q
            if order >= 1:
                q_p[:, i, i] = r.q_p
                q_be[:, i, sl] = r.q_be
            if order >= 2:
                q_pp[:, i, i, i] = r.q_pp
                q_pbe[:, i, i, sl] = r.q_pbe
                q_bebe[:, i, sl, sl] = r.q_bebe
        if order == 0:
            return NonlinearityEvaluation(q)
        if order == 1:
            return NonlinearityEvaluation(q, q_p, q_be)
        return NonlinearityEvaluation(q, q_p, q_be, q_pp, q_pbe, q_bebe)


class SympyNonlinearity(Nonlinearity):
    """A general (coupled) map `q = f(p, be)` from sympy expressions.

    Parameters
    ----------
    exprs : str, sympy.Expr or sequence of them
        `f_1 .. f_nq` in the input symbols ``p`` and the names in
        ``parameters``; any other name is an error.
    p : sequence of str, optional
        Names of the inputs; default ``p1 .. p<nq>`` (then np = nq). A single
        string is one input.
    parameters : sequence of str
        Names of the parameters `be`, in order.

    Examples
    --------
    >>> f = SympyNonlinearity(["k*p1*p2", "c*p2**3"], parameters=("k", "c"))
    """

    def __init__(self, exprs: object, p: Sequence[str] | str | None = None,
                 parameters: Sequence[str] = ()):
        if isinstance(exprs, (str, sympy.Basic, numbers.Real)) and \
                not isinstance(exprs, sympy.MatrixBase):
            exprs = [exprs]
        elif isinstance(exprs, sympy.MatrixBase):
            exprs = list(exprs)
        if not isinstance(exprs, Sequence) or not exprs:
            raise ValueError(f"`exprs` must be a non-empty sequence of expressions, got "
                             f"{exprs!r}.")
        p_names = _check_names(default_names("p", len(exprs)) if p is None else p, "p")
        if not p_names:
            raise ValueError("`p` is empty; the nonlinearity needs at least one input.")
        names = _check_names(parameters, "parameters")
        _disjoint(p_names, names, "p")
        p_syms = symbols_of(p_names)
        be_syms = symbols_of(names)
        local = {str(s): s for s in (*p_syms, *be_syms)}
        self._exprs = tuple(_parse_all(list(exprs), local, "exprs"))
        self._p_names = p_names
        self._names = names
        self._map = _SymbolicMap(self._exprs, p_syms, be_syms)

    def __reduce__(self) -> tuple[type, tuple[Any, ...]]:
        # The compiled lambdas cannot be pickled; rebuild them on load.
        return (type(self), (list(self._exprs), self._p_names, self._names))

    def __repr__(self) -> str:
        return (f"SympyNonlinearity({[str(e) for e in self._exprs]!r}, p={self._p_names!r}, "
                f"parameters={self._names!r})")

    @property
    def exprs(self) -> tuple[sympy.Expr, ...]:
        """The parsed expressions `f_1 .. f_nq`."""
        return self._exprs

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs `p`."""
        return self._p_names

    @property
    def parameter_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self._names

    @property
    def n_in(self) -> int:
        return len(self._p_names)

    @property
    def n_out(self) -> int:
        return len(self._exprs)

    def evaluate(self, p: np.ndarray, be: np.ndarray, order: int = 0) -> NonlinearityEvaluation:
        p, be, order = self._check_inputs(p, be, order)
        m = self.n_in
        res = self._map(p, be, order)
        if order == 0:
            return NonlinearityEvaluation(res[0])
        J = res[1]
        if order == 1:
            return NonlinearityEvaluation(res[0], J[..., :m], J[..., m:])
        H = res[2]
        return NonlinearityEvaluation(res[0], J[..., :m], J[..., m:], H[..., :m, :m],
                                      H[..., :m, m:], H[..., m:, m:])


def as_nonlinearity(obj: Nonlinearity | ScalarElement | Sequence[ScalarElement]
                    ) -> Nonlinearity:
    """A :class:`Nonlinearity` from a nonlinearity, an element or a list of elements.

    An element or a list of elements becomes :class:`Elementwise`; a
    :class:`Nonlinearity` is returned as it is.

    Raises
    ------
    TypeError
        For anything else.
    """
    if isinstance(obj, Nonlinearity):
        return obj
    if isinstance(obj, ScalarElement):
        return Elementwise([obj])
    if isinstance(obj, Sequence) and not isinstance(obj, str) and obj and \
            all(isinstance(el, ScalarElement) for el in obj):
        return Elementwise(obj)
    raise TypeError(f"expected a Nonlinearity, a ScalarElement or a non-empty list of "
                    f"ScalarElements, got {type(obj).__name__} {obj!r}.")
