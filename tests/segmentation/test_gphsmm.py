"""GPHSMMSegmenter: API, input handling and evidence on known segmentations."""

import pickle
import re
import warnings

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.optimize import linear_sum_assignment
from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import GridSearchCV

from sksew.segmentation import GPHSMMSegmenter

# Most fits here stop after a few sweeps on purpose; tests of the warning
# itself use pytest.warns, which still sees it.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def frame_accuracy(y_true, y_pred):
    """Fraction of frames right after the best one-to-one class matching."""
    t, p = np.concatenate(y_true), np.concatenate(y_pred)
    table = np.zeros((p.max() + 1, t.max() + 1))
    np.add.at(table, (p, t), 1)
    rows, cols = linear_sum_assignment(-table)
    return table[rows, cols].sum() / len(t)


def _small(**params):
    base = dict(min_length=4, max_length=10, mean_length=7, max_iter=10, n_init=1)
    base.update(params)
    return GPHSMMSegmenter(3, random_state=0, **base)


@pytest.fixture(scope="module")
def fitted(units_task):
    X, y = units_task(0, n_sequences=3)
    model = _small(use_velocity=False).fit(X)
    return model, X, y


def test_fit_sets_documented_attributes(fitted):
    model, X, _ = fitted
    assert [lab.shape for lab in model.labels_] == [(140,)] * 3
    assert model.class_means_.shape == (3, 10, 1)
    assert model.class_stds_.shape == (3, 10, 1)
    assert model.class_counts_.shape == (3, 10)
    assert_allclose(model.transition_matrix_.sum(axis=1), 1.0)
    assert_allclose(model.start_probability_.sum(), 1.0)
    assert_allclose(model.end_probability_.sum(), 1.0)
    assert model.log_likelihood_.shape == (model.n_iter_,)
    assert model.n_channels_in_ == 1


def test_segments_table_covers_every_frame_once(fitted):
    model, X, _ = fitted
    seg = model.segments_
    assert list(seg.columns) == ["trial", "start", "stop", "class", "log_likelihood"]
    for trial, group in seg.groupby("trial"):
        assert group["start"].iloc[0] == 0
        assert group["stop"].iloc[-1] == len(X[trial])
        assert_array_equal(group["start"].to_numpy()[1:], group["stop"].to_numpy()[:-1])
        labels = np.repeat(group["class"].to_numpy(), group["stop"] - group["start"])
        assert_array_equal(labels, model.labels_[trial])


def test_segments_merge_adjacent_same_class(fitted):
    model, X, _ = fitted
    merged = model.segments_
    assert (merged.groupby("trial")["class"].diff().fillna(1) != 0).all()
    unmerged = model.set_params(merge_adjacent=False).predict_segments(X)
    model.set_params(merge_adjacent=True)
    assert len(unmerged) >= len(merged)
    assert_allclose(
        unmerged.groupby("trial")["log_likelihood"].sum(),
        merged.groupby("trial")["log_likelihood"].sum(),
    )


def test_labels_equal_predict_on_training_trials(fitted):
    model, X, _ = fitted
    for a, b in zip(model.labels_, model.predict(X)):
        assert_array_equal(a, b)


def test_fit_predict_returns_labels(fitted):
    model, X, _ = fitted
    labels = pd.Series(list(_small(use_velocity=False).fit_predict(X)))
    for a, b in zip(labels, model.labels_):
        assert_array_equal(a, b)


def test_predict_on_2d_array_returns_2d_array(fitted):
    model, X, _ = fitted
    out = model.predict(np.vstack(X[:2]))
    assert out.shape == (2, 140)
    assert out.dtype.kind == "i"


def test_score_is_finite_and_prefers_matching_data(fitted):
    model, X, _ = fitted
    same = model.score(X)
    rng = np.random.default_rng(1)
    other = model.score([rng.normal(size=140) for _ in X])
    assert np.isfinite(same)
    assert same > other


