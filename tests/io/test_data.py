"""Data files: CSV, MATLAB, NumPy, HDF5 and whitespace tables, and their checks."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lftid import Record
from lftid.io.data import DataError, format_of, load_record, read_channels, save_csv

# Few examples and a 5 s deadline per example: the suite stays fast, and a loader
# that is slow on some input fails the test instead of passing unnoticed.
FUZZ = settings(max_examples=40, deadline=5000,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def csv_file(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    rows = "\n".join(f"{float(a)!r},{np.sin(a).item()!r},{np.cos(a).item()!r}" for a in t)
    return write(tmp_path / "run.csv", "# a comment line\ntime [s],force [N],x [m]\n" + rows)


# -- CSV -----------------------------------------------------------------------------------


def test_csv_with_header_units_and_mapping(csv_file):
    rec = load_record(csv_file, time="time", inputs={"F": "force"}, outputs={"pos": "x"})
    assert isinstance(rec, Record)
    assert rec.input_names == ("F",) and rec.output_names == ("pos",)
    assert rec.units == {"t": "s", "F": "N", "pos": "m"}
    np.testing.assert_allclose(rec.u[:, 0], np.sin(rec.t))
    np.testing.assert_allclose(rec.y[:, 0], np.cos(rec.t))
    assert rec.name == "run.csv"


def test_csv_time_found_by_name_and_columns_by_number(tmp_path):
    f = write(tmp_path / "a.csv", "t;u;y\n0;1;2\n0.5;1;3\n1;2;4\n")  # delimiter guessed
    rec = load_record(f, inputs={"u": 1}, outputs={"y": 2})
    np.testing.assert_array_equal(rec.t, [0, 0.5, 1])
    np.testing.assert_array_equal(rec.y[:, 0], [2, 3, 4])


def test_units_option_overrides_file(csv_file):
    rec = load_record(csv_file, time="time", inputs={"F": "force"}, units={"F": "kN"})
    assert rec.units["F"] == "kN"


def test_empty_field_is_missing_error_by_default_drop_on_request(tmp_path):
    f = write(tmp_path / "m.csv", "t,u,y\n0,1,2\n1,1,\n2,1,4\n")
    with pytest.raises(DataError, match=r"missing \(NaN\) sample at row 1 \(line 3\).*'drop'"):
        load_record(f, inputs=["u"], outputs=["y"])
    rec = load_record(f, inputs=["u"], outputs=["y"], missing="drop")
    np.testing.assert_array_equal(rec.mask[:, 0], [True, False, True])


@pytest.mark.parametrize("times, word", [("0,1,1,2", "duplicated"), ("0,1,0.5,2", "decreasing")])
def test_time_not_increasing(tmp_path, times, word):
    body = "\n".join(f"{t},1,1" for t in times.split(","))
    f = write(tmp_path / "t.csv", "t,u,y\n" + body + "\n")
    with pytest.raises(DataError, match=rf"{word} at row 2 \(line 4\)"):
        load_record(f, inputs=["u"], outputs=["y"])


def test_decreasing_time_names_the_time_column_and_the_file(tmp_path):
    f = write(tmp_path / "run1.csv", "time,u,y\n0,1,1\n0.5,1,1\n1.5,1,1\n1.2,1,1\n2,1,1\n")
    with pytest.raises(DataError) as info:
        load_record(f, time="time", inputs=["u"], outputs=["y"])
    assert str(info.value) == (f"time column 'time' of {f} must be strictly increasing: "
                               "t[3] = 1.2 follows t[2] = 1.5 (decreasing at row 3 (line 5)).")


def test_nonfinite_time_input_and_infinite_output(tmp_path):
    f = write(tmp_path / "a.csv", "t,u,y\n0,1,1\nnan,1,1\n2,1,1\n")
    with pytest.raises(DataError, match="time channel 't' has a non-finite"):
        load_record(f, inputs=["u"], outputs=["y"])
    f = write(tmp_path / "b.csv", "t,u,y\n0,1,1\n1,,1\n2,1,1\n")
    with pytest.raises(DataError, match="inputs cannot be missing"):
        load_record(f, inputs=["u"], outputs=["y"], missing="drop")
    f = write(tmp_path / "c.csv", "t,u,y\n0,1,1\n1,1,inf\n2,1,1\n")
    with pytest.raises(DataError, match="infinite sample"):
        load_record(f, inputs=["u"], outputs=["y"], missing="drop")


def test_missing_channel_suggests_a_name(csv_file):
    with pytest.raises(DataError, match=r"no channel 'forse'.*did you mean 'force'"):
        load_record(csv_file, time="time", inputs={"F": "forse"})


def test_malformed_csv(tmp_path):
    with pytest.raises(DataError, match="line 3 has 2 fields"):
        load_record(write(tmp_path / "a.csv", "t,u,y\n0,1,1\n1,1\n"), inputs=["u"])
    with pytest.raises(DataError, match="is not a number"):
        load_record(write(tmp_path / "b.csv", "t,u\n0,1\n1,abc\n"), inputs=["u"])
    with pytest.raises(DataError, match="repeats the channel name 'u'"):
        read_channels(write(tmp_path / "c.csv", "t,u,u\n0,1,1\n"))
    with pytest.raises(DataError, match="must name the channels"):
        read_channels(write(tmp_path / "d.csv", "0,1\n1,2\n"))
    with pytest.raises(DataError, match="empty"):
        read_channels(write(tmp_path / "e.csv", "# only a comment\n"))
    with pytest.raises(DataError, match="no such data file"):
        read_channels(tmp_path / "absent.csv")
    with pytest.raises(DataError, match="not a UTF-8"):
        (tmp_path / "f.csv").write_bytes(b"t,u\n\xff\xfe\n")
        read_channels(tmp_path / "f.csv")


def test_too_few_samples_and_window(tmp_path):
    f = write(tmp_path / "a.csv", "t,u\n0,1\n")
    with pytest.raises(DataError, match="at least 2"):
        load_record(f, inputs=["u"])
    t = np.arange(10.0)
    f = write(tmp_path / "b.csv", "t,u\n" + "\n".join(f"{v},{v}" for v in t))
    rec = load_record(f, inputs=["u"], window=(2.0, 5.0))
    np.testing.assert_array_equal(rec.t, [2, 3, 4, 5])
    with pytest.raises(DataError, match="keeps 1 samples"):
        load_record(f, inputs=["u"], window=(2.5, 3.5))


def test_save_csv_reads_back_exactly(tmp_path):
    t = np.linspace(0, 1, 7) ** 2
    y = np.column_stack([np.exp(t), np.pi * t])
    y[3, 1] = np.nan
    rec = Record(t, np.sin(t), y, inputs=["F"], outputs=["a", "b"], missing="drop",
                 units={"F": "N", "a": "m"})
    path = save_csv(tmp_path / "r.csv", rec)
    back = load_record(path, inputs=["F"], outputs=["a", "b"], missing="drop")
    np.testing.assert_array_equal(back.t, rec.t)
    np.testing.assert_array_equal(back.u, rec.u)
    np.testing.assert_array_equal(back.mask, rec.mask)
    np.testing.assert_array_equal(back.y[back.mask], rec.y[rec.mask])
    assert back.units == {"t": "s", "F": "N", "a": "m"}
    assert not list(tmp_path.glob(".*.tmp"))


# -- binary formats -------------------------------------------------------------------------


def test_npz_with_two_dimensional_array(tmp_path):
    t = np.linspace(0, 1, 5)
    Y = np.column_stack([t, 2 * t, 3 * t])
    np.savez(tmp_path / "d.npz", t=t, u=np.ones(5), Y=Y)
    rec = load_record(tmp_path / "d.npz", inputs=["u"], outputs={"a": "Y[0]", "c": "Y[2]"})
    np.testing.assert_array_equal(rec.y, Y[:, [0, 2]])
    with pytest.raises(DataError, match=r"shape \(5, 3\); name one column"):
        load_record(tmp_path / "d.npz", inputs=["u"], outputs={"a": "Y"})
    with pytest.raises(DataError, match="column 3 of 'Y' is out of range"):
        load_record(tmp_path / "d.npz", inputs=["u"], outputs={"a": "Y[3]"})


def test_unequal_lengths(tmp_path):
    np.savez(tmp_path / "d.npz", t=np.arange(5.0), u=np.ones(4))
    with pytest.raises(DataError, match="has 4 samples; the time channel 't' has 5"):
        load_record(tmp_path / "d.npz", inputs=["u"])


def test_mat_file_with_struct_and_row_vectors(tmp_path):
    t = np.linspace(0, 2, 9)
    scipy.io.savemat(tmp_path / "d.mat", {"time": t[None, :], "flight": {"de": np.sin(t),
                                                                          "q": np.cos(t)}})
    rec = load_record(tmp_path / "d.mat", time="time", inputs={"de": "flight.de"},
                      outputs={"q": "flight.q"})
    np.testing.assert_allclose(rec.y[:, 0], np.cos(t))


def test_hdf5_paths_and_units(tmp_path):
    t = np.linspace(0, 1, 6)
    with h5py.File(tmp_path / "d.h5", "w") as f:
        f["t"] = t
        g = f.create_group("flight")
        g["alpha"] = 0.1 * t
        g["alpha"].attrs["units"] = "rad"
        g["de"] = -t
    rec = load_record(tmp_path / "d.h5", inputs={"de": "flight/de"},
                      outputs={"alpha": "flight/alpha"})
    assert rec.units == {"alpha": "rad"}
    np.testing.assert_allclose(rec.y[:, 0], 0.1 * t)


def test_table_by_column_number_and_by_name(tmp_path):
    data = np.column_stack([np.arange(4.0), np.ones(4), 2 * np.ones(4)])
    f = tmp_path / "d.asc"
    np.savetxt(f, data)
    rec = load_record(f, inputs={"u": 1}, outputs={"y": 2})
    np.testing.assert_array_equal(rec.t, data[:, 0])
    rec = load_record(f, columns=["T", "U", "Y"], time="T", inputs={"u": "U"})
    np.testing.assert_array_equal(rec.u[:, 0], 1.0)
    with pytest.raises(DataError, match="column 7 is out of range; the file has 3 columns"):
        load_record(f, inputs={"u": 7})
    f2 = write(tmp_path / "r.asc", "0 1 2\n1 2\n")
    with pytest.raises(DataError, match="line 2 has 2 columns"):
        read_channels(f2)


def test_format_from_extension():
    assert format_of("a.CSV") == "csv" and format_of("x.hdf5") == "hdf5"
    with pytest.raises(DataError, match="cannot tell the format"):
        format_of("a.xlsx")
    with pytest.raises(DataError, match="unknown data format"):
        format_of("a.csv", "excel")


def test_hfb320_asc_file_through_the_table_reader():
    from lftid.cases.hfb320 import load_hfb320

    try:
        ref = load_hfb320()
    except FileNotFoundError as exc:
        pytest.skip(f"HFB-320 data folder absent: {exc}")
    rec = load_record(ref["path"], format="table", time=0, inputs={"de": 1, "Fe": 3},
                      outputs={n: c for n, c in zip(ref["output_names"], range(4, 11),
                                                    strict=True)})
    np.testing.assert_array_equal(rec.u, ref["u"])
    np.testing.assert_array_equal(rec.y, ref["y"])


# -- property-based: malformed files end in DataError, never anything else -------------------

_cell = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.sampled_from(["", "nan", "inf", "-inf", "x", "1e999", " 3 ", "1,2",
                                   '"q"', "0x10"]),
                  st.text(alphabet="0123456789.-+eE ,;\t\"#", max_size=6))


@FUZZ
@given(header=st.lists(st.sampled_from(["t", "u", "y", "t [s]", "y (m)", "", "1", "u"]),
                       min_size=1, max_size=4),
       rows=st.lists(st.lists(_cell, min_size=0, max_size=5), max_size=6),
       missing=st.sampled_from(["error", "drop"]))
def test_fuzz_csv(tmp_path, header, rows, missing):
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows)
    f = write(tmp_path / "fuzz.csv", text)
    try:
        rec = load_record(f, inputs=["u"], outputs=["y"], missing=missing)
    except DataError:
        return
    assert np.all(np.diff(rec.t) > 0) and np.all(np.isfinite(rec.u))


@FUZZ
@given(text=st.text(max_size=200))
def test_fuzz_text_formats(tmp_path, text):
    for name in ("fuzz.csv", "fuzz.asc"):
        f = write(tmp_path / name, text)
        try:
            load_record(f, inputs={"u": 1}, outputs={"y": 2})
        except DataError:
            pass


@FUZZ
@given(data=st.binary(max_size=400), ext=st.sampled_from([".npz", ".mat", ".h5", ".csv"]))
def test_fuzz_binary_garbage(tmp_path, data, ext):
    f = tmp_path / f"garbage{ext}"
    f.write_bytes(data)
    with pytest.raises(DataError):
        load_record(f, inputs=["u"], outputs=["y"])


_arr = st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0,
                max_size=6).map(np.array)


@FUZZ
@given(t=_arr, u=_arr, y=_arr, shape=st.sampled_from(["1d", "2d", "col"]))
def test_fuzz_npz_arrays(tmp_path, t, u, y, shape):
    if shape == "2d":
        y = np.column_stack([y, y]) if y.size else y
    elif shape == "col":
        y = y[:, None]
    np.savez(tmp_path / "f.npz", t=t, u=u, y=y)
    try:
        rec = load_record(tmp_path / "f.npz", inputs=["u"], outputs=["y"], missing="drop")
    except DataError:
        return
    assert rec.n_samples >= 2 and np.all(np.diff(rec.t) > 0)


@pytest.mark.parametrize("column, text, what", [
    ("u", "1e308", "input 'u' (channel 'u') has an absurdly large sample (1e+308)"),
    ("y", "-1e300", "output 'y' (channel 'y') has an absurdly large sample (-1e+300)")])
def test_an_absurdly_large_sample_names_file_channel_row_line_time_and_value(tmp_path, column,
                                                                             text, what):
    rows = {"u": f"1,{text},1", "y": f"1,1,{text}"}[column]
    f = write(tmp_path / "big.csv", f"t,u,y\n0,1,1\n{rows}\n2,1,1\n")
    with pytest.raises(DataError) as info:
        load_record(f, inputs=["u"], outputs=["y"])
    msg = str(info.value)
    assert msg.startswith(f"{f}: {what} at row 1 (line 3), t = 1 s (1 in all): beyond 1e+150")
    assert "check the file there (a fill value, a unit)" in msg


def test_a_file_with_a_gap_is_refused_naming_its_lines_or_split_on_request(tmp_path):
    from lftid import maneuvers

    t = np.r_[np.arange(0.0, 1.0, 0.1), 31.0 + np.arange(0.0, 1.0, 0.1)]
    u, y = np.sin(t), np.cos(t)
    path = tmp_path / "two.csv"
    rows = zip(t.tolist(), u.tolist(), y.tolist(), strict=True)
    path.write_text("t,u,y\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in rows))
    with pytest.raises(DataError, match=r"two\.csv: the time channel 't' jumps by 30\.1 s from "
                       r"t = 0\.9 s at row 9 \(line 11\) to t = 31 s at row 10 \(line 12\) "
                       r"\(1 such gap\).*"
                       r"never integrated across; pass gaps='split'"):
        load_record(path, inputs=["u"], outputs=["y"])
    recs = load_record(path, inputs=["u"], outputs=["y"], gaps="split")
    ref = maneuvers(t, u[:, None], y[:, None], inputs=["u"], outputs=["y"], name="two.csv")
    assert [r.name for r in recs] == ["two.csv 1", "two.csv 2"]
    for got, want in zip(recs, ref, strict=True):
        np.testing.assert_array_equal(got.t, want.t)
        np.testing.assert_array_equal(got.y, want.y)
    # a larger max_gap keeps it one record; a bad gaps word is named
    assert isinstance(load_record(path, inputs=["u"], outputs=["y"], max_gap=60.0), Record)
    with pytest.raises(DataError, match=r"`gaps` must be 'error' or 'split', got 'join'"):
        load_record(path, inputs=["u"], outputs=["y"], gaps="join")
    for bad in (-1.0, "wide"):  # never taken for "every interval is a gap"
        with pytest.raises(DataError, match=r"`max_gap` must be a positive number of seconds"):
            load_record(path, inputs=["u"], outputs=["y"], max_gap=bad)
