"""The pruned 1-NN kernels claiming blocks of queries, in threads sharing a count."""

import threading

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw
from sksew.metrics import _dtw_kernels as K
from sksew.metrics._dtw import (
    _cdist_block,
    _cdist_buffers,
    _lane_chunks,
    _nearest_block,
    _nearest_buffers,
    _nearest_kernel,
    _template_arrays,
)
from sksew.utils._trials import pack_trials

pytestmark = pytest.mark.kernels


def _in_threads(func, n_threads, with_index=False):
    """``func()`` (``func(k)`` with ``with_index``) in ``n_threads`` threads at
    once, waited for."""
    threads = [
        threading.Thread(target=func, args=(k,) if with_index else ())
        for k in range(n_threads)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def _queries_and_templates(kind, rng):
    """Queries, templates, radius, lanes, pairs: a search of each kernel."""
    if kind == "ragged":  # the one-pair kernel, two channels, a band
        lengths = rng.integers(8, 30, 40).tolist() + [12, 20, 25, 9, 16]
        walks = [rng.normal(size=(n, 2)).cumsum(axis=0) for n in lengths]
        return walks[:40], walks[40:], 3, False, False
    # 40 frames: at least _PAIR_MIN_ROWS, for the pairs.
    assert K._PAIR_MIN_ROWS <= 40
    walks = [rng.normal(size=(40, 1)).cumsum(axis=0) for _ in range(40)]
    templates = walks[:12]
    if kind == "pairs":  # two candidates at a time, no band
        return walks, templates, -1, False, True
    return walks, templates, -1, True, False  # "lanes"


@pytest.mark.parametrize("kind", ["ragged", "pairs", "lanes"])
@pytest.mark.parametrize("n_threads", [1, 2, 3])
def test_threads_sharing_the_claims_give_the_answers_of_one_block(kind, n_threads):
    rng = np.random.default_rng(7)
    queries, templates, radius, lanes, pairs = _queries_and_templates(kind, rng)
    qv, qo = pack_trials(queries)
    tv, to = pack_trials(templates)
    shared = _template_arrays(tv, to, bins=lanes)
    nq = len(queries)
    exclude = np.where(np.arange(nq) % 7 == 0, 2, -1).astype(np.int64)
    want_idx, want_cost = _nearest_block(
        qv, qo, tv, to, shared, radius, 0.0, False, exclude, 0, nq, lanes, pairs
    )
    # The queries by length (the caller's order), in blocks of positions from
    # 3 on (the answers' first row is the first block's), each block claimed
    # once by whichever thread is free.
    order = np.argsort(np.diff(qo), kind="stable")
    bounds = np.unique(np.r_[3, rng.integers(4, nq, 12), nq]).astype(np.int64)
    claimed = np.zeros(1, dtype=np.int64)
    idx = np.full(nq - 3, -2, dtype=np.int64)
    cost = np.full(nq - 3, np.nan)
    sizes = (len(to) - 1, tv.shape[1], int(np.diff(to).max()), int(np.diff(qo).max()))

    def search():
        buffers = _nearest_buffers(*sizes, radius, 0.0, lanes, pairs)
        _nearest_kernel(
            qv, qo, tv, to, shared, radius, 0.0, False, exclude, order, bounds,
            claimed, lanes, buffers, idx, cost,
        )  # fmt: skip

    _in_threads(search, n_threads)
    assert_array_equal(idx, want_idx[order[3:]])
    assert_array_equal(cost, want_cost[order[3:]])
    # Every block was claimed once, and each thread's last claim found none.
    assert claimed[0] == len(bounds) - 1 + n_threads


def test_a_call_that_finds_every_block_claimed_writes_nothing():
    rng = np.random.default_rng(1)
    queries, templates, radius, lanes, pairs = _queries_and_templates("ragged", rng)
    qv, qo = pack_trials(queries)
    tv, to = pack_trials(templates)
    nq = len(queries)
    buffers = _nearest_buffers(
        len(to) - 1, 2, int(np.diff(to).max()), int(np.diff(qo).max()), radius, 0.0,
        False,
    )  # fmt: skip
    idx = np.full(nq, -2, dtype=np.int64)
    cost = np.full(nq, np.nan)
    claimed = np.array([2], dtype=np.int64)
    _nearest_kernel(
        qv, qo, tv, to, _template_arrays(tv, to), radius, 0.0, False,
        np.full(nq, -1, dtype=np.int64), np.arange(nq), np.array([0, 10, nq]),
        claimed, False, buffers, idx, cost,
    )  # fmt: skip
    assert (idx == -2).all() and np.isnan(cost).all()
    assert claimed[0] == 3


def test_claims_count_up_once_each_across_threads():
    # The claim itself (compiled: one atomic add; without the JIT: a lock),
    # from a kernel that only claims.
    counter = np.zeros(1, dtype=np.int64)
    got = [[] for _ in range(4)]

    def claim(k):
        for _ in range(500):
            got[k].append(K._claim_block_python(counter))

    _in_threads(claim, 4, with_index=True)
    assert sorted(sum(got, [])) == list(range(2000))
    assert counter[0] == 2000


def test_the_pruned_search_makes_one_kernel_call_per_thread(monkeypatch, kernel_calls):
    # The blocks are claimed inside the kernel, so two threads make at most
    # two calls, whatever the number of blocks.
    monkeypatch.setattr(_dtw, "_SMALL_CELLS", -1)
    monkeypatch.setattr(_dtw, "_PROBE_MAX_FRAMES", -1)
    rng = np.random.default_rng(3)
    queries = [rng.normal(size=(40, 2)) for _ in range(60)]
    templates = [rng.normal(size=(40, 2)) for _ in range(8)]
    calls = kernel_calls("nearest_template")
    packed = _dtw._search_templates(templates)
    one = _dtw._nearest_template(
        queries, templates, -1, 0.0, False, np.full(60, -1), 1, packed
    )
    assert len(calls) == 1
    two = _dtw._nearest_template(
        queries, templates, -1, 0.0, False, np.full(60, -1), 2, packed
    )
    # (One when the second thread comes after the first has claimed every
    # block; never one per block.)
    assert 1 <= len(calls) - 1 <= 2
    assert len(_dtw._block_bounds(60, np.ones(60), 2)) - 1 > 2
    assert_array_equal(one[0], two[0])
    assert_array_equal(one[1], two[1])


@pytest.mark.parametrize("upper", [False, True])
@pytest.mark.parametrize("n_threads", [2, 3])
def test_matrix_rows_claimed_by_threads_are_those_of_one_block(upper, n_threads):
    # cdist_block with blocks of rows claimed from one count, into one output.
    rng = np.random.default_rng(5)
    lengths = np.sort(rng.integers(5, 30, 37))  # sorted, as upper wants
    xs = [rng.normal(size=(n, 2)).cumsum(axis=0) for n in lengths]
    xv, xo = pack_trials(xs)
    yv, yo = (xv, xo) if upper else pack_trials(xs[::2])
    n = len(xo) - 1
    want = _cdist_block(xv, xo, yv, yo, 4, 0.0, False, 0, n, upper)
    chunks = _lane_chunks(yv, yo, upper)
    bounds = np.unique(np.r_[0, rng.integers(1, n, 9), n]).astype(np.int64)
    claimed = np.zeros(1, dtype=np.int64)
    out = np.zeros((n, len(yo) - 1))
    width = chunks[1].shape[2] // K.LANES

    def search():
        _cdist_block(
            xv, xo, yv, yo, 4, 0.0, False, 0, n, upper, chunks, out,
            _cdist_buffers(width, int(lengths.max())), (bounds, claimed),
        )  # fmt: skip

    _in_threads(search, n_threads)
    assert_array_equal(out, want)
    assert claimed[0] == len(bounds) - 1 + n_threads


@pytest.mark.parametrize("n_rows", [1, 2, 40, 150, 1029])
@pytest.mark.parametrize("uniform", [True, False])
def test_claimed_blocks_are_guided_down_to_about_one_row(n_rows, uniform):
    # A claim costs one atomic add, so the last blocks cost about one row
    # each: the threads finish within about one row's time of each other.
    rng = np.random.default_rng(n_rows)
    weights = np.ones(n_rows) if uniform else rng.uniform(1.0, 3.0, n_rows)
    bounds = _dtw._block_bounds(n_rows, weights, 2, claimed=True)
    sizes = np.diff(bounds)
    assert bounds[0] == 0 and bounds[-1] == n_rows and (sizes > 0).all()
    if n_rows >= 40:
        last = [weights[lo:hi].sum() for lo, hi in zip(bounds[-4:-1], bounds[-3:])]
        assert max(last) <= weights.mean() + weights.max()
        if uniform:
            assert (sizes[-3:] == 1).all()
        # Large first: a quarter of the cost per thread, no more.
        first = weights[: bounds[1]].sum()
        assert weights.sum() / 8 <= first <= weights.sum() / 8 + weights.max()
        # Python-dispatched blocks stop coarser.
        assert len(_dtw._block_bounds(n_rows, weights, 2)) < len(bounds)
    assert _dtw._block_bounds(n_rows, weights, 1, claimed=True) == [0, n_rows]
