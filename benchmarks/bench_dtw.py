"""Benchmark 1-NN DTW classification: DTWNearestTemplate against Python peers.

Fit + predict time of full-window (no band) 1-NN DTW on the UCR/UEA splits
GunPoint, BasicMotions (multivariate) and JapaneseVowels (variable length,
12 channels), on one thread (and two, for sksew's ``n_jobs=2`` rows), for:

* sksew ``DTWNearestTemplate`` (pruned exact search) and sksew ``cdist_dtw``
  + argmin (the full matrix), each with ``n_jobs=1`` and ``n_jobs=2``;
* tslearn ``KNeighborsTimeSeriesClassifier(metric="dtw")``;
* aeon and sktime ``KNeighborsTimeSeriesClassifier(distance="dtw")``;
* dtaidistance ``distance_matrix_fast`` (C, ``parallel=False``) + argmin.

Every method's accuracy is printed and checked equal to sksew's. Each time is
the median of ``--repeats`` runs after one warm-up run (so JIT compilation is
excluded); the methods take turns in each round, so the ratios measured in
one run share the machine's load. The first-call time is measured in fresh
processes with a warm numba cache: the import of ``sksew.neighbors`` and the
first fit + predict.

More sections (``--section nn`` / ``few`` / ``crossover`` / ``matrix`` / ``threads`` /
``balance``;
``all`` by default):

* **nn**: the pruned 1-NN (``DTWNearestTemplate`` fit + predict, one thread)
  against dtaidistance's matrix + argmin, wall and process CPU times (the CPU
  time of a one-thread call is what its wall time would be on a quiet
  machine, so its ratio holds under load);
* **few**: the same on synthetic short univariate series against a few
  templates (z-normalised sines with drift, four classes; ``FEW_CASES``), and
  on real ones ("UCR 20": the 20 training series of aeon's UnitTest part of
  Chinatown, 24 frames, against 600 perturbed copies of its series);
  with ``--warm``, nn and few time each call after an untimed call of the same
  method (repeated calls on warm caches; see ``_median_times``);
* **crossover**: for a few univariate templates, the pruned search's time over
  that of every cost (``_nearest_by_matrix``), on a grid of template counts,
  lengths and kinds of data: the grid behind ``_MATRIX_SEARCH_MAX_FRAMES``,
  with, where the search times both ways on a sample of the queries
  (``_nearest_probed``), its time over that of the faster way;
* **balance**: where the time of the pruned 1-NN with ``n_jobs=2`` goes:
  kernel CPU time on one and two threads, the serial part, the second
  thread's late start, the end of the call, and the predicted speed-up on two
  idle cores (see ``balance_table``);

* **matrix**: the full distance matrix, test against train, of sksew
  ``cdist_dtw`` (one thread) and dtaidistance ``distance_matrix_fast``
  (``parallel=False``, C), with no band and with a Sakoe-Chiba radius of 10 %
  of the length (dtaidistance's ``window`` is sksew's radius + 1), on the
  datasets above plus ArrowHead (the issue's figure) and ItalyPowerDemand
  (length 24); the largest relative difference of the two matrices is shown.
* **threads**: ``n_jobs=1`` against ``n_jobs=2`` for the pruned 1-NN
  (``DTWNearestTemplate`` fit + predict) and ``cdist_dtw``, with the 1-NN of
  dtaidistance (matrix + argmin, one thread) for the ratio, and the
  throughput of two ``n_jobs=1`` calls run at once in two threads (``pair``:
  twice the one-call time over the wall time of the pair; their Python parts
  contend for the GIL, so it is a reference, not a bound) and, for the
  pruned 1-NN, of two copies of its whole kernel search run at once on the
  kept thread pool (``kernel pair``: what two cores give the compiled part);
  with ``--alone``, ``n_jobs=1`` and ``n_jobs=2`` of one method take turns with
  each other only, the pruned 1-NN timing ``predict`` on estimators fitted once.
  ``speed-up`` is the ratio of the median times, ``min`` that of the smallest
  ones (the host's other jobs only add time: the smallest is the time on idle
  cores), ``paired`` the median of each round's ratio (the two calls of a
  round run one after the other, in alternate order with ``--alone``, so a
  host whose speed drifts over seconds moves both alike). Above the table and
  below it, ``host_cores.py``'s probe says whether the two CPUs are two cores
  or one core's two hyperthreads, on which no DTW search runs 2x faster on
  two threads, and ``host`` gives its slow-down just before and after each
  dataset (``--wait-for-cores SECONDS``: each dataset waits until it reads
  two cores);

Run by hand (the data ship with aeon; the peers are the ``bench`` extra)::

    python benchmarks/bench_dtw.py --repeats 5
    python benchmarks/bench_dtw.py --section nn matrix balance --repeats 5
    python benchmarks/bench_dtw.py --section threads balance --repeats 7  # quiet

Threads are pinned to one (``NUMBA_NUM_THREADS``, ``OMP_NUM_THREADS``, ...)
before anything is imported.
"""

