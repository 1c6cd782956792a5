"""Greedy class-merge and boundary-shift moves of the GP-HSMM, scored incrementally.

A candidate move renames class ``src`` to ``dst`` (``src == dst`` keeps the
name) and moves the starts of the ``src`` segments by ``delta`` frames
(:meth:`~sksew.segmentation._gphsmm_gibbs._PackedSegments.moved`). A
brute-force search (the tests' reference) recomputes the whole joint for every
``(dst, src, delta)``: ``O(C^3)`` GP solves per move.
Here a candidate is scored by its *gain*, the change of the joint, from what it
changes only:

* **GP evidence.** A move changes the statistics of ``dst``, ``src`` and of the
  classes of the segments just before the moved ones; the gain is the new
  evidence of those classes minus their cached evidence. A pure merge
  (``delta = 0``) gives ``dst`` the summed statistics of both classes.
* **Class counts.** Renaming ``src`` to ``dst`` adds column ``src`` of the
  transition table to column ``dst`` in every row, row ``src`` to row ``dst``,
  and the two entries of the start and end counts; the change of the
  Dirichlet-multinomial count probability is a closed form over those rows and
  columns (:func:`merge_count_gains`, all pairs at once). A shift alone keeps
  the class sequence, so its count gain is 0.
* **Lengths.** Only the segments whose length changes enter.

Gains are cached between rounds and dropped only when a move changes a class
they depend on. All pure merges and all pure shifts are scored every round;
the merge-and-shift variants only for the ``max(10, L)`` pairs with the best
pure-merge gain (``L`` classes with frames; the pure-merge gain is cheap), so a
round costs ``O(L)`` GP solves after the first, not ``O(L^3)``. With at most 5
classes in use every pair is scored: the search is the brute force's, move for
move (ties go to the candidate the brute-force loop meets first).
"""

import numpy as np
from scipy.special import gammaln

from sksew.segmentation._gphsmm_kernels import segment_statistics

__all__ = ["MoveSearch", "log_evidence_stack", "merge_count_gains"]

# Shift offsets of the moves, in frames.
DELTAS = (-2, -1, 1, 2)
# The GP evidence runs in the compiled kernel above these many indices K or
# classes in use; below, NumPy's batched solve costs about as much and saves a
# small first fit the kernel's compilation.
COMPILED_ABOVE = (20, 10)
# Pairs (by pure-merge gain) whose merge-and-shift variants are scored exactly.
N_SHIFT_PAIRS = 10


def _pair_term(p, q, eps):
    """Change of ``sum gammaln(n + eps)`` when counts ``p`` and ``q`` pool."""
    return gammaln(p + q + eps) - gammaln(p + eps) - gammaln(q + eps) + gammaln(eps)


def _row_term(rows, n_columns, eps):
    """Dirichlet-multinomial log probability of each row of counts."""
    return (
        gammaln(n_columns * eps)
        - gammaln(rows.sum(axis=-1) + n_columns * eps)
        + np.sum(gammaln(rows + eps) - gammaln(eps), axis=-1)
    )


