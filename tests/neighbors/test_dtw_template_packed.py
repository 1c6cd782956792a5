"""DTWNearestTemplate packs its templates at fit: the cache never goes stale."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import cdist_dtw
from sksew.neighbors import DTWNearestTemplate


def _trials(rng, n, channels=2):
    return [
        rng.normal(size=(int(rng.integers(5, 20)), channels)).cumsum(axis=0)
        for _ in range(n)
    ]


def test_pickled_estimator_keeps_its_packed_templates():
    rng = np.random.default_rng(40)
    train, test = _trials(rng, 8), _trials(rng, 5)
    clf = DTWNearestTemplate(window=3).fit(train, [0, 1] * 4)
    clone = pickle.loads(pickle.dumps(clf))
    # The cache still describes the clone's own templates (not a repack).
    assert clone._packed_templates() is clone._search_cache
    assert_array_equal(clone.kneighbors(test)[0], clf.kneighbors(test)[0])


def test_templates_set_by_hand_are_packed_again():
    rng = np.random.default_rng(41)
    train, test = _trials(rng, 6), _trials(rng, 4)
    clf = DTWNearestTemplate().fit(train, [0, 1] * 3)
    other = _trials(rng, 6)
    clf.templates_ = other
    dist, idx = clf.kneighbors(test)
    full = cdist_dtw(test, other)
    assert_array_equal(idx[:, 0], full.argmin(axis=1))
    assert_array_equal(dist[:, 0], full.min(axis=1))
    # An estimator pickled before the cache existed still predicts.
    del clf._search_cache
    assert_array_equal(clf.kneighbors(test)[1], idx)


def test_refit_with_other_templates_repacks():
    rng = np.random.default_rng(42)
    train, test = _trials(rng, 8), _trials(rng, 4)
    y = [0, 1] * 4
    clf = DTWNearestTemplate().fit(train, y)
    clf.set_params(templates="medoid").fit(train, y)
    full = cdist_dtw(test, clf.templates_)
    assert_array_equal(clf.kneighbors(test)[1][:, 0], full.argmin(axis=1))


def test_a_cache_packed_by_an_older_version_is_packed_again(monkeypatch):
    # A model pickled by an sksew whose cache had four template arrays (no
    # value bins): predict repacks rather than call the lane kernel with
    # arrays missing. Enough pairs for the lane kernel at this size.
    from sksew.metrics import _dtw

    monkeypatch.setattr(_dtw, "_LANE_SEARCH_MIN_PAIRS", 0)
    monkeypatch.setattr(_dtw, "_LANE_SEARCH_MIN_TEMPLATES", 0)
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", -1)
    rng = np.random.default_rng(43)
    train = [rng.normal(size=(12, 1)).cumsum(axis=0) for _ in range(20)]
    test = [rng.normal(size=(12, 1)).cumsum(axis=0) for _ in range(6)]
    clf = DTWNearestTemplate().fit(train, [0, 1] * 10)
    trials, tv, to, shared, max_len, total_len = clf._search_cache
    clf._search_cache = (trials, tv, to, shared[:4], max_len, total_len)
    assert clf._packed_templates() is not clf._search_cache
    full = cdist_dtw(test, train)
    dist, idx = clf.kneighbors(test)
    assert_array_equal(idx[:, 0], full.argmin(axis=1))
    assert_array_equal(dist[:, 0], full.min(axis=1))


def test_packed_queries_are_reordered_or_picked_by_one_gather():
    from sksew.metrics._dtw import _take_trials
    from sksew.utils._trials import pack_trials

    rng = np.random.default_rng(42)
    for lengths in ([5, 9, 3, 9, 1], [6] * 5):
        trials = [rng.normal(size=(n, 2)) for n in lengths]
        # A permutation, some trials (the first ones: not the identity), one.
        for order in (rng.permutation(len(trials)), np.arange(3), [4, 1], [2]):
            values, offsets = _take_trials(*pack_trials(trials), np.array(order))
            expected = pack_trials([trials[i] for i in order])
            assert_array_equal(values, expected[0])
            assert_array_equal(offsets, expected[1])


def test_the_identity_order_takes_no_copy():
    from sksew.metrics._dtw import _take_trials
    from sksew.utils._trials import pack_trials

    values, offsets = pack_trials([np.ones((3, 1)), np.zeros((5, 1))])
    taken = _take_trials(values, offsets, np.arange(2))
    assert taken[0] is values and taken[1] is offsets


@pytest.mark.parametrize(
    "y, error",
    [
        (np.array([0.5, 1.5, 2.5, 3.5]), "Unknown label type"),
        (np.array([0, 1, 0, 1]), None),
        (np.array(["a", "b", "a", "b"]), None),
        (np.array([True, False, True, False]), None),
        (np.array([0.0, 1.0, 0.0, 1.0]), None),
    ],
)
def test_labels_are_checked_as_classes(y, error):
    X = [np.arange(5.0)[:, None] + i for i in range(4)]
    if error is None:
        assert_array_equal(DTWNearestTemplate().fit(X, y).classes_, np.unique(y))
    else:
        with pytest.raises(ValueError, match=error):
            DTWNearestTemplate().fit(X, y)
