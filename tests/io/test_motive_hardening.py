"""read_motive on files cut short, non-finite numbers, metadata that disagrees
with the data, and the fast exact float path."""

import importlib.util
import io
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

import sksew.io._common as common
from sksew.io import FormatError, read_motive, write_motive

_spec = importlib.util.spec_from_file_location(
    "_motive_text", Path(__file__).with_name("_motive_text.py")
)
_mt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mt)
MARKER, motive_text = _mt.MARKER, _mt.motive_text


def _rows(n):
    return [[str(i), f"{i / 120:.6f}", "1.5", "2.5", "3.5"] for i in range(n)]


def _text(rows, **meta):
    meta = {"Total Exported Frames": str(len(rows)), **meta}
    return motive_text(MARKER, rows, meta=meta)


def _read(text, **kwargs):
    return read_motive(io.StringIO(text), **kwargs)


# --- files cut short -----------------------------------------------------------


@pytest.mark.parametrize("keep", [3, 10, 19])
def test_cut_inside_a_row_reads_the_complete_rows_with_a_warning(keep):
    text = _text(_rows(5))
    cut = text[: text.index("4,0.033333") + keep]
    with pytest.warns(UserWarning, match=r"line 12: the file ends inside this data"):
        df = _read(cut)
    assert df["frame"].tolist() == [0, 1, 2, 3]
    assert df["x"].tolist() == [0.0015] * 4


def test_cut_inside_a_row_warns_frames_missing_against_metadata():
    text = _text(_rows(5))
    cut = text[: text.index("4,0.033333") + 12]
    with pytest.warns(UserWarning, match=r"expected 5 data rows.*got 4 and a cut row"):
        _read(cut)


def test_cut_inside_the_last_cell_is_not_read_as_a_shorter_number():
    text = _text(_rows(5))
    cut = text[: text.index("4,0.033333") + len("4,0.033333,1.5,2.5,3")]
    with pytest.warns(UserWarning, match="ends inside this data row"):
        df = _read(cut)
    assert len(df) == 4 and df["z"].tolist() == [0.0035] * 4


def test_cut_inside_the_last_cell_raises_when_asked():
    text = _text(_rows(5))
    cut = text[: text.index("4,0.033333") + len("4,0.033333,1.5,2.5,3")]
    with pytest.raises(FormatError, match=r"line 12: expected the data row to end"):
        _read(cut, on_truncated="raise")


def test_cut_at_a_line_boundary_warns_how_many_frames_are_missing():
    text = _text(_rows(5))
    cut = text[: text.index("3,0.025000")]
    with pytest.warns(UserWarning, match=r"expected 5 data rows.*got 3, so 2 frame"):
        df = _read(cut)
    assert len(df) == 3


def test_cut_at_a_line_boundary_raises_when_asked():
    text = _text(_rows(5))
    cut = text[: text.index("3,0.025000")]
    with pytest.raises(FormatError, match=r"line 11: expected 5 data rows.*got 3"):
        _read(cut, on_truncated="raise")


def test_last_row_without_line_end_is_a_cut_row():
    text = _text(_rows(4)).rstrip("\r\n")
    with pytest.warns(UserWarning, match="line 11: the file ends inside this data"):
        assert len(_read(text)) == 3


def test_more_rows_than_the_metadata_says_warns():
    text = motive_text(MARKER, _rows(4), meta={"Total Exported Frames": "3"})
    with pytest.warns(UserWarning, match="says 3; the file holds 4 data rows"):
        assert len(_read(text)) == 4


def test_on_truncated_must_be_warn_or_raise():
    with pytest.raises(ValueError, match=r"on_truncated must be one of \['warn'"):
        _read(_text(_rows(2)), on_truncated="ignore")


def test_a_list_of_files_passes_on_truncated(tmp_path):
    text = _text(_rows(5))
    (tmp_path / "a.csv").write_text(text[: text.index("3,0.025000")], newline="")
    with pytest.raises(FormatError, match="a.csv, line 11: expected 5 data rows"):
        read_motive([tmp_path / "a.csv"], on_truncated="raise")


# --- numbers that are not finite, and other wrong cells -----------------------


