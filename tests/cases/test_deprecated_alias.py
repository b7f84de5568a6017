"""`lftid.benchmarks` stays importable for one release, as an alias that warns."""

import importlib
import sys

import pytest


def test_lftid_benchmarks_is_a_warning_alias_of_the_cases_and_the_study():
    for name in [m for m in sys.modules if m == "lftid.benchmarks" or
                 m.startswith("lftid.benchmarks.")]:
        del sys.modules[name]
    with pytest.warns(DeprecationWarning, match="lftid.cases"):
        old = importlib.import_module("lftid.benchmarks.generic_uav")
    from lftid.cases import generic_uav
    from lftid.studies.uav import study

    assert old is generic_uav
    assert importlib.import_module("lftid.benchmarks.uav_study") is study
    from lftid.benchmarks.cubic_damper import cubic_damper  # the old spelling still works

    assert cubic_damper().n_states == 2
