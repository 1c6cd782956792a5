"""check_trials on 2-D and 3-D arrays: every trial at once, as trial by trial."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.utils._trials import check_trials, pack_trials


def _trial_by_trial(X):
    """The trials of a NaN-padded 3-D array, stripped one by one."""
    out = []
    for trial in X:
        kept = np.flatnonzero(~np.isnan(trial).all(axis=1))
        out.append(trial[: kept[-1] + 1] if kept.size else trial[:0])
    return out


def _padded(rng, order="C"):
    """Trials of 1-9 frames in 9 slots, 3 channels, inner NaN frames and NaN
    values in some channels of the last frame kept."""
    X = rng.normal(size=(12, 9, 3))
    for i, n in enumerate(rng.integers(1, 10, 12)):
        X[i, n:] = np.nan
    X[2, 0] = np.nan  # a whole frame inside: occlusion, not padding
    X[4, 5:] = np.nan
    X[4, 4, :2] = np.nan  # its last frame keeps one value
    return np.asarray(X, order=order)


@pytest.mark.parametrize("order", ["C", "F"])
def test_padded_arrays_give_the_trials_and_packing_of_trial_by_trial(order):
    X = _padded(np.random.default_rng(0), order)
    trials, values, offsets = check_trials(
        None, X, reset=True, allow_nan=True, return_packed=True
    )
    want = _trial_by_trial(X)
    assert [t.shape for t in trials] == [t.shape for t in want]
    for got, ref in zip(trials, want, strict=True):
        assert_array_equal(got, ref)
        assert got.flags.c_contiguous and got.dtype == np.float64
    want_values, want_offsets = pack_trials(want)
    assert_array_equal(values, want_values)
    assert_array_equal(offsets, want_offsets)
    # The inner NaN frame is kept, and so is a last frame with one value.
    assert np.isnan(trials[2][0]).all() and trials[2].shape[0] > 1
    assert trials[4].shape[0] == 5


def test_unpadded_arrays_pack_as_a_view():
    X = np.random.default_rng(1).normal(size=(5, 7, 2))
    trials, values, offsets = check_trials(None, X, reset=True, return_packed=True)
    assert np.shares_memory(values, X)
    assert_array_equal(values, X.reshape(-1, 2))
    assert_array_equal(offsets, np.arange(6) * 7)
    assert all(np.shares_memory(t, X) for t in trials)


def test_two_dimensional_arrays_keep_every_frame():
    # (n_trials, n_frames): univariate trials, with no padding to strip: a
    # trailing NaN is a missing value of the trial (occlusion), kept.
    X = np.random.default_rng(2).normal(size=(4, 6))
    X[1, 4:] = np.nan
    X = np.asfortranarray(X)
    trials, values, offsets = check_trials(
        None, X, reset=True, allow_nan=True, return_packed=True
    )
    assert [t.shape for t in trials] == [(6, 1)] * 4
    assert all(t.flags.c_contiguous for t in trials)
    assert_array_equal(values, X.reshape(-1, 1, order="C"))
    assert_array_equal(offsets, np.arange(5) * 6)
    with pytest.raises(ValueError, match="Trial 1 contains NaN at frame 4"):
        check_trials(None, X, reset=True)


def test_a_padded_trial_with_no_frame_is_named():
    X = np.ones((3, 4, 2))
    X[1] = np.nan
    with pytest.raises(ValueError, match="Trial 1 has no frames"):
        check_trials(None, X, reset=True)


def test_inner_nan_frames_without_padding_are_kept():
    # No last frame is all NaN, so no trial is padded: an all-NaN frame inside
    # is a missing frame, kept with allow_nan and named without.
    X = np.random.default_rng(3).normal(size=(3, 5, 2))
    X[1, 2] = np.nan
    trials = check_trials(None, X, reset=True, allow_nan=True)
    assert [t.shape for t in trials] == [(5, 2)] * 3
    with pytest.raises(ValueError, match="Trial 1 contains NaN at frame 2"):
        check_trials(None, X, reset=True)


@pytest.mark.parametrize("shape", [(4, 6), (4, 6, 2)])
def test_read_only_arrays_pack_writeable(shape):
    # The kernels take writeable arrays; a read-only one (memory-mapped, a
    # pandas view) would make numba compile them again.
    X = np.random.default_rng(4).normal(size=shape)
    X.setflags(write=False)
    trials, values, offsets = check_trials(None, X, reset=True, return_packed=True)
    assert values.flags.writeable and not np.shares_memory(values, X)
    assert all(t.flags.writeable for t in trials)
    assert_array_equal(values, X.reshape(-1, shape[2] if len(shape) == 3 else 1))


def test_a_read_only_trial_in_a_list_is_copied_alone():
    rng = np.random.default_rng(5)
    trials = [rng.normal(size=(n, 2)) for n in (4, 6, 5)]
    trials[1].setflags(write=False)
    out = check_trials(None, trials, reset=True)
    assert out[0] is trials[0] and out[2] is trials[2]
    assert out[1] is not trials[1] and out[1].flags.writeable
    assert_array_equal(out[1], trials[1])
