"""Time per Gibbs sweep and peak memory of GPHSMMSegmenter and the NumPy baseline.

Data: 2-D trajectories built from ``C`` random smooth unit shapes (lengths
around ``K / 2``) concatenated in random order with noise, cut into trials of
at most 1,100 frames (a sewing task at 120 Hz is about 9 s), except for the
single 72,000-frame "10-minute recording" case, which is one trial.

Per-sweep time of GPHSMMSegmenter: fits with ``max_iter=1`` and
``max_iter=1 + m`` (``n_init=1``, ``tol=0``) are timed and
``(t_{1+m} - t_1) / (n_iter_{1+m} - n_iter_1)`` is reported, which leaves out
validation, set-up, initialisation, the final Viterbi pass and numba
compilation. The baseline
(``_gphsmm_reference.ReferenceGPHSMM``, textbook ``N x N`` GPs and Python
loops over frames) times its sweeps directly. Both report the median over
``--repeats`` runs. Peak memory: each case runs in a fresh subprocess and
reports its peak resident set size (``ru_maxrss``, the whole process,
interpreter and numba included) and the peak of Python-level allocations
(``tracemalloc``, which sees NumPy arrays but not numba's own allocations).

Usage (one core)::

    NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \\
        python benchmarks/bench_gphsmm.py

``--classes`` instead times whole fits against the number of classes: 1,275
frames of 1-D data (5 true shapes, trials of at most 1,100 frames), K = 60,
``min_length = 15``, ``mean_length = 30``, 5 sweeps (``tol=0``, one restart),
for ``n_classes`` from 3 to 50, with the default class moves and with
``merge_classes=False``; it reports the median fit time over ``--repeats``
fits after one warm-up fit (default and merge-free fits alternate, so that a
change of the shared machine's load falls on both), the classes left with
frames, and the ratio of the two fit times, in wall-clock and in process CPU
time (the fit runs on one thread, so CPU time is the wall time without the
other processes' share of the cores), and the ratio per sweep: the chain's
iterations (sweep, moves, beta, joint; thread CPU time) over their number,
since the two chains may stop after different numbers of sweeps::

    python benchmarks/bench_gphsmm.py --classes

``--moves`` replays the class moves of one such default fit: the chain before
each move round is recorded, and the rounds are replayed on copies, with the
split moves as in the fit and without them, alternating; it reports their
process CPU time per fit (median and minimum of ``--repeats``: on the shared
machine the minimum moves least with the load) beside the merge-free fit's. The
same chains every time, so two versions of the moves compare without the
noise of different fits::

    python benchmarks/bench_gphsmm.py --moves 3 5 10 20 50 --repeats 9

``--frames``, ``--max-length``, ``--channels`` and ``--sweeps`` change the
case (of ``--classes`` and ``--moves``), e.g. ``--classes 5 --frames 2768
--max-length 20 --channels 2 --sweeps 20`` for the per-sweep cost of a longer
default fit.
"""

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from sklearn.exceptions import ConvergenceWarning

HERE = Path(__file__).resolve().parent


