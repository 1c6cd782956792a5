"""Property-based test: a mutated ShokacChip log gives FormatError or a full frame."""

import io

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sksew.io import FormatError, read_shokac, write_shokac

N_PER_SENSOR = 8
SENSORS = ("thumb", "index")


def _log():
    rng = np.random.default_rng(0)
    n = N_PER_SENSOR * len(SENSORS)
    k = np.repeat(np.arange(N_PER_SENSOR), len(SENSORS))
    values = rng.integers(0, 1024, size=(n, 4)).astype(float)
    values[rng.random((n, 4)) < 0.1] = np.nan
    df = pd.DataFrame(
        {
            "time": k / 100.0,
            "sensor": np.tile(SENSORS, N_PER_SENSOR),
            "fx": values[:, 0],
            "fy": values[:, 1],
            "fz": values[:, 2],
            "seq": k + 40,
            "temp": values[:, 3],
        }
    )
    buf = io.StringIO()
    write_shokac(
        df,
        buf,
        fs=100.0,
        device="ShokacChip",
        serials={"thumb": "A1", "index": "B2"},
        calibration={"thumb": {"x": [0.01, -5.0]}},
    )
    return buf.getvalue().encode(), n


LOG, N_SAMPLES = _log()
LINES = LOG.split(b"\n")[:-1]


def _position(data, draw):
    """A byte offset drawn as (line, column), so line boundaries come up often."""
    starts = [0] + [i + 1 for i, b in enumerate(data) if b == 10]
    starts = [p for p in starts if p < len(data)]
    line = draw(st.integers(0, len(starts) - 1))
    end = starts[line + 1] if line + 1 < len(starts) else len(data)
    return starts[line] + draw(st.integers(0, end - starts[line] - 1))


def cut(data, draw):
    return data[: _position(data, draw)]


def duplicate_line(data, draw):
    lines = data.split(b"\n")
    i = draw(st.integers(0, len(lines) - 1))
    return b"\n".join(lines[: i + 1] + lines[i:])


def corrupt_byte(data, draw):
    i = _position(data, draw)
    return data[:i] + bytes([draw(st.integers(0, 255))]) + data[i + 1 :]


def drop_cell(data, draw):
    lines = data.split(b"\n")
    i = draw(st.integers(0, len(lines) - 1))
    cells = lines[i].split(b",")
    j = draw(st.integers(0, len(cells) - 1))
    lines[i] = b",".join(cells[:j] + cells[j + 1 :])
    return b"\n".join(lines)


def empty_cell(data, draw):
    lines = data.split(b"\n")
    i = draw(st.integers(0, len(lines) - 1))
    cells = lines[i].split(b",")
    j = draw(st.integers(0, len(cells) - 1))
    cells[j] = b""
    lines[i] = b",".join(cells)
    return b"\n".join(lines)


MUTATIONS = [cut, duplicate_line, corrupt_byte, drop_cell, empty_cell]


def _outcome(data, on_truncated="warn"):
    """Read ``data``; return the frame, or None for a FormatError."""
    try:
        return read_shokac(io.BytesIO(data), on_truncated=on_truncated)
    except FormatError as exc:
        assert str(exc).startswith("<buffer>, line "), str(exc)
        return None


def _check_valid(df):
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
    assert np.isfinite(df["time"]).all()
    assert df["seq"].dtype == np.int64 and (df["seq"] >= 0).all()
    assert not df["sensor"].isna().any()
    for _, part in df.groupby("sensor", sort=False):
        assert (np.diff(part["seq"].to_numpy()) > 0).all()
        np.testing.assert_array_equal(part["frame"], np.arange(len(part)))


def test_unmutated_log_reads_fully():
    assert len(read_shokac(io.BytesIO(LOG))) == N_SAMPLES


def _complete_lines(data):
    """Data lines ended by a newline (the ones a cut log still holds whole)."""
    return data.count(b"\n") - LOG[: LOG.index(b"time_s,")].count(b"\n") - 1


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.data())
@pytest.mark.filterwarnings("ignore::UserWarning")  # e.g. a counter gap
@pytest.mark.parametrize("on_truncated", ["warn", "raise"])
def test_read_shokac_mutated_log_error_or_no_sample_lost(on_truncated, data):
    mutate = data.draw(st.sampled_from(MUTATIONS))
    mutated = mutate(LOG, data.draw)
    df = _outcome(mutated, on_truncated)
    if df is not None:
        _check_valid(df)
        if on_truncated == "warn" and len(df) != N_SAMPLES:
            # A log cut short: every complete line is read, the cut one is not.
            assert len(df) == _complete_lines(mutated) < N_SAMPLES
        else:
            assert len(df) == N_SAMPLES, (mutate.__name__, mutated)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.data())
@pytest.mark.filterwarnings("ignore::UserWarning")  # e.g. a counter gap
def test_read_shokac_several_mutations_error_or_valid_frame(data):
    mutated = LOG
    for _ in range(data.draw(st.integers(2, 4))):
        if not mutated:
            break
        mutated = data.draw(st.sampled_from(MUTATIONS))(mutated, data.draw)
    df = _outcome(mutated) if mutated else None
    if df is not None:
        _check_valid(df)


@pytest.mark.parametrize("mutate", [duplicate_line, drop_cell])
def test_read_shokac_each_data_line_mutation_raises(mutate):
    first_data = LINES.index(b"time_s,sensor,seq,x,y,z,temp") + 1
    for i in range(first_data, len(LINES)):
        lines = list(LINES)
        if mutate is duplicate_line:
            lines.insert(i, lines[i])
        else:
            lines[i] = lines[i].rsplit(b",", 1)[0]
        with pytest.raises(FormatError, match=f"line {i + 1}:|n_samples="):
            read_shokac(io.BytesIO(b"\n".join(lines) + b"\n"))
