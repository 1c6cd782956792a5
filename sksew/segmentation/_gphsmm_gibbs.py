"""The blocked-Gibbs sampler of the GP-HSMM, apart from the estimator.

:class:`GPHSMMSegmenter` validates the input, builds the features and the
per-trial length bounds, and hands them to :func:`run_chain`, which runs one
restart of the sampler. This module holds the model's probability maths (length
prior, smoothed count tables, Dirichlet-multinomial count probability, the GP
emission tables) and the chain; numba kernels live in ``_gphsmm_kernels.py``.
"""

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import gammaln
from threadpoolctl import threadpool_limits

from sksew.segmentation._gp import gp_log_evidence, gp_predictive, index_kernel
from sksew.segmentation._gphsmm_kernels import (
    add_statistics,
    backward_sample,
    forward_filter,
    segment_statistics,
    viterbi,
)
from sksew.segmentation._gphsmm_moves import MoveSearch
from sksew.segmentation._gphsmm_split import SplitSearch
from sksew.utils._trials import pack_trials

__all__ = [
    "ChainResult",
    "GibbsChain",
    "LengthBounds",
    "SamplerSettings",
    "Segments",
    "emission_tables",
    "length_log_prior",
    "log_probs",
    "run_chain",
    "viterbi_segments",
]

# Smoothing of the start, transition and end counts (Nakamura et al. 2017).
EPS = 0.1
# Split moves per move round (each must raise the joint).
MAX_SPLITS = 2
# Search range of the learnt noise precision (beta="auto"), standardised units.
BETA_RANGE = (1e-2, 1e4)
# Starting value of the learnt noise precision (the original work's beta).
BETA_START = 10.0


class Segments(NamedTuple):
    """The segmentation of one trial (or of one stretch of it).

    Attributes
    ----------
    starts : ndarray of shape (n_segments,)
        Int64 first frame of each segment.
    lengths : ndarray of shape (n_segments,)
        Int64 number of frames of each segment.
    classes : ndarray of shape (n_segments,)
        Int64 class of each segment.
    """

    starts: np.ndarray
    lengths: np.ndarray
    classes: np.ndarray

    def labels(self):
        """Return the class of every frame.

        Returns
        -------
        labels : ndarray of shape (sum(lengths),)
            Int64 class of every frame covered by the segments.
        """
        return np.repeat(self.classes, self.lengths)


class LengthBounds(NamedTuple):
    """The segment lengths a trial allows and their log prior.

    Attributes
    ----------
    min_length, max_length : int
        Shortest and longest segment of the trial, in frames. A trial shorter
        than the estimator's `min_length` is one segment: both equal its length.
    log_prior : ndarray of shape (max_length + 1,)
        Log prior of each length; ``-inf`` outside the allowed range.
    """

    min_length: int
    max_length: int
    log_prior: np.ndarray


@dataclass(frozen=True)
class SamplerSettings:
    """Model and inference settings of one chain, fixed by the estimator's fit.

    Attributes
    ----------
    n_classes : int
        Number of classes C.
    min_length, max_length : int
        Length bounds in frames (``max_length`` is K, the number of GP indices).
    mean_length : float
        Mean of the length prior, in frames.
    theta : ndarray of shape (4,)
        Kernel parameters of the class GPs.
    beta : float or None
        Noise precision of the GPs; ``None`` learns it (type-II maximum
        likelihood after every sweep).
    variance_as_std : bool
        Use the predictive variance in place of the standard deviation.
    max_iter : int
        Most sweeps.
    tol : float
        Fraction of frames whose class may still change at convergence.
    block_length : int
        About how many frames one Gibbs step resamples.
    merge_classes : bool
        Whether scheduled sweeps end with class-merge and boundary-shift moves.
    length_cv : float or None
        Coefficient of variation of the gamma length prior; ``None`` is the
        Poisson prior in frames (see :func:`length_log_prior`).
    split_classes : bool
        Whether the move rounds also try the split moves
        (:meth:`GibbsChain.merge_classes`).
    """

    n_classes: int
    min_length: int
    max_length: int
    mean_length: float
    theta: np.ndarray
    beta: float | None
    variance_as_std: bool
    max_iter: int
    tol: float
    block_length: int
    merge_classes: bool
    length_cv: float | None = None
    split_classes: bool = True

    @property
    def learn_beta(self):
        """Whether the noise precision is learnt."""
        return self.beta is None


