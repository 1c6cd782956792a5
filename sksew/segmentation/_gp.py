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

__all__ = ["gp_predictive", "index_kernel"]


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
    latent_var : ndarray of shape (K,)
        Posterior variance of the latent function alone.
    """
    n_index, n_features = sums.shape
    prior_var = np.diag(kernel).copy()
    observed = np.flatnonzero(counts > 0)
    if observed.size == 0:
        return np.zeros((n_index, n_features)), prior_var + 1.0 / beta, prior_var
    n_obs = counts[observed]
    means_obs = sums[observed] / n_obs[:, None]
    gram = kernel[np.ix_(observed, observed)] + np.diag(1.0 / (beta * n_obs))
    factor = cho_factor(gram, lower=True, check_finite=False)
    weights = cho_solve(factor, means_obs, check_finite=False)
    cross = kernel[:, observed]
    mean = cross @ weights
    half = solve_triangular(factor[0], cross.T, lower=True, check_finite=False)
    latent_var = np.maximum(prior_var - np.einsum("uk,uk->k", half, half), 0.0)
    return mean, latent_var + 1.0 / beta, latent_var
