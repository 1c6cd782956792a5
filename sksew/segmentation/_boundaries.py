"""Boundary refinement: class changes to where the hands stand still, regime
changes to the best kernel change point nearby."""

import numpy as np
from scipy.spatial.distance import pdist

from sksew.segmentation._gphsmm_gibbs import Segments

__all__ = ["kernel_split", "refine_boundaries", "refine_change_points", "stillness"]


def stillness(positions, half):
    """Displacement between the mean positions of the frames before and after.

    ``d[t] = || mean(x[t:t+h]) - mean(x[t-h:t]) ||`` (windows clipped at the
    trial's ends): about zero in the middle of a stretch of at least ``2 h``
    frames in which the hands stand still, and large during a motion.

    Parameters
    ----------
    positions : ndarray of shape (n_frames, n_channels)
        Positions of one trial.
    half : int
        Half-width ``h`` of the windows, in frames.

    Returns
    -------
    score : ndarray of shape (n_frames,)
        The displacement at every frame.
    """
    n = positions.shape[0]
    csum = np.vstack([np.zeros((1, positions.shape[1])), np.cumsum(positions, 0)])
    t = np.arange(n)
    lo = np.maximum(t - half, 0)
    hi = np.minimum(t + half, n)
    before = (csum[t] - csum[lo]) / np.maximum(t - lo, 1)[:, None]
    after = (csum[hi] - csum[t]) / np.maximum(hi - t, 1)[:, None]
    return np.linalg.norm(after - before, axis=1)


