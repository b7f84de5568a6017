"""`lftid.cases.generic_uav` is a package now: every public name is still one import away."""

from __future__ import annotations

import importlib

import lftid.cases.generic_uav as uav


def test_every_name_of_all_is_importable_from_the_package_and_defined_in_one_submodule():
    assert len(set(uav.__all__)) == len(uav.__all__)
    namespace: dict[str, object] = {}
    exec(f"from {uav.__name__} import *", namespace)  # what a star import gives
    assert set(uav.__all__) <= set(namespace)
    for name in uav.__all__:
        obj = getattr(uav, name)
        if callable(obj):  # classes and functions: the submodule's own object, not a copy
            home = importlib.import_module(obj.__module__)
            assert home.__name__.startswith(uav.__name__ + "."), name
            assert getattr(home, name) is obj, name