@pytest.mark.parametrize(
    "cell", ["inf", "-Infinity", "+inf", "1e400", "-1e999", "9" * 400, "-nan", "NAN"]
)
def test_non_finite_number_raises_naming_line_and_column(cell):
    rows = _rows(4)
    rows[2][3] = cell
    with pytest.raises(
        FormatError,
        match=r"line 10: expected a finite number or an empty cell in "
        r"column 4; got '",
    ):
        _read(_text(rows))


def test_non_finite_number_message_is_short():
    rows = _rows(3)
    rows[1][2] = "9" * 400
    with pytest.raises(FormatError) as info:
        _read(_text(rows))
    assert len(str(info.value)) < 250 and "...'" in str(info.value)


def test_huge_integer_in_an_empty_column_is_a_number_not_an_overflow():
    rows = [[str(i), f"{i / 120:.6f}", "", "", ""] for i in range(3)]
    rows[2][2] = "9" * 25
    df = _read(_text(rows))
    assert df["x"].iloc[2] == 1e25 / 1000


def test_twenty_digit_frame_number_names_its_line():
    rows = _rows(4)
    rows[2][0] = "1" * 20
    with pytest.raises(FormatError, match=r"line 10: expected a whole frame number"):
        _read(_text(rows))


def test_time_running_backwards_raises():
    rows = _rows(4)
    rows[2][1] = "0.001000"
    with pytest.raises(
        FormatError, match=r"line 10: expected times that do not decrease; got 0.001 "
    ):
        _read(_text(rows))


def test_times_that_disagree_with_the_frame_rate_warn():
    rows = [[str(i), f"{i / 60:.6f}", "1", "2", "3"] for i in range(5)]
    with pytest.warns(UserWarning, match="gives is 120 Hz; the times advance at 59.99"):
        _read(_text(rows))


@pytest.mark.parametrize("fs", [120, 240, 360])
def test_times_rounded_to_1_ms_as_motive_3_writes_them_do_not_warn(fs, recwarn):
    # Motive 3 rounds times to 1 ms: at 360 Hz the steps read 0.002 or 0.003 s,
    # whose median is 333 Hz, yet the times keep to 360 Hz over the take.
    rows = [[str(i), f"{round(i / fs, 3):.6f}", "1", "2", "3"] for i in range(400)]
    _read(_text(rows, **{"Export Frame Rate": f"{fs:.6f}"}))
    assert not [w for w in recwarn if "frame rate" in str(w.message)]


def test_times_at_another_rate_warn_even_when_rounded_to_1_ms():
    rows = [[str(i), f"{round(i / 100, 3):.6f}", "1", "2", "3"] for i in range(400)]
    with pytest.warns(UserWarning, match="gives is 120 Hz; the times advance at 100 "):
        _read(_text(rows))


def test_nan_spellings_of_r_and_motive_are_empty_cells():
    rows = _rows(4)
    rows[1][2:] = ["NA", "NaN", "nan"]
    df = _read(_text(rows))
    assert df.iloc[1][["x", "y", "z"]].isna().all()


# --- exact floats, fast or not --------------------------------------------------


def _value_rows(values):
    return [[str(i), f"{i / 120:.6f}", v, v, v] for i, v in enumerate(values)]


@pytest.fixture(params=["pandas default", "as on pandas < 3.1"])
def float_options(request, monkeypatch):
    """The float options of this pandas, or those of pandas < 3.1."""
    if request.param != "pandas default":
        monkeypatch.setattr(common, "EXACT_FLOATS", {"float_precision": "round_trip"})
    return request.param


@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e6, 1e6, allow_nan=False), st.integers(0, 17), st.booleans()
        ),
        min_size=1,
        max_size=40,
    ),
    st.booleans(),
)
def test_values_are_the_nearest_double_to_the_text(float_options, cells, short):
    # short: only texts the fast path takes (at most 15 digits); else mixed.
    texts = [
        f"{v:.{min(d, 6)}f}" if short else repr(v) if full else f"{v:.{d}f}"
        for v, d, full in cells
    ]
    df = _read(_text(_value_rows(texts), **{"Length Units": "Meters"}))
    assert_array_equal(df["x"].to_numpy(), [float(t) for t in texts])


