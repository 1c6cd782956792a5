"""read_shokac on logs cut short, non-finite numbers and metadata that
disagrees with the data."""

import io

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import sksew.io._common as common
from sksew.io import FormatError, read_shokac

HEAD = (
    "# format: sksew-shokac/1\n"
    "# sample_rate_hz: 100\n"
    "# units: raw\n"
    "# n_samples: 4\n"
    "time_s,sensor,seq,x,y,z,temp\n"
)
ROWS = [
    "0.0,thumb,10,512,510,530,401\n",
    "0.0,index,3,500,501,502,399\n",
    "0.01,thumb,11,515,509,,401\n",
    "0.01,index,4,498,,503,399\n",
]
GOOD = HEAD + "".join(ROWS)


def _read(text, **kwargs):
    return read_shokac(io.StringIO(text), **kwargs)


@pytest.mark.parametrize("keep", [1, 8, 20])
def test_cut_inside_a_line_reads_the_complete_lines_with_warnings(keep):
    cut = HEAD + "".join(ROWS[:3]) + ROWS[3][:keep]
    with pytest.warns(UserWarning, match="line 9: the file ends inside the line"):
        with pytest.warns(UserWarning, match=r"expected 4 data lines.*got 3 and a cut"):
            df = _read(cut)
    assert df["seq"].tolist() == [10, 3, 11]


def test_cut_at_a_line_boundary_warns_how_many_samples_are_missing():
    cut = HEAD + "".join(ROWS[:2])
    with pytest.warns(UserWarning, match=r"got 2, so 2 sample\(s\) are missing"):
        assert len(_read(cut)) == 2


def test_cut_without_n_samples_warns_for_the_cut_line_only():
    text = GOOD.replace("# n_samples: 4\n", "")[:-5]
    with pytest.warns(UserWarning, match="line 8: the file ends inside the line"):
        assert len(_read(text)) == 3


@pytest.mark.parametrize("cut", [GOOD[:-5], HEAD + "".join(ROWS[:2])])
def test_cut_log_raises_when_asked(cut):
    with pytest.raises(FormatError, match="truncated"):
        _read(cut, on_truncated="raise")


def test_more_lines_than_n_samples_is_an_error_either_way():
    text = GOOD + "0.02,thumb,12,1,1,1,1\n"
    with pytest.raises(FormatError, match="line 4: the header announces n_samples=4"):
        _read(text)


def test_on_truncated_must_be_warn_or_raise():
    with pytest.raises(ValueError, match=r"on_truncated must be one of"):
        _read(GOOD, on_truncated="skip")


@pytest.mark.parametrize("cell", ["inf", "-Infinity", "1e400", "9" * 400])
@pytest.mark.parametrize("column", ["x", "temp"])
def test_non_finite_number_raises_naming_line_and_column(cell, column):
    j = "time_s,sensor,seq,x,y,z,temp".split(",").index(column)
    cells = ROWS[2].rstrip("\n").split(",")
    cells[j] = cell
    text = HEAD + "".join(ROWS[:2]) + ",".join(cells) + "\n" + ROWS[3]
    with pytest.raises(
        FormatError, match=rf"line 8: column '{column}' must hold a finite number"
    ):
        _read(text)


@pytest.mark.parametrize("cell", ["nan", "NaN", "inf"])
def test_nan_and_inf_are_both_rejected_empty_cell_is_nan(cell):
    text = GOOD.replace("515,509,,401", f"515,509,{cell},401")
    with pytest.raises(FormatError, match="line 8: column 'z' must hold a"):
        _read(text)
    assert np.isnan(_read(GOOD)["fz"].iloc[2])


def test_infinite_time_raises():
    with pytest.raises(FormatError, match="line 8: column 'time_s' must hold a fin"):
        _read(GOOD.replace("0.01,thumb", "inf,thumb"))


@pytest.mark.parametrize("seq", ["1" * 20, "9" * 400])
def test_counter_too_large_names_its_line(seq):
    text = GOOD.replace("0.01,thumb,11", f"0.01,thumb,{seq}")
    with pytest.raises(
        FormatError, match=r"line 8: column 'seq' must hold an integer sample counter"
    ):
        _read(text)


def test_times_that_disagree_with_the_sample_rate_warn():
    text = GOOD.replace("0.01,", "0.02,")
    with pytest.warns(UserWarning, match="sample_rate_hz is 100 Hz; the times advan"):
        _read(text)


@pytest.mark.parametrize("options", ["pandas default", "as on pandas < 3.1"])
@pytest.mark.parametrize("digits", ["short", "long"])
def test_values_exact_on_both_float_paths(options, digits, monkeypatch):
    if options != "pandas default":
        monkeypatch.setattr(common, "EXACT_FLOATS", {"float_precision": "round_trip"})
    rng = np.random.default_rng(0)
    values = rng.normal(size=50) * 1000
    texts = [
        repr(float(v)) if i % 2 and digits == "long" else f"{v:.4f}"
        for i, v in enumerate(values)
    ]
    lines = [f"{i / 100!r},thumb,{i},{t},{t},{t},1\n" for i, t in enumerate(texts)]
    text = HEAD.replace("n_samples: 4", "n_samples: 50") + "".join(lines)
    assert_array_equal(_read(text)["fx"].to_numpy(), [float(t) for t in texts])
