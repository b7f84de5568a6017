"""The example notebooks run, and print what they show.

``examples/notebooks/*.ipynb`` are stored with their outputs (written by
``examples/notebooks/make_notebooks.py``). Each is executed here again with
nbclient on an ipykernel, in a temporary folder; any error fails. What each
code cell prints (its stdout and the text of its results) is compared with
the stored output by the rule of the documentation's blocks
(:func:`docblocks.output_mismatch`: floats within 1e-6 relative); figures
are not compared. The HFB-320 notebook needs the shared flight data and is
skipped where the folder is absent (a fresh clone without ``../shared``).
"""

from __future__ import annotations

import copy
import importlib.util

import pytest

from tests.docblocks import ROOT, output_mismatch

nbformat = pytest.importorskip("nbformat")
pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

FOLDER = ROOT / "examples" / "notebooks"
NOTEBOOKS = sorted(p.name for p in FOLDER.glob("*.ipynb"))


def _builder():
    spec = importlib.util.spec_from_file_location("make_notebooks", FOLDER / "make_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _printed(cell) -> str:
    """What a code cell printed: stdout, then the text of each result or display."""
    parts = []
    for out in cell.get("outputs", []):
        if out["output_type"] == "stream" and out["name"] == "stdout":
            parts.append(out["text"])
        elif out["output_type"] in ("execute_result", "display_data"):
            parts.append(out["data"].get("text/plain", "") + "\n")
    return "".join(parts)


def test_there_are_notebooks_and_the_builder_makes_them():
    builder = _builder()
    assert len(NOTEBOOKS) >= 3 and set(NOTEBOOKS) == set(builder.NOTEBOOKS)
    for name in NOTEBOOKS:
        stored = nbformat.read(FOLDER / name, as_version=4)
        made = builder.notebook(builder.NOTEBOOKS[name])
        assert [(c.cell_type, c.source) for c in stored.cells] == \
               [(c.cell_type, c.source) for c in made.cells], \
               f"{name} is not what make_notebooks.py writes: run it"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_prints_what_it_shows(name, tmp_path):
    if name.startswith("hfb320"):
        from lftid.cases.hfb320 import hfb320_data_path

        try:
            hfb320_data_path()
        except FileNotFoundError as exc:
            pytest.skip(f"HFB-320 data folder absent: {exc}")
    stored = nbformat.read(FOLDER / name, as_version=4)
    nb = copy.deepcopy(stored)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
    _builder().execute(nb, tmp_path)
    for i, (old, new) in enumerate(zip(stored.cells, nb.cells, strict=True)):
        if new.cell_type != "code":
            continue
        errors = [o for o in new.outputs if o["output_type"] == "error"]
        assert not errors, f"{name}, cell {i}: {errors[0]['ename']}: {errors[0]['evalue']}"
        problem = output_mismatch(_printed(old), _printed(new))
        assert problem is None, f"{name}, cell {i}: {problem}"
