"""Tests of LowPassFilter."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.signal import butter, sosfiltfilt
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

from sksew.datasets import make_calibration_sweep, make_pickup_trials
from sksew.io import to_trials
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter

FS = 100.0


def _sines(n_frames, *freqs, fs=FS):
    t = np.arange(n_frames) / fs
    return np.column_stack([np.sin(2 * np.pi * f * t) for f in freqs])


def _amplitude(signal, trim=100):
    """Peak amplitude away from the edge transients."""
    return np.abs(signal[trim:-trim]).max(axis=0)


def test_removes_10hz_keeps_1hz():
    trial = _sines(1000, 1.0, 10.0)
    out = LowPassFilter(cutoff=4.0, fs=FS).fit_transform([trial])[0]
    ratio = _amplitude(out) / _amplitude(trial)
    assert ratio[0] == pytest.approx(1.0, abs=0.01)
    assert ratio[1] < 0.01


def test_mixed_signal_recovers_slow_component():
    trial = _sines(1000, 1.0) + 0.5 * _sines(1000, 10.0)
    out = LowPassFilter(fs=100.0).fit_transform([trial])[0]
    assert_allclose(out[100:-100], _sines(1000, 1.0)[100:-100], atol=0.01)


def test_zero_phase_no_lag():
    trial = _sines(1000, 1.0)
    out = LowPassFilter(fs=100.0).fit_transform([trial])[0][:, 0]
    lags = np.arange(-20, 21)
    core = slice(100, 900)
    corr = [np.dot(trial[core, 0], np.roll(out, lag)[core]) for lag in lags]
    assert lags[int(np.argmax(corr))] == 0


def test_matches_scipy_sosfiltfilt():
    trial = np.random.default_rng(0).standard_normal((300, 3))
    out = LowPassFilter(cutoff=6.0, fs=120.0, order=3).fit_transform([trial])[0]
    sos = butter(3, 6.0, fs=120.0, output="sos")
    assert_allclose(out, sosfiltfilt(sos, trial, axis=0))


def test_variable_length_trials_filtered_independently(random_trials):
    trials = random_trials((40, 250, 97))
    filt = LowPassFilter(fs=100.0).fit(trials)
    together = filt.transform(trials)
    for trial, out in zip(trials, together, strict=True):
        assert_allclose(out, filt.transform([trial])[0])


def test_padded_3d_padding_untouched(random_trials):
    trials = random_trials((60, 45))
    padded = np.full((2, 60, 2), np.nan)
    padded[0], padded[1, :45] = trials
    out = LowPassFilter(fs=100.0).fit_transform(padded)
    assert out.shape == padded.shape
    assert_array_equal(np.isnan(out), np.isnan(padded))
    assert_allclose(out[1, :45], LowPassFilter(fs=100.0).fit_transform(trials)[1])


def test_univariate_2d_round_trip():
    X = np.random.default_rng(0).standard_normal((4, 50))
    out = LowPassFilter(fs=100.0).fit_transform(X)
    assert out.shape == X.shape
    assert_allclose(
        out[2], LowPassFilter(fs=100.0).fit_transform([X[2][:, None]])[0][:, 0]
    )


def test_list_of_1d_trials_round_trip():
    rng = np.random.default_rng(0)
    trials = [rng.standard_normal(30), rng.standard_normal(41)]
    out = LowPassFilter(fs=100.0).fit_transform(trials)
    assert [t.shape for t in out] == [(30,), (41,)]


def test_short_trial_raises_naming_trial_and_minimum():
    trials = [np.zeros((30, 1)), np.zeros((10, 1))]
    message = r"Trial 1 has 10 frame\(s\); .* padlen=15 needs at least 16 frames"
    with pytest.raises(ValueError, match=message):
        LowPassFilter(fs=100.0).fit_transform(trials)


def test_minimum_length_follows_order():
    # order=3: one section has no z^-2 terms, so scipy's padlen is 3 * 4 = 12.
    with pytest.raises(ValueError, match=r"needs at least 13 frames"):
        LowPassFilter(order=3, fs=100.0).fit_transform([np.zeros((12, 1))])
    LowPassFilter(order=3, fs=100.0).fit_transform([np.zeros((13, 1))])


def test_padlen_zero_filters_short_trials():
    out = LowPassFilter(padlen=0, fs=100.0).fit_transform([np.ones((3, 1))])[0]
    assert_allclose(out, np.ones((3, 1)))


def test_cutoff_above_nyquist_raises():
    message = r"cutoff must be below the Nyquist frequency fs/2=50 Hz; got cutoff=60"
    with pytest.raises(ValueError, match=message):
        LowPassFilter(cutoff=60.0, fs=100.0).fit([np.zeros((20, 1))])


def test_gaps_stay_nan_and_each_stretch_is_filtered_alone():
    rng = np.random.default_rng(0)
    trial = rng.normal(size=(80, 2))
    trial[30:35, 0] = np.nan
    out = LowPassFilter(fs=100.0).fit_transform([trial])[0]
    assert_array_equal(np.isnan(out), np.isnan(trial))
    alone = LowPassFilter(fs=100.0).fit_transform([trial[35:, :1]])[0]
    assert_allclose(out[35:, :1], alone)
    whole = LowPassFilter(fs=100.0).fit_transform([trial[:, 1:]])[0]
    assert_allclose(out[:, 1:], whole)


def test_short_stretch_between_gaps_is_padded_less_and_lone_frame_kept():
    trial = np.ones((40, 1))
    trial[10] = np.nan
    trial[[12, 14]] = np.nan  # frame 11 alone, frame 13 alone
    trial[11] = 5.0
    out = LowPassFilter(fs=100.0).fit_transform([trial])[0]
    assert out[11, 0] == 5.0
    assert_allclose(out[15:], 1.0)


def test_channel_mismatch_raises():
    filt = LowPassFilter(fs=100.0).fit([np.zeros((20, 2))])
    with pytest.raises(ValueError, match=r"X has 3 channel\(s\), but LowPassFilter"):
        filt.transform([np.zeros((20, 3))])


def test_does_not_store_sos():
    filt = LowPassFilter(fs=100.0).fit([np.zeros((20, 1))])
    assert [k for k in vars(filt) if k.endswith("_") and not k.startswith("_")] == [
        "n_channels_in_",
        "fs_",
    ]


def test_pickle_round_trip_identical_transform():
    trials = [np.random.default_rng(0).standard_normal((80, 2))]
    filt = LowPassFilter(cutoff=3.0, fs=100.0).fit(trials)
    loaded = pickle.loads(pickle.dumps(filt))
    assert_array_equal(loaded.transform(trials)[0], filt.transform(trials)[0])


def test_same_input_same_output():
    trials = [np.random.default_rng(1).standard_normal((80, 2))]
    filt = LowPassFilter(fs=100.0).fit(trials)
    assert_array_equal(filt.transform(trials)[0], filt.transform(trials)[0])


def test_does_not_modify_input():
    trial = np.random.default_rng(2).standard_normal((80, 2))
    copy = trial.copy()
    LowPassFilter(fs=100.0).fit_transform([trial])
    assert_array_equal(trial, copy)


def test_grid_search_over_cutoff():
    rng = np.random.default_rng(0)
    n = 300
    labels = np.array([0, 1] * 15)
    # Class 1 has a slow 0.5 Hz bump hidden under strong 20 Hz noise.
    trials = [
        (label * 0.5 * _sines(n, 0.5)) + 2.0 * _sines(n, 20.0) * rng.uniform(0.5, 1.5)
        for label in labels
    ]
    mean = FunctionTransformer(lambda X: np.array([[t[50:-50].max()] for t in X]))
    pipe = make_pipeline(LowPassFilter(fs=100.0), mean, LogisticRegression())
    search = GridSearchCV(pipe, {"lowpassfilter__cutoff": [2.0, 45.0]}, cv=3)
    search.fit(trials, labels)
    assert search.best_params_ == {"lowpassfilter__cutoff": 2.0}
    assert search.best_score_ == 1.0


def _calibrated_pickup_trials():
    sweep = make_calibration_sweep(0, random_state=0)
    cal = FingerWidthCalibrator().fit(
        [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    )
    force, labels = make_pickup_trials(n_per_class=6, random_state=0)
    return cal.transform(to_trials(force, names="thumb", channels=["fz"])), labels


def test_filter_on_simulated_pickup_trials_removes_high_frequencies():
    trials, _ = _calibrated_pickup_trials()
    filtered = LowPassFilter(cutoff=4.0, fs=100.0).fit_transform(trials)
    for trial, out in zip(trials, filtered, strict=True):
        freqs = np.fft.rfftfreq(trial.shape[0], 1 / 100.0)

        def high_share(signal):
            power = np.abs(np.fft.rfft(signal[:, 0] - signal[:, 0].mean())) ** 2
            return power[freqs > 8.0].sum() / power.sum()

        assert high_share(out) < 0.1 * high_share(trial)
        # The pinch itself (2-3 N, well below 4 Hz) keeps its peak.
        assert out.max() == pytest.approx(trial.max(), rel=0.05)


def test_rate_from_the_trials_and_handed_on():
    from sksew.io import Trials

    X = Trials([np.random.default_rng(0).normal(size=(80, 2))], fs=120.0)
    filt = LowPassFilter(6.0).fit(X)
    assert filt.fs_ == 120.0
    out = filt.transform(X)
    assert isinstance(out, Trials) and out.fs == 120.0
    assert_allclose(out[0], LowPassFilter(6.0, fs=120.0).fit_transform([X[0]])[0])


def test_unknown_or_disagreeing_rate_is_an_error():
    from sksew.io import Trials

    with pytest.raises(ValueError, match=r"LowPassFilter needs the sampling rate of X"):
        LowPassFilter().fit([np.zeros((20, 1))])
    with pytest.raises(ValueError, match=r"fs=100.0 was given to LowPassFilter, but X"):
        LowPassFilter(fs=100.0).fit(Trials([np.zeros((20, 1))], fs=120.0))
    filt = LowPassFilter().fit(Trials([np.zeros((20, 1))], fs=120.0))
    with pytest.raises(ValueError, match=r"X carries fs=100.0, but LowPassFilter was"):
        filt.transform(Trials([np.zeros((20, 1))], fs=100.0))
    # A plain list after fit: the fitted rate is used.
    assert filt.transform([np.zeros((20, 1))]).fs == 120.0
