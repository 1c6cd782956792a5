"""Split moves of the GP-HSMM: one class in use becomes two, scored exactly.

The greedy moves of ``_gphsmm_moves.py`` can merge two classes and shift their
boundaries, but not undo a mode in which two motions share a class (or one
segment) while a third takes two classes. :class:`SplitSearch` proposes a
class in use becoming two, by a 2-means of its segments' per-index curves
(:func:`two_means`) or by cutting every segment in two at aligned indices
(:func:`align_cuts`, :func:`cut_segments`), while another pair pools or an
empty class is filled; each proposal is scored by the exact change of the
joint from its statistics (those of the classes it touches recomputed from
their segments, equal to a full recomputation's to the last bit), and taken
only when the joint rises. A move round tries them first and after each taken
split (``GibbsChain.merge_classes``), on the greedy search carried over the
split (``MoveSearch.carried``).
"""

from dataclasses import replace

import numpy as np
from scipy import fft as sp_fft

from sksew.segmentation._gphsmm_kernels import segment_statistics
from sksew.segmentation._gphsmm_moves import _row_term

__all__ = ["SplitSearch", "align_cuts", "cut_segments", "two_means"]

# Cut indices tried per class by the cut split (evenly spaced, exact scores).
N_CUTS = 6
# Of those, the alignments (lowest squared error) scored exactly per class.
N_CUTS_SCORED = 2
# Classes proposed for a split per round: the worst GP evidence per frame.
N_SPLIT_CLASSES = 1
# Lloyd iterations of the 2-means of a class's segments.
N_LLOYD = 10
# Rounds of the alignment of a cut split's cuts.
N_ALIGN = 3


def _segment_curves(packed, starts, lengths, n_index):
    """Frames of each segment by within-segment index, padded with zeros.

    Returns the curves ``(n, K, D)`` and the mask ``(n, K)`` of real frames.
    """
    index = np.arange(n_index)
    mask = index[None, :] < lengths[:, None]
    rows = np.where(mask, starts[:, None] + index[None, :], 0)
    curves = packed[rows] * mask[:, :, None]
    return curves, mask


def two_means(curves, mask, n_iter=N_LLOYD):
    """Partition segments into two groups by their per-index curves.

    Lloyd's algorithm on the within-group scatter at each within-segment
    index (the quantity the GP noise term of a class pays), started
    deterministically: the segment farthest (per frame) from the mean curve,
    and the segment farthest from that one on their common indices.

    Parameters
    ----------
    curves : ndarray of shape (n, K, D)
        Frames of each segment by index (zero where `mask` is False).
    mask : ndarray of shape (n, K)
        Which indices each segment has.
    n_iter : int
        Most Lloyd iterations.

    Returns
    -------
    group : ndarray of shape (n,) of bool or None
        True for the second group; ``None`` when one group is empty.
    """
    n_per = mask.sum(axis=1)
    weight = mask.astype(float)

    def centre(select):
        counts = weight[select].sum(axis=0)
        total = curves[select].sum(axis=0)
        return total / np.maximum(counts, 1.0)[:, None], counts > 0

    def distance(mean, has, per_frame=False):
        # Squared deviation on the indices both the segment and the mean have.
        diff = (curves - mean[None]) ** 2
        both = mask & has[None, :]
        d = np.sum(diff.sum(axis=2) * both, axis=1)
        if per_frame:
            d = d / np.maximum(both.sum(axis=1), 1)
        return d

    overall, has_all = centre(np.ones(len(curves), dtype=bool))
    a = int(np.argmax(distance(overall, has_all, per_frame=True)))
    b = int(np.argmax(distance(curves[a], mask[a], per_frame=True) * (n_per > 0)))
    if a == b:
        return None
    mean_a, has_a = curves[a], mask[a]
    mean_b, has_b = curves[b], mask[b]
    group = None
    for _ in range(n_iter):
        # Each segment to the nearer mean; an index one mean lacks is scored
        # against the mean of all segments.
        fill_a = np.where(has_a[:, None], mean_a, overall)
        fill_b = np.where(has_b[:, None], mean_b, overall)
        new = distance(fill_b, has_all) < distance(fill_a, has_all)
        if not new.any() or new.all():
            return None if group is None else group
        if group is not None and np.array_equal(new, group):
            break
        group = new
        mean_a, has_a = centre(~group)
        mean_b, has_b = centre(group)
    return group


