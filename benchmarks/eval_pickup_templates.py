"""Table I of the paper on simulated pick-up trials, for each template kind.

The paper (section VI-B, Table I) tells picking up one cloth piece from
picking up several by the DTW distance of the fingertip force to one sample
trial of each kind: 90 % correct with the thumb's sensor, 80 % with the index
finger's, 90 % with both. Here the trials come from
:func:`sksew.datasets.make_pickup_trials` (6 per class per session, variable
lengths), go through the operator's ``FingerWidthCalibrator`` and the 4 Hz
``LowPassFilter`` as in ``examples/plot_pickup_classification.py``, and are
classified by 1-NN ``DTWNearestTemplate`` on the normal force ``fz``.

Protocols, each over ``--sessions`` simulated sessions (seeds 0, 1, ...):

* ``first trial``: the paper's split, the first trial of each class is the
  template and the ten others are the test trials (``templates="all"`` on two
  training trials; every template kind gives the same templates here, since
  the medoid or barycentre of one trial is that trial);
* 3-fold cross-validation with ``StratifiedKFold(3, shuffle=True,
  random_state=0)``: each fold fits on 8 trials (4 per class) and tests the 4
  others (``cross_val_predict``, whose accuracy over three equal folds is the
  mean of ``cross_val_score``, and which also gives the per-class figures),
  with

  - ``all``: every training trial is a template (4 per class, 1-NN);
  - ``medoid``: one template per class, the class's DTW medoid;
  - ``dba``: one template per class, its DBA barycentre (tslearn);
  - ``medoid k=2`` / ``dba k=2``: two per class (k-medoids, k-means + DBA);

* ``2/class``: the same folds reversed, fit on one fold (2 trials per class,
  whose medoid is the first of the two, ties going to the lower index, while
  DBA averages them) and test on the 8 others;
* ``next session``: fit on the 12 trials of session ``s`` and test on the 12
  of session ``s + 1`` (the last session is tested on the first), the
  paper's "sample data recorded once, tests afterwards" with more samples.

The mean accuracy over the sessions is printed, with its min-max, as an
reStructuredText table beside the paper's figures, then the accuracy of each
class (one / several) pooled over sessions and folds, and in how many sessions
the barycentre scores above, equal to or below the medoid.

Command::

    python benchmarks/eval_pickup_templates.py --sessions 20
"""

import argparse
import time
import warnings

import numpy as np
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import StratifiedKFold, cross_val_predict
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_calibration_sweep, make_pickup_trials
from sksew.io import to_trials
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter

FS = 100.0
FINGER_SETS = {"thumb": ["thumb"], "index": ["index"], "both": ["thumb", "index"]}
PAPER = {"thumb": 0.9, "index": 0.8, "both": 0.9}
KINDS = {
    "all": dict(templates="all"),
    "medoid": dict(templates="medoid"),
    "dba": dict(templates="dba"),
    "medoid k=2": dict(templates="medoid", n_templates=2),
    "dba k=2": dict(templates="dba", n_templates=2),
}


def calibrator(n_channels, operator=0):
    sweep = make_calibration_sweep(operator, fs=FS, random_state=0)
    raw = np.repeat(sweep[["raw"]].to_numpy(), n_channels, axis=1)
    return FingerWidthCalibrator().fit([raw], [sweep["force"].to_numpy()])


def pipeline(n_channels, window, **kind):
    return make_pipeline(
        FrozenEstimator(calibrator(n_channels)),
        LowPassFilter(4.0, fs=FS),
        DTWNearestTemplate(window=window, random_state=0, **kind),
    )


def first_trial(X, labels, n_channels, window):
    templates = [int(np.flatnonzero(labels == c)[0]) for c in np.unique(labels)]
    tests = [i for i in range(len(X)) if i not in templates]
    clf = pipeline(n_channels, window).fit([X[i] for i in templates], labels[templates])
    return labels[tests], clf.predict([X[i] for i in tests])


def cross_validated(X, labels, n_channels, window, kind):
    cv = StratifiedKFold(3, shuffle=True, random_state=0)
    pred = cross_val_predict(pipeline(n_channels, window, **kind), X, labels, cv=cv)
    return labels, pred


def small_fits(X, labels, n_channels, window, kind):
    """3-fold split reversed: fit on one fold (2 trials per class), test 8."""
    cv = StratifiedKFold(3, shuffle=True, random_state=0)
    true, pred = [], []
    for big, small in cv.split(X, labels):
        clf = pipeline(n_channels, window, **kind)
        clf.fit([X[i] for i in small], labels[small])
        true.extend(labels[big])
        pred.extend(clf.predict([X[i] for i in big]))
    return np.asarray(true), np.asarray(pred)


