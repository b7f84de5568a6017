"""Compile sympy expressions into functions vectorised over time points.

Used by the symbolic parameterised matrices, the sympy-defined nonlinear
elements and :class:`~lftid.models.statespace.StateSpaceModel`: their
derivatives are taken exactly by sympy, then evaluated by numpy for all
time points at once.
"""

from __future__ import annotations

import ast
import tokenize
from collections.abc import Sequence

import numpy as np
import sympy
from sympy.core.function import AppliedUndef
from sympy.parsing.sympy_parser import convert_xor, standard_transformations, stringify_expr

__all__ = ["CompiledArray", "as_expression", "parse_problem", "symbols_of"]

#: What :func:`sympy.sympify` applies to a string (``^`` is a power, as in sympify).
_TRANSFORMATIONS = (*standard_transformations, convert_xor)


def parse_problem(text: str) -> str | None:
    """Why sympy cannot read ``text`` as an expression, in one line; None when it can.

    Only the syntax is checked (nothing is evaluated): an unknown name or a
    wrong type is for the model to report. The position counts characters
    from 1, as an editor's column does.
    """
    if not text.strip():
        return "the expression is empty"
    try:
        # The Python code sympify would evaluate, compiled but not run.
        compile(stringify_expr(text, {}, {}, _TRANSFORMATIONS), "<expression>", "eval")
        return None
    except (SyntaxError, tokenize.TokenError, ValueError):
        pass
    try:
        ast.parse(text, mode="eval")
    except SyntaxError as exc:
        # Python's own message and column, on the text as written (sympy's
        # transformed code has other columns).
        if exc.offset and 1 <= exc.offset <= len(text):
            return f"{exc.msg} at character {exc.offset}"
        return f"it ends at character {len(text)} before the expression is complete"
    return "invalid syntax"


def as_expression(value: object, local: dict[str, sympy.Symbol], what: str) -> sympy.Expr:
    """Parse a string (or pass a sympy expression) with the given symbols.

    Names that are not in ``local`` are an error that names them, so a typo
    in a parameter name is caught where the model is built.
    """
    if isinstance(value, sympy.Basic):
        expr = value
    elif isinstance(value, (int, float)):
        expr = sympy.Float(value) if isinstance(value, float) else sympy.Integer(value)
    elif isinstance(value, str):
        try:
            expr = sympy.sympify(value, locals=dict(local))
        except Exception as exc:  # sympify evaluates text: any failure is a parse error
            raise ValueError(f"{what}: cannot parse {value!r}: "
                             f"{parse_problem(value) or _first_line(exc)}.") from None
        if not isinstance(expr, sympy.Basic):
            # sympify evaluates Python names: "all" or "print" give a function
            raise ValueError(f"{what}: {value!r} is not an expression (it names the Python "
                             f"object {expr!r}).")
    else:
        raise TypeError(f"{what}: expected a string or a sympy expression, got "
                        f"{type(value).__name__}.")
    unknown = sorted(str(s) for s in expr.free_symbols if str(s) not in local)
    # sympify turns an unknown `f(x)` into an undefined function, which has no
    # derivative or numpy form: report it like an unknown name.
    unknown += sorted({f"{f.func}()" for f in expr.atoms(AppliedUndef)
                       if str(f.func) not in local})
    if unknown:
        raise ValueError(f"{what}: unknown names {unknown} in {value!r}; known names are "
                         f"{sorted(local)}.")
    # Re-bind to the given Symbol objects (sympify may create equal-named ones
    # with other assumptions).
    return expr.subs({s: local[str(s)] for s in expr.free_symbols})


def _first_line(exc: Exception) -> str:
    """What went wrong, without sympy's wrapping: the first line of the cause."""
    cause = getattr(exc, "base_exc", None) or exc
    return (str(cause).strip().splitlines() or [type(cause).__name__])[0]


def symbols_of(names: Sequence[str]) -> list[sympy.Symbol]:
    """Real sympy symbols with the given names."""
    return [sympy.Symbol(n, real=True) for n in names]


class CompiledArray:
    """An array of sympy expressions evaluated for N time points at once.

    Parameters
    ----------
    exprs : array_like of sympy expressions
        Any shape ``S`` (a sympy Matrix, an ``Array`` or nested lists).
    groups : sequence of sequences of Symbol
        The arguments, in groups; each group is called with one numpy array
        whose last axis runs over the group's symbols.
    batched : sequence of bool
        For each group, whether its array has a leading time axis (N, k) or
        is shared by all time points (k,).

    Calling the object with one array per group returns an array of shape
    ``(N, *S)``. Only the non-zero entries are compiled, since Jacobians and
    Hessians of models are mostly zero.
    """

    def __init__(self, exprs: object, groups: Sequence[Sequence[sympy.Symbol]],
                 batched: Sequence[bool]):
        arr = sympy.Array(exprs) if not isinstance(exprs, sympy.NDimArray) else exprs
        self.shape: tuple[int, ...] = tuple(arr.shape)
        flat = list(sympy.flatten(arr.tolist())) if self.shape else [arr[()]]
        self._nonzero = [i for i, e in enumerate(flat) if not (e == 0)]
        self._groups = [list(g) for g in groups]
        self._batched = list(batched)
        symbols = [s for g in self._groups for s in g]
        exprs_nz = [flat[i] for i in self._nonzero]
        self._const = all(not e.free_symbols for e in exprs_nz)
        # dummify: a symbol named like a numpy function (`sin`, `exp`) would
        # otherwise shadow that function inside the generated code.
        self._fn = sympy.lambdify(symbols, exprs_nz, modules="numpy", cse=True,
                                  dummify=True) if exprs_nz else None

    def __call__(self, *values: np.ndarray) -> np.ndarray:
        n_points = 1
        for v, b in zip(values, self._batched, strict=True):
            if b:
                n_points = np.shape(v)[0]
                break
        size = int(np.prod(self.shape)) if self.shape else 1
        out = np.zeros((n_points, size))
        if self._fn is not None:
            args = []
            for v, g, b in zip(values, self._groups, self._batched, strict=True):
                v = np.asarray(v, dtype=float)
                for j in range(len(g)):
                    args.append(v[:, j] if b else v[j])
            results = self._fn(*args)
            for idx, res in zip(self._nonzero, results, strict=True):
                out[:, idx] = res
        return out.reshape((n_points, *self.shape))
