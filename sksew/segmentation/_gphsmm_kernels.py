"""Numba kernels of the GP hidden semi-Markov model.

Plain arrays in, arrays out; the estimator validates everything. Conventions
shared by all kernels (``T`` frames, ``C`` classes, ``K`` indices, ``D``
features):

* ``Y`` (T, D): the features of one trial (or of one block of a trial).
* ``means`` (C, K, D), ``inv_var`` (C, K), ``log_norm`` (C, K): the Gaussian
  emission of a frame at within-segment index ``i`` under class ``c`` is
  ``log_norm[c, i] - inv_var[c, i] / 2 * ||Y[t] - means[c, i]||**2``.
* ``log_len`` (K + 1,): log prior of a segment length ``k`` (``log_len[k]``);
  only ``kmin <= k <= kmax`` are ever used.
* ``log_start`` (C,), ``log_end`` (C,), ``log_trans`` (C, C): log probability
  that the first segment has class ``c``, that the last one has class ``c``
  (times), and of the transition ``c' -> c`` (``log_trans[c', c]``).
* ``W(s, k, c)``: log probability of the frames before ``s + k`` with the last
  segment ``Y[s:s+k]`` of class ``c``, i.e. the forward variable
  ``alpha[s + k][k][c]`` of the sewing paper's Eq. 1, in log space.

Nothing here stores a (T, K, C) table: the forward pass keeps the ``W`` of the
last ``K`` starts in a ring buffer, and backward sampling recomputes the few
``W`` it needs, so memory is O(T C + K**2 C).
"""

import numpy as np
from numba import njit

__all__ = [
    "backward_sample",
    "forward_filter",
    "segment_log_likelihoods",
    "segment_statistics",
    "viterbi",
]


# Log-sum-exp terms this far below the largest are skipped: each adds less
# than 2e-22 relative, far below float64 resolution even summed over K terms.
_NEGLIGIBLE = -50.0


@njit(cache=True, nogil=True)
def _frame_log_density(Y, t, means, inv_var, log_norm, c, i):
    sq = 0.0
    for d in range(Y.shape[1]):
        r = Y[t, d] - means[c, i, d]
        sq += r * r
    return log_norm[c, i] - 0.5 * inv_var[c, i] * sq


@njit(cache=True, nogil=True)
def _fill_ring(ring, Y, s, g, c, means, inv_var, log_norm, log_len, kmax):
    """Write ``W(s, k, c)`` for ``k = 1..min(kmax, T - s)`` into ``ring``.

    The ring is indexed by the segment's end: ``W(s, k, c)`` goes to
    ``ring[(s + k) % (kmax + 1), c, k]``, so that all segments ending at ``t``
    are read contiguously.
    """
    n_k = min(kmax, Y.shape[0] - s)
    n_slots = kmax + 1
    slot = s % n_slots
    if g == -np.inf:
        for k in range(1, n_k + 1):
            slot += 1
            if slot == n_slots:
                slot = 0
            ring[slot, c, k] = -np.inf
        return
    cum = 0.0
    for k in range(1, n_k + 1):
        slot += 1
        if slot == n_slots:
            slot = 0
        cum += _frame_log_density(Y, s + k - 1, means, inv_var, log_norm, c, k - 1)
        ring[slot, c, k] = cum + log_len[k] + g


