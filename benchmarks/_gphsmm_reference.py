"""Plain NumPy GP-HSMM: the in-run baseline of ``bench_gphsmm.py``.

A straightforward implementation of the equations of issue 4 (Nakamura et al.
2017; the sewing paper's Eqs. 1-3), written for clarity, not speed, and kept
independent of ``sksew.segmentation``:

* each class is a Gaussian process over the within-segment index
  ``i = 0..K-1``, one independent GP per feature, kernel
  ``k(i, j) = t0 exp(-t1/2 (i-j)^2) + t2 + t3 i j`` plus noise ``1/beta``; the
  posterior is the *textbook* one, built from the ``N x N`` covariance of all
  ``N`` frames the class holds (what the original code does), not from
  per-index sufficient statistics;
* a segment's emission is the product of the Gaussian predictive densities of
  its frames (predictive standard deviation, ``variance_as_std=False``);
* segment lengths in ``[min_length, max_length]`` have a Poisson prior
  (renormalised over that range);
  transitions, start and end probabilities are smoothed counts
  ``(N + eps) / (N_row + C eps)``;
* forward filtering in log space over ``(t, k, c)`` and backward sampling, in
  Python loops over frames with NumPy over classes;
* one blocked-Gibbs sweep visits every trial: remove its segments, refit the
  class GPs and the count tables, filter, sample, add the new segments back.

Conventions: ``alpha[t, k - min_length, c]`` is the log probability of the
first ``t`` frames with the last segment ``x[t-k:t]`` of class ``c``. Every
function takes plain arrays; nothing here validates input.
"""

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.special import gammaln, logsumexp

__all__ = [
    "ReferenceGPHSMM",
    "class_gp_predictive",
    "count_tables",
    "features",
    "forward_filter",
    "gp_kernel",
    "labels_from_segmentation",
    "length_log_prior",
    "log_marginal_likelihood",
    "sample_segmentation",
    "segment_log_likelihoods",
]

LOG_2PI = np.log(2 * np.pi)


def gp_kernel(a, b, theta):
    """Kernel matrix ``k(a_m, b_n)`` of the issue's GP over segment indices."""
    a = np.asarray(a, dtype=np.float64)[:, None]
    b = np.asarray(b, dtype=np.float64)[None, :]
    t0, t1, t2, t3 = theta
    return t0 * np.exp(-0.5 * t1 * (a - b) ** 2) + t2 + t3 * a * b


def class_gp_predictive(segments, max_length, theta, beta, variance_as_std=False):
    """Predictive mean and spread of one class's GP at indices ``0..K-1``.

    Parameters
    ----------
    segments : list of ndarray of shape (k_j, n_features)
        The segments the class holds.
    max_length : int
        ``K``, the number of indices to predict.
    theta : sequence of 4 float
        Kernel parameters.
    beta : float
        Noise precision.
    variance_as_std : bool
        Return the predictive variance where the standard deviation belongs
        (the known slip of one implementation of the original work).

    Returns
    -------
    mean : ndarray of shape (K, n_features)
    std : ndarray of shape (K,)
        Predictive standard deviation of a new frame (noise included); the
        same for every feature since the GPs share their inputs.
    """
    idx_star = np.arange(max_length)
    prior_var = np.diag(gp_kernel(idx_star, idx_star, theta)) + 1.0 / beta
    n_features = segments[0].shape[1] if segments else None
    if not segments:
        return np.zeros((max_length, n_features or 1)), _spread(
            prior_var, variance_as_std
        )
    idx = np.concatenate([np.arange(s.shape[0]) for s in segments])
    y = np.concatenate(segments, axis=0)
    cov = gp_kernel(idx, idx, theta) + np.eye(idx.size) / beta
    factor = cho_factor(cov, lower=True)
    k_star = gp_kernel(idx, idx_star, theta)  # (N, K)
    mean = k_star.T @ cho_solve(factor, y)
    var = prior_var - np.sum(k_star * cho_solve(factor, k_star), axis=0)
    return mean, _spread(var, variance_as_std)


def _spread(var, variance_as_std):
    return var.copy() if variance_as_std else np.sqrt(var)


