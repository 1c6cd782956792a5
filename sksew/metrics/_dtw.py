"""Dynamic time warping (DTW) distances and lower bounds between trials."""

import functools
import threading
import time
from numbers import Integral, Real

import numpy as np
from joblib import cpu_count
from joblib.parallel import get_active_backend

from sksew.metrics import _dtw_kernels as _k
from sksew.utils._threads import run_blocks
from sksew.utils._trials import check_trials, pack_trials, trial_offsets

__all__ = ["cdist_dtw", "dtw", "dtw_path", "lb_envelope", "lb_keogh"]

_MULTIVARIATE = ("dependent", "independent")


def _window_args(window, max_len):
    """Translate ``window`` into the kernels' ``(radius, frac)``.

    Parameters
    ----------
    window : int, float or None
        Sakoe-Chiba radius in frames (int), fraction of the longer length of
        each pair (float in (0, 1]), or ``None`` for no band.
    max_len : int
        Length of the longest trial involved.

    Returns
    -------
    radius : int
        Radius in frames, ``-1`` for no band or when ``frac`` is used.
    frac : float
        Fraction of the longer length, ``0.0`` when unused.
    """
    if window is None:
        return -1, 0.0
    if isinstance(window, bool | np.bool_):
        raise TypeError(
            "window must be an int (frames), a float in (0, 1] or None; got "
            f"{window!r}."
        )
    if isinstance(window, Integral):
        if window < 0:
            raise ValueError(
                f"window in frames must be a non-negative int; got window={window}."
            )
        if window > max_len:
            raise ValueError(
                f"window={window} frames is larger than the longest trial "
                f"({max_len} frames). Use window=None for no band, or a fraction "
                "of the length in (0, 1]."
            )
        return int(window), 0.0
    if isinstance(window, Real):
        if not 0.0 < window <= 1.0:
            raise ValueError(
                "window as a fraction of the length must lie in (0, 1]; got "
                f"window={window!r}."
            )
        return -1, float(window)
    raise TypeError(
        "window must be an int (frames), a float in (0, 1] or None; got "
        f"{type(window).__name__}."
    )


def _check_multivariate(multivariate):
    if multivariate not in _MULTIVARIATE:
        raise ValueError(
            f"multivariate must be one of {list(_MULTIVARIATE)}; got {multivariate!r}."
        )
    return multivariate == "independent"


def _check_series(x, name):
    """Validate one series as a trial ``(n_frames, n_channels)``."""
    try:
        (trial,) = check_trials(None, [x], reset=True)
    except ValueError as exc:
        raise ValueError(f"{name} is not a valid series: {exc}") from None
    return trial


def _check_collection(X, name):
    try:
        return check_trials(None, X, reset=True)
    except ValueError as exc:
        raise ValueError(f"{name} is not a valid trial collection: {exc}") from None


def _same_channels(d_a, d_b, name_a, name_b):
    if d_a != d_b:
        raise ValueError(
            f"{name_a} and {name_b} must have the same number of channels; got "
            f"{d_a} and {d_b}."
        )


def _n_threads(n_jobs):
    """Number of local threads for the DTW blocks.

    The kernels release the GIL, so the blocks run in threads of this
    process. A block takes milliseconds, too little to be worth sending to
    another process or machine. Under joblib's own backends ``n_jobs`` counts
    as usual. Under another backend's context (dask's, ray's), whose tasks are
    the outer level of parallelism, ``None`` means one thread and an int that
    many threads here, so that a ``GridSearchCV`` on a cluster does not send
    each fit's query blocks back to the scheduler.
    """
    if n_jobs == 1:
        return 1  # under every backend
    # One look-up of the backend (joblib.effective_n_jobs makes its own):
    # 20-25 us each on this serial path, cold after a kernel.
    backend, context_n_jobs = get_active_backend()
    if type(backend).__module__ == "joblib._parallel_backends":
        return backend.effective_n_jobs(context_n_jobs if n_jobs is None else n_jobs)
    if n_jobs is None:
        return 1
    return n_jobs if n_jobs > 0 else max(1, cpu_count() + 1 + n_jobs)


def _split_rows(n_rows, n_jobs, weights=None):
    """Row blocks for ``n_jobs`` workers (about ``_BLOCKS_PER_WORKER`` each).

    Without ``weights``, blocks of equal numbers of rows. With ``weights``
    (the expected cost of each row), guided blocks (:func:`_block_bounds`).
    Returns ``(n_workers, [(row0, row1), ...])``.
    """
    n_workers = _n_threads(n_jobs)
    bounds = _block_bounds(n_rows, weights, n_workers)
    return n_workers, list(zip(bounds[:-1], bounds[1:]))


# Blocks per worker: without weights, about this many of equal size; the
# guided blocks handed out from Python go down to 1 / (4 * this) of a share.
_BLOCKS_PER_WORKER = 4


def _block_bounds(n_rows, weights, n_workers, claimed=False):
    """The blocks' first rows and the end, a list of ints (``[0]`` for none).

    One block for one worker. Without ``weights``, about
    ``_BLOCKS_PER_WORKER`` blocks of equal numbers of rows per worker. With
    ``weights`` (the expected cost of each row), guided blocks: each takes a
    quarter of the remaining cost per worker, down to a sixteenth of a
    worker's share, so that the first blocks are large (little overhead) and
    the last ones small: each block goes to the first idle thread, and small
    last blocks leave little idle time when the true costs (those of a pruned
    search) differ from the expected ones. With ``claimed`` (blocks claimed
    inside a kernel, :func:`_run_claimed`, where a block costs one atomic
    add), down to one row's mean cost: the last blocks are single rows.
    """
    if n_rows <= 0:
        return [0]
    if n_workers == 1:
        return [0, n_rows]
    n_blocks = min(n_rows, _BLOCKS_PER_WORKER * n_workers)
    total = 0.0
    if weights is not None and n_blocks > 1:
        cum = np.cumsum(weights, dtype=np.float64)
        total = float(cum[-1])
    if not total > 0.0:
        bounds = np.linspace(0, n_rows, n_blocks + 1).round().astype(np.int64)
        return sorted(set(bounds.tolist()))
    # The blocks' ends in cost, in Python floats and ints (dozens): NumPy
    # calls cost 5-50 us each here, their Python cold after a kernel.
    if claimed:
        smallest = total / n_rows
    else:
        smallest = total / (4 * _BLOCKS_PER_WORKER * n_workers)
    targets = []
    done = 0.0
    while done < total * (1.0 - 1e-9):  # not one more block for a rounding
        done += max((total - done) / (4 * n_workers), smallest)
        targets.append(done)
    bounds = [0]
    # Row r ends a block when the cost of rows 0..r-1 reaches the target.
    for end in (np.searchsorted(cum, targets, side="left") + 1).tolist():
        end = min(end, n_rows)
        if end > bounds[-1]:
            bounds.append(end)
    bounds[-1] = n_rows
    return bounds


def _run_claimed(call, n_rows, weights, n_workers):
    """``call(bounds, claimed)`` once in each of ``n_workers`` threads.

    ``bounds`` (int64 starts of guided blocks of rows and the end,
    :func:`_block_bounds`) and ``claimed`` (the int64 count of blocks taken)
    are shared: each call is one kernel call that claims blocks until none is
    left (the kernels' ``_claim_block``), with no Python, nor GIL, between
    blocks. A thread that comes when every block is taken makes no call. The
    threads are the calling one and the kept workers
    (:func:`sksew.utils._threads.run_blocks`), local under every joblib
    backend (see :func:`_n_threads`).
    """
    bounds = _block_bounds(n_rows, weights, n_workers, claimed=True)
    bounds = np.array(bounds, dtype=np.int64)
    claimed = np.zeros(1, dtype=np.int64)

    def _thread():
        if claimed[0] < len(bounds) - 1:
            call(bounds, claimed)

    run_blocks(_thread, [()] * n_workers, n_workers)


