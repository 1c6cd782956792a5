"""The GP-HSMM kernels against slow NumPy references on tiny inputs."""

import itertools
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.special import logsumexp

from sksew.segmentation._gphsmm_kernels import (
    backward_sample,
    forward_filter,
    segment_log_likelihoods,
    segment_statistics,
    viterbi,
)

pytestmark = pytest.mark.kernels


def _problem(seed=0, n_frames=7, n_classes=2, kmin=1, kmax=3, n_features=2):
    rng = np.random.default_rng(seed)
    Y = rng.normal(size=(n_frames, n_features))
    means = rng.normal(size=(n_classes, kmax, n_features))
    var = rng.uniform(0.5, 2.0, size=(n_classes, kmax))
    inv_var = 1.0 / var
    log_norm = -0.5 * n_features * np.log(2 * np.pi * var)
    log_len = np.full(kmax + 1, -np.inf)
    log_len[kmin:] = np.log(rng.dirichlet(np.ones(kmax - kmin + 1)))
    log_start = np.log(rng.dirichlet(np.ones(n_classes)))
    log_end = np.log(rng.uniform(0.2, 1.0, n_classes))
    log_trans = np.log(rng.dirichlet(np.ones(n_classes), size=n_classes))
    return dict(
        Y=Y,
        means=means,
        inv_var=inv_var,
        log_norm=log_norm,
        log_len=log_len,
        kmin=kmin,
        kmax=kmax,
        log_start=log_start,
        log_end=log_end,
        log_trans=log_trans,
    )


def _emission(p, start, length, c):
    """Slow reference: sum of Gaussian log densities of a segment."""
    seg = p["Y"][start : start + length]
    mu = p["means"][c, :length]
    sq = ((seg - mu) ** 2).sum(axis=1)
    return float(
        np.sum(p["log_norm"][c, :length] - 0.5 * p["inv_var"][c, :length] * sq)
    )


def _segmentations(n_frames, kmin, kmax, n_classes):
    """Every (lengths, classes) pair that tiles ``n_frames``."""

    def tilings(n):
        if n == 0:
            yield ()
            return
        for k in range(kmin, min(kmax, n) + 1):
            for rest in tilings(n - k):
                yield (k, *rest)

    for lengths in tilings(n_frames):
        for classes in itertools.product(range(n_classes), repeat=len(lengths)):
            yield lengths, classes


def _log_joint(p, lengths, classes):
    total, start = 0.0, 0
    for j, (k, c) in enumerate(zip(lengths, classes)):
        total += p["log_start"][c] if j == 0 else p["log_trans"][classes[j - 1], c]
        total += p["log_len"][k] + _emission(p, start, k, c)
        start += k
    return total + p["log_end"][classes[-1]]


def _enumerate(p):
    n_classes = p["means"].shape[0]
    segs = list(_segmentations(p["Y"].shape[0], p["kmin"], p["kmax"], n_classes))
    return segs, np.array([_log_joint(p, *s) for s in segs])


def _args(p, *names):
    return [p[n] for n in names]


FORWARD = (
    "Y",
    "means",
    "inv_var",
    "log_norm",
    "log_len",
    "kmin",
    "kmax",
    "log_start",
    "log_end",
    "log_trans",
)


@pytest.mark.parametrize("kmin", [1, 2])
def test_forward_filter_marginal_matches_enumeration(kmin):
    p = _problem(kmin=kmin)
    _, log_joints = _enumerate(p)
    _, _, log_marginal = forward_filter(*_args(p, *FORWARD))
    assert_allclose(log_marginal, logsumexp(log_joints), rtol=1e-12)


def test_forward_filter_alpha_matches_numpy_recursion():
    p = _problem(n_frames=6, n_classes=3, kmin=1, kmax=3)
    T, C = p["Y"].shape[0], p["means"].shape[0]
    alpha = np.full((T + 1, p["kmax"] + 1, C), -np.inf)  # alpha[t, k, c]
    for t in range(1, T + 1):
        for k in range(p["kmin"], min(p["kmax"], t) + 1):
            s = t - k
            for c in range(C):
                if s == 0:
                    prev = p["log_start"][c]
                else:
                    prev = logsumexp(logsumexp(alpha[s], axis=0) + p["log_trans"][:, c])
                alpha[t, k, c] = _emission(p, s, k, c) + p["log_len"][k] + prev
    alpha_sum, start_msg, _ = forward_filter(*_args(p, *FORWARD))
    assert_allclose(alpha_sum[1:], logsumexp(alpha[1:], axis=1), rtol=1e-12)
    assert_allclose(start_msg[0], p["log_start"])


def test_forward_filter_impossible_length_gives_minus_inf():
    p = _problem(n_frames=5, kmin=3, kmax=4)
    assert forward_filter(*_args(p, *FORWARD))[2] == -np.inf


def test_viterbi_matches_enumeration():
    p = _problem(n_frames=7, n_classes=3, kmin=1, kmax=3, seed=3)
    segs, log_joints = _enumerate(p)
    starts, lengths, classes, log_prob = viterbi(*_args(p, *FORWARD))
    best = segs[int(np.argmax(log_joints))]
    assert_allclose(log_prob, log_joints.max(), rtol=1e-12)
    assert_array_equal(lengths, best[0])
    assert_array_equal(classes, best[1])
    assert_array_equal(starts, np.r_[0, np.cumsum(best[0])[:-1]])