def test_same_random_state_same_result(units_task):
    X, _ = units_task(1, n_sequences=2)
    a = _small(n_init=2).fit(X)
    b = _small(n_init=2).fit(X)
    for la, lb in zip(a.labels_, b.labels_):
        assert_array_equal(la, lb)
    assert_array_equal(a.log_likelihood_, b.log_likelihood_)


def test_parallel_restarts_match_sequential(units_task):
    X, _ = units_task(2, n_sequences=2)
    a = _small(n_init=2, n_jobs=1).fit(X)
    b = _small(n_init=2, n_jobs=2).fit(X)
    for la, lb in zip(a.labels_, b.labels_):
        assert_array_equal(la, lb)


def test_pickle_round_trip_gives_identical_predictions(fitted):
    model, X, _ = fitted
    loaded = pickle.loads(pickle.dumps(model))
    for a, b in zip(model.predict(X), loaded.predict(X)):
        assert_array_equal(a, b)
    assert model.score(X) == loaded.score(X)


def test_class_means_are_in_input_units(units_task):
    X, _ = units_task(3, n_sequences=3)
    X = [100.0 + 5.0 * x for x in X]
    model = _small(use_velocity=False).fit(X)
    used = model.class_counts_[:, 0] > 0
    means = model.class_means_[used, :6, 0]
    # Units span 100 (zeros) to 105 (top of pulse and triangle) in input units.
    assert abs(means.min() - 100.0) < 0.5
    assert abs(means.max() - 105.0) < 0.5
    assert model.class_stds_[used].min() > 0.0


def test_multichannel_trials_of_different_lengths(random_trials):
    X = random_trials((30, 41, 25), n_channels=3)
    model = _small(max_iter=3).fit(X)
    assert [len(lab) for lab in model.labels_] == [30, 41, 25]
    assert model.class_means_.shape == (3, 10, 3)


def test_verbose_prints_one_line_per_sweep(capsys, units_task):
    X, _ = units_task(0, n_sequences=2)
    model = _small(max_iter=3, tol=0.0, verbose=1).fit(X)
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln]
    assert len(lines) == model.n_iter_
    assert re.search(r"sweep 1: log-likelihood -?\d+\.\d+, \d+ segments", lines[0])


def test_convergence_warning_when_max_iter_reached(units_task):
    X, _ = units_task(0, n_sequences=2)
    with pytest.warns(ConvergenceWarning, match="raise max_iter"):
        _small(max_iter=1, tol=0.0).fit(X)


def test_max_length_below_min_length_raises():
    with pytest.raises(ValueError, match=r"max_length must be at least min_length=5"):
        GPHSMMSegmenter(min_length=5, max_length=4).fit([np.zeros(20)])


def test_infeasible_trial_length_raises_naming_trial():
    X = [np.zeros(12), np.zeros(5)]
    with pytest.raises(ValueError, match=r"Trial 1 has 5 frames, which cannot be"):
        GPHSMMSegmenter(min_length=3, max_length=4).fit(X)


def test_short_trial_warns_and_is_one_segment():
    rng = np.random.default_rng(0)
    X = [rng.normal(size=30), rng.normal(size=2)]
    with pytest.warns(UserWarning, match=r"1 trial\(s\) are shorter than min_length=3"):
        model = GPHSMMSegmenter(2, max_iter=2, random_state=0).fit(X)
    assert len(set(model.labels_[1])) == 1