def _one_block(lo, hi):
    """``(bounds, claimed)`` of a kernel call on rows ``lo <= i < hi`` alone."""
    return np.array([lo, hi], dtype=np.int64), np.zeros(1, dtype=np.int64)


# Per thread: while a probe of _nearest_probed runs, ``seconds`` sums the CPU
# time of its kernel calls (its way's time without the Python around them,
# which weighs more on a sample's few queries than on the rest of a search).
_probe = threading.local()
# The CPU time of the calling thread, whatever the other threads do.
_thread_clock = time.thread_time


def _probed_kernel(func):
    """``func``, its thread CPU time added to ``_probe.seconds`` during a probe."""

    @functools.wraps(func)
    def timed(*args):
        if getattr(_probe, "seconds", None) is None:
            return func(*args)
        c0 = _thread_clock()
        try:
            return func(*args)
        finally:
            _probe.seconds += _thread_clock() - c0

    return timed


# Searches and distance matrices of at most this many cells (the summed
# lengths of X times those of Y) are computed pair by pair by the full
# recursion (_dtw_kernels.cdist_rows), which compiles _dtw_rows and little
# else: the pruned 1-NN kernel compiles in about 4 s more of CPU on a cold
# cache and the lane kernel in 3 s more, while such a search takes at most a
# few milliseconds unpruned (about 2 ms at 2**19 cells). The answers are the
# same, bitwise (every kernel's cost of a pair is _dtw_rows').
_SMALL_CELLS = 1 << 19


def _small_search(x_frames, y_frames):
    """Whether X against Y, of these summed lengths, is small enough for
    :func:`_cdist_rows`."""
    return float(x_frames) * float(y_frames) <= _SMALL_CELLS


def _cdist_rows(xv, xo, yt, yo, radius, frac, independent, upper, exclude=None):
    """Accumulated costs of packed X against channel-major Y, pair by pair.

    One call of :func:`_dtw_kernels.cdist_rows` (buffers and output made
    here); ``upper``: X is Y, only the columns ``j > i`` (the rest is 0).
    With ``exclude`` (the int64 column each row skips, ``-1`` for none),
    for the nearest of each row only: costs above the row's minimum may be
    inf.
    """
    maxm = int(np.diff(yo).max())
    maxn = int(np.diff(xo).max())
    n = len(xo) - 1
    fw = np.empty(3 * maxm + maxn + 1)
    nearest = exclude is not None
    if nearest:
        out = np.full((n, len(yo) - 1), np.inf)
    else:
        out = np.zeros((n, len(yo) - 1))
        exclude = np.full(n, -1, dtype=np.int64)
    return _k.cdist_rows(
        xv, xo, yt, yo, radius, frac, independent, exclude, nearest, 0, n, upper, fw,
        out,
    )  # fmt: skip


def _nearest_small(qv, qo, tvt, to, radius, frac, independent, exclude):
    """Nearest template of each packed query, pair by pair with abandoning.

    The pruned search's answers for a small search (:func:`_small_search`):
    each query's smallest distance over the templates it does not exclude,
    the first of equal distances, index ``-1`` and cost inf when every cost
    is inf. Returns ``(index, cost)``.
    """
    cost = _cdist_rows(qv, qo, tvt, to, radius, frac, independent, False, exclude)
    idx = np.sqrt(cost).argmin(axis=1)
    best = cost[np.arange(len(idx)), idx]
    idx[best == np.inf] = -1
    return idx, best


def _row_weights(xo, yo, symmetric):
    """Cost of each row of a distance matrix, in cells (length products)."""
    xlen = np.diff(xo).astype(np.float64)
    ylen = np.diff(yo).astype(np.float64)
    if not symmetric:
        return xlen * ylen.sum()
    # Row i computes the columns j > i (chunks of lanes from (i + 1) // LANES).
    tail = np.concatenate([np.cumsum(ylen[::-1])[::-1], [0.0]])
    first = (np.arange(len(xlen)) + 1) // _k.LANES * _k.LANES
    return xlen * tail[np.minimum(first, len(ylen))]


def _lane_chunks(yv, yo, upper):
    """Y in chunks of ``LANES`` lanes for :func:`_dtw_kernels.cdist_block`.

    The trials go by increasing length (so that a chunk holds similar
    lengths), or in their order when ``upper`` (X is Y, sorted by length).
    Returns ``(yt, values, lengths, index)`` as the kernel takes them; made
    once per distance matrix and shared by its row blocks.
    """
    yt, padded, trial, lengths, index = _lane_layout(yv, yo, upper)
    return yt, _lane_values(padded, trial, 0, len(lengths)), lengths, index


