"""Numba kernels of the GP-HSMM class moves.

Kernels compiled on their first call (``cache=True``), nothing at import;
the moves call them above ``_gphsmm_moves.COMPILED_ABOVE`` only:

* :func:`log_evidence_batch` computes exactly what
  :func:`sksew.segmentation._gp.gp_log_evidence` computes, for a stack of
  per-class statistics at once, without the per-call overhead of SciPy's
  LAPACK wrappers (which dominates at the sizes of the moves: a few dozen
  indices);
* :func:`pooled_bound_batch` is
  :func:`sksew.segmentation._gphsmm_moves.pooled_evidence_bound` for rows
  picked by index from the shifted statistics (no gathered copies of the
  rows of candidates the bound then leaves out);
* :func:`shifted_segments` is ``MoveSearch._moved_all`` (the bound-keeping
  version of many shifts, one row each): integer loops in one call where
  NumPy made some forty small array passes a round;
* :func:`align_cuts_batch` is the alignment of the split moves' cuts
  (``_gphsmm_split.align_cuts``): a few rounds of head and tail means and the
  best cut of every segment against them, scored only at the cuts that keep
  both parts long enough (a few dozen small loops, where NumPy paid one
  array pass over every index of every segment per operation).
"""

import numpy as np
from numba import njit

__all__ = [
    "align_cuts_batch",
    "log_evidence_batch",
    "pooled_bound_batch",
    "shifted_segments",
]


@njit(cache=True, nogil=True)
def log_evidence_batch(counts, sums, sumsq, kernel, beta):
    """GP log evidence of each of a stack of classes.

    Parameters
    ----------
    counts : ndarray of shape (n, K)
        Frames at each within-segment index, one row per class (or candidate).
    sums : ndarray of shape (n, K, D)
        Sum of those frames.
    sumsq : ndarray of shape (n, K)
        Sum over frames and features of the squared values.
    kernel : ndarray of shape (K, K)
        Kernel matrix over the indices.
    beta : float
        Noise precision.

    Returns
    -------
    log_evidence : ndarray of shape (n,)
        ``gp_log_evidence`` of every row (0 for a row without frames, NaN if
        the Gram matrix is not positive definite).
    """
    n, K = counts.shape
    D = sums.shape[2]
    out = np.zeros(n)
    chol = np.empty((K, K))
    idx = np.empty(K, dtype=np.int64)
    z = np.empty(K)
    log_2pi = np.log(2.0 * np.pi)
    log_noise = np.log(2.0 * np.pi / beta)
    for j in range(n):
        m = 0
        for i in range(K):
            if counts[j, i] > 0:
                idx[m] = i
                m += 1
        if m == 0:
            continue
        for u in range(m):
            for v in range(u + 1):
                chol[u, v] = kernel[idx[u], idx[v]]
            chol[u, u] += 1.0 / (beta * counts[j, idx[u]])
        # The Cholesky factor column by column (left-looking), four rows of a
        # column at once: four independent sums where one sum's chain of
        # subtractions set the pace. Entry (u, v) is still
        # (G[u, v] - sum_{t < v} L[u, t] L[v, t]) / L[v, v] with the terms
        # taken in the order of t, so every entry, and the result, is the
        # row-by-row factorisation's to the last bit (tested).
        log_det = 0.0
        ok = True
        for v in range(m):
            rv = chol[v]
            s = rv[v]
            for t in range(v):
                s -= rv[t] * rv[t]
            if s <= 0.0:
                ok = False
                break
            diag = np.sqrt(s)
            rv[v] = diag
            log_det += 2.0 * np.log(diag)
            u = v + 1
            while u + 4 <= m:
                r0 = chol[u]
                r1 = chol[u + 1]
                r2 = chol[u + 2]
                r3 = chol[u + 3]
                s0 = r0[v]
                s1 = r1[v]
                s2 = r2[v]
                s3 = r3[v]
                for t in range(v):
                    x = rv[t]
                    s0 -= r0[t] * x
                    s1 -= r1[t] * x
                    s2 -= r2[t] * x
                    s3 -= r3[t] * x
                r0[v] = s0 / diag
                r1[v] = s1 / diag
                r2[v] = s2 / diag
                r3[v] = s3 / diag
                u += 4
            while u < m:
                r0 = chol[u]
                s0 = r0[v]
                for t in range(v):
                    s0 -= r0[t] * rv[t]
                r0[v] = s0 / diag
                u += 1
        if not ok:
            out[j] = np.nan
            continue
        quad = 0.0
        for d in range(D):
            for u in range(m):
                s = sums[j, idx[u], d] / counts[j, idx[u]]
                for t in range(u):
                    s -= chol[u, t] * z[t]
                z[u] = s / chol[u, u]
                quad += z[u] * z[u]
        within = 0.0
        scatter = 0.0
        for u in range(m):
            n_u = counts[j, idx[u]]
            mean_sq = 0.0
            for d in range(D):
                mu = sums[j, idx[u], d] / n_u
                mean_sq += mu * mu
            sc = sumsq[j, idx[u]] - n_u * mean_sq
            if sc > 0.0:
                scatter += sc
            within += -0.5 * D * (n_u - 1.0) * log_noise - 0.5 * D * np.log(n_u)
        out[j] = -0.5 * (quad + D * (log_det + m * log_2pi)) + within
        out[j] -= 0.5 * beta * scatter
    return out


