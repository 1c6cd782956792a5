"""Small searches and matrices (the full recursion pair by pair), against the
pruned and lane kernels, bitwise."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw
from sksew.metrics import _dtw_kernels as K
from sksew.metrics._dtw import _cdist_distances, _nearest_template, _small_search
from sksew.utils._trials import pack_trials


def with_ties(rng, n, lengths, d):
    """Random walks, near copies of the first ones and exact copies."""
    walks = [
        rng.normal(size=(int(m), d)).cumsum(axis=0)
        for m in rng.integers(*lengths, n - 4)
    ]
    near = [walks[0] + 1e-9, walks[1] * (1 + 1e-12)]
    return walks + near + [walks[2].copy(), walks[0].copy()]


def both_ways(monkeypatch, func):
    """``func()`` on the small inputs' path and on the blocks' path."""
    out = []
    for small in (float("inf"), -1):
        monkeypatch.setattr(_dtw, "_SMALL_CELLS", small)
        out.append(func())
    return out


@pytest.mark.parametrize("independent", [False, True])
@pytest.mark.parametrize(
    "radius, frac", [(-1, 0.0), (0, 0.0), (3, 0.0), (-1, 0.2), (-1, 1.0)]
)
def test_small_nearest_equals_pruned_bitwise(monkeypatch, radius, frac, independent):
    # Ragged queries and templates with exact and near ties, queries equal
    # to templates; then each template against the others (exclusion).
    rng = np.random.default_rng(0)
    templates = with_ties(rng, 14, (6, 30), 2)
    queries = with_ties(rng, 9, (6, 30), 2) + [templates[2], templates[5]]
    for qs, exclude in (
        (queries, np.full(len(queries), -1, dtype=np.int64)),
        (templates, np.arange(len(templates), dtype=np.int64)),
    ):
        (d_s, i_s), (d_p, i_p) = both_ways(
            monkeypatch,
            lambda qs=qs, ex=exclude: _nearest_template(
                qs, templates, radius, frac, independent, ex, 1
            ),
        )
        assert_array_equal(i_s, i_p)
        assert_array_equal(d_s, d_p)
    # The last template, a copy of the first, excluding itself: the first.
    assert i_s[-1] == 0 and d_s[-1] == 0.0


def test_small_nearest_every_template_excluded():
    # One template, excluded by its own query: index -1, distance inf, as
    # in the pruned search.
    t = [np.arange(5.0)[:, None]]
    d, i = _nearest_template(t, t, -1, 0.0, False, np.zeros(1, dtype=np.int64), 1)
    assert i.tolist() == [-1] and d.tolist() == [np.inf]


@pytest.mark.parametrize("symmetric", [False, True])
@pytest.mark.parametrize("independent", [False, True])
def test_small_cdist_equals_lanes_bitwise(monkeypatch, symmetric, independent):
    rng = np.random.default_rng(1)
    xs = with_ties(rng, K.LANES + 3, (2, 25), 3)
    ys = None if symmetric else with_ties(rng, 7, (2, 25), 3)
    small, lanes = both_ways(
        monkeypatch, lambda: _cdist_distances(xs, ys, 2, 0.0, independent, 1)
    )
    assert_array_equal(small, lanes)


@pytest.mark.parametrize("n_queries, small", [(3, True), (200, False)])
def test_the_search_is_small_by_its_number_of_cells(kernel_calls, n_queries, small):
    calls = kernel_calls("nearest_template")
    rng = np.random.default_rng(2)
    templates = [rng.normal(size=(40, 2)) for _ in range(40)]
    queries = [rng.normal(size=(40, 2)) for _ in range(n_queries)]
    _, qo = pack_trials(queries)
    _, to = pack_trials(templates)
    assert _small_search(qo[-1] - qo[0], to[-1] - to[0]) is small
    exclude = np.full(n_queries, -1, dtype=np.int64)
    _nearest_template(queries, templates, -1, 0.0, False, exclude, 1)
    assert bool(calls) is not small
