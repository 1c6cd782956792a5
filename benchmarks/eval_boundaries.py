"""Boundary precision, recall and F1 of sksew against change-point search.

Two kinds of data:

* ``activities``: simulated multi-activity motion capture (several subjects,
  many activities, labels scored at 10 Hz with a tolerance of 1 s), built
  from the minimum-jerk primitives of :mod:`sksew.datasets` (see
  :func:`make_activity_sequences`);
* ``tssb``: the TSSB motion series (``benchmarks/eval_tssb.py``: loading,
  the period rule ``P`` and the unit-model settings). The tolerance is ``P``
  points, one period: ``P`` is the length of a primitive by the same rule
  that sets the unit lengths (``mean_length = P``), as 1 s is about one
  primitive of human motion (a stride, a reach), so a boundary one unit off
  is a hit and two units off a miss, on both kinds of data.

Methods, with the settings the docs recommend for that kind of data:

* ``units``: :class:`~sksew.segmentation.GPHSMMSegmenter` alone (the
  motion-capture settings of the guide for ``activities``: lengths as
  durations; the TSSB rule of ``eval_tssb.py`` for ``tssb``), ``n_classes``
  the number of activities / classes;
* ``regimes``: :class:`~sksew.segmentation.RegimeSegmenter` over it, as the
  RegimeSegmenter section of ``docs/segmentation.rst`` shows (unit model
  ``split_classes=False``, on ``activities`` otherwise the GP-HSMM's own
  settings, the velocity term included, and on ``tssb`` the TSSB rule's
  ``use_velocity=False, variance_as_std=True, theta=(1, 1, 0, 0)``;
  ``--unit-set`` changes them; ``n_regimes`` = the number of activities,
  ``n_unit_models`` from ``--unit-models``, 5 by default as the guide
  recommends);
* ``binseg``: ruptures ``Binseg(model="rbf")`` on the standardised channels
  with the BIC-style penalty ``pen = d log(n)`` (``d`` channels, ``n``
  frames; the kernel cost is in units of the kernel's unit variance), and
  ``binseg-k``: the same search given the true number of change points;
  change points are searched on a grid of ``jump`` frames (0.1 s on
  ``activities``, at most a sixth of the tolerance on ``tssb``).

Boundaries are the frames where the label changes (classes do not matter),
matched one to one within the tolerance
(:func:`sksew.metrics.boundary_precision_recall_f1`); counts are pooled
over trials and series; ``F1(tol/2)`` is F1 at half the tolerance (how
well the matched boundaries are placed). For every method the script also
prints the signed
offsets (predicted minus true, in tolerances) of the matched boundaries and
of the nearest true boundary of each unmatched prediction, the number of
predicted segments shorter than the tolerance and, for ``units`` and
``regimes``, the classes on every frame: frame accuracy (classes matched one
to one, :func:`sksew.metrics.frame_accuracy_score`) and the adjusted Rand
index, their means over the runs (series) in the summary.

Usage (one core; ``--regime-window`` chooses RegimeSegmenter's
``boundary_window``)::

    NUMBA_NUM_THREADS=1 python benchmarks/eval_boundaries.py activities
    NUMBA_NUM_THREADS=1 python benchmarks/eval_boundaries.py tssb \\
        --series GunPoint CricketX ToeSegmentation1
    NUMBA_NUM_THREADS=1 python benchmarks/eval_boundaries.py activities \\
        --methods regimes --regime-window 0
"""

import argparse
import ast
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from sksew.datasets._common import _keypoint_profile
from sksew.metrics import (
    adjusted_rand_score,
    boundaries_from_labels,
    frame_accuracy_score,
)

# the maximum one-to-one matching of boundary_precision_recall_f1, as counts
from sksew.metrics._segmentation import _count_matches

HERE = Path(__file__).resolve().parent

# -- simulated activities ------------------------------------------------------

