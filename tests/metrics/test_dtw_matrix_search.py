"""The 1-NN of a few short univariate templates from every cost, queries in lanes,
and the 1-NN that times it against the pruned search on a sample (_nearest_probed)."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw, dtw
from sksew.metrics._dtw import _nearest_template
from sksew.neighbors import DTWNearestTemplate


@pytest.fixture
def large(monkeypatch):
    """Searches of any size off the small inputs' path."""
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", -1)


def walks(rng, n, length, d=1):
    return [rng.normal(size=(length, d)).cumsum(axis=0) for _ in range(n)]


@pytest.mark.parametrize(
    "n_templates, length, d, matrix",
    # 25-frame templates up to the limit (12 x 25 = 300 frames), and one more.
    [(3, 24, 1, True), ("limit", 25, 1, True), ("over", 25, 1, False)]
    + [(3, 24, 2, False)],
)
def test_the_search_takes_every_cost_for_few_short_univariate_templates(
    large, kernel_calls, n_templates, length, d, matrix
):
    if isinstance(n_templates, str):
        over = n_templates == "over"
        n_templates = _dtw._MATRIX_SEARCH_MAX_FRAMES // length + over
    cdist = kernel_calls("cdist_block")
    pruned = kernel_calls("nearest_template")
    rng = np.random.default_rng(0)
    templates = walks(rng, n_templates, length, d)
    queries = walks(rng, 40, length, d)
    exclude = np.full(len(queries), -1, dtype=np.int64)
    _nearest_template(queries, templates, -1, 0.0, False, exclude, 1)
    assert bool(cdist) is matrix and bool(pruned) is not matrix


@pytest.mark.parametrize("window", [None, 3, 0.2])
@pytest.mark.parametrize("n_jobs", [1, 2])
def test_matrix_search_equals_dtw_pair_by_pair(large, window, n_jobs):
    # Ties: a duplicated template (the first wins) and queries equal to a
    # template (distance 0); queries of other lengths than the templates.
    rng = np.random.default_rng(1)
    templates = walks(rng, 4, 20)
    templates.append(templates[1].copy())
    queries = walks(rng, 30, 20) + walks(rng, 5, 13) + walks(rng, 5, 31)
    queries += [templates[1], templates[3]]
    clf = DTWNearestTemplate(window=window, n_jobs=n_jobs).fit(
        templates, [0, 1, 2, 3, 4]
    )
    dist, idx = clf.kneighbors(queries, n_neighbors=1)
    full = np.array([[dtw(q, t, window=window) for t in templates] for q in queries])
    assert_array_equal(idx[:, 0], full.argmin(axis=1))
    assert_array_equal(dist[:, 0], full.min(axis=1))
    assert not np.isin(idx, [4]).any()  # the duplicate of template 1
    assert idx[-2, 0] == 1 and dist[-2, 0] == 0.0


def test_matrix_search_excludes_each_template_from_itself(large):
    rng = np.random.default_rng(2)
    templates = walks(rng, 5, 24)
    templates.append(templates[2].copy())
    clf = DTWNearestTemplate().fit(templates, [0, 1, 0, 1, 0, 1])
    dist, idx = clf.kneighbors(n_neighbors=1)
    full = np.array([[dtw(a, b) for b in templates] for a in templates])
    np.fill_diagonal(full, np.inf)
    assert_array_equal(idx[:, 0], full.argmin(axis=1))
    assert_array_equal(dist[:, 0], full.min(axis=1))
    assert idx[2, 0] == 5 and idx[5, 0] == 2 and dist[2, 0] == 0.0


def test_matrix_search_of_one_template_excluded_is_none(large):
    template = np.arange(6.0)[:, None]
    exclude = np.zeros(1, dtype=np.int64)
    dist, idx = _nearest_template([template], [template], -1, 0.0, False, exclude, 1)
    assert idx[0] == -1 and dist[0] == np.inf


def test_matrix_search_overflowing_costs_are_exact(large):
    # Values beyond 1e154 overflow the squares: rescaled exactly, as the
    # pruned search does (DTW is homogeneous, a power of two exact).
    rng = np.random.default_rng(3)
    templates = walks(rng, 3, 16)
    queries = walks(rng, 12, 16)
    scale = 2.0**600
    exclude = np.full(len(queries), -1, dtype=np.int64)
    d1, i1 = _nearest_template(queries, templates, -1, 0.0, False, exclude, 1)
    d2, i2 = _nearest_template(
        [q * scale for q in queries], [t * scale for t in templates], -1, 0.0, False,
        exclude, 1,
    )  # fmt: skip
    assert_array_equal(i2, i1)
    assert_array_equal(d2, d1 * scale)


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_matrix_search_blocks_are_lane_kernel_calls_whatever_their_size(
    kernel_calls, n_jobs
):
    # 3 templates x 2000 queries of 24 frames: above the small inputs' size,
    # its blocks of two threads below it. Each block is one call of the lane
    # kernel, none of the pair-by-pair kernel (3-5x slower per cell).
    pairs = kernel_calls("cdist_rows")
    lanes = kernel_calls("cdist_block")
    rng = np.random.default_rng(5)
    templates, queries = walks(rng, 3, 24), walks(rng, 2000, 24)
    exclude = np.full(len(queries), -1, dtype=np.int64)
    dist, idx = _nearest_template(queries, templates, -1, 0.0, False, exclude, n_jobs)
    assert not pairs and (len(lanes) == 1) is (n_jobs == 1)
    full = np.array([[dtw(q, t) for t in templates] for q in queries[:50]])
    assert_array_equal(idx[:50], full.argmin(axis=1))
    assert_array_equal(dist[:50], full.min(axis=1))


# --- the probe: both ways timed on a sample of the queries ---------------------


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