def make_trials(n_frames, n_classes, max_length, *, n_channels=2, seed=0):
    """Trials of concatenated noisy unit shapes; returns (trials, labels)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 64)
    shapes = []
    for _ in range(n_classes):
        coef = rng.normal(size=(4, n_channels))
        basis = np.stack([np.sin((j + 1) * np.pi * t) for j in range(4)], axis=1)
        shapes.append(basis @ coef)
    lo, hi = max(2, max_length // 3), max(3, (2 * max_length) // 3)
    values, labels = [], []
    total = 0
    while total < n_frames:
        c = int(rng.integers(n_classes))
        k = int(rng.integers(lo, hi + 1))
        idx = np.linspace(0, 63, k)
        unit = np.stack(
            [np.interp(idx, np.arange(64), shapes[c][:, d]) for d in range(n_channels)],
            axis=1,
        )
        values.append(unit)
        labels.append(np.full(k, c))
        total += k
    x = np.concatenate(values)[:n_frames]
    x = x + 0.05 * rng.normal(size=x.shape)
    y = np.concatenate(labels)[:n_frames]
    trial_len = n_frames if n_frames > 20_000 else 1100
    cuts = list(range(trial_len, n_frames - trial_len // 2, trial_len))
    return np.split(x, cuts), np.split(y, cuts)


def _peak_rss_mb():
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024 if sys.platform != "darwin" else rss / 2**20


def run_case(impl, n_frames, max_length, n_classes, sweeps, repeats):
    """Run one case in this process; return a dict of measurements."""
    import tracemalloc

    trials, _ = make_trials(n_frames, n_classes, max_length)
    min_length = max(1, max_length // 4)
    mean_length = max_length / 2
    times = []
    tracemalloc.start()
    if impl == "sksew":
        from sksew.segmentation import GPHSMMSegmenter

        def fit(n_iter):
            model = GPHSMMSegmenter(
                n_classes=n_classes,
                min_length=min_length,
                max_length=max_length,
                mean_length=mean_length,
                max_iter=n_iter,
                tol=0.0,
                n_init=1,
                random_state=0,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                tic = time.perf_counter()
                model.fit(trials)
                return time.perf_counter() - tic, model.n_iter_

        fit(1)  # compile the kernels (cached on disk afterwards)
        tracemalloc.reset_peak()
        for _ in range(repeats):
            t1, n1 = fit(1)
            tm, nm = fit(1 + sweeps)
            times.append((tm - t1) / max(1, nm - n1))
    else:
        sys.path.insert(0, str(HERE))
        import _gphsmm_reference as ref

        feats = ref.features(trials, use_velocity=True)
        for rep in range(repeats):
            model = ref.ReferenceGPHSMM(
                n_classes,
                min_length=min_length,
                max_length=max_length,
                mean_length=mean_length,
                random_state=rep,
            )
            segs = model.init_segmentations(feats)
            per = []
            for _ in range(sweeps):
                tic = time.perf_counter()
                segs = model.sweep(feats, segs)
                per.append(time.perf_counter() - tic)
            times.append(statistics.median(per))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "impl": impl,
        "T": n_frames,
        "K": max_length,
        "C": n_classes,
        "trials": len(trials),
        "sweep_s": statistics.median(times),
        "tracemalloc_mb": peak / 2**20,
        "rss_mb": _peak_rss_mb(),
    }


CLASS_COUNTS = (3, 5, 10, 20, 30, 50)


def _classes_model(n_classes, merge, max_length, sweeps):
    """The ``--classes`` and ``--moves`` cases' model: one restart, fixed sweeps."""
    from sksew.segmentation import GPHSMMSegmenter

    return GPHSMMSegmenter(
        n_classes=n_classes,
        min_length=max_length // 4,
        max_length=max_length,
        mean_length=max_length / 2,
        max_iter=sweeps,
        tol=0.0,
        n_init=1,
        merge_classes=merge,
        random_state=0,
    )


@contextlib.contextmanager
def _timed_sweeps():
    """Thread CPU time of the chains' iterations, summed, in ``out[0]``.

    An iteration of a chain is its sweep, the class moves after it (when
    scheduled), the update of beta and the joint log probability
    (``_run_chain_single_thread``); the set-up, the initialisation and the
    final pass are left out. Summed over every chain: for fits of one
    restart, as ``_classes_model``'s.
    """
    from sksew.segmentation._gphsmm_gibbs import GibbsChain

    out = [0.0]
    names = ("sweep", "merge_classes", "update_beta", "log_joint")
    originals = {name: getattr(GibbsChain, name) for name in names}

    def timed(method):
        def run(*args, **kwargs):
            cpu = time.thread_time()
            try:
                return method(*args, **kwargs)
            finally:
                out[0] += time.thread_time() - cpu

        return run

    for name, method in originals.items():
        setattr(GibbsChain, name, timed(method))
    try:
        yield out
    finally:
        for name, method in originals.items():
            setattr(GibbsChain, name, method)


