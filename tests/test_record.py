"""Records: interpolation rules and clear errors for bad data."""

import numpy as np
import pytest

from lftid import Record, estimate
from lftid.cases.cubic_damper import CUBIC_DAMPER_GUESS, cubic_damper, cubic_damper_record


def test_linear_interpolation_between_samples():
    rec = Record([0.0, 1.0, 2.0], [[0.0], [2.0], [0.0]])
    assert rec.input_at([0.5, 1.5])[:, 0] == pytest.approx([1.0, 1.0])


def test_zero_order_hold_takes_the_value_after_a_step_at_the_sample():
    rec = Record([0.0, 1.0, 2.0], [[1.0], [5.0], [7.0]], interpolation="zoh")
    assert rec.input_at([0.0, 0.99, 1.0, 1.5])[:, 0].tolist() == [1.0, 1.0, 5.0, 5.0]
    assert rec.input_at([1.0, 2.0], side="left")[:, 0].tolist() == [1.0, 5.0]
    assert rec.has_discontinuous_input


def test_callable_input_is_evaluated_at_any_time():
    rec = Record(np.linspace(0, 1, 5), lambda t: np.column_stack([np.sin(t), t]))
    assert rec.n_inputs == 2
    assert rec.input_at([0.3])[0] == pytest.approx([np.sin(0.3), 0.3])


@pytest.mark.parametrize("t, word", [([0.0, 1.0, 1.0], "duplicated"),
                                     ([0.0, 2.0, 1.0], "decreasing")])
def test_non_increasing_time_is_an_error_naming_the_index(t, word):
    with pytest.raises(ValueError, match=f"{word} at index 2"):
        Record(t, [1.0, 2.0, 3.0])


def test_nan_input_is_an_error_naming_sample_and_time():
    with pytest.raises(ValueError, match=r"`u` has a non-finite sample at index 1 \(t = 0.5 s\)"):
        Record([0.0, 0.5, 1.0], [0.0, np.nan, 1.0])


def test_nan_output_is_an_error_by_default_and_dropped_on_request():
    y = [[1.0], [np.nan], [2.0]]
    with pytest.raises(ValueError, match="missing='drop'"):
        Record([0.0, 0.5, 1.0], None, y)
    rec = Record([0.0, 0.5, 1.0], None, y, missing="drop")
    assert rec.mask[:, 0].tolist() == [True, False, True]


def test_output_length_mismatch_names_the_shapes():
    with pytest.raises(ValueError, match=r"`y` must have shape \(3, channels\).*got \(2, 1\)"):
        Record([0.0, 0.5, 1.0], None, [[1.0], [2.0]])


def test_channel_names_must_match_the_channel_count():
    with pytest.raises(ValueError, match="`inputs` has 1 names"):
        Record([0.0, 1.0], [[1.0, 2.0], [3.0, 4.0]], inputs=["de"])


@pytest.mark.parametrize("value", [1e308, -1e308, 1e151])
def test_an_absurdly_large_output_is_refused_naming_the_output_sample_time_and_value(value):
    y = np.zeros((5, 2))
    y[3, 1] = value
    with pytest.raises(ValueError) as info:
        Record(np.arange(5) * 0.5, np.zeros(5), y, outputs=["pos", "vel"])
    msg = str(info.value)
    assert msg.startswith(f"`y` has an absurdly large sample {value!r} at index 3 (t = 1.5 s), "
                          "channel 1 (output 'vel'): beyond 1e+150 in magnitude")
    assert "diverged" not in msg


def test_an_absurdly_large_input_is_refused_naming_the_input():
    u = np.zeros((4, 2))
    u[2, 0] = 1e308
    with pytest.raises(ValueError, match=r"`u` has an absurdly large sample 1e\+308 at index 2 "
                                         r"\(t = 2 s\), channel 0 \(input 'F'\)"):
        Record(np.arange(4.0), u, inputs=["F", "G"])
    with pytest.raises(ValueError, match=r"input function `u` returned 1e\+300 at t = 1 s"):
        Record(np.arange(3.0), lambda t: np.where(t == 1.0, 1e300, 0.0)[:, None])


def test_infinite_samples_name_the_channel_and_the_value():
    with pytest.raises(ValueError, match=r"`y` has an infinite sample at index 1 "
                                         r"\(t = 1 s\), channel 0 \(output 'y1'\): -inf"):
        Record([0.0, 1.0], None, [[0.0], [-np.inf]])
    with pytest.raises(ValueError, match=r"channel 0 \(input 'u1'\): inf"):
        Record([0.0, 1.0], [0.0, np.inf])


def test_large_but_harmless_samples_and_dropped_nans_are_kept():
    rec = Record([0.0, 1.0, 2.0], [1e100, 0.0, 1.0], [[1e150], [np.nan], [-1e150]],
                 missing="drop")
    assert rec.u[0, 0] == 1e100 and rec.y[0, 0] == 1e150
    assert rec.mask[:, 0].tolist() == [True, False, True]


def test_a_record_with_a_huge_sample_never_reaches_the_estimator():
    rec = cubic_damper_record(n_samples=41)
    y = np.array(rec.y)
    y[20, 1] = 1e308
    with pytest.raises(ValueError, match=r"absurdly large sample 1e\+308 at index 20 "
                                         r"\(t = 5 s\), channel 1 \(output 'vel'\)"):
        estimate(cubic_damper(), rec.with_outputs(y), CUBIC_DAMPER_GUESS)
