"""read_motive on hand-written exports: every layout variant real files show."""

import importlib.util
import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.io import FormatError, read_motive

_spec = importlib.util.spec_from_file_location(
    "_motive_text", Path(__file__).with_name("_motive_text.py")
)
_mt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mt)
MARKER, RIGID_BODY, motive_text = _mt.MARKER, _mt.RIGID_BODY, _mt.motive_text

ROWS = [
    ["0", "0.000000", "1.0", "2.0", "3.0"],
    ["1", "0.008333", "", "", ""],
    ["2", "0.016667", "4.5", "-5.5", "6.25"],
]


def _read(text, **kwargs):
    return read_motive(io.StringIO(text), **kwargs)


def test_read_marker_converts_mm_to_metres_and_keeps_occlusion():
    df = _read(motive_text(MARKER, ROWS))
    assert list(df.columns[:6]) == ["trial", "frame", "time", "marker", "type", "id"]
    assert_array_equal(df["frame"], [0, 1, 2])
    assert_allclose(df["x"], [0.001, np.nan, 0.0045])
    assert_allclose(df["z"], [0.003, np.nan, 0.00625])
    assert df["marker"].tolist() == ["hand:tip"] * 3
    assert df["type"].tolist() == ["Marker"] * 3
    assert df["id"].tolist() == ["1"] * 3
    assert (df["trial"] == 0).all()


@pytest.mark.parametrize(
    "unit, factor",
    [
        ("Meters", 1.0),
        ("Centimeters", 0.01),
        ("Millimeters", 0.001),
        ("Inches", 0.0254),
        ("Feet", 0.3048),
    ],
)
def test_read_length_units_each_unit(unit, factor):
    df = _read(motive_text(MARKER, ROWS, meta={"Length Units": unit}))
    assert_allclose(df["y"], np.array([2.0, np.nan, -5.5]) * factor)
    assert df.attrs["length_units"] == unit


def test_read_missing_length_units_asks_for_argument():
    text = motive_text(MARKER, ROWS, meta={"Length Units": None})
    with pytest.raises(FormatError, match=r"<buffer>, line 1: .*length_units='m'"):
        _read(text)
    assert_allclose(_read(text, length_units="cm")["x"], [0.01, np.nan, 0.045])


def test_read_length_units_argument_must_agree_with_file():
    with pytest.raises(ValueError, match="says 'Length Units,Millimeters'"):
        _read(motive_text(MARKER, ROWS), length_units="m")
    with pytest.raises(ValueError, match="length_units must be one of"):
        _read(motive_text(MARKER, ROWS), length_units="yard")


def test_read_version_121_unlabelled_rows_and_frame_time():
    text = motive_text(
        MARKER,
        ROWS,
        meta={"Format Version": "1.21"},
        labels=False,
        lead=("Frame", "Time"),
    )
    assert "\r\n,,Marker" in text
    df = _read(text)
    assert df.attrs["format_version"] == "1.21"
    assert_allclose(df["x"], [0.001, np.nan, 0.0045])


def test_read_version_124_parent_row_and_quality_columns():
    columns = (
        [("Rigid Body", "hand", "7", "Rotation", a) for a in "XYZW"]
        + [("Rigid Body", "hand", "7", "Position", a) for a in "XYZ"]
        + [("Rigid Body", "hand", "7", "Error Per Marker", "")]
        + [("Rigid Body Marker", "hand:Marker1", "8", "Position", a) for a in "XYZ"]
        + [("Rigid Body Marker", "hand:Marker1", "8", "Marker Quality", "")]
        + MARKER
    )
    parent = ["", "", "", "", "", "", "", "", "hand", "hand", "hand", "hand"] + [""] * 3
    rows = [
        ["10", "0.0"] + "0.1 0.2 0.3 0.9 10 20 30 0.5 11 21 31 0.75 1 2 3".split(),
        ["11", "0.008333"] + [""] * 15,
    ]
    text = motive_text(columns, rows, meta={"Format Version": "1.24"}, parent=parent)
    df = _read(text)
    assert df["marker"].tolist()[:3] == ["hand", "hand:Marker1", "hand:tip"]
    assert df["type"].tolist()[:3] == ["Rigid Body", "Rigid Body Marker", "Marker"]
    first = df[df["frame"] == 10].set_index("marker")
    assert_allclose(
        first.loc["hand", ["qx", "qy", "qz", "qw"]].astype(float), [0.1, 0.2, 0.3, 0.9]
    )
    assert_allclose(
        first.loc["hand", ["x", "error_per_marker"]].astype(float), [0.01, 0.0005]
    )
    assert first.loc["hand:Marker1", "marker_quality"] == 0.75  # no unit
    assert np.isnan(first.loc["hand:tip", "marker_quality"])
    assert np.isnan(first.loc["hand:Marker1", "qw"])
    assert (
        df[df["frame"] == 11]
        .drop(columns=["trial", "frame", "time", "marker", "type", "id"])
        .isna()
        .all()
        .all()
    )
    assert df.attrs["parent"] == {"hand": "", "hand:Marker1": "hand", "hand:tip": ""}


