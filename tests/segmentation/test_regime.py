"""RegimeSegmenter: regime HMM kernels against brute force, and the estimator."""

import copy
import itertools
import pickle
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.special import logsumexp
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils._param_validation import InvalidParameterError

from sksew.io import Trials
from sksew.metrics import boundaries_from_labels, covering_score, frame_accuracy_score
from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter
from sksew.segmentation._regime import _mutual_agreement, _transition_log_probs
from sksew.segmentation._regime_kernels import (
    forward_backward,
    viterbi_path,
    viterbi_path_min_length,
)


def _random_model(rng, n_regimes, n_unit_classes):
    emission = rng.dirichlet(np.ones(n_unit_classes), size=n_regimes)
    start = rng.dirichlet(np.ones(n_regimes))
    trans = rng.dirichlet(np.ones(n_regimes), size=n_regimes)
    return np.log(emission), np.log(start), np.log(trans)


def _brute_force(units, log_emission, log_start, log_trans):
    """Every regime path's joint log probability, enumerated."""
    n_regimes = log_start.size
    paths = np.array(list(itertools.product(range(n_regimes), repeat=units.size)))
    joint = log_start[paths[:, 0]] + log_emission[paths, units].sum(axis=1)
    joint += log_trans[paths[:, :-1], paths[:, 1:]].sum(axis=1)
    return paths, joint


@pytest.mark.kernels
@pytest.mark.parametrize(("n_regimes", "n_units"), [(1, 4), (2, 6), (3, 5)])
def test_forward_backward_matches_enumeration(n_regimes, n_units):
    rng = np.random.default_rng(n_regimes * 10 + n_units)
    model = _random_model(rng, n_regimes, 4)
    units = rng.integers(0, 4, n_units)
    post, trans, ll = forward_backward(units, *model)
    paths, joint = _brute_force(units, *model)
    assert_allclose(ll, logsumexp(joint), rtol=1e-12)
    weights = np.exp(joint - logsumexp(joint))
    expected_post = np.stack(
        [np.bincount(paths[:, m], weights, n_regimes) for m in range(n_units)]
    )
    assert_allclose(post, expected_post, atol=1e-12)
    expected_trans = np.zeros((n_regimes, n_regimes))
    for m in range(n_units - 1):
        np.add.at(expected_trans, (paths[:, m], paths[:, m + 1]), weights)
    assert_allclose(trans, expected_trans, atol=1e-12)
    path, best = viterbi_path(units, *model)
    assert_array_equal(path, paths[np.argmax(joint)])
    assert_allclose(best, joint.max(), rtol=1e-12)


def _shortest_run(path, unit_frames):
    first = np.flatnonzero(np.r_[True, path[1:] != path[:-1]])
    edges = np.r_[np.cumsum(np.r_[0, unit_frames])[first], unit_frames.sum()]
    return np.diff(edges).min()


@pytest.mark.kernels
@pytest.mark.parametrize(
    ("n_regimes", "n_units", "min_frames"),
    [(1, 5, 7), (2, 7, 0), (2, 7, 6), (3, 6, 5), (3, 6, 9), (2, 5, 100)],
)
def test_viterbi_min_length_matches_enumeration(n_regimes, n_units, min_frames):
    rng = np.random.default_rng(n_regimes * 100 + n_units * 10 + min_frames)
    model = _random_model(rng, n_regimes, 4)
    units = rng.integers(0, 4, n_units)
    unit_frames = rng.integers(1, 5, n_units)
    paths, joint = _brute_force(units, *model)
    need = min(min_frames, unit_frames.sum())
    allowed = np.array([_shortest_run(p, unit_frames) >= need for p in paths])
    path, best = viterbi_path_min_length(units, unit_frames, min_frames, *model)
    assert_allclose(best, joint[allowed].max(), rtol=1e-12)
    assert_array_equal(path, paths[allowed][np.argmax(joint[allowed])])
    assert _shortest_run(path, unit_frames) >= need
    if min_frames <= unit_frames.min():  # no constraint: the plain Viterbi path
        assert_array_equal(path, viterbi_path(units, *model)[0])


def test_transition_matrix_is_sticky_and_uniform_off_diagonal():
    trans = np.exp(_transition_log_probs(3, 0.1))
    assert_allclose(np.diag(trans), 0.9)
    assert_allclose(trans[~np.eye(3, dtype=bool)], 0.05)
    assert_allclose(_transition_log_probs(1, 0.1), [[0.0]])


