"""The only module that imports private scikit-learn API.

Keeping these imports in one place means a scikit-learn release that moves
them breaks one file, not every estimator.
"""

from sklearn.base import _fit_context
from sklearn.utils._param_validation import Interval, RealNotInt, StrOptions
from sklearn.utils.validation import validate_data

__all__ = ["Interval", "RealNotInt", "StrOptions", "_fit_context", "validate_data"]