@njit(cache=True, nogil=True)
def forward_filter(
    Y, means, inv_var, log_norm, log_len, kmin, kmax, log_start, log_end, log_trans
):
    """Forward filtering of the hidden semi-Markov model in log space.

    Parameters
    ----------
    Y : ndarray of shape (T, D)
        Features of the trial, float64.
    means : ndarray of shape (C, K, D)
        GP predictive mean of each class at each within-segment index.
    inv_var : ndarray of shape (C, K)
        Inverse of the variance the emission density uses.
    log_norm : ndarray of shape (C, K)
        ``-D/2 log(2 pi var)``, the log normaliser of a frame's density.
    log_len : ndarray of shape (K + 1,)
        Log prior of each segment length.
    kmin : int
        Shortest segment in frames (``1 <= kmin``).
    kmax : int
        Longest segment in frames (``kmin <= kmax <= K``).
    log_start : ndarray of shape (C,)
        Log probability of the first segment's class.
    log_end : ndarray of shape (C,)
        Log probability of the last segment's class.
    log_trans : ndarray of shape (C, C)
        Log transition probabilities ``log p(c | c')`` at ``[c', c]``.

    Returns
    -------
    alpha_sum : ndarray of shape (T + 1, C)
        ``log sum_k alpha[t][k][c]``: a segment of class ``c`` ends at frame
        ``t`` (exclusive) and the frames before ``t`` are explained (row 0 is
        ``-inf``).
    start_msg : ndarray of shape (T, C)
        Log probability of the frames before ``s`` and a segment of class
        ``c`` starting at ``s`` (``log_start`` at ``s = 0``, else
        ``logsumexp_c' alpha_sum[s, c'] + log_trans[c', c]``).
    log_marginal : float
        ``log p(Y)``, summed over all segmentations and classes.
    """
    T = Y.shape[0]
    C = means.shape[0]
    kmax = min(kmax, T)
    n_slots = kmax + 1
    ring = np.empty((n_slots, C, kmax + 1))
    alpha_sum = np.full((T + 1, C), -np.inf)
    start_msg = np.full((T, C), -np.inf)
    for s in range(T + 1):
        if s > 0:
            k_hi = min(kmax, s)
            row = ring[s % n_slots]
            for c in range(C):
                m = -np.inf
                for k in range(kmin, k_hi + 1):
                    if row[c, k] > m:
                        m = row[c, k]
                if m == -np.inf:
                    continue
                acc = 0.0
                for k in range(kmin, k_hi + 1):
                    d = row[c, k] - m
                    if d > _NEGLIGIBLE:  # exp(-50) < 2e-22: below float64 eps
                        acc += np.exp(d)
                alpha_sum[s, c] = m + np.log(acc)
        if s == T:
            break
        if s == 0:
            for c in range(C):
                start_msg[0, c] = log_start[c]
        else:
            for c in range(C):
                m = -np.inf
                for cp in range(C):
                    v = alpha_sum[s, cp] + log_trans[cp, c]
                    if v > m:
                        m = v
                if m == -np.inf:
                    continue
                acc = 0.0
                for cp in range(C):
                    acc += np.exp(alpha_sum[s, cp] + log_trans[cp, c] - m)
                start_msg[s, c] = m + np.log(acc)
        for c in range(C):
            _fill_ring(
                ring,
                Y,
                s,
                start_msg[s, c],
                c,
                means,
                inv_var,
                log_norm,
                log_len,
                kmax,
            )
    m = -np.inf
    for c in range(C):
        v = alpha_sum[T, c] + log_end[c]
        if v > m:
            m = v
    if m == -np.inf:
        return alpha_sum, start_msg, -np.inf
    acc = 0.0
    for c in range(C):
        acc += np.exp(alpha_sum[T, c] + log_end[c] - m)
    return alpha_sum, start_msg, m + np.log(acc)