import os

for _var in (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

DATASETS = ("GunPoint", "BasicMotions", "JapaneseVowels")
MATRIX_DATASETS = (
    "ArrowHead",
    "GunPoint",
    "BasicMotions",
    "JapaneseVowels",
    "ItalyPowerDemand",
)


def load(name):
    """Train/test split as lists of (n_frames, n_channels) arrays, aeon's labels."""
    from aeon import datasets

    loader = {
        "GunPoint": datasets.load_gunpoint,
        "BasicMotions": datasets.load_basic_motions,
        "JapaneseVowels": datasets.load_japanese_vowels,
        "ArrowHead": datasets.load_arrow_head,
        "ItalyPowerDemand": datasets.load_italy_power_demand,
    }[name]
    out = []
    for split in ("train", "test"):
        X, y = loader(split=split)
        out.append(([np.ascontiguousarray(np.asarray(x, float).T) for x in X], y))
    return out


# Each runner takes (train, y_train, test) as lists of (n_frames, n_channels)
# arrays and returns predicted labels.
def run_sksew(n_jobs):
    def run(train, y_train, test):
        from sksew.neighbors import DTWNearestTemplate

        return DTWNearestTemplate(n_jobs=n_jobs).fit(train, y_train).predict(test)

    return run


def run_sksew_cdist(n_jobs):
    def run(train, y_train, test):
        from sksew.metrics import cdist_dtw

        return y_train[cdist_dtw(test, train, n_jobs=n_jobs).argmin(axis=1)]

    return run


def run_tslearn(train, y_train, test):
    from tslearn.neighbors import KNeighborsTimeSeriesClassifier
    from tslearn.utils import to_time_series_dataset

    clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, metric="dtw", n_jobs=1)
    clf.fit(to_time_series_dataset(train), y_train)
    return clf.predict(to_time_series_dataset(test))


def _aeon_form(trials):
    if len({t.shape[0] for t in trials}) == 1:
        return np.stack([t.T for t in trials])
    return [np.ascontiguousarray(t.T) for t in trials]


def run_aeon(train, y_train, test):
    from aeon.classification.distance_based import KNeighborsTimeSeriesClassifier

    clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, distance="dtw", n_jobs=1)
    return clf.fit(_aeon_form(train), y_train).predict(_aeon_form(test))


def run_sktime(train, y_train, test):
    from sktime.classification.distance_based import KNeighborsTimeSeriesClassifier

    clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, distance="dtw", n_jobs=1)
    if len({t.shape[0] for t in train + test}) != 1:
        # sktime 1.2's estimator tags say capability:unequal_length=False
        raise NotImplementedError("sktime's KNN rejects unequal lengths")
    return clf.fit(_aeon_form(train), y_train).predict(_aeon_form(test))


def run_dtaidistance(train, y_train, test):
    from dtaidistance import dtw, dtw_ndim

    series = list(test) + list(train)
    block = ((0, len(test)), (len(test), len(series)))
    if train[0].shape[1] == 1:
        series = [np.ascontiguousarray(s[:, 0]) for s in series]
        D = dtw.distance_matrix_fast(series, block=block, parallel=False, compact=False)
    else:
        D = dtw_ndim.distance_matrix_fast(
            series, block=block, parallel=False, compact=False
        )
    D = np.asarray(D)[: len(test), len(test) :]
    return y_train[D.argmin(axis=1)]


RUNNERS = {
    "sksew DTWNearestTemplate": run_sksew(1),
    "sksew DTWNearestTemplate n_jobs=2": run_sksew(2),
    "sksew cdist_dtw + argmin": run_sksew_cdist(1),
    "sksew cdist_dtw + argmin n_jobs=2": run_sksew_cdist(2),
    "tslearn": run_tslearn,
    "aeon": run_aeon,
    "sktime": run_sktime,
    "dtaidistance": run_dtaidistance,
}
OURS = {"sksew DTWNearestTemplate", "sksew DTWNearestTemplate n_jobs=2"}


def time_methods(methods, data, repeats):
    """Median fit+predict time and accuracy of each method.

    Every method runs once untimed (JIT compilation), then the methods take
    turns, ``repeats`` rounds, so a change of machine load hits them alike.
    """
    (train, y_train), (test, y_test) = data
    results, times = {}, {}
    for method in methods:
        try:
            pred = RUNNERS[method](train, y_train, test)
        except Exception as exc:  # a peer missing or unable: say so
            results[method] = (np.nan, f"n/a ({type(exc).__name__}: {exc})"[:70])
            continue
        results[method] = (np.nan, float(np.mean(np.asarray(pred) == y_test)))
        times[method] = []
    for _ in range(repeats):
        for method in times:
            t0 = time.perf_counter()
            RUNNERS[method](train, y_train, test)
            times[method].append(time.perf_counter() - t0)
    for method, ts in times.items():
        results[method] = (statistics.median(ts), results[method][1])
    return results


_FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from sksew.neighbors import DTWNearestTemplate
t1 = time.perf_counter()
rng = np.random.default_rng(0)
X = [rng.normal(size=(int(n), 2)) for n in rng.integers(20, 40, 10)]
DTWNearestTemplate().fit(X, [0, 1] * 5).predict(X)
DTWNearestTemplate(n_neighbors=3).fit(X, [0, 1] * 5).predict(X)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def first_call(repeats):
    """Import and first fit+predict times in fresh processes (cache warmed)."""
    subprocess.run([sys.executable, "-c", _FIRST_CALL], check=True, capture_output=True)
    runs = []
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", _FIRST_CALL],
            check=True,
            capture_output=True,
            text=True,
        )
        runs.append([float(v) for v in out.stdout.split()])
    runs = np.array(runs)
    return float(np.median(runs[:, 0])), float(np.median(runs[:, 1]))


def _dtai_matrix(test, train, window=None):
    """dtaidistance's test x train matrix, one thread (window: its own unit)."""
    from dtaidistance import dtw, dtw_ndim

    series = list(test) + list(train)
    block = ((0, len(test)), (len(test), len(series)))
    kw = {} if window is None else {"window": window}
    if train[0].shape[1] == 1:
        series = [np.ascontiguousarray(s[:, 0]) for s in series]
        D = dtw.distance_matrix_fast(
            series, block=block, parallel=False, compact=False, **kw
        )
    else:
        D = dtw_ndim.distance_matrix_fast(
            series, block=block, parallel=False, compact=False, **kw
        )
    return np.asarray(D)[: len(test), len(test) :]


def _median_times(
    funcs, repeats, cpu=False, warm=False, lowest=False, rounds=None, alternate=False
):
    """Median time of each function, taking turns (one warm-up call each).

    With ``lowest`` (and not ``cpu``), also the smallest wall time of each,
    as a third item: the host's other jobs only ever add time, so the
    smallest of the rounds is the time on idle cores, which for a threaded
    call the CPU time cannot give.

    ``rounds``: a dict that receives each function's wall time of every
    round (a list per name), for ratios within a round. With ``alternate``,
    every other round takes the functions in reverse order, so that none is
    always the first after the other's call.

    With ``cpu``, also the median and the smallest process CPU times
    (``time.process_time``), as a third and a fourth item: for one-thread
    calls the CPU time is what the wall time would be on a quiet machine, so
    ratios of CPU times hold under load, and since the other jobs only ever
    add time, the smallest of several rounds is the steadiest figure.

    With ``warm``, each timed call follows an untimed call of the same
    function: the time of a call repeated on warm caches. Taking turns, each
    call otherwise starts on caches the other method has just filled, which
    costs a short call a larger share of its time than a long one.
    """
    outs = {name: f() for name, f in funcs.items()}
    times = {name: [] for name in funcs}
    cpus = {name: [] for name in funcs}
    for r in range(repeats):
        names = list(funcs)
        for name in names[::-1] if alternate and r % 2 else names:
            f = funcs[name]
            if warm:
                f()
            t0, c0 = time.perf_counter(), time.process_time()
            f()
            times[name].append(time.perf_counter() - t0)
            cpus[name].append(time.process_time() - c0)
    if rounds is not None:
        rounds.update(times)
    wall = {n: statistics.median(t) for n, t in times.items()}
    if cpu:
        median = {n: statistics.median(t) for n, t in cpus.items()}
        return wall, outs, median, {n: min(t) for n, t in cpus.items()}
    if lowest:
        return wall, outs, {n: min(t) for n, t in times.items()}
    return wall, outs


def _time_nn(train, y_train, test, repeats, warm=False):
    """:func:`_median_times` (with CPU) of the pruned 1-NN (fit + predict, one
    thread) and dtaidistance's matrix + argmin."""
    from sksew.neighbors import DTWNearestTemplate

    funcs = {
        "nn": lambda: DTWNearestTemplate(n_jobs=1).fit(train, y_train).predict(test),
        "dtai": lambda: y_train[_dtai_matrix(test, train).argmin(axis=1)],
    }
    wall, out, cpu, low = _median_times(funcs, repeats, cpu=True, warm=warm)
    return wall, cpu, low, out


