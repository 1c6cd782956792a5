"""Checks shared by the DTW kernel tests, as fixtures."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw
from sksew.metrics import _dtw_kernels as K
from sksew.metrics._dtw import _cdist_block, _nearest_block, _template_arrays


def _assert_nearest_is_row_min(qv, qo, tv, to, radius, independent, pairs=False):
    """The pruned 1-NN kernel gives each row's minimum of the full matrix
    (the first of equal ones), without a band fraction or exclusions;
    ``pairs``: scoring its candidates two at a time."""
    n = len(qo) - 1
    full = _cdist_block(qv, qo, tv, to, radius, 0.0, independent, 0, n, False)
    exclude = np.full(n, -1, dtype=np.int64)
    shared = _template_arrays(tv, to)
    idx, cost = _nearest_block(
        qv, qo, tv, to, shared, radius, 0.0, independent, exclude, 0, n,
        pairs=pairs,
    )  # fmt: skip
    assert_array_equal(idx, np.sqrt(full).argmin(axis=1))
    assert_array_equal(cost, full.min(axis=1))


@pytest.fixture
def assert_nearest_is_row_min():
    """:func:`_assert_nearest_is_row_min`, for the kernel tests."""
    return _assert_nearest_is_row_min


@pytest.fixture(params=["small", "blocks", "matrix"])
def search_way(request, monkeypatch):
    """The ways of a search or a matrix through the public functions.

    ``"small"``: every size takes the small inputs' path (the full matrix
    pair by pair, :func:`sksew.metrics._dtw._small_search`); ``"blocks"``:
    none does (the pruned 1-NN kernels, the lane kernel, in row blocks and
    threads), whatever the test's size, nor a univariate 1-NN from every
    cost; ``"matrix"``: not the small path, and every univariate 1-NN from
    every cost (:func:`sksew.metrics._dtw._nearest_by_matrix`).
    """
    way = request.param
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", float("inf") if way == "small" else -1)
    matrix = float("inf") if way == "matrix" else -1
    monkeypatch.setattr(_dtw, "_MATRIX_SEARCH_MAX_FRAMES", matrix)
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    return way


@pytest.fixture
def kernel_calls(monkeypatch):
    """``kernel_calls(name)``: a list that grows by one at every call of the
    kernel ``_dtw_kernels.<name>`` (which still runs), for the tests of which
    kernel a search takes."""

    def watch(name):
        calls = []
        kernel = getattr(K, name)

        def counted(*args):
            calls.append(1)
            return kernel(*args)

        monkeypatch.setattr(K, name, counted)
        return calls

    return watch
