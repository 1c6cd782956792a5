"""Tests of the trial-collection validator and converters."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from sklearn.base import BaseEstimator

from sksew.utils._trials import (
    TrialForm,
    check_frame_targets,
    check_trials,
    pack_trials,
    restore_form,
)


class _Dummy(BaseEstimator):
    pass


def test_check_trials_list_of_2d_keeps_shapes_and_order():
    rng = np.random.default_rng(0)
    X = [rng.normal(size=(n, 2)) for n in (3, 7, 5)]
    trials, form = check_trials(None, X, reset=True, return_form=True)
    assert form == TrialForm("list")
    for got, want in zip(trials, X, strict=True):
        assert_array_equal(got, want)
        assert got.dtype == np.float64 and got.flags.c_contiguous


def test_check_trials_list_of_lists_is_univariate_2d():
    est = _Dummy()
    trials, form = check_trials(
        est, [[0, 1, 2], [3, 4, 5]], reset=True, return_form=True
    )
    assert form.kind == "univariate"
    assert [t.shape for t in trials] == [(3, 1), (3, 1)]
    assert est.n_features_in_ == 3 and est.n_channels_in_ == 1


def test_check_trials_ragged_1d_lists_are_univariate_trials():
    trials, form = check_trials(None, [[0, 1, 2], [3, 4]], reset=True, return_form=True)
    assert form.kind == "list1d"
    assert [t.shape for t in trials] == [(3, 1), (2, 1)]


def test_check_trials_padded_3d_strips_trailing_nan():
    X = np.full((2, 5, 2), np.nan)
    X[0, :3] = 1.0
    X[1] = 2.0
    trials, form = check_trials(None, X, reset=True, return_form=True)
    assert [t.shape for t in trials] == [(3, 2), (5, 2)]
    assert form == TrialForm("padded", 5)


def test_check_trials_padded_3d_rejects_nan_inside():
    X = np.ones((2, 5, 2))
    X[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="Trial 1 contains NaN at frame 2"):
        check_trials(None, X, reset=True)


def test_check_trials_allow_nan_keeps_inner_nan():
    X = [np.array([[1.0], [np.nan], [3.0]])]
    (trial,) = check_trials(None, X, reset=True, allow_nan=True)
    assert np.isnan(trial[1, 0])


def test_check_trials_rejects_inf_naming_trial_and_frame():
    X = [np.zeros((3, 1)), np.array([[0.0], [0.0], [np.inf]])]
    with pytest.raises(ValueError, match="Trial 1 contains inf at frame 2"):
        check_trials(None, X, reset=True, allow_nan=True)


def test_check_trials_rejects_empty_collection():
    with pytest.raises(ValueError, match="at least one trial; got an empty list"):
        check_trials(None, [], reset=True)


def test_check_trials_rejects_trial_without_frames():
    with pytest.raises(ValueError, match="Trial 1 has no frames"):
        check_trials(None, [np.zeros((2, 1)), np.zeros((0, 1))], reset=True)


def test_check_trials_rejects_channel_mismatch():
    X = [np.zeros((2, 2)), np.zeros((2, 3))]
    with pytest.raises(ValueError, match=r"same number of channels; got \[2, 3\]"):
        check_trials(None, X, reset=True)


def test_check_trials_rejects_non_numeric_trial():
    with pytest.raises(ValueError, match="Trial 1 is not numeric"):
        check_trials(None, [np.zeros((2, 1)), [["a"], ["b"]]], reset=True)


def test_check_trials_rejects_short_trial():
    with pytest.raises(ValueError, match="Trial 0 has 2 frame.*at least 3"):
        check_trials(_Dummy(), [np.zeros((2, 1))], reset=True, min_frames=3)


def test_check_trials_checks_channels_after_fit():
    est = _Dummy()
    check_trials(est, [np.zeros((4, 2))], reset=True)
    with pytest.raises(
        ValueError, match=r"X has 3 channel\(s\), but _Dummy was fitted"
    ):
        check_trials(est, [np.zeros((4, 3))], reset=False)


def test_check_trials_list_fit_forgets_n_features_in():
    est = _Dummy()
    check_trials(est, np.zeros((2, 4)), reset=True)
    check_trials(est, [np.zeros((4, 1)), np.zeros((5, 1))], reset=True)
    assert not hasattr(est, "n_features_in_")


def test_check_trials_validates_y_length():
    with pytest.raises(ValueError, match="one value per trial; got 1 values for 2"):
        check_trials(None, [np.zeros((2, 1))] * 2, [0], reset=True)


def test_check_trials_rejects_4d_array():
    with pytest.raises(ValueError, match="got 4 dimensions"):
        check_trials(None, np.zeros((1, 2, 3, 4)), reset=True)


@pytest.mark.parametrize(
    "X",
    [
        [np.ones((2, 3)), np.ones((4, 3))],
        [np.ones(2), np.ones(4)],
        np.ones((3, 4)),
        np.ones((2, 4, 3)),
    ],
    ids=["list", "list1d", "univariate", "padded"],
)
def test_restore_form_round_trips_every_form(X):
    trials, form = check_trials(None, X, reset=True, return_form=True)
    restored = restore_form(trials, form)
    if isinstance(X, list):
        for got, want in zip(restored, X, strict=True):
            assert_array_equal(got, want)
    else:
        assert_array_equal(restored, X)


def test_restore_form_univariate_with_several_channels_gives_3d():
    trials, form = check_trials(None, np.ones((2, 4)), reset=True, return_form=True)
    out = restore_form([np.ones((4, 2))] * 2, form)
    assert out.shape == (2, 4, 2)


def test_pack_unpack_round_trip():
    trials = [np.arange(6.0).reshape(3, 2), np.arange(4.0).reshape(2, 2)]
    values, offsets = pack_trials(trials)
    assert_array_equal(offsets, [0, 3, 5])
    for i, want in enumerate(trials):
        assert_array_equal(values[offsets[i] : offsets[i + 1]], want)


def test_check_frame_targets_per_frame_and_per_trial():
    trials = [np.zeros((2, 1)), np.zeros((3, 1))]
    per_frame = check_frame_targets([[1, 2], [3, 4, 5]], trials)
    assert_array_equal(per_frame[1], [3, 4, 5])
    per_trial = check_frame_targets(np.array([7.0, 8.0]), trials)
    assert_array_equal(per_trial[1], [8, 8, 8])


def test_check_frame_targets_rejects_wrong_length():
    with pytest.raises(ValueError, match="y for trial 0 has 3 values; the trial has 2"):
        check_frame_targets([[1, 2, 3]], [np.zeros((2, 1))])


def test_check_frame_targets_rejects_none():
    with pytest.raises(ValueError, match="requires y to be passed"):
        check_frame_targets(None, [np.zeros((2, 1))])


def test_tidy_frame_points_at_to_trials():
    import pandas as pd

    df = pd.DataFrame({"trial": [0], "frame": [0], "marker": ["a"], "x": [1.0]})
    with pytest.raises(TypeError, match=r"tidy DataFrame.*sksew.io.to_trials"):
        check_trials(None, df, reset=True)
    wide = pd.DataFrame({"name": ["a", "b"], "x": [1.0, 2.0]})
    with pytest.raises(TypeError, match=r"non-numeric columns.*\[df.to_numpy\(\)\]"):
        check_trials(None, wide, reset=True)


def test_one_dimensional_array_gets_the_right_advice():
    with pytest.raises(
        ValueError, match=r"one univariate trial of 5 frames pass \[x\]"
    ):
        check_trials(None, np.zeros(5), reset=True)


def test_bare_multichannel_trial_too_short_to_use_names_the_fix():
    with pytest.raises(ValueError, match=r"300 univariate trials of 3 frame.*\[X\]"):
        check_trials(None, np.zeros((300, 3)), reset=True, usable_frames=5)
    # The same array is fine where 3 frames per trial are usable.
    assert len(check_trials(None, np.zeros((300, 3)), reset=True)) == 300


def test_masked_values_are_read_as_nan():
    data = np.ma.masked_array(
        np.arange(6.0).reshape(3, 2), mask=[[0, 1], [0, 0], [1, 0]]
    )
    (trial,) = check_trials(None, [data], reset=True, allow_nan=True)
    assert np.isnan(trial[0, 1]) and np.isnan(trial[2, 0]) and trial[1, 1] == 3.0
    with pytest.raises(ValueError, match="Trial 0 contains NaN at frame 0"):
        check_trials(None, [data], reset=True)


def test_channel_counts_that_disagree_name_the_trials():
    with pytest.raises(ValueError, match=r"trial 1 has 3, trial 0 has 2"):
        check_trials(None, [np.zeros((4, 2)), np.zeros((4, 3))], reset=True)


def test_restore_form_hands_the_rate_on():
    from sksew.io import Trials

    _, form = check_trials(
        None, Trials([np.zeros((4, 2))], fs=60.0), reset=True, return_form=True
    )
    out = restore_form([np.ones((4, 1))], form)
    assert isinstance(out, Trials) and out.fs == 60.0
    _, plain = check_trials(None, [np.zeros((4, 2))], reset=True, return_form=True)
    assert restore_form([np.ones((4, 1))], plain, fs=30.0).fs == 30.0


def test_integer_too_large_for_float64_is_a_value_error():
    with pytest.raises(ValueError, match="too large for a float64"):
        check_trials(None, [[10**400, 1.0]], reset=True)
