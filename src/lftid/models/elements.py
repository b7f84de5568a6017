"""The scalar elements `q = f(p, be)` of one loop channel, with exact derivatives.

:class:`ScalarElement` is the contract; the built-ins (:class:`Linear`,
:class:`Cubic`, :class:`Polynomial`, :class:`OddPower`,
:class:`SmoothSaturation`, :class:`CoulombViscous`, :class:`Freeplay`) have
analytic first and second derivatives, vectorised over the `N` time points
held along axis 0 (:meth:`ScalarElement.evaluate_scalar`). A user formula
is :class:`~lftid.models.nonlinear.SympyElement`; channels are combined by
:class:`~lftid.models.nonlinear.Elementwise`.

Each built-in also exposes its value as a *scalar formula* on one float
(:meth:`ScalarElement.scalar_form`, evaluated by :func:`scalar_value`): plain
functions in the operation order of the numpy code, which the fixed-grid
integrator runs compiled by numba (:mod:`lftid.numerics.rk4`) or as they are.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np
from scipy.special import expit

from .checks import (
    _check_array,
    _check_name,
    _check_names,
    _check_order,
    _check_positive,
    check_bounds,
)

__all__ = [
    "SCALAR_FORMULAS",
    "SCALAR_HELPERS",
    "CoulombViscous",
    "Cubic",
    "Freeplay",
    "Linear",
    "OddPower",
    "Polynomial",
    "ScalarElement",
    "ScalarEvaluation",
    "SmoothSaturation",
    "scalar_value",
]


# -- scalar elements ------------------------------------------------------------------------


class ScalarEvaluation(NamedTuple):
    """Value and exact derivatives of a scalar element at N points.

    A named tuple, so ``q, q_p, q_be, q_pp, q_pbe, q_bebe = ...`` works too.

    Attributes
    ----------
    q : ndarray, shape (N,)
        Value `f(p, be)`.
    q_p : ndarray, shape (N,), or None
        `df/dp` (None when ``order < 1``).
    q_be : ndarray, shape (N, e), or None
        `df/dbe` (None when ``order < 1``).
    q_pp : ndarray, shape (N,), or None
        `d2f/dp2` (None when ``order < 2``).
    q_pbe : ndarray, shape (N, e), or None
        `d2f/dp dbe` (None when ``order < 2``).
    q_bebe : ndarray, shape (N, e, e), or None
        `d2f/dbe2` (None when ``order < 2``).
    """

    q: np.ndarray
    q_p: np.ndarray | None = None
    q_be: np.ndarray | None = None
    q_pp: np.ndarray | None = None
    q_pbe: np.ndarray | None = None
    q_bebe: np.ndarray | None = None


def _result(order: int, q: np.ndarray, q_p: Any, q_be: Any, q_pp: Any = None,
            q_pbe: Any = None, q_bebe: Any = None) -> ScalarEvaluation:
    """Pack a result, dropping what ``order`` did not ask for.

    The derivative arguments may be callables so that an element computes only
    what was asked.
    """
    def get(v: Any) -> Any:
        return v() if callable(v) else v

    if order == 0:
        return ScalarEvaluation(q)
    if order == 1:
        return ScalarEvaluation(q, get(q_p), get(q_be))
    return ScalarEvaluation(q, get(q_p), get(q_be), get(q_pp), get(q_pbe), get(q_bebe))


class ScalarElement(ABC):
    """A scalar static nonlinearity `q = f(p, be)` of one channel.

    Subclasses provide :attr:`parameter_names` and :meth:`_evaluate`; the
    public :meth:`evaluate_scalar` validates the arguments. Combine elements
    into a vector nonlinearity with :class:`Elementwise`.
    """

    @property
    @abstractmethod
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the element's parameters `be`, in order."""

    @property
    def n_parameters(self) -> int:
        """Number of parameters `e` of the element."""
        return len(self.parameter_names)

    #: Bounds that hold for every instance, one ``(low, high)`` or None per
    #: parameter in the order of :attr:`parameter_names` (a half-gap is not
    #: negative); subclasses set them.
    natural_bounds: ClassVar[tuple[tuple[float, float] | None, ...]] = ()

    def parameter_bounds(self) -> dict[str, tuple[float, float]]:
        """Physical bounds on the element's parameters, by name: ``(low, high)``.

        The class's :attr:`natural_bounds` and the ``bounds`` the element was
        given, which take precedence. The automatic strategy of
        :func:`lftid.estimate` keeps its aided steps within them
        (``aids="auto"``); the plain procedures ignore them.
        """
        out = {n: b for n, b in zip(self.parameter_names, self.natural_bounds, strict=False)
               if b is not None}
        out.update({n: (lo, hi) for n, lo, hi in getattr(self, "bounds", None) or ()})
        return out

    def evaluate_scalar(self, p: np.ndarray, be: np.ndarray, order: int = 0) -> ScalarEvaluation:
        """Value and exact derivatives at N points.

        Parameters
        ----------
        p : ndarray, shape (N,)
            Element input.
        be : ndarray, shape (e,)
            Parameters, in the order of :attr:`parameter_names`.
        order : {0, 1, 2}
            Highest derivative order returned.

        Returns
        -------
        ScalarEvaluation
            ``q`` (N,), ``q_p`` (N,), ``q_be`` (N, e), ``q_pp`` (N,),
            ``q_pbe`` (N, e), ``q_bebe`` (N, e, e); derivatives above
            ``order`` are None.
        """
        order = _check_order(order)
        p = _check_array(p, (None,), "p")
        be = _check_array(be, (self.n_parameters,), "be")
        return self._evaluate(p, be, order)

    @abstractmethod
    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        """Evaluate with validated arguments (see :meth:`evaluate_scalar`)."""

    #: Index of the element's formula in :data:`SCALAR_FORMULAS`, None without one.
    #: Only the class that sets it has it (see :meth:`scalar_form`).
    scalar_code: ClassVar[int | None] = None

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        """The constants ``c`` of the element's scalar formula at ``be`` (shape (e,)).

        None where the formula is undefined there; the element's own
        :meth:`evaluate_scalar` then reports it.
        """
        return None

    def scalar_form(self, be: np.ndarray) -> tuple[int, list[float]] | None:
        """``(code, c)`` with ``scalar_value(code, p, c) == f(p, be)`` for one float ``p``.

        The fast path of the fixed-grid integrator. None for an element
        without a scalar formula: a user element, or a subclass of a
        built-in that does not set its own :attr:`scalar_code` (it may
        redefine the map).

        Parameters
        ----------
        be : ndarray, shape (e,)
            Parameters, in the order of :attr:`parameter_names`.
        """
        code = type(self).__dict__.get("scalar_code")
        if code is None:
            return None
        c = self.scalar_constants(np.asarray(be, dtype=float))
        return None if c is None else (int(code), c)