class ChainResult(NamedTuple):
    """What one restart of the sampler returns.

    Attributes
    ----------
    segments : list of Segments
        The last sample, one per trial.
    log_likelihood : ndarray of shape (n_sweeps,)
        Joint log probability after every sweep.
    converged : bool
        Whether the chain settled (see :func:`run_chain`) before `max_iter`
        sweeps.
    beta : float
        Noise precision of the last sample.
    changed : float
        Fraction of the frames whose class changed in the last sweep.
    """

    segments: list
    log_likelihood: np.ndarray
    converged: bool
    beta: float
    changed: float


def log_probs(counts, live=None):
    """Log of smoothed, normalised counts ``(N + eps) / (N_row + C eps)``.

    Parameters
    ----------
    counts : ndarray of shape (..., C)
        Start, end or transition counts; the last axis is normalised.
    live : ndarray of shape (C,) of bool, default=None
        Classes that may be entered; the others get ``-inf`` and ``C`` counts
        only the live ones. ``None`` means all.

    Returns
    -------
    log_probs : ndarray of the shape of `counts`
        Log probabilities.
    """
    if live is None:
        total = counts.sum(axis=-1, keepdims=True)
        return np.log((counts + EPS) / (total + counts.shape[-1] * EPS))
    out = np.full(counts.shape, -np.inf)
    out[..., live] = log_probs(counts[..., live])
    return out


def _forward_args(tables, bounds):
    """The model's arguments of ``forward_filter`` and ``viterbi``, in order."""
    means, inv_var, log_norm, log_start, log_end, log_trans = tables
    kmin, kmax, log_len = bounds
    return means, inv_var, log_norm, log_len, kmin, kmax, log_start, log_end, log_trans


def log_marginal(Y, tables, bounds):
    """``log p(Y)`` of one trial under a model, every segmentation summed out.

    Parameters
    ----------
    Y : ndarray of shape (n_frames, n_features)
        Features of the trial.
    tables : tuple
        ``(means, inv_var, log_norm, log_start, log_end, log_trans)``, as for
        :func:`viterbi_segments`.
    bounds : LengthBounds
        The trial's length bounds.

    Returns
    -------
    log_marginal : float
        The forward algorithm's log marginal likelihood.
    """
    return forward_filter(Y, *_forward_args(tables, bounds))[2]


def viterbi_segments(Y, tables, bounds):
    """The most probable segmentation of one trial under a model.

    Parameters
    ----------
    Y : ndarray of shape (n_frames, n_features)
        Features of the trial.
    tables : tuple
        ``(means, inv_var, log_norm, log_start, log_end, log_trans)``: the GP
        emission tables and the log start, end and transition probabilities.
    bounds : LengthBounds
        The trial's length bounds.

    Returns
    -------
    segments : Segments or None
        ``None`` when no segmentation has a finite probability (every
        emission underflows).
    """
    starts, lengths, classes, _ = viterbi(Y, *_forward_args(tables, bounds))
    if len(starts) == 0:
        return None
    return Segments(starts, lengths, classes)


def length_log_prior(min_length, max_length, mean_length, length_cv=None):
    """Log prior of the segment lengths, normalised over the allowed range.

    ``length_cv=None`` is the original work's Poisson prior in frames, whose
    standard deviation is ``sqrt(mean_length)`` frames: its width in seconds
    depends on the frame rate. A number is a gamma prior with that coefficient
    of variation (standard deviation over mean), evaluated at every allowed
    length and normalised over them: ``log p(k) = (a - 1) log k - a k / m +
    const`` with shape ``a = 1 / length_cv**2`` and mean ``m = mean_length``.
    Its shape does not depend on the unit of the lengths, so the same
    durations give the same prior in seconds at any frame rate, and at the
    coarse rate of coarse-to-fine.

    Parameters
    ----------
    min_length, max_length : int
        The allowed lengths, in frames.
    mean_length : float
        The mean of the prior (before truncation), in frames.
    length_cv : float or None, default=None
        Coefficient of variation of the gamma prior; ``None`` for Poisson.

    Returns
    -------
    log_prior : ndarray of shape (max_length + 1,)
        ``-inf`` below `min_length`.
    """
    table = np.full(max_length + 1, -np.inf)
    k = np.arange(min_length, max_length + 1, dtype=np.float64)
    if length_cv is None:
        logp = k * np.log(mean_length) - mean_length - gammaln(k + 1)
    else:
        shape = 1.0 / (length_cv * length_cv)
        logp = (shape - 1.0) * np.log(k) - shape * k / mean_length
    table[min_length:] = logp - np.logaddexp.reduce(logp)
    return table


