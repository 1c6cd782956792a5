"""The paper's Table I task on simulated pick-up trials, and its example."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_calibration_sweep, make_pickup_trials
from sksew.io import to_trials
from sksew.neighbors import DTWNearestTemplate
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter

EXAMPLE = (
    pathlib.Path(__file__).parents[2] / "examples" / "plot_pickup_classification.py"
)


def pickup_pipeline():
    sweep = make_calibration_sweep(0, random_state=0)
    cal = FingerWidthCalibrator().fit(
        [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    )
    return make_pipeline(
        FrozenEstimator(cal), LowPassFilter(4.0, fs=100.0), DTWNearestTemplate()
    )


def thumb_session(seed):
    force, labels = make_pickup_trials(n_per_class=6, random_state=seed)
    return to_trials(force, names=["thumb"], channels=["fz"]), labels


def test_pickup_one_template_per_class_beats_chance_over_sessions():
    scores = []
    for seed in range(20):
        X, labels = thumb_session(seed)
        templates = [int(np.flatnonzero(labels == c)[0]) for c in ("one", "several")]
        tests = [i for i in range(len(X)) if i not in templates]
        clf = pickup_pipeline().fit([X[i] for i in templates], labels[templates])
        scores.append(clf.score([X[i] for i in tests], labels[tests]))
    # Table I reports 90 % on the thumb; the simulator is built for 80-90 %
    # (0.82 over these 20 sessions; ten test trials make each one coarse).
    assert np.mean(scores) >= 0.75


def test_pickup_cross_validated_score_high():
    X, labels = thumb_session(0)
    cv = StratifiedKFold(3, shuffle=True, random_state=0)
    scores = cross_val_score(pickup_pipeline(), X, labels, cv=cv)
    assert scores.mean() >= 0.9


def test_pickup_templates_keep_variable_lengths():
    X, labels = thumb_session(1)
    assert len({len(x) for x in X}) > 1
    clf = pickup_pipeline().fit(X, labels)
    assert [len(t) for t in clf[-1].templates_] == [len(x) for x in X]


@pytest.mark.slow
def test_example_runs_headless():
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, str(EXAMPLE)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "one template per class" in out.stdout
    assert "cross-validated" in out.stdout
