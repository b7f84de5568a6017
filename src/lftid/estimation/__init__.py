"""Estimation by quasi-linearization: procedures, linearization, propagation, the engine."""

from .estimate import estimate
from .lstsq import SingularInformationError, rcond
from .procedures import (
    KOGAN,
    KOGAN_EQ42,
    PROCEDURES,
    QL2,
    TANGENT_HYPERBOLAS,
    TRAPEZOIDAL,
    Procedure,
    Term,
    get_procedure,
)
from .result import Estimate, Flag, StepRecord

__all__ = [
    "KOGAN",
    "KOGAN_EQ42",
    "PROCEDURES",
    "QL2",
    "TANGENT_HYPERBOLAS",
    "TRAPEZOIDAL",
    "Estimate",
    "Flag",
    "Procedure",
    "SingularInformationError",
    "StepRecord",
    "Term",
    "estimate",
    "get_procedure",
    "rcond",
]
