"""Numba kernels of the regime HMM over unit classes (private).

A regime sequence ``z_1..z_M`` is a Markov chain over ``R`` states; unit ``m``
of class ``u_m`` is emitted by its regime with probability
``phi[z_m, u_m]``. All quantities are logs.
"""

import numpy as np
from numba import njit

__all__ = ["forward_backward", "viterbi_path", "viterbi_path_min_length"]


@njit(cache=True, nogil=True)
def _logsumexp(values):
    peak = values.max()
    if peak == -np.inf:
        return peak
    return peak + np.log(np.sum(np.exp(values - peak)))


@njit(cache=True, nogil=True)
def forward_backward(units, log_emission, log_start, log_trans):
    """Posterior regime marginals and expected transition counts.

    Parameters
    ----------
    units : ndarray of shape (n_units,), int64
        Class of every unit of one trial, in order.
    log_emission : ndarray of shape (n_regimes, n_unit_classes)
        ``log phi[r, u]``.
    log_start : ndarray of shape (n_regimes,)
        Log probability of the first regime.
    log_trans : ndarray of shape (n_regimes, n_regimes)
        ``log p(z_m = r | z_{m-1} = r')`` at ``[r', r]``.

    Returns
    -------
    posterior : ndarray of shape (n_units, n_regimes)
        ``p(z_m = r | units)``.
    expected_trans : ndarray of shape (n_regimes, n_regimes)
        Expected number of transitions ``r' -> r``.
    log_likelihood : float
        ``log p(units)``.
    """
    n_units = units.shape[0]
    n_regimes = log_start.shape[0]
    alpha = np.empty((n_units, n_regimes))
    beta = np.zeros((n_units, n_regimes))
    work = np.empty(n_regimes)
    for r in range(n_regimes):
        alpha[0, r] = log_start[r] + log_emission[r, units[0]]
    for m in range(1, n_units):
        for r in range(n_regimes):
            for q in range(n_regimes):
                work[q] = alpha[m - 1, q] + log_trans[q, r]
            alpha[m, r] = _logsumexp(work) + log_emission[r, units[m]]
    for m in range(n_units - 2, -1, -1):
        for q in range(n_regimes):
            for r in range(n_regimes):
                work[r] = (
                    log_trans[q, r] + log_emission[r, units[m + 1]] + beta[m + 1, r]
                )
            beta[m, q] = _logsumexp(work)
    log_likelihood = _logsumexp(alpha[n_units - 1])
    posterior = np.exp(alpha + beta - log_likelihood)
    expected_trans = np.zeros((n_regimes, n_regimes))
    for m in range(n_units - 1):
        for q in range(n_regimes):
            for r in range(n_regimes):
                expected_trans[q, r] += np.exp(
                    alpha[m, q]
                    + log_trans[q, r]
                    + log_emission[r, units[m + 1]]
                    + beta[m + 1, r]
                    - log_likelihood
                )
    return posterior, expected_trans, log_likelihood


@njit(cache=True, nogil=True)
def viterbi_path(units, log_emission, log_start, log_trans):
    """Most probable regime sequence of one trial's units.

    Parameters are those of :func:`forward_backward`. Ties go to the lowest
    regime index.

    Returns
    -------
    path : ndarray of shape (n_units,), int64
        Regime of every unit.
    log_prob : float
        ``log p(units, path)``.
    """
    n_units = units.shape[0]
    n_regimes = log_start.shape[0]
    delta = np.empty((n_units, n_regimes))
    back = np.zeros((n_units, n_regimes), dtype=np.int64)
    for r in range(n_regimes):
        delta[0, r] = log_start[r] + log_emission[r, units[0]]
    for m in range(1, n_units):
        for r in range(n_regimes):
            best, arg = -np.inf, 0
            for q in range(n_regimes):
                value = delta[m - 1, q] + log_trans[q, r]
                if value > best:
                    best, arg = value, q
            delta[m, r] = best + log_emission[r, units[m]]
            back[m, r] = arg
    path = np.empty(n_units, dtype=np.int64)
    best, arg = -np.inf, 0
    for r in range(n_regimes):
        if delta[n_units - 1, r] > best:
            best, arg = delta[n_units - 1, r], r
    path[n_units - 1] = arg
    for m in range(n_units - 1, 0, -1):
        path[m - 1] = back[m, path[m]]
    return path, best