def emission_tables(counts, sums, kernel, beta, variance_as_std):
    """GP emission tables ``means, inv_var, log_norm`` and predictive variance.

    Parameters
    ----------
    counts : ndarray of shape (C, K)
        Frames of each class at each within-segment index.
    sums : ndarray of shape (C, K, D)
        Sum of those frames' features.
    kernel : ndarray of shape (K, K)
        Kernel matrix over the indices.
    beta : float
        Noise precision.
    variance_as_std : bool
        Use the variance where the density expects the standard deviation.

    Returns
    -------
    means : ndarray of shape (C, K, D)
    inv_var, log_norm, var : ndarray of shape (C, K)
        Inverse spread, log normaliser of a frame's density, and predictive
        variance.
    """
    n_classes, n_index, n_features = sums.shape
    means = np.empty((n_classes, n_index, n_features))
    var = np.empty((n_classes, n_index))
    for c in range(n_classes):
        means[c], var[c] = gp_predictive(counts[c], sums[c], kernel, beta)
    # The density uses the predictive variance; the reference implementation
    # passed the variance where the standard deviation belongs (its square).
    spread = var * var if variance_as_std else var
    inv_var = 1.0 / spread
    log_norm = -0.5 * n_features * np.log(2.0 * np.pi * spread)
    return means, inv_var, log_norm, var


def _dirichlet_multinomial(counts):
    """Log marginal probability of counts under a symmetric Dirichlet(eps)."""
    n = counts.shape[-1]
    return np.sum(
        gammaln(n * EPS)
        - gammaln(counts.sum(axis=-1) + n * EPS)
        + np.sum(gammaln(counts + EPS) - gammaln(EPS), axis=-1)
    )


def _count_log_prob(trans, start, end):
    return (
        _dirichlet_multinomial(trans)
        + _dirichlet_multinomial(start)
        + _dirichlet_multinomial(end)
    )


def _relabel_counts(trans, start, end, src, dst):
    """Count tables after class ``src`` is renamed ``dst``."""
    trans, start, end = trans.copy(), start.copy(), end.copy()
    trans[dst] += trans[src]
    trans[src] = 0.0
    trans[:, dst] += trans[:, src]
    trans[:, src] = 0.0
    for vec in (start, end):
        vec[dst] += vec[src]
        vec[src] = 0.0
    return trans, start, end


class _Statistics(NamedTuple):
    """Per-class GP statistics and count tables of a whole segmentation."""

    counts: np.ndarray
    sums: np.ndarray
    sumsq: np.ndarray
    trans: np.ndarray
    start: np.ndarray
    end: np.ndarray


