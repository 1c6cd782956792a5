"""Tests of the C3D reader and writer (through ezc3d)."""

import importlib.util
import io
import sys

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.datasets import make_sewing_session
from sksew.io import FormatError, from_trials, read_c3d, to_trials, write_c3d

requires_ezc3d = pytest.mark.skipif(
    importlib.util.find_spec("ezc3d") is None,
    reason="ezc3d is not installed (pip install sksew[c3d])",
)


@pytest.fixture(scope="module")
def session():
    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    return markers[markers["trial"] == 1].reset_index(drop=True)


@pytest.fixture(scope="module")
def session_file(session, tmp_path_factory):
    path = tmp_path_factory.mktemp("c3d") / "session.c3d"
    write_c3d(session, path)
    return path


def _raw_c3d(path, *, units="mm", residual=None, labels=("a", "b"), angles=None):
    """A C3D file made with ezc3d's own API (not write_c3d)."""
    import ezc3d

    c3d = ezc3d.c3d()
    n = 4
    points = np.ones((4, len(labels), n))
    points[:3] = np.arange(3 * len(labels) * n).reshape(3, len(labels), n) + 1.0
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    if units is not None:
        c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    if angles is not None:
        c3d.add_parameter("POINT", "ANGLES", list(angles))
    c3d["data"]["points"] = points
    if residual is not None:
        c3d["data"]["meta_points"] = {
            "residuals": residual[None],
            "camera_masks": np.zeros((7, len(labels), n), dtype=bool),
        }
    c3d.write(str(path))
    return points


@requires_ezc3d
def test_read_c3d_round_trip_simulated_session(session, session_file):
    back = read_c3d(session_file)
    assert list(back.columns) == ["trial", "frame", "time", "marker", "x", "y", "z"]
    assert_array_equal(back["frame"], session["frame"])
    assert_array_equal(back["marker"], session["marker"])
    assert_allclose(back["time"], session["time"], rtol=0, atol=1e-12)
    # float32 storage in mm: about 1e-7 m of rounding.
    assert_allclose(back[["x", "y", "z"]], session[["x", "y", "z"]], atol=1e-6)


@requires_ezc3d
def test_read_c3d_keeps_occlusions_as_nan_rows(session, session_file):
    back = read_c3d(session_file)
    assert len(back) == len(session)
    assert_array_equal(back["x"].isna(), session["x"].isna())
    assert session["x"].isna().any()


@requires_ezc3d
def test_read_c3d_attrs(session_file, session):
    attrs = read_c3d(session_file).attrs
    assert attrs["fs"] == 120.0 and attrs["length_units"] == "mm"
    assert attrs["n_frames"] == session["frame"].nunique()
    assert attrs["path"] == str(session_file)


@requires_ezc3d
def test_read_c3d_to_trials_shape(session_file, session):
    (trial,) = to_trials(read_c3d(session_file))
    assert trial.shape == (session["frame"].nunique(), 8 * 3)


@requires_ezc3d
def test_read_c3d_negative_residual_is_occlusion(tmp_path):
    residual = np.zeros((2, 4))
    residual[1, 2] = -1.0
    points = _raw_c3d(tmp_path / "r.c3d", residual=residual)
    df = read_c3d(tmp_path / "r.c3d", residuals=True)
    assert df[["x", "y", "z"]].iloc[5].isna().all()  # frame 2, marker b
    assert_allclose(df["x"].iloc[0], points[0, 0, 0] / 1000)
    assert np.isnan(df["residual"].iloc[5]) and df["residual"].iloc[0] == 0


@requires_ezc3d
@pytest.mark.parametrize(("units", "scale"), [("mm", 1e-3), ("cm", 1e-2), ("m", 1.0)])
def test_read_c3d_converts_units_to_metres(tmp_path, units, scale):
    points = _raw_c3d(tmp_path / "u.c3d", units=units)
    df = read_c3d(tmp_path / "u.c3d")
    assert_allclose(df["y"].to_numpy()[:2], points[1, :, 0] * scale)


@requires_ezc3d
def test_read_c3d_missing_units_asks_for_length_units(tmp_path):
    _raw_c3d(tmp_path / "n.c3d", units=None)
    with pytest.raises(
        ValueError, match="no POINT:UNITS parameter; pass length_units="
    ):
        read_c3d(tmp_path / "n.c3d")
    assert len(read_c3d(tmp_path / "n.c3d", length_units="m")) == 8


