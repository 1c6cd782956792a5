"""The plain NumPy GP-HSMM baseline (benchmarks/_gphsmm_reference.py).

First the reference itself is checked against brute force (enumeration of all
segmentations of a tiny series), then GPHSMMSegmenter is checked against it.
"""

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.special import logsumexp

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "_gphsmm_reference.py"
_spec = importlib.util.spec_from_file_location("_gphsmm_reference", _PATH)
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)

# _fit_estimator runs two sweeps: the model is wanted, not convergence.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _compositions(n, lo, hi):
    """All tuples of lengths in [lo, hi] summing to n."""
    if n == 0:
        yield ()
        return
    for k in range(lo, min(hi, n) + 1):
        for rest in _compositions(n - k, lo, hi):
            yield (k, *rest)


def _tiny_model(rng, n_frames=9, n_classes=2, min_length=2, max_length=4):
    x = rng.normal(size=(n_frames, 2))
    means = rng.normal(size=(n_classes, max_length, 2))
    stds = rng.uniform(0.5, 1.5, size=(n_classes, max_length))
    ll = ref.segment_log_likelihoods(x, means, stds, min_length, max_length)
    log_len = ref.length_log_prior(min_length, max_length, 3.0)
    log_start = np.log(rng.dirichlet(np.ones(n_classes)))
    log_end = np.log(rng.dirichlet(np.ones(n_classes)))
    log_trans = np.log(rng.dirichlet(np.ones(n_classes), size=n_classes))
    return x, means, stds, ll, log_len, log_start, log_trans, log_end


def _path_log_prob(lengths, classes, ll, log_len, log_start, log_trans, log_end, lo):
    s, total = 0, 0.0
    for n, (k, c) in enumerate(zip(lengths, classes, strict=True)):
        total += ll[s, k - lo, c] + log_len[k - lo]
        total += log_start[c] if n == 0 else log_trans[classes[n - 1], c]
        s += k
    return total + log_end[classes[-1]]


def test_reference_segment_log_likelihood_equals_direct_sum():
    rng = np.random.default_rng(0)
    x, means, stds, ll, *_ = _tiny_model(rng)
    s, k, c = 3, 4, 1
    direct = sum(
        -0.5 * ((x[s + i, d] - means[c, i, d]) / stds[c, i]) ** 2
        - np.log(stds[c, i])
        - 0.5 * np.log(2 * np.pi)
        for i in range(k)
        for d in range(2)
    )
    assert_allclose(ll[s, k - 2, c], direct)
    assert ll[7, 4 - 2, 0] == -np.inf  # runs past the end


def test_reference_forward_marginal_equals_enumeration():
    rng = np.random.default_rng(0)
    _, _, _, ll, log_len, log_start, log_trans, log_end = _tiny_model(rng)
    alpha = ref.forward_filter(ll, log_len, log_start, log_trans, 2)
    paths = [
        _path_log_prob(lengths, classes, ll, log_len, log_start, log_trans, log_end, 2)
        for lengths in _compositions(9, 2, 4)
        for classes in itertools.product(range(2), repeat=len(lengths))
    ]
    assert_allclose(ref.log_marginal_likelihood(alpha, log_end), logsumexp(paths))


def test_reference_backward_sampling_follows_posterior():
    rng = np.random.default_rng(0)
    _, _, _, ll, log_len, log_start, log_trans, log_end = _tiny_model(
        rng, n_frames=6, max_length=3
    )
    alpha = ref.forward_filter(ll, log_len, log_start, log_trans, 2)
    paths = {
        (lengths, classes): _path_log_prob(
            lengths, classes, ll, log_len, log_start, log_trans, log_end, 2
        )
        for lengths in _compositions(6, 2, 3)
        for classes in itertools.product(range(2), repeat=len(lengths))
    }
    norm = logsumexp(list(paths.values()))
    n_draws = 4000
    counts = dict.fromkeys(paths, 0)
    for _ in range(n_draws):
        lengths, classes = ref.sample_segmentation(alpha, log_trans, log_end, 2, rng)
        counts[(tuple(lengths.tolist()), tuple(classes.tolist()))] += 1
    for key, logp in paths.items():
        p = np.exp(logp - norm)
        # binomial standard error, 5 sigma
        assert (
            abs(counts[key] / n_draws - p) < 5 * np.sqrt(p * (1 - p) / n_draws) + 1e-3
        )


