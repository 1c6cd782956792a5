"""Trials, to_trials' order, jumps and missing ids, labels back on the frame."""

import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.io import Trials, from_trials, labels_to_frame, read_motive, to_trials

SHARED = Path(__file__).parents[2].parent / "shared" / "data" / "motive"
JUMPY = SHARED / "pathviewr_v1.23_rigidbodies_100hz_m_from_frame72210.csv"


def _frame(frames, names=("a", "b"), trial=0, fs=100.0):
    frames = np.asarray(frames)
    n = len(frames) * len(names)
    df = pd.DataFrame(
        {
            "trial": trial,
            "frame": np.repeat(frames, len(names)),
            "time": np.repeat(frames / fs, len(names)),
            "marker": np.tile(list(names), len(frames)),
            "x": np.arange(n, dtype=float),
            "y": 0.0,
            "z": 0.0,
        }
    )
    df.attrs["fs"] = fs
    return df


def test_trials_carry_rate_ids_frames_through_slicing_and_pickle():
    X = Trials(
        [np.zeros((3, 2)), np.ones((2, 2))],
        fs=50,
        ids=["a", "b"],
        frames=[[0, 1, 2], [7, 8]],
    )
    part = X[1:]
    assert isinstance(part, Trials) and part.fs == 50.0
    assert part.ids.tolist() == ["b"]
    assert_array_equal(part.frames[0], [7, 8])
    back = pickle.loads(pickle.dumps(X))
    assert back.fs == 50.0 and back.ids.tolist() == ["a", "b"]
    assert isinstance(X[0], np.ndarray)
    assert "n_trials=2, fs=50.0" in repr(X)


def test_trials_reject_metadata_of_the_wrong_length():
    with pytest.raises(ValueError, match=r"ids must hold one value per trial \(1\)"):
        Trials([np.zeros((3, 1))], ids=[0, 1])
    with pytest.raises(ValueError, match=r"frames\[0\] has 2 values; trial 0 has 3"):
        Trials([np.zeros((3, 1))], frames=[[0, 1]])


def test_to_trials_carries_the_recording_rate_and_frames():
    X = to_trials(_frame([5, 6, 7]), channels=["x"])
    assert isinstance(X, Trials) and X.fs == 100.0
    assert_array_equal(X.frames[0], [5, 6, 7])
    assert X.ids.tolist() == [0]


def test_to_trials_rate_given_twice_must_agree():
    with pytest.raises(
        ValueError,
        match=r"fs=120.0 was given to to_trials, but df.attrs carries fs=100.0",
    ):
        to_trials(_frame([0, 1]), fs=120)
    assert to_trials(_frame([0, 1]), fs=100).fs == 100.0


def test_to_trials_sorts_rows_by_frame():
    df = _frame([0, 1, 2, 3])
    shuffled = df.sample(frac=1.0, random_state=0)
    assert_array_equal(to_trials(shuffled)[0], to_trials(df)[0])
    back = from_trials(to_trials(shuffled), like=shuffled)
    pd.testing.assert_frame_equal(back, shuffled)


def test_to_trials_rows_without_trial_are_an_error_not_dropped():
    df = pd.concat([_frame([0, 1]), _frame([0, 1]).drop(columns="trial")])
    with pytest.raises(ValueError, match=r"4 row\(s\) have no trial value \(NaN\)"):
        to_trials(df)


def test_to_trials_splits_at_jumps_and_warns_with_absent_frames():
    df = _frame([0, 1, 2, 10, 11])
    with pytest.warns(UserWarning, match=r"jump 1 time\(s\).*2 -> 10.*7 frame\(s\)"):
        X = to_trials(df)
    assert [len(t) for t in X] == [3, 2]
    assert X.ids.tolist() == [0, 0]
    assert_array_equal(X.frames[1], [10, 11])
    back = from_trials(X, like=df)
    pd.testing.assert_frame_equal(back, df)


def test_to_trials_jump_policies():
    df = _frame([0, 1, 2, 10, 11])
    assert [len(t) for t in to_trials(df, jumps="split")] == [3, 2]
    (padded,) = to_trials(df, jumps="pad")
    assert padded.shape == (12, 6)
    assert np.isnan(padded[3:10]).all() and not np.isnan(padded[10:]).any()
    with pytest.warns(UserWarning, match="joined across them"):
        (joined,) = to_trials(df, jumps="join")
    assert joined.shape == (5, 6)
    with pytest.raises(ValueError, match=r"Trial 0 jumps from frame 2 to 10"):
        to_trials(df, jumps="raise")
    with pytest.raises(ValueError, match=r"jumps must be one of"):
        to_trials(df, jumps="skip")
    pd.testing.assert_frame_equal(from_trials([padded], like=df, jumps="pad"), df)


def test_to_trials_decimated_export_steps_are_not_jumps():
    # An export at a quarter of the capture rate numbers its frames 0, 4, 8...
    X = to_trials(_frame([0, 4, 8, 12, 20]), jumps="split")
    assert [len(t) for t in X] == [4, 1]


def test_to_trials_splits_the_real_jumpy_export():
    if not JUMPY.exists():
        pytest.skip("../shared/data is not beside the repository")
    df = read_motive(JUMPY)  # warns about its own jumps
    with pytest.warns(UserWarning, match=r"jump 4 time\(s\).*72838 -> 76400"):
        X = to_trials(df, names=["device02"])
    assert len(X) == 5 and sum(len(t) for t in X) == df["frame"].nunique()
    assert X.fs == 100.0
    for frames in X.frames:
        assert (np.diff(frames) == 1).all()


def test_labels_to_frame_new_and_like():
    df = _frame([5, 6, 7, 20, 21])
    X = to_trials(df, jumps="split")
    labels = [np.array([0, 0, 1]), np.array([2, 2])]
    table = labels_to_frame(labels, X)
    assert table.columns.tolist() == ["trial", "frame", "time", "label"]
    assert_array_equal(table["frame"], [5, 6, 7, 20, 21])
    assert_allclose(table["time"], [0.05, 0.06, 0.07, 0.2, 0.21])
    on = labels_to_frame(labels, X, like=df, name="motion")
    assert on.index.equals(df.index) and on.attrs == df.attrs
    assert on["motion"].tolist() == [0, 0, 0, 0, 1, 1, 2, 2, 2, 2]


def test_labels_to_frame_checks_lengths():
    X = to_trials(_frame([0, 1, 2]))
    with pytest.raises(ValueError, match=r"labels of trial 0 hold 2 value\(s\)"):
        labels_to_frame([np.zeros(2)], X)
    with pytest.raises(ValueError, match=r"labels hold 2 trial\(s\); trials hold 1"):
        labels_to_frame([np.zeros(3), np.zeros(3)], X)