@requires_ezc3d
def test_read_c3d_leaves_out_model_outputs(tmp_path):
    _raw_c3d(
        tmp_path / "a.c3d", labels=("a", "b", "LKneeAngles"), angles=["LKneeAngles"]
    )
    assert pd.unique(read_c3d(tmp_path / "a.c3d")["marker"]).tolist() == ["a", "b"]
    assert read_c3d(tmp_path / "a.c3d", kind="all")["marker"].nunique() == 3


@requires_ezc3d
def test_read_c3d_names_selects_and_orders(session_file):
    df = read_c3d(session_file, names=["right_index", "left_wrist"])
    assert df["marker"].iloc[:2].tolist() == ["right_index", "left_wrist"]
    with pytest.raises(ValueError, match=r"names \['nose'\] are not points"):
        read_c3d(session_file, names=["nose"])


@requires_ezc3d
def test_read_c3d_binary_buffer_and_list(session_file):
    with open(session_file, "rb") as f:
        from_buffer = read_c3d(f)
    pd.testing.assert_frame_equal(
        from_buffer.drop(columns="trial"), read_c3d(session_file).drop(columns="trial")
    )
    both = read_c3d([session_file, session_file])
    assert both["trial"].unique().tolist() == [0, 1]


@requires_ezc3d
def test_write_c3d_keeps_first_frame(tmp_path, session):
    late = session.assign(frame=session["frame"] + 500)
    write_c3d(late, tmp_path / "late.c3d")
    df = read_c3d(tmp_path / "late.c3d")
    assert df["frame"].iloc[0] == 500 and df.attrs["first_frame"] == 500


@requires_ezc3d
def test_write_c3d_several_trials_raises(tmp_path):
    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    with pytest.raises(ValueError, match="holds one trial"):
        write_c3d(markers, tmp_path / "x.c3d")


@requires_ezc3d
def test_write_c3d_gap_in_frames_raises(tmp_path, session):
    with pytest.raises(ValueError, match="consecutive frames"):
        write_c3d(session[session["frame"] != 3], tmp_path / "g.c3d")


@requires_ezc3d
def test_read_c3d_empty_file_raises(tmp_path):
    (tmp_path / "e.c3d").write_bytes(b"")
    with pytest.raises(FormatError, match=r"e.c3d, byte 0: .*empty file"):
        read_c3d(tmp_path / "e.c3d")


@requires_ezc3d
def test_read_c3d_text_file_raises(tmp_path):
    (tmp_path / "t.c3d").write_text("Frame,Time\n1,0.0\n" * 50)
    with pytest.raises(FormatError, match=r"byte 1: expected a C3D file"):
        read_c3d(tmp_path / "t.c3d")


@requires_ezc3d
@pytest.mark.parametrize("keep", [0.1, 0.3, 0.6, 0.9])
def test_read_c3d_truncated_file_raises(session_file, keep):
    data = session_file.read_bytes()
    with pytest.raises(FormatError, match=r"\(truncated\?\)"):
        read_c3d(io.BytesIO(data[: int(len(data) * keep)]))


@requires_ezc3d
def test_read_c3d_bad_parameter_offset_raises(session_file):
    data = bytearray(session_file.read_bytes())
    start = (data[0] - 1) * 512
    # The first record is the POINT group: name length, id, name, then offset.
    off_pos = start + 4 + 2 + abs(int(np.int8(data[start + 4])))
    data[off_pos : off_pos + 2] = b"\xff\x7f"
    with pytest.raises(FormatError, match="offset to the next parameter record"):
        read_c3d(io.BytesIO(bytes(data)))


@requires_ezc3d
def test_read_c3d_bad_dimension_count_raises(session_file):
    data = bytearray(session_file.read_bytes())
    start = (data[0] - 1) * 512
    pos = bytes(data).index(b"USED", start)
    data[pos + 4 + 3] = 200  # n_dims of POINT:USED
    with pytest.raises(FormatError, match="at most 7 dimensions"):
        read_c3d(io.BytesIO(bytes(data)))


def test_read_c3d_without_ezc3d_raises(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ezc3d", None)
    with pytest.raises(ImportError, match=r"pip install sksew\[c3d\]"):
        read_c3d(tmp_path / "any.c3d")


@requires_ezc3d
def test_to_trials_from_trials_exact_on_c3d_frame(session_file):
    df = read_c3d(session_file, residuals=True)
    pd.testing.assert_frame_equal(from_trials(to_trials(df), like=df), df)