def _regime_series(n_trials=1, seed=0, noise=0.02):
    """Two regimes, each a random mix of two 6-frame unit shapes."""
    rng = np.random.default_rng(seed)
    zero, pulse, ramp = np.zeros(6), np.r_[0, 1, 1, 1, 1, 0.0], np.linspace(0, 1, 6)
    X, y = [], []
    for _ in range(n_trials):
        order = rng.permutation(2)
        parts, labels = [], []
        for regime in order:
            shapes = [zero, pulse] if regime == 0 else [zero, ramp]
            picks = rng.integers(0, 2, 16)
            parts += [shapes[i] for i in picks]
            labels.append(np.full(16 * 6, regime))
        x = np.concatenate(parts)
        X.append(x + noise * rng.normal(size=x.size))
        y.append(np.concatenate(labels))
    return X, y


def _units():
    return GPHSMMSegmenter(
        3, min_length=4, max_length=8, mean_length=6, use_velocity=False
    )


def test_regimes_recovered_where_units_alone_fragment():
    X, y = _regime_series(n_trials=3)
    model = RegimeSegmenter(2, segmenter=_units(), random_state=0).fit(X)
    assert frame_accuracy_score(y, model.labels_) >= 0.95
    for truth, lab, units in zip(y, model.labels_, model.segmenter_.labels_):
        # The unit model alone switches class many times inside each regime.
        assert boundaries_from_labels(units)[0].size > 5
        # One regime change, within two units of the true one (zero units at
        # the boundary fit either regime).
        cps = boundaries_from_labels(lab)[0]
        true_cps = boundaries_from_labels(truth)[0]
        assert cps.size == 1
        assert abs(int(cps[0]) - int(true_cps[0])) <= 12
        assert covering_score(true_cps, cps, truth.size) >= 0.85
    # Zeros occur in both regimes; pulses and ramps tell them apart.
    assert model.emission_probability_.shape == (2, 3)
    assert_allclose(model.emission_probability_.sum(axis=1), 1.0)
    assert 0 < model.switch_probability_ < 0.2
    assert_allclose(model.transition_matrix_.sum(axis=1), 1.0)
    assert_allclose(model.start_probability_.sum(), 1.0)
    assert model.n_iter_ == model.log_likelihood_.size
    assert np.all(np.diff(model.log_likelihood_) >= -1e-8)  # EM never decreases


def test_predict_equals_labels_on_training_trials_and_works_on_new_ones():
    X, _ = _regime_series(n_trials=2)
    model = RegimeSegmenter(2, segmenter=_units(), random_state=0).fit(X)
    for a, b in zip(model.predict(X), model.labels_, strict=True):
        assert_array_equal(a, b)
    X_new, y_new = _regime_series(n_trials=2, seed=1)
    pred = model.predict(X_new)
    assert frame_accuracy_score(y_new, pred) >= 0.95
    assert np.isfinite(model.score(X_new))
    # Units that change regime every time are far less likely than the
    # training trials' long regimes (same number of units).
    pulse, ramp = np.r_[0, 1, 1, 1, 1, 0.0], np.linspace(0, 1, 6)
    alternating = [np.tile(np.r_[pulse, ramp], 16) for _ in X]
    assert model.score(X) > model.score(alternating) + 10.0


def test_segments_table_matches_labels():
    X, _ = _regime_series(n_trials=2)
    model = RegimeSegmenter(2, segmenter=_units(), random_state=0).fit(X)
    seg = model.segments_
    assert list(seg.columns) == ["trial", "start", "stop", "regime", "n_units"]
    assert seg["n_units"].sum() == sum(
        len(s.starts) for s in model.segmenter_._unit_segments()[0]
    )
    for trial, lab in enumerate(model.labels_):
        rows = seg[seg.trial == trial]
        rebuilt = np.repeat(rows.regime.to_numpy(), (rows.stop - rows.start).to_numpy())
        assert_array_equal(rebuilt, lab)
        assert (rows.regime.to_numpy()[1:] != rows.regime.to_numpy()[:-1]).all()


def test_deterministic_given_random_state_and_unit_seed_drawn_from_it():
    X, _ = _regime_series(n_trials=2)
    a = RegimeSegmenter(2, segmenter=_units(), random_state=3).fit(X)
    b = RegimeSegmenter(2, segmenter=_units(), random_state=3).fit(X)
    for la, lb in zip(a.labels_, b.labels_, strict=True):
        assert_array_equal(la, lb)
    assert_array_equal(a.emission_probability_, b.emission_probability_)
    assert a.segmenter_.random_state is not None
    assert _units().random_state is None  # the given segmenter is left alone


