"""Deprecated alias of :mod:`lftid.cases` and :mod:`lftid.studies.uav` (removed in 0.3).

``lftid.benchmarks.cubic_damper``, ``.hfb320`` and ``.generic_uav`` are the
modules of :mod:`lftid.cases`; ``lftid.benchmarks.uav_study`` is
:mod:`lftid.studies.uav.study`. Importing this package warns once.
"""

import sys
import warnings

from lftid.cases import cubic_damper, generic_uav, hfb320
from lftid.studies.uav import study as uav_study

warnings.warn("`lftid.benchmarks` is deprecated: use `lftid.cases` (the built-in models and data) "
              "and `lftid.studies.uav` (the paper's study)", DeprecationWarning, stacklevel=2)

for _name, _module in (("cubic_damper", cubic_damper), ("hfb320", hfb320),
                       ("generic_uav", generic_uav), ("uav_study", uav_study)):
    sys.modules[f"{__name__}.{_name}"] = _module

__all__ = ["cubic_damper", "generic_uav", "hfb320", "uav_study"]
