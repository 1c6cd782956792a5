"""Evidence on UCR/UEA archive splits shipped with aeon (test extra).

Full-window 1-NN DTW accuracies published by the archive: GunPoint 0.907,
BasicMotions 0.975, JapaneseVowels 0.949; and the same labels as tslearn's
``KNeighborsTimeSeriesClassifier(metric="dtw")``.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.neighbors import DTWNearestTemplate

datasets = pytest.importorskip(
    "aeon.datasets",
    reason="the UCR/UEA splits ship with aeon (pip install aeon); not installed",
)

PUBLISHED = {"GunPoint": 0.907, "BasicMotions": 0.975, "JapaneseVowels": 0.949}
LOADERS = {
    "GunPoint": "load_gunpoint",
    "BasicMotions": "load_basic_motions",
    "JapaneseVowels": "load_japanese_vowels",
}


def load(name):
    """Train and test splits as lists of (n_frames, n_channels) arrays."""
    loader = getattr(datasets, LOADERS[name])
    out = []
    for split in ("train", "test"):
        X, y = loader(split=split)
        out.append(([np.ascontiguousarray(np.asarray(x, float).T) for x in X], y))
    return out


@pytest.mark.parametrize("name", list(PUBLISHED))
def test_full_window_accuracy_matches_published(name):
    (train, y_train), (test, y_test) = load(name)
    score = DTWNearestTemplate().fit(train, y_train).score(test, y_test)
    assert round(score, 3) == PUBLISHED[name]


def test_japanese_vowels_is_variable_length_12_channels():
    (train, _), (test, _) = load("JapaneseVowels")
    lengths = {t.shape[0] for t in train + test}
    assert len(lengths) > 10
    assert {t.shape[1] for t in train + test} == {12}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PUBLISHED))
def test_same_labels_and_distances_as_tslearn(name):
    from tslearn.neighbors import KNeighborsTimeSeriesClassifier
    from tslearn.utils import to_time_series_dataset

    (train, y_train), (test, _) = load(name)
    ours = DTWNearestTemplate().fit(train, y_train)
    ref = KNeighborsTimeSeriesClassifier(n_neighbors=1, metric="dtw")
    ref.fit(to_time_series_dataset(train), y_train)
    test_ts = to_time_series_dataset(test)
    assert_array_equal(ours.predict(test), ref.predict(test_ts))
    ref_dist, _ = ref.kneighbors(test_ts)
    assert_allclose(ours.kneighbors(test)[0], ref_dist, rtol=1e-12)
