"""Greedy class-merge and boundary-shift moves of the GP-HSMM, scored exactly.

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

A merge-and-shift ``(dst, src, delta)`` moves the segments of the shift
``(src, src, delta)``; its statistics are the shift's with those of ``src``
added to ``dst``. So a round computes the moved statistics once per
``(src, delta)``, for all of them in one vectorised pass (the bounds check of
``moved`` on a row per shift, one statistics pass with a row per shift and
class it changes), and each merge-and-shift variant adds one pooled row; the
GP evidence of every row is one batched call. What is left per candidate in
Python is a few dictionary operations.

A merge-and-shift's pooled row is solved only if it can win: its gain is at
most the same sum with the pooled evidence replaced by
:func:`pooled_evidence_bound` (the likelihood at the per-index means, which
the scatter between two different motions' means brings far down), from the
statistics alone. When that bound, plus the count gain, is below both the
acceptance threshold and the best gain scored (the pure merges and shifts are
always scored), the candidate is left out; its bound is cached like a gain.
So the move taken is the exhaustive search's (tests check the bound against
every exact gain and the pruned search against the exhaustive one, round by
round).

Gains are cached between rounds and dropped only when a move changes a class
they depend on. All pure shifts are scored every round, and every pure merge
that can matter (:meth:`MoveSearch._pruned_merges`: the others are below the
floor and the ranked pairs by the same kind of bound); the merge-and-shift
variants only for the ``max(10, L)`` pairs with the best pure-merge gain (``L``
classes with frames), so a round costs ``O(L)`` GP solves after the first, not
``O(L^3)``. With at most 5
classes in use every pair is scored: the search is the brute force's, move for
move (ties go to the candidate the brute-force loop meets first). Every gain
is exact (the tests compare each with a full recomputation).

The split moves, which the greedy ones cannot make, are in
``_gphsmm_split.py``; after a split the search is carried over
(:meth:`MoveSearch.carried`: what the split leaves valid is kept, to the last
bit a fresh search's). Above ``COMPILED_ABOVE`` the GP evidence, the
merge-and-shift bound and the shifts' moved segments run in compiled kernels
(``_gphsmm_moves_kernels.py``; the last gives the NumPy path's rows). The
classes a cached gain reads are kept as an int bit mask, so that dropping the
gains a move invalidates is one ``&`` each.

Cost, and why it stays: at a few classes in use, almost every class precedes
almost every other, so a move changes a class that every shift reads, and
every shift is scored again the next round (a row-level memo of the shifts'
rows, compared bit for bit, found 10-50 % of them unchanged at 5-20 classes
but cost about what it saved). What a round costs is then the exact GP
evidence of a few dozen shifted rows (about a third of the moves at 5 classes)
and the Python around them. So the compiled evidence factors four rows of
a column at a time, and a pure shift scored in the current state is applied
from the rows it was scored on. (Keeping the classes' Cholesky factors, so
that a shifted row starts from its class's, saved a further 7-10 % of the
moves but made the evidence kernel's cold compilation 4.3-4.5 s instead of
2.4-2.7 s, paid by the first fit of any real take: not kept.)
"""

import numpy as np
from scipy.special import gammaln

from sksew.segmentation._gphsmm_kernels import segment_statistics

__all__ = [
    "MoveSearch",
    "log_evidence_stack",
    "merge_count_gains",
    "pooled_evidence_bound",
]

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


