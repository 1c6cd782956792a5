"""Score GPHSMMSegmenter on the Time Series Segmentation Benchmark (TSSB).

Runs on the series whose classes recur (the TSSB README lists 10) and on the
motion series (GunPoint, UWaveGestureLibrary X/Y/Z/All, Cricket X/Y/Z,
ToeSegmentation 1/2), and prints a reStructuredText table of Covering and
normalized Hamming distance (NHD) beside the published Covering of ClaSP and
BinSeg.

Setting ("known number of classes"): ``n_classes`` is the number of distinct
true segment classes of the series. The published figures closest to this are
TSSB's "known" file, where the methods are given the true number of change
points; both are printed.

Hyper-parameters, one rule for every series:

* ``P``, the series' period, is the lag of the highest autocorrelation after
  the autocorrelation first turns negative (lags below ``min(500, n / 4)``);
  for TSSB series it is close to the length of one concatenated UCR instance
  (GunPoint: 37 = 150 / 4, Ham: 108 = 431 / 4);
* the series is downsampled by block means of ``f`` points, ``f`` chosen so
  that at most ``--max-frames`` frames remain (default 25,000: ``f = 1`` for
  all 20 series, i.e. no downsampling); ``P`` is divided by ``f``;
* segment lengths: ``mean_length = P``, ``min_length = max(2, P // 2)``,
  ``max_length = 2 P``; ``use_velocity=False`` (see the docs page for the
  development runs that chose this rule on 10 *other* TSSB series);
  everything else is GPHSMMSegmenter's default except ``max_iter``,
  ``n_init`` and ``random_state`` (command line).

With ``--regimes`` the same GP-HSMM, with ``variance_as_std=True`` and
``theta=(1, 1, 0, 0)`` (no linear kernel term), is the unit model of a
``RegimeSegmenter(n_regimes=n_classes, n_unit_models=5)`` (the consensus of
five unit models, ``--unit-models``), and the regimes are scored. The unit
model runs without split moves (``split_classes=False``, the guide's regime
settings; ``--unit-splits`` turns them on).
``--dev`` runs the 10 development series instead (Adiac, ArrowHead, Beef, CBF,
Car, Coffee, ECG200, Plane, Trace, SyntheticControl), on which the settings
were chosen.

Predicted labels are upsampled by repetition, change points are the frames
where the label changes, Covering follows TCPDBench (``covering_score``) and NHD
uses Hungarian matching of classes (``normalized_hamming_distance``).

Usage::

    NUMBA_NUM_THREADS=1 python benchmarks/eval_tssb.py \\
        --data ../shared/data/segmentation/tssb
    NUMBA_NUM_THREADS=1 python benchmarks/eval_tssb.py --regimes
    NUMBA_NUM_THREADS=1 python benchmarks/eval_tssb.py --class-bound 2

``--class-bound B`` gives the model ``n_classes = B`` times the true count, as an
upper bound (the moves leave unneeded classes empty); the table then shows the
classes it used (``used``).
"""

import argparse
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.exceptions import ConvergenceWarning

from sksew.metrics import (
    boundaries_from_labels,
    covering_score,
    normalized_hamming_distance,
)

# The TSSB checkout of ../shared/ beside the repository.
DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared/data/segmentation/tssb"

RECURRING = [
    "Crop",
    "EOGHorizontalSignal",
    "EOGVerticalSignal",
    "FreezerRegularTrain",
    "Ham",
    "MelbournePedestrian",
    "MiddlePhalanxOutlineAgeGroup",
    "MiddlePhalanxOutlineCorrect",
    "ProximalPhalanxOutlineCorrect",
    "Strawberry",
]
DEVELOPMENT = [
    "Adiac",
    "ArrowHead",
    "Beef",
    "CBF",
    "Car",
    "Coffee",
    "ECG200",
    "Plane",
    "Trace",
    "SyntheticControl",
]
MOTION = [
    "GunPoint",
    "UWaveGestureLibraryX",
    "UWaveGestureLibraryY",
    "UWaveGestureLibraryZ",
    "UWaveGestureLibraryAll",
    "CricketX",
    "CricketY",
    "CricketZ",
    "ToeSegmentation1",
    "ToeSegmentation2",
]


