"""Tests of the ShokacChip log reader and writer."""

import io
import re

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_array_equal

from sksew.datasets import make_pickup_trials
from sksew.io import FormatError, from_trials, read_shokac, to_trials, write_shokac

GOOD = (
    "# format: sksew-shokac/1\n"
    "# device: Touchence ShokacChip\n"
    "# sample_rate_hz: 100\n"
    "# units: raw\n"
    "# n_samples: 4\n"
    "# serial.thumb: SC-0001\n"
    "time_s,sensor,seq,x,y,z,temp\n"
    "0.0,thumb,10,512,510,530,401\n"
    "0.0,index,3,500,501,502,399\n"
    "0.01,thumb,11,515,509,,401\n"
    "0.01,index,4,498,,503,399\n"
)


def make_force_frame(n=50, sensors=("thumb", "index"), seed=0):
    """Force frame as read_shokac returns it: several sensors, some NaN."""
    rng = np.random.default_rng(seed)
    m = len(sensors)
    k = np.repeat(np.arange(n), m)
    values = rng.integers(0, 1024, size=(n * m, 4)).astype(np.float64)
    values[:, :3] += rng.random((n * m, 3))  # non-integer values, e.g. filtered
    values[rng.random((n * m, 4)) < 0.05] = np.nan
    df = pd.DataFrame(
        {
            "trial": 0,
            "frame": k,
            "time": k / 1000.0 + 1 / 3,
            "sensor": pd.Series(np.tile(list(sensors), n), dtype=str),
            "fx": values[:, 0],
            "fy": values[:, 1],
            "fz": values[:, 2],
            "seq": k + 7,
            "temp": values[:, 3],
        }
    )
    df.attrs = {"fs": 1000.0, "units": "raw"}
    return df


def _text(df, **kwargs):
    buf = io.StringIO()
    write_shokac(df, buf, **kwargs)
    return buf.getvalue()


def test_read_shokac_columns_and_values():
    df = read_shokac(io.StringIO(GOOD))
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
    assert_array_equal(df["frame"], [0, 0, 1, 1])
    assert_array_equal(df["sensor"], ["thumb", "index", "thumb", "index"])
    assert_array_equal(df["fx"], [512.0, 500.0, 515.0, 498.0])
    assert np.isnan(df["fz"][2]) and np.isnan(df["fy"][3])
    assert_array_equal(df["seq"], [10, 3, 11, 4])
    assert df["trial"].tolist() == [0, 0, 0, 0]


def test_read_shokac_attrs_units_raw_without_calibration():
    attrs = read_shokac(io.StringIO(GOOD)).attrs
    assert attrs["units"] == "raw"
    assert attrs["calibrated"] is False
    assert attrs["fs"] == 100.0
    assert attrs["device"] == "Touchence ShokacChip"
    assert attrs["serials"] == {"thumb": "SC-0001"}
    assert attrs["n_samples"] == 4


def test_write_read_shokac_round_trip_exact(tmp_path):
    df = make_force_frame()
    path = tmp_path / "log.csv"
    write_shokac(df, path)
    back = read_shokac(path)
    pd.testing.assert_frame_equal(back, df)


