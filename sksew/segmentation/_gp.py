"""Gaussian process over the within-segment index, from sufficient statistics.

Every class of :class:`~sksew.segmentation.GPHSMMSegmenter` is a Gaussian
process over the index ``i = 0..K-1`` of a frame inside its segment, one
independent GP per feature channel, all sharing the kernel

    k(i, j) = theta0 * exp(-theta1 / 2 * (i - j)**2) + theta2 + theta3 * i * j

and the noise precision ``beta``. All frames at the same index ``i`` share the
same kernel row, so the ``n_i`` observations at index ``i`` act exactly like
one observation of their mean with noise variance ``(1 / beta) / n_i``. The
exact posterior therefore needs only the count and the mean at each index: an
``O(K**3)`` solve per class, whatever the number of frames the class holds.
"""

import numpy as np
from scipy.linalg import cho_factor, cho_solve, solve_triangular

__all__ = ["gp_log_evidence", "gp_predictive", "index_kernel"]


def index_kernel(n_index, theta):
    """Kernel matrix of the GP over the indices ``0..n_index-1``.

    Parameters
    ----------
    n_index : int
        Number of within-segment indices K (the longest segment).
    theta : array-like of shape (4,)
        ``(theta0, theta1, theta2, theta3)`` of the kernel.

    Returns
    -------
    kernel : ndarray of shape (n_index, n_index)
        ``k(i, j)`` for all pairs of indices.
    """
    t0, t1, t2, t3 = (float(v) for v in theta)
    i = np.arange(n_index, dtype=np.float64)
    diff = i[:, None] - i[None, :]
    return t0 * np.exp(-0.5 * t1 * diff * diff) + t2 + t3 * np.outer(i, i)


def gp_predictive(counts, sums, kernel, beta):
    """Predictive mean and variance of a new frame at every index.

    Parameters
    ----------
    counts : ndarray of shape (K,)
        Number of frames the class holds at each within-segment index.
    sums : ndarray of shape (K, n_features)
        Sum of those frames' feature vectors at each index.
    kernel : ndarray of shape (K, K)
        Output of :func:`index_kernel`.
    beta : float
        Noise precision; one frame has noise variance ``1 / beta``.

    Returns
    -------
    mean : ndarray of shape (K, n_features)
        Posterior mean of the latent function at each index.
    var : ndarray of shape (K,)
        Predictive variance of a new frame at each index: the posterior
        variance of the latent function plus the noise variance ``1 / beta``
        (the same for every feature, which share kernel and inputs).
    """
    n_index, n_features = sums.shape
    prior_var = np.diag(kernel).copy()
    observed = np.flatnonzero(counts > 0)
    if observed.size == 0:
        return np.zeros((n_index, n_features)), prior_var + 1.0 / beta
    n_obs = counts[observed]
    means_obs = sums[observed] / n_obs[:, None]
    gram = kernel[np.ix_(observed, observed)] + np.diag(1.0 / (beta * n_obs))
    factor = cho_factor(gram, lower=True, check_finite=False)
    weights = cho_solve(factor, means_obs, check_finite=False)
    cross = kernel[:, observed]
    mean = cross @ weights
    half = solve_triangular(factor[0], cross.T, lower=True, check_finite=False)
    latent_var = np.maximum(prior_var - np.einsum("uk,uk->k", half, half), 0.0)
    return mean, latent_var + 1.0 / beta


def gp_log_evidence(counts, sums, sumsq, kernel, beta):
    """Log marginal likelihood of a class's frames under its GP prior.

    The frames at index ``i`` are ``f_i + noise``; their likelihood splits into
    that of their mean ``N(mean_i | f_i, (1 / beta) / n_i)`` and a term in their
    scatter about it, so the evidence of all ``N`` frames needs only the
    per-index count, sum and sum of squares:

        log N(y | 0, K_NN + I / beta)
            = log N(mean_U | 0, K_UU + diag(1 / (beta n_u)))
              + sum_u [-(n_u - 1) / 2 log(2 pi / beta) - log(n_u) / 2
                       - beta / 2 * scatter_u]

    summed over the independent feature outputs.

    Parameters
    ----------
    counts : ndarray of shape (K,)
        Number of frames at each within-segment index.
    sums : ndarray of shape (K, n_features)
        Sum of those frames.
    sumsq : ndarray of shape (K,)
        Sum over frames and features of the squared values.
    kernel : ndarray of shape (K, K)
        Output of :func:`index_kernel`.
    beta : float
        Noise precision.

    Returns
    -------
    log_evidence : float
        ``sum_d log p(y_d)`` (0 for a class without frames).
    """
    observed = np.flatnonzero(counts > 0)
    if observed.size == 0:
        return 0.0
    n_features = sums.shape[1]
    n_obs = counts[observed]
    means_obs = sums[observed] / n_obs[:, None]
    scatter = np.maximum(sumsq[observed] - n_obs * np.sum(means_obs**2, axis=1), 0.0)
    gram = kernel[np.ix_(observed, observed)] + np.diag(1.0 / (beta * n_obs))
    factor = cho_factor(gram, lower=True, check_finite=False)
    weights = cho_solve(factor, means_obs, check_finite=False)
    log_det = 2.0 * np.sum(np.log(np.diag(factor[0])))
    aggregated = -0.5 * (
        np.sum(means_obs * weights)
        + n_features * (log_det + observed.size * np.log(2.0 * np.pi))
    )
    within = np.sum(
        -0.5 * n_features * (n_obs - 1.0) * np.log(2.0 * np.pi / beta)
        - 0.5 * n_features * np.log(n_obs)
    ) - 0.5 * beta * np.sum(scatter)
    return float(aggregated + within)