def test_read_rigid_body_mean_marker_error_in_metres():
    rows = [["0", "0.0"] + "0 0 0 1 100 200 300 0.25".split()]
    df = _read(motive_text(RIGID_BODY, rows))
    assert_allclose(
        df.loc[0, ["x", "y", "z", "qw", "mean_marker_error"]].astype(float),
        [0.1, 0.2, 0.3, 1.0, 0.00025],
    )


def test_read_timecode_column():
    rows = [[r[0], r[1], f"00:00:00:{i:02d}"] + r[2:] for i, r in enumerate(ROWS)]
    text = motive_text(MARKER, rows, lead=("Frame", "Time (Seconds)", "TimeCode"))
    df = _read(text)
    assert df["timecode"].tolist() == ["00:00:00:00", "00:00:00:01", "00:00:00:02"]
    assert_allclose(df["x"], [0.001, np.nan, 0.0045])


@pytest.mark.parametrize("order", ["XYZ", "ZYX"])
def test_read_euler_rotation_columns_in_degrees(order):
    columns = [("Rigid Body", "rb", "1", "Rotation", a) for a in "XYZ"] + [
        ("Rigid Body", "rb", "1", "Position", a) for a in "XYZ"
    ]
    rows = [["0", "0.0", "90", "-45", "10", "1", "2", "3"]]
    df = _read(motive_text(columns, rows, meta={"Rotation Type": order}))
    assert_allclose(df.loc[0, ["rx", "ry", "rz"]].astype(float), [90, -45, 10])
    assert "qw" not in df
    assert df.attrs["rotation_type"] == order


def test_read_rotation_columns_win_over_rotation_type_key():
    columns = [("Rigid Body", "rb", "1", "Rotation", a) for a in "XYZ"]
    with pytest.warns(UserWarning, match="disagrees with the Rotation columns"):
        df = _read(motive_text(columns, [["0", "0", "1", "2", "3"]]))
    assert_allclose(df.loc[0, ["rx", "ry", "rz"]].astype(float), [1, 2, 3])


def test_read_rotation_needs_xyz_or_xyzw():
    columns = [("Rigid Body", "rb", "1", "Rotation", a) for a in "XY"]
    with pytest.raises(
        FormatError, match=r"line 7: expected Rotation columns X, Y, Z, W"
    ):
        _read(motive_text(columns, [["0", "0", "1", "2"]]))


def test_read_duplicate_display_names_across_types_stay_distinct():
    columns = [
        ("Rigid Body Marker", "Box:Marker1", "5", "Position", a) for a in "XYZ"
    ] + [("Marker", "Box:Marker1", "9", "Position", a) for a in "XYZ"]
    rows = [["0", "0.0", "1", "2", "3", "4", "5", "6"]]
    with pytest.warns(UserWarning, match="display name"):
        df = _read(motive_text(columns, rows, meta={"Length Units": "Meters"}))
    assert df["marker"].tolist() == [
        "Box:Marker1 [Rigid Body Marker]",
        "Box:Marker1 [Marker]",
    ]
    assert_allclose(df["x"], [1, 4])
    with pytest.warns(UserWarning):
        both = _read(
            motive_text(columns, rows, meta={"Length Units": "Meters"}),
            names="Box:Marker1",
        )
    assert len(both) == 2


