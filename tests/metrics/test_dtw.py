"""DTW distances, paths and lower bounds against slow references and tslearn."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sksew.metrics import _dtw_kernels as K
from sksew.metrics import cdist_dtw, dtw, dtw_path, lb_envelope, lb_keogh

tslearn_metrics = pytest.importorskip("tslearn.metrics")


# --------------------------------------------------------------------------
# Slow NumPy references, written from the definitions, sharing no code with
# the kernels.
# --------------------------------------------------------------------------
def band_mask(n, m, radius):
    """tslearn's Sakoe-Chiba mask: row i may use columns i-r-max(0,n-m) ..
    i+r+max(0,m-n)."""
    if radius is None or radius < 0:
        return np.ones((n, m), dtype=bool)
    i = np.arange(n)[:, None]
    j = np.arange(m)[None, :]
    return (j >= i - radius - max(0, n - m)) & (j <= i + radius + max(0, m - n))


def ref_accumulated(a, b, radius):
    a = np.asarray(a, dtype=float).reshape(len(a), -1)
    b = np.asarray(b, dtype=float).reshape(len(b), -1)
    n, m = len(a), len(b)
    cost = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
    mask = band_mask(n, m, radius)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(n):
        for j in range(m):
            if mask[i, j]:
                acc[i + 1, j + 1] = cost[i, j] + min(
                    acc[i, j], acc[i, j + 1], acc[i + 1, j]
                )
    return acc[1:, 1:]


def ref_dtw(a, b, radius=None, independent=False):
    a = np.asarray(a, dtype=float).reshape(len(a), -1)
    b = np.asarray(b, dtype=float).reshape(len(b), -1)
    if independent:
        return np.sqrt(
            sum(
                ref_accumulated(a[:, [k]], b[:, [k]], radius)[-1, -1]
                for k in range(a.shape[1])
            )
        )
    return np.sqrt(ref_accumulated(a, b, radius)[-1, -1])


def ref_envelope(t, n, radius):
    t = np.asarray(t, dtype=float).reshape(len(t), -1)
    mask = band_mask(n, len(t), radius)
    lower = np.array([t[mask[i]].min(axis=0) for i in range(n)])
    upper = np.array([t[mask[i]].max(axis=0) for i in range(n)])
    return lower, upper


def random_pair(rng, max_len=12, max_channels=3):
    n, m = rng.integers(1, max_len, 2)
    d = int(rng.integers(1, max_channels + 1))
    return rng.normal(size=(n, d)), rng.normal(size=(m, d))


def fit_radius(radius, a, b):
    """Cap a random radius at the longer length (larger ones are errors)."""
    if radius is None or isinstance(radius, float):
        return radius
    return min(radius, max(len(a), len(b)))


def tslearn_kwargs(radius):
    if radius is None:
        return {}
    return {"global_constraint": "sakoe_chiba", "sakoe_chiba_radius": radius}


# --------------------------------------------------------------------------
# Distances
# --------------------------------------------------------------------------
@pytest.mark.kernels
def test_dtw_matches_reference_random_pairs():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, b = random_pair(rng)
        radius = fit_radius([None, 0, 1, 2, 5][int(rng.integers(5))], a, b)
        assert dtw(a, b, window=radius) == pytest.approx(
            ref_dtw(a, b, radius), rel=1e-12
        )


@pytest.mark.kernels
def test_dtw_equals_tslearn_exactly_random_pairs():
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = random_pair(rng, max_len=20)
        radius = fit_radius([None, 0, 1, 3, 8][int(rng.integers(5))], a, b)
        expected = tslearn_metrics.dtw(a, b, **tslearn_kwargs(radius))
        assert dtw(a, b, window=radius) == expected


def test_dtw_univariate_1d_input_same_as_column():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=9), rng.normal(size=13)
    assert dtw(a, b) == dtw(a[:, None], b[:, None])


def test_dtw_identical_series_zero():
    a = np.random.default_rng(3).normal(size=(10, 2))
    assert dtw(a, a, window=0) == 0.0


def test_dtw_symmetric():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(7, 2)), rng.normal(size=(11, 2))
    assert dtw(a, b, window=2) == pytest.approx(dtw(b, a, window=2), rel=1e-14)


def test_dtw_window_zero_equal_lengths_is_euclidean():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(15, 2)), rng.normal(size=(15, 2))
    assert dtw(a, b, window=0) == pytest.approx(np.linalg.norm(a - b), rel=1e-12)


def test_dtw_band_widened_for_length_difference():
    # window=0 with lengths 1 and 50: the band widens by the difference, so a
    # path exists, as in tslearn.
    rng = np.random.default_rng(6)
    a, b = rng.normal(size=(1, 1)), rng.normal(size=(50, 1))
    expected = tslearn_metrics.dtw(a, b, **tslearn_kwargs(0))
    assert np.isfinite(dtw(a, b, window=0))
    assert dtw(a, b, window=0) == expected
    assert dtw(b, a, window=0) == expected


def test_dtw_fraction_window_is_floor_of_longer_length():
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(20, 1)), rng.normal(size=(31, 1))
    # floor(0.1 * 31) = 3
    assert dtw(a, b, window=0.1) == dtw(a, b, window=3)
    assert dtw(a, b, window=1.0) == dtw(a, b)


def test_dtw_window_wider_than_needed_equals_no_band():
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(12, 2)), rng.normal(size=(9, 2))
    assert dtw(a, b, window=12) == dtw(a, b)


def test_dtw_independent_is_sqrt_of_summed_channel_costs():
    rng = np.random.default_rng(9)
    for _ in range(30):
        a, b = random_pair(rng, max_channels=4)
        r = fit_radius(2, a, b)
        got = dtw(a, b, window=r, multivariate="independent")
        per_channel = [dtw(a[:, k], b[:, k], window=r) for k in range(a.shape[1])]
        assert got == pytest.approx(np.sqrt(np.sum(np.square(per_channel))), rel=1e-12)
        assert got == pytest.approx(ref_dtw(a, b, r, independent=True), rel=1e-12)


def test_dtw_independent_not_above_dependent():
    rng = np.random.default_rng(10)
    for _ in range(30):
        a, b = random_pair(rng, max_channels=4)
        assert dtw(a, b, multivariate="independent") <= dtw(a, b) * (1 + 1e-12)


def test_dtw_independent_equals_dependent_one_channel():
    rng = np.random.default_rng(11)
    a, b = rng.normal(size=(10, 1)), rng.normal(size=(14, 1))
    assert dtw(a, b, multivariate="independent") == dtw(a, b)


# --------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------
@pytest.mark.kernels
def test_dtw_path_matches_tslearn_random_pairs():
    rng = np.random.default_rng(12)
    for _ in range(50):
        a, b = random_pair(rng, max_len=15)
        radius = fit_radius([None, 1, 3][int(rng.integers(3))], a, b)
        path, dist = dtw_path(a, b, window=radius)
        ref_path, ref_dist = tslearn_metrics.dtw_path(a, b, **tslearn_kwargs(radius))
        assert path == [tuple(map(int, p)) for p in ref_path]
        assert dist == ref_dist


def test_dtw_path_cost_equals_distance():
    rng = np.random.default_rng(13)
    a, b = rng.normal(size=(9, 2)), rng.normal(size=(12, 2))
    path, dist = dtw_path(a, b, window=2)
    cost = sum(((a[i] - b[j]) ** 2).sum() for i, j in path)
    assert np.sqrt(cost) == pytest.approx(dist, rel=1e-12)
    assert path[0] == (0, 0) and path[-1] == (8, 11)
    steps = np.diff(np.array(path), axis=0)
    assert ((steps >= 0) & (steps <= 1)).all() and (steps.sum(axis=1) >= 1).all()


def test_dtw_path_stays_in_band():
    rng = np.random.default_rng(14)
    a, b = rng.normal(size=(20, 1)), rng.normal(size=(26, 1))
    path, _ = dtw_path(a, b, window=1)
    mask = band_mask(20, 26, 1)
    assert all(mask[i, j] for i, j in path)


# --------------------------------------------------------------------------
# cdist
# --------------------------------------------------------------------------
@pytest.mark.kernels
def test_cdist_dtw_matches_tslearn_variable_length():
    from tslearn.utils import to_time_series_dataset

    rng = np.random.default_rng(15)
    X = [rng.normal(size=(int(rng.integers(3, 20)), 2)) for _ in range(7)]
    Y = [rng.normal(size=(int(rng.integers(3, 20)), 2)) for _ in range(5)]
    for radius in (None, 2):
        expected = tslearn_metrics.cdist_dtw(
            to_time_series_dataset(X),
            to_time_series_dataset(Y),
            **tslearn_kwargs(radius),
        )
        assert_array_equal(cdist_dtw(X, Y, window=radius), expected)


@pytest.mark.kernels
def test_cdist_dtw_matches_pairwise_dtw_independent():
    rng = np.random.default_rng(16)
    X = [rng.normal(size=(int(rng.integers(3, 15)), 3)) for _ in range(5)]
    Y = [rng.normal(size=(int(rng.integers(3, 15)), 3)) for _ in range(4)]
    got = cdist_dtw(X, Y, window=0.3, multivariate="independent")
    expected = [
        [dtw(x, y, window=0.3, multivariate="independent") for y in Y] for x in X
    ]
    assert_array_equal(got, expected)


def test_cdist_dtw_within_x_symmetric_zero_diagonal():
    rng = np.random.default_rng(17)
    X = [rng.normal(size=(int(rng.integers(3, 15)), 2)) for _ in range(6)]
    D = cdist_dtw(X, window=3)
    assert_array_equal(D, D.T)
    assert_array_equal(np.diag(D), 0.0)
    assert_array_equal(D, cdist_dtw(X, X, window=3))


def test_cdist_dtw_n_jobs_same_result():
    rng = np.random.default_rng(18)
    X = rng.normal(size=(9, 30))
    Y = rng.normal(size=(4, 25))
    assert_array_equal(cdist_dtw(X, Y, n_jobs=2), cdist_dtw(X, Y, n_jobs=1))
    assert_array_equal(cdist_dtw(X, n_jobs=2), cdist_dtw(X))


def test_cdist_dtw_accepts_padded_3d_array():
    rng = np.random.default_rng(19)
    X = [rng.normal(size=(5, 2)), rng.normal(size=(8, 2))]
    padded = np.full((2, 8, 2), np.nan)
    padded[0, :5], padded[1] = X
    assert_array_equal(cdist_dtw(padded), cdist_dtw(X))


# --------------------------------------------------------------------------
# Lower bounds
# --------------------------------------------------------------------------
@pytest.mark.kernels
def test_lb_envelope_matches_reference_unequal_lengths():
    rng = np.random.default_rng(20)
    for _ in range(50):
        t = rng.normal(size=(int(rng.integers(1, 15)), 2))
        n = int(rng.integers(1, 15))
        radius = min(int(rng.integers(0, 5)), max(n, len(t)))
        lower, upper = lb_envelope(t, window=radius, n_frames=n)
        ref_lower, ref_upper = ref_envelope(t, n, radius)
        assert_array_equal(lower, ref_lower)
        assert_array_equal(upper, ref_upper)


@pytest.mark.kernels
def test_lb_envelope_matches_tslearn_equal_lengths():
    t = np.random.default_rng(21).normal(size=(30, 1))
    lower, upper = lb_envelope(t, window=4)
    ref_lower, ref_upper = tslearn_metrics.lb_envelope(t, radius=4)
    assert_array_equal(lower, ref_lower)
    assert_array_equal(upper, ref_upper)


def test_lb_envelope_no_window_is_global_range():
    t = np.array([3.0, -1.0, 2.0])
    lower, upper = lb_envelope(t, n_frames=4)
    assert_array_equal(lower, np.full((4, 1), -1.0))
    assert_array_equal(upper, np.full((4, 1), 3.0))


@pytest.mark.kernels
def test_lb_keogh_matches_tslearn_equal_lengths():
    rng = np.random.default_rng(22)
    for radius in (0, 2, 5):
        q, t = rng.normal(size=30), rng.normal(size=30)
        expected = tslearn_metrics.lb_keogh(q, t, radius=radius)
        assert lb_keogh(q, t, window=radius) == pytest.approx(expected, rel=1e-12)


@pytest.mark.kernels
def test_lb_keogh_below_dtw_random_pairs():
    rng = np.random.default_rng(23)
    for _ in range(200):
        q, t = random_pair(rng, max_len=20)
        window = fit_radius([None, 0, 1, 4, 0.2][int(rng.integers(5))], q, t)
        lb = lb_keogh(q, t, window=window)
        assert lb <= dtw(q, t, window=window) * (1 + 1e-12)
        assert lb <= dtw(q, t, window=window, multivariate="independent") * (1 + 1e-12)


# --------------------------------------------------------------------------
# Kernels on their own
# --------------------------------------------------------------------------
@pytest.mark.kernels
def test_kernel_accumulated_matrix_matches_reference():
    rng = np.random.default_rng(24)
    for radius in (-1, 0, 2):
        a, b = rng.normal(size=(6, 2)), rng.normal(size=(9, 2))
        acc = K.dtw_accumulated_matrix(a, b, radius)
        assert_allclose(acc, ref_accumulated(a, b, None if radius < 0 else radius))


@pytest.mark.kernels
def test_kernel_abandon_exact_below_threshold_inf_above():
    rng = np.random.default_rng(25)
    for _ in range(200):
        a, b = random_pair(rng, max_len=15)
        radius = int(rng.integers(-1, 4))
        full = K.dtw_pair(a, b, radius, 0.0, False)
        ub = full * rng.uniform(0.5, 1.5)
        m = b.shape[0]
        buffers = np.empty(m), np.empty(m), np.empty(m)
        tail = np.zeros(a.shape[0] + 1)
        bt = np.ascontiguousarray(b.T)
        got = K._dtw_rows(a, bt, 0, m, 0, a.shape[1], radius, ub, tail, *buffers)
        if full <= ub:
            assert got == full
        else:
            assert got == np.inf


@pytest.mark.kernels
def test_kernel_abandon_with_keogh_tail_exact():
    rng = np.random.default_rng(26)
    for _ in range(200):
        a, b = random_pair(rng, max_len=15)
        radius = int(rng.integers(0, 4))
        full = K.dtw_pair(a, b, radius, 0.0, False)
        lower, upper = K.envelope(b, a.shape[0], radius)
        terms = np.empty(a.shape[0])
        K._keogh_terms(a, lower, upper, -1, terms, 0, a.shape[1], np.inf)
        tail = np.append(np.cumsum(terms[::-1])[::-1], 0.0)
        ub = full * (1 + 1e-9)
        m = b.shape[0]
        buffers = np.empty(m), np.empty(m), np.empty(m)
        bt = np.ascontiguousarray(b.T)
        got = K._dtw_rows(a, bt, 0, m, 0, a.shape[1], radius, ub, tail, *buffers)
        assert got == full


@pytest.mark.kernels
def test_kernel_nearest_template_equals_brute_force_with_ties(
    assert_nearest_is_row_min,
):
    rng = np.random.default_rng(27)
    from sksew.utils._trials import pack_trials

    for independent in (False, True):
        for radius in (-1, 0, 3):
            base = [rng.normal(size=(int(rng.integers(2, 12)), 2)) for _ in range(6)]
            templates = base + [base[1], base[4], base[1]]  # exact ties
            queries = [rng.normal(size=(int(rng.integers(2, 12)), 2)) for _ in range(8)]
            queries += [base[4], base[1]]  # distance-0 ties
            tv, to = pack_trials(templates)
            qv, qo = pack_trials(queries)
            assert_nearest_is_row_min(qv, qo, tv, to, radius, independent)


@pytest.mark.kernels
def test_kernel_nearest_template_per_pair_envelopes_equals_brute_force(
    monkeypatch, assert_nearest_is_row_min
):
    # Past _ENVELOPE_CACHE values (read by the Python caller, which sizes the
    # buffers), nearest_template recomputes the template envelopes per pair.
    from sksew.utils._trials import pack_trials

    monkeypatch.setattr(K, "_ENVELOPE_CACHE", 0)
    rng = np.random.default_rng(28)
    templates = [rng.normal(size=(int(rng.integers(2, 7)), 2)) for _ in range(4)]
    queries = [rng.normal(size=(int(rng.integers(2, 7)), 2)) for _ in range(3)]
    queries += [templates[2]]  # a distance-0 hit
    tv, to = pack_trials(templates)
    qv, qo = pack_trials(queries)
    for independent in (False, True):
        for radius in (0, 1, 3):
            assert_nearest_is_row_min(qv, qo, tv, to, radius, independent)


# --------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------
def test_dtw_nan_inside_series_raises():
    a = np.array([0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match=r"a is not a valid series: .*NaN at frame 1"):
        dtw(a, [0.0, 1.0])


def test_cdist_dtw_nan_inside_trial_raises():
    X = [np.zeros((4, 1)), np.array([[0.0], [np.nan], [1.0]])]
    with pytest.raises(ValueError, match=r"Trial 1 contains NaN at frame 1"):
        cdist_dtw(X)


def test_dtw_zero_length_series_raises():
    with pytest.raises(ValueError, match=r"b is not a valid series: .*no frames"):
        dtw(np.zeros((3, 1)), np.zeros((0, 1)))


def test_cdist_dtw_zero_length_trial_raises():
    with pytest.raises(ValueError, match=r"Trial 1 has no frames"):
        cdist_dtw([np.zeros((3, 2)), np.zeros((0, 2))])


def test_dtw_channel_mismatch_raises():
    with pytest.raises(ValueError, match=r"same number of channels; got 2 and 3"):
        dtw(np.zeros((4, 2)), np.zeros((4, 3)))


def test_cdist_dtw_channel_mismatch_raises():
    with pytest.raises(ValueError, match=r"X and Y must have the same number of chan"):
        cdist_dtw([np.zeros((4, 2))], [np.zeros((4, 1))])


def test_dtw_window_larger_than_series_raises():
    with pytest.raises(ValueError, match=r"window=9 frames is larger than the longe"):
        dtw(np.zeros(5), np.zeros(8), window=9)


@pytest.mark.parametrize(
    "window, exc, match",
    [
        (-1, ValueError, r"non-negative int; got window=-1"),
        (0.0, ValueError, r"must lie in \(0, 1\]; got window=0.0"),
        (1.5, ValueError, r"must lie in \(0, 1\]; got window=1.5"),
        ("3", TypeError, r"window must be an int \(frames\), a float in \(0, 1\]"),
        (True, TypeError, r"window must be an int"),
    ],
)
def test_dtw_bad_window_raises(window, exc, match):
    with pytest.raises(exc, match=match):
        dtw(np.zeros(5), np.zeros(5), window=window)


def test_dtw_bad_multivariate_raises():
    with pytest.raises(ValueError, match=r"multivariate must be one of"):
        dtw(np.zeros(5), np.zeros(5), multivariate="joint")


def test_lb_envelope_bad_n_frames_raises():
    with pytest.raises(ValueError, match=r"n_frames must be a positive int; got 0"):
        lb_envelope(np.zeros(5), n_frames=0)


@pytest.mark.parametrize("n_jobs", [None, 1, 2, 3, -1, -2])
@pytest.mark.parametrize(
    "context", [{}, {"n_jobs": 3}, {"backend": "threading", "n_jobs": -1}]
)
def test_dtw_threads_count_as_joblib_under_its_own_backends(n_jobs, context):
    import joblib

    from sksew.metrics._dtw import _n_threads

    with joblib.parallel_config(**context):
        assert _n_threads(n_jobs) == joblib.effective_n_jobs(n_jobs)


def test_dtw_blocks_stay_local_under_a_foreign_joblib_backend():
    # Under dask's or ray's context the folds are the tasks; the millisecond
    # DTW blocks run in local threads instead of going back to the scheduler.
    import joblib
    from joblib._parallel_backends import ThreadingBackend

    from sksew.metrics._dtw import _n_threads

    calls = []

    class RecordingBackend(ThreadingBackend):  # stands for dask's or ray's
        def configure(self, *args, **kwargs):
            calls.append("configure")
            return super().configure(*args, **kwargs)

    joblib.register_parallel_backend("sksew-recording", RecordingBackend)
    rng = np.random.default_rng(28)
    X = rng.normal(size=(8, 20))
    with joblib.parallel_backend("sksew-recording", n_jobs=-1):
        assert _n_threads(None) == 1
        assert _n_threads(3) == 3
        assert _n_threads(-1) == joblib.cpu_count()
        got = cdist_dtw(X, n_jobs=2)
    assert calls == []
    assert_array_equal(got, cdist_dtw(X))


@pytest.mark.kernels
def test_kernel_reverse_keogh_is_a_lower_bound_and_matches_reference():
    rng = np.random.default_rng(27)
    for _ in range(100):
        a, b = random_pair(rng, max_len=15)
        full = K.dtw_pair(a, b, -1, 0.0, False)
        lo, hi = a.min(axis=0), a.max(axis=0)
        bt = np.ascontiguousarray(np.vstack([b, b]).T)  # b at columns m..2m-1
        m = b.shape[0]
        got = K._keogh_reverse(bt, m, m, lo, hi)
        ref = (np.maximum(np.maximum(b - hi, lo - b), 0.0) ** 2).sum()
        assert got == pytest.approx(ref, rel=1e-12, abs=1e-300)
        assert got <= full * (1 + 1e-12)


@pytest.mark.kernels
def test_kernel_argsort_is_stable_with_ties():
    rng = np.random.default_rng(28)
    # Ranked whole (n <= 96), or ranked in runs of 16 and merged (an odd
    # number of runs, a short last run, powers of two).
    for n in (0, 1, 2, 7, 16, 17, 64, 67, 96, 97, 128, 270, 513):
        for spread in (5, 10**6):
            keys = rng.integers(0, spread, n).astype(np.float64)
            keys[rng.random(n) < 0.1] = np.inf
            expected = np.argsort(keys, kind="stable")
            idx, tmp = np.empty(n + 3, np.int64), np.empty(n + 3, np.int64)
            ka, kb = np.empty(n + 3), np.empty(n + 3)
            got = K._argsort_into(keys, idx, tmp, ka, kb)
            np.testing.assert_array_equal(got, expected)
