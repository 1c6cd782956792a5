"""Gaussian-process hidden semi-Markov model segmentation (GP-HSMM)."""

import time
import warnings
from numbers import Integral, Real

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from scipy.optimize import minimize_scalar
from scipy.signal import butter, sosfiltfilt
from scipy.special import gammaln
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

from sksew.segmentation._gp import gp_log_evidence, gp_predictive, index_kernel
from sksew.segmentation._gphsmm_kernels import (
    backward_sample,
    forward_filter,
    segment_log_likelihoods,
    segment_statistics,
    viterbi,
)
from sksew.utils._sklearn_compat import Interval, StrOptions, _fit_context
from sksew.utils._trials import check_trials, pack_trials

__all__ = ["GPHSMMSegmenter"]

# Smoothing of the start, transition and end counts (Nakamura et al. 2017).
_EPS = 0.1
# Search range of the learnt noise precision (beta="auto"), standardised units.
_BETA_RANGE = (1e-2, 1e4)
# Starting value of the learnt noise precision (the original work's beta).
_BETA_START = 10.0
_SEGMENT_COLUMNS = {
    "trial": np.int64,
    "start": np.int64,
    "stop": np.int64,
    "class": np.int64,
    "log_likelihood": np.float64,
}


def _log_probs(counts):
    """Log of smoothed, normalised counts ``(N + eps) / (N_row + C eps)``."""
    total = counts.sum(axis=-1, keepdims=True)
    return np.log((counts + _EPS) / (total + counts.shape[-1] * _EPS))


def _length_log_prior(min_length, max_length, mean_length):
    """Poisson log prior of the lengths, normalised over the allowed range."""
    table = np.full(max_length + 1, -np.inf)
    k = np.arange(min_length, max_length + 1, dtype=np.float64)
    logp = k * np.log(mean_length) - mean_length - gammaln(k + 1)
    table[min_length:] = logp - np.logaddexp.reduce(logp)
    return table


def _emission_tables(counts, sums, kernel, beta, variance_as_std):
    """GP emission tables ``means, inv_var, log_norm`` and predictive variance."""
    n_classes, n_index, n_features = sums.shape
    means = np.empty((n_classes, n_index, n_features))
    var = np.empty((n_classes, n_index))
    for c in range(n_classes):
        means[c], var[c], _ = gp_predictive(counts[c], sums[c], kernel, beta)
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
        gammaln(n * _EPS)
        - gammaln(counts.sum(axis=-1) + n * _EPS)
        + np.sum(gammaln(counts + _EPS) - gammaln(_EPS), axis=-1)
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


def _low_pass(trial, cutoff):
    """Zero-phase 4th-order Butterworth low-pass along the frames.

    ``cutoff`` is in cycles per frame (the cut-off in Hz over the frame rate).
    """
    if trial.shape[0] < 2:
        return trial
    sos = butter(4, 2.0 * cutoff, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), trial.shape[0] - 1)
    return sosfiltfilt(sos, trial, axis=0, padlen=padlen)


def _stillness(positions, half):
    """Displacement between the mean positions of the frames before and after.

    ``d[t] = || mean(x[t:t+h]) - mean(x[t-h:t]) ||`` (windows clipped at the
    trial's ends): about zero in the middle of a stretch of at least ``2 h``
    frames in which the hands stand still, and large during a motion.
    """
    n = positions.shape[0]
    csum = np.vstack([np.zeros((1, positions.shape[1])), np.cumsum(positions, 0)])
    t = np.arange(n)
    lo = np.maximum(t - half, 0)
    hi = np.minimum(t + half, n)
    before = (csum[t] - csum[lo]) / np.maximum(t - lo, 1)[:, None]
    after = (csum[hi] - csum[t]) / np.maximum(hi - t, 1)[:, None]
    return np.linalg.norm(after - before, axis=1)