def run_classes(
    class_counts, sweeps, repeats, n_frames=1275, max_length=60, n_channels=1
):
    """Fit time against n_classes, with and without the class moves."""

    trials, _ = make_trials(n_frames, 5, max_length, n_channels=n_channels)

    def fit(n_classes, merge):
        model = _classes_model(n_classes, merge, max_length, sweeps)
        with warnings.catch_warnings(), _timed_sweeps() as sweep_cpu:
            warnings.simplefilter("ignore")
            tic, cpu = time.perf_counter(), time.process_time()
            model.fit(trials)
            elapsed = time.perf_counter() - tic
            cpu = time.process_time() - cpu
        used = int(np.count_nonzero(model.class_counts_.sum(axis=1) > 0))
        return elapsed, cpu, used, sweep_cpu[0] / model.n_iter_, model.n_iter_

    fit(3, True)  # compile the kernels
    rows = []
    for n_classes in class_counts:
        row = {"C": n_classes}
        # Default and merge-free fits alternate, so that a change of the
        # machine's load falls on both.
        runs = {True: [], False: []}
        for _ in range(repeats):
            for merge in (True, False):
                runs[merge].append(fit(n_classes, merge))
        for merge, name in ((True, "default"), (False, "merge_free")):
            row[name] = statistics.median(r[0] for r in runs[merge])
            row[name + "_cpu"] = statistics.median(r[1] for r in runs[merge])
        row["used"] = runs[True][0][2]
        row["used_merge_free"] = runs[False][0][2]
        row["ratio"] = row["default"] / row["merge_free"]
        row["ratio_cpu"] = row["default_cpu"] / row["merge_free_cpu"]
        # Each default fit over the merge-free fit right after it: a change
        # of the machine's speed between repeats falls on both of a pair.
        row["ratio_paired"] = statistics.median(
            a[1] / b[1] for a, b in zip(runs[True], runs[False])
        )
        # The chains may stop after different numbers of sweeps: the cost of
        # one sweep and what follows it (moves, beta, joint), CPU time.
        for merge, name in ((True, "default"), (False, "merge_free")):
            row[name + "_sweep"] = statistics.median(r[3] for r in runs[merge])
            row[name + "_sweeps"] = statistics.median(r[4] for r in runs[merge])
        row["ratio_sweep"] = row["default_sweep"] / row["merge_free_sweep"]
        rows.append(row)
        print(
            f"C={n_classes:2d} default {row['default']:.3f} s "
            f"({row['used']} classes used) | merge-free {row['merge_free']:.3f} s "
            f"({row['used_merge_free']} used) | ratio {row['ratio']:.2f} "
            f"(CPU time {row['ratio_cpu']:.2f}, paired {row['ratio_paired']:.2f}) "
            f"| per sweep {1e3 * row['default_sweep']:.1f} ms over "
            f"{row['default_sweeps']:g} sweeps, merge-free "
            f"{1e3 * row['merge_free_sweep']:.1f} ms over "
            f"{row['merge_free_sweeps']:g}: ratio {row['ratio_sweep']:.2f}",
            flush=True,
        )
    headers = ["n_classes", "default fit s", "classes used", "merge-free fit s",
               "classes used (merge-free)", "default / merge-free",
               "same, CPU time", "paired, CPU time", "sweeps",
               "per sweep, CPU time"]  # fmt: skip
    cells = [headers] + [
        [
            str(r["C"]),
            f"{r['default']:.3f}",
            str(r["used"]),
            f"{r['merge_free']:.3f}",
            str(r["used_merge_free"]),
            f"{r['ratio']:.2f}",
            f"{r['ratio_cpu']:.2f}",
            f"{r['ratio_paired']:.2f}",
            f"{r['default_sweeps']:g} / {r['merge_free_sweeps']:g}",
            f"{r['ratio_sweep']:.2f}",
        ]  # fmt: skip
        for r in rows
    ]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    rule = "  ".join("=" * w for w in widths)
    lines = [rule, "  ".join(h.ljust(w) for h, w in zip(headers, widths)), rule]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in cells[1:]]
    lines.append(rule)
    print()
    print("\n".join(lines))
    return rows