@dataclass
class _PackedSegments:
    """Every segment of every trial as flat arrays, for the class moves.

    ``starts`` index the packed features; ``first``/``last`` mark a trial's
    first and last segment; ``kmin``/``kmax`` are the segment's trial bounds;
    ``free`` marks segments whose length has a prior (not a short trial's).
    """

    starts: np.ndarray
    classes: np.ndarray
    first: np.ndarray
    last: np.ndarray
    trial_end: np.ndarray
    kmin: np.ndarray
    kmax: np.ndarray
    free: np.ndarray
    n_per_trial: np.ndarray

    def lengths(self, starts):
        """Lengths of the segments if they started at `starts`."""
        following = np.empty_like(starts)
        following[:-1] = starts[1:]
        following[self.last] = self.trial_end[self.last]
        return following - starts

    def moved(self, src, dst, delta, lengths=None):
        """Starts, lengths and classes with class ``src`` renamed ``dst`` and moved.

        Every segment of class ``src`` (except a trial's first) starts
        ``delta`` frames later; a shift that would break the length bounds of
        the segment or of its successor is left out. ``None`` when no
        bound-keeping version exists. `lengths` are the current lengths
        (computed when not given).
        """
        if lengths is None:
            lengths = self.lengths(self.starts)
        is_src = self.classes == src
        move = np.flatnonzero(is_src & ~self.first)
        for _ in range(4):
            # Moving start j changes the lengths of segments j - 1 and j only.
            new = lengths.copy()
            new[move] -= delta
            new[move - 1] += delta
            bad = (new < self.kmin) | (new > self.kmax)
            if not bad.any():
                starts = self.starts.copy()
                starts[move] += delta
                return starts, new, np.where(is_src, dst, self.classes)
            bad_next = np.zeros_like(bad)
            bad_next[:-1] = bad[1:]
            move = move[~(bad[move] | bad_next[move])]
        return None