def test_read_duplicate_names_same_type_use_id():
    columns = [("Marker", "m", "5", "Position", a) for a in "XYZ"] + [
        ("Marker", "m", "9", "Position", a) for a in "XYZ"
    ]
    with pytest.warns(UserWarning, match="display name"):
        df = _read(motive_text(columns, [["0", "0"] + ["1"] * 6]))
    assert df["marker"].tolist() == ["m [Marker 5]", "m [Marker 9]"]


@pytest.mark.parametrize(
    "text, expected",
    [
        ("2020-02-20 10.36.04.679 PM", "2020-02-20 22:36:04.679"),
        ("2020-02-20 12.36.04.679 AM", "2020-02-20 00:36:04.679"),
        ("2020-02-20 12.36.04.679 PM", "2020-02-20 12:36:04.679"),
        ("2023-11-28 10.27.58.765 DU.", "2023-11-28 22:27:58.765"),
        ("2020-02-20 04.30.02.695 下午", "2020-02-20 16:30:02.695"),
        ("2020-02-20 09.30.02.695 午前", "2020-02-20 09:30:02.695"),
        ("2020-02-20 09.30.02.695 午後", "2020-02-20 21:30:02.695"),
        ("2020-02-20 09.30.02.695 P.M.", "2020-02-20 21:30:02.695"),
        ("2020-02-20 21.30.02.695 ", "2020-02-20 21:30:02.695"),
        ("2020-02-20 21.30.02.695", "2020-02-20 21:30:02.695"),
    ],
)
def test_read_capture_start_time_locale_suffixes(text, expected):
    df = _read(motive_text(MARKER, ROWS, meta={"Capture Start Time": text}))
    assert df.attrs["capture_start_time"] == pd.Timestamp(expected)


@pytest.mark.parametrize("text", ["2020-02-20 10.36.04.679 nachmittag?", "yesterday"])
def test_read_capture_start_time_unreadable_kept_as_text(text):
    with pytest.warns(UserWarning, match="Capture Start Time"):
        df = _read(motive_text(MARKER, ROWS, meta={"Capture Start Time": text}))
    assert df.attrs["capture_start_time"] == text.strip()


def test_read_empty_capture_start_time_is_none():
    df = _read(motive_text(MARKER, ROWS, meta={"Capture Start Time": ""}))
    assert df.attrs["capture_start_time"] is None


def test_read_export_rate_differs_from_capture_rate():
    meta = {"Capture Frame Rate": "240.000000", "Export Frame Rate": "60.000000"}
    rows = [["0", "0.000000", "1", "1", "1"], ["1", "0.016667", "2", "2", "2"]]
    df = _read(motive_text(MARKER, rows, meta=meta))
    assert df.attrs["fs"] == 60.0 and df.attrs["capture_frame_rate"] == 240.0
    assert_allclose(df["time"], [0.0, 0.016667])


def test_read_frames_starting_late_are_kept_without_warning(recwarn):
    rows = [[str(500 + i), str(i / 120)] + ["1", "2", "3"] for i in range(3)]
    df = _read(motive_text(MARKER, rows))
    assert_array_equal(df["frame"], [500, 501, 502])
    assert not [w for w in recwarn if "jump" in str(w.message)]


def test_read_frame_jumps_warn_with_count():
    rows = [[f, "0"] + ["1", "2", "3"] for f in ["0", "1", "5", "6", "9"]]
    with pytest.warns(UserWarning, match=r"jump 2 time\(s\) \(5 frame numbers absent"):
        df = _read(motive_text(MARKER, rows))
    assert_array_equal(df["frame"], [0, 1, 5, 6, 9])


def test_read_resaved_file_trailing_cells_and_rows():
    text = motive_text(MARKER, ROWS, meta={"Capture Frame Rate": "120"})
    lines = text.split("\r\n")
    lines[0] += ",,,,"
    lines[1] = ",,,,"
    text = "\r\n".join(lines) + ",,,,\r\n,,,,\r\n\r\n"
    df = _read(text)
    assert df.attrs["n_frames"] == 3
    assert df.attrs["capture_frame_rate"] == 120.0


