"""Fixtures shared by the test folders (fixtures only: tests/estimation imports its own
conftest by name, so nothing here is imported).

``cubic_toml`` is the one copy of the small cubic-damper experiment that the
command line, result-folder, report and sweep tests configure; ``quick_demo``
the one run of ``lftid demo --quick`` that the study's and its page's tests read;
``held_elsewhere`` a second process holding a folder's lock (:mod:`lftid.io.lock`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from hypothesis import settings

import lftid
from lftid.cli import cli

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


_HOLDER = textwrap.dedent("""
    import sys, time
    from lftid.io.lock import hold
    with hold(sys.argv[1]):
        print("held", flush=True)
        time.sleep(120)
""")


@pytest.fixture
def held_elsewhere() -> Iterator[Callable[[Path], subprocess.Popen]]:
    """``held_elsewhere(folder)``: a second Python process holding ``folder``'s lock.

    Returns once the lock is held; the process (its ``pid``; ``kill()`` it to
    leave a stale lock file) is killed after the test. Its command line ends
    in ``--tag``, for the messages that name it.
    """
    procs: list[subprocess.Popen] = []
    src = str(Path(lftid.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}

    def start(folder: Path) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(folder), "--tag"],
                                stdout=subprocess.PIPE, text=True, env=env)
        procs.append(proc)
        assert proc.stdout.readline().strip() == "held"
        return proc

    yield start
    for proc in procs:
        proc.kill()
        proc.wait()
        proc.stdout.close()


@pytest.fixture(scope="session")
def quick_demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Result]:
    """``lftid demo --quick --workers 0 --json --progress`` (about 50 s), run once a session.

    Its folder and the command's result (exit code, stdout, stderr): the
    quick study's own tests (tests/studies/test_uav_study.py) and every test
    of the study's page read this one run. Its sweeps run in this process
    (``--workers 0``, the same estimations in the same order): ``make test``
    already keeps both cores busy. The demo's sweeps on Dask workers are run
    by the slow Ctrl-C test and ``make bench``, Dask sweeps themselves by
    tests/analysis/test_sweep.py.
    """
    out = tmp_path_factory.mktemp("uav-study-quick")
    result = CliRunner().invoke(cli, ["demo", "--quick", "--workers", "0", "--out", str(out),
                                      "--json", "--progress"], catch_exceptions=False)
    return out, result


@pytest.fixture(scope="session")
def quick_uav_study(quick_demo: tuple[Path, Result]) -> Path:
    """The folder of the quick UAV study (:func:`quick_demo`), which must have succeeded."""
    out, result = quick_demo
    assert result.exit_code == 0, result.stderr
    return out


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Keep the tests of the quick study on one xdist worker, so that it runs once.

    ``make test`` runs the tests on two processes (pytest-xdist, ``--dist
    loadgroup``); a session fixture runs once per process that asks for it.
    """
    for item in items:
        if {"quick_demo", "quick_uav_study"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("quick_demo"))