def run_moves(
    class_counts, sweeps, repeats, n_frames=1275, max_length=60, n_channels=1
):
    """CPU time of the class moves of one default fit, replayed.

    A default fit (the ``--classes`` case) records the chain before each of
    its move rounds; the rounds are then replayed on copies of those chains,
    with the split moves as in the fit and without them
    (``merge_classes(split=False)``), alternating, ``repeats`` times. The
    same chains every time, so the figures differ by the code only (and by
    the machine's load). The merge-free fit's CPU time is printed beside
    them (medians and minima of ``repeats``).
    """
    import copy

    from sksew.segmentation._gphsmm_gibbs import GibbsChain

    trials, _ = make_trials(n_frames, 5, max_length, n_channels=n_channels)

    def model(n_classes, merge):
        return _classes_model(n_classes, merge, max_length, sweeps)

    merge = GibbsChain.merge_classes
    for n_classes in class_counts:
        rounds = []

        def record(chain, split=True):
            rounds.append((copy.deepcopy(chain), split))
            return merge(chain, split=split)

        GibbsChain.merge_classes = record
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model(n_classes, True).fit(trials)
        finally:
            GibbsChain.merge_classes = merge
        times = {"with splits": [], "without": [], "merge-free fit": []}
        for _ in range(repeats):
            for name in times:
                if name == "merge-free fit":
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        cpu = time.process_time()
                        model(n_classes, False).fit(trials)
                        times[name].append(time.process_time() - cpu)
                    continue
                chains = [copy.deepcopy(chain) for chain, _ in rounds]
                cpu = time.process_time()
                for chain, (_, split) in zip(chains, rounds):
                    chain.merge_classes(split=split and name == "with splits")
                times[name].append(time.process_time() - cpu)
        med = {name: 1e3 * statistics.median(v) for name, v in times.items()}
        low = {name: 1e3 * min(v) for name, v in times.items()}
        with_splits, free = med["with splits"], med["merge-free fit"]
        print(
            f"C={n_classes:2d} moves of one fit, CPU ms: with splits "
            f"{with_splits:.1f} (min {low['with splits']:.1f}), without "
            f"{med['without']:.1f} (min {low['without']:.1f}) ({len(rounds)} "
            f"rounds) | merge-free fit {free:.1f} (min {low['merge-free fit']:.1f})"
            f" | moves / merge-free fit {with_splits / free:.2f} (of the minima "
            f"{low['with splits'] / low['merge-free fit']:.2f})",
            flush=True,
        )


def _subprocess(impl, T, K, C, sweeps, repeats, timeout):
    cmd = [
        sys.executable, __file__, "--one", impl, str(T), str(K), str(C),
        str(sweeps), str(repeats),
    ]  # fmt: skip
    try:
        out = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, check=True
        )
    except subprocess.TimeoutExpired:
        return None
    except subprocess.CalledProcessError as exc:
        print(exc.stderr, file=sys.stderr)
        raise
    return json.loads(out.stdout.strip().splitlines()[-1])


def cases(quick=False):
    """(T, K, C) cases: frames sweep, K sweep, C sweep, the 10-minute goal."""
    frames = [700, 1400, 2750, 5500, 11000, 22000, 44000, 72000]
    out = [(T, 20, 5) for T in frames]
    out += [(5500, K, 5) for K in (10, 40, 80, 160, 240)]
    out += [(5500, 20, C) for C in (2, 8, 16)]
    out += [(72000, 240, 8)]
    if quick:
        out = [(700, 20, 5), (5500, 20, 5)]
    return out


