"""The pruned 1-NN scoring its candidates in lanes, against the full matrix, bitwise."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw, cdist_dtw, dtw
from sksew.metrics import _dtw_kernels as K
from sksew.metrics._dtw import (
    _LANE_SEARCH_MIN_TEMPLATES,
    _cdist_block,
    _lane_search,
    _nearest_block,
    _nearest_template,
    _template_arrays,
)
from sksew.utils._trials import pack_trials


def near_ties(rng, n_templates, length, d=1):
    """Random walks and slightly perturbed copies of them, plus exact copies.

    Many candidates of a query then cost about the same: chunks of lanes
    run to the end or are abandoned, short last batches are scored one by
    one; the exact copies are ties at a non-zero distance.
    """
    base = [rng.normal(size=(length, d)).cumsum(axis=0) for _ in range(6)]
    out = []
    for i in range(n_templates - 3):
        src = base[i % len(base)]
        out.append(src + rng.normal(scale=0.05 + 0.5 * rng.random(), size=src.shape))
    # Exact copies, in other chunks than their originals.
    return out + [out[1].copy(), out[2].copy(), out[1].copy()]


def search(queries, templates, radius, frac, exclude=None):
    qv, qo = pack_trials(queries)
    tv, to = pack_trials(templates)
    n = len(queries)
    if exclude is None:
        exclude = np.full(n, -1, dtype=np.int64)
    # The lane kernel's kind of templates (whatever their number).
    assert tv.shape[1] == 1 and np.ptp(np.diff(to)) == 0
    return _nearest_block(
        qv, qo, tv, to, _template_arrays(tv, to, bins=True), radius, frac, False,
        exclude, 0, n, lanes=True,
    )  # fmt: skip


def full_costs(queries, templates, radius, frac):
    qv, qo = pack_trials(queries)
    tv, to = pack_trials(templates)
    return _cdist_block(qv, qo, tv, to, radius, frac, False, 0, len(queries), False)


def test_lane_search_only_for_short_univariate_equal_lengths():
    rng = np.random.default_rng(0)
    many = _dtw._LANE_SEARCH_MIN_PAIRS  # queries: enough pairs for lanes

    def packed(lengths, d=1):
        return pack_trials([rng.normal(size=(n, d)) for n in lengths])

    enough = _dtw._LANE_SEARCH_MIN_TEMPLATES
    assert _lane_search(*packed([24] * enough), False, many)
    assert _lane_search(*packed([64] * enough), False, many)
    assert not _lane_search(*packed([24] * enough), True, many)  # independent
    assert not _lane_search(*packed([24] * enough, d=2), False, many)
    assert not _lane_search(*packed([20] + [24] * enough), False, many)  # ragged
    assert not _lane_search(*packed([65] * enough), False, many)  # long
    # Fewer templates than two chunks: one by one (a chunk costs its lanes
    # whatever the number of candidates in it).
    assert not _lane_search(*packed([24] * (enough - 1)), False, 10**6)
    # A small search (a first call, scikit-learn's checks): the one-pair
    # kernel, so that the lane kernel is not compiled for it.
    n_templates = 2 * enough
    few = -(-_dtw._LANE_SEARCH_MIN_PAIRS // n_templates)
    assert _lane_search(*packed([24] * n_templates), False, few)
    assert not _lane_search(*packed([24] * n_templates), False, few - 1)


@pytest.mark.parametrize(
    "n_templates, n_queries, used", [(32, 3, False), (32, 300, True), (16, 300, False)]
)
def test_the_search_takes_lanes_by_its_number_of_pairs_and_templates(
    kernel_calls, n_templates, n_queries, used
):
    calls = kernel_calls("nearest_template_lanes")
    rng = np.random.default_rng(6)
    templates = [rng.normal(size=(20, 1)).cumsum(axis=0) for _ in range(n_templates)]
    queries = [rng.normal(size=(20, 1)).cumsum(axis=0) for _ in range(n_queries)]
    exclude = np.full(n_queries, -1, dtype=np.int64)
    dist, idx = _nearest_template(queries, templates, -1, 0.0, False, exclude, 1)
    assert bool(calls) is used
    full = full_costs(queries, templates, -1, 0.0)
    assert_array_equal(idx, full.argmin(axis=1))
    assert_array_equal(dist, np.sqrt(full.min(axis=1)))


@pytest.mark.kernels
@pytest.mark.parametrize(
    "radius, frac", [(-1, 0.0), (0, 0.0), (3, 0.0), (-1, 0.25), (-1, 1.0)]
)
def test_lane_search_equals_full_matrix_bitwise(radius, frac):
    # Enough candidates for several full chunks and a short last one (scored
    # one by one); queries shorter, longer and as long as the templates, some
    # equal to a template (distance 0) or to a duplicated one (tie).
    rng = np.random.default_rng(1)
    templates = near_ties(rng, 3 * K.LANES + 7, 20)
    queries = near_ties(rng, 30, 20)
    queries += [rng.normal(size=(n, 1)).cumsum(axis=0) for n in (1, 2, 13, 31)]
    queries += [templates[2], templates[1]]
    idx, cost = search(queries, templates, radius, frac)
    full = full_costs(queries, templates, radius, frac)
    assert_array_equal(idx, np.sqrt(full).argmin(axis=1))  # ties: lowest index
    assert_array_equal(cost, full.min(axis=1))
    # The duplicates of templates 1 and 2 are never the answer.
    assert not np.isin(
        idx, [len(templates) - 3, len(templates) - 2, len(templates) - 1]
    ).any()


@pytest.mark.kernels
def test_lane_search_with_exclusion_equals_full_matrix():
    # kneighbors(None): each template is a query that skips itself; the
    # templates that tie with it (its exact copies) are the answer.
    rng = np.random.default_rng(2)
    templates = near_ties(rng, 2 * K.LANES + 9, 24)
    n = len(templates)
    idx, cost = search(templates, templates, -1, 0.0, np.arange(n, dtype=np.int64))
    full = full_costs(templates, templates, -1, 0.0)
    full[np.arange(n), np.arange(n)] = np.inf
    assert_array_equal(idx, np.sqrt(full).argmin(axis=1))
    assert_array_equal(cost, full.min(axis=1))
    assert idx[1] == n - 3 and idx[n - 3] == 1 and idx[2] == n - 2


@pytest.mark.parametrize("window", [None, 2, 0.2])
@pytest.mark.parametrize("n_jobs", [1, 2])
def test_nearest_template_lanes_equal_dtw_pair_by_pair(monkeypatch, window, n_jobs):
    # Through the public convention: the distance is dtw()'s, bitwise, and
    # the index the first of the smallest, for every n_jobs.
    monkeypatch.setattr(_dtw, "_LANE_SEARCH_MIN_PAIRS", 0)  # lanes for this size
    monkeypatch.setattr(_dtw, "_LANE_SEARCH_MIN_TEMPLATES", 0)
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", -1)  # not the small inputs' path
    rng = np.random.default_rng(3)
    templates = [t[:, 0] for t in near_ties(rng, K.LANES + 11, 16)]
    queries = [q[:, 0] for q in near_ties(rng, 12, 16)] + [templates[1]]
    D = cdist_dtw(queries, templates, window=window)
    for i, q in enumerate(queries):
        assert_array_equal(D[i], [dtw(q, t, window=window) for t in templates])
    from sksew.metrics._dtw import _window_args
    from sksew.utils._trials import check_trials

    radius, frac = _window_args(window, 16)
    qs = check_trials(None, queries, reset=True)
    ts = check_trials(None, templates, reset=True)
    exclude = np.full(len(qs), -1, dtype=np.int64)
    dist, idx = _nearest_template(qs, ts, radius, frac, False, exclude, n_jobs)
    assert_array_equal(idx, D.argmin(axis=1))
    assert_array_equal(dist, D.min(axis=1))


@pytest.mark.kernels
@pytest.mark.parametrize("independent", [False, True])
def test_no_lanes_for_several_channels_or_independent(
    independent, assert_nearest_is_row_min
):
    # The one-pair search still serves these (and agrees with the matrix).
    rng = np.random.default_rng(4)
    templates = near_ties(rng, K.LANES + 5, 12, d=3 if not independent else 1)
    queries = near_ties(rng, 8, 12, d=templates[0].shape[1])
    tv, to = pack_trials(templates)
    qv, qo = pack_trials(queries)
    assert not _lane_search(tv, to, independent, 10**6)
    assert_nearest_is_row_min(qv, qo, tv, to, -1, independent)


@pytest.mark.kernels
@pytest.mark.parametrize("radius, frac", [(3, 0.0), (-1, 0.2)])
def test_lane_search_abandons_a_whole_chunk(radius, frac):
    # Template 0 is the query with a little noise (found first: every LB_Kim
    # is 0, ends shared); the others have a spike at the query's peak, so
    # their LB_Kim and LB_Keogh are 0 and every lane of their chunk dies on
    # the same row, once every path has crossed the spike.
    rng = np.random.default_rng(5)
    n = 20
    q = np.sin(np.linspace(0, np.pi, n))[:, None]
    near = q.copy()
    near[1:-1] += rng.normal(scale=1e-3, size=(n - 2, 1))
    spiked = q.copy()
    spiked[n // 2 - 1 : n // 2 + 1] = 50.0
    templates = [near] + [spiked + 0.0 for _ in range(K.LANES + 4)]
    full = full_costs([q], templates, radius, frac)
    idx, cost = search([q], templates, radius, frac)
    assert idx[0] == 0 and full[0, 0] > 0
    assert cost[0] == full[0, 0] == full.min()


def test_value_bins_only_for_templates_the_lanes_search():
    # The bins cost a fit time; templates the lanes never search go without,
    # and the lane kernel refuses templates without them.
    rng = np.random.default_rng(7)
    few = [rng.normal(size=(24, 1)) for _ in range(_LANE_SEARCH_MIN_TEMPLATES - 1)]
    tv, to = pack_trials(few)
    shared = _template_arrays(tv, to)
    assert shared[4].size == 0 and shared[6].size == 0
    assert _template_arrays(tv, to, bins=True)[4].shape == (tv.shape[0],)
    tv2, to2 = pack_trials(few + few[:1])
    assert _template_arrays(tv2, to2)[4].shape == (tv2.shape[0],)
    qv, qo = pack_trials(few[:3])
    with pytest.raises(ValueError, match="value bins"):
        _nearest_block(
            qv, qo, tv, to, shared, -1, 0.0, False, np.full(3, -1), 0, 3, lanes=True
        )
