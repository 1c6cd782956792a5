"""Tests of the simulated sewing session."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from sksew.datasets import SEWING_MARKERS, make_sewing_session
from sksew.io import from_trials, to_trials

FS = 120.0


@pytest.fixture(scope="module")
def session():
    return make_sewing_session(n_tasks=5, random_state=0)


@pytest.fixture(scope="module")
def clean():
    """A noiseless, occlusion-free session, for ground-truth checks."""
    return make_sewing_session(n_tasks=6, noise=0.0, occlusion_rate=0.0, random_state=1)


def test_markers_columns_and_dtypes(session):
    markers, _ = session
    assert list(markers.columns) == ["trial", "frame", "time", "marker", "x", "y", "z"]
    assert markers["trial"].dtype.kind == "i"
    assert markers["frame"].dtype.kind == "i"
    for col in ("time", "x", "y", "z"):
        assert markers[col].dtype == np.float64
    assert all(isinstance(m, str) for m in markers["marker"].unique())


def test_markers_attrs(session):
    markers, _ = session
    expected = {
        "fs": FS,
        "length_units": "m",
        "up_axis": "y",
        "source": "sksew.datasets.make_sewing_session",
    }
    assert expected.items() <= markers.attrs.items()


def test_markers_row_order_trial_frame_marker(session):
    markers, _ = session
    assert_array_equal(markers["trial"].unique(), np.arange(5))
    for _, trial in markers.groupby("trial"):
        n = len(trial) // 8
        assert_array_equal(trial["frame"], np.repeat(np.arange(n), 8))
        assert_array_equal(trial["marker"], np.tile(SEWING_MARKERS, n))
    assert markers["trial"].is_monotonic_increasing


def test_markers_time_is_frame_over_fs(session):
    markers, _ = session
    assert_allclose(markers["time"], markers["frame"] / FS)


def test_segments_schema_and_order(session):
    _, segments = session
    assert list(segments.columns) == ["trial", "start", "stop", "motion"]
    assert all(segments[c].dtype.kind == "i" for c in segments.columns)
    assert_array_equal(segments["motion"], np.tile([1, 2, 3], 5))
    assert_array_equal(segments["trial"], np.repeat(np.arange(5), 3))


def test_segments_cover_every_frame_contiguously(session):
    markers, segments = session
    n_frames = markers.groupby("trial")["frame"].max() + 1
    for trial, seg in segments.groupby("trial"):
        assert seg["start"].iloc[0] == 0
        assert_array_equal(seg["start"].iloc[1:], seg["stop"].iloc[:-1])
        assert seg["stop"].iloc[-1] == n_frames[trial]
        assert (seg["stop"] > seg["start"]).all()


def test_same_seed_gives_identical_session():
    m1, s1 = make_sewing_session(n_tasks=2, random_state=3)
    m2, s2 = make_sewing_session(n_tasks=2, random_state=3)
    pd.testing.assert_frame_equal(m1, m2)
    pd.testing.assert_frame_equal(s1, s2)


def test_random_state_instance_accepted():
    m1, _ = make_sewing_session(n_tasks=1, random_state=np.random.RandomState(4))
    m2, _ = make_sewing_session(n_tasks=1, random_state=4)
    pd.testing.assert_frame_equal(m1, m2)


def test_different_seeds_give_different_sessions():
    m1, _ = make_sewing_session(n_tasks=1, random_state=0)
    m2, _ = make_sewing_session(n_tasks=1, random_state=1)
    assert len(m1) != len(m2) or not np.allclose(m1["x"], m2["x"], equal_nan=True)


def test_hands_stop_at_motion_boundaries(clean):
    markers, segments = clean
    trials = to_trials(markers)  # all 8 markers
    for trial, seg in segments.groupby("trial"):
        pos = trials[trial]
        speed = (
            np.linalg.norm(np.diff(pos, axis=0).reshape(len(pos) - 1, 8, 3), axis=2)
            * FS
        )
        assert speed.max() > 0.4  # the reaches are real movements (m/s)
        for b in seg["start"].iloc[1:]:
            assert speed[b - 1 : b + 1].max() < 1e-3, (trial, b)


def test_motion_durations_in_documented_ranges(clean):
    _, segments = clean
    seconds = (segments["stop"] - segments["start"]) / FS
    # Motion 1: lead 0.1-0.3 + reach 0.8-1.5 + half a grasp pause 0.125-0.25.
    m1 = seconds[segments["motion"] == 1]
    assert ((m1 >= 1.0) & (m1 <= 2.1)).all()
    m3 = seconds[segments["motion"] == 3]
    assert ((m3 >= 1.5) & (m3 <= 3.3)).all()


def test_dominant_hand_reaches_storage_and_left_moves_less(clean):
    markers, segments = clean
    right, left = (
        to_trials(markers, names=["right_hand"]),
        to_trials(markers, names=["left_hand"]),
    )
    for r, lft in zip(right, left):
        r_path = np.linalg.norm(np.diff(r, axis=0), axis=1).sum()
        l_path = np.linalg.norm(np.diff(lft, axis=0), axis=1).sum()
        assert l_path < r_path
        reach = np.linalg.norm(r[:, [0, 2]] - r[0, [0, 2]], axis=1).max()
        assert 0.25 < reach < 0.55  # storage is 0.3-0.5 m to the side
        assert r[:, 0].max() > 0.35  # to the right (+X)


def test_motion3_is_nearly_still(clean):
    markers, segments = clean
    right = to_trials(markers, names=["right_hand"])
    for trial, seg in segments.groupby("trial"):
        start = seg["start"].iloc[2]
        part = right[trial][start:]
        extent = np.ptp(part, axis=0)
        assert extent.max() < 0.12
        assert extent.max() > 0.005


def test_hand_height_near_table(clean):
    markers, _ = clean
    hands = markers[markers["marker"].str.endswith("_hand")]
    assert 0.74 < hands["y"].min() and hands["y"].max() < 1.0


def test_fingertips_rigidly_attached(clean):
    markers, _ = clean
    hand, index = (
        to_trials(
            markers, names=["right_hand", "right_index"], channels=["x", "y", "z"]
        )[0]
        .reshape(-1, 2, 3)
        .transpose(1, 0, 2)
    )
    dist = np.linalg.norm(index - hand, axis=1)
    assert_allclose(dist, dist[0], rtol=1e-9)


def test_noise_level_matches_parameter():
    kw = dict(n_tasks=1, occlusion_rate=0.0, random_state=5)
    noisy, _ = make_sewing_session(noise=0.001, **kw)
    clean, _ = make_sewing_session(noise=0.0, **kw)
    diff = (noisy[["x", "y", "z"]] - clean[["x", "y", "z"]]).to_numpy()
    assert_allclose(diff.std(), 0.001, rtol=0.05)


def test_occlusion_fraction_near_rate():
    rate = 0.002
    markers, _ = make_sewing_session(n_tasks=20, occlusion_rate=rate, random_state=0)
    mean_gap = (3 + 0.2 * FS) / 2  # frames
    expected = 1 - np.exp(-rate * mean_gap)
    frac = markers["x"].isna().mean()
    assert 0.7 * expected < frac < 1.3 * expected


def test_occlusion_masks_all_three_coordinates(session):
    markers, _ = session
    nan = markers[["x", "y", "z"]].isna()
    assert nan.any(axis=None)
    assert (nan.all(axis=1) == nan.any(axis=1)).all()


def test_occlusion_gaps_are_contiguous_runs():
    markers, _ = make_sewing_session(n_tasks=3, occlusion_rate=0.01, random_state=2)
    trials = to_trials(markers, channels=["x"])
    for trial in trials:
        isnan = np.isnan(trial)
        edges = np.diff(isnan.astype(int), axis=0)
        run_starts = np.argwhere(edges == 1)
        assert len(run_starts) > 0
        # every gap lasts at least 3 frames (merged gaps only get longer)
        for frame, marker in run_starts:
            assert isnan[frame + 1 : frame + 4, marker].all() or frame + 4 > len(trial)


def test_zero_occlusion_rate_gives_no_nan():
    markers, _ = make_sewing_session(n_tasks=2, occlusion_rate=0.0, random_state=0)
    assert not markers[["x", "y", "z"]].isna().any(axis=None)


def test_fs_changes_frame_count_not_duration():
    m60, s60 = make_sewing_session(n_tasks=1, fs=60.0, random_state=0)
    m120, s120 = make_sewing_session(n_tasks=1, fs=120.0, random_state=0)
    assert m60.attrs["fs"] == 60.0
    assert abs(m60["time"].max() - m120["time"].max()) < 0.05


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"n_tasks": 0}, ValueError, r"'n_tasks' .* in the range \[1, inf\)\. Got 0"),
        ({"n_tasks": 2.0}, TypeError, r"'n_tasks' .* an int .* Got 2\.0 instead"),
        ({"n_tasks": True}, TypeError, r"'n_tasks' .* an int .* Got True instead"),
        ({"fs": 5.0}, ValueError, r"'fs' .* a float in the range \[10\.0, inf\)"),
        ({"fs": "120"}, TypeError, r"'fs' .* must be a float .* Got '120' instead"),
        ({"noise": -0.1}, ValueError, r"'noise' .* in the range \[0\.0, inf\)"),
        ({"noise": np.nan}, ValueError, r"'noise' .* must be a float .* Got nan"),
        (
            {"occlusion_rate": 0.5},
            ValueError,
            r"The 'occlusion_rate' parameter of make_sewing_session must be a float "
            r"in the range \[0\.0, 0\.1\]\. Got 0\.5 instead\.",
        ),
    ],
)
def test_invalid_arguments_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        make_sewing_session(**kwargs)


def test_markers_round_trip_through_trial_collection(session):
    markers, _ = session
    trials = to_trials(markers)
    assert len(trials) == 5 and trials[0].shape[1] == 24
    pd.testing.assert_frame_equal(from_trials(trials, like=markers), markers)


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 2),
    n_tasks=st.integers(1, 3),
    fs=st.floats(30.0, 240.0),
)
def test_ground_truth_holds_for_any_seed_and_rate(seed, n_tasks, fs):
    markers, segments = make_sewing_session(
        n_tasks, fs=fs, noise=0.0, occlusion_rate=0.0, random_state=seed
    )
    trials = to_trials(markers)
    assert len(trials) == n_tasks
    for trial, seg in segments.groupby("trial"):
        assert seg["motion"].tolist() == [1, 2, 3]
        assert seg["start"].iloc[0] == 0 and seg["stop"].iloc[-1] == len(trials[trial])
        assert_array_equal(seg["start"].iloc[1:], seg["stop"].iloc[:-1])
        speed = np.abs(np.diff(trials[trial], axis=0)).max(axis=1) * fs
        for b in seg["start"].iloc[1:]:
            assert speed[b - 1 : b + 1].max() < 1e-3