def features(trials, *, use_velocity=True, velocity_scale=1.0):
    """Standardise channels over all trials and append scaled velocities.

    The velocity of frame ``t`` is ``z[t+1] - z[t]`` of the standardised
    positions ``z``, divided by its standard deviation over all trials and
    multiplied by `velocity_scale`; the last frame of a trial repeats the
    previous velocity.
    """
    allx = np.concatenate(trials, axis=0)
    mu = allx.mean(axis=0)
    sd = allx.std(axis=0)
    sd[sd == 0] = 1.0
    zs = [(x - mu) / sd for x in trials]
    if not use_velocity:
        return zs
    diffs = np.concatenate([np.diff(z, axis=0) for z in zs])
    vsd = diffs.std(axis=0) if len(diffs) else np.ones(allx.shape[1])
    vsd[vsd == 0] = 1.0
    out = []
    for z in zs:
        v = np.zeros_like(z)
        if z.shape[0] > 1:
            v[:-1] = z[1:] - z[:-1]
            v[-1] = v[-2]
        out.append(np.hstack([z, velocity_scale * v / vsd]))
    return out


def segment_log_likelihoods(x, means, stds, min_length, max_length):
    """Log emission of every segment: ``ll[s, k - min_length, c]``.

    ``ll[s, k - min_length, c]`` is ``sum_{i<k} sum_d log N(x[s+i, d];
    means[c, i, d], stds[c, i])`` for ``s + k <= T``, ``-inf`` otherwise.
    """
    n_frames = x.shape[0]
    n_classes = means.shape[0]
    n_len = max_length - min_length + 1
    ll = np.full((n_frames, n_len, n_classes), -np.inf)
    log_std = np.log(stds)  # (C, K)
    for s in range(n_frames):
        k_max = min(max_length, n_frames - s)
        if k_max < min_length:
            continue
        seg = x[s : s + k_max]  # (k, D)
        z = (seg[None] - means[:, :k_max]) / stds[:, :k_max, None]
        per_frame = -0.5 * (z**2).sum(axis=2) - seg.shape[1] * (
            log_std[:, :k_max] + 0.5 * LOG_2PI
        )  # (C, k)
        cum = np.cumsum(per_frame, axis=1)
        ll[s, : k_max - min_length + 1] = cum[:, min_length - 1 : k_max].T
    return ll


def length_log_prior(min_length, max_length, mean_length):
    """Poisson log-probability of each length, renormalised over the range."""
    k = np.arange(min_length, max_length + 1, dtype=np.float64)
    logp = k * np.log(mean_length) - mean_length - gammaln(k + 1)
    return logp - logsumexp(logp)


def count_tables(segmentations, n_classes, eps=0.1):
    """Log start, transition and end probabilities from smoothed counts.

    ``segmentations`` is a list of ``(lengths, classes)`` pairs, one per trial.
    """
    start = np.zeros(n_classes)
    end = np.zeros(n_classes)
    trans = np.zeros((n_classes, n_classes))
    for _, classes in segmentations:
        if len(classes) == 0:
            continue
        start[classes[0]] += 1
        end[classes[-1]] += 1
        for a, b in zip(classes[:-1], classes[1:], strict=True):
            trans[a, b] += 1
    log_start = np.log((start + eps) / (start.sum() + n_classes * eps))
    log_end = np.log((end + eps) / (end.sum() + n_classes * eps))
    log_trans = np.log(
        (trans + eps) / (trans.sum(axis=1, keepdims=True) + n_classes * eps)
    )
    return log_start, log_trans, log_end


def forward_filter(ll, log_len, log_start, log_trans, min_length):
    """Forward messages ``alpha[t, k - min_length, c]`` for ``t = 0..T``."""
    n_frames, n_len, n_classes = ll.shape
    alpha = np.full((n_frames + 1, n_len, n_classes), -np.inf)
    for t in range(min_length, n_frames + 1):
        for j in range(n_len):
            k = min_length + j
            s = t - k
            if s < 0:
                break
            emit = ll[s, j] + log_len[j]  # (C,)
            if s == 0:
                alpha[t, j] = emit + log_start
            else:
                prev = alpha[s].reshape(-1, n_classes)  # (n_len, C')
                # sum over previous length and class c' of alpha * p(c | c')
                into = _lse(prev[:, :, None] + log_trans[None], axis=(0, 1))
                alpha[t, j] = emit + into
    return alpha


def _lse(a, axis):
    """Log-sum-exp over ``axis`` (plain NumPy; scipy's costs 100 us a call)."""
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m
    return np.squeeze(out, axis=axis)


def log_marginal_likelihood(alpha, log_end):
    """``log p(x)`` from the forward messages and the end table."""
    return float(logsumexp(alpha[-1] + log_end[None]))