# (templates, queries, frames) of the few-templates section.
FEW_CASES = [(3, 2000, 24), (5, 1000, 24), (8, 1000, 24), (20, 600, 24), (3, 2000, 60)]
FEW_CASES += [(67, 600, 24)]


def _few_trials(rng, n, length):
    """Z-normalised sines with drift, four classes (by frequency), and labels."""
    t = np.linspace(0, 1, length)
    trials, labels = [], np.arange(n) % 4
    for c in labels:
        s = np.sin(2 * np.pi * (c + 1) * (t + rng.uniform(-0.1, 0.1)))
        s = s + 0.3 * rng.normal(size=length).cumsum() / np.sqrt(length)
        trials.append(((s - s.mean()) / s.std())[:, None])
    return trials, labels


def _chinatown_trials(rng, n_queries):
    """Real short series, many queries: aeon's UnitTest set (a part of UCR's
    Chinatown, hourly pedestrian counts, 24 frames) gives the 20 training
    series as templates; the queries are copies of its 42 series, each warped
    in time (up to 5 % of its length), scaled by 0.9-1.1 and given noise of
    5 % of its spread."""
    import warnings

    from aeon import datasets

    series, labels = [], []
    for split in ("train", "test"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            X, y = datasets.load_unit_test(split=split)
        series += [np.asarray(x, float)[0] for x in X]
        labels += list(y)
    t = np.linspace(0.0, 1.0, len(series[0]))
    queries = []
    for i in range(n_queries):
        s = series[i % len(series)]
        phase = rng.uniform(0.0, 2 * np.pi)
        warp = np.clip(t + 0.05 * np.sin(phase + 2 * np.pi * t), 0.0, 1.0)
        q = np.interp(warp, t, s) * rng.uniform(0.9, 1.1)
        queries.append((q + rng.normal(scale=0.05 * s.std(), size=len(s)))[:, None])
    templates = [x[:, None] for x in series[:20]]
    return templates, np.asarray(labels[:20]), queries


def few_table(repeats, warm=False):
    """Short univariate series against a few templates (synthetic, seed 0).

    One template per class, or a handful: the case where the pruned search
    has little to prune and the lanes little to fill. The last row is real
    series (:func:`_chinatown_trials`): 20 templates, 600 queries.
    """
    print(
        f"{'templates':>9} {'queries':>7} {'frames':>6} {'sksew cpu':>9} "
        f"{'dtai cpu':>9} {'cpu ratio':>9} {'min ratio':>9}"
    )
    for n_templates, n_queries, length in FEW_CASES + [("UCR 20", 600, 24)]:
        rng = np.random.default_rng(0)
        if n_templates == "UCR 20":
            train, y_train, test = _chinatown_trials(rng, n_queries)
        else:
            train, y_train = _few_trials(rng, n_templates, length)
            test, _ = _few_trials(rng, n_queries, length)
        _, c, low, out = _time_nn(train, y_train, test, repeats, warm)
        assert np.array_equal(out["nn"], out["dtai"])
        print(
            f"{n_templates:>9} {n_queries:>7} {length:>6} {c['nn']:>9.4f} "
            f"{c['dtai']:>9.4f} {c['dtai'] / c['nn']:>9.1f} "
            f"{low['dtai'] / low['nn']:>9.1f}",
            flush=True,
        )


def _crossover_trials(rng, n, length, kind, templates=None):
    """Trials of ``crossover_table``: z-normalised sines or walks, or noisy
    copies of ``templates`` (random walks)."""
    if kind == "noisy":
        if templates is None:
            return [rng.normal(size=(length, 1)).cumsum(axis=0) for _ in range(n)]
        k = len(templates)
        return [templates[i % k] + 0.8 * rng.normal(size=(length, 1)) for i in range(n)]
    if kind == "sine":
        return _few_trials(rng, n, length)[0]
    t = np.linspace(0, 1, length)
    walks = [rng.normal(size=length).cumsum() + (i % 4) * 2 * t for i in range(n)]
    return [((s - s.mean()) / s.std())[:, None] for s in walks]


def crossover_table(repeats):
    """Pruned search time over matrix search time, few univariate templates.

    The grid behind ``_MATRIX_SEARCH_MAX_FRAMES``: the smallest of
    ``repeats`` (at least 9) calls of each way on the same packed trials,
    1000 queries against 3-24 templates of 24, 40 and 60 frames, three kinds
    of data (z-normalised sines and walks, noisy copies of random walks).
    Above 1 the matrix is faster. Where the search times both ways on a
    sample and takes the faster (``_nearest_probed``: more than
    ``_MATRIX_SEARCH_MAX_FRAMES`` frames in all, up to ``_PROBE_MAX_FRAMES``),
    its time over that of the faster way follows, after a slash (1.00: it
    costs nothing and chose well). Every way gives the same answers
    (checked).
    """
    from sksew.metrics import _dtw
    from sksew.utils._trials import pack_trials

    def smallest(f):
        f()
        best = np.inf
        for _ in range(max(repeats, 9)):
            t0 = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t0)
        return best

    n_queries = 1000
    print(
        "kind  frames  templates x frames = frames in all: pruned / matrix"
        "[/ probed over the faster]"
    )
    for kind in ("sine", "walk", "noisy"):
        for length in (24, 40, 60):
            row = []
            for n_templates in (3, 5, 8, 12, 16, 20, 24):
                rng = np.random.default_rng(n_templates + length)
                templates = _crossover_trials(rng, n_templates, length, kind)
                queries = _crossover_trials(
                    rng, n_queries, length, kind, templates if kind == "noisy" else None
                )
                exclude = np.full(n_queries, -1, np.int64)
                _, tv, to, shared, max_len, total = _dtw._search_templates(templates)
                qv, qo = pack_trials(queries)

                def pruned():
                    return _dtw._nearest_pruned(
                        qv, qo, tv, to, shared, max_len, total, -1, 0.0, False,
                        exclude, 1,
                    )  # fmt: skip

                def matrix():
                    return _dtw._nearest_by_matrix(
                        qv, qo, tv, to, -1, 0.0, False, exclude, 1
                    )

                def probed():
                    return _dtw._nearest_probed(
                        qv, qo, tv, to, shared, max_len, total, -1, 0.0, False,
                        exclude, 1,
                    )  # fmt: skip

                for a, b, c in zip(pruned(), matrix(), probed(), strict=True):
                    assert np.array_equal(a, b) and np.array_equal(a, c)
                times = smallest(pruned), smallest(matrix)
                cell = f"{n_templates}x{length}={int(total)}:{times[0] / times[1]:.2f}"
                if _dtw._MATRIX_SEARCH_MAX_FRAMES < total <= _dtw._PROBE_MAX_FRAMES:
                    cell += f"/{smallest(probed) / min(times):.2f}"
                row.append(cell)
            print(f"{kind:<5} {length:>6}  " + " ".join(row), flush=True)


