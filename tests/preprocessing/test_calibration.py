"""Tests of FingerWidthCalibrator and calibration_rmse."""

import pickle
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from sklearn.frozen import FrozenEstimator
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from sksew.datasets import make_calibration_sweep
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter, calibration_rmse

A, B = 20.0, 8.0  # N, raw units


def _raw(force, a=A, b=B):
    return -b * np.log1p(-force / a)


def _exact_sweep(n=301, max_force=15.0):
    force = np.linspace(0.0, max_force, n)
    return [_raw(force)[:, None]], [force]


def _lagged_sweep(rng, a=A, b=B, tau=0.1, noise=0.05, fs=100.0, n_cycles=3):
    """Press cycles 0 -> 15 N -> 0 through a first-order lag plus noise."""
    t = np.arange(int(6.5 * n_cycles * fs)) / fs
    phase = (t % 6.5) / 6.5
    force = 15.0 * np.sin(np.pi * np.clip((phase - 0.1) / 0.8, 0.0, 1.0)) ** 2
    static = _raw(force, a, b)
    alpha = np.exp(-1.0 / (fs * tau))
    raw = np.empty_like(static)
    state = 0.0
    for i, value in enumerate(static):  # slow reference lag, test data only
        state = alpha * state + (1 - alpha) * value
        raw[i] = state
    raw += noise * rng.standard_normal(raw.shape)
    return [raw[:, None]], [force + 0.01 * rng.standard_normal(force.shape)]


def _module_sweep(operator=0, random_state=0):
    sweep = make_calibration_sweep(operator, random_state=random_state)
    return sweep, [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]


@pytest.mark.parametrize("method", ["least_squares", "two_point"])
def test_fit_recovers_parameters_noise_free(method):
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator(method).fit(X, y)
    assert_allclose(cal.a_, [A], rtol=1e-6)
    assert_allclose(cal.b_, [B], rtol=1e-6)
    assert cal.rmse_[0] < 1e-6


def test_fit_recovers_parameters_lagged_noisy_sweep():
    X, y = _lagged_sweep(np.random.default_rng(0))
    cal = FingerWidthCalibrator().fit(X, y)
    # Lag and noise bias the static curve; 10 % is the stated tolerance.
    assert_allclose(cal.a_, [A], rtol=0.10)
    assert_allclose(cal.b_, [B], rtol=0.10)


@pytest.mark.parametrize("operator", [0, 1, 2, 3])
def test_fit_recovers_parameters_simulated_operators(operator):
    sweep, X, y = _module_sweep(operator)
    cal = FingerWidthCalibrator().fit(X, y)
    # The simulated lag biases the static fit (up to 9 % for operator 2 over
    # seeds 0-9); 15 % is the stated tolerance.
    assert_allclose(cal.a_, [sweep.attrs["a"]], rtol=0.15)
    assert_allclose(cal.b_, [sweep.attrs["b"]], rtol=0.15)


@pytest.mark.parametrize("operator", [0, 1, 2, 3])
def test_calibration_rmse_reduced_simulated_operators(operator):
    sweep, X, y = _module_sweep(operator)
    cal = FingerWidthCalibrator().fit(X, y)
    table = calibration_rmse(cal, X, y, nominal_gain=sweep.attrs["nominal_gain"])
    assert_array_equal(table["high"], [10.0, 15.0])
    assert (table["rmse_after"] < 0.75 * table["rmse_before"]).all()


def test_calibration_rmse_reduced_lagged_sweep():
    X, y = _lagged_sweep(np.random.default_rng(0))
    cal = FingerWidthCalibrator().fit(X, y)
    table = calibration_rmse(cal, X, y)
    assert (table["rmse_after"] < 0.5 * table["rmse_before"]).all()


def test_calibration_rmse_matches_hand_computation():
    X, y = _lagged_sweep(np.random.default_rng(1))
    cal = FingerWidthCalibrator().fit(X, y)
    table = calibration_rmse(cal, X, y, ranges=[(0.0, 10.0)], nominal_gain=0.5)
    raw, force = X[0][:, 0], y[0]
    mask = (force >= 0) & (force <= 10)
    before = np.sqrt(np.mean((0.5 * raw[mask] - force[mask]) ** 2))
    after = np.sqrt(np.mean((cal.transform(X)[0][mask, 0] - force[mask]) ** 2))
    assert_allclose(table["rmse_before"], [before])
    assert_allclose(table["rmse_after"], [after])
    assert table["n_samples"].tolist() == [int(mask.sum())]