@dataclass(frozen=True)
class Linear(ScalarElement):
    """`q = be p`.

    Parameters
    ----------
    parameter : str
        Name of the gain `be`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    parameter: str = "be"
    bounds: Any = None

    def __post_init__(self) -> None:
        _check_name(self.parameter, "parameter")
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return (self.parameter,)

    scalar_code: ClassVar[int | None] = 0

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(be[0])]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        b = be[0]
        n = p.shape[0]
        return _result(order, b * p,
                       lambda: np.full(n, b), lambda: p[:, None].copy(),
                       lambda: np.zeros(n), lambda: np.ones((n, 1)),
                       lambda: np.zeros((n, 1, 1)))


def _q_linear(p: float, c: np.ndarray) -> float:
    """:class:`Linear` on one float: ``c = [be]``."""
    return c[0] * p


@dataclass(frozen=True)
class Cubic(ScalarElement):
    """`q = be p^3` (a hardening spring when `be > 0`).

    Parameters
    ----------
    parameter : str
        Name of the coefficient `be`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    parameter: str = "be"
    bounds: Any = None

    def __post_init__(self) -> None:
        _check_name(self.parameter, "parameter")
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return (self.parameter,)

    scalar_code: ClassVar[int | None] = 1

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(be[0])]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        b = be[0]
        p2 = p * p
        return _result(order, b * p2 * p,
                       lambda: 3.0 * b * p2, lambda: (p2 * p)[:, None],
                       lambda: 6.0 * b * p, lambda: (3.0 * p2)[:, None],
                       lambda: np.zeros((p.shape[0], 1, 1)))