def sample_segmentation(alpha, log_trans, log_end, min_length, rng):
    """Backward-sample segment lengths and classes, returned in time order."""
    n_len, n_classes = alpha.shape[1:]
    t = alpha.shape[0] - 1
    weights = alpha[t] + log_end[None]
    lengths, classes = [], []
    while t > 0:
        flat = weights.reshape(-1)
        p = np.exp(flat - logsumexp(flat))
        choice = rng.choice(flat.size, p=p / p.sum())
        j, c = divmod(int(choice), n_classes)
        k = min_length + j
        lengths.append(k)
        classes.append(c)
        t -= k
        weights = alpha[t] + log_trans[None, :, c]
    return np.array(lengths[::-1]), np.array(classes[::-1])


class ReferenceGPHSMM:
    """Blocked-Gibbs GP-HSMM in plain NumPy (baseline, not for users).

    Parameters mirror ``GPHSMMSegmenter``; ``fit_sweeps`` runs on already
    featurised trials (see :func:`features`).
    """

    def __init__(
        self,
        n_classes,
        *,
        min_length,
        max_length,
        mean_length,
        theta=(1.0, 1.0, 0.0, 16.0),
        beta=10.0,
        eps=0.1,
        variance_as_std=False,
        random_state=0,
    ):
        self.n_classes = n_classes
        self.min_length = min_length
        self.max_length = max_length
        self.mean_length = mean_length
        self.theta = theta
        self.beta = beta
        self.eps = eps
        self.variance_as_std = variance_as_std
        self.rng = np.random.default_rng(random_state)

    def init_segmentations(self, trials):
        """Random lengths in the allowed range, random classes."""
        segs = []
        for x in trials:
            n, lengths = x.shape[0], []
            while n > 0:
                k = int(self.rng.integers(self.min_length, self.max_length + 1))
                if n - k < self.min_length:
                    k = n if n <= self.max_length else n - self.min_length
                lengths.append(k)
                n -= k
            classes = self.rng.integers(0, self.n_classes, len(lengths))
            segs.append((np.array(lengths), classes))
        return segs

    def class_models(self, trials, segmentations, skip=None):
        """Predictive means (C, K, D) and stds (C, K) from all but trial `skip`."""
        per_class = [[] for _ in range(self.n_classes)]
        for n, (x, (lengths, classes)) in enumerate(
            zip(trials, segmentations, strict=True)
        ):
            if n == skip:
                continue
            starts = np.r_[0, np.cumsum(lengths)[:-1]]
            for s, k, c in zip(starts, lengths, classes, strict=True):
                per_class[c].append(x[s : s + k])
        n_features = trials[0].shape[1]
        means = np.zeros((self.n_classes, self.max_length, n_features))
        stds = np.zeros((self.n_classes, self.max_length))
        for c, segs in enumerate(per_class):
            m, sd = class_gp_predictive(
                segs, self.max_length, self.theta, self.beta, self.variance_as_std
            )
            means[c] = m if segs else 0.0
            stds[c] = sd
        return means, stds

    def sweep(self, trials, segmentations):
        """One blocked-Gibbs sweep over the trials, in random order."""
        log_len = length_log_prior(self.min_length, self.max_length, self.mean_length)
        for n in self.rng.permutation(len(trials)):
            means, stds = self.class_models(trials, segmentations, skip=n)
            others = [s for m, s in enumerate(segmentations) if m != n]
            log_start, log_trans, log_end = count_tables(
                others, self.n_classes, self.eps
            )
            ll = segment_log_likelihoods(
                trials[n], means, stds, self.min_length, self.max_length
            )
            alpha = forward_filter(ll, log_len, log_start, log_trans, self.min_length)
            segmentations[n] = sample_segmentation(
                alpha, log_trans, log_end, self.min_length, self.rng
            )
        return segmentations

    def score(self, trials, segmentations):
        """Sum over trials of log p(x) under the model fitted to all segments."""
        log_len = length_log_prior(self.min_length, self.max_length, self.mean_length)
        means, stds = self.class_models(trials, segmentations)
        log_start, log_trans, log_end = count_tables(
            segmentations, self.n_classes, self.eps
        )
        total = 0.0
        for x in trials:
            ll = segment_log_likelihoods(
                x, means, stds, self.min_length, self.max_length
            )
            alpha = forward_filter(ll, log_len, log_start, log_trans, self.min_length)
            total += log_marginal_likelihood(alpha, log_end)
        return total


def labels_from_segmentation(lengths, classes):
    """Per-frame class labels of one trial."""
    return np.repeat(classes, lengths)
