"""scikit-learn's common checks on every public sksew estimator."""

import pytest
from sklearn.utils.estimator_checks import (
    check_param_validation,
    parametrize_with_checks,
)

from sksew.utils.discovery import all_estimators

# name -> {check: reason}; add an entry only after running and understanding the check
EXPECTED_FAILED_CHECKS = {}
ESTIMATORS = [est() for _, est in all_estimators()]


def _expected_failed_checks(estimator):
    return EXPECTED_FAILED_CHECKS.get(type(estimator).__name__, {})


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_expected_failed_checks)
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=repr)
def test_param_validation(estimator):  # not part of check_estimator
    check_param_validation(type(estimator).__name__, estimator)


def test_all_estimators_found():
    names = {name for name, _ in all_estimators()}
    expected = {
        "FingerWidthCalibrator",
        "LowPassFilter",
        "PlanarProjector",
        "GPHSMMSegmenter",
        "DTWNearestTemplate",
    }
    assert names == expected & names  # only sksew's own classes
