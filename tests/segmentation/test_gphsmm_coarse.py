"""Coarse-to-fine GP-HSMM: restarts on block means, refined at the input rate."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.metrics import frame_accuracy_score
from sksew.segmentation import GPHSMMSegmenter
from sksew.segmentation._gphsmm_coarse import (
    auto_coarse_factor,
    block_means,
    coarse_problem,
    upsample,
)
from sksew.segmentation._gphsmm_gibbs import (
    LengthBounds,
    SamplerSettings,
    Segments,
    length_log_prior,
)

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _piecewise(n_trials=3, seed=0, lo=50, hi=110):
    """Clean piecewise-constant trials: 3 levels, segments of lo..hi frames."""
    rng = np.random.default_rng(seed)
    levels = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    trials, truth = [], []
    for _ in range(n_trials):
        parts, labs = [], []
        prev = -1
        for _ in range(7):
            c = int(rng.choice([k for k in range(3) if k != prev]))
            prev = c
            n = int(rng.integers(lo, hi + 1))
            parts.append(levels[c] + 0.01 * rng.normal(size=(n, 2)))
            labs.append(np.full(n, c))
        trials.append(np.vstack(parts))
        truth.append(np.concatenate(labs))
    return trials, truth


def _model(**params):
    base = dict(
        min_length=30,
        max_length=130,
        mean_length=80,
        use_velocity=False,
        n_init=2,
        max_iter=6,
        random_state=0,
    )
    base.update(params)
    return GPHSMMSegmenter(3, **base)


def test_auto_factor_rule():
    # 0.5-3.5 s at 120 Hz and 100 Hz; short lengths stay at the input rate.
    assert auto_coarse_factor(60, 420) == 6
    assert auto_coarse_factor(50, 350) == 5
    assert auto_coarse_factor(3, 20) == 1
    assert auto_coarse_factor(3, 127) == 1
    # The shortest segment keeps at least 5 coarse frames.
    assert auto_coarse_factor(10, 1000) == 2
    assert auto_coarse_factor(4, 1000) == 1


def test_block_means_and_upsample_cover_every_frame():
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(23, 2))
    coarse = block_means(Y, 5)
    assert coarse.shape == (4, 2)
    assert_allclose(coarse[0], Y[:5].mean(axis=0))
    assert_allclose(coarse[-1], Y[15:].mean(axis=0))  # the 3 left over join it
    seg = Segments(np.array([0, 1]), np.array([1, 3]), np.array([2, 0]))
    up = upsample(seg, 23, 5)
    assert_array_equal(up.starts, [0, 5])
    assert_array_equal(up.lengths, [5, 18])
    assert_array_equal(up.labels(), np.r_[np.full(5, 2), np.zeros(18)])


def test_coarse_bounds_keep_upsampled_segments_within_the_input_bounds():
    settings = SamplerSettings(
        n_classes=2,
        min_length=13,
        max_length=47,
        mean_length=30.0,
        theta=np.array([1.0, 1.0, 0.0, 16.0]),
        beta=1.0,
        variance_as_std=False,
        max_iter=2,
        tol=1e-3,
        block_length=400,
        merge_classes=True,
    )
    rng = np.random.default_rng(1)
    log_len = length_log_prior(13, 47, 30.0)
    for factor in (2, 3, 4, 6):
        features = [rng.normal(size=(n, 1)) for n in (200, 301, 96)]
        bounds = [LengthBounds(13, 47, log_len)] * 3
        problem = coarse_problem(features, bounds, settings, factor)
        kmin, kmax = problem.settings.min_length, problem.settings.max_length
        assert kmin * factor >= 13 and kmax * factor + factor - 1 <= 47
        for Y in features:
            n_coarse = Y.shape[0] // factor
            # Every coarse segmentation: greedy longest segments, then shortest.
            for length in (kmin, kmax):
                cuts = list(range(0, n_coarse - kmin + 1, length))
                lengths = np.diff(np.r_[cuts, n_coarse])
                if lengths[-1] > kmax or lengths[-1] < kmin:
                    continue
                seg = Segments(np.array(cuts), lengths, np.zeros(len(cuts), int))
                up = upsample(seg, Y.shape[0], factor)
                assert up.lengths.sum() == Y.shape[0]
                assert up.lengths.min() >= 13 and up.lengths.max() <= 47


def test_no_coarse_problem_when_the_range_or_a_trial_does_not_allow_it():
    settings = SamplerSettings(
        n_classes=2,
        min_length=3,
        max_length=8,
        mean_length=5.0,
        theta=np.array([1.0, 1.0, 0.0, 16.0]),
        beta=1.0,
        variance_as_std=False,
        max_iter=2,
        tol=1e-3,
        block_length=40,
        merge_classes=True,
    )
    Y = [np.zeros((40, 1))]
    bounds = [LengthBounds(3, 8, length_log_prior(3, 8, 5.0))]
    assert coarse_problem(Y, bounds, settings, 1) is None
    assert coarse_problem(Y, bounds, settings, 5) is None  # coarse range empty
    # A factor the estimator is given but cannot use falls back to full rate.
    X = [np.r_[np.zeros(20), np.ones(20)]]
    model = GPHSMMSegmenter(
        2, min_length=3, max_length=8, coarse_factor=5, n_init=1, max_iter=2
    ).fit(X)
    assert model.coarse_factor_ == 1


def test_auto_coarsens_only_lengths_given_as_durations():
    X, _ = _piecewise(1)
    frames = _model(min_length=60, max_length=420, max_iter=1, n_init=1).fit(X)
    assert frames.coarse_factor_ == 1
    timed = _model(
        fs=120.0,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        max_iter=1,
        n_init=1,
    ).fit(X)
    assert timed.coarse_factor_ == 6


def test_factor_one_and_auto_at_low_rates_are_the_input_rate_fit():
    X, _ = _piecewise(2, lo=8, hi=16)
    params = dict(min_length=6, max_length=20, mean_length=12)
    auto = _model(**params).fit(X)
    one = _model(coarse_factor=1, **params).fit(X)
    assert auto.coarse_factor_ == one.coarse_factor_ == 1
    for a, b in zip(auto.labels_, one.labels_):
        assert_array_equal(a, b)
    assert_array_equal(auto.log_likelihood_, one.log_likelihood_)


def test_coarse_labels_equal_full_rate_labels_on_clean_piecewise_data():
    X, truth = _piecewise()
    # 8 sweeps: a coarse restart that leaves a poor mode by a split move
    # settles its boundaries to the frame in 8 (not in 6).
    full = _model(coarse_factor=1, max_iter=8).fit(X)
    coarse = _model(coarse_factor=4, max_iter=8).fit(X)
    assert coarse.coarse_factor_ == 4 and full.coarse_factor_ == 1
    assert frame_accuracy_score(truth, full.labels_) == 1.0
    # The same labels up to the class names.
    assert frame_accuracy_score(full.labels_, coarse.labels_) == 1.0
    # Labels, model and segments at the input rate.
    assert [len(lab) for lab in coarse.labels_] == [len(t) for t in X]
    assert coarse.class_means_.shape == (3, 130, 2)
    # Coarse sweeps, then the full-rate refinement sweeps.
    assert len(coarse.log_likelihood_) == coarse.n_iter_


def test_coarse_to_fine_is_deterministic_and_pickles():
    X, _ = _piecewise(2, seed=3)
    a = _model(coarse_factor=3).fit(X)
    b = _model(coarse_factor=3).fit(X)
    for la, lb in zip(a.labels_, b.labels_):
        assert_array_equal(la, lb)
    assert_array_equal(a.log_likelihood_, b.log_likelihood_)
    again = pickle.loads(pickle.dumps(a))
    for la, lb in zip(a.predict(X), again.predict(X)):
        assert_array_equal(la, lb)
    assert again.coarse_factor_ == 3


def test_n_init_none_depends_on_the_length_units():
    X, _ = _piecewise(1, lo=8, hi=16)
    frames = GPHSMMSegmenter(2, min_length=6, max_length=20, max_iter=1).fit(X)
    assert frames._n_init == 3
    timed = GPHSMMSegmenter(
        2, fs=10.0, min_length="0.6s", max_length="2s", max_iter=1
    ).fit(X)
    assert timed._n_init == 8


def test_a_trial_shorter_than_min_length_stays_one_segment():
    X, _ = _piecewise(2, seed=4)
    X = [*X, X[0][:20]]  # shorter than min_length=30 (and a coarse block of 3)
    with pytest.warns(UserWarning, match="shorter than min_length"):
        model = _model(coarse_factor=3).fit(X)
    assert model.coarse_factor_ == 3
    assert [len(lab) for lab in model.labels_] == [len(t) for t in X]
    assert len(np.unique(model.labels_[-1])) == 1


@pytest.mark.parametrize("length_cv", [None, 0.1])
def test_coarse_prior_has_the_input_rate_spread(length_cv):
    # The coarse chain's length prior is the input rate's with every length
    # divided by the factor: with a coefficient of variation the same
    # distribution of durations (Poisson is wider at the coarse rate).
    settings = SamplerSettings(
        n_classes=2,
        min_length=60,
        max_length=420,
        mean_length=240.0,
        theta=np.array([1.0, 1.0, 0.0, 16.0]),
        beta=1.0,
        variance_as_std=False,
        max_iter=2,
        tol=1e-3,
        block_length=4000,
        merge_classes=True,
        length_cv=length_cv,
    )
    fine = length_log_prior(60, 420, 240.0, length_cv)
    features = [np.random.default_rng(0).normal(size=(1200, 1))]
    problem = coarse_problem(features, [LengthBounds(60, 420, fine)], settings, 6)
    assert problem.settings.length_cv == length_cv
    kmin, kmax, coarse = problem.bounds[0]
    assert_allclose(coarse, length_log_prior(kmin, kmax, 40.0, length_cv))

    def spread(table, scale):
        k = np.flatnonzero(np.isfinite(table))
        p = np.exp(table[k])
        mean = (p * k).sum()
        return np.sqrt((p * (k - mean) ** 2).sum()) * scale

    ratio = spread(coarse, 6) / spread(fine, 1)
    if length_cv is None:
        assert ratio > 2.0  # sqrt(6): the Poisson prior is not rate-invariant
    else:
        assert abs(ratio - 1.0) < 0.05
