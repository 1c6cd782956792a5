"""to_trials / from_trials on tidy frames, including every frame read_motive makes."""

import importlib.util
import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.io import from_trials, read_motive, to_trials

_spec = importlib.util.spec_from_file_location(
    "_motive_text", Path(__file__).with_name("_motive_text.py")
)
_mt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mt)
MARKER, RIGID_BODY, motive_text = _mt.MARKER, _mt.RIGID_BODY, _mt.motive_text

LOCAL = Path(__file__).parents[1] / "data" / "motive"
QUAT = ["x", "y", "z", "qx", "qy", "qz", "qw"]


def _tidy(n_frames=4, names=("a", "b"), n_trials=2):
    rng = np.random.default_rng(0)
    parts = []
    for t in range(n_trials):
        n = n_frames * len(names)
        parts.append(
            pd.DataFrame(
                {
                    "trial": t,
                    "frame": np.repeat(np.arange(n_frames), len(names)),
                    "time": np.repeat(np.arange(n_frames) / 120, len(names)),
                    "marker": np.tile(list(names), n_frames),
                    "x": rng.normal(size=n),
                    "y": rng.normal(size=n),
                    "z": rng.normal(size=n),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def _rigid_frame():
    rows = [
        [str(f), f"{f / 120:.6f}"]
        + [f"{0.1 * f:.1f}", "0.2", "0.3", "0.9", "10", "20", str(30 + f), "0.25"]
        + (["", "", ""] if f == 1 else ["1", "2", str(f)])
        for f in range(3)
    ]
    return read_motive(io.StringIO(motive_text(RIGID_BODY + MARKER, rows)))


def test_to_trials_layout_and_ids():
    df = _tidy()
    trials, ids = to_trials(df, return_ids=True)
    assert_array_equal(ids, [0, 1])
    assert trials[0].shape == (4, 6)
    first = df[(df["trial"] == 0) & (df["frame"] == 0)]
    assert_allclose(trials[0][0], first[["x", "y", "z"]].to_numpy().ravel())


def test_from_trials_like_roundtrip_exact():
    df = _tidy()
    df.loc[2, "y"] = np.nan
    back = from_trials(to_trials(df), like=df)
    pd.testing.assert_frame_equal(back, df)


def test_from_trials_without_like_builds_frame():
    out = from_trials([np.ones((2, 3))], names=["a"], fs=100.0)
    assert_allclose(out["time"], [0.0, 0.01])
    assert out.columns.tolist() == ["trial", "frame", "time", "marker", "x", "y", "z"]


def test_to_trials_rigid_body_rotation_channels_exact():
    df = _rigid_frame()
    (trial,) = to_trials(df, names=["hand"], channels=QUAT + ["mean_marker_error"])
    assert_allclose(trial[:, 3], [0.0, 0.1, 0.2])  # qx from the file
    assert_allclose(trial[:, 2], [0.03, 0.031, 0.032])  # z, mm -> m
    assert_allclose(trial[:, 6], 0.9)  # qw
    assert_allclose(trial[:, 7], 0.00025)


def test_to_trials_mixed_assets_keep_nan_and_order():
    df = _rigid_frame()
    (trial,) = to_trials(df)  # both assets, x, y, z each
    assert trial.shape == (3, 6)
    assert np.isnan(trial[1, 3:]).all()  # the marker is occluded in frame 1
    assert_allclose(trial[2, 3:], [0.001, 0.002, 0.002])


def test_from_trials_like_roundtrip_rigid_body_frame():
    df = _rigid_frame()
    channels = QUAT + ["mean_marker_error"]
    back = from_trials(to_trials(df, channels=channels), like=df, channels=channels)
    pd.testing.assert_frame_equal(back, df)


def test_to_trials_on_duplicate_display_names():
    columns = [("Rigid Body Marker", "Box:M1", "5", "Position", a) for a in "XYZ"] + [
        ("Marker", "Box:M1", "9", "Position", a) for a in "XYZ"
    ]
    text = motive_text(columns, [["0", "0", "1", "2", "3", "4", "5", "6"]])
    with pytest.warns(UserWarning):
        df = read_motive(io.StringIO(text))
    (trial,) = to_trials(df, names=["Box:M1 [Marker]"])
    assert_allclose(trial, [[0.004, 0.005, 0.006]])


def test_to_trials_on_several_files_with_jumps(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    rows = [[str(f), "0", "1", "2", "3"] for f in (0, 1, 4)]
    a.write_text(motive_text(MARKER, rows), newline="")
    b.write_text(motive_text(MARKER, rows[:2]), newline="")
    with pytest.warns(UserWarning, match=r"frame numbers jump 1 time\(s\)"):
        df = read_motive([a, b], trial=["x", "y"])
    trials, ids = to_trials(df, jumps="join", return_ids=True)
    assert ids.tolist() == ["x", "y"]
    assert [t.shape[0] for t in trials] == [3, 2]  # no frame dropped or invented
    back = from_trials(trials, like=df, jumps="join")
    pd.testing.assert_frame_equal(back, df)


def test_to_trials_on_real_euler_file():
    df = read_motive(LOCAL / "rbm_v1.22_euler_240to60hz_resaved.csv", length_units="cm")
    trials = to_trials(df, names=["RigidBody 01"], channels=["rx", "ry", "rz"])
    # line 8 of the file: 0,0,-5.911591,29.923708,2.317891
    assert_allclose(trials[0][0], [-5.911591, 29.923708, 2.317891])
    assert trials[0].shape == (227, 3)
    every = to_trials(df)
    assert every[0].shape == (227, 13 * 3)
    back = from_trials(every, like=df)
    pd.testing.assert_frame_equal(back, df)


def test_to_trials_rejects_missing_channel():
    df = _rigid_frame()
    with pytest.raises(ValueError, match=r"Channel column\(s\) \['rw'\]"):
        to_trials(df, channels=["rw"])


def test_to_trials_says_a_frame_without_rows_has_none(recwarn):
    # An export with a header only: it said the markers "are not in the frame;
    # it holds []", though the header names them.
    text = motive_text(MARKER, [], meta={"Total Exported Frames": "0"})
    df = read_motive(io.StringIO(text))
    assert len(df) == 0
    with pytest.raises(ValueError, match=r"have no rows: the frame has none at all"):
        to_trials(df, names=list(df["marker"].cat.categories))


def test_to_trials_names_the_fix_when_one_sensors_rows_end_early():
    # A two-sensor force log cut inside its last line: one sensor has a row
    # less, and the error said only that a row was missing.
    df = _tidy(n_frames=5, names=("thumb", "index"), n_trials=1)
    df = df.rename(columns={"marker": "sensor", "x": "fx", "y": "fy", "z": "fz"})
    cut = df.iloc[:-1]
    with pytest.raises(
        ValueError,
        match=r"sensor 'index' at frame 4; .* Its rows end at frame 3, 1 frame\(s\) "
        r"before the trial's last \(4\)\. For a recording cut short, pass "
        r"jumps='pad'",
    ):
        to_trials(cut)
    (padded,) = to_trials(cut, jumps="pad")
    assert_array_equal(padded[:4], to_trials(df)[0][:4])
    assert np.isnan(padded[4, 3:]).all() and not np.isnan(padded[4, :3]).any()


def test_to_trials_refuses_files_read_together_at_different_rates(tmp_path):
    # The rate was dropped without a word (Trials.fs None); the filters then
    # said to_trials keeps the recording's rate.
    paths = []
    for fs in (120, 100):
        rows = [[str(i), f"{i / fs:.6f}", "1", "2", "3"] for i in range(3)]
        meta = {"Export Frame Rate": f"{fs:.6f}", "Total Exported Frames": "3"}
        paths.append(tmp_path / f"take_{fs}.csv")
        paths[-1].write_text(motive_text(MARKER, rows, meta=meta))
    df = read_motive(paths)
    assert df.attrs["fs"] == [120.0, 100.0]
    with pytest.raises(ValueError, match=r"one rate per file, and they differ: \[120"):
        to_trials(df)
    assert to_trials(df[df["trial"] == 1], fs=100.0).fs == 100.0


def test_to_trials_says_a_trial_lacks_a_sensor_altogether():
    df = _tidy(n_frames=3, names=("thumb", "index"), n_trials=2)
    df = df.rename(columns={"marker": "sensor", "x": "fx", "y": "fy", "z": "fz"})
    df = df[(df["trial"] == 0) | (df["sensor"] == "thumb")]
    with pytest.raises(
        ValueError,
        match=r"Trial 1 has no row for sensor 'index' at frame 0; .* The trial has no "
        r"row of it at all; select the sensors it holds\.$",
    ):
        to_trials(df)
