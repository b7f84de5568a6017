"""The study's modules after the split of study.py: the old names stay, matplotlib stays apart."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import lftid.studies.uav as package
from lftid.studies.uav import study

OLD_PRIVATE = ("_adaptive_check", "_build", "_data", "_slug", "_Study", "_Outcome", "_Protocol",
               "_sweeps", "_table2", "_table3", "_table4", "_verdict", "_write")


def test_the_old_module_gives_the_packages_names_and_its_stages():
    # the same objects, not copies: the module is a facade over the new ones
    for name in package.__all__:
        assert getattr(study, name) is getattr(package, name), name
    assert set(study.__all__) <= set(package.__all__) | {"LCO_INTEGRATOR"}
    for name in OLD_PRIVATE:
        obj = getattr(study, name)
        home = importlib.import_module(obj.__module__)
        assert getattr(home, name) is obj and home is not study, name


def test_only_the_figures_module_draws():
    # matplotlib at run time only in figures.py (state.py names Figure for type checkers)
    folder = Path(package.__file__).parent
    for path in sorted(folder.glob("*.py")):
        tree = ast.parse(path.read_text())
        top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
        names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in top if isinstance(n, ast.ImportFrom)]
        drawing = [n for n in names if n.split(".")[0] == "matplotlib"]
        assert not drawing or path.name == "figures.py", (path.name, drawing)