def merge_count_gains(trans, start, end, active, eps):
    """Change of the count log probability for renaming one class to another.

    Parameters
    ----------
    trans : ndarray of shape (C, C)
        Transition counts (rows and columns of empty classes are zero).
    start, end : ndarray of shape (C,)
        Start and end counts.
    active : ndarray of shape (L,)
        The classes with frames.
    eps : float
        Dirichlet smoothing of the counts.

    Returns
    -------
    gains : ndarray of shape (L, L)
        ``gains[i, j]``: change of ``log p(counts)`` when class ``active[j]``
        is renamed ``active[i]`` (symmetric; 0 on the diagonal).
    """
    n_columns = trans.shape[0]
    T = trans[np.ix_(active, active)]
    s, e = start[active], end[active]
    n = len(active)
    rows = _row_term(T, n_columns, eps)
    row_sums = T.sum(axis=1)
    gains = np.zeros((n, n))
    for x in range(n):
        ys = np.arange(x + 1, n)
        if ys.size == 0:
            break
        # Every row r: columns x and y pool (rows x and y handled below).
        col = _pair_term(T[:, x][:, None], T[:, ys], eps)  # (r, y)
        other = col.sum(axis=0) - col[x] - col[ys, np.arange(ys.size)]
        # Rows x and y pool into one row whose columns x and y pool as well.
        merged = T[x][None, :] + T[ys]  # (y, c)
        pooled = merged[:, x] + merged[np.arange(ys.size), ys]
        cells = gammaln(merged + eps) - gammaln(eps)
        cell_sum = (
            cells.sum(axis=1)
            - cells[:, x]
            - cells[np.arange(ys.size), ys]
            + gammaln(pooled + eps)
            - gammaln(eps)
        )
        merged_row = (
            gammaln(n_columns * eps)
            - gammaln(row_sums[x] + row_sums[ys] + n_columns * eps)
            + cell_sum
        )
        g = (
            other
            + merged_row
            - rows[x]
            - rows[ys]
            + _pair_term(s[x], s[ys], eps)
            + _pair_term(e[x], e[ys], eps)
        )
        gains[x, ys] = g
        gains[ys, x] = g
    return gains


def log_evidence_stack(counts, sums, sumsq, kernel, beta):
    """GP log evidence of each of a stack of classes, in one batched solve.

    Exactly :func:`~sksew.segmentation._gp.gp_log_evidence` for every row,
    without its per-call overhead: an index without frames gets an identity
    row and column in the Gram matrix and a zero mean, which adds nothing to
    the log determinant or the quadratic form, so all rows share one shape
    and one batched Cholesky factorisation.

    Parameters
    ----------
    counts : ndarray of shape (n, K)
        Frames at each within-segment index, one row per class.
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
        The evidence of every row (0 for a row without frames).
    """
    n, n_index = counts.shape
    n_features = sums.shape[2]
    out = np.zeros(n)
    rows = np.flatnonzero(counts.sum(axis=1) > 0)
    if rows.size == 0:
        return out
    counts, sums, sumsq = counts[rows], sums[rows], sumsq[rows]
    seen = counts > 0
    safe = np.where(seen, counts, 1.0)
    means = np.where(seen[:, :, None], sums / safe[:, :, None], 0.0)
    pair = seen[:, :, None] & seen[:, None, :]
    gram = np.where(pair, kernel[None], 0.0)
    diag = np.arange(n_index)
    gram[:, diag, diag] += np.where(seen, 1.0 / (beta * safe), 1.0)
    chol = np.linalg.cholesky(gram)
    # (L^-1 m)^T (L^-1 m) = m^T G^-1 m
    half = np.linalg.solve(chol, means)
    quad = np.sum(half * half, axis=(1, 2))
    log_det = 2.0 * np.sum(np.log(chol[:, diag, diag]), axis=1)
    n_seen = seen.sum(axis=1)
    scatter = np.maximum(sumsq - counts * np.sum(means**2, axis=2), 0.0)
    scatter = np.where(seen, scatter, 0.0)
    within = np.where(
        seen,
        -0.5 * n_features * (counts - 1.0) * np.log(2.0 * np.pi / beta)
        - 0.5 * n_features * np.log(safe),
        0.0,
    ).sum(axis=1) - 0.5 * beta * scatter.sum(axis=1)
    out[rows] = (
        -0.5 * (quad + n_features * (log_det + n_seen * np.log(2.0 * np.pi))) + within
    )
    return out


