"""Numba kernels of dynamic time warping (DTW).

Pure functions on float64 C-contiguous arrays; the callers in
:mod:`sksew.metrics._dtw` and :mod:`sksew.neighbors._dtw_template` validate.

Notes
-----
Conventions shared by every kernel:

* A series is an array ``(n_frames, n_channels)``. Ragged collections come as
  ``(values, offsets)`` from :func:`sksew.utils._trials.pack_trials`.
* The local cost of frames ``a[i]`` and ``b[j]`` is the squared Euclidean
  distance over the channels ``c0 <= k < c1``; kernels return the
  *accumulated* cost (the caller takes the square root).
* ``radius < 0`` means no band. Otherwise row ``i`` of an ``n`` by ``m`` cost
  matrix may use the columns ``i - radius - max(0, n - m) <= j <=
  i + radius + max(0, m - n)``: tslearn's Sakoe-Chiba band, widened by the
  length difference so that a warping path always exists.
* ``frac > 0`` replaces ``radius`` by ``floor(frac * max(n, m))`` for each
  pair (``window`` given as a fraction of the longer length).
* ``independent`` sums per-channel accumulated costs (one warping per
  channel) instead of warping all channels together.
"""

import threading

import numpy as np
from numba import config, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = [
    "LANES",
    "cdist_block",
    "cdist_rows",
    "dtw_accumulated_matrix",
    "dtw_pair",
    "envelope",
    "lb_keogh_pair",
    "nearest_template",
    "nearest_template_lanes",
]

# Kernels called only from other kernels: no CPython wrapper to compile (the
# first call after install compiles every kernel it needs).
_helper = njit(cache=True, nogil=True, no_cpython_wrapper=True)


