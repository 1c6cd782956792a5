"""Fixtures of the nearest-template tests."""

import pytest

from sksew.metrics import _dtw


@pytest.fixture(params=["small", "blocks"])
def search_way(request, monkeypatch):
    """Both ways of a search: every size on the small inputs' path (the full
    matrix pair by pair, :func:`sksew.metrics._dtw._small_search`), or none
    (the pruned 1-NN kernels and the lane kernel, in row blocks), whatever
    the test's size (as ``tests/metrics/conftest.py``'s)."""
    small = float("inf") if request.param == "small" else -1
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", small)
    return request.param