def test_reference_gp_without_data_is_prior():
    mean, std = ref.class_gp_predictive([], 4, (1.0, 1.0, 0.0, 16.0), 10.0)
    assert_allclose(mean, 0.0)
    i = np.arange(4)
    assert_allclose(std, np.sqrt(1.0 + 16.0 * i * i + 0.1))


def test_reference_gp_interpolates_repeated_segments():
    seg = np.sin(np.linspace(0, 3, 10))[:, None]
    mean, std = ref.class_gp_predictive(
        [seg] * 20, 10, (1.0, 1.0, 0.0, 16.0), 10.0, variance_as_std=False
    )
    assert_allclose(mean[:, 0], seg[:, 0], atol=5e-3)
    # many noisy copies: the predictive spread approaches the noise sd
    assert_allclose(std, np.sqrt(0.1), rtol=0.05)


def test_reference_count_tables_smoothed():
    log_start, log_trans, log_end = ref.count_tables(
        [(np.array([3, 3]), np.array([0, 1])), (np.array([6]), np.array([1]))], 2
    )
    assert_allclose(np.exp(log_start), [1.1 / 2.2, 1.1 / 2.2])
    assert_allclose(np.exp(log_end), [0.1 / 2.2, 2.1 / 2.2])
    assert_allclose(np.exp(log_trans), [[0.1 / 1.2, 1.1 / 1.2], [0.5, 0.5]])


def test_reference_gibbs_learns_units_task(units_task):
    X, _ = units_task(0, n_sequences=3, n_units=12)
    trials = [x[:, None] for x in X]
    feats = ref.features(trials, use_velocity=False)
    model = ref.ReferenceGPHSMM(
        3, min_length=4, max_length=10, mean_length=7, random_state=0
    )
    segs = model.init_segmentations(feats)
    first = model.score(feats, segs)
    for _ in range(8):
        segs = model.sweep(feats, segs)
    assert model.score(feats, segs) > first + 50


# --- GPHSMMSegmenter against the reference ---------------------------------


def _fit_estimator(trials, **params):
    from sksew.segmentation import GPHSMMSegmenter

    defaults = dict(
        n_classes=3,
        min_length=3,
        max_length=8,
        mean_length=5,
        max_iter=2,
        n_init=1,
        merge_adjacent=False,
        random_state=0,
    )
    defaults.update(params)
    return GPHSMMSegmenter(**defaults).fit(trials)


def _fixed_segmentation(est, trials, seed=0):
    """Give the fitted estimator the model of a chosen segmentation.

    Uses the estimator's private ``_features`` and ``_set_model`` (the
    model of the last Gibbs sample is not public), so the reference and the
    estimator score the same segmentation.
    """
    model = ref.ReferenceGPHSMM(
        est.n_classes,
        min_length=est.min_length_,
        max_length=est.max_length_,
        mean_length=est.mean_length_,
        theta=est.theta,
        beta=est.beta_,
        variance_as_std=est.variance_as_std,
        random_state=seed,
    )
    feats = ref.features(
        trials, use_velocity=est.use_velocity, velocity_scale=est.velocity_scale
    )
    segs = model.init_segmentations(feats)
    packed = [
        (
            np.r_[0, np.cumsum(lengths)[:-1]].astype(np.int64),
            lengths.astype(np.int64),
            classes.astype(np.int64),
        )
        for lengths, classes in segs
    ]
    est._set_model(
        est._features(trials), packed, np.asarray(est.theta, dtype=np.float64)
    )
    return model, feats, segs


