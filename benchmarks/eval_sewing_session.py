"""GP-HSMM on simulated sewing sessions with a newcomer's settings.

The pipeline a user writes for their own take, given only what they know:
three motions, lasting 0.5-3.5 s, about 2 s each. The rate comes with the
data (``to_trials`` keeps the recording's ``attrs["fs"]``). Scores: frame
accuracy after Hungarian matching, and whether every boundary of every trial
lies within 0.25 s of the simulator's (the middle of the pause between two
reaches).

    python benchmarks/eval_sewing_session.py              # seeds 0-4, 120 and 100 Hz
    python benchmarks/eval_sewing_session.py --n-init 8   # another setting
    python benchmarks/eval_sewing_session.py --coarse-factor 1   # full rate
    python benchmarks/eval_sewing_session.py --length-cv poisson  # the original prior
    python benchmarks/eval_sewing_session.py --rates 60 240       # other rates
"""

import argparse
import time
import warnings

import numpy as np
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.metrics import frame_accuracy_score
from sksew.preprocessing import GapFiller, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter


def evaluate(seed, fs, **params):
    markers, truth = make_sewing_session(5, fs=fs, random_state=seed)
    X = to_trials(markers, names=["left_hand", "right_hand"])
    y = [
        np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
        for _, g in truth.groupby("trial", sort=False)
    ]
    model = make_pipeline(
        GapFiller(warn=False),
        PlanarProjector(vertical_axis="y"),
        GPHSMMSegmenter(
            3, min_length="0.5s", max_length="3.5s", mean_length="2s", **params
        ),
    )
    tic = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        labels = model.fit_predict(X)
    elapsed = time.perf_counter() - tic
    worst, all_right = 0.0, True
    for trial, lab in enumerate(labels):
        found = np.flatnonzero(np.diff(lab)) + 1
        true = truth.loc[truth["trial"] == trial, "start"].to_numpy()[1:]
        if len(found) != len(true):
            all_right = False
            continue
        worst = max(worst, float(np.abs(found - true).max()) / fs)
    all_right &= worst <= 0.25
    return frame_accuracy_score(y, labels), all_right, worst, elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--n-init", type=int, default=None)
    parser.add_argument(
        "--coarse-factor", default=None, help="'auto' or frames per coarse frame"
    )
    parser.add_argument("--beta", type=float, default=None)
    parser.add_argument(
        "--length-cv", default=None, help="'poisson' or a number (length_cv)"
    )
    parser.add_argument(
        "--rates", type=float, nargs="+", default=[120.0, 100.0], help="rates in Hz"
    )
    parser.add_argument("--n-jobs", type=int, default=None)
    parser.add_argument("--random-state", type=int, default=0)
    args = parser.parse_args()
    params = {"random_state": args.random_state, "n_jobs": args.n_jobs}
    if args.n_init is not None:
        params["n_init"] = args.n_init
    if args.beta is not None:
        params["beta"] = args.beta
    if args.length_cv is not None:
        cv = args.length_cv
        params["length_cv"] = cv if cv == "poisson" else float(cv)
    if args.coarse_factor is not None:
        cf = args.coarse_factor
        params["coarse_factor"] = cf if cf == "auto" else int(cf)
    print(f"settings: {params}", flush=True)
    rows = []
    for fs in args.rates:
        for seed in range(args.seeds):
            acc, ok, worst, elapsed = evaluate(seed, fs, **params)
            rows.append((acc, ok, elapsed))
            print(
                f"fs={fs:5.0f}  session {seed}  accuracy {acc:.3f}  "
                f"boundaries within 0.25 s: {'yes' if ok else 'no '}  "
                f"worst {worst:.3f} s  {elapsed:5.1f} s",
                flush=True,
            )
    acc = np.array([r[0] for r in rows])
    print(
        f"median accuracy {np.median(acc):.3f}, min {acc.min():.3f}; "
        f"sessions with every boundary within 0.25 s: "
        f"{sum(r[1] for r in rows)}/{len(rows)}; "
        f"median fit {np.median([r[2] for r in rows]):.1f} s"
    )


if __name__ == "__main__":
    main()