# Motion primitives: keypoints of the two back-of-hand markers, as offsets in
# m from the activity's base pose (right hand, then left; x right, y up, z
# toward the subject), visited in order and back to the base, with the range
# of the primitive's duration in s.
_PRIMITIVES = {
    "reach": ([[0.05, 0.05, -0.35, 0.0, 0.0, -0.05]], (0.8, 1.4)),
    "lift": ([[0.0, 0.25, -0.1, 0.0, 0.25, -0.1]], (0.9, 1.5)),
    "wave": (
        [
            [0.15, 0.3, 0.0, 0, 0, 0],
            [-0.05, 0.35, 0.0, 0, 0, 0],
            [0.15, 0.3, 0.0, 0, 0, 0],
        ],
        (1.2, 2.0),
    ),
    "circle": (
        [
            [0.08, 0.0, -0.08, 0, 0, 0],
            [0.0, 0.0, -0.16, 0, 0, 0],
            [-0.08, 0.0, -0.08, 0, 0, 0],
        ],
        (0.8, 1.3),
    ),
    "wipe": (
        [
            [-0.2, -0.02, -0.1, -0.15, -0.02, -0.1],
            [0.2, -0.02, -0.1, 0.15, -0.02, -0.1],
        ],
        (1.0, 1.6),
    ),
    "pick": ([[0.0, -0.15, -0.1, 0.0, -0.03, 0.0]], (0.7, 1.2)),
    "hold": ([[0.01, 0.0, -0.01, 0.0, 0.0, 0.01]], (0.4, 1.0)),
}
# Activities: a base pose (offset of both hands from the rest pose) and a mix
# of primitives drawn independently one after the other; several activities
# share primitives, as real ones do.
_ACTIVITIES = {
    "assemble": ([0.0, 0.0, 0.0], {"reach": 0.5, "pick": 0.3, "hold": 0.2}),
    "shelf": ([0.0, 0.1, 0.0], {"lift": 0.5, "reach": 0.3, "hold": 0.2}),
    "greet": ([0.0, 0.05, 0.03], {"wave": 0.7, "hold": 0.3}),
    "stir": ([0.0, -0.03, -0.05], {"circle": 0.6, "pick": 0.2, "hold": 0.2}),
    "clean": ([0.0, -0.03, -0.08], {"wipe": 0.6, "circle": 0.2, "hold": 0.2}),
}


def _bout(name, start, stop, scale, tempo, rng):
    """Keypoint times and (n_keys, 6) poses of one bout of an activity."""
    base, mix = _ACTIVITIES[name]
    base = np.tile(np.asarray(base), 2) * scale
    names, weights = list(mix), np.array(list(mix.values()))
    times, poses = [], []
    t = start
    while True:
        keys, (lo, hi) = _PRIMITIVES[names[rng.choice(len(names), p=weights)]]
        duration = rng.uniform(lo, hi) * tempo
        if t + duration > stop:
            break
        amp = scale * rng.uniform(0.8, 1.2)
        step = duration / (len(keys) + 1)
        for k, key in enumerate(keys):
            times.append(t + (k + 1) * step + rng.uniform(-0.15, 0.15) * step)
            poses.append(base + np.asarray(key) * amp + rng.normal(0, 0.01, 6))
        t += duration
        times.append(t)
        poses.append(base + rng.normal(0, 0.01, 6))
    return times, poses


