"""DTW on values whose costs overflow, and pruned 1-NN across thread counts."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import cdist_dtw, dtw
from sksew.metrics._dtw import _nearest_template, _pow2_scale, _split_rows
from sksew.neighbors import DTWNearestTemplate

# A power of two: scaling by it is exact, so distances scale exactly too.
# Squared differences of values of 1e157 (> sqrt(max float)) overflow.
BIG = 2.0**522


def ragged(rng, n_trials, lengths, d):
    return [
        rng.normal(size=(int(n), d)).cumsum(axis=0)
        for n in rng.integers(*lengths, n_trials)
    ]


def test_pow2_scale_is_a_power_of_two_below_the_peak():
    s = _pow2_scale([np.array([3.0, -5.0]), np.array([1e300])])
    assert s * 1e300 < 1.0 <= 2 * s * 1e300
    assert np.frexp(s)[0] == 0.5
    assert _pow2_scale([np.zeros(3)]) == 1.0


@pytest.mark.parametrize("multivariate", ["dependent", "independent"])
@pytest.mark.parametrize("window", [None, 2, 0.3])
def test_dtw_overflowing_costs_are_exact(window, multivariate):
    rng = np.random.default_rng(0)
    a, b = ragged(rng, 2, (5, 20), 2)
    kw = dict(window=window, multivariate=multivariate)
    assert dtw(a * BIG, b * BIG, **kw) == dtw(a, b, **kw) * BIG


@pytest.mark.parametrize("symmetric", [False, True])
def test_cdist_dtw_overflowing_costs_are_exact(symmetric, search_way):
    rng = np.random.default_rng(1)
    xs = ragged(rng, 5, (5, 20), 1)
    ys = None if symmetric else ragged(rng, 7, (5, 20), 1)
    # One trial overflows against every other; the rest stay finite.
    xs[2] = xs[2] * BIG
    got = cdist_dtw(xs, ys, window=0.5)
    want = [[dtw(a, b, window=0.5) for b in (xs if symmetric else ys)] for a in xs]
    assert np.isfinite(got).all()
    assert_array_equal(got, want)


@pytest.mark.parametrize("n_neighbors", [1, 3])
def test_nearest_template_all_costs_overflow_gives_the_true_neighbour(
    n_neighbors, search_way
):
    # Regression: every cost inf used to give index -1, distance inf and the
    # label of the last template.
    rng = np.random.default_rng(2)
    train = ragged(rng, 12, (8, 20), 2)
    y = np.arange(12) % 3
    test = ragged(rng, 6, (8, 20), 2)
    clf = DTWNearestTemplate(n_neighbors=n_neighbors, window=0.2).fit(train, y)
    big = DTWNearestTemplate(n_neighbors=n_neighbors, window=0.2)
    big.fit([t * BIG for t in train], y)
    dist, idx = clf.kneighbors(test)
    dist_big, idx_big = big.kneighbors([t * BIG for t in test])
    assert_array_equal(idx_big, idx)
    assert_array_equal(dist_big, dist * BIG)
    assert_array_equal(big.predict([t * BIG for t in test]), clf.predict(test))


def test_nearest_template_overflow_for_some_queries_only(search_way):
    rng = np.random.default_rng(3)
    train = ragged(rng, 8, (8, 20), 1)
    test = ragged(rng, 4, (8, 20), 1)
    exclude = np.full(len(test), -1, dtype=np.int64)
    ref_d, ref_i = _nearest_template(test, train, -1, 0.0, False, exclude, 1)
    test[1] = test[1] * BIG
    d, i = _nearest_template(test, train, -1, 0.0, False, exclude, 1)
    assert (i >= 0).all() and np.isfinite(d).all()
    assert_array_equal(np.delete(i, 1), np.delete(ref_i, 1))
    assert_array_equal(np.delete(d, 1), np.delete(ref_d, 1))
    brute = [dtw(test[1], t) for t in train]
    assert i[1] == int(np.argmin(brute)) and d[1] == min(brute)


@pytest.mark.parametrize("window", [None, 0.1])
def test_pruned_nearest_template_equal_across_n_jobs(window, search_way):
    # Ragged queries of repeated lengths (strided blocks), with exact ties:
    # duplicated templates and queries equal to a template.
    rng = np.random.default_rng(4)
    train = ragged(rng, 40, (10, 30), 2)
    train += [t.copy() for t in train[:5]]
    y = rng.integers(0, 4, len(train))
    test = ragged(rng, 70, (10, 30), 2) + [t.copy() for t in train[:6]]
    base = DTWNearestTemplate(window=window, n_jobs=1).fit(train, y)
    d1, i1 = base.kneighbors(test)
    s1, j1 = base.kneighbors()
    assert_array_equal(i1[-6:-1, 0], np.arange(5))  # ties go to the lower index
    for n_jobs in (2, 3, -1):
        clf = DTWNearestTemplate(window=window, n_jobs=n_jobs).fit(train, y)
        d, i = clf.kneighbors(test)
        assert_array_equal(d, d1)
        assert_array_equal(i, i1)
        s, j = clf.kneighbors()
        assert_array_equal(s, s1)
        assert_array_equal(j, j1)


def test_pruned_nearest_template_equals_full_matrix(search_way):
    rng = np.random.default_rng(5)
    train = ragged(rng, 30, (10, 40), 1)
    test = ragged(rng, 25, (10, 40), 1)
    exclude = np.full(len(test), -1, dtype=np.int64)
    d, i = _nearest_template(test, train, 3, 0.0, False, exclude, 2)
    full = cdist_dtw(test, train, window=3)
    assert_array_equal(i, np.argmin(full, axis=1))
    assert_array_equal(d, full.min(axis=1))


@pytest.mark.parametrize("n_rows", [1, 3, 40, 1029])
def test_guided_blocks_cover_rows_large_first_small_last(n_rows):
    rng = np.random.default_rng(5)
    weights = rng.uniform(1.0, 3.0, n_rows)
    n_workers, blocks = _split_rows(n_rows, 2, weights)
    assert n_workers == 2
    starts = [lo for lo, _ in blocks]
    ends = [hi for _, hi in blocks]
    assert starts[0] == 0 and ends[-1] == n_rows and starts[1:] == ends[:-1]
    assert all(hi > lo for lo, hi in blocks)
    cost = [weights[lo:hi].sum() for lo, hi in blocks]
    if n_rows >= 40:
        # The last blocks are small: little idle time when costs differ.
        assert max(cost[-3:]) < cost[0] / 3
        assert max(cost[-3:]) < 2 * weights.sum() / (4 * 4 * 2) + weights.max()