def test_fixed_switch_probability_is_kept():
    X, _ = _regime_series()
    model = RegimeSegmenter(
        2, segmenter=_units(), switch_probability=1e-3, random_state=0
    ).fit(X)
    assert model.switch_probability_ == 1e-3
    assert_allclose(np.diag(model.transition_matrix_), 1 - 1e-3)


def test_one_regime_labels_every_frame_zero():
    X, _ = _regime_series()
    model = RegimeSegmenter(1, segmenter=_units(), random_state=0).fit(X)
    assert_array_equal(model.labels_[0], 0)
    assert len(model.segments_) == 1


def test_two_dimensional_input_predicts_an_array():
    X, _ = _regime_series(n_trials=3)
    X = np.stack(X)
    model = RegimeSegmenter(2, segmenter=_units(), random_state=0).fit(X)
    assert [lab.shape for lab in model.labels_] == [X.shape[1:]] * 3
    assert model.n_features_in_ == X.shape[1]
    assert model.predict(X).shape == X.shape


def test_segmenter_must_be_a_gphsmm_segmenter():
    with pytest.raises(InvalidParameterError, match="segmenter"):
        RegimeSegmenter(segmenter="gphsmm").fit([np.zeros(30)])


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_convergence_warning_names_max_iter():
    X, _ = _regime_series()
    units = _units().fit(X)
    model = RegimeSegmenter(2, segmenter=units, max_iter=1, tol=0.0, random_state=0)
    with pytest.warns(ConvergenceWarning, match="max_iter=1"):
        model.fit(X)


def test_several_unit_models_keep_the_consensus():
    X, y = _regime_series(n_trials=2)
    model = RegimeSegmenter(2, segmenter=_units(), n_unit_models=3, random_state=0).fit(
        X
    )
    agreement = model.unit_model_agreement_
    assert agreement.shape == (3,)
    assert np.all((agreement >= -1.0) & (agreement <= 1.0))
    # The kept unit model is one of three fits with distinct seeds; refitting
    # its seed alone reproduces its unit labels.
    alone = _units().set_params(random_state=model.segmenter_.random_state).fit(X)
    for a, b in zip(alone.labels_, model.segmenter_.labels_, strict=True):
        assert_array_equal(a, b)
    assert frame_accuracy_score(y, model.labels_) >= 0.95
    single = RegimeSegmenter(2, segmenter=_units(), random_state=0).fit(X)
    assert_array_equal(single.unit_model_agreement_, [1.0])


def test_mutual_agreement_picks_the_labelling_closest_to_the_others():
    a = np.repeat([0, 1], 50)
    near = a.copy()
    near[48:52] = near[48:52][::-1]
    far = np.tile([0, 1], 50)
    agreement = _mutual_agreement([[far], [a], [near]])
    assert np.argmax(agreement) in (1, 2)
    assert agreement[0] < agreement[1]
    assert_allclose(_mutual_agreement([[a]]), [1.0])


def test_given_unit_seed_is_used_by_the_first_unit_model():
    X, _ = _regime_series()
    units = _units().set_params(random_state=7)
    model = RegimeSegmenter(2, segmenter=units, random_state=0).fit(X)
    assert model.segmenter_.random_state == 7


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_real_series_regimes_where_units_over_segment():
    """TSSB's ArrowHead (real outlines, one change point at 753 of 1506)."""
    path = Path(__file__).parents[1] / "data" / "tssb" / "ArrowHead.txt"
    x = np.loadtxt(path)
    period = 63  # its autocorrelation period (a quarter of one 251-point outline)
    units = GPHSMMSegmenter(
        2,
        min_length=period // 2,
        max_length=2 * period,
        mean_length=float(period),
        use_velocity=False,
        variance_as_std=True,
        theta=(1.0, 1.0, 0.0, 0.0),
        max_iter=50,
        n_init=4,
    )
    model = RegimeSegmenter(2, segmenter=units, n_unit_models=3, random_state=0)
    model.fit([x])
    cps = boundaries_from_labels(model.labels_[0])[0]
    unit_cps = boundaries_from_labels(model.segmenter_.labels_[0])[0]
    assert cps.size == 1
    assert abs(int(cps[0]) - 753) <= period
    assert covering_score([753], cps, x.size) >= 0.95
    assert covering_score([753], unit_cps, x.size) < 0.9