def _class_masks(which):
    """Each row of a boolean matrix (n, C) as a set of classes: a Python int
    with bit ``c`` set for ``which[r, c]`` (a move's dependencies, which
    intersect with one ``&``)."""
    n, n_classes = which.shape
    if n_classes < 64:
        bits = np.left_shift(np.uint64(1), np.arange(n_classes, dtype=np.uint64))
        return (which.astype(np.uint64) * bits).sum(axis=1).tolist()
    packed = np.packbits(which, axis=1, bitorder="little")
    return [int.from_bytes(row.tobytes(), "little") for row in packed]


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
    # Every pair (x, y) at once: arrays indexed [x, y] or [r, x, y].
    X, Y = np.arange(n)[:, None], np.arange(n)[None, :]
    # col[r, x, y]: columns x and y of row r pool.
    col = _pair_term(T[:, :, None], T[:, None, :], eps)
    # Every row r but x and y (those two pool into one row, below).
    other = col.sum(axis=0) - col[X, X, Y] - col[Y, X, Y]
    # Rows x and y pool into one row whose columns x and y pool as well.
    merged = T[:, None, :] + T[None, :, :]  # (x, y, c)
    at_x, at_y = merged[X, Y, X], merged[X, Y, Y]
    cells = gammaln(merged + eps) - gammaln(eps)
    cell_sum = (
        cells.sum(axis=2)
        - cells[X, Y, X]
        - cells[X, Y, Y]
        + gammaln(at_x + at_y + eps)
        - gammaln(eps)
    )
    merged_row = (
        gammaln(n_columns * eps)
        - gammaln(row_sums[:, None] + row_sums[None, :] + n_columns * eps)
        + cell_sum
    )
    g = (
        other
        + merged_row
        - rows[:, None]
        - rows[None, :]
        + _pair_term(s[:, None], s[None, :], eps)
        + _pair_term(e[:, None], e[None, :], eps)
    )
    # The upper triangle, mirrored: both names give the same counts.
    upper = np.triu(g, k=1)
    return upper + upper.T


