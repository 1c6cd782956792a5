"""Coarse-to-fine GP-HSMM timings on simulated 120 Hz sewing sessions.

Two cases, the goals of issue 11 item 2:

* ``demo``: the session of ``sksew demo`` (5 tasks, seed 0, 28 s at 120 Hz,
  3,356 frames, K=420 frames), segmented as the demo does (``n_init=8``,
  restarts in parallel, ``n_jobs=-1``); goal under 3 s on 2 cores at frame
  accuracy >= 0.98.
* ``long``: a 10-minute session (107 tasks, about 72,000 frames) with the
  defaults (``n_init=None``); goal under 60 s.

Each fit is timed warm (a small fit first compiles the kernels); the median of
``--repeat`` fits is printed with the accuracy, boundary F1 at 0.25 s and the
factor used. ``--full`` adds the same fit at the input rate
(``coarse_factor=1``) for the ratio.

    python benchmarks/bench_coarse.py                 # both cases, coarse only
    python benchmarks/bench_coarse.py --case demo --full --repeat 3
    python benchmarks/bench_coarse.py --case long --length-cv 0.1 --random-state 1
"""

import argparse
import os
import time
import warnings

import numpy as np

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.metrics import boundary_precision_recall_f1, frame_accuracy_score
from sksew.preprocessing import GapFiller, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

CASES = {"demo": dict(n_tasks=5, n_init=8), "long": dict(n_tasks=107, n_init=None)}


def session(n_tasks, seed=0, fs=120.0):
    markers, truth = make_sewing_session(n_tasks, fs=fs, random_state=seed)
    X = to_trials(markers, names=["left_hand", "right_hand"])
    X = PlanarProjector(vertical_axis="y").fit_transform(
        GapFiller(warn=False).fit_transform(X)
    )
    y = [
        np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
        for _, g in truth.groupby("trial", sort=False)
    ]
    return X, y, fs


def fit_once(X, y, fs, random_state=0, **params):
    model = GPHSMMSegmenter(
        3,
        fs=fs,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        random_state=random_state,
        **params,
    )
    tic = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(X)
    elapsed = time.perf_counter() - tic
    accuracy = frame_accuracy_score(y, model.labels_)
    f1 = boundary_precision_recall_f1(
        y, model.labels_, tolerance=int(round(0.25 * fs)), zero_division=0.0
    )[2]
    return elapsed, accuracy, f1, model


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=[*CASES, "all"], default="all")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--full", action="store_true")
    parser.add_argument("--n-jobs", type=int, default=-1)
    parser.add_argument("--random-state", type=int, default=0)
    parser.add_argument(
        "--length-cv", default="poisson", help="'poisson' or a number (length_cv)"
    )
    args = parser.parse_args()
    cv = args.length_cv
    extra = {"length_cv": cv if cv == "poisson" else float(cv)}
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores", flush=True)
    X, y, fs = session(2, seed=1)
    fit_once(X[:1], y[:1], fs, n_init=1, max_iter=2)  # compile
    fit_once(X[:1], y[:1], fs, n_init=1, max_iter=2, coarse_factor=1)
    for name, case in CASES.items():
        if args.case not in (name, "all"):
            continue
        X, y, fs = session(case["n_tasks"])
        n_frames = sum(len(t) for t in X)
        print(
            f"{name}: {len(X)} trials, {n_frames} frames "
            f"({n_frames / fs:.0f} s at {fs:g} Hz), n_init={case['n_init']}",
            flush=True,
        )
        for factor in ["auto", 1] if args.full else ["auto"]:
            runs = [
                fit_once(
                    X,
                    y,
                    fs,
                    n_init=case["n_init"],
                    coarse_factor=factor,
                    n_jobs=args.n_jobs,
                    random_state=args.random_state,
                    **extra,
                )
                for _ in range(args.repeat)
            ]
            secs = [r[0] for r in runs]
            each = ", ".join(f"{s:.2f}" for s in secs)
            _, accuracy, f1, model = runs[0]
            print(
                f"  coarse_factor={factor!r:6} (used {model.coarse_factor_}): "
                f"median {np.median(secs):6.2f} s (runs {each}), "
                f"accuracy {accuracy:.3f}, boundary F1 {f1:.2f}, "
                f"{model.n_iter_} sweeps+passes, load {os.getloadavg()[0]:.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