def _q_cubic(p: float, c: np.ndarray) -> float:
    """:class:`Cubic` on one float: ``c = [be]``."""
    return c[0] * (p * p) * p


@dataclass(frozen=True)
class Polynomial(ScalarElement):
    """`q = sum_i c_i p^k_i` with fixed integer powers `k_i >= 0`.

    Parameters
    ----------
    powers : sequence of int
        The distinct powers `k_i`.
    parameters : sequence of str, optional
        Names of the coefficients `c_i`, one per power; default ``c<k_i>``.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    powers: tuple[int, ...] = (1, 3)
    parameters: tuple[str, ...] | None = None
    bounds: Any = None

    def __post_init__(self) -> None:
        powers = self.powers
        if isinstance(powers, numbers.Integral):
            powers = (powers,)
        if not isinstance(powers, Sequence) or isinstance(powers, str) or not powers:
            raise TypeError(f"`powers` must be a non-empty sequence of integers, got "
                            f"{self.powers!r}.")
        out = []
        for k in powers:
            if isinstance(k, bool) or not isinstance(k, numbers.Real):
                raise TypeError(f"`powers` must hold integers, got {type(k).__name__} {k!r}.")
            if not math.isfinite(float(k)) or k != int(k) or k < 0:
                raise ValueError(f"`powers` must hold integers >= 0, got {k!r} "
                                 f"(use OddPower for a real power).")
            out.append(int(k))
        dup = sorted({k for k in out if out.count(k) > 1})
        if dup:
            raise ValueError(f"`powers` repeats {dup}; the coefficients of a repeated power "
                             f"cannot be told apart.")
        object.__setattr__(self, "powers", tuple(out))
        names = self.parameters if self.parameters is not None else \
            tuple(f"c{k}" for k in out)
        object.__setattr__(self, "parameters", _check_names(names, "parameters", len(out)))
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.parameters  # type: ignore[return-value]

    scalar_code: ClassVar[int | None] = 3

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(len(self.powers)), *map(float, self.powers), *map(float, be)]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        k = np.asarray(self.powers, dtype=float)
        # Integer powers of p with numpy's 0**0 = 1, and zero columns where the
        # power drops below zero so that p = 0 gives no 0**(-1).
        def powers(shift: int) -> np.ndarray:
            kk = np.asarray(self.powers) - shift
            out = np.zeros((p.shape[0], k.size))
            ok = kk >= 0
            out[:, ok] = p[:, None] ** kk[ok]
            return out

        basis = powers(0)
        d1 = k * powers(1)             # d/dp p^k
        d2 = k * (k - 1.0) * powers(2)  # d2/dp2 p^k
        n = p.shape[0]
        return _result(order, basis @ be,
                       lambda: d1 @ be, basis,
                       lambda: d2 @ be, d1, lambda: np.zeros((n, k.size, k.size)))


def _q_polynomial(p: float, c: np.ndarray) -> float:
    """:class:`Polynomial` on one float: ``c = [m, k_1 .. k_m, c_1 .. c_m]``."""
    m = int(c[0])
    acc = 0.0
    for i in range(m):
        acc += p ** c[1 + i] * c[1 + m + i]
    return acc


@dataclass(frozen=True)
class OddPower(ScalarElement):
    """`q = be |p|^(n-1) p`, an odd power law with a fixed real exponent `n >= 1`.

    ``n = 1`` is linear, ``n = 3`` is :class:`Cubic`; a non-integer `n` models
    e.g. quadratic-like damping ``n = 2`` that keeps the sign of `p`.

    Derivatives: `q_p = be n |p|^(n-1)`, `q_pp = be n (n-1) |p|^(n-2) sign(p)`.
    At `p = 0` the second derivative is returned as 0, the value that odd
    symmetry gives: it is the exact limit for ``n = 1`` and ``n > 2``, the mean
    of the one-sided limits `±2 be` for ``n = 2``, and a convention for
    ``1 < n < 2``, where `q_pp` is singular (unbounded as `p -> 0`).

    Parameters
    ----------
    n : float
        Exponent, fixed (not estimated), ``n >= 1``.
    parameter : str
        Name of the coefficient `be`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    n: float
    parameter: str = "be"
    bounds: Any = None

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, numbers.Real):
            raise TypeError(f"`n` must be a real number, got {type(self.n).__name__} "
                            f"{self.n!r}.")
        if not (math.isfinite(float(self.n)) and self.n >= 1):
            raise ValueError(f"`n` must be finite and >= 1, got {float(self.n)!r}.")
        object.__setattr__(self, "n", float(self.n))
        _check_name(self.parameter, "parameter")
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return (self.parameter,)

    scalar_code: ClassVar[int | None] = 2

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(be[0]), self.n]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        b, n = be[0], self.n
        a = np.abs(p)
        a_n1 = a ** (n - 1.0)          # 0**0 = 1 gives the slope be at p = 0 for n = 1
        base = a_n1 * p

        def pp_basis() -> np.ndarray:
            if n == 1.0:
                return np.zeros_like(p)
            # |p|^(n-2) is infinite at p = 0 for n < 2: evaluate away from 0
            # and put the odd-symmetric value 0 there (see the class docstring).
            nz = a > 0.0
            safe = np.where(nz, a, 1.0)
            return np.where(nz, n * (n - 1.0) * safe ** (n - 2.0) * np.sign(p), 0.0)

        return _result(order, b * base,
                       lambda: b * n * a_n1, lambda: base[:, None],
                       lambda: b * pp_basis(), lambda: (n * a_n1)[:, None],
                       lambda: np.zeros((p.shape[0], 1, 1)))