class GibbsChain:
    """State and bookkeeping of one blocked-Gibbs chain (not user-facing).

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features of the training trials.
    bounds : list of LengthBounds
        The length bounds of each trial.
    settings : SamplerSettings
        Model and inference settings.
    seed : int
        Seed of the chain's :class:`numpy.random.Generator`.
    """

    def __init__(self, features, bounds, settings, seed):
        self.features = features
        self.bounds = bounds
        self.settings = settings
        self.rng = np.random.default_rng(seed)
        self.beta = BETA_START if settings.learn_beta else settings.beta
        n_classes, n_index = settings.n_classes, settings.max_length
        n_features = features[0].shape[1]
        self.kernel = index_kernel(n_index, settings.theta)
        self.log_len = length_log_prior(
            settings.min_length, n_index, settings.mean_length, settings.length_cv
        )
        self.packed, self.offsets = pack_trials(features)
        self.counts = np.zeros((n_classes, n_index))
        self.sums = np.zeros((n_classes, n_index, n_features))
        self.sumsq = np.zeros((n_classes, n_index))
        self.trans = np.zeros((n_classes, n_classes))
        self.start = np.zeros(n_classes)
        self.end = np.zeros(n_classes)
        self.segs = []

    # -- statistics -----------------------------------------------------------
    def _update(self, trial, seg, c_prev, c_next, sign):
        starts, lengths, classes = seg
        s = self.settings
        part = segment_statistics(
            self.features[trial], starts, lengths, classes, s.n_classes, s.max_length
        )
        add_statistics(self.counts, self.sums, self.sumsq, (part, sign))
        if len(classes) > 1:
            np.add.at(self.trans, (classes[:-1], classes[1:]), sign)
        if c_prev < 0:
            self.start[classes[0]] += sign
        else:
            self.trans[c_prev, classes[0]] += sign
        if c_next < 0:
            self.end[classes[-1]] += sign
        else:
            self.trans[classes[-1], c_next] += sign

    def _tables(self):
        means, inv_var, log_norm, _ = emission_tables(
            self.counts,
            self.sums,
            self.kernel,
            self.beta,
            self.settings.variance_as_std,
        )
        return means, inv_var, log_norm

    def _statistics(self):
        return _Statistics(
            self.counts, self.sums, self.sumsq, self.trans, self.start, self.end
        )

    def update_beta(self):
        """Set the noise precision to the one that maximises the GP evidence.

        Type-II maximum likelihood given the current segmentation: the sum
        over classes of :func:`gp_log_evidence` is maximised over ``log beta``
        in `BETA_RANGE` (bounded Brent search).

        Returns
        -------
        beta : float
            The new noise precision.
        """
        active = np.flatnonzero(self.counts.sum(axis=1) > 0)

        def negative_evidence(log_beta):
            beta = float(np.exp(log_beta))
            return -sum(
                gp_log_evidence(
                    self.counts[c], self.sums[c], self.sumsq[c], self.kernel, beta
                )
                for c in active
            )

        lo, hi = np.log(BETA_RANGE)
        result = minimize_scalar(
            negative_evidence,
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-3},
        )
        self.beta = float(np.exp(result.x))
        return self.beta

    # -- class-merge and boundary-shift moves ----------------------------------
    def _packed_segments(self):
        """All segments as flat arrays with starts into the packed features."""
        starts = np.concatenate(
            [seg.starts + off for seg, off in zip(self.segs, self.offsets[:-1])]
        )
        classes = np.concatenate([seg.classes for seg in self.segs])
        n_per_trial = np.array([len(seg.starts) for seg in self.segs])
        trial = np.repeat(np.arange(len(self.segs)), n_per_trial)
        last = np.cumsum(n_per_trial) - 1
        first = np.zeros(len(starts), dtype=bool)
        first[last - n_per_trial + 1] = True
        is_last = np.zeros(len(starts), dtype=bool)
        is_last[last] = True
        kmin = np.array([b.min_length for b in self.bounds])[trial]
        kmax = np.array([b.max_length for b in self.bounds])[trial]
        return _PackedSegments(
            starts=starts,
            classes=classes,
            first=first,
            last=is_last,
            trial_end=self.offsets[1:][trial],
            kmin=kmin,
            kmax=kmax,
            # Single-segment (short) trials never move and have length prior 0.
            free=kmin == self.settings.min_length,
            n_per_trial=n_per_trial,
        )

    def packed_stats(self, pk, starts, lengths, classes):
        """Per-class sufficient statistics and counts of a packed segmentation."""
        s = self.settings
        n_classes = s.n_classes
        counts, sums, sumsq = segment_statistics(
            self.packed, starts, lengths, classes, n_classes, s.max_length
        )
        inner = ~pk.last
        trans = np.zeros((n_classes, n_classes))
        np.add.at(trans, (classes[inner], classes[np.r_[False, inner[:-1]]]), 1.0)
        start = np.bincount(classes[pk.first], minlength=n_classes).astype(float)
        end = np.bincount(classes[pk.last], minlength=n_classes).astype(float)
        return _Statistics(counts, sums, sumsq, trans, start, end)

    def _candidate_stats(self, pk, lengths, stats, moved, src, dst):
        """Statistics after a move, updated from the segments it changes."""
        starts, new_lengths, classes = moved
        counts, sums, sumsq = (arr.copy() for arr in stats[:3])
        changed = (
            (starts != pk.starts) | (new_lengths != lengths) | (classes != pk.classes)
        )
        if changed.any():
            s = self.settings
            add_statistics(
                counts,
                sums,
                sumsq,
                *(
                    (
                        segment_statistics(
                            self.packed,
                            *(np.ascontiguousarray(arr[changed]) for arr in seg),
                            s.n_classes,
                            s.max_length,
                        ),
                        sign,
                    )
                    for seg, sign in (
                        ((pk.starts, lengths, pk.classes), -1.0),
                        ((starts, new_lengths, classes), 1.0),
                    )
                ),
            )
        trans, start, end = (
            _relabel_counts(stats.trans, stats.start, stats.end, src, dst)
            if src != dst
            else (stats.trans, stats.start, stats.end)
        )
        return _Statistics(counts, sums, sumsq, trans, start, end)

    def _log_joint_of(self, pk, lengths, stats, reference=None):
        """Joint log probability; ``reference = (stats, evidence)`` skips the
        GP evidence of every class whose statistics equal the reference's."""
        evidence = np.empty(stats.counts.shape[0])
        same = np.zeros(stats.counts.shape[0], dtype=bool)
        if reference is not None:
            # Every class at once (as array_equal, class by class).
            same = np.all(stats.counts == reference[0].counts, axis=1) & np.all(
                stats.sums == reference[0].sums, axis=(1, 2)
            )
        for c in range(stats.counts.shape[0]):
            if same[c]:
                evidence[c] = reference[1][c]
            else:
                evidence[c] = gp_log_evidence(
                    stats.counts[c],
                    stats.sums[c],
                    stats.sumsq[c],
                    self.kernel,
                    self.beta,
                )
        total = evidence.sum() + _count_log_prob(stats.trans, stats.start, stats.end)
        total += self.log_len[lengths[pk.free]].sum()
        return float(total), evidence

    def log_joint(self):
        """``log p(X, segmentation)``: GP evidence, lengths and class counts.

        Returns
        -------
        log_joint : float
            Joint log probability of the features and the current segmentation.
        """
        pk = self._packed_segments()
        lengths = pk.lengths(pk.starts)
        return self._log_joint_of(pk, lengths, self._statistics())[0]

    def merge_classes(self, split=True):
        """Greedy class-merge, boundary-shift and split moves that raise the joint.

        A candidate renames class ``b`` to ``a`` (or keeps ``a = b``) and moves
        the starts of its segments by ``delta`` frames in ``-2..2``; the best
        candidate is taken while it raises ``log p(X, segmentation)``. The
        candidates are scored by their change of the joint, from the
        statistics of the classes they touch
        (:class:`~sksew.segmentation._gphsmm_moves.MoveSearch`); all merges
        and shifts are scored, the merge-and-shift variants for the best-ranked
        pairs. With `split`, the split moves come first
        (:class:`~sksew.segmentation._gphsmm_split.SplitSearch`: a class in
        use becomes two while another pair pools, or into an empty class):
        the best is taken if it raises the joint, and tried again after it
        (at most `MAX_SPLITS`), before the greedy moves.

        Parameters
        ----------
        split : bool, default=True
            Whether to try the split moves.

        Returns
        -------
        n_moves : int
            Number of moves made.
        """
        pk = self._packed_segments()
        lengths = pk.lengths(pk.starts)
        stats = self.packed_stats(pk, pk.starts, lengths, pk.classes)
        search = MoveSearch(self, pk, lengths, stats, EPS)
        # The search has every class's evidence; no GP solve is repeated here.
        current, _ = self._log_joint_of(pk, lengths, stats, (stats, search.evidence))
        n_moves, n_splits = 0, 0
        # The split moves are tried first (the greedy moves can climb away
        # from a split that would pay), and again after a split is taken.
        try_split = split
        for _ in range(self.settings.n_classes * 2 + MAX_SPLITS):
            threshold = 1e-9 * max(1.0, abs(current))
            move = None
            if try_split:
                # The joint of the round's first search is `current` (the same
                # call); after a split it is recomputed, not summed.
                move = SplitSearch(
                    self, search, current=current if n_splits == 0 else None
                ).best(threshold)
            if move is None:
                try_split = False
                key, gain = search.best(threshold)
                if key is None:
                    break
                search.apply(key, self._candidate_stats)
            else:
                gain, pk, lengths, stats, _ = move
                # A split changes the segments: the search keeps only what
                # the classes it leaves alone give.
                search = search.carried(pk, lengths, stats)
                n_splits += 1
                try_split = n_splits < MAX_SPLITS
            current += gain
            n_moves += 1
        if n_moves:
            self._set_moved(search.pk, search.lengths, search.stats)
        return n_moves

    def _set_moved(self, pk, lengths, stats):
        (self.counts, self.sums, self.sumsq, self.trans, self.start, self.end) = stats
        split = np.cumsum(pk.n_per_trial)[:-1]
        self.segs = [
            Segments(st - off, ln, cl)
            for st, ln, cl, off in zip(
                np.split(pk.starts, split),
                np.split(lengths, split),
                np.split(pk.classes, split),
                self.offsets[:-1],
            )
        ]

    # -- initialisation -------------------------------------------------------
    def load(self, segments):
        """Start from given segmentations, one per trial, within the bounds."""
        self.segs = []
        for trial, seg in enumerate(segments):
            self.segs.append(seg)
            self._update(trial, seg, -1, -1, 1.0)

    def initialise(self):
        """Random segmentation from the length prior, random classes."""
        n_classes, n_index = self.settings.n_classes, self.settings.max_length
        flat = np.full(n_classes, -np.log(n_classes))
        flat_trans = np.full((n_classes, n_classes), -np.log(n_classes))
        means = np.zeros((n_classes, n_index, 1))
        zeros = np.zeros((n_classes, n_index))
        self.segs = []
        for trial, Y in enumerate(self.features):
            kmin, kmax, log_len = self.bounds[trial]
            zeros_y = np.zeros((Y.shape[0], 1))
            tables = (zeros_y, means, zeros, zeros, log_len, kmin, kmax)
            _, msg, _ = forward_filter(*tables, flat, flat, flat_trans)
            seg = Segments(*backward_sample(*tables, msg, flat, flat_trans, self.rng))
            self.segs.append(seg)
            self._update(trial, seg, -1, -1, 1.0)

    # -- hard-EM step ---------------------------------------------------------
    def viterbi_pass(self):
        """Give every trial its Viterbi segmentation under the current model.

        A hard-EM step: the GPs and count tables of the current segmentation
        give each trial its most probable segmentation, which replaces it
        (a trial whose emissions all underflow keeps its own).

        Returns
        -------
        changed : bool
            Whether any frame's label changed.
        """
        tables = (
            *self._tables(),
            log_probs(self.start),
            log_probs(self.end),
            log_probs(self.trans),
        )
        changed = False
        for trial, (Y, bounds, old) in enumerate(
            zip(self.features, self.bounds, list(self.segs))
        ):
            new = viterbi_segments(Y, tables, bounds)
            if new is None:
                continue
            changed |= not np.array_equal(new.labels(), old.labels())
            self._update(trial, old, -1, -1, -1.0)
            self._update(trial, new, -1, -1, 1.0)
            self.segs[trial] = new
        return changed

    # -- one sweep ------------------------------------------------------------
    def _blocks(self, trial, block_length):
        """Cut a trial's segmentation at boundaries into stretches of ~L frames."""
        starts, lengths, _ = self.segs[trial]
        ends = starts + lengths
        n_frames = self.features[trial].shape[0]
        if n_frames <= block_length:
            return [(0, len(starts))]
        target = self.rng.uniform(0.25, 1.0) * block_length
        cuts = [0]
        for j in range(1, len(starts)):
            if ends[j - 1] - starts[cuts[-1]] >= target:
                cuts.append(j)
                target = block_length
        cuts.append(len(starts))
        return [(cuts[i], cuts[i + 1]) for i in range(len(cuts) - 1)]

    def sweep(self):
        """One blocked-Gibbs sweep: every frame is resampled once.

        A block is a stretch of a long trial (cut at current boundaries) or a
        group of whole short trials with about `block_length` frames in all;
        the class GPs and tables are refitted once per block, without it.
        """
        block_length = self.settings.block_length
        groups, pending, pending_frames = [], [], 0
        for trial in self.rng.permutation(len(self.features)):
            parts = self._blocks(trial, block_length)
            starts, lengths, classes = self.segs[trial]
            # Pieces of one trial are resampled in place; keep them as lists.
            self.segs[trial] = [
                Segments(starts[i:j], lengths[i:j], classes[i:j]) for i, j in parts
            ]
            if len(parts) > 1:
                groups.extend([(trial, b)] for b in range(len(parts)))
                continue
            pending.append((trial, 0))
            pending_frames += self.features[trial].shape[0]
            if pending_frames >= block_length:
                groups.append(pending)
                pending, pending_frames = [], 0
        if pending:
            groups.append(pending)
        for g in self.rng.permutation(len(groups)):
            self._resample_group(groups[g])
        for trial in range(len(self.features)):
            pieces = self.segs[trial]
            self.segs[trial] = Segments(
                *(np.concatenate([p[m] for p in pieces]) for m in range(3))
            )

    def _neighbours(self, trial, b):
        pieces = self.segs[trial]
        c_prev = int(pieces[b - 1].classes[-1]) if b > 0 else -1
        c_next = int(pieces[b + 1].classes[0]) if b + 1 < len(pieces) else -1
        return c_prev, c_next

    def _resample_group(self, group):
        for trial, b in group:
            self._update(trial, self.segs[trial][b], *self._neighbours(trial, b), -1.0)
        means, inv_var, log_norm = self._tables()
        log_trans = log_probs(self.trans)
        trial_start, trial_end = log_probs(self.start), log_probs(self.end)
        for trial, b in group:
            c_prev, c_next = self._neighbours(trial, b)
            seg = self.segs[trial][b]
            a = int(seg.starts[0])
            stop = int(seg.starts[-1] + seg.lengths[-1])
            log_start = (
                trial_start if c_prev < 0 else np.ascontiguousarray(log_trans[c_prev])
            )
            log_end = (
                trial_end if c_next < 0 else np.ascontiguousarray(log_trans[:, c_next])
            )
            kmin, kmax, log_len = self.bounds[trial]
            Y = self.features[trial][a:stop]
            tables = (means, inv_var, log_norm, log_len, kmin, kmax)
            _, msg, _ = forward_filter(Y, *tables, log_start, log_end, log_trans)
            starts, lengths, classes = backward_sample(
                Y, *tables, msg, log_end, log_trans, self.rng
            )
            self.segs[trial][b] = Segments(starts + a, lengths, classes)
        for trial, b in group:
            self._update(trial, self.segs[trial][b], *self._neighbours(trial, b), 1.0)

    def labels(self):
        """Class of every frame of every trial, from the current segments.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            Int64 class of every frame.
        """
        return [seg.labels() for seg in self.segs]


