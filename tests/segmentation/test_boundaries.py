"""Regime boundary refinement: kernel change-point split against brute force."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.segmentation._boundaries import kernel_split, refine_change_points
from sksew.segmentation._boundaries_kernels import gram_row_sums


def _rbf_cost(Z, gamma):
    """Kernel cost of one segment, from its Gram matrix (the textbook form)."""
    d2 = ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1)
    gram = np.exp(-gamma * d2)
    return Z.shape[0] - gram.sum() / Z.shape[0]


def _brute_split(Z, lo, hi, first, last):
    W = Z[lo:hi]
    d2 = ((W[:, None, :] - W[None, :, :]) ** 2).sum(-1)
    gamma = 1.0 / np.median(d2[np.triu_indices(hi - lo, 1)])
    costs = [
        _rbf_cost(Z[lo:t], gamma) + _rbf_cost(Z[t:hi], gamma)
        for t in range(first, last + 1)
    ]
    best = int(np.argmin(costs))
    return first + best, _rbf_cost(W, gamma) - costs[best]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_split_matches_the_brute_force_cost(seed):
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(40, 2))
    Z[23:] += 1.5
    t, gain = kernel_split(Z, 3, 37, 6, 33)
    t_ref, gain_ref = _brute_split(Z, 3, 37, 6, 33)
    assert t == t_ref
    assert_allclose(gain, gain_ref, rtol=1e-10)


def test_kernel_split_finds_a_change_of_distribution_not_of_mean():
    rng = np.random.default_rng(0)
    # Same mean and variance on both sides: values of +-1 against a normal.
    left = rng.choice([-1.0, 1.0], 120) + 0.05 * rng.normal(size=120)
    right = rng.normal(size=120)
    Z = np.r_[left, right][:, None]
    t, gain = kernel_split(Z, 0, 240, 20, 220)
    assert abs(t - 120) <= 5
    assert gain > 0


def test_refine_moves_a_displaced_boundary_to_the_change():
    rng = np.random.default_rng(1)
    Z = np.r_[rng.normal(0, 1, (100, 3)), rng.normal(2, 1, (100, 3))]
    refined = refine_change_points(Z, [0, 125, 200], window=30, min_size=5)
    assert abs(int(refined[1]) - 100) <= 2
    assert refined[0] == 0 and refined[-1] == 200


def test_refine_keeps_window_and_min_size():
    rng = np.random.default_rng(2)
    Z = np.r_[rng.normal(0, 1, (100, 1)), rng.normal(3, 1, (100, 1))]
    # The change lies 15 frames away: a window of 10 moves the boundary by 10.
    # moves toward it, by at most 10
    edges = refine_change_points(Z, [0, 115, 200], 10, 1)
    assert 105 <= edges[1] <= 108
    # The next boundary at 105 keeps 20 frames: the first stops at 85 ...
    edges = refine_change_points(Z, [0, 80, 105, 200], 50, 20)
    assert edges[1] <= 85
    assert np.all(np.diff(edges) >= 20)
    # ... and a zero window or a single run changes nothing.
    assert_array_equal(refine_change_points(Z, [0, 140, 200], 0, 1), [0, 140, 200])
    assert_array_equal(refine_change_points(Z, [0, 200], 10, 1), [0, 200])


@pytest.mark.parametrize("reach", [None, 11, 40])
def test_refine_compares_the_frames_within_reach(reach):
    # The move is the best split of the frames within `reach` (default four
    # windows) on either side, clipped to the neighbouring change points.
    rng = np.random.default_rng(4)
    Z = np.r_[rng.normal(0, 1, (90, 2)), rng.normal(0.8, 1.5, (110, 2))]
    b, window = 100, 10
    span = 4 * window if reach is None else reach
    gains = kernel_split(Z, b - span, b + span, b - window, b + window, all_splits=True)
    expected = b - window + int(np.argmax(gains))
    edges = refine_change_points(Z, [0, b, 200], window, 1, reach=reach)
    assert edges[1] == expected
    clipped = refine_change_points(Z, [0, 80, b, 130, 200], window, 1, reach=reach)
    gains = kernel_split(
        Z,
        max(int(clipped[1]), b - span),  # the previous one, already moved
        min(130, b + span),
        b - window,
        b + window,
        all_splits=True,
    )
    assert clipped[2] == b - window + int(np.argmax(gains))
    if reach is None:  # four windows, not two: here the last change differs
        wide = refine_change_points(Z, [0, 80, b, 130, 200], window, 1, reach=40)
        narrow = refine_change_points(Z, [0, 80, b, 130, 200], window, 1, reach=20)
        assert_array_equal(clipped, wide)
        assert not np.array_equal(clipped, narrow)


def test_refine_reach_is_at_least_one_frame_beyond_the_window():
    rng = np.random.default_rng(6)
    Z = np.r_[rng.normal(0, 1, (90, 2)), rng.normal(2, 1, (110, 2))]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0 / 0 from an empty side
        short = refine_change_points(Z, [0, 100, 200], 10, 1, reach=3)
    assert_array_equal(short, refine_change_points(Z, [0, 100, 200], 10, 1, reach=11))


def test_refine_leaves_its_input_alone_and_is_deterministic():
    rng = np.random.default_rng(3)
    Z = rng.normal(size=(150, 2))
    edges = np.array([0, 40, 90, 150])
    a = refine_change_points(Z, edges, 20, 5)
    b = refine_change_points(Z, edges, 20, 5)
    assert_array_equal(edges, [0, 40, 90, 150])
    assert_array_equal(a, b)


@pytest.mark.kernels
@pytest.mark.parametrize("shape", [(1, 2), (2, 1), (9, 3)])
def test_gram_row_sums_match_the_gram_matrix(shape):
    rng = np.random.default_rng(5)
    Z = rng.normal(size=shape)
    gram = np.exp(-0.7 * ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1))
    below, above = gram_row_sums(Z, 0.7)
    assert_allclose(below, np.tril(gram, -1).sum(axis=1), rtol=1e-12, atol=0)
    assert_allclose(above, np.triu(gram, 1).sum(axis=1), rtol=1e-12, atol=0)


def test_kernel_split_matches_the_full_gram_matrix():
    # 700 frames, the kernel's row sums against the whole matrix held at once.
    rng = np.random.default_rng(4)
    Z = rng.normal(size=(700, 2))
    Z[430:] *= 2.0
    d2 = ((Z[:, None, :] - Z[None, :, :]) ** 2).sum(-1)
    gram = np.exp(-d2 / np.median(d2[np.triu_indices(700, 1)]))
    cum = np.zeros((701, 701))
    cum[1:, 1:] = gram.cumsum(0).cumsum(1)
    t = np.arange(10, 691)
    score = cum[t, t] / t + (cum[700, 700] - 2 * cum[t, 700] + cum[t, t]) / (700 - t)
    split, gain = kernel_split(Z, 0, 700, 10, 690)
    assert split == t[np.argmax(score)]
    assert_allclose(gain, score.max() - cum[700, 700] / 700, rtol=1e-10)
    assert abs(split - 430) <= 10


def test_refine_keeps_a_change_point_the_frames_do_not_place():
    # No change in the frames: the best split gains little over the given one,
    # so with the price of a move (log n) the change point stays.
    rng = np.random.default_rng(5)
    Z = rng.normal(size=(200, 2))
    assert_array_equal(
        refine_change_points(Z, [0, 100, 200], 40, 5, np.log(200)), [0, 100, 200]
    )
    moved = refine_change_points(Z, [0, 100, 200], 40, 5)
    assert moved[1] != 100  # without the price it chases noise
