"""Tests of the segmentation scores in sksew.metrics."""

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.optimize import linear_sum_assignment
from sklearn.metrics import adjusted_rand_score as sk_ari

from sksew.metrics import (
    adjusted_rand_score,
    boundaries_from_labels,
    boundary_precision_recall_f1,
    covering_score,
    frame_accuracy_score,
    normalized_hamming_distance,
)

# --- slow references -------------------------------------------------------


def _nhd_brute_force(true, pred):
    """NHD by trying every one-to-one map of predicted to true classes."""
    t = np.concatenate(true)
    p = np.concatenate(pred)
    t_cls, p_cls = np.unique(t), np.unique(p)
    best = 0
    # pad true classes with "unmatched" slots so every predicted class gets one
    slots = list(t_cls) + [None] * len(p_cls)
    for perm in itertools.permutations(slots, len(p_cls)):
        hits = sum(
            np.sum((p == pc) & (t == tc))
            for pc, tc in zip(p_cls, perm, strict=True)
            if tc is not None
        )
        best = max(best, hits)
    return 1 - best / t.size


def _tcpdbench_covering(true_cps, pred_cps, n_obs):
    """TCPDBench's set-based covering (metrics.py), for one annotator."""

    def partition(locations):
        parts, current = [], set()
        cps = iter(sorted(set(locations)))
        cp = next(cps, None)
        for i in range(n_obs):
            if i == cp:
                if current:
                    parts.append(current)
                current = set()
                cp = next(cps, None)
            current.add(i)
        parts.append(current)
        return parts

    truth, pred = partition(true_cps), partition(pred_cps)
    total = 0.0
    for r in truth:
        total += len(r) * max(len(r & q) / len(r | q) for q in pred)
    return total / n_obs


def _max_matching(true_b, pred_b, tolerance):
    """Maximum one-to-one matching within tolerance, by assignment."""
    if len(true_b) == 0 or len(pred_b) == 0:
        return 0
    d = np.abs(np.subtract.outer(true_b, pred_b))
    allowed = (d <= tolerance).astype(float)
    rows, cols = linear_sum_assignment(allowed, maximize=True)
    return int(allowed[rows, cols].sum())


def _random_labels(rng, n, n_classes, n_segments):
    cuts = np.sort(rng.choice(np.arange(1, n), n_segments - 1, replace=False))
    seg = rng.integers(0, n_classes, n_segments)
    return np.repeat(seg, np.diff(np.r_[0, cuts, n]))


# --- normalized Hamming distance and frame accuracy ------------------------


def test_nhd_zero_for_relabelled_segmentation():
    true = [np.array([0, 0, 1, 1, 2]), np.array([2, 2, 0])]
    pred = [np.array([7, 7, 3, 3, 1]), np.array([1, 1, 7])]
    assert normalized_hamming_distance(true, pred) == 0.0


def test_nhd_hand_case_pools_trials():
    # true 0 -> pred 5 (2 frames), true 1 -> pred 3 (3 frames); 1 frame wrong of 6
    nhd = normalized_hamming_distance([[0, 0, 1, 1], [1, 1]], [[5, 5, 3, 3], [3, 5]])
    assert_allclose(nhd, 1 / 6)


def test_nhd_extra_predicted_classes_count_as_errors():
    # 3 predicted classes for 2 true ones: class 2 stays unmatched
    assert_allclose(
        normalized_hamming_distance([0, 0, 0, 1, 1, 1], [0, 0, 2, 1, 1, 1]), 1 / 6
    )


def test_nhd_fewer_predicted_classes_count_as_errors():
    assert_allclose(
        normalized_hamming_distance([0, 0, 1, 1, 2, 2], [0, 0, 0, 0, 0, 0]), 4 / 6
    )


def test_nhd_matches_brute_force_on_random_cases():
    rng = np.random.default_rng(0)
    for _ in range(30):
        n_trials = rng.integers(1, 4)
        true = [_random_labels(rng, 30, 3, 5) for _ in range(n_trials)]
        pred = [_random_labels(rng, 30, rng.integers(1, 5), 6) for _ in range(n_trials)]
        assert_allclose(
            normalized_hamming_distance(true, pred), _nhd_brute_force(true, pred)
        )


def test_nhd_accepts_string_labels_and_2d_arrays():
    true = np.array([["a", "a", "b"], ["b", "b", "a"]])
    pred = np.array([[1, 1, 0], [0, 0, 0]])
    assert_allclose(normalized_hamming_distance(true, pred), 1 / 6)


