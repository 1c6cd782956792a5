"""Checks shared by the DTW kernel tests, as fixtures."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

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
