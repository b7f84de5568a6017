"""Fixtures of the study tests: the full UAV study, run at most once a session."""

from __future__ import annotations

from typing import Any

import pytest

from lftid.studies.uav import run_study


@pytest.fixture(scope="session")
def full_study(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The full UAV study (``lftid demo``, about five minutes on 2 cores): its results.json.

    Session-scoped so that every slow test that needs the full study shares
    one run; only tests marked ``slow`` should ask for it.
    """
    out = tmp_path_factory.mktemp("uav-study-full")
    return run_study(out, quiet=True)