def test_fast_path_is_taken_only_without_long_numbers(monkeypatch):
    monkeypatch.setattr(common, "EXACT_FLOATS", {"float_precision": "round_trip"})
    data = b"0,0.000000,1.5\n1,0.008333,1234567890123.5,NaN,index\n"
    assert common.scan_floats(data, 0, len(data))[1] == {}
    for extra in (b"0.1234567890123456", b"1e-5", b"2.E+3"):
        longer = data + b"2,0.016667," + extra + b"\n"
        assert common.scan_floats(longer, 0, len(longer))[1] == common.EXACT_FLOATS


def test_scan_finds_a_long_number_across_chunk_borders(monkeypatch):
    monkeypatch.setattr(common, "EXACT_FLOATS", {"float_precision": "round_trip"})
    data = b"1,2," + b"1234567890.123456" + b",3\n"
    for chunk in (3, 5, 8, 13, 64):
        counts, options = common.scan_floats(data, 0, len(data), chunk=chunk)
        assert options == common.EXACT_FLOATS and counts == (1, 3, 0)


def test_scan_counts_line_ends_commas_and_carriage_returns():
    data = b"xx0,1,2\r\n3,4,5\r\n6"
    assert common.scan_floats(data, 2, len(data))[0] == (2, 4, 2)


def test_pandas_default_parser_exact_on_short_cells():
    # The claim the fast path rests on, checked on this pandas.
    import pandas as pd

    rng = np.random.default_rng(0)
    texts = []
    for digits in range(1, common.FAST_DIGITS + 1):
        for decimals in range(digits + 1):
            for m in rng.integers(0, 10**digits, size=40):
                s = str(m).rjust(digits, "0")
                s = (
                    s[: digits - decimals] + "." + s[digits - decimals :]
                    if decimals
                    else s
                )
                texts.append(("-" if m % 2 else "") + s)
    parsed = pd.read_csv(io.StringIO("\n".join(texts)), header=None, dtype=float)
    assert_array_equal(parsed[0].to_numpy(), [float(t) for t in texts])


def test_error_messages_keep_the_one_prefix():
    rows = _rows(3)
    rows[1][2] = "x"
    with pytest.raises(FormatError) as info:
        _read(_text(rows))
    assert re.match(r"<buffer>, line 9: expected a number", str(info.value))


# --- write_motive refuses what read_motive would reject --------------------------


def _frame(name):
    import pandas as pd

    return pd.DataFrame(
        {"frame": [0, 1], "time": [0.0, 1 / 120], "marker": name, "x": 0.1, "y": 0.2,
         "z": 0.3}
    )  # fmt: skip


@pytest.mark.parametrize("name", ["", "  ", "a\nb", "a\r", " a", "a "])
def test_write_motive_refuses_names_that_do_not_read_back(name):
    with pytest.raises(ValueError, match="Each marker name must be"):
        write_motive(_frame(name), io.StringIO(), fs=120.0)


def test_write_motive_refuses_a_take_name_on_two_lines():
    with pytest.raises(ValueError, match="take_name must be one line"):
        write_motive(_frame("a"), io.StringIO(), fs=120.0, take_name="x\ny")


@pytest.mark.parametrize("name", ["a,b", 'say "hi"', "日本", "a:b c"])
def test_write_motive_names_that_need_quoting_read_back(name):
    buf = io.StringIO()
    write_motive(_frame(name), buf, fs=120.0)
    assert read_motive(io.StringIO(buf.getvalue()))["marker"].iloc[0] == name


# --- Capture Start Time -------------------------------------------------------------


def test_capture_start_time_with_many_blanks_is_fast_and_readable():
    from sksew.io._motive_header import parse_start_time

    text = "2020-02-20 10.36.04.679 AM" + " " * 16_000
    assert parse_start_time(text) == parse_start_time("2020-02-20 10.36.04.679 AM")
    assert parse_start_time(" 2020-02-20 10.36.04.679   AM ") is not None
    # 16k blanks inside are too long for a date: kept as text, and fast.
    assert parse_start_time("2020-02-20" + " " * 16_000 + "10.36.04 x" * 100) is None