def _q_odd_power(p: float, c: np.ndarray) -> float:
    """:class:`OddPower` on one float: ``c = [be, n]``."""
    return c[0] * (abs(p) ** (c[1] - 1.0) * p)


def _sech2(s: np.ndarray) -> np.ndarray:
    """`sech(s)^2` without overflow and without the cancellation of `1 - tanh^2`."""
    t = np.exp(-2.0 * np.abs(s))
    return 4.0 * t / (1.0 + t) ** 2


@dataclass(frozen=True)
class SmoothSaturation(ScalarElement):
    """`q = L tanh(g p / L)`: slope `g` at the origin, saturating at `±L`.

    With `s = g p / L`, `T = tanh s`, `S = sech^2 s`:
    `q_p = g S`, `q_pp = -2 g^2 T S / L`, `q_L = T - s S`, `q_g = p S`,
    `q_pL = 2 g s T S / L`, `q_pg = S (1 - 2 s T)`, `q_LL = -2 s^2 T S / L`,
    `q_Lg = 2 p s T S / L`, `q_gg = -2 p^2 T S / L`. `L = 0` is undefined.

    Parameters
    ----------
    parameters : (str, str)
        Names of the limit `L` and of the small-signal gain `g`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    parameters: tuple[str, str] = ("limit", "gain")
    bounds: Any = None
    natural_bounds: ClassVar[tuple[tuple[float, float] | None, ...]] = ((0.0, math.inf), None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", _check_names(self.parameters, "parameters", 2))
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.parameters

    scalar_code: ClassVar[int | None] = 4

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        if be[0] == 0.0:
            return None  # evaluate_scalar reports the undefined limit
        return [float(be[0]), float(be[1])]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        L, g = be
        if L == 0.0:
            raise ValueError(f"SmoothSaturation: the limit `{self.parameters[0]}` must be "
                             f"non-zero, got {float(L)!r}.")
        s = g * p / L
        T = np.tanh(s)
        n = p.shape[0]
        S = _sech2(s) if order >= 1 else None

        def q_be() -> np.ndarray:
            return np.stack([T - s * S, p * S], axis=1)

        def q_pbe() -> np.ndarray:
            return np.stack([2.0 * g * s * T * S / L, S * (1.0 - 2.0 * s * T)], axis=1)

        def q_bebe() -> np.ndarray:
            out = np.empty((n, 2, 2))
            out[:, 0, 0] = -2.0 * s * s * T * S / L
            out[:, 0, 1] = out[:, 1, 0] = 2.0 * p * s * T * S / L
            out[:, 1, 1] = -2.0 * p * p * T * S / L
            return out

        return _result(order, L * T,
                       lambda: g * S, q_be,
                       lambda: -2.0 * g * g * T * S / L, q_pbe, q_bebe)


def _q_saturation(p: float, c: np.ndarray) -> float:
    """:class:`SmoothSaturation` on one float: ``c = [L, g]``."""
    return c[0] * math.tanh(c[1] * p / c[0])


@dataclass(frozen=True)
class CoulombViscous(ScalarElement):
    """`q = fc tanh(p / w) + c p`: smoothed Coulomb friction plus viscous damping.

    The smoothing width `w` is fixed (not estimated); `tanh` replaces
    `sign(p)` so that the derivatives exist. With `T = tanh(p/w)` and
    `S = sech^2(p/w)`: `q_p = fc S / w + c`, `q_pp = -2 fc T S / w^2`,
    `q_fc = T`, `q_c = p`, `q_p,fc = S / w`, `q_p,c = 1`, `q_bebe = 0`.

    Parameters
    ----------
    width : float
        Smoothing width `w > 0`, in units of `p`; required, since a sensible
        value depends on the scale of `p`.
    parameters : (str, str)
        Names of the Coulomb level `fc` and of the viscous coefficient `c`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    width: float
    parameters: tuple[str, str] = ("fc", "c")
    bounds: Any = None
    natural_bounds: ClassVar[tuple[tuple[float, float] | None, ...]] = ((0.0, math.inf), None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", _check_positive(self.width, "width"))
        object.__setattr__(self, "parameters", _check_names(self.parameters, "parameters", 2))
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.parameters

    scalar_code: ClassVar[int | None] = 5

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(be[0]), float(be[1]), self.width]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        fc, c = be
        w = self.width
        x = p / w
        T = np.tanh(x)
        n = p.shape[0]
        S = _sech2(x) if order >= 1 else None

        def q_pbe() -> np.ndarray:
            return np.stack([S / w, np.ones(n)], axis=1)

        return _result(order, fc * T + c * p,
                       lambda: fc * S / w + c, lambda: np.stack([T, p], axis=1),
                       lambda: -2.0 * fc * T * S / (w * w), q_pbe,
                       lambda: np.zeros((n, 2, 2)))


