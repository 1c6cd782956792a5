"""GP-HSMM with `n_classes` as an upper bound: classes used and frame accuracy.

Two tasks, seeds 0-4 (data seed = model ``random_state``):

* ``units``: the units task of ``tests/conftest.py`` (5 trials of 20 units
  from 3 shapes), ``min_length=4, max_length=10, mean_length=7,
  use_velocity=False, max_iter=20``;
* ``session``: :func:`sksew.datasets.make_sewing_session` (5 trials, 120 Hz,
  3 motions), both back-of-hand markers on the table plane, the guide's
  settings (``min_length="0.5s", max_length="3.5s", mean_length="2s",
  n_init=8, interpolate_gaps=True``), scored on ``fit_predict``.

Usage::

    python benchmarks/eval_class_count.py units 3 5 10
    python benchmarks/eval_class_count.py session 8
"""

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from sksew.metrics import frame_accuracy_score
from sksew.segmentation import GPHSMMSegmenter

HERE = Path(__file__).resolve().parent


def units(seed, n_classes):
    sys.path.insert(0, str(HERE.parent / "tests"))
    from conftest import _units_task

    X, y = _units_task(seed)
    model = GPHSMMSegmenter(
        n_classes,
        min_length=4,
        max_length=10,
        mean_length=7,
        use_velocity=False,
        max_iter=20,
        random_state=seed,
    )
    model.fit(X)
    return model, y, model.labels_


def session(seed, n_classes):
    from sksew.datasets import make_sewing_session
    from sksew.io import to_trials
    from sksew.preprocessing import PlanarProjector

    markers, truth = make_sewing_session(n_tasks=5, fs=120.0, random_state=seed)
    trials = to_trials(markers, names=["left_hand", "right_hand"])
    X = PlanarProjector(vertical_axis="y").fit_transform(trials)
    y = [
        np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
        for _, g in truth.groupby("trial")
    ]
    model = GPHSMMSegmenter(
        n_classes,
        fs=120.0,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        n_init=8,
        interpolate_gaps=True,
        random_state=seed,
    )
    labels = model.fit_predict(X)
    return model, y, labels


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("task", choices=["units", "session"])
    parser.add_argument("classes", nargs="+", type=int)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args(argv)
    run = units if args.task == "units" else session
    warnings.simplefilter("ignore")
    for n_classes in args.classes:
        used, accuracy, seconds = [], [], []
        for seed in range(args.seeds):
            tic = time.perf_counter()
            model, y, labels = run(seed, n_classes)
            seconds.append(time.perf_counter() - tic)
            used.append(model.n_classes_used_)
            accuracy.append(frame_accuracy_score(y, labels))
            print(
                f"{args.task} n_classes={n_classes} seed={seed}: "
                f"{used[-1]} classes used, accuracy {accuracy[-1]:.4f}, "
                f"{seconds[-1]:.1f} s",
                flush=True,
            )
        print(
            f"{args.task} n_classes={n_classes}: classes used {used} "
            f"(median {int(np.median(used))}), accuracy median "
            f"{np.median(accuracy):.4f} min {min(accuracy):.4f}"
        )


if __name__ == "__main__":
    main()
