"""Names and values in messages: numbers are shown as plain numbers, never numpy reprs."""

from __future__ import annotations

import numpy as np
import pytest

from lftid import Record, estimate
from lftid.cases.cubic_damper import CUBIC_DAMPER_GUESS, cubic_damper, cubic_damper_record
from lftid.io.data import DataError, load_record
from lftid.models.checks import check_bounds


def _record_with_decreasing_time():
    Record(np.array([0.0, 1.5, 1.2]), np.zeros((3, 1)))


def _file_with_nonfinite_time(tmp_path):
    np.savez(tmp_path / "d.npz", t=np.array([0.0, np.nan, 2.0]), u=np.zeros(3),
             y=np.zeros(3))
    load_record(tmp_path / "d.npz", inputs=["u"], outputs=["y"])


def _file_with_decreasing_time(tmp_path):
    np.savez(tmp_path / "d.npz", t=np.array([0.0, 1.5, 1.2]), u=np.zeros(3), y=np.zeros(3))
    load_record(tmp_path / "d.npz", inputs=["u"], outputs=["y"])


def _estimate_with_a_nan_tolerance():
    estimate(cubic_damper(), cubic_damper_record(n_samples=21), CUBIC_DAMPER_GUESS,
             tol=np.float64(np.nan))


def _bounds_with_numpy_numbers():
    check_bounds({"be": (np.float64(4.9), np.float64(1.0))}, ["be"])


@pytest.mark.parametrize("provoke", [
    lambda tmp_path: _record_with_decreasing_time(),
    _file_with_nonfinite_time,
    _file_with_decreasing_time,
    lambda tmp_path: _estimate_with_a_nan_tolerance(),
    lambda tmp_path: _bounds_with_numpy_numbers(),
], ids=["record time", "file nan time", "file decreasing time", "estimate tol",
        "bounds"])
def test_error_messages_show_plain_numbers_not_numpy_reprs(tmp_path, provoke):
    with pytest.raises((ValueError, DataError)) as info:
        provoke(tmp_path)
    text = str(info.value)
    assert "np.float64" not in text and "np.int64" not in text and "array(" not in text


def test_shown_writes_numpy_numbers_as_python_ones():
    from lftid.names import shown

    assert shown(np.float64(4.9)) == "4.9"
    assert shown(np.float64(np.nan)) == "nan"
    assert shown(np.int64(3)) == "3"
    assert shown((np.float64(1.0), np.float64(2.5))) == "(1.0, 2.5)"
    assert shown(np.array([1.0, 2.0])) == "[1.0, 2.0]"
    assert shown("ql2") == "'ql2'"
