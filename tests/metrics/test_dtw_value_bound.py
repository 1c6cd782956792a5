"""The lane search's column bound: value bins, the query's table, the bound."""

import numpy as np
import pytest
from numba import njit
from numpy.testing import assert_array_equal

from sksew.metrics import _dtw
from sksew.metrics import _dtw_kernels as K
from sksew.metrics._dtw import _value_bins
from sksew.utils._trials import pack_trials

pytestmark = pytest.mark.kernels


@njit
def kernel_bins(values, grid, n_bins):
    out = np.empty(values.shape[0], np.int64)
    for i in range(values.shape[0]):
        out[i] = K._value_bin(values[i], grid, n_bins)
    return out


@njit
def kernel_table(a, grid, bin_lo, bin_hi):
    sq = np.empty(a.shape[0])
    kq = np.empty(a.shape[0], np.int64)
    table = np.empty(bin_lo.shape[0])
    K._value_table(a, sq, kq, grid, bin_lo, bin_hi, table)
    return table, sq


@njit
def kernel_column_bound(kim, tbin, off, m, table):
    return K._column_bound(kim, tbin, off, m, table)


def table_by_brute_force(a, bin_lo, bin_hi):
    q = a[:, 0]
    with np.errstate(all="ignore"):  # empty bins, squares beyond 1e308
        d = np.maximum(np.maximum(bin_lo[:, None] - q, q - bin_hi[:, None]), 0.0)
        return d.min(axis=1) ** 2


TEMPLATE_SETS = {
    "walks": lambda rng: [rng.normal(size=(24, 1)).cumsum(axis=0) for _ in range(30)],
    "constant": lambda rng: [np.full((10, 1), 2.5) for _ in range(4)],
    "huge range": lambda rng: [
        rng.uniform(-1e307, 1e307, size=(16, 1)) for _ in range(5)
    ],
    "offset": lambda rng: [1e9 + rng.normal(size=(20, 1)) for _ in range(6)],
    "two values": lambda rng: [np.array([[0.0], [1.0], [0.0]]), np.array([[1.0]])],
}


def binned(kind, rng):
    """A template set's values and their bins: ``x, (tbin, grid, lo, hi)``."""
    tv, _ = pack_trials(TEMPLATE_SETS[kind](rng))
    return tv[:, 0], _value_bins(tv)


@pytest.mark.parametrize("kind", list(TEMPLATE_SETS))
def test_value_bins_hold_their_values_and_ascend(kind):
    x, (tbin, grid, bin_lo, bin_hi) = binned(kind, np.random.default_rng(0))
    assert np.all(bin_lo[tbin] <= x) and np.all(x <= bin_hi[tbin])
    held = np.flatnonzero(bin_lo <= bin_hi)
    assert np.all(bin_hi[held[:-1]] < bin_lo[held[1:]])
    assert np.array_equal(np.unique(tbin), held)
    # The kernel's rule puts every template value in the same bin.
    assert_array_equal(kernel_bins(x, grid, len(bin_lo)), tbin)
    if kind == "constant":
        assert len(bin_lo) == 1


@pytest.mark.parametrize("kind", list(TEMPLATE_SETS))
def test_each_value_bin_spans_its_smallest_and_largest_value(kind):
    x, (tbin, _, bin_lo, bin_hi) = binned(kind, np.random.default_rng(3))
    for b in range(len(bin_lo)):
        held = x[tbin == b]
        if held.size:
            assert (bin_lo[b], bin_hi[b]) == (held.min(), held.max())
        else:
            assert (bin_lo[b], bin_hi[b]) == (np.inf, -np.inf)


def test_value_bins_of_several_channels_are_empty():
    tv, _ = pack_trials([np.ones((5, 2))])
    tbin, grid, bin_lo, bin_hi = _value_bins(tv)
    assert tbin.size == 0 and bin_lo.size == 0 and bin_hi.size == 0


@pytest.mark.parametrize("kind", list(TEMPLATE_SETS))
def test_query_table_is_the_nearest_value_distance(kind):
    rng = np.random.default_rng(1)
    x, (tbin, grid, bin_lo, bin_hi) = binned(kind, rng)
    scale = min(np.ptp(x), 1e306) if np.ptp(x) > 0 else 1.0
    queries = [
        rng.choice(x, size=9)[:, None],  # values of the templates: zeros
        x.mean() + scale * rng.normal(size=(24, 1)),
        x.mean() + 10 * scale * rng.normal(size=(7, 1)),  # beyond the range
        np.array([[x.min() - scale], [x.max() + scale]]),
        np.full((5, 1), x.mean()),  # repeated values
        np.array([[x[0]]]),  # one frame
    ]
    held = bin_lo <= bin_hi
    for a in queries:
        a = np.ascontiguousarray(a, dtype=float)
        table, sq = kernel_table(a, grid, bin_lo, bin_hi)
        assert_array_equal(sq, np.sort(a[:, 0]))
        assert_array_equal(table[held], table_by_brute_force(a, bin_lo, bin_hi)[held])
        # No template value is nearer a query value than its bin's entry.
        with np.errstate(over="ignore"):
            nearest = ((x[:, None] - a[:, 0]) ** 2).min(axis=1)
        assert np.all(table[tbin] <= nearest)


@pytest.mark.parametrize("seed", range(3))
def test_column_bound_is_below_the_dtw_cost(seed):
    rng = np.random.default_rng(seed)
    templates = [
        rng.normal(size=(int(n), 1)).cumsum(axis=0) for n in rng.integers(1, 30, 40)
    ]
    queries = [
        rng.normal(size=(int(n), 1)).cumsum(axis=0) for n in rng.integers(1, 30, 25)
    ]
    tv, to = pack_trials(templates)
    qv, qo = pack_trials(queries)
    tbin, grid, bin_lo, bin_hi = _value_bins(tv)
    full = _dtw._cdist_block(qv, qo, tv, to, -1, 0.0, False, 0, len(queries), False)
    tight = 0
    for i, q in enumerate(queries):
        table, _ = kernel_table(q, grid, bin_lo, bin_hi)
        for t, b in enumerate(templates):
            kim = (q[0, 0] - b[0, 0]) ** 2
            if len(q) > 1 or len(b) > 1:
                kim = kim + (q[-1, 0] - b[-1, 0]) ** 2
            bound = kernel_column_bound(kim, tbin, to[t], len(b), table)
            # Summed in another order than the recursion's: equal up to
            # rounding (the search prunes above the best cost times 1 + 1e-9).
            assert bound <= full[i, t] * (1 + 1e-12)
            tight += bound > kim
    assert tight > 0  # the columns add to LB_Kim


def test_lane_search_with_the_bound_equals_full_matrix():
    # White noise: LB_Keogh with no band (each template's range) prunes
    # almost nothing, the column bound much; the answers are the full
    # matrix's, bitwise.
    rng = np.random.default_rng(7)
    templates = [rng.normal(size=(24, 1)) for _ in range(60)]
    queries = [rng.normal(size=(24, 1)) for _ in range(80)]
    tv, to = pack_trials(templates)
    qv, qo = pack_trials(queries)
    n = len(queries)
    exclude = np.full(n, -1, dtype=np.int64)
    idx, cost = _dtw._nearest_block(
        qv, qo, tv, to, _dtw._template_arrays(tv, to, bins=True), -1, 0.0, False,
        exclude, 0, n, lanes=True,
    )  # fmt: skip
    full = _dtw._cdist_block(qv, qo, tv, to, -1, 0.0, False, 0, n, False)
    assert_array_equal(idx, np.sqrt(full).argmin(axis=1))
    assert_array_equal(cost, full.min(axis=1))