def test_frame_accuracy_is_one_minus_nhd():
    rng = np.random.default_rng(0)
    true = [_random_labels(rng, 40, 3, 6) for _ in range(3)]
    pred = [_random_labels(rng, 40, 4, 8) for _ in range(3)]
    assert_allclose(
        frame_accuracy_score(true, pred), 1 - normalized_hamming_distance(true, pred)
    )


def test_nhd_rejects_different_trial_counts():
    with pytest.raises(ValueError, match=r"same number of trials; got 2 and 1"):
        normalized_hamming_distance([[0, 1], [1, 1]], [[0, 1]])


def test_nhd_rejects_different_trial_lengths():
    with pytest.raises(ValueError, match=r"Trial 1 has 3 true labels but 2 predicted"):
        normalized_hamming_distance([[0, 1], [1, 1, 0]], [[0, 1], [1, 1]])


def test_nhd_rejects_2d_trial():
    with pytest.raises(ValueError, match=r"Trial 0 of labels_pred must be a 1-D"):
        normalized_hamming_distance([[0, 1]], [np.zeros((2, 2))])


def test_nhd_rejects_non_sequence():
    with pytest.raises(TypeError, match=r"'labels_true' parameter .* an array-like"):
        normalized_hamming_distance(3, [0])


def test_nhd_rejects_empty_collection():
    with pytest.raises(ValueError, match=r"at least one trial; got an empty list"):
        normalized_hamming_distance([], [])


# --- adjusted Rand index ---------------------------------------------------


def test_ari_equals_sklearn_on_pooled_frames():
    rng = np.random.default_rng(0)
    true = [_random_labels(rng, n, 3, 5) for n in (20, 35, 50)]
    pred = [_random_labels(rng, n, 4, 7) for n in (20, 35, 50)]
    assert_allclose(
        adjusted_rand_score(true, pred),
        sk_ari(np.concatenate(true), np.concatenate(pred)),
    )


def test_ari_single_array_equals_sklearn():
    assert_allclose(
        adjusted_rand_score([0, 0, 1, 1, 2], [0, 1, 1, 1, 2]),
        sk_ari([0, 0, 1, 1, 2], [0, 1, 1, 1, 2]),
    )


# --- boundaries ------------------------------------------------------------


def test_boundaries_from_labels_hand_case():
    out = boundaries_from_labels([np.array([3, 3, 1, 1, 1, 3]), np.array([0])])
    assert_array_equal(out[0], [2, 5])
    assert_array_equal(out[1], np.array([], dtype=np.int64))


def test_boundary_prf_perfect_with_zero_tolerance():
    true = [[0, 0, 1, 1, 0], [1, 1, 1, 0]]
    assert boundary_precision_recall_f1(true, true, tolerance=0) == (1.0, 1.0, 1.0)


def test_boundary_prf_hand_case_within_tolerance():
    true = [0] * 10 + [1] * 10 + [0] * 10  # boundaries 10, 20
    pred = [0] * 12 + [1] * 3 + [2] * 15  # boundaries 12, 15
    assert boundary_precision_recall_f1(true, pred, tolerance=2) == (0.5, 0.5, 0.5)
    # with tolerance 5, 15 can pair with 20 and 12 with 10
    assert boundary_precision_recall_f1(true, pred, tolerance=5) == (1.0, 1.0, 1.0)


def test_boundary_prf_one_to_one():
    # two predictions near one true boundary: only one is a hit
    true = [0] * 10 + [1] * 10
    pred = [0] * 9 + [1] * 2 + [2] * 9  # boundaries 9 and 11
    p, r, f = boundary_precision_recall_f1(true, pred, tolerance=2)
    assert (p, r) == (0.5, 1.0)
    assert_allclose(f, 2 / 3)


def test_boundary_prf_never_pairs_across_trials():
    true = [[0, 0, 0, 1], [0, 0, 0, 0]]
    pred = [[0, 0, 0, 0], [0, 0, 0, 1]]
    p, r, f = boundary_precision_recall_f1(true, pred, tolerance=3)
    assert (p, r, f) == (0.0, 0.0, 0.0)


def test_boundary_prf_matching_is_maximum_on_random_cases():
    rng = np.random.default_rng(0)
    for _ in range(50):
        true = [_random_labels(rng, 60, 3, rng.integers(2, 10)) for _ in range(2)]
        pred = [_random_labels(rng, 60, 3, rng.integers(2, 14)) for _ in range(2)]
        tol = int(rng.integers(0, 6))
        hits = sum(
            _max_matching(tb, pb, tol)
            for tb, pb in zip(
                boundaries_from_labels(true), boundaries_from_labels(pred), strict=True
            )
        )
        n_true = sum(b.size for b in boundaries_from_labels(true))
        n_pred = sum(b.size for b in boundaries_from_labels(pred))
        p, r, _ = boundary_precision_recall_f1(true, pred, tolerance=tol)
        assert_allclose([p, r], [hits / n_pred, hits / n_true])


