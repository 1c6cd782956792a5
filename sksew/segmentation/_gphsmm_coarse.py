"""Coarse-to-fine GP-HSMM: sample at a reduced rate, refine at the input rate.

At high frame rates the segment lengths span hundreds of frames (0.5-3.5 s is
60-420 frames at 120 Hz) and a sweep costs ``O(T K C D)`` with K the longest
segment. The restarts of :class:`GPHSMMSegmenter` then run on block means of
``factor`` frames, with every length divided by the factor, so that the coarse
K is about `COARSE_INDICES`. Each restart's segmentation is put back on the
input frames and scored there (:func:`coarse_restart`); the best is refined
by hard-EM (Viterbi) passes at the input rate (:func:`refine_chain`), and the
estimator fits its final model and its Viterbi segmentation at the input rate
as usual.
"""

from typing import NamedTuple

import numpy as np
from joblib import Parallel, delayed
from threadpoolctl import threadpool_limits

from sksew.segmentation._gphsmm_gibbs import (
    ChainResult,
    GibbsChain,
    LengthBounds,
    SamplerSettings,
    Segments,
    length_log_prior,
    run_chain,
)

__all__ = [
    "COARSE_INDICES",
    "CoarseProblem",
    "auto_coarse_factor",
    "block_means",
    "coarse_problem",
    "coarse_restart",
    "fit_chains",
    "full_rate_joint",
    "refine_chain",
    "upsample",
]

# Target number of GP indices (the coarse max_length) of coarse_factor="auto".
COARSE_INDICES = 64
# Fewest coarse frames of the shortest segment under coarse_factor="auto".
MIN_COARSE_LENGTH = 5
# Most full-rate Viterbi (hard-EM) passes after the coarse restarts.
REFINE_PASSES = 3


