"""Fixtures shared by the test folders (fixtures only: tests/estimation imports its own
conftest by name, so nothing here is imported).

``cubic_toml`` is the one copy of the small cubic-damper experiment that the
command line, result-folder, report and sweep tests configure.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import pytest
from hypothesis import settings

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
