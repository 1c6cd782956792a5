"""The 1-NN that times both ways on a sample of the queries (_nearest_probed)."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw
from sksew.metrics._dtw import _nearest_template


@pytest.fixture
def large(monkeypatch):
    """Searches of any size off the small inputs' path."""
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", -1)


def walks(rng, n, length, d=1):
    return [rng.normal(size=(length, d)).cumsum(axis=0) for _ in range(n)]


def search(queries, templates, window=None, exclude=None, n_jobs=1):
    radius, frac = _dtw._window_args(window, 64)
    if exclude is None:
        exclude = np.full(len(queries), -1, dtype=np.int64)
    return _nearest_template(queries, templates, radius, frac, False, exclude, n_jobs)


@pytest.mark.parametrize(
    "n_templates, length, d, n_queries, probed",
    # Above the matrix's limit (300 frames in all) and up to the probe's
    # (2048), for enough queries (256): univariate only, and not where the
    # pruned search scores its candidates in lanes (32 templates or more).
    [(20, 24, 1, 300, True), (12, 24, 1, 300, False), (20, 24, 1, 200, False)]
    + [(20, 24, 2, 300, False), (30, 70, 1, 300, False), (40, 24, 1, 300, False)],
)
def test_the_probe_takes_both_ways_where_either_may_be_faster(
    large, kernel_calls, n_templates, length, d, n_queries, probed
):
    cdist = kernel_calls("cdist_block")
    pruned = kernel_calls("nearest_template")
    lanes = kernel_calls("nearest_template_lanes")
    rng = np.random.default_rng(0)
    search(walks(rng, n_queries, length, d), walks(rng, n_templates, length, d))
    assert bool(cdist) is (probed or n_templates * length <= 300)
    assert bool(pruned or lanes) is (probed or n_templates * length > 300)
    assert bool(lanes) is (n_templates >= 32)


@pytest.mark.parametrize("window", [None, 3, 0.2])
@pytest.mark.parametrize("n_jobs", [1, 2])
def test_the_probed_search_gives_the_answers_of_either_way(
    large, monkeypatch, window, n_jobs
):
    # Ties: a duplicated template (the first wins), queries equal to a
    # template (distance 0); queries of other lengths; one query excluding
    # its template (leave-one-out).
    rng = np.random.default_rng(3)
    templates = walks(rng, 24, 20)
    templates.append(templates[5].copy())
    queries = walks(rng, 250, 20) + walks(rng, 20, 13) + walks(rng, 20, 31)
    queries[40:40] = [templates[5], templates[7]]
    exclude = np.full(len(queries), -1, dtype=np.int64)
    exclude[41] = 7
    probed = search(queries, templates, window, exclude, n_jobs)
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    pruned = search(queries, templates, window, exclude, n_jobs)
    monkeypatch.setattr(_dtw, "_MATRIX_SEARCH_MAX_FRAMES", float("inf"))
    matrix = search(queries, templates, window, exclude, n_jobs)
    for got in (pruned, matrix):
        assert_array_equal(probed[0], got[0])
        assert_array_equal(probed[1], got[1])
    assert probed[1][40] == 5 and probed[0][40] == 0.0
    assert probed[1][41] != 7


@pytest.mark.parametrize("slower", ["pruned", "matrix"])
def test_the_rest_of_the_queries_go_the_way_measured_faster(
    large, monkeypatch, kernel_calls, slower
):
    # One thread: the pruned half's kernel call is timed first (two clock
    # readings), then the matrix half's; the rest is not timed.
    step = {"pruned": [0.0, 9.0, 9.0, 10.0], "matrix": [0.0, 1.0, 1.0, 10.0]}
    readings = iter(step[slower])
    monkeypatch.setattr(_dtw, "_thread_clock", lambda: next(readings))
    cdist = kernel_calls("cdist_block")
    pruned = kernel_calls("nearest_template")
    rng = np.random.default_rng(4)
    queries, templates = walks(rng, 300, 24), walks(rng, 20, 24)
    found = search(queries, templates)
    # The probes, then one more call of the faster way's kernel.
    assert (len(cdist), len(pruned)) == ((1, 2) if slower == "matrix" else (2, 1))
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    expected = search(queries, templates)
    assert_array_equal(found[0], expected[0])
    assert_array_equal(found[1], expected[1])
