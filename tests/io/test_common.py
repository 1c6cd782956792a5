"""What the readers share (sksew.io._common)."""

import io
import mmap
import os

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_array_equal

from sksew.exceptions import FormatError
from sksew.io._common import (
    EXACT_FLOATS,
    LENGTH_UNITS,
    _exact_float_options,
    check_text,
    concat_trials,
    format_error,
    length_unit,
    read_bytes,
)


def test_exact_float_options_follow_pandas_version():
    assert _exact_float_options("3.1.2") == {}
    assert _exact_float_options("4.0.0rc1") == {}
    assert _exact_float_options("3.0.6") == {"float_precision": "round_trip"}
    assert _exact_float_options("2.2.3") == {"float_precision": "round_trip"}


def test_exact_floats_read_back_every_written_double():
    values = np.random.default_rng(0).normal(size=20_000) * 100
    text = "\n".join(repr(float(v)) for v in values)
    parsed = pd.read_csv(io.StringIO(text), header=None, **EXACT_FLOATS)
    assert_array_equal(parsed[0].to_numpy(), values)


# --- format_error -----------------------------------------------------------------


def test_format_error_names_source_and_line():
    error = format_error("take.csv", 12, "expected a number; got 'x'.")
    assert isinstance(error, FormatError)
    assert str(error) == "take.csv, line 12: expected a number; got 'x'."


def test_format_error_takes_a_place_in_a_binary_file():
    assert str(format_error("<buffer>", "byte 3", "m")) == "<buffer>, byte 3: m"


# --- read_bytes -------------------------------------------------------------------


def test_read_bytes_path_text_and_binary_buffers(tmp_path):
    path = tmp_path / "a.csv"
    path.write_bytes(b"a,b\n")
    assert read_bytes(path) == (b"a,b\n", str(path))
    assert read_bytes(str(path)) == (b"a,b\n", str(path))
    assert read_bytes(io.BytesIO(b"x")) == (b"x", "<buffer>")
    assert read_bytes(io.StringIO("é")) == ("é".encode(), "<buffer>")
    with open(path, "rb") as f:
        assert read_bytes(f) == (b"a,b\n", str(path))


def test_read_bytes_mmap_of_a_regular_file(tmp_path):
    path = tmp_path / "a.csv"
    path.write_bytes(b"a,b\n")
    content, _ = read_bytes(path, use_mmap=True)
    assert isinstance(content, mmap.mmap) and content[:] == b"a,b\n"
    content.close()


def test_read_bytes_rejects_other_objects():
    with pytest.raises(TypeError, match="path_or_buffer must be a path"):
        read_bytes(42)


class _Stream:
    """A file-like object of unknown size that yields `data` `n` times."""

    def __init__(self, data, n):
        self.data, self.n = data, n

    def read(self, size=-1):
        if self.n == 0:
            return b""
        self.n -= 1
        return self.data


def test_read_bytes_stream_of_unknown_size_read_in_full():
    assert read_bytes(_Stream(b"ab", 3)) == (b"ababab", "<buffer>")


def test_read_bytes_endless_stream_stops_at_the_limit():
    with pytest.raises(ValueError, match="read more than 10 bytes .*/dev/zero"):
        read_bytes(_Stream(b"abcd", 10**9), max_bytes=10)


def test_read_bytes_checks_the_head_of_a_stream_first():
    seen = []
    stream = _Stream(b"\x00" * 8, 10**9)

    def check(head, name):
        seen.append(head)
        raise format_error(name, 1, "binary")

    with pytest.raises(FormatError, match="binary"):
        read_bytes(stream, head_check=check)
    assert seen == [b"\x00" * 8] and stream.n == 10**9 - 1


def test_read_bytes_pipe_is_read_not_taken_as_empty():
    read_end, write_end = os.pipe()
    os.write(write_end, b"a,b\n1,2\n")
    os.close(write_end)
    with os.fdopen(read_end, "rb") as f:
        assert read_bytes(f)[0] == b"a,b\n1,2\n"


# --- check_text -------------------------------------------------------------------


@pytest.mark.parametrize(
    "data, line, message",
    [
        (b"", 1, "got an empty file"),
        (b" \r\n\n", 1, "the file is empty or holds only blank lines"),
        (b"\xef\xbb\xbfa\n", 1, "UTF-8 byte-order mark"),
        (b"\xff\xfea\x00", 1, "UTF-16 byte-order mark"),
        (b"a\nb\x00c\n", 2, "NUL byte at offset 3, so this is a binary file"),
        (b"a\n\nb\xe9c\n", 3, "got the byte 0xE9 at offset 4"),
        (b"a\r\nb\rc\n", 2, r"lone carriage return \(CR\) at offset 4"),
    ],
)
def test_check_text_names_line_of_first_problem(data, line, message):
    with pytest.raises(FormatError, match=rf"^f, line {line}: .*{message}"):
        check_text(data, "f", "a log")


def test_check_text_accepts_utf8_with_crlf_and_lf():
    assert check_text("é,ü\r\nä\n".encode(), "f", "a log") is None


def test_check_text_limit_leaves_the_rest_to_the_reader():
    check_text(b"a\nb\x00\r", "f", "a log", limit=2)
    # A character cut by the limit is not an error.
    check_text("aé".encode(), "f", "a log", limit=2)
    with pytest.raises(FormatError, match="0xFF"):
        check_text(b"a\xffb", "f", "a log", limit=2)


# --- concat_trials ----------------------------------------------------------------


def test_concat_trials_unites_categories_and_attrs():
    a = pd.DataFrame({"marker": pd.Categorical(["p", "q"]), "x": [1.0, 2.0]})
    b = pd.DataFrame({"marker": pd.Categorical(["r"]), "x": [3.0]})
    a.attrs = {"fs": 120.0, "meta": {"k": 1}, "arr": np.arange(2), "only_a": 1}
    b.attrs = {"fs": 120.0, "meta": {"k": 1}, "arr": np.arange(3)}
    out = concat_trials([a, b])
    assert list(out["marker"].cat.categories) == ["p", "q", "r"]
    assert out["marker"].tolist() == ["p", "q", "r"]
    assert out.attrs["fs"] == 120.0 and out.attrs["meta"] == {"k": 1}
    assert [len(v) for v in out.attrs["arr"]] == [2, 3]
    assert out.attrs["only_a"] == [1, None]


def test_concat_trials_nan_attrs_count_as_equal():
    a, b = pd.DataFrame({"x": [1.0]}), pd.DataFrame({"x": [2.0]})
    a.attrs, b.attrs = {"fs": float("nan")}, {"fs": float("nan")}
    assert np.isnan(concat_trials([a, b]).attrs["fs"])


def test_concat_trials_needs_a_frame():
    with pytest.raises(ValueError, match="at least one file"):
        concat_trials([])


# --- length units -----------------------------------------------------------------


@pytest.mark.parametrize(
    "text, code",
    [("Millimeters", "mm"), (" mm ", "mm"), ("metres", "m"), ("FEET", "ft")],
)
def test_length_unit_reads_names_and_codes(text, code):
    assert length_unit(text) == code


def test_length_unit_unknown_is_none():
    assert length_unit("furlongs") is None and length_unit(3) is None


def test_length_units_divisors_are_the_round_numbers():
    # The Motive reader divides by 1 / metres: it must be exactly 100 and 1000.
    assert 1 / LENGTH_UNITS["cm"]["metres"] == 100.0
    assert 1 / LENGTH_UNITS["mm"]["metres"] == 1000.0