def align_cuts(curves, mask, cuts, min_length, n_iter=N_ALIGN, compiled=True):
    """Move each segment's cut to where its head and tail best fit the means.

    Given a cut of every segment in two, the head mean (per index from the
    segment start) and the tail mean (per index from the cut) are computed;
    each segment's cut then moves to where its frames are nearest those two
    means (squared error), keeping both parts at least `min_length` long and
    within the indices the means cover. A few rounds, like a 2-means of
    alignments, for several starting cuts; each stops when no cut moves. The
    rounds run in a compiled kernel
    (:func:`~sksew.segmentation._gphsmm_moves_kernels.align_cuts_batch`),
    which scores only the allowed cuts of each segment, or, without
    `compiled`, in NumPy (every cut of every segment at once, the tail's
    cross term by FFT; the same cuts, tested), which costs a small first fit
    no compilation, as the moves' GP evidence below ``COMPILED_ABOVE``.

    Parameters
    ----------
    curves : ndarray of shape (n, K, D)
        Frames of each segment by index (zero where `mask` is False).
    mask : ndarray of shape (n, K)
        Which indices each segment has.
    cuts : ndarray of shape (S, n)
        Starting cuts of every segment (head lengths), ``S`` alignments.
    min_length : int
        Shortest head or tail.
    n_iter : int
        Rounds.
    compiled : bool, default=True
        Whether the rounds run in the compiled kernel or in NumPy.

    Returns
    -------
    cuts : ndarray of shape (S, n)
        The aligned cuts.
    error : ndarray of shape (S,)
        The squared error of each alignment's segments against its means
        (what the cuts minimise), to rank the alignments cheaply.

    Examples
    --------
    Three copies of one segment, cut at different places, end with one
    common cut and no error:

    >>> import numpy as np
    >>> from sksew.segmentation._gphsmm_split import align_cuts
    >>> rise, fall = np.linspace(0, 1, 6), np.linspace(1, -1, 4)
    >>> curves = np.zeros((3, 12, 1))
    >>> curves[:, :10, 0] = np.r_[rise, fall]
    >>> mask = np.arange(12) < 10
    >>> mask = np.repeat(mask[None], 3, axis=0)
    >>> cuts, error = align_cuts(curves, mask, np.array([[3, 4, 7]]), 2)
    >>> cuts.tolist(), bool(error[0] < 1e-12)
    ([[3, 3, 3]], True)
    """
    if not compiled:
        return _align_cuts_numpy(curves, mask, cuts, min_length, n_iter)
    # numba is imported with the first split, not with the estimator
    from sksew.segmentation._gphsmm_moves_kernels import align_cuts_batch

    n, n_index, n_features = curves.shape
    lengths = mask.sum(axis=1).astype(np.int64)
    cuts = np.clip(cuts, min_length, np.maximum(lengths - min_length, min_length))
    cuts = np.ascontiguousarray(cuts, dtype=np.int64)
    error = np.zeros(len(cuts))
    align_cuts_batch(
        np.ascontiguousarray(curves, dtype=np.float64),
        lengths,
        cuts,
        int(min_length),
        int(n_iter),
        error,
        np.empty((n_index, n_features)),
        np.empty((n_index, n_features)),
        np.empty((2, n_index)),
    )
    return cuts, error


def _align_cuts_numpy(curves, mask, cuts, min_length, n_iter):
    """:func:`align_cuts` in NumPy: every cut of every segment scored at once
    (the tail's cross term a correlation, by FFT), for every alignment at
    once. The small cases' path (no kernel to compile) and the kernel's
    reference in the tests."""
    n, n_index, _ = curves.shape
    lengths = mask.sum(axis=1)
    cuts = np.clip(cuts, min_length, np.maximum(lengths - min_length, min_length))
    m = np.arange(n_index)
    # Frame j of a tail cut at c is curves[i, c + j]; with the curves zero
    # past each segment's end and K zero frames more, those are one gather
    # of rows of the flattened curves (c + j < 2K), and zero past the end.
    padded = np.concatenate([curves, np.zeros_like(curves)], axis=1)
    padded = padded.reshape(-1, curves.shape[2])
    row_of = (2 * n_index) * np.arange(n)[None, :, None] + m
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
    tail_at = np.clip(t_len, 0, n_index)
    for _ in range(n_iter):
        head_mask = m < cuts[:, :, None]
        tail_mask = m < (lengths - cuts)[:, :, None]
        tails = np.take(padded, row_of + cuts[:, :, None], axis=0)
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
        tail_cost = rest[None] + tail_power[:, tail_at] - 2.0 * corr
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