def test_estimator_features_equal_reference(random_trials):
    trials = random_trials((40, 55), walk=True)
    est = _fit_estimator(trials, velocity_scale=2.0)
    feats = ref.features(trials, use_velocity=True, velocity_scale=2.0)
    for ours, theirs in zip(feats, est._features(trials), strict=True):
        assert_allclose(theirs, ours, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("use_velocity", [True, False])
@pytest.mark.parametrize("variance_as_std", [False, True])
def test_estimator_score_equals_reference(use_velocity, variance_as_std, random_trials):
    trials = random_trials((40, 55), walk=True)
    est = _fit_estimator(
        trials,
        use_velocity=use_velocity,
        velocity_scale=2.0,
        variance_as_std=variance_as_std,
    )
    model, feats, segs = _fixed_segmentation(est, trials)
    assert_allclose(est.score(trials), model.score(feats, segs), rtol=1e-10)


def test_estimator_gp_tables_equal_textbook_gp(random_trials):
    trials = random_trials((40, 55), walk=True)
    est = _fit_estimator(trials)
    model, feats, segs = _fixed_segmentation(est, trials)
    means, stds = model.class_models(feats, segs)
    assert_allclose(est._gp_means, means, atol=1e-8)
    assert_allclose(est._gp_inv_var, 1.0 / stds**2, rtol=1e-8)
    # the user-facing spread is the predictive sd in input units
    assert_allclose(
        est.class_stds_[:, :, 0], stds * np.std(np.concatenate(trials)[:, 0]), rtol=1e-8
    )


def test_estimator_predict_is_reference_map_on_tiny_trial(random_trials):
    """Viterbi labels of a fitted model equal the best enumerated path."""
    trials = random_trials((12, 10), walk=True)
    est = _fit_estimator(trials, n_classes=2, min_length=2, max_length=4)
    model, feats, segs = _fixed_segmentation(est, trials)
    means, stds = model.class_models(feats, segs)
    log_start, log_trans, log_end = ref.count_tables(segs, 2)
    log_len = ref.length_log_prior(2, 4, est.mean_length)
    ll = ref.segment_log_likelihoods(feats[1], means, stds, 2, 4)
    paths = {
        (k, c): _path_log_prob(k, c, ll, log_len, log_start, log_trans, log_end, 2)
        for k in _compositions(10, 2, 4)
        for c in itertools.product(range(2), repeat=len(k))
    }
    lengths, classes = max(paths, key=paths.get)
    assert_array_equal(est.predict([trials[1]])[0], np.repeat(classes, lengths))


def _kernel_tables(means, stds):
    inv_var = 1.0 / stds**2
    log_norm = -0.5 * means.shape[2] * np.log(2 * np.pi * stds**2)
    return means, inv_var, log_norm


@pytest.mark.kernels
def test_estimator_forward_filter_equals_reference():
    from sksew.segmentation._gphsmm_kernels import forward_filter

    rng = np.random.default_rng(1)
    x, means, stds, ll, log_len, log_start, log_trans, log_end = _tiny_model(
        rng, n_frames=30, n_classes=3, min_length=2, max_length=6
    )
    alpha = ref.forward_filter(ll, log_len, log_start, log_trans, 2)
    table = np.full(7, -np.inf)
    table[2:] = log_len
    _, _, log_marginal = forward_filter(
        x, *_kernel_tables(means, stds), table, 2, 6, log_start, log_end, log_trans
    )
    assert_allclose(log_marginal, ref.log_marginal_likelihood(alpha, log_end))


@pytest.mark.kernels
def test_estimator_viterbi_is_best_enumerated_path():
    from sksew.segmentation._gphsmm_kernels import viterbi

    rng = np.random.default_rng(2)
    x, means, stds, ll, log_len, log_start, log_trans, log_end = _tiny_model(rng)
    table = np.full(5, -np.inf)
    table[2:] = log_len
    _, lengths, classes, log_prob = viterbi(
        x, *_kernel_tables(means, stds), table, 2, 4, log_start, log_end, log_trans
    )
    paths = {
        (k, c): _path_log_prob(k, c, ll, log_len, log_start, log_trans, log_end, 2)
        for k in _compositions(9, 2, 4)
        for c in itertools.product(range(2), repeat=len(k))
    }
    best = max(paths, key=paths.get)
    assert_allclose(log_prob, paths[best])
    assert (tuple(lengths.tolist()), tuple(classes.tolist())) == best