def test_read_excel_padded_columns_are_ignored():
    text = motive_text(MARKER, ROWS)
    lines = text.split("\r\n")
    padded = [line + ",,," if i >= 2 and line else line for i, line in enumerate(lines)]
    df = _read("\r\n".join(padded))
    assert df.columns.tolist() == [
        "trial",
        "frame",
        "time",
        "marker",
        "type",
        "id",
        "x",
        "y",
        "z",
    ]
    assert_allclose(df["x"], [0.001, np.nan, 0.0045])
    padded[8] += "7"
    with pytest.raises(FormatError, match="line 9: expected an empty cell in column 8"):
        _read("\r\n".join(padded))


def test_read_header_without_data_rows():
    df = _read(motive_text(RIGID_BODY + MARKER, []))
    assert len(df) == 0 and df.attrs["n_frames"] == 0
    assert {"qx", "mean_marker_error", "x"} <= set(df.columns)


def test_read_na_cells_count_as_empty():
    rows = [["0", "0", "NA", "NaN", "1"]]
    df = _read(motive_text(MARKER, rows))
    assert df[["x", "y"]].isna().all().all() and df.loc[0, "z"] == 0.001


def test_read_lf_line_ends_and_bytes_buffer():
    text = motive_text(MARKER, ROWS, newline="\n")
    df = read_motive(io.BytesIO(text.encode()))
    assert_allclose(df["x"], [0.001, np.nan, 0.0045])


def test_read_untested_version_warns():
    with pytest.warns(UserWarning, match="Format Version 1.25"):
        _read(motive_text(MARKER, ROWS, meta={"Format Version": "1.25"}))


def test_read_unknown_column_kind_kept_with_warning():
    columns = MARKER + [("Marker", "hand:tip", "1", "Residual", "")]
    rows = [["0", "0", "1", "2", "3", "0.5"]]
    with pytest.warns(UserWarning, match="unknown column kind 'Residual'"):
        df = _read(motive_text(columns, rows))
    assert df.loc[0, "residual"] == 0.5


def test_read_kind_and_names_select_assets():
    rows = [["0", "0.0"] + "0 0 0 1 100 200 300 0.25 1 2 3".split()]
    text = motive_text(RIGID_BODY + MARKER, rows)
    assert _read(text, kind="rigid body")["marker"].tolist() == ["hand"]
    markers = _read(text, kind=["Marker"])
    assert markers["marker"].tolist() == ["hand:tip"]
    assert "qx" not in markers and "mean_marker_error" not in markers
    assert _read(text, names=["hand:tip"])["marker"].tolist() == ["hand:tip"]
    with pytest.raises(
        ValueError, match=r"kind=\['Bone'\] .* holds \['Rigid Body', 'Marker'\]"
    ):
        _read(text, kind="Bone")
    with pytest.raises(ValueError, match=r"names=\['foot'\] are not assets"):
        _read(text, names="foot")


def test_read_list_of_paths_as_trials(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text(motive_text(MARKER, ROWS), newline="")
    other = [("Marker", "elbow", "3", "Position", c) for c in "XYZ"]
    b.write_text(
        motive_text(other, ROWS[:2], meta={"Export Frame Rate": "60"}), newline=""
    )
    df = read_motive([a, b])
    assert_array_equal(df["trial"], [0, 0, 0, 1, 1])
    assert df["marker"].tolist() == ["hand:tip"] * 3 + ["elbow"] * 2
    assert df.attrs["fs"] == [120.0, 60.0]
    assert df.attrs["take_name"] == "take"
    assert df.attrs["path"] == [str(a), str(b)]
    named = read_motive([str(a), str(b)], trial=["s1", "s2"])
    assert named["trial"].tolist() == ["s1"] * 3 + ["s2"] * 2
    with pytest.raises(ValueError, match="trial must be a list of 2 values"):
        read_motive([a, b], trial=[0])


def test_read_single_path_trial_id(tmp_path):
    path = tmp_path / "a.csv"
    path.write_text(motive_text(MARKER, ROWS), newline="")
    df = read_motive(path, trial=7)
    assert (df["trial"] == 7).all() and df.attrs["path"] == str(path)


def test_read_type_error_for_bad_argument():
    with pytest.raises(TypeError, match="path_or_buffer must be"):
        read_motive(42)