def nn_table(names, repeats, warm=False):
    """Pruned 1-NN (one thread) against dtaidistance's matrix + argmin.

    Beside the medians, the ratio of the smallest CPU times of the rounds
    ("min ratio"): on a shared machine the other jobs only ever add time, so
    the smallest of several rounds is the steadiest figure.
    """

    print(
        f"{'dataset':<17} {'queries':>7} {'templ.':>6} {'length':>7} {'ch':>3} "
        f"{'sksew (s)':>9} {'dtai (s)':>9} {'ratio':>6} {'sksew cpu':>9} "
        f"{'dtai cpu':>9} {'cpu ratio':>9} {'min ratio':>9}"
    )
    for name in names:
        (train, y_train), (test, _) = load(name)
        t, c, low, out = _time_nn(train, y_train, test, repeats, warm)
        assert np.array_equal(out["nn"], out["dtai"]) or name == "JapaneseVowels"
        lens = [x.shape[0] for x in train + test]
        length = f"{min(lens)}-{max(lens)}" if min(lens) < max(lens) else str(lens[0])
        print(
            f"{name:<17} {len(test):>7} {len(train):>6} {length:>7} "
            f"{train[0].shape[1]:>3} {t['nn']:>9.4f} {t['dtai']:>9.4f} "
            f"{t['dtai'] / t['nn']:>6.1f} {c['nn']:>9.4f} {c['dtai']:>9.4f} "
            f"{c['dtai'] / c['nn']:>9.1f} {low['dtai'] / low['nn']:>9.1f}",
            flush=True,
        )


def matrix_table(names, repeats):
    """Full test x train matrix: sksew cdist_dtw against dtaidistance."""
    from sksew.metrics import cdist_dtw

    print(
        f"{'dataset':<17} {'window':>7} {'cells (M)':>9} {'sksew (s)':>9} "
        f"{'dtai (s)':>9} {'dtai/sksew':>10} {'sksew Mc/s':>10} {'max rel diff':>12}"
    )
    for name in names:
        (train, _), (test, _) = load(name)
        max_len = max(t.shape[0] for t in train + test)
        for label, radius in (("none", None), ("10%", int(0.1 * max_len))):
            funcs = {
                "sksew": lambda r=radius: cdist_dtw(test, train, window=r, n_jobs=1),
                "dtai": lambda r=radius: _dtai_matrix(
                    test, train, None if r is None else r + 1
                ),
            }
            t, out = _median_times(funcs, repeats)
            ref = out["dtai"]
            rel = np.max(np.abs(out["sksew"] - ref) / np.maximum(ref, 1e-300))
            cells = sum(a.shape[0] * b.shape[0] for a in test for b in train)
            if radius is not None:  # cells inside the band
                cells = sum(
                    _band_cells(a.shape[0], b.shape[0], radius)
                    for a in test
                    for b in train
                )
            print(
                f"{name:<17} {label:>7} {cells / 1e6:>9.1f} {t['sksew']:>9.3f} "
                f"{t['dtai']:>9.3f} {t['dtai'] / t['sksew']:>10.2f} "
                f"{cells / t['sksew'] / 1e6:>10.0f} {rel:>12.1e}",
                flush=True,
            )