@intrinsic
def _fetch_add_first(typingctx, counter):
    """``counter[0] += 1``, atomically; returns the value before."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None  # typing fails: an int64 array only
    sig = types.int64(counter)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])
        first = cgutils.get_item_pointer(
            context, builder, array_type, array, [context.get_constant(types.intp, 0)]
        )
        one = context.get_constant(types.int64, 1)
        return builder.atomic_rmw("add", first, one, "seq_cst")

    return sig, codegen


_CLAIM_LOCK = threading.Lock()


def _claim_block_python(claimed):
    """:func:`_claim_block` without the JIT (``NUMBA_DISABLE_JIT=1``)."""
    with _CLAIM_LOCK:
        block = int(claimed[0])
        claimed[0] = block + 1
    return block


# The next block of rows for the calling thread: ``claimed`` (int64, shape
# (1,)) counts the blocks claimed by every thread of a search, each claim one
# atomic add, so threads share out blocks of uneven cost inside one kernel call
# each, with no Python (nor GIL) between blocks.
_claim_block = _claim_block_python if config.DISABLE_JIT else _fetch_add_first

# Relative slack of the pruning threshold. Cells are pruned only when they
# exceed the best accumulated cost so far by this factor, so rounding in the
# lower bounds can never prune a path that ties with or beats the best; the
# kept cells are computed exactly as in the full recursion.
_SLACK = 1e-9


@njit(cache=True, nogil=True)
def pair_radius(n, m, radius, frac):
    """Band radius of an ``n`` by ``m`` pair.

    Parameters
    ----------
    n, m : int
        Lengths of the two series.
    radius : int
        Radius in frames, ``< 0`` for no band; used when ``frac <= 0``.
    frac : float
        When ``> 0``, the radius is ``floor(frac * max(n, m))``.

    Returns
    -------
    radius : int
        Radius of this pair (``< 0`` for no band).
    """
    if frac > 0.0:
        return int(np.floor(frac * max(n, m) + 1e-9))
    return radius


@_helper
def _longest(offsets, lo, hi):
    """Frames of the longest of packed trials ``lo <= i < hi``, at least 1."""
    longest = 1
    for i in range(lo, hi):
        longest = max(longest, offsets[i + 1] - offsets[i])
    return longest


@_helper
def _longest_of(offsets, order, lo, hi):
    """Most frames among trials ``order[lo:hi]``."""
    n = 0
    for k in range(lo, hi):
        n = max(n, offsets[order[k] + 1] - offsets[order[k]])
    return n


@_helper
def _row_band(i, n, m, radius):
    if radius < 0:
        return 0, m - 1
    lo = i - radius - max(0, n - m)
    hi = i + radius + max(0, m - n)
    return max(lo, 0), min(hi, m - 1)


@_helper
def _cell_cost(a, i, bt, j, c0, c1):
    """Local cost of frame ``i`` of ``a`` and column ``j`` of ``bt`` (d, m)."""
    s = 0.0
    for k in range(c0, c1):
        d = a[i, k] - bt[k, j]
        s += d * d
    return s


@_helper
def _transposed(tv, out):
    """``out[k, f] = tv[f, k]``: a packed collection channel-major."""
    for f in range(tv.shape[0]):
        for k in range(tv.shape[1]):
            out[k, f] = tv[f, k]


@_helper
def _row_costs(a, i, bt, off, j0, j1, c0, c1, out):
    """Local costs of row ``i`` against columns ``j0 <= j < j1`` into ``out``.

    ``bt`` is channel-major, column ``j`` of the series at ``bt[:, off + j]``.
    Channel by channel over the columns (the sum's terms in channel order,
    the first as ``0.0 + e * e``, so bitwise :func:`_cell_cost`); slices and
    loops from 0 let LLVM vectorise.
    """
    w = j1 - j0
    o = out[j0:j1]
    x = a[i, c0]
    row = bt[c0, off + j0 : off + j1]
    for q in range(w):
        e = x - row[q]
        o[q] = e * e
    for k in range(c0 + 1, c1):
        x = a[i, k]
        row = bt[k, off + j0 : off + j1]
        for q in range(w):
            e = x - row[q]
            o[q] += e * e


@njit(cache=True, nogil=True)
def _dtw_rows(a, bt, off, m, c0, c1, radius, ub, tail, prev, curr, cbuf):
    """Accumulated DTW cost of ``a`` and ``b``, or inf once it exceeds ``ub``.

    Row by row over ``a``, keeping only the columns that can still lead to a
    total of at most ``ub``: a cell is dropped when its accumulated cost plus
    ``tail[i + 1]`` (a lower bound of the cost still to come from the rows
    after ``i``) exceeds ``ub``; a row starts at the first kept column of the
    previous row and stops once the cells right of the previous row's last
    kept column exceed the threshold (they are fed from the left only). Kept
    cells hold exactly the values of the full recursion, so a result of at
    most ``ub`` is exact; ``ub = inf`` with a zero ``tail`` is the full
    recursion.

    Parameters
    ----------
    a : ndarray of shape (n, d)
        First series, float64.
    bt : ndarray of shape (d, n_columns)
        Channel-major collection holding the second series, of length ``m``,
        at columns ``off..off+m-1`` (:func:`_transposed`).
    off, m : int
        Where the second series starts in ``bt``, and its length.
    c0, c1 : int
        Channels ``c0 <= k < c1`` enter the local cost.
    radius : int
        Band radius (``< 0`` for none).
    ub : float
        Abandon threshold on the accumulated cost.
    tail : ndarray of shape (n + 1,)
        ``tail[i]``: lower bound of the cost of rows ``i..n-1``; ``tail[n] = 0``.
    prev, curr, cbuf : ndarray of shape (>= m,)
        Work buffers.

    Returns
    -------
    cost : float
        Accumulated cost, or ``inf`` when it exceeds ``ub``.
    """
    n = a.shape[0]
    inf = np.inf
    # Row 0: only the path along the row.
    zero = n - n  # an int64, not a literal (one specialisation per kernel)
    hi = _row_band(zero, n, m, radius)[1]
    thr = ub - tail[1]
    _row_costs(a, zero, bt, off, zero, hi + 1, c0, c1, cbuf)
    v = cbuf[0]
    if v > thr:
        return inf
    curr[0] = v
    ps = 0
    pe = 0
    for j in range(1, hi + 1):
        v = cbuf[j] + v
        if v > thr:
            break
        curr[j] = v
        pe = j
    for i in range(1, n):
        prev, curr = curr, prev
        thr = ub - tail[i + 1]
        lo, hi = _row_band(i, n, m, radius)
        j0 = max(lo, ps)
        if j0 > pe + 1 or j0 > hi:
            return inf
        # Columns that can be reached: up to pe + 1 from above, then from
        # the left while the cells stay under the threshold.
        jmid = min(pe, hi)
        _row_costs(a, i, bt, off, j0, min(pe + 1, hi) + 1, c0, c1, cbuf)
        # First column: no left neighbour.
        best = prev[j0] if j0 <= pe else inf
        if j0 - 1 >= ps:
            best = min(best, prev[j0 - 1])
        v = cbuf[j0] + best
        curr[j0] = v
        nps = j0 if v <= thr else -1
        npe = nps
        left = v
        # Two cells per step. The cell is c + min(left, up, diag); as
        # rounding is monotone, c + min(p, q) == min(c + p, c + q) exactly,
        # so with u = c + min(up, diag) (no wait on the left neighbour) the
        # pair is va = min(ca + left, ua) and vb = min(cb + (ca + left),
        # min(cb + ua, cb + min(up, diag))): bitwise the one-cell
        # recursion's values, with
        # two additions and one minimum on the chain through left per two
        # cells instead of two of each. Unsigned indices: numba wraps
        # negative signed ones, a dozen instructions per cell here
        # (j - 1 >= j0 >= 0).
        one = np.uint64(1)
        j = j0 + 1
        while j < jmid:
            uj = np.uint64(j)
            ca = cbuf[uj]
            cb = cbuf[uj + one]
            ua = ca + min(prev[uj], prev[uj - one])
            wb = min(cb + ua, cb + min(prev[uj + one], prev[uj]))
            t = ca + left
            va = min(t, ua)
            vb = min(cb + t, wb)
            curr[uj] = va
            curr[uj + one] = vb
            left = vb
            if va <= thr:
                if nps < 0:
                    nps = j
                npe = j
            if vb <= thr:
                if nps < 0:
                    nps = j + 1
                npe = j + 1
            j += 2
        if j == jmid:
            uj = np.uint64(j)
            v = cbuf[uj] + min(left, min(prev[uj], prev[uj - one]))
            curr[uj] = v
            left = v
            if v <= thr:
                if nps < 0:
                    nps = j
                npe = j
        nps, npe = _row_end(
            a, i, bt, off, c0, c1, hi, thr, prev, curr, cbuf, j0, jmid, left, nps, npe
        )
        if nps < 0:
            return inf
        ps = nps
        pe = npe
    if pe == m - 1:
        return curr[m - 1]
    return inf


@_helper
def _row_end(
    a, i, bt, off, c0, c1, hi, thr, prev, curr, cbuf, j0, jmid, left, nps, npe
):
    """The cells of a row of :func:`_dtw_rows` right of ``jmid`` (the
    previous row's last kept column): the one fed from the diagonal, then
    those fed from the left while under ``thr``. Returns ``(nps, npe)``."""
    j = jmid + 1
    if j == j0:
        j += 1  # the first column was already the one right of pe
    elif j <= hi:
        v = cbuf[j] + min(left, prev[j - 1])
        curr[j] = v
        left = v
        if v <= thr:
            if nps < 0:
                nps = j
            npe = j
        j += 1
    while j <= hi and left <= thr:
        left = _cell_cost(a, i, bt, off + j, c0, c1) + left
        curr[j] = left
        if left <= thr:
            npe = j
        j += 1
    return nps, npe


@_helper
def _row_start(a, i, n, bt, off, m, c0, c1, radius, ps, pe, prev, curr, cbuf):
    """The first cell of row ``i`` of :func:`_dtw_rows` and its local costs.

    Returns ``(j0, jmid, hi, v)``: the row's first column (``-1`` when the
    recursion is abandoned here), the last one fed from above, the band's
    end, and the first cell's value.
    """
    lo, hi = _row_band(i, n, m, radius)
    j0 = max(lo, ps)
    if j0 > pe + 1 or j0 > hi:
        return -1, -1, hi, np.inf
    jmid = min(pe, hi)
    _row_costs(a, i, bt, off, j0, min(pe + 1, hi) + 1, c0, c1, cbuf)
    best = prev[j0] if j0 <= pe else np.inf
    if j0 - 1 >= ps:
        best = min(best, prev[j0 - 1])
    v = cbuf[j0] + best
    curr[j0] = v
    return j0, jmid, hi, v


@_helper
def _row_run(prev, curr, cbuf, thr, j1, j2, left, nps, npe):
    """Cells ``j1 <= j <= j2`` of a row fed from above and the left
    (:func:`_dtw_rows`' loop). Returns ``(left, nps, npe)``."""
    for j in range(j1, j2 + 1):
        uj = np.uint64(j)
        v = cbuf[uj] + min(left, min(prev[uj], prev[uj - np.uint64(1)]))
        curr[uj] = v
        left = v
        if v <= thr:
            if nps < 0:
                nps = j
            npe = j
    return left, nps, npe


@_helper
def _row_one(a, i, n, bt, off, m, c0, c1, radius, thr, ps, pe, prev, curr, cbuf):
    """Row ``i`` of one recursion of :func:`_dtw_rows`; ``(nps, npe)``, the
    kept columns, or ``nps < 0`` when it is abandoned."""
    j0, jmid, hi, v = _row_start(
        a, i, n, bt, off, m, c0, c1, radius, ps, pe, prev, curr, cbuf
    )
    if j0 < 0:
        return -1, -1
    nps = j0 if v <= thr else -1
    left, nps, npe = _row_run(prev, curr, cbuf, thr, j0 + 1, jmid, v, nps, nps)
    return _row_end(
        a, i, bt, off, c0, c1, hi, thr, prev, curr, cbuf, j0, jmid, left, nps, npe
    )


@_helper
def _row_zero(a, bt, off, m, c0, c1, radius, thr, curr, cbuf):
    """Row 0 of :func:`_dtw_rows` (the path along the row); its last kept
    column, ``-1`` when the recursion is abandoned."""
    n = a.shape[0]
    zero = n - n
    hi = _row_band(zero, n, m, radius)[1]
    _row_costs(a, zero, bt, off, zero, hi + 1, c0, c1, cbuf)
    v = cbuf[0]
    if v > thr:
        return -1
    curr[0] = v
    pe = 0
    for j in range(1, hi + 1):
        v = cbuf[j] + v
        if v > thr:
            break
        curr[j] = v
        pe = j
    return pe


@njit(cache=True, nogil=True)
def _dtw_rows_pair(
    a,
    bt,
    c0,
    c1,
    ub,
    off_a,
    m_a,
    r_a,
    tail_a,
    prev_a,
    curr_a,
    cbuf_a,
    off_b,
    m_b,
    r_b,
    tail_b,
    prev_b,
    curr_b,
    cbuf_b,
):
    """:func:`_dtw_rows` of ``a`` against two series at once, interleaved.

    The two recursions, each with its own band, tail and buffers and the
    threshold ``ub``, go row by row together; in each row, the cells fed
    from above and the left are computed in lockstep, one of each
    recursion per step, so that the two chains of minima and additions
    (each cell waits for its left neighbour) overlap instead of each
    waiting for its own. Each cell is computed as in :func:`_dtw_rows`, so
    each cost is bitwise that of :func:`_dtw_rows` with the same ``ub``.
    Once one recursion is abandoned, the other goes on alone.

    Returns
    -------
    cost_a, cost_b : float
        The two accumulated costs, each ``inf`` when above ``ub``.
    """
    n = a.shape[0]
    inf = np.inf
    pe_a = _row_zero(a, bt, off_a, m_a, c0, c1, r_a, ub - tail_a[1], curr_a, cbuf_a)
    pe_b = _row_zero(a, bt, off_b, m_b, c0, c1, r_b, ub - tail_b[1], curr_b, cbuf_b)
    ps_a = 0 if pe_a >= 0 else -1
    ps_b = 0 if pe_b >= 0 else -1
    for i in range(1, n):
        if ps_a < 0 and ps_b < 0:
            return inf, inf
        prev_a, curr_a = curr_a, prev_a
        prev_b, curr_b = curr_b, prev_b
        thr_a = ub - tail_a[i + 1]
        thr_b = ub - tail_b[i + 1]
        if ps_a < 0:
            ps_b, pe_b = _row_one(
                a, i, n, bt, off_b, m_b, c0, c1, r_b, thr_b, ps_b, pe_b,
                prev_b, curr_b, cbuf_b,
            )  # fmt: skip
            continue
        if ps_b < 0:
            ps_a, pe_a = _row_one(
                a, i, n, bt, off_a, m_a, c0, c1, r_a, thr_a, ps_a, pe_a,
                prev_a, curr_a, cbuf_a,
            )  # fmt: skip
            continue
        j0a, jmid_a, hi_a, left_a = _row_start(
            a, i, n, bt, off_a, m_a, c0, c1, r_a, ps_a, pe_a, prev_a, curr_a, cbuf_a
        )
        j0b, jmid_b, hi_b, left_b = _row_start(
            a, i, n, bt, off_b, m_b, c0, c1, r_b, ps_b, pe_b, prev_b, curr_b, cbuf_b
        )
        nps_a = -1
        npe_a = -1
        nps_b = -1
        npe_b = -1
        if j0a >= 0:
            nps_a = j0a if left_a <= thr_a else -1
            npe_a = nps_a
        if j0b >= 0:
            nps_b = j0b if left_b <= thr_b else -1
            npe_b = nps_b
        if j0a >= 0 and j0b >= 0:
            steps = min(jmid_a - j0a, jmid_b - j0b)
            for s in range(1, steps + 1):
                ja = np.uint64(j0a + s)
                jb = np.uint64(j0b + s)
                one = np.uint64(1)
                va = cbuf_a[ja] + min(left_a, min(prev_a[ja], prev_a[ja - one]))
                vb = cbuf_b[jb] + min(left_b, min(prev_b[jb], prev_b[jb - one]))
                curr_a[ja] = va
                curr_b[jb] = vb
                left_a = va
                left_b = vb
                if va <= thr_a:
                    if nps_a < 0:
                        nps_a = j0a + s
                    npe_a = j0a + s
                if vb <= thr_b:
                    if nps_b < 0:
                        nps_b = j0b + s
                    npe_b = j0b + s
            steps = max(steps, 0)
        else:
            steps = 0
        if j0a >= 0:
            left_a, nps_a, npe_a = _row_run(
                prev_a, curr_a, cbuf_a, thr_a, j0a + steps + 1, jmid_a, left_a,
                nps_a, npe_a,
            )  # fmt: skip
            nps_a, npe_a = _row_end(
                a, i, bt, off_a, c0, c1, hi_a, thr_a, prev_a, curr_a, cbuf_a,
                j0a, jmid_a, left_a, nps_a, npe_a,
            )  # fmt: skip
        if j0b >= 0:
            left_b, nps_b, npe_b = _row_run(
                prev_b, curr_b, cbuf_b, thr_b, j0b + steps + 1, jmid_b, left_b,
                nps_b, npe_b,
            )  # fmt: skip
            nps_b, npe_b = _row_end(
                a, i, bt, off_b, c0, c1, hi_b, thr_b, prev_b, curr_b, cbuf_b,
                j0b, jmid_b, left_b, nps_b, npe_b,
            )  # fmt: skip
        ps_a = nps_a
        pe_a = npe_a
        ps_b = nps_b
        pe_b = npe_b
    cost_a = curr_a[m_a - 1] if ps_a >= 0 and pe_a == m_a - 1 else inf
    cost_b = curr_b[m_b - 1] if ps_b >= 0 and pe_b == m_b - 1 else inf
    return cost_a, cost_b


@njit(cache=True, nogil=True)
def dtw_pair(a, b, radius, frac, independent):
    """Accumulated DTW cost of series ``a`` (n, d) and ``b`` (m, d).

    Parameters
    ----------
    a, b : ndarray of shape (n, d) and (m, d)
        Float64 C-contiguous series.
    radius : int
        Sakoe-Chiba radius in frames, ``< 0`` for no band.
    frac : float
        When ``> 0``, the radius is ``floor(frac * max(n, m))``.
    independent : bool
        Sum of per-channel costs (``True``) or one warping (``False``).

    Returns
    -------
    cost : float
        Accumulated squared-Euclidean cost of the best warping path(s).
    """
    n = a.shape[0]
    m = b.shape[0]
    r = pair_radius(n, m, radius, frac)
    prev = np.empty(m)
    curr = np.empty(m)
    cbuf = np.empty(m)
    tail = np.zeros(n + 1)
    bt = np.empty((b.shape[1], m))
    _transposed(b, bt)
    zero = n - n
    if not independent:
        return _dtw_rows(
            a, bt, zero, m, zero, a.shape[1], r, np.inf, tail, prev, curr, cbuf
        )
    total = 0.0
    for k in range(a.shape[1]):
        total += _dtw_rows(a, bt, zero, m, k, k + 1, r, np.inf, tail, prev, curr, cbuf)
    return total


@njit(cache=True, nogil=True)
def cdist_rows(
    xv, xo, yt, yo, radius, frac, independent, exclude, nearest, row0, row1, upper,
    fw, out,
):  # fmt: skip
    """Accumulated DTW costs of rows ``row0 <= i < row1`` of X against Y, pair by pair.

    Every pair by the recursion of :func:`_dtw_rows` (no lower bound, no
    lanes), so the costs are bitwise those of :func:`dtw_pair` and of
    :func:`cdist_block`. The small inputs' kernel: it compiles
    :func:`_dtw_rows` and little else, where :func:`cdist_block` and
    :func:`nearest_template` compile seconds more (the first call after
    install; see :func:`sksew.metrics._dtw._small_search`).

    Parameters
    ----------
    xv, xo : ndarray
        Packed values ``(n_frames_total, d)`` and offsets of X.
    yt, yo : ndarray
        Y channel-major ``(d, n_frames_total)`` and its offsets.
    radius : int
        Sakoe-Chiba radius in frames, ``< 0`` for no band.
    frac : float
        When ``> 0``, the radius of each pair is ``floor(frac * max(n, m))``.
    independent : bool
        Sum of per-channel costs (``True``) or one warping (``False``).
    exclude : ndarray of shape (n_x,)
        Int64 column each row skips (its cost left inf), ``-1`` for none;
        read only with ``nearest``.
    nearest : bool
        For the nearest of each row only: each recursion is abandoned once
        it exceeds the row's smallest cost so far (times ``1 + _SLACK``),
        its cost then inf. A cost that is not inf is exact, and every cost
        of at most the row's minimum is kept (ties included), so the row's
        minimum and the first of its equal distances are those of the full
        row. Otherwise every cost is computed.
    row0, row1 : int
        Rows of X to compute.
    upper : bool
        Compute only columns ``j > i`` (X is Y; the rest is left as it was).
    fw : ndarray of shape (>= 3 * max_m + max_n + 1,)
        Float64 work buffer (``max_m``, ``max_n``: the longest trial of Y and
        of the rows of X).
    out : ndarray of shape (row1 - row0, n_y)
        Receives the accumulated costs (returned); with ``nearest``, it must
        hold inf.
    """
    ny = len(yo) - 1
    d = xv.shape[1]
    maxm = _longest(yo, 0, ny)
    maxn = _longest(xo, row0, row1)
    prev = fw[0:maxm]
    curr = fw[maxm : 2 * maxm]
    cbuf = fw[2 * maxm : 3 * maxm]
    tail = fw[3 * maxm : 3 * maxm + maxn + 1]
    for i in range(maxn + 1):
        tail[i] = 0.0
    zero = d - d
    for i in range(row0, row1):
        a = xv[xo[i] : xo[i + 1]]
        n = a.shape[0]
        skip = exclude[i] if nearest else zero - 1
        best = np.inf
        for j in range(i + 1 if upper else zero, ny):
            if j == skip:
                continue
            off = yo[j]
            m = yo[j + 1] - off
            r = pair_radius(n, m, radius, frac)
            thr = best * (1.0 + _SLACK) if nearest else np.inf
            if independent:
                cost = 0.0
                for k in range(d):
                    cost += _dtw_rows(
                        a, yt, off, m, k, k + 1, r, thr - cost, tail, prev, curr, cbuf
                    )
                    if cost > thr:
                        cost = np.inf
                        break
            else:
                cost = _dtw_rows(a, yt, off, m, zero, d, r, thr, tail, prev, curr, cbuf)
            out[i - row0, j] = cost
            best = min(best, cost)
    return out


@njit(cache=True, nogil=True)
def _argsort_into(keys, idx, tmp, ka, kb):
    """Stable argsort of float64 keys (bottom-up merge sort), in buffers.

    ``idx`` and ``tmp`` are int64 buffers, ``ka`` and ``kb`` float64 ones,
    of at least ``len(keys)``; the order is returned (a view of ``idx`` or
    ``tmp``). The keys move with their indices (no indirect load per step)
    and the merge takes the next element by a select, not a branch (random
    keys mispredict half the branches): 1.2x faster than an indirect merge
    sort on the 67 keys of the pruned 1-NN on ItalyPowerDemand, 1.25x on the
    270 of JapaneseVowels. Compiles in a fraction of the time of
    ``np.argsort(kind="mergesort")`` (ranking short arrays by counting, 2x
    faster on 67 keys, cost 0.7 to 1 s more on the first call).
    """
    n = keys.shape[0]
    for i in range(n):
        idx[i] = i
        ka[i] = keys[i]
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i = lo
            j = mid
            k = lo
            while i < mid and j < hi:
                x = ka[i]
                y = ka[j]
                take = y < x
                kb[k] = y if take else x
                tmp[k] = idx[j] if take else idx[i]
                j += 1 if take else 0
                i += 0 if take else 1
                k += 1
            while i < mid:
                kb[k] = ka[i]
                tmp[k] = idx[i]
                i += 1
                k += 1
            while j < hi:
                kb[k] = ka[j]
                tmp[k] = idx[j]
                j += 1
                k += 1
        idx, tmp = tmp, idx
        ka, kb = kb, ka
        width *= 2
    return idx[:n]


# Up to this many keys, the lane search orders its candidates by
# _rank_order (counting: n * n comparisons, branch-free and vectorised, 2x
# faster than _argsort_into on 67 keys; 0.7 s more to compile, so only in
# nearest_template_lanes).
_RANK_ALL = 96


@_helper
def _rank_order(keys, idx):
    """Stable argsort of at most ``_RANK_ALL`` float64 keys (no NaN) into ``idx``.

    The place of key ``t`` is the number of keys that go before it: the
    smaller ones and the equal ones of lower index (two counting loops,
    which LLVM vectorises). Returns ``idx[:n]``.
    """
    n = keys.shape[0]
    for t in range(n):
        kt = keys[t]
        c = 0
        for s in range(t):
            c += 1 if keys[s] <= kt else 0
        for s in range(t + 1, n):
            c += 1 if keys[s] < kt else 0
        idx[c] = t
    return idx[:n]


# Number of pairs the lane kernel computes at once: two AVX-512 (four AVX2)
# vectors of float64, so that two independent recurrences hide the latency
# of the add and min of each cell.
LANES = 16


@_helper
def _lane_costs(a, i, bl, c0, c1, q0, q1, cb):
    """Local costs of frame ``i`` of ``a`` into ``cb[q0:q1]`` (lane-major).

    Channel by channel over the range (the first channel's term is the
    sum's first value, as ``0.0 + e * e``); slices and loops from 0 let LLVM
    vectorise (several times faster than indexing from ``q0``).
    """
    w = q1 - q0
    out_row = cb[q0:q1]
    x = a[i, c0]
    row = bl[c0, q0:q1]
    for q in range(w):
        e = x - row[q]
        out_row[q] = e * e
    # Two channels per pass (half the loads and stores of the row), the
    # terms still added one at a time in channel order.
    k = c0 + 1
    while k + 1 < c1:
        x = a[i, k]
        x2 = a[i, k + 1]
        row = bl[k, q0:q1]
        row2 = bl[k + 1, q0:q1]
        for q in range(w):
            e = x - row[q]
            e2 = x2 - row2[q]
            out_row[q] = (out_row[q] + e * e) + e2 * e2
        k += 2
    if k < c1:
        x = a[i, k]
        row = bl[k, q0:q1]
        for q in range(w):
            e = x - row[q]
            out_row[q] += e * e


@_helper
def _lane_recursion(prev, curr, cb, q0, q1):
    """DTW recursion of the cells ``q0 <= q < q1`` of a row, every lane at once.

    One flat loop over (column, lane) from 0 (slices): the cell ``LANES``
    places back is the left neighbour, so LLVM vectorises across the lanes
    (a nested lane loop is unrolled into scalar code instead). Kept as a
    function of its own: optimised apart from its caller, the loop is
    vectorised (with run-time alias checks); inlined by hand into
    :func:`_dtw_lanes` it is not, and the kernel is three times slower.
    ``curr[q0:q0 + LANES]`` must hold the left neighbours.
    """
    pw = prev[q0 : q1 + LANES]
    cw = curr[q0 : q1 + LANES]
    cbw = cb[q0:q1]
    for q in range(q1 - q0):
        up = pw[q + LANES]
        diag = pw[q]
        best = up if up < diag else diag
        left = cw[q]
        best = left if left < best else best
        cw[q + LANES] = cbw[q] + best


@_helper
def _lane_neighbours(prev, curr, k, lanes):
    """Smallest of a lane cell's up, diagonal and left neighbours.

    Cell ``k + lanes`` of a flat row (:func:`_dtw_lanes`' layout): up is
    ``prev[k + lanes]``, diagonal ``prev[k]``, left ``curr[k]``; the minima in
    the order of :func:`_lane_recursion`.
    """
    up = prev[k + lanes]
    diag = prev[k]
    best = up if up < diag else diag
    left = curr[k]
    return left if left < best else best


@_helper
def _lane_recursion_last(prev, curr, cb, x, bl, c, q0, q1):
    """:func:`_lane_recursion` that adds the last channel's term first.

    ``cb[q0:q1]`` holds the sums of the other channels' terms
    (:func:`_lane_costs` up to channel ``c``); the cell is ``(cb + e * e) +
    best``, the sum and the order of :func:`_lane_costs` then
    :func:`_lane_recursion`, one pass over the row fewer.
    """
    lanes = np.uint64(LANES)
    base = np.uint64(q0)
    for q in range(np.uint64(q1 - q0)):
        best = _lane_neighbours(prev, curr, base + q, lanes)
        e = x - bl[c, base + q]
        curr[base + q + lanes] = (cb[base + q] + e * e) + best


@_helper
def _lane_search_row(prev, curr, x, bl, c, q0, q1, mw):
    """One row of a univariate chunk: costs, recursion and lane minima at once.

    The cells ``q0 <= q < q1`` of the row of query value ``x`` against the
    lane-major template row ``bl[c]``, as :func:`_lane_costs` then
    :func:`_lane_recursion` compute them (the same arithmetic, so the same
    bits), with a running minimum of each lane along the row in the same
    flat loop: ``mw[q1 - q0 + lane]`` receives the lane's smallest cell. The
    separate passes cost 1.5x as much (a row of 24 columns: 200 against
    135 ns): the recursion waits on its left neighbour, and the costs and
    the minima fill that wait. Unsigned indices, not views: no reference
    counting per row, and no negative-index wrapping in the loop.
    """
    lanes = np.uint64(LANES)
    base = np.uint64(q0)
    for lane in range(lanes):
        mw[lane] = np.inf
    for q in range(np.uint64(q1 - q0)):
        best = _lane_neighbours(prev, curr, base + q, lanes)
        e = x - bl[c, base + q]
        v = e * e + best
        curr[base + q + lanes] = v
        low = mw[q]
        mw[q + lanes] = v if v < low else low


@_helper
def _lane_row(prev, curr, x, bl, c, q0, q1):
    """One row of a univariate chunk: costs and recursion in one pass.

    :func:`_lane_search_row` without the lane minima, for chunks that are
    not abandoned (the full matrix): the same arithmetic, so the same bits.
    """
    lanes = np.uint64(LANES)
    base = np.uint64(q0)
    for q in range(np.uint64(q1 - q0)):
        best = _lane_neighbours(prev, curr, base + q, lanes)
        e = x - bl[c, base + q]
        curr[base + q + lanes] = e * e + best


@_helper
def _dtw_lanes(
    a,
    bl,
    mlen,
    rad,
    c0,
    c1,
    prev,
    curr,
    cb,
    lo,
    hi,
    out,
    tails,
    thr,
    n_live,
    rm,
):
    """Accumulated DTW costs of ``a`` against the ``LANES`` series of a chunk.

    The recursion of every lane runs in one pass, the lane being the
    innermost (vectorised) axis. Each lane does the arithmetic of
    :func:`_dtw_rows` with no threshold, in the same order, so the costs are
    bitwise equal to the scalar kernel's: a cell outside the band of its
    lane (lanes of different lengths share the union of their bands) costs
    inf, and inf cells take no part in the minima.

    Parameters
    ----------
    a : ndarray of shape (n, d)
        Query.
    bl : ndarray of shape (d, max_len * LANES)
        One chunk of the lane-major copy of Y (``values[c]`` of
        :func:`cdist_block`).
    mlen, rad : ndarray of shape (LANES,)
        Int64 length and band radius (``< 0``: none) of each lane.
    c0, c1 : int
        Channels ``c0 <= k < c1`` enter the local cost.
    prev, curr : ndarray of shape (>= (max_len + 1) * LANES,)
        Work rows, flat: ``[(j + 1) * LANES + lane]`` holds column ``j``,
        ``[lane]`` column -1.
    cb : ndarray of shape (>= (max_len + 1) * LANES,)
        Local costs of one row, ``cb[j * LANES + l]``; the lanes' running
        minima instead (:func:`_lane_search_row`) when the chunk has one
        channel and one band.
    lo, hi : ndarray of shape (LANES,)
        Int64 work buffers (band of each lane in the current row).
    out : ndarray of shape (LANES,)
        Receives the accumulated cost of each lane.
    tails, thr, n_live : ndarray of shape (>= (n + 1) * LANES,), float, int
        Early abandoning, when ``n_live > 0`` (for a chunk of one channel
        whose lanes share one length and band; others are not abandoned):
        ``tails[i * LANES + l]`` is a lower bound of the cost of rows
        ``i..n-1`` of lane ``l``; once, after some row ``i``, every lane ``l
        < n_live`` has its smallest cell plus ``tails[(i + 1) * LANES + l]``
        above ``thr``, no lane can end at or under ``thr``, and every ``out``
        is inf. Otherwise the costs are exact (no cell is dropped). ``n_live
        = 0``: no abandoning.
    rm : ndarray of shape (LANES,)
        Work buffer (row minima).

    Returns
    -------
    done : bool
        False when the chunk was abandoned (``out`` is inf).
    """
    n = a.shape[0]
    width = 0
    uniform = True
    for lane in range(LANES):
        width = max(width, mlen[lane])
        if mlen[lane] != mlen[0] or rad[lane] != rad[0]:
            uniform = False
    inf = np.inf
    for q in range((width + 1) * LANES):
        prev[q] = inf
        curr[q] = inf
    for lane in range(LANES):
        prev[lane] = 0.0  # cell (0, 0) starts from a cost of zero
    # One channel and one band: one pass per row (_lane_search_row), whose
    # lane minima abandoning needs; the costs are the same bits either way.
    fused = uniform and c1 - c0 == 1
    if not fused:
        n_live = 0
    for i in range(n):
        if uniform:
            band_lo, band_hi = _row_band(i, n, mlen[0], rad[0])
        else:
            band_lo = width
            band_hi = 0
            for lane in range(LANES):
                x0, x1 = _row_band(i, n, mlen[lane], rad[lane])
                lo[lane] = x0
                hi[lane] = x1
                band_lo = min(band_lo, x0)
                band_hi = max(band_hi, x1)
        q0 = band_lo * LANES
        q1 = (band_hi + 1) * LANES
        # Column band_lo - 1 of this row: outside the band.
        for lane in range(LANES):
            curr[q0 + lane] = inf
        if n_live > 0:
            _lane_search_row(prev, curr, a[i, c0], bl, c0, q0, q1, cb)
        elif fused:
            _lane_row(prev, curr, a[i, c0], bl, c0, q0, q1)
        else:
            # Several channels: the last one's term in the recursion's pass.
            last = c1 - 1 if c1 - c0 > 1 else c1
            _lane_costs(a, i, bl, c0, last, q0, q1, cb)
            if not uniform:
                for j in range(band_lo, band_hi + 1):
                    for lane in range(LANES):
                        if j < lo[lane] or j > hi[lane]:
                            cb[j * LANES + lane] = inf
            if last < c1:
                _lane_recursion_last(prev, curr, cb, a[i, last], bl, last, q0, q1)
            else:
                _lane_recursion(prev, curr, cb, q0, q1)
        prev, curr = curr, prev
        if i == 0:
            for lane in range(LANES):
                curr[lane] = inf
        if n_live > 0 and i < n - 1:
            for lane in range(LANES):
                rm[lane] = cb[q1 - q0 + lane]
            alive = False
            base = (i + 1) * LANES
            for lane in range(n_live):
                if rm[lane] + tails[base + lane] <= thr:
                    alive = True
            if not alive:
                for lane in range(LANES):
                    out[lane] = inf
                return False
    for lane in range(LANES):
        out[lane] = prev[mlen[lane] * LANES + lane]
    return True


@njit(cache=True, nogil=True)
def cdist_block(
    xv,
    xo,
    yv,
    yo,
    yt,
    values,
    lengths,
    index,
    radius,
    frac,
    independent,
    bounds,
    claimed,
    upper,
    fw,
    iw,
    out,
):
    """Accumulated DTW costs of the blocks of rows ``bounds`` of X against Y.

    Y is computed ``LANES`` trials at a time (:func:`_dtw_lanes`), by
    increasing length; the costs are bitwise those of :func:`dtw_pair`.
    Every array comes from the caller (:func:`sksew.metrics._dtw._cdist_block`
    makes them), so that no NumPy allocation routine is compiled.

    Parameters
    ----------
    xv, xo : ndarray
        Packed values ``(n_frames_total, d)`` and offsets of X.
    yv, yo : ndarray
        Packed values and offsets of Y.
    yt : ndarray of shape (d, n_frames_total)
        ``yv`` channel-major (for the pairs computed one at a time).
    values, lengths, index : ndarray
        Y in chunks of ``LANES`` lanes: ``values[c, k, j * LANES + l]`` is
        frame ``j``, channel ``k`` of the trial in lane ``l`` of chunk ``c``
        (zero past its length), ``lengths[c, l]`` its int64 length and
        ``index[c, l]`` its int64 index in Y (``-1`` for an idle lane, which
        repeats the last trial).
    radius : int
        Sakoe-Chiba radius in frames, ``< 0`` for no band.
    frac : float
        When ``> 0``, the radius of each pair is ``floor(frac * max(n, m))``.
    independent : bool
        Sum of per-channel costs (``True``) or one warping (``False``).
    bounds : ndarray of shape (n_blocks + 1,)
        Int64 blocks of rows of X: block ``k`` is ``bounds[k] <= i <
        bounds[k + 1]``.
    claimed : ndarray of shape (1,)
        Int64 count of the blocks claimed so far (``0`` to start with): the
        call computes the blocks it claims (:func:`_claim_block`) until none
        is left, so calls in several threads with the same ``bounds``,
        ``claimed`` and ``out`` share the blocks out.
    upper : bool
        Compute only columns ``j > i`` (X is Y, the chunks in the order of
        Y; the rest is left as it was). Sort X by length first.
    fw : ndarray of shape (>= (3 * width + 4) * LANES + 3 * width + max_n + 1,)
        Float64 work buffer (``width``: the chunks' longest trial,
        ``max_n``: the longest row of X).
    iw : ndarray of shape (>= 3 * LANES,)
        Int64 work buffer.
    out : ndarray of shape (bounds[-1] - bounds[0], n_y)
        Receives the accumulated costs, row ``i`` at ``i - bounds[0]``
        (returned).
    """
    ny = len(yo) - 1
    d = xv.shape[1]
    row_first = bounds[0]
    if ny == 0 or bounds[len(bounds) - 1] <= row_first:
        return out
    width = values.shape[2] // LANES
    max_n = _longest(xo, row_first, bounds[len(bounds) - 1])
    p = 0
    prev = fw[p : p + (width + 1) * LANES]
    p += (width + 1) * LANES
    curr = fw[p : p + (width + 1) * LANES]
    p += (width + 1) * LANES
    cb = fw[p : p + width * LANES]
    p += width * LANES
    part = fw[p : p + LANES]
    p += LANES
    total = fw[p : p + LANES]
    p += LANES
    # One-pair buffers, for chunks with few pairs to compute.
    prev1 = fw[p : p + width]
    p += width
    curr1 = fw[p : p + width]
    p += width
    cbuf1 = fw[p : p + width]
    p += width
    tail = fw[p : p + max_n + 1]
    for i in range(max_n + 1):
        tail[i] = 0.0
    lo = iw[0:LANES]
    hi = iw[LANES : 2 * LANES]
    rad = iw[2 * LANES : 3 * LANES]
    n_blocks = len(bounds) - 1
    while True:
        block = _claim_block(claimed)
        if block >= n_blocks:
            break
        for i in range(bounds[block], bounds[block + 1]):
            a = xv[xo[i] : xo[i + 1]]
            n = a.shape[0]
            first = (i + 1) // LANES if upper else 0
            for c in range(first, values.shape[0]):
                wanted = 0
                for lane in range(LANES):
                    j = index[c, lane]
                    if j >= 0 and (not upper or j > i):
                        wanted += 1
                if wanted <= LANES // 4:
                    # A chunk costs about as much as four single pairs: compute
                    # the few wanted pairs one by one (same values, bitwise).
                    for lane in range(LANES):
                        j = index[c, lane]
                        if j < 0 or (upper and j <= i):
                            continue
                        off = yo[j]
                        m = yo[j + 1] - off
                        r = pair_radius(n, m, radius, frac)
                        if independent:
                            cost = 0.0
                            for k in range(d):
                                cost += _dtw_rows(
                                    a,
                                    yt,
                                    off,
                                    m,
                                    k,
                                    k + 1,
                                    r,
                                    np.inf,
                                    tail,
                                    prev1,
                                    curr1,
                                    cbuf1,
                                )
                        else:
                            cost = _dtw_rows(
                                a,
                                yt,
                                off,
                                m,
                                d - d,
                                d,
                                r,
                                np.inf,
                                tail,
                                prev1,
                                curr1,
                                cbuf1,
                            )
                        out[i - row_first, j] = cost
                    continue
                for lane in range(LANES):
                    rad[lane] = pair_radius(n, lengths[c, lane], radius, frac)
                if independent:
                    for lane in range(LANES):
                        total[lane] = 0.0
                    for k in range(d):
                        _dtw_lanes(
                            a,
                            values[c],
                            lengths[c],
                            rad,
                            k,
                            k + 1,
                            prev,
                            curr,
                            cb,
                            lo,
                            hi,
                            part,
                            part,
                            np.inf,
                            0,
                            part,
                        )
                        for lane in range(LANES):
                            total[lane] += part[lane]
                else:
                    _dtw_lanes(
                        a,
                        values[c],
                        lengths[c],
                        rad,
                        d - d,
                        d,
                        prev,
                        curr,
                        cb,
                        lo,
                        hi,
                        total,
                        total,
                        np.inf,
                        0,
                        total,
                    )
                for lane in range(LANES):
                    j = index[c, lane]
                    if j >= 0 and (not upper or j > i):
                        out[i - row_first, j] = total[lane]
    return out


@njit(cache=True, nogil=True)
def dtw_accumulated_matrix(a, b, radius):
    """Full accumulated-cost matrix of ``a`` (n, d) and ``b`` (m, d).

    Parameters
    ----------
    a, b : ndarray of shape (n, d) and (m, d)
        Float64 series.
    radius : int
        Band radius, ``< 0`` for none.

    Returns
    -------
    acc : ndarray of shape (n, m)
        ``acc[i, j]``: cost of the best path from ``(0, 0)`` to ``(i, j)``;
        inf outside the band.
    """
    n = a.shape[0]
    m = b.shape[0]
    d = a.shape[1]
    acc = np.full((n, m), np.inf)
    for i in range(n):
        lo, hi = _row_band(i, n, m, radius)
        for j in range(lo, hi + 1):
            c = 0.0
            for k in range(d):
                e = a[i, k] - b[j, k]
                c += e * e
            if i == 0 and j == 0:
                acc[i, j] = c
                continue
            best = np.inf
            if i > 0:
                best = min(best, acc[i - 1, j])
                if j > 0:
                    best = min(best, acc[i - 1, j - 1])
            if j > 0:
                best = min(best, acc[i, j - 1])
            acc[i, j] = c + best
    return acc


@njit(cache=True, nogil=True)
def warping_path(acc):
    """Backtrack the optimal path through an accumulated-cost matrix.

    Parameters
    ----------
    acc : ndarray of shape (n, m)
        Output of :func:`dtw_accumulated_matrix`.

    Returns
    -------
    path : ndarray of shape (n_steps, 2)
        Int64 ``(i, j)`` pairs from ``(0, 0)`` to ``(n - 1, m - 1)``; at each
        step back the diagonal, then the upper, then the left predecessor is
        preferred among equal costs (tslearn's order).
    """
    n, m = acc.shape
    path = np.empty((n + m - 1, 2), dtype=np.int64)
    i = n - 1
    j = m - 1
    k = 0
    path[0, 0] = i
    path[0, 1] = j
    while i > 0 or j > 0:
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        else:
            dg = acc[i - 1, j - 1]
            up = acc[i - 1, j]
            lf = acc[i, j - 1]
            if dg <= up and dg <= lf:
                i -= 1
                j -= 1
            elif up <= lf:
                i -= 1
            else:
                j -= 1
        k += 1
        path[k, 0] = i
        path[k, 1] = j
    return path[k::-1].copy()


@_helper
def _envelope_into(t, n, radius, lower, upper, qmax, qmin):
    """Fill ``lower[:n]`` and ``upper[:n]`` with the band envelope of ``t``.

    ``qmax`` and ``qmin`` are int64 work buffers of at least ``len(t)``; a
    monotone deque per channel gives the running extremes in O(n + m).
    """
    m, d = t.shape
    for k in range(d):
        hmax = 0
        tmax = 0
        hmin = 0
        tmin = 0
        nxt = 0
        for i in range(n):
            lo, hi = _row_band(i, n, m, radius)
            while nxt <= hi:
                v = t[nxt, k]
                while tmax > hmax and t[qmax[tmax - 1], k] <= v:
                    tmax -= 1
                qmax[tmax] = nxt
                tmax += 1
                while tmin > hmin and t[qmin[tmin - 1], k] >= v:
                    tmin -= 1
                qmin[tmin] = nxt
                tmin += 1
                nxt += 1
            while qmax[hmax] < lo:
                hmax += 1
            while qmin[hmin] < lo:
                hmin += 1
            upper[i, k] = t[qmax[hmax], k]
            lower[i, k] = t[qmin[hmin], k]


@njit(cache=True, nogil=True)
def envelope(t, n, radius):
    """Lower and upper envelope of template ``t`` over the band of each row.

    Parameters
    ----------
    t : ndarray of shape (m, d)
        Template, float64.
    n : int
        Length of the query whose rows the envelope is for.
    radius : int
        Band radius, ``< 0`` for none.

    Returns
    -------
    lower, upper : ndarray of shape (n, d)
        ``lower[i, k]`` and ``upper[i, k]``: minimum and maximum of
        ``t[j, k]`` over the columns ``j`` that row ``i`` may use.
    """
    m, d = t.shape
    lower = np.empty((n, d))
    upper = np.empty((n, d))
    qmax = np.empty(m, dtype=np.int64)
    qmin = np.empty(m, dtype=np.int64)
    _envelope_into(t, n, radius, lower, upper, qmax, qmin)
    return lower, upper


@njit(cache=True, nogil=True)
def _keogh_terms(q, lower, upper, first, out, c0, c1, stop):
    """Per-row LB_Keogh terms of ``q`` (channels ``c0..c1-1``) into ``out``.

    ``first < 0``: row ``r`` of ``q`` against row ``r`` of the envelope (a
    band's; only the first ``len(q)`` rows are read). ``first >= 0``: every
    row against envelope row ``first``: the range of template ``first`` for
    no band, read in place in the shared ``(n_templates, d)`` arrays (a view
    per candidate would count a reference on them, an atomic add on a cache
    line that the other threads' views count too). ``c1 < 0`` means every
    channel. Stops (returning the partial sum, already above ``stop``) once
    the sum exceeds ``stop``; ``out`` is then incomplete.
    """
    n = q.shape[0]
    if c1 < 0:
        c1 = q.shape[1]
    total = 0.0
    for r in range(n):
        i = first if first >= 0 else r
        s = 0.0
        for k in range(c0, c1):
            # Branch-free (vectorised): at most one of u, v is positive,
            # and an added 0.0 leaves the sum as it was.
            x = q[r, k]
            u = x - upper[i, k]
            v = lower[i, k] - x
            e = u if u > v else v
            e = e if e > 0.0 else 0.0
            s += e * e
        out[r] = s
        total += s
        if total > stop:
            return total
    return total


@njit(cache=True, nogil=True)
def _keogh_reverse(bt, off, m, qlo, qhi):
    """LB_Keogh of a template against a query's range (no band).

    Every frame of the template is matched with some frame of the query, so
    the squared distances of the template's frames to the query's range
    ``[qlo, qhi]`` (per channel) sum to a lower bound of the DTW cost. The
    template is at columns ``off..off+m-1`` of channel-major ``bt``.
    """
    total = 0.0
    for k in range(bt.shape[0]):
        row = bt[k, off : off + m]
        lo_v = qlo[k]
        hi_v = qhi[k]
        s = 0.0
        for j in range(m):
            x = row[j]
            u = x - hi_v
            v = lo_v - x
            e = u if u > v else v
            e = e if e > 0.0 else 0.0
            s += e * e
        total += s
    return total


@_helper
def _value_table(a, sq, kq, grid, bin_lo, bin_hi, table):
    """Squared distance of each value bin to the nearest value of a query.

    ``table[k]`` is at most ``(x - q) ** 2`` for every value ``q`` of the
    univariate query ``a`` and every template value ``x`` of bin ``k``, whose
    values lie in ``[bin_lo[k], bin_hi[k]]`` (empty bins, ``bin_lo >
    bin_hi``, are not read); the bins come from the monotone rule of
    :func:`sksew.metrics._dtw._value_bins` with ``grid = (lo, scale)``. A
    template value is matched with some query value on every warping path,
    so the entries of its values bound its cost there, rounding included
    (``x - q`` is rounded monotonically). ``sq`` and ``kq`` receive the
    query's values sorted and their bins.

    By the rule's monotony, the values of a bin below that of the smallest
    query value are below every query value, and those of a bin between the
    bins of two neighbouring query values lie between them; only a bin that
    holds query values compares them, and their two neighbours, with its
    values.
    """
    n = a.shape[0]
    n_bins = bin_lo.shape[0]
    for i in range(n):
        x = a[i, 0]
        j = i
        while j > 0 and sq[j - 1] > x:
            sq[j] = sq[j - 1]
            j -= 1
        sq[j] = x
    for i in range(n):
        kq[i] = _value_bin(sq[i], grid, n_bins)
    above = sq[0]
    for k in range(kq[0]):
        e = above - bin_hi[k]
        table[k] = e * e
    below = sq[n - 1]
    for k in range(kq[n - 1] + 1, n_bins):
        e = bin_lo[k] - below
        table[k] = e * e
    i = 0
    while i < n:
        # Values i..last - 1 share bin k; the next value lies above it.
        k = kq[i]
        last = i + 1
        while last < n and kq[last] == k:
            last += 1
        lo_k = bin_lo[k]
        hi_k = bin_hi[k]
        e = np.inf
        for j in range(max(i - 1, 0), min(last + 1, n)):
            q = sq[j]
            u = q - hi_k
            v = lo_k - q
            f = u if u > v else v
            f = f if f > 0.0 else 0.0
            e = min(e, f)
        table[k] = e * e
        if last < n:
            below = sq[last - 1]
            above = sq[last]
            for b in range(k + 1, kq[last]):
                e = min(bin_lo[b] - below, above - bin_hi[b])
                table[b] = e * e
        i = last


@_helper
def _value_bin(x, grid, n_bins):
    """Bin of value ``x``: the rule of :func:`sksew.metrics._dtw._value_bins`."""
    pos = np.floor((x - grid[0]) * grid[1])
    if pos != pos:
        return 0
    if pos < 0.0:
        return 0
    if pos > n_bins - 1:
        return n_bins - 1
    return int(pos)


@_helper
def _column_bound(kim, tbin, off, m, table):
    """Lower bound of a template's DTW cost from its columns (no band).

    Every column of the cost matrix holds a cell of every warping path: the
    first and the last those of LB_Kim (``kim``), the others at least the
    :func:`_value_table` entry of the template value's bin.
    """
    s = kim
    for j in range(off + 1, off + m - 1):
        s += table[tbin[j]]
    return s


@njit(cache=True, nogil=True)
def lb_keogh_pair(q, lower, upper):
    """LB_Keogh of query ``q`` (n, d) against a template envelope.

    Parameters
    ----------
    q : ndarray of shape (n, d)
        Query, float64.
    lower, upper : ndarray of shape (n, d)
        Envelope from :func:`envelope`.

    Returns
    -------
    bound : float
        Lower bound of the accumulated DTW cost (squared scale).
    """
    terms = np.empty(q.shape[0])
    return _keogh_terms(q, lower, upper, np.int64(-1), terms, 0, q.shape[1], np.inf)


@_helper
def _score_lanes(
    a,
    tvt,
    to,
    n_pend,
    lane_t,
    mlen,
    rad,
    tails,
    bl,
    lprev,
    lcurr,
    lcb,
    llo,
    lhi,
    lout,
    rm,
    tail,
    prev,
    curr,
    cbuf,
    best_idx,
    best_d,
    best_cost,
):
    """Score the ``n_pend`` candidates gathered in lanes; the new best.

    More than ``LANES // 4`` of them: in one chunk (:func:`_dtw_lanes`), with
    early abandoning at the best cost so far (the chunk runs until its last
    lane is abandoned); the idle lanes repeat lane 0 and are not read.
    Fewer: one by one (:func:`_dtw_rows`, each with the
    best cost so far). Either way a cost is exact or above the threshold, as
    in the one-pair search, so the answer is the same (ties to the lowest
    template index). Returns ``(best_idx, best_d, best_cost)``.
    """
    n = a.shape[0]
    d = a.shape[1]
    zero = n - n
    if n_pend <= LANES // 4:
        for lane in range(n_pend):
            t = lane_t[lane]
            for i in range(n + 1):
                tail[i] = tails[i * LANES + lane]
            thr = best_cost * (1.0 + _SLACK)
            cost = _dtw_rows(
                a,
                tvt,
                to[t],
                mlen[lane],
                zero,
                d,
                rad[lane],
                thr,
                tail,
                prev,
                curr,
                cbuf,
            )
            if cost == np.inf:
                continue
            dist = np.sqrt(cost)
            if best_idx < 0 or dist < best_d or (dist == best_d and t < best_idx):
                best_idx = t
                best_d = dist
                best_cost = cost
        return best_idx, best_d, best_cost
    for lane in range(n_pend, LANES):
        mlen[lane] = mlen[0]
        rad[lane] = rad[0]
        for k in range(d):
            row = bl[k]
            for j in range(mlen[0]):
                row[j * LANES + lane] = row[j * LANES]
    thr = best_cost * (1.0 + _SLACK)
    _dtw_lanes(
        a,
        bl,
        mlen,
        rad,
        zero,
        d,
        lprev,
        lcurr,
        lcb,
        llo,
        lhi,
        lout,
        tails,
        thr,
        n_pend,
        rm,
    )
    for lane in range(n_pend):
        cost = lout[lane]
        if cost == np.inf:
            continue
        t = lane_t[lane]
        dist = np.sqrt(cost)
        if best_idx < 0 or dist < best_d or (dist == best_d and t < best_idx):
            best_idx = t
            best_d = dist
            best_cost = cost
    return best_idx, best_d, best_cost


# Largest envelope cache of nearest_template, in float64 values per side
# (nt * n * d, 32 MB); above it envelopes are recomputed for every pair.
_ENVELOPE_CACHE = 4_000_000


@_helper
def _envelopes_for_length(tv, to, n, radius, frac, env_lo, env_up, qmax, qmin):
    """Band envelopes of every template against queries of ``n`` frames."""
    for t in range(len(to) - 1):
        b = tv[to[t] : to[t + 1]]
        r = pair_radius(n, b.shape[0], radius, frac)
        if not (r < 0 or r >= max(n, b.shape[0])):
            _envelope_into(b, n, r, env_lo[t], env_up[t], qmax, qmin)


@_helper
def _query_range_and_kim(a, skip, to, ends, qlo, qhi, lbs):
    """What the pruned searches compute of a query before its first recursion.

    The query's range per channel (``qlo``, ``qhi``: the reverse LB_Keogh's
    envelope) and the LB_Kim of every template (``lbs``; inf for ``skip``):
    the first and the last cells lie on every path, their costs summed as
    ``_cell_cost`` sums them, from the templates' end frames (``ends``,
    contiguous).
    """
    n, d = a.shape
    for k in range(d):
        lo_v = a[0, k]
        hi_v = a[0, k]
        for i in range(1, n):
            lo_v = min(lo_v, a[i, k])
            hi_v = max(hi_v, a[i, k])
        qlo[k] = lo_v
        qhi[k] = hi_v
    for t in range(len(to) - 1):
        if t == skip:
            lbs[t] = np.inf
            continue
        m = to[t + 1] - to[t]
        kim = 0.0
        for k in range(d):
            e = a[0, k] - ends[t, 0, k]
            kim += e * e
        if n > 1 or m > 1:
            last = 0.0
            for k in range(d):
                e = a[n - 1, k] - ends[t, 1, k]
                last += e * e
            kim = kim + last
        lbs[t] = kim


# Queries of fewer frames score their candidates one at a time: on short
# rows, interleaving two recursions (_dtw_rows_pair) costs more than it
# saves (JapaneseVowels, 7-29 frames: 1.06x slower; BasicMotions, 100
# frames: 1.09x faster).
_PAIR_MIN_ROWS = 32


@_helper
def _nearer(t, cost, best_idx, best_d, best_cost):
    """The nearest of template ``t`` at ``cost`` and the best so far.

    An inf cost (abandoned) changes nothing; among equal distances the lower
    template index wins. Returns ``(best_idx, best_d, best_cost)``.
    """
    if cost == np.inf:
        return best_idx, best_d, best_cost
    dist = np.sqrt(cost)
    if best_idx < 0 or dist < best_d or (dist == best_d and t < best_idx):
        return t, dist, cost
    return best_idx, best_d, best_cost


@njit(cache=True, nogil=True)
def nearest_template(
    qv,
    qo,
    tv,
    to,
    tvt,
    gmin,
    gmax,
    ends,
    radius,
    frac,
    independent,
    exclude,
    fw,
    iw,
    env_lo,
    env_up,
    out_idx,
    out_cost,
    query_order,
    bounds,
    claimed,
    pair_fw=None,
):
    """Exact nearest template of each query, with pruning.

    For each query, templates are visited in increasing order of LB_Kim (the
    costs of the first and last frame pairs, on every warping path), the
    search stopping once LB_Kim exceeds the best cost so far; a template
    whose LB_Keogh exceeds it is skipped; otherwise its DTW recursion runs
    with the best cost as threshold, dropping cells that cannot beat it given
    the cumulative LB_Keogh of the rows still to come, and is abandoned when
    no cell is left. Among equal distances the template of lowest index wins.
    Queries are visited in the order ``query_order``, which should be by
    length: band envelopes are then computed once per query length, and no
    reordered copy of the queries is made. Each query's answer
    does not depend on the others. Every buffer comes from the caller
    (:func:`sksew.metrics._dtw._nearest_block`), so that no NumPy allocation
    routine is compiled (see the first-call notes in the development guide).

    Parameters
    ----------
    qv, qo : ndarray
        Packed queries ``(n_frames_total, d)`` and offsets.
    tv, to : ndarray
        Packed templates and offsets.
    tvt : ndarray of shape (d, n_frames_total)
        ``tv`` channel-major (``tv.T``, C-contiguous).
    gmin, gmax : ndarray of shape (n_templates, d)
        Each template's smallest and largest value per channel (the envelope
        with no band).
    ends : ndarray of shape (n_templates, 2, d)
        Each template's first and last frame (for LB_Kim). The four are
        shared by every block of queries.
    radius : int
        Sakoe-Chiba radius in frames, ``< 0`` for no band.
    frac : float
        When ``> 0``, the radius of each pair is ``floor(frac * max(n, m))``.
    independent : bool
        Sum of per-channel costs (``True``) or one warping (``False``).
    exclude : ndarray of shape (n_queries,)
        Int64 template index each query must skip (``-1`` for none).
    fw : ndarray of shape (>= 3 * max_m + 3 * n_templates + 3 * max_n + 2 + 3 * d,)
        Float64 work buffer (``max_m``, ``max_n``: longest template and query
        of the block).
    iw : ndarray of shape (>= 2 * n_templates + 2 * max_m,)
        Int64 work buffer.
    env_lo, env_up : ndarray of shape (n_slots, max_n or 1, d)
        Band envelopes: ``n_slots = n_templates`` caches them per query
        length (a band and room for them), otherwise one slot recomputed per
        pair; ``max_n`` rows with a band, 1 without.
    out_idx : ndarray of shape (bounds[-1] - bounds[0],)
        Receives the int64 index of the nearest template of each query
        ``query_order[q]``, at ``q - bounds[0]`` (``-1`` when every template
        is excluded or every cost overflows).
    out_cost : ndarray of shape (bounds[-1] - bounds[0],)
        Receives its accumulated cost.
    query_order : ndarray of shape (n_positions,)
        Int64 query searched at each position ``q`` (an index into ``qo``;
        ``exclude`` too is per query): queries go in this order, which
        should be by length (band envelopes are computed once per length).
    bounds : ndarray of shape (n_blocks + 1,)
        Int64 blocks of positions: block ``k`` is ``bounds[k] <= q <
        bounds[k + 1]``, searched in this order.
    claimed : ndarray of shape (1,)
        Int64 count of the blocks claimed so far (``0`` to start with). The
        call searches the blocks it claims (:func:`_claim_block`) until none
        is left; calls in several threads with the same ``bounds``,
        ``claimed`` and outputs share the blocks out.
    pair_fw : ndarray of shape (>= 3 * max_m + max_n + 1,), default=None
        Float64 work buffer for scoring candidates two at a time
        (:func:`_dtw_rows_pair`, for queries of at least ``_PAIR_MIN_ROWS``
        frames, "dependent" only, once a first candidate has set the best
        cost); ``None``: one at a time, and the pair recursion is not
        compiled (a specialisation of its own, for small first calls). The
        answers are the same, bitwise.
    """
    nt = len(to) - 1
    d = tv.shape[1]
    maxm = _longest(to, 0, nt)
    maxn = _longest_of(qo, query_order, bounds[0], bounds[len(bounds) - 1])
    # Buffers, carved out of the caller's work arrays.
    p = 0
    prev = fw[p : p + maxm]
    p += maxm
    curr = fw[p : p + maxm]
    p += maxm
    cbuf = fw[p : p + maxm]
    p += maxm
    lbs = fw[p : p + nt]
    p += nt
    tail = fw[p : p + maxn + 1]
    p += maxn + 1
    zero_tail = fw[p : p + maxn + 1]
    p += maxn + 1
    terms = fw[p : p + maxn]
    p += maxn
    lbch = fw[p : p + d]
    p += d
    qlo = fw[p : p + d]
    p += d
    qhi = fw[p : p + d]
    p += d
    sort_ka = fw[p : p + nt]
    p += nt
    sort_kb = fw[p : p + nt]
    if pair_fw is not None:
        prev2 = pair_fw[0:maxm]
        curr2 = pair_fw[maxm : 2 * maxm]
        cbuf2 = pair_fw[2 * maxm : 3 * maxm]
        ptail = pair_fw[3 * maxm : 3 * maxm + maxn + 1]
    for i in range(maxn + 1):
        tail[i] = 0.0
        zero_tail[i] = 0.0
    for k in range(d):
        lbch[k] = 0.0
    sort_a = iw[0:nt]
    sort_b = iw[nt : 2 * nt]
    qmax = iw[2 * nt : 2 * nt + maxm]
    qmin = iw[2 * nt + maxm : 2 * nt + 2 * maxm]
    banded = radius >= 0 or frac > 0.0
    n_slots = env_lo.shape[0]
    cached = banded and n_slots == nt
    env_n = -1
    zero = nt - nt
    first = bounds[0]
    n_blocks = len(bounds) - 1
    while True:
        block = _claim_block(claimed)
        if block >= n_blocks:
            break
        for q in range(bounds[block], bounds[block + 1]):
            qq = q - first
            qi = query_order[q]
            a = qv[qo[qi] : qo[qi + 1]]
            n = a.shape[0]
            skip = exclude[qi]
            if cached and n != env_n:
                _envelopes_for_length(
                    tv, to, n, radius, frac, env_lo, env_up, qmax, qmin
                )
                env_n = n
            _query_range_and_kim(a, skip, to, ends, qlo, qhi, lbs)
            order = _argsort_into(lbs, sort_a, sort_b, sort_ka, sort_kb)
            best_cost = np.inf
            best_d = np.inf
            # (zero - 1, not a literal -1: _nearer then compiles for one type)
            best_idx = zero - 1
            # A candidate waiting for a second, to be scored as a pair
            # (_dtw_rows_pair), once a first one has set the best cost.
            pend_t = zero - 1
            pend_r = zero
            # One pass more than the candidates (oi == nt), so that the one
            # waiting is scored at one call site.
            for oi in range(nt + 1):
                last = oi == nt
                if not last:
                    t = order[oi]
                    if t == skip:
                        continue
                    thr = best_cost * (1.0 + _SLACK)
                    last = lbs[t] > thr
                if last:
                    if pair_fw is not None:
                        if pend_t >= 0:
                            thr = best_cost * (1.0 + _SLACK)
                            cost = _dtw_rows(
                                a, tvt, to[pend_t], to[pend_t + 1] - to[pend_t], zero,
                                d, pend_r, thr, ptail, prev, curr, cbuf,
                            )  # fmt: skip
                            best_idx, best_d, best_cost = _nearer(
                                pend_t, cost, best_idx, best_d, best_cost
                            )
                    break
                # (No views of the shared arrays per candidate: see _keogh_terms.)
                m = to[t + 1] - to[t]
                r = pair_radius(n, m, radius, frac)
                full_band = r < 0 or r >= max(n, m)
                slot = t if cached else 0
                if not full_band and not cached:
                    b = tv[to[t] : to[t + 1]]
                    _envelope_into(b, n, r, env_lo[0], env_up[0], qmax, qmin)
                # LB_Keogh, per row (for early abandoning) or per channel.
                if independent:
                    keogh = 0.0
                    for k in range(d):
                        if full_band:
                            lk = _keogh_terms(a, gmin, gmax, t, terms, k, k + 1, np.inf)
                        else:
                            lk = _keogh_terms(
                                a, env_lo[slot], env_up[slot], zero - 1, terms, k,
                                k + 1, np.inf,
                            )  # fmt: skip
                        lbch[k] = lk
                        keogh += lk
                else:
                    if full_band:
                        keogh = _keogh_terms(a, gmin, gmax, t, terms, zero, d, thr)
                    else:
                        keogh = _keogh_terms(
                            a, env_lo[slot], env_up[slot], zero - 1, terms, zero, d, thr
                        )
                    if keogh > thr:
                        continue
                    # The reverse bound pays on univariate series (GunPoint 1.14x
                    # faster), not on many channels (JapaneseVowels 1.09x slower).
                    if (
                        full_band
                        and d == 1
                        and _keogh_reverse(tvt, to[t], m, qlo, qhi) > thr
                    ):
                        continue
                    acc = 0.0
                    tail[n] = 0.0
                    for i in range(n - 1, -1, -1):
                        acc += terms[i]
                        tail[i] = acc
                if keogh > thr:
                    continue
                if independent:
                    rest = keogh
                    cost = 0.0
                    for k in range(d):
                        rest -= lbch[k]
                        ck = _dtw_rows(
                            a,
                            tvt,
                            to[t],
                            m,
                            k,
                            k + 1,
                            r,
                            thr - cost - rest,
                            zero_tail,
                            prev,
                            curr,
                            cbuf,
                        )
                        cost += ck
                        if cost > thr:
                            cost = np.inf
                            break
                else:
                    paired = False
                    if pair_fw is not None:
                        # (A separate specialisation: with pair_fw None, numba
                        # prunes this block and compiles no _dtw_rows_pair.)
                        if best_idx >= 0 and n >= _PAIR_MIN_ROWS:
                            if pend_t < 0:
                                pend_t = t
                                pend_r = r
                                for i in range(n + 1):
                                    ptail[i] = tail[i]
                                continue
                            # Two at once, with the same threshold (the first's
                            # cost cannot lower the second's threshold: a cost at
                            # most the final best is exact either way).
                            cost_p, cost = _dtw_rows_pair(
                                a, tvt, zero, d, thr,
                                to[pend_t], to[pend_t + 1] - to[pend_t], pend_r, ptail,
                                prev2, curr2, cbuf2,
                                to[t], m, r, tail, prev, curr, cbuf,
                            )  # fmt: skip
                            best_idx, best_d, best_cost = _nearer(
                                pend_t, cost_p, best_idx, best_d, best_cost
                            )
                            pend_t = -1
                            paired = True
                    if not paired:
                        if best_cost == np.inf and m == n:
                            # The first candidate's diagonal path (a warping path
                            # in every band): an upper bound of its cost, summed
                            # as the recursion sums (rounding is monotone), so
                            # its recursion is pruned too, and exact.
                            diag = 0.0
                            for i in range(n):
                                diag = _cell_cost(a, i, tvt, to[t] + i, zero, d) + diag
                            thr = diag * (1.0 + _SLACK)
                        cost = _dtw_rows(
                            a, tvt, to[t], m, zero, d, r, thr, tail, prev, curr,
                            cbuf,
                        )  # fmt: skip
                best_idx, best_d, best_cost = _nearer(
                    t, cost, best_idx, best_d, best_cost
                )
            out_idx[qq] = best_idx
            out_cost[qq] = best_cost
    return out_idx, out_cost


@njit(cache=True, nogil=True)
def nearest_template_lanes(
    qv,
    qo,
    tv,
    to,
    tvt,
    gmin,
    gmax,
    ends,
    tbin,
    grid,
    bin_lo,
    bin_hi,
    radius,
    frac,
    exclude,
    fw,
    iw,
    lw,
    liw,
    env_lo,
    env_up,
    out_idx,
    out_cost,
    query_order,
    bounds,
    claimed,
):
    """:func:`nearest_template` scoring its candidates in lanes.

    For the ``"dependent"`` distance. The search is that of
    :func:`nearest_template` (LB_Kim order, LB_Keogh; with no band, the
    column bound of :func:`_column_bound` instead of the reverse bound), but
    once a first candidate has set the best cost, the candidates left are
    gathered ``LANES`` at a time and scored
    together (:func:`_score_lanes`: one chunk of lanes, abandoned once no
    lane can beat the best; at most ``LANES // 4`` candidates one by one).
    Costs are exact or above the best so far, so the answers are those of
    :func:`nearest_template`, bitwise, ties to the lowest index. A kernel of
    its own, so that the first call of the one-pair search does not compile
    the lanes (3 s more on a cold cache).

    Parameters
    ----------
    qv, qo : ndarray
        Packed queries ``(n_frames_total, d)`` and offsets.
    tv, to : ndarray
        Packed templates and offsets.
    tvt : ndarray of shape (d, n_frames_total)
        ``tv`` channel-major (``tv.T``, C-contiguous).
    gmin, gmax : ndarray of shape (n_templates, d)
        Each template's smallest and largest value per channel (the envelope
        with no band).
    ends : ndarray of shape (n_templates, 2, d)
        Each template's first and last frame (for LB_Kim).
    tbin, grid, bin_lo, bin_hi : ndarray
        The value bin of each template frame ``(n_frames_total,)``, the
        bins' rule ``(lo, scale)`` and each bin's smallest and largest value
        ``(n_bins,)`` (:func:`sksew.metrics._dtw._value_bins`), for the
        column bound with no band. The eight are shared by every block of
        queries.
    radius : int
        Sakoe-Chiba radius in frames, ``< 0`` for no band.
    frac : float
        When ``> 0``, the radius of each pair is ``floor(frac * max(n, m))``.
    exclude : ndarray of shape (n_queries,)
        Int64 template index each query must skip (``-1`` for none).
    fw : ndarray of shape (>= 3 * max_m + 3 * n_templates + 3 * max_n + 2 + 3 * d,)
        Float64 work buffer (``max_m``, ``max_n``: longest template and query
        of the block).
    iw : ndarray of shape (>= 2 * n_templates + 2 * max_m,)
        Int64 work buffer.
    lw, liw : ndarray
        Lane buffers: ``lw`` float64, ``>= (d + 3) * max_m * LANES + (max_n
        + 4) * LANES + 2 * LANES + n_bins + max_n``, zeros; ``liw`` int64,
        ``>= 5 * LANES + max_n``.
    env_lo, env_up : ndarray of shape (n_slots, max_n or 1, d)
        Band envelopes: ``n_slots = n_templates`` caches them per query
        length (a band and room for them), otherwise one slot recomputed per
        pair; ``max_n`` rows with a band, 1 without.
    out_idx : ndarray of shape (bounds[-1] - bounds[0],)
        Receives the int64 index of the nearest template of each query
        ``query_order[q]``, at ``q - bounds[0]`` (``-1`` when every template
        is excluded or every cost overflows).
    out_cost : ndarray of shape (bounds[-1] - bounds[0],)
        Receives its accumulated cost.
    query_order : ndarray of shape (n_positions,)
        Int64 query searched at each position ``q`` (an index into ``qo``;
        ``exclude`` too is per query): queries go in this order, which
        should be by length (band envelopes are computed once per length).
    bounds : ndarray of shape (n_blocks + 1,)
        Int64 blocks of positions: block ``k`` is ``bounds[k] <= q <
        bounds[k + 1]``, searched in this order.
    claimed : ndarray of shape (1,)
        Int64 count of the blocks claimed so far (``0`` to start with). The
        call searches the blocks it claims (:func:`_claim_block`) until none
        is left; calls in several threads with the same ``bounds``,
        ``claimed`` and outputs share the blocks out.
    """
    nt = len(to) - 1
    d = tv.shape[1]
    maxm = _longest(to, 0, nt)
    maxn = _longest_of(qo, query_order, bounds[0], bounds[len(bounds) - 1])
    # Buffers, carved out of the caller's work arrays.
    p = 0
    prev = fw[p : p + maxm]
    p += maxm
    curr = fw[p : p + maxm]
    p += maxm
    cbuf = fw[p : p + maxm]
    p += maxm
    lbs = fw[p : p + nt]
    p += nt
    tail = fw[p : p + maxn + 1]
    p += maxn + 1
    terms = fw[p : p + maxn]
    p += maxn
    qlo = fw[p : p + d]
    p += d
    qhi = fw[p : p + d]
    p += d
    sort_ka = fw[p : p + nt]
    p += nt
    sort_kb = fw[p : p + nt]
    for i in range(maxn + 1):
        tail[i] = 0.0
    sort_a = iw[0:nt]
    sort_b = iw[nt : 2 * nt]
    qmax = iw[2 * nt : 2 * nt + maxm]
    qmin = iw[2 * nt + maxm : 2 * nt + 2 * maxm]
    p = 0
    bl = lw[p : p + d * maxm * LANES].reshape((d, maxm * LANES))
    p += d * maxm * LANES
    lprev = lw[p : p + (maxm + 1) * LANES]
    p += (maxm + 1) * LANES
    lcurr = lw[p : p + (maxm + 1) * LANES]
    p += (maxm + 1) * LANES
    lcb = lw[p : p + (maxm + 1) * LANES]
    p += (maxm + 1) * LANES
    tails = lw[p : p + (maxn + 1) * LANES]
    p += (maxn + 1) * LANES
    lout = lw[p : p + LANES]
    p += LANES
    rm = lw[p : p + LANES]
    p += LANES
    table = lw[p : p + bin_lo.shape[0]]
    p += bin_lo.shape[0]
    sq = lw[p : p + maxn]
    lane_t = liw[0:LANES]
    mlen = liw[LANES : 2 * LANES]
    rad = liw[2 * LANES : 3 * LANES]
    llo = liw[3 * LANES : 4 * LANES]
    lhi = liw[4 * LANES : 5 * LANES]
    kq = liw[5 * LANES : 5 * LANES + maxn]
    banded = radius >= 0 or frac > 0.0
    n_slots = env_lo.shape[0]
    cached = banded and n_slots == nt
    env_n = -1
    zero = nt - nt
    first = bounds[0]
    n_blocks = len(bounds) - 1
    while True:
        block = _claim_block(claimed)
        if block >= n_blocks:
            break
        for q in range(bounds[block], bounds[block + 1]):
            qq = q - first
            qi = query_order[q]
            a = qv[qo[qi] : qo[qi + 1]]
            n = a.shape[0]
            skip = exclude[qi]
            if cached and n != env_n:
                _envelopes_for_length(
                    tv, to, n, radius, frac, env_lo, env_up, qmax, qmin
                )
                env_n = n
            _query_range_and_kim(a, skip, to, ends, qlo, qhi, lbs)
            if nt <= _RANK_ALL:
                order = _rank_order(lbs, sort_a)
            else:
                order = _argsort_into(lbs, sort_a, sort_b, sort_ka, sort_kb)
            best_cost = np.inf
            best_d = np.inf
            best_idx = -1
            n_pend = 0
            table_ready = False
            # One pass more than the candidates (oi == nt), so that the lanes
            # are scored at one call site (a second one doubles the compile
            # time of this kernel).
            for oi in range(nt + 1):
                last = oi == nt
                if not last:
                    t = order[oi]
                    if t == skip:
                        continue
                    thr = best_cost * (1.0 + _SLACK)
                    last = lbs[t] > thr
                if not last:
                    # (No views of the shared arrays per candidate: see
                    # _keogh_terms.)
                    m = to[t + 1] - to[t]
                    r = pair_radius(n, m, radius, frac)
                    full_band = r < 0 or r >= max(n, m)
                    # LB_Keogh, per row (for early abandoning).
                    if full_band:
                        keogh = _keogh_terms(a, gmin, gmax, t, terms, zero, d, thr)
                    else:
                        slot = t if cached else 0
                        if not cached:
                            b = tv[to[t] : to[t + 1]]
                            _envelope_into(b, n, r, env_lo[0], env_up[0], qmax, qmin)
                        keogh = _keogh_terms(
                            a, env_lo[slot], env_up[slot], zero - 1, terms, zero, d, thr
                        )
                    if keogh > thr:
                        continue
                    if full_band:
                        # The column bound (tighter than the reverse LB_Keogh
                        # but for a bin's width: 35 to 29 candidates scored per
                        # query on ItalyPowerDemand).
                        if not table_ready:
                            _value_table(a, sq, kq, grid, bin_lo, bin_hi, table)
                            table_ready = True
                        if _column_bound(lbs[t], tbin, to[t], m, table) > thr:
                            continue
                    acc = 0.0
                    tail[n] = 0.0
                    for i in range(n - 1, -1, -1):
                        acc += terms[i]
                        tail[i] = acc
                    if best_idx < 0 and best_cost == np.inf:
                        if m == n:
                            # The first candidate's diagonal path (a warping path
                            # in every band): an upper bound of its cost, summed
                            # as the recursion sums (rounding is monotone), to
                            # start the lanes from.
                            diag = 0.0
                            for i in range(n):
                                diag = _cell_cost(a, i, tvt, to[t] + i, zero, d) + diag
                            best_cost = diag
                        else:
                            # One by one: it sets the best cost.
                            cost = _dtw_rows(
                                a, tvt, to[t], m, zero, d, r, thr, tail, prev, curr,
                                cbuf,
                            )  # fmt: skip
                            if cost < np.inf:
                                best_idx = t
                                best_d = np.sqrt(cost)
                                best_cost = cost
                            continue
                    # Gather: the candidate's band, tail and frames into a lane.
                    lane_t[n_pend] = t
                    mlen[n_pend] = m
                    rad[n_pend] = r
                    for i in range(n + 1):
                        tails[i * LANES + n_pend] = tail[i]
                    for k in range(d):
                        for j in range(m):
                            bl[k, j * LANES + n_pend] = tvt[k, to[t] + j]
                    n_pend += 1
                    if n_pend < LANES:
                        continue
                if n_pend > 0:
                    best_idx, best_d, best_cost = _score_lanes(
                        a,
                        tvt,
                        to,
                        n_pend,
                        lane_t,
                        mlen,
                        rad,
                        tails,
                        bl,
                        lprev,
                        lcurr,
                        lcb,
                        llo,
                        lhi,
                        lout,
                        rm,
                        tail,
                        prev,
                        curr,
                        cbuf,
                        best_idx,
                        best_d,
                        best_cost,
                    )
                    n_pend = 0
                if last:
                    break
            out_idx[qq] = best_idx
            out_cost[qq] = best_cost
    return out_idx, out_cost