def _lane_layout(yv, yo, upper):
    """What :func:`_lane_chunks` makes but the lanes' values.

    Returns ``(yt, padded, trial, lengths, index)``: the trials zero-padded to
    ``(n_y, width, d)`` (a view when they share one length) and the trial of
    each lane slot, from which :func:`_lane_values` makes the values of any
    run of chunks (each thread its own, in NumPy copies that release the GIL).
    """
    lanes = _k.LANES
    ylen = np.diff(yo)
    ny, d = len(ylen), yv.shape[1]
    order = np.arange(ny) if upper else np.argsort(ylen, kind="stable")
    n_chunks = -(-ny // lanes)
    slot = np.arange(n_chunks * lanes)
    trial = order[np.minimum(slot, ny - 1)]  # idle lanes repeat the last
    index = np.where(slot < ny, trial, -1).reshape(n_chunks, lanes)
    lengths = np.ascontiguousarray(ylen[trial].reshape(n_chunks, lanes))
    width = int(ylen.max())
    # The trials zero-padded to (ny, width, d) (a view when they share one
    # length), gathered slot by slot and turned lane-major in NumPy: a loop
    # over the slots took 1.4 us each, 2.8 ms for 2000 trials.
    if ylen.min() == width:
        padded = yv.reshape(ny, width, d)
    else:
        padded = np.zeros((ny, width, d))
        owner = np.repeat(np.arange(ny), ylen)
        padded[owner, np.arange(len(yv)) - yo[owner]] = yv
    yt = np.ascontiguousarray(yv.T)
    return yt, padded, trial, lengths, np.ascontiguousarray(index)


def _lane_values(padded, trial, c0, c1):
    """The lanes' values of chunks ``c0 <= c < c1`` (see :func:`_lane_layout`)."""
    lanes = _k.LANES
    _, width, d = padded.shape
    values = padded[trial[c0 * lanes : c1 * lanes]]
    values = values.reshape(c1 - c0, lanes, width, d).transpose(0, 3, 2, 1)
    return np.ascontiguousarray(values).reshape(c1 - c0, d, width * lanes)


def _cdist_buffers(width, max_n):
    """Work buffers of :func:`_dtw_kernels.cdist_block` (``width``: the
    chunks' longest trial of Y, ``max_n``: the longest row of X)."""
    lanes = _k.LANES
    fw = np.empty((3 * width + 4) * lanes + 3 * width + max_n + 1)
    return fw, np.empty(3 * lanes, dtype=np.int64)


@_probed_kernel
def _cdist_block(
    xv, xo, yv, yo, radius, frac, independent, lo, hi, upper, chunks=None,
    out=None, buffers=None, claims=None,
):  # fmt: skip
    """Accumulated costs of rows ``lo <= i < hi`` of X against Y (one kernel call).

    ``chunks`` from :func:`_lane_chunks` (made here when ``None``; some of
    its chunks only, to compute those columns); ``out`` of shape
    ``(hi - lo, n_y)`` receives the costs (made here when ``None``) and
    ``buffers`` are the kernel's (:func:`_cdist_buffers`, made here when
    ``None``). ``claims``: ``(bounds, claimed)`` shared by the threads of
    one matrix, blocks of rows from ``lo`` to ``hi`` that the call claims
    (see :func:`_dtw_kernels.cdist_block`); one block by default. Returns
    ``out``.
    """
    if chunks is None:
        chunks = _lane_chunks(yv, yo, upper)
    if buffers is None:
        width = chunks[1].shape[2] // _k.LANES
        max_n = int(np.diff(xo[lo : hi + 1]).max()) if hi > lo else 1
        buffers = _cdist_buffers(width, max_n)
    if out is None:
        out = np.zeros((hi - lo, len(yo) - 1))
    if claims is None:
        claims = _one_block(lo, hi)
    return _k.cdist_block(
        xv, xo, yv, yo, *chunks, radius, frac, independent, *claims, upper,
        *buffers, out,
    )  # fmt: skip


def _cdist_packed(xv, xo, yv, yo, radius, frac, independent, upper, n_jobs):
    """Accumulated DTW costs of packed X against packed Y, in row blocks.

    ``upper``: X is Y, only the columns ``j > i`` are computed (the rest is
    0). Blocks are balanced by their number of cells. Small ones
    (:func:`_small_search`) in one call, pair by pair.
    """
    if _small_search(xo[-1] - xo[0], yo[-1] - yo[0]):
        yt = np.ascontiguousarray(yv.T)
        return _cdist_rows(xv, xo, yt, yo, radius, frac, independent, upper)
    chunks = _lane_chunks(yv, yo, upper)
    n = len(xo) - 1
    width = chunks[1].shape[2] // _k.LANES
    max_n = int(np.diff(xo).max())
    out = np.zeros((n, len(yo) - 1))

    def _search(bounds, claimed):  # one per thread, into one output
        _cdist_block(
            xv, xo, yv, yo, radius, frac, independent, 0, n, upper, chunks, out,
            _cdist_buffers(width, max_n), (bounds, claimed),
        )  # fmt: skip

    _run_claimed(_search, n, _row_weights(xo, yo, upper), _n_threads(n_jobs))
    return out


def _pow2_scale(arrays):
    """Power of two ``s`` with ``max |s * x| < 1`` over the arrays.

    DTW is homogeneous, ``dtw(s a, s b) = s dtw(a, b)``, and scaling by a
    power of two is exact in floating point (short of underflow), so costs
    that overflow to inf are recomputed on scaled copies.
    """
    peak = max((float(np.max(np.abs(a))) for a in arrays if a.size), default=0.0)
    if peak == 0.0:
        return 1.0
    return float(np.ldexp(1.0, -int(np.frexp(peak)[1])))


def _cdist_distances(
    xs, ys, radius, frac, independent, n_jobs, _rescaled=False, packed=(None, None)
):
    """DTW distances of validated trials ``xs`` against ``ys`` (``None``: xs).

    Costs that overflow (values beyond about 1e154) are recomputed exactly on
    copies scaled by a power of two (:func:`_pow2_scale`). ``packed``:
    ``pack_trials`` of ``xs`` and of ``ys``, each when the caller has it.
    """
    symmetric = ys is None
    if symmetric:
        # Each pair once, by increasing length so that the kernel's chunks of
        # lanes hold trials of similar lengths (dtw(a, b) == dtw(b, a)
        # bitwise: the band and the recursion are symmetric).
        order = np.argsort([t.shape[0] for t in xs], kind="stable")
        xv, xo = pack_trials([xs[i] for i in order])
        yv, yo = xv, xo
    else:
        xv, xo = pack_trials(xs) if packed[0] is None else packed[0]
        yv, yo = pack_trials(ys) if packed[1] is None else packed[1]
    cost = _cdist_packed(xv, xo, yv, yo, radius, frac, independent, symmetric, n_jobs)
    if symmetric:
        cost = cost + cost.T
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        cost = cost[np.ix_(inverse, inverse)]
    dist = np.sqrt(cost)
    overflow = np.isinf(cost)
    if overflow.any() and not _rescaled:
        s = _pow2_scale(xs if symmetric else xs + ys)
        scaled = _cdist_distances(
            [x * s for x in xs],
            None if symmetric else [y * s for y in ys],
            radius,
            frac,
            independent,
            n_jobs,
            _rescaled=True,
        )
        dist[overflow] = scaled[overflow] / s
    return dist


# Value bins of the lane search's column bound (_value_bins). More bins bound
# tighter and cost a longer table per query (0.9 us at 256 bins, 24 frames):
# replaying ItalyPowerDemand's search one candidate at a time, 31.2, 29.7,
# 28.7 and 28.1 recursions per query are left at 64, 128, 256 and 512 bins
# (27.8 at 4096), against 35.5 with the reverse LB_Keogh.
_VALUE_BINS = 256


def _value_bins(tv):
    """Bins of the templates' values, for the column bound with no band.

    Univariate templates only (empty arrays otherwise). Value ``x`` goes to
    bin ``floor((x - lo) * scale)``, clipped to ``0 .. n_bins - 1`` (``lo``
    the smallest value, ``scale = n_bins / (hi - lo)``): a rule monotone in
    ``x`` under rounding, which the kernel applies to query values too
    (:func:`_dtw_kernels._value_bin`). Each bin's interval is the smallest
    and largest value it holds, so it holds them exactly whatever the
    rounding (empty bins are ``inf``, ``-inf``). See
    :func:`_dtw_kernels._value_table`.

    Returns
    -------
    tbin : ndarray of shape (n_frames_total,)
        Int64 bin of each frame.
    grid : ndarray of shape (2,)
        The rule's ``lo`` and ``scale``.
    bin_lo, bin_hi : ndarray of shape (n_bins,)
        Smallest and largest value of each bin.
    """
    if tv.shape[1] != 1 or tv.shape[0] == 0:
        return np.zeros(0, np.int64), np.zeros(2), np.zeros(0), np.zeros(0)
    x = tv[:, 0]
    lo, hi = x.min(), x.max()
    with np.errstate(all="ignore"):
        scale = _VALUE_BINS / (hi - lo)
    n_bins = _VALUE_BINS
    if not (np.isfinite(scale) and scale > 0):
        n_bins, scale = 1, 0.0

    with np.errstate(all="ignore"):
        pos = np.floor((x - lo) * scale)
    tbin = np.clip(np.nan_to_num(pos), 0, n_bins - 1).astype(np.int64)
    # Each bin's smallest and largest value, unbuffered (half the time of
    # sorting the values and searching the bins' ends: 41 against 81 us for
    # ItalyPowerDemand's 1608 frames).
    bin_lo = np.full(n_bins, np.inf)
    bin_hi = np.full(n_bins, -np.inf)
    np.minimum.at(bin_lo, tbin, x)
    np.maximum.at(bin_hi, tbin, x)
    return tbin, np.array([lo, scale]), bin_lo, bin_hi


def _template_arrays(tv, to, bins=None):
    """What every block of a pruned search shares about the templates.

    Returns ``tv`` channel-major, each template's per-channel minimum and
    maximum (its envelope with no band), its first and last frames
    ``(n_templates, 2, d)`` (LB_Kim's, contiguous), and the value bins of
    the lane search's column bound (:func:`_value_bins`), computed once per
    search in NumPy rather than once per block in the kernel. The one-pair
    kernel takes the first four. ``bins``: whether to make the value bins
    (else empty); ``None``, when the lanes may search these templates
    (:func:`_lane_templates`).
    """
    tvt = np.ascontiguousarray(tv.T)
    gmin = np.ascontiguousarray(np.minimum.reduceat(tv, to[:-1], axis=0))
    gmax = np.ascontiguousarray(np.maximum.reduceat(tv, to[:-1], axis=0))
    ends = np.ascontiguousarray(np.stack([tv[to[:-1]], tv[to[1:] - 1]], axis=1))
    if bins is None:
        bins = _lane_templates(tv, to)
    return (tvt, gmin, gmax, ends, *_value_bins(tv if bins else tv[:0]))


# Longest templates whose candidates the pruned 1-NN scores in lanes.
_LANE_SEARCH_MAX_LEN = 64
# The lane kernel compiles in about 4 s on first use (once per install, numba
# caches it) and saves about a sixth of a search's kernel time: searches of
# fewer (query, template) pairs use the one-pair kernel, so that a first call
# on a small input (a 2-D array of short univariate trials, scikit-learn's
# checks) compiles nothing it does not need.
_LANE_SEARCH_MIN_PAIRS = 4096
# Fewer templates than two chunks of lanes: the one-pair kernel. A chunk costs
# its 16 lanes whatever the number of candidates in it, and the query's value
# table is made whether or not they are many. One-pair time over lane time,
# the smallest of 15 searches of 400 queries (z-normalised sines and walks of
# 24, 40 and 60 frames): 0.57-1.02 at 10 templates, 0.67-1.04 at 16,
# 0.84-1.39 at 24, 1.04-1.43 at 32, 1.05-1.69 at 48 and 64; with 2-5
# templates (one per class) and 3000 queries the lanes took 1.3-1.9x as long.
_LANE_SEARCH_MIN_TEMPLATES = 32


def _lane_search(tv, to, independent, n_queries):
    """Whether the pruned 1-NN scores its candidates in lanes (16 at a time).

    Only for univariate templates of one length, at most
    ``_LANE_SEARCH_MAX_LEN`` frames, and one warping ("dependent"), at
    least ``_LANE_SEARCH_MIN_TEMPLATES`` of them, in a search of at least
    ``_LANE_SEARCH_MIN_PAIRS`` (query, template) pairs: there a one-pair
    recursion, latency-bound on its row's chain of minima,
    runs about half its rows before it is abandoned, and a chunk of 16
    (handing its last few survivors back to the one-pair recursion) costs
    less (ItalyPowerDemand, 24 frames: kernel 1.2x faster). Measured slower
    elsewhere: on ragged lengths (JapaneseVowels, 7-29 frames, also on one
    or two of its channels), where the recursions are abandoned after a
    third of their rows and the lanes' bands differ; with several channels,
    where the one-pair recursion computes the local costs of its kept cells
    only; on long series (BasicMotions, 100 frames), where it keeps a
    fraction of each row. Both kernels give the same answers, bitwise.
    """
    if independent or not _lane_templates(tv, to):
        return False
    return n_queries * (len(to) - 1) >= _LANE_SEARCH_MIN_PAIRS


def _lane_templates(tv, to):
    """Whether these templates may be searched in lanes (:func:`_lane_search`).

    The templates' part of its conditions: univariate, one length of at most
    ``_LANE_SEARCH_MAX_LEN`` frames, at least ``_LANE_SEARCH_MIN_TEMPLATES``.
    """
    if tv.shape[1] != 1 or len(to) - 1 < _LANE_SEARCH_MIN_TEMPLATES:
        return False
    lengths = np.diff(to)
    return bool(
        lengths.max() <= _LANE_SEARCH_MAX_LEN and lengths.min() == lengths.max()
    )


# Searches of fewer (query, template) pairs score their candidates one at a
# time. The pair recursion (_dtw_kernels._dtw_rows_pair) compiles in about 3 s
# of CPU on first use (once per install, numba caches it) and saves about a
# tenth of a search's time, so it runs only where a search is long enough for
# that tenth to exceed its compile (a first fit + predict of 40 x 40 trials of
# 50-100 frames cost 9-11 s of CPU cold with it at 1024 pairs, 6.3 s without).
_PAIR_SEARCH_MIN_PAIRS = 1_000_000


def _pair_search(to, independent, n_queries, qlen):
    """Whether the one-pair 1-NN kernel scores its candidates two at a time.

    For the "dependent" distance, in a search of at least
    ``_PAIR_SEARCH_MIN_PAIRS`` (query, template) pairs with queries of at
    least ``_dtw_kernels._PAIR_MIN_ROWS`` frames: two recursions interleaved
    overlap their chains of minima (BasicMotions, 100 frames, 6 channels:
    kernel 1.09x faster; the kernel takes the shorter queries one at a
    time). Both ways give the same answers, bitwise.
    """
    if independent or n_queries * (len(to) - 1) < _PAIR_SEARCH_MIN_PAIRS:
        return False
    return bool(qlen.max() >= _k._PAIR_MIN_ROWS)


def _search_templates(trials, packed=None):
    """Templates packed for the pruned 1-NN, made once (at ``fit``).

    What every search with these templates needs before its first kernel
    call, as a tuple of builtins and arrays (it pickles, and skops trusts
    it): ``(trials, tv, to, shared, max_len, total_len)``, the list packed,
    the packed values and offsets, the arrays of :func:`_template_arrays`,
    the longest length and the summed lengths. A holder tells whether it
    still describes its templates by identity (``packed[0] is templates``,
    which pickle keeps). ``packed``: ``pack_trials(trials)``, when the caller
    has it (:func:`~sksew.utils._trials.check_trials` returns it).
    """
    tv, to = pack_trials(trials) if packed is None else packed
    lengths = np.diff(to)
    return (
        trials,
        tv,
        to,
        _template_arrays(tv, to),
        int(lengths.max()),
        float(lengths.sum()),
    )


def _packs(packed, templates):
    """Whether ``packed`` (from :func:`_search_templates`) packs ``templates``.

    By identity (pickle keeps it); a tuple packed by an older sksew, without
    every array of :func:`_template_arrays`, does not count.
    """
    return packed is not None and packed[0] is templates and len(packed[3]) == 8


def _nearest_buffers(nt, d, maxm, maxn, radius, frac, lanes, pairs=False):
    """Work buffers of the pruned 1-NN kernels for blocks of queries.

    Sized for ``nt`` templates of at most ``maxm`` frames and queries of at
    most ``maxn`` frames, with ``d`` channels; one set serves any block of
    those queries, one block at a time (a thread keeps its own). ``pairs``:
    with the one-pair kernel's buffer for scoring candidates two at a time
    (see :func:`_pair_search`).
    """
    pair_fw = np.empty(3 * maxm + maxn + 1) if pairs and not lanes else None
    fw = np.empty(3 * maxm + 3 * nt + 3 * maxn + 2 + 3 * d)
    iw = np.empty(2 * nt + 2 * maxm, dtype=np.int64)
    banded = radius >= 0 or frac > 0.0
    slots = nt if banded and nt * maxn * d <= _k._ENVELOPE_CACHE else 1
    env = np.empty((2, slots, maxn if banded else 1, d))
    if not lanes:
        return fw, iw, env, None, None, pair_fw
    n_lanes = _k.LANES
    lw = np.zeros(
        (d + 3) * maxm * n_lanes + (maxn + 4) * n_lanes + 2 * n_lanes
        + _VALUE_BINS + maxn
    )  # fmt: skip
    liw = np.zeros(5 * n_lanes + maxn, dtype=np.int64)
    return fw, iw, env, lw, liw, None


@_probed_kernel
def _nearest_kernel(
    qv, qo, tv, to, shared, radius, frac, independent, exclude, query_order,
    bounds, claimed, lanes, buffers, idx, cost,
):  # fmt: skip
    """Nearest templates of the query blocks ``bounds`` into ``idx`` and ``cost``.

    One call of :func:`_dtw_kernels.nearest_template` (or
    :func:`_dtw_kernels.nearest_template_lanes` with ``lanes``, from
    :func:`_lane_search`) with ``buffers`` from :func:`_nearest_buffers`;
    ``idx`` and ``cost`` of shape ``(bounds[-1] - bounds[0],)`` receive the
    answers of the blocks of positions this call claims (``claimed``, shared
    by the threads of a search), for the queries ``query_order`` of those
    positions (see the kernels).
    """
    fw, iw, env, lw, liw, pair_fw = buffers
    if lanes:
        if shared[4].shape[0] != tv.shape[0]:
            # The kernel reads a bin per template frame, unchecked.
            raise ValueError("The lane search needs the templates' value bins.")
        lw[:] = 0.0
        liw[:] = 0
        return _k.nearest_template_lanes(
            qv, qo, tv, to, *shared, radius, frac, exclude, fw, iw, lw, liw,
            env[0], env[1], idx, cost, query_order, bounds, claimed,
        )  # fmt: skip
    if pair_fw is None:
        return _k.nearest_template(
            qv, qo, tv, to, *shared[:4], radius, frac, independent, exclude, fw, iw,
            env[0], env[1], idx, cost, query_order, bounds, claimed,
        )  # fmt: skip
    return _k.nearest_template(
        qv, qo, tv, to, *shared[:4], radius, frac, independent, exclude, fw, iw,
        env[0], env[1], idx, cost, query_order, bounds, claimed,
        pair_fw,
    )  # fmt: skip


def _nearest_block(
    qv, qo, tv, to, shared, radius, frac, independent, exclude, lo, hi, lanes=False,
    pairs=False,
):  # fmt: skip
    """Nearest templates of queries ``lo <= q < hi`` (one kernel call).

    Allocates the kernel's buffers (:func:`_nearest_buffers`; ``pairs``:
    candidates scored two at a time, see :func:`_pair_search`) and outputs,
    so that the kernel compiles no NumPy allocation routine.

    Returns
    -------
    index, cost : ndarray of shape (hi - lo,)
        Nearest template of each query and its accumulated cost.
    """
    maxm = int(np.diff(to).max())
    maxn = int(np.diff(qo[lo : hi + 1]).max())
    buffers = _nearest_buffers(
        len(to) - 1, tv.shape[1], maxm, maxn, radius, frac, lanes, pairs
    )
    idx = np.empty(hi - lo, dtype=np.int64)
    cost = np.empty(hi - lo)
    return _nearest_kernel(
        qv, qo, tv, to, shared, radius, frac, independent, exclude,
        np.arange(len(qo) - 1, dtype=np.int64), *_one_block(lo, hi), lanes, buffers,
        idx, cost,
    )  # fmt: skip


def _take_trials(values, offsets, order):
    """Trials ``order`` of packed trials, packed: one gather, no Python loop.

    ``values, offsets`` as :func:`~sksew.utils._trials.pack_trials` gives
    them; returns the same for ``[trial[i] for i in order]`` (``order`` may
    also pick some trials only; the arrays given, when it is the identity).
    """
    if len(order) == len(offsets) - 1 and np.array_equal(order, np.arange(len(order))):
        return values, offsets
    all_lengths = np.diff(offsets)
    lengths = all_lengths[order]
    new_offsets = trial_offsets(lengths)
    d = values.shape[1]
    if all_lengths.min() == all_lengths.max():
        shaped = values.reshape(len(all_lengths), -1, d)
        return shaped[order].reshape(-1, d), new_offsets
    rows = np.repeat(offsets[:-1][order] - new_offsets[:-1], lengths)
    rows += np.arange(new_offsets[-1])
    return values[rows], new_offsets


def _nearest_pruned(
    qv, qo, tv, to, shared, max_len, total_len, radius, frac, independent, exclude,
    n_jobs, n_search=None,
):  # fmt: skip
    """The pruned search of :func:`_nearest_template`, in balanced threads.

    ``qv, qo``: the queries packed; ``tv, to, shared, max_len, total_len``:
    the templates as packed by :func:`_search_templates`. ``n_search``: the
    queries of the whole search these are part of, which choose the kernel
    (:func:`_lane_search`, :func:`_pair_search`; default: these). Returns
    ``(index, cost)``.
    """
    qlen = np.diff(qo)
    nq = len(qlen)
    n_search = nq if n_search is None else n_search
    n_workers = _n_threads(n_jobs)
    if n_workers > 1 and nq > 1:
        order = np.lexsort((np.arange(nq) % (8 * n_workers), qlen))
    else:
        order = np.argsort(qlen, kind="stable")
    sorted_len = qlen[order]
    lanes = _lane_search(tv, to, independent, n_search)
    pairs = _pair_search(to, independent, n_search, qlen)
    # Each thread makes one kernel call, which claims blocks of queries
    # (_run_claimed). A block handed out by Python cost each thread a GIL
    # hand-off and a cold call per block (GunPoint: 1.52x on two threads,
    # 1.76x so).
    sizes = (len(to) - 1, tv.shape[1], max_len, int(qlen.max()))
    sorted_idx = np.empty(nq, dtype=np.int64)
    sorted_cost = np.empty(nq)

    def _search(bounds, claimed):
        buffers = _nearest_buffers(*sizes, radius, frac, lanes, pairs)
        _nearest_kernel(
            qv, qo, tv, to, shared, radius, frac, independent, exclude, order,
            bounds, claimed, lanes, buffers, sorted_idx, sorted_cost,
        )  # fmt: skip

    _run_claimed(_search, nq, sorted_len * total_len, n_workers)
    idx = np.empty(nq, dtype=np.int64)
    cost = np.empty(nq)
    idx[order] = sorted_idx
    cost[order] = sorted_cost
    return idx, cost


# Univariate templates of at most this many frames in all: the 1-NN computes
# every cost, the queries in lanes (_nearest_by_matrix), rather than the
# pruned search. A few short templates leave the search little to prune and
# the lanes little to fill: one template per class, say. Pruned time over
# matrix time (``python benchmarks/bench_dtw.py --section crossover``: the
# smallest of 9 searches of 1000 queries, 3-24 templates of 24, 40 and 60
# frames): up to 300 frames in all 1.58-3.39 on z-normalised sines and walks,
# 0.91-2.50 on noisy copies of random walks; from 320 on 0.67-2.26 and
# 0.31-0.86 (the pruned search up to 3x faster on the copies); with several
# channels the pruned search was always faster (0.07-0.85 from 2 x 15 frames
# on). Measured after the lanes' one-pass rows (the limit was 200 before).
_MATRIX_SEARCH_MAX_FRAMES = 300


def _nearest_by_matrix(qv, qo, tv, to, radius, frac, independent, exclude, n_jobs):
    """The nearest template of each query from every cost, queries in lanes.

    ``cdist`` of the templates (rows) against the queries (in the lane
    kernel's chunks, columns), each thread a block of chunks: dtw(a, b) is
    dtw(b, a) bitwise (the band and the recursion are symmetric), the first
    of equal distances wins and excluded pairs cost inf, so the answers are
    those of the pruned search. ``tv, to``: the templates as packed at fit
    (:func:`_search_templates`), ``qv, qo`` the queries packed. Returns
    ``(index, cost)``, index ``-1`` where every cost is inf (excluded or
    overflowed).
    """
    nq = len(qo) - 1
    nt = len(to) - 1
    yt, padded, trial, lengths, index = _lane_layout(qv, qo, False)
    width = padded.shape[1]
    max_n = int(np.diff(to).max())
    # The layout is made once; each block makes its chunks' values (large
    # NumPy copies, which release the GIL: 20000 queries of 60 frames took
    # 7.9 ms serial) and is one kernel call into the shared output, each
    # thread with its buffers. (Blocks that made their whole chunks, layout
    # included, held the GIL in turns: two threads slower than one.)
    cost = np.empty((nt, nq))
    local = threading.local()

    def _block(lo, hi):
        buffers = getattr(local, "buffers", None)
        if buffers is None:
            buffers = local.buffers = _cdist_buffers(width, max_n)
        values = _lane_values(padded, trial, lo, hi)
        chunks = (yt, values, lengths[lo:hi], index[lo:hi])
        _cdist_block(
            tv, to, qv, qo, radius, frac, independent, 0, nt, False, chunks, cost,
            buffers,
        )  # fmt: skip

    weights = lengths.sum(axis=1).astype(np.float64)
    n_workers, blocks = _split_rows(len(lengths), n_jobs, weights)
    run_blocks(_block, blocks, n_workers)
    excluded = np.flatnonzero(exclude >= 0)
    if excluded.size:
        cost[exclude[excluded], excluded] = np.inf
    idx = np.sqrt(cost).argmin(axis=0)
    best = cost[idx, np.arange(nq)]
    idx[np.isinf(best)] = -1
    return idx, best


# Univariate templates of more frames in all, up to this many: the pruned
# search or the matrix may be the faster, by up to 3x either way, as the data
# let the search prune or not (noisy copies of walks against z-normalised
# sines, in the grid above). A search of at least _PROBE_MIN_QUERIES queries
# times both ways on a sample of them and takes the faster for the rest
# (_nearest_probed); a smaller one takes the pruned search, and so does one
# that scores its candidates in lanes (_lane_search: 32 templates or more),
# which the matrix seldom beat by more than the sample costs (67 x 24 frames:
# pruned over matrix 0.81-1.10, the probe 0.5-1.5 ms over the faster way).
_PROBE_MAX_FRAMES = 2048
_PROBE_MIN_QUERIES = 256
# Queries of the sample timed each way.
_PROBE_QUERIES = 32


def _nearest_probed(
    qv, qo, tv, to, shared, max_len, total_len, radius, frac, independent, exclude,
    n_jobs,
):  # fmt: skip
    """The 1-NN the faster way here: pruned, or from every cost, as measured.

    A sample of ``2 * _PROBE_QUERIES`` queries spread evenly over the call is
    searched half by :func:`_nearest_pruned`, half by
    :func:`_nearest_by_matrix` (at once on two threads when ``n_jobs`` gives
    two), each half timed by the CPU time of its kernel calls
    (:func:`_probed_kernel`). The other queries go the way that took less
    time per query frame, the pruned one on a tie. Both ways give the same
    answers, bitwise: only the time of the call depends on the measurement.
    Arguments as :func:`_nearest_pruned`'s; returns ``(index, cost)``.
    """
    nq = len(qo) - 1

    def _pruned(rows, threads):
        v, o = _take_trials(qv, qo, rows)
        return _nearest_pruned(
            v, o, tv, to, shared, max_len, total_len, radius, frac, independent,
            exclude[rows], threads, n_search=nq,
        )  # fmt: skip

    def _matrix(rows, threads):
        v, o = _take_trials(qv, qo, rows)
        return _nearest_by_matrix(
            v, o, tv, to, radius, frac, independent, exclude[rows], threads
        )

    sample = np.arange(2 * _PROBE_QUERIES) * nq // (2 * _PROBE_QUERIES)
    probes = ((_pruned, sample[0::2]), (_matrix, sample[1::2]))

    def _timed(way, rows):
        _probe.seconds = 0.0
        try:
            found = way(rows, 1)
            return found, _probe.seconds / (qo[rows + 1] - qo[rows]).sum()
        finally:
            _probe.seconds = None

    timed = run_blocks(_timed, probes, min(2, _n_threads(n_jobs)))
    faster = _matrix if timed[1][1] < timed[0][1] else _pruned
    others = np.ones(nq, dtype=bool)
    others[sample] = False
    rest = np.flatnonzero(others)
    idx = np.empty(nq, dtype=np.int64)
    cost = np.empty(nq)
    for (_, rows), (found, _) in zip(probes, timed):
        idx[rows], cost[rows] = found
    idx[rest], cost[rest] = faster(rest, n_jobs)
    return idx, cost


def _nearest_template(
    queries,
    templates,
    radius,
    frac,
    independent,
    exclude,
    n_jobs,
    packed=None,
    qpacked=None,
):
    """Exact nearest template of each query, pruned, in balanced threads.

    A small search (:func:`_small_search` on the summed lengths) goes pair
    by pair instead (:func:`_nearest_small`, the calling thread), a few
    short univariate templates (at most ``_MATRIX_SEARCH_MAX_FRAMES`` frames
    in all) from every cost (:func:`_nearest_by_matrix`), and somewhat more
    of them (up to ``_PROBE_MAX_FRAMES``, too few for the lane search), for
    many queries, the faster of the two ways on a sample
    (:func:`_nearest_probed`), with the same answers.

    Parameters
    ----------
    queries, templates : list of ndarray of shape (n_frames_i, d)
        Validated trials.
    radius, frac : int, float
        Band, from :func:`_window_args`.
    independent : bool
        Per-channel warping.
    exclude : ndarray of shape (n_queries,)
        Int64 template each query skips (``-1`` for none).
    n_jobs : int or None
        Threads. The queries go by increasing length (envelopes are shared
        by equal lengths), equal lengths dealt out in a stride so that each
        block mixes easy and hard queries, in blocks of equal numbers of
        cells handed to the first idle thread. Each query's answer does not
        depend on the others, so the result is the same for every n_jobs.
    packed : tuple, default=None
        The templates packed by :func:`_search_templates` (at ``fit``); used
        when it packs ``templates`` (the same list object), else they are
        packed here.
    qpacked : tuple, default=None
        ``pack_trials(queries)``, when the caller has it
        (:func:`~sksew.utils._trials.check_trials` returns it).

    Returns
    -------
    dist : ndarray of shape (n_queries,)
        DTW distance to the nearest template (inf when every template is
        excluded).
    index : ndarray of shape (n_queries,)
        Its index (``-1`` when every template is excluded). When every cost
        of a query overflows (values beyond about 1e154), the search is rerun
        on copies scaled by a power of two, exactly (:func:`_pow2_scale`).
    """
    if not _packs(packed, templates):
        packed = _search_templates(templates)
    _, tv, to, shared, max_len, total_len = packed
    qv, qo = pack_trials(queries) if qpacked is None else qpacked
    if _small_search(qo[-1], total_len):
        # Small: the full matrix (the same answers, compiles far less).
        idx, cost = _nearest_small(
            qv, qo, shared[0], to, radius, frac, independent, exclude
        )
    elif tv.shape[1] == 1 and total_len <= _MATRIX_SEARCH_MAX_FRAMES:
        idx, cost = _nearest_by_matrix(
            qv, qo, tv, to, radius, frac, independent, exclude, n_jobs
        )
    else:
        probed = (
            tv.shape[1] == 1
            and total_len <= _PROBE_MAX_FRAMES
            and len(qo) - 1 >= _PROBE_MIN_QUERIES
            and not _lane_search(tv, to, independent, len(qo) - 1)
        )
        search = _nearest_probed if probed else _nearest_pruned
        idx, cost = search(
            qv, qo, tv, to, shared, max_len, total_len, radius, frac, independent,
            exclude, n_jobs,
        )  # fmt: skip
    dist = np.sqrt(cost)
    # A test first: each NumPy call of this serial path costs 5-10 us, cold
    # after a kernel, and a lost answer is rare.
    lost = idx[:0]
    if idx.size and idx.min() < 0:
        lost = np.flatnonzero((idx < 0) & ((exclude < 0) | (len(templates) > 1)))
    if lost.size:
        # Every cost of these queries overflowed: rescale, exactly.
        s = _pow2_scale([queries[i] for i in lost] + list(templates))
        qv, qo = pack_trials([queries[i] * s for i in lost])
        tv, to = pack_trials([t * s for t in templates])
        if _small_search(qo[-1] - qo[0], to[-1] - to[0]):
            tvt = np.ascontiguousarray(tv.T)
            i2, c2 = _nearest_small(
                qv, qo, tvt, to, radius, frac, independent, exclude[lost]
            )
        else:
            i2, c2 = _nearest_block(
                qv, qo, tv, to, _template_arrays(tv, to), radius, frac, independent,
                exclude[lost], 0, lost.size,
            )  # fmt: skip
        idx[lost] = i2
        dist[lost] = np.sqrt(c2) / s
    return dist, idx


def dtw(a, b, *, window=None, multivariate="dependent"):
    """Dynamic time warping distance between two series.

    The local cost of two frames is their squared Euclidean distance over the
    channels; the distance is the square root of the smallest accumulated cost
    of a warping path from the first frames to the last ones (tslearn's
    convention, so values compare directly with ``tslearn.metrics.dtw``).

    Parameters
    ----------
    a : array-like of shape (n_frames_a,) or (n_frames_a, n_channels)
        First series.
    b : array-like of shape (n_frames_b,) or (n_frames_b, n_channels)
        Second series, with the channels of `a`.
    window : int, float or None, default=None
        Sakoe-Chiba band. An int is the radius in frames; a float in (0, 1] is
        the radius as a fraction of the longer series,
        ``floor(window * max(n_frames_a, n_frames_b))``; ``None`` means no
        band. For series of different lengths the band is widened by the
        length difference, as tslearn does (see Notes).
    multivariate : {"dependent", "independent"}, default="dependent"
        ``"dependent"``: one warping path for all channels.
        ``"independent"``: one warping path per channel; the distance is
        ``sqrt(sum_k cost_k)``, the square root of the summed per-channel
        accumulated costs, i.e. ``sqrt(sum_k dtw(a[:, k], b[:, k]) ** 2)``.

    Returns
    -------
    distance : float
        DTW distance, in the units of the series.

    See Also
    --------
    dtw_path : The optimal warping path as well as the distance.
    cdist_dtw : DTW distances between all pairs of two collections of trials.
    lb_keogh : A cheap lower bound of this distance.

    Notes
    -----
    With ``n = n_frames_a`` and ``m = n_frames_b`` and radius ``r``, frame
    ``i`` of `a` may be matched with the frames ``j`` of `b` such that
    ``i - r - max(0, n - m) <= j <= i + r + max(0, m - n)``. This is
    tslearn's Sakoe-Chiba mask; because the band widens with the length
    difference, a warping path exists for every pair of lengths and every
    ``r >= 0``, so no query is ever too short for a band. An int `window`
    larger than the longer series is rejected (it usually means the window
    was given in the wrong unit); ``None`` or ``1.0`` ask for no band.

    Values beyond about 1e154 make squared differences overflow; such a cost
    is recomputed on copies of the series scaled by a power of two (exact in
    floating point, and DTW is homogeneous), so the distance is still right.

    References
    ----------
    .. [1] H. Sakoe and S. Chiba, "Dynamic programming algorithm optimization
       for spoken word recognition", IEEE Trans. ASSP, 26(1), 43-49, 1978.
    .. [2] M. Shokoohi-Yekta, B. Hu, H. Jin, J. Wang and E. Keogh,
       "Generalizing DTW to the multi-dimensional case requires an adaptive
       approach", Data Min. Knowl. Disc., 31, 1-31, 2017.

    Examples
    --------
    >>> from sksew.metrics import dtw
    >>> float(dtw([0.0, 1.0, 2.0], [0.0, 1.0, 1.0, 2.0]))
    0.0
    >>> float(dtw([0.0, 1.0, 2.0], [1.0, 1.0, 2.0], window=0))
    1.0
    """
    a = _check_series(a, "a")
    b = _check_series(b, "b")
    _same_channels(a.shape[1], b.shape[1], "a", "b")
    independent = _check_multivariate(multivariate)
    radius, frac = _window_args(window, max(a.shape[0], b.shape[0]))
    cost = _k.dtw_pair(a, b, radius, frac, independent)
    if np.isinf(cost):
        # Overflow (values beyond about 1e154): exact on scaled copies.
        s = _pow2_scale([a, b])
        return float(np.sqrt(_k.dtw_pair(a * s, b * s, radius, frac, independent)) / s)
    return float(np.sqrt(cost))


def dtw_path(a, b, *, window=None):
    """Optimal warping path and DTW distance between two series.

    Parameters
    ----------
    a : array-like of shape (n_frames_a,) or (n_frames_a, n_channels)
        First series.
    b : array-like of shape (n_frames_b,) or (n_frames_b, n_channels)
        Second series, with the channels of `a`.
    window : int, float or None, default=None
        Sakoe-Chiba band, as in :func:`dtw`.

    Returns
    -------
    path : list of tuple of (int, int)
        Matched frame pairs ``(i, j)`` from ``(0, 0)`` to
        ``(n_frames_a - 1, n_frames_b - 1)``. Among predecessors of equal
        cost the diagonal step is preferred, then the step in `a`, then the
        step in `b`.
    distance : float
        DTW distance, as returned by :func:`dtw` with
        ``multivariate="dependent"`` (one path for all channels).

    See Also
    --------
    dtw : The distance alone, faster and with less memory.

    Notes
    -----
    The full ``(n_frames_a, n_frames_b)`` accumulated-cost matrix is kept in
    memory to trace the path back.

    Examples
    --------
    >>> from sksew.metrics import dtw_path
    >>> path, distance = dtw_path([0.0, 1.0, 2.0], [0.0, 1.0, 1.0, 2.0])
    >>> path
    [(0, 0), (1, 1), (1, 2), (2, 3)]
    >>> float(distance)
    0.0
    """
    a = _check_series(a, "a")
    b = _check_series(b, "b")
    _same_channels(a.shape[1], b.shape[1], "a", "b")
    n, m = a.shape[0], b.shape[0]
    radius, frac = _window_args(window, max(n, m))
    radius = _k.pair_radius(n, m, radius, frac)
    acc = _k.dtw_accumulated_matrix(a, b, radius)
    path = _k.warping_path(acc)
    return [(int(i), int(j)) for i, j in path], float(np.sqrt(acc[-1, -1]))


def cdist_dtw(X, Y=None, *, window=None, multivariate="dependent", n_jobs=None):
    """DTW distances between every trial of `X` and every trial of `Y`.

    Parameters
    ----------
    X : trial collection
        List of ``(n_frames_i, n_channels)`` arrays (lengths may differ), a
        NaN-padded ``(n_trials, n_frames, n_channels)`` array, or an
        ``(n_trials, n_frames)`` array of univariate trials.
    Y : trial collection, default=None
        Second collection, with the channels of `X`. ``None`` computes the
        distances within `X` (symmetric, zero diagonal, each pair once).
    window : int, float or None, default=None
        Sakoe-Chiba band, as in :func:`dtw`; a float is a fraction of the
        longer trial of each pair. An int larger than every trial is an
        error.
    multivariate : {"dependent", "independent"}, default="dependent"
        One warping for all channels, or one per channel with the costs
        summed, as in :func:`dtw`.
    n_jobs : int, default=None
        Number of threads computing blocks of rows (the kernels release the
        GIL). ``None`` means 1 unless in a :obj:`joblib.parallel_backend`
        context; ``-1`` means all processors. The threads are always local:
        under another backend's context (e.g. dask's), ``None`` means 1.

    Returns
    -------
    distances : ndarray of shape (n_trials_X, n_trials_Y)
        ``distances[i, j] == dtw(X[i], Y[j], ...)``, bitwise.

    See Also
    --------
    dtw : The distance between two series.
    sksew.neighbors.DTWNearestTemplate : Nearest-template classification,
        with pruning instead of the full matrix.

    Notes
    -----
    Each row is computed against 16 trials of `Y` at once (SIMD lanes, trials
    of similar lengths together), with the arithmetic of the one-pair
    recursion in the same order, so the values are bitwise those of
    :func:`dtw`. A small matrix (the summed lengths of `X` times those of
    `Y` at most ``2**19``) is computed pair by pair in the calling thread,
    with the same values. Costs that overflow (values beyond about 1e154) are
    recomputed exactly on copies scaled by a power of two.

    Examples
    --------
    >>> import numpy as np
    >>> from sksew.metrics import cdist_dtw
    >>> X = [np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0]), np.array([2.0, 0.0])]
    >>> cdist_dtw(X).round(3)
    array([[0.   , 1.   , 3.   ],
           [1.   , 0.   , 2.828],
           [3.   , 2.828, 0.   ]])
    """
    independent = _check_multivariate(multivariate)
    xs = _check_collection(X, "X")
    symmetric = Y is None
    ys = xs if symmetric else _check_collection(Y, "Y")
    _same_channels(xs[0].shape[1], ys[0].shape[1], "X", "Y")
    max_len = max(t.shape[0] for t in xs + ([] if symmetric else ys))
    radius, frac = _window_args(window, max_len)
    return _cdist_distances(
        xs, None if symmetric else ys, radius, frac, independent, n_jobs
    )


def lb_envelope(template, *, window=None, n_frames=None):
    """Lower and upper envelope of a template over the Sakoe-Chiba band.

    Parameters
    ----------
    template : array-like of shape (n_frames_t,) or (n_frames_t, n_channels)
        Series whose envelope is taken.
    window : int, float or None, default=None
        Sakoe-Chiba band, as in :func:`dtw`. ``None`` gives the template's
        global minimum and maximum at every frame.
    n_frames : int, default=None
        Length of the queries the envelope is for (the band depends on both
        lengths); ``None`` means the template's own length.

    Returns
    -------
    lower : ndarray of shape (n_frames, n_channels)
        ``lower[i, k]``: minimum of channel ``k`` of the template over the
        frames that query frame ``i`` may be matched with.
    upper : ndarray of shape (n_frames, n_channels)
        The maxima, likewise.

    See Also
    --------
    lb_keogh : The lower bound built on this envelope.

    Examples
    --------
    >>> from sksew.metrics import lb_envelope
    >>> lower, upper = lb_envelope([0.0, 3.0, 1.0, 2.0], window=1)
    >>> lower.ravel().tolist(), upper.ravel().tolist()
    ([0.0, 0.0, 1.0, 1.0], [3.0, 3.0, 3.0, 2.0])
    """
    t = _check_series(template, "template")
    m = t.shape[0]
    if n_frames is None:
        n_frames = m
    if (
        isinstance(n_frames, bool | np.bool_)
        or not isinstance(n_frames, Integral)
        or n_frames < 1
    ):
        raise ValueError(f"n_frames must be a positive int; got {n_frames!r}.")
    n = int(n_frames)
    radius, frac = _window_args(window, max(n, m))
    radius = _k.pair_radius(n, m, radius, frac)
    return _k.envelope(t, n, radius)


def lb_keogh(query, template, *, window=None):
    """LB_Keogh lower bound of the DTW distance between query and template.

    For each frame of `query`, the squared distance to the template's
    envelope over the band of that frame (zero inside the envelope) is
    summed, and the square root taken. Every warping path visits every query
    frame, so ``lb_keogh(q, t) <= dtw(q, t)`` with the same `window`, for
    both the ``"dependent"`` and the ``"independent"`` distance. With no band
    the envelope is the template's range, so the bound is weak.

    Parameters
    ----------
    query : array-like of shape (n_frames_q,) or (n_frames_q, n_channels)
        Query series.
    template : array-like of shape (n_frames_t,) or (n_frames_t, n_channels)
        Template series, with the channels of `query`; its length may differ.
    window : int, float or None, default=None
        Sakoe-Chiba band, as in :func:`dtw`.

    Returns
    -------
    bound : float
        Lower bound of ``dtw(query, template, window=window)``, in the units
        of the series; equal to ``tslearn.metrics.lb_keogh`` for univariate
        series of equal length.

    See Also
    --------
    lb_envelope : The envelope this bound uses.
    dtw : The distance bounded.

    References
    ----------
    .. [1] E. Keogh and C. A. Ratanamahatana, "Exact indexing of dynamic time
       warping", Knowl. Inf. Syst., 7(3), 358-386, 2005.

    Examples
    --------
    >>> from sksew.metrics import dtw, lb_keogh
    >>> q, t = [0.0, 4.0, 1.0, 2.0], [0.0, 3.0, 0.0, 3.0]
    >>> round(lb_keogh(q, t, window=1), 3), round(dtw(q, t, window=1), 3)
    (1.0, 1.732)
    """
    q = _check_series(query, "query")
    t = _check_series(template, "template")
    _same_channels(q.shape[1], t.shape[1], "query", "template")
    n, m = q.shape[0], t.shape[0]
    radius, frac = _window_args(window, max(n, m))
    radius = _k.pair_radius(n, m, radius, frac)
    lower, upper = _k.envelope(t, n, radius)
    return float(np.sqrt(_k.lb_keogh_pair(q, lower, upper)))