def pooled_evidence_bound(counts_a, sums_a, sumsq_a, counts_b, sums_b, sumsq_b, beta):
    """Upper bound on the GP evidence of classes A and B pooled, per pair.

    The evidence ``log p(Y)`` of a class is at most ``log p(Y | f)`` at the
    best ``f`` (``p(Y) = E_prior[p(Y | f)]``), i.e. the likelihood at the
    per-index means. For the pooled frames that is the sum over both classes
    minus ``0.5 beta sum_k n_A n_B / (n_A + n_B) |m_A - m_B|^2`` (the scatter
    between the two means at index k). A bound, computed from the
    per-index statistics alone in ``O(K D)``: it lets the moves skip the
    solve of a pooled class that cannot win. Two different motions pooled
    pay the scatter between their means, which the bound sees; the GP's
    Occam factor, which it leaves out, is its slack.

    Parameters
    ----------
    counts_a, sums_a, sumsq_a : ndarray of shape (n, K), (n, K, D), (n, K)
        Statistics of A, one row per pair (as :func:`log_evidence_stack`).
    counts_b, sums_b, sumsq_b : ndarray
        The same for B.
    beta : float
        Noise precision.

    Returns
    -------
    bound : ndarray of shape (n,)
        At least the evidence of every pooled pair.
    """
    n_features = sums_a.shape[2]
    total = 0.0
    means = []
    for counts, sums, sumsq in (
        (counts_a, sums_a, sumsq_a),
        (counts_b, sums_b, sumsq_b),
    ):
        seen = counts > 0
        safe = np.where(seen, counts, 1.0)
        mean = sums / safe[:, :, None]
        scatter = np.where(
            seen, np.maximum(sumsq - counts * np.sum(mean**2, axis=2), 0.0), 0.0
        )
        total = total + (
            -0.5 * n_features * np.log(2.0 * np.pi / beta) * counts.sum(axis=1)
            - 0.5 * beta * scatter.sum(axis=1)
        )
        means.append(mean)
    both = (counts_a > 0) & (counts_b > 0)
    weight = np.where(both, counts_a * counts_b, 0.0) / np.where(
        both, counts_a + counts_b, 1.0
    )
    between = np.sum(weight * np.sum((means[0] - means[1]) ** 2, axis=2), axis=1)
    return total - 0.5 * beta * between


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
        self.evidence = self.class_evidence(stats.counts, stats.sums, stats.sumsq)
        self._merged = {}  # (x, y), x < y -> evidence of the pooled class
        # (dst, src, delta) -> (gain without counts, classes read as a bit mask)
        self._shifts = {}
        self._bounds = {}  # the same for the upper bounds of unscored ones
        # (src, src, delta) -> (rows, shift) of the pure shifts scored in this
        # state, for apply; dropped by every move
        self._rows = {}
        self._count_gain = None  # (active classes, merge_count_gains of them)
        self._before = None  # per class, the classes before it (bit masks)

    def carried(self, pk, lengths, stats):
        """The search of new segments (after a split), keeping what is valid.

        Equal to ``MoveSearch(chain, pk, lengths, stats, eps, n_shift_pairs)``
        without recomputing what the new segments leave unchanged: the
        evidence of every class whose statistics are equal to the last bit,
        the pooled evidence of pairs of such classes, and the cached gains
        and bounds that read none of the other classes (a class whose
        segments changed has new statistics, and so has the class of a
        segment before them, read by the shifts: see :meth:`apply`). The
        count gains are recomputed (a split changes the class sequence).

        Parameters
        ----------
        pk, lengths, stats
            The new segments, their lengths and their statistics (as for the
            constructor, from a full recomputation or equal to one).

        Returns
        -------
        search : MoveSearch
            The new search; this one is left as it was.
        """
        new = object.__new__(MoveSearch)
        new.chain, new.pk, new.lengths, new.stats = self.chain, pk, lengths, stats
        new.eps, new.n_shift_pairs = self.eps, self.n_shift_pairs
        new.n_classes = self.n_classes
        n_used = int(np.count_nonzero(stats.counts.sum(axis=1) > 0))
        new.compiled = (
            stats.counts.shape[1] > COMPILED_ABOVE[0] or n_used > COMPILED_ABOVE[1]
        )
        old = self.stats
        same = ~(
            np.any(stats.counts != old.counts, axis=1)
            | np.any(stats.sums != old.sums, axis=(1, 2))
            | np.any(stats.sumsq != old.sumsq, axis=1)
        )
        if new.compiled != self.compiled:
            # Another evidence routine: the same values only to rounding.
            same[:] = False
        changed = np.flatnonzero(~same)
        new.evidence = self.evidence.copy()
        if changed.size:
            new.evidence[changed] = new.class_evidence(
                stats.counts[changed], stats.sums[changed], stats.sumsq[changed]
            )
        touched = set(changed.tolist())
        mask = sum(1 << c for c in touched)
        new._merged = {k: v for k, v in self._merged.items() if not set(k) & touched}
        new._shifts = {k: v for k, v in self._shifts.items() if not v[1] & mask}
        new._bounds = {k: v for k, v in self._bounds.items() if not v[1] & mask}
        new._rows = {}
        new._before = None
        new._count_gain = None
        return new

    def count_gains(self, active):
        """:func:`merge_count_gains` of the classes `active` (cached until a
        merge changes the class sequence)."""
        st = self.stats
        if self._count_gain is None or not np.array_equal(self._count_gain[0], active):
            self._count_gain = (
                active,
                merge_count_gains(st.trans, st.start, st.end, active, self.eps),
            )
        return self._count_gain[1]

    def class_evidence(self, counts, sums, sumsq):
        """GP log evidence of each row of per-index statistics (one class each),
        compiled above ``COMPILED_ABOVE``, in NumPy below."""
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
    def merge_evidence(self, active):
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
            values = self.class_evidence(
                st.counts[xs] + st.counts[ys],
                st.sums[xs] + st.sums[ys],
                st.sumsq[xs] + st.sumsq[ys],
            )
            self._merged.update(zip(missing, values))
        return self._merged

    def _depends(self, src, dst):
        """Classes a move of ``src`` onto ``dst`` reads, as a bit mask
        (:func:`_class_masks`): both and the classes of the segments just
        before the ``src`` segments."""
        if self._before is None:
            # The transition counts into each class, by the class before.
            self._before = _class_masks(self.stats.trans.T > 0)
        return self._before[src] | (1 << int(src)) | (1 << int(dst))

    def _changed(self, moved):
        starts, lengths, classes = moved
        pk = self.pk
        return (
            (starts != pk.starts) | (lengths != self.lengths) | (classes != pk.classes)
        )

    def _moved_all(self, srcs, deltas):
        """:meth:`_PackedSegments.moved` for many shifts ``(src, src, delta)``
        at once: starts and lengths of shape (n, n_segments) and whether a
        bound-keeping version exists, row by row as ``moved`` decides it."""
        pk, lengths = self.pk, self.lengths
        deltas = deltas[:, None]
        move = (pk.classes[None, :] == srcs[:, None]) & ~pk.first[None, :]
        found = np.zeros(len(srcs), dtype=bool)
        taken = np.zeros_like(move)
        for _ in range(4):
            # Moving start j changes the lengths of segments j - 1 and j only.
            shift = deltas * move
            new = lengths - shift
            new[:, :-1] += shift[:, 1:]
            bad = (new < pk.kmin) | (new > pk.kmax)
            ok = ~bad.any(axis=1) & ~found
            taken[ok] = move[ok]
            found |= ok
            if found.all():
                break
            # Drop the moves that break a bound of the segment or its predecessor.
            drop = bad.copy()
            drop[:, :-1] |= bad[:, 1:]
            move &= ~drop
        shift = deltas * taken
        new_lengths = lengths - shift
        new_lengths[:, :-1] += shift[:, 1:]
        return pk.starts + shift, new_lengths, found

    def _shift_gains(self, keys, floor=None, extra=None):
        """Gains, without the count term, of the moves ``(dst, src, delta)``
        with a shift (cached); ``-inf`` when no bound-keeping version exists.

        A merge-and-shift onto ``dst`` moves the segments of the shift
        ``(src, src, delta)``: its statistics are the shift's, with those of
        ``src`` added to ``dst``. So the moved statistics are computed once
        per ``(src, delta)``, for all of them together (one statistics pass
        with a row per shift and class it touches), and every candidate adds
        one pooled row at most; the GP evidence of all rows is one batched
        call.

        With `floor` (and `extra`, the count gain of every key), a
        merge-and-shift whose upper bound (:func:`pooled_evidence_bound`)
        plus count gain is below `floor` is not scored: its gain is ``None``.
        Pure shifts are always scored.
        """
        self._score_missing(keys, floor, extra)
        shifts = self._shifts
        return [shifts[k][0] if k in shifts else None for k in keys]

    def _score_missing(self, keys, floor, extra):
        """:meth:`_shift_gains` without the list: scores the keys neither
        cached nor left out by a cached bound."""
        pending = []
        cut = None if floor is None else floor - self._margin()
        shifts, bounds = self._shifts, self._bounds
        for key in dict.fromkeys(keys):
            if key in shifts:
                continue
            if cut is not None:
                bound = bounds.get(key)
                if bound is not None and bound[0] + extra[key] < cut:
                    continue
            pending.append(key)
        if pending:
            self._score(pending, cut, extra)

    def _margin(self):
        """Rounding allowance of the bounds, far below any real slack."""
        return 1e-8 * (1.0 + float(np.abs(self.evidence).sum()))

    def _shifted_statistics(self, row_class, rows, seg, b_idx, starts, lengths):
        """The rows' statistics of :meth:`_shift_rows`: class
        ``row_class[r]``'s, with the moved segments ``seg`` (of shift
        ``b_idx``, row `rows`) taken out and put back at their shifted starts
        and lengths.

        The arithmetic of ``add_statistics`` (the class's statistics, minus
        the sum of the old segments, plus the sum of the new ones, each sum
        over its segments in order; emptied rows cleared), with both sums
        from one statistics pass (the old segments into rows ``r``, the new
        into ``n + r``) and no temporaries: the same bits. (A kernel doing all
        of it in one call saved about 5 % of the moves and cost 1.4 s of
        compilation on a cold cache.)"""
        pk, st = self.pk, self.stats
        n_rows = len(row_class)
        both = segment_statistics(
            self.chain.packed,
            np.concatenate([pk.starts[seg], starts[b_idx, seg]]),
            np.concatenate([self.lengths[seg], lengths[b_idx, seg]]),
            np.concatenate([rows, rows + n_rows]),
            2 * n_rows,
            self.chain.settings.max_length,
        )
        out = []
        for base, part in zip(st[:3], both):
            # x + (-1.0 * a) + (1.0 * b) is (x - a) + b, to the last bit.
            row = np.subtract(base[row_class], part[:n_rows])
            out.append(np.add(row, part[n_rows:], out=row))
        counts, sums, sumsq = out
        empty = counts <= 0.5
        sums[empty] = 0.0
        sumsq[empty] = 0.0
        return counts, sums, sumsq

    def _shift_rows(self, srcs, deltas, compiled=None):
        """The shifts ``(src, src, delta)`` and the statistics they change.

        Returns the moved ``starts`` and ``lengths`` (n, n_segments), `found`
        (a bound-keeping version exists), `changed` (the segments each moves),
        its nonzero ``b_idx, seg``, the rows ``(row_base, row_class)`` (one per
        shift and class it changes, its `src` included), ``row_of[b, c]``
        (the row, or -1) and the rows' ``(counts, sums, sumsq)``. Compiled
        (default: as the evidence is), the kernel ``shifted_segments`` gives
        ``_moved_all``'s rows.
        """
        pk, n_classes = self.pk, self.n_classes
        compiled = self.compiled if compiled is None else compiled
        if compiled:
            from sksew.segmentation._gphsmm_moves_kernels import shifted_segments

            shape = (len(srcs), len(pk.starts))
            starts = np.empty(shape, dtype=np.int64)
            lengths = np.empty(shape, dtype=np.int64)
            found = np.empty(len(srcs), dtype=bool)
            shifted_segments(
                pk.starts, self.lengths, pk.classes, pk.first, pk.kmin, pk.kmax,
                srcs, deltas, starts, lengths, found,
            )  # fmt: skip
        else:
            starts, lengths, found = self._moved_all(srcs, deltas)
        changed = (starts != pk.starts) | (lengths != self.lengths)
        changed &= found[:, None]
        # Rows: (shift, class) for the classes a shift changes and its `src`.
        touched = np.zeros((len(srcs), n_classes), dtype=bool)
        b_idx, seg = np.nonzero(changed)
        touched[b_idx, pk.classes[seg]] = True
        touched[np.arange(len(srcs)), srcs] = True
        touched &= found[:, None]
        row_base, row_class = np.nonzero(touched)
        row_of = np.full(touched.shape, -1)
        row_of[row_base, row_class] = np.arange(len(row_base))
        rows = np.ascontiguousarray(row_of[b_idx, pk.classes[seg]])
        counts, sums, sumsq = self._shifted_statistics(
            row_class, rows, seg, b_idx, starts, lengths
        )
        return (
            starts, lengths, found, changed, b_idx, seg, row_base, row_class,
            row_of, (counts, sums, sumsq),
        )  # fmt: skip

    def _score(self, pending, cut, extra):
        pk, st = self.pk, self.stats
        base_of = {}
        # The shift (src, delta) of every key, by number.
        key_base = [base_of.setdefault(key[1:], len(base_of)) for key in pending]
        srcs = np.array([b[0] for b in base_of], dtype=np.int64)
        deltas = np.array([b[1] for b in base_of], dtype=np.int64)
        rows = self._shift_rows(srcs, deltas)
        starts, lengths, found, changed, _, _, row_base, row_class, row_of, _ = rows
        counts, sums, sumsq = rows[-1]
        log_len = self.chain.log_len
        free = changed & pk.free[None, :]
        # Only the segments with a length prior: the others' lengths may have
        # none (-inf, a trial shorter than min_length), and -inf - -inf is NaN.
        length_gain = np.zeros(lengths.shape)
        shift, seg = np.nonzero(free)
        length_gain[shift, seg] = (
            log_len[lengths[shift, seg]] - log_len[self.lengths[seg]]
        )
        length_gain = length_gain.sum(axis=1)
        values = self.class_evidence(counts, sums, sumsq)
        change = values - self.evidence[row_class]
        # What apply needs of a pure shift scored here: its segments, its
        # rows (the chain's own update of those classes, to the last bit)
        # and their evidence.
        first_row = np.searchsorted(row_base, np.arange(len(srcs) + 1))
        batch = (starts, lengths, changed, row_class, counts, sums, sumsq, values)
        shift_gain = length_gain + np.bincount(
            row_base, weights=change, minlength=len(srcs)
        )
        # The classes a shift reads: `src`, those of the segments just before
        # the moving ones, and those it changes.
        changes = [0] * len(base_of)
        for b, c in zip(row_base.tolist(), row_class.tolist()):
            changes[b] |= 1 << c
        reads = {}
        depends = []
        for src, _ in base_of:
            if src not in reads:
                reads[src] = self._depends(src, src)
            depends.append(reads[src] | changes[len(depends)])
        # Python scalars for the loops over keys (the same float64 values).
        found_of, gain_of = found.tolist(), shift_gain.tolist()
        first_of = first_row.tolist()
        shifts, scored_rows = self._shifts, self._rows
        merges, base_list, dst_list = [], [], []
        for key, b in zip(pending, key_base):
            dst = key[0]
            if not found_of[b]:
                shifts[key] = (-np.inf, depends[b] | (1 << int(dst)))
            elif dst == key[1]:
                shifts[key] = (gain_of[b], depends[b])
                scored_rows[key] = (batch, b, first_of[b], first_of[b + 1])
            else:
                merges.append(key)
                base_list.append(b)
                dst_list.append(dst)
        if not merges:
            return
        m_base = np.array(base_list, dtype=np.int64)
        m_dst = np.array(dst_list, dtype=np.int64)
        src_row = row_of[m_base, srcs[m_base]]
        dst_row = row_of[m_base, m_dst]
        has = dst_row >= 0
        # `src` empties into `dst`; the other touched classes as shifted.
        rest = (
            shift_gain[m_base]
            - change[src_row]
            - np.where(has, change[np.maximum(dst_row, 0)], 0.0)
            - self.evidence[srcs[m_base]]
            - self.evidence[m_dst]
        )

        def pair_stats(pick):
            """Statistics of `src` and of `dst` of the merges `pick`."""
            h, d_row, d_cls = has[pick], dst_row[pick], m_dst[pick]
            s_row = src_row[pick]
            return (
                (counts[s_row], sums[s_row], sumsq[s_row]),
                (
                    np.where(h[:, None], counts[d_row], st.counts[d_cls]),
                    np.where(h[:, None, None], sums[d_row], st.sums[d_cls]),
                    np.where(h[:, None], sumsq[d_row], st.sumsq[d_cls]),
                ),
            )

        scored = np.arange(len(merges))
        if cut is not None:
            # The best shift scored so far raises the floor.
            shift_best = [
                self._shifts[k][0]
                for k in pending
                if k[0] == k[1] and k in self._shifts
            ]
            margin = self._margin()
            cut = max([cut] + [g - margin for g in shift_best])
            beta = float(self.chain.beta)
            if self.compiled:
                # The rows by index: no copies of the rows the bound leaves out.
                from sksew.segmentation._gphsmm_moves_kernels import (
                    pooled_bound_batch,
                )

                pooled_bound = np.empty(len(merges))
                pooled_bound_batch(
                    counts, sums, sumsq,
                    *(np.ascontiguousarray(a) for a in st[:3]),
                    np.ascontiguousarray(src_row), np.ascontiguousarray(dst_row),
                    m_dst, beta, pooled_bound,
                )  # fmt: skip
            else:
                src_stats, dst_stats = pair_stats(scored)
                pooled_bound = pooled_evidence_bound(*src_stats, *dst_stats, beta)
            bound = (rest + pooled_bound).tolist()
            keep = []
            for i, key in enumerate(merges):
                if bound[i] + extra[key] < cut:
                    reads = depends[base_list[i]] | 1 << int(key[0])
                    self._bounds[key] = (bound[i], reads)
                else:
                    keep.append(i)
            scored = np.array(keep, dtype=np.int64)
            if scored.size == 0:
                return
        src_stats, dst_stats = pair_stats(scored)
        pooled = self.class_evidence(
            src_stats[0] + dst_stats[0],
            src_stats[1] + dst_stats[1],
            src_stats[2] + dst_stats[2],
        )
        for i, value in zip(scored.tolist(), (rest[scored] + pooled).tolist()):
            key = merges[i]
            self._bounds.pop(key, None)
            self._shifts[key] = (value, depends[base_list[i]] | 1 << int(key[0]))

    def gains(self, floor=None):
        """Gain of every candidate scored this round.

        Parameters
        ----------
        floor : float or None
            Leave out the merge-and-shift candidates whose upper bound is
            below ``max(floor, every gain scored)``, and the pure merges not
            solved yet whose upper bound is below that and below the pure
            merges ranked for their variants (:meth:`_pruned_merges`): none
            of them can be the best candidate or exceed `floor`. ``None``
            scores them all.

        Returns
        -------
        gains : dict
            ``(dst, src, delta) -> change of log p(X, segmentation)``.
        """
        st = self.stats
        active = np.flatnonzero(st.counts.sum(axis=1) > 0)
        # A shift keeps the class sequence: the count gains stay until a merge.
        count_gain = self.count_gains(active)
        # Python scalars (the same float64 values, the same arithmetic).
        names, evidence = active.tolist(), self.evidence.tolist()
        count_of = count_gain.tolist()
        n_pairs = len(names) * (len(names) - 1) // 2
        n_top = n_pairs
        if self.n_shift_pairs is not None:
            n_top = min(n_pairs, max(self.n_shift_pairs, len(names)))
        if floor is None:
            merged = self.merge_evidence(active)
        else:
            merged = self._pruned_merges(active, count_of, n_top, floor)
        out = {}
        pairs = []
        for i, x in enumerate(names):
            for j in range(i + 1, len(names)):
                y = names[j]
                if (x, y) not in merged:
                    continue  # below the floor and the n_top-th pure merge
                g = merged[(x, y)] - evidence[x] - evidence[y] + count_of[i][j]
                # Both names give the same joint; the lower one is kept.
                out[(x, y, 0)] = g
                pairs.append((g, i, j))
        shifts = [(x, x, delta) for x in names for delta in DELTAS]
        if n_top < n_pairs:
            pairs.sort(key=lambda p: (-p[0], p[1], p[2]))
            pairs = pairs[:n_top]
        else:
            # Every pair's variants, whatever its pure merge.
            pairs = [
                (None, i, j)
                for i in range(len(names))
                for j in range(i + 1, len(names))
            ]
        extra = dict.fromkeys(shifts, 0.0)
        for _, i, j in pairs:
            for a, b in ((i, j), (j, i)):
                for delta in DELTAS:
                    extra[(names[a], names[b], delta)] = count_of[a][b]
        if floor is not None:
            floor = max(
                [floor, *out.values()]
                + [self._shifts[k][0] + extra[k] for k in extra if k in self._shifts]
            )
        self._score_missing(extra, floor, extra)
        shifts = self._shifts
        for key, count in extra.items():
            value = shifts.get(key)
            if value is not None:
                out[key] = value[0] + count
        return out

    def _pruned_merges(self, active, count_of, n_top, floor):
        """The pooled evidence of the pairs of `active` whose pure merge can
        matter to :meth:`gains` with `floor`: ``{(x, y): evidence}``.

        A pure merge matters as a candidate and, when only the `n_top` best
        pure merges have their merge-and-shift variants scored, to that
        ranking. Its gain is at most the same sum with the pooled evidence
        replaced by :func:`pooled_evidence_bound`, from the statistics alone.
        A pair not solved yet is left out when that bound is below the floor
        every candidate must beat (`floor`, the pure merges solved and the
        cached gains of the shifts) and, when the ranking matters, below the
        `n_top`-th exact gain as well (the pairs are solved by bound, best
        first, until that holds): it can then be neither the best candidate
        nor among the ranked pairs, so the search takes the moves the
        exhaustive one takes (less a rounding margin on every bound)."""
        names = active.tolist()
        n = len(names)
        merged = self._merged
        evidence = self.evidence.tolist()
        missing, known = [], []
        for i in range(n):
            x, row = names[i], count_of[i]
            for j in range(i + 1, n):
                y = names[j]
                value = merged.get((x, y))
                if value is None:
                    missing.append((i, j))
                else:
                    known.append(value - evidence[x] - evidence[y] + row[j])
        if not missing:
            return merged
        pick = np.array(missing, dtype=np.int64)
        xs, ys = active[pick[:, 0]], active[pick[:, 1]]
        st = self.stats
        beta = float(self.chain.beta)
        if self.compiled:
            from sksew.segmentation._gphsmm_moves_kernels import pooled_bound_batch

            bound = np.empty(len(missing))
            counts, sums, sumsq = (np.ascontiguousarray(a) for a in st[:3])
            pooled_bound_batch(
                counts, sums, sumsq, counts, sums, sumsq, xs, ys, ys, beta, bound
            )
        else:
            bound = pooled_evidence_bound(
                st.counts[xs], st.sums[xs], st.sumsq[xs],
                st.counts[ys], st.sums[ys], st.sumsq[ys], beta,
            )  # fmt: skip
        count = np.array([count_of[i][j] for i, j in missing])
        bound_gain = bound - self.evidence[xs] - self.evidence[ys] + count
        margin = self._margin()
        # Best bound first.
        order = np.argsort(-bound_gain, kind="stable")
        if n * (n - 1) // 2 <= n_top:
            # No ranking: only the floor every candidate must beat (`floor`,
            # the pure merges solved, the cached shifts) leaves pairs out.
            used = set(names)
            shifts = [
                v[0] for k, v in self._shifts.items() if k[0] == k[1] and k[0] in used
            ]
            low = max([floor, *known, *shifts]) - margin
            self._solve_pairs(active, pick[order[bound_gain[order] >= low]])
            return merged
        # The ranking: enough pairs by bound for n_top exact gains, then every
        # pair whose bound reaches the n_top-th exact gain (which solving only
        # raises), so that every pair left has a bound below it. (Not the
        # floor: a pair below it can still rank.)
        first = max(n_top - len(known), 0)
        self._solve_pairs(active, pick[order[:first]])
        exact = known + [
            merged[(names[i], names[j])]
            - evidence[names[i]]
            - evidence[names[j]]
            + count_of[i][j]
            for i, j in pick[order[:first]].tolist()
        ]
        exact.sort(reverse=True)
        rest = order[first:]
        rest = rest[bound_gain[rest] >= exact[n_top - 1] - margin]
        self._solve_pairs(active, pick[rest])
        return merged

    def _solve_pairs(self, active, pairs):
        """The pooled evidence of the pairs ``(i, j)`` (rows of `pairs`) of
        `active`, cached."""
        if len(pairs) == 0:
            return
        xs, ys = active[pairs[:, 0]], active[pairs[:, 1]]
        st = self.stats
        values = self.class_evidence(
            st.counts[xs] + st.counts[ys],
            st.sums[xs] + st.sums[ys],
            st.sumsq[xs] + st.sumsq[ys],
        )
        self._merged.update(zip(zip(xs.tolist(), ys.tolist()), values.tolist()))

    def best(self, threshold):
        """The best candidate if its gain exceeds `threshold`, else ``None``.

        Ties go to the candidate the brute-force loop meets first (lowest
        ``dst``, then ``src``, then ``delta``).
        """
        gains = self.gains(floor=threshold)
        if not gains:
            return None, None
        values = list(gains.values())
        if not any(v != v for v in values):
            # The highest gain, then the lowest key: the order below.
            top = max(values)
            key = min(k for k, v in gains.items() if v == top)
        else:  # a NaN gain: the ordering as the brute-force loop has it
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
        scored = self._rows.get(key)
        if scored is None:
            moved = self.pk.moved(src, dst, delta, self.lengths)
            changed = self._changed(moved)
        else:
            # A pure shift scored in this state: its segments, statistics and
            # evidence are the rows it was scored on.
            batch, b, lo, hi = scored
            starts, lengths, shift_changed, row_class = batch[:4]
            moved = (starts[b].copy(), lengths[b].copy(), self.pk.classes)
            changed = shift_changed[b]
        touched = set(self.pk.classes[changed].tolist()) | set(
            moved[2][changed].tolist()
        )
        touched |= {c for c in range(self.n_classes) if depends >> c & 1}
        mask = sum(1 << c for c in touched)
        if scored is None:
            self.stats = statistics(self.pk, self.lengths, self.stats, moved, src, dst)
        else:
            st = self.stats
            cls = row_class[lo:hi]
            new = []
            for table, rows in zip(st[:3], batch[4:7]):
                table = table.copy()
                table[cls] = rows[lo:hi]
                new.append(table)
            self.stats = type(st)(*new, st.trans, st.start, st.end)
        self._before = None
        self.pk.starts, self.pk.classes = moved[0], moved[2]
        self.lengths = moved[1]
        if scored is None:
            idx = np.array(sorted(touched))
            st = self.stats
            self.evidence[idx] = self.class_evidence(
                st.counts[idx], st.sums[idx], st.sumsq[idx]
            )
        else:
            # The other touched classes keep their statistics, and evidence.
            self.evidence[cls] = batch[7][lo:hi]
        self._rows = {}
        self._merged = {k: v for k, v in self._merged.items() if not (set(k) & touched)}
        # A cached shift stays valid when it reads none of the changed classes;
        # the classes reading a changed segment are in the move's `touched`.
        self._shifts = {k: v for k, v in self._shifts.items() if not (v[1] & mask)}
        self._bounds = {k: v for k, v in self._bounds.items() if not (v[1] & mask)}
        if src != dst:
            self._count_gain = None