def test_boundary_prf_warns_without_predicted_boundaries():
    with pytest.warns(UserWarning, match=r"precision is ill-defined.*no predicted"):
        p, r, f = boundary_precision_recall_f1([0, 0, 1, 1], [0, 0, 0, 0])
    assert (p, r, f) == (0.0, 0.0, 0.0)


def test_boundary_prf_zero_division_one_for_single_segments():
    assert boundary_precision_recall_f1([0, 0, 0], [1, 1, 1], zero_division=1.0) == (
        1.0,
        1.0,
        1.0,
    )


def test_boundary_prf_rejects_negative_tolerance():
    with pytest.raises(
        ValueError,
        match=r"The 'tolerance' parameter of boundary_precision_recall_f1 must be "
        r"an int in the range \[0, inf\)\. Got -1 instead\.",
    ):
        boundary_precision_recall_f1([0, 1], [0, 1], tolerance=-1)


def test_boundary_prf_rejects_float_tolerance():
    with pytest.raises(TypeError, match=r"'tolerance' .* must be an int .* Got 1\.5"):
        boundary_precision_recall_f1([0, 1], [0, 1], tolerance=1.5)


def test_boundary_prf_rejects_bad_zero_division():
    with pytest.raises(
        ValueError,
        match=r"'zero_division' .* must be a str among \{'warn'\} or a float among "
        r"\{0\.0, 1\.0\}\. Got 'nan' instead",
    ):
        boundary_precision_recall_f1([0, 1], [0, 1], zero_division="nan")


# --- covering --------------------------------------------------------------


def test_covering_hand_cases():
    # true [0,50) [50,100); pred [0,40) [40,100): (50*0.8 + 50*50/60) / 100
    assert_allclose(covering_score([50], [40], 100), (40 + 50 * 50 / 60) / 100)
    assert_allclose(covering_score([50], [], 100), 0.5)
    assert_allclose(covering_score([], [50], 100), 0.5)
    assert_allclose(covering_score([30, 60], [30, 60], 100), 1.0)
    # over-segmentation: each true half best covered by a quarter
    assert_allclose(covering_score([50], [25, 50, 75], 100), 0.5)


def test_covering_matches_tcpdbench_on_random_cases():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(5, 120))
        true = rng.integers(0, n + 1, rng.integers(0, 6))
        pred = rng.integers(0, n + 1, rng.integers(0, 8))
        assert_allclose(
            covering_score(true, pred, n), _tcpdbench_covering(true, pred, n)
        )


def test_covering_pools_trials_by_frames():
    expected = (100 * covering_score([50], [40], 100) + 50 * 1.0) / 150
    assert_allclose(covering_score([[50], [10]], [[40], [10]], [100, 50]), expected)


def test_covering_rejects_out_of_range_change_point():
    with pytest.raises(ValueError, match=r"pred_boundaries of trial 0 must lie in"):
        covering_score([5], [11], 10)


def test_covering_rejects_non_integer_change_point():
    with pytest.raises(ValueError, match=r"integer frame indices; got 2.5"):
        covering_score([2.5], [3], 10)


def test_covering_rejects_mismatched_trial_counts():
    with pytest.raises(ValueError, match=r"one entry per trial; got 2, 1 and 2"):
        covering_score([[1], [2]], [[1]], [5, 5])


def test_covering_rejects_bad_length():
    with pytest.raises(
        ValueError, match=r"'n_frames' .* an int in the range \[1, inf\) or an array"
    ):
        covering_score([], [], 0)


def test_covering_rejects_bad_length_of_one_trial():
    with pytest.raises(ValueError, match=r"n_frames of trial 1 must be a positive int"):
        covering_score([[1], [2]], [[1], [2]], [5, 0])


@pytest.mark.parametrize(
    "n_frames, change_points, published",
    [
        (1875, [900], 0.501),  # GunPoint
        (5870, [1400, 2935, 4335], 0.251),  # Ham
        (5155, [1406, 2812, 4218], 0.256),  # EOGHorizontalSignal
    ],
)
def test_covering_reproduces_published_tssb_scores(n_frames, change_points, published):
    # TSSB's published Covering of BinSeg, number of change points unknown, on
    # series where it predicted none: the score of a single segment.
    assert round(covering_score(change_points, [], n_frames), 3) == published