def test_backward_sample_frequencies_match_posterior():
    p = _problem(n_frames=5, n_classes=2, kmin=1, kmax=3, seed=1)
    segs, log_joints = _enumerate(p)
    posterior = np.exp(log_joints - logsumexp(log_joints))
    _, msg, _ = forward_filter(*_args(p, *FORWARD))
    rng = np.random.default_rng(0)
    index = {s: i for i, s in enumerate(segs)}
    n_draws = 20000
    counts = np.zeros(len(segs))
    for _ in range(n_draws):
        starts, lengths, classes = backward_sample(
            *_args(p, "Y", "means", "inv_var", "log_norm", "log_len", "kmin", "kmax"),
            msg,
            p["log_end"],
            p["log_trans"],
            rng,
        )
        assert lengths.sum() == 5
        assert_array_equal(starts, np.r_[0, np.cumsum(lengths)[:-1]])
        counts[index[(tuple(lengths), tuple(classes))]] += 1
    freq = counts / n_draws
    # Cells expected 10+ times: within 4.5 binomial standard errors; overall:
    # total variation distance below 0.03 (sampling noise gives about 0.012).
    common = posterior * n_draws >= 10
    se = np.sqrt(posterior * (1 - posterior) / n_draws)
    assert np.all(np.abs(freq - posterior)[common] <= 4.5 * se[common])
    assert 0.5 * np.abs(freq - posterior).sum() < 0.03


def test_backward_sample_same_generator_state_same_draw():
    p = _problem(n_frames=12, n_classes=3, kmin=2, kmax=4)
    _, msg, _ = forward_filter(*_args(p, *FORWARD))
    args = (
        *_args(p, "Y", "means", "inv_var", "log_norm", "log_len", "kmin", "kmax"),
        msg,
        p["log_end"],
        p["log_trans"],
    )
    a = backward_sample(*args, np.random.default_rng(5))
    b = backward_sample(*args, np.random.default_rng(5))
    for x, y in zip(a, b):
        assert_array_equal(x, y)


def test_segment_statistics_matches_numpy():
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(10, 3))
    starts = np.array([0, 3, 5], dtype=np.int64)
    lengths = np.array([3, 2, 5], dtype=np.int64)
    classes = np.array([1, 0, 1], dtype=np.int64)
    counts, sums, sumsq = segment_statistics(Y, starts, lengths, classes, 2, 6)
    ref_counts = np.zeros((2, 6))
    ref_sums = np.zeros((2, 6, 3))
    for s, k, c in zip(starts, lengths, classes):
        ref_counts[c, :k] += 1
        ref_sums[c, :k] += Y[s : s + k]
    ref_sumsq = np.zeros((2, 6))
    for s, k, c in zip(starts, lengths, classes):
        ref_sumsq[c, :k] += (Y[s : s + k] ** 2).sum(axis=1)
    assert_array_equal(counts, ref_counts)
    assert_allclose(sums, ref_sums, rtol=1e-14)
    assert_allclose(sumsq, ref_sumsq, rtol=1e-14)


def test_segment_log_likelihoods_matches_numpy():
    p = _problem(n_frames=9, n_classes=2, kmax=4)
    starts = np.array([0, 4, 6], dtype=np.int64)
    lengths = np.array([4, 2, 3], dtype=np.int64)
    classes = np.array([0, 1, 1], dtype=np.int64)
    got = segment_log_likelihoods(
        *_args(p, "Y", "means", "inv_var", "log_norm"), starts, lengths, classes
    )
    ref = [_emission(p, s, k, c) for s, k, c in zip(starts, lengths, classes)]
    assert_allclose(got, ref, rtol=1e-12)


def test_kernels_do_not_write_into_inputs():
    p = _problem()
    for arr in (
        "Y",
        "means",
        "inv_var",
        "log_norm",
        "log_len",
        "log_start",
        "log_end",
        "log_trans",
    ):
        p[arr].setflags(write=False)  # a write would raise
    _, msg, _ = forward_filter(*_args(p, *FORWARD))
    viterbi(*_args(p, *FORWARD))
    backward_sample(
        *_args(p, "Y", "means", "inv_var", "log_norm", "log_len", "kmin", "kmax"),
        msg,
        p["log_end"],
        p["log_trans"],
        np.random.default_rng(0),
    )


def test_fit_compiles_each_kernel_once(monkeypatch):
    # a second specialisation of a kernel (int32 lengths, a float kmax, an
    # A-layout array...) is a second compilation on a cold cache
    from sksew.segmentation import GPHSMMSegmenter
    from sksew.segmentation import _gphsmm_kernels as kernels

    if os.environ.get("NUMBA_DISABLE_JIT", "0") != "0":
        pytest.skip("no specialisations without the JIT")
    from numba import njit

    kernels._jit()
    fresh = {}  # new dispatchers, without the other tests' specialisations
    for name in kernels._KERNELS:
        fresh[name] = njit(cache=True, nogil=True)(getattr(kernels, name).py_func)
        monkeypatch.setattr(kernels, name, fresh[name])
    rng = np.random.default_rng(0)
    t = np.arange(120) / 12.0
    X = [np.column_stack([np.sin(t), np.cos(2 * t)]) + 0.05 * rng.normal(size=(120, 2))]
    model = GPHSMMSegmenter(n_classes=3, min_length=3, max_length=10, n_init=2)
    model.set_params(random_state=0).fit(X + [x[::-1].copy() for x in X])
    model.predict(X)
    used = {name: d.signatures for name, d in fresh.items() if d.signatures}
    assert {"_forward_pass", "_backward_sample", "_segment_statistics"} <= set(used)
    assert {name: len(s) for name, s in used.items()} == dict.fromkeys(used, 1)