def _refine(segs, positions, bounds, window):
    """Move every class change to the stillest frame within ``window`` frames.

    Boundaries between segments of different classes are visited from the
    first; each stays where the two segments it separates keep at most
    ``kmax`` frames and at least ``kmin`` (or one frame for a segment that
    has a neighbour of its own class on its other side, as it is merged with
    it). Boundaries inside a run of one class and all classes are unchanged.
    """
    starts, lengths, classes = segs
    kmin, kmax, _ = bounds
    if len(starts) < 2 or window == 0:
        return segs
    score = _stillness(positions, max(1, window // 3))
    edges = np.r_[starts, starts[-1] + lengths[-1]]
    same = np.r_[False, classes[1:] == classes[:-1], False]
    for j in np.flatnonzero(~same[1:-1]) + 1:
        left_min = 1 if same[j - 1] else kmin
        right_min = 1 if same[j + 1] else kmin
        lo = max(edges[j] - window, edges[j - 1] + left_min, edges[j + 1] - kmax)
        hi = min(edges[j] + window, edges[j + 1] - right_min, edges[j - 1] + kmax)
        if lo <= hi:
            edges[j] = lo + int(np.argmin(score[lo : hi + 1]))
    return edges[:-1].copy(), np.diff(edges), classes


class _Chain:
    """State and bookkeeping of one blocked-Gibbs chain (not user-facing).

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features of the training trials.
    bounds : list of tuple
        Per trial ``(kmin, kmax, log_len)``.
    config : dict
        Model and inference settings from :meth:`GPHSMMSegmenter.fit`.
    seed : int
        Seed of the chain's :class:`numpy.random.Generator`.
    """

    def __init__(self, features, bounds, config, seed):
        self.features = features
        self.bounds = bounds
        self.cfg = config
        self.rng = np.random.default_rng(seed)
        self.beta = _BETA_START if config["learn_beta"] else config["beta"]
        n_classes, n_index = config["n_classes"], config["max_length"]
        n_features = features[0].shape[1]
        self.kernel = index_kernel(n_index, config["theta"])
        self.log_len = _length_log_prior(
            config["min_length"], n_index, config["mean_length"]
        )
        self.packed, self.offsets = pack_trials(features)
        self.counts = np.zeros((n_classes, n_index))
        self.sums = np.zeros((n_classes, n_index, n_features))
        self.sumsq = np.zeros((n_classes, n_index))
        self.trans = np.zeros((n_classes, n_classes))
        self.start = np.zeros(n_classes)
        self.end = np.zeros(n_classes)

    # -- statistics -----------------------------------------------------------
    def _update(self, trial, seg, c_prev, c_next, sign):
        starts, lengths, classes = seg
        Y = self.features[trial]
        counts, sums, sumsq = segment_statistics(
            Y, starts, lengths, classes, self.cfg["n_classes"], self.cfg["max_length"]
        )
        self.counts += sign * counts
        self.sums += sign * sums
        self.sumsq += sign * sumsq
        empty = self.counts <= 0.5  # no drift where a class is empty
        self.sums[empty] = 0.0
        self.sumsq[empty] = 0.0
        seq = classes
        if len(seq) > 1:
            np.add.at(self.trans, (seq[:-1], seq[1:]), sign)
        if c_prev < 0:
            self.start[seq[0]] += sign
        else:
            self.trans[c_prev, seq[0]] += sign
        if c_next < 0:
            self.end[seq[-1]] += sign
        else:
            self.trans[seq[-1], c_next] += sign

    def _tables(self):
        cfg = self.cfg
        means, inv_var, log_norm, _ = _emission_tables(
            self.counts, self.sums, self.kernel, self.beta, cfg["variance_as_std"]
        )
        return means, inv_var, log_norm

    def update_beta(self):
        """Set the noise precision to the one that maximises the GP evidence.

        Type-II maximum likelihood given the current segmentation: the sum
        over classes of :func:`gp_log_evidence` is maximised over ``log beta``
        in `_BETA_RANGE` (bounded Brent search). Returns the new value.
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

        lo, hi = np.log(_BETA_RANGE)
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
            [seg[0] + off for seg, off in zip(self.segs, self.offsets[:-1])]
        )
        classes = np.concatenate([seg[2] for seg in self.segs])
        n_per_trial = np.array([len(seg[0]) for seg in self.segs])
        trial = np.repeat(np.arange(len(self.segs)), n_per_trial)
        last = np.cumsum(n_per_trial) - 1
        first = np.zeros(len(starts), dtype=bool)
        first[last - n_per_trial + 1] = True
        is_last = np.zeros(len(starts), dtype=bool)
        is_last[last] = True
        kmin = np.array([b[0] for b in self.bounds])[trial]
        kmax = np.array([b[1] for b in self.bounds])[trial]
        # Single-segment (short) trials never move and have length prior 0.
        free = kmin == self.cfg["min_length"]
        return dict(
            starts=starts,
            classes=classes,
            first=first,
            last=is_last,
            trial_end=self.offsets[1:][trial],
            kmin=kmin,
            kmax=kmax,
            free=free,
            n_per_trial=n_per_trial,
        )

    def _lengths(self, pk, starts):
        following = np.r_[starts[1:], 0]
        return np.where(pk["last"], pk["trial_end"], following) - starts

    def _moved(self, pk, src, dst, delta):
        """Starts and classes with class ``src`` renamed ``dst`` and moved.

        Every segment of class ``src`` (except a trial's first) starts
        ``delta`` frames later; a shift that would break the length bounds of
        the segment or of its predecessor is left out.
        """
        is_src = pk["classes"] == src
        move = is_src & ~pk["first"]
        for _ in range(4):
            starts = np.where(move, pk["starts"] + delta, pk["starts"])
            lengths = self._lengths(pk, starts)
            bad = (lengths < pk["kmin"]) | (lengths > pk["kmax"])
            if not bad.any():
                return starts, lengths, np.where(is_src, dst, pk["classes"])
            move &= ~(bad | np.r_[bad[1:], False])
        return None

    def _packed_stats(self, pk, starts, lengths, classes):
        cfg = self.cfg
        n_classes = cfg["n_classes"]
        counts, sums, sumsq = segment_statistics(
            self.packed, starts, lengths, classes, n_classes, cfg["max_length"]
        )
        inner = ~pk["last"]
        trans = np.zeros((n_classes, n_classes))
        np.add.at(trans, (classes[inner], classes[np.r_[False, inner[:-1]]]), 1.0)
        start = np.bincount(classes[pk["first"]], minlength=n_classes).astype(float)
        end = np.bincount(classes[pk["last"]], minlength=n_classes).astype(float)
        return counts, sums, sumsq, trans, start, end

    def _candidate_stats(self, pk, lengths, stats, moved, src, dst):
        """Statistics after a move, updated from the segments it changes."""
        starts, new_lengths, classes = moved
        counts, sums, sumsq = (arr.copy() for arr in stats[:3])
        changed = (
            (starts != pk["starts"])
            | (new_lengths != lengths)
            | (classes != pk["classes"])
        )
        if changed.any():
            cfg = self.cfg
            for seg, sign in (
                ((pk["starts"], lengths, pk["classes"]), -1.0),
                ((starts, new_lengths, classes), 1.0),
            ):
                part = segment_statistics(
                    self.packed,
                    *(np.ascontiguousarray(arr[changed]) for arr in seg),
                    cfg["n_classes"],
                    cfg["max_length"],
                )
                counts += sign * part[0]
                sums += sign * part[1]
                sumsq += sign * part[2]
            empty = counts <= 0.5
            sums[empty] = 0.0
            sumsq[empty] = 0.0
        trans, start, end = (
            _relabel_counts(*stats[3:], src, dst) if src != dst else stats[3:]
        )
        return counts, sums, sumsq, trans, start, end

    def _log_joint_of(self, pk, lengths, stats, reference=None):
        """Joint log probability; ``reference = (stats, evidence)`` skips the
        GP evidence of every class whose statistics equal the reference's."""
        counts, sums, sumsq, trans, start, end = stats
        beta = self.beta
        evidence = np.empty(counts.shape[0])
        for c in range(counts.shape[0]):
            if (
                reference is not None
                and np.array_equal(counts[c], reference[0][0][c])
                and np.array_equal(sums[c], reference[0][1][c])
            ):
                evidence[c] = reference[1][c]
            else:
                evidence[c] = gp_log_evidence(
                    counts[c], sums[c], sumsq[c], self.kernel, beta
                )
        total = evidence.sum() + _count_log_prob(trans, start, end)
        total += self.log_len[lengths[pk["free"]]].sum()
        return float(total), evidence

    def log_joint(self):
        """``log p(X, segmentation)``: GP evidence, lengths and class counts.

        Returns
        -------
        log_joint : float
            Joint log probability of the features and the current segmentation.
        """
        pk = self._packed_segments()
        lengths = self._lengths(pk, pk["starts"])
        stats = (self.counts, self.sums, self.sumsq, self.trans, self.start, self.end)
        return self._log_joint_of(pk, lengths, stats)[0]

    def merge_classes(self):
        """Greedy class-merge and boundary-shift moves that raise the joint.

        A candidate renames class ``b`` to ``a`` (or keeps ``a = b``) and moves
        the starts of its segments by ``delta`` frames in ``-2..2``; the best
        candidate is taken while it raises ``log p(X, segmentation)``.

        Returns
        -------
        n_moves : int
            Number of moves made.
        """
        pk = self._packed_segments()
        lengths = self._lengths(pk, pk["starts"])
        stats = self._packed_stats(pk, pk["starts"], lengths, pk["classes"])
        current, evidence = self._log_joint_of(pk, lengths, stats)
        n_moves = 0
        for _ in range(self.cfg["n_classes"] * 2):
            reference = (stats, evidence)
            active = np.flatnonzero(stats[0].sum(axis=1) > 0)
            best, chosen = current + 1e-9 * max(1.0, abs(current)), None
            for a in active:
                for b in active:
                    for delta in range(-2, 3):
                        if a == b and delta == 0:
                            continue
                        moved = self._moved(pk, b, a, delta)
                        if moved is None:
                            continue
                        cand = self._candidate_stats(pk, lengths, stats, moved, b, a)
                        value, cand_ev = self._log_joint_of(
                            pk, moved[1], cand, reference
                        )
                        if value > best:
                            best, chosen = value, (moved, cand, cand_ev)
            if chosen is None:
                break
            (starts, lengths, classes), stats, evidence = chosen
            pk["starts"], pk["classes"] = starts, classes
            current = best
            n_moves += 1
        if n_moves:
            (self.counts, self.sums, self.sumsq, self.trans, self.start, self.end) = (
                stats
            )
            split = np.cumsum(pk["n_per_trial"])[:-1]
            self.segs = [
                (st - off, ln, cl)
                for st, ln, cl, off in zip(
                    np.split(pk["starts"], split),
                    np.split(lengths, split),
                    np.split(pk["classes"], split),
                    self.offsets[:-1],
                )
            ]
        return n_moves

    # -- initialisation -------------------------------------------------------
    def initialise(self):
        """Random segmentation from the length prior, random classes."""
        cfg = self.cfg
        n_classes, n_index = cfg["n_classes"], cfg["max_length"]
        flat = np.full(n_classes, -np.log(n_classes))
        flat_trans = np.full((n_classes, n_classes), -np.log(n_classes))
        self.segs = []
        for trial, Y in enumerate(self.features):
            kmin, kmax, log_len = self.bounds[trial]
            zeros_y = np.zeros((Y.shape[0], 1))
            means = np.zeros((n_classes, n_index, 1))
            zeros = np.zeros((n_classes, n_index))
            _, msg, _ = forward_filter(
                zeros_y,
                means,
                zeros,
                zeros,
                log_len,
                kmin,
                kmax,
                flat,
                flat,
                flat_trans,
            )
            seg = backward_sample(
                zeros_y,
                means,
                zeros,
                zeros,
                log_len,
                kmin,
                kmax,
                msg,
                flat,
                flat_trans,
                self.rng,
            )
            self.segs.append(seg)
            self._update(trial, seg, -1, -1, 1.0)

    # -- one sweep ------------------------------------------------------------
    def _blocks(self, trial, block_length):
        """Cut a trial's segmentation at boundaries into stretches of ~L frames."""
        starts, lengths, classes = self.segs[trial]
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
        cfg = self.cfg
        groups, pending, pending_frames = [], [], 0
        for trial in self.rng.permutation(len(self.features)):
            parts = self._blocks(trial, cfg["block_length"])
            starts, lengths, classes = self.segs[trial]
            # Pieces of one trial are resampled in place; keep them as lists.
            self.segs[trial] = [
                (starts[i:j], lengths[i:j], classes[i:j]) for i, j in parts
            ]
            if len(parts) > 1:
                groups.extend([(trial, b)] for b in range(len(parts)))
                continue
            pending.append((trial, 0))
            pending_frames += self.features[trial].shape[0]
            if pending_frames >= cfg["block_length"]:
                groups.append(pending)
                pending, pending_frames = [], 0
        if pending:
            groups.append(pending)
        for g in self.rng.permutation(len(groups)):
            self._resample_group(groups[g])
        for trial in range(len(self.features)):
            pieces = self.segs[trial]
            self.segs[trial] = tuple(
                np.concatenate([p[m] for p in pieces]) for m in range(3)
            )

    def _neighbours(self, trial, b):
        pieces = self.segs[trial]
        c_prev = int(pieces[b - 1][2][-1]) if b > 0 else -1
        c_next = int(pieces[b + 1][2][0]) if b + 1 < len(pieces) else -1
        return c_prev, c_next

    def _resample_group(self, group):
        for trial, b in group:
            self._update(trial, self.segs[trial][b], *self._neighbours(trial, b), -1.0)
        means, inv_var, log_norm = self._tables()
        log_trans = _log_probs(self.trans)
        trial_start, trial_end = _log_probs(self.start), _log_probs(self.end)
        for trial, b in group:
            c_prev, c_next = self._neighbours(trial, b)
            seg = self.segs[trial][b]
            a = int(seg[0][0])
            stop = int(seg[0][-1] + seg[1][-1])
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
            self.segs[trial][b] = (starts + a, lengths, classes)
        for trial, b in group:
            self._update(trial, self.segs[trial][b], *self._neighbours(trial, b), 1.0)

    def labels(self):
        """Class of every frame of every trial, from the current segments.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            Int64 class of every frame.
        """
        return [np.repeat(seg[2], seg[1]) for seg in self.segs]


def _run_chain(features, bounds, config, seed, chain_id, verbose):
    """Initialise and run one chain; return its segmentation and history."""
    with threadpool_limits(limits=1, user_api="blas"):
        # The GP solves are small; BLAS threads only contend for the cores.
        return _run_chain_single_thread(
            features, bounds, config, seed, chain_id, verbose
        )


def _run_chain_single_thread(features, bounds, config, seed, chain_id, verbose):
    chain = _Chain(features, bounds, config, seed)
    chain.initialise()
    labels = chain.labels()
    n_frames = sum(len(lab) for lab in labels)
    history = []
    converged = False
    for sweep in range(config["max_iter"]):
        tic = time.perf_counter()
        chain.sweep()
        # Moves after sweeps 1, 2, 4, 8, ... and the last: their cost is
        # amortised over the sweeps.
        scheduled = ((sweep + 1) & sweep) == 0 or sweep + 1 == config["max_iter"]
        n_merged = chain.merge_classes() if config["merge_classes"] and scheduled else 0
        if config["learn_beta"]:
            chain.update_beta()
        ll = chain.log_joint()
        new_labels = chain.labels()
        changed = sum(int(np.count_nonzero(o != n)) for o, n in zip(labels, new_labels))
        labels = new_labels
        history.append(ll)
        if verbose:
            n_segments = sum(len(seg[0]) for seg in chain.segs)
            print(
                f"[GPHSMMSegmenter] init {chain_id} sweep {sweep + 1}: "
                f"log-likelihood {ll:.3f}, {n_segments} segments, "
                f"{changed / n_frames:.2%} frames changed, {n_merged} merge(s), "
                f"{time.perf_counter() - tic:.3f} s"
            )
        if changed <= config["tol"] * n_frames and not n_merged:
            converged = True
            break
    return chain.segs, np.asarray(history), converged, chain.beta


class GPHSMMSegmenter(ClusterMixin, BaseEstimator):
    """Unsupervised segmentation of trials into recurring motion classes.

    A Gaussian-process hidden semi-Markov model (GP-HSMM) [1]_, as used by the
    sewing paper [2]_ (section V-A, Eqs. 1-3): each trial is a sequence of
    segments; each segment belongs to one of `n_classes` motion classes and its
    frames are drawn from that class's Gaussian process (GP) over the index of
    the frame within the segment. Segments, their lengths and classes are
    inferred jointly by blocked Gibbs sampling with forward filtering-backward
    sampling; new trials are segmented by the Viterbi algorithm.

    Parameters
    ----------
    n_classes : int, default=5
        Number of motion classes C. Classes the data does not need stay empty,
        so a generous value is safe.
    min_length : int, default=3
        Shortest segment in frames. Trials shorter than this are treated as a
        single segment (with a warning). For real recordings choose it from
        the shortest motion you expect, in seconds, times the frame rate
        ``fs`` (e.g. ``int(0.3 * fs)``).
    max_length : int, default=20
        Longest segment in frames (K, the number of GP indices), capped by
        each trial's length. Choose it from the longest motion in seconds
        times ``fs``; the cost of a sweep grows linearly with it.
    mean_length : float, default=None
        Mean of the Poisson prior on segment lengths, in frames (the typical
        motion duration times ``fs``). ``None`` means the midpoint of
        `min_length` and `max_length`. The prior's standard deviation is
        ``sqrt(mean_length)`` frames, a narrow preference at high frame rates
        (about 0.13 s for a 2 s mean at 120 Hz).
    use_velocity : bool, default=True
        Whether every frame also carries its velocity ``a_i = s_{i+1} - s_i``
        as extra GP outputs (the sewing paper's Eq. 2, see Notes).
    velocity_scale : float, default=1.0
        Weight of the velocity channels: after standardising each velocity
        channel to unit variance it is multiplied by `velocity_scale`, so
        ``1.0`` weighs a velocity like a position whatever the frame rate.
    theta : tuple of 4 float, default=(1.0, 1.0, 0.0, 16.0)
        Kernel ``k(i, j) = theta0 exp(-theta1/2 (i-j)^2) + theta2 + theta3 i j``
        over the within-segment frame index (the original work's values).
    beta : float, default=10.0
        Noise precision of the GP (noise variance ``1 / beta`` in units of
        the standardised data): the scatter of a class's frames about its
        mean, not the sensor noise. For repeated human motions of varying
        duration recorded at 100-120 Hz, ``beta=1`` (a scatter of one
        standard deviation) describes the data; the original ``10`` makes
        the many correlated frames overconfident (see the user guide).
        ``"auto"`` learns it: after every sweep, beta is set to the value in
        ``[1e-2, 1e4]`` that maximises the summed GP evidence of the classes'
        frames under the current segmentation (type-II maximum likelihood,
        starting from 10), so it follows the scatter of the data about the
        class means; the learnt value is `beta_`.
    variance_as_std : bool, default=False
        Use the predictive variance where the Gaussian density expects the
        standard deviation, as a known implementation of the original work
        does. With the defaults this sharpens the emission about threefold;
        ``False`` is the correct predictive density.
    max_iter : int, default=20
        Most Gibbs sweeps (each resamples every trial once) per restart.
    tol : float, default=1e-3
        Stop a restart when at most this fraction of the frames changed class
        during a sweep (and no class-merge move was made).
    n_init : int, default=3
        Number of restarts from different random segmentations; the one with
        the highest final joint log probability (`log_likelihood_`) is kept.
    block_length : int, default=None
        About how many frames one Gibbs step resamples. Trials longer than
        this are resampled in stretches that begin and end at current segment
        boundaries, so that a single long recording still informs the class
        GPs while one of its stretches is resampled; shorter trials are
        resampled in groups of about this many frames, with the GPs refitted
        once per group. ``None`` means a quarter of all training frames;
        values below ``2 * max_length`` are raised to it.
    merge_classes : bool, default=True
        Whether each sweep ends with greedy class-merge moves: two classes
        are merged whenever that raises the joint probability
        ``log p(X, segmentation)`` (GP evidence of the class data, length
        prior, Dirichlet-multinomial start, transition and end counts). Gibbs
        sampling alone rarely merges two classes that model the same motion,
        since the fixed GP noise gives no reward for fewer classes; the GP
        evidence does.
    merge_adjacent : bool, default=True
        Whether `segments_` merges neighbouring segments of the same class
        (the paper's post-processing, section VI-D). Labels are unaffected.
    smoothing : float, default=None
        Cut-off of a zero-phase low-pass filter (4th-order Butterworth, run
        forward and backward) applied to every channel before the features
        are built, in cycles per frame: the cut-off in Hz divided by the
        frame rate, e.g. ``6.0 / fs`` for the usual 6 Hz of human-motion
        marker data. At 120 Hz the frame-to-frame differences of raw marker
        positions are mostly measurement noise (1 mm of noise gives about
        0.17 m/s of apparent speed per coordinate); after the filter the
        velocity outputs are small where the hands stop and large where they
        move, as Eq. 2 intends. ``None`` uses the trials as given (after gap filling).
    boundary_window : int, default=0
        Half-width in frames of the window in which every boundary between
        two classes in `labels_`, `segments_`, :meth:`predict` and
        :meth:`predict_segments` is moved, after the Viterbi segmentation,
        to the frame where the hands stand stillest (see Notes); ``0`` keeps
        the Viterbi boundaries. Choose it from how far the model's boundaries
        may miss the stop between two motions, e.g. ``int(0.75 * fs)``.
        Segments keep at most `max_length` frames and at least `min_length`
        (except one merged with a neighbour of its own class); classes are
        unchanged.
    interpolate_gaps : bool, default=False
        Whether NaN frames (occluded markers) are filled by linear
        interpolation along each channel, with a warning counting them.
        ``False`` raises an error naming the trial and frame.
    n_jobs : int, default=None
        Number of restarts run in parallel through joblib. ``None`` means 1
        unless in a :obj:`joblib.parallel_backend` context; ``-1`` means all
        processors.
    random_state : int, RandomState instance or None, default=None
        Seeds the restarts. Pass an int for reproducible output across calls.
    verbose : int, default=0
        Print one line per sweep (log-likelihood, segments, changed frames,
        time) when positive.

    Attributes
    ----------
    labels_ : list of ndarray of shape (n_frames_i,)
        Class of every frame of every training trial: the most probable
        (Viterbi) segmentation of the training trials under the final model,
        i.e. the class GPs and tables learnt from the last Gibbs sample of the
        best restart. Equal to ``predict(X)`` on the training trials.
    segments_ : pandas.DataFrame
        One row per segment with columns ``trial, start, stop, class,
        log_likelihood``: trial index, first frame, frame after the last,
        class, and the emission log-likelihood of the segment under the final
        model; the segments of `labels_`.
    transition_matrix_ : ndarray of shape (n_classes, n_classes)
        ``p(c | c')`` at ``[c', c]``, from smoothed transition counts.
    start_probability_ : ndarray of shape (n_classes,)
        Probability of each class for the first segment of a trial.
    end_probability_ : ndarray of shape (n_classes,)
        Probability of each class for the last segment of a trial.
    class_means_ : ndarray of shape (n_classes, max_length, n_channels)
        GP posterior mean of each class at each within-segment index, in the
        units of the input (the motion primitives).
    class_stds_ : ndarray of shape (n_classes, max_length, n_channels)
        Predictive standard deviation of a frame of each class at each index,
        in the units of the input.
    class_counts_ : ndarray of shape (n_classes, max_length)
        Number of training frames of each class at each index.
    beta_ : float
        Noise precision of the final model: `beta`, or the learnt value when
        ``beta="auto"``.
    log_likelihood_ : ndarray of shape (n_iter,)
        Per sweep of the best restart, the joint log probability
        ``log p(X, segmentation)`` of the standardised features and the
        sampled segmentation: GP evidence of every class's frames, length
        prior of every segment, and Dirichlet-multinomial probability of the
        start, transition and end counts.
    n_iter_ : int
        Number of sweeps run by the best restart.
    n_channels_in_ : int
        Number of channels per frame seen during :term:`fit`.
    n_features_in_ : int
        Number of frames per trial, only when fitted on a 2-D array.

    See Also
    --------
    sksew.preprocessing.PlanarProjector : Project markers to the horizontal plane.
    sksew.metrics : Segmentation scores against reference labels.

    Notes
    -----
    **Model.** Class ``c`` is a GP over the within-segment index
    ``i = 0..K-1`` with one independent output per feature and noise
    precision `beta`; the emission of a segment is the product of the
    Gaussian predictive densities of its frames. Because every frame at index
    ``i`` has the same kernel row, the exact posterior follows from the count
    ``n_i`` and the mean of the class's frames at each index, observed with
    noise variance ``(1 / beta) / n_i``: an ``O(K^3)`` solve per class,
    whatever the amount of data. Segment lengths have a Poisson prior with
    mean `mean_length`, truncated to ``[min_length, max_length]``;
    transitions are ``p(c | c') = (N_c'c + eps) / (N_c' + C eps)`` with
    ``eps = 0.1`` (the row-normalised Eq. 3), and the first and last classes
    of a trial have tables of the same form.

    **Eq. 2.** The paper writes the emission as ``prod_i p(a_i | s_i, X_c)``
    with ``a_i = s_{i+1} - s_i``. We read it as: the velocity ``a_i`` is an
    extra output of the class GP next to the position ``s_i``, both as
    functions of the within-segment index. With `use_velocity` each frame's
    features are its standardised position and its standardised velocity
    times `velocity_scale`; the last frame of a trial repeats the velocity of
    the frame before it.

    **Boundary refinement.** Eq. 2 makes segment points fall where the
    velocity ``s_{i+1} - s_i`` vanishes: a motion ends where the hands stop.
    The GP templates are aligned at the start of their segments and
    durations vary between repetitions, so the most probable segmentation
    may cut a motion during its slow end. With `boundary_window` ``w``
    each boundary is moved to the frame ``t`` within ``w`` frames that
    minimises ``|| mean(x[t:t+h]) - mean(x[t-h:t]) ||`` over the
    (smoothed) positions ``x`` in input units, ``h = max(1, w // 3)``:
    the middle of the nearby stretch in which the hands stand still
    longest. Only boundaries between two classes move, in order; each keeps
    the two segments it separates within the length bounds (a segment
    merged with a neighbour of its own class may become shorter than
    `min_length`). The Gibbs sampler, :meth:`score` and the classes are
    unaffected.

    **Data scaling.** Every input channel is standardised (zero mean, unit
    variance over all training frames) inside the estimator, so the
    original work's `theta` and `beta`, chosen for data of about unit range,
    apply. The fitted primitives `class_means_` and `class_stds_` are given
    back in input units.

    **Inference.** Each restart starts from a random segmentation drawn from
    the length prior with uniform random classes. A sweep visits the blocks
    (groups of whole trials, or stretches of long trials, see
    `block_length`) in random order: it removes the block's segments from the
    class statistics and the transition counts, refits the class GPs and
    tables, forward-filters the block in log space (log-sum-exp over lengths,
    then over classes) and samples its segments back from the last frame.
    With `merge_classes`, sweeps 1, 2, 4, 8, ... and the last end with greedy
    moves that rename one class to another and/or move the starts of its
    segments by up to 2 frames while that raises the joint probability. The
    kept restart's last sample defines the final model (GPs and tables);
    `labels_` is its Viterbi segmentation of the training trials. ``score``
    runs the forward filter with the final model, ``predict`` its
    max-product (Viterbi) version.

    **Complexity.** One sweep costs ``O(T K C D)`` for the forward pass and
    ``O(S K^2 C D)`` for backward sampling (T frames, S segments, D
    features), about twice the forward pass when segments last about K/2
    frames, plus ``O(C K^3)`` per block for the GPs. Memory is
    ``O(T C + K^2 C)``: no ``(T, K, C)`` table is stored. Measured timings
    are in the user guide (``docs/segmentation.rst``).

    References
    ----------
    .. [1] T. Nakamura, T. Nagai, D. Mochihashi, I. Kobayashi, H. Asoh and
       M. Kaneko, "Segmenting continuous motions with hidden semi-Markov
       models and Gaussian processes", Frontiers in Neurorobotics, 11:67,
       2017.
    .. [2] The sewing paper, section V-A: "Data segmentation and clustering".

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.segmentation import GPHSMMSegmenter
    >>> rng = np.random.default_rng(0)
    >>> units = np.array([[0, 0, 0, 0, 0, 0, 0], [0, 1, 1, 1, 1, 1, 0]], float)
    >>> X = [units[rng.integers(0, 2, 12)].ravel() + 0.02 * rng.normal(size=84)
    ...      for _ in range(3)]
    >>> seg = GPHSMMSegmenter(3, min_length=5, max_length=9, mean_length=7,
    ...                       use_velocity=False, random_state=0).fit(X)
    >>> [lab.shape for lab in seg.labels_]
    [(84,), (84,), (84,)]
    >>> list(seg.segments_.columns)
    ['trial', 'start', 'stop', 'class', 'log_likelihood']
    """

    _parameter_constraints: dict = {
        "n_classes": [Interval(Integral, 1, None, closed="left")],
        "min_length": [Interval(Integral, 1, None, closed="left")],
        "max_length": [Interval(Integral, 1, None, closed="left")],
        "mean_length": [Interval(Real, 0, None, closed="neither"), None],
        "use_velocity": ["boolean"],
        "velocity_scale": [Interval(Real, 0, None, closed="left")],
        "theta": ["array-like"],
        "beta": [Interval(Real, 0, None, closed="neither"), StrOptions({"auto"})],
        "variance_as_std": ["boolean"],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, 1, closed="both")],
        "n_init": [Interval(Integral, 1, None, closed="left")],
        "block_length": [Interval(Integral, 1, None, closed="left"), None],
        "merge_classes": ["boolean"],
        "merge_adjacent": ["boolean"],
        "smoothing": [Interval(Real, 0, 0.5, closed="neither"), None],
        "boundary_window": [Interval(Integral, 0, None, closed="left")],
        "interpolate_gaps": ["boolean"],
        "n_jobs": [Integral, None],
        "random_state": ["random_state"],
        "verbose": ["verbose"],
    }

    def __init__(
        self,
        n_classes=5,
        *,
        min_length=3,
        max_length=20,
        mean_length=None,
        use_velocity=True,
        velocity_scale=1.0,
        theta=(1.0, 1.0, 0.0, 16.0),
        beta=10.0,
        variance_as_std=False,
        max_iter=20,
        tol=1e-3,
        n_init=3,
        block_length=None,
        merge_classes=True,
        merge_adjacent=True,
        smoothing=None,
        boundary_window=0,
        interpolate_gaps=False,
        n_jobs=None,
        random_state=None,
        verbose=0,
    ):
        self.n_classes = n_classes
        self.min_length = min_length
        self.max_length = max_length
        self.mean_length = mean_length
        self.use_velocity = use_velocity
        self.velocity_scale = velocity_scale
        self.theta = theta
        self.beta = beta
        self.variance_as_std = variance_as_std
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init
        self.block_length = block_length
        self.merge_classes = merge_classes
        self.merge_adjacent = merge_adjacent
        self.smoothing = smoothing
        self.boundary_window = boundary_window
        self.interpolate_gaps = interpolate_gaps
        self.n_jobs = n_jobs
        self.random_state = random_state
        self.verbose = verbose

    # -- validation helpers ---------------------------------------------------
    def _check_params(self):
        theta = np.asarray(self.theta, dtype=np.float64).reshape(-1)
        if theta.shape != (4,) or not np.isfinite(theta).all() or (theta < 0).any():
            raise ValueError(
                "theta must hold 4 finite non-negative numbers (theta0, theta1, "
                f"theta2, theta3); got {self.theta!r}."
            )
        if self.max_length < self.min_length:
            raise ValueError(
                f"max_length must be at least min_length={self.min_length}; got "
                f"max_length={self.max_length}. Raise max_length or lower "
                "min_length."
            )
        return theta

    def _mean_length(self):
        if self.mean_length is None:
            return 0.5 * (self.min_length + self.max_length)
        return float(self.mean_length)

    def _check_input(self, X, reset, stacklevel):
        trials, form = check_trials(
            self, X, reset=reset, allow_nan=True, return_form=True
        )
        bad = [np.isnan(t).any(axis=1) for t in trials]
        n_bad = [int(b.sum()) for b in bad]
        if sum(n_bad) == 0:
            return trials, form
        first = next(i for i, n in enumerate(n_bad) if n)
        if not self.interpolate_gaps:
            frame = int(np.flatnonzero(bad[first])[0])
            raise ValueError(
                f"Trial {first} contains NaN at frame {frame} ({n_bad[first]} "
                f"frame(s) in that trial, {sum(n_bad)} in all). "
                "GPHSMMSegmenter needs complete frames; pass interpolate_gaps=True "
                "to fill the gaps by linear interpolation, or cut the trial."
            )
        filled = []
        for i, (trial, b) in enumerate(zip(trials, bad)):
            if not b.any():
                filled.append(trial)
                continue
            trial = trial.copy()
            frames = np.arange(trial.shape[0])
            for ch in range(trial.shape[1]):
                ok = ~np.isnan(trial[:, ch])
                if not ok.any():
                    raise ValueError(
                        f"Trial {i} channel {ch} is NaN in every frame; "
                        "interpolate_gaps needs at least one value per channel. "
                        "Drop the trial or the channel."
                    )
                if not ok.all():
                    trial[~ok, ch] = np.interp(frames[~ok], frames[ok], trial[ok, ch])
            filled.append(trial)
        warnings.warn(
            f"Filled {sum(n_bad)} frame(s) with missing values in "
            f"{sum(1 for n in n_bad if n)} trial(s) by linear interpolation "
            f"(first: trial {first}).",
            UserWarning,
            stacklevel=stacklevel,
        )
        return filled, form

    def _prepare(self, trials):
        """Input trials after the optional low-pass `smoothing`."""
        if self.smoothing is None:
            return trials
        return [_low_pass(trial, float(self.smoothing)) for trial in trials]

    def _map_segments(self, features, bounds):
        """Viterbi segments of every trial, boundaries refined if asked."""
        segs = [self._viterbi(Y, b) for Y, b in zip(features, bounds)]
        if self.boundary_window:
            n_ch = self.n_channels_in_
            segs = [
                _refine(seg, Y[:, :n_ch] * self._scale, b, self.boundary_window)
                for seg, Y, b in zip(segs, features, bounds)
            ]
        return segs

    def _features(self, trials):
        """Standardised positions, plus scaled velocities."""
        out = []
        for trial in trials:
            z = (trial - self._center) / self._scale
            if self.use_velocity:
                vel = np.zeros_like(z)
                if z.shape[0] > 1:
                    vel[:-1] = z[1:] - z[:-1]
                    vel[-1] = vel[-2]
                z = np.hstack([z, vel * self._velocity_factor])
            out.append(np.ascontiguousarray(z))
        return out

    def _fit_scaling(self, trials):
        allx = np.concatenate(trials, axis=0)
        self._center = allx.mean(axis=0)
        scale = allx.std(axis=0)
        self._scale = np.where(scale > 0, scale, 1.0)
        if self.use_velocity:
            vels = np.concatenate(
                [np.diff((t - self._center) / self._scale, axis=0) for t in trials]
            )
            vstd = vels.std(axis=0) if len(vels) else np.ones(allx.shape[1])
            self._velocity_factor = self.velocity_scale / np.where(vstd > 0, vstd, 1.0)

    def _bounds(self, trials, stacklevel):
        """Per-trial ``(kmin, kmax, log_len)``; warns/raises on odd lengths."""
        log_len = _length_log_prior(
            self.min_length, self.max_length, self._mean_length()
        )
        bounds = []
        short = []
        for i, trial in enumerate(trials):
            n = trial.shape[0]
            if n < self.min_length:
                short.append(i)
                table = np.full(self.max_length + 1, -np.inf)
                table[n] = 0.0
                bounds.append((n, n, table))
                continue
            if -(-n // self.max_length) > n // self.min_length:
                raise ValueError(
                    f"Trial {i} has {n} frames, which cannot be split into "
                    f"segments of min_length={self.min_length} to "
                    f"max_length={self.max_length} frames. Widen the range "
                    "(max_length >= 2 * min_length - 1 fits every trial)."
                )
            bounds.append((self.min_length, self.max_length, log_len))
        if short:
            i = short[0]
            warnings.warn(
                f"{len(short)} trial(s) are shorter than min_length="
                f"{self.min_length} (first: trial {i} with {trials[i].shape[0]} "
                "frames); each is treated as a single segment. Lower min_length "
                "or drop these trials.",
                UserWarning,
                stacklevel=stacklevel,
            )
        return bounds

    def _model_tables(self):
        return (
            self._gp_means,
            self._gp_inv_var,
            self._gp_log_norm,
            np.log(self.start_probability_),
            np.log(self.end_probability_),
            np.log(self.transition_matrix_),
        )

    def _labels_in_form(self, labels, form):
        if form.kind == "univariate" and len({len(lab) for lab in labels}) == 1:
            return np.stack(labels)
        return labels

    # -- public API -----------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Segment the training trials and learn the motion classes.

        Parameters
        ----------
        X : trial collection
            List of (n_frames_i, n_channels) arrays, list of 1-D arrays, 3-D
            NaN-padded array, or (n_trials, n_frames) array of univariate
            trials.
        y : None
            Ignored.

        Returns
        -------
        self : object
            Fitted estimator.
        """
        theta = self._check_params()
        # Warnings point at the caller: helper -> fit -> _fit_context -> user.
        trials, _ = self._check_input(X, reset=True, stacklevel=4)
        trials = self._prepare(trials)
        self._fit_scaling(trials)
        features = self._features(trials)
        bounds = self._bounds(trials, stacklevel=4)
        n_total = sum(t.shape[0] for t in trials)
        max_segments = sum(t.shape[0] // b[0] for t, b in zip(trials, bounds))
        if max_segments < self.n_classes:
            warnings.warn(
                f"X holds {n_total} frame(s), room for at most {max_segments} "
                f"segment(s) of min_length={self.min_length}, fewer than "
                f"n_classes={self.n_classes}; some classes must stay empty. Lower "
                "n_classes or min_length, or give more data.",
                UserWarning,
                stacklevel=3,
            )
        if self.block_length is None:
            block_length = max(n_total // 4, 2 * self.max_length)
        else:
            block_length = max(self.block_length, 2 * self.max_length)
        config = dict(
            n_classes=self.n_classes,
            min_length=self.min_length,
            max_length=self.max_length,
            mean_length=self._mean_length(),
            theta=theta,
            learn_beta=isinstance(self.beta, str),
            beta=None if isinstance(self.beta, str) else float(self.beta),
            variance_as_std=bool(self.variance_as_std),
            max_iter=self.max_iter,
            tol=float(self.tol),
            block_length=block_length,
            merge_classes=bool(self.merge_classes),
        )
        rng = check_random_state(self.random_state)
        seeds = rng.randint(np.iinfo(np.int32).max, size=self.n_init)
        results = Parallel(n_jobs=self.n_jobs)(
            delayed(_run_chain)(features, bounds, config, seed, r, self.verbose)
            for r, seed in enumerate(seeds)
        )
        best = int(np.argmax([res[1][-1] for res in results]))
        segs, history, converged, self.beta_ = results[best]
        if not converged:
            warnings.warn(
                f"The segmentation still changed by more than tol={self.tol} of "
                f"the frames after max_iter={self.max_iter} sweeps; raise max_iter "
                "for a more settled segmentation.",
                ConvergenceWarning,
                stacklevel=3,
            )
        self._set_model(features, segs, dict(config, beta=self.beta_))
        self.log_likelihood_ = history
        self.n_iter_ = len(history)
        map_segs = self._map_segments(features, bounds)
        self.labels_ = [np.repeat(seg[2], seg[1]) for seg in map_segs]
        # Unmerged (start, length, class) arrays per trial, for RegimeSegmenter.
        self._train_segments = map_segs
        self._segments = self._segment_table(features, map_segs)
        return self

    def _set_model(self, features, segs, config):
        n_classes, n_index = self.n_classes, self.max_length
        n_features = features[0].shape[1]
        counts = np.zeros((n_classes, n_index))
        sums = np.zeros((n_classes, n_index, n_features))
        trans = np.zeros((n_classes, n_classes))
        start = np.zeros(n_classes)
        end = np.zeros(n_classes)
        for Y, (starts, lengths, classes) in zip(features, segs):
            cnt, sm, _ = segment_statistics(
                Y, starts, lengths, classes, n_classes, n_index
            )
            counts += cnt
            sums += sm
            np.add.at(trans, (classes[:-1], classes[1:]), 1.0)
            start[classes[0]] += 1.0
            end[classes[-1]] += 1.0
        kernel = index_kernel(n_index, config["theta"])
        means, inv_var, log_norm, var = _emission_tables(
            counts, sums, kernel, config["beta"], config["variance_as_std"]
        )
        self._gp_means = means
        self._gp_inv_var = inv_var
        self._gp_log_norm = log_norm
        self.transition_matrix_ = np.exp(_log_probs(trans))
        self.start_probability_ = np.exp(_log_probs(start))
        self.end_probability_ = np.exp(_log_probs(end))
        n_ch = self.n_channels_in_
        self.class_means_ = means[:, :, :n_ch] * self._scale + self._center
        self.class_stds_ = np.sqrt(var)[:, :, None] * self._scale
        self.class_counts_ = counts

    def _segment_table(self, features, segs):
        means, inv_var, log_norm = self._gp_means, self._gp_inv_var, self._gp_log_norm
        rows = []
        for trial, (Y, (starts, lengths, classes)) in enumerate(zip(features, segs)):
            ll = segment_log_likelihoods(
                Y, means, inv_var, log_norm, starts, lengths, classes
            )
            stops = starts + lengths
            if self.merge_adjacent and len(classes) > 1:
                new_run = np.r_[True, classes[1:] != classes[:-1]]
                first = np.flatnonzero(new_run)
                last = np.r_[first[1:], len(classes)] - 1
                starts, stops, classes = starts[first], stops[last], classes[first]
                ll = np.add.reduceat(ll, first)
            rows.append(
                (
                    np.full(len(starts), trial, dtype=np.int64),
                    starts,
                    stops,
                    classes,
                    ll,
                )
            )
        # Plain arrays, not a DataFrame, so the fitted model stays loadable
        # with skops.io; segments_ builds the frame on access.
        return {
            name: np.concatenate([row[j] for row in rows]).astype(dtype)
            for j, (name, dtype) in enumerate(_SEGMENT_COLUMNS.items())
        }

    @property
    def segments_(self):
        """Return the segments of `labels_` as a table.

        Returns
        -------
        segments : pandas.DataFrame
            Columns ``trial, start, stop, class, log_likelihood``, one row per
            segment, built from arrays so the fitted model stays loadable with
            ``skops.io``.
        """
        return pd.DataFrame(self._segments)

    def fit_predict(self, X, y=None):
        """Fit the model and return the class of every training frame.

        Parameters
        ----------
        X : trial collection
            Training trials, as in :meth:`fit`.
        y : None
            Ignored.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            `labels_`; an int array of shape (n_trials, n_frames) when `X` is
            a 2-D array.
        """
        self.fit(X)
        _, form = check_trials(self, X, reset=False, allow_nan=True, return_form=True)
        return self._labels_in_form(self.labels_, form)

    def predict(self, X):
        """Segment trials with the learned classes (exact MAP, Viterbi).

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.

        Returns
        -------
        labels : list of ndarray of shape (n_frames_i,)
            Class of every frame; an int array of shape (n_trials, n_frames)
            when `X` is a 2-D array.
        """
        check_is_fitted(self)
        segs, _, form = self._segment(X)
        labels = [np.repeat(seg[2], seg[1]) for seg in segs]
        return self._labels_in_form(labels, form)

    def _segment(self, X):
        trials, form = self._check_input(X, reset=False, stacklevel=4)
        features = self._features(self._prepare(trials))
        bounds = self._bounds(trials, stacklevel=4)
        return self._map_segments(features, bounds), features, form

    def _viterbi(self, Y, bounds):
        kmin, kmax, log_len = bounds
        means, inv_var, log_norm, log_start, log_end, log_trans = self._model_tables()
        starts, lengths, classes, _ = viterbi(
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
        )
        return starts, lengths, classes

    def predict_segments(self, X):
        """Segment trials and return the segments as a table.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.

        Returns
        -------
        segments : pandas.DataFrame
            Columns ``trial, start, stop, class, log_likelihood`` as in
            `segments_` (merged when `merge_adjacent` is true).
        """
        check_is_fitted(self)
        segs, features, _ = self._segment(X)
        return pd.DataFrame(self._segment_table(features, segs))

    def score(self, X, y=None):
        """Log marginal likelihood of trials under the fitted model.

        Summed over trials, each computed by forward filtering over all
        segmentations and classes, on the standardised features (positions
        and scaled velocities). Higher is better, so model selection tools
        such as :class:`~sklearn.model_selection.GridSearchCV` can choose
        `n_classes` or the lengths without labels.

        Parameters
        ----------
        X : trial collection
            Trials with the channels seen in :meth:`fit`.
        y : None
            Ignored.

        Returns
        -------
        score : float
            ``sum_i log p(X_i)``.
        """
        check_is_fitted(self)
        trials, _ = self._check_input(X, reset=False, stacklevel=3)
        features = self._features(self._prepare(trials))
        bounds = self._bounds(trials, stacklevel=3)
        means, inv_var, log_norm, log_start, log_end, log_trans = self._model_tables()
        total = 0.0
        for Y, (kmin, kmax, log_len) in zip(features, bounds):
            total += forward_filter(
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
            )[2]
        return float(total)

    def __sklearn_tags__(self):
        """Estimator tags: NaN is accepted only with `interpolate_gaps`.

        Returns
        -------
        tags : sklearn.utils.Tags
            The tags of a clusterer, with ``input_tags.allow_nan`` set.
        """
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = bool(self.interpolate_gaps)
        return tags