@njit(cache=True, nogil=True)
def pooled_bound_batch(
    counts, sums, sumsq, base_counts, base_sums, base_sumsq, a_row, b_row, b_class,
    beta, out,
):  # fmt: skip
    """Upper bound on the GP evidence of pairs of classes pooled.

    Pair ``i`` pools class A, row ``a_row[i]`` of ``(counts, sums, sumsq)``,
    and class B, row ``b_row[i]`` of the same, or row ``b_class[i]`` of
    ``(base_counts, base_sums, base_sumsq)`` where ``b_row[i] < 0``. The
    bound is ``pooled_evidence_bound``'s: the likelihood of both classes at
    their per-index means, less the scatter between the two means.

    Parameters
    ----------
    counts, sums, sumsq : ndarray of shape (m, K), (m, K, D), (m, K)
        Statistics, one row per class.
    base_counts, base_sums, base_sumsq : ndarray of shape (C, K), (C, K, D), (C, K)
        More statistics, one row per class.
    a_row, b_row, b_class : ndarray of shape (n,)
        The rows of each pair (int64).
    beta : float
        Noise precision.
    out : ndarray of shape (n,)
        Output: the bound of each pair.
    """
    K = counts.shape[1]
    D = sums.shape[2]
    per_frame = -0.5 * D * np.log(2.0 * np.pi / beta)
    for i in range(a_row.shape[0]):
        a = a_row[i]
        b = b_row[i]
        c = b_class[i]
        n_frames = 0.0
        scatter = 0.0
        between = 0.0
        for k in range(K):
            n_a = counts[a, k]
            n_b = counts[b, k] if b >= 0 else base_counts[c, k]
            sq_a = 0.0
            sq_b = 0.0
            cross = 0.0
            for d in range(D):
                m_a = sums[a, k, d] / n_a if n_a > 0 else 0.0
                if b >= 0:
                    m_b = sums[b, k, d] / n_b if n_b > 0 else 0.0
                else:
                    m_b = base_sums[c, k, d] / n_b if n_b > 0 else 0.0
                sq_a += m_a * m_a
                sq_b += m_b * m_b
                cross += (m_a - m_b) * (m_a - m_b)
            n_frames += n_a + n_b
            if n_a > 0:
                scatter += max(sumsq[a, k] - n_a * sq_a, 0.0)
            if n_b > 0:
                sq = sumsq[b, k] if b >= 0 else base_sumsq[c, k]
                scatter += max(sq - n_b * sq_b, 0.0)
            if n_a > 0 and n_b > 0:
                between += n_a * n_b / (n_a + n_b) * cross
        out[i] = per_frame * n_frames - 0.5 * beta * (scatter + between)


