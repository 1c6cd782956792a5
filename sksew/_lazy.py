"""Lazy public names for sksew's subpackages (PEP 562, as in SPEC 1).

A subpackage's ``__init__.py`` lists where each public name lives; the module
holding it is imported the first time the name is looked up, so ``import
sksew.io`` costs next to nothing and ``from sksew.neighbors import
DTWNearestTemplate`` imports only what that estimator needs (scikit-learn),
not pandas, SciPy's signal tools, numba or matplotlib for the other names.
The public API is unchanged: ``__all__``, ``dir()``, ``from ... import *``,
``getattr`` (Sphinx's autosummary, :func:`~sksew.utils.discovery.
all_estimators`) and pickles, which name the defining module, all work as
with eager imports. An import error of a dependency appears when the name is
first used.
"""

import importlib
import sys

__all__ = ["attach"]


def attach(package, where, *, submodules=()):
    """``__getattr__`` and ``__dir__`` of a package with lazily imported names.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    where : dict of str to list of str
        For each module (absolute name), the public names it defines.
    submodules : tuple of str, default=()
        Public submodules of the package, imported on first access as
        attributes (``sksew.utils.discovery``).

    Returns
    -------
    __getattr__, __dir__ : callable
        The module-level functions the package binds.
    __all__ : list of str
        The public names of `where`, sorted.
    """
    origin = {name: module for module, names in where.items() for name in names}
    submodules = frozenset(submodules)

    def __getattr__(name):
        if name in origin:
            value = getattr(importlib.import_module(origin[name]), name)
        elif name in submodules:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(sys.modules[package], name, value)  # later look-ups skip this
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(origin) | submodules)

    return __getattr__, __dir__, sorted(origin)