def _band_cells(n, m, radius):
    i = np.arange(n)
    lo = np.maximum(i - radius - max(0, n - m), 0)
    hi = np.minimum(i + radius + max(0, m - n), m - 1)
    return int((hi - lo + 1).sum())


def _pair_throughput(func, repeats):
    """Throughput of two ``func()`` calls at once in two threads, over one.

    Twice the median time of one call over the median wall time of two
    concurrent calls (the rounds alternate): the speed-up two cores give to
    two independent searches.
    """
    import threading

    func()
    one, pair = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        one.append(time.perf_counter() - t0)
        threads = [threading.Thread(target=func) for _ in range(2)]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        pair.append(time.perf_counter() - t0)
    return 2 * statistics.median(one) / statistics.median(pair)


def _kernel_pair(train, test, repeats):
    """Throughput of two copies of the whole pruned search at once, over one.

    The kernel of ``DTWNearestTemplate().fit(train).predict(test)`` on all
    the queries, once alone and twice at once on the kept thread pool (no
    Python between blocks): what two cores give the compiled part.
    """
    from sksew.metrics import _dtw
    from sksew.utils._threads import run_blocks
    from sksew.utils._trials import pack_trials

    tv, to = pack_trials(train)
    qv, qo = pack_trials(test)
    shared = _dtw._template_arrays(tv, to)
    nq = len(test)
    lanes = _dtw._lane_search(tv, to, False, nq)
    pairs = _dtw._pair_search(to, False, nq, np.diff(qo))
    exclude = np.full(nq, -1, dtype=np.int64)

    def search():
        return _dtw._nearest_block(
            qv, qo, tv, to, shared, -1, 0.0, False, exclude, 0, nq, lanes, pairs
        )

    search()
    run_blocks(search, [(), ()], 2)
    one, pair = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        search()
        one.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_blocks(search, [(), ()], 2)
        pair.append(time.perf_counter() - t0)
    return 2 * statistics.median(one) / statistics.median(pair)


def threads_table(names, repeats, alone=False, wait=None):
    """n_jobs=1 against n_jobs=2: pruned 1-NN and cdist_dtw, and two at once.

    With ``alone``, ``n_jobs=1`` and ``n_jobs=2`` of one method take turns
    with each other only (the other method and dtaidistance timed apart), and
    the pruned 1-NN times ``predict`` on estimators fitted once: the speed-up
    of the call itself, on caches the other method has not just filled.

    Each dataset's rows end with ``host``: the slow-down of
    ``host_cores.py``'s DTW-like loop on both CPUs at once, just before the
    dataset's timings and just after (about 1 on two cores, near 2 on one
    core's two hyperthreads). With ``wait`` (seconds), each dataset first
    waits, for up to that long, until the probe reads two cores.
    """
    from host_cores import probe, summary, wait_for_cores

    from sksew.metrics import cdist_dtw
    from sksew.neighbors import DTWNearestTemplate

    # Whether the two CPUs are two cores, before the table and after it.
    print("\n".join(summary(probe())), flush=True)
    print(
        f"{'dataset':<17} {'method':<20} {'n_jobs=1':>9} {'n_jobs=2':>9} "
        f"{'speed-up':>8} {'min':>5} {'paired':>6} {'pair':>6} {'kernel pair':>11} "
        f"{'dtai 1-NN / n_jobs=1':>21} {'host':>9}"
    )
    for name in names:
        (train, y_train), (test, _) = load(name)
        rounds = {}
        if wait:
            before, waited = wait_for_cores(wait)
            print(f"# {name}: waited {waited:.0f} s for two cores", flush=True)
        else:
            before = probe(20)["DTW-like loop"][3]

        def nn(n_jobs):
            clf = DTWNearestTemplate(n_jobs=n_jobs).fit(train, y_train)
            return clf.predict(test)

        funcs = {
            "nn1": lambda: nn(1),
            "nn2": lambda: nn(2),
            "cd1": lambda: cdist_dtw(test, train, n_jobs=1),
            "cd2": lambda: cdist_dtw(test, train, n_jobs=2),
            "dtai": lambda: y_train[_dtai_matrix(test, train).argmin(axis=1)],
        }
        if alone:
            one = DTWNearestTemplate(n_jobs=1).fit(train, y_train)
            two = DTWNearestTemplate(n_jobs=2).fit(train, y_train)
            predict = {
                "nn1": lambda: one.predict(test),
                "nn2": lambda: two.predict(test),
            }
            t, out, low = {}, {}, {}
            for group in (("nn1", "nn2"), ("cd1", "cd2"), ("dtai",)):
                group = {k: predict[k] if k in predict else funcs[k] for k in group}
                times, outs, lows = _median_times(
                    group, repeats, lowest=True, rounds=rounds, alternate=True
                )
                t.update(times)
                out.update(outs)
                low.update(lows)
        else:
            t, out, low = _median_times(funcs, repeats, lowest=True, rounds=rounds)
        assert np.array_equal(out["nn1"], out["nn2"])
        assert np.array_equal(out["cd1"], out["cd2"])
        kernel_pair = _kernel_pair(train, test, repeats)
        host = f"{before:.2f}/{probe(20)['DTW-like loop'][3]:.2f}"
        for label, k in (("DTWNearestTemplate", "nn"), ("cdist_dtw", "cd")):
            pair = _pair_throughput(funcs[k + "1"], repeats)
            kp = f"{kernel_pair:>11.2f}" if k == "nn" else f"{'':>11}"
            paired = statistics.median(
                a / b for a, b in zip(rounds[k + "1"], rounds[k + "2"])
            )
            print(
                f"{name:<17} {label:<20} {t[k + '1']:>9.4f} {t[k + '2']:>9.4f} "
                f"{t[k + '1'] / t[k + '2']:>8.2f} {low[k + '1'] / low[k + '2']:>5.2f} "
                f"{paired:>6.2f} {pair:>6.2f} {kp} "
                f"{t['dtai'] / t[k + '1']:>21.1f} {host:>9}",
                flush=True,
            )
    print("\n".join(summary(probe())), flush=True)


