"""Two pruned recursions at once (_dtw_rows_pair) and the search that pairs them."""

import numpy as np
import pytest

from sksew.metrics import _dtw_kernels as K
from sksew.utils._trials import pack_trials


def _walks(rng, n, lengths, d):
    return [
        rng.normal(size=(int(rng.integers(*lengths)), d)).cumsum(axis=0)
        for _ in range(n)
    ]


def _tail(a, b, radius):
    lower, upper = K.envelope(b, a.shape[0], radius)
    terms = np.empty(a.shape[0])
    K._keogh_terms(a, lower, upper, -1, terms, 0, a.shape[1], np.inf)
    return np.append(np.cumsum(terms[::-1])[::-1], 0.0)


@pytest.mark.kernels
@pytest.mark.parametrize("radius", [-1, 0, 4])
@pytest.mark.parametrize("d", [1, 3])
def test_pair_equals_two_single_recursions_bitwise(radius, d):
    rng = np.random.default_rng(50 + d)
    for _ in range(12):
        a = rng.normal(size=(int(rng.integers(3, 40)), d)).cumsum(axis=0)
        b, c = _walks(rng, 2, (3, 40), d)
        bt = np.ascontiguousarray(np.concatenate([b, c]).T)
        m_b, m_c = len(b), len(c)
        r_b = K.pair_radius(len(a), m_b, radius, 0.0)
        r_c = K.pair_radius(len(a), m_c, radius, 0.0)
        full_b = K.dtw_pair(a, b, radius, 0.0, False)
        full_c = K.dtw_pair(a, c, radius, 0.0, False)
        tb, tc = _tail(a, b, r_b), _tail(a, c, r_c)
        # Thresholds that keep both, one, or neither (abandoned in some row).
        for ub in (np.inf, max(full_b, full_c) * 1.01, min(full_b, full_c),
                   0.5 * (full_b + full_c), 0.3 * min(full_b, full_c)):  # fmt: skip
            bufs = [np.empty(40) for _ in range(6)]
            one_b = K._dtw_rows(a, bt, 0, m_b, 0, d, r_b, ub, tb, *bufs[:3])
            one_c = K._dtw_rows(a, bt, m_b, m_c, 0, d, r_c, ub, tc, *bufs[3:])
            got = K._dtw_rows_pair(
                a, bt, 0, d, ub, 0, m_b, r_b, tb, *bufs[:3],
                m_b, m_c, r_c, tc, *bufs[3:],
            )  # fmt: skip
            assert got == (one_b, one_c)
            # A kept cost is the full recursion's, bitwise.
            assert got[0] in (full_b, np.inf) and got[1] in (full_c, np.inf)


@pytest.mark.kernels
@pytest.mark.parametrize("radius", [-1, 0, 6])
@pytest.mark.parametrize("d", [1, 4])
def test_search_pairing_long_queries_equals_full_matrix(
    radius, d, assert_nearest_is_row_min
):
    # Queries of at least _PAIR_MIN_ROWS frames pair their candidates; equal
    # lengths start from the first candidate's diagonal path; near ties and
    # exact copies among the templates.
    rng = np.random.default_rng(60 + d)
    assert K._PAIR_MIN_ROWS <= 34
    base = _walks(rng, 5, (34, 35), d)
    templates = [
        base[i % 5] + rng.normal(scale=0.05 + 0.4 * rng.random(), size=(34, d))
        for i in range(14)
    ]
    templates += _walks(rng, 4, (34, 42), d)  # other lengths
    templates += [templates[2].copy(), templates[5].copy()]  # exact ties
    queries = (
        [base[i % 5] + rng.normal(scale=0.3, size=(34, d)) for i in range(6)]
        + _walks(rng, 3, (34, 45), d)
        + [templates[5].copy()]
    )
    tv, to = pack_trials(templates)
    qv, qo = pack_trials(queries)
    assert_nearest_is_row_min(qv, qo, tv, to, radius, False, pairs=True)
    assert_nearest_is_row_min(qv, qo, tv, to, radius, False)
