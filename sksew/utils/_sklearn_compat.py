"""The only module that imports private scikit-learn API.

Keeping these imports in one place means a scikit-learn release that moves
them breaks one file, not every estimator.
"""

from sklearn.base import _fit_context
from sklearn.utils._param_validation import (
    Interval,
    Options,
    RealNotInt,
    StrOptions,
    validate_params,
)
from sklearn.utils.validation import validate_data

__all__ = [
    "Interval",
    "IntervalNotBool",
    "Options",
    "RealNotInt",
    "StrOptions",
    "_fit_context",
    "validate_data",
    "validate_params",
]


class IntervalNotBool(Interval):
    """An `Interval` that ``True`` and ``False`` do not satisfy.

    Python counts a bool as the int 0 or 1, so ``Interval(Integral, 1, None,
    closed="left")`` admits ``True``; the public functions' counts, rates and
    tolerances reject it, as they did before they used `validate_params`.
    """

    def is_satisfied_by(self, val):
        return not isinstance(val, bool) and super().is_satisfied_by(val)
