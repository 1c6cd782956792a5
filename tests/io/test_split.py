"""Tests of split_trials."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_array_equal

from sksew.io import split_trials, to_trials


def marker_frame(n_frames=10, markers=("tip", "wrist"), fs=10.0):
    rng = np.random.default_rng(0)
    m = len(markers)
    frame = np.repeat(np.arange(n_frames), m) + 100
    xyz = rng.standard_normal((n_frames * m, 3))
    xyz[3] = np.nan  # occlusion
    return pd.DataFrame(
        {
            "trial": 0,
            "frame": frame,
            "time": (frame - 100) / fs,
            "marker": np.tile(list(markers), n_frames),
            "x": xyz[:, 0],
            "y": xyz[:, 1],
            "z": xyz[:, 2],
        },
        index=np.arange(n_frames * m) * 2,
    )


def force_frame(n=8):
    k = np.repeat(np.arange(n), 2)
    return pd.DataFrame(
        {
            "frame": k,
            "time": k / 100.0,
            "sensor": np.tile(["thumb", "index"], n),
            "fx": np.arange(2 * n, dtype=float),
            "fy": 0.0,
            "fz": 1.0,
        }
    )


def test_split_trials_at_times_assigns_half_open_intervals():
    df = marker_frame()
    out = split_trials(df, at_times=[0.3, 0.55])
    expected = np.repeat([0, 0, 0, 1, 1, 1, 2, 2, 2, 2], 2)
    assert_array_equal(out["trial"], expected)


def test_split_trials_keeps_rows_order_index_and_values():
    df = marker_frame()
    df.attrs = {"fs": 10.0}
    out = split_trials(df, at_frames=[104])
    pd.testing.assert_frame_equal(out.drop(columns="trial"), df.drop(columns="trial"))
    assert out.attrs == {"fs": 10.0}
    assert out["trial"].dtype == np.int64


def test_split_trials_at_frames_to_trials_lengths():
    trials = to_trials(split_trials(marker_frame(), at_frames=[102, 107]))
    assert [t.shape for t in trials] == [(2, 6), (5, 6), (3, 6)]
    assert np.isnan(trials[0][1, 3])


def test_split_trials_force_frame_without_trial_column():
    out = split_trials(force_frame(), at_times=0.04)
    assert list(out.columns)[0] == "trial"
    trials = to_trials(out)
    assert [t.shape for t in trials] == [(4, 6), (4, 6)]


def test_split_trials_by_column_runs():
    df = marker_frame(n_frames=6)
    df["task"] = np.repeat(["reach", "reach", "pull", "pull", "pull", "reach"], 2)
    out = split_trials(df, by="task")
    assert_array_equal(out["trial"], np.repeat([0, 0, 1, 1, 1, 2], 2))


def test_split_trials_by_column_nan_forms_a_run():
    df = force_frame(n=4)
    df["label"] = np.repeat([1.0, np.nan, np.nan, 2.0], 2)
    assert_array_equal(
        split_trials(df, by="label")["trial"], np.repeat([0, 1, 1, 2], 2)
    )


def test_split_trials_by_varying_within_frame_raises():
    df = force_frame(n=3)
    df["label"] = ["a", "b", "a", "a", "a", "a"]
    with pytest.raises(
        ValueError, match=r"one value per frame.*frame 0 holds 'a' and 'b'"
    ):
        split_trials(df, by="label")


def test_split_trials_empty_piece_raises():
    with pytest.raises(ValueError, match=r"trial 0 \(time in \[-inf, 0\)\) has no row"):
        split_trials(marker_frame(), at_times=[0.0, 0.5])


def test_split_trials_unsorted_cuts_raise():
    with pytest.raises(ValueError, match="strictly increasing; got"):
        split_trials(marker_frame(), at_frames=[105, 103])


def test_split_trials_needs_exactly_one_rule():
    with pytest.raises(ValueError, match=r"exactly one of .*got \['at_times', 'by'\]"):
        split_trials(marker_frame(), at_times=[0.1], by="marker")
    with pytest.raises(ValueError, match="got none"):
        split_trials(marker_frame())


def test_split_trials_several_trials_raises():
    df = marker_frame()
    df.loc[df.index[-1], "trial"] = 1
    with pytest.raises(ValueError, match="cuts one recording"):
        split_trials(df, at_times=[0.3])


def test_split_trials_missing_column_raises():
    with pytest.raises(ValueError, match="at_frames needs a 'frame' column"):
        split_trials(force_frame().drop(columns="frame"), at_frames=[2])