def other_session(X_fit, y_fit, X_test, y_test, n_channels, window, kind):
    """Templates from every trial of one session, tested on the next."""
    clf = pipeline(n_channels, window, **kind).fit(X_fit, y_fit)
    return y_test, clf.predict(X_test)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=20)
    parser.add_argument(
        "--window",
        type=lambda s: None if s == "none" else (float(s) if "." in s else int(s)),
        default=None,
        help="Sakoe-Chiba window: int frames, float fraction, or 'none' (default)",
    )
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="h5py not installed")

    protocols = (
        ["first trial"]
        + [f"CV {k}" for k in KINDS]
        + [f"2/class {k}" for k in KINDS if "k=2" not in k]
        + [f"next session {k}" for k in KINDS]
    )
    # scores[protocol][finger set] = per-session accuracies;
    # pooled[protocol][finger set] = (true, predicted) over all sessions.
    scores = {p: {f: [] for f in FINGER_SETS} for p in protocols}
    pooled = {p: {f: ([], []) for f in FINGER_SETS} for p in protocols}
    seconds = dict.fromkeys(protocols, 0.0)
    sessions = []
    for seed in range(args.sessions):
        force, labels = make_pickup_trials(n_per_class=6, fs=FS, random_state=seed)
        sessions.append(
            (
                {
                    name: to_trials(force, names=fingers, channels=["fz"])
                    for name, fingers in FINGER_SETS.items()
                },
                labels,
            )
        )
    for seed, (trials, labels) in enumerate(sessions):
        next_trials, next_labels = sessions[(seed + 1) % len(sessions)]
        for name, fingers in FINGER_SETS.items():
            X, d, w = trials[name], len(fingers), args.window
            for p in protocols:
                t0 = time.perf_counter()
                if p == "first trial":
                    true, pred = first_trial(X, labels, d, w)
                elif p.startswith("CV "):
                    true, pred = cross_validated(X, labels, d, w, KINDS[p[3:]])
                elif p.startswith("2/class "):
                    true, pred = small_fits(X, labels, d, w, KINDS[p[8:]])
                else:
                    kind = KINDS[p[len("next session ") :]]
                    true, pred = other_session(
                        X, labels, next_trials[name], next_labels, d, w, kind
                    )
                seconds[p] += time.perf_counter() - t0
                scores[p][name].append(np.mean(true == pred))
                pooled[p][name][0].extend(true)
                pooled[p][name][1].extend(pred)

    print(
        f"make_pickup_trials, {args.sessions} sessions, window={args.window}: "
        "mean accuracy (min-max over sessions)\n"
    )
    head = ["protocol", "templates per class"] + list(FINGER_SETS) + ["time (s)"]
    per_class = {
        "first trial": "1 (paper's split)",
        "CV all": "4 (every trial)",
        "CV medoid": "1",
        "CV dba": "1",
        "CV medoid k=2": "2",
        "CV dba k=2": "2",
        "2/class all": "2 (every trial)",
        "2/class medoid": "1",
        "2/class dba": "1",
        "next session all": "6 (every trial)",
        "next session medoid": "1",
        "next session dba": "1",
        "next session medoid k=2": "2",
        "next session dba k=2": "2",
    }
    rows = [["paper, Table I", "1"] + [f"{PAPER[f]:.0%}" for f in FINGER_SETS] + [""]]
    for p in protocols:
        cells = []
        for f in FINGER_SETS:
            s = np.asarray(scores[p][f])
            cells.append(f"{s.mean():.1%} ({s.min():.0%}-{s.max():.0%})")
        rows.append([p, per_class[p]] + cells + [f"{seconds[p]:.1f}"])
    _print_table(head, rows)

    print("\naccuracy per class, pooled over sessions and folds (one / several)\n")
    head = ["protocol"] + list(FINGER_SETS)
    rows = []
    for p in protocols:
        cells = []
        for f in FINGER_SETS:
            true, pred = (np.asarray(a) for a in pooled[p][f])
            acc = [np.mean(pred[true == c] == c) for c in ("one", "several")]
            cells.append(f"{acc[0]:.1%} / {acc[1]:.1%}")
        rows.append([p] + cells)
    _print_table(head, rows)
    _print_paired(scores, protocols)


def _print_paired(scores, protocols):
    """Sessions where the barycentre scores above / equal to / below the medoid."""
    print("\nDBA against medoid, session by session: better / equal / worse\n")
    head = ["protocol"] + list(FINGER_SETS)
    rows = []
    for p in protocols:
        if "medoid" not in p:
            continue
        q = p.replace("medoid", "dba")
        cells = []
        for f in FINGER_SETS:
            diff = np.asarray(scores[q][f]) - np.asarray(scores[p][f])
            cells.append(
                f"{np.sum(diff > 1e-9)} / {np.sum(np.abs(diff) <= 1e-9)} / "
                f"{np.sum(diff < -1e-9)}"
            )
        rows.append([q.replace("dba", "dba vs medoid")] + cells)
    _print_table(head, rows)


def _print_table(head, rows):
    widths = [max(len(str(r[i])) for r in [head] + rows) for i in range(len(head))]
    rule = "  ".join("=" * w for w in widths)
    print(rule)
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    print(rule)
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))
    print(rule)


if __name__ == "__main__":
    main()
