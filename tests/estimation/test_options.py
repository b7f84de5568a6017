"""EstimateOptions: the one home of the defaults of lftid.estimate, frozen and checked."""

import dataclasses
import inspect

import pytest

from lftid import estimate
from lftid.estimation.globalization import Backtracking, LevenbergMarquardt, Segments
from lftid.estimation.options import DEFAULTS, EstimateOptions


def test_the_keywords_of_estimate_are_the_fields_of_the_options_with_the_same_defaults():
    params = inspect.signature(estimate).parameters
    keywords = {k: p.default for k, p in params.items() if p.kind is p.KEYWORD_ONLY}
    fields = {f.name: f.default for f in dataclasses.fields(EstimateOptions)}
    assert keywords == fields
    for f in dataclasses.fields(DEFAULTS):
        assert fields[f.name] == getattr(DEFAULTS, f.name), f.name


def test_options_are_frozen_and_aids_given_as_true_or_a_count_become_their_objects():
    o = EstimateOptions(damping=True, levenberg_marquardt=False, segments=3)
    assert o.damping == Backtracking() and o.levenberg_marquardt is None
    assert o.segments == Segments(count=3) and o.globalized
    assert EstimateOptions(levenberg_marquardt=True).levenberg_marquardt == LevenbergMarquardt()
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.tol = 1.0


@pytest.mark.parametrize("bad, error", [({"max_steps": 0}, ValueError),
                                        ({"max_steps": 2.5}, ValueError),
                                        ({"damping": "yes"}, TypeError),
                                        ({"continuation": (0.5, 1.0)}, TypeError)])
def test_options_out_of_range_are_refused_when_built(bad, error):
    with pytest.raises(error):
        EstimateOptions(**bad)


@pytest.mark.parametrize("bad", [{"tol": 0.0}, {"stop": "cost-ish"}, {"weights": "mll"},
                                 {"rcond_warning": 1.5}, {"blowup": float("nan")}])
def test_numbers_out_of_range_are_refused_by_check(bad):
    with pytest.raises(ValueError):
        EstimateOptions(**bad).check()
