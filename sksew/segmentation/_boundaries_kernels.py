"""Numba kernel of the kernel change-point cost (private)."""

import numpy as np
from numba import njit

__all__ = ["gram_row_sums"]


@njit(cache=True, nogil=True)
def gram_row_sums(frames, gamma):
    """Sums of the Gaussian-kernel Gram matrix below and above its diagonal.

    ``below[u] = sum_{i < u} k(z_i, z_u)`` and ``above[u] = sum_{j > u}
    k(z_u, z_j)`` with ``k(z, z') = exp(-gamma ||z - z'||²)``, pair by pair
    (time ``O(n² d)``, memory ``O(n)``, no Gram matrix held).

    Parameters
    ----------
    frames : ndarray of shape (n_frames, n_features)
        The frames ``z``.
    gamma : float
        Inverse squared width of the kernel.

    Returns
    -------
    below, above : ndarray of shape (n_frames,)
        The two sums of every frame.
    """
    n, d = frames.shape
    below = np.zeros(n)
    above = np.zeros(n)
    for i in range(n):
        row = 0.0
        for j in range(i + 1, n):
            sq = 0.0
            for c in range(d):
                diff = frames[i, c] - frames[j, c]
                sq += diff * diff
            k = np.exp(-gamma * sq)
            row += k
            below[j] += k
        above[i] = row
    return below, above
