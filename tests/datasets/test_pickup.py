"""Tests of the simulated pick-up force trials."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.datasets import calibration_parameters, make_pickup_trials
from sksew.io import to_trials


@pytest.fixture(scope="module")
def pickup():
    return make_pickup_trials(n_per_class=10, random_state=0)


def _newtons(force, finger):
    a, b = force.attrs["force_curves"][finger]
    raw = to_trials(force, names=[finger], channels=["fz"])
    return [a * (1 - np.exp(-x[:, 0] / b)) for x in raw]


def test_force_columns_and_dtypes(pickup):
    force, _ = pickup
    assert list(force.columns) == ["trial", "frame", "time", "sensor", "fx", "fy", "fz"]
    assert force["trial"].dtype.kind == "i" and force["frame"].dtype.kind == "i"
    for col in ("time", "fx", "fy", "fz"):
        assert force[col].dtype == np.float64
    assert not force[["fx", "fy", "fz"]].isna().any(axis=None)


def test_force_rows_ordered_trial_frame_sensor(pickup):
    force, _ = pickup
    assert_array_equal(force["trial"].unique(), np.arange(20))
    for _, trial in force.groupby("trial"):
        n = len(trial) // 2
        assert_array_equal(trial["frame"], np.repeat(np.arange(n), 2))
        assert_array_equal(trial["sensor"], np.tile(["thumb", "index"], n))
        assert_allclose(trial["time"], trial["frame"] / 100.0)


def test_force_attrs(pickup):
    force, _ = pickup
    a, b = calibration_parameters(0)["a"], calibration_parameters(0)["b"]
    assert force.attrs["fs"] == 100.0
    assert force.attrs["units"] == "raw"
    assert force.attrs["operator"] == 0
    assert force.attrs["force_curves"] == {"thumb": (a, b), "index": (a, b)}


def test_labels_balanced_and_one_per_trial(pickup):
    force, labels = pickup
    assert labels.shape == (force["trial"].nunique(),)
    assert sorted(set(labels)) == ["one", "several"]
    assert (labels == "one").sum() == (labels == "several").sum() == 10


def test_trial_lengths_vary_between_1_5_and_3_s(pickup):
    force, _ = pickup
    seconds = (force.groupby("trial")["frame"].max() + 1) / 100.0
    assert seconds.min() >= 1.5 and seconds.max() <= 3.0
    assert seconds.std() > 0.2


def test_calibrated_peak_force_is_a_few_newtons(pickup):
    force, labels = pickup
    peaks = np.array([f.max() for f in _newtons(force, "thumb")])
    assert (peaks > 1.0).all() and (peaks < 5.0).all()


def test_force_rests_at_zero_before_contact_and_after_release(pickup):
    force, _ = pickup
    for f in _newtons(force, "thumb"):
        assert abs(f[:5].mean()) < 0.15 and abs(f[-3:].mean()) < 0.15


def test_several_pieces_show_a_dip_and_second_peak():
    force, labels = make_pickup_trials(n_per_class=30, random_state=1)
    depth = []
    from scipy.signal import butter, sosfiltfilt

    sos = butter(4, 4.0, fs=100.0, output="sos")
    for f in _newtons(force, "thumb"):
        f = sosfiltfilt(sos, f)
        top = int(np.argmax(f[: len(f) // 2 + 1]))  # first half peak
        later = f[top:]
        # deepest dip below the following maximum, relative to the peak
        rise_after = np.maximum.accumulate(later[::-1])[::-1]
        depth.append(np.max(rise_after - later) / f.max())
    depth = np.asarray(depth)
    assert np.median(depth[labels == "several"]) > 0.25
    assert np.median(depth[labels == "one"]) < 0.1


def test_rubbing_gives_more_tangential_force_for_several():
    force, labels = make_pickup_trials(n_per_class=20, random_state=2)
    fx = to_trials(force, names=["index"], channels=["fx"])
    spread = np.array([np.std(np.diff(x[:, 0])) for x in fx])
    assert np.median(spread[labels == "several"]) > np.median(spread[labels == "one"])


def test_classes_not_separable_by_length_or_mean():
    force, labels = make_pickup_trials(n_per_class=50, random_state=0)
    fz = to_trials(force, names=["thumb"], channels=["fz"])
    y = labels == "several"
    for feature in (np.array([len(x) for x in fz]), np.array([x.mean() for x in fz])):
        best = max(
            max(np.mean((feature > th) == y), np.mean((feature <= th) == y))
            for th in np.unique(feature)
        )
        assert best < 0.7


@pytest.mark.slow
def test_dtw_nearest_template_accuracy_like_table_i():
    """Paper protocol: 1 template per class, 5 tests each, 4 Hz low-pass."""
    from scipy.signal import butter, sosfiltfilt
    from tslearn.metrics import dtw

    sos = butter(4, 4.0, fs=100.0, output="sos")
    accuracies = []
    for seed in range(20):
        force, y = make_pickup_trials(n_per_class=6, random_state=seed)
        fz = [
            sosfiltfilt(sos, x, axis=0)
            for x in to_trials(force, names=["thumb"], channels=["fz"])
        ]
        templates = [np.flatnonzero(y == c)[0] for c in ("one", "several")]
        tests = [i for i in range(len(y)) if i not in templates]
        pred = [
            y[templates[np.argmin([dtw(fz[i], fz[j]) for j in templates])]]
            for i in tests
        ]
        accuracies.append(np.mean(np.asarray(pred) == y[tests]))
    assert 0.7 < np.mean(accuracies) < 0.97


def test_other_fingers_and_operator():
    force, labels = make_pickup_trials(
        n_per_class=1, fingers=["index", "middle"], operator=3, random_state=0
    )
    assert list(force["sensor"].unique()) == ["index", "middle"]
    a, b = calibration_parameters(3)["a"], calibration_parameters(3)["b"]
    assert force.attrs["force_curves"] == {"index": (a, b), "middle": (a, b)}
    assert force.attrs["operator"] == 3


def test_single_finger_string_accepted():
    force, _ = make_pickup_trials(n_per_class=1, fingers="thumb", random_state=0)
    assert list(force["sensor"].unique()) == ["thumb"]


def test_same_seed_gives_identical_trials():
    f1, y1 = make_pickup_trials(n_per_class=3, random_state=5)
    f2, y2 = make_pickup_trials(n_per_class=3, random_state=5)
    pd.testing.assert_frame_equal(f1, f2)
    assert_array_equal(y1, y2)


def test_fingers_share_the_same_pinch(pickup):
    force, _ = pickup
    thumb = _newtons(force, "thumb")
    index = _newtons(force, "index")
    for t, i in zip(thumb, index):
        assert np.corrcoef(t, i)[0, 1] > 0.9


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"n_per_class": 0}, ValueError, r"'n_per_class' .* in the range \[1, inf\)"),
        ({"n_per_class": 1.5}, TypeError, r"'n_per_class' .* an int .* Got 1\.5"),
        (
            {"fingers": ("thumb", "ring")},
            ValueError,
            r"fingers must be among \['thumb', 'index', 'middle'\]; got \['ring'\]",
        ),
        ({"fingers": ()}, ValueError, r"fingers must name at least one finger"),
        ({"fingers": ("thumb", "thumb")}, ValueError, r"fingers must be unique"),
        ({"fingers": 3}, TypeError, r"fingers must be a sequence of finger names"),
        ({"fs": 1.0}, ValueError, r"'fs' .* a float in the range \[10\.0, inf\)"),
        ({"operator": 7}, ValueError, r"'operator' .* in the range \[0, 3\]\. Got 7"),
    ],
)
def test_invalid_arguments_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        make_pickup_trials(**kwargs)


def test_a_pickup_trial_writes_as_a_shokac_log_without_warnings(tmp_path):
    # Its force curves are not a log's calibration polynomials.
    import warnings

    from sksew.io import read_shokac, write_shokac

    force, _ = make_pickup_trials(n_per_class=1, random_state=0)
    first = force[force["trial"] == force["trial"].iloc[0]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_shokac(first, tmp_path / "trial.csv")
    back = read_shokac(tmp_path / "trial.csv")
    assert len(back) == len(first)