def test_short_trial_raises_no_numerical_warning_in_the_moves():
    # The short trial's one segment has no length prior (-inf); the shifts'
    # length gains leave it out rather than subtract -inf from -inf.
    rng = np.random.default_rng(0)
    t = np.linspace(0, 6 * np.pi, 300)
    X = [np.c_[np.sin(t), np.cos(2 * t)] + 0.05 * rng.normal(size=(300, 2))]
    X.append(rng.normal(size=(2, 2)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.filterwarnings("ignore", "1 trial", UserWarning)
        model = GPHSMMSegmenter(3, min_length=5, max_length=20, random_state=0)
        model.fit(X)
    assert len(set(model.labels_[1])) == 1


def test_too_few_frames_for_classes_warns():
    with pytest.warns(UserWarning, match=r"fewer than n_classes=8"):
        GPHSMMSegmenter(8, min_length=5, max_length=10, max_iter=1).fit(
            [np.arange(20.0)]
        )


def test_nan_frame_raises_naming_trial_and_frame():
    X = [np.zeros(20), np.r_[np.zeros(7), np.nan, np.zeros(12)]]
    with pytest.raises(
        ValueError,
        match=r"Trial 1 contains NaN at frame 7.*interpolate_gaps=True.*"
        r"long_gaps='split' cuts the trials there",
    ):
        GPHSMMSegmenter().fit(X)


def test_interpolate_gaps_fills_and_warns():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 2))
    x[10:13, 0] = np.nan
    x[20, 1] = np.nan
    with pytest.warns(
        UserWarning, match=r"Filled 4 frame\(s\) with missing values in 1"
    ):
        model = GPHSMMSegmenter(2, interpolate_gaps=True, max_iter=2).fit([x])
    assert len(model.labels_[0]) == 40


def test_invalid_theta_raises():
    with pytest.raises(ValueError, match=r"theta must hold 4 finite non-negative"):
        GPHSMMSegmenter(theta=(1.0, 1.0)).fit([np.zeros(20)])


def test_refine_moves_class_change_to_still_stretch():
    from sksew.segmentation._boundaries import refine_boundaries as _refine

    t = np.arange(100.0)
    # Moving, still over frames 40-49, moving again.
    x = np.where(t < 40, t, np.where(t < 50, 40.0, t - 10.0))[:, None]
    segs = (np.array([0, 30, 60]), np.array([30, 30, 40]), np.array([0, 1, 1]))
    starts, lengths, classes = _refine(segs, x, (5, 60, None), 20)
    assert_array_equal(starts, [0, 45, 60])
    assert_array_equal(lengths, [45, 15, 40])
    assert_array_equal(classes, [0, 1, 1])


def test_refine_keeps_length_bounds():
    from sksew.segmentation._boundaries import refine_boundaries as _refine

    t = np.arange(100.0)
    x = np.where(t < 40, t, np.where(t < 50, 40.0, t - 10.0))[:, None]
    segs = (np.array([0, 30, 60]), np.array([30, 30, 40]), np.array([0, 1, 0]))
    # The stillest frame is 45, but the first segment may hold 40 frames.
    starts, lengths, _ = _refine(segs, x, (5, 40, None), 20)
    assert_array_equal(starts, [0, 40, 60])
    assert lengths.min() >= 5
    assert lengths.max() <= 40


def test_boundary_window_labels_match_predict_and_segments(units_task):
    X, _ = units_task(0, n_sequences=3)
    model = _small(use_velocity=False, boundary_window=3).fit(X)
    for trial, (a, b) in enumerate(zip(model.labels_, model.predict(X))):
        assert_array_equal(a, b)
        group = model.segments_[model.segments_["trial"] == trial]
        lengths = (group["stop"] - group["start"]).to_numpy()
        assert_array_equal(np.repeat(group["class"].to_numpy(), lengths), a)


def test_smoothing_removes_frame_noise_before_velocity():
    rng = np.random.default_rng(0)
    slow = np.sin(2 * np.pi * np.arange(400) / 200)[:, None]
    x = slow + 0.01 * rng.normal(size=(400, 1))
    # Cut-off at 6 Hz at 120 Hz (0.05 cycles per frame); the signal has 0.6 Hz.
    model = GPHSMMSegmenter(smoothing=6.0, fs=120.0)
    model._resolve_settings(None)
    smoothed = model._prepare([x])[0]
    assert_allclose(smoothed[20:-20], slow[20:-20], atol=0.01)
    noise_diff = np.std(np.diff(x[:, 0] - slow[:, 0]))
    assert np.std(np.diff(smoothed[:, 0] - slow[:, 0])) < 0.1 * noise_diff


