"""Tests of the Touchence hub stream parser and the live serial reader."""

import importlib.util
import io

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from sksew.io import (
    FormatError,
    ShokacSerialReader,
    from_trials,
    read_shokac_serial,
    stream_shokac,
    to_trials,
)


def make_stream(n=20, sensors=(1, 2), start=0xFFF8, sep="", end="\r\n", seed=0):
    """Stream lines of interleaved sensors sharing one counter; true values too."""
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 0x400, size=(n * len(sensors), 4))
    lines = []
    for k in range(n):
        for j, s in enumerate(sensors):
            v = values[k * len(sensors) + j]
            fields = [f"{s:02X}", f"{(start + k) % 0x10000:04X}"]
            fields += [f"{x:04X}" for x in v]
            lines.append(sep.join(fields) + end)
    return "".join(lines).encode(), values


def test_read_shokac_serial_values_and_columns():
    data, values = make_stream(n=3)
    df = read_shokac_serial(io.BytesIO(data), fs=1000.0)
    assert list(df.columns) == [
        "trial",
        "frame",
        "time",
        "sensor",
        "fx",
        "fy",
        "fz",
        "seq",
        "temp",
    ]
    assert_array_equal(df[["fx", "fy", "fz", "temp"]].to_numpy(), values)
    assert_array_equal(df["sensor"], ["01", "02"] * 3)
    assert_array_equal(df["frame"], [0, 0, 1, 1, 2, 2])
    assert df.attrs["units"] == "raw" and df.attrs["fs"] == 1000.0


def test_read_shokac_serial_counter_wraps_around():
    data, _ = make_stream(n=16, start=0xFFF8)
    df = read_shokac_serial(io.BytesIO(data), fs=500.0)
    thumb = df[df["sensor"] == "01"]
    assert_array_equal(thumb["seq"], 0xFFF8 + np.arange(16))
    assert_array_equal(thumb["time"], np.arange(16) / 500.0)


def test_read_shokac_serial_sensors_aligned_in_time():
    data, _ = make_stream(n=10, start=0xFFFE)
    df = read_shokac_serial(io.BytesIO(data), fs=100.0)
    trials = to_trials(df, channels=["time"])
    assert_array_equal(trials[0][:, 0], trials[0][:, 1])


def test_read_shokac_serial_sensor_first_seen_after_wrap_stays_aligned():
    lines = b"01FFFF0001000200030004\n0100000001000200030004\n0200000005000600070008\n"
    df = read_shokac_serial(io.BytesIO(lines), fs=10.0)
    assert_array_equal(df["seq"], [0xFFFF, 0x10000, 0x10000])
    assert_array_equal(df["time"], [0.0, 0.1, 0.1])


def test_read_shokac_serial_separators_lowercase_and_names():
    data, values = make_stream(n=2, sep=" ", end="\n")
    data = data.lower()
    df = read_shokac_serial(
        io.BytesIO(data), fs=1.0, sensors={1: "thumb", "02": "index"}
    )
    assert_array_equal(df["sensor"], ["thumb", "index"] * 2)
    assert_array_equal(df["fx"], values[:, 0])


def test_read_shokac_serial_cr_only_line_endings():
    data, values = make_stream(n=3, end="\r")
    df = read_shokac_serial(io.BytesIO(data), fs=1.0)
    assert_array_equal(df["fz"], values[:, 2])


def test_read_shokac_serial_gap_warns_with_count():
    data = b"0100100001000100010001\n0100140001000100010001\n"
    with pytest.warns(UserWarning, match=r"skips 3 sample\(s\) in 1 gap"):
        df = read_shokac_serial(io.BytesIO(data), fs=1.0)
    assert_array_equal(df["seq"], [0x10, 0x14])
    assert df.attrs["n_samples_lost"] == 3


def test_read_shokac_serial_warns_of_samples_at_the_10_bit_rails():
    # Z at 0x3FF on lines 2 and 3 (sensor 01), X at 0x000 on line 4 (sensor 02):
    # the sensor saturated; the values were read as if they were forces.
    data = (
        b"0100000200020002000200\n0100010200020003FF0200\n"
        b"0100020200020003FF0200\n0200020000020002000200\n"
    )
    with pytest.warns(
        UserWarning,
        match=r"3 sample\(s\) of sensor\(s\) \['01', '02'\] read X/Z at the end of "
        r"the 10-bit range \(0x000 or 0x3FF; first on line 2\).*samples are kept",
    ):
        df = read_shokac_serial(io.BytesIO(data), fs=100.0)
    assert len(df) == 4 and df["fz"].max() == 0x3FF