# The kernels of the pruned 1-NN (one call per thread of a search).
PRUNED_KERNELS = ("nearest_template", "nearest_template_lanes")


def _recorded_calls(func, kernel_names):
    """Call ``func()`` with the DTW kernels ``kernel_names`` timed per call.

    Returns ``(process CPU time, wall time, calls)``: each kernel call as
    ``(thread, CPU time, start, end)``, its own thread CPU time
    (``time.thread_time``, which the machine's load does not inflate) and
    its wall start and end from the start of ``func()``.
    """
    import threading

    from sksew.metrics import _dtw_kernels

    kernels = {name: getattr(_dtw_kernels, name) for name in kernel_names}
    calls = []

    def timed(kernel):
        def run(*args):
            w0, c0 = time.perf_counter(), time.thread_time()
            out = kernel(*args)
            c1, w1 = time.thread_time(), time.perf_counter()
            calls.append((threading.get_ident(), c1 - c0, w0 - t0, w1 - t0))
            return out

        return run

    for name, kernel in kernels.items():
        setattr(_dtw_kernels, name, timed(kernel))
    try:
        c0 = time.process_time()
        t0 = time.perf_counter()
        func()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
    finally:
        for name, kernel in kernels.items():
            setattr(_dtw_kernels, name, kernel)
    return cpu, wall, calls


