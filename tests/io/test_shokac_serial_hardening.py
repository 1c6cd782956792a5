"""The hub stream readers on corrupted counters, any line end, streams without
line ends, disconnects and endless devices."""

import io
import os

import numpy as np
import pandas as pd
import pytest

from sksew.io import FormatError, ShokacSerialReader, read_shokac_serial


def _stream(n=12, sensors=(1, 2), start=0x1230, end="\r\n"):
    lines = []
    for k in range(n):
        for s in sensors:
            lines.append(f"{s:02X}{(start + k) % 0x10000:04X}0100020003000004{end}")
    return "".join(lines).encode()


class _Port:
    """A port whose reads return the scripted pieces, then b"" (a timeout)."""

    in_waiting = 4096  # as pyserial says how many bytes wait

    def __init__(self, pieces, error=None):
        self.pieces, self.error = list(pieces), error
        self.name = "fake"

    def read(self, n):
        if not self.pieces:
            if self.error is not None:
                raise self.error
            return b""
        piece = self.pieces.pop(0)
        if len(piece) > n:
            self.pieces.insert(0, piece[n:])
            piece = piece[:n]
        return piece


def _corrupt_counter(data, line, digit, value="0"):
    lines = data.split(b"\n")
    text = bytearray(lines[line])
    text[2 + digit] = ord(value)
    lines[line] = bytes(text)
    return b"\n".join(lines)


# --- one corrupted counter digit ----------------------------------------------------


def test_one_bad_counter_digit_is_one_skipped_line_not_65536_lost_samples():
    data = _corrupt_counter(_stream(), line=9, digit=0)  # 0x1234 -> 0x0234
    with pytest.warns(
        UserWarning,
        match=r"skipped 1 malformed line.*line 10: .*"
        r"whole counter period off",
    ):
        df = read_shokac_serial(io.BytesIO(data), fs=100.0, on_error="warn")
    assert df.attrs["n_samples_lost"] == 1  # the sample left out, not 65536
    assert len(df) == 23
    assert df["time"].max() == pytest.approx(0.11)  # no 655.36 s shift


@pytest.mark.parametrize("digit, value", [(0, "F"), (1, "0"), (1, "F")])
def test_bad_counter_digit_up_or_down_keeps_later_times(digit, value):
    data = _corrupt_counter(_stream(), line=9, digit=digit, value=value)
    with pytest.warns(UserWarning, match="whole counter period off"):
        df = read_shokac_serial(io.BytesIO(data), fs=100.0, on_error="warn")
    np.testing.assert_allclose(
        df.groupby("sensor")["time"].max().to_numpy(), [0.11, 0.11]
    )


def test_bad_counter_digit_raises_with_on_error_raise():
    data = _corrupt_counter(_stream(), line=9, digit=0)
    with pytest.raises(
        FormatError,
        match=r"<buffer>, line 10: expected a sample "
        r"counter in line with",
    ):
        read_shokac_serial(io.BytesIO(data), fs=100.0, on_error="raise")


def test_counter_wrap_and_real_losses_are_not_corrupt():
    data = _stream(start=0xFFFA)
    lines = data.split(b"\r\n")
    del lines[6:10]  # samples 3 and 4 of both sensors lost by the hub
    data = b"\r\n".join(lines)
    with pytest.warns(UserWarning, match=r"skips 4 sample\(s\) in 2 gap"):
        df = read_shokac_serial(io.BytesIO(data), fs=100.0, on_error="raise")
    assert df["seq"].iloc[-1] == 0xFFFA + 11


def test_live_reader_repairs_a_bad_last_counter_of_a_chunk():
    data = _corrupt_counter(_stream(sensors=(1,)), line=3, digit=0)
    reader = ShokacSerialReader(_Port([data]), fs=100.0, chunk_size=4)
    first = reader.read_chunk()
    with pytest.warns(UserWarning, match="last sample of a sensor in the previous"):
        second = reader.read_chunk()
    assert second["seq"].iloc[0] == 0x1234  # goes on from 0x1232, not the bad one
    assert len(first) == 4


# --- line ends --------------------------------------------------------------------


@pytest.mark.parametrize("end", ["\r", "\n", "\r\n"])
def test_live_reader_reads_every_line_end_like_the_file_reader(end):
    data = _stream(end=end)
    pieces = [data[i : i + 7] for i in range(0, len(data), 7)]  # CRLF split too
    reader = ShokacSerialReader(_Port(pieces), fs=100.0, chunk_size=5)
    live = pd.concat(list(reader), ignore_index=True)
    whole = read_shokac_serial(io.BytesIO(data), fs=100.0)
    pd.testing.assert_frame_equal(live, whole)
    assert len(live) == 24


def test_mixed_line_ends_in_one_capture():
    data = _stream(end="\r").replace(b"\r", b"\n", 5).replace(b"\r", b"\r\n", 3)
    assert len(read_shokac_serial(io.BytesIO(data), fs=100.0)) == 24


# --- bounded buffers, flush and disconnects ---------------------------------------


def test_read_chunk_returns_on_a_stream_without_line_ends():
    endless = _Port([b"A" * 1000] * 50)
    reader = ShokacSerialReader(endless, fs=100.0, chunk_size=4)
    with pytest.warns(UserWarning, match="bytes without a line end"):
        chunk = reader.read_chunk()
    assert chunk is not None and len(chunk) == 0
    assert len(reader._buffer) <= 256
    assert len(endless.pieces) > 40  # it read about chunk_size lines' worth


def test_disconnect_returns_buffered_lines_then_raises():
    data = _stream()
    reader = ShokacSerialReader(
        _Port([data], error=OSError("device disconnected")), fs=100.0, chunk_size=500
    )
    chunk = reader.read_chunk()
    assert len(chunk) == 24
    with pytest.raises(OSError, match="device disconnected"):
        reader.read_chunk()


def test_close_flushes_complete_lines_and_skips_a_partial_one():
    data = _stream()
    reader = ShokacSerialReader(_Port([data + b"0100"]), fs=100.0, chunk_size=5)
    first = reader.read_chunk()
    with pytest.warns(UserWarning, match="stopped inside a line; skipped its 4"):
        rest = reader.close()
    assert len(first) + len(rest) == 24


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_endless_device_is_rejected_at_once():
    with pytest.raises(FormatError, match=r"/dev/zero, line 1: .*NUL byte"):
        read_shokac_serial("/dev/zero", fs=100.0)


# --- mutations: every line read or counted as skipped ----------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SEED = _stream(n=20)


@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    st.lists(
        st.tuples(st.integers(0, len(SEED) - 1), st.integers(0, 255)),
        min_size=1,
        max_size=4,
    ),
    st.sampled_from(["\r\n", "\n", "\r"]),
)
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_mutated_stream_raises_or_counts_every_line(changes, end):
    data = bytearray(SEED.replace(b"\r\n", end.encode()))
    for pos, value in changes:
        data[min(pos, len(data) - 1)] = value
    try:
        df = read_shokac_serial(io.BytesIO(bytes(data)), fs=100.0, on_error="warn")
    except FormatError as exc:
        assert str(exc).startswith("<buffer>, line "), str(exc)
        return
    text = bytes(data).replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    n_lines = sum(1 for line in text.split(b"\n") if line.strip(b" ,\t"))
    assert len(df) + df.attrs["n_lines_skipped"] == n_lines
    assert np.isfinite(df["time"]).all() and df["time"].max() < 1.0  # no 655 s jump
