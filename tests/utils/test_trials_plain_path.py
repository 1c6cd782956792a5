"""check_trials' path for lists of C-contiguous float64 arrays behaves as the rest."""

import io
import pickle

import joblib
import numpy as np
import pytest

from sksew.io import Trials
from sksew.utils._trials import _plain_trials, check_trials, pack_trials


def _both(trials, **kwargs):
    """check_trials on plain arrays and on the same trials as nested lists."""
    return (
        check_trials(None, trials, reset=True, **kwargs),
        check_trials(None, [t.tolist() for t in trials], reset=True, **kwargs),
    )


def _general(trials):
    """The same trials in a form that takes check_trials' general path."""
    return [np.asfortranarray(t[:, ::-1])[:, ::-1] for t in trials]


def test_plain_arrays_come_back_as_they_are():
    rng = np.random.default_rng(0)
    trials = [rng.normal(size=(n, 3)) for n in (4, 7, 5)]
    fast, slow = _both(trials)
    assert all(a is b for a, b in zip(fast, trials, strict=True))
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    # A tuple, too; a non-contiguous or float32 trial takes the other path.
    assert check_trials(None, tuple(trials), reset=True)[1] is trials[1]
    odd = [trials[0], np.asfortranarray(trials[1]), trials[2].astype(np.float32)]
    out = check_trials(None, odd, reset=True)
    assert out[0] is trials[0] and out[1].flags.c_contiguous
    assert out[2].dtype == np.float64


def test_unpickled_arrays_take_the_plain_path():
    # An unpickled array's float64 dtype is not NumPy's own object; equal to
    # it, it is as plain (the general path cost about 3 us a trial more).
    trials = [np.zeros((3, 2)), np.ones((4, 2))]
    buffer = io.BytesIO()
    joblib.dump(trials, buffer)
    buffer.seek(0)
    for loaded in (pickle.loads(pickle.dumps(trials)), joblib.load(buffer)):
        assert loaded[0].dtype is not np.dtype(np.float64)
        assert _plain_trials(loaded)
        out = check_trials(None, loaded, reset=True)
        assert all(a is b for a, b in zip(out, loaded, strict=True))
    # Float64 of the other byte order is not plain: it comes back native.
    swapped = [t.astype(">f8") for t in trials]
    assert not _plain_trials(swapped)
    out = check_trials(None, swapped, reset=True)
    assert all(t.dtype == np.float64 and t.dtype.isnative for t in out)
    np.testing.assert_array_equal(out[1], trials[1])


def test_trials_of_plain_arrays_take_the_plain_path_and_keep_their_origin():
    rng = np.random.default_rng(3)
    arrays = [rng.normal(size=(n, 2)) for n in (3, 5)]
    plain = Trials(arrays, fs=120.0)
    general = Trials(_general(arrays), fs=120.0)
    assert _plain_trials(plain) and not _plain_trials(general)
    for X in (plain, general):
        out, form = check_trials(None, X, reset=True, return_form=True)
        assert type(out) is list and (out[0] is arrays[0]) == (X is plain)
        assert form.kind == "list" and form.fs == 120.0 and form.source is X
        for a, b in zip(out, arrays, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "bad, message",
    [
        ("nan", "Trial 1 contains NaN at frame 2"),
        ("inf", "Trial 1 contains inf at frame 2"),
        ("empty", "Trial 1 has no frames"),
        ("short", "Trial 1 has 2 frame"),
        ("channels", "same number of channels"),
    ],
)
def test_plain_arrays_give_the_same_errors(bad, message):
    rng = np.random.default_rng(1)
    trials = [rng.normal(size=(5, 2)) for _ in range(3)]
    if bad in ("nan", "inf"):
        trials[1][2, 0] = np.nan if bad == "nan" else np.inf
        trials[2][0, 0] = np.nan  # a later bad trial is not the one named
    elif bad == "empty":
        trials[1] = np.zeros((0, 2))
        trials[2][0, 0] = np.nan
    elif bad == "short":
        trials[1] = trials[1][:2].copy()
    else:
        trials[1] = rng.normal(size=(5, 3))
    kwargs = {"min_frames": 3} if bad == "short" else {}
    for form in (trials, _general(trials)):
        with pytest.raises(ValueError, match=message):
            check_trials(None, form, reset=True, **kwargs)


def test_plain_arrays_with_nan_allowed():
    trials = [np.ones((4, 2)), np.ones((3, 2))]
    trials[0][1, 1] = np.nan
    fast, slow = _both(trials, allow_nan=True)
    assert fast[0] is trials[0]
    np.testing.assert_array_equal(fast[0], slow[0])


@pytest.mark.parametrize(
    "form", ["plain", "general", "nested", "padded", "univariate", "int"]
)
def test_returned_packing_is_that_of_pack_trials(form):
    rng = np.random.default_rng(2)
    trials = [rng.normal(size=(n, 2)) for n in (4, 7, 5)]
    if form == "general":
        X = _general(trials)
    elif form == "nested":
        X = [t.tolist() for t in trials]
    elif form == "padded":
        X = np.full((3, 7, 2), np.nan)
        for i, t in enumerate(trials):
            X[i, : len(t)] = t
    elif form == "univariate":
        X = rng.normal(size=(4, 6))
    elif form == "int":
        X = [rng.integers(-5, 5, size=(n, 2)) for n in (3, 6)]
    else:
        X = trials
    out, values, offsets = check_trials(None, X, reset=True, return_packed=True)
    expected_values, expected_offsets = pack_trials(out)
    np.testing.assert_array_equal(values, expected_values)
    np.testing.assert_array_equal(offsets, expected_offsets)
    assert values.dtype == np.float64 and values.flags.c_contiguous
    assert offsets.dtype == np.int64
    # With y and the form too, the packing comes last.
    y = np.arange(len(out))
    *_, form_out, values2, _ = check_trials(
        None, X, y, reset=True, return_form=True, return_packed=True
    )
    assert form_out.kind in ("list", "padded", "univariate")
    np.testing.assert_array_equal(values2, expected_values)