def _q_coulomb(p: float, c: np.ndarray) -> float:
    """:class:`CoulombViscous` on one float: ``c = [fc, c, w]``."""
    return c[0] * math.tanh(p / c[2]) + c[1] * p


@dataclass(frozen=True)
class Freeplay(ScalarElement):
    """Smoothed freeplay (dead zone) of half-width `delta` and stiffness `k`.

    `q = k w [sp((p - delta)/w) - sp((-p - delta)/w)]` with the softplus
    `sp(x) = log(1 + e^x)` and a fixed smoothing width `w`. For
    `|p| < delta` by many `w` it is ~0; beyond, ~`k (p - delta sign p)`; as
    `w -> 0` it tends to the sharp dead zone. With `a = (p - delta)/w`,
    `b = (-p - delta)/w`, the sigmoid `sg = sp'` and `sg' = sg(x) sg(-x)`,
    `G = q / k`:

    * `G_p = sg(a) + sg(b)`, `G_delta = sg(b) - sg(a)`,
    * `G_pp = G_deltadelta = (sg'(a) - sg'(b)) / w`,
      `G_p,delta = -(sg'(a) + sg'(b)) / w`,

    and `q_k = G`, `q_p,k = G_p`, `q_k,delta = G_delta`, `q_kk = 0`, every
    other derivative is `k` times that of `G`. Softplus by
    :func:`numpy.logaddexp` and the sigmoid by :func:`scipy.special.expit`
    keep it finite for any `|p| / w`.

    Parameters
    ----------
    width : float
        Smoothing width `w > 0`, in units of `p`; required, since a sensible
        value depends on the scale of `p`.
    parameters : (str, str)
        Names of the stiffness `k` and of the half-gap `delta`.
    bounds : (low, high) or mapping of str to (low, high), optional
        Physical bounds on the parameters (:meth:`parameter_bounds`).
    """

    width: float
    parameters: tuple[str, str] = ("k", "delta")
    bounds: Any = None
    natural_bounds: ClassVar[tuple[tuple[float, float] | None, ...]] = (
        (0.0, math.inf), (0.0, math.inf))

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", _check_positive(self.width, "width"))
        object.__setattr__(self, "parameters", _check_names(self.parameters, "parameters", 2))
        object.__setattr__(self, "bounds", check_bounds(self.bounds, self.parameter_names) or None)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.parameters

    scalar_code: ClassVar[int | None] = 6

    def scalar_constants(self, be: np.ndarray) -> list[float] | None:
        return [float(be[0]), float(be[1]), self.width]

    def _evaluate(self, p: np.ndarray, be: np.ndarray, order: int) -> ScalarEvaluation:
        k, delta = be
        w = self.width
        a = (p - delta) / w
        b = (-p - delta) / w
        G = w * (np.logaddexp(0.0, a) - np.logaddexp(0.0, b))
        n = p.shape[0]
        if order == 0:
            return ScalarEvaluation(k * G)
        sa, sb = expit(a), expit(b)
        Gp, Gd = sa + sb, sb - sa
        if order == 1:
            return ScalarEvaluation(k * G, k * Gp, np.stack([G, k * Gd], axis=1))
        dsa, dsb = sa * expit(-a), sb * expit(-b)
        Gpp = (dsa - dsb) / w
        Gpd = -(dsa + dsb) / w
        q_bebe = np.zeros((n, 2, 2))
        q_bebe[:, 0, 1] = q_bebe[:, 1, 0] = Gd
        q_bebe[:, 1, 1] = k * Gpp  # G_deltadelta equals G_pp
        return ScalarEvaluation(k * G, k * Gp, np.stack([G, k * Gd], axis=1),
                                k * Gpp, np.stack([Gp, k * Gpd], axis=1), q_bebe)



