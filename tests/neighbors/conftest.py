"""Fixtures of the nearest-template tests."""

import pytest

from sksew.metrics import _dtw


@pytest.fixture(params=["small", "blocks", "matrix"])
def search_way(request, monkeypatch):
    """The three ways of a search, whatever the test's size (as
    ``tests/metrics/conftest.py``'s): every size on the small inputs' path
    (the full matrix pair by pair, :func:`sksew.metrics._dtw._small_search`);
    none, and no univariate 1-NN from every cost (the pruned 1-NN kernels and
    the lane kernel, in row blocks); or every univariate 1-NN from every cost
    (:func:`sksew.metrics._dtw._nearest_by_matrix`)."""
    way = request.param
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", float("inf") if way == "small" else -1)
    matrix = float("inf") if way == "matrix" else -1
    monkeypatch.setattr(_dtw, "_MATRIX_SEARCH_MAX_FRAMES", matrix)
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    return way
