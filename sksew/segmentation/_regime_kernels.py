"""Numba kernels of the regime HMM over unit classes (private).

A regime sequence ``z_1..z_M`` is a Markov chain over ``R`` states; unit ``m``
of class ``u_m`` is emitted by its regime with probability
``phi[z_m, u_m]``. All quantities are logs.
"""

import numpy as np
from numba import njit

__all__ = ["forward_backward", "viterbi_path"]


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