def test_write_read_shokac_round_trip_keeps_metadata(tmp_path):
    df = make_force_frame(n=5)
    calibration = {
        s: {"x": [1e-5, 0.01, -5.0], "y": [0.01, -5.0], "z": [0.02, -10.0]}
        for s in ("thumb", "index")
    }
    path = tmp_path / "log.csv"
    write_shokac(
        df,
        path,
        device="ShokacChip TSS",
        serials={"thumb": "A1", "index": "B2"},
        calibration=calibration,
        metadata={"operator": "expert 1"},
    )
    first = read_shokac(path)
    assert first.attrs["calibration"] == calibration
    assert first.attrs["metadata"] == {"operator": "expert 1"}
    write_shokac(first, tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_bytes() == path.read_bytes()


def test_write_shokac_string_trial_round_trip():
    df = make_force_frame(n=3).assign(trial="pickup-1")
    back = read_shokac(io.StringIO(_text(df)))
    assert back["trial"].tolist() == ["pickup-1"] * len(df)


def test_read_shokac_trial_argument_overrides_file():
    df = read_shokac(io.StringIO(GOOD), trial=7)
    assert df["trial"].tolist() == [7] * 4


def test_read_shokac_list_of_files_numbers_trials(tmp_path):
    paths = []
    for i in range(3):
        paths.append(tmp_path / f"t{i}.csv")
        write_shokac(make_force_frame(n=4 + i, seed=i), paths[-1])
    df = read_shokac(paths)
    assert df.groupby("trial").size().tolist() == [8, 10, 12]
    assert df.attrs["path"] == [str(p) for p in paths]
    assert df.attrs["fs"] == 1000.0
    assert len(to_trials(df)) == 3


def test_read_shokac_to_trials_several_sensors():
    df = make_force_frame(n=6)
    trials = to_trials(df, channels=["fx", "fy", "fz"])
    assert len(trials) == 1 and trials[0].shape == (6, 6)
    thumb = df[df["sensor"] == "thumb"]
    assert_array_equal(trials[0][:, 0], thumb["fx"].to_numpy())


def test_read_shokac_calibrated_applies_polynomial():
    text = GOOD.replace(
        "# serial.thumb: SC-0001\n",
        "".join(
            f"# calibration.{s}.{a}: 0.5 -100\n"
            for s in ("thumb", "index")
            for a in "xyz"
        ),
    )
    raw = read_shokac(io.StringIO(text))
    assert raw.attrs["units"] == "raw"
    cal = read_shokac(io.StringIO(text), calibrated=True)
    assert cal.attrs["units"] == "N" and cal.attrs["calibrated"] is True
    assert_array_equal(cal["fx"], 0.5 * raw["fx"] - 100)
    assert_array_equal(cal["temp"], raw["temp"])


def test_read_shokac_calibrated_without_calibration_raises():
    with pytest.raises(ValueError, match=r"lacks \['thumb.x'"):
        read_shokac(io.StringIO(GOOD), calibrated=True)


def test_read_shokac_calibrated_on_newtons_raises():
    text = GOOD.replace("# units: raw", "# units: N")
    with pytest.raises(ValueError, match="needs raw counts"):
        read_shokac(io.StringIO(text), calibrated=True)


def test_read_shokac_seq_gap_warns_with_count():
    text = GOOD.replace("0.01,thumb,11,", "0.01,thumb,13,")
    with pytest.warns(UserWarning, match=r"skips 2 sample\(s\) in 1 gap"):
        df = read_shokac(io.StringIO(text))
    assert len(df) == 4


def test_read_shokac_seq_gap_names_the_sensor_whose_frames_no_longer_line_up():
    text = GOOD.replace("0.01,thumb,11,", "0.01,thumb,13,")
    with pytest.warns(
        UserWarning,
        match=r"\(first after line 8, sensor\(s\) \['thumb'\]\); the device lost "
        r"them\. The rows read are all kept; frame counts each sensor's own "
        r"samples, so after the gap the frames of \['thumb'\] no longer line up",
    ):
        read_shokac(io.StringIO(text))


@pytest.mark.filterwarnings("error")
def test_read_shokac_no_warning_without_gaps():
    read_shokac(io.StringIO(GOOD))


def test_read_shokac_crlf_line_endings():
    df = read_shokac(io.BytesIO(GOOD.replace("\n", "\r\n").encode()))
    pd.testing.assert_frame_equal(df, read_shokac(io.StringIO(GOOD)))


def test_read_shokac_empty_data_block():
    text = GOOD.split("time_s")[0].replace("n_samples: 4", "n_samples: 0")
    df = read_shokac(io.StringIO(text + "time_s,sensor,seq,x,y,z,temp\n"))
    assert len(df) == 0 and "fx" in df.columns


def test_write_shokac_several_trials_raises():
    df = make_force_frame(n=3)
    df.loc[0, "trial"] = 1
    with pytest.raises(ValueError, match="holds one trial"):
        _text(df)


def test_write_shokac_without_fs_raises():
    df = make_force_frame(n=3)
    df.attrs = {}
    with pytest.raises(ValueError, match=r"fs= \(sample rate in Hz\) is required"):
        _text(df)


def test_write_shokac_sensor_with_comma_raises():
    df = make_force_frame(n=3, sensors=("a,b",))
    with pytest.raises(ValueError, match="free of commas"):
        _text(df)


def test_write_shokac_decreasing_seq_raises():
    df = make_force_frame(n=3)
    df["seq"] = df["seq"].to_numpy()[::-1]
    with pytest.raises(ValueError, match="increase from sample to sample"):
        _text(df)


def test_write_shokac_missing_column_raises():
    with pytest.raises(ValueError, match=r"lacks \['fz'\]"):
        _text(make_force_frame(n=3).drop(columns="fz"))


def test_write_shokac_defaults_seq_from_frame():
    df = make_force_frame(n=3).drop(columns="seq")
    back = read_shokac(io.StringIO(_text(df)))
    assert_array_equal(back["seq"], df["frame"])


# --------------------------------------------------------------------------
# Bad input: each case raises FormatError naming the file, the line and what
# was expected.


def _bad(text_or_bytes, tmp_path, **kwargs):
    path = tmp_path / "bad.csv"
    data = text_or_bytes.encode() if isinstance(text_or_bytes, str) else text_or_bytes
    path.write_bytes(data)
    with pytest.raises(FormatError) as info:
        read_shokac(path, **kwargs)
    message = str(info.value)
    assert re.match(rf"{re.escape(str(path))}, line \d+: ", message), message
    return message


def test_read_shokac_empty_file_raises(tmp_path):
    message = _bad(b"", tmp_path)
    assert "line 1: expected a ShokacChip log" in message and "empty file" in message


def test_read_shokac_bom_raises(tmp_path):
    message = _bad(b"\xef\xbb\xbf" + GOOD.encode(), tmp_path)
    assert "line 1:" in message and "byte-order mark" in message


def test_read_shokac_binary_file_raises(tmp_path):
    message = _bad(bytes(range(256)) * 4, tmp_path)
    assert "line 1: expected UTF-8 text" in message and "binary file" in message


def test_read_shokac_invalid_utf8_names_line(tmp_path):
    message = _bad(
        GOOD.replace("index,3", "ind\udcffx,3", 1).encode("utf-8", "surrogateescape"),
        tmp_path,
    )
    assert "line 9: expected UTF-8 text" in message


def test_read_shokac_truncated_file_raises(tmp_path):
    message = _bad(GOOD[:-8], tmp_path, on_truncated="raise")
    assert "line 11: expected a data line ended by a newline" in message


def test_read_shokac_truncated_at_line_boundary_raises(tmp_path):
    text = GOOD.rsplit("0.01,index", 1)[0]
    message = _bad(text, tmp_path, on_truncated="raise")
    assert "line 5: the header announces n_samples=4" in message
    assert "holds 3" in message


def test_read_shokac_truncated_in_metadata_raises(tmp_path):
    message = _bad(GOOD[:40], tmp_path)
    assert "line 2: expected a '# key: value' metadata line or" in message


def test_read_shokac_wrong_delimiter_raises(tmp_path):
    message = _bad(GOOD.replace(",", ";"), tmp_path)
    assert "line 7: expected the column header" in message
    assert "not a semicolon" in message


def test_read_shokac_decimal_commas_raise(tmp_path):
    message = _bad(GOOD.replace("0.01,thumb", "0,01,thumb"), tmp_path)
    assert "line 10: expected 7 comma-separated fields" in message
    assert "got 8 fields" in message and "decimal point" in message


def test_read_shokac_non_numeric_cell_raises(tmp_path):
    message = _bad(GOOD.replace("515,509", "515,abc"), tmp_path)
    assert "line 10: column 'y' must hold a number" in message and "'abc'" in message


def test_read_shokac_non_integer_seq_raises(tmp_path):
    message = _bad(GOOD.replace("index,3,", "index,3.5,"), tmp_path)
    assert "line 9: column 'seq' must hold an integer" in message


def test_read_shokac_missing_time_raises(tmp_path):
    message = _bad(GOOD.replace("0.01,index", ",index"), tmp_path)
    assert "line 11: column 'time_s' must hold a finite time" in message


def test_read_shokac_short_row_raises(tmp_path):
    message = _bad(GOOD.replace("498,,503,399", "498,503,399"), tmp_path)
    assert "line 11: expected 7 comma-separated fields" in message
    assert "got 6 fields" in message


def test_read_shokac_long_row_raises(tmp_path):
    message = _bad(GOOD.replace("498,,503,399", "498,,503,399,1"), tmp_path)
    assert "line 11: expected 7 comma-separated fields" in message


def test_read_shokac_blank_line_raises(tmp_path):
    message = _bad(GOOD.replace("401\n0.0", "401\n\n0.0"), tmp_path)
    assert "line 9: expected 7 comma-separated fields" in message
    assert "an empty line" in message


def test_read_shokac_duplicate_sample_raises(tmp_path):
    text = GOOD.replace("n_samples: 4", "n_samples: 5") + "0.01,index,4,1,1,1,1\n"
    message = _bad(text, tmp_path)
    assert "line 12: seq must increase" in message and "line 11" in message


def test_read_shokac_missing_format_line_raises(tmp_path):
    message = _bad(GOOD.split("\n", 1)[1], tmp_path)
    assert "line 1: expected the first line '# format: sksew-shokac/1'" in message


def test_read_shokac_foreign_file_raises(tmp_path):
    message = _bad("Frame,Time (Seconds),X\n1,0.0,3\n", tmp_path)
    assert "line 1: expected the first line" in message


def test_read_shokac_unsupported_version_raises(tmp_path):
    message = _bad(GOOD.replace("sksew-shokac/1", "sksew-shokac/2"), tmp_path)
    assert "expected format 'sksew-shokac/1'" in message


def test_read_shokac_missing_rate_raises(tmp_path):
    message = _bad(GOOD.replace("# sample_rate_hz: 100\n", ""), tmp_path)
    assert "must give '# sample_rate_hz: ...'" in message


def test_read_shokac_bad_rate_raises(tmp_path):
    message = _bad(GOOD.replace("rate_hz: 100", "rate_hz: 1,5"), tmp_path)
    assert "line 3: sample_rate_hz must be a positive number" in message


def test_read_shokac_unknown_units_raises(tmp_path):
    message = _bad(GOOD.replace("units: raw", "units: kgf"), tmp_path)
    assert "line 4: units must be one of ['raw', 'N']" in message


def test_read_shokac_duplicate_key_raises(tmp_path):
    message = _bad(
        GOOD.replace("# units: raw\n", "# units: raw\n# units: raw\n"), tmp_path
    )
    assert "line 5: metadata key 'units' must appear once" in message


def test_read_shokac_bad_calibration_raises(tmp_path):
    text = GOOD.replace(
        "# serial.thumb", "# calibration.thumb.x: 0.5 abc\n# serial.thumb"
    )
    message = _bad(text, tmp_path)
    assert "line 6: expected polynomial coefficients" in message


def test_read_shokac_lone_carriage_return_raises(tmp_path):
    message = _bad(GOOD.replace("515,509", "515\r509"), tmp_path)
    assert "line 10: expected lines ending in" in message


def test_write_shokac_foreign_calibration_attrs_warns(tmp_path):
    df = make_force_frame(n=3)
    df.attrs["calibration"] = {"thumb": (36.0, 467.0)}
    with pytest.warns(UserWarning, match="it is not written to the log"):
        write_shokac(df, tmp_path / "log.csv")
    assert read_shokac(tmp_path / "log.csv").attrs["calibration"] == {}


def test_write_shokac_bad_calibration_argument_raises():
    with pytest.raises(ValueError, match="calibration must be"):
        _text(make_force_frame(n=3), calibration={"thumb": {"w": [1.0]}})


def test_write_read_shokac_simulated_pickup_trials(tmp_path):
    forces, _ = make_pickup_trials(n_per_class=1, random_state=0)
    paths = []
    for trial, part in forces.groupby("trial"):
        paths.append(tmp_path / f"pickup_{trial}.csv")
        write_shokac(part, paths[-1], calibration={})
    back = read_shokac(paths, trial=list(pd.unique(forces["trial"])))
    pd.testing.assert_frame_equal(
        back[list(forces.columns)], forces.reset_index(drop=True)
    )


def test_to_trials_from_trials_exact_on_shokac_frame():
    df = make_force_frame(n=20)
    trials = to_trials(df)
    assert trials[0].shape == (20, 6)
    pd.testing.assert_frame_equal(from_trials(trials, like=df), df)


def test_write_read_shokac_non_ascii_names(tmp_path):
    df = make_force_frame(n=3, sensors=("親指", "人差し指"))
    write_shokac(df, tmp_path / "log.csv", metadata={"operator": "山田"})
    back = read_shokac(tmp_path / "log.csv")
    pd.testing.assert_frame_equal(back, df)
    assert back.attrs["metadata"] == {"operator": "山田"}
