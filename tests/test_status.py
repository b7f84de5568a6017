"""One status enum: its values are the strings results always had, each with its own letter."""

import json

import numpy as np
import pytest

from lftid.analysis.sweep import ConvergenceMap
from lftid.status import Status


def test_status_values_are_the_strings_results_always_had():
    assert Status.CONVERGED == "converged" and Status("max_steps") is Status.MAX_STEPS
    assert json.dumps({"status": Status.STALLED}) == '{"status": "stalled"}'


def test_every_status_but_converged_has_its_own_letter():
    letters = [s.letter for s in Status if s is not Status.CONVERGED]
    assert len(set(letters)) == len(letters) and all(len(c) == 1 for c in letters)
    assert Status.letter_of("no such status") == "?"


@pytest.mark.parametrize("status", [s for s in Status if s is not Status.CONVERGED])
def test_a_sweep_map_prints_the_letter_of_each_status(status):
    cmap = ConvergenceMap("a", "b", ["x"], [1.0], np.array([[np.nan]]),
                          np.array([[str(status)]], dtype=object), np.zeros((1, 1), bool))
    assert cmap.cell_text(0, 0) == status.letter  # "stalled" printed "?" before
