"""read_motive on every real export; expected values copied by hand from the files.

The values below were read off the files with ``sed``/``awk`` (line numbers are
1-based file lines), not produced by the reader.
"""

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.io import FormatError, read_motive

LOCAL = Path(__file__).parents[1] / "data" / "motive"
SHARED = Path(__file__).parents[2].parent / "shared" / "data" / "motive"


def _real(name):
    for folder in (LOCAL, SHARED):
        if (folder / name).exists():
            return folder / name
    pytest.skip(f"{name} is not in tests/data/motive/ and {SHARED} is missing")


def _row(df, frame, marker):
    hit = df[(df["frame"] == frame) & (df["marker"] == marker)]
    assert len(hit) == 1
    return hit.iloc[0]


def test_header_only_export_gives_empty_frame_and_counts_frames():
    path = _real("ha5dzs_v1.23_motive3_no_assets_header_only.csv")
    with pytest.warns(UserWarning, match="no assets.*1353 frames") as caught:
        df = read_motive(path)
    # Times rounded to 1 ms (Motive 3) that keep to 360 Hz: no rate warning.
    assert not [w for w in caught if "frame rate" in str(w.message)]
    assert len(df) == 0
    assert {"trial", "frame", "time", "marker", "x", "y", "z"} <= set(df.columns)
    assert df.attrs["n_frames"] == 1353
    assert df.attrs["fs"] == 360.0
    assert df.attrs["capture_start_frame"] == 78593
    assert df.attrs["length_units"] == "Millimeters"
    # "2023-11-28 10.27.58.765 DU." (DU. = Hungarian PM)
    assert df.attrs["capture_start_time"] == pd.Timestamp("2023-11-28 22:27:58.765")


def test_unlabeled_360hz_mm_values_and_occlusion():
    path = _real("ha5dzs_v1.23_motive3_unlabeled_360hz_mm.csv")
    with warnings.catch_warnings():
        # Its times are rounded to 1 ms (steps of 2 or 3 ms) but keep to 360 Hz:
        # no warning that they disagree with the frame rate.
        warnings.simplefilter("error")
        df = read_motive(path)
    names = [f"Unlabeled {i}" for i in range(1036, 1054)]
    assert list(df["marker"].cat.categories) == names
    assert len(df) == 1353 * 18
    assert df["frame"].iloc[-1] == 1352
    # line 8: 0,0.000000,2659.741943,-830.793884,-2862.191650,... ends ",,,"
    first = _row(df, 0, "Unlabeled 1036")
    assert_allclose(
        first[["x", "y", "z"]].astype(float), [2.659741943, -0.830793884, -2.86219165]
    )
    assert first["id"] == "1A2A8F984BAAD11EE"
    assert _row(df, 0, "Unlabeled 1053")[["x", "y", "z"]].isna().all()
    # line 100: 92,0.256000,2659.745361,...
    row = _row(df, 92, "Unlabeled 1036")
    assert_allclose([row["time"], row["x"]], [0.256, 2.659745361])
    assert df.attrs["take_notes"] == ""


def test_25_rigid_bodies_resaved_quaternion_and_empty_rows():
    path = _real("pathviewr_v1.23_25rigidbodies_resaved_trunc.csv")
    df = read_motive(path)
    bodies = (
        "dowel01 dowel02 dowel07 dowel10 dowel06 perch1 perch2 bird01 bird10 bird05 "
        "bird06 bird02 dowel15 dowel05 dowel14 dowel03 dowel04 dowel13 dowel09 "
        "dowel11 dowel08 dowel16 dowel12 dowel17 dowel18"
    ).split()
    assert list(df["marker"].cat.categories) == bodies
    assert set(df["type"]) == {"Rigid Body"}
    assert df.attrs["n_frames"] == 100
    assert len(df) == 100 * 25
    assert df.attrs["fs"] == 100.0  # "Capture Frame Rate,100" (re-saved)
    assert df.attrs["total_frames_in_take"] == 184487
    # 73 data rows hold only frame and time.
    values = df[["x", "y", "z", "qx", "qy", "qz", "qw", "mean_marker_error"]]
    all_empty = values.isna().all(axis=1).groupby(df["frame"]).all()
    assert all_empty.sum() == 73
    # last line: 99,0.99,-0.048724,0.995355,0.013991,-0.081841,0.352839,0.19386,
    # 1.504896,0.000139,-0.055087,...
    row = _row(df, 99, "dowel01")
    assert_allclose(
        row[["qx", "qy", "qz", "qw", "x", "y", "z", "mean_marker_error"]].astype(float),
        [
            -0.048724,
            0.995355,
            0.013991,
            -0.081841,
            0.352839,
            0.19386,
            1.504896,
            0.000139,
        ],
    )
    assert row["time"] == 0.99
    assert _row(df, 99, "dowel02")["qx"] == -0.055087


def test_labeled_markers_30hz_mm():
    path = _real("pathviewr_v1.23_labeled_markers_30hz_mm.csv")
    df = read_motive(path)
    subject = "Ard_her_20-317L_4jt7wing:"
    parts = (
        "cmc cmc_leading elbow humerus humerus_leading p10 p7 s1 s10 wrist "
        "wrist_leading"
    ).split()
    assert list(df["marker"].cat.categories) == [subject + p for p in parts]
    assert df.attrs["n_frames"] == 2032
    assert df.attrs["take_name"] == "2020-03-07_Ard_her_20-317L_4jts_6fthr_ROM_001"
    assert df.attrs["capture_start_time"] == pd.Timestamp("2020-03-17 12:49:24.387")
    # line 8: 0,0.000000,107.554214,208.315002,-3.679659,...
    assert_allclose(
        _row(df, 0, subject + "cmc")[["x", "y", "z"]].astype(float),
        [0.107554214, 0.208315002, -0.003679659],
    )
    # line 1008, cells 30-32 (the wrist):
    # 1000,33.333333,...,121.668121,308.812286,90.996536
    row = _row(df, 1000, subject + "wrist")
    assert_allclose(
        row[["time", "x", "y", "z"]].astype(float),
        [33.333333, 0.121668121, 0.308812286, 0.090996536],
    )


