"""The lane kernel of the full DTW matrix against the scalar kernel, bitwise."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw_kernels as K
from sksew.metrics import cdist_dtw, dtw
from sksew.metrics._dtw import _cdist_block
from sksew.utils._trials import pack_trials


def ragged(rng, n_trials, lengths, d):
    return [rng.normal(size=(int(n), d)) for n in rng.integers(*lengths, n_trials)]


def scalar_costs(xs, ys, radius, frac, independent):
    """Accumulated costs from the scalar kernel, one pair at a time."""
    return np.array(
        [[K.dtw_pair(a, b, radius, frac, independent) for b in ys] for a in xs]
    )


@pytest.mark.kernels
@pytest.mark.parametrize("independent", [False, True])
@pytest.mark.parametrize(
    "radius, frac", [(-1, 0.0), (0, 0.0), (2, 0.0), (-1, 0.3), (-1, 1.0)]
)
def test_cdist_block_bitwise_equal_to_scalar_kernel(radius, frac, independent):
    # Ragged lengths, two channels, more templates than lanes and not a
    # multiple of them: chunks mix lengths and the last one repeats a lane.
    rng = np.random.default_rng(0)
    xs = ragged(rng, 3, (2, 14), 2)
    ys = ragged(rng, K.LANES + 5, (1, 14), 2)
    xv, xo = pack_trials(xs)
    yv, yo = pack_trials(ys)
    got = _cdist_block(xv, xo, yv, yo, radius, frac, independent, 0, len(xs), False)
    assert_array_equal(got, scalar_costs(xs, ys, radius, frac, independent))


@pytest.mark.kernels
@pytest.mark.parametrize("radius, frac", [(-1, 0.0), (1, 0.0)])
def test_cdist_block_upper_bitwise_equal_to_scalar_kernel(radius, frac):
    rng = np.random.default_rng(1)
    xs = sorted(ragged(rng, K.LANES + 3, (2, 10), 1), key=len)
    xv, xo = pack_trials(xs)
    got = _cdist_block(xv, xo, xv, xo, radius, frac, False, 2, len(xs), True)
    want = np.triu(scalar_costs(xs, xs, radius, frac, False), k=1)[2:]
    assert_array_equal(got, want)


@pytest.mark.parametrize("multivariate", ["dependent", "independent"])
@pytest.mark.parametrize("window", [None, 3, 0.2])
def test_cdist_dtw_bitwise_equal_to_dtw(window, multivariate, search_way):
    rng = np.random.default_rng(2)
    xs = ragged(rng, 5, (5, 40), 3)
    ys = ragged(rng, 2 * K.LANES + 1, (5, 40), 3)
    got = cdist_dtw(xs, ys, window=window, multivariate=multivariate)
    want = [
        [dtw(a, b, window=window, multivariate=multivariate) for b in ys] for a in xs
    ]
    assert_array_equal(got, want)


@pytest.mark.parametrize("window", [None, 0.1])
def test_cdist_dtw_within_x_bitwise_equal_to_dtw_and_symmetric(window, search_way):
    # The trials are sorted by length inside; the answer is in input order.
    rng = np.random.default_rng(3)
    xs = ragged(rng, K.LANES + 7, (5, 60), 1)
    got = cdist_dtw(xs, window=window)
    want = [[dtw(a, b, window=window) for b in xs] for a in xs]
    assert_array_equal(got, want)
    assert_array_equal(got, got.T)
    assert_array_equal(np.diag(got), 0.0)


def test_cdist_dtw_equal_length_2d_bitwise_equal_to_dtw(search_way):
    rng = np.random.default_rng(4)
    X = rng.normal(size=(4, 50)).cumsum(axis=1)
    Y = rng.normal(size=(K.LANES + 1, 50)).cumsum(axis=1)
    assert_array_equal(cdist_dtw(X, Y), [[dtw(a, b) for b in Y] for a in X])


@pytest.mark.parametrize("symmetric", [False, True])
def test_cdist_dtw_equal_across_n_jobs_cost_weighted_blocks(symmetric, search_way):
    rng = np.random.default_rng(5)
    xs = ragged(rng, 30, (3, 50), 2)
    ys = None if symmetric else ragged(rng, 20, (3, 50), 2)
    one = cdist_dtw(xs, ys, window=0.2, n_jobs=1)
    assert_array_equal(cdist_dtw(xs, ys, window=0.2, n_jobs=2), one)
    assert_array_equal(cdist_dtw(xs, ys, window=0.2, n_jobs=3), one)


@pytest.mark.parametrize("n_y", [1, 3, K.LANES + 4])
def test_cdist_dtw_few_pairs_per_chunk_bitwise_equal_to_dtw(n_y, search_way):
    # Chunks with at most LANES // 4 wanted pairs go one pair at a time.
    rng = np.random.default_rng(6)
    xs = ragged(rng, 3, (5, 30), 2)
    ys = ragged(rng, n_y, (5, 30), 2)
    for multivariate in ("dependent", "independent"):
        got = cdist_dtw(xs, ys, window=0.3, multivariate=multivariate)
        want = [
            [dtw(a, b, window=0.3, multivariate=multivariate) for b in ys] for a in xs
        ]
        assert_array_equal(got, want)
