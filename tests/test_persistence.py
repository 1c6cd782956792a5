"""Fitted estimators survive pickle and skops round trips unchanged."""

import pickle

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.datasets import make_calibration_sweep
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter


def _trials(n_channels, seed=0):
    rng = np.random.default_rng(seed)
    return [
        np.cumsum(rng.normal(size=(n, n_channels)), axis=0) for n in (60, 75, 90, 66)
    ]


def _fitted_cases():
    sweep = make_calibration_sweep(0, random_state=0)
    raw, force = [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    labels = np.array(["a", "b", "a", "b"])
    return [
        (FingerWidthCalibrator().fit(raw, force), "transform", raw),
        (LowPassFilter(4.0, fs=100.0).fit(_trials(2)), "transform", _trials(2, 1)),
        (PlanarProjector("fit").fit(_trials(6)), "transform", _trials(6, 1)),
        (
            GPHSMMSegmenter(
                2, min_length=5, max_length=15, max_iter=3, n_init=1, random_state=0
            ).fit(_trials(2)),
            "predict",
            _trials(2, 1),
        ),
        (
            RegimeSegmenter(
                2,
                segmenter=GPHSMMSegmenter(
                    3, min_length=4, max_length=12, max_iter=3, n_init=1
                ),
                random_state=0,
            ).fit(_trials(2)),
            "predict",
            _trials(2, 1),
        ),
        (DTWNearestTemplate().fit(_trials(1), labels), "predict", _trials(1, 1)),
    ]


def _assert_same_output(a, b):
    if isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_array_equal(x, y)
    else:
        assert_array_equal(a, b)


CASES = _fitted_cases()
IDS = [type(est).__name__ for est, _, _ in CASES]


@pytest.mark.parametrize(("estimator", "method", "X"), CASES, ids=IDS)
def test_pickle_round_trip_gives_same_output(estimator, method, X):
    loaded = pickle.loads(pickle.dumps(estimator))
    _assert_same_output(getattr(estimator, method)(X), getattr(loaded, method)(X))


@pytest.mark.parametrize(("estimator", "method", "X"), CASES, ids=IDS)
def test_skops_round_trip_gives_same_output(estimator, method, X, tmp_path):
    pytest.importorskip("skops.io", reason="skops is in the test extra")
    from sksew.io import load_model, save_model

    # load_model trusts sksew's public estimators by name and refuses any other
    # type; never pass a file's own get_untrusted_types() back as `trusted`.
    loaded = load_model(save_model(estimator, tmp_path / "model.skops"))
    _assert_same_output(getattr(estimator, method)(X), getattr(loaded, method)(X))
