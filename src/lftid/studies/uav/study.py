"""The study as one module, as it was before it was split (:mod:`lftid.studies.uav`).

Kept so that ``lftid.studies.uav.study`` (and its deprecated alias
``lftid.benchmarks.uav_study``) still gives the names it gave: the public
ones of :mod:`lftid.studies.uav` and the stages and helpers scripts and
tests reached in it (``name as name``: re-exported on purpose). New code imports
from the package or its modules.
"""

from __future__ import annotations

from .aids import _aid_table as _aid_table
from .aids import _maps as _maps
from .aids import _target as _target
from .data import _data as _data
from .data import _hinge_rotation as _hinge_rotation
from .data import _step_record as _step_record
from .histories import _histories as _histories
from .outcomes import COUNTS as COUNTS
from .outcomes import _Outcome as _Outcome
from .outcomes import _outcome as _outcome
from .outcomes import classify
from .paper import (
    PAPER_BE_UNIT,
    PAPER_FLUTTER,
    PAPER_MEAN_SQUARE,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE3,
    PAPER_TABLE4,
)
from .report import _clean as _clean
from .report import _md_table as _md_table
from .report import _write as _write
from .responses import _lco_table as _lco_table
from .responses import _responses as _responses
from .run import run_study
from .settings import (
    AIDS,
    FINE_CONTINUATION,
    METHODS,
    StudySettings,
)
from .settings import BE_BOUNDS as BE_BOUNDS
from .settings import LCO_INTEGRATOR as LCO_INTEGRATOR
from .settings import _Protocol as _Protocol
from .settings import _slug as _slug
from .state import _Study as _Study
from .sweeps import _known_x0_protocol as _known_x0_protocol
from .sweeps import _sweeps as _sweeps
from .table4 import _adaptive_check as _adaptive_check
from .table4 import _table4 as _table4
from .tables import _build as _build
from .tables import _choose_set3 as _choose_set3
from .tables import _table1 as _table1
from .tables import _table2 as _table2
from .tables import _table2_forms as _table2_forms
from .tables import _table3 as _table3
from .verdict import _verdict as _verdict

__all__ = [
    "AIDS",
    "FINE_CONTINUATION",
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

