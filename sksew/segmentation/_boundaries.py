"""Boundary refinement: move class changes to where the hands stand still."""

import numpy as np

from sksew.segmentation._gphsmm_gibbs import Segments

__all__ = ["refine_boundaries", "stillness"]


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