def test_unit_model_warnings_are_reported_once_at_the_caller():
    X, _ = _regime_series(n_trials=2)
    X[0] = X[0].copy()
    X[0][10:13] = np.nan
    units = _units().set_params(interpolate_gaps=True)
    model = RegimeSegmenter(2, segmenter=units, n_unit_models=3, random_state=0)
    with pytest.warns(UserWarning, match=r"Filled 3 frame\(s\)") as records:
        model.fit(X)
    gaps = [w for w in records if "Filled 3 frame(s)" in str(w.message)]
    assert len(gaps) == 1
    assert "(in 3 of 3 unit models)" in str(gaps[0].message)
    assert gaps[0].filename == __file__
    assert all(w.filename == __file__ for w in records)


def test_predict_warnings_point_at_the_caller():
    X, _ = _regime_series()
    model = RegimeSegmenter(
        2, segmenter=_units().set_params(interpolate_gaps=True), random_state=0
    ).fit(X)
    X_gap = [X[0].copy()]
    X_gap[0][5] = np.nan
    # A fitted model warns once about gaps (not at every call of a model
    # selection loop): each method is tried on its own copy.
    for name in ("predict", "score"):
        method = getattr(copy.deepcopy(model), name)
        with pytest.warns(UserWarning, match="Filled 1 frame") as records:
            method(X_gap)
        assert [w.filename for w in records] == [__file__]


def _step_trials():
    """A level change at frame 102 and 114, inside 12-frame units."""
    rng = np.random.default_rng(0)
    return [
        np.r_[np.zeros(change), np.ones(240 - change)] + 0.1 * rng.normal(size=240)
        for change in (102, 114)
    ]


def _fixed_units():
    return GPHSMMSegmenter(
        2, min_length=12, max_length=12, mean_length=12, use_velocity=False
    )


def test_regime_boundaries_move_from_the_unit_boundary_to_the_change():
    X = _step_trials()
    model = RegimeSegmenter(2, segmenter=_fixed_units(), random_state=0).fit(X)
    assert model.boundary_window_ == model.segmenter_.max_length_ == 12
    assert [boundaries_from_labels(lab)[0].tolist() for lab in model.labels_] == [
        [102],
        [114],
    ]
    for a, b in zip(model.predict(X), model.labels_, strict=True):
        assert_array_equal(a, b)
    seg = model.segments_
    assert seg.start.tolist() == [0, 102, 0, 114]
    assert seg.n_units.tolist() == [9, 11, 9, 11]  # the units are unchanged


def test_regime_boundaries_are_placed_on_the_positions_not_the_velocities():
    # A level change at frames 102 and 114; the second activity's fast
    # oscillation (a change of the velocities, not of the level) starts a
    # unit later. The refinement splits the positions: with the velocities
    # in its cost the first boundary moved 6 frames towards the oscillation.
    rng = np.random.default_rng(0)
    t = np.arange(240)
    X = []
    for change in (102, 114):
        x = np.where(t < change, 0.0, 1.0)
        x = x + np.where(t >= change + 12, 0.3 * np.sin(2 * np.pi * t / 3), 0.0)
        X.append(x + 0.05 * rng.normal(size=240))
    units = _fixed_units().set_params(use_velocity=True)
    model = RegimeSegmenter(2, segmenter=units, random_state=0).fit(X)
    assert [boundaries_from_labels(lab)[0].tolist() for lab in model.labels_] == [
        [102],
        [114],
    ]


def test_default_unit_model_takes_durations_from_the_trials_rate():
    X = _step_trials()
    rated = RegimeSegmenter(2, random_state=0).fit(Trials(X, fs=10.0))
    units = rated.segmenter_
    assert (units.min_length_, units.max_length_, units.mean_length_) == (4, 25, 12)
    assert not units.split_classes
    plain = RegimeSegmenter(2, random_state=0).fit(X)
    assert (plain.segmenter_.min_length_, plain.segmenter_.max_length_) == (3, 20)
    assert RegimeSegmenter().get_params()["segmenter"] is None


def test_zero_boundary_window_keeps_the_unit_boundaries():
    X = _step_trials()
    model = RegimeSegmenter(
        2, segmenter=_fixed_units(), boundary_window=0, random_state=0
    ).fit(X)
    assert model.boundary_window_ == 0
    # Every regime change is a unit boundary (a multiple of 12 frames here).
    for lab, (starts, _, _) in zip(
        model.labels_, model.segmenter_._unit_segments()[0], strict=True
    ):
        assert set(boundaries_from_labels(lab)[0]) <= set(starts)
        assert boundaries_from_labels(lab)[0].size == 1


