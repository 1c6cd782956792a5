"""Warnings that point at the user's line, wherever they are raised inside sksew."""

import functools
import importlib.util
import inspect
import os
import warnings

__all__ = ["find_stack_level", "warn"]


@functools.cache
def _library_dirs():
    """Directories of sksew, scikit-learn and joblib (not tests), without import."""
    dirs = []
    for name in ("sksew", "sklearn", "joblib"):
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin is not None:
            dirs.append(os.path.dirname(spec.origin) + os.sep)
    tests = tuple(os.path.join(d, "tests") + os.sep for d in dirs)
    return tuple(dirs), tests


def _is_library(filename):
    dirs, tests = _library_dirs()
    return filename.startswith(dirs) and not filename.startswith(tests)


def find_stack_level():
    """Return the ``stacklevel`` of the first frame outside sksew, scikit-learn, joblib.

    A warning issued with it from the calling function points at the user's
    own line, e.g. the ``pipeline.fit(X)`` that reached an sksew estimator
    through scikit-learn's ``Pipeline``, however many library frames lie in
    between (pandas' ``find_stack_level`` does the same for pandas).

    Returns
    -------
    stacklevel : int
        The ``stacklevel`` for :func:`warnings.warn` called in the caller's frame.

    Examples
    --------
    >>> from sksew.utils._warnings import find_stack_level
    >>> find_stack_level()  # called from user code: the caller's own line
    1
    """
    frame = inspect.currentframe().f_back
    level = 1
    try:
        while frame is not None and _is_library(frame.f_code.co_filename):
            frame = frame.f_back
            level += 1
    finally:
        del frame
    return level


def warn(message, category=UserWarning):
    """Issue a warning at the user's line (see :func:`find_stack_level`).

    Parameters
    ----------
    message : str
        The warning's text.
    category : type, default=UserWarning
        The warning's class.

    Examples
    --------
    >>> import warnings
    >>> from sksew.utils._warnings import warn
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warn("3 frames filled")
    >>> str(caught[0].message)
    '3 frames filled'
    """
    warnings.warn(message, category, stacklevel=find_stack_level())


def reset_warned(estimator):
    """Forget which once-only warnings a fitted estimator has issued (call in fit).

    Parameters
    ----------
    estimator : estimator instance
        The estimator being fitted.

    Examples
    --------
    >>> from sklearn.base import BaseEstimator
    >>> from sksew.utils._warnings import reset_warned
    >>> est = BaseEstimator()
    >>> reset_warned(est)
    >>> est._warned
    set()
    """
    estimator._warned = set()


def warn_once(estimator, key, message, category=UserWarning):
    """Warn at the user's line unless this fitted estimator already warned `key`.

    Model selection fits and scores one clone many times; a recoverable
    oddity of the data (gaps filled, short trials) is said once per fitted
    estimator, not at every call. The record is a set made by
    :func:`reset_warned` in ``fit``, so ``transform`` and ``predict`` change no
    attribute.

    Parameters
    ----------
    estimator : estimator instance
        The fitted estimator.
    key : str
        What the warning is about; one warning per key.
    message : str
        The warning's text.
    category : type, default=UserWarning
        The warning's class.

    Examples
    --------
    >>> import warnings
    >>> from sklearn.base import BaseEstimator
    >>> from sksew.utils._warnings import reset_warned, warn_once
    >>> est = BaseEstimator()
    >>> reset_warned(est)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     for _ in range(3):
    ...         warn_once(est, "gaps", "filled 3 frames")
    >>> len(caught)
    1
    """
    warned = getattr(estimator, "_warned", None)
    if warned is None:
        warned = estimator._warned = set()
    if key in warned:
        return
    warned.add(key)
    warnings.warn(message, category, stacklevel=find_stack_level())
