"""DTWNearestTemplate: exact search (pruned or small), votes, API, bad input."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sksew.metrics import cdist_dtw
from sksew.neighbors import DTWNearestTemplate


def random_trials(rng, n, channels=2, lengths=(5, 30)):
    return [
        rng.normal(size=(int(rng.integers(*lengths)), channels)).cumsum(axis=0)
        for _ in range(n)
    ]


def brute_force(train, test, k, **kwargs):
    """Neighbours from the full distance matrix, ties to the lower index."""
    D = cdist_dtw(test, train, **kwargs)
    idx = np.argsort(D, axis=1, kind="stable")[:, :k]
    return np.take_along_axis(D, idx, axis=1), idx


@pytest.mark.kernels
@pytest.mark.parametrize("window", [None, 0, 3, 0.2])
@pytest.mark.parametrize("multivariate", ["dependent", "independent"])
def test_kneighbors_one_equals_full_matrix(window, multivariate, search_way):
    rng = np.random.default_rng(0)
    train, test = random_trials(rng, 25), random_trials(rng, 15)
    y = rng.integers(0, 3, 25)
    clf = DTWNearestTemplate(window=window, multivariate=multivariate).fit(train, y)
    dist, idx = clf.kneighbors(test)
    ref_dist, ref_idx = brute_force(
        train, test, 1, window=window, multivariate=multivariate
    )
    assert_array_equal(idx, ref_idx)
    assert_array_equal(dist, ref_dist)
    assert_array_equal(clf.predict(test), y[ref_idx[:, 0]])


@pytest.mark.kernels
def test_predict_ties_go_to_first_fitted_template(search_way):
    rng = np.random.default_rng(1)
    base = random_trials(rng, 4)
    # Templates 0 and 3 are the same trial with different labels; so are 1 and 4.
    train = base + [base[0], base[1]]
    y = np.array(["a", "b", "c", "d", "e", "f"])
    clf = DTWNearestTemplate().fit(train, y)
    dist, idx = clf.kneighbors([base[0], base[1], base[0] + 0.01])
    assert_array_equal(idx[:, 0], [0, 1, 0])
    assert_array_equal(dist[:2, 0], 0.0)
    assert_array_equal(clf.predict([base[0], base[1]]), ["a", "b"])
    # Same rule with more neighbours: the duplicate comes second.
    _, idx2 = clf.kneighbors([base[0]], n_neighbors=2)
    assert_array_equal(idx2, [[0, 4]])


@pytest.mark.kernels
def test_predict_ties_at_equal_nonzero_distance(search_way):
    # Queries equidistant from two templates: both the pruned and the full
    # search pick the lower index.
    train = [np.array([0.0, 0.0, 0.0]), np.array([2.0, 2.0, 2.0])]
    query = [np.array([1.0, 1.0, 1.0])]
    for order in ([0, 1], [1, 0]):
        clf = DTWNearestTemplate().fit([train[i] for i in order], ["x", "y"])
        dist, idx = clf.kneighbors(query)
        assert_array_equal(idx, [[0]])
        assert dist[0, 0] == pytest.approx(np.sqrt(3.0))


@pytest.mark.kernels
@pytest.mark.parametrize("n_neighbors", [1, 3])
def test_kneighbors_without_x_excludes_self(n_neighbors, search_way):
    rng = np.random.default_rng(2)
    train = random_trials(rng, 12)
    clf = DTWNearestTemplate(n_neighbors=n_neighbors).fit(train, rng.integers(0, 2, 12))
    dist, idx = clf.kneighbors()
    D = cdist_dtw(train)
    np.fill_diagonal(D, np.inf)
    ref_idx = np.argsort(D, axis=1, kind="stable")[:, :n_neighbors]
    assert_array_equal(idx, ref_idx)
    assert_array_equal(dist, np.take_along_axis(D, ref_idx, axis=1))
    assert not (idx == np.arange(12)[:, None]).any()


def test_kneighbors_return_distance_false():
    rng = np.random.default_rng(3)
    train = random_trials(rng, 6)
    clf = DTWNearestTemplate().fit(train, [0, 1] * 3)
    idx = clf.kneighbors(train[:2], n_neighbors=2, return_distance=False)
    assert idx.shape == (2, 2)
    assert_array_equal(idx[:, 0], [0, 1])


def test_predict_proba_uniform_votes():
    rng = np.random.default_rng(4)
    train, test = random_trials(rng, 20), random_trials(rng, 8)
    y = rng.choice(["p", "q", "r"], 20)
    clf = DTWNearestTemplate(n_neighbors=5).fit(train, y)
    _, idx = brute_force(train, test, 5)
    expected = np.stack([[np.mean(y[row] == c) for c in clf.classes_] for row in idx])
    assert_allclose(clf.predict_proba(test), expected)
    assert_array_equal(clf.predict(test), clf.classes_[np.argmax(expected, axis=1)])


def test_predict_proba_distance_weights():
    rng = np.random.default_rng(5)
    train, test = random_trials(rng, 20), random_trials(rng, 8)
    y = rng.integers(0, 2, 20)
    clf = DTWNearestTemplate(n_neighbors=4, weights="distance").fit(train, y)
    dist, idx = brute_force(train, test, 4)
    w = 1.0 / dist
    expected = np.stack(
        [[w[i][y[idx[i]] == c].sum() for c in (0, 1)] for i in range(len(test))]
    )
    expected /= expected.sum(axis=1, keepdims=True)
    assert_allclose(clf.predict_proba(test), expected)


def test_predict_proba_distance_weights_zero_distance_votes_alone():
    train = [
        np.array([0.0, 1.0, 2.0]),
        np.array([5.0, 5.0, 5.0]),
        np.array([0.0, 1.0, 2.0]),
    ]
    clf = DTWNearestTemplate(n_neighbors=3, weights="distance").fit(train, [0, 1, 0])
    assert_array_equal(clf.predict_proba([train[0]]), [[1.0, 0.0]])


def test_predict_proba_one_neighbour_is_one_hot():
    rng = np.random.default_rng(6)
    train, test = random_trials(rng, 10), random_trials(rng, 5)
    clf = DTWNearestTemplate().fit(train, rng.integers(0, 3, 10))
    proba = clf.predict_proba(test)
    assert_array_equal(proba.sum(axis=1), 1.0)
    assert_array_equal(clf.classes_[proba.argmax(axis=1)], clf.predict(test))
    assert set(np.unique(proba)) <= {0.0, 1.0}


def test_vote_tie_goes_to_first_class():
    train = [np.zeros(3), np.ones(3) * 2]
    clf = DTWNearestTemplate(n_neighbors=2).fit(train, ["b", "a"])
    assert_array_equal(clf.predict([np.ones(3)]), ["a"])  # classes_ = [a, b]


def test_score_is_accuracy():
    rng = np.random.default_rng(7)
    train, test = random_trials(rng, 10), random_trials(rng, 6)
    y = rng.integers(0, 2, 10)
    y_test = rng.integers(0, 2, 6)
    clf = DTWNearestTemplate().fit(train, y)
    assert clf.score(test, y_test) == np.mean(clf.predict(test) == y_test)


def test_variable_length_multivariate_queries(search_way):
    rng = np.random.default_rng(8)
    train = random_trials(rng, 8, channels=3, lengths=(10, 40))
    test = random_trials(rng, 4, channels=3, lengths=(2, 60))
    clf = DTWNearestTemplate(window=0.5).fit(train, [0, 1] * 4)
    _, ref_idx = brute_force(train, test, 1, window=0.5)
    assert_array_equal(clf.kneighbors(test, return_distance=False), ref_idx)


def test_forms_of_input_agree():
    rng = np.random.default_rng(9)
    X2d = rng.normal(size=(10, 20))
    y = rng.integers(0, 2, 10)
    as_list = [row[:, None] for row in X2d]
    as_3d = X2d[:, :, None]
    preds = [DTWNearestTemplate().fit(X, y).predict(X) for X in (X2d, as_list, as_3d)]
    assert_array_equal(preds[0], preds[1])
    assert_array_equal(preds[0], preds[2])


def test_n_jobs_same_result(search_way):
    rng = np.random.default_rng(10)
    train, test = random_trials(rng, 30), random_trials(rng, 17)
    y = rng.integers(0, 3, 30)
    for k in (1, 3):
        one = DTWNearestTemplate(n_neighbors=k, n_jobs=1).fit(train, y)
        two = DTWNearestTemplate(n_neighbors=k, n_jobs=2).fit(train, y)
        d1, i1 = one.kneighbors(test)
        d2, i2 = two.kneighbors(test)
        assert_array_equal(i1, i2)
        assert_array_equal(d1, d2)


def test_pickle_round_trip_same_predictions():
    rng = np.random.default_rng(11)
    train, test = random_trials(rng, 10), random_trials(rng, 5)
    clf = DTWNearestTemplate(window=2).fit(train, rng.integers(0, 2, 10))
    clone = pickle.loads(pickle.dumps(clf))
    assert_array_equal(clone.predict(test), clf.predict(test))
    assert_array_equal(clone.kneighbors(test)[0], clf.kneighbors(test)[0])


def test_skops_round_trip_trusts_only_the_estimator():
    sio = pytest.importorskip("skops.io")
    rng = np.random.default_rng(16)
    train, test = random_trials(rng, 8), random_trials(rng, 4)
    clf = DTWNearestTemplate(n_neighbors=3).fit(train, rng.integers(0, 2, 8))
    data = sio.dumps(clf)
    untrusted = sio.get_untrusted_types(data=data)
    assert untrusted == ["sksew.neighbors._dtw_template.DTWNearestTemplate"]
    loaded = sio.loads(data, trusted=untrusted)
    assert_array_equal(loaded.predict_proba(test), clf.predict_proba(test))


def test_read_only_templates_work():
    rng = np.random.default_rng(12)
    train = random_trials(rng, 6)
    for t in train:
        t.setflags(write=False)
    clf = DTWNearestTemplate().fit(train, [0, 1] * 3)
    for t in clf.templates_:
        t.setflags(write=False)
    assert_array_equal(clf.predict(train), [0, 1] * 3)


def test_grid_search_over_window():
    rng = np.random.default_rng(13)
    X = random_trials(rng, 24, channels=1, lengths=(15, 25))
    y = np.repeat([0, 1], 12)
    X = [x + 3.0 * label for x, label in zip(X, y)]
    search = GridSearchCV(
        DTWNearestTemplate(), {"window": [None, 0, 2, 0.1]}, cv=3
    ).fit(X, y)
    assert search.best_params_["window"] in (None, 0, 2, 0.1)
    assert len(search.cv_results_["mean_test_score"]) == 4
    assert search.score(X, y) == 1.0


def test_cross_val_score_on_list_of_trials():
    rng = np.random.default_rng(14)
    X = random_trials(rng, 20, channels=2, lengths=(10, 30))
    y = np.repeat(["low", "high"], 10)
    X = [x + (100.0 if label == "high" else 0.0) for x, label in zip(X, y)]
    scores = cross_val_score(DTWNearestTemplate(window=3), X, y, cv=StratifiedKFold(4))
    assert scores.shape == (4,)
    assert_array_equal(scores, 1.0)


def test_pipeline_after_calibrator_and_low_pass_filter():
    preprocessing = pytest.importorskip("sksew.preprocessing")
    from sklearn.frozen import FrozenEstimator

    rng = np.random.default_rng(15)
    force = np.linspace(0.0, 15.0, 301)
    raw = -8.0 * np.log1p(-force / 20.0)
    cal = preprocessing.FingerWidthCalibrator().fit([raw[:, None]], [force])
    t = np.arange(200) / 100.0
    X, y = [], []
    for i in range(12):
        several = i % 2 == 1
        f = 5 * np.sin(np.pi * t / 2) + (2 * np.sin(6 * np.pi * t) if several else 0)
        f = np.clip(f + rng.normal(0, 0.2, 200), 0, 14)
        X.append(-8.0 * np.log1p(-f / 20.0)[:, None])
        y.append("several" if several else "one")
    pipe = make_pipeline(
        FrozenEstimator(cal),
        preprocessing.LowPassFilter(4.0, fs=100.0),
        DTWNearestTemplate(window=0.1),
    )
    scores = cross_val_score(pipe, X, np.array(y), cv=StratifiedKFold(3))
    assert_array_equal(scores, 1.0)
    pipe.fit(X, y)
    assert pipe[-1].n_channels_in_ == 1


# --------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------
def test_fit_nan_inside_trial_raises():
    X = [np.zeros((5, 1)), np.array([[0.0], [np.nan], [1.0]])]
    with pytest.raises(ValueError, match=r"Trial 1 contains NaN at frame 1"):
        DTWNearestTemplate().fit(X, [0, 1])


def test_predict_nan_inside_trial_raises():
    clf = DTWNearestTemplate().fit([np.zeros((5, 1)), np.ones((5, 1))], [0, 1])
    with pytest.raises(ValueError, match=r"Trial 0 contains NaN at frame 2"):
        clf.predict([np.array([[0.0], [1.0], [np.nan], [1.0]])])


def test_fit_zero_length_trial_raises():
    with pytest.raises(ValueError, match=r"Trial 1 has no frames"):
        DTWNearestTemplate().fit([np.zeros((5, 2)), np.zeros((0, 2))], [0, 1])


def test_predict_zero_length_trial_raises():
    clf = DTWNearestTemplate().fit([np.zeros((5, 2)), np.ones((5, 2))], [0, 1])
    with pytest.raises(ValueError, match=r"Trial 0 has no frames"):
        clf.predict([np.zeros((0, 2))])


def test_predict_channel_mismatch_raises():
    clf = DTWNearestTemplate().fit([np.zeros((5, 2)), np.ones((5, 2))], [0, 1])
    with pytest.raises(
        ValueError,
        match=r"X has 3 channel\(s\), but DTWNearestTemplate was fitted "
        r"with 2 channel\(s\)",
    ):
        clf.predict([np.zeros((5, 3))])


def test_fit_window_larger_than_trials_raises():
    with pytest.raises(ValueError, match=r"window=50 frames is larger than the long"):
        DTWNearestTemplate(window=50).fit([np.zeros(10), np.ones(12)], [0, 1])


def test_predict_window_larger_than_every_trial_raises():
    clf = DTWNearestTemplate(window=12).fit([np.zeros(10), np.ones(12)], [0, 1])
    clf.predict([np.zeros(5)])  # the band fits the templates
    clf.set_params(window=13)
    with pytest.raises(ValueError, match=r"longest trial \(12 frames\)"):
        clf.predict([np.zeros(5)])


def test_short_query_against_narrow_band_is_defined(search_way):
    # The band widens with the length difference (tslearn's convention), so
    # no query is too short for a band: a 1-frame query still has a path.
    train = [np.zeros((30, 1)), np.ones((30, 1))]
    clf = DTWNearestTemplate(window=0).fit(train, [0, 1])
    dist, idx = clf.kneighbors([np.array([[0.9]])])
    assert_array_equal(idx, [[1]])
    assert dist[0, 0] == pytest.approx(np.sqrt(30 * 0.01))


def test_n_neighbors_larger_than_templates_raises():
    clf = DTWNearestTemplate(n_neighbors=3).fit([np.zeros(4), np.ones(4)], [0, 1])
    with pytest.raises(ValueError, match=r"Expected n_neighbors <= n_templates = 2"):
        clf.predict([np.zeros(4)])


def test_kneighbors_without_x_needs_two_templates():
    clf = DTWNearestTemplate().fit([np.zeros(4)], [0])
    with pytest.raises(ValueError, match=r"n_neighbors <= n_templates - 1 = 0"):
        clf.kneighbors()


def test_kneighbors_bad_n_neighbors_raises():
    clf = DTWNearestTemplate().fit([np.zeros(4), np.ones(4)], [0, 1])
    with pytest.raises(ValueError, match=r"n_neighbors must be a positive int; got 0"):
        clf.kneighbors([np.zeros(4)], n_neighbors=0)


def test_fit_without_y_raises():
    with pytest.raises(ValueError, match=r"requires y to be passed"):
        DTWNearestTemplate().fit([np.zeros(4), np.ones(4)], None)


def test_bad_window_parameter_raises():
    with pytest.raises(ValueError, match=r"The 'window' parameter of DTWNearestTemp"):
        DTWNearestTemplate(window=1.5).fit([np.zeros(4), np.ones(4)], [0, 1])


@pytest.mark.parametrize("method", ["predict", "predict_proba", "kneighbors"])
def test_methods_before_fit_raise_scikit_learns_error(method):
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError, match="DTWNearestTemplate instance is not fit"):
        getattr(DTWNearestTemplate(), method)([np.zeros(4)])
