"""The paper's numerical study (section VI) on the generic UAV: ``lftid demo``.

:func:`run_study` is the whole study; :mod:`lftid.studies.uav.study` holds
its stages (see its docstring for the protocol).
"""

from .study import (
    AIDS,
    FINE_CONTINUATION,
    LCO_INTEGRATOR,
    METHODS,
    PAPER_BE_UNIT,
    PAPER_FLUTTER,
    PAPER_MEAN_SQUARE,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
    StudySettings,
    classify,
    run_study,
)

__all__ = [
    "AIDS",
    "FINE_CONTINUATION",
    "LCO_INTEGRATOR",
    "METHODS",
    "PAPER_BE_UNIT",
    "PAPER_FLUTTER",
    "PAPER_MEAN_SQUARE",
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "PAPER_TABLE3",
    "PAPER_TABLE4",
    "StudySettings",
    "classify",
    "run_study",
]
