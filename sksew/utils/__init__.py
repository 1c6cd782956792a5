"""Utilities shared by sksew estimators."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): the private helpers
# (sksew.utils._trials, ...) import without scikit-learn's estimator checks.
__getattr__, __dir__, __all__ = attach(
    __name__, {"sksew.utils.discovery": ["all_estimators"]}, submodules=("discovery",)
)