# Sweeps per window of the stationarity test of a chain.
STATIONARY_WINDOW = 3


def _stationary(history, merged):
    """Whether the joint has stopped rising: the mean of the last window is no
    higher than the mean of the window before, with no class move in either."""
    w = STATIONARY_WINDOW
    if len(history) < 2 * w or any(merged[-2 * w :]):
        return False
    return np.mean(history[-w:]) <= np.mean(history[-2 * w : -w])


def run_chain(features, bounds, settings, seed, chain_id, verbose):
    """Initialise and run one chain.

    A chain stops when it has settled: when at most ``tol`` of the frames
    changed class in a sweep with no class move, or when it is stationary
    (the mean joint log probability of the last 3 sweeps is no higher than
    that of the 3 before, and no class move was made in those 6 sweeps): a
    Gibbs sampler at its stationary distribution keeps moving boundaries by a
    frame or two, so on long real recordings the first test alone is rarely
    met.

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features of the training trials.
    bounds : list of LengthBounds
        The length bounds of each trial.
    settings : SamplerSettings
        Model and inference settings.
    seed : int
        Seed of the chain.
    chain_id : int
        Number of the restart, for the progress lines.
    verbose : int
        Print one line per sweep when positive.

    Returns
    -------
    result : ChainResult
        The last sample and the chain's history.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        # The GP solves are small; BLAS threads only contend for the cores.
        return _run_chain_single_thread(
            features, bounds, settings, seed, chain_id, verbose
        )


def _run_chain_single_thread(features, bounds, settings, seed, chain_id, verbose):
    chain = GibbsChain(features, bounds, settings, seed)
    chain.initialise()
    labels = chain.labels()
    n_frames = sum(len(lab) for lab in labels)
    history, merged = [], []
    converged, changed = False, 1.0
    for sweep in range(settings.max_iter):
        tic = time.perf_counter()
        chain.sweep()
        # Moves after sweeps 1, 2, 4, 8, ... and the last: their cost is
        # amortised over the sweeps.
        scheduled = ((sweep + 1) & sweep) == 0 or sweep + 1 == settings.max_iter
        # No split after the last sweep: the sweeps after a split settle the
        # boundaries it moved.
        split = settings.split_classes and sweep + 1 < settings.max_iter
        n_merged = (
            chain.merge_classes(split=split)
            if settings.merge_classes and scheduled
            else 0
        )
        if settings.learn_beta:
            chain.update_beta()
        ll = chain.log_joint()
        new_labels = chain.labels()
        n_changed = sum(
            int(np.count_nonzero(o != n)) for o, n in zip(labels, new_labels)
        )
        changed = n_changed / n_frames
        labels = new_labels
        history.append(ll)
        merged.append(n_merged)
        if verbose:
            n_segments = sum(len(seg.starts) for seg in chain.segs)
            print(
                f"[GPHSMMSegmenter] init {chain_id} sweep {sweep + 1}: "
                f"log-likelihood {ll:.3f}, {n_segments} segments, "
                f"{changed:.2%} frames changed, {n_merged} merge(s), "
                f"{time.perf_counter() - tic:.3f} s"
            )
        if (changed <= settings.tol and not n_merged) or _stationary(history, merged):
            converged = True
            break
    return ChainResult(chain.segs, np.asarray(history), converged, chain.beta, changed)