@pytest.mark.filterwarnings("error")
def test_read_shokac_serial_values_inside_the_range_do_not_warn():
    data = b"0100000200020002000200\n0100010001020003FE0200\n"
    assert len(read_shokac_serial(io.BytesIO(data), fs=100.0)) == 2


@pytest.mark.filterwarnings("error")
def test_read_shokac_serial_blank_lines_ignored():
    data, _ = make_stream(n=2, end="\n\n")
    assert len(read_shokac_serial(io.BytesIO(data), fs=1.0)) == 4


def test_read_shokac_serial_malformed_line_raises_with_line(tmp_path):
    data, _ = make_stream(n=3, end="\n")
    lines = data.split(b"\n")
    lines[3] = lines[3][:-2]
    path = tmp_path / "cap.txt"
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(FormatError, match=r"cap.txt, line 4: expected 22 hex digits"):
        read_shokac_serial(path, fs=1.0)


def test_read_shokac_serial_value_above_10_bits_raises():
    data = b"0100000001000100010001\n0100010400000100010001\n"
    with pytest.raises(FormatError, match=r"line 2: expected 10-bit values"):
        read_shokac_serial(io.BytesIO(data), fs=1.0)


def test_read_shokac_serial_non_hex_raises():
    data = b"0100000001000100010001\n01000100G0000100010001\n"
    with pytest.raises(FormatError, match=r"line 2: expected only hexadecimal"):
        read_shokac_serial(io.BytesIO(data), fs=1.0)


def test_read_shokac_serial_repeated_counter_raises():
    data = b"0100000001000100010001\n0100000001000100010001\n"
    with pytest.raises(FormatError, match=r"line 2: expected the sample counter"):
        read_shokac_serial(io.BytesIO(data), fs=1.0)


def test_read_shokac_serial_warn_skips_and_counts():
    data, values = make_stream(n=4, end="\n")
    lines = data.split(b"\n")
    lines[1] = b"OK"
    lines[5] = lines[5][:10]
    with pytest.warns(UserWarning) as record:
        df = read_shokac_serial(io.BytesIO(b"\n".join(lines)), fs=1.0, on_error="warn")
    messages = [str(w.message) for w in record]
    assert any(
        "skipped 2 malformed line(s)" in m and "lines 2, 6" in m for m in messages
    )
    # Sensor 02 then starts one sample late and has one gap in its counter.
    assert any("skips 1 sample(s) in 1 gap(s)" in m for m in messages)
    assert len(df) == 6 and df.attrs["n_lines_skipped"] == 2
    assert_array_equal(df["fx"], np.delete(values[:, 0], [1, 5]))


def test_read_shokac_serial_truncated_last_line_raises():
    data, _ = make_stream(n=2, end="\n")
    with pytest.raises(FormatError, match=r"line 4: expected 22 hex digits"):
        read_shokac_serial(io.BytesIO(data[:-5]), fs=1.0)


def test_read_shokac_serial_empty_raises():
    with pytest.raises(FormatError, match=r"line 1: expected .*empty file"):
        read_shokac_serial(io.BytesIO(b""), fs=1.0)


def test_read_shokac_serial_binary_raises():
    with pytest.raises(FormatError, match=r"binary file"):
        read_shokac_serial(io.BytesIO(bytes(range(256))), fs=1.0)


def test_read_shokac_serial_bad_fs_raises():
    with pytest.raises(ValueError, match="fs must be a positive sample rate"):
        read_shokac_serial(io.BytesIO(b"0100000001000100010001\n"), fs=0)


# --------------------------------------------------------------------------
# Live reader over pyserial's loop:// port

requires_serial = pytest.mark.skipif(
    importlib.util.find_spec("serial") is None,
    reason="pyserial is not installed (pip install sksew[serial])",
)


def _loop():
    import serial

    return serial.serial_for_url("loop://", timeout=0.02)


@requires_serial
def test_shokac_serial_reader_chunks_equal_file_parse():
    data, _ = make_stream(n=60, start=0xFFE0)
    port = _loop()
    port.write(data)
    with ShokacSerialReader(port, fs=1000.0, chunk_size=25) as reader:
        chunks = list(reader)
    assert [len(c) for c in chunks] == [25, 25, 25, 25, 20]
    live = pd.concat(chunks, ignore_index=True)
    whole = read_shokac_serial(io.BytesIO(data), fs=1000.0)
    pd.testing.assert_frame_equal(live, whole)
    port.close()