def test_invalid_smoothing_raises():
    with pytest.raises(ValueError, match="rate.*smoothing is in Hz"):
        GPHSMMSegmenter(smoothing=0.7).fit([np.zeros(20)])
    with pytest.raises(ValueError, match=r"smoothing must be below .* fs/2=60 Hz"):
        GPHSMMSegmenter(smoothing=70.0, fs=120.0).fit([np.zeros(20)])


def test_univariate_1d_trials_work():
    rng = np.random.default_rng(0)
    X = [rng.normal(size=25), rng.normal(size=31)]
    model = GPHSMMSegmenter(2, max_iter=2, random_state=0).fit(X)
    assert [len(lab) for lab in model.predict(X)] == [25, 31]


def test_grid_search_chooses_n_classes_without_labels(units_task):
    X, _ = units_task(4, n_sequences=4)
    grid = GridSearchCV(
        _small(max_iter=5, use_velocity=False),
        {"n_classes": [1, 3]},
        cv=2,
    )
    grid.fit(X)
    assert grid.best_params_ == {"n_classes": 3}


def test_single_long_trial_is_resampled_in_blocks(units_task):
    """One 700-frame recording: blocks keep the class GPs informed."""
    X, y = units_task(1)
    model = GPHSMMSegmenter(
        5,
        min_length=4,
        max_length=10,
        mean_length=7,
        use_velocity=False,
        random_state=1,
    )
    model.fit([np.concatenate(X)])
    assert frame_accuracy([np.concatenate(y)], model.labels_) >= 0.9


@pytest.mark.slow
@pytest.mark.parametrize("noise", [0.1, 0.2])
def test_learnt_beta_matches_the_noise(noise, units_task):
    X, y = units_task(0, noise=noise)
    model = GPHSMMSegmenter(
        3,
        min_length=4,
        max_length=10,
        mean_length=7,
        use_velocity=False,
        beta="auto",
        max_iter=20,
        random_state=0,
    )
    model.fit(X)
    assert frame_accuracy(y, model.labels_) >= 0.9
    # Noise precision of the standardised data: (std of the data / noise)^2.
    expected = (np.concatenate(X).std() / noise) ** 2
    assert_allclose(model.beta_, expected, rtol=0.25)
    assert_allclose(model.class_stds_[:, :, 0].min(), noise, rtol=0.25)


def test_fixed_beta_is_kept(fitted):
    model, _, _ = fitted
    # beta=None with lengths in frames is the original work's 10.
    assert model.beta is None
    assert model.beta_ == 10.0


def test_units_task_accuracy_over_seeds(units_task):
    """5 sequences of 20 units, C = 5, 20 sweeps: median >= 0.95, none < 0.90."""
    accuracies = []
    for seed in range(5):
        X, y = units_task(seed)
        model = GPHSMMSegmenter(
            5,
            min_length=4,
            max_length=10,
            mean_length=7,
            use_velocity=False,
            max_iter=20,
            random_state=seed,
        )
        model.fit(X)
        accuracies.append(frame_accuracy(y, model.labels_))
    assert np.median(accuracies) >= 0.95, accuracies
    assert min(accuracies) >= 0.90, accuracies


