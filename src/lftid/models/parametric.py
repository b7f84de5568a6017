"""Matrices that depend on named parameters, with exact derivatives.

Each matrix of an LFT model (MATH.md section 1, eqs. 8-11) is one of

* :class:`ConstantMatrix`: no parameter;
* :class:`AffineMatrix`: ``M0 + sum_i th_i M_i`` (second derivatives zero);
* :class:`SymbolicMatrix`: any sympy expression in named symbols, first and
  second derivatives by sympy.

All three give ``value(th)`` of shape (rows, cols), ``d1(th)`` of shape
(d, rows, cols) and ``d2(th)`` of shape (d, d, rows, cols), where ``th`` is
the vector of the matrix's own :attr:`parameter_names` (d of them), and
``d1_support()``, the entries of each ``d1`` slice that can be non-zero at
any ``th``: an element parameter's slice has one, so the model multiplies
by it with an index instead of a dense product
(:mod:`lftid.models.sparsity`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np
import sympy

from .symbolic import CompiledArray, _first_line, as_expression, parse_problem, symbols_of

__all__ = [
    "AffineMatrix",
    "ConstantMatrix",
    "ParametricMatrix",
    "SymbolicMatrix",
    "as_parametric",
]


def _as_2d(value: object, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be a numeric matrix, got "
                        f"{type(value).__name__}.") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ValueError(f"`{name}` must be 2-D, got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` has non-finite entries.")
    return arr


class ParametricMatrix(ABC):
    """A matrix-valued function of named parameters.

    Attributes
    ----------
    shape : tuple of int
        (rows, cols).
    parameter_names : tuple of str
        The parameters it depends on, in the order of the vector ``th``
        passed to :meth:`value`, :meth:`d1`, :meth:`d2`.
    """

    shape: tuple[int, int]
    parameter_names: tuple[str, ...]

    @property
    def is_constant(self) -> bool:
        return not self.parameter_names

    @property
    @abstractmethod
    def is_affine(self) -> bool:
        """True when the second derivatives vanish identically."""

    @property
    def is_zero(self) -> bool:
        """True when the matrix is identically zero."""
        return False

    @abstractmethod
    def value(self, th: np.ndarray) -> np.ndarray:
        """The matrix at ``th``, shape (rows, cols)."""

    @abstractmethod
    def d1(self, th: np.ndarray) -> np.ndarray:
        """First derivatives, shape (d, rows, cols): ``d1[l] = dM/dth_l``."""

    @abstractmethod
    def d2(self, th: np.ndarray) -> np.ndarray:
        """Second derivatives, shape (d, d, rows, cols)."""

    def d1_support(self) -> np.ndarray:
        """Where ``d1`` can be non-zero, whatever ``th``: bool, shape (d, rows, cols).

        The default, every entry, is right for any matrix; the subclasses
        know better. A second derivative vanishes wherever the first does.
        """
        return np.ones((len(self.parameter_names), *self.shape), dtype=bool)


class ConstantMatrix(ParametricMatrix):
    """A matrix that depends on no parameter."""

    parameter_names = ()

    def __init__(self, M: object, name: str = "M"):
        self._M = _as_2d(M, name)
        self._M.setflags(write=False)
        self.shape = self._M.shape

    @classmethod
    def zeros(cls, rows: int, cols: int) -> ConstantMatrix:
        return cls(np.zeros((rows, cols)))

    @property
    def is_affine(self) -> bool:
        return True

    @property
    def is_zero(self) -> bool:
        return not np.any(self._M)

    def value(self, th: np.ndarray) -> np.ndarray:
        return self._M

    def d1(self, th: np.ndarray) -> np.ndarray:
        return np.zeros((0, *self.shape))

    def d2(self, th: np.ndarray) -> np.ndarray:
        return np.zeros((0, 0, *self.shape))

    def d1_support(self) -> np.ndarray:
        return np.zeros((0, *self.shape), dtype=bool)

    def __repr__(self) -> str:
        return f"ConstantMatrix(shape={self.shape})"


class AffineMatrix(ParametricMatrix):
    """``M0 + sum_i th_i M_i``.

    Parameters
    ----------
    M0 : array_like, shape (rows, cols)
        The part that does not depend on the parameters.
    terms : mapping of str to array_like
        ``{name: M_i}``, each of the shape of ``M0``.

    Examples
    --------
    The paper's `th1 = A(22, 8)` (1-based) as a parameter of an otherwise
    numeric `A`:

    >>> A = AffineMatrix.with_elements(A_numeric, {"th1": (21, 7)})  # doctest: +SKIP
    """

    def __init__(self, M0: object, terms: Mapping[str, object], name: str = "M"):
        self._M0 = _as_2d(M0, f"{name} (M0)")
        self.shape = self._M0.shape
        if not isinstance(terms, Mapping):
            raise TypeError(f"`terms` of {name} must map parameter names to matrices.")
        mats = []
        for key, Mi in terms.items():
            Mi = _as_2d(Mi, f"{name} term {key!r}")
            if Mi.shape != self.shape:
                raise ValueError(f"{name}: term {key!r} has shape {Mi.shape}; M0 has shape "
                                 f"{self.shape}.")
            mats.append(Mi)
        self.parameter_names = tuple(str(k) for k in terms)
        self._D = np.array(mats).reshape(len(mats), *self.shape)
        self._M0.setflags(write=False)
        self._D.setflags(write=False)

    @classmethod
    def with_elements(cls, M: object, elements: Mapping[str, tuple[int, int]],
                      name: str = "M") -> AffineMatrix:
        """A numeric matrix whose listed elements become parameters.

        ``elements`` maps a parameter name to a 0-based ``(row, col)``; the
        numeric value there is replaced by the parameter.
        """
        M0 = _as_2d(M, name).copy()
        terms = {}
        for key, (i, j) in elements.items():
            if not (0 <= i < M0.shape[0] and 0 <= j < M0.shape[1]):
                raise ValueError(f"{name}: element {(i, j)} for {key!r} is outside the "
                                 f"matrix of shape {M0.shape}.")
            E = np.zeros_like(M0)
            E[i, j] = 1.0
            M0[i, j] = 0.0
            terms[key] = E
        return cls(M0, terms, name=name)

    @property
    def is_affine(self) -> bool:
        return True

    def value(self, th: np.ndarray) -> np.ndarray:
        return self._M0 + np.tensordot(np.asarray(th, dtype=float), self._D, axes=(0, 0))

    def d1(self, th: np.ndarray) -> np.ndarray:
        return self._D

    def d2(self, th: np.ndarray) -> np.ndarray:
        d = len(self.parameter_names)
        return np.zeros((d, d, *self.shape))

    def d1_support(self) -> np.ndarray:
        return self._D != 0.0

    def __repr__(self) -> str:
        return f"AffineMatrix(shape={self.shape}, parameters={list(self.parameter_names)})"


def _free_symbols(entry: object, what: str) -> set:
    """Symbols of one matrix entry, parsed without binding any name yet."""
    if isinstance(entry, sympy.Basic):
        return set(entry.free_symbols)
    if isinstance(entry, (int, float)):
        return set()
    if not isinstance(entry, str):
        raise TypeError(f"{what}: expected a number, a string or a sympy expression, got "
                        f"{type(entry).__name__}.")
    try:
        expr = sympy.sympify(entry)
    except Exception as exc:  # sympify evaluates text: any failure means "cannot parse"
        raise ValueError(f"{what}: cannot parse {entry!r}: "
                         f"{parse_problem(entry) or _first_line(exc)}.") from None
    if not isinstance(expr, sympy.Basic):
        raise ValueError(f"{what}: {entry!r} is not a mathematical expression.")
    return set(expr.free_symbols)


class SymbolicMatrix(ParametricMatrix):
    """A matrix given by sympy expressions in named parameters.

    Parameters
    ----------
    expr : sympy.Matrix or nested sequence of expressions or strings
        The matrix.
    parameters : sequence of str, optional
        The parameter names, in order. Default: the free symbols of ``expr``
        sorted by name.
    constants : mapping of str to float, optional
        Named constants substituted before differentiation.
    """

    def __init__(self, expr: object, parameters: Sequence[str] | None = None,
                 constants: Mapping[str, float] | None = None, name: str = "M"):
        constants = dict(constants or {})
        if isinstance(expr, sympy.MatrixBase):
            mat = sympy.Matrix(expr)
            if parameters is None:
                parameters = sorted(str(s) for s in mat.free_symbols if str(s) not in constants)
            rows = mat.tolist()
        else:
            rows = expr if isinstance(expr, (list, tuple)) else [[expr]]
            rows = [r if isinstance(r, (list, tuple)) else [r] for r in rows]
            if parameters is None:
                found: set[str] = set()
                for i, r in enumerate(rows):
                    for j, e in enumerate(r):
                        found |= {str(s) for s in _free_symbols(e, f"{name}[{i},{j}]")}
                parameters = sorted(found - set(constants))
        self.parameter_names = tuple(str(p) for p in parameters)
        syms = symbols_of(self.parameter_names)
        local = {str(s): s for s in syms}
        local.update({k: sympy.Float(v) for k, v in constants.items()})
        parsed = [[as_expression(e, local, f"{name}[{i},{j}]") for j, e in enumerate(r)]
                  for i, r in enumerate(rows)]
        if len({len(r) for r in parsed}) != 1:
            raise ValueError(f"`{name}`: rows have unequal lengths.")
        mat = sympy.Matrix(parsed)
        self.shape = (mat.rows, mat.cols)
        self.expression = mat
        d = len(syms)
        jac = [mat.diff(s) for s in syms]
        hess = [[jac[a].diff(s) for s in syms] for a in range(d)]
        self._affine = all(h.is_zero_matrix for row in hess for h in row)
        self._support = np.array([[[not (e == 0) for e in row] for row in j.tolist()]
                                  for j in jac], dtype=bool).reshape(d, *self.shape)
        self._value = CompiledArray(mat, [syms], [False])
        self._d1 = CompiledArray(sympy.Array([j.tolist() for j in jac]), [syms], [False]) \
            if d else None
        self._d2 = CompiledArray(sympy.Array([[h.tolist() for h in row] for row in hess]),
                                 [syms], [False]) if d else None

    @property
    def is_affine(self) -> bool:
        return self._affine

    @property
    def is_zero(self) -> bool:
        return bool(self.expression.is_zero_matrix)

    def value(self, th: np.ndarray) -> np.ndarray:
        return self._value(np.asarray(th, dtype=float))[0]

    def d1(self, th: np.ndarray) -> np.ndarray:
        if self._d1 is None:
            return np.zeros((0, *self.shape))
        return self._d1(np.asarray(th, dtype=float))[0]

    def d2(self, th: np.ndarray) -> np.ndarray:
        if self._d2 is None:
            return np.zeros((0, 0, *self.shape))
        return self._d2(np.asarray(th, dtype=float))[0]

    def d1_support(self) -> np.ndarray:
        return self._support.copy()

    def __repr__(self) -> str:
        return f"SymbolicMatrix(shape={self.shape}, parameters={list(self.parameter_names)})"


def as_parametric(value: object, name: str) -> ParametricMatrix:
    """Accept a ParametricMatrix, a sympy Matrix or a numeric array."""
    if isinstance(value, ParametricMatrix):
        return value
    if isinstance(value, sympy.MatrixBase):
        if not value.free_symbols:
            return ConstantMatrix(np.array(value.tolist(), dtype=float), name=name)
        return SymbolicMatrix(value, name=name)
    return ConstantMatrix(value, name=name)