def make_activity_sequences(n_subjects=4, n_bouts=6, fs=30.0, random_state=0):
    """Simulate recordings of several subjects doing many activities.

    Each subject (one trial) does ``n_bouts`` bouts of 8-20 s, each of one of
    five activities (never the same twice in a row; activities recur). An
    activity has a base pose of the hands and a mix of primitives (reach,
    lift, wave, circle, wipe, pick, hold), several of them shared with other
    activities; a bout draws its primitives one after the other from the mix.
    A primitive is a sequence of minimum-jerk moves
    (:func:`sksew.datasets._common._keypoint_profile`) out from the base pose
    through its keypoints and back, with its duration, amplitude and poses
    drawn anew; subjects differ in size (0.8-1.2), tempo (0.85-1.15) and rest
    pose. Between bouts the hands move to the next base pose in 0.4-1.0 s;
    the true boundary is the middle of that move. The subject's posture
    drifts: both hands move together by a smooth random offset (3 cm, new
    every 10 s). Channels: x, y, z of both hands in m, plus 3 mm of noise.

    Returns
    -------
    X : list of ndarray of shape (n_frames_i, 6)
    y : list of ndarray of shape (n_frames_i,)
        Activity index of every frame.
    """
    rng = np.random.RandomState(random_state)
    names = list(_ACTIVITIES)
    X, y = [], []
    for _ in range(n_subjects):
        scale = rng.uniform(0.8, 1.2)
        tempo = rng.uniform(0.85, 1.15)
        rest = np.r_[0.2, 1.0, -0.1, -0.2, 1.0, -0.1] + rng.normal(0, 0.03, 6)
        acts, prev = [], -1
        for _ in range(n_bouts):
            a = rng.choice([i for i in range(len(names)) if i != prev])
            acts.append(a)
            prev = a
        times, poses, cuts = [], [], []
        t = 0.0
        for b, a in enumerate(acts):
            length = rng.uniform(8.0, 20.0)
            kt, kp = _bout(names[a], t, t + length, scale, tempo, rng)
            if b:
                cuts.append(0.5 * (times[-1] + t))
            # the bout starts at its base pose: the move there is the transition
            base = np.tile(np.asarray(_ACTIVITIES[names[a]][0]), 2) * scale
            times += [t] + kt
            poses += [base] + kp
            t = kt[-1] + rng.uniform(0.4, 1.0)
        n = int(math.ceil((times[-1] + 0.5) * fs))
        tt = np.arange(n) / fs
        poses = np.asarray(poses)
        x = np.stack(
            [_keypoint_profile(tt, times, poses[:, c]) for c in range(6)], axis=1
        )
        # posture drift: a smooth random offset of both hands (3 cm, ~10 s)
        knots = np.arange(0.0, tt[-1] + 10.0, 10.0)
        drift = rng.normal(0, 0.03, (knots.size, 3))
        drift = np.stack(
            [_keypoint_profile(tt, knots, drift[:, c]) for c in range(3)], axis=1
        )
        x += rest + np.tile(drift, 2) + rng.normal(0, 0.003, x.shape)
        edges = np.r_[0, np.round(np.asarray(cuts) * fs).astype(int), n]
        X.append(x)
        y.append(np.repeat(np.asarray(acts), np.diff(edges)))
    return X, y


# -- methods -------------------------------------------------------------------


def _binseg(x, jump, n_bkps=None):
    import ruptures as rpt

    z = (x - x.mean(0)) / np.where(x.std(0) > 0, x.std(0), 1.0)
    algo = rpt.Binseg(model="rbf", min_size=2, jump=jump).fit(z)
    if n_bkps is None:
        bkps = algo.predict(pen=z.shape[1] * math.log(z.shape[0]))
    else:
        bkps = algo.predict(n_bkps=n_bkps)
    return np.repeat(np.arange(len(bkps)), np.diff(np.r_[0, bkps]))


