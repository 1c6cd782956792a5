"""write_motive: Motive 1.23 layout that read_motive reads back equal."""

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.datasets import make_sewing_session
from sksew.io import read_motive, write_motive

VALUE_COLUMNS = ["x", "y", "z"]


def _markers(n_frames=5, names=("a", "b"), seed=0):
    rng = np.random.default_rng(seed)
    n = n_frames * len(names)
    df = pd.DataFrame(
        {
            "trial": 0,
            "frame": np.repeat(np.arange(n_frames), len(names)),
            "time": np.repeat(np.arange(n_frames) / 120, len(names)),
            "marker": np.tile(list(names), n_frames),
            "x": rng.normal(size=n),
            "y": rng.normal(size=n),
            "z": rng.normal(size=n),
        }
    )
    df.loc[3, ["x", "y", "z"]] = np.nan
    return df


def _rigid(seed=0):
    rng = np.random.default_rng(seed)
    n_frames = 4
    types = ["Rigid Body", "Rigid Body Marker", "Marker"]
    # keys as read_motive makes them for a display name shared across types
    names = ["hand", "hand:Marker1 [Rigid Body Marker]", "hand:Marker1 [Marker]"]
    n = n_frames * 3
    df = pd.DataFrame(
        {
            "trial": 0,
            "frame": np.repeat(np.arange(n_frames) + 100, 3),
            "time": np.repeat(np.arange(n_frames) / 100, 3),
            "marker": np.tile(names, n_frames),
            "type": np.tile(types, n_frames),
            "id": np.tile(["1", "2", "3"], n_frames),
            "x": rng.normal(size=n),
            "y": rng.normal(size=n),
            "z": rng.normal(size=n),
        }
    )
    is_rb = df["type"] == "Rigid Body"
    for c in ["qx", "qy", "qz", "qw", "mean_marker_error"]:
        df[c] = np.where(is_rb, rng.uniform(size=n), np.nan)
    df["marker_quality"] = np.where(
        df["type"] == "Rigid Body Marker", rng.uniform(size=n), np.nan
    )
    df.loc[0, ["qx", "x"]] = np.nan
    return df


# a rigid-body marker and a marker share the display name "hand:Marker1"
SHARED_NAMES = pytest.mark.filterwarnings("ignore:.*display name:UserWarning")


def _roundtrip(df, **kwargs):
    buf = io.StringIO()
    write_motive(df, buf, fs=kwargs.pop("fs", 120.0), **kwargs)
    return read_motive(io.StringIO(buf.getvalue())), buf.getvalue()


def _same(back, df):
    cols = list(df.columns)
    got = back[cols].astype({c: object for c in ("marker", "type", "id") if c in cols})
    want = df.astype({c: object for c in ("marker", "type", "id") if c in cols})
    pd.testing.assert_frame_equal(
        got.reset_index(drop=True), want.reset_index(drop=True), check_dtype=False
    )


def test_write_roundtrip_markers_exact_with_nan():
    df = _markers()
    back, text = _roundtrip(df)
    _same(back, df)
    assert np.isnan(back.loc[3, "x"])
    lines = text.split("\r\n")
    assert lines[0].startswith("Format Version,1.23,Take Name,")
    assert lines[1] == ""
    assert lines[2] == ",Type,Marker,Marker,Marker,Marker,Marker,Marker"
    assert lines[5] == ",,Position,Position,Position,Position,Position,Position"
    assert lines[6] == "Frame,Time (Seconds),X,Y,Z,X,Y,Z"
    assert lines[8].startswith("1,0.008333") and lines[8].endswith(",,,")


@SHARED_NAMES
def test_write_roundtrip_rigid_bodies_and_quality():
    df = _rigid()
    back, text = _roundtrip(df)
    _same(back, df)
    assert ",Type,Rigid Body,Rigid Body" in text
    assert ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position," in text
    assert "Mean Marker Error" in text and "Marker Quality" in text
    # the disambiguated key is written as its display name
    assert ",Name,hand,hand,hand,hand,hand,hand,hand,hand,hand:Marker1," in text
    assert back.attrs["rotation_type"] == "Quaternion"


@SHARED_NAMES
def test_write_euler_rotations():
    df = _rigid().drop(columns=["qx", "qy", "qz", "qw"])
    for c in ("rx", "ry", "rz"):
        df[c] = np.where(df["type"] == "Rigid Body", 45.0, np.nan)
    df.attrs["rotation_type"] = "ZYX"
    back, text = _roundtrip(df)
    _same(back, df)
    assert ",Rotation Type,ZYX," in text


@SHARED_NAMES
@pytest.mark.parametrize(
    "unit, name, scale", [("cm", "Centimeters", 100), ("mm", "Millimeters", 1000)]
)
def test_write_length_units(unit, name, scale):
    df = _rigid()
    back, text = _roundtrip(df, length_units=unit)
    assert f"Length Units,{name}" in text
    for c in ("x", "y", "z", "mean_marker_error", "qx", "marker_quality"):
        assert_allclose(back[c], df[c], rtol=1e-15, atol=0)
    data = text.split("\r\n")[7].split(",")
    assert data[6] == ""  # x of the rigid body is NaN at the first frame
    assert float(data[7]) == pytest.approx(df.loc[0, "y"] * scale)


def test_write_decimals_like_motive():
    df = _markers()
    back, text = _roundtrip(df, decimals=6)
    assert text.split("\r\n")[7].split(",")[2] == f"{df.loc[0, 'x']:.6f}"
    assert_allclose(back["x"], df["x"], atol=5e-7)