def refine_boundaries(segments, positions, bounds, window):
    """Move every class change to the stillest frame within ``window`` frames.

    Boundaries between segments of different classes are visited from the
    first; each stays where the two segments it separates keep at most
    ``max_length`` frames and at least ``min_length`` (or one frame for a
    segment that has a neighbour of its own class on its other side, as it is
    merged with it). Boundaries inside a run of one class and all classes are
    unchanged.

    Parameters
    ----------
    segments : Segments
        The segmentation of one trial.
    positions : ndarray of shape (n_frames, n_channels)
        The trial's positions, in input units.
    bounds : LengthBounds
        The trial's length bounds.
    window : int
        Half-width of the search window, in frames; ``0`` changes nothing.

    Returns
    -------
    segments : Segments
        The refined segmentation.
    """
    starts, lengths, classes = segments
    kmin, kmax, _ = bounds
    if len(starts) < 2 or window == 0:
        return segments
    score = stillness(positions, max(1, window // 3))
    edges = np.r_[starts, starts[-1] + lengths[-1]]
    same = np.r_[False, classes[1:] == classes[:-1], False]
    for j in np.flatnonzero(~same[1:-1]) + 1:
        left_min = 1 if same[j - 1] else kmin
        right_min = 1 if same[j + 1] else kmin
        lo = max(edges[j] - window, edges[j - 1] + left_min, edges[j + 1] - kmax)
        hi = min(edges[j] + window, edges[j + 1] - right_min, edges[j - 1] + kmax)
        if lo <= hi:
            edges[j] = lo + int(np.argmin(score[lo : hi + 1]))
    return Segments(edges[:-1].copy(), np.diff(edges), classes)


# Most frames in the median heuristic: its cost stays bounded whatever the
# stretch's length.
_MEDIAN_FRAMES = 1000


def kernel_split(Z, lo, hi, first, last, *, all_splits=False):
    """Best single change point of ``Z[lo:hi]`` under the Gaussian-kernel cost.

    The cost of a segment ``S`` is ``sum_{i in S} ||phi(z_i) - mean_S
    phi||²`` in the feature space of the kernel ``k(z, z') = exp(-γ ||z -
    z'||²)`` (the ``"rbf"`` cost of kernel change-point detection, as in
    ruptures), i.e. ``|S| - (1 / |S|) sum_{i, j in S} k(z_i, z_j)``; ``γ`` is
    the inverse median of the squared distances between the frames of
    ``Z[lo:hi]`` (the median heuristic; on every ``ceil(n / 1000)``-th frame
    of a longer stretch). The split ``t`` in ``[first, last]`` minimises the
    cost of ``Z[lo:t]`` plus that of ``Z[t:hi]``: it maximises ``W(lo, t) /
    (t - lo) + W(t, hi) / (hi - t)`` with ``W`` the sums of the Gram matrix
    over the two blocks, from its row sums below and above the diagonal,
    computed pair by pair without holding the matrix (time ``O(n² d)``,
    memory ``O(n)`` for ``n = hi - lo`` frames).

    Parameters
    ----------
    Z : ndarray of shape (n_frames, n_features)
        Frames of one trial.
    lo, hi : int
        The stretch compared, ``0 <= lo < hi <= n_frames``.
    first, last : int
        Range of the split, ``lo < first <= last < hi``.
    all_splits : bool, default=False
        Return the gain of every split in ``[first, last]`` instead.

    Returns
    -------
    t : int
        The best split (the first of equal ones).
    gain : float
        Cost of ``Z[lo:hi]`` as one segment minus the cost of the two.
    gains : ndarray of shape (last - first + 1,)
        Only with `all_splits`: the gain of every split, in place of ``t``
        and ``gain``.
    """
    W = np.ascontiguousarray(Z[lo:hi], dtype=np.float64)
    n = hi - lo
    step = -(-n // _MEDIAN_FRAMES)
    d2 = pdist(W[::step], "sqeuclidean")
    median = np.median(d2) if d2.size else 0.0
    gamma = 1.0 / median if median > 0 else 0.0
    # numba with the first split, not with the GP-HSMM (which imports this)
    from sksew.segmentation._boundaries_kernels import gram_row_sums

    # below[u] = sum_{i < u} k(z_i, z_u), above[u] = sum_{j > u} k(z_u, z_j)
    below, above = gram_row_sums(W, gamma)
    # sums over the blocks [0, t) and [t, n), the diagonal k(z, z) = 1
    left = np.r_[0.0, np.cumsum(2.0 * below + 1.0)]
    right = np.r_[np.cumsum((2.0 * above + 1.0)[::-1])[::-1], 0.0]
    t = np.arange(first, last + 1) - lo
    gains = left[t] / t + right[t] / (n - t) - left[n] / n
    if all_splits:
        return gains
    best = int(np.argmax(gains))
    return int(t[best] + lo), float(gains[best])


def refine_change_points(Z, edges, window, min_size, min_gain=0.0, reach=None):
    """Move every change point to the best split of its neighbourhood.

    The change points ``edges[1:-1]`` are visited from the first; each moves
    by at most `window` frames to the split of :func:`kernel_split` between
    ``edges[j] - reach`` and ``edges[j] + reach`` (clipped to the previous,
    already refined, and the next change point), keeping at least
    `min_size` frames on either side, if that split lowers the kernel cost of
    the stretch by more than `min_gain` below the cost of the split where
    the change point is.

    Parameters
    ----------
    Z : ndarray of shape (n_frames, n_features)
        Frames of one trial.
    edges : ndarray of shape (n_runs + 1,)
        Sorted frame indices: ``0``, the change points, ``n_frames``.
    window : int
        Largest move in frames; ``0`` changes nothing.
    min_size : int
        Fewest frames left between two change points (at least 1).
    min_gain : float, default=0.0
        Least decrease of the kernel cost that moves a change point.
    reach : int, default=None
        Frames compared on either side of a change point (at least
        ``window + 1``); ``None`` means ``4 * window``. The kernel cost
        compares the distributions of the frames on the two sides, which a
        few units per side estimate poorly.

    Returns
    -------
    edges : ndarray of shape (n_runs + 1,)
        The refined edges (a new array).
    """
    edges = np.array(edges, dtype=np.int64)
    min_size = max(1, int(min_size))
    if window <= 0:
        return edges
    # at least one frame beyond the split's range on either side
    reach = 4 * window if reach is None else max(int(reach), window + 1)
    for j in range(1, edges.size - 1):
        b = int(edges[j])
        lo = max(int(edges[j - 1]), b - reach)
        hi = min(int(edges[j + 1]), b + reach)
        first = max(b - window, int(edges[j - 1]) + min_size)
        last = min(b + window, int(edges[j + 1]) - min_size)
        if first > last:
            continue
        gains = kernel_split(Z, lo, hi, first, last, all_splits=True)
        best = int(np.argmax(gains))
        here = gains[b - first] if first <= b <= last else -np.inf
        if gains[best] - here > min_gain:
            edges[j] = first + best
    return edges
