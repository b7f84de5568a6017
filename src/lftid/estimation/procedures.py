"""Quasi-linearization procedures as data: the coefficients of eq. (31).

The interpolation function (MATH.md 4.1, eq. 31)::

    phiH(z_{k+1}) = sum_{j=0..l} 1/j! sum_{i=1..r_j} a_ij
                    phi^(j)(z_k + g_ij (z_{k+1} - z_k)) (z_{k+1} - z_k)^j

is declared by its terms ``Term(derivative=j, weight=a_ij, at=g_ij)``. A
:class:`Procedure` checks conditions (32) when it is made and reports the
order ``r`` it achieves: expanding each term in a Taylor series about
``z_k``, the coefficient of ``phi^(n) D^n`` is
``sum_{j<=n} sum_i a_ij g_ij^(n-j) / (j! (n-j)!)``, and (32) asks it to be
``1/n!`` for ``n = 0 .. r-1``.

An iteration of an order-``r`` procedure runs ``r - 1`` linear
least-squares steps: step 1 is a classic QL step; each later step evaluates
the terms with every factor but one frozen at the previous step's increment
``D`` (eq. 33), which keeps the model linear in the unknown ``z_{k+1}``.
The engine loops over these steps and never names a method.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

from ..names import shown

__all__ = [
    "KOGAN",
    "KOGAN_EQ42",
    "PROCEDURES",
    "QL2",
    "TANGENT_HYPERBOLAS",
    "TRAPEZOIDAL",
    "Procedure",
    "Term",
    "get_procedure",
]

_MAX_ORDER_CHECKED = 8
_TOL = 1e-12


@dataclass(frozen=True)
class Term:
    """One term ``1/j! a phi^(j)(z_k + g D) D^j`` of eq. (31).

    Parameters
    ----------
    derivative : {0, 1, 2}
        ``j``: the order of the derivative of `phi` (second derivatives are
        the most the models provide).
    weight : float
        ``a_ij``.
    at : float
        ``g_ij``: where between ``z_k`` (0) and the new iterate (1) the
        derivative is evaluated.
    parameter_state_at : float, optional
        Only for variants outside eq. (31): evaluate the parameter columns
        of the Jacobian with the *state* at ``z_k + parameter_state_at D``
        (parameters still at ``at``). ``KOGAN_EQ42`` uses 0, the paper's
        literal eq. (42).
    """

    derivative: int
    weight: float
    at: float = 0.0
    parameter_state_at: float | None = None

    def __post_init__(self):
        if self.derivative not in (0, 1, 2):
            raise ValueError(f"Term.derivative must be 0, 1 or 2, got {self.derivative!r}.")
        if self.derivative == 0 and self.at != 0.0:
            raise ValueError("a zeroth-derivative term must sit at z_k (at=0): the linear model "
                             "must equal phi(z_k) there.")
        if self.parameter_state_at is not None and self.derivative != 1:
            raise ValueError("`parameter_state_at` applies to first-derivative terms only.")


@dataclass(frozen=True)
class Procedure:
    """A quasi-linearization procedure given by the terms of eq. (31).

    Parameters
    ----------
    name : str
        Its name (used in results and reports).
    terms : tuple of Term
        The terms; there must be a zeroth-derivative term of total weight 1
        and first-derivative terms of total weight 1 (order >= 2).
    order : int, optional
        The order to expect. Default: the order conditions (32) give. When
        given, it must not exceed what (32) allows.
    description : str
        One line for printouts.
    steps : int, optional
        Steps per iteration; default ``r - 1`` with ``r`` from (32).

    Attributes
    ----------
    order : int
        The order of convergence ``r`` that conditions (32) guarantee.
    steps_per_iteration : int
        ``r - 1`` linear least-squares steps.
    needs_second_derivatives : bool
        Whether a term uses ``phi''`` (the engine computes it only then).
    """

    name: str
    terms: tuple[Term, ...]
    order: int = 0
    description: str = ""
    steps: int = 0
    condition_residuals: tuple[float, ...] = field(default=(), compare=False)

    def __post_init__(self):
        terms = tuple(self.terms)
        if not terms or not all(isinstance(t, Term) for t in terms):
            raise TypeError("`terms` must be a non-empty sequence of Term.")
        object.__setattr__(self, "terms", terms)
        residuals = tuple(order_condition_residual(terms, n)
                          for n in range(_MAX_ORDER_CHECKED + 1))
        achieved = 0
        for res in residuals:
            if abs(res) > _TOL:
                break
            achieved += 1
        if achieved < 2:
            raise ValueError(
                f"procedure {self.name!r} is not consistent: conditions (32) fail at n = "
                f"{achieved} (residual {residuals[achieved]:+.3g}); the zeroth-derivative "
                "weights must sum to 1 and the first-derivative ones to 1.")
        steps = self.steps or achieved - 1
        if any(t.parameter_state_at is not None for t in terms):
            # A variant outside eq. (31): it runs the steps of its eq. (31)
            # counterpart, but (32) guarantees it no more than second order.
            achieved = 2
        if self.order and self.order > achieved:
            raise ValueError(f"procedure {self.name!r}: conditions (32) give order {achieved},"
                             f" not the {self.order} declared.")
        if int(steps) != steps or steps < 1:
            raise ValueError(f"`steps` must be a positive integer, got {shown(steps)}.")
        object.__setattr__(self, "order", self.order or achieved)
        object.__setattr__(self, "steps", int(steps))
        object.__setattr__(self, "condition_residuals", residuals)

    @property
    def steps_per_iteration(self) -> int:
        """Linear least-squares steps per iteration (``r - 1`` by default)."""
        return self.steps

    @property
    def needs_second_derivatives(self) -> bool:
        return any(t.derivative == 2 for t in self.terms)

    def __str__(self) -> str:
        return f"{self.name} (order {self.order}, {self.steps_per_iteration} step(s)/iteration)"


def order_condition_residual(terms: tuple[Term, ...], n: int) -> float:
    """Residual of condition (32) for the n-th derivative of `phi`.

    ``n! sum_{j<=n} sum_i a_ij g_ij^(n-j) / (j! (n-j)!) - 1``: zero when the
    interpolation function reproduces the n-th Taylor term of `phi`.
    """
    total = 0.0
    for t in terms:
        if t.derivative <= n:
            k = n - t.derivative
            total += comb(n, t.derivative) * t.weight * (t.at ** k if k else 1.0)
    return total - 1.0


QL2 = Procedure("ql2", (Term(0, 1.0), Term(1, 1.0, 0.0)),
                description="classic Bellman-Kalaba quasi-linearization (eqs. 19-30)")
TANGENT_HYPERBOLAS = Procedure(
    "tangent-hyperbolas", (Term(0, 1.0), Term(1, 1.0, 0.0), Term(2, 1.0, 0.0)),
    description="method of tangent hyperbolas (eqs. 33-40)")
KOGAN = Procedure("kogan", (Term(0, 1.0), Term(1, 1.0, 0.5)),
                  description="Kogan: Jacobian at the midpoint (eqs. 41-43 via eq. 31)")
KOGAN_EQ42 = Procedure(
    "kogan-eq42", (Term(0, 1.0), Term(1, 1.0, 0.5, parameter_state_at=0.0)),
    description="Kogan as eq. 42 is printed: parameter columns with the state at z_k")
TRAPEZOIDAL = Procedure(
    "trapezoidal", (Term(0, 1.0), Term(1, 0.5, 0.0), Term(1, 0.5, 1.0)),
    description="trapezoidal Newton variant: Jacobian averaged over z_k and z_k+1 (MATH 4.4)")

PROCEDURES: dict[str, Procedure] = {
    "ql2": QL2,
    "tangent-hyperbolas": TANGENT_HYPERBOLAS,
    "th": TANGENT_HYPERBOLAS,
    "kogan": KOGAN,
    "kogan-eq42": KOGAN_EQ42,
    "trapezoidal": TRAPEZOIDAL,
}


def get_procedure(method: str | Procedure) -> Procedure:
    """A procedure by name (see :data:`PROCEDURES`) or the object itself."""
    if isinstance(method, Procedure):
        return method
    if isinstance(method, str) and method.lower() in PROCEDURES:
        return PROCEDURES[method.lower()]
    raise ValueError(f"unknown `method` {method!r}; choose one of {sorted(PROCEDURES)} or "
                     "pass a Procedure.")