def cut_segments(pk, lengths, select, cut, tail_class):
    """Segments with each selected one cut in two at within-segment index `cut`
    (one for all, or one per segment).

    The head keeps its class; the tail, `cut` frames later, gets
    `tail_class`. A selected segment whose head or tail would break its
    trial's length bounds, or whose length has no prior (a short trial's one
    segment), is left whole.

    Returns
    -------
    pk, lengths : _PackedSegments, ndarray
        The new segments (a new object), or ``None`` if none is cut.
    """
    cut = np.broadcast_to(np.asarray(cut, dtype=np.int64), lengths.shape)
    tail = lengths - cut
    ok = (
        select
        & pk.free
        & (cut >= pk.kmin)
        & (cut <= pk.kmax)
        & (tail >= pk.kmin)
        & (tail <= pk.kmax)
    )
    if not ok.any():
        return None
    rep = 1 + ok.astype(np.int64)
    head = np.cumsum(rep) - rep  # position of each old segment's head
    n_new = int(rep.sum())
    is_tail = np.zeros(n_new, dtype=bool)
    is_tail[head[ok] + 1] = True
    starts = np.repeat(pk.starts, rep)
    starts[is_tail] += cut[ok]
    classes = np.repeat(pk.classes, rep)
    classes[is_tail] = tail_class
    new_lengths = np.repeat(lengths, rep)
    new_lengths[head[ok]] = cut[ok]
    new_lengths[is_tail] = tail[ok]
    first = np.repeat(pk.first, rep) & ~is_tail
    last = np.repeat(pk.last, rep)
    last[head[ok]] = False
    trial = np.repeat(np.arange(len(pk.n_per_trial)), pk.n_per_trial)
    new_pk = replace(
        pk,
        starts=starts,
        classes=classes,
        first=first,
        last=last,
        trial_end=np.repeat(pk.trial_end, rep),
        kmin=np.repeat(pk.kmin, rep),
        kmax=np.repeat(pk.kmax, rep),
        free=np.repeat(pk.free, rep),
        n_per_trial=pk.n_per_trial
        + np.bincount(trial[ok], minlength=len(pk.n_per_trial)),
    )
    return new_pk, new_lengths


