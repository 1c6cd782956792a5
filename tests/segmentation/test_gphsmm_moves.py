"""The incremental class moves of the GP-HSMM against the brute-force search."""

import copy
import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sksew.metrics import frame_accuracy_score
from sksew.segmentation import GPHSMMSegmenter
from sksew.segmentation._gp import gp_log_evidence, index_kernel
from sksew.segmentation._gphsmm_gibbs import (
    EPS,
    GibbsChain,
    SamplerSettings,
    Segments,
    _count_log_prob,
    _relabel_counts,
)
from sksew.segmentation._gphsmm_moves import (
    N_SHIFT_PAIRS,
    MoveSearch,
    _class_masks,
    log_evidence_stack,
    merge_count_gains,
    pooled_evidence_bound,
)
from sksew.segmentation._gphsmm_split import SplitSearch


def _brute_force_moves(chain):
    """The moves of ``GibbsChain.merge_classes`` by brute force (the reference).

    Every candidate's joint is recomputed from its statistics: ``O(C^3)`` GP
    solves per move. Returns the number of moves made.
    """
    pk = chain._packed_segments()
    lengths = pk.lengths(pk.starts)
    stats = chain.packed_stats(pk, pk.starts, lengths, pk.classes)
    current, evidence = chain._log_joint_of(pk, lengths, stats)
    n_moves = 0
    for _ in range(chain.settings.n_classes * 2):
        reference = (stats, evidence)
        active = np.flatnonzero(stats.counts.sum(axis=1) > 0)
        best, chosen = current + 1e-9 * max(1.0, abs(current)), None
        for a in active:
            for b in active:
                for delta in range(-2, 3):
                    if a == b and delta == 0:
                        continue
                    moved = pk.moved(b, a, delta)
                    if moved is None:
                        continue
                    cand = chain._candidate_stats(pk, lengths, stats, moved, b, a)
                    value, cand_ev = chain._log_joint_of(pk, moved[1], cand, reference)
                    if value > best:
                        best, chosen = value, (moved, cand, cand_ev)
        if chosen is None:
            break
        (starts, lengths, classes), stats, evidence = chosen
        pk.starts, pk.classes = starts, classes
        current = best
        n_moves += 1
    if n_moves:
        chain._set_moved(pk, lengths, stats)
    return n_moves


def _chain(units_task, seed, n_classes, n_sequences=2, sweeps=1):
    X, _ = units_task(seed, n_sequences=n_sequences)
    model = GPHSMMSegmenter(
        n_classes, min_length=4, max_length=10, mean_length=7, use_velocity=False
    )
    model._resolve_settings(None)
    trials, _ = model._check_input(X, reset=True)
    trials = model._prepare(trials)
    model._fit_scaling(trials)
    settings = SamplerSettings(
        n_classes=n_classes,
        min_length=model.min_length_,
        max_length=model.max_length_,
        mean_length=model.mean_length_,
        theta=model._check_theta(),
        beta=10.0,
        variance_as_std=False,
        max_iter=5,
        tol=0.0,
        block_length=1000,
        merge_classes=True,
    )
    chain = GibbsChain(model._features(trials), model._bounds(trials), settings, seed)
    chain.initialise()
    for _ in range(sweeps):
        chain.sweep()
    return chain


def _search(chain, n_shift_pairs=None):
    pk = chain._packed_segments()
    lengths = pk.lengths(pk.starts)
    stats = chain.packed_stats(pk, pk.starts, lengths, pk.classes)
    return MoveSearch(chain, pk, lengths, stats, EPS, n_shift_pairs=n_shift_pairs)


def _full_gain(chain, search, key):
    """Change of the joint by the brute-force path (full recomputation)."""
    dst, src, delta = key
    pk, lengths, stats = search.pk, search.lengths, search.stats
    current, _ = chain._log_joint_of(pk, lengths, stats)
    moved = pk.moved(src, dst, delta)
    if moved is None:
        return -np.inf, current
    cand = chain._candidate_stats(pk, lengths, stats, moved, src, dst)
    value, _ = chain._log_joint_of(pk, moved[1], cand)
    return value - current, current