def test_write_attrs_take_name_and_start_time():
    df = _markers()
    df.attrs.update(
        fs=200.0,
        take_name="session 3",
        capture_start_time=pd.Timestamp("2024-05-01 15:04:05.678"),
    )
    buf = io.StringIO()
    write_motive(df, buf)
    back = read_motive(io.StringIO(buf.getvalue()))
    assert back.attrs["fs"] == 200.0
    assert back.attrs["take_name"] == "session 3"
    assert back.attrs["capture_start_time"] == pd.Timestamp("2024-05-01 15:04:05.678")
    assert "2024-05-01 03.04.05.678 PM" in buf.getvalue()


def test_write_frame_jumps_kept():
    df = _markers(n_frames=4)
    df["frame"] = np.repeat([0, 1, 7, 8], 2)
    buf = io.StringIO()
    write_motive(df, buf, fs=120)
    with pytest.warns(UserWarning, match="jump 1 time"):
        back = read_motive(io.StringIO(buf.getvalue()))
    assert_array_equal(back["frame"], df["frame"])


def test_write_timecode_roundtrip():
    df = _markers(n_frames=3)
    df["timecode"] = np.repeat(["01:00:00:00", "01:00:00:01", "01:00:00:02"], 2)
    back, text = _roundtrip(df)
    assert "Frame,Time (Seconds),TimeCode,X" in text
    assert back["timecode"].tolist() == df["timecode"].tolist()


def test_write_session_one_file_per_trial(tmp_path):
    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    paths = write_motive(markers, tmp_path / "session_{trial}.csv")
    assert [p.name for p in map(type(tmp_path), paths)] == [
        f"session_{t}.csv" for t in pd.unique(markers["trial"])
    ]
    back = read_motive(paths, trial=list(pd.unique(markers["trial"])))
    _same(back, markers)
    assert back.attrs["fs"] == markers.attrs["fs"]


def test_write_one_trial_fills_the_trial_pattern_too(tmp_path):
    # It wrote a file named "task_{trial}.csv" when the frame held one trial.
    markers, _ = make_sewing_session(n_tasks=1, random_state=0)
    (path,) = write_motive(markers, tmp_path / "task_{trial}.csv")
    assert Path(path).name == f"task_{markers['trial'].iloc[0]}.csv"
    assert [p.name for p in tmp_path.iterdir()] == [Path(path).name]
    _same(read_motive(path, trial=markers["trial"].iloc[0]), markers)


def test_write_session_trial_selection(tmp_path):
    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    trial = pd.unique(markers["trial"])[1]
    (path,) = write_motive(markers, tmp_path / "one.csv", trial=trial)
    back = read_motive(path, trial=trial)
    _same(back, markers[markers["trial"] == trial])


def test_write_several_trials_need_a_choice(tmp_path):
    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    with pytest.raises(ValueError, match=r"holds 2 trials .*\{trial\}"):
        write_motive(markers, tmp_path / "one.csv")
    with pytest.raises(ValueError, match="trial=99 is not in df"):
        write_motive(markers, tmp_path / "one.csv", trial=99)


def test_write_rejects_missing_or_duplicate_rows():
    df = _markers()
    with pytest.raises(ValueError, match=r"\['z'\] are missing"):
        write_motive(df.drop(columns="z"), io.StringIO())
    with pytest.raises(ValueError, match="has more than one row at frame 0"):
        write_motive(pd.concat([df, df.iloc[:1]]), io.StringIO(), fs=120)
    with pytest.raises(ValueError, match="has no row at frame 4"):
        write_motive(df.iloc[:-1], io.StringIO(), fs=120)


def test_write_rejects_bad_options():
    df = _rigid()
    with pytest.raises(ValueError, match="length_units must be one of"):
        write_motive(df, io.StringIO(), length_units="in")
    df["rx"] = 0.0
    with pytest.raises(ValueError, match="both quaternion"):
        write_motive(df, io.StringIO())
    with pytest.raises(TypeError, match="pandas DataFrame"):
        write_motive(df.to_numpy(), io.StringIO())


def test_write_infers_fs_from_time():
    df = _markers()
    buf = io.StringIO()
    write_motive(df, buf)
    assert read_motive(io.StringIO(buf.getvalue())).attrs["fs"] == pytest.approx(120.0)


LOCAL = Path(__file__).parents[1] / "data" / "motive"


@pytest.mark.parametrize("unit", ["m", "cm"])
def test_write_real_export_reads_back(unit):
    path = LOCAL / "rbm_v1.22_euler_240to60hz_resaved.csv"
    df = read_motive(path, length_units="cm")
    buf = io.StringIO()
    write_motive(df, buf, length_units=unit)
    back = read_motive(io.StringIO(buf.getvalue()))
    assert back.attrs["fs"] == 60.0 and back.attrs["n_frames"] == 227
    assert back.attrs["capture_frame_rate"] == 240.0
    assert back.attrs["total_frames_in_take"] == 904
    value_columns = ["x", "y", "z", "rx", "ry", "rz"]
    pd.testing.assert_frame_equal(
        back.drop(columns=value_columns), df.drop(columns=value_columns)
    )
    if unit == "m":
        pd.testing.assert_frame_equal(back, df)
    assert_allclose(back[value_columns], df[value_columns], rtol=1e-15)