@njit(cache=True, nogil=True)
def backward_sample(
    Y,
    means,
    inv_var,
    log_norm,
    log_len,
    kmin,
    kmax,
    start_msg,
    log_end,
    log_trans,
    rng,
):
    """Draw one segmentation from its posterior, from the last frame back.

    Parameters
    ----------
    Y : ndarray of shape (T, D)
        Features of the trial, float64.
    means : ndarray of shape (C, K, D)
        GP predictive mean of each class at each within-segment index.
    inv_var : ndarray of shape (C, K)
        Inverse of the variance the emission density uses.
    log_norm : ndarray of shape (C, K)
        ``-D/2 log(2 pi var)``, the log normaliser of a frame's density.
    log_len : ndarray of shape (K + 1,)
        Log prior of each segment length.
    kmin : int
        Shortest segment in frames (``1 <= kmin``).
    kmax : int
        Longest segment in frames (``kmin <= kmax <= K``).
    start_msg : ndarray of shape (T, C)
        Second output of :func:`forward_filter` on the same inputs.
    log_end : ndarray of shape (C,)
        Log probability of the last segment's class.
    log_trans : ndarray of shape (C, C)
        Log transition probabilities ``log p(c | c')`` at ``[c', c]``.
    rng : numpy.random.Generator
        Source of the uniform draws.

    Returns
    -------
    starts, lengths, classes : ndarray of shape (n_segments,)
        Int64 segments in time order; ``lengths`` sum to ``T``.
    """
    T = Y.shape[0]
    C = means.shape[0]
    kmax = min(kmax, T)
    n_max = T // kmin + 1
    starts = np.empty(n_max, dtype=np.int64)
    lengths = np.empty(n_max, dtype=np.int64)
    classes = np.empty(n_max, dtype=np.int64)
    w = np.empty((kmax - kmin + 1) * C)
    t = T
    nxt = -1
    n = 0
    while t > 0:
        k_hi = min(kmax, t)
        n_opt = (k_hi - kmin + 1) * C
        m = -np.inf
        for k in range(kmin, k_hi + 1):
            s = t - k
            for c in range(C):
                idx = (k - kmin) * C + c
                g = start_msg[s, c]
                if g == -np.inf:
                    w[idx] = -np.inf
                    continue
                cum = 0.0
                for i in range(k):
                    cum += _frame_log_density(Y, s + i, means, inv_var, log_norm, c, i)
                v = cum + log_len[k] + g
                v += log_end[c] if nxt < 0 else log_trans[c, nxt]
                w[idx] = v
                if v > m:
                    m = v
        total = 0.0
        last = -1
        for idx in range(n_opt):
            e = np.exp(w[idx] - m) if w[idx] > -np.inf else 0.0
            w[idx] = e
            total += e
            if e > 0.0:
                last = idx
        u = rng.random() * total
        acc = 0.0
        pick = last
        for idx in range(n_opt):
            acc += w[idx]
            if acc > u and w[idx] > 0.0:
                pick = idx
                break
        k = kmin + pick // C
        c = pick % C
        starts[n] = t - k
        lengths[n] = k
        classes[n] = c
        n += 1
        t -= k
        nxt = c
    return starts[:n][::-1].copy(), lengths[:n][::-1].copy(), classes[:n][::-1].copy()


@njit(cache=True, nogil=True)
def viterbi(
    Y, means, inv_var, log_norm, log_len, kmin, kmax, log_start, log_end, log_trans
):
    """Most probable segmentation and classes (exact MAP).

    Parameters
    ----------
    Y : ndarray of shape (T, D)
        Features of the trial, float64.
    means : ndarray of shape (C, K, D)
        GP predictive mean of each class at each within-segment index.
    inv_var : ndarray of shape (C, K)
        Inverse of the variance the emission density uses.
    log_norm : ndarray of shape (C, K)
        ``-D/2 log(2 pi var)``, the log normaliser of a frame's density.
    log_len : ndarray of shape (K + 1,)
        Log prior of each segment length.
    kmin : int
        Shortest segment in frames (``1 <= kmin``).
    kmax : int
        Longest segment in frames (``kmin <= kmax <= K``).
    log_start : ndarray of shape (C,)
        Log probability of the first segment's class.
    log_end : ndarray of shape (C,)
        Log probability of the last segment's class.
    log_trans : ndarray of shape (C, C)
        Log transition probabilities ``log p(c | c')`` at ``[c', c]``.

    Returns
    -------
    starts, lengths, classes : ndarray of shape (n_segments,)
        Int64 segments in time order; ``lengths`` sum to ``T``.
    log_prob : float
        Log joint probability of ``Y`` and the returned segmentation
        (``-inf`` when no segmentation of ``T`` frames is possible).
    """
    T = Y.shape[0]
    C = means.shape[0]
    kmax = min(kmax, T)
    n_slots = kmax + 1
    ring = np.empty((n_slots, C, kmax + 1))
    best = np.full((T + 1, C), -np.inf)
    best_k = np.zeros((T + 1, C), dtype=np.int64)
    best_prev = np.full((T, C), -1, dtype=np.int64)
    for s in range(T + 1):
        if s > 0:
            k_hi = min(kmax, s)
            row = ring[s % n_slots]
            for c in range(C):
                m = -np.inf
                arg = 0
                for k in range(kmin, k_hi + 1):
                    v = row[c, k]
                    if v > m:
                        m = v
                        arg = k
                best[s, c] = m
                best_k[s, c] = arg
        if s == T:
            break
        for c in range(C):
            if s == 0:
                g = log_start[c]
            else:
                g = -np.inf
                for cp in range(C):
                    v = best[s, cp] + log_trans[cp, c]
                    if v > g:
                        g = v
                        best_prev[s, c] = cp
            _fill_ring(ring, Y, s, g, c, means, inv_var, log_norm, log_len, kmax)
    log_prob = -np.inf
    c = 0
    for cc in range(C):
        v = best[T, cc] + log_end[cc]
        if v > log_prob:
            log_prob = v
            c = cc
    n_max = T // kmin + 1
    starts = np.empty(n_max, dtype=np.int64)
    lengths = np.empty(n_max, dtype=np.int64)
    classes = np.empty(n_max, dtype=np.int64)
    if log_prob == -np.inf:
        return starts[:0], lengths[:0], classes[:0], log_prob
    t = T
    n = 0
    while t > 0:
        k = best_k[t, c]
        starts[n] = t - k
        lengths[n] = k
        classes[n] = c
        n += 1
        t -= k
        if t > 0:
            c = best_prev[t, c]
    return (
        starts[:n][::-1].copy(),
        lengths[:n][::-1].copy(),
        classes[:n][::-1].copy(),
        log_prob,
    )