def _logaddexp0(a: float) -> float:
    """``log(1 + e^a)`` as numpy's ``logaddexp(0, a)`` computes it."""
    if a == 0.0:
        return math.log(2.0)
    if a < 0.0:
        return math.log1p(math.exp(a))
    return a + math.log1p(math.exp(-a))


def _q_freeplay(p: float, c: np.ndarray) -> float:
    """:class:`Freeplay` on one float: ``c = [k, delta, w]``."""
    w = c[2]
    return c[0] * (w * (_logaddexp0((p - c[1]) / w) - _logaddexp0((-p - c[1]) / w)))


# -- the scalar formulas as one table --------------------------------------------------------

#: The built-in elements' scalar formulas ``q = f(p, c)``, indexed by
#: :attr:`ScalarElement.scalar_code`. Plain functions of one float and a
#: float array that numba compiles as they are; each keeps the operation
#: order of its element's numpy code, so both give the same numbers.
SCALAR_FORMULAS = (_q_linear, _q_cubic, _q_odd_power, _q_polynomial, _q_saturation,
                   _q_coulomb, _q_freeplay)


def scalar_value(code: int, p: float, c: np.ndarray) -> float:
    """``q = SCALAR_FORMULAS[code](p, c)`` in a form numba compiles (no function table).

    Parameters
    ----------
    code : int
        :attr:`ScalarElement.scalar_code` of the element.
    p : float
        Element input.
    c : ndarray
        The constants of :meth:`ScalarElement.scalar_form`.
    """
    if code == 0:
        return _q_linear(p, c)
    if code == 1:
        return _q_cubic(p, c)
    if code == 2:
        return _q_odd_power(p, c)
    if code == 3:
        return _q_polynomial(p, c)
    if code == 4:
        return _q_saturation(p, c)
    if code == 5:
        return _q_coulomb(p, c)
    return _q_freeplay(p, c)


#: What numba compiles, in order, so that :func:`scalar_value` calls compiled formulas.
SCALAR_HELPERS = ("_logaddexp0", *(f.__name__ for f in SCALAR_FORMULAS), "scalar_value")