def test_calibration_rmse_empty_range_raises():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    with pytest.raises(ValueError, match=r"No sample has a desk force in \[20, 30\] N"):
        calibration_rmse(cal, X, y, ranges=[(20.0, 30.0)])


def test_rmse_attribute_equals_transform_error():
    X, y = _lagged_sweep(np.random.default_rng(2))
    cal = FingerWidthCalibrator().fit(X, y)
    err = cal.transform(X)[0][:, 0] - y[0]
    assert_allclose(cal.rmse_, [np.sqrt(np.mean(err**2))])


def test_two_point_passes_through_chosen_points():
    X, y = _lagged_sweep(np.random.default_rng(3))
    cal = FingerWidthCalibrator("two_point", points=(4.0, 12.0)).fit(X, y)
    raw, force = X[0][:, 0], y[0]
    for target in (4.0, 12.0):
        near = np.abs(force - target) <= 0.025 * np.ptp(force)
        x_k, f_k = np.median(raw[near]), np.median(force[near])
        assert_allclose(cal.transform([[[x_k]]])[0][0, 0], f_k, rtol=1e-9)


def test_two_point_no_solution_raises():
    force = np.linspace(0.0, 10.0, 101)
    raw = np.sqrt(force)  # force grows faster than raw: convex, no solution
    with pytest.raises(ValueError, match=r"'two_point' has no solution.*f1 / f2"):
        FingerWidthCalibrator("two_point").fit([raw[:, None]], [force])


def test_two_point_points_outside_range_raises():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator("two_point", points=(5.0, 20.0))
    with pytest.raises(ValueError, match=r"points must lie within .*\[0, 15\] N"):
        cal.fit(X, y)


def test_points_with_least_squares_raises():
    X, y = _exact_sweep()
    with pytest.raises(ValueError, match="points is used only by method='two_point'"):
        FingerWidthCalibrator(points=(2.0, 8.0)).fit(X, y)


def test_fit_range_selects_samples():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator(fit_range=(0.0, 10.0)).fit(X, y)
    assert_allclose(cal.raw_max_, [_raw(10.0)])
    assert_allclose(cal.a_, [A], rtol=1e-6)


def test_fit_range_invalid_raises():
    X, y = _exact_sweep()
    with pytest.raises(ValueError, match=r"fit_range must be \(low, high\)"):
        FingerWidthCalibrator(fit_range=(10.0, 2.0)).fit(X, y)


def test_fit_range_without_samples_raises():
    X, y = _exact_sweep()
    with pytest.raises(ValueError, match=r"at least 3 samples .* got 0 of 301"):
        FingerWidthCalibrator(fit_range=(40.0, 50.0)).fit(X, y)


def test_fit_constant_raw_channel_raises():
    force = np.linspace(0.0, 10.0, 50)
    X = [np.column_stack([_raw(force), np.full(50, 3.0)])]
    with pytest.raises(ValueError, match="Channel 1 must vary .* raw output 3"):
        FingerWidthCalibrator().fit(X, [force])


def test_fit_force_decreasing_with_raw_raises():
    force = np.linspace(0.0, 10.0, 50)
    with pytest.raises(ValueError, match="force must increase with the raw output"):
        FingerWidthCalibrator().fit([-_raw(force)[:, None]], [force])


def test_fit_convex_data_raises():
    force = np.linspace(0.0, 10.0, 50)
    raw = np.sqrt(force)  # force grows ever faster with raw output
    with pytest.raises(ValueError, match="cannot follow F = a\\(1 - exp\\(-x/b\\)\\)"):
        FingerWidthCalibrator().fit([raw[:, None]], [force])


def test_fit_constant_force_raises():
    with pytest.raises(ValueError, match="desk force y must vary .* constant 2 N"):
        FingerWidthCalibrator().fit([np.arange(10.0)[:, None]], [2.0])


def test_fit_static_holds_one_force_per_trial():
    holds = np.array([0.0, 2.0, 5.0, 8.0, 11.0, 14.0])
    rng = np.random.default_rng(0)
    X = [(_raw(f) + 0.01 * rng.standard_normal(40))[:, None] for f in holds]
    cal = FingerWidthCalibrator().fit(X, holds)
    assert_allclose(cal.a_, [A], rtol=0.02)
    assert_allclose(cal.b_, [B], rtol=0.02)


def test_fit_channels_independent():
    force = np.linspace(0.0, 15.0, 200)
    X = [np.column_stack([_raw(force, 20.0, 8.0), _raw(force, 30.0, 50.0)])]
    cal = FingerWidthCalibrator().fit(X, [force])
    assert_allclose(cal.a_, [20.0, 30.0], rtol=1e-6)
    assert_allclose(cal.b_, [8.0, 50.0], rtol=1e-6)