@njit(cache=True, nogil=True)
def segment_statistics(Y, starts, lengths, classes, n_classes, n_index):
    """Per-class, per-index counts and sums of the frames of some segments.

    Parameters
    ----------
    Y : ndarray of shape (T, D)
        Features of the trial.
    starts, lengths, classes : ndarray of shape (n_segments,)
        Int64 segments of ``Y``.
    n_classes, n_index : int
        C and K.

    Returns
    -------
    counts : ndarray of shape (C, K)
        Number of frames at within-segment index ``i`` of class ``c``.
    sums : ndarray of shape (C, K, D)
        Sum of those frames.
    sumsq : ndarray of shape (C, K)
        Sum of their squared values over frames and features.
    """
    D = Y.shape[1]
    counts = np.zeros((n_classes, n_index))
    sums = np.zeros((n_classes, n_index, D))
    sumsq = np.zeros((n_classes, n_index))
    for j in range(starts.shape[0]):
        c = classes[j]
        s = starts[j]
        for i in range(lengths[j]):
            counts[c, i] += 1.0
            for d in range(D):
                v = Y[s + i, d]
                sums[c, i, d] += v
                sumsq[c, i] += v * v
    return counts, sums, sumsq


@njit(cache=True, nogil=True)
def segment_log_likelihoods(Y, means, inv_var, log_norm, starts, lengths, classes):
    """Emission log-likelihood of each given segment.

    Parameters
    ----------
    Y : ndarray of shape (T, D)
        Features of the trial, float64.
    means : ndarray of shape (C, K, D)
        GP predictive mean of each class at each within-segment index.
    inv_var : ndarray of shape (C, K)
        Inverse of the variance the emission density uses.
    log_norm : ndarray of shape (C, K)
        ``-D/2 log(2 pi var)``, the log normaliser of a frame's density.
    starts, lengths, classes : ndarray of shape (n_segments,)
        Int64 segments of ``Y``.

    Returns
    -------
    log_lik : ndarray of shape (n_segments,)
        ``sum_i log N(Y[start + i] | class GP at index i)``.
    """
    out = np.zeros(starts.shape[0])
    for j in range(starts.shape[0]):
        acc = 0.0
        for i in range(lengths[j]):
            acc += _frame_log_density(
                Y, starts[j] + i, means, inv_var, log_norm, classes[j], i
            )
        out[j] = acc
    return out
