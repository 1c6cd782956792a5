"""scikit-learn's common checks on every public sksew estimator."""

import pytest
from sklearn.utils.estimator_checks import (
    check_param_validation,
    check_parameters_default_constructible,
    parametrize_with_checks,
)

from sksew.preprocessing import LowPassFilter
from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter
from sksew.utils.discovery import all_estimators

# Constructor arguments under which the checks run (scikit-learn's and
# imbalanced-learn's INIT_PARAMS); estimators not listed run with defaults.
INIT_PARAMS = {
    # The checks' 2-D data are univariate trials of 1-10 frames with no rate:
    # the default padlen=15 needs 16 frames per trial (test_filter.py tests that
    # error), and the cut-off in Hz needs a rate.
    LowPassFilter: dict(padlen=0, fs=100.0),
    # Fewer sweeps and restarts keep the checks fast; two restarts keep the
    # choice among restarts under the checks. min_length=1: a 2-D array whose
    # rows are all shorter than min_length is refused as a likely bare trial
    # (test_gphsmm_rates.py tests that error), and the checks send 2 columns.
    GPHSMMSegmenter: dict(min_length=1, max_iter=3, n_init=2),
    RegimeSegmenter: dict(
        segmenter=GPHSMMSegmenter(min_length=1, max_iter=3, n_init=1),
        n_init=2,
        max_iter=10,
    ),
}


def _construct(estimator_class):
    return estimator_class(**INIT_PARAMS.get(estimator_class, {}))


# name -> {check: reason}; add an entry only after running and understanding the check
_CALIBRATOR_RANDOM_DATA = (
    "the check's random X with class-label y does not follow the saturating curve "
    "F = a(1 - exp(-x/b)) (force not increasing with raw output, no saturation, or "
    "constant force), so fit raises its documented ValueError"
)
_PROJECTOR_TRIPLES = (
    "2-D check data are univariate trials (1 channel); PlanarProjector needs x, y, "
    "z triples and raises; tests/preprocessing/test_projection.py covers these "
    "behaviours on 3-D marker trials"
)
_PER_FRAME_LABELS = (
    "labels are per frame of each trial (labels_ is a list of 1-D arrays, "
    "one per row of X), not one label per row"
)
EXPECTED_FAILED_CHECKS = {
    "GPHSMMSegmenter": {"check_clustering": _PER_FRAME_LABELS},
    "RegimeSegmenter": {"check_clustering": _PER_FRAME_LABELS},
    "FingerWidthCalibrator": dict.fromkeys(
        [
            "check_estimators_dtypes",
            "check_estimators_fit_returns_self",
            "check_estimators_nan_inf",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit_check_is_fitted",
            "check_fit_score_takes_y",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
            "check_transformer_data_not_an_array",
            "check_transformer_general",
            "check_transformer_preserve_dtypes",
        ],
        _CALIBRATOR_RANDOM_DATA,
    ),
    "PlanarProjector": dict.fromkeys(
        [
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_dtype_object",
            "check_estimators_dtypes",
            "check_estimators_fit_returns_self",
            "check_estimators_overwrite_params",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_1feature",
            "check_fit2d_1sample",
            "check_fit2d_predict1d",
            "check_fit_check_is_fitted",
            "check_fit_idempotent",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_n_features_in",
            "check_n_features_in_after_fitting",
            "check_pipeline_consistency",
            "check_positive_only_tag_during_fit",
            "check_readonly_memmap_input",
            "check_transformer_data_not_an_array",
            "check_transformer_general",
            "check_transformer_preserve_dtypes",
        ],
        _PROJECTOR_TRIPLES,
    ),
}
ESTIMATORS = [_construct(est) for _, est in all_estimators()]
DEFAULT_ESTIMATORS = [est() for _, est in all_estimators()]


def _expected_failed_checks(estimator):
    return EXPECTED_FAILED_CHECKS.get(type(estimator).__name__, {})


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_expected_failed_checks)
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", DEFAULT_ESTIMATORS, ids=repr)
def test_param_validation(estimator):  # not part of check_estimator
    check_param_validation(type(estimator).__name__, estimator)


@pytest.mark.parametrize("estimator", DEFAULT_ESTIMATORS, ids=repr)
def test_default_construction_is_valid(estimator):
    # The checks above run on INIT_PARAMS; the defaults must be valid too.
    check_parameters_default_constructible(type(estimator).__name__, estimator)


def test_all_estimators_found():
    names = {name for name, _ in all_estimators()}
    expected = {
        "FingerWidthCalibrator",
        "GapFiller",
        "LowPassFilter",
        "PlanarProjector",
        "GPHSMMSegmenter",
        "RegimeSegmenter",
        "DTWNearestTemplate",
    }
    assert names == expected
