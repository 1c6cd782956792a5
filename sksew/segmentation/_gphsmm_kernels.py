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

A quick first call (issue 11): each compiled kernel costs a compilation on a
cold numba cache, so the public functions are plain Python that allocate the
outputs and call few compiled kernels (``_forward_pass`` serves both
:func:`forward_filter` and :func:`viterbi`; no kernel allocates, since every
NumPy allocation routine is a compilation of its own), all with one dtype
and layout (float64 and int64, C-contiguous). numba itself is imported when a
public function first runs, not when the estimator is imported.
"""

import threading

import numpy as np

__all__ = [
    "add_statistics",
    "backward_sample",
    "forward_filter",
    "segment_log_likelihoods",
    "segment_statistics",
    "viterbi",
]


# Log-sum-exp terms this far below the largest are skipped: each adds less
# than 2e-22 relative, far below float64 resolution even summed over K terms.
_NEGLIGIBLE = -50.0

_KERNELS = []  # names of the functions marked @_kernel
_JIT_LOCK = threading.Lock()
_JIT_DONE = False


def _kernel(func):
    """Mark ``func`` to become ``njit(cache=True, nogil=True)`` at :func:`_jit`."""
    _KERNELS.append(func.__name__)
    return func


def _jit():
    """Import numba and replace every marked function here by its dispatcher.

    Runs once, on the first call of a public function. Kernels call each other
    through this module's globals, so once replaced they call the compiled
    versions; numba compiles each one lazily, on its first call, and caches it
    (``cache=True``) beside this file or in ``NUMBA_CACHE_DIR``.
    """
    global _JIT_DONE
    if _JIT_DONE:
        return
    with _JIT_LOCK:
        if not _JIT_DONE:
            from numba import njit

            namespace = globals()
            for name in _KERNELS:
                namespace[name] = njit(cache=True, nogil=True)(namespace[name])
            _JIT_DONE = True


@_kernel
def _frame_log_density(Y, t, means, inv_var, log_norm, c, i):
    sq = 0.0
    for d in range(Y.shape[1]):
        r = Y[t, d] - means[c, i, d]
        sq += r * r
    return log_norm[c, i] - 0.5 * inv_var[c, i] * sq


@_kernel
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
    _jit()
    T = Y.shape[0]
    C = means.shape[0]
    kmax_t = min(int(kmax), T)
    ring = np.empty((kmax_t + 1, C, kmax_t + 1))
    alpha_sum = np.full((T + 1, C), -np.inf)
    start_msg = np.full((T, C), -np.inf)
    back = np.empty((2, 1, 1), dtype=np.int64)  # unused when summing
    log_marginal, _ = _forward_pass(
        Y,
        means,
        inv_var,
        log_norm,
        log_len,
        kmin,
        kmax_t,
        log_start,
        log_end,
        log_trans,
        False,
        ring,
        alpha_sum,
        start_msg,
        back,
    )
    return alpha_sum, start_msg, log_marginal


@_kernel
def _forward_pass(
    Y,
    means,
    inv_var,
    log_norm,
    log_len,
    kmin,
    kmax,
    log_start,
    log_end,
    log_trans,
    maximise,
    ring,
    table,
    start_msg,
    back,
):
    """The forward recursion shared by :func:`forward_filter` and :func:`viterbi`.

    One kernel for both (one compilation on a cold cache): sums over segment
    lengths and previous classes in log space, or with ``maximise`` takes
    their maxima and records the arguments in ``back[0]`` (best length of the
    segment ending at ``t`` with class ``c``) and ``back[1]`` (best class
    before a segment of class ``c`` starting at ``s``). ``kmax <= T``;
    ``table`` (T + 1, C) and ``start_msg`` (T, C) come filled with ``-inf``,
    ``back`` (2, T + 1, C) with ``0`` and ``-1``. Returns the log marginal (or
    the log joint probability of the best segmentation) and the last
    segment's best class (``-1`` when not maximising or when impossible).
    """
    T = Y.shape[0]
    C = means.shape[0]
    n_slots = kmax + 1
    for s in range(T + 1):
        if s > 0:
            k_hi = min(kmax, s)
            row = ring[s % n_slots]
            for c in range(C):
                m = -np.inf
                arg = 0
                for k in range(kmin, k_hi + 1):
                    if row[c, k] > m:
                        m = row[c, k]
                        arg = k
                if maximise:
                    table[s, c] = m
                    back[0, s, c] = arg
                    continue
                if m == -np.inf:
                    continue
                acc = 0.0
                for k in range(kmin, k_hi + 1):
                    d = row[c, k] - m
                    if d > _NEGLIGIBLE:  # exp(-50) < 2e-22: below float64 eps
                        acc += np.exp(d)
                table[s, c] = m + np.log(acc)
        if s == T:
            break
        for c in range(C):
            if s == 0:
                start_msg[0, c] = log_start[c]
                continue
            m = -np.inf
            for cp in range(C):
                v = table[s, cp] + log_trans[cp, c]
                if v > m:
                    m = v
                    if maximise:
                        back[1, s, c] = cp
            if m == -np.inf or maximise:
                start_msg[s, c] = m
                continue
            acc = 0.0
            for cp in range(C):
                acc += np.exp(table[s, cp] + log_trans[cp, c] - m)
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
    arg = -1
    for c in range(C):
        v = table[T, c] + log_end[c]
        if v > m:
            m = v
            arg = c
    if m == -np.inf or maximise:
        return m, arg
    acc = 0.0
    for c in range(C):
        acc += np.exp(table[T, c] + log_end[c] - m)
    return m + np.log(acc), -1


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
    _jit()
    T = Y.shape[0]
    C = means.shape[0]
    kmax_t = min(int(kmax), T)
    segs = np.empty((3, T // kmin + 1), dtype=np.int64)
    w = np.empty((kmax_t - kmin + 1) * C)
    n = _backward_sample(
        Y,
        means,
        inv_var,
        log_norm,
        log_len,
        kmin,
        kmax_t,
        start_msg,
        log_end,
        log_trans,
        rng,
        segs,
        w,
    )
    out = segs[:, :n][:, ::-1].copy()
    return out[0], out[1], out[2]


@_kernel
def _backward_sample(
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
    segs,
    w,
):
    """:func:`backward_sample` into ``segs`` (starts, lengths, classes), last first.

    ``kmax <= T``; ``w`` holds ``(kmax - kmin + 1) * C`` floats. Returns the
    number of segments drawn.
    """
    T = Y.shape[0]
    C = means.shape[0]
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
        segs[0, n] = t - k
        segs[1, n] = k
        segs[2, n] = c
        n += 1
        t -= k
        nxt = c
    return n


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
    _jit()
    T = Y.shape[0]
    C = means.shape[0]
    kmax_t = min(int(kmax), T)
    ring = np.empty((kmax_t + 1, C, kmax_t + 1))
    best = np.full((T + 1, C), -np.inf)
    start_msg = np.full((T, C), -np.inf)
    back = np.zeros((2, T + 1, C), dtype=np.int64)
    back[1] = -1
    log_prob, c = _forward_pass(
        Y,
        means,
        inv_var,
        log_norm,
        log_len,
        kmin,
        kmax_t,
        log_start,
        log_end,
        log_trans,
        True,
        ring,
        best,
        start_msg,
        back,
    )
    # back along the best path: a loop over segments, not frames, in Python
    # (a kernel of its own would cost a compilation on a cold cache)
    best_k, best_prev = back[0].tolist(), back[1].tolist()
    starts, lengths, classes = [], [], []
    t = T if log_prob > -np.inf else 0
    c = int(c)
    while t > 0:
        k = best_k[t][c]
        starts.append(t - k)
        lengths.append(k)
        classes.append(c)
        t -= k
        if t > 0:
            c = best_prev[t][c]
    segs = np.array([starts[::-1], lengths[::-1], classes[::-1]], dtype=np.int64)
    return segs[0], segs[1], segs[2], log_prob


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
    _jit()
    counts = np.zeros((n_classes, n_index))
    sums = np.zeros((n_classes, n_index, Y.shape[1]))
    sumsq = np.zeros((n_classes, n_index))
    _segment_statistics(Y, starts, lengths, classes, counts, sums, sumsq)
    return counts, sums, sumsq


def add_statistics(counts, sums, sumsq, *signed_parts):
    """Add per-class segment statistics in place, then clear emptied classes.

    Each ``(part, sign)`` adds (``sign=1``) or removes (``-1``) the
    ``(counts, sums, sumsq)`` of :func:`segment_statistics`; afterwards a
    class left with no frames gets sums of exactly 0, so that removing and
    adding segments leaves no floating-point drift where a class is empty.
    """
    for part, sign in signed_parts:
        counts += sign * part[0]
        sums += sign * part[1]
        sumsq += sign * part[2]
    empty = counts <= 0.5
    sums[empty] = 0.0
    sumsq[empty] = 0.0


@_kernel
def _segment_statistics(Y, starts, lengths, classes, counts, sums, sumsq):
    """:func:`segment_statistics` added into zeroed ``counts, sums, sumsq``."""
    D = Y.shape[1]
    for j in range(starts.shape[0]):
        c = classes[j]
        s = starts[j]
        for i in range(lengths[j]):
            counts[c, i] += 1.0
            for d in range(D):
                v = Y[s + i, d]
                sums[c, i, d] += v
                sumsq[c, i] += v * v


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
    # Vectorised NumPy, not a kernel: it runs once per fit (the segment table),
    # and a kernel would cost a compilation on a cold cache. Every sum runs in
    # the kernels' order (features, then frames in order), so the result is
    # the one _frame_log_density's sums give, to the last bit.
    lengths = np.asarray(lengths, dtype=np.int64)
    seg = np.repeat(np.arange(lengths.shape[0]), lengths)
    first = np.cumsum(lengths) - lengths
    index = np.arange(seg.shape[0]) - first[seg]
    frame = np.asarray(starts, dtype=np.int64)[seg] + index
    c = np.asarray(classes, dtype=np.int64)[seg]
    resid = Y[frame] - means[c, index]
    sq = np.zeros(seg.shape[0])
    for d in range(Y.shape[1]):
        sq += resid[:, d] * resid[:, d]
    dens = log_norm[c, index] - 0.5 * inv_var[c, index] * sq
    out = np.bincount(seg, weights=dens, minlength=lengths.shape[0])
    return out.astype(np.float64, copy=False)  # int64 when there is no segment