@requires_serial
def test_shokac_serial_reader_line_split_between_writes():
    data, _ = make_stream(n=4)
    port = _loop()
    reader = ShokacSerialReader(port, fs=100.0, chunk_size=100)
    port.write(data[:30])
    first = reader.read_chunk()
    port.write(data[30:])
    second = reader.read_chunk()
    live = pd.concat([first, second], ignore_index=True)
    pd.testing.assert_frame_equal(live, read_shokac_serial(io.BytesIO(data), fs=100.0))
    assert reader.read_chunk() is None


@requires_serial
def test_shokac_serial_reader_partial_first_line_warns():
    data, _ = make_stream(n=3)
    port = _loop()
    port.write(data[7:])
    with pytest.warns(UserWarning, match=r"skipped 1 malformed line\(s\)"):
        chunks = list(ShokacSerialReader(port, fs=100.0))
    assert sum(len(c) for c in chunks) == 5


@requires_serial
def test_stream_shokac_opens_url_and_stops_on_timeout():
    chunks = list(stream_shokac("loop://", fs=100.0, timeout=0.01))
    assert chunks == []


def test_shokac_serial_reader_bad_port_type_raises():
    with pytest.raises(TypeError, match="port must be a port name or URL"):
        ShokacSerialReader(3, fs=100.0)


def test_shokac_serial_reader_without_pyserial_raises(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "serial", None)
    with pytest.raises(ImportError, match=r"pip install sksew\[serial\]"):
        ShokacSerialReader("loop://", fs=100.0)


def _reference_parse(data, fs, modulus=0x10000):
    """Slow per-line reference of read_shokac_serial (well-formed lines only)."""
    rows, last, anchor = [], {}, None
    for line in data.decode().splitlines():
        line = line.replace(" ", "")
        if not line:
            continue
        ident, counter = int(line[:2], 16), int(line[2:6], 16)
        values = [int(line[6 + 4 * i : 10 + 4 * i], 16) for i in range(4)]
        if anchor is None:
            anchor = counter
        if ident in last:
            prev_counter, prev_seq, n = last[ident]
            seq = prev_seq + (counter - prev_counter) % modulus
        else:
            seq = anchor + (counter - anchor + modulus // 2) % modulus - modulus // 2
            n = 0
        last[ident] = (counter, seq, n + 1)
        rows.append(
            [n, (seq - anchor) / fs, f"{ident:02X}", *values[:3], seq, values[3]]
        )
    return rows


@pytest.mark.filterwarnings("ignore::UserWarning")  # counter gaps
@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(st.integers(0, 3), st.integers(1, 3), st.integers(0, 0x3FF)),
        min_size=1,
        max_size=40,
    ),
    st.integers(0, 0xFFFF),
)
def test_read_shokac_serial_matches_per_line_reference(steps, start):
    counters = {}
    lines = []
    for ident, step, value in steps:
        counters[ident] = (counters.get(ident, start) + step) % 0x10000
        lines.append(f"{ident:02X} {counters[ident]:04X} {value:04X} 0000 0001 0002")
    data = ("\n".join(lines) + "\n").encode()
    df = read_shokac_serial(io.BytesIO(data), fs=50.0)
    expected = _reference_parse(data, 50.0)
    got = df[["frame", "time", "sensor", "fx", "fy", "fz", "seq", "temp"]]
    assert got.to_numpy().tolist() == expected


@requires_serial
def test_shokac_serial_reader_binary_garbage_warns_and_continues():
    data, values = make_stream(n=3)
    port = _loop()
    port.write(b"\xff\x00\xfe garbage\r\n" + data)
    with pytest.warns(UserWarning, match=r"skipped 1 malformed line\(s\).*lines 1\b"):
        chunks = list(ShokacSerialReader(port, fs=100.0))
    df = pd.concat(chunks, ignore_index=True)
    assert_array_equal(df["fx"], values[:, 0])


def test_to_trials_from_trials_exact_on_serial_frame():
    data, _ = make_stream(n=12)
    df = read_shokac_serial(io.BytesIO(data), fs=100.0)
    trials = to_trials(df)
    assert trials[0].shape == (12, 6)
    pd.testing.assert_frame_equal(from_trials(trials, like=df), df)