def _fit_sksew(method, X, unit_params, unit_settings, n_classes, args, seed):
    from sklearn.exceptions import ConvergenceWarning

    from sksew.segmentation import GPHSMMSegmenter, RegimeSegmenter

    if method == "units":
        model = GPHSMMSegmenter(n_classes, **unit_params, random_state=seed)
    else:
        settings = {**unit_settings, **args.unit_set}
        unit = GPHSMMSegmenter(
            args.unit_classes * n_classes,
            **unit_params,
            **settings,
            split_classes=args.unit_splits,
        )
        extra = {}
        if args.min_regime_length is not None:
            value = args.min_regime_length
            extra["min_regime_length"] = int(value) if value.isdigit() else value
        if args.regime_window is not None:
            window = args.regime_window
            extra["boundary_window"] = int(window) if window.isdigit() else window
        model = RegimeSegmenter(
            n_classes,
            segmenter=unit,
            n_unit_models=args.unit_models,
            random_state=seed,
            **extra,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(X)
    return list(model.labels_)


def run_method(method, case, args, seed):
    """Per-trial predicted labels of one method on one case."""
    X, y = case["X"], case["y"]
    if method == "binseg":
        return [_binseg(x, case["jump"]) for x in X]
    if method == "binseg-k":
        return [
            _binseg(x, case["jump"], len(b))
            for x, b in zip(X, boundaries_from_labels(y))
        ]
    n_classes = int(np.unique(np.concatenate(y)).size)
    return _fit_sksew(
        method, X, case["unit_params"], case["unit_settings"], n_classes, args, seed
    )


# -- cases ---------------------------------------------------------------------


def activity_cases(args):
    X, y = make_activity_sequences(
        args.subjects, args.bouts, fs=args.fs, random_state=args.data_seed
    )
    step = args.fs / 10.0
    return [
        {
            "name": f"activities (fs={args.fs:g})",
            "X": X,
            "y": y,
            # The guide's motion-capture settings: lengths as durations.
            "unit_params": {
                "min_length": "0.4s",
                "max_length": "2.5s",
                "mean_length": "1.2s",
                "fs": args.fs,
            },
            # The guide's regime unit model for motion capture: the GP-HSMM's
            # own settings (the velocity term included).
            "unit_settings": {},
            # scored on labels at 10 Hz, tolerance 1 s
            "score_index": lambda n: np.round(np.arange(0, n, step)).astype(int),
            "tolerance": 10,
            # change points searched every 0.1 s (the label rate)
            "jump": max(1, round(step)),
        }
    ]


def tssb_cases(args):
    sys.path.insert(0, str(HERE))
    from eval_tssb import DEFAULT_DATA, MOTION, hyper_parameters, load_tssb

    names = args.series or MOTION
    data = load_tssb(args.data or DEFAULT_DATA, names)
    cases = []
    for name in names:
        item = data[name]
        n_classes = int(np.unique(item["labels"]).size)
        factor, params = hyper_parameters(item["values"], n_classes, 25_000)
        if factor != 1:
            raise ValueError(f"{name} would be downsampled; not supported here.")
        p = int(params["mean_length"])
        tol = p
        params = {k: params[k] for k in ("min_length", "max_length", "mean_length")}
        cases.append(
            {
                "name": name,
                "X": [item["values"][:, None]],
                "y": [item["labels"]],
                "unit_params": params,
                # eval_tssb.py's regime rule: no velocity term, the noise a
                # standard deviation, no linear kernel term.
                "unit_settings": {
                    "use_velocity": False,
                    "variance_as_std": True,
                    "theta": (1.0, 1.0, 0.0, 0.0),
                },
                "score_index": lambda n: np.arange(n),
                "tolerance": tol,
                # change points searched every ``jump`` points, well inside it
                "jump": max(1, min(tol // 3, item["values"].size // 1000)),
            }
        )
    return cases


# -- scoring -------------------------------------------------------------------


def diagnose(true_labels, pred_labels, tol):
    """Counts, hits and signed offsets (pred - true) of predicted boundaries."""
    out = {"n_true": 0, "n_pred": 0, "hits": 0, "hits_half": 0}
    out.update(offsets=[], far=[], short=0)
    for t, p in zip(true_labels, pred_labels):
        tb, pb = boundaries_from_labels([t, p])
        out["n_true"] += tb.size
        out["n_pred"] += pb.size
        out["hits"] += _count_matches(tb, pb, tol)
        out["hits_half"] += _count_matches(tb, pb, tol // 2)
        lengths = np.diff(np.r_[0, pb, t.size])
        out["short"] += int((lengths < tol).sum())
        if tb.size == 0:
            continue
        for b in pb:
            d = int(b - tb[np.argmin(np.abs(tb - b))])
            (out["offsets"] if abs(d) <= tol else out["far"]).append(d / tol)
    return out


def summary(stats, hits="hits"):
    n_true, n_pred, hits = stats["n_true"], stats["n_pred"], stats[hits]
    prec = hits / n_pred if n_pred else 0.0
    rec = hits / n_true if n_true else 0.0
    f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
    return prec, rec, f1


def _literal_setting(item):
    """``"name=value"`` as ``(name, value)``, the value a Python literal."""
    name, sep, value = item.partition("=")
    if not sep:
        raise SystemExit(f"--unit-set takes NAME=VALUE items; got {item!r}")
    return name, ast.literal_eval(value)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("data_kind", choices=["activities", "tssb"])
    parser.add_argument(
        "--methods", nargs="*", default=["units", "regimes", "binseg", "binseg-k"]
    )
    parser.add_argument("--seeds", nargs="*", type=int, default=[0])
    parser.add_argument("--unit-models", type=int, default=5)
    parser.add_argument(
        "--unit-classes",
        type=int,
        default=1,
        help="regimes: the unit model's n_classes is this times n_regimes",
    )
    parser.add_argument(
        "--regime-window",
        default=None,
        help="RegimeSegmenter(boundary_window=...): frames, a duration or auto "
        "(its default when omitted); 0 keeps the unit boundaries",
    )
    parser.add_argument(
        "--min-regime-length",
        default=None,
        help="RegimeSegmenter(min_regime_length=...): frames, a duration or auto "
        "(its default when omitted); 0 leaves every run of units free",
    )
    parser.add_argument(
        "--unit-splits",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="regimes: the unit model's split_classes (default: off, as the "
        "guide's regime settings)",
    )
    parser.add_argument(
        "--unit-set",
        nargs="*",
        default=[],
        metavar="NAME=VALUE",
        help="regimes: unit model parameters in place of the guide's (the "
        "GP-HSMM's defaults on activities; on tssb use_velocity=False "
        "variance_as_std=True theta=(1,1,0,0)), as Python literals, e.g. "
        "use_velocity=False theta=(1,1,0,0)",
    )
    parser.add_argument("--series", nargs="*", default=None, help="TSSB series")
    parser.add_argument("--data", default=None, help="TSSB folder")
    parser.add_argument("--subjects", type=int, default=4)
    parser.add_argument("--bouts", type=int, default=6)
    parser.add_argument("--fs", type=float, default=30.0)
    parser.add_argument("--data-seed", type=int, default=0)
    args = parser.parse_args(argv)
    args.unit_set = dict(_literal_setting(item) for item in args.unit_set)

    cases = activity_cases(args) if args.data_kind == "activities" else tssb_cases(args)
    totals = {}
    for case in cases:
        for method in args.methods:
            seeds = args.seeds if method in ("units", "regimes") else [None]
            for seed in seeds:
                tic = time.perf_counter()
                full = run_method(method, case, args, seed)
                seconds = time.perf_counter() - tic
                idx = [case["score_index"](t.size) for t in case["y"]]
                true = [t[i] for t, i in zip(case["y"], idx)]
                pred = [p[i] for p, i in zip(full, idx)]
                st = diagnose(true, pred, case["tolerance"])
                # classes, on every frame (change-point search has none)
                st["classes"] = (
                    (
                        frame_accuracy_score(list(case["y"]), full),
                        adjusted_rand_score(list(case["y"]), full),
                    )
                    if method in ("units", "regimes")
                    else (np.nan, np.nan)
                )
                agg = totals.setdefault(method, [])
                agg.append(st)
                prec, rec, f1 = summary(st)
                print(
                    f"{case['name']:24s} {method:8s} seed={seed} "
                    f"P={prec:.3f} R={rec:.3f} F1={f1:.3f} "
                    f"pred/true={st['n_pred']}/{st['n_true']} short={st['short']} "
                    f"acc={st['classes'][0]:.3f} ARI={st['classes'][1]:.3f} "
                    f"tol={case['tolerance']} {seconds:.1f}s",
                    flush=True,
                )
    print()
    print(
        "method    P      R      F1     F1(tol/2)  pred/true  short  "
        "matched offset/tol (q10 q50 q90)  unmatched |offset|/tol (q50)  "
        "accuracy  ARI"
    )
    for method, stats in totals.items():
        keys = ("n_true", "n_pred", "hits", "hits_half")
        pooled = {k: sum(s[k] for s in stats) for k in keys}
        pooled["short"] = sum(s["short"] for s in stats)
        offsets = np.concatenate([s["offsets"] for s in stats] + [[]])
        far = np.abs(np.concatenate([s["far"] for s in stats] + [[]]))
        prec, rec, f1 = summary(pooled)
        f1_half = summary(pooled, "hits_half")[2]
        q = np.quantile(offsets, [0.1, 0.5, 0.9]) if offsets.size else [np.nan] * 3
        fq = np.median(far) if far.size else np.nan
        acc, ari = np.mean([s["classes"] for s in stats], axis=0)
        print(
            f"{method:8s}  {prec:.3f}  {rec:.3f}  {f1:.3f}  {f1_half:.3f}      "
            f"{pooled['n_pred']:4d}/{pooled['n_true']:<4d}  {pooled['short']:5d}  "
            f"{q[0]:+.2f} {q[1]:+.2f} {q[2]:+.2f}                 {fq:<4.1f}"
            f"                            {acc:.3f}     {ari:.3f}"
        )


if __name__ == "__main__":
    main()