def auto_coarse_factor(min_length, max_length):
    """The factor of ``coarse_factor="auto"``.

    ``max_length // COARSE_INDICES`` (so that the coarse K is 64 to 127
    indices), at most ``min_length // MIN_COARSE_LENGTH`` (the shortest
    segment keeps at least 5 coarse frames), and at least 1 (no coarsening):
    6 for lengths of 60-420 frames (0.5-3.5 s at 120 Hz), 5 at 100 Hz, 1 when
    ``max_length < 128``.

    Parameters
    ----------
    min_length, max_length : int
        The length bounds in frames.

    Returns
    -------
    factor : int
        Frames per coarse frame.
    """
    return max(1, min(max_length // COARSE_INDICES, min_length // MIN_COARSE_LENGTH))


def block_means(Y, factor):
    """Average consecutive blocks of ``factor`` frames.

    The last block also takes the ``n % factor`` frames left over (a trial
    shorter than ``factor`` is one block).

    Parameters
    ----------
    Y : ndarray of shape (n_frames, n_features)
        Features of one trial.
    factor : int
        Frames per block.

    Returns
    -------
    coarse : ndarray of shape (max(1, n_frames // factor), n_features)
        The block means.
    """
    n = Y.shape[0]
    n_coarse = max(1, n // factor)
    edges = np.arange(n_coarse) * factor
    sizes = np.diff(np.r_[edges, n])
    return np.ascontiguousarray(np.add.reduceat(Y, edges, axis=0) / sizes[:, None])


def upsample(segments, n_frames, factor):
    """Put a coarse segmentation back on the input frames.

    Coarse frame ``t`` covers input frames ``[t * factor, (t + 1) * factor)``;
    the last segment also takes the frames the last block took (see
    :func:`block_means`).

    Parameters
    ----------
    segments : Segments
        Segmentation of the coarse trial.
    n_frames : int
        Frames of the input trial.
    factor : int
        Frames per coarse frame.

    Returns
    -------
    segments : Segments
        The segmentation of the input trial.
    """
    starts = segments.starts * factor
    lengths = np.diff(np.r_[starts, n_frames]).astype(np.int64)
    return Segments(starts.astype(np.int64), lengths, segments.classes.copy())


class CoarseProblem(NamedTuple):
    """The coarse features, bounds and settings of a fit."""

    features: list
    """Block means of the input features, one array per trial."""
    bounds: list
    """The coarse length bounds of each trial (LengthBounds)."""
    settings: SamplerSettings
    """The settings with lengths in coarse frames."""
    factor: int
    """Frames per coarse frame."""


def coarse_problem(features, bounds, settings, factor):
    """The coarse version of a fit, or ``None`` where it cannot be built.

    Coarse lengths run from ``ceil(min_length / factor)`` to
    ``(max_length - factor + 1) // factor`` coarse frames, so that every
    segment put back on the input frames (the last one with up to
    ``factor - 1`` extra frames) stays within the input bounds; the mean and
    `block_length` are divided by the factor. ``None`` (fit at the input
    rate) when the factor is 1, when the coarse range is empty, or when a
    trial cannot be split into coarse segments.

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features at the input rate.
    bounds : list of LengthBounds
        The length bounds of each trial at the input rate.
    settings : SamplerSettings
        The settings at the input rate.
    factor : int
        Frames per coarse frame.

    Returns
    -------
    problem : CoarseProblem or None
        The coarse features, bounds and settings.
    """
    if factor <= 1:
        return None
    kmin = -(-settings.min_length // factor)
    kmax = (settings.max_length - factor + 1) // factor
    if kmax < max(kmin, 2):
        return None
    mean = settings.mean_length / factor
    log_len = length_log_prior(kmin, kmax, mean, settings.length_cv)
    coarse_features, coarse_bounds = [], []
    for Y, (lo, hi, _) in zip(features, bounds):
        Yc = block_means(Y, factor)
        n = Yc.shape[0]
        if lo == hi and Y.shape[0] < settings.min_length:
            # A trial shorter than min_length is one segment at both rates.
            table = np.full(kmax + 1, -np.inf)
            table[n] = 0.0
            coarse_bounds.append(LengthBounds(n, n, table))
        elif n < kmin or -(-n // kmax) > n // kmin:
            return None
        else:
            coarse_bounds.append(LengthBounds(kmin, kmax, log_len))
        coarse_features.append(Yc)
    coarse_settings = SamplerSettings(
        n_classes=settings.n_classes,
        min_length=kmin,
        max_length=kmax,
        mean_length=mean,
        theta=settings.theta,
        beta=settings.beta,
        variance_as_std=settings.variance_as_std,
        max_iter=settings.max_iter,
        tol=settings.tol,
        block_length=max(settings.block_length // factor, 2 * kmax),
        merge_classes=settings.merge_classes,
        length_cv=settings.length_cv,
        split_classes=settings.split_classes,
    )
    return CoarseProblem(coarse_features, coarse_bounds, coarse_settings, factor)


def _loaded_chain(features, bounds, settings, segments, beta):
    chain = GibbsChain(features, bounds, settings, 0)
    if settings.learn_beta:
        chain.beta = beta
    chain.load(segments)
    return chain


def full_rate_joint(features, bounds, settings, segments, beta):
    """``log p(X, segmentation)`` of a segmentation of the input frames.

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features at the input rate.
    bounds : list of LengthBounds
        The length bounds of each trial at the input rate.
    settings : SamplerSettings
        The settings at the input rate.
    segments : list of Segments
        A segmentation within `bounds`.
    beta : float
        The noise precision, when learnt.

    Returns
    -------
    log_joint : float
        The joint log probability, as in the chains' histories.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _loaded_chain(features, bounds, settings, segments, beta).log_joint()


def refine_chain(features, bounds, settings, segments, beta, n_passes):
    """Hard-EM passes at the input rate, started from a given segmentation.

    Every pass gives each trial its Viterbi segmentation under the model (GPs
    and tables) of the current segmentation, until no label changes or after
    `n_passes` passes; the result is then a fixed point of the estimator's
    final Viterbi step. Deterministic.

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features at the input rate.
    bounds : list of LengthBounds
        The length bounds of each trial at the input rate.
    settings : SamplerSettings
        The settings at the input rate.
    segments : list of Segments
        The starting segmentation (within `bounds`).
    beta : float
        The starting noise precision (the coarse chain's, when learnt).
    n_passes : int
        Most Viterbi passes.

    Returns
    -------
    segments : list of Segments
        The refined segmentation.
    log_likelihood : ndarray of shape (n_done,)
        Joint log probability after every pass.
    beta : float
        Noise precision of the refined segmentation.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        chain = _loaded_chain(features, bounds, settings, segments, beta)
        history = []
        for _ in range(n_passes):
            changed = chain.viterbi_pass()
            if settings.learn_beta:
                chain.update_beta()
            history.append(chain.log_joint())
            if not changed:
                break
    return chain.segs, np.asarray(history, dtype=np.float64), chain.beta


def coarse_restart(problem, features, bounds, settings, seed, r, verbose):
    """One coarse restart, put back on the input frames and scored there.

    Parameters
    ----------
    problem : CoarseProblem
        The coarse features, bounds and settings.
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features at the input rate.
    bounds : list of LengthBounds
        The length bounds of each trial at the input rate.
    settings : SamplerSettings
        The settings at the input rate.
    seed : int
        Seed of the coarse chain.
    r : int
        Number of the restart, for the progress lines.
    verbose : int
        Print one line per sweep when positive.

    Returns
    -------
    result : ChainResult
        The coarse chain's result.
    segments : list of Segments
        Its last sample put back on the input frames (:func:`upsample`).
    joint : float
        The joint log probability of `segments` at the input rate.
    """
    res = run_chain(
        problem.features, problem.bounds, problem.settings, seed, r, verbose
    )
    segs = [
        upsample(seg, Y.shape[0], problem.factor)
        for seg, Y in zip(res.segments, features)
    ]
    return res, segs, full_rate_joint(features, bounds, settings, segs, res.beta)


def fit_chains(features, bounds, settings, seeds, factor, n_jobs, verbose):
    """Run the restarts (coarse when the factor allows) and keep the best.

    Parameters
    ----------
    features : list of ndarray of shape (n_frames_i, n_features)
        Standardised features at the input rate.
    bounds : list of LengthBounds
        The length bounds of each trial at the input rate.
    settings : SamplerSettings
        The settings at the input rate.
    seeds : ndarray of int
        One seed per restart.
    factor : int
        Frames per coarse frame; 1 samples at the input rate.
    n_jobs : int or None
        Restarts run in parallel through joblib.
    verbose : int
        Print one line per sweep when positive.

    Returns
    -------
    result : ChainResult
        The best restart (highest final joint log probability), at the input
        rate: with a coarse problem, its segments are put back on the input
        frames and refined at the input rate (:func:`refine_chain`), and its
        `log_likelihood` holds the coarse sweeps' values followed by the
        full-rate ones.
    factor : int
        The factor used (1 when no coarse problem could be built).
    """
    problem = coarse_problem(features, bounds, settings, factor)
    if problem is None:
        factor = 1
        results = Parallel(n_jobs=n_jobs)(
            delayed(run_chain)(features, bounds, settings, seed, r, verbose)
            for r, seed in enumerate(seeds)
        )
        pick = int(np.argmax([res.log_likelihood[-1] for res in results]))
        return results[pick], factor
    results = Parallel(n_jobs=n_jobs)(
        delayed(coarse_restart)(problem, features, bounds, settings, seed, r, verbose)
        for r, seed in enumerate(seeds)
    )
    # Ranked at the input rate: the coarse joints weigh the data f times less
    # against the count terms and preferred a two-class restart on a session
    # whose input-rate joint prefers three.
    best, start, _ = results[int(np.argmax([joint for *_, joint in results]))]
    segs, history, beta = refine_chain(
        features, bounds, settings, start, best.beta, REFINE_PASSES
    )
    result = ChainResult(
        segs, np.r_[best.log_likelihood, history], best.converged, beta, best.changed
    )
    return result, factor
