"""The compiled kernels of the split moves' cut alignment and of the greedy
moves' pooled bound against their NumPy references."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sksew.segmentation._gphsmm_moves import pooled_evidence_bound
from sksew.segmentation._gphsmm_moves_kernels import pooled_bound_batch
from sksew.segmentation._gphsmm_split import (
    _align_cuts_numpy,
    _segment_curves,
    align_cuts,
)

pytestmark = pytest.mark.kernels


def _case(seed, n, n_index, n_features, min_length, n_starts):
    """Segments of random lengths (a few too short to cut) whose frames are
    two noisy motions, each cut at a random place, and random starting cuts."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(min_length, n_index + 1, size=n)
    lengths[: max(1, n // 5)] = rng.integers(
        min_length, 2 * min_length, size=max(1, n // 5)
    )
    head = np.cumsum(rng.normal(size=(n_index, n_features)), axis=0)
    tail = np.cumsum(rng.normal(size=(n_index, n_features)), axis=0)
    packed, starts, offset = [], [], 0
    for length in lengths:
        cut = int(rng.integers(1, length)) if length > 1 else 1
        frames = np.concatenate([head[:cut], tail[: length - cut]])
        packed.append(frames + 0.1 * rng.normal(size=frames.shape))
        starts.append(offset)
        offset += length
    curves, mask = _segment_curves(
        np.concatenate(packed), np.array(starts), lengths, n_index
    )
    cuts = rng.integers(0, n_index + 3, size=(n_starts, n))
    return curves, mask, cuts


@pytest.mark.parametrize(
    "seed, n, n_index, n_features, min_length, n_starts, n_iter",
    [
        (0, 12, 30, 2, 4, 6, 3),
        (1, 8, 16, 1, 3, 3, 1),
        (2, 20, 40, 3, 6, 4, 8),
        (3, 1, 10, 2, 2, 3, 3),
        (4, 7, 12, 1, 5, 5, 3),  # most segments too short to cut
    ],
)
def test_align_cuts_matches_the_numpy_reference(
    seed, n, n_index, n_features, min_length, n_starts, n_iter
):
    curves, mask, cuts = _case(seed, n, n_index, n_features, min_length, n_starts)
    got_cuts, got_error = align_cuts(curves, mask, cuts, min_length, n_iter)
    ref_cuts, ref_error = _align_cuts_numpy(curves, mask, cuts, min_length, n_iter)
    # The public function's small-case path is that NumPy version.
    small = align_cuts(curves, mask, cuts, min_length, n_iter, compiled=False)
    np.testing.assert_array_equal(small[0], ref_cuts)
    np.testing.assert_array_equal(small[1], ref_error)
    np.testing.assert_array_equal(got_cuts, ref_cuts)
    assert_allclose(got_error, ref_error, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("compiled", [True, False])
def test_align_cuts_leaves_its_input_alone(compiled):
    curves, mask, cuts = _case(0, 8, 20, 2, 3, 3)
    before = cuts.copy()
    align_cuts(curves, mask, cuts, 3, compiled=compiled)
    np.testing.assert_array_equal(cuts, before)


def test_pooled_bound_batch_matches_pooled_evidence_bound():
    """The compiled bound of rows picked by index equals the NumPy bound of
    the gathered rows (empty indices on either side, rows from both
    tables)."""
    rng = np.random.default_rng(5)
    m, n_classes, n_index, n_features, n = 6, 4, 9, 2, 30

    def table(rows):
        counts = rng.integers(0, 4, size=(rows, n_index)).astype(float)
        sums = rng.normal(size=(rows, n_index, n_features)) * counts[..., None]
        sumsq = (sums**2).sum(axis=2) / np.maximum(counts, 1) + 0.3 * counts
        return counts, sums, sumsq

    rows, base = table(m), table(n_classes)
    a_row = rng.integers(0, m, size=n)
    b_row = rng.integers(-1, m, size=n)
    b_row[:5] = -1
    b_class = rng.integers(0, n_classes, size=n)
    out = np.empty(n)
    pooled_bound_batch(*rows, *base, a_row, b_row, b_class, 3.0, out)
    has = b_row >= 0
    b_stats = [
        np.where(has.reshape(-1, *[1] * (r.ndim - 1)), r[b_row], q[b_class])
        for r, q in zip(rows, base)
    ]
    want = pooled_evidence_bound(*(r[a_row] for r in rows), *b_stats, 3.0)
    assert_allclose(out, want, rtol=1e-12, atol=1e-9)
