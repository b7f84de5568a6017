"""How an estimation (or one run of a sweep) ended: one enum for every layer.

:class:`Status` is a :class:`str` enum, so ``Estimate.status == "converged"``
and JSON files written before it existed keep working; each member carries
the one-letter code that sweep maps and study tables print and a sentence
that says what it means.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Status"]


class Status(StrEnum):
    """The end of an iteration.

    Attributes
    ----------
    letter : str
        One character for maps and tables (empty for ``CONVERGED``, whose
        cells show the number of steps instead).
    meaning : str
        What the status says, for legends and docs.
    """

    CONVERGED = "converged"
    MAX_STEPS = "max_steps"
    DIVERGED = "diverged"
    STALLED = "stalled"
    SINGULAR = "singular"
    FAILED = "failed"
    ERROR = "error"

    @property
    def letter(self) -> str:
        return _LETTERS[self]

    @property
    def meaning(self) -> str:
        return _MEANINGS[self]

    @classmethod
    def letter_of(cls, status: str | None) -> str:
        """The letter of a status given as text; ``"?"`` for one this version does not know."""
        try:
            return cls(status).letter
        except ValueError:
            return "?"


_LETTERS = {
    Status.CONVERGED: "",
    Status.MAX_STEPS: "M",
    Status.DIVERGED: "D",
    Status.STALLED: "L",
    Status.SINGULAR: "S",
    Status.FAILED: "F",
    Status.ERROR: "E",
}

_MEANINGS = {
    Status.CONVERGED: "the stopping rule was met",
    Status.MAX_STEPS: "the step limit was reached first",
    Status.DIVERGED: "the iterates or the cost grew without bound",
    Status.STALLED: "no step along the update lowered the cost",
    Status.SINGULAR: "the least-squares matrix V was singular",
    Status.FAILED: "a simulation or linear solve failed",
    Status.ERROR: "the run raised an exception (sweeps only)",
}
