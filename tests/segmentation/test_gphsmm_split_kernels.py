"""The compiled kernels of the split moves' cut alignment and of the greedy
moves' pooled bound against their NumPy references."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import fft as sp_fft

from sksew.segmentation._gphsmm_moves import pooled_evidence_bound
from sksew.segmentation._gphsmm_moves_kernels import pooled_bound_batch
from sksew.segmentation._gphsmm_split import _segment_curves, align_cuts

pytestmark = pytest.mark.kernels


def _align_cuts_reference(curves, mask, cuts, min_length, n_iter=3):
    """The split's alignment of cuts in NumPy, every cut of every segment
    scored at once (the tail's cross term by FFT): the first version of
    ``align_cuts``, kept as the kernel's reference."""
    n, n_index, _ = curves.shape
    lengths = mask.sum(axis=1)
    cuts = np.clip(cuts, min_length, np.maximum(lengths - min_length, min_length))
    m = np.arange(n_index)
    rows = np.arange(n)[None, :, None]
    # corr[s, i, m] = sum_j curves[i, m + j] . tail[s, j] is entry m + K - 1
    # of the linear convolution of curves[i] with tail[s] reversed; the
    # curves' transform is taken once, the sum over features made before the
    # inverse.
    n_fft = sp_fft.next_fast_len(2 * n_index - 1, real=True)
    spectrum = sp_fft.rfft(curves, n_fft, axis=1)
    power = np.sum(curves**2, axis=2)
    power_cum = np.concatenate([np.zeros((n, 1)), np.cumsum(power, axis=1)], axis=1)
    # Tail power: frames m .. l_i - 1 of segment i.
    rest = power_cum[np.arange(n), lengths][:, None] - power_cum[:, :n_index]
    t_len = lengths[:, None] - m  # tail length of a cut at m
    for _ in range(n_iter):
        head_mask = m < cuts[:, :, None]
        tail_mask = m < (lengths - cuts)[:, :, None]
        tail_idx = np.minimum(cuts[:, :, None] + m, n_index - 1)
        tails = curves[rows, tail_idx] * tail_mask[..., None]
        h_n, t_n = head_mask.sum(axis=1), tail_mask.sum(axis=1)
        head = np.einsum("snk,nkd->skd", head_mask.astype(float), curves)
        head /= np.maximum(h_n, 1)[:, :, None]
        tail = tails.sum(axis=1) / np.maximum(t_n, 1)[:, :, None]
        h_max = np.count_nonzero(h_n, axis=1)[:, None, None]
        t_max = np.count_nonzero(t_n, axis=1)[:, None, None]
        # Cost of cutting segment i at m (head m frames): head error over
        # j < m plus tail error over j < l_i - m.
        head_err = np.cumsum(
            np.sum((curves[None] - head[:, None]) ** 2, axis=3), axis=2
        )
        head_cost = np.concatenate(
            [np.zeros(head_err.shape[:2] + (1,)), head_err[:, :, :-1]], axis=2
        )
        tail_power = np.concatenate(
            [np.zeros((len(cuts), 1)), np.cumsum(np.sum(tail**2, axis=2), axis=1)],
            axis=1,
        )
        product = np.einsum(
            "nfd,sfd->snf", spectrum, sp_fft.rfft(tail[:, ::-1], n_fft, axis=1)
        )
        corr = sp_fft.irfft(product, n_fft, axis=2)[..., n_index - 1 : 2 * n_index - 1]
        tail_cost = (
            rest[None]
            + np.take_along_axis(
                tail_power[:, None, :],
                np.clip(t_len, 0, n_index)[None].repeat(len(cuts), axis=0),
                axis=2,
            )
            - 2.0 * corr
        )
        ok = (m >= min_length) & (t_len >= min_length)
        ok = ok[None] & (m <= h_max) & (t_len[None] <= t_max)
        cost = np.where(ok, head_cost + tail_cost, np.inf)
        cuttable = ok.any(axis=2)
        best = np.where(cuttable, np.argmin(cost, axis=2), cuts)
        error = np.where(cuttable, np.min(cost, axis=2), 0.0).sum(axis=1)
        if np.array_equal(best, cuts):
            break
        cuts = best
    return cuts, error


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
    ref_cuts, ref_error = _align_cuts_reference(curves, mask, cuts, min_length, n_iter)
    np.testing.assert_array_equal(got_cuts, ref_cuts)
    assert_allclose(got_error, ref_error, rtol=1e-9, atol=1e-9)


def test_align_cuts_leaves_its_input_alone():
    curves, mask, cuts = _case(0, 8, 20, 2, 3, 3)
    before = cuts.copy()
    align_cuts(curves, mask, cuts, 3)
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
