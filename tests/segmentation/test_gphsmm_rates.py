"""GPHSMMSegmenter with sampling rates, durations and the motion-capture settings."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.io import Trials
from sksew.segmentation import GPHSMMSegmenter

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _steps(fs, seed=0):
    """Two trials of alternating still and moving stretches of 0.5-1 s."""
    rng = np.random.default_rng(seed)
    trials = []
    for _ in range(2):
        parts = []
        for k in range(6):
            n = int(rng.uniform(0.5, 1.0) * fs)
            level = np.full(n, float(k % 2))
            parts.append(level + 0.02 * rng.normal(size=n))
        trials.append(np.concatenate(parts)[:, None])
    return trials


def test_durations_become_frames_at_the_carried_rate():
    X = Trials(_steps(100.0), fs=100.0)
    model = GPHSMMSegmenter(
        2,
        min_length="0.3s",
        max_length="1.2s",
        mean_length="750ms",
        n_init=1,
        max_iter=3,
        random_state=0,
    ).fit(X)
    assert model.fs_ == 100.0
    assert (model.min_length_, model.max_length_) == (30, 120)
    assert model.mean_length_ == 75.0
    # Lengths in seconds mean motion capture: the settings guide's values.
    assert model.smoothing_ == 6.0 and model.boundary_window_ == 75
    assert model.beta_ == 1.0
    assert model.length_cv_ is None  # the Poisson prior unless asked
    assert model.class_means_.shape == (2, 120, 1)


def test_the_same_model_in_frames_and_in_seconds():
    X = _steps(100.0)
    in_frames = GPHSMMSegmenter(
        2,
        min_length=30,
        max_length=120,
        mean_length=75.0,
        length_cv=0.1,
        beta=1.0,
        smoothing=6.0,
        boundary_window=75,
        fs=100.0,
        n_init=1,
        max_iter=3,
        random_state=0,
    ).fit(X)
    in_seconds = GPHSMMSegmenter(
        2,
        min_length="0.3s",
        max_length="1.2s",
        mean_length="0.75s",
        length_cv=0.1,
        fs=100.0,
        n_init=1,
        max_iter=3,
        random_state=0,
    ).fit(X)
    for a, b in zip(in_frames.labels_, in_seconds.labels_):
        assert_array_equal(a, b)


def test_frames_keep_the_original_settings():
    model = GPHSMMSegmenter(2, min_length=30, max_length=120, n_init=1, max_iter=2)
    model.fit(_steps(100.0))
    assert model.fs_ is None and model.smoothing_ is None
    assert model.boundary_window_ == 0 and model.beta_ == 10.0
    assert model.length_cv_ is None  # the original work's Poisson prior


def test_durations_without_a_rate_say_how_to_give_it():
    with pytest.raises(ValueError, match=r"rate of X \(its lengths are durations\)"):
        GPHSMMSegmenter(2, min_length="0.3s", max_length="1s").fit(_steps(100.0))
    with pytest.raises(ValueError, match=r"fs=120.0 was given to GPHSMMSegmenter"):
        GPHSMMSegmenter(2, fs=120.0).fit(Trials(_steps(100.0), fs=100.0))


def test_predict_checks_the_rate_and_segments_carry_times():
    X = Trials(_steps(100.0), fs=100.0)
    model = GPHSMMSegmenter(
        2, min_length="0.3s", max_length="1.2s", n_init=1, max_iter=3, random_state=0
    ).fit(X)
    table = model.segments_
    assert_allclose(table["start_time"], table["start"] / 100.0)
    assert_allclose(table["stop_time"], table["stop"] / 100.0)
    # A plain list after fit: the fitted rate is used.
    for a, b in zip(model.predict(list(X)), model.labels_):
        assert_array_equal(a, b)
    with pytest.raises(ValueError, match=r"X carries fs=120.0, but GPHSMMSegmenter"):
        model.predict(Trials(list(X), fs=120.0))


def test_frames_segments_have_no_times():
    model = GPHSMMSegmenter(2, min_length=30, max_length=120, n_init=1, max_iter=2)
    assert "start_time" not in model.fit(_steps(100.0)).segments_.columns


def test_bare_multichannel_trial_is_an_error_not_short_trials():
    with pytest.raises(ValueError, match=r"300 univariate trials of 3 frame.*\[X\]"):
        GPHSMMSegmenter(2, min_length=5, max_length=20).fit(np.zeros((300, 3)))


def test_gap_warning_once_per_fitted_model():
    X = _steps(100.0)
    X[0] = X[0].copy()
    X[0][10] = np.nan
    model = GPHSMMSegmenter(
        2, min_length=30, max_length=120, n_init=1, max_iter=2, interpolate_gaps=True
    )
    with pytest.warns(UserWarning, match="Filled 1 frame") as records:
        model.fit(X)
        model.score(X)
        model.predict(X)
    assert len([w for w in records if "Filled" in str(w.message)]) == 1


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_any_scale_segments_like_unit_scale(scale):
    X = _steps(100.0)
    kwargs = dict(min_length=30, max_length=120, n_init=1, max_iter=3, random_state=0)
    unit = GPHSMMSegmenter(2, **kwargs).fit(X)
    scaled = GPHSMMSegmenter(2, **kwargs).fit([x * scale for x in X])
    for a, b in zip(unit.labels_, scaled.labels_):
        assert_array_equal(a, b)


def test_trial_far_off_the_training_scale_is_a_clear_error():
    X = _steps(100.0)
    model = GPHSMMSegmenter(2, min_length=30, max_length=120, n_init=1, max_iter=2)
    model.fit(X)
    with pytest.raises(ValueError, match=r"Trial 0 lies .* training standard dev"):
        model.predict([X[0][:60] * 1e160])
    with pytest.raises(ValueError, match=r"'velocity_scale' parameter"):
        GPHSMMSegmenter(velocity_scale=1e160).fit(X)


def _prior_in_seconds(fs, length_cv):
    """P(duration <= d) of the length prior of 0.5-3.5 s, mean 2 s, at rate fs."""
    from sksew.segmentation._gphsmm_gibbs import length_log_prior

    table = length_log_prior(int(0.5 * fs), int(3.5 * fs), 2.0 * fs, length_cv)
    cdf = np.cumsum(np.exp(table[np.isfinite(table)]))
    k = np.arange(int(0.5 * fs), int(3.5 * fs) + 1)
    return np.interp([1.6, 1.8, 2.0, 2.2, 2.4], k / fs, cdf)


def test_the_gamma_length_prior_is_the_same_in_seconds_at_any_rate():
    # The same durations give the same prior at 60-240 Hz (up to the
    # discretisation); the Poisson prior in frames narrows as the rate grows.
    ref = _prior_in_seconds(120.0, 0.1)
    for fs in (60.0, 100.0, 240.0):
        assert_allclose(_prior_in_seconds(fs, 0.1), ref, atol=0.01)
    slow, fast = _prior_in_seconds(60.0, None), _prior_in_seconds(240.0, None)
    assert np.abs(slow - fast).max() > 0.05


def test_length_cv_gives_a_gamma_prior_with_durations_and_frames():
    X = Trials(_steps(100.0), fs=100.0)
    kw = dict(min_length="0.3s", max_length="1.2s", n_init=1, max_iter=2)
    poisson = GPHSMMSegmenter(2, random_state=0, **kw).fit(X)
    gamma = GPHSMMSegmenter(2, length_cv=0.3, random_state=0, **kw).fit(X)
    assert poisson.length_cv_ is None and gamma.length_cv_ == 0.3
    # The prior enters the joint: the same labels score differently.
    assert poisson.log_likelihood_[0] != gamma.log_likelihood_[0]
    # A number also applies to lengths in frames.
    frames = GPHSMMSegmenter(
        2, min_length=30, max_length=120, length_cv=0.3, n_init=1, max_iter=2
    ).fit(_steps(100.0))
    assert frames.length_cv_ == 0.3


@pytest.mark.parametrize("bad", [0.0, -0.1, "gamma", "auto"])
def test_length_cv_must_be_positive_or_named(bad):
    from sklearn.utils._param_validation import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="length_cv"):
        GPHSMMSegmenter(2, length_cv=bad).fit(_steps(100.0))
