"""read_c3d on parameter sections that disagree with the header or that would
mislead ezc3d, devices, and ezc3d in its worker process."""

import importlib.util
import io
import os
import struct

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sksew.io._c3d as c3d_module
from sksew.io import FormatError, read_c3d, write_c3d
from sksew.io._c3d_worker import WorkerDied

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("ezc3d") is None,
    reason="ezc3d is not installed (pip install sksew[c3d])",
)


@pytest.fixture(scope="module")
def twenty(tmp_path_factory):
    """A 20-marker file whose x counts the frames 0, 1, 2, 3, 4 (in mm)."""
    n, m = 5, 20
    df = pd.DataFrame(
        {
            "frame": np.repeat(np.arange(n), m),
            "marker": np.tile([f"m{i:02d}" for i in range(m)], n),
            "x": np.repeat(np.arange(n, dtype=float), m) / 1000,
            "y": 0.0,
            "z": 0.0,
        }
    )
    path = tmp_path_factory.mktemp("c3d") / "twenty.c3d"
    write_c3d(df, path, fs=100.0)
    return path.read_bytes()


def _records(data):
    """(offset, group id, name) of every parameter record."""
    pos = (data[0] - 1) * 512 + 4
    out = []
    while True:
        n_chars = struct.unpack("b", data[pos : pos + 1])[0]
        if n_chars == 0:
            return out
        ident = struct.unpack("b", data[pos + 1 : pos + 2])[0]
        out.append((pos, ident, bytes(data[pos + 2 : pos + 2 + abs(n_chars)])))
        offset = struct.unpack(
            "<H", data[pos + 2 + abs(n_chars) : pos + 4 + abs(n_chars)]
        )[0]
        if offset == 0:
            return out
        pos += 2 + abs(n_chars) + offset


def _record(data, group_id, name):
    return next(p for p, g, n in _records(data) if g == group_id and n == name)


def test_reads_the_twenty_marker_file(twenty):
    df = read_c3d(io.BytesIO(twenty))
    assert df["marker"].nunique() == 20
    np.testing.assert_allclose(
        df.groupby("frame")["x"].first(), [0, 1e-3, 2e-3, 3e-3, 4e-3]
    )


@pytest.mark.parametrize("value", [0x80, 0x81, 0xA5, 0xFE, 0xFF])
def test_labels_group_id_above_0x7f_is_a_format_error(twenty, value):
    data = bytearray(twenty)
    data[_record(twenty, 1, b"LABELS") + 1] = value
    with pytest.raises(FormatError, match=r"<buffer>, (byte|parameters)"):
        read_c3d(io.BytesIO(bytes(data)))


@pytest.mark.parametrize("used", [19, 21, 0, 1000])
def test_point_used_unlike_the_header_is_a_format_error(twenty, used):
    data = bytearray(twenty)
    pos = _record(twenty, 1, b"USED")
    # record: n_chars, id, "USED", offset (2), type (1), n_dims (1), value (2)
    data[pos + 2 + 4 + 4 : pos + 2 + 4 + 6] = struct.pack("<H", used)
    with pytest.raises(
        FormatError,
        match=rf"POINT:USED: expected POINT:USED to equal the header's point count "
        rf"20; got {used}",
    ):
        read_c3d(io.BytesIO(bytes(data)))


def test_renamed_point_used_is_a_format_error(twenty):
    data = bytearray(twenty)
    pos = _record(twenty, 1, b"USED")
    data[pos + 2 : pos + 6] = b"USEX"
    with pytest.raises(FormatError, match="expected a POINT:USED parameter giving"):
        read_c3d(io.BytesIO(bytes(data)))


def test_repeated_group_is_a_format_error(twenty):
    data = bytearray(twenty)
    pos = _record(twenty, -2, b"ANALOG")
    data[pos + 1] = 0xFF  # ANALOG now claims POINT's id 1
    with pytest.raises(FormatError, match="expected each group once"):
        read_c3d(io.BytesIO(bytes(data)))


def test_unprintable_name_is_a_format_error(twenty):
    data = bytearray(twenty)
    data[_record(twenty, 1, b"RATE") + 3] = 0x07
    with pytest.raises(FormatError, match="printable ASCII"):
        read_c3d(io.BytesIO(bytes(data)))


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_endless_device_is_rejected_at_once():
    with pytest.raises(FormatError, match=r"/dev/zero, byte 1: expected a C3D file"):
        read_c3d("/dev/zero")


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="No such C3D file"):
        read_c3d(tmp_path / "none.c3d")


def test_text_buffer_is_a_type_error():
    with pytest.raises(TypeError, match="must be binary"):
        read_c3d(io.StringIO("not binary"))


def test_a_dying_worker_is_a_format_error(twenty, monkeypatch):
    def die(path, timeout):
        raise WorkerDied("ezc3d ended the worker process (exit code -11)")

    monkeypatch.setattr(c3d_module, "load_isolated", die)
    with pytest.raises(
        FormatError, match=r"<buffer>, parameters: expected a file ezc3d can read"
    ):
        read_c3d(io.BytesIO(twenty))


def test_worker_is_restarted_after_it_was_killed(twenty):
    read_c3d(io.BytesIO(twenty))
    process = c3d_module.load_isolated.__globals__["_WORKER"]._process
    process.kill()
    process.wait()
    assert read_c3d(io.BytesIO(twenty))["marker"].nunique() == 20


def test_in_process_and_isolated_reads_agree(twenty):
    pd.testing.assert_frame_equal(
        read_c3d(io.BytesIO(twenty), isolate=False), read_c3d(io.BytesIO(twenty))
    )


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), min_size=1, max_size=3)
)
def test_mutated_parameter_sections_raise_or_read(twenty, changes):
    data = bytearray(twenty)
    start = (data[0] - 1) * 512
    end = start + data[start + 2] * 512
    for where, value in changes:
        data[start + int(where * (end - start - 1))] = value
    try:
        df = read_c3d(io.BytesIO(bytes(data)))
    except FormatError as exc:
        assert str(exc).startswith("<buffer>, ")
        return
    except ValueError as exc:  # units or labels the caller must settle
        assert "POINT:UNITS" in str(exc) or "length units" in str(exc), str(exc)
        return
    n_frames, n_markers = df.attrs["n_frames"], df["marker"].nunique()
    assert len(df) == n_frames * n_markers


def test_label_that_is_not_utf8_is_a_format_error(twenty):
    data = bytearray(twenty)
    labels = bytes(twenty).index(b"m06")
    data[labels + 2] = 0xF3  # "m0\xf3": not UTF-8, and pandas' str would merge it
    with pytest.raises(FormatError, match="POINT:LABELS: expected point labels of"):
        read_c3d(io.BytesIO(bytes(data)))
