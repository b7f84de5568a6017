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


# -- gaps between maneuvers ----------------------------------------------------------------

def _two_maneuvers(gap: float = 30.0):
    """Two 5 s maneuvers of the cubic damper (0.05 s samples) from different initial
    states, ``gap`` seconds apart in one time column, simulated each on its own."""
    from lftid import simulate
    from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE

    model = cubic_damper()
    parts = []
    for t0, x0 in ((0.0, {"pos": 0.5, "vel": 0.0}), (5.0 + gap, {"pos": -0.3, "vel": 0.4})):
        t = t0 + np.linspace(0.0, 5.0, 101)
        rec = Record(t, 2.0 * np.sin(1.3 * t), inputs=["F"])
        parts.append((t, rec.u, simulate(model, CUBIC_DAMPER_TRUE, x0, rec).y, x0))
    return model, parts


def test_a_gap_between_maneuvers_is_refused_naming_where_it_is():
    _, parts = _two_maneuvers()
    t = np.concatenate([p[0] for p in parts])
    with pytest.raises(ValueError, match=r"gap of 30 s between t\[100\] = 5 s and t\[101\] = "
                       r"35 s \(1 gap longer than 5 times the median sample interval of "
                       r"0\.05 s\).*never integrated across.*lftid\.maneuvers"):
        Record(t, np.zeros(t.size))
    Record(t, np.zeros(t.size), max_gap=None)  # asked for: accepted
    with pytest.raises(ValueError, match=r"max_gap = 10 s"):
        Record(t, np.zeros(t.size), max_gap=10.0)
    # irregular sampling within a maneuver is no gap
    Record(np.cumsum(np.r_[0.0, np.tile([0.01, 0.04], 50)]))


def test_maneuvers_splits_at_the_gaps_into_records_of_their_own_samples():
    from lftid import maneuvers

    _, parts = _two_maneuvers()
    t, u, y = (np.concatenate([p[k] for p in parts]) for k in range(3))
    recs = maneuvers(t, u, y, inputs=["F"], outputs=["pos", "vel"], name="flight 3")
    assert [r.name for r in recs] == ["flight 3 1", "flight 3 2"]
    for rec, (tp, up, yp, _) in zip(recs, parts, strict=True):
        np.testing.assert_array_equal(rec.t, tp)
        np.testing.assert_array_equal(rec.u, up)
        np.testing.assert_array_equal(rec.y, yp)
    assert len(maneuvers(parts[0][0], parts[0][1])) == 1
    lone = np.r_[parts[0][0], 40.0, 80.0 + parts[0][0]]
    with pytest.raises(ValueError, match=r"maneuver 2 of 3 holds one sample \(t = 40 s\)"):
        maneuvers(lone)


def test_the_maneuvers_of_a_gapped_record_are_estimated_each_from_its_own_state():
    from lftid import maneuvers
    from lftid.cases.cubic_damper import CUBIC_DAMPER_TRUE

    model, parts = _two_maneuvers()
    t, u, y = (np.concatenate([p[k] for p in parts]) for k in range(3))
    recs = maneuvers(t, u, y, inputs=["F"], outputs=["pos", "vel"])
    res = estimate(model, recs, CUBIC_DAMPER_GUESS, x0=[{"pos": 0.0}, {"pos": 0.0}],
                   estimate_x0="all", method="kogan")
    assert res.converged
    for k, v in CUBIC_DAMPER_TRUE.items():
        assert res.params[k] == pytest.approx(v, rel=1e-6), k
    for x0_fit, (*_, x0_true) in zip(res.x0, parts, strict=True):
        np.testing.assert_allclose(x0_fit, [x0_true["pos"], x0_true["vel"]], atol=1e-6)