def test_transform_inverse_transform_round_trip():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    assert_allclose(cal.transform(X)[0][:, 0], y[0], atol=1e-8)
    assert_allclose(cal.inverse_transform(cal.transform(X))[0], X[0], atol=1e-8)


def test_inverse_transform_saturated_force_raises():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    forces = [np.array([[1.0], [2.0]]), np.array([[1.0], [2.0], [3.0], [25.0]])]
    message = r"trial 1 frame 3 channel 0 has 25 N >= a_=20 N"
    with pytest.raises(ValueError, match=message):
        cal.inverse_transform(forces)


def test_transform_beyond_calibrated_range_warns():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    query = [np.array([[1.0], [cal.raw_max_[0] + 1], [cal.raw_max_[0] + 2]])]
    with pytest.warns(UserWarning, match=r"^2 sample\(s\) \(per channel \[2\] of 3"):
        out = cal.transform(query)
    assert out[0][2, 0] < A


@pytest.mark.filterwarnings("error")
def test_transform_within_range_does_not_warn():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    cal.transform(X)


def test_transform_channel_mismatch_raises():
    X, y = _exact_sweep()
    cal = FingerWidthCalibrator().fit(X, y)
    with pytest.raises(ValueError, match=r"X has 2 channel\(s\), but .* 1 channel"):
        cal.transform([np.ones((3, 2))])


@pytest.mark.parametrize(
    "X",
    [
        [np.linspace(0, 5, 7)[:, None], np.linspace(0, 4, 4)[:, None]],
        np.array([[[0.0], [1.0], [2.0]], [[3.0], [np.nan], [np.nan]]]),
        np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]),
    ],
    ids=["list", "padded", "univariate"],
)
def test_transform_returns_input_form(X):
    cal = FingerWidthCalibrator().fit(*_exact_sweep())
    out = cal.transform(X)
    assert type(out) is type(X)
    if isinstance(X, np.ndarray):
        assert out.shape == X.shape
        assert_array_equal(np.isnan(out), np.isnan(X))
        assert_allclose(cal.inverse_transform(out), X)
    else:
        for trial, back in zip(X, cal.inverse_transform(out), strict=True):
            assert_allclose(back, trial)


def test_fit_per_frame_target_2d_array():
    force = np.linspace(0.0, 15.0, 40).reshape(2, 20)
    cal = FingerWidthCalibrator().fit(_raw(force), force)
    assert_allclose(cal.a_, [A], rtol=1e-6)


def test_pickle_round_trip_identical_transform():
    X, y = _lagged_sweep(np.random.default_rng(4))
    cal = FingerWidthCalibrator().fit(X, y)
    loaded = pickle.loads(pickle.dumps(cal))
    assert_array_equal(loaded.transform(X)[0], cal.transform(X)[0])


def test_fit_deterministic():
    X, y = _lagged_sweep(np.random.default_rng(5))
    first = FingerWidthCalibrator().fit(X, y)
    second = FingerWidthCalibrator().fit(X, y)
    assert_array_equal(first.a_, second.a_)
    assert_array_equal(first.transform(X)[0], second.transform(X)[0])


def test_frozen_calibrator_in_classification_pipeline():
    cal = FingerWidthCalibrator().fit(*_lagged_sweep(np.random.default_rng(6)))
    a_before = cal.a_.copy()
    rng = np.random.default_rng(7)
    labels = np.array(["one", "several"] * 10)
    peaks = np.where(labels == "one", 3.0, 9.0)
    t = np.linspace(0, 1, 120)
    trials = [
        (_raw(p * np.sin(np.pi * t)) + 0.05 * rng.standard_normal(120))[:, None]
        for p in peaks
    ]
    peak = FunctionTransformer(lambda X: np.array([[trial.max()] for trial in X]))
    pipe = make_pipeline(
        FrozenEstimator(cal), LowPassFilter(fs=100.0), peak, LogisticRegression()
    )
    pipe.fit(trials, labels)
    assert_array_equal(cal.a_, a_before)  # still the sweep's calibration
    assert_array_equal(pipe.predict(trials), labels)
    calibrated_peak = pipe[:3].transform(trials[:1])[0, 0]
    assert calibrated_peak == pytest.approx(3.0, abs=0.2)