@njit(cache=True, nogil=True)
def align_cuts_batch(
    curves, lengths, cuts, min_length, n_iter, error, head, tail, count
):
    """Align the cuts of every segment to the head and tail means, in place.

    For each alignment ``s`` (a row of `cuts`), `n_iter` rounds at most: the
    head mean (per index from each segment's start, over the segments whose
    head has that index) and the tail mean (per index from each cut) of the
    current cuts; then each segment's cut moves to the ``m`` that minimises
    ``sum_{j<m} |x_j - head_j|^2 + sum_{j<l-m} |x_{m+j} - tail_j|^2`` (the
    first such ``m``), over ``m >= min_length``, ``l - m >= min_length``,
    ``m`` at most the longest head and ``l - m`` at most the longest tail; a
    segment without such an ``m`` keeps its cut. An alignment stops when no
    cut moves.

    Parameters
    ----------
    curves : ndarray of shape (n, K, D)
        Frames of each segment by index (zero past its length).
    lengths : ndarray of shape (n,)
        Segment lengths (int64).
    cuts : ndarray of shape (S, n)
        Starting cuts (int64, at least 0), overwritten by the aligned ones.
    min_length : int
        Shortest head or tail.
    n_iter : int
        Most rounds.
    error : ndarray of shape (S,)
        Output: the summed squared error of the last round's best cuts
        (segments without an allowed cut add 0).
    head, tail : ndarray of shape (K, D)
        Work space.
    count : ndarray of shape (2, K)
        Work space.
    """
    n, K, D = curves.shape
    for s in range(cuts.shape[0]):
        for _ in range(n_iter):
            for j in range(K):
                count[0, j] = 0.0
                count[1, j] = 0.0
                for d in range(D):
                    head[j, d] = 0.0
                    tail[j, d] = 0.0
            h_max = 0
            t_max = 0
            for i in range(n):
                c = cuts[s, i]
                h = min(c, K)
                t = max(lengths[i] - c, 0)
                h_max = max(h_max, h)
                t_max = max(t_max, t)
                for j in range(h):
                    count[0, j] += 1.0
                    for d in range(D):
                        head[j, d] += curves[i, j, d]
                for j in range(t):
                    count[1, j] += 1.0
                    for d in range(D):
                        tail[j, d] += curves[i, c + j, d]
            for j in range(K):
                for d in range(D):
                    head[j, d] /= max(count[0, j], 1.0)
                    tail[j, d] /= max(count[1, j], 1.0)
            total = 0.0
            moved = False
            for i in range(n):
                length = lengths[i]
                lo = max(min_length, length - t_max)
                hi = min(min(h_max, length - min_length), K - 1)
                best_m = -1
                best = np.inf
                head_cost = 0.0
                j_done = 0
                for m in range(lo, hi + 1):
                    # Head error over j < m, accumulated as m grows.
                    while j_done < m:
                        for d in range(D):
                            r = curves[i, j_done, d] - head[j_done, d]
                            head_cost += r * r
                        j_done += 1
                    cost = head_cost
                    for j in range(length - m):
                        for d in range(D):
                            r = curves[i, m + j, d] - tail[j, d]
                            cost += r * r
                    if cost < best:
                        best = cost
                        best_m = m
                if best_m >= 0:
                    total += best
                    if best_m != cuts[s, i]:
                        moved = True
                        cuts[s, i] = best_m
            error[s] = total
            if not moved:
                break


@njit(cache=True, nogil=True)
def shifted_segments(
    starts, lengths, classes, first, kmin, kmax, srcs, deltas, new_starts,
    new_lengths, found,
):  # fmt: skip
    """The bound-keeping version of each shift ``(src, src, delta)``.

    Row ``b`` moves the starts of the segments of class ``srcs[b]`` (a
    trial's first excepted) by ``deltas[b]``; while that breaks a length
    bound, the moves of the segments breaking one, or whose successor breaks
    one, are dropped, four rounds at most
    (:meth:`~sksew.segmentation._gphsmm_gibbs._PackedSegments.moved`'s
    rule). Integer arithmetic only: the same rows as ``MoveSearch._moved_all``.

    Parameters
    ----------
    starts, lengths, classes : ndarray of shape (n_segments,)
        The segments (int64).
    first : ndarray of shape (n_segments,)
        Whether a segment is its trial's first (bool).
    kmin, kmax : ndarray of shape (n_segments,)
        Length bounds of each segment (int64).
    srcs, deltas : ndarray of shape (n,)
        The shifts (int64).
    new_starts, new_lengths : ndarray of shape (n, n_segments)
        Output: the moved starts and lengths (the current ones where no
        version exists).
    found : ndarray of shape (n,)
        Output: whether a bound-keeping version exists (bool).
    """
    n_seg = starts.shape[0]
    move = np.empty(n_seg, dtype=np.bool_)
    bad = np.empty(n_seg, dtype=np.bool_)
    for b in range(srcs.shape[0]):
        src = srcs[b]
        delta = deltas[b]
        for s in range(n_seg):
            move[s] = classes[s] == src and not first[s]
        ok = False
        for _ in range(4):
            any_bad = False
            for s in range(n_seg):
                new = lengths[s] - (delta if move[s] else 0)
                if s + 1 < n_seg and move[s + 1]:
                    new += delta
                bad[s] = new < kmin[s] or new > kmax[s]
                any_bad = any_bad or bad[s]
            if not any_bad:
                ok = True
                break
            for s in range(n_seg):
                if bad[s] or (s + 1 < n_seg and bad[s + 1]):
                    move[s] = False
        found[b] = ok
        for s in range(n_seg):
            shift = delta if ok and move[s] else 0
            new_starts[b, s] = starts[s] + shift
            new_lengths[b, s] = lengths[s] - shift
        if ok:
            for s in range(n_seg - 1):
                if move[s + 1]:
                    new_lengths[b, s] += delta