def test_rigid_bodies_from_frame_72210_keep_jumps():
    path = _real("pathviewr_v1.23_rigidbodies_100hz_m_from_frame72210.csv")
    with pytest.warns(UserWarning, match="jump 4 time"):
        df = read_motive(path)
    assert list(df["marker"].cat.categories) == ["device02", "device03", "device05"]
    frames = df["frame"].unique()
    assert len(frames) == 934
    assert frames[0] == 72210 and frames[-1] == 105100
    # lines 636-637: 72838 -> 76400
    at = np.flatnonzero(frames == 72838)[0]
    assert frames[at + 1] == 76400
    # line 8: 72210,722.1,0.134648,-0.97705,-0.111668,0.121543,0.142319,0.160392,
    # 2.000101,0.000113
    row = _row(df, 72210, "device02")
    assert_allclose(
        row[["time", "qx", "qy", "qz", "qw", "x", "y", "z", "mean_marker_error"]]
        .astype(float),
        [722.1, 0.134648, -0.97705, -0.111668, 0.121543, 0.142319, 0.160392, 2.000101,
         0.000113],
    )  # fmt: skip
    # last line: device03's Mean Marker Error is "0"
    assert _row(df, 105100, "device03")["mean_marker_error"] == 0.0
    assert df.attrs["capture_start_time"] == pd.Timestamp("2019-09-18 16:30:02.695")


def test_unlabeled_euler_file_mostly_occluded():
    path = _real("pathviewr_v1.23_unlabeled_eulerXYZ_100hz_m.csv")
    df = read_motive(path)
    assert list(df["marker"].cat.categories) == [
        f"Unlabeled {i}" for i in range(2379, 2384)
    ]
    assert list(df["id"].cat.categories) == [
        "C3500",
        "C3510",
        "C3530",
        "C3540",
        "C3550",
    ]
    assert df.attrs["n_frames"] == 826
    assert df.attrs["rotation_type"] == "XYZ"
    assert not {"rx", "qx"} & set(df.columns)  # no rigid bodies, no rotations
    # 861 non-empty value cells in the file
    assert df[["x", "y", "z"]].notna().to_numpy().sum() == 861
    # line 102: 94,0.940000,-0.053677,0.625315,1.035577
    assert _row(df, 93, "Unlabeled 2379")[["x", "y", "z"]].isna().all()
    assert_allclose(
        _row(df, 94, "Unlabeled 2379")[["x", "y", "z"]].astype(float),
        [-0.053677, 0.625315, 1.035577],
    )


def test_rbm_v122_needs_length_units():
    path = _real("rbm_v1.22_euler_240to60hz_resaved.csv")
    with pytest.raises(FormatError, match=r"line 1: .*Length Units.*length_units="):
        read_motive(path)


def test_rbm_v122_euler_export_rate_and_mixed_assets():
    path = _real("rbm_v1.22_euler_240to60hz_resaved.csv")
    df = read_motive(path, length_units="cm")
    markers = list(df["marker"].cat.categories)
    assert markers[:3] == ["RigidBody 01", "RigidBody 02", "RigidBody 01:Marker1"]
    assert markers[-1] == "Unlabeled 30390"
    assert len(markers) == 13
    assert df.groupby("type", observed=True)["marker"].nunique().to_dict() == {
        "Marker": 11,
        "Rigid Body": 2,
    }
    assert df.attrs["n_frames"] == 227
    assert (df.attrs["capture_frame_rate"], df.attrs["fs"]) == (240.0, 60.0)
    assert df.attrs["total_exported_frames"] == 227
    assert df.attrs["length_units"] is None and df.attrs["rotation_type"] is None
    # line 8: 0,0,-5.911591,29.923708,2.317891,-10.650912,155.687256,-27.749178
    row = _row(df, 0, "RigidBody 01")
    assert_allclose(
        row[["rx", "ry", "rz", "x", "y", "z"]].astype(float),
        [-5.911591, 29.923708, 2.317891, -0.10650912, 1.55687256, -0.27749178],
    )
    # line 9: time 0.016667 (export at 60 Hz)
    assert _row(df, 1, "RigidBody 01")["time"] == 0.016667
    assert _row(df, 0, "RigidBody 01:Marker1")[["rx", "ry", "rz"]].isna().all()
    # the last marker's cells 45-47 are empty on line 8; filled on 54 lines
    assert _row(df, 0, "Unlabeled 30390")[["x", "y", "z"]].isna().all()
    seen = df.loc[df["marker"] == "Unlabeled 30390", "x"].notna().sum()
    assert seen == 54


def test_all_real_files_read_as_trials_with_frame_counts():
    names = {
        "pathviewr_v1.23_unlabeled_eulerXYZ_100hz_m.csv": 826,
        "pathviewr_v1.23_25rigidbodies_resaved_trunc.csv": 100,
    }
    paths = [_real(n) for n in names]
    df = read_motive(paths, trial=["euler", "bodies"])
    assert_array_equal(
        df.groupby("trial", observed=True, sort=False)["frame"].nunique(),
        list(names.values()),
    )
    assert df.attrs["n_frames"] == list(names.values())
    assert df.attrs["format_version"] == "1.23"