def test_boundary_window_as_a_duration_and_pickling():
    X = _step_trials()
    units = _fixed_units().set_params(fs=60.0)
    model = RegimeSegmenter(
        2, segmenter=units, boundary_window="0.1s", random_state=0
    ).fit(X)
    assert model.boundary_window_ == 6
    restored = pickle.loads(pickle.dumps(model))
    for a, b in zip(restored.predict(X), model.labels_, strict=True):
        assert_array_equal(a, b)
    # 6 frames cannot reach frame 114 from the unit boundary at 108 or 120,
    # nor 102 from 96 or 108: the boundaries stay 6 frames short or on it.
    for lab, change in zip(model.labels_, (102, 114)):
        assert abs(int(boundaries_from_labels(lab)[0][0]) - change) <= 6


def _flicker_trials(seed=0):
    """Two regimes (16 units each); two ramps, regime 1's shape, inside regime 0."""
    rng = np.random.default_rng(seed)
    zero, pulse, ramp = np.zeros(6), np.r_[0, 1, 1, 1, 1, 0.0], np.linspace(0, 1, 6)
    X = []
    for _ in range(2):
        first = [[zero, pulse][i] for i in rng.integers(0, 2, 16)]
        first[7:9] = [ramp, ramp]
        second = [[zero, ramp][i] for i in rng.integers(0, 2, 16)]
        x = np.concatenate(first + second)
        X.append(x + 0.02 * rng.normal(size=x.size))
    return X


def _shortest_runs(labels):
    return [
        np.diff(np.r_[0, boundaries_from_labels(lab)[0], lab.size]).min()
        for lab in labels
    ]


def test_min_regime_length_removes_short_runs():
    X = _flicker_trials()
    free = RegimeSegmenter(
        2, segmenter=_units(), min_regime_length=0, random_state=0
    ).fit(X)
    # The two ramps, and units like them, make short runs of regime 1.
    assert min(_shortest_runs(free.labels_)) <= 18
    model = RegimeSegmenter(
        2, segmenter=_units(), min_regime_length=30, random_state=0
    ).fit(X)
    assert model.min_regime_length_ == 30
    assert min(_shortest_runs(model.labels_)) >= 30
    for lab in model.labels_:
        change = boundaries_from_labels(lab)[0]
        assert change.size == 1 and abs(int(change[0]) - 96) <= 12
    for a, b in zip(model.predict(X), model.labels_, strict=True):
        assert_array_equal(a, b)
    # The fit is that of the unconstrained model: only the decoding differs.
    assert_allclose(model.emission_probability_, free.emission_probability_)
    assert model.score(X) == free.score(X)


def test_min_regime_length_as_a_duration_and_longer_than_a_trial():
    X = _flicker_trials()
    units = _units().set_params(fs=60.0)
    model = RegimeSegmenter(
        2, segmenter=units, min_regime_length="0.5s", random_state=0
    ).fit(X)
    assert model.min_regime_length_ == 30
    auto = model.set_params(min_regime_length="auto").fit(X)
    assert auto.min_regime_length_ == 3 * auto.segmenter_.mean_length_ == 18
    assert min(_shortest_runs(auto.labels_)) >= 18
    whole = model.set_params(min_regime_length="10s").fit(X)
    assert whole.min_regime_length_ == 600
    for lab in whole.labels_ + whole.predict([X[0][:50], X[1][:70]]):
        assert np.unique(lab).size == 1  # a trial shorter than that is one run


def test_durations_without_a_rate_name_the_unit_model():
    X = _flicker_trials()
    for name in ("min_regime_length", "boundary_window"):
        model = RegimeSegmenter(2, segmenter=_units(), **{name: "0.5s"})
        with pytest.raises(ValueError, match=r"fs= \(in Hz\) to the unit model"):
            model.fit(X)


def test_model_pickled_before_min_regime_length_decodes_freely():
    X = _flicker_trials()
    model = RegimeSegmenter(
        2, segmenter=_units(), min_regime_length=0, random_state=0
    ).fit(X)
    old = copy.copy(model)
    del old.min_regime_length, old.min_regime_length_  # as pickled before
    restored = pickle.loads(pickle.dumps(old))
    assert restored.get_params()["min_regime_length"] == 0
    for a, b in zip(restored.predict(X), model.labels_, strict=True):
        assert_array_equal(a, b)