@pytest.mark.filterwarnings("ignore:.*exceed the largest raw output:UserWarning")
def test_grid_search_over_fit_range():
    X, y = _lagged_sweep(np.random.default_rng(8))
    # Regression-style scoring: negative RMSE of the calibrated force.
    trials = [X[0][i : i + 130] for i in range(0, 1950, 130)]
    forces = [y[0][i : i + 130] for i in range(0, 1950, 130)]

    def score(estimator, X_, y_):
        out = np.concatenate(estimator.transform(X_))[:, 0]
        return -np.sqrt(np.mean((out - np.concatenate(y_)) ** 2))

    search = GridSearchCV(
        FingerWidthCalibrator(),
        {"fit_range": [None, (0.0, 15.0)], "method": ["least_squares", "two_point"]},
        scoring=score,
        cv=3,
    )
    search.fit(trials, forces)
    assert search.best_params_["method"] == "least_squares"


def test_error_message_names_channel_for_two_point_bad_points():
    force = np.linspace(0.0, 10.0, 101)
    X = [np.column_stack([_raw(force), np.sqrt(force)])]
    with pytest.raises(ValueError, match=re.escape("channel 1 got f1 / f2")):
        FingerWidthCalibrator("two_point").fit(X, [force])


def test_frozen_calibrator_with_dtw_on_simulated_pickup_trials():
    from sklearn.model_selection import cross_val_score

    from sksew.datasets import make_pickup_trials
    from sksew.io import to_trials
    from sksew.neighbors import DTWNearestTemplate

    _, X_sweep, y_sweep = _module_sweep(0)
    cal = FingerWidthCalibrator().fit(X_sweep, y_sweep)
    force, labels = make_pickup_trials(n_per_class=10, random_state=0)
    trials = to_trials(force, names="thumb", channels=["fz"])
    pipe = make_pipeline(
        FrozenEstimator(cal), LowPassFilter(fs=100.0), DTWNearestTemplate()
    )
    assert cross_val_score(pipe, trials, labels, cv=5).mean() >= 0.9


def test_channels_calibrates_only_the_chosen_ones():
    force = np.linspace(0.0, 15.0, 301)
    raw = _raw(force)
    sweep = [np.column_stack([np.zeros_like(raw), raw, 2 * raw])]
    cal = FingerWidthCalibrator(channels=[1]).fit(sweep, [force])
    assert cal.channels_.tolist() == [1] and cal.a_.shape == (1,)
    assert_allclose(cal.a_, A, rtol=1e-6)
    trial = np.array([[3.0, 8.0, -1.0]])
    out = cal.transform([trial])[0]
    assert out[0, 0] == 3.0 and out[0, 2] == -1.0  # passed through
    assert_allclose(out[0, 1], A * (1 - np.exp(-8.0 / B)))
    assert_allclose(cal.inverse_transform([out])[0], trial)
    table = calibration_rmse(cal, sweep, [force])
    assert table["channel"].unique().tolist() == [1]


def test_channels_out_of_range_is_an_error():
    X, y = _exact_sweep()
    with pytest.raises(ValueError, match=r"indices below the trials' 1 channel"):
        FingerWidthCalibrator(channels=[3]).fit(X, y)


def test_combine_calibrators_from_per_finger_sweeps():
    from sksew.preprocessing import combine_calibrators

    force = np.linspace(0.0, 15.0, 301)
    thumb = FingerWidthCalibrator().fit([_raw(force)[:, None]], [force])
    index = FingerWidthCalibrator().fit(
        [(-5.0 * np.log1p(-force / 18.0))[:, None]], [force]
    )
    both = combine_calibrators([thumb, index])
    assert_allclose(both.a_, [A, 18.0], rtol=1e-6)
    trial = np.array([[8.0, 5.0]])
    expected = [thumb.transform([trial[:, :1]])[0], index.transform([trial[:, 1:]])[0]]
    assert_allclose(both.transform([trial])[0], np.hstack(expected))
    # One calibration for the fz of two sensors among six channels.
    fz = combine_calibrators([thumb, thumb], channels=[2, 5], n_channels=6)
    six = np.arange(6.0)[None, :]
    out = fz.transform([six])[0]
    assert_allclose(out[0, [0, 1, 3, 4]], six[0, [0, 1, 3, 4]])
    assert_allclose(out[0, [2, 5]], thumb.transform([six[:, [2, 5]].T])[0].ravel())
    with pytest.raises(ValueError, match=r"X has 2 channel\(s\), but"):
        fz.transform([trial])
    with pytest.raises(ValueError, match=r"one channel per curve \(2\)"):
        combine_calibrators([thumb, index], channels=[0])