class SplitSearch:
    """Split moves: one class in use becomes two, another pair pools.

    The greedy merges and shifts (``_gphsmm_moves.MoveSearch``) cannot leave a
    mode where two motions share one class (or one segment) while another motion
    takes two classes: undoing it needs a class split and a merge at once.
    A proposal here frees a class (an empty one under the class bound, the
    pair with ``c`` with the best pure-merge gain, pooled, or the best pair
    without ``c``), then splits ``c`` (pooled, when in the pair) into itself
    and the free class, in one of two ways:

    * **partition**: the segments of ``c`` are cut into two groups by a
      2-means of their per-index curves (:func:`two_means`), for the class
      with the worst GP evidence per frame (not after pooling it: that only
      trades segments within a pair, as the greedy moves do);
    * **cut**: every segment of ``c`` is cut in two (the head keeps ``c``,
      the tail takes the free class), from a few evenly spaced common cuts,
      each aligned segment by segment (:func:`align_cuts`); the best-fitting
      alignments are scored (two motions found as one long segment), for
      the class with the longest segments on average, if longer than the
      length prior's mean.

    Each proposal is scored by the change of ``log p(X, segmentation)``
    computed from its statistics (GP evidence of the classes whose
    statistics change, class counts, lengths; see :meth:`gain`): exact, as
    every move's gain.
    Proposals are deterministic (no draw from the chain's random stream), so
    a chain in which no split is taken is the chain without the move.

    Parameters
    ----------
    chain : GibbsChain
        The chain.
    search : MoveSearch
        The current state of the moves (segments, statistics, evidence).
    n_classes : int or None
        Classes proposed for each kind of split (the worst evidence per
        frame, the longest segments); ``None`` proposes every class in use.
    current : float or None
        ``chain._log_joint_of`` of the search's segments with the search's
        statistics and evidence as reference, if the caller has it; computed
        on the first gain otherwise.
    """

    def __init__(self, chain, search, n_classes=N_SPLIT_CLASSES, current=None):
        self.chain = chain
        self.search = search
        self.n_classes = n_classes
        self._pair_cache = None
        self._current = current

    def _frees(self, c):
        """Ways to free a class for splitting ``c``: ``(kept, freed, pooled)``
        pairs, with ``kept`` the class split after pooling (``c`` or the pair's
        pooled class when ``c`` is in the pair), and ``freed`` the free one."""
        search = self.search
        st = search.stats
        used = st.counts.sum(axis=1) > 0
        out = []
        empty = np.flatnonzero(~used)
        if empty.size:
            out.append((c, int(empty[0]), None))
        active = np.flatnonzero(used)
        if len(active) < 2:
            return out
        pairs = self._pairs()
        # The best pair with `c` (split the pooled class), and the best without.
        seen = set()
        for _, x, y in pairs:
            if c in (x, y) and (x, y) not in seen:
                out.append((x, y, (x, y)))
                seen.add((x, y))
                break
        for _, x, y in pairs:
            if c not in (x, y):
                out.append((c, y, (x, y)))
                break
        return out

    def _pairs(self):
        """Pure-merge gains of every pair of classes in use, best first:
        ``(gain, x, y)`` with ``x < y`` (cached for the round)."""
        if self._pair_cache is None:
            search = self.search
            st = search.stats
            active = np.flatnonzero(st.counts.sum(axis=1) > 0)
            count_gain = search.count_gains(active)
            merged = search.merge_evidence(active)
            pairs = [
                (
                    merged[(int(x), int(y))]
                    - search.evidence[x]
                    - search.evidence[y]
                    + count_gain[i, j],
                    int(x),
                    int(y),
                )
                for i, x in enumerate(active)
                for j, y in enumerate(active)
                if i < j
            ]
            pairs.sort(key=lambda p: (-p[0], p[1], p[2]))
            self._pair_cache = pairs
        return self._pair_cache

    def proposals(self):
        """Every proposal of the round: ``(name, pk, lengths)`` of the new
        segments, each once (the same pooling, class split and freed class
        reached from two classes is one proposal)."""
        search = self.search
        pk, lengths, st = search.pk, search.lengths, search.stats
        frames = st.counts.sum(axis=1)
        active = np.flatnonzero(frames > 0)
        # Partitions of the classes worst explained (evidence per frame),
        # cuts of the classes with the longest segments (mean length).
        per_frame = search.evidence[active] / frames[active]
        n_segs = np.bincount(pk.classes, minlength=len(frames))[active]
        mean_length = frames[active] / np.maximum(n_segs, 1)
        # A cut halves segments: only classes whose segments are longer, on
        # average, than the length prior's mean are cut.
        long = mean_length > self.chain.settings.mean_length
        plans = [
            (active[np.argsort(per_frame, kind="stable")], "partition"),
            (active[long][np.argsort(-mean_length[long], kind="stable")], "cut"),
        ]
        if self.n_classes is not None:
            plans = [(order[: self.n_classes], kind) for order, kind in plans]
        packed, n_index = self.chain.packed, st.counts.shape[1]
        lo = int(pk.kmin.min())
        splits = {}  # the segments split -> (2-means groups, aligned cuts)
        curves = {}  # the segments split -> their curves and mask
        seen = set()
        out = []
        for c, kind in [(c, kind) for order, kind in plans for c in order.tolist()]:
            for kept, freed, pooled in self._frees(c):
                if (kept, freed, pooled, kind) in seen:
                    continue
                if kind == "partition" and pooled is not None and c in pooled:
                    # Pooling c with y and partitioning again only trades
                    # segments between the two: the greedy moves' business.
                    continue
                seen.add((kept, freed, pooled, kind))
                classes = pk.classes.copy()
                if pooled is not None:
                    classes[classes == pooled[1]] = pooled[0]
                select = classes == kept
                if np.count_nonzero(select) < 2:
                    continue
                # The segments split: `kept`'s, pooled or not.
                which = (
                    kept,
                    pooled if pooled is not None and kept in pooled else None,
                )
                if (which, kind) not in splits:
                    if which not in curves:
                        curves[which] = _segment_curves(
                            packed, pk.starts[select], lengths[select], n_index
                        )
                    splits[(which, kind)] = self._split_segments(
                        *curves[which], lengths[select], lo, kind, search.compiled
                    )
                group, cuts = splits[(which, kind)]
                if group is not None:
                    part = classes.copy()
                    part[np.flatnonzero(select)[group]] = freed
                    new_pk = replace(pk, classes=part)
                    out.append((("partition", kept, freed, pooled), new_pk, lengths))
                base = replace(pk, classes=classes)
                for cut, aligned in cuts:
                    each = np.zeros(len(lengths), dtype=np.int64)
                    each[select] = aligned
                    done = cut_segments(base, lengths, select, each, freed)
                    if done is not None:
                        out.append((("cut", kept, freed, pooled, cut), *done))
        return out

    @staticmethod
    def _split_segments(curves, mask, lengths, min_length, kind, compiled):
        """The 2-means groups of some segments (``kind="partition"``) or, for
        each starting cut, their aligned cuts (``"cut"``), from their curves
        (:func:`_segment_curves`); the alignment compiled as the search's GP
        evidence is (``MoveSearch.compiled``)."""
        if kind == "partition":
            return two_means(curves, mask), []
        hi = int(lengths.max()) - min_length
        group, cuts = None, []
        if hi >= min_length:
            grid = np.unique(np.linspace(min_length, hi, N_CUTS + 2)[1:-1].round())
            grid = grid.astype(np.int64)
            start = np.repeat(grid[:, None], len(lengths), axis=1)
            aligned, error = align_cuts(
                curves, mask, start, min_length, compiled=compiled
            )
            # Only the best-fitting alignments are scored exactly.
            keep = np.argsort(error, kind="stable")[:N_CUTS_SCORED]
            cuts = [(int(grid[k]), aligned[k]) for k in sorted(keep.tolist())]
        return group, cuts

    def gain(self, pk, lengths, touched=None):
        """Change of the joint for the segments ``pk``: ``(gain, stats)``.

        `touched` are the classes whose segments differ from the current
        ones (:meth:`touched` of the proposal's name): only their statistics
        are recomputed, from their segments in order, so every row equals
        the full recomputation's to the last bit (the other rows are the
        current ones, from a full recomputation too: the split moves run on a
        fresh search, before any greedy move). ``None`` recomputes every
        class.
        """
        chain, search = self.chain, self.search
        reference = (search.stats, search.evidence)
        if self._current is None:
            self._current = chain._log_joint_of(
                search.pk, search.lengths, search.stats, reference
            )[0]
        current = self._current
        ref = search.stats
        if touched is None:
            stats = chain.packed_stats(pk, pk.starts, lengths, pk.classes)
            rows = np.arange(stats.counts.shape[0])
        else:
            rows = np.asarray(sorted(touched), dtype=np.int64)
            stats = self._touched_stats(pk, lengths, rows)
        # The GP evidence of the classes whose statistics changed, in one
        # batch; the count and length terms in full.
        changed = rows[
            np.any(stats.counts[rows] != ref.counts[rows], axis=1)
            | np.any(stats.sums[rows] != ref.sums[rows], axis=(1, 2))
            | np.any(stats.sumsq[rows] != ref.sumsq[rows], axis=1)
        ]
        evidence = search.evidence.copy()
        if changed.size:
            evidence[changed] = search.class_evidence(
                stats.counts[changed], stats.sums[changed], stats.sumsq[changed]
            )
        n_classes, eps = stats.counts.shape[0], search.eps
        value = (
            evidence.sum()
            + _row_term(stats.trans, n_classes, eps).sum()
            + _row_term(stats.start, n_classes, eps)
            + _row_term(stats.end, n_classes, eps)
            + chain.log_len[lengths[pk.free]].sum()
        )
        return float(value) - current, stats

    @staticmethod
    def touched(name):
        """The classes whose segments a proposal ``name`` changes."""
        _, kept, freed, pooled = name[:4]
        return {kept, freed, *(pooled or ())}

    def _touched_stats(self, pk, lengths, rows):
        """The statistics of the segments ``pk``: those of the classes `rows`
        from their segments, the others the current ones; the count tables
        in full (``GibbsChain.packed_stats``'s, by counting)."""
        chain, ref = self.chain, self.search.stats
        n_classes, n_index = ref.counts.shape
        index = np.full(n_classes, -1, dtype=np.int64)
        index[rows] = np.arange(len(rows))
        select = index[pk.classes] >= 0
        part = segment_statistics(
            chain.packed,
            np.ascontiguousarray(pk.starts[select]),
            np.ascontiguousarray(lengths[select]),
            index[pk.classes[select]],
            len(rows),
            n_index,
        )
        counts, sums, sumsq = ref.counts.copy(), ref.sums.copy(), ref.sumsq.copy()
        counts[rows], sums[rows], sumsq[rows] = part
        classes = pk.classes
        inner = np.flatnonzero(~pk.last)
        trans = np.bincount(
            classes[inner] * n_classes + classes[inner + 1],
            minlength=n_classes * n_classes,
        ).reshape(n_classes, n_classes)
        start = np.bincount(classes[pk.first], minlength=n_classes)
        end = np.bincount(classes[pk.last], minlength=n_classes)
        return type(ref)(
            counts, sums, sumsq, *(t.astype(float) for t in (trans, start, end))
        )

    def best(self, threshold):
        """The best proposal if its gain exceeds `threshold`.

        Returns
        -------
        move : tuple or None
            ``(gain, pk, lengths, stats, name)``, or ``None``.
        """
        chosen = None
        for name, pk, lengths in self.proposals():
            g, stats = self.gain(pk, lengths, self.touched(name))
            if g > threshold and (chosen is None or g > chosen[0]):
                chosen = (g, pk, lengths, stats, name)
        return chosen