class MoveSearch:
    """Greedy search over the class moves of one chain's current sample.

    Parameters
    ----------
    chain : GibbsChain
        The chain (kernel, noise precision, length prior, packed features).
    pk : _PackedSegments
        All segments; updated in place by :meth:`apply`.
    lengths : ndarray of shape (n_segments,)
        Their lengths.
    stats : _Statistics
        The class statistics and count tables of `pk`.
    eps : float
        Dirichlet smoothing of the counts.
    n_shift_pairs : int or None
        Pairs whose merge-and-shift variants are scored: the best-ranked
        ``max(n_shift_pairs, L)`` of the ``L (L - 1) / 2`` pairs of the ``L``
        classes with frames; ``None`` scores all (the exhaustive search).
    """

    def __init__(self, chain, pk, lengths, stats, eps, n_shift_pairs=N_SHIFT_PAIRS):
        self.chain = chain
        self.pk = pk
        self.lengths = lengths
        self.stats = stats
        self.eps = eps
        self.n_shift_pairs = n_shift_pairs
        self.n_classes = stats.counts.shape[0]
        n_used = int(np.count_nonzero(stats.counts.sum(axis=1) > 0))
        self.compiled = (
            stats.counts.shape[1] > COMPILED_ABOVE[0] or n_used > COMPILED_ABOVE[1]
        )
        self.evidence = self._evidence(stats.counts, stats.sums, stats.sumsq)
        self._merged = {}  # (x, y), x < y -> evidence of the pooled class
        self._shifts = {}  # (dst, src, delta) -> (gain without counts, depends)

    def _evidence(self, counts, sums, sumsq):
        if self.compiled:
            # numba is imported with the first compiled batch, not with the estimator
            from sksew.segmentation._gphsmm_moves_kernels import log_evidence_batch

            evidence = log_evidence_batch
        else:
            evidence = log_evidence_stack
        return evidence(
            np.ascontiguousarray(counts),
            np.ascontiguousarray(sums),
            np.ascontiguousarray(sumsq),
            self.chain.kernel,
            float(self.chain.beta),
        )

    # -- candidates -------------------------------------------------------------
    def _merge_evidence(self, active):
        """Evidence of every pooled pair of active classes (cached)."""
        missing = [
            (x, y)
            for i, x in enumerate(active)
            for y in active[i + 1 :]
            if (x, y) not in self._merged
        ]
        if missing:
            xs, ys = np.array(missing).T
            st = self.stats
            values = self._evidence(
                st.counts[xs] + st.counts[ys],
                st.sums[xs] + st.sums[ys],
                st.sumsq[xs] + st.sumsq[ys],
            )
            self._merged.update(zip(missing, values))
        return self._merged

    def _depends(self, src, dst):
        """Classes a move of ``src`` onto ``dst`` reads: both and the classes
        of the segments just before the ``src`` segments."""
        pk = self.pk
        is_src = np.flatnonzero((pk.classes == src) & ~pk.first)
        return frozenset({int(src), int(dst), *pk.classes[is_src - 1].tolist()})

    def _changed(self, moved):
        starts, lengths, classes = moved
        pk = self.pk
        return (
            (starts != pk.starts) | (lengths != self.lengths) | (classes != pk.classes)
        )

    def _moved_statistics(self, moved, changed):
        """Class statistics after a move, only for the classes it touches."""
        pk, s = self.pk, self.chain.settings
        starts, lengths, classes = moved
        touched = np.unique(np.concatenate((pk.classes[changed], classes[changed])))
        counts = self.stats.counts[touched].copy()
        sums = self.stats.sums[touched].copy()
        sumsq = self.stats.sumsq[touched].copy()
        for seg, sign in (
            ((pk.starts, self.lengths, pk.classes), -1.0),
            ((starts, lengths, classes), 1.0),
        ):
            part = segment_statistics(
                self.chain.packed,
                *(np.ascontiguousarray(arr[changed]) for arr in seg),
                s.n_classes,
                s.max_length,
            )
            counts += sign * part[0][touched]
            sums += sign * part[1][touched]
            sumsq += sign * part[2][touched]
        empty = counts <= 0.5
        sums[empty] = 0.0
        sumsq[empty] = 0.0
        return touched, counts, sums, sumsq

    def _base_shift(self, src, delta):
        """The shift ``(src, src, delta)`` that every ``(dst, src, delta)``
        shares: ``None`` when no bound-keeping version exists, else its length
        gain, the classes whose statistics it changes (``src`` first, always
        included), their statistics after the shift and the classes it reads.

        A merge-and-shift onto ``dst`` moves the same segments: its statistics
        are the shift's, with those of ``src`` added to ``dst``.
        """
        moved = self.pk.moved(src, src, delta, self.lengths)
        if moved is None:
            return None
        changed = self._changed(moved)
        touched, counts, sums, sumsq = self._moved_statistics(moved, changed)
        order = np.argsort(touched != src, kind="stable")
        if touched.size == 0 or touched[order[0]] != src:
            # Nothing of `src` moves: its statistics stay as they are.
            st = self.stats
            touched = np.concatenate(([src], touched))
            counts = np.concatenate((st.counts[src][None], counts))
            sums = np.concatenate((st.sums[src][None], sums))
            sumsq = np.concatenate((st.sumsq[src][None], sumsq))
        else:
            touched, counts, sums, sumsq = (
                touched[order], counts[order], sums[order], sumsq[order]
            )
        free = changed & self.pk.free
        length_gain = float(
            np.sum(self.chain.log_len[moved[1][free]])
            - np.sum(self.chain.log_len[self.lengths[free]])
        )
        depends = self._depends(src, src) | set(touched.tolist())
        return length_gain, touched, counts, sums, sumsq, depends

    def _shift_gains(self, keys):
        """Gains, without the count term, of the moves ``(dst, src, delta)``
        with a shift (cached); ``-inf`` when no bound-keeping version exists.

        The moved statistics are computed once per ``(src, delta)``; the GP
        evidence of all the classes the candidates touch is one batched call.
        """
        st = self.stats
        pending = [k for k in dict.fromkeys(keys) if k not in self._shifts]
        bases = {}
        for _, src, delta in pending:
            if (src, delta) not in bases:
                bases[(src, delta)] = self._base_shift(src, delta)
        # Rows: the touched classes of every base shift, then one pooled row
        # (shifted `src` plus `dst`) per merge-and-shift candidate.
        rows_c, rows_s, rows_q, offset = [], [], [], {}
        n_rows = 0
        for sd, base in bases.items():
            if base is not None:
                offset[sd] = n_rows
                rows_c.append(base[2])
                rows_s.append(base[3])
                rows_q.append(base[4])
                n_rows += len(base[1])
        pooled = {}
        for key in pending:
            dst, src, delta = key
            base = bases[(src, delta)]
            if base is None or dst == src:
                continue
            touched, counts, sums, sumsq = base[1:5]
            hit = np.flatnonzero(touched == dst)
            if hit.size:
                c, sm, q = counts[hit[0]], sums[hit[0]], sumsq[hit[0]]
            else:
                c, sm, q = st.counts[dst], st.sums[dst], st.sumsq[dst]
            pooled[key] = n_rows
            rows_c.append((counts[0] + c)[None])
            rows_s.append((sums[0] + sm)[None])
            rows_q.append((sumsq[0] + q)[None])
            n_rows += 1
        values = (
            self._evidence(
                np.concatenate(rows_c), np.concatenate(rows_s), np.concatenate(rows_q)
            )
            if n_rows
            else np.zeros(0)
        )
        for key in pending:
            dst, src, delta = key
            base = bases[(src, delta)]
            if base is None:
                self._shifts[key] = (-np.inf, self._depends(src, dst))
                continue
            length_gain, touched = base[0], base[1]
            new = values[offset[(src, delta)] : offset[(src, delta)] + len(touched)]
            old = self.evidence[touched]
            if dst == src:
                gain = length_gain + float(np.sum(new) - np.sum(old))
            else:
                # `src` empties into `dst`; the other touched classes as shifted.
                keep = (touched != src) & (touched != dst)
                gain = (
                    length_gain
                    + float(np.sum(new[keep]) - np.sum(old[keep]))
                    + float(values[pooled[key]])
                    - float(self.evidence[src])
                    - float(self.evidence[dst])
                )
            self._shifts[key] = (gain, base[5] | {int(dst)})
        return [self._shifts[k][0] for k in keys]

    def gains(self):
        """Gain of every candidate scored this round.

        Returns
        -------
        gains : dict
            ``(dst, src, delta) -> change of log p(X, segmentation)``.
        """
        st = self.stats
        active = np.flatnonzero(st.counts.sum(axis=1) > 0)
        count_gain = merge_count_gains(st.trans, st.start, st.end, active, self.eps)
        merged = self._merge_evidence(active)
        out = {}
        pairs = []
        for i, x in enumerate(active):
            for j in range(i + 1, len(active)):
                y = active[j]
                g = (
                    merged[(x, y)]
                    - self.evidence[x]
                    - self.evidence[y]
                    + count_gain[i, j]
                )
                # Both names give the same joint; the lower one is kept.
                out[(int(x), int(y), 0)] = g
                pairs.append((g, i, j))
        shifts = [(int(x), int(x), delta) for x in active for delta in DELTAS]
        pairs.sort(key=lambda p: (-p[0], p[1], p[2]))
        if self.n_shift_pairs is not None:
            pairs = pairs[: max(self.n_shift_pairs, len(active))]
        counted = []
        for _, i, j in pairs:
            for a, b in ((i, j), (j, i)):
                for delta in DELTAS:
                    shifts.append((int(active[a]), int(active[b]), delta))
                    counted.append(count_gain[a, b])
        values = self._shift_gains(shifts)
        n_pure = len(shifts) - len(counted)
        counted = [0.0] * n_pure + counted
        for key, value, extra in zip(shifts, values, counted):
            out[key] = value + extra
        return out

    def best(self, threshold):
        """The best candidate if its gain exceeds `threshold`, else ``None``.

        Ties go to the candidate the brute-force loop meets first (lowest
        ``dst``, then ``src``, then ``delta``).
        """
        gains = self.gains()
        if not gains:
            return None, None
        key = max(gains, key=lambda k: (gains[k], -k[0], -k[1], -k[2]))
        if not gains[key] > threshold:
            return None, None
        return key, gains[key]

    # -- making a move ----------------------------------------------------------
    def apply(self, key, statistics):
        """Make the move ``key = (dst, src, delta)``.

        Parameters
        ----------
        key : tuple of int
            The move.
        statistics : callable
            ``statistics(pk, lengths, stats, moved, src, dst)`` giving the full
            statistics after the move (the chain's ``_candidate_stats``).
        """
        dst, src, delta = key
        depends = self._depends(src, dst)
        moved = self.pk.moved(src, dst, delta, self.lengths)
        changed = self._changed(moved)
        touched = set(self.pk.classes[changed].tolist()) | set(
            moved[2][changed].tolist()
        )
        touched |= depends
        self.stats = statistics(self.pk, self.lengths, self.stats, moved, src, dst)
        self.pk.starts, self.pk.classes = moved[0], moved[2]
        self.lengths = moved[1]
        idx = np.array(sorted(touched))
        st = self.stats
        self.evidence[idx] = self._evidence(st.counts[idx], st.sums[idx], st.sumsq[idx])
        self._merged = {k: v for k, v in self._merged.items() if not (set(k) & touched)}
        # A cached shift stays valid when it reads none of the changed classes;
        # the classes reading a changed segment are in the move's `touched`.
        self._shifts = {k: v for k, v in self._shifts.items() if not (v[1] & touched)}
