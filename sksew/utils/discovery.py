"""Discovery of sksew's public estimators, for the common tests."""

import importlib
import inspect
import pkgutil

from sklearn.base import BaseEstimator

__all__ = ["all_estimators"]

_PUBLIC_SUBPACKAGES = ("io", "preprocessing", "segmentation", "neighbors", "metrics")


def all_estimators():
    """List the public estimators of sksew.

    Every public subpackage that exists is imported; an import error is raised,
    never hidden, so a broken subpackage cannot drop out of the common tests.

    Returns
    -------
    estimators : list of tuple of (str, type)
        ``(name, class)`` pairs sorted by name, each class a subclass of
        :class:`sklearn.base.BaseEstimator` exported in a subpackage's
        ``__all__``.

    Examples
    --------
    >>> from sksew.utils.discovery import all_estimators
    >>> names = [name for name, _ in all_estimators()]
    >>> names == sorted(names)
    True
    """
    import sksew

    found = {}
    present = {info.name for info in pkgutil.iter_modules(sksew.__path__)}
    for sub in _PUBLIC_SUBPACKAGES:
        if sub not in present:
            continue
        module = importlib.import_module(f"sksew.{sub}")
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if (
                inspect.isclass(obj)
                and issubclass(obj, BaseEstimator)
                and not inspect.isabstract(obj)
                and not name.startswith("_")
            ):
                found[name] = obj
    return sorted(found.items())