def load_tssb(data_dir, names=None):
    """Load TSSB series with their change points and per-point classes.

    Parameters
    ----------
    data_dir : path-like
        The ``tssb`` folder (holding ``datasets/`` and ``published_results/``).
    names : list of str, default=None
        Series to load; all 75 when ``None``.

    Returns
    -------
    series : dict
        ``name -> {"values", "window_size", "change_points", "labels"}``:
        float64 values (n,), the authors' window size, int64 change points and
        the int64 class of every point (class of segment i is ``l_i //
        (label_cut + 1)``, the rule of claspy's loader).
    """
    data_dir = Path(data_dir) / "datasets"
    props = {}
    for line in (data_dir / "properties.txt").read_text().splitlines():
        if line.strip():
            row = line.strip().split(",")
            props[row[0]] = row
    out = {}
    for line in (data_dir / "desc.txt").read_text().splitlines():
        if not line.strip():
            continue
        name, window, *cps = line.strip().split(",")
        if names is not None and name not in names:
            continue
        values = np.loadtxt(data_dir / f"{name}.txt", dtype=np.float64)
        cps = np.array(cps, dtype=np.int64)
        cut = int(props[name][2])
        seg_classes = np.array([int(v) // (cut + 1) for v in props[name][4:]])
        if seg_classes.size != cps.size + 1:
            raise ValueError(
                f"properties.txt gives {seg_classes.size} segment labels for {name}; "
                f"desc.txt gives {cps.size} change points (expected "
                f"{cps.size + 1} labels)."
            )
        labels = np.repeat(seg_classes, np.diff(np.r_[0, cps, values.size]))
        out[name] = {
            "values": values,
            "window_size": int(window),
            "change_points": cps,
            "labels": labels,
        }
    if names is not None:
        missing = sorted(set(names) - set(out))
        if missing:
            raise ValueError(f"Series not found in desc.txt: {missing}.")
    return out


def downsample(values, factor):
    """Block means of ``factor`` points (the last block may be shorter)."""
    if factor == 1:
        return values.copy()
    n_blocks = math.ceil(values.size / factor)
    padded = np.full(n_blocks * factor, np.nan)
    padded[: values.size] = values
    return np.nanmean(padded.reshape(n_blocks, factor), axis=1)


def period(values, max_lag=500):
    """Dominant period: highest autocorrelation after its first negative lag."""
    v = values - values.mean()
    n = v.size
    spec = np.fft.rfft(v, 2 * n)
    acf = np.fft.irfft(spec * np.conj(spec))[:n]
    acf = acf[: max(4, min(max_lag, n // 4))] / acf[0]
    negative = np.flatnonzero(acf < 0)
    if negative.size == 0:
        return max(2, acf.size // 2)
    first = int(negative[0])
    return max(2, first + int(np.argmax(acf[first:])))


def hyper_parameters(values, n_classes, max_frames):
    """The fixed rule mapping a series to the segmenter's parameters."""
    factor = max(1, math.ceil(values.size / max_frames))
    p = max(2, round(period(values) / factor))
    return factor, {
        "n_classes": n_classes,
        "min_length": max(2, p // 2),
        "max_length": 2 * p,
        "mean_length": float(p),
        "use_velocity": False,
    }


def evaluate(
    name,
    item,
    *,
    max_frames,
    max_iter,
    n_init,
    random_state,
    variance_as_std=False,
    regimes=False,
    unit_models=5,
    unit_splits=False,
    class_bound=1,
):
    """Fit one series and score it; return a dict of results."""
    from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter

    values, labels = item["values"], item["labels"]
    n_classes = int(np.unique(labels).size)
    factor, params = hyper_parameters(values, class_bound * n_classes, max_frames)
    x = downsample(values, factor)[:, np.newaxis]
    if regimes:
        # No linear kernel term: with K of tens to hundreds of indices its prior
        # variance theta3 * i**2 leaves a class with little data no chance to
        # win segments, so classes die in the first sweeps (see the docs page).
        params["theta"] = (1.0, 1.0, 0.0, 0.0)
        # The guide's regime settings: no split moves in the unit model.
        params["split_classes"] = unit_splits
    model = GPHSMMSegmenter(
        **params,
        variance_as_std=variance_as_std or regimes,
        max_iter=max_iter,
        n_init=n_init,
        random_state=random_state,
    )
    if regimes:
        model = RegimeSegmenter(
            n_classes,
            segmenter=model,
            n_unit_models=unit_models,
            random_state=random_state,
        )
    tic = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit([x])
    seconds = time.perf_counter() - tic
    pred = np.repeat(model.labels_[0], factor)[: values.size]
    pred_cps = boundaries_from_labels(pred)[0]
    return {
        "series": name,
        "n": values.size,
        "f": factor,
        "C": n_classes,
        "used": getattr(model, "n_classes_used_", n_classes),
        "K": params["max_length"],
        "covering": covering_score(item["change_points"], pred_cps, values.size),
        "nhd": normalized_hamming_distance(labels, pred),
        # trivial reference: one segment, one class
        "covering_none": covering_score(item["change_points"], [], values.size),
        "nhd_none": normalized_hamming_distance(labels, np.zeros_like(labels)),
        "n_cps_true": item["change_points"].size,
        "n_cps_pred": pred_cps.size,
        "seconds": seconds,
    }


def rst_table(df, columns, headers):
    """A reStructuredText simple table of ``df[columns]``."""
    cells = [headers] + [
        [f"{v:.3f}" if isinstance(v, float) else str(v) for v in row]
        for row in df[columns].itertuples(index=False)
    ]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    rule = "  ".join("=" * w for w in widths)
    lines = [rule, "  ".join(h.ljust(w) for h, w in zip(headers, widths)), rule]
    for row in cells[1:]:
        lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths)))
    lines.append(rule)
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--data",
        default=str(DEFAULT_DATA),
        help="tssb folder (default: ../shared/data/segmentation/tssb)",
    )
    parser.add_argument(
        "--class-bound",
        type=int,
        default=1,
        help="n_classes = this times the true count, as an upper bound",
    )
    parser.add_argument("--max-frames", type=int, default=25_000)
    parser.add_argument("--max-iter", type=int, default=50)
    parser.add_argument("--n-init", type=int, default=4)
    parser.add_argument("--random-state", type=int, default=0)
    parser.add_argument("--series", nargs="*", default=None)
    parser.add_argument(
        "--variance-as-std",
        action="store_true",
        help="GPHSMMSegmenter(variance_as_std=True): the sharper likelihood variant",
    )
    parser.add_argument(
        "--regimes",
        action="store_true",
        help="score RegimeSegmenter(n_classes) over the GP-HSMM (variance_as_std)",
    )
    parser.add_argument(
        "--unit-models",
        type=int,
        default=5,
        help="RegimeSegmenter(n_unit_models=...) with --regimes",
    )
    parser.add_argument(
        "--unit-splits",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="with --regimes: the unit model's split_classes (default: off, as "
        "the guide's regime settings)",
    )
    parser.add_argument(
        "--dev", action="store_true", help="run the 10 development series"
    )
    parser.add_argument("--csv", default=None, help="also write the results here")
    args = parser.parse_args(argv)

    names = args.series or (DEVELOPMENT if args.dev else RECURRING + MOTION)
    data = load_tssb(args.data, names)
    published = {
        kind: pd.read_csv(
            Path(args.data) / "published_results" / f"segmentation_covering_{kind}.csv"
        ).set_index("dataset")
        for kind in ("known", "unknown")
    }
    rows = []
    tic = time.perf_counter()
    for name in names:
        res = evaluate(
            name,
            data[name],
            max_frames=args.max_frames,
            max_iter=args.max_iter,
            n_init=args.n_init,
            random_state=args.random_state,
            variance_as_std=args.variance_as_std,
            regimes=args.regimes,
            unit_models=args.unit_models,
            unit_splits=args.unit_splits,
            class_bound=args.class_bound,
        )
        for kind in ("known", "unknown"):
            res[f"ClaSP_{kind}"] = float(published[kind].loc[name, "ClaSP"])
            res[f"BinSeg_{kind}"] = float(published[kind].loc[name, "BinSeg"])
        res["group"] = (
            "recurring"
            if name in RECURRING
            else "motion"
            if name in MOTION
            else "development"
        )
        rows.append(res)
        print(
            f"{name:32s} n={res['n']:6d} f={res['f']} C={res['C']} used={res['used']} "
            f"K={res['K']:3d} "
            f"cov={res['covering']:.3f} nhd={res['nhd']:.3f} "
            f"cps={res['n_cps_pred']}/{res['n_cps_true']} "
            f"ClaSP={res['ClaSP_known']:.3f} BinSeg={res['BinSeg_known']:.3f} "
            f"{res['seconds']:.1f}s",
            flush=True,
        )
    df = pd.DataFrame(rows)
    total = time.perf_counter() - tic
    columns = [
        "series", "n", "f", "C", "used", "K", "n_cps_pred", "covering", "nhd",
        "covering_none", "nhd_none",
        "ClaSP_known", "BinSeg_known", "ClaSP_unknown", "BinSeg_unknown",
    ]  # fmt: skip
    headers = [
        "series", "n", "f", "C", "used", "K", "CPs", "Covering", "NHD",
        "Cov. 1-seg", "NHD 1-seg",
        "ClaSP (k)", "BinSeg (k)", "ClaSP (u)", "BinSeg (u)",
    ]  # fmt: skip
    means = []
    groups = [
        g for g in ("recurring", "motion", "development") if (df.group == g).any()
    ]
    for group in groups:
        sub = df[df.group == group]
        mean = {c: sub[c].mean() for c in columns[7:]}
        mean.update(series=f"mean ({group})", n="", f="", C="", used="", K="")
        mean["n_cps_pred"] = ""
        means.append(mean)
    table = pd.concat([df, pd.DataFrame(means)], ignore_index=True)
    print()
    print(rst_table(table, columns, headers))
    print(f"\ntotal fit+score time: {total:.0f} s")
    for group in groups:
        sub = df[df.group == group]
        for ref in ("BinSeg_known", "ClaSP_known", "BinSeg_unknown", "ClaSP_unknown"):
            wins = int((sub.covering > sub[ref]).sum())
            print(f"{group}: Covering above {ref} on {wins}/{len(sub)} series")
    if args.csv:
        df.to_csv(args.csv, index=False)


if __name__ == "__main__":
    main()
