"""Fixtures shared by the test folders (fixtures only: tests/estimation imports its own
conftest by name, so nothing here is imported).

``cubic_toml`` is the one copy of the small cubic-damper experiment that the
command line, result-folder, report and sweep tests configure; ``tiny_uav_study``
the one run of the smallest UAV study that the study-page tests read.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import settings

from lftid.studies.uav import StudySettings, run_study

# On CI the property tests draw the same examples every run, so that a
# submission's result does not depend on the draw; locally they explore.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

_CUBIC = """
[model]
benchmark = "cubic_damper"
[[record]]
benchmark = "cubic_damper"
noise = 0.002
seed = 1
n_samples = {n_samples}
[estimate]
x0 = {{pos = 0.5}}
{estimate_x0}max_steps = {max_steps}
"""


@pytest.fixture(scope="session")
def cubic_toml() -> Callable[..., str]:
    """``cubic_toml(n_samples=81, max_steps=30, estimate_x0=True, header="")``: TOML text.

    The built-in cubic-damper model on its built-in record (noise 0.002,
    seed 1), ``x0 = {pos = 0.5}``; ``estimate_x0 = "all"`` unless
    ``estimate_x0=False``; ``header`` goes before the tables (``name = ...``).
    """
    def make(*, n_samples: int = 81, max_steps: int = 30, estimate_x0: bool = True,
             header: str = "") -> str:
        return header + _CUBIC.format(
            n_samples=n_samples, max_steps=max_steps,
            estimate_x0='estimate_x0 = "all"\n' if estimate_x0 else "")
    return make


@pytest.fixture(scope="session")
def tiny_uav_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder of the UAV study on the smallest grids (about 20 s): one run a session.

    The study's own code path (:func:`lftid.studies.uav.run_study`) on one be
    guess, a 2 x 2 map and one aid, without the known-x0 protocol: every other
    section of ``results.json`` and of the page, in a tenth of ``--quick``'s
    time, for the tests of the study's page (``--quick`` itself is
    tests/studies/test_uav_study.py's).
    """
    out = tmp_path_factory.mktemp("uav-study-tiny")
    grids = StudySettings(be_paper=(2.0,), be_line=(2.0,), th_extra=None, map_size=2,
                          aids=("LM",), aid_map_stride=1, known_x0_aids=(),
                          known_x0=False, response_duration=0.05, lco_duration=0.1,
                          lco_be_factors=(1.0,))
    run_study(out, settings=grids, quiet=True, workers=0)
    return out