def test_log_evidence_stack_equals_gp_log_evidence():
    rng = np.random.default_rng(0)
    kernel = index_kernel(12, [1.0, 1.0, 0.0, 16.0 / 144])
    counts = rng.integers(0, 4, size=(5, 12)).astype(float)
    counts[0] = 0.0  # an empty class
    sums = rng.normal(size=(5, 12, 3)) * counts[:, :, None]
    sumsq = (sums**2).sum(axis=2) / np.maximum(counts, 1) + counts
    got = log_evidence_stack(counts, sums, sumsq, kernel, 7.0)
    want = [
        gp_log_evidence(c, s, q, kernel, 7.0) for c, s, q in zip(counts, sums, sumsq)
    ]
    assert got[0] == 0.0
    assert_allclose(got, want, rtol=1e-12)


@pytest.mark.kernels
def test_compiled_evidence_batch_equals_gp_log_evidence():
    from sksew.segmentation._gphsmm_moves_kernels import log_evidence_batch

    rng = np.random.default_rng(1)
    kernel = index_kernel(25, [1.0, 1.0, 0.0, 16.0 / 625])
    counts = rng.integers(0, 4, size=(4, 25)).astype(float)
    counts[2] = 0.0  # an empty class
    sums = rng.normal(size=(4, 25, 2)) * counts[:, :, None]
    sumsq = (sums**2).sum(axis=2) / np.maximum(counts, 1) + counts
    got = log_evidence_batch(counts, sums, sumsq, kernel, 3.0)
    want = [
        gp_log_evidence(c, s, q, kernel, 3.0) for c, s, q in zip(counts, sums, sumsq)
    ]
    assert got[2] == 0.0
    assert_allclose(got, want, rtol=1e-12)
    assert_allclose(
        got, log_evidence_stack(counts, sums, sumsq, kernel, 3.0), rtol=1e-12
    )


def _row_by_row_evidence(counts, sums, sumsq, kernel, beta):
    """``log_evidence_batch`` as first written, in Python: the Cholesky
    factor and the solve row by row, each entry's terms in the order of t
    (the reference of the compiled kernel's column-by-column factor)."""
    n_features = sums.shape[2]
    out = []
    for c, sm, sq in zip(counts, sums, sumsq):
        idx = np.flatnonzero(c > 0).tolist()
        m = len(idx)
        if m == 0:
            out.append(0.0)
            continue
        chol = [[float(kernel[idx[u], idx[v]]) for v in range(u + 1)] for u in range(m)]
        log_det = 0.0
        for u in range(m):
            chol[u][u] += 1.0 / (beta * c[idx[u]])
            for v in range(u + 1):
                s = chol[u][v]
                for t in range(v):
                    s -= chol[u][t] * chol[v][t]
                if u == v:
                    chol[u][u] = math.sqrt(s)
                    log_det += 2.0 * math.log(chol[u][u])
                else:
                    chol[u][v] = s / chol[v][v]
        quad = 0.0
        for d in range(n_features):
            z = []
            for u in range(m):
                s = sm[idx[u], d] / c[idx[u]]
                for t in range(u):
                    s -= chol[u][t] * z[t]
                z.append(s / chol[u][u])
                quad += z[u] * z[u]
        within, scatter = 0.0, 0.0
        log_noise = math.log(2.0 * math.pi / beta)
        for u in range(m):
            n_u = c[idx[u]]
            mean_sq = 0.0
            for d in range(n_features):
                mu = sm[idx[u], d] / n_u
                mean_sq += mu * mu
            sc = sq[idx[u]] - n_u * mean_sq
            if sc > 0.0:
                scatter += sc
            within += -0.5 * n_features * (
                n_u - 1.0
            ) * log_noise - 0.5 * n_features * math.log(n_u)
        value = (
            -0.5 * (quad + n_features * (log_det + m * math.log(2.0 * math.pi)))
            + within
        )
        out.append(value - 0.5 * beta * scatter)
    return np.array(out)


@pytest.mark.kernels
def test_compiled_evidence_batch_equals_row_by_row_to_the_last_bit():
    """The column-by-column factor (four rows at once) changes the order in
    which entries are computed, not the arithmetic of any entry: the same
    bits as the row-by-row factorisation, at sizes around the block of four."""
    from sksew.segmentation._gphsmm_moves_kernels import log_evidence_batch

    rng = np.random.default_rng(7)
    for n_index, n_features in ((1, 1), (5, 2), (11, 1), (40, 3)):
        kernel = index_kernel(n_index, [1.0, 1.0, 0.0, 16.0 / n_index**2])
        counts = rng.integers(0, 5, size=(6, n_index)).astype(float)
        counts[1] = 0.0  # an empty class
        counts[2] = rng.integers(1, 5, size=n_index)  # every index seen
        sums = rng.normal(size=(6, n_index, n_features)) * counts[:, :, None]
        sumsq = (sums**2).sum(axis=2) / np.maximum(counts, 1) + counts
        got = log_evidence_batch(counts, sums, sumsq, kernel, 5.0)
        want = _row_by_row_evidence(counts, sums, sumsq, kernel, 5.0)
        assert np.array_equal(got.view(np.int64), want.view(np.int64))