def baseline_allowed(T, K, C):
    """The baseline runs only where one sweep takes seconds, not hours."""
    return T <= 5500 and K <= 40 and C <= 8


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--one", nargs=6, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--sweeps", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument(
        "--classes",
        nargs="*",
        type=int,
        default=None,
        help="time whole fits against n_classes (default 3 5 10 20 30 50)",
    )
    parser.add_argument(
        "--moves",
        nargs="*",
        type=int,
        default=None,
        help="CPU time of one default fit's class moves, replayed (n_classes)",
    )
    parser.add_argument("--frames", type=int, default=1275, help="with --classes")
    parser.add_argument("--max-length", type=int, default=60, help="with --classes")
    parser.add_argument("--channels", type=int, default=1, help="with --classes")
    args = parser.parse_args(argv)
    if args.moves is not None:
        run_moves(
            args.moves or CLASS_COUNTS,
            5 if args.sweeps == 3 else args.sweeps,
            args.repeats,
            n_frames=args.frames,
            max_length=args.max_length,
            n_channels=args.channels,
        )
        return
    if args.classes is not None:
        counts = args.classes or CLASS_COUNTS
        sweeps = 5 if args.sweeps == 3 else args.sweeps
        run_classes(
            counts,
            sweeps,
            args.repeats,
            n_frames=args.frames,
            max_length=args.max_length,
            n_channels=args.channels,
        )
        return
    if args.one:
        impl, *nums = args.one
        T, K, C, sweeps, repeats = (int(v) for v in nums)
        print(json.dumps(run_case(impl, T, K, C, sweeps, repeats)))
        return

    print(
        "threads: NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}"
    )
    rows = []
    for T, K, C in cases(args.quick):
        big = T * K * C > 5500 * 40 * 8
        reps = 1 if big else args.repeats
        res = _subprocess("sksew", T, K, C, args.sweeps, reps, args.timeout)
        base = None
        if baseline_allowed(T, K, C):
            base = _subprocess("reference", T, K, C, 2, 1, args.timeout)
        rows.append((T, K, C, res, base))
        print(_row(T, K, C, res, base), flush=True)
    print()
    print(_rst(rows))


def _fmt(v, spec):
    return "not run" if v is None else format(v, spec)


def _row(T, K, C, res, base):
    s = res["sweep_s"] if res else None
    b = base["sweep_s"] if base else None
    ratio = b / s if (s and b) else None
    return (
        f"T={T:6d} K={K:3d} C={C:2d} sksew {_fmt(s, '.4f')} s/sweep "
        f"rss {_fmt(res and res['rss_mb'], '.0f')} MB "
        f"py-peak {_fmt(res and res['tracemalloc_mb'], '.1f')} MB | baseline "
        f"{_fmt(b, '.3f')} s/sweep | speed-up {_fmt(ratio, '.0f')}"
    )


def _rst(rows):
    headers = [
        "frames", "K", "C", "trials", "sksew s/sweep", "peak RSS MB",
        "py peak MB", "baseline s/sweep", "speed-up",
    ]  # fmt: skip
    cells = [headers]
    for T, K, C, res, base in rows:
        s = res["sweep_s"] if res else None
        b = base["sweep_s"] if base else None
        cells.append(
            [
                str(T), str(K), str(C), str(res["trials"]) if res else "?",
                _fmt(s, ".4f"), _fmt(res and res["rss_mb"], ".0f"),
                _fmt(res and res["tracemalloc_mb"], ".1f"), _fmt(b, ".3f"),
                _fmt(b / s if (s and b) else None, ".0f"),
            ]
        )  # fmt: skip
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    rule = "  ".join("=" * w for w in widths)
    lines = [rule, "  ".join(h.ljust(w) for h, w in zip(headers, widths)), rule]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in cells[1:]]
    lines.append(rule)
    return "\n".join(lines)


if __name__ == "__main__":
    main()