def _sewing_features(random_state, fs=120.0):
    from sksew.datasets import make_sewing_session
    from sksew.io import to_trials
    from sksew.preprocessing import PlanarProjector

    markers, truth = make_sewing_session(n_tasks=5, fs=fs, random_state=random_state)
    trials = to_trials(markers, names=["left_hand", "right_hand"])
    X = PlanarProjector(vertical_axis="y").fit_transform(trials)
    y = [
        np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
        for _, g in truth.groupby("trial")
    ]
    return X, y, truth, markers.attrs["fs"]


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize(
    "random_state, fs", [(0, 120.0), (1, 120.0), (2, 120.0), (0, 100.0)]
)
def test_sewing_session_motions_recovered(random_state, fs):
    """Paper's setting: both back-of-hand markers on the plane, 5 trials.

    Every setting is a duration in seconds times the frame rate (the
    documented settings of docs/segmentation.rst); 100 Hz checks that
    nothing depends on 120 Hz.
    """
    from sksew.metrics import frame_accuracy_score

    X, y, truth, fs = _sewing_features(random_state, fs)
    # Durations select the settings of the guide: beta=1, 6 Hz smoothing,
    # boundaries refined within 0.75 s.
    model = GPHSMMSegmenter(
        3,
        fs=fs,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        n_init=8,
        interpolate_gaps=True,
        random_state=0,
    )
    labels = model.fit_predict(X)
    assert frame_accuracy_score(y, labels) >= 0.95
    for trial, lab in enumerate(labels):
        found = np.flatnonzero(np.diff(lab)) + 1
        true = truth.loc[truth["trial"] == trial, "start"].to_numpy()[1:]
        assert len(found) == len(true), (trial, found, true)
        assert np.abs(found - true).max() <= 0.25 * fs, (trial, found, true)


@pytest.mark.slow
def test_sewing_sessions_nine_of_ten_with_the_defaults():
    """Issue 9's evidence: sessions 0-4 at 120 and 100 Hz, with only
    ``n_classes=3``, the rate (carried by the trials) and the lengths in
    seconds: median frame accuracy >= 0.95, and every boundary within 0.25 s
    of the simulator's on at least 9 of the 10 sessions (about 12 s).
    """
    from sklearn.pipeline import make_pipeline

    from sksew.metrics import frame_accuracy_score
    from sksew.preprocessing import GapFiller

    accuracies, passed = [], 0
    for fs in (120.0, 100.0):
        for seed in range(5):
            X, y, truth, fs = _sewing_features(seed, fs)
            model = make_pipeline(
                GapFiller(warn=False),
                GPHSMMSegmenter(
                    3,
                    min_length="0.5s",
                    max_length="3.5s",
                    mean_length="2s",
                    random_state=0,
                ),
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                labels = model.fit_predict(X)
            accuracies.append(frame_accuracy_score(y, labels))
            right = True
            for trial, lab in enumerate(labels):
                found = np.flatnonzero(np.diff(lab)) + 1
                true = truth.loc[truth["trial"] == trial, "start"].to_numpy()[1:]
                right &= len(found) == len(true) and bool(
                    np.abs(found - true).max() <= 0.25 * fs
                )
            passed += right
    assert np.median(accuracies) >= 0.95, accuracies
    assert passed >= 9, (passed, accuracies)


def test_length_log_prior_poisson_and_gamma():
    from scipy.stats import poisson

    from sksew.segmentation._gphsmm_gibbs import length_log_prior

    # None: the original work's Poisson prior in frames, truncated.
    table = length_log_prior(3, 20, 7.0)
    assert np.isneginf(table[:3]).all()
    logp = poisson.logpmf(np.arange(3, 21), 7.0)
    assert_allclose(table[3:], logp - np.logaddexp.reduce(logp))
    # A coefficient of variation: a gamma prior with that mean and spread
    # (here hardly truncated), normalised over the allowed lengths.
    for cv in (0.1, 0.3):
        table = length_log_prior(1, 2000, 200.0, cv)
        p = np.exp(table[1:])
        k = np.arange(1, 2001)
        assert_allclose(p.sum(), 1.0)
        mean = (p * k).sum()
        assert_allclose(mean, 200.0, rtol=1e-3)
        assert_allclose(np.sqrt((p * (k - mean) ** 2).sum()) / mean, cv, rtol=1e-2)