@pytest.mark.parametrize("n_classes", [5, 63, 64, 130])
def test_class_masks_are_the_sets_of_classes(n_classes):
    """The dependency masks of the moves: bit ``c`` of row ``r`` set exactly
    for ``which[r, c]``, below and above 64 classes."""
    which = np.random.default_rng(n_classes).random((6, n_classes)) < 0.3
    which[0] = False
    which[1, -1] = True
    want = [sum(1 << int(c) for c in np.flatnonzero(row)) for row in which]
    assert _class_masks(which) == want
    assert all(type(m) is int for m in _class_masks(which))


def test_merge_count_gains_closed_form():
    rng = np.random.default_rng(1)
    trans = rng.integers(0, 5, size=(6, 6)).astype(float)
    trans[4] = trans[:, 4] = 0.0  # class 4 is empty
    start = rng.integers(0, 3, size=6).astype(float)
    end = rng.integers(0, 3, size=6).astype(float)
    start[4] = end[4] = 0.0
    active = np.array([0, 1, 2, 3, 5])
    gains = merge_count_gains(trans, start, end, active, EPS)
    base = _count_log_prob(trans, start, end)
    for i, x in enumerate(active):
        for j, y in enumerate(active):
            if i == j:
                continue
            merged = _count_log_prob(*_relabel_counts(trans, start, end, y, x))
            assert_allclose(gains[i, j], merged - base, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_incremental_gains_equal_full_recomputation(units_task, seed):
    """Every candidate of every round, cached or not, to 1e-9 of the joint."""
    chain = _chain(units_task, seed, n_classes=6)
    search = _search(chain, n_shift_pairs=None)
    for _ in range(3):
        gains = search.gains()
        assert len(gains) > 0
        for key, gain in gains.items():
            full, current = _full_gain(chain, search, key)
            if np.isinf(full):
                assert gain == -np.inf, key
            else:
                assert abs(gain - full) <= 1e-9 * max(1.0, abs(current)), key
        key, _ = search.best(-np.inf)
        search.apply(key, chain._candidate_stats)


@pytest.mark.parametrize(
    "seed, n_classes",
    [
        (0, 4),
        (1, 6),
        pytest.param(3, 8, marks=pytest.mark.slow),
        pytest.param(4, 10, marks=pytest.mark.slow),
    ],
)
def test_moves_equal_brute_force(units_task, seed, n_classes):
    chain = _chain(units_task, seed, n_classes=n_classes)
    fast, brute = copy.deepcopy(chain), copy.deepcopy(chain)
    n_fast = fast.merge_classes(split=False)
    n_brute = _brute_force_moves(brute)
    assert n_fast == n_brute > 0
    for a, b in zip(fast.segs, brute.segs):
        assert_allclose(a.starts, b.starts)
        assert_allclose(a.lengths, b.lengths)
        # The same partition (a merge may keep either name of the pair).
        pairs = set(zip(a.classes.tolist(), b.classes.tolist()))
        assert (
            len(pairs) == len(set(a.classes.tolist())) == len(set(b.classes.tolist()))
        )
    assert_allclose(fast.log_joint(), brute.log_joint(), rtol=1e-12)


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_upper_bound_leaves_classes_empty(units_task):
    """Bound 8 on 3 true shapes: 3 classes used, the empty ones never entered."""
    X, y = units_task(0, n_sequences=3)
    model = GPHSMMSegmenter(
        8,
        min_length=4,
        max_length=10,
        mean_length=7,
        use_velocity=False,
        max_iter=10,
        n_init=1,
        random_state=0,
    ).fit(X)
    live = model.class_counts_.sum(axis=1) > 0
    assert model.n_classes_used_ == np.count_nonzero(live) == 3
    assert_allclose(model.transition_matrix_[:, ~live], 0.0)
    assert_allclose(model.start_probability_[~live], 0.0)
    assert_allclose(model.end_probability_[~live], 0.0)
    assert_allclose(model.transition_matrix_.sum(axis=1), 1.0)
    assert_allclose(model.start_probability_.sum(), 1.0)
    predicted = np.concatenate([np.ravel(lab) for lab in model.predict(X)])
    used = np.unique(np.concatenate([predicted, *model.labels_]))
    assert set(used.tolist()) <= set(np.flatnonzero(live).tolist())
    assert np.isfinite(model.score(X))
    assert frame_accuracy_score(y, model.labels_) >= 0.9


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_merge_free_model_uses_what_it_fills(units_task):
    X, _ = units_task(1, n_sequences=2)
    model = GPHSMMSegmenter(
        4, min_length=4, max_length=10, use_velocity=False, merge_classes=False,
        max_iter=3, n_init=1, random_state=0,
    ).fit(X)  # fmt: skip
    assert model.n_classes_used_ == np.count_nonzero(model.class_counts_.sum(axis=1))


@pytest.mark.parametrize("seed", [0, 2])
def test_vectorised_shifts_equal_moved(units_task, seed):
    """Every shift of every class at once, row by row as ``moved`` has it:
    the bound-keeping version (segments dropped included) or none."""
    chain = _chain(units_task, seed, n_classes=6)
    search = _search(chain)
    pk, lengths = search.pk, search.lengths
    classes = np.unique(pk.classes)
    srcs = np.repeat(classes, 5)
    deltas = np.tile(np.arange(-2, 3), len(classes))
    starts, new_lengths, found = search._moved_all(srcs, deltas)
    n_dropped = 0
    for row, (src, delta) in enumerate(zip(srcs, deltas)):
        moved = pk.moved(src, src, delta, lengths)
        assert found[row] == (moved is not None), (src, delta)
        if moved is None:
            assert_allclose(starts[row], pk.starts)
            assert_allclose(new_lengths[row], lengths)
            continue
        assert_allclose(starts[row], moved[0])
        assert_allclose(new_lengths[row], moved[1])
        movable = np.count_nonzero((pk.classes == src) & ~pk.first)
        n_dropped += delta != 0 and np.count_nonzero(moved[0] != pk.starts) < movable
    # The case exercises the bounds: some shifts drop segments.
    assert n_dropped > 0


@pytest.mark.kernels
@pytest.mark.parametrize("seed", [0, 2])
def test_compiled_shift_rows_equal_numpy_to_the_last_bit(units_task, seed):
    """The kernel ``shifted_segments`` gives the NumPy path's moved segments,
    and so the same rows and row statistics, exactly (the compiled moves
    score the same rows), including shifts that drop segments or have no
    bound-keeping version."""
    chain = _chain(units_task, seed, n_classes=6)
    search = _search(chain)
    classes = np.unique(search.pk.classes)
    srcs = np.repeat(classes, 5).astype(np.int64)
    deltas = np.tile(np.arange(-2, 3), len(classes)).astype(np.int64)
    numpy_rows = search._shift_rows(srcs, deltas, compiled=False)
    compiled_rows = search._shift_rows(srcs, deltas, compiled=True)
    found = numpy_rows[2]
    assert found.any() and not found.all()
    for got, want in zip(compiled_rows[:-1], numpy_rows[:-1]):
        np.testing.assert_array_equal(got, want)
    assert numpy_rows[-1][0].shape[0] > len(classes)  # predecessors' rows too
    for got, want in zip(compiled_rows[-1], numpy_rows[-1]):
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


@pytest.mark.parametrize("seed", [0, 2])
def test_shift_rows_equal_the_moved_statistics_to_the_last_bit(units_task, seed):
    """Each row of every shift is the statistics the chain's own update gives
    that class once the shift is made (``_candidate_stats``), bit for bit:
    the rows are summed as the move itself sums them."""
    chain = _chain(units_task, seed, n_classes=6)
    search = _search(chain)
    pk, lengths, stats = search.pk, search.lengths, search.stats
    classes = np.unique(pk.classes)
    srcs = np.repeat(classes, 4).astype(np.int64)
    deltas = np.tile(np.array([-2, -1, 1, 2]), len(classes)).astype(np.int64)
    rows = search._shift_rows(srcs, deltas, compiled=False)
    found, row_base, row_class = rows[2], rows[6], rows[7]
    counts, sums, sumsq = rows[-1]
    n_checked = 0
    for b in np.flatnonzero(found):
        src, delta = int(srcs[b]), int(deltas[b])
        moved = pk.moved(src, src, delta, lengths)
        after = chain._candidate_stats(pk, lengths, stats, moved, src, src)
        for r in np.flatnonzero(row_base == b):
            c = row_class[r]
            for got, want in ((counts, after.counts), (sums, after.sums)):
                assert np.array_equal(got[r].view(np.uint64), want[c].view(np.uint64))
            assert np.array_equal(
                sumsq[r].view(np.uint64), after.sumsq[c].view(np.uint64)
            )
            n_checked += 1
    assert n_checked > len(classes)  # the predecessors' rows too


@pytest.mark.parametrize("seed", [0, 2])
def test_shift_applied_from_its_rows_equals_the_full_update(units_task, seed):
    """A pure shift scored in the current state is applied from the rows it
    was scored on (segments, statistics, evidence): the same state, bit for
    bit, as the chain's own update with the evidence recomputed."""
    chain = _chain(units_task, seed, n_classes=6)
    reused, full = _search(chain), _search(chain)
    n_reused = 0
    for _ in range(6):
        key, _ = reused.best(-np.inf)
        assert full.best(-np.inf)[0] == key
        n_reused += key in reused._rows
        full._rows = {}  # the full path: moved, _candidate_stats, evidence
        reused.apply(key, chain._candidate_stats)
        full.apply(key, chain._candidate_stats)
        for got, want in zip(
            (reused.pk.starts, reused.pk.classes, reused.lengths, *reused.stats),
            (full.pk.starts, full.pk.classes, full.lengths, *full.stats),
        ):
            assert np.array_equal(got, want)
        for got, want in zip(reused.stats[:3], full.stats[:3]):
            assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
        assert np.array_equal(
            reused.evidence.view(np.uint64), full.evidence.view(np.uint64)
        )
    assert n_reused > 0


@pytest.mark.parametrize("seed", [0, 1])
def test_merge_and_shift_gains_from_the_shared_shift(units_task, seed):
    """Every merge-and-shift gain, built from its ``(src, delta)`` shift, to
    1e-9 of a full recomputation; ``dst`` both among the classes the shift
    changes and not."""
    chain = _chain(units_task, seed, n_classes=6)
    search = _search(chain)
    pk, lengths = search.pk, search.lengths
    active = np.flatnonzero(search.stats.counts.sum(axis=1) > 0)
    keys = [(int(a), int(b), d) for a in active for b in active for d in (-2, -1, 1, 2)]
    gains = search._shift_gains(keys)  # without the count term
    st = search.stats
    base = _count_log_prob(st.trans, st.start, st.end)
    kinds = set()
    for key, gain in zip(keys, gains):
        full, current = _full_gain(chain, search, key)
        if np.isinf(full):
            assert gain == -np.inf, key
            continue
        dst, src, delta = key
        if dst != src:
            gain += _count_log_prob(*_relabel_counts(*st[3:], src, dst)) - base
        assert abs(gain - full) <= 1e-9 * max(1.0, abs(current)), key
        if dst != src:
            shift = pk.moved(src, src, delta, lengths)
            changed = (shift[0] != pk.starts) | (shift[1] != lengths)
            kinds.add(bool(np.any(pk.classes[changed] == dst)))
    assert kinds == {True, False}


def test_pooled_evidence_bound_is_an_upper_bound():
    """At least the pooled evidence, for close and far pairs, and tight when
    the GP has nothing left to explain (the same frames twice, noise-free)."""
    rng = np.random.default_rng(3)
    kernel = index_kernel(12, [1.0, 1.0, 0.0, 16.0 / 144])
    counts = rng.integers(0, 5, size=(2, 8, 12)).astype(float)
    counts[:, :, :4] = np.maximum(counts[:, :, :4], 1.0)
    sums = rng.normal(size=(2, 8, 12, 2)) * counts[..., None]
    sums[1, :4] = (
        sums[0, :4] / np.maximum(counts[0, :4], 1)[..., None] * counts[1, :4, :, None]
    )
    sumsq = (sums**2).sum(axis=3) / np.maximum(counts, 1) + 0.1 * counts
    bound = pooled_evidence_bound(
        counts[0], sums[0], sumsq[0], counts[1], sums[1], sumsq[1], 7.0
    )
    pooled = log_evidence_stack(
        counts[0] + counts[1], sums[0] + sums[1], sumsq[0] + sumsq[1], kernel, 7.0
    )
    assert np.all(bound >= pooled)
    # The scatter between the two classes' means enters: far pairs bound lower.
    far = pooled_evidence_bound(
        counts[0], sums[0], sumsq[0], counts[1], sums[1] + 3 * counts[1][..., None],
        sumsq[1], 7.0,
    )  # fmt: skip
    assert np.all(far < bound)


@pytest.mark.parametrize("seed", [0, 1])
def test_bounds_of_unscored_moves_exceed_their_gains(units_task, seed):
    """A floor above every gain leaves every merge-and-shift unscored; each
    bound (plus count gain) is at least its exact gain."""
    chain = _chain(units_task, seed, n_classes=6)
    exact = _search(chain).gains()
    search = _search(chain)
    pruned = search.gains(floor=np.inf)
    # (A merge-and-shift without a bound-keeping version is -inf, scored.)
    variants = [
        k for k in exact if k[0] != k[1] and k[2] != 0 and np.isfinite(exact[k])
    ]
    assert variants and not set(variants) & set(pruned)
    st = search.stats
    base = _count_log_prob(st.trans, st.start, st.end)
    n_finite = 0
    for key in variants:
        dst, src, _ = key
        count = _count_log_prob(*_relabel_counts(*st[3:], src, dst)) - base
        assert search._bounds[key][0] + count >= exact[key] - 1e-9, key
        n_finite += 1
    assert n_finite > 0
    # Everything else is scored, and equal to the exhaustive search.
    for key, gain in pruned.items():
        assert gain == pytest.approx(exact[key], rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("seed, n_classes", [(0, 6), (1, 8), (2, 5)])
def test_pruned_search_takes_the_moves_of_the_exhaustive_one(
    units_task, seed, n_classes
):
    """Round by round, ``best`` (which prunes) picks what the maximum over
    every exactly scored candidate picks, with the same gain; some rounds
    leave candidates unscored."""
    chain = _chain(units_task, seed, n_classes=n_classes)
    search = _search(chain, n_shift_pairs=N_SHIFT_PAIRS)
    n_unscored = 0
    for _ in range(6):
        threshold = 1e-9
        every = copy.deepcopy(search).gains()
        key, gain = search.best(threshold)
        n_unscored += len(every) - len(search.gains(floor=threshold))
        best_key = max(every, key=lambda k: (every[k], -k[0], -k[1], -k[2]))
        if not every[best_key] > threshold:
            assert key is None
            break
        assert key == best_key
        assert gain == pytest.approx(every[best_key], rel=1e-12, abs=1e-9)
        search.apply(key, chain._candidate_stats)
    assert n_unscored > 0


@pytest.mark.parametrize("seed, n_classes", [(1, 5), (2, 8)])
def test_pure_merges_left_out_cannot_matter(units_task, seed, n_classes):
    """The pure merges ``gains(floor)`` leaves unsolved are below the floor
    and below every pure merge ranked for its merge-and-shift variants (the
    best ``max(N_SHIFT_PAIRS, L)`` of the exhaustive search are all solved),
    round by round; some are left out."""
    chain = _chain(units_task, seed, n_classes=n_classes)
    search = _search(chain, n_shift_pairs=N_SHIFT_PAIRS)
    n_left, n_ranked_cases = 0, 0
    for _ in range(6):
        threshold = 1e-9
        every = copy.deepcopy(search).gains()
        pruned = copy.deepcopy(search).gains(floor=threshold)
        merges = {k: g for k, g in every.items() if k[2] == 0 and k[0] != k[1]}
        n_used = int(np.count_nonzero(search.stats.counts.sum(axis=1) > 0))
        n_top = max(N_SHIFT_PAIRS, n_used)
        ranked = sorted(merges, key=lambda k: (-merges[k], k[0], k[1]))[:n_top]
        n_ranked_cases += len(merges) > n_top
        if len(merges) > n_top:
            assert set(ranked) <= set(pruned)
            # Even above every gain, the ranked pairs are solved.
            assert set(ranked) <= set(copy.deepcopy(search).gains(floor=np.inf))
        left = set(merges) - set(pruned)
        best = max([threshold, *pruned.values()])
        for key in left:
            assert merges[key] < best
            if len(merges) > n_top:
                assert merges[key] < merges[ranked[-1]]
        for key, gain in pruned.items():
            assert gain == pytest.approx(every[key], rel=1e-12, abs=1e-9)
        n_left += len(left)
        key, _ = search.best(threshold)
        if key is None:
            break
        search.apply(key, chain._candidate_stats)
    assert n_left > 0
    assert n_ranked_cases > 0 or n_classes <= 5


# -- split moves ----------------------------------------------------------------
# Three motions of 8 frames; in the constructed trials A is always followed by B.
_MOTIONS = {
    "A": 1.5 * np.sin(np.linspace(0.0, np.pi, 8)),
    "B": np.linspace(1.0, -1.0, 8),
    "C": -1.5 * np.sin(np.linspace(0.0, np.pi, 8)) + 0.5,
}


def _constructed(order, segment_classes, n_trials=6, seed=0):
    """Trials of the motions in `order` (repeated), and a chain loaded with
    the segmentation `segment_classes(trial)`: a list of ``(n_motions,
    class)`` per segment, covering `order` in turn."""
    rng = np.random.default_rng(seed)
    X, truth = [], []
    for _ in range(n_trials):
        frames = np.concatenate([_MOTIONS[m] for m in order * 2])
        X.append((frames + 0.05 * rng.normal(size=frames.shape))[:, None])
        truth.append(np.repeat([ord(m) for m in order * 2], 8))
    model = GPHSMMSegmenter(
        3, min_length=4, max_length=20, mean_length=8, use_velocity=False
    )
    model._resolve_settings(None)
    trials, _ = model._check_input(X, reset=True)
    trials = model._prepare(trials)
    model._fit_scaling(trials)
    settings = SamplerSettings(
        n_classes=3, min_length=model.min_length_, max_length=model.max_length_,
        mean_length=model.mean_length_, theta=model._check_theta(), beta=10.0,
        variance_as_std=False, max_iter=5, tol=0.0, block_length=1000,
        merge_classes=True,
    )  # fmt: skip
    chain = GibbsChain(model._features(trials), model._bounds(trials), settings, 0)
    segments = []
    for t in range(n_trials):
        spec = segment_classes(t)
        lengths = np.array([8 * n for n, _ in spec])
        starts = np.r_[0, np.cumsum(lengths)[:-1]]
        classes = np.array([c for _, c in spec])
        segments.append(Segments(starts, lengths, classes))
    chain.load(segments)
    return chain, truth


def _two_in_one_segment(t):
    # A+B as one segment of class 0; C alternates between classes 1 and 2.
    return [(2, 0), (1, 1 + t % 2), (2, 0), (1, 2 - t % 2)]


def _two_in_one_class(t):
    # A and B both class 0; C alternates between classes 1 and 2.
    return [(1, 0), (1, 0), (1, 1 + t % 2), (1, 0), (1, 0), (1, 2 - t % 2)]


def _correct(t):
    return [(1, 0), (1, 1), (1, 2)] * 2


def _split_search(chain):
    return SplitSearch(chain, _search(chain, n_shift_pairs=N_SHIFT_PAIRS), None)


def _case_id(case):
    # By name: a function's repr holds its address, which differs between
    # processes (pytest-xdist workers must collect the same ids).
    return getattr(case, "__name__", str(case))


@pytest.mark.parametrize(
    "case", [_two_in_one_segment, _two_in_one_class, "units"], ids=_case_id
)
def test_split_gains_equal_full_recomputation(units_task, case):
    """Every split proposal's gain to 1e-9 of the joint recomputed from
    scratch; the proposals are valid segmentations of the same frames."""
    if case == "units":
        chain = _chain(units_task, 0, n_classes=6)
    else:
        chain, _ = _constructed(["A", "B", "C"], case)
    # Every class long enough to be cut (the prior's mean only gates cuts;
    # the length prior itself stays the chain's `log_len`).
    chain.settings = replace(chain.settings, mean_length=0.0)
    split = _split_search(chain)
    pk, lengths = split.search.pk, split.search.lengths
    st = chain.packed_stats(pk, pk.starts, lengths, pk.classes)
    current, _ = chain._log_joint_of(pk, lengths, st)
    proposals = split.proposals()
    kinds = {name[0] for name, *_ in proposals}
    assert kinds == {"partition", "cut"}
    labels = np.concatenate(chain.labels())
    for name, new_pk, new_lengths in proposals:
        assert_allclose(new_pk.lengths(new_pk.starts), new_lengths)
        assert np.all(new_lengths >= new_pk.kmin) and np.all(new_lengths <= new_pk.kmax)
        # The segments tile the frames, as the current ones do.
        frames = np.concatenate(
            [np.arange(a, a + n) for a, n in zip(new_pk.starts, new_lengths)]
        )
        np.testing.assert_array_equal(frames, np.arange(len(labels)))
        full_stats = chain.packed_stats(
            new_pk, new_pk.starts, new_lengths, new_pk.classes
        )
        full, _ = chain._log_joint_of(new_pk, new_lengths, full_stats)
        # Only the classes the proposal touches recomputed, or every class:
        # the same statistics, to the last bit, and the same gain.
        gain, stats = split.gain(new_pk, new_lengths, split.touched(name))
        for got, want in zip(stats, full_stats):
            np.testing.assert_array_equal(got, want)
        assert gain == split.gain(new_pk, new_lengths)[0]
        assert abs(gain - (full - current)) <= 1e-9 * max(1.0, abs(current)), name


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_search_carried_over_a_split_equals_a_fresh_one(units_task, seed):
    """After a split the search keeps the evidence and cached gains of the
    classes the split leaves alone: every gain and every greedy move after
    it are a fresh search's, to the last bit."""
    chain = _chain(units_task, seed, n_classes=6)
    chain.settings = replace(chain.settings, mean_length=0.0)
    split = _split_search(chain)
    # Fill every cache of the search the split leaves (the chain's split
    # search finds them empty but for the pooled pairs; fuller is stricter).
    split.search.gains()
    # The best proposal, taken whatever its gain.
    move = split.best(-np.inf)
    _, pk, lengths, stats, _ = move
    # Each search moves its own segments (`apply` works in place).
    carried = split.search.carried(copy.deepcopy(pk), lengths.copy(), stats)
    # Pooled pairs of untouched classes were kept (the shifts read the class
    # before each moved segment, here nearly always a touched one).
    assert carried._merged
    fresh = MoveSearch(chain, pk, lengths, stats, EPS, n_shift_pairs=N_SHIFT_PAIRS)
    carried.n_shift_pairs = fresh.n_shift_pairs
    np.testing.assert_array_equal(carried.evidence, fresh.evidence)
    for _ in range(10):
        assert carried.gains() == fresh.gains()
        threshold = 1e-9
        key, gain = fresh.best(threshold)
        assert carried.best(threshold) == (key, gain)
        if key is None:
            break
        fresh.apply(key, chain._candidate_stats)
        carried.apply(key, chain._candidate_stats)


@pytest.mark.parametrize("case", [_two_in_one_segment, _two_in_one_class], ids=_case_id)
def test_split_move_leaves_the_mode(case):
    """Two motions in one class (or one segment) and one motion in two
    classes: the moves end at the true segmentation, through a split."""
    chain, truth = _constructed(["A", "B", "C"], case)
    no_split = copy.deepcopy(chain)
    before = chain.log_joint()
    assert chain.merge_classes() > 0
    assert chain.log_joint() > before
    assert frame_accuracy_score(truth, chain.labels()) == 1.0
    # Without the split the greedy moves cannot get there.
    no_split.merge_classes(split=False)
    assert frame_accuracy_score(truth, no_split.labels()) < 1.0


def test_split_move_leaves_a_correct_segmentation_untouched():
    chain, truth = _constructed(["A", "B", "C"], _correct)
    before = [seg.labels() for seg in chain.segs]
    assert _split_search(chain).best(1e-9) is None
    chain.merge_classes()
    for a, b in zip(before, chain.labels()):
        np.testing.assert_array_equal(a, b)


def test_split_move_is_deterministic_and_draws_nothing():
    chain, _ = _constructed(["A", "B", "C"], _two_in_one_segment)
    state = copy.deepcopy(chain.rng.bit_generator.state)
    twin = copy.deepcopy(chain)
    assert chain.merge_classes() == twin.merge_classes() > 0
    for a, b in zip(chain.segs, twin.segs):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    assert chain.rng.bit_generator.state == state


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
@pytest.mark.parametrize("split_classes", [True, False])
@pytest.mark.parametrize("coarse_factor", [1, 2])
def test_split_classes_reaches_every_chain(
    units_task, monkeypatch, split_classes, coarse_factor
):
    X, _ = units_task(0, n_sequences=2)
    seen = []
    merge = GibbsChain.merge_classes

    def spy(self, split=True):
        seen.append(split)
        return merge(self, split=split)

    monkeypatch.setattr(GibbsChain, "merge_classes", spy)
    GPHSMMSegmenter(
        3, min_length=4, max_length=10, mean_length=7, use_velocity=False,
        max_iter=3, tol=0.0, n_init=1, coarse_factor=coarse_factor,
        split_classes=split_classes, random_state=0,
    ).fit(X)  # fmt: skip
    # Rounds after sweeps 1, 2 and 3 (the last, which never splits).
    assert seen == [split_classes, split_classes, False]
