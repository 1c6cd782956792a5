"""Numba kernel of the GP-HSMM class moves: the GP evidence of many classes.

One kernel, compiled on its first call (``cache=True``), nothing at import. It
computes exactly what :func:`sksew.segmentation._gp.gp_log_evidence` computes,
for a stack of per-class statistics at once, without the per-call overhead of
SciPy's LAPACK wrappers (which dominates at the sizes of the moves: a few
dozen indices).
"""

import numpy as np
from numba import njit

__all__ = ["log_evidence_batch"]


@njit(cache=True, nogil=True)
def log_evidence_batch(counts, sums, sumsq, kernel, beta):
    """GP log evidence of each of a stack of classes.

    Parameters
    ----------
    counts : ndarray of shape (n, K)
        Frames at each within-segment index, one row per class (or candidate).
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
        ``gp_log_evidence`` of every row (0 for a row without frames, NaN if
        the Gram matrix is not positive definite).
    """
    n, K = counts.shape
    D = sums.shape[2]
    out = np.zeros(n)
    chol = np.empty((K, K))
    idx = np.empty(K, dtype=np.int64)
    z = np.empty(K)
    log_2pi = np.log(2.0 * np.pi)
    log_noise = np.log(2.0 * np.pi / beta)
    for j in range(n):
        m = 0
        for i in range(K):
            if counts[j, i] > 0:
                idx[m] = i
                m += 1
        if m == 0:
            continue
        for u in range(m):
            for v in range(u + 1):
                chol[u, v] = kernel[idx[u], idx[v]]
            chol[u, u] += 1.0 / (beta * counts[j, idx[u]])
        log_det = 0.0
        ok = True
        for u in range(m):
            for v in range(u + 1):
                s = chol[u, v]
                for t in range(v):
                    s -= chol[u, t] * chol[v, t]
                if u == v:
                    if s <= 0.0:
                        ok = False
                        break
                    chol[u, u] = np.sqrt(s)
                    log_det += 2.0 * np.log(chol[u, u])
                else:
                    chol[u, v] = s / chol[v, v]
            if not ok:
                break
        if not ok:
            out[j] = np.nan
            continue
        quad = 0.0
        for d in range(D):
            for u in range(m):
                s = sums[j, idx[u], d] / counts[j, idx[u]]
                for t in range(u):
                    s -= chol[u, t] * z[t]
                z[u] = s / chol[u, u]
                quad += z[u] * z[u]
        within = 0.0
        scatter = 0.0
        for u in range(m):
            n_u = counts[j, idx[u]]
            mean_sq = 0.0
            for d in range(D):
                mu = sums[j, idx[u], d] / n_u
                mean_sq += mu * mu
            sc = sumsq[j, idx[u]] - n_u * mean_sq
            if sc > 0.0:
                scatter += sc
            within += -0.5 * D * (n_u - 1.0) * log_noise - 0.5 * D * np.log(n_u)
        out[j] = -0.5 * (quad + D * (log_det + m * log_2pi)) + within
        out[j] -= 0.5 * beta * scatter
    return out