def balance_table(names, repeats):
    """Where the time of the pruned 1-NN goes on two threads.

    Each thread of ``n_jobs=2`` makes one kernel call, which claims blocks of
    queries until none is left (inside the kernel, so the blocks' own times
    are not seen from Python). Per call, from the kernels' CPU times
    (``time.thread_time``, load-insensitive) and wall times: the kernel CPU
    time with ``n_jobs=1`` and summed over the two threads (their ratio is
    what running together costs: the cores' shared caches, clocks or host);
    the serial part (the ``n_jobs=1`` call's CPU time outside the kernel:
    validation, packing); how late the second thread's kernel starts after
    the first's, and the wall time from the last kernel's end to the call's
    end. ``predicted``: the speed-up on two idle cores with the blocks shared
    evenly, ``cpu(n_jobs=1) / (serial + kernel(n_jobs=2) / 2)``.
    """
    from sksew.neighbors import DTWNearestTemplate

    print(
        f"{'dataset':<17} {'kernel 1/2 threads (ms)':>23} {'ratio':>6} "
        f"{'serial (ms)':>11} {'late start':>10} {'end gap':>8} {'predicted':>9}"
    )
    for name in names:
        (train, y_train), (test, _) = load(name)
        one = DTWNearestTemplate(n_jobs=1).fit(train, y_train)
        two = DTWNearestTemplate(n_jobs=2).fit(train, y_train)
        rows = []
        for _ in range(repeats + 1):
            cpu1, _, calls1 = _recorded_calls(lambda: one.predict(test), PRUNED_KERNELS)
            _, wall2, calls2 = _recorded_calls(
                lambda: two.predict(test), PRUNED_KERNELS
            )
            k1 = sum(c for _, c, _, _ in calls1)
            k2 = sum(c for _, c, _, _ in calls2)
            starts = sorted(w0 for _, _, w0, _ in calls2)
            late = starts[1] - starts[0] if len(starts) > 1 else 0.0
            end_gap = wall2 - max(w1 for _, _, _, w1 in calls2)
            serial = cpu1 - k1
            rows.append(
                (k1, k2, k2 / k1, serial, late, end_gap, cpu1 / (serial + k2 / 2))
            )
        med = [statistics.median(r[i] for r in rows[1:]) for i in range(7)]
        print(
            f"{name:<17} {1e3 * med[0]:>11.2f} {1e3 * med[1]:>11.2f} {med[2]:>6.3f} "
            f"{1e3 * med[3]:>11.2f} {1e3 * med[4]:>10.3f} {1e3 * med[5]:>8.3f} "
            f"{med[6]:>9.2f}",
            flush=True,
        )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--datasets", nargs="+", default=list(DATASETS))
    parser.add_argument("--methods", nargs="+", default=list(RUNNERS))
    parser.add_argument(
        "--section",
        nargs="+",
        choices=(
            "peers",
            "nn",
            "few",
            "crossover",
            "matrix",
            "threads",
            "balance",
            "all",
        ),
        default=["all"],
    )
    parser.add_argument("--matrix-datasets", nargs="+", default=list(MATRIX_DATASETS))
    parser.add_argument(
        "--warm",
        action="store_true",
        help="nn and few: time each call after an untimed call of the same method",
    )
    parser.add_argument(
        "--wait-for-cores",
        dest="wait",
        type=float,
        default=None,
        metavar="SECONDS",
        help="threads: before each dataset, wait up to SECONDS until the CPUs "
        "act as two cores (host_cores.py's probe)",
    )
    parser.add_argument(
        "--alone",
        action="store_true",
        help="threads: n_jobs=1 and 2 of one method in turn, apart from the others",
    )
    args = parser.parse_args(argv)
    warnings.filterwarnings("ignore")
    all_sections = {"peers", "nn", "few", "crossover", "matrix", "threads", "balance"}
    sections = all_sections if "all" in args.section else set()
    sections |= set(args.section) - {"all"}
    print(f"# load: {os.getloadavg()}", flush=True)
    if "nn" in sections:
        nn_table(args.matrix_datasets, args.repeats, args.warm)
        print()
    if "few" in sections:
        few_table(args.repeats, args.warm)
        print()
    if "crossover" in sections:
        crossover_table(args.repeats)
        print()
    if "balance" in sections:
        balance_table(args.matrix_datasets, args.repeats)
        print()
    if "matrix" in sections:
        matrix_table(args.matrix_datasets, args.repeats)
        print()
    if "threads" in sections:
        threads_table(args.matrix_datasets, args.repeats, args.alone, args.wait)
        print()
    if "peers" not in sections:
        return 0

    rows = []
    for name in args.datasets:
        results = time_methods(args.methods, load(name), args.repeats)
        ours = results.get("sksew DTWNearestTemplate", (np.nan, np.nan))
        peers = [
            t
            for m, (t, acc) in results.items()
            if m not in OURS and not m.startswith("sksew") and np.isfinite(t)
        ]
        fastest = min(peers) if peers else np.nan
        for method, (t, acc) in results.items():
            same = ""
            if isinstance(acc, float) and isinstance(ours[1], float):
                same = "yes" if acc == ours[1] else "NO"
            rows.append((name, method, t, acc, same, fastest / t if t else np.nan))
        print(
            f"# {name}: fastest peer {fastest:.3f} s, sksew {ours[0]:.3f} s "
            f"-> {fastest / ours[0]:.1f}x",
            flush=True,
        )

    print()
    print(
        f"{'dataset':<15} {'method':<36} {'time (s)':>9} {'accuracy':>9} "
        f"{'same acc':>8} {'fastest peer / time':>19}"
    )
    for name, method, t, acc, same, ratio in rows:
        acc_s = f"{acc:.4f}" if isinstance(acc, float) else acc
        print(f"{name:<15} {method:<36} {t:>9.3f} {acc_s:>9} {same:>8} {ratio:>19.1f}")
    imp, first = first_call(args.repeats)
    print()
    print(
        f"fresh process, warm cache: import sksew.neighbors {imp:.3f} s, "
        f"first fit+predict (1-NN and 3-NN) {first:.3f} s"
    )
    bad = [r for r in rows if r[4] == "NO"]
    if bad:
        print("ACCURACY DIFFERS:", bad)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
