"""The aggregated GP equals the textbook N x N GP on the same frames."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import multivariate_normal

from sksew.segmentation._gp import gp_log_evidence, gp_predictive, index_kernel


def _class_data(seed=0, n_index=8, n_frames=60, n_features=2):
    rng = np.random.default_rng(seed)
    # Frames at indices 0..n_index-2 (the last index stays unobserved).
    idx = rng.integers(0, n_index - 1, n_frames)
    y = np.sin(idx / 2.0)[:, None] + 0.3 * rng.normal(size=(n_frames, n_features))
    counts = np.bincount(idx, minlength=n_index).astype(float)
    sums = np.zeros((n_index, n_features))
    np.add.at(sums, idx, y)
    sumsq = np.zeros(n_index)
    np.add.at(sumsq, idx, (y**2).sum(axis=1))
    return idx, y, counts, sums, sumsq


def _textbook(idx, y, kernel, beta):
    """Posterior predictive from the full N x N covariance of all frames."""
    gram = kernel[np.ix_(idx, idx)] + np.eye(len(idx)) / beta
    cross = kernel[idx, :]  # (N, K)
    solved = np.linalg.solve(gram, cross)
    mean = solved.T @ y
    var = np.diag(kernel) - np.sum(cross * solved, axis=0) + 1.0 / beta
    return mean, var


@pytest.mark.parametrize("theta", [(1.0, 1.0, 0.0, 16.0), (2.0, 0.3, 0.5, 1.0)])
def test_gp_predictive_matches_textbook_gp(theta):
    idx, y, counts, sums, _ = _class_data()
    kernel = index_kernel(8, theta)
    mean, var = gp_predictive(counts, sums, kernel, 10.0)
    ref_mean, ref_var = _textbook(idx, y, kernel, 10.0)
    assert_allclose(mean, ref_mean, rtol=0, atol=1e-8)
    assert_allclose(var, ref_var, rtol=0, atol=1e-8)


def test_gp_log_evidence_matches_textbook_gp():
    idx, y, counts, sums, sumsq = _class_data(seed=1)
    kernel = index_kernel(8, (1.0, 1.0, 0.0, 16.0))
    gram = kernel[np.ix_(idx, idx)] + np.eye(len(idx)) / 10.0
    ref = sum(
        multivariate_normal(np.zeros(len(idx)), gram).logpdf(y[:, d])
        for d in range(y.shape[1])
    )
    got = gp_log_evidence(counts, sums, sumsq, kernel, 10.0)
    assert_allclose(got, ref, rtol=1e-10)


def test_gp_predictive_without_frames_is_the_prior():
    kernel = index_kernel(5, (1.0, 1.0, 0.0, 16.0))
    mean, var = gp_predictive(np.zeros(5), np.zeros((5, 3)), kernel, 10.0)
    assert_allclose(mean, 0.0)
    assert_allclose(var, np.diag(kernel) + 0.1)
    assert (
        gp_log_evidence(np.zeros(5), np.zeros((5, 3)), np.zeros(5), kernel, 10.0) == 0
    )


def test_index_kernel_formula():
    kernel = index_kernel(4, (2.0, 0.5, 0.25, 3.0))
    i, j = 3, 1
    expected = 2.0 * np.exp(-0.25 * (i - j) ** 2) + 0.25 + 3.0 * i * j
    assert_allclose(kernel[i, j], expected)
    assert_allclose(kernel, kernel.T)