@njit(cache=True, nogil=True)
def _entry_score(delta, log_start, log_trans, i, r):
    """Best log score of a run of regime ``r`` starting at unit ``i``, and
    the regime before it (``-1`` at the trial's start)."""
    if i == 0:
        return log_start[r], -1
    best, arg = -np.inf, -1
    for q in range(log_start.shape[0]):
        if q != r and delta[i, q] + log_trans[q, r] > best:
            best, arg = delta[i, q] + log_trans[q, r], q
    return best, arg


@njit(cache=True, nogil=True)
def viterbi_path_min_length(
    units, unit_frames, min_frames, log_emission, log_start, log_trans
):
    """Most probable regime sequence whose runs last at least `min_frames`.

    The score of a path is that of :func:`viterbi_path`; only paths in which
    every run of one regime covers at least ``min(min_frames, n_frames)``
    frames compete (a trial shorter than `min_frames` is one run). Runs are
    scored as segments: ``delta[j, r]``, the best score of units ``0..j-1``
    with a run of ``r`` ending at ``j``, is the best over the run's first
    unit ``i`` of ``entry(i, r) + sum_{i <= m < j} (log phi[r, u_m]) + (j - i
    - 1) log p(r | r)``, and the ``i`` allowed only grow with ``j``, so a
    running maximum per regime makes it ``O(M R²)``. Ties go to the earliest
    start, then to the lowest regime index.

    Parameters
    ----------
    units : ndarray of shape (n_units,), int64
        Class of every unit of one trial, in order.
    unit_frames : ndarray of shape (n_units,), int64
        Frames of every unit.
    min_frames : int
        Fewest frames of a run.
    log_emission, log_start, log_trans : ndarray
        As in :func:`forward_backward`.

    Returns
    -------
    path : ndarray of shape (n_units,), int64
        Regime of every unit.
    log_prob : float
        ``log p(units, path)``.
    """
    n_units = units.shape[0]
    n_regimes = log_start.shape[0]
    ends = np.zeros(n_units + 1, dtype=np.int64)
    emitted = np.zeros((n_units + 1, n_regimes))
    for m in range(n_units):
        ends[m + 1] = ends[m] + unit_frames[m]
        for r in range(n_regimes):
            emitted[m + 1, r] = emitted[m, r] + log_emission[r, units[m]]
    need = min(min_frames, ends[n_units])
    delta = np.full((n_units + 1, n_regimes), -np.inf)
    run_start = np.zeros((n_units + 1, n_regimes), dtype=np.int64)
    best = np.full(n_regimes, -np.inf)
    best_start = np.zeros(n_regimes, dtype=np.int64)
    i = 0
    for j in range(1, n_units + 1):
        while i < j and ends[j] - ends[i] >= need:
            for r in range(n_regimes):
                entry = _entry_score(delta, log_start, log_trans, i, r)[0]
                value = entry - emitted[i, r] - i * log_trans[r, r]
                if value > best[r]:
                    best[r], best_start[r] = value, i
            i += 1
        for r in range(n_regimes):
            if best[r] > -np.inf:
                delta[j, r] = best[r] + emitted[j, r] + (j - 1) * log_trans[r, r]
                run_start[j, r] = best_start[r]
    path = np.empty(n_units, dtype=np.int64)
    log_prob, r = -np.inf, 0
    for q in range(n_regimes):
        if delta[n_units, q] > log_prob:
            log_prob, r = delta[n_units, q], q
    j = n_units
    while j > 0:
        i = run_start[j, r]
        path[i:j] = r
        r = _entry_score(delta, log_start, log_trans, i, r)[1]
        j = i
    return path, log_prob
