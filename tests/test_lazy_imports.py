"""Subpackages import their public names lazily, with the API unchanged."""

import importlib
import subprocess
import sys

import pytest

SUBPACKAGES = (
    "sksew.datasets",
    "sksew.io",
    "sksew.metrics",
    "sksew.neighbors",
    "sksew.plotting",
    "sksew.preprocessing",
    "sksew.segmentation",
    "sksew.utils",
)


def _imported_after(code):
    """Top-level packages in sys.modules after ``code``, in a fresh interpreter."""
    tops = "sorted({m.split('.')[0] for m in sys.modules})"
    probe = f"import sys\n{code}\nprint(' '.join({tops}))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    )
    return set(out.stdout.split())


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_public_names_resolve_and_are_listed(name):
    package = importlib.import_module(name)
    for public in package.__all__:
        obj = getattr(package, public)
        assert obj is getattr(importlib.import_module(name), public)
    assert set(package.__all__) <= set(dir(package))
    namespace = {}
    exec(f"from {name} import *", namespace)
    assert set(package.__all__) <= set(namespace)


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_unknown_name_is_an_attribute_error(name):
    package = importlib.import_module(name)
    with pytest.raises(
        AttributeError, match=f"module '{name}' has no attribute 'nope'"
    ):
        package.nope  # noqa: B018


def test_importing_subpackages_imports_no_heavy_dependency():
    code = "\n".join(f"import {name}" for name in SUBPACKAGES)
    heavy = {"sklearn", "scipy", "pandas", "numba", "matplotlib", "joblib"}
    assert _imported_after(code) & heavy == set()


def test_gphsmm_and_scores_import_without_numba():
    # numba comes with the first kernel call, not with the estimator
    code = (
        "from sksew.segmentation import GPHSMMSegmenter\n"
        "from sksew.metrics import frame_accuracy_score"
    )
    assert "numba" not in _imported_after(code)


def test_utils_discovery_is_an_attribute():
    import sksew.utils

    assert sksew.utils.discovery.all_estimators is sksew.utils.all_estimators
